"""The controller interface: immutable modules with explicit, handed-back state.

A controller holds its gains and its *own* model (never the plant: mismatch is the normal
case). Anything that evolves (parameter estimates, filters, integrators) lives in a state
pytree created by :meth:`AbstractController.init` and handed back by each call::

    state = controller.init(measurement, setpoint)
    for each sample:
        tau, state = controller(t, measurement, setpoint, state, dt)

so one controller value can drive a thousand batched simulations (``vmap``) and be
differentiated through (gain tuning).
"""

from __future__ import annotations

import abc

import equinox as eqx
import jax
import jax.numpy as jnp

from ..model.base import AbstractModel


class Measurement(eqx.Module):
    """What the controller sees at a sample: coordinates, velocities, acceleration estimate.

    ``qdd`` is the acceleration the sensor stage provides (the plant's acceleration over the
    previous sample interval, or a filtered estimate); controllers that need no
    acceleration ignore it. Shapes ``(n_dof,)``.
    """

    q: jax.Array
    qd: jax.Array
    qdd: jax.Array


class Setpoint(eqx.Module):
    """Desired coordinates, velocities and accelerations at a sample, shapes ``(n_dof,)``."""

    q: jax.Array
    qd: jax.Array
    qdd: jax.Array


def tracking_errors(measurement: Measurement, setpoint: Setpoint):
    """``(E, Ed) = (q_d - q, qd_d - qd)``, thesis eq 3.3."""
    return setpoint.q - measurement.q, setpoint.qd - measurement.qd


class AbstractController(eqx.Module):
    """Base class of every control law.

    Subclasses hold a ``model`` (:class:`~robotadapt.model.base.AbstractModel`), their gains,
    and implement :meth:`__call__`. Stateful laws override :meth:`init`; adaptive laws
    override :meth:`parameter_estimate` so results can record and plot the estimates.
    """

    model: eqx.AbstractVar[AbstractModel]

    def init(self, measurement: Measurement, setpoint: Setpoint):
        """Initial controller state; stateless laws return an empty tuple."""
        return ()

    @abc.abstractmethod
    def __call__(self, t, measurement: Measurement, setpoint: Setpoint, state, dt):
        """Generalized forces for one sample and the next state.

        Parameters
        ----------
        t : float
            Sample time (s).
        measurement : Measurement
        setpoint : Setpoint
        state : pytree
            As returned by :meth:`init` or the previous call.
        dt : float
            Sample period (s); adaptation laws integrate over it.

        Returns
        -------
        tau : jax.Array, shape (n_dof,)
            Generalized forces held over the next sample interval (N m or N).
        state : pytree
        """

    def parameter_estimate(self, state) -> jax.Array:
        """The parameters the controller's model uses now (its nominal ones unless adaptive)."""
        return self.model.parameters

    @property
    def is_adaptive(self) -> bool:
        return False


def as_gain_vector(value, n: int, name: str):
    """A per-coordinate gain as a float array of shape ``(n,)`` (a scalar or 1-vector is repeated)."""
    from ..errors import ModelError

    array = jnp.asarray(value, dtype=float)
    if array.ndim == 0 or array.shape == (1,):
        return jnp.full((n,), array.reshape(()))
    if array.shape != (n,):
        raise ModelError(f"{name} must be a scalar or have shape ({n},), got shape {array.shape}")
    return array
