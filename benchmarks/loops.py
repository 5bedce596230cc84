"""The thesis case-3 closed loop as plain Python loops: the plant by Pinocchio, or by NumPy only.

These are the baselines of ``docs/performance.md``: the same run as ``robotadapt`` compiles
(the constrained 3R SAM plant, the thesis's adaptive law on the simple model, RK4 with the
scenario's sub-steps, the ideal acceleration sensor, the payload step), written the way one
would without a compiler:

* the plant's joint-space ``M`` and ``C qd + g`` from Pinocchio (``crba``, ``nle``) on a model
  built from the same modified-DH frames, or from the recursive Newton-Euler recursion on
  Python floats (:func:`robotadapt.dynamics.rnea.newton_euler` with ``math.sin``), four
  calls per evaluation;
* the fixed-height constraint (inverse kinematics, ``J`` and the velocity term ``Jdot qd``)
  in closed form with NumPy;
* the controller (eqs 3.21-3.27 with the simple model's eq 2.9 and regressor eq 3.29) in NumPy.

:func:`check_against` compares a loop's trajectory with the library's; the benchmark refuses
to time a loop that disagrees.
"""

from __future__ import annotations

import math

import numpy as np

from robotadapt.dynamics.rnea import chain_geometries, newton_euler


def _rot_x(angle):
    c, s = math.cos(angle), math.sin(angle)
    return np.array([[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]])


def _rot_z(angle):
    c, s = math.cos(angle), math.sin(angle)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def pinocchio_model(chain, link_masses=None):
    """A Pinocchio model of a robotadapt ``Chain`` (its DH frames and bodies), gravity included.

    Each non-fixed row is a joint placed at ``RotX(alpha) TransX(a) RotZ(theta0) TransZ(d0)``
    after its parent; a fixed row's body is appended to the previous joint at that placement.
    ``link_masses`` optionally replaces link masses ``{index: kg}`` (the payload step).
    """
    import pinocchio as pin

    model = pin.Model()
    model.gravity = pin.Motion(np.concatenate([np.asarray(chain.gravity, dtype=float), np.zeros(3)]))
    parent, pending = 0, pin.SE3.Identity()
    for index, link in enumerate(chain.links):
        a, alpha, d, theta = (float(v) for v in (link.a, link.alpha, link.d, link.theta))
        placement = (pending * pin.SE3(_rot_x(alpha), np.zeros(3)) * pin.SE3(np.eye(3), np.array([a, 0.0, 0.0]))
                     * pin.SE3(_rot_z(theta), np.zeros(3)) * pin.SE3(np.eye(3), np.array([0.0, 0.0, d])))
        mass = float((link_masses or {}).get(index, link.mass))
        body = pin.Inertia(mass, np.asarray(link.com, dtype=float), np.asarray(link.inertia, dtype=float))
        if link.joint == "fixed":
            pending = placement
            model.appendBodyToJoint(parent, body, pending)
        else:
            joint = pin.JointModelRZ() if link.joint == "revolute" else pin.JointModelPZ()
            parent = model.addJoint(parent, joint, placement, f"joint{index + 1}")
            model.appendBodyToJoint(parent, body, pin.SE3.Identity())
            pending = pin.SE3.Identity()
    return model


class PinocchioTerms:
    """``(M, C qd + g)`` of the full chain by ``pinocchio.crba`` and ``pinocchio.nle``."""

    def __init__(self, chain, link_masses=None):
        import pinocchio as pin

        self.pin = pin
        self.model = pinocchio_model(chain, link_masses)
        self.data = self.model.createData()

    def __call__(self, q, qd):
        upper = self.pin.crba(self.model, self.data, q)
        inertia = np.triu(upper) + np.triu(upper, 1).T
        return inertia, self.pin.nle(self.model, self.data, q, qd).copy()


class NewtonEulerTerms:
    """``(M, V + G)`` of the full chain by the library's Newton-Euler recursion on Python floats."""

    def __init__(self, chain, link_masses=None):
        self.kinds = chain.joint_kinds
        # Python floats throughout: the DH rows of the thesis chain (a DH chain).
        self.dh = [tuple(float(v) for v in row) for row in chain_geometries(chain)]
        links = []
        for index, link in enumerate(chain.links):
            p = np.asarray(link.inertial_parameters, dtype=float)
            if link_masses and index in link_masses:     # a point payload at the frame origin
                p = p.copy()
                p[0] = float(link_masses[index])
            links.append(tuple(float(v) for v in p))
        self.links = links
        self.gravity = tuple(-float(g) for g in chain.gravity)
        self.n = chain.n_dof

    def __call__(self, q, qd):
        zero = [0.0] * self.n
        columns = []
        for j in range(self.n):
            unit = [1.0 if i == j else 0.0 for i in range(self.n)]
            columns.append(newton_euler(self.kinds, self.dh, self.links, list(q), zero, unit, (0.0, 0.0, 0.0),
                                        math.sin, math.cos))
        bias = newton_euler(self.kinds, self.dh, self.links, list(q), list(qd), zero, self.gravity, math.sin, math.cos)
        return np.array(columns).T, np.array(bias)


class FixedHeight:
    """The SAM's fixed-height constraint in closed form: ``(theta1, x) -> (theta1, theta2, theta3)``."""

    def __init__(self, L1, L2, Z, branch=1.0):
        self.L1, self.L2, self.Z, self.branch = float(L1), float(L2), float(Z), float(branch)

    def state(self, q, qd):
        """Full ``q``, ``J qd`` and the velocity term ``Jdot qd`` of the reduced state ``(q, qd)``."""
        L1, L2, Z = self.L1, self.L2, self.Z
        theta1, x = q
        c3 = (x * x + Z * Z - L1 * L1 - L2 * L2) / (2.0 * L1 * L2)
        theta3 = -self.branch * math.acos(c3)
        s3 = math.sin(theta3)
        theta2 = math.atan2(-Z, x) - math.atan2(L2 * s3, L1 + L2 * c3)
        theta2 = math.atan2(math.sin(theta2), math.cos(theta2))
        c2, s2 = math.cos(theta2), math.sin(theta2)
        c23, s23 = math.cos(theta2 + theta3), math.sin(theta2 + theta3)
        det = L1 * L2 * s3
        # d(theta2, theta3)/dx from J2 dtheta = (dx, 0), J2 = d(hand x, hand z)/d(theta2, theta3).
        jx2, jx3 = L2 * c23 / det, -(L1 * c2 + L2 * c23) / det
        w2 = jx2 * qd[1]
        w23 = w2 + jx3 * qd[1]
        # theta_dd at xdd = 0: -J2^-1 (J2dot theta_d).
        r0 = -L1 * c2 * w2 * w2 - L2 * c23 * w23 * w23
        r1 = -L1 * s2 * w2 * w2 - L2 * s23 * w23 * w23
        b2 = -(L2 * c23 * r0 + L2 * s23 * r1) / det
        b3 = -(-(L1 * c2 + L2 * c23) * r0 - (L1 * s2 + L2 * s23) * r1) / det
        jacobian = np.array([[1.0, 0.0], [0.0, jx2], [0.0, jx3]])
        return np.array([theta1, theta2, theta3]), jacobian, np.array([0.0, b2, b3])


class ReducedPlant:
    """Forward dynamics in ``(theta1, x)``: ``M_r = J^T M J``, ``b_r = J^T (M Jdot qd + b)``."""

    def __init__(self, terms_before, terms_after, constraint, event_time):
        self.terms = (terms_before, terms_after)
        self.constraint = constraint
        self.event_time = event_time

    def acceleration(self, t, q, qd, tau):
        q_full, jacobian, velocity_term = self.constraint.state(q, qd)
        inertia, bias = self.terms[int(t >= self.event_time)](q_full, jacobian @ qd)
        reduced_inertia = jacobian.T @ inertia @ jacobian
        reduced_bias = jacobian.T @ (inertia @ velocity_term + bias)
        return np.linalg.solve(reduced_inertia, tau - reduced_bias)


class SimpleModel:
    """The controller's RP model in the thesis's parameters ``P`` (eq 2.9, regressor eq 3.29)."""

    def __init__(self, nominal):
        self.nominal = np.asarray(nominal, dtype=float)

    def inertia(self, q, p):
        d = q[1]
        return np.array([[p[0] + p[1] + (p[2] + p[3]) * d * d, 0.0], [0.0, p[2] + p[3]]])

    def bias(self, q, qd, p):
        d, w, v = q[1], qd[0], qd[1]
        m = p[2] + p[3]
        return np.array([2.0 * m * d * w * v, -m * d * w * w])

    def regressor(self, q, qd, qdd):
        d, w, v = q[1], qd[0], qd[1]
        a1 = d * d * qdd[0] + 2.0 * d * w * v
        a2 = qdd[1] - d * w * w
        return np.array([[qdd[0], qdd[0], a1, a1], [0.0, 0.0, a2, a2]])


class SpongOrtega:
    """The thesis's adaptive law (eqs 3.21-3.27), Euler-integrated once per sample, with bounds."""

    def __init__(self, model, kp, kv, psi, gamma, lower, upper, regressor_signals="desired"):
        self.model = model
        self.kp, self.kv, self.psi = (np.asarray(v, dtype=float) for v in (kp, kv, psi))
        self.gamma, self.lower, self.upper = (np.asarray(v, dtype=float) for v in (gamma, lower, upper))
        self.desired = regressor_signals == "desired"

    def __call__(self, q, qd, qdd, q_d, qd_d, qdd_d, estimate, dt):
        e, ed = q_d - q, qd_d - qd
        p0 = self.model.nominal
        inertia = self.model.inertia(q, p0)
        y = self.model.regressor(q_d, qd_d, qdd_d) if self.desired else self.model.regressor(q, qd, qdd)
        u = np.linalg.solve(inertia, y)
        a = qdd_d + self.kv * ed + self.kp * e + u @ (estimate - p0)
        tau = inertia @ a + self.model.bias(q, qd, p0)
        e1 = ed + self.psi * e
        estimate = np.clip(estimate + dt * self.gamma * (u.T @ e1), self.lower, self.upper)
        return tau, estimate


def run_loop(plant, controller, reference, estimate, substeps, steps=None):
    """The closed loop of :func:`robotadapt.simulate` (ideal sensor, no noise), sample by sample.

    Returns the plant's ``q`` at every sample, shape ``(steps, 2)``.
    """
    t, q_d, qd_d, qdd_d = (np.asarray(a, dtype=float) for a in (reference.t, reference.q, reference.qd,
                                                               reference.qdd))
    steps = t.shape[0] if steps is None else steps
    dt = t[1] - t[0]
    h = dt / substeps
    q, qd, sensed = q_d[0].copy(), qd_d[0].copy(), qdd_d[0].copy()
    estimate = np.asarray(estimate, dtype=float).copy()
    history = np.empty((steps, 2))
    for k in range(steps):
        history[k] = q
        tau, estimate = controller(q, qd, sensed, q_d[k], qd_d[k], qdd_d[k], estimate, dt)
        for _ in range(substeps):
            a1 = plant.acceleration(t[k], q, qd, tau)
            a2 = plant.acceleration(t[k], q + 0.5 * h * qd, qd + 0.5 * h * a1, tau)
            v2 = qd + 0.5 * h * a1
            v3 = qd + 0.5 * h * a2
            a3 = plant.acceleration(t[k], q + 0.5 * h * v2, v3, tau)
            v4 = qd + h * a3
            a4 = plant.acceleration(t[k], q + h * v3, v4, tau)
            q, qd = q + h / 6.0 * (qd + 2 * v2 + 2 * v3 + v4), qd + h / 6.0 * (a1 + 2 * a2 + 2 * a3 + a4)
        t_next = t[k] + dt if k + 1 >= t.shape[0] else t[k + 1]
        sensed = plant.acceleration(t_next, q, qd, tau)
    return history


def check_against(history, expected, tolerance=1e-6):
    """The largest ``|q|`` disagreement with the library's run; raises if above ``tolerance``."""
    expected = np.asarray(expected)[: history.shape[0]]
    gap = float(np.max(np.abs(history - expected)))
    if not gap <= tolerance:
        raise AssertionError(f"the baseline loop disagrees with robotadapt by {gap:.3e} (tolerance {tolerance:.1e})")
    return gap
