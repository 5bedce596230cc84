"""The sweep engine: points to runs, runs to chunks, chunks to vectorised batches and part files.

* **Runs.** Every point of the sweep (:meth:`SweepSpec.points`) runs once per selected
  controller of the base scenario: the point's values are applied to the base as ``--set``
  overrides and the result is validated by :func:`robotadapt.config.load`, so a sweep can vary
  anything a scenario file holds. Runs are numbered controller by controller, point by point.
* **Chunks.** Consecutive runs form chunks of ``chunk_size``. A chunk's runs are built with
  the scenario runner's builders (:mod:`robotadapt.study.runner`), grouped by structure
  (:func:`robotadapt.sim.batch.structure_key`) and each group is simulated as one vectorised
  batch padded to ``chunk_size`` (one compiled program serves every chunk), computing the
  metrics of ``robotadapt run`` inside it (:class:`~robotadapt.sweep.metrics.RunSummary`).
* **Files.** ``OUT/manifest.json`` (the sweep, written first), one part file per chunk
  ``OUT/chunks/chunk-00042.parquet`` written atomically by the process that collects the
  results, and at the end the table of all runs ``OUT/sweep.parquet`` and ``OUT/sweep.csv``
  (plus ``OUT/timeseries/run-000042.csv`` per run with ``timeseries = true``).
* **Exactly once.** A chunk's rows reach the disk only through its part file, which is
  renamed into place complete; the final table is built from the part files. A chunk lost
  with a worker is run again by Dask; an interrupted sweep started again with the same
  ``--out`` skips the chunks whose part file exists. A run with bad values (one the scenario
  validation or the simulator rejects) becomes a row with ``status = "invalid"`` and the
  message; a run whose simulation stops early, ``status = "failed"`` with the reason.
* **Where.** In this process by default; on a Dask cluster (:func:`run_sweep`'s ``client``),
  one task per chunk.
"""

from __future__ import annotations

import json
import math
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import equinox as eqx
import numpy as np

from .._io import atomic_path, write_text_atomic
from ..config import load
from ..errors import ConfigError, RobotadaptError
from ..sim.batch import Run, simulate_batch, structure_key
from ..sim.result import STATUS_MESSAGES
from .metrics import RunSummary
from .spec import SweepSpec

MANIFEST = "manifest.json"
CHUNKS = "chunks"
TABLE = "sweep"
FORMAT_VERSION = 1
STATUS_NAMES = {0: "completed"}
"""Row status: ``completed``, ``failed`` (the simulation stopped early) or ``invalid`` (bad values)."""


@dataclass(frozen=True)
class SweepPlan:
    """Everything a worker needs to run any chunk of a sweep (plain, picklable data)."""

    spec: SweepSpec
    points: tuple
    controllers: tuple

    @property
    def run_count(self) -> int:
        return len(self.points) * len(self.controllers)

    @property
    def chunk_count(self) -> int:
        return math.ceil(self.run_count / self.spec.chunk_size)

    def runs_of(self, chunk: int) -> range:
        size = self.spec.chunk_size
        return range(chunk * size, min((chunk + 1) * size, self.run_count))

    def locate(self, run: int) -> tuple[int, str]:
        """``(point index, controller name)`` of a run."""
        return run % len(self.points), self.controllers[run // len(self.points)]

    def overrides(self, run: int) -> dict:
        point, _ = self.locate(run)
        return {**self.spec.fixed, **self.points[point]}


def plan_sweep(spec: SweepSpec) -> SweepPlan:
    """Expand the points and resolve the controllers against the base scenario.

    Raises
    ------
    ConfigError
        If the base scenario (with ``sweep.set``) is invalid, is a suite or a model comparison,
        or lacks a selected controller.
    """
    base = load(spec.base, dict(spec.fixed))
    if not hasattr(base, "controllers"):
        raise ConfigError(f"{spec.source}: sweep.base {spec.base!r} is a suite; a sweep varies one scenario")
    if base.kind != "simulation" or not base.controllers:
        raise ConfigError(f"{spec.source}: sweep.base {spec.base!r} has no controllers to run (kind {base.kind!r})")
    names = tuple(c.name for c in base.controllers)
    selected = spec.controllers or names
    missing = [name for name in selected if name not in names]
    if missing:
        raise ConfigError(f"{spec.source}: sweep.controllers: {missing} are not controllers of {spec.base!r}; "
                          f"it has {list(names)}")
    return SweepPlan(spec, tuple(spec.points()), tuple(selected))


# ---------------------------------------------------------------------------------------------
# running one chunk (in any process)


_CACHE: dict = {}
_CACHE_LIMIT = 4096


def _cached(kind, key, build):
    """Per-process memo of parsed scenarios and built pieces (models, references)."""
    full = (kind, key)
    if full not in _CACHE:
        if len(_CACHE) >= _CACHE_LIMIT:
            _CACHE.clear()
        _CACHE[full] = build()
    return _CACHE[full]


def _json_key(data) -> str:
    return json.dumps(data, sort_keys=True, default=str)


def _pieces(scenario, spec):
    """The simulator inputs of one controller of a scenario, built as ``robotadapt run`` builds them."""
    from ..study import runner

    data = scenario.to_dict()
    plant = _cached("plant", _json_key(data["plant"]), lambda: runner.build_plant(scenario))
    reference = _cached("reference", _json_key([data["reference"], data["simulation"]["duration"],
                                                data["simulation"]["dt"]]),
                        lambda: runner.build_reference(scenario))
    events = data.get("events", [])
    schedule = _cached("schedule", _json_key([data["plant"], events]), lambda: runner.build_schedule(scenario, plant))
    controller = _cached("controller", _json_key([data["plant"], spec.to_dict()]),
                         lambda: runner.build_controller(scenario, spec))
    options = runner.build_run_options(scenario)
    sensor = options.pop("sensor")
    run = Run(plant, controller, schedule=schedule, **options)
    summary = RunSummary(adaptive=spec.adaptation is not None, payload_window=scenario.analysis.payload_window)
    return run, reference, sensor, int(scenario.simulation.substeps), summary


@dataclass(frozen=True)
class _WithSeries:
    """A summary that also hands back the time series (for ``timeseries = true``)."""

    summary: RunSummary

    def __call__(self, result, plant, schedule):
        return self.summary(result, plant, schedule), result


@dataclass
class ChunkOutput:
    """What running a chunk produced: its rows (column -> values) and, optionally, time series."""

    chunk: int
    rows: dict
    series: dict | None = None
    seconds: float = 0.0


def _axis_value(value):
    return json.dumps(value) if isinstance(value, (list, tuple, dict)) else value


def _base_row(plan: SweepPlan, chunk: int, run: int) -> dict:
    point, controller = plan.locate(run)
    row = {"run": run, "point": point, "controller": controller, "chunk": chunk}
    row.update({axis.key: _axis_value(plan.points[point][axis.key]) for axis in plan.spec.axes})
    return row


def _invalid(row: dict, error: Exception) -> dict:
    return {**row, "status": "invalid", "reason": f"{type(error).__name__}: {error}"}


def run_chunk(plan: SweepPlan, chunk: int) -> ChunkOutput:
    """Run one chunk of a sweep and return its rows (any process; no files are written).

    Runs with bad values become ``invalid`` rows with the message; the other runs of the
    chunk still complete.
    """
    started = time.perf_counter()
    rows, groups = {}, {}
    for run in plan.runs_of(chunk):
        row = _base_row(plan, chunk, run)
        _, name = plan.locate(run)
        try:
            overrides = plan.overrides(run)
            scenario = _cached("scenario", _json_key([plan.spec.base, overrides]),
                               lambda: load(plan.spec.base, overrides))
            spec = next(c for c in scenario.controllers if c.name == name)
            pieces = _pieces(scenario, spec)
            key = (structure_key(pieces[0], pieces[1], pieces[2]), id(pieces[1]), pieces[3], pieces[4])
        except (RobotadaptError, ValueError, TypeError) as error:
            rows[run] = _invalid(row, error)
            continue
        rows[run] = row
        groups.setdefault(key, []).append((run, pieces))
    series = {} if plan.spec.timeseries else None
    for members in groups.values():
        _simulate_group(plan, members, rows, series)
    columns = _columns([rows[run] for run in plan.runs_of(chunk)])
    return ChunkOutput(chunk, columns, series, time.perf_counter() - started)


def _simulate_group(plan, members, rows, series):
    _, reference, sensor, substeps, summary = members[0][1]
    runs = [pieces[0] for _, pieces in members]
    wanted = summary if series is None else _WithSeries(summary)
    try:
        out = simulate_batch(runs, reference, sensor=sensor, substeps=substeps, summary=wanted,
                             batch_size=plan.spec.chunk_size)
    except (RobotadaptError, ValueError, TypeError, FloatingPointError) as error:
        if len(members) == 1:
            rows[members[0][0]] = _invalid(rows[members[0][0]], error)
            return
        for member in members:   # find the runs that fail and let the others complete
            _simulate_group(plan, [member], rows, series)
        return
    metrics, results = (out, None) if series is None else out
    for index, (run, _) in enumerate(members):
        values = {name: np.asarray(value)[index].item() for name, value in metrics.items()}
        status = int(values.pop("status"))
        row = rows[run]
        row["status"] = STATUS_NAMES.get(status, "failed")
        row["reason"] = None if status == 0 else STATUS_MESSAGES.get(status, f"status {status}")
        row.update(values)
        if results is not None and status == 0:
            series[run] = _series_of(results, index)


def _series_of(results, index):
    """The time-series columns of run ``index`` of a batched result."""
    from ..sim.export import timeseries_columns

    per_run = ("q", "qd", "qdd", "tau", "estimates", "status", "failure_time", "failure_q", "failure_qd")
    single = eqx.tree_at(lambda r: [getattr(r, name) for name in per_run], results,
                         [np.asarray(getattr(results, name))[index] for name in per_run])
    return timeseries_columns(single)


def _columns(rows: list[dict]) -> dict:
    names = []
    for row in rows:
        names += [name for name in row if name not in names]
    return {name: [row.get(name) for row in rows] for name in names}


# ---------------------------------------------------------------------------------------------
# files


def _part_path(out: Path, chunk: int) -> Path:
    return out / CHUNKS / f"chunk-{chunk:05d}.parquet"


def _table(columns: dict):
    import pyarrow as pa

    arrays = {}
    for name, values in columns.items():
        present = [v for v in values if v is not None]
        if present and all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in present):
            kind = pa.int64() if all(isinstance(v, int) for v in present) and name in ("run", "point", "chunk") \
                else pa.float64()
            arrays[name] = pa.array([None if v is None else (int(v) if kind == pa.int64() else float(v))
                                     for v in values], type=kind)
        else:
            arrays[name] = pa.array([None if v is None else str(v) for v in values], type=pa.string())
    return pa.table(arrays)


def write_part(out: Path, output: ChunkOutput) -> Path:
    """Write a chunk's part file (and time series) atomically; returns the part file's path."""
    import pyarrow.parquet as pq

    if output.series:
        for run, columns in output.series.items():
            path = out / "timeseries" / f"run-{run:06d}.csv"
            names = list(columns)
            data = np.column_stack([np.asarray(columns[name], dtype=float) for name in names])
            with atomic_path(path) as temporary:
                np.savetxt(temporary, data, delimiter=",", header=",".join(names), comments="", fmt="%.17g")
    path = _part_path(out, output.chunk)
    with atomic_path(path) as temporary:
        pq.write_table(_table(output.rows), temporary)
    return path


def _manifest(plan: SweepPlan) -> dict:
    return {"format": FORMAT_VERSION, "digest": plan.spec.digest(), "name": plan.spec.name,
            "sweep": plan.spec.to_dict(), "controllers": list(plan.controllers), "points": len(plan.points),
            "runs": plan.run_count, "chunk_size": plan.spec.chunk_size, "chunks": plan.chunk_count}


def _check_manifest(out: Path, plan: SweepPlan) -> None:
    path = out / MANIFEST
    wanted = _manifest(plan)
    if path.exists():
        try:
            found = json.loads(path.read_text(encoding="utf-8"))
        except json.JSONDecodeError:
            found = {}
        if found.get("digest") != wanted["digest"] or found.get("runs") != wanted["runs"]:
            raise ConfigError(f"{out} holds another sweep (manifest digest {found.get('digest')!r}, this sweep "
                              f"{wanted['digest']!r}); use a new --out directory or delete {path}")
        return
    write_text_atomic(path, json.dumps(wanted, indent=2) + "\n")


def pending_chunks(out: Path, plan: SweepPlan) -> list[int]:
    """Chunks without a part file (what a resumed sweep still runs)."""
    return [chunk for chunk in range(plan.chunk_count) if not _part_path(out, chunk).exists()]


def collect(out: Path, plan: SweepPlan):
    """Concatenate the part files into ``sweep.parquet`` and ``sweep.csv``; returns the pandas table."""
    import pandas as pd
    import pyarrow.parquet as pq

    parts = [pq.read_table(_part_path(out, chunk)).to_pandas() for chunk in range(plan.chunk_count)]
    table = pd.concat(parts, ignore_index=True, sort=False).sort_values("run", kind="stable").reset_index(drop=True)
    with atomic_path(out / f"{TABLE}.parquet") as temporary:
        table.to_parquet(temporary, index=False)
    with atomic_path(out / f"{TABLE}.csv") as temporary:
        table.to_csv(temporary, index=False)
    return table


# ---------------------------------------------------------------------------------------------
# the whole sweep


@dataclass
class SweepSummary:
    """What :func:`run_sweep` did."""

    out: Path
    runs: int
    chunks_run: int
    chunks_skipped: int
    seconds: float
    table: object = None

    @property
    def problems(self):
        """Rows whose status is not ``completed`` (a pandas DataFrame)."""
        return self.table[self.table["status"] != "completed"]


def run_sweep(spec: SweepSpec, out, *, client=None, progress: Callable[[int, int], None] | None = None,
              retries: int = 3) -> SweepSummary:
    """Run a sweep into ``out`` (resuming what a previous run left), locally or on a Dask cluster.

    Parameters
    ----------
    spec : SweepSpec
    out : path-like
        Output directory (layout in the module docstring).
    client : distributed.Client, optional
        Run one task per chunk on this cluster; without it, chunks run in this process.
    progress : callable, optional
        ``progress(done_chunks, total_chunks)``, after every chunk (and once at the start).
    retries : int
        Times Dask reruns a chunk whose task raised (a crashed worker is rescheduled anyway).

    Returns
    -------
    SweepSummary
    """
    started = time.perf_counter()
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    plan = plan_sweep(spec)
    _check_manifest(out, plan)
    pending = pending_chunks(out, plan)
    done = plan.chunk_count - len(pending)
    if progress:
        progress(done, plan.chunk_count)
    if client is None:
        for chunk in pending:
            write_part(out, run_chunk(plan, chunk))
            done += 1
            if progress:
                progress(done, plan.chunk_count)
    else:
        from distributed import as_completed

        futures = [client.submit(run_chunk, plan, chunk, key=f"robotadapt-sweep-{spec.digest()}-chunk-{chunk:05d}",
                                 retries=retries, pure=False) for chunk in pending]
        for future in as_completed(futures):
            write_part(out, future.result())
            future.release()
            done += 1
            if progress:
                progress(done, plan.chunk_count)
    table = collect(out, plan)
    return SweepSummary(out=out, runs=plan.run_count, chunks_run=len(pending),
                        chunks_skipped=plan.chunk_count - len(pending), seconds=time.perf_counter() - started,
                        table=table)
