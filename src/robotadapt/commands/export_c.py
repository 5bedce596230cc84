"""``robotadapt export-c SCENARIO --controller NAME --out DIR``: the controller step as C99.

Writes ``NAME.h``/``NAME.c`` (the control law and its adaptation as one self-contained C99 step:
state and parameters in structs, no heap, no globals, only ``<math.h>``), test vectors from a
closed-loop run of the scenario computed by the Python controller, a checking harness and a
``Makefile``: ``make -C DIR check`` fails on any mismatch above 1e-12 relative. Calling the step
from a real-time loop is described in the deployment guide of the documentation.
"""

from __future__ import annotations

from . import _exit
from .run import add_override_options, load, overrides_of


def register(subparsers) -> None:
    """Add the ``export-c`` subcommand to ``subparsers``."""
    parser = subparsers.add_parser(
        "export-c", help="write a scenario controller's step as self-contained C99 with test vectors and a Makefile",
        description=__doc__.split("\n\n", 1)[1])
    parser.add_argument("scenario", metavar="SCENARIO", help="a built-in name (see `robotadapt list`) or a TOML file")
    parser.add_argument("--controller", required=True, metavar="NAME",
                        help="which of the scenario's controllers to export (its run name)")
    parser.add_argument("--out", required=True, metavar="DIR", help="output directory (created; files overwritten)")
    parser.add_argument("--name", metavar="PREFIX",
                        help="C prefix of the files, types and functions (default: the controller name)")
    parser.add_argument("--samples", type=int, default=3000,
                        help="samples of the closed-loop run the test vectors follow (default 3000)")
    add_override_options(parser)
    parser.set_defaults(handler=run)


def run(args) -> int:
    """Export the controller; returns the exit status."""
    from ..errors import ConfigError
    from ..native import export_scenario_controller

    config = load(args.scenario, overrides_of(args))
    if not hasattr(config, "controllers"):
        raise ConfigError(f"{args.scenario!r} is a suite; export-c needs one scenario (one of its members)")
    exported = export_scenario_controller(config, args.controller, args.out, name=args.name, samples=args.samples)
    print(f"wrote {exported.name}.h, {exported.name}.c ({exported.step_operations} operations per step), "
          f"{exported.samples} test vectors and a Makefile to {exported.directory}; check with "
          f"`make -C {exported.directory} check`")
    return _exit.OK
