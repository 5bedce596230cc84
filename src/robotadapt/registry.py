"""Registries: the one place where a name a user writes meets the object it stands for.

A scenario file names its plant, its controllers' models, their kinds and laws, parameter
sets, reference kinds, claims and figure maps by string. The generic layers (``config``,
``study``, ``report``, ``commands``) look each name up here and never import the SAM (or any
other particular device) themselves: adding a plant, a model or an adaptation law is one
:meth:`Registry.add` line in this file, next to its siblings.

Each entry names its target as ``"package.module:attribute"`` and imports it on first use,
so reading the registry (``robotadapt list``, ``--help``, validating names in a scenario)
costs no JAX import. This module imports only the standard library and
:mod:`robotadapt.errors`.

Examples
--------
>>> from robotadapt.registry import CONTROLLER_KINDS
>>> "craig" in CONTROLLER_KINDS
True
>>> CONTROLLER_KINDS.entry("craig").meta["adaptive"]
True
>>> CONTROLLER_KINDS.entry("pid")
Traceback (most recent call last):
...
robotadapt.errors.ConfigError: unknown controller kind 'pid'; known: composite, computed_torque, concurrent_learning, consistent, craig, slotine_li, spong_ortega
"""

from __future__ import annotations

import importlib
from collections.abc import Iterator, Mapping
from dataclasses import dataclass, field
from types import MappingProxyType

from .errors import ConfigError


@dataclass(frozen=True)
class Entry:
    """One registered name.

    Attributes
    ----------
    name : str
        The name a user writes (in a scenario file, on the command line or in Python).
    target : str
        ``"package.module:attribute"`` of the object it stands for, imported by :meth:`load`.
    summary : str
        One line on what it is, for listings and generated documentation.
    meta : Mapping
        Facts the generic layers need without importing the target (e.g. ``adaptive``,
        ``coordinates``), declared here once.
    """

    name: str
    target: str
    summary: str = ""
    meta: Mapping = field(default_factory=lambda: MappingProxyType({}))

    def load(self):
        """Import and return the target object.

        Returns
        -------
        object
            The attribute named by :attr:`target`.
        """
        module, _, attribute = self.target.partition(":")
        value = importlib.import_module(module)
        for part in attribute.split("."):
            value = getattr(value, part)
        return value


class Registry:
    """Names of one kind (plants, controller kinds, ...), each mapped to a lazily imported target.

    Parameters
    ----------
    kind : str
        What the names are, as error messages say it (``"controller kind"``).
    """

    def __init__(self, kind: str):
        self.kind = kind
        self._entries: dict[str, Entry] = {}

    def add(self, name: str, target: str, summary: str = "", **meta) -> Entry:
        """Register ``name``; a second entry with the same name is a programming error.

        Parameters
        ----------
        name : str
            The user-facing name.
        target : str
            ``"package.module:attribute"`` of the object.
        summary : str
            One line on what it is.
        **meta
            Facts about the entry that callers read without importing the target.

        Returns
        -------
        Entry
        """
        if name in self._entries:
            raise ValueError(f"{self.kind} {name!r} is registered twice")
        if ":" not in target:
            raise ValueError(f"target {target!r} of {self.kind} {name!r} is not 'package.module:attribute'")
        entry = Entry(name, target, summary, MappingProxyType(dict(meta)))
        self._entries[name] = entry
        return entry

    def names(self, **meta) -> tuple[str, ...]:
        """Registered names in registration order, optionally only those whose meta matches.

        Parameters
        ----------
        **meta
            ``key=value`` pairs an entry's :attr:`Entry.meta` must have.

        Returns
        -------
        tuple of str

        Examples
        --------
        >>> from robotadapt.registry import CONTROLLER_KINDS
        >>> CONTROLLER_KINDS.names(adaptive=False)
        ('computed_torque',)
        """
        return tuple(name for name, entry in self._entries.items()
                     if all(entry.meta.get(key) == value for key, value in meta.items()))

    def entry(self, name: str) -> Entry:
        """The entry of ``name``.

        Raises
        ------
        ConfigError
            ``name`` is not registered; the message lists the known names.
        """
        try:
            return self._entries[name]
        except (KeyError, TypeError):
            known = ", ".join(sorted(self._entries))
            raise ConfigError(f"unknown {self.kind} {name!r}; known: {known}") from None

    def load(self, name: str):
        """Import and return the object registered as ``name`` (see :meth:`Entry.load`)."""
        return self.entry(name).load()

    def __contains__(self, name) -> bool:
        return name in self._entries

    def __iter__(self) -> Iterator[str]:
        return iter(self._entries)

    def __len__(self) -> int:
        return len(self._entries)

    def __repr__(self) -> str:
        return f"Registry({self.kind!r}: {', '.join(self._entries)})"


# --- controller kinds: one entry per control law ------------------------------------------
CONTROLLER_KINDS = Registry("controller kind")
"""Control laws a scenario's ``[controllers.NAME] kind`` may name; ``adaptive`` in meta, and ``sliding`` for
the laws with Slotine-Li's gains (``lambda``, ``kd``) and no ``psi``."""

CONTROLLER_KINDS.add("computed_torque", "robotadapt.control:ComputedTorque",
                     "computed torque with the model's M, V, G (thesis eq 3.11)", adaptive=False)
CONTROLLER_KINDS.add("spong_ortega", "robotadapt.control:SpongOrtegaAdaptive",
                     "Craig's adaptive law with the Spong-Ortega static-model modification (thesis ch. 3)",
                     adaptive=True)
CONTROLLER_KINDS.add("craig", "robotadapt.control:CraigAdaptive",
                     "Craig's adaptive computed torque (thesis eq 3.21-3.27)", adaptive=True)
CONTROLLER_KINDS.add("slotine_li", "robotadapt.control:SlotineLi",
                     "Slotine-Li passivity-based adaptive control", adaptive=True, sliding=True)

# --- newer adaptation laws ------------------------------------------------------------------
# Laws newer than the thesis (issue 13, docs/control.md "Newer adaptation laws"); all build on
# Slotine-Li's control (gains lambda_, kd) and read no acceleration.
CONTROLLER_KINDS.add("composite", "robotadapt.control:CompositeSlotineLi",
                     "composite adaptation: Slotine-Li plus a filtered prediction-error term (Slotine & Li 1989)",
                     adaptive=True, sliding=True)
CONTROLLER_KINDS.add("concurrent_learning", "robotadapt.control:ConcurrentLearning",
                     "concurrent learning on a stack of recorded filtered data (Chowdhary & Johnson 2010)",
                     adaptive=True, sliding=True)
CONTROLLER_KINDS.add("consistent", "robotadapt.control:ConsistentSlotineLi",
                     "physically consistent natural adaptation on the pseudo-inertia manifold (Lee, Kwon & Park 2018)",
                     adaptive=True, sliding=True, model="chain")

# --- parameter sets: named numbers a scenario's [plant] / model may start from -----------
PARAMETER_SETS = Registry("parameter set")
"""Named parameter mappings (``parameter_set = "..."``); ``device`` in meta names whose they are."""

PARAMETER_SETS.add("table-4.1-true", "robotadapt.sam:TABLE_4_1_TRUE",
                   "the SAM's true parameters, thesis Table 4.1", device="sam")
PARAMETER_SETS.add("table-4.1-estimated", "robotadapt.sam:TABLE_4_1_ESTIMATED",
                   "the SAM's initial estimates of cases 1-2, thesis Table 4.1", device="sam")
PARAMETER_SETS.add("table-4.2-estimated", "robotadapt.sam:TABLE_4_2_ESTIMATED",
                   "the SAM's computed-torque estimates, thesis Table 4.2", device="sam")

# --- claims and figure maps ---------------------------------------------------------------
CLAIMS = Registry("claims provider")
"""Who checks a published study's claims against a scenario's runs; ``plants`` in meta: the plant models it serves.

The target is called as ``provider(scenario, runs)`` and returns one dict per claim (the fields
of :class:`robotadapt.study.records.Claim`)."""

CLAIMS.add("olson-2003", "robotadapt.sam._claims:scenario_claims",
           "the thesis's claims of its Chapter 4 cases (Olson 2003)", plants=("sam-complex", "sam-simple"))

FIGURE_MAPS = Registry("figure map")
"""How the report numbers, captions and labels the figures of a published study; ``plants`` in meta.

The target has ``number(kind, case, adaptive)``, ``case(output)``, ``captions`` and
``parameter_units`` (see :mod:`robotadapt.report.writer`)."""

FIGURE_MAPS.add("olson-2003", "robotadapt.sam._figures:FIGURE_MAP",
                "the thesis's figure numbers and captions (Olson 2003)", plants=("sam-complex", "sam-simple"))

COMPARISON_MODELS = Registry("comparison model")
"""Models a ``model-comparison`` scenario's ``[comparison] model`` may name; called as ``build(scenario)``."""

COMPARISON_MODELS.add("sam-simple", "robotadapt.sam._figures:comparison_model",
                      "the SAM's simple RP model at the comparison's parameters (thesis Figure 2.4)")

PARAMETER_COMBINATIONS = Registry("parameter combinations")
"""What a controller model's estimates can identify, by ``ControllerSpec.model``.

The target is called as ``combinations(parameter_names)`` (``{combination: {parameter: weight}}``);
``payload`` in meta names the combination whose change is the payload-change estimate, and
``pose_coordinate`` the plant coordinate whose own inertia that combination also absorbs (its
change between the estimate's windows is reported as ``link_mass_pose_change_kg``). Models not
listed (a chain) identify each parameter alone, and their payload combination is the mass of
the payload's link."""

PARAMETER_COMBINATIONS.add("sam-simple", "robotadapt.sam._combinations:identifiable_combinations",
                           "eq 3.29's equal columns: Izz1+Iyy2+m1*Lc1^2 and m2+m3",
                           payload="m2+m3", pose_coordinate=1)
PARAMETER_COMBINATIONS.add("sam-simple-augmented", "robotadapt.sam._combinations:identifiable_combinations",
                           "eq 3.29's equal columns plus theta_g", payload="m2+m3", pose_coordinate=1)

# --- models ---------------------------------------------------------------------------------
PLANT_MODELS = Registry("plant model")
"""Plants a scenario's ``[plant] model`` may name; ``device`` and ``coordinates`` in meta.

A target describes the model to the scenario layer: its own ``[plant]`` keys (``options``,
a record of declared fields), its parameter sets (``read_parameters``), the workspace check
(``check_workspace``) and ``build``. A robot plant (``builtin``, ``urdf`` or ``dh``) needs no entry.
"""

PLANT_MODELS.add("sam-complex", "robotadapt.sam._spec:SAM_COMPLEX",
                 'the 3R SAM constrained to fixed height, the thesis\'s "true" plant', device="sam",
                 coordinates=("theta1", "x"), default=True)
PLANT_MODELS.add("sam-simple", "robotadapt.sam._spec:SAM_SIMPLE", "the SAM's RP model (thesis eq 3.28)",
                 device="sam", coordinates=("theta1", "x"), default=False)

CONTROLLER_MODELS = Registry("controller model")
"""Models a controller's ``model`` may name on a plant of the same ``device``; ``comparable``: usable in a
model comparison."""

CONTROLLER_MODELS.add("sam-simple", "robotadapt.sam._spec:SIMPLE_MODEL", "the SAM's simple model, eqs 3.28/3.29",
                      device="sam", comparable=True, default=True)
CONTROLLER_MODELS.add("sam-simple-augmented", "robotadapt.sam._spec:AUGMENTED_MODEL",
                      "the simple model plus the adaptive gravity column theta_g f_A(x)", device="sam",
                      comparable=False, default=False)

# --- reference kinds ------------------------------------------------------------------------
REFERENCE_KINDS = Registry("reference kind")
"""Desired trajectories a ``[reference] kind`` may name; ``device`` (``None``: any plant) in meta."""

REFERENCE_KINDS.add("operator-force", "robotadapt.sam._spec:OPERATOR_FORCE",
                    "the SAM handle-force admittance driven by operator pushes (thesis eqs 4.1-4.6)", device="sam")
REFERENCE_KINDS.add("sinusoids", "robotadapt.reference:sinusoids", "sums of sinusoids per coordinate",
                    device=None)
REFERENCE_KINDS.add("waypoints", "robotadapt.reference._polynomial:waypoints_for_run",
                    "piecewise quintic through waypoints, the last held", device=None)
REFERENCE_KINDS.add("task-space", "robotadapt.reference._task_space_kind:TASK_SPACE",
                    "Cartesian waypoints of the tool through the plant's inverse kinematics", device=None)

# --- symbolic and identification ----------------------------------------------------------
SYMBOLIC_MODELS = Registry("symbolic model")
"""Models ``robotadapt derive MODEL`` names (a built-in robot or a URDF needs no entry).

The target is called as ``equations(simplify=...)`` and returns the model's
:class:`robotadapt.dynamics.symbolic.SymbolicEquations`; ``base_model`` in meta names the
:data:`IDENTIFICATION_MODELS` entry whose base parameters ``derive MODEL --base`` prints."""

SYMBOLIC_MODELS.add("sam-simple", "robotadapt.sam._symbols:simple_equations",
                    "the SAM's RP controller model, eq 2.8/2.9", base_model="sam-simple-chain")
SYMBOLIC_MODELS.add("sam-complex", "robotadapt.sam._symbols:complex_equations",
                    'the SAM\'s unconstrained 3R model, Appendix A "Initial Results" (corrected)',
                    base_model="sam-complex")

IDENTIFICATION_MODELS = Registry("identification model")
"""Models ``robotadapt identify --model`` names besides the built-in robots.

The target is called as ``build(parameters)`` with the mapping of the :data:`PARAMETER_SETS`
entry ``parameter_set`` in meta (the nominal values) and returns the model. Optional meta, each
a ``"package.module:attribute"`` loaded by :func:`load_hook`: ``symbols``, the
``{chain constant: symbol}`` mapping the base parameters of the model's chain (the model, or
its ``base``) are printed in; ``snippet``, ``snippet(result, log, model_name, parameter_set)``
-> the scenario lines that give a controller model the fitted values (or None); ``mismatch``,
``mismatch(log, out) -> str``, the ``--mismatch`` study. ``aliases`` in meta: the log column
names of the model's coordinates, accepted besides its coordinate names."""

_SAM_LOG_COLUMNS = ("theta1", "x")
IDENTIFICATION_MODELS.add(
    "sam-simple", "robotadapt.sam:simple_parameter_model",
    "the SAM's RP controller model in the lumped parameters P of eq 3.28 (nominal Table 4.2)",
    parameter_set="table-4.2-estimated", aliases=_SAM_LOG_COLUMNS,
    snippet="robotadapt.sam._mismatch:nominal_snippet", mismatch="robotadapt.sam._mismatch:write_mismatch_study")
IDENTIFICATION_MODELS.add(
    "sam-simple-augmented", "robotadapt.sam._mismatch:augmented_nominal_model",
    "the same plus the gravity column theta_g f_A(x) of the augmented controller model",
    parameter_set="table-4.2-estimated", aliases=_SAM_LOG_COLUMNS, snippet="robotadapt.sam._mismatch:nominal_snippet")
IDENTIFICATION_MODELS.add(
    "sam-complex", "robotadapt.sam:complex_model",
    "the constrained 3R SAM in (theta1, x), standard parameters of its chain (nominal Table 4.1 true)",
    parameter_set="table-4.1-true", aliases=_SAM_LOG_COLUMNS, symbols="robotadapt.sam._symbols:COMPLEX_SYMBOLS")
IDENTIFICATION_MODELS.add(
    "sam-simple-chain", "robotadapt.sam:simple_chain",
    "the SAM's RP model as a chain of standard inertial parameters (nominal Table 4.2)",
    parameter_set="table-4.2-estimated", aliases=_SAM_LOG_COLUMNS, symbols="robotadapt.sam._symbols:SIMPLE_SYMBOLS")


def load_hook(entry: Entry, key: str):
    """The object that ``entry.meta[key]`` names as ``"package.module:attribute"``, or None without one.

    Examples
    --------
    >>> from robotadapt.registry import IDENTIFICATION_MODELS, load_hook
    >>> load_hook(IDENTIFICATION_MODELS.entry("sam-simple"), "symbols") is None
    True
    """
    target = entry.meta.get(key)
    return None if target is None else Entry(f"{entry.name} {key}", target).load()

# --- study kinds: scenario kinds that run something other than controllers on one plant ---
STUDY_KINDS = Registry("study kind")
"""What ``[scenario] kind`` may name besides ``"simulation"`` (one set of controllers on one plant).

Each target (in a module that imports no JAX: reading a scenario file must not need it) has
``table`` (the scenario file's table of its options, e.g. ``"comparison"``), ``fields`` (a
record of :func:`robotadapt.config._fields.declared` fields: validated, documented and in the
JSON Schema like every other table), ``tables`` (which of ``"controllers"``, ``"events"``,
``"noise"`` it accepts) and ``runner`` (``"package.module:function"``, imported when it runs:
``run(scenario, reference, *, progress, step, total, log) -> ScenarioOutput``), and optionally
``custom`` and ``read_custom(reader, values, plant)`` (the fields it reads itself, and their values), ``run_count(scenario)``
(progress steps, default 1) and ``memory_bytes(scenario)``. The runner hands the report its
results as :class:`robotadapt.study.sections.StudySection` records in
``extras["sections"]`` and a ``metrics.json`` summary in ``extras["summary"]``
(``docs/architecture.md``, study kinds).
"""

STUDY_KINDS.add("model-comparison", "robotadapt.config.schema:MODEL_COMPARISON",
                "a simpler model's M, V, G against the plant's along the reference (thesis Figure 2.4)")

# --- mismatch study (issue 12, helper H4) ---------------------------------------------------
STUDY_KINDS.add("mismatch", "robotadapt.sam._mismatch_kind:MISMATCH",
                "the SAM's simple model identified from the 3R plant's open- and closed-loop data, and the "
                "residual force on x that no parameter of it absorbs (the thesis's model mismatch)")

# --- noise-robustness study (issue 13) ------------------------------------------------------
STUDY_KINDS.add("noise-robustness", "robotadapt.config._noise_study:NOISE_ROBUSTNESS",
                "adaptive laws under force-transducer and encoder noise: tracking, drift, payload estimate, "
                "roughness (Monte Carlo)")

# --- simulation backends ------------------------------------------------------------------
BACKENDS = Registry("simulation backend")
"""Where :func:`robotadapt.sim.simulate` runs its loop: each target has the signature of
``robotadapt.sim.simulate._simulate_structured``. The default (``backend=None``) is
:func:`robotadapt.sim.backend.choose_backend`'s: native where a C compiler is found, JAX otherwise."""

BACKENDS.add("jax", "robotadapt.sim.simulate:_simulate_structured",
             "the loop as one compiled JAX scan (differentiable, vmap-able)")
BACKENDS.add("native", "robotadapt.native._simulate:simulate_structured",
             "the same loop emitted as C99 and run in one foreign call per run (robotadapt.native)")
