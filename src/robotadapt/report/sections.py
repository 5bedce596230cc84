"""The report's rendering of study sections (:mod:`robotadapt.study.sections`): headings, tables, line figures.

A study kind's runner leaves its results in ``extras["sections"]`` as plain records; this
module turns each :class:`~robotadapt.study.sections.StudySection` into document blocks and
draws its :class:`~robotadapt.study.sections.StudyFigure` records with matplotlib: one panel
per :class:`~robotadapt.study.sections.StudyPanel` on a grid of ``columns`` columns (the
last row holds only the panels there are, so no axis is left empty), lines in the run
palette, bands shaded, and one legend per panel.
"""

from __future__ import annotations

import math

from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from ..errors import ConfigError
from ..study.sections import StudySection
from . import figures as fig
from .document import Cell, Heading, Paragraph, Table

_LINE_STYLES = {"line": {"linestyle": "-"}, "dashed": {"linestyle": "--"},
                "points": {"linestyle": "none", "marker": "o", "markersize": 3.5}}
PANEL_HEIGHT = 2.6
"""Height of one row of panels (in)."""


def _cell(value) -> Cell:
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        return Cell(str(value))
    return Cell.number(value)


def figure_study(figure_record):
    """A matplotlib figure of a :class:`~robotadapt.study.sections.StudyFigure`.

    Examples
    --------
    >>> import numpy as np
    >>> from robotadapt.study.sections import StudyFigure, StudyLine, StudyPanel
    >>> panel = StudyPanel("p", "x", "y", (StudyLine(np.arange(3.0), np.arange(3.0), "a"),))
    >>> figure = figure_study(StudyFigure("s", "c", (panel, panel, panel), columns=2))
    >>> len(figure.axes)
    3
    """
    panels = figure_record.panels
    columns = min(figure_record.columns, len(panels))
    rows = math.ceil(len(panels) / columns)
    figure = Figure(figsize=(fig.WIDTH, PANEL_HEIGHT * rows + 0.4), layout="constrained")
    FigureCanvasAgg(figure)
    grid = figure.add_gridspec(rows, columns)
    for index, panel in enumerate(panels):
        axis = figure.add_subplot(grid[index // columns, index % columns])
        for number, line in enumerate(panel.lines):
            colour = fig.RUN_PALETTE[number % len(fig.RUN_PALETTE)]
            axis.plot(line.x, line.y, label=line.label, color=colour, **_LINE_STYLES[line.style])
            if line.low is not None:
                axis.fill_between(line.x, line.low, line.high, color=colour, alpha=0.2, linewidth=0)
        for value, text in panel.hlines:
            axis.axhline(value, label=text, **fig.EVENT_STYLE)
        axis.set_xscale(panel.xscale)
        axis.set_yscale(panel.yscale)
        axis.set(title=panel.title, xlabel=panel.xlabel, ylabel=panel.ylabel)
        axis.legend(fontsize="small", frameon=False)
    return figure


def section_blocks(output, figures) -> list:
    """The document blocks of ``output.extras["sections"]`` (none when it has no sections).

    Parameters
    ----------
    output : ScenarioOutput
    figures : object
        The report's figure saver: ``figures.save(matplotlib_figure, stem, caption, thesis)``
        returns the figure's block.

    Raises
    ------
    ConfigError
        If ``extras["sections"]`` is not a list of
        :class:`~robotadapt.study.sections.StudySection` records.
    """
    sections = output.extras.get("sections", [])
    if not isinstance(sections, (list, tuple)) or any(not isinstance(s, StudySection) for s in sections):
        raise ConfigError(f"scenario {output.name!r}: extras['sections'] must be a list of "
                          f"robotadapt.study.sections.StudySection records")
    blocks = []
    for number, section in enumerate(sections, 1):
        blocks.append(Heading(3, section.title))
        blocks += [Paragraph(text) for text in section.paragraphs]
        for index, table in enumerate(section.tables, 1):
            blocks.append(Table(f"{output.name}-section-{number}-table-{index}", table.caption, list(table.headers),
                                [[_cell(value) for value in row] for row in table.rows]))
        for record in section.figures:
            with fig.style():
                blocks.append(figures.save(figure_study(record), f"{output.name}_{record.stem}", record.caption, None))
    return blocks
