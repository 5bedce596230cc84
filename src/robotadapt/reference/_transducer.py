"""A force transducer between the operator's hand and the admittance, and filters after it.

The SAM's handle carries force transducers (thesis Chapter 1, Fig. 1.3) whose reading, not the
operator's true force, drives the admittance. :class:`ForceTransducer` models one sample of such
a reading; the filters (:class:`SOSFilter`, built by :func:`first_order_low_pass`,
:func:`second_order_low_pass` and :func:`butterworth`, and :class:`KalmanForceFilter`) may then
smooth it before the admittance. All are immutable equinox modules whose numbers are pytree
leaves; their evolving state is passed in and handed back (``init(...) -> state``,
``measure/step(state, ...) -> (..., state)``), and the noise is drawn from a JAX PRNG key, so a
run is deterministic given its key and ``vmap`` over keys and noise levels needs no
recompilation. Formulas and the sources of the default levels: ``docs/reference.md`` section 8.
"""

from __future__ import annotations

from .. import _jax  # noqa: F401 -- JAX's 64-bit mode on before any array (robotadapt._jax)

import abc

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np

from ..errors import ConfigError
from ._trajectory import is_traced

from ._datasheet import (  # noqa: F401 -- the datasheet figures are part of this module's namespace
    MINI45_RANGE,
    MINI45_RESOLUTION,
    TYPICAL_COLOURED_STD,
    TYPICAL_COLOURED_TIME_CONSTANT,
    TYPICAL_DRIFT_STD,
    TYPICAL_LAG_TIME_CONSTANT,
    TYPICAL_QUANTUM,
    TYPICAL_WHITE_STD,
)


def _leaf(value, name, low=0.0, high=None, unit=""):
    """``value`` as a float array leaf; concrete values must be finite and in ``[low, high]``."""
    array = jnp.asarray(value, dtype=float)
    if not is_traced(array):
        numbers = np.asarray(array)
        bad = ~np.isfinite(numbers) | (numbers < low) | (False if high is None else numbers > high)
        if np.any(bad):
            bound = f"in [{low}, {high}]" if high is not None else f">= {low}"
            raise ConfigError(f"{name} must be finite and {bound} {unit}, per force component or one number; "
                              f"got {numbers.tolist()}")
    return array


def _decay(time_constant, dt):
    """``exp(-dt / time_constant)``, and exactly 0 for ``time_constant = 0`` (with a finite gradient)."""
    positive = time_constant > 0
    return jnp.where(positive, jnp.exp(-dt / jnp.where(positive, time_constant, 1.0)), 0.0)


class TransducerState(eqx.Module):
    """The evolving state of a :class:`ForceTransducer`, each ``(m,)`` (N).

    ``lag``: the first-order lag's output; ``coloured``: the Gauss-Markov noise; ``drift``: the
    random walk; ``output``: the last reading (held during a dropout).
    """

    lag: jax.Array
    coloured: jax.Array
    drift: jax.Array
    output: jax.Array


class ForceTransducer(eqx.Module):
    """A sampled force sensor: finite bandwidth, bias, drift, coloured and white noise, quantisation, dropouts.

    At each sample ``k`` (period ``dt``) the true handle force ``F_k`` (N, shape ``(m,)``) is read as::

        y_k = a y_{k-1} + (1 - a) F_k,               a = exp(-dt / T_lag)   (first-order lag)
        r_k = y_k + b + d_k + c_k + sigma_w w_k                              (bias, drift, coloured, white)
        z_k = Q round(r_k / Q)                                               (quantisation, Q > 0)
        out_k = out_{k-1} with probability p, else z_k                       (dropout: hold the last sample)

    with ``d_{k+1} = d_k + sigma_d sqrt(dt) n_k`` (random walk from ``d_0 = 0``:
    ``Var d_k = sigma_d^2 t_k``) and ``c_{k+1} = phi c_k + sigma_c sqrt(1 - phi^2) n'_k``,
    ``phi = exp(-dt / T_c)`` (first-order Gauss-Markov, started from its stationary law:
    ``Var c_k = sigma_c^2``, correlation ``phi^j`` at lag ``j``); ``w, n, n'`` are independent
    standard normal draws. The lag is the exact discretisation of ``T_lag y' = F - y`` with the
    force held over the sample period ending at the sample (``T_lag = 0``: no lag, ``y_k = F_k``).
    Each number is a scalar or one per force component.

    The defaults are a typical 6-axis load cell: the ATI Mini45 (calibration SI-290-10,
    range +-290 N on ``F_x, F_y``): ``white_std`` = its published resolution, 1/8 N, read as
    one standard deviation; ``quantum`` = a 16-bit converter over the range, 8.85e-3 N. The
    coloured noise (0.05 N, 0.05 s), the drift (0.01 N/sqrt(s)) and the 500 Hz bandwidth are
    typical values chosen here (load-cell datasheets do not state them); bias and dropouts
    default to none. :meth:`ideal` is the transducer that reads the force exactly.

    Parameters
    ----------
    white_std : array_like, (m,) or scalar
        ``sigma_w`` (N).
    coloured_std : array_like
        ``sigma_c`` (N), the stationary standard deviation of the coloured noise.
    coloured_time_constant : array_like
        ``T_c`` (s), its correlation time (0: white).
    bias : array_like
        ``b`` (N), a constant offset (any sign).
    drift_std : array_like
        ``sigma_d`` (N/sqrt(s)), the random walk's intensity.
    quantum : array_like
        ``Q`` (N), the resolution of the converter (0: none).
    lag_time_constant : array_like
        ``T_lag`` (s), ``1 / (2 pi f_bandwidth)`` (0: none).
    dropout_probability : array_like
        ``p`` in ``[0, 1]``, per sample (and per component).

    Examples
    --------
    >>> import jax, jax.numpy as jnp
    >>> sensor = ForceTransducer.ideal()
    >>> state = sensor.init(jax.random.PRNGKey(0), jnp.array([1.0, -2.0]))
    >>> reading, state = sensor.measure(state, jax.random.PRNGKey(1), jnp.array([3.0, 4.0]), 1e-3)
    >>> [float(v) for v in reading]
    [3.0, 4.0]
    """

    white_std: jax.Array
    coloured_std: jax.Array
    coloured_time_constant: jax.Array
    bias: jax.Array
    drift_std: jax.Array
    quantum: jax.Array
    lag_time_constant: jax.Array
    dropout_probability: jax.Array

    def __init__(self, white_std=TYPICAL_WHITE_STD, coloured_std=TYPICAL_COLOURED_STD,
                 coloured_time_constant=TYPICAL_COLOURED_TIME_CONSTANT, bias=0.0, drift_std=TYPICAL_DRIFT_STD,
                 quantum=TYPICAL_QUANTUM, lag_time_constant=TYPICAL_LAG_TIME_CONSTANT, dropout_probability=0.0):
        self.white_std = _leaf(white_std, "white_std", unit="N")
        self.coloured_std = _leaf(coloured_std, "coloured_std", unit="N")
        self.coloured_time_constant = _leaf(coloured_time_constant, "coloured_time_constant", unit="s")
        self.bias = _leaf(bias, "bias", low=-np.inf, unit="N")
        self.drift_std = _leaf(drift_std, "drift_std", unit="N/sqrt(s)")
        self.quantum = _leaf(quantum, "quantum", unit="N")
        self.lag_time_constant = _leaf(lag_time_constant, "lag_time_constant", unit="s")
        self.dropout_probability = _leaf(dropout_probability, "dropout_probability", high=1.0)

    @classmethod
    def ideal(cls) -> ForceTransducer:
        """A transducer that reads the sampled force exactly (every level 0)."""
        return cls(0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0)

    def init(self, key, force0) -> TransducerState:
        """The state before the first sample: at rest at ``force0`` (N, ``(m,)``), zero drift,
        coloured noise drawn from its stationary law with ``key``."""
        force0 = jnp.asarray(force0, dtype=float)
        coloured = self.coloured_std * jax.random.normal(key, force0.shape)
        return TransducerState(lag=force0, coloured=coloured, drift=jnp.zeros_like(force0), output=force0)

    def measure(self, state: TransducerState, key, force, dt) -> tuple[jax.Array, TransducerState]:
        """One reading of the true ``force`` (N, ``(m,)``) at the next sample, ``dt`` (s) after the last.

        Returns
        -------
        reading : jax.Array, shape (m,)
            ``out_k`` (N).
        state : TransducerState
            For the next sample.
        """
        force = jnp.asarray(force, dtype=float)
        white_key, coloured_key, drift_key, dropout_key = jax.random.split(key, 4)
        a = _decay(self.lag_time_constant, dt)
        lag = a * state.lag + (1.0 - a) * force
        raw = lag + self.bias + state.drift + state.coloured + self.white_std * jax.random.normal(white_key, force.shape)
        positive = self.quantum > 0
        safe = jnp.where(positive, self.quantum, 1.0)
        quantised = jnp.where(positive, jnp.round(raw / safe) * safe, raw)
        dropped = jax.random.uniform(dropout_key, force.shape) < self.dropout_probability
        output = jnp.where(dropped, state.output, quantised)
        phi = _decay(self.coloured_time_constant, dt)
        coloured = phi * state.coloured + self.coloured_std * jnp.sqrt(1.0 - phi**2) * jax.random.normal(
            coloured_key, force.shape)
        drift = state.drift + self.drift_std * jnp.sqrt(dt) * jax.random.normal(drift_key, force.shape)
        return output, TransducerState(lag=lag, coloured=coloured, drift=drift, output=output)


class AbstractForceFilter(eqx.Module):
    """A discrete filter of the transducer's readings, run at the sample period ``dt``.

    ``init(force0) -> state`` starts it in steady state at ``force0``; ``step(state, reading)
    -> (force, force_rate, state)`` gives the filtered force (N, ``(m,)``) and, where the filter
    has a model of it, the force rate (N/s, ``(m,)``; ``None`` otherwise).
    """

    dt: eqx.AbstractVar[float]

    @abc.abstractmethod
    def init(self, force0):
        """The state at rest at ``force0`` (N, ``(m,)``)."""

    @abc.abstractmethod
    def step(self, state, reading):
        """``(force, force_rate or None, state)`` after one reading (N, ``(m,)``)."""


def _check_dt(dt):
    if is_traced(dt) or not (np.isfinite(float(dt)) and float(dt) > 0):
        raise ConfigError(f"dt must be a concrete sample period > 0 s, got {dt!r}")
    return float(dt)


class SOSFilter(AbstractForceFilter):
    """A linear IIR filter as a cascade of second-order sections (direct form II transposed).

    Section ``s`` has ``H_s(z) = (b0 + b1 z^-1 + b2 z^-2) / (1 + a1 z^-1 + a2 z^-2)``, the row
    ``[b0, b1, b2, 1, a1, a2]`` of ``sos`` (scipy's layout); the components are filtered
    independently. Build one with :func:`first_order_low_pass`, :func:`second_order_low_pass`
    or :func:`butterworth`, or from any scipy design (``signal.butter(..., output="sos")``).

    Parameters
    ----------
    sos : array_like, shape (S, 6)
        The sections, ``a0 = 1``; the DC gain must be finite.
    dt : float
        Sample period the filter was designed for (s).

    Examples
    --------
    >>> import jax.numpy as jnp
    >>> lag = first_order_low_pass(0.1, 0.01)
    >>> state = lag.init(jnp.zeros(1))
    >>> force, rate, state = lag.step(state, jnp.ones(1))
    >>> round(float(force[0]), 6), rate   # 1 - exp(-0.1); no rate model
    (0.095163, None)
    """

    sos: jax.Array
    dt: float = eqx.field(static=True)

    def __init__(self, sos, dt):
        self.dt = _check_dt(dt)
        self.sos = jnp.asarray(sos, dtype=float)
        if self.sos.ndim != 2 or self.sos.shape[1] != 6 or self.sos.shape[0] < 1:
            raise ConfigError(f"sos must have shape (S, 6), rows [b0, b1, b2, 1, a1, a2], got {self.sos.shape}")
        if not is_traced(self.sos):
            values = np.asarray(self.sos)
            if not np.all(np.isfinite(values)) or not np.allclose(values[:, 3], 1.0):
                raise ConfigError(f"sos must be finite with a0 = 1 in every section, got {values.tolist()}")
            if np.any(np.abs(values[:, 3:].sum(axis=1)) < 1e-300):
                raise ConfigError("a section has a pole at z = 1 (infinite DC gain); the filter cannot start at rest")

    def init(self, force0):
        u = jnp.asarray(force0, dtype=float)
        states = []
        for b0, b1, b2, _, a1, a2 in self.sos:
            y = (b0 + b1 + b2) / (1.0 + a1 + a2) * u
            states.append(jnp.stack([b1 * u - a1 * y + b2 * u - a2 * y, b2 * u - a2 * y]))
            u = y
        return jnp.stack(states)

    def step(self, state, reading):
        u = jnp.asarray(reading, dtype=float)
        states = []
        for section in range(self.sos.shape[0]):
            b0, b1, b2, _, a1, a2 = (self.sos[section, i] for i in range(6))
            z0, z1 = state[section, 0], state[section, 1]
            y = b0 * u + z0
            states.append(jnp.stack([b1 * u - a1 * y + z1, b2 * u - a2 * y]))
            u = y
        return u, None, jnp.stack(states)


def first_order_low_pass(time_constant, dt) -> SOSFilter:
    """``y_k = a y_{k-1} + (1 - a) u_k``, ``a = exp(-dt / T)``: the exact first-order lag ``T y' = u - y``
    with the input held over the period ending at each sample (DC gain 1). ``time_constant`` T in s, > 0."""
    dt = _check_dt(dt)
    time_constant = _leaf(time_constant, "time_constant", unit="s")
    if not is_traced(time_constant) and not float(time_constant) > 0:
        raise ConfigError(f"time_constant must be > 0 s, got {float(time_constant)!r}")
    a = jnp.exp(-dt / time_constant)
    return SOSFilter(jnp.stack([1.0 - a, 0.0 * a, 0.0 * a, 1.0 + 0.0 * a, -a, 0.0 * a])[None, :], dt)


def second_order_low_pass(bandwidth, dt, damping=1.0) -> SOSFilter:
    """``w^2 / (s^2 + 2 zeta w s + w^2)`` by the bilinear (Tustin) transform, no prewarping (DC gain 1).

    ``bandwidth`` w in rad/s and ``damping`` zeta > 0 are concrete (scipy designs it at build
    time); ``damping = 1`` is the critically damped filter of :func:`admittance`'s
    ``filter_bandwidth``, here in discrete time.
    """
    dt = _check_dt(dt)
    for name, value, unit in (("bandwidth", bandwidth, "rad/s"), ("damping", damping, "")):
        if is_traced(value) or not (np.isfinite(float(value)) and float(value) > 0):
            raise ConfigError(f"{name} must be a concrete number > 0 {unit}, got {value!r}")
    from scipy import signal  # here, not at the top: importing scipy.signal costs about a second

    w, zeta = float(bandwidth), float(damping)
    b, a = signal.bilinear([w * w], [1.0, 2.0 * zeta * w, w * w], fs=1.0 / dt)
    return SOSFilter(np.concatenate([b / a[0], a / a[0]])[None, :], dt)


def butterworth(order: int, cutoff, dt) -> SOSFilter:
    """A Butterworth low-pass of ``order`` with ``-3 dB`` at ``cutoff`` (Hz), designed by
    ``scipy.signal.butter(order, cutoff, fs=1/dt, output="sos")`` (bilinear transform with
    prewarping at the cutoff), run as :class:`SOSFilter`."""
    dt = _check_dt(dt)
    if isinstance(order, bool) or not isinstance(order, (int, np.integer)) or not 1 <= order <= 12:
        raise ConfigError(f"order must be an integer in 1..12, got {order!r}")
    nyquist = 0.5 / dt
    if is_traced(cutoff) or not (np.isfinite(float(cutoff)) and 0 < float(cutoff) < nyquist):
        raise ConfigError(f"cutoff must be a concrete frequency in (0, {nyquist:g}) Hz (below Nyquist for "
                          f"dt = {dt:g} s), got {cutoff!r}")
    from scipy import signal

    return SOSFilter(signal.butter(int(order), float(cutoff), fs=1.0 / dt, output="sos"), dt)


class KalmanState(eqx.Module):
    """The Kalman filter's prior for the next reading: ``mean (m, 2)`` = (force N, rate N/s) per
    component, and the shared ``covariance (2, 2)``."""

    mean: jax.Array
    covariance: jax.Array


class KalmanForceFilter(AbstractForceFilter):
    """A Kalman filter of the force on a force/force-rate model (each component on its own).

    The model: the force rate is a random walk (white force acceleration of spectral density
    ``q = process_std^2``), the reading is the force plus white noise of variance
    ``r = measurement_std^2``::

        x = (F, F'),  x_{k+1} = A x_k + w_k,  A = [[1, dt], [0, 1]],
        Q = q [[dt^3/3, dt^2/2], [dt^2/2, dt]],   z_k = F_k + v_k,  Var v = r.

    Each :meth:`step` updates the prior with the reading (gain ``K = P H^T / (H P H^T + r)``,
    ``H = [1, 0]``), returns the posterior force and rate, and predicts the next prior
    (``A x``, ``A P A^T + Q``). It starts at ``(force0, 0)`` with ``initial_covariance``,
    by default the steady-state prior (``scipy.linalg.solve_discrete_are``), so its gain is
    constant from the first sample. Its rate estimate drives the admittance's acceleration.

    Parameters
    ----------
    process_std : float
        ``sqrt(q)`` (N/s^1.5), > 0: how fast the operator's force rate may wander.
    measurement_std : float
        ``sqrt(r)`` (N), > 0: the transducer's noise.
    dt : float
        Sample period (s).
    initial_covariance : array_like, shape (2, 2), optional
        Prior covariance of ``(F, F')`` at the first reading (N^2, N^2/s, N^2/s^2).
    """

    process_variance: jax.Array
    measurement_variance: jax.Array
    initial_covariance: jax.Array
    dt: float = eqx.field(static=True)

    def __init__(self, process_std, measurement_std, dt, initial_covariance=None):
        self.dt = _check_dt(dt)
        for name, value, unit in (("process_std", process_std, "N/s^1.5"), ("measurement_std", measurement_std, "N")):
            if is_traced(value) or not (np.isfinite(float(value)) and float(value) > 0):
                raise ConfigError(f"{name} must be a concrete number > 0 {unit}, got {value!r}")
        q, r = float(process_std) ** 2, float(measurement_std) ** 2
        self.process_variance, self.measurement_variance = jnp.asarray(q), jnp.asarray(r)
        if initial_covariance is None:
            from scipy.linalg import solve_discrete_are

            a, noise = self.transition_matrices(q, self.dt)
            initial_covariance = solve_discrete_are(a.T, np.array([[1.0], [0.0]]), noise, np.array([[r]]))
        covariance = np.asarray(initial_covariance, dtype=float)
        if covariance.shape != (2, 2) or not np.all(np.isfinite(covariance)) or \
                np.any(np.linalg.eigvalsh(0.5 * (covariance + covariance.T)) < 0):
            raise ConfigError(f"initial_covariance must be a finite positive semi-definite (2, 2) matrix, "
                              f"got {covariance.tolist()}")
        self.initial_covariance = jnp.asarray(covariance)

    @staticmethod
    def transition_matrices(process_variance, dt):
        """``(A, Q)`` of the model for a sample period ``dt`` (NumPy)."""
        return (np.array([[1.0, dt], [0.0, 1.0]]),
                process_variance * np.array([[dt**3 / 3.0, dt**2 / 2.0], [dt**2 / 2.0, dt]]))

    def init(self, force0):
        force0 = jnp.asarray(force0, dtype=float)
        return KalmanState(mean=jnp.stack([force0, jnp.zeros_like(force0)], axis=-1),
                           covariance=self.initial_covariance)

    def step(self, state, reading):
        dt, q = self.dt, self.process_variance
        p = state.covariance
        gain = p[:, 0] / (p[0, 0] + self.measurement_variance)
        innovation = jnp.asarray(reading, dtype=float) - state.mean[:, 0]
        mean = state.mean + innovation[:, None] * gain[None, :]
        p = p - gain[:, None] * p[0][None, :]
        force, rate = mean[:, 0], mean[:, 1]
        a = jnp.array([[1.0, dt], [0.0, 1.0]])
        noise = q * jnp.array([[dt**3 / 3.0, dt**2 / 2.0], [dt**2 / 2.0, dt]])
        predicted = KalmanState(mean=jnp.stack([force + dt * rate, rate], axis=-1), covariance=a @ p @ a.T + noise)
        return force, rate, predicted
