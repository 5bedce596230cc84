"""Hardening of the command line and the scenario reader (issue 8): exit statuses, messages, stale outputs.

``docs/errors.md`` is the specification: every row of its tables has an id, and for each id
of the "Command line and configuration" section :data:`CASES` here builds the input;
:func:`test_documented_bad_input` runs it through :func:`robotadapt.cli.main` in-process and
checks the documented exit status and message excerpt. Other test files
(``tests/test_hardening*.py``) add the rows of their sections: each lists its ids in a
module-level ``ERROR_IDS`` and can check a row with :func:`documented`;
:func:`test_every_documented_id_is_tested` keeps the ids of the document and of the tests
the same set.
"""

from __future__ import annotations

import importlib
import importlib.util
import json
import re
import signal
import subprocess
import sys
import time
from dataclasses import dataclass
from pathlib import Path

import pytest

from robotadapt import cli, config
from robotadapt.commands import _exit
from robotadapt.errors import ConfigError, SimulationError
from test_cli import TINY  # the small, fast scenario (0.5 s of the RP model, computed torque)

ROOT = Path(__file__).resolve().parents[1]
ERRORS_DOC = ROOT / "docs" / "errors.md"
SCENARIOS_DOC = ROOT / "docs" / "scenarios.md"



# ------------------------------------------------------------------------------------------
# the document's tables


@dataclass(frozen=True)
class Row:
    """One row of a table of ``docs/errors.md``: section, id, example, status (or exception), excerpt."""

    section: str
    id: str
    example: str
    status: str
    excerpt: str


def documented_rows(path: Path = ERRORS_DOC) -> dict[str, Row]:
    """The rows of every ``| `id` | example | status | `excerpt` |`` table of ``docs/errors.md``, by id."""
    rows, section = {}, ""
    for line in path.read_text(encoding="utf-8").splitlines():
        if line.startswith("## "):
            section = line[3:].strip()
            continue
        match = re.fullmatch(r"\|\s*`([^`]+)`\s*\|(.*)\|\s*([^|]+?)\s*\|\s*`([^`]+)`\s*\|", line)
        if match:
            identifier, example, status, excerpt = match.groups()
            assert identifier not in rows, f"docs/errors.md: id {identifier!r} appears twice"
            rows[identifier] = Row(section, identifier, example.strip(), status, excerpt)
    return rows


def documented(identifier: str) -> Row:
    """The row of ``identifier`` in ``docs/errors.md`` (for the tests of every section)."""
    return documented_rows()[identifier]


# ------------------------------------------------------------------------------------------
# the inputs of the command-line section


def _file(tmp_path: Path, name: str, content) -> str:
    path = tmp_path / name
    (path.write_bytes if isinstance(content, bytes) else path.write_text)(content)
    return str(path)


def _tiny(tmp_path: Path, old: str = "", new: str = "") -> str:
    return _file(tmp_path, "tiny.toml", TINY.replace(old, new) if old else TINY)


def _sweep_file(tmp_path: Path) -> str:
    return _file(tmp_path, "sweep.toml", '[sweep]\nbase = "thesis-case3"\n[axes]\n'
                                         '"events[0].mass" = { grid = [10.0, 225.0, 2] }\n')


def _out_file(tmp_path: Path) -> str:
    return _file(tmp_path, "a-file", "not a directory")


def _base_cycle(tmp_path: Path) -> list[str]:
    _file(tmp_path, "b.toml", '[scenario]\nbase = "a.toml"\nname = "b"\n')
    return ["show", _file(tmp_path, "a.toml", '[scenario]\nbase = "b.toml"\nname = "a"\n')]


def _in_directory(tmp_path: Path) -> list[str]:
    (tmp_path / "some-directory").mkdir()
    return ["show", str(tmp_path / "some-directory")]


def _missing_module(monkeypatch, name: str = "tqdm") -> None:
    monkeypatch.setitem(sys.modules, name, None)  # `import tqdm` now raises ImportError


def _raise(error: BaseException):
    def handler(*args, **kwargs):
        raise error
    return handler


CASES = {
    "usage": lambda tmp, mp: ["run", "thesis"],
    "unknown-scenario": lambda tmp, mp: ["show", "nope"],
    "missing-file": lambda tmp, mp: ["show", "missing.toml"],
    "directory": lambda tmp, mp: _in_directory(tmp),
    "device": lambda tmp, mp: ["show", "/dev/null"],
    "binary-file": lambda tmp, mp: ["show", _file(tmp, "binary.toml", b"\xff\xfe\x00\x01garbage\x80")],
    "latin1-file": lambda tmp, mp: ["show", _file(tmp, "latin1.toml", '[scenario]\nname = "café"\n'.encode("latin-1"))],
    "not-toml": lambda tmp, mp: ["show", _file(tmp, "bad.toml", "[plant\nR = 1")],
    "deep-nesting": lambda tmp, mp: ["show", _file(tmp, "deep.toml", "a = " + "[" * 5000 + "]" * 5000 + "\n")],
    "huge-integer": lambda tmp, mp: ["show", _file(tmp, "huge.toml", "[noise]\nseed = " + "1" * 5000 + "\n")],
    "missing-base": lambda tmp, mp: ["show", _file(tmp, "child.toml", '[scenario]\nbase = "missing.toml"\nname = "c"\n')],
    "base-cycle": lambda tmp, mp: _base_cycle(tmp),
    "missing-suite-member": lambda tmp, mp: ["show", _file(
        tmp, "suite.toml", '[suite]\nname = "s"\nscenarios = ["thesis-case2", "gone.toml"]\n')],
    "suite-override": lambda tmp, mp: ["show", "thesis", "--set", 'controllers[3].kind="craig"'],
    "override-syntax": lambda tmp, mp: ["show", "thesis-case3", "--set", "nonsense"],
    "unknown-key": lambda tmp, mp: ["show", _tiny(tmp, 'parameter_set = "table-4.1-true"\n\n[reference]',
                                                  'parameter_set = "table-4.1-true"\ncolour = 1\n\n[reference]')],
    "wrong-type": lambda tmp, mp: ["show", _tiny(tmp, "duration = 0.5", 'duration = "long"')],
    "bad-run-name": lambda tmp, mp: ["show", _tiny(tmp, 'name = "matched"', "name = 'a:b*?<>'")],
    "bad-scenario-name": lambda tmp, mp: ["show", _tiny(tmp, 'name = "tiny"', 'name = "café"')],
    "unstable-gains": lambda tmp, mp: ["show", _tiny(tmp, "kv = 12.0", "kv = -12.0")],
    "unreachable-workspace": lambda tmp, mp: ["show", "thesis-case3", "--set", "plant.R=1.0"],
    "seed-range": lambda tmp, mp: ["show", "thesis-case3", "--set", f"noise.seed={2**63}"],
    "duration-not-whole": lambda tmp, mp: ["show", _tiny(tmp, "duration = 0.5\ndt = 0.005",
                                                         "duration = 1e300\ndt = 1e-10")],
    "memory-limit": lambda tmp, mp: ["show", "thesis-case3", "--duration", "1e9"],
    "substeps-limit": lambda tmp, mp: ["show", "thesis-case3", "--set", "simulation.substeps=100000"],
    "bad-limit-variable": lambda tmp, mp: (mp.setenv("ROBOTADAPT_MAX_MEMORY_GB", "lots"), ["show", "thesis-case3"])[1],
    "run-out-is-file": lambda tmp, mp: ["run", _tiny(tmp), "--out", _out_file(tmp), "--no-progress"],
    "sweep-out-is-file": lambda tmp, mp: ["sweep", _sweep_file(tmp), "--out", _out_file(tmp)],
    "sweep-extra-missing": lambda tmp, mp: (_missing_module(mp), ["sweep", _sweep_file(tmp), "--out", str(tmp / "o")])[1],
    "sweep-retries-negative": lambda tmp, mp: ["sweep", _sweep_file(tmp), "--out", str(tmp / "o"), "--retries", "-1"],
    "sweep-workers-zero": lambda tmp, mp: ["sweep", _sweep_file(tmp), "--out", str(tmp / "o"), "--workers", "0"],
    "identify-unknown-model": lambda tmp, mp: ["identify", "--model", "puma", "--data", "log.csv", "--out", "o"],
    "identify-missing-columns": lambda tmp, mp: ((tmp / "log.csv").write_text("t,q_q1\n0,0\n"),
                                                 ["identify", "--model", "sam-simple", "--data", "log.csv",
                                                  "--out", "o"])[1],
    "simulation-failed": lambda tmp, mp: ["run", _tiny(tmp), "--out", str(tmp / "out"), "--no-progress",
                                          "--set", "simulation.divergence_bound=0.5"],
    "internal-error": lambda tmp, mp: (mp.setattr("robotadapt.commands.show.load", _raise(ZeroDivisionError("x"))),
                                       ["show", "thesis-case3"])[1],
    "interrupted": lambda tmp, mp: (mp.setattr("robotadapt.commands.show.load", _raise(KeyboardInterrupt())),
                                    ["show", "thesis-case3"])[1],
}
"""Id of ``docs/errors.md`` -> ``build(tmp_path, monkeypatch)`` giving the argv of ``robotadapt``."""

ERROR_IDS = frozenset(CASES)
"""The ids of ``docs/errors.md`` whose tests live in this file."""

SECTION = "Command line and configuration"


def run_cli(argv, capsys) -> tuple[int, str, str]:
    """``robotadapt ARGV`` in-process: exit status (argparse's ``SystemExit`` too), stdout, stderr."""
    try:
        status = cli.main(argv)
    except SystemExit as exit_:
        status = exit_.code
    captured = capsys.readouterr()
    return status, captured.out, captured.err


@pytest.mark.parametrize("identifier", sorted(CASES))
def test_documented_bad_input(identifier, tmp_path, monkeypatch, capsys):
    row = documented(identifier)
    assert row.section == SECTION
    monkeypatch.chdir(tmp_path)
    monkeypatch.delenv("ROBOTADAPT_MAX_MEMORY_GB", raising=False)
    monkeypatch.delenv("ROBOTADAPT_MAX_SUBSTEPS", raising=False)
    monkeypatch.delenv(_exit.DEBUG_VARIABLE, raising=False)
    status, out, err = run_cli(CASES[identifier](tmp_path, monkeypatch), capsys)
    assert status == int(row.status), err
    assert row.excerpt in err, err
    assert "Traceback" not in err
    if status != _exit.SIMULATION_FAILED and not err.startswith("usage: "):  # argparse adds its usage text
        assert len(err.strip().splitlines()) == 1, err  # one line, never a traceback
        assert out == ""


def test_every_documented_id_is_tested():
    """The ids of ``docs/errors.md`` are exactly the ids the ``tests/test_hardening*.py`` files test."""
    tested: dict[str, str] = {}
    for path in sorted(Path(__file__).parent.glob("test_hardening*.py")):
        module = sys.modules.get(path.stem)
        if module is None or Path(module.__file__).resolve() != path.resolve():
            spec = importlib.util.spec_from_file_location(f"_errors_doc_{path.stem}", path)
            module = importlib.util.module_from_spec(spec)
            spec.loader.exec_module(module)
        for identifier in getattr(module, "ERROR_IDS", ()):
            assert identifier not in tested, f"{identifier!r} is tested in both {tested[identifier]} and {path.name}"
            tested[identifier] = path.name
    rows = documented_rows()
    assert set(rows) == set(tested), (f"documented but not tested: {sorted(set(rows) - set(tested))}; "
                                      f"tested but not documented: {sorted(set(tested) - set(rows))}")
    sections = {row.section for row in rows.values()}
    assert {SECTION} <= sections and sections <= {SECTION, "Sweep", "Python API"}


def test_exit_status_of_each_exception_class():
    assert [_exit.status_of(e) for e in (SimulationError("s"), ConfigError("c"), RuntimeError("r"),
                                         KeyboardInterrupt())] == [1, 2, 3, 130]
    assert (_exit.OK, _exit.SIMULATION_FAILED, _exit.BAD_INPUT, _exit.INTERNAL_ERROR, _exit.INTERRUPTED) == \
        (0, 1, 2, 3, 130)


def test_simulation_error_raised_by_a_command_exits_1(monkeypatch, capsys):
    monkeypatch.setattr("robotadapt.commands.show.load", _raise(SimulationError("stopped at t = 1 s")))
    status, _, err = run_cli(["show", "thesis-case3"], capsys)
    assert status == 1 and err == "robotadapt show: error: stopped at t = 1 s\n"


def test_internal_error_traceback_only_with_debug(monkeypatch, capsys):
    monkeypatch.setattr("robotadapt.commands.show.load", _raise(ZeroDivisionError("division by zero")))
    monkeypatch.setenv(_exit.DEBUG_VARIABLE, "1")
    status, _, err = run_cli(["show", "thesis-case3"], capsys)
    assert status == 3 and "Traceback (most recent call last)" in err and "ZeroDivisionError" in err
    assert err.strip().splitlines()[-1].startswith("robotadapt show: internal error: ZeroDivisionError: division")


def test_a_ctrl_c_swallowed_as_unraisable_still_interrupts(monkeypatch):
    """A KeyboardInterrupt raised in a ``__del__`` (or a gc callback) reaches sys.unraisablehook, not the
    code that runs; keep_interrupts delivers it again, which interrupts the code that runs then."""
    monkeypatch.setattr(sys, "unraisablehook", sys.unraisablehook)
    previous = signal.signal(signal.SIGINT, signal.default_int_handler)   # not SIG_IGN, as in a terminal
    try:
        _exit.keep_interrupts()
        _exit.keep_interrupts()   # idempotent

        class Finaliser:
            def __del__(self):
                raise KeyboardInterrupt

        with pytest.raises(KeyboardInterrupt):
            Finaliser()   # collected at once: its __del__'s interrupt is unraisable
            deadline = time.monotonic() + 10 * _exit.REARM_DELAY + 5.0
            while time.monotonic() < deadline:   # the SIGINT delivered again interrupts this loop
                pass
    finally:
        signal.signal(signal.SIGINT, previous)


def test_ctrl_c_prints_one_line_and_exits_130(tmp_path):
    """A real SIGINT to ``python -m robotadapt.cli run`` while it runs: one line, status 130.

    The child gets SIGINT's default disposition back before it starts: a test suite run in the
    background of a non-interactive shell inherits SIGINT *ignored*, and Python then never raises
    KeyboardInterrupt (a user's terminal, which this test stands for, never ignores it).
    """
    process = subprocess.Popen([sys.executable, "-m", "robotadapt.cli", "run", "thesis-case3", "--out",
                                str(tmp_path / "out"), "--no-report"], stderr=subprocess.PIPE, text=True,
                               stdout=subprocess.DEVNULL,
                               preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
    try:
        first = process.stderr.readline()  # the progress bar's first line: the run has started
        assert first.startswith("["), first
        process.send_signal(signal.SIGINT)
        rest = process.stderr.read()
        status = process.wait(timeout=120)
    finally:
        process.kill()
    assert status == 130, first + rest
    assert rest.strip().splitlines() == ["robotadapt run: interrupted"], rest
    assert not (tmp_path / "out" / "metrics.json").exists()


# ------------------------------------------------------------------------------------------
# reading


def test_suite_override_names_the_member_without_the_controller(tmp_path, capsys):
    suite = _file(tmp_path, "suite.toml", '[suite]\nname = "s"\nscenarios = ["thesis-case3", "thesis-case1"]\n')
    status, _, err = run_cli(["show", suite, "--set", "controllers[3].adaptation.sigma=0.1"], capsys)
    assert status == 2
    assert "suite.scenarios[1] (built-in scenario 'thesis-case1'): override 'controllers[3].adaptation.sigma': " \
           "there is no item 3 to set (2 present)" in err


def test_an_output_directory_named_like_a_builtin_is_not_taken_for_the_scenario(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    (tmp_path / "thesis-case3").mkdir()  # e.g. robotadapt run thesis-case3 --out thesis-case3
    assert config.load("thesis-case3").name == "thesis-case3"


def test_missing_base_is_looked_for_beside_the_referring_file(tmp_path):
    child = tmp_path / "sub" / "child.toml"
    child.parent.mkdir()
    child.write_text('[scenario]\nbase = "parent.toml"\nname = "c"\n')
    with pytest.raises(ConfigError) as error:
        config.load(child)
    assert str(error.value).startswith(f"{child}: scenario.base: ")
    assert f"(looked for {child.parent / 'parent.toml'})" in str(error.value)


def test_read_toml_is_the_reader_of_sweep_files_too(tmp_path):
    """The shared reader: the same messages for any kind of file (``what``)."""
    from robotadapt.config.loading import read_toml

    path = tmp_path / "s.toml"
    path.write_bytes(b'[sweep]\nbase = "caf\xe9"\n')
    with pytest.raises(ConfigError, match=r"s\.toml: not UTF-8 text: byte 0xe9 at offset 19 \(line 2\)"):
        read_toml(path, what="sweep file")
    with pytest.raises(ConfigError, match=r"is a directory, not a sweep file"):
        read_toml(tmp_path, what="sweep file")
    path.write_text('[sweep]\nbase = "thesis-case3"\n')
    assert read_toml(path, what="sweep file") == {"sweep": {"base": "thesis-case3"}}


@pytest.mark.parametrize("name, problem", [
    ("a:b", "character ':'"), ("a b", "character ' '"), ("x/y", "character '/'"), ("naïve", "character 'ï'"),
    (".hidden", "starts with '.'"), ("-rf", "starts with '-'"), ("n" * 101, "101 characters"), ("", "empty"),
])
def test_run_names_must_be_portable_file_names(name, problem, tmp_path):
    path = Path(_tiny(tmp_path, 'name = "matched"', f"name = {json.dumps(name)}"))
    with pytest.raises(ConfigError, match=r"controllers\[0\]\.name: expected a non-empty run name") as error:
        config.load(path)
    assert problem in str(error.value)
    assert config.load(_tiny(tmp_path, 'name = "matched"', 'name = "Run_2.b-c"')).controllers[0].name == "Run_2.b-c"


# ------------------------------------------------------------------------------------------
# values and resource limits


def test_seed_bounds(tmp_path):
    assert config.load("thesis-case3", {"noise.seed": 2**63 - 1}).noise.seed == 2**63 - 1
    for seed in (-1, 2**63):
        with pytest.raises(ConfigError, match=r"noise\.seed: expected an integer in \[0, 9223372036854775807\]"):
            config.load("thesis-case3", {"noise.seed": seed})


def test_memory_estimate_is_what_a_run_holds(tmp_path):
    """Oracle: the bytes of the distinct arrays a finished run and its reference actually hold."""
    from robotadapt.config import schema
    from robotadapt.study.run import run_scenario

    scenario = config.load(_tiny(tmp_path))
    output = run_scenario(scenario)
    result = output.runs["matched"].result
    arrays = {id(a): a for a in (*(getattr(result, f) for f in ("t", "q", "qd", "qdd", "q_desired", "qd_desired",
                                                                 "qdd_desired", "tau", "estimates")),
                                 output.reference.t, output.reference.q, output.reference.qd, output.reference.qdd)}
    held = sum(a.nbytes for a in arrays.values())
    assert schema.scenario_memory_bytes(scenario) == held


def test_memory_limit_is_configurable(monkeypatch):
    from robotadapt.config import schema

    scenario = config.load("thesis-case3")
    needed = schema.scenario_memory_bytes(scenario) / 1e9
    monkeypatch.setenv("ROBOTADAPT_MAX_MEMORY_GB", str(needed * 0.99))
    with pytest.raises(ConfigError, match=r"simulation\.duration: this scenario would record about 0\.00[0-9]+ GB"):
        config.load("thesis-case3")
    monkeypatch.setenv("ROBOTADAPT_MAX_MEMORY_GB", str(needed * 1.01))
    assert config.load("thesis-case3") == scenario
    monkeypatch.setenv("ROBOTADAPT_MAX_MEMORY_GB", "inf")
    assert config.load("thesis-case3", {"simulation.duration": 1e7}).simulation.duration == 1e7


def test_substeps_limit_is_configurable(monkeypatch):
    assert config.load("thesis-case3", {"simulation.substeps": 1000}).simulation.substeps == 1000
    with pytest.raises(ConfigError, match=r"it would cost 4\.4e\+07 evaluations of the dynamics per run"):
        config.load("thesis-case3", {"simulation.substeps": 1100})
    monkeypatch.setenv("ROBOTADAPT_MAX_SUBSTEPS", "2000")
    assert config.load("thesis-case3", {"simulation.substeps": 1100}).simulation.substeps == 1100
    monkeypatch.setenv("ROBOTADAPT_MAX_SUBSTEPS", "0")
    with pytest.raises(ConfigError, match="the environment variable ROBOTADAPT_MAX_SUBSTEPS must be a positive integer, got '0'; fix or unset it"):
        config.load("thesis-case3")


# ------------------------------------------------------------------------------------------
# the sweep command's options


def test_sweep_options_are_checked_before_anything_runs(tmp_path, capsys):
    sweep = _sweep_file(tmp_path)
    for option, value in (("--retries", "x"), ("--workers", "-3")):
        status, _, err = run_cli(["sweep", sweep, "--out", str(tmp_path / "o"), option, value], capsys)
        assert status == 2 and f"argument {option}: expected an integer" in err
    assert not (tmp_path / "o").exists()


@pytest.mark.parametrize("module", ["pandas", "pyarrow", "tqdm"])
def test_sweep_without_its_extra(module, tmp_path, monkeypatch, capsys):
    monkeypatch.setitem(sys.modules, module, None)
    status, _, err = run_cli(["sweep", _sweep_file(tmp_path), "--out", str(tmp_path / "o")], capsys)
    assert status == 2
    assert f"robotadapt sweep needs {module}, which is not installed; install the 'sweep' extra" in err


# ------------------------------------------------------------------------------------------
# stale outputs


def _files(directory: Path) -> set[str]:
    return {p.relative_to(directory).as_posix() for p in directory.rglob("*") if p.is_file()}


def test_a_run_leaves_only_its_own_outputs_beside_the_users_files(tmp_path, capsys):
    from robotadapt.study.output import OUTPUT_LOG

    out = tmp_path / "out"
    out.mkdir()
    (out / "notes.txt").write_text("mine")
    (out / "figures").mkdir()
    (out / "figures" / "my-plot.png").write_bytes(b"mine")
    first = Path(_file(tmp_path, "first.toml", TINY.replace('name = "tiny"', 'name = "first"')
                       .replace('name = "matched"', 'name = "one"')))
    assert cli.main(["run", str(first), "--out", str(out), "--no-progress"]) == 0
    capsys.readouterr()
    assert "timeseries/first/one.csv" in _files(out)
    # Pretend the first run also wrote a report (its names are in the log) and was killed writing a file.
    for name in ("report.html", "report.md", "figures/first_errors.png"):
        (out / name).write_text("old")
        with open(out / OUTPUT_LOG, "a") as log:
            log.write(name + "\n")
    (out / "timeseries" / "first" / ".one.csv.abc123xy.partial").write_text("half")
    (out / ".metrics.json.q1w2e3r4.partial").write_text("{")

    second = Path(_tiny(tmp_path))
    assert cli.main(["run", str(second), "--out", str(out), "--no-progress"]) == 0
    captured = capsys.readouterr()
    assert "report:" not in captured.out  # no report was written by this run, none is announced
    assert _files(out) == {"notes.txt", "figures/my-plot.png", OUTPUT_LOG, "scenario.toml", "metrics.json",
                           "timeseries/tiny/matched.csv", "timeseries/tiny/matched.nc"}
    assert not (out / "timeseries" / "first").exists()  # emptied directories of the old run go too
    assert (out / OUTPUT_LOG).read_text().split() == ["scenario.toml", "timeseries/tiny/matched.csv",
                                                      "timeseries/tiny/matched.nc", "metrics.json"]


def test_old_report_without_a_log_is_removed(tmp_path, capsys):
    """Directories written by versions without the log: the report's fixed names are the toolkit's."""
    out = tmp_path / "out"
    out.mkdir()
    for name in ("report.html", "report.md", "metrics.json"):
        (out / name).write_text("old")
    assert cli.main(["run", _tiny(tmp_path), "--out", str(out), "--no-progress"]) == 0
    assert "report:" not in capsys.readouterr().out
    assert not (out / "report.html").exists() and not (out / "report.md").exists()
    assert json.loads((out / "metrics.json").read_text())["scenario"] == "tiny"


def test_output_log_ignores_paths_outside_the_directory(tmp_path):
    from robotadapt.study.output import OUTPUT_LOG, OutputLog

    out = tmp_path / "out"
    out.mkdir()
    outside = tmp_path / "precious.txt"
    outside.write_text("keep")
    (out / "kept").write_text("keep")
    (out / OUTPUT_LOG).write_text(f"../precious.txt\n{outside}\nkept")  # no newline: a line cut off by a crash
    assert OutputLog(out).clear_previous() == []
    assert outside.read_text() == "keep" and (out / "kept").read_text() == "keep"


# ------------------------------------------------------------------------------------------
# the minimal example of docs/scenarios.md


def minimal_example() -> str:
    """The TOML block after the ``minimal-example`` marker of ``docs/scenarios.md``."""
    text = SCENARIOS_DOC.read_text(encoding="utf-8")
    match = re.search(r"<!-- minimal-example[^>]*-->\s*```toml\n(.*?)```", text, re.S)
    assert match, "docs/scenarios.md lost its minimal-example block"
    return match.group(1)


def _run_minimal(overrides=None):
    from robotadapt.study.run import run_scenario

    scenario = config.loads(minimal_example(), "docs/scenarios.md (minimal example)", overrides)
    assert [(c.kind, c.adaptation is not None) for c in scenario.controllers] == [("spong_ortega", True)]
    assert scenario.plant.gravity == "as-derived"
    return run_scenario(scenario).runs["adaptive"].metrics


def test_minimal_example_of_the_docs_runs_through_its_first_second():
    """The old minimal example failed as non-finite at 0.117 s; the documented one must not."""
    metrics = _run_minimal({"simulation.duration": 1.0})
    assert metrics["status"] == "completed", metrics.get("error")


@pytest.mark.slow
def test_minimal_example_of_the_docs_completes():
    metrics = _run_minimal()
    assert metrics["status"] == "completed", metrics.get("error")
    assert metrics["max_cartesian_error_m"] < 0.05  # the docs quote 0.017 m
