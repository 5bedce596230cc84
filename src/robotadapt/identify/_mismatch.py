"""The thesis's model mismatch, measured: the simple RP model identified from the 3R plant's data.

The controller's model (eq 3.28) is fitted by :func:`robotadapt.identify.fit` to the complex
plant's torques, once as it is and once with the gravity column ``theta_g f_A(x)`` of the
augmented model (:func:`robotadapt.study.sam_terms.augmented_simple_model`). What the simple
model leaves in its residual on the ``x`` row, binned over ``x``, is the part of the plant
that none of its parameters can absorb; it follows the plant's own gravity force
``G_x(x)`` (from the plant's Newton-Euler recursion), which is why the gravity column is needed.

The data are either a log (a closed-loop thesis run written by ``robotadapt run``) or, by
default, open-loop: the plant's inverse dynamics along a sum of sines in ``(theta1, x)`` with
noise on ``q`` and ``tau``.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from .. import sam
from ..dynamics.terms import gravity_vector, inverse_dynamics
from ._fit import FitResult, fit
from ._log import read_columns

SAM_COORDINATES = ("theta1", "x")
SIMPLE_BASE = ("Izz1+Iyy2+m1*Lc1^2", "m2+m3")


def _sums(params):
    P = sam.simple_parameters(params)
    return {SIMPLE_BASE[0]: float(P[0] + P[1]), SIMPLE_BASE[1]: float(P[2] + P[3])}


def open_loop_log(params=sam.TABLE_4_1_TRUE, *, duration: float = 20.0, rate: float = 200.0,
                  x_range=(0.5, 1.9), q_noise: float = 1e-4, tau_noise: float = 1.0, seed: int = 0):
    """The complex plant's torques along a sum of sines in ``(theta1, x)``, as a log DataFrame.

    ``theta1 = 0.6 sin(2 pi 0.11 t) + 0.3 sin(2 pi 0.37 t + 1)``; ``x`` sweeps ``x_range`` (m)
    with two incommensurate sines. Noise: Gaussian, ``q_noise`` (rad, m) on ``q`` and
    ``tau_noise`` (N m, N) on ``tau``.
    """
    import pandas as pd

    t = np.arange(0.0, duration, 1.0 / rate)
    middle, half = (x_range[0] + x_range[1]) / 2.0, (x_range[1] - x_range[0]) / 2.0
    terms = [[(0.6, 0.11, 0.0), (0.3, 0.37, 1.0)], [(0.7 * half, 0.07, 0.3), (0.3 * half, 0.23, 2.0)]]
    q = np.zeros((t.size, 2))
    qd = np.zeros_like(q)
    qdd = np.zeros_like(q)
    for j, joint in enumerate(terms):
        for amplitude, frequency, phase in joint:
            w = 2.0 * np.pi * frequency
            q[:, j] += amplitude * np.sin(w * t + phase)
            qd[:, j] += amplitude * w * np.cos(w * t + phase)
            qdd[:, j] -= amplitude * w * w * np.sin(w * t + phase)
    q[:, 1] += middle
    tau = np.asarray(inverse_dynamics(sam.complex_model(params), q, qd, qdd))
    rng = np.random.default_rng(seed)
    columns = {"t": t}
    for j, name in enumerate(SAM_COORDINATES):
        columns[f"q_{name}"] = q[:, j] + rng.normal(0.0, q_noise, t.size)
        columns[f"tau_{name}"] = tau[:, j] + rng.normal(0.0, tau_noise, t.size)
    return pd.DataFrame(columns)


@dataclasses.dataclass(frozen=True)
class MismatchStudy:
    """The simple and augmented models identified from the complex plant's data.

    Attributes
    ----------
    simple, augmented : FitResult
    tables : dict
        ``{"Table 4.1 true", "Table 4.2", "identified (simple)", "identified (augmented)",
        ["estimates at log end"]}`` -> ``{base name: value}`` (the two sums of eq 3.28, and ``theta_g``).
    x_bins : numpy.ndarray, shape (n_bins,)
        Bin centres of ``x`` (m).
    residual_x : numpy.ndarray, shape (n_bins,)
        Mean residual force on ``x`` (N) of the simple fit per bin.
    residual_x_augmented : numpy.ndarray, shape (n_bins,)
    plant_gravity_x : numpy.ndarray, shape (n_bins,)
        The plant's gravity force on ``x`` at the bin centres (N).
    rms_x : dict
        ``{"simple", "augmented", "measured"}`` -> RMS force on ``x`` (N).
    """

    simple: FitResult
    augmented: FitResult
    tables: dict
    x_bins: np.ndarray
    residual_x: np.ndarray
    residual_x_augmented: np.ndarray
    plant_gravity_x: np.ndarray
    rms_x: dict

    def to_markdown(self) -> str:
        """The comparison table and the residual summary as Markdown."""
        names = [*SIMPLE_BASE, "theta_g"]
        lines = ["| source | " + " | ".join(names) + " |", "|---" * (len(names) + 1) + "|"]
        for source, values in self.tables.items():
            lines.append(f"| {source} | " + " | ".join(f"{values[n]:.4g}" if n in values else "" for n in names) + " |")
        lines += ["", f"RMS force on x: measured {self.rms_x['measured']:.4g} N, residual of the simple model "
                      f"{self.rms_x['simple']:.4g} N, with the gravity column {self.rms_x['augmented']:.4g} N."]
        return "\n".join(lines) + "\n"

    def plot(self, path) -> None:
        """Residual force on ``x`` against ``x`` (simple, augmented) with the plant's gravity force; PNG/SVG/PDF."""
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt

        from .._io import atomic_path

        figure, axis = plt.subplots(figsize=(6.0, 3.6))
        axis.plot(self.x_bins, self.residual_x, "o-", label="residual, simple model")
        axis.plot(self.x_bins, self.residual_x_augmented, "s-", label="residual, with gravity column")
        axis.plot(self.x_bins, self.plant_gravity_x, "k--", label="plant gravity force $G_x(x)$")
        axis.set_xlabel("x (m)")
        axis.set_ylabel("force on x (N)")
        axis.legend(fontsize=8)
        axis.grid(alpha=0.3)
        figure.tight_layout()
        suffix = str(path).rsplit(".", 1)[-1]
        with atomic_path(path) as temporary:
            figure.savefig(temporary, format=suffix)
        plt.close(figure)


def sam_mismatch(log=None, *, params=sam.TABLE_4_1_TRUE, n_bins: int = 12, **fit_options) -> MismatchStudy:
    """Identify the SAM simple model (and its augmented form) from the complex plant's data.

    Parameters
    ----------
    log : path or DataFrame, optional
        Plant data in ``(theta1, x)``; default :func:`open_loop_log` of ``params``. A closed-loop
        ``robotadapt run`` log with ``estimate_<name>`` columns also adds the row
        ``"estimates at log end"`` (the last estimates: what adaptation ends at).
    params : mapping
        The plant's SAM parameters (for the open-loop data and the plant's gravity force).
    n_bins : int
        Bins of ``x`` for the residual curve.
    **fit_options
        Passed to :func:`robotadapt.identify.fit`.

    Returns
    -------
    MismatchStudy
    """
    from ..study.sam_terms import augmented_simple_model, sam_gravity_parameter

    data = open_loop_log(params) if log is None else log
    fit_options = {"aliases": SAM_COORDINATES, **fit_options}
    simple = fit(sam.simple_parameter_model(sam.TABLE_4_2_ESTIMATED), data, **fit_options)
    augmented = fit(augmented_simple_model(sam.TABLE_4_2_ESTIMATED), data, **fit_options)
    tables = {"Table 4.1 true": {**_sums(params), "theta_g": sam_gravity_parameter(params)},
              "Table 4.2": _sums(sam.TABLE_4_2_ESTIMATED),
              "identified (simple)": dict(simple.base),
              "identified (augmented)": dict(augmented.base)}
    if log is not None:
        columns = read_columns(log)
        estimates = {name: columns.get(f"estimate_{name}") for name in sam.SIMPLE_PARAMETER_NAMES}
        if all(value is not None for value in estimates.values()):
            last = {name: float(value[-1]) for name, value in estimates.items()}
            tables["estimates at log end"] = _sums(
                {**sam.TABLE_4_1_TRUE, "Izz1": last["Izz1+Iyy2"], "Iyy2": 0.0, "m1": last["m1*Lc1^2"], "Lc1": 1.0,
                 "m2": last["m2"], "m3": last["m3"]})
    # Residuals on the fit's own (prepared) samples, binned over x.
    from ._log import load_log, prepare

    prepared, _ = prepare(load_log(data, simple.model.coordinate_names, SAM_COORDINATES),
                          cutoff=simple.preparation.cutoff_hz, decimate=simple.preparation.decimation)
    q, qd, qdd, tau, _ = prepared
    r_simple = tau[:, 1] - simple.predict_torque(q, qd, qdd)[:, 1]
    r_augmented = tau[:, 1] - augmented.predict_torque(q, qd, qdd)[:, 1]
    edges = np.linspace(np.min(q[:, 1]), np.max(q[:, 1]), n_bins + 1)
    which = np.clip(np.digitize(q[:, 1], edges) - 1, 0, n_bins - 1)
    filled = [k for k in range(n_bins) if np.any(which == k)]
    centres = 0.5 * (edges[:-1] + edges[1:])[filled]
    plant = sam.complex_model(params)
    gravity_x = np.asarray(gravity_vector(plant, np.column_stack([np.zeros(len(filled)), centres])))[:, 1]
    return MismatchStudy(
        simple=simple, augmented=augmented, tables=tables, x_bins=centres,
        residual_x=np.array([np.mean(r_simple[which == k]) for k in filled]),
        residual_x_augmented=np.array([np.mean(r_augmented[which == k]) for k in filled]),
        plant_gravity_x=gravity_x,
        rms_x={"simple": float(np.sqrt(np.mean(r_simple ** 2))), "augmented": float(np.sqrt(np.mean(r_augmented ** 2))),
               "measured": float(np.sqrt(np.mean(tau[:, 1] ** 2)))},
    )
