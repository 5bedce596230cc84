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
from .result import SimulationResult
from .scalarize import is_scalar_array, scalarize, to_scalars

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

    bound = parts.divergence_bound
    code = jnp.where(~jnp.all(jnp.isfinite(tau)), 4,
                     jnp.where(~(jnp.all(jnp.isfinite(q)) & jnp.all(jnp.isfinite(qd))), 1,
                               jnp.where(~(plant.validity_margin(q) > 0), 2,
                                         jnp.where(jnp.any(jnp.abs(q) > bound) | jnp.any(jnp.abs(qd) > bound), 3, 0))))
    running = carry.status == 0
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
                  failure_q=jnp.full((n,), jnp.nan), failure_qd=jnp.full((n,), jnp.nan))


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


def _run(plant, controller, reference, schedule, noise, sensor, torque_limit, divergence_bound, key, substeps, layout,
         copy_limit):
    t = reference.t
    dt = t[1] - t[0]
    parts = _Parts(plant, controller, schedule, noise, sensor, torque_limit, divergence_bound, dt)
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
    )


@eqx.filter_jit
def _simulate(plant, controller, reference, schedule, noise, sensor, torque_limit, divergence_bound, key, substeps,
              layout="scalar", copy_limit=None):
    """The compiled loop on the arguments :func:`prepare` returns; every array leaf is traced.

    Batched runners ``vmap`` it over any numeric leaf (``substeps``, ``layout`` and
    ``copy_limit`` are static); :func:`robotadapt.sim.batch.simulate_batch` does that for you.
    :func:`simulate` and :func:`robotadapt.sim.batch.simulate_batch` compile the faster
    :func:`_simulate_structured`, which fixes the models' geometry as constants.
    """
    return _run(plant, controller, reference, schedule, noise, sensor, torque_limit, divergence_bound, key,
                substeps, layout, copy_limit)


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
                         divergence_bound, key, substeps, layout="scalar", copy_limit=None):
    """:func:`_simulate` with the plant's and the controller model's geometry compiled as constants."""
    plant_split, model_split = splits
    plant = merge_structure(plant_rest, plant_split)
    controller = eqx.tree_at(lambda c: c.model, controller_rest, merge_structure(controller_rest.model, model_split))
    return _run(plant, controller, reference, schedule, noise, sensor, torque_limit, divergence_bound, key,
                substeps, layout, copy_limit)


def _per_coordinate(value, n):
    """``value`` broadcast to shape ``(n,)`` as float64; NumPy for concrete values (no compilation)."""
    if isinstance(value, jax.core.Tracer):
        return jnp.broadcast_to(jnp.asarray(value, dtype=float), (n,))
    return jnp.asarray(np.broadcast_to(np.asarray(value, dtype=float), (n,)))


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
                         f"{float(steps.min()):g} to {float(steps.max()):g} s")
    schedule = ParameterSchedule.constant(plant.parameters) if schedule is None else schedule
    if schedule.values.shape[-1] != plant.parameters.shape[0]:
        raise ModelError(f"the schedule's parameter vectors have {schedule.values.shape[-1]} entries, "
                         f"the plant has {plant.parameters.shape[0]}")
    if noise is not None and not isinstance(noise, MeasurementNoise):
        raise ModelError(f"noise must be a MeasurementNoise, got {type(noise).__name__}")
    sensor = SensorOptions() if sensor is None else sensor
    limit = _per_coordinate(np.inf if torque_limit is None else torque_limit, n)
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
    if int(substeps) < 1:
        raise ModelError(f"substeps must be a positive integer, got {substeps!r}")
    arguments = prepare(plant, controller, reference, schedule=schedule, noise=noise, sensor=sensor,
                        torque_limit=torque_limit, divergence_bound=divergence_bound, seed=seed)
    enable_compilation_cache()
    plant_rest, controller_rest, splits = split_parts(arguments[0], arguments[1])
    result = _simulate_structured(plant_rest, controller_rest, splits, *arguments[2:], int(substeps))
    if check:
        result.raise_for_status()
    return result
