"""``robotadapt tune SCENARIO --controller NAME --out DIR``: find a controller's gains under constraints.

A global stage of space-filling samples of the free numbers (a scrambled Sobol sequence,
log-uniform for gains) runs as a sweep; a local stage refines the best feasible points with
gradients through the simulator (JAX autodiff of a smooth surrogate, L-BFGS-B). The default
free numbers are every adaptation gain (one per group of parameters with equal regressor
columns) and psi; the objective is the max Cartesian error; the constraints are the
payload-change estimate within a tolerance of the true change, torque roughness at most k
times computed torque's, a bounded fraction of the run with an estimate at a bound, the plant
inside its workspace and no divergence (docs/tuning.md).
Into ``DIR`` go ``global/`` (the sweep), ``local/``, ``points.parquet``/``points.csv`` (every
point), ``best.toml`` (run it with ``robotadapt run DIR/best.toml``), ``tune.json``,
``search.json`` (the search record), ``pareto.png`` and ``timeseries.png``. Started again
with the same ``--out``, an interrupted tune resumes. Exit status: 0 with a feasible point,
1 when no point met the constraints, 2 for bad input, 3 for an internal error, 130 when
interrupted.
"""

from __future__ import annotations

import sys

from ..errors import ConfigError
from . import _exit
from .run import add_backend_option, announce_backend
from .sweep import _client, _count, require_sweep_extra


def _number(text: str) -> float:
    import argparse

    try:
        return float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number, got {text!r}") from None


def register(subparsers) -> None:
    """Add the ``tune`` subcommand to ``subparsers``."""
    parser = subparsers.add_parser(
        "tune", help="tune a controller's gains (global Sobol samples, then gradients through the simulator)",
        description=__doc__.split("\n\n", 1)[1].replace("``", "'"))
    parser.add_argument("scenario", metavar="SCENARIO", help="a built-in scenario name or a scenario file")
    parser.add_argument("--controller", metavar="NAME", help="the controller to tune (required unless the tune "
                                                             "file names it)")
    parser.add_argument("--out", required=True, metavar="DIR", help="output directory (an interrupted tune resumes)")
    parser.add_argument("--tune-file", metavar="FILE", help="a TOML file with a [tune] table (free numbers and "
                                                            "ranges, budget, constraints, fixed overrides)")
    parser.add_argument("--free", action="append", default=[], metavar="KEY=LOW:HIGH[:log|linear]",
                        help="a free number relative to the controller, e.g. 'adaptation.gamma[m2+m3]=1e4:1e8' "
                             "(repeatable; replaces the default free numbers)")
    parser.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE",
                        help="a fixed override of the scenario, as `robotadapt run --set` (repeatable)")
    parser.add_argument("--budget", type=_count(1), metavar="N", help="global samples (default 128)")
    parser.add_argument("--starts", type=_count(0), metavar="N", help="gradient starts (default 2)")
    parser.add_argument("--steps", type=_count(0), metavar="N",
                        help="L-BFGS-B iterations per start (default 6; 0: global stage only)")
    parser.add_argument("--seed", type=_count(0), metavar="N", help="seed of the Sobol sequence (default 0)")
    parser.add_argument("--payload-tolerance", type=_number, metavar="F", help="default 0.1")
    parser.add_argument("--roughness-factor", type=_number, metavar="K", help="default 3")
    parser.add_argument("--bound-limit", type=_number, metavar="F", help="default 0.05")
    parser.add_argument("--baseline", metavar="NAME", help="the computed-torque controller of the ratios")
    where = parser.add_mutually_exclusive_group()
    where.add_argument("--workers", type=_count(1), metavar="N", help="run the global stage on a local Dask cluster")
    where.add_argument("--scheduler", metavar="ADDRESS", help="run the global stage on an existing Dask cluster")
    add_backend_option(parser)   # the baseline and the global stage's runs; the gradient stage differentiates JAX
    parser.add_argument("--restart", action="store_true", help="discard a different earlier tune in --out")
    parser.add_argument("--no-figures", dest="figures", action="store_false", help="skip the figures")
    parser.add_argument("--no-progress", dest="progress", action="store_false", help="no progress bar")
    parser.add_argument("--quiet", action="store_true", help="print nothing on success")
    parser.set_defaults(handler=handle)


def parse_free_option(text: str):
    """``KEY=LOW:HIGH[:SCALE]`` as a :class:`~robotadapt.tune.Free`.

    Examples
    --------
    >>> parse_free_option("adaptation.psi=1:5:linear")
    Free(key='adaptation.psi', low=1.0, high=5.0, scale='linear')
    """
    from ..tune import Free

    key, _, ranges = text.partition("=")
    parts = ranges.split(":")
    if not key or len(parts) not in (2, 3):
        raise ConfigError(f"--free {text!r}: expected KEY=LOW:HIGH or KEY=LOW:HIGH:log|linear")
    try:
        low, high = float(parts[0]), float(parts[1])
    except ValueError:
        raise ConfigError(f"--free {text!r}: LOW and HIGH must be numbers") from None
    return Free(key.strip(), low, high, parts[2] if len(parts) == 3 else "log")


def handle(args) -> int:
    """Run the tune; returns the exit status (module docstring)."""
    require_sweep_extra()
    from ..config import parse_override
    from ..tune import Constraints, load_tune_file, tune

    options = load_tune_file(args.tune_file) if args.tune_file else {}
    controller = args.controller or options.pop("controller", None)
    options.pop("controller", None)
    if controller is None:
        raise ConfigError("--controller NAME: say which controller to tune (or controller = \"...\" in the tune file)")
    if args.free:
        options["free"] = tuple(parse_free_option(text) for text in args.free)
    fixed = dict(options.pop("fixed", {}))
    fixed.update(dict(parse_override(text) for text in args.overrides))
    for name in ("budget", "starts", "steps", "seed"):
        if getattr(args, name) is not None:
            options[name] = getattr(args, name)
    constraints = dict(options.pop("constraints", {}))
    for name in ("payload_tolerance", "roughness_factor", "bound_limit"):
        if getattr(args, name) is not None:
            constraints[name] = getattr(args, name)
    if args.baseline:
        options["baseline_controller"] = args.baseline
    from ..sim.backend import forget_backends_used

    forget_backends_used()   # the summary names what this tune's runs used (in this process)
    bar = _Bar() if args.progress and not args.quiet else None
    try:
        with _client(args) as client:
            result = tune(args.scenario, controller, args.out, fixed=fixed, constraints=Constraints(**constraints),
                          client=client, progress=bar, restart=args.restart, figures=args.figures,
                          backend=args.backend, **options)
    finally:
        if bar is not None:
            bar.close()
    announce_backend(args.backend, args.quiet)
    if not args.quiet:
        _print(result)
    return _exit.OK if result.best is not None else _exit.SIMULATION_FAILED


class _Bar:
    """One tqdm bar per stage on stderr."""

    def __init__(self):
        self.bars = {}

    def __call__(self, stage, done, total):
        from tqdm import tqdm

        if stage not in self.bars:
            for bar in self.bars.values():
                bar.close()
            self.bars[stage] = tqdm(total=total, desc=f"tune {stage}", unit="chunk" if stage == "global" else "start",
                                    file=sys.stderr, dynamic_ncols=True)
        bar = self.bars[stage]
        bar.total, bar.n = total, done
        bar.refresh()

    def close(self):
        for bar in self.bars.values():
            bar.close()


def _print(result) -> None:
    def line(name, row):
        if row is None:
            return f"{name}: none feasible"
        payload = f", payload error {100 * row['payload_error']:.3g} %" if "payload_error" in row else ""
        return (f"{name}: max Cartesian error {row['max_cartesian_error_m']:.4g} m (x{row['error_ratio']:.4g} "
                f"below the baseline){payload}, roughness x{row['roughness_ratio']:.3g}, "
                f"at bound {100 * row['bound_fraction']:.3g} %")

    print(line("default", result.default))
    print(line("best global sample", result.best_global))
    print(line("best", result.best))
    print(f"{result.runs} runs in {result.seconds:.1f} s -> {result.out}/points.parquet, {result.out}/best.toml")
