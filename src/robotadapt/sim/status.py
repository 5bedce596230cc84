"""How a simulation ended: :class:`Status`, an integer enumeration whose members carry their message.

The integer values are the ``status`` codes a :class:`~robotadapt.sim.SimulationResult`
records (an array, batched under ``vmap``); ``Status(int(result.status))`` gives the member.
"""

from __future__ import annotations

import enum


class Status(enum.IntEnum):
    """Outcome of a run: ``0`` completed, anything else the reason it stopped.

    Each member compares equal to its integer code and has a ``message`` (what
    ``metrics.json`` writes as the failure ``reason``).

    Examples
    --------
    >>> Status(3).name, Status.DIVERGED == 3
    ('DIVERGED', True)
    >>> Status.LEFT_WORKSPACE.message
    'the plant left its declared workspace'
    """

    message: str

    def __new__(cls, value: int, message: str):
        member = int.__new__(cls, value)
        member._value_ = value
        member.message = message
        return member

    COMPLETED = 0, "completed"
    NON_FINITE_STATE = 1, "the plant state became non-finite"
    INVALID_REGION = 2, "the plant left its model's valid region (e.g. an unreachable or singular pose)"
    DIVERGED = 3, "the plant state exceeded the divergence bound"
    NON_FINITE_FORCE = 4, "the controller produced a non-finite generalized force"
    LEFT_WORKSPACE = 5, "the plant left its declared workspace"


STATUS_MESSAGES = {int(member): member.message for member in Status}
"""``{code: message}`` of every :class:`Status` (kept for code that indexes by integer)."""
