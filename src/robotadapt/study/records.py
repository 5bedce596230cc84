"""Plain records that pass a scenario's runs from the runner to the report layer.

The runner (:mod:`robotadapt.study.run`) produces one :class:`ScenarioOutput` per scenario;
the report layer (:mod:`robotadapt.report`) turns a sequence of them into figures,
``report.html`` and ``report.md``. Nothing here computes physics.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any


@dataclass(frozen=True)
class RunRecord:
    """One closed-loop run of a scenario.

    Attributes
    ----------
    name : str
        Run name, e.g. ``"computed_torque"``, ``"adaptive"``, ``"adaptive_augmented"``,
        ``"computed_torque_augmented"``.
    controller_kind : str
        The control law, e.g. ``"computed_torque"``, ``"spong_ortega"``, ``"craig"``,
        ``"slotine_li"``, ``"pd"``.
    plant : AbstractModel
        The plant model at its initial parameters.
    schedule : ParameterSchedule
        The plant's parameters over time (events).
    controller : AbstractController
    result : SimulationResult
    metrics : dict
        The run's entry of ``metrics.json``: ``controller``, ``max_abs_error``, ``rms_error``,
        ``max_cartesian_error_m`` and, where they apply, ``final_parameters`` and
        ``payload_change_estimate_kg``.
    """

    name: str
    controller_kind: str
    plant: Any
    schedule: Any
    controller: Any
    result: Any
    metrics: dict


@dataclass(frozen=True)
class Claim:
    """A thesis claim set beside the figure measured in one scenario.

    Attributes
    ----------
    source : str
        Where the thesis says it, e.g. ``"Fig. 4.10"`` or ``"Ch. 4, case 3"``.
    statement : str
        The claim, e.g. ``"computed-torque error up to 0.5 m under the payload step"``.
    thesis_value : str
    measured_value : str
    verdict : str
        ``"reproduced"`` (within the claim's tolerance of the thesis's number),
        ``"exceeded"`` (an improvement factor above its tolerance band) or
        ``"not reproduced"`` (below it, outside it for a value, or the run failed).
    explanation : str
        Why it differs, where it does.
    run : str
        The run the claim judges, e.g. ``"adaptive_augmented"`` (``""``: none named).
    settings : str
        What the run was measured with: ``"shipped"`` (the scenario's own settings) or, e.g.,
        ``"tuned search: best feasible"`` (a point of the tuner's search, see ``link``).
    tolerance : str
        The band a measured value must fall in to be reproduced, e.g. ``"x80 to x125"``.
    link : str
        Where the settings of a searched point are recorded (a search record's path), or ``""``.
    """

    source: str
    statement: str
    thesis_value: str
    measured_value: str
    verdict: str
    explanation: str = ""
    run: str = ""
    settings: str = "shipped"
    tolerance: str = ""
    link: str = ""


@dataclass(frozen=True)
class ScenarioOutput:
    """Everything a scenario produced.

    Attributes
    ----------
    name : str
        Scenario name, e.g. ``"thesis-case3-balanced"``.
    description : str
        One paragraph for the report.
    config : dict
        The resolved scenario as plain data (what ``robotadapt show`` prints).
    reference : Trajectory
        The desired trajectory shared by the runs.
    runs : dict of str to RunRecord
    events : list of (float, str)
        Event times (s) and descriptions, e.g. ``(2.0, "payload 10 -> 225 kg")``.
    claims : list of Claim
    extras : dict
        Anything else a figure needs (e.g. the least-squares best fit of case 1).
    """

    name: str
    description: str
    config: dict
    reference: Any
    runs: dict
    events: list = field(default_factory=list)
    claims: list = field(default_factory=list)
    extras: dict = field(default_factory=dict)
