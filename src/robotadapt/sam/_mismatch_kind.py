"""The ``mismatch`` study kind of scenario files: the thesis's model mismatch, identified.

``[scenario] kind = "mismatch"`` identifies the SAM's simple RP model (eq 3.28) and its
augmented form (the gravity column ``theta_g f_A(x)``) from the scenario's plant: from
open-loop data (the plant's inverse dynamics along a sum of sines, options in the
``[mismatch]`` table) and from the closed-loop log of each ``[[controllers]]`` run on the
scenario's reference. :func:`robotadapt.sam._mismatch.run_mismatch_study` runs it. This module
is the target of the kind's :data:`robotadapt.registry.STUDY_KINDS` entry and imports no JAX
(reading a scenario file does not need it).

Examples
--------
>>> from robotadapt.config._fields import record_schema
>>> sorted(record_schema(MismatchFields)["properties"])
['bins', 'duration', 'q_noise', 'rate', 'seed', 'tau_noise', 'x_range']
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from ..config._fields import declared, default_of


@dataclass(frozen=True)
class MismatchFields:
    """The ``[mismatch]`` table: the open-loop excitation and the residual curve's bins."""

    duration: float = declared(20.0, "number", "length of the open-loop excitation", unit="s", positive=True)
    rate: float = declared(200.0, "number", "sample rate of the open-loop log", unit="Hz", positive=True)
    x_range: tuple = declared((0.5, 1.9), "custom", "range of x the open-loop excitation sweeps (lower, upper), "
                                                    "inside the plant's reach", unit="m", type_text="2 numbers",
                              schema={"type": "array", "items": {"type": "number"}, "minItems": 2, "maxItems": 2},
                              write=list)
    q_noise: float = declared(1e-4, "number", "standard deviation of the Gaussian noise on the logged q",
                              unit="rad, m", nonnegative=True)
    tau_noise: float = declared(1.0, "number", "standard deviation of the Gaussian noise on the logged tau",
                                unit="N m, N", nonnegative=True)
    seed: int = declared(0, "integer", "seed of the open-loop noise", minimum=0)
    bins: int = declared(12, "integer", "bins of x of the residual curves", minimum=2, maximum=200)


@dataclass(frozen=True)
class MismatchKind:
    """The ``mismatch`` study kind (the target of its ``STUDY_KINDS`` entry)."""

    table: str = "mismatch"
    fields: type = MismatchFields
    tables: frozenset = frozenset({"controllers"})
    runner: str = "robotadapt.sam._mismatch:run_mismatch_study"
    custom: tuple = ("x_range",)

    def read_custom(self, reader, values, plant) -> dict:
        """``x_range``: two finite numbers, lower < upper (m); the plant model must be the SAM's."""
        if plant.robot is not None or plant.model != "sam-complex":
            raise reader.error(None, 'model = "sam-complex" in [plant] (the mismatch study identifies the SAM\'s '
                                     "simple model from the 3R plant)", plant.model if plant.robot is None
                               else "a robot plant")
        if not reader.has("x_range"):
            reader.raw("x_range", None)
            return {"x_range": default_of(MismatchFields, "x_range")}
        value = reader.numbers("x_range", 2, scalar_ok=False, unit="m")
        if not (math.isfinite(value[0]) and value[0] < value[1]):
            raise reader.error("x_range", "2 numbers, lower < upper (m)", list(value))
        return {"x_range": value}

    def run_count(self, scenario) -> int:
        """One step per closed-loop run, one for the fits."""
        return 1 + len(scenario.controllers)


MISMATCH = MismatchKind()
"""The mismatch study kind."""
