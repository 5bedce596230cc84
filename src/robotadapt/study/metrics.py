"""The metrics of a run: one implementation (JAX) for ``robotadapt run`` and ``robotadapt sweep``.

:class:`RunMetrics` computes every per-run number from a
:class:`~robotadapt.sim.SimulationResult` with JAX, so the same code runs inside the compiled,
vectorised program of a sweep (``simulate_batch(..., summary=RunMetrics(...))``, only numbers
come back) and on the one result of a ``robotadapt run`` (:func:`run_metrics`, which shapes it
into the run's ``metrics.json`` entry). There is one key schema: a sweep row's column is the
``metrics.json`` key path joined by ``_`` (:func:`flatten_metrics`), e.g. ``max_abs_error`` ->
``{"theta1": ...}`` is the column ``max_abs_error_theta1``.

Keys (units of the coordinates and parameters; ``<q>`` a coordinate, ``<p>`` a parameter):

* ``status``, ``failure_time_s``;
* ``max_abs_error/<q>``, ``rms_error/<q>``, ``max_cartesian_error_m`` (the largest distance
  between the desired and the actual hand position), ``max_abs_error_after_last_event/<q>``;
* ``torque_roughness/<q>``: RMS of the sample-to-sample change of the commanded force
  ``tau`` (N m or N);
* ``saturation_time_s/<q>``, ``saturation_fraction/<q>`` (where the result records them);
* ``workspace/left`` (the workspace flag), ``workspace/first_exit_time_s``,
  ``workspace/time_outside_s`` (runs with a declared workspace);
* adaptive runs: ``initial_parameters/<p>``, ``final_parameters/<p>`` (first and last
  sample), ``estimate_min/<p>``, ``estimate_max/<p>`` (range over the run),
  ``fraction_at_bound/<p>`` (fraction of the samples with the estimate at or beyond one of
  its adaptation bounds); with payload events ``payload_change_estimate_kg`` (first event)
  and ``payload_change_estimates_kg`` (every event, when there are several).

The payload combination is the model's: for a model listed in
:data:`robotadapt.registry.PARAMETER_COMBINATIONS` the combination its ``payload`` meta
names (``m2 + m3`` for the SAM's simple models), for a chain model the mass ``m_<link>`` of the
payload's link (:func:`payload_weights`). A run that stopped early keeps ``status``,
``failure_time_s``, saturation and workspace; its other numbers are NaN in a sweep row and
absent from ``metrics.json``.

A run's *final estimate* (what the report's tables and the thesis claims quote) is the mean of
each estimate over the run's last ``analysis.payload_window`` seconds (:func:`final_estimates`),
not ``final_parameters``' last sample, which an adaptive law's ripple makes arbitrary.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np

from ..config._robots import link_names
from ..dynamics.kinematics import end_effector_position
from ..dynamics.terms import inverse_dynamics, mass_matrix, regressor, regressor_offset
from ..errors import ConfigError, SimulationError
from ..registry import PARAMETER_COMBINATIONS
from ..sim.events import ParameterSchedule, with_link_mass
from ..sim.status import Status
from .build import build_run_options, has_workspace, payload_link

BEST_FIT_STRIDE = 10
"""Every this many samples of a run enter the least-squares best fit."""
SCALAR_KEYS = ("status", "failure_time_s", "max_cartesian_error_m", "payload_change_estimate_kg")
"""Keys of :meth:`RunMetrics.nested` that are scalars; the others map names to scalars (or list events)."""


def _named(names, values) -> dict:
    return {name: values[i] for i, name in enumerate(names)}


@dataclass(frozen=True)
class RunMetrics:
    """Metrics of one run (module docstring); a static (hashable) part of a compiled batch.

    Parameters
    ----------
    adaptive : bool
        Report the estimates' initial and final values, range and time at a bound, and the
        payload-change estimate.
    payload_window : float
        Averaging window of the payload-change estimate (s).
    cartesian : bool
        Report ``max_cartesian_error_m`` (the plant must be built on a chain).
    payload_weights : tuple
        One entry per payload event: ``((parameter name, weight), ...)`` of the combination
        whose change across the event is the payload-change estimate (empty: no estimate).
    lower, upper : tuple of float, optional
        The adaptation bounds per parameter (``fraction_at_bound``; none without them).
    workspace : bool
        Report the workspace flag (the run was simulated with a declared workspace).

    Call it as ``metrics(result, plant, schedule)`` inside the compiled program (flat keys,
    :func:`flatten_metrics`), or :meth:`nested` for the ``metrics.json`` layout: the event
    times come from the schedule (they may differ from run to run). Bounds are static here, so
    runs that differ in their bounds compile one program each.

    Examples
    --------
    >>> import robotadapt as ra
    >>> arm = ra.robots.robot("planar_2r")
    >>> reference = ra.reference.sinusoids([0.2, 0.1], [0.5, 0.5], duration=0.05, dt=0.01)
    >>> result = ra.simulate(arm, ra.ComputedTorque(arm, [25.0, 25.0], [10.0, 10.0]), reference)
    >>> row = RunMetrics(adaptive=False)(result, arm, ParameterSchedule.constant(arm.parameters))
    >>> sorted(row)[:3], float(row["max_abs_error_q1"]) < 1e-3
    (['failure_time_s', 'max_abs_error_q1', 'max_abs_error_q2'], True)
    """

    adaptive: bool
    payload_window: float = 0.5
    cartesian: bool = True
    payload_weights: tuple = ()
    lower: tuple | None = None
    upper: tuple | None = None
    workspace: bool = False

    def __call__(self, result, plant, schedule) -> dict:
        return flatten_metrics(self.nested(result, plant, schedule))

    def nested(self, result, plant, schedule, bounds=None) -> dict:
        """The metrics in the ``metrics.json`` layout (JAX scalars), see the module docstring.

        ``bounds``, a pair of arrays ``(lower, upper)``, replaces :attr:`lower` and
        :attr:`upper` (traced, so runs with other bounds share one compiled program).

        Every metric is a reduction over the samples (:data:`REDUCTIONS`) of a per-sample term
        (:meth:`terms`), finished by :meth:`finish`; here the terms are computed on the whole
        time series at once, and the native backend accumulates the same terms sample by
        sample inside its loop (:meth:`accumulate`), so no time series is stored.
        """
        t, tau = result.t, result.tau
        terms = self.terms(plant, schedule.times, interval_ends(t, schedule.times), t, result.q, result.q_desired,
                           tau[1:], tau[:-1], False, result.estimates, result.parameter_names, bounds)
        reduced = {name: REDUCTIONS[kind](value) for name, (kind, value) in terms.items()}
        return self.finish(reduced, result, schedule.times, t.shape[0])

    def _bounds(self, bounds):
        if bounds is None and self.adaptive and self.lower is not None and self.upper is not None:
            return jnp.asarray(self.lower), jnp.asarray(self.upper)
        return bounds

    def terms(self, plant, events, ends, t, q, q_desired, tau, tau_before, first, estimates, parameters,
              bounds=None) -> dict:
        """The per-sample values the metrics reduce: ``{name: (reduction, value)}``.

        Every argument but the first three and the names has the same leading sample axes
        (none for one sample, ``(N,)`` for a whole run), except ``tau`` and ``tau_before``:
        the force of a sample and of the one before it (``result.tau[1:]`` and
        ``result.tau[:-1]`` for a whole run), whose squared change is the roughness; ``first``
        marks the first sample, which has no change. ``events`` are the schedule's event
        times, ``ends`` :func:`interval_ends` of them. Reductions are :data:`REDUCTIONS`' names.
        """
        error = q_desired - q
        out = {"abs_error": ("max", jnp.abs(error)), "square_error": ("sum", error**2)}
        if self.cartesian:
            gap = end_effector_position(plant, q) - end_effector_position(plant, q_desired)
            out["cartesian_error"] = ("max", jnp.linalg.norm(gap, axis=-1))
        out["roughness"] = ("sum", jnp.where(first, 0.0, (tau - tau_before) ** 2))
        if events.shape[0]:
            after = jnp.asarray(t >= events[-1])
            out["error_after_last_event"] = ("max", jnp.where(after[..., None], jnp.abs(error), -jnp.inf))
        if not self.adaptive:
            return out
        out.update(initial_parameters=("first", estimates), final_parameters=("last", estimates),
                   estimate_min=("min", estimates), estimate_max=("max", estimates))
        bounds = self._bounds(bounds)
        if bounds is not None:
            at_bound = (estimates <= bounds[0]) | (estimates >= bounds[1])
            out["at_bound"] = ("sum", at_bound.astype(estimates.dtype))
        if not (events.shape[0] and self.payload_weights and self.payload_weights[0]):
            return out
        for index in range(events.shape[0]):
            weights = dict(self.payload_weights[index]) if index < len(self.payload_weights) else {}
            combined = sum((weight * estimates[..., parameters.index(name)] for name, weight in weights.items()),
                           jnp.zeros_like(t))
            event = events[index]
            # The interval the event starts ends at the next event (or the run's end).
            inside = t < events[index + 1] if index + 1 < events.shape[0] else jnp.ones_like(t, dtype=bool)
            before = (t >= event - self.payload_window) & (t < event)
            later = inside & (t >= ends[index] - self.payload_window)
            for window, mask in (("before", before), ("later", later)):
                out[f"payload_{window}_{index}"] = ("sum", jnp.where(mask, combined, 0.0))
                out[f"payload_{window}_samples_{index}"] = ("sum", mask.astype(t.dtype))
        return out

    def finish(self, reduced, result, events, samples: int) -> dict:
        """The :meth:`nested` dict from the reduced :meth:`terms` and the run's status fields.

        ``result`` needs its status, failure, saturation and workspace fields and names only
        (its time series may be ``None``); ``samples`` is the run's number of samples ``N``.
        """
        ok, names, parameters = result.status == Status.COMPLETED, result.coordinate_names, result.parameter_names

        def finite(value):
            return jnp.where(ok, value, jnp.nan)

        out = {"status": result.status, "failure_time_s": result.failure_time,
               "max_abs_error": _named(names, finite(reduced["abs_error"])),
               "rms_error": _named(names, finite(jnp.sqrt(reduced["square_error"] / samples)))}
        if self.cartesian:
            out["max_cartesian_error_m"] = finite(reduced["cartesian_error"])
        out["torque_roughness"] = _named(names, finite(jnp.sqrt(reduced["roughness"] / (samples - 1))))
        if result.saturation_time is not None and result.simulated_time is not None:
            simulated = result.simulated_time
            out["saturation_time_s"] = _named(names, result.saturation_time)
            out["saturation_fraction"] = _named(names, result.saturation_time / jnp.where(simulated > 0, simulated,
                                                                                           jnp.inf))
        if self.workspace and result.workspace_exit_time is not None:
            exit_time = result.workspace_exit_time
            out["workspace"] = {"left": jnp.isfinite(exit_time),
                                "first_exit_time_s": jnp.where(jnp.isfinite(exit_time), exit_time, jnp.nan),
                                "time_outside_s": result.time_outside_workspace}
        if events.shape[0]:
            out["max_abs_error_after_last_event"] = _named(names, finite(reduced["error_after_last_event"]))
        if not self.adaptive:
            return out
        for key in ("initial_parameters", "final_parameters", "estimate_min", "estimate_max"):
            out[key] = _named(parameters, finite(reduced[key]))
        if "at_bound" in reduced:
            out["fraction_at_bound"] = _named(parameters, finite(reduced["at_bound"] / samples))
        if "payload_before_0" not in reduced:
            return out
        changes = [finite(reduced[f"payload_later_{index}"] / reduced[f"payload_later_samples_{index}"]
                          - reduced[f"payload_before_{index}"] / reduced[f"payload_before_samples_{index}"])
                   for index in range(events.shape[0])]
        out["payload_change_estimate_kg"] = changes[0]
        if len(changes) > 1:
            out["payload_change_estimates_kg"] = changes
        return out

    @staticmethod
    def start(terms) -> dict:
        """The accumulators of :meth:`accumulate` before the first sample (``terms``: one sample's, or their shapes)."""
        initial = {"max": -jnp.inf, "min": jnp.inf, "sum": 0.0, "first": 0.0, "last": 0.0}
        return {name: jnp.full(jnp.shape(value), initial[kind], dtype=value.dtype)
                for name, (kind, value) in terms.items()}

    @staticmethod
    def accumulate(accumulators, terms, first) -> dict:
        """The accumulators after one more sample's ``terms`` (``first``: it is the run's first sample).

        ``max``/``min`` keep the running extreme (a NaN stays, as in :data:`REDUCTIONS`), ``sum``
        adds, ``first`` keeps the first sample's value, ``last`` the latest.
        """
        step = {"max": jnp.maximum, "min": jnp.minimum, "sum": jnp.add,
                "first": lambda acc, value: jnp.where(first, value, acc), "last": lambda acc, value: value}
        return {name: step[kind](accumulators[name], value) for name, (kind, value) in terms.items()}


REDUCTIONS = {"max": lambda value: jnp.max(value, axis=0), "min": lambda value: jnp.min(value, axis=0),
              "sum": lambda value: jnp.sum(value, axis=0), "first": lambda value: value[0],
              "last": lambda value: value[-1]}
"""How :meth:`RunMetrics.terms` are reduced over a run's samples (leading axis)."""


def interval_ends(t, events):
    """``(E,)``: the last sample time of the interval each event starts (before the next event, or the run's last).

    Examples
    --------
    >>> import numpy as np
    >>> [float(v) for v in interval_ends(np.arange(6) * 0.5, np.array([0.6, 1.8]))]
    [1.5, 2.5]
    """
    ends = [jnp.max(jnp.where(t < events[index + 1] if index + 1 < events.shape[0] else jnp.ones_like(t, dtype=bool),
                              t, -jnp.inf)) for index in range(events.shape[0])]
    return jnp.stack(ends) if ends else jnp.zeros((0,), dtype=jnp.result_type(t))


def flatten_metrics(nested: dict, prefix: str = "") -> dict:
    """A sweep row from a :meth:`RunMetrics.nested` dict: key paths joined by ``_``, list items by index.

    Examples
    --------
    >>> flatten_metrics({"status": 0, "max_abs_error": {"theta1": 0.1, "x": 0.2}, "changes_kg": [1.0, 2.0]})
    {'status': 0, 'max_abs_error_theta1': 0.1, 'max_abs_error_x': 0.2, 'changes_kg_0': 1.0, 'changes_kg_1': 2.0}
    """
    flat = {}
    for key, value in nested.items():
        name = f"{prefix}{key}"
        if isinstance(value, dict):
            flat.update(flatten_metrics(value, name + "_"))
        elif isinstance(value, (list, tuple)):
            flat.update(flatten_metrics({str(i): item for i, item in enumerate(value)}, name + "_"))
        else:
            flat[name] = value
    return flat


# ------------------------------------------------------------------------------------------
# the payload combination and the identifiable combinations of a controller model


def payload_weights(scenario, spec, event=None) -> dict:
    """The estimates whose change across ``event`` is the payload-change estimate (``{name: weight}``).

    A controller model listed in :data:`robotadapt.registry.PARAMETER_COMBINATIONS`: the
    combination its ``payload`` meta names (``m2 + m3`` for the SAM's simple models). A chain
    model: its adapted mass ``m_<link>`` of the payload's link (the plant link of that name,
    else the link at the same index). Empty when that mass is not adapted (no estimate).

    Parameters
    ----------
    scenario : robotadapt.config.Scenario
    spec : robotadapt.config.ControllerSpec
    event : robotadapt.config.EventSpec, optional
        Default the scenario's first event.
    """
    if spec.model in PARAMETER_COMBINATIONS:
        entry = PARAMETER_COMBINATIONS.entry(spec.model)
        return dict(entry.load()(spec.parameter_names)[entry.meta["payload"]])
    event = scenario.events[0] if event is None else event
    index = payload_link(scenario, event)
    plant_link = scenario.plant.link_names[index]
    names = link_names(spec.chain())
    name = f"m_{plant_link if plant_link in names else names[index]}"
    return {name: 1.0} if name in spec.parameter_names else {}


def identifiable_combinations(model_name: str, names) -> dict[str, dict[str, float]]:
    """``{combination: {parameter: weight}}`` a controller model's estimates determine.

    A model listed in :data:`robotadapt.registry.PARAMETER_COMBINATIONS` (the SAM's simple
    models, whose equal regressor columns leave only sums identifiable) gives its own; any
    other model each parameter alone.

    Examples
    --------
    >>> identifiable_combinations("robot", ("m_link1", "m_link2"))
    {'m_link1': {'m_link1': 1.0}, 'm_link2': {'m_link2': 1.0}}
    """
    if model_name in PARAMETER_COMBINATIONS:
        return PARAMETER_COMBINATIONS.load(model_name)(tuple(names))
    return {name: {name: 1.0} for name in names}


def combine(values: dict[str, float], combinations: dict) -> dict[str, float]:
    """``values`` (by parameter name) in the given combinations (:func:`identifiable_combinations`).

    Examples
    --------
    >>> combine({"a": 1.0, "b": 2.0}, {"a+b": {"a": 1.0, "b": 1.0}})
    {'a+b': 3.0}
    """
    return {key: float(sum(weight * values[name] for name, weight in weights.items()))
            for key, weights in combinations.items()}


def metrics_for(scenario, spec) -> RunMetrics:
    """The :class:`RunMetrics` of one controller of a scenario, as ``robotadapt run`` computes them."""
    adaptation = spec.adaptation
    weights = ()
    if adaptation is not None and scenario.events:
        weights = tuple(tuple(payload_weights(scenario, spec, event).items()) for event in scenario.events)
    return RunMetrics(adaptive=adaptation is not None, payload_window=float(scenario.analysis.payload_window),
                      payload_weights=weights,
                      lower=None if adaptation is None else tuple(map(float, adaptation.lower)),
                      upper=None if adaptation is None else tuple(map(float, adaptation.upper)),
                      workspace=has_workspace(scenario))


# ------------------------------------------------------------------------------------------
# one run's metrics.json entry


@eqx.filter_jit
def _nested(metrics, result, plant, schedule, bounds):
    return metrics.nested(result, plant, schedule, bounds)


def _plain(value):
    """JAX scalars of a nested dict as Python floats (``bool`` for the workspace flag)."""
    if isinstance(value, dict):
        return {key: _plain(item) for key, item in value.items()}
    if isinstance(value, (list, tuple)):
        return [_plain(item) for item in value]
    array = np.asarray(value)
    return bool(array) if array.dtype == bool else float(array)


@eqx.filter_jit
def _inertia_at(plant, params, q):
    return mass_matrix(plant, q, params)


def link_mass_pose_change(result, scenario, plant, coordinate: int) -> dict:
    """How much the plant's own inertia in ``coordinate`` changes between the payload-change windows.

    The plant's link-only inertia ``M_jj`` (the payload link's mass set to 0) at the mean pose
    of the window before the first payload event and of the window at the end of that event's
    interval (the windows of the payload-change estimate). A model whose payload combination
    is that coordinate's mass (the SAM's ``m2 + m3`` in ``x``) has to absorb this pose effect
    together with the payload, so it is the expected bias of the payload-change estimate.

    Returns
    -------
    dict
        ``x_before_m``, ``x_after_m`` (the coordinate's mean in each window) and ``change_kg``
        (``M_jj`` after minus before).
    """
    window, event = scenario.analysis.payload_window, scenario.events[0]
    stop = scenario.events[1].time if len(scenario.events) > 1 else None
    t, q = np.asarray(result.t), np.asarray(result.q)
    end = t[-1] if stop is None else t[t < stop][-1]
    before = q[(t >= event.time - window) & (t < event.time)].mean(axis=0)
    after = q[(t >= end - window) & (t <= end)].mean(axis=0)
    links = with_link_mass(plant, payload_link(scenario, event), 0.0)
    inertia = [float(np.asarray(_inertia_at(plant, links, jnp.asarray(pose)))[coordinate, coordinate])
               for pose in (before, after)]
    return {"x_before_m": float(before[coordinate]), "x_after_m": float(after[coordinate]),
            "change_kg": inertia[1] - inertia[0]}


def run_metrics(scenario, spec, plant, result, schedule=None) -> dict:
    """The run's entry of ``metrics.json`` (``docs/scenarios.md``): :class:`RunMetrics` of one run.

    Parameters
    ----------
    scenario : robotadapt.config.Scenario
    spec : robotadapt.config.ControllerSpec
    plant : AbstractModel
    result : SimulationResult
        One run of ``spec``'s controller on ``plant``.
    schedule : ParameterSchedule, optional
        The plant's schedule (default: built from the scenario's events).
    """
    from .build import build_schedule

    schedule = build_schedule(scenario, plant) if schedule is None else schedule
    schedule = ParameterSchedule.constant(plant.parameters) if schedule is None else schedule
    metrics = metrics_for(scenario, spec)
    bounds = None if metrics.lower is None else (np.asarray(metrics.lower), np.asarray(metrics.upper))
    values = _plain(_nested(dataclasses.replace(metrics, lower=None, upper=None), result, plant, schedule, bounds))
    entry = {"controller": spec.kind, "model": spec.model_label}
    workspace = build_run_options(scenario)["workspace"]
    if workspace is not None:
        exit_time = values["workspace"]["first_exit_time_s"]
        values["workspace"] = {"lower": [float(v) for v in np.broadcast_to(workspace.lower, plant.n_dof)],
                               "upper": [float(v) for v in np.broadcast_to(workspace.upper, plant.n_dof)],
                               **values["workspace"],
                               "first_exit_time_s": exit_time if math.isfinite(exit_time) else None}
    kept = ("saturation_time_s", "saturation_fraction", "workspace")
    if not result.ok:
        try:
            result.raise_for_status()
        except SimulationError as error:
            message = str(error)
        entry.update(status="failed", error=message, failure_time_s=values["failure_time_s"],
                     reason=result.failure_reason())
        entry.update({key: values[key] for key in kept if key in values})
        return entry
    entry["status"] = "completed"
    for key in ("max_abs_error", "rms_error", "max_cartesian_error_m", *kept, "max_abs_error_after_last_event"):
        if key in values:
            entry[key] = values[key]
    entry["torque_roughness"] = values["torque_roughness"]
    for key in ("initial_parameters", "final_parameters", "payload_change_estimate_kg", "payload_change_estimates_kg",
                "estimate_min", "estimate_max", "fraction_at_bound"):
        if key in values:
            entry[key] = values[key]
    if "payload_change_estimate_kg" in entry and spec.model in PARAMETER_COMBINATIONS:
        coordinate = PARAMETER_COMBINATIONS.entry(spec.model).meta.get("pose_coordinate")
        if coordinate is not None:
            entry["link_mass_pose_change_kg"] = link_mass_pose_change(result, scenario, plant, coordinate)
    return entry


def baseline_comparison(entry: dict, baseline_name: str, baseline: dict) -> dict | None:
    """A run's errors against the computed-torque baseline run of the same scenario (or sweep point).

    Parameters
    ----------
    entry, baseline : dict
        ``metrics.json`` entries (:func:`run_metrics`) of the run and of the baseline run, or
        two sweep rows of the same point (flat keys: then only the Cartesian ratio; the sweep
        adds ``flatten_metrics({"computed_torque_baseline": ...})`` to the row).
    baseline_name : str
        The baseline run's name.

    Returns
    -------
    dict or None
        ``{"run": baseline_name, "max_cartesian_error_m": baseline's, "error_ratio": baseline's /
        the run's max Cartesian error, "max_abs_error_ratio": {q: ratio}}``; ``None`` unless both
        completed. A ratio above 1 means the run tracks better than the baseline.

    Examples
    --------
    >>> ct = {"status": "completed", "max_cartesian_error_m": 0.5, "max_abs_error": {"x": 0.4}}
    >>> run = {"status": "completed", "max_cartesian_error_m": 0.01, "max_abs_error": {"x": 0.02}}
    >>> baseline_comparison(run, "computed_torque", ct)["error_ratio"]
    50.0
    >>> rows = {"status": "completed", "max_cartesian_error_m": 0.01}, {"status": "completed", "max_cartesian_error_m": 0.5}
    >>> flatten_metrics({"computed_torque_baseline": baseline_comparison(rows[0], "computed_torque", rows[1])})
    {'computed_torque_baseline_run': 'computed_torque', 'computed_torque_baseline_max_cartesian_error_m': 0.5, 'computed_torque_baseline_error_ratio': 50.0}
    """
    if entry.get("status") != "completed" or baseline.get("status") != "completed":
        return None

    def ratio(a, b):
        return a / b if b > 0 else math.inf

    comparison = {"run": baseline_name}
    if "max_cartesian_error_m" in entry and "max_cartesian_error_m" in baseline:
        comparison["max_cartesian_error_m"] = baseline["max_cartesian_error_m"]
        comparison["error_ratio"] = ratio(baseline["max_cartesian_error_m"], entry["max_cartesian_error_m"])
    if isinstance(entry.get("max_abs_error"), dict) and isinstance(baseline.get("max_abs_error"), dict):
        comparison["max_abs_error_ratio"] = {name: ratio(value, entry["max_abs_error"][name])
                                             for name, value in baseline["max_abs_error"].items()}
    return comparison


# ------------------------------------------------------------------------------------------
# least-squares best fit (case 1)


@eqx.filter_jit
def _fit_system(model, plant, schedule, t, q, qd, qdd):
    params = jax.vmap(schedule.at)(t)
    target = jax.vmap(lambda p, a, b, c: inverse_dynamics(plant, a, b, c, p))(params, q, qd, qdd)
    return regressor(model, q, qd, qdd), regressor_offset(model, q, qd, qdd), target


def best_fit(model, plant, schedule, result, combinations=None, stride: int = BEST_FIT_STRIDE) -> dict:
    """Least-squares fit of a linear-in-parameters model to the plant along a run's motion.

    Stacks ``Y_p(q, qd, qdd)`` of ``model`` at every ``stride``-th sample of the plant's
    actual motion in ``result`` and solves ``min ||Y_p p + tau_0 - tau_plant||`` (all rows,
    unweighted, in the coordinates' force units), where ``tau_plant`` is the plant's inverse
    dynamics there with the parameters in force. The minimum-norm solution is returned; where
    the model has equal regressor columns only the ``combinations`` are unique.

    Parameters
    ----------
    model, plant : AbstractModel
    schedule : ParameterSchedule or None
        The plant's parameters over time (``None``: constant).
    result : SimulationResult
    combinations : dict, optional
        ``{combination: {parameter: weight}}`` (:func:`identifiable_combinations`); default
        each parameter alone.
    stride : int

    Returns
    -------
    dict
        ``parameters`` (min-norm solution by name), ``combinations``, ``rank``,
        ``rms_residual`` (per coordinate) and ``samples``.
    """
    index = np.arange(0, np.asarray(result.t).shape[0], stride)
    columns = [jnp.asarray(np.asarray(getattr(result, name))[index]) for name in ("t", "q", "qd", "qdd")]
    schedule = ParameterSchedule.constant(plant.parameters) if schedule is None else schedule
    y, offset, target = (np.asarray(a) for a in _fit_system(model, plant, schedule, *columns))
    k = y.shape[-1]
    solution, _, rank, _ = np.linalg.lstsq(y.reshape(-1, k), (target - offset).reshape(-1), rcond=None)
    residual = np.einsum("snk,k->sn", y, solution) + offset - target
    names = model.parameter_names
    combinations = {name: {name: 1.0} for name in names} if combinations is None else combinations
    parameters = dict(zip(names, map(float, solution)))
    return {"parameters": parameters, "combinations": combine(parameters, combinations), "rank": int(rank),
            "rms_residual": dict(zip(plant.coordinate_names, map(float, np.sqrt(np.mean(residual**2, axis=0))))),
            "samples": int(index.shape[0])}


def final_window(t, window: float) -> np.ndarray:
    """Mask of the samples in the last ``window`` seconds of a run, ``t >= t[-1] - window`` (at least the last one).

    Examples
    --------
    >>> final_window([0.0, 0.5, 1.0, 1.5, 2.0], 0.5).tolist()
    [False, False, False, True, True]
    """
    t = np.asarray(t, dtype=float)
    if t.ndim != 1 or t.size == 0:
        raise ConfigError(f"final_window needs a non-empty 1-D time vector, got shape {t.shape}")
    if not window >= 0:
        raise ConfigError(f"final_window: the window must be >= 0 s, got {window!r}")
    return t >= t[-1] - window


def final_estimates(result, window: float) -> dict[str, float]:
    """Each parameter estimate's *final* value: its mean over the run's last ``window`` seconds.

    The report's and the thesis claims' "final estimate" (not the last sample, which an
    adaptive law's ripple makes arbitrary); the window is the scenario's
    ``analysis.payload_window`` (0.5 s by default), the same as the payload-change estimate's.

    Parameters
    ----------
    result : SimulationResult
        One run: ``t`` (N,) s, ``estimates`` (N, k), ``parameter_names`` (k).
    window : float
        Seconds (>= 0); 0 takes the last sample alone.

    Returns
    -------
    dict
        ``{parameter name: mean}``.

    Examples
    --------
    >>> from types import SimpleNamespace
    >>> run = SimpleNamespace(t=[0.0, 1.0, 2.0, 3.0], estimates=[[0.0], [1.0], [2.0], [4.0]], parameter_names=("m",))
    >>> final_estimates(run, 1.0), final_estimates(run, 0.0)
    ({'m': 3.0}, {'m': 4.0})
    """
    mask = final_window(result.t, window)
    estimates = np.asarray(result.estimates, dtype=float)
    means = estimates[mask].mean(axis=0)
    return {name: float(value) for name, value in zip(result.parameter_names, means)}
