"""The native backend: C from the scalar graph, equal to the JAX path (the oracle) to 1e-12.

Skipped without a C compiler. Every library is built into a per-session cache directory,
once per module (fixtures), so the file costs seconds after the first build.
"""

from __future__ import annotations

import functools
import os
import re
import subprocess
import threading

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
import pytest
from oracles import relative_error

import robotadapt as ra
from robotadapt.control.base import Measurement, Setpoint
from robotadapt.native import (CompilerNotFound, NativeFunction, NativeUnavailable, UnsupportedOperation,
                               compile as native_compile, export_controller, has_compiler)
from robotadapt import native
from robotadapt.native import _build
from robotadapt.sim import MeasurementNoise, SensorOptions, Status, Workspace, payload_schedule
from robotadapt.sim.batch import Run, simulate_batch
from robotadapt.sim.cache import enable_compilation_cache

pytestmark = pytest.mark.skipif(not has_compiler(), reason="no C compiler (cc/gcc/clang) on this machine")

RTOL = 1e-12


@pytest.fixture(scope="module", autouse=True)
def cache_dir(tmp_path_factory):
    """A fresh native library cache for this module (restored afterwards)."""
    directory = tmp_path_factory.mktemp("native-cache")
    enable_compilation_cache()     # JAX's programs stay in the user's cache (the oracle's compiles)
    saved = os.environ.get("ROBOTADAPT_CACHE_DIR")
    os.environ["ROBOTADAPT_CACHE_DIR"] = str(directory)
    yield directory / "native"
    if saved is None:
        os.environ.pop("ROBOTADAPT_CACHE_DIR")
    else:
        os.environ["ROBOTADAPT_CACHE_DIR"] = saved


# ---------------------------------------------------------------------------------------------
# the emitter: every elementwise primitive against XLA


def _primitives(x, y, k):
    """Many primitives on float vectors ``x``, ``y`` and an int vector ``k``."""
    positive = jnp.abs(y) + 0.5
    return (
        x + y, x - y, x * y, x / positive, -x, jnp.sin(x), jnp.cos(y), jnp.tan(x), jnp.sqrt(positive),
        jnp.arctan2(x, y), x ** 3, x ** -2, jnp.square(y), jnp.maximum(x, y), jnp.minimum(x, y),
        jnp.where(x > y, x, y), jnp.abs(x), jnp.exp(x), jnp.log(positive), jnp.tanh(x), positive ** y,
        jnp.sign(x), jnp.isfinite(x / y).astype(float), jax.lax.rsqrt(positive), jnp.arccos(jnp.tanh(x)),
        jnp.arcsin(jnp.tanh(y)), jnp.arctan(x), jnp.sinh(x), jnp.cosh(y), jnp.expm1(x), jnp.log1p(positive),
        jnp.floor(x), jnp.ceil(x), jnp.round(x), jnp.clip(x, -0.5, 0.5), jnp.fmod(x, positive),
        (x >= y).astype(float), (x == y) | (x < 0), k * 3 - k // 2, (k % 3).astype(float), k.astype(float) * x,
        x.astype(int), jnp.maximum(k, 1), jax.nn.sigmoid(x), jnp.cbrt(x), jnp.exp2(y), jax.lax.erf(x),
    )


def test_every_primitive_matches_xla():
    rng = np.random.default_rng(0)
    x = np.concatenate([rng.normal(size=40) * 2, [0.0, -0.0, 1.5, -2.5, 0.5]])
    y = np.concatenate([rng.normal(size=40), [0.0, 0.0, -1.5, 2.5, np.inf]])
    k = rng.integers(-9, 10, size=x.size)
    native = NativeFunction(_primitives, x, y, k)
    expected = jax.jit(_primitives)(x, y, k)
    got = native(x, y, k)
    for index, (g, e) in enumerate(zip(got, expected)):
        assert np.asarray(g).dtype == np.asarray(e).dtype, index
        assert relative_error(g, e) <= RTOL, index


def _round_trips(y, x, u):
    """Sines and cosines of angles made by atan2 and acos, through negation, sums and differences."""
    a, b = jnp.arctan2(y, x), jnp.arccos(u)
    angles = (a, b, -b, a - b, a + 0.3, -(a - b) + a, jnp.arctan2(jnp.sin(a - b), jnp.cos(a - b)))
    return jnp.stack([f(angle) for angle in angles for f in (jnp.sin, jnp.cos)])


def test_trigonometric_round_trips_are_rewritten_and_equal_libm():
    from robotadapt.sim.scalarize import scalar_graph

    rng = np.random.default_rng(3)
    y = np.concatenate([rng.normal(size=30) * 3, [0.0, -0.0, 2.0, 1e-300]])
    x = np.concatenate([rng.normal(size=30) * 3, [0.0, 0.0, -2.0, 1e-300]])
    u = np.concatenate([rng.uniform(-1, 1, size=30), [1.0, -1.0, 0.0, 1.5]])    # 1.5: acos is NaN
    names = [node.primitive.name for node in scalar_graph(_round_trips, 0.0, 0.0, 0.0).order if node.kind == "op"]
    assert not {"sin", "cos", "atan2", "acos"} & set(names), names     # no transcendental is left
    got = NativeFunction(_round_trips, 0.0, 0.0, 0.0)(y, x, u)
    expected = np.asarray(jax.vmap(_round_trips)(y, x, u))
    assert np.array_equal(np.isnan(got), np.isnan(expected))
    np.testing.assert_allclose(got, expected, rtol=1e-13, atol=1e-15)


def test_nan_propagation_of_max_min_and_select():
    def f(a, b):
        return jnp.maximum(a, b), jnp.minimum(a, b), jnp.where(a > 0, b, a), jnp.sign(a)

    a = np.array([np.nan, 1.0, -1.0, np.nan, -0.0])
    b = np.array([1.0, np.nan, np.nan, np.nan, 0.0])
    for g, e in zip(NativeFunction(f, a, b)(a, b), jax.jit(f)(a, b)):
        assert relative_error(g, e) == 0.0


def test_batches_loop_in_c_and_match_single_calls():
    native = NativeFunction(lambda m, v: (m @ v, jnp.linalg.det(m)), np.zeros((2, 2)), np.zeros(2))
    m = np.random.default_rng(1).normal(size=(7, 3, 2, 2))
    v = np.random.default_rng(2).normal(size=(7, 3, 2))
    product, det = native(m, v)
    assert product.shape == (7, 3, 2) and det.shape == (7, 3)
    assert relative_error(product, np.einsum("...ij,...j->...i", m, v)) <= RTOL
    single = native(m[4, 1], v[4, 1])
    assert np.array_equal(single[0], product[4, 1]) and single[1] == det[4, 1]
    with pytest.raises(ra.ModelError, match="batch shape"):
        native(m, v[:3])


@pytest.mark.parametrize("fn, primitive", [
    (lambda x: jax.lax.fori_loop(0, jnp.int32(x[0] > 0) + 2, lambda i, c: c * 2.0, x), "while"),
    (lambda x: x * jax.random.uniform(jax.random.key(0), (2,)), "random"),
    (lambda x: jax.scipy.special.digamma(x), "digamma"),
])
def test_untranslatable_operation_is_named(fn, primitive):
    with pytest.raises(UnsupportedOperation, match=primitive) as info:
        NativeFunction(fn, np.ones(2))
    assert "JAX backend" in str(info.value)
    assert isinstance(info.value, NativeUnavailable)


def test_missing_compiler_is_a_clear_error(monkeypatch):
    monkeypatch.setenv("CC", "no-such-compiler-robotadapt")
    _build._compiler_for.cache_clear()
    try:
        with pytest.raises(CompilerNotFound, match="install a C compiler.*JAX backend"):
            NativeFunction(lambda x: x + 1.0, np.ones(2))
    finally:
        monkeypatch.delenv("CC")
        _build._compiler_for.cache_clear()
    assert isinstance(CompilerNotFound("x"), ra.RobotadaptError)


def test_cache_reuses_libraries_and_survives_concurrent_builds(cache_dir):
    source = "double ra_probe(double x) { return 2.0 * x; }\n"
    paths, errors = [], []

    def build():
        try:
            paths.append(_build.build(source))
        except Exception as error:   # noqa: BLE001 - reported below
            errors.append(error)

    threads = [threading.Thread(target=build) for _ in range(6)]
    for thread in threads:
        thread.start()
    for thread in threads:
        thread.join()
    assert not errors and len(set(paths)) == 1
    path = paths[0]
    assert path.parent == cache_dir and path.name.startswith("ra_")
    stamp = path.stat().st_mtime_ns
    assert _build.build(source) == path and path.stat().st_mtime_ns == stamp     # not rebuilt
    assert not [p for p in cache_dir.iterdir() if p.name.startswith(".")]        # no temporary left
    assert _build.build(source + "\n") != path                                    # keyed by the source
    assert "-ffast-math" not in _build.FLAGS and "-ffp-contract=off" in _build.FLAGS


# ---------------------------------------------------------------------------------------------
# native dynamics against the JAX functions


MODELS = {
    "sam-complex": (lambda: ra.sam.complex_model(ra.sam.TABLE_4_1_TRUE), np.array([0.3, 1.1]), np.array([0.5, 0.4])),
    "planar_2r": (lambda: ra.robot("planar_2r"), np.zeros(2), np.ones(2)),
    "puma560": (lambda: ra.robot("puma560"), np.zeros(6), np.ones(6)),
    "ur5": (lambda: ra.robot("ur5"), np.zeros(6), np.ones(6)),
}


@functools.cache
def _dynamics(name):
    """The model, its native dynamics and a batch of 4 states (built once per name)."""
    build, centre, spread = MODELS[name]
    model = build()
    rng = np.random.default_rng(3)
    n = model.n_dof
    q = centre + spread * rng.uniform(-1, 1, size=(4, n))
    qd, qdd = rng.normal(size=(2, 4, n))
    return model, native_compile(model), q, qd, qdd


FUNCTIONS = ("rnea", "mass_matrix", "mvg", "forward_dynamics", "regressor")
# The fast core: every function on planar_2r, the physics-bearing ones on the others (the
# forward dynamics holds M and the bias); the rest, whose builds or eager references take
# seconds each, is marked slow.
FAST = {"planar_2r": FUNCTIONS, "sam-complex": ("rnea", "forward_dynamics"), "ur5": ("rnea", "forward_dynamics"),
        "puma560": ("rnea",)}


@pytest.mark.parametrize("model_name, name", [
    pytest.param(model, name, marks=() if name in FAST[model] else pytest.mark.slow)
    for model in sorted(MODELS) for name in FUNCTIONS])
def test_native_dynamics_equal_jax(model_name, name):
    model, native, q, qd, qdd = _dynamics(model_name)
    args = {"rnea": (q, qd, qdd), "mass_matrix": (q,), "mvg": (q, qd), "forward_dynamics": (q, qd, qdd),
            "regressor": (q, qd, qdd)}[name]
    reference = {"rnea": ra.inverse_dynamics, "mass_matrix": ra.mass_matrix, "mvg": ra.mvg,
                 "forward_dynamics": ra.forward_dynamics, "regressor": ra.regressor}[name]
    expected = reference(model, *args)           # eager, batched over the leading axis
    batch = getattr(native, name)(*args)
    single = getattr(native, name)(*(a[1] for a in args))
    for got, want, one in zip(jax.tree.leaves(batch), jax.tree.leaves(expected), jax.tree.leaves(single)):
        assert relative_error(got, want) <= RTOL
        assert np.array_equal(one, got[1])


@pytest.mark.parametrize("model_name", ["planar_2r", pytest.param("ur5", marks=pytest.mark.slow)])
def test_chain_rnea_is_the_newton_euler_recursion(model_name):
    model, native, q, qd, qdd = _dynamics(model_name)
    assert relative_error(native.rnea(q, qd, qdd), ra.rnea(model, q, qd, qdd)) <= RTOL
    # an identity the JAX path does not enter: Y p = tau
    tau = np.einsum("bij,j->bi", native.regressor(q, qd, qdd), np.asarray(ra.inertial_parameters(model)))
    assert relative_error(tau, native.rnea(q, qd, qdd)) <= 1e-10


# ---------------------------------------------------------------------------------------------
# controller export


@pytest.fixture(scope="module")
def thesis_adaptive():
    from robotadapt.config import load
    from robotadapt.study.build import build_controller

    scenario = load("thesis-case3")
    spec = next(spec for spec in scenario.controllers if spec.name == "adaptive")
    return build_controller(scenario, spec)


def _tracking_run(n_samples=3000, dt=1e-3):
    """A trajectory with tracking errors, as a closed loop under a payload step would show."""
    t = np.arange(n_samples) * dt
    q_d = np.stack([0.4 * np.sin(1.3 * t), 1.0 + 0.3 * np.sin(0.9 * t)], axis=1)
    qd_d = np.stack([0.52 * np.cos(1.3 * t), 0.27 * np.cos(0.9 * t)], axis=1)
    qdd_d = np.stack([-0.676 * np.sin(1.3 * t), -0.243 * np.sin(0.9 * t)], axis=1)
    error = 0.02 * np.exp(-t)[:, None] * np.stack([np.sin(7 * t), np.cos(5 * t)], axis=1) + 0.01 * (t > 2.0)[:, None]
    return t, Measurement(q_d - error, qd_d - 5 * error, qdd_d), Setpoint(q_d, qd_d, qdd_d)


@pytest.fixture(scope="module")
def exported(thesis_adaptive, tmp_path_factory):
    t, measurement, setpoint = _tracking_run()
    directory = tmp_path_factory.mktemp("export")
    out = export_controller(thesis_adaptive, directory, "adaptive", t=t, measurement=measurement,
                            setpoint=setpoint, dt=1e-3)
    build = subprocess.run(["make", "-C", str(directory), "adaptive_check", "adaptive.o"], capture_output=True,
                           text=True)
    assert build.returncode == 0, build.stderr
    assert "warning" not in build.stderr
    return out


def _check(directory, *extra):
    return subprocess.run(["make", "-s", "-C", str(directory), "check", *extra], capture_output=True, text=True)


def test_exported_step_matches_python_controller(exported):
    result = _check(exported.directory)
    assert result.returncode == 0, result.stdout + result.stderr
    worst = float(re.search(r"largest mismatch (\S+)", result.stdout).group(1))
    assert worst <= RTOL
    assert re.search(r"[0-9.]+ ns per step", result.stdout)
    assert exported.samples == 3000 and exported.step_operations > 50


def test_makefile_check_fails_on_a_wrong_vector(exported):
    lines = exported.files["vectors"].read_text().splitlines()
    row = lines[1500].split()
    in_count = int(lines[0].split()[1])
    tau = float.fromhex(row[in_count])
    row[in_count] = (tau * (1 + 1e-9)).hex()            # one torque off by 1e-9 relative
    bad = exported.directory / "bad_vectors.txt"
    bad.write_text("\n".join(lines[:1500] + [" ".join(row)] + lines[1501:]) + "\n")
    result = _check(exported.directory, f"VECTORS={bad.name}")
    assert result.returncode != 0
    assert "1 outputs over it" in result.stdout
    state = float.fromhex(row[in_count - 1])             # a wrong state input breaks the next state too
    row[in_count - 1] = (state * (1 + 1e-6)).hex()
    bad.write_text("\n".join(lines[:1500] + [" ".join(row)] + lines[1501:]) + "\n")
    assert _check(exported.directory, f"VECTORS={bad.name}").returncode != 0


def test_exported_source_is_self_contained(exported):
    source = exported.files["source"].read_text()
    includes = re.findall(r"#include\s+(\S+)", source)
    assert includes == ["<math.h>", '"adaptive.h"']
    for forbidden in ("malloc", "free(", "printf", "static double", "static int"):
        assert forbidden not in source
    header = exported.files["header"].read_text()
    assert "adaptive_params" in header and "double estimate[4];" in header and "double kp[2];" in header


def test_export_rejects_bad_input(thesis_adaptive, tmp_path):
    t, measurement, setpoint = _tracking_run(10)
    with pytest.raises(ra.ModelError, match="C identifier"):
        export_controller(thesis_adaptive, tmp_path, "1bad", t=t, measurement=measurement, setpoint=setpoint, dt=1e-3)
    short = Measurement(measurement.q[:5], measurement.qd, measurement.qdd)
    with pytest.raises(ra.ModelError, match=r"measurement.q has shape \(5, 2\)"):
        export_controller(thesis_adaptive, tmp_path, "ok", t=t, measurement=short, setpoint=setpoint, dt=1e-3)


@pytest.mark.slow
def test_export_c_command_on_the_thesis_controller_passes_make_check(tmp_path, capsys):
    """``robotadapt export-c thesis-case3 --controller adaptive --out DIR && make -C DIR check``."""
    from robotadapt import cli

    assert cli.main(["export-c", "thesis-case3", "--controller", "adaptive", "--out", str(tmp_path)]) == 0
    assert "3000 test vectors" in capsys.readouterr().out
    result = _check(tmp_path)
    assert result.returncode == 0, result.stdout + result.stderr
    assert cli.main(["export-c", "thesis-case3", "--controller", "nope", "--out", str(tmp_path / "x")]) == 2
    assert "its controllers are ['adaptive'," in capsys.readouterr().err


@pytest.mark.slow
def test_export_c_of_the_augmented_controller_passes_make_check(tmp_path, capsys):
    """The augmented model adds its forces by a scatter-add (scalarised with known indices); the
    shortened run keeps only the events inside it."""
    from robotadapt import cli

    assert cli.main(["export-c", "thesis-case3", "--controller", "adaptive_augmented", "--out", str(tmp_path),
                     "--samples", "400"]) == 0
    assert "400 test vectors" in capsys.readouterr().out
    result = _check(tmp_path)
    assert result.returncode == 0, result.stdout + result.stderr


# ---------------------------------------------------------------------------------------------
# the whole closed loop in C against the JAX path (robotadapt.sim.simulate / simulate_batch)



SIGNALS = ("q", "qd", "qdd", "tau", "estimates")
SUMMARY_FIELDS = ("status", "failure_time", "failure_q", "failure_qd", "saturation_time", "simulated_time",
                  "workspace_exit_time", "time_outside_workspace", "noise_std")
LARGEST = {}      # signal -> largest native-vs-JAX relative disagreement seen (printed by the last test)


def assert_same_run(got, expected, rtol=RTOL):
    """Trajectories sample by sample within ``rtol`` of each signal's largest value; equal statuses."""
    for name in SIGNALS:
        error = relative_error(getattr(got, name), getattr(expected, name))
        LARGEST[name] = max(LARGEST.get(name, 0.0), error)
        assert error <= rtol, (name, error)
    for name in SUMMARY_FIELDS:
        g, e = getattr(got, name), getattr(expected, name)
        assert (g is None) == (e is None), name
        if g is not None:
            assert relative_error(g, e) <= rtol, name
    assert np.array_equal(np.asarray(got.status), np.asarray(expected.status))
    assert got.coordinate_names == expected.coordinate_names and got.parameter_names == expected.parameter_names


@functools.cache
def _small_loop():
    """planar_2r under computed torque, 0.3 s, a 3 kg payload picked up at 0.15 s (a large error)."""
    from robotadapt.reference import point_to_point

    arm = ra.robot("planar_2r")
    reference = point_to_point([0.0, 0.5], [0.6, 1.0], duration=0.3, dt=0.005)
    schedule = payload_schedule(arm, [(0.15, 3.0)])
    return arm, ra.ComputedTorque(arm, 100.0, 20.0), reference, schedule


# Noise, quantisation, the filtered acceleration sensor, torque limits and two RK4 sub-steps:
# every stage of the loop. The status cases differ from it in values only (one program each side).
OPTIONS = {"noise": MeasurementNoise([1e-3, 1e-3], [1e-2, 1e-2], [1e-4, 0.0]), "seed": 11,
           "sensor": SensorOptions("filtered", 0.02), "torque_limit": [60.0, 25.0], "substeps": 2}


@pytest.mark.parametrize("changes, status", [
    ({}, Status.COMPLETED),
    ({"divergence_bound": 0.85}, Status.DIVERGED),
    ({"workspace": ([-np.inf, -np.inf], [np.inf, 1.2])}, Status.LEFT_WORKSPACE),
    ({"workspace": Workspace([-np.inf, -np.inf], [np.inf, 1.2], stop=False)}, Status.COMPLETED),
], ids=["completed", "diverged", "left-workspace", "outside-recorded"])
def test_native_loop_equals_jax_sample_by_sample(changes, status):
    plant, controller, reference, schedule = _small_loop()
    options = {**OPTIONS, **changes}
    expected = ra.simulate(plant, controller, reference, schedule=schedule, check=False, backend="jax", **options)
    got = native.simulate(plant, controller, reference, schedule=schedule, check=False, **options)
    assert int(expected.status) == status
    assert_same_run(got, expected)
    assert np.asarray(expected.saturation_time).max() > 0          # the limits are exercised
    if status:
        assert np.isfinite(got.failure_time) and got.failure_time == expected.failure_time
        with pytest.raises(ra.SimulationError):
            native.simulate(plant, controller, reference, schedule=schedule, **options)
    if "workspace" in changes:
        assert np.isfinite(got.workspace_exit_time)


def test_native_batch_equals_native_runs_across_threads():
    plant, controller, reference, _ = _small_loop()
    runs = [Run(plant, ra.ComputedTorque(plant, kp, 2 * kp ** 0.5),
                schedule=payload_schedule(plant, [(0.15, mass)]), noise=OPTIONS["noise"], seed=seed,
                torque_limit=OPTIONS["torque_limit"])
            for seed, (kp, mass) in enumerate([(16.0, 1.0), (36.0, 2.0), (64.0, 3.0), (100.0, 4.0), (49.0, 0.5)])]
    batch = native.simulate_batch(runs, reference, sensor=OPTIONS["sensor"], substeps=2, threads=2, block_size=2)
    assert batch.q.shape == (5, reference.t.shape[0], 2) and batch.t.shape == reference.t.shape
    for index in (0, 3, 4):
        run = runs[index]
        single = native.simulate(plant, run.controller, reference, schedule=run.schedule, noise=run.noise,
                                 seed=run.seed, torque_limit=run.torque_limit, sensor=OPTIONS["sensor"], substeps=2,
                                 check=False)
        for name in SIGNALS + ("status", "saturation_time"):
            assert np.array_equal(getattr(single, name), getattr(batch, name)[index]), (index, name)
    assert len({float(batch.qd[k, 5, 0]) for k in range(5)}) == 5       # the runs differ (seeds, gains)
    with pytest.raises(ra.ModelError, match="threads"):
        native.simulate_batch(runs, reference, threads=0)


@pytest.mark.slow
def test_native_batch_equals_jax_batch_with_summary():
    from robotadapt.study.metrics import RunMetrics

    plant, controller, reference, _ = _small_loop()
    runs = [Run(plant, ra.ComputedTorque(plant, kp, 2 * kp ** 0.5),
                schedule=payload_schedule(plant, [(0.15, mass)]), noise=OPTIONS["noise"], seed=seed)
            for seed, (kp, mass) in enumerate([(16.0, 1.0), (36.0, 2.0), (64.0, 3.0)])]
    assert_same_run(native.simulate_batch(runs, reference, threads=2), simulate_batch(runs, reference, backend="jax"))
    metrics = RunMetrics(adaptive=False)   # computed-torque runs: no estimates
    expected = simulate_batch(runs, reference, summary=metrics, backend="jax")
    got = native.simulate_batch(runs, reference, summary=metrics, threads=2)
    assert set(got) == set(expected)
    for key, value in expected.items():
        assert relative_error(got[key], value) <= RTOL, key


class _Looping(ra.ComputedTorque):
    """Computed torque whose gain goes through a loop with a trip count of the state (no C translation)."""

    def __call__(self, t, measurement, setpoint, state, dt):
        tau, state = super().__call__(t, measurement, setpoint, state, dt)
        trips = (measurement.q[0] > 0.1).astype(int) + 1
        return tau * jax.lax.fori_loop(0, trips, lambda i, c: c * 1.0, jnp.ones(())), state


class _SampleLoop(ra.ComputedTorque):
    """Computed torque scaled by a loop whose trip count depends on the sample time only."""

    def __call__(self, t, measurement, setpoint, state, dt):
        tau, state = super().__call__(t, measurement, setpoint, state, dt)
        scale = jax.lax.fori_loop(0, (t > 0.1).astype(int) + 1, lambda i, c: c * 1.5, jnp.ones(()))
        return tau * scale, state


@pytest.mark.slow
def test_untranslatable_operation_of_the_sample_alone_is_evaluated_by_jax():
    """Like the noise draws: values of the sample's inputs alone that C cannot compute come from JAX."""
    plant, _, reference, schedule = _small_loop()
    law = _SampleLoop(plant, 100.0, 20.0)
    got = native.simulate(plant, law, reference, schedule=schedule, check=False)
    expected = ra.simulate(plant, law, reference, schedule=schedule, check=False, backend="jax")
    assert_same_run(got, expected)


@pytest.mark.slow
def test_untranslatable_loop_is_named_and_falls_back():
    plant, controller, reference, schedule = _small_loop()
    looping = _Looping(plant, 100.0, 20.0)
    with pytest.raises(UnsupportedOperation, match="'while'") as info:
        native.simulate(plant, looping, reference)
    assert isinstance(info.value, NativeUnavailable) and "JAX backend" in str(info.value)
    lines, calls = [], []
    result = native.with_fallback(native.simulate, lambda *args, **kwargs: calls.append((args, kwargs)) or "jax",
                                  plant, looping, reference, schedule=schedule, report=lines.append)
    assert result == "jax" and calls == [((plant, looping, reference), {"schedule": schedule})]
    assert len(lines) == 1 and "using the JAX backend" in lines[0] and "'while'" in lines[0] and "\n" not in lines[0]


def _scenario_runs(name, duration, event_time):
    """A built-in scenario shortened to ``duration`` s, its first event moved to ``event_time``."""
    from robotadapt.config import load
    from robotadapt.study.build import build_controller, build_plant, build_reference, build_run_options, build_schedule

    scenario = load(name, {"simulation.duration": duration, "events[0].time": event_time})
    plant = build_plant(scenario)
    reference = build_reference(scenario)
    schedule = build_schedule(scenario, plant)
    options = build_run_options(scenario)
    return [(spec.name, plant, build_controller(scenario, spec), reference, schedule, scenario.simulation.substeps,
             options) for spec in scenario.controllers]


@pytest.mark.slow
@pytest.mark.parametrize("name, duration, event", [("thesis-case3", 0.6, 0.3), ("ur5-payload", 0.3, 0.15)])
def test_builtin_scenario_trajectories_equal_on_both_backends(name, duration, event):
    for run, plant, controller, reference, schedule, substeps, options in _scenario_runs(name, duration, event):
        expected = ra.simulate(plant, controller, reference, schedule=schedule, substeps=substeps, check=False,
                               backend="jax", **options)
        got = native.simulate(plant, controller, reference, schedule=schedule, substeps=substeps, check=False,
                              **options)
        assert_same_run(got, expected)
        print(f"\n{name} {run}: status {int(got.status)}, largest native-vs-JAX relative disagreement so far "
              f"{ {key: f'{value:.2e}' for key, value in LARGEST.items()} }")


def test_simulate_names_an_unknown_backend_before_any_work():
    arm = ra.robot("planar_2r")
    controller = ra.ComputedTorque(arm, kp=36.0, kv=12.0)
    reference = ra.reference.point_to_point([0.0, 0.5], [0.3, 1.0], duration=0.05, dt=0.01)
    with pytest.raises(ra.ConfigError, match="unknown simulation backend 'gpu'; known: jax, native"):
        ra.simulate(arm, controller, reference, backend="gpu")


# ---------------------------------------------------------------------------------------------
# the on-disk cache of traced loops (robotadapt.native._graphs)


def test_a_second_process_loads_the_traced_loop_instead_of_tracing(cache_dir, monkeypatch):
    from robotadapt.native import _graphs, _program, _simulate

    plant, controller, reference, schedule = _small_loop()
    options = {"torque_limit": [60.0, 25.0], "substeps": 3}       # a structure no other test builds
    _simulate._PROGRAMS.clear()
    traced = native.simulate(plant, controller, reference, schedule=schedule, check=False, **options)
    entries = list((cache_dir / "graphs").glob("*.pkl"))
    assert entries and not list((cache_dir / "graphs").glob("*.tmp"))
    _simulate._PROGRAMS.clear()                                      # as a new process finds it

    def no_trace(*args, **kwargs):
        raise AssertionError("traced although the loop is cached")

    monkeypatch.setattr(_program, "scalar_graph", no_trace)
    other = ra.ComputedTorque(plant, 64.0, 16.0)                    # other numbers, same structure
    loaded = native.simulate(plant, controller, reference, schedule=schedule, check=False, **options)
    assert next(iter(_simulate._PROGRAMS.values())).cached
    for name in SIGNALS + ("status", "saturation_time", "failure_time"):
        assert np.array_equal(getattr(loaded, name), getattr(traced, name), equal_nan=True), name
    native.simulate(plant, other, reference, schedule=schedule, check=False, **options)
    # A damaged entry is ignored (traced again) and rewritten.
    for entry in entries:
        entry.write_bytes(b"not a pickle")
    assert _graphs.load(entries[0].stem) is None


def test_structure_key_separates_structures_and_refuses_unknown_code():
    from robotadapt.native import _graphs
    from robotadapt.sim import batch

    plant, controller, reference, schedule = _small_loop()

    def key(run, sensor=None, substeps=4):
        prepared = batch._prepare(run, reference, SensorOptions() if sensor is None else sensor)
        one = jax.tree.map(lambda leaf: jax.ShapeDtypeStruct(np.shape(leaf), leaf.dtype), prepared.dynamic)
        sensor_static = eqx.filter(SensorOptions() if sensor is None else sensor, eqx.is_array, inverse=True)
        return _graphs.structure_key(one, prepared.static.tree, prepared.splits, sensor_static, substeps, 2)

    base = key(Run(plant, controller, schedule=schedule))
    assert base is not None and len(base) == 64
    assert key(Run(plant, ra.ComputedTorque(plant, 9.0, 6.0), schedule=payload_schedule(plant, [(0.1, 7.0)]))) == base
    assert key(Run(plant, controller, schedule=schedule), substeps=2) != base
    assert key(Run(plant, controller, schedule=schedule), sensor=SensorOptions("filtered")) != base
    assert key(Run(plant, controller)) != base                                      # no events
    assert key(Run(plant, controller, schedule=schedule, noise=OPTIONS["noise"])) != base
    # A class defined outside robotadapt: its code is not in the key, so it is never cached on disk.
    assert key(Run(plant, _SampleLoop(plant, 100.0, 20.0), schedule=schedule)) is None
