"""``robotadapt list``: the built-in scenarios and suites, with a one-line description each."""

from __future__ import annotations

from ..config import builtin_names, load
from ..config.schema import Suite
from . import _exit


def register(subparsers) -> None:
    """Add the ``list`` subcommand to ``subparsers``."""
    parser = subparsers.add_parser(
        "list", help="list the built-in scenarios and suites",
        description="List the built-in scenarios (and suites of scenarios) that `robotadapt run NAME` and "
                    "`robotadapt show NAME` accept, with the first sentence of each description.")
    parser.add_argument("--names", action="store_true", help="print only the names, one per line")
    parser.set_defaults(handler=run)


def _summary(config) -> str:
    text = " ".join(config.description.split())
    first = text.split(". ")[0].rstrip(".")
    first = first if len(first) <= 100 else first[:99].rstrip() + "..."
    if isinstance(config, Suite):
        return f"suite of {len(config.scenarios)}: {first}"
    return first


def run(args) -> int:
    """Print the built-in names (and descriptions); returns the exit status."""
    names = builtin_names()
    if args.names:
        print("\n".join(names))
        return _exit.OK
    width = max(len(name) for name in names)
    for name in names:
        print(f"{name:<{width}}  {_summary(load(name))}")
    return _exit.OK
