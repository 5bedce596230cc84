"""Parameter adaptation laws with the robust modifications of the literature."""

from __future__ import annotations

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np

from ..errors import ModelError


class AdaptationLaw(eqx.Module):
    """Gradient adaptation ``p_dot = Gamma (direction - sigma (p - p_ref))``, then projection.

    ``direction`` is the law-specific gradient (``(M_o^-1 Y)^T E1`` for the thesis's law,
    ``Y^T s`` for Slotine-Li). The estimate is integrated over the sample period by Euler's
    method (the thesis's pseudo-code, step h: explicit for the gradient term, implicit for the
    sigma leakage, see :meth:`step`) and projected onto the box ``[lower, upper]``; for a
    diagonal ``Gamma`` clipping is the Gamma-weighted projection, so the Lyapunov argument
    survives.

    Parameters
    ----------
    gamma : array_like, shape (k,) or (k, k)
        Adaptation gain: finite diagonal entries (``>= 0``; a zero freezes that parameter) or a
        full symmetric positive (semi-)definite matrix. Invalid values (NaN, inf, negative)
        raise :class:`~robotadapt.errors.ModelError` at construction.
    lower, upper : array_like, shape (k,), optional
        Parameter bounds (``-inf``/``inf`` by default), ``lower <= upper``. Keep an estimated
        mass matrix positive definite (Craig's law) or stop a drift.
    sigma : float
        sigma-modification leakage towards ``p_ref`` (finite, ``>= 0``; 0 disables it). The leakage
        rate of parameter ``j`` is ``Gamma_jj sigma`` (1/s), so ``sigma`` has the units of
        ``direction`` per unit of the parameter.
    dead_zone : float
        No adaptation while ``|E1|`` (the filtered error's Euclidean norm) is at or below it (``>= 0``).

    Examples
    --------
    One step from ``p = 1`` with ``Gamma = 2``, direction 0.5, no leakage, ``dt = 0.1``:

    >>> law = AdaptationLaw([2.0], upper=[1.05])
    >>> [float(v) for v in law.step(jnp.array([1.0]), jnp.array([0.0]), jnp.array([0.5]), jnp.array([1.0]), 0.1)]
    [1.05]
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
        self.lower = jnp.full((k,), -jnp.inf, dtype=float) if lower is None else jnp.asarray(lower, dtype=float)
        self.upper = jnp.full((k,), jnp.inf, dtype=float) if upper is None else jnp.asarray(upper, dtype=float)
        for name in ("lower", "upper"):
            if getattr(self, name).shape != (k,):
                raise ModelError(f"{name} must have shape ({k},) like gamma, got {getattr(self, name).shape}")
        self.sigma = jnp.asarray(sigma, dtype=float)
        self.dead_zone = jnp.asarray(dead_zone, dtype=float)
        if not any(isinstance(v, jax.core.Tracer) for v in (self.gamma, self.lower, self.upper, self.sigma, self.dead_zone)):
            gamma_values = np.asarray(self.gamma)
            if not np.all(np.isfinite(gamma_values)):
                index = tuple(int(i) for i in np.argwhere(~np.isfinite(gamma_values))[0])
                raise ModelError(f"gamma must be finite, got gamma[{', '.join(map(str, index))}] = "
                                 f"{float(gamma_values[index])!r} in {gamma_values.tolist()}")
            if self.gamma.ndim == 1 and np.any(gamma_values < 0):
                raise ModelError(f"gamma entries must be >= 0, got {gamma_values.tolist()}")
            if self.gamma.ndim == 2:
                if not np.allclose(gamma_values, gamma_values.T, rtol=1e-12, atol=0.0):
                    raise ModelError(f"a full gamma must be symmetric, got {gamma_values.tolist()}")
                smallest = float(np.min(np.linalg.eigvalsh(gamma_values)))
                if smallest < -1e-12 * max(float(np.max(np.abs(gamma_values))), 1.0):
                    raise ModelError(f"a full gamma must be positive semi-definite, got smallest eigenvalue "
                                     f"{smallest:.6g} of {gamma_values.tolist()}")
            for name in ("lower", "upper"):
                bound = np.asarray(getattr(self, name))
                if np.any(np.isnan(bound)):
                    raise ModelError(f"{name} must be numbers or +-inf, got {bound.tolist()}")
            if np.any(np.asarray(self.lower) > np.asarray(self.upper)):
                raise ModelError(f"lower must not exceed upper, got lower = {np.asarray(self.lower).tolist()} "
                                 f"and upper = {np.asarray(self.upper).tolist()}")
            for name in ("sigma", "dead_zone"):
                value = np.asarray(getattr(self, name))
                if value.shape != () or not value >= 0 or not np.isfinite(value):
                    raise ModelError(f"{name} must be a scalar >= 0, got {value.tolist()!r}")

    @property
    def n_params(self) -> int:
        return self.gamma.shape[0]

    def rate(self, estimate, reference, direction, filtered_error):
        """Continuous-time ``p_dot = Gamma (direction - sigma (p - p_ref))``, 0 in the dead zone, shape ``(k,)``."""
        drive = direction - self.sigma * (estimate - reference)
        rate = self.gamma * drive if self.gamma.ndim == 1 else self.gamma @ drive
        active = jnp.linalg.norm(filtered_error) > self.dead_zone
        return jnp.where(active, rate, 0.0)

    def step(self, estimate, reference, direction, filtered_error, dt):
        """Estimate after one sample period ``dt`` (s), projected on the box ``[lower, upper]``.

        The gradient term is explicit Euler (the thesis's step h); the leakage is implicit,
        ``p+ = p + dt Gamma (direction - sigma (p+ - p_ref))``, i.e.
        ``p+ = p + (I + dt sigma Gamma)^-1 dt rate(p)``, so the leakage stays stable for any
        ``Gamma sigma dt`` (an explicit step diverges beyond 2, which the gains of
        :func:`~robotadapt.control.gains.adaptation_gains` reach with modest ``sigma``) and
        relaxes towards ``p_ref`` without overshoot. Nothing moves inside the dead zone.
        """
        increment = dt * self.rate(estimate, reference, direction, filtered_error)
        if self.gamma.ndim == 1:
            increment = increment / (1.0 + dt * self.sigma * self.gamma)
        else:
            increment = jnp.linalg.solve(jnp.eye(self.gamma.shape[0]) + dt * self.sigma * self.gamma, increment)
        return jnp.clip(estimate + increment, self.lower, self.upper)
