"""``simulate`` and ``simulate_batch`` on the native backend: the whole closed loop in C.

The runs are validated and split exactly as the JAX path does it (:func:`robotadapt.sim.simulate.prepare`,
:func:`robotadapt.sim.batch._prepare`), the loop is :class:`~robotadapt.native._program.LoopProgram`
(one foreign call per run, or per thread's share of a batch, the GIL released), and the results
are the same :class:`~robotadapt.sim.SimulationResult` fields as NumPy arrays.

Two entry points take the JAX path's own compiled-call arguments, so that
:func:`robotadapt.sim.simulate` and :func:`robotadapt.sim.simulate_batch` can choose a backend by
replacing one call: :func:`simulate_structured` (for ``_simulate_structured``) and
:func:`batched` (for ``robotadapt.sim.batch._batched``).
"""

from __future__ import annotations

import os

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np

from ..reference._admittance import OnlineAdmittance
from ..sim._loop import _Parts
from ..sim._structure import _Static, merge_structure
from ..sim.result import SimulationResult
from . import _graphs
from ._program import LoopProgram, _First, sample_steps
from ._errors import UnsupportedOperation


_PROGRAMS: dict = {}


def default_threads() -> int:
    """Threads of a native batch by default: the CPUs this process may run on."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except AttributeError:   # not on Linux
        return max(1, os.cpu_count() or 1)


def _as_jax(tree):
    """Every array leaf a ``jax.Array``: what they are under ``filter_jit`` (run-time inputs)."""
    return jax.tree.map(lambda leaf: jnp.asarray(leaf) if eqx.is_array(leaf) else leaf, tree)


def _keys(key, n):
    return jax.vmap(lambda i: jax.random.fold_in(key, i))(jnp.arange(n))


_keys_batched = jax.jit(jax.vmap(_keys, in_axes=(0, None)), static_argnums=1)


def _parts(dynamic, static, splits, sensor, dt):
    """The loop's ``_Parts`` of a (stacked) batch, as ``robotadapt.sim.batch._batched`` rebuilds one run's."""
    plant_rest, controller_rest, schedule, noise, limit, bound, _key, workspace = eqx.combine(dynamic, static.tree)
    plant = merge_structure(plant_rest, splits[0])
    controller = eqx.tree_at(lambda c: c.model, controller_rest,
                             merge_structure(controller_rest.model, splits[1]))
    return _Parts(plant, controller, schedule, noise, sensor, limit, bound, workspace, dt)


def _streaming(summary) -> bool:
    """Whether the loop accumulates ``summary`` itself (:class:`~robotadapt.study.metrics.RunMetrics`)."""
    if summary is None:
        return False
    from ..study.metrics import RunMetrics

    return isinstance(summary, RunMetrics)


def _program(dynamic, static, splits, reference, sensor, substeps, summary=None):
    """The :class:`LoopProgram` of this structure (built once per process and structure).

    ``summary``: a streaming summary (:func:`_streaming`) the loop accumulates, or ``None``.
    """
    leaves = jax.tree.leaves(dynamic)
    key = (jax.tree.structure(dynamic), tuple((np.shape(leaf)[1:], str(leaf.dtype)) for leaf in leaves), static,
           splits, _Static(eqx.filter(sensor, eqx.is_array, inverse=True)), substeps,
           np.shape(reference.q)[1], summary)
    program = _PROGRAMS.get(key)
    if program is None:
        one_run = jax.tree.map(lambda leaf: jax.ShapeDtypeStruct(np.shape(leaf)[1:], leaf.dtype), dynamic)
        abstract_sensor = jax.tree.map(lambda leaf: jax.ShapeDtypeStruct(np.shape(leaf), leaf.dtype)
                                       if eqx.is_array(leaf) else leaf, sensor)
        parts = _parts(one_run, static, splits, abstract_sensor, jax.ShapeDtypeStruct((), np.float64))
        parts_dynamic, parts_static = eqx.partition(parts, lambda leaf: isinstance(leaf, jax.ShapeDtypeStruct))
        n = np.shape(reference.q)[1]
        first = _First(*(jax.ShapeDtypeStruct((1,) + shape, np.float64) for shape in ((), (n,), (n,), (n,))))
        per_run_key = dynamic[6]
        x = sample_steps(reference)
        x = jax.tree.map(lambda leaf: jax.ShapeDtypeStruct(np.shape(leaf)[1:], np.asarray(leaf).dtype), x)
        if parts.noise is not None:
            x = eqx.tree_at(lambda s: s.key, x, jax.ShapeDtypeStruct(np.shape(per_run_key)[1:], per_run_key.dtype),
                            is_leaf=lambda v: v is None)
        disk_key = _graphs.structure_key(one_run, static.tree, splits, eqx.filter(sensor, eqx.is_array, inverse=True),
                                         substeps, n, summary)
        if summary is not None:
            events = jax.ShapeDtypeStruct(np.shape(parts.schedule.times), np.float64)
            parts_dynamic = (parts_dynamic, events)
        program = LoopProgram(parts_dynamic, parts_static, first, x, substeps, cache_key=disk_key, summary=summary)
        if len(_PROGRAMS) > 64:
            _PROGRAMS.clear()
        _PROGRAMS[key] = program
    return program


def batched(dynamic, static, splits, reference, sensor, substeps, summary=None, *, threads=None):
    """The native counterpart of ``robotadapt.sim.batch._batched``: a block of runs in C.

    Parameters
    ----------
    dynamic, static, splits
        A block as :func:`robotadapt.sim.batch.simulate_batch` stacks it: the array leaves of
        every run's ``(plant_rest, controller_rest, schedule, noise, limit, bound, key,
        workspace)`` with a leading run axis, the shared rest (``batch._Static``) and the
        models' geometry.
    reference, sensor, substeps, summary
        As for :func:`robotadapt.sim.batch.simulate_batch`.
    threads : int, optional
        Threads sharing the block (default :func:`default_threads`).

    Returns
    -------
    SimulationResult or pytree
        NumPy arrays with a leading run axis (``t`` and the desired signals shared), or the
        summaries. A :class:`~robotadapt.study.metrics.RunMetrics` summary is accumulated
        inside the C loop sample by sample (no time series is stored, the lanes and threads
        as without it) and finished in JAX from the accumulators; any other summary is
        evaluated by JAX on the recorded time series.
    """
    if isinstance(reference, OnlineAdmittance):
        raise UnsupportedOperation("the native loop takes sampled references; a run with an online reference "
                                   "(OnlineAdmittance) runs on the JAX backend: pass backend='jax'")
    streaming = _streaming(summary)
    program = _program(dynamic, static, splits, reference, sensor, substeps, summary if streaming else None)
    leaves = jax.tree.leaves(dynamic)
    runs = np.shape(leaves[0])[0]
    t = np.asarray(reference.t)
    n = t.shape[0]
    dt = t[1] - t[0]
    # Run-time inputs as jax.Array, the models' geometry (NumPy, from the Structures) apart: the
    # split the program was traced with; the shared sensor options and dt repeated per run.
    per_run_sensor = jax.tree.map(lambda leaf: jnp.broadcast_to(jnp.asarray(leaf), (runs,) + np.shape(leaf))
                                  if eqx.is_array(leaf) else leaf, sensor)
    parts = _parts(_as_jax(dynamic), static, splits, per_run_sensor, jnp.full((runs,), dt))
    parts_dynamic = eqx.filter(parts, lambda leaf: isinstance(leaf, jax.Array))
    ends = None
    if streaming:
        from ..study.metrics import interval_ends

        ends = jax.vmap(interval_ends, in_axes=(None, 0))(jnp.asarray(t), parts.schedule.times)
        dyn = _flat_runs((parts_dynamic, ends), runs)
    else:
        dyn = _flat_runs(parts_dynamic, runs)
    ref0 = np.concatenate([t[:1], *(np.asarray(a, dtype=float)[0] for a in (reference.q, reference.qd,
                                                                            reference.qdd))])
    xs = program.sample_inputs(reference)
    pres = None
    if program.n_pre:
        pres = program.draws(xs, _keys_batched(jnp.asarray(dynamic[6]), n))
    carry, recs = program.run(dyn, ref0, xs, pres, threads=default_threads() if threads is None else threads)
    if streaming:     # the loop kept the summary's accumulators, not the time series
        (final, (accumulators, _)), _ = program.unflatten(carry, recs)
        series = dict.fromkeys(_SERIES)
    else:
        final, (q, qd, qdd, tau, estimates) = program.unflatten(carry, recs)
        series = dict(t=t, q=q, qd=qd, qdd=qdd, q_desired=np.asarray(reference.q), qd_desired=np.asarray(reference.qd),
                      qdd_desired=np.asarray(reference.qdd), tau=tau, estimates=estimates)
    noise, n_dof = parts.noise, np.shape(reference.q)[-1]
    result = SimulationResult(
        **series, status=final.status,
        failure_time=final.failure_time, failure_q=final.failure_q, failure_qd=final.failure_qd,
        coordinate_names=parts.plant.coordinate_names, parameter_names=parts.controller.model.parameter_names,
        saturation_time=final.saturated * dt, simulated_time=final.samples_run * dt,
        workspace_exit_time=final.exit_time, time_outside_workspace=final.outside * dt,
        noise_std=None if noise is None else np.stack([_per_run(noise.q_std, runs, n_dof),
                                                       _per_run(noise.qd_std, runs, n_dof)], axis=1),
    )
    if summary is None:
        return result
    if streaming:
        return _finished(program, summary, accumulators, result, parts.schedule.times, n)
    return _summaries(program, summary, result, parts)


_SERIES = ("t", "q", "qd", "qdd", "q_desired", "qd_desired", "qdd_desired", "tau", "estimates")
"""The time-series fields of a result (``None`` in a streaming summary's)."""


def _per_run(value, runs, n):
    """A per-run (stacked) or shared value broadcast to ``(runs, n)``."""
    array = np.asarray(value, dtype=float)
    if array.ndim and array.shape[0] == runs:
        array = array.reshape(runs, -1)
    return np.broadcast_to(array, (runs, n)).copy()


def _flat_runs(tree, runs):
    """``(runs, k)``: every array leaf of ``tree`` (each with a leading run axis) side by side, as doubles."""
    columns = [np.asarray(leaf, dtype=float).reshape(runs, -1) for leaf in jax.tree.leaves(tree)]
    return np.ascontiguousarray(np.concatenate(columns, axis=1)) if columns else np.zeros((runs, 0))


def _summaries(program, summary, result, parts):
    """``summary(result, plant, schedule)`` of every run, in JAX (as inside the JAX path's program)."""
    shared = ("t", "q_desired", "qd_desired", "qdd_desired")
    axes = jax.tree.map(lambda _: 0, result)
    axes = eqx.tree_at(lambda r: [getattr(r, name) for name in shared], axes, [None] * len(shared))
    parts_dynamic, parts_static = eqx.partition(parts, lambda leaf: isinstance(leaf, jax.Array))
    cache = program.__dict__.setdefault("summaries", {})
    fn = cache.get(summary)
    if fn is None:
        def one(result, dynamic):
            run = eqx.combine(dynamic, parts_static)
            return summary(result, run.plant, run.schedule)

        fn = jax.jit(jax.vmap(one, in_axes=(axes, 0)))
        cache[summary] = fn
    out = fn(jax.tree.map(jnp.asarray, result), parts_dynamic)
    return jax.tree.map(lambda leaf: np.asarray(leaf) if eqx.is_array(leaf) else leaf, out)


def _finished(program, summary, accumulators, result, events, samples):
    """A streaming summary's values from the loop's accumulators: ``summary.finish`` of every run, in JAX."""
    from ..study.metrics import flatten_metrics

    cache = program.__dict__.setdefault("summaries", {})
    fn = cache.get(summary)
    if fn is None:
        axes = jax.tree.map(lambda _: 0, result)   # the time series are None: per-run fields only

        def one(accumulators, result, events):
            return flatten_metrics(summary.finish(accumulators, result, events, samples))

        fn = jax.jit(jax.vmap(one, in_axes=(0, axes, 0)))
        cache[summary] = fn
    out = fn(jax.tree.map(jnp.asarray, accumulators), jax.tree.map(jnp.asarray, result), jnp.asarray(events))
    return jax.tree.map(lambda leaf: np.asarray(leaf) if eqx.is_array(leaf) else leaf, out)


def simulate_structured(plant_rest, controller_rest, splits, reference, schedule, noise, sensor, torque_limit,
                        divergence_bound, key, workspace, substeps, *, threads=1):
    """The native counterpart of ``robotadapt.sim.simulate._simulate_structured`` (same arguments).

    Returns
    -------
    SimulationResult
        One run, NumPy arrays.
    """
    per_run = (plant_rest, controller_rest, schedule, noise, torque_limit, divergence_bound, key, workspace)
    dynamic, static = eqx.partition(per_run, eqx.is_array)
    stacked = jax.tree.map(lambda leaf: np.asarray(leaf)[None], dynamic)
    out = batched(stacked, _Static(static), splits, reference, sensor, substeps, threads=threads)
    names = [name for name in _PER_RUN if getattr(out, name) is not None]
    return eqx.tree_at(lambda r: [getattr(r, name) for name in names], out, [getattr(out, name)[0] for name in names])


_PER_RUN = ("q", "qd", "qdd", "tau", "estimates", "status", "failure_time", "failure_q", "failure_qd",
            "saturation_time", "simulated_time", "workspace_exit_time", "time_outside_workspace", "noise_std")
"""The fields of a batch's result with a leading run axis (the others are shared)."""
