"""The thesis's model mismatch, measured: the simple RP model identified from the 3R plant's data.

The controller's model (eq 3.28) is fitted by :func:`robotadapt.identify.fit` to the complex
plant's torques, once as it is and once with the gravity column ``theta_g f_A(x)`` of the
augmented model (:func:`robotadapt.sam.augmented_simple_model`). What the simple
model leaves in its residual on the ``x`` row, binned over ``x``, is the part of the plant
that none of its parameters can absorb; it follows the plant's own gravity force
``G_x(x)`` (from the plant's Newton-Euler recursion), which is why the gravity column is needed.

The data are either a log (a closed-loop thesis run written by ``robotadapt run``) or, by
default, open-loop: the plant's inverse dynamics along a sum of sines in ``(theta1, x)`` with
noise on ``q`` and ``tau``.

:func:`run_mismatch_study` is the runner of the ``mismatch`` study kind of scenario files
(:mod:`robotadapt.sam._mismatch_kind`, the built-in ``thesis-mismatch``): the open-loop fit,
the same fit on the RP plant's own data (the control: no mismatch), and one fit per closed-loop
run of the scenario's controllers, as report sections (:func:`mismatch_sections`).

Also here: what ``robotadapt identify`` needs to know of the SAM's models (through
:data:`robotadapt.registry.IDENTIFICATION_MODELS`): :func:`augmented_nominal_model` (the
augmented model with ``theta_g`` as derived from a parameter set), :func:`nominal_snippet`
(the scenario lines that give a controller the identified sums) and
:func:`write_mismatch_study` (``--mismatch``).
"""

from __future__ import annotations

import dataclasses
import json

import equinox as eqx
import numpy as np

from .._io import write_text_atomic
from ..errors import ConfigError, ModelError
from ..dynamics.terms import gravity_vector, inverse_dynamics
from ..config import AnalysisSpec
from ..config._fields import default_of
from ..identify import FitResult, fit, load_log, prepare, read_columns
from ..study.metrics import final_window
from .. import sam
from ._data import COORDINATES as SAM_COORDINATES  # the log's column names of either model's coordinates
from ._data import GRAVITY_PARAMETER_NAME, SIMPLE_PARAMETER_NAMES
from ._gravity import augmented_simple_model, plant_gravity_parameter, sam_gravity_parameter

SIMPLE_BASE = ("Izz1+Iyy2+m1*Lc1^2", "m2+m3")
"""The simple model's base parameters (eq 2.9's two sums), as :func:`robotadapt.identify.fit` names them."""
STUDY_NAMES = (*SIMPLE_BASE, GRAVITY_PARAMETER_NAME)
"""The quantities the study compares: the two sums and the augmented model's ``theta_g``."""

_inverse_dynamics = eqx.filter_jit(inverse_dynamics)


def _sums(P) -> dict:
    """The two base parameters of the lumped ``P = [Izz1+Iyy2, m1 Lc1^2, m2, m3]`` (eq 3.28)."""
    return {SIMPLE_BASE[0]: float(P[0] + P[1]), SIMPLE_BASE[1]: float(P[2] + P[3])}


def open_loop_log(params=sam.TABLE_4_1_TRUE, *, plant=None, duration: float = 20.0, rate: float = 200.0,
                  x_range=(0.5, 1.9), q_noise: float = 1e-4, tau_noise: float = 1.0, seed: int = 0):
    """A plant's torques along a sum of sines in ``(theta1, x)``, as a log DataFrame.

    ``theta1 = 0.6 sin(2 pi 0.11 t) + 0.3 sin(2 pi 0.37 t + 1)``; ``x`` sweeps ``x_range`` (m)
    with two incommensurate sines (70 % and 30 % of its half-width, 0.07 and 0.23 Hz). Noise:
    Gaussian, ``q_noise`` (rad, m) on ``q`` and ``tau_noise`` (N m, N) on ``tau``.

    Parameters
    ----------
    params : mapping
        SAM parameters of the default plant, :func:`robotadapt.sam.complex_model` of them.
    plant : AbstractModel, optional
        Any model in ``(theta1, x)`` instead (e.g. the scenario's plant, or the RP model).

    Returns
    -------
    pandas.DataFrame
        Columns ``t`` (s), ``q_theta1`` (rad), ``q_x`` (m), ``tau_theta1`` (N m), ``tau_x`` (N),
        ``round(duration * rate)`` rows.

    Raises
    ------
    ConfigError
        If ``x_range`` leaves the plant's valid region (its reach).

    Examples
    --------
    >>> log = open_loop_log(duration=1.0, rate=10.0)
    >>> log.shape, sorted(log.columns)
    ((10, 5), ['q_theta1', 'q_x', 't', 'tau_theta1', 'tau_x'])
    """
    plant = sam.complex_model(params) if plant is None else plant
    return open_loop_data(plant, (), duration=duration, rate=rate, x_range=x_range, q_noise=q_noise,
                          tau_noise=tau_noise, seed=seed)[0]


def open_loop_data(plant, gravity_at, *, duration: float = 20.0, rate: float = 200.0, x_range=(0.5, 1.9),
                   q_noise: float = 1e-4, tau_noise: float = 1.0, seed: int = 0):
    """:func:`open_loop_log` of ``plant`` and its gravity force on ``x`` at the reaches ``gravity_at``.

    Both come from one evaluation of the plant's inverse dynamics (``G(q) = tau(q, 0, 0)`` at
    ``theta1 = 0``, rows appended to the excitation's), so a constrained plant is traced once.

    Parameters
    ----------
    plant : AbstractModel
        In ``(theta1, x)``.
    gravity_at : array_like, shape (K,)
        Reaches ``x`` (m).
    duration, rate, x_range, q_noise, tau_noise, seed
        As for :func:`open_loop_log`.

    Returns
    -------
    log : pandas.DataFrame
    gravity_x : numpy.ndarray, shape (K,)
        ``G_x`` (N) of the plant at ``gravity_at``.
    """
    import pandas as pd

    t = np.arange(int(round(duration * rate))) / rate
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
    margin = np.asarray(plant.validity_margin(q))
    if np.any(margin <= 0.0):
        bad = q[np.argmin(margin), 1]
        raise ConfigError(f"the open-loop excitation's x_range {list(x_range)} m leaves the plant's reach "
                          f"(x = {bad:.4g} m is outside its valid region); narrow mismatch.x_range")
    gravity_at = np.asarray(gravity_at, dtype=float).reshape(-1)
    still = np.column_stack([np.zeros(gravity_at.size), gravity_at])
    rest = np.zeros_like(still)
    tau_all = np.asarray(_inverse_dynamics(plant, np.vstack([q, still]), np.vstack([qd, rest]),
                                           np.vstack([qdd, rest])))
    tau = tau_all[:t.size]
    rng = np.random.default_rng(seed)
    columns = {"t": t}
    for j, name in enumerate(SAM_COORDINATES):
        columns[f"q_{name}"] = q[:, j] + rng.normal(0.0, q_noise, t.size)
        columns[f"tau_{name}"] = tau[:, j] + rng.normal(0.0, tau_noise, t.size)
    return pd.DataFrame(columns), tau_all[t.size:, 1]


@dataclasses.dataclass(frozen=True)
class MismatchStudy:
    """The simple and augmented models identified from one data set of a plant.

    Attributes
    ----------
    simple, augmented : FitResult
    tables : dict
        ``{"Table 4.1 true", "Table 4.2", "identified (simple)", "identified (augmented)",
        ["estimates at log end"]}`` -> ``{base name: value}`` (the two sums of eq 3.28, and ``theta_g``).
    x_bins : numpy.ndarray, shape (n_bins,)
        Bin centres of ``x`` (m) (bins without samples left out).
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
        lines = ["| source | " + " | ".join(STUDY_NAMES) + " |", "|---" * (len(STUDY_NAMES) + 1) + "|"]
        for source, values in self.tables.items():
            lines.append(f"| {source} | " + " | ".join(f"{values[n]:.4g}" if n in values else "" for n in STUDY_NAMES)
                         + " |")
        lines += ["", f"RMS force on x: measured {self.rms_x['measured']:.4g} N, residual of the simple model "
                      f"{self.rms_x['simple']:.4g} N, with the gravity column {self.rms_x['augmented']:.4g} N."]
        return "\n".join(lines) + "\n"

    def curves(self) -> dict:
        """The residual curves as JSON-ready lists: ``x_m``, ``simple_N``, ``augmented_N``, ``plant_gravity_N``."""
        return {"x_m": self.x_bins.tolist(), "simple_N": self.residual_x.tolist(),
                "augmented_N": self.residual_x_augmented.tolist(), "plant_gravity_N": self.plant_gravity_x.tolist()}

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


def _final_estimates(columns, window: float) -> dict | None:
    """The sums (and ``theta_g``) of an adaptive log's final estimates: ``estimate_<name>`` averaged over its last
    ``window`` seconds (:func:`robotadapt.study.metrics.final_window`, as the claims and the report); None without them."""
    estimates = {name: columns.get(f"estimate_{name}") for name in SIMPLE_PARAMETER_NAMES}
    if any(value is None for value in estimates.values()):
        return None
    mask = final_window(np.asarray(columns["t"], dtype=float), window)
    final = _sums([float(np.mean(np.asarray(estimates[name], dtype=float)[mask])) for name in SIMPLE_PARAMETER_NAMES])
    gravity = columns.get(f"estimate_{GRAVITY_PARAMETER_NAME}")
    if gravity is not None:
        final[GRAVITY_PARAMETER_NAME] = float(np.mean(np.asarray(gravity, dtype=float)[mask]))
    return final


def mismatch_study(log=None, *, params=sam.TABLE_4_1_TRUE, plant=None, augmented=None, true_gravity=None,
                   n_bins: int = 12, edges=None, gravity_x=None, **fit_options) -> MismatchStudy:
    """Identify the SAM simple model (and its augmented form) from the complex plant's data.

    Parameters
    ----------
    log : path or DataFrame, optional
        Plant data in ``(theta1, x)``; default :func:`open_loop_log` of ``plant``. A closed-loop
        ``robotadapt run`` log with ``estimate_<name>`` columns also adds the row
        ``"estimates at log end"`` (the estimates averaged over the last ``analysis.payload_window``: what
        adaptation ends at).
    params : mapping
        The plant's SAM parameters (the "Table 4.1 true" row).
    plant : AbstractModel, optional
        The plant (its gravity force ``G_x`` is the reference curve); default
        :func:`robotadapt.sam.complex_model` of ``params``.
    augmented : AugmentedModel, optional
        The augmented model fitted; default :func:`robotadapt.sam.augmented_simple_model` of
        Table 4.2 (the default plant's ``R``, ``Z`` and branch).
    true_gravity : float, optional
        The plant's ``theta_g`` (kg m) for the "Table 4.1 true" row; default
        :func:`robotadapt.sam.sam_gravity_parameter` of ``params``.
    n_bins : int
        Bins of ``x`` for the residual curve, evenly over the data's range of ``x``.
    edges, gravity_x : array_like, optional
        Given bin edges (m, shape ``(n_bins + 1,)``, spanning the data) and the plant's gravity
        force on ``x`` at their centres (N, ``(n_bins,)``) instead (:func:`run_mismatch_study`
        evaluates the plant once for all its data sets).
    **fit_options
        Passed to :func:`robotadapt.identify.fit`.

    Returns
    -------
    MismatchStudy
    """
    plant = sam.complex_model(params) if plant is None else plant
    data = open_loop_log(params, plant=plant) if log is None else log
    fit_options = {"aliases": SAM_COORDINATES, **fit_options}
    simple = fit(sam.simple_parameter_model(sam.TABLE_4_2_ESTIMATED), data, **fit_options)
    augmented = fit(augmented_simple_model(sam.TABLE_4_2_ESTIMATED) if augmented is None else augmented, data,
                    **fit_options)
    true_gravity = sam_gravity_parameter(params) if true_gravity is None else float(true_gravity)
    tables = {"Table 4.1 true": {**_sums(sam.simple_parameters(params)), GRAVITY_PARAMETER_NAME: true_gravity},
              "Table 4.2": _sums(sam.simple_parameters(sam.TABLE_4_2_ESTIMATED)),
              "identified (simple)": dict(simple.base),
              "identified (augmented)": dict(augmented.base)}
    if log is not None:
        last = _final_estimates(read_columns(log), default_of(AnalysisSpec, "payload_window"))
        if last is not None:
            tables["estimates at log end"] = last
    # Residuals on the fit's own (prepared) samples, binned over x.
    prepared, _ = prepare(load_log(data, simple.model.coordinate_names, SAM_COORDINATES),
                          cutoff=simple.preparation.cutoff_hz, decimate=simple.preparation.decimation)
    q, qd, qdd, tau, _ = prepared
    r_simple = tau[:, 1] - simple.predict_torque(q, qd, qdd)[:, 1]
    r_augmented = tau[:, 1] - augmented.predict_torque(q, qd, qdd)[:, 1]
    if edges is None:
        edges = np.linspace(np.min(q[:, 1]), np.max(q[:, 1]), n_bins + 1)
        centres = 0.5 * (edges[:-1] + edges[1:])
        gravity_x = np.asarray(gravity_vector(plant, np.column_stack([np.zeros(n_bins), centres])))[:, 1]
    edges, gravity_x = np.asarray(edges, dtype=float), np.asarray(gravity_x, dtype=float)
    n_bins = edges.size - 1
    if gravity_x.shape != (n_bins,) or np.min(q[:, 1]) < edges[0] or np.max(q[:, 1]) > edges[-1]:
        raise ModelError(f"edges must span the data's x ({np.min(q[:, 1]):.4g} to {np.max(q[:, 1]):.4g} m, got "
                         f"{edges[0]:.4g} to {edges[-1]:.4g}) with one gravity value per bin "
                         f"({n_bins}, got {gravity_x.shape})")
    which = np.clip(np.digitize(q[:, 1], edges) - 1, 0, n_bins - 1)
    filled = [k for k in range(n_bins) if np.any(which == k)]
    return MismatchStudy(
        simple=simple, augmented=augmented, tables=tables, x_bins=0.5 * (edges[:-1] + edges[1:])[filled],
        residual_x=np.array([np.mean(r_simple[which == k]) for k in filled]),
        residual_x_augmented=np.array([np.mean(r_augmented[which == k]) for k in filled]),
        plant_gravity_x=gravity_x[filled],
        rms_x={"simple": float(np.sqrt(np.mean(r_simple ** 2))), "augmented": float(np.sqrt(np.mean(r_augmented ** 2))),
               "measured": float(np.sqrt(np.mean(tau[:, 1] ** 2)))},
    )


def augmented_nominal_model(params=None):
    """The augmented simple model with its nominal ``theta_g`` as derived from ``params``.

    Parameters
    ----------
    params : mapping, optional
        SAM parameters (default Table 4.1 "Estimated", as :func:`robotadapt.sam.augmented_simple_model`).

    Returns
    -------
    AugmentedModel
        :func:`robotadapt.sam.augmented_simple_model` of ``params`` with ``gravity_nominal =``
        :func:`robotadapt.sam.sam_gravity_parameter` of ``params`` (kg m).

    Examples
    --------
    >>> import robotadapt as ra
    >>> model = augmented_nominal_model(ra.sam.TABLE_4_2_ESTIMATED)
    >>> round(float(model.parameters[-1]), 3)   # theta_g = m1 Lc1 + m2 (R - Lc2) = 54 + 30
    84.0
    """
    params = sam.TABLE_4_1_ESTIMATED if params is None else params
    return augmented_simple_model(params, gravity_nominal=sam_gravity_parameter(params))


def nominal_snippet(result, log, model_name: str, parameters) -> str | None:
    """TOML lines giving a scenario's simple (or augmented) controller model the identified sums.

    Parameters
    ----------
    result : robotadapt.identify.FitResult
        A fit of the simple model (``Izz1+Iyy2+m1*Lc1^2``, ``m2+m3`` and, augmented, ``theta_g``).
    log : str
        The log's name, for the comment line.
    model_name : str
        The ``robotadapt identify --model`` name, for the comment lines.
    parameters : str
        The parameter set (:data:`robotadapt.registry.PARAMETER_SETS`) the other values come
        from, e.g. ``"table-4.2-estimated"``.

    Returns
    -------
    str or None
        ``parameter_set = ...``, ``gravity_nominal`` (augmented fits) and the
        ``[controllers.parameters]`` table in which ``Izz1`` and ``m2`` carry the identified
        sums (the rest of the set kept); None for a fit of another model.
    """
    from ..registry import PARAMETER_SETS

    if tuple(result.base_parameters.names[:2]) != SIMPLE_BASE:
        return None
    inertia, mass = result.base[SIMPLE_BASE[0]], result.base[SIMPLE_BASE[1]]
    table = PARAMETER_SETS.load(parameters)
    izz1 = inertia - table["Iyy2"] - table["m1"] * table["Lc1"] ** 2
    m2 = mass - table["m3"]
    lines = [
        f"# robotadapt identify --model {model_name} --data {log}",
        f"# Identified base parameters: Izz1+Iyy2+m1*Lc1^2 = {inertia:.6g} kg m^2 (+- {result.std_error[SIMPLE_BASE[0]]:.3g}),",
        f"# m2+m3 = {mass:.6g} kg (+- {result.std_error[SIMPLE_BASE[1]]:.3g}). Only these sums act on the simple model, so the",
        f"# other {parameters} values are kept and Izz1 and m2 carry the identified sums.",
        f"# Paste into a [[controllers]] table (model = \"{model_name}\").",
        f'parameter_set = "{parameters}"',
        *([f"gravity_nominal = {result.base['theta_g']!r}"] if "theta_g" in result.base else []),
        "[controllers.parameters]",
        f"Izz1 = {izz1!r}",
        f"m2 = {m2!r}",
    ]
    if izz1 < 0.0 or m2 < 0.0:
        lines.insert(4, f"# WARNING: a negative value: the identified sum is below the fixed part of {parameters}; "
                        "lower Iyy2, m1 Lc1^2 or m3 instead")
    return "\n".join(lines) + "\n"


def write_mismatch_study(log, out) -> str:
    """:func:`mismatch_study` of ``log`` written into ``out``: ``mismatch.md``, ``mismatch.json``, ``mismatch.png``.

    Parameters
    ----------
    log : path or None
        Plant data (see :func:`mismatch_study`); None for open-loop data of the complex plant.
    out : pathlib.Path
        Output directory (created); each file is written atomically.

    Returns
    -------
    str
        The Markdown table, for the terminal.
    """
    study = mismatch_study(log)
    source = "open-loop data of the complex plant" if log is None else f"the log {log}"
    write_text_atomic(out / "mismatch.md", f"# The SAM's model mismatch, identified from {source}\n\n"
                      + study.to_markdown() + "\n![residual force on x](mismatch.png)\n")
    document = {"source": source, "tables": study.tables, "rms_x_N": study.rms_x,
                "x_bins_m": study.x_bins.tolist(), "residual_x_N": study.residual_x.tolist(),
                "residual_x_augmented_N": study.residual_x_augmented.tolist(),
                "plant_gravity_x_N": study.plant_gravity_x.tolist()}
    write_text_atomic(out / "mismatch.json", json.dumps(document, indent=2) + "\n")
    study.plot(out / "mismatch.png")
    return study.to_markdown()


# -- the ``mismatch`` study kind ------------------------------------------------------------

OPEN_LOOP = "open loop, 3R plant"
CONTROL = "open loop, RP plant (no mismatch)"
"""Names of the study's two open-loop data sets; the closed-loop ones are named by their runs."""


def _value(fit_result: FitResult, name: str) -> str:
    if name not in fit_result.base:
        return "-"
    return f"{fit_result.base[name]:.5g} ± {fit_result.std_error[name]:.2g}"


def _z(fit_result: FitResult, name: str, true: float) -> float:
    """Standard errors between an identified base parameter and its "true" value."""
    return (fit_result.base[name] - true) / fit_result.std_error[name]


def _parameter_rows(true: dict, nominal: dict, studies: dict, final: dict) -> list:
    rows = [("Table 4.1 true (eq 3.28 mapping)", "-", *(f"{true[n]:.5g}" for n in STUDY_NAMES), "-"),
            ("Table 4.2 (thesis's estimates)", "-", *(f"{nominal[n]:.5g}" if n in nominal else "-"
                                                      for n in STUDY_NAMES), "-")]
    for source, study in studies.items():
        for label, result, rms in (("simple", study.simple, study.rms_x["simple"]),
                                   ("augmented", study.augmented, study.rms_x["augmented"])):
            rows.append((source, label, *(_value(result, n) for n in STUDY_NAMES), f"{rms:.4g}"))
        if source in final:
            rows.append((source, "adaptation's final estimate",
                         *(f"{final[source][n]:.5g}" if n in final[source] else "-" for n in STUDY_NAMES), "-"))
    return rows


def _panel(source: str, study: MismatchStudy):
    from ..study.sections import StudyLine, StudyPanel

    return StudyPanel(title=source, xlabel="x (m)", ylabel="force on x (N)", lines=(
        StudyLine(study.x_bins, study.residual_x, "residual, simple model", style="points"),
        StudyLine(study.x_bins, study.residual_x_augmented, "residual, with gravity column", style="points"),
        StudyLine(study.x_bins, study.plant_gravity_x, "plant gravity force G_x(x)", style="dashed")),
        hlines=((0.0, ""),))


def _correlation(study: MismatchStudy) -> float | None:
    """Correlation of the simple model's binned residual with ``G_x``; None where the plant has no gravity on x."""
    if study.x_bins.size < 2 or np.max(np.abs(study.plant_gravity_x)) < 1e-9 * max(study.rms_x["measured"], 1.0):
        return None
    return float(np.corrcoef(study.residual_x, study.plant_gravity_x)[0, 1])


def _text(value, digits: str = ".4f") -> str:
    return "-" if value is None else format(value, digits)


def _span(values, unit: str) -> str:
    return f"{min(values):.4g} to {max(values):.4g} {unit}"


def _gravity_text(study: MismatchStudy, true: dict) -> str:
    """The paragraph on the residual force on x of the open-loop fits."""
    rms, theta = study.rms_x, _value(study.augmented, GRAVITY_PARAMETER_NAME)
    plant = f"the plant's {true[GRAVITY_PARAMETER_NAME]:.5g}"
    correlation = _correlation(study)
    if correlation is None:
        return (f"The plant has no gravity force on x (balanced): the simple model's residual there is "
                f"{rms['simple']:.4g} N RMS of {rms['measured']:.4g} N measured, and the gravity column finds "
                f"theta_g = {theta} kg m ({plant}).")
    return (f"No parameter of the simple model absorbs the plant's gravity force on x: its residual there is "
            f"{rms['simple']:.4g} N RMS of {rms['measured']:.4g} N measured and, binned over x, follows G_x(x) "
            f"(correlation {correlation:.4f}). With the gravity column the residual falls to {rms['augmented']:.3g} "
            f"N RMS and theta_g = {theta} kg m ({plant}): the reason the augmented model is needed.")


def _closed_loop_text(studies: dict, true: dict, final: dict) -> str:
    """The paragraph on the closed-loop fits and the adaptive estimates (empty without closed-loop runs)."""
    closed = {source: study for source, study in studies.items() if source not in (OPEN_LOOP, CONTROL)}
    if not closed:
        return ""
    inertia = [s.simple.base[SIMPLE_BASE[0]] for s in closed.values()]
    mass = [s.simple.base[SIMPLE_BASE[1]] for s in closed.values()]
    largest = max(s.simple.std_error[n] for s in closed.values() for n in SIMPLE_BASE)
    theta = [s.augmented.base[GRAVITY_PARAMETER_NAME] for s in closed.values()]
    text = (f"From the closed-loop logs ({', '.join(closed)}) the simple model's sums range over "
            f"{_span(inertia, 'kg m^2')} and {_span(mass, 'kg')} (standard errors up to {largest:.2g}): one "
            "controller along one reference excites little, and with a mismatch the fit spreads the unmodelled "
            f"force over whatever the motion excites. The augmented fit's theta_g lies in {_span(theta, 'kg m')} "
            f"(the plant's {true[GRAVITY_PARAMETER_NAME]:.5g}).")
    for source, values in final.items():
        shown = ", ".join(f"{name} = {values[name]:.4g}" for name in STUDY_NAMES if name in values)
        text += f" The adaptive run {source} ends at {shown}."
    if final:
        text += (" Adaptation under a mismatch need not end at any least-squares fit: the law only drives the "
                 "tracking error to zero, and its estimates stop where the projection bounds or the excitation "
                 "leave them.")
    return text


def mismatch_sections(studies: dict, true: dict, final: dict, options, failed=()) -> list:
    """The report sections of the mismatch study: the parameter table, the residual figure and their reading.

    Parameters
    ----------
    studies : dict
        Data-set name -> :class:`MismatchStudy` (:data:`OPEN_LOOP` and :data:`CONTROL` first,
        then one per closed-loop run).
    true : dict
        The plant's sums (Table 4.1 through eq 3.28) and ``theta_g`` (kg m^2, kg, kg m).
    final : dict
        Run name -> the adaptive estimate's final sums (and ``theta_g``).
    options : MismatchFields
        The ``[mismatch]`` table (for the text).
    failed : sequence of str
        Closed-loop runs that did not complete (no fit).

    Returns
    -------
    list of robotadapt.study.sections.StudySection
    """
    from ..study.sections import StudyFigure, StudySection, StudyTable

    nominal = _sums(sam.simple_parameters(sam.TABLE_4_2_ESTIMATED))
    units = {SIMPLE_BASE[0]: "kg m^2", SIMPLE_BASE[1]: "kg", GRAVITY_PARAMETER_NAME: "kg m"}
    parameters = StudyTable(
        caption="Base parameters of the simple model (eq 3.28) and of its augmented form (gravity column "
                "theta_g f_A(x)), identified by weighted least squares from each data set (value ± standard "
                "error), against Table 4.1's true values mapped by eq 3.28, Table 4.2 and, for the adaptive runs, "
                "the estimate adaptation ends at; last column: RMS of the fit's residual force on x",
        headers=("data", "model", *(f"{n} ({units[n]})" for n in STUDY_NAMES), "RMS residual on x (N)"),
        rows=_parameter_rows(true, nominal, studies, final))
    forces = StudyTable(
        caption="Force on x: RMS measured, RMS residual of each fit, and the correlation of the simple model's "
                "binned residual with the plant's gravity force G_x(x)",
        headers=("data", "measured (N)", "simple model (N)", "with gravity column (N)", "correlation with G_x"),
        rows=tuple((source, f"{s.rms_x['measured']:.4g}", f"{s.rms_x['simple']:.4g}", f"{s.rms_x['augmented']:.4g}",
                    _text(_correlation(s))) for source, s in studies.items()))
    shown = {source: study for source, study in studies.items() if source != CONTROL}
    figure = StudyFigure(
        stem="mismatch-residual",
        caption="Residual force on x of the simple model identified from the plant's data, binned over x (mean "
                "per bin), with and without the gravity column, against the plant's own gravity force G_x(x) "
                "(Newton-Euler). No parameter of the simple model absorbs G_x; the gravity column does.",
        panels=tuple(_panel(source, study) for source, study in shown.items()), columns=2)
    open_loop, control = studies[OPEN_LOOP], studies[CONTROL]
    z_control = [abs(_z(control.simple, n, true[n])) for n in SIMPLE_BASE]
    z_open = [_z(open_loop.simple, n, true[n]) for n in SIMPLE_BASE]
    paragraphs = [
        "The thesis's controllers use the simple RP model (eq 3.28) on a plant that is the 3R arm held at fixed "
        "height. Here the simple model's two base parameters (Izz1+Iyy2+m1 Lc1^2 and m2+m3, eq 2.9), and those of "
        "its augmented form with the gravity column theta_g f_A(x), are identified by robotadapt.identify.fit "
        f"(weighted least squares) from the plant's data: open loop (its inverse dynamics along sines, x in "
        f"[{options.x_range[0]:g}, {options.x_range[1]:g}] m, {options.duration:g} s at {options.rate:g} Hz, "
        f"Gaussian noise of {options.q_noise:g} rad or m on q and {options.tau_noise:g} N m or N on tau), the RP "
        "plant's own open-loop data with the same Table 4.1 values (the control: no mismatch), and the closed-loop "
        "log of each controller run on the scenario's reference.",
        f"On the RP plant the same identification returns Table 4.1's sums within {max(z_control):.2g} standard "
        f"errors. On the 3R plant it returns {open_loop.simple.base[SIMPLE_BASE[0]]:.4g} kg m^2 and "
        f"{open_loop.simple.base[SIMPLE_BASE[1]]:.4g} kg, {z_open[0]:+.3g} and {z_open[1]:+.3g} standard errors "
        "from Table 4.1 through eq 3.28" + (": the difference is the model, not the noise. The best simple model of "
                                             "the 3R arm is not the one whose parameters are the arm's."
                                             if min(abs(z) for z in z_open) > 3.0 else "."),
        _gravity_text(open_loop, true),
    ]
    closed_text = _closed_loop_text(studies, true, final)
    if closed_text:
        paragraphs.append(closed_text)
    if failed:
        paragraphs.append(f"Runs that did not complete (no fit): {', '.join(failed)}.")
    return [StudySection(title="The thesis's model mismatch, identified", paragraphs=tuple(paragraphs),
                         tables=(parameters, forces), figures=(figure,))]


def _summary(studies: dict, true: dict, final: dict) -> dict:
    """``metrics.json``'s summary of the study (JSON-ready)."""
    out = {"true": true, "table_4_2": _sums(sam.simple_parameters(sam.TABLE_4_2_ESTIMATED)), "data": {}}
    for source, study in studies.items():
        entry = {model: {"base": dict(result.base), "std_error": dict(result.std_error),
                         "condition_number": result.condition_number, "samples": result.n_samples}
                 for model, result in (("simple", study.simple), ("augmented", study.augmented))}
        entry.update(rms_x_N=study.rms_x, correlation_with_gravity=_correlation(study), residual_curves=study.curves())
        if source in final:
            entry["final_estimates"] = final[source]
        out["data"][source] = entry
    return out


def run_mismatch_study(scenario, reference, *, progress=None, step: int = 0, total: int | None = None, log=None):
    """The ``mismatch`` study kind's runner: open-loop and closed-loop fits, as report sections.

    Parameters
    ----------
    scenario : robotadapt.config.Scenario
        ``kind = "mismatch"``: a ``sam-complex`` plant, its ``[mismatch]`` options
        (:class:`robotadapt.sam._mismatch_kind.MismatchFields`) and optionally controllers, each
        run on the reference as in a simulation scenario and its log fitted.
    reference : Trajectory
        The scenario's reference (for the output record).
    progress, step, total, log
        As for :func:`robotadapt.study.run.run_scenario`.

    Returns
    -------
    robotadapt.study.records.ScenarioOutput
        No runs; ``extras["sections"]`` (:func:`mismatch_sections`) and ``extras["summary"]``:
        ``true``, ``table_4_2`` and per data set the fits (base parameters, standard errors),
        RMS forces on ``x``, the residual curves and the adaptive runs' final estimates.
    """
    import pandas as pd

    from ..config.schema import SIMULATION_KIND
    from ..sim.export import timeseries_columns
    from ..study.build import build_plant
    from ..study.records import ScenarioOutput
    from ..study.run import run_scenario
    from ._mismatch_kind import MISMATCH

    options, spec = scenario.study, scenario.plant
    total = MISMATCH.run_count(scenario) if total is None else total
    params = dict(spec.parameters)
    plant = build_plant(scenario)
    adaptive = {controller.name for controller in scenario.controllers if controller.adaptation is not None}
    logs, failed = {}, []
    if scenario.controllers:
        def each_run(done, of, label):  # the runs' steps; the fits step follows instead of their "done"
            if done < step + len(scenario.controllers):
                progress(done, of, label)

        closed = run_scenario(dataclasses.replace(scenario, kind=SIMULATION_KIND, study=None),
                              progress=each_run if progress else None, step=step, total=total, log=log)
        for name, record in closed.runs.items():
            if record.result.ok:
                logs[name] = timeseries_columns(record.result)
            else:
                failed.append(name)
    if progress:
        progress(step + len(scenario.controllers), total, f"{scenario.name}: fits")
    # Common bins over every data set's x (1 % margin), and the plant evaluated once for all of them.
    low = min([options.x_range[0], *(float(np.min(c["q_x"])) for c in logs.values())])
    high = max([options.x_range[1], *(float(np.max(c["q_x"])) for c in logs.values())])
    margin = 0.01 * (high - low)
    edges = np.linspace(low - margin, high + margin, options.bins + 1)
    centres = 0.5 * (edges[:-1] + edges[1:])
    excitation = {"duration": options.duration, "rate": options.rate, "x_range": options.x_range,
                  "q_noise": options.q_noise, "tau_noise": options.tau_noise, "seed": options.seed}
    data, gravity_x = open_loop_data(plant, centres, **excitation)
    true_gravity = plant_gravity_parameter(spec)
    common = {"params": params, "plant": plant, "true_gravity": true_gravity, "edges": edges, "gravity_x": gravity_x,
              "augmented": augmented_simple_model(sam.TABLE_4_2_ESTIMATED, R=spec.R, Z=spec.Z, branch=spec.branch,
                                                  g=spec.g)}
    studies = {OPEN_LOOP: mismatch_study(data, **common)}
    rp_plant = sam.simple_parameter_model(params, L2=spec.Z)
    rp_data, rp_gravity = open_loop_data(rp_plant, centres, **excitation)
    studies[CONTROL] = mismatch_study(rp_data, **{**common, "plant": rp_plant, "true_gravity": 0.0,
                                                  "gravity_x": rp_gravity})
    final = {}
    for name, columns in logs.items():
        studies[name] = mismatch_study(pd.DataFrame(columns), **common)
        last = _final_estimates(columns, scenario.analysis.payload_window) if name in adaptive else None
        if last is not None:
            final[name] = last
    true = {**_sums(sam.simple_parameters(params)), GRAVITY_PARAMETER_NAME: true_gravity}
    if log:
        study = studies[OPEN_LOOP]
        log(f"{scenario.name}: open loop: residual on x {study.rms_x['simple']:.4g} N RMS (simple), "
            f"{study.rms_x['augmented']:.4g} N (with the gravity column)")
    if progress:
        progress(step + MISMATCH.run_count(scenario), total, f"{scenario.name}: done")
    return ScenarioOutput(name=scenario.name, description=scenario.description, config=scenario.to_dict(),
                          reference=reference, runs={}, events=[], claims=[],
                          extras={"sections": mismatch_sections(studies, true, final, options, failed),
                                  "summary": _summary(studies, true, final)})
