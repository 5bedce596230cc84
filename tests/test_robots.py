"""Built-in robots (robotadapt.robots): published Puma 560 values, the 2R closed form, the UR5 URDF.

Oracles: the Puma 560 gravity torques and inertia matrix printed by Corke's Robotics Toolbox
(``mdl_puma560``: ``p560.gravload([1 2 3 4 5 6])`` and ``p560.inertia([1 2 3 4 5 6])``, 4
decimals, the inertia including the motor armature ``Jm G^2`` on its diagonal;
``p560.gravload(qn)`` in Corke, *Robotics, Vision and Control*, 2011, section 9.2); the 2R
closed form typed from Spong, Hutchinson and Vidyasagar (2006), eqs 7.84-7.87; Pinocchio
building the Puma from its standard-DH table with its own SE3 algebra, and loading the UR5
URDF with its own parser.
"""

from __future__ import annotations

import importlib

import numpy as np
import pytest

import robotadapt as ra
from oracles import compare
from robotadapt import robots

puma_module = importlib.import_module("robotadapt.robots.puma560")   # the module, not the function

Q_TABLE = np.array([1.0, 2.0, 3.0, 4.0, 5.0, 6.0])

RTB_GRAVLOAD_Q_TABLE = np.array([0.0000, -7.9683, 8.4581, -0.0197, 0.0027, 0.0])
RTB_GRAVLOAD_QN = np.array([0.0, 31.6399, 6.0351, 0.0, 0.0283, 0.0])
RTB_INERTIA_Q_TABLE = np.array([
    [2.6152, -0.6550, -0.0363, 0.0001, 0.0010, 0.0000],
    [-0.6550, 4.3038, 0.2953, -0.0008, -0.0017, 0.0000],
    [-0.0363, 0.2953, 0.9366, -0.0009, -0.0006, 0.0000],
    [0.0001, -0.0008, -0.0009, 0.1926, 0.0000, 0.0000],
    [0.0010, -0.0017, -0.0006, 0.0000, 0.1713, 0.0000],
    [0.0000, 0.0000, 0.0000, 0.0000, 0.0000, 0.1941],
])
# Motor armature Jm G^2 of mdl_puma560, typed here from its Jm and G columns.
RTB_ARMATURE = np.array([200e-6 * 62.6111**2, 200e-6 * 107.815**2, 200e-6 * 53.7063**2,
                         33e-6 * 76.0364**2, 33e-6 * 71.923**2, 33e-6 * 76.686**2])


@pytest.mark.parametrize("convention", ["standard", "modified"])
def test_puma560_matches_the_published_gravity_torques_and_inertia(convention):
    arm = robots.robot("puma560", convention=convention)
    compare("Puma 560 gravload vs RTB (4 decimals)", ra.gravity_vector(arm, Q_TABLE), RTB_GRAVLOAD_Q_TABLE,
            rtol=0.0, atol=5.1e-5)
    compare("Puma 560 gravload(qn) vs RVC 9.2 (4 decimals)", ra.gravity_vector(arm, puma_module.QN), RTB_GRAVLOAD_QN,
            rtol=0.0, atol=5.1e-5)
    compare("Puma 560 inertia + armature vs RTB (4 decimals)",
            np.asarray(ra.mass_matrix(arm, Q_TABLE)) + np.diag(RTB_ARMATURE), RTB_INERTIA_Q_TABLE, rtol=0.0,
            atol=5.1e-5)


def test_puma560_standard_and_modified_tables_are_the_same_arm():
    standard, modified = puma_module.puma560("standard"), puma_module.puma560("modified")
    rng = np.random.default_rng(1)
    q, qd, qdd = rng.uniform(-2, 2, (3, 32, 6))
    compare("Puma standard vs modified DH (rnea)", ra.rnea(modified, q, qd, qdd), ra.rnea(standard, q, qd, qdd),
            rtol=1e-12)
    compare("Puma standard vs modified DH (tool pose)", ra.forward_kinematics(modified, q)[:, -1],
            ra.forward_kinematics(standard, q)[:, -1], rtol=1e-12)


def _spong_2r(q, qd, l1, m1, m2, lc1, lc2, I1, I2, g):
    c2, s2 = np.cos(q[..., 1]), np.sin(q[..., 1])
    d11 = m1 * lc1**2 + m2 * (l1**2 + lc2**2 + 2 * l1 * lc2 * c2) + I1 + I2
    d12 = m2 * (lc2**2 + l1 * lc2 * c2) + I2
    d22 = np.full_like(c2, m2 * lc2**2 + I2)
    h = -m2 * l1 * lc2 * s2
    v = np.stack([h * (2 * qd[..., 0] * qd[..., 1] + qd[..., 1] ** 2), -h * qd[..., 0] ** 2], axis=-1)
    phi2 = m2 * lc2 * g * np.cos(q[..., 0] + q[..., 1])
    gravity = np.stack([(m1 * lc1 + m2 * l1) * g * np.cos(q[..., 0]) + phi2, phi2], axis=-1)
    mass = np.stack([np.stack([d11, d12], -1), np.stack([d12, d22], -1)], -2)
    return mass, v, gravity


def test_planar_2r_matches_the_closed_form():
    params = dict(l1=0.8, m1=2.0, m2=1.5, lc1=0.3, lc2=0.45, I1=0.12, I2=0.07, g=9.81)
    arm = robots.robot("planar_2r", l2=0.9, **params)
    rng = np.random.default_rng(2)
    q, qd = rng.uniform(-np.pi, np.pi, (2, 16, 2))
    mass, v, gravity = _spong_2r(q, qd, **params)
    compare("planar 2R M vs Spong 7.4.1", ra.mass_matrix(arm, q), mass, rtol=1e-13)
    compare("planar 2R V vs Spong 7.4.1", ra.coriolis_vector(arm, q, qd), v, rtol=1e-13)
    compare("planar 2R G vs Spong 7.4.1", ra.gravity_vector(arm, q), gravity, rtol=1e-13)
    tip = ra.forward_kinematics(arm, q)[:, -1, :3, 3]
    expected = np.stack([0.8 * np.cos(q[:, 0]) + 0.9 * np.cos(q.sum(-1)), 0.8 * np.sin(q[:, 0]) + 0.9 * np.sin(q.sum(-1)),
                         np.zeros(16)], -1)
    compare("planar 2R tip vs closed form", tip, expected, rtol=1e-14)


def test_registry_lists_builds_and_refuses():
    assert robots.list_robots() == ("planar_2r", "puma560", "ur5")
    ur5 = robots.robot("ur5")
    assert ur5.n_dof == 6 and ur5.name == "ur5" and ur5.links[-1].name == "ee_link"
    assert ur5.limits.effort.tolist() == [150.0, 150.0, 150.0, 28.0, 28.0, 28.0]
    with pytest.raises(ra.ModelError, match=r"unknown robot 'panda'.*\['planar_2r', 'puma560', 'ur5'\]"):
        robots.robot("panda")
    with pytest.raises(ra.ModelError, match="does not take options"):
        robots.robot("ur5", convention="standard")


def test_printing_is_a_dh_or_placement_table():
    text = repr(robots.robot("puma560"))
    assert text.splitlines()[0].startswith("Chain 'puma560': 6 dof, 6 links, modified DH")
    assert "q range" in text and "0.4318" in text and "[-45°, 225°]" in text
    ur5 = robots.robot("ur5")
    assert "placements" in repr(ur5) and "0 0.13585 0" in repr(ur5)
    html = ur5._repr_html_()
    assert html.startswith("<table>") and html.count("<tr>") == ur5.n_links + 1


@pytest.mark.oracle
def test_puma560_matches_pinocchio_built_from_the_standard_table():
    pin = pytest.importorskip("pinocchio")

    def rot_x(angle):
        return pin.SE3(pin.utils.rotate("x", angle), np.zeros(3))

    def trans(x, y, z):
        return pin.SE3(np.eye(3), np.array([x, y, z]))

    model = pin.Model()
    model.gravity = pin.Motion(np.array([0.0, 0.0, -9.81, 0.0, 0.0, 0.0]))
    parent, previous = 0, pin.SE3.Identity()
    for index, row in enumerate(puma_module.STANDARD_DH):
        # Joint i turns about z_{i-1}: its frame is frame {i-1} moved by TransZ(d_i).
        parent = model.addJoint(parent, pin.JointModelRZ(), previous * trans(0, 0, row["d"]), f"j{index + 1}")
        # Frame {i} = joint frame * TransX(a_i) RotX(alpha_i); the body is given in frame {i}.
        frame_i = trans(row["a"], 0, 0) * rot_x(row["alpha"])
        body = pin.Inertia(row["mass"], np.array(row["com"]), np.diag(row["moments"]))
        model.appendBodyToJoint(parent, frame_i.act(body), pin.SE3.Identity())
        previous = frame_i
    data = model.createData()
    rng = np.random.default_rng(3)
    q, qd, qdd = rng.uniform(-2, 2, (3, 16, 6))
    tau = np.array([pin.rnea(model, data, a, b, c) for a, b, c in zip(q, qd, qdd)])
    for convention in ("standard", "modified"):
        compare("Puma 560 vs Pinocchio (standard DH built in pin)", ra.rnea(puma_module.puma560(convention), q, qd, qdd),
                tau, rtol=1e-12)


@pytest.mark.oracle
def test_ur5_matches_pinocchio_reading_the_same_urdf():
    pin = pytest.importorskip("pinocchio")
    model = pin.buildModelFromUrdf(robots.ur5_urdf_path())
    data = model.createData()
    arm = robots.ur5()
    rng = np.random.default_rng(4)
    q, qd, qdd = rng.uniform(-np.pi, np.pi, (3, 16, 6))
    tau = np.array([pin.rnea(model, data, a, b, c) for a, b, c in zip(q, qd, qdd)])
    mass = []
    for a in q:
        upper = pin.crba(model, data, a)
        mass.append(np.triu(upper) + np.triu(upper, 1).T)
    gravity = np.array([pin.computeGeneralizedGravity(model, data, a) for a in q])
    compare("URDF ur5 (shipped) vs Pinocchio: rnea", ra.rnea(arm, q, qd, qdd), tau, rtol=1e-10)
    compare("URDF ur5 (shipped) vs Pinocchio: mass matrix", ra.mass_matrix(arm, q), np.array(mass), rtol=1e-10)
    compare("URDF ur5 (shipped) vs Pinocchio: gravity", ra.gravity_vector(arm, q), gravity, rtol=1e-10)
