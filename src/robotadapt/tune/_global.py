"""The global stage and the baseline: space-filling samples run as a sweep, and computed torque.

:func:`global_stage` writes the free numbers as random axes of a sweep of the tuned
controller (``sampler = "sobol"``: one scrambled Sobol sequence, log-uniform for log-scale
numbers) and runs it with :func:`robotadapt.sweep.run_sweep` into ``DIR/global``, with the
tuner's objective as extra columns: vectorised chunks, Dask with a ``client``, resumable, the
same rows as a sweep. :func:`baseline` runs the scenario's computed-torque controllers once.
"""

from __future__ import annotations

import numpy as np

from ..sim.batch import simulate_batch
from ..sweep import parse_sweep, run_sweep
from ..sweep.engine import _pieces

GLOBAL = "global"


def baseline(scenario, backend: str | None = None) -> dict:
    """``{controller name: metrics}`` of every computed-torque controller of ``scenario`` (flat metrics).

    ``backend``: where the runs go (:func:`robotadapt.sim.batch.simulate_batch`).
    """
    out = {}
    for spec in scenario.controllers:
        if spec.kind != "computed_torque":
            continue
        run, reference, sensor, substeps, summary = _pieces(scenario, spec)
        metrics = simulate_batch([run], reference, sensor=sensor, substeps=substeps, summary=summary, backend=backend)
        out[spec.name] = {name: np.asarray(value)[0].item() for name, value in metrics.items()}
    return out


def global_stage(base: str, space, fixed: dict, out, factory, *, budget: int, seed: int = 0, chunk_size: int = 64,
                 client=None, progress=None, restart: bool = False, backend: str | None = None):
    """Run ``budget`` Sobol points of ``space`` on scenario ``base`` into ``out / "global"``.

    ``backend`` is the sweep's (:func:`robotadapt.sweep.run_sweep`): native or JAX batches.

    Returns
    -------
    SweepSummary
        Its ``table`` has one row per point: the sweep's columns plus the objective's.
    """
    spec = parse_sweep({"sweep": {"name": "tune-global", "base": base, "controllers": [space.controller],
                                  "samples": int(budget), "seed": int(seed), "sampler": "sobol",
                                  "chunk_size": int(min(chunk_size, budget)), "set": dict(fixed)},
                        "axes": space.axes()}, source=f"tune of {base}")
    return run_sweep(spec, out / GLOBAL, client=client, progress=progress, restart=restart, extra=factory,
                     backend=backend)
