"""Computed-torque (inverse-dynamics) control, thesis eqs 3.1-3.3."""

from __future__ import annotations

import jax

from ..dynamics.terms import bias_vector, mass_matrix
from ..model.base import AbstractModel
from .base import AbstractController, as_gain_vector, tracking_errors
from ._common import commanded_acceleration


class ComputedTorque(AbstractController):
    """``tau = M_hat(q) (qdd_d + Kv Ed + Kp E) + V_hat(q, qd) + G_hat(q)`` (eqs 3.1-3.3).

    With an exact model the closed loop is ``Edd + Kv Ed + Kp E = 0`` (eq 3.7); with a
    mismatched one the error is driven by ``M_hat^-1 (M~ qdd + V~ + G~)`` (eq 3.6).

    Parameters
    ----------
    model : AbstractModel
        The controller's model (its parameters are the fixed estimate).
    kp, kv : array_like, shape (n,) or scalar
        Position (1/s^2) and velocity (1/s) gains, see :func:`robotadapt.control.gains.design_pd_gains`.
    """

    model: AbstractModel
    kp: jax.Array
    kv: jax.Array

    def __init__(self, model: AbstractModel, kp, kv):
        self.model = model
        self.kp = as_gain_vector(kp, model.n_dof, "kp")
        self.kv = as_gain_vector(kv, model.n_dof, "kv")

    def __call__(self, t, measurement, setpoint, state, dt):
        a = commanded_acceleration(self.kp, self.kv, tracking_errors(measurement, setpoint), setpoint)
        q, qd = measurement.q, measurement.qd
        return mass_matrix(self.model, q) @ a + bias_vector(self.model, q, qd), state
