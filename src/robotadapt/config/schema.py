"""The typed scenario schema: frozen records whose fields are declared once, read from parsed TOML.

A scenario file (see ``docs/scenarios.md``) has the tables ``[scenario]``, ``[plant]``,
``[reference]``, ``[simulation]``, ``[noise]``, ``[[events]]``, ``[[controllers]]``,
``[outputs]``, ``[analysis]``; a scenario of a study kind (``kind = "model-comparison"`` or
another :data:`robotadapt.registry.STUDY_KINDS` entry) has its kind's table instead of the
controllers (``[comparison]`` for the model comparison); a suite file has only ``[suite]``.
:func:`parse_scenario` turns the parsed data into a :class:`Scenario`;
every record has ``to_dict()``, whose output parses back to an equal record (that is what
``robotadapt show`` prints and what the runner stores).

Each field's type, unit, bounds, default and doc are written once, in its record
(:func:`~robotadapt.config._fields.declared`); reading, defaults, ``to_dict``, the JSON
Schema (:func:`json_schema`) and the field reference of ``docs/scenarios.md``
(:func:`field_reference`) derive from it. Plants, controller models, parameter sets,
controller kinds and reference kinds are looked up in :mod:`robotadapt.registry`; a model's
own keys are declared by its registry target.

Validation reads and checks what the user wrote and does no physics: gains designed from a
specification, the augmented model's nominal gravity parameter, the default ``psi`` and its
SPR check and the reachability of the workspace are resolved when the scenario is built
(:func:`robotadapt.study.build.resolve`). A spec keeps what was written (e.g. the gain
specification, ``kp = None``).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field, fields, replace
from types import MappingProxyType

from .. import registry
from ..errors import ConfigError, ModelError
from ._fields import declaration, declared, default_of, field_table, fields_to_dict, read_field, read_fields, \
    record_schema
from ._laws import OPTIONS as LAW_OPTIONS, is_sliding, read_options
from ._reader import _MISSING, Reader
from ._robots import ROBOT_KEYS, RobotSpec, checked_chain, is_robot_table, link_names, read_robot
from ..reference._transducer_kind import FilterSpec, TransducerSpec, check_reference_kind, read_transducer

GRAVITY_MODES = ("as-derived", "balanced")
"""Plant gravity: ``as-derived`` (the arm's own gravity) or ``balanced`` (counterweighted, ``G = 0``)."""
CONTROLLER_GRAVITY_MODES = ("as-plant",) + GRAVITY_MODES
EVENT_KINDS = ("payload",)
SIMULATION_KIND = "simulation"
"""``scenario.kind`` of a scenario that runs its ``[[controllers]]`` on one plant (the others are study kinds)."""
TIMESERIES_FORMATS = ("csv", "netcdf")
INTEGRATORS = ("rk4",)
ACCELERATION_SENSORS = ("ideal", "filtered")
REGRESSOR_SIGNALS = ("measured", "desired")
GAIN_SPEC_KEYS = ("damping_ratio", "settling_time", "natural_frequency", "natural_frequency_hz")
"""Keys of a gain specification (:func:`robotadapt.control.design_pd_gains`), designed when built."""
ROBOT_PLANT_MODEL = "chain"
"""``PlantSpec.model`` of a plant described by a robot table (``builtin``, ``urdf`` or ``dh``)."""
ROBOT_CONTROLLER_MODELS = ("plant", "robot")
"""``ControllerSpec.model`` on a robot plant: ``"plant"`` (the plant's own description) or ``"robot"`` (a table)."""
SEED_MAX = 2**63 - 1
"""Largest ``noise.seed``: the noise generator's key is made from a signed 64-bit integer."""
CASE_NUMBERS = (1, 2, 3)
"""Values of ``scenario.thesis_case``: the case of the thesis a scenario reproduces (selects its claims)."""

_REGISTRY_NAMES = {
    "CONTROLLER_KINDS": lambda: registry.CONTROLLER_KINDS.names(),
    "ADAPTIVE_KINDS": lambda: registry.CONTROLLER_KINDS.names(adaptive=True),
    "PLANT_MODELS": lambda: registry.PLANT_MODELS.names(),
    "CONTROLLER_MODELS": lambda: registry.CONTROLLER_MODELS.names(),
    "REFERENCE_KINDS": lambda: registry.REFERENCE_KINDS.names(),
    "SCENARIO_KINDS": lambda: (SIMULATION_KIND, *registry.STUDY_KINDS.names()),
    "PARAMETER_SETS": lambda: MappingProxyType({name: registry.PARAMETER_SETS.load(name)
                                                for name in registry.PARAMETER_SETS.names()}),
}
"""Names derived from the registries (module attributes on first use; ``PARAMETER_SETS`` loads its tables)."""


def __getattr__(name):
    if name in _REGISTRY_NAMES:
        return _REGISTRY_NAMES[name]()
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def _adaptive(kind: str) -> bool:
    return bool(registry.CONTROLLER_KINDS.entry(kind).meta.get("adaptive"))


def controller_parameter_names(model: str) -> tuple[str, ...]:
    """Parameter names of a registered controller model, in the order of its parameter vector.

    Examples
    --------
    >>> all(controller_parameter_names(model) for model in registry.CONTROLLER_MODELS)
    True
    """
    return tuple(registry.CONTROLLER_MODELS.load(model).parameter_names)


def _prefixed(error: Exception, reader: Reader, key: str | None) -> ConfigError:
    where = reader.key_path(key) if key else (reader.path or "the file")
    return ConfigError(f"{reader.source}: {where}: {error}")


def _floats(values) -> list:
    return [float(v) for v in values]


def _delegate(record, name: str):
    """A kind- or model-specific field of ``record`` (kept in its ``options`` record) as an attribute."""
    options = record.__dict__.get("options")
    if options is not None and name in {f.name for f in fields(options)}:
        return getattr(options, name)
    raise AttributeError(f"{type(record).__name__!r} has no attribute {name!r}")


# ------------------------------------------------------------------------------------------
# resource limits

# The limits themselves (environment variables, defaults, per-run estimate) are the simulator's
# (robotadapt.limits); a scenario adds up its runs and its reference.
RK4_STAGES = 4
"""Dynamics evaluations per RK4 step."""


def _limits():
    from .. import limits

    return limits


def _sample_count(simulation) -> int:
    return int(round(simulation.duration / simulation.dt)) + 1


def scenario_memory_bytes(scenario) -> int:
    """Estimated memory (bytes) of a scenario's recorded data: its reference and every run's time series.

    The runner keeps every run of a scenario for the report, so the runs add up: ``samples x
    (reference floats t, q, qd, qdd + the sum of every run's recorded floats) x 8 bytes``
    (:func:`robotadapt.limits.estimate_run_memory`), plus what a study kind's ``memory_bytes``
    estimates (the model comparison: ``points`` evaluations of ``M``, ``V``, ``G`` of both
    models). It is a lower bound of the peak: the integrator's working memory and the files'
    text come on top.
    """
    limits = _limits()
    n = scenario.plant.n_dof
    samples = _sample_count(scenario.simulation)
    total = samples * (1 + 3 * n) * limits.BYTES_PER_FLOAT
    total += sum(limits.estimate_run_memory(samples, n, len(c.parameter_names)) for c in scenario.controllers)
    if scenario.kind != SIMULATION_KIND:
        estimate = getattr(registry.STUDY_KINDS.load(scenario.kind), "memory_bytes", None)
        total += estimate(scenario) if estimate is not None else 0
    return total


def _check_memory(scenario, source: str) -> None:
    limits = _limits()
    needed, limit = scenario_memory_bytes(scenario), limits.max_memory_gb(error=ConfigError) * 1e9
    if needed <= limit:
        return
    samples = _sample_count(scenario.simulation)
    runs = max(len(scenario.controllers), 1)
    raise ConfigError(
        f"{source}: simulation.duration: this scenario would record about {needed / 1e9:.3g} GB of time series ({samples} samples "
        f"of {runs} run(s), float64) before anything is written, more than the limit of {limit / 1e9:g} GB; "
        f"shorten simulation.duration or lengthen simulation.dt (or lower the study's number of points), or raise the limit "
        f"with the environment variable {limits.MEMORY_ENV}={math.ceil(needed / 1e9)}")


# ------------------------------------------------------------------------------------------
# records: the plant


def _parameters_dict(parameter_set, parameters) -> dict:
    data = {} if parameter_set is None else {"parameter_set": parameter_set}
    if parameters:
        data["parameters"] = {key: float(value) for key, value in parameters.items()}
    return data


_PARAMETERS_DOC = "overrides of the set's parameters by name (SI), or without a set a complete set"


@dataclass(frozen=True)
class PlantSpec:
    """The plant: a registered plant model with its parameters, or a robot description.

    Attributes
    ----------
    model : str
        A :data:`robotadapt.registry.PLANT_MODELS` name, or ``"chain"`` for a robot plant.
    parameter_set : str or None
        Named set the parameters start from (:data:`robotadapt.registry.PARAMETER_SETS`).
    parameters : mapping
        The model's parameters (SI), resolved from the set and the overrides.
    gravity : {"as-derived", "balanced"}
        ``balanced`` simulates the counterweighted arm: gravity is switched off (``G = 0``).
    options : record or None
        The model's own keys (its registry target's ``options``, e.g. lengths and ``g``),
        readable as attributes of the spec (``plant.R``).
    robot : RobotSpec or None
        A robot plant's description.
    """

    model: str = declared(kind="string", doc= "the plant model (a registered name), or a robot "
                                                           "description by builtin, urdf or dh", choices=lambda: registry.PLANT_MODELS.names(),
                          absent=lambda: registry.PLANT_MODELS.names(default=True)[0])
    parameter_set: str | None = declared(None, "string", "named parameter set the parameters start from",
                                         choices=lambda: registry.PARAMETER_SETS.names(),
                                         default_text="the model's default set")
    parameters: Mapping = declared(MappingProxyType({}), "table", _PARAMETERS_DOC, unit="SI",
                                   schema={"type": "object", "additionalProperties": {"type": "number"}})
    gravity: str = declared("as-derived", "string", "the arm's own gravity, or balanced (counterweighted, G = 0)",
                            choices=GRAVITY_MODES)
    options: object = None
    robot: RobotSpec | None = None

    def __getattr__(self, name):
        return _delegate(self, name)

    @property
    def g(self) -> float:
        """Gravitational acceleration of the as-derived plant (m/s^2): the model's ``g``, or ``|g|`` of a chain."""
        if self.robot is not None:
            from ._robots import gravity_magnitude

            return gravity_magnitude(self.chain())
        return self.options.g

    @property
    def effective_g(self) -> float:
        """The gravity the plant is simulated with: ``g``, or 0 when ``balanced`` (m/s^2)."""
        return 0.0 if self.gravity == "balanced" else self.g

    def chain(self):
        """A robot plant's :class:`~robotadapt.Chain` (gravity off when ``balanced``); ``None`` for a registered model."""
        from ._robots import build_chain

        return None if self.robot is None else build_chain(self.robot, self.gravity == "balanced")

    @property
    def coordinate_names(self) -> tuple[str, ...]:
        """The registered model's coordinates, or the chain's ``q1 .. qn``."""
        if self.robot is None:
            return tuple(registry.PLANT_MODELS.entry(self.model).meta["coordinates"])
        return self.chain().coordinate_names

    @property
    def n_dof(self) -> int:
        """Number of coordinates."""
        return len(self.coordinate_names)

    @property
    def link_names(self) -> tuple[str, ...]:
        """A robot plant's link names (base outwards; empty for a registered model)."""
        return () if self.robot is None else link_names(self.chain())

    def to_dict(self) -> dict:
        if self.robot is not None:
            return {**self.robot.to_dict(), "gravity": self.gravity}
        return {"model": self.model, **_parameters_dict(self.parameter_set, self.parameters),
                **fields_to_dict(self.options), "gravity": self.gravity}


def _robot_plant(reader: Reader) -> PlantSpec:
    robot = read_robot(reader)
    gravity = read_field(reader, "gravity", declaration(PlantSpec, "gravity"), default_of(PlantSpec, "gravity"))
    reader.finish()
    checked_chain(robot, reader, gravity == "balanced")
    return PlantSpec(model=ROBOT_PLANT_MODEL, gravity=gravity, robot=robot)


def _plant(reader: Reader) -> PlantSpec:
    if is_robot_table(reader):
        return _robot_plant(reader)
    model_field = declaration(PlantSpec, "model")
    model = read_field(reader, "model", model_field, default_of(PlantSpec, "model"))
    handler = registry.PLANT_MODELS.load(model)
    parameter_set, parameters = handler.read_parameters(reader, handler.default_parameter_set)
    options = handler.options(**read_fields(handler.options, reader))
    gravity = read_field(reader, "gravity", declaration(PlantSpec, "gravity"), default_of(PlantSpec, "gravity"))
    reader.finish()
    return PlantSpec(model=model, parameter_set=parameter_set, parameters=parameters, gravity=gravity,
                     options=options)


# ------------------------------------------------------------------------------------------
# records: the reference


@dataclass(frozen=True)
class Push:
    """One operator push: start (s), duration (s), peak force per component (N)."""

    start: float = declared(kind="number", doc="start of the push", unit="s", nonnegative=True)
    duration: float = declared(kind="number", doc="length of the push", unit="s", positive=True)
    force: tuple = declared(kind="numbers", doc="peak force per component", unit="N", length="f", scalar_ok=False)

    def to_dict(self) -> dict:
        return fields_to_dict(self)


def _rows(rows):
    return None if rows is None else [_floats(row) for row in rows]


@dataclass(frozen=True)
class ReferenceSpec:
    """The desired trajectory.

    ``kind`` names a :data:`robotadapt.registry.REFERENCE_KINDS` entry. ``"sinusoids"``:
    ``amplitude, frequency (Hz), phase (rad), offset`` per coordinate
    (:func:`robotadapt.reference.sinusoids`), one row of ``n`` per harmonic.
    ``"waypoints"``: piecewise quintic through the keys ``q`` (one row of ``n`` per waypoint,
    rad or m) at ``times`` (s, from 0), optional ``qd``, ``qdd`` (default rest)
    (:func:`robotadapt.reference.waypoints`), held in the fields ``waypoint_times``,
    ``waypoint_q``, ``waypoint_qd``, ``waypoint_qdd``; the last waypoint is held to the end of
    the run, and a run shorter than the waypoints ends early. A kind with its own fields
    (its registry target's ``fields``, e.g. the operator-force admittance's ``pushes``,
    ``k_f``, ``x_range``) keeps them in ``options``, readable as attributes (``reference.k_f``).
    """

    kind: str = declared(kind="string", doc="the trajectory kind (a registered name)",
                         choices=lambda: registry.REFERENCE_KINDS.names())
    amplitude: tuple = declared((), "custom", "sinusoids: amplitude per coordinate, one row per harmonic",
                                unit="rad, m", type_text="rows of n numbers", default_text="required for sinusoids",
                                schema={"type": "array"})
    frequency: tuple = declared((), "custom", "sinusoids: frequency per coordinate, one row per harmonic", unit="Hz",
                                type_text="rows of n numbers >= 0", default_text="required for sinusoids", schema={"type": "array"})
    phase: tuple = declared((), "custom", "sinusoids: phase per coordinate, one row per harmonic (or one row for "
                                          "all)", unit="rad", default_text="0 each", type_text="rows of n numbers", schema={"type": "array"})
    offset: tuple = declared((), "numbers", "sinusoids: offset per coordinate", unit="rad, m", length="n",
                             scalar_ok=False, default_text="required for sinusoids")
    waypoint_times: tuple = declared((), "numbers", "waypoints: strictly increasing times from 0", unit="s",
                                     key="times", nonnegative=True, scalar_ok=False,
                                     default_text="required for waypoints")
    waypoint_q: tuple = declared((), "custom", "waypoints: positions, one row per waypoint", unit="rad, m", key="q",
                                 default_text="required for waypoints", type_text="rows of n numbers", schema={"type": "array"}, write=_rows)
    waypoint_qd: tuple | None = declared(None, "custom", "waypoints: velocities, one row per waypoint",
                                         unit="rad/s, m/s", key="qd", default_text="rest", type_text="rows of n numbers",
                                         schema={"type": "array"}, write=_rows)
    waypoint_qdd: tuple | None = declared(None, "custom", "waypoints: accelerations, one row per waypoint",
                                          unit="rad/s^2, m/s^2", key="qdd", default_text="rest",
                                          type_text="rows of n numbers",
                                          schema={"type": "array"}, write=_rows)
    options: object = None

    def __getattr__(self, name):
        return _delegate(self, name)

    @property
    def x_range(self):
        """The workspace ``[x_min, x_max]`` the kind declares (its options' ``x_range``), else ``None``."""
        return getattr(self.options, "x_range", None)

    def to_dict(self) -> dict:
        if self.kind == "sinusoids":
            keys = ("kind", "amplitude", "frequency", "phase", "offset")
        elif self.kind == "waypoints":
            keys = ("kind", "waypoint_times", "waypoint_q", "waypoint_qd", "waypoint_qdd")
        else:
            keys = ("kind",)
        data = fields_to_dict(self, only=keys)
        for key in ("amplitude", "frequency", "phase"):
            if key in data:
                data[key] = [_floats(row) for row in getattr(self, key)]
        if self.options is not None:
            data.update(fields_to_dict(self.options, skip=("pushes",)))
            if "pushes" in {f.name for f in fields(self.options)}:
                data["pushes"] = [p.to_dict() for p in self.options.pushes]
        return data


def _row_words(names) -> str:
    """``"a row [theta1, x] of 2 numbers"``."""
    return f"a row [{', '.join(names)}] of {len(names)} numbers"


def _harmonics(reader: Reader, key: str, default, names, *, nonnegative=False, what="harmonic"):
    """``(K, n)`` numbers: one row per harmonic (or waypoint); a flat row is one."""
    value = reader.raw(key, default)
    expected = f"{_row_words(names)} or an array of such rows (one per {what})"
    rows = value if isinstance(value, list) and value and isinstance(value[0], list) else [value]
    result = []
    for index, row in enumerate(rows):
        if not isinstance(row, list) or len(row) != len(names):
            raise reader.error(key, expected, value)
        result.append(tuple(reader.check_number(f"{key}[{index}]", item, nonnegative=nonnegative) for item in row))
    return tuple(result)


def _waypoints(reader: Reader, names) -> dict:
    times = read_field(reader, "waypoint_times", declaration(ReferenceSpec, "waypoint_times"))
    if len(times) < 2 or times[0] != 0.0 or any(b <= a for a, b in zip(times, times[1:])):
        raise reader.error("times", "at least 2 strictly increasing waypoint times from 0 s", list(times))
    rows = {}
    for key in ("q", "qd", "qdd"):
        rows[key] = None if key != "q" and not reader.has(key) else _harmonics(reader, key, _MISSING, names,
                                                                                 what="waypoint")
        if rows[key] is not None and len(rows[key]) != len(times):
            raise reader.error(key, f"{len(times)} rows, one per waypoint time", [list(r) for r in rows[key]])
    return dict(waypoint_times=tuple(times), waypoint_q=rows["q"], waypoint_qd=rows["qd"], waypoint_qdd=rows["qdd"])


def _sinusoids(reader: Reader, names) -> dict:
    amplitude = _harmonics(reader, "amplitude", _MISSING, names)
    frequency = _harmonics(reader, "frequency", _MISSING, names, nonnegative=True)
    phase = _harmonics(reader, "phase", [0.0] * len(names), names)
    if len(frequency) != len(amplitude):
        raise reader.error("frequency", f"{len(amplitude)} row(s), one per harmonic of amplitude",
                           [list(f) for f in frequency])
    if len(phase) not in (1, len(amplitude)):
        raise reader.error("phase", f"1 or {len(amplitude)} row(s)", [list(p) for p in phase])
    if len(phase) != len(amplitude):
        phase = phase * len(amplitude)
    offset = read_field(reader, "offset", declaration(ReferenceSpec, "offset"), context={"n": len(names)})
    return dict(amplitude=amplitude, frequency=frequency, phase=phase, offset=tuple(offset))


def _pushes(reader: Reader, handler) -> tuple:
    patterns = handler.push_patterns()
    raw = reader.raw("pushes", next(iter(patterns)))
    if isinstance(raw, str) and raw in patterns:
        return patterns[raw]
    if isinstance(raw, str):
        named = " or ".join(f'"{name}"' for name in patterns)
        raise reader.error("pushes", f"{named} or an array of tables [[reference.pushes]]", raw)
    pushes = []
    for push in reader.tables("pushes"):
        pushes.append(Push(**read_fields(Push, push, {"f": handler.force_components})))
        push.finish()
    if not pushes:
        raise reader.error("pushes", "at least one push", raw)
    return tuple(pushes)


def _kind_options(reader: Reader, handler, names):
    """The fields of a registered reference kind with its own record (operator force, task space)."""
    record = handler.fields
    values = read_fields(record, reader, {"n": len(names)})
    if hasattr(handler, "read_custom"):
        values.update(handler.read_custom(reader, values))
    if not hasattr(handler, "push_patterns"):
        return record(**values)
    values["pushes"] = _pushes(reader, handler)
    x_range, start = values.get("x_range"), values.get("start")
    if x_range is not None and not 0 < x_range[0] < x_range[1]:
        raise reader.error("x_range", "[x_min, x_max] with 0 < x_min < x_max (m)", list(x_range))
    if x_range is not None and start is not None and not x_range[0] <= start[1] <= x_range[1]:
        raise reader.error("start", f"a start x inside x_range = {list(x_range)} m", list(start))
    return record(**values)


def _reference(reader: Reader, plant: PlantSpec) -> ReferenceSpec:
    kind = read_field(reader, "kind", declaration(ReferenceSpec, "kind"))
    device = registry.REFERENCE_KINDS.entry(kind).meta.get("device")
    names = plant.coordinate_names
    if device is not None and (plant.robot is not None
                               or registry.PLANT_MODELS.entry(plant.model).meta.get("device") != device):
        generic = registry.REFERENCE_KINDS.names(device=None)
        raise reader.error("kind", f"a reference for this plant, one of {list(generic)} ({kind!r} is "
                                   f"{registry.REFERENCE_KINDS.entry(kind).summary})", kind)
    if kind == "waypoints":
        spec = ReferenceSpec(kind=kind, **_waypoints(reader, names))
    elif kind == "sinusoids":
        spec = ReferenceSpec(kind=kind, **_sinusoids(reader, names))
    else:
        spec = ReferenceSpec(kind=kind, options=_kind_options(reader, registry.REFERENCE_KINDS.load(kind), names))
    reader.finish()
    return spec


# ------------------------------------------------------------------------------------------
# records: simulation, noise, events


@dataclass(frozen=True)
class SimulationSpec:
    """Run length, controller sample period and integration.

    ``duration`` is a whole number of ``dt``; ``stop_on_workspace_exit`` ends a run (status
    "left the workspace") at its first sample outside the reference's workspace, which is
    otherwise only recorded in the metrics.
    """

    duration: float = declared(10.0, "number", "length of the run (a whole number of dt)", unit="s", positive=True)
    dt: float = declared(1e-3, "number", "controller sample period", unit="s", positive=True)
    integrator: str = declared("rk4", "string", "integrator (classical Runge-Kutta)", choices=INTEGRATORS)
    substeps: int = declared(4, "integer", "integrator steps per sample", minimum=1)
    acceleration: str = declared("ideal", "string", "the sensor stage's acceleration signal",
                                 choices=ACCELERATION_SENSORS)
    acceleration_time_constant: float = declared(0.01, "number", "time constant of the filtered acceleration",
                                                 unit="s", positive=True)
    torque_limit: tuple | None = declared(None, "numbers", "actuator saturation per coordinate", unit="N m, N",
                                          length="n", positive=True)
    divergence_bound: float = declared(1e6, "number", "a run stops when |q| or |qd| exceeds it", positive=True)
    stop_on_workspace_exit: bool = declared(False, "boolean", "end a run at its first sample outside the "
                                                              "reference's workspace")

    def to_dict(self) -> dict:
        return fields_to_dict(self)


def _simulation(reader: Reader | None, n: int) -> SimulationSpec:
    if reader is None:
        return SimulationSpec()
    spec = SimulationSpec(**read_fields(SimulationSpec, reader, {"n": n}))
    steps = spec.duration / spec.dt
    if not math.isfinite(steps) or abs(steps - round(steps)) > 1e-9 * max(1.0, steps) or round(steps) < 1:
        raise reader.error("duration", f"a whole number (>= 1) of sample periods dt = {spec.dt} s", spec.duration)
    limits = _limits()
    limit = limits.max_substeps(error=ConfigError)
    if spec.substeps > limit:
        evaluations = RK4_STAGES * spec.substeps * (round(steps) + 1)
        raise ConfigError(
            f"{reader.source}: {reader.key_path('substeps')}: expected an integer in [1, {limit}] (RK4 steps per "
            f"sample), got {spec.substeps}: it would cost {evaluations:.3g} evaluations of the dynamics per run, "
            f"{spec.substeps / 4:g} times the default 4 sub-steps; lower simulation.dt (the controller's sample "
            f"period) for a finer integration, or raise the limit with the environment variable "
            f"{limits.SUBSTEPS_ENV}")
    reader.finish()
    return spec


@dataclass(frozen=True)
class NoiseSpec:
    """Measurement noise: standard deviations of ``q`` and ``qd``, encoder quantum of ``q``, and the seed."""

    q_std: tuple = declared(None, "numbers", "standard deviation of the measured q", unit="rad, m", length="n",
                            nonnegative=True, fill=0.0)
    qd_std: tuple = declared(None, "numbers", "standard deviation of the measured qd", unit="rad/s, m/s",
                             length="n", nonnegative=True, fill=0.0)
    q_quantum: tuple = declared(None, "numbers", "encoder resolution of q", unit="rad, m", length="n",
                                nonnegative=True, fill=0.0)
    seed: int = declared(0, "integer", "seed of the noise generator", minimum=0, maximum=SEED_MAX,
                         hint=" (the seed of the noise generator is a signed 64-bit integer)")

    def to_dict(self) -> dict:
        return fields_to_dict(self)


def _noise(reader: Reader | None, n: int) -> NoiseSpec | None:
    if reader is None:
        return None
    spec = NoiseSpec(**read_fields(NoiseSpec, reader, {"n": n}))
    reader.finish()
    return spec


def _inertia_rows(inertia):
    return [_floats(row) for row in inertia]


@dataclass(frozen=True)
class EventSpec:
    """A plant parameter event: ``kind = "payload"``, the payload mass (kg) from ``time`` (s) on.

    On a registered plant model the payload is its last link's mass (e.g. a hand's).
    On a robot plant it is a body attached to link ``link`` (default ``None``: the last link,
    the tip) from ``time`` on, replacing the previous event's payload: ``mass`` at ``com``
    (in the link frame; default the frame origin) with ``inertia`` (3x3 about its COM;
    default a point mass).
    """

    kind: str = declared(kind="string", doc="the event", choices=EVENT_KINDS, absent="payload")
    time: float = declared(kind="number", doc="when the payload changes (inside the run, after the previous event)",
                           unit="s", positive=True)
    mass: float = declared(kind="number", doc="the payload mass from then on", unit="kg", nonnegative=True)
    com: tuple | None = declared(None, "numbers", "robot plants: the payload's centre of mass in the link frame",
                                 unit="m", length=3, scalar_ok=False)
    inertia: tuple | None = declared(None, "custom", "robot plants: the payload's inertia about its COM (3 principal "
                                                     "moments, 6 values or a 3x3 matrix)", unit="kg m^2",
                                     default_text="a point mass", write=_inertia_rows,
                                     type_text="3, 6 or 3x3 numbers",
                                     schema={"type": "array"})
    link: str | None = declared(None, "string", "robot plants: the link it attaches to", default_text="the tip")

    def to_dict(self) -> dict:
        return fields_to_dict(self)


def _payload_body(reader: Reader, plant) -> dict:
    """A robot plant's payload keys ``com``, ``inertia``, ``link``; none of them on a registered model."""
    from ._robots import _inertia_matrix

    if plant is None or plant.robot is None:
        for key in ("com", "inertia", "link"):
            if reader.has(key):
                raise reader.error(key, f"no {key} for a plant model without links (its payload is its last "
                                        f"link's mass); a payload body needs a robot plant (builtin, urdf or dh)")
        return {}
    values = read_fields(EventSpec, reader, only=("com", "link"))
    inertia = reader.raw("inertia", None)
    if values["link"] is not None and values["link"] not in plant.link_names:
        raise reader.error("link", f"a link of the plant, one of {list(plant.link_names)}", values["link"])
    values["inertia"] = None if inertia is None else _inertia_matrix(reader, "inertia", inertia)
    return values


def _events(readers: list[Reader], duration: float, plant: PlantSpec | None = None) -> tuple[EventSpec, ...]:
    events = []
    for reader in readers:
        values = read_fields(EventSpec, reader, only=("kind", "time", "mass"))
        event = EventSpec(**values, **_payload_body(reader, plant))
        if not event.time < duration:
            raise reader.error("time", f"a time inside the run, 0 < time < {duration} s (simulation.duration)",
                               event.time)
        if events and not event.time > events[-1].time:
            raise reader.error("time", f"a time after the previous event's {events[-1].time} s", event.time)
        reader.finish()
        events.append(event)
    return tuple(events)


# ------------------------------------------------------------------------------------------
# records: gains, adaptation, controllers

_DESIGN_DOC = "gain specification (two of damping_ratio, natural_frequency[_hz], settling_time), designed when built"


@dataclass(frozen=True)
class GainSpec:
    """Feedback gains per coordinate: ``kp`` (1/s^2) and ``kv`` (1/s) or their specification, or Slotine-Li's
    ``lambda_`` and ``kd``.

    A specification (``damping_ratio``, ``settling_time``, ...; :attr:`design`) is kept as
    written; :func:`robotadapt.study.build.resolve` designs ``kp``, ``kv`` from it
    (:func:`robotadapt.control.design_pd_gains`). ``kp``/``kv`` given as well must agree.
    """

    kp: tuple | None = declared(None, "numbers", "position gain per coordinate", unit="1/s^2", length="n")
    kv: tuple | None = declared(None, "numbers", "velocity gain per coordinate", unit="1/s", length="n")
    lambda_: tuple | None = declared(None, "numbers", "slotine_li: sliding-surface gain per coordinate", unit="1/s",
                                     key="lambda", length="n", positive=True)
    kd: tuple | None = declared(None, "numbers", "slotine_li: damping gain per coordinate", unit="N s/m, N m s/rad",
                                length="n", positive=True)
    damping_ratio: float | tuple | None = declared(None, "numbers", "design: damping ratio zeta", length="n",
                                                   positive=True, collapse=True)
    settling_time: float | tuple | None = declared(None, "numbers", "design: settling time", unit="s", length="n",
                                                   positive=True, collapse=True)
    natural_frequency: float | tuple | None = declared(None, "numbers", "design: natural frequency", unit="rad/s",
                                                       length="n", positive=True, collapse=True)
    natural_frequency_hz: float | tuple | None = declared(None, "numbers", "design: natural frequency", unit="Hz",
                                                          length="n", positive=True, collapse=True)
    tolerance: float | None = declared(None, "number", "design: settling band (fraction)", positive=True,
                                       default_text="0.02")
    rule: str | None = declared(None, "string", 'design: settling rule ("envelope", "exact" or "simple")',
                                default_text='"envelope"')

    @property
    def design(self) -> Mapping:
        """The specification as written (``{"damping_ratio": 0.707, "settling_time": 1.0}``), empty for values."""
        keys = GAIN_SPEC_KEYS + ("tolerance", "rule")
        return MappingProxyType({key: getattr(self, key) for key in keys if getattr(self, key) is not None})

    def to_dict(self) -> dict:
        return fields_to_dict(self)


def _gains(reader: Reader, kind: str, n: int) -> GainSpec:
    context = {"n": n}
    if is_sliding(kind):
        spec = GainSpec(lambda_=read_field(reader, "lambda_", declaration(GainSpec, "lambda_"), context=context),
                        kd=read_field(reader, "kd", declaration(GainSpec, "kd"), context=context))
        reader.finish()
        return spec
    spec = GainSpec(**read_fields(GainSpec, reader, context, skip=("lambda_", "kd")))
    reader.finish()
    kp, kv = spec.kp, spec.kv
    if (kp is None) != (kv is None):
        raise reader.error("kp" if kp is None else "kv", "kp and kv given together (or a specification instead)")
    for name, values in (("kp", kp), ("kv", kv)):
        if values is not None and not all(v > 0 for v in values):
            raise ConfigError(
                f"{reader.source}: {reader.key_path(name)}: unstable gain pair kp = {list(kp)}, kv = {list(kv)}: "
                "the error equation e'' + kv e' + kp e = 0 (eq 3.7) is asymptotically stable only for kp > 0 and "
                "kv > 0; give positive gains, or a specification such as damping_ratio = 0.707, settling_time = 1.0")
    design = spec.design
    if not any(key in design for key in GAIN_SPEC_KEYS):
        if design:
            raise reader.error("tolerance" if "tolerance" in design else "rule",
                               "tolerance and rule only together with a specification (damping_ratio, "
                               "settling_time, ...)")
        if kp is None:
            raise reader.error(None, "gains by specification (two of damping_ratio, natural_frequency[_hz], "
                                     "settling_time) or by value (kp and kv)")
    return spec


@dataclass(frozen=True)
class AdaptationSpec:
    """The adaptation law of an adaptive controller (one entry per controller-model parameter).

    ``psi`` is kept as written (``None``: ``kv / 2``, filled in and SPR-checked when built);
    a ``gamma`` entry of 0 freezes that parameter at its initial estimate. ``adapt`` (robot
    models only) names the links (each standing for its 10 standard inertial parameters) and
    parameters (``m_<link>``...) adapted; the others stay at their nominal values.
    """

    gamma: tuple = declared(kind="numbers", doc="diagonal adaptation gains Gamma (0: that parameter frozen)",
                            length="k", nonnegative=True, by_name=True)
    psi: tuple | None = declared(None, "numbers", "filter corners of E1 = Ed + Psi E (eq 3.10; not slotine_li)",
                                 unit="1/s", length="n", default_text="kv / 2")
    lower: tuple = declared(None, "numbers", "lower parameter bounds (projection)", length="k", finite=False,
                            by_name=True, fill=-math.inf)
    upper: tuple = declared(None, "numbers", "upper parameter bounds (projection)", length="k", finite=False,
                            by_name=True, fill=math.inf)
    sigma: float = declared(0.0, "number", "sigma-modification leakage", unit="1/s", nonnegative=True)
    dead_zone: float = declared(0.0, "number", "no adaptation while |E1| is below it", nonnegative=True)
    e_modification: float = declared(0.0, "number", "e-modification nu: leakage nu |E1| (Narendra & Annaswamy 1987)",
                                     nonnegative=True)
    sigma_radius: float = declared(0.0, "number", "switching sigma: no sigma leakage within this distance of the "
                                                  "nominal estimate, full beyond twice it (0: fixed sigma)",
                                   nonnegative=True)
    regressor_signals: str = declared("measured", "string", "motion the regressor is evaluated on",
                                      choices=REGRESSOR_SIGNALS)
    initial_estimate: tuple | None = declared(None, "numbers", "p_hat(0)", length="k", by_name=True,
                                              scalar_ok=False, default_text="the model's nominal parameters")
    adapt: tuple | None = declared(None, "strings", "robot models: the links and parameters adapted",
                                   default_text="every link's 10")

    def to_dict(self) -> dict:
        return fields_to_dict(self)


def _adaptation(reader: Reader, names: tuple[str, ...], kind: str, n: int, robot: bool,
                adapt: tuple[str, ...] | None = None) -> AdaptationSpec:
    context = {"n": n, "k": len(names), "names": names}
    gamma = read_field(reader, "gamma", replace(declaration(AdaptationSpec, "gamma"), scalar_ok=robot),
                       context=context)
    if is_sliding(kind):
        if reader.has("psi"):
            raise reader.error("psi", f"no psi for {kind} (its sliding surface uses gains.lambda)")
        reader.raw("psi", None)
        psi = None
    else:
        psi = read_field(reader, "psi", declaration(AdaptationSpec, "psi"), None, context)
    values = read_fields(AdaptationSpec, reader, context, skip=("gamma", "psi", "adapt"))
    for name, low, high in zip(names, values["lower"], values["upper"]):
        if not low < high:
            raise reader.error("upper", f"upper > lower for every parameter ({name}: lower = {low})",
                               list(values["upper"]))
    initial = values["initial_estimate"]
    if initial is not None:
        for name, value, low, high in zip(names, initial, values["lower"], values["upper"]):
            if not low <= value <= high:
                raise reader.error("initial_estimate", f"{name} inside its bounds [{low}, {high}]", list(initial))
    spec = AdaptationSpec(gamma=gamma, psi=psi, adapt=adapt or None, **values)
    reader.finish()
    return spec


@dataclass(frozen=True, kw_only=True)
class ControllerSpec:
    """One controller to run on the scenario's plant and reference.

    Attributes
    ----------
    name : str
        Run name (unique), e.g. ``"adaptive"``.
    kind : str
        A :data:`robotadapt.registry.CONTROLLER_KINDS` name.
    model : str
        A :data:`robotadapt.registry.CONTROLLER_MODELS` name on a registered plant; on a robot
        plant ``"plant"`` (the plant's own description: an exact model) or ``"robot"`` (its
        own description, ``robot``).
    parameter_set, parameters
        The controller model's nominal parameters (empty for a robot model).
    gravity : {"as-derived", "balanced"}
        What the controller's designer assumes about the arm's gravity (``"as-plant"`` in a
        file resolves to the plant's).
    gravity_nominal : float or None
        A gravity-augmented model's nominal gravity parameter as written (kg m); ``None``:
        derived from the parameters when built (0 when ``balanced``).
    gains : GainSpec
    adaptation : AdaptationSpec or None
        Required for adaptive kinds, absent for computed torque.
    robot : RobotSpec or None
        A robot model's description (the plant's for ``model = "plant"``).
    """

    name: str = declared(kind="name", doc="a non-empty run name")
    kind: str = declared(kind="string", doc="the control law (a registered name)",
                         choices=lambda: registry.CONTROLLER_KINDS.names())
    model: str = declared(kind="string", doc='the controller\'s model: a registered name, or on a robot plant '
                                             '"plant" or a robot description table',
                          absent=lambda: registry.CONTROLLER_MODELS.names(default=True)[0],
                          choices=lambda: registry.CONTROLLER_MODELS.names(), schema={})
    parameter_set: str | None = declared(None, "string", "named parameter set of the model's nominal parameters",
                                         choices=lambda: registry.PARAMETER_SETS.names(),
                                         default_text="the model's default set")
    parameters: Mapping = declared(MappingProxyType({}), "table", _PARAMETERS_DOC, unit="SI",
                                   schema={"type": "object", "additionalProperties": {"type": "number"}})
    gravity: str = declared("as-plant", "string", "the gravity the controller's designer assumes",
                            choices=CONTROLLER_GRAVITY_MODES)
    gravity_nominal: float | None = declared(None, "number", "gravity-augmented models: the nominal gravity "
                                                             "parameter", unit="kg m",
                                             default_text="from the parameters (0 when balanced)")
    gains: GainSpec = declared(kind="table", doc="[controllers.gains]", schema={})
    adaptation: AdaptationSpec | None = declared(None, "table", "[controllers.adaptation] (adaptive kinds)",
                                                 schema={})
    options: object | None = declared(None, "table", "[controllers.options] (composite, concurrent_learning: "
                                                     "robotadapt.config._laws)", schema={})
    robot: RobotSpec | None = None

    def chain(self):
        """A robot model's :class:`~robotadapt.Chain` (gravity off when ``balanced``); ``None`` otherwise."""
        from ._robots import build_chain

        return None if self.robot is None else build_chain(self.robot, self.gravity == "balanced")

    @property
    def model_label(self) -> str:
        """The model's name for ``metrics.json``: the registered model, or e.g. ``"plant (builtin:ur5)"``."""
        if self.robot is None:
            return self.model
        return f"plant ({self.robot.label})" if self.model == "plant" else self.robot.label

    @property
    def parameter_names(self) -> tuple[str, ...]:
        if self.robot is None:
            return controller_parameter_names(self.model)
        return robot_parameter_names(self.chain(), None if self.adaptation is None else self.adaptation.adapt)

    def to_dict(self) -> dict:
        data = {"name": self.name, "kind": self.kind}
        if self.robot is not None:
            data["model"] = "plant" if self.model == "plant" else self.robot.to_dict()
        else:
            data.update(model=self.model, **_parameters_dict(self.parameter_set, self.parameters))
        data["gravity"] = self.gravity
        if self.gravity_nominal is not None:
            data["gravity_nominal"] = self.gravity_nominal
        data["gains"] = self.gains.to_dict()
        if self.adaptation is not None:
            data["adaptation"] = self.adaptation.to_dict()
        if self.options is not None:
            data["options"] = self.options.to_dict()
        return data


def robot_parameter_names(chain, adapt: tuple[str, ...] | None = None) -> tuple[str, ...]:
    """The adapted parameters of a robot model, in the chain's order.

    Every link's 10 standard inertial parameters (``m_<link>``, ``mx_<link>``, ...,
    ``Izz_<link>``) without ``adapt``; else those ``adapt`` names: a link name stands for its
    10 parameters, a parameter name for itself.

    Raises
    ------
    ModelError
        For a name that is neither (the message lists the links).

    Examples
    --------
    >>> import robotadapt as ra
    >>> robot_parameter_names(ra.robots.robot("planar_2r"), ("tool", "m_link2"))[:3]
    ('m_link2', 'm_tool', 'mx_tool')
    """
    names = chain.parameter_names
    if adapt is None:
        return names
    links = link_names(chain)
    per_link = len(names) // len(chain.links)
    chosen = set()
    for entry in adapt:
        if entry in links:
            index = links.index(entry)
            chosen.update(names[index * per_link:(index + 1) * per_link])
        elif entry in names:
            chosen.add(entry)
        else:
            raise ModelError(f"{entry!r} is neither a link of the controller's model ({list(links)}) nor one of "
                             f"its parameters (e.g. m_{links[-1]}, Izz_{links[-1]})")
    return tuple(name for name in names if name in chosen)


def _controller_head(reader: Reader) -> tuple[str, str]:
    values = read_fields(ControllerSpec, reader, only=("name", "kind"))
    return values["name"], values["kind"]


def _adaptation_table(reader: Reader, kind: str):
    adaptation_reader = reader.table("adaptation")
    if _adaptive(kind) and adaptation_reader is None:
        raise reader.error("adaptation", f"an [adaptation] table (gamma, ...) for the adaptive kind {kind!r}")
    if not _adaptive(kind) and adaptation_reader is not None:
        raise reader.error("adaptation", f"no [adaptation] table for the non-adaptive kind {kind!r}",
                           adaptation_reader.data)
    return adaptation_reader


def _controller_gravity(reader: Reader, plant: PlantSpec) -> str:
    gravity = read_field(reader, "gravity", declaration(ControllerSpec, "gravity"),
                         default_of(ControllerSpec, "gravity"))
    return plant.gravity if gravity == "as-plant" else gravity


def _robot_controller(reader: Reader, plant: PlantSpec, name: str, kind: str) -> ControllerSpec:
    """A controller of a robot plant: ``model = "plant"`` or a robot table (``builtin``, ``urdf``, ``dh``)."""
    raw = reader.raw("model", "plant")
    if raw == "plant":
        model, robot = "plant", plant.robot
    elif isinstance(raw, Mapping):
        model_reader = reader.table("model")
        if not is_robot_table(model_reader):
            raise reader.error("model", "a robot description table with one of builtin, urdf, dh", raw)
        robot = read_robot(model_reader)
        model_reader.finish()
        model = "robot"
    else:
        raise reader.error("model", 'for a robot plant, "plant" (its own description) or a table describing the '
                                    'controller\'s arm (builtin = ..., urdf = ... or dh = [...])', raw)
    gravity = _controller_gravity(reader, plant)
    where = model_reader if model == "robot" else reader
    chain = checked_chain(robot, where, gravity == "balanced")
    if chain.n_dof != plant.n_dof or chain.coordinate_kinds != plant.chain().coordinate_kinds:
        raise reader.error("model", f"a model of the plant's {plant.n_dof} coordinates with joint kinds "
                                    f"{list(plant.chain().coordinate_kinds)}, got {chain.n_dof} with "
                                    f"{list(chain.coordinate_kinds)}", robot.label)
    gains = _gains(reader.table("gains", required=True), kind, plant.n_dof)
    adaptation_reader = _adaptation_table(reader, kind)
    adaptation = None
    if adaptation_reader is not None:
        adapt = adaptation_reader.raw("adapt", None)
        if adapt is not None:
            if not isinstance(adapt, list) or not adapt or not all(isinstance(x, str) for x in adapt) \
                    or len(set(adapt)) != len(adapt):
                raise adaptation_reader.error("adapt", "an array of distinct link or parameter names of the "
                                                       "controller's model", adapt)
            adapt = tuple(adapt)
        try:
            names = robot_parameter_names(chain, adapt)
        except ModelError as error:
            raise _prefixed(error, adaptation_reader, "adapt") from None
        adaptation = _adaptation(adaptation_reader, names, kind, plant.n_dof, True, adapt)
    options = read_options(reader, kind, plant.n_dof)
    reader.finish()
    return ControllerSpec(name=name, kind=kind, model=model, parameter_set=None, parameters=MappingProxyType({}),
                          gravity=gravity, gravity_nominal=None, gains=gains, adaptation=adaptation, options=options,
                          robot=robot)


def _controller(reader: Reader, plant: PlantSpec) -> ControllerSpec:
    name, kind = _controller_head(reader)
    if plant.robot is not None:
        return _robot_controller(reader, plant, name, kind)
    device = registry.PLANT_MODELS.entry(plant.model).meta.get("device")
    models = registry.CONTROLLER_MODELS.names(device=device)
    if isinstance(reader.data.get("model"), Mapping) or reader.data.get("model") == "plant":
        raise reader.error("model", f"one of {list(models)} for this plant (a robot model needs a robot "
                                    f"plant: builtin, urdf or dh in [plant])", reader.data.get("model"))
    model = reader.string("model", models, default=default_of(ControllerSpec, "model"))
    handler = registry.CONTROLLER_MODELS.load(model)
    parameter_set, parameters = handler.read_parameters(reader, handler.default_parameter_set)
    gravity = _controller_gravity(reader, plant)
    gravity_nominal = read_field(reader, "gravity_nominal", declaration(ControllerSpec, "gravity_nominal"), None)
    handler.check_gravity_nominal(reader, gravity_nominal)
    gains = _gains(reader.table("gains", required=True), kind, plant.n_dof)
    adaptation_reader = _adaptation_table(reader, kind)
    adaptation = None if adaptation_reader is None else _adaptation(
        adaptation_reader, tuple(handler.parameter_names), kind, plant.n_dof, False)
    options = read_options(reader, kind, plant.n_dof)
    reader.finish()
    return ControllerSpec(name=name, kind=kind, model=model, parameter_set=parameter_set, parameters=parameters,
                          gravity=gravity, gravity_nominal=gravity_nominal, gains=gains, adaptation=adaptation,
                          options=options)


# ------------------------------------------------------------------------------------------
# records: outputs, analysis, comparison, scenario, suite


@dataclass(frozen=True)
class OutputSpec:
    """What the runner writes besides ``metrics.json`` and the resolved scenario."""

    timeseries: tuple = declared(TIMESERIES_FORMATS, "strings", "formats of the per-run time series (distinct)",
                                 choices=TIMESERIES_FORMATS)
    report: bool = declared(True, "boolean", "write the figures and report.html / report.md")

    def to_dict(self) -> dict:
        return fields_to_dict(self)


def _outputs(reader: Reader | None) -> OutputSpec:
    if reader is None:
        return OutputSpec()
    formats = reader.raw("timeseries", list(default_of(OutputSpec, "timeseries")))
    if not isinstance(formats, list) or not all(isinstance(f, str) and f in TIMESERIES_FORMATS for f in formats) \
            or len(set(formats)) != len(formats):
        raise reader.error("timeseries", f"an array of distinct formats from {list(TIMESERIES_FORMATS)}", formats)
    spec = OutputSpec(timeseries=tuple(formats), **read_fields(OutputSpec, reader, only=("report",)))
    reader.finish()
    return spec


@dataclass(frozen=True)
class AnalysisSpec:
    """Extra analyses of a scenario."""

    best_fit: bool = declared(False, "boolean", "least-squares best fit of each adaptive controller's model to the "
                                                "plant along the run (thesis case 1)")
    payload_window: float = declared(0.5, "number", "seconds averaged on each side of a payload event for the "
                                                    "payload-change estimate", unit="s", positive=True)

    def to_dict(self) -> dict:
        return fields_to_dict(self)


def _analysis(reader: Reader | None) -> AnalysisSpec:
    if reader is None:
        return AnalysisSpec()
    spec = AnalysisSpec(**read_fields(AnalysisSpec, reader))
    reader.finish()
    return spec


@dataclass(frozen=True)
class ComparisonSpec:
    """The model compared with the plant in a ``model-comparison`` scenario (thesis Figure 2.4)."""

    model: str = declared(kind="string", doc="the model compared with the plant",
                          choices=lambda: registry.CONTROLLER_MODELS.names(comparable=True),
                          absent=lambda: registry.CONTROLLER_MODELS.names(comparable=True)[0])
    parameter_set: str | None = declared(None, "string", "named parameter set of the compared model",
                                         choices=lambda: registry.PARAMETER_SETS.names(),
                                         default_text="the plant's default set")
    parameters: Mapping = declared(MappingProxyType({}), "table", _PARAMETERS_DOC, unit="SI",
                                   schema={"type": "object", "additionalProperties": {"type": "number"}})
    points: int = declared(600, "integer", "evaluation points along the workspace", minimum=2)

    def to_dict(self) -> dict:
        return {"model": self.model, **_parameters_dict(self.parameter_set, self.parameters), "points": self.points}


@dataclass(frozen=True)
class ModelComparisonKind:
    """The ``model-comparison`` study kind (its :data:`robotadapt.registry.STUDY_KINDS` entry's target)."""

    table: str = "comparison"
    fields: type = ComparisonSpec
    tables: frozenset = frozenset()
    runner: str = "robotadapt.study.run:model_comparison"
    custom: tuple = ("model", "parameter_set", "parameters")

    def read_custom(self, reader: Reader, values: dict, plant: PlantSpec) -> dict:
        """``model`` and its parameters (the compared model's own parameter keys, like a controller's)."""
        if plant.robot is not None:
            raise reader.error("model", "a registered plant model in [plant] (the model comparison compares a "
                                        "registered plant model with a simpler model; use kind = \"simulation\" "
                                        "for a robot plant)", plant.model)
        model = read_field(reader, "model", declaration(ComparisonSpec, "model"), default_of(ComparisonSpec, "model"))
        plant_model = registry.PLANT_MODELS.load(plant.model)
        parameter_set, parameters = registry.CONTROLLER_MODELS.load(model).read_parameters(
            reader, plant_model.default_parameter_set)
        return {"model": model, "parameter_set": parameter_set, "parameters": parameters}

    def memory_bytes(self, scenario) -> int:
        n = scenario.plant.n_dof
        return 2 * scenario.study.points * (n * n + 2 * n + 1) * _limits().BYTES_PER_FLOAT


MODEL_COMPARISON = ModelComparisonKind()


def study_kind(kind: str):
    """The :data:`robotadapt.registry.STUDY_KINDS` target of ``kind`` (a :class:`ConfigError` names the known ones)."""
    return registry.STUDY_KINDS.load(kind)


def _study(reader: Reader, kind, plant: PlantSpec):
    """The options record of a study kind, read from its table (declared fields, then its custom ones)."""
    values = read_fields(kind.fields, reader, skip=getattr(kind, "custom", ()))
    if hasattr(kind, "read_custom"):
        values.update(kind.read_custom(reader, values, plant))
    reader.finish()
    return kind.fields(**values)


def _study_dict(record) -> dict:
    return record.to_dict() if hasattr(record, "to_dict") else fields_to_dict(record)


@dataclass(frozen=True)
class Scenario:
    """A validated scenario: one plant, one reference, several controllers compared on them.

    ``noise`` is ``None`` without a ``[noise]`` table; ``study`` is the options record of a
    study kind (``kind`` other than ``"simulation"``, :data:`robotadapt.registry.STUDY_KINDS`)
    and ``None`` otherwise; ``source`` is the file or built-in name it was read from.
    """

    name: str = declared(kind="name", doc="a name")
    description: str = declared(kind="string", doc="what the scenario is", absent="")
    kind: str = declared(kind="string", doc="what is run: \"simulation\" (the controllers on the plant) or a study "
                                             "kind (its own table)",
                         choices=lambda: (SIMULATION_KIND, *registry.STUDY_KINDS.names()), absent=SIMULATION_KIND)
    thesis_case: int | None = declared(kind="custom", doc="the thesis case it reproduces (selects the claims "
                                                          "checked)", absent=None, type_text="1, 2 or 3",
                                       schema={"enum": list(CASE_NUMBERS)})
    plant: PlantSpec = declared(kind="table", doc="[plant]", schema={})
    reference: ReferenceSpec = declared(kind="table", doc="[reference]", schema={})
    simulation: SimulationSpec = declared(kind="table", doc="[simulation]", schema={})
    noise: NoiseSpec | None = declared(kind="table", doc="[noise]", schema={})
    events: tuple = declared(kind="table", doc="[[events]]", schema={})
    controllers: tuple = declared(kind="table", doc="[[controllers]]", schema={})
    outputs: OutputSpec = declared(kind="table", doc="[outputs]", schema={})
    analysis: AnalysisSpec = declared(kind="table", doc="[analysis]", schema={})
    study: object | None = declared(kind="table", doc="the study kind's table", schema={})
    transducer: TransducerSpec | None = declared(None, "table", "[transducer] (operator-force references)", schema={})
    source: str = field(default="", compare=False)

    def to_dict(self) -> dict:
        """The scenario as plain data (TOML/JSON-ready); :func:`parse_scenario` reads it back."""
        head = fields_to_dict(self, only=("name", "description", "kind", "thesis_case"))
        data = {"scenario": head, "plant": self.plant.to_dict(), "reference": self.reference.to_dict(),
                "simulation": self.simulation.to_dict()}
        if self.noise is not None:
            data["noise"] = self.noise.to_dict()
        if self.transducer is not None:
            data["transducer"] = self.transducer.to_dict()
        if self.events:
            data["events"] = [event.to_dict() for event in self.events]
        if self.controllers:
            data["controllers"] = [controller.to_dict() for controller in self.controllers]
        if self.study is not None:
            data[study_kind(self.kind).table] = _study_dict(self.study)
        data["outputs"] = self.outputs.to_dict()
        data["analysis"] = self.analysis.to_dict()
        return data


@dataclass(frozen=True)
class Suite:
    """Several scenarios run together (e.g. ``thesis``), reported in one report."""

    name: str = declared(kind="string", doc="the suite's name")
    description: str = declared(kind="string", doc="what the suite is", absent="")
    scenarios: tuple = declared(kind="custom", doc="the member scenarios: built-in names or file paths (relative "
                                                   "to the suite file)", type_text="array of strings", schema={"type": "array", "minItems": 1,
                                                                                  "items": {"type": "string"}})
    source: str = field(default="", compare=False)

    def to_dict(self) -> dict:
        return {"suite": {"name": self.name, "description": self.description},
                "scenarios": [scenario.to_dict() for scenario in self.scenarios]}


def parse_scenario(data: Mapping, source: str) -> Scenario:
    """Validate parsed TOML data of one scenario into a :class:`Scenario` (what is written; no physics).

    Raises
    ------
    ConfigError
        Naming ``source``, the key path and what is expected.
    """
    root = Reader(data, "", source)
    head = root.table("scenario", required=True)
    values = read_fields(Scenario, head, only=("name", "description", "kind"))
    thesis_case = head.raw("thesis_case", None)
    if thesis_case is not None and (isinstance(thesis_case, bool) or thesis_case not in CASE_NUMBERS):
        raise head.error("thesis_case", "1, 2 or 3", thesis_case)
    head.raw("base", None)  # consumed by the loader
    head.finish()
    kind = values["kind"]
    plant = _plant(root.table("plant", required=True))
    reference = _reference(root.table("reference", required=True), plant)
    simulation = _simulation(root.table("simulation"), plant.n_dof)
    noise = _noise(root.table("noise"), plant.n_dof)
    transducer_reader = root.table("transducer")
    if transducer_reader is not None:
        check_reference_kind(transducer_reader, reference.kind)
    transducer = read_transducer(transducer_reader)
    events = _events(root.tables("events"), simulation.duration, plant)
    controller_readers = root.tables("controllers")
    outputs = _outputs(root.table("outputs"))
    analysis = _analysis(root.table("analysis"))
    if kind == SIMULATION_KIND:
        if not controller_readers:
            raise root.error("controllers", "at least one [[controllers]] table for a simulation scenario")
        for name in registry.STUDY_KINDS.names():
            table = study_kind(name).table
            if root.table(table) is not None:
                raise root.error(table, f'no [{table}] table unless scenario.kind = "{name}"')
        study = None
    else:
        handler = study_kind(kind)
        present = {"controllers": bool(controller_readers), "events": bool(events), "noise": noise is not None}
        for key in sorted(key for key, there in present.items() if there and key not in handler.tables):
            raise root.error(key, f'no {key} in a "{kind}" scenario (it accepts '
                                  f'{", ".join(sorted(handler.tables)) or "none of controllers, events, noise"})')
        study_reader = root.table(handler.table)
        if study_reader is None:
            raise root.error(handler.table, f'a [{handler.table}] table for kind = "{kind}" '
                                            f'(keys: docs/scenarios.md, field reference)')
        study = _study(study_reader, handler, plant)
    controllers = tuple(_controller(reader, plant) for reader in controller_readers)
    names = [controller.name for controller in controllers]
    duplicates = sorted({n for n in names if names.count(n) > 1})
    if duplicates:
        raise root.error("controllers", f"unique run names, but {duplicates} appear more than once", names)
    if analysis.best_fit and plant.robot is not None:
        raise root.error("analysis.best_fit", "false for a robot plant (the best fit is of a registered plant "
                                              "model's lumped parameters)", True)
    if analysis.best_fit and not any(c.adaptation is not None for c in controllers):
        raise root.error("analysis.best_fit", "an adaptive controller to compare with the best fit (or best_fit = false)")
    root.finish()
    scenario = Scenario(**values, thesis_case=thesis_case, plant=plant, reference=reference, simulation=simulation,
                        noise=noise, transducer=transducer, events=events, controllers=controllers, outputs=outputs,
                        analysis=analysis, study=study, source=source)
    _check_memory(scenario, source)
    return scenario


# ------------------------------------------------------------------------------------------
# JSON Schema and field reference, from the declarations



def _kind_records():
    """``(name, record)`` of every registered plant model's and reference kind's own fields."""
    plants = [(name, registry.PLANT_MODELS.load(name).options) for name in registry.PLANT_MODELS.names()]
    references = [(name, getattr(registry.REFERENCE_KINDS.load(name), "fields", None))
                  for name in registry.REFERENCE_KINDS.names()]
    return plants, [(name, record) for name, record in references if record is not None]


def _merged(records) -> dict:
    properties = {}
    for _, record in records:
        properties.update(record_schema(record)["properties"])
    return properties


def json_schema() -> dict:
    """The JSON Schema (draft 2020-12) of scenario and suite files, derived from the field declarations.

    Every table lists its keys (no others); a plant's keys are the union of the registered
    plant models' own keys and the robot description keys, a reference's those of every
    registered kind. Editors with a TOML language server (e.g. Taplo, Even Better TOML)
    complete and check scenario files with it (``robotadapt schema --out scenario.schema.json``).

    Examples
    --------
    >>> schema = json_schema()
    >>> schema["properties"]["simulation"]["properties"]["dt"]["exclusiveMinimum"]
    0
    """
    plants, references = _kind_records()
    robot = {key: {"description": "robot description key (docs/scenarios.md, robots)"} for key in ROBOT_KEYS}
    plant = record_schema(PlantSpec, {**_merged(plants), **robot}, required_keys=())
    plant["properties"].pop("options", None)
    push = record_schema(Push)
    push["properties"]["force"] = {"description": "peak force per component (N)", "type": "array",
                                   "items": {"type": "number"}}
    reference = record_schema(ReferenceSpec, _merged(references))
    named = [name for kind in registry.REFERENCE_KINDS.names()
             for name in getattr(registry.REFERENCE_KINDS.load(kind), "push_patterns", dict)()]
    if "pushes" in reference["properties"]:
        reference["properties"]["pushes"] = {"description": reference["properties"]["pushes"]["description"],
                                             "anyOf": [{"enum": named}, {"type": "array", "items": push}]}
    controller = record_schema(ControllerSpec, {
        "model": {"description": declaration(ControllerSpec, "model").doc,
                  "anyOf": [{"enum": [*registry.CONTROLLER_MODELS.names(), "plant"]},
                            {"type": "object", "properties": robot, "additionalProperties": False}]},
        "gains": record_schema(GainSpec),
        "adaptation": record_schema(AdaptationSpec),
        "options": {"description": declaration(ControllerSpec, "options").doc, "type": "object",
                    "properties": _merged(LAW_OPTIONS.items()), "additionalProperties": False}},
        required_keys=("name", "kind", "gains"))
    head = record_schema(Scenario, {"base": {"description": "a built-in scenario or a file this one starts from",
                                             "type": "string"}}, required_keys=())
    head["properties"] = {key: value for key, value in head["properties"].items()
                          if key in ("name", "description", "kind", "thesis_case", "base")}
    tables = {
        "scenario": head, "plant": plant, "reference": reference,
        "simulation": record_schema(SimulationSpec), "noise": record_schema(NoiseSpec),
        "transducer": record_schema(TransducerSpec, {"filter": record_schema(FilterSpec)}),
        "events": {"type": "array", "items": record_schema(EventSpec)},
        "controllers": {"type": "array", "items": controller},
        "outputs": record_schema(OutputSpec), "analysis": record_schema(AnalysisSpec),
        **{study_kind(kind).table: record_schema(study_kind(kind).fields) for kind in registry.STUDY_KINDS.names()},
        "overrides": {"description": '"key.path" = value, applied after base inheritance', "type": "object"},
        "suite": {"type": "object", "properties": record_schema(Suite)["properties"], "additionalProperties": False,
                  "required": ["name", "scenarios"]},
    }
    return {"$schema": "https://json-schema.org/draft/2020-12/schema", "title": "robotadapt scenario file",
            "type": "object", "properties": tables, "additionalProperties": False}


def field_reference() -> str:
    """The field reference of ``docs/scenarios.md`` (markdown tables), generated from the declarations."""
    plants, references = _kind_records()
    parts = [field_table(Scenario, "[scenario]", only=("name", "description", "kind", "thesis_case"))]
    parts.append(field_table(PlantSpec, "[plant]"))
    records = {}
    for name, record in plants:  # models sharing their keys share a table
        records.setdefault(record, []).append(name)
    parts += [field_table(record, "[plant] of model = " + " or ".join(f'"{n}"' for n in names))
              for record, names in records.items()]
    parts.append(field_table(ReferenceSpec, "[reference]"))
    parts += [field_table(record, f'[reference] of kind = "{name}"') for name, record in references]
    parts.append(field_table(Push, "[[reference.pushes]]"))
    for record, title in ((SimulationSpec, "[simulation]"), (NoiseSpec, "[noise]"), (EventSpec, "[[events]]"),
                          (ControllerSpec, "[[controllers]]"), (GainSpec, "[controllers.gains]"),
                          (AdaptationSpec, "[controllers.adaptation]"), (OutputSpec, "[outputs]"),
                          (AnalysisSpec, "[analysis]"), (TransducerSpec, "[transducer]"),
                          (FilterSpec, "[transducer.filter]")):
        parts.append(field_table(record, title))
    parts += [field_table(record, f'[controllers.options] of kind = "{kind}"') for kind, record in LAW_OPTIONS.items()]
    parts += [field_table(study_kind(kind).fields, f'[{study_kind(kind).table}] of kind = "{kind}"')
              for kind in registry.STUDY_KINDS.names()]
    parts.append(field_table(Suite, "[suite]"))
    return "\n".join(parts)
