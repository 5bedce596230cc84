"""Scenario records of the adaptation laws newer than the thesis: ``[controllers.options]`` and how they build.

The controller kinds ``composite``, ``concurrent_learning`` and ``consistent``
(:data:`robotadapt.registry.CONTROLLER_KINDS`, ``docs/control.md`` "Newer adaptation laws")
are Slotine-Li laws: their gains are ``[controllers.gains] lambda`` and ``kd`` as for
``slotine_li`` (:func:`is_sliding`), their ``[controllers.adaptation]`` is the common one, and
what is particular to each law is its ``[controllers.options]`` table, a declared record here:

* ``composite``: :class:`CompositeOptions` (``prediction_weight``, ``filter_bandwidth``);
* ``concurrent_learning``: :class:`ConcurrentOptions` (``data_weight``, ``capacity``,
  ``filter_bandwidth``, ``novelty``, ``criterion``);
* ``consistent``: no options; it needs a chain model (``model = "plant"`` or a robot table,
  every parameter of a link adapted) and reads one gain per body from ``adaptation.gamma``:
  the 10 entries of an adapted link are equal (that link's gamma, 1/J), a link whose entries
  are all 0 is held fixed (:func:`consistent_bodies`). Bounds, sigma and e-modification do not
  apply to it (its estimates stay physical by construction).

:func:`read_options` reads the table; :func:`robotadapt.study.build.build_law` makes the
controller. This module imports no JAX.

Examples
--------
>>> from robotadapt.config._reader import Reader
>>> options = read_options(Reader({"options": {"prediction_weight": 5.0}}, "controllers[0]", "<doc>"), "composite", 2)
>>> options.prediction_weight, options.filter_bandwidth
(5.0, 20.0)
>>> read_options(Reader({"options": {"capacity": 0}}, "controllers[0]", "<doc>"), "concurrent_learning", 2)
Traceback (most recent call last):
...
robotadapt.errors.ConfigError: <doc>: controllers[0].options.capacity: expected an integer >= 1, got int 0
"""

from __future__ import annotations

from dataclasses import dataclass

from ._fields import declared, fields_to_dict, read_fields

NEWER_KINDS = ("composite", "concurrent_learning", "consistent")
"""Controller kinds :func:`robotadapt.study.build.build_law` builds."""

CRITERIA = ("min_singular_value", "log_det")
"""Data-selection criteria of concurrent learning (:data:`robotadapt.control.concurrent.CRITERIA`)."""

BODY_PARAMETERS = 10
"""Inertial parameters per link of a chain model (``m, mx, my, mz, Ixx, Ixy, Iyy, Ixz, Iyz, Izz``)."""


def is_sliding(kind: str) -> bool:
    """Whether controller kind ``kind`` takes Slotine-Li's gains ``lambda``, ``kd`` (and no ``psi``).

    Its :data:`robotadapt.registry.CONTROLLER_KINDS` entry says so (``sliding`` in its meta).
    """
    from .. import registry

    return bool(registry.CONTROLLER_KINDS.entry(kind).meta.get("sliding"))


@dataclass(frozen=True)
class CompositeOptions:
    """``[controllers.options]`` of ``kind = "composite"`` (Slotine & Li 1989)."""

    prediction_weight: tuple | float = declared(1.0, "numbers", "K_P: weight of the filtered prediction error per "
                                                                "coordinate", unit="1/(N^2 s), 1/(N^2 m^2 s)",
                                                length="n", nonnegative=True, collapse=True)
    filter_bandwidth: float = declared(20.0, "number", "a of the prediction filter a / (p + a)", unit="1/s",
                                       positive=True)

    def to_dict(self) -> dict:
        return fields_to_dict(self)

    def keywords(self) -> dict:
        return {"prediction_weight": self.prediction_weight, "filter_bandwidth": self.filter_bandwidth}


@dataclass(frozen=True)
class ConcurrentOptions:
    """``[controllers.options]`` of ``kind = "concurrent_learning"`` (Chowdhary & Johnson 2010)."""

    data_weight: tuple | float = declared(1.0, "numbers", "K: weight of the recorded data's prediction errors per "
                                                          "coordinate", length="n", nonnegative=True, collapse=True)
    capacity: int = declared(20, "integer", "recorded (W, b) pairs in the stack", minimum=1)
    filter_bandwidth: float = declared(20.0, "number", "a of the prediction filter a / (p + a)", unit="1/s",
                                       positive=True)
    novelty: float = declared(0.05, "number", "relative change of the regressor since the last recorded pair "
                                              "before a sample is offered", nonnegative=True)
    criterion: str = declared("min_singular_value", "string", "how a full stack picks the pair to replace",
                              choices=CRITERIA)

    def to_dict(self) -> dict:
        return fields_to_dict(self)

    def keywords(self) -> dict:
        return {"data_weight": self.data_weight, "capacity": self.capacity, "filter_bandwidth": self.filter_bandwidth,
                "novelty": self.novelty, "criterion": self.criterion}


OPTIONS = {"composite": CompositeOptions, "concurrent_learning": ConcurrentOptions}
"""The ``[controllers.options]`` record of each kind that has one."""


def read_options(reader, kind: str, n: int):
    """The ``[controllers.options]`` record of a controller of ``kind`` (``None`` for kinds without options).

    ``reader`` is the controller's table; ``n`` the plant's coordinates. A kind without a
    record refuses the table; unknown keys and bad values raise a
    :class:`~robotadapt.errors.ConfigError` naming the key.
    """
    table = reader.table("options")
    record = OPTIONS.get(kind)
    if record is None:
        if table is not None:
            raise reader.error("options", f"no [options] table for kind {kind!r} (only "
                                          f"{', '.join(OPTIONS)} have one)", table.data)
        return None
    if table is None:
        return record()
    values = read_fields(record, table, {"n": n})
    table.finish()
    return record(**values)


def consistent_bodies(gamma, n_links: int) -> tuple[tuple[int, ...], tuple[float, ...]]:
    """The adapted links and their gains from a chain model's per-parameter ``gamma`` (``consistent``).

    Parameters
    ----------
    gamma : sequence of float, length ``10 * n_links``
        ``adaptation.gamma``: per link, 10 equal entries (that body's gain, 1/J) or 10 zeros (held fixed).

    Returns
    -------
    bodies, gains : tuples
        Link indices with a nonzero gain, and the gains.

    Raises
    ------
    ModelError
        For a link whose entries differ or a model of the wrong size.

    Examples
    --------
    >>> consistent_bodies([0.0] * 10 + [20.0] * 10, 2)
    ((1,), (20.0,))
    """
    from ..errors import ModelError

    gamma = [float(v) for v in gamma]
    if len(gamma) != BODY_PARAMETERS * n_links:
        raise ModelError(f"the consistent law adapts 10 inertial parameters per link of a chain model; "
                         f"adaptation.gamma has {len(gamma)} entries for {n_links} links (adapt every link's 10)")
    bodies, gains = [], []
    for link in range(n_links):
        values = gamma[BODY_PARAMETERS * link:BODY_PARAMETERS * (link + 1)]
        if len(set(values)) != 1:
            raise ModelError(f"adaptation.gamma of link {link}: the consistent law has one gain per body; give its "
                             f"10 entries one value (or 0 to hold it fixed), got {values}")
        if values[0] > 0:
            bodies.append(link)
            gains.append(values[0])
    return tuple(bodies), tuple(gains)
