"""The report's figures, drawn with matplotlib's Agg canvas (no pyplot, no global backend).

Every builder returns a :class:`matplotlib.figure.Figure` attached to a
:class:`~matplotlib.backends.backend_agg.FigureCanvasAgg`, so figures are drawn off-screen
whatever backend the caller's session uses, and :func:`save_figure` writes PNG and SVG files
atomically. Conventions shared by all figures: time in s on the x axis; every y axis names
its quantity and unit; the desired trajectory is a black dashed line, the plant (true
dynamics) a black solid line, each run a colour of its own (:func:`run_colours`, the same in
every figure); events are dotted vertical lines named in the legend.
"""

from __future__ import annotations

import contextlib

import numpy as np

try:
    import matplotlib
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure
except ImportError as error:  # pragma: no cover - depends on the installation
    raise ImportError(
        "robotadapt.report draws its figures with matplotlib, which is not installed; "
        "install the report extra: pip install 'robotadapt[report]'"
    ) from error

from .._io import atomic_path
from .data import FORCE_UNITS, coordinate_unit, inertia_unit, sample_indices

STYLE = {
    "font.size": 9,
    "axes.titlesize": 10,
    "axes.labelsize": 9,
    "figure.titlesize": 11,
    "legend.fontsize": 8,
    "xtick.labelsize": 8,
    "ytick.labelsize": 8,
    "lines.linewidth": 1.3,
    "axes.grid": True,
    "grid.alpha": 0.3,
    "axes.formatter.useoffset": False,
    "svg.hashsalt": "robotadapt",
    "svg.fonttype": "none",
}
"""matplotlib settings applied while a figure is built and saved (nothing global is changed)."""
PNG_DPI = 130
"""Resolution of the PNG files (dots per inch): a 10 in wide figure is 1300 px."""
WIDTH = 10.0
"""Figure width (in)."""

DESIRED_STYLE = {"color": "black", "linestyle": "--", "linewidth": 1.1}
PLANT_STYLE = {"color": "black", "linestyle": "-", "linewidth": 1.6}
MODEL_STYLE = {"color": "#1f77b4", "linestyle": "--", "linewidth": 1.4}
EVENT_STYLE = {"color": "0.4", "linestyle": ":", "linewidth": 1.2}
RUN_PALETTE = ("#1f77b4", "#d62728", "#2ca02c", "#ff7f0e", "#9467bd", "#8c564b", "#e377c2", "#17becf",
               "#bcbd22", "#7f7f7f")
"""Colours of runs (matplotlib's tab10 reordered so the first two contrast most)."""


def run_colours(names) -> dict[str, str]:
    """One colour per distinct run name, in order of first appearance (cycling after ten).

    Examples
    --------
    >>> run_colours(["computed_torque", "adaptive", "computed_torque"])
    {'computed_torque': '#1f77b4', 'adaptive': '#d62728'}
    """
    colours: dict[str, str] = {}
    for name in names:
        if name not in colours:
            colours[name] = RUN_PALETTE[len(colours) % len(RUN_PALETTE)]
    return colours


@contextlib.contextmanager
def style():
    """Apply :data:`STYLE` while figures are built and saved."""
    with matplotlib.rc_context(STYLE):
        yield


def _figure(nrows, ncols, *, row_height=2.3, sharex=True, sharey=False, width=WIDTH):
    figure = Figure(figsize=(width, row_height * nrows + 0.9), layout="constrained")
    FigureCanvasAgg(figure)
    axes = figure.subplots(nrows, ncols, squeeze=False, sharex=sharex, sharey=sharey)
    return figure, axes


def _mark_events(axes, events):
    """Dotted vertical lines at the event times on every axis (labelled once, for the legend)."""
    for axis in np.ravel(axes):
        for time, description in events:
            axis.axvline(float(time), label=f"{description} (t = {float(time):g} s)", **EVENT_STYLE)


def _figure_legend(figure, axis, ncols=4):
    """One legend for the whole figure, below the panels, from ``axis``'s labelled lines."""
    handles, labels = axis.get_legend_handles_labels()
    if handles:
        figure.legend(handles, labels, loc="outside lower center", ncols=min(ncols, len(handles)), frameon=False)


def _filled(shape, count):
    """Mask of the first ``count`` panels of a grid of ``shape``, row by row."""
    return (np.arange(shape[0] * shape[1]) < count).reshape(shape)


def _finish_grid(axes, used):
    """Hide the panels not ``used`` (a mask) and label the time axis of each column's lowest used panel."""
    nrows, ncols = axes.shape
    for row in range(nrows):
        for column in range(ncols):
            axes[row, column].set_visible(bool(used[row, column]))
    for column in range(ncols):
        rows = np.nonzero(used[:, column])[0]
        if rows.size:
            axis = axes[rows[-1], column]
            axis.set_xlabel("time (s)")
            axis.xaxis.set_tick_params(labelbottom=True)


def figure_reference(reference, names, kinds, *, title, events=()):
    """Desired positions, velocities and accelerations per coordinate (thesis Figure 4.2).

    Parameters
    ----------
    reference : Trajectory
        ``t`` (N,) s and ``q, qd, qdd`` (N, n).
    names, kinds : sequence of str, length n
        Coordinate names and joint kinds (give the units).
    title : str
    events : sequence of (float, str)
    """
    index = sample_indices(reference.t, event_times=[time for time, _ in events])
    t = np.asarray(reference.t)[index]
    n = len(names)
    figure, axes = _figure(3, n, row_height=2.0)
    rows = ((reference.q, "{}", 0), (reference.qd, "d{}/dt", 1), (reference.qdd, "d²{}/dt²", 2))
    for row, (values, label, order) in enumerate(rows):
        values = np.asarray(values)[index]
        for j in range(n):
            axis = axes[row, j]
            axis.plot(t, values[:, j], label="desired", **DESIRED_STYLE)
            axis.set_ylabel(f"{label.format(names[j])} ({coordinate_unit(kinds[j], order)})")
    _mark_events(axes, events)
    _finish_grid(axes, _filled(axes.shape, 3 * n))
    _figure_legend(figure, axes[0, 0])
    figure.suptitle(title)
    return figure


def figure_cartesian(panels, *, title):
    """Desired against actual end-effector paths in the base x-y plane, one panel per run.

    Thesis Figures 4.1, 4.10 and 4.13.

    Parameters
    ----------
    panels : sequence of (str, dict, str)
        ``(panel title, paths, colour)`` with ``paths`` from
        :func:`~robotadapt.report.data.run_cartesian_paths` and the run's colour.
    title : str
    """
    count = len(panels)
    ncols = min(count, 3)
    nrows = -(-count // ncols)
    figure, axes = _figure(nrows, ncols, row_height=4.2 if ncols > 1 else 5.0, sharex=False,
                           width=WIDTH if ncols > 1 else 7.0)
    points = np.concatenate([np.concatenate([p["desired"][:, :2], p["actual"][:, :2]]) for _, p, _ in panels])
    low, high = points.min(axis=0), points.max(axis=0)
    margin = 0.05 * max(float(np.max(high - low)), 1e-3)
    for axis, (panel_title, paths, colour) in zip(np.ravel(axes), panels):
        axis.plot(paths["desired"][:, 0], paths["desired"][:, 1], label="desired", **DESIRED_STYLE)
        axis.plot(paths["actual"][:, 0], paths["actual"][:, 1], color=colour, label="actual")
        axis.plot(paths["actual"][0, 0], paths["actual"][0, 1], "o", color="black", markersize=5, label="start")
        if len(paths["events"]):
            axis.plot(paths["events"][:, 0], paths["events"][:, 1], "X", color=colour, markersize=8,
                      markeredgecolor="black", linestyle="none", label="at the event")
        axis.set_title(panel_title)
        axis.set_xlabel("x (m)")
        axis.set_ylabel("y (m)")
        axis.set_xlim(low[0] - margin, high[0] + margin)
        axis.set_ylim(low[1] - margin, high[1] + margin)
        axis.set_aspect("equal", adjustable="box")
        axis.legend(loc="best")
    for axis in np.ravel(axes)[count:]:
        axis.set_visible(False)
    figure.suptitle(title)
    return figure


def figure_errors(t, error, names, kinds, colour, *, title, events=()):
    """Tracking error ``E = q_d - q`` of each coordinate over time (thesis Figures 4.5, 4.6, 4.11, 4.14).

    Parameters
    ----------
    t : (K,) s
    error : (K, n) rad or m per coordinate
    names, kinds : sequence of str, length n
    colour : str
    title : str
    events : sequence of (float, str)
    """
    return _coordinate_rows(t, error, [f"error in {name} ({coordinate_unit(kind)})" for name, kind in zip(names, kinds)],
                            colour, "error q_d - q", title=title, events=events, row_height=2.1, zero_line=True)


def figure_torques(t, tau, names, kinds, colour, *, title, events=()):
    """Commanded generalized force of each coordinate over time (arms beyond the thesis's two coordinates).

    Parameters
    ----------
    t : (K,) s
    tau : (K, n) N m or N per coordinate
    names, kinds : sequence of str, length n
    colour : str
    title : str
    events : sequence of (float, str)
    """
    return _coordinate_rows(t, tau, [f"{name} ({FORCE_UNITS[kind]})" for name, kind in zip(names, kinds)],
                            colour, "commanded force", title=title, events=events, row_height=1.8)


def _coordinate_rows(t, values, ylabels, colour, label, *, title, events, row_height, zero_line=False):
    """One panel per coordinate, stacked: ``values[:, j]`` against ``t`` labelled ``ylabels[j]``."""
    n = len(ylabels)
    figure, axes = _figure(n, 1, row_height=row_height, width=8.5)
    for j in range(n):
        axis = axes[j, 0]
        axis.plot(t, values[:, j], color=colour, label=label)
        if zero_line:
            axis.axhline(0.0, color="black", linewidth=0.6)
        axis.set_ylabel(ylabels[j])
    _mark_events(axes, events)
    _finish_grid(axes, _filled(axes.shape, n))
    _figure_legend(figure, axes[0, 0])
    figure.suptitle(title)
    return figure


def figure_parameters(t, estimates, names, units, colour, *, title, events=()):
    """Parameter estimates over time, one panel per parameter (thesis Figures 4.3, 4.7, 4.16).

    Parameters
    ----------
    t : (K,) s
    estimates : (K, k)
    names, units : sequence of str, length k
        Parameter names and units (an empty unit is left out of the label).
    colour : str
    title : str
    events : sequence of (float, str)
    """
    count = len(names)
    ncols = 2 if count > 1 else 1
    nrows = -(-count // ncols)
    figure, axes = _figure(nrows, ncols, row_height=2.1)
    for index, axis in enumerate(np.ravel(axes)[:count]):
        axis.plot(t, estimates[:, index], color=colour, label="estimate")
        axis.set_ylabel(f"{names[index]} ({units[index]})" if units[index] else names[index])
    _mark_events(np.ravel(axes)[:count], events)
    _finish_grid(axes, _filled(axes.shape, count))
    _figure_legend(figure, axes[0, 0])
    figure.suptitle(title)
    return figure


GRAVITY_ZERO = 1e-9
"""A gravity term whose magnitude stays below this fraction of the largest force term (at least 1 N or N m)
in both models is treated as identically zero (rounding noise) and not drawn."""


def term_list(first, second, kinds):
    """The dynamic terms drawn by :func:`figure_terms`: ``M_ii``, ``V_i`` and the ``G_i`` not both zero.

    A ``G_i`` counts as zero when it stays below :data:`GRAVITY_ZERO` times the largest ``V`` or
    ``G`` magnitude of either model (at least 1).

    Returns
    -------
    list of (str, str, int, numpy.ndarray, numpy.ndarray)
        ``(label, unit, coordinate index, first series, second series)``, series of shape (K,).

    Examples
    --------
    >>> import numpy as np
    >>> terms = {"M": np.ones((3, 2, 2)), "V": np.ones((3, 2)), "G": np.array([[0.0, 1.0]] * 3)}
    >>> [label for label, *_ in term_list(terms, terms, ("revolute", "prismatic"))]
    ['M11', 'M22', 'V1', 'V2', 'G2']
    """
    n = len(kinds)
    terms = [(f"M{i + 1}{i + 1}", inertia_unit(kinds[i], kinds[i]), i, first["M"][:, i, i], second["M"][:, i, i])
             for i in range(n)]
    terms += [(f"V{i + 1}", FORCE_UNITS[kinds[i]], i, first["V"][:, i], second["V"][:, i]) for i in range(n)]
    scale = max([1.0] + [float(np.max(np.abs(s[key]), initial=0.0)) for s in (first, second) for key in "VG"])
    terms += [(f"G{i + 1}", FORCE_UNITS[kinds[i]], i, first["G"][:, i], second["G"][:, i]) for i in range(n)
              if max(np.max(np.abs(first["G"][:, i])), np.max(np.abs(second["G"][:, i]))) > GRAVITY_ZERO * scale]
    return terms


def figure_terms(t, first, second, kinds, *, title, events=()):
    """Two models' ``M_ii``, ``V_i`` and ``G_i`` over time: one row per kind of term, one column per coordinate.

    Thesis Figure 2.4 (simple against complex model along the trajectory) and Figures 4.4,
    4.8, 4.9, 4.12, 4.15 (controller model at its estimate against the plant). A gravity
    term that is zero in both models is not drawn; its panel says so.

    Parameters
    ----------
    t : (K,) s
    first, second : (str, dict, dict)
        ``(legend label, terms, line style)`` where ``terms`` holds ``"M"`` (K, n, n),
        ``"V"`` and ``"G"`` (K, n) and the style is passed to ``Axes.plot``.
    kinds : sequence of str, length n
        Coordinate kinds (give the units).
    title : str
    events : sequence of (float, str)
    """
    terms = term_list(first[1], second[1], kinds)
    rows = {label[0] for label, *_ in terms}
    order = [kind for kind in "MVG" if kind in rows]
    figure, axes = _figure(len(order), len(kinds), row_height=2.1)
    used = np.zeros(axes.shape, dtype=bool)
    for label, unit, column, a, b in terms:
        row = order.index(label[0])
        axis = axes[row, column]
        axis.plot(t, b, label=second[0], **second[2])
        axis.plot(t, a, label=first[0], **first[2])
        axis.set_ylabel(f"{label} ({unit})")
        used[row, column] = True
    _mark_events(axes[used], events)
    _finish_grid(axes, used)
    if "G" in order:
        for column in np.nonzero(~used[order.index("G")])[0]:
            axis = axes[order.index("G"), column]
            axis.set_visible(True)
            axis.axis("off")
            axis.text(0.5, 0.5, f"G{column + 1} = 0 in both", transform=axis.transAxes, ha="center",
                      va="center", color="0.4")
    _figure_legend(figure, axes[0, 0])
    figure.suptitle(title)
    return figure


def save_figure(figure, png_path, svg_path) -> None:
    """Write ``figure`` as PNG (:data:`PNG_DPI`) and SVG, each atomically.

    The layout computed for the PNG is kept for the SVG (the layout engine is switched off
    after the first drawing), which saves a second layout pass.
    """
    with style():
        with atomic_path(png_path) as temporary:
            figure.savefig(temporary, format="png", dpi=PNG_DPI, metadata={"Software": None})
        figure.set_layout_engine("none")
        with atomic_path(svg_path) as temporary:
            figure.savefig(temporary, format="svg", metadata={"Date": None})
