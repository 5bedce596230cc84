"""Peer-library oracle: Pinocchio's RNEA, CRBA, gravity, nonlinear effects and regressor.

Each DH row becomes a Pinocchio joint placed at ``RotX(alpha) TransX(a) RotZ(theta0)
TransZ(d0)`` relative to its parent joint (after any fixed rows in between), with a
``JointModelRZ`` or ``JointModelPZ``: ``RotZ(q)`` and ``TransZ(q)`` commute with
``TransZ(d0)`` and ``RotZ(theta0)`` respectively, so the joint frame is the DH frame {i}.
A fixed row's body is appended to the preceding joint at the accumulated fixed placement.
Pinocchio is checked against the Lagrangian oracle before it is trusted.
"""

from __future__ import annotations

import numpy as np
import pytest

import oracles
import robotadapt as ra
from oracles import compare

pin = pytest.importorskip("pinocchio")

pytestmark = pytest.mark.oracle

SEEDS = range(8)


def _rot_x(angle):
    c, s = np.cos(angle), np.sin(angle)
    return np.array([[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]])


def _rot_z(angle):
    c, s = np.cos(angle), np.sin(angle)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def _dh_placement(a, alpha, d, theta):
    return (pin.SE3(_rot_x(alpha), np.zeros(3)) * pin.SE3(np.eye(3), np.array([a, 0.0, 0.0]))
            * pin.SE3(_rot_z(theta), np.zeros(3)) * pin.SE3(np.eye(3), np.array([0.0, 0.0, d])))


def pinocchio_model(robot):
    """A Pinocchio model of an ``oracles.Robot``."""
    model = pin.Model()
    model.gravity = pin.Motion(np.concatenate([robot.gravity, np.zeros(3)]))
    parent, pending = 0, pin.SE3.Identity()
    for index, kind in enumerate(robot.kinds):
        placement = pending * _dh_placement(*robot.dh[index])
        body = pin.Inertia(float(robot.mass[index]), robot.com[index], robot.inertia[index])
        if kind == "fixed":
            pending = placement
            model.appendBodyToJoint(parent, body, pending)
        else:
            joint = pin.JointModelRZ() if kind == "revolute" else pin.JointModelPZ()
            parent = model.addJoint(parent, joint, placement, f"joint{index + 1}")
            model.appendBodyToJoint(parent, body, pin.SE3.Identity())
            pending = pin.SE3.Identity()
    return model


def _pinocchio_terms(robot, q, qd, qdd):
    """Per state: rnea, M (crba, symmetrised), G, nonlinear effects, regressor, dynamic parameters."""
    model = pinocchio_model(robot)
    data = model.createData()
    parameters = np.concatenate([model.inertias[j].toDynamicParameters() for j in range(1, model.njoints)])
    out = {"tau": [], "M": [], "G": [], "nle": [], "Y": []}
    for a, b, c in zip(q, qd, qdd):
        out["tau"].append(pin.rnea(model, data, a, b, c).copy())
        upper = pin.crba(model, data, a).copy()
        out["M"].append(np.triu(upper) + np.triu(upper, 1).T)
        out["G"].append(pin.computeGeneralizedGravity(model, data, a).copy())
        out["nle"].append(pin.nonLinearEffects(model, data, a, b).copy())
        out["Y"].append(pin.computeJointTorqueRegressor(model, data, a, b, c).copy())
    return {k: np.array(v) for k, v in out.items()}, parameters


def _cases():
    cases = [(f"random{seed}", oracles.random_robot(seed)) for seed in SEEDS]
    full = {**ra.sam.TABLE_4_1_TRUE, **oracles.EXTRA_INERTIA}
    cases += [("SAM simple", oracles.sam_simple_robot(full)), ("SAM complex", oracles.sam_complex_robot(full))]
    return cases


CASES = _cases()


@pytest.fixture(scope="module", params=CASES, ids=[name for name, _ in CASES])
def case(request):
    name, robot = request.param
    q, qd, qdd = oracles.random_state(robot, np.random.default_rng(77), (16,))
    terms, parameters = _pinocchio_terms(robot, q, qd, qdd)
    return name, robot, robot.to_chain(), (q, qd, qdd), terms, parameters


def test_pinocchio_agrees_with_the_lagrangian_oracle(case):
    """Trust but verify: Pinocchio itself against the independent Lagrangian."""
    _, robot, _, (q, qd, qdd), terms, _ = case
    m, _, g = oracles.robot_lagrange_mvg(robot, q, qd)
    compare("Pinocchio rnea vs Lagrange", terms["tau"], oracles.robot_lagrange_id(robot, q, qd, qdd), rtol=1e-11)
    compare("Pinocchio crba vs Lagrange", terms["M"], m, rtol=1e-11)
    compare("Pinocchio gravity vs Lagrange", terms["G"], g, rtol=1e-11)


def test_rnea_matches_pinocchio(case):
    _, _, chain, (q, qd, qdd), terms, _ = case
    compare("rnea vs Pinocchio rnea", ra.rnea(chain, q, qd, qdd), terms["tau"], rtol=1e-11)


def test_mass_matrix_matches_pinocchio_crba(case):
    _, _, chain, (q, _, _), terms, _ = case
    compare("M vs Pinocchio crba", ra.mass_matrix(chain, q), terms["M"], rtol=1e-11)


def test_gravity_and_bias_match_pinocchio(case):
    _, _, chain, (q, qd, _), terms, _ = case
    compare("G vs Pinocchio computeGeneralizedGravity", ra.gravity_vector(chain, q), terms["G"], rtol=1e-11)
    compare("V + G vs Pinocchio nonLinearEffects", ra.bias_vector(chain, q, qd), terms["nle"], rtol=1e-11)


def test_regressor_matches_pinocchio(case):
    _, robot, chain, (q, qd, qdd), terms, parameters = case
    # Pinocchio's own identity, then ours against it.
    compare("Pinocchio regressor . dynamicParameters vs rnea", terms["Y"] @ parameters, terms["tau"], rtol=1e-11)
    if "fixed" not in robot.kinds:
        # Same frames and the same parameter order: the regressors agree column by column.
        y = ra.regressor(chain, q, qd, qdd)
        compare("regressor vs Pinocchio computeJointTorqueRegressor", y, terms["Y"], rtol=1e-11)
        compare("inertial parameters vs Pinocchio dynamicParameters", ra.inertial_parameters(chain), parameters,
                rtol=1e-13)
