"""``robotadapt sweep FILE --out DIR``: run a parameter sweep and write one table row per run.

``FILE`` is a sweep file: a base scenario plus axes of values (``docs/performance.md``).
Into ``DIR`` go ``manifest.json``, one part file per chunk (``chunks/chunk-00042.parquet``)
and, at the end, ``sweep.parquet`` and ``sweep.csv``: the run's inputs and the metrics of
``robotadapt run`` (plus ``timeseries/run-000042.csv`` with ``timeseries = true``). Chunks
run on this machine by default; ``--workers N`` starts a local Dask cluster of N worker
processes, ``--scheduler ADDRESS`` uses an existing one. Started again with the same ``--out``,
an interrupted sweep runs only the chunks that are missing. Exit status: 0 when every run
completed, 1 when some run failed or had invalid values (listed on stderr), 2 for an invalid
sweep file or any other error.
"""

from __future__ import annotations

import contextlib
import logging
import sys

from ..errors import ConfigError

EXIT_RUN_FAILED = 1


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
    where.add_argument("--workers", type=int, metavar="N",
                       help="start a local Dask cluster of N worker processes and run the chunks on it")
    where.add_argument("--scheduler", metavar="ADDRESS",
                       help="run the chunks on an existing Dask cluster, e.g. tcp://10.0.0.5:8786")
    parser.add_argument("--retries", type=int, default=3, metavar="K",
                        help="times a chunk whose task raised is rerun on the cluster (default 3)")
    parser.add_argument("--no-progress", dest="progress", action="store_false",
                        help="do not draw the progress bar on stderr")
    parser.add_argument("--quiet", action="store_true", help="print nothing on success")
    parser.set_defaults(handler=handle)


@contextlib.contextmanager
def _client(args):
    if args.workers is None and args.scheduler is None:
        yield None
        return
    try:
        from distributed import Client, LocalCluster
    except ImportError as error:
        raise ConfigError(f"--workers and --scheduler need Dask distributed (install the 'sweep' extra): {error}") from None
    if args.scheduler is not None:
        with Client(args.scheduler) as client:
            yield client
        return
    if args.workers < 1:
        raise ConfigError(f"--workers must be at least 1, got {args.workers}")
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


def handle(args) -> int:
    from ..sweep import load_sweep, run_sweep

    spec = load_sweep(args.sweep)
    update, close = _progress_bar(args.progress and not args.quiet)
    try:
        with _client(args) as client:
            summary = run_sweep(spec, args.out, client=client, progress=update, retries=args.retries)
    finally:
        close()
    problems = summary.problems
    for _, row in problems.iterrows():
        print(f"robotadapt sweep: run {int(row['run'])} ({row['controller']}, point {int(row['point'])}): "
              f"{row['status']}: {row['reason']}", file=sys.stderr)
    if not args.quiet:
        print(f"{summary.runs} runs ({summary.chunks_run} chunks run, {summary.chunks_skipped} already on disk) "
              f"in {summary.seconds:.1f} s -> {summary.out / 'sweep.parquet'}, {summary.out / 'sweep.csv'}")
    return EXIT_RUN_FAILED if len(problems) else 0
