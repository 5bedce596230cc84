"""Controllers of robotadapt: computed torque, PD, adaptive laws, and gain design."""

from .. import _jax  # noqa: F401 -- JAX's 64-bit mode on before any array (robotadapt._jax)
from .adaptation import AdaptationLaw
from .adaptive import AbstractAdaptiveController, AdaptiveState, CraigAdaptive, SpongOrtegaAdaptive
from .base import AbstractController, Measurement, Setpoint, tracking_errors
from .computed_torque import ComputedTorque
from .gains import (
    THESIS_GAIN_SPEC,
    AdaptationGains,
    LyapunovMatrices,
    PDGains,
    SPRCheck,
    adaptation_gains,
    check_spr,
    design_pd_gains,
    lyapunov_function,
    lyapunov_matrices,
    require_spr,
    settling_time,
)
from .pd import PDController
from .slotine_li import SlotineLi

__all__ = [
    "AbstractAdaptiveController", "AbstractController", "AdaptationGains", "AdaptationLaw", "AdaptiveState", "ComputedTorque",
    "CraigAdaptive", "LyapunovMatrices", "Measurement", "PDController", "PDGains", "SPRCheck",
    "Setpoint", "SlotineLi", "SpongOrtegaAdaptive", "THESIS_GAIN_SPEC", "adaptation_gains",
    "check_spr", "design_pd_gains", "lyapunov_function", "lyapunov_matrices", "require_spr",
    "settling_time", "tracking_errors",
]
