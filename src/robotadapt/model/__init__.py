"""Manipulator models: DH chains, constrained and linear-in-parameters models."""

from .base import AbstractModel, WrappedModel
from .chain import JOINT_KINDS, Chain, Link, inertial_parameters
from .constrained import AbstractConstraint, ConstrainedModel
from .inertia import PARAMETER_NAMES, body_from_inertial_vector, inertia_matrix, inertial_vector
from .linear import LinearParameterModel

__all__ = [
    "AbstractConstraint", "AbstractModel", "Chain", "ConstrainedModel", "JOINT_KINDS", "Link",
    "LinearParameterModel", "PARAMETER_NAMES", "body_from_inertial_vector", "inertia_matrix",
    "inertial_parameters", "inertial_vector", "WrappedModel",
]
