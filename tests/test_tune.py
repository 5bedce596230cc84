"""The tuner: its space, its gradient against finite differences, and a whole tune on a short run.

Oracles: the inverse of the unit map and hand-computed ranges; central finite differences of
the surrogate (the gradient is JAX's forward-mode autodiff through the simulated run);
``robotadapt run`` of the written ``best.toml`` (an independent path through the scenario
loader, the runner and the single-run simulator) for the best point's metrics.
"""

from __future__ import annotations

import json

import numpy as np
import pytest

pd = pytest.importorskip("pandas")
pytest.importorskip("pyarrow")

from robotadapt import cli
from robotadapt.config import apply_overrides, expand, load, locate, parse
from robotadapt.errors import ConfigError
from robotadapt.tune import Free, ObjectiveFactory, Space, default_space, parse_free
from robotadapt.tune._local import Evaluator

BASE = """
[scenario]
name = "tune-test"
description = "A short sinusoid run with a payload step, for the tuner's tests."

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
duration = 0.3
dt = 0.001
substeps = 1

[[events]]
kind = "payload"
time = 0.15
mass = 60.0

[analysis]
payload_window = 0.05

[[controllers]]
name = "computed_torque"
kind = "computed_torque"
model = "sam-simple-augmented"
parameter_set = "table-4.2-estimated"
[controllers.gains]
damping_ratio = 0.707
settling_time = 1.0

[[controllers]]
name = "adaptive"
kind = "spong_ortega"
model = "sam-simple-augmented"
parameter_set = "table-4.2-estimated"
[controllers.gains]
damping_ratio = 0.707
settling_time = 1.0
[controllers.adaptation]
gamma = [2.0e6, 2.0e6, 1.0e5, 1.0e5, 1.0e4]
psi = [6.8, 6.8]
lower = [-1e4, -1e4, -1e4, -1e4, -1e4]
upper = [1e4, 1e4, 1e4, 1e4, 1e4]
regressor_signals = "desired"
"""


@pytest.fixture(scope="module")
def base_file(tmp_path_factory):
    path = tmp_path_factory.mktemp("tune") / "base.toml"
    path.write_text(BASE)
    return path


def test_space_maps_the_unit_cube_and_back():
    space = Space("adaptive", (Free("adaptation.gamma[m2+m3]", 1e3, 1e7), Free("adaptation.psi", 1.0, 3.0, "linear")))
    u = np.array([0.25, 0.5])
    values = space.values(u)
    np.testing.assert_allclose(values, [1e4, 2.0], rtol=1e-14)   # 1e3 * (1e4)^(1/4); the middle of [1, 3]
    np.testing.assert_allclose(space.unit(values), u, rtol=1e-14)
    assert space.axes()["controllers.adaptive.adaptation.gamma[m2+m3]"] == {"random": "loguniform", "low": 1e3,
                                                                           "high": 1e7}
    assert parse_free({"adaptation.psi": [1.0, 2.0]})[0] == Free("adaptation.psi", 1.0, 2.0, "log")
    with pytest.raises(ConfigError, match=r"log scale needs low > 0"):
        Free("adaptation.psi", 0.0, 2.0)
    with pytest.raises(ConfigError, match=r"low < high"):
        Free("adaptation.psi", 3.0, 2.0, "linear")


def test_default_space_is_one_gain_per_group_and_psi(base_file):
    scenario = load(str(base_file))
    space = default_space(scenario, "adaptive")
    # Oracle: the augmented simple model's equal columns (eq 3.29) and its own gravity column.
    assert [f.key for f in space.free] == ["adaptation.gamma[Izz1+Iyy2+m1*Lc1^2]", "adaptation.gamma[m2+m3]",
                                            "adaptation.gamma[theta_g]", "adaptation.psi"]
    assert (space.free[1].low, space.free[1].high) == pytest.approx((0.1 * 2e5, 100 * 2e5))
    with pytest.raises(ConfigError, match=r"not adaptive"):
        default_space(scenario, "computed_torque")


def test_the_tuners_payload_change_is_the_schedules_change_of_the_plant_masses(base_file):
    from robotadapt.study.build import build_plant, build_schedule, true_payload_change

    scenario = load(str(base_file))
    plant = build_plant(scenario)
    # Oracle: the plant's link masses (parameters m_<link>) in the built schedule, before and after the event.
    schedule = build_schedule(scenario, plant)
    masses = [i for i, name in enumerate(plant.parameter_names) if name.startswith("m_")]
    values = np.asarray(schedule.values)
    assert true_payload_change(scenario) == pytest.approx(float(np.sum(values[1, masses] - values[0, masses])))
    assert true_payload_change(scenario) == pytest.approx(60.0 - 10.0)   # the event's 60 kg less the 10 kg hand


@pytest.mark.slow  # the quick variant: about 70 s on the shared 2-core machine (load 8), mostly tracing
def test_gradient_equals_central_differences_on_a_short_simple_plant_run(tmp_path):
    # The quick variant: the RP plant (no constraint to differentiate through), 40 samples, the
    # stacked layout (the quickest to compile), two free numbers; the oracle is the same.
    text = (BASE.replace('model = "sam-complex"', 'model = "sam-simple"', 1).replace("duration = 0.3", "duration = 0.04")
            .replace("time = 0.15", "time = 0.02").replace("payload_window = 0.05", "payload_window = 0.01"))
    path = tmp_path / "short.toml"
    path.write_text(text)
    data = expand(*locate(str(path)))
    space = Space("adaptive", (Free("adaptation.gamma[m2+m3]", 1e4, 1e7), Free("adaptation.psi", 1.0, 8.0)))
    factory = ObjectiveFactory(error_scale=1e-4, baseline_roughness=(5.0, 5.0), payload_change=50.0,
                               payload_tolerance=0.1, roughness_factor=3.0, bound_limit=0.05)
    u = np.array([0.55, 0.6])
    evaluator = Evaluator(data, "short", space, factory, space.values(u), layout="stacked")
    value, grad, metrics = evaluator(u)
    assert np.isfinite(value) and metrics["status"] == 0 and np.all(grad != 0)
    h = 1e-5
    differences = [(evaluator(u + h * e)[0] - evaluator(u - h * e)[0]) / (2 * h) for e in np.eye(2)]
    np.testing.assert_allclose(grad, differences, rtol=1e-5, atol=1e-6 * np.max(np.abs(grad)))


@pytest.mark.slow  # compiles the differentiated run of the scalar layout (a few minutes on 2 cores)
def test_gradient_equals_central_differences(base_file):
    data = expand(*locate(str(base_file)))
    space = Space("adaptive", (Free("adaptation.gamma[m2+m3]", 1e4, 1e7), Free("adaptation.gamma[theta_g]", 1e3, 1e6),
                               Free("adaptation.psi", 1.0, 8.0)))
    factory = ObjectiveFactory(error_scale=0.01, baseline_roughness=(5.0, 5.0), payload_change=50.0,
                               payload_tolerance=0.1, roughness_factor=3.0, bound_limit=0.05)
    u = np.array([0.55, 0.4, 0.6])
    evaluator = Evaluator(data, "tune-test", space, factory, space.values(u))
    value, grad, metrics = evaluator(u)
    assert np.isfinite(value) and metrics["status"] == 0
    h = 1e-5
    differences = []
    for i in range(space.dimension):
        step = np.zeros_like(u)
        step[i] = h
        differences.append((evaluator(u + step)[0] - evaluator(u - step)[0]) / (2 * h))
    relative = np.abs(np.asarray(differences) - grad) / np.max(np.abs(grad))
    print(f"gradient {grad.tolist()} central differences {differences} relative {relative.tolist()}")
    assert np.all(relative <= 1e-4)
    # The affine controller map is the scenario's own controller at another point.
    from robotadapt.sweep.engine import _pieces
    from robotadapt.sweep.spec import expand_overrides, resolve_keys

    other = space.values(np.array([0.2, 0.9, 0.3]))
    targets = resolve_keys(space.keys, data, parse(data))
    scenario = parse(apply_overrides(data, expand_overrides(space.overrides(other), targets)))
    built = _pieces(scenario, scenario.controllers[1])[0].controller
    mapped = evaluator.controller(other)
    np.testing.assert_allclose(np.asarray(mapped.law.gamma), np.asarray(built.law.gamma), rtol=1e-12)
    np.testing.assert_allclose(np.asarray(mapped.psi), np.asarray(built.psi), rtol=1e-12)


@pytest.mark.slow  # a whole tune: a sweep, the differentiated run, figures and a `robotadapt run`
def test_tune_writes_a_best_point_that_run_reproduces(base_file, tmp_path):
    out = tmp_path / "tune"
    status = cli.main(["tune", str(base_file), "--controller", "adaptive", "--out", str(out), "--budget", "8",
                       "--starts", "1", "--steps", "2", "--free", "adaptation.gamma[m2+m3]=1e4:1e7",
                       "--free", "adaptation.psi=1:8", "--roughness-factor", "50", "--payload-tolerance", "100",
                       "--bound-limit", "1", "--no-progress", "--quiet"])
    assert status == 0
    for name in ("points.parquet", "points.csv", "best.toml", "tune.json", "search.json", "pareto.png",
                 "timeseries.png"):
        assert (out / name).is_file(), name
    table = pd.read_parquet(out / "points.parquet")
    assert set(table["stage"]) >= {"global", "default", "local"} and (table["stage"] == "global").sum() == 8
    best = json.loads((out / "tune.json").read_text())["best"]
    assert best["stage"] == "rounded"       # the reported point is the rounded one best.toml carries
    record = json.loads((out / "search.json").read_text())
    assert record["best_feasible"]["metrics"]["max_cartesian_error_m"] == best["max_cartesian_error_m"]
    assert record["evaluated"] == len(table) and record["command"].startswith("robotadapt tune ")
    # Oracle: `robotadapt run` of best.toml, through the loader, the runner and the single-run simulator.
    assert cli.main(["run", str(out / "best.toml"), "--out", str(tmp_path / "run"), "--no-report", "--no-progress",
                     "--quiet"]) == 0
    metrics = json.loads((tmp_path / "run" / "metrics.json").read_text())
    runs = metrics["runs"] if "runs" in metrics else metrics
    entry = runs["adaptive"] if "adaptive" in runs else next(v for k, v in runs.items() if "adaptive" in k)
    assert entry["max_cartesian_error_m"] == pytest.approx(best["max_cartesian_error_m"], rel=1e-9)
    # Resuming does no new run: the same best point.
    status = cli.main(["tune", str(base_file), "--controller", "adaptive", "--out", str(out), "--budget", "8",
                       "--starts", "1", "--steps", "2", "--free", "adaptation.gamma[m2+m3]=1e4:1e7",
                       "--free", "adaptation.psi=1:8", "--roughness-factor", "50", "--payload-tolerance", "100",
                       "--bound-limit", "1", "--no-progress", "--quiet",
                       "--no-figures"])
    assert status == 0
    assert json.loads((out / "tune.json").read_text())["best"]["max_cartesian_error_m"] == \
        best["max_cartesian_error_m"]
