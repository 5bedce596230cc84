"""Tuning: find a controller's gains for the best tracking under stated constraints (issue 10).

``robotadapt tune SCENARIO --controller NAME --out DIR`` (``docs/tuning.md``) and
:func:`tune` in Python:

1. **Baseline**: the scenario's computed-torque controllers, once; their max Cartesian error
   and torque roughness are the scales of the ratios and of the roughness constraint.
2. **Global stage** (:func:`~robotadapt.tune._global.global_stage`): ``budget`` points of a
   scrambled Sobol sequence over the free numbers (log-uniform for gains) run as a sweep
   (vectorised chunks, Dask with a client, resumable), every row with the tuner's objective
   (:class:`Objective`).
3. **Local stage** (:mod:`robotadapt.tune._local`): from the best feasible global points,
   L-BFGS-B on a smooth surrogate (soft maximum of the error plus squared constraint excesses)
   whose gradient with respect to the log of the free numbers comes from forward-mode JAX
   autodiff through the whole simulated run (on the simulator's scalar layout).
4. **Outputs**: ``points.parquet``/``.csv`` (every evaluated point, the sweep's columns),
   ``best.toml`` (a scenario file: ``base`` plus ``[overrides]``), ``tune.json``,
   ``search.json`` (the search record, :mod:`robotadapt.tune._record`), ``pareto.png`` and
   ``timeseries.png``.

Public names: :func:`tune`, :class:`TuneResult`, :class:`Constraints`, :class:`Space`,
:class:`Free`, :func:`parse_free`, :func:`default_space`, :class:`Objective`,
:class:`Evaluator`, :func:`load_tune_file`, :func:`shipped_search` (the shipped search records),
:func:`robotadapt.config.read_override_file` (reads ``best.toml``).

The names are imported on first use (:func:`robotadapt._lazy.lazy_namespace`): importing the
package, or reading a search record with :func:`shipped_search`, does not import JAX.
"""

from .._lazy import lazy_namespace

_EXPORTS = {
    "load_tune_file": "_file",
    **dict.fromkeys(("Evaluator", "refine"), "_local"),
    **dict.fromkeys(("Objective", "ObjectiveFactory"), "_objective"),
    **dict.fromkeys(("Free", "Space", "default_space", "parse_free"), "_space"),
    **dict.fromkeys(("DEFAULT_BUDGET", "Constraints", "TuneResult", "tune"), "_tune"),
    **dict.fromkeys(("search_record", "shipped_search"), "_record"),
}
"""Public name -> the private module of this package that defines it."""

__all__ = sorted(_EXPORTS)

__getattr__, __dir__ = lazy_namespace(__name__, globals(), _EXPORTS)
