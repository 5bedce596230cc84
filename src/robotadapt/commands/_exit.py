"""Exit statuses of the ``robotadapt`` command line, shared by :func:`robotadapt.cli.main` and every command.

========  ==========================  ============================================================
 status    name                        meaning
========  ==========================  ============================================================
 0         :data:`OK`                  everything ran and every run completed
 1         :data:`SIMULATION_FAILED`   a simulation stopped early (``robotadapt run``), or a sweep
                                       had failed or invalid rows (``robotadapt sweep``)
 2         :data:`BAD_INPUT`           bad input: an invalid scenario, sweep file, option or output
                                       directory (any :class:`~robotadapt.errors.RobotadaptError`
                                       other than :class:`~robotadapt.errors.SimulationError`)
 3         :data:`INTERNAL_ERROR`      an unexpected exception: a bug in robotadapt (one line on
                                       stderr; the traceback with ``ROBOTADAPT_DEBUG=1``)
 130       :data:`INTERRUPTED`         interrupted (Ctrl-C)
========  ==========================  ============================================================

The table of every bad-input class and its message is ``docs/errors.md``.

Examples
--------
>>> from robotadapt.errors import ConfigError, SimulationError
>>> [status_of(e) for e in (SimulationError("x"), ConfigError("x"), KeyError("x"), KeyboardInterrupt())]
[1, 2, 3, 130]
"""

from __future__ import annotations

import _thread
import sys
import threading
import time

from ..errors import RobotadaptError, SimulationError

OK = 0
"""Success: every run completed."""
SIMULATION_FAILED = 1
"""A simulation stopped early, or a sweep had failed or invalid rows."""
BAD_INPUT = 2
"""Bad input: a :class:`~robotadapt.errors.RobotadaptError` other than a simulation failure (argparse too)."""
INTERNAL_ERROR = 3
"""An unexpected exception: a bug in robotadapt."""
INTERRUPTED = 130
"""Interrupted by Ctrl-C (128 + SIGINT, the shell's convention)."""

REARM_DELAY = 0.001
"""Seconds after a swallowed Ctrl-C at which :func:`keep_interrupts` delivers it again."""

DEBUG_VARIABLE = "ROBOTADAPT_DEBUG"
"""Environment variable: set to ``1`` to get the full traceback of an internal error."""


def status_of(error: BaseException) -> int:
    """The exit status for an exception that ended a command (see the module's table)."""
    if isinstance(error, KeyboardInterrupt):
        return INTERRUPTED
    if isinstance(error, SimulationError):
        return SIMULATION_FAILED
    if isinstance(error, RobotadaptError):
        return BAD_INPUT
    return INTERNAL_ERROR


_REDELIVER = threading.Event()
"""Set by :func:`keep_interrupts`' hook: a swallowed Ctrl-C is to be delivered again."""


def _redeliver_forever() -> None:
    """The daemon thread of :func:`keep_interrupts`: each swallowed Ctrl-C, :data:`REARM_DELAY` later, again."""
    while True:
        _REDELIVER.wait()
        _REDELIVER.clear()
        time.sleep(REARM_DELAY)
        _thread.interrupt_main()


def keep_interrupts() -> None:
    """Make a Ctrl-C that the interpreter would swallow interrupt the command all the same.

    A ``KeyboardInterrupt`` raised while Python runs a garbage-collector callback (JAX
    registers one, ``_xla_gc_callback``) or a ``__del__`` does not propagate: the interpreter
    hands it to :data:`sys.unraisablehook` ("Exception ignored in ...") and goes on, so the
    command would run to its end and exit 0. The hook installed here has a daemon thread
    deliver SIGINT again :data:`REARM_DELAY` later, which interrupts the code that runs then;
    every other unraisable exception goes to the previous hook. Installing it twice keeps one.
    """
    previous = sys.unraisablehook
    if getattr(previous, "keeps_interrupts", False):
        return

    def hook(unraisable):
        if isinstance(unraisable.exc_value, KeyboardInterrupt):
            # Only a flag here: raised inside this hook (signal.raise_signal, interrupt_main from
            # this thread, or a timer whose start() is still waiting when it fires) the interrupt
            # is swallowed for good; the thread delivers it once the main thread has left the hook.
            _REDELIVER.set()
            return
        previous(unraisable)

    hook.keeps_interrupts = True
    threading.Thread(target=_redeliver_forever, name="robotadapt-interrupts", daemon=True).start()
    sys.unraisablehook = hook
