"""``robotadapt show SCENARIO``: print the resolved, validated scenario.

Everything is explicit in the output: the parameter sets expanded to numbers, the gains
designed from their specification, the default ``psi`` and bounds filled in. The TOML
output of a scenario loads back to the same scenario (``robotadapt run`` accepts it as a
file); a suite prints one such document per member scenario, each under a comment header.
"""

from __future__ import annotations

import json
import math

from . import _exit
from .run import add_override_options, load, overrides_of


def register(subparsers) -> None:
    """Add the ``show`` subcommand to ``subparsers``."""
    parser = subparsers.add_parser(
        "show", help="print the resolved configuration of a scenario (TOML, or JSON with --json)",
        description=__doc__.split("\n\n", 1)[1])
    parser.add_argument("scenario", metavar="SCENARIO", help="a built-in name (see `robotadapt list`) or a TOML file")
    parser.add_argument("--json", action="store_true",
                        help="print JSON instead of TOML (infinite bounds are written as the strings \"inf\", "
                             "\"-inf\")")
    add_override_options(parser)
    parser.set_defaults(handler=run)


def _strict(value):
    if isinstance(value, dict):
        return {k: _strict(v) for k, v in value.items()}
    if isinstance(value, list):
        return [_strict(v) for v in value]
    if isinstance(value, float) and not math.isfinite(value):
        return "nan" if math.isnan(value) else ("inf" if value > 0 else "-inf")
    return value


def run(args) -> int:
    """Print the resolved scenario; returns the exit status."""
    from ..config import to_toml

    config = load(args.scenario, overrides_of(args))
    if args.json:
        print(json.dumps(_strict(config.to_dict()), indent=2, allow_nan=False))
    else:
        print(to_toml(config), end="")
    return _exit.OK
