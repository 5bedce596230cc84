"""``robotadapt run SCENARIO --out DIR``: run a scenario or suite and write its results.

``SCENARIO`` is a built-in name (``robotadapt list``) or a TOML file (``robotadapt show NAME``
prints a complete one to start from).
Into ``DIR`` go the resolved scenario (``scenario.toml``), the time series of every run
(``timeseries/<scenario>/<run>.csv`` and ``.nc``), the report (``report.html``,
``report.md``, ``figures/``) and, written last, ``metrics.json``. What an earlier run wrote
into ``DIR`` is removed first; other files stay. Exit status: 0 when
every run completed, 1 when a simulation failed (its reason is on stderr and in
``metrics.json``), 2 for bad input (an invalid scenario or option, an output directory that
cannot be written), 3 for an internal error, 130 when interrupted.
"""

from __future__ import annotations

import sys
import time
from pathlib import Path

from ..errors import ConfigError
from . import _exit


def load(source, overrides=None):
    """The validated and resolved scenario or suite of ``source``.

    :func:`robotadapt.config.load` reads and validates; :func:`robotadapt.study.build.resolve`
    then does the physics a file implies (designed gains, the nominal gravity parameter, the
    workspace check), so an impossible scenario is refused before anything runs, and ``show``
    prints what ``run`` will simulate. Imported when a command runs, not when the command
    line starts: building imports JAX, which ``robotadapt --help`` and ``list`` do not need.
    """
    from ..config import load as load_scenario
    from ..study.build import resolve

    return resolve(load_scenario(source, overrides))


def add_override_options(parser) -> None:
    """``--duration``, ``--set KEY=VALUE`` and ``--set-file FILE`` (shared by ``run`` and ``show``)."""
    parser.add_argument("--duration", type=float, metavar="SECONDS",
                        help="override simulation.duration (s) of the scenario (of every scenario of a suite); "
                             "it must stay a whole number of sample periods and after every event")
    parser.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE",
                        help="override any key of the scenario before validation, e.g. --set plant.gravity=balanced "
                             "or --set 'controllers[2].adaptation.gamma=[1e4, 1e4, 1e5, 1e5]' (VALUE in TOML "
                             "syntax; repeatable; applies to every scenario of a suite)")
    parser.add_argument("--set-file", dest="set_files", action="append", default=[], metavar="FILE",
                        help="apply the [overrides] table of FILE first (e.g. the best.toml that robotadapt tune "
                             "writes); --set then overrides it; repeatable")


def overrides_of(args) -> dict:
    """The overrides given on the command line as ``{key path: value}``."""
    from ..config import parse_override, read_override_file

    overrides = {}
    for path in args.set_files:  # e.g. robotadapt tune's best.toml, before --set
        overrides.update(read_override_file(path))
    overrides.update(parse_override(text) for text in args.overrides)
    if args.duration is not None:
        overrides["simulation.duration"] = args.duration
    return overrides


def add_backend_option(parser) -> None:
    """``--backend native|jax`` (shared by ``run`` and ``sweep``; choices from :data:`robotadapt.registry.BACKENDS`)."""
    from ..registry import BACKENDS

    parser.add_argument("--backend", choices=BACKENDS.names(), default=None,
                        help="where the closed loop runs: native (generated C, fastest) or jax (default: native "
                             "where a C compiler is found, jax otherwise; the summary on stdout says which and why)")


def announce_backend(backend, quiet: bool) -> None:
    """Print the one line saying which simulation backends ran and why, with the summary of a finished command.

    On stdout, where the summary goes (stderr is the progress bar's and the errors'), after the
    work (:func:`robotadapt.sim.backend.describe_backend`: the backends the runs used, e.g. JAX
    for online references): a command that stops on bad input prints its one error line and
    nothing else; nothing when ``quiet``.
    """
    if not quiet:
        from ..sim.backend import describe_backend

        print(describe_backend(backend), flush=True)


def register(subparsers) -> None:
    """Add the ``run`` subcommand to ``subparsers``."""
    parser = subparsers.add_parser(
        "run",
        help="run a scenario (built-in name or TOML file) and write metrics, time series and the report",
        description=__doc__.split("\n\n", 1)[1].replace("``", "'"),
    )
    parser.add_argument("scenario", metavar="SCENARIO",
                        help="a built-in scenario or suite name (see `robotadapt list`), or a path to a TOML file")
    parser.add_argument("--out", required=True, metavar="DIR",
                        help="output directory (created if missing; the files an earlier run wrote there are "
                             "removed first, other files stay)")
    add_override_options(parser)
    parser.add_argument("--no-report", dest="report", action="store_const", const=False, default=None,
                        help="skip the figures and report.html/report.md (faster); metrics and time series are "
                             "still written")
    parser.add_argument("--no-progress", dest="progress", action="store_false",
                        help="do not draw the progress bar on stderr")
    parser.add_argument("--quiet", action="store_true",
                        help="print nothing on success (errors and failures still go to stderr)")
    add_backend_option(parser)
    parser.set_defaults(handler=run)


class ProgressBar:
    """A text progress bar on a stream: redrawn in place on a terminal, one line per step otherwise."""

    def __init__(self, stream=None, width: int = 28):
        self.stream = sys.stderr if stream is None else stream
        self.width = width
        self.started = time.perf_counter()
        self.interactive = hasattr(stream, "isatty") and stream.isatty()

    def __call__(self, done: int, total: int, label: str) -> None:
        filled = int(round(self.width * done / max(total, 1)))
        elapsed = time.perf_counter() - self.started
        line = (f"[{'#' * filled}{'-' * (self.width - filled)}] {done}/{total} "
                f"{int(elapsed) // 60:02d}:{int(elapsed) % 60:02d} {label}")
        if self.interactive:
            self.stream.write("\r\033[K" + line + ("\n" if done >= total else ""))
        else:
            self.stream.write(line + "\n")
        self.stream.flush()


def run(args) -> int:
    """Run ``args.scenario`` into ``args.out``; returns the exit status."""
    from ..pipeline import run_to_directory

    from ..sim.backend import forget_backends_used, set_default_backend
    from ..sim.cache import enable_compilation_cache

    enable_compilation_cache()            # before building: references and metrics compile JAX programs too
    config = load(args.scenario, overrides_of(args))
    set_default_backend(args.backend)     # the study's simulate() calls use it
    forget_backends_used()                # the summary names what this command's runs used
    progress = ProgressBar() if args.progress and not args.quiet else None

    def log(line: str) -> None:
        if not args.quiet:
            print(line, file=sys.stderr if progress is not None else sys.stdout, flush=True)

    try:
        summary = run_to_directory(config, args.out, progress=progress, log=log, report=args.report)
    except OSError as error:
        raise ConfigError(f"cannot write the results into {args.out!r}: {error.strerror or error}") from None
    for note in summary.notes:
        print(f"robotadapt run: note: {note}", file=sys.stderr)
    if not summary.ok:
        for failure in summary.failures:
            print(f"robotadapt run: error: run failed: {failure}", file=sys.stderr)
        print(f"robotadapt run: {len(summary.failures)} run(s) failed; see {args.out}/metrics.json", file=sys.stderr)
        return _exit.SIMULATION_FAILED
    announce_backend(args.backend, args.quiet)
    if not args.quiet:
        print(f"wrote {len(summary.files)} files to {args.out} (metrics: {args.out}/metrics.json)")
        report = Path(args.out) / "report.html"
        if report in summary.files:
            print(f"report: {report} (Markdown: {report.with_suffix('.md')})")
    return _exit.OK
