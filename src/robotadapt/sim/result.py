"""The record of a closed-loop simulation."""

from __future__ import annotations

import equinox as eqx
import jax
import numpy as np

from ..errors import SimulationError

STATUS_OK = 0
STATUS_MESSAGES = {
    0: "completed",
    1: "the plant state became non-finite",
    2: "the plant left its model's valid region (e.g. an unreachable or singular pose)",
    3: "the plant state exceeded the divergence bound",
    4: "the controller produced a non-finite generalized force",
}


class SimulationResult(eqx.Module):
    """Time series of one run (or a batch of runs, with leading batch dimensions).

    Samples are at the controller's instants ``t[k]``; ``q, qd`` are the plant's true state
    there, ``qdd`` its acceleration at the start of the interval, ``tau`` the generalized
    forces held over ``[t[k], t[k+1])`` and ``estimates`` the controller's model parameters
    used at ``t[k]``.

    Attributes
    ----------
    t : (N,) s
    q, qd, qdd : (N, n)
    q_desired, qd_desired, qdd_desired : (N, n)
    tau : (N, n) N m or N
    estimates : (N, k)
    status : int
        0 on success, else a key of :data:`STATUS_MESSAGES`; the run is frozen from the failure on.
    failure_time : float
        Time at which the failure was detected (s); ``nan`` on success.
    failure_q, failure_qd : (n,)
        The offending state.
    coordinate_names, parameter_names : tuple of str
    """

    t: jax.Array
    q: jax.Array
    qd: jax.Array
    qdd: jax.Array
    q_desired: jax.Array
    qd_desired: jax.Array
    qdd_desired: jax.Array
    tau: jax.Array
    estimates: jax.Array
    status: jax.Array
    failure_time: jax.Array
    failure_q: jax.Array
    failure_qd: jax.Array
    coordinate_names: tuple = eqx.field(static=True)
    parameter_names: tuple = eqx.field(static=True)

    @property
    def error(self):
        """Tracking error ``E = q_d - q``, shape ``(N, n)``."""
        return self.q_desired - self.q

    @property
    def velocity_error(self):
        """``Ed = qd_d - qd``, shape ``(N, n)``."""
        return self.qd_desired - self.qd

    @property
    def ok(self) -> bool:
        """Whether every run in the result completed."""
        return bool(np.all(np.asarray(self.status) == STATUS_OK))

    def raise_for_status(self) -> None:
        """Raise :class:`SimulationError` naming the time, state and reason of the first failed run."""
        status = np.asarray(self.status)
        if np.all(status == STATUS_OK):
            return
        index = tuple(int(i) for i in np.argwhere(status != STATUS_OK)[0])
        code = int(status[index])
        where = f" (batch element {index})" if index else ""
        q = np.asarray(self.failure_q)[index]
        qd = np.asarray(self.failure_qd)[index]
        state = ", ".join(f"{name} = {a:.6g}, d{name}/dt = {b:.6g}" for name, a, b in zip(self.coordinate_names, q, qd))
        raise SimulationError(
            f"simulation stopped at t = {float(np.asarray(self.failure_time)[index]):.6g} s{where}: "
            f"{STATUS_MESSAGES[code]}; state: {state}. Check the gains, the reference's workspace "
            f"and the model's limits, or shorten the sample period"
        )
