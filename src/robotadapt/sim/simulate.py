"""The closed-loop simulator: plant, sensor, controller and adaptation in one compiled loop.

One ``lax.scan`` step per controller sample:

1. the sensor stage turns the plant's true state into a measurement (noise, quantisation,
   an acceleration estimate);
2. the controller computes the generalized forces and its next state (adaptation happens
   here, once per sample, as in the thesis's pseudo-code);
3. the forces are clipped to the actuator limits (the samples at which the controller asked
   for more are counted per coordinate, ``SimulationResult.saturation_time``) and held
   (zero-order hold) while the plant is integrated over the sample period by classical RK4
   with ``substeps`` sub-steps, with the plant parameters of the schedule in force at the sample;
4. the new state is checked: a non-finite state, a pose outside the plant's valid region, a
   diverging state or (with a :class:`Workspace` that stops) a pose outside the declared
   workspace freezes the run and records the time, the state and the reason
   (:class:`~robotadapt.sim.status.Status`).

The plant's mass matrix and bias at the end of a sample (under the parameters in force at the
next sample) serve twice: for the ideal acceleration sensor and for the next sample's first
RK4 stage, so a sample costs ``4 * substeps`` evaluations of the plant, not ``4 * substeps + 1``.

Speed (``docs/performance.md``): the step is evaluated scalar by scalar
(:mod:`robotadapt.sim.scalarize`), and :func:`simulate` compiles the models' geometry (DH
constants, gravity, parameter maps) as constants while every parameter, gain, schedule value
and seed stays a run-time input, so a new payload, estimate or gain does not recompile.
"""

from __future__ import annotations

import math
import operator
from collections.abc import Callable

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np

from ..control.base import AbstractController, Measurement, Setpoint
from ..dynamics.linalg import solve_spd
from ..dynamics.terms import bias_vector, mass_matrix
from ..errors import ModelError
from ..model.base import AbstractModel
from .cache import enable_compilation_cache
from .events import MeasurementNoise, ParameterSchedule
from .limits import check_run_size
from .result import SimulationResult
from .scalarize import is_scalar_array, scalarize, to_scalars
from .status import Status

ACCELERATION_SENSORS = ("ideal", "filtered")


class SensorOptions(eqx.Module):
    """How the controller's acceleration signal is obtained.

    ``"ideal"``: the plant's true acceleration at the sample instant, with the force held over
    the previous interval and the plant parameters in force at the instant (what an
    accelerometer would give; at a payload step it already feels the new payload).
    ``"filtered"``: a first-order low-pass filter, time constant
    ``time_constant`` (s), of the backward difference of the measured velocity.
    """

    acceleration: str = eqx.field(static=True, default="ideal")
    time_constant: jax.Array = eqx.field(default=0.01, converter=lambda x: jnp.asarray(x, dtype=float))

    def __check_init__(self):
        if self.acceleration not in ACCELERATION_SENSORS:
            raise ModelError(f"acceleration must be one of {ACCELERATION_SENSORS}, got {self.acceleration!r}")


class Workspace(eqx.Module):
    """A box the plant's coordinates are declared to stay in: ``lower <= q <= upper``.

    Parameters
    ----------
    lower, upper : array_like, shape (n,) or scalar
        Bounds per coordinate in its units (rad or m); ``-inf``/``inf`` for none.
    stop : bool
        End the run with status :attr:`~robotadapt.sim.status.Status.LEFT_WORKSPACE` at the
        first sample outside (default); ``False`` lets it continue and only records the first
        exit time and the time spent outside (``SimulationResult.workspace_exit_time``,
        ``time_outside_workspace``).

    Examples
    --------
    The SAM's radial workspace ``x in [0.3, 2.0] m``, ``theta1`` unbounded:

    >>> box = Workspace([-float("inf"), 0.3], [float("inf"), 2.0])
    >>> [float(v) for v in box.upper]
    [inf, 2.0]
    """

    lower: jax.Array
    upper: jax.Array
    stop: jax.Array

    def __init__(self, lower=-np.inf, upper=np.inf, stop=True):
        self.lower = jnp.asarray(_numbers(lower, "workspace lower bound"))
        self.upper = jnp.asarray(_numbers(upper, "workspace upper bound"))
        self.stop = jnp.asarray(stop, dtype=bool)
        if not _concrete((self.lower, self.upper)):
            return
        low, high = np.asarray(self.lower), np.asarray(self.upper)
        if np.any(np.isnan(low)) or np.any(np.isnan(high)):
            raise ModelError(f"workspace bounds must be numbers or +-inf, got lower = {low.tolist()}, "
                             f"upper = {high.tolist()}")
        try:
            inverted = np.any(np.broadcast_arrays(low, high)[0] >= np.broadcast_arrays(low, high)[1])
        except ValueError:
            raise ModelError(f"workspace lower and upper bounds have shapes {low.shape} and {high.shape}, "
                             f"which do not broadcast") from None
        if inverted:
            raise ModelError(f"workspace lower bounds must be below the upper ones, got lower = {low.tolist()}, "
                             f"upper = {high.tolist()}")

    @classmethod
    def unbounded(cls):
        """No workspace: every pose is inside."""
        return cls(-np.inf, np.inf)


def _numbers(value, name):
    """``value`` as a float64 NumPy array, or a :class:`ModelError` naming it (non-numeric input)."""
    if isinstance(value, jax.core.Tracer):
        return value
    try:
        array = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise ModelError(f"{name} must be a number or an array of numbers, got {value!r}") from None
    return array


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


class _Step(eqx.Module):
    """Inputs of one sample: its index, time, the next sample's time, the setpoint, the noise key."""

    index: jax.Array
    t: jax.Array
    t_next: jax.Array
    setpoint: Setpoint
    key: jax.Array | None


class _Parts(eqx.Module):
    """Everything of a run that is not per-sample: the pieces :func:`prepare` validated."""

    plant: AbstractModel
    controller: AbstractController
    schedule: ParameterSchedule
    noise: MeasurementNoise | None
    sensor: SensorOptions
    torque_limit: jax.Array
    divergence_bound: jax.Array
    workspace: Workspace
    dt: jax.Array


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
    t, setpoint = inputs.t, inputs.setpoint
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
    )
    record = (carry.q, carry.qd, jnp.where(running, qdd_start, 0.0 * qdd_start),
              jnp.where(running, tau, 0.0 * tau), controller.parameter_estimate(carry.controller_state))
    return new_carry, record


def _initial_carry(parts, reference):
    q0, qd0, qdd0 = reference.q[0], reference.qd[0], reference.qdd[0]
    inertia, bias = _plant_terms(parts.plant, _parameters_at(parts.schedule, reference.t[0]), q0, qd0)
    n = q0.shape[0]
    state = parts.controller.init(Measurement(q0, qd0, qdd0), Setpoint(q0, qd0, qdd0))
    return _Carry(q=q0, qd=qd0, inertia=inertia, bias=bias, qdd_sensed=qdd0, qd_measured_previous=qd0,
                  controller_state=state, status=jnp.asarray(0), failure_time=jnp.asarray(jnp.nan),
                  failure_q=jnp.full((n,), jnp.nan), failure_qd=jnp.full((n,), jnp.nan),
                  saturated=jnp.zeros((n,), dtype=int), samples_run=jnp.asarray(0), exit_time=jnp.asarray(jnp.nan),
                  outside=jnp.asarray(0))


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


def _run(plant, controller, reference, schedule, noise, sensor, torque_limit, divergence_bound, key, workspace,
         substeps, layout, copy_limit):
    t = reference.t
    dt = t[1] - t[0]
    parts = _Parts(plant, controller, schedule, noise, sensor, torque_limit, divergence_bound, workspace, dt)
    n_samples = t.shape[0]
    keys = None if noise is None else jax.vmap(lambda i: jax.random.fold_in(key, i))(jnp.arange(n_samples))
    inputs = _Step(index=jnp.arange(n_samples), t=t, t_next=jnp.concatenate([t[1:], t[-1:] + dt]),
                   setpoint=Setpoint(reference.q, reference.qd, reference.qdd), key=keys)
    final, (q, qd, qdd, tau, estimates) = _scan(parts, _initial_carry(parts, reference), inputs, substeps, layout,
                                                 copy_limit)
    return SimulationResult(
        t=t, q=q, qd=qd, qdd=qdd, q_desired=reference.q, qd_desired=reference.qd,
        qdd_desired=reference.qdd, tau=tau, estimates=estimates, status=final.status,
        failure_time=final.failure_time, failure_q=final.failure_q, failure_qd=final.failure_qd,
        coordinate_names=plant.coordinate_names, parameter_names=controller.model.parameter_names,
        saturation_time=final.saturated * dt, simulated_time=final.samples_run * dt,
        workspace_exit_time=final.exit_time, time_outside_workspace=final.outside * dt,
        noise_std=None if noise is None else jnp.stack([jnp.broadcast_to(noise.q_std, q.shape[-1:]),
                                                        jnp.broadcast_to(noise.qd_std, q.shape[-1:])]),
    )


@eqx.filter_jit
def _simulate(plant, controller, reference, schedule, noise, sensor, torque_limit, divergence_bound, key, workspace,
              substeps, layout="scalar", copy_limit=None):
    """The compiled loop on the arguments :func:`prepare` returns; every array leaf is traced.

    Batched runners ``vmap`` it over any numeric leaf (``substeps``, ``layout`` and
    ``copy_limit`` are static); :func:`robotadapt.sim.batch.simulate_batch` does that for you.
    :func:`simulate` and :func:`robotadapt.sim.batch.simulate_batch` compile the faster
    :func:`_simulate_structured`, which fixes the models' geometry as constants.
    """
    return _run(plant, controller, reference, schedule, noise, sensor, torque_limit, divergence_bound, key,
                workspace, substeps, layout, copy_limit)


class Structure:
    """The array leaves of a model that its :attr:`~AbstractModel.parameters` do not depend on.

    DH constants, gravity, the affine map of a linear-in-parameters model: numbers that fix
    the model's geometry rather than its parameters. Compiled as constants, they let the
    scalarized step fold ``cos(0)``, ``sin(pi/2)`` and the zero entries of a parameter map; a
    different geometry compiles anew (it is part of the jit cache key), a different parameter
    value does not. Hashable by value.
    """

    def __init__(self, leaves):
        self.leaves = tuple(None if leaf is None else np.asarray(leaf) for leaf in leaves)
        self._key = tuple(None if leaf is None else (leaf.shape, leaf.dtype.str, leaf.tobytes()) for leaf in self.leaves)

    def __hash__(self):
        return hash(self._key)

    def __eq__(self, other):
        return isinstance(other, Structure) and self._key == other._key


_FIXED_POSITIONS: dict = {}


def _fixed_positions(leaves, treedef):
    """Positions of the array leaves ``parameters`` does not depend on (cached per tree structure)."""
    array_positions = [i for i, leaf in enumerate(leaves) if eqx.is_array(leaf)]
    key = (treedef, tuple((np.shape(leaves[i]), str(leaves[i].dtype)) for i in array_positions))
    if key not in _FIXED_POSITIONS:
        def parameters(*arrays):
            rebuilt = list(leaves)
            for position, array in zip(array_positions, arrays):
                rebuilt[position] = array
            return jax.tree.unflatten(treedef, rebuilt).parameters

        closed = jax.make_jaxpr(parameters)(*[leaves[i] for i in array_positions])
        used = {id(v) for eqn in closed.jaxpr.eqns for v in eqn.invars} | {id(v) for v in closed.jaxpr.outvars}
        if len(_FIXED_POSITIONS) > 256:
            _FIXED_POSITIONS.clear()
        _FIXED_POSITIONS[key] = tuple(position for position, var in zip(array_positions, closed.jaxpr.invars)
                                      if id(var) not in used)
    return _FIXED_POSITIONS[key]


def split_structure(model):
    """``(rest, split)``: ``model`` without its geometry leaves, and those leaves as a :class:`Structure`.

    ``merge_structure(rest, split)`` rebuilds ``model``. A leaf belongs to the structure when
    ``model.parameters`` does not depend on it (found once per tree structure by tracing
    ``parameters``) and its value is known (not traced).
    """
    leaves, treedef = jax.tree.flatten(model)
    fixed = {i for i in _fixed_positions(leaves, treedef) if not isinstance(leaves[i], jax.core.Tracer)}
    rest = [_MOVED if i in fixed else leaf for i, leaf in enumerate(leaves)]
    structure = Structure([leaves[i] if i in fixed else None for i in range(len(leaves))])
    return jax.tree.unflatten(treedef, rest), (treedef, structure)


class _Moved:
    """Placeholder for a leaf moved into a :class:`Structure` (static, hashable by identity)."""

    def __repr__(self):
        return "<moved to Structure>"


_MOVED = _Moved()


def merge_structure(rest, split):
    """Inverse of :func:`split_structure`: put the structure leaves (NumPy constants) back into ``rest``."""
    treedef, structure = split
    leaves = jax.tree.leaves(rest)
    merged = [fixed if fixed is not None else leaf for leaf, fixed in zip(leaves, structure.leaves)]
    return jax.tree.unflatten(treedef, merged)


def _memo_by_identity(cache: dict, objects: tuple, build: Callable, limit: int = 1024):
    """``build()``, remembered in ``cache`` for these very ``objects`` (compared by identity).

    The objects are kept alive with the entry, so an ``id`` is never reused for another object
    while its entry exists; the cache is emptied when it outgrows ``limit``.
    """
    key = tuple(map(id, objects))
    hit = cache.get(key)
    if hit is None or any(kept is not given for kept, given in zip(hit[0], objects)):
        if len(cache) > limit:
            cache.clear()
        hit = cache[key] = (objects, build())
    return hit[1]


_SPLIT_MODELS: dict = {}


def _split_structure_of(model):
    """:func:`split_structure`, remembered per model object (batches and sweeps share their models)."""
    return _memo_by_identity(_SPLIT_MODELS, (model,), lambda: split_structure(model))


def split_parts(plant, controller):
    """:func:`split_structure` of the plant and of the controller's model.

    Returns ``(plant_rest, controller_rest, splits)``, the first three arguments of
    :func:`_simulate_structured`.
    """
    plant_rest, plant_split = _split_structure_of(plant)
    model_rest, model_split = _split_structure_of(controller.model)
    controller_rest = eqx.tree_at(lambda c: c.model, controller, model_rest)
    return plant_rest, controller_rest, (plant_split, model_split)


@eqx.filter_jit
def _simulate_structured(plant_rest, controller_rest, splits, reference, schedule, noise, sensor, torque_limit,
                         divergence_bound, key, workspace, substeps, layout="scalar", copy_limit=None):
    """:func:`_simulate` with the plant's and the controller model's geometry compiled as constants."""
    plant_split, model_split = splits
    plant = merge_structure(plant_rest, plant_split)
    controller = eqx.tree_at(lambda c: c.model, controller_rest, merge_structure(controller_rest.model, model_split))
    return _run(plant, controller, reference, schedule, noise, sensor, torque_limit, divergence_bound, key,
                workspace, substeps, layout, copy_limit)


def _per_coordinate(value, n):
    """``value`` broadcast to shape ``(n,)`` as float64; NumPy for concrete values (no compilation)."""
    if isinstance(value, jax.core.Tracer):
        return jnp.broadcast_to(jnp.asarray(value, dtype=float), (n,))
    return jnp.asarray(np.broadcast_to(np.asarray(value, dtype=float), (n,)))


def _concrete(value):
    return not any(isinstance(leaf, jax.core.Tracer) for leaf in jax.tree.leaves(value))


def _torque_limit(value, n):
    """The actuator limits as shape ``(n,)``: positive numbers (``inf`` for none), or a :class:`ModelError`."""
    if value is None:
        return _per_coordinate(np.inf, n)
    if not _concrete(value):
        return _per_coordinate(value, n)
    array = _numbers(value, "torque_limit")
    if array.ndim > 1 or array.size not in (1, n):
        raise ModelError(f"torque_limit must be a scalar or have shape ({n},), one limit per coordinate, "
                         f"got shape {array.shape}: {array.tolist()}")
    if not np.all(array > 0):
        raise ModelError(f"torque_limit must be positive (N m or N; inf for no limit; forces are clipped to "
                         f"[-limit, limit]), got {array.tolist()}")
    return _per_coordinate(array, n)


def _workspace(value, reference, plant):
    """A :class:`Workspace` of shape ``(n,)`` bounds from ``None``, a ``(lower, upper)`` pair or a Workspace."""
    n = plant.n_dof
    if value is None:
        value = Workspace.unbounded()
    elif not isinstance(value, Workspace):
        if isinstance(value, (str, bytes)) or not hasattr(value, "__len__") or len(value) != 2:
            raise ModelError(f"workspace must be a Workspace or a (lower, upper) pair of bounds, got {value!r}")
        value = Workspace(*value)
    shapes = (np.shape(value.lower), np.shape(value.upper))
    if any(len(shape) > 1 or (shape and shape[0] not in (1, n)) for shape in shapes):
        raise ModelError(f"workspace bounds must be scalars or have shape ({n},), got shapes {shapes}")
    box = Workspace(_per_coordinate(value.lower, n), _per_coordinate(value.upper, n), value.stop) \
        if _concrete(value) else value
    if not _concrete(box) or not _concrete(reference.q):
        return jax.tree.map(lambda leaf: jnp.broadcast_to(leaf, (n,)) if leaf.ndim else leaf, box)
    q = np.asarray(reference.q)
    low, high = np.asarray(box.lower), np.asarray(box.upper)
    outside = np.nonzero(np.any((q < low) | (q > high), axis=-1))[0]
    if outside.size:
        k = int(outside[0])
        pose = ", ".join(f"{name} = {float(v):.6g}" for name, v in zip(plant.coordinate_names, q[k]))
        raise ModelError(f"the reference leaves the workspace lower = {low.tolist()}, upper = {high.tolist()} at "
                         f"t = {float(np.asarray(reference.t)[k]):.6g} s (sample {k}): {pose}; keep the reference "
                         f"inside it or widen the workspace")
    return box


def _check_schedule(schedule, t):
    """Event times inside the run ``[t[0], t[-1]]`` (concrete schedules only).

    The values are not checked: a non-finite plant parameter is a fault the simulator reports
    through its status (non-finite state at the event).
    """
    if not _concrete(schedule.times):
        return
    outside = [float(time) for time in np.asarray(schedule.times) if not t[0] <= time <= t[-1]]
    if outside:
        raise ModelError(f"event time(s) {outside} s lie outside the run [{float(t[0]):g}, {float(t[-1]):g}] s; "
                         f"an event must happen while the run lasts (lengthen the run or move the event)")


def _seed(seed):
    if isinstance(seed, jax.core.Tracer):
        return seed
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or not -2**63 <= int(seed) < 2**63:
        raise ModelError(f"seed must be an integer in [-2**63, 2**63), got {seed!r}")
    return int(seed)


def prepare(plant, controller, reference, *, schedule=None, noise=None, sensor=None, torque_limit=None,
            divergence_bound=1e6, seed=0, workspace=None):
    """Validate the inputs of :func:`simulate` and return the argument tuple of the compiled loop.

    Separated so batched runners can ``vmap`` the compiled loop over any numeric field. The
    tuple is ``(plant, controller, reference, schedule, noise, sensor, torque_limit,
    divergence_bound, key, workspace)``: ``_simulate(*arguments, substeps)`` runs it.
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
                         f"{float(steps.min()):g} to {float(steps.max()):g} s")
    schedule = ParameterSchedule.constant(plant.parameters) if schedule is None else schedule
    if not isinstance(schedule, ParameterSchedule):
        raise ModelError(f"schedule must be a ParameterSchedule, got {type(schedule).__name__}")
    if schedule.values.shape[-1] != plant.parameters.shape[0]:
        raise ModelError(f"the schedule's parameter vectors have {schedule.values.shape[-1]} entries, "
                         f"the plant has {plant.parameters.shape[0]}")
    _check_schedule(schedule, t)
    if noise is not None and not isinstance(noise, MeasurementNoise):
        raise ModelError(f"noise must be a MeasurementNoise, got {type(noise).__name__}")
    sensor = SensorOptions() if sensor is None else sensor
    if not isinstance(sensor, SensorOptions):
        raise ModelError(f"sensor must be a SensorOptions, got {type(sensor).__name__}")
    limit = _torque_limit(torque_limit, n)
    if _concrete(divergence_bound):
        bound = _numbers(divergence_bound, "divergence_bound")
        if bound.shape != () or not bound > 0:
            raise ModelError(f"divergence_bound must be a positive number (inf for none), got {divergence_bound!r}")
    box = _workspace(workspace, reference, plant)
    return (plant, controller, reference, schedule, noise, sensor, limit,
            jnp.asarray(divergence_bound, dtype=float), jax.random.PRNGKey(_seed(seed)), box)


def _substeps(substeps):
    """``substeps`` as a positive ``int``, or a :class:`ModelError` naming it."""
    try:
        value = operator.index(substeps)
    except TypeError:
        value = None
    if isinstance(substeps, bool) or value is None or value < 1:
        raise ModelError(f"substeps must be a positive integer, got {substeps!r}")
    return value


def check_size(arguments, substeps, *, runs=1, max_memory_gb=None, max_substeps=None):
    """:func:`~robotadapt.sim.limits.check_run_size` of the prepared ``arguments`` (before any compilation)."""
    plant, controller, reference = arguments[:3]
    check_run_size(np.shape(reference.t)[0], plant.n_dof, controller.model.parameters.shape[0], substeps, runs=runs,
                   memory_gb=max_memory_gb, substeps_limit=max_substeps)


def simulate(plant, controller, reference, *, schedule=None, noise=None, sensor=None, torque_limit=None,
             substeps: int = 4, divergence_bound: float = 1e6, seed: int = 0, check: bool = True,
             workspace=None, max_memory_gb: float | None = None, max_substeps: int | None = None):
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
        Actuator limits (N m or N), positive (``inf`` for none); forces are clipped to
        ``[-limit, limit]`` and the time each coordinate spends clipped is recorded
        (``result.saturation_time``, ``result.saturation_fraction``).
    substeps : int
        RK4 sub-steps per sample period (at most ``max_substeps``).
    divergence_bound : float
        A run whose ``|q|`` or ``|qd|`` exceeds it stops as diverged.
    seed : int
        Seed of the measurement noise.
    check : bool
        Raise :class:`~robotadapt.errors.SimulationError` if the run stops early (default);
        ``False`` returns the frozen result with its ``status``.
    workspace : Workspace or (lower, upper), optional
        Box the plant is declared to stay in (bounds per coordinate, ``+-inf`` for none). A
        pair, or ``Workspace(lower, upper)``, ends the run at the first sample outside with
        status ``LEFT_WORKSPACE``; ``Workspace(lower, upper, stop=False)`` only records the
        first exit time and the time outside. The reference must lie inside it.
    max_memory_gb, max_substeps : optional
        Resource limits checked before compiling (:mod:`robotadapt.sim.limits`; defaults
        ``$ROBOTADAPT_MAX_MEMORY_GB`` or 8 GB of recorded time series,
        ``$ROBOTADAPT_MAX_SUBSTEPS`` or 1000).

    Returns
    -------
    SimulationResult

    Raises
    ------
    ModelError
        For invalid inputs (wrong shapes, a non-positive torque limit, event times outside the
        run, a reference outside the workspace) and for a run over the resource limits (the
        message gives the estimate and how to raise the limit).
    SimulationError
        With the time, state and reason, when ``check`` and the run fails.

    Notes
    -----
    The first call for a given structure (models, controller law, number of samples,
    ``substeps``, sensor kind, whether there is noise) compiles; later calls with other
    numbers reuse the program, and JAX's persistent cache (:mod:`robotadapt.sim.cache`) keeps
    it for later processes. One RK4 step per 1 ms sample agrees with 16 to about 1e-13 on the
    thesis runs (``docs/performance.md``); ``substeps=4`` is kept as the default margin.

    Examples
    --------
    >>> import robotadapt as ra
    >>> from robotadapt.reference import point_to_point
    >>> plant = ra.sam.complex_model(ra.sam.TABLE_4_1_TRUE)
    >>> controller = ra.ComputedTorque(plant, kp=36.0, kv=12.0)
    >>> reference = point_to_point([0.0, 0.8], [0.3, 1.2], duration=0.2, dt=0.01)
    >>> result = simulate(plant, controller, reference)
    >>> result.q.shape, int(result.status)
    ((21, 2), 0)
    >>> float(abs(result.error).max()) < 0.02   # an exact model, but forces held for 10 ms
    True
    """
    substeps = _substeps(substeps)
    arguments = prepare(plant, controller, reference, schedule=schedule, noise=noise, sensor=sensor,
                        torque_limit=torque_limit, divergence_bound=divergence_bound, seed=seed, workspace=workspace)
    check_size(arguments, substeps, max_memory_gb=max_memory_gb, max_substeps=max_substeps)
    enable_compilation_cache()
    plant_rest, controller_rest, splits = split_parts(arguments[0], arguments[1])
    result = _simulate_structured(plant_rest, controller_rest, splits, *arguments[2:], substeps)
    if check:
        result.raise_for_status()
    return result
