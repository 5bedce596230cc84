"""The native batch loop across SIMD lanes, and metrics accumulated inside it.

A batch of at least ``native._program.LANES`` runs goes through the lane loop (blocks of
``LANES`` runs in struct-of-arrays layout, one ``#pragma omp simd`` loop per sample); a single
run goes through the scalar loop. Both loops run the same emitted step, so on a step of
arithmetic and ``sqrt`` only (a Cartesian robot) the lanes must reproduce every single run
bit for bit, including a batch whose size is not a multiple of the lane count (spare lanes)
and runs that fail mid-way (each lane freezes on its own); a step with ``sin``/``cos`` (the
planar 2R arm) calls glibc's vector math in the lanes (a few ulp) and agrees to 1e-12. The
oracles: the scalar loop (one run per call) and the JAX path (``backend="jax"``).

``RunMetrics`` summaries are accumulated in the loop (no time series stored); the oracles are
the same metrics computed by JAX on the recorded time series of the same native runs, and the
JAX backend's batch.

Skipped without a C compiler.
"""

from __future__ import annotations

import os

import jax.numpy as jnp
import numpy as np
import pytest
from oracles import relative_error

import robotadapt as ra
from robotadapt import native
from robotadapt.native import NativeFunction, has_compiler
from robotadapt.native import _program, _simulate
from robotadapt.native._emit import _integer_power
from robotadapt.sim import MeasurementNoise, SensorOptions, Status, payload_schedule
from robotadapt.sim.batch import Run, simulate_batch
from robotadapt.sim.cache import enable_compilation_cache

pytestmark = pytest.mark.skipif(not has_compiler(), reason="no C compiler (cc/gcc/clang) on this machine")

RTOL = 1e-12
SIGNALS = ("q", "qd", "qdd", "tau", "estimates")
PER_RUN = ("status", "failure_time", "failure_q", "failure_qd", "saturation_time", "simulated_time", "noise_std")


@pytest.fixture(scope="module", autouse=True)
def cache_dir(tmp_path_factory):
    """A fresh native library cache for this module (restored afterwards)."""
    directory = tmp_path_factory.mktemp("native-lanes-cache")
    enable_compilation_cache()
    saved = os.environ.get("ROBOTADAPT_CACHE_DIR")
    os.environ["ROBOTADAPT_CACHE_DIR"] = str(directory)
    yield directory
    if saved is None:
        os.environ.pop("ROBOTADAPT_CACHE_DIR")
    else:
        os.environ["ROBOTADAPT_CACHE_DIR"] = saved


SENSOR = SensorOptions("filtered", 0.02)
NOISE = MeasurementNoise([1e-3, 1e-3], [1e-2, 1e-2], [1e-4, 0.0])
FAILING = (3, 9)          # one in the full block, one in the partial block
SIZE = _program.LANES + 3


def cartesian_robot():
    """Two orthogonal prismatic joints: dynamics without trigonometry (the step is arithmetic and sqrt)."""
    return ra.Chain([ra.Link(a=0.0, alpha=0.0, joint="prismatic", mass=3.0, com=[0.0, 0.0, 0.1],
                             inertia=np.diag([0.1, 0.1, 0.1])),
                     ra.Link(a=0.2, alpha=-np.pi / 2, joint="prismatic", mass=1.5, com=[0.0, 0.0, 0.05],
                             inertia=np.diag([0.05, 0.05, 0.05]))])


ROBOTS = {"cartesian": cartesian_robot, "planar_2r": lambda: ra.robot("planar_2r")}


def _batch(robot="planar_2r"):
    """``SIZE`` runs (gains, payloads, seeds differ; two diverge mid-way), 0.3 s at 5 ms."""
    from robotadapt.reference import point_to_point

    arm = ROBOTS[robot]()
    reference = point_to_point([0.0, 0.5], [0.6, 1.0], duration=0.3, dt=0.005)
    runs = [Run(arm, ra.ComputedTorque(arm, 16.0 + 9.0 * k, 2 * (16.0 + 9.0 * k) ** 0.5),
                schedule=payload_schedule(arm, [(0.15, 0.5 + 0.4 * k)]), noise=NOISE, seed=k,
                torque_limit=[60.0, 25.0], divergence_bound=0.85 if k in FAILING else 1e6)
            for k in range(SIZE)]
    return arm, reference, runs


@pytest.mark.parametrize("robot, threads", [("cartesian", 1), ("cartesian", 2), ("planar_2r", 2)])
def test_lanes_equal_single_runs_and_jax(robot, threads):
    """Bit for bit on the Cartesian robot; to 1e-12 with sin/cos (vector math) on the planar arm."""
    arm, reference, runs = _batch(robot)
    assert SIZE % _program.LANES                  # a partial block: spare lanes
    _simulate._PROGRAMS.clear()
    batch = native.simulate_batch(runs, reference, sensor=SENSOR, substeps=2, threads=threads)
    programs = list(_simulate._PROGRAMS.values())
    assert len(programs) == 1 and set(programs[0]._loops) == {True}     # the lane loop ran the batch
    status = np.asarray(batch.status)
    assert [k for k in range(SIZE) if status[k] != Status.COMPLETED] == list(FAILING)
    assert all(status[k] == Status.DIVERGED for k in FAILING)
    samples = reference.t.shape[0]
    for k in FAILING:                              # failed mid-way, the other lanes went on
        assert 0.0 < float(batch.failure_time[k]) < float(reference.t[-1])
        assert float(batch.simulated_time[k]) < float(batch.simulated_time[0])
    assert float(batch.simulated_time[0]) == pytest.approx(samples * 0.005)
    for k, run in enumerate(runs):                 # the scalar loop, one run per call: the same bits
        single = native.simulate(arm, run.controller, reference, schedule=run.schedule, noise=run.noise,
                                 seed=run.seed, torque_limit=run.torque_limit,
                                 divergence_bound=run.divergence_bound, sensor=SENSOR, substeps=2, check=False)
        for name in SIGNALS + PER_RUN:
            got, expected = np.asarray(getattr(batch, name))[k], np.asarray(getattr(single, name))
            if robot == "cartesian":
                assert np.array_equal(got, expected, equal_nan=True), (k, name)
            else:
                assert relative_error(got, expected) <= RTOL, (k, name)
    expected = simulate_batch(runs, reference, sensor=SENSOR, substeps=2, backend="jax")
    for name in SIGNALS:
        for k in range(SIZE):                      # each run's signal against its own largest value
            assert relative_error(np.asarray(getattr(batch, name))[k],
                                  np.asarray(getattr(expected, name))[k]) <= RTOL, (k, name)
    for name in PER_RUN:
        assert relative_error(getattr(batch, name), getattr(expected, name)) <= RTOL, name
    assert np.array_equal(status, np.asarray(expected.status))


def test_lane_and_scalar_loops_agree_on_the_same_inputs():
    """``LoopProgram.run`` with either loop, every block split among threads: identical records."""
    arm, reference, runs = _batch("cartesian")
    _simulate._PROGRAMS.clear()
    native.simulate_batch(runs, reference, sensor=SENSOR, substeps=2, threads=1)
    program = next(iter(_simulate._PROGRAMS.values()))
    captured = {}
    original = program.run

    def capture(dyn, ref0, xs, pres, threads=1, lanes=None):
        captured.update(dyn=dyn, ref0=ref0, xs=xs, pres=pres)
        return original(dyn, ref0, xs, pres, threads=threads, lanes=lanes)

    program.run = capture
    try:
        native.simulate_batch(runs, reference, sensor=SENSOR, substeps=2, threads=1)
    finally:
        del program.run
    args = (captured["dyn"], captured["ref0"], captured["xs"], captured["pres"])
    scalar = program.run(*args, threads=1, lanes=False)
    for threads in (1, 2, 3):
        lanes = program.run(*args, threads=threads, lanes=True)
        for a, b in zip(scalar, lanes):
            assert np.array_equal(a, b, equal_nan=True), threads
    few = program.run(*(a[:5] if a is not None and a.ndim and a.shape[0] == SIZE else a for a in args),
                      threads=1, lanes=True)       # a batch smaller than one block: all but 5 lanes spare
    assert np.array_equal(few[1], scalar[1][:5], equal_nan=True)


@pytest.mark.parametrize("y", [0, 1, 2, 3, 5, 7, 8, 13, -1, -2, -3, -6])
def test_integer_power_statements_equal_xla(y):
    x = np.array([0.3, -1.7, 2.5, 1e-3, -4.0, 0.0, np.inf, np.nan])
    function = NativeFunction(lambda v: v ** y, jnp.zeros(x.shape))
    got, expected = np.asarray(function(x)), np.asarray(jnp.asarray(x) ** y)
    finite = np.isfinite(expected)
    assert np.array_equal(np.isnan(got), np.isnan(expected)) and np.array_equal(got[~finite], expected[~finite],
                                                                                 equal_nan=True)
    assert np.allclose(got[finite], expected[finite], rtol=4e-16 * max(abs(y), 1), atol=0.0)
    assert all("(" not in line.split("=", 1)[0] for line in _integer_power("v9", "v1", y, "double", True, ""))


def test_integer_power_on_integers_and_its_refusal():
    k = np.array([-3, 0, 2, 7])
    function = NativeFunction(lambda v: (v ** 3, v ** 6), jnp.zeros(k.shape, dtype=int))
    for got, exponent in zip(function(k), (3, 6)):
        assert np.array_equal(np.asarray(got), k ** exponent)
    with pytest.raises(ra.native.UnsupportedOperation, match="negative exponent"):
        _integer_power("v2", "v1", -2, "long long", False, "")


# ---------------------------------------------------------------------------------------------
# RunMetrics accumulated inside the loop


class _OnRecords:
    """The same metrics as a plain callable: the native backend records the runs and JAX reduces them."""

    def __init__(self, metrics):
        self.metrics = metrics

    def __call__(self, result, plant, schedule):
        return self.metrics(result, plant, schedule)


def assert_same_metrics(got, expected, rtol):
    assert set(got) == set(expected)
    for key, value in expected.items():
        assert relative_error(np.asarray(got[key], dtype=float), np.asarray(value, dtype=float)) <= rtol, key


def test_streaming_metrics_equal_metrics_of_the_records():
    from robotadapt.study.metrics import RunMetrics

    arm, reference, runs = _batch("cartesian")
    metrics = RunMetrics(adaptive=False, cartesian=True)
    _simulate._PROGRAMS.clear()
    got = native.simulate_batch(runs, reference, sensor=SENSOR, substeps=2, summary=metrics, threads=2)
    assert [program.n_rec for program in _simulate._PROGRAMS.values()] == [0]     # nothing recorded
    assert {"max_abs_error_after_last_event_q1", "max_cartesian_error_m", "torque_roughness_q2"} <= set(got)
    assert np.isnan(got["rms_error_q1"][list(FAILING)]).all() and np.isfinite(got["rms_error_q1"][0])
    on_records = native.simulate_batch(runs, reference, sensor=SENSOR, substeps=2, summary=_OnRecords(metrics),
                                       threads=2)
    assert_same_metrics(got, on_records, 1e-13)
    assert_same_metrics(got, simulate_batch(runs, reference, sensor=SENSOR, substeps=2, summary=metrics,
                                            backend="jax"), RTOL)


@pytest.mark.slow
def test_streaming_thesis_metrics_equal_jax():
    """The sweep's metrics of the thesis case-3 adaptive run (payload change, bounds, a failed run)."""
    import equinox as eqx

    from robotadapt import config
    from robotadapt.study import build
    from robotadapt.study.metrics import metrics_for

    scenario = config.load("thesis-case3", {"simulation.duration": 0.6, "events[0].time": 0.3})
    spec = next(c for c in scenario.controllers if c.name == "adaptive")
    plant, controller = build.build_plant(scenario), build.build_controller(scenario, spec)
    reference = build.build_reference(scenario)
    metrics = metrics_for(scenario, spec)
    assert metrics.payload_weights and metrics.lower is not None

    def runs(bounds):
        return [Run(plant, eqx.tree_at(lambda c: c.law.gamma, controller, controller.law.gamma * scale),
                    schedule=payload_schedule(plant, [(0.3, mass)]), divergence_bound=bound)
                for scale, mass, bound in zip(np.geomspace(0.5, 2.0, SIZE), np.linspace(10.0, 225.0, SIZE), bounds)]

    recorded = native.simulate_batch(runs([1e6] * SIZE), reference, threads=2)
    # Run 4 diverges where its speed or position first exceeds 99 % of its largest value.
    peak = max(np.abs(recorded.q[4]).max(), np.abs(recorded.qd[4]).max())
    batch = runs([0.99 * peak if k == 4 else 1e6 for k in range(SIZE)])
    got = native.simulate_batch(batch, reference, summary=metrics, threads=2)
    assert got["status"][4] == Status.DIVERGED and np.isnan(got["payload_change_estimate_kg"][4])
    assert np.all(np.isfinite(np.delete(got["payload_change_estimate_kg"], 4)))
    assert_same_metrics(got, native.simulate_batch(batch, reference, summary=_OnRecords(metrics), threads=2), 1e-13)
    assert_same_metrics(got, simulate_batch(batch, reference, summary=metrics, backend="jax"), RTOL)


def test_structure_key_names_the_summary():
    """Loops accumulating other metrics are other graphs on disk; an unknown summary class is not cached."""
    import equinox as eqx
    import jax

    from robotadapt.native import _graphs
    from robotadapt.sim import batch
    from robotadapt.study.metrics import RunMetrics

    arm, reference, runs = _batch("cartesian")
    prepared = batch._prepare(runs[0], reference, SENSOR)
    one = jax.tree.map(lambda leaf: jax.ShapeDtypeStruct(np.shape(leaf), leaf.dtype), prepared.dynamic)
    sensor_static = eqx.filter(SENSOR, eqx.is_array, inverse=True)

    def key(summary):
        return _graphs.structure_key(one, prepared.static.tree, prepared.splits, sensor_static, 2, 2, summary)

    keys = {key(None), key(RunMetrics(adaptive=False)), key(RunMetrics(adaptive=False, cartesian=False))}
    assert None not in keys and len(keys) == 3
    assert key(RunMetrics(adaptive=False)) == key(RunMetrics(adaptive=False))
    assert key(_OnRecords(RunMetrics(adaptive=False))) is None
