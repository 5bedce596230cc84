"""Adaptive control: the thesis's law (Spong-Ortega, eqs 3.21-3.27), Craig's, the adaptation law's
robust modifications, augmented models, and the divergence the thesis's loop can show.

The matched-structure runs put the simple RP chain (Table 4.1 "True") under a controller whose
model is eq 3.28 with wrong parameters; the identifiable combinations are P0 + P1 and P2 + P3
(eq 3.29 has equal columns), and the Lyapunov function is eq 3.14 with P, Q of eq 3.13.
Closed-loop runs go through ``closed_loop.run`` so one compiled loop per controller type serves
the module.
"""

from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np
import pytest

import closed_loop as cl
import oracles
import robotadapt as ra
from robotadapt.control import (
    AdaptationLaw,
    CraigAdaptive,
    SpongOrtegaAdaptive,
    adaptation_gains,
    lyapunov_function,
    lyapunov_matrices,
)
from robotadapt.errors import ModelError, SimulationError
from robotadapt.model.augmented import AugmentedModel, BasisTerm, constant_force, coulomb_friction, viscous_friction
from robotadapt.sim import MeasurementNoise, payload_schedule

P_TRUE = cl.P_TRUE
PAIRS = ((0, 1), (2, 3))


@pytest.fixture(scope="module")
def plant():
    return ra.sam.simple_chain(cl.TRUE)


@pytest.fixture(scope="module")
def model():
    """Eq 3.28 at Table 4.1 "Estimated": P_o = [80, 172.8, 25, 10]."""
    return ra.sam.simple_parameter_model()


@pytest.fixture(scope="module")
def reference():
    return cl.exciting_reference()


@pytest.fixture(scope="module")
def gamma(model, reference):
    """Diagonal Gamma for a 0.5 s convergence time constant (gains.adaptation_gains on M_o^-1 Y)."""
    def u(q, qd, qdd):  # M_o^-1 Y (eq 3.26)
        return jnp.linalg.solve(ra.mass_matrix(model, q), ra.regressor(model, q, qd, qdd))

    u = jax.jit(jax.vmap(u))
    samples = np.asarray(u(reference.q, reference.qd, reference.qdd))
    return np.asarray(adaptation_gains(samples, cl.DT, cl.KP, cl.KV, [cl.PSI] * 2, time_constant=0.5).gamma)


@pytest.fixture(scope="module")
def lyapunov():
    return lyapunov_matrices(cl.KP, cl.KV, [cl.PSI] * 2)


def lyapunov_values(result, lyapunov, gamma, truth=P_TRUE):
    """V = X^T P X + Phi^T Gamma^-1 Phi (eq 3.14) at every sample, X = [E, Ed], Phi = P - P_hat."""
    X = np.concatenate([np.asarray(result.error), np.asarray(result.velocity_error)], axis=1)
    return np.asarray(lyapunov_function(lyapunov.P, gamma, X, truth - np.asarray(result.estimates))), X


def unidentifiable_part(phi0, gamma):
    """The share of Phi^T Gamma^-1 Phi along eq 3.29's null directions (P0 - P1, P2 - P3), which adaptation
    cannot change when each pair has one gain: sum over pairs (Phi_a - Phi_b)^2 / (2 gamma)."""
    return sum((phi0[a] - phi0[b]) ** 2 / (2 * gamma[a]) for a, b in PAIRS)


def assert_lyapunov_behaviour(result, lyapunov, gamma, label):
    V, X = lyapunov_values(result, lyapunov, gamma)
    rise = np.max(V - np.minimum.accumulate(V))  # the largest climb above any earlier value
    oracles.compare(f"{label}: rise of V above its running minimum (eq 3.17)", rise / V[0], 0.0, atol=1e-3)
    # V tends to what adaptation cannot remove (the null directions of eq 3.29's equal columns).
    floor = unidentifiable_part(P_TRUE - np.asarray(result.estimates)[0], gamma)
    oracles.compare(f"{label}: final V vs its unidentifiable part", V[-1], floor, rtol=0, atol=5e-3 * floor)
    assert V[0] > 1.5 * V[-1], "adaptation must remove the identifiable part of V"
    # Integrated eq 3.17: V(t) + int_0^t X^T Q X = V(0), up to the sampled-data O(dt) error.
    dissipation = np.einsum("ki,ij,kj->k", X, lyapunov.Q, X)
    dissipated = np.concatenate([[0.0], np.cumsum(0.5 * (dissipation[1:] + dissipation[:-1])) * cl.DT])
    oracles.compare(f"{label}: V + int X^T Q X vs V(0)", V + dissipated, np.full_like(V, V[0]), rtol=0,
                    atol=0.05 * V[0])


def assert_identifiable_combinations_converge(result, rtol_inertia, rtol_mass):
    final = np.asarray(result.estimates)[-1000:].mean(axis=0)  # the last second, free of ripple
    for (a, b), rtol in zip(PAIRS, (rtol_inertia, rtol_mass)):
        truth = P_TRUE[a] + P_TRUE[b]
        oracles.compare(f"estimate of P{a} + P{b}", final[a] + final[b], truth, rtol=0, atol=rtol * truth)
    # Equal columns and equal gains move both members of a pair alike: their difference never changes.
    estimates = np.asarray(result.estimates)
    for a, b in PAIRS:
        np.testing.assert_allclose(estimates[:, a] - estimates[:, b], estimates[0, a] - estimates[0, b], atol=1e-9)


# ---------------------------------------------------------------------------------------------
# the thesis's law on the matched structure


@pytest.fixture(scope="module")
def spong_ortega_run(plant, model, reference, gamma):
    return cl.run(plant, SpongOrtegaAdaptive(model, cl.KP, cl.KV, cl.PSI, AdaptationLaw(gamma)), reference)


def test_spong_ortega_lyapunov_function_never_increases(spong_ortega_run, lyapunov, gamma):
    assert_lyapunov_behaviour(spong_ortega_run, lyapunov, gamma, "Spong-Ortega")


def test_spong_ortega_estimates_converge_under_persistent_excitation(spong_ortega_run):
    """To the truth, up to the O(dt) bias of the one-sample-old acceleration in Y (0.8 % of P0 + P1 here)."""
    assert_identifiable_combinations_converge(spong_ortega_run, rtol_inertia=0.015, rtol_mass=0.005)
    error = np.abs(np.asarray(spong_ortega_run.error))
    assert np.all(error[-1000:].max(axis=0) < 0.02 * error.max(axis=0))


def test_payload_step_is_identified(plant, reference, gamma):
    """Thesis case 3 on the matched structure: 10 -> 225 kg at t = 1 s; Delta(m2 + m3) = 215 kg.

    The nominal model is Table 4.2's and the estimate starts at the truth; bounds on m2 and m3
    keep the mass-estimate error below the plant's mass (see the divergence test).
    """
    law = AdaptationLaw(gamma, lower=[1.0] * 4, upper=[1e3, 1e3, 150.0, 150.0])
    controller = SpongOrtegaAdaptive(ra.sam.simple_parameter_model(ra.sam.TABLE_4_2_ESTIMATED), cl.KP, cl.KV, cl.PSI,
                                     law, initial_estimate=P_TRUE)
    result = cl.run(plant, controller, reference, schedule=payload_schedule(plant, [(1.0, 225.0)]))
    change = ra.sim.parameter_change(result, {"m2": 1.0, "m3": 1.0}, 1.0)
    oracles.compare("payload step: Delta(m2 + m3) estimate vs 215 kg", change, 215.0, rtol=0, atol=0.02 * 215.0)
    # The payload is a point mass at the hand: it leaves P0 + P1 alone (up to the O(dt) bias, larger with the load).
    inertia = np.asarray(result.estimates)[-1000:, :2].sum(axis=1).mean()
    assert abs(inertia - (P_TRUE[0] + P_TRUE[1])) < 0.05 * (P_TRUE[0] + P_TRUE[1])


# ---------------------------------------------------------------------------------------------
# the divergence case and its cures


def too_heavy_start(model, **kwargs):
    """The thesis's law started with m2 = 250 kg: (m2 + m3 - P_o,2 - P_o,3) / (m2 + m3)_plant = 225 / 77.7 = 2.9."""
    start = np.array([80.0, 172.8, 250.0, 10.0])
    return SpongOrtegaAdaptive(model, cl.KP, cl.KV, cl.PSI, kwargs.pop("law"), initial_estimate=start, **kwargs)


def test_one_sample_old_acceleration_diverges_when_the_mass_error_exceeds_the_plant_mass(plant, model, reference,
                                                                                       gamma):
    """tau contains (M(P_hat) - M(P_o)) qdd_{k-1}, so qdd_k ~ M^-1 (M(P_hat) - M(P_o)) qdd_{k-1}: a loop gain > 1."""
    gain = (250.0 + 10.0 - 25.0 - 10.0) / (cl.TRUE["m2"] + cl.TRUE["m3"])
    assert gain > 2.5
    with pytest.raises(SimulationError, match=r"simulation stopped at t = 0\.0\d+ s: the plant state (became "
                                              r"non-finite|exceeded the divergence bound); state: q1 = .*, dq2/dt = "):
        cl.run(plant, too_heavy_start(model, law=AdaptationLaw(gamma)), reference, divergence_bound=100.0)
    result = cl.run(plant, too_heavy_start(model, law=AdaptationLaw(gamma)), reference, divergence_bound=100.0,
                    check=False)
    assert int(result.status) in (1, 3) and float(result.failure_time) < 0.05


def test_projection_keeps_the_same_case_bounded(plant, model, reference, gamma):
    """Bounds keeping the mass-estimate error below 60 % of the plant's mass; the start is projected after a sample."""
    lower, upper = np.array([1.0, 1.0, 1.0, 1.0]), np.array([500.0, 500.0, 60.0, 20.0])
    assert (upper[2] + upper[3] - 35.0) / (cl.TRUE["m2"] + cl.TRUE["m3"]) < 0.6
    result = cl.run(plant, too_heavy_start(model, law=AdaptationLaw(gamma, lower=lower, upper=upper)), reference,
                    divergence_bound=100.0)
    estimates = np.asarray(result.estimates)[1:]
    assert np.all((estimates >= lower) & (estimates <= upper))
    assert np.any(estimates == upper) and np.any(estimates[:, 2] < upper[2]), "the bounds must be active only at times"
    assert np.max(np.abs(np.asarray(result.error))) < 0.5
    assert np.max(np.abs(np.asarray(result.error)[-1000:])) < 0.01


@pytest.mark.slow
def test_desired_signal_regressor_keeps_the_same_case_bounded(plant, model, reference, gamma):
    """With Y(q_d, qd_d, qdd_d) there is no algebraic loop through the measured acceleration."""
    result = cl.run(plant, too_heavy_start(model, law=AdaptationLaw(gamma), regressor_signals="desired"), reference,
                    divergence_bound=100.0)
    assert result.ok
    assert np.max(np.abs(np.asarray(result.error))) < 0.5
    final = np.asarray(result.estimates)[-1000:].mean(axis=0)
    assert abs(final[2] + final[3] - 77.7) < 0.05 * 77.7


def test_dead_zone_freezes_adaptation_inside_it(plant, model, reference, gamma):
    dead_zone = 2e-3
    result = cl.run(plant, SpongOrtegaAdaptive(model, cl.KP, cl.KV, cl.PSI, AdaptationLaw(gamma, dead_zone=dead_zone)),
                    reference)
    filtered = np.asarray(result.velocity_error) + cl.PSI * np.asarray(result.error)  # E1 = Ed + Psi E (eq 3.10)
    inside = np.linalg.norm(filtered, axis=1)[:-1] <= dead_zone
    moved = np.any(np.diff(np.asarray(result.estimates), axis=0) != 0.0, axis=1)
    assert inside.sum() > 100 and (~inside).sum() > 100, "the run must visit both sides of the dead zone"
    assert not np.any(moved & inside), "no adaptation inside the dead zone"
    assert np.all(moved[~inside][1:]), "adaptation outside it"


# ---------------------------------------------------------------------------------------------
# Craig's law


@pytest.mark.slow
def test_craig_lyapunov_convergence_and_positive_definite_estimate(plant, model, reference, gamma, lyapunov):
    lower = np.array([1.0, 1.0, 1.0, 1.0])
    result = cl.run(plant, CraigAdaptive(model, cl.KP, cl.KV, cl.PSI, AdaptationLaw(gamma, lower=lower)), reference)
    assert_lyapunov_behaviour(result, lyapunov, gamma, "Craig")
    assert_identifiable_combinations_converge(result, rtol_inertia=0.015, rtol_mass=0.005)
    inertia = jax.jit(jax.vmap(lambda q, p: ra.mass_matrix(model, q, p)))(result.q, result.estimates)
    assert np.min(np.linalg.eigvalsh(np.asarray(inertia))) > 0.0


# ---------------------------------------------------------------------------------------------
# the adaptation law on its own


def test_adaptation_law_gradient_step_and_projection():
    law = AdaptationLaw([2.0, 3.0], lower=[-1.0, 0.0], upper=[1.0, 0.5])
    estimate, reference = jnp.array([0.5, 0.4]), jnp.zeros(2)
    stepped = law.step(estimate, reference, jnp.array([1.0, 1.0]), jnp.array([1.0]), 0.01)
    np.testing.assert_allclose(stepped, [0.52, 0.43], rtol=1e-15)
    clipped = law.step(estimate, reference, jnp.array([100.0, -100.0]), jnp.array([1.0]), 0.01)
    np.testing.assert_array_equal(clipped, [1.0, 0.0])
    full = AdaptationLaw(np.diag([2.0, 3.0]), lower=[-1.0, 0.0], upper=[1.0, 0.5])
    np.testing.assert_allclose(full.step(estimate, reference, jnp.array([1.0, 1.0]), jnp.array([1.0]), 0.01),
                               stepped, rtol=1e-15)
    frozen = AdaptationLaw([0.0, 3.0])
    assert float(frozen.step(estimate, reference, jnp.array([9.0, 1.0]), jnp.array([1.0]), 0.01)[0]) == 0.5


def test_sigma_leakage_relaxes_to_the_reference_without_overshoot():
    """Backward Euler of p' = -gamma sigma (p - p_ref): (1 + h)^-k, h = gamma sigma dt, for any h."""
    reference = jnp.array([10.0, -2.0])
    for gamma, sigma, dt in ((5.0, 0.1, 1e-3), (5e4, 0.5, 2e-3)):
        law = AdaptationLaw([gamma, gamma], sigma=sigma)
        estimate = jnp.array([12.0, 0.0])
        values = [estimate]
        for _ in range(50):
            values.append(law.step(values[-1], reference, jnp.zeros(2), jnp.array([1.0]), dt))
        values = np.array(values)
        h = gamma * sigma * dt
        decay = (1 + h) ** -np.arange(51)[:, None]
        expected = np.asarray(reference) + (np.asarray(estimate) - np.asarray(reference)) * decay
        np.testing.assert_allclose(values, expected, rtol=1e-12)
        assert np.all(np.diff(np.abs(values - np.asarray(reference)), axis=0) <= 0)
    # For small h it is the exponential relaxation to O(h).
    law = AdaptationLaw([5.0], sigma=0.1)
    p = jnp.array([1.0])
    for _ in range(1000):
        p = law.step(p, jnp.zeros(1), jnp.zeros(1), jnp.array([1.0]), 1e-3)
    assert float(p[0]) == pytest.approx(np.exp(-0.5), rel=1e-3)


def test_sigma_leakage_with_a_full_gain_matrix():
    gamma = np.array([[2.0, 0.5], [0.5, 1.0]])
    law = AdaptationLaw(gamma, sigma=3.0)
    p, ref, d, dt = np.array([1.0, 2.0]), np.array([0.5, 0.5]), np.array([0.3, -0.4]), 0.1
    got = law.step(jnp.asarray(p), jnp.asarray(ref), jnp.asarray(d), jnp.array([1.0]), dt)
    # p+ = p + dt Gamma (d - sigma (p+ - ref)), solved by hand for p+.
    expected = np.linalg.solve(np.eye(2) + dt * 3.0 * gamma, p + dt * gamma @ (d + 3.0 * ref))
    np.testing.assert_allclose(got, expected, rtol=1e-14)
    np.testing.assert_allclose(law.rate(jnp.asarray(p), jnp.asarray(ref), jnp.asarray(d), jnp.array([1.0])),
                               gamma @ (d - 3.0 * (p - ref)), rtol=1e-14)


def test_dead_zone_of_the_law():
    law = AdaptationLaw([1.0, 1.0], dead_zone=0.5)
    p = jnp.array([1.0, 2.0])
    for error, moves in (([0.3, 0.4], False), ([0.3, 0.41], True)):
        stepped = law.step(p, jnp.zeros(2), jnp.ones(2), jnp.array(error), 0.1)
        assert bool(np.any(np.asarray(stepped) != np.asarray(p))) is moves


def test_adaptation_law_errors():
    with pytest.raises(ModelError, match=r"gamma must have shape \(k,\) or \(k, k\), got \(2, 3\)"):
        AdaptationLaw(np.ones((2, 3)))
    with pytest.raises(ModelError, match=r"lower must have shape \(2,\) like gamma, got \(3,\)"):
        AdaptationLaw([1.0, 1.0], lower=[0.0, 0.0, 0.0])
    with pytest.raises(ModelError, match=r"lower must not exceed upper, got lower = \[0.0, 2.0\] and upper = "
                                         r"\[1.0, 1.0\]"):
        AdaptationLaw([1.0, 1.0], lower=[0.0, 2.0], upper=[1.0, 1.0])
    with pytest.raises(ModelError, match=r"gamma entries must be >= 0, got \[1.0, -1.0\]"):
        AdaptationLaw([1.0, -1.0])
    with pytest.raises(ModelError, match=r"sigma must be a scalar >= 0, got -0.1"):
        AdaptationLaw([1.0], sigma=-0.1)
    with pytest.raises(ModelError, match=r"dead_zone must be a scalar >= 0, got \[0.1, 0.2\]"):
        AdaptationLaw([1.0], dead_zone=[0.1, 0.2])


# ---------------------------------------------------------------------------------------------
# augmented models


def test_augmented_terms_enter_the_right_part_of_the_dynamics():
    base = cl.lift_parameter_model(10.0, 50.0)
    model = AugmentedModel(base, [constant_force(1, "lift_bias"), viscous_friction(0), coulomb_friction(1, 0.05)],
                           [100.0, 3.0, 7.0])
    assert model.parameter_names == ("J", "m", "lift_bias", "viscous_1", "coulomb_2")
    q, qd, qdd = jnp.array([0.3, 0.2]), jnp.array([0.7, -0.04]), jnp.array([1.1, 0.5])
    m, v, g = jax.jit(lambda q, qd: ra.mvg(model, q, qd))(q, qd)
    np.testing.assert_allclose(m, np.diag([10.0, 50.0]), rtol=1e-15)
    np.testing.assert_allclose(v, [3.0 * 0.7, 7.0 * np.tanh(-0.04 / 0.05)], rtol=1e-14)
    np.testing.assert_allclose(g, [0.0, 100.0], rtol=1e-15)
    y = jax.jit(lambda q, qd, qdd: ra.regressor(model, q, qd, qdd))(q, qd, qdd)
    np.testing.assert_allclose(y, [[1.1, 0.0, 0.0, 0.7, 0.0], [0.0, 0.5, 1.0, 0.0, np.tanh(-0.04 / 0.05)]], rtol=1e-14)
    np.testing.assert_allclose(ra.inverse_dynamics(model, q, qd, qdd), y @ model.parameters, rtol=1e-14)
    batch = ra.inverse_dynamics(model, jnp.stack([q, q]), jnp.stack([qd, -qd]), jnp.stack([qdd, qdd]))
    np.testing.assert_allclose(batch[1], ra.inverse_dynamics(model, q, -qd, qdd), rtol=1e-14)


def test_augmented_model_errors():
    base = cl.lift_parameter_model(10.0, 50.0)
    with pytest.raises(ModelError, match=r"values must have shape \(1,\), one per basis term, got \(2,\)"):
        AugmentedModel(base, [constant_force(1)], [1.0, 2.0])
    with pytest.raises(ModelError, match=r"parameter names must be unique, got \('J', 'm', 'J'\)"):
        AugmentedModel(base, [constant_force(1, "J")], [1.0])
    with pytest.raises(ModelError, match=r"basis term 'far' acts on coordinate 2, but the model has coordinates 0..1"):
        AugmentedModel(base, [constant_force(2, "far")], [1.0])
    with pytest.raises(ModelError, match=r"basis term 'b': kind must be one of \('gravity', 'velocity'\), "
                                         r"got 'inertia'"):
        BasisTerm("b", 0, lambda q, qd: q[..., 0], "inertia")


@pytest.mark.slow
def test_augmented_model_removes_a_bias_the_plain_model_cannot():
    """The lift robot under gravity, controllers without gravity: a constant force on d2 of (m2 + m3) g = 981 N.

    The plain model is the augmented one with its bias coefficient held at 0 (gain 0), so both
    runs share one compiled loop. Its mass estimate tries to explain the constant force with the
    d2'' column and drifts (without bounds, until the loop diverges), so both laws have bounds.
    """
    plant = cl.lift_chain()
    inertia, mass, bias = cl.lift_closed_form()
    reference = ra.reference.sinusoids([[0.8, 0.3], [0.3, 0.1]], [[0.3, 0.4], [0.7, 0.9]], offset=[0.0, 0.5],
                                       duration=cl.DURATION, dt=cl.DT)
    model = AugmentedModel(cl.lift_parameter_model(0.6 * inertia, 0.6 * mass), [constant_force(1, "lift_bias")], [0.0])

    def u(q, qd, qdd):  # M_o^-1 Y (eq 3.26)
        return jnp.linalg.solve(ra.mass_matrix(model, q), ra.regressor(model, q, qd, qdd))

    samples = np.asarray(jax.jit(jax.vmap(u))(reference.q, reference.qd, reference.qdd))
    gains = np.asarray(adaptation_gains(samples, cl.DT, cl.KP, cl.KV, [cl.PSI] * 2, time_constant=1.0).gamma)
    errors, estimates = {}, {}
    for label, gamma in (("plain", gains * [1, 1, 0]), ("augmented", gains)):
        law = AdaptationLaw(gamma, lower=[10.0, 30.0, -5e3], upper=[200.0, 150.0, 5e3])
        result = cl.run(plant, SpongOrtegaAdaptive(model, cl.KP, cl.KV, cl.PSI, law), reference, divergence_bound=100.0)
        errors[label] = np.abs(np.asarray(result.error)[-1000:, 1]).max()
        estimates[label] = np.asarray(result.estimates)[-1000:].mean(axis=0)
    assert errors["plain"] > 0.05, errors
    assert errors["augmented"] < 0.02 * errors["plain"], errors
    for index, (name, truth, tolerance) in enumerate((("base inertia", inertia, 0.02), ("lifted mass", mass, 0.02),
                                                       ("bias (m2 + m3) g", bias, 0.01))):
        oracles.compare(f"augmented model: adapted {name} vs closed form", estimates["augmented"][index], truth,
                        rtol=0, atol=tolerance * truth)


# ---------------------------------------------------------------------------------------------
# mismatched structure: the complex (3R, constrained) plant under the simple model (slow: the
# constrained plant compiles for tens of seconds; all runs below share one compiled loop)


@pytest.fixture(scope="module")
def complex_setup(model):
    plant = ra.sam.complex_model(cl.TRUE)  # as derived: gravity loads x with hundreds of newtons
    lower, upper = np.array([40.0, 100.0, 1.0, 1.0]), np.array([120.0, 250.0, 40.0, 16.0])
    gamma = np.array([13108.0, 13108.0, 130.0, 130.0])  # adaptation_gains, time constant 2 s
    return plant, cl.exciting_reference(), gamma, lower, upper


def complex_run(model, setup, **law_options):
    plant, reference, gamma, _, _ = setup
    noise = law_options.pop("noise", None)
    law = AdaptationLaw(gamma, **law_options)
    return cl.run(plant, SpongOrtegaAdaptive(model, cl.KP, cl.KV, cl.PSI, law), reference, noise=noise,
                  divergence_bound=100.0, check=False)


@pytest.mark.slow
def test_projection_bounds_estimates_under_mismatch(model, complex_setup):
    _, _, _, lower, upper = complex_setup
    free = complex_run(model, complex_setup)
    assert int(free.status) != 0, "without bounds the simple model's estimates drift until the loop diverges"
    bounded = complex_run(model, complex_setup, lower=lower, upper=upper)
    assert bounded.ok
    estimates = np.asarray(bounded.estimates)
    assert np.all((estimates >= lower) & (estimates <= upper))
    assert np.any(estimates == lower) or np.any(estimates == upper), "the bounds must be active"


@pytest.mark.slow
def test_sigma_modification_bounds_estimates_with_noise(model, complex_setup):
    noise = MeasurementNoise(q_std=1e-3, qd_std=1e-2)
    free = complex_run(model, complex_setup, noise=noise)
    assert int(free.status) != 0
    leaky = complex_run(model, complex_setup, noise=noise, sigma=0.1)
    assert leaky.ok
    deviation = np.abs(np.asarray(leaky.estimates) - np.asarray(model.parameters))
    assert np.all(deviation.max(axis=0) < [5.0, 5.0, 20.0, 20.0]), deviation.max(axis=0)
