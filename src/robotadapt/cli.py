"""The ``robotadapt`` command line: a thin layer of parse -> library call -> output.

Each subcommand lives in :mod:`robotadapt.commands` as a module with ``register(subparsers)``
that adds its parser and sets ``handler``; the handler returns the exit status. Command
modules import the library (and so JAX, :mod:`robotadapt._jax`) inside their handlers:
``robotadapt --help``, ``robotadapt --version`` and ``robotadapt list`` import no JAX.

Exit statuses (:mod:`robotadapt.commands._exit`, table of every bad-input class in
``docs/errors.md``):

* **0** success;
* **1** a simulation failed (``run``), or a sweep had failed or invalid rows (``sweep``);
* **2** bad input: any :class:`~robotadapt.errors.RobotadaptError` other than
  :class:`~robotadapt.errors.SimulationError` (an invalid scenario, sweep file, option or
  output directory), and argparse's usage errors; the message goes to stderr;
* **3** internal error: any other exception. It is a bug in robotadapt: one line on stderr
  names the exception; ``ROBOTADAPT_DEBUG=1`` adds the traceback;
* **130** interrupted (Ctrl-C): one line on stderr.
"""

from __future__ import annotations

import argparse
import importlib
import importlib.metadata
import os
import sys
import traceback

from .commands import _exit
from .errors import RobotadaptError

SUBCOMMANDS = ("run", "list", "show", "derive", "sweep", "identify", "export_c", "schema", "tune")
"""Modules of :mod:`robotadapt.commands`, in the order ``--help`` lists them."""


class CommandParser(argparse.ArgumentParser):
    """An :class:`argparse.ArgumentParser` whose ``description`` may be a function returning the text.

    The function is called when the help is printed, not when the parser is built: a
    subcommand whose description lists names that take heavy imports to find (the built-in
    robots, ``robotadapt identify``) costs nothing to the other commands.
    """

    def format_help(self) -> str:
        if callable(self.description):
            self.description = self.description()
        return super().format_help()


def version() -> str:
    """The installed distribution's version (:mod:`importlib.metadata`), else ``robotadapt.__version__``.

    Examples
    --------
    >>> import robotadapt
    >>> version() == robotadapt.__version__
    True
    """
    try:
        return importlib.metadata.version("robotadapt")
    except importlib.metadata.PackageNotFoundError:  # run from a source tree that is not installed
        from . import __version__

        return __version__


def build_parser() -> argparse.ArgumentParser:
    parser = CommandParser(
        prog="robotadapt",
        description="Design, simulate and report adaptive controllers for manipulators with mismatched models.",
        epilog="Exit status: 0 success, 1 a simulation failed, 2 bad input (the message says what to change), "
               "3 internal error (a bug: please report it), 130 interrupted.",
    )
    parser.add_argument("--version", action="version", version=f"robotadapt {version()}")
    subparsers = parser.add_subparsers(dest="command", metavar="COMMAND", required=True)
    for name in SUBCOMMANDS:
        importlib.import_module(f"robotadapt.commands.{name}").register(subparsers)
    return parser


def _one_line(text, limit: int = 300) -> str:
    """``text`` on one line, at most ``limit`` characters."""
    line = " ".join(str(text).split())
    return line if len(line) <= limit else line[:limit - 3] + "..."


def main(argv: list[str] | None = None) -> int:
    """Entry point of the ``robotadapt`` script; returns the exit status (module docstring)."""
    prefix = "robotadapt"
    _exit.keep_interrupts()
    try:
        parser = build_parser()
        try:
            args = parser.parse_args(argv)
        except SystemExit as exit_:  # --help, --version (0) and usage errors (2): a status, as for the rest
            return int(exit_.code or 0)
        prefix = f"robotadapt {args.command}"
        return int(args.handler(args) or 0)
    except KeyboardInterrupt:
        print(f"{prefix}: interrupted", file=sys.stderr)
        return _exit.INTERRUPTED
    except RobotadaptError as error:
        print(f"{prefix}: error: {error}", file=sys.stderr)
        return _exit.status_of(error)
    except Exception as error:  # noqa: BLE001 -- the last resort: a bug must not look like a failed run
        if os.environ.get(_exit.DEBUG_VARIABLE, "") not in ("", "0"):
            traceback.print_exc()
        print(f"{prefix}: internal error: {type(error).__name__}: {_one_line(error)}; this is a bug in robotadapt; "
              f"rerun with {_exit.DEBUG_VARIABLE}=1 for the traceback and please report it", file=sys.stderr)
        return _exit.INTERNAL_ERROR


if __name__ == "__main__":
    sys.exit(main())
