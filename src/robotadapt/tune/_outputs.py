"""What the tuner writes besides the table: the best settings as an override file, and the figures.

* :func:`write_best` -- ``best.toml``: a scenario file (``[scenario] base = ...`` plus an
  ``[overrides]`` table in the index form of ``robotadapt run --set``), so ``robotadapt run
  DIR/best.toml`` runs the best point; its ``[overrides]`` table is what a ``--set-file``
  reads.
* :func:`pareto_figure` -- max Cartesian error against payload-change error, coloured by torque
  roughness, the non-dominated points ringed, the default and the best marked.
* :func:`timeseries_figure` -- the Cartesian error and the payload estimate over time of the
  best point, the default point and the computed-torque baseline.

Plotting (matplotlib, Agg) happens only here.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from .._io import atomic_path, write_text_atomic
from ..config._toml import dumps


def write_best(path, base: str, overrides: dict, header: str) -> Path:
    """Write ``best.toml``: ``base`` (a built-in name or an absolute path) plus ``overrides``.

    Examples
    --------
    >>> import pathlib, tempfile
    >>> from robotadapt.config import load
    >>> path = write_best(pathlib.Path(tempfile.mkdtemp()) / "best.toml", "thesis-case3",
    ...                   {"controllers[3].adaptation.psi": 5.0}, "an example")
    >>> load(path).controllers[3].adaptation.psi
    (5.0, 5.0)
    """
    path = Path(path)
    text = dumps({"scenario": {"base": base}, "overrides": overrides}, header=header)
    write_text_atomic(path, text)
    return path


def pareto_mask(points) -> np.ndarray:
    """Which rows of ``points`` (shape ``(m, k)``, every column to be minimised) no other row dominates.

    Examples
    --------
    >>> pareto_mask(np.array([[1.0, 2.0], [2.0, 1.0], [2.0, 2.0]])).tolist()
    [True, True, False]
    """
    points = np.asarray(points, dtype=float)
    mask = np.ones(points.shape[0], dtype=bool)
    for i, row in enumerate(points):
        dominated = np.all(points <= row, axis=1) & np.any(points < row, axis=1)
        mask[i] = not np.any(dominated)
    return mask


def _pyplot():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def pareto_figure(path, table, default: dict, best: dict, title: str) -> Path:
    """The Pareto figure of every completed point of ``table`` (a pandas DataFrame of tune rows)."""
    plt = _pyplot()
    rows = table[table["status"] == "completed"]
    error = rows["max_cartesian_error_m"].to_numpy(float)
    identification = 100 * rows["payload_error"].to_numpy(float) if "payload_error" in rows else np.zeros_like(error)
    roughness = rows["roughness_ratio"].to_numpy(float)
    feasible = rows["feasible"].to_numpy(float) > 0
    front = pareto_mask(np.column_stack([error, identification, roughness]))
    figure, axes = plt.subplots(1, 2, figsize=(12, 4.8), constrained_layout=True)
    for ax, (y, label) in zip(axes, ((identification, "payload-change error (%)"),
                                      (roughness, "torque roughness / computed torque's"))):
        scatter = ax.scatter(error, y, c=roughness if ax is axes[0] else identification, s=14, cmap="viridis",
                             alpha=np.where(feasible, 0.9, 0.35))
        ax.scatter(error[front], y[front], s=40, facecolors="none", edgecolors="k", linewidths=0.8,
                   label="Pareto front (error, identification, roughness)")
        for point, marker, name in ((default, "*", "default"), (best, "D", "best feasible")):
            if point:
                value = 100 * point.get("payload_error", 0.0) if ax is axes[0] else point["roughness_ratio"]
                ax.scatter([point["max_cartesian_error_m"]], [value], marker=marker, s=160, c="red",
                           edgecolors="k", zorder=5, label=name)
        ax.set_xscale("log")
        ax.set_xlabel("max Cartesian error (m)")
        ax.set_ylabel(label)
        ax.grid(True, which="both", alpha=0.3)
        figure.colorbar(scatter, ax=ax, label="roughness ratio" if ax is axes[0] else "payload-change error (%)")
    axes[0].legend(fontsize=8)
    figure.suptitle(title + " (faded: infeasible)")
    with atomic_path(Path(path)) as temporary:
        figure.savefig(temporary, dpi=110, format="png")
    plt.close(figure)
    return Path(path)


def timeseries_figure(path, series: dict, true_payload: float | None, title: str) -> Path:
    """Cartesian error (log scale) and payload estimate over time; ``series`` maps a label to
    ``(t, cartesian error, payload combination estimate or None)``."""
    plt = _pyplot()
    figure, axes = plt.subplots(2, 1, figsize=(10, 6.5), sharex=True, constrained_layout=True)
    for index, (label, (t, error, estimate)) in enumerate(series.items()):
        color = f"C{index}"   # one colour per run in both panels
        axes[0].semilogy(t, np.maximum(error, 1e-9), label=label, linewidth=1, color=color)
        if estimate is not None:
            axes[1].plot(t, estimate, label=label, linewidth=1, color=color)
    if true_payload is not None:
        axes[1].set_title(f"payload combination estimate (true change {true_payload:g} kg)", fontsize=9)
    axes[0].set_ylabel("Cartesian error (m)")
    axes[1].set_ylabel("estimate (kg)")
    axes[1].set_xlabel("t (s)")
    for ax in axes:
        ax.grid(True, which="both", alpha=0.3)
        if ax.get_legend_handles_labels()[0]:      # no estimate panel legend without a payload estimate
            ax.legend(fontsize=8)
    figure.suptitle(title)
    with atomic_path(Path(path)) as temporary:
        figure.savefig(temporary, dpi=110, format="png")
    plt.close(figure)
    return Path(path)
