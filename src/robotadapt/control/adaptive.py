"""Adaptive computed-torque control: Craig's law and the Spong-Ortega static-model law.

Both adapt a linear-in-parameters model's parameters ``p`` (e.g. the thesis's ``P`` of eq
3.28, or an augmented model) from the filtered tracking error ``E1 = Ed + Psi E`` (eq 3.10).
``(s + psi) / (s^2 + kv s + kp)`` must be strictly positive real (eq 3.11), see
:func:`robotadapt.control.gains.check_spr`.
"""

from __future__ import annotations

import equinox as eqx
import jax
import jax.numpy as jnp

from ..dynamics.terms import bias_vector, mass_matrix, regressor
from ..errors import ModelError
from ..model.base import AbstractModel
from .adaptation import AdaptationLaw
from .gains import require_spr
from .base import AbstractController, as_gain_vector, tracking_errors
from ._common import check_regressor_signals, commanded_acceleration, regressor_motion, solve_columns


class AdaptiveState(eqx.Module):
    """State of an adaptive law: the current parameter estimate, shape ``(k,)``."""

    estimate: jax.Array


class AbstractAdaptiveController(AbstractController):
    """Base of the adaptive laws: a linear-in-parameters model whose parameters are adapted.

    Holds the fields every adaptive law shares and the state handling (the state is an
    :class:`AdaptiveState` starting at ``initial_estimate``); a subclass adds its gains and
    ``__call__``, and calls :meth:`_set_adaptation` from its ``__init__``.

    Attributes
    ----------
    model : AbstractModel
        Linear-in-parameters controller model, ``k`` parameters.
    law : AdaptationLaw
        Gains ``Gamma``, bounds and robust modifications, ``k`` of each.
    initial_estimate : jax.Array, shape (k,)
    regressor_signals : {"measured", "desired"}
    """

    model: AbstractModel
    law: AdaptationLaw
    initial_estimate: jax.Array
    regressor_signals: str = eqx.field(static=True)

    def _set_adaptation(self, model, law, initial_estimate, regressor_signals):
        k = model.parameters.shape[0]
        if law.n_params != k:
            raise ModelError(f"the adaptation law has {law.n_params} gains but the model has {k} parameters "
                             f"{model.parameter_names}")
        self.model = model
        self.law = law
        self.initial_estimate = model.parameters if initial_estimate is None else jnp.asarray(initial_estimate,
                                                                                            dtype=float)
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


class _AdaptiveComputedTorque(AbstractAdaptiveController):
    """Gains of the computed-torque family: ``kp``, ``kv`` and the ``E1`` filter corner ``psi``."""

    kp: jax.Array
    kv: jax.Array
    psi: jax.Array

    def __init__(self, model, kp, kv, psi, law, initial_estimate=None, regressor_signals="measured"):
        n = model.n_dof
        self.kp = as_gain_vector(kp, n, "kp")
        self.kv = as_gain_vector(kv, n, "kv")
        self.psi = as_gain_vector(psi, n, "psi")
        if not any(isinstance(x, jax.core.Tracer) for x in (self.kp, self.kv, self.psi)):
            require_spr(self.kp, self.kv, self.psi, joint_names=model.coordinate_names)
        self._set_adaptation(model, law, initial_estimate, regressor_signals)

    def filtered_error(self, errors):
        """``E1 = Ed + Psi E`` (eq 3.10)."""
        position_error, velocity_error = errors
        return velocity_error + self.psi * position_error


class SpongOrtegaAdaptive(_AdaptiveComputedTorque):
    """The thesis's controller: adaptive computed torque on a static best-guess model.

    Control (eqs 3.21, 3.22, 3.25, 3.27)::

        a      = qdd_d + Kv Ed + Kp E
        da     = M_o(q)^-1 Y(q, qd, qdd) (p_hat - p_o)
        tau    = M_o(q) (a + da) + V_o(q, qd) + G_o(q)

    Adaptation (eq 3.18 with ``M_hat -> M_o``; pseudo-code steps e-i), once per sample::

        p_hat <- p_hat + dt Gamma (M_o^-1 Y)^T E1,   E1 = Ed + Psi E

    ``M_o, V_o, G_o`` use the fixed nominal ``p_o`` (the model's parameters), so no estimated
    mass matrix is inverted. ``Y`` is evaluated on the measured motion (its acceleration is
    the sensor stage's: the previous interval's) or, with ``regressor_signals="desired"``, on
    the desired one. Bounds in ``law`` are optional here; they stop the drift this loop
    shows once the mass-estimate error nears the plant's own effective mass.

    Parameters
    ----------
    model : AbstractModel
        Linear-in-parameters controller model; ``model.parameters`` is ``p_o``.
    kp, kv, psi : array_like, shape (n,) or scalar
        Gains (1/s^2, 1/s) and the filter corner of ``E1`` (1/s).
    law : AdaptationLaw
    initial_estimate : array_like, shape (k,), optional
        ``p_hat(0)``; default ``p_o`` (the thesis: ``P_hat_o = P_o``).
    regressor_signals : {"measured", "desired"}
    """

    def __call__(self, t, measurement, setpoint, state, dt):
        errors = tracking_errors(measurement, setpoint)
        q, qd = measurement.q, measurement.qd
        nominal = self.model.parameters
        static_inertia = mass_matrix(self.model, q)
        y = regressor(self.model, *regressor_motion(self.regressor_signals, measurement, setpoint))
        u = solve_columns(static_inertia, y)
        a = commanded_acceleration(self.kp, self.kv, errors, setpoint) + u @ (state.estimate - nominal)
        tau = static_inertia @ a + bias_vector(self.model, q, qd)
        e1 = self.filtered_error(errors)
        estimate = self.law.step(state.estimate, nominal, u.T @ e1, e1, dt)
        return tau, AdaptiveState(estimate)


class CraigAdaptive(_AdaptiveComputedTorque):
    """Craig's adaptive computed torque (eqs 3.1-3.20): the estimated model is inverted.

    Control and adaptation::

        tau   = M(q; p_hat) (qdd_d + Kv Ed + Kp E) + V(q, qd; p_hat) + G(q; p_hat)
        p_hat <- proj( p_hat + dt Gamma (M(q; p_hat)^-1 Y)^T E1 )

    ``M(q; p_hat)`` must stay positive definite: give ``law`` bounds that guarantee it
    (Craig's parameter bounds). ``Y`` needs the joint acceleration (measured or filtered by
    the sensor stage), or the desired one with ``regressor_signals="desired"``.

    Parameters
    ----------
    As :class:`SpongOrtegaAdaptive`; ``initial_estimate`` defaults to the model's parameters.
    """

    def __call__(self, t, measurement, setpoint, state, dt):
        errors = tracking_errors(measurement, setpoint)
        q, qd = measurement.q, measurement.qd
        estimate = state.estimate
        inertia = mass_matrix(self.model, q, estimate)
        a = commanded_acceleration(self.kp, self.kv, errors, setpoint)
        tau = inertia @ a + bias_vector(self.model, q, qd, estimate)
        y = regressor(self.model, *regressor_motion(self.regressor_signals, measurement, setpoint))
        e1 = self.filtered_error(errors)
        updated = self.law.step(estimate, self.initial_estimate, solve_columns(inertia, y).T @ e1, e1, dt)
        return tau, AdaptiveState(updated)
