"""The tuner's search records: reading them needs no JAX, and the record's points follow from its rows.

Oracles: a fresh interpreter's ``sys.modules`` (no ``jax`` after reading a record); rows built by
hand whose best feasible point, lowest-error point, violated constraints and binding constraint are
known by construction; the shipped records of the built-in scenarios against their own rules
(the best feasible point is feasible under the record's constraints and no feasible point is lower).
"""

from __future__ import annotations

import json
import subprocess
import sys

import pytest

from robotadapt.tune._record import (
    DIVERGENCE,
    METRICS,
    TUNED,
    search_record,
    shipped_search,
    violated,
    write_record,
)

CONSTRAINTS = {"payload_tolerance": 0.1, "roughness_factor": 3.0, "bound_limit": 0.05}
KEY = "controllers.adaptive.adaptation.psi"


def _row(error, payload_error=0.0, roughness=1.0, bound=0.0, status="completed", psi=1.0):
    return {"status": status, "max_cartesian_error_m": error, "rms_cartesian_error_m": error / 3,
            "payload_change_estimate_kg": 215.0 * (1 + payload_error), "payload_error": payload_error,
            "roughness_ratio": roughness, "bound_fraction": bound, "workspace_excursion_m": 0.0, KEY: psi}


def test_reading_a_record_imports_no_jax(tmp_path):
    write_record(tmp_path / "s.c.json", search_record(scenario="s", controller="c", command="x", constraints={},
                                                      rows=[], shipped=None, wall_time_s=0.0))
    code = ("import sys; from robotadapt.tune import shipped_search; "
            f"r = shipped_search('s', 'c', {str(tmp_path)!r}); "
            "assert r['scenario'] == 's'; print('jax' in sys.modules)")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "False", out.stderr


def test_record_points_follow_from_the_rows(tmp_path):
    rows = [
        _row(0.010, psi=1.0),                              # feasible
        _row(0.008, payload_error=0.12, psi=2.0),          # lower, payload broken
        _row(0.006, payload_error=0.2, roughness=4.0, psi=3.0),   # lowest, two broken
        _row(0.009, bound=0.2, psi=4.0),                   # lower, bound broken
        _row(0.007, payload_error=0.3, psi=5.0),           # lower, payload broken
        _row(0.020, psi=6.0),                              # feasible, worse
        _row(0.001, status="failed", psi=7.0),             # diverged: never a point
    ]
    record = search_record(scenario="s", controller="adaptive", command="robotadapt tune s --controller adaptive",
                           constraints=CONSTRAINTS, rows=rows, shipped=rows[5], wall_time_s=12.5,
                           keys={KEY: "controllers.adaptive.adaptation.psi"},
                           baselines={"computed_torque": 0.5, "computed_torque_augmented": 0.2}, machine="test")
    assert record["evaluated"] == 7 and record["feasible"] == 2
    assert record["best_feasible"]["overrides"] == {KEY: 1.0}
    assert record["shipped"]["overrides"] == {KEY: 6.0}
    lowest = record["lowest_error_any"]
    assert lowest["overrides"] == {KEY: 3.0} and lowest["violated"] == ["payload_tolerance", "roughness_factor"]
    # Three lower points break the payload tolerance, one each the roughness and the bound limit.
    assert record["binding_constraint"] == "payload_tolerance"
    assert record["lower_error_violations"] == {"payload_tolerance": 3, "roughness_factor": 1, "bound_limit": 1}
    metrics = record["best_feasible"]["metrics"]
    assert set(metrics) == set(METRICS)
    assert metrics["ratio_vs_computed_torque"] == pytest.approx(50.0)
    assert metrics["ratio_vs_computed_torque_augmented"] == pytest.approx(20.0)
    write_record(tmp_path / "s.adaptive.json", record)
    read = shipped_search("s", "adaptive", tmp_path)
    assert read["path"] == str(tmp_path / "s.adaptive.json")
    assert {k: v for k, v in read.items() if k != "path"} == json.loads(json.dumps(record))
    assert violated({"status": "failed"}, CONSTRAINTS) == [DIVERGENCE]


def test_a_record_of_another_run_is_refused(tmp_path):
    (tmp_path / "s.c.json").write_text(json.dumps({"scenario": "other", "controller": "c"}))
    with pytest.raises(ValueError, match=r"not the search record of s / c"):
        shipped_search("s", "c", tmp_path)
    (tmp_path / "s.d.json").write_text("{not json")
    with pytest.raises(ValueError, match=r"not a readable search record"):
        shipped_search("s", "d", tmp_path)
    with pytest.raises(ValueError, match=r"plain name"):
        shipped_search("../s", "c", tmp_path)
    assert shipped_search("s", "missing", tmp_path) is None


@pytest.mark.parametrize("path", sorted(TUNED.glob("*.json")), ids=lambda p: p.stem)
def test_shipped_records_keep_their_own_rules(path):
    scenario, controller = path.stem.split(".", 1)
    record = shipped_search(scenario, controller)
    constraints = {k: v for k, v in record["constraints"].items() if isinstance(v, (int, float))}
    best = record["best_feasible"]
    assert record["command"].startswith(f"robotadapt tune {scenario} --controller {controller}")
    assert isinstance(record["shipped"]["metrics"]["max_cartesian_error_m"], float)
    if best is None:        # no feasible point: the scenario keeps its own settings, and says what breaks
        assert record["feasible"] == 0 and record["binding_constraint"] and record["lowest_error_any"]["violated"]
        return
    assert record["feasible"] >= 1
    row = dict(best["metrics"], roughness_ratio=best["metrics"]["torque_roughness_ratio"],
               bound_fraction=best["metrics"]["fraction_at_bound"])
    assert violated(row, constraints) == []
    lowest = record["lowest_error_any"]
    assert lowest["metrics"]["max_cartesian_error_m"] <= best["metrics"]["max_cartesian_error_m"]
    for name in ("max_cartesian_error_m", "rms_cartesian_error_m", "ratio_vs_computed_torque",
                 "ratio_vs_computed_torque_augmented", "torque_roughness_ratio", "fraction_at_bound"):
        assert isinstance(record["shipped"]["metrics"][name], float), name


def test_a_best_point_at_the_end_of_its_range_is_the_binding_limit():
    rows = [_row(0.010, psi=8.0), _row(0.012, psi=3.0)]
    record = search_record(scenario="s", controller="adaptive", command="x", constraints=CONSTRAINTS, rows=rows,
                           shipped=None, wall_time_s=1.0, ranges={KEY: (1.0, 8.0)})
    assert record["at_range_end"] == [{"key": KEY, "end": "upper", "value": 8.0}]
    assert record["binding_constraint"] == f"range of {KEY} (upper end, 8)"
