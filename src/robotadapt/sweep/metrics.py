"""The metrics of ``robotadapt run``, computed inside the compiled batch for every run of a sweep.

:func:`robotadapt.study.runner.run_metrics` computes a run's ``metrics.json`` entry with NumPy
from its full time series. A sweep of thousands of runs cannot bring every time series back to
Python, so :class:`RunSummary` computes the same numbers in JAX, inside the vectorised program
(``tests/test_sweep.py`` checks it against ``run_metrics``):

* ``max_abs_error_<q>``, ``rms_error_<q>``: per coordinate, over the whole run
  (:func:`robotadapt.sim.tracking_metrics`);
* ``max_cartesian_error_m``: the largest distance between the desired and actual hand
  positions (:func:`robotadapt.sim.cartesian_error`);
* ``max_abs_error_after_last_event_<q>``: from the last event on (runs with events);
* ``initial_<p>``, ``final_<p>``: the estimates at the first and last sample (adaptive runs);
* ``payload_change_estimate_kg``: the change of the ``m2 + m3`` estimate across the first
  event, each side averaged over ``payload_window`` seconds
  (:func:`robotadapt.study.runner.payload_change_estimates`).

A run that stopped early has only ``status`` and ``failure_time_s``; its other metrics are NaN.
"""

from __future__ import annotations

from dataclasses import dataclass

import jax.numpy as jnp

from ..dynamics.kinematics import end_effector_position

PAYLOAD_WEIGHTS = (("m2", 1.0), ("m3", 1.0))
"""``m2 + m3``: the payload-change combination (eq 3.29's equal columns), as in the runner."""


def _masked_mean(values, mask):
    return jnp.sum(jnp.where(mask, values, 0.0)) / jnp.sum(mask)


@dataclass(frozen=True)
class RunSummary:
    """Metrics of one run as a dict of scalars; a static (hashable) part of the compiled batch.

    Parameters
    ----------
    adaptive : bool
        Report the initial and final estimates and the payload-change estimate.
    payload_window : float
        Averaging window of the payload-change estimate (s).
    cartesian : bool
        Report ``max_cartesian_error_m`` (the plant must be built on a chain).

    Call it as ``summary(result, plant, schedule)`` inside the compiled program: the event
    times come from the schedule (they may differ from run to run).
    """

    adaptive: bool
    payload_window: float = 0.5
    cartesian: bool = True

    def __call__(self, result, plant, schedule):
        t = result.t
        ok = result.status == 0
        error = result.error
        names = result.coordinate_names
        out = {"status": result.status, "failure_time_s": result.failure_time}

        def finite(value):
            return jnp.where(ok, value, jnp.nan)

        for i, name in enumerate(names):
            out[f"max_abs_error_{name}"] = finite(jnp.max(jnp.abs(error[:, i])))
            out[f"rms_error_{name}"] = finite(jnp.sqrt(jnp.mean(error[:, i] ** 2)))
        if self.cartesian:
            gap = end_effector_position(plant, result.q) - end_effector_position(plant, result.q_desired)
            out["max_cartesian_error_m"] = finite(jnp.max(jnp.linalg.norm(gap, axis=-1)))
        events = schedule.times
        if events.shape[0]:
            after = t >= events[-1]
            for i, name in enumerate(names):
                out[f"max_abs_error_after_last_event_{name}"] = finite(jnp.max(jnp.where(after, jnp.abs(error[:, i]),
                                                                                         -jnp.inf)))
        if self.adaptive:
            for j, name in enumerate(result.parameter_names):
                out[f"initial_{name}"] = finite(result.estimates[0, j])
                out[f"final_{name}"] = finite(result.estimates[-1, j])
            weights = dict(PAYLOAD_WEIGHTS)
            if events.shape[0] and all(name in result.parameter_names for name in weights):
                combined = sum(weight * result.estimates[:, result.parameter_names.index(name)]
                               for name, weight in weights.items())
                event = events[0]
                # The interval the first event starts ends at the next event (or the run's end).
                inside = t < events[1] if events.shape[0] > 1 else jnp.ones_like(t, dtype=bool)
                end = jnp.max(jnp.where(inside, t, -jnp.inf))
                before = (t >= event - self.payload_window) & (t < event)
                later = inside & (t >= end - self.payload_window)
                out["payload_change_estimate_kg"] = finite(_masked_mean(combined, later) - _masked_mean(combined, before))
        return out
