"""Desired trajectories: operator-force admittance, point-to-point, sinusoids, recorded samples.

Every generator returns a :class:`Trajectory` sampled at a uniform period ``dt`` from
``t = 0``. Generators whose inputs are numbers (gains, amplitudes, peak forces) are pure JAX
and can be ``jit``-ted and ``vmap``-ped over those numbers; the eager checks (arguments,
singular or out-of-workspace poses) run when the values are concrete.
"""

from .. import _jax  # noqa: F401 -- JAX's 64-bit mode on before any array (robotadapt._jax)
from ._admittance import (
    SAM_WORKSPACE,
    SINGULARITY_TOLERANCE,
    THESIS_DURATION,
    THESIS_FORCE_GAIN,
    THESIS_PUSHES,
    THESIS_START,
    admittance,
    check_path,
    sam_admittance,
    sam_task_map,
    thesis_push_profile,
    thesis_trajectory,
)
from ._analytic import from_function, sinusoids
from ._forces import PUSH_SHAPES, SAMPLED_KINDS, PushProfile, SampledForce, push_pattern
from ._polynomial import point_to_point, waypoints
from ._recorded import recorded
from ._taskmap import AbstractTaskMap, ChainTaskMap, FunctionTaskMap
from ._trajectory import Trajectory

__all__ = [
    "PUSH_SHAPES", "SAMPLED_KINDS", "SAM_WORKSPACE", "SINGULARITY_TOLERANCE", "THESIS_DURATION",
    "THESIS_FORCE_GAIN", "THESIS_PUSHES", "THESIS_START", "AbstractTaskMap", "ChainTaskMap",
    "FunctionTaskMap", "PushProfile", "SampledForce", "Trajectory", "admittance", "check_path",
    "from_function", "point_to_point", "push_pattern", "recorded", "sam_admittance", "sam_task_map",
    "sinusoids", "thesis_push_profile", "thesis_trajectory", "waypoints",
]
