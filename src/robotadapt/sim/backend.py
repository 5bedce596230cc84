"""Which backend runs the closed loop: native where a C compiler is found, JAX otherwise.

:func:`robotadapt.sim.simulate` and :func:`robotadapt.sim.batch.simulate_batch` take
``backend=`` (a :data:`robotadapt.registry.BACKENDS` name). ``None`` (their default) is
:func:`choose_backend`'s choice, in this order:

1. the process default set by :func:`set_default_backend` (``robotadapt run/sweep --backend``);
2. the environment variable ``ROBOTADAPT_BACKEND`` (``native`` or ``jax``);
3. ``"native"`` when :func:`robotadapt.native.find_compiler` finds a working C compiler,
   ``"jax"`` otherwise.

Whatever is chosen, a call whose inputs are traced (under ``jax.grad``, ``jit``, ``vmap``)
runs on JAX, the one that transforms; and a default ("native" chosen, not asked for) that
cannot serve a run (an operation without a C translation, an online reference) falls back to
JAX with one warning line saying why (:func:`with_fallback`). Both backends give the same trajectories to rounding
(<= 1e-12 relative, ``tests/test_native.py``, ``tests/test_sim_backend.py``).
"""

from __future__ import annotations

import os

from ..errors import ConfigError
from ..registry import BACKENDS

ENVIRONMENT_VARIABLE = "ROBOTADAPT_BACKEND"
_state: dict = {"default": None, "used": {}}


def _known(name, where: str) -> str:
    if name not in BACKENDS:
        raise ConfigError(f"{where}: unknown simulation backend {name!r}; known: {', '.join(BACKENDS.names())}")
    return name


def set_default_backend(name: str | None) -> None:
    """Set (a :data:`~robotadapt.registry.BACKENDS` name) or clear (``None``) this process's default backend.

    Examples
    --------
    >>> set_default_backend("jax"); choose_backend()
    ('jax', 'set by set_default_backend')
    >>> set_default_backend(None)
    """
    _state["default"] = None if name is None else _known(name, "set_default_backend")


def choose_backend(requested: str | None = None) -> tuple[str, str]:
    """``(name, why)``: the backend a run with ``backend=requested`` uses (module docstring).

    Parameters
    ----------
    requested : str, optional
        A backend name (checked), or ``None`` for the default rule.

    Returns
    -------
    (str, str)
        The backend's name and the reason, one line (e.g. ``"C compiler found: /usr/bin/cc (...)"``).

    Raises
    ------
    ConfigError
        For an unknown name (given or in ``ROBOTADAPT_BACKEND``), listing the known ones.

    Examples
    --------
    >>> choose_backend("jax")
    ('jax', 'requested')
    """
    if requested is not None:
        return _known(requested, "backend"), "requested"
    if _state["default"] is not None:
        return _state["default"], "set by set_default_backend"
    setting = os.environ.get(ENVIRONMENT_VARIABLE, "").strip()
    if setting:
        return _known(setting, f"${ENVIRONMENT_VARIABLE}"), f"${ENVIRONMENT_VARIABLE} = {setting}"
    from ..native._build import find_compiler
    from ..native._errors import CompilerNotFound

    try:
        path, version = find_compiler()
    except CompilerNotFound as error:
        return "jax", str(error)
    first = version.splitlines()[0] if version else ""
    return "native", f"C compiler found: {path} ({first})" if first else f"C compiler found: {path}"


def describe_backend(requested: str | None = None) -> str:
    """The one line saying which backend runs and why: the backends that ran in this process, if any did.

    What ``robotadapt run/sweep/tune`` print after their work. Before any run it is the choice
    (:func:`choose_backend`); after runs it is what :func:`run_on_backend` recorded, so runs
    that went to JAX (online references, traced inputs, a fallback) are named with their reason.

    Examples
    --------
    >>> forget_backends_used()
    >>> describe_backend("jax")
    'robotadapt: simulation backend jax: requested'
    >>> run_on_backend("jax", "online reference", explicit=False, native=None, jax=lambda: 1)
    1
    >>> describe_backend("jax")
    'robotadapt: simulation backend jax: online reference'
    >>> forget_backends_used()
    """
    used = _state["used"]
    if not used:
        name, why = choose_backend(requested)
        return f"robotadapt: simulation backend {name}: {why}"
    return "robotadapt: simulation backend " + "; ".join(f"{name}: {why}" for name, why in used.items())


def forget_backends_used() -> None:
    """Clear the record of the backends that ran in this process (:func:`describe_backend`)."""
    _state["used"].clear()


def run_on_backend(name: str, why: str, *, explicit: bool, native, jax):
    """Call ``native()`` or ``jax()`` for a chosen backend and record which ran and why.

    ``name`` and ``why`` come from :func:`choose_backend` (or the caller's reason for JAX, e.g.
    an online reference). A native call that was not asked for explicitly falls back to
    ``jax()`` when the native backend cannot serve it (:func:`with_fallback`, one warning line);
    an explicit one raises.

    Returns
    -------
    What the call that ran returned.
    """
    if name == "jax":
        out = jax()
    elif explicit:
        out = native()
    else:
        fell_back = []

        def report(line):
            import warnings

            fell_back.append(line)
            warnings.warn(line, stacklevel=4)

        out = with_fallback(native, jax, report=report)
        if fell_back:
            name, why = "jax", fell_back[0].removeprefix("robotadapt: using the JAX backend: ")
    _state["used"].setdefault(name, why)
    return out


def with_fallback(native, fallback, *args, report=None, **kwargs):
    """``native(*args, **kwargs)``, or ``fallback(...)`` when the native backend cannot serve the call.

    The rule of the backend choice: native where a C compiler is found and the loop's graph
    translates to C; otherwise the JAX path, with one line saying why (the
    :class:`NativeUnavailable` message: no compiler, or which operation has no translation).

    Parameters
    ----------
    native, fallback : callable
        E.g. :func:`simulate` and :func:`robotadapt.sim.simulate`, called with the same arguments.
    report : callable, optional
        Receives the one-line reason (default: :func:`warnings.warn`).

    Returns
    -------
    The result of whichever ran.

    Examples
    --------
    >>> from robotadapt.native import NativeUnavailable
    >>> lines = []
    >>> def refuse(x):
    ...     raise NativeUnavailable("no C compiler found")
    >>> with_fallback(refuse, lambda x: x + 1, 1, report=lines.append), lines
    (2, ['robotadapt: using the JAX backend: no C compiler found'])
    """
    from ..native._errors import NativeUnavailable

    try:
        return native(*args, **kwargs)
    except NativeUnavailable as error:
        line = f"robotadapt: using the JAX backend: {error}"
        if report is None:
            import warnings

            warnings.warn(line, stacklevel=2)
        else:
            report(line)
    return fallback(*args, **kwargs)
