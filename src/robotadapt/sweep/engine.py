"""The sweep engine: points to runs, runs to chunks, chunks to vectorised batches and part files.

* **Runs.** Every point of the sweep (:meth:`SweepSpec.points`) runs once per selected
  controller of the base scenario: the point's values are applied to the base as ``--set``
  overrides and the result is validated by :func:`robotadapt.config.load`, so a sweep can vary
  anything a scenario file holds. Runs are numbered controller by controller, point by point.
  When every axis writes inside its own part of the scenario (the events, or one controller),
  each axis value is validated once and a point's scenario is composed from those parts, equal
  to its full validation (:class:`_Composer`).
* **Chunks.** Consecutive runs form chunks of ``chunk_size``. A chunk's runs are built with
  the scenario runner's builders (:mod:`robotadapt.study.build`; each piece once per process for
  the scenario parts it reads), grouped by structure
  (:func:`robotadapt.sim.batch.structure_key`) and each group is simulated as one vectorised
  batch padded to ``chunk_size`` (one compiled program serves every chunk), computing the
  metrics of ``robotadapt run`` inside it (:class:`~robotadapt.study.metrics.RunMetrics`).
* **Files.** ``OUT/manifest.json`` (the sweep, written first), one part file per chunk
  ``OUT/chunks/chunk-00042.parquet`` written atomically by the process that collects the
  results, and at the end the table of all runs ``OUT/sweep.parquet`` and ``OUT/sweep.csv``
  (plus ``OUT/timeseries/run-000042.csv`` per run with ``timeseries = true``).
* **Exactly once.** A chunk's rows reach the disk only through its part file, which is
  renamed into place complete; the final table is built from the part files. A chunk lost
  with a worker is run again by Dask; an interrupted sweep started again with the same
  ``--out`` skips the chunks whose part file exists and is whole (readable, with the chunk's
  runs; a 0-byte or truncated one is run again, with a note). A run with bad values (one the
  scenario validation or the simulator rejects) becomes a row with ``status = "invalid"`` and
  the message; a run whose simulation stops early, ``status = "failed"`` with the reason.
* **Same sweep.** The manifest's digest covers the base scenario's content (after ``base``
  inheritance, read once at planning and shipped to the workers), ``sweep.set``, the axes,
  every option that changes the rows, and the robotadapt version. Resuming with another
  digest is refused with what changed (``restart=True`` discards the old results instead).
* **Checked first.** Every axis key must fit the base scenario (a key path that parses,
  indices that exist, keys the schema knows), and the number of runs, known from the axes'
  lengths, must not exceed ``max_runs`` (default :data:`MAX_RUNS`, or the environment
  variable ``ROBOTADAPT_MAX_SWEEP_RUNS``): both before anything runs or is expanded.
* **Where.** In this process by default; on a Dask cluster (:func:`run_sweep`'s ``client``),
  one task per chunk.
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import math
import os
import re
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path

import equinox as eqx
import jax
import numpy as np

from .._io import atomic_path, write_text_atomic
from ..config import apply_overrides, locate, parse
from ..config.loading import _split as split_key_path, expand
from ..config.schema import _check_memory
from ..errors import ConfigError, RobotadaptError
from ..native._errors import NativeUnavailable
from ..sim.backend import choose_backend
from ..sim.batch import Run, simulate_batch, structure_key
from ..sim._structure import _memo_by_identity
from ..sim.cache import enable_compilation_cache
from ..sim.result import STATUS_MESSAGES
from ..study.metrics import RunMetrics, metrics_for
from .spec import SweepSpec, expand_overrides, resolve_keys

MANIFEST = "manifest.json"
CHUNKS = "chunks"
TIMESERIES = "timeseries"
TABLE = "sweep"
FORMAT_VERSION = 2
STATUS_NAMES = {0: "completed"}
"""Row status: ``completed``, ``failed`` (the simulation stopped early) or ``invalid`` (bad values)."""
MAX_RUNS = 1_000_000
"""Default largest number of runs of one sweep (``max_runs``; environment ``ROBOTADAPT_MAX_SWEEP_RUNS``)."""
MAX_RUNS_ENV = "ROBOTADAPT_MAX_SWEEP_RUNS"
ROW_ERRORS = (RobotadaptError, ValueError, ArithmeticError)
"""Exceptions that make one run ``invalid`` (bad values: a rejected scenario, an out-of-range integer...).

Anything else (a ``TypeError``, a ``KeyError``...) is a defect, not a bad value: it stops the sweep."""
PART_COLUMNS = ("run", "point", "controller", "chunk", "status", "reason")
"""Columns every part file has."""


@dataclass(frozen=True)
class SweepPlan:
    """Everything a worker needs to run any chunk of a sweep (plain, picklable data).

    ``points`` is the lazy :class:`~robotadapt.sweep.spec.Points` sequence; ``base`` the base
    scenario's data after ``base`` inheritance (before ``sweep.set``), read once by
    :func:`plan_sweep`, so every run sees the same base whatever happens to its file;
    ``fingerprint`` what the manifest digest covers, part by part (base content, ``sweep.set``,
    axes, options, robotadapt version; see :attr:`digest`); ``backend`` where the batches run
    (:func:`robotadapt.sim.batch.simulate_batch`'s ``backend``; ``None``, each worker's default).
    The backend is not in the digest: both give the same rows to rounding (<= 1e-12 relative).
    """

    spec: SweepSpec
    points: Sequence
    controllers: tuple
    base: dict = field(default_factory=dict)
    base_label: str = ""
    fingerprint: dict = field(default_factory=dict)
    fixed: dict = field(default_factory=dict)
    targets: dict = field(default_factory=dict)
    extra: Callable | None = None
    backend: str | None = None

    @property
    def run_count(self) -> int:
        return len(self.points) * len(self.controllers)

    @property
    def chunk_count(self) -> int:
        return math.ceil(self.run_count / self.spec.chunk_size)

    @property
    def digest(self) -> str:
        """16 hex digits of SHA-256 over :attr:`fingerprint`."""
        return _digest(self.fingerprint)

    def runs_of(self, chunk: int) -> range:
        size = self.spec.chunk_size
        return range(chunk * size, min((chunk + 1) * size, self.run_count))

    def locate(self, run: int) -> tuple[int, str]:
        """``(point index, controller name)`` of a run."""
        return run % len(self.points), self.controllers[run // len(self.points)]

    def overrides(self, run: int) -> dict:
        """The run's overrides in index form: ``sweep.set`` then the point (named keys resolved)."""
        point, _ = self.locate(run)
        return self.point_overrides(self.points[point])

    def point_overrides(self, point: dict) -> dict:
        """:meth:`overrides` of the point ``{axis key: value}``."""
        return {**self.fixed, **expand_overrides(point, self.targets)}

    def scenario(self, overrides: dict):
        """The base scenario with ``overrides`` applied and validated (as :func:`robotadapt.config.load`)."""
        return parse(self.base, self.base_label, overrides)


def _json_text(data) -> str:
    return json.dumps(data, sort_keys=True, default=str)


def _digest(data) -> str:
    return hashlib.sha256(_json_text(data).encode()).hexdigest()[:16]


def _fingerprint(spec: SweepSpec, base: dict, controllers: tuple, extra=None) -> dict:
    """The digests of what decides a sweep's rows, part by part (for the manifest and its messages)."""
    import robotadapt

    sweep = spec.to_dict()["sweep"]
    options = {key: sweep[key] for key in ("chunk_size", "samples", "seed", "timeseries", "sampler") if key in sweep}
    if extra is not None:
        options["extra"] = repr(extra)
    return {"base": _digest(base), "set": _digest(spec.fixed), "axes": _digest(spec.to_dict()["axes"]),
            "options": _digest({**options, "controllers": list(controllers)}), "version": robotadapt.__version__}


FINGERPRINT_PARTS = {
    "base": "the base scenario's content (the file {base}, after base inheritance) was edited",
    "set": "sweep.set changed",
    "axes": "the axes changed",
    "options": "the options changed (controllers, chunk_size, samples, seed, sampler, timeseries or extra columns)",
    "version": "it was written by robotadapt {found}, this is robotadapt {wanted}",
}


def max_runs_limit(max_runs: int | None = None) -> int:
    """The largest sweep allowed: ``max_runs``, else ``$ROBOTADAPT_MAX_SWEEP_RUNS``, else :data:`MAX_RUNS`.

    Examples
    --------
    >>> max_runs_limit(10)
    10
    """
    if max_runs is None:
        text = os.environ.get(MAX_RUNS_ENV)
        if text is None:
            return MAX_RUNS
        try:
            max_runs = int(text.strip().replace("_", ""))
        except ValueError:
            max_runs = 0
        if max_runs < 1:
            raise ConfigError(f"the environment variable {MAX_RUNS_ENV}: expected a positive integer, got {text!r}")
    if isinstance(max_runs, bool) or not isinstance(max_runs, int) or max_runs < 1:
        raise ConfigError(f"max_runs: expected a positive integer, got {max_runs!r}")
    return max_runs


def plan_sweep(spec: SweepSpec, *, max_runs: int | None = None, extra: Callable | None = None,
               backend: str | None = None) -> SweepPlan:
    """Resolve the controllers and the keys, check the axis keys and the size, and plan the points (lazily).

    Parameters
    ----------
    spec : SweepSpec
    max_runs : int, optional
        Refuse a sweep of more runs (points times controllers); default :func:`max_runs_limit`.
    extra : callable, optional
        ``extra(scenario, controller_spec)`` -> a summary (hashable, stable: e.g. a frozen
        dataclass) called as ``summary(result, plant, schedule)`` inside the batch like
        :class:`RunMetrics`; its dict of scalars adds columns to every row (the tuner's
        objective, :mod:`robotadapt.tune`). Its ``repr`` is part of the digest.
    backend : {None, "native", "jax"}
        Where every chunk's batches run (:mod:`robotadapt.sim.backend`; ``None``: native where
        the worker finds a C compiler, JAX otherwise).

    Raises
    ------
    ConfigError
        For an unknown backend. If the base scenario (with ``sweep.set``) is invalid, is a suite or a model comparison,
        or lacks a selected controller; if an axis key does not fit the base scenario; if the
        sweep has more than ``max_runs`` runs.

    Examples
    --------
    >>> from robotadapt.sweep import parse_sweep
    >>> spec = parse_sweep({"sweep": {"base": "thesis-case3", "controllers": ["adaptive"]},
    ...                     "axes": {"events[0].mass": {"grid": [10.0, 225.0, 3]}}})
    >>> plan = plan_sweep(spec)
    >>> plan.run_count, plan.points[2]
    (3, {'events[0].mass': 225.0})
    """
    limit = max_runs_limit(max_runs)
    if backend is not None:
        choose_backend(backend)     # an unknown name: a ConfigError listing the known ones
    path, label = locate(spec.base)
    data = expand(path, label)
    try:
        fixed = _resolved(spec.fixed, data, lambda: parse(data, label)) if spec.fixed else {}
        base = parse(data, label, fixed)
    except ConfigError as error:
        if not spec.fixed:
            raise
        raise ConfigError(f"{spec.source}: sweep.set {sorted(spec.fixed)} on the base scenario: {error}") from None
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
    runs = spec.point_count * len(selected)
    if runs > limit:
        lengths = " x ".join(f"{axis.key} {axis.length}" for axis in spec.axes if axis.kind != "random")
        factors = [lengths] if lengths else []
        factors += [f"samples {spec.samples}"] if spec.samples > 1 else []
        factors.append(f"{len(selected)} controller(s)")
        raise ConfigError(f"{spec.source}: the sweep has {runs:,} runs ({' x '.join(factors)}), more than the limit "
                          f"of {limit:,}; shrink the axes, or raise the limit (run_sweep(max_runs={runs}) or the "
                          f"environment variable {MAX_RUNS_ENV}={runs})")
    try:
        targets = resolve_keys([axis.key for axis in spec.axes], apply_overrides(data, fixed), base)
    except ConfigError as error:
        raise ConfigError(f"{spec.source}: axes: {error}") from None
    for axis in spec.axes:
        _check_axis_key(spec, axis, data, label, fixed, targets)
    return SweepPlan(spec, spec.lazy_points(), tuple(selected), base=data, base_label=label,
                     fingerprint=_fingerprint(spec, data, tuple(selected), extra), fixed=fixed, targets=targets,
                     extra=extra, backend=backend)


def _resolved(overrides: dict, data: dict, scenario) -> dict:
    """``overrides`` in index form (:func:`~robotadapt.sweep.spec.expand_overrides`); ``scenario()``
    validates ``data``, called only when a key names a controller or an entry."""
    plain = all(not key.startswith("controllers.") and not re.search(r"\[[^\]]*[^\d\]][^\]]*\]$", key)
                for key in overrides)
    if plain:
        return dict(overrides)
    return expand_overrides(overrides, resolve_keys(list(overrides), data, scenario()))


_UNKNOWN_KEYS = re.compile(r"unknown key\(s\) (.+?); the keys of")
_UNKNOWN_NAMES = re.compile(r"(\S+): unknown [\w ]*?\(s\) \[(.*?)\]")


def _unknown_paths(message: str) -> list[str]:
    """The key paths a scenario-validation message reports as unknown.

    Two forms: ``unknown key(s) a.b, a.c; the keys of ...`` (any table) and
    ``a.parameters: unknown ...(s) ['name', ...]`` (tables keyed by name, e.g. SAM parameters).
    """
    paths = []
    match = _UNKNOWN_KEYS.search(message)
    if match:
        paths += match.group(1).split(", ")
    match = _UNKNOWN_NAMES.search(message)
    if match:
        paths += [f"{match.group(1)}.{name.strip().strip(chr(39))}" for name in match.group(2).split(",")]
    return paths


def _check_axis_key(spec: SweepSpec, axis, data: dict, label: str, fixed: dict, targets: dict) -> None:
    """Raise if ``axis.key`` cannot address the base scenario: it does not parse, an index is out of range,
    a step is not a table, or the schema has no such key. A value the key rejects is left to its run."""
    where = f"{spec.source}: axes.{axis.key!r}"
    probe = axis.values[0] if axis.kind == "list" else axis.arguments[0]   # a grid's start, a law's low or mean
    try:
        overrides = {**fixed, **expand_overrides({axis.key: probe}, targets)}
        applied = apply_overrides(data, overrides)
    except ConfigError as error:
        raise ConfigError(f"{where}: the key does not fit the base scenario {label}: {error}; an axis key is a "
                          f"key path of the base scenario, as `robotadapt run --set` takes (`robotadapt show "
                          f"{spec.base}` prints them)") from None
    try:
        parse(applied, label)
    except ConfigError as error:
        key = axis.key
        for path in _unknown_paths(str(error)):
            if key == path or key.startswith((path + ".", path + "[")):
                raise ConfigError(f"{where}: the base scenario {label} has no key {path!r}: {error}") from None
    except ROW_ERRORS:
        pass   # a valid key with a bad value: that run's row says so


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


@dataclass(frozen=True)
class _Joined:
    """:class:`RunMetrics` plus the columns of an ``extra`` summary (:func:`plan_sweep`)."""

    summary: RunMetrics
    extra: Callable

    def __call__(self, result, plant, schedule):
        return {**self.summary(result, plant, schedule), **self.extra(result, plant, schedule)}


_BY_IDENTITY: dict = {}


def _built(kind, sections, text, build):
    """:func:`_cached` keyed first by the scenario sections ``build`` reads (the very objects: a composed
    point shares them with the base and the other points, :class:`_Composer`), then by their JSON
    ``text()``, computed only when those objects are new (a point parsed in full)."""
    return _identical(kind, sections, lambda: _cached(kind, text(), build))


def _pieces(scenario, spec, extra=None):
    """The simulator inputs of one controller of a scenario, built as ``robotadapt run`` builds them."""
    from ..study import build as runner

    data = {}

    def plant_data():
        if "plant" not in data:
            data["plant"] = scenario.plant.to_dict()
        return data["plant"]

    plant = _built("plant", (scenario.plant,), lambda: _json_text(plant_data()), lambda: runner.build_plant(scenario))
    # build_reference reads the transducer (an online reference and its filter) and the plant (a
    # task-space path is mapped through its kinematics) besides the reference and the timing.
    reference = _built("reference", (scenario.reference, scenario.simulation, scenario.transducer, scenario.plant),
                       lambda: _json_text([scenario.reference.to_dict(), scenario.simulation.duration,
                                           scenario.simulation.dt,
                                           None if scenario.transducer is None else scenario.transducer.to_dict(),
                                           plant_data()]),
                       lambda: runner.build_reference(scenario))
    schedule = _built("schedule", (scenario.plant, scenario.events),
                      lambda: _json_text([plant_data(), [event.to_dict() for event in scenario.events]]),
                      lambda: runner.build_schedule(scenario, plant))
    controller = _built("controller", (scenario.plant, spec), lambda: _json_text([plant_data(), spec.to_dict()]),
                        lambda: runner.build_controller(scenario, spec))
    # The run options (noise, sensor, limits, seed, workspace) read more of the scenario: keyed by every
    # section but the controllers.
    sections = tuple(getattr(scenario, item.name) for item in dataclasses.fields(scenario) if item.name != "controllers")
    options = dict(_identical("options", sections, lambda: runner.build_run_options(scenario)))
    sensor = options.pop("sensor")
    run = Run(plant, controller, schedule=schedule, **options)
    summary = metrics_for(scenario, spec)  # the metrics of robotadapt run, one implementation
    if extra is not None:
        summary = _Joined(summary, extra(scenario, spec))
    return run, reference, sensor, int(scenario.simulation.substeps), summary


def _identical(kind, objects, build):
    """``build()``, remembered for these very ``objects`` (compared by identity), one cache per ``kind``."""
    return _memo_by_identity(_BY_IDENTITY.setdefault(kind, {}), tuple(objects), build, limit=_CACHE_LIMIT)


@dataclass(frozen=True)
class _WithSeries:
    """A summary that also hands back the time series (for ``timeseries = true``)."""

    summary: RunMetrics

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
    return json.dumps(value, default=str) if isinstance(value, (list, tuple, dict)) else value


def _base_row(plan: SweepPlan, chunk: int, run: int, point_values: dict | None = None) -> dict:
    point, controller = plan.locate(run)
    values = plan.points[point] if point_values is None else point_values
    row = {"run": run, "point": point, "controller": controller, "chunk": chunk}
    row.update({axis.key: _axis_value(values[axis.key]) for axis in plan.spec.axes})
    return row


def _invalid(row: dict, error: Exception) -> dict:
    return {**row, "status": "invalid", "reason": f"{type(error).__name__}: {error}"}


def _unit(path: str):
    """The part of a scenario an index-form key path writes, when no other part's validation reads it: the
    events (``events[i].KEY``), or one controller (``controllers[i].KEY``, not its name or kind); else ``None``."""
    steps = split_key_path(path)
    if len(steps) < 3 or not isinstance(steps[1], int):
        return None
    if steps[0] == "events":
        return ("events",)
    if steps[0] == "controllers" and steps[2] not in ("name", "kind"):
        return ("controllers", steps[1])
    return None


_COMPOSERS: dict = {}


class _Composer:
    """A sweep point's validated scenario, per process: composed from once-validated parts, or parsed in full.

    Parsing a point's scenario validates all of it (milliseconds). When every axis writes inside one
    :func:`_unit` (the events, or one controller) and no two axes share one, a point's scenario is the
    base scenario (``sweep.set`` applied) with each axis's unit taken from the scenario validated with
    that axis's value alone (the other axes at the base): each (axis, value) is parsed once per
    process, a point costs a dataclass copy. The scenario's validation reads a unit only with the
    base's plant, reference and simulation, which no axis then changes, so this is the point's parse:
    the same object, and for an invalid value the same error (the first in the order the whole parse
    meets them: the expansion of the point's keys in order, then the events, then the controllers in
    order). The first composed point of each process is parsed in full as well and compared; a
    difference turns composition off for the sweep (every point then parsed in full).
    """

    def __init__(self, plan: SweepPlan):
        self.plan = plan
        units = [_unit(plan.targets[axis.key].path) for axis in plan.spec.axes]
        self.units = {axis.key: unit for axis, unit in zip(plan.spec.axes, units)}
        self.composing = all(unit is not None for unit in units) and len(set(units)) == len(units)
        self.checked = False
        self.parts: dict = {}

    def scenario(self, point: dict):
        """The validated scenario of the point ``{axis key: value}``; raises as ``plan.scenario`` would."""
        if not self.composing:
            return self.parsed(point)
        composed = self.composed(point)
        if not self.checked:
            self.checked = True
            try:
                whole = self.parsed(point)
            except ROW_ERRORS:
                whole = None
            if whole is None or not _equal(whole, composed):
                self.composing = False
                return self.parsed(point)
        return composed

    def parsed(self, point: dict):
        plan = self.plan
        overrides = plan.point_overrides(point)
        return _cached("scenario", _json_text([plan.digest, overrides]), lambda: plan.scenario(overrides))

    def _part(self, key, value):
        """``(expanded overrides, scenario)`` of one axis value, or the error of either, remembered."""
        index = (key, _json_text(value))
        if index not in self.parts:
            if len(self.parts) >= _CACHE_LIMIT:    # e.g. a random axis: a value per point
                self.parts.clear()
            try:
                expanded = expand_overrides({key: value}, self.plan.targets)
            except ROW_ERRORS as error:
                self.parts[index] = (error, None)
            else:
                try:
                    self.parts[index] = (expanded, self.plan.scenario({**self.plan.fixed, **expanded}))
                except ROW_ERRORS as error:
                    self.parts[index] = (expanded, error)
        return self.parts[index]

    def composed(self, point: dict):
        parts = {key: self._part(key, value) for key, value in point.items()}
        for expanded, _ in parts.values():
            if isinstance(expanded, Exception):
                raise expanded
        order = sorted(parts, key=lambda key: (self.units[key][0] != "events", self.units[key][1:]))
        for key in order:
            if isinstance(parts[key][1], Exception):
                raise parts[key][1]
        base = _cached("scenario", _json_text([self.plan.digest, self.plan.fixed]),
                       lambda: self.plan.scenario(self.plan.fixed))
        events, controllers = base.events, list(base.controllers)
        for key, (_, scenario) in parts.items():
            unit = self.units[key]
            if unit[0] == "events":
                events = scenario.events
            else:
                controllers[unit[1]] = scenario.controllers[unit[1]]
        controllers = _identical("controllers", tuple(controllers), lambda: tuple(controllers))
        scenario = dataclasses.replace(base, events=events, controllers=controllers)
        # The one check of the whole scenario an axis's own part cannot make: every controller's
        # recorded series together (two controller axes may each pass alone).
        _check_memory(scenario, scenario.source)
        return scenario


def _value_key(tree):
    """A hashable key of a pytree's structure and values (its array leaves by their bytes)."""
    def value(leaf):
        array = np.asarray(leaf)
        return (array.shape, array.dtype.str, array.tobytes())

    return _identical("value", (tree,), lambda: (jax.tree.structure(tree), tuple(map(value, jax.tree.leaves(tree)))))


def _equal(first, second) -> bool:
    try:
        return bool(first == second)
    except (ValueError, TypeError):     # an array inside compares elementwise: not provably equal
        return False


def _composer(plan: SweepPlan) -> _Composer:
    """The :class:`_Composer` of this sweep in this process (kept across its chunks)."""
    key = (plan.digest, plan.base_label)
    composer = _COMPOSERS.get(key)
    if composer is None:
        if len(_COMPOSERS) > 16:
            _COMPOSERS.clear()
        composer = _COMPOSERS[key] = _Composer(plan)
    return composer


def run_chunk(plan: SweepPlan, chunk: int) -> ChunkOutput:
    """Run one chunk of a sweep and return its rows (any process; no files are written).

    Runs with bad values become ``invalid`` rows with the message; the other runs of the
    chunk still complete. Each point's scenario comes from :class:`_Composer`.
    """
    started = time.perf_counter()
    enable_compilation_cache()      # before building: a worker's references compile JAX programs too
    composer = _composer(plan)
    rows, groups, sensors = {}, {}, {}
    for run in plan.runs_of(chunk):
        index, name = plan.locate(run)
        point = plan.points[index]
        row = _base_row(plan, chunk, run, point)
        try:
            scenario = composer.scenario(point)
            spec = next(c for c in scenario.controllers if c.name == name)
            pieces = _pieces(scenario, spec) if plan.extra is None else _pieces(scenario, spec, plan.extra)
            # A batch shares its sensor options: one object per value, part of the group's key.
            sensor = sensors.setdefault(_value_key(pieces[2]), pieces[2])
            pieces = (pieces[0], pieces[1], sensor, *pieces[3:])
            key = (structure_key(pieces[0], pieces[1], sensor), id(pieces[1]), id(sensor), pieces[3], pieces[4])
        except ROW_ERRORS as error:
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
                             batch_size=plan.spec.chunk_size, backend=plan.backend)
    except NativeUnavailable:
        raise       # not a bad value of a run: the backend asked for cannot serve this sweep
    except ROW_ERRORS as error:
        if len(members) == 1:
            rows[members[0][0]] = _invalid(rows[members[0][0]], error)
            return
        for member in members:   # find the runs that fail and let the others complete
            _simulate_group(plan, [member], rows, series)
        return
    metrics, results = (out, None) if series is None else out
    metrics = {name: np.asarray(value).tolist() for name, value in metrics.items()}   # Python numbers, per run
    for index, (run, _) in enumerate(members):
        values = {name: value[index] for name, value in metrics.items()}
        status = int(values.pop("status"))
        row = rows[run]
        row["status"] = STATUS_NAMES.get(status, "failed")
        row["reason"] = None if status == 0 else STATUS_MESSAGES.get(status, f"status {status}")
        row.update(values)
        if results is not None and status == 0:
            series[run] = _series_of(results, index)


def _series_of(results, index):
    """The time-series columns of run ``index`` of a batched result.

    Every array of a result that comes back from the batch has the batch axis in front (the
    shared ones too: ``vmap`` batches every output), so all of them are indexed.
    """
    from ..sim.export import timeseries_columns

    single = jax.tree.map(lambda leaf: np.asarray(leaf)[index] if eqx.is_array(leaf) else leaf, results)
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
            path = out / TIMESERIES / f"run-{run:06d}.csv"
            names = list(columns)
            data = np.column_stack([np.asarray(columns[name], dtype=float) for name in names])
            with atomic_path(path) as temporary:
                np.savetxt(temporary, data, delimiter=",", header=",".join(names), comments="", fmt="%.17g")
    path = _part_path(out, output.chunk)
    with atomic_path(path) as temporary:
        pq.write_table(_table(output.rows), temporary)
    return path


def _manifest(plan: SweepPlan) -> dict:
    return {"format": FORMAT_VERSION, "digest": plan.digest, "fingerprint": plan.fingerprint, "name": plan.spec.name,
            "base": plan.base_label, "sweep": plan.spec.to_dict(), "controllers": list(plan.controllers),
            "points": len(plan.points), "runs": plan.run_count, "chunk_size": plan.spec.chunk_size,
            "chunks": plan.chunk_count}


def _changes(found: dict, plan: SweepPlan) -> list[str]:
    """What differs between the sweep that wrote manifest ``found`` and ``plan``, in words."""
    old = found.get("fingerprint")
    if found.get("format") != FORMAT_VERSION or not isinstance(old, dict):
        return [f"it was written by an older robotadapt (manifest format {found.get('format')!r}), whose digest did "
                f"not cover the base scenario's content, so its rows cannot be trusted to match"]
    wanted = plan.fingerprint
    changes = [text.format(base=plan.base_label, found=old.get(part), wanted=wanted[part])
               for part, text in FINGERPRINT_PARTS.items() if old.get(part) != wanted[part]]
    return changes or [f"its digest {found.get('digest')!r} differs from this sweep's {plan.digest!r}"]


def _outputs(out: Path) -> list[Path]:
    """The files a sweep writes into ``out`` (and temporaries of them left by a killed process)."""
    names = [MANIFEST, f"{TABLE}.parquet", f"{TABLE}.csv"]
    paths = [out / name for name in names] + [path for name in names for path in out.glob(f".{name}.*.partial")]
    for folder, pattern in ((CHUNKS, "chunk-*.parquet"), (TIMESERIES, "run-*.csv")):
        paths += sorted((out / folder).glob(pattern)) + sorted((out / folder).glob(f".{pattern}.*.partial"))
    return [path for path in paths if path.is_file()]


def _remove_stale_temporaries(out: Path, age: float = 60.0) -> None:
    """Delete the temporaries (``.NAME.*.partial``) of a killed sweep, older than ``age`` seconds."""
    now = time.time()
    for path in _outputs(out):
        if path.name.endswith(".partial") and now - path.stat().st_mtime > age:
            path.unlink(missing_ok=True)


def _check_manifest(out: Path, plan: SweepPlan, restart: bool = False) -> None:
    """Write the manifest, or check that the one in ``out`` is this sweep's (``restart``: discard the old results)."""
    path = out / MANIFEST
    advice = (f"use a new --out directory, delete {out}, or start again with restart=True (robotadapt sweep "
              f"--restart), which deletes the old results")
    if restart:
        for old in _outputs(out):
            old.unlink(missing_ok=True)
    elif path.exists():
        try:
            found = json.loads(path.read_text(encoding="utf-8"))
        except (OSError, UnicodeDecodeError, json.JSONDecodeError) as error:
            raise ConfigError(f"{path}: the manifest of the sweep in {out} is unreadable ({error}); {advice}") from None
        if not isinstance(found, dict):
            raise ConfigError(f"{path}: the manifest of the sweep in {out} is not a JSON object; {advice}")
        if found.get("digest") != plan.digest or found.get("runs") != plan.run_count:
            raise ConfigError(f"{out} holds another sweep's results (manifest digest {found.get('digest')!r}, "
                              f"this sweep {plan.digest!r}): {'; '.join(_changes(found, plan))}. Resuming would mix "
                              f"its rows with this sweep's: {advice}")
        _remove_stale_temporaries(out)
        return
    else:
        parts = sorted((out / CHUNKS).glob("chunk-*.parquet"))
        if parts:
            raise ConfigError(f"{out} holds {len(parts)} part file(s) in {CHUNKS}/ but no {MANIFEST}, so which sweep "
                              f"wrote them cannot be told; {advice}")
    write_text_atomic(path, json.dumps(_manifest(plan), indent=2) + "\n")


def _part_problem(path: Path, runs: range) -> str | None:
    """Why the part file ``path`` cannot stand for the chunk of ``runs`` (``None`` when it can)."""
    import pyarrow as pa
    import pyarrow.parquet as pq

    try:
        table = pq.read_table(path)
    except (OSError, ValueError, pa.ArrowException) as error:
        size = path.stat().st_size if path.exists() else 0
        return f"unreadable ({size} bytes: {type(error).__name__}: {error})"
    missing = [name for name in PART_COLUMNS if name not in table.column_names]
    if missing:
        return f"lacks the column(s) {missing}"
    if table.num_rows != len(runs) or table.column("run").to_pylist() != list(runs):
        return f"holds {table.num_rows} rows, not the runs {runs.start}..{runs.stop - 1}"
    return None


def inspect_parts(out: Path, plan: SweepPlan) -> tuple[list[int], list[str]]:
    """The chunks still to run and a note for every part file that is there but unusable.

    A part file counts when it is readable Parquet with the chunk's runs, in order, and the
    columns of every part (:data:`PART_COLUMNS`); a 0-byte, truncated or foreign one is run again.
    """
    pending, notes = [], []
    for chunk in range(plan.chunk_count):
        path = _part_path(out, chunk)
        if not path.exists():
            pending.append(chunk)
            continue
        problem = _part_problem(path, plan.runs_of(chunk))
        if problem is not None:
            pending.append(chunk)
            notes.append(f"{path}: {problem}; chunk {chunk} runs again")
    return pending, notes


def pending_chunks(out: Path, plan: SweepPlan) -> list[int]:
    """Chunks without a usable part file (what a resumed sweep still runs; see :func:`inspect_parts`)."""
    return inspect_parts(out, plan)[0]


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
    """What :func:`run_sweep` did; ``notes`` says what it found and repaired (e.g. a truncated part file)."""

    out: Path
    runs: int
    chunks_run: int
    chunks_skipped: int
    seconds: float
    table: object = None
    notes: tuple = ()

    @property
    def problems(self):
        """Rows whose status is not ``completed`` (a pandas DataFrame)."""
        return self.table[self.table["status"] != "completed"]


def run_sweep(spec: SweepSpec, out, *, client=None, progress: Callable[[int, int], None] | None = None,
              retries: int = 3, max_runs: int | None = None, restart: bool = False,
              extra: Callable | None = None, backend: str | None = None) -> SweepSummary:
    """Run a sweep into ``out`` (resuming what a previous run of the same sweep left), locally or on Dask.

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
        Times Dask reruns a chunk whose task raised (a crashed worker is rescheduled anyway); >= 0.
    max_runs : int, optional
        Refuse a sweep of more runs (default :func:`max_runs_limit`: ``$ROBOTADAPT_MAX_SWEEP_RUNS``
        or :data:`MAX_RUNS`).
    restart : bool
        Delete the results of any previous sweep in ``out`` (manifest, part files, tables, time
        series) and run everything; without it a different sweep's results make this an error.
    extra : callable, optional
        More columns computed inside the batch (:func:`plan_sweep`).
    backend : {None, "native", "jax"}
        Where the batches run (:func:`plan_sweep`).

    Returns
    -------
    SweepSummary

    Raises
    ------
    ConfigError
        For a bad argument, a sweep that does not fit its base or is too large (:func:`plan_sweep`),
        or an ``out`` that is a file or holds another sweep's results (what changed, and what to do).
    """
    started = time.perf_counter()
    if isinstance(retries, bool) or not isinstance(retries, int) or retries < 0:
        raise ConfigError(f"retries: expected an integer >= 0 (times a chunk whose task raised is rerun), "
                          f"got {retries!r}")
    if not isinstance(restart, bool):
        raise ConfigError(f"restart: expected True or False, got {restart!r}")
    out = Path(out)
    if out.exists() and not out.is_dir():
        raise ConfigError(f"{out}: the sweep's output directory is a file; give a directory (new or a sweep's)")
    plan = plan_sweep(spec, max_runs=max_runs, extra=extra, backend=backend)
    out.mkdir(parents=True, exist_ok=True)
    _check_manifest(out, plan, restart)
    pending, notes = inspect_parts(out, plan)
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

        futures = [client.submit(run_chunk, plan, chunk, key=f"robotadapt-sweep-{plan.digest}-chunk-{chunk:05d}",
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
                        table=table, notes=tuple(notes))
