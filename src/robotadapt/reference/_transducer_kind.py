"""The ``[transducer]`` table of scenario files: the force sensor between the operator and the admittance.

A scenario whose reference is ``kind = "operator-force"`` may put a force transducer (and a
filter after it) between the operator's push and the admittance::

    [transducer]                 # every key optional: the defaults are the ATI Mini45 figures below
    white_std = 0.125            # N
    [transducer.filter]
    kind = "butterworth"         # none, first_order, second_order, butterworth, kalman
    order = 2
    cutoff = 5.0                 # Hz

The desired trajectory is then generated online inside the simulation loop from the measured
force (:class:`robotadapt.reference.OnlineAdmittance`), its noise drawn from the run's seed
(``[noise] seed``, else 0). :class:`TransducerSpec` and :class:`FilterSpec` are the declared
records (validated, documented and written back by :mod:`robotadapt.config._fields`);
:meth:`TransducerSpec.build` makes the :class:`~robotadapt.reference.ForceTransducer` and
filter. This module imports no JAX (reading a scenario file does not need it); it also holds
the datasheet figures the transducer's defaults come from (``docs/reference.md`` section 8).

Examples
--------
>>> from robotadapt.config._reader import Reader
>>> spec = read_transducer(Reader({"white_std": 0.5, "filter": {"kind": "first_order", "time_constant": 0.02}},
...                               "transducer", "<doc>"))
>>> spec.white_std, spec.quantum == TYPICAL_QUANTUM, spec.filter.kind, spec.filter.time_constant
(0.5, True, 'first_order', 0.02)
>>> read_transducer(Reader({"filter": {"kind": "butterworth", "time_constant": 0.02}}, "transducer", "<doc>"))
Traceback (most recent call last):
...
robotadapt.errors.ConfigError: <doc>: transducer.filter.time_constant: expected no time_constant for kind = \
"butterworth" (its keys: order, cutoff), got float 0.02
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

from ..config._fields import declared, fields_to_dict, read_fields
from ..errors import ConfigError

from ._datasheet import (
    TYPICAL_COLOURED_STD,
    TYPICAL_COLOURED_TIME_CONSTANT,
    TYPICAL_DRIFT_STD,
    TYPICAL_LAG_TIME_CONSTANT,
    TYPICAL_QUANTUM,
    TYPICAL_WHITE_STD,
)

FILTER_KINDS = ("none", "first_order", "second_order", "butterworth", "kalman")
"""Filters a ``[transducer.filter] kind`` may name."""

FILTER_KEYS = {"none": (), "first_order": ("time_constant",), "second_order": ("bandwidth", "damping"),
               "butterworth": ("order", "cutoff"), "kalman": ("process_std", "measurement_std")}
"""The keys each filter kind reads (the others must be absent)."""


@dataclass(frozen=True)
class FilterSpec:
    """``[transducer.filter]``: a discrete filter of the readings before the admittance."""

    kind: str = declared("none", "string", "the filter", choices=FILTER_KINDS)
    time_constant: float = declared(0.01, "number", "first_order: time constant T of y' = (u - y) / T", unit="s",
                                    positive=True)
    bandwidth: float = declared(2.0 * math.pi * 10.0, "number", "second_order: natural frequency w (Tustin)",
                                unit="rad/s", positive=True)
    damping: float = declared(1.0, "number", "second_order: damping ratio zeta", positive=True)
    order: int = declared(2, "integer", "butterworth: order", minimum=1, maximum=12)
    cutoff: float = declared(5.0, "number", "butterworth: -3 dB frequency (below Nyquist, 1 / (2 dt))", unit="Hz",
                             positive=True)
    process_std: float = declared(100.0, "number", "kalman: sqrt of the force-acceleration spectral density",
                                  unit="N/s^1.5", positive=True)
    measurement_std: float = declared(TYPICAL_WHITE_STD, "number", "kalman: the readings' noise", unit="N",
                                      positive=True)

    def to_dict(self) -> dict:
        return fields_to_dict(self, only=("kind",) + FILTER_KEYS[self.kind])

    def build(self, dt: float):
        """The :class:`~robotadapt.reference.AbstractForceFilter` for sample period ``dt`` (s), ``None`` for none."""
        from . import _transducer as t

        if self.kind == "none":
            return None
        if self.kind == "first_order":
            return t.first_order_low_pass(self.time_constant, dt)
        if self.kind == "second_order":
            return t.second_order_low_pass(self.bandwidth, dt, damping=self.damping)
        if self.kind == "butterworth":
            return t.butterworth(self.order, self.cutoff, dt)
        return t.KalmanForceFilter(self.process_std, self.measurement_std, dt)


@dataclass(frozen=True)
class TransducerSpec:
    """``[transducer]``: the force transducer of :class:`robotadapt.reference.ForceTransducer` (one number for
    both force components) and its ``filter``."""

    white_std: float = declared(TYPICAL_WHITE_STD, "number", "white noise sigma_w (ATI Mini45 resolution)",
                                unit="N", nonnegative=True)
    coloured_std: float = declared(TYPICAL_COLOURED_STD, "number", "coloured (Gauss-Markov) noise sigma_c",
                                   unit="N", nonnegative=True)
    coloured_time_constant: float = declared(TYPICAL_COLOURED_TIME_CONSTANT, "number",
                                             "correlation time T_c of the coloured noise (0: white)", unit="s",
                                             nonnegative=True)
    bias: float = declared(0.0, "number", "constant offset b", unit="N")
    drift_std: float = declared(TYPICAL_DRIFT_STD, "number", "random-walk drift intensity sigma_d",
                                unit="N/sqrt(s)", nonnegative=True)
    quantum: float = declared(TYPICAL_QUANTUM, "number", "converter resolution Q (0: none; 16 bits over +-290 N)",
                              unit="N", nonnegative=True)
    lag_time_constant: float = declared(TYPICAL_LAG_TIME_CONSTANT, "number",
                                        "first-order lag T_lag = 1 / (2 pi bandwidth) (0: none; 500 Hz)", unit="s",
                                        nonnegative=True)
    dropout_probability: float = declared(0.0, "number", "probability per sample that the last reading is held",
                                          nonnegative=True)
    filter: FilterSpec = declared(FilterSpec(), "table", "[transducer.filter]", schema={})

    def to_dict(self) -> dict:
        data = fields_to_dict(self, skip=("filter",))
        if self.filter.kind != "none":
            data["filter"] = self.filter.to_dict()
        return data

    def transducer(self):
        """The :class:`~robotadapt.reference.ForceTransducer` of these numbers."""
        from ._transducer import ForceTransducer

        return ForceTransducer(self.white_std, self.coloured_std, self.coloured_time_constant, self.bias,
                               self.drift_std, self.quantum, self.lag_time_constant, self.dropout_probability)

    def build(self, dt: float):
        """``(ForceTransducer, filter or None)`` for sample period ``dt`` (s)."""
        return self.transducer(), self.filter.build(dt)

    def with_white_std(self, white_std: float) -> TransducerSpec:
        """The same transducer with another white-noise level (N)."""
        return replace(self, white_std=float(white_std))


def read_filter(reader) -> FilterSpec:
    """``[transducer.filter]`` from its :class:`~robotadapt.config._reader.Reader` (``None``: no filter)."""
    if reader is None:
        return FilterSpec()
    values = read_fields(FilterSpec, reader, only=("kind",))
    kind = values["kind"]
    for other in FILTER_KEYS:
        for key in FILTER_KEYS[other]:
            if key not in FILTER_KEYS[kind] and reader.has(key):
                keys = ", ".join(FILTER_KEYS[kind]) or "none"
                raise reader.error(key, f'no {key} for kind = "{kind}" (its keys: {keys})', reader.raw(key))
    values.update(read_fields(FilterSpec, reader, only=FILTER_KEYS[kind]))
    reader.finish()
    return FilterSpec(**values)


def read_transducer(reader) -> TransducerSpec | None:
    """``[transducer]`` from its :class:`~robotadapt.config._reader.Reader`; ``None`` when the table is absent.

    Raises
    ------
    ConfigError
        Naming the key of a bad value (negative levels, a dropout probability above 1, a key
        the filter's kind does not read, an unknown key).
    """
    if reader is None:
        return None
    values = read_fields(TransducerSpec, reader, skip=("filter",))
    if not values["dropout_probability"] <= 1.0:
        raise reader.error("dropout_probability", "a probability in [0, 1]", values["dropout_probability"])
    spec = TransducerSpec(filter=read_filter(reader.table("filter")), **values)
    reader.finish()
    return spec


def force_driven_kinds() -> list:
    """The reference kinds generated from a handle force (their handlers have ``build_online``).

    Examples
    --------
    >>> force_driven_kinds()
    ['operator-force']
    """
    from .. import registry

    return [name for name in registry.REFERENCE_KINDS.names()
            if hasattr(registry.REFERENCE_KINDS.load(name), "build_online")]


def check_reference_kind(reader, reference_kind: str) -> None:
    """A :class:`ConfigError` unless the reference kind is generated from a measured force (e.g. ``operator-force``)."""
    kinds = force_driven_kinds()
    if reference_kind not in kinds:
        raise reader.error(None, f"a reference generated from a measured force ([reference] kind = "
                                 f"{' or '.join(repr(k).replace(chr(39), chr(34)) for k in kinds)}) for a "
                                 f"[transducer]; this scenario\'s is \"{reference_kind}\"")


def online_reference(reference_spec, simulation, transducer=None, filter=None):
    """A force-driven reference generated online from a transducer's readings (and a filter's output).

    The reference kind's :data:`robotadapt.registry.REFERENCE_KINDS` handler builds it
    (``build_online``; the SAM's operator force: :func:`robotadapt.sam._push.sam_online_admittance`).

    Parameters
    ----------
    reference_spec : ReferenceSpec
        A force-driven reference (e.g. ``operator-force``: pushes, shape, gain, start, range, filters).
    simulation : SimulationSpec
        Its ``duration`` and ``dt``.
    transducer : ForceTransducer, optional
    filter : AbstractForceFilter, optional
        E.g. ``TransducerSpec.build(dt)``'s pair.

    Returns
    -------
    OnlineAdmittance
    """
    from .. import registry

    handler = registry.REFERENCE_KINDS.load(reference_spec.kind)
    if not hasattr(handler, "build_online"):
        raise ConfigError(f"reference kind {reference_spec.kind!r} is not generated from a force, so no transducer "
                          f"can measure it; force-driven kinds: {', '.join(force_driven_kinds())}")
    return handler.build_online(reference_spec, simulation, transducer=transducer, filter=filter)
