"""Parameter sweeps: a base scenario plus axes of values, run as vectorised chunks, locally or on Dask.

* :func:`load_sweep` / :func:`parse_sweep` -- the sweep file (``docs/performance.md``);
* :func:`run_sweep` -- run it into an output directory (resumable; ``client=`` for Dask);
* :func:`run_chunk`, :func:`plan_sweep` -- the pieces a custom scheduler needs;
* :class:`RunSummary` -- the metrics of ``robotadapt run``, computed inside the batch.
"""

from .engine import ChunkOutput, SweepPlan, SweepSummary, collect, pending_chunks, plan_sweep, run_chunk, run_sweep
from .metrics import RunSummary
from .spec import Axis, SweepSpec, load_sweep, parse_sweep

__all__ = [
    "Axis", "ChunkOutput", "RunSummary", "SweepPlan", "SweepSpec", "SweepSummary", "collect", "load_sweep",
    "parse_sweep", "pending_chunks", "plan_sweep", "run_chunk", "run_sweep",
]
