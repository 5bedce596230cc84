"""Reverse-mode gradients through the simulator's scalar layout, against central differences."""

from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np
import pytest

import robotadapt as ra
from robotadapt.reference import point_to_point
from robotadapt.sim.scalarize import scalar_jit


PLANT = ra.sam.simple_chain(ra.sam.TABLE_4_1_TRUE)
MODEL = ra.sam.simple_chain(ra.sam.TABLE_4_1_ESTIMATED)
REFERENCE = point_to_point([0.0, 0.8], [0.3, 1.2], duration=0.05, dt=0.01)


def _loss(kp, kv):
    """Squared tracking error of a short SAM run under mismatched computed torque (a smooth function)."""
    controller = ra.ComputedTorque(MODEL, kp=kp, kv=kv)
    result = ra.simulate(PLANT, controller, REFERENCE, check=False)
    return jnp.sum(result.error ** 2)


def test_reverse_mode_gradient_through_scalarized_contractions_is_the_closed_form():
    # The scalarizer builds the products and sums of dot_general and reductions itself; their
    # transpose rules need JAX's own parameters (mul's out_dtype under JAX 0.10).
    fn = scalar_jit(lambda m, v: jnp.sum((m @ v) ** 2) + jnp.prod(v), copy_limit=None)
    m = jnp.array([[1.0, 2.0], [3.0, -4.0]])
    v = jnp.array([0.5, -1.5])
    grad_m, grad_v = jax.grad(fn, argnums=(0, 1))(m, v)
    mv = np.asarray(m) @ np.asarray(v)
    np.testing.assert_allclose(grad_m, 2 * np.outer(mv, v), rtol=1e-15)
    np.testing.assert_allclose(grad_v, 2 * np.asarray(m).T @ mv + np.array([v[1], v[0]]), rtol=1e-15)


@pytest.mark.slow   # two compilations of a closed loop: 30-80 s on the shared machine
def test_reverse_mode_gradient_through_simulate_matches_central_differences():
    kp, kv = 36.0, 12.0
    grad = jax.grad(_loss, argnums=(0, 1))(kp, kv)
    loss = _loss   # simulate compiles once per structure: other gains reuse the program
    for index, (value, h) in enumerate(((kp, 1e-3), (kv, 1e-3))):
        step = [0.0, 0.0]
        step[index] = h
        central = (float(loss(kp + step[0], kv + step[1])) - float(loss(kp - step[0], kv - step[1]))) / (2 * h)
        # Truncation error of the difference ~ h^2 |f'''| / 6, far below this on a smooth loss.
        np.testing.assert_allclose(float(grad[index]), central, rtol=1e-6)
        assert float(grad[index]) != 0.0
