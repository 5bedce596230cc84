"""Parameter adaptation laws with the robust modifications of the literature."""

from __future__ import annotations

import equinox as eqx
import jax
import jax.numpy as jnp

from ..errors import ModelError


class AdaptationLaw(eqx.Module):
    """Gradient adaptation ``p_dot = Gamma (direction - sigma (p - p_ref))``, then projection.

    ``direction`` is the law-specific gradient (``(M_o^-1 Y)^T E1`` for the thesis's law,
    ``Y^T s`` for Slotine-Li). The estimate is integrated by explicit Euler over the sample
    period (the thesis's pseudo-code, step h) and projected onto the box
    ``[lower, upper]``; for a diagonal ``Gamma`` clipping is the Gamma-weighted projection,
    so the Lyapunov argument survives.

    Parameters
    ----------
    gamma : array_like, shape (k,) or (k, k)
        Adaptation gain: diagonal entries or a full positive definite matrix.
    lower, upper : array_like, shape (k,), optional
        Parameter bounds (``-inf``/``inf`` by default). Keep an estimated mass matrix
        positive definite (Craig's law) or stop a drift.
    sigma : float
        sigma-modification leakage rate (1/s) towards ``p_ref``; 0 disables it.
    dead_zone : float
        No adaptation while ``|E1|`` (the filtered error's Euclidean norm) is below it.
    """

    gamma: jax.Array
    lower: jax.Array
    upper: jax.Array
    sigma: jax.Array
    dead_zone: jax.Array

    def __init__(self, gamma, lower=None, upper=None, sigma=0.0, dead_zone=0.0):
        self.gamma = jnp.asarray(gamma, dtype=float)
        if self.gamma.ndim not in (1, 2) or (self.gamma.ndim == 2 and self.gamma.shape[0] != self.gamma.shape[1]):
            raise ModelError(f"gamma must have shape (k,) or (k, k), got {self.gamma.shape}")
        k = self.gamma.shape[0]
        self.lower = jnp.full((k,), -jnp.inf) if lower is None else jnp.asarray(lower, dtype=float)
        self.upper = jnp.full((k,), jnp.inf) if upper is None else jnp.asarray(upper, dtype=float)
        for name in ("lower", "upper"):
            if getattr(self, name).shape != (k,):
                raise ModelError(f"{name} must have shape ({k},) like gamma, got {getattr(self, name).shape}")
        self.sigma = jnp.asarray(sigma, dtype=float)
        self.dead_zone = jnp.asarray(dead_zone, dtype=float)

    @property
    def n_params(self) -> int:
        return self.gamma.shape[0]

    def rate(self, estimate, reference, direction, filtered_error):
        """``p_dot`` before projection, shape ``(k,)``."""
        drive = direction - self.sigma * (estimate - reference)
        rate = self.gamma * drive if self.gamma.ndim == 1 else self.gamma @ drive
        active = jnp.linalg.norm(filtered_error) > self.dead_zone
        return jnp.where(active, rate, 0.0)

    def step(self, estimate, reference, direction, filtered_error, dt):
        """Estimate after one sample period: Euler step of :meth:`rate`, projected on the box."""
        updated = estimate + dt * self.rate(estimate, reference, direction, filtered_error)
        return jnp.clip(updated, self.lower, self.upper)
