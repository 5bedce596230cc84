"""Slotine-Li passivity-based adaptive control (Slotine & Li 1987; thesis ref. [11])."""

from __future__ import annotations

import equinox as eqx
import jax
import jax.numpy as jnp

from ..dynamics.terms import passivity_forces
from ..errors import ModelError
from ..model.base import AbstractModel
from .adaptation import AdaptationLaw
from .adaptive import AdaptiveState
from .base import AbstractController, as_gain_vector, tracking_errors
from ._common import check_regressor_signals


class SlotineLi(AbstractController):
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

    model: AbstractModel
    lambda_: jax.Array
    kd: jax.Array
    law: AdaptationLaw
    initial_estimate: jax.Array
    regressor_signals: str = eqx.field(static=True)

    def __init__(self, model, lambda_, kd, law, initial_estimate=None, regressor_signals="measured"):
        n, k = model.n_dof, model.parameters.shape[0]
        self.model = model
        self.lambda_ = as_gain_vector(lambda_, n, "lambda_")
        self.kd = as_gain_vector(kd, n, "kd")
        if law.n_params != k:
            raise ModelError(f"the adaptation law has {law.n_params} gains but the model has {k} parameters")
        self.law = law
        self.initial_estimate = model.parameters if initial_estimate is None else jnp.asarray(initial_estimate, dtype=float)
        if self.initial_estimate.shape != (k,):
            raise ModelError(f"initial_estimate must have shape ({k},), got {self.initial_estimate.shape}")
        check_regressor_signals(regressor_signals)
        self.regressor_signals = regressor_signals

    def init(self, measurement, setpoint):
        return AdaptiveState(self.initial_estimate)

    def parameter_estimate(self, state):
        return state.estimate

    @property
    def is_adaptive(self) -> bool:
        return True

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
