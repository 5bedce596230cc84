"""Sweep files: a base scenario plus axes of values, expanded to one run per point and controller.

A sweep file is TOML::

    [sweep]
    name = "payload-gamma"            # optional; default: the file's stem
    base = "thesis-case3"             # a built-in scenario or a scenario file (relative to this file)
    controllers = ["adaptive"]        # optional: which of the base's controllers run (default: all)
    chunk_size = 64                   # runs per chunk: one vectorised batch, one part file
    samples = 1                       # random draws per grid point (random axes only)
    seed = 0                          # seed of the random draws
    timeseries = false                # also write every run's time series (CSV)

    [sweep.set]                       # optional: fixed overrides of the base, as ``--set``
    "simulation.duration" = 2.0

    [axes]                            # key path (as ``--set``) = values
    "events[0].mass" = { grid = [10.0, 225.0, 5] }                      # start, stop, count
    "controllers[2].adaptation.gamma[2]" = { grid = [1e4, 1e6, 3], scale = "log" }
    "controllers[2].adaptation.psi" = { list = [[6.8, 6.8], [4.0, 4.0]] }
    "plant.parameters.m1" = { random = "uniform", low = 80.0, high = 100.0 }
    "noise.seed" = { random = "integers", low = 0, high = 1000 }

Grid and list axes combine as a Cartesian product, in the order written; every product point
gets ``samples`` draws of the random axes (``uniform``, ``loguniform`` and ``integers`` take
``low``/``high``, ``high`` exclusive for integers; ``normal`` takes ``mean``/``std``), drawn
with ``numpy.random.default_rng(seed)`` axis by axis, so a sweep file always expands to the
same points. A sweep needs at least one axis (``robotadapt run`` runs the base alone).

The number of points is known from the axes' lengths without expanding them
(:attr:`SweepSpec.point_count`); :meth:`SweepSpec.lazy_points` gives them one at a time, so a
sweep's size can be checked before anything is allocated (:func:`robotadapt.sweep.plan_sweep`).
"""

from __future__ import annotations

import functools
import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..config import builtin_names
from ..config.loading import read_toml
from ..errors import ConfigError

DISTRIBUTIONS = {"uniform": ("low", "high"), "loguniform": ("low", "high"), "normal": ("mean", "std"),
                 "integers": ("low", "high")}
SWEEP_KEYS = ("name", "base", "controllers", "chunk_size", "samples", "seed", "timeseries", "set")
DEFAULT_CHUNK_SIZE = 64


@dataclass(frozen=True)
class Axis:
    """One swept key: ``kind`` is ``"grid"``, ``"list"`` or ``"random"``.

    ``values`` holds a list's values; ``arguments`` a grid's ``(start, stop, count, scale)``
    or a random axis's two parameters (``distribution`` names its law). A grid's values are
    computed on demand (:meth:`product_values`), so a huge count costs nothing until used.
    """

    key: str
    kind: str
    values: tuple = ()
    distribution: str | None = None
    arguments: tuple = ()

    @property
    def length(self) -> int | None:
        """Number of values of a grid or list axis (``None`` for a random axis)."""
        if self.kind == "grid":
            return self.arguments[2]
        return len(self.values) if self.kind == "list" else None

    def product_values(self):
        """The values of a grid (float64 array, shape ``(count,)``) or list axis (tuple)."""
        if self.kind == "grid":
            return _grid_values(*self.arguments)
        return self.values

    def to_dict(self) -> dict:
        if self.kind == "random":
            return {"random": self.distribution, **dict(zip(DISTRIBUTIONS[self.distribution], self.arguments))}
        if self.kind == "grid":
            start, stop, count, scale = self.arguments
            return {"grid": [_plain(start), _plain(stop), count], "scale": scale}
        return {"list": [_plain(v) for v in self.values]}


@functools.lru_cache(maxsize=64)
def _grid_values(start, stop, count, scale):
    values = np.geomspace(start, stop, count) if scale == "log" else np.linspace(start, stop, count)
    values.setflags(write=False)
    return values


def _plain(value):
    if isinstance(value, (list, tuple)):
        return [_plain(v) for v in value]
    if isinstance(value, (np.integer, int)) and not isinstance(value, bool):
        return int(value)
    if isinstance(value, (np.floating, float)):
        return float(value)
    return value


@dataclass(frozen=True)
class SweepSpec:
    """A parsed sweep file (see the module docstring)."""

    name: str
    base: str
    axes: tuple
    controllers: tuple | None = None
    chunk_size: int = DEFAULT_CHUNK_SIZE
    samples: int = 1
    seed: int = 0
    timeseries: bool = False
    fixed: dict = field(default_factory=dict)
    source: str = "<sweep>"

    @property
    def point_count(self) -> int:
        """Number of points: the product of the grid and list axes' lengths times ``samples`` (nothing expanded)."""
        return math.prod(axis.length for axis in self.axes if axis.kind != "random") * self.samples

    def lazy_points(self) -> Points:
        """The points as a lazy sequence: ``len`` is :attr:`point_count`, item ``i`` is built when asked for."""
        return Points(self)

    def points(self) -> list[dict]:
        """Every point as ``{key path: value}``, grid/list product first, then the random draws.

        This expands all :attr:`point_count` points; :meth:`lazy_points` builds them one at a time.
        """
        return list(self.lazy_points())

    def to_dict(self) -> dict:
        return {"sweep": {"name": self.name, "base": self.base, "controllers": list(self.controllers or []),
                          "chunk_size": self.chunk_size, "samples": self.samples, "seed": self.seed,
                          "timeseries": self.timeseries, "set": dict(self.fixed)},
                "axes": {axis.key: axis.to_dict() for axis in self.axes}}


class Points(Sequence):
    """The points of a sweep, built on demand (a :class:`collections.abc.Sequence` of dicts).

    Point ``i`` is product point ``i // samples`` (the grid and list axes as
    :func:`itertools.product` orders them: the last axis varies fastest) with the ``i``-th draw
    of every random axis. The draws, one array of :attr:`SweepSpec.point_count` numbers per
    random axis, are made on first use and shared by every ``Points`` of the same axes in a
    process; nothing else is stored, so a plan pickles small.

    Examples
    --------
    >>> spec = parse_sweep({"sweep": {"base": "thesis-case3"},
    ...                     "axes": {"a": [1, 2, 3], "b": {"grid": [0.0, 1.0, 2]}}})
    >>> points = spec.lazy_points()
    >>> len(points), points[4]
    (6, {'a': 3, 'b': 0.0})
    """

    def __init__(self, spec: SweepSpec):
        self.spec = spec
        self._product_axes = tuple(axis for axis in spec.axes if axis.kind != "random")
        self._random_axes = tuple(axis for axis in spec.axes if axis.kind == "random")
        self._count = spec.point_count

    def __len__(self) -> int:
        return self._count

    def __getitem__(self, index):
        if isinstance(index, slice):
            return [self[i] for i in range(*index.indices(self._count))]
        if index < 0:
            index += self._count
        if not 0 <= index < self._count:
            raise IndexError(f"point {index} of a sweep of {self._count} points")
        remainder = index // self.spec.samples
        positions = []
        for axis in reversed(self._product_axes):
            remainder, position = divmod(remainder, axis.length)
            positions.append(position)
        point = {axis.key: _plain(axis.product_values()[position])
                 for axis, position in zip(self._product_axes, reversed(positions))}
        if self._random_axes:
            draws = _random_draws(self.spec.seed, self._count, self._random_axes)
            point.update({axis.key: _plain(values[index]) for axis, values in zip(self._random_axes, draws)})
        return point


@functools.lru_cache(maxsize=4)
def _random_draws(seed: int, count: int, axes: tuple) -> tuple:
    """One array of ``count`` draws per random axis, drawn axis by axis from ``default_rng(seed)``."""
    rng = np.random.default_rng(seed)
    return tuple(_draw(rng, axis, count) for axis in axes)


def _draw(rng, axis, count):
    a, b = axis.arguments
    if axis.distribution == "uniform":
        return rng.uniform(a, b, count)
    if axis.distribution == "loguniform":
        return np.exp(rng.uniform(np.log(a), np.log(b), count))
    if axis.distribution == "normal":
        return rng.normal(a, b, count)
    return rng.integers(int(a), int(b), count)


def _number(value, where):
    """``value`` if it is a finite number a float64 holds (the axes' values are computed in float64)."""
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise ConfigError(f"{where}: expected a number, got {value!r}")
    try:
        finite = math.isfinite(float(value))
    except OverflowError:
        finite = False
    if not finite:
        raise ConfigError(f"{where}: expected a finite number, got {value!r}")
    return value


def _axis(key, spec, where) -> Axis:
    if isinstance(spec, list):
        spec = {"list": spec}
    if not isinstance(spec, dict):
        raise ConfigError(f"{where}: expected {{ grid = [start, stop, count] }}, {{ list = [...] }} or "
                          f"{{ random = \"uniform\", low = ..., high = ... }}, got {spec!r}")
    kinds = [kind for kind in ("grid", "list", "random") if kind in spec]
    if len(kinds) != 1:
        raise ConfigError(f"{where}: give exactly one of grid, list or random, got {sorted(spec)}")
    kind = kinds[0]
    if kind == "grid":
        unknown = sorted(set(spec) - {"grid", "scale"})
        grid = spec["grid"]
        if unknown or not isinstance(grid, list) or len(grid) != 3:
            raise ConfigError(f"{where}: a grid is {{ grid = [start, stop, count], scale = \"linear\"|\"log\" }}, "
                              f"got {spec!r}")
        start, stop = (_number(v, where) for v in grid[:2])
        count = grid[2]
        if isinstance(count, bool) or not isinstance(count, int) or count < 1:
            raise ConfigError(f"{where}: the grid's count must be a positive integer, got {count!r}")
        scale = spec.get("scale", "linear")
        if scale not in ("linear", "log"):
            raise ConfigError(f"{where}: scale must be \"linear\" or \"log\", got {scale!r}")
        if scale == "log" and not (start > 0 and stop > 0):
            raise ConfigError(f"{where}: a log grid needs positive start and stop, got {start!r}, {stop!r}")
        return Axis(key, "grid", arguments=(start, stop, count, scale))
    if kind == "list":
        if set(spec) != {"list"} or not isinstance(spec["list"], list) or not spec["list"]:
            raise ConfigError(f"{where}: a list axis is {{ list = [value, ...] }} with at least one value, got {spec!r}")
        return Axis(key, "list", tuple(spec["list"]))
    distribution = spec["random"]
    if not isinstance(distribution, str) or distribution not in DISTRIBUTIONS:
        raise ConfigError(f"{where}: random must be one of {sorted(DISTRIBUTIONS)}, got {distribution!r}")
    names = DISTRIBUTIONS[distribution]
    unknown = sorted(set(spec) - {"random", *names})
    missing = [name for name in names if name not in spec]
    if unknown or missing:
        raise ConfigError(f"{where}: a {distribution} axis takes {names}; missing {missing}, unknown {unknown}")
    a, b = (_number(spec[name], f"{where}.{name}") for name in names)
    if distribution == "integers" and not all(isinstance(v, int) and -2**63 <= v <= 2**63 for v in (a, b)):
        raise ConfigError(f"{where}: an integers axis needs integer low and high in [-2**63, 2**63], "
                          f"got low = {a!r}, high = {b!r}")
    if distribution in ("uniform", "loguniform", "integers") and not a < b:
        raise ConfigError(f"{where}: needs low < high, got low = {a!r}, high = {b!r}")
    if distribution == "uniform" and not math.isfinite(float(b) - float(a)):
        raise ConfigError(f"{where}: high - low must be a finite float64, got low = {a!r}, high = {b!r}")
    if distribution == "loguniform" and a <= 0:
        raise ConfigError(f"{where}: loguniform needs low > 0, got {a!r}")
    if distribution == "normal" and b < 0:
        raise ConfigError(f"{where}: std must be >= 0, got {b!r}")
    return Axis(key, "random", distribution=distribution, arguments=(a, b))


def parse_sweep(data: dict, source: str = "<sweep>", base_dir: Path | None = None) -> SweepSpec:
    """Validate parsed sweep-file data (see the module docstring)."""
    head = data.get("sweep")
    if not isinstance(head, dict):
        raise ConfigError(f"{source}: a sweep file needs a [sweep] table with at least base = \"<scenario>\"")
    unknown = sorted(set(data) - {"sweep", "axes"})
    if unknown:
        raise ConfigError(f"{source}: unknown top-level table(s) {unknown}; a sweep file has [sweep] and [axes]")
    unknown = sorted(set(head) - set(SWEEP_KEYS))
    if unknown:
        raise ConfigError(f"{source}: sweep: unknown key(s) {unknown}; known keys are {SWEEP_KEYS}")
    base = head.get("base")
    if not isinstance(base, str) or not base:
        raise ConfigError(f"{source}: sweep.base: expected a built-in scenario name {builtin_names()} or a scenario "
                          f"file path, got {base!r}")
    if base not in builtin_names():
        candidate = (base_dir or Path.cwd()) / base
        if not candidate.is_file():
            raise ConfigError(f"{source}: sweep.base: {base!r} is neither a built-in scenario {builtin_names()} "
                              f"nor a file (looked for {candidate})")
        base = str(candidate.resolve())
    controllers = head.get("controllers")
    if controllers is not None and (not isinstance(controllers, list) or not controllers
                                    or not all(isinstance(c, str) for c in controllers)):
        raise ConfigError(f"{source}: sweep.controllers: expected a non-empty array of controller names, "
                          f"got {controllers!r}")
    integers = {}
    for key, default, low in (("chunk_size", DEFAULT_CHUNK_SIZE, 1), ("samples", 1, 1), ("seed", 0, 0)):
        value = head.get(key, default)
        if isinstance(value, bool) or not isinstance(value, int) or value < low:
            raise ConfigError(f"{source}: sweep.{key}: expected an integer >= {low}, got {value!r}")
        integers[key] = value
    timeseries = head.get("timeseries", False)
    if not isinstance(timeseries, bool):
        raise ConfigError(f"{source}: sweep.timeseries: expected true or false, got {timeseries!r}")
    fixed = head.get("set", {})
    if not isinstance(fixed, dict):
        raise ConfigError(f"{source}: sweep.set: expected a table of key path = value, got {fixed!r}")
    axes_data = data.get("axes", {})
    if not isinstance(axes_data, dict):
        raise ConfigError(f"{source}: axes: expected a table of key path = values, got {axes_data!r}")
    axes = tuple(_axis(key, spec, f"{source}: axes.{key!r}") for key, spec in axes_data.items())
    overlap = sorted(set(fixed) & {axis.key for axis in axes})
    if overlap:
        raise ConfigError(f"{source}: {overlap} appear both in sweep.set and in axes; keep each key in one place")
    if integers["samples"] > 1 and not any(axis.kind == "random" for axis in axes):
        raise ConfigError(f"{source}: sweep.samples = {integers['samples']} repeats identical runs: there is no "
                          f"random axis; remove samples or add one")
    if not axes:
        raise ConfigError(f"{source}: the sweep has no axes: add an [axes] table with at least one "
                          f"\"key.path\" = {{ grid = [start, stop, count] }} (or list, random), or run the base "
                          f"scenario alone with `robotadapt run {head['base']}`")
    name = head.get("name", Path(source).stem if source != "<sweep>" else "sweep")
    if not isinstance(name, str) or not name:
        raise ConfigError(f"{source}: sweep.name: expected a non-empty string, got {name!r}")
    return SweepSpec(name=name, base=base, axes=axes, controllers=None if controllers is None else tuple(controllers),
                     timeseries=timeseries, fixed=dict(fixed), source=source, **integers)


def load_sweep(path) -> SweepSpec:
    """Read and validate a sweep file.

    Raises
    ------
    ConfigError
        Naming the file, the key and what is expected; also for a file that is missing, not a
        regular file, not UTF-8 or not TOML (:func:`robotadapt.config.loading.read_toml`).

    Examples
    --------
    >>> import pathlib, tempfile
    >>> path = pathlib.Path(tempfile.mkdtemp()) / "payload.toml"
    >>> _ = path.write_text('[sweep]\\nbase = "thesis-case3"\\n[axes]\\n"events[0].mass" = { grid = [10.0, 225.0, 3] }\\n')
    >>> [point["events[0].mass"] for point in load_sweep(path).points()]
    [10.0, 117.5, 225.0]
    """
    path = Path(path)
    data = read_toml(path, str(path), what="sweep file")
    return parse_sweep(data, str(path), base_dir=path.parent)
