"""Speed machinery: the scalarizing interpreter, geometry as constants, batches, the compile cache.

Oracles: the functions themselves evaluated by JAX as written (the scalarizer must give the same
numbers), a loop of :func:`robotadapt.simulate` calls (a batch must equal it), the array layout
of the same loop (``layout="stacked"``), RK4 with many sub-steps (for the one-step accuracy).
"""

from __future__ import annotations

import importlib

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
import pytest

import closed_loop as cl
import oracles
import robotadapt as ra
from robotadapt.control import AdaptationLaw, ComputedTorque, SpongOrtegaAdaptive
from robotadapt.errors import ModelError
from robotadapt.reference import point_to_point, sinusoids
from robotadapt.sim import MeasurementNoise, payload_schedule, simulate
from robotadapt.sim import cache
from robotadapt.sim.batch import Run, simulate_batch, structure_key
from robotadapt.sim.scalarize import scalarize, to_scalars

simulate_module = importlib.import_module("robotadapt.sim.simulate")


@pytest.fixture(scope="module", autouse=True)
def jax_backend():
    """This file tests the JAX program (layouts, padding, compilations); the native loop has tests/test_native.py."""
    from robotadapt.sim.backend import set_default_backend

    set_default_backend("jax")
    yield
    set_default_backend(None)

DT = 1e-3
DURATION = 0.3


# ---------------------------------------------------------------------------------------------
# the scalarizer against JAX evaluating the same function


def _scalar_call(fn, *args, copy_limit=None):
    """Run ``fn`` through the scalarizer under jit and stack the outputs back into arrays."""
    shapes = jax.eval_shape(fn, *args)

    @jax.jit
    def run(one, *args):
        out = scalarize(fn, *args, copy_limit=copy_limit)(one, *to_scalars(args))
        return jax.tree.map(lambda objects, ref: jnp.stack([jnp.asarray(x, dtype=ref.dtype)
                                                             for x in objects.reshape(-1)]).reshape(ref.shape)
                            if objects.size else jnp.zeros(ref.shape, ref.dtype),
                            out, shapes, is_leaf=lambda x: isinstance(x, np.ndarray))

    return run(jnp.asarray(1.0), *args)


RNG = np.random.default_rng(7)
A = jnp.asarray(RNG.normal(size=(2, 3, 4)))
B = jnp.asarray(RNG.normal(size=(2, 4, 5)))
V = jnp.asarray(RNG.normal(size=(4,)))

PROGRAMS = {
    "batched dot_general": (lambda a, b: jnp.einsum("bij,bjk->bik", a, b), (A, B)),
    "matvec and transpose": (lambda a, v: (a @ v).T, (A, V)),
    "reductions": (lambda a: (a.sum(axis=(0, 2)), a.max(axis=1), a.min(), jnp.prod(a[0], axis=0)), (A,)),
    "pad with interior and negative edges": (
        lambda a: jax.lax.pad(a, -1.5, ((1, -1, 1), (0, 2, 0), (-1, 1, 2))), (A,)),
    "concatenate, stack, broadcast, slice, rev": (
        lambda a, v: (jnp.concatenate([a[0], a[1]], axis=1)[:, ::2], jnp.stack([v, 2 * v], axis=1),
                      jnp.broadcast_to(v, (3, 4)), jnp.flip(a, axis=2)), (A, V)),
    "elementwise with folding": (lambda v: (v * 0.0 + 1.0 * v, jnp.where(v > 0, jnp.sin(v), jnp.cos(v)),
                                            jnp.clip(v, -0.5, 0.5), v ** 3, jnp.arctan2(v, 1.0 + v ** 2)), (V,)),
    "fallback: while loop and traced gather": (
        lambda v: (jax.lax.fori_loop(0, 3, lambda i, x: x * 1.5 + v, v), v[jnp.argmax(v)], jnp.cumsum(v)), (V,)),
    "constant cond and identity matrix": (
        lambda v: jax.lax.cond(True, lambda x: jnp.eye(4) @ x, lambda x: -x, v), (V,)),
    "solve_spd and linalg": (lambda a: ra.solve_spd(a[0] @ a[0].T + 3 * jnp.eye(3), a[1, :, 0]), (A,)),
}


@pytest.mark.parametrize("name", sorted(PROGRAMS))
@pytest.mark.parametrize("copy_limit", [None, 4])
def test_scalarize_matches_jax(name, copy_limit):
    fn, args = PROGRAMS[name]
    expected = jax.jit(fn)(*args)
    got = _scalar_call(fn, *args, copy_limit=copy_limit)
    for g, e in zip(jax.tree.leaves(got), jax.tree.leaves(expected)):
        oracles.compare(f"scalarize vs jax ({name})", g, e, rtol=1e-13)


def test_scalarize_forward_dynamics_of_the_constrained_plant():
    plant = ra.sam.complex_model(ra.sam.TABLE_4_1_TRUE)
    dynamic, static = eqx.partition(plant, eqx.is_array)

    def fd(dynamic, params, q, qd, tau):
        return ra.forward_dynamics(eqx.combine(dynamic, static), q, qd, tau, params)

    args = (dynamic, plant.parameters, jnp.array([0.3, 1.1]), jnp.array([0.2, -0.4]), jnp.array([40.0, -15.0]))
    oracles.compare("scalarize vs jax (constrained forward dynamics)", _scalar_call(fd, *args),
                    jax.jit(fd)(*args), rtol=1e-12)


def test_folding_removes_the_dead_arithmetic_of_a_mass_matrix():
    chain = ra.sam.complex_chain(ra.sam.TABLE_4_1_TRUE)
    q = jnp.array([0.1, 0.2, -0.9])
    # The chain closed over: its geometry and masses are constants, only q is an input.
    graph_ops = len(jax.make_jaxpr(
        lambda one, q: [jnp.asarray(x) for x in np.ravel(scalarize(lambda q: ra.mass_matrix(chain, q), q)(one, to_scalars(q)))]
    )(1.0, q).jaxpr.eqns)
    plain_ops = sum(int(np.prod(e.outvars[0].aval.shape) or 1)
                    for e in jax.make_jaxpr(lambda q: ra.mass_matrix(chain, q))(q).jaxpr.eqns)
    assert graph_ops < plain_ops / 3, (graph_ops, plain_ops)


# ---------------------------------------------------------------------------------------------
# geometry as compile-time constants


def test_split_structure_keeps_parameters_and_fixes_geometry():
    plant = ra.sam.complex_model(ra.sam.TABLE_4_1_TRUE)
    rest, split = simulate_module.split_structure(plant)
    fixed = [leaf for leaf in split[1].leaves if leaf is not None]
    # DH constants a, alpha, d, theta of 4 links and gravity; masses, COMs and inertias stay.
    assert len(fixed) == 4 * 4 + 1
    assert sum(eqx.is_array(leaf) for leaf in jax.tree.leaves(rest)) == 4 * 3
    merged = simulate_module.merge_structure(rest, split)
    q, qd, qdd = jnp.array([0.2, 1.0]), jnp.array([0.1, 0.3]), jnp.array([-0.5, 0.7])
    oracles.compare("merge_structure round trip", ra.inverse_dynamics(merged, q, qd, qdd),
                    ra.inverse_dynamics(plant, q, qd, qdd), rtol=0.0)
    model = ra.sam.simple_parameter_model()
    rest, split = simulate_module.split_structure(model)
    position = next(i for i, leaf in enumerate(jax.tree.leaves(model)) if leaf is model.matrix)
    assert eqx.is_array(rest.values) and split[1].leaves[position] is not None, "the parameter map is geometry"
    other = simulate_module.split_structure(ra.sam.simple_parameter_model(ra.sam.TABLE_4_2_ESTIMATED))[1]
    assert other == split and hash(other) == hash(split), "other parameter values share the structure"


# ---------------------------------------------------------------------------------------------
# batches against a loop


@pytest.fixture(scope="module")
def setting():
    plant = ra.sam.complex_model(ra.sam.TABLE_4_1_TRUE)
    reference = sinusoids([[0.3, 0.2]], [[0.9, 1.3]], offset=[0.0, 1.2], duration=DURATION, dt=DT)
    model = ra.sam.simple_parameter_model(ra.sam.TABLE_4_2_ESTIMATED)
    return plant, reference, model


def _adaptive(model, kp, gamma, estimate):
    law = AdaptationLaw(gamma, lower=np.zeros(4), upper=np.full(4, 1e3))
    return SpongOrtegaAdaptive(model, kp, 2 * np.sqrt(kp), cl.PSI, law, initial_estimate=estimate)


def _runs(setting, count=3):
    plant, _, model = setting
    masses, kps = (10.0, 120.0, 225.0, 60.0), (36.0, 49.0, 64.0, 25.0)
    gammas = ([1e4, 1e4, 1e3, 1e3], [2e4, 1e4, 5e3, 5e3], [1e3, 1e3, 1e4, 1e4], [1e4, 1e4, 1e4, 1e4])
    runs = []
    for i in range(count):
        estimate = np.asarray(model.parameters) * (1.0 + 0.1 * i)
        runs.append(Run(plant, _adaptive(model, kps[i], np.asarray(gammas[i]), estimate),
                        schedule=payload_schedule(plant, [(DURATION / 2, masses[i])]),
                        noise=MeasurementNoise(q_std=[1e-5, 1e-5], qd_std=[1e-4, 1e-4], q_quantum=[0.0, 0.0]),
                        torque_limit=[5e3, 5e3], seed=i))
    return runs


def test_batch_equals_a_loop_of_simulate(setting):
    plant, reference, _ = setting
    runs = _runs(setting)
    batch = simulate_batch(runs, reference, substeps=1)
    assert batch.q.shape == (len(runs),) + reference.q.shape and batch.t.shape == reference.t.shape
    for index, run in enumerate(runs):
        single = simulate(run.plant, run.controller, reference, schedule=run.schedule, noise=run.noise,
                          torque_limit=run.torque_limit, seed=run.seed, substeps=1)
        for name in ("q", "qd", "qdd", "tau", "estimates", "status"):
            oracles.compare(f"simulate_batch vs loop of simulate ({name})", np.asarray(getattr(batch, name))[index],
                            getattr(single, name), rtol=1e-9)
    spread = np.ptp(np.asarray(batch.estimates)[:, -1, 3])
    assert spread > 1e-3, "the runs must differ"


@pytest.mark.slow  # a compile of its own (10-30 s cold); the fast core keeps a sibling check
def test_batch_padding_reuses_the_program_and_drops_the_padding(setting):
    _, reference, _ = setting
    runs = _runs(setting, count=4)
    full = simulate_batch(runs, reference, substeps=1, batch_size=4)
    with cl.count_compilations() as compilations:
        part = simulate_batch(runs[:2], reference, substeps=1, batch_size=4)
    assert compilations == [], "a padded batch of the same size must not recompile"
    assert part.q.shape[0] == 2
    oracles.compare("padded batch vs full batch", part.q, np.asarray(full.q)[:2], rtol=0.0)


def test_blocks_run_through_one_program_and_give_the_same_numbers(setting):
    _, reference, _ = setting
    runs = _runs(setting, count=4)
    whole = simulate_batch(runs, reference, substeps=1, batch_size=4)   # compiled by the padding test
    simulate_batch(runs[:2], reference, substeps=1)
    with cl.count_compilations() as compilations:
        blocks = simulate_batch(runs[:3], reference, substeps=1, block_size=2)   # 2, then 1 + 1 padding
    assert compilations == [], "blocks of one size share the program of a batch of that size"
    assert blocks.q.shape[0] == 3 and blocks.t.shape == reference.t.shape
    for name in ("q", "tau", "estimates", "status"):
        oracles.compare(f"blocks vs one batch ({name})", getattr(blocks, name), np.asarray(getattr(whole, name))[:3],
                        rtol=0.0)
    with pytest.raises(ModelError, match=r"block_size must be a positive integer or None, got 0"):
        simulate_batch(runs, reference, substeps=1, block_size=0)


@pytest.mark.slow  # a compile of its own (10-30 s cold); the fast core keeps a sibling check
def test_stacked_layout_gives_the_same_numbers(setting):
    _, reference, _ = setting
    runs = _runs(setting, count=2)
    scalar = simulate_batch(runs, reference, substeps=1)
    stacked = simulate_batch(runs, reference, substeps=1, layout="stacked")
    for name in ("q", "qd", "tau", "estimates"):
        oracles.compare(f"scalar vs stacked layout ({name})", getattr(scalar, name), getattr(stacked, name), rtol=1e-10)


def test_batch_rejects_runs_of_different_structure(setting):
    plant, reference, model = setting
    adaptive = _runs(setting, count=1)[0]
    other = Run(plant, ComputedTorque(model, 36.0, 12.0))
    assert structure_key(adaptive, reference) != structure_key(other, reference)
    with pytest.raises(ModelError, match=r"run 1 differs in structure from run 0"):
        simulate_batch([adaptive, other], reference)
    with pytest.raises(ModelError, match=r"batch_size = 1 is smaller than the 2 runs"):
        simulate_batch([adaptive, adaptive], reference, batch_size=1)
    with pytest.raises(ModelError, match=r"at least one run"):
        simulate_batch([], reference)


def test_new_payloads_estimates_and_gains_do_not_recompile(setting):
    plant, reference, model = setting
    first = _runs(setting, count=1)[0]
    simulate(plant, first.controller, reference, schedule=first.schedule, substeps=1)
    controller = _adaptive(ra.sam.simple_parameter_model(ra.sam.TABLE_4_1_ESTIMATED), 81.0,
                           np.array([5e3, 5e3, 2e3, 2e3]), None)
    other_plant = ra.sam.complex_model({**ra.sam.TABLE_4_1_TRUE, "m1": 95.0, "Lc2": 0.7})
    with cl.count_compilations() as compilations:
        result = simulate(other_plant, controller, reference, schedule=payload_schedule(other_plant, [(0.1, 150.0)]),
                          substeps=1)
    assert result.ok and compilations == [], f"{len(compilations)} compilation(s) for new numbers"


@pytest.mark.slow  # a compile of its own (10-30 s cold); the fast core keeps a sibling check
def test_other_geometry_compiles_a_new_program(setting):
    _, reference, model = setting
    controller = ComputedTorque(model, 36.0, 12.0)
    simulate(ra.sam.complex_model(ra.sam.TABLE_4_1_TRUE), controller, reference, substeps=1)
    with cl.count_compilations() as compilations:
        simulate(ra.sam.complex_model(ra.sam.TABLE_4_1_TRUE, R=1.4), controller, reference, substeps=1)
    assert compilations, "the link length is compiled in as a constant"


@pytest.mark.slow
def test_one_rk4_step_per_sample_matches_many(setting):
    plant, reference, _ = setting
    run = _runs(setting, count=1)[0]
    results = {substeps: simulate(plant, run.controller, reference, schedule=run.schedule, substeps=substeps)
               for substeps in (1, 8)}
    oracles.compare("RK4, 1 vs 8 sub-steps per 1 ms sample (q)", results[1].q, results[8].q, atol=1e-11, rtol=0.0)


# ---------------------------------------------------------------------------------------------
# the persistent compilation cache


def test_compilation_cache_location(tmp_path, monkeypatch):
    monkeypatch.setattr(cache, "_state", {"configured": False, "path": None})
    monkeypatch.setenv(cache.ENVIRONMENT_VARIABLE, "off")
    assert cache.enable_compilation_cache() is None
    assert cache.enable_compilation_cache() is None, "the choice is made once per process"
    monkeypatch.setattr(cache, "_state", {"configured": False, "path": None})
    monkeypatch.setenv(cache.ENVIRONMENT_VARIABLE, str(tmp_path / "jax"))
    previous = jax.config.jax_compilation_cache_dir
    try:
        where = cache.enable_compilation_cache()
        assert where == tmp_path / "jax" and where.is_dir()
        assert jax.config.jax_compilation_cache_dir == str(where)
        assert jax.config.jax_persistent_cache_min_compile_time_secs == 0.0
    finally:
        jax.config.update("jax_compilation_cache_dir", previous)
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "xdg"))
    assert cache.default_cache_dir() == tmp_path / "xdg" / "robotadapt" / "jax"


# ---------------------------------------------------------------------------------------------
# online references: a batch over seeds and force-transducer noise levels


POLAR = ra.reference.FunctionTaskMap(
    lambda q: jnp.stack([q[1] * jnp.cos(q[0]), q[1] * jnp.sin(q[0])]),
    lambda q: jnp.array([[-jnp.sin(q[0]), -jnp.cos(q[0])], [jnp.cos(q[0]), -jnp.sin(q[0])]]))
"""The SAM's RP task map in closed form; one object, since its functions are part of the program's key."""


def _online(white_std):
    push = ra.reference.PushProfile([0.02], [0.2], [[20.0, -30.0]])
    return ra.reference.OnlineAdmittance(POLAR, push, [0.0, 0.8], k_f=0.02, duration=DURATION, dt=0.01,
                                         transducer=ra.reference.ForceTransducer(white_std=white_std),
                                         filter=ra.reference.first_order_low_pass(0.02, 0.01))


@pytest.mark.slow  # two compiles of their own (20-60 s cold)
def test_batch_over_seeds_and_noise_levels_equals_a_loop():
    plant = ra.sam.simple_chain(ra.sam.TABLE_4_1_TRUE)
    controller = ComputedTorque(ra.sam.simple_parameter_model(ra.sam.TABLE_4_2_ESTIMATED), 36.0, 12.0)
    runs = [Run(plant, controller, seed=seed, reference=_online(level))
            for seed, level in ((0, 0.5), (1, 0.5), (1, 3.0))]
    assert len({structure_key(run, runs[0].reference) for run in runs}) == 1, "one program for every level"
    batch = simulate_batch(runs, runs[0].reference, substeps=1)
    for index, run in enumerate(runs):
        single = simulate(plant, controller, run.reference, seed=run.seed, substeps=1)
        for name in ("q_desired", "qd_desired", "qdd_desired", "q", "qd", "tau"):
            oracles.compare(f"simulate_batch (online reference) vs loop ({name})",
                            np.asarray(getattr(batch, name))[index], getattr(single, name), rtol=1e-9)
    desired = np.asarray(batch.qd_desired)
    assert not np.array_equal(desired[0], desired[1]), "another seed draws other readings"
    assert np.abs(desired[2] - desired[1]).max() > np.abs(desired[1] - desired[0]).max() / 10
    with pytest.raises(ModelError, match="Run.reference must be an OnlineAdmittance"):
        simulate_batch([Run(plant, controller, reference=point_to_point([0, 1], [1, 1], duration=0.1, dt=0.01))],
                       runs[0].reference)
