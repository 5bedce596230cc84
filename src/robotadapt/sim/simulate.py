"""The closed-loop simulator: plant, sensor, controller and adaptation in one compiled loop.

One ``lax.scan`` step per controller sample:

1. the sensor stage turns the plant's true state into a measurement (noise, quantisation,
   an acceleration estimate);
2. the controller computes the generalized forces and its next state (adaptation happens
   here, once per sample, as in the thesis's pseudo-code);
3. the forces are clipped to the actuator limits and held (zero-order hold) while the plant
   is integrated over the sample period by classical RK4 with ``substeps`` sub-steps, with
   the plant parameters of the schedule in force at the sample;
4. the new state is checked: a non-finite state, a pose outside the plant's valid region or
   a diverging state freezes the run and records the time, the state and the reason.
"""

from __future__ import annotations

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np

from ..control.base import AbstractController, Measurement, Setpoint
from ..dynamics.terms import forward_dynamics
from ..errors import ModelError
from ..model.base import AbstractModel
from .events import MeasurementNoise, ParameterSchedule
from .result import SimulationResult

ACCELERATION_SENSORS = ("ideal", "filtered")


class SensorOptions(eqx.Module):
    """How the controller's acceleration signal is obtained.

    ``"ideal"``: the plant's true acceleration at the end of the previous interval (what an
    accelerometer would give). ``"filtered"``: a first-order low-pass filter, time constant
    ``time_constant`` (s), of the backward difference of the measured velocity.
    """

    acceleration: str = eqx.field(static=True, default="ideal")
    time_constant: jax.Array = eqx.field(default=0.01, converter=lambda x: jnp.asarray(x, dtype=float))

    def __check_init__(self):
        if self.acceleration not in ACCELERATION_SENSORS:
            raise ModelError(f"acceleration must be one of {ACCELERATION_SENSORS}, got {self.acceleration!r}")


class _Carry(eqx.Module):
    q: jax.Array
    qd: jax.Array
    qdd_sensed: jax.Array
    qd_measured_previous: jax.Array
    controller_state: object
    status: jax.Array
    failure_time: jax.Array
    failure_q: jax.Array
    failure_qd: jax.Array


def _rk4(plant, params, q, qd, tau, dt, substeps):
    """Integrate ``(q, qd)`` over ``dt`` with the force ``tau`` held; returns the state and ``qdd`` at the start."""
    h = dt / substeps

    def derivative(position, velocity):
        return velocity, forward_dynamics(plant, position, velocity, tau, params)

    def substep(state, _):
        position, velocity = state
        k1q, k1v = derivative(position, velocity)
        k2q, k2v = derivative(position + 0.5 * h * k1q, velocity + 0.5 * h * k1v)
        k3q, k3v = derivative(position + 0.5 * h * k2q, velocity + 0.5 * h * k2v)
        k4q, k4v = derivative(position + h * k3q, velocity + h * k3v)
        position = position + h / 6.0 * (k1q + 2 * k2q + 2 * k3q + k4q)
        velocity = velocity + h / 6.0 * (k1v + 2 * k2v + 2 * k3v + k4v)
        return (position, velocity), k1v

    (q, qd), accelerations = jax.lax.scan(substep, (q, qd), None, length=substeps)
    return q, qd, accelerations[0]


@eqx.filter_jit
def _simulate(plant, controller, reference, schedule, noise, sensor, torque_limit, divergence_bound, key, substeps):
    dt = reference.t[1] - reference.t[0]
    q0, qd0 = reference.q[0], reference.qd[0]
    first = Setpoint(reference.q[0], reference.qd[0], reference.qdd[0])
    n = q0.shape[0]
    carry = _Carry(
        q=q0, qd=qd0, qdd_sensed=reference.qdd[0], qd_measured_previous=qd0,
        controller_state=controller.init(Measurement(q0, qd0, reference.qdd[0]), first),
        status=jnp.asarray(0), failure_time=jnp.asarray(jnp.nan),
        failure_q=jnp.full((n,), jnp.nan), failure_qd=jnp.full((n,), jnp.nan),
    )

    def step(carry, inputs):
        index, t, setpoint = inputs
        params = schedule.at(t)
        if noise is None:
            q_measured, qd_measured = carry.q, carry.qd
        else:
            q_measured, qd_measured = noise.apply(jax.random.fold_in(key, index), carry.q, carry.qd)
        if sensor.acceleration == "ideal":
            qdd_measured = carry.qdd_sensed
        else:
            raw = (qd_measured - carry.qd_measured_previous) / dt
            qdd_measured = carry.qdd_sensed + dt / (sensor.time_constant + dt) * (raw - carry.qdd_sensed)
        measurement = Measurement(q_measured, qd_measured, qdd_measured)
        tau, controller_state = controller(t, measurement, setpoint, carry.controller_state, dt)
        tau = jnp.clip(tau, -torque_limit, torque_limit)
        q, qd, qdd_start = _rk4(plant, params, carry.q, carry.qd, tau, dt, substeps)
        if sensor.acceleration == "ideal":
            qdd_sensed = forward_dynamics(plant, q, qd, tau, params)
        else:
            qdd_sensed = qdd_measured

        state_finite = jnp.all(jnp.isfinite(q)) & jnp.all(jnp.isfinite(qd))
        code = jnp.select(
            [~jnp.all(jnp.isfinite(tau)), ~state_finite, ~(plant.validity_margin(q) > 0),
             jnp.any(jnp.abs(q) > divergence_bound) | jnp.any(jnp.abs(qd) > divergence_bound)],
            [4, 1, 2, 3], default=0,
        )
        running = carry.status == 0
        failing = running & (code != 0)
        advance = running & (code == 0)

        def keep(new, old):
            return jax.tree.map(lambda a, b: jnp.where(advance, a, b), new, old)

        new_carry = _Carry(
            q=keep(q, carry.q), qd=keep(qd, carry.qd), qdd_sensed=keep(qdd_sensed, carry.qdd_sensed),
            qd_measured_previous=keep(qd_measured, carry.qd_measured_previous),
            controller_state=keep(controller_state, carry.controller_state),
            status=jnp.where(failing, code, carry.status),
            failure_time=jnp.where(failing, t + dt, carry.failure_time),
            failure_q=jnp.where(failing, q, carry.failure_q),
            failure_qd=jnp.where(failing, qd, carry.failure_qd),
        )
        record = (carry.q, carry.qd, jnp.where(running, qdd_start, 0.0 * qdd_start),
                  jnp.where(running, tau, 0.0 * tau), controller.parameter_estimate(carry.controller_state))
        return new_carry, record

    setpoints = Setpoint(reference.q, reference.qd, reference.qdd)
    inputs = (jnp.arange(reference.t.shape[0]), reference.t, setpoints)
    final, (q, qd, qdd, tau, estimates) = jax.lax.scan(step, carry, inputs)
    return SimulationResult(
        t=reference.t, q=q, qd=qd, qdd=qdd, q_desired=reference.q, qd_desired=reference.qd,
        qdd_desired=reference.qdd, tau=tau, estimates=estimates, status=final.status,
        failure_time=final.failure_time, failure_q=final.failure_q, failure_qd=final.failure_qd,
        coordinate_names=plant.coordinate_names, parameter_names=controller.model.parameter_names,
    )


def prepare(plant, controller, reference, *, schedule=None, noise=None, sensor=None, torque_limit=None,
            divergence_bound=1e6, seed=0):
    """Validate the inputs of :func:`simulate` and return the argument tuple of the compiled loop.

    Separated so batched runners can ``vmap`` the compiled loop over any numeric field.
    """
    if not isinstance(plant, AbstractModel):
        raise ModelError(f"plant must be a robotadapt model, got {type(plant).__name__}")
    if not isinstance(controller, AbstractController):
        raise ModelError(f"controller must be a robotadapt controller, got {type(controller).__name__}")
    n = plant.n_dof
    if controller.model.n_dof != n:
        raise ModelError(f"the controller's model has {controller.model.n_dof} coordinates, the plant {n}")
    for name in ("t", "q", "qd", "qdd"):
        if not hasattr(reference, name):
            raise ModelError(f"reference must provide t, q, qd, qdd sample arrays; it has no {name!r}")
    t = np.asarray(reference.t)
    if t.ndim != 1 or t.shape[0] < 2:
        raise ModelError(f"reference.t must be a 1-D array of at least 2 sample times, got shape {t.shape}")
    for name in ("q", "qd", "qdd"):
        shape = np.shape(getattr(reference, name))
        if shape != (t.shape[0], n):
            raise ModelError(f"reference.{name} must have shape ({t.shape[0]}, {n}), got {shape}")
    steps = np.diff(t)
    if steps[0] <= 0 or not np.allclose(steps, steps[0], rtol=1e-9, atol=1e-12):
        raise ModelError(f"reference.t must be uniformly spaced and increasing, got steps from "
                         f"{steps.min()!r} to {steps.max()!r} s")
    schedule = ParameterSchedule.constant(plant.parameters) if schedule is None else schedule
    if schedule.values.shape[-1] != plant.parameters.shape[0]:
        raise ModelError(f"the schedule's parameter vectors have {schedule.values.shape[-1]} entries, "
                         f"the plant has {plant.parameters.shape[0]}")
    if noise is not None and not isinstance(noise, MeasurementNoise):
        raise ModelError(f"noise must be a MeasurementNoise, got {type(noise).__name__}")
    sensor = SensorOptions() if sensor is None else sensor
    limit = jnp.full((n,), jnp.inf) if torque_limit is None else jnp.broadcast_to(jnp.asarray(torque_limit, dtype=float), (n,))
    return (plant, controller, reference, schedule, noise, sensor, limit,
            jnp.asarray(divergence_bound, dtype=float), jax.random.PRNGKey(seed))


def simulate(plant, controller, reference, *, schedule=None, noise=None, sensor=None, torque_limit=None,
             substeps: int = 4, divergence_bound: float = 1e6, seed: int = 0, check: bool = True):
    """Simulate a plant under a controller tracking a reference.

    Parameters
    ----------
    plant : AbstractModel
        The "true" system (e.g. :func:`robotadapt.sam.complex_model`).
    controller : AbstractController
        Holds its own model, which normally differs from the plant.
    reference : Trajectory
        Desired ``q, qd, qdd`` at uniformly spaced times ``t`` (the controller's samples);
        the plant starts at the first desired state.
    schedule : ParameterSchedule, optional
        Plant parameters over time (e.g. :func:`~robotadapt.sim.events.payload_schedule`).
    noise : MeasurementNoise, optional
    sensor : SensorOptions, optional
        Acceleration signal: ideal (default) or filtered.
    torque_limit : array_like, shape (n,) or scalar, optional
        Actuator limits (N m or N); forces are clipped to ``[-limit, limit]``.
    substeps : int
        RK4 sub-steps per sample period.
    divergence_bound : float
        A run whose ``|q|`` or ``|qd|`` exceeds it stops as diverged.
    seed : int
        Seed of the measurement noise.
    check : bool
        Raise :class:`~robotadapt.errors.SimulationError` if the run stops early (default);
        ``False`` returns the frozen result with its ``status``.

    Returns
    -------
    SimulationResult

    Raises
    ------
    SimulationError
        With the time, state and reason, when ``check`` and the run fails.
    """
    if int(substeps) < 1:
        raise ModelError(f"substeps must be a positive integer, got {substeps!r}")
    arguments = prepare(plant, controller, reference, schedule=schedule, noise=noise, sensor=sensor,
                        torque_limit=torque_limit, divergence_bound=divergence_bound, seed=seed)
    result = _simulate(*arguments, int(substeps))
    if check:
        result.raise_for_status()
    return result
