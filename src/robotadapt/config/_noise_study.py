"""The ``noise-robustness`` study kind: its ``[robustness]`` table (the target of its ``STUDY_KINDS`` entry).

A scenario with ``[scenario] kind = "noise-robustness"`` runs every ``[[controllers]]`` law on
its plant with the operator-force reference generated online from a noisy force transducer
(:class:`robotadapt.reference.OnlineAdmittance`), the transducer's white noise swept over
``levels``, without and with the transducer's filter, ``seeds`` Monte-Carlo seeds per noisy
level, over a long run of ``cycles`` push cycles (the runner is
:func:`robotadapt.study.noise.run_noise_robustness`; ``docs/control.md`` "Robustness to noise").
This module imports no JAX.

Examples
--------
>>> from robotadapt.config._fields import read_fields
>>> from robotadapt.config._reader import Reader
>>> reader = Reader({"levels": [0.0, 1.0], "transducer": {"filter": {"kind": "first_order"}}}, "robustness", "<doc>")
>>> values = read_fields(RobustnessFields, reader, skip=NOISE_ROBUSTNESS.custom)
>>> values.update(NOISE_ROBUSTNESS.read_custom(reader, values, None))
>>> spec = RobustnessFields(**values)
>>> spec.levels, spec.seeds, spec.transducer.filter.kind
((0.0, 1.0), 2, 'first_order')
"""

from __future__ import annotations

from dataclasses import dataclass

from ..reference._transducer_kind import FilterSpec, TransducerSpec, read_transducer
from ._fields import declared, fields_to_dict

STUDY_TRANSDUCER = TransducerSpec(filter=FilterSpec(kind="butterworth", order=2, cutoff=5.0))
"""The study's default sensor: the ATI Mini45 figures, its filtered runs behind a 2nd-order 5 Hz Butterworth."""


@dataclass(frozen=True)
class RobustnessFields:
    """``[robustness]``: the options of a ``noise-robustness`` study."""

    levels: tuple = declared((0.0, 0.5, 2.0), "numbers", "white-noise levels sigma_w of the force transducer swept "
                                                         "(0: the ideal sensor and no encoder noise)", unit="N",
                             nonnegative=True, scalar_ok=False)
    seeds: int = declared(2, "integer", "Monte-Carlo seeds per noisy level (from [noise] seed on)", minimum=1,
                          maximum=10_000)
    cycles: int = declared(3, "integer", "push cycles of each run: the scenario's pushes, then their time-reversed "
                                         "negation, alternately (the hand retraces its path); >= 3 for the drift",
                           minimum=1, maximum=1000)
    tolerance: float = declared(0.10, "number", "relative band of the payload-change estimate", positive=True)
    transducer: TransducerSpec = declared(STUDY_TRANSDUCER, "table", "[robustness.transducer]: the sensor's "
                                                                     "components besides white_std, and the filter "
                                                                     "of the filtered runs ([transducer] keys)",
                                          schema={"type": "object"}, default_text="ATI Mini45, Butterworth 2 / 5 Hz")

    def to_dict(self) -> dict:
        return {**fields_to_dict(self, skip=("transducer",)), "transducer": self.transducer.to_dict()}


@dataclass(frozen=True)
class NoiseRobustnessKind:
    """The ``noise-robustness`` study kind (its :data:`robotadapt.registry.STUDY_KINDS` entry's target)."""

    table: str = "robustness"
    fields: type = RobustnessFields
    tables: frozenset = frozenset({"controllers", "events", "noise"})
    runner: str = "robotadapt.study.noise:run_noise_robustness"
    custom: tuple = ("transducer",)

    def read_custom(self, reader, values: dict, plant) -> dict:
        """``[robustness.transducer]`` (the study's default sensor when absent); checks ``levels``."""
        levels = values["levels"]
        if not levels or len(set(levels)) != len(levels):
            raise reader.error("levels", "a non-empty array of distinct noise levels (N)", list(levels))
        table = reader.table("transducer")
        return {"transducer": STUDY_TRANSDUCER if table is None else read_transducer(table)}

    def run_count(self, scenario) -> int:
        """One progress step per controller."""
        return max(1, len(scenario.controllers))


NOISE_ROBUSTNESS = NoiseRobustnessKind()
"""The noise-robustness study kind."""
