"""Pieces shared by several control laws."""

from __future__ import annotations

import jax.numpy as jnp

from ..dynamics.linalg import solve_spd
from ..errors import ModelError

REGRESSOR_SIGNALS = ("measured", "desired")


def check_regressor_signals(value: str) -> None:
    if value not in REGRESSOR_SIGNALS:
        raise ModelError(f"regressor_signals must be one of {REGRESSOR_SIGNALS}, got {value!r}")


def regressor_motion(regressor_signals: str, measurement, setpoint):
    """``(q, qd, qdd)`` the regressor is evaluated on: measured, or desired (Asmer et al.)."""
    source = measurement if regressor_signals == "measured" else setpoint
    return source.q, source.qd, source.qdd


def solve_columns(matrix, columns):
    """``matrix^-1 @ columns`` for an SPD ``matrix`` (n, n) and ``columns`` (n, k)."""
    return jnp.swapaxes(solve_spd(matrix[None], jnp.swapaxes(columns, -1, -2)), -1, -2)


def commanded_acceleration(kp, kv, errors, setpoint):
    """``a = qdd_d + Kv Ed + Kp E`` (thesis eqs 3.2, 3.22)."""
    position_error, velocity_error = errors
    return setpoint.qdd + kv * velocity_error + kp * position_error
