"""``tune``: the global stage, the gradient stage from its best feasible points, and the outputs."""

from __future__ import annotations

import json
import shlex
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from .._io import atomic_path, write_text_atomic
from ..config import apply_overrides, builtin_names, expand, locate, parse
from ..errors import ConfigError
from ..sweep.engine import _digest
from ..sweep.spec import _walk, expand_overrides, resolve_keys
from ._global import baseline, global_stage
from ._objective import ObjectiveFactory
from ._record import point, search_record, write_record
from ._space import Space, default_space

DEFAULT_BUDGET = 128
"""Default number of global samples (thesis-case3 on 2 cores: a few minutes with the local stage)."""
DEFAULT_STARTS = 2
DEFAULT_STEPS = 6
LOCAL = "local"
POINTS = "points"
SEARCH = "search.json"
ROUND_DIGITS = 4
"""Significant digits of the best point written to ``best.toml`` (re-evaluated after rounding)."""


@dataclass(frozen=True)
class Constraints:
    """The constraints a tuned point must meet (defaults of issue 10).

    Attributes
    ----------
    payload_tolerance : float
        ``|payload-change estimate - true change| <= payload_tolerance * true change`` (scenarios
        with a payload event).
    roughness_factor : float
        Torque roughness (RMS sample-to-sample change of tau) at most this many times the
        baseline's, on every coordinate.
    bound_limit : float
        At most this fraction of the samples with an estimate at a bound (every parameter).

    Always: the run completes (no divergence) and the plant stays inside its declared workspace.
    """

    payload_tolerance: float = 0.1
    roughness_factor: float = 3.0
    bound_limit: float = 0.05

    def __post_init__(self):
        for name in ("payload_tolerance", "roughness_factor", "bound_limit"):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, (int, float)) or not value > 0:
                raise ConfigError(f"tune.{name}: expected a positive number, got {value!r}")


@dataclass
class TuneResult:
    """What :func:`tune` found and wrote.

    ``best`` and ``default`` are rows (dicts) of the table; ``best_global`` the best feasible
    global sample; ``table`` every evaluated point (pandas); ``baselines`` the computed-torque
    runs' metrics; ``files`` what was written.
    """

    out: Path
    best: dict | None
    best_global: dict | None
    default: dict
    baselines: dict
    table: object
    runs: int
    seconds: float
    files: list = field(default_factory=list)


def _base_name(scenario) -> str:
    path, _ = locate(scenario)
    return str(scenario) if str(scenario) in builtin_names() and not Path(str(scenario)).is_file() \
        else str(path.resolve())


def current_values(space: Space, data: dict, scenario) -> np.ndarray:
    """The scenario's own value of every free number (a group: the sum of its members)."""
    targets = resolve_keys(space.keys, data, scenario)
    values = []
    for key in space.keys:
        target = targets[key]
        if target.members:
            values.append(float(sum(target.base[m] for m in target.members)))
            continue
        value = _walk(scenario.to_dict(), target.path)
        if isinstance(value, list) and value and all(v == value[0] for v in value):
            value = value[0]
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise ConfigError(f"tune: the free number {key!r} is {value!r} in the scenario, not one number; free "
                              f"one entry of it (e.g. {key}[0]) or give equal entries")
        values.append(float(value))
    return np.asarray(values)


def tune(scenario, controller: str, out, *, free=None, fixed: dict | None = None, budget: int = DEFAULT_BUDGET,
         starts: int = DEFAULT_STARTS, steps: int = DEFAULT_STEPS, constraints: Constraints | None = None,
         baseline_controller: str | None = None, seed: int = 0, chunk_size: int = 64, client=None,
         progress: Callable[[str, int, int], None] | None = None, restart: bool = False,
         figures: bool = True, backend: str | None = None, command: str | None = None,
         round_digits: int | None = ROUND_DIGITS) -> TuneResult:
    """Tune a controller's free numbers for the smallest max Cartesian error under the constraints.

    Parameters
    ----------
    scenario : str or path-like
        A built-in scenario name or a scenario file.
    controller : str
        The controller to tune (its name in the scenario).
    out : path-like
        Output directory: ``global/`` (the global stage's sweep), ``local/`` (one JSON per
        gradient start), ``points.parquet``/``points.csv``, ``best.toml``, ``tune.json``,
        ``search.json`` (the search record, :func:`robotadapt.tune._record.search_record`),
        ``pareto.png``, ``timeseries.png``. A run started again with the same arguments resumes.
    free : sequence of Free, optional
        The free numbers (:class:`~robotadapt.tune._space.Free`); default
        :func:`~robotadapt.tune._space.default_space` (every adaptation gain group and ``psi``).
    fixed : dict, optional
        Overrides of the scenario (as ``--set``; controllers and entries by name accepted).
    budget : int
        Global samples (>= 1).
    starts, steps : int
        Gradient starts (the best feasible global points) and L-BFGS-B iterations per start;
        ``steps = 0`` skips the local stage.
    constraints : Constraints, optional
    baseline_controller : str, optional
        The computed-torque controller whose error and roughness the ratios use (default the
        first of kind ``computed_torque``).
    seed : int
        Seed of the Sobol sequence.
    chunk_size : int
        Runs per vectorised chunk of the global stage.
    client : distributed.Client, optional
        Run the global stage's chunks on Dask.
    progress : callable, optional
        ``progress(stage, done, total)``.
    restart : bool
        Discard the results of a different earlier tune in ``out``.
    figures : bool
        Write the figures.
    backend : {None, "native", "jax"}
        Where the baseline, the global stage and the figures' runs go
        (:mod:`robotadapt.sim.backend`; ``None``: native where a C compiler is found). The
        local stage differentiates the JAX run whatever this is.
    command : str, optional
        The command line written in the search record (default: the ``robotadapt tune``
        command of these arguments).
    round_digits : int or None
        The best point is rounded to this many significant digits (default
        :data:`ROUND_DIGITS`), evaluated again (a row ``stage = "rounded"``) and, if still
        feasible, is the point reported and written to ``best.toml``; ``None`` keeps the exact
        numbers. Needs the local stage's evaluator (``steps > 0``).

    Returns
    -------
    TuneResult

    Raises
    ------
    ConfigError
        For an unknown controller or key, a bad range or option, or a scenario without a
        computed-torque baseline.
    """
    started = time.perf_counter()
    constraints = Constraints() if constraints is None else constraints
    for name, value, low in (("budget", budget, 1), ("starts", starts, 0), ("steps", steps, 0), ("seed", seed, 0)):
        if isinstance(value, bool) or not isinstance(value, int) or value < low:
            raise ConfigError(f"tune: {name}: expected an integer >= {low}, got {value!r}")
    out = Path(out)
    if out.exists() and not out.is_dir():
        raise ConfigError(f"{out}: the tune's output directory is a file; give a directory")
    out.mkdir(parents=True, exist_ok=True)
    base = _base_name(scenario)
    path, label = locate(scenario)
    raw = expand(path, label)
    fixed = dict(fixed or {})
    resolved_fixed = expand_overrides(fixed, resolve_keys(list(fixed), raw, parse(raw, label))) if fixed else {}
    data = apply_overrides(raw, resolved_fixed)
    config = parse(data, label)
    space = Space(controller, tuple(free)) if free else default_space(config, controller)
    baselines = baseline(config, backend=backend)
    if not baselines:
        raise ConfigError(f"tune: the scenario {label} has no computed_torque controller to compare with; add one")
    reference_name = baseline_controller or next(iter(baselines))
    if reference_name not in baselines:
        raise ConfigError(f"tune: baseline {reference_name!r} is not a computed_torque controller of {label}; "
                          f"they are {list(baselines)}")
    reference = baselines[reference_name]
    from ..study.build import build_plant, true_payload_change

    plant = build_plant(config)
    names = plant.coordinate_names
    factory = ObjectiveFactory(
        error_scale=float(reference["max_cartesian_error_m"]),
        baseline_roughness=tuple(float(reference[f"torque_roughness_{q}"]) for q in names),
        payload_change=true_payload_change(config),
        payload_tolerance=float(constraints.payload_tolerance), roughness_factor=float(constraints.roughness_factor),
        bound_limit=float(constraints.bound_limit))
    report = (lambda stage: (lambda done, total: progress(stage, done, total))) if progress else (lambda stage: None)
    sweep = global_stage(base, space, fixed, out, factory, budget=budget, seed=seed, chunk_size=chunk_size,
                         client=client, progress=report("global"), restart=restart, backend=backend)
    table = sweep.table.copy()
    table["stage"] = "global"
    keys = list(space.keys)
    completed = table[table["status"] == "completed"]
    feasible = completed[completed["feasible"] > 0].sort_values("max_cartesian_error_m")
    best_global = feasible.iloc[0].to_dict() if len(feasible) else None
    candidates = feasible if len(feasible) else completed.sort_values("violation")
    rows = [table]

    from ._local import Evaluator, refine

    default_values = current_values(space, data, config)
    evaluator = None
    digest = _digest({"global": sweep_digest(out), "space": [f.to_dict() | {"key": f.key} for f in space.free],
                      "steps": steps, "factory": repr(factory)})
    local_rows = []

    def evaluator_at(values):
        nonlocal evaluator
        if evaluator is None:
            evaluator = Evaluator(data, label, space, factory, values)
        return evaluator

    default_row = point_row(data, label, space, default_values, factory, "default", backend)
    starts_done = 0
    for start in range(min(starts, len(candidates)) if steps else 0):
        record = out / LOCAL / f"start-{start}.json"
        cached = _read_json(record)
        if cached is not None and cached.get("digest") == digest and not restart:
            local_rows += cached["rows"]
        else:
            row = candidates.iloc[start]
            u0 = space.unit(np.array([row[k] for k in keys], dtype=float))
            these = []
            for index, (u, metrics) in enumerate(refine(evaluator_at(space.values(u0)), u0, steps)):
                these.append(_local_row(space, space.values(u), metrics, controller, "local", start, index))
            write_text_atomic(record, json.dumps({"digest": digest, "rows": these}, default=float) + "\n")
            local_rows += these
        starts_done += 1
        if progress:
            progress("local", starts_done, min(starts, len(candidates)))
    import pandas as pd

    every = pd.concat([*rows, pd.DataFrame([default_row] + local_rows)], ignore_index=True, sort=False)
    good = every[(every["status"] == "completed") & (every["feasible"] > 0)].sort_values("max_cartesian_error_m")
    if len(good) and round_digits is not None:
        exact = np.array([good.iloc[0][k] for k in keys], dtype=float)
        rounded = np.array([float(f"{v:.{int(round_digits)}g}") for v in exact])
        every = pd.concat([every, pd.DataFrame([point_row(data, label, space, rounded, factory, "rounded", backend)])],
                          ignore_index=True, sort=False)
    every = _as_sweep_columns(every)
    with atomic_path(out / f"{POINTS}.parquet") as temporary:
        every.to_parquet(temporary, index=False)
    with atomic_path(out / f"{POINTS}.csv") as temporary:
        every.to_csv(temporary, index=False)
    good = every[(every["status"] == "completed") & (every["feasible"] > 0)]
    if (good["stage"] == "rounded").any():
        good = good[good["stage"] == "rounded"]     # the rounded best: what best.toml and a scenario can ship
    good = good.sort_values("max_cartesian_error_m")
    best = good.iloc[0].to_dict() if len(good) else None
    files = [out / f"{POINTS}.parquet", out / f"{POINTS}.csv"]
    runs = len(every) + len(baselines)
    result = TuneResult(out, best, best_global, default_row, baselines, every, runs, 0.0, files)
    if best is not None:
        overrides = {**resolved_fixed, **expand_overrides(space.overrides([best[k] for k in keys]),
                                                          resolve_keys(keys, data, config))}
        header = (f"robotadapt tune {scenario} --controller {controller}: best feasible point "
                  f"(stage {best['stage']}): max Cartesian error {best['max_cartesian_error_m']:.6g} m, "
                  f"x{best['error_ratio']:.4g} below {reference_name}; run it with "
                  f"`robotadapt run {out / 'best.toml'} --out DIR`")
        from ._outputs import write_best

        files.append(write_best(out / "best.toml", base, overrides, header))
    if figures:
        files += _figures(out, every, default_row, best, data, label, space, controller, reference_name,
                          factory.payload_change, f"{label}: {controller}", backend)
    result.seconds = time.perf_counter() - started
    summary = {"scenario": label, "controller": controller, "baseline": reference_name, "baselines": baselines,
               "free": {f.key: f.to_dict() for f in space.free}, "constraints": constraints.__dict__,
               "payload_change_kg": factory.payload_change, "budget": budget, "starts": starts, "steps": steps,
               "runs": runs, "seconds": result.seconds, "default": default_row, "best_global": best_global,
               "best": best}
    write_text_atomic(out / "tune.json", json.dumps(summary, indent=2, default=_plain) + "\n")
    files.append(out / "tune.json")
    if command is None:
        command = tune_command(scenario, controller, free, fixed, budget, starts, steps, seed, constraints,
                               baseline_controller, backend)
    written = {key: key for key in keys}
    record = search_record(
        scenario=config.name, controller=controller, command=command, constraints=dict(constraints.__dict__),
        rows=[{k: _plain_value(v) for k, v in row.items()} for row in every.to_dict("records")],
        shipped=default_row, wall_time_s=result.seconds, keys=written,
        baselines={name: float(m["max_cartesian_error_m"]) for name, m in baselines.items()},
        machine=machine_note(), best=None if best is None else {k: _plain_value(v) for k, v in best.items()},
        ranges={key: (f.low, f.high) for key, f in zip(keys, space.free)}, fixed=resolved_fixed,
        extra={"baseline": reference_name, "payload_change_kg": factory.payload_change,
               "free": {f.key: f.to_dict() for f in space.free},
               "best_global": point(best_global, written, {name: float(m["max_cartesian_error_m"])
                                                           for name, m in baselines.items()}, resolved_fixed),
               "shipped_is": "the scenario's settings when the tune ran (stage default)"})
    files.append(write_record(out / SEARCH, record))
    return result


def tune_command(scenario, controller, free, fixed, budget, starts, steps, seed, constraints, baseline_controller,
                 backend=None):
    """The ``robotadapt tune`` command line of these arguments (what the search record quotes).

    Examples
    --------
    >>> tune_command("thesis-case3", "adaptive", None, {}, 64, 2, 6, 0, Constraints(), None)
    'robotadapt tune thesis-case3 --controller adaptive --budget 64 --starts 2 --steps 6 --seed 0 --out DIR'
    """
    parts = ["robotadapt", "tune", str(scenario), "--controller", controller, "--budget", str(budget), "--starts",
             str(starts), "--steps", str(steps), "--seed", str(seed)]
    for f in free or ():
        parts += ["--free", f"{f.key}={f.low:g}:{f.high:g}:{f.scale}"]
    for key, value in (fixed or {}).items():
        parts += ["--set", f"{key}={json.dumps(value)}"]
    default = Constraints()
    for name in ("payload_tolerance", "roughness_factor", "bound_limit"):
        if getattr(constraints, name) != getattr(default, name):
            parts += [f"--{name.replace('_', '-')}", f"{getattr(constraints, name):g}"]
    if baseline_controller:
        parts += ["--baseline", baseline_controller]
    if backend:
        parts += ["--backend", backend]
    return " ".join(shlex.quote(p) for p in parts) + " --out DIR"


def machine_note() -> str:
    """Where a tune ran: processor count, platform and Python (a note in the search record)."""
    import os
    import platform

    return f"{os.cpu_count()} CPUs, {platform.machine()} {platform.system()}, Python {platform.python_version()}"


def _as_sweep_columns(table):
    """The table with the sweep's column types: numbers, or strings (the sweep writes flags such as
    ``workspace_left`` as ``"True"``/``"False"``; the gradient stage's rows carry them as 0/1, the
    default and rounded rows as booleans)."""
    table = table.copy()
    for name in table.columns:
        if table[name].dtype != object:
            continue
        values = table[name].tolist()
        strings = {v for v in values if isinstance(v, str)}
        if not strings:
            continue
        flags = strings <= {"True", "False"}
        table[name] = [None if v is None or (isinstance(v, float) and np.isnan(v)) else
                       str(bool(v)) if flags and not isinstance(v, str) else str(v) for v in values]
    return table


def _plain_value(value):
    if isinstance(value, (np.floating, np.integer)):
        return value.item()
    return value


def _plain(value):
    if isinstance(value, (np.floating, np.integer)):
        return value.item()
    return str(value)


def sweep_digest(out: Path) -> str | None:
    found = _read_json(out / "global" / "manifest.json")
    return None if found is None else found.get("digest")


def _read_json(path: Path):
    try:
        return json.loads(path.read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return None


def point_row(data, label, space, values, factory, stage: str, backend=None) -> dict:
    """The table row of one point of ``space`` run as the global stage runs its points (the sweep's pieces,
    :func:`robotadapt.sim.batch.simulate_batch` with the objective): the default and the rounded best."""
    from ..sim.batch import simulate_batch
    from ..sweep.engine import _pieces

    config = parse(data, label)
    scenario = parse(apply_overrides(data, expand_overrides(space.overrides(values),
                                                            resolve_keys(list(space.keys), data, config))), label)
    spec = next(c for c in scenario.controllers if c.name == space.controller)
    run, reference, sensor, substeps, summary = _pieces(scenario, spec, factory)
    metrics = simulate_batch([run], reference, sensor=sensor, substeps=substeps, summary=summary, backend=backend)
    flat = {name: np.asarray(value)[0].item() for name, value in metrics.items()}
    return _local_row(space, values, flat, space.controller, stage, -1, 0)


def _local_row(space, values, metrics: dict, controller: str, stage: str, start: int, index: int) -> dict:
    status = int(metrics.get("status", 0))
    row = {"stage": stage, "start": start, "evaluation": index, "controller": controller,
           "status": "completed" if status == 0 else "failed", "reason": None}
    row.update(space.overrides(values))
    row.update({name: value for name, value in metrics.items() if name != "status"})
    return row


def _figures(out, table, default, best, data, label, space, controller, baseline_name, payload, title, backend=None):
    from ..sim.batch import simulate_batch
    from ..sweep.engine import _pieces
    from ._outputs import pareto_figure, timeseries_figure

    files = [pareto_figure(out / "pareto.png", table, default, best, title)]
    config = parse(data, label)
    targets = resolve_keys(list(space.keys), data, config)
    series = {}
    choices = [(baseline_name, None), (f"{controller} (default)", default)]
    if best is not None:
        choices.append((f"{controller} (tuned)", best))
    from ..dynamics.kinematics import end_effector_position
    from ..study.metrics import payload_weights

    for name, row in choices:
        if row is None:
            scenario = config
            spec = next(c for c in scenario.controllers if c.name == baseline_name)
        else:
            overrides = expand_overrides(space.overrides([row[k] for k in space.keys]), targets)
            scenario = parse(apply_overrides(data, overrides), label)
            spec = next(c for c in scenario.controllers if c.name == controller)
        run, reference, sensor, substeps, _ = _pieces(scenario, spec)
        result = simulate_batch([run], reference, sensor=sensor, substeps=substeps, backend=backend)
        q, qd_ = np.asarray(result.q)[0], np.asarray(result.q_desired)
        error = np.linalg.norm(np.asarray(end_effector_position(run.plant, q))
                               - np.asarray(end_effector_position(run.plant, qd_)), axis=-1)
        estimate = None
        if spec.adaptation is not None and scenario.events:
            weights = payload_weights(scenario, spec)
            estimates = np.asarray(result.estimates)[0]
            estimate = sum(w * estimates[:, result.parameter_names.index(p)] for p, w in weights.items())
        series[name] = (np.asarray(result.t), error, estimate)
    files.append(timeseries_figure(out / "timeseries.png", series, payload, title))
    return files
