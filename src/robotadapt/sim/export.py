"""Export of simulation time series to files that pandas and xarray open in one line.

* CSV: ``pandas.read_csv(path)``; one row per sample, one column per signal.
* netCDF-3 (written with scipy, no extra dependency): ``xarray.open_dataset(path)``; the
  same signals as variables over the ``time`` dimension, with units.
"""

from __future__ import annotations

import numpy as np

from .._io import atomic_path
from ..errors import ModelError


def timeseries_columns(result) -> dict[str, np.ndarray]:
    """Flat ``{column name: (N,) array}`` of a single (unbatched) result.

    Columns: ``t``; per coordinate ``q_<name>``, ``qd_<name>``, ``qdd_<name>``, the same with
    ``_desired``, ``error_<name>`` and ``tau_<name>``; per controller parameter ``estimate_<name>``.
    """
    if np.ndim(result.t) != 1:
        raise ModelError(f"export takes one run; this result has batch shape {np.shape(result.status)}")
    columns = {"t": np.asarray(result.t)}
    signals = (("q", result.q), ("qd", result.qd), ("qdd", result.qdd), ("q_desired", result.q_desired),
               ("qd_desired", result.qd_desired), ("qdd_desired", result.qdd_desired),
               ("error", result.error), ("tau", result.tau))
    for prefix, values in signals:
        values = np.asarray(values)
        for index, name in enumerate(result.coordinate_names):
            key = f"{prefix}_{name}" if "_desired" not in prefix else f"{prefix.split('_')[0]}_{name}_desired"
            columns[key] = values[:, index]
    estimates = np.asarray(result.estimates)
    for index, name in enumerate(result.parameter_names):
        columns[f"estimate_{name}"] = estimates[:, index]
    return columns


def write_csv(result, path) -> None:
    """Write the time series of one run as CSV, atomically."""
    columns = timeseries_columns(result)
    table = np.column_stack(list(columns.values()))
    header = ",".join(f'"{name}"' if "," in name else name for name in columns)
    with atomic_path(path) as temporary:
        np.savetxt(temporary, table, delimiter=",", header=header, comments="", fmt="%.12g")


def write_netcdf(result, path) -> None:
    """Write the time series of one run as netCDF-3 (``xarray.open_dataset`` reads it), atomically."""
    from scipy.io import netcdf_file

    columns = timeseries_columns(result)
    with atomic_path(path) as temporary:
        with netcdf_file(temporary, "w") as handle:
            handle.createDimension("time", columns["t"].shape[0])
            for name, values in columns.items():
                variable_name = "time" if name == "t" else "".join(c if c.isalnum() or c == "_" else "_" for c in name)
                variable = handle.createVariable(variable_name, "d", ("time",))
                variable[:] = values
                variable.long_name = name
                if name == "t":
                    variable.units = "s"
