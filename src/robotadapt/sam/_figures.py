"""The thesis's figure map: which report figure is which figure of Olson (2003), and the SAM's units.

The report (:mod:`robotadapt.report`) is generic: it draws the same kinds of figures for
every scenario and labels them through a *figure map* looked up by name in
:data:`robotadapt.registry.FIGURE_MAPS` (``ScenarioOutput.extras["figure_map"]``). This
module is the map of the SAM scenarios, :data:`FIGURE_MAP`:

* :func:`thesis_figure_number` -- the thesis number of a figure kind for a case and a
  (non-)adaptive run, :data:`THESIS_CAPTIONS` -- the thesis's captions;
* :func:`thesis_case` -- the Chapter 4 case a scenario's output reproduces;
* :data:`PARAMETER_UNITS` -- units of the simple model's lumped parameters ``P`` (eq 3.28)
  and of ``theta_g``.

:func:`comparison_model` builds the simple model of the model comparison (Figure 2.4),
registered in :data:`robotadapt.registry.COMPARISON_MODELS`.
"""

from __future__ import annotations

from ..errors import ConfigError
from ._gravity import GRAVITY_PARAMETER_NAME, sam_gravity_parameter
from ._models import simple_chain

THESIS_CAPTIONS = {
    "2.4": "Simple vs. Complex Mass Matrix and Coriolis Elements",
    "4.1": "Cartesian Trajectory of End Effector",
    "4.2": "Joint 1 and 2 Positions, Velocities, and Accelerations",
    "4.3": "Estimated Parameters for Adaptive Case",
    "4.4": "Dynamic Terms for Adaptive Case",
    "4.5": "Joint Error for Non-adaptive Case",
    "4.6": "Joint Error for Adaptive Case",
    "4.7": "Estimated Parameters for Adaptive Case",
    "4.8": "Dynamic Terms for Non-adaptive Case",
    "4.9": "Dynamic Terms for Adaptive Case",
    "4.10": "Trajectory for Non-adaptive Case Step Change",
    "4.11": "Joint Error for Non-adaptive Case Step Change",
    "4.12": "Dynamic Terms for Non-adaptive Case Step Change",
    "4.13": "Trajectory for Adaptive Case Step Change",
    "4.14": "Joint Error for Adaptive Case Step Change",
    "4.15": "Dynamic Terms for Adaptive Case Step Change",
    "4.16": "Parameter Convergence for Adaptive Case Step Change",
}
"""The thesis's captions of the figures the report reproduces, by figure number."""

_THESIS_FIGURES = {
    ("model_comparison", None, None): "2.4",
    **{("reference", case, None): "4.2" for case in (1, 2, 3)},
    ("cartesian", 1, None): "4.1", ("cartesian", 2, None): "4.1",
    ("cartesian", 3, False): "4.10", ("cartesian", 3, True): "4.13",
    ("parameters", 1, True): "4.3", ("parameters", 2, True): "4.7", ("parameters", 3, True): "4.16",
    ("dynamic_terms", 1, True): "4.4", ("dynamic_terms", 2, False): "4.8", ("dynamic_terms", 2, True): "4.9",
    ("dynamic_terms", 3, False): "4.12", ("dynamic_terms", 3, True): "4.15",
    ("errors", 2, False): "4.5", ("errors", 2, True): "4.6",
    ("errors", 3, False): "4.11", ("errors", 3, True): "4.14",
}
FIGURE_KINDS = ("model_comparison", "reference", "cartesian", "errors", "parameters", "dynamic_terms")
"""The report's figure kinds the map knows (``robotadapt.report.writer.FIGURE_KINDS``)."""

THESIS_MODELS = ("sam-simple",)
"""The controller models the thesis ran (eq 3.28/3.29): only runs on these get thesis figure numbers."""

PARAMETER_UNITS = {"Izz1+Iyy2": "kg m²", "m1*Lc1^2": "kg m²", "m2": "kg", "m3": "kg", GRAVITY_PARAMETER_NAME: "kg m"}
"""Units of the thesis's lumped parameters ``P`` (eq 3.28) and of the augmented model's ``theta_g``."""


def thesis_figure_number(kind: str, case: int | None, adaptive: bool | None = None,
                         model: str | None = None) -> str | None:
    """The thesis's number of a figure of ``kind`` for a thesis case and a (non-)adaptive run.

    Parameters
    ----------
    kind : {"model_comparison", "reference", "cartesian", "errors", "parameters", "dynamic_terms"}
    case : {1, 2, 3} or None
        Thesis Chapter 4 case (1: estimating parameters, 2: constant parameters, 3: payload
        step); ignored for ``"model_comparison"``.
    adaptive : bool, optional
        Whether the run's controller adapts (ignored where the figure does not depend on it).
    model : str, optional
        The run's controller model (``metrics["model"]``); a model the thesis did not run
        (not in :data:`THESIS_MODELS`, e.g. ``"sam-simple-augmented"``) gets no number.

    Returns
    -------
    str or None
        E.g. ``"4.14"``; ``None`` where the thesis has no such figure.

    Examples
    --------
    >>> thesis_figure_number("errors", 3, adaptive=True), thesis_figure_number("errors", 1, adaptive=False)
    ('4.14', None)
    >>> thesis_figure_number("errors", 3, True, model="sam-simple-augmented") is None
    True
    """
    if kind not in FIGURE_KINDS:
        raise ConfigError(f"unknown figure kind {kind!r}; expected one of {FIGURE_KINDS}")
    if kind == "model_comparison":
        return _THESIS_FIGURES[(kind, None, None)]
    if model is not None and model not in THESIS_MODELS:
        return None
    return _THESIS_FIGURES.get((kind, case, None), _THESIS_FIGURES.get((kind, case, adaptive)))


def thesis_case(output) -> int | None:
    """The thesis case a scenario reproduces: ``extras["thesis_case"]`` if given, else inferred.

    Inference: no runs, no case; an event (payload step) makes case 3; only adaptive
    runs make case 1 (estimating parameters); otherwise case 2 (constant parameters).
    ``extras["thesis_case"] = None`` marks a scenario with no thesis counterpart.

    Parameters
    ----------
    output : robotadapt.study.records.ScenarioOutput

    Examples
    --------
    >>> from types import SimpleNamespace
    >>> thesis_case(SimpleNamespace(name="s", extras={"thesis_case": 2}, runs={}, events=[]))
    2
    """
    if "thesis_case" in output.extras:
        case = output.extras["thesis_case"]
        if case not in (1, 2, 3, None):
            raise ConfigError(f"scenario {output.name!r}: extras['thesis_case'] must be 1, 2, 3 or None, got {case!r}")
        return case
    if not output.runs:
        return None
    if output.events:
        return 3
    if all(run.controller.is_adaptive for run in output.runs.values()):
        return 1
    return 2


class ThesisFigureMap:
    """The figure map of the SAM scenarios, as the report reads it (:data:`FIGURE_MAP`).

    Attributes
    ----------
    captions : dict
        :data:`THESIS_CAPTIONS`.
    parameter_units : dict
        :data:`PARAMETER_UNITS`.

    Examples
    --------
    >>> FIGURE_MAP.number("parameters", 3, True), FIGURE_MAP.captions["4.16"]
    ('4.16', 'Parameter Convergence for Adaptive Case Step Change')
    """

    captions = THESIS_CAPTIONS
    parameter_units = PARAMETER_UNITS

    @staticmethod
    def number(kind: str, case: int | None, adaptive: bool | None = None, model: str | None = None) -> str | None:
        """:func:`thesis_figure_number`."""
        return thesis_figure_number(kind, case, adaptive, model)

    @staticmethod
    def case(output) -> int | None:
        """:func:`thesis_case`."""
        return thesis_case(output)

    @staticmethod
    def reference_values(output, run) -> dict:
        """:func:`reference_values`."""
        return reference_values(output, run)


def reference_values(output, run) -> dict:
    """The plant's own values of a run's estimated parameters, where the simple model has one: ``theta_g``.

    ``theta_g = m1 Lc1 + m2 (R - Lc2)`` of the plant's parameters and geometry (thesis-notes §5;
    0 on the balanced plant), read from the scenario's resolved configuration
    (``output.config["plant"]``). The lumped inertias and masses of eq 3.28 have no single true
    value on the constrained 3R plant (its effective mass in x depends on the pose), so none is
    drawn for them; case 1's least-squares best fit stands in (drawn by the report).

    Returns
    -------
    dict
        ``{"theta_g": {"plant value": value}}`` or ``{}``.

    Examples
    --------
    >>> import robotadapt as ra
    >>> from types import SimpleNamespace
    >>> output = SimpleNamespace(config=ra.config.load("thesis-case3").to_dict())
    >>> run = SimpleNamespace(result=SimpleNamespace(parameter_names=("m2", "theta_g")))
    >>> round(reference_values(output, run)["theta_g"]["plant value"], 3)
    104.355
    """
    plant = output.config.get("plant") if isinstance(output.config, dict) else None
    if not plant or GRAVITY_PARAMETER_NAME not in run.result.parameter_names or "parameters" not in plant:
        return {}
    if plant.get("gravity") == "balanced":
        return {GRAVITY_PARAMETER_NAME: {"plant value": 0.0}}
    value = sam_gravity_parameter(dict(plant["parameters"]), plant["R"], plant["Z"], plant.get("branch", "elbow_up"))
    return {GRAVITY_PARAMETER_NAME: {"plant value": value}}


FIGURE_MAP = ThesisFigureMap()
"""The SAM scenarios' figure map (registered as ``"olson-2003"`` in :data:`robotadapt.registry.FIGURE_MAPS`)."""


def comparison_model(scenario):
    """The simple model of a model-comparison scenario at its ``[comparison]`` parameters (Figure 2.4).

    The RP chain of eq 2.9 with ``L2`` the plant's ``Z`` and the plant's gravity, so that its
    coordinates (revolute, prismatic) are the constrained plant's ``(theta1, x)``.

    Parameters
    ----------
    scenario : robotadapt.config.Scenario
        A ``model-comparison`` scenario.

    Returns
    -------
    Chain

    Examples
    --------
    >>> import robotadapt as ra
    >>> model = comparison_model(ra.config.load("model-comparison"))
    >>> model.coordinate_kinds
    ('revolute', 'prismatic')
    """
    plant = scenario.plant
    return simple_chain(dict(scenario.study.parameters), L2=plant.Z, g=plant.effective_g)
