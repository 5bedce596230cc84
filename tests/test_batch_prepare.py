"""A batch's preparation: each run validated and flattened once, its numbers stacked with NumPy.

Oracles: JAX's own ``jax.random.PRNGKey`` (the seed's key words), ``eqx.tree_at`` (the
controller with its model replaced), and the generic path the batch used before (``split_parts``,
``eqx.partition`` of every run and a ``jax.tree.map`` stack over the runs): the stacked inputs must
be the same arrays, bit for bit, with the same tree.
"""

from __future__ import annotations

import importlib

import equinox as eqx
import jax
import numpy as np
import pytest

import robotadapt as ra
from robotadapt.errors import ModelError
from robotadapt.reference import point_to_point
from robotadapt.sim import MeasurementNoise, Workspace, _structure, payload_schedule
from robotadapt.sim.batch import Run, simulate_batch, structure_key

batch = importlib.import_module("robotadapt.sim.batch")
simulate_module = importlib.import_module("robotadapt.sim.simulate")


@pytest.fixture(scope="module")
def pieces():
    plant = ra.sam.complex_model(ra.sam.TABLE_4_1_TRUE)
    model = ra.sam.simple_parameter_model()
    law = ra.AdaptationLaw([1e3, 1e3, 1e4, 1e4], lower=[0.0] * 4, upper=[1e4] * 4)
    controller = ra.SpongOrtegaAdaptive(model, [25.0, 25.0], [10.0, 10.0], [5.0, 5.0], law)
    reference = point_to_point([0.0, 0.8], [0.3, 1.2], duration=0.05, dt=0.01)
    return plant, controller, reference


def _runs(plant, controller, count=5, **options):
    """Runs as a sweep makes them: ``tree_at`` copies of one controller (other gains), other payloads."""
    runs = []
    for i in range(count):
        law = eqx.tree_at(lambda c: c.law.gamma, controller, controller.law.gamma * (1.0 + i))
        runs.append(Run(plant, law, schedule=payload_schedule(plant, [(0.02, 10.0 + 20.0 * i)]), seed=i, **options))
    return runs


@pytest.mark.parametrize("seed", [0, 1, 7, -1, -12345, 2**31, 2**32 + 5, 123456789012345, 2**63 - 1, -2**63])
def test_key_equals_jax_prng_key(seed):
    key = simulate_module._key(seed)
    expected = np.asarray(jax.random.PRNGKey(seed))
    assert key.dtype == expected.dtype and key.shape == expected.shape
    np.testing.assert_array_equal(key, expected)


def test_with_model_equals_tree_at(pieces):
    _, controller, _ = pieces
    other = ra.sam.simple_parameter_model(ra.sam.TABLE_4_1_TRUE)
    mine = _structure._with_model(controller, other)
    theirs = eqx.tree_at(lambda c: c.model, controller, other)
    assert type(mine) is type(theirs)
    assert jax.tree.structure(mine) == jax.tree.structure(theirs)
    assert all(a is b for a, b in zip(jax.tree.leaves(mine), jax.tree.leaves(theirs)))
    assert mine.model is other and controller.model is not other


def _generic_stack(runs, reference, sensor):
    """The oracle: every run prepared, split with ``split_parts`` (``tree_at``), partitioned and stacked."""
    dynamics, statics = [], []
    for run in runs:
        arguments = simulate_module.prepare(run.plant, run.controller, reference, schedule=run.schedule,
                                            noise=run.noise, sensor=sensor, torque_limit=run.torque_limit,
                                            divergence_bound=run.divergence_bound, seed=run.seed,
                                            workspace=run.workspace)
        plant_rest, controller_rest, splits = simulate_module.split_parts(arguments[0], arguments[1])
        per_run = (plant_rest, controller_rest, arguments[3], arguments[4], arguments[6], arguments[7],
                   arguments[8], arguments[9])
        dynamic, static = eqx.partition(per_run, eqx.is_array)
        dynamics.append(dynamic)
        statics.append(static)
    stacked = jax.tree.map(lambda *leaves: np.stack([np.asarray(leaf) for leaf in leaves]), *dynamics)
    return stacked, statics[0], splits


@pytest.mark.parametrize("options", [{}, {"noise": MeasurementNoise(1e-4, 1e-3), "torque_limit": [500.0, 900.0],
                                          "workspace": Workspace([-np.inf, 0.3], [np.inf, 2.0], stop=False)}],
                         ids=["plain", "noise-limits-workspace"])
def test_stacked_inputs_equal_the_generic_path(pieces, options):
    plant, controller, reference = pieces
    sensor = simulate_module.SensorOptions()
    runs = _runs(plant, controller, **options)
    prepared = [batch._prepare(run, reference, sensor) for run in runs]
    assert all(item.same_structure(prepared[0]) for item in prepared)
    assert len({item.key for item in prepared}) == 1
    stacked = batch._stack(prepared)
    expected, static, splits = _generic_stack(runs, reference, sensor)
    assert jax.tree.structure(stacked) == jax.tree.structure(expected)
    for mine, theirs in zip(jax.tree.leaves(stacked), jax.tree.leaves(expected)):
        assert mine.dtype == theirs.dtype and mine.shape == theirs.shape
        np.testing.assert_array_equal(mine, theirs)
    assert prepared[0].static == batch._Static(static)
    assert prepared[0].splits == splits
    # ``dynamic`` of one run is the partition's
    assert jax.tree.structure(prepared[0].dynamic) == jax.tree.structure(eqx.partition(
        jax.tree.unflatten(prepared[0].treedef, prepared[0].leaves), eqx.is_array)[0])


def test_structures_that_differ_do_not_batch(pieces):
    plant, controller, reference = pieces
    sensor = simulate_module.SensorOptions()
    plain = batch._prepare(Run(plant, controller), reference, sensor)
    noisy = batch._prepare(Run(plant, controller, noise=MeasurementNoise(1e-4, 1e-3)), reference, sensor)
    computed = batch._prepare(Run(plant, ra.ComputedTorque(controller.model, 25.0, 10.0)), reference, sensor)
    for other in (noisy, computed):
        assert not plain.same_structure(other) and plain.key != other.key
    assert structure_key(Run(plant, controller), reference, sensor) == plain.key
    with pytest.raises(ModelError, match="run 1 differs in structure from run 0"):
        simulate_batch([Run(plant, controller), Run(plant, controller, noise=MeasurementNoise(1e-4, 1e-3))],
                       reference, backend="jax")


def test_every_run_is_still_validated(pieces):
    plant, controller, reference = pieces
    runs = _runs(plant, controller, count=3)
    bad = [runs[0], Run(plant, controller, torque_limit=[-1.0, 5.0]), runs[2]]
    with pytest.raises(ModelError, match="torque_limit must be positive"):
        simulate_batch(bad, reference, backend="jax")
    late = [runs[0], Run(plant, controller, schedule=payload_schedule(plant, [(5.0, 20.0)]))]
    with pytest.raises(ModelError, match=r"event time\(s\) \[5.0\] s lie outside the run"):
        simulate_batch(late, reference, backend="jax")
    # a remembered workspace check raises every time, not only the first
    box = Workspace([-np.inf, 0.9], [np.inf, 2.0])
    for _ in range(2):
        with pytest.raises(ModelError, match="the reference leaves the workspace"):
            simulate_batch([Run(plant, controller, workspace=box)], reference, backend="jax")
    with pytest.raises(ModelError, match="seed must be an integer"):
        simulate_batch([Run(plant, controller, seed=2**63)], reference, backend="jax")


def test_prepare_gives_numpy_for_concrete_numbers(pieces):
    plant, controller, reference = pieces
    arguments = simulate_module.prepare(plant, controller, reference, torque_limit=300.0, divergence_bound=10.0,
                                        seed=3, workspace=Workspace([-np.inf, 0.3], [np.inf, 2.0]))
    limit, bound, key, box = arguments[6], arguments[7], arguments[8], arguments[9]
    for value in (limit, bound, key, box.lower, box.upper, box.stop):
        assert isinstance(value, np.ndarray)
    np.testing.assert_array_equal(limit, [300.0, 300.0])
    assert float(bound) == 10.0 and box.stop.dtype == bool
    np.testing.assert_array_equal(key, np.asarray(jax.random.PRNGKey(3)))
