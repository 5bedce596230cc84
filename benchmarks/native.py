"""The ``"native"`` block of ``bench/results.json``: the native backend beside JAX and Pinocchio.

Run by ``make bench`` (``python -m benchmarks.run``, section ``native``) or alone as
``python -m benchmarks.native [--json PATH] [--quick]``. :func:`section` measures, in one
process unless said otherwise (the machine may be shared: compare ratios, not times across runs):

* ``thesis_run_s``: the thesis case-3 adaptive run (10 s, 10 001 samples) on the native backend,
  best of 3; ``speedup_vs_jax`` against the JAX path in the same process; ``speedup_vs_pinocchio_loop``
  against the Python loop over Pinocchio of the ``thesis_run`` section of the same ``make bench``;
* ``compile_cold_s`` / ``compile_cached_s``: the first native run minus a steady one, in a fresh
  process with an empty cache directory and in a second one with what the first left (the traced
  loop and the library: no trace, no compile);
* ``batch_runs_per_s``: batches of 1 000 and 10 000 full thesis runs with the sweep's summary
  (the top-level ``batch`` section's when the default backend is native), and a JAX batch beside;
  ``batch_loop_ns_per_sample_and_run``: the C batch loop alone on one thread, scalar against
  SIMD lanes, with the metrics accumulated in the loop and with every sample recorded;
* ``sweep_10000_local_cluster_s``: ``robotadapt sweep --workers 2 --backend native`` of the
  10 000-run sweep (the top-level ``sweep`` section's when the default is native);
* ``controller_step_ns``: the thesis adaptive controller exported with
  :func:`robotadapt.native.export_controller`, timed by its own ``make check`` harness;
* ``algorithms_us_per_call``: per call, one state, from Python on NumPy arrays:
  ``robotadapt.native.compile(model)`` beside Pinocchio (``pin.rnea``, ``pin.crba``, ``pin.aba``,
  ``pin.computeJointTorqueRegressor``, UR5 of the shipped URDF; ``algorithms_detail`` adds
  batched calls; ``python -m benchmarks.native`` alone adds ``jax.jit`` of the public functions).
"""

from __future__ import annotations

import argparse
import json
import os
import re
import subprocess
import tempfile
import time
import timeit

import numpy as np


def _per_call_us(fn, number, repeats=5):
    fn()
    return min(timeit.repeat(fn, number=number, repeat=repeats)) / number * 1e6


def _pinocchio_functions(ra):
    try:
        import pinocchio as pin
    except ImportError:
        return None
    model = pin.buildModelFromUrdf(ra.robots.ur5_urdf_path())
    data = model.createData()
    return {"rnea": lambda q, qd, qdd: pin.rnea(model, data, q, qd, qdd),
            "mass_matrix": lambda q, qd, qdd: pin.crba(model, data, q),
            "forward_dynamics": lambda q, qd, qdd: pin.aba(model, data, q, qd, qdd),
            "regressor": lambda q, qd, qdd: pin.computeJointTorqueRegressor(model, data, q, qd, qdd)}


def algorithms(ra, number, with_jax=True):
    import jax

    from robotadapt import native

    chains = {"planar_2r": ra.robot("planar_2r"), "sam_complex": ra.sam.complex_model(ra.sam.TABLE_4_1_TRUE),
              "ur5": ra.robot("ur5")}
    public = {"rnea": ra.inverse_dynamics, "mass_matrix": ra.mass_matrix, "forward_dynamics": ra.forward_dynamics,
              "regressor": ra.regressor}
    arity = {"rnea": 3, "mass_matrix": 1, "forward_dynamics": 3, "regressor": 3}
    figures = {}
    pinocchio = _pinocchio_functions(ra)
    for chain_name, model in chains.items():
        n = model.n_dof
        rng = np.random.default_rng(0)
        state = [np.array([0.3, 1.1]) if chain_name == "sam_complex" else rng.uniform(-1, 1, n),
                 rng.normal(size=n), rng.normal(size=n)]
        batch = [np.broadcast_to(x, (1000, n)).copy() for x in state]
        compiled = native.compile(model)
        figures[chain_name] = {}
        for name, function in public.items():
            args = state[:arity[name]]
            fast = getattr(compiled, name)
            jitted = jax.jit(lambda *a, f=function: f(model, *a))
            row = {"native": _per_call_us(lambda: fast(*args), number),
                   "native_batch_per_state": _per_call_us(lambda: fast(*batch[:arity[name]]), 20) / 1000}
            if with_jax:    # the public functions under jax.jit cost up to ~10 ms per call: minutes
                row["jax_jit"] = _per_call_us(lambda: jitted(*args).block_until_ready(), number, repeats=3)
            if pinocchio is not None and chain_name == "ur5":
                row["pinocchio"] = _per_call_us(lambda: pinocchio[name](*state), number)
            figures[chain_name][name] = row
    return figures


def controller_step_ns(ra, samples):
    from robotadapt.config import load
    from robotadapt.control.base import Measurement, Setpoint
    from robotadapt.native import export_controller
    from robotadapt.study.build import build_controller, build_reference

    scenario = load("thesis-case3")
    spec = next(spec for spec in scenario.controllers if spec.name == "adaptive")
    controller = build_controller(scenario, spec)
    reference = build_reference(scenario)
    t, q, qd, qdd = (np.asarray(a[:samples]) for a in (reference.t, reference.q, reference.qd, reference.qdd))
    directory = tempfile.mkdtemp(prefix="robotadapt-export-")
    # Measured motion lagging the reference a little, so the adaptation works on real errors.
    exported = export_controller(controller, directory, "adaptive", t=t,
                                 measurement=Measurement(q - 1e-3, qd - 1e-2, qdd), setpoint=Setpoint(q, qd, qdd),
                                 dt=float(reference.dt))
    result = subprocess.run(["make", "-s", "-C", directory, "check"], capture_output=True, text=True, check=True)
    return (float(re.search(r"([0-9.]+) ns per step", result.stdout).group(1)), exported.step_operations,
            result.stdout.strip())


def _best(fn, repeats):
    best = float("inf")
    for _ in range(repeats):
        started = time.perf_counter()
        fn()
        best = min(best, time.perf_counter() - started)
    return best


def closed_loop(ra, repeats):
    """The thesis case-3 adaptive run (10 s, 10 001 samples) on both backends, in this process."""
    from robotadapt.native import _simulate

    plant, controller, reference, schedule, options, substeps = _thesis_pieces()

    def run(backend):
        return ra.simulate(plant, controller, reference, schedule=schedule, substeps=substeps, check=False,
                           backend=backend, **options)

    figures = {}
    run("native")                                                       # trace (or load) and compile
    figures["thesis_run_s"] = _best(lambda: run("native"), repeats)
    run("jax")                                                          # compile (or load) the JAX program
    figures["jax_thesis_run_s"] = _best(lambda: run("jax"), repeats)
    figures["speedup_vs_jax"] = figures["jax_thesis_run_s"] / figures["thesis_run_s"]
    program = next(iter(_simulate._PROGRAMS.values()))
    figures["loop_operations_per_sample"] = program.step_operations
    figures["native_us_per_sample"] = figures["thesis_run_s"] / reference.t.shape[0] * 1e6
    return figures


def _thesis_pieces():
    from robotadapt.config import load
    from robotadapt.study.build import build_controller, build_plant, build_reference, build_run_options, build_schedule

    scenario = load("thesis-case3")
    spec = next(spec for spec in scenario.controllers if spec.name == "adaptive")
    plant, reference = build_plant(scenario), build_reference(scenario)
    return (plant, build_controller(scenario, spec), reference, build_schedule(scenario, plant),
            build_run_options(scenario), scenario.simulation.substeps)


_FIRST_RUN = """
import json, time, sys
started = time.perf_counter()
import robotadapt as ra
from benchmarks.native import _thesis_pieces
plant, controller, reference, schedule, options, substeps = _thesis_pieces()
imported = time.perf_counter() - started
def run():
    ra.simulate(plant, controller, reference, schedule=schedule, substeps=substeps, check=False, backend="native",
                **options)
started = time.perf_counter(); run(); first = time.perf_counter() - started
started = time.perf_counter(); run(); steady = time.perf_counter() - started
print(json.dumps({"first": first, "steady": steady, "imported": imported}))
"""


def first_run_times():
    """``(cold, cached)``: first native thesis run minus a steady one, in fresh processes (trace + cc + load).

    The first process starts with an empty cache directory (``ROBOTADAPT_CACHE_DIR``), the
    second with what the first one left: the traced loop and the library, so it neither traces
    nor compiles.
    """
    from benchmarks.run import cold_and_cached

    return cold_and_cached(_FIRST_RUN)


def batches(ra, sizes, duration_of, threads=None, backend="native"):
    """Runs per second of batches of full thesis runs (RunMetrics summary, RK4 1 sub-step), second call.

    ``duration_of(size)``: the run length (s) measured for that size (``None``: the scenario's
    10 s); the figure is scaled to 10 s runs (the cost is linear in the samples).
    """
    from benchmarks.run import _batch_runs, _thesis
    from robotadapt.sim.batch import simulate_batch
    from robotadapt.study.metrics import RunMetrics

    out = {}
    for size in sizes:
        duration = duration_of(size)
        plant, controller, reference, schedule, _ = _thesis(duration=duration)
        runs = _batch_runs(size, plant, controller, schedule)
        summary = RunMetrics(adaptive=True)

        def batch():
            simulate_batch(runs, reference, substeps=1, summary=summary, backend=backend, threads=threads)

        batch()
        elapsed = _best(batch, 1)
        scale = 1.0 if duration is None else duration / 10.0
        out[str(size)] = size / elapsed * scale
    return out


def batch_loop_ns(runs_count: int = 64, repeats: int = 3) -> dict:
    """The batch loop's cost per sample and run on one thread: scalar loop against SIMD lanes (one process).

    The thesis case-3 batch of ``runs_count`` full runs, with the sweep's ``RunMetrics``
    accumulated in the loop and with every sample recorded; ``LoopProgram.run`` timed alone
    (no Python preparation, no summary finish), best of ``repeats``.
    """
    from benchmarks.run import _batch_runs, _thesis
    from robotadapt.native import _program
    from robotadapt.sim.batch import simulate_batch
    from robotadapt.study.metrics import RunMetrics

    plant, controller, reference, schedule, _ = _thesis()
    runs = _batch_runs(runs_count, plant, controller, schedule)
    out = {"lanes": _program.LANES}
    for label, summary in (("metrics_in_loop", RunMetrics(adaptive=True)), ("records", None)):
        captured = {}
        original = _program.LoopProgram.run

        def capture(self, *args, **options):
            captured.update(program=self, args=args)
            return original(self, *args, **options)

        _program.LoopProgram.run = capture
        try:
            simulate_batch(runs, reference, substeps=1, summary=summary, backend="native", threads=1)
        finally:
            _program.LoopProgram.run = original
        program, args = captured["program"], captured["args"]
        samples = args[2].shape[0]
        row = {"operations_per_sample": program.step_operations}
        for loop, lanes in (("scalar", False), ("lanes", True)):
            program.run(*args, threads=1, lanes=lanes)
            row[f"{loop}_ns"] = _best(lambda: program.run(*args, threads=1, lanes=lanes), repeats) / (
                runs_count * samples) * 1e9
        row["lanes_speedup"] = row["scalar_ns"] / row["lanes_ns"]
        out[label] = row
    return out


def section(quick: bool, results: dict) -> dict:
    """The ``"native"`` block of ``bench/results.json`` (the issue's keys), measured in this process.

    ``results`` holds the run's other sections: the Pinocchio loop of ``thesis_run`` (same
    run) gives ``speedup_vs_pinocchio_loop``; the default-backend ``batch``/``sweep`` figures
    are the native ones when the default is native (they are not measured twice).
    """
    import robotadapt as ra
    from benchmarks.run import LONG_BATCH, sweep_10000
    from robotadapt.sim.backend import choose_backend

    default = choose_backend()[0]
    loop = closed_loop(ra, 1 if quick else 3)
    cold, cached = first_run_times()
    figures = dict(loop, compile_cold_s=cold, compile_cached_s=cached)
    pinocchio = results.get("thesis_run", {}).get("pinocchio_loop_s")
    if pinocchio is not None and not quick:
        figures["speedup_vs_pinocchio_loop"] = pinocchio / loop["thesis_run_s"]
    elif pinocchio is not None:      # --quick: the thesis section ran 3 s, this run 10 s
        figures["speedup_vs_pinocchio_loop"] = pinocchio * 10.0 / 3.0 / loop["thesis_run_s"]
    step_ns, operations, _ = controller_step_ns(ra, 500 if quick else 3000)
    figures.update(controller_step_ns=step_ns, controller_step_operations=operations)
    sizes = (100, 1000) if quick else (1000, 10000)
    if default == "native" and "batch" in results and not quick:
        figures["batch_runs_per_s"] = {size: results["batch"]["runs_per_s"][size] for size in ("1000", "10000")}
    else:
        figures["batch_runs_per_s"] = batches(ra, sizes, lambda size: 3.0 if quick else (
            2.5 if size >= LONG_BATCH else None))
    figures["batch_loop_ns_per_sample_and_run"] = batch_loop_ns(16 if quick else 64, 1 if quick else 3)
    figures["jax_batch_runs_per_s"] = batches(ra, (100,) if quick else (1000,), lambda size: 3.0 if quick else None,
                                              backend="jax")
    if default == "native" and "sweep" in results:
        figures["sweep_10000_local_cluster_s"] = results["sweep"]["seconds"]
    else:
        figures["sweep_10000_local_cluster_s"] = sweep_10000(quick, backend="native")["seconds"]
    detail = algorithms(ra, 200 if quick else 2000, with_jax=False)   # jax.jit: the "algorithms" section
    figures["algorithms_us_per_call"] = {chain: {name: {"native": row["native"], "pinocchio": row.get("pinocchio")}
                                                 for name, row in rows.items()} for chain, rows in detail.items()}
    figures["algorithms_detail"] = detail
    figures["default_backend"] = default
    figures["load_average"] = os.getloadavg()
    figures["note"] = ("ratios measured within one process; batch and sweep figures of 10 000 runs measured on 2.5 s "
                       "runs and scaled to 10 s; --quick shrinks every figure (smoke test)")
    return figures


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--json", help="write the figures to this file")
    parser.add_argument("--quick", action="store_true", help="fewer repetitions, smaller batches (smoke test)")
    options = parser.parse_args(argv)
    import robotadapt as ra

    figures = section(options.quick, {})
    figures["algorithms_detail"] = algorithms(ra, 200 if options.quick else 2000)
    print(json.dumps({key: value for key, value in figures.items() if key != "algorithms_detail"}, indent=2))
    if options.json:
        with open(options.json, "w") as handle:
            json.dump(figures, handle, indent=2)


if __name__ == "__main__":
    main()
