"""The ``noise-robustness`` study: adaptive laws under force-transducer and encoder noise.

The thesis (Olson 2003, Chapter 5) leaves open how robust its adaptive law is to noise in the
force transducer whose reading generates the desired trajectory. This study answers it on the
scenario's plant and laws (the built-in ``noise-robustness``: thesis case 3 with every robust
variant of the thesis's law and the newer laws). For each ``[[controllers]]`` law:

* the operator-force reference is generated online inside the loop from the force the
  transducer measures (:func:`robotadapt.reference._transducer_kind.online_reference`), its
  white noise ``sigma_w`` at each of ``[robustness] levels``, the other components at the
  ``[robustness.transducer]`` values; level 0 is the ideal sensor without encoder noise, the
  others add the scenario's ``[noise]`` (encoder noise) if it has one;
* each level runs without a filter and with the transducer's filter, ``seeds`` seeds per
  noisy level (one at level 0, which is deterministic);
* each run lasts ``cycles`` cycles of the scenario's motion (its ``[simulation] duration``:
  thesis case 3 itself), repeated by the reference kind's ``cycled`` hook (the operator force:
  the pushes, then their time-reversed negation, alternately, so the hand retraces its path
  and the estimates see the same motion again and again).

Per run (:class:`NoiseSummary`, computed inside the compiled batch): over the first cycle the
largest Cartesian hand error, the RMS error per coordinate and the torque roughness (RMS of
the sample-to-sample change of ``tau`` per coordinate), and the payload-change estimate
(the payload combination's mean over the cycle's last ``[analysis] payload_window`` seconds less
its mean over the window before the first event, as ``metrics.json``'s
``payload_change_estimate_kg``);
over the long run the **drift**: the same combination's mean over the last ``window`` of the
last cycle that ends in the first cycle's pose (an odd cycle) less its value at the end of the
first cycle. Across seeds: median and the 5-95 % band. The payload tolerance of each law is
the largest level up to which every seed completed and the band stays within ``tolerance`` of
the true change (and, separately, of the law's own noise-free estimate).

The runs of one law that share a structure run as one vectorised batch
(:func:`robotadapt.sim.simulate_batch`): the unfiltered runs use an identity filter of the same
shape as the filtered runs' (exactly the unfiltered reading), so a law costs one compilation.
"""

from __future__ import annotations

import dataclasses
import time
from dataclasses import dataclass

import jax.numpy as jnp
import numpy as np

from .. import registry
from ..dynamics.kinematics import end_effector_position
from ..errors import ConfigError
from ..reference._transducer import SOSFilter
from ..reference._transducer_kind import force_driven_kinds, online_reference
from ..sim.batch import Run, simulate_batch, structure_key
from ..sim.events import MeasurementNoise
from ..sim.status import Status
from .build import build_controller, build_plant, build_run_options, build_schedule, true_payload_change
from .metrics import payload_weights
from .records import ScenarioOutput
from .sections import StudyFigure, StudyLine, StudyPanel, StudySection, StudyTable

BAND = (5.0, 95.0)
"""Percentiles of the Monte-Carlo band."""

FILTERS = ("none", "filtered")
"""The two sensor chains of every level: the raw readings, and the readings through the transducer's filter."""


@dataclass(frozen=True)
class NoiseSummary:
    """The numbers of one run of the study (a static, hashable summary of :func:`simulate_batch`).

    Parameters
    ----------
    first_samples : int
        Samples of the first cycle (``round(T / dt) + 1``).
    drift_samples : int
        Samples up to the end of the last odd cycle after the first (0: no drift measured).
    event : float
        Time of the first payload event (s).
    window : float
        Averaging window (s).
    weights : tuple
        ``((parameter name, weight), ...)``: the payload combination.

    Returns (called as ``summary(result, plant, schedule)``) a dict of scalars: ``completed``
    (the whole run), ``first_completed`` (its first cycle), ``max_cartesian_error_m``,
    ``rms_error_<q>``, ``torque_roughness_<q>``, ``payload_change_kg``, ``drift_kg`` (NaN where
    the part of the run they need did not complete).
    """

    first_samples: int
    drift_samples: int
    event: float
    window: float
    weights: tuple

    def __call__(self, result, plant, schedule) -> dict:
        t, first = result.t, self.first_samples
        index = jnp.arange(t.shape[0])
        in_first = index < first
        completed = result.status == Status.COMPLETED
        first_ok = completed | (result.simulated_time >= t[first - 1])

        def finite(value, ok=first_ok):
            return jnp.where(ok, value, jnp.nan)

        error = result.error[:first]
        gap = end_effector_position(plant, result.q[:first]) - end_effector_position(plant, result.q_desired[:first])
        out = {"completed": completed, "first_completed": first_ok,
               "max_cartesian_error_m": finite(jnp.max(jnp.linalg.norm(gap, axis=-1)))}
        for i, name in enumerate(result.coordinate_names):
            out[f"rms_error_{name}"] = finite(jnp.sqrt(jnp.mean(error[:, i] ** 2)))
            out[f"torque_roughness_{name}"] = finite(jnp.sqrt(jnp.mean(jnp.diff(result.tau[:first, i]) ** 2)))
        names = result.parameter_names
        combined = sum((w * result.estimates[:, names.index(name)] for name, w in self.weights), jnp.zeros_like(t))

        def mean(mask):
            return jnp.sum(jnp.where(mask, combined, 0.0)) / jnp.sum(mask)

        before = (t >= self.event - self.window) & (t < self.event)
        end = mean(in_first & (t >= t[first - 1] - self.window))
        out["payload_change_kg"] = finite(end - mean(before))
        if self.drift_samples:
            late = (index < self.drift_samples) & (t >= t[self.drift_samples - 1] - self.window)
            out["drift_kg"] = finite(mean(late) - end, completed)
        else:
            out["drift_kg"] = jnp.asarray(jnp.nan)
        return out


def _identity_like(filter_):
    """A filter with ``filter_``'s structure that passes the readings through unchanged (``None`` if it has none)."""
    if isinstance(filter_, SOSFilter):
        sections = filter_.sos.shape[0]
        return SOSFilter(np.tile([1.0, 0.0, 0.0, 1.0, 0.0, 0.0], (sections, 1)), filter_.dt)
    return None


def _check(scenario) -> None:
    kinds = [kind for kind in force_driven_kinds() if hasattr(registry.REFERENCE_KINDS.load(kind), "cycled")]
    if scenario.reference.kind not in kinds:
        raise ConfigError(f"scenario {scenario.name!r}: the noise-robustness study generates its reference from "
                          f"the measured operator force and repeats its motion; give a force-driven [reference] "
                          f"kind with a `cycled` hook ({', '.join(kinds)}; got {scenario.reference.kind!r})")
    if scenario.plant.robot is not None or not scenario.events or scenario.events[0].kind != "payload":
        raise ConfigError(f"scenario {scenario.name!r}: the noise-robustness study measures the payload estimate "
                          f"of a registered plant model: give [plant] model and a [[events]] kind = \"payload\"")
    fixed = [spec.name for spec in scenario.controllers if spec.adaptation is None]
    if not scenario.controllers or fixed:
        raise ConfigError(f"scenario {scenario.name!r}: the noise-robustness study compares adaptive laws; "
                          f"give [[controllers]] with [controllers.adaptation] (not adaptive: {fixed})")


def _runs(scenario, options, plant, controller, schedule, run_options, long_reference, long_simulation):
    """Every run of one law and its label ``(chain, level, seed)``."""
    from ..reference._transducer import ForceTransducer

    filtered = options.transducer.filter.build(long_simulation.dt)
    chains = (("none", _identity_like(filtered)),) + ((("filtered", filtered),) if filtered is not None else ())
    noise = scenario.noise
    encoder = quiet = None
    if noise is not None:
        values = [np.asarray(v, dtype=float) for v in (noise.q_std, noise.qd_std, noise.q_quantum)]
        encoder, quiet = MeasurementNoise(*values), MeasurementNoise(*(0.0 * v for v in values))
    first_seed = 0 if noise is None else noise.seed
    runs, labels = [], []
    for chain, filter_ in chains:
        for level in options.levels:
            ideal = level == 0.0
            sensor = ForceTransducer.ideal() if ideal else options.transducer.with_white_std(level).transducer()
            reference = online_reference(long_reference, long_simulation, sensor, filter_)
            for seed in range(1 if ideal else options.seeds):
                runs.append(Run(plant, controller, schedule=schedule, noise=quiet if ideal else encoder,
                                torque_limit=run_options["torque_limit"],
                                divergence_bound=run_options["divergence_bound"], seed=first_seed + seed,
                                workspace=run_options["workspace"], reference=reference))
                labels.append((chain, float(level), seed))
    return runs, labels


def _long_run(scenario, options):
    """``(simulation, reference spec)`` of the long run: ``cycles`` cycles of the scenario's motion (the
    reference kind's ``cycled`` hook, e.g. :meth:`robotadapt.sam._spec.OperatorForce.cycled`)."""
    simulation, reference = scenario.simulation, scenario.reference
    duration = simulation.duration
    long_simulation = dataclasses.replace(simulation, duration=duration * options.cycles)
    cycled = registry.REFERENCE_KINDS.load(reference.kind).cycled(reference.options, duration, options.cycles)
    return long_simulation, dataclasses.replace(reference, options=cycled)


def _summary(scenario, options, spec) -> NoiseSummary:
    simulation = scenario.simulation
    samples = int(round(simulation.duration / simulation.dt))
    last_odd = options.cycles if options.cycles % 2 else options.cycles - 1
    weights = payload_weights(scenario, spec)
    return NoiseSummary(first_samples=samples + 1, drift_samples=last_odd * samples + 1 if last_odd >= 3 else 0,
                        event=float(scenario.events[0].time), window=float(scenario.analysis.payload_window),
                        weights=tuple(sorted(weights.items())))


def simulate_law(scenario, spec, options=None, plant=None):
    """Every run of one ``[[controllers]]`` law of a noise-robustness scenario: ``(labels, rows)``.

    ``labels[i] = (chain, level, seed)`` (``chain`` ``"none"`` or ``"filtered"``, ``level``
    the white-noise sigma_w in N), ``rows[i]`` the run's :class:`NoiseSummary` numbers as floats.
    """
    options = scenario.study if options is None else options
    plant = build_plant(scenario) if plant is None else plant
    schedule, run_options = build_schedule(scenario, plant), build_run_options(scenario)
    long_simulation, long_reference = _long_run(scenario, options)
    controller = build_controller(scenario, spec)
    runs, labels = _runs(scenario, options, plant, controller, schedule, run_options, long_reference, long_simulation)
    summary = _summary(scenario, options, spec)
    rows = [None] * len(runs)
    groups: dict = {}
    for index, run in enumerate(runs):
        groups.setdefault(structure_key(run, run.reference, run_options["sensor"]), []).append(index)
    for members in groups.values():
        batch = [runs[i] for i in members]
        out = simulate_batch(batch, batch[0].reference, sensor=run_options["sensor"],
                             substeps=scenario.simulation.substeps, summary=summary)
        for position, index in enumerate(members):
            rows[index] = {key: float(np.asarray(value)[position]) for key, value in out.items()}
    return labels, rows


def band(values) -> dict:
    """Median and the 5-95 % band of a sample (NaNs, failed runs, left out); ``count`` of finite values."""
    values = np.asarray(values, dtype=float)
    finite = values[np.isfinite(values)]
    if finite.size == 0:
        return {"median": float("nan"), "low": float("nan"), "high": float("nan"), "count": 0}
    low, median, high = np.percentile(finite, [BAND[0], 50.0, BAND[1]])
    return {"median": float(median), "low": float(low), "high": float(high), "count": int(finite.size)}


METRICS = {"max_cartesian_error_m": "max Cartesian error (m)", "payload_change_kg": "payload-change estimate (kg)",
           "drift_kg": "payload-estimate drift (kg)"}
"""The banded numbers of every (law, chain, level), besides the per-coordinate error and roughness."""


def aggregate(labels, rows, coordinates) -> dict:
    """``{chain: {level: {metric: band, "failed": n, "runs": n}}}`` of one law's runs."""
    keys = list(METRICS) + [f"{m}_{q}" for m in ("rms_error", "torque_roughness") for q in coordinates]
    table: dict = {}
    for (chain, level, _), row in zip(labels, rows):
        table.setdefault(chain, {}).setdefault(level, []).append(row)
    result = {}
    for chain, levels in table.items():
        result[chain] = {}
        for level, members in sorted(levels.items()):
            entry = {key: band([row[key] for row in members]) for key in keys}
            entry["runs"] = len(members)
            entry["failed"] = int(sum(1 for row in members if not row["completed"]))
            result[chain][level] = entry
    return result


def tolerated_level(levels: dict, reference: float, tolerance: float) -> float | None:
    """The largest level up to which every run completed and the payload band stays within
    ``tolerance`` (relative) of ``reference`` (kg); ``None`` if not even the first level does.

    Examples
    --------
    >>> def entry(low, high):
    ...     return {"payload_change_kg": {"low": low, "high": high}, "failed": 0}
    >>> tolerated_level({0.0: entry(210, 220), 1.0: entry(200, 230), 2.0: entry(150, 230)}, 215.0, 0.1)
    1.0
    """
    tolerated = None
    for level in sorted(levels):
        entry = levels[level]
        payload = entry["payload_change_kg"]
        inside = entry["failed"] == 0 and all(np.isfinite(payload[k]) and abs(payload[k] - reference)
                                              <= tolerance * abs(reference) for k in ("low", "high"))
        if not inside:
            break
        tolerated = level
    return tolerated


def _fmt(entry, scale=1.0, digits=3) -> str:
    if not np.isfinite(entry["median"]):
        return "-"
    median, low, high = (scale * entry[k] for k in ("median", "low", "high"))
    if entry["count"] == 1 or np.isclose(low, high):
        return f"{median:.{digits}g}"
    return f"{median:.{digits}g} [{low:.{digits}g}, {high:.{digits}g}]"


def _level_text(level) -> str:
    return "none" if level is None else f"{level:g} N"


def _sections(laws: dict, options, true_change: float, coordinates, cycle: float) -> list:
    """The report's sections: the table, the tolerance table and the figures."""
    names = list(laws)
    rows = []
    for name in names:
        for chain, levels in laws[name]["bands"].items():
            for level, entry in levels.items():
                rows.append((name, chain, f"{level:g}",
                             _fmt(entry["max_cartesian_error_m"], 1e3),
                             _fmt(entry["payload_change_kg"]),
                             _fmt(entry["drift_kg"], digits=2),
                             " / ".join(_fmt(entry[f"torque_roughness_{q}"], digits=2) for q in coordinates),
                             f"{entry['failed']}/{entry['runs']}"))
    table = StudyTable(
        f"Per law, sensor chain (raw readings or filtered) and transducer white noise sigma_w: median "
        f"[5 %, 95 %] over the seeds. Error: largest Cartesian hand error over the first cycle (mm); payload: "
        f"the change estimate across the event (true {true_change:g} kg); drift: the payload estimate's change "
        f"from the end of the first cycle to the end of the last odd cycle (kg); roughness: RMS sample-to-sample "
        f"change of the force per coordinate ({', '.join(coordinates)}); failed: runs that stopped.",
        ("law", "chain", "sigma_w (N)", "error (mm)", "payload (kg)", "drift (kg)", "roughness", "failed"),
        tuple(rows))
    tolerance_rows = []
    for name in names:
        for chain, levels in laws[name]["bands"].items():
            clean = levels[min(levels)]["payload_change_kg"]["median"] if 0.0 in levels else float("nan")
            tolerance_rows.append((name, chain, _level_text(laws[name]["tolerated"][chain]["truth"]),
                                   _level_text(laws[name]["tolerated"][chain]["noise_free"]),
                                   f"{clean:.4g}" if np.isfinite(clean) else "-"))
    tolerance = StudyTable(
        f"The largest tested sigma_w up to which every seed completed and the payload estimate's 5-95 % band "
        f"stays within +-{100 * options.tolerance:g} % of the true change ({true_change:g} kg), and of the law's "
        f"own noise-free estimate (levels tested: {', '.join(f'{v:g}' for v in options.levels)} N).",
        ("law", "chain", "tolerated (truth band)", "tolerated (noise-free band)", "noise-free estimate (kg)"),
        tuple(tolerance_rows))
    figures = []
    if len(options.levels) > 1:
        panels = []
        for metric, ylabel, scale in (("payload_change_kg", "payload-change estimate (kg)", 1.0),
                                      ("max_cartesian_error_m", "max Cartesian error (mm)", 1e3),
                                      ("drift_kg", "drift (kg)", 1.0)):
            for chain in FILTERS:
                lines = []
                for name in names:
                    levels = laws[name]["bands"].get(chain)
                    if levels is None:
                        continue
                    x = sorted(levels)
                    values = {k: scale * np.array([levels[v][metric][k] for v in x]) for k in ("median", "low", "high")}
                    if np.sum(np.isfinite(values["median"])) < 2:
                        continue
                    lines.append(StudyLine(np.array(x), values["median"], name, low=values["low"], high=values["high"]))
                if not lines:
                    continue
                hlines = () if metric != "payload_change_kg" else (
                    (true_change, "true change"),
                    ((1 + options.tolerance) * true_change, f"+{100 * options.tolerance:g} %"),
                    ((1 - options.tolerance) * true_change, f"-{100 * options.tolerance:g} %"))
                title = f"{ylabel.split(' (')[0]}, {'raw readings' if chain == 'none' else 'filtered'}"
                panels.append(StudyPanel(title, "transducer white noise sigma_w (N)", ylabel, tuple(lines),
                                         xscale="symlog", hlines=hlines))
        if panels:
            figures.append(StudyFigure("noise_robustness",
                                       "Median and 5-95 % band over the seeds against the transducer's white noise "
                                       "(symmetric-log axis: linear near 0, the noise-free level); a law whose runs "
                                       "stopped has no point at that level.", tuple(panels)))
    paragraphs = (
        f"Every law ran on the scenario's plant with the reference generated online from the measured operator "
        f"force: {len(options.levels)} noise levels, without and with the transducer's filter "
        f"({options.transducer.filter.kind}), {options.seeds} seeds per noisy level, {options.cycles} push cycles of "
        f"{cycle:g} s per run (the first is the scenario itself; the others alternate its time-reversed negation "
        f"and itself, so the hand retraces its path).",
    )
    return [StudySection("Noise robustness", paragraphs=paragraphs, tables=(table, tolerance),
                         figures=tuple(figures))]


def run_noise_robustness(scenario, reference, *, progress=None, step: int = 0, total: int | None = None,
                         log=None) -> ScenarioOutput:
    """The ``noise-robustness`` study kind's runner (module docstring).

    Returns
    -------
    ScenarioOutput
        No per-run records; ``extras["summary"]`` (``metrics.json``'s ``summary``): per law the
        bands of every chain and level and the tolerated levels; ``extras["sections"]``: the
        table, the tolerance table and the figures.
    """
    _check(scenario)
    options = scenario.study
    total = total or len(scenario.controllers)
    plant = build_plant(scenario)
    coordinates = tuple(plant.coordinate_names)
    true_change = true_payload_change(scenario)
    laws = {}
    for offset, spec in enumerate(scenario.controllers):
        if progress:
            progress(step + offset, total, f"{scenario.name}: {spec.name}")
        started = time.perf_counter()
        labels, rows = simulate_law(scenario, spec, options, plant)
        bands = aggregate(labels, rows, coordinates)
        tolerated = {}
        for chain, levels in bands.items():
            clean = levels.get(0.0, {}).get("payload_change_kg", {}).get("median", float("nan"))
            tolerated[chain] = {"truth": tolerated_level(levels, true_change, options.tolerance),
                                "noise_free": tolerated_level(levels, clean, options.tolerance)
                                if np.isfinite(clean) else None}
        laws[spec.name] = {"kind": spec.kind, "bands": bands, "tolerated": tolerated,
                           "wall_time_s": time.perf_counter() - started}
        if log:
            log(f"{scenario.name}: {spec.name}: {len(rows)} runs in {laws[spec.name]['wall_time_s']:.1f} s")
    if progress:
        progress(step + len(scenario.controllers), total, f"{scenario.name}: done")
    summary = {"true_payload_change_kg": true_change, "levels_N": list(options.levels), "seeds": options.seeds,
               "cycles": options.cycles, "band_percentiles": list(BAND), "tolerance": options.tolerance,
               "laws": {name: {**law, "bands": {chain: {f"{level:g}": entry for level, entry in levels.items()}
                                                for chain, levels in law["bands"].items()}}
                        for name, law in laws.items()}}
    sections = _sections(laws, options, true_change, coordinates, scenario.simulation.duration)
    return ScenarioOutput(name=scenario.name, description=scenario.description, config=scenario.to_dict(),
                          reference=reference, runs={}, events=[], claims=[],
                          extras={"summary": summary, "sections": sections, "thesis_case": None})
