"""Building a scenario's objects: validated specs in, plant, reference, controllers and options out.

This is where the physics of a scenario file happens: :mod:`robotadapt.config` only reads and
validates what is written; :func:`resolve` designs the gains of a specification, fills in the
default ``psi`` (checking the SPR condition), derives the nominal gravity parameter of a
gravity-augmented model and checks that the reference's workspace is reachable by the plant,
each error a :class:`~robotadapt.errors.ConfigError` naming the file and key; the ``build_*``
functions make the objects :mod:`robotadapt.study.run` runs. Plant models, controller
models and reference kinds are reached through :mod:`robotadapt.registry`.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from .. import registry
from ..config import Scenario, Suite
from ..config._laws import NEWER_KINDS, consistent_bodies, is_sliding
from ..control import (AdaptationLaw, CompositeSlotineLi, ComputedTorque, ConcurrentLearning, CraigAdaptive, SlotineLi,
                       SpongOrtegaAdaptive)
from ..control.consistent import ConsistentSlotineLi
from ..control.gains import design_pd_gains, require_spr
from ..errors import ConfigError, ModelError
from ..model.chain import Chain
from ..model.linear import LinearParameterModel
from ..reference import sinusoids
from ..reference._polynomial import waypoints_for_run
from ..reference._transducer_kind import online_reference
from ..sim import MeasurementNoise, SensorOptions, Workspace, payload_schedule
from ..sim.events import ParameterSchedule


def resolve_gains(gains, n: int, where: str):
    """``gains`` with ``kp``, ``kv`` designed from their specification (:func:`~robotadapt.control.design_pd_gains`).

    Gains by value (or Slotine-Li's) are returned as they are. ``kp``/``kv`` given beside a
    specification must agree with it (relative 1e-6).

    Parameters
    ----------
    gains : robotadapt.config.GainSpec
    n : int
        Coordinates.
    where : str
        ``"<file>: controllers[i].gains"`` for messages.

    Raises
    ------
    ConfigError
        An inconsistent or invalid specification, or given gains that disagree with it.

    Examples
    --------
    >>> from robotadapt.config import GainSpec
    >>> designed = resolve_gains(GainSpec(damping_ratio=1.0, natural_frequency=2.0), 2, "demo: gains")
    >>> designed.kp, designed.kv
    ((4.0, 4.0), (4.0, 4.0))
    """
    design = dict(gains.design)
    if not any(key in design for key in ("damping_ratio", "settling_time", "natural_frequency",
                                         "natural_frequency_hz")):
        return gains
    try:
        designed = design_pd_gains(**design, n_joints=n)
    except ConfigError as error:
        raise ConfigError(f"{where}: {error}") from None
    if gains.kp is not None:
        for name, given, implied in (("kp", gains.kp, designed.kp), ("kv", gains.kv, designed.kv)):
            if not np.allclose(given, implied, rtol=1e-6, atol=0.0):
                raise ConfigError(f"{where}.{name}: expected the value the specification {design} gives, "
                                  f"{[round(float(v), 6) for v in implied]} (or drop one of them), got an array "
                                  f"{list(given)!r}")
    return replace(gains, kp=tuple(float(v) for v in designed.kp), kv=tuple(float(v) for v in designed.kv))


def resolve_controller(scenario: Scenario, spec, index: int | None = None):
    """A controller spec with everything derived filled in: designed gains, ``psi`` (default ``kv / 2``, SPR
    checked) and the nominal gravity parameter of a gravity-augmented model.

    ``index`` (default: its position in ``scenario.controllers``) names it in messages.
    Resolving a resolved spec returns an equal spec.
    """
    index = scenario.controllers.index(spec) if index is None else index
    where = f"{scenario.source}: controllers[{index}]"
    plant = scenario.plant
    gains = resolve_gains(spec.gains, plant.n_dof, f"{where}.gains")
    adaptation = spec.adaptation
    if adaptation is not None and not is_sliding(spec.kind):
        psi = tuple(v / 2.0 for v in gains.kv) if adaptation.psi is None else adaptation.psi
        try:
            require_spr(gains.kp, gains.kv, psi, joint_names=plant.coordinate_names)
        except ConfigError as error:
            raise ConfigError(f"{where}.adaptation.psi: {error}") from None
        adaptation = replace(adaptation, psi=psi)
    gravity_nominal = spec.gravity_nominal
    if spec.robot is None:
        gravity_nominal = registry.CONTROLLER_MODELS.load(spec.model).gravity_nominal(spec, plant)
    return replace(spec, gains=gains, adaptation=adaptation, gravity_nominal=gravity_nominal)


def resolve(config: Scenario | Suite) -> Scenario | Suite:
    """The scenario (or every scenario of a suite) with its physics resolved, as ``robotadapt show`` prints it.

    Checks that the reference's workspace is reachable by a registered plant model (its
    ``check_workspace``) and resolves every controller (:func:`resolve_controller`). The
    result loads back from its TOML to an equal, already resolved scenario.

    Raises
    ------
    ConfigError
        Naming the file and the key (``plant.R, plant.Z``, ``controllers[i].gains.kp``...).

    Examples
    --------
    >>> from robotadapt import config
    >>> scenario = resolve(config.load("thesis-case3"))
    >>> [round(v, 3) for v in scenario.controllers[0].gains.kp]
    [36.28, 36.28]
    """
    if isinstance(config, Suite):
        return replace(config, scenarios=tuple(resolve(scenario) for scenario in config.scenarios))
    if config.plant.robot is None:
        handler = registry.PLANT_MODELS.load(config.plant.model)
        handler.check_workspace(config.plant, config.reference, config.source)
    controllers = tuple(resolve_controller(config, spec, index) for index, spec in enumerate(config.controllers))
    return replace(config, controllers=controllers)


def build_plant(scenario: Scenario):
    """The plant model at its initial parameters (balanced: simulated with ``g = 0``).

    A robot plant (``builtin``, ``urdf``, ``dh``) is its :class:`~robotadapt.Chain`.
    """
    spec = scenario.plant
    if spec.robot is not None:
        return spec.chain()
    return registry.PLANT_MODELS.load(spec.model).build(spec)


def build_reference(scenario: Scenario):
    """The desired trajectory, sampled at ``simulation.dt`` over ``simulation.duration``."""
    spec, simulation = scenario.reference, scenario.simulation
    if spec.kind == "waypoints":
        return waypoints_for_run(np.asarray(spec.waypoint_times), np.asarray(spec.waypoint_q),
                                 None if spec.waypoint_qd is None else np.asarray(spec.waypoint_qd),
                                 None if spec.waypoint_qdd is None else np.asarray(spec.waypoint_qdd),
                                 duration=simulation.duration, dt=simulation.dt)
    if spec.kind == "sinusoids":
        return sinusoids(np.asarray(spec.amplitude), np.asarray(spec.frequency), np.asarray(spec.phase),
                         np.asarray(spec.offset), duration=simulation.duration, dt=simulation.dt)
    if scenario.transducer is not None:
        return online_reference(spec, simulation, *scenario.transducer.build(simulation.dt))
    return registry.REFERENCE_KINDS.load(spec.kind).build(spec, simulation, build_plant(scenario))


def payload_link(scenario: Scenario, event) -> int:
    """Index of the plant link a robot plant's payload ``event`` attaches to (default the last link)."""
    return -1 if event.link is None else scenario.plant.link_names.index(event.link)


def true_payload_change(scenario: Scenario) -> float | None:
    """The payload-mass change (kg) of a registered plant's first payload event, ``None`` without one.

    The mass before it is the plant model's ``payload_mass`` (the SAM's hand mass ``m3``); a
    robot plant's payload is a body of its own, so its change is the event's mass.

    Examples
    --------
    >>> from robotadapt import config
    >>> true_payload_change(config.load("thesis-case3")), true_payload_change(config.load("thesis-case2"))
    (215.0, None)
    """
    events = [event for event in scenario.events if event.kind == "payload" and event.mass is not None]
    if not events:
        return None
    if scenario.plant.robot is not None:
        return float(events[0].mass)
    before = registry.PLANT_MODELS.load(scenario.plant.model).payload_mass(scenario.plant.parameters)
    return float(events[0].mass) - float(before)


def build_schedule(scenario: Scenario, plant) -> ParameterSchedule | None:
    """The plant's parameter schedule of the payload events, or ``None`` without events.

    The SAM's payload is its hand mass ``m3`` (the last link's mass); a robot plant's payload
    body is attached to the event's link (:func:`~robotadapt.sim.events.payload_schedule`
    with ``attach``).
    """
    if not scenario.events:
        return None
    if scenario.plant.robot is None:
        return payload_schedule(plant, [(event.time, event.mass) for event in scenario.events])
    return payload_schedule(plant, [(event.time, event.mass, event.com, event.inertia, payload_link(scenario, event))
                                    for event in scenario.events], attach=True)


def has_workspace(scenario: Scenario) -> bool:
    """Whether a scenario's runs have a declared workspace (its reference's ``x_range``; :func:`build_run_options`)."""
    return scenario.reference.x_range is not None


def build_run_options(scenario: Scenario) -> dict:
    """The scenario's keyword arguments of :func:`~robotadapt.sim.simulate` beyond models and reference.

    Returns
    -------
    dict
        ``noise`` (:class:`MeasurementNoise` or ``None``), ``sensor`` (:class:`SensorOptions`),
        ``torque_limit`` (array, N or N m, or ``None``), ``divergence_bound``, ``seed`` and
        ``workspace``: the reference's declared ``x_range`` as a :class:`~robotadapt.sim.Workspace`
        on ``x`` (``theta1`` unbounded), or ``None`` without one. The workspace records the
        first exit and the time outside (``metrics.json``'s ``"workspace"``) and lets the run go
        on, unless ``simulation.stop_on_workspace_exit`` is set: the thesis's own runs dip
        below ``x_min`` in their transients.
    """
    noise, simulation = scenario.noise, scenario.simulation
    x_range = scenario.reference.x_range
    workspace = None if not has_workspace(scenario) else Workspace(
        [-np.inf, x_range[0]], [np.inf, x_range[1]], stop=simulation.stop_on_workspace_exit)
    return {"noise": None if noise is None else MeasurementNoise(np.asarray(noise.q_std), np.asarray(noise.qd_std),
                                                                 np.asarray(noise.q_quantum)),
            "sensor": SensorOptions(simulation.acceleration, simulation.acceleration_time_constant),
            "torque_limit": None if simulation.torque_limit is None else np.asarray(simulation.torque_limit),
            "divergence_bound": simulation.divergence_bound,
            "seed": 0 if noise is None else noise.seed,
            "workspace": workspace}


def event_descriptions(scenario: Scenario) -> list[tuple[float, str]]:
    """``(time, "payload 10 -> 225 kg")`` for each event (robot plants: ``"payload 0 -> 3 kg on ee_link"``)."""
    if scenario.plant.robot is not None:
        described, mass = [], 0.0
        for event in scenario.events:
            link = scenario.plant.link_names[payload_link(scenario, event)]
            described.append((event.time, f"payload {mass:g} -> {event.mass:g} kg on {link}"))
            mass = event.mass
        return described
    described, mass = [], registry.PLANT_MODELS.load(scenario.plant.model).payload_mass(scenario.plant.parameters)
    for event in scenario.events:
        described.append((event.time, f"payload {mass:g} -> {event.mass:g} kg"))
        mass = event.mass
    return described


def build_controller_model(scenario: Scenario, spec):
    """The controller's own model: the registered model's ``build`` (the SAM's simple model, or it plus the
    gravity column with its nominal parameter resolved).

    A robot model is its chain; an adaptive one with ``adaptation.adapt`` is the chain's
    :class:`~robotadapt.model.linear.LinearParameterModel` of the chosen parameters (the
    others fixed at their nominal values).
    """
    plant = scenario.plant
    if spec.robot is not None:
        return robot_controller_model(spec.chain(), spec.parameter_names)
    handler = registry.CONTROLLER_MODELS.load(spec.model)
    return handler.build(spec, plant, handler.gravity_nominal(spec, plant))


def robot_controller_model(chain, names):
    """``chain`` itself when ``names`` are all its parameters, else the model adapting only ``names``.

    The :class:`~robotadapt.model.linear.LinearParameterModel` maps the chosen parameters
    ``p`` into the chain's ``pi = S p + pi_0``: ``S`` selects their entries, ``pi_0`` holds the
    others' nominal values, so at its nominal ``p`` it is the chain.

    Examples
    --------
    >>> import robotadapt as ra
    >>> arm = ra.robots.robot("planar_2r")
    >>> model = robot_controller_model(arm, ("m_link2", "m_tool"))
    >>> model.parameter_names, [float(v) for v in model.parameters]
    (('m_link2', 'm_tool'), [1.0, 0.0])
    """
    names = tuple(names)
    if names == tuple(chain.parameter_names):
        return chain
    every = list(chain.parameter_names)
    nominal = np.asarray(chain.parameters, dtype=float)
    chosen = [every.index(name) for name in names]
    selection = np.zeros((nominal.size, len(chosen)))
    selection[chosen, np.arange(len(chosen))] = 1.0
    offset = nominal.copy()
    offset[chosen] = 0.0
    return LinearParameterModel(chain, names, nominal[chosen], selection, offset)


def build_law(kind: str, model, gains, adaptation, law, options):
    """The controller of a newer kind from its resolved specs (``gains``, ``adaptation``, ``options``) and ``law``.

    Parameters
    ----------
    kind : {"composite", "concurrent_learning", "consistent"}
    model : AbstractModel
        The controller's model (a :class:`~robotadapt.Chain` for ``consistent``).
    gains : GainSpec
        ``lambda_`` and ``kd``.
    adaptation : AdaptationSpec
    law : AdaptationLaw
        The law of ``adaptation`` (unused by ``consistent``, whose law is per body).
    options : CompositeOptions, ConcurrentOptions or None

    Returns
    -------
    AbstractAdaptiveController
    """
    initial = None if adaptation.initial_estimate is None else np.asarray(adaptation.initial_estimate)
    lambda_, kd = np.asarray(gains.lambda_), np.asarray(gains.kd)
    if kind == "consistent":
        if not isinstance(model, Chain):
            raise ModelError("kind = \"consistent\" needs a chain model (model = \"plant\" or a robot table) with "
                             "every parameter of its links adapted; this controller's model is a "
                             f"{type(model).__name__}")
        bounded = any(np.isfinite(adaptation.lower)) or any(np.isfinite(adaptation.upper))
        if bounded or adaptation.sigma or adaptation.e_modification or adaptation.sigma_radius:
            raise ModelError("kind = \"consistent\" keeps its estimates physical by construction: give it no "
                             "adaptation bounds, sigma, e_modification or sigma_radius")
        bodies, body_gains = consistent_bodies(adaptation.gamma, len(model.links))
        return ConsistentSlotineLi(model, lambda_, kd, np.asarray(body_gains), bodies=bodies,
                                   dead_zone=adaptation.dead_zone, initial_estimate=initial,
                                   regressor_signals=adaptation.regressor_signals)
    law_class = CompositeSlotineLi if kind == "composite" else ConcurrentLearning
    return law_class(model, lambda_, kd, law, initial_estimate=initial, regressor_signals=adaptation.regressor_signals,
                     **options.keywords())


def build_controller(scenario: Scenario, spec):
    """The controller of a :class:`~robotadapt.config.ControllerSpec` (resolved first, :func:`resolve_controller`)."""
    spec = resolve_controller(scenario, spec) if spec in scenario.controllers else spec
    model = build_controller_model(scenario, spec)
    gains, adaptation = spec.gains, spec.adaptation
    if spec.kind == "computed_torque":
        return ComputedTorque(model, np.asarray(gains.kp), np.asarray(gains.kv))
    law = AdaptationLaw(np.asarray(adaptation.gamma), lower=np.asarray(adaptation.lower),
                        upper=np.asarray(adaptation.upper), sigma=adaptation.sigma, dead_zone=adaptation.dead_zone,
                        e_modification=adaptation.e_modification, sigma_radius=adaptation.sigma_radius)
    if spec.kind in NEWER_KINDS:
        return build_law(spec.kind, model, gains, adaptation, law, spec.options)
    initial = None if adaptation.initial_estimate is None else np.asarray(adaptation.initial_estimate)
    if spec.kind == "slotine_li":
        return SlotineLi(model, np.asarray(gains.lambda_), np.asarray(gains.kd), law, initial_estimate=initial,
                         regressor_signals=adaptation.regressor_signals)
    law_class = SpongOrtegaAdaptive if spec.kind == "spong_ortega" else CraigAdaptive
    return law_class(model, np.asarray(gains.kp), np.asarray(gains.kv), np.asarray(adaptation.psi), law,
                     initial_estimate=initial, regressor_signals=adaptation.regressor_signals)
