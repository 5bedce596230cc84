"""Many closed-loop runs that differ only in numbers, as one vectorised program.

A payload sweep, a grid of gains or adaptation gains, true or estimated parameters, noise
seeds: runs whose models, laws and options have the same *structure* and differ only in array
values. :func:`simulate_batch` validates every run like :func:`~robotadapt.sim.simulate`,
stacks their numbers and ``vmap``-s the compiled loop over them, scalar by scalar (every
scalar of the loop becomes one ``(batch,)`` vector), so the batch costs one compilation and
runs far faster than a loop of :func:`~robotadapt.sim.simulate` calls. Its results equal the
loop's (``tests/test_batch.py``).

The runs share the reference trajectory, the sensor options and ``substeps``; everything else
(plant, controller, schedule, noise, torque limit, divergence bound, seed, workspace) is per run.
An online reference (:class:`~robotadapt.reference.OnlineAdmittance`) is per run too: its
force transducer draws from each run's seed, and a run's own ``Run.reference`` (same
structure, other numbers: noise levels, gains, pushes) replaces the shared one.
"""

from __future__ import annotations

from .. import _jax  # noqa: F401 -- JAX's 64-bit mode on before any array (robotadapt._jax)

import importlib
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np

from ..errors import ModelError
from .backend import choose_backend, run_on_backend
from .cache import enable_compilation_cache
from ..limits import check_run_size
from .scalarize import BATCH_COPY_LIMIT
from ._structure import _Static, _static_key, split_parts

# ``robotadapt.sim.simulate`` is shadowed by the function of that name in the package namespace.
_sim = importlib.import_module("robotadapt.sim.simulate")


@dataclass(frozen=True)
class Run:
    """One run of a batch: what differs from run to run.

    Attributes
    ----------
    plant : AbstractModel
    controller : AbstractController
    schedule : ParameterSchedule, optional
    noise : MeasurementNoise, optional
    torque_limit : array_like, optional
        Actuator limits (N m or N), shape ``(n,)`` or scalar.
    divergence_bound : float
    seed : int
        Seed of the measurement noise.
    workspace : Workspace or (lower, upper), optional
        The box the plant is declared to stay in (see :func:`~robotadapt.sim.simulate`).
    reference : OnlineAdmittance, optional
        This run's online reference, in place of the batch's (e.g. another noise level).
    """

    plant: Any
    controller: Any
    schedule: Any = None
    noise: Any = None
    torque_limit: Any = None
    divergence_bound: float = 1e6
    seed: int = 0
    workspace: Any = None
    reference: Any = None


class _Prepared:
    """A validated run, flattened once: its leaves, which of them are traced numbers, and its structure key.

    ``dynamic`` (the array leaves of ``(plant_rest, controller_rest, schedule, noise, limit,
    bound, key, workspace[, online reference])``, the rest ``None``) and ``static`` (everything
    else, a :class:`_Static`) are built on demand: a batch builds them for its first run only and
    stacks the other runs' array leaves position by position.
    """

    __slots__ = ("leaves", "treedef", "arrays", "splits", "_key")

    def __init__(self, leaves, treedef, splits):
        self.leaves = leaves
        self.treedef = treedef
        self.arrays = tuple(i for i, leaf in enumerate(leaves) if eqx.is_array(leaf))
        self.splits = splits
        self._key = None

    @property
    def key(self):
        """Grouping key: runs with equal keys batch together (one compiled program)."""
        if self._key is None:
            arrays = set(self.arrays)
            static = [leaf for i, leaf in enumerate(self.leaves) if i not in arrays]
            self._key = (self.treedef, tuple((i, np.shape(self.leaves[i]), self.leaves[i].dtype) for i in self.arrays),
                         _static_key(static), self.splits)
        return self._key

    def same_structure(self, other) -> bool:
        """``self.key == other.key``, without the keys when the non-array leaves are the very same objects."""
        if self.treedef != other.treedef or self.arrays != other.arrays or self.splits != other.splits:
            return False
        arrays = set(self.arrays)
        if all(mine is theirs for i, (mine, theirs) in enumerate(zip(self.leaves, other.leaves)) if i not in arrays) \
                and all(np.shape(self.leaves[i]) == np.shape(other.leaves[i])
                        and self.leaves[i].dtype == other.leaves[i].dtype for i in self.arrays):
            return True
        return self.key == other.key

    @property
    def dynamic(self):
        arrays = set(self.arrays)
        return jax.tree.unflatten(self.treedef, [leaf if i in arrays else None for i, leaf in enumerate(self.leaves)])

    @property
    def static(self):
        arrays = set(self.arrays)
        return _Static(jax.tree.unflatten(self.treedef, [None if i in arrays else leaf
                                                         for i, leaf in enumerate(self.leaves)]))


def _online(reference) -> bool:
    return isinstance(reference, _sim.OnlineAdmittance)


def _prepare(run: Run, reference, sensor) -> _Prepared:
    if run.reference is not None:
        if not _online(run.reference):
            raise ModelError(f"Run.reference must be an OnlineAdmittance (a sampled trajectory is shared by the "
                             f"batch: pass it to simulate_batch), got {type(run.reference).__name__}")
        reference = run.reference
    arguments = _sim.prepare(run.plant, run.controller, reference, schedule=run.schedule, noise=run.noise,
                             sensor=sensor, torque_limit=run.torque_limit, divergence_bound=run.divergence_bound,
                             seed=run.seed, workspace=run.workspace)
    plant_rest, controller_rest, splits = split_parts(arguments[0], arguments[1])
    per_run = (plant_rest, controller_rest, arguments[3], arguments[4], arguments[6], arguments[7], arguments[8],
               arguments[9])
    if _online(reference):
        per_run = per_run + (reference,)
    leaves, treedef = jax.tree.flatten(per_run)
    return _Prepared(leaves, treedef, splits)


_PREPARED: dict = {}


def _prepared(run: Run, reference, sensor) -> _Prepared:
    """:func:`_prepare`, remembered for these very objects (all immutable), so runs grouped by
    :func:`structure_key` and then batched are validated once."""
    return _sim._memo_by_identity(_PREPARED, (run, reference, sensor), lambda: _prepare(run, reference, sensor),
                                  limit=8192)


def structure_key(run: Run, reference, sensor=None):
    """The key under which runs batch together: equal keys mean one compiled program.

    Runs differ in key when their models, laws or options differ in structure (joint kinds,
    number of parameters or events, noise or none, a static option) or in geometry (DH
    constants, gravity, a parameter map).
    """
    return _prepared(run, reference, sensor).key


def _stack(prepared):
    """The runs' array leaves stacked position by position with NumPy, as the first run's ``dynamic`` tree
    (a leading run axis on every leaf); a leaf object shared by runs is converted once."""
    first = prepared[0]
    converted = {}

    def array(leaf):
        hit = converted.get(id(leaf))
        if hit is None:
            hit = converted[id(leaf)] = (leaf, np.asarray(leaf))
        return hit[1]

    stacked = {i: np.stack([array(item.leaves[i]) for item in prepared]) for i in first.arrays}
    return jax.tree.unflatten(first.treedef, [stacked.get(i) for i in range(len(first.leaves))])


@eqx.filter_jit
def _batched(dynamic, static, splits, reference, sensor, substeps, summary, copy_limit, layout):
    def one(dynamic_run):
        plant_rest, controller_rest, schedule, noise, limit, bound, key, workspace, *online = eqx.combine(
            dynamic_run, static.tree)
        run_reference = online[0] if online else reference
        plant_split, model_split = splits
        plant = _sim.merge_structure(plant_rest, plant_split)
        controller = eqx.tree_at(lambda c: c.model, controller_rest,
                                 _sim.merge_structure(controller_rest.model, model_split))
        result = _sim._run(plant, controller, run_reference, schedule, noise, sensor, limit, bound, key, workspace,
                           substeps, layout, copy_limit)
        return result if summary is None else summary(result, plant, schedule)

    return jax.vmap(one)(dynamic)


_SHARED = np.zeros(0)
"""Placeholder of a block's shared signals (``t`` and the desired ones) until they are set once."""


BLOCK_SIZE = 1024
"""Default most runs per compiled call of :func:`simulate_batch`. Measured on the thesis run
(docs/performance.md): the cost per run and sample is flat up to about 1 000 runs and grows
beyond (2x at 10 000), when a block's state no longer fits the caches."""


def simulate_batch(runs: Sequence[Run], reference, *, sensor=None, substeps: int = 4,
                   summary: Callable | None = None, batch_size: int | None = None, check: bool = False,
                   layout: str = "scalar", block_size: int | None = BLOCK_SIZE, max_memory_gb: float | None = None,
                   max_substeps: int | None = None, backend: str | None = None, threads: int | None = None):
    """Simulate runs that differ only in numbers as one vectorised program.

    Parameters
    ----------
    runs : sequence of Run
        At least one; all must have the same :func:`structure_key`.
    reference : Trajectory or OnlineAdmittance
        The desired trajectory every run tracks (an online one unless a run gives its own).
    sensor : SensorOptions, optional
    substeps : int
        RK4 sub-steps per sample period.
    summary : callable, optional
        ``summary(result, plant, schedule) -> pytree of scalars``, evaluated inside the compiled
        program for each run (e.g. :class:`robotadapt.study.metrics.RunMetrics`); then only those
        numbers are returned, not the time series. Must be hashable and stable (a
        module-level function or a frozen dataclass), since it is part of the compiled
        program's identity.
    batch_size : int, optional
        Pad the batch (by repeating the first run) to this many runs, so batches of
        different lengths share one compiled program; the padding is dropped from the result.
    check : bool
        Raise :class:`~robotadapt.errors.SimulationError` for the first failed run.
    layout : {"scalar", "stacked"}
        The loop's layout (``docs/performance.md``); ``"stacked"`` only for comparisons.
    block_size : int or None
        Most runs per compiled call (default :data:`BLOCK_SIZE`): a larger batch runs block by
        block through one program (the last block padded), which keeps each block's state in
        the CPU caches; ``None`` runs the whole batch at once.
    max_memory_gb, max_substeps : optional
        Resource limits (:mod:`robotadapt.limits`), checked before compiling: the time
        series of all runs (without ``summary``) and ``substeps``.
    backend : {None, "native", "jax"}
        Where the runs go (:mod:`robotadapt.sim.backend`): ``"native"``, every run's loop in C,
        the runs of a block shared among ``threads`` threads (no padding: ``batch_size`` is
        only checked; ``layout`` is the JAX program's); ``"jax"``, one ``vmap``-ed program per
        block. ``None`` (default): native where a C compiler is found, JAX otherwise; online
        references always run on JAX.
    threads : int, optional
        Threads of a native batch (default: the CPUs this process may use,
        :func:`robotadapt.native.default_threads`); ignored by JAX.

    Returns
    -------
    SimulationResult or pytree
        NumPy arrays with a leading batch axis of ``len(runs)``: the results (``result.q[i]``
        is run ``i``'s; ``t`` and the desired signals, shared by all runs, have none), or the
        summaries.

    Raises
    ------
    ModelError
        For an invalid run (as :func:`~robotadapt.sim.simulate` would raise), runs whose
        structures differ (the message names the first that differs from run 0), or a batch
        over the resource limits.

    Examples
    --------
    >>> import jax.numpy as jnp, robotadapt as ra
    >>> from robotadapt.reference import point_to_point
    >>> plant = ra.sam.complex_model(ra.sam.TABLE_4_1_TRUE)
    >>> model = ra.sam.simple_parameter_model()
    >>> reference = point_to_point([0.0, 0.8], [0.3, 1.2], duration=0.1, dt=0.01)
    >>> runs = [Run(plant, ra.ComputedTorque(model, kp, 2 * kp ** 0.5)) for kp in (16.0, 36.0, 64.0)]
    >>> simulate_batch(runs, reference).q.shape
    (3, 11, 2)
    """
    runs = list(runs)
    if not runs:
        raise ModelError("simulate_batch needs at least one run, got none")
    if layout not in ("scalar", "stacked"):
        raise ModelError(f"layout must be 'scalar' or 'stacked', got {layout!r}")
    if threads is not None and (isinstance(threads, bool) or not isinstance(threads, int) or threads < 1):
        raise ModelError(f"threads must be a positive integer, got {threads!r}")
    name, why = choose_backend(backend)
    substeps = _sim._substeps(substeps)
    if batch_size is not None and int(batch_size) < len(runs):
        raise ModelError(f"batch_size = {batch_size} is smaller than the {len(runs)} runs given")
    sensor = _sim.SensorOptions() if sensor is None else sensor
    prepared = [_prepared(run, reference, sensor) for run in runs]
    online = _online(reference) or any(run.reference is not None for run in runs)
    # With a summary only numbers per run come back; without, every run's time series.
    check_run_size(np.shape(reference.t)[0], runs[0].plant.n_dof, runs[0].controller.model.parameters.shape[0],
                   substeps, runs=1 if summary is not None else max(len(runs), int(batch_size or 0)),
                   memory_gb=max_memory_gb, substeps_limit=max_substeps)
    first = prepared[0]
    for index, item in enumerate(prepared[1:], start=1):
        if not item.same_structure(first):
            raise ModelError(
                f"run {index} differs in structure from run 0 (models, law, options or geometry), so they cannot "
                f"share one compiled program; group runs by robotadapt.sim.batch.structure_key and batch each group"
            )
    if block_size is not None and int(block_size) < 1:
        raise ModelError(f"block_size must be a positive integer or None, got {block_size!r}")
    count = len(prepared)
    if backend is None and online:
        name, why = "jax", "an online reference (generated in the loop from the measured force) runs on JAX"
    if name == "native" and online:
        from ..native._errors import UnsupportedOperation

        raise UnsupportedOperation("the native loop takes sampled references; a batch with an online reference "
                                   "(OnlineAdmittance) runs on the JAX backend: pass backend='jax'")
    enable_compilation_cache()

    static = first.static

    def run_jax(stacked):
        out = _batched(jax.tree.map(jnp.asarray, stacked), static, first.splits, None if online else reference,
                       sensor, substeps, summary, BATCH_COPY_LIMIT if layout == "scalar" else None, layout)
        return jax.tree.map(lambda leaf: np.asarray(leaf) if eqx.is_array(leaf) else leaf, out)

    def run_native(stacked):
        from ..native._simulate import batched

        return batched(stacked, static, first.splits, reference, sensor, substeps, summary, threads=threads)

    def blocks(run_block, total):
        size = total if block_size is None else min(total, int(block_size))
        padded = prepared + [first] * (-(-total // size) * size - count)
        outputs = []
        for start in range(0, len(padded), size):
            # Stacked and sliced with NumPy: no small eager programs to compile for a new batch length.
            stacked = _stack(padded[start:start + size])
            out = run_block(stacked)
            if summary is None and not online:
                # The shared signals are set from the reference below (vmap batches them; C does not).
                out = eqx.tree_at(lambda r: (r.t, r.q_desired, r.qd_desired, r.qdd_desired), out, (_SHARED,) * 4)
            outputs.append(out)
        return outputs

    # The C loop has no compiled batch length (no padding); a NativeUnavailable comes while building the
    # program, before any run.
    outputs = run_on_backend(name, why, explicit=backend is not None, native=lambda: blocks(run_native, count),
                             jax=lambda: blocks(run_jax, batch_size or count))
    out = jax.tree.map(lambda *leaves: np.concatenate(leaves)[:count] if isinstance(leaves[0], np.ndarray)
                       else leaves[0], *outputs)
    if summary is None:
        # Shared, unbatched fields come back batched from vmap; keep them as the loop gives them
        # (an online reference's desired signals are per run).
        if online:
            out = eqx.tree_at(lambda r: r.t, out, np.asarray(reference.t))
        else:
            out = eqx.tree_at(lambda r: (r.t, r.q_desired, r.qd_desired, r.qdd_desired), out,
                              tuple(np.asarray(x) for x in (reference.t, reference.q, reference.qd, reference.qdd)))
        if check:
            out.raise_for_status()
    return out
