"""The report layer: matplotlib figures and the HTML/Markdown report of a study.

This is the only part of robotadapt that imports matplotlib (the ``report`` extra); it
draws on the Agg canvas and never touches pyplot's global state.

* :func:`write_report` -- figures (PNG and SVG), ``report.html`` and ``report.md`` from a
  list of :class:`~robotadapt.study.records.ScenarioOutput`.
* :func:`model_comparison_series` -- the data of thesis Figure 2.4, for
  ``ScenarioOutput.extras["model_comparison"]``.
* :func:`run_dynamic_terms`, :func:`run_cartesian_paths`, :func:`terms_along` -- the data
  behind the per-run figures, as plain arrays.
"""

from .data import (
    LINE_POINTS,
    MODEL_COMPARISON_KEYS,
    TERM_POINTS,
    model_comparison_series,
    run_cartesian_paths,
    run_dynamic_terms,
    sample_indices,
    terms_along,
)
from .writer import THESIS_CAPTIONS, parameter_unit, thesis_case, thesis_figure_number, write_report

__all__ = [
    "LINE_POINTS", "MODEL_COMPARISON_KEYS", "TERM_POINTS", "THESIS_CAPTIONS", "model_comparison_series",
    "parameter_unit", "run_cartesian_paths", "run_dynamic_terms", "sample_indices", "terms_along",
    "thesis_case", "thesis_figure_number", "write_report",
]
