"""Operator force profiles: smooth push patterns and interpolated sample tables.

A force profile is any JAX-traceable callable ``force(t) -> (m,)`` of a scalar time (s)
giving the handle force (N). The two here are equinox modules, so their numbers are pytree
leaves that can be traced, batched (``vmap`` over peak forces) and differentiated.
"""

from __future__ import annotations

from .. import _jax  # noqa: F401 -- JAX's 64-bit mode on before any array (robotadapt._jax)

from collections.abc import Sequence

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np

from ..errors import ConfigError
from ._names import PUSH_SHAPES
from ._trajectory import is_traced



def _bell(shape: str, s):
    """Unit-peak bell on ``s`` in [0, 1], zero with zero slope at both ends."""
    if shape == "minimum_jerk":
        return 16.0 * s**2 * (1.0 - s) ** 2
    return jnp.sin(jnp.pi * s) ** 2


class PushProfile(eqx.Module):
    """A sum of smooth, bell-shaped force pushes: ``F(t) = sum_k P_k b((t - t_k) / T_k)``.

    Each push ``k`` starts at ``t_k``, lasts ``T_k`` and peaks at the force vector ``P_k``
    halfway through. The unit bell ``b(s)`` (zero outside ``0 < s < 1``) is

    * ``"minimum_jerk"``: ``b = 16 s^2 (1 - s)^2``, the speed profile of a minimum-jerk move,
      so that under a pure gain admittance a push in a fixed base-frame direction moves the
      hand along a minimum-jerk path; area ``8/15`` (``int_0^1 b ds``);
    * ``"raised_cosine"``: ``b = sin^2(pi s)``; area ``1/2``.

    Both start and end with zero force and zero force rate, so ``F`` and ``dF/dt`` are
    continuous (``d^2F/dt^2`` jumps at the ends of a push): the admittance's desired
    velocity and acceleration are continuous.

    Parameters
    ----------
    start : array_like, shape (K,)
        Start times ``t_k`` (s).
    duration : array_like, shape (K,)
        Durations ``T_k`` (s), ``> 0``.
    peak : array_like, shape (K, m)
        Peak force vectors ``P_k`` (N), in the handle frame.
    shape : {"minimum_jerk", "raised_cosine"}

    Examples
    --------
    >>> push = PushProfile([0.5], [2.0], [[10.0, -20.0]])
    >>> [float(f) for f in push(1.5)]   # the middle of the push: the peak
    [10.0, -20.0]
    >>> [float(f) + 0.0 for f in push(3.0)]
    [0.0, 0.0]
    """

    start: jax.Array
    duration: jax.Array
    peak: jax.Array
    shape: str = eqx.field(static=True)

    def __init__(self, start, duration, peak, shape: str = "minimum_jerk"):
        if shape not in PUSH_SHAPES:
            raise ConfigError(f"shape must be one of {PUSH_SHAPES}, got {shape!r}")
        self.shape = shape
        self.start = jnp.asarray(start, dtype=float)
        self.duration = jnp.asarray(duration, dtype=float)
        self.peak = jnp.asarray(peak, dtype=float)
        if self.start.ndim != 1 or self.start.shape[0] < 1:
            raise ConfigError(f"start must have shape (K,) with K >= 1 pushes, got shape {self.start.shape}")
        count = self.start.shape[0]
        if self.duration.shape != (count,):
            raise ConfigError(f"duration must have shape ({count},) like start, got shape {self.duration.shape}")
        if self.peak.ndim != 2 or self.peak.shape[0] != count:
            raise ConfigError(f"peak must have shape ({count}, m), one force vector per push, got {self.peak.shape}")
        if not is_traced(self.start, self.duration, self.peak):
            for name in ("start", "duration", "peak"):
                if not np.isfinite(np.asarray(getattr(self, name))).all():
                    raise ConfigError(f"{name} must be finite, got {np.asarray(getattr(self, name)).tolist()}")
            durations = np.asarray(self.duration)
            if (durations <= 0.0).any():
                k = int(np.argmax(durations <= 0.0))
                raise ConfigError(f"push {k} has duration {float(durations[k])!r} s; every push must last > 0 s")

    @property
    def n_components(self) -> int:
        """Number of force components ``m``."""
        return self.peak.shape[-1]

    def __call__(self, t) -> jax.Array:
        """The force at time ``t`` (s, a scalar), shape ``(m,)`` (N)."""
        s = jnp.clip((jnp.asarray(t, dtype=float) - self.start) / self.duration, 0.0, 1.0)
        return _bell(self.shape, s) @ self.peak


def push_pattern(pushes: Sequence, shape: str = "minimum_jerk") -> PushProfile:
    """A :class:`PushProfile` from a list of ``(start, duration, peak)`` pushes.

    Parameters
    ----------
    pushes : sequence of (float, float, array_like (m,))
        Start (s), duration (s) and peak force vector (N) of each push.
    shape : {"minimum_jerk", "raised_cosine"}

    Examples
    --------
    >>> profile = push_pattern([(0.0, 1.0, [5.0, 0.0]), (2.0, 1.0, [0.0, -5.0])])
    >>> profile.peak.shape
    (2, 2)
    """
    pushes = list(pushes)
    if not pushes or any(len(p) != 3 for p in pushes):
        raise ConfigError(f"pushes must be a non-empty list of (start, duration, peak) triples, got {pushes!r}")
    return PushProfile([p[0] for p in pushes], [p[1] for p in pushes], [list(np.ravel(p[2])) for p in pushes], shape)


SAMPLED_KINDS = ("linear", "pchip", "cubic")
"""Interpolants of :class:`SampledForce`."""


class SampledForce(eqx.Module):
    """A force profile interpolated from a sample table ``(t_k, F_k)``.

    The table is turned (eagerly, with scipy) into a piecewise polynomial whose evaluation
    is pure JAX, so the profile can drive a jitted generator:

    * ``"linear"``: piecewise linear, continuous force, jumping force rate: pair it with the
      admittance's low-pass filter for a continuous desired acceleration;
    * ``"pchip"``: monotone piecewise cubic Hermite (scipy ``PchipInterpolator``), continuous
      force rate, no overshoot between samples;
    * ``"cubic"``: not-a-knot cubic spline (scipy ``CubicSpline``), continuous to the second
      derivative.

    Outside ``[t_0, t_{K-1}]`` the end values are held (zero rate).

    Parameters
    ----------
    t : array_like, shape (K,)
        Strictly increasing sample times (s), ``K >= 2`` (``K >= 4`` for ``"cubic"``).
    force : array_like, shape (K, m)
        Force samples (N).
    kind : {"linear", "pchip", "cubic"}

    Examples
    --------
    >>> f = SampledForce([0.0, 1.0, 2.0], [[0.0], [10.0], [0.0]])
    >>> float(f(0.5)[0]), float(f(5.0)[0])
    (5.0, 0.0)
    """

    breakpoints: jax.Array
    coefficients: jax.Array

    def __init__(self, t, force, kind: str = "linear"):
        if kind not in SAMPLED_KINDS:
            raise ConfigError(f"kind must be one of {SAMPLED_KINDS}, got {kind!r}")
        t = np.asarray(t, dtype=float)
        force = np.asarray(force, dtype=float)
        if t.ndim != 1 or t.shape[0] < 2:
            raise ConfigError(f"t must be a 1-D array of at least 2 sample times, got shape {t.shape}")
        if force.ndim != 2 or force.shape[0] != t.shape[0]:
            raise ConfigError(f"force must have shape ({t.shape[0]}, m) to match t, got shape {force.shape}")
        if not (np.isfinite(t).all() and np.isfinite(force).all()):
            raise ConfigError("t and force must be finite")
        steps = np.diff(t)
        if (steps <= 0.0).any():
            k = int(np.argmax(steps <= 0.0))
            raise ConfigError(
                f"t must be strictly increasing; t[{k}] = {float(t[k])!r} s, t[{k + 1}] = {float(t[k + 1])!r} s"
            )
        from scipy import interpolate  # here, not at the top: scipy costs a second to import

        if kind == "linear":
            coefficients = np.stack([np.diff(force, axis=0) / steps[:, None], force[:-1]])
        elif kind == "pchip":
            coefficients = interpolate.PchipInterpolator(t, force, axis=0).c
        else:
            if t.shape[0] < 4:
                raise ConfigError(f"kind='cubic' needs at least 4 samples, got {t.shape[0]}")
            coefficients = interpolate.CubicSpline(t, force, axis=0).c
        self.breakpoints = jnp.asarray(t)
        self.coefficients = jnp.asarray(coefficients)

    @property
    def n_components(self) -> int:
        """Number of force components ``m``."""
        return self.coefficients.shape[-1]

    def __call__(self, t) -> jax.Array:
        """The force at time ``t`` (s, a scalar), shape ``(m,)`` (N)."""
        t = jnp.clip(jnp.asarray(t, dtype=float), self.breakpoints[0], self.breakpoints[-1])
        index = jnp.clip(jnp.searchsorted(self.breakpoints, t, side="right") - 1, 0, self.breakpoints.shape[0] - 2)
        local = t - self.breakpoints[index]
        value = self.coefficients[0, index]
        for row in range(1, self.coefficients.shape[0]):
            value = value * local + self.coefficients[row, index]
        return value
