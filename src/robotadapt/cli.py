"""The ``robotadapt`` command line: a thin layer of parse -> library call -> output.

Each subcommand lives in :mod:`robotadapt.commands` as a module with ``register(subparsers)``
that adds its parser and sets ``handler``; the handler returns the exit status. Errors the
toolkit raises on purpose (:class:`~robotadapt.errors.RobotadaptError`) end the program with
status 2 and their message on stderr.
"""

from __future__ import annotations

import argparse
import importlib
import sys

from .errors import RobotadaptError

SUBCOMMANDS = ("run", "list", "show", "derive", "sweep")
"""Modules of :mod:`robotadapt.commands`, in the order ``--help`` lists them."""


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="robotadapt",
        description="Design, simulate and report adaptive controllers for manipulators with mismatched models.",
    )
    subparsers = parser.add_subparsers(dest="command", metavar="COMMAND", required=True)
    for name in SUBCOMMANDS:
        importlib.import_module(f"robotadapt.commands.{name}").register(subparsers)
    return parser


def main(argv: list[str] | None = None) -> int:
    """Entry point of the ``robotadapt`` script; returns the exit status."""
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return int(args.handler(args) or 0)
    except RobotadaptError as error:
        print(f"robotadapt {args.command}: error: {error}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
