"""Writing a study's results: ``metrics.json``, time series, and the log of every file written.

* :func:`scenario_metrics` -- the ``metrics.json`` document of one scenario's output;
  :func:`write_json` writes it atomically.
* :func:`write_timeseries` -- ``timeseries/<scenario>/<run>.csv`` / ``.nc`` of every completed run.
* :class:`OutputLog` -- the files a run writes into its output directory, logged before each
  is written, so the next run into the directory removes exactly those (stale outputs).

:func:`robotadapt.pipeline.run_to_directory` puts these together with the report.
"""

from __future__ import annotations

import dataclasses

import json
import math
from collections.abc import Callable
from pathlib import Path

import jax
import numpy as np

from .._io import remove_partials, write_text_atomic
from ..sim import write_csv, write_netcdf
from .records import ScenarioOutput


def _json_ready(value):
    """Plain JSON data: numpy scalars and arrays to lists, non-finite floats to ``null``."""
    if isinstance(value, dict):
        return {str(k): _json_ready(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_json_ready(v) for v in value]
    if isinstance(value, (np.ndarray, jax.Array)):
        return _json_ready(np.asarray(value).tolist())
    if isinstance(value, (np.floating, float)):
        value = float(value)
        return value if math.isfinite(value) else None
    if isinstance(value, (np.integer,)):
        return int(value)
    return value


def claim_dict(claim) -> dict:
    """A :class:`~robotadapt.study.records.Claim` as its ``metrics.json`` entry (every field, by name)."""
    return dataclasses.asdict(claim)


def scenario_metrics(output: ScenarioOutput) -> dict:
    """The ``metrics.json`` document of one scenario.

    ``{"scenario": name, "status": "completed" | "failed", "runs": {run: entry}, "claims": [...]}``
    plus ``"model_comparison"`` (summary of Figure 2.4's terms) for a model comparison and
    ``"summary"`` (``extras["summary"]``) for another study kind; case 1's runs carry their
    ``"best_fit"``.
    """
    runs = {name: run.metrics for name, run in output.runs.items()}
    failed = [name for name, entry in runs.items() if entry["status"] != "completed"]
    document = {"scenario": output.name, "status": "failed" if failed else "completed", "runs": runs,
                "claims": [claim_dict(claim) for claim in output.claims]}
    if failed:
        document["failed_runs"] = failed
    if "comparison_summary" in output.extras:
        document["model_comparison"] = output.extras["comparison_summary"]
    if "summary" in output.extras:
        document["summary"] = output.extras["summary"]
    return _json_ready(document)


def write_json(path: Path, document: dict) -> None:
    """Write ``document`` as indented JSON (no NaN: :func:`scenario_metrics` turns non-finite floats into ``null``)."""
    write_text_atomic(path, json.dumps(document, indent=2, allow_nan=False) + "\n")


def write_timeseries(output: ScenarioOutput, formats, directory: Path, record: Callable[[Path], None]) -> list[Path]:
    """Write ``directory/<scenario>/<run>.csv`` and/or ``.nc`` (``formats``) of every completed run; ``record`` each path first."""
    written = []
    for name, run in output.runs.items():
        if run.metrics["status"] != "completed":
            continue
        for kind in formats:
            path = directory / output.name / f"{name}.{'csv' if kind == 'csv' else 'nc'}"
            record(path)
            (write_csv if kind == "csv" else write_netcdf)(run.result, path)
            written.append(path)
    return written


OUTPUT_LOG = ".robotadapt-outputs"
"""The log in an output directory of every file the last run into it wrote (one relative path a line)."""
KNOWN_OUTPUTS = ("metrics.json", "report.html", "report.md")
"""Top-level names only :func:`robotadapt.pipeline.run_to_directory` writes: removed even without a log (older versions kept none)."""


class OutputLog:
    """The files a run writes into its output directory, logged *before* each is written.

    The next run into the directory deletes what the log lists (:meth:`clear_previous`), so
    no result of an earlier run (another scenario's report, figures, time series, a former
    suite member's ``metrics.json``) survives beside the new results, and nothing the
    toolkit did not write is touched. Logging before writing means a run killed half-way
    still has its files listed.

    Parameters
    ----------
    out_dir : pathlib.Path
        The output directory (must exist).
    """

    def __init__(self, out_dir: Path):
        self.out_dir = Path(out_dir)
        self.path = self.out_dir / OUTPUT_LOG

    def previous(self) -> list[Path]:
        """The files the log lists: complete lines with relative paths inside the directory only."""
        try:
            text = self.path.read_text(encoding="utf-8")
        except (OSError, UnicodeDecodeError):
            return []
        listed = []
        for line in text.split("\n")[:-1]:  # a last line without its newline was cut off by a crash
            relative = Path(line)
            if line and not relative.is_absolute() and ".." not in relative.parts and line != OUTPUT_LOG:
                listed.append(self.out_dir / relative)
        return listed

    def clear_previous(self, directories=()) -> list[Path]:
        """Delete the listed files, :data:`KNOWN_OUTPUTS` and leftover ``*.partial`` temporaries; start a new log.

        ``directories`` are further directories (relative or absolute) to clear of
        temporaries. Directories left empty by the deletions are removed. Returns the files
        deleted.
        """
        listed = self.previous() + [self.out_dir / name for name in KNOWN_OUTPUTS]
        folders = {self.out_dir} | {path.parent for path in listed} | {self.out_dir / d for d in directories}
        removed = [path for folder in sorted(folders) for path in remove_partials(folder)]
        for path in listed:
            if path.is_symlink() or path.is_file():
                path.unlink(missing_ok=True)
                removed.append(path)
        for folder in sorted({path.parent for path in removed}, key=lambda p: len(p.parts), reverse=True):
            while folder != self.out_dir and self.out_dir in folder.parents:
                try:
                    folder.rmdir()  # only when empty
                except OSError:
                    break
                folder = folder.parent
        write_text_atomic(self.path, "")
        return removed

    def record(self, path) -> None:
        """Add ``path`` (inside the output directory) to the log, before it is written."""
        relative = Path(path).relative_to(self.out_dir).as_posix()
        with open(self.path, "a", encoding="utf-8") as log:
            log.write(relative + "\n")
