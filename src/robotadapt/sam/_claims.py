"""The thesis's claims for its three cases (Olson 2003, ch. 4) set beside the measured values, per run.

The claims provider of the SAM scenarios (:data:`robotadapt.registry.CLAIMS`): the generic
study code calls :func:`scenario_claims` with the scenario and its runs and turns each
returned dict (the keys of :class:`robotadapt.study.records.Claim`) into a record. Every
claim names the run it judges (``run``) and the settings it was measured with
(``settings``): the scenario's shipped settings, or the best feasible point of the tuner's
search for that run (:func:`robotadapt.tune._record.shipped_search`, linked in ``link``).

Verdicts (the tolerance of each claim is in its ``tolerance``; the report states the rules,
:data:`robotadapt.report.writer.VERDICT_MEANINGS`):

* a **value** (a CT error of 0.5 m, a payload change of 215 kg, a Table 4.2 estimate):
  ``reproduced`` within ``VALUE_TOLERANCE`` (relative) of the thesis's number, else
  ``not reproduced`` (the measured text says by how much, and in which direction);
* an **improvement factor** ("a factor of ten", "roughly 100 times better"): ``reproduced``
  within a factor ``FACTOR_TOLERANCE`` of the thesis's factor either way, ``exceeded`` above
  that band, ``not reproduced`` below it. Merely better than computed torque is *not*
  reproduced. The factor is the computed-torque run's maximum Cartesian error over the
  run's, where computed torque is run as the thesis ran it (the simple model); the factor
  against computed torque with the nominal gravity term (``computed_torque_augmented``)
  is quoted beside it, so the share of the gain that is adaptation proper is visible;
* a **trend** (case 1's estimates move towards the plant): for each identifiable
  combination (``Izz1+Iyy2+m1*Lc1^2``, ``m2+m3``) the share of its initial distance to the
  least-squares best fit that remains at the end; ``reproduced`` when every share is at most
  ``TREND_SHARE``, else ``not reproduced``.

A missing or failed run gives ``not reproduced`` with the reason. A "final" estimate is the
mean over the run's last ``analysis.payload_window`` seconds
(:func:`robotadapt.study.metrics.final_estimates`), not the last sample.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from pathlib import Path

from ..study.build import true_payload_change
from ..study.metrics import combine, final_estimates, identifiable_combinations
from ._data import GRAVITY_PARAMETER_NAME, TABLE_4_1_TRUE, TABLE_4_2_ESTIMATED, THESIS_PUSHES
from ._gravity import plant_gravity_parameter
from ._models import simple_parameters

VALUE_TOLERANCE = 0.10
"""Relative tolerance of a value claim (and of an honest payload-change estimate)."""
FACTOR_TOLERANCE = 1.25
"""An improvement factor is reproduced within this factor of the thesis's, either way (x80 to x125 for x100)."""
TREND_SHARE = 0.5
"""Largest share of the initial distance to the best fit that may remain for a trend to be reproduced."""

THESIS_CT_ERROR_M = 0.5
THESIS_CASE2_FACTOR = 10.0
THESIS_CASE3_FACTOR = 100.0
THESIS_PAYLOAD_CHANGE_KG = 215.0

BASELINE = "computed_torque"
"""The thesis's computed-torque run (simple model, no gravity term): the denominator of every factor claim."""
GRAVITY_BASELINE = "computed_torque_augmented"
"""Computed torque with the nominal gravity term: the second baseline quoted beside every factor."""
ADAPTIVE_RUNS = ("adaptive", "adaptive_augmented")
"""The adaptive runs whose claims are checked (the thesis ran the first; the second adds the gravity column)."""

SHIPPED = "shipped"
"""``settings`` of a claim measured with the scenario's own (shipped) settings."""
SEARCHED = "tuned search: best feasible"
"""``settings`` of a claim measured at the best feasible point of the tuner's shipped search record."""
SHIPPED_IS_SEARCHED = "shipped = tuned search: best feasible"
"""``settings`` of a claim whose shipped run is the search's best feasible point (one row, judged once)."""

Search = Callable[[str, str], "dict | None"]
"""``search(scenario name, run name)``: the tuner's shipped search record of that run, or ``None``."""

_PACKAGE_PARENT = Path(__file__).resolve().parent.parent.parent
"""The folder holding the ``robotadapt`` package: links to shipped records are relative to it."""


def _claim(source, statement, thesis_value, measured_value, verdict, explanation="", *, run="", settings=SHIPPED,
           tolerance="", link="") -> dict:
    """One claim as plain data (the fields of :class:`robotadapt.study.records.Claim`)."""
    return {"source": source, "statement": statement, "thesis_value": thesis_value,
            "measured_value": measured_value, "verdict": verdict, "explanation": explanation, "run": run,
            "settings": settings, "tolerance": tolerance, "link": link}


def value_verdict(measured: float, claimed: float, tolerance: float = VALUE_TOLERANCE) -> str:
    """Verdict of a measured value against a claimed one: within ``tolerance`` (relative) or not.

    Examples
    --------
    >>> value_verdict(0.54, 0.5), value_verdict(0.56, 0.5), value_verdict(0.44, 0.5)
    ('reproduced', 'not reproduced', 'not reproduced')
    """
    if not math.isfinite(measured):
        return "not reproduced"
    return "reproduced" if abs(measured - claimed) <= tolerance * abs(claimed) else "not reproduced"


def factor_verdict(measured: float, claimed: float, tolerance: float = FACTOR_TOLERANCE) -> str:
    """Verdict of a measured improvement factor against a claimed one (band ``claimed / tolerance`` to ``* tolerance``).

    Examples
    --------
    >>> factor_verdict(85.8, 100.0), factor_verdict(156.0, 100.0), factor_verdict(12.9, 100.0)
    ('reproduced', 'exceeded', 'not reproduced')
    """
    if not math.isfinite(measured) or measured < claimed / tolerance:
        return "not reproduced"
    return "exceeded" if measured > claimed * tolerance else "reproduced"


def trend_verdict(shares) -> str:
    """Verdict of a convergence trend from the remaining shares of the initial distance to the best fit.

    Examples
    --------
    >>> trend_verdict([0.07, 0.5]), trend_verdict([0.07, 0.51]), trend_verdict([])
    ('reproduced', 'not reproduced', 'not reproduced')
    """
    shares = list(shares)
    return "reproduced" if shares and all(share <= TREND_SHARE for share in shares) else "not reproduced"


def _value_band(claimed: float, unit: str) -> str:
    low, high = claimed * (1 - VALUE_TOLERANCE), claimed * (1 + VALUE_TOLERANCE)
    return f"{low:.4g} to {high:.4g} {unit} (±{VALUE_TOLERANCE:.0%})"


def _factor_band(claimed: float) -> str:
    return f"x{claimed / FACTOR_TOLERANCE:.3g} to x{claimed * FACTOR_TOLERANCE:.3g}"


def _off(measured: float, claimed: float) -> str:
    """``"+12.7 % off"``: the relative deviation from the claimed value."""
    return f"{(measured - claimed) / claimed:+.1%} off the thesis"


# ------------------------------------------------------------------------------------------
# runs and their explanations


def _completed(runs, name):
    run = runs.get(name)
    return run if run is not None and run.metrics.get("status") == "completed" else None


def _failure(runs, name) -> str:
    run = runs.get(name)
    if run is None:
        return f"the scenario has no run {name!r}"
    return f"run {name!r} failed: {run.metrics.get('error', 'unknown reason')}"


def _ratio(a, b) -> float:
    return a / b if b > 0 else math.inf


def _spec(scenario, name):
    return next((spec for spec in getattr(scenario, "controllers", ()) if spec.name == name), None)


def _augmented(scenario, run_name, run) -> bool:
    """Whether the run's controller model has the gravity column ``theta_g f_A(x)``."""
    spec = _spec(scenario, run_name)
    if spec is not None:
        return spec.model == "sam-simple-augmented"
    return run is not None and run.metrics.get("model") == "sam-simple-augmented"


def _window(scenario) -> float:
    return float(scenario.analysis.payload_window)


def _final(scenario, run) -> dict | None:
    """The run's final estimates (mean over the last window), or ``None`` without a result."""
    result = getattr(run, "result", None)
    if result is None or getattr(result, "estimates", None) is None:
        return None
    return final_estimates(result, _window(scenario))


def _workspace_note(run, who: str = "The plant") -> str:
    """Where the run left its declared workspace (``""`` if it stayed inside)."""
    workspace = run.metrics.get("workspace") if run is not None else None
    if not workspace or not workspace.get("left"):
        return ""
    return (f" {who} left the declared workspace (x in [{workspace['lower'][-1]:g}, {workspace['upper'][-1]:g}] m) "
            f"at t = {workspace['first_exit_time_s']:.4g} s and spent {workspace['time_outside_s']:.3g} s outside it.")


def run_note(scenario, run_name: str, run) -> str:
    """Why the run's controller model differs from the plant: its own model, on this plant.

    Parameters
    ----------
    scenario : robotadapt.config.Scenario
    run_name : str
    run : RunRecord or None

    Examples
    --------
    >>> import robotadapt as ra
    >>> scenario = ra.config.load("thesis-case3")
    >>> "no gravity term" in run_note(scenario, "adaptive", None)
    True
    >>> "no gravity term" in run_note(scenario, "adaptive_augmented", None)
    False
    """
    if scenario.plant.gravity == "balanced":
        return ("Balanced plant (G = 0): there is no gravity to model; the remaining mismatch is the simple model's "
                "inertia and Coriolis terms.")
    if not _augmented(scenario, run_name, run):
        return ("As-derived plant: this run's simple model has no gravity term, so the constrained arm's horizontal "
                "gravity force (several hundred N: +518 N at x = 0.5 m, -239 N at x = 2.0 m) acts on the x row as an "
                "unmodelled disturbance.")
    plant_theta = plant_gravity_parameter(scenario.plant)
    text = (f"As-derived plant: this run's augmented model carries the x row's gravity force exactly in form, "
            f"theta_g f_A(x), with the plant's theta_g = {plant_theta:.4g} kg m; the remaining mismatch is the "
            f"simple model's inertia and Coriolis terms")
    final = _final(scenario, run) if run is not None else None
    spec = _spec(scenario, run_name)
    if spec is not None and spec.adaptation is None:
        nominal = _nominal_gravity(run)
        return text + ("" if nominal is None else f" and theta_g's nominal value {nominal:.4g} kg m "
                                                   f"({_off_plant(nominal, plant_theta)}), held fixed") + "."
    if final is not None and GRAVITY_PARAMETER_NAME in final:
        return text + (f"; theta_g adapts, its final estimate (mean over the last {_window(scenario):g} s) is "
                       f"{final[GRAVITY_PARAMETER_NAME]:.4g} kg m.")
    return text + "; theta_g adapts."


def _nominal_gravity(run) -> float | None:
    controller = getattr(run, "controller", None)
    model = getattr(controller, "model", None)
    if model is None or GRAVITY_PARAMETER_NAME not in model.parameter_names:
        return None
    return float(model.parameters[list(model.parameter_names).index(GRAVITY_PARAMETER_NAME)])


def _off_plant(value: float, plant: float) -> str:
    """``"-20 % off the plant's"`` (the plant's value 0: ``"the plant's is 0"``)."""
    if plant == 0:
        return "the plant's is 0"
    return f"{(value - plant) / plant:+.0%} off the plant's"


# ------------------------------------------------------------------------------------------
# the tuner's search records


def shipped_search(scenario_name: str, run_name: str) -> dict | None:
    """The tuner's shipped search record of a run (:func:`robotadapt.tune._record.shipped_search`), or ``None``.

    A record that exists but cannot be read comes back as ``{"error": message}``, which the
    claims quote (a damaged file must not stop the run, nor pass unnoticed).
    """
    from ..tune._record import shipped_search as read

    try:
        return read(scenario_name, run_name)
    except ValueError as error:
        return {"error": str(error)}


def _settings_text(overrides) -> str:
    def show(value):
        if isinstance(value, (list, tuple)):
            return "[" + ", ".join(show(v) for v in value) + "]"
        return f"{value:.4g}" if isinstance(value, float) else str(value)

    return "; ".join(f"{key} = {show(value)}" for key, value in dict(overrides or {}).items())


def _record_link(record) -> str:
    """The record's file: relative to the folder holding the package when it is shipped, else as read."""
    path = record.get("path")
    if not path:
        return ""
    try:
        return Path(path).resolve().relative_to(_PACKAGE_PARENT).as_posix()
    except ValueError:
        return str(path)


def _search_summary(record) -> str:
    """The search's command, size, constraints and binding constraint, in one sentence."""
    constraints = ", ".join(f"{key} = {value:g}" if isinstance(value, (int, float)) else f"{key} ({value})"
                            for key, value in dict(record.get("constraints") or {}).items())
    text = (f"Tuner search `{record.get('command', '?')}`: {record.get('evaluated', '?')} points evaluated, "
            f"{record.get('feasible', '?')} feasible")
    if isinstance(record.get("wall_time_s"), (int, float)):
        text += f", {record['wall_time_s']:.0f} s"
    text += f"; constraints: {constraints or 'none'}"
    if record.get("binding_constraint"):
        text += f"; binding constraint: {record['binding_constraint']}"
    elif record.get("best_feasible"):
        text += "; no constraint binds (no point has a lower error than the best feasible one)"
    return text + "."


def _point_text(point) -> str:
    """Roughness and time at a bound of a search point, where the record has them."""
    metrics = point.get("metrics") or {}
    parts = []
    if isinstance(metrics.get("torque_roughness_ratio"), (int, float)):
        parts.append(f"torque roughness x{metrics['torque_roughness_ratio']:.2g} computed torque's")
    if isinstance(metrics.get("fraction_at_bound"), (int, float)):
        parts.append(f"{metrics['fraction_at_bound']:.1%} of the time at a bound")
    return "" if not parts else " This point: " + ", ".join(parts) + "."


def _differs(recorded, measured) -> bool:
    return isinstance(recorded, (int, float)) and abs(recorded - measured) > 1e-6 * max(abs(measured), 1e-12)


def _stale_note(record, runs, name) -> str:
    """A warning when the record's shipped point or baseline is not this scenario's run (other settings or plant)."""
    notes = []
    recorded = ((record.get("shipped") or {}).get("metrics") or {}).get("max_cartesian_error_m")
    measured = runs[name].metrics["max_cartesian_error_m"]
    if _differs(recorded, measured):
        notes.append(f"its shipped point has max Cartesian error {recorded:.4g} m where this run has {measured:.4g} m")
    baseline = (record.get("baselines_max_cartesian_error_m") or {}).get(BASELINE)
    measured = runs[BASELINE].metrics["max_cartesian_error_m"]
    if _differs(baseline, measured):
        notes.append(f"its computed-torque baseline has {baseline:.4g} m where this scenario's has {measured:.4g} m")
    if not notes:
        return ""
    return (" Warning: the search record is stale: " + "; ".join(notes) + ". It was made with other settings; re-run "
            "its command.")


# ------------------------------------------------------------------------------------------
# factor claims


def _errors_text(runs, error, joint_errors=None) -> tuple[float, str]:
    """The factor against computed torque and the measured text quoting both baselines."""
    base = _completed(runs, BASELINE)
    factor = _ratio(base.metrics["max_cartesian_error_m"], error)
    text = f"x{factor:.3g} vs computed torque ({base.metrics['max_cartesian_error_m']:.3g} m / {error:.3g} m)"
    gravity = _completed(runs, GRAVITY_BASELINE)
    if gravity is not None and gravity.metrics["max_cartesian_error_m"] == base.metrics["max_cartesian_error_m"]:
        text += "; computed torque with the nominal gravity term has exactly the same error"
    elif gravity is not None:
        text += (f"; x{_ratio(gravity.metrics['max_cartesian_error_m'], error):.3g} vs computed torque with the "
                 f"nominal gravity term ({gravity.metrics['max_cartesian_error_m']:.3g} m)")
    if joint_errors:
        text += "; per joint " + ", ".join(f"{name} x{_ratio(value, joint_errors[name]):.3g}"
                                           for name, value in base.metrics["max_abs_error"].items()
                                           if name in joint_errors)
    return factor, text


def _reach_text(scenario, runs, record, claimed) -> str:
    """Whether the search reached the claimed factor: within its constraints, and with an honest payload estimate.

    "Not reached" is said of the search (its points), never of the law.
    """
    base = _completed(runs, BASELINE).metrics["max_cartesian_error_m"]
    true = true_payload_change(scenario)

    def factor(point):
        return _ratio(base, point["metrics"]["max_cartesian_error_m"])

    def payload(point):
        value = point["metrics"].get("payload_change_estimate_kg")
        if value is None or true is None:
            return "", None
        off = (value - true) / true
        return f" (payload-change estimate {value:.4g} kg, {off:+.1%} off the true {true:.4g} kg)", off

    best, lowest = record.get("best_feasible") or None, record.get("lowest_error_any") or None
    if best is None:
        text = "No point of this search is feasible."
    else:
        words, off = payload(best)
        text = f"The best feasible point reaches x{factor(best):.3g}{words}."
        if factor(best) >= claimed and (off is None or abs(off) <= VALUE_TOLERANCE):
            return text + f" So x{claimed:g} is reachable within the search's constraints" + (
                "" if off is None else f" with an honest payload estimate (within {VALUE_TOLERANCE:.0%})") + "."
    if lowest is not None and lowest.get("violated") and lowest is not best:
        words, _ = payload(lowest)
        text += (f" The lowest error at any point is x{factor(lowest):.3g}{words}, which violates "
                 f"{', '.join(lowest['violated'])}.")
        if factor(lowest) >= claimed:
            return text + (f" So in this search x{claimed:g} comes only by giving up {', '.join(lowest['violated'])}"
                           f"; with every constraint met it was not reached in {record.get('evaluated', '?')} points "
                           f"(a result of this search, not a bound on the law).")
    return text + (f" No evaluated point reached x{claimed:g} ({record.get('evaluated', '?')} points; a result of "
                   f"this search, not a bound on the law).")


def _is_shipped(best, run) -> bool:
    """Whether the search's best feasible point is the shipped run (the same max Cartesian error)."""
    return best is not None and not _differs(best["metrics"].get("max_cartesian_error_m"),
                                             run.metrics["max_cartesian_error_m"])


def _factor_claims(scenario, runs, name, claimed, source, statement, search: Search) -> list[dict]:
    """The claim judged with the shipped settings and, where a search record exists, at its best feasible point
    (one row when the shipped settings are that point)."""
    thesis_value, band = f"x{claimed:g}", _factor_band(claimed)
    run = runs.get(name)
    note = run_note(scenario, name, run)
    for needed in (BASELINE, name):
        if _completed(runs, needed) is None:
            return [_claim(source, statement, thesis_value, "n/a", "not reproduced", _failure(runs, needed),
                           run=name, tolerance=band)]
    factor, measured = _errors_text(runs, run.metrics["max_cartesian_error_m"], run.metrics.get("max_abs_error"))
    record = search(scenario.name, name)
    shipped_note = note + _workspace_note(run) + _workspace_note(
        runs.get(BASELINE), "In the computed-torque baseline (the denominator) the plant")
    if record is None or "error" in record:
        missing = (f"No tuner search record exists for {scenario.name} / {name}" if record is None else
                   f"The tuner's search record of this run could not be read ({record['error']})")
        return [_claim(source, statement, thesis_value, measured, factor_verdict(factor, claimed),
                       shipped_note + f" {missing}: this verdict rests on the shipped gains only.", run=name,
                       tolerance=band)]
    best = record.get("best_feasible") or None
    link = _record_link(record)
    summary = _search_summary(record) + " " + _reach_text(scenario, runs, record, claimed)
    if _is_shipped(best, run):
        return [_claim(source, statement, thesis_value, measured, factor_verdict(factor, claimed),
                       shipped_note + " The shipped settings are the best feasible point of the tuner's search. "
                       + summary + _point_text(best), run=name, settings=SHIPPED_IS_SEARCHED, tolerance=band,
                       link=link)]
    claims = [_claim(source, statement, thesis_value, measured, factor_verdict(factor, claimed),
                     shipped_note + _stale_note(record, runs, name), run=name, tolerance=band)]
    if best is None:
        claims.append(_claim(source, statement, thesis_value, "n/a (no feasible point)", "not reproduced",
                             summary, run=name, settings=SEARCHED, tolerance=band, link=link))
        return claims
    factor, measured = _errors_text(runs, best["metrics"]["max_cartesian_error_m"])
    claims.append(_claim(source, statement, thesis_value, measured, factor_verdict(factor, claimed),
                         f"Settings: {_settings_text(best.get('overrides'))}. " + summary
                         + _point_text(best), run=name,
                         settings=SEARCHED, tolerance=band, link=link))
    return claims


# ------------------------------------------------------------------------------------------
# the cases


def _case1(scenario, runs) -> list[dict]:
    claims = []
    table, true = simple_parameters(TABLE_4_2_ESTIMATED), simple_parameters(TABLE_4_1_TRUE)
    thesis = {"Izz1+Iyy2+m1*Lc1^2": float(table[0] + table[1]), "m2+m3": float(table[2] + table[3])}
    links = {"Izz1+Iyy2+m1*Lc1^2": float(true[0] + true[1]), "m2+m3": float(true[2] + true[3])}
    units = {"Izz1+Iyy2+m1*Lc1^2": "kg m^2", "m2+m3": "kg"}
    window = _window(scenario)
    for name in ADAPTIVE_RUNS:
        if name not in runs:
            continue
        run = _completed(runs, name)
        note = run_note(scenario, name, run)
        if run is None or "best_fit" not in run.metrics:
            claims.append(_claim("Ch. 4, case 1, Table 4.2", "final estimates", "Table 4.2", "n/a",
                                 "not reproduced", _failure(runs, name), run=name))
            continue
        fit = run.metrics["best_fit"]
        spec = _spec(scenario, name)
        final = _final(scenario, run)
        if final is not None and spec is not None:
            finals = combine(final, identifiable_combinations(spec.model, run.result.parameter_names))
            final_text = f"mean over the last {window:g} s"
        else:
            finals, final_text = fit["final_combinations"], "last sample"
        for key, value in thesis.items():
            estimate = finals[key]
            claims.append(_claim(
                "Ch. 4, case 1, Table 4.2", f"final estimate of {key}", f"{value:g} {units[key]}",
                f"{estimate:.4g} {units[key]} ({final_text}; {_off(estimate, value)}; least-squares best fit "
                f"{fit['combinations'][key]:.4g}, initial {fit['initial_combinations'][key]:.4g})",
                value_verdict(estimate, value),
                "Only the combinations Izz1+Iyy2+m1*Lc1^2 and m2+m3 are identifiable (eq 3.29 has equal columns). "
                f"Table 4.2 is close to the plant's own link values mapped into eq 3.28 ({links[key]:.4g} "
                f"{units[key]} from Table 4.1 true), not to the best fit of the simple model to the complex plant. "
                + note, run=name, tolerance=_value_band(value, units[key])))
        remaining = {}
        for key in thesis:
            start = abs(fit["initial_combinations"][key] - fit["combinations"][key])
            end = abs(finals[key] - fit["combinations"][key])
            remaining[key] = end / start if start > 0 else (0.0 if end == 0 else math.inf)
        claims.append(_claim(
            "Ch. 4, case 1, Fig. 4.3", "estimates converge to better represent the complex model",
            "estimates move towards the plant",
            "remaining share of the initial distance to the least-squares best fit: "
            + ", ".join(f"{key} {value:.2g}" for key, value in remaining.items()), trend_verdict(remaining.values()),
            "Best fit: the simple model's regressor fitted to the plant's inverse dynamics along the same run. The "
            "m2+m3 estimate follows the plant's local effective mass in x (33-69 kg of links along the path), so "
            "at the end of the run it reflects the final pose rather than the path average. " + note,
            run=name, tolerance=f"every share <= {TREND_SHARE:g}"))
    return claims


def _case2(scenario, runs, search) -> list[dict]:
    claims = []
    for name in ADAPTIVE_RUNS:
        if name in runs:
            claims += _factor_claims(scenario, runs, name, THESIS_CASE2_FACTOR, "Ch. 4, case 2, Figs. 4.5-4.6",
                                     "computed-torque error a factor of ten greater than the adaptive controller's",
                                     search)
    return claims


def _payload_claims(scenario, runs, name, search) -> list[dict]:
    source, statement = "Ch. 4, case 3, Fig. 4.16", "combined change in m2 and m3 roughly 215 kg"
    thesis_value, band = "215 kg", _value_band(THESIS_PAYLOAD_CHANGE_KG, "kg")
    run = _completed(runs, name)
    if run is None or "payload_change_estimate_kg" not in run.metrics:
        return [_claim(source, statement, thesis_value, "n/a", "not reproduced", _failure(runs, name), run=name,
                       tolerance=band)]
    change = run.metrics["payload_change_estimate_kg"]
    pose = run.metrics.get("link_mass_pose_change_kg")
    pose_note = "" if pose is None else (
        f" Between the two averaging windows the hand moves from x = {pose['x_before_m']:.3g} m to "
        f"{pose['x_after_m']:.3g} m, which alone changes the plant's effective link mass in x by "
        f"{pose['change_kg']:+.3g} kg; the simple model's m2+m3 cannot tell that from payload.")
    window = _window(scenario)
    what = (f"change of the m2+m3 estimate between the means over {window:g} s before the step and the last "
            f"{window:g} s")
    claims = [_claim(
        source, statement, thesis_value,
        f"{change:.4g} kg ({_off(change, THESIS_PAYLOAD_CHANGE_KG)}; {what}"
        + ("" if pose is None else f"; {change - pose['change_kg']:.4g} kg less the pose effect") + ")",
        value_verdict(change, THESIS_PAYLOAD_CHANGE_KG),
        "The payload enters both rows of the constrained plant exactly as m3 does in the simple model, so the "
        "change is identifiable, but the link masses' share of the estimate depends on the pose." + pose_note
        + " " + run_note(scenario, name, run), run=name, tolerance=band)]
    record = search(scenario.name, name)
    best = None if record is None or "error" in record else (record.get("best_feasible") or None)
    payload = None if best is None else best["metrics"].get("payload_change_estimate_kg")
    if _is_shipped(best, run):
        claims[0].update(settings=SHIPPED_IS_SEARCHED, link=_record_link(record),
                         explanation=claims[0]["explanation"] + " The shipped settings are the best feasible point "
                         "of the tuner's search. " + _search_summary(record))
    elif payload is not None:
        claims.append(_claim(
            source, statement, thesis_value, f"{payload:.4g} kg ({_off(payload, THESIS_PAYLOAD_CHANGE_KG)}; {what})",
            value_verdict(payload, THESIS_PAYLOAD_CHANGE_KG),
            f"Settings: {_settings_text(best.get('overrides'))}. " + _search_summary(record), run=name,
            settings=SEARCHED, tolerance=band, link=_record_link(record)))
    return claims


def _push_note(scenario) -> str:
    """Why a case-3 scenario whose pushes are not the thesis pattern swings the hand less far."""
    pushes = getattr(scenario.reference, "pushes", None)
    if pushes is None or tuple((p.start, p.duration, tuple(p.force)) for p in pushes) == THESIS_PUSHES:
        return ""
    return (" This scenario's push profile is not the thesis pattern: its pull-back ends where the payload was "
            "picked up, so that the raw payload-change estimate is honest (docs/scenarios.md, \"Case 3's push "
            "profile\"); the thesis pattern pulls back deeper, towards the column, where computed torque's largest "
            "errors arise (robotadapt run thesis-case3 --set reference.pushes=thesis).")


def _case3(scenario, runs, search) -> list[dict]:
    claims = []
    source, statement = "Ch. 4, case 3, Fig. 4.10", "computed-torque errors as high as one-half a meter"
    band = _value_band(THESIS_CT_ERROR_M, "m")
    ct = _completed(runs, BASELINE)
    if ct is None:
        claims.append(_claim(source, statement, "0.5 m", "n/a", "not reproduced", _failure(runs, BASELINE),
                             run=BASELINE, tolerance=band))
    else:
        error = ct.metrics["max_cartesian_error_m"]
        claims.append(_claim(source, statement, "0.5 m",
                             f"{error:.3g} m (max Cartesian error; {_off(error, THESIS_CT_ERROR_M)})",
                             value_verdict(error, THESIS_CT_ERROR_M),
                             run_note(scenario, BASELINE, ct) + " Gains: zeta = 0.707, ts = 1 s (kp = 36.28, "
                             "kv = 8.517)." + _workspace_note(ct) + _push_note(scenario), run=BASELINE,
                             tolerance=band))
    for name in ADAPTIVE_RUNS:
        if name not in runs:
            continue
        claims += _factor_claims(scenario, runs, name, THESIS_CASE3_FACTOR, "Ch. 4, case 3, Figs. 4.11, 4.14",
                                 "adaptive joint error roughly 100 times better than computed torque", search)
        claims += _payload_claims(scenario, runs, name, search)
    return claims


def scenario_claims(scenario, runs, search: Search | None = None) -> list[dict]:
    """The thesis's claims for ``scenario.thesis_case`` (none for other scenarios) with verdicts, per run.

    Parameters
    ----------
    scenario : robotadapt.config.Scenario
    runs : dict of str to RunRecord
        Run names ``computed_torque``, ``computed_torque_augmented``, ``adaptive``,
        ``adaptive_augmented`` are looked up; missing or failed runs give ``not reproduced``
        with the reason.
    search : callable, optional
        ``search(scenario name, run name)``: the tuner's search record of a run or ``None``
        (default: :func:`shipped_search`, the records shipped with robotadapt). Each factor
        and payload claim of a run with a record is judged a second time at the record's best
        feasible point.

    Returns
    -------
    list of dict
        ``source, statement, thesis_value, measured_value, verdict, explanation, run,
        settings, tolerance, link`` per claim.

    Examples
    --------
    >>> from types import SimpleNamespace
    >>> claims = scenario_claims(SimpleNamespace(thesis_case=3, plant=SimpleNamespace(gravity="balanced")), {})
    >>> claims[0]["verdict"], claims[0]["run"], claims[0]["explanation"]
    ('not reproduced', 'computed_torque', "the scenario has no run 'computed_torque'")
    """
    search = shipped_search if search is None else search
    case = scenario.thesis_case
    if case == 1:
        return _case1(scenario, runs)
    if case == 2:
        return _case2(scenario, runs, search)
    if case == 3:
        return _case3(scenario, runs, search)
    return []
