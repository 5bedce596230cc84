"""Parameter sweeps: a base scenario plus axes of values, run as vectorised chunks, locally or on Dask.

* :func:`load_sweep` / :func:`parse_sweep` -- the sweep file (``docs/performance.md``);
* :func:`run_sweep` -- run it into an output directory (resumable; ``client=`` for Dask;
  ``restart=True`` discards another sweep's results; at most ``max_runs`` runs);
* :func:`plan_sweep`, :func:`run_chunk`, :func:`inspect_parts` -- the pieces a custom scheduler needs;
* :class:`RunSummary` -- the metrics of ``robotadapt run``, computed inside the batch.
"""

from .. import _jax  # noqa: F401 -- JAX's 64-bit mode on before any array (robotadapt._jax)
from .engine import (
    MAX_RUNS,
    ChunkOutput,
    SweepPlan,
    SweepSummary,
    collect,
    inspect_parts,
    max_runs_limit,
    pending_chunks,
    plan_sweep,
    run_chunk,
    run_sweep,
)
from .metrics import RunSummary
from .spec import Axis, Points, SweepSpec, load_sweep, parse_sweep

__all__ = [
    "MAX_RUNS", "Axis", "ChunkOutput", "Points", "RunSummary", "SweepPlan", "SweepSpec", "SweepSummary", "collect",
    "inspect_parts", "load_sweep", "max_runs_limit", "parse_sweep", "pending_chunks", "plan_sweep", "run_chunk",
    "run_sweep",
]
