"""Hardening of the sweep engine (issue 8): no stale mix on resume, no crash on a broken part file,
bad axis keys and oversize grids refused before anything runs, bad arguments refused.

Oracles: a fresh sweep of the same file into a new directory (a repaired or restarted sweep must
give its table exactly), :func:`robotadapt.config.load` of the base file as it was when the sweep
was planned, an independent expansion of the points (:func:`itertools.product` and
``numpy.random.default_rng``), and :mod:`tracemalloc` for the memory of refusing a huge grid.
"""

from __future__ import annotations

import itertools
import json
import os
import shutil
import time
import tracemalloc

import numpy as np
import pytest

pd = pytest.importorskip("pandas")
pytest.importorskip("pyarrow")

import robotadapt
from robotadapt.config import load
from robotadapt.errors import ConfigError
from robotadapt.sweep import engine, load_sweep, parse_sweep, plan_sweep, run_chunk, run_sweep
from robotadapt.sweep.engine import inspect_parts, max_runs_limit, pending_chunks
from test_sweep import BASE, sweep_file

# Two computed-torque runs, one per chunk: the smallest sweep with a resume to speak of.
AXES = '"events[0].mass" = { list = [50.0, 120.0] }\n'
HEAD = 'chunk_size = 1\ncontrollers = ["computed_torque"]'


@pytest.fixture()
def base_dir(tmp_path):
    (tmp_path / "base.toml").write_text(BASE)
    return tmp_path


@pytest.fixture(scope="module")
def finished(tmp_path_factory):
    """A finished two-chunk sweep: (its directory with base.toml and sweep.toml, its output directory, table)."""
    directory = tmp_path_factory.mktemp("finished")
    (directory / "base.toml").write_text(BASE)
    path = sweep_file(directory, AXES, HEAD)
    summary = run_sweep(load_sweep(path), directory / "out")
    assert (summary.table["status"] == "completed").all() and len(summary.table) == 2
    return directory, directory / "out", summary.table


@pytest.fixture()
def copy_of(finished, tmp_path):
    """A private copy of the finished sweep (sweep file, base and output) to break."""
    directory, _, table = finished
    shutil.copytree(directory, tmp_path / "copy")
    return tmp_path / "copy", tmp_path / "copy" / "out", table


# ---------------------------------------------------------------------------------------------
# 1. resume after an edit: the digest covers the content, the axes, the options and the version


def test_resume_after_the_base_was_edited_is_refused_with_what_changed(copy_of):
    directory, out, _ = copy_of
    (out / "chunks" / "chunk-00001.parquet").unlink()           # an interrupted sweep
    base = directory / "base.toml"
    base.write_text(BASE.replace("amplitude = [[0.3, 0.2]]", "amplitude = [[0.1, 0.2]]"))
    spec = load_sweep(directory / "sweep.toml")
    with pytest.raises(ConfigError) as error:
        run_sweep(spec, out)
    message = str(error.value)
    assert "holds another sweep" in message and "base scenario's content" in message and str(base) in message
    assert "new --out" in message and "restart=True" in message
    changes = message.split("'): ", 1)[1].split(". Resuming")[0]
    assert changes == f"the base scenario's content (the file {base}, after base inheritance) was edited", \
        "only what changed is named"
    assert not (out / "chunks" / "chunk-00001.parquet").exists(), "nothing ran"
    # restart=True discards the old rows: the table is that of a fresh sweep into a new directory.
    restarted = run_sweep(spec, out, restart=True)
    fresh = run_sweep(spec, directory / "fresh")
    assert restarted.chunks_run == 2
    pd.testing.assert_frame_equal(restarted.table, fresh.table)


def test_resume_refuses_other_axes_options_version_and_old_manifests(copy_of, monkeypatch):
    directory, out, _ = copy_of
    other_axes = load_sweep(sweep_file(directory, AXES.replace("120.0", "130.0"), HEAD))
    with pytest.raises(ConfigError, match=r"holds another sweep's results .*: the axes changed\."):
        run_sweep(other_axes, out)
    other_options = load_sweep(sweep_file(directory, AXES, HEAD + "\ntimeseries = true"))
    with pytest.raises(ConfigError, match=r"the options changed \(controllers, chunk_size"):
        run_sweep(other_options, out)
    other_set = load_sweep(sweep_file(directory, AXES, HEAD + '\n[sweep.set]\n"simulation.substeps" = 2'))
    with pytest.raises(ConfigError, match=r": sweep.set changed\. Resuming"):
        run_sweep(other_set, out)
    same = load_sweep(sweep_file(directory, AXES, HEAD))
    installed = robotadapt.__version__
    monkeypatch.setattr(robotadapt, "__version__", "99.0")
    with pytest.raises(ConfigError, match=rf"\): it was written by robotadapt {installed}, this is robotadapt 99\.0\."):
        run_sweep(same, out)
    monkeypatch.undo()
    manifest = json.loads((out / "manifest.json").read_text())
    (out / "manifest.json").write_text(json.dumps({**manifest, "format": 1, "fingerprint": None,
                                                   "digest": "0123456789abcdef"}))
    with pytest.raises(ConfigError, match=r"older robotadapt \(manifest format 1\)"):
        run_sweep(same, out)
    (out / "manifest.json").write_text("{not json")
    with pytest.raises(ConfigError, match=r"manifest of the sweep .* is unreadable"):
        run_sweep(same, out)
    (out / "manifest.json").unlink()
    with pytest.raises(ConfigError, match=r"holds 2 part file\(s\) in chunks/ but no manifest.json"):
        run_sweep(same, out)


def test_moving_the_sweep_directory_keeps_the_digest(copy_of, tmp_path):
    # The digest covers content, not paths: the same files elsewhere resume (nothing to run).
    directory, out, table = copy_of
    moved = tmp_path / "moved"
    shutil.move(directory, moved)
    summary = run_sweep(load_sweep(moved / "sweep.toml"), moved / "out")
    assert (summary.chunks_run, summary.chunks_skipped) == (0, 2)
    pd.testing.assert_frame_equal(summary.table, table)


def test_runs_use_the_base_as_planned_not_the_file_edited_later(base_dir):
    original = base_dir / "original.toml"
    original.write_text(BASE)
    plan = plan_sweep(load_sweep(sweep_file(base_dir, AXES, HEAD)))
    (base_dir / "base.toml").write_text(BASE.replace("duration = 0.2", "duration = 0.3"))
    overrides = plan.overrides(1)
    assert plan.scenario(overrides) == load(str(original), overrides)
    assert plan.scenario(overrides) != load(str(base_dir / "base.toml"), overrides)


# ---------------------------------------------------------------------------------------------
# 2. broken part files are detected and their chunks run again


@pytest.mark.parametrize("damage", ["empty", "truncated", "another chunk's rows"])
def test_broken_part_file_is_run_again_with_a_note(copy_of, damage):
    directory, out, table = copy_of
    part = out / "chunks" / "chunk-00001.parquet"
    if damage == "empty":
        part.write_bytes(b"")
    elif damage == "truncated":
        part.write_bytes(part.read_bytes()[: part.stat().st_size // 2])
    else:
        shutil.copy(out / "chunks" / "chunk-00000.parquet", part)
    spec = load_sweep(directory / "sweep.toml")
    pending, notes = inspect_parts(out, plan_sweep(spec))
    assert pending == [1] and len(notes) == 1 and str(part) in notes[0] and "chunk 1 runs again" in notes[0]
    summary = run_sweep(spec, out)
    assert (summary.chunks_run, summary.chunks_skipped) == (1, 1)
    assert summary.notes == tuple(notes)
    pd.testing.assert_frame_equal(summary.table, table)
    assert pending_chunks(out, plan_sweep(spec)) == []


def test_stale_temporaries_of_a_killed_sweep_are_removed(copy_of):
    directory, out, _ = copy_of
    stale = out / "chunks" / ".chunk-00001.parquet.k3y.partial"
    recent = out / "chunks" / ".chunk-00000.parquet.n0w.partial"
    for path in (stale, recent):
        path.write_bytes(b"half a file")
    old = time.time() - 3600
    os.utime(stale, (old, old))
    run_sweep(load_sweep(directory / "sweep.toml"), out)
    assert not stale.exists() and recent.exists(), "only temporaries too old to belong to a live write go"


# ---------------------------------------------------------------------------------------------
# 3. axis keys are checked against the base before anything runs; bad values stay per row


@pytest.mark.parametrize("key, message", [
    ("controllers[9].x", r"there is no item 9 to set \(2 present\)"),
    ("events[3].mass", r"there is no item 3 to set \(1 present\)"),
    ("plant.nosuch", r"has no key 'plant.nosuch'.*the keys of \[plant\] are"),
    ("controllers[0].gains.nosuch", r"has no key 'controllers\[0\].gains.nosuch'"),
    ("plant.parameters.nosuch", r"has no key 'plant.parameters.nosuch'.*unknown SAM parameter"),
    ("controllers[1].adaptation.nosuch", r"has no key 'controllers\[1\].adaptation.nosuch'"),
    ("controllers[1].adaptation.gamma.m1", r"'m1' is not inside a table"),
    ("nosuch.deeper.key", r"has no key 'nosuch'"),
    ("simulation.duration.x", r"'x' is not inside a table"),
    ("a..b", r"expected a key path like simulation.duration"),
    ("events[x].mass", r"expected a key path like simulation.duration"),
])
@pytest.mark.parametrize("kind", ["list", "random"])
def test_bad_axis_key_is_one_sweep_file_error(base_dir, key, message, kind):
    values = "[1.0, 2.0]" if kind == "list" else '{ random = "uniform", low = 1.0, high = 2.0 }'
    path = sweep_file(base_dir, f'"{key}" = {values}\n', HEAD)
    with pytest.raises(ConfigError, match=message) as error:
        plan_sweep(load_sweep(path))
    assert str(error.value).startswith(f"{path}: axes.{key!r}: ")


@pytest.mark.parametrize("axis", [
    '"noise.seed" = [1, 2]',                                       # known key, absent from the base
    '"controllers[1].adaptation.lower" = { list = [[0.0, 0.0, 0.0, 0.0]] }',
    '"events[0].mass" = { list = [-5.0, 50.0] }',                   # a bad first value is the row's problem
    '"controllers[0].gains" = { list = [{ damping_ratio = 1.0, nosuch = 2.0 }] }',  # unknown key inside a value
    '"plant.parameters" = { list = [{ m1 = 1.0 }] }',
])
def test_valid_keys_plan_whatever_their_values(base_dir, axis):
    assert plan_sweep(load_sweep(sweep_file(base_dir, axis + "\n", HEAD))).run_count >= 1


def test_out_of_range_seed_is_one_invalid_row(base_dir):
    data = {"sweep": {"base": "base.toml", "chunk_size": 3, "controllers": ["computed_torque"]},
            "axes": {"noise.seed": {"list": [1, 2**63, 2]}}}
    plan = plan_sweep(parse_sweep(data, str(base_dir / "seed.toml"), base_dir=base_dir))
    rows = run_chunk(plan, 0).rows
    assert rows["status"] == ["completed", "invalid", "completed"], rows["reason"]
    assert rows["reason"][1]


def test_an_arithmetic_error_of_one_run_is_one_invalid_row(base_dir, monkeypatch):
    # What the simulator raised for a seed >= 2**63 (an OverflowError while preparing the run) must
    # cost that run only, whichever layer rejects the value.
    original = engine._pieces

    def overflowing(scenario, spec):
        if scenario.noise is not None and scenario.noise.seed == 7:
            raise OverflowError("Python int too large to convert to C long")
        return original(scenario, spec)

    monkeypatch.setattr(engine, "_pieces", overflowing)
    head = 'chunk_size = 3\ncontrollers = ["computed_torque"]'
    plan = plan_sweep(load_sweep(sweep_file(base_dir, '"noise.seed" = [1, 7, 2]\n', head)))
    rows = run_chunk(plan, 0).rows
    assert rows["status"] == ["completed", "invalid", "completed"]
    assert rows["reason"][1] == "OverflowError: Python int too large to convert to C long"


def test_a_defect_is_not_an_invalid_row(base_dir, monkeypatch):
    # A TypeError is a bug, not a bad value: the sweep stops instead of filing it as invalid rows.
    plan = plan_sweep(load_sweep(sweep_file(base_dir, AXES, HEAD)))

    def broken(scenario, spec):
        raise TypeError("a defect")

    monkeypatch.setattr(engine, "_pieces", broken)
    with pytest.raises(TypeError, match="a defect"):
        run_chunk(plan, 0)


# ---------------------------------------------------------------------------------------------
# 4. a sweep without axes


@pytest.mark.parametrize("axes", [None, {}])
def test_sweep_without_axes_is_an_error(base_dir, axes):
    data = {"sweep": {"base": "base.toml"}} | ({} if axes is None else {"axes": axes})
    with pytest.raises(ConfigError, match=r"s.toml: the sweep has no axes: add an \[axes\] table.*robotadapt run"):
        parse_sweep(data, "s.toml", base_dir=base_dir)


# ---------------------------------------------------------------------------------------------
# 5. the size is known from the axes and checked before anything is expanded


def test_huge_grid_is_refused_before_allocating(base_dir):
    axes = '"events[0].mass" = { grid = [10.0, 225.0, 100000] }\n"simulation.duration" = { grid = [0.1, 1.0, 100000] }'
    spec = load_sweep(sweep_file(base_dir, axes, HEAD))
    assert spec.point_count == 10**10
    tracemalloc.start()
    try:
        with pytest.raises(ConfigError) as error:
            plan_sweep(spec)
        peak = tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()
    assert peak < 20e6, f"refusing a 1e10-point grid took {peak / 1e6:.0f} MB"
    message = str(error.value)
    assert "10,000,000,000 runs" in message and "events[0].mass 100000 x simulation.duration 100000" in message
    assert "limit of 1,000,000" in message and "max_runs=10000000000" in message
    assert "ROBOTADAPT_MAX_SWEEP_RUNS=10000000000" in message
    # One grid axis of 1e10 values: not even that axis is expanded.
    huge = load_sweep(sweep_file(base_dir, '"events[0].mass" = { grid = [10.0, 225.0, 10000000000] }', HEAD))
    with pytest.raises(ConfigError, match=r"10,000,000,000 runs"):
        plan_sweep(huge)


def test_max_runs_argument_and_environment(base_dir, monkeypatch):
    spec = load_sweep(sweep_file(base_dir, '"events[0].mass" = { grid = [10.0, 225.0, 3] }',
                                 'controllers = ["computed_torque", "adaptive"]'))
    with pytest.raises(ConfigError, match=r"has 6 runs \(events\[0\].mass 3 x 2 controller\(s\)\), more than the "
                                          r"limit of 5"):
        plan_sweep(spec, max_runs=5)
    assert plan_sweep(spec, max_runs=6).run_count == 6
    monkeypatch.setenv("ROBOTADAPT_MAX_SWEEP_RUNS", "5")
    with pytest.raises(ConfigError, match=r"limit of 5"):
        plan_sweep(spec)
    assert plan_sweep(spec, max_runs=6).run_count == 6, "the argument wins over the environment"
    with pytest.raises(ConfigError, match=r"limit of 5"):
        run_sweep(spec, base_dir / "out")
    assert not (base_dir / "out").exists(), "a refused sweep leaves no directory"
    for bad in ("many", "0", "-3"):
        monkeypatch.setenv("ROBOTADAPT_MAX_SWEEP_RUNS", bad)
        with pytest.raises(ConfigError, match=rf"ROBOTADAPT_MAX_SWEEP_RUNS: expected a positive integer, got '{bad}'"):
            plan_sweep(spec)
    monkeypatch.delenv("ROBOTADAPT_MAX_SWEEP_RUNS")
    assert max_runs_limit() == engine.MAX_RUNS == 10**6
    for bad in (0, -1, 2.5, True):
        with pytest.raises(ConfigError, match=r"max_runs: expected a positive integer"):
            plan_sweep(spec, max_runs=bad)


def test_lazy_points_equal_an_independent_expansion(base_dir):
    data = {"sweep": {"base": "base.toml", "samples": 3, "seed": 11},
            "axes": {"a": {"grid": [1.0, 2.0, 4]}, "n": {"random": "normal", "mean": 1.0, "std": 2.0},
                     "b": {"list": [[1, 2], [3, 4], [5, 6]]}, "g": {"grid": [1e-3, 1e3, 7], "scale": "log"},
                     "k": {"random": "integers", "low": -5, "high": 5}}}
    spec = parse_sweep(data, "mem.toml", base_dir=base_dir)
    product = list(itertools.product(np.linspace(1.0, 2.0, 4), [[1, 2], [3, 4], [5, 6]], np.geomspace(1e-3, 1e3, 7)))
    count = len(product) * 3
    rng = np.random.default_rng(11)
    normal, integers = rng.normal(1.0, 2.0, count), rng.integers(-5, 5, count)
    expected = [{"a": float(a), "b": b, "g": float(g), "n": float(normal[i]), "k": int(integers[i])}
                for i, (a, b, g) in enumerate(p for p in product for _ in range(3))]
    points = spec.lazy_points()
    assert len(points) == spec.point_count == count == 252
    assert [points[i] for i in range(count)] == expected and list(points) == expected == spec.points()
    assert points[-1] == expected[-1] and points[5:9] == expected[5:9]
    with pytest.raises(IndexError):
        points[count]
    assert list(points[0]) == ["a", "b", "g", "n", "k"], "grid/list keys first, then the random ones"


# ---------------------------------------------------------------------------------------------
# 6. arguments of run_sweep


@pytest.mark.parametrize("arguments, message", [
    ({"retries": -1}, r"retries: expected an integer >= 0 .*got -1"),
    ({"retries": 1.5}, r"retries: expected an integer >= 0 .*got 1.5"),
    ({"restart": "yes"}, r"restart: expected True or False, got 'yes'"),
])
def test_bad_run_sweep_arguments(base_dir, arguments, message):
    spec = load_sweep(sweep_file(base_dir, AXES, HEAD))
    with pytest.raises(ConfigError, match=message):
        run_sweep(spec, base_dir / "out", **arguments)
    assert not (base_dir / "out").exists()


def test_out_that_is_a_file(base_dir):
    (base_dir / "taken").write_text("not a directory")
    with pytest.raises(ConfigError, match=r"taken: the sweep's output directory is a file"):
        run_sweep(load_sweep(sweep_file(base_dir, AXES, HEAD)), base_dir / "taken")


# ---------------------------------------------------------------------------------------------
# 7. the rows of the "Sweep" section of docs/errors.md, through the command line


def _sweep(tmp, axes: str = AXES, head: str = HEAD) -> str:
    (tmp / "base.toml").write_text(BASE)
    return sweep_file(tmp, axes, head)


def _interrupted(tmp, monkeypatch=None, edit=None, manifest=None) -> list[str]:
    """``robotadapt sweep`` resuming into the directory an interrupted sweep left (its manifest, no part yet),
    after ``edit(tmp)``; ``manifest(data)`` rewrites the manifest first."""
    path = _sweep(tmp)
    out = tmp / "out"
    out.mkdir()
    engine._check_manifest(out, plan_sweep(load_sweep(path)))
    if manifest is not None:
        (out / "manifest.json").write_text(json.dumps(manifest(json.loads((out / "manifest.json").read_text()))))
    if edit is not None:
        edit(tmp)
    return ["sweep", path, "--out", str(out), "--no-progress"]


def _parts_without_manifest(tmp) -> list[str]:
    (tmp / "out" / "chunks").mkdir(parents=True)
    (tmp / "out" / "chunks" / "chunk-00000.parquet").write_bytes(b"PAR1")
    return ["sweep", _sweep(tmp), "--out", str(tmp / "out"), "--no-progress"]


def _latin1_sweep(tmp) -> list[str]:
    (tmp / "sweep.toml").write_bytes('[sweep]\nbase = "café.toml"\n'.encode("latin-1"))
    return ["sweep", str(tmp / "sweep.toml"), "--out", str(tmp / "out"), "--no-progress"]


def _edit_base(tmp):
    (tmp / "base.toml").write_text(BASE.replace("mass = 150.0", "mass = 160.0"))


def _run(tmp, axes: str = AXES, head: str = HEAD) -> list[str]:
    return ["sweep", _sweep(tmp, axes, head), "--out", str(tmp / "out"), "--no-progress"]


CASES = {
    "sweep-file-not-utf8": lambda tmp, mp: _latin1_sweep(tmp),
    "sweep-no-axes": lambda tmp, mp: _run(tmp, axes=""),
    "sweep-axis-index": lambda tmp, mp: _run(tmp, '"controllers[9].x" = [1.0, 2.0]\n'),
    "sweep-axis-unknown-key": lambda tmp, mp: _run(tmp, '"plant.nosuch" = [1.0, 2.0]\n'),
    "sweep-axis-key-syntax": lambda tmp, mp: _run(tmp, '"a..b" = [1, 2]\n'),
    "sweep-axis-not-finite": lambda tmp, mp: _run(tmp, '"events[0].mass" = { grid = [10.0, inf, 3] }\n'),
    "sweep-axis-bad-value": lambda tmp, mp: _run(tmp, f'"noise.seed" = [1, {2**63}, 2]\n',
                                                 'chunk_size = 3\ncontrollers = ["computed_torque"]'),
    "sweep-too-many-runs": lambda tmp, mp: _run(tmp, '"events[0].mass" = { grid = [10.0, 225.0, 100000] }\n'
                                                     '"simulation.duration" = { grid = [0.1, 1.0, 100000] }\n'),
    "sweep-max-runs-variable": lambda tmp, mp: (mp.setenv("ROBOTADAPT_MAX_SWEEP_RUNS", "many"), _run(tmp))[1],
    "sweep-resume-edited-base": lambda tmp, mp: _interrupted(tmp, edit=_edit_base),
    "sweep-resume-other-axes": lambda tmp, mp: _interrupted(
        tmp, edit=lambda t: sweep_file(t, AXES.replace("120.0", "130.0"), HEAD)),
    "sweep-resume-other-version": lambda tmp, mp: _interrupted(
        tmp, edit=lambda t: mp.setattr(robotadapt, "__version__", "99.0")),
    "sweep-resume-old-manifest": lambda tmp, mp: _interrupted(
        tmp, manifest=lambda data: {**data, "format": 1, "fingerprint": None, "digest": "0123456789abcdef"}),
    "sweep-parts-without-manifest": lambda tmp, mp: _parts_without_manifest(tmp),
}
"""Id of ``docs/errors.md`` ("Sweep") -> ``build(tmp_path, monkeypatch)`` giving the argv of ``robotadapt``."""

ERROR_IDS = frozenset(CASES)
"""The ids of ``docs/errors.md`` whose tests live in this file."""


@pytest.mark.parametrize("identifier", sorted(CASES))
def test_documented_bad_input(identifier, tmp_path, monkeypatch, capsys):
    from test_hardening_cli import documented, run_cli

    row = documented(identifier)
    assert row.section == "Sweep"
    monkeypatch.chdir(tmp_path)
    monkeypatch.delenv("ROBOTADAPT_MAX_SWEEP_RUNS", raising=False)
    monkeypatch.delenv("ROBOTADAPT_DEBUG", raising=False)
    status, out, err = run_cli(CASES[identifier](tmp_path, monkeypatch), capsys)
    assert status == int(row.status), err
    assert row.excerpt in err, err
    assert "Traceback" not in err
    if status == 2:
        assert len(err.strip().splitlines()) == 1 and out == "", err
        assert not (tmp_path / "out" / "chunks").exists() or identifier == "sweep-parts-without-manifest", \
            "nothing ran"
