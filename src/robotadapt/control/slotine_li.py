"""Slotine-Li passivity-based adaptive control (Slotine & Li 1987; thesis ref. [11])."""

from __future__ import annotations

import jax

from ..dynamics.terms import passivity_forces
from .adaptive import AbstractAdaptiveController, AdaptiveState
from .base import as_gain_vector, tracking_errors


class SlotineLi(AbstractAdaptiveController):
    """Passivity-based adaptive control: no acceleration measurement, no mass-matrix inverse.

    With ``s = Ed + Lambda E``, ``qd_r = qd_d + Lambda E`` and ``qdd_r = qdd_d + Lambda Ed``::

        tau   = M(q; p_hat) qdd_r + C(q, qd; p_hat) qd_r + G(q; p_hat) + K_D s
              = Y(q, qd, qd_r, qdd_r) p_hat + tau_0 + K_D s
        p_hat <- proj( p_hat + dt Gamma Y^T s )

    ``C`` is the Christoffel factorisation (``Mdot - 2C`` skew), so
    ``V = s^T M s / 2 + Phi^T Gamma^-1 Phi / 2`` decreases and ``s, E -> 0`` for any
    bounded desired motion. With ``regressor_signals="desired"`` the regressor uses
    ``(q_d, qd_d, qd_d, qdd_d)`` (Sadegh-Horowitz's desired-compensation variant).

    Parameters
    ----------
    model : AbstractModel
        Linear-in-parameters controller model; ``model.parameters`` is the initial estimate.
    lambda_ : array_like, shape (n,) or scalar
        Sliding-surface slope (1/s).
    kd : array_like, shape (n,) or scalar
        Damping on ``s`` (N s/m or N m s/rad).
    law : AdaptationLaw
    initial_estimate : array_like, shape (k,), optional
    regressor_signals : {"measured", "desired"}
    """

    lambda_: jax.Array
    kd: jax.Array

    def __init__(self, model, lambda_, kd, law, initial_estimate=None, regressor_signals="measured"):
        self.lambda_ = as_gain_vector(lambda_, model.n_dof, "lambda_")
        self.kd = as_gain_vector(kd, model.n_dof, "kd")
        self._set_adaptation(model, law, initial_estimate, regressor_signals)

    def __call__(self, t, measurement, setpoint, state, dt):
        position_error, velocity_error = tracking_errors(measurement, setpoint)
        sliding = velocity_error + self.lambda_ * position_error
        qd_ref = setpoint.qd + self.lambda_ * position_error
        qdd_ref = setpoint.qdd + self.lambda_ * velocity_error
        if self.regressor_signals == "measured":
            q, qd, v, a = measurement.q, measurement.qd, qd_ref, qdd_ref
        else:
            q, qd, v, a = setpoint.q, setpoint.qd, setpoint.qd, setpoint.qdd

        def forces(params):
            return passivity_forces(self.model, q, qd, v, a, params)

        y = jax.jacfwd(forces)(state.estimate)
        tau = forces(state.estimate) + self.kd * sliding
        estimate = self.law.step(state.estimate, self.initial_estimate, y.T @ sliding, sliding, dt)
        return tau, AdaptiveState(estimate)
