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


def _figure_legend(figure, axes, ncols=4):
    """One legend for the whole figure, below the panels: the labelled lines of ``axes`` (one or many), each label once."""
    handles, labels = [], []
    for axis in np.ravel(axes):
        for handle, label in zip(*axis.get_legend_handles_labels()):
            if label not in labels:
                handles.append(handle)
                labels.append(label)
    if handles:
        figure.legend(handles, labels, loc="outside lower center", ncols=min(ncols, len(handles)), frameon=False)


def grid_shape(count: int, max_columns: int = 3) -> tuple[int, int]:
    """``(rows, columns)`` of a grid of ``count`` panels with no empty cell: the most columns (up to
    ``max_columns``) that divide ``count``, one column when none does.

    Examples
    --------
    >>> grid_shape(4), grid_shape(5), grid_shape(6, 2), grid_shape(3)
    ((2, 2), (5, 1), (3, 2), (1, 3))
    """
    if count < 1:
        raise ValueError(f"a figure grid needs at least one panel, got {count}")
    columns = next(c for c in range(min(max_columns, count), 0, -1) if count % c == 0)
    return count // columns, columns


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
    nrows, ncols = grid_shape(count)
    points = np.concatenate([np.concatenate([p["desired"][:, :2], p["actual"][:, :2]]) for _, p, _ in panels])
    low, high = points.min(axis=0), points.max(axis=0)
    margin = 0.05 * max(float(np.max(high - low)), 1e-3)
    width = WIDTH if ncols > 1 else 7.0
    # equal aspect: a row is as tall as the data's y span over its x span makes a panel (plus its title and labels)
    aspect = float((high[1] - low[1] + 2 * margin) / (high[0] - low[0] + 2 * margin))
    row_height = float(np.clip(0.85 * width / ncols * aspect + 0.9, 2.5, 5.5))
    figure, axes = _figure(nrows, ncols, row_height=row_height, sharex=False, width=width)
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


REFERENCE_STYLES = {"plant value": {"color": "black", "linestyle": "-", "linewidth": 1.2},
                    "least-squares best fit": {"color": "black", "linestyle": "--", "linewidth": 1.2}}
"""Line styles of the reference values drawn on the parameter-estimate panels, by label."""
BOUND_STYLE = {"color": "0.45", "linestyle": "-.", "linewidth": 1.0}
WINDOW_STYLE = {"color": "0.85", "alpha": 0.6, "linewidth": 0}


def figure_parameters(t, estimates, names, units, colour, *, title, events=(), bounds=None, window=None,
                      finals=None, references=None):
    """Parameter estimates over time, one panel per parameter (thesis Figures 4.3, 4.7, 4.16).

    Each panel also draws, where given: the adaptation bounds (dash-dotted grey; a bound far
    outside the estimate's range is named in the panel instead, so it does not flatten the
    curve), the window over which the final estimate is averaged (shaded) with that mean (the
    run's colour, dotted), and reference values (``REFERENCE_STYLES``: the plant's value,
    solid black; the least-squares best fit, dashed black).

    Parameters
    ----------
    t : (K,) s
    estimates : (K, k)
    names, units : sequence of str, length k
        Parameter names and units (an empty unit is left out of the label).
    colour : str
    title : str
    events : sequence of (float, str)
    bounds : pair of (k,) arrays, optional
        Lower and upper bounds (``-inf``/``inf``: none).
    window : (float, float), optional
        Start and end (s) of the final-estimate window.
    finals : (k,) array, optional
        The final estimates (means over ``window``).
    references : dict, optional
        ``{parameter name: {label: value}}`` with labels of :data:`REFERENCE_STYLES`.
    """
    count = len(names)
    nrows, ncols = grid_shape(count, 2)
    figure, axes = _figure(nrows, ncols, row_height=2.1)
    references = references or {}
    for index, axis in enumerate(np.ravel(axes)):
        values = np.asarray(estimates[:, index], dtype=float)
        axis.plot(t, values, color=colour, label="estimate")
        shown = [values]
        for label, value in references.get(names[index], {}).items():
            axis.axhline(float(value), label=label, **REFERENCE_STYLES[label])
            shown.append(np.array([float(value)]))
        if window is not None:
            axis.axvspan(window[0], window[1], label=f"final-estimate window ({window[1] - window[0]:g} s)",
                         **WINDOW_STYLE)
            if finals is not None:
                axis.hlines(float(finals[index]), window[0], window[1], color=colour, linestyle=":", linewidth=2.2,
                            label="final estimate (window mean)")
        if bounds is not None:
            _draw_bounds(axis, np.concatenate(shown), float(bounds[0][index]), float(bounds[1][index]))
        _widen_flat(axis, np.concatenate(shown))
        axis.set_ylabel(f"{names[index]} ({units[index]})" if units[index] else names[index])
    _mark_events(axes, events)
    _finish_grid(axes, _filled(axes.shape, count))
    _figure_legend(figure, axes, ncols=3)
    figure.suptitle(title)
    return figure


FLAT_SPAN = 1e-9
"""A panel whose values vary by less than this fraction of their size (a frozen estimate) gets ±5 % limits,
instead of an axis that magnifies rounding noise."""


def _widen_flat(axis, values):
    low, high = float(np.nanmin(values)), float(np.nanmax(values))
    size = max(abs(low), abs(high), 1e-12)
    if high - low <= FLAT_SPAN * size:
        middle = 0.5 * (low + high)
        axis.set_ylim(middle - 0.05 * size, middle + 0.05 * size)


def _draw_bounds(axis, values, lower, upper):
    """Draw the finite bounds near the values (within one span of them); name the others in the panel."""
    low, high = float(np.nanmin(values)), float(np.nanmax(values))
    span = max(high - low, 1e-9 * max(abs(low), abs(high), 1.0))
    far = []
    for bound, name in ((lower, "lower"), (upper, "upper")):
        if not np.isfinite(bound):
            continue
        if low - span <= bound <= high + span:
            axis.axhline(bound, label="bound", **BOUND_STYLE)
        else:
            far.append(f"{name} bound {bound:.4g}")
    if far:
        axis.text(0.99, 0.96, ", ".join(far) + " (off scale)", transform=axis.transAxes, ha="right", va="top",
                  fontsize=7, color="0.35", bbox={"facecolor": "white", "edgecolor": "none", "alpha": 0.7})


OVERLAY_RANGE = 1e-4
"""The error-overlay panels show four decades: values below this fraction of a panel's largest are drawn at it."""


def figure_error_overlay(runs, names, kinds, *, title, events=()):
    """Error envelopes of several runs on shared log axes: the Cartesian error, then each coordinate.

    Parameters
    ----------
    runs : sequence of (str, array, dict, str)
        ``(run label, t, envelopes, colour)``: ``t`` (K,) s and ``envelopes`` holding
        ``"coordinates"`` (K, n) and, when every run has it, ``"cartesian"`` (K,) m, positive
        (e.g. :func:`~robotadapt.report.data.error_envelope`). Values below
        :data:`OVERLAY_RANGE` times a panel's largest are drawn at that floor.
    names, kinds : sequence of str, length n
    title : str
    events : sequence of (float, str)
    """
    cartesian = all("cartesian" in envelopes for _, _, envelopes, _ in runs)
    rows = [("cartesian", None)] * cartesian + [("coordinates", j) for j in range(len(names))]
    figure, axes = _figure(len(rows), 1, row_height=2.2, width=8.5)
    for row, (key, j) in enumerate(rows):
        axis = axes[row, 0]
        series = [np.asarray(envelopes[key] if j is None else envelopes[key][:, j], dtype=float)
                  for _, _, envelopes, _ in runs]
        values = np.concatenate(series)
        values = values[np.isfinite(values) & (values > 0)]
        floor = float(values.max()) * OVERLAY_RANGE if values.size else 1e-12
        for (label, t, _, colour), values in zip(runs, series):
            axis.plot(t, np.maximum(values, floor), color=colour, label=label)
        axis.set_yscale("log")
        axis.set_ylabel("Cartesian error (m)" if j is None else f"|error| in {names[j]} ({coordinate_unit(kinds[j])})")
    _mark_events(axes, events)
    _finish_grid(axes, _filled(axes.shape, len(rows)))
    _figure_legend(figure, axes[0, 0], ncols=3)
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
