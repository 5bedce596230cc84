"""Fuzz tests of the scenario and sweep readers (issue 8): every input is a valid config or a ConfigError.

Random TOML documents (built from the schema's own key names, so they get past the first
checks), random mutations of the built-in scenarios (key deletions, type swaps, value
changes) and byte garbage (insertions, deletions, flips, truncations of the built-in files)
go through :func:`robotadapt.config.load` / :func:`~robotadapt.config.loads` and through the
sweep reader (:func:`robotadapt.config.loading.read_toml` + :func:`robotadapt.sweep.parse_sweep`,
and :func:`robotadapt.sweep.load_sweep` on text). The only outcomes allowed are a validated
:class:`~robotadapt.config.Scenario` / :class:`~robotadapt.config.Suite` (or sweep spec) and a
:class:`~robotadapt.errors.RobotadaptError` with a non-empty message; any other exception
fails the test. Nothing is simulated.

The fast suite runs a bounded budget (about a second a test); the ``slow`` group runs many
more examples.
"""

from __future__ import annotations

import copy
import math
import tempfile
import tomllib
from pathlib import Path

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from robotadapt import config
from robotadapt.config._toml import dumps
from robotadapt.config.loading import parse_toml_bytes, read_toml
from robotadapt.errors import RobotadaptError

FAST = settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.too_slow])
FAST_DOCUMENTS = settings(FAST, max_examples=60)  # random documents are the slowest to generate
SLOW = settings(max_examples=3000, deadline=None, suppress_health_check=[HealthCheck.too_slow])

BUILTIN_TEXT = {name: (config.BUILTIN_DIR / f"{name}.toml").read_bytes() for name in config.builtin_names()}
BUILTIN_DATA = {name: tomllib.loads(raw.decode("utf-8")) for name, raw in BUILTIN_TEXT.items()}

SWEEP_EXAMPLE = b'''[sweep]
name = "payload-gamma"
base = "thesis-case3"
controllers = ["adaptive"]
chunk_size = 64
samples = 2
seed = 0
timeseries = false

[sweep.set]
"simulation.duration" = 2.0

[axes]
"events[0].mass" = { grid = [10.0, 225.0, 5] }
"controllers[2].adaptation.gamma[2]" = { grid = [1e4, 1e6, 3], scale = "log" }
"controllers[2].adaptation.psi" = { list = [[6.8, 6.8], [4.0, 4.0]] }
"plant.parameters.m1" = { random = "uniform", low = 80.0, high = 100.0 }
"noise.seed" = { random = "integers", low = 0, high = 1000 }
'''
SWEEP_DATA = tomllib.loads(SWEEP_EXAMPLE.decode())


def _keys(value, found: set) -> set:
    if isinstance(value, dict):
        for key, item in value.items():
            found.add(key)
            _keys(item, found)
    elif isinstance(value, list):
        for item in value:
            _keys(item, found)
    return found


SCHEMA_KEYS = sorted(_keys([BUILTIN_DATA, SWEEP_DATA], set()) | {"noise", "seed", "q_std", "outputs", "analysis",
                                                                 "torque_limit", "suite", "scenarios", "comparison"})


def _string_values(value, found: set) -> set:
    if isinstance(value, dict):
        for item in value.values():
            _string_values(item, found)
    elif isinstance(value, list):
        for item in value:
            _string_values(item, found)
    elif isinstance(value, str) and len(value) < 40:
        found.add(value)
    return found


STRING_VALUES = sorted(_string_values([BUILTIN_DATA, SWEEP_DATA], set()) | set(config.builtin_names()))

keys = st.one_of(st.sampled_from(SCHEMA_KEYS), st.text(max_size=6))
scalars = st.one_of(
    st.booleans(),
    st.integers(min_value=-(2**70), max_value=2**70),
    st.sampled_from([0, 1, 2, 3, -1, 2**63 - 1, 2**63, 10**30]),
    st.floats(allow_nan=True, allow_infinity=True),
    st.sampled_from([0.0, -0.0, 1e-300, 1e300, 0.001, 10.0, 1e9, math.inf, -math.inf, math.nan]),
    st.sampled_from(STRING_VALUES),
    st.text(max_size=10),
)
values = st.recursive(scalars, lambda inner: st.one_of(st.lists(inner, max_size=3),
                                                       st.dictionaries(keys, inner, max_size=4)), max_leaves=10)
documents = st.dictionaries(keys, st.one_of(st.dictionaries(keys, values, max_size=6),
                                            st.lists(st.dictionaries(keys, values, max_size=4), max_size=2), values),
                            max_size=6)


def _expect_config_or_error(call):
    """``call()`` returns a value or raises a RobotadaptError with a message; anything else propagates."""
    try:
        return call()
    except RobotadaptError as error:
        assert str(error).strip(), f"{type(error).__name__} without a message"
        return error


def _paths(value, prefix=()):
    """Every (container, key) position of a nested dict/list document."""
    items = value.items() if isinstance(value, dict) else enumerate(value) if isinstance(value, list) else ()
    for key, item in items:
        yield value, key
        yield from _paths(item, prefix + (key,))


@st.composite
def mutated_documents(draw, originals):
    """A deep copy of one of ``originals`` with 1 to 4 mutations: delete, replace by any value, bend a number."""
    name = draw(st.sampled_from(sorted(originals)))
    data = copy.deepcopy(originals[name])
    for _ in range(draw(st.integers(1, 4))):
        positions = list(_paths(data))
        if not positions:
            break
        container, key = draw(st.sampled_from(positions))
        operation = draw(st.sampled_from(["delete", "replace", "bend", "wrap"]))
        current = container[key]
        if operation == "delete":
            del container[key]
        elif operation == "replace":
            container[key] = draw(values)
        elif operation == "wrap":
            container[key] = [current] if draw(st.booleans()) else {"x": current}
        elif isinstance(current, (int, float)) and not isinstance(current, bool):
            container[key] = draw(st.sampled_from([-current, 0, current * 1e6, current / 1e6, math.nan, math.inf,
                                                   current + 1, int(current) if math.isfinite(current) else 0,
                                                   float(current), str(current), True]))
        else:
            container[key] = draw(scalars)
    return name, data


@st.composite
def garbled_bytes(draw, originals):
    """One of ``originals`` (bytes) with 1 to 5 byte-level edits: insert, delete, replace, truncate."""
    raw = bytearray(originals[draw(st.sampled_from(sorted(originals)))])
    for _ in range(draw(st.integers(1, 5))):
        position = draw(st.integers(0, len(raw)))
        operation = draw(st.sampled_from(["insert", "delete", "replace", "truncate"]))
        chunk = draw(st.binary(min_size=1, max_size=8) | st.sampled_from([b"[", b"]", b"=", b'"', b"\n", b"{",
                                                                          b"\xff", b"\xe9", b"\x00", b"[[", b"'''"]))
        if operation == "insert":
            raw[position:position] = chunk
        elif operation == "delete":
            del raw[position:position + len(chunk)]
        elif operation == "replace":
            raw[position:position + len(chunk)] = chunk
        else:
            del raw[position:]
    return bytes(raw)


def _load_text(text: str):
    return _expect_config_or_error(lambda: config.loads(text, "<fuzz>"))


def _toml_text(data) -> str:
    try:
        return dumps(data)
    except RobotadaptError:
        return ""


def _load_bytes(raw: bytes, name: str = "fuzz.toml"):
    with tempfile.TemporaryDirectory() as folder:
        path = Path(folder) / name
        path.write_bytes(raw)
        return _expect_config_or_error(lambda: config.load(path))


def _sweep_from_bytes(raw: bytes):
    from robotadapt.sweep import parse_sweep

    with tempfile.TemporaryDirectory() as folder:
        path = Path(folder) / "fuzz-sweep.toml"
        path.write_bytes(raw)
        return _expect_config_or_error(lambda: parse_sweep(read_toml(path, what="sweep file"), str(path),
                                                           base_dir=path.parent))


def _sweep_from_text(text: str):
    from robotadapt.sweep import load_sweep

    with tempfile.TemporaryDirectory() as folder:
        path = Path(folder) / "fuzz-sweep.toml"
        path.write_text(text, encoding="utf-8")
        return _expect_config_or_error(lambda: load_sweep(path))


# ------------------------------------------------------------------------------------------
# scenario reader


@FAST_DOCUMENTS
@given(documents)
def test_random_documents(data):
    outcome = _load_text(_toml_text(data))
    assert isinstance(outcome, (config.Scenario, config.Suite, RobotadaptError))


@FAST
@given(mutated_documents(BUILTIN_DATA))
def test_mutated_builtins(case):
    _, data = case
    outcome = _load_text(_toml_text(data))
    assert isinstance(outcome, (config.Scenario, config.Suite, RobotadaptError))
    if isinstance(outcome, config.Scenario):  # a valid result is a fixed point of show -> load
        assert config.loads(config.to_toml(outcome)) == outcome


@FAST
@given(garbled_bytes(BUILTIN_TEXT))
def test_garbled_builtin_files(raw):
    outcome = _load_bytes(raw)
    assert isinstance(outcome, (config.Scenario, config.Suite, RobotadaptError))


@FAST
@given(st.binary(max_size=200))
def test_arbitrary_bytes(raw):
    assert isinstance(_expect_config_or_error(lambda: parse_toml_bytes(raw, "<fuzz>")), (dict, RobotadaptError))


# ------------------------------------------------------------------------------------------
# sweep reader


@FAST
@given(mutated_documents({"sweep": SWEEP_DATA}))
def test_mutated_sweep_files(case):
    _, data = case
    _sweep_from_text(_toml_text(data))


@FAST
@given(garbled_bytes({"sweep": SWEEP_EXAMPLE}))
def test_garbled_sweep_files(raw):
    _sweep_from_bytes(raw)


# ------------------------------------------------------------------------------------------
# more of the same in the slow group


@pytest.mark.slow
@SLOW
@given(st.one_of(documents, mutated_documents(BUILTIN_DATA).map(lambda case: case[1])))
def test_many_scenario_documents(data):
    _load_text(_toml_text(data))


@pytest.mark.slow
@SLOW
@given(garbled_bytes(BUILTIN_TEXT))
def test_many_garbled_builtin_files(raw):
    _load_bytes(raw)


@pytest.mark.slow
@SLOW
@given(st.one_of(mutated_documents({"sweep": SWEEP_DATA}).map(lambda case: _toml_text(case[1])),
                 documents.map(_toml_text)))
def test_many_sweep_documents(text):
    _sweep_from_text(text)


@pytest.mark.slow
@SLOW
@given(garbled_bytes({"sweep": SWEEP_EXAMPLE}))
def test_many_garbled_sweep_files(raw):
    _sweep_from_bytes(raw)
