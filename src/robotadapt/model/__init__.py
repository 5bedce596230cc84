"""Manipulator models: DH and URDF chains, constrained and linear-in-parameters models."""

from .. import _jax  # noqa: F401 -- JAX's 64-bit mode on before any array (robotadapt._jax)
from .base import AbstractModel, WrappedModel
from .chain import JOINT_KINDS, Chain, JointLimits, Link, inertial_parameters, rotation_to_rpy, rpy_to_rotation
from .constrained import AbstractConstraint, ConstrainedModel
from .inertia import (
    PARAMETER_NAMES,
    body_from_inertial_vector,
    combine_bodies,
    inertia_matrix,
    inertial_vector,
    transform_body,
)
from .linear import LinearParameterModel
from .urdf import load_urdf

__all__ = [
    "AbstractConstraint", "AbstractModel", "Chain", "ConstrainedModel", "JOINT_KINDS", "JointLimits", "Link",
    "LinearParameterModel", "PARAMETER_NAMES", "body_from_inertial_vector", "combine_bodies", "inertia_matrix",
    "inertial_parameters", "inertial_vector", "load_urdf", "rotation_to_rpy", "rpy_to_rotation", "transform_body",
    "WrappedModel",
]
