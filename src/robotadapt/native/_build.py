"""Compile generated C with the system compiler, cache the shared library on disk, load it.

Compiler: ``$CC`` if set, else the first of ``cc``, ``gcc``, ``clang`` on ``PATH``. Flags:
:data:`FLAGS` (``-O2 -ffp-contract=off``: no fused multiply-add, so the arithmetic is the
IEEE operations the graph asks for; never ``-ffast-math``; no ``-march=native``, which bought
2 % in the prototype and would make a cached library unusable on another CPU sharing the
cache: wider instruction sets come as ``target_clones`` that the CPU picks at load,
:mod:`robotadapt.native._program`). ``-fno-math-errno`` (``sqrt`` need not set ``errno``,
so it is one instruction) and ``-fno-trapping-math`` (no floating-point operation traps,
so a division under a select may be computed for every lane) change no value: they let
the vectoriser run the step across SIMD lanes; ``-fopenmp-simd`` honours ``#pragma omp
simd`` without OpenMP's runtime.

Cache: ``$ROBOTADAPT_CACHE_DIR/native`` when that variable names a directory (``off``, ``0``,
``false``, ``none`` or empty: a private temporary directory, removed at exit), else
``$XDG_CACHE_HOME/robotadapt/native`` (default ``~/.cache/robotadapt/native``). A library is
named by the SHA-256 of the source, the compiler's ``--version`` text and the flags, so
another compiler or flag set never picks up a stale library. Each build compiles into a
temporary file in the cache directory and renames it into place (atomic on POSIX), so
processes building the same library at the same time are safe: each loads a complete file.
"""

from __future__ import annotations

import atexit
import ctypes
import functools
import hashlib
import os
import shutil
import subprocess
import tempfile
from pathlib import Path

from ._errors import CompilerNotFound

FLAGS = ("-O2", "-std=c99", "-ffp-contract=off", "-fno-math-errno", "-fno-trapping-math", "-fopenmp-simd", "-fPIC",
         "-shared")
"""Compiler flags of every shared library (see the module docstring)."""

_DISABLED = ("", "off", "0", "false", "none")
_CANDIDATES = ("cc", "gcc", "clang")


@functools.lru_cache(maxsize=None)
def _compiler_for(setting: str | None) -> tuple[str, str]:
    names = [setting] if setting else list(_CANDIDATES)
    for name in names:
        path = shutil.which(name)
        if path is None:
            continue
        try:
            version = subprocess.run([path, "--version"], capture_output=True, text=True, timeout=30, check=True)
        except (OSError, subprocess.SubprocessError):
            continue
        return path, version.stdout.strip()
    tried = f"$CC = {setting!r}" if setting else ", ".join(_CANDIDATES)
    raise CompilerNotFound(
        f"no working C compiler found (tried {tried}); the native backend needs one: install a C compiler "
        "(e.g. `apt install gcc`, Xcode's command-line tools) or set $CC, or use the JAX backend")


def find_compiler() -> tuple[str, str]:
    """``(path, version text)`` of the C compiler the native backend uses.

    Raises
    ------
    CompilerNotFound
        When neither ``$CC`` nor ``cc``/``gcc``/``clang`` runs; the message says what to install.
    """
    return _compiler_for(os.environ.get("CC") or None)


def has_compiler() -> bool:
    """Whether :func:`find_compiler` finds a compiler (for choosing a backend)."""
    try:
        find_compiler()
    except CompilerNotFound:
        return False
    return True


_private_dir: list[Path] = []


def cache_dir() -> Path:
    """The directory of the cached shared libraries (module docstring), created if needed."""
    setting = os.environ.get("ROBOTADAPT_CACHE_DIR")
    if setting is not None and setting.strip().lower() in _DISABLED:
        if not _private_dir:
            _private_dir.append(Path(tempfile.mkdtemp(prefix="robotadapt-native-")))
            atexit.register(shutil.rmtree, _private_dir[0], True)
        return _private_dir[0]
    if setting is not None:
        directory = Path(setting).expanduser() / "native"
    else:
        base = os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache")
        directory = Path(base) / "robotadapt" / "native"
    directory.mkdir(parents=True, exist_ok=True)
    return directory


def library_key(source: str, libraries: tuple = (), flags: tuple = ()) -> str:
    """SHA-256 of the source, the compiler's version text, :data:`FLAGS` and the extra ``flags`` and ``libraries``."""
    _, version = find_compiler()
    digest = hashlib.sha256()
    for part in (source, version, " ".join(FLAGS + tuple(flags) + tuple(libraries))):
        digest.update(part.encode())
        digest.update(b"\0")
    return digest.hexdigest()


def build(source: str, libraries: tuple = (), flags: tuple = ()) -> Path:
    """The path of the shared library compiled from ``source``, compiling it unless cached.

    ``libraries``: linker options before ``-lm`` (e.g. ``("-lmvec",)``); ``flags``: options
    after :data:`FLAGS` (optimisation switches that change no value).

    Raises
    ------
    CompilerNotFound
        Without a compiler, or when compiling fails (the message quotes the compiler's output).
    """
    compiler, _ = find_compiler()
    directory = cache_dir()
    key = library_key(source, libraries, flags)
    target = directory / f"ra_{key[:32]}.so"
    if target.exists():
        return target
    fd, c_path = tempfile.mkstemp(suffix=".c", prefix=f".ra_{key[:16]}_", dir=directory)
    so_path = c_path[:-2] + ".so"
    try:
        with os.fdopen(fd, "w") as handle:
            handle.write(source)
        result = subprocess.run([compiler, *FLAGS, *flags, "-o", so_path, c_path, *libraries, "-lm"], capture_output=True, text=True)
        if result.returncode != 0:
            raise CompilerNotFound(
                f"the C compiler {compiler} failed on generated code (exit {result.returncode}): "
                f"{result.stderr.strip()[:2000]}; please report this, and use the JAX backend meanwhile")
        os.replace(so_path, target)
        os.replace(c_path, target.with_suffix(".c"))    # kept beside the library, for reading
    finally:
        for leftover in (c_path, so_path):
            if os.path.exists(leftover):
                os.unlink(leftover)
    return target


@functools.lru_cache(maxsize=256)
def load(path: str) -> ctypes.CDLL:
    """The shared library at ``path``, loaded once per process (``ctypes.CDLL`` releases the GIL on calls)."""
    return ctypes.CDLL(path)
