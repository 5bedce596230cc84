"""The report layer: matplotlib figures and the HTML/Markdown report of a study.

This is the only part of robotadapt that imports matplotlib (the ``report`` extra); it
draws on the Agg canvas and never touches pyplot's global state.

* :func:`write_report` -- figures (PNG and SVG), ``report.html`` and ``report.md`` from a
  list of :class:`~robotadapt.study.records.ScenarioOutput`.
* :func:`model_comparison_series` -- the data of thesis Figure 2.4, for
  ``ScenarioOutput.extras["model_comparison"]`` (computed by the study,
  :mod:`robotadapt.study.comparison`; re-exported here).
* :func:`figure_map` -- the figure map (numbers, captions, units) of a scenario's
  publication, looked up in :data:`robotadapt.registry.FIGURE_MAPS`.
* :func:`run_dynamic_terms`, :func:`run_cartesian_paths`, :func:`terms_along` -- the data
  behind the per-run figures, as plain arrays; :func:`error_envelope` -- the error overlay's
  running maximum (of :func:`robotadapt.sim.metrics.cartesian_error` and the joint errors);
* :func:`final_estimates`, :func:`final_window` -- a run's final estimate: the mean over its
  last ``analysis.payload_window`` seconds, not the last sample.

The data functions (:mod:`robotadapt.report.data`) need no matplotlib: the names of
:mod:`robotadapt.report.writer` (which imports it) load on first use.
"""

from .. import _jax  # noqa: F401 -- JAX's 64-bit mode on before any array (robotadapt._jax)
from .data import (
    ENVELOPE_WIDTH_S,
    LINE_POINTS,
    MODEL_COMPARISON_KEYS,
    TERM_POINTS,
    error_envelope,
    final_estimates,
    final_window,
    model_comparison_series,
    run_cartesian_paths,
    run_dynamic_terms,
    sample_indices,
    terms_along,
)

_WRITER_NAMES = ("FIGURE_KINDS", "VERDICTS", "VERDICT_MEANINGS", "figure_map", "parameter_unit", "write_report")


def __getattr__(name):
    if name in _WRITER_NAMES:
        from . import writer

        return getattr(writer, name)
    raise AttributeError(f"module 'robotadapt.report' has no attribute {name!r}")


__all__ = [
    "ENVELOPE_WIDTH_S", "LINE_POINTS", "MODEL_COMPARISON_KEYS", "TERM_POINTS", "error_envelope",
    "final_estimates", "final_window", "model_comparison_series", "run_cartesian_paths", "run_dynamic_terms",
    "sample_indices", "terms_along", *_WRITER_NAMES,
]
