"""Payload identification: what a pick added to a model, from logs before and after it.

After the pick the forces are ``tau = Y (p + delta) + tau_0`` where ``delta`` is nonzero only
on the parameters the payload changes (a chain's payload link, or e.g. the SAM simple model's
``m3``). Both logs are fitted at once::

    [ W_before      0      ] [beta ]   [tau_before - tau_0]
    [ W_after   D_after    ] [gamma] = [tau_after  - tau_0]

with ``W`` the model's base regressor and ``D`` the base regressor of ``delta`` alone (the
identifiable combinations of the payload's parameters, :func:`base_parameters` of the map
``delta -> p``), by the weighted least squares of :func:`robotadapt.identify.fit` with its
standard errors. The payload's mass, and its centre of mass where its first moments are
identifiable too, follow with first-order uncertainty.

From an adaptive controller's log, :func:`payload_from_estimates` reads the change of a
parameter estimate (``estimate_<name>`` columns) between two time windows.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence

import numpy as np

from ..errors import ConfigError
from ..model.chain import Chain
from ..model.linear import LinearParameterModel
from ._base import BaseParameters, base_parameters
from ._fit import IdentificationError, _offset, _regressor, solve
from ._log import LogError, load_log, prepare, read_columns


@dataclasses.dataclass(frozen=True)
class PayloadResult:
    """The identified change of a model's parameters at a pick.

    Attributes
    ----------
    base, std_error : dict
        Identifiable payload combinations (names from :attr:`base_parameters`) -> estimate, standard error.
    base_parameters : BaseParameters
        Of the payload's parameters alone (``parameter_names``: the payload's parameter names).
    mass, mass_std : float or None
        The payload's mass (kg) where it is identifiable on its own.
    com, com_std : numpy.ndarray or None, shape (3,)
        For a chain link: its centre of mass (m) in the link frame, NaN on the axes whose first
        moment is not identifiable on its own.
    model_base : dict
        The model's base parameters fitted on both logs.
    n_samples : tuple of int
        Samples used before and after.
    """

    base: dict
    std_error: dict
    base_parameters: BaseParameters
    mass: float | None
    mass_std: float | None
    com: np.ndarray | None
    com_std: np.ndarray | None
    model_base: dict
    n_samples: tuple


def _payload_indices(model, parameters):
    names = tuple(model.parameter_names)
    if parameters is None:
        if not isinstance(model, Chain):
            raise ConfigError(f"name the parameters the payload changes (parameters=...) for a "
                              f"{type(model).__name__}; its parameters are {names}")
        return list(range(len(names) - 10, len(names)))
    unknown = [p for p in parameters if p not in names]
    if unknown or not parameters:
        raise ConfigError(f"payload parameters {list(parameters)} must be some of the model's {names}")
    return [names.index(p) for p in parameters]


def _segment(model, log, aliases, cutoff, decimate, derivatives):
    data = load_log(log, tuple(model.coordinate_names), aliases)
    (q, qd, qdd, tau, _), preparation = prepare(data, cutoff=cutoff, decimate=decimate, derivatives=derivatives)
    Y = np.asarray(_regressor(model, q, qd, qdd))
    return Y, tau - np.asarray(_offset(model, q, qd, qdd)), preparation


def payload(model, before, after, *, parameters: Sequence[str] | None = None, weighted: bool = True,
            cutoff: float | None = None, decimate: int | None = None, derivatives: str = "auto",
            aliases: Sequence[str] | None = None, mass_parameter: str | None = None) -> PayloadResult:
    """Identify a payload from logs before and after it was picked up (module docstring).

    Parameters
    ----------
    model : AbstractModel
        The model without the payload (its nominal parameters are only used to build the map).
    before, after : path or pandas.DataFrame
        Logs (see :func:`robotadapt.identify.fit`); :func:`split_log` cuts one log at the pick.
    parameters : sequence of str, optional
        The model parameters the payload changes; default a chain's last link's 10.
    weighted, cutoff, decimate, derivatives, aliases
        As for :func:`robotadapt.identify.fit`; the cut-off chosen for ``before`` is used for ``after``.
    mass_parameter : str, optional
        Which payload parameter is its mass (default: the chain link's ``m``; e.g. ``"m3"`` for
        the SAM simple model). For a chain link the COM follows from ``mx, my, mz``.

    Returns
    -------
    PayloadResult
    """
    indices = _payload_indices(model, parameters)
    names = tuple(model.parameter_names)
    base = base_parameters(model)
    nominal = np.asarray(model.parameters, dtype=float)
    selector = np.zeros((nominal.size, len(indices)))
    selector[indices, range(len(indices))] = 1.0
    delta_model = LinearParameterModel(model, [names[i] for i in indices], np.zeros(len(indices)), selector, nominal)
    delta = base_parameters(delta_model)
    Y_before, y_before, preparation = _segment(model, before, aliases, cutoff, decimate, derivatives)
    Y_after, y_after, _ = _segment(model, after, aliases, preparation.cutoff_hz if cutoff is None else cutoff,
                                   decimate, derivatives)
    W_before, W_after = base.regressor(Y_before), base.regressor(Y_after)
    D_after = delta.regressor(Y_after[..., indices])
    W3 = np.concatenate([np.concatenate([W_before, np.zeros(W_before.shape[:2] + (delta.count,))], axis=2),
                         np.concatenate([W_after, D_after], axis=2)], axis=0)
    y2 = np.concatenate([y_before, y_after], axis=0)
    labels = [*base.names, *(f"payload:{name}" for name in delta.names)]
    solved = solve(W3, y2, labels, tuple(model.coordinate_names), weighted=weighted)
    beta, std, covariance = solved["beta"], solved["std"], solved["covariance"]
    gamma = beta[base.count:]
    gamma_cov = covariance[base.count:, base.count:]
    # Payload parameters identifiable on their own: a base parameter that is just that parameter.
    alone = {delta.parameter_names[i]: k for k, i in enumerate(delta.independent)
             if np.count_nonzero(delta.matrix[k]) == 1}
    if mass_parameter is None and parameters is None:
        mass_parameter = names[indices[0]]
    moments = [names[i] for i in indices[1:4]] if parameters is None else []
    mass = mass_std = com = com_std = None
    if mass_parameter is not None and mass_parameter in alone:
        k = alone[mass_parameter]
        mass, mass_std = float(gamma[k]), float(np.sqrt(gamma_cov[k, k]))
        if moments and mass > 0.0:
            # c = h / m per identifiable axis (NaN elsewhere); first order: dc = dh / m - h dm / m^2.
            com, com_std = np.full(3, np.nan), np.full(3, np.nan)
            for axis, name in enumerate(moments):
                if name in alone:
                    j = alone[name]
                    com[axis] = gamma[j] / mass
                    gradient = np.zeros(gamma.size)
                    gradient[j], gradient[k] = 1.0 / mass, -gamma[j] / mass ** 2
                    com_std[axis] = float(np.sqrt(gradient @ gamma_cov @ gradient))
    return PayloadResult(
        base=dict(zip(delta.names, map(float, gamma))), std_error=dict(zip(delta.names, map(float, std[base.count:]))),
        base_parameters=delta, mass=mass, mass_std=mass_std, com=com, com_std=com_std,
        model_base=dict(zip(base.names, map(float, beta[:base.count]))),
        n_samples=(int(Y_before.shape[0]), int(Y_after.shape[0])),
    )


def split_log(log, at: float, margin: float = 0.0):
    """Cut one log at time ``at`` (s) into the samples before ``at - margin`` and after ``at + margin``.

    Returns
    -------
    (pandas.DataFrame, pandas.DataFrame)
    """
    import pandas as pd

    frame = pd.DataFrame(read_columns(log))
    if "t" not in frame:
        raise LogError(f"the log has no time column 't'; it has {sorted(frame.columns)}")
    before, after = frame[frame["t"] < at - margin], frame[frame["t"] > at + margin]
    if before.empty or after.empty:
        raise LogError(f"cutting at t = {at!r} s (margin {margin!r} s) leaves an empty side; the log spans "
                       f"{frame['t'].min():g} to {frame['t'].max():g} s")
    return before.reset_index(drop=True), after.reset_index(drop=True)


def payload_from_estimates(log, parameter: str, before: tuple, after: tuple) -> tuple[float, float]:
    """The change of an adaptive estimate between two time windows, with its uncertainty.

    Parameters
    ----------
    log : path or pandas.DataFrame
        A simulator or controller log with ``t`` and ``estimate_<parameter>`` columns.
    parameter : str
        E.g. ``"m3"`` for the SAM simple model.
    before, after : (float, float)
        Time windows (s) in which the estimate has settled.

    Returns
    -------
    (float, float)
        Mean after minus mean before, and the root-sum-square of the windows' standard
        deviations (the estimate's wander, not a statistical standard error).
    """
    columns = read_columns(log)
    key = f"estimate_{parameter}"
    if key not in columns or "t" not in columns:
        raise LogError(f"the log lacks the column(s) {[c for c in ('t', key) if c not in columns]}; it has "
                       f"{sorted(columns)}")
    t, values = columns["t"], columns[key]
    windows = []
    for low, high in (before, after):
        inside = values[(t >= low) & (t <= high)]
        if inside.size < 2:
            raise IdentificationError(f"the window [{low}, {high}] s holds {inside.size} samples of {key}; widen it")
        windows.append(inside)
    change = float(np.mean(windows[1]) - np.mean(windows[0]))
    return change, float(np.hypot(np.std(windows[0]), np.std(windows[1])))
