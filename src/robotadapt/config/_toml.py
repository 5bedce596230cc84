"""A small TOML writer for plain data (the standard library only reads TOML).

It writes what :meth:`robotadapt.config.Scenario.to_dict` produces: nested tables, arrays of
tables, strings, booleans, integers, floats (``inf``/``nan`` included) and arrays of them.
``tomllib.loads(dumps(data)) == data`` for such data (tested).
"""

from __future__ import annotations

import json
import math
import re
from collections.abc import Mapping

from ..errors import ConfigError

_BARE_KEY = re.compile(r"^[A-Za-z0-9_-]+$")


def _key(key: str) -> str:
    return key if _BARE_KEY.match(key) else json.dumps(key, ensure_ascii=False)


def _value(value, where: str) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, int):
        return str(value)
    if isinstance(value, float):
        if math.isnan(value):
            return "nan"
        if math.isinf(value):
            return "inf" if value > 0 else "-inf"
        text = repr(value)
        return text if any(c in text for c in ".en") else text + ".0"
    if isinstance(value, str):
        return json.dumps(value, ensure_ascii=False)
    if isinstance(value, (list, tuple)):
        return "[" + ", ".join(_value(item, where) for item in value) + "]"
    if isinstance(value, Mapping):
        return "{" + ", ".join(f"{_key(str(k))} = {_value(v, where)}" for k, v in value.items()) + "}"
    raise ConfigError(f"cannot write {type(value).__name__} {value!r} at {where} as TOML")


def _is_table_array(value) -> bool:
    return isinstance(value, (list, tuple)) and bool(value) and all(isinstance(item, Mapping) for item in value)


def _emit(table: Mapping, path: list[str], lines: list[str]) -> None:
    plain = [(k, v) for k, v in table.items() if not isinstance(v, Mapping) and not _is_table_array(v)]
    for key, value in plain:
        if value is None:
            continue
        lines.append(f"{_key(key)} = {_value(value, '.'.join(path + [key]))}")
    for key, value in table.items():
        if isinstance(value, Mapping):
            lines.append("")
            lines.append("[" + ".".join(_key(p) for p in path + [key]) + "]")
            _emit(value, path + [key], lines)
        elif _is_table_array(value):
            for item in value:
                lines.append("")
                lines.append("[[" + ".".join(_key(p) for p in path + [key]) + "]]")
                _emit(item, path + [key], lines)


def dumps(data: Mapping, header: str = "") -> str:
    """``data`` (nested mappings of TOML-able values) as TOML text; ``None`` values are left out.

    Examples
    --------
    >>> print(dumps({"plant": {"R": 1.5, "parameters": {"m1": 89.3}}, "events": [{"time": 2.0}]}))
    [plant]
    R = 1.5
    <BLANKLINE>
    [plant.parameters]
    m1 = 89.3
    <BLANKLINE>
    [[events]]
    time = 2.0
    <BLANKLINE>
    """
    lines = [f"# {line}" if line else "#" for line in header.splitlines()]
    _emit(data, [], lines)
    while lines and lines[0] == "":
        lines.pop(0)
    return "\n".join(lines) + "\n"
