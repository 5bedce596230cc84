"""A sweep point's scenario composed from once-validated parts (``sweep.engine._Composer``).

Oracles: the point's scenario parsed in full (``robotadapt.config.parse`` of the base with the point's
overrides, what every point cost before), its error for an invalid value, and the rows of a chunk
run with composition turned off.
"""

from __future__ import annotations

import textwrap

import pytest

pytest.importorskip("pandas")
pytest.importorskip("pyarrow")

from robotadapt.config import parse
from robotadapt.sweep import load_sweep, plan_sweep, run_chunk
from robotadapt.sweep import engine

BASE = """
[scenario]
name = "compose-test"

[plant]
model = "sam-complex"
parameter_set = "table-4.1-true"

[reference]
kind = "sinusoids"
amplitude = [[0.3, 0.2]]
frequency = [[0.9, 1.3]]
phase = [[0.0, 0.0]]
offset = [0.0, 1.2]

[simulation]
duration = 0.05
dt = 0.001
substeps = 1

[[events]]
kind = "payload"
time = 0.02
mass = 150.0

[analysis]
payload_window = 0.01

[[controllers]]
name = "computed_torque"
kind = "computed_torque"
model = "sam-simple"
parameter_set = "table-4.2-estimated"
[controllers.gains]
damping_ratio = 0.707
settling_time = 1.0

[[controllers]]
name = "adaptive"
kind = "spong_ortega"
model = "sam-simple"
parameter_set = "table-4.2-estimated"
[controllers.gains]
damping_ratio = 0.707
settling_time = 1.0
[controllers.adaptation]
gamma = [2.0e6, 2.0e6, 1.0e5, 1.0e5]
psi = [6.8, 6.8]
lower = [0.0, 0.0, 0.0, 0.0]
upper = [1000.0, 1000.0, 145.0, 145.0]
"""


@pytest.fixture(scope="module")
def directory(tmp_path_factory):
    path = tmp_path_factory.mktemp("compose")
    (path / "base.toml").write_text(BASE)
    return path


def _plan(directory, axes: str, head: str = "chunk_size = 8"):
    path = directory / "sweep.toml"
    path.write_text(f'[sweep]\nbase = "base.toml"\n{head}\n[axes]\n{textwrap.dedent(axes)}')
    engine._COMPOSERS.clear()
    return plan_sweep(load_sweep(path))


def _full(plan, point):
    """The oracle: the point parsed in full."""
    return parse(plan.base, plan.base_label, plan.point_overrides(point))


GRID = """
"events[0].mass" = { list = [10.0, 120.0, -5.0] }
"controllers.adaptive.adaptation.gamma[m2+m3]" = { list = [2e4, 3e5, -1.0] }
"""


def test_composed_scenarios_equal_the_full_parse(directory):
    plan = _plan(directory, GRID)
    composer = engine._composer(plan)
    assert composer.composing
    valid = 0
    for point in plan.points:
        try:
            expected = _full(plan, point)
        except engine.ROW_ERRORS as error:
            with pytest.raises(type(error)) as raised:
                composer.scenario(point)
            assert str(raised.value) == str(error), point
            continue
        valid += 1
        assert composer.scenario(point) == expected, point
    assert valid == 4 and composer.composing, "four valid points, composition kept after its check"


def test_a_point_with_two_bad_values_reports_the_first_the_parse_meets(directory):
    plan = _plan(directory, GRID)
    point = {"events[0].mass": -5.0, "controllers.adaptive.adaptation.gamma[m2+m3]": -1.0}
    with pytest.raises(engine.ROW_ERRORS) as expected:
        _full(plan, point)
    with pytest.raises(engine.ROW_ERRORS) as composed:
        engine._composer(plan).scenario(point)
    assert str(composed.value) == str(expected.value) and "events" in str(composed.value)


@pytest.mark.parametrize("axes", [
    '"simulation.duration" = { list = [0.04, 0.05] }',                       # the simulation: read by the events
    '"plant.parameters.m1" = { list = [80.0, 90.0] }',                        # the plant: read by everything
    '"controllers[1].adaptation.gamma[2]" = { list = [1e4, 1e5] }\n'
    '"controllers[1].adaptation.psi" = { list = [[6.8, 6.8], [4.0, 4.0]] }',  # two axes in one controller
    '"controllers[1].name" = { list = ["a", "b"] }',                          # names are checked across controllers
])
def test_axes_outside_one_unit_are_parsed_in_full(directory, axes):
    plan = _plan(directory, axes)
    composer = engine._composer(plan)
    assert not composer.composing
    for point in plan.points:
        try:
            expected = _full(plan, point)
        except engine.ROW_ERRORS:
            continue
        assert composer.scenario(point) == expected


def test_a_composition_that_differs_from_the_parse_is_turned_off(directory, monkeypatch):
    plan = _plan(directory, GRID)
    composer = engine._composer(plan)
    point = plan.points[0]
    wrong = _full(plan, plan.points[1])
    monkeypatch.setattr(composer, "composed", lambda point: wrong)
    assert composer.scenario(point) == _full(plan, point)
    assert not composer.composing


def test_rows_equal_those_of_full_parses(directory):
    plan = _plan(directory, GRID, 'chunk_size = 9\ncontrollers = ["adaptive"]')
    composed = run_chunk(plan, 0).rows
    assert engine._composer(plan).composing
    engine._composer(plan).composing = False
    parsed = run_chunk(plan, 0).rows
    assert composed.keys() == parsed.keys()
    for name in composed:      # equal, NaN (no failure time) included
        assert [repr(value) for value in composed[name]] == [repr(value) for value in parsed[name]], name
    assert composed["status"].count("completed") == 4 and composed["status"].count("invalid") == 5


def test_runs_with_other_sensor_options_do_not_share_a_batch(directory):
    # A batch runs with one SensorOptions: runs whose acceleration filter differs must not be grouped
    # (they were: the chunk's first run's filter served all). Oracle: each run alone in its chunk.
    axes = '"simulation.acceleration_time_constant" = { list = [0.001, 0.2] }'
    (directory / "filtered.toml").write_text(BASE.replace("[simulation]", '[simulation]\nacceleration = "filtered"'))

    def rows(chunk_size):
        path = directory / "sensor.toml"
        path.write_text(f'[sweep]\nbase = "filtered.toml"\nchunk_size = {chunk_size}\ncontrollers = ["adaptive"]\n'
                        f'[axes]\n{axes}\n')
        plan = plan_sweep(load_sweep(path))
        out = [run_chunk(plan, chunk).rows for chunk in range(plan.chunk_count)]
        return [value for part in out for value in part["max_cartesian_error_m"]]

    together, alone = rows(2), rows(1)
    assert together == alone
    assert together[0] != together[1]


def test_each_point_gets_the_reference_of_its_own_transducer_and_plant():
    # The pieces' cache once keyed the reference by [reference] and the timing only: a sweep over a
    # [transducer] key ran every point with the first point's filter. Oracle: the uncached builder.
    import numpy as np
    import jax

    from robotadapt.config import load
    from robotadapt.study.build import build_reference

    def leaves(reference):
        return [np.asarray(leaf) for leaf in jax.tree.leaves(reference)]

    built = []
    for time_constant in (0.02, 0.5):
        scenario = load("thesis-case3", {"transducer.white_std": 0.3, "transducer.filter.kind": "first_order",
                                         "transducer.filter.time_constant": time_constant,
                                         "simulation.duration": 0.5, "events[0].time": 0.25})
        got = engine._pieces(scenario, scenario.controllers[0])[1]
        expected = build_reference(scenario)
        assert all(np.array_equal(a, b) for a, b in zip(leaves(got), leaves(expected), strict=True))
        built.append(got)
    assert not all(np.array_equal(a, b) for a, b in zip(leaves(built[0]), leaves(built[1])))
