"""The thesis claims (robotadapt.sam._claims) and the report's claim table and layout rules, on synthetic data.

No simulation runs here: claims are judged on run records with hand-typed metrics and on
search records written with the tuner's own writer (robotadapt.tune._record), figures are
built from small arrays. Oracles: the verdict rules as documented (a value within 10 %, a
factor within x1.25 either way, a trend's shares at most one half) probed just inside and
just outside each boundary; window means and running maxima computed here by brute force;
the figure grids inspected through matplotlib's own axes.
"""

from __future__ import annotations

import json
import re
from types import SimpleNamespace

import numpy as np
import pytest

from robotadapt import config
from robotadapt.report import data as report_data
from robotadapt.report import document, figures, writer
from robotadapt.sam import _claims as claims
from robotadapt.sam import _figures as thesis_figures
from robotadapt.study import Claim, RunRecord, ScenarioOutput
from robotadapt.tune import _record

INSIDE, OUTSIDE = 1 - 1e-9, 1 + 1e-9
"""Relative nudges just inside and just outside a boundary."""

CT_ERROR, CT_GRAVITY_ERROR = 0.5, 0.2


def run_record(name, model="sam-simple", result=None, **metrics):
    return RunRecord(name, "", None, None, None, result, {"status": "completed", "model": model, **metrics})


def case3_runs(adaptive_error=0.05, augmented_error=0.004, payload=(63.0, 230.0)):
    return {
        "computed_torque": run_record("computed_torque", max_cartesian_error_m=CT_ERROR,
                                      max_abs_error={"theta1": 0.04, "x": 0.5}),
        "computed_torque_augmented": run_record("computed_torque_augmented", "sam-simple-augmented",
                                                max_cartesian_error_m=CT_GRAVITY_ERROR,
                                                max_abs_error={"theta1": 0.04, "x": 0.2}),
        "adaptive": run_record("adaptive", max_cartesian_error_m=adaptive_error,
                               max_abs_error={"theta1": 0.01, "x": adaptive_error},
                               payload_change_estimate_kg=payload[0]),
        "adaptive_augmented": run_record("adaptive_augmented", "sam-simple-augmented",
                                         max_cartesian_error_m=augmented_error,
                                         max_abs_error={"theta1": 0.001, "x": augmented_error},
                                         payload_change_estimate_kg=payload[1]),
    }


def point(error, payload=None, **extra):
    return {"overrides": {"controllers[3].adaptation.gamma[2]": 5.0e6}, "metrics": {
        "max_cartesian_error_m": error, "payload_change_estimate_kg": payload, **extra}}


def write_search(folder, scenario, controller, shipped_error, best, lowest, binding="payload_tolerance"):
    """A search record written and read back with the tuner's own writer and reader."""
    record = {"format": 1, "scenario": scenario, "controller": controller,
              "command": f"robotadapt tune {scenario} --controller {controller} --budget 64",
              "constraints": {"payload_tolerance": 0.1, "roughness_factor": 3.0}, "evaluated": 68, "feasible": 20,
              "wall_time_s": 891.0, "shipped": point(shipped_error), "best_feasible": best,
              "lowest_error_any": lowest, "binding_constraint": binding}
    _record.write_record(folder / f"{scenario}.{controller}.json", record)
    return lambda s, c: _record.shipped_search(s, c, folder)


def by_run(found, statement, settings=claims.SHIPPED):
    return {c["run"]: c for c in found if c["statement"].startswith(statement) and c["settings"] == settings}


# ------------------------------------------------------------------------------------------
# verdict rules at their boundaries


@pytest.mark.parametrize("claimed", [0.5, 215.0, 50.0])
def test_value_verdict_boundaries(claimed):
    for side in (-1, 1):
        edge = claimed * (1 + side * claims.VALUE_TOLERANCE)
        assert claims.value_verdict(edge * (INSIDE if side > 0 else OUTSIDE), claimed) == "reproduced"
        assert claims.value_verdict(edge * (OUTSIDE if side > 0 else INSIDE), claimed) == "not reproduced"
    assert claims.value_verdict(float("nan"), claimed) == "not reproduced"


@pytest.mark.parametrize("claimed", [10.0, 100.0])
def test_factor_verdict_boundaries(claimed):
    low, high = claimed / 1.25, claimed * 1.25     # the documented band
    assert claims.factor_verdict(low * OUTSIDE, claimed) == "reproduced"
    assert claims.factor_verdict(low * INSIDE, claimed) == "not reproduced"
    assert claims.factor_verdict(high * INSIDE, claimed) == "reproduced"
    assert claims.factor_verdict(high * OUTSIDE, claimed) == "exceeded"
    # merely better than computed torque is not reproduced (no "partly")
    assert claims.factor_verdict(2.0, claimed) == "not reproduced"
    for broken in (float("nan"), float("inf"), 0.5):
        assert claims.factor_verdict(broken, claimed) in ("not reproduced", "exceeded")
    assert claims.factor_verdict(float("inf"), claimed) == "not reproduced"


def test_trend_verdict_boundary():
    assert claims.trend_verdict([0.5, 0.1]) == "reproduced"
    assert claims.trend_verdict([0.5 * OUTSIDE, 0.1]) == "not reproduced"
    assert claims.trend_verdict([]) == "not reproduced"


def test_every_verdict_is_one_the_report_accepts():
    scenario = config.load("thesis-case3")
    for runs in (case3_runs(), case3_runs(0.004 / 2, 0.0039, (215.0, 215.0)), {}):
        for claim in claims.scenario_claims(scenario, runs, search=lambda s, c: None):
            assert claim["verdict"] in writer.VERDICTS
            assert set(claim) == {f.name for f in Claim.__dataclass_fields__.values()}


# ------------------------------------------------------------------------------------------
# per run: explanations, both baselines


def test_explanations_are_per_run_and_true_for_the_model():
    scenario = config.load("thesis-case3")
    found = claims.scenario_claims(scenario, case3_runs(), search=lambda s, c: None)
    factors = by_run(found, "adaptive joint error roughly 100 times")
    assert set(factors) == {"adaptive", "adaptive_augmented"}
    assert "has no gravity term" in factors["adaptive"]["explanation"]
    augmented = factors["adaptive_augmented"]["explanation"]
    assert "no gravity term" not in augmented and "theta_g f_A(x)" in augmented
    assert "104.4 kg m" in augmented   # the plant's own theta_g = m1 Lc1 + m2 (R - Lc2)
    payloads = by_run(found, "combined change in m2 and m3")
    assert "no gravity term" not in payloads["adaptive_augmented"]["explanation"]
    balanced = claims.scenario_claims(config.load("thesis-case3-balanced"), case3_runs(), search=lambda s, c: None)
    for claim in balanced:
        assert "G = 0" in claim["explanation"] and "no gravity term" not in claim["explanation"]


def test_factor_claims_quote_both_baselines():
    scenario = config.load("thesis-case3")
    found = by_run(claims.scenario_claims(scenario, case3_runs(augmented_error=0.003), search=lambda s, c: None),
                   "adaptive joint error roughly 100 times")
    text = found["adaptive_augmented"]["measured_value"]
    assert text.startswith(f"x{CT_ERROR / 0.003:.3g} vs computed torque")
    assert f"x{CT_GRAVITY_ERROR / 0.003:.3g} vs computed torque with the nominal gravity term" in text
    assert found["adaptive_augmented"]["verdict"] == "exceeded"     # x167 > x125
    assert found["adaptive_augmented"]["tolerance"] == "x80 to x125"
    assert "rests on the shipped gains only" in found["adaptive_augmented"]["explanation"]


def test_a_baseline_equal_to_computed_torque_is_said_so():
    runs = case3_runs()
    runs["computed_torque_augmented"] = run_record("computed_torque_augmented", "sam-simple-augmented",
                                                   max_cartesian_error_m=CT_ERROR)
    found = by_run(claims.scenario_claims(config.load("thesis-case3-balanced"), runs, search=lambda s, c: None),
                   "adaptive joint error roughly 100 times")
    assert "nominal gravity term has exactly the same error" in found["adaptive"]["measured_value"]


def test_case2_claims_name_their_runs():
    found = claims.scenario_claims(config.load("thesis-case2"), case3_runs(0.05, 0.1), search=lambda s, c: None)
    rows = by_run(found, "computed-torque error a factor of ten")
    assert set(rows) == {"adaptive", "adaptive_augmented"}
    assert rows["adaptive"]["verdict"] == "reproduced" and rows["adaptive"]["measured_value"].startswith("x10 ")
    assert rows["adaptive_augmented"]["verdict"] == "not reproduced"   # x5: better than CT, not x10


# ------------------------------------------------------------------------------------------
# judged twice: shipped settings and the tuner's best feasible point


def test_ratio_claim_is_judged_again_at_the_best_feasible_point(tmp_path):
    scenario = config.load("thesis-case3")
    runs = case3_runs(augmented_error=0.0421)
    best = point(CT_ERROR / 85.8, 232.4, torque_roughness_ratio=0.95, fraction_at_bound=0.031)
    lowest = dict(point(CT_ERROR / 156.0, 249.4), violated=["payload_tolerance"])
    search = write_search(tmp_path, "thesis-case3", "adaptive_augmented", 0.0421, best, lowest)
    found = claims.scenario_claims(scenario, runs, search=search)
    shipped = by_run(found, "adaptive joint error roughly 100 times")["adaptive_augmented"]
    tuned = by_run(found, "adaptive joint error roughly 100 times", claims.SEARCHED)["adaptive_augmented"]
    assert shipped["verdict"] == "not reproduced" and "rests on the shipped gains" not in shipped["explanation"]
    assert tuned["verdict"] == "reproduced" and tuned["measured_value"].startswith("x85.8 vs computed torque")
    assert tuned["link"].endswith("thesis-case3.adaptive_augmented.json")
    assert "controllers[3].adaptation.gamma[2] = 5e+06" in tuned["explanation"]
    assert "binding constraint: payload_tolerance" in tuned["explanation"]
    assert "constraints: payload_tolerance = 0.1, roughness_factor = 3" in tuned["explanation"]
    assert "x100 comes only by giving up payload_tolerance" in tuned["explanation"]
    assert "is reachable" not in tuned["explanation"]
    assert "+16.0% off the true 215 kg" in tuned["explanation"]
    assert "Warning" not in shipped["explanation"]
    payload = by_run(found, "combined change in m2 and m3", claims.SEARCHED)["adaptive_augmented"]
    assert payload["verdict"] == "reproduced" and payload["measured_value"].startswith("232.4 kg (+8.1%")
    # the other run has no record: one row, said so
    assert by_run(found, "adaptive joint error roughly 100 times", claims.SEARCHED).keys() == {"adaptive_augmented"}


@pytest.mark.parametrize("best_factor, best_payload, lowest_factor, expected", [
    (120.0, 225.0, 130.0, "So x100 is reachable within the search's constraints with an honest payload estimate"),
    (50.0, 225.0, 60.0, "No evaluated point reached x100"),
    (None, None, 60.0, "No point of this search is feasible"),
])
def test_what_the_search_says_about_x100(tmp_path, best_factor, best_payload, lowest_factor, expected):
    best = None if best_factor is None else point(CT_ERROR / best_factor, best_payload)
    lowest = dict(point(CT_ERROR / lowest_factor, 300.0), violated=["payload_tolerance"])
    search = write_search(tmp_path, "thesis-case3", "adaptive_augmented", 0.0421, best, lowest)
    found = claims.scenario_claims(config.load("thesis-case3"), case3_runs(augmented_error=0.0421), search=search)
    tuned = by_run(found, "adaptive joint error roughly 100 times", claims.SEARCHED)["adaptive_augmented"]
    assert expected in tuned["explanation"]
    if best_factor is None:
        assert tuned["verdict"] == "not reproduced" and tuned["measured_value"].startswith("n/a")
    else:
        assert tuned["verdict"] == claims.factor_verdict(best_factor, 100.0)


def test_shipped_settings_that_are_the_best_point_are_judged_once(tmp_path):
    best = point(0.0421, 217.1)
    search = write_search(tmp_path, "thesis-case3", "adaptive_augmented", 0.0421, best, None, binding=None)
    found = claims.scenario_claims(config.load("thesis-case3"), case3_runs(augmented_error=0.0421), search=search)
    for statement in ("adaptive joint error roughly 100 times", "combined change in m2 and m3"):
        rows = [c for c in found if c["run"] == "adaptive_augmented" and c["statement"].startswith(statement)]
        assert len(rows) == 1 and rows[0]["settings"] == claims.SHIPPED_IS_SEARCHED
        assert rows[0]["link"].endswith("thesis-case3.adaptive_augmented.json")
        assert "The shipped settings are the best feasible point" in rows[0]["explanation"]
    factor = next(c for c in found if c["run"] == "adaptive_augmented" and c["statement"].startswith("adaptive joint"))
    assert "no constraint binds" in factor["explanation"]
    assert factor["verdict"] == claims.factor_verdict(CT_ERROR / 0.0421, 100.0) == "not reproduced"


def test_a_stale_or_damaged_record_is_said(tmp_path, monkeypatch):
    scenario = config.load("thesis-case3")
    search = write_search(tmp_path, "thesis-case3", "adaptive_augmented", 0.03, point(0.01, 220.0), None)
    shipped = by_run(claims.scenario_claims(scenario, case3_runs(augmented_error=0.0421), search=search),
                     "adaptive joint error roughly 100 times")["adaptive_augmented"]
    assert "Warning: the search record is stale: its shipped point has max Cartesian error 0.03 m" in \
        shipped["explanation"]
    assert "baseline" not in shipped["explanation"].split("Warning")[1]
    record = _record.shipped_search("thesis-case3", "adaptive_augmented", tmp_path)
    record["shipped"]["metrics"]["max_cartesian_error_m"] = 0.0421
    record["baselines_max_cartesian_error_m"] = {"computed_torque": 0.545}
    shipped = by_run(claims.scenario_claims(scenario, case3_runs(augmented_error=0.0421), search=lambda s, c: record),
                     "adaptive joint error roughly 100 times")["adaptive_augmented"]
    assert "its computed-torque baseline has 0.545 m where this scenario's has 0.5 m" in shipped["explanation"]
    assert "shipped point" not in shipped["explanation"]
    # a damaged shipped file: the default reader turns the error into the claim's words
    damaged = tmp_path / "damaged"
    damaged.mkdir()
    (damaged / "thesis-case3.adaptive.json").write_text("{not json")
    monkeypatch.setattr(_record, "TUNED", damaged)
    found = claims.scenario_claims(scenario, case3_runs())
    row = by_run(found, "adaptive joint error roughly 100 times")["adaptive"]
    assert "could not be read" in row["explanation"] and "thesis-case3.adaptive.json" in row["explanation"]


# ------------------------------------------------------------------------------------------
# case 1: the final estimate is a window mean


def test_case1_final_estimate_is_the_mean_over_the_last_window():
    scenario = config.load("thesis-case1")
    names = ("Izz1+Iyy2", "m1*Lc1^2", "m2", "m3")
    t = np.arange(0, 2001) * 1e-3
    estimates = np.stack([100 + t, 30 + 0 * t, 20 + 10 * t, 20 + 10 * np.sin(40 * t)], axis=-1)
    result = SimpleNamespace(t=t, estimates=estimates, parameter_names=names)
    window = scenario.analysis.payload_window
    last = t >= t[-1] - window
    oracle = {"Izz1+Iyy2+m1*Lc1^2": np.mean(estimates[last, 0] + estimates[last, 1]),
              "m2+m3": np.mean(estimates[last, 2] + estimates[last, 3])}
    fit = {"combinations": {"Izz1+Iyy2+m1*Lc1^2": 130.0, "m2+m3": 50.0},
           "initial_combinations": {"Izz1+Iyy2+m1*Lc1^2": 130.0 - 50.0, "m2+m3": 40.0},
           "final_combinations": {"Izz1+Iyy2+m1*Lc1^2": 0.0, "m2+m3": 0.0}}   # the last sample: not used
    runs = {"adaptive": run_record("adaptive", result=result, best_fit=fit)}
    found = claims.scenario_claims(scenario, runs)
    for key, value in oracle.items():
        claim = next(c for c in found if c["statement"] == f"final estimate of {key}")
        assert claim["run"] == "adaptive"
        assert claim["measured_value"].startswith(f"{value:.4g} ")
        assert f"mean over the last {window:g} s" in claim["measured_value"]
    trend = next(c for c in found if c["statement"].startswith("estimates converge"))
    start = {"Izz1+Iyy2+m1*Lc1^2": 50.0, "m2+m3": 10.0}
    shares = {k: abs(oracle[k] - fit["combinations"][k]) / start[k] for k in start}
    assert trend["verdict"] == claims.trend_verdict(shares.values())
    assert f"m2+m3 {shares['m2+m3']:.2g}" in trend["measured_value"]


def test_final_estimates_and_window_against_brute_force():
    rng = np.random.default_rng(3)
    t = np.arange(0, 501) * 0.01
    estimates = rng.normal(size=(501, 3))
    result = SimpleNamespace(t=t, estimates=estimates, parameter_names=("a", "b", "c"))
    for window in (0.0, 0.5, 1.234, 10.0):
        kept = [k for k in range(t.size) if t[k] >= t[-1] - window]
        got = report_data.final_estimates(result, window)
        np.testing.assert_allclose([got[n] for n in "abc"], estimates[kept].mean(axis=0), rtol=1e-14)
    with pytest.raises(Exception, match="window must be >= 0"):
        report_data.final_window(t, -1.0)


def test_error_envelope_against_brute_force():
    rng = np.random.default_rng(5)
    t = np.arange(0, 300) * 0.01
    error = rng.normal(size=(300, 2))
    width = 0.2
    half = int(round(width / 0.01)) // 2
    brute = np.array([np.abs(error[max(0, k - half):k + half + 1]).max(axis=0) for k in range(300)])
    np.testing.assert_array_equal(report_data.error_envelope(t, error, width), brute)


# ------------------------------------------------------------------------------------------
# thesis figure numbers only on the thesis's runs


def test_thesis_numbers_only_on_the_runs_the_thesis_had():
    assert thesis_figures.thesis_figure_number("errors", 3, True, model="sam-simple") == "4.14"
    assert thesis_figures.thesis_figure_number("errors", 3, True) == "4.14"
    for kind in ("cartesian", "errors", "parameters", "dynamic_terms"):
        assert thesis_figures.thesis_figure_number(kind, 3, True, model="sam-simple-augmented") is None
        assert thesis_figures.thesis_figure_number(kind, 2, False, model="sam-simple-augmented") is None


def test_reference_value_of_theta_g_is_the_plant_s():
    run = SimpleNamespace(result=SimpleNamespace(parameter_names=("m2", "theta_g")))
    for name, expected in (("thesis-case3", 89.3 * 0.6 + 67.7 * (1.5 - 0.75)), ("thesis-case3-balanced", 0.0)):
        output = SimpleNamespace(config=config.load(name).to_dict())
        value = thesis_figures.reference_values(output, run)["theta_g"]["plant value"]
        assert value == pytest.approx(expected, rel=1e-9, abs=1e-12)
    no_gravity = SimpleNamespace(result=SimpleNamespace(parameter_names=("m2",)))
    assert thesis_figures.reference_values(output, no_gravity) == {}


# ------------------------------------------------------------------------------------------
# layout: collapsed configuration, full grids, overlays on log axes


def test_preformatted_blocks_are_collapsed_unless_expanded(tmp_path):
    blocks = [document.Preformatted("Resolved configuration", '{"a": 1}', "json"),
              document.Preformatted("Open one", "x", expanded=True)]
    page = document.render_html(blocks, tmp_path, "t")
    assert "<details><summary>Resolved configuration</summary>" in page
    assert "<details open><summary>Open one</summary>" in page
    markdown = document.render_markdown(blocks, "t")
    assert re.search(r"<details><summary>Resolved configuration</summary>\n\n```json\n\{\"a\": 1\}\n```\n\n</details>",
                     markdown)


def visible_axes(figure):
    return [axis for axis in figure.axes if axis.get_visible()]


@pytest.mark.parametrize("count", [1, 2, 3, 4, 5, 6])
def test_parameter_figure_grid_has_no_empty_panel(count):
    t = np.linspace(0, 1, 50)
    estimates = np.outer(t, np.arange(1, count + 1)) + 1.0
    names = [f"p{k}" for k in range(count)]
    figure = figures.figure_parameters(t, estimates, names, [""] * count, "#d62728", title="x",
                                       bounds=(np.zeros(count), np.full(count, 1e6)), window=(0.5, 1.0),
                                       finals=estimates[t >= 0.5].mean(axis=0))
    grid = [axis for axis in figure.axes if axis.get_subplotspec() is not None]
    assert len(grid) == count and len(visible_axes(figure)) == count
    for axis in grid:
        assert axis.get_lines(), "an empty panel"
        texts = " ".join(text.get_text() for text in axis.texts)
        assert "upper bound 1e+06 (off scale)" in texts      # far bound named, not drawn
        assert any(np.allclose(line.get_ydata(), 0.0) for line in axis.get_lines())   # near bound drawn


@pytest.mark.parametrize("count", range(1, 13))
def test_grid_shape_fills_every_cell(count):
    rows, columns = figures.grid_shape(count)
    assert rows * columns == count and 1 <= columns <= 3


def test_cartesian_figure_of_four_runs_is_two_by_two():
    path = {"desired": np.zeros((3, 3)), "actual": np.ones((3, 3)) * 0.1, "events": np.zeros((0, 3))}
    figure = figures.figure_cartesian([(f"run{k}", path, "#1f77b4") for k in range(4)], title="x")
    assert len(figure.axes) == 4 and len(visible_axes(figure)) == 4
    assert {axis.get_subplotspec().get_geometry()[:2] for axis in figure.axes} == {(2, 2)}


def test_error_overlay_puts_every_run_on_shared_log_axes():
    t = np.linspace(0, 1, 100)
    runs = [(name, t, {"cartesian": scale * (1 + t), "coordinates": np.stack([scale * (1 + t), scale * t], -1)},
             colour) for name, scale, colour in (("computed_torque", 0.5, "#1f77b4"), ("adaptive", 0.005, "#d62728"))]
    figure = figures.figure_error_overlay(runs, ("theta1", "x"), ("revolute", "prismatic"), title="x")
    axes = visible_axes(figure)
    assert len(axes) == 3
    for axis in axes:
        assert axis.get_yscale() == "log"
        assert len(axis.get_lines()) == 2
        assert min(np.min(line.get_ydata()) for line in axis.get_lines()) > 0   # zeros floored, never -inf
    ratio = axes[0].get_lines()[0].get_ydata() / axes[0].get_lines()[1].get_ydata()
    np.testing.assert_allclose(ratio, 100.0)


# ------------------------------------------------------------------------------------------
# the claims table: run, settings, tolerance, linked search records


def test_claims_table_has_run_settings_and_linked_records(tmp_path):
    record = tmp_path / "thesis-case3.adaptive_augmented.json"
    record.write_text(json.dumps({"scenario": "thesis-case3"}))
    shipped = Claim("Fig. 4.14", "x100", "x100", "x12.9", "not reproduced", "why", run="adaptive_augmented",
                    tolerance="x80 to x125")
    tuned = Claim("Fig. 4.14", "x100", "x100", "x85.8", "reproduced", "why", run="adaptive_augmented",
                  settings=claims.SEARCHED, tolerance="x80 to x125", link=str(record))
    output = ScenarioOutput("thesis-case3", "", {}, None, {}, claims=[shipped, tuned])
    written = []
    links, copied = writer._search_records([output], tmp_path / "out", written.append)
    assert copied == written == [tmp_path / "out" / "searches" / record.name]
    assert copied[0].read_text() == record.read_text()
    table = writer.claims_table([output], links)
    assert table.header[:7] == ["Source", "Claim", "Thesis", "Tolerance", "Scenario", "Run", "Settings"]
    rows = [[cell.text for cell in row] for row in table.rows]
    assert rows[0][5] == rows[1][5] == "adaptive_augmented"
    assert [rows[0][6], rows[1][6]] == ["shipped", claims.SEARCHED]
    assert table.rows[1][6].href == f"searches/{record.name}" and table.rows[0][6].href is None
    markdown = document.render_markdown([table], "t")
    assert f"[{claims.SEARCHED}](searches/{record.name})" in markdown
    assert f'<a href="searches/{record.name}">' in document.render_html([table], tmp_path, "t")


def test_a_frozen_estimate_gets_a_readable_axis():
    t = np.linspace(0, 1, 50)
    estimates = np.stack([np.full(50, 2.96) + 1e-13 * np.sin(t), 1.0 + t], -1)   # frozen, rounding noise only
    figure = figures.figure_parameters(t, estimates, ["m_a", "m_b"], ["kg", "kg"], "#d62728", title="x")
    frozen, moving = figure.axes
    assert frozen.get_ylim() == pytest.approx((2.96 - 0.148, 2.96 + 0.148))
    assert moving.get_ylim()[1] - moving.get_ylim()[0] < 1.5    # the moving one keeps its own scale
