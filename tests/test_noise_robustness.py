"""The noise-robustness study kind: its record, push cycles, bands, tolerance, and a tiny study run."""

import numpy as np
import pytest

from robotadapt.config import load, loads
from robotadapt.config._noise_study import STUDY_TRANSDUCER, RobustnessFields
from robotadapt.config.schema import Push
from robotadapt.errors import ConfigError
from robotadapt.reference import push_pattern

TINY = """
[scenario]
name = "tiny-noise"
kind = "noise-robustness"
[plant]
model = "sam-complex"
parameter_set = "table-4.1-true"
gravity = "as-derived"
[reference]
kind = "operator-force"
start = [0.0, 0.8]
x_range = [0.3, 2.0]
[[reference.pushes]]
start = 0.1
duration = 1.0
force = [10.0, -20.0]
[analysis]
payload_window = 0.2
[simulation]
duration = 1.5
dt = 0.001
substeps = 1
[robustness]
levels = LEVELS
seeds = 3
cycles = 3
[[events]]
kind = "payload"
time = 0.5
mass = 60.0
[[controllers]]
name = "thesis"
kind = "spong_ortega"
model = "sam-simple-augmented"
parameter_set = "table-4.2-estimated"
[controllers.gains]
damping_ratio = 0.707
settling_time = 1.0
[controllers.adaptation]
gamma = [2.0e6, 2.0e6, 1.0e5, 1.0e5, 1.0e4]
psi = [6.8, 6.8]
lower = [0.0, 0.0, 0.0, 0.0, -500.0]
upper = [1000.0, 1000.0, 145.0, 145.0, 500.0]
regressor_signals = "desired"
"""


def _tiny(levels="[0.0, 0.05]"):
    return loads(TINY.replace("LEVELS", levels), "tiny.toml")


def test_record_defaults_and_errors_name_the_key():
    scenario = _tiny()
    assert scenario.study.levels == (0.0, 0.05) and scenario.study.transducer == STUDY_TRANSDUCER
    assert RobustnessFields().transducer.filter.kind == "butterworth"
    for levels, key in (("[-1.0]", "robustness.levels"), ("[0.5, 0.5]", "robustness.levels"),
                        ("[]", "robustness.levels")):
        with pytest.raises(ConfigError, match=key.replace(".", r"\.")):
            _tiny(levels)
    bad_sensor = TINY.replace("LEVELS", "[0.0]").replace("cycles = 3", "cycles = 3\n[robustness.transducer]\n"
                                                                       "white_std = -2.0")
    with pytest.raises(ConfigError, match=r"robustness\.transducer\.white_std"):
        loads(bad_sensor, "t.toml")
    with pytest.raises(ConfigError, match=r"robustness\.seeds"):
        loads(TINY.replace("LEVELS", "[0.0]").replace("seeds = 3", "seeds = 0"), "t.toml")


def test_the_builtin_study_loads_and_round_trips():
    scenario = load("noise-robustness")
    assert scenario.kind == "noise-robustness" and len(scenario.controllers) >= 6
    from robotadapt.config import to_toml

    assert loads(to_toml(scenario), "roundtrip.toml") == scenario
    tiny = _tiny()
    assert loads(to_toml(tiny), "roundtrip.toml") == tiny


def test_even_cycles_are_the_time_reversed_negation():
    from robotadapt.sam._spec import cycle_pushes

    pushes = [Push(0.5, 2.5, (20.0, -30.0)), Push(3.5, 2.5, (-30.0, 0.0)), Push(6.5, 2.5, (10.0, 35.0))]
    period = 10.0
    cycled = cycle_pushes(pushes, period, 3)
    profile = push_pattern([(p.start, p.duration, list(p.force)) for p in cycled])
    first = push_pattern([(p.start, p.duration, list(p.force)) for p in pushes])
    # Oracle: F(t) on cycle 1 and 3 is the given pattern, on cycle 2 it is -F(T - t).
    for t in np.linspace(0.0, period, 101):
        np.testing.assert_allclose(profile(t), first(t), atol=1e-12)
        np.testing.assert_allclose(profile(period + t), -np.asarray(first(period - t)), atol=1e-12)
        np.testing.assert_allclose(profile(2 * period + t), first(t), atol=1e-12)
    # The net radial impulse of a cycle pair vanishes: the hand returns to the start.
    assert sum(p.duration * p.force[1] for p in cycled[:6]) == pytest.approx(0.0)


def test_band_and_tolerated_level():
    from robotadapt.study.noise import band, tolerated_level

    sample = np.arange(101.0)
    b = band(np.concatenate([sample, [np.nan]]))
    assert (b["low"], b["median"], b["high"], b["count"]) == (5.0, 50.0, 95.0, 101)
    assert band([np.nan])["count"] == 0

    def entry(low, high, failed=0):
        return {"payload_change_kg": {"low": low, "high": high}, "failed": failed}

    levels = {0.0: entry(214, 216), 0.5: entry(200, 230), 1.0: entry(190, 237), 2.0: entry(210, 215)}
    assert tolerated_level(levels, 215.0, 0.1) == 0.5      # 190 leaves [193.5, 236.5]; later levels do not count
    assert tolerated_level({0.0: entry(214, 216, failed=1)}, 215.0, 0.1) is None


@pytest.mark.slow
def test_tiny_study_bands_are_ordered_and_the_noise_free_level_is_a_plain_simulate():
    from robotadapt.sim import simulate
    from robotadapt.study.build import build_controller, build_plant, build_reference, build_run_options, build_schedule
    from robotadapt.study.metrics import run_metrics
    from robotadapt.study.noise import run_noise_robustness, simulate_law

    scenario = _tiny()
    spec = scenario.controllers[0]
    one_cycle = loads(TINY.replace("LEVELS", "[0.0]").replace("cycles = 3", "cycles = 1"), "one.toml")
    labels, rows = simulate_law(one_cycle, one_cycle.controllers[0])
    row = rows[labels.index(("none", 0.0, 0))]
    # Oracle 1: a plain simulate of the same online reference (the ideal sampled sensor, no filter: the
    # study runs an identity filter of the filtered runs' shape) and run_metrics, the `robotadapt run` metrics.
    from robotadapt.reference import ForceTransducer
    from robotadapt.reference._transducer_kind import online_reference

    plant = build_plant(one_cycle)
    schedule = build_schedule(one_cycle, plant)
    controller = build_controller(one_cycle, spec)
    options = build_run_options(one_cycle)
    online = online_reference(one_cycle.reference, one_cycle.simulation, ForceTransducer.ideal(), None)
    result = simulate(plant, controller, online, schedule=schedule, substeps=1, check=False, **options)
    plain = run_metrics(one_cycle, spec, plant, result, schedule)
    assert row["completed"] == 1.0
    assert row["payload_change_kg"] == pytest.approx(plain["payload_change_estimate_kg"], rel=1e-9)
    assert row["max_cartesian_error_m"] == pytest.approx(plain["max_cartesian_error_m"], rel=1e-9)
    for name in plant.coordinate_names:
        assert row[f"rms_error_{name}"] == pytest.approx(plain["rms_error"][name], rel=1e-9)
        assert row[f"torque_roughness_{name}"] == pytest.approx(plain["torque_roughness"][name], rel=1e-9)
    # Oracle 2: the offline reference of the scenario (the continuous force): the sampled sensor is
    # O(dt) apart (held force, backward-difference rate).
    offline = simulate(plant, controller, build_reference(one_cycle), schedule=schedule, substeps=1, check=False,
                       **options)
    continuous = run_metrics(one_cycle, spec, plant, offline, schedule)
    assert row["payload_change_kg"] == pytest.approx(continuous["payload_change_estimate_kg"], rel=2e-2)
    assert row["max_cartesian_error_m"] == pytest.approx(continuous["max_cartesian_error_m"], rel=2e-2)

    output = run_noise_robustness(scenario, build_reference(scenario))
    law = output.extras["summary"]["laws"]["thesis"]
    for chain in ("none", "filtered"):
        for level, entry in law["bands"][chain].items():
            for metric in ("max_cartesian_error_m", "payload_change_kg", "drift_kg"):
                b = entry[metric]
                if b["count"]:
                    assert b["low"] <= b["median"] <= b["high"], (chain, level, metric)
            assert entry["runs"] == (1 if level == "0" else 3)
    # The first cycle of the long run is the one-cycle run (the same samples, keys and pushes).
    clean = law["bands"]["none"]["0"]
    assert clean["payload_change_kg"]["median"] == pytest.approx(row["payload_change_kg"], rel=1e-12)
    assert np.isfinite(clean["drift_kg"]["median"])
    noisy = law["bands"]["none"]["0.05"]["payload_change_kg"]
    assert noisy["low"] < noisy["high"]       # the seeds differ
    assert output.extras["sections"][0].tables[0].rows
