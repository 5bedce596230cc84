"""The SAM's own scenario records: what ``[plant]``, a controller's ``model`` and ``[reference]`` mean for the SAM.

The generic scenario layer (:mod:`robotadapt.config`) knows plants, controller models and
reference kinds only by their registry entries (:mod:`robotadapt.registry`); the entries of
the SAM point here:

* :data:`SAM_COMPLEX`, :data:`SAM_SIMPLE` -- the plant models: their extra ``[plant]`` keys
  (:class:`PlantGeometry`: ``R``, ``Z``, ``branch``, ``g``), their parameter sets and the
  check that the reference's workspace is reachable (:func:`check_workspace`, done when the
  scenario is built, not when it is read);
* :data:`SIMPLE_MODEL`, :data:`AUGMENTED_MODEL` -- the controller models of eqs 3.28/3.29,
  the latter with the gravity column ``theta_g f_A(x)`` whose nominal ``theta_g`` is
  computed when the controller is built (:meth:`ControllerModel.gravity_nominal`);
* :data:`OPERATOR_FORCE` -- the handle-force admittance reference (thesis eqs 4.1-4.6) and
  its fields (:class:`OperatorForceFields`), defaulting to the thesis's push pattern.

Examples
--------
>>> SAM_COMPLEX.coordinates, SAM_COMPLEX.default_parameter_set
(('theta1', 'x'), 'table-4.1-true')
>>> AUGMENTED_MODEL.parameter_names
('Izz1+Iyy2', 'm1*Lc1^2', 'm2', 'm3', 'theta_g')
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping
from dataclasses import dataclass
from types import MappingProxyType

import numpy as np

from ..config._fields import declared
from ..errors import ConfigError, ModelError
from ._data import SAM_WORKSPACE, THESIS_FORCE_GAIN, THESIS_PUSHES, THESIS_START
from ..reference._names import PUSH_SHAPES
from ._data import (BRANCHES, G_DEFAULT, OPTIONAL_PARAMETERS, R_DEFAULT, REQUIRED_PARAMETERS,
                    SIMPLE_PARAMETER_NAMES, Z_DEFAULT, resolve_parameters)
from ._data import COORDINATES, GRAVITY_PARAMETER_NAME as GRAVITY_PARAMETER
PUSH_FORCE_COMPONENTS = 2
"""A push's peak handle force ``(f_x, f_y)`` (N)."""


@dataclass(frozen=True)
class PlantGeometry:
    """The SAM's own ``[plant]`` keys (besides ``model``, the parameters and ``gravity``)."""

    R: float = declared(R_DEFAULT, "number", "link length L1 = L2 of the 3R model (an assumption: the thesis "
                                             "gives none)", unit="m", positive=True)
    Z: float = declared(Z_DEFAULT, "number", "depth of the hand below the shoulder axis", unit="m", positive=True)
    branch: str = declared("elbow_up", "string", "elbow branch of the 3R arm's inverse kinematics",
                           choices=tuple(BRANCHES))
    g: float = declared(G_DEFAULT, "number", "gravitational acceleration of the as-derived plant", unit="m/s^2",
                        nonnegative=True)


def _parameter_sets():
    from ..registry import PARAMETER_SETS

    return PARAMETER_SETS.names(device="sam")


def read_parameters(reader, default_set: str | None):
    """``parameter_set`` (a named set) and ``parameters`` (overrides of it, or without it a complete set).

    ``default_set`` applies when neither key is given. Returns ``(name or None, mapping of every SAM
    parameter)``, the optional inertias filled with 0.
    """
    from ..registry import PARAMETER_SETS

    default = None if reader.has("parameters") else default_set
    name = reader.string("parameter_set", _parameter_sets(), default=default)
    inline = reader.table("parameters")
    values = dict(PARAMETER_SETS.load(name)) if name is not None else {}
    if inline is not None:
        for key in list(inline.data):
            values[key] = inline.number(key, unit="SI")
        inline.finish()
    try:
        resolved = resolve_parameters(values)
    except ModelError as error:
        key = "parameters" if inline is not None else "parameter_set"
        raise ConfigError(f"{reader.source}: {reader.key_path(key)}: {error}") from None
    order = REQUIRED_PARAMETERS + OPTIONAL_PARAMETERS
    return name, MappingProxyType({key: float(resolved[key]) for key in order})


def x_span(reference) -> tuple[float, float]:
    """The interval of ``x`` (m) a reference is meant to stay in: the admittance's ``x_range`` (or its start),
    a sinusoid's offset +- the sum of its amplitudes, a waypoint path's extremes.

    Examples
    --------
    >>> from types import SimpleNamespace
    >>> x_span(SimpleNamespace(kind="sinusoids", amplitude=((0.1, 0.2), (0.0, 0.1)), offset=(0.0, 1.0)))
    (0.7, 1.3)
    """
    if reference.kind == "operator-force":
        return tuple(reference.x_range) if reference.x_range is not None else (reference.start[1],) * 2
    if reference.kind == "waypoints":
        xs = [row[1] for row in reference.waypoint_q]
        return (min(xs), max(xs))
    amplitude = float(np.abs(np.asarray(reference.amplitude))[:, 1].sum())
    return (reference.offset[1] - amplitude, reference.offset[1] + amplitude)


def check_workspace(plant, reference, source: str) -> None:
    """The reference's ``x`` interval must be reachable by the plant (away from the stretched arm).

    The RP model needs ``x > 0`` (``d2 = 0`` is singular); the constrained 3R arm needs every
    ``x`` of the span inside its reach at depth ``Z`` (:meth:`FixedHeightConstraint.check`).

    Raises
    ------
    ConfigError
        Naming ``plant.R, plant.Z`` and the reference keys.
    """
    span = x_span(reference)
    if plant.model != "sam-complex":
        if not span[0] > 0:
            raise ConfigError(f"{source}: reference: x must stay > 0 m for the RP model (d2 = 0 is singular), "
                              f"but the reference spans x down to {span[0]} m")
        return
    from ._models import FixedHeightConstraint

    constraint = FixedHeightConstraint(L1=plant.R, L2=plant.R, Z=plant.Z, branch=plant.branch)
    try:
        constraint.check(np.array([[0.0, span[0]], [0.0, span[1]], [0.0, 0.5 * (span[0] + span[1])]]))
    except ModelError as error:
        where = "reference.x_range" if reference.kind == "operator-force" else "reference.offset/amplitude"
        raise ConfigError(
            f"{source}: plant.R, plant.Z: the workspace x in [{span[0]}, {span[1]}] m ({where}) is not "
            f"reachable by the plant (R = {plant.R} m, Z = {plant.Z} m): {error}") from None


@dataclass(frozen=True)
class PlantModel:
    """A SAM plant model as the scenario layer sees it (the target of a ``PLANT_MODELS`` entry)."""

    name: str
    default_parameter_set: str = "table-4.1-true"
    coordinates: tuple = COORDINATES
    options: type = PlantGeometry

    read_parameters = staticmethod(read_parameters)
    check_workspace = staticmethod(check_workspace)

    @staticmethod
    def payload_mass(parameters: Mapping[str, float]) -> float:
        """The payload before the first event: the hand mass ``m3`` (kg)."""
        return float(parameters["m3"])

    def build(self, spec):
        """The plant model of a :class:`~robotadapt.config.PlantSpec` (balanced: ``g = 0``)."""
        from ._models import complex_model, simple_chain

        params = dict(spec.parameters)
        if self.name == "sam-complex":
            return complex_model(params, R=spec.R, Z=spec.Z, branch=spec.branch, g=spec.effective_g)
        return simple_chain(params, L2=spec.Z, g=spec.effective_g)


SAM_COMPLEX = PlantModel("sam-complex")
"""The 3R SAM constrained to fixed height, in ``(theta1, x)``: the thesis's "true" plant."""
SAM_SIMPLE = PlantModel("sam-simple")
"""The RP model as a plant."""


@dataclass(frozen=True)
class ControllerModel:
    """A SAM controller model (the target of a ``CONTROLLER_MODELS`` entry)."""

    name: str
    augmented: bool = False
    default_parameter_set: str = "table-4.2-estimated"

    read_parameters = staticmethod(read_parameters)

    @property
    def parameter_names(self) -> tuple[str, ...]:
        """Its parameter vector's names (eq 3.28's ``P``, plus ``theta_g`` when augmented)."""
        return tuple(SIMPLE_PARAMETER_NAMES) + ((GRAVITY_PARAMETER,) if self.augmented else ())

    def check_gravity_nominal(self, reader, value) -> None:
        """Only the augmented model has a gravity term to give a nominal ``theta_g`` for."""
        if value is not None and not self.augmented:
            raise reader.error("gravity_nominal", f'no gravity_nominal for model "{self.name}" (it has no gravity '
                                                  f'term); use model = "sam-simple-augmented"', value)

    def gravity_nominal(self, spec, plant) -> float | None:
        """The nominal ``theta_g`` (kg m): as given, else ``m1 Lc1 + m2 (R - Lc2)`` of the controller's parameters
        on the plant's geometry when its designer assumes gravity (``as-derived``), else 0; ``None`` unaugmented."""
        if not self.augmented:
            return None
        if spec.gravity_nominal is not None:
            return spec.gravity_nominal
        if spec.gravity != "as-derived":
            return 0.0
        from ._gravity import sam_gravity_parameter

        return sam_gravity_parameter(spec.parameters, plant.R, plant.Z, plant.branch)

    def build(self, spec, plant, gravity_nominal):
        """The controller's model: eq 3.28's simple model, or it plus the gravity column."""
        from ._gravity import augmented_simple_model
        from ._models import simple_parameter_model

        params = dict(spec.parameters)
        if not self.augmented:
            return simple_parameter_model(params, L2=plant.Z, g=plant.g)
        return augmented_simple_model(params, gravity_nominal=gravity_nominal, R=plant.R, Z=plant.Z,
                                      branch=plant.branch, g=plant.g)


SIMPLE_MODEL = ControllerModel("sam-simple")
"""Eq 3.28/3.29: the RP model's four lumped parameters."""
AUGMENTED_MODEL = ControllerModel("sam-simple-augmented", augmented=True)
"""The simple model plus the adaptive gravity column ``theta_g f_A(x)``."""


def _push_patterns() -> dict:
    """Named push patterns a file may give as ``pushes = "<name>"`` (the first is the default)."""
    from ..config.schema import Push

    return {"thesis": tuple(Push(float(s), float(d), (float(f[0]), float(f[1]))) for s, d, f in THESIS_PUSHES)}


def cycle_pushes(pushes, duration: float, cycles: int) -> tuple:
    """The pushes of ``cycles`` cycles of ``duration`` (s): odd cycles the given pushes, even ones their
    time-reversed negation (a push ``(s, d, f)`` becomes ``(T - s - d, d, -f)`` within the cycle).

    A push's bell is symmetric in time, so an even cycle's force is ``-F(T - t)``: the
    admittance's radial motion ``x' = -k_f f_y`` retraces the odd cycle's path back to its
    start.

    Examples
    --------
    >>> from robotadapt.config.schema import Push
    >>> [(p.start, p.force) for p in cycle_pushes([Push(0.5, 2.5, (20.0, -30.0))], 10.0, 2)]
    [(0.5, (20.0, -30.0)), (17.0, (-20.0, 30.0))]
    """
    from ..config.schema import Push

    result = []
    for cycle in range(cycles):
        offset = cycle * duration
        for push in pushes:
            if cycle % 2 == 0:
                result.append(Push(offset + push.start, push.duration, tuple(push.force)))
            else:
                result.append(Push(offset + duration - push.start - push.duration, push.duration,
                                   tuple(-f for f in push.force)))
    return tuple(result)


@dataclass(frozen=True)
class OperatorForceFields:
    """The fields of ``kind = "operator-force"``: the handle-force admittance of thesis eqs 4.1-4.6."""

    pushes: tuple = declared((), "custom", 'the pushes: "thesis" (the thesis pattern) or an array of tables '
                                          '[[reference.pushes]] with start (s), duration (s), force [f_x, f_y] (N)',
                             default_text='"thesis"', type_text='"thesis" or array of tables', schema={"anyOf": [{"enum": ["thesis"]}, {"type": "array"}]})
    shape: str = declared("minimum_jerk", "string", "shape of each push", choices=PUSH_SHAPES)
    k_f: float = declared(THESIS_FORCE_GAIN, "number", "admittance gain: hand speed per newton", unit="m/(N s)",
                          positive=True)
    start: tuple = declared(THESIS_START, "numbers", "start pose [theta1, x]", unit="rad, m", length=2,
                            scalar_ok=False)
    x_range: tuple | None = declared(SAM_WORKSPACE, "numbers", "workspace [x_min, x_max] the admittance keeps the "
                                                                "hand in (and the run's declared workspace)",
                                     unit="m", length=2, scalar_ok=False)
    filter_bandwidth: float | None = declared(None, "number", "optional force low-pass", unit="rad/s", positive=True)
    admittance_mass: float | None = declared(None, "number", "optional mass-damper admittance", unit="kg",
                                             positive=True)


@dataclass(frozen=True)
class OperatorForce:
    """The operator-force reference kind (the target of its ``REFERENCE_KINDS`` entry)."""

    fields: type = OperatorForceFields
    coordinates: tuple = COORDINATES
    force_components: int = PUSH_FORCE_COMPONENTS

    push_patterns = staticmethod(_push_patterns)

    @staticmethod
    def _profile(spec):
        from ..reference import push_pattern

        return push_pattern([(p.start, p.duration, list(p.force)) for p in spec.pushes], shape=spec.shape)

    def build(self, spec, simulation, plant=None):
        """The admittance trajectory of a :class:`~robotadapt.config.ReferenceSpec` (the hand's task map, not ``plant``'s)."""
        from ._push import sam_admittance

        return sam_admittance(self._profile(spec), duration=simulation.duration, dt=simulation.dt, k_f=spec.k_f,
                              q0=list(spec.start), x_range=spec.x_range, filter_bandwidth=spec.filter_bandwidth,
                              admittance_mass=spec.admittance_mass)

    def build_online(self, spec, simulation, transducer=None, filter=None):
        """The same admittance generated inside the loop from a transducer's readings (a ``[transducer]`` scenario)."""
        from ._push import sam_online_admittance

        return sam_online_admittance(self._profile(spec), duration=simulation.duration, dt=simulation.dt,
                                     transducer=transducer, filter=filter, k_f=spec.k_f, q0=list(spec.start),
                                     x_range=spec.x_range, filter_bandwidth=spec.filter_bandwidth,
                                     admittance_mass=spec.admittance_mass)


    @staticmethod
    def cycled(spec, duration: float, cycles: int):
        """The options of ``cycles`` push cycles of ``duration`` (s) each (:func:`cycle_pushes`): the hand
        retraces its path every second cycle, so a long run repeats the same motion (the
        ``noise-robustness`` study's drift runs)."""
        return dataclasses.replace(spec, pushes=cycle_pushes(spec.pushes, duration, cycles))


OPERATOR_FORCE = OperatorForce()
"""The SAM's operator-force reference."""

