"""Studies: scenarios built, run and measured, their records and the claims checked against them.

The modules, one job each (the names below are importable from :mod:`robotadapt.study`):

* :mod:`~robotadapt.study.build` -- specs to objects (plant, reference, schedule, controllers, options);
* :mod:`~robotadapt.study.run` -- :func:`run_scenario` (every controller of a scenario, or the
  model comparison), the claims of the plant's study;
* :mod:`~robotadapt.study.metrics` -- :class:`RunMetrics`, the one implementation of a run's
  metrics for ``run`` and ``sweep`` (:func:`run_metrics`, :func:`best_fit`, payload and
  identifiable combinations);
* :mod:`~robotadapt.study.comparison` -- the model comparison's data;
* :mod:`~robotadapt.study.output` -- ``metrics.json``, time series, the output log;
* :mod:`~robotadapt.study.records` -- the plain records a run hands to the report.

The study never imports :mod:`robotadapt.report`; :func:`robotadapt.pipeline.run_to_directory`
runs a study and writes its report. Names other than the records load on first use (:pep:`562`).
"""

import importlib

from .. import _jax  # noqa: F401 -- JAX's 64-bit mode on before any array (robotadapt._jax)
from .records import Claim, RunRecord, ScenarioOutput

_EXPORTS = {
    **dict.fromkeys(("build_controller", "build_controller_model", "build_plant", "build_reference",
                     "build_run_options", "build_schedule", "event_descriptions", "payload_link",
                     "robot_controller_model"), "build"),
    **dict.fromkeys(("run_scenario", "scenario_claims", "scenario_run_count"), "run"),
    **dict.fromkeys(("RunMetrics", "baseline_comparison", "best_fit", "combine", "final_estimates", "final_window",
                     "flatten_metrics", "identifiable_combinations", "link_mass_pose_change", "metrics_for", "payload_weights",
                     "run_metrics"), "metrics"),
    **dict.fromkeys(("model_comparison_series", "sample_indices", "terms_along"), "comparison"),
    **dict.fromkeys(("OUTPUT_LOG", "OutputLog", "claim_dict", "scenario_metrics", "write_json", "write_timeseries"),
                    "output"),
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


__all__ = ["Claim", "RunRecord", "ScenarioOutput", *sorted(_EXPORTS)]
