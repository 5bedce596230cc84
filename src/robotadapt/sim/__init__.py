"""The closed-loop simulator, its events and noise, results and metrics."""

from .events import MeasurementNoise, ParameterSchedule, payload_schedule, with_link_mass
from .result import STATUS_MESSAGES, SimulationResult
from .simulate import SensorOptions, simulate

__all__ = [
    "MeasurementNoise", "ParameterSchedule", "STATUS_MESSAGES", "SensorOptions", "SimulationResult",
    "payload_schedule", "simulate", "with_link_mass",
]
from .metrics import cartesian_error, estimate_settling_times, parameter_change, tracking_metrics  # noqa: E402

__all__ += ["cartesian_error", "estimate_settling_times", "parameter_change", "tracking_metrics"]
from .export import timeseries_columns, write_csv, write_netcdf  # noqa: E402

__all__ += ["timeseries_columns", "write_csv", "write_netcdf"]
