"""The study (run, metrics, output), the pipeline, the SAM gravity basis, the best fit and the thesis claims.

Oracles: the constrained plant's gravity force from Newton-Euler (``gravity_vector``) and the
closed form of thesis-notes §5 for the gravity basis; exact model matching (computed torque
with the plant's own model tracks with zero error) for the runner; an exactly representable
plant for the least-squares fit; hand-built estimate series for the payload change; NumPy
formulas written here for the new per-run metrics (roughness, estimate range, time at a bound). The
full-length thesis checks are in the ``slow`` group.
"""

from __future__ import annotations

import dataclasses
import json
import math
import tomllib
from types import SimpleNamespace

import equinox as eqx
import jax.numpy as jnp
import numpy as np
import pytest

import robotadapt as ra
from robotadapt import config, pipeline, sam
from robotadapt import study as runner
from robotadapt.sam import _claims as claim_rules
from robotadapt.sam._gravity import augmented_simple_model, sam_gravity_basis, sam_gravity_parameter
from robotadapt.sim.result import SimulationResult
from robotadapt.study.records import RunRecord

X = np.linspace(0.3, 2.0, 18)

gravity_vector = eqx.filter_jit(ra.gravity_vector)  # eager calls of the constrained model are slow
mass_matrix = eqx.filter_jit(ra.mass_matrix)
regressor = eqx.filter_jit(ra.regressor)


@eqx.filter_jit
def basis_values(term, q):
    return term.function(q, jnp.zeros_like(q))


def _closed_form_f_a(x, R, Z, g):
    """f_A = g c2 J_x2 with J_x2 = c23 / (R s3) (eq 2.31) from the elbow-up IK of eq 2.26."""
    S = np.sqrt(x**2 + Z**2)
    a = np.arccos(S / (2 * R))
    theta2 = 1.5 * np.pi + np.arctan(x / Z) + a
    theta3 = -2 * a
    return g * np.cos(theta2) * np.cos(theta2 + theta3) / (R * np.sin(theta3))


# ------------------------------------------------------------------------------------------
# the gravity basis


@pytest.mark.parametrize("R, Z", [(1.5, 1.372), (1.372, 1.372), (1.7, 1.2)])
def test_gravity_basis_is_the_plants_gravity(R, Z, rng):
    for _ in range(3):
        params = {**sam.TABLE_4_1_TRUE, "m1": rng.uniform(20, 150), "m2": rng.uniform(10, 100),
                  "m3": rng.uniform(0, 300), "Lc1": rng.uniform(0.2, R), "Lc2": rng.uniform(0.2, R)}
        plant = sam.complex_model(params, R=R, Z=Z)
        q = jnp.stack([jnp.zeros_like(X), jnp.asarray(X)], axis=-1)
        gravity = np.asarray(gravity_vector(plant, q))
        basis = np.asarray(basis_values(sam_gravity_basis(R, Z), q))
        theta_g = params["m1"] * params["Lc1"] + params["m2"] * (R - params["Lc2"])  # thesis-notes §5
        assert sam_gravity_parameter(params, R, Z) == pytest.approx(theta_g, rel=1e-12)
        assert np.abs(gravity[:, 0]).max() < 1e-9
        np.testing.assert_allclose(theta_g * basis, gravity[:, 1], rtol=1e-10, atol=1e-9)
    np.testing.assert_allclose(basis, _closed_form_f_a(X, R, Z, 9.81), rtol=1e-10)


def test_gravity_basis_values_of_the_notes():
    # thesis-notes §5: about +518 N at x = 0.5 m, +243 N at 1.0 m, -239 N at 2.0 m for Table 4.1 true.
    q = jnp.array([[0.0, 0.5], [0.0, 1.0], [0.0, 2.0]])
    force = sam_gravity_parameter(sam.TABLE_4_1_TRUE) * np.asarray(basis_values(sam_gravity_basis(), q))
    np.testing.assert_allclose(force, [518.3, 243.4, -239.2], atol=0.1)
    assert sam_gravity_parameter(sam.TABLE_4_1_TRUE) == pytest.approx(89.3 * 0.6 + 67.7 * 0.75)


def test_elbow_down_branch_has_the_same_identity():
    plant = sam.complex_model(sam.TABLE_4_1_TRUE, branch="elbow_down")
    q = jnp.stack([jnp.zeros(5), jnp.linspace(0.5, 1.8, 5)], axis=-1)
    basis = basis_values(sam_gravity_basis(branch="elbow_down"), q)
    np.testing.assert_allclose(sam_gravity_parameter(sam.TABLE_4_1_TRUE) * np.asarray(basis),
                               np.asarray(gravity_vector(plant, q))[:, 1], rtol=1e-10)


def test_augmented_model_adds_one_gravity_column():
    model = augmented_simple_model(sam.TABLE_4_2_ESTIMATED, gravity_nominal=84.0)
    simple = sam.simple_parameter_model(sam.TABLE_4_2_ESTIMATED)
    q, qd, qdd = jnp.array([0.2, 1.1]), jnp.array([0.3, -0.2]), jnp.array([0.5, 0.4])
    y = np.asarray(regressor(model, q, qd, qdd))
    np.testing.assert_allclose(y[:, :4], np.asarray(regressor(simple, q, qd, qdd)), atol=1e-12)
    np.testing.assert_allclose(y[:, 4], [0.0, _closed_form_f_a(1.1, 1.5, 1.372, 9.81)], rtol=1e-10)
    np.testing.assert_allclose(gravity_vector(model, q), [0.0, 84.0 * y[1, 4]], rtol=1e-10)
    np.testing.assert_allclose(mass_matrix(model, q), mass_matrix(simple, q))


# ------------------------------------------------------------------------------------------
# least-squares best fit


def _motion(t):
    q = np.stack([0.3 * np.sin(1.3 * t), 1.1 + 0.4 * np.sin(0.7 * t + 0.3)], axis=-1)
    qd = np.stack([0.39 * np.cos(1.3 * t), 0.28 * np.cos(0.7 * t + 0.3)], axis=-1)
    qdd = np.stack([-0.507 * np.sin(1.3 * t), -0.196 * np.sin(0.7 * t + 0.3)], axis=-1)
    return SimpleNamespace(t=t, q=q, qd=qd, qdd=qdd)


def test_best_fit_recovers_an_exactly_representable_plant():
    # The RP chain with Table 4.1 true values is exactly the simple model at P_true: the fit's
    # identifiable combinations are Izz1+Iyy2+m1*Lc1^2 = 80 + 89.3*0.36 and m2+m3 = 77.7.
    plant = sam.simple_chain(sam.TABLE_4_1_TRUE)
    model = sam.simple_parameter_model(sam.TABLE_4_1_ESTIMATED)
    combinations = runner.identifiable_combinations("sam-simple", model.parameter_names)
    fit = runner.best_fit(model, plant, None, _motion(np.linspace(0.0, 8.0, 400)), combinations, stride=1)
    assert fit["rank"] == 2
    assert fit["combinations"]["Izz1+Iyy2+m1*Lc1^2"] == pytest.approx(80.0 + 89.3 * 0.36, rel=1e-9)
    assert fit["combinations"]["m2+m3"] == pytest.approx(77.7, rel=1e-9)
    assert max(fit["rms_residual"].values()) < 1e-8
    # Minimum norm splits equal columns equally.
    assert fit["parameters"]["m2"] == pytest.approx(fit["parameters"]["m3"])


def test_best_fit_gravity_parameter_of_a_resting_plant():
    plant = sam.complex_model(sam.TABLE_4_1_TRUE)
    model = augmented_simple_model(sam.TABLE_4_1_ESTIMATED, gravity_nominal=0.0)
    t = np.linspace(0.0, 1.0, 20)
    still = SimpleNamespace(t=t, q=np.stack([np.zeros(20), np.linspace(0.5, 1.9, 20)], -1),
                            qd=np.zeros((20, 2)), qdd=np.zeros((20, 2)))
    fit = runner.best_fit(model, plant, None, still, stride=1)   # each parameter alone: theta_g has its own column
    assert fit["combinations"]["theta_g"] == pytest.approx(sam_gravity_parameter(sam.TABLE_4_1_TRUE), rel=1e-9)


# ------------------------------------------------------------------------------------------
# payload-change estimate and claims


def _result_with_estimates(t, combined):
    n = t.shape[0]
    zeros = np.zeros((n, 2))
    estimates = np.stack([np.zeros(n), np.zeros(n), combined / 2, combined / 2], axis=-1)
    return SimulationResult(t=jnp.asarray(t), q=zeros, qd=zeros, qdd=zeros, q_desired=zeros, qd_desired=zeros,
                            qdd_desired=zeros, tau=zeros, estimates=jnp.asarray(estimates), status=jnp.asarray(0),
                            failure_time=jnp.asarray(np.nan), failure_q=np.zeros(2), failure_qd=np.zeros(2),
                            coordinate_names=("theta1", "x"), parameter_names=sam.SIMPLE_PARAMETER_NAMES)


def test_payload_change_across_two_events():
    scenario = config.load("thesis-case3", {"simulation.duration": 6.0})
    scenario = config.parse(
        {**scenario.to_dict(), "events": [{"time": 2.0, "mass": 225.0}, {"time": 4.0, "mass": 100.0}]})
    t = np.arange(0, 6001) * 1e-3
    combined = np.where(t < 2.0, 50.0, np.where(t < 4.0, 265.0, 150.0))
    spec = next(c for c in scenario.controllers if c.name == "adaptive")
    metrics = dataclasses.replace(runner.metrics_for(scenario, spec), cartesian=False)
    schedule = runner.build_schedule(scenario, runner.build_plant(scenario))
    values = metrics.nested(_result_with_estimates(t, combined), None, schedule)
    assert [float(v) for v in values["payload_change_estimates_kg"]] == pytest.approx([215.0, -115.0])
    assert float(values["payload_change_estimate_kg"]) == pytest.approx(215.0)
    row = metrics(_result_with_estimates(t, combined), None, schedule)
    assert float(row["payload_change_estimates_kg_1"]) == pytest.approx(-115.0)


def _record(name, metrics):
    return RunRecord(name=name, controller_kind="", plant=None, schedule=None, controller=None, result=None,
                     metrics={"status": "completed", **metrics})


def test_claim_verdict_rules():
    scenario = config.load("thesis-case3-balanced")
    runs = {"computed_torque": _record("computed_torque", {"max_cartesian_error_m": 0.5,
                                                           "max_abs_error": {"theta1": 0.1, "x": 0.5}}),
            "adaptive": _record("adaptive", {"max_cartesian_error_m": 0.004, "max_abs_error": {"theta1": 1e-3,
                                                                                                 "x": 4e-3},
                                             "payload_change_estimate_kg": 220.0}),
            "adaptive_augmented": RunRecord("adaptive_augmented", "", None, None, None, None,
                                            {"status": "failed", "error": "diverged"})}
    found = claim_rules.scenario_claims(scenario, runs, search=lambda scenario, run: None)
    claims = {(c["run"], c["statement"], c["verdict"]) for c in found}
    assert ("computed_torque", "computed-torque errors as high as one-half a meter", "reproduced") in claims
    assert ("adaptive", "adaptive joint error roughly 100 times better than computed torque", "reproduced") in claims
    assert ("adaptive", "combined change in m2 and m3 roughly 215 kg", "reproduced") in claims
    assert ("adaptive_augmented", "combined change in m2 and m3 roughly 215 kg", "not reproduced") in claims
    failed = next(c for c in found if c["run"] == "adaptive_augmented" and c["statement"].startswith("adaptive joint"))
    assert failed["verdict"] == "not reproduced" and "diverged" in failed["explanation"]
    assert claim_rules.factor_verdict(math.inf, 10.0) == "not reproduced"


# ------------------------------------------------------------------------------------------
# end to end on a small scenario

TINY = """
[scenario]
name = "tiny"
description = "Computed torque with the plant's own model: exact model matching."

[plant]
model = "sam-simple"
parameter_set = "table-4.1-true"

[reference]
kind = "sinusoids"
amplitude = [0.2, 0.3]
frequency = [0.5, 0.4]
offset = [0.0, 1.0]

[simulation]
duration = 0.5
dt = 0.005

[[events]]
time = 0.25
mass = 50.0

[[controllers]]
name = "matched"
kind = "computed_torque"
model = "sam-simple"
parameter_set = "table-4.1-true"
[controllers.gains]
kp = 36.0
kv = 12.0

[outputs]
report = false
"""


@pytest.fixture(scope="module")
def tiny_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("tiny")
    (out / "metrics.json").write_text('{"stale": true}')
    data = tomllib.loads(TINY)
    data["events"] = []
    scenario = config.parse(data, "tiny")
    steps = []
    summary = pipeline.run_to_directory(scenario, out, progress=lambda d, t, label: steps.append((d, t)))
    return out, scenario, summary, steps


def test_matched_model_error_is_the_sample_and_hold_error(tiny_run, tmp_path):
    out, scenario, summary, steps = tiny_run
    assert summary.ok and steps == [(0, 1), (1, 1)]
    coarse = summary.outputs[0].runs["matched"].metrics
    # Exact model matching: in continuous time e'' + kv e' + kp e = 0 from e(0) = 0 keeps e = 0; what is
    # left is the zero-order hold's error, first order in the sample period: halving dt halves it.
    finer = config.parse({**scenario.to_dict(), "simulation": {**scenario.to_dict()["simulation"], "dt": 0.0025}})
    fine = runner.run_scenario(finer).runs["matched"].metrics
    for name in ("q1", "q2"):
        assert coarse["max_abs_error"][name] < 1e-3
        assert 1.7 < coarse["max_abs_error"][name] / fine["max_abs_error"][name] < 2.3
    assert 1.7 < coarse["max_cartesian_error_m"] / fine["max_cartesian_error_m"] < 2.3


def test_output_directory_layout_and_metrics_format(tiny_run):
    out, scenario, summary, _ = tiny_run
    metrics = json.loads((out / "metrics.json").read_text())
    assert metrics["scenario"] == "tiny" and metrics["status"] == "completed" and "stale" not in metrics
    entry = metrics["runs"]["matched"]
    assert entry["controller"] == "computed_torque"
    assert set(entry["max_abs_error"]) == set(entry["rms_error"]) == {"q1", "q2"}
    assert isinstance(entry["max_cartesian_error_m"], float)
    assert config.load(out / "scenario.toml") == scenario
    csv = np.genfromtxt(out / "timeseries" / "tiny" / "matched.csv", delimiter=",", names=True)
    np.testing.assert_allclose(csv["t"], np.arange(101) * 0.005, atol=1e-12)
    assert (out / "timeseries" / "tiny" / "matched.nc").stat().st_size > 0
    assert summary.files[-1] == out / "metrics.json"
    assert not list(out.rglob("*.partial"))


def test_failed_run_is_recorded_and_writes_no_timeseries(tmp_path):
    data = tomllib.loads(TINY)
    data["simulation"]["divergence_bound"] = 0.5  # |x| = 1 exceeds it at the first step
    data["controllers"].append({**data["controllers"][0], "name": "also"})
    summary = pipeline.run_to_directory(config.parse(data, "tiny"), tmp_path)
    assert not summary.ok and len(summary.failures) == 2
    metrics = json.loads((tmp_path / "metrics.json").read_text())
    assert metrics["status"] == "failed" and metrics["failed_runs"] == ["matched", "also"]
    entry = metrics["runs"]["matched"]
    assert entry["status"] == "failed" and "divergence bound" in entry["reason"] and entry["failure_time_s"] > 0
    assert not (tmp_path / "timeseries").exists()


def test_payload_event_metrics_on_an_adaptive_run(tmp_path):
    data = tomllib.loads(TINY)
    data["controllers"] = [{"name": "adaptive", "kind": "spong_ortega", "model": "sam-simple",
                            "parameter_set": "table-4.1-true", "gains": {"kp": 36.0, "kv": 12.0},
                            "adaptation": {"gamma": [1e3, 1e3, 1e4, 1e4], "regressor_signals": "desired"}}]
    data["analysis"] = {"payload_window": 0.1}
    summary = pipeline.run_to_directory(config.parse(data, "tiny"), tmp_path)
    entry = json.loads((tmp_path / "metrics.json").read_text())["runs"]["adaptive"]
    assert summary.ok and set(entry["final_parameters"]) == set(sam.SIMPLE_PARAMETER_NAMES)
    result = summary.outputs[0].runs["adaptive"].result
    # Oracle: the same windows read off the estimate series directly.
    t, combined = np.asarray(result.t), np.asarray(result.estimates)[:, 2:].sum(axis=1)
    expected = combined[t >= t[-1] - 0.1].mean() - combined[(t >= 0.15) & (t < 0.25)].mean()
    assert entry["payload_change_estimate_kg"] == pytest.approx(expected, rel=1e-12)
    assert entry["initial_parameters"]["m2"] == 67.7


def test_new_run_metrics_and_the_computed_torque_baseline(tmp_path):
    data = tomllib.loads(TINY)
    data["controllers"][0]["parameter_set"] = "table-4.1-estimated"
    data["controllers"].append({"name": "adaptive", "kind": "spong_ortega", "model": "sam-simple",
                                "parameter_set": "table-4.1-estimated", "gains": {"kp": 36.0, "kv": 12.0},
                                "adaptation": {"gamma": [1e3, 1e3, 1e5, 1e5], "regressor_signals": "desired",
                                               "lower": [0.0, 0.0, 60.0, 9.0], "upper": [1e3, 1e3, 1e3, 12.0]}})
    scenario = config.parse(data, "tiny")
    output = runner.run_scenario(scenario)
    adaptive, ct = output.runs["adaptive"], output.runs["matched"]
    entry, result = adaptive.metrics, adaptive.result
    # Oracles: the definitions written out in NumPy on the run's time series.
    tau, estimates = np.asarray(result.tau), np.asarray(result.estimates)
    roughness = np.sqrt(np.mean(np.diff(tau, axis=0) ** 2, axis=0))
    assert [entry["torque_roughness"][n] for n in ("q1", "q2")] == pytest.approx(roughness, rel=1e-12)
    names = result.parameter_names
    assert [entry["estimate_min"][n] for n in names] == pytest.approx(estimates.min(axis=0), rel=1e-15)
    assert [entry["estimate_max"][n] for n in names] == pytest.approx(estimates.max(axis=0), rel=1e-15)
    lower, upper = np.array([0.0, 0.0, 60.0, 9.0]), np.array([1e3, 1e3, 1e3, 12.0])
    at_bound = ((estimates <= lower) | (estimates >= upper)).mean(axis=0)
    assert [entry["fraction_at_bound"][n] for n in names] == pytest.approx(at_bound, abs=1e-15)
    assert 0.0 < entry["fraction_at_bound"]["m3"]    # the m3 estimate reaches its upper bound of 12 kg
    baseline = entry["computed_torque_baseline"]
    assert baseline["run"] == "matched"
    assert baseline["error_ratio"] == pytest.approx(ct.metrics["max_cartesian_error_m"] / entry["max_cartesian_error_m"],
                                                    rel=1e-15)
    assert "computed_torque_baseline" not in ct.metrics
    # One key schema: the sweep's row of the same run is the entry flattened.
    spec = scenario.controllers[1]
    row = runner.metrics_for(scenario, spec)(result, adaptive.plant, adaptive.schedule)
    flat = runner.flatten_metrics({key: value for key, value in entry.items()
                                   if key not in ("controller", "model", "status", "wall_time_s",
                                                  "computed_torque_baseline", "link_mass_pose_change_kg")})
    assert set(flat) <= set(row), set(flat) - set(row)
    for key, value in flat.items():
        assert float(row[key]) == pytest.approx(value, rel=1e-12, abs=1e-300), key


def test_payload_combination_comes_from_the_registry_or_the_payload_link():
    case3 = config.load("thesis-case3")
    spec = next(c for c in case3.controllers if c.name == "adaptive_augmented")
    assert runner.payload_weights(case3, spec) == {"m2": 1.0, "m3": 1.0}
    ur5 = config.load("ur5-payload")
    adaptive = next(c for c in ur5.controllers if c.adaptation is not None)
    weights = runner.payload_weights(ur5, adaptive)
    link = ur5.plant.link_names[-1]
    assert weights == ({f"m_{link}": 1.0} if f"m_{link}" in adaptive.parameter_names else {})


# ------------------------------------------------------------------------------------------
# built-ins

SHORT = {"simulation.duration": 0.6}


@pytest.fixture(scope="module")
def short_thesis(tmp_path_factory):
    """Every built-in, 0.6 s long (the payload step moved to 0.3 s), run once for the fast tests."""
    out = tmp_path_factory.mktemp("thesis")
    suite = config.load("thesis")
    short = []
    for scenario in suite.scenarios:
        events = {"events[0].time": 0.3} if scenario.events else {}
        short.append(config.parse(scenario.to_dict(), scenario.source, {**SHORT, **events}))
    suite = config.Suite(suite.name, suite.description, tuple(short))
    return out, pipeline.run_to_directory(suite, out, report=False)


def test_every_builtin_runs_short(short_thesis):
    out, summary = short_thesis
    assert summary.ok, summary.failures
    top = json.loads((out / "metrics.json").read_text())
    assert top["scenario"] == "thesis" and top["status"] == "completed"
    # every built-in but the suite, ur5-payload (beyond the thesis: tests/test_scenarios_any_robot.py) and the
    # noise-robustness study (tests/test_noise_robustness.py)
    assert set(top["scenarios"]) == {n for n in config.builtin_names()
                                     if n not in ("thesis", "ur5-payload", "noise-robustness")}
    for name, document in top["scenarios"].items():
        assert json.loads((out / name / "metrics.json").read_text()) == document
        assert config.load(out / name / "scenario.toml").name == name
    case3 = top["scenarios"]["thesis-case3"]["runs"]
    assert set(case3) == {"computed_torque", "computed_torque_augmented", "adaptive", "adaptive_augmented"}
    assert "payload_change_estimate_kg" in case3["adaptive"] and "final_parameters" in case3["adaptive_augmented"]
    assert "payload_change_estimate_kg" not in case3["computed_torque"]
    assert "best_fit" in top["scenarios"]["thesis-case1"]["runs"]["adaptive"]
    comparison = next(o for o in summary.outputs if o.name == "model-comparison")
    assert set(comparison.extras["model_comparison"]["simple"]) == {"M", "V", "G"}
    # The simple model has no gravity; the complex plant's G_2 is theta_g f_A(x).
    assert np.abs(comparison.extras["model_comparison"]["simple"]["G"]).max() < 1e-9
    assert top["scenarios"]["model-comparison"]["model_comparison"]["G2"]["max_abs_complex"] > 100.0
    mismatch = next(o for o in summary.outputs if o.name == "thesis-mismatch")
    assert mismatch.extras["sections"] and "summary" in top["scenarios"]["thesis-mismatch"]


# ------------------------------------------------------------------------------------------
# full length: the physics (slow)


@pytest.fixture(scope="module")
def full_thesis(tmp_path_factory):
    out = tmp_path_factory.mktemp("thesis-full")
    summary = pipeline.run_to_directory(config.load("thesis"), out)
    return out, summary, {o.name: o for o in summary.outputs}


def _runs(outputs, name):
    return {key: run.metrics for key, run in outputs[name].runs.items()}


@pytest.mark.slow
def test_full_thesis_runs_and_reports(full_thesis):
    out, summary, _ = full_thesis
    assert summary.ok, summary.failures
    assert json.loads((out / "metrics.json").read_text())["status"] == "completed"


@pytest.mark.slow
def test_balanced_case3_physics(full_thesis):
    # The push profile ends the pull-back where the payload was picked up (docs/scenarios.md), so the
    # links' own effective mass in x is the same in both estimate windows and the raw payload-change
    # estimate needs no pose correction.
    runs = _runs(full_thesis[2], "thesis-case3-balanced")
    ct = runs["computed_torque"]["max_cartesian_error_m"]
    assert ct == pytest.approx(runs["computed_torque_augmented"]["max_cartesian_error_m"], rel=1e-9)  # theta_g = 0
    for name in ("adaptive", "adaptive_augmented"):
        assert runs[name]["max_cartesian_error_m"] < ct / 10.0
        assert abs(runs[name]["link_mass_pose_change_kg"]["change_kg"]) < 1.0
        assert runs[name]["payload_change_estimate_kg"] == pytest.approx(215.0, rel=0.10)


@pytest.mark.slow
def test_as_derived_case3_physics(full_thesis):
    # Computed torque with the Table 4.2 model swings the hand by decimetres (the thesis: "as high as
    # one-half a meter" on its deeper pull-back); the tuned augmented law is the issue's >= 40x better
    # with the raw payload change within 10 % of 215 kg; without the gravity column nothing identifies it.
    runs = _runs(full_thesis[2], "thesis-case3")
    ct = runs["computed_torque"]["max_cartesian_error_m"]
    augmented = runs["adaptive_augmented"]["max_cartesian_error_m"]
    assert 0.2 < ct < 0.6
    assert augmented < runs["adaptive"]["max_cartesian_error_m"] / 4.0
    assert augmented < ct / 40.0
    assert augmented < runs["computed_torque_augmented"]["max_cartesian_error_m"] / 3.0
    assert runs["adaptive_augmented"]["payload_change_estimate_kg"] == pytest.approx(215.0, rel=0.10)
    assert abs(runs["adaptive"]["payload_change_estimate_kg"] - 215.0) > 50.0  # no gravity term: no identification


@pytest.mark.slow
def test_as_derived_case2_identifies_the_gravity_parameter(full_thesis):
    runs = _runs(full_thesis[2], "thesis-case2")
    theta_g = runs["adaptive_augmented"]["final_parameters"]["theta_g"]
    assert theta_g == pytest.approx(89.3 * 0.6 + 67.7 * (1.5 - 0.75), rel=0.05)
    assert runs["adaptive_augmented"]["max_cartesian_error_m"] < runs["adaptive"]["max_cartesian_error_m"] / 4.0


@pytest.mark.slow
@pytest.mark.parametrize("name", ["thesis-case1", "thesis-case1-balanced"])
def test_case1_estimates_move_towards_the_best_fit(full_thesis, name):
    for run, fit in full_thesis[2][name].extras["best_fit"].items():
        keys = ["Izz1+Iyy2+m1*Lc1^2"] + (["theta_g"] if name == "thesis-case1" and run == "adaptive_augmented" else [])
        for key in keys:
            before = abs(fit["initial_combinations"][key] - fit["combinations"][key])
            after = abs(fit["final_combinations"][key] - fit["combinations"][key])
            assert after < 0.3 * before, (run, key, fit)
