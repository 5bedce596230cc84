"""Gain design and stability checks for the computed-torque and adaptive controllers.

The closed loop of a computed-torque controller with a perfect model is, per joint, the error
equation (thesis eq 3.7)::

    e'' + kv e' + kp e = 0,   kp = wn**2,   kv = 2 zeta wn.

This module turns specifications (damping ratio ``zeta``, natural frequency ``wn``, settling
time ``ts``) into ``kp, kv`` (:func:`design_pd_gains`), checks the strictly-positive-real
condition on the adaptive controller's filter (eq 3.11, :func:`check_spr`), builds the
Lyapunov matrices of eqs 3.13/3.20 (:func:`lyapunov_matrices`), evaluates the Lyapunov
function of eq 3.14 (:func:`lyapunov_function`) and scales the adaptation gains so that the
parameter estimates move on a chosen time scale (:func:`adaptation_gains`).

Everything here except :func:`lyapunov_function` runs once, at set-up, in numpy/scipy and
validates its inputs eagerly (errors are :class:`robotadapt.errors.ConfigError`).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from types import MappingProxyType

import jax.numpy as jnp
import numpy as np

from ..errors import ConfigError

# scipy is imported by the functions that use it, not here: ``import scipy.signal`` and
# ``scipy.optimize`` cost about a second, which every command that imports the controllers
# (``robotadapt run`` of any scenario) would pay although most scenarios never call them.

__all__ = [
    "AdaptationGains",
    "LyapunovMatrices",
    "PDGains",
    "SPRCheck",
    "THESIS_GAIN_SPEC",
    "adaptation_gains",
    "check_spr",
    "design_pd_gains",
    "lyapunov_function",
    "lyapunov_matrices",
    "require_spr",
    "settling_time",
]

SETTLING_RULES = ("envelope", "exact", "simple")

THESIS_GAIN_SPEC = MappingProxyType({"damping_ratio": 0.707, "settling_time": 1.0, "tolerance": 0.02})
"""The pair of chapter 4's three gain specifications that the thesis's scenarios use.

Chapter 4 asks for "settling time of 1 second, a damping ratio of 0.707 and a natural
frequency of 4Hz"; the three are inconsistent (see :func:`design_pd_gains`). The project's study
found that zeta = 0.707 with ts = 1 s in the 2 % band reproduces the thesis's computed-torque
error (about 0.5 m); with the default envelope rule it gives ``wn = 6.023 rad/s``,
``kp = 36.28 s^-2``, ``kv = 8.517 s^-1``. Use it as ``design_pd_gains(**THESIS_GAIN_SPEC, n_joints=2)``.
"""


# --------------------------------------------------------------------------------------------
# input validation


def _fmt(value) -> str:
    return f"{float(value):.4g}"


def _fmt_array(values) -> str:
    return "[" + ", ".join(_fmt(v) for v in np.ravel(values)) + "]"


def _per_joint(name: str, value, *, positive: bool = True) -> np.ndarray:
    """``value`` (scalar or sequence) as a finite float array of shape (m,) (m = 1 for a scalar)."""
    try:
        array = np.asarray(value, dtype=float)
    except (TypeError, ValueError) as error:
        raise ConfigError(f"{name} must be a number or a sequence of numbers (one per joint), got {value!r}") from error
    if array.ndim > 1:
        raise ConfigError(f"{name} must be a scalar or a 1-D sequence (one value per joint), got shape {array.shape}")
    array = np.atleast_1d(array)
    if array.size == 0:
        raise ConfigError(f"{name} is empty; give a scalar or one value per joint")
    for index, entry in enumerate(array):
        if not np.isfinite(entry) or (positive and entry <= 0):
            requirement, fix = ("positive and finite", "a value > 0") if positive else ("finite", "a finite number")
            raise ConfigError(f"{name} must be {requirement}, got {entry!r} (joint {index}); give {fix}")
    return array


def _broadcast_joints(arrays: dict[str, np.ndarray], n_joints) -> tuple[dict[str, np.ndarray], int]:
    """Broadcast per-joint arrays (length 1 or n) to a common length n."""
    lengths = {name: a.size for name, a in arrays.items() if a.size != 1}
    if n_joints is not None:
        if isinstance(n_joints, bool) or not isinstance(n_joints, (int, np.integer)) or n_joints < 1:
            raise ConfigError(f"n_joints must be a positive integer, got {n_joints!r}")
        lengths = {"n_joints": int(n_joints), **lengths}
    distinct = set(lengths.values())
    if len(distinct) > 1:
        listing = ", ".join(f"{name}: {length}" for name, length in lengths.items())
        raise ConfigError(f"per-joint lengths disagree ({listing}); give scalars or sequences of one common length")
    n = distinct.pop() if distinct else 1
    return {name: np.broadcast_to(a, (n,)).copy() for name, a in arrays.items()}, n


def _check_tolerance(tolerance) -> float:
    try:
        tol = float(tolerance)
    except (TypeError, ValueError) as error:
        raise ConfigError(f"tolerance must be a number in (0, 1), got {tolerance!r}") from error
    if not 0.0 < tol < 1.0:
        raise ConfigError(f"tolerance must lie in (0, 1) (0.02 is the 2 % band), got {tolerance!r}")
    return tol


def _check_rule(rule) -> str:
    if rule not in SETTLING_RULES:
        raise ConfigError(f"rule must be one of {SETTLING_RULES}, got {rule!r}")
    return rule


def _readonly(array) -> np.ndarray:
    array = np.array(array, dtype=float)
    array.setflags(write=False)
    return array


# --------------------------------------------------------------------------------------------
# settling time of the free error response


def _brentq(f, a: float, b: float, **tolerances) -> float:
    """``scipy.optimize.brentq(f, a, b, **tolerances)``, scipy imported on the first call."""
    from scipy.optimize import brentq

    return brentq(f, a, b, **tolerances)


def _free_response(t, zeta: float) -> np.ndarray:
    """``e(t)`` of ``e'' + 2 zeta e' + e = 0``, ``e(0) = 1``, ``e'(0) = 0`` (time in units of 1/wn)."""
    t = np.asarray(t, dtype=float)
    if zeta < 1.0:
        beta = math.sqrt(1.0 - zeta * zeta)
        return np.exp(-zeta * t) * (np.cos(beta * t) + zeta / beta * np.sin(beta * t))
    # Overdamped/critical, written without cancellation: slow pole 1/(zeta + beta) = zeta - beta.
    beta = math.sqrt(zeta * zeta - 1.0)
    slow = np.exp(-t / (zeta + beta))
    ratio = t if beta == 0.0 else -np.expm1(-2.0 * beta * t) / (2.0 * beta)
    return slow * (0.5 * (1.0 + np.exp(-2.0 * beta * t)) + zeta * ratio)


def _exact_factor(zeta: float, tol: float) -> float:
    """Exact ``wn * ts``: the last time ``|e|`` leaves the band ``tol``."""
    if zeta < 1.0:
        beta = math.sqrt(1.0 - zeta * zeta)
        # Extrema of e are at beta t = k pi with |e_k| = exp(-zeta k pi / beta); the last one
        # outside the band is k = K, after which |e| falls monotonically to the next zero.
        K = max(math.ceil(-math.log(tol) * beta / (zeta * math.pi)) - 1, 0)
        start = K * math.pi / beta
        zero = (math.atan2(zeta, beta) + (K + 0.5) * math.pi) / beta
        return _brentq(lambda t: abs(_free_response(t, zeta)) - tol, start, zero, xtol=1e-14, rtol=1e-15)
    # Monotone decay from 1 to 0: bracket and solve e(t) = tol.
    upper = 1.0
    while _free_response(upper, zeta) > tol:
        upper *= 2.0
    return _brentq(lambda t: _free_response(t, zeta) - tol, 0.0, upper, xtol=1e-14, rtol=1e-15)


def _settling_factor(zeta: float, tol: float, rule: str) -> float:
    """Dimensionless settling time ``tau = wn * ts`` of the free response for damping ``zeta``."""
    if zeta >= 1.0 or rule == "exact":
        return _exact_factor(zeta, tol)
    if rule == "envelope":
        return -math.log(tol * math.sqrt(1.0 - zeta * zeta)) / zeta
    return -math.log(tol) / zeta  # "simple"


def _fastest_branch_end(tol: float, rule: str) -> tuple[float, float]:
    """``(zeta*, tau*)``: the end of the lightly damped branch on which ``tau`` decreases with ``zeta``."""
    if rule == "simple":
        return 1.0, -math.log(tol)  # tau = -ln(tol)/zeta decreases on all of (0, 1); infimum at 1
    # envelope: d tau / d zeta = 0  <=>  zeta^2/(1 - zeta^2) + ln(1 - zeta^2)/2 = -ln(tol)
    a = -math.log(tol)
    zeta_star = _brentq(
        lambda z: z * z / (1.0 - z * z) + 0.5 * math.log1p(-z * z) - a, 1e-9, 1.0 - 1e-15, xtol=1e-15
    )
    return zeta_star, _settling_factor(zeta_star, tol, rule)


def _zeta_from_factor(tau: float, tol: float, rule: str) -> float | None:
    """Lightest damping on the branch where more damping settles faster, with ``wn * ts = tau``.

    ``None`` when ``tau`` is at or below the branch's fastest settling (see :func:`_fastest_branch_end`).
    """
    zeta_star, tau_star = _fastest_branch_end(tol, rule)
    if tau <= tau_star:
        return None
    if rule == "simple":
        return -math.log(tol) / tau
    lower = min(-math.log(tol) / tau, zeta_star)  # tau_envelope(zeta) >= -ln(tol)/zeta
    return _brentq(lambda z: _settling_factor(z, tol, rule) - tau, lower, zeta_star, xtol=1e-15)


def settling_time(damping_ratio, natural_frequency, *, tolerance: float = 0.02, rule: str = "envelope") -> np.ndarray:
    """Settling time of ``e'' + 2 zeta wn e' + wn^2 e = 0`` from a unit error at rest.

    The response from ``e(0) = 1, e'(0) = 0`` equals one minus the unit step response of
    ``wn^2 / (s^2 + 2 zeta wn s + wn^2)``, so this is also the step-response settling time.

    Parameters
    ----------
    damping_ratio : float or array_like, shape (n,)
        ``zeta > 0``.
    natural_frequency : float or array_like, shape (n,)
        ``wn > 0`` in rad/s.
    tolerance : float
        Half-width of the band as a fraction of the initial error (0.02: the 2 % band).
    rule : {"envelope", "exact", "simple"}
        For ``zeta < 1``:

        * ``"envelope"`` (default): the time the decay envelope ``exp(-zeta wn t)/sqrt(1-zeta^2)``
          enters the band, ``ts = -ln(tol sqrt(1 - zeta^2)) / (zeta wn)``. An upper bound on the
          exact settling time, and a smooth function of ``zeta``.
        * ``"exact"``: the last time ``|e(t)| = tol``, found from the closed-form response. It
          is discontinuous in ``zeta`` (it drops when an overshoot peak falls inside the band).
        * ``"simple"``: the rule of thumb ``ts = -ln(tol) / (zeta wn)`` (``~4/(zeta wn)`` for 2 %),
          which ignores the ``1/sqrt(1 - zeta^2)`` factor of the envelope.

        For ``zeta >= 1`` the response is monotone (it is its own envelope) and every rule
        gives the exact settling time, computed numerically. The envelope rule is therefore
        discontinuous at ``zeta = 1`` (it tends to infinity from below).

    Returns
    -------
    numpy.ndarray, shape (n,)
        Settling times in s.

    Examples
    --------
    >>> settling_time(0.707, 6.0233, rule="envelope").round(4)
    array([1.])
    >>> settling_time(1.0, 1.0).round(3)   # critically damped: (1 + t) exp(-t) = 0.02
    array([5.834])
    """
    tol = _check_tolerance(tolerance)
    rule = _check_rule(rule)
    specs, _ = _broadcast_joints(
        {"damping_ratio": _per_joint("damping_ratio", damping_ratio),
         "natural_frequency": _per_joint("natural_frequency", natural_frequency)}, None)
    return np.array([_settling_factor(z, tol, rule) / w
                     for z, w in zip(specs["damping_ratio"], specs["natural_frequency"])])


# --------------------------------------------------------------------------------------------
# PD gain design


@dataclass(frozen=True, eq=False, repr=False)
class PDGains:
    """Per-joint gains of ``e'' + kv e' + kp e = 0`` and the characteristics they give.

    Build with :func:`design_pd_gains` (from specifications) or :meth:`from_gains` (from
    ``kp, kv``). Arrays are read-only.

    Attributes
    ----------
    kp : numpy.ndarray, shape (n,)
        Position gains ``wn^2`` in s^-2 (the diagonal of ``K_p``, eq 3.2).
    kv : numpy.ndarray, shape (n,)
        Velocity gains ``2 zeta wn`` in s^-1 (the diagonal of ``K_v``).
    zeta : numpy.ndarray, shape (n,)
        Damping ratios.
    wn : numpy.ndarray, shape (n,)
        Natural frequencies in rad/s.
    ts : numpy.ndarray, shape (n,)
        Settling times in s under ``rule`` and ``tolerance`` (see :func:`settling_time`).
    tolerance : float
        Settling band as a fraction of the initial error.
    rule : str
        Settling-time rule, one of ``"envelope"``, ``"exact"``, ``"simple"``.
    """

    kp: np.ndarray
    kv: np.ndarray
    zeta: np.ndarray
    wn: np.ndarray
    ts: np.ndarray
    tolerance: float
    rule: str

    @classmethod
    def from_gains(cls, kp, kv, *, tolerance: float = 0.02, rule: str = "envelope") -> PDGains:
        """Characteristics of given gains: ``wn = sqrt(kp)``, ``zeta = kv / (2 sqrt(kp))``.

        Parameters
        ----------
        kp, kv : float or array_like, shape (n,)
            Positive gains (s^-2, s^-1).
        tolerance, rule
            As in :func:`settling_time`.

        Examples
        --------
        >>> g = PDGains.from_gains(16.0, 4.0)
        >>> float(g.wn[0]), float(g.zeta[0])
        (4.0, 0.5)
        """
        tol = _check_tolerance(tolerance)
        rule = _check_rule(rule)
        gains, _ = _broadcast_joints({"kp": _per_joint("kp", kp), "kv": _per_joint("kv", kv)}, None)
        wn = np.sqrt(gains["kp"])
        zeta = gains["kv"] / (2.0 * wn)
        return cls._build(zeta, wn, tol, rule)

    @classmethod
    def _build(cls, zeta, wn, tol, rule) -> PDGains:
        ts = np.array([_settling_factor(z, tol, rule) / w for z, w in zip(zeta, wn)])
        return cls(kp=_readonly(wn**2), kv=_readonly(2.0 * zeta * wn), zeta=_readonly(zeta), wn=_readonly(wn),
                   ts=_readonly(ts), tolerance=tol, rule=rule)

    @property
    def n_joints(self) -> int:
        """Number of joints ``n``."""
        return self.kp.shape[0]

    @property
    def Kp(self) -> np.ndarray:
        """``diag(kp)``, shape (n, n)."""
        return np.diag(self.kp)

    @property
    def Kv(self) -> np.ndarray:
        """``diag(kv)``, shape (n, n)."""
        return np.diag(self.kv)

    def __repr__(self) -> str:
        return (f"PDGains(kp={_fmt_array(self.kp)}, kv={_fmt_array(self.kv)}, zeta={_fmt_array(self.zeta)}, "
                f"wn={_fmt_array(self.wn)} rad/s, ts={_fmt_array(self.ts)} s, "
                f"tolerance={self.tolerance:g}, rule={self.rule!r})")


def design_pd_gains(*, damping_ratio=None, natural_frequency=None, natural_frequency_hz=None, settling_time=None,
                    tolerance: float = 0.02, n_joints: int | None = None, rule: str = "envelope",
                    rtol: float = 0.05) -> PDGains:
    """Gains ``kp = wn^2``, ``kv = 2 zeta wn`` of ``e'' + kv e' + kp e = 0`` (eq 3.7) from two specifications.

    Give any two of damping ratio ``zeta``, natural frequency ``wn`` and settling time ``ts``
    (all per joint: a scalar or one value per joint):

    * ``zeta, wn``: direct.
    * ``zeta, ts``: ``wn = tau(zeta) / ts``, where ``tau(zeta) = wn ts`` is the dimensionless
      settling time of :func:`settling_time` (``-ln(tol sqrt(1 - zeta^2))/zeta`` for the
      default envelope rule).
    * ``wn, ts``: ``zeta`` solves ``tau(zeta) = wn ts``. The envelope rule's ``tau`` is not
      monotone (it is smallest, 5.266 for the 2 % band, at ``zeta* = 0.9096``), so this picks
      the lightly damped solution ``zeta <= zeta*`` (the branch on which more damping settles
      faster); a more damped solution also exists, so give ``zeta`` to get it. ``wn ts <= tau(zeta*)``
      cannot be met and raises. With ``rule="exact"`` ``tau`` is discontinuous and this pair is
      refused.

    If all three are given they must agree within ``rtol`` (relative, on ``wn ts / tau(zeta)``);
    the gains then come from ``zeta, wn``. Otherwise a :class:`~robotadapt.errors.ConfigError`
    shows what each pair implies.

    **The thesis's specification.** Chapter 4 asks for ``ts = 1 s``, ``zeta = 0.707`` *and* a
    natural frequency of 4 Hz, which disagree. In the 2 % band with the envelope rule:

    ===================================  ===================  ===========  ===========
    pair                                 implies              kp (s^-2)    kv (s^-1)
    ===================================  ===================  ===========  ===========
    zeta = 0.707, ts = 1 s               wn = 6.023 rad/s     36.28        8.517
    zeta = 0.707, wn = 4 Hz = 25.13 r/s  ts = 0.2397 s        631.7        35.54
    wn = 4 Hz, ts = 1 s                  zeta = 0.1561        631.7        7.849
    ===================================  ===================  ===========  ===========

    The thesis's scenarios use ``zeta = 0.707, ts = 1 s`` (:data:`THESIS_GAIN_SPEC`): per the
    project's study it reproduces the thesis's ~0.5 m computed-torque error, while the 4 Hz pair
    is about 17 times stiffer in ``kp``. With ``rule="exact"`` the thesis pair gives
    ``wn = 5.963 rad/s``, ``kp = 35.56``, ``kv = 8.431``; with ``rule="simple"``
    ``wn = 5.533 rad/s``, ``kp = 30.62``, ``kv = 7.824``.

    Parameters
    ----------
    damping_ratio : float or array_like, shape (n,), optional
        ``zeta > 0``; ``zeta >= 1`` is allowed (over/critically damped, settling from the exact
        monotone response).
    natural_frequency : float or array_like, shape (n,), optional
        ``wn > 0`` in rad/s.
    natural_frequency_hz : float or array_like, shape (n,), optional
        ``wn / (2 pi)`` in Hz; give at most one of the two frequency arguments.
    settling_time : float or array_like, shape (n,), optional
        ``ts > 0`` in s.
    tolerance : float
        Settling band as a fraction of the initial error (0.02: the 2 % band).
    n_joints : int, optional
        Number of joints; scalars are repeated. Inferred from sequence lengths if omitted
        (1 if every specification is a scalar).
    rule : {"envelope", "exact", "simple"}
        Settling-time rule, see :func:`settling_time`.
    rtol : float
        Relative tolerance for three consistent specifications.

    Returns
    -------
    PDGains

    Raises
    ------
    ConfigError
        Fewer than two specifications, a non-positive or non-finite value, disagreeing
        per-joint lengths, three specifications that disagree, or an unattainable ``wn, ts``.

    Examples
    --------
    >>> g = design_pd_gains(damping_ratio=0.707, settling_time=1.0, n_joints=2)
    >>> g.kp.round(2), g.kv.round(3)
    (array([36.28, 36.28]), array([8.517, 8.517]))
    >>> design_pd_gains(damping_ratio=[0.707, 1.0], natural_frequency=4.0).kv
    array([5.656, 8.   ])
    """
    tol = _check_tolerance(tolerance)
    rule = _check_rule(rule)
    try:
        rtol = float(rtol)
    except (TypeError, ValueError) as error:
        raise ConfigError(f"rtol must be a positive number, got {rtol!r}") from error
    if not rtol > 0:
        raise ConfigError(f"rtol must be a positive number, got {rtol!r}")
    if natural_frequency is not None and natural_frequency_hz is not None:
        raise ConfigError(f"give natural_frequency (rad/s) or natural_frequency_hz, not both; got "
                          f"natural_frequency={natural_frequency!r}, natural_frequency_hz={natural_frequency_hz!r}")
    raw = {}
    if damping_ratio is not None:
        raw["damping_ratio"] = _per_joint("damping_ratio", damping_ratio)
    if natural_frequency is not None:
        raw["natural_frequency"] = _per_joint("natural_frequency", natural_frequency)
    if natural_frequency_hz is not None:
        raw["natural_frequency"] = 2.0 * np.pi * _per_joint("natural_frequency_hz", natural_frequency_hz)
    if settling_time is not None:
        raw["settling_time"] = _per_joint("settling_time", settling_time)
    if len(raw) < 2:
        given = ", ".join(f"{name}={value!r}" for name, value in (
            ("damping_ratio", damping_ratio), ("natural_frequency", natural_frequency),
            ("natural_frequency_hz", natural_frequency_hz), ("settling_time", settling_time)) if value is not None)
        raise ConfigError("design_pd_gains needs two of damping_ratio, natural_frequency (or natural_frequency_hz) "
                          f"and settling_time; got {given or 'none'}. E.g. damping_ratio=0.707, settling_time=1.0")
    specs, n = _broadcast_joints(raw, n_joints)
    zeta = specs.get("damping_ratio")
    wn = specs.get("natural_frequency")
    ts = specs.get("settling_time")

    if zeta is not None and wn is not None:
        if ts is not None:
            for j in range(n):
                implied = _settling_factor(zeta[j], tol, rule) / wn[j]
                if abs(ts[j] / implied - 1.0) > rtol:
                    raise ConfigError(_disagreement_message(j, zeta[j], wn[j], ts[j], tol, rule, rtol))
    elif zeta is not None:
        wn = np.array([_settling_factor(z, tol, rule) / t for z, t in zip(zeta, ts)])
    else:
        if rule == "exact":
            raise ConfigError("with rule='exact' the settling time is discontinuous in the damping ratio, so "
                              f"natural_frequency={_fmt_array(wn)} rad/s and settling_time={_fmt_array(ts)} s do not "
                              "fix it uniquely; give damping_ratio, or use rule='envelope'")
        zeta = np.empty(n)
        for j in range(n):
            zeta_j = _zeta_from_factor(wn[j] * ts[j], tol, rule)
            if zeta_j is None:
                zeta_star, tau_star = _fastest_branch_end(tol, rule)
                raise ConfigError(
                    f"joint {j}: with natural_frequency={_fmt(wn[j])} rad/s no damping ratio settles within "
                    f"settling_time={_fmt(ts[j])} s (rule={rule!r}, {tol:.3g} band): the fastest is "
                    f"{_fmt(tau_star / wn[j])} s at damping_ratio={_fmt(zeta_star)}; give a longer settling_time, "
                    "a higher natural_frequency, or damping_ratio instead")
            zeta[j] = zeta_j
    return PDGains._build(np.asarray(zeta, dtype=float), np.asarray(wn, dtype=float), tol, rule)


def _disagreement_message(j, zeta, wn, ts, tol, rule, rtol) -> str:
    band = f"{tol:.3g} band, rule={rule!r}"
    z, w, t = _fmt(zeta), _fmt(wn), _fmt(ts)
    wn_implied = _settling_factor(zeta, tol, rule) / ts
    ts_implied = _settling_factor(zeta, tol, rule) / wn
    lines = [
        f"joint {j}: damping_ratio={z}, natural_frequency={w} rad/s ({_fmt(wn / (2 * np.pi))} Hz) and "
        f"settling_time={t} s disagree by more than rtol={rtol:g} ({band}):",
        f"  damping_ratio={z} & settling_time={t} s => natural_frequency={_fmt(wn_implied)} rad/s "
        f"({_fmt(wn_implied / (2 * np.pi))} Hz), kp={_fmt(wn_implied**2)}, kv={_fmt(2 * zeta * wn_implied)}",
        f"  damping_ratio={z} & natural_frequency={w} rad/s => settling_time={_fmt(ts_implied)} s, "
        f"kp={_fmt(wn**2)}, kv={_fmt(2 * zeta * wn)}",
    ]
    if rule != "exact":
        zeta_implied = _zeta_from_factor(wn * ts, tol, rule)
        head = f"  natural_frequency={w} rad/s & settling_time={t} s => "
        if zeta_implied is None:
            fastest = _fastest_branch_end(tol, rule)[1] / wn
            lines.append(f"{head}no damping ratio (the fastest settling at this frequency is {_fmt(fastest)} s)")
        else:
            kv_implied = 2 * zeta_implied * wn
            lines.append(f"{head}damping_ratio={_fmt(zeta_implied)}, kp={_fmt(wn**2)}, kv={_fmt(kv_implied)}")
    lines.append("Give exactly two of them (the thesis's scenarios use damping_ratio=0.707, settling_time=1.0).")
    return "\n".join(lines)


# --------------------------------------------------------------------------------------------
# strictly positive real check (eq 3.11)


@dataclass(frozen=True, eq=False)
class SPRCheck:
    """Per-joint result of :func:`check_spr`.

    Attributes
    ----------
    kp, kv, psi : numpy.ndarray, shape (n,)
        The checked numbers.
    hurwitz : numpy.ndarray of bool, shape (n,)
        ``kp > 0`` and ``kv > 0`` (the poles of ``s^2 + kv s + kp`` are in the open left half plane).
    joint_ok : numpy.ndarray of bool, shape (n,)
        ``(s + psi)/(s^2 + kv s + kp)`` is strictly positive real.
    margin : numpy.ndarray, shape (n,)
        ``min(psi, kv - psi) / kv`` where Hurwitz (positive iff SPR, 0.5 at the centre
        ``psi = kv/2``), ``-inf`` otherwise.
    joint_names : tuple of str
        Names used in messages.
    """

    kp: np.ndarray
    kv: np.ndarray
    psi: np.ndarray
    hurwitz: np.ndarray
    joint_ok: np.ndarray
    margin: np.ndarray
    joint_names: tuple[str, ...]

    @property
    def ok(self) -> bool:
        """``True`` when every joint is SPR."""
        return bool(np.all(self.joint_ok))

    @property
    def failures(self) -> list[str]:
        """One message per failing joint: the numbers and the admissible ``psi`` range."""
        messages = []
        for j in np.flatnonzero(~self.joint_ok):
            kp, kv, psi = self.kp[j], self.kv[j], self.psi[j]
            head = (f"{self.joint_names[j]}: (s + psi)/(s^2 + kv s + kp) with kp={_fmt(kp)}, kv={_fmt(kv)}, "
                    f"psi={_fmt(psi)} is not strictly positive real (eq 3.11)")
            if not self.hurwitz[j]:
                messages.append(f"{head}: the denominator is not Hurwitz; kp and kv must both be positive")
            else:
                messages.append(f"{head}: psi must lie in the open interval (0, kv) = (0, {_fmt(kv)}), "
                                f"e.g. psi = kv/2 = {_fmt(kv / 2)}")
        return messages


def _spr_inputs(kp, kv, psi, joint_names):
    raw = {name: _per_joint(name, value, positive=False) for name, value in (("kp", kp), ("kv", kv), ("psi", psi))}
    arrays, n = _broadcast_joints(raw, None)
    if joint_names is None:
        names = tuple(f"joint {j}" for j in range(n))
    else:
        names = tuple(str(name) for name in joint_names)
        if len(names) != n:
            raise ConfigError(f"joint_names has {len(names)} entries {names} but the gains have {n} joints")
    return arrays["kp"], arrays["kv"], arrays["psi"], names


def check_spr(kp, kv, psi, *, joint_names: Sequence[str] | None = None) -> SPRCheck:
    """Check that ``G_j(s) = (s + psi_j)/(s^2 + kv_j s + kp_j)`` (eq 3.11) is strictly positive real.

    For this second-order case ``G`` is SPR if and only if ``kp > 0``, ``kv > 0`` and
    ``0 < psi < kv``. Derivation: ``G`` must be Hurwitz (``kp, kv > 0``) and, because its relative
    degree is one, satisfy ``Re G(jw) > 0`` for every real ``w`` and ``lim w^2 Re G(jw) > 0``.
    Here::

        Re G(jw) = (psi kp + (kv - psi) w^2) / ((kp - w^2)^2 + kv^2 w^2),
        lim_{w -> inf} w^2 Re G(jw) = kv - psi,

    so ``w = 0`` needs ``psi kp > 0`` and large ``w`` needs ``psi < kv``; together they make the
    numerator positive for all ``w``. The thesis's gloss "all poles and zeros in the left half
    plane" (``psi > 0``) is necessary but not sufficient: ``psi >= kv`` has a left-half-plane
    zero and is not SPR. The same condition is what makes the KYP equations of eq 3.13
    solvable, see :func:`lyapunov_matrices`.

    Parameters
    ----------
    kp, kv, psi : float or array_like, shape (n,)
        Gains (s^-2, s^-1) and the filtered-error weight ``psi`` of ``E1 = E' + Psi E`` (eq 3.10, s^-1).
    joint_names : sequence of str, optional
        Names for messages (default ``"joint 0"``, ...).

    Returns
    -------
    SPRCheck

    Examples
    --------
    >>> check_spr(36.28, 8.517, 4.0).ok
    True
    >>> check_spr([36.28, 36.28], 8.517, [4.0, 9.0]).joint_ok
    array([ True, False])
    """
    kp, kv, psi, names = _spr_inputs(kp, kv, psi, joint_names)
    hurwitz = (kp > 0) & (kv > 0)
    joint_ok = hurwitz & (psi > 0) & (psi < kv)
    with np.errstate(divide="ignore", invalid="ignore"):
        margin = np.where(hurwitz, np.minimum(psi, kv - psi) / kv, -np.inf)
    return SPRCheck(kp=_readonly(kp), kv=_readonly(kv), psi=_readonly(psi), hurwitz=hurwitz, joint_ok=joint_ok,
                    margin=_readonly(margin), joint_names=names)


def require_spr(kp, kv, psi, *, joint_names: Sequence[str] | None = None) -> SPRCheck:
    """:func:`check_spr`, raising :class:`~robotadapt.errors.ConfigError` if any joint fails.

    Examples
    --------
    >>> require_spr(36.28, 8.517, 9.0)
    Traceback (most recent call last):
    ...
    robotadapt.errors.ConfigError: joint 0: (s + psi)/(s^2 + kv s + kp) with kp=36.28, kv=8.517, psi=9 is not strictly positive real (eq 3.11): psi must lie in the open interval (0, kv) = (0, 8.517), e.g. psi = kv/2 = 4.258
    """
    result = check_spr(kp, kv, psi, joint_names=joint_names)
    if not result.ok:
        raise ConfigError("\n".join(result.failures))
    return result


# --------------------------------------------------------------------------------------------
# Lyapunov / KYP matrices (eqs 3.13, 3.20)


@dataclass(frozen=True, eq=False)
class LyapunovMatrices:
    """Matrices of the error system ``X' = A X + B U^T Phi``, ``E1 = C X`` (eqs 3.12, 3.20).

    ``X = [E; E']`` stacks all joints' position errors, then all velocity errors.

    Attributes
    ----------
    A : numpy.ndarray, shape (2n, 2n)
        ``[[0, I], [-Kp, -Kv]]``.
    B : numpy.ndarray, shape (2n, n)
        ``[0; I]``.
    C : numpy.ndarray, shape (n, 2n)
        ``[Psi, I]``.
    P, Q : numpy.ndarray, shape (2n, 2n)
        Symmetric, with ``A^T P + P A = -Q`` (eq 3.13 corrected, erratum 23).
    lyapunov_residual : float
        ``max |A^T P + P A + Q|``.
    kyp_residual : float
        ``max |P B - C^T|``; zero (to rounding) means ``dV/dt = -X^T Q X`` holds exactly under
        the adaptation law of eq 3.16.
    p_min_eigenvalue, q_min_eigenvalue : float
        Smallest eigenvalues of ``P`` and ``Q`` (both positive for a valid certificate).
    """

    A: np.ndarray
    B: np.ndarray
    C: np.ndarray
    P: np.ndarray
    Q: np.ndarray
    lyapunov_residual: float
    kyp_residual: float
    p_min_eigenvalue: float
    q_min_eigenvalue: float

    @property
    def satisfies_kyp(self) -> bool:
        """``P > 0``, ``Q > 0`` and ``P B = C^T`` (to ``1e-9`` relative to ``max |P|``)."""
        scale = max(1.0, float(np.max(np.abs(self.P))))
        return (self.p_min_eigenvalue > 0 and self.q_min_eigenvalue > 0
                and self.kyp_residual <= 1e-9 * scale and self.lyapunov_residual <= 1e-9 * scale)


def lyapunov_matrices(kp, kv, psi, Q=None) -> LyapunovMatrices:
    """``A, B, C`` of eq 3.20 and ``P, Q > 0`` with ``A^T P + P A = -Q``, ``P B = C^T`` (eq 3.13).

    For a given ``C`` the pair of equations does not admit an arbitrary ``Q``: ``P`` is fixed by
    ``Q`` through the Lyapunov equation, and ``P B = C^T`` then holds only for special ``Q``.
    Per decoupled joint, ``P B = C^T`` forces ``P = [[p11, psi], [psi, 1]]`` and::

        Q = -(A^T P + P A) = [[2 psi kp, kp + psi kv - p11], [kp + psi kv - p11, 2 (kv - psi)]],

    so ``Q > 0`` needs ``psi kp > 0``, ``kv > psi`` (the SPR condition of :func:`check_spr`) and
    ``(p11 - kp - psi kv)^2 < 4 psi kp (kv - psi)``; ``P > 0`` needs ``p11 > psi^2``.

    * ``Q=None`` (default): the KYP certificate ``p11 = kp + psi kv``, which makes ``Q`` diagonal,
      ``P = [[kp + psi kv, psi], [psi, 1]]``, ``Q = diag(2 psi kp, 2 (kv - psi))`` per joint, placed in
      the ``X = [E; E']`` ordering. Requires SPR (raises otherwise, via :func:`require_spr`).
    * ``Q`` given (symmetric positive definite, shape (2n, 2n)): ``P`` solves the Lyapunov
      equation (``scipy.linalg.solve_continuous_lyapunov``; requires ``kp, kv > 0``) and the
      mismatch ``max |P B - C^T|`` is reported as ``kyp_residual`` instead of enforced.

    Parameters
    ----------
    kp, kv, psi : float or array_like, shape (n,)
    Q : array_like, shape (2n, 2n), optional

    Returns
    -------
    LyapunovMatrices

    Examples
    --------
    >>> m = lyapunov_matrices(36.0, 8.0, 4.0)
    >>> m.P
    array([[68.,  4.],
           [ 4.,  1.]])
    >>> m.Q
    array([[288.,   0.],
           [  0.,   8.]])
    >>> m.satisfies_kyp
    True
    """
    if Q is None:
        spr = require_spr(kp, kv, psi)
        kp, kv, psi = spr.kp, spr.kv, spr.psi
        n = kp.shape[0]
        P = np.block([[np.diag(kp + psi * kv), np.diag(psi)], [np.diag(psi), np.eye(n)]])
        Q = np.block([[np.diag(2 * psi * kp), np.zeros((n, n))], [np.zeros((n, n)), np.diag(2 * (kv - psi))]])
    else:
        kp, kv, psi, _ = _spr_inputs(kp, kv, psi, None)
        n = kp.shape[0]
        if not (np.all(kp > 0) and np.all(kv > 0)):
            raise ConfigError(f"A is not Hurwitz for kp={_fmt_array(kp)}, kv={_fmt_array(kv)}: the Lyapunov "
                              "equation has no positive definite solution; give positive gains")
        try:
            Q = np.asarray(Q, dtype=float)
        except (TypeError, ValueError) as error:
            raise ConfigError(f"Q must be a ({2 * n}, {2 * n}) numeric matrix, got {Q!r}") from error
        if Q.shape != (2 * n, 2 * n) or not np.all(np.isfinite(Q)):
            raise ConfigError(f"Q must be a finite ({2 * n}, {2 * n}) matrix for {n} joints, got shape {Q.shape}")
        if not np.allclose(Q, Q.T, rtol=1e-12, atol=1e-12 * np.max(np.abs(Q))):
            raise ConfigError(f"Q must be symmetric; max |Q - Q^T| = {_fmt(np.max(np.abs(Q - Q.T)))}")
        q_min = np.linalg.eigvalsh(Q).min()
        if q_min <= 0:
            raise ConfigError(f"Q must be positive definite; its smallest eigenvalue is {_fmt(q_min)}")
        P = None
    A = np.block([[np.zeros((n, n)), np.eye(n)], [-np.diag(kp), -np.diag(kv)]])
    B = np.vstack([np.zeros((n, n)), np.eye(n)])
    C = np.hstack([np.diag(psi), np.eye(n)])
    if P is None:
        from scipy.linalg import solve_continuous_lyapunov

        P = solve_continuous_lyapunov(A.T, -Q)
        P = 0.5 * (P + P.T)
    return LyapunovMatrices(
        A=_readonly(A), B=_readonly(B), C=_readonly(C), P=_readonly(P), Q=_readonly(Q),
        lyapunov_residual=float(np.max(np.abs(A.T @ P + P @ A + Q))),
        kyp_residual=float(np.max(np.abs(P @ B - C.T))),
        p_min_eigenvalue=float(np.linalg.eigvalsh(P).min()),
        q_min_eigenvalue=float(np.linalg.eigvalsh(Q).min()),
    )


def lyapunov_function(P, gamma, X, Phi):
    """``V = X^T P X + Phi^T Gamma^-1 Phi`` (eq 3.14), in ``jax.numpy`` so it runs inside a simulation.

    Under the adaptation law of eq 3.16 and ``P`` from :func:`lyapunov_matrices`,
    ``dV/dt = -X^T Q X <= 0`` (eq 3.17). Shapes are checked eagerly (they are static under
    ``jit``); positive definiteness is the caller's (use :func:`lyapunov_matrices`).

    Parameters
    ----------
    P : array_like, shape (2n, 2n)
    gamma : array_like, shape (r,) or (r, r)
        Adaptation gain: diagonal entries or a full symmetric positive definite matrix.
    X : array_like, shape (..., 2n)
        ``[E; E']`` (thesis ordering: all position errors, then all velocity errors).
    Phi : array_like, shape (..., r)
        Parameter errors ``P_true - P_hat`` (eq 3.9). Leading dimensions of ``X`` and ``Phi``
        broadcast, so a whole run (shape ``(T, 2n)`` and ``(T, r)``) is evaluated at once.

    Returns
    -------
    jax.Array, shape (...)

    Examples
    --------
    >>> float(lyapunov_function([[2.0, 0.0], [0.0, 1.0]], [0.5], [1.0, 1.0], [1.0]))
    5.0
    """
    P = jnp.asarray(P, dtype=float)
    gamma = jnp.asarray(gamma, dtype=float)
    X = jnp.asarray(X, dtype=float)
    Phi = jnp.asarray(Phi, dtype=float)
    if P.ndim != 2 or P.shape[0] != P.shape[1]:
        raise ConfigError(f"P must be a square matrix, got shape {P.shape}")
    if X.ndim < 1 or X.shape[-1] != P.shape[0]:
        raise ConfigError(f"X must have shape (..., {P.shape[0]}) to match P {P.shape}, got {X.shape}")
    r = gamma.shape[0] if gamma.ndim in (1, 2) else None
    if r is None or (gamma.ndim == 2 and gamma.shape != (r, r)):
        raise ConfigError(f"gamma must have shape (r,) or (r, r), got {gamma.shape}")
    if Phi.ndim < 1 or Phi.shape[-1] != r:
        raise ConfigError(f"Phi must have shape (..., {r}) to match gamma {gamma.shape}, got {Phi.shape}")
    state = jnp.einsum("...i,ij,...j->...", X, P, X)
    if gamma.ndim == 1:
        parameter = jnp.sum(Phi**2 / gamma, axis=-1)
    else:
        flat = Phi.reshape(-1, r).T
        parameter = jnp.sum(flat * jnp.linalg.solve(gamma, flat), axis=0).reshape(Phi.shape[:-1])
    return state + parameter


# --------------------------------------------------------------------------------------------
# adaptation gain scaling


@dataclass(frozen=True, eq=False)
class AdaptationGains:
    """Result of :func:`adaptation_gains`.

    Attributes
    ----------
    gamma : numpy.ndarray, shape (r,)
        Diagonal adaptation gains ``Gamma`` (eqs 3.16, 3.18); pass to the adaptation law. Units:
        ``p_hat' = Gamma U E1`` makes ``Gamma_jj`` (unit of p_j)^2 / (s * acceleration * velocity),
        since ``U = (M_o^-1 Y)^T`` is acceleration per unit of ``p_j`` and ``E1`` is a velocity.
    excitation : numpy.ndarray, shape (r, r)
        Symmetric averaged excitation ``R`` of the parameter-error dynamics
        ``Phi' ~ -Gamma R Phi``.
    time_constant : float
        The requested time constant (s) of each parameter's own convergence.
    mode_time_constants : numpy.ndarray, shape (r,)
        Time constants (s) of the modes of ``Gamma R``, slowest first; ``inf`` for parameter
        combinations the sample does not excite (not identifiable from it).
    error_time_constant : float
        Slowest time constant (s) of the tracking-error dynamics; averaging needs
        ``time_constant`` well above it (``time_constant / error_time_constant`` of 5 or more).
    """

    gamma: np.ndarray
    excitation: np.ndarray
    time_constant: float
    mode_time_constants: np.ndarray
    error_time_constant: float


def adaptation_gains(regressor, dt: float, kp, kv, psi, *, time_constant: float,
                     parameter_names: Sequence[str] | None = None) -> AdaptationGains:
    """Diagonal ``Gamma`` that makes each parameter estimate converge with a chosen time constant.

    Reasoning. With the adaptive law (eqs 3.16, 3.26) the errors obey
    ``X' = A X + B U^T Phi``, ``E1 = C X``, ``Phi' = -Gamma U E1`` with ``U^T = M_o^-1 Y`` (n x r).
    When adaptation is slow compared with the tracking-error dynamics, ``Phi`` is nearly
    constant while ``X`` responds, so ``E1_i = G_i * (sum_l U_il Phi_l)`` where ``G_i`` is the
    SPR filter ``(s + psi_i)/(s^2 + kv_i s + kp_i)`` of eq 3.11 and ``*`` is convolution. Averaging
    over the sample trajectory gives the linear parameter-error dynamics::

        Phi' = -Gamma R Phi,   R_jl = mean_t sum_i U_ij(t) [G_i * U_il](t),

    and only the symmetric part of ``R`` changes ``Phi^T Gamma^-1 Phi``. The rule sets
    ``Gamma_jj = 1 / (time_constant * R_jj)``, so each parameter on its own (the diagonal of
    ``Gamma R``) decays as ``exp(-t / time_constant)``, whatever its units or magnitude. (A
    parameter's magnitude does not set its convergence speed in this linear dynamics; the
    regressor does: ``M_o^-1 Y`` is about ``acceleration / mass`` for a mass parameter, which
    is why a gain of 1 on a 100 kg mass barely moves it.) Correlated regressor columns couple
    the parameters; the modes of ``Gamma R`` are reported, and a mode with time constant
    ``inf`` is a combination the trajectory cannot identify (e.g. eq 3.29's equal columns).
    For slowly varying signals ``R`` tends to ``mean U diag(psi/kp) U^T`` (the DC gain of ``G``);
    for a sinusoid of frequency ``w`` it weights by ``Re G(jw)``, which SPR keeps positive.

    Parameters
    ----------
    regressor : array_like, shape (K, n, r)
        Samples of ``M_o^-1 Y`` (eq 3.26) along a representative trajectory, every ``dt``
        seconds; ``n = 1`` may be given as shape (K, r).
    dt : float
        Sample period in s.
    kp, kv, psi : float or array_like, shape (n,)
        The controller's gains; ``(s + psi)/(s^2 + kv s + kp)`` must be SPR.
    time_constant : float
        Desired convergence time constant (s) of each parameter; should exceed the error
        dynamics' time constant several times (see ``error_time_constant``).
    parameter_names : sequence of str, optional
        Names for messages.

    Returns
    -------
    AdaptationGains

    Raises
    ------
    ConfigError
        Bad shapes or values, a non-SPR filter, or a parameter the sample does not excite.

    Examples
    --------
    A constant scalar regressor ``u = 0.1`` (one joint, one parameter) filtered by the DC gain
    ``psi/kp`` gives ``R = u^2 psi/kp`` and ``Gamma = kp / (T u^2 psi)``:

    >>> import numpy as np
    >>> g = adaptation_gains(np.full((200, 1, 1), 0.1), 0.01, 36.0, 8.0, 4.0, time_constant=10.0)
    >>> round(float(g.gamma[0]), 6)
    90.0
    """
    spr = require_spr(kp, kv, psi)
    n = spr.kp.shape[0]
    try:
        samples = np.asarray(regressor, dtype=float)
    except (TypeError, ValueError) as error:
        raise ConfigError("regressor must be a numeric array of shape (K, n, r), "
                          f"got {type(regressor).__name__}") from error
    if samples.ndim == 2 and n == 1:
        samples = samples[:, None, :]
    if samples.ndim != 3 or samples.shape[1] != n or samples.shape[0] < 2 or samples.shape[2] < 1:
        raise ConfigError(f"regressor must have shape (K >= 2, n={n}, r) (samples of M_o^-1 Y), got {samples.shape}")
    if not np.all(np.isfinite(samples)):
        raise ConfigError("regressor contains non-finite entries; check the sample trajectory")
    for name, value in (("dt", dt), ("time_constant", time_constant)):
        if (isinstance(value, bool) or not isinstance(value, (int, float, np.floating, np.integer))
                or not (np.isfinite(value) and value > 0)):
            raise ConfigError(f"{name} must be a positive number of seconds, got {value!r}")
    K, _, r = samples.shape
    names = tuple(f"parameter {j}" for j in range(r)) if parameter_names is None else tuple(parameter_names)
    if len(names) != r:
        raise ConfigError(f"parameter_names has {len(names)} entries but the regressor has {r} columns")

    from scipy.signal import lsim

    times = dt * np.arange(K)
    filtered = np.empty_like(samples)
    for i in range(n):
        a = np.array([[0.0, 1.0], [-spr.kp[i], -spr.kv[i]]])
        b = np.array([[0.0], [1.0]])
        c = np.array([[spr.psi[i], 1.0]])
        # One copy of joint i's filter per regressor column, started at its steady state.
        system = (np.kron(np.eye(r), a), np.kron(np.eye(r), b), np.kron(np.eye(r), c), np.zeros((r, r)))
        x0 = np.kron(np.eye(r), -np.linalg.solve(a, b)) @ samples[0, i]
        _, out, _ = lsim(system, samples[:, i, :], times, X0=x0)
        filtered[:, i, :] = np.reshape(out, (K, r))
    excitation = np.einsum("kij,kil->jl", samples, filtered) / K
    excitation = 0.5 * (excitation + excitation.T)
    diagonal = np.diag(excitation)
    scale = np.max(np.abs(diagonal))
    for j in range(r):
        if not diagonal[j] > 1e-12 * max(scale, np.finfo(float).tiny):
            raise ConfigError(f"{names[j]} is not excited by the sample trajectory (R_jj = {diagonal[j]:.3g}); use a "
                              "trajectory that moves it, or set its adaptation gain by hand")
    gamma = 1.0 / (time_constant * diagonal)
    # Gamma R is similar to the symmetric Gamma^1/2 R Gamma^1/2.
    root = np.sqrt(gamma)
    rates = np.linalg.eigvalsh(root[:, None] * excitation * root[None, :])
    excited = rates > 1e-10 * rates.max()
    modes = np.full(r, np.inf)
    modes[excited] = 1.0 / rates[excited]
    modes = np.sort(modes)[::-1]
    poles = np.concatenate([np.roots([1.0, kv_i, kp_i]) for kp_i, kv_i in zip(spr.kp, spr.kv)])
    return AdaptationGains(gamma=_readonly(gamma), excitation=_readonly(excitation), time_constant=float(time_constant),
                           mode_time_constants=_readonly(modes), error_time_constant=float(1.0 / np.min(-poles.real)))
