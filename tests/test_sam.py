"""The SAM models (robotadapt.sam) against the thesis's closed forms, exact sympy Lagrange
derivations, and an independent Lagrangian of the constrained 3R arm in (theta1, x)."""

from __future__ import annotations

import equinox as eqx
import jax.numpy as jnp
import numpy as np
import pytest
import sympy as sp

import oracles
import robotadapt as ra
from oracles import compare
from robotadapt.dynamics.rnea import newton_euler

TRUE = dict(ra.sam.TABLE_4_1_TRUE)
Z, R = 1.372, 1.5
BRANCH_SIGN = {"elbow_up": 1.0, "elbow_down": -1.0}


# --------------------------------------------------------------------------------------
# Symbolic: exact Lagrange derivations vs the closed forms and the library's recursion
# --------------------------------------------------------------------------------------

_SYMBOLS = sp.symbols("m1 m2 m3 Lc1 Lc2 L1 L2 g Ixx1 Iyy1 Izz1 Ixx2 Iyy2 Izz2 Ixx3 Iyy3 Izz3", positive=True)
SYM = {s.name: s for s in _SYMBOLS}
HALF_PI = sp.pi / 2


def _diag(*names):
    return [[SYM[names[0]], 0, 0], [0, SYM[names[1]], 0], [0, 0, SYM[names[2]]]] if names else [[0] * 3] * 3


def _rp_symbolic(payload_inertia=False):
    """First Table 2.2 (RP) with general diagonal inertias; symbolic."""
    payload = _diag("Ixx3", "Iyy3", "Izz3") if payload_inertia else _diag()
    return oracles.sympy_lagrange(
        ("revolute", "prismatic", "fixed"),
        [(0, 0, 0, HALF_PI), (0, HALF_PI, 0, 0), (0, -HALF_PI, -SYM["L2"], 0)],
        [SYM["m1"], SYM["m2"], SYM["m3"]],
        [[0, -SYM["Lc1"], 0], [0, -SYM["Lc2"], 0], [0, 0, 0]],
        [_diag("Ixx1", "Iyy1", "Izz1"), _diag("Ixx2", "Iyy2", "Izz2"), payload],
        [0, 0, -SYM["g"]],
        names=["theta1", "d2"],
    )


def _rr_symbolic(L1=None, L2=None):
    """Table 2.3 (3R), COMs along the links (erratum 6), payload inertia; symbolic."""
    L1 = SYM["L1"] if L1 is None else L1
    L2 = SYM["L2"] if L2 is None else L2
    return oracles.sympy_lagrange(
        ("revolute", "revolute", "revolute", "fixed"),
        [(0, 0, 0, 0), (0, HALF_PI, 0, 0), (L1, 0, 0, 0), (L2, 0, 0, 0)],
        [0, SYM["m1"], SYM["m2"], SYM["m3"]],
        [[0, 0, 0], [SYM["Lc1"], 0, 0], [SYM["Lc2"], 0, 0], [0, 0, 0]],
        [_diag(), _diag("Ixx1", "Iyy1", "Izz1"), _diag("Ixx2", "Iyy2", "Izz2"), _diag("Ixx3", "Iyy3", "Izz3")],
        [0, 0, -SYM["g"]],
        names=["theta1", "theta2", "theta3"],
    )


def _split(chain):
    """``(M, V, G)`` of symbolic ``tau``: ``M_ij = dtau_i/dqdd_j``; V at ``qdd = 0, g = 0``; G at rest."""
    n = len(chain.q)
    rest = {**{x: 0 for x in chain.qd}, **{x: 0 for x in chain.qdd}}
    m = [[sp.diff(t, chain.qdd[j]) for j in range(n)] for t in chain.tau]
    v = [t.subs({**{x: 0 for x in chain.qdd}, SYM["g"]: 0}) for t in chain.tau]
    g = [t.subs(rest) for t in chain.tau]
    return m, v, g


def test_sympy_lagrange_of_rp_model_is_eq_2_8_with_any_diagonal_inertia():
    chain = _rp_symbolic()
    expected = oracles.eq_2_8(SYM, chain.q, chain.qd, chain.qdd)
    for got, want in zip(chain.tau, expected):
        assert chain.normal(got - want) == 0
    # No gravity term and no Ixx dependence, as eq 2.9 says.
    assert all(sp.diff(t, SYM["g"]) == 0 for t in chain.tau)
    assert all(sp.diff(t, SYM[name]) == 0 for t in chain.tau for name in ("Ixx1", "Ixx2", "Iyy1", "Izz2"))


def test_sympy_lagrange_of_rp_model_with_payload_inertia_adds_izz3():
    """A payload inertia (not in the thesis) adds Izz3 to M11: frame {3}'s z axis is vertical."""
    chain = _rp_symbolic(payload_inertia=True)
    expected = oracles.eq_2_8({**SYM, "Izz1": SYM["Izz1"] + SYM["Izz3"]}, chain.q, chain.qd, chain.qdd)
    for got, want in zip(chain.tau, expected):
        assert chain.normal(got - want) == 0


def test_sympy_lagrange_of_3r_model_is_the_notes_closed_form():
    R_sym = SYM["L1"]
    chain = _rr_symbolic(L1=R_sym, L2=R_sym)
    s, c = chain.sines, chain.cosines
    m_closed, v_closed, g_closed = oracles.rr_closed_form_terms(SYM, s[1], c[1], s[2], c[2], chain.qd, R_sym, SYM["g"])
    m, v, g = _split(chain)
    for i in range(3):
        assert chain.normal(v[i] - v_closed[i]) == 0, f"V{i + 1}"
        assert chain.normal(g[i] - g_closed[i]) == 0, f"G{i + 1}"
        for j in range(3):
            assert chain.normal(m[i][j] - m_closed[i][j]) == 0, f"M{i + 1}{j + 1}"


def _symbolic_parameters(mass, com, inertia):
    """Standard 10-vector of a body (parallel-axis theorem, typed here independently)."""
    com, inertia = sp.Matrix(com), sp.Matrix(inertia)
    origin = inertia + mass * ((com.T * com)[0] * sp.eye(3) - com * com.T)
    return (mass, *(mass * com), origin[0, 0], origin[0, 1], origin[1, 1], origin[0, 2], origin[1, 2], origin[2, 2])


@pytest.mark.parametrize("which", ["RP", "3R"])
def test_library_newton_euler_on_sympy_is_the_lagrangian(which):
    """The library's single recursion, run on sympy scalars, equals the exact Lagrangian."""
    if which == "RP":
        chain = _rp_symbolic(payload_inertia=True)
        kinds = ("revolute", "prismatic", "fixed")
        dh = [(0, 0, 0, HALF_PI), (0, HALF_PI, 0, 0), (0, -HALF_PI, -SYM["L2"], 0)]
        bodies = [(SYM["m1"], [0, -SYM["Lc1"], 0], _diag("Ixx1", "Iyy1", "Izz1")),
                  (SYM["m2"], [0, -SYM["Lc2"], 0], _diag("Ixx2", "Iyy2", "Izz2")),
                  (SYM["m3"], [0, 0, 0], _diag("Ixx3", "Iyy3", "Izz3"))]
    else:
        chain = _rr_symbolic()
        kinds = ("revolute", "revolute", "revolute", "fixed")
        dh = [(0, 0, 0, 0), (0, HALF_PI, 0, 0), (SYM["L1"], 0, 0, 0), (SYM["L2"], 0, 0, 0)]
        bodies = [(0, [0, 0, 0], _diag()), (SYM["m1"], [SYM["Lc1"], 0, 0], _diag("Ixx1", "Iyy1", "Izz1")),
                  (SYM["m2"], [SYM["Lc2"], 0, 0], _diag("Ixx2", "Iyy2", "Izz2")),
                  (SYM["m3"], [0, 0, 0], _diag("Ixx3", "Iyy3", "Izz3"))]
    forces = newton_euler(kinds, dh, [_symbolic_parameters(*b) for b in bodies], chain.q, chain.qd, chain.qdd,
                          (0, 0, SYM["g"]), sp.sin, sp.cos)
    for got, want in zip(forces, chain.tau):
        assert chain.normal(_to_polynomial(chain, got) - want) == 0


def _to_polynomial(chain, expr):
    """Replace ``sin q_i``, ``cos q_i`` by the chain's generators (after expanding angle sums)."""
    expr = sp.expand_trig(sp.sympify(expr))
    return expr.subs({**{sp.sin(chain.q[i]): chain.sines[i] for i in chain.sines},
                      **{sp.cos(chain.q[i]): chain.cosines[i] for i in chain.cosines}})


def _lambdified(chain, values):
    """Numeric ``tau(q, qd, qdd)`` of a symbolic chain with parameter ``values``."""
    expr = [chain.substitute_angles(t).subs({SYM[k]: v for k, v in values.items() if k in SYM}) for t in chain.tau]
    return sp.lambdify([chain.q, chain.qd, chain.qdd], expr, "numpy")


@pytest.mark.parametrize("which", ["simple", "complex"])
def test_sympy_lagrange_matches_rnea_numerically(which, full_params):
    rng = np.random.default_rng(21)
    values = {**{k: 0.0 for k in SYM}, **full_params, "g": 9.81, "L1": R, "L2": R if which == "complex" else Z}
    if which == "simple":
        symbolic, chain, n = _rp_symbolic(payload_inertia=True), ra.sam.simple_chain(full_params), 2
    else:
        symbolic, chain, n = _rr_symbolic(), ra.sam.complex_chain(full_params), 3
    tau = _lambdified(symbolic, values)
    q, qd, qdd = (rng.uniform(-2, 2, (16, n)) for _ in range(3))
    expected = np.array([np.broadcast_to(np.asarray(tau(a, b, c), dtype=float), (n,)) for a, b, c in zip(q, qd, qdd)])
    compare(f"rnea vs sympy Lagrange (SAM {which})", ra.rnea(chain, q, qd, qdd), expected, rtol=1e-12)


# --------------------------------------------------------------------------------------
# Closed forms, numerically
# --------------------------------------------------------------------------------------


def test_simple_model_is_eq_2_8_and_2_9(simple_chain):
    rng = np.random.default_rng(3)
    q = np.column_stack([rng.uniform(-3, 3, 16), rng.uniform(0.3, 2.0, 16)])
    qd, qdd = rng.uniform(-1, 1, (16, 2)), rng.uniform(-2, 2, (16, 2))
    expected = np.stack([oracles.eq_2_8(TRUE, a, b, c) for a, b, c in zip(q, qd, qdd)])
    compare("rnea vs eq 2.8", ra.rnea(simple_chain, q, qd, qdd), expected, rtol=1e-13)
    for a, b in zip(q[:3], qd[:3]):
        for got, want in zip(ra.sam.simple_mvg(a, b, TRUE), oracles.eq_2_9(TRUE, a, b)):
            compare("simple_mvg vs eq 2.9", got, want, rtol=1e-13)


def test_complex_joint_model_is_the_notes_closed_form(full_params):
    rng = np.random.default_rng(4)
    q, qd = rng.uniform(-3, 3, (16, 3)), rng.uniform(-1.5, 1.5, (16, 3))
    for a, b in zip(q, qd):
        for name, got, expected in zip("MVG", ra.sam.complex_joint_mvg(a, b, full_params),
                                       oracles.rr_closed_form(full_params, a, b)):
            compare(f"{name} (complex_joint_mvg) vs notes §1 closed form", got, expected, rtol=1e-12)


def test_sam_chains_encode_the_thesis_tables(full_params):
    """The library's DH tables, bodies and Table 4.1 equal the ones typed in the oracles from the thesis."""
    assert dict(ra.sam.TABLE_4_1_TRUE) == oracles.TABLE_4_1_TRUE
    for robot, chain in ((oracles.sam_simple_robot(full_params), ra.sam.simple_chain(full_params)),
                         (oracles.sam_complex_robot(full_params), ra.sam.complex_chain(full_params))):
        assert chain.joint_kinds == robot.kinds
        dh = np.array([[float(link.a), float(link.alpha), float(link.d), float(link.theta)] for link in chain.links])
        np.testing.assert_allclose(dh, robot.dh, atol=1e-15)
        np.testing.assert_allclose(ra.inertial_parameters(chain), ra.inertial_parameters(robot.to_chain()),
                                   atol=1e-13)
        np.testing.assert_allclose(chain.gravity, [0, 0, -9.81])


# --------------------------------------------------------------------------------------
# The linear-in-parameters simple model (eqs 3.28, 3.29)
# --------------------------------------------------------------------------------------


def test_simple_parameter_model_regressor_is_eq_3_29():
    rng = np.random.default_rng(5)
    model = ra.sam.simple_parameter_model(TRUE)
    q = np.column_stack([rng.uniform(-3, 3, 16), rng.uniform(0.3, 2.0, 16)])
    qd, qdd = rng.uniform(-1, 1, (16, 2)), rng.uniform(-2, 2, (16, 2))
    compare("P vs eq 3.28", model.parameters, oracles.eq_3_28(TRUE), rtol=1e-15)
    compare("P vs eq 3.28", ra.sam.simple_parameters(TRUE), oracles.eq_3_28(TRUE), rtol=1e-15)
    y = np.stack([ra.sam.simple_regressor(a, b, c) for a, b, c in zip(q, qd, qdd)])
    compare("Y vs eq 3.29", y, np.stack([oracles.eq_3_29(a, b, c) for a, b, c in zip(q, qd, qdd)]), rtol=1e-14)
    # Y P + tau_0 is the inverse dynamics (tau_0 = 0), and Y P is eq 2.8.
    offset = ra.regressor_offset(model, q, qd, qdd)
    compare("Y_p p + tau_0 vs inverse dynamics", y @ model.parameters + offset, ra.inverse_dynamics(model, q, qd, qdd),
            rtol=1e-13)
    compare("Y_p p + tau_0 vs inverse dynamics", offset, np.zeros((16, 2)))
    compare("Y P vs eq 2.8", y @ oracles.eq_3_28(TRUE),
            np.stack([oracles.eq_2_8(TRUE, a, b, c) for a, b, c in zip(q, qd, qdd)]), rtol=1e-13)


def test_simple_parameter_model_terms_are_eq_2_9():
    rng = np.random.default_rng(6)
    estimated = dict(ra.sam.TABLE_4_1_ESTIMATED)
    model = ra.sam.simple_parameter_model(estimated)
    p_other = np.array([70.0, 20.0, 50.0, 12.5])
    other = {**estimated, "Izz1": 70.0, "Iyy2": 0.0, "m1": 20.0, "Lc1": 1.0, "m2": 50.0, "m3": 12.5}
    for a, b in zip(np.column_stack([rng.uniform(-3, 3, 4), rng.uniform(0.3, 2.0, 4)]), rng.uniform(-1, 1, (4, 2))):
        for got, want in zip(ra.mvg(model, a, b), oracles.eq_2_9(estimated, a, b)):
            compare("M, V, G (parameter model) vs eq 2.9", got, want, rtol=1e-13)
        for got, want in zip(ra.mvg(model, a, b, params=p_other), oracles.eq_2_9(other, a, b)):
            compare("M, V, G (parameter model) vs eq 2.9", got, want, rtol=1e-13)


# --------------------------------------------------------------------------------------
# The constrained 3R model in (theta1, x)
# --------------------------------------------------------------------------------------


def _reduced_states(seed, count=16):
    rng = np.random.default_rng(seed)
    q = np.column_stack([rng.uniform(-3, 3, count), rng.uniform(0.3, 2.0, count)])
    return q, rng.uniform(-1.0, 1.0, (count, 2)), rng.uniform(-2.0, 2.0, (count, 2))


@pytest.mark.parametrize("branch", ["elbow_up", "elbow_down"])
def test_inverse_kinematics_is_eq_2_26(branch):
    x = np.linspace(0.3, 2.0, 16)
    model = ra.sam.complex_model(TRUE, branch=branch)
    theta = np.asarray(model.constraint.full_coordinates(jnp.column_stack([np.full(16, 0.4), x])))
    t2, t3 = oracles.ik_eq_2_26(x, Z=Z, R=R, sign=BRANCH_SIGN[branch])
    compare("IK vs eq 2.26", theta, np.column_stack([np.full(16, 0.4), t2, t3]), rtol=1e-14)
    # The hand is at (x, -Z) in the arm plane (eq 2.10 with theta1 = 0), and the elbow sign is the branch's.
    for k in range(16):
        hand = oracles.eq_2_10([0.0, theta[k, 1], theta[k, 2]], R, R)[:3, 3]
        compare("IK vs eq 2.26", hand, [x[k], 0.0, -Z], rtol=1e-14)
    assert np.all(np.sign(theta[:, 2]) == -BRANCH_SIGN[branch])
    if branch == "elbow_up":
        a = np.arccos(np.sqrt(x**2 + Z**2) / (2 * R))
        compare("IK vs eq 2.26", theta[:, 2], -2 * a, rtol=1e-14)


def test_inverse_kinematics_ranges_of_the_notes():
    x = np.linspace(0.3, 2.0, 1701)
    t2, t3 = (np.degrees(np.asarray(v)) for v in oracles.ik_eq_2_26(x))
    theta = np.degrees(np.asarray(ra.sam.complex_model(TRUE).constraint.full_coordinates(
        jnp.column_stack([np.zeros_like(x), x]))))
    compare("IK vs eq 2.26", theta[:, 1:], np.column_stack([t2, t3]), rtol=1e-13)
    assert round(t2.min(), 1) == -15.6 and round(t2.max(), 1) == 4.9
    assert round(t3.min()) == -124 and round(t3.max()) == -72


@pytest.mark.parametrize("branch", ["elbow_up", "elbow_down"])
def test_constraint_velocity_and_acceleration_are_eqs_2_31_and_2_35(branch):
    model = ra.sam.complex_model(TRUE, branch=branch)
    q, qd, qdd = _reduced_states(8)
    theta, theta_d, theta_dd = (np.asarray(v) for v in model.full_state(q, qd, qdd))
    compare("full_state vs eqs 2.31 / 2.35", theta_d[:, 0], qd[:, 0])
    compare("full_state vs eqs 2.31 / 2.35", theta_dd[:, 0], qdd[:, 0])
    for k in range(16):
        jx = oracles.jx_eq_2_31(theta[k, 1], theta[k, 2], R)
        compare("full_state vs eqs 2.31 / 2.35", theta_d[k, 1:], jx * qd[k, 1], rtol=1e-12)
        acc = oracles.acc_eq_2_35(theta[k, 1], theta[k, 2], theta_d[k, 1], theta_d[k, 2], qdd[k, 1], R)
        compare("full_state vs eqs 2.31 / 2.35", theta_dd[k, 1:], acc, rtol=1e-12)
        # Erratum 16: the printed theta3dd (3R in the cross term) is off whenever theta2d theta3d != 0.
        printed = oracles.acc_eq_2_35(theta[k, 1], theta[k, 2], theta_d[k, 1], theta_d[k, 2], qdd[k, 1], R,
                                      printed=True)
        gap = abs(printed[1] - acc[1])
        assert np.isclose(gap, abs(theta_d[k, 1] * theta_d[k, 2] / np.sin(theta[k, 2])), rtol=1e-10)
    # The velocity Jacobian by autodiff agrees too.
    jac = model.constraint_jacobian(q[0])
    compare("full_state vs eqs 2.31 / 2.35", jac[1:, 1], oracles.jx_eq_2_31(theta[0, 1], theta[0, 2], R), rtol=1e-12)


@pytest.mark.parametrize("branch", ["elbow_up", "elbow_down"])
def test_reduced_model_matches_the_lagrangian_in_theta1_x(branch, full_params):
    """M, V, G of the constrained model vs L_r(theta1, x) = L_3R(IK(x)) by autodiff."""
    robot = oracles.sam_complex_robot(full_params)
    q, qd, qdd = _reduced_states(9)
    m, v, g = oracles.reduced_mvg(robot, q, qd, Z=Z, R=R, sign=BRANCH_SIGN[branch])
    for k in range(16):
        got_m, got_v, got_g = ra.sam.complex_mvg(q[k], qd[k], full_params, branch=branch)
        compare("M_r (complex_mvg) vs reduced Lagrangian", got_m, m[k], rtol=1e-11)
        compare("V_r (complex_mvg) vs reduced Lagrangian", got_v, v[k], rtol=1e-11)
        compare("G_r (complex_mvg) vs reduced Lagrangian", got_g, g[k], rtol=1e-11)
        # Structure: theta1 decoupled from x, no gravity on theta1, M_r positive definite.
        assert abs(got_m[0, 1]) < 1e-11 and abs(got_g[0]) < 1e-11
        assert np.all(np.linalg.eigvalsh(got_m) > 0)
    if branch == "elbow_up":  # the generic route, once (M, V, G above derive from it)
        model = ra.sam.complex_model(full_params, branch=branch)
        for k in range(4):
            compare("inverse_dynamics(complex_model) vs reduced Lagrangian",
                    eqx.filter_jit(ra.inverse_dynamics)(model, q[k], qd[k], qdd[k]), m[k] @ qdd[k] + v[k] + g[k],
                    rtol=1e-11)


def test_reduced_gravity_and_mass_values_of_the_notes():
    """Notes §3 and §5: G_r2 = theta_g f_A(x), theta_g = 104.355; M_r22 in 42-100 kg, M_r11 in 144-328."""
    x = np.linspace(0.3, 2.0, 18)
    x[np.argmin(np.abs(x - 1.5))] = 1.49  # where M_r22 is smallest
    terms = [ra.sam.complex_mvg([0.0, reach], [0.0, 0.0], TRUE) for reach in x]
    m = np.array([np.asarray(t[0]) for t in terms])
    g = np.array([np.asarray(t[2]) for t in terms])
    theta_g = TRUE["m1"] * TRUE["Lc1"] + TRUE["m2"] * (R - TRUE["Lc2"])
    assert theta_g == pytest.approx(104.355, abs=1e-12)
    t2, t3 = (np.asarray(v) for v in oracles.ik_eq_2_26(x))
    f_a = 9.81 * np.cos(t2) * oracles.jx_eq_2_31(t2, t3, R)[0]
    compare("G_r2 vs theta_g f_A(x)", g[:, 1], theta_g * f_a, rtol=1e-12)
    assert 42.0 <= m[:, 1, 1].min() < 43.0 and 99.5 < m[:, 1, 1].max() <= 100.5
    assert round(m[:, 0, 0].min()) == 144 and round(m[:, 0, 0].max()) == 328
    for reach, force in ((0.5, 518.0), (1.0, 243.0), (2.0, -239.0)):
        g_r = g[np.argmin(np.abs(x - reach))] if np.any(np.isclose(x, reach)) else \
            np.asarray(ra.sam.complex_mvg([0.0, reach], [0.0, 0.0], TRUE)[2])
        assert float(g_r[1]) == pytest.approx(force, abs=1.0)
        assert abs(float(g_r[0])) < 1e-9


def test_constraint_validity_margin(true_params):
    constraint = ra.sam.complex_model(true_params).constraint
    x = np.array([0.3, 1.0, 2.0, 2.66, 2.7])
    margin = np.asarray(constraint.validity_margin(np.column_stack([np.zeros(5), x])))
    s3 = np.abs(np.sin(np.asarray(oracles.ik_eq_2_26(x[:4]))[1]))
    compare("validity margin vs |sin theta3| - tol", margin[:4], s3 - 0.05, rtol=1e-9)
    assert margin[4] < 0  # beyond full stretch (x_max = 2.668)
    constraint.check(np.column_stack([np.zeros(3), x[:3]]))


# --------------------------------------------------------------------------------------
# Errors
# --------------------------------------------------------------------------------------


def test_unknown_and_missing_sam_parameters_are_rejected():
    with pytest.raises(ra.ModelError, match=r"unknown SAM parameter\(s\) \['mass1'\]"):
        ra.sam.complex_chain({**TRUE, "mass1": 3.0})
    missing = {k: v for k, v in TRUE.items() if k != "Lc2"}
    with pytest.raises(ra.ModelError, match=r"missing SAM parameter\(s\) \['Lc2'\]"):
        ra.sam.simple_chain(missing)
    with pytest.raises(ra.ModelError, match="SAM parameter m3 must be >= 0, got -1.0"):
        ra.sam.complex_model({**TRUE, "m3": -1.0})
    with pytest.raises(ra.ModelError, match="SAM parameter Lc1 must be finite"):
        ra.sam.simple_parameter_model({**TRUE, "Lc1": float("nan")})
    with pytest.raises(ra.ModelError, match="params must be a mapping"):
        ra.sam.simple_chain([1.0, 2.0])


def test_unreachable_and_near_stretched_poses_are_rejected():
    x_stretch = np.sqrt((2 * R) ** 2 - Z**2)  # S = 2R
    span = np.hypot(2.7, Z)
    with pytest.raises(ra.ModelError, match=rf"x = 2\.7 m is unreachable: the hand would be S = {span:.4f} m"):
        ra.sam.complex_mvg([0.0, 2.7], [0.0, 0.0], TRUE)
    with pytest.raises(ra.ModelError, match="is unreachable"):
        ra.sam.complex_mvg([0.0, x_stretch + 1e-9], [0.0, 0.0], TRUE)
    with pytest.raises(ra.ModelError, match=r"within the singularity tolerance of the stretched arm: \|sin theta3\|"):
        ra.sam.complex_mvg([0.0, x_stretch - 1e-4], [0.0, 0.0], TRUE)


def test_bad_branch_and_lengths_are_rejected():
    with pytest.raises(ra.ModelError, match=r"branch must be one of \('elbow_up', 'elbow_down'\), got 'up'"):
        ra.sam.complex_model(TRUE, branch="up")
    with pytest.raises(ra.ModelError, match="L1 must be a positive length in m, got -1.0"):
        ra.sam.FixedHeightConstraint(L1=-1.0, L2=1.5, Z=1.372)
    with pytest.raises(ra.ModelError, match=r"singularity_tolerance must lie in \(0, 1\)"):
        ra.sam.FixedHeightConstraint(L1=1.5, L2=1.5, Z=1.372, singularity_tolerance=1.5)


def test_sam_shape_errors():
    with pytest.raises(ra.ModelError, match=r"q must have shape \(2,\), got \(3,\)"):
        ra.sam.simple_mvg([0.0, 1.0, 2.0], [0.0, 0.0], TRUE)
    with pytest.raises(ra.ModelError, match=r"theta_d must be finite"):
        ra.sam.complex_joint_mvg([0.0, 0.1, -1.0], [0.0, np.inf, 0.0], TRUE)

