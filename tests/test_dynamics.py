"""Newton-Euler and the terms derived from it, against an independent Lagrangian and identities.

The oracle (``tests/oracles.py``) builds its own 4x4 DH kinematics and the Lagrangian
``T - U`` and takes the Euler-Lagrange equations by autodiff; nothing of the library's
recursion is shared.
"""

from __future__ import annotations

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
import pytest

import oracles
import robotadapt as ra
from oracles import compare

RANDOM_SEEDS = range(12)
N_STATES = 16


def _states(robot, seed, count=N_STATES):
    return oracles.random_state(robot, np.random.default_rng(1000 + seed), (count,))


# --------------------------------------------------------------------------------------
# Newton-Euler vs Lagrange
# --------------------------------------------------------------------------------------


@pytest.mark.parametrize("seed", RANDOM_SEEDS)
def test_rnea_matches_lagrange_on_random_chains(random_robot, seed):
    robot, chain = random_robot(seed)
    q, qd, qdd = _states(robot, seed)
    compare("rnea vs Lagrange (random chains)", ra.rnea(chain, q, qd, qdd),
            oracles.robot_lagrange_id(robot, q, qd, qdd), rtol=1e-11)


def test_random_chains_cover_every_joint_kind_and_size():
    robots = [oracles.random_robot(seed) for seed in RANDOM_SEEDS]
    kinds = {kind for robot in robots for kind in robot.kinds}
    assert kinds == {"revolute", "prismatic", "fixed"}
    assert {len(robot.kinds) for robot in robots} >= {2, 3, 4, 5, 6}


@pytest.mark.parametrize("which", ["simple", "complex"])
def test_rnea_matches_lagrange_on_sam_chains(which, full_params):
    # Table 4.1 true values plus nonzero Ixx and a payload inertia.
    robot = (oracles.sam_simple_robot if which == "simple" else oracles.sam_complex_robot)(full_params)
    chain = (ra.sam.simple_chain if which == "simple" else ra.sam.complex_chain)(full_params)
    q, qd, qdd = _states(robot, 7)
    if which == "simple":
        q[:, 1] = np.abs(q[:, 1])  # a radial extension d2
    compare(f"rnea vs Lagrange (SAM {which})", ra.rnea(chain, q, qd, qdd),
            oracles.robot_lagrange_id(robot, q, qd, qdd), rtol=1e-11)


@pytest.mark.parametrize("seed", [3])
def test_mass_coriolis_gravity_match_lagrange(random_robot, seed):
    robot, chain = random_robot(seed)
    q, qd, _ = _states(robot, seed)
    m, v, g = oracles.robot_lagrange_mvg(robot, q, qd)
    got_m, got_v, got_g = ra.mvg(chain, q, qd)
    compare("M vs Lagrange d2L/dqd2", got_m, m, rtol=1e-11)
    compare("V vs Lagrange", got_v, v, rtol=1e-11)
    compare("G vs dU/dq", got_g, g, rtol=1e-11)


def test_mass_coriolis_gravity_match_lagrange_on_complex_sam(complex_chain_full, full_params):
    robot = oracles.sam_complex_robot(full_params)
    q, qd, _ = _states(robot, 11)
    m, v, g = oracles.robot_lagrange_mvg(robot, q, qd)
    got_m, got_v, got_g = ra.mvg(complex_chain_full, q, qd)
    compare("M vs Lagrange d2L/dqd2", got_m, m, rtol=1e-11)
    compare("V vs Lagrange", got_v, v, rtol=1e-11)
    compare("G vs dU/dq", got_g, g, rtol=1e-11)


def test_lagrange_oracle_is_sensitive_to_a_wrong_model(random_robot):
    """The oracle comparison can fail: a 1% heavier link is detected."""
    robot, chain = random_robot(4)
    heavier = robot._replace(mass=robot.mass * np.where(np.arange(len(robot.kinds)) == len(robot.kinds) - 1,
                                                        1.01, 1.0))
    q, qd, qdd = _states(robot, 4)
    error = np.max(np.abs(np.asarray(ra.rnea(chain, q, qd, qdd)) - oracles.robot_lagrange_id(heavier, q, qd, qdd)))
    assert error > 1e-3


# --------------------------------------------------------------------------------------
# Identities
# --------------------------------------------------------------------------------------


@pytest.mark.parametrize("seed", [1])
def test_regressor_times_parameters_is_rnea(random_robot, seed):
    robot, chain = random_robot(seed)
    q, qd, qdd = _states(robot, seed)
    y = ra.regressor(chain, q, qd, qdd)
    assert y.shape == (N_STATES, robot.n_dof, 10 * len(robot.kinds))
    compare("regressor . pi vs rnea", y @ ra.inertial_parameters(chain), ra.rnea(chain, q, qd, qdd), rtol=1e-12)
    # And against the Lagrangian with other, random parameters: Y does not depend on pi.
    other = oracles.random_robot(seed + 100, len(robot.kinds))._replace(kinds=robot.kinds, dh=robot.dh,
                                                                        gravity=robot.gravity)
    compare("regressor . pi vs Lagrange", y @ ra.inertial_parameters(other.to_chain()),
            oracles.robot_lagrange_id(other, q, qd, qdd), rtol=1e-11)


def test_linear_parameter_model_on_random_affine_map(random_robot):
    robot, chain = random_robot(8)
    rng = np.random.default_rng(8)
    n_base = 10 * len(robot.kinds)
    matrix, offset = rng.normal(size=(n_base, 3)), rng.normal(size=n_base)
    model = ra.LinearParameterModel.from_function(chain, ["a", "b", "c"], [0.5, -1.0, 2.0],
                                                  lambda p: jnp.asarray(matrix) @ p + jnp.asarray(offset))
    q, qd, qdd = _states(robot, 8)
    p = np.array([1.5, 0.25, -0.75])
    y_p = ra.regressor(model, q, qd, qdd)
    assert y_p.shape == (N_STATES, robot.n_dof, 3)
    expected = ra.inverse_dynamics(chain, q, qd, qdd, params=matrix @ p + offset)
    compare("Y_p p + tau_0 vs inverse dynamics", y_p @ p + ra.regressor_offset(model, q, qd, qdd), expected)
    compare("Y_p p + tau_0 vs inverse dynamics", ra.inverse_dynamics(model, q, qd, qdd, params=p), expected)


@pytest.mark.parametrize("seed", [0, 9])
def test_mass_matrix_is_symmetric_positive_definite(random_robot, seed):
    robot, chain = random_robot(seed)
    q, _, _ = _states(robot, seed)
    m = np.asarray(ra.mass_matrix(chain, q))
    compare("M - M^T", m, np.swapaxes(m, -1, -2), rtol=1e-13)
    assert np.all(np.linalg.eigvalsh(m) > 0)


def test_sam_mass_matrices_are_positive_definite(simple_chain, complex_chain):
    rng = np.random.default_rng(3)
    for chain in (simple_chain, complex_chain):
        q = rng.uniform(-np.pi, np.pi, (N_STATES, chain.n_dof))
        if chain is simple_chain:
            q[:, 1] = rng.uniform(0.3, 2.0, N_STATES)
        m = np.asarray(ra.mass_matrix(chain, q))
        np.testing.assert_allclose(m, np.swapaxes(m, -1, -2), atol=1e-12)
        assert np.all(np.linalg.eigvalsh(m) > 0)


def _christoffel_checks(chain, q, qd):
    """C from the Christoffel symbols of M (autodiff of the library's M): an independent route to V."""

    @jax.jit
    def terms(q, qd):
        def one(q, qd):
            c, mdot = oracles.christoffel_matrix(lambda x: ra.mass_matrix(chain, x), q, qd)
            return c, mdot, ra.coriolis_vector(chain, q, qd)

        return jax.vmap(one)(q, qd)

    c, mdot, v = (np.asarray(x) for x in terms(jnp.asarray(q), jnp.asarray(qd)))
    compare("V vs Christoffel C qd", v, np.einsum("kij,kj->ki", c, qd), rtol=1e-11)
    # Energy balance with the library's V: qd^T (Mdot - 2C) qd = qd^T Mdot qd - 2 qd^T V = 0.
    compare("qd^T Mdot qd vs 2 qd^T V", np.einsum("ki,kij,kj->k", qd, mdot, qd), 2.0 * np.einsum("ki,ki->k", qd, v),
            rtol=1e-11)
    # Full skewness (given the Christoffel form this holds exactly when M is symmetric).
    skew = mdot - 2.0 * c
    compare("Mdot - 2C skew", skew, -np.swapaxes(skew, -1, -2), rtol=1e-11)


def test_christoffel_on_complex_sam(complex_chain_full):
    q, qd, _ = _states(oracles.sam_complex_robot({}), 5)
    _christoffel_checks(complex_chain_full, q, qd)


@pytest.mark.parametrize("seed", [3, 10])
def test_forward_dynamics_inverts_rnea(random_robot, seed):
    robot, chain = random_robot(seed)
    q, qd, qdd = _states(robot, seed)
    tau = ra.rnea(chain, q, qd, qdd)
    compare("forward_dynamics(rnea) vs qdd", ra.forward_dynamics(chain, q, qd, tau), qdd, rtol=1e-9)


def _rk4_energy_drift(chain, robot, q0, qd0, dt, steps):
    """Integrate the unforced chain with classical RK4; return (max |E - E0|, max T).

    The energies are the oracle's own ``T`` and ``T + U``; the acceleration is the library's forward dynamics.
    The four stages run as a scan over the Butcher coefficients, so the dynamics are traced once.
    """
    n = chain.n_dof

    def rate(state):
        q, qd = state[:n], state[n:]
        return jnp.concatenate([qd, ra.forward_dynamics(chain, q, qd, jnp.zeros(n))])

    def step(state, _):
        def stage(carry, coefficients):
            k, total = carry
            along, weight = coefficients
            k = rate(state + along * dt * k)
            return (k, total + weight * k), None

        zero = jnp.zeros_like(state)
        (_, total), _ = jax.lax.scan(stage, (zero, zero), (jnp.array([0.0, 0.5, 0.5, 1.0]),
                                                           jnp.array([1.0, 2.0, 2.0, 1.0])))
        state = state + dt / 6.0 * total
        return state, state

    start = jnp.concatenate([jnp.asarray(q0), jnp.asarray(qd0)])
    _, states = jax.jit(lambda s: jax.lax.scan(step, s, None, length=steps))(start)
    states = np.concatenate([np.asarray(start)[None], np.asarray(states)])
    kinetic, energy = oracles.robot_energy(robot, states[:, :n], states[:, n:])
    return float(np.max(np.abs(energy - energy[0]))), float(np.max(kinetic))


def test_unforced_chain_conserves_energy(complex_chain_full, full_params):
    """The 3R SAM arm with full inertias, released under gravity with tau = 0."""
    robot, chain = oracles.sam_complex_robot(full_params), complex_chain_full
    rng = np.random.default_rng(0)
    q0, qd0 = rng.uniform(-1, 1, chain.n_dof), rng.uniform(-1, 1, chain.n_dof)
    drift, kinetic = _rk4_energy_drift(chain, robot, q0, qd0, dt=1e-3, steps=3000)
    assert kinetic > 1.0  # the chain really moves: 3 s of free fall and swinging
    compare("energy drift / max T, RK4 3 s (3R SAM)", drift, 0.0, atol=1e-7 * kinetic)


# --------------------------------------------------------------------------------------
# JAX behaviour
# --------------------------------------------------------------------------------------


_rnea_jit = eqx.filter_jit(ra.rnea)


def test_vmap_and_broadcasting_equal_a_python_loop(complex_chain_full):
    chain = complex_chain_full
    q, qd, qdd = _states(oracles.sam_complex_robot({}), 12)
    loop = np.stack([_rnea_jit(chain, a, b, c) for a, b, c in zip(q, qd, qdd)])
    vmapped = eqx.filter_jit(jax.vmap(ra.rnea, in_axes=(None, 0, 0, 0)))(chain, q, qd, qdd)
    compare("vmap / batch vs loop", vmapped, loop, rtol=1e-14)
    compare("vmap / batch vs loop", _rnea_jit(chain, q, qd, qdd), loop, rtol=1e-14)
    # Broadcasting: q of shape (4, 1, 3) against qd, qdd of shape (4, 3) gives (4, 4, 3).
    out = _rnea_jit(chain, q[:4, None, :], qd[:4], qdd[:4])
    assert out.shape == (4, 4, 3)
    nested = np.stack([np.stack([_rnea_jit(chain, q[i], qd[j], qdd[j]) for j in range(4)]) for i in range(4)])
    compare("vmap / batch vs loop", out, nested, rtol=1e-14)


def test_jit_gives_the_same_result(complex_chain_full):
    q, qd, qdd = _states(oracles.sam_complex_robot({}), 12)
    compare("jit vs eager", _rnea_jit(complex_chain_full, q, qd, qdd), ra.rnea(complex_chain_full, q, qd, qdd),
            rtol=1e-13)


def test_gradient_through_rnea_wrt_a_mass(complex_chain_full):
    """d tau / d m2 by jax.grad equals a central finite difference and the regressor chain rule."""
    q, qd, qdd = np.array([0.3, -0.4, -1.2]), np.array([0.5, -0.3, 0.8]), np.array([0.2, 1.0, -0.5])
    link = complex_chain_full.links[2]

    def torque_with_mass(mass):
        chain = eqx.tree_at(lambda c: c.links[2].mass, complex_chain_full, mass)
        return ra.rnea(chain, q, qd, qdd)

    @jax.jit
    def derivatives(mass):
        jac = jax.jacfwd(torque_with_mass)(mass)
        grad = jax.grad(lambda m: torque_with_mass(m)[1])(mass)
        dpi = jax.jacfwd(lambda m: ra.inertial_vector(m, link.com, link.inertia))(mass)
        y = ra.regressor(complex_chain_full, q, qd, qdd)[:, 20:30]
        h = 1e-4
        fd = (torque_with_mass(mass + h) - torque_with_mass(mass - h)) / (2 * h)
        return jac, grad, y @ dpi, fd

    jac, grad, chain_rule, fd = derivatives(float(link.mass))
    assert np.all(np.isfinite(jac)) and np.isfinite(grad) and np.all(np.abs(jac) > 0)
    compare("d tau/d m: grad vs finite difference", jac, fd, rtol=1e-8)
    compare("d tau/d m: grad vs finite difference", grad, fd[1], rtol=1e-8)
    # Chain rule through the inertial parameters: d pi / d m at fixed COM and COM inertia.
    compare("d tau/d m: grad vs regressor chain rule", jac, chain_rule, rtol=1e-12)


# --------------------------------------------------------------------------------------
# Kinematics
# --------------------------------------------------------------------------------------


@pytest.mark.parametrize("seed", [0, 1, 4, 11])
def test_forward_kinematics_matches_4x4_products(random_robot, seed):
    robot, chain = random_robot(seed)
    q, _, _ = _states(robot, seed)
    got = ra.forward_kinematics(chain, q)
    assert got.shape == (N_STATES, len(robot.kinds) + 1, 4, 4)
    np.testing.assert_array_equal(got[:, 0], np.broadcast_to(np.eye(4), (N_STATES, 4, 4)))
    compare("FK vs 4x4 DH products", got[:, 1:], np.stack([oracles.robot_frames(robot, x) for x in q]), rtol=1e-13)


def test_forward_kinematics_of_simple_sam_is_eq_2_5(simple_chain):
    rng = np.random.default_rng(1)
    for q in np.column_stack([rng.uniform(-np.pi, np.pi, 10), rng.uniform(0.3, 2.0, 10)]):
        compare("FK vs eq 2.5 / 2.10", ra.forward_kinematics(simple_chain, q)[3], oracles.eq_2_5(q, 1.372),
                rtol=1e-14)
    # Erratum 4: eq 2.5 as printed (entry (2,2) = +s1) is not a rotation.
    printed = oracles.eq_2_5([0.7, 1.0], 1.372)[:3, :3].copy()
    printed[1, 1] = np.sin(0.7)
    assert abs(np.linalg.det(printed) - 1.0) > 0.1


def test_forward_kinematics_of_complex_sam_is_eq_2_10(true_params):
    rng = np.random.default_rng(2)
    chain = ra.sam.complex_chain(true_params, L1=1.3, L2=1.7)
    for q in rng.uniform(-np.pi, np.pi, (10, 3)):
        compare("FK vs eq 2.5 / 2.10", ra.forward_kinematics(chain, q)[4], oracles.eq_2_10(q, 1.3, 1.7), rtol=1e-14)


@pytest.mark.parametrize("seed", [0, 2, 5, 9])
def test_geometric_jacobian_matches_autodiff_of_4x4_kinematics(random_robot, seed):
    robot, chain = random_robot(seed)
    rng = np.random.default_rng(seed)
    q = rng.uniform(-np.pi, np.pi, robot.n_dof)
    point = rng.uniform(-0.5, 0.5, 3)
    for frame in range(1, len(robot.kinds) + 1):
        compare("Jacobian vs autodiff of 4x4 FK", ra.geometric_jacobian(chain, q, frame=frame, point=point),
                oracles.point_jacobian(robot, q, frame, point), rtol=1e-12)
    # A central finite difference of the end point's position agrees too.
    h = 1e-6

    def end_point(x):
        transform = np.asarray(oracles.robot_frames(robot, x)[-1])
        return transform[:3, :3] @ point + transform[:3, 3]

    fd = np.column_stack([(end_point(q + h * e) - end_point(q - h * e)) / (2 * h) for e in np.eye(robot.n_dof)])
    compare("Jacobian vs finite differences", ra.geometric_jacobian(chain, q, point=point)[:3], fd, rtol=1e-8)


def test_geometric_jacobian_of_simple_sam_is_eq_4_6(simple_chain):
    rng = np.random.default_rng(6)
    for q in np.column_stack([rng.uniform(-np.pi, np.pi, 10), rng.uniform(0.3, 2.0, 10)]):
        jac = ra.geometric_jacobian(simple_chain, q)
        compare("Jacobian vs eq 4.6", jac[:2], oracles.eq_4_6(q), rtol=1e-14)
        np.testing.assert_allclose(jac[2], 0.0, atol=1e-15)  # no vertical motion
        np.testing.assert_allclose(jac[3:], [[0, 0], [0, 0], [1, 0]], atol=1e-15)  # spin about z0


def test_geometric_jacobian_batches(random_robot):
    robot, chain = random_robot(3)
    q, _, _ = _states(robot, 3)
    batched = ra.geometric_jacobian(chain, q, frame=2)
    assert batched.shape == (N_STATES, 6, robot.n_dof)
    compare("vmap / batch vs loop", batched, np.stack([ra.geometric_jacobian(chain, x, frame=2) for x in q]),
            rtol=1e-14)
