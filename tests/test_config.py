"""Scenario files: built-ins, round trips, overrides and one malformed file per validation rule.

Oracles: the gains are recomputed from the closed-form envelope settling rule, the augmented
model's nominal gravity parameter from ``m1 Lc1 + m2 (R - Lc2)`` by hand, and TOML output is
read back with the standard library's ``tomllib``.
"""

from __future__ import annotations

import math
import tomllib

import pytest

from robotadapt import config, sam
from robotadapt.config._toml import dumps
from robotadapt.errors import ConfigError
from robotadapt.sam._spec import x_span
from robotadapt.study.build import resolve

SCENARIOS = [name for name in config.builtin_names() if name not in ("thesis", "ur5-payload")]  # the thesis scenarios
# (ur5-payload, beyond the thesis, is checked in tests/test_scenarios_any_robot.py)

MINIMAL = """
[scenario]
name = "mini"

[plant]
model = "sam-complex"
parameter_set = "table-4.1-true"

[reference]
kind = "operator-force"
pushes = "thesis"

[simulation]
duration = 4.0
dt = 0.01

[[events]]
time = 2.0
mass = 225.0

[[controllers]]
name = "ct"
kind = "computed_torque"
[controllers.gains]
damping_ratio = 0.707
settling_time = 1.0

[[controllers]]
name = "ad"
kind = "spong_ortega"
[controllers.gains]
kp = 36.0
kv = 8.0
[controllers.adaptation]
gamma = [1.0e4, 1.0e4, 3.0e4, 3.0e4]
"""


def _write(tmp_path, data, name="case.toml"):
    path = tmp_path / name
    path.write_text(dumps(data) if isinstance(data, dict) else data, encoding="utf-8")
    return path


def _minimal():
    return tomllib.loads(MINIMAL)


# ------------------------------------------------------------------------------------------
# built-ins


def test_builtin_names_cover_the_thesis():
    names = set(config.builtin_names())
    cases = {f"thesis-case{i}{suffix}" for i in (1, 2, 3) for suffix in ("", "-balanced")}
    assert cases | {"thesis", "model-comparison", "thesis-mismatch"} <= names
    suite = config.load("thesis")
    assert isinstance(suite, config.Suite)
    assert {s.name for s in suite.scenarios} == cases | {"model-comparison", "thesis-mismatch"}


@pytest.mark.parametrize("name", SCENARIOS)
def test_builtin_round_trips_through_toml(name):
    scenario = config.load(name)
    assert scenario.name == name
    text = config.to_toml(scenario)
    tomllib.loads(text)  # valid TOML for the standard library
    assert config.loads(text, "shown") == scenario


def test_builtin_run_names_and_variants():
    for case in (2, 3):
        for suffix, gravity in (("", "as-derived"), ("-balanced", "balanced")):
            scenario = config.load(f"thesis-case{case}{suffix}")
            assert scenario.plant.gravity == gravity and scenario.thesis_case == case
            assert [c.name for c in scenario.controllers] == [
                "computed_torque", "computed_torque_augmented", "adaptive", "adaptive_augmented"]
            kinds = {c.name: (c.kind, c.model) for c in scenario.controllers}
            assert kinds["adaptive"] == ("spong_ortega", "sam-simple")
            assert kinds["adaptive_augmented"] == ("spong_ortega", "sam-simple-augmented")
            assert len(scenario.events) == (1 if case == 3 else 0)
    case3 = config.load("thesis-case3")
    assert (case3.events[0].time, case3.events[0].mass) == (2.0, 225.0)
    assert case3.plant.parameters["m3"] == 10.0
    case1 = config.load("thesis-case1")
    assert case1.analysis.best_fit and {c.parameter_set for c in case1.controllers} == {"table-4.1-estimated"}


def test_thesis_gains_follow_the_envelope_rule():
    # Oracle: wn ts = -ln(tol sqrt(1 - zeta^2)) / zeta, kp = wn^2, kv = 2 zeta wn.
    zeta, ts, tol = 0.707, 1.0, 0.02
    wn = -math.log(tol * math.sqrt(1 - zeta**2)) / zeta / ts
    for name in SCENARIOS:
        if name == "noise-robustness":  # beyond the thesis: newer laws with their own gains (docs/control.md)
            continue
        for controller in resolve(config.load(name)).controllers:
            assert controller.gains.kp == pytest.approx((wn**2,) * 2, rel=1e-12)
            assert controller.gains.kv == pytest.approx((2 * zeta * wn,) * 2, rel=1e-12)
            assert controller.gains.design == {"damping_ratio": 0.707, "settling_time": 1.0}


def test_augmented_nominal_gravity_parameter():
    p = sam.TABLE_4_2_ESTIMATED
    by_hand = p["m1"] * p["Lc1"] + p["m2"] * (1.5 - p["Lc2"])  # 90 * 0.6 + 40 * 0.75 = 84
    assert by_hand == pytest.approx(84.0)
    assert all(c.gravity_nominal is None for c in config.load("thesis-case3").controllers)  # what was written
    derived = {c.name: c for c in resolve(config.load("thesis-case3")).controllers}
    balanced = {c.name: c for c in resolve(config.load("thesis-case3-balanced")).controllers}
    assert derived["adaptive_augmented"].gravity_nominal == pytest.approx(by_hand)
    assert balanced["adaptive_augmented"].gravity_nominal == 0.0
    assert derived["adaptive"].gravity_nominal is None
    data = _minimal()
    data["controllers"][0].update(model="sam-simple-augmented", gravity="balanced", gravity_nominal=12.5)
    assert config.parse(data).controllers[0].gravity_nominal == 12.5


def test_defaults_are_filled_in():
    scenario = config.parse(_minimal(), "mini")
    assert scenario.controllers[1].adaptation.psi is None  # as written; kv / 2 when built
    adaptive = resolve(scenario).controllers[1].adaptation
    assert adaptive.psi == (4.0, 4.0)  # kv / 2
    assert adaptive.lower == (-math.inf,) * 4 and adaptive.upper == (math.inf,) * 4
    assert adaptive.regressor_signals == "measured" and adaptive.initial_estimate is None
    assert scenario.controllers[1].parameters == dict(sam.resolve_parameters(sam.TABLE_4_2_ESTIMATED))
    assert scenario.simulation.substeps == 4 and scenario.outputs.timeseries == ("csv", "netcdf")
    assert scenario.reference.pushes[0] == config.Push(0.5, 2.5, (20.0, -30.0))


def test_inline_parameters_without_a_set_must_be_complete(tmp_path):
    data = _minimal()
    del data["plant"]["parameter_set"]
    data["plant"]["parameters"] = dict(sam.TABLE_4_1_TRUE, m3=20.0)
    assert config.parse(data).plant.parameters["m3"] == 20.0
    data["plant"]["parameters"] = {"m1": 80.0}
    with pytest.raises(ConfigError, match=r"plant\.parameters: missing SAM parameter\(s\) \['m2'"):
        config.load(_write(tmp_path, data))


def test_gamma_and_bounds_by_parameter_name():
    data = _minimal()
    adaptation = data["controllers"][1]["adaptation"]
    adaptation["gamma"] = {"Izz1+Iyy2": 1.0, "m1*Lc1^2": 2.0, "m2": 3.0, "m3": 4.0}
    adaptation["upper"] = 500.0
    spec = config.parse(data).controllers[1].adaptation
    assert spec.gamma == (1.0, 2.0, 3.0, 4.0) and spec.upper == (500.0,) * 4


def test_sinusoid_reference_and_simple_plant():
    data = _minimal()
    data["reference"] = {"kind": "sinusoids", "amplitude": [[0.1, 0.2], [0.05, 0.1]],
                         "frequency": [[0.3, 0.5], [0.7, 1.1]], "offset": [0.0, 1.0]}
    scenario = config.parse(data)
    assert x_span(scenario.reference) == pytest.approx((0.7, 1.3))
    assert scenario.reference.phase == ((0.0, 0.0), (0.0, 0.0))
    assert config.loads(config.to_toml(scenario)) == scenario
    data["plant"]["model"] = "sam-simple"
    assert config.parse(data).plant.model == "sam-simple"


# ------------------------------------------------------------------------------------------
# inheritance and overrides


def test_base_inheritance_and_file_overrides(tmp_path):
    child = """
[scenario]
base = "thesis-case3"
name = "heavier"
[[events]]
time = 3.0
mass = 300.0
[overrides]
"controllers[2].adaptation.upper" = [1.0, 2.0, 3.0, 4.0]
"""
    scenario = config.load(_write(tmp_path, child))
    base = config.load("thesis-case3")
    assert scenario.name == "heavier" and scenario.events == (config.EventSpec("payload", 3.0, 300.0),)
    assert scenario.controllers[2].adaptation.upper == (1.0, 2.0, 3.0, 4.0)
    assert scenario.controllers[3] == base.controllers[3] and scenario.plant == base.plant


def test_overrides_from_the_command_line():
    scenario = config.load("thesis-case3", dict([config.parse_override("simulation.duration=3.0"),
                                                 config.parse_override("plant.gravity=balanced"),
                                                 config.parse_override("events[0].mass=100")]))
    assert scenario.simulation.duration == 3.0 and scenario.plant.gravity == "balanced"
    assert scenario.events[0].mass == 100.0
    suite = config.load("thesis", {"simulation.duration": 5.0})
    assert {s.simulation.duration for s in suite.scenarios} == {5.0}


@pytest.mark.parametrize("text, message", [
    ("simulation.duration", "expected KEY=VALUE"),
    ("a..b=1", "expected a key path"),
    ("x=[1, ", "not a TOML value"),
])
def test_malformed_overrides(text, message):
    with pytest.raises(ConfigError, match=message):
        config.parse_override(text)


def test_override_of_a_missing_item():
    with pytest.raises(ConfigError, match=r"events\[3\].*no item 3"):
        config.load("thesis-case3", {"events[3].time": 1.0})


# ------------------------------------------------------------------------------------------
# one malformed file per validation rule: the message names the file, the key path, the expectation


def _set(path, value):
    def edit(data):
        node = data
        for key in path[:-1]:
            node = node[key]
        node[path[-1]] = value
    return edit


def _delete(path):
    def edit(data):
        node = data
        for key in path[:-1]:
            node = node[key]
        del node[path[-1]]
    return edit


def _gains_kp(value):
    def edit(data):
        data["controllers"][1]["gains"]["kp"] = value
    return edit


RULES = {
    "unknown key": (_set(["plant", "masss"], 1.0), r"unknown key\(s\) plant\.masss"),
    "unknown table": (_set(["plants"], {"R": 1.0}), r"unknown key\(s\) plants"),
    "missing table": (_delete(["plant"]), r"plant: missing required key"),
    "wrong type": (_set(["plant", "R"], "long"), r"plant\.R: expected a finite number > 0 \(m\), got str 'long'"),
    "negative length": (_set(["plant", "Z"], -1.0), r"plant\.Z: expected a finite number > 0 \(m\)"),
    "negative mass": (_set(["plant", "parameters"], {"m1": -5.0}),
                      r"plant\.parameters: SAM parameter m1 must be >= 0, got -5\.0"),
    "unknown parameter": (_set(["plant", "parameters"], {"m9": 1.0}), r"plant\.parameters: unknown SAM parameter"),
    "unknown parameter set": (_set(["plant", "parameter_set"], "table-9"), r"plant\.parameter_set: expected one of"),
    "unknown choice": (_set(["plant", "gravity"], "none"),
                       r"plant\.gravity: expected one of \['as-derived', 'balanced'\], got str 'none'"),
    "unstable gain pair": (_gains_kp(-36.0), r"controllers\[1\]\.gains\.kp: unstable gain pair"),
    "gains missing": (_set(["controllers", 0, "gains"], {}), r"controllers\[0\]\.gains: expected gains by specification"),
    "gamma length": (_set(["controllers", 1, "adaptation", "gamma"], [1.0, 2.0]),
                     r"controllers\[1\]\.adaptation\.gamma: expected 4 numbers"),
    "gamma negative": (_set(["controllers", 1, "adaptation", "gamma"], [1.0, 2.0, -1.0, 1.0]),
                       r"controllers\[1\]\.adaptation\.gamma\[2\]: expected a finite number >= 0"),
    "gamma unknown name": (_set(["controllers", 1, "adaptation", "gamma"], {"m7": 1.0}),
                           r"controllers\[1\]\.adaptation\.gamma: unknown name\(s\) \['m7'\]"),
    "bounds crossed": (_set(["controllers", 1, "adaptation", "lower"], {"Izz1+Iyy2": 0.0, "m1*Lc1^2": 0.0,
                                                                        "m2": math.inf, "m3": 0.0}),
                       r"controllers\[1\]\.adaptation\.upper: expected upper > lower"),
    "initial estimate outside bounds": (
        _set(["controllers", 1, "adaptation"], {"gamma": 1.0e4, "upper": 10.0, "initial_estimate": [1.0, 1, 1, 20]}),
        r"controllers\[1\]\.adaptation\.gamma: expected 4 numbers"),
    "adaptation missing": (_delete(["controllers", 1, "adaptation"]),
                           r"controllers\[1\]\.adaptation: expected an \[adaptation\] table"),
    "adaptation on computed torque": (_set(["controllers", 0, "adaptation"], {"gamma": [1.0] * 4}),
                                      r"controllers\[0\]\.adaptation: expected no \[adaptation\] table"),
    "unknown controller kind": (_set(["controllers", 0, "kind"], "mpc"), r"controllers\[0\]\.kind: expected one of"),
    "duplicate run names": (_set(["controllers", 1, "name"], "ct"), r"controllers: expected unique run names"),
    "bad run name": (_set(["controllers", 1, "name"], "a/b"), r"controllers\[1\]\.name: expected a non-empty run name"),
    "gravity_nominal on the simple model": (_set(["controllers", 0, "gravity_nominal"], 1.0),
                                            r"controllers\[0\]\.gravity_nominal: expected no gravity_nominal"),
    "no controllers": (_delete(["controllers"]), r"controllers: expected at least one \[\[controllers\]\]"),
    "event after the end": (_set(["events", 0, "time"], 5.0), r"events\[0\]\.time: expected a time inside the run"),
    "negative payload": (_set(["events", 0, "mass"], -1.0), r"events\[0\]\.mass: expected a finite number >= 0"),
    "events out of order": (_set(["events"], [{"time": 2.0, "mass": 1.0}, {"time": 1.0, "mass": 2.0}]),
                            r"events\[1\]\.time: expected a time after the previous event's 2\.0 s"),
    "duration not whole": (_set(["simulation", "duration"], 4.005),
                           r"simulation\.duration: expected a whole number \(>= 1\) of sample periods"),
    "integer expected": (_set(["simulation", "substeps"], 2.5), r"simulation\.substeps: expected an integer"),
    "start outside workspace": (_set(["reference", "start"], [0.0, 2.5]),
                                r"reference\.start: expected a start x inside x_range"),
    "bad workspace": (_set(["reference", "x_range"], [1.0, 0.5]), r"reference\.x_range: expected \[x_min, x_max\]"),
    "bad pushes": (_set(["reference", "pushes"], "mine"), r"reference\.pushes: expected \"thesis\" or an array"),
    "push force": (_set(["reference", "pushes"], [{"start": 0.0, "duration": 1.0, "force": [1.0]}]),
                   r"reference\.pushes\[0\]\.force: expected 2 numbers"),
    "thesis case": (_set(["scenario", "thesis_case"], 4), r"scenario\.thesis_case: expected 1, 2 or 3"),
    "scenario name": (_set(["scenario", "name"], "a b"), r"scenario\.name: expected a name of letters"),
    "best fit without adaptation": (
        lambda d: (d.__setitem__("analysis", {"best_fit": True}), d["controllers"].pop(1)),
        r"analysis\.best_fit: expected an adaptive controller"),
    "timeseries format": (_set(["outputs"], {"timeseries": ["xlsx"]}), r"outputs\.timeseries: expected an array"),
    "comparison in a simulation": (_set(["comparison"], {"model": "sam-simple"}), r"comparison: expected no"),
}


@pytest.mark.parametrize("rule", sorted(RULES))
def test_each_validation_rule_names_file_key_and_expectation(tmp_path, rule):
    edit, message = RULES[rule]
    data = _minimal()
    edit(data)
    path = _write(tmp_path, data)
    with pytest.raises(ConfigError, match=message) as caught:
        config.load(path)
    assert str(caught.value).startswith(f"{path}: ")


BUILD_RULES = {
    "unreachable workspace": (_set(["plant", "R"], 1.0),
                              r"plant\.R, plant\.Z: the workspace x in \[0\.3, 2\.0\] m .* not reachable.*unreachable"),
    "gain spec and values disagree": (_set(["controllers", 0, "gains"], {"damping_ratio": 0.707, "settling_time": 1.0,
                                                                        "kp": 50.0, "kv": 8.517}),
                                      r"controllers\[0\]\.gains\.kp: expected the value the specification"),
    "inconsistent gain specs": (_set(["controllers", 0, "gains", "natural_frequency_hz"], 4.0),
                                r"controllers\[0\]\.gains: joint 0: damping_ratio=0\.707.*disagree"),
    "not SPR": (_set(["controllers", 1, "adaptation", "psi"], [9.0, 4.0]),
                r"controllers\[1\]\.adaptation\.psi: theta1: .*not strictly positive real"),
}
"""Rules that need physics: the file loads (validation does none), building it names the file and key."""


@pytest.mark.parametrize("rule", sorted(BUILD_RULES))
def test_each_build_rule_names_file_key_and_expectation(tmp_path, rule):
    edit, message = BUILD_RULES[rule]
    data = _minimal()
    edit(data)
    path = _write(tmp_path, data)
    scenario = config.load(path)  # what is written is valid
    with pytest.raises(ConfigError, match=message) as caught:
        resolve(scenario)
    assert str(caught.value).startswith(f"{path}: ")


def test_initial_estimate_outside_its_bounds(tmp_path):
    data = _minimal()
    data["controllers"][1]["adaptation"].update(upper=10.0, initial_estimate=[1.0, 1.0, 1.0, 20.0])
    with pytest.raises(ConfigError, match=r"controllers\[1\]\.adaptation\.initial_estimate: expected m3 inside"):
        config.load(_write(tmp_path, data))


def test_not_toml(tmp_path):
    path = _write(tmp_path, "[plant\nR = 1")
    with pytest.raises(ConfigError, match=rf"^{path}: not valid TOML"):
        config.load(path)


def test_unknown_scenario_lists_the_builtins():
    with pytest.raises(ConfigError, match=r"unknown scenario 'nope'.*thesis-case3"):
        config.load("nope")
    with pytest.raises(ConfigError, match=r"missing\.toml: no such scenario file"):
        config.load("missing.toml")


def test_base_cycle_and_unknown_base(tmp_path):
    _write(tmp_path, '[scenario]\nbase = "b.toml"\nname = "a"\n', "a.toml")
    _write(tmp_path, '[scenario]\nbase = "a.toml"\nname = "b"\n', "b.toml")
    with pytest.raises(ConfigError, match="scenario.base forms a cycle"):
        config.load(tmp_path / "a.toml")
    with pytest.raises(ConfigError, match="unknown scenario 'nothing'"):
        config.load(_write(tmp_path, '[scenario]\nbase = "nothing"\nname = "c"\n', "c.toml"))


def test_model_comparison_takes_no_controllers(tmp_path):
    data = tomllib.loads((config.BUILTIN_DIR / "model-comparison.toml").read_text())
    data["controllers"] = _minimal()["controllers"]
    with pytest.raises(ConfigError, match=r"controllers: expected no controllers"):
        config.load(_write(tmp_path, data))


def test_suite_rules(tmp_path):
    nested = _write(tmp_path, '[suite]\nname = "s"\nscenarios = ["thesis"]\n', "nested.toml")
    with pytest.raises(ConfigError, match=r"suite\.scenarios\[0\]: 'thesis' is a suite"):
        config.load(nested)
    twice = _write(tmp_path, '[suite]\nname = "s"\nscenarios = ["thesis-case2", "thesis-case2"]\n', "twice.toml")
    with pytest.raises(ConfigError, match=r"scenario names must be unique"):
        config.load(twice)
    extra = _write(tmp_path, '[suite]\nname = "s"\nscenarios = ["thesis-case2"]\ncolour = 1\n', "extra.toml")
    with pytest.raises(ConfigError, match=r"unknown key\(s\) suite\.colour"):
        config.load(extra)


# ------------------------------------------------------------------------------------------
# the TOML writer


def test_toml_writer_round_trip():
    data = {"a": {"x": 1.5, "n": 3, "flag": True, "inf": math.inf, "neg": -math.inf, "text": 'q"uote\n',
                  "nested": [[1.0, 2.0], [3.0, 4.0]], "big": 1e16, "small": 1e-7, "whole": 2.0,
                  "Izz1+Iyy2": 80.0, "sub": {"deep": "yes"}},
            "items": [{"k": 1, "t": {"v": 2.0}}, {"k": 2, "arr": [{"z": 0.5}]}]}
    assert tomllib.loads(dumps(data)) == data
    assert "nan" in dumps({"v": math.nan})
