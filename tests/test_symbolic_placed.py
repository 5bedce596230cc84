"""Symbolic equations of chains with placed links (URDF), through the one Newton-Euler recursion.

Oracles: the numeric library (``mass_matrix``, ``coriolis_vector``, ``gravity_vector``,
``forward_kinematics``, which run the recursion on JAX floats), the closed form of the planar
2R arm (Spong, Hutchinson & Vidyasagar 2006, section 7.4.1), a hand-derived pendulum, the same
arm written as DH rows and as placements, and the exact numbers typed in the URDF text.
"""

from __future__ import annotations

import numpy as np
import pytest
import sympy as sp

import oracles
import robotadapt as ra
from robotadapt import robots
from robotadapt.dynamics import symbolic
from robotadapt.dynamics.rnea import Placement
from robotadapt.model.chain import rpy_to_rotation

TOL = 1e-10


def _inertial(mass, xyz, rpy, inertia):
    i = np.asarray(inertia, dtype=float).tolist()
    return (f'<inertial><origin xyz="{xyz}" rpy="{rpy}"/><mass value="{mass!r}"/>'
            f'<inertia ixx="{i[0][0]!r}" ixy="{i[0][1]!r}" ixz="{i[0][2]!r}" iyy="{i[1][1]!r}" '
            f'iyz="{i[1][2]!r}" izz="{i[2][2]!r}"/></inertial>')


def _joint(name, kind, parent, child, xyz, rpy, axis=None):
    axis_tag = "" if axis is None else f'<axis xyz="{axis}"/>'
    limit = '<limit lower="-3" upper="3" effort="100" velocity="5"/>' if kind != "fixed" else ""
    return (f'<joint name="{name}" type="{kind}"><parent link="{parent}"/><child link="{child}"/>'
            f'<origin xyz="{xyz}" rpy="{rpy}"/>{axis_tag}{limit}</joint>')


# A revolute joint about an arbitrary axis, a prismatic joint along another, a fixed link with a
# body inside the chain, a revolute joint about (0, 1, 1); every inertial frame rotated.
HALF_PI = repr(np.pi / 2)


@pytest.fixture(scope="module")
def urdf_path(tmp_path_factory):
    rng = np.random.default_rng(42)
    inertias = [oracles.random_inertia(rng) for _ in range(4)]
    parts = [
        '<link name="base"/>',
        _joint("j1", "revolute", "base", "l1", "0.1 -0.2 0.3", "0.3 -0.2 0.5", "0.3 -0.5 0.8"),
        f'<link name="l1">{_inertial(2.5, "0.1 0.05 -0.2", "0.4 0.1 -0.7", inertias[0])}</link>',
        _joint("j2", "prismatic", "l1", "l2", "0.25 0 0.1", f"{HALF_PI} 0 0", "-0.6 0.2 0.7"),
        f'<link name="l2">{_inertial(1.7, "-0.1 0.2 0.05", "-0.3 0.9 0.2", inertias[1])}</link>',
        _joint("j3", "fixed", "l2", "l3", "0 0.15 -0.05", f"0 {HALF_PI} 0.25"),
        f'<link name="l3">{_inertial(0.8, "0.05 0 0.1", "1.1 -0.4 0.3", inertias[2])}</link>',
        _joint("j4", "revolute", "l3", "l4", "0.3 0.1 0", "-0.2 0.6 0.1", "0 1 1"),
        f'<link name="l4">{_inertial(1.2, "0.2 -0.1 0.05", "0.2 0.2 -0.5", inertias[3])}</link>',
    ]
    path = tmp_path_factory.mktemp("urdf") / "arm.urdf"
    path.write_text(f'<?xml version="1.0"?><robot name="arm">{"".join(parts)}</robot>')
    return path


@pytest.fixture(scope="module")
def urdf_chain(urdf_path):
    direction = np.array([0.3, -0.4, -1.0])
    return ra.load_urdf(str(urdf_path), gravity=9.81 * direction / np.linalg.norm(direction))


def _largest_errors(chain, equations, n_states=3, seed=5):
    """Largest |symbolic - numeric| of M, V, G over random states, and of the poses at the first."""
    evaluate = equations.lambdify()
    rng = np.random.default_rng(seed)
    values = dict(equations.values)
    errors = dict(M=0.0, V=0.0, G=0.0, poses=0.0)
    for _ in range(n_states):
        q, qd = rng.uniform(-np.pi, np.pi, chain.n_dof), rng.uniform(-2, 2, chain.n_dof)
        M, V, G = evaluate(q, qd)
        errors["M"] = max(errors["M"], np.max(np.abs(M - np.asarray(ra.mass_matrix(chain, q)))))
        errors["V"] = max(errors["V"], np.max(np.abs(V - np.asarray(ra.coriolis_vector(chain, q, qd)))))
        errors["G"] = max(errors["G"], np.max(np.abs(G - np.asarray(ra.gravity_vector(chain, q)))))
        if errors["poses"] == 0.0:
            point = {**values, **dict(zip(equations.q, q))}
            poses = np.array([np.array(T.xreplace(point).evalf(), dtype=float) for T in equations.poses])
            errors["poses"] = np.max(np.abs(poses - np.asarray(ra.forward_kinematics(chain, q))[1:]))
    return errors


@pytest.mark.parametrize("parameters", ["numeric", "symbolic"])
def test_urdf_chain_matches_numeric_library(urdf_chain, parameters):
    assert urdf_chain.joint_kinds == ("revolute", "prismatic", "fixed", "revolute")
    assert not any(link.is_dh for link in urdf_chain.links)
    equations = symbolic.derive(urdf_chain, parameters, simplify=False)
    assert equations.coordinate_kinds == ("revolute", "prismatic", "revolute")
    if parameters == "symbolic":
        # The nonzero body constants and gravity become symbols; the placements stay numbers.
        nonzero = [name for name in symbolic.parameter_names(urdf_chain)
                   if not name.startswith(("tx_", "ty_", "tz_"))]
        assert len(equations.values) == len(nonzero) - 1       # l3's COM has y = 0
        assert not any(s.name.startswith(("tx_", "ty_", "tz_")) for s in equations.values)
        assert equations.M.free_symbols >= {sp.Symbol("m_l4"), sp.Symbol("Ixy_l1")}
    errors = _largest_errors(urdf_chain, equations)
    assert max(errors.values()) <= TOL, errors


def test_urdf_placements_are_exact(urdf_chain):
    """The numbers typed in the URDF come back exactly: pi/2, cos(3/10), sqrt(2)/2, 1/4 ..."""
    spec = symbolic.symbolic_chain(urdf_chain)
    first, second, fixed, last = spec.dh_rows
    assert all(isinstance(row, Placement) for row in spec.dh_rows)
    # j2: rpy = (pi/2, 0, 0) is RotX(pi/2) in integers (the float has cos = 6.1e-17).
    assert second.rotation == ((1, 0, 0), (0, 0, -1), (0, 1, 0))
    assert second.translation == (sp.Rational(1, 4), 0, sp.Rational(1, 10))
    # j3: rpy = (0, pi/2, 1/4): RotZ(1/4) RotY(pi/2), fixed (no axis).
    c, s = sp.cos(sp.Rational(1, 4)), sp.sin(sp.Rational(1, 4))
    assert sp.Matrix(fixed.rotation) == sp.Matrix([[0, -s, c], [0, c, s], [-1, 0, 0]])
    assert fixed.axis is None
    # j4: axis (0, 1, 1) normalised exactly.
    assert last.axis == (0, sp.sqrt(2) / 2, sp.sqrt(2) / 2)
    # j1: rpy (3/10, -1/5, 1/2) exactly, and the axis (0.3, -0.5, 0.8) = (3, -5, 8) / sqrt(98).
    expected = sp.rot_ccw_axis3(sp.Rational(1, 2)) * sp.rot_ccw_axis2(-sp.Rational(1, 5)) * \
        sp.rot_ccw_axis1(sp.Rational(3, 10))
    assert sp.Matrix(first.rotation) == expected
    assert first.axis == tuple(sp.Integer(v) / (7 * sp.sqrt(2)) for v in (3, -5, 8))
    assert first.translation == (sp.Rational(1, 10), -sp.Rational(1, 5), sp.Rational(3, 10))


# ---------------------------------------------------------------------------------------------
# The planar 2R arm: closed form, DH rows and placements


def _spong_2r(m1, m2, l1, lc1, lc2, I1, I2, g, q, qd):
    """Spong, Hutchinson & Vidyasagar (2006) eqs 7.83-7.87: M, V = C qd, G of the planar 2R arm."""
    c2, s2 = sp.cos(q[1]), sp.sin(q[1])
    M = sp.Matrix([
        [m1 * lc1**2 + m2 * (l1**2 + lc2**2 + 2 * l1 * lc2 * c2) + I1 + I2, m2 * (lc2**2 + l1 * lc2 * c2) + I2],
        [m2 * (lc2**2 + l1 * lc2 * c2) + I2, m2 * lc2**2 + I2],
    ])
    h = -m2 * l1 * lc2 * s2
    V = sp.Matrix([h * (2 * qd[0] * qd[1] + qd[1]**2), -h * qd[0]**2])
    G = sp.Matrix([(m1 * lc1 + m2 * l1) * g * sp.cos(q[0]) + m2 * lc2 * g * sp.cos(q[0] + q[1]),
                   m2 * lc2 * g * sp.cos(q[0] + q[1])])
    return M, V, G


def _placed(chain):
    """``chain`` with every link rebuilt from its placement (``Link.from_placement``)."""
    links = [ra.Link.from_placement(*link.placement(), joint=link.joint, mass=link.mass, com=link.com,
                                    inertia=link.inertia, name=link.name) for link in chain.links]
    return ra.Chain(links, gravity=chain.gravity, name=chain.name)


PLANAR_SYMBOLS = {"m_link1": "m1", "m_link2": "m2", "cx_link1": "lc1", "cx_link2": "lc2",
                  "Izz_link1": "I1", "Izz_link2": "I2", "g_y": "-g"}


@pytest.mark.parametrize("geometry", ["dh", "placed"])
def test_planar_2r_equals_closed_form(geometry):
    arm = robots.robot("planar_2r")
    assert all(link.is_dh for link in arm.links)
    if geometry == "dh":
        names = {**PLANAR_SYMBOLS, "dh_a_link2": "l1"}
    else:
        arm = _placed(arm)
        assert not any(link.is_dh for link in arm.links)
        names = {**PLANAR_SYMBOLS, "tx_link2": "l1"}
    equations = symbolic.derive(arm, names, simplify=False)
    symbols = {name: sp.Symbol(name) for name in ("m1", "m2", "l1", "lc1", "lc2", "I1", "I2", "g")}
    M, V, G = _spong_2r(**symbols, q=equations.q, qd=equations.qd)
    for name, ours, theirs in (("M", equations.M, M), ("V", equations.V, V), ("G", equations.G, G)):
        difference = (sp.Matrix(ours) - theirs).applyfunc(lambda e: sp.simplify(sp.expand(e)))
        assert difference == sp.zeros(*theirs.shape), (name, difference)


@pytest.mark.parametrize("geometry", ["dh", "placed"])
@pytest.mark.parametrize("parameters", ["numeric", "symbolic"])
def test_planar_2r_matches_numeric_library(geometry, parameters):
    arm = robots.robot("planar_2r", l1=0.7, l2=0.45, m1=2.3, m2=1.1, g=9.80665)
    if geometry == "placed":
        arm = _placed(arm)
    errors = _largest_errors(arm, symbolic.derive(arm, parameters, simplify=False))
    assert max(errors.values()) <= TOL, errors


def test_placed_and_dh_sam_give_the_same_simplified_equations():
    """A DH chain and its placements derive to the same exact, simplified expressions."""
    chain = ra.sam.simple_chain(ra.sam.TABLE_4_1_TRUE)
    dh = symbolic.derive(chain)
    placed = symbolic.derive(_placed(chain))
    for a, b in ((dh.M, placed.M), (dh.V, placed.V), (dh.G, placed.G)):
        assert (sp.Matrix(a) - sp.Matrix(b)).applyfunc(sp.simplify) == sp.zeros(*a.shape)
    assert dh.M[1, 1] == sp.Rational(777, 10)                 # m2 + m3, exact


# ---------------------------------------------------------------------------------------------
# SymbolicChain with placements, exact numbers, the entry point


def test_hand_built_placed_pendulum():
    """A point mass ``m`` at ``(l, 0, 0)`` swinging about ``y`` under gravity ``-g z``.

    Its height is ``-l sin q``, so ``U = -m g l sin q``: ``G = -m g l cos q`` and ``M = m l^2``.
    """
    m, length, g = sp.symbols("m l g")
    identity = ((1, 0, 0), (0, 1, 0), (0, 0, 1))
    pendulum = symbolic.SymbolicChain(
        joint_kinds=("revolute",), dh_rows=(Placement(identity, (0, 0, 0), (0, 1, 0)),), masses=(m,),
        coms=((length, 0, 0),), inertias=(((0, 0, 0), (0, 0, 0), (0, 0, 0)),), gravity=(0, 0, -g),
        values={m: 2.0, length: 0.5, g: 9.81})
    equations = symbolic.derive(pendulum)
    (q,) = equations.q
    assert sp.simplify(equations.M[0, 0] - m * length**2) == 0
    assert sp.simplify(equations.G[0] + m * g * length * sp.cos(q)) == 0
    assert equations.V[0] == 0


@pytest.mark.parametrize("placement, kind, message", [
    (Placement(((1, 0, 0), (0, 1, 0), (0, 0, 2)), (0, 0, 0), (0, 0, 1)), "revolute", "proper rotation"),
    (Placement(((1, 0, 0), (0, 1, 0)), (0, 0, 0), (0, 0, 1)), "revolute", "3x3"),
    (Placement(((1, 0, 0), (0, 1, 0), (0, 0, 1)), (0, 0), (0, 0, 1)), "revolute", "translation"),
    (Placement(((1, 0, 0), (0, 1, 0), (0, 0, 1)), (0, 0, 0), (0, 1, 1)), "revolute", "unit length"),
    (Placement(((1, 0, 0), (0, 1, 0), (0, 0, 1)), (0, 0, 0), None), "prismatic", "joint axis"),
])
def test_bad_placements_are_refused(placement, kind, message):
    with pytest.raises(ra.ModelError, match=message):
        symbolic.SymbolicChain(joint_kinds=(kind,), dh_rows=(placement,), masses=(1,), coms=((0, 0, 0),),
                               inertias=(((0, 0, 0), (0, 0, 0), (0, 0, 0)),), gravity=(0, 0, 0))


def test_exact_rotation_and_axis_reproduce_the_floats():
    rng = np.random.default_rng(3)
    q, r = np.linalg.qr(rng.normal(size=(3, 3)))
    rotation = q @ np.diag(np.sign(np.diag(r)))
    rotation *= np.sign(np.linalg.det(rotation))
    # Random angles, and a short-decimal rpy perturbed by 1e-9 rad: rpy of long decimals.
    perturbed = rpy_to_rotation([0.3, 0.2, 0.1]) @ rpy_to_rotation([1e-9 * np.sqrt(2), 0.0, 0.0])
    for matrix in (rotation, perturbed):
        exact = symbolic.exact_rotation(matrix)
        assert any(e.has(sp.cos) for row in exact for e in row)
        assert np.max(np.abs(np.array(sp.Matrix(exact).evalf(30), dtype=float) - matrix)) <= 1e-14
    # Orthonormal only to 1e-10 (Link accepts 1e-9): no rpy reproduces it, so entry by entry, exactly.
    skewed = rotation + 1e-10 * rng.normal(size=(3, 3))
    exact = symbolic.exact_rotation(skewed)
    assert all(e.is_Rational for row in exact for e in row)
    assert np.array_equal(np.array(sp.Matrix(exact), dtype=float), skewed)
    # Raising the tolerance snaps a URDF's rounded pi/2 (1.570796325) to pi/2.
    rounded = rpy_to_rotation([0.0, 1.570796325, 0.0])
    assert sp.sin(sp.Rational("1.570796325")) in set(np.ravel(symbolic.exact_rotation(rounded)))
    assert symbolic.exact_rotation(rounded, 1e-8) == ((0, 0, 1), (0, 1, 0), (-1, 0, 0))
    axis = rng.normal(size=3)
    exact = np.array([float(v) for v in symbolic.exact_axis(axis)])
    np.testing.assert_allclose(exact, axis / np.linalg.norm(axis), rtol=0, atol=1e-16)
    with pytest.raises(ra.ModelError, match="nonzero"):
        symbolic.exact_axis([0.0, 0.0, 0.0])


def test_derive_robot(urdf_path, tmp_path):
    equations = symbolic.derive_robot("planar_2r", parameters="symbolic", simplify=False)
    assert sp.Symbol("cx_link2") in equations.G.free_symbols
    # A URDF pendulum (2 kg at 0.5 m, swinging about y under the default gravity -9.81 z), cut at
    # tip="l1" from a 2-link file, so l2 (2 kg at 1.5 m) is frozen and lumped into l1: M = sum m l^2
    # = 1/2 + 9/2 and G = -sum m l g cos q = -(1 + 3) 9.81 cos q (see the hand-built pendulum).
    point_mass = _inertial(2.0, "0.5 0 0", "0 0 0", np.zeros((3, 3)))
    path = tmp_path / "pendulum.urdf"
    path.write_text('<?xml version="1.0"?><robot name="pendulum">' + "".join([
        '<link name="base"/>', _joint("j1", "revolute", "base", "l1", "0 0 0", "0 0 0", "0 1 0"),
        f'<link name="l1">{point_mass}</link>', _joint("j2", "revolute", "l1", "l2", "1 0 0", "0 0 0", "0 1 0"),
        f'<link name="l2">{point_mass}</link>']) + "</robot>")
    pendulum = symbolic.derive_robot(urdf=str(path), tip="l1")
    (q,) = pendulum.q
    assert pendulum.M == sp.ImmutableMatrix([[5]])
    assert sp.simplify(pendulum.G[0] + 4 * sp.Rational(981, 100) * sp.cos(q)) == 0
    with pytest.raises(ra.ModelError, match="either"):
        symbolic.derive_robot()
    with pytest.raises(ra.ModelError, match="either"):
        symbolic.derive_robot("planar_2r", urdf=str(urdf_path))
    with pytest.raises(ra.ModelError, match="root and tip"):
        symbolic.derive_robot("planar_2r", tip="l4")
    with pytest.raises(ra.ModelError, match="puma560"):
        symbolic.derive_robot("no_such_arm")
    with pytest.raises(ra.ModelError, match="does not exist"):
        symbolic.derive_robot(urdf=str(urdf_path.parent / "missing.urdf"))


@pytest.mark.slow  # ~15 s: a 6-joint URDF arm, unsimplified
def test_ur5_matches_numeric_library():
    arm = robots.robot("ur5")
    errors = _largest_errors(arm, symbolic.derive(arm, "symbolic", simplify=False), n_states=2)
    assert max(errors.values()) <= TOL, errors
