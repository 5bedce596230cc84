"""Scenario files: a typed schema, TOML loading and validation, and the built-in thesis scenarios.

* :func:`load` -- a built-in name (:func:`builtin_names`) or a TOML path -> :class:`Scenario`
  or :class:`Suite`, validated before anything runs; :func:`loads` from text.
* :func:`to_toml` -- the resolved scenario as TOML (what ``robotadapt show`` prints); it
  loads back to an equal scenario.
* :func:`parse_override` / :func:`apply_overrides` -- ``key.path=value`` overrides (the CLI's
  ``--set``, ``--duration``).

The format is documented with an annotated example in ``docs/scenarios.md``.

The names are imported on first use (:pep:`562`): the schema imports JAX, and
``robotadapt list`` reads :mod:`robotadapt.config._catalog` without it.
"""

import importlib

_EXPORTS = {
    **dict.fromkeys(("BUILTIN_DIR", "apply_overrides", "builtin_names", "expand", "file_kind", "load", "loads",
                     "locate", "merge", "parse", "parse_override", "read_toml", "to_toml"), "loading"),
    **dict.fromkeys(("CONTROLLER_KINDS", "CONTROLLER_MODELS", "PARAMETER_SETS", "PLANT_MODELS", "REFERENCE_KINDS",
                     "AdaptationSpec", "AnalysisSpec", "ComparisonSpec", "ControllerSpec", "EventSpec", "GainSpec",
                     "NoiseSpec", "OutputSpec", "PlantSpec", "Push", "ReferenceSpec", "Scenario", "SimulationSpec",
                     "Suite", "controller_parameter_names", "parse_scenario"), "schema"),
}
"""Public name -> the submodule that defines it."""


def __getattr__(name):
    if name not in _EXPORTS:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    value = getattr(importlib.import_module(f"{__name__}.{_EXPORTS[name]}"), name)
    globals()[name] = value
    return value


def __dir__():
    return sorted({*globals(), *_EXPORTS})


__all__ = [
    "BUILTIN_DIR", "CONTROLLER_KINDS", "CONTROLLER_MODELS", "PARAMETER_SETS", "PLANT_MODELS", "REFERENCE_KINDS",
    "AdaptationSpec", "AnalysisSpec", "ComparisonSpec", "ControllerSpec", "EventSpec", "GainSpec", "NoiseSpec",
    "OutputSpec", "PlantSpec", "Push", "ReferenceSpec", "Scenario", "SimulationSpec", "Suite", "apply_overrides",
    "builtin_names", "controller_parameter_names", "expand", "file_kind", "load", "loads", "locate", "merge", "parse", "parse_override",
    "parse_scenario", "read_toml", "to_toml",
]
