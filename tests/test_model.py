"""Links, chains, inertial parameters and model validation (robotadapt.model)."""

from __future__ import annotations

import dataclasses

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
import pytest

import oracles
import robotadapt as ra
from oracles import compare


def _point_cloud(seed, count=7):
    rng = np.random.default_rng(seed)
    return rng.uniform(0.1, 2.0, count), rng.uniform(-1.0, 1.0, (count, 3))


def _second_moment(masses, points):
    """Inertia of point masses about the origin: sum m (|r|^2 E - r r^T)."""
    return sum(m * (r @ r * np.eye(3) - np.outer(r, r)) for m, r in zip(masses, points))


# --------------------------------------------------------------------------------------
# Inertial parameters
# --------------------------------------------------------------------------------------


@pytest.mark.parametrize("seed", range(4))
def test_inertial_vector_matches_a_point_mass_body(seed):
    """Parallel-axis theorem against a rigid body made of point masses, summed directly."""
    masses, points = _point_cloud(seed)
    mass = masses.sum()
    com = (masses[:, None] * points).sum(axis=0) / mass
    inertia_com = _second_moment(masses, points - com)
    origin = _second_moment(masses, points)
    pi = ra.inertial_vector(mass, com, inertia_com)
    expected = [mass, *(mass * com), origin[0, 0], origin[0, 1], origin[1, 1], origin[0, 2], origin[1, 2],
                origin[2, 2]]
    compare("inertial_vector vs point-mass sums", pi, expected, rtol=1e-14)
    compare("inertial_vector vs point-mass sums", ra.model.inertia_matrix(pi), origin, rtol=1e-14)
    back_mass, back_com, back_inertia = ra.body_from_inertial_vector(pi)
    compare("body_from_inertial_vector round trip", back_mass, mass, rtol=1e-14)
    compare("body_from_inertial_vector round trip", back_com, com, rtol=1e-14)
    compare("body_from_inertial_vector round trip", back_inertia, inertia_com, rtol=1e-13)
    # A point-mass body is physical: the link accepts it.
    ra.Link(mass=mass, com=com, inertia=inertia_com)


def test_inertia_matrix_batches():
    pis = np.stack([ra.inertial_vector(*_body(seed)) for seed in range(3)])
    batched = ra.model.inertia_matrix(pis)
    assert batched.shape == (3, 3, 3)
    for k in range(3):
        compare("vmap / batch vs loop", batched[k], ra.model.inertia_matrix(pis[k]), rtol=1e-15)


def _body(seed):
    masses, points = _point_cloud(seed)
    com = (masses[:, None] * points).sum(axis=0) / masses.sum()
    return masses.sum(), com, _second_moment(masses, points - com)


def test_chain_parameters_are_the_links_vectors_in_order(random_robot):
    robot, chain = random_robot(4)
    params = ra.inertial_parameters(chain)
    assert params.shape == (10 * len(robot.kinds),)
    for k in range(len(robot.kinds)):
        compare("inertial_vector vs point-mass sums", params[10 * k:10 * k + 10],
                ra.inertial_vector(robot.mass[k], robot.com[k], robot.inertia[k]), rtol=1e-15)
    assert chain.parameter_names[:10] == tuple(f"{n}_1" for n in ra.model.PARAMETER_NAMES)
    compare("inertial_vector vs point-mass sums", chain.parameters, params)


# --------------------------------------------------------------------------------------
# Links and chains
# --------------------------------------------------------------------------------------


def test_chain_structure(true_params):
    chain = ra.sam.complex_chain(true_params)
    assert chain.n_links == 4 and chain.n_dof == 3
    assert chain.joint_kinds == ("revolute", "revolute", "revolute", "fixed")
    assert chain.coordinate_kinds == ("revolute",) * 3
    assert chain.coordinate_names == ("q1", "q2", "q3")
    assert "m_payload" in chain.parameter_names and "Izz_turntable" in chain.parameter_names
    simple = ra.sam.simple_chain(true_params)
    assert simple.coordinate_kinds == ("revolute", "prismatic")


def test_pendulum_closed_form_and_link_built_under_jit():
    """tau = (m l^2 + Izz) qdd + m g l cos q for a horizontal-axis pendulum; the link is built inside jit."""
    length, izz = 0.8, 0.05

    @jax.jit
    def torque(mass, q, qdd):
        link = ra.Link(alpha=np.pi / 2, mass=mass, com=[length, 0.0, 0.0], inertia=jnp.diag(jnp.array([0, izz, izz])))
        return ra.rnea(ra.Chain([link]), q, jnp.zeros(1), qdd)

    for mass, q, qdd in ((2.0, 0.3, 1.5), (0.5, -1.2, -0.7)):
        expected = (mass * length**2 + izz) * qdd + mass * 9.81 * length * np.cos(q)
        compare("rnea vs pendulum closed form", torque(mass, jnp.array([q]), jnp.array([qdd])), [expected],
                rtol=1e-14)


def test_models_are_immutable_pytrees(true_params):
    chain = ra.sam.complex_chain(true_params)
    heavier = eqx.tree_at(lambda c: c.links[3].mass, chain, 20.0)
    assert float(chain.links[3].mass) == 10.0 and float(heavier.links[3].mass) == 20.0
    leaves = jax.tree_util.tree_leaves(chain)
    assert all(isinstance(leaf, jax.Array) for leaf in leaves)
    with pytest.raises(dataclasses.FrozenInstanceError):
        chain.links[0].mass = 1.0


# --------------------------------------------------------------------------------------
# Errors: each names the offending value
# --------------------------------------------------------------------------------------

ROD = np.diag([0.0, 0.1, 0.1])


def test_link_validation_errors():
    with pytest.raises(ra.ModelError, match=r"link 'arm': mass must be >= 0 kg, got -1\.0"):
        ra.Link(mass=-1.0, name="arm")
    with pytest.raises(ra.ModelError, match="inertia must be symmetric"):
        ra.Link(mass=1.0, inertia=[[1.0, 0.2, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]])
    with pytest.raises(ra.ModelError, match=r"inertia must be positive semidefinite, got principal moments \[-1\.0"):
        ra.Link(mass=1.0, inertia=np.diag([-1.0, 1.0, 1.0]))
    with pytest.raises(ra.ModelError, match="break the triangle inequality I1 \\+ I2 >= I3"):
        ra.Link(mass=1.0, inertia=np.diag([0.1, 0.1, 1.0]))
    with pytest.raises(ra.ModelError, match=r"com must have shape \(3,\), got \(2,\)"):
        ra.Link(mass=1.0, com=[0.1, 0.2])
    with pytest.raises(ra.ModelError, match=r"joint must be one of \('revolute', 'prismatic', 'fixed'\), got 'ball'"):
        ra.Link(joint="ball")
    with pytest.raises(ra.ModelError, match=r"inertia must have shape \(3, 3\), got \(3,\)"):
        ra.Link(inertia=[1.0, 1.0, 1.0])
    with pytest.raises(ra.ModelError, match=r"a must be a scalar, got shape \(2,\)"):
        ra.Link(a=[1.0, 2.0])
    with pytest.raises(ra.ModelError, match="d must be finite, got nan"):
        ra.Link(d=float("nan"))
    with pytest.raises(ra.ModelError, match="inertia has non-finite entries"):
        ra.Link(inertia=np.diag([np.inf, 1.0, 1.0]))


def test_chain_validation_errors():
    with pytest.raises(ra.ModelError, match="a Chain needs at least one link, got none"):
        ra.Chain([])
    with pytest.raises(ra.ModelError, match="all links are fixed"):
        ra.Chain([ra.Link(joint="fixed")])
    with pytest.raises(ra.ModelError, match=r"links\[1\] must be a robotadapt.Link, got dict"):
        ra.Chain([ra.Link(), {"a": 1.0}])
    with pytest.raises(ra.ModelError, match=r"gravity must have shape \(3,\), got \(2,\)"):
        ra.Chain([ra.Link()], gravity=(0.0, -9.81))


def test_shape_errors_in_the_algorithms(simple_chain):
    with pytest.raises(ra.ModelError, match=r"q must have shape \(\.\.\., 2\) for this 2-coordinate model, got shape \(3,\)"):
        ra.rnea(simple_chain, [0.0, 1.0, 2.0], [0.0, 0.0], [0.0, 0.0])
    with pytest.raises(ra.ModelError, match=r"qdd must have shape \(\.\.\., 2\).*got shape \(\)"):
        ra.rnea(simple_chain, [0.0, 1.0], [0.0, 0.0], 0.0)
    with pytest.raises(ra.ModelError, match=r"q must have shape \(\.\.\., 2\).*got shape \(4, 1\)"):
        ra.mass_matrix(simple_chain, np.zeros((4, 1)))
    with pytest.raises(ra.ModelError, match=r"tau must have shape \(\.\.\., 2\)"):
        ra.forward_dynamics(simple_chain, [0.0, 1.0], [0.0, 0.0], [1.0])
    with pytest.raises(ra.ModelError, match=r"inertial parameters must have shape \(30,\) for a 3-link chain, got \(29,\)"):
        ra.inverse_dynamics(simple_chain, [0.0, 1.0], [0.0, 0.0], [0.0, 0.0], params=np.zeros(29))
    with pytest.raises(ra.ModelError, match=r"frame must be in 1\.\.3 \(or negative\), got 4"):
        ra.geometric_jacobian(simple_chain, [0.0, 1.0], frame=4)


def test_inertial_vector_errors():
    with pytest.raises(ra.ModelError, match="the COM of a body with mass 0.0 kg is undefined; give a positive mass"):
        ra.body_from_inertial_vector(np.zeros(10))
    with pytest.raises(ra.ModelError, match=r"an inertial parameter vector has shape \(10,\), got \(9,\)"):
        ra.body_from_inertial_vector(np.ones(9))


def test_linear_parameter_model_errors(simple_chain):
    with pytest.raises(ra.ModelError, match="to_base is not affine in the parameters"):
        ra.LinearParameterModel.from_function(simple_chain, ["k"], [1.0], lambda p: jnp.zeros(30).at[0].set(p[0] ** 2))
    with pytest.raises(ra.ModelError, match=r"parameter names must be unique, got \('a', 'a'\)"):
        ra.LinearParameterModel(simple_chain, ["a", "a"], [1.0, 2.0], np.zeros((30, 2)), np.zeros(30))
    with pytest.raises(ra.ModelError, match=r"matrix must have shape \(30, 1\), got \(29, 1\)"):
        ra.LinearParameterModel(simple_chain, ["a"], [1.0], np.zeros((29, 1)), np.zeros(30))
    with pytest.raises(ra.ModelError, match=r"values must have shape \(1,\)"):
        ra.LinearParameterModel(simple_chain, ["a"], [1.0, 2.0], np.zeros((30, 1)), np.zeros(30))
    with pytest.raises(ra.ModelError, match=r"offset must have shape \(30,\), got \(3,\)"):
        ra.LinearParameterModel(simple_chain, ["a"], [1.0], np.zeros((30, 1)), np.zeros(3))


def test_errors_are_value_errors_of_the_toolkit():
    with pytest.raises(ValueError):
        ra.Link(mass=-2.0)
    with pytest.raises(ra.RobotadaptError):
        ra.Link(mass=-2.0)


def test_random_inertias_are_physical():
    rng = np.random.default_rng(0)
    for _ in range(20):
        inertia = oracles.random_inertia(rng)
        moments = np.linalg.eigvalsh(inertia)
        assert moments[0] > 0 and moments[0] + moments[1] >= moments[2]
        ra.Link(mass=1.0, inertia=inertia)
