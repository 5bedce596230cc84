"""Typed reading of parsed TOML tables, with errors that name the file, the key path and what is expected."""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence

from ..errors import ConfigError

_MISSING = object()


def _is_number(value) -> bool:
    return isinstance(value, (int, float)) and not isinstance(value, bool)


PORTABLE_NAME = "letters A-Z a-z, digits, '.', '_' and '-' (not first: '.' or '-')"
"""The characters of a portable file name (POSIX's portable file name character set)."""
MAX_NAME_LENGTH = 100
"""Longest name accepted for a name that becomes a file name (characters)."""


def name_problem(name: str) -> str | None:
    """Why ``name`` cannot name a file portably, or ``None`` when it can.

    Portable names use only ASCII letters, digits, ``.``, ``_`` and ``-``, do not start with
    ``.`` (a hidden file) or ``-`` (read as an option) and have at most
    :data:`MAX_NAME_LENGTH` characters.

    Examples
    --------
    >>> name_problem("case-3_b.v2") is None
    True
    >>> name_problem("a:b*?")
    "character ':' (position 1) is not portable in file names"
    """
    if not name:
        return "it is empty"
    for position, character in enumerate(name):
        if not (character.isascii() and (character.isalnum() or character in "._-")):
            return f"character {character!r} (position {position}) is not portable in file names"
    if name[0] in ".-":
        return f"it starts with {name[0]!r} ({'a hidden file' if name[0] == '.' else 'read as an option'})"
    if len(name) > MAX_NAME_LENGTH:
        return f"it has {len(name)} characters, more than {MAX_NAME_LENGTH}"
    return None


def describe(value) -> str:
    """A short description of a parsed TOML value for messages."""
    if isinstance(value, Mapping):
        return f"a table with keys {sorted(value)}"
    if isinstance(value, list):
        return f"an array {value!r}" if len(repr(value)) < 80 else f"an array of {len(value)} items"
    return f"{type(value).__name__} {value!r}"


class Reader:
    """One TOML table being read: every key must be taken, unknown keys are errors.

    Parameters
    ----------
    data : mapping
        The parsed table.
    path : str
        Its key path in the file, e.g. ``"controllers[1].adaptation"`` (``""`` for the root).
    source : str
        The file (or built-in scenario) it came from, for messages.
    """

    def __init__(self, data, path: str, source: str):
        if not isinstance(data, Mapping):
            where = path or "the file"
            raise ConfigError(f"{source}: {where}: expected a table, got {describe(data)}")
        self.data = dict(data)
        self.path = path
        self.source = source
        self._taken: set[str] = set()

    def key_path(self, key: str) -> str:
        return f"{self.path}.{key}" if self.path else key

    def error(self, key: str | None, expected: str, value=_MISSING) -> ConfigError:
        """A :class:`ConfigError` for ``key`` of this table: what is expected and what was found."""
        where = self.key_path(key) if key is not None else (self.path or "the file")
        found = "" if value is _MISSING else f", got {describe(value)}"
        return ConfigError(f"{self.source}: {where}: expected {expected}{found}")

    def has(self, key: str) -> bool:
        return key in self.data

    def raw(self, key: str, default=_MISSING):
        """The value of ``key`` as parsed (marked as read); ``default`` if absent, else an error."""
        self._taken.add(key)
        if key in self.data:
            return self.data[key]
        if default is _MISSING:
            raise ConfigError(f"{self.source}: {self.key_path(key)}: missing required key")
        return default

    def string(self, key: str, choices: Sequence[str] | None = None, default=_MISSING):
        value = self.raw(key, default)
        if value is default and default is not _MISSING:
            return value
        if not isinstance(value, str):
            raise self.error(key, "a string" + (f", one of {list(choices)}" if choices else ""), value)
        if choices is not None and value not in choices:
            raise self.error(key, f"one of {list(choices)}", value)
        return value

    def boolean(self, key: str, default=_MISSING):
        value = self.raw(key, default)
        if not isinstance(value, bool):
            raise self.error(key, "true or false", value)
        return value

    def integer(self, key: str, default=_MISSING, minimum: int | None = None, maximum: int | None = None,
                hint: str = ""):
        """An integer in ``[minimum, maximum]`` (either bound optional); ``hint`` is added to range errors."""
        value = self.raw(key, default)
        if isinstance(value, bool) or not isinstance(value, int):
            raise self.error(key, "an integer", value)
        if (minimum is not None and value < minimum) or (maximum is not None and value > maximum):
            if maximum is None:
                expected = f"an integer >= {minimum}"
            elif minimum is None:
                expected = f"an integer <= {maximum}"
            else:
                expected = f"an integer in [{minimum}, {maximum}]"
            raise self.error(key, expected + hint, value)
        return value

    def name(self, key: str, what: str = "a name"):
        """A string that names files: :func:`name_problem` must find nothing wrong with it."""
        value = self.string(key)
        problem = name_problem(value)
        if problem is not None:
            raise ConfigError(f"{self.source}: {self.key_path(key)}: expected {what} of {PORTABLE_NAME} "
                              f"(it names output files), got {value!r}: {problem}")
        return value

    def number(self, key: str, default=_MISSING, *, positive=False, nonnegative=False, finite=True, unit=""):
        value = self.raw(key, default)
        if value is None and default is None:
            return None
        return self.check_number(key, value, positive=positive, nonnegative=nonnegative, finite=finite, unit=unit)

    def check_number(self, key, value, *, positive=False, nonnegative=False, finite=True, unit=""):
        suffix = f" ({unit})" if unit else ""
        if positive:
            expected = f"a finite number > 0{suffix}"
        elif nonnegative:
            expected = f"a finite number >= 0{suffix}"
        else:
            expected = f"a {'finite ' if finite else ''}number{suffix}"
        if not _is_number(value):
            raise self.error(key, expected, value)
        value = float(value)
        if math.isnan(value) or (finite and math.isinf(value)):
            raise self.error(key, expected, value)
        if (positive and not value > 0) or (nonnegative and not value >= 0):
            raise self.error(key, expected, value)
        return value

    def numbers(self, key: str, length: int | None = None, default=_MISSING, *, scalar_ok=True, positive=False,
                nonnegative=False, finite=True, unit="", names: Sequence[str] | None = None):
        """A number per entry: a scalar (repeated to ``length``), an array, or (with ``names``) a table by name.

        Returns a tuple of floats, or ``default`` when the key is absent.
        """
        value = self.raw(key, default)
        if value is default and default is not _MISSING:
            return value
        what = f"{length} numbers" if length is not None else "an array of numbers"
        forms = [what] + (["a number"] if scalar_ok else []) + ([f"a table keyed by {list(names)}"] if names else [])
        expected = " or ".join(forms) + (f" ({unit})" if unit else "")
        if isinstance(value, Mapping) and names is not None:
            unknown = sorted(set(value) - set(names))
            if unknown:
                raise ConfigError(f"{self.source}: {self.key_path(key)}: unknown name(s) {unknown}; "
                                  f"expected names from {list(names)}")
            missing = [name for name in names if name not in value]
            if missing:
                raise ConfigError(f"{self.source}: {self.key_path(key)}: missing entries for {missing}; "
                                  f"give one value per parameter {list(names)}")
            items = [(f"{key}.{name}", value[name]) for name in names]
        elif isinstance(value, list):
            if length is not None and len(value) != length:
                raise self.error(key, expected, value)
            items = [(f"{key}[{index}]", item) for index, item in enumerate(value)]
        elif scalar_ok and _is_number(value) and length is not None:
            items = [(key, value)] * length
        else:
            raise self.error(key, expected, value)
        return tuple(self.check_number(item_key, item, positive=positive, nonnegative=nonnegative, finite=finite,
                                       unit=unit) for item_key, item in items)

    def table(self, key: str, required: bool = False) -> Reader | None:
        """The sub-table ``key`` as a :class:`Reader`, or ``None`` when absent and not required."""
        value = self.raw(key, _MISSING if required else None)
        if value is None:
            return None
        if not isinstance(value, Mapping):
            raise self.error(key, "a table", value)
        return Reader(value, self.key_path(key), self.source)

    def tables(self, key: str) -> list[Reader]:
        """The array of tables ``key`` (``[[key]]``) as readers; empty when absent."""
        value = self.raw(key, [])
        if not isinstance(value, list) or not all(isinstance(item, Mapping) for item in value):
            raise self.error(key, f"an array of tables ([[{self.key_path(key)}]])", value)
        return [Reader(item, f"{self.key_path(key)}[{index}]", self.source) for index, item in enumerate(value)]

    def finish(self) -> None:
        """Raise for any key that was not read: unknown keys are errors."""
        unknown = sorted(set(self.data) - self._taken)
        if unknown:
            where = ", ".join(self.key_path(key) for key in unknown)
            known = sorted(self._taken)
            raise ConfigError(f"{self.source}: unknown key(s) {where}; the keys of "
                              f"{'[' + self.path + ']' if self.path else 'the top level'} are {known}")
