"""The SAM lift-assist device of the thesis (Olson 2003), in one package.

Everything particular to the thesis's device lives here, and the generic layers (``config``,
``study``, ``report``, ``dynamics``, ``commands``) reach it only through the entries of
:mod:`robotadapt.registry`:

* ``_data`` -- numbers and names without JAX: defaults, Tables 4.1/4.2, coordinates, the
  thesis's push pattern and workspace;
* ``_models`` -- the simple RP chain, the complex 3R chain and its fixed-height constraint;
* ``_gravity`` -- the constrained plant's gravity basis and the augmented simple model;
* ``_push`` -- the hand's task map, the push profile and the admittance of the thesis runs;
* ``_spec`` -- the SAM's own scenario-file records (plant geometry, models, operator force);
* ``_claims``, ``_figures``, ``_combinations`` -- the thesis's claims, figure map and
  identifiable parameter combinations, for the report;
* ``_symbols``, ``_mismatch`` -- the symbolic models and the mismatch identification study.

The names below are imported on first use (:pep:`562`), so reading the tables (scenario
validation) costs no JAX import and the symbolic part no sympy import until it is used.

Examples
--------
>>> from robotadapt import sam
>>> sam.TABLE_4_1_TRUE["m2"], sam.COORDINATES
(67.7, ('theta1', 'x'))
>>> sam.complex_model.__module__
'robotadapt.sam._models'
"""

from .._lazy import lazy_namespace

_EXPORTS = {
    **dict.fromkeys(("BRANCHES", "COORDINATES", "G_DEFAULT", "GRAVITY_PARAMETER_NAME", "OPTIONAL_PARAMETERS",
                     "R_DEFAULT", "REQUIRED_PARAMETERS", "SAM_WORKSPACE", "SIMPLE_PARAMETER_NAMES",
                     "TABLE_4_1_ESTIMATED", "TABLE_4_1_TRUE", "TABLE_4_2_ESTIMATED", "THESIS_DURATION",
                     "THESIS_FORCE_GAIN", "THESIS_PUSHES", "THESIS_START", "Z_DEFAULT", "resolve_parameters"), "_data"),
    **dict.fromkeys(("FixedHeightConstraint", "complex_chain", "complex_joint_mvg", "complex_model", "complex_mvg",
                     "simple_chain", "simple_mvg", "simple_parameter_model", "simple_parameters",
                     "simple_regressor"), "_models"),
    **dict.fromkeys(("augmented_simple_model", "plant_gravity_parameter", "sam_gravity_basis", "sam_gravity_parameter"),
                    "_gravity"),
    **dict.fromkeys(("sam_admittance", "sam_online_admittance", "sam_task_map", "thesis_push_profile",
                     "thesis_trajectory"), "_push"),
    **dict.fromkeys(("check_workspace", "x_span"), "_spec"),
    **dict.fromkeys(("factor_verdict", "run_note", "scenario_claims", "trend_verdict", "value_verdict"), "_claims"),
    **dict.fromkeys(("FIGURE_MAP", "PARAMETER_UNITS", "THESIS_CAPTIONS", "comparison_model", "thesis_case",
                     "thesis_figure_number"), "_figures"),
    "identifiable_combinations": "_combinations",
    **dict.fromkeys(("COMPLEX_SYMBOLS", "PAYLOAD_INERTIA_SYMBOLS", "SIMPLE_SYMBOLS", "complex_equations",
                     "simple_equations"), "_symbols"),
    **dict.fromkeys(("MismatchStudy", "augmented_nominal_model", "mismatch_sections", "mismatch_study", "open_loop_data",
                     "open_loop_log", "run_mismatch_study"), "_mismatch"),
}
"""Public name -> the private module of this package that defines it."""

__all__ = sorted(_EXPORTS)


__getattr__, __dir__ = lazy_namespace(__name__, globals(), _EXPORTS)
