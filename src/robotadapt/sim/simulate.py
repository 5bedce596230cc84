"""The closed-loop simulator: plant, sensor, controller and adaptation in one compiled loop.

:func:`simulate` validates a run (:func:`prepare`), checks its size
(:mod:`robotadapt.limits`) and runs the compiled loop: one ``lax.scan`` step per
controller sample, whose physics (sensor, controller, actuator limits, RK4 of the plant,
checks) is in :mod:`robotadapt.sim._loop`.

Speed (``docs/performance.md``): the step is evaluated scalar by scalar
(:mod:`robotadapt.sim.scalarize`), and :func:`simulate` compiles the models' geometry (DH
constants, gravity, parameter maps) as constants while every parameter, gain, schedule value
and seed stays a run-time input, so a new payload, estimate or gain does not recompile
(:mod:`robotadapt.sim._structure`).
"""

from __future__ import annotations

from .. import _jax  # noqa: F401 -- JAX's 64-bit mode on before any array (robotadapt._jax)

import operator

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np

from ..control.base import AbstractController, Setpoint
from ..errors import ModelError
from ..model.base import AbstractModel
from ..registry import BACKENDS
from ..reference._admittance import OnlineAdmittance
from ._loop import _initial_carry, _Parts, _scan, _Step
from ._structure import (  # noqa: F401 -- re-exported: sim.batch and the tests use them from here
    Structure,
    _memo_by_identity,
    merge_structure,
    split_parts,
    split_structure,
)
from .backend import choose_backend, run_on_backend
from .cache import enable_compilation_cache
from .events import MeasurementNoise, ParameterSchedule
from ..limits import check_run_size
from .result import SimulationResult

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
        # NumPy arrays for concrete bounds (no JAX dispatch: sweeps build one per run), traced ones kept
        self.lower = _numbers(lower, "workspace lower bound")
        self.upper = _numbers(upper, "workspace upper bound")
        self.stop = jnp.asarray(stop, dtype=bool) if isinstance(stop, jax.core.Tracer) else np.asarray(stop, dtype=bool)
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


def _reference_keys(key, n_samples):
    """Per-sample keys of an online reference's readings: a stream of the run's key apart from the
    measurement noise's ``fold_in(key, k)``."""
    stream = jax.random.split(key)[1]
    return jax.vmap(lambda i: jax.random.fold_in(stream, i))(jnp.arange(n_samples))


def _run(plant, controller, reference, schedule, noise, sensor, torque_limit, divergence_bound, key, workspace,
         substeps, layout, copy_limit):
    online = isinstance(reference, OnlineAdmittance)
    t = reference.t
    dt = t[1] - t[0]
    parts = _Parts(plant, controller, schedule, noise, sensor, torque_limit, divergence_bound, workspace, dt,
                   reference if online else None)
    n_samples = t.shape[0]
    keys = None if noise is None else jax.vmap(lambda i: jax.random.fold_in(key, i))(jnp.arange(n_samples))
    t_next = jnp.concatenate([t[1:], t[-1:] + dt])
    if online:
        reference_keys = _reference_keys(key, n_samples)
        # Sample k's step advances the reference to k + 1, whose reading uses key k + 1.
        inputs = _Step(index=jnp.arange(n_samples), t=t, t_next=t_next, setpoint=None, key=keys,
                       reference_key=jnp.concatenate([reference_keys[1:], reference_keys[-1:]]))
        carry = _initial_carry(parts, reference, reference.start(reference_keys[0]))
        final, (q, qd, qdd, tau, estimates, desired) = _scan(parts, carry, inputs, substeps, layout, copy_limit)
    else:
        inputs = _Step(index=jnp.arange(n_samples), t=t, t_next=t_next,
                       setpoint=Setpoint(reference.q, reference.qd, reference.qdd), key=keys)
        final, (q, qd, qdd, tau, estimates) = _scan(parts, _initial_carry(parts, reference), inputs, substeps,
                                                     layout, copy_limit)
        desired = reference
    return SimulationResult(
        t=t, q=q, qd=qd, qdd=qdd, q_desired=desired.q, qd_desired=desired.qd,
        qdd_desired=desired.qdd, tau=tau, estimates=estimates, status=final.status,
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
    """``value`` broadcast to shape ``(n,)`` as float64: a NumPy array for concrete values (no JAX dispatch;
    the compiled loop traces NumPy and JAX arrays alike), a JAX one for traced values."""
    if isinstance(value, jax.core.Tracer):
        return jnp.broadcast_to(jnp.asarray(value, dtype=float), (n,))
    return np.array(np.broadcast_to(np.asarray(value, dtype=float), (n,)))


def _concrete(value):
    return not any(isinstance(leaf, jax.core.Tracer) for leaf in jax.tree.leaves(value))


_UNLIMITED: dict = {}


def _torque_limit(value, n):
    """The actuator limits as shape ``(n,)``: positive numbers (``inf`` for none), or a :class:`ModelError`."""
    if value is None:
        if n not in _UNLIMITED:
            _UNLIMITED[n] = _per_coordinate(np.inf, n)
            _UNLIMITED[n].flags.writeable = False    # shared by every run without limits
        return _UNLIMITED[n]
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


_UNBOUNDED: dict = {}


_WORKSPACES: dict = {}


def _workspace(value, reference, plant):
    """A :class:`Workspace` of shape ``(n,)`` bounds from ``None``, a ``(lower, upper)`` pair or a Workspace.

    A concrete Workspace checked against a concrete reference is remembered per (workspace,
    reference, plant) object (batches and sweeps share them), so its check runs once.
    """
    if isinstance(value, Workspace) and not isinstance(reference, OnlineAdmittance) and _concrete(value) \
            and _concrete(reference.q):
        return _memo_by_identity(_WORKSPACES, (value, reference, plant), lambda: _checked_workspace(value, reference,
                                                                                                   plant))
    return _checked_workspace(value, reference, plant)


def _checked_workspace(value, reference, plant):
    """:func:`_workspace` without the memo."""
    n = plant.n_dof
    if value is None:
        # No workspace: every run of a batch gets the same (immutable) unbounded box, built once.
        if n not in _UNBOUNDED:
            _UNBOUNDED[n] = Workspace(_per_coordinate(-np.inf, n), _per_coordinate(np.inf, n), True)
        return _UNBOUNDED[n]
    if not isinstance(value, Workspace):
        if isinstance(value, (str, bytes)) or not hasattr(value, "__len__") or len(value) != 2:
            raise ModelError(f"workspace must be a Workspace or a (lower, upper) pair of bounds, got {value!r}")
        value = Workspace(*value)
    shapes = (np.shape(value.lower), np.shape(value.upper))
    if any(len(shape) > 1 or (shape and shape[0] not in (1, n)) for shape in shapes):
        raise ModelError(f"workspace bounds must be scalars or have shape ({n},), got shapes {shapes}")
    box = Workspace(_per_coordinate(value.lower, n), _per_coordinate(value.upper, n), value.stop) \
        if _concrete(value) else value
    if not _concrete(box) or isinstance(reference, OnlineAdmittance) or not _concrete(reference.q):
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


def _key(seed):
    """``jax.random.PRNGKey(seed)`` of a checked seed; for an integer and the default threefry PRNG, the same
    two words computed with NumPy (no JAX dispatch: ``[seed >> 32, seed & 0xFFFFFFFF]`` as uint32, the seed
    in two's complement; ``tests/test_batch_prepare.py`` compares them)."""
    if isinstance(seed, int) and jax.config.jax_default_prng_impl == "threefry2x32" and jax.config.jax_enable_x64:
        return np.array([(seed >> 32) & 0xFFFFFFFF, seed & 0xFFFFFFFF], dtype=np.uint32)
    return jax.random.PRNGKey(seed)


_PARAMETERS: dict = {}


def _parameters(plant):
    """``plant.parameters``, remembered per plant object when concrete (models are immutable; computing
    them from a chain's links costs about a millisecond, and a batch's runs share their plant)."""
    hit = _PARAMETERS.get(id(plant))
    if hit is not None and hit[0] is plant:
        return hit[1]
    parameters = plant.parameters
    if not isinstance(parameters, jax.core.Tracer):
        if len(_PARAMETERS) > 1024:
            _PARAMETERS.clear()
        _PARAMETERS[id(plant)] = (plant, parameters)
    return parameters


_TIMES: dict = {}


def _sampled_times(reference, n):
    """The sample times of a sampled reference (``t, q, qd, qdd`` arrays), checked; NumPy ``(N,)``.

    Remembered per reference object when it is an (immutable) module: a batch's runs share it.
    """
    if isinstance(reference, eqx.Module):
        return _memo_by_identity(_TIMES.setdefault(n, {}), (reference,), lambda: _checked_times(reference, n))
    return _checked_times(reference, n)


def _checked_times(reference, n):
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
    return t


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
    if isinstance(reference, OnlineAdmittance):
        if reference.n_dof != n:
            raise ModelError(f"the online reference drives {reference.n_dof} coordinates, the plant has {n}")
        t = np.asarray(reference.t)
    else:
        t = _sampled_times(reference, n)
    parameters = _parameters(plant)
    schedule = ParameterSchedule.constant(parameters) if schedule is None else schedule
    if not isinstance(schedule, ParameterSchedule):
        raise ModelError(f"schedule must be a ParameterSchedule, got {type(schedule).__name__}")
    if schedule.values.shape[-1] != parameters.shape[0]:
        raise ModelError(f"the schedule's parameter vectors have {schedule.values.shape[-1]} entries, "
                         f"the plant has {parameters.shape[0]}")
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
        # a NumPy float64 scalar array: the compiled loop traces it like a JAX array
    else:
        bound = jnp.asarray(divergence_bound, dtype=float)
    box = _workspace(workspace, reference, plant)
    return (plant, controller, reference, schedule, noise, sensor, limit, bound, _key(_seed(seed)), box)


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
    """:func:`~robotadapt.limits.check_run_size` of the prepared ``arguments`` (before any compilation)."""
    plant, controller, reference = arguments[:3]
    check_run_size(np.shape(reference.t)[0], plant.n_dof, controller.model.parameters.shape[0], substeps, runs=runs,
                   memory_gb=max_memory_gb, substeps_limit=max_substeps)


def simulate(plant, controller, reference, *, schedule=None, noise=None, sensor=None, torque_limit=None,
             substeps: int = 4, divergence_bound: float = 1e6, seed: int = 0, check: bool = True,
             workspace=None, max_memory_gb: float | None = None, max_substeps: int | None = None,
             backend: str | None = None):
    """Simulate a plant under a controller tracking a reference.

    Parameters
    ----------
    plant : AbstractModel
        The "true" system (e.g. :func:`robotadapt.sam.complex_model`).
    controller : AbstractController
        Holds its own model, which normally differs from the plant.
    reference : Trajectory or OnlineAdmittance
        Desired ``q, qd, qdd`` at uniformly spaced times ``t`` (the controller's samples);
        the plant starts at the first desired state. An
        :class:`~robotadapt.reference.OnlineAdmittance` generates them inside the loop from the
        force its transducer measures (drawn from ``seed``); its path is checked after the run
        (:func:`~robotadapt.reference.check_path`) when ``check``.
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
        Seed of the measurement noise and of an online reference's force transducer.
    check : bool
        Raise :class:`~robotadapt.errors.SimulationError` if the run stops early (default),
        and :class:`~robotadapt.errors.ModelError` if an online reference's path went
        near-singular or out of its bounds; ``False`` returns the result with its ``status``.
    workspace : Workspace or (lower, upper), optional
        Box the plant is declared to stay in (bounds per coordinate, ``+-inf`` for none). A
        pair, or ``Workspace(lower, upper)``, ends the run at the first sample outside with
        status ``LEFT_WORKSPACE``; ``Workspace(lower, upper, stop=False)`` only records the
        first exit time and the time outside. The reference must lie inside it.
    max_memory_gb, max_substeps : optional
        Resource limits checked before compiling (:mod:`robotadapt.limits`; defaults
        ``$ROBOTADAPT_MAX_MEMORY_GB`` or 8 GB of recorded time series,
        ``$ROBOTADAPT_MAX_SUBSTEPS`` or 1000).
    backend : {None, "native", "jax"}
        Where the loop runs (:data:`robotadapt.registry.BACKENDS`): the same loop emitted as C
        and run in one foreign call (:mod:`robotadapt.native`; NumPy results), or the compiled
        JAX scan (JAX results; differentiable). Equal to rounding (<= 1e-12 relative,
        ``tests/test_native.py``). ``None`` (default): :func:`robotadapt.sim.backend.choose_backend`
        (native where a C compiler is found); traced inputs (``jax.grad``, ``jit``) always run
        on JAX, and a run the native loop cannot serve falls back to JAX with a warning.

    Returns
    -------
    SimulationResult

    Raises
    ------
    ModelError
        For invalid inputs (wrong shapes, a non-positive torque limit, event times outside the
        run, a reference outside the workspace) and for a run over the resource limits (the
        message gives the estimate and how to raise the limit).
    robotadapt.native.NativeUnavailable
        With ``backend="native"``, when no C compiler works or the loop holds an operation
        the emitter cannot translate (the message names it).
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
    name, why = choose_backend(backend)   # an unknown name is a ConfigError listing the known ones
    if backend is None and isinstance(reference, OnlineAdmittance):
        name, why = "jax", "an online reference (generated in the loop from the measured force) runs on JAX"
    elif backend is None and not _concrete(
            (plant, controller, reference, schedule, noise, sensor, torque_limit, divergence_bound, seed, workspace)):
        name, why = "jax", "traced inputs (jax.grad, jit, vmap) run on JAX, the backend that transforms"
    arguments = prepare(plant, controller, reference, schedule=schedule, noise=noise, sensor=sensor,
                        torque_limit=torque_limit, divergence_bound=divergence_bound, seed=seed, workspace=workspace)
    check_size(arguments, substeps, max_memory_gb=max_memory_gb, max_substeps=max_substeps)
    enable_compilation_cache()
    plant_rest, controller_rest, splits = split_parts(arguments[0], arguments[1])
    loop_arguments = (plant_rest, controller_rest, splits, *arguments[2:], substeps)
    result = run_on_backend(name, why, explicit=backend is not None,
                            native=lambda: BACKENDS.load("native")(*loop_arguments),
                            jax=lambda: BACKENDS.load("jax")(*loop_arguments))
    if check:
        result.raise_for_status()
        if isinstance(reference, OnlineAdmittance):
            reference.check(result.q_desired, result.qd_desired, result.qdd_desired)
    return result
