"""The ``mismatch`` study kind (issue 12, item 5): the SAM's simple model identified from the 3R plant.

Oracles: the Table 4.1 numbers through eq 3.28 by hand (the RP plant's own data must give them
back within three reported standard errors); the gravity parameter's closed form
``m1 Lc1 + m2 (R - Lc2)`` (thesis-notes §5); the plant's gravity force on ``x`` from the
Newton-Euler recursion of the *unconstrained* 3R chain at the joint angles of eq 2.26 (solved by
hand here), projected onto ``x`` by a central difference of that solution -- not through the
constrained model the study uses; hand-written estimate columns for the adaptation's final sums.
"""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

import robotadapt as ra
from robotadapt.config import loads
from robotadapt.dynamics.rnea import rnea
from robotadapt.errors import ConfigError
from robotadapt.sam import _mismatch as mismatch
from robotadapt.sam._mismatch_kind import MISMATCH, MismatchFields
from robotadapt.study.run import run_scenario
from robotadapt.study.sections import StudySection

TRUE = ra.sam.TABLE_4_1_TRUE
INERTIA, MASS = mismatch.SIMPLE_BASE
BY_HAND = {INERTIA: TRUE["Izz1"] + TRUE["Iyy2"] + TRUE["m1"] * TRUE["Lc1"] ** 2,   # eq 3.28's P1 + P2
           MASS: TRUE["m2"] + TRUE["m3"]}                                          # P3 + P4
R, Z = 1.5, 1.372
THETA_G = TRUE["m1"] * TRUE["Lc1"] + TRUE["m2"] * (R - TRUE["Lc2"])                 # 104.355 kg m

SCENARIO = """
[scenario]
name = "mismatch-open-loop"
kind = "mismatch"
[plant]
model = "sam-complex"
parameter_set = "table-4.1-true"
R = 1.5
Z = 1.372
[reference]
kind = "sinusoids"
amplitude = [[0.1, 0.1]]
frequency = [[0.2, 0.2]]
phase = [[0.0, 0.0]]
offset = [0.0, 1.0]
[simulation]
duration = 1.0
dt = 0.01
[mismatch]
bins = 10
"""


def plant_gravity_x(x, params=TRUE, branch=1.0):
    """``G_x(x)`` (N) of the SAM by the unconstrained 3R chain's Newton-Euler recursion, projected by hand."""
    def joints(reach):
        s = np.sqrt(reach ** 2 + Z ** 2)
        theta3 = -branch * np.arccos((s ** 2 - 2 * R ** 2) / (2 * R ** 2))     # eq 2.26 with L1 = L2 = R
        theta2 = np.arctan2(-Z, reach) - np.arctan2(R * np.sin(theta3), R + R * np.cos(theta3))
        return np.column_stack([np.zeros_like(reach), theta2, theta3])

    x = np.asarray(x, dtype=float)
    chain = ra.sam.complex_chain(params, R=R)
    rest = np.zeros((x.size, 3))
    G = np.asarray(rnea(chain, joints(x), rest, rest))
    h = 1e-6
    jacobian = (joints(x + h) - joints(x - h)) / (2 * h)
    return np.sum(G * jacobian, axis=1)


# -- reading the [mismatch] table ----------------------------------------------------------------


def test_the_builtin_scenario_reads_as_a_mismatch_study():
    scenario = ra.config.load("thesis-mismatch")
    assert scenario.kind == "mismatch" and isinstance(scenario.study, MismatchFields)
    case2 = ra.config.load("thesis-case2")           # its closed-loop runs are case 2's (inherited)
    assert scenario.controllers == case2.controllers and scenario.plant == case2.plant
    assert MISMATCH.run_count(scenario) == len(case2.controllers) + 1
    assert not scenario.events
    again = loads(ra.config.to_toml(scenario))     # the resolved scenario reads back the same
    assert again.study == scenario.study


@pytest.mark.parametrize("edit, message", [
    ('x_range = [1.9, 0.5]', "mismatch.x_range: expected 2 numbers, lower < upper"),
    ('x_range = [0.5]', "mismatch.x_range: expected 2 numbers"),
    ('bins = 1', "mismatch.bins: expected an integer in [2, 200]"),
    ('tau_noise = -1.0', "mismatch.tau_noise"),
    ('wobble = 1', "wobble"),
])
def test_bad_mismatch_options_are_refused_with_the_key(edit, message):
    with pytest.raises(ConfigError, match=message.replace("[", r"\[").replace("]", r"\]")):
        loads(SCENARIO.replace("bins = 10", edit))


def test_a_mismatch_study_takes_no_events_and_only_the_sam_plant():
    with pytest.raises(ConfigError, match='no events in a "mismatch" scenario'):
        loads(SCENARIO + '[[events]]\nkind = "payload"\ntime = 0.5\nmass = 20.0\n')
    robot = SCENARIO.replace('model = "sam-complex"\nparameter_set = "table-4.1-true"\nR = 1.5\nZ = 1.372',
                             'builtin = "planar_2r"').replace("offset = [0.0, 1.0]", "offset = [0.0, 0.5]")
    with pytest.raises(ConfigError, match='model = "sam-complex"'):
        loads(robot)


def test_final_estimates_are_the_sums_of_the_window_means():
    # Three samples at t = 0, 1, 2 s; a 1 s window holds the last two, so each estimate is their mean.
    columns = {"t": np.array([0.0, 1.0, 2.0]),
               "estimate_Izz1+Iyy2": np.array([1.0, 70.0, 90.0]), "estimate_m1*Lc1^2": np.array([2.0, 30.0, 34.0]),
               "estimate_m2": np.array([3.0, 38.0, 42.0]), "estimate_m3": np.array([4.0, 12.0, 13.0]),
               "estimate_theta_g": np.array([0.0, 90.0, 110.0])}
    assert mismatch._final_estimates(columns, 1.0) == {INERTIA: 112.0, MASS: 52.5, "theta_g": 100.0}
    assert mismatch._final_estimates(columns, 0.0) == {INERTIA: 124.0, MASS: 55.0, "theta_g": 110.0}  # last sample
    del columns["estimate_m3"]
    assert mismatch._final_estimates(columns, 1.0) is None


def test_open_loop_excitation_outside_the_reach_is_refused():
    plant = ra.sam.complex_model(TRUE)
    with pytest.raises(ConfigError, match="narrow mismatch.x_range"):
        mismatch.open_loop_data(plant, (), duration=1.0, rate=10.0, x_range=(0.5, 3.5))


# -- the open-loop study (no controllers) ------------------------------------------------------


@pytest.fixture(scope="module")
def open_loop():
    return run_scenario(loads(SCENARIO))


@pytest.mark.slow
def test_the_rp_plant_gives_table_4_1_back_and_the_3r_plant_does_not(open_loop):
    data = open_loop.extras["summary"]["data"]
    control, plant = data[mismatch.CONTROL]["simple"], data[mismatch.OPEN_LOOP]["simple"]
    for name, true in BY_HAND.items():
        # The pipeline is unbiased where the model is right ...
        assert abs(control["base"][name] - true) < 3 * control["std_error"][name], (name, control)
        # ... so the 3R plant's fit, tens of standard errors away, measures the model's mismatch.
        assert abs(plant["base"][name] - true) > 20 * plant["std_error"][name], (name, plant)
    assert open_loop.extras["summary"]["true"] == pytest.approx({**BY_HAND, "theta_g": THETA_G}, rel=1e-9)


@pytest.mark.slow
def test_the_residual_on_x_is_the_plants_gravity_force_and_the_gravity_column_removes_it(open_loop):
    entry = open_loop.extras["summary"]["data"][mismatch.OPEN_LOOP]
    curves = {key: np.array(value) for key, value in entry["residual_curves"].items()}
    oracle = plant_gravity_x(curves["x_m"])
    assert curves["plant_gravity_N"] == pytest.approx(oracle, rel=1e-8, abs=1e-8 * np.max(np.abs(oracle)))
    scale = np.max(np.abs(oracle))
    assert np.corrcoef(curves["simple_N"], oracle)[0, 1] > 0.99
    assert np.max(np.abs(curves["simple_N"] - oracle)) < 0.1 * scale
    assert np.max(np.abs(curves["augmented_N"])) < 0.05 * scale
    rms = entry["rms_x_N"]
    assert rms["simple"] > 0.9 * rms["measured"] and rms["augmented"] < 0.05 * rms["simple"]
    assert entry["augmented"]["base"]["theta_g"] == pytest.approx(THETA_G, rel=0.01)
    # The RP plant has no gravity on x: nothing for the gravity column to find.
    control = open_loop.extras["summary"]["data"][mismatch.CONTROL]["augmented"]
    assert abs(control["base"]["theta_g"]) < 0.01 * THETA_G


@pytest.mark.slow
def test_the_study_hands_the_report_sections_and_a_json_summary(open_loop):
    json.dumps(open_loop.extras["summary"])
    assert open_loop.runs == {}
    (section,) = open_loop.extras["sections"]
    assert isinstance(section, StudySection)
    parameters, forces = section.tables
    sources = [row[0] for row in parameters.rows]
    assert sources[:2] == ["Table 4.1 true (eq 3.28 mapping)", "Table 4.2 (thesis's estimates)"]
    assert sources.count(mismatch.OPEN_LOOP) == sources.count(mismatch.CONTROL) == 2   # simple, augmented
    assert [row[0] for row in forces.rows] == [mismatch.OPEN_LOOP, mismatch.CONTROL]
    (figure,) = section.figures
    assert [panel.title for panel in figure.panels] == [mismatch.OPEN_LOOP]   # the control has no gravity to show


# -- the built-in study with its closed-loop runs ----------------------------------------------


@pytest.mark.slow
def test_thesis_mismatch_closed_loop_fits_and_what_adaptation_ends_at():
    scenario = ra.config.load("thesis-mismatch")
    output = run_scenario(scenario)
    data = output.extras["summary"]["data"]
    runs = [c.name for c in scenario.controllers]
    assert list(data) == [mismatch.OPEN_LOOP, mismatch.CONTROL, *runs]
    for run in runs:
        entry = data[run]
        assert entry["rms_x_N"]["augmented"] < 0.1 * entry["rms_x_N"]["simple"], run
        assert entry["augmented"]["base"]["theta_g"] == pytest.approx(THETA_G, rel=0.05), run
        curves = entry["residual_curves"]
        assert np.array(curves["plant_gravity_N"]) == pytest.approx(plant_gravity_x(curves["x_m"]), rel=1e-8,
                                                                   abs=1e-6)
    # Final estimates only for the adaptive runs; the augmented law ends at the plant's theta_g.
    assert "final_estimates" not in data["computed_torque"]
    assert set(data["adaptive"]["final_estimates"]) == {INERTIA, MASS}
    assert data["adaptive_augmented"]["final_estimates"]["theta_g"] == pytest.approx(THETA_G, rel=0.01)
    assert not math.isnan(data["computed_torque"]["correlation_with_gravity"])
