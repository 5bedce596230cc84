"""``make bench``: every figure of ``docs/performance.md``, measured side by side in one run.

Writes ``bench/results.json`` and ``bench/results.md`` (a readable table). Sections:

* ``thesis_run`` -- the thesis case-3 run (``thesis-case3``, controller ``adaptive``, 10 s at
  1 kHz, RK4 with the scenario's one step per sample): robotadapt's steady-state time beside the same
  closed loop as a Python loop with Pinocchio for the plant and as a Python loop with the plant
  by the library's Newton-Euler recursion on floats; compile times cold and cached (fresh
  processes with an empty and a filled persistent cache);
* ``batch_runs_per_s`` -- thesis runs per second for batches of 1, 100, 1 000 and 10 000 in one
  process, and on a 2-worker local Dask cluster; ``batch.preparation_ms_per_run``, what a batch
  costs per run before the loop (:func:`preparation_ms`);
* ``sweep_10000_local_cluster_s`` -- a 10 000-run sweep file (payload mass x adaptation gain)
  through ``robotadapt sweep --workers 2``;
* ``algorithms`` -- ``rnea``, ``mass_matrix`` and ``regressor`` per evaluation for the SAM
  chains and a 6-link chain, single and batched, beside Pinocchio's;
* ``native`` -- the native backend's figures beside JAX and Pinocchio (:mod:`benchmarks.native`).

The simulations of ``thesis_run``, ``batch`` and ``sweep`` run on the default backend
(:mod:`robotadapt.sim.backend`: native where a C compiler is found; ``backend`` says which).

Every timing is the best of a few repetitions (the machine may be shared). ``--quick`` shrinks
every section (smoke test of the script; its figures are not the reported ones).
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import subprocess
import sys
import tempfile
import textwrap
import time
from pathlib import Path

import numpy as np


def _best(fn, repeats=3):
    best = np.inf
    for _ in range(repeats):
        started = time.perf_counter()
        fn()
        best = min(best, time.perf_counter() - started)
    return best


def machine() -> str:
    model = platform.processor() or platform.machine()
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                model = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    return f"{model}, {os.cpu_count()} cores"


def _thesis(substeps=None, duration=None):
    """The thesis case-3 pieces: plant, adaptive controller, reference, schedule, substeps."""
    from robotadapt import config
    from robotadapt.study import build as runner

    overrides = {} if duration is None else {"simulation.duration": duration}
    scenario = config.load("thesis-case3", overrides)
    spec = next(c for c in scenario.controllers if c.name == "adaptive")
    plant = runner.build_plant(scenario)
    return (plant, runner.build_controller(scenario, spec), runner.build_reference(scenario),
            runner.build_schedule(scenario, plant), scenario.simulation.substeps if substeps is None else substeps)


# ---------------------------------------------------------------------------------------------
# the thesis run


def thesis_run(quick: bool) -> dict:
    import jax

    from benchmarks import loops
    from robotadapt import simulate

    plant, controller, reference, schedule, substeps = _thesis(duration=3.0 if quick else None)

    def ours(steps=substeps):
        jax.block_until_ready(simulate(plant, controller, reference, schedule=schedule, substeps=steps).q)

    started = time.perf_counter()
    ours()
    first_call = time.perf_counter() - started
    ours_s = _best(ours)
    ours(4)
    ours_four_s = _best(lambda: ours(4))
    expected = np.asarray(simulate(plant, controller, reference, schedule=schedule, substeps=substeps).q)

    law = controller.law
    law_numpy = loops.SpongOrtega(loops.SimpleModel(np.asarray(controller.model.parameters)), controller.kp,
                                  controller.kv, controller.psi, law.gamma, law.lower, law.upper,
                                  controller.regressor_signals)
    constraint = loops.FixedHeight(plant.constraint.L1, plant.constraint.L2, plant.constraint.Z)
    event = float(np.asarray(schedule.times)[0])
    payload = float(np.asarray(schedule.values)[1, 30])
    n = reference.t.shape[0]

    def baseline(terms_class, steps):
        plant_loop = loops.ReducedPlant(terms_class(plant.base), terms_class(plant.base, {3: payload}), constraint,
                                        event)
        started = time.perf_counter()
        history = loops.run_loop(plant_loop, law_numpy, reference, np.asarray(controller.model.parameters),
                                 substeps, steps=steps)
        seconds = time.perf_counter() - started
        return seconds, loops.check_against(history, expected, tolerance=1e-6)

    pinocchio_s, pinocchio_gap = baseline(loops.PinocchioTerms, n)
    numpy_steps = min(n, 200 if quick else 1000)
    numpy_part_s, numpy_gap = baseline(loops.NewtonEulerTerms, numpy_steps)
    numpy_s = numpy_part_s * n / numpy_steps
    compile_cold, compile_cached = compile_times(quick)
    return {
        "ours_s": ours_s, "ours_4_substeps_s": ours_four_s, "first_call_in_process_s": first_call,
        "pinocchio_loop_s": pinocchio_s, "numpy_loop_s": numpy_s,
        "numpy_loop_note": f"extrapolated linearly from the first {numpy_steps} of {n} samples"
        if numpy_steps < n else "measured",
        "speedup_vs_pinocchio_loop": pinocchio_s / ours_s, "speedup_vs_numpy_loop": numpy_s / ours_s,
        "compile_cold_s": compile_cold, "compile_cached_s": compile_cached,
        "baseline_max_abs_q_disagreement": {"pinocchio": pinocchio_gap, "numpy": numpy_gap},
        "samples": n, "substeps": substeps, "duration_s": float(np.asarray(reference.t)[-1]),
    }


_COMPILE_SCRIPT = textwrap.dedent("""
    import json, time, jax
    from benchmarks.run import _thesis
    from robotadapt import simulate
    plant, controller, reference, schedule, substeps = _thesis(duration={duration})
    started = time.perf_counter()
    jax.block_until_ready(simulate(plant, controller, reference, schedule=schedule, substeps=substeps).q)
    first = time.perf_counter() - started
    best = 1e9
    for _ in range(2):
        started = time.perf_counter()
        jax.block_until_ready(simulate(plant, controller, reference, schedule=schedule, substeps=substeps).q)
        best = min(best, time.perf_counter() - started)
    print(json.dumps({{"first": first, "steady": best}}))
""")


def compile_times(quick: bool) -> tuple[float, float]:
    """Trace + compile of the thesis run (first call minus a steady call) in fresh processes.

    The first process starts with an empty persistent cache, the second with the cache the
    first one filled.
    """
    return cold_and_cached(_COMPILE_SCRIPT.format(duration=3.0 if quick else None))


def cold_and_cached(script: str) -> tuple[float, float]:
    """``script``'s ``first - steady`` seconds in two fresh processes: an empty cache directory, then the one it left.

    ``script`` prints, as its last line, a JSON object with ``first`` and ``steady`` (s).
    """
    with tempfile.TemporaryDirectory() as cache:
        environment = {**os.environ, "ROBOTADAPT_CACHE_DIR": cache, "PYTHONPATH": str(Path(__file__).parent.parent)}
        figures = []
        for _ in range(2):
            output = subprocess.run([sys.executable, "-c", script], env=environment, check=True,
                                    capture_output=True, text=True).stdout
            measured = json.loads(output.strip().splitlines()[-1])
            figures.append(measured["first"] - measured["steady"])
    return figures[0], figures[1]


# ---------------------------------------------------------------------------------------------
# batches


def _batch_runs(count, plant, controller, schedule):
    """``count`` thesis runs that differ in payload mass and adaptation gains."""
    import equinox as eqx

    from robotadapt.sim import payload_schedule
    from robotadapt.sim.batch import Run

    masses = np.linspace(10.0, 225.0, count)
    scales = np.geomspace(0.5, 2.0, count)
    runs = []
    for mass, scale in zip(masses, scales):
        law = eqx.tree_at(lambda c: c.law.gamma, controller, controller.law.gamma * scale)
        runs.append(Run(plant, law, schedule=payload_schedule(plant, [(float(np.asarray(schedule.times)[0]), mass)])))
    return runs


BATCH_SIZES = (1, 100, 1000, 10000)
LONG_BATCH = 10000
"""Batches of this size run 2.5 s of the thesis run (not 10 s) to keep ``make bench`` short; runs per
second are then scaled to 10 s runs (the cost is linear in the number of samples) and labelled so."""


def batch_throughput(quick: bool) -> dict:
    from robotadapt.sim.batch import simulate_batch
    from robotadapt.study.metrics import RunMetrics

    sizes = (1, 10, 100) if quick else BATCH_SIZES
    per_second, seconds, notes = {}, {}, {}
    full = _thesis(duration=3.0 if quick else None)
    short = _thesis(duration=3.0 if quick else 2.5)   # the payload step at 2 s must lie inside the run
    for size in sizes:
        plant, controller, reference, schedule, _ = short if size >= LONG_BATCH else full
        runs = _batch_runs(size, plant, controller, schedule)
        summary = RunMetrics(adaptive=True)
        simulate_batch(runs, reference, substeps=1, summary=summary)          # compile
        repeats = 1 if size >= 1000 else 3
        elapsed = _best(lambda: simulate_batch(runs, reference, substeps=1, summary=summary), repeats)
        scale = (np.asarray(reference.t).shape[0] - 1) / (np.asarray(full[2].t).shape[0] - 1)
        seconds[str(size)] = elapsed
        per_second[str(size)] = size / elapsed * scale
        if scale != 1.0:
            notes[str(size)] = f"measured on {float(np.asarray(reference.t)[-1]):g} s runs, scaled to 10 s runs"
    cluster = _cluster_throughput(sizes[-2:], quick)
    plant, controller, reference, schedule, _ = full
    return {"runs_per_s": per_second, "seconds": seconds, "scaled": notes, "cluster_2_workers": cluster,
            "cluster_2_workers_runs_per_s": {size: entry["runs_per_s"] for size, entry in cluster.items()},
            "preparation_ms_per_run": preparation_ms(100 if quick else 1000, plant, controller, reference, schedule),
            "substeps": 1, "duration_s": float(np.asarray(full[2].t)[-1]),
            "note": "RK4 with 1 sub-step per 1 ms sample (agrees with 16 sub-steps to ~1e-13, docs/performance.md); "
                    "metrics computed in the program (RunMetrics), no time series returned"}


def preparation_ms(size, plant, controller, reference, schedule) -> float:
    """Milliseconds per run of what :func:`~robotadapt.sim.batch.simulate_batch` does before the loop: every
    run validated and flattened, checked against the first, and the numbers stacked (fresh runs, best of 3)."""
    from robotadapt.sim import batch
    from robotadapt.sim.simulate import SensorOptions

    sensor = SensorOptions()

    def prepare(runs):
        prepared = [batch._prepared(run, reference, sensor) for run in runs]
        assert all(item.same_structure(prepared[0]) for item in prepared)
        batch._stack(prepared)

    best = np.inf
    for _ in range(3):
        runs = _batch_runs(size, plant, controller, schedule)     # new objects: nothing remembered per run
        started = time.perf_counter()
        prepare(runs)
        best = min(best, time.perf_counter() - started)
    return best / size * 1e3


def _cluster_task(size, duration):
    """Worker side: build ``size`` runs, simulate them as one batch twice; the second time is returned."""
    from robotadapt.sim.batch import simulate_batch
    from robotadapt.study.metrics import RunMetrics

    plant, controller, reference, schedule, _ = _thesis(duration=duration)
    runs = _batch_runs(size, plant, controller, schedule)
    simulate_batch(runs, reference, substeps=1, summary=RunMetrics(adaptive=True))
    started = time.perf_counter()
    simulate_batch(runs, reference, substeps=1, summary=RunMetrics(adaptive=True))
    return time.perf_counter() - started


def _cluster_throughput(sizes, quick) -> dict:
    """Each of 2 worker processes simulates half of the batch; both at once (second, compiled, pass)."""
    from distributed import Client, LocalCluster

    out = {}
    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None,
                      silence_logs=40) as cluster, Client(cluster) as client:
        workers = list(client.scheduler_info()["workers"])
        for size in sizes:
            duration = 3.0 if quick else (2.5 if size >= LONG_BATCH else None)
            half = size // 2
            times = client.gather([client.submit(_cluster_task, half, duration, pure=False, workers=[w])
                                   for w in workers])
            scale = 1.0 if duration is None or quick else duration / 10.0
            out[str(size)] = {"runs_per_s": 2 * half / max(times) * scale, "worker_seconds": times,
                              "scaled_to_10_s": scale != 1.0}
    return out


# ---------------------------------------------------------------------------------------------
# a 10 000-run sweep


SWEEP = """
[sweep]
name = "bench-10000"
base = "thesis-case3"
controllers = ["adaptive"]
chunk_size = {chunk}
[sweep.set]
"simulation.substeps" = 1
{duration}
[axes]
"events[0].mass" = {{ grid = [10.0, 225.0, {a}] }}
"controllers[2].adaptation.gamma[2]" = {{ grid = [1e4, 1e6, {b}], scale = "log" }}
"""


def sweep_10000(quick: bool, backend: str | None = None) -> dict:
    a, b, chunk = (10, 4, 20) if quick else (100, 100, 500)
    with tempfile.TemporaryDirectory() as directory:
        path = Path(directory) / "sweep.toml"
        path.write_text(SWEEP.format(a=a, b=b, chunk=chunk,
                                     duration='"simulation.duration" = 3.0' if quick else ""))
        load = os.getloadavg()
        started = time.perf_counter()
        subprocess.run([sys.executable, "-m", "robotadapt.cli", "sweep", str(path), "--out",
                        str(Path(directory) / "out"), "--workers", "2", "--no-progress", "--quiet"]
                       + ([] if backend is None else ["--backend", backend]), check=True)
        seconds = time.perf_counter() - started
        import pandas as pd

        table = pd.read_parquet(Path(directory) / "out" / "sweep.parquet")
        completed = int((table["status"] == "completed").sum())
    return {"runs": a * b, "seconds": seconds, "runs_per_s": a * b / seconds, "completed": completed,
            "chunk_size": chunk, "workers": 2, "load_average_before": load, "load_average_after": os.getloadavg(),
            "note": "wall time of `robotadapt sweep --workers 2` from start to the final table, cluster start, "
                    "scenario validation (once per axis value: the axes write the events and one controller) "
                    "and compilation included; RK4 1 sub-step"}


# ---------------------------------------------------------------------------------------------
# the algorithms


def _six_link_chain():
    import robotadapt as ra

    rng = np.random.default_rng(6)
    dh = [(0.0, 0.0), (0.0, -np.pi / 2), (0.43, 0.0), (0.02, -np.pi / 2), (0.0, np.pi / 2), (0.0, -np.pi / 2)]
    links = []
    for i, (a, alpha) in enumerate(dh):
        principal = rng.uniform(0.05, 0.5, 3)
        links.append(ra.Link(a=a, alpha=alpha, d=0.15 if i == 3 else 0.0, joint="revolute", mass=rng.uniform(1, 10),
                             com=rng.uniform(-0.1, 0.1, 3), inertia=np.diag(principal + principal[::-1].mean()),
                             name=str(i + 1)))
    return ra.Chain(links)


JIT_BATCH = 500
"""States per batched call of plain ``jax.jit`` in the algorithms section (the scalar_jit column uses 10 000)."""


def algorithms(quick: bool) -> dict:
    import jax
    import jax.numpy as jnp
    import pinocchio as pin

    import robotadapt as ra
    from benchmarks.loops import pinocchio_model
    from robotadapt.sim.scalarize import scalar_jit

    chains = {"sam_simple": ra.sam.simple_chain(ra.sam.TABLE_4_1_TRUE),
              "sam_complex": ra.sam.complex_chain(ra.sam.TABLE_4_1_TRUE), "six_link": _six_link_chain()}
    batch = 1000 if quick else 10000
    loop = 1000 if quick else 10000
    out = {}
    for name, chain in chains.items():
        n = chain.n_dof
        rng = np.random.default_rng(0)
        q, qd, qdd = (rng.uniform(-1, 1, (batch, n)) + (np.array([0, 1.0] + [0] * (n - 2)) if name == "sam_simple"
                                                        else 0) for _ in range(3))
        functions = {"rnea": lambda q, qd, qdd: ra.rnea(chain, q, qd, qdd),
                     "mass_matrix": lambda q, qd, qdd: ra.mass_matrix(chain, q),
                     "regressor": lambda q, qd, qdd: ra.regressor(chain, q, qd, qdd)}
        model = pinocchio_model(chain)
        data = model.createData()
        pinocchio = {"rnea": lambda a, b, c: pin.rnea(model, data, a, b, c),
                     "mass_matrix": lambda a, b, c: pin.crba(model, data, a),
                     "regressor": lambda a, b, c: pin.computeJointTorqueRegressor(model, data, a, b, c)}
        entry = {}
        for label, fn in functions.items():
            single = jax.jit(fn)
            batched = jax.jit(jax.vmap(fn)) if label == "regressor" else jax.jit(fn)
            fast_single = scalar_jit(fn, copy_limit=None)
            fast_batched = scalar_jit(fn, batched=True, copy_limit=None)
            args1 = tuple(jnp.asarray(x[0]) for x in (q, qd, qdd))
            argsb = tuple(jnp.asarray(x) for x in (q, qd, qdd))
            # `jax.jit` of the function as written costs up to ~10 ms per state on the 6-link chain
            # (docs/performance.md, "Where the time goes" 2): measured on fewer states, per state.
            argsj = tuple(x[:JIT_BATCH] for x in argsb)
            for compiled, args in ((single, args1), (batched, argsj), (fast_single, args1), (fast_batched, argsb)):
                jax.block_until_ready(compiled(*args))
            np.testing.assert_allclose(np.asarray(fast_batched(*argsb))[:JIT_BATCH], np.asarray(batched(*argsj)),
                                       rtol=1e-9, atol=1e-9)

            @jax.jit
            def in_loop(q, qd, qdd, fn=fn):
                def body(i, carry):
                    return carry + jnp.sum(fn(q + 1e-9 * carry, qd, qdd))
                return jax.lax.fori_loop(0, loop, body, 0.0)

            jax.block_until_ready(in_loop(*args1))
            calls = 200 if quick else 2000
            per_call = _best(lambda: [jax.block_until_ready(single(*args1)) for _ in range(calls)]) / calls
            per_eval_batched = _best(lambda: jax.block_until_ready(batched(*argsj))) / argsj[0].shape[0]
            per_eval_loop = _best(lambda: jax.block_until_ready(in_loop(*args1))) / loop
            fast_call = _best(lambda: [jax.block_until_ready(fast_single(*args1)) for _ in range(calls)]) / calls
            fast_batch = _best(lambda: jax.block_until_ready(fast_batched(*argsb))) / batch
            states = [tuple(np.asarray(x[i]) for x in (q, qd, qdd)) for i in range(min(batch, 2000))]
            pin_fn = pinocchio[label]
            per_pin = _best(lambda: [pin_fn(*s) for s in states]) / len(states)
            entry[label] = {"ours_single_call_us": per_call * 1e6, "ours_in_compiled_loop_us": per_eval_loop * 1e6,
                            "ours_batched_per_eval_us": per_eval_batched * 1e6,
                            "ours_scalar_jit_single_call_us": fast_call * 1e6,
                            "ours_scalar_jit_batched_per_eval_us": fast_batch * 1e6,
                            "pinocchio_per_call_us": per_pin * 1e6}
        out[name] = entry
    return out


# ---------------------------------------------------------------------------------------------
# report


def table(results: dict) -> str:
    thesis, batch, sweep = results["thesis_run"], results["batch"], results["sweep"]
    lines = [f"# robotadapt benchmarks", "", f"Machine: {results['machine']}. Date: {results['date']}.", "",
             "## Thesis case-3 run (10 s at 1 kHz, adaptive law, RK4 with "
             f"{thesis['substeps']} step(s) per sample, payload step)", "",
             "| | seconds | robotadapt is faster by |", "|---|---:|---:|",
             f"| robotadapt, steady state | {thesis['ours_s']:.3f} | |",
             f"| robotadapt, steady state, 4 sub-steps per sample (for comparison) | {thesis['ours_4_substeps_s']:.3f} | |",
             f"| Python loop, Pinocchio plant | {thesis['pinocchio_loop_s']:.2f} | "
             f"{thesis['speedup_vs_pinocchio_loop']:.1f}x |",
             f"| Python loop, NumPy/float plant ({thesis['numpy_loop_note']}) | {thesis['numpy_loop_s']:.1f} | "
             f"{thesis['speedup_vs_numpy_loop']:.1f}x |",
             f"| compile, cold cache (trace + XLA) | {thesis['compile_cold_s']:.1f} | |",
             f"| compile, persistent cache filled | {thesis['compile_cached_s']:.1f} | |", "",
             f"Baselines agree with robotadapt's trajectory to "
             f"{max(thesis['baseline_max_abs_q_disagreement'].values()):.1e} (max |q| difference).", "",
             f"## Thesis runs per second in a batch ({batch['note']})", "",
             "| batch | one process | 2-worker Dask cluster |", "|---:|---:|---:|"]
    for size, rate in batch["runs_per_s"].items():
        cluster = batch["cluster_2_workers_runs_per_s"].get(size)
        note = " (scaled from 2.5 s runs)" if size in batch.get("scaled", {}) else ""
        lines.append(f"| {size} | {rate:.1f}{note} | {'' if cluster is None else f'{cluster:.1f}'} |")
    if "preparation_ms_per_run" in batch:
        lines += ["", f"Preparation before the loop (validation, flattening, stacking): "
                      f"{batch['preparation_ms_per_run']:.3f} ms per run."]
    load = sweep.get("load_average_before")
    lines += ["", f"## Sweep", "", f"{sweep['runs']} runs through `robotadapt sweep --workers 2`: "
              f"{sweep['seconds']:.1f} s ({sweep['completed']} completed"
              + ("" if load is None else f"; 1-minute load average {load[0]:.2f} before") + f"). {sweep['note']}.", "",
              "## Algorithms (microseconds per evaluation)", "",
              "`jax.jit`: the function as written; `scalar_jit`: evaluated scalar by scalar "
              f"(`robotadapt.sim.scalarize`). Batched: {JIT_BATCH} states in one call for `jax.jit`, "
              "10 000 for `scalar_jit`.", "",
              "| chain | algorithm | jit, one call | scalar_jit, one call | in a compiled loop | jit, batched | "
              "scalar_jit, batched | Pinocchio, one call |", "|---|---|---:|---:|---:|---:|---:|---:|"]
    for chain, entry in results["algorithms"].items():
        for label, f in entry.items():
            lines.append(f"| {chain} | {label} | {f['ours_single_call_us']:.2f} | {f['ours_scalar_jit_single_call_us']:.2f} | "
                         f"{f['ours_in_compiled_loop_us']:.3f} | {f['ours_batched_per_eval_us']:.3f} | "
                         f"{f['ours_scalar_jit_batched_per_eval_us']:.3f} | {f['pinocchio_per_call_us']:.2f} |")
    if "native" in results:
        lines += native_table(results["native"])
    return "\n".join(lines) + "\n"


def native_table(native: dict) -> list[str]:
    """The ``native`` block of ``results.json`` as Markdown lines (issue 11's figures side by side)."""
    def number(value, digits=1):
        return "-" if value is None else f"{value:.{digits}f}"

    loop = native.get("batch_loop_ns_per_sample_and_run", {})
    lines = ["", "## Native backend (generated C)", "",
             "| figure | native | beside it |", "|---|---:|---|",
             f"| thesis case-3 run (s) | {native['thesis_run_s']:.4f} | JAX {native['jax_thesis_run_s']:.3f} s: "
             f"{native['speedup_vs_jax']:.1f}x; Python + Pinocchio loop: {native['speedup_vs_pinocchio_loop']:.1f}x |",
             f"| per sample (us) | {native['native_us_per_sample']:.3f} | {native['loop_operations_per_sample']} "
             f"operations |",
             f"| compile, cold / cached (s) | {native['compile_cold_s']:.2f} / {native['compile_cached_s']:.3f} | |",
             f"| exported controller step (ns) | {native['controller_step_ns']:.1f} | "
             f"{native['controller_step_operations']} operations |"]
    jax_rates = native.get("jax_batch_runs_per_s", {})
    for size, rate in native["batch_runs_per_s"].items():
        beside = f"JAX {jax_rates[size]:.1f}" if size in jax_rates else ""
        lines.append(f"| batch of {size}, runs/s | {rate:.1f} | {beside} |")
    for label in ("metrics_in_loop", "records"):
        if label in loop:
            entry = loop[label]
            lines.append(f"| C loop, one thread, {label.replace('_', ' ')} (ns per sample and run) | "
                         f"{entry['lanes_ns']:.0f} ({loop['lanes']} lanes) | scalar {entry['scalar_ns']:.0f}: "
                         f"{entry['lanes_speedup']:.2f}x; {entry['operations_per_sample']} operations |")
    if native.get("sweep_10000_local_cluster_s") is not None:
        lines.append(f"| 10 000-run sweep, 2 workers (s) | {native['sweep_10000_local_cluster_s']:.1f} | |")
    lines += ["", "Per call from Python on NumPy arrays (us):", "", "| chain | algorithm | native | Pinocchio |",
              "|---|---|---:|---:|"]
    for chain, entry in native["algorithms_us_per_call"].items():
        for algorithm, figures in entry.items():
            lines.append(f"| {chain} | {algorithm} | {number(figures['native'], 2)} | "
                         f"{number(figures['pinocchio'], 2)} |")
    return lines


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--out", default="bench", help="output directory (default: bench)")
    parser.add_argument("--quick", action="store_true", help="shrink every section (smoke test; not the figures)")
    parser.add_argument("--only", action="append", choices=["thesis", "batch", "sweep", "algorithms", "native"],
                        help="run only these sections (repeatable)")
    args = parser.parse_args(argv)
    import robotadapt  # noqa: F401  (float64)

    from benchmarks import native
    from robotadapt.sim.backend import describe_backend

    sections = args.only or ["thesis", "batch", "sweep", "algorithms", "native"]
    results = {"machine": machine(), "date": time.strftime("%Y-%m-%d %H:%M"), "quick": args.quick,
               "backend": describe_backend()}
    out = Path(args.out)
    previous = out / "results.json"
    if args.only and previous.exists():
        results = {**json.loads(previous.read_text()), **results}
    timings, measured = {}, {}      # measured: this run's sections (the native one reuses them, not older ones)
    for name, fn in (("thesis", thesis_run), ("batch", batch_throughput), ("sweep", sweep_10000),
                     ("algorithms", algorithms), ("native", lambda quick: native.section(quick, measured))):
        if name in sections:
            started = time.perf_counter()
            key = {"thesis": "thesis_run"}.get(name, name)
            results[key] = measured[key] = fn(args.quick)
            timings[name] = time.perf_counter() - started
            print(f"benchmarks: {name} done in {timings[name]:.0f} s", file=sys.stderr)
    if "batch" in results:
        results["batch_runs_per_s"] = results["batch"]["runs_per_s"]
    if "sweep" in results:
        results["sweep_10000_local_cluster_s"] = results["sweep"]["seconds"]
    results["section_seconds"] = {**results.get("section_seconds", {}), **timings}
    from robotadapt._io import write_text_atomic

    out.mkdir(parents=True, exist_ok=True)
    write_text_atomic(out / "results.json", json.dumps(results, indent=2) + "\n")
    if all(key in results for key in ("thesis_run", "batch", "sweep", "algorithms")):
        write_text_atomic(out / "results.md", table(results))
    print(f"benchmarks: wrote {out / 'results.json'}", file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
