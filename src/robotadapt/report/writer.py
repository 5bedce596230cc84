"""``write_report``: figures, ``report.html`` and ``report.md`` from the scenarios' outputs."""

from __future__ import annotations

import dataclasses
import json
import re
import types
from pathlib import Path

import equinox as eqx
import numpy as np

from .._io import write_text_atomic
from ..config import AnalysisSpec
from ..config._fields import default_of
from ..errors import ConfigError
from ..model.base import AbstractModel
from ..registry import FIGURE_MAPS
from ..sim.metrics import cartesian_error
from ..sim.result import STATUS_MESSAGES, STATUS_OK
from ..study.records import RunRecord, ScenarioOutput
from . import figures as fig
from .data import (
    ENVELOPE_WIDTH_S,
    check_model_comparison,
    coordinate_unit,
    error_envelope,
    final_estimates,
    final_window,
    run_cartesian_paths,
    run_dynamic_terms,
    sample_indices,
)
from .document import Cell, FigureBlock, Heading, Links, Paragraph, Preformatted, Table, render_html, render_markdown
from .sections import section_blocks

TITLE = "robotadapt report"
VERDICTS = ("reproduced", "exceeded", "not reproduced")
"""The verdicts a :class:`~robotadapt.study.records.Claim` may carry."""
VERDICT_MEANINGS = (
    "reproduced: the measured value lies within the claim's tolerance (the Tolerance column) of the publication's "
    "number;",
    "exceeded: a measured improvement factor lies above its tolerance band (better than published);",
    "not reproduced: it lies below the band (a value: outside it, either way), or the run failed or is missing; "
    "merely better than the baseline is not reproduced.",
)
"""The verdict rules the report states above the claims table."""
SEARCH_RECORDS = "searches"
"""Folder of the report into which the search records that claims link to are copied."""

DYNAMIC_TERMS_MAX_DOF = 3
"""Arms with more coordinates get a commanded-force figure per run instead of the controller-model-against-plant
terms figure (``n`` diagonal entries, ``V`` and ``G`` panels, and a mass matrix per sample that takes minutes to
compile for a 6-joint arm on a small machine)."""

FIGURE_KINDS = ("model_comparison", "reference", "cartesian", "errors", "parameters", "dynamic_terms")
"""The kinds of figure the report draws; a figure map numbers them (``number(kind, case, adaptive)``)."""
_CHAIN_PARAMETER_UNITS = ((r"m_", "kg"), (r"m[xyz]_", "kg m"), (r"I[xyz]{2}_", "kg m²"))


class _NoFigureMap:
    """The figure map of a scenario whose plant belongs to no published study: no numbers, no captions."""

    captions: dict = {}
    parameter_units: dict = {}

    @staticmethod
    def number(kind, case, adaptive=None, model=None):
        if kind not in FIGURE_KINDS:
            raise ConfigError(f"unknown figure kind {kind!r}; expected one of {FIGURE_KINDS}")
        return None

    @staticmethod
    def case(output):
        return None


def figure_map(output: ScenarioOutput):
    """The figure map that numbers and captions a scenario's figures.

    ``output.extras["figure_map"]`` names an entry of :data:`robotadapt.registry.FIGURE_MAPS`
    (the runner sets it from the plant's model); without one, no figure gets a number. A
    figure map has ``number(kind, case, adaptive, model=None)`` (a figure's number in the
    publication, or ``None``; ``model`` is the run's controller model, ``metrics["model"]``,
    so runs the publication did not have get none), ``case(output)`` (the publication's case
    the scenario reproduces, or ``None``), ``captions`` (``{number: caption}``),
    ``parameter_units`` (``{parameter: unit}``) and optionally
    ``reference_values(output, run)`` (``{parameter: {label: value}}`` drawn on the estimate
    figures, labels of :data:`robotadapt.report.figures.REFERENCE_STYLES`).

    Examples
    --------
    >>> from robotadapt.study import ScenarioOutput
    >>> figure_map(ScenarioOutput("s", "", {}, None, {})).number("errors", None)
    >>> figure_map(ScenarioOutput("s", "", {}, None, {}, extras={"figure_map": "olson-2003"})).number("errors", 3, True)
    '4.14'
    """
    name = output.extras.get("figure_map")
    return _NoFigureMap if name is None else FIGURE_MAPS.load(name)


def parameter_unit(name: str, overrides=None) -> str:
    """Unit of a model parameter for axis labels and tables ('' when unknown).

    ``overrides`` (a figure map's ``parameter_units`` and ``ScenarioOutput.extras["parameter_units"]``)
    come first, then a chain's standard inertial parameters (``m_<link>`` kg, ``mx_<link>``
    kg m, ``Ixx_<link>`` kg m²).

    Examples
    --------
    >>> parameter_unit("m_link2"), parameter_unit("mx_2"), parameter_unit("theta_g", {"theta_g": "kg m"})
    ('kg', 'kg m', 'kg m')
    """
    if overrides and name in overrides:
        return str(overrides[name])
    for pattern, unit in _CHAIN_PARAMETER_UNITS:
        if re.fullmatch(pattern + r".+", name):
            return unit
    return ""


def _parameter_units(output: ScenarioOutput) -> dict:
    return {**figure_map(output).parameter_units, **output.extras.get("parameter_units", {})}


# --------------------------------------------------------------------------------------
# Validation
# --------------------------------------------------------------------------------------


def _check_outputs(outputs) -> list:
    if isinstance(outputs, ScenarioOutput):
        raise ConfigError("write_report takes a list of ScenarioOutput; wrap a single one in a list")
    outputs = list(outputs)
    if not outputs:
        raise ConfigError("write_report needs at least one ScenarioOutput, got none")
    names = set()
    for output in outputs:
        if not isinstance(output, ScenarioOutput):
            raise ConfigError(f"write_report takes ScenarioOutput records, got {type(output).__name__}")
        if output.name in names:
            raise ConfigError(f"scenario name {output.name!r} appears twice; scenario names must be unique")
        names.add(output.name)
        for key, run in output.runs.items():
            if not isinstance(run, RunRecord):
                raise ConfigError(f"scenario {output.name!r}: run {key!r} is a {type(run).__name__}, not a RunRecord")
            if np.ndim(run.result.t) != 1:
                raise ConfigError(f"scenario {output.name!r}: run {key!r} holds a batch of results "
                                  f"(t has shape {np.shape(run.result.t)}); report one run per RunRecord")
        for event in output.events:
            if len(event) != 2 or not isinstance(event[1], str):
                raise ConfigError(f"scenario {output.name!r}: events must be (time in s, description) pairs, "
                                  f"got {event!r}")
        for claim in output.claims:
            if claim.verdict not in VERDICTS:
                raise ConfigError(f"scenario {output.name!r}: claim {claim.statement!r} has verdict "
                                  f"{claim.verdict!r}; use one of {VERDICTS}")
        if "model_comparison" in output.extras:
            check_model_comparison(output.extras["model_comparison"], output.name)
    return outputs


# --------------------------------------------------------------------------------------
# Descriptions of models, controllers and schedules
# --------------------------------------------------------------------------------------


def _format_values(value) -> str:
    array = np.asarray(value)
    if array.ndim == 0:
        return _short_number(array)
    return "[" + ", ".join(_short_number(v) for v in array.ravel()) + "]"


def _short_number(value) -> str:
    """A scalar for descriptions: bools and strings as they are, numbers with 4 significant digits."""
    item = np.asarray(value).item()
    if isinstance(item, (bool, str)):
        return str(item)
    return f"{item:.4g}"


def describe_model(model: AbstractModel, list_parameters: int = 12) -> str:
    """``"LinearParameterModel in (q1 revolute, q2 prismatic); Izz1+Iyy2 = 80, ..."`` (parameters listed up to ``list_parameters``)."""
    coordinates = ", ".join(f"{name} {kind}" for name, kind in zip(model.coordinate_names, model.coordinate_kinds))
    text = f"{type(model).__name__} in ({coordinates})"
    names, values = model.parameter_names, np.asarray(model.parameters)
    if len(names) <= list_parameters:
        return text + "; " + ", ".join(f"{n} = {_short_number(v)}" for n, v in zip(names, values))
    return text + f"; {len(names)} parameters"


def describe_controller(controller) -> list[str]:
    """``"name = value"`` for each gain and setting of a controller (its model excluded), nested modules flattened.

    Examples
    --------
    >>> import robotadapt as ra
    >>> law = ra.AdaptationLaw([1.0, 2.0])
    >>> describe_controller(law)[0]
    'gamma = [1, 2]'
    """
    lines = []

    def visit(module, prefix):
        for item in dataclasses.fields(module):
            value = getattr(module, item.name)
            name = prefix + item.name
            if isinstance(value, AbstractModel) or callable(value) and not isinstance(value, eqx.Module):
                continue
            if isinstance(value, eqx.Module):
                visit(value, name + ".")
            elif value is not None:
                lines.append(f"{name} = {_format_values(value)}")

    visit(controller, "")
    return lines


def describe_schedule(schedule, names) -> list[str]:
    """The parameter changes of a schedule, e.g. ``["t = 2 s: m_payload 10 -> 225"]`` (empty when constant)."""
    times = np.asarray(schedule.times)
    values = np.asarray(schedule.values)
    changes = []
    for index, time in enumerate(times):
        before, after = values[index], values[index + 1]
        moved = [f"{names[k]} {_short_number(before[k])} → {_short_number(after[k])}"
                 for k in np.nonzero(before != after)[0]]
        changes.append(f"t = {time:g} s: " + (", ".join(moved) if moved else "no change"))
    return changes


def _status(result) -> str:
    code = int(np.asarray(result.status))
    if code == STATUS_OK:
        return STATUS_MESSAGES[code]
    return f"stopped at t = {float(np.asarray(result.failure_time)):.6g} s: {STATUS_MESSAGES[code]}"


def _json_ready(value):
    if isinstance(value, dict):
        return {str(k): _json_ready(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_json_ready(v) for v in value]
    if isinstance(value, (str, bool, int, float)) or value is None:
        return value
    if isinstance(value, (np.ndarray, np.generic)) or hasattr(value, "__array__"):
        array = np.asarray(value)
        if array.ndim == 0:
            return array.item()
        if array.size <= 24:
            return array.tolist()
        return f"array of shape {array.shape}"
    return str(value)


def _slug(text: str) -> str:
    return re.sub(r"[^A-Za-z0-9._-]+", "-", str(text)).strip("-") or "x"


# --------------------------------------------------------------------------------------
# Tables
# --------------------------------------------------------------------------------------


def _named(values, names) -> dict:
    """``final_parameters`` as a ``{name: value}`` dict (it may be given as a sequence in the result's order)."""
    if isinstance(values, dict):
        return dict(values)
    values = np.asarray(values, dtype=float).ravel()
    if values.size != len(names):
        raise ConfigError(f"final_parameters has {values.size} values but the controller has {len(names)} "
                          f"parameters {names}; give a {{name: value}} dict")
    return dict(zip(names, values))


_UNIT_SUFFIXES = {"_m": "m", "_s": "s", "_kg": "kg", "_rad": "rad", "_n": "N"}


def _metric_header(key: str) -> str:
    """A metric's key as a column header, its unit suffix in parentheses.

    Examples
    --------
    >>> _metric_header("max_cartesian_error_after_last_event_m"), _metric_header("wall_time_s")
    ('max cartesian error after last event (m)', 'wall time (s)')
    """
    for suffix, unit in _UNIT_SUFFIXES.items():
        if key.lower().endswith(suffix):
            return key[: -len(suffix)].replace("_", " ") + f" ({unit})"
    return key.replace("_", " ")


_KNOWN_METRICS = ("controller", "max_abs_error", "rms_error", "max_cartesian_error_m", "final_parameters",
                  "payload_change_estimate_kg")


def metrics_tables(output: ScenarioOutput) -> list[Table]:
    """The scenario's tracking-metrics table and, where runs report them, its final-parameters table.

    Every number is the run's ``metrics`` entry itself (cells carry it exactly, see
    :class:`~robotadapt.report.document.Cell`); other scalar metrics get columns of their own.
    """
    runs = list(output.runs.values())
    kinds, coordinates = {}, []
    for run in runs:
        kinds.update(zip(run.result.coordinate_names, run.plant.coordinate_kinds))
        for name in run.metrics.get("max_abs_error", {}):
            if name not in coordinates:
                coordinates.append(name)
    columns = []  # (header, getter)
    for name in coordinates:
        unit = coordinate_unit(kinds[name]) if name in kinds else ""
        suffix = f" ({unit})" if unit else ""
        columns.append((f"max |e| {name}{suffix}", ("max_abs_error", name)))
        columns.append((f"RMS e {name}{suffix}", ("rms_error", name)))
    if any("max_cartesian_error_m" in run.metrics for run in runs):
        columns.append(("max Cartesian error (m)", ("max_cartesian_error_m",)))
    if any("payload_change_estimate_kg" in run.metrics for run in runs):
        columns.append(("payload change estimate (kg)", ("payload_change_estimate_kg",)))
    others = []
    for run in runs:
        for key, value in run.metrics.items():
            if key not in _KNOWN_METRICS and key not in others and np.ndim(value) == 0 and \
                    isinstance(np.asarray(value).item(), (int, float)):
                others.append(key)
    columns += [(_metric_header(key), (key,)) for key in others]

    rows = []
    for key, run in output.runs.items():
        row = [Cell(key), Cell(run.controller_kind)]
        for _, path in columns:
            value = run.metrics
            for part in path:
                value = value.get(part) if isinstance(value, dict) else None
            row.append(Cell("–") if value is None else Cell.number(value, "/".join((output.name, key) + path)))
        rows.append(row)
    tables = [Table(f"metrics-{_slug(output.name)}", f"Tracking metrics of scenario {output.name}",
                    ["Run", "Control law"] + [header for header, _ in columns], rows)]

    finals = {key: _named(run.metrics["final_parameters"], run.result.parameter_names)
              for key, run in output.runs.items() if "final_parameters" in run.metrics}
    if finals:
        names = []
        for values in finals.values():
            names += [name for name in values if name not in names]
        units = _parameter_units(output)
        window = final_window_s(output)
        header = ["Run", "Final estimate"] + [f"{n} ({parameter_unit(n, units)})" if parameter_unit(n, units) else n
                                              for n in names]
        rows = []
        for key, values in finals.items():
            means = final_estimates(output.runs[key].result, window)
            rows.append([Cell(key), Cell(f"mean over the last {window:g} s")]
                        + [Cell.number(means[n], f"{output.name}/{key}/final_estimate/{n}") if n in means
                           else Cell("–") for n in names])
            rows.append([Cell(key), Cell("last sample")]
                        + [Cell.number(values[n], f"{output.name}/{key}/final_parameters/{n}") if n in values
                           else Cell("–") for n in names])
        tables.append(Table(f"parameters-{_slug(output.name)}",
                            f"Final parameter estimates of scenario {output.name}: the final estimate is the mean over "
                            f"the run's last {window:g} s (analysis.payload_window); the last sample is metrics.json's "
                            f"final_parameters", header, rows))
    return tables


def final_window_s(output: ScenarioOutput) -> float:
    """The final-estimate window (s) of a scenario: ``analysis.payload_window``, else that field's default.

    Examples
    --------
    >>> from robotadapt.study import ScenarioOutput
    >>> final_window_s(ScenarioOutput("s", "", {"analysis": {"payload_window": 0.25}}, None, {}))
    0.25
    """
    analysis = output.config.get("analysis") if isinstance(output.config, dict) else None
    window = analysis.get("payload_window") if isinstance(analysis, dict) else None
    return float(default_of(AnalysisSpec, "payload_window") if window is None else window)


def runs_table(output: ScenarioOutput) -> Table:
    """What each run of a scenario was: control law, gains, controller model, plant, events, status."""
    rows = []
    for key, run in output.runs.items():
        rows.append([
            Cell(key), Cell(run.controller_kind),
            Cell(f"{type(run.controller).__name__}: " + "; ".join(describe_controller(run.controller))),
            Cell(describe_model(run.controller.model)),
            Cell(describe_model(run.plant)),
            Cell("; ".join(describe_schedule(run.schedule, run.plant.parameter_names)) or "none"),
            Cell(_status(run.result)),
        ])
    return Table(f"runs-{_slug(output.name)}", f"Runs of scenario {output.name}",
                 ["Run", "Control law", "Controller and gains", "Controller model (nominal)", "Plant (initial)",
                  "Plant parameter events", "Status"], rows)


def claims_table(outputs, links=None) -> Table:
    """Every claim of every scenario, one row per run and settings: the thesis's value, the tolerance, the measured
    value and the verdict.

    Rows of the same claim (source and statement) in different scenarios and runs are
    adjacent, in the order of the claims' first appearance. ``links`` maps a claim's ``link``
    to the report-relative path its Settings cell links to.
    """
    links = links or {}
    groups: dict = {}
    for output in outputs:
        for index, claim in enumerate(output.claims):
            groups.setdefault((claim.source, claim.statement), []).append((output.name, index, claim))
    rows = []
    for entries in groups.values():
        for scenario, index, claim in entries:
            rows.append([
                Cell(claim.source), Cell(claim.statement), Cell(claim.thesis_value), Cell(claim.tolerance or "–"),
                Cell(scenario), Cell(claim.run or "–"),
                Cell(claim.settings, key=f"{scenario}/claims/{index}/settings", href=links.get(claim.link)),
                Cell(claim.measured_value, key=f"{scenario}/claims/{index}/measured"),
                Cell(claim.verdict, key=f"{scenario}/claims/{index}/verdict", css_class=_slug(claim.verdict)),
                Cell(claim.explanation),
            ])
    return Table("claims-table", "Thesis claims against the measured values, per scenario, run and settings",
                 ["Source", "Claim", "Thesis", "Tolerance", "Scenario", "Run", "Settings", "Measured", "Verdict",
                  "Explanation"], rows)


def _search_records(outputs, out_dir: Path, record) -> tuple[dict, list]:
    """Copy the search records that claims link to into ``out_dir/searches``; ``({link: relative path}, written)``.

    A ``link`` is a path, absolute or relative to the folder holding the ``robotadapt``
    package; one that names no file is shown as text, unlinked.
    """
    import robotadapt

    package_root = Path(robotadapt.__file__).resolve().parent.parent
    links, written = {}, []
    for output in outputs:
        for claim in output.claims:
            if not claim.link or claim.link in links:
                continue
            source = Path(claim.link)
            source = source if source.is_absolute() else package_root / source
            if not source.is_file():
                continue
            target = out_dir / SEARCH_RECORDS / source.name
            record(target)
            write_text_atomic(target, source.read_text(encoding="utf-8"))
            links[claim.link] = (Path(SEARCH_RECORDS) / source.name).as_posix()
            written.append(target)
    return links, written


# --------------------------------------------------------------------------------------
# Figures
# --------------------------------------------------------------------------------------


class _Figures:
    """Numbers, names and saves the figures; remembers the written paths."""

    def __init__(self, out_dir: Path, record=None):
        self.out_dir = out_dir
        self.record = (lambda path: None) if record is None else record
        self.count = 0
        self.stems: set = set()
        self.written: list = []

    def save(self, figure, stem: str, caption: str, thesis: str | None, notes=()) -> FigureBlock:
        stem = _slug(stem)
        unique, copy = stem, 1
        while unique in self.stems:
            copy += 1
            unique = f"{stem}-{copy}"
        self.stems.add(unique)
        png, svg = Path("figures") / f"{unique}.png", Path("figures") / f"{unique}.svg"
        self.record(self.out_dir / png)
        self.record(self.out_dir / svg)
        fig.save_figure(figure, self.out_dir / png, self.out_dir / svg)
        self.written += [self.out_dir / png, self.out_dir / svg]
        self.count += 1
        return FigureBlock(f"figure-{self.count}", self.count, caption, png, svg, thesis, list(notes))


def _thesis_title(number: str | None) -> str:
    return f"Thesis Fig. {number}: " if number else ""


def _thesis_note(numbers, captions) -> list:
    return [f"Thesis Fig. {n}: “{captions[n]}”." for n in numbers if n]


def _coordinates(output):
    """Coordinate names and kinds of a scenario (from its first run, else its model comparison)."""
    if output.runs:
        run = next(iter(output.runs.values()))
        return tuple(run.result.coordinate_names), tuple(run.plant.coordinate_kinds)
    series = output.extras.get("model_comparison")
    if series is not None:
        return tuple(series["coordinate_names"]), tuple(series["coordinate_kinds"])
    return None


def _drawn_reference(output: ScenarioOutput):
    """``(trajectory with t, q, qd, qdd, caption)`` of the reference figure, or ``(None, "")``.

    A reference generated online from a measured force (a ``[transducer]`` scenario) has no
    trajectory of its own: each run's depends on its sensor noise, so the first completed
    run's recorded setpoints are drawn, and the caption says so.
    """
    reference = output.reference
    if reference is not None and hasattr(reference, "q"):
        return reference, ("Desired joint positions, velocities and accelerations of the reference trajectory "
                           "that every run of this scenario tracks.")
    run = next((r for r in output.runs.values() if r.metrics.get("status") == "completed"), None)
    if run is None:
        return None, ""
    result = run.result
    recorded = types.SimpleNamespace(t=result.t, q=result.q_desired, qd=result.qd_desired, qdd=result.qdd_desired)
    return recorded, (f"Desired joint positions, velocities and accelerations of run {run.name}: the reference is "
                      f"generated online from the measured handle force, so each run's depends on its sensor noise.")


def _scenario_figures(output: ScenarioOutput, colours: dict, figures: _Figures) -> list[FigureBlock]:
    numbering = figure_map(output)
    case = numbering.case(output)
    events = [(float(time), text) for time, text in output.events]
    event_times = [time for time, _ in events]
    blocks = []
    base = output.name

    overlay = _error_overlay(output, colours, figures, events)   # first: the runs side by side, at a glance
    if overlay is not None:
        blocks.append(overlay)

    series = output.extras.get("model_comparison")
    if series is not None:
        number = numbering.number("model_comparison", case)
        figure = fig.figure_terms(
            series["t"], ("simple model", series["simple"], fig.MODEL_STYLE),
            ("complex model", series["complex"], fig.PLANT_STYLE), series["coordinate_kinds"],
            title=f"{_thesis_title(number)}simple vs complex model along the desired trajectory · {base}")
        blocks.append(figures.save(
            figure, f"{base}_model-comparison",
            "Mass-matrix diagonal, Coriolis/centrifugal and gravity terms of the simple (controller) model and "
            "the complex (plant) model, both at their own parameters, evaluated along the desired trajectory.",
            number, _thesis_note([number], numbering.captions)))

    coordinates = _coordinates(output)
    reference, caption = _drawn_reference(output)
    if reference is not None and coordinates is not None:
        number = numbering.number("reference", case)
        figure = fig.figure_reference(reference, *coordinates, events=events,
                                      title=f"{_thesis_title(number)}desired trajectory · {base}")
        blocks.append(figures.save(figure, f"{base}_reference", caption, number,
                                   _thesis_note([number], numbering.captions)))

    if not output.runs:
        return blocks

    panels, numbers = [], []
    for key, run in output.runs.items():
        number = numbering.number("cartesian", case, run.controller.is_adaptive, model=run.metrics.get("model"))
        numbers.append(number)
        paths = run_cartesian_paths(run, event_times=event_times)
        panels.append((f"{_thesis_title(number)}{key}", paths, colours[key]))
    distinct = sorted({n for n in numbers if n}, key=lambda n: [int(p) for p in n.split(".")])
    figure = fig.figure_cartesian(panels, title=f"End-effector path, desired vs actual · {base}")
    blocks.append(figures.save(
        figure, f"{base}_cartesian",
        "End-effector position in the base x-y plane: desired (dashed) against actual, one panel per run; the "
        "cross marks the actual position at each event.",
        ", ".join(distinct) or None, _thesis_note(distinct, numbering.captions)))

    units = _parameter_units(output)
    window = final_window_s(output)
    for key, run in output.runs.items():
        adaptive = run.controller.is_adaptive
        model = run.metrics.get("model")
        result = run.result
        names, kinds = tuple(result.coordinate_names), tuple(run.plant.coordinate_kinds)
        index = sample_indices(result.t, event_times=event_times)
        t = np.asarray(result.t)[index]
        law = "adaptive" if adaptive else "non-adaptive"

        number = numbering.number("errors", case, adaptive, model=model)
        figure = fig.figure_errors(t, np.asarray(result.error)[index], names, kinds, colours[key], events=events,
                                   title=f"{_thesis_title(number)}joint errors, {law} · {base} / {key}")
        blocks.append(figures.save(figure, f"{base}_errors_{key}",
                                   f"Tracking error q_d - q of each coordinate over time, run {key} "
                                   f"({run.controller_kind}).", number, _thesis_note([number], numbering.captions)))

        if adaptive:
            number = numbering.number("parameters", case, adaptive, model=model)
            parameter_names = tuple(result.parameter_names)
            all_t = np.asarray(result.t, dtype=float)
            start = float(all_t[final_window(all_t, window)][0])
            finals = final_estimates(result, window)
            law = getattr(run.controller, "law", None)
            count = len(parameter_names)
            bounds = None if law is None else tuple(np.broadcast_to(np.asarray(bound, dtype=float), count)
                                                    for bound in (law.lower, law.upper))
            figure = fig.figure_parameters(
                t, np.asarray(result.estimates)[index], parameter_names,
                [parameter_unit(name, units) for name in parameter_names], colours[key], events=events,
                bounds=bounds, window=(start, float(all_t[-1])), finals=[finals[n] for n in parameter_names],
                references=_reference_values(output, run),
                title=f"{_thesis_title(number)}parameter estimates · {base} / {key}")
            blocks.append(figures.save(
                figure, f"{base}_parameters_{key}",
                f"The controller's parameter estimates over time, run {key} ({run.controller_kind}), with the "
                f"adaptation bounds, the final estimate (mean over the shaded last {window:g} s) and, where known, the "
                f"plant's value and the least-squares best fit.", number, _thesis_note([number], numbering.captions)))

        if len(names) > DYNAMIC_TERMS_MAX_DOF:
            figure = fig.figure_torques(t, np.asarray(result.tau)[index], names, kinds, colours[key], events=events,
                                        title=f"commanded forces · {base} / {key}")
            blocks.append(figures.save(figure, f"{base}_torques_{key}",
                                       f"Commanded generalized force of each coordinate over time, run {key} "
                                       f"({run.controller_kind}).", None))
            continue
        number = numbering.number("dynamic_terms", case, adaptive, model=model)
        terms = run_dynamic_terms(run)
        model_label = "controller model at its estimate" if adaptive else "controller model (fixed)"
        figure = fig.figure_terms(
            terms["t"], (model_label, terms["model"], {"color": colours[key], "linestyle": "--"}),
            ("plant", terms["plant"], fig.PLANT_STYLE), kinds, events=events,
            title=f"{_thesis_title(number)}dynamic terms, {law} · {base} / {key}")
        blocks.append(figures.save(
            figure, f"{base}_dynamic-terms_{key}",
            f"M, V and G of the controller's model at its parameter estimate against the plant's at its scheduled "
            f"parameters, both at the plant's state along run {key} ({run.controller_kind}).",
            number, _thesis_note([number], numbering.captions)))
    return blocks


def _reference_values(output, run) -> dict:
    """``{parameter: {label: value}}`` for a run's estimate figure: the figure map's plant values and the best fit.

    The least-squares best fit (``metrics["best_fit"]["combinations"]``) is drawn for the
    parameters that are a combination of their own (a column no other parameter shares).
    """
    numbering = figure_map(output)
    hook = getattr(numbering, "reference_values", None)
    values = {name: dict(labels) for name, labels in (hook(output, run) if hook else {}).items()}
    fit = run.metrics.get("best_fit")
    if isinstance(fit, dict):
        for name, value in fit.get("combinations", {}).items():
            if name in run.result.parameter_names:
                values.setdefault(name, {})["least-squares best fit"] = float(value)
    return values


def _error_overlay(output, colours, figures, events) -> FigureBlock | None:
    """All runs' error envelopes on shared log axes (Cartesian error and each coordinate); ``None`` below two runs."""
    runs = {key: run for key, run in output.runs.items() if int(np.asarray(run.result.status)) == STATUS_OK}
    if len(runs) < 2:
        return None
    event_times = [time for time, _ in events]
    first = next(iter(runs.values()))
    names, kinds = tuple(first.result.coordinate_names), tuple(first.plant.coordinate_kinds)
    cartesian = all("max_cartesian_error_m" in run.metrics for run in runs.values())
    series = []
    for key, run in runs.items():
        t = np.asarray(run.result.t, dtype=float)
        index = sample_indices(t, event_times=event_times)
        envelopes = {"coordinates": error_envelope(t, np.asarray(run.result.error))[index]}
        if cartesian:
            envelopes["cartesian"] = error_envelope(t, cartesian_error(run.result, run.plant))[index]
        series.append((key, t[index], envelopes, colours[key]))
    figure = fig.figure_error_overlay(series, names, kinds, events=events,
                                      title=f"Tracking errors of every run, log scale · {output.name}")
    return figures.save(
        figure, f"{output.name}_errors-overlay",
        f"The error of every completed run on shared log axes: the end-effector (Cartesian) error, whose maximum "
        f"enters every error ratio of the claims, then each coordinate's |q_d - q|, each drawn as its envelope "
        f"(running maximum over {ENVELOPE_WIDTH_S:g} s, so sign changes do not dive to zero). A ratio between two "
        f"runs is a vertical distance.", None)


# --------------------------------------------------------------------------------------
# The report
# --------------------------------------------------------------------------------------


def _extras_block(output):
    shown = {key: value for key, value in output.extras.items()
             if key not in ("model_comparison", "thesis_case", "parameter_units", "figure_map", "sections", "summary")}
    if not shown:
        return []
    return [Preformatted(f"Further results of scenario {output.name} (extras)",
                         json.dumps(_json_ready(shown), indent=2, ensure_ascii=False), "json")]


def write_report(outputs, out_dir, record=None) -> list[Path]:
    """Write the figures, ``report.html`` and ``report.md`` of a list of scenario outputs.

    Into ``out_dir``: ``figures/*.png`` and ``figures/*.svg`` (one pair per figure), then
    ``report.md`` (figures referenced by relative path) and last ``report.html``
    (self-contained: figures embedded as PNG data URIs, with links to the SVG and PNG files).
    Every file is written atomically, and an existing ``report.html``/``report.md`` is
    removed first, so a failure at any point leaves no report that looks complete.

    For each scenario the report gives its description, runs (control law, gains and
    adaptation gains, controller model, plant, events, status), resolved configuration
    (collapsed), metrics tables (with each adaptive run's final estimate: the mean over the
    last ``analysis.payload_window`` seconds, beside the last sample), and these figures, each
    labelled with its number in the publication the scenario reproduces where its figure map
    (:func:`figure_map`, ``docs/report.md``) has one and the publication had the run (for the
    thesis, :mod:`robotadapt.sam._figures`):

    * first, every completed run's error envelopes on shared log axes (no thesis number);

    * ``extras["model_comparison"]`` (from :func:`~robotadapt.study.comparison.model_comparison_series`):
      simple vs complex model terms (thesis Fig. 2.4);
    * the desired trajectory (Fig. 4.2); the end-effector paths (Figs. 4.1 / 4.10 / 4.13);
    * per run: joint errors (Figs. 4.5, 4.6, 4.11, 4.14), parameter estimates of adaptive
      runs (Figs. 4.3, 4.7, 4.16), controller model against plant (Figs. 4.4, 4.8, 4.9,
      4.12, 4.15).

    A table of all scenarios' claims comes first, one row per run and settings (thesis value,
    tolerance, measured value, verdict), under the verdict rules (:data:`VERDICT_MEANINGS`);
    the search records claims link to are copied into ``searches/`` and linked.

    Parameters
    ----------
    outputs : sequence of ScenarioOutput
        Unique names. Optional ``extras`` the report reads: ``"model_comparison"``,
        ``"figure_map"`` (a :data:`robotadapt.registry.FIGURE_MAPS` name), ``"thesis_case"``
        (read by the figure map) and ``"parameter_units"`` (``{parameter name: unit}`` for
        names the report does not know); other entries are listed as further results.
    out_dir : path-like
        Created if missing.
    record : callable, optional
        ``record(path)`` is called with each file's path just before it is written (the
        pipeline's :class:`~robotadapt.study.output.OutputLog`).

    Returns
    -------
    list of pathlib.Path
        Every file written: the copied search records, the figures (PNG, SVG), ``report.md``,
        ``report.html``.

    Raises
    ------
    ConfigError
        For malformed outputs (wrong types, duplicate names, batched results, unknown
        verdicts, a malformed model comparison), before anything is written.
    """
    from .. import __version__

    outputs = _check_outputs(outputs)
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    html_path, markdown_path = out_dir / "report.html", out_dir / "report.md"
    for stale in (html_path, markdown_path):
        stale.unlink(missing_ok=True)

    colours = fig.run_colours([key for output in outputs for key in output.runs])
    figures = _Figures(out_dir, record)
    contents = [("Thesis claims", "#claims")] + [(f"Scenario {o.name}", f"#scenario-{_slug(o.name)}")
                                                 for o in outputs]
    claim_count = sum(len(output.claims) for output in outputs)
    blocks = [
        Paragraph(f"Generated by robotadapt {__version__}: {len(outputs)} scenario(s), "
                  f"{sum(len(o.runs) for o in outputs)} run(s), {claim_count} thesis claim(s). Figures are embedded "
                  f"as PNG; every figure's SVG and PNG files are linked below it and stored in figures/. Figure "
                  f"captions give the number of the corresponding figure of the thesis (Olson 2003)."),
        Links(contents),
        Heading(2, "Thesis claims", "claims"),
    ]
    if claim_count:
        links, copied = _search_records(outputs, out_dir, figures.record)
        counts = {verdict: sum(claim.verdict == verdict for output in outputs for claim in output.claims)
                  for verdict in VERDICTS}
        blocks += [Paragraph(f"{claim_count} claim(s): " + ", ".join(f"{count} {verdict}" for verdict, count in
                                                                    counts.items()) + "."),
                   Paragraph("Verdicts: " + " ".join(VERDICT_MEANINGS) + " Each claim is judged per run; a claim "
                             "measured with other settings than the scenario's own (a point of a tuner's search) says "
                             "so in the Settings column, which links to the search record."),
                   claims_table(outputs, links)]
    else:
        copied = []
        blocks.append(Paragraph("No claims were checked."))

    with fig.style():
        for output in outputs:
            blocks += [Heading(2, f"Scenario {output.name}", f"scenario-{_slug(output.name)}"),
                       Paragraph(output.description or "(no description)")]
            case = figure_map(output).case(output)
            if output.runs:
                blocks.append(Paragraph(f"Thesis Chapter 4 case {case}." if case else
                                        "No thesis case: the run figures carry no thesis number."))
            if output.events:
                blocks.append(Paragraph("Events: " + "; ".join(f"t = {float(t):g} s: {text}"
                                                              for t, text in output.events) + "."))
            blocks.append(Heading(3, "What was run"))
            if output.runs:
                blocks.append(runs_table(output))
            blocks.append(Preformatted(f"Resolved configuration of scenario {output.name}",
                                       json.dumps(_json_ready(output.config), indent=2, ensure_ascii=False), "json"))
            if output.runs:
                blocks += [Heading(3, "Metrics")] + metrics_tables(output)
            scenario_figures = _scenario_figures(output, colours, figures)
            if scenario_figures:
                blocks += [Heading(3, "Figures")] + scenario_figures
            blocks += section_blocks(output, figures)
            blocks += _extras_block(output)

    for path in (markdown_path, html_path):
        figures.record(path)
    write_text_atomic(markdown_path, render_markdown(blocks, TITLE))
    write_text_atomic(html_path, render_html(blocks, out_dir, TITLE))
    return copied + figures.written + [markdown_path, html_path]
