"""Rigid-body algorithms: kinematics, recursive Newton-Euler and the terms derived from it."""

from .. import _jax  # noqa: F401 -- JAX's 64-bit mode on before any array (robotadapt._jax)
from . import checked
from .kinematics import end_effector_position, forward_kinematics, geometric_jacobian
from .linalg import solve_spd
from .rnea import rnea
from .terms import (
    bias_vector,
    coriolis_vector,
    forward_dynamics,
    gravity_vector,
    inverse_dynamics,
    kinetic_energy,
    mass_matrix,
    mvg,
    regressor,
    regressor_offset,
)

__all__ = [
    "bias_vector", "checked", "coriolis_vector", "end_effector_position", "forward_dynamics", "forward_kinematics", "geometric_jacobian",
    "gravity_vector", "inverse_dynamics", "kinetic_energy", "mass_matrix", "mvg", "regressor",
    "regressor_offset", "rnea", "solve_spd",
]
from .terms import coriolis_matrix_product, passivity_forces  # noqa: E402

__all__ += ["coriolis_matrix_product", "passivity_forces"]
