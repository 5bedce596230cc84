"""Running a scenario: every controller simulated on its plant and reference, records and claims out.

:func:`run_scenario` builds the scenario's objects (:mod:`robotadapt.study.build`), simulates
each controller, computes each run's ``metrics.json`` entry (:mod:`robotadapt.study.metrics`,
with the least-squares best fit where ``analysis.best_fit`` asks for it and the comparison
with the scenario's computed-torque run), checks the claims of the published study the plant
belongs to, and returns a :class:`~robotadapt.study.records.ScenarioOutput`. A scenario of a
study kind (:data:`robotadapt.registry.STUDY_KINDS`) runs its kind's runner instead; the
``model-comparison`` kind's (:func:`model_comparison`) evaluates two models along the reference.

Which claims are checked and which figure map labels the report are registry entries chosen
by the plant's model (:data:`robotadapt.registry.CLAIMS`, :data:`~robotadapt.registry.FIGURE_MAPS`):
this module names no particular device. Writing files is :mod:`robotadapt.study.output` and
:mod:`robotadapt.pipeline`.
"""

from __future__ import annotations

import importlib
import time
from collections.abc import Callable

import numpy as np

from ..config import Scenario, Suite
from ..errors import ConfigError
from ..config.schema import SIMULATION_KIND, study_kind
from ..registry import CLAIMS, COMPARISON_MODELS, FIGURE_MAPS
from ..sim import simulate
from ..sim.events import ParameterSchedule
from .build import (
    build_controller,
    build_plant,
    build_reference,
    build_run_options,
    build_schedule,
    event_descriptions,
)
from .comparison import model_comparison_series
from .metrics import baseline_comparison, best_fit, combine, identifiable_combinations, run_metrics
from .records import Claim, RunRecord, ScenarioOutput

Progress = Callable[[int, int, str], None]
"""``progress(done, total, label)``: called before each step (``done`` finished of ``total``) and at the end."""
BASELINE_KIND = "computed_torque"
"""The control law of the baseline run that other runs' errors are compared with (``computed_torque_baseline``)."""


def _steps(scenario: Scenario) -> int:
    if scenario.kind == SIMULATION_KIND:
        return len(scenario.controllers)
    count = getattr(study_kind(scenario.kind), "run_count", None)
    return 1 if count is None else int(count(scenario))


def scenario_run_count(config: Scenario | Suite) -> int:
    """Number of progress steps of a scenario or suite (one per run; a study kind's ``run_count``, else 1)."""
    scenarios = config.scenarios if isinstance(config, Suite) else (config,)
    return sum(_steps(s) for s in scenarios)


def _serving(registry, plant_model: str):
    """The name of the registry entry whose ``plants`` meta lists ``plant_model`` (``None`` if none)."""
    return next((name for name in registry if plant_model in registry.entry(name).meta.get("plants", ())), None)


def scenario_claims(scenario: Scenario, runs: dict) -> list[Claim]:
    """The claims of the published study the scenario's plant belongs to, with verdicts (none for others).

    The provider is the :data:`robotadapt.registry.CLAIMS` entry that lists the plant's model.
    """
    provider = _serving(CLAIMS, scenario.plant.model)
    return [] if provider is None else [Claim(**claim) for claim in CLAIMS.load(provider)(scenario, runs)]


def _extras(scenario: Scenario) -> dict:
    """What the report needs beyond the runs: the thesis case and the figure map's registry name."""
    extras = {"thesis_case": scenario.thesis_case}
    figure_map = _serving(FIGURE_MAPS, scenario.plant.model)
    if figure_map is not None:
        extras["figure_map"] = figure_map
    return extras


def model_comparison(scenario: Scenario, reference, *, progress: Progress | None = None, step: int = 0,
                     total: int | None = None, log: Callable[[str], None] | None = None) -> ScenarioOutput:
    """The ``model-comparison`` study: the ``[comparison]`` model's ``M, V, G`` against the plant's along the reference.

    ``extras["model_comparison"]`` holds the series
    (:func:`~robotadapt.study.comparison.model_comparison_series`, thesis Figure 2.4) and
    ``extras["comparison_summary"]`` the largest magnitudes and differences of each term.
    """
    if progress:
        progress(step, total or 1, f"{scenario.name}: model comparison")
    spec = scenario.study
    if spec.model not in COMPARISON_MODELS:
        raise ConfigError(f"scenario {scenario.name!r}: no comparison model {spec.model!r}; "
                          f"known: {', '.join(COMPARISON_MODELS)}")
    model = COMPARISON_MODELS.load(spec.model)(scenario)
    plant = build_plant(scenario)
    series = model_comparison_series(model, plant, reference, points=spec.points)
    summary = {}
    for term in ("M", "V", "G"):
        a, b = np.asarray(series["simple"][term]), np.asarray(series["complex"][term])
        flat_a, flat_b = a.reshape(a.shape[0], -1), b.reshape(b.shape[0], -1)
        labels = ([f"M{i + 1}{j + 1}" for i in range(a.shape[1]) for j in range(a.shape[2])] if term == "M"
                  else [f"{term}{i + 1}" for i in range(a.shape[1])])
        for column, label in enumerate(labels):
            if term == "M" and label in ("M12", "M21"):
                continue
            summary[label] = {"max_abs_simple": float(np.max(np.abs(flat_a[:, column]))),
                              "max_abs_complex": float(np.max(np.abs(flat_b[:, column]))),
                              "max_abs_difference": float(np.max(np.abs(flat_a[:, column] - flat_b[:, column])))}
    extras = {"model_comparison": series, "comparison_summary": summary, **_extras(scenario), "thesis_case": None}
    if progress:
        progress(step + 1, total or 1, f"{scenario.name}: done")
    return ScenarioOutput(name=scenario.name, description=scenario.description, config=scenario.to_dict(),
                          reference=reference, runs={}, events=[], claims=[], extras=extras)


def _study_runner(kind: str):
    """The runner function of a study kind (its ``runner`` target, imported now)."""
    module, _, attribute = study_kind(kind).runner.partition(":")
    return getattr(importlib.import_module(module), attribute)


def _add_baselines(scenario: Scenario, runs: dict) -> None:
    """``computed_torque_baseline`` in the metrics of every adaptive run (the first computed-torque run's errors)."""
    baseline = next((spec.name for spec in scenario.controllers if spec.kind == BASELINE_KIND), None)
    if baseline is None:
        return
    for spec in scenario.controllers:
        if spec.adaptation is None:
            continue
        comparison = baseline_comparison(runs[spec.name].metrics, baseline, runs[baseline].metrics)
        if comparison is not None:
            runs[spec.name].metrics["computed_torque_baseline"] = comparison


def run_scenario(scenario: Scenario, *, progress: Progress | None = None, step: int = 0, total: int | None = None,
                 log: Callable[[str], None] | None = None) -> ScenarioOutput:
    """Simulate every controller of ``scenario`` and collect the records, metrics and claims.

    Parameters
    ----------
    scenario : Scenario
    progress : callable, optional
        ``progress(done, total, label)`` before each run and once after the last.
    step, total : int
        Offset and total of the progress count (for suites).
    log : callable, optional
        Receives one line per finished run.

    Returns
    -------
    ScenarioOutput
        ``runs`` keyed by controller name, with ``metrics`` (the run's ``metrics.json``
        entry); ``extras["best_fit"]`` (``analysis.best_fit``), ``extras["thesis_case"]`` and,
        where the plant's study has one, ``extras["figure_map"]`` (a
        :data:`~robotadapt.registry.FIGURE_MAPS` name). A study kind's runner fills what it
        documents (``extras["sections"]``, ``extras["summary"]``; the model comparison's
        ``extras["model_comparison"]``).
    """
    total = scenario_run_count(scenario) if total is None else total
    reference = build_reference(scenario)
    if scenario.kind != SIMULATION_KIND:
        return _study_runner(scenario.kind)(scenario, reference, progress=progress, step=step, total=total, log=log)
    plant = build_plant(scenario)
    schedule = build_schedule(scenario, plant)
    options = build_run_options(scenario)
    simulation = scenario.simulation
    runs, extras, fits = {}, _extras(scenario), {}
    for offset, spec in enumerate(scenario.controllers):
        if progress:
            progress(step + offset, total, f"{scenario.name}: {spec.name}")
        started = time.perf_counter()
        controller = build_controller(scenario, spec)
        result = simulate(plant, controller, reference, schedule=schedule, substeps=simulation.substeps,
                          check=False, **options)
        metrics = run_metrics(scenario, spec, plant, result, schedule)
        metrics["wall_time_s"] = time.perf_counter() - started
        if scenario.analysis.best_fit and spec.adaptation is not None and result.ok:
            combinations = identifiable_combinations(spec.model, result.parameter_names)
            fit = best_fit(controller.model, plant, schedule, result, combinations)
            fit["initial_combinations"] = combine(metrics["initial_parameters"], combinations)
            fit["final_combinations"] = combine(metrics["final_parameters"], combinations)
            fits[spec.name] = fit
            metrics["best_fit"] = fit
        runs[spec.name] = RunRecord(name=spec.name, controller_kind=spec.kind, plant=plant,
                                    schedule=schedule if schedule is not None else ParameterSchedule.constant(
                                        plant.parameters),
                                    controller=controller, result=result, metrics=metrics)
        if log:
            log(_run_line(scenario.name, spec.name, metrics))
    _add_baselines(scenario, runs)
    if fits:
        extras["best_fit"] = fits
    if progress:
        progress(step + len(scenario.controllers), total, f"{scenario.name}: done")
    return ScenarioOutput(name=scenario.name, description=scenario.description, config=scenario.to_dict(),
                          reference=reference, runs=runs, events=event_descriptions(scenario),
                          claims=scenario_claims(scenario, runs), extras=extras)


def _run_line(scenario: str, run: str, metrics: dict) -> str:
    if metrics["status"] != "completed":
        return f"{scenario}: {run}: FAILED at t = {metrics['failure_time_s']:.4g} s: {metrics['reason']}"
    text = f"{scenario}: {run}: max Cartesian error {metrics['max_cartesian_error_m']:.4g} m"
    if "payload_change_estimate_kg" in metrics:
        text += f", payload change estimate {metrics['payload_change_estimate_kg']:.4g} kg"
    return text + f" ({metrics['wall_time_s']:.1f} s)"
