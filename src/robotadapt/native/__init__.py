"""Native speed: the scalar graph of a JAX function as generated C99, compiled and loaded.

The JAX path stays the reference (and the one to differentiate through); this package adds a
native path beside it from the same trace: :func:`robotadapt.sim.scalarize.scalar_graph`
gives the straight-line graph of scalar operations, :mod:`._emit` writes it as C99 with
``<math.h>`` only, the system C compiler builds a shared library that is cached on disk by the
hash of source, compiler and flags, and ``ctypes`` loads it.

Why ``ctypes`` and not ``cffi``: ``ctypes`` is in the standard library, so the package stays
pure Python with no build step at install time and no extra dependency; the interface here is
two functions of plain pointers (``f(const double *in, double *out)`` and a batch loop), where
``cffi``'s declarations buy nothing; ``ctypes.CDLL`` releases the GIL during every foreign
call, so threads can run compiled batches in parallel; its per-call overhead (under a
microsecond with ``argtypes`` set) is paid once per call, and a batch is one call. ``cffi``'s
API mode would call faster but needs Python headers and a compile per interpreter; its ABI
mode costs about what ``ctypes`` does.

Public names
------------
:func:`simulate`, :func:`simulate_batch` (the whole closed loop in C, one foreign call per run
or per thread's share of a batch; :func:`simulate_structured` and :func:`batched` take the JAX
path's compiled-call arguments, :func:`with_fallback` is the backend rule, from :mod:`robotadapt.sim.backend`), :func:`compile`
(:class:`NativeDynamics`), :class:`NativeFunction`, :func:`export_controller`,
:func:`find_compiler`, :func:`has_compiler`, and the errors :class:`NativeUnavailable`
(catch this one to fall back to JAX), :class:`CompilerNotFound`, :class:`UnsupportedOperation`.
"""

from .. import _jax  # noqa: F401 -- JAX's 64-bit mode on before any array (robotadapt._jax)
from ._build import cache_dir, find_compiler, has_compiler
from ._dynamics import NativeDynamics, compile  # noqa: A004
from ._errors import CompilerNotFound, NativeUnavailable, UnsupportedOperation
from ._export import ExportedController, export_controller, export_scenario_controller
from ._function import NativeFunction
from ..sim.backend import with_fallback
from ._simulate import batched, default_threads, simulate_structured
from ._api import simulate, simulate_batch

__all__ = ["CompilerNotFound", "ExportedController", "NativeDynamics", "NativeFunction", "NativeUnavailable",
           "UnsupportedOperation", "batched", "cache_dir", "compile", "default_threads", "export_controller",
           "export_scenario_controller", "find_compiler", "has_compiler", "simulate", "simulate_batch",
           "simulate_structured", "with_fallback"]
