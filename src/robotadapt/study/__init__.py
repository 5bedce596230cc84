"""The thesis study: scenarios run end to end, their records and the claims checked against them."""

from .records import Claim, RunRecord, ScenarioOutput

__all__ = ["Claim", "RunRecord", "ScenarioOutput"]
