"""``run -> write``: a scenario or suite run and its files written, report included.

The only module that uses both :mod:`robotadapt.study` (running, metrics, ``metrics.json``)
and :mod:`robotadapt.report` (figures, ``report.html``, ``report.md``): the study never
imports the report, and the report only reads the study's records.

:func:`run_to_directory` writes, atomically, the resolved scenario (``scenario.toml``), the
time series of every run (``timeseries/<scenario>/<run>.csv`` and ``.nc``), the report (when
:mod:`robotadapt.report` is available) and, last, ``metrics.json``.

Failure policy (``docs/scenarios.md``): a run whose simulation stops early (divergence,
non-finite state, unreachable pose) is recorded in ``metrics.json`` with ``"status":
"failed"``, the reason and the failure time, and writes no time series; the scenario's
and the file's top-level ``"status"`` are then ``"failed"``. Any other error (an invalid
scenario, a bug, a full disk) stops the run before ``metrics.json`` is written, and stale
``metrics.json`` files in the output directory are deleted first, so an output directory
with a ``metrics.json`` whose status is ``"completed"`` is always complete.

Stale outputs: every file a run writes is logged (:class:`~robotadapt.study.output.OutputLog`,
``DIR/.robotadapt-outputs``) before it is written; the next run into the directory first
deletes everything the log lists (and leftover ``*.partial`` temporaries of
:mod:`robotadapt._io`), so the directory holds only this run's results beside files the
toolkit did not write.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

from ._io import write_text_atomic
from .config import Scenario, Suite, to_toml
from .study.build import resolve
from .study.output import OutputLog, scenario_metrics, write_json, write_timeseries
from .study.run import Progress, run_scenario, scenario_run_count


@dataclass
class RunSummary:
    """What :func:`run_to_directory` did: outputs, files written, failed runs and notes."""

    outputs: list = field(default_factory=list)
    files: list = field(default_factory=list)
    failures: list = field(default_factory=list)
    notes: list = field(default_factory=list)

    @property
    def ok(self) -> bool:
        return not self.failures


def run_to_directory(config: Scenario | Suite, out_dir, *, progress: Progress | None = None,
                     log: Callable[[str], None] | None = None, report: bool | None = None) -> RunSummary:
    """Run a scenario or a suite and write its files into ``out_dir`` (layout in ``docs/scenarios.md``).

    Parameters
    ----------
    config : Scenario or Suite
    out_dir : path-like
        Created if missing. Every file an earlier run wrote there (logged by
        :class:`~robotadapt.study.output.OutputLog`), stale ``metrics.json``/``report.*`` files and leftover
        ``*.partial`` temporaries are removed first; other files stay.
    progress : callable, optional
        ``progress(done, total, label)``.
    log : callable, optional
        Receives one line per finished run and notes (e.g. a skipped report).
    report : bool, optional
        Override ``outputs.report`` (``False`` skips the figures and report files).

    Returns
    -------
    RunSummary
        ``failures`` lists ``"scenario/run: reason"`` for every failed run.
    """
    config = resolve(config)  # what scenario.toml records is what runs (idempotent)
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    suite = isinstance(config, Suite)
    scenarios = config.scenarios if suite else (config,)
    outputs = OutputLog(out_dir)
    outputs.clear_previous([Path("figures")] + [Path("timeseries", s.name) for s in scenarios]
                           + ([Path(s.name) for s in scenarios] if suite else []))
    for scenario in scenarios:
        (out_dir / scenario.name / "metrics.json").unlink(missing_ok=True)
    summary = RunSummary()
    total, step = scenario_run_count(config), 0
    documents = {}
    for scenario in scenarios:
        output = run_scenario(scenario, progress=progress, step=step, total=total, log=log)
        step += scenario_run_count(scenario)
        summary.outputs.append(output)
        home = out_dir / scenario.name if suite else out_dir
        resolved = home / "scenario.toml"
        outputs.record(resolved)
        write_text_atomic(resolved, to_toml(scenario))
        summary.files.append(resolved)
        summary.files += write_timeseries(output, scenario.outputs.timeseries, out_dir / "timeseries",
                                           outputs.record)
        document = scenario_metrics(output)
        summary.failures += [f"{scenario.name}/{name}: {entry['error']}" for name, entry in document["runs"].items()
                             if entry["status"] != "completed"]
        documents[scenario.name] = document
        if suite:
            outputs.record(home / "metrics.json")
            write_json(home / "metrics.json", document)
            summary.files.append(home / "metrics.json")
    wants_report = any(s.outputs.report for s in scenarios) if report is None else report
    if wants_report:
        try:
            from .report import write_report
        except ImportError as error:
            note = f"report skipped: robotadapt.report is not available ({error}); install the 'report' extra"
            summary.notes.append(note)
            if log:
                log(note)
        else:
            summary.files += write_report(summary.outputs, out_dir, record=outputs.record)
    if suite:
        status = "failed" if any(d["status"] != "completed" for d in documents.values()) else "completed"
        top = {"scenario": config.name, "kind": "suite", "status": status, "scenarios": documents}
        if status == "failed":
            top["failed_runs"] = summary.failures
    else:
        top = documents[config.name]
    outputs.record(out_dir / "metrics.json")
    write_json(out_dir / "metrics.json", top)
    summary.files.append(out_dir / "metrics.json")
    return summary
