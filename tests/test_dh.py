"""DH tables in both conventions (Chain.from_dh / Chain.to_dh).

Oracles: the same arm typed by hand in the other convention (the SCARA-like RRP arm of Spong
et al. 2006, example 3.3.2, with bodies placed by hand), standard-DH forward kinematics
multiplied out with 4x4 matrices ``RotZ TransZ TransX RotX`` here, and round trips.
"""

from __future__ import annotations

import numpy as np
import pytest

import oracles
import robotadapt as ra
from oracles import compare


def _standard_transform(a, alpha, d, theta):
    ct, st, ca, sa = np.cos(theta), np.sin(theta), np.cos(alpha), np.sin(alpha)
    return np.array([[ct, -st * ca, st * sa, a * ct], [st, ct * ca, -ct * sa, a * st], [0, sa, ca, d], [0, 0, 0, 1]])


def _random_standard_table(seed):
    rng = np.random.default_rng(seed)
    kinds = ["revolute", "prismatic", "revolute", "revolute"]
    return [dict(a=rng.uniform(-1, 1), alpha=rng.uniform(-np.pi, np.pi), d=rng.uniform(-0.5, 0.5),
                 theta=rng.uniform(-np.pi, np.pi), joint=kind, mass=rng.uniform(0.5, 3), com=rng.uniform(-0.4, 0.4, 3),
                 inertia=oracles.random_inertia(rng, 0.2), name=f"L{k + 1}") for k, kind in enumerate(kinds)]


@pytest.mark.parametrize("seed", range(4))
def test_standard_table_kinematics_is_the_product_of_standard_transforms(seed):
    table = _random_standard_table(seed)
    chain = ra.Chain.from_dh(table, "standard")
    q = np.random.default_rng(seed).uniform(-1, 1, 4)
    pose = np.eye(4)
    for row, value in zip(table, q):
        theta = row["theta"] + (value if row["joint"] == "revolute" else 0.0)
        d = row["d"] + (value if row["joint"] == "prismatic" else 0.0)
        pose = pose @ _standard_transform(row["a"], row["alpha"], d, theta)
    compare("standard DH tool frame vs 4x4 product", ra.forward_kinematics(chain, q)[-1], pose, rtol=1e-13)


@pytest.mark.parametrize("seed", range(4))
def test_tables_round_trip_between_conventions(seed):
    table = _random_standard_table(seed)
    chain = ra.Chain.from_dh(table, "standard")
    back = chain.to_dh("standard")
    for row, original in zip(back, table):
        for key in ("a", "alpha", "d", "theta", "mass"):
            assert row[key] == pytest.approx(original[key], abs=1e-14)
        compare("standard -> modified -> standard (bodies)", np.concatenate([row["com"], row["inertia"].ravel()]),
                np.concatenate([original["com"], original["inertia"].ravel()]), rtol=1e-14)
    again = ra.Chain.from_dh(chain.to_dh("modified"), "modified")
    q, qd, qdd = np.random.default_rng(seed).uniform(-1, 1, (3, 8, 4))
    compare("modified table round trip (rnea)", ra.rnea(again, q, qd, qdd), ra.rnea(chain, q, qd, qdd), rtol=0.0)


def test_standard_and_modified_tables_typed_by_hand_are_the_same_arm():
    """An RRP (SCARA) arm: standard rows (a, alpha, d, theta) = (a1, 0, d1, q1), (a2, pi, 0, q2), (0, 0, q3, 0)."""
    a1, a2, d1 = 0.5, 0.4, 0.3
    body = dict(mass=2.0, com=[-0.2, 0.05, 0.1], inertia=np.diag([0.02, 0.03, 0.04]))
    standard = ra.Chain.from_dh([dict(a=a1, d=d1, **body), dict(a=a2, alpha=np.pi, **body),
                                 dict(joint="prismatic", **body)], "standard")
    # By hand: modified rows take the previous row's a and alpha; a body of standard frame {i}
    # moves into the modified frame by TransX(a_i) RotX(alpha_i): link 1 by TransX(a1),
    # link 2 by TransX(a2) RotX(pi) (y, z flip sign), link 3 not at all.
    flipped = dict(mass=2.0, com=[a2 - 0.2, -0.05, -0.1], inertia=np.diag([0.02, 0.03, 0.04]))
    modified = ra.Chain([
        ra.Link(d=d1, mass=2.0, com=[a1 - 0.2, 0.05, 0.1], inertia=np.diag([0.02, 0.03, 0.04])),
        ra.Link(a=a1, **flipped),
        ra.Link(a=a2, alpha=np.pi, joint="prismatic", **body),
    ])
    q, qd, qdd = np.random.default_rng(5).uniform(-1, 1, (3, 16, 3))
    compare("standard vs hand-typed modified DH (rnea)", ra.rnea(standard, q, qd, qdd), ra.rnea(modified, q, qd, qdd),
            rtol=1e-13)
    compare("standard vs hand-typed modified DH (tool frame)", ra.forward_kinematics(standard, q)[:, -1],
            ra.forward_kinematics(modified, q)[:, -1], rtol=1e-13)


def test_from_dh_rows_and_errors():
    chain = ra.Chain.from_dh([(0.0, 0.0, 0.0, 0.0), (1.0, 0.5, 0.0, 0.0, "prismatic")], "modified")
    assert chain.joint_kinds == ("revolute", "prismatic") and float(chain.links[1].alpha) == 0.5
    with pytest.raises(ra.ModelError, match="convention must be one of"):
        ra.Chain.from_dh([(0, 0, 0, 0)], "craig")
    with pytest.raises(ra.ModelError, match="unknown keys"):
        ra.Chain.from_dh([dict(a=1.0, offset=0.2)])
    with pytest.raises(ra.ModelError, match="non-empty sequence"):
        ra.Chain.from_dh([])
    with pytest.raises(ra.ModelError, match="base offset"):
        ra.Chain([ra.Link(a=0.3)]).to_dh("standard")
    with pytest.raises(ra.ModelError, match="general transform"):
        ra.Chain([ra.Link.from_placement(rpy=[0.1, 0, 0])]).to_dh("modified")
    with pytest.raises(ra.ModelError, match="lower <= upper"):
        ra.Link(limits=(1.0, -1.0))
    with pytest.raises(ra.ModelError, match="fixed link has no joint"):
        ra.Link(joint="fixed", limits=(0.0, 1.0))
    with pytest.raises(ra.ModelError, match="proper rotation"):
        ra.Link.from_placement(rotation=np.diag([1.0, 1.0, -1.0]))
    with pytest.raises(ra.ModelError, match="nonzero vector"):
        ra.Link.from_placement(axis=[0.0, 0.0, 0.0])
