"""The numbers behind the report's figures: pure functions of runs and models (no matplotlib).

Everything here returns plain NumPy arrays, so the tests can check a figure's data against
independent oracles. Dynamic terms are evaluated with :func:`robotadapt.mvg` under
``jax.vmap`` (:func:`~robotadapt.study.comparison.terms_along`) on an evenly spaced subset of
the samples, with one compiled function per model structure (compilations are cached across
runs and scenarios of the same shape). The model comparison's data (thesis Figure 2.4) is a
study result: :func:`~robotadapt.study.comparison.model_comparison_series`.
"""

from __future__ import annotations

import equinox as eqx
import jax
import numpy as np

from ..dynamics.kinematics import end_effector_position
from ..errors import ConfigError, ModelError
from ..study.comparison import (
    LINE_POINTS,
    MODEL_COMPARISON_KEYS,
    TERM_POINTS,
    model_comparison_series,
    sample_indices,
    terms_along,
)
from ..study.metrics import final_estimates, final_window

COORDINATE_UNITS = {"revolute": ("rad", "rad/s", "rad/s²"), "prismatic": ("m", "m/s", "m/s²")}
"""Units of a coordinate, its rate and its acceleration, by joint kind."""
FORCE_UNITS = {"revolute": "N m", "prismatic": "N"}
"""Unit of the generalized force (and of ``V_i``, ``G_i``) of a coordinate, by joint kind."""

__all__ = ["COORDINATE_UNITS", "ENVELOPE_WIDTH_S", "FORCE_UNITS", "LINE_POINTS", "MODEL_COMPARISON_KEYS", "TERM_POINTS",
           "check_model_comparison", "coordinate_unit", "error_envelope", "final_estimates",
           "final_window", "inertia_unit", "model_comparison_series",
           "run_cartesian_paths", "run_dynamic_terms", "sample_indices", "terms_along"]


def coordinate_unit(kind: str, order: int = 0) -> str:
    """Unit of a coordinate of joint kind ``kind`` (``order`` 0, 1, 2: position, rate, acceleration).

    Examples
    --------
    >>> coordinate_unit("prismatic"), coordinate_unit("revolute", 2)
    ('m', 'rad/s²')
    """
    if kind not in COORDINATE_UNITS:
        raise ModelError(f"unknown coordinate kind {kind!r}; expected one of {tuple(COORDINATE_UNITS)}")
    return COORDINATE_UNITS[kind][order]


def inertia_unit(kind_i: str, kind_j: str) -> str:
    """Unit of the mass-matrix entry ``M_ij`` between coordinates of kinds ``kind_i`` and ``kind_j``.

    Examples
    --------
    >>> inertia_unit("revolute", "revolute"), inertia_unit("prismatic", "prismatic"), inertia_unit("revolute", "prismatic")
    ('kg m²', 'kg', 'kg m')
    """
    for kind in (kind_i, kind_j):
        coordinate_unit(kind)
    revolute = (kind_i, kind_j).count("revolute")
    return ("kg", "kg m", "kg m²")[revolute]

@eqx.filter_jit
def _batched_end_effector(model, q):
    return end_effector_position(model, q)


ENVELOPE_WIDTH_S = 0.2
"""Width (s) of the centred window of the error envelopes drawn on a log scale (:func:`error_envelope`)."""


def error_envelope(t, error, width: float = ENVELOPE_WIDTH_S) -> np.ndarray:
    """The running maximum of ``|error|`` over a centred window of ``width`` seconds, per column.

    On a log axis ``|e|`` itself dives towards zero at every sign change; its envelope shows the
    error's size, which is what an error ratio compares.

    Parameters
    ----------
    t : (N,) s, evenly spaced
    error : (N,) or (N, n)
    width : float
        Window width (s); a window of fewer than two samples returns ``|error|``.

    Returns
    -------
    numpy.ndarray
        The shape of ``error``.

    Examples
    --------
    >>> error_envelope([0.0, 0.1, 0.2, 0.3, 0.4], [0.0, -2.0, 0.5, 0.1, 0.0], width=0.2).tolist()
    [2.0, 2.0, 2.0, 0.5, 0.1]
    """
    t = np.asarray(t, dtype=float)
    magnitude = np.abs(np.asarray(error, dtype=float))
    if t.size < 2:
        return magnitude
    size = int(round(width / float(t[1] - t[0]))) + 1
    if size < 2:
        return magnitude
    from scipy.ndimage import maximum_filter1d  # here: scipy costs the report's data functions a second to import

    return maximum_filter1d(magnitude, size=size, axis=0, mode="nearest")


def check_model_comparison(series, scenario: str = "") -> None:
    """Raise :class:`ConfigError` unless ``series`` has the keys and shapes of :func:`model_comparison_series`."""
    where = f"scenario {scenario!r}: " if scenario else ""
    if not isinstance(series, dict):
        raise ConfigError(f"{where}extras['model_comparison'] must be the dict returned by "
                          f"robotadapt.report.model_comparison_series, got {type(series).__name__}")
    missing = [key for key in MODEL_COMPARISON_KEYS if key not in series]
    if missing:
        raise ConfigError(f"{where}extras['model_comparison'] lacks {missing}; build it with "
                          f"robotadapt.report.model_comparison_series(simple_model, complex_model, reference)")
    k, n = np.shape(series["t"])[0], len(series["coordinate_kinds"])
    expected = {"M": (k, n, n), "V": (k, n), "G": (k, n)}
    for model in ("simple", "complex"):
        for term, shape in expected.items():
            got = np.shape(series[model].get(term)) if isinstance(series[model], dict) else None
            if got != shape:
                raise ConfigError(f"{where}extras['model_comparison'][{model!r}][{term!r}] must have shape "
                                  f"{shape}, got {got}")


def run_dynamic_terms(run, points: int = TERM_POINTS) -> dict:
    """The controller's model at its estimate against the plant at its scheduled parameters, along a run.

    The data of thesis Figures 4.4, 4.8, 4.9, 4.12 and 4.15: at each evaluated sample ``t_k``
    the controller's ``M, V, G`` are ``mvg(controller.model, q_k, qd_k, params=estimate_k)``
    and the plant's ``mvg(plant, q_k, qd_k, params=schedule.at(t_k))``, both at the plant's
    true state ``(q_k, qd_k)``.

    Parameters
    ----------
    run : RunRecord
    points : int
        Number of evenly spaced samples evaluated.

    Returns
    -------
    dict
        ``{"t": (K,), "model": {"M", "V", "G"}, "plant": {"M", "V", "G"}}`` (shapes as in
        :func:`terms_along`).
    """
    result = run.result
    index = sample_indices(result.t, points)
    t = np.asarray(result.t, dtype=float)[index]
    q, qd = np.asarray(result.q)[index], np.asarray(result.qd)[index]
    plant_params = np.asarray(jax.vmap(run.schedule.at)(t))
    return {
        "t": t,
        "model": terms_along(run.controller.model, q, qd, np.asarray(result.estimates)[index]),
        "plant": terms_along(run.plant, q, qd, plant_params),
    }


def run_cartesian_paths(run, points: int = LINE_POINTS, event_times=()) -> dict:
    """Desired and actual end-effector positions of a run (thesis Figures 4.1, 4.10, 4.13).

    Positions come from :func:`robotadapt.dynamics.kinematics.end_effector_position` of the
    plant at the desired and the actual coordinates.

    Returns
    -------
    dict
        ``{"t": (K,), "desired": (K, 3), "actual": (K, 3)}`` in s and m (base frame), plus
        ``"events": (E, 3)``, the actual position at the first sample at or after each
        event inside the run (an empty ``(0, 3)`` array when there is none).
    """
    result = run.result
    t_all = np.asarray(result.t, dtype=float)
    index = sample_indices(t_all, points, event_times)
    inside = [int(np.searchsorted(t_all, float(time), side="left")) for time in event_times]
    inside = [k for k in inside if 0 < k < t_all.size]
    actual = np.asarray(_batched_end_effector(run.plant, np.asarray(result.q)[index]))
    desired = np.asarray(_batched_end_effector(run.plant, np.asarray(result.q_desired)[index]))
    events = (np.asarray(_batched_end_effector(run.plant, np.asarray(result.q)[inside])) if inside
              else np.zeros((0, 3)))
    return {"t": t_all[index], "desired": desired, "actual": actual, "events": events}
