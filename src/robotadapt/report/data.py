"""The numbers behind the report's figures: pure functions of runs and models (no matplotlib).

Everything here returns plain NumPy arrays, so the runner can compute a figure's data (e.g.
:func:`model_comparison_series` for thesis Figure 2.4) without importing matplotlib, and the
tests can check the data against independent oracles. Dynamic terms are evaluated with
:func:`robotadapt.mvg` under ``jax.vmap`` on an evenly spaced subset of the samples, with
one compiled function per model structure (compilations are cached across runs and
scenarios of the same shape).
"""

from __future__ import annotations

import equinox as eqx
import jax
import numpy as np

from ..dynamics.kinematics import end_effector_position
from ..dynamics.terms import mvg
from ..errors import ConfigError, ModelError

LINE_POINTS = 2000
"""Most samples (plus two per event) drawn per time-series line; longer series are subsampled."""
TERM_POINTS = 500
"""Samples at which dynamic terms (``M, V, G``) are evaluated for a figure (Figures 2.4, 4.4, ...)."""

COORDINATE_UNITS = {"revolute": ("rad", "rad/s", "rad/s²"), "prismatic": ("m", "m/s", "m/s²")}
"""Units of a coordinate, its rate and its acceleration, by joint kind."""
FORCE_UNITS = {"revolute": "N m", "prismatic": "N"}
"""Unit of the generalized force (and of ``V_i``, ``G_i``) of a coordinate, by joint kind."""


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


def sample_indices(t, max_points: int = LINE_POINTS, event_times=()) -> np.ndarray:
    """Indices of an evenly spaced subset of the samples ``t``, keeping both sides of every event.

    Parameters
    ----------
    t : array_like, shape (N,)
        Sample times (s), increasing.
    max_points : int
        Number of evenly spaced samples (the first and last included); all ``N`` if fewer.
    event_times : sequence of float
        For each event inside the run, the last sample before it and the first at or after
        it are added, so a step stays a step after subsampling.

    Returns
    -------
    numpy.ndarray of int, shape (K,)
        Sorted, unique; ``K <= max_points + 2 * len(event_times)``.

    Examples
    --------
    >>> sample_indices([0.0, 0.1, 0.2, 0.3, 0.4, 0.5], 3, event_times=[0.25]).tolist()
    [0, 2, 3, 5]
    """
    t = np.asarray(t, dtype=float)
    if t.ndim != 1 or t.size == 0:
        raise ModelError(f"t must be a non-empty 1-D array of sample times, got shape {t.shape}")
    if int(max_points) < 2:
        raise ConfigError(f"max_points must be at least 2 (the first and last samples), got {max_points!r}")
    count = min(t.size, int(max_points))
    chosen = [np.round(np.linspace(0, t.size - 1, count)).astype(int)]
    for time in event_times:
        after = int(np.searchsorted(t, float(time), side="left"))
        if 0 < after < t.size:
            chosen.append(np.array([after - 1, after]))
    return np.unique(np.concatenate(chosen))


@eqx.filter_jit
def _batched_mvg(model, q, qd, params):
    return jax.vmap(lambda a, b, p: mvg(model, a, b, params=p))(q, qd, params)


@eqx.filter_jit
def _batched_end_effector(model, q):
    return end_effector_position(model, q)


def terms_along(model, q, qd, params=None) -> dict:
    """``M, V, G`` of ``model`` at a sequence of states, each with its own parameter vector.

    Parameters
    ----------
    model : AbstractModel
    q, qd : array_like, shape (K, n_dof)
    params : array_like, shape (K, n_params) or (n_params,), optional
        Parameters at each state (e.g. an adaptive estimate over time); default the model's.

    Returns
    -------
    dict
        ``{"M": (K, n, n), "V": (K, n), "G": (K, n)}`` as NumPy arrays, SI units.

    Examples
    --------
    >>> import numpy as np, robotadapt as ra
    >>> q = np.stack([np.zeros(5), np.linspace(0.5, 1.5, 5)], axis=-1)
    >>> terms = terms_along(ra.sam.simple_chain(ra.sam.TABLE_4_1_TRUE), q, np.zeros((5, 2)))
    >>> [round(float(m), 6) for m in terms["M"][:, 1, 1]]   # m2 + m3 (eq 2.9)
    [77.7, 77.7, 77.7, 77.7, 77.7]
    """
    q = np.asarray(q, dtype=float)
    qd = np.asarray(qd, dtype=float)
    if q.ndim != 2 or q.shape[1] != model.n_dof or qd.shape != q.shape:
        raise ModelError(f"q and qd must both have shape (K, {model.n_dof}), got {q.shape} and {qd.shape}")
    params = np.asarray(model.parameters if params is None else params, dtype=float)
    params = np.broadcast_to(params, (q.shape[0], params.shape[-1]))
    if params.shape[1] != model.parameters.shape[0]:
        raise ModelError(f"params must have {model.parameters.shape[0]} entries per state for this model "
                         f"{model.parameter_names}, got shape {params.shape}")
    M, V, G = _batched_mvg(model, q, qd, params)
    return {"M": np.asarray(M), "V": np.asarray(V), "G": np.asarray(G)}


def model_comparison_series(simple_model, complex_model, reference, points: int = TERM_POINTS) -> dict:
    """Dynamic terms of two models along one desired trajectory: the data of thesis Figure 2.4.

    Both models are evaluated at their own parameters at the reference's desired ``q, qd``
    (the models must share the coordinates' number and kinds, e.g. the RP model's
    ``(theta1, d2)`` and the constrained 3R model's ``(theta1, x)``).

    Parameters
    ----------
    simple_model, complex_model : AbstractModel
        E.g. :func:`robotadapt.sam.simple_parameter_model` (or ``simple_chain``) and
        :func:`robotadapt.sam.complex_model`.
    reference : Trajectory
        The desired trajectory (``t, q, qd``).
    points : int
        Number of evenly spaced samples evaluated (all if the reference has fewer).

    Returns
    -------
    dict
        What the report expects in ``ScenarioOutput.extras["model_comparison"]``:

        * ``"t"``: (K,) s;
        * ``"q"``, ``"qd"``: (K, n) the states evaluated;
        * ``"simple"``, ``"complex"``: each ``{"M": (K, n, n), "V": (K, n), "G": (K, n)}``;
        * ``"coordinate_names"``: the complex model's names; ``"coordinate_kinds"``: the
          shared kinds (give the units).

    Raises
    ------
    ModelError
        If the models' coordinates differ in number or kind, or the reference has another width.

    Examples
    --------
    >>> import robotadapt as ra
    >>> from robotadapt import reference as rf
    >>> traj = rf.point_to_point([0.0, 1.0], [0.5, 1.5], duration=1.0, dt=0.1)
    >>> series = model_comparison_series(ra.sam.simple_chain(ra.sam.TABLE_4_1_ESTIMATED),
    ...                                  ra.sam.simple_chain(ra.sam.TABLE_4_1_TRUE), traj, points=5)
    >>> series["t"].tolist(), series["simple"]["M"].shape
    ([0.0, 0.2, 0.5, 0.8, 1.0], (5, 2, 2))
    """
    if simple_model.n_dof != complex_model.n_dof or simple_model.coordinate_kinds != complex_model.coordinate_kinds:
        raise ModelError(
            f"the models must share their coordinates' number and kinds to be compared; got "
            f"{simple_model.coordinate_kinds} and {complex_model.coordinate_kinds}"
        )
    q = np.asarray(reference.q, dtype=float)
    if q.ndim != 2 or q.shape[1] != complex_model.n_dof:
        raise ModelError(f"the reference must have shape (N, {complex_model.n_dof}), got {q.shape}")
    index = sample_indices(reference.t, points)
    q, qd = q[index], np.asarray(reference.qd, dtype=float)[index]
    return {
        "t": np.asarray(reference.t, dtype=float)[index],
        "q": q,
        "qd": qd,
        "simple": terms_along(simple_model, q, qd),
        "complex": terms_along(complex_model, q, qd),
        "coordinate_names": tuple(complex_model.coordinate_names),
        "coordinate_kinds": tuple(complex_model.coordinate_kinds),
    }


MODEL_COMPARISON_KEYS = ("t", "q", "qd", "simple", "complex", "coordinate_names", "coordinate_kinds")
"""Keys of :func:`model_comparison_series`'s result (``extras["model_comparison"]``)."""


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
