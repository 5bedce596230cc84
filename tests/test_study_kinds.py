"""Study kinds: a scenario kind registered in ``STUDY_KINDS`` is validated, run and reported generically.

A toy study kind defined here (its own ``[toy]`` table, a runner that evaluates the plant's
gravity force along a line of poses) goes through the whole path: the config layer reads and
checks its table from the declarations, the runner dispatches to it, ``metrics.json`` carries its
summary and the report draws its sections. Its numbers are checked against the plant's own
inverse dynamics at rest (the oracle), so a runner that the pipeline did not call, or a summary
that was not written, fails.
"""

from __future__ import annotations

import json
from dataclasses import dataclass

import numpy as np
import pytest

from robotadapt import config, registry
from robotadapt.config._fields import declared
from robotadapt.errors import ConfigError
from robotadapt.pipeline import run_to_directory
from robotadapt.study.records import ScenarioOutput
from robotadapt.study.sections import StudyFigure, StudyLine, StudyPanel, StudySection, StudyTable


@dataclass(frozen=True)
class ToyFields:
    """The ``[toy]`` table."""

    points: int = declared(5, "integer", "poses evaluated", minimum=2)
    reach: float = declared(1.0, "number", "last shoulder angle", unit="rad", positive=True)


def run_toy(scenario, reference, *, progress=None, step=0, total=None, log=None):
    """The toy study: the plant's first gravity torque along ``theta1`` in ``[0, reach]``."""
    from robotadapt.dynamics.terms import gravity_vector
    from robotadapt.study.build import build_plant

    plant = build_plant(scenario)
    angles = np.linspace(0.0, scenario.study.reach, scenario.study.points)
    torque = np.array([float(gravity_vector(plant, np.array([a, 0.0]))[0]) for a in angles])
    panel = StudyPanel("gravity", "theta1 (rad)", "G1 (N m)", (StudyLine(angles, torque, "G1"),))
    section = StudySection("Toy gravity", ("The shoulder's gravity torque.",),
                           (StudyTable("largest", ("quantity", "value"), (("largest G1 magnitude (N m)", float(np.abs(torque).max())),)),),
                           (StudyFigure("toy-gravity", "G1 along theta1.", (panel, panel, panel), columns=2),))
    if progress:
        progress(step + 1, total, "toy: done")
    return ScenarioOutput(name=scenario.name, description=scenario.description, config=scenario.to_dict(),
                          reference=reference, runs={}, events=[], claims=[],
                          extras={"sections": [section], "summary": {"angles": angles.tolist(),
                                                                    "G1": torque.tolist()}})


@dataclass(frozen=True)
class ToyKind:
    table: str = "toy"
    fields: type = ToyFields
    tables: frozenset = frozenset()
    runner: str = f"{__name__}:run_toy"


TOY = ToyKind()

SCENARIO = """
[scenario]
name = "toy-study"
kind = "toy"
[plant]
builtin = "planar_2r"
[reference]
kind = "sinusoids"
amplitude = [0.1, 0.1]
frequency = [0.5, 0.5]
phase = [0.0, 0.0]
offset = [0.0, 0.0]
[simulation]
duration = 0.1
dt = 0.01
"""


@pytest.fixture
def toy_kind():
    registry.STUDY_KINDS.add("toy", f"{__name__}:TOY", "a test study kind")
    yield
    del registry.STUDY_KINDS._entries["toy"]


def _parse(text):
    import tomllib

    return config.parse(tomllib.loads(text), "toy.toml")


def test_study_table_is_read_from_its_declarations(toy_kind):
    scenario = _parse(SCENARIO + "[toy]\npoints = 7\n")
    assert scenario.kind == "toy" and scenario.study == ToyFields(points=7, reach=1.0)
    assert _parse(config.to_toml(scenario)) == scenario                       # round trip
    assert "toy" in config.json_schema()["properties"]
    assert '[toy] of kind = "toy"' in config.field_reference()


@pytest.mark.parametrize("extra, key", [
    ("[toy]\npoints = 1\n", "toy.points"),                                  # below its minimum
    ("[toy]\ncolour = 1\n", "toy.colour"),                                  # unknown key
    ("", "toy"),                                                            # table missing
    ('[toy]\n[[controllers]]\nname = "ct"\nkind = "computed_torque"\nmodel = "plant"\n'
     "[controllers.gains]\nkp = [1.0, 1.0]\nkv = [1.0, 1.0]\n", "controllers"),  # not accepted by the kind
])
def test_bad_study_tables_name_the_key(toy_kind, extra, key):
    with pytest.raises(ConfigError, match=key.replace(".", r"\.")):
        _parse(SCENARIO + extra)


def test_a_study_table_in_a_simulation_scenario_is_refused(toy_kind):
    text = SCENARIO.replace('kind = "toy"', 'kind = "simulation"') + (
        "[toy]\n[[controllers]]\nname = \"ct\"\nkind = \"computed_torque\"\nmodel = \"plant\"\n"
        "[controllers.gains]\nkp = [1.0, 1.0]\nkv = [1.0, 1.0]\n")
    with pytest.raises(ConfigError, match=r'no \[toy\] table unless scenario.kind = "toy"'):
        _parse(text)


def test_unknown_scenario_kind_lists_the_study_kinds():
    with pytest.raises(ConfigError, match="model-comparison"):
        _parse(SCENARIO.replace('kind = "toy"', 'kind = "nonsense"'))


def test_pipeline_runs_the_study_and_reports_its_sections(toy_kind, tmp_path):
    from robotadapt.dynamics.terms import inverse_dynamics
    from robotadapt.study.build import build_plant

    scenario = _parse(SCENARIO + "[toy]\npoints = 4\nreach = 0.6\n")
    steps = []
    summary = run_to_directory(scenario, tmp_path, progress=lambda done, total, label: steps.append(done))
    assert summary.ok and steps[-1] == 1
    document = json.loads((tmp_path / "metrics.json").read_text())
    plant = build_plant(scenario)
    oracle = [float(inverse_dynamics(plant, np.array([a, 0.0]), np.zeros(2), np.zeros(2))[0])
              for a in np.linspace(0.0, 0.6, 4)]
    np.testing.assert_allclose(document["summary"]["G1"], oracle, rtol=1e-12, atol=1e-12)
    report = (tmp_path / "report.md").read_text()
    assert "### Toy gravity" in report and "largest G1 magnitude (N m)" in report
    pngs = sorted((tmp_path / "figures").glob("*toy-gravity*.png"))
    assert len(pngs) == 1 and pngs[0].stat().st_size > 1000


def test_study_figure_grid_has_no_empty_axes():
    from robotadapt.report.sections import figure_study

    panel = StudyPanel("p", "x", "y", (StudyLine([0.0, 1.0], [1.0, 2.0], "a", low=[0.5, 1.5], high=[1.5, 2.5]),),
                       yscale="log", hlines=((1.2, "tolerance"),))
    for count, columns in ((1, 2), (3, 2), (4, 3), (5, 1)):
        figure = figure_study(StudyFigure("s", "c", (panel,) * count, columns=columns))
        assert len(figure.axes) == count
        assert all(axis.get_yscale() == "log" for axis in figure.axes)


@pytest.mark.parametrize("build, message", [
    (lambda: StudyLine([0.0, 1.0], [1.0, 2.0], "a", low=[0.0, 1.0]), "needs both low and high"),
    (lambda: StudyLine([0.0], [1.0], "a", style="wiggly"), "style 'wiggly'"),
    (lambda: StudyPanel("p", "x", "y", ()), "no lines"),
    (lambda: StudyPanel("p", "x", "y", (StudyLine([0.0], [1.0], "a"),), xscale="cubic"), "xscale 'cubic'"),
    (lambda: StudyTable("t", ("a", "b"), ((1,),)), "row 0 has 1 cells for 2 headers"),
    (lambda: StudySection("s", tables=("not a table",)), "tables must be StudyTable"),
])
def test_section_records_check_their_shapes(build, message):
    with pytest.raises(ConfigError, match=message):
        build()
