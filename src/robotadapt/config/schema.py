"""The typed scenario schema: plain frozen records, validated from parsed TOML before anything runs.

A scenario file (see ``docs/scenarios.md``) has the tables ``[scenario]``, ``[plant]``,
``[reference]``, ``[simulation]``, ``[noise]``, ``[[events]]``, ``[[controllers]]``,
``[outputs]``, ``[analysis]`` (and ``[comparison]`` for a model comparison); a suite file
has only ``[suite]``. :func:`parse` turns the parsed data into a :class:`Scenario` or
:class:`Suite`; every record has ``to_dict()``, whose output parses back to an equal record
(that is what ``robotadapt show`` prints and what the runner stores as ``resolved.json``).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from types import MappingProxyType

import numpy as np

from .. import sam
from ..control.gains import design_pd_gains, require_spr
from ..errors import ConfigError, ModelError
from ..sim import limits
from ..reference import SAM_WORKSPACE, THESIS_FORCE_GAIN, THESIS_PUSHES, THESIS_START, PUSH_SHAPES
from ._reader import _MISSING, Reader
from ._robots import RobotSpec, checked_chain, gravity_magnitude, is_robot_table, link_names, read_robot

PARAMETER_SETS = MappingProxyType({
    "table-4.1-true": sam.TABLE_4_1_TRUE,
    "table-4.1-estimated": sam.TABLE_4_1_ESTIMATED,
    "table-4.2-estimated": sam.TABLE_4_2_ESTIMATED,
})
"""Named SAM parameter sets (thesis Tables 4.1 and 4.2)."""

PLANT_MODELS = ("sam-complex", "sam-simple")
"""``sam-complex``: the 3R SAM constrained to fixed height (the "true" plant); ``sam-simple``: the RP model."""
CONTROLLER_MODELS = ("sam-simple", "sam-simple-augmented")
"""``sam-simple``: eq 3.28/3.29; ``sam-simple-augmented``: plus the adaptive gravity column ``theta_g f_A(x)``."""
CONTROLLER_KINDS = ("computed_torque", "spong_ortega", "craig", "slotine_li")
"""Control laws: computed torque (eqs 3.1-3.3), the thesis's law (eqs 3.21-3.27), Craig's, Slotine-Li."""
ADAPTIVE_KINDS = ("spong_ortega", "craig", "slotine_li")
GRAVITY_MODES = ("as-derived", "balanced")
"""Plant gravity: ``as-derived`` (the 3R arm's own gravity) or ``balanced`` (counterweighted, ``G = 0``)."""
CONTROLLER_GRAVITY_MODES = ("as-plant",) + GRAVITY_MODES
REFERENCE_KINDS = ("operator-force", "sinusoids", "waypoints")
EVENT_KINDS = ("payload",)
SCENARIO_KINDS = ("simulation", "model-comparison")
TIMESERIES_FORMATS = ("csv", "netcdf")
INTEGRATORS = ("rk4",)
ACCELERATION_SENSORS = ("ideal", "filtered")
REGRESSOR_SIGNALS = ("measured", "desired")
BRANCHES = tuple(sam.BRANCHES)
GAIN_SPEC_KEYS = ("damping_ratio", "settling_time", "natural_frequency", "natural_frequency_hz")
SETTLING_RULES = ("envelope", "exact", "simple")
GRAVITY_PARAMETER = "theta_g"
N_COORDINATES = 2  # both SAM models are in (theta1, x)
SAM_COORDINATES = ("theta1", "x")
ROBOT_PLANT_MODEL = "chain"
"""``PlantSpec.model`` of a plant described by a robot table (``builtin``, ``urdf`` or ``dh``)."""
ROBOT_CONTROLLER_MODELS = ("plant", "robot")
"""``ControllerSpec.model`` on a robot plant: ``"plant"`` (the plant's own description) or ``"robot"`` (a table)."""
SEED_MAX = 2**63 - 1
"""Largest ``noise.seed``: the noise generator's key is made from a signed 64-bit integer."""


def controller_parameter_names(model: str) -> tuple[str, ...]:
    """Parameter names of a controller model, in the order of its parameter vector.

    Examples
    --------
    >>> controller_parameter_names("sam-simple-augmented")
    ('Izz1+Iyy2', 'm1*Lc1^2', 'm2', 'm3', 'theta_g')
    """
    names = tuple(sam.SIMPLE_PARAMETER_NAMES)
    return names + (GRAVITY_PARAMETER,) if model == "sam-simple-augmented" else names


def _prefixed(error: Exception, reader: Reader, key: str | None) -> ConfigError:
    where = reader.key_path(key) if key else (reader.path or "the file")
    return ConfigError(f"{reader.source}: {where}: {error}")


def _floats(values) -> list:
    return [float(v) for v in values]


# ------------------------------------------------------------------------------------------
# resource limits

# The limits themselves (environment variables, defaults, per-run estimate) are the simulator's
# (robotadapt.sim.limits); a scenario adds up its runs and its reference.
RK4_STAGES = 4
"""Dynamics evaluations per RK4 step."""


def _sample_count(simulation) -> int:
    return int(round(simulation.duration / simulation.dt)) + 1


def scenario_memory_bytes(scenario) -> int:
    """Estimated memory (bytes) of a scenario's recorded data: its reference and every run's time series.

    The runner keeps every run of a scenario for the report, so the runs add up: ``samples x
    (reference floats t, q, qd, qdd + the sum of every run's recorded floats) x 8 bytes``
    (:func:`robotadapt.sim.limits.estimate_run_memory`), plus a model comparison's ``points`` evaluations of ``M``,
    ``V``, ``G`` of both models. It is a lower bound of the peak: the integrator's working
    memory and the files' text come on top.
    """
    n = scenario.plant.n_dof
    samples = _sample_count(scenario.simulation)
    total = samples * (1 + 3 * n) * limits.BYTES_PER_FLOAT
    total += sum(limits.estimate_run_memory(samples, n, len(c.parameter_names)) for c in scenario.controllers)
    if scenario.comparison is not None:
        total += 2 * scenario.comparison.points * (n * n + 2 * n + 1) * limits.BYTES_PER_FLOAT
    return total


def _check_memory(scenario, source: str) -> None:
    needed, limit = scenario_memory_bytes(scenario), limits.max_memory_gb(error=ConfigError) * 1e9
    if needed <= limit:
        return
    samples = _sample_count(scenario.simulation)
    runs = max(len(scenario.controllers), 1)
    raise ConfigError(
        f"{source}: simulation.duration: this scenario would record about {needed / 1e9:.3g} GB of time series ({samples} samples "
        f"of {runs} run(s), float64) before anything is written, more than the limit of {limit / 1e9:g} GB; "
        f"shorten simulation.duration or lengthen simulation.dt (or lower comparison.points), or raise the limit "
        f"with the environment variable {limits.MEMORY_ENV}={math.ceil(needed / 1e9)}")


# ------------------------------------------------------------------------------------------
# records


def _parameters(reader: Reader, default_set: str | None):
    """``parameter_set`` (a named set) and ``parameters`` (overrides of it, or without it a complete set).

    ``default_set`` applies when neither key is given.
    """
    name = reader.string("parameter_set", tuple(PARAMETER_SETS), default=default_set)
    inline = reader.table("parameters")
    values = dict(PARAMETER_SETS[name]) if name is not None else {}
    if inline is not None:
        for key in list(inline.data):
            values[key] = inline.number(key, unit="SI")
        inline.finish()
    try:
        resolved = sam.resolve_parameters(values)
    except ModelError as error:
        raise _prefixed(error, reader, "parameters" if inline is not None else "parameter_set") from None
    order = sam.REQUIRED_PARAMETERS + sam.OPTIONAL_PARAMETERS
    return name, MappingProxyType({key: float(resolved[key]) for key in order})


def _parameters_dict(parameter_set, parameters) -> dict:
    data = {} if parameter_set is None else {"parameter_set": parameter_set}
    data["parameters"] = {key: float(value) for key, value in parameters.items()}
    return data


@dataclass(frozen=True)
class PlantSpec:
    """The plant: a SAM model with its parameters, geometry and gravity.

    Attributes
    ----------
    model : {"sam-complex", "sam-simple"}
    parameter_set : str or None
        Named set the parameters start from (``PARAMETER_SETS``).
    parameters : mapping
        All SAM parameters (kg, m, kg m^2), optional inertias filled with 0.
    R, Z : float
        Link length ``L1 = L2`` of the 3R model and the hand's depth below the shoulder (m).
    branch : {"elbow_up", "elbow_down"}
    gravity : {"as-derived", "balanced"}
        ``balanced`` simulates the counterweighted arm: gravity is switched off (``G = 0``).
    g : float
        Gravitational acceleration of the as-derived plant (m/s^2).
    """

    model: str
    parameter_set: str | None
    parameters: Mapping[str, float]
    R: float
    Z: float
    branch: str
    gravity: str
    g: float
    robot: RobotSpec | None = None

    @property
    def effective_g(self) -> float:
        """The gravity the plant is simulated with: ``g``, or 0 when ``balanced`` (m/s^2)."""
        return 0.0 if self.gravity == "balanced" else self.g

    def chain(self):
        """A robot plant's :class:`~robotadapt.Chain` (gravity off when ``balanced``); ``None`` for the SAM."""
        from ._robots import build_chain

        return None if self.robot is None else build_chain(self.robot, self.gravity == "balanced")

    @property
    def n_dof(self) -> int:
        """Number of coordinates (2 for the SAM models)."""
        return N_COORDINATES if self.robot is None else self.chain().n_dof

    @property
    def coordinate_names(self) -> tuple[str, ...]:
        """``("theta1", "x")`` for the SAM, the chain's ``q1 .. qn`` otherwise."""
        return SAM_COORDINATES if self.robot is None else self.chain().coordinate_names

    @property
    def link_names(self) -> tuple[str, ...]:
        """A robot plant's link names (base outwards; empty for the SAM)."""
        return () if self.robot is None else link_names(self.chain())

    def to_dict(self) -> dict:
        if self.robot is not None:
            return {**self.robot.to_dict(), "gravity": self.gravity}
        return {"model": self.model, **_parameters_dict(self.parameter_set, self.parameters), "R": self.R,
                "Z": self.Z, "branch": self.branch, "gravity": self.gravity, "g": self.g}


def _robot_plant(reader: Reader) -> PlantSpec:
    robot = read_robot(reader)
    gravity = reader.string("gravity", GRAVITY_MODES, default="as-derived")
    reader.finish()
    chain = checked_chain(robot, reader, gravity == "balanced")
    return PlantSpec(model=ROBOT_PLANT_MODEL, parameter_set=None, parameters=MappingProxyType({}), R=sam.R_DEFAULT,
                     Z=sam.Z_DEFAULT, branch="elbow_up", gravity=gravity, g=gravity_magnitude(chain), robot=robot)


def _plant(reader: Reader) -> PlantSpec:
    if is_robot_table(reader):
        return _robot_plant(reader)
    model = reader.string("model", PLANT_MODELS, default="sam-complex")
    parameter_set, parameters = _parameters(reader, None if reader.has("parameters") else "table-4.1-true")
    spec = PlantSpec(
        model=model, parameter_set=parameter_set, parameters=parameters,
        R=reader.number("R", sam.R_DEFAULT, positive=True, unit="m"),
        Z=reader.number("Z", sam.Z_DEFAULT, positive=True, unit="m"),
        branch=reader.string("branch", BRANCHES, default="elbow_up"),
        gravity=reader.string("gravity", GRAVITY_MODES, default="as-derived"),
        g=reader.number("g", sam.G_DEFAULT, nonnegative=True, unit="m/s^2"),
    )
    reader.finish()
    return spec


@dataclass(frozen=True)
class Push:
    """One operator push: start (s), duration (s), peak handle force ``(f_x, f_y)`` (N)."""

    start: float
    duration: float
    force: tuple[float, float]

    def to_dict(self) -> dict:
        return {"start": self.start, "duration": self.duration, "force": _floats(self.force)}


@dataclass(frozen=True)
class ReferenceSpec:
    """The desired trajectory.

    ``kind = "operator-force"`` (SAM plants): the handle-force admittance of thesis eqs 4.1-4.6
    (:func:`robotadapt.reference.sam_admittance`) driven by bell-shaped ``pushes``; fields
    ``pushes, shape, k_f (m/(N s)), start (theta1 rad, x m), x_range (m), filter_bandwidth
    (rad/s), admittance_mass (kg)``. ``kind = "sinusoids"``: ``amplitude, frequency (Hz),
    phase (rad), offset`` per coordinate (:func:`robotadapt.reference.sinusoids`), one row of
    ``n`` per harmonic. ``kind = "waypoints"``: piecewise quintic through the keys ``q`` (one
    row of ``n`` per waypoint, rad or m) at ``times`` (s, from 0), optional ``qd``, ``qdd``
    (default rest) (:func:`robotadapt.reference.waypoints`), held in the fields
    ``waypoint_times``, ``waypoint_q``, ``waypoint_qd``, ``waypoint_qdd``;
    the last waypoint is held to the end of the run, and a run shorter than the waypoints
    ends early.
    """

    kind: str
    pushes: tuple[Push, ...] = ()
    shape: str = "minimum_jerk"
    k_f: float = THESIS_FORCE_GAIN
    start: tuple[float, float] = THESIS_START
    x_range: tuple[float, float] | None = SAM_WORKSPACE
    filter_bandwidth: float | None = None
    admittance_mass: float | None = None
    amplitude: tuple = ()
    frequency: tuple = ()
    phase: tuple = ()
    offset: tuple = ()
    waypoint_times: tuple = ()
    waypoint_q: tuple = ()
    waypoint_qd: tuple | None = None
    waypoint_qdd: tuple | None = None

    def x_span(self) -> tuple[float, float]:
        """The interval of ``x`` (m) the reference is meant to stay in (checked against the plant's reach)."""
        if self.kind == "operator-force":
            if self.x_range is not None:
                return self.x_range
            return (self.start[1], self.start[1])
        amplitude = np.abs(np.asarray(self.amplitude)).reshape(-1, N_COORDINATES)[:, 1].sum()
        return (self.offset[1] - amplitude, self.offset[1] + amplitude)

    def to_dict(self) -> dict:
        if self.kind == "operator-force":
            data = {"kind": self.kind, "pushes": [p.to_dict() for p in self.pushes], "shape": self.shape,
                    "k_f": self.k_f, "start": _floats(self.start)}
            if self.x_range is not None:
                data["x_range"] = _floats(self.x_range)
            for key in ("filter_bandwidth", "admittance_mass"):
                if getattr(self, key) is not None:
                    data[key] = getattr(self, key)
            return data
        if self.kind == "waypoints":
            data = {"kind": self.kind, "times": _floats(self.waypoint_times),
                    "q": [_floats(row) for row in self.waypoint_q]}
            for key, rows in (("qd", self.waypoint_qd), ("qdd", self.waypoint_qdd)):
                if rows is not None:
                    data[key] = [_floats(row) for row in rows]
            return data
        return {"kind": self.kind, "amplitude": [_floats(row) for row in self.amplitude],
                "frequency": [_floats(row) for row in self.frequency],
                "phase": [_floats(row) for row in self.phase], "offset": _floats(self.offset)}


def _row_words(names) -> str:
    """``"a pair [theta1, x] of numbers"`` (the SAM) or ``"a row [q1, q2, q3] of 3 numbers"``."""
    if tuple(names) == SAM_COORDINATES:
        return "a pair [theta1, x] of numbers"
    return f"a row [{', '.join(names)}] of {len(names)} numbers"


def _harmonics(reader: Reader, key: str, default, names=SAM_COORDINATES, *, nonnegative=False,
               what="harmonic"):
    """``(K, n)`` numbers: one row per harmonic (or waypoint); a flat row is one."""
    value = reader.raw(key, default)
    plural = "pairs" if tuple(names) == SAM_COORDINATES else "rows"
    expected = f"{_row_words(names)} or an array of such {plural} (one per {what})"
    rows = value if isinstance(value, list) and value and isinstance(value[0], list) else [value]
    result = []
    for index, row in enumerate(rows):
        if not isinstance(row, list) or len(row) != len(names):
            raise reader.error(key, expected, value)
        result.append(tuple(reader.check_number(f"{key}[{index}]", item, nonnegative=nonnegative) for item in row))
    return tuple(result)


def _waypoints(reader: Reader, names) -> ReferenceSpec:
    times = reader.numbers("times", None, scalar_ok=False, nonnegative=True, unit="s")
    if len(times) < 2 or times[0] != 0.0 or any(b <= a for a, b in zip(times, times[1:])):
        raise reader.error("times", "at least 2 strictly increasing waypoint times from 0 s", list(times))
    rows = {}
    for key in ("q", "qd", "qdd"):
        rows[key] = None if key != "q" and not reader.has(key) else _harmonics(reader, key, _MISSING, names,
                                                                                 what="waypoint")
        if rows[key] is not None and len(rows[key]) != len(times):
            raise reader.error(key, f"{len(times)} rows, one per waypoint time", [list(r) for r in rows[key]])
    return ReferenceSpec(kind="waypoints", x_range=None, waypoint_times=tuple(times), waypoint_q=rows["q"],
                         waypoint_qd=rows["qd"], waypoint_qdd=rows["qdd"])


def _reference(reader: Reader, plant: PlantSpec) -> ReferenceSpec:
    kind = reader.string("kind", REFERENCE_KINDS)
    names = plant.coordinate_names
    if kind == "operator-force" and plant.robot is not None:
        raise reader.error("kind", 'a reference for a robot plant, "sinusoids" or "waypoints" ("operator-force" is '
                                   'the SAM handle-force admittance)', kind)
    if kind == "waypoints":
        spec = _waypoints(reader, names)
    elif kind == "operator-force":
        raw = reader.raw("pushes", "thesis")
        if raw == "thesis":
            pushes = tuple(Push(float(s), float(d), (float(f[0]), float(f[1]))) for s, d, f in THESIS_PUSHES)
        elif isinstance(raw, str):
            raise reader.error("pushes", '"thesis" or an array of tables [[reference.pushes]]', raw)
        else:
            pushes = []
            for push in reader.tables("pushes"):
                pushes.append(Push(push.number("start", nonnegative=True, unit="s"),
                                   push.number("duration", positive=True, unit="s"),
                                   push.numbers("force", N_COORDINATES, scalar_ok=False, unit="N")))
                push.finish()
            if not pushes:
                raise reader.error("pushes", "at least one push", raw)
            pushes = tuple(pushes)
        x_range = reader.numbers("x_range", N_COORDINATES, default=SAM_WORKSPACE, scalar_ok=False, unit="m")
        if x_range is not None and not 0 < x_range[0] < x_range[1]:
            raise reader.error("x_range", "[x_min, x_max] with 0 < x_min < x_max (m)", list(x_range))
        start = reader.numbers("start", N_COORDINATES, default=THESIS_START, scalar_ok=False, unit="rad, m")
        if x_range is not None and not x_range[0] <= start[1] <= x_range[1]:
            raise reader.error("start", f"a start x inside x_range = {list(x_range)} m", list(start))
        spec = ReferenceSpec(
            kind=kind, pushes=pushes, shape=reader.string("shape", PUSH_SHAPES, default="minimum_jerk"),
            k_f=reader.number("k_f", THESIS_FORCE_GAIN, positive=True, unit="m/(N s)"), start=tuple(start),
            x_range=None if x_range is None else tuple(x_range),
            filter_bandwidth=reader.number("filter_bandwidth", None, positive=True, unit="rad/s"),
            admittance_mass=reader.number("admittance_mass", None, positive=True, unit="kg"),
        )
    else:
        amplitude = _harmonics(reader, "amplitude", _MISSING, names)
        frequency = _harmonics(reader, "frequency", _MISSING, names, nonnegative=True)
        phase = _harmonics(reader, "phase", [0.0] * len(names), names)
        if len(frequency) != len(amplitude):
            raise reader.error("frequency", f"{len(amplitude)} pair(s), one per harmonic of amplitude",
                               [list(f) for f in frequency])
        if len(phase) not in (1, len(amplitude)):
            raise reader.error("phase", f"1 or {len(amplitude)} pair(s)", [list(p) for p in phase])
        if len(phase) != len(amplitude):
            phase = phase * len(amplitude)
        offset = reader.numbers("offset", len(names), scalar_ok=False, unit="rad, m")
        spec = ReferenceSpec(kind=kind, amplitude=amplitude, frequency=frequency, phase=phase, offset=tuple(offset),
                             x_range=None)
    reader.finish()
    return spec


@dataclass(frozen=True)
class SimulationSpec:
    """Run length, controller sample period and integration.

    ``duration`` and ``dt`` in s (``duration`` a whole number of ``dt``); ``integrator`` is
    classical RK4 with ``substeps`` steps per sample; ``acceleration`` is the sensor stage's
    acceleration signal (``ideal`` or ``filtered`` with ``acceleration_time_constant`` s);
    ``torque_limit`` (N m, N) per coordinate or ``None``; ``divergence_bound`` on ``|q|, |qd|``;
    ``stop_on_workspace_exit`` ends a run (status "left the workspace") at its first sample outside
    the reference's workspace, which is otherwise only recorded in the metrics.
    """

    duration: float = 10.0
    dt: float = 1e-3
    integrator: str = "rk4"
    substeps: int = 4
    acceleration: str = "ideal"
    acceleration_time_constant: float = 0.01
    torque_limit: tuple[float, float] | None = None
    divergence_bound: float = 1e6
    stop_on_workspace_exit: bool = False

    def to_dict(self) -> dict:
        data = {"duration": self.duration, "dt": self.dt, "integrator": self.integrator, "substeps": self.substeps,
                "acceleration": self.acceleration, "acceleration_time_constant": self.acceleration_time_constant,
                "divergence_bound": self.divergence_bound, "stop_on_workspace_exit": self.stop_on_workspace_exit}
        if self.torque_limit is not None:
            data["torque_limit"] = _floats(self.torque_limit)
        return data


def _simulation(reader: Reader | None, n: int = N_COORDINATES) -> SimulationSpec:
    if reader is None:
        return SimulationSpec()
    spec = SimulationSpec(
        duration=reader.number("duration", 10.0, positive=True, unit="s"),
        dt=reader.number("dt", 1e-3, positive=True, unit="s"),
        integrator=reader.string("integrator", INTEGRATORS, default="rk4"),
        substeps=reader.integer("substeps", 4, minimum=1),
        acceleration=reader.string("acceleration", ACCELERATION_SENSORS, default="ideal"),
        acceleration_time_constant=reader.number("acceleration_time_constant", 0.01, positive=True, unit="s"),
        torque_limit=reader.numbers("torque_limit", n, default=None, positive=True, unit="N m, N"),
        divergence_bound=reader.number("divergence_bound", 1e6, positive=True),
        stop_on_workspace_exit=reader.boolean("stop_on_workspace_exit", False),
    )
    steps = spec.duration / spec.dt
    if not math.isfinite(steps) or abs(steps - round(steps)) > 1e-9 * max(1.0, steps) or round(steps) < 1:
        raise reader.error("duration", f"a whole number (>= 1) of sample periods dt = {spec.dt} s", spec.duration)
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

    q_std: tuple[float, float] = (0.0, 0.0)
    qd_std: tuple[float, float] = (0.0, 0.0)
    q_quantum: tuple[float, float] = (0.0, 0.0)
    seed: int = 0

    def to_dict(self) -> dict:
        return {"q_std": _floats(self.q_std), "qd_std": _floats(self.qd_std), "q_quantum": _floats(self.q_quantum),
                "seed": self.seed}


def _noise(reader: Reader | None, n: int = N_COORDINATES) -> NoiseSpec | None:
    if reader is None:
        return None
    zero = (0.0,) * n
    spec = NoiseSpec(
        q_std=reader.numbers("q_std", n, default=zero, nonnegative=True, unit="rad, m"),
        qd_std=reader.numbers("qd_std", n, default=zero, nonnegative=True, unit="rad/s, m/s"),
        q_quantum=reader.numbers("q_quantum", n, default=zero, nonnegative=True, unit="rad, m"),
        seed=reader.integer("seed", 0, minimum=0, maximum=SEED_MAX,
                            hint=" (the seed of the noise generator is a signed 64-bit integer)"),
    )
    reader.finish()
    return spec


@dataclass(frozen=True)
class EventSpec:
    """A plant parameter event: ``kind = "payload"``, the payload mass (kg) from ``time`` (s) on.

    On the SAM the payload is the mass ``m3`` of the hand. On a robot plant it is a body
    attached to link ``link`` (default ``None``: the last link, the tip) from ``time`` on,
    replacing the previous event's payload: ``mass`` (kg) at ``com`` (m, in the link frame;
    default the frame origin) with ``inertia`` (3x3 about its COM, kg m^2; default a point
    mass).
    """

    kind: str
    time: float
    mass: float
    com: tuple | None = None
    inertia: tuple | None = None
    link: str | None = None

    def to_dict(self) -> dict:
        data = {"kind": self.kind, "time": self.time, "mass": self.mass}
        if self.com is not None:
            data["com"] = _floats(self.com)
        if self.inertia is not None:
            data["inertia"] = [_floats(row) for row in self.inertia]
        if self.link is not None:
            data["link"] = self.link
        return data


def _payload_body(reader: Reader, plant) -> dict:
    """A robot plant's payload keys ``com``, ``inertia``, ``link``; none of them on the SAM."""
    from ._robots import _inertia_matrix

    if plant is None or plant.robot is None:
        for key in ("com", "inertia", "link"):
            if reader.has(key):
                raise reader.error(key, f"no {key} for a SAM plant (its payload is the hand mass m3); "
                                        f"a payload body needs a robot plant (builtin, urdf or dh)")
        return {}
    com = reader.numbers("com", 3, default=None, scalar_ok=False, unit="m")
    inertia = reader.raw("inertia", None)
    link = reader.string("link", default=None)
    if link is not None and link not in plant.link_names:
        raise reader.error("link", f"a link of the plant, one of {list(plant.link_names)}", link)
    return {"com": com, "inertia": None if inertia is None else _inertia_matrix(reader, "inertia", inertia),
            "link": link}


def _events(readers: list[Reader], duration: float, plant: PlantSpec | None = None) -> tuple[EventSpec, ...]:
    events = []
    for reader in readers:
        event = EventSpec(kind=reader.string("kind", EVENT_KINDS, default="payload"),
                          time=reader.number("time", positive=True, unit="s"),
                          mass=reader.number("mass", nonnegative=True, unit="kg"), **_payload_body(reader, plant))
        if not event.time < duration:
            raise reader.error("time", f"a time inside the run, 0 < time < {duration} s (simulation.duration)",
                               event.time)
        if events and not event.time > events[-1].time:
            raise reader.error("time", f"a time after the previous event's {events[-1].time} s", event.time)
        reader.finish()
        events.append(event)
    return tuple(events)


@dataclass(frozen=True)
class GainSpec:
    """Feedback gains per coordinate: ``kp`` (1/s^2) and ``kv`` (1/s), or Slotine-Li's ``lambda_`` and ``kd``.

    ``design`` holds the specification they came from (``damping_ratio``, ``settling_time``,
    ... as given to :func:`robotadapt.control.design_pd_gains`), or is empty for gains by value.
    """

    kp: tuple[float, ...] = ()
    kv: tuple[float, ...] = ()
    lambda_: tuple[float, ...] = ()
    kd: tuple[float, ...] = ()
    design: Mapping = field(default_factory=lambda: MappingProxyType({}))

    def to_dict(self) -> dict:
        if self.lambda_:
            return {"lambda": _floats(self.lambda_), "kd": _floats(self.kd)}
        return {**{key: (_floats(v) if isinstance(v, tuple) else v) for key, v in self.design.items()},
                "kp": _floats(self.kp), "kv": _floats(self.kv)}


def _gains(reader: Reader, kind: str, n: int = N_COORDINATES) -> GainSpec:
    if kind == "slotine_li":
        spec = GainSpec(lambda_=reader.numbers("lambda", n, positive=True, unit="1/s"),
                        kd=reader.numbers("kd", n, positive=True, unit="N s/m, N m s/rad"))
        reader.finish()
        return spec
    design = {}
    for key in GAIN_SPEC_KEYS:
        value = reader.numbers(key, n, default=None, positive=True)
        if value is not None:
            design[key] = value[0] if len(set(value)) == 1 else value
    tolerance = reader.number("tolerance", None, positive=True)
    rule = reader.string("rule", SETTLING_RULES, default=None)
    kp = reader.numbers("kp", n, default=None, unit="1/s^2")
    kv = reader.numbers("kv", n, default=None, unit="1/s")
    reader.finish()
    if (kp is None) != (kv is None):
        raise reader.error("kp" if kp is None else "kv", "kp and kv given together (or a specification instead)")
    for name, values in (("kp", kp), ("kv", kv)):
        if values is not None and not all(v > 0 for v in values):
            raise ConfigError(
                f"{reader.source}: {reader.key_path(name)}: unstable gain pair kp = {list(kp)}, kv = {list(kv)}: "
                "the error equation e'' + kv e' + kp e = 0 (eq 3.7) is asymptotically stable only for kp > 0 and "
                "kv > 0; give positive gains, or a specification such as damping_ratio = 0.707, settling_time = 1.0")
    if design:
        if tolerance is not None:
            design["tolerance"] = tolerance
        if rule is not None:
            design["rule"] = rule
        try:
            designed = design_pd_gains(**design, n_joints=n)
        except ConfigError as error:
            raise _prefixed(error, reader, None) from None
        if kp is not None:
            for name, given, implied in (("kp", kp, designed.kp), ("kv", kv, designed.kv)):
                if not np.allclose(given, implied, rtol=1e-6, atol=0.0):
                    raise reader.error(name, f"the value the specification {design} gives, "
                                             f"{[round(float(v), 6) for v in implied]} (or drop one of them)",
                                       list(given))
        return GainSpec(kp=tuple(float(v) for v in designed.kp), kv=tuple(float(v) for v in designed.kv),
                        design=MappingProxyType(design))
    if tolerance is not None or rule is not None:
        raise reader.error("tolerance" if tolerance is not None else "rule",
                           "tolerance and rule only together with a specification (damping_ratio, settling_time, ...)")
    if kp is None:
        raise reader.error(None, "gains by specification (two of damping_ratio, natural_frequency[_hz], "
                                 "settling_time) or by value (kp and kv)")
    return GainSpec(kp=kp, kv=kv)


@dataclass(frozen=True)
class AdaptationSpec:
    """The adaptation law of an adaptive controller.

    Attributes
    ----------
    gamma : tuple of float
        Diagonal adaptation gains ``Gamma``, one per controller-model parameter.
    psi : tuple of float
        Filter corners of ``E1 = Ed + Psi E`` (eq 3.10, 1/s); default ``kv / 2``. Not used by
        Slotine-Li.
    lower, upper : tuple of float
        Parameter bounds (projection); ``-inf``/``inf`` for none.
    sigma : float
        sigma-modification leakage (1/s).
    dead_zone : float
        No adaptation while ``|E1|`` is below it.
    regressor_signals : {"measured", "desired"}
        Motion the regressor is evaluated on.
    initial_estimate : tuple of float or None
        ``p_hat(0)``; default the controller model's nominal parameters.
    adapt : tuple of str or None
        Robot models only: the link names (each standing for its 10 standard inertial
        parameters) and parameter names (``m_<link>``...) adapted; the others stay at their
        nominal values. ``None`` adapts every link's 10.
    """

    gamma: tuple[float, ...]
    psi: tuple[float, ...]
    lower: tuple[float, ...]
    upper: tuple[float, ...]
    sigma: float = 0.0
    dead_zone: float = 0.0
    regressor_signals: str = "measured"
    initial_estimate: tuple[float, ...] | None = None
    adapt: tuple[str, ...] | None = None

    def to_dict(self) -> dict:
        data = {"gamma": _floats(self.gamma), "psi": _floats(self.psi), "lower": _floats(self.lower),
                "upper": _floats(self.upper), "sigma": self.sigma, "dead_zone": self.dead_zone,
                "regressor_signals": self.regressor_signals}
        if not self.psi:  # Slotine-Li has no psi, and its file may not name one
            del data["psi"]
        if self.initial_estimate is not None:
            data["initial_estimate"] = _floats(self.initial_estimate)
        if self.adapt is not None:
            data["adapt"] = list(self.adapt)
        return data


def _adaptation(reader: Reader, names: tuple[str, ...], gains: GainSpec, kind: str,
                coordinates: tuple[str, ...] = SAM_COORDINATES, adapt: tuple[str, ...] | None = ()) -> AdaptationSpec:
    k = len(names)
    robot = coordinates != SAM_COORDINATES
    gamma = reader.numbers("gamma", k, positive=True, names=names, scalar_ok=robot)
    if kind == "slotine_li":
        psi = ()
        if reader.has("psi"):
            raise reader.error("psi", "no psi for slotine_li (its sliding surface uses gains.lambda)")
        reader.raw("psi", None)
    else:
        psi = reader.numbers("psi", len(coordinates), default=None, unit="1/s")
        psi = tuple(v / 2.0 for v in gains.kv) if psi is None else psi
        try:
            require_spr(gains.kp, gains.kv, psi, joint_names=coordinates)
        except ConfigError as error:
            raise _prefixed(error, reader, "psi") from None
    lower = reader.numbers("lower", k, default=(-math.inf,) * k, finite=False, names=names)
    upper = reader.numbers("upper", k, default=(math.inf,) * k, finite=False, names=names)
    for name, low, high in zip(names, lower, upper):
        if not low < high:
            raise reader.error("upper", f"upper > lower for every parameter ({name}: lower = {low})", list(upper))
    initial = reader.numbers("initial_estimate", k, default=None, names=names, scalar_ok=False)
    if initial is not None:
        for name, value, low, high in zip(names, initial, lower, upper):
            if not low <= value <= high:
                raise reader.error("initial_estimate", f"{name} inside its bounds [{low}, {high}]", list(initial))
    spec = AdaptationSpec(
        gamma=gamma, psi=psi, lower=lower, upper=upper,
        sigma=reader.number("sigma", 0.0, nonnegative=True, unit="1/s"),
        dead_zone=reader.number("dead_zone", 0.0, nonnegative=True),
        regressor_signals=reader.string("regressor_signals", REGRESSOR_SIGNALS, default="measured"),
        initial_estimate=initial, adapt=adapt or None,
    )
    reader.finish()
    return spec


@dataclass(frozen=True)
class ControllerSpec:
    """One controller to run on the scenario's plant and reference.

    Attributes
    ----------
    name : str
        Run name (unique), e.g. ``"adaptive"``.
    kind : str
        One of :data:`CONTROLLER_KINDS`.
    model : str
        One of :data:`CONTROLLER_MODELS` on a SAM plant; on a robot plant ``"plant"`` (the
        plant's own description: an exact model) or ``"robot"`` (its own description, ``robot``).
    parameter_set, parameters
        The controller model's nominal SAM parameters (the thesis's ``P_o``; empty for a robot model).
    gravity : {"as-derived", "balanced"}
        What the controller's designer assumes about the arm's gravity (``"as-plant"`` in a
        file resolves to the plant's). Sets the augmented model's default nominal ``theta_g``.
    gravity_nominal : float or None
        Nominal ``theta_g`` (kg m) of the augmented model: by default
        ``m1 Lc1 + m2 (R - Lc2)`` of the parameters if ``gravity`` is ``as-derived``, else 0.
    gains : GainSpec
    adaptation : AdaptationSpec or None
        Required for adaptive kinds, absent for computed torque.
    robot : RobotSpec or None
        A robot model's description (the plant's for ``model = "plant"``).
    """

    name: str
    kind: str
    model: str
    parameter_set: str | None
    parameters: Mapping[str, float]
    gravity: str
    gravity_nominal: float | None
    gains: GainSpec
    adaptation: AdaptationSpec | None
    robot: RobotSpec | None = None

    def chain(self):
        """A robot model's :class:`~robotadapt.Chain` (gravity off when ``balanced``); ``None`` for the SAM."""
        from ._robots import build_chain

        return None if self.robot is None else build_chain(self.robot, self.gravity == "balanced")

    @property
    def model_label(self) -> str:
        """The model's name for ``metrics.json``: the SAM model, or e.g. ``"plant (builtin:ur5)"``, ``"builtin:ur5 (masses x0.8)"``."""
        if self.robot is None:
            return self.model
        return f"plant ({self.robot.label})" if self.model == "plant" else self.robot.label

    @property
    def parameter_names(self) -> tuple[str, ...]:
        if self.robot is None:
            return controller_parameter_names(self.model)
        return robot_parameter_names(self.chain(), None if self.adaptation is None else self.adaptation.adapt)

    def to_dict(self) -> dict:
        if self.robot is not None:
            model = "plant" if self.model == "plant" else self.robot.to_dict()
            data = {"name": self.name, "kind": self.kind, "model": model, "gravity": self.gravity,
                    "gains": self.gains.to_dict()}
            if self.adaptation is not None:
                data["adaptation"] = self.adaptation.to_dict()
            return data
        data = {"name": self.name, "kind": self.kind, "model": self.model,
                **_parameters_dict(self.parameter_set, self.parameters), "gravity": self.gravity}
        if self.gravity_nominal is not None:
            data["gravity_nominal"] = self.gravity_nominal
        data["gains"] = self.gains.to_dict()
        if self.adaptation is not None:
            data["adaptation"] = self.adaptation.to_dict()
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
    gravity = reader.string("gravity", CONTROLLER_GRAVITY_MODES, default="as-plant")
    gravity = plant.gravity if gravity == "as-plant" else gravity
    where = model_reader if model == "robot" else reader
    chain = checked_chain(robot, where, gravity == "balanced")
    if chain.n_dof != plant.n_dof or chain.coordinate_kinds != plant.chain().coordinate_kinds:
        raise reader.error("model", f"a model of the plant's {plant.n_dof} coordinates with joint kinds "
                                    f"{list(plant.chain().coordinate_kinds)}, got {chain.n_dof} with "
                                    f"{list(chain.coordinate_kinds)}", robot.label)
    gains = _gains(reader.table("gains", required=True), kind, plant.n_dof)
    adaptation_reader = reader.table("adaptation")
    adaptation = None
    if kind in ADAPTIVE_KINDS:
        if adaptation_reader is None:
            raise reader.error("adaptation", f"an [adaptation] table (gamma, ...) for the adaptive kind {kind!r}")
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
        adaptation = _adaptation(adaptation_reader, names, gains, kind, plant.coordinate_names, adapt)
    elif adaptation_reader is not None:
        raise reader.error("adaptation", f"no [adaptation] table for the non-adaptive kind {kind!r}",
                           adaptation_reader.data)
    reader.finish()
    return ControllerSpec(name=name, kind=kind, model=model, parameter_set=None, parameters=MappingProxyType({}),
                          gravity=gravity, gravity_nominal=None, gains=gains, adaptation=adaptation, robot=robot)


def _controller(reader: Reader, plant: PlantSpec) -> ControllerSpec:
    from ..study.sam_terms import sam_gravity_parameter

    name = reader.name("name", "a non-empty run name")
    kind = reader.string("kind", CONTROLLER_KINDS)
    if plant.robot is not None:
        return _robot_controller(reader, plant, name, kind)
    if isinstance(reader.data.get("model"), Mapping) or reader.data.get("model") == "plant":
        raise reader.error("model", f"one of {list(CONTROLLER_MODELS)} for a SAM plant (a robot model needs a robot "
                                    f"plant: builtin, urdf or dh in [plant])", reader.data.get("model"))
    model = reader.string("model", CONTROLLER_MODELS, default="sam-simple")
    parameter_set, parameters = _parameters(reader, None if reader.has("parameters") else "table-4.2-estimated")
    gravity = reader.string("gravity", CONTROLLER_GRAVITY_MODES, default="as-plant")
    gravity = plant.gravity if gravity == "as-plant" else gravity
    gravity_nominal = reader.number("gravity_nominal", None, unit="kg m")
    if model == "sam-simple-augmented":
        if gravity_nominal is None:
            gravity_nominal = sam_gravity_parameter(parameters, plant.R, plant.Z, plant.branch) if gravity == "as-derived" else 0.0
    elif gravity_nominal is not None:
        raise reader.error("gravity_nominal", 'no gravity_nominal for model "sam-simple" (it has no gravity term); '
                                              'use model = "sam-simple-augmented"', gravity_nominal)
    gains_reader = reader.table("gains", required=True)
    gains = _gains(gains_reader, kind)
    adaptation_reader = reader.table("adaptation")
    if kind in ADAPTIVE_KINDS:
        if adaptation_reader is None:
            raise reader.error("adaptation", f"an [adaptation] table (gamma, ...) for the adaptive kind {kind!r}")
        adaptation = _adaptation(adaptation_reader, controller_parameter_names(model), gains, kind)
    else:
        if adaptation_reader is not None:
            raise reader.error("adaptation", f"no [adaptation] table for the non-adaptive kind {kind!r}",
                               adaptation_reader.data)
        adaptation = None
    reader.finish()
    return ControllerSpec(name=name, kind=kind, model=model, parameter_set=parameter_set, parameters=parameters,
                          gravity=gravity, gravity_nominal=gravity_nominal, gains=gains, adaptation=adaptation)


@dataclass(frozen=True)
class OutputSpec:
    """What the runner writes besides ``metrics.json`` and the resolved scenario.

    ``timeseries``: formats of the per-run time series (``csv``, ``netcdf``); ``report``:
    whether to write the figures and ``report.html`` / ``report.md``.
    """

    timeseries: tuple[str, ...] = TIMESERIES_FORMATS
    report: bool = True

    def to_dict(self) -> dict:
        return {"timeseries": list(self.timeseries), "report": self.report}


def _outputs(reader: Reader | None) -> OutputSpec:
    if reader is None:
        return OutputSpec()
    formats = reader.raw("timeseries", list(TIMESERIES_FORMATS))
    if not isinstance(formats, list) or not all(isinstance(f, str) and f in TIMESERIES_FORMATS for f in formats) \
            or len(set(formats)) != len(formats):
        raise reader.error("timeseries", f"an array of distinct formats from {list(TIMESERIES_FORMATS)}", formats)
    spec = OutputSpec(timeseries=tuple(formats), report=reader.boolean("report", True))
    reader.finish()
    return spec


@dataclass(frozen=True)
class AnalysisSpec:
    """Extra analyses of a scenario.

    ``best_fit``: the least-squares best fit of each adaptive controller's model to the
    plant along the run (thesis case 1); ``payload_window``: seconds averaged on each side
    of a payload event for the payload-change estimate.
    """

    best_fit: bool = False
    payload_window: float = 0.5

    def to_dict(self) -> dict:
        return {"best_fit": self.best_fit, "payload_window": self.payload_window}


def _analysis(reader: Reader | None) -> AnalysisSpec:
    if reader is None:
        return AnalysisSpec()
    spec = AnalysisSpec(best_fit=reader.boolean("best_fit", False),
                        payload_window=reader.number("payload_window", 0.5, positive=True, unit="s"))
    reader.finish()
    return spec


@dataclass(frozen=True)
class ComparisonSpec:
    """The model compared with the plant in a ``model-comparison`` scenario (thesis Figure 2.4)."""

    model: str
    parameter_set: str | None
    parameters: Mapping[str, float]
    points: int = 600

    def to_dict(self) -> dict:
        return {"model": self.model, **_parameters_dict(self.parameter_set, self.parameters), "points": self.points}


def _comparison(reader: Reader) -> ComparisonSpec:
    model = reader.string("model", ("sam-simple",), default="sam-simple")
    parameter_set, parameters = _parameters(reader, None if reader.has("parameters") else "table-4.1-true")
    spec = ComparisonSpec(model=model, parameter_set=parameter_set, parameters=parameters,
                          points=reader.integer("points", 600, minimum=2))
    reader.finish()
    return spec


@dataclass(frozen=True)
class Scenario:
    """A validated scenario: one plant, one reference, several controllers compared on them.

    Attributes
    ----------
    name, description : str
    kind : {"simulation", "model-comparison"}
    thesis_case : int or None
        The thesis case (1, 2 or 3) it reproduces; selects the claims checked.
    plant, reference, simulation, noise, events, controllers, outputs, analysis
        The validated tables (``noise`` is ``None`` without a ``[noise]`` table).
    comparison : ComparisonSpec or None
        Only for ``kind = "model-comparison"``.
    source : str
        The file or built-in name it was read from.
    """

    name: str
    description: str
    kind: str
    thesis_case: int | None
    plant: PlantSpec
    reference: ReferenceSpec
    simulation: SimulationSpec
    noise: NoiseSpec | None
    events: tuple[EventSpec, ...]
    controllers: tuple[ControllerSpec, ...]
    outputs: OutputSpec
    analysis: AnalysisSpec
    comparison: ComparisonSpec | None
    source: str = field(default="", compare=False)

    def to_dict(self) -> dict:
        """The resolved scenario as plain data (TOML/JSON-ready); :func:`parse` reads it back."""
        head = {"name": self.name, "description": self.description, "kind": self.kind}
        if self.thesis_case is not None:
            head["thesis_case"] = self.thesis_case
        data = {"scenario": head, "plant": self.plant.to_dict(), "reference": self.reference.to_dict(),
                "simulation": self.simulation.to_dict()}
        if self.noise is not None:
            data["noise"] = self.noise.to_dict()
        if self.events:
            data["events"] = [event.to_dict() for event in self.events]
        if self.controllers:
            data["controllers"] = [controller.to_dict() for controller in self.controllers]
        if self.comparison is not None:
            data["comparison"] = self.comparison.to_dict()
        data["outputs"] = self.outputs.to_dict()
        data["analysis"] = self.analysis.to_dict()
        return data


@dataclass(frozen=True)
class Suite:
    """Several scenarios run together (e.g. ``thesis``), reported in one report."""

    name: str
    description: str
    scenarios: tuple[Scenario, ...]
    source: str = field(default="", compare=False)

    def to_dict(self) -> dict:
        return {"suite": {"name": self.name, "description": self.description},
                "scenarios": [scenario.to_dict() for scenario in self.scenarios]}


def _check_name(reader: Reader, key: str = "name") -> str:
    return reader.name(key, "a name")


def _check_workspace(plant: PlantSpec, reference: ReferenceSpec, reader: Reader) -> None:
    """The reference's ``x`` interval must be reachable by the constrained plant (away from full stretch)."""
    if plant.model != "sam-complex":
        low, _ = reference.x_span()
        if not low > 0:
            raise ConfigError(f"{reader.source}: reference: x must stay > 0 m for the RP model (d2 = 0 is singular), "
                              f"but the reference spans x down to {low} m")
        return
    constraint = sam.FixedHeightConstraint(L1=plant.R, L2=plant.R, Z=plant.Z, branch=plant.branch)
    span = reference.x_span()
    try:
        constraint.check(np.array([[0.0, span[0]], [0.0, span[1]], [0.0, 0.5 * (span[0] + span[1])]]))
    except ModelError as error:
        where = "reference.x_range" if reference.kind == "operator-force" else "reference.offset/amplitude"
        raise ConfigError(
            f"{reader.source}: plant.R, plant.Z: the workspace x in [{span[0]}, {span[1]}] m ({where}) is not "
            f"reachable by the plant (R = {plant.R} m, Z = {plant.Z} m): {error}") from None


def parse_scenario(data: Mapping, source: str) -> Scenario:
    """Validate parsed TOML data of one scenario into a :class:`Scenario`.

    Raises
    ------
    ConfigError
        Naming ``source``, the key path and what is expected.
    """
    root = Reader(data, "", source)
    head = root.table("scenario", required=True)
    name = _check_name(head)
    description = head.string("description", default="")
    kind = head.string("kind", SCENARIO_KINDS, default="simulation")
    thesis_case = head.raw("thesis_case", None)
    if thesis_case is not None and (isinstance(thesis_case, bool) or thesis_case not in (1, 2, 3)):
        raise head.error("thesis_case", "1, 2 or 3", thesis_case)
    head.raw("base", None)  # consumed by the loader
    head.finish()
    plant = _plant(root.table("plant", required=True))
    reference = _reference(root.table("reference", required=True), plant)
    if plant.robot is None:
        _check_workspace(plant, reference, root)
    simulation = _simulation(root.table("simulation"), plant.n_dof)
    noise = _noise(root.table("noise"), plant.n_dof)
    events = _events(root.tables("events"), simulation.duration, plant)
    controller_readers = root.tables("controllers")
    outputs = _outputs(root.table("outputs"))
    analysis = _analysis(root.table("analysis"))
    comparison_reader = root.table("comparison")
    if kind == "simulation":
        if not controller_readers:
            raise root.error("controllers", "at least one [[controllers]] table for a simulation scenario")
        if comparison_reader is not None:
            raise root.error("comparison", 'no [comparison] table unless scenario.kind = "model-comparison"')
        controllers = tuple(_controller(reader, plant) for reader in controller_readers)
        names = [controller.name for controller in controllers]
        duplicates = sorted({n for n in names if names.count(n) > 1})
        if duplicates:
            raise root.error("controllers", f"unique run names, but {duplicates} appear more than once", names)
        comparison = None
    else:
        for key, present in (("controllers", bool(controller_readers)), ("events", bool(events)),
                             ("noise", noise is not None)):
            if present:
                raise root.error(key, f'no {key} in a "model-comparison" scenario (it runs no controller)')
        if comparison_reader is None:
            raise root.error("comparison", 'a [comparison] table (model, parameter_set) for "model-comparison"')
        comparison = _comparison(comparison_reader)
        controllers = ()
    if kind == "model-comparison" and plant.robot is not None:
        raise root.error("scenario.kind", '"simulation" for a robot plant (the model comparison is the SAM\'s '
                                          'Figure 2.4)', kind)
    if analysis.best_fit and plant.robot is not None:
        raise root.error("analysis.best_fit", "false for a robot plant (the best fit is the SAM's case-1 analysis)",
                         True)
    if analysis.best_fit and not any(c.adaptation is not None for c in controllers):
        raise root.error("analysis.best_fit", "an adaptive controller to compare with the best fit (or best_fit = false)")
    root.finish()
    scenario = Scenario(name=name, description=description, kind=kind, thesis_case=thesis_case, plant=plant,
                        reference=reference, simulation=simulation, noise=noise, events=events,
                        controllers=controllers, outputs=outputs, analysis=analysis, comparison=comparison,
                        source=source)
    _check_memory(scenario, source)
    return scenario
