"""Errors of the native backend: each one says what to do, including "use the JAX backend"."""

from __future__ import annotations

from ..errors import RobotadaptError


class NativeUnavailable(RobotadaptError):
    """The native backend cannot serve this call; the JAX path gives the same results.

    Callers that choose a backend catch this one class and fall back to JAX.
    """


class CompilerNotFound(NativeUnavailable):
    """No working C compiler (``$CC``, ``cc``, ``gcc`` or ``clang``) was found or it failed."""


class UnsupportedOperation(NativeUnavailable):
    """The scalar graph holds an operation or a dtype the C emitter has no exact translation for."""
