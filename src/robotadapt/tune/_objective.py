"""The tuner's objective and constraints, in JAX: exact metrics and their smooth surrogate from one result.

:class:`Objective` is a summary (``objective(result, plant, schedule) -> dict of scalars``)
that runs inside the compiled batch of the sweep engine (``extra=`` of
:func:`robotadapt.sweep.run_sweep`: the global stage's rows carry its columns) and inside the
differentiated run of the local stage, so both stages judge a point by the same code:

* ``max_cartesian_error_m`` (the objective), the payload-change estimate, the torque
  roughness and the fraction of samples at a bound are those of the run's metrics
  (:class:`robotadapt.study.metrics.RunMetrics`, also the sweep row's columns);
* ``rms_cartesian_error_m``: the RMS over time of the Cartesian error (m);
* ``roughness_ratio``: the largest ratio of the torque roughness to the baseline's, over the
  coordinates; ``bound_fraction``: the largest fraction at a bound, over the parameters;
* ``workspace_excursion_m``: how far the plant went outside the declared workspace (0 inside);
* ``payload_error``: ``|estimate - true change| / true change`` (scenarios with a payload event);
* ``feasible`` (1 or 0) and ``violation`` (the sum of the constraints' relative excesses);
* ``surrogate``: the smooth function the local stage descends: a soft maximum of the Cartesian
  error over time (the power mean of order :attr:`Objective.power`) over the baseline's maximum,
  plus ``penalty *`` the squared relative excess of every constraint (smooth: squared hinges,
  and a soft count of samples near a bound).
"""

from __future__ import annotations

from dataclasses import dataclass

import jax.numpy as jnp
import numpy as np

from .. import _jax  # noqa: F401 -- JAX's 64-bit mode on before any array (robotadapt._jax)
from ..dynamics.kinematics import end_effector_position
from ..study.metrics import RunMetrics, payload_weights

SOFT_BOUND_WIDTH = 0.01
"""Width of the smooth count of samples near a bound, as a fraction of the bounds' span."""


@dataclass(frozen=True)
class Objective:
    """Exact metrics, feasibility and smooth surrogate of one run (see the module docstring).

    Attributes
    ----------
    error_scale : float
        The baseline's max Cartesian error (m): the surrogate's error term is relative to it.
    baseline_roughness : tuple of float
        The baseline's torque roughness per coordinate (RMS sample-to-sample change of tau; N m, N).
    lower, upper : tuple of float
        The controller's projection bounds (``-inf``/``inf``: none).
    workspace_lower, workspace_upper : tuple of float
        The declared workspace per coordinate (``-inf``/``inf``: none).
    payload_change : float or None
        The true payload change (kg); ``None``: no payload constraint.
    payload_weights : tuple
        The payload combination, as :class:`~robotadapt.study.metrics.RunMetrics` takes it.
    payload_tolerance : float
        Largest ``|estimate - true| / true``.
    roughness_factor : float
        Largest roughness ratio to the baseline, per coordinate.
    bound_limit : float
        Largest fraction of samples with an estimate at a bound.
    payload_window : float
        Averaging window of the payload-change estimate (s).
    power : float
        Order of the power mean that stands for the maximum in the surrogate.
    penalty : float
        Weight of the squared relative constraint excesses in the surrogate.
    """

    error_scale: float
    baseline_roughness: tuple
    lower: tuple
    upper: tuple
    workspace_lower: tuple
    workspace_upper: tuple
    payload_change: float | None = None
    payload_weights: tuple = ()
    payload_tolerance: float = 0.1
    roughness_factor: float = 3.0
    bound_limit: float = 0.05
    payload_window: float = 0.5
    power: float = 16.0
    penalty: float = 10.0

    def __call__(self, result, plant, schedule):
        ok = result.status == 0
        metrics = RunMetrics(adaptive=True, payload_window=self.payload_window, payload_weights=self.payload_weights,
                             lower=self.lower, upper=self.upper).nested(result, plant, schedule)
        names, parameters = result.coordinate_names, result.parameter_names
        # Squares, not norms and roots: their derivatives stay finite where the error or a
        # coordinate's torque change is exactly zero (the first sample, a joint at rest).
        gap = end_effector_position(plant, result.q) - end_effector_position(plant, result.q_desired)
        squared = jnp.sum(gap ** 2, axis=-1) / self.error_scale ** 2
        soft = jnp.mean(squared ** (self.power / 2)) ** (1.0 / self.power)
        roughness = jnp.stack([metrics["torque_roughness"][name] for name in names])
        ratio = jnp.max(roughness / jnp.asarray(self.baseline_roughness))
        squared_ratio = jnp.max(jnp.mean(jnp.diff(result.tau, axis=0) ** 2, axis=0)
                                / jnp.asarray(self.baseline_roughness) ** 2)
        fraction = jnp.max(jnp.stack([metrics["fraction_at_bound"][name] for name in parameters]))
        lower, upper = jnp.asarray(self.lower), jnp.asarray(self.upper)
        estimates = result.estimates
        span = jnp.where(jnp.isfinite(upper - lower), upper - lower, 1.0)
        width = SOFT_BOUND_WIDTH * span
        near = jnp.where(jnp.isfinite(lower), jnp.exp(-jnp.maximum(estimates - lower, 0.0) / width), 0.0) + \
            jnp.where(jnp.isfinite(upper), jnp.exp(-jnp.maximum(upper - estimates, 0.0) / width), 0.0)
        soft_fraction = jnp.max(jnp.mean(jnp.clip(near, 0.0, 1.0), axis=0))
        outside = jnp.maximum(jnp.maximum(jnp.asarray(self.workspace_lower) - result.q,
                                          result.q - jnp.asarray(self.workspace_upper)), 0.0)
        excursion = jnp.max(outside)
        mean_square_excursion = jnp.mean(jnp.sum(outside ** 2, axis=-1))
        excesses = [ratio / self.roughness_factor - 1.0, fraction / self.bound_limit - 1.0, excursion / 0.01]
        soft_excesses = [squared_ratio / self.roughness_factor ** 2 - 1.0, soft_fraction / self.bound_limit - 1.0,
                         mean_square_excursion / 1e-6]
        out = {}
        if self.payload_change is not None:
            estimate = metrics["payload_change_estimate_kg"]
            relative = (estimate - self.payload_change) / abs(self.payload_change)
            out["payload_error"] = jnp.abs(relative)
            excesses.append(jnp.abs(relative) / self.payload_tolerance - 1.0)
            soft_excesses.append(jnp.sqrt(relative ** 2 + 1e-12) / self.payload_tolerance - 1.0)
        violation = sum(jnp.maximum(excess, 0.0) for excess in excesses)
        penalty = sum(jnp.maximum(excess, 0.0) ** 2 for excess in soft_excesses)
        out.update({
            "roughness_ratio": ratio, "bound_fraction": fraction, "workspace_excursion_m": excursion,
            "soft_max_error_m": soft * self.error_scale,
            "rms_cartesian_error_m": jnp.sqrt(jnp.mean(squared)) * self.error_scale,
            "error_ratio": self.error_scale / metrics["max_cartesian_error_m"],
            "violation": jnp.where(ok, violation, jnp.inf),
            "feasible": jnp.where(ok & (violation == 0.0), 1.0, 0.0),
            "surrogate": jnp.where(ok, soft + self.penalty * penalty, jnp.nan),
        })
        return out


@dataclass(frozen=True)
class ObjectiveFactory:
    """``factory(scenario, controller_spec) -> Objective``: the run's bounds and workspace, the rest fixed.

    Given to the sweep engine as ``extra`` (its ``repr`` enters the sweep's digest).
    """

    error_scale: float
    baseline_roughness: tuple
    payload_change: float | None
    payload_tolerance: float
    roughness_factor: float
    bound_limit: float
    power: float = 16.0
    penalty: float = 10.0

    def __call__(self, scenario, spec):
        from ..study.build import build_run_options

        adaptation = spec.adaptation
        workspace = build_run_options(scenario)["workspace"]
        n = len(self.baseline_roughness)
        low = (-np.inf,) * n if workspace is None else tuple(float(v) for v in np.broadcast_to(workspace.lower, (n,)))
        high = (np.inf,) * n if workspace is None else tuple(float(v) for v in np.broadcast_to(workspace.upper, (n,)))
        weights = (tuple(payload_weights(scenario, spec).items()),) if scenario.events else ()
        return Objective(self.error_scale, self.baseline_roughness, tuple(float(v) for v in adaptation.lower),
                         tuple(float(v) for v in adaptation.upper), low, high, self.payload_change, weights,
                         self.payload_tolerance, self.roughness_factor, self.bound_limit,
                         float(scenario.analysis.payload_window), self.power, self.penalty)
