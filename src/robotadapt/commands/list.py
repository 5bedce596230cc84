"""``robotadapt list``: the built-in scenarios and suites, with a one-line description each.

The names and descriptions come from :mod:`robotadapt.config._catalog`, which reads the
built-in files without validating them: listing imports no JAX.
"""

from __future__ import annotations

from . import _exit


def register(subparsers) -> None:
    """Add the ``list`` subcommand to ``subparsers``."""
    parser = subparsers.add_parser(
        "list", help="list the built-in scenarios and suites",
        description="List the built-in scenarios (and suites of scenarios) that `robotadapt run NAME` and "
                    "`robotadapt show NAME` accept, with the first sentence of each description.")
    parser.add_argument("--names", action="store_true", help="print only the names, one per line")
    parser.set_defaults(handler=run)


def _summary(entry) -> str:
    """The first sentence of a :class:`~robotadapt.config._catalog.BuiltinEntry`'s description, on one line."""
    text = " ".join(entry.description.split())
    first = text.split(". ")[0].rstrip(".")
    first = first if len(first) <= 100 else first[:99].rstrip() + "..."
    if entry.kind == "suite":
        return f"suite of {len(entry.members)}: {first}"
    return first


def run(args) -> int:
    """Print the built-in names (and descriptions); returns the exit status."""
    # Here, not at the top: importing robotadapt.config._catalog runs robotadapt.config's
    # __init__, which must not import the schema (and JAX) for `list` to be fast either.
    from ..config._catalog import builtin_catalog, builtin_names

    if args.names:
        print("\n".join(builtin_names()))
        return _exit.OK
    entries = builtin_catalog()
    width = max(len(entry.name) for entry in entries)
    for entry in entries:
        print(f"{entry.name:<{width}}  {_summary(entry)}")
    return _exit.OK
