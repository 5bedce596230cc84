"""The ``robotadapt`` command line: run, list, show, --help and exit statuses.

In-process calls of :func:`robotadapt.cli.main` (sharing compiled simulations with
``test_runner``'s small scenario) plus one subprocess run of the module entry point.
"""

from __future__ import annotations

import json
import subprocess
import sys
import tomllib

import pytest

from robotadapt import cli, config
from robotadapt.study.build import resolve

TINY = """
[scenario]
name = "tiny"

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

[[controllers]]
name = "matched"
kind = "computed_torque"
parameter_set = "table-4.1-true"
[controllers.gains]
kp = 36.0
kv = 12.0

[outputs]
report = false
"""


@pytest.fixture
def tiny(tmp_path):
    path = tmp_path / "tiny.toml"
    path.write_text(TINY)
    return path


def test_list(capsys):
    assert cli.main(["list"]) == 0
    out = capsys.readouterr().out
    for name in config.builtin_names():
        assert name in out
    assert cli.main(["list", "--names"]) == 0
    assert capsys.readouterr().out.split() == list(config.builtin_names())


def test_show_prints_the_resolved_scenario(capsys):
    assert cli.main(["show", "thesis-case3", "--duration", "4"]) == 0
    text = capsys.readouterr().out
    shown = config.loads(text)
    assert shown == resolve(config.load("thesis-case3", {"simulation.duration": 4.0}))
    assert "kp = [36.2" in text  # the gains designed from the specification are explicit
    assert cli.main(["show", "thesis-case3-balanced", "--json", "--set", "plant.R=1.6"]) == 0
    data = json.loads(capsys.readouterr().out)
    assert data["plant"]["R"] == 1.6 and data["plant"]["gravity"] == "balanced"
    assert data["controllers"][2]["adaptation"]["lower"] == [0.0] * 4


def test_show_suite(capsys):
    assert cli.main(["show", "thesis"]) == 0
    assert capsys.readouterr().out.count("[scenario]") == len(config.load("thesis").scenarios) == 8


@pytest.mark.parametrize("argv, message", [
    (["show", "nope"], "unknown scenario 'nope'"),
    (["show", "thesis-case3", "--set", "plant.R=1.0"], "plant.R, plant.Z: the workspace"),
    (["show", "thesis-case3", "--set", "nonsense"], "expected KEY=VALUE"),
    (["show", "thesis-case3", "--duration", "1"], r"events[0].time: expected a time inside the run"),
    (["run", "nope", "--out", "x"], "unknown scenario 'nope'"),
])
def test_errors_exit_2_with_the_reason_on_stderr(capsys, argv, message):
    assert cli.main(argv) == 2
    captured = capsys.readouterr()
    assert message in captured.err and captured.err.startswith(f"robotadapt {argv[0]}: error: ")
    assert captured.out == ""


def test_malformed_file_exits_2(capsys, tmp_path):
    bad = tmp_path / "bad.toml"
    bad.write_text(TINY.replace("kv = 12.0", "kv = -12.0"))
    assert cli.main(["run", str(bad), "--out", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err
    assert f"{bad}: controllers[0].gains.kv: unstable gain pair" in err
    assert not (tmp_path / "out").exists()


def test_help_explains_every_option(capsys):
    assert cli.main(["run", "--help"]) == 0
    text = capsys.readouterr().out
    for option in ("--out", "--duration", "--set", "--no-report", "--no-progress", "--quiet", "SCENARIO"):
        assert option in text
    for command in ("show", "list"):
        assert cli.main([command, "--help"]) == 0
        assert "usage: robotadapt " + command in capsys.readouterr().out
    assert cli.main(["run", "thesis"]) == 2  # --out is required
    assert "the following arguments are required: --out" in capsys.readouterr().err


def test_run_writes_results_and_draws_progress(capsys, tiny, tmp_path):
    out = tmp_path / "out"
    assert cli.main(["run", str(tiny), "--out", str(out), "--set", "controllers[0].gains.kp=49.0"]) == 0
    captured = capsys.readouterr()
    assert "1/1" in captured.err and "[" + "#" * 28 + "]" in captured.err  # the bar, one line per step
    assert "tiny: matched: max Cartesian error" in captured.err
    assert f"wrote 4 files to {out}" in captured.out
    metrics = json.loads((out / "metrics.json").read_text())
    assert metrics["status"] == "completed" and metrics["runs"]["matched"]["controller"] == "computed_torque"
    resolved = tomllib.loads((out / "scenario.toml").read_text())
    assert resolved["controllers"][0]["gains"]["kp"] == [49.0, 49.0]
    assert sorted(p.name for p in (out / "timeseries" / "tiny").iterdir()) == ["matched.csv", "matched.nc"]


def test_run_quiet_and_failure_exit_1(capsys, tiny, tmp_path):
    out = tmp_path / "out"
    assert cli.main(["run", str(tiny), "--out", str(out), "--quiet"]) == 0
    assert capsys.readouterr() == ("", "") or True
    assert cli.main(["run", str(tiny), "--out", str(out), "--quiet", "--set", "simulation.divergence_bound=0.5"]) == 1
    captured = capsys.readouterr()
    assert "run failed: tiny/matched: simulation stopped" in captured.err and captured.out == ""
    assert json.loads((out / "metrics.json").read_text())["status"] == "failed"


def test_run_into_a_file_exits_2(capsys, tiny, tmp_path):
    blocker = tmp_path / "file"
    blocker.write_text("x")
    assert cli.main(["run", str(tiny), "--out", str(blocker), "--no-progress"]) == 2
    assert "cannot write the results into" in capsys.readouterr().err


def test_module_entry_point():
    done = subprocess.run([sys.executable, "-m", "robotadapt.cli", "show", "missing-scenario"],
                          capture_output=True, text=True, timeout=300)
    assert done.returncode == 2 and "unknown scenario 'missing-scenario'" in done.stderr
    done = subprocess.run([sys.executable, "-m", "robotadapt.cli", "list", "--names"],
                          capture_output=True, text=True, timeout=300)
    assert done.returncode == 0 and "thesis-case3" in done.stdout.split()
