"""Identification: base-parameter counts against independent counts, recovery of known parameters.

Oracles: base-parameter counts derived by hand (planar 2R arms, the SAM's eq 2.9) and the exact
rank of a symbolic regressor (sympy, rational states from Pythagorean triples, so no floating
tolerance is involved); data simulated from known models with ``ra.inverse_dynamics`` (the fit
must return the known base parameters within three of its reported standard errors); physical
validity checked by the Link constructor.
"""

from __future__ import annotations

import argparse
import json

import numpy as np
import pandas as pd
import pytest
import sympy as sp

import robotadapt as ra
from robotadapt import identify
from robotadapt.commands import identify as identify_command
from robotadapt.dynamics.symbolic import derive
from robotadapt.sam import _mismatch as sam_mismatch
from robotadapt.sam._symbols import COMPLEX_SYMBOLS, SIMPLE_SYMBOLS
from robotadapt.errors import RobotadaptError

GRAVITY_IN_PLANE = (0.0, -9.81, 0.0)


def planar_arm(masses=(2.0, 1.0), coms=(0.4, 0.3), inertias=(0.1, 0.05), gravity=GRAVITY_IN_PLANE):
    """A planar 2R arm (joint axes z, link length 1 m) with offset COMs and full diagonal inertias."""
    links = [ra.Link(a=a, joint="revolute", mass=m, com=[c, 0.02, 0.01], inertia=np.diag([0.8 * i, i, 1.2 * i]))
             for a, m, c, i in zip((0.0, 1.0), masses, coms, inertias)]
    return ra.Chain(links, gravity=gravity)


def fourier(spec, t, order):
    """``d^order/dt^order`` of ``sum_k a_k sin(k w t + phi_k)`` per column; spec: per joint [(a, phi), ...]."""
    w = 2 * np.pi * 0.2
    return np.column_stack([sum(a * (k * w) ** order * np.sin(k * w * t + phi + order * np.pi / 2)
                                for k, (a, phi) in enumerate(joint, 1)) for joint in spec])


EXCITING = [[(0.8, 0.0), (0.4, 1.0), (0.2, 2.0)], [(0.9, 0.5), (0.5, 1.5), (0.3, 2.5)]]


def simulated_log(model, spec=EXCITING, *, duration=20.0, rate=200.0, q_noise=1e-3, tau_noise=(0.2, 0.1), seed=0):
    """A log of ``model`` moving along a Fourier trajectory: exact torques plus Gaussian noise on q and tau."""
    t = np.arange(0.0, duration, 1.0 / rate)
    q, qd, qdd = (fourier(spec, t, k) for k in range(3))
    tau = np.asarray(ra.inverse_dynamics(model, q, qd, qdd))
    rng = np.random.default_rng(seed)
    columns = {"t": t}
    for j, name in enumerate(model.coordinate_names):
        columns[f"q_{name}"] = q[:, j] + rng.normal(0.0, q_noise, t.size)
        columns[f"tau_{name}"] = tau[:, j] + rng.normal(0.0, tau_noise[j], t.size)
    return pd.DataFrame(columns), (q, qd, qdd, tau)


# -- base parameters -------------------------------------------------------------------------


def test_sam_simple_parameter_model_has_the_two_sums_of_eq_2_9():
    # eq 2.9: M11 = P1 + P2 + (P3 + P4) d^2, M22 = P3 + P4, V and G in P3 + P4 only.
    base = identify.base_parameters(ra.sam.simple_parameter_model())
    P = sp.symbols(ra.sam.SIMPLE_PARAMETER_NAMES)
    assert base.count == 2
    assert [sp.expand(e - o) for e, o in zip(base.expressions, (P[0] + P[1], P[2] + P[3]))] == [0, 0]
    assert np.allclose(base.values([1.0, 2.0, 3.0, 4.0]), [3.0, 7.0])


def test_sam_augmented_model_adds_theta_g_to_the_two_sums():
    # The gravity column f_A(x) depends on the position only; the RP model's x-row force
    # (m2+m3)(xdd - x thetad^2) never does at rest, so theta_g is a third, independent combination.
    base = identify.base_parameters(ra.sam.augmented_simple_model(ra.sam.TABLE_4_2_ESTIMATED))
    assert base.count == 3
    assert base.names == [*sam_mismatch.SIMPLE_BASE, "theta_g"]


def test_sam_chains_in_the_thesis_symbols():
    simple = ra.sam.simple_chain(ra.sam.TABLE_4_1_TRUE)
    base = identify.base_parameters(simple)
    expressions = base.substitute(identify.chain_parameter_expressions(simple, SIMPLE_SYMBOLS))
    m1, m2, m3, Lc1, Izz1, Iyy2 = sp.symbols("m1 m2 m3 Lc1 Izz1 Iyy2")
    nonzero = [e for e in expressions if e != 0]
    assert [sp.expand(e) for e in nonzero] == [sp.expand(Izz1 + Iyy2 + m1 * Lc1 ** 2), m2 + m3]


@pytest.mark.slow
def test_sam_complex_model_in_the_thesis_symbols():
    m2, m3 = sp.symbols("m2 m3")
    complex_model = ra.sam.complex_model(ra.sam.TABLE_4_1_TRUE)
    constrained = identify.base_parameters(complex_model)
    free = identify.base_parameters(complex_model.base)
    # The fixed-height constraint ties theta2 and theta3, so the constrained model has fewer.
    assert constrained.count < free.count
    thesis = constrained.substitute(identify.chain_parameter_expressions(complex_model.base, COMPLEX_SYMBOLS))
    L2, Lc2 = sp.symbols("L2 Lc2")
    Izz2 = sp.Symbol("Izz2")
    # The elbow's own inertia about its joint, Izz2 + m2 Lc2^2 + m3 L2^2 with L2 = 1.5 m.
    assert sp.expand(Izz2 + m2 * Lc2 ** 2 + m3 * sp.Rational(9, 4)) in thesis


@pytest.mark.parametrize("gravity, expected", [((0.0, 0.0, -9.81), 4), (GRAVITY_IN_PLANE, 6)])
def test_planar_two_link_counts_by_hand(gravity, expected):
    # By hand (joint axes z, a1 = 1): M11 = ZZ1 + ZZ2 + a1^2 m2 + 2 a1 (mx2 c2 - my2 s2),
    # M12 = ZZ2 + a1 (mx2 c2 - my2 s2), M22 = ZZ2: {ZZ1 + a1^2 m2, ZZ2, mx2, my2} = 4 when gravity
    # is along z; in-plane gravity adds G1 = g[(mx1 + a1 m2) c1 - my1 s1 + ...]: {mx1 + a1 m2, my1}: 6.
    base = identify.base_parameters(planar_arm(gravity=gravity))
    assert base.count == expected
    assert "Izz_1+m_2" in base.names
    assert base.residual < 1e-12


def _pythagorean(rng):
    a, b, c = [(3, 4, 5), (5, 12, 13), (8, 15, 17), (7, 24, 25), (20, 21, 29)][rng.integers(5)]
    return sp.Rational(int(rng.choice([-1, 1])) * a, c), sp.Rational(int(rng.choice([-1, 1])) * b, c)


PRIME = 2**61 - 1


def _rank_mod_prime(matrix):
    """Rank of a rational sympy matrix over GF(2^61 - 1): exact arithmetic, equal to the rank over Q
    unless the prime divides a minor (probability ~1e-17 per minor)."""
    rows = [[int(e.p) % PRIME * pow(int(e.q), -1, PRIME) % PRIME for e in matrix.row(i)] for i in range(matrix.rows)]
    rank = 0
    for column in range(matrix.cols):
        pivot = next((r for r in range(rank, len(rows)) if rows[r][column]), None)
        if pivot is None:
            continue
        rows[rank], rows[pivot] = rows[pivot], rows[rank]
        inverse = pow(rows[rank][column], -1, PRIME)
        rows[rank] = [v * inverse % PRIME for v in rows[rank]]
        for r in range(len(rows)):
            if r != rank and rows[r][column]:
                factor = rows[r][column]
                rows[r] = [(a - factor * b) % PRIME for a, b in zip(rows[r], rows[rank])]
        rank += 1
    return rank


def _symbolic_regressor_rank(chain, n_states, seed=1):
    """Rank of d tau / d(m, c, I_com) of the chain's symbolic equations at rational states.

    tau is linear in the standard parameters, which are a local diffeomorphism of (m, c, I_com)
    for m != 0, so the generic rank of this Jacobian is the number of base parameters. The
    states have rational sines and cosines (Pythagorean triples), the body constants random
    rationals, so every entry is an exact rational.
    """
    rng = np.random.default_rng(seed)
    fields = ("m", "cx", "cy", "cz", "Ixx", "Ixy", "Ixz", "Iyy", "Iyz", "Izz")
    labels = [link.name or str(k + 1) for k, link in enumerate(chain.links)]
    mapping = {f"{f}_{label}": f"{f}{k}" for k, label in enumerate(labels) for f in fields}
    equations = derive(chain, mapping, simplify=False)
    symbols = [sp.Symbol(v) for v in mapping.values()]
    point = {s: sp.Rational(int(rng.integers(1, 100)), int(rng.integers(1, 100))) for s in symbols}
    blocks = []
    for _ in range(n_states):
        state = {}
        for q in equations.q:
            sine, cosine = _pythagorean(rng)
            state[sp.sin(q)], state[sp.cos(q)] = sine, cosine
        for s in (*equations.qd, *equations.qdd):
            state[s] = sp.Rational(int(rng.integers(-9, 10)), int(rng.integers(1, 9)))
        blocks.append(equations.tau.xreplace(state).jacobian(symbols).xreplace(point))
    stacked = sp.Matrix.vstack(*blocks)
    assert not stacked.free_symbols
    return _rank_mod_prime(stacked)


def test_three_link_count_equals_the_exact_rank_of_the_symbolic_regressor():
    rng = np.random.default_rng(1)

    def body(label):
        rotation, _ = np.linalg.qr(rng.normal(size=(3, 3)))
        return dict(mass=1.0 + rng.random(), com=0.2 * rng.normal(size=3),
                    inertia=0.1 * rotation @ np.diag(rng.uniform(1.0, 2.0, 3)) @ rotation.T, name=label)

    chain = ra.Chain([ra.Link(**body("1")), ra.Link(alpha=np.pi / 2, a=0.3, d=0.1, **body("2")),
                      ra.Link(a=0.7, **body("3"))])
    assert identify.base_parameters(chain).count == _symbolic_regressor_rank(chain, 8) == 15


@pytest.mark.slow
def test_puma560_count_equals_the_exact_rank_of_the_symbolic_regressor():
    import robotadapt.robots as robots

    chain = robots.robot("puma560")
    assert identify.base_parameters(chain).count == _symbolic_regressor_rank(chain, 10) == 36


@pytest.mark.slow
def test_benchmark_six_link_chain_count_equals_the_exact_rank_of_the_symbolic_regressor():
    """The 6-DOF chain of ``benchmarks/run.py`` (Puma-like DH rows, random bodies): 36 of 60, as Puma 560."""
    import importlib.util
    from pathlib import Path

    path = Path(__file__).resolve().parents[1] / "benchmarks" / "run.py"
    spec = importlib.util.spec_from_file_location("benchmarks_run_for_tests", path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    chain = module._six_link_chain()
    assert identify.base_parameters(chain).count == _symbolic_regressor_rank(chain, 10) == 36


def test_augmented_model_adds_its_independent_terms():
    model = identify.with_friction(ra.sam.simple_parameter_model(), ["viscous", "offset"])
    base = identify.base_parameters(model)
    assert base.count == 2 + 4
    assert set(base.names[2:]) == {"viscous_q1", "viscous_q2", "offset_q1", "offset_q2"}


# -- fits --------------------------------------------------------------------------------------


def test_fit_recovers_known_base_parameters_within_three_standard_errors():
    true = planar_arm()
    log, _ = simulated_log(true)
    nominal = planar_arm(masses=(1.5, 1.3), coms=(0.3, 0.35), inertias=(0.08, 0.04))
    result = identify.fit(nominal, log)
    expected = result.base_parameters.values(np.asarray(true.parameters))
    z = [(result.base[name] - value) / result.std_error[name] for name, value in zip(result.base_parameters.names, expected)]
    assert len(z) == 6
    assert np.max(np.abs(z)) < 3.0, dict(zip(result.base_parameters.names, z))
    assert all(0.0 < s < 0.02 for s in result.std_error.values())
    # The prediction with the estimate reproduces the exact torques to the noise level.
    _, (q, qd, qdd, tau) = simulated_log(true)
    predicted = result.predict_torque(q[::50], qd[::50], qdd[::50])
    assert predicted.shape == (q[::50].shape[0], 2)
    assert np.max(np.abs(predicted - tau[::50])) < 0.05 * np.max(np.abs(tau))
    assert result.consistent.cost >= result.consistent.cost_unconstrained * (1 - 1e-9)
    assert result.preparation.cutoff_hz == pytest.approx(5 * result.preparation.motion_bandwidth_hz)


def _link_validates(pi):
    try:
        mass, com, inertia = ra.body_from_inertial_vector(pi)
        ra.Link(mass=mass, com=com, inertia=inertia)
    except RobotadaptError:
        return False
    return True


def test_consistent_fit_is_physical_where_ols_is_not():
    # Joint 2 moves by 2 mrad: link 2's parameters are poorly excited, and its COM inertia
    # (1e-4 kg m^2) is far below their standard errors.
    true = ra.Chain([ra.Link(joint="revolute", mass=2.0, com=[0.4, 0, 0], inertia=np.eye(3) * 0.1),
                     ra.Link(a=1.0, joint="revolute", mass=1.0, com=[0.3, 0, 0], inertia=np.eye(3) * 1e-4)],
                    gravity=GRAVITY_IN_PLANE)
    spec = [EXCITING[0], [(0.002, 0.5), (0.001, 1.5), (0.0005, 2.5)]]
    log, _ = simulated_log(true, spec, duration=10.0, q_noise=1e-4, tau_noise=(0.5, 0.5))
    nominal = ra.Chain([ra.Link(joint="revolute", mass=1.5, com=[0.3, 0, 0], inertia=np.eye(3) * 0.08),
                        ra.Link(a=1.0, joint="revolute", mass=1.3, com=[0.35, 0, 0], inertia=np.eye(3) * 1e-3)],
                       gravity=GRAVITY_IN_PLANE)
    result = identify.fit(nominal, log)
    ols = result.standard_from_base(result.ols)
    assert not all(_link_validates(ols[10 * i:10 * i + 10]) for i in range(2))
    consistent = np.array([result.consistent.standard[name] for name in nominal.parameter_names])
    assert all(_link_validates(consistent[10 * i:10 * i + 10]) for i in range(2))
    for link in result.consistent.model.links:
        ra.Link(mass=float(link.mass), com=np.asarray(link.com), inertia=np.asarray(link.inertia))
    # Consistency costs little: the constrained optimum is within 0.1% of the unconstrained cost.
    assert result.consistent.success
    assert result.consistent.cost_unconstrained <= result.consistent.cost < 1.001 * result.consistent.cost_unconstrained


def test_log_cholesky_round_trip_and_physicality():
    rng = np.random.default_rng(3)
    for _ in range(5):
        theta = rng.normal(size=10)
        pi = np.asarray(identify.log_cholesky_to_inertial(theta))
        assert identify.body_is_physical(pi) and _link_validates(pi)
        assert np.allclose(identify.inertial_to_log_cholesky(pi), theta, atol=1e-9)


def test_rank_deficient_data_name_the_unexcited_combinations():
    # In the horizontal plane with joint 1 held still, ZZ1 + a1^2 m2 never acts (it multiplies
    # qdd1 only); joint 2's torque is still measured, so the other three stay identifiable.
    arm = planar_arm(gravity=(0.0, 0.0, -9.81))
    log, _ = simulated_log(arm, [[(0.0, 0.0)], EXCITING[1]], duration=10.0, q_noise=0.0)
    with pytest.raises(identify.IdentificationError, match=r"do not excite 1 base-parameter .*\*Izz_1\+m_2"):
        identify.fit(arm, log, consistent=False)


def test_log_errors_name_columns_and_sizes(tmp_path):
    arm = planar_arm()
    log, _ = simulated_log(arm, duration=2.0)
    with pytest.raises(identify.LogError, match=r"\['tau_q2'\]"):
        identify.fit(arm, log.drop(columns=["tau_q2"]))
    with pytest.raises(identify.LogError, match="50 samples"):
        identify.fit(arm, log.iloc[:50])
    (tmp_path / "log.xlsx").write_text("x")
    with pytest.raises(identify.LogError, match="unknown format"):
        identify.fit(arm, tmp_path / "log.xlsx")
    with pytest.raises(identify.LogError, match="does not exist"):
        identify.fit(arm, tmp_path / "missing.csv")


def test_csv_parquet_and_numbered_columns_read_the_same(tmp_path):
    arm = planar_arm()
    log, _ = simulated_log(arm, duration=4.0)
    log.to_csv(tmp_path / "log.csv", index=False)
    log.to_parquet(tmp_path / "log.parquet")
    numbered = log.rename(columns=lambda c: c.replace("_q", "_"))
    loaded = [identify.load_log(source, arm.coordinate_names)
              for source in (log, tmp_path / "log.csv", tmp_path / "log.parquet", numbered)]
    for other in loaded[1:]:
        assert np.allclose(other.q, loaded[0].q, rtol=1e-11) and np.allclose(other.tau, loaded[0].tau, rtol=1e-11)


# -- command line ------------------------------------------------------------------------------


def _identify(argv):
    parser = argparse.ArgumentParser()
    identify_command.register(parser.add_subparsers(dest="command"))
    args = parser.parse_args(["identify", *argv])
    return args.handler(args)


def test_cli_writes_parameters_validation_and_snippet(tmp_path):
    model = ra.sam.simple_parameter_model(ra.sam.TABLE_4_1_TRUE)
    t = np.arange(0.0, 8.0, 1e-3)
    spec = [[(0.6, 0.0), (0.3, 1.0)], [(0.4, 0.5), (0.2, 1.5)]]
    q, qd, qdd = (fourier(spec, t, k) for k in range(3))
    q, qd, qdd = q + [0, 1.2], qd, qdd
    tau = np.asarray(ra.inverse_dynamics(model, q, qd, qdd))
    frame = pd.DataFrame({"t": t, **{f"{p}_{name}": x[:, j] for p, x in (("q", q), ("qd", qd), ("qdd", qdd), ("tau", tau))
                                      for j, name in enumerate(model.coordinate_names)}})
    frame.to_csv(tmp_path / "log.csv", index=False)
    assert _identify(["--model", "sam-simple", "--data", str(tmp_path / "log.csv"), "--out", str(tmp_path / "out")]) == 0
    data = json.loads((tmp_path / "out" / "parameters.json").read_text())
    values = {row["name"]: row["value"] for row in data["base_parameters"]}
    P = ra.sam.simple_parameters(ra.sam.TABLE_4_1_TRUE)
    assert values["Izz1+Iyy2+m1*Lc1^2"] == pytest.approx(P[0] + P[1], rel=1e-4)
    assert values["m2+m3"] == pytest.approx(P[2] + P[3], rel=1e-4)
    validation = (tmp_path / "out" / "validation.md").read_text()
    assert "Held-out samples" in validation
    assert "| theta1 (q1) |" in validation and "| x (q2) |" in validation   # the SAM's log names
    assert (tmp_path / "out" / "validation.png").stat().st_size > 1000
    import tomllib

    snippet = tomllib.loads((tmp_path / "out" / "nominal.toml").read_text())
    nominal = {**ra.sam.TABLE_4_2_ESTIMATED, **snippet["controllers"]["parameters"]}
    assert ra.sam.simple_parameters(nominal)[[0, 1]].sum() == pytest.approx(P[0] + P[1], rel=1e-4)
    assert ra.sam.simple_parameters(nominal)[[2, 3]].sum() == pytest.approx(P[2] + P[3], rel=1e-4)


def test_cli_bad_input_exits_2(tmp_path, monkeypatch, capsys):
    import robotadapt.cli as cli

    (tmp_path / "log.csv").write_text("t,q_q1\n0,0\n")
    assert cli.main(["identify", "--model", "sam-simple", "--data", str(tmp_path / "log.csv"),
                     "--out", str(tmp_path / "out")]) == 2
    assert "tau_q1" in capsys.readouterr().err
    assert cli.main(["identify", "--model", "puma", "--data", "x.csv", "--out", str(tmp_path)]) == 2


@pytest.mark.slow
def test_cli_on_a_simulator_csv_and_netcdf_log(tmp_path, monkeypatch):
    import closed_loop as cl
    import robotadapt.cli as cli
    from robotadapt.control import ComputedTorque
    from robotadapt.sim.export import write_csv, write_netcdf

    plant = ra.sam.simple_parameter_model(ra.sam.TABLE_4_1_TRUE)
    result = cl.run(plant, ComputedTorque(plant, cl.KP, cl.KV), cl.exciting_reference())
    write_csv(result, tmp_path / "run.csv")
    write_netcdf(result, tmp_path / "run.nc")
    P = ra.sam.simple_parameters(ra.sam.TABLE_4_1_TRUE)
    for name in ("run.csv", "run.nc"):
        out = tmp_path / name.replace(".", "_")
        assert cli.main(["identify", "--model", "sam-simple", "--data", str(tmp_path / name), "--out", str(out)]) == 0
        rows = {row["name"]: row for row in json.loads((out / "parameters.json").read_text())["base_parameters"]}
        for key, value in (("Izz1+Iyy2+m1*Lc1^2", P[0] + P[1]), ("m2+m3", P[2] + P[3])):
            assert rows[key]["value"] == pytest.approx(value, rel=1e-3)


# -- excitation --------------------------------------------------------------------------------


def _fixed_excitation():
    rng = np.random.default_rng(5)
    return identify.Excitation(offset=np.array([0.1, 1.2]), a=rng.normal(size=(2, 3)), b=rng.normal(size=(2, 3)),
                               frequency=0.2, criterion="condition", value=0.0, condition_number=1.0,
                               initial_condition_number=1.0, max_limit_ratio={}, success=True, message="")


def test_excitation_series_is_a_sinusoids_reference_with_consistent_derivatives(tmp_path):
    excitation = _fixed_excitation()
    played = excitation.trajectory(duration=5.0, dt=1e-3)
    # Oracle 1: the project's sinusoids generator from the amplitude/phase form.
    reference = ra.reference.sinusoids(**excitation.sinusoids(), duration=5.0, dt=1e-3)
    for field in ("q", "qd", "qdd"):
        assert np.allclose(getattr(played, field), getattr(reference, field), atol=1e-12)
    # Oracle 2: central differences of q and qd.
    q, qd, qdd = (np.asarray(x) for x in (played.q, played.qd, played.qdd))
    assert np.allclose(np.gradient(q, 1e-3, axis=0)[1:-1], qd[1:-1], atol=1e-5)
    assert np.allclose(np.gradient(qd, 1e-3, axis=0)[1:-1], qdd[1:-1], atol=1e-4)
    # Periodic: one period later the state repeats.
    assert np.allclose(excitation.sample([0.3])[0], excitation.sample([0.3 + excitation.period])[0], atol=1e-12)
    import tomllib

    table = tomllib.loads(excitation.reference_toml())["reference"]
    assert table["kind"] == "sinusoids" and np.allclose(table["amplitude"], excitation.sinusoids()["amplitude"])
    excitation.write_csv(tmp_path / "excitation.csv", ("theta1", "x"), duration=2.0, dt=1e-2)
    frame = pd.read_csv(tmp_path / "excitation.csv")
    assert list(frame.columns)[:3] == ["t", "q_theta1", "q_x"]
    assert np.allclose(frame["q_x"], np.asarray(excitation.trajectory(2.0, 1e-2).q)[:, 1], atol=1e-10)


@pytest.mark.slow
def test_optimised_excitation_lowers_the_condition_number_within_limits():
    arm = planar_arm()
    lower, upper, velocity, effort = np.array([-1.5, -1.0]), np.array([1.5, 1.2]), np.array([2.0, 2.0]), np.array([30.0, 10.0])
    excitation = identify.excitation(arm, harmonics=3, lower=lower, upper=upper, velocity=velocity, effort=effort,
                                     n_samples=50, maxiter=40)
    # Independent check on a grid unrelated to the optimisation's samples.
    t = np.linspace(0.0, excitation.period, 1777)
    q, qd, qdd = excitation.sample(t)
    assert np.all(q >= lower - 1e-9) and np.all(q <= upper + 1e-9) and np.all(np.abs(qd) <= velocity + 1e-9)
    tau = np.asarray(ra.inverse_dynamics(arm, q, qd, qdd))
    assert np.all(np.abs(tau) <= effort * 1.02)
    W = identify.base_parameters(arm).regressor(ra.regressor(arm, q, qd, qdd)).reshape(-1, 6)
    condition = np.linalg.cond(W / np.linalg.norm(W, axis=0))
    assert condition == pytest.approx(excitation.condition_number, rel=0.05)
    assert condition < 0.6 * excitation.initial_condition_number


# -- payload -----------------------------------------------------------------------------------


def _arm_with_payload(mass, com=(0.1, 0.05, 0.0)):
    links = [ra.Link(joint="revolute", mass=2.0, com=[0.4, 0.0, 0.0], inertia=np.eye(3) * 0.1),
             ra.Link(a=1.0, joint="revolute", mass=1.0, com=[0.3, 0.0, 0.0], inertia=np.eye(3) * 0.05),
             ra.Link(a=1.0, joint="fixed", mass=mass, com=com, inertia=np.eye(3) * 0.01 * mass, name="payload")]
    return ra.Chain(links, gravity=GRAVITY_IN_PLANE)


@pytest.mark.slow
def test_payload_mass_and_com_within_three_standard_errors():
    before, _ = simulated_log(_arm_with_payload(0.0), seed=1)
    after, _ = simulated_log(_arm_with_payload(3.0), seed=2)
    result = identify.payload(_arm_with_payload(0.0), before, after)
    # In the plane: m, mx, my and Izz of the payload are identifiable on their own, mz is not.
    assert result.base_parameters.names == ["m_payload", "mx_payload", "my_payload", "Izz_payload"]
    assert abs(result.mass - 3.0) < 3 * result.mass_std < 0.05
    assert np.all(np.abs(result.com[:2] - [0.1, 0.05]) < 3 * result.com_std[:2])
    assert np.isnan(result.com[2])
    # Izz about the payload frame's origin: 0.03 + 3 (0.1^2 + 0.05^2) by the parallel-axis theorem.
    assert abs(result.base["Izz_payload"] - 0.0675) < 3 * result.std_error["Izz_payload"]


def test_payload_from_estimates_and_split_log():
    t = np.arange(0.0, 4.0, 0.01)
    frame = pd.DataFrame({"t": t, "estimate_m3": np.where(t < 2.0, 10.0, 225.0) + 0.1 * np.sin(7 * t)})
    change, spread = identify.payload_from_estimates(frame, "m3", (1.0, 1.9), (3.0, 4.0))
    assert change == pytest.approx(215.0, abs=0.2) and 0.05 < spread < 0.15
    before, after = identify.split_log(frame, 2.0, margin=0.1)
    assert before["t"].max() < 1.9 and after["t"].min() > 2.1
    with pytest.raises(identify.LogError, match="empty side"):
        identify.split_log(frame, 10.0)


# -- the SAM mismatch study --------------------------------------------------------------------


@pytest.mark.slow
def test_sam_mismatch_residual_is_the_plants_gravity_force(tmp_path):
    study = sam_mismatch.mismatch_study()
    # Oracle: the plant's own gravity force on x from its Newton-Euler recursion.
    assert np.corrcoef(study.residual_x, study.plant_gravity_x)[0, 1] > 0.99
    assert np.max(np.abs(study.residual_x - study.plant_gravity_x)) < 0.1 * np.max(np.abs(study.plant_gravity_x))
    # No parameter of the simple model absorbs it; the gravity column does.
    assert study.rms_x["simple"] > 0.9 * study.rms_x["measured"]
    assert study.rms_x["augmented"] < 0.05 * study.rms_x["simple"]
    theta_g = study.tables["Table 4.1 true"]["theta_g"]
    assert study.augmented.base["theta_g"] == pytest.approx(theta_g, rel=0.02)
    study.plot(tmp_path / "residual.png")
    assert (tmp_path / "residual.png").stat().st_size > 1000
    assert "| identified (augmented) |" in study.to_markdown()


def test_cli_base_prints_the_sums_of_eq_2_9(capsys):
    assert _identify(["--model", "sam-simple-chain", "--base"]) == 0
    out = capsys.readouterr().out
    assert out.startswith("4 base parameters of sam-simple-chain")
    assert "Iyy2 + Izz1 + Lc1**2*m1" in out and "m2 + m3" in out


def test_derive_base_prints_the_thesis_combinations(capsys):
    """``robotadapt derive sam-simple --base``: eq 2.9's two identifiable combinations, in the thesis's symbols."""
    import sympy as sp

    import robotadapt.cli as cli

    assert cli.main(["derive", "sam-simple", "--base"]) == 0
    lines = [line.strip() for line in capsys.readouterr().out.splitlines()[1:]]
    Iyy2, Izz1, Lc1, m1, m2, m3 = sp.symbols("Iyy2 Izz1 Lc1 m1 m2 m3")
    printed = [sp.sympify(line.split(". ", 1)[1].split("    [")[0]) for line in lines]
    assert [e for e in printed if e != 0] == [Iyy2 + Izz1 + Lc1**2 * m1, m2 + m3]
    assert cli.main(["derive", "--builtin", "planar_2r", "--base"]) == 0
    header = capsys.readouterr().out.splitlines()[0]
    assert header.startswith(f"{ra.identify.base_parameters(ra.robot('planar_2r')).count} base parameters of planar_2r")


def test_mismatch_needs_the_sam_simple_model_and_an_output(capsys):
    import robotadapt.cli as cli

    assert cli.main(["identify", "--model", "planar_2r", "--mismatch", "--out", "x"]) == 2
    assert "the model 'planar_2r' has no mismatch study; use it with --model sam-simple" in capsys.readouterr().err
    assert cli.main(["identify", "--model", "sam-simple", "--mismatch"]) == 2
    assert "--mismatch needs --out DIR" in capsys.readouterr().err


@pytest.mark.slow
def test_mismatch_study_from_the_command_line(tmp_path):
    """The simple model's residual on x is the plant's gravity force; the gravity column removes it."""
    import json

    import robotadapt.cli as cli

    assert cli.main(["identify", "--model", "sam-simple", "--mismatch", "--out", str(tmp_path)]) == 0
    study = json.loads((tmp_path / "mismatch.json").read_text())
    residual, gravity = np.array(study["residual_x_N"]), np.array(study["plant_gravity_x_N"])
    assert np.corrcoef(residual, gravity)[0, 1] > 0.99
    assert study["rms_x_N"]["augmented"] < 0.05 * study["rms_x_N"]["simple"]
    assert (tmp_path / "mismatch.png").stat().st_size > 0 and "![residual" in (tmp_path / "mismatch.md").read_text()


@pytest.mark.slow
def test_identified_from_a_run_log_computed_torque_tracks_better_than_table_4_2(tmp_path):
    """Issue 12: `robotadapt run` -> `robotadapt identify` on its log -> the scenario with the identified values.

    With the augmented model (gravity column) the identified parameters track better than Table
    4.2's; the plain simple model's fit from the same closed-loop log is not physical (a negative
    Izz1 that nominal.toml warns about and the scenario refuses).
    """
    import tomllib

    import robotadapt.cli as cli

    def max_error(out, controller):
        return json.loads((out / "metrics.json").read_text())["runs"][controller]["max_cartesian_error_m"]

    base = tmp_path / "table-4.2"
    assert cli.main(["run", "thesis-case2", "--out", str(base), "--no-report", "--no-progress", "--quiet"]) == 0
    log = base / "timeseries" / "thesis-case2" / "computed_torque.csv"
    assert cli.main(["identify", "--model", "sam-simple-augmented", "--data", str(log),
                     "--out", str(tmp_path / "augmented")]) == 0
    snippet = tomllib.loads((tmp_path / "augmented" / "nominal.toml").read_text())
    assert snippet["parameter_set"] == "table-4.2-estimated"
    overrides = [f"controllers[1].parameters.{name}={value!r}" for name, value in snippet["controllers"]["parameters"].items()]
    overrides.append(f"controllers[1].gravity_nominal={snippet['gravity_nominal']!r}")
    identified = tmp_path / "identified"
    assert cli.main(["run", "thesis-case2", "--out", str(identified), "--no-report", "--no-progress", "--quiet",
                     *(item for override in overrides for item in ("--set", override))]) == 0
    before, after = max_error(base, "computed_torque_augmented"), max_error(identified, "computed_torque_augmented")
    assert after < 0.5 * before, (before, after)     # measured: 0.0569 -> 0.0123 m
    assert max_error(identified, "computed_torque") == max_error(base, "computed_torque")   # untouched

    assert cli.main(["identify", "--model", "sam-simple", "--data", str(log), "--out", str(tmp_path / "simple")]) == 0
    assert "WARNING: a negative value" in (tmp_path / "simple" / "nominal.toml").read_text()
