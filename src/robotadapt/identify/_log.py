"""Reading a log (CSV, Parquet, netCDF or a DataFrame) and preparing it for a fit.

Preparation is zero-phase (forward-backward) filtering with :func:`scipy.signal.sosfiltfilt`
and central differences (:func:`numpy.gradient`):

* the filter is a Butterworth low-pass of order :data:`FILTER_ORDER`;
* its cut-off is chosen by a stated rule (Gautier's, 1997): ``f_c = CUTOFF_FACTOR * f_motion``,
  where ``f_motion`` is the frequency below which :data:`ENERGY_FRACTION` of the spectral
  energy of the (detrended) positions lies, the largest over the coordinates, and at most
  ``0.4 f_s``; an explicit ``cutoff`` overrides it;
* velocities (unless logged) are the derivative of the filtered positions, accelerations
  (unless logged) the derivative of the filtered velocities;
* the torques are filtered with the same filter (parallel filtering), so that ``tau`` and the
  regressor see the same distortion;
* samples within two cut-off periods of either end (the filter's transient) are dropped, and
  the rest decimated by ``floor(f_s / (DECIMATION_RATE * f_c))`` so that the remaining
  residuals are close to independent (standard errors assume they are).
"""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
import scipy.signal

from ..errors import ConfigError

FILTER_ORDER = 4
CUTOFF_FACTOR = 5.0
ENERGY_FRACTION = 0.99
DECIMATION_RATE = 5.0
MIN_RAW_SAMPLES = 100
"""Fewest samples a log may have (the filter's transients alone take tens)."""
UNIFORM_TOLERANCE = 1e-3
"""Largest relative spread of the sampling interval accepted (the filters need uniform sampling)."""


class LogError(ConfigError):
    """A log that cannot be used: unreadable, missing columns, too short or badly sampled."""


def _read_netcdf(path: Path) -> dict:
    from scipy.io import netcdf_file

    with netcdf_file(path, "r", mmap=False) as handle:
        columns = {}
        for name, variable in handle.variables.items():
            label = getattr(variable, "long_name", name)
            label = label.decode() if isinstance(label, bytes) else label
            columns["t" if name == "time" else label] = np.array(variable[:], dtype=float)
    return columns


def read_columns(log) -> dict:
    """``{column: (N,) float array}`` of a log given as a path or a pandas DataFrame.

    Parameters
    ----------
    log : str, pathlib.Path or pandas.DataFrame
        ``.csv``, ``.parquet`` / ``.pq`` or ``.nc`` (netCDF-3 as written by
        :func:`robotadapt.sim.export.write_netcdf`, whose ``time`` variable becomes ``t``).

    Raises
    ------
    LogError
        For a missing file, an unknown suffix or a file that cannot be parsed.
    """
    if hasattr(log, "columns") and hasattr(log, "to_numpy"):
        return {str(name): np.asarray(log[name], dtype=float) for name in log.columns}
    path = Path(log)
    if not path.is_file():
        raise LogError(f"log file {str(path)!r} does not exist")
    suffix = path.suffix.lower()
    try:
        if suffix == ".csv":
            import pandas as pd

            frame = pd.read_csv(path)
        elif suffix in (".parquet", ".pq"):
            import pandas as pd

            frame = pd.read_parquet(path)
        elif suffix in (".nc", ".netcdf", ".cdf"):
            return _read_netcdf(path)
        else:
            raise LogError(f"log {str(path)!r}: unknown format {suffix!r}; use .csv, .parquet or .nc")
    except LogError:
        raise
    except Exception as error:  # noqa: BLE001 -- any parser failure is a bad file
        raise LogError(f"log {str(path)!r} could not be read: {type(error).__name__}: {error}") from None
    return read_columns(frame)


@dataclasses.dataclass(frozen=True)
class Log:
    """Samples of one run, shapes ``(N,)`` for ``t`` and ``(N, n_dof)`` for the rest (SI units)."""

    t: np.ndarray
    q: np.ndarray
    qd: np.ndarray | None
    qdd: np.ndarray | None
    tau: np.ndarray

    @property
    def n_samples(self) -> int:
        return self.t.shape[0]


def _column(columns, prefix, names, index):
    for key in (*(f"{prefix}_{name}" for name in names), f"{prefix}_{index + 1}"):
        if key in columns:
            return columns[key]
    return None


def load_log(log, coordinate_names, aliases=None) -> Log:
    """The samples of a log for a model with these coordinates.

    Columns: ``t``, ``q_<c>``, ``tau_<c>`` and optionally ``qd_<c>``, ``qdd_<c>`` for each
    coordinate name ``<c>``; ``<c>`` may also be the coordinate's alias (e.g. ``theta1``, ``x``
    for the SAM models, whatever chain they are built on) or its 1-based number.

    Raises
    ------
    LogError
        Naming every missing column, or for non-finite values.
    """
    columns = read_columns(log)
    missing = []
    if "t" not in columns:
        missing.append("t")
    arrays = {}
    for prefix, required in (("q", True), ("qd", False), ("qdd", False), ("tau", True)):
        found = [_column(columns, prefix, (name,) if aliases is None else (name, aliases[k]), k)
                 for k, name in enumerate(coordinate_names)]
        if required:
            missing += [f"{prefix}_{name}" for name, value in zip(coordinate_names, found) if value is None]
        arrays[prefix] = None if any(v is None for v in found) else np.column_stack(found)
    if missing:
        raise LogError(f"the log lacks the column(s) {missing} for the model's coordinates "
                       f"{list(coordinate_names)}; it has {sorted(columns)}")
    data = Log(t=np.asarray(columns["t"], dtype=float), **arrays)
    for field in ("t", "q", "qd", "qdd", "tau"):
        value = getattr(data, field)
        if value is not None and not np.all(np.isfinite(value)):
            rows = np.flatnonzero(~np.all(np.isfinite(value.reshape(value.shape[0], -1)), axis=1))
            raise LogError(f"the log's {field} has non-finite values at rows {rows[:5].tolist()}; "
                           f"drop or interpolate those samples")
    return data


@dataclasses.dataclass(frozen=True)
class Preparation:
    """What was done to a log: filter, cut-off and decimation, for the output files."""

    filter: str
    cutoff_hz: float
    cutoff_rule: str
    motion_bandwidth_hz: float
    sample_rate_hz: float
    decimation: int
    trimmed: int
    derivatives: str

    def to_dict(self) -> dict:
        return dataclasses.asdict(self)


def motion_bandwidth(q, sample_rate) -> float:
    """Frequency (Hz) below which :data:`ENERGY_FRACTION` of the detrended positions' energy lies (max over coordinates)."""
    detrended = scipy.signal.detrend(np.asarray(q, dtype=float), axis=0)
    spectrum = np.abs(np.fft.rfft(detrended, axis=0)) ** 2
    frequencies = np.fft.rfftfreq(detrended.shape[0], 1.0 / sample_rate)
    total = np.sum(spectrum, axis=0)
    out = 0.0
    for k in range(spectrum.shape[1]):
        if total[k] <= 0.0:
            continue
        cumulative = np.cumsum(spectrum[:, k]) / total[k]
        out = max(out, float(frequencies[np.searchsorted(cumulative, ENERGY_FRACTION)]))
    return max(out, frequencies[1])


def prepare(data: Log, *, cutoff: float | None = None, decimate: int | None = None,
            derivatives: str = "auto", min_samples: int = 1):
    """Filter, differentiate, trim and decimate a log (module docstring).

    Parameters
    ----------
    data : Log
    cutoff : float, optional
        Low-pass cut-off (Hz); default by the rule.
    decimate : int, optional
        Keep every ``decimate``-th sample; default by the rule.
    derivatives : {"auto", "log", "filter"}
        ``"log"``: use the logged ``qd``/``qdd`` (filtered); ``"filter"``: differentiate the
        positions; ``"auto"``: logged where present.
    min_samples : int
        Fewest samples the prepared data may have.

    Returns
    -------
    (q, qd, qdd, tau, t), Preparation
        Arrays of shape ``(N', n_dof)`` (``t``: ``(N',)``).

    Raises
    ------
    LogError
        For non-uniform or too few samples, or a cut-off above the Nyquist frequency.
    """
    if derivatives not in ("auto", "log", "filter"):
        raise ConfigError(f"derivatives must be 'auto', 'log' or 'filter', got {derivatives!r}")
    t = data.t
    if t.shape[0] < max(MIN_RAW_SAMPLES, min_samples):
        raise LogError(f"the log has {t.shape[0]} samples; identification needs at least "
                       f"{max(MIN_RAW_SAMPLES, min_samples)}")
    steps = np.diff(t)
    step = float(np.median(steps))
    if step <= 0.0 or np.max(np.abs(steps - step)) > UNIFORM_TOLERANCE * step:
        raise LogError(f"the log's time column is not uniformly sampled (steps from {steps.min():g} to "
                       f"{steps.max():g} s); resample it to a fixed step first")
    rate = 1.0 / step
    bandwidth = motion_bandwidth(data.q, rate)
    if cutoff is None:
        cutoff = min(CUTOFF_FACTOR * bandwidth, 0.4 * rate)
        rule = (f"{CUTOFF_FACTOR:g} x the motion bandwidth ({ENERGY_FRACTION:.0%} of the position "
                f"spectrum's energy), at most 0.4 f_s")
    else:
        rule = "given"
    if not 0.0 < cutoff < 0.5 * rate:
        raise LogError(f"cut-off {cutoff!r} Hz must lie in (0, {0.5 * rate:g}) Hz (the Nyquist frequency)")
    sos = scipy.signal.butter(FILTER_ORDER, cutoff, fs=rate, output="sos")

    def smooth(x):
        return scipy.signal.sosfiltfilt(sos, x, axis=0)

    q = smooth(data.q)
    use_qd = data.qd is not None and derivatives in ("auto", "log")
    use_qdd = data.qdd is not None and derivatives in ("auto", "log")
    if derivatives == "log" and (data.qd is None or data.qdd is None):
        raise LogError("derivatives='log' needs qd_<c> and qdd_<c> columns in the log")
    qd = smooth(data.qd) if use_qd else np.gradient(q, step, axis=0)
    qdd = smooth(data.qdd) if use_qdd else np.gradient(qd, step, axis=0)
    tau = smooth(data.tau)
    trim = int(np.ceil(2.0 * rate / cutoff))
    if decimate is None:
        decimate = max(1, int(np.floor(rate / (DECIMATION_RATE * cutoff))))
    if int(decimate) < 1:
        raise ConfigError(f"decimate must be a positive integer, got {decimate!r}")
    keep = slice(trim, t.shape[0] - trim, int(decimate))
    out = tuple(x[keep] for x in (q, qd, qdd, tau, t))
    if out[0].shape[0] < min_samples:
        raise LogError(
            f"after trimming {trim} samples at each end and decimating by {decimate}, {out[0].shape[0]} samples "
            f"remain; the fit needs at least {min_samples}: log a longer run or pass a smaller decimate"
        )
    derived = "logged" if use_qd and use_qdd else ("differentiated" if not (use_qd or use_qdd) else "mixed")
    return out, Preparation(
        filter=f"Butterworth low-pass, order {FILTER_ORDER}, zero-phase (scipy.signal.sosfiltfilt)",
        cutoff_hz=float(cutoff), cutoff_rule=rule, motion_bandwidth_hz=float(bandwidth), sample_rate_hz=rate,
        decimation=int(decimate), trimmed=trim, derivatives=derived,
    )
