"""Exception hierarchy of robotadapt.

Every error raised on purpose by the toolkit derives from :class:`RobotadaptError`, so a
caller can catch the toolkit's errors without catching programming errors. Each message
names the offending value and says what to do about it.
"""


class RobotadaptError(Exception):
    """Base class of every error raised on purpose by robotadapt."""


class ModelError(RobotadaptError, ValueError):
    """An invalid model or model input: bad inertia, wrong array shape, unreachable pose."""


class ConfigError(RobotadaptError, ValueError):
    """An invalid scenario or configuration: unknown key, wrong type, impossible value."""


class SimulationError(RobotadaptError, RuntimeError):
    """A simulation that stopped early: non-finite state, or a pose outside the model's region."""
