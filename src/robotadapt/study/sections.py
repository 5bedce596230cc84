"""What a study kind hands the report: sections of text, tables and line figures, as plain data.

A scenario of a study kind (:data:`robotadapt.registry.STUDY_KINDS`) runs something other than
controllers on one plant (a model comparison, an identification study, a Monte-Carlo study)
and puts its results in ``ScenarioOutput.extras["sections"]`` as a list of
:class:`StudySection`. The study layer never draws: :mod:`robotadapt.report.sections`
renders these records (matplotlib there), so a new study kind needs no change to the report.

Examples
--------
>>> import numpy as np
>>> line = StudyLine(x=np.linspace(0.0, 1.0, 5), y=np.ones(5), label="flat")
>>> panel = StudyPanel(title="a panel", xlabel="x (m)", ylabel="y (N)", lines=(line,))
>>> section = StudySection("Residual", paragraphs=("One line.",),
...                        tables=(StudyTable("sums", ("name", "value"), (("m2+m3", 44.3),)),),
...                        figures=(StudyFigure("residual", "The residual.", (panel,)),))
>>> section.figures[0].panels[0].lines[0].y.shape
(5,)
>>> StudyLine(x=[0.0, 1.0], y=[1.0], label="short")
Traceback (most recent call last):
...
robotadapt.errors.ConfigError: study line 'short': x has 2 points but y has 1; give both the same length
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..errors import ConfigError

LINE_STYLES = ("line", "dashed", "points")
"""How a :class:`StudyLine` is drawn: a solid line, a dashed line, or markers only."""
SCALES = ("linear", "log", "symlog")
"""Axis scales of a :class:`StudyPanel`."""


@dataclass(frozen=True)
class StudyLine:
    """One curve of a panel, with an optional band (e.g. 5-95 % over Monte-Carlo seeds).

    Parameters
    ----------
    x, y : array_like, shape (K,)
        Abscissae and values, in the panel's units.
    label : str
        Legend text.
    style : {"line", "dashed", "points"}
    low, high : array_like, shape (K,), optional
        A band drawn shaded between ``low`` and ``high`` (both or neither).
    """

    x: object
    y: object
    label: str
    style: str = "line"
    low: object = None
    high: object = None

    def __post_init__(self):
        where = f"study line {self.label!r}"
        for name in ("x", "y", "low", "high"):
            value = getattr(self, name)
            if value is not None:
                object.__setattr__(self, name, np.asarray(value, dtype=float).reshape(-1))
        if self.x.size != self.y.size:
            raise ConfigError(f"{where}: x has {self.x.size} points but y has {self.y.size}; give both the same length")
        if (self.low is None) != (self.high is None):
            raise ConfigError(f"{where}: a band needs both low and high (got only "
                              f"{'low' if self.high is None else 'high'})")
        if self.low is not None and not self.low.size == self.high.size == self.x.size:
            raise ConfigError(f"{where}: the band's low/high have {self.low.size}/{self.high.size} points, "
                              f"x has {self.x.size}; give all the same length")
        if self.style not in LINE_STYLES:
            raise ConfigError(f"{where}: style {self.style!r} is not one of {LINE_STYLES}")


@dataclass(frozen=True)
class StudyPanel:
    """One axis of a figure: labelled lines, axis scales and horizontal reference lines.

    ``hlines`` are ``(value, label)`` pairs (e.g. a tolerance band's edges).
    """

    title: str
    xlabel: str
    ylabel: str
    lines: tuple
    xscale: str = "linear"
    yscale: str = "linear"
    hlines: tuple = ()

    def __post_init__(self):
        object.__setattr__(self, "lines", tuple(self.lines))
        object.__setattr__(self, "hlines", tuple((float(v), str(t)) for v, t in self.hlines))
        for axis in ("xscale", "yscale"):
            if getattr(self, axis) not in SCALES:
                raise ConfigError(f"study panel {self.title!r}: {axis} {getattr(self, axis)!r} is not one of {SCALES}")
        if not self.lines:
            raise ConfigError(f"study panel {self.title!r}: no lines; a panel shows at least one")
        if any(not isinstance(line, StudyLine) for line in self.lines):
            raise ConfigError(f"study panel {self.title!r}: lines must be StudyLine records")


@dataclass(frozen=True)
class StudyFigure:
    """A figure of panels on a grid of ``columns`` columns (the report leaves no empty panel)."""

    stem: str
    caption: str
    panels: tuple
    columns: int = 2

    def __post_init__(self):
        object.__setattr__(self, "panels", tuple(self.panels))
        if not self.panels or any(not isinstance(panel, StudyPanel) for panel in self.panels):
            raise ConfigError(f"study figure {self.stem!r}: panels must be one or more StudyPanel records")
        if self.columns < 1:
            raise ConfigError(f"study figure {self.stem!r}: columns must be at least 1, got {self.columns}")


@dataclass(frozen=True)
class StudyTable:
    """A table: ``headers`` and ``rows`` of cells (str, or numbers the report formats)."""

    caption: str
    headers: tuple
    rows: tuple

    def __post_init__(self):
        object.__setattr__(self, "headers", tuple(str(h) for h in self.headers))
        object.__setattr__(self, "rows", tuple(tuple(row) for row in self.rows))
        for index, row in enumerate(self.rows):
            if len(row) != len(self.headers):
                raise ConfigError(f"study table {self.caption!r}: row {index} has {len(row)} cells for "
                                  f"{len(self.headers)} headers")


@dataclass(frozen=True)
class StudySection:
    """A titled section of a study's report: paragraphs, then tables, then figures."""

    title: str
    paragraphs: tuple = ()
    tables: tuple = ()
    figures: tuple = ()

    def __post_init__(self):
        for name, kind in (("paragraphs", str), ("tables", StudyTable), ("figures", StudyFigure)):
            items = tuple(getattr(self, name))
            if any(not isinstance(item, kind) for item in items):
                raise ConfigError(f"study section {self.title!r}: {name} must be {kind.__name__} items")
            object.__setattr__(self, name, items)
