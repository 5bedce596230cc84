"""Recorded (measured or planned) samples turned into a smooth, uniformly resampled trajectory."""

from __future__ import annotations

import numpy as np

from ..errors import ConfigError
from ._trajectory import Trajectory, UNIFORM_TOLERANCE


def _spline(t, y, smoothing, degree):
    """A fit of ``y`` (K, n) as a callable ``(times, nu) -> (len(times), n)``, the ``nu``-th derivative.

    Interpolating B-spline of ``degree`` when ``smoothing`` is None, else a cubic smoothing
    spline per column (``lam`` by GCV for ``"gcv"``).
    """
    from scipy import interpolate  # here, not at the top: scipy costs a second to import

    if smoothing is None:
        spline = interpolate.make_interp_spline(t, y, k=degree, axis=0)
        return lambda times, nu: spline(times, nu=nu)
    lam = None if smoothing == "gcv" else float(smoothing)
    columns = [interpolate.make_smoothing_spline(t, y[:, j], lam=lam) for j in range(y.shape[1])]
    return lambda times, nu: np.stack([c(times, nu=nu) for c in columns], axis=-1)


def recorded(t, q, qd=None, qdd=None, *, dt, smoothing=None, degree=None) -> Trajectory:
    """A trajectory from recorded samples, with missing derivatives taken from a fitted spline.

    Each given array is fitted with a spline in time (scipy): an interpolating B-spline of
    ``degree`` (exact data, e.g. from a planner) or, with ``smoothing``, the cubic smoothing
    spline minimising ``sum (y_k - s(t_k))^2 + lam int s''^2 dt`` (noisy measurements;
    ``scipy.interpolate.make_smoothing_spline``). Missing derivatives are the spline's
    analytic derivatives: ``qd = s_q'`` (or ``s_qd`` if ``qd`` is given), ``qdd = s_qd'`` if
    ``qd`` is given, else ``s_q''``. Everything is evaluated on the uniform grid
    ``t_0 + k dt`` up to the last recorded time, and the times are shifted to start at 0.

    Parameters
    ----------
    t : array_like, shape (K,)
        Strictly increasing recording times (s), any spacing.
    q : array_like, shape (K, n)
        Recorded positions (rad or m).
    qd, qdd : array_like, shape (K, n), optional
        Recorded velocities and accelerations, if any.
    dt : float
        Sample period of the result (s).
    smoothing : None, "gcv" or float
        ``None``: interpolate. ``"gcv"``: smoothing spline with ``lam`` chosen per coordinate
        by generalised cross-validation. A float: that ``lam`` (>= 0, units s^3).
    degree : int, optional
        Interpolating spline degree, 3 or 5 (default 5: ``qdd`` is then C^3 with error
        O(h^4) for smooth data of spacing h). The smoothing spline is always cubic (``qdd``
        piecewise linear); ``degree`` must then be omitted or 3.

    Returns
    -------
    Trajectory
        Not jittable: the fit is done eagerly with scipy.

    Raises
    ------
    ConfigError
        For mismatched shapes, non-finite data, non-increasing times, too few samples for the
        spline, or an invalid ``smoothing`` or ``degree``.

    Examples
    --------
    >>> import numpy as np
    >>> t = np.linspace(0.0, 1.0, 21)
    >>> traj = recorded(t, np.stack([t**3], axis=-1), dt=0.25)
    >>> [round(float(v), 9) for v in traj.qdd[:, 0]]   # 6 t, recovered exactly by the quintic spline
    [0.0, 1.5, 3.0, 4.5, 6.0]
    """
    t = np.asarray(t, dtype=float)
    if t.ndim != 1 or not np.isfinite(t).all():
        raise ConfigError(f"t must be a 1-D array of finite recording times, got shape {t.shape}")
    if (np.diff(t) <= 0.0).any():
        k = int(np.argmax(np.diff(t) <= 0.0))
        raise ConfigError(
            f"t must be strictly increasing; t[{k}] = {float(t[k])!r} s, t[{k + 1}] = {float(t[k + 1])!r} s"
        )
    if q is None:
        raise ConfigError("q is required: the recorded positions, shape (K, n)")
    data = {}
    for name, value in (("q", q), ("qd", qd), ("qdd", qdd)):
        if value is None:
            continue
        array = np.asarray(value, dtype=float)
        if array.ndim != 2 or array.shape[0] != t.shape[0]:
            raise ConfigError(f"{name} must have shape ({t.shape[0]}, n) to match t, got shape {array.shape}")
        if not np.isfinite(array).all():
            raise ConfigError(f"{name} must be finite")
        data[name] = array
    if len({a.shape for a in data.values()}) != 1:
        raise ConfigError(f"q, qd and qdd must have one shape, got {[a.shape for a in data.values()]}")
    if smoothing is None:
        degree = 5 if degree is None else degree
        if degree not in (3, 5):
            raise ConfigError(f"degree must be 3 or 5, got {degree!r}")
    else:
        if degree not in (None, 3):
            raise ConfigError(f"the smoothing spline is cubic: omit degree or pass 3, got {degree!r}")
        if not (smoothing == "gcv" or (isinstance(smoothing, (int, float)) and np.isfinite(smoothing)
                                       and smoothing >= 0)):
            raise ConfigError(f"smoothing must be None, 'gcv' or a finite lam >= 0, got {smoothing!r}")
        degree = 3
    needed = degree + 1 if smoothing is None else 5
    if t.shape[0] < needed:
        raise ConfigError(f"need at least {needed} samples for this spline, got {t.shape[0]}")
    if not (np.isfinite(dt) and dt > 0):
        raise ConfigError(f"dt must be a finite sample period > 0 s, got {dt!r}")
    span = t[-1] - t[0]
    n_samples = int(np.floor(span / dt * (1.0 + UNIFORM_TOLERANCE))) + 1
    if n_samples < 2:
        raise ConfigError(f"the recording lasts {float(span)!r} s, less than one sample period dt = {dt!r} s")
    grid = np.arange(n_samples) * float(dt)
    at = t[0] + grid
    fits = {name: _spline(t, array, smoothing, degree) for name, array in data.items()}
    position = fits["q"](at, 0)
    velocity = fits["qd"](at, 0) if "qd" in fits else fits["q"](at, 1)
    if "qdd" in fits:
        acceleration = fits["qdd"](at, 0)
    elif "qd" in fits:
        acceleration = fits["qd"](at, 1)
    else:
        acceleration = fits["q"](at, 2)
    return Trajectory(grid, position, velocity, acceleration, dt=dt)
