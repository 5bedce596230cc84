"""The closed-loop simulator: events, sensor stage, limits, status codes, batching, results and export.

Closed-loop runs go through ``closed_loop.run`` (one compiled loop per plant and controller
type for the session); results for the export and metric tests are built by hand.
"""

from __future__ import annotations

import csv

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
import pytest
import scipy.io

import closed_loop as cl
import oracles
import robotadapt as ra
from robotadapt.control import AbstractController, AdaptationLaw, ComputedTorque, SpongOrtegaAdaptive, tracking_errors
from robotadapt.errors import ModelError, SimulationError
from robotadapt.model.augmented import AugmentedModel, constant_force
from robotadapt.reference import Trajectory, from_function, point_to_point
from robotadapt.sim import (
    MeasurementNoise,
    ParameterSchedule,
    SensorOptions,
    SimulationResult,
    cartesian_error,
    estimate_settling_times,
    parameter_change,
    payload_schedule,
    simulate,
    timeseries_columns,
    tracking_metrics,
    with_link_mass,
    write_csv,
    write_netcdf,
)
from robotadapt.sim.simulate import _simulate, prepare

TRUE = cl.TRUE
ESTIMATED = dict(ra.sam.TABLE_4_1_ESTIMATED)


@pytest.fixture(scope="module")
def plant():
    return ra.sam.simple_chain(TRUE)


@pytest.fixture(scope="module")
def path():
    return from_function(lambda t: jnp.stack([0.5 * jnp.sin(2 * jnp.pi * 0.4 * t),
                                              1.2 + 0.3 * jnp.sin(2 * jnp.pi * 0.3 * t + 0.4)]),
                         duration=cl.DURATION, dt=cl.DT)


class SensorRecorder(AbstractController):
    """Computed torque whose state (reported as its 'estimate') is the last measurement (q, qd, qdd)."""

    model: ra.AbstractModel
    kp: jax.Array
    kv: jax.Array

    def init(self, measurement, setpoint):
        return jnp.concatenate([measurement.q, measurement.qd, measurement.qdd])

    def __call__(self, t, measurement, setpoint, state, dt):
        position_error, velocity_error = tracking_errors(measurement, setpoint)
        a = setpoint.qdd + self.kv * velocity_error + self.kp * position_error
        tau = ra.mass_matrix(self.model, measurement.q) @ a + ra.bias_vector(self.model, measurement.q, measurement.qd)
        return tau, jnp.concatenate([measurement.q, measurement.qd, measurement.qdd])

    def parameter_estimate(self, state):
        return state


def recorder(model=None, kp=cl.KP, kv=cl.KV):
    """The module's one controller type (one compiled loop): computed torque that records what it saw."""
    model = ra.sam.simple_chain(ESTIMATED) if model is None else model
    return SensorRecorder(model, jnp.asarray(kp, dtype=float), jnp.asarray(kv, dtype=float))


def mismatched_controller(**changes):
    return recorder(ra.sam.simple_chain({**ESTIMATED, **changes}))


# ---------------------------------------------------------------------------------------------
# events


def test_schedule_holds_each_value_from_its_event_time_on():
    schedule = ParameterSchedule([1.0, 2.5], [[0.0, 10.0], [1.0, 11.0], [2.0, 12.0]])
    for t, expected in [(0.0, 0.0), (0.999, 0.0), (1.0, 1.0), (2.4999, 1.0), (2.5, 2.0), (100.0, 2.0)]:
        np.testing.assert_array_equal(schedule.at(t), [expected, 10.0 + expected])
        np.testing.assert_array_equal(eqx.filter_jit(lambda s, t: s.at(t))(schedule, t), [expected, 10.0 + expected])
    steps = ParameterSchedule.steps([0.0, 10.0], [(1.0, [1.0, 11.0]), (2.5, [2.0, 12.0])])
    np.testing.assert_array_equal(steps.values, schedule.values)
    np.testing.assert_array_equal(steps.times, schedule.times)
    constant = ParameterSchedule.constant([3.0, 4.0])
    np.testing.assert_array_equal(constant.at(1e9), [3.0, 4.0])
    with pytest.raises(ModelError, match=r"event times must be strictly increasing, got \[2.0, 1.0\]"):
        ParameterSchedule([2.0, 1.0], np.zeros((3, 2)))
    with pytest.raises(ModelError, match=r"values must have shape \(3, n_params\) for 2 event time\(s\), got \(2, 2\)"):
        ParameterSchedule([1.0, 2.0], np.zeros((2, 2)))


def test_payload_schedule_loads_the_last_link(plant):
    schedule = payload_schedule(plant, [(1.0, 225.0), (3.0, 50.0)])
    index = 20  # link 3's mass in the chain's (m, mx, my, mz, I...) per-link layout
    assert ra.sam.simple_chain(TRUE).parameter_names[index].startswith("m")
    assert [float(schedule.at(t)[index]) for t in (0.5, 1.5, 3.5)] == [10.0, 225.0, 50.0]
    np.testing.assert_array_equal(schedule.at(1.5), ra.sam.simple_chain({**TRUE, "m3": 225.0}).parameters)
    # A constrained model and an augmented model pass their chain's parameters through.
    complex_plant = ra.sam.complex_model(TRUE)
    np.testing.assert_array_equal(with_link_mass(complex_plant, -1, 225.0),
                                  ra.sam.complex_model({**TRUE, "m3": 225.0}).parameters)
    augmented = AugmentedModel(complex_plant, [constant_force(1)], [5.0])
    np.testing.assert_array_equal(with_link_mass(augmented, 3, 225.0),
                                  np.append(ra.sam.complex_model({**TRUE, "m3": 225.0}).parameters, 5.0))
    with pytest.raises(ModelError, match=r"link index 4 is out of range for a 3-link chain"):
        with_link_mass(plant, 4, 1.0)
    with pytest.raises(ModelError, match=r"LinearParameterModel's parameters are its own vector"):
        with_link_mass(ra.sam.simple_parameter_model(), -1, 225.0)


# ---------------------------------------------------------------------------------------------
# the sensor stage, seen through a controller that keeps what it measured


def measured(result):
    """The (q, qd, qdd) the controller saw at samples 0 .. N-2 (recorded one sample later)."""
    seen = np.asarray(result.estimates)[1:]
    return seen[:, :2], seen[:, 2:4], seen[:, 4:]


def test_ideal_sensor_sees_the_true_state_and_the_previous_interval_acceleration(plant, path):
    result = cl.run(plant, recorder(), path)
    q_seen, qd_seen, qdd_seen = measured(result)
    np.testing.assert_array_equal(q_seen, np.asarray(result.q)[:-1])
    np.testing.assert_array_equal(qd_seen, np.asarray(result.qd)[:-1])
    # The acceleration at sample k is the plant's at t_k under the force held over the interval before.
    q, qd, tau = (np.asarray(a) for a in (result.q, result.qd, result.tau))
    expected = np.asarray(jax.jit(jax.vmap(lambda q, qd, tau: ra.forward_dynamics(plant, q, qd, tau)))(
        q[1:-1], qd[1:-1], tau[:-2]))
    oracles.compare("ideal acceleration sensor vs M^-1 (tau_prev - V - G)", qdd_seen[1:], expected, rtol=1e-10)
    np.testing.assert_array_equal(qdd_seen[0], path.qdd[0])


def test_measurement_noise_statistics_seed_and_quantisation(plant, path):
    std = np.array([2e-3, 1e-3])
    noisy = cl.run(plant, recorder(), path, noise=MeasurementNoise(q_std=std, qd_std=[0.02, 0.01]), seed=7)
    q_seen, qd_seen, _ = measured(noisy)
    residual = q_seen - np.asarray(noisy.q)[:-1]
    np.testing.assert_allclose(residual.std(axis=0), std, rtol=0.05)
    assert np.all(np.abs(residual.mean(axis=0)) < 4 * std / np.sqrt(residual.shape[0]))
    assert abs(np.corrcoef(residual.T)[0, 1]) < 0.05
    np.testing.assert_allclose((qd_seen - np.asarray(noisy.qd)[:-1]).std(axis=0), [0.02, 0.01], rtol=0.05)
    again = cl.run(plant, recorder(), path, noise=MeasurementNoise(q_std=std, qd_std=[0.02, 0.01]), seed=7)
    np.testing.assert_array_equal(np.asarray(again.estimates), np.asarray(noisy.estimates))
    other = cl.run(plant, recorder(), path, noise=MeasurementNoise(q_std=std, qd_std=[0.02, 0.01]), seed=8)
    assert not np.allclose(np.asarray(other.estimates)[1:, :2], np.asarray(noisy.estimates)[1:, :2])

    quantum = np.array([1e-3, 5e-4])
    quantised = cl.run(plant, recorder(), path, noise=MeasurementNoise(q_quantum=quantum))
    q_seen, qd_seen, _ = measured(quantised)
    np.testing.assert_allclose(q_seen, np.round(np.asarray(quantised.q)[:-1] / quantum) * quantum, rtol=0, atol=1e-15)
    np.testing.assert_array_equal(qd_seen, np.asarray(quantised.qd)[:-1])
    assert np.max(np.abs(q_seen - np.asarray(quantised.q)[:-1]) / quantum) <= 0.5 + 1e-9


def test_measurement_noise_apply_and_errors():
    noise = MeasurementNoise(q_std=0.0, qd_std=0.0, q_quantum=[0.1, 0.0])
    q, qd = noise.apply(jax.random.PRNGKey(0), jnp.array([0.26, 0.26]), jnp.array([1.0, 2.0]))
    np.testing.assert_allclose(q, [0.3, 0.26], rtol=1e-15)
    np.testing.assert_array_equal(qd, [1.0, 2.0])
    with pytest.raises(ModelError, match=r"q_std must be >= 0, got -0.1"):
        MeasurementNoise(q_std=-0.1)
    with pytest.raises(ModelError, match=r"q_quantum must be >= 0"):
        MeasurementNoise(q_quantum=[0.1, -1.0])


@pytest.mark.slow
def test_filtered_acceleration_is_a_low_pass_of_the_velocity_difference(plant, path):
    """y_k = y_{k-1} + dt/(T + dt) ((qd_k - qd_{k-1})/dt - y_{k-1}) on the measured qd, from y_{-1} = qdd_d(0)
    and qd_{-1} = qd_d(0) (the plant's true start)."""
    time_constant = 0.02
    result = cl.run(plant, recorder(), path, sensor=SensorOptions("filtered", time_constant),
                    noise=MeasurementNoise(qd_std=[0.01, 0.01]))
    _, qd_seen, qdd_seen = measured(result)
    expected, previous, estimate = [], np.asarray(path.qd[0]), np.asarray(path.qdd[0])
    for velocity in qd_seen:
        estimate = estimate + cl.DT / (time_constant + cl.DT) * ((velocity - previous) / cl.DT - estimate)
        expected.append(estimate)
        previous = velocity
    oracles.compare("filtered acceleration sensor vs first-order recursion", qdd_seen, np.array(expected), rtol=1e-9)


# ---------------------------------------------------------------------------------------------
# actuator limits


def test_torque_limits_clip_the_law(plant, path):
    controller = mismatched_controller()
    limit = np.array([120.0, 60.0])
    result = cl.run(plant, controller, path, torque_limit=limit)
    tau = np.asarray(result.tau)
    assert np.all(np.abs(tau) <= limit)
    saturated = np.isclose(np.abs(tau), limit, rtol=0, atol=1e-12)
    assert saturated[:, 0].sum() > 10 and saturated[:, 1].sum() > 10, "the limits must bite"

    def law(t, q, qd, q_d, qd_d, qdd_d):
        measurement = ra.control.Measurement(q, qd, jnp.zeros_like(q))
        return controller(t, measurement, ra.control.Setpoint(q_d, qd_d, qdd_d), jnp.zeros(6), cl.DT)[0]

    unclipped = np.asarray(jax.jit(jax.vmap(law))(result.t, result.q, result.qd, result.q_desired,
                                                  result.qd_desired, result.qdd_desired))
    oracles.compare("recorded tau vs clipped computed-torque law", tau, np.clip(unclipped, -limit, limit), rtol=1e-11)


# ---------------------------------------------------------------------------------------------
# status codes


def test_nonfinite_plant_stops_with_status_1_at_the_event(plant, path):
    event = 2.0
    broken = np.asarray(plant.parameters).copy()
    broken[20] = np.nan
    schedule = ParameterSchedule.steps(plant.parameters, [(event, broken)])
    result = cl.run(plant, mismatched_controller(), path, schedule=schedule, check=False)
    assert int(result.status) == 1
    assert float(result.failure_time) == pytest.approx(event + cl.DT, abs=1e-12)
    assert not np.all(np.isfinite(result.failure_q))
    k = int(round(event / cl.DT))
    q = np.asarray(result.q)
    assert np.all(np.isfinite(q)) and np.all(q[k:] == q[k]), "the run is frozen at the last good state"
    assert np.all(np.asarray(result.tau)[k + 1:] == 0.0)
    with pytest.raises(SimulationError, match=r"stopped at t = 2.001 s: the plant state became non-finite; "
                                              r"state: q1 = nan"):
        result.raise_for_status()
    with pytest.raises(SimulationError, match=r"t = 2.001 s"):
        cl.run(plant, mismatched_controller(), path, schedule=schedule)


def test_divergence_bound_stops_with_status_3(plant, path):
    bound = 1.4
    result = cl.run(plant, recorder(plant), path, divergence_bound=bound, check=False)
    assert int(result.status) == 3
    failure_time = float(result.failure_time)
    q_fail, qd_fail = np.asarray(result.failure_q), np.asarray(result.failure_qd)
    assert max(np.max(np.abs(q_fail)), np.max(np.abs(qd_fail))) > bound
    k = int(round(failure_time / cl.DT)) - 1
    before = np.concatenate([np.asarray(result.q)[: k + 1], np.asarray(result.qd)[: k + 1]], axis=1)
    assert np.max(np.abs(before)) <= bound
    # The exact model tracks: the plant crosses the bound when the desired path does (to a few samples).
    desired = np.concatenate([np.asarray(path.q), np.asarray(path.qd)], axis=1)
    first_desired = np.argmax(np.max(np.abs(desired), axis=1) > bound) * cl.DT
    assert abs(failure_time - first_desired) < 5 * cl.DT
    with pytest.raises(SimulationError, match=r"exceeded the divergence bound"):
        result.raise_for_status()


def test_nonfinite_control_stops_with_status_4(plant, path):
    result = cl.run(plant, recorder(plant, kp=[np.nan, 36.0]), path, check=False)
    assert int(result.status) == 4
    assert float(result.failure_time) == pytest.approx(cl.DT)
    np.testing.assert_array_equal(np.asarray(result.q), np.broadcast_to(path.q[0], result.q.shape))
    with pytest.raises(SimulationError, match=r"t = 0.001 s: the controller produced a non-finite generalized force"):
        result.raise_for_status()


def test_batched_status_message_names_the_element():
    good, bad = synthetic_result(), synthetic_result(status=2, failure_time=1.25)
    batch = jax.tree.map(lambda a, b: jnp.stack([a, b]), good, bad)
    assert not batch.ok
    with pytest.raises(SimulationError, match=r"t = 1.25 s \(batch element \(1,\)\): the plant left its model's "
                                              r"valid region .* theta1 = 0.1, dtheta1/dt = -0.2, x = 1.5"):
        batch.raise_for_status()
    assert good.ok


# ---------------------------------------------------------------------------------------------
# batching and compilation


@pytest.mark.slow
def test_vmap_over_payload_masses_equals_a_loop(plant, path):
    controller = mismatched_controller()
    schedules = [payload_schedule(plant, [(2.0, mass)]) for mass in (10.0, 80.0, 225.0)]
    looped = [cl.run(plant, controller, path, schedule=schedule) for schedule in schedules]
    arguments = prepare(plant, controller, path, schedule=schedules[0], noise=cl.standard_noise(plant),
                        torque_limit=cl.TORQUE_LIMIT)
    stacked = jax.tree.map(lambda *leaves: jnp.stack(leaves), *schedules)

    def one(schedule):
        return _simulate(*arguments[:3], schedule, *arguments[4:], 4)

    batched = eqx.filter_vmap(one)(stacked)
    assert batched.q.shape == (3,) + looped[0].q.shape
    for index, single in enumerate(looped):
        for name in ("q", "qd", "qdd", "tau", "estimates", "status"):
            oracles.compare(f"vmap over payloads vs loop ({name})", np.asarray(getattr(batched, name))[index],
                            getattr(single, name), rtol=1e-9)
    assert np.max(np.abs(np.asarray(batched.error)[2] - np.asarray(batched.error)[0])) > 1e-3, "payloads must matter"


def test_other_numbers_do_not_recompile(plant, path):
    """The JAX program (the native loop has its own per-structure cache, ``tests/test_native.py``)."""
    cl.run(plant, mismatched_controller(), path, backend="jax")
    other_path = point_to_point([0.3, 0.8], [-0.4, 1.6], duration=cl.DURATION, dt=cl.DT)
    with cl.count_compilations() as compilations:
        result = cl.run(ra.sam.simple_chain({**TRUE, "m2": 50.0, "Lc1": 0.7}),
                        recorder(ra.sam.simple_chain({**ESTIMATED, "m1": 100.0}), [30.0, 25.0], [7.0, 6.0]),
                        other_path, schedule=payload_schedule(plant, [(1.5, 200.0)]),
                        noise=MeasurementNoise(q_std=1e-4, qd_std=1e-3, q_quantum=1e-5), torque_limit=[900.0, 800.0],
                        divergence_bound=50.0, seed=3, backend="jax")
    assert result.ok
    assert compilations == [], f"{len(compilations)} recompilation(s) for new numbers"


@pytest.mark.slow
def test_default_torque_limit_does_not_recompile(plant, path):
    """No limit and a given limit share a compile (a weakly typed default once split them)."""
    simulate(plant, mismatched_controller(), path, torque_limit=1e9, backend="jax")
    with cl.count_compilations() as compilations:
        simulate(plant, mismatched_controller(), path, backend="jax")
    assert compilations == []


# ---------------------------------------------------------------------------------------------
# input errors


class Samples:
    """A duck-typed reference (the simulator takes anything with t, q, qd, qdd)."""

    def __init__(self, t, n=2):
        self.t = np.asarray(t, dtype=float)
        self.q = self.qd = self.qdd = np.zeros((self.t.shape[0], n))


def test_simulate_input_errors(plant, path):
    controller = mismatched_controller()
    with pytest.raises(ModelError, match=r"plant must be a robotadapt model, got dict"):
        simulate({}, controller, path)
    with pytest.raises(ModelError, match=r"controller must be a robotadapt controller, got str"):
        simulate(plant, "pd", path)
    three_dof = ra.Chain([ra.Link(joint="revolute")] * 3)
    with pytest.raises(ModelError, match=r"the controller's model has 3 coordinates, the plant 2"):
        simulate(plant, ComputedTorque(three_dof, 1.0, 1.0), path)
    with pytest.raises(ModelError, match=r"reference must provide t, q, qd, qdd sample arrays; it has no 'qdd'"):
        simulate(plant, controller, type("R", (), {"t": path.t, "q": path.q, "qd": path.qd})())
    with pytest.raises(ModelError, match=r"reference.t must be a 1-D array of at least 2 sample times, got shape "
                                         r"\(1,\)"):
        simulate(plant, controller, Samples([0.0]))
    with pytest.raises(ModelError, match=r"reference.q must have shape \(3, 2\), got \(3, 3\)"):
        simulate(plant, controller, Samples([0.0, 0.1, 0.2], n=3))
    with pytest.raises(ModelError, match=r"reference.t must be uniformly spaced and increasing, got steps from "
                                         r"0\.1 to 0\.2 s$"):
        simulate(plant, controller, Samples([0.0, 0.1, 0.3]))
    with pytest.raises(ModelError, match=r"uniformly spaced and increasing"):
        simulate(plant, controller, Samples([0.0, -0.1, -0.2]))
    with pytest.raises(ModelError, match=r"the schedule's parameter vectors have 2 entries, the plant has 30"):
        simulate(plant, controller, path, schedule=ParameterSchedule.constant([1.0, 2.0]))
    with pytest.raises(ModelError, match=r"noise must be a MeasurementNoise, got float"):
        simulate(plant, controller, path, noise=0.1)
    with pytest.raises(ModelError, match=r"substeps must be a positive integer, got 0"):
        simulate(plant, controller, path, substeps=0)
    with pytest.raises(ModelError, match=r"acceleration must be one of \('ideal', 'filtered'\), got 'accelerometer'"):
        SensorOptions("accelerometer")


# ---------------------------------------------------------------------------------------------
# results, metrics, export (on results built by hand)


def synthetic_result(n_samples=201, dt=0.01, status=0, failure_time=np.nan, estimates=None, names=("m2", "m3")):
    t = np.arange(n_samples) * dt
    q_desired = np.stack([0.3 * np.sin(t), 1.0 + 0.5 * t / t[-1]], axis=-1)
    q = q_desired - np.stack([0.01 * np.cos(3 * t), 0.02 * np.exp(-t)], axis=-1)
    estimates = np.stack([20.0 + t, 10.0 - t], axis=-1) if estimates is None else estimates
    failed = status != 0
    return SimulationResult(
        t=jnp.asarray(t), q=jnp.asarray(q), qd=jnp.asarray(np.gradient(q, dt, axis=0)), qdd=jnp.zeros_like(q),
        q_desired=jnp.asarray(q_desired), qd_desired=jnp.asarray(np.gradient(q_desired, dt, axis=0)),
        qdd_desired=jnp.ones_like(q), tau=jnp.asarray(np.stack([np.sin(t), np.cos(t)], axis=-1)),
        estimates=jnp.asarray(estimates), status=jnp.asarray(status), failure_time=jnp.asarray(failure_time),
        failure_q=jnp.asarray([0.1, 1.5] if failed else [np.nan, np.nan]),
        failure_qd=jnp.asarray([-0.2, 0.0] if failed else [np.nan, np.nan]),
        coordinate_names=("theta1", "x"), parameter_names=tuple(names),
    )


def test_tracking_metrics_against_numpy():
    result = synthetic_result()
    error = np.asarray(result.q_desired) - np.asarray(result.q)
    metrics = tracking_metrics(result)
    for i, name in enumerate(("theta1", "x")):
        assert metrics["max_abs_error"][name] == pytest.approx(np.max(np.abs(error[:, i])), rel=1e-15)
        assert metrics["rms_error"][name] == pytest.approx(np.sqrt(np.mean(error[:, i] ** 2)), rel=1e-14)
    late = tracking_metrics(result, start_time=1.0)
    keep = np.asarray(result.t) >= 1.0
    assert late["max_abs_error"]["x"] == pytest.approx(np.max(np.abs(error[keep, 1])), rel=1e-15)
    assert "max_cartesian_error_m" not in metrics


@pytest.mark.parametrize("model", ["simple", "complex"])
def test_cartesian_error_is_the_hand_distance(model):
    """Both SAM models put the hand at (x cos theta1, x sin theta1, const) (eq 4.5's positions)."""
    plant = ra.sam.simple_chain(TRUE) if model == "simple" else ra.sam.complex_model(TRUE)
    result = synthetic_result()
    q, q_d = np.asarray(result.q), np.asarray(result.q_desired)

    def hand(q):
        return np.stack([q[:, 1] * np.cos(q[:, 0]), q[:, 1] * np.sin(q[:, 0])], axis=-1)

    expected = np.linalg.norm(hand(q_d) - hand(q), axis=-1)
    oracles.compare(f"cartesian_error ({model} SAM) vs x (cos, sin) theta1", cartesian_error(result, plant), expected,
                    rtol=1e-12)
    assert tracking_metrics(result, plant)["max_cartesian_error_m"] == pytest.approx(expected.max(), rel=1e-12)


def test_estimate_settling_times_of_exponentials():
    t = np.arange(1001) * 0.01
    tau = np.array([0.5, 2.0])
    estimates = 100.0 + 50.0 * np.exp(-t[:, None] / tau)
    result = synthetic_result(1001, 0.01, estimates=estimates)
    settled = estimate_settling_times(result, band=0.02)
    for j, name in enumerate(("m2", "m3")):
        final = estimates[-1, j]
        # |50 exp(-t/tau) - (final - 100)| <= 0.02 final, solved for t, rounded up to the next sample
        crossing = -tau[j] * np.log((0.02 * final + (final - 100.0)) / 50.0)
        assert settled[name] == pytest.approx(np.ceil(crossing / 0.01 - 1e-9) * 0.01, abs=1e-9)
    constant = synthetic_result(estimates=np.full((201, 2), 3.0))
    assert estimate_settling_times(constant) == {"m2": 0.0, "m3": 0.0}


def test_parameter_change_across_a_step():
    t = np.arange(4001) * 1e-3
    step = np.where(t >= 1.0, 215.0 * (1 - np.exp(-(t - 1.0) / 0.05)), 0.0)
    ripple = 0.5 * np.sin(2 * np.pi * 40.0 * t)
    estimates = np.stack([67.7 + 0.4 * step + ripple, 10.0 + 0.6 * step - ripple], axis=-1)
    result = synthetic_result(4001, 1e-3, estimates=estimates)
    assert parameter_change(result, {"m2": 1.0, "m3": 1.0}, 1.0) == pytest.approx(215.0, rel=1e-9)
    assert parameter_change(result, {"m2": 1.0}, 1.0) == pytest.approx(0.4 * 215.0, rel=2e-3)
    with pytest.raises(ModelError, match=r"unknown parameter name\(s\) \['m4'\]; the controller's parameters are "
                                         r"\('m2', 'm3'\)"):
        parameter_change(result, {"m4": 1.0}, 1.0)
    with pytest.raises(ModelError, match=r"event_time 5.0 s lies outside the run \[0.0, 4.0\] s"):
        parameter_change(result, {"m2": 1.0}, 5.0)


def test_timeseries_columns_and_csv_round_trip(tmp_path):
    result = synthetic_result()
    columns = timeseries_columns(result)
    assert list(columns) == ["t", "q_theta1", "q_x", "qd_theta1", "qd_x", "qdd_theta1", "qdd_x", "q_theta1_desired",
                             "q_x_desired", "qd_theta1_desired", "qd_x_desired", "qdd_theta1_desired",
                             "qdd_x_desired", "error_theta1", "error_x", "tau_theta1", "tau_x", "estimate_m2",
                             "estimate_m3"]
    path = tmp_path / "run" / "result.csv"
    write_csv(result, path)
    with open(path, newline="") as handle:
        rows = list(csv.reader(handle))
    assert rows[0] == list(columns)
    table = np.array(rows[1:], dtype=float)
    assert table.shape == (201, len(columns))
    expected = {"t": result.t, "q_x": np.asarray(result.q)[:, 1],
                "q_theta1_desired": np.asarray(result.q_desired)[:, 0],
                "error_x": np.asarray(result.error)[:, 1], "tau_theta1": np.asarray(result.tau)[:, 0],
                "estimate_m3": np.asarray(result.estimates)[:, 1]}
    for name, values in expected.items():
        np.testing.assert_allclose(table[:, rows[0].index(name)], values, rtol=1e-11, atol=1e-14, err_msg=name)
    assert sorted(p.name for p in path.parent.iterdir()) == ["result.csv"]


def test_netcdf_round_trip(tmp_path):
    result = synthetic_result(names=("Izz1+Iyy2", "m1*Lc1^2"))
    path = tmp_path / "result.nc"
    write_netcdf(result, path)
    with scipy.io.netcdf_file(path, "r", mmap=False) as handle:
        variables = handle.variables
        np.testing.assert_array_equal(variables["time"][:], np.asarray(result.t))
        assert variables["time"].units == b"s"
        np.testing.assert_array_equal(variables["qd_x_desired"][:], np.asarray(result.qd_desired)[:, 1])
        np.testing.assert_array_equal(variables["estimate_Izz1_Iyy2"][:], np.asarray(result.estimates)[:, 0])
        assert variables["estimate_m1_Lc1_2"].long_name == b"estimate_m1*Lc1^2"
        assert handle.dimensions["time"] == 201


def test_failed_write_leaves_no_partial_file(tmp_path, monkeypatch):
    result = synthetic_result()
    path = tmp_path / "result.csv"
    path.write_text("previous run\n")

    def interrupted_savetxt(target, table, **_):
        with open(target, "w") as handle:
            handle.write("t,q_theta1\n0.0,")
        raise OSError("disk full")

    monkeypatch.setattr(np, "savetxt", interrupted_savetxt)
    with pytest.raises(OSError, match="disk full"):
        write_csv(result, path)
    assert path.read_text() == "previous run\n"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["result.csv"]

    def interrupted_netcdf(target, mode):
        with open(target, "wb") as handle:
            handle.write(b"CDF\x01")
        raise OSError("disk full")

    monkeypatch.setattr(scipy.io, "netcdf_file", interrupted_netcdf)
    with pytest.raises(OSError, match="disk full"):
        write_netcdf(result, tmp_path / "result.nc")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["result.csv"]


def test_export_takes_one_run():
    batch = jax.tree.map(lambda a: jnp.stack([a, a]), synthetic_result())
    with pytest.raises(ModelError, match=r"export takes one run; this result has batch shape \(2,\)"):
        timeseries_columns(batch)


# ---------------------------------------------------------------------------------------------
# status 2 on the complex plant (slow: the constrained model compiles for tens of seconds)


@pytest.mark.slow
def test_unreachable_reach_stops_with_status_2():
    """Pushing x towards full stretch (2.668 m for R = 1.5, Z = 1.372) leaves the valid region."""
    plant = ra.sam.complex_model(TRUE)
    controller = SpongOrtegaAdaptive(ra.sam.simple_parameter_model(), cl.KP, cl.KV, cl.PSI, AdaptationLaw(np.zeros(4)))
    reach = point_to_point([0.0, 2.2], [0.3, 3.0], duration=cl.DURATION, dt=cl.DT)
    result = cl.run(plant, controller, reach, check=False)
    assert int(result.status) == 2
    x = float(result.failure_q[1])
    # IK by hand: cos theta3 = (x^2 + Z^2 - 2 R^2) / (2 R^2); the margin is |sin theta3| - 0.05.
    cos3 = (x**2 + ra.sam.Z_DEFAULT**2 - 2 * ra.sam.R_DEFAULT**2) / (2 * ra.sam.R_DEFAULT**2)
    assert np.sqrt(max(1 - cos3**2, 0.0)) <= 0.05
    x_recorded = np.asarray(result.q)[: int(round(float(result.failure_time) / cl.DT)), 1]
    cos_recorded = (x_recorded**2 + ra.sam.Z_DEFAULT**2 - 2 * ra.sam.R_DEFAULT**2) / (2 * ra.sam.R_DEFAULT**2)
    assert np.all(np.sqrt(1 - cos_recorded**2) > 0.05)
    with pytest.raises(SimulationError, match=rf"stopped at t = {float(result.failure_time):.6g} s: the plant left "
                                              rf"its model's valid region .* x = {x:.6g}"):
        result.raise_for_status()


# ---------------------------------------------------------------------------------------------
# online reference: the admittance driven by a force transducer inside the loop

ONLINE_TASK = ra.reference.FunctionTaskMap(
    lambda q: jnp.stack([q[1] * jnp.cos(q[0]), q[1] * jnp.sin(q[0])]),
    lambda q: jnp.array([[-jnp.sin(q[0]), -jnp.cos(q[0])], [jnp.cos(q[0]), -jnp.sin(q[0])]]),
)
"""The SAM's RP task map in closed form (docs/reference.md section 2)."""


def online_reference(**options):
    push = ra.reference.PushProfile([0.05], [0.4], [[20.0, -30.0]])
    return ra.reference.OnlineAdmittance(ONLINE_TASK, push, [0.0, 0.8], k_f=0.02, duration=0.5, dt=0.01, **options)


def test_online_reference_with_an_ideal_sensor_equals_the_precomputed_one(plant):
    online = online_reference()
    precomputed = simulate(plant, recorder(), online.precomputed())
    result = simulate(plant, recorder(), online)
    for name in ("q_desired", "qd_desired", "qdd_desired", "q", "qd", "tau", "estimates"):
        oracles.compare(f"simulate: online (ideal sensor) vs precomputed reference ({name})",
                        getattr(result, name), getattr(precomputed, name), rtol=1e-12)


@pytest.mark.slow  # a compile of its own (20-30 s cold); the fast core keeps the ideal-sensor sibling
def test_noisy_online_reference_is_seeded_and_reaches_the_controller(plant):
    online = online_reference(transducer=ra.reference.ForceTransducer(white_std=2.0),
                              filter=ra.reference.KalmanForceFilter(100.0, 2.0, 0.01))
    first, again, other = (simulate(plant, recorder(), online, seed=seed) for seed in (1, 1, 2))
    assert np.array_equal(first.qd_desired, again.qd_desired) and np.array_equal(first.tau, again.tau)
    assert not np.array_equal(first.qd_desired, other.qd_desired)
    # The controller saw what the loop recorded as the setpoint: its error is q_desired - q.
    clean = simulate(plant, recorder(), online.precomputed())
    assert 1e-6 < float(np.abs(first.qd_desired - clean.qd_desired).max()) < 0.5   # noise and the filter's lag


def test_online_reference_path_is_checked_after_the_run(plant):
    with pytest.raises(ModelError, match="leaves the workspace"):
        simulate(plant, recorder(), ra.reference.OnlineAdmittance(
            ONLINE_TASK, ra.reference.PushProfile([0.05], [0.4], [[20.0, -30.0]]), [0.0, 0.8], k_f=0.02,
            duration=0.5, dt=0.01, q_max=[np.inf, 0.9]))


@pytest.mark.slow
def test_gradient_through_a_noisy_online_reference_is_finite(plant):
    online = online_reference(transducer=ra.reference.ForceTransducer(white_std=1.0, quantum=0.0),
                              filter=ra.reference.butterworth(2, 10.0, 0.01))

    def loss(kp):
        result = simulate(plant, recorder(kp=kp * jnp.ones(2)), online, seed=3, check=False)
        return jnp.mean(result.error ** 2)

    # Forward mode (reverse mode through the scalarized loop is a known limitation of scalarize).
    gradient = float(jax.jacfwd(loss)(36.0))
    step = 1e-3
    difference = float((loss(36.0 + step) - loss(36.0 - step)) / (2 * step))
    assert np.isfinite(gradient) and gradient != 0.0
    oracles.compare("d(mean error^2)/d kp: forward mode vs central difference", gradient, difference, rtol=1e-4)
