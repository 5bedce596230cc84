"""Reading scenario files: built-in names or paths, ``base`` inheritance, overrides, suites."""

from __future__ import annotations

import copy
import re
import tomllib
from collections.abc import Mapping
from pathlib import Path

from ..errors import ConfigError
from ._reader import Reader
from ._toml import dumps
from .schema import Scenario, Suite, parse_scenario

BUILTIN_DIR = Path(__file__).parent / "builtin"
"""Directory of the built-in scenario files (package data)."""


def builtin_names() -> tuple[str, ...]:
    """Names of the built-in scenarios and suites, sorted.

    Examples
    --------
    >>> "thesis-case3" in builtin_names()
    True
    """
    return tuple(sorted(path.stem for path in BUILTIN_DIR.glob("*.toml")))


def _read(path: Path, label: str) -> dict:
    try:
        text = path.read_text(encoding="utf-8")
    except OSError as error:
        raise ConfigError(f"{label}: cannot read the scenario file: {error.strerror or error}") from None
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as error:
        raise ConfigError(f"{label}: not valid TOML: {error}") from None


def locate(source) -> tuple[Path, str]:
    """The file of ``source`` (an existing path, or a built-in name) and its label for messages.

    Raises
    ------
    ConfigError
        If ``source`` is neither an existing file nor a built-in name.
    """
    path = Path(source)
    if path.is_file():
        return path, str(path)
    name = str(source)
    if name in builtin_names():
        return BUILTIN_DIR / f"{name}.toml", f"built-in scenario {name!r}"
    if path.suffix == ".toml" or "/" in name or "\\" in name:
        raise ConfigError(f"{name}: no such scenario file")
    raise ConfigError(f"unknown scenario {name!r}: neither a file nor a built-in; the built-ins are "
                      f"{', '.join(builtin_names())} (see `robotadapt list`)")


def merge(base: Mapping, override: Mapping) -> dict:
    """Deep merge: tables are merged key by key, every other value (arrays included) is replaced.

    Examples
    --------
    >>> merge({"plant": {"R": 1.5, "Z": 1.372}, "events": [1]}, {"plant": {"R": 1.4}, "events": []})
    {'plant': {'R': 1.4, 'Z': 1.372}, 'events': []}
    """
    result = copy.deepcopy(dict(base))
    for key, value in override.items():
        if isinstance(value, Mapping) and isinstance(result.get(key), Mapping):
            result[key] = merge(result[key], value)
        else:
            result[key] = copy.deepcopy(value)
    return result


def _expand(path: Path, label: str, chain: tuple[Path, ...] = ()) -> dict:
    """The file's data with its ``scenario.base`` (a built-in name or a path relative to it) merged under it."""
    resolved = path.resolve()
    if resolved in chain:
        raise ConfigError(f"{label}: scenario.base forms a cycle through {', '.join(str(p) for p in chain)}")
    data = _read(path, label)
    head = data.get("scenario")
    base = head.get("base") if isinstance(head, Mapping) else None
    if base is not None:
        if not isinstance(base, str):
            raise ConfigError(f"{label}: scenario.base: expected a built-in scenario name or a file path, "
                              f"got {base!r}")
        candidate = path.parent / base
        base_path, base_label = (candidate, str(candidate)) if candidate.is_file() else locate(base)
        data = merge(_expand(base_path, base_label, chain + (resolved,)), data)
        data["scenario"].pop("base", None)
    return _file_overrides(data, label)


def _file_overrides(data: dict, label: str) -> dict:
    """Apply a file's ``[overrides]`` table (``"key.path" = value``, after ``base`` inheritance)."""
    overrides = data.pop("overrides", None)
    if overrides is None:
        return data
    if not isinstance(overrides, Mapping):
        raise ConfigError(f"{label}: overrides: expected a table of \"key.path\" = value entries, got {overrides!r}")
    try:
        return apply_overrides(data, overrides)
    except ConfigError as error:
        raise ConfigError(f"{label}: overrides: {error}") from None


_PATH_ITEM = re.compile(r"([A-Za-z0-9_-]+)((?:\[\d+\])*)")


def _split(path: str) -> list:
    steps = []
    for part in path.split("."):
        match = _PATH_ITEM.fullmatch(part)
        if not match:
            raise ConfigError(f"override {path!r}: expected a key path like simulation.duration or "
                              f"controllers[1].adaptation.gamma")
        steps.append(match.group(1))
        steps += [int(index) for index in re.findall(r"\[(\d+)\]", match.group(2))]
    return steps


def apply_overrides(data: Mapping, overrides: Mapping[str, object] | None) -> dict:
    """``data`` with each ``{"key.path": value}`` set (missing tables are created).

    Examples
    --------
    >>> apply_overrides({"events": [{"time": 2.0}]}, {"simulation.duration": 1.0, "events[0].time": 0.5})
    {'events': [{'time': 0.5}], 'simulation': {'duration': 1.0}}
    """
    result = copy.deepcopy(dict(data))
    for path, value in (overrides or {}).items():
        steps = _split(path)
        node = result
        for position, step in enumerate(steps[:-1]):
            following = steps[position + 1]
            if isinstance(step, int):
                if not isinstance(node, list) or step >= len(node):
                    raise ConfigError(f"override {path!r}: there is no item {step} to set "
                                      f"({len(node) if isinstance(node, list) else 0} present)")
                node = node[step]
            else:
                if not isinstance(node, dict):
                    raise ConfigError(f"override {path!r}: {step!r} is not inside a table")
                if step not in node:
                    if isinstance(following, int):
                        raise ConfigError(f"override {path!r}: there is no array {step!r} to index")
                    node[step] = {}
                node = node[step]
        last = steps[-1]
        if isinstance(last, int):
            if not isinstance(node, list) or last >= len(node):
                raise ConfigError(f"override {path!r}: there is no item {last} to set")
        elif not isinstance(node, dict):
            raise ConfigError(f"override {path!r}: {last!r} is not inside a table")
        node[last] = copy.deepcopy(value)
    return result


def parse_override(text: str) -> tuple[str, object]:
    """``"key.path=value"`` (the value in TOML syntax; a bare word is taken as a string) as a pair.

    Examples
    --------
    >>> parse_override("controllers[2].adaptation.gamma=[1e4, 1e4, 3e4, 3e4]")
    ('controllers[2].adaptation.gamma', [10000.0, 10000.0, 30000.0, 30000.0])
    >>> parse_override("plant.gravity=balanced")
    ('plant.gravity', 'balanced')
    """
    if "=" not in text:
        raise ConfigError(f"override {text!r}: expected KEY=VALUE, e.g. simulation.duration=2.0")
    key, value = (part.strip() for part in text.split("=", 1))
    _split(key)
    try:
        parsed = tomllib.loads(f"value = {value}")["value"]
    except tomllib.TOMLDecodeError:
        if re.fullmatch(r"[A-Za-z0-9_.+-]+", value):
            parsed = value
        else:
            raise ConfigError(f"override {text!r}: {value!r} is not a TOML value (quote strings, e.g. \"text\")") from None
    return key, parsed


def parse(data: Mapping, source: str = "<data>", overrides: Mapping[str, object] | None = None,
          base_dir: Path | None = None) -> Scenario | Suite:
    """Validate parsed data (a scenario, or a suite with a ``[suite]`` table) after applying ``overrides``.

    In a suite the overrides apply to every member scenario.
    """
    if not isinstance(data, Mapping):
        raise ConfigError(f"{source}: expected a table at the top level")
    if "suite" not in data:
        return parse_scenario(apply_overrides(data, overrides), source)
    root = Reader(data, "", source)
    head = root.table("suite", required=True)
    name = head.string("name")
    description = head.string("description", default="")
    members = head.raw("scenarios")
    if not isinstance(members, list) or not members or not all(isinstance(m, str) for m in members):
        raise head.error("scenarios", "a non-empty array of built-in scenario names or file paths", members)
    head.finish()
    root.finish()
    scenarios = []
    for index, member in enumerate(members):
        candidate = (base_dir or Path.cwd()) / member
        path, label = (candidate, str(candidate)) if candidate.is_file() else locate(member)
        data = _expand(path, label)
        if "suite" in data:
            raise ConfigError(f"{source}: suite.scenarios[{index}]: {member!r} is a suite; suites cannot be nested")
        scenarios.append(parse_scenario(apply_overrides(data, overrides), label))
    names = [scenario.name for scenario in scenarios]
    duplicates = sorted({n for n in names if names.count(n) > 1})
    if duplicates:
        raise ConfigError(f"{source}: suite.scenarios: scenario names must be unique, {duplicates} repeat")
    return Suite(name=name, description=description, scenarios=tuple(scenarios), source=source)


def load(source, overrides: Mapping[str, object] | None = None) -> Scenario | Suite:
    """Load and validate a scenario or suite: a built-in name (``robotadapt list``) or a TOML file path.

    Parameters
    ----------
    source : str or path-like
    overrides : mapping of str to value, optional
        ``{"simulation.duration": 1.0, "controllers[1].adaptation.gamma": [...]}``, applied
        after ``base`` inheritance and before validation.

    Raises
    ------
    ConfigError
        Naming the file, the key path and what is expected.

    Examples
    --------
    >>> scenario = load("thesis-case3", {"simulation.duration": 3.0})
    >>> [c.name for c in scenario.controllers]
    ['computed_torque', 'computed_torque_augmented', 'adaptive', 'adaptive_augmented']
    """
    path, label = locate(source)
    return parse(_expand(path, label), label, overrides, base_dir=path.parent)


def loads(text: str, source: str = "<string>", overrides: Mapping[str, object] | None = None) -> Scenario | Suite:
    """:func:`load` from TOML text (``base`` names resolve to built-ins)."""
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as error:
        raise ConfigError(f"{source}: not valid TOML: {error}") from None
    head = data.get("scenario")
    if isinstance(head, Mapping) and isinstance(head.get("base"), str):
        path, label = locate(head["base"])
        data = merge(_expand(path, label), data)
        data["scenario"].pop("base", None)
    return parse(_file_overrides(data, source), source, overrides)


def to_toml(config: Scenario | Suite) -> str:
    """The resolved scenario (or each scenario of a suite) as TOML text that :func:`loads` reads back."""
    if isinstance(config, Suite):
        return "\n".join(dumps(s.to_dict(), header=f"suite {config.name}: scenario {s.name}")
                         for s in config.scenarios)
    return dumps(config.to_dict(), header=f"resolved scenario {config.name} (robotadapt show)")
