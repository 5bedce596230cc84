"""Start-up cost: what a command imports, and the on-disk cache of precomputed references.

Import checks run in a fresh interpreter and look at ``sys.modules`` (this process already
holds everything), never at the wall clock. The reference cache is checked against the
generator itself: an entry read back is bit-for-bit the freshly computed trajectory, a second
process reads it without running the integrator (which is made to fail there), and any changed
input misses.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import textwrap

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from robotadapt.errors import ModelError
from robotadapt.reference import FunctionTaskMap, PushProfile, _admittance, _cache, admittance
from robotadapt.sam._push import sam_task_map

SCIPY_AND_PLOTTING = ("scipy", "matplotlib", "pandas", "dask", "xarray")
"""Packages that importing the library's numeric core, the pipeline or the report data must not pull in."""


def _imported_after(statement: str, watched) -> list[str]:
    code = (f"import json, sys\n{statement}\n"
            f"print(json.dumps(sorted({{name.split('.')[0] for name in sys.modules}} & set({list(watched)!r}))))")
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=180)
    assert done.returncode == 0, done.stderr
    return json.loads(done.stdout.strip().splitlines()[-1])


@pytest.mark.parametrize("statement", [
    "import robotadapt.control, robotadapt.control.gains",
    "import robotadapt.reference._admittance, robotadapt.reference._transducer, robotadapt.reference._forces, "
    "robotadapt.reference._recorded",
    "import robotadapt.pipeline, robotadapt.study.build, robotadapt.study.run",   # what `robotadapt run` imports
    "import robotadapt.report",
], ids=["control", "reference", "pipeline", "report"])
def test_numeric_modules_import_no_scipy_or_plotting(statement):
    assert _imported_after(statement, SCIPY_AND_PLOTTING) == [], statement


def test_the_command_line_imports_no_numeric_stack():
    watched = SCIPY_AND_PLOTTING + ("jax", "numpy", "equinox", "sympy")
    assert _imported_after("import robotadapt.cli; robotadapt.cli.build_parser()", watched) == []


def test_gain_design_still_reaches_scipy_when_called():
    """The lazy imports: the functions that need scipy import it themselves (oracles: closed forms)."""
    from robotadapt.control.gains import design_pd_gains, lyapunov_matrices

    zeta, ts = 0.7, 0.5
    gains = design_pd_gains(damping_ratio=zeta, settling_time=ts, n_joints=1, rule="exact")   # brentq
    wn = float(np.sqrt(np.asarray(gains.kp)[0]))
    beta = np.sqrt(1.0 - zeta**2)
    error = np.exp(-zeta * wn * ts) * (np.cos(beta * wn * ts) + zeta / beta * np.sin(beta * wn * ts))
    assert abs(abs(error) - 0.02) < 1e-9                  # the free response leaves the 2 % band at ts
    kp, kv, psi, Q = 4.0, 3.0, 1.0, np.diag([2.0, 3.0])
    P = np.asarray(lyapunov_matrices([kp], [kv], [psi], Q=Q).P)        # solve_continuous_lyapunov
    A = np.array([[0.0, 1.0], [-kp, -kv]])
    assert np.allclose(A.T @ P + P @ A, -Q, rtol=0, atol=1e-12)


# ------------------------------------------------------------------------------------------
# the reference cache

PUSH = PushProfile([0.0], [0.3], [[10.0, -20.0]])
ARGUMENTS = dict(k_f=0.02, duration=0.3, dt=0.01)


@pytest.fixture
def cache(tmp_path, monkeypatch):
    monkeypatch.setenv("ROBOTADAPT_CACHE_DIR", str(tmp_path))
    return tmp_path / "native" / "references"


def _arrays(trajectory):
    return {name: np.asarray(getattr(trajectory, name)) for name in ("t",) + _admittance._OUTPUTS}


def _fail(*args, **kwargs):
    raise AssertionError("the integrator ran although the trajectory is cached")


def test_a_cached_trajectory_is_the_computed_one_bit_for_bit(cache, monkeypatch):
    fresh = admittance(sam_task_map(), PUSH, [0.0, 0.8], **ARGUMENTS)
    assert len(list(cache.glob("*.npz"))) == 1
    monkeypatch.setattr(_admittance, "_admittance_core", _fail)
    again = admittance(sam_task_map(), PUSH, [0.0, 0.8], **ARGUMENTS)
    for name, value in _arrays(fresh).items():
        assert np.array_equal(value, _arrays(again)[name]), name
    assert isinstance(again.q, jax.Array) and again.dt == fresh.dt


@pytest.mark.parametrize("change", [
    dict(k_f=0.02 * (1 + 1e-15)),
    dict(duration=0.2),
    dict(dt=0.005),
    dict(q0=[0.0, 0.8 + 1e-12]),
    dict(force=PushProfile([0.0], [0.3], [[10.0, -20.0]], shape="raised_cosine")),
    dict(force=PushProfile([0.0], [0.3], [[10.0, -20.000001]])),
    dict(task_map=sam_task_map(L2=0.5)),
    dict(filter_bandwidth=30.0),
    dict(substeps=2),
    dict(q_min=[-np.inf, 0.79]),
    dict(singularity_tolerance=0.01),
], ids=lambda change: next(iter(change)))
def test_every_changed_input_misses(cache, monkeypatch, change):
    admittance(sam_task_map(), PUSH, [0.0, 0.8], **ARGUMENTS)
    monkeypatch.setattr(_admittance, "_admittance_core", _fail)
    arguments = dict(task_map=sam_task_map(), force=PUSH, q0=[0.0, 0.8], **ARGUMENTS) | change
    with pytest.raises(AssertionError, match="integrator ran"):
        admittance(arguments.pop("task_map"), arguments.pop("force"), arguments.pop("q0"), **arguments)


def test_a_rejected_path_is_never_stored(cache):
    """A path that leaves the workspace raises every time (nothing cached to skip the check)."""
    push = PushProfile([0.0], [0.3], [[0.0, 30.0]])   # radially inwards
    for _ in range(2):
        with pytest.raises(ModelError, match="leaves the workspace"):
            admittance(sam_task_map(), push, [0.0, 0.8], q_min=[-np.inf, 0.79], **ARGUMENTS)
    assert not cache.exists() or not list(cache.glob("*.npz"))


def test_code_the_key_cannot_see_is_not_cached(cache):
    polar = FunctionTaskMap(lambda q: jnp.stack([q[1] * jnp.cos(q[0]), q[1] * jnp.sin(q[0])]))
    assert _cache.reference_key("admittance", (polar, PUSH)) is None
    assert _cache.reference_key("admittance", (sam_task_map(), lambda t: jnp.zeros(2))) is None
    admittance(polar, PUSH, [0.0, 0.8], **ARGUMENTS)
    assert not cache.exists() or not list(cache.glob("*.npz"))


def test_traced_calls_bypass_the_cache(cache):
    eager = admittance(sam_task_map(), PUSH, [0.0, 0.8], **ARGUMENTS)
    entries = sorted(cache.glob("*.npz"))
    traced = jax.jit(lambda k: admittance(sam_task_map(), PUSH, jnp.array([0.0, 0.8]), k_f=k, duration=0.3,
                                          dt=0.01).q)(0.02)
    assert sorted(cache.glob("*.npz")) == entries
    np.testing.assert_allclose(np.asarray(traced), np.asarray(eager.q), rtol=1e-13, atol=0)


def test_a_corrupt_entry_is_recomputed(cache):
    fresh = admittance(sam_task_map(), PUSH, [0.0, 0.8], **ARGUMENTS)
    (entry,) = cache.glob("*.npz")
    entry.write_bytes(b"not an npz file")
    again = admittance(sam_task_map(), PUSH, [0.0, 0.8], **ARGUMENTS)
    assert np.array_equal(np.asarray(again.qdd), np.asarray(fresh.qdd))
    assert _cache.load(entry.stem, _admittance._OUTPUTS) is not None   # rewritten


def test_a_cache_that_cannot_be_written_is_skipped(tmp_path, monkeypatch):
    blocker = tmp_path / "a-file"
    blocker.write_text("the cache directory cannot be created below a file")
    monkeypatch.setenv("ROBOTADAPT_CACHE_DIR", str(blocker))
    first = admittance(sam_task_map(), PUSH, [0.0, 0.8], **ARGUMENTS)
    again = admittance(sam_task_map(), PUSH, [0.0, 0.8], **ARGUMENTS)
    assert np.array_equal(np.asarray(first.q), np.asarray(again.q))


def test_the_cache_stays_under_its_size_bound(cache, monkeypatch):
    """Least recently used entries go first: a just-read entry survives, the oldest unread ones do not."""
    for k_f in (0.01, 0.02, 0.03):
        admittance(sam_task_map(), PUSH, [0.0, 0.8], **(ARGUMENTS | dict(k_f=k_f)))
    entries = sorted(cache.glob("*.npz"), key=lambda path: path.stat().st_mtime)
    size = entries[0].stat().st_size
    for age, path in enumerate(entries):                  # distinct ages, oldest first
        os.utime(path, (1e9 + age, 1e9 + age))
    admittance(sam_task_map(), PUSH, [0.0, 0.8], **(ARGUMENTS | dict(k_f=0.01)))   # a hit: now the newest
    used = {path.name for path in cache.glob("*.npz") if path.stat().st_mtime > 1e9 + 100}
    assert len(used) == 1
    monkeypatch.setattr(_cache, "MAX_BYTES", int(2.5 * size))
    admittance(sam_task_map(), PUSH, [0.0, 0.8], **(ARGUMENTS | dict(k_f=0.04)))   # a new entry: prune
    left = {path.name for path in cache.glob("*.npz")}
    assert len(left) == 2 and used <= left


def test_the_key_follows_the_code_and_the_versions(monkeypatch):
    from robotadapt import _source

    inputs = (sam_task_map(), PUSH, 0.02)
    key = _cache.reference_key("admittance", inputs)
    assert key == _cache.reference_key("admittance", inputs) and len(key) == 64
    assert key != _cache.reference_key("other", inputs)
    monkeypatch.setattr(_source, "source_hash", lambda modules=(): "edited")
    assert _cache.reference_key("admittance", inputs) != key
    monkeypatch.undo()
    monkeypatch.setattr(np, "__version__", "0.0")
    assert _cache.reference_key("admittance", inputs) != key


_SECOND_PROCESS = textwrap.dedent("""
    import json, sys
    import numpy as np
    from robotadapt.reference import PushProfile, _admittance, admittance
    from robotadapt.sam._push import sam_task_map
    if sys.argv[1] == "cached":
        def fail(*args, **kwargs):
            raise SystemExit("the integrator ran in the second process")
        _admittance._admittance_core = fail
    trajectory = admittance(sam_task_map(), PushProfile([0.0], [0.3], [[10.0, -20.0]]), [0.0, 0.8],
                            k_f=0.02, duration=0.3, dt=0.01)
    print(json.dumps({name: np.asarray(getattr(trajectory, name)).tobytes().hex() for name in ("q", "qd", "qdd")}))
""")


def test_a_second_process_reads_the_entry_without_tracing(tmp_path):
    environment = {**os.environ, "ROBOTADAPT_CACHE_DIR": str(tmp_path)}
    outputs = []
    for mode in ("compute", "cached"):
        done = subprocess.run([sys.executable, "-c", _SECOND_PROCESS, mode], capture_output=True, text=True,
                              timeout=300, env=environment)
        assert done.returncode == 0, done.stderr
        outputs.append(json.loads(done.stdout.strip().splitlines()[-1]))
    assert outputs[0] == outputs[1]
