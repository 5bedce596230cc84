"""The tuner's search records: what a tune found, in a small JSON file that needs no JAX to read.

A *search record* sums up one tune of one controller of one scenario (``docs/tuning.md``,
"Search records"): the command that ran it, its constraints, how many points it evaluated
and how many were feasible, its wall time, and three points, each with its ``overrides``
(the ``--set`` keys of the point, index form) and its ``metrics``:

* ``shipped``: the settings the scenario ships with (what ``robotadapt run`` runs);
* ``best_feasible``: the feasible point with the smallest max Cartesian error;
* ``lowest_error_any``: the point with the smallest max Cartesian error whatever it violates,
  with ``violated`` (the names of the constraints it breaks);

and ``binding_constraint``: the constraint that the points with a lower error than the best
feasible one break most often, or, when none of them breaks one, the end of a free number's
range where the best feasible point sits (``None`` when neither). The records of the
built-in scenarios are shipped in ``robotadapt/config/builtin/tuned/<scenario>.<controller>.json``;
:func:`shipped_search` reads one. :func:`search_record` builds a record from the rows of a tune
(plain dicts), and :func:`write_record` writes it; ``robotadapt tune`` writes ``DIR/search.json``.

This module imports only the standard library, so the claims (:mod:`robotadapt.sam._claims`)
can read the records without importing JAX.
"""

from __future__ import annotations

import json
import math
import os
from pathlib import Path

FORMAT = 1
"""Version of the record format (``"format"`` of every record)."""

TUNED = Path(__file__).resolve().parent.parent / "config" / "builtin" / "tuned"
"""Directory of the shipped search records of the built-in scenarios."""

CONSTRAINT_COLUMNS = (
    ("payload_tolerance", "payload_error"),
    ("roughness_factor", "roughness_ratio"),
    ("bound_limit", "bound_fraction"),
)
"""``(constraint name, the row's column it bounds)`` of the numeric constraints
(:class:`robotadapt.tune.Constraints`)."""

WORKSPACE = "workspace"
"""Name of the constraint "the plant stays inside its declared workspace"."""
DIVERGENCE = "no_divergence"
"""Name of the constraint "the run completes"."""

METRICS = ("max_cartesian_error_m", "rms_cartesian_error_m", "ratio_vs_computed_torque",
           "ratio_vs_computed_torque_augmented", "payload_change_estimate_kg", "payload_error",
           "torque_roughness_ratio", "fraction_at_bound", "workspace_excursion_m", "status")
"""The metrics of every point of a record (``None`` where a scenario has no such quantity)."""


def shipped_search(scenario: str, controller: str, directory=None) -> dict | None:
    """The search record of ``controller`` in the built-in ``scenario``, or ``None`` if none is shipped.

    Parameters
    ----------
    scenario : str
        The scenario's name (``"thesis-case3"``).
    controller : str
        The controller's name in it (``"adaptive_augmented"``).
    directory : path-like, optional
        Where the records are (default :data:`TUNED`, the shipped ones).

    Returns
    -------
    dict or None
        The record (module docstring; ``"path"`` added: the file it was read from).

    Raises
    ------
    ValueError
        If the file exists but is not a record of that scenario and controller (a damaged or
        renamed file): the message names the file.

    Examples
    --------
    >>> import tempfile
    >>> folder = tempfile.mkdtemp()
    >>> record = search_record(scenario="s", controller="c", command="robotadapt tune s --controller c",
    ...                        constraints={"payload_tolerance": 0.1}, rows=[], shipped=None, wall_time_s=1.0)
    >>> _ = write_record(Path(folder) / "s.c.json", record)
    >>> shipped_search("s", "c", folder)["command"]
    'robotadapt tune s --controller c'
    >>> shipped_search("s", "other", folder) is None
    True
    """
    for name, value in (("scenario", scenario), ("controller", controller)):
        if not isinstance(value, str) or not value or os.sep in value or "/" in value:
            raise ValueError(f"shipped_search: {name} must be a plain name, got {value!r}")
    path = Path(TUNED if directory is None else directory) / f"{scenario}.{controller}.json"
    if not path.is_file():
        return None
    try:
        record = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, json.JSONDecodeError) as error:
        raise ValueError(f"{path}: not a readable search record ({error}); re-run the command that wrote it") from None
    if not isinstance(record, dict) or record.get("scenario") != scenario or record.get("controller") != controller:
        raise ValueError(f"{path}: not the search record of {scenario} / {controller} (it names "
                         f"{record.get('scenario') if isinstance(record, dict) else record!r} / "
                         f"{record.get('controller') if isinstance(record, dict) else ''}); re-run its tune")
    record["path"] = str(path)
    return record


def violated(row: dict, constraints: dict) -> list:
    """The names of the constraints a tune row (a dict of its columns) breaks, in a fixed order.

    Examples
    --------
    >>> violated({"status": "completed", "payload_error": 0.16, "roughness_ratio": 0.9, "bound_fraction": 0.0,
    ...           "workspace_excursion_m": 0.0},
    ...          {"payload_tolerance": 0.1, "roughness_factor": 3.0, "bound_limit": 0.05})
    ['payload_tolerance']
    >>> violated({"status": "failed"}, {})
    ['no_divergence']
    """
    if row.get("status") != "completed":
        return [DIVERGENCE]
    out = []
    for name, column in CONSTRAINT_COLUMNS:
        value = _number(row.get(column))
        if name in constraints and value is not None and value > constraints[name]:
            out.append(name)
    excursion = _number(row.get("workspace_excursion_m"))
    if excursion is not None and excursion > 0:
        out.append(WORKSPACE)
    return out


def point(row: dict | None, keys, baselines: dict, fixed: dict | None = None) -> dict | None:
    """``{"overrides", "metrics"}`` of a tune row: its free numbers and :data:`METRICS`.

    ``keys`` maps each free number's full key (``controllers.<name>.<key>``, a column of the
    row) to the key it is written under in ``overrides``; ``baselines`` maps a computed-torque
    controller's name to its max Cartesian error (m), the denominators of the ratios; ``fixed``
    (the tune's fixed overrides, which every point shares) come first in ``overrides``.
    """
    if row is None:
        return None
    error = _number(row.get("max_cartesian_error_m"))
    roughness = _number(row.get("roughness_ratio"))
    metrics = {
        "max_cartesian_error_m": error,
        "rms_cartesian_error_m": _number(row.get("rms_cartesian_error_m")),
        "payload_change_estimate_kg": _number(row.get("payload_change_estimate_kg")),
        "payload_error": _number(row.get("payload_error")),
        "torque_roughness_ratio": roughness,
        "fraction_at_bound": _number(row.get("bound_fraction")),
        "workspace_excursion_m": _number(row.get("workspace_excursion_m")),
        "status": row.get("status"),
    }
    for name in ("computed_torque", "computed_torque_augmented"):
        scale = _number(baselines.get(name))
        metrics[f"ratio_vs_{name}"] = scale / error if scale is not None and error else None
    return {"overrides": {**dict(fixed or {}), **{written: _plain(row[key]) for key, written in keys.items()}},
            "metrics": {name: metrics[name] for name in METRICS}}


def search_record(*, scenario: str, controller: str, command: str, constraints: dict, rows: list, shipped,
                  wall_time_s: float, keys: dict | None = None, baselines: dict | None = None,
                  machine: str | None = None, best: dict | None = None, ranges: dict | None = None,
                  fixed: dict | None = None, extra: dict | None = None) -> dict:
    """A search record (module docstring) from the rows of a tune.

    Parameters
    ----------
    scenario, controller, command : str
    constraints : dict
        ``{name: value}`` of :class:`robotadapt.tune.Constraints` (the workspace and
        no-divergence constraints always hold and are added).
    rows : list of dict
        Every evaluated point (the table's rows; the default point included).
    shipped : dict or None
        The row of the scenario's shipped settings.
    wall_time_s : float
    keys : dict, optional
        Full key of each free number -> key written in ``overrides`` (default: the same).
    baselines : dict, optional
        ``{computed-torque controller: max Cartesian error (m)}``.
    machine : str, optional
        Where it ran (a note).
    best : dict, optional
        The row reported as the best feasible point (the tuner's rounded best); default the
        feasible row with the smallest max Cartesian error.
    ranges : dict, optional
        ``{full key: (low, high)}`` of the free numbers: the best feasible point's numbers at an
        end of their range are listed in ``at_range_end``, and where no lower-error point breaks a
        constraint, the ``binding_constraint`` is that range (``"range of KEY (upper end)"``).
    fixed : dict, optional
        The tune's fixed overrides (``--set``): in every point's ``overrides`` and in ``fixed``.
    extra : dict, optional
        More entries for the record.
    """
    keys = dict(keys or {})
    baselines = dict(baselines or {})
    completed = [r for r in rows if r.get("status") == "completed" and _number(r.get("max_cartesian_error_m"))]
    feasible = [r for r in completed if not violated(r, constraints)]
    best = min(feasible, key=_error, default=None) if best is None else best
    lowest = min(completed, key=_error, default=None)
    below = [r for r in completed if best is None or _error(r) < _error(best)]
    counts = {}
    for row in below:
        for name in violated(row, constraints):
            counts[name] = counts.get(name, 0) + 1
    binding = max(counts, key=lambda name: (counts[name], name in violated(lowest, constraints))) if counts else None
    ends = []
    for key, (low, high) in dict(ranges or {}).items():
        value = _number((best or {}).get(key))
        if value is not None and (value >= high * (1 - 1e-6) or value <= low * (1 + 1e-6)):
            ends.append({"key": key, "end": "upper" if value >= high * (1 - 1e-6) else "lower", "value": value})
    if binding is None and ends:
        binding = "; ".join(f"range of {end['key']} ({end['end']} end, {end['value']:g})" for end in ends)
    lowest_point = point(lowest, keys, baselines, fixed)
    if lowest_point is not None:
        lowest_point["violated"] = violated(lowest, constraints)
    record = {
        "format": FORMAT, "scenario": scenario, "controller": controller, "command": command,
        "constraints": {**constraints, WORKSPACE: "inside the declared workspace", DIVERGENCE: "the run completes"},
        "evaluated": len(rows), "feasible": len(feasible), "wall_time_s": float(wall_time_s), "machine": machine,
        "baselines_max_cartesian_error_m": baselines,
        "fixed": dict(fixed or {}),
        "shipped": point(shipped, keys, baselines, fixed),
        "best_feasible": point(best, keys, baselines, fixed),
        "lowest_error_any": lowest_point,
        "binding_constraint": binding,
        "lower_error_points": len(below),
        "lower_error_violations": counts,
        "at_range_end": ends,
    }
    record.update(extra or {})
    return record


def write_record(path, record: dict) -> Path:
    """Write ``record`` as JSON (sorted keys kept in the record's order, indented) and return the path."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    temporary = path.with_name(path.name + ".tmp")
    temporary.write_text(json.dumps(record, indent=2, default=_plain) + "\n", encoding="utf-8")
    os.replace(temporary, path)
    return path


def _error(row):
    return _number(row.get("max_cartesian_error_m"))


def _number(value):
    if value is None or isinstance(value, bool):
        return None
    try:
        value = float(value)
    except (TypeError, ValueError):
        return None
    return value if math.isfinite(value) else None


def _plain(value):
    if hasattr(value, "item"):
        value = value.item()
    if isinstance(value, float) and not math.isfinite(value):
        return None
    return value
