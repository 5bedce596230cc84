"""robotadapt: adaptive control of manipulators whose model is uncertain or simplified.

Numbers are float64 throughout: importing robotadapt enables JAX's 64-bit mode.
"""

import jax

jax.config.update("jax_enable_x64", True)

from . import control, identify, reference, robots, sam, sim  # noqa: E402
from .control import (  # noqa: E402
    AdaptationLaw,
    ComputedTorque,
    CraigAdaptive,
    PDController,
    SlotineLi,
    SpongOrtegaAdaptive,
    design_pd_gains,
)
from .dynamics import (  # noqa: E402
    bias_vector,
    coriolis_vector,
    forward_dynamics,
    forward_kinematics,
    geometric_jacobian,
    gravity_vector,
    inverse_dynamics,
    kinetic_energy,
    mass_matrix,
    mvg,
    regressor,
    regressor_offset,
    rnea,
    solve_spd,
)
from .errors import ConfigError, ModelError, RobotadaptError, SimulationError  # noqa: E402
from .model.augmented import AugmentedModel, BasisTerm  # noqa: E402
from .reference import Trajectory  # noqa: E402
from .sim import (  # noqa: E402
    MeasurementNoise,
    ParameterSchedule,
    SimulationResult,
    Status,
    Workspace,
    payload_schedule,
    simulate,
)
from .model import (  # noqa: E402
    AbstractConstraint,
    AbstractModel,
    Chain,
    ConstrainedModel,
    JointLimits,
    Link,
    LinearParameterModel,
    body_from_inertial_vector,
    inertial_parameters,
    inertial_vector,
    load_urdf,
)
from .robots import list_robots, robot  # noqa: E402

__version__ = "0.1.0"

_LAZY = {
    "derive_equations": ("robotadapt.dynamics.symbolic", "derive"),
    "derive_robot": ("robotadapt.dynamics.symbolic", "derive_robot"),
    "SymbolicEquations": ("robotadapt.dynamics.symbolic", "SymbolicEquations"),
    "SymbolicChain": ("robotadapt.dynamics.symbolic", "SymbolicChain"),
    "symbolic_chain": ("robotadapt.dynamics.symbolic", "symbolic_chain"),
}


def __getattr__(name):
    # The symbolic layer loads sympy's printers; import it only when asked for.
    if name in _LAZY:
        import importlib

        module, attribute = _LAZY[name]
        return getattr(importlib.import_module(module), attribute)
    raise AttributeError(f"module 'robotadapt' has no attribute {name!r}")

__all__ = [
    "AdaptationLaw", "AugmentedModel", "BasisTerm", "ComputedTorque", "CraigAdaptive",
    "MeasurementNoise", "PDController", "ParameterSchedule", "SimulationResult", "SlotineLi",
    "SpongOrtegaAdaptive", "Trajectory", "control", "reference", "design_pd_gains", "payload_schedule", "sim", "simulate",
    "AbstractConstraint", "AbstractModel", "Chain", "ConfigError", "ConstrainedModel", "Link",
    "LinearParameterModel", "ModelError", "RobotadaptError", "SimulationError", "bias_vector",
    "body_from_inertial_vector", "coriolis_vector", "forward_dynamics", "forward_kinematics",
    "geometric_jacobian", "gravity_vector", "inertial_parameters", "inertial_vector",
    "inverse_dynamics", "kinetic_energy", "mass_matrix", "mvg", "regressor", "regressor_offset",
    "rnea", "sam", "solve_spd", "JointLimits", "identify", "Status", "Workspace", "load_urdf", "robots", "robot", "list_robots", *_LAZY,
]
