"""The thesis study: scenarios run end to end, their records and the claims checked against them."""

from .. import _jax  # noqa: F401 -- JAX's 64-bit mode on before any array (robotadapt._jax)
from .records import Claim, RunRecord, ScenarioOutput

__all__ = ["Claim", "RunRecord", "ScenarioOutput"]
