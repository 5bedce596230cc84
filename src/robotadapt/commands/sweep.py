"""``robotadapt sweep FILE --out DIR``: run a parameter sweep and write one table row per run.

``FILE`` is a sweep file: a base scenario plus axes of values (TOML: a ``[sweep]`` table naming
the ``base``, an ``[axes]`` table of key paths and values; ``python -m pydoc
robotadapt.sweep.spec`` shows the format).
Into ``DIR`` go ``manifest.json``, one part file per chunk (``chunks/chunk-00042.parquet``)
and, at the end, ``sweep.parquet`` and ``sweep.csv``: the run's inputs and the metrics of
``robotadapt run`` (plus ``timeseries/run-000042.csv`` with ``timeseries = true``). Chunks
run on this machine by default; ``--workers N`` starts a local Dask cluster of N worker
processes, ``--scheduler ADDRESS`` uses an existing one. Started again with the same ``--out``,
an interrupted sweep runs only the chunks that are missing. Exit status:
0 when every run completed, 1 when some run failed or had invalid values (listed on stderr),
2 for bad input (an invalid sweep file or option, an output path that is a file, the
``sweep`` extra not installed), 3 for an internal error, 130 when interrupted.
"""

from __future__ import annotations

import argparse
import contextlib
import importlib
import logging
import sys
from pathlib import Path

from ..errors import ConfigError
from . import _exit
from .run import add_backend_option, announce_backend

SWEEP_EXTRA_MODULES = ("pandas", "pyarrow", "tqdm")
"""Modules of the ``sweep`` extra every sweep needs (Dask's ``distributed`` only with --workers/--scheduler)."""
INSTALL_SWEEP_EXTRA = "install the 'sweep' extra: pip install 'robotadapt[sweep]'"


def _count(minimum: int):
    """An argparse type: an integer >= ``minimum``."""
    def parse(text: str) -> int:
        try:
            value = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"expected an integer >= {minimum}, got {text!r}") from None
        if value < minimum:
            raise argparse.ArgumentTypeError(f"expected an integer >= {minimum}, got {value}")
        return value
    parse.__name__ = f"integer >= {minimum}"
    return parse


def register(subparsers) -> None:
    """Add the ``sweep`` subcommand to ``subparsers``."""
    parser = subparsers.add_parser(
        "sweep",
        help="run a parameter sweep (a base scenario plus axes of values) into a Parquet/CSV table",
        description=__doc__.split("\n\n", 1)[1].replace("``", "'"),
    )
    parser.add_argument("sweep", metavar="FILE", help="the sweep file (TOML)")
    parser.add_argument("--out", required=True, metavar="DIR",
                        help="output directory; an interrupted sweep resumes from what is there")
    where = parser.add_mutually_exclusive_group()
    where.add_argument("--workers", type=_count(1), metavar="N",
                       help="start a local Dask cluster of N worker processes and run the chunks on it")
    where.add_argument("--scheduler", metavar="ADDRESS",
                       help="run the chunks on an existing Dask cluster, e.g. tcp://10.0.0.5:8786")
    parser.add_argument("--retries", type=_count(0), default=3, metavar="K",
                        help="times a chunk whose task raised is rerun on the cluster (default 3)")
    parser.add_argument("--restart", action="store_true",
                        help="delete the results of a previous, different sweep in --out and run everything "
                             "(without it, --out holding another sweep's results is an error)")
    parser.add_argument("--max-runs", type=_count(1), default=None, metavar="N",
                        help="refuse a sweep of more than N runs (default $ROBOTADAPT_MAX_SWEEP_RUNS or 1000000)")
    parser.add_argument("--no-progress", dest="progress", action="store_false",
                        help="do not draw the progress bar on stderr")
    parser.add_argument("--quiet", action="store_true", help="print nothing on success")
    add_backend_option(parser)
    parser.set_defaults(handler=handle)


@contextlib.contextmanager
def _client(args):
    if args.workers is None and args.scheduler is None:
        yield None
        return
    try:
        from distributed import Client, LocalCluster
    except ImportError as error:
        raise ConfigError(f"--workers and --scheduler need Dask distributed; {INSTALL_SWEEP_EXTRA} ({error})") from None
    if args.scheduler is not None:
        try:
            client = Client(args.scheduler)
        except (OSError, ValueError) as error:
            raise ConfigError(f"--scheduler {args.scheduler!r}: cannot connect to a Dask scheduler there: "
                              f"{error}; check the address (e.g. tcp://10.0.0.5:8786)") from None
        with client:
            yield client
        return
    # The cluster is ours and ends with the sweep: its workers' shutdown chatter (heartbeats to a
    # scheduler that has just closed) is not news; lost chunks and failures are reported by the sweep.
    with LocalCluster(n_workers=args.workers, threads_per_worker=1, processes=True, dashboard_address=None,
                      silence_logs=logging.CRITICAL) as cluster:
        with Client(cluster) as client:
            yield client


def _progress_bar(enabled):
    if not enabled:
        return None, (lambda: None)
    from tqdm import tqdm

    bar = tqdm(total=0, unit="chunk", desc="sweep", file=sys.stderr, dynamic_ncols=True)

    def update(done, total):
        bar.total = total
        bar.n = done
        bar.refresh()

    return update, bar.close


def require_sweep_extra() -> None:
    """Raise :class:`ConfigError` saying which extra to install if a module of the ``sweep`` extra is missing."""
    for name in SWEEP_EXTRA_MODULES:
        try:
            importlib.import_module(name)
        except ImportError as error:
            raise ConfigError(f"robotadapt sweep needs {name}, which is not installed; {INSTALL_SWEEP_EXTRA} "
                              f"({error})") from None


def handle(args) -> int:
    """Run the sweep of ``args.sweep`` into ``args.out``; returns the exit status (module docstring)."""
    require_sweep_extra()
    from ..sweep import load_sweep, run_sweep

    out = Path(args.out)
    if out.exists() and not out.is_dir():
        raise ConfigError(f"--out {args.out!r}: exists and is not a directory; give a new or existing directory "
                          f"for the sweep's results")
    spec = load_sweep(args.sweep)
    from ..sim.backend import forget_backends_used

    forget_backends_used()   # the summary names what this sweep's runs used (in this process)
    update, close = _progress_bar(args.progress and not args.quiet)
    try:
        with _client(args) as client:
            summary = run_sweep(spec, args.out, client=client, progress=update, retries=args.retries,
                                max_runs=args.max_runs, restart=args.restart, backend=args.backend)
    except OSError as error:
        if error.filename is None or isinstance(error, ConnectionError):
            raise
        raise ConfigError(f"cannot write the sweep into {args.out!r}: {error.filename}: "
                          f"{error.strerror or error}") from None
    finally:
        close()
    for note in summary.notes:
        print(f"robotadapt sweep: note: {note}", file=sys.stderr)
    problems = summary.problems
    for _, row in problems.iterrows():
        print(f"robotadapt sweep: run {int(row['run'])} ({row['controller']}, point {int(row['point'])}): "
              f"{row['status']}: {row['reason']}", file=sys.stderr)
    announce_backend(args.backend, args.quiet)
    if not args.quiet:
        print(f"{summary.runs} runs ({summary.chunks_run} chunks run, {summary.chunks_skipped} already on disk) "
              f"in {summary.seconds:.1f} s -> {summary.out / 'sweep.parquet'}, {summary.out / 'sweep.csv'}")
    return _exit.SIMULATION_FAILED if len(problems) else _exit.OK
