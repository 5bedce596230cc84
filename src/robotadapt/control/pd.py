"""Joint PD control, optionally gain-scheduled on the configuration (the SAM's current controller)."""

from __future__ import annotations

import jax
import jax.numpy as jnp

from ..dynamics.terms import gravity_vector, mass_matrix
from ..errors import ModelError
from ..model.base import AbstractModel
from .base import AbstractController, as_gain_vector, tracking_errors


class PDController(AbstractController):
    """``tau = D(q) (Kp E + Kv Ed) [+ G_hat(q)]`` with ``D`` a per-joint effective inertia.

    Gains are in acceleration units (``Kp`` 1/s^2, ``Kv`` 1/s) like the other laws, and
    ``D`` turns them into forces:

    * ``schedule=False``: ``D = diag M_hat(q_0)`` at a fixed ``reference_configuration``;
    * ``schedule=True``: ``D = diag M_hat(q)``, so e.g. the base joint's gains grow with the
      inertia it sees as the arm extends (the SAM's gain scheduling, thesis ch. 1).

    Parameters
    ----------
    model : AbstractModel
        Supplies ``M_hat`` (and ``G_hat`` with ``gravity_compensation``).
    kp, kv : array_like, shape (n,) or scalar
    reference_configuration : array_like, shape (n,)
        Where ``D`` is evaluated without scheduling.
    schedule : bool
    gravity_compensation : bool
        Add the model's gravity vector.
    """

    model: AbstractModel
    kp: jax.Array
    kv: jax.Array
    reference_configuration: jax.Array
    schedule: bool = False
    gravity_compensation: bool = False

    def __init__(self, model, kp, kv, reference_configuration, schedule=False, gravity_compensation=False):
        self.model = model
        self.kp = as_gain_vector(kp, model.n_dof, "kp")
        self.kv = as_gain_vector(kv, model.n_dof, "kv")
        self.reference_configuration = jnp.asarray(reference_configuration, dtype=float)
        if self.reference_configuration.shape != (model.n_dof,):
            raise ModelError(f"reference_configuration must have shape ({model.n_dof},), "
                             f"got {self.reference_configuration.shape}")
        self.schedule = bool(schedule)
        self.gravity_compensation = bool(gravity_compensation)

    def effective_inertia(self, q):
        """``D(q)``, shape ``(n,)`` (kg or kg m^2 per coordinate)."""
        where = q if self.schedule else self.reference_configuration
        return jnp.diagonal(mass_matrix(self.model, where))

    def __call__(self, t, measurement, setpoint, state, dt):
        position_error, velocity_error = tracking_errors(measurement, setpoint)
        tau = self.effective_inertia(measurement.q) * (self.kp * position_error + self.kv * velocity_error)
        if self.gravity_compensation:
            tau = tau + gravity_vector(self.model, measurement.q)
        return tau, state
