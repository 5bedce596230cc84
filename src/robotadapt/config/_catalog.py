"""The built-in scenarios and suites as a catalogue: names and descriptions, read without validation.

``robotadapt list`` needs only each built-in file's ``[scenario]`` (or ``[suite]``) name and
description, so this module reads them with :mod:`tomllib` and imports nothing but the
standard library and :mod:`robotadapt.errors`: listing the built-ins does not import JAX or
the schema. :func:`robotadapt.config.load` is what reads, inherits and validates a scenario.
"""

from __future__ import annotations

import tomllib
from dataclasses import dataclass
from pathlib import Path

from ..errors import ConfigError

BUILTIN_DIR = Path(__file__).parent / "builtin"
"""Directory of the built-in scenario files (package data)."""


@dataclass(frozen=True)
class BuiltinEntry:
    """One built-in file: its name, what it is and its description.

    Attributes
    ----------
    name : str
        The built-in name (the file's stem), as ``robotadapt run NAME`` accepts it.
    kind : str
        ``"scenario"`` or ``"suite"``.
    description : str
        The ``description`` of its ``[scenario]`` / ``[suite]`` table, inherited through
        ``scenario.base`` when the file has none (as :func:`robotadapt.config.load` does);
        ``""`` when neither gives one.
    members : tuple of str
        A suite's member scenario names (``suite.scenarios``); empty for a scenario.
    """

    name: str
    kind: str
    description: str
    members: tuple[str, ...] = ()


def builtin_names() -> tuple[str, ...]:
    """Names of the built-in scenarios and suites, sorted.

    Examples
    --------
    >>> "thesis-case3" in builtin_names()
    True
    """
    return tuple(sorted(path.stem for path in BUILTIN_DIR.glob("*.toml")))


def _read(name: str) -> dict:
    path = BUILTIN_DIR / f"{name}.toml"
    try:
        with path.open("rb") as stream:
            return tomllib.load(stream)
    except (OSError, UnicodeDecodeError, tomllib.TOMLDecodeError) as error:
        raise ConfigError(f"built-in scenario {name!r} ({path}) cannot be read: {error}; the installation of "
                          f"robotadapt is damaged, reinstall it") from None


def builtin_entry(name: str) -> BuiltinEntry:
    """The catalogue entry of the built-in ``name`` (one of :func:`builtin_names`).

    Raises
    ------
    ConfigError
        If ``name`` is not a built-in (the message lists them), or its file cannot be read.

    Examples
    --------
    >>> entry = builtin_entry("thesis")
    >>> entry.kind, "thesis-case3" in entry.members
    ('suite', True)
    >>> builtin_entry("thesis-case2-balanced").description.startswith("Thesis case 2 on the balanced plant")
    True
    """
    names = builtin_names()
    if name not in names:
        raise ConfigError(f"unknown built-in scenario {name!r}; the built-ins are {', '.join(names)}")
    data = _read(name)
    if isinstance(data.get("suite"), dict):
        head = data["suite"]
        members = head.get("scenarios", [])
        return BuiltinEntry(name, "suite", str(head.get("description", "")),
                            tuple(str(member) for member in members) if isinstance(members, list) else ())
    seen = [name]
    head = data.get("scenario") if isinstance(data.get("scenario"), dict) else {}
    while "description" not in head and head.get("base") in names and head["base"] not in seen:
        seen.append(head["base"])
        base = _read(head["base"]).get("scenario")
        head = base if isinstance(base, dict) else {}
    return BuiltinEntry(name, "scenario", str(head.get("description", "")))


def builtin_catalog() -> tuple[BuiltinEntry, ...]:
    """Every built-in's :class:`BuiltinEntry`, in the order of :func:`builtin_names`."""
    return tuple(builtin_entry(name) for name in builtin_names())
