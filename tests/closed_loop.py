"""Shared closed-loop scenario for the controller, adaptation and simulator tests (test-only code).

Compiling one closed loop costs seconds to tens of seconds, running it a fraction of a second.
So every closed-loop test runs through :func:`run`, which always passes a one-event parameter
schedule, a (possibly zero) measurement noise and a finite torque limit, on references of one
length (:data:`DURATION` at :data:`DT`): runs then differ only in array values, and one compiled
loop per (plant type, controller type) serves every test of a session, across modules.

Independent oracles used by the tests live here too: the ZOH double-integrator recursion of a
computed-torque loop with an exact model, the matrix-exponential solution of eq 3.7, and the
closed forms of the small "lift" robot used for the augmented-model test.
"""

from __future__ import annotations

import contextlib

import jax
import jax.numpy as jnp
import numpy as np
import scipy.linalg

import robotadapt as ra
from robotadapt.control import THESIS_GAIN_SPEC, design_pd_gains
from robotadapt.reference import Trajectory, sinusoids
from robotadapt.sim import MeasurementNoise, ParameterSchedule, simulate

DT = 1e-3
"""Sample period of every closed-loop test run (s)."""
DURATION = 6.0
"""Length of every closed-loop test run (s)."""
TORQUE_LIMIT = 1e9
"""Default actuator limit (N m or N): finite, so runs with and without real limits share a compile."""

GAINS = design_pd_gains(**THESIS_GAIN_SPEC, n_joints=2)
KP, KV = np.asarray(GAINS.kp), np.asarray(GAINS.kv)
"""The thesis's gains (zeta = 0.707, ts = 1 s): kp = 36.28 s^-2, kv = 8.517 s^-1 per joint."""
PSI = 4.0
"""Filter corner of E1 = Ed + psi E (1/s); (s + 4)/(s^2 + 8.517 s + 36.28) is SPR."""

TRUE = dict(ra.sam.TABLE_4_1_TRUE)
P_TRUE = np.asarray(ra.sam.simple_parameters(TRUE))
"""eq 3.28 at Table 4.1 "True": [Izz1 + Iyy2, m1 Lc1^2, m2, m3] = [80, 32.148, 67.7, 10]."""


def exciting_reference(offset_x: float = 1.2, scale: float = 1.0, duration: float = DURATION) -> Trajectory:
    """A persistently exciting sum of sinusoids in ``(theta1, x)``, inside the SAM workspace."""
    return sinusoids(scale * np.array([[0.6, 0.4], [0.3, 0.2]]), [[0.31, 0.43], [0.77, 0.93]],
                     offset=[0.0, offset_x], duration=duration, dt=DT)


def no_event(plant) -> ParameterSchedule:
    """A one-event schedule whose event changes nothing (the shape of a payload step)."""
    return ParameterSchedule.steps(plant.parameters, [(DURATION / 2, plant.parameters)])


def standard_noise(plant, noise=None) -> MeasurementNoise:
    """``noise`` (default: none) with per-coordinate arrays of shape (n,), the one structure all runs share."""
    noise = MeasurementNoise() if noise is None else noise
    return MeasurementNoise(**{name: np.broadcast_to(np.asarray(getattr(noise, name)), (plant.n_dof,))
                               for name in ("q_std", "qd_std", "q_quantum")})


def run(plant, controller, reference, *, schedule=None, noise=None, torque_limit=TORQUE_LIMIT, **options):
    """:func:`robotadapt.sim.simulate` with the session's standard static structure."""
    return simulate(plant, controller, reference, schedule=no_event(plant) if schedule is None else schedule,
                    noise=standard_noise(plant, noise), torque_limit=torque_limit, **options)


LOWERING_EVENTS = ("/jax/core/compile/jaxpr_to_mlir_module_duration", "/jax/core/compile/backend_compile_duration")
"""What a jit cache miss costs: lowering to MLIR (also when the persistent cache then supplies the
executable, so these count misses even with ``robotadapt.sim.cache`` on) and XLA compilation."""


@contextlib.contextmanager
def count_compilations():
    """Collect ``(event, seconds)`` of every lowering or XLA compilation made inside the block (a list)."""
    compilations = []

    def listener(event, duration, **_):
        if event in LOWERING_EVENTS:
            compilations.append((event, duration))

    jax.monitoring.register_event_duration_secs_listener(listener)
    try:
        yield compilations
    finally:
        jax.monitoring.unregister_event_duration_listener(listener)


def with_initial_offset(reference: Trajectory, offset) -> Trajectory:
    """``reference`` with its first position sample moved by ``offset``.

    The simulator starts the plant at the first desired sample, so the plant starts
    ``offset`` away from the smooth desired path, which the later samples follow: from
    ``t = dt`` on the tracking error starts near ``-offset``.
    """
    q = np.array(reference.q)
    q[0] += np.asarray(offset, dtype=float)
    return Trajectory(reference.t, q, reference.qd, reference.qdd)


def zoh_double_integrator_errors(reference: Trajectory, kp, kv, q0, qd0):
    """Oracle: tracking errors when the plant's acceleration equals the commanded one over each sample.

    With an exact model, computed torque makes the plant's acceleration at a sample equal to
    ``a_k = qdd_d,k + kv Ed_k + kp E_k`` (eq 3.2); the held torque keeps it there up to the
    change of ``M(q)`` and ``V(q, qd)`` within the sample. Integrating ``a_k`` exactly over
    each sample (a double integrator with zero-order hold) gives ``(E, Ed)`` at the samples.
    """
    dt = reference.dt
    qd_ref, qdd_ref, q_ref = (np.asarray(a) for a in (reference.qd, reference.qdd, reference.q))
    q, qd = np.array(q0, dtype=float), np.array(qd0, dtype=float)
    errors, rates = [], []
    for k in range(q_ref.shape[0]):
        e, ed = q_ref[k] - q, qd_ref[k] - qd
        errors.append(e)
        rates.append(ed)
        a = qdd_ref[k] + kv * ed + kp * e
        q, qd = q + dt * qd + 0.5 * dt**2 * a, qd + dt * a
    return np.array(errors), np.array(rates)


def error_ode_solution(kp, kv, e0, ed0, times):
    """Oracle: ``E(t)`` of ``Edd + Kv Ed + Kp E = 0`` (eq 3.7) by the matrix exponential, shape ``(len(times), n)``."""
    kp, kv = np.asarray(kp, dtype=float), np.asarray(kv, dtype=float)
    n = kp.shape[0]
    a = np.block([[np.zeros((n, n)), np.eye(n)], [-np.diag(kp), -np.diag(kv)]])
    x0 = np.concatenate([e0, ed0])
    return np.array([(scipy.linalg.expm(a * t) @ x0)[:n] for t in times])


# ----------------------------------------------------------------------------------------------
# A "lift" robot: a turntable (revolute about the vertical z0) carrying a vertical prismatic
# column that lifts an arm and a payload. Its dynamics are, by hand,
#   M = diag(J, m2 + m3),  V = 0,  G = (0, (m2 + m3) g),
#   J = Izz1 + m1 r1^2 + Izz2 + m2 r2^2 + m3 r3^2,
# (the bodies turn on fixed radii, so no Coriolis or centrifugal force does work): gravity
# loads the lift axis with a constant force that a gravity-free model cannot represent.

LIFT = dict(m1=30.0, r1=0.4, Izz1=2.0, m2=60.0, r2=0.5, Izz2=4.0, m3=40.0, r3=1.0, g=9.81)


def lift_chain(**overrides) -> ra.Chain:
    """The lift robot as a modified-DH chain, coordinates ``(theta1, d2)``; ``overrides`` change :data:`LIFT`."""
    p = {**LIFT, **overrides}

    def axial(izz):  # a flat disc about its axis: Ixx = Iyy = Izz / 2
        return np.diag([izz / 2, izz / 2, izz])

    return ra.Chain(
        [
            ra.Link(joint="revolute", mass=p["m1"], com=[p["r1"], 0.0, 0.0], inertia=axial(p["Izz1"]),
                    name="turntable"),
            ra.Link(joint="prismatic", mass=p["m2"], com=[p["r2"], 0.0, 0.0], inertia=axial(p["Izz2"]), name="column"),
            ra.Link(a=p["r3"], joint="fixed", mass=p["m3"], name="payload"),
        ],
        gravity=(0.0, 0.0, -p["g"]),
    )


def lift_closed_form(**overrides):
    """``(J, m, bias)`` of the lift robot by hand: base inertia, lifted mass, gravity force on d2."""
    p = {**LIFT, **overrides}
    inertia = p["Izz1"] + p["m1"] * p["r1"] ** 2 + p["Izz2"] + p["m2"] * p["r2"] ** 2 + p["m3"] * p["r3"] ** 2
    mass = p["m2"] + p["m3"]
    return inertia, mass, mass * p["g"]


def lift_parameter_model(inertia: float, mass: float) -> ra.LinearParameterModel:
    """A gravity-free controller model of the lift with parameters ``(J, m)``: ``M = diag(J, m)``."""
    template = ra.Chain([ra.Link(joint="revolute"), ra.Link(joint="prismatic"), ra.Link(joint="fixed")],
                        gravity=(0.0, 0.0, 0.0))

    def to_base(p):
        zeros = jnp.zeros(10)
        return jnp.concatenate([zeros.at[9].set(p[0]), zeros.at[0].set(p[1]), zeros])

    return ra.LinearParameterModel.from_function(template, ("J", "m"), [inertia, mass], to_base)
