"""The physics of one controller sample of the closed loop, and the scan over the samples.

One ``lax.scan`` step per controller sample (:func:`_step`):

1. the sensor stage turns the plant's true state into a measurement (noise, quantisation,
   an acceleration estimate);
2. the controller computes the generalized forces and its next state (adaptation happens
   here, once per sample, as in the thesis's pseudo-code);
3. the forces are clipped to the actuator limits (the samples at which the controller asked
   for more are counted per coordinate, ``SimulationResult.saturation_time``) and held
   (zero-order hold) while the plant is integrated over the sample period by classical RK4
   (:func:`_rk4`) with ``substeps`` sub-steps, with the plant parameters of the schedule in
   force at the sample;
4. the new state is checked: a non-finite state, a pose outside the plant's valid region, a
   diverging state or (with a workspace that stops) a pose outside the declared workspace
   freezes the run and records the time, the state and the reason
   (:class:`~robotadapt.sim.status.Status`).

The plant's mass matrix and bias at the end of a sample (under the parameters in force at the
next sample) serve twice: for the ideal acceleration sensor and for the next sample's first
RK4 stage, so a sample costs ``4 * substeps`` evaluations of the plant, not ``4 * substeps + 1``.

:func:`_scan` runs the step scalar by scalar (:mod:`robotadapt.sim.scalarize`) or on the
arrays as they are. ``parts`` is the run's validated, per-run inputs
(:class:`_Parts`: plant, controller, schedule, noise, sensor options,
torque limit, divergence bound, workspace, ``dt`` and an online reference or ``None``); the
setpoint of a sample comes from the inputs (a sampled trajectory) or, for an online reference
(:class:`robotadapt.reference.OnlineAdmittance`), from its state in the carry, which each
step advances by one sample after the controller has used it; the public entry point is
:func:`robotadapt.sim.simulate`.
"""

from __future__ import annotations

from .. import _jax  # noqa: F401 -- JAX's 64-bit mode on before any array (robotadapt._jax)

import math

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np

from ..control.base import AbstractController, Measurement, Setpoint
from ..dynamics.linalg import solve_spd
from ..dynamics.terms import bias_vector, mass_matrix
from ..errors import ModelError
from ..model.base import AbstractModel
from ..reference._admittance import OnlineAdmittance
from .events import MeasurementNoise, ParameterSchedule
from .scalarize import is_scalar_array, scalarize, to_scalars
from .status import Status


class _Parts(eqx.Module):
    """Everything of a run that is not per-sample: the pieces :func:`prepare` validated."""

    plant: AbstractModel
    controller: AbstractController
    schedule: ParameterSchedule
    noise: MeasurementNoise | None
    sensor: object        # robotadapt.sim.SensorOptions (defined by sim.simulate, which imports this module)
    torque_limit: jax.Array
    divergence_bound: jax.Array
    workspace: object     # robotadapt.sim.Workspace, likewise
    dt: jax.Array
    reference: OnlineAdmittance | None = None   # an online reference (its setpoints come from the carry)


class _Carry(eqx.Module):
    q: jax.Array
    qd: jax.Array
    inertia: jax.Array
    bias: jax.Array
    qdd_sensed: jax.Array
    qd_measured_previous: jax.Array
    controller_state: object
    status: jax.Array
    failure_time: jax.Array
    failure_q: jax.Array
    failure_qd: jax.Array
    saturated: jax.Array        # (n,) samples at which the controller's demand exceeded the limit
    samples_run: jax.Array      # samples simulated before the run stopped
    exit_time: jax.Array        # first time outside the workspace (nan: never)
    outside: jax.Array          # samples ending outside the workspace
    reference_state: object = None  # an online reference's state (OnlineAdmittance); None for samples


class _Step(eqx.Module):
    """Inputs of one sample: its index, time, the next sample's time, the setpoint (``None`` for an
    online reference), the noise key and the key of an online reference's next reading."""

    index: jax.Array
    t: jax.Array
    t_next: jax.Array
    setpoint: Setpoint | None
    key: jax.Array | None
    reference_key: jax.Array | None = None


def _parameters_at(schedule, t):
    """:meth:`ParameterSchedule.at` as a chain of selects (no search loop or gather in the compiled step)."""
    params = schedule.values[0]
    for event in range(schedule.times.shape[0]):
        params = jnp.where(t >= schedule.times[event], schedule.values[event + 1], params)
    return params


def _plant_terms(plant, params, q, qd):
    """The plant's ``M(q)`` and ``V(q, qd) + G(q)``: what every acceleration at ``(q, qd)`` needs."""
    return mass_matrix(plant, q, params), bias_vector(plant, q, qd, params)


def _store(tree):
    """Ask for ``tree``'s values to be computed once and stored (see :mod:`robotadapt.sim.scalarize`)."""
    return jax.lax.optimization_barrier(tree)


def _rk4(plant, params, q, qd, tau, k1, h, substeps):
    """Classical RK4 over ``substeps`` steps of ``h`` (s) with the generalized force ``tau`` held.

    ``k1`` is the first stage's acceleration, already known from the previous sample's end
    state; every other stage evaluates the plant's mass matrix and bias.
    """

    def accelerations(position, velocity):
        inertia, bias = _plant_terms(plant, params, position, velocity)
        return _store(solve_spd(inertia, tau - bias))

    for substep in range(substeps):
        # Stage i: velocity v_i and acceleration a_i of the state (q, qd) = y' = (qd, a(q, qd)).
        a1 = k1 if substep == 0 else accelerations(q, qd)
        v2 = qd + 0.5 * h * a1
        a2 = accelerations(q + 0.5 * h * qd, v2)
        v3 = qd + 0.5 * h * a2
        a3 = accelerations(q + 0.5 * h * v2, v3)
        v4 = qd + h * a3
        a4 = accelerations(q + h * v3, v4)
        q, qd = _store((q + h / 6.0 * (qd + 2 * v2 + 2 * v3 + v4),
                        qd + h / 6.0 * (a1 + 2 * a2 + 2 * a3 + a4)))
    return q, qd


def _step(parts, substeps, carry, inputs):
    """One controller sample of the closed loop (see the module docstring)."""
    plant, controller, sensor, dt = parts.plant, parts.controller, parts.sensor, parts.dt
    online = parts.reference is not None
    t = inputs.t
    setpoint = Setpoint(*carry.reference_state.setpoint) if online else inputs.setpoint
    params = _parameters_at(parts.schedule, t)
    if parts.noise is None:
        q_measured, qd_measured = carry.q, carry.qd
    else:
        q_measured, qd_measured = parts.noise.apply(inputs.key, carry.q, carry.qd)
    if sensor.acceleration == "ideal":
        qdd_measured = carry.qdd_sensed
    else:
        raw = (qd_measured - carry.qd_measured_previous) / dt
        qdd_measured = carry.qdd_sensed + dt / (sensor.time_constant + dt) * (raw - carry.qdd_sensed)
    measurement = Measurement(q_measured, qd_measured, qdd_measured)
    tau, controller_state = controller(t, measurement, setpoint, carry.controller_state, dt)
    saturated = jnp.abs(tau) > parts.torque_limit
    tau, controller_state = _store((jnp.clip(tau, -parts.torque_limit, parts.torque_limit), controller_state))
    qdd_start = _store(solve_spd(carry.inertia, tau - carry.bias))
    q, qd = _rk4(plant, params, carry.q, carry.qd, tau, qdd_start, dt / substeps, substeps)
    # The end state's M and bias, under the parameters in force at the next sample, serve both
    # the ideal acceleration sensor and the next sample's first RK4 stage.
    inertia, bias = _store(_plant_terms(plant, _parameters_at(parts.schedule, inputs.t_next), q, qd))
    if sensor.acceleration == "ideal":
        qdd_sensed = solve_spd(inertia, tau - bias)
    else:
        qdd_sensed = qdd_measured

    bound, workspace = parts.divergence_bound, parts.workspace
    outside = jnp.any(q < workspace.lower) | jnp.any(q > workspace.upper)
    code = jnp.where(~jnp.all(jnp.isfinite(tau)), Status.NON_FINITE_FORCE,
                     jnp.where(~(jnp.all(jnp.isfinite(q)) & jnp.all(jnp.isfinite(qd))), Status.NON_FINITE_STATE,
                               jnp.where(~(plant.validity_margin(q) > 0), Status.INVALID_REGION,
                                         jnp.where(jnp.any(jnp.abs(q) > bound) | jnp.any(jnp.abs(qd) > bound),
                                                   Status.DIVERGED,
                                                   jnp.where(outside & workspace.stop, Status.LEFT_WORKSPACE,
                                                             Status.COMPLETED)))))
    running = carry.status == 0
    leaving = running & outside & jnp.isnan(carry.exit_time)
    failing = running & (code != 0)
    advance = running & (code == 0)

    def keep(new, old):
        return jax.tree.map(lambda a, b: jnp.where(advance, a, b), new, old)

    new_carry = _Carry(
        q=keep(q, carry.q), qd=keep(qd, carry.qd), inertia=keep(inertia, carry.inertia), bias=keep(bias, carry.bias),
        qdd_sensed=keep(qdd_sensed, carry.qdd_sensed),
        qd_measured_previous=keep(qd_measured, carry.qd_measured_previous),
        controller_state=keep(controller_state, carry.controller_state),
        status=jnp.where(failing, code, carry.status),
        failure_time=jnp.where(failing, t + dt, carry.failure_time),
        failure_q=jnp.where(failing, q, carry.failure_q),
        failure_qd=jnp.where(failing, qd, carry.failure_qd),
        saturated=carry.saturated + jnp.where(running & saturated, 1, 0),
        samples_run=carry.samples_run + jnp.where(running, 1, 0),
        exit_time=jnp.where(leaving, t + dt, carry.exit_time),
        outside=carry.outside + jnp.where(running & outside, 1, 0),
        # The operator's reference goes on whatever the plant does (as a precomputed one would).
        reference_state=(parts.reference.advance(carry.reference_state, inputs.index, inputs.reference_key)
                         if online else None),
    )
    record = (carry.q, carry.qd, jnp.where(running, qdd_start, 0.0 * qdd_start),
              jnp.where(running, tau, 0.0 * tau), controller.parameter_estimate(carry.controller_state))
    if online:
        record = record + (setpoint,)
    return new_carry, record


def _initial_carry(parts, reference, reference_state=None):
    """The carry at the first sample ``reference.t[0]``; an online reference gives its first setpoint
    through ``reference_state``."""
    if reference_state is None:
        q0, qd0, qdd0 = reference.q[0], reference.qd[0], reference.qdd[0]
    else:
        q0, qd0, qdd0 = reference_state.setpoint
    inertia, bias = _plant_terms(parts.plant, _parameters_at(parts.schedule, reference.t[0]), q0, qd0)
    n = q0.shape[0]
    state = parts.controller.init(Measurement(q0, qd0, qdd0), Setpoint(q0, qd0, qdd0))
    return _Carry(q=q0, qd=qd0, inertia=inertia, bias=bias, qdd_sensed=qdd0, qd_measured_previous=qd0,
                  controller_state=state, status=jnp.asarray(0), failure_time=jnp.asarray(jnp.nan),
                  failure_q=jnp.full((n,), jnp.nan), failure_qd=jnp.full((n,), jnp.nan),
                  saturated=jnp.zeros((n,), dtype=int), samples_run=jnp.asarray(0), exit_time=jnp.asarray(jnp.nan),
                  outside=jnp.asarray(0), reference_state=reference_state)


def _columns(tree):
    """The ``(N,)`` columns of every array leaf of a per-sample tree (leading axis = sample)."""
    leaves, treedef = jax.tree.flatten(tree)
    columns = tuple(leaf.reshape(leaf.shape[0], -1)[:, i] for leaf in leaves for i in range(math.prod(leaf.shape[1:])))
    return columns, (treedef, [leaf.shape[1:] for leaf in leaves])


def _flat_scalars(tree):
    """The 0-d scalars of every array leaf of ``tree``, in order, with what rebuilds the tree."""
    leaves, treedef = jax.tree.flatten(tree)
    flat = tuple(jnp.reshape(leaf, (-1,))[i] for leaf in leaves for i in range(math.prod(leaf.shape)))
    return flat, (treedef, [(leaf.shape, leaf.dtype) for leaf in leaves])


def _object_tree(flat, spec):
    """A tree of object arrays of scalars from :func:`_flat_scalars`' output (or scan columns)."""
    treedef, layout = spec
    arrays, position = [], 0
    for shape, *_ in layout:
        size = math.prod(shape)
        block = np.empty(size, dtype=object)
        for i in range(size):
            block[i] = flat[position + i]
        arrays.append(block.reshape(shape))
        position += size
    return jax.tree.unflatten(treedef, arrays)


def _scalars_of(objects, layout):
    """Flat 0-d JAX values of a tree of object arrays, cast to each leaf's dtype."""
    arrays = jax.tree.leaves(objects, is_leaf=is_scalar_array)
    return tuple(jnp.asarray(x, dtype=dtype) for array, (_, dtype) in zip(arrays, layout) for x in array.reshape(-1))


def _stack_scalars(flat, layout, leading=()):
    """Leaves of shapes ``leading + shape`` from scalars (``flat[i]`` of shape ``leading``)."""
    leaves, position = [], 0
    for shape, dtype in layout:
        size = math.prod(shape)
        part = flat[position:position + size]
        leaves.append(jnp.stack(part, axis=-1).reshape(leading + shape) if size else jnp.zeros(leading + shape, dtype))
        position += size
    return leaves


def _scan(parts, carry, inputs, substeps, layout, copy_limit):
    """``lax.scan`` of :func:`_step` over the samples: on arrays, or scalar by scalar (the default).

    ``layout="scalar"`` runs the step through :func:`~robotadapt.sim.scalarize.scalarize`: the
    carry, the per-sample inputs and the records are flat tuples of scalars (of shape
    ``(batch,)`` under ``vmap``); ``copy_limit`` is its fusion control (``None``: store only
    what the step marks with :func:`_store`, best for single runs). ``layout="stacked"`` scans
    the arrays as they are (kept to measure the difference, see ``docs/performance.md``).
    """
    if layout == "stacked":
        return jax.lax.scan(lambda c, x: _step(parts, substeps, c, x), carry, inputs)
    if layout != "scalar":
        raise ModelError(f"layout must be 'scalar' or 'stacked', got {layout!r}")
    # Traced leaves are the step's inputs; NumPy leaves (a Structure's) stay constants it folds.
    dynamic, static = eqx.partition(parts, lambda leaf: isinstance(leaf, jax.Array))

    def step(dynamic, carry, x):
        return _step(eqx.combine(dynamic, static), substeps, carry, x)

    first_input = jax.tree.map(lambda leaf: leaf[0], inputs)
    scalar_step = scalarize(step, dynamic, carry, first_input, copy_limit=copy_limit)
    dynamic_objects = to_scalars(dynamic)
    # A run-time 1.0 for the scalarized step's materialisations (parts.dt / parts.dt).
    one = parts.dt / parts.dt
    carry_flat, carry_spec = _flat_scalars(carry)
    columns, (input_def, input_shapes) = _columns(inputs)
    input_spec = (input_def, [(shape,) for shape in input_shapes])
    record_shape = jax.eval_shape(step, dynamic, carry, first_input)[1]
    record_leaves, record_def = jax.tree.flatten(record_shape)
    record_layout = [(leaf.shape, leaf.dtype) for leaf in record_leaves]

    def body(flat_carry, flat_input):
        new_carry, record = scalar_step(one, dynamic_objects, _object_tree(flat_carry, carry_spec),
                                        _object_tree(flat_input, input_spec))
        return _scalars_of(new_carry, carry_spec[1]), _scalars_of(record, record_layout)

    final_flat, record_columns = jax.lax.scan(body, carry_flat, columns)
    final = jax.tree.unflatten(carry_spec[0], _stack_scalars(final_flat, carry_spec[1]))
    records = _stack_scalars(record_columns, record_layout, leading=(inputs.t.shape[0],))
    return final, jax.tree.unflatten(record_def, records)
