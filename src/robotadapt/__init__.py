"""robotadapt: adaptive control of manipulators whose model is uncertain or simplified.

**64-bit JAX.** Numbers are float64 throughout, so robotadapt turns on JAX's 64-bit mode
(``jax.config.update("jax_enable_x64", True)``, in :mod:`robotadapt._jax`) as soon as any of
its modules that uses JAX is imported, and at ``import robotadapt`` itself when JAX is
already imported: this is process-wide and applies to your own JAX arrays too. Arrays you
create *before* any of this (``import jax.numpy`` first, arrays next, robotadapt last) stay
float32; import robotadapt first. Turning the mode off again afterwards is not supported.

The public names below are imported on first use (:pep:`562`): ``import robotadapt`` and
the command line's ``--help``, ``--version`` and ``list`` do not import JAX; ``ra.rnea``,
``ra.simulate``, ``ra.Chain``... import their subpackage (and JAX) when first touched.

Examples
--------
>>> import robotadapt as ra
>>> ra.__version__
'0.1.0'
>>> ra.rnea.__module__, ra.Chain.__module__
('robotadapt.dynamics.rnea', 'robotadapt.model.chain')
>>> "simulate" in dir(ra)
True
"""

import importlib
import sys

if "jax" in sys.modules:  # JAX is loaded anyway: 64-bit mode now, before the caller makes more arrays
    from . import _jax  # noqa: F401

__version__ = "0.1.0"

_SUBMODULES = ("cli", "commands", "config", "control", "dynamics", "errors", "identify", "model", "native", "reference",
               "report", "robots", "sam", "sim", "study", "sweep")
"""Subpackages and modules reachable as attributes (``ra.sim``, ``ra.dynamics``), imported on first use."""

_EXPORTS = {
    **dict.fromkeys(("AdaptationLaw", "ComputedTorque", "CraigAdaptive", "PDController", "SlotineLi",
                     "SpongOrtegaAdaptive", "design_pd_gains"), "robotadapt.control"),
    **dict.fromkeys(("bias_vector", "coriolis_vector", "forward_dynamics", "forward_kinematics",
                     "geometric_jacobian", "gravity_vector", "inverse_dynamics", "kinetic_energy", "mass_matrix",
                     "mvg", "regressor", "regressor_offset", "rnea", "solve_spd"), "robotadapt.dynamics"),
    **dict.fromkeys(("ConfigError", "ModelError", "RobotadaptError", "SimulationError"), "robotadapt.errors"),
    **dict.fromkeys(("AugmentedModel", "BasisTerm"), "robotadapt.model.augmented"),
    "Trajectory": "robotadapt.reference",
    **dict.fromkeys(("MeasurementNoise", "ParameterSchedule", "SimulationResult", "Status", "Workspace",
                     "payload_schedule", "simulate"), "robotadapt.sim"),
    **dict.fromkeys(("AbstractConstraint", "AbstractModel", "Chain", "ConstrainedModel", "JointLimits", "Link",
                     "LinearParameterModel", "body_from_inertial_vector", "inertial_parameters",
                     "inertial_vector", "load_urdf"), "robotadapt.model"),
    **dict.fromkeys(("list_robots", "robot"), "robotadapt.robots"),
}
"""Public name -> the module it is taken from (under the same name)."""

_RENAMED = {
    "derive_equations": ("robotadapt.dynamics.symbolic", "derive"),
    "derive_robot": ("robotadapt.dynamics.symbolic", "derive_robot"),
    "SymbolicEquations": ("robotadapt.dynamics.symbolic", "SymbolicEquations"),
    "SymbolicChain": ("robotadapt.dynamics.symbolic", "SymbolicChain"),
    "symbolic_chain": ("robotadapt.dynamics.symbolic", "symbolic_chain"),
}
"""Public name -> (module, attribute) where the two differ, and the symbolic layer (sympy's printers)."""

__all__ = [
    *_EXPORTS, *_RENAMED, "control", "identify", "reference", "robots", "sam", "sim",
]


def __getattr__(name):
    if name in _SUBMODULES:
        value = importlib.import_module(f"robotadapt.{name}")
    elif name in _EXPORTS:
        value = getattr(importlib.import_module(_EXPORTS[name]), name)
    elif name in _RENAMED:
        module, attribute = _RENAMED[name]
        value = getattr(importlib.import_module(module), attribute)
    else:
        raise AttributeError(f"module 'robotadapt' has no attribute {name!r}")
    globals()[name] = value  # later look-ups are plain attribute reads
    return value


def __dir__():
    return sorted({*globals(), *__all__, *_SUBMODULES})
