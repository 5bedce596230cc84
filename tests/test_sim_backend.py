"""The backend choice (robotadapt.sim.backend) and the two backends' agreement on the built-in scenarios.

The oracle of the native backend is the JAX path: every built-in scenario gives the same
status and metrics on both to <= 1e-12 relative (the trajectories sample by sample:
``tests/test_native.py``).
"""

from __future__ import annotations

import math

import pytest

import robotadapt as ra
from robotadapt.cli import build_parser
from robotadapt.config import builtin_names
from robotadapt.native import has_compiler
from robotadapt.sim import backend as backends

RTOL = 1e-12
needs_compiler = pytest.mark.skipif(not has_compiler(), reason="no C compiler (cc/gcc/clang) on this machine")


@pytest.fixture(autouse=True)
def clean_default(monkeypatch):
    monkeypatch.delenv(backends.ENVIRONMENT_VARIABLE, raising=False)
    backends.set_default_backend(None)
    backends.forget_backends_used()     # describe_backend names what ran: start each test with nothing run
    yield
    backends.set_default_backend(None)
    backends.forget_backends_used()


def test_choice_order_requested_then_process_default_then_environment_then_compiler(monkeypatch):
    assert backends.choose_backend("jax") == ("jax", "requested")
    monkeypatch.setenv(backends.ENVIRONMENT_VARIABLE, "jax")
    assert backends.choose_backend() == ("jax", "$ROBOTADAPT_BACKEND = jax")
    backends.set_default_backend("native")
    assert backends.choose_backend() == ("native", "set by set_default_backend")
    assert backends.choose_backend("jax")[0] == "jax"
    backends.set_default_backend(None)
    monkeypatch.setenv(backends.ENVIRONMENT_VARIABLE, "gpu")
    with pytest.raises(ra.ConfigError, match=r"\$ROBOTADAPT_BACKEND: unknown simulation backend 'gpu'; known: jax"):
        backends.choose_backend()
    with pytest.raises(ra.ConfigError, match="unknown simulation backend 'cuda'"):
        backends.set_default_backend("cuda")


def test_without_a_compiler_the_default_is_jax_and_the_line_says_why(monkeypatch):
    monkeypatch.setenv("CC", "/nonexistent/robotadapt-test-cc")
    name, why = backends.choose_backend()
    assert name == "jax" and "no working C compiler" in why and "\n" not in why
    line = backends.describe_backend()
    assert line.startswith("robotadapt: simulation backend jax: no working C compiler") and "\n" not in line


@needs_compiler
def test_with_a_compiler_the_default_is_native():
    name, why = backends.choose_backend()
    assert name == "native" and why.startswith("C compiler found: ")


def test_run_and_sweep_take_a_backend_option():
    parser = build_parser()
    assert parser.parse_args(["run", "thesis", "--out", "x", "--backend", "jax"]).backend == "jax"
    assert parser.parse_args(["run", "thesis", "--out", "x"]).backend is None
    assert parser.parse_args(["sweep", "s.toml", "--out", "x", "--backend", "native"]).backend == "native"
    with pytest.raises(SystemExit):
        parser.parse_args(["run", "thesis", "--out", "x", "--backend", "gpu"])


FITTED = ("best_fit.parameters", "best_fit.combinations")
"""Vectors of one least-squares solve: each entry is compared relative to the vector's largest entry
(a parameter the run does not excite, e.g. theta_g on the balanced plant, is ~1e-5 from a
solve whose other entries are ~1e2, so its rounding is relative to those)."""


RESIDUAL = "rms_residual"
RESIDUAL_RTOL = 1e-10
"""A least-squares fit's rms residual is a difference of nearly equal numbers (the data and the fit):
its rounding is relative to the data, which the metrics do not record, so it is held to 1e-10
relative to itself (measured: 2.2e-12 on thesis-case1-balanced, where the rest agrees to 1e-13)."""
FIT = "summary."
FIT_RTOL = 1e-8
"""An identification study's summary (``thesis-mismatch``: fitted parameters, standard errors, residual
curves) is least squares over the runs' logs: the fits' condition numbers (up to ~1e5 on the closed-loop
logs of a 0.6 s run) amplify the trajectories' 1e-14 rounding, measured 1.4e-10; the runs' own metrics
keep RTOL."""


def _relative_differences(got, expected, path="", scale=0.0):
    """``(path, relative difference)`` of every number of two nested metrics trees (NaN equals NaN)."""
    if isinstance(expected, dict):
        assert set(got) == set(expected), path
        if path.endswith(FITTED):
            scale = max((abs(float(v)) for v in expected.values() if isinstance(v, (int, float))), default=0.0)
        if path.endswith("residual_curves"):
            # Mean residual forces of fits along x: relative to the largest residual of the family
            # (the simple model's), the data's scale; the augmented fit's own residual is ~0.
            scale = max((abs(float(v)) for curve in expected.values() if isinstance(curve, list)
                         for v in curve if isinstance(v, (int, float)) and math.isfinite(float(v))), default=0.0)
        for key in expected:
            if key != "wall_time_s":
                yield from _relative_differences(got[key], expected[key], f"{path}.{key}".lstrip("."), scale)
    elif isinstance(expected, (list, tuple)):
        assert len(got) == len(expected), path
        if expected and all(isinstance(e, (int, float)) and not isinstance(e, bool) for e in expected):
            # A curve (a residual along the run): relative to its largest value, as the trajectories.
            scale = max(scale, max(abs(float(e)) for e in expected if math.isfinite(float(e))) if any(
                math.isfinite(float(e)) for e in expected) else 0.0)
        for index, (g, e) in enumerate(zip(got, expected)):
            yield from _relative_differences(g, e, f"{path}[{index}]", scale)
    elif isinstance(expected, (bool, str)) or expected is None:
        assert got == expected, (path, got, expected)
    else:
        g, e = float(got), float(expected)
        if math.isnan(e) or math.isinf(e):
            assert g == e or (math.isnan(g) and math.isnan(e)), (path, g, e)
        else:
            yield path, abs(g - e) / max(abs(e), scale, 1e-300) if g != e else 0.0


def _metrics(name, backend, overrides, out):
    """The ``metrics.json`` that ``robotadapt run NAME --no-report --backend BACKEND`` writes."""
    import json

    from robotadapt.commands.run import load
    from robotadapt.pipeline import run_to_directory

    backends.set_default_backend(backend)
    run_to_directory(load(name, overrides), out / backend, report=False)
    return json.loads((out / backend / "metrics.json").read_text())


def _statuses(metrics, path=""):
    """Every ``status`` entry of a metrics tree, by the path of the dict holding it."""
    found = {}
    if isinstance(metrics, dict):
        for key, value in metrics.items():
            if key == "status":
                found[path] = value
            else:
                found.update(_statuses(value, f"{path}/{key}"))
    return found


def assert_same_metrics(name, overrides, out):
    expected = _metrics(name, "jax", overrides, out)
    got = _metrics(name, "native", overrides, out)
    differences = list(_relative_differences(got, expected))
    assert differences
    assert _statuses(got) == _statuses(expected) and _statuses(expected)
    fits = [item for item in differences if item[0].startswith(FIT)]
    residuals = [item for item in differences if RESIDUAL in item[0] and not item[0].startswith(FIT)]
    others = [item for item in differences if RESIDUAL not in item[0] and not item[0].startswith(FIT)]
    path, largest = max(others, key=lambda item: item[1], default=("(no run metrics)", 0.0))
    print(f"\n{name}: largest native-vs-JAX relative metric difference {largest:.2e} at {path}"
          + (f"; least-squares residuals {max(r for _, r in residuals):.2e}" if residuals else "")
          + (f"; identification summary {max(r for _, r in fits):.2e}" if fits else ""))
    assert largest <= RTOL, (path, largest)
    assert all(r <= RESIDUAL_RTOL for _, r in residuals), max(residuals, key=lambda item: item[1])
    assert all(r <= FIT_RTOL for _, r in fits), max(fits, key=lambda item: item[1])


@pytest.mark.slow   # four controllers compiled on each backend: ~80 s on the shared machine
@needs_compiler
def test_a_short_thesis_run_has_the_same_metrics_on_both_backends(tmp_path):
    assert_same_metrics("thesis-case2", {"simulation.duration": 0.05}, tmp_path)


@pytest.mark.slow
@needs_compiler
@pytest.mark.parametrize("name", builtin_names())
def test_every_builtin_scenario_has_the_same_metrics_and_status_on_both_backends(name, tmp_path):
    from robotadapt.config import load

    scenario = load(name)
    if not getattr(scenario, "controllers", None):
        pytest.skip(f"{name} is a suite or runs no closed loop (its members are tested by name)")
    if name == "noise-robustness":
        pytest.skip("its runs take online references (the measured force), which run on JAX on either backend")
    events = scenario.events
    # Shortened to keep the test minutes long; the first event (the payload step) moved inside.
    overrides = {"simulation.duration": 0.6}
    if events:
        overrides["events[0].time"] = 0.3
    assert_same_metrics(name, overrides, tmp_path)


def test_the_summary_line_names_the_backends_that_ran_and_why():
    from robotadapt.native import NativeUnavailable

    def refuse():
        raise NativeUnavailable("operation 'foo' has no C translation")

    backends.forget_backends_used()
    try:
        assert backends.run_on_backend("native", "C compiler found", explicit=False, native=lambda: "c",
                                       jax=lambda: "x") == "c"
        with pytest.warns(UserWarning, match="using the JAX backend: operation 'foo'"):
            assert backends.run_on_backend("native", "C compiler found", explicit=False, native=refuse,
                                           jax=lambda: "x") == "x"
        line = backends.describe_backend()
        assert line == ("robotadapt: simulation backend native: C compiler found; "
                        "jax: operation 'foo' has no C translation")
        with pytest.raises(NativeUnavailable):          # asked for explicitly: no fallback
            backends.run_on_backend("native", "requested", explicit=True, native=refuse, jax=lambda: "x")
    finally:
        backends.forget_backends_used()
