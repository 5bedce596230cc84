"""The on-disk cache of precomputed references: a second process reads the samples, no JAX trace.

A precomputed reference (:func:`~robotadapt.reference.admittance`) is a pure function of its
inputs, but computing it in a fresh process costs a JAX trace and lowering of the whole
integrator (most of a second for the thesis push), more than a short run itself. Its samples
are stored here under a key of *everything* that determines them:

* the generator's name and :data:`FORMAT`;
* the versions of JAX, jaxlib, equinox and NumPy, the device JAX computes on and ``XLA_FLAGS``,
  and the machine (architecture and the CPU's instruction-set flags, which XLA's CPU code
  generation follows);
* a hash of the sources of robotadapt's physics and of the modules defining the inputs'
  classes (:func:`robotadapt._source.source_hash`, as for the cached loop graphs):
  any change of the code that computes the samples is a new key;
* the inputs' tree structure with their static fields (joint kinds, push shapes, rows), and
  every array leaf's dtype, shape and bytes (the numbers exactly, not a printout).

An entry is written only after the generator succeeded (its checks passed), so a hit returns
exactly the arrays the generator returned for the same inputs, bit for bit. Inputs that the key
cannot see completely are never cached: a class from outside robotadapt (a user's own force
profile or task map, whose code the key cannot hash), a static field whose text shows an object
address or is truncated, traced values (under ``jit``/``vmap``), or a leaf that is not a number.

Files: ``<native cache>/references/<sha256>.npz`` (:func:`robotadapt.native.cache_dir`, which
follows ``ROBOTADAPT_CACHE_DIR``; with the cache off, a private directory of the process),
written to a temporary file and renamed into place, so concurrent processes read either nothing
or a whole entry; an entry that cannot be read, or has other arrays than expected, is recomputed
and rewritten. The directory is kept under :data:`MAX_BYTES`: a read marks an entry as used
(its modification time), and storing a new one deletes the least recently used beyond the bound.
"""

from __future__ import annotations

import functools
import hashlib
import os
import platform
import tempfile
from collections.abc import Callable, Sequence
from pathlib import Path

import numpy as np

FORMAT = 1
"""Version of the entries' layout (part of every key)."""
MAX_BYTES = 256 * 2**20
"""Largest total size of the entries (bytes): storing one more deletes the least recently used
beyond it, so a sweep over reference parameters (a new trajectory per point, ~1 MB per 10 s
run at 1 kHz) cannot fill the disk."""


@functools.lru_cache(maxsize=1)
def machine_text() -> str:
    """The architecture and the CPU's instruction-set flags (Linux ``/proc/cpuinfo``), as one line.

    Examples
    --------
    >>> machine_text() == machine_text() and platform.machine() in machine_text()
    True
    """
    flags = ""
    try:
        with open("/proc/cpuinfo", encoding="ascii", errors="replace") as handle:
            flags = next((line.split(":", 1)[1].strip() for line in handle if line.startswith(("flags", "Features"))),
                         "")
    except OSError:
        pass
    return f"{platform.machine()} {platform.processor()} {hashlib.sha256(flags.encode()).hexdigest()}"


def _leaf_bytes(leaf) -> bytes | None:
    """``dtype shape bytes`` of a concrete numeric leaf, ``None`` for anything else (a tracer, an object)."""
    import jax

    if isinstance(leaf, jax.core.Tracer):
        return None
    if isinstance(leaf, (bool, int, float, str)):
        return f"{type(leaf).__name__} {leaf!r}".encode()
    if not isinstance(leaf, (np.ndarray, np.generic, jax.Array)):
        return None
    array = np.asarray(leaf)
    if array.dtype.kind not in "biuf":
        return None
    return f"{array.dtype.str} {array.shape} ".encode() + np.ascontiguousarray(array).tobytes()


def reference_key(name: str, inputs) -> str | None:
    """The cache key of ``name`` evaluated on the pytree ``inputs`` (module docstring), or ``None``.

    Parameters
    ----------
    name : str
        The generator (e.g. ``"admittance"``).
    inputs : pytree
        Everything its result depends on: equinox modules of robotadapt, arrays, numbers,
        strings, ``None``.

    Returns
    -------
    str or None
        64 hex digits; ``None`` when the key cannot capture the inputs safely.

    Examples
    --------
    >>> import jax.numpy as jnp
    >>> key = reference_key("example", (jnp.array([1.0, 2.0]), 3))
    >>> len(key), key == reference_key("example", (jnp.array([1.0, 2.0]), 3))
    (64, True)
    >>> key == reference_key("example", (jnp.array([1.0, 2.0 + 1e-15]), 3))
    False
    >>> reference_key("example", (lambda t: t,)) is None   # code the key cannot see
    True
    """
    import equinox as eqx
    import jax
    import jaxlib

    from .._source import is_ours, node_types, source_hash

    types = node_types(inputs)
    allowed = (type(None), bool, int, float, str, tuple, list, dict, np.ndarray, np.generic, jax.Array)
    if any(not (is_ours(kind) or issubclass(kind, allowed)) for kind in types):
        return None
    leaves, treedef = jax.tree.flatten(inputs)
    data = [_leaf_bytes(leaf) for leaf in leaves]
    if any(item is None for item in data):
        return None
    structure = str(treedef)
    if " at 0x" in structure or "..." in structure:   # an object address or a truncated array: not a stable key
        return None
    digest = hashlib.sha256()
    for part in (f"format {FORMAT}", f"generator {name}", f"jax {jax.__version__}", f"jaxlib {jaxlib.__version__}",
                 f"equinox {eqx.__version__}", f"numpy {np.__version__}", f"machine {machine_text()}",
                 f"device {jax.devices()[0].platform} {jax.devices()[0].device_kind}",
                 f"xla flags {os.environ.get('XLA_FLAGS', '')}", f"x64 {jax.config.jax_enable_x64}",
                 f"robotadapt {source_hash(tuple(sorted({kind.__module__ for kind in types if is_ours(kind)})))}",
                 "types " + " ".join(sorted(f"{kind.__module__}.{kind.__qualname__}" for kind in types)),
                 "tree " + structure):
        digest.update(part.encode())
        digest.update(b"\0")
    for item in data:
        digest.update(hashlib.sha256(item).digest())
    return digest.hexdigest()


def _path(key: str) -> Path:
    from ..native._build import cache_dir

    directory = cache_dir() / "references"
    directory.mkdir(parents=True, exist_ok=True)
    return directory / f"{key}.npz"


def load(key: str, names: Sequence[str]) -> dict | None:
    """The arrays stored under ``key`` (exactly ``names``), or ``None`` (missing, unreadable or other arrays)."""
    try:
        path = _path(key)
        with np.load(path, allow_pickle=False) as entry:
            if sorted(entry.files) != sorted(names):
                return None
            arrays = {name: entry[name] for name in names}
    except (OSError, ValueError, EOFError, KeyError):
        return None
    try:
        os.utime(path)   # recently used: the last to be pruned
    except OSError:
        pass
    return arrays


def prune(directory: Path, limit: int | None = None) -> None:
    """Delete the least recently used entries of ``directory`` until they total at most ``limit`` bytes
    (default :data:`MAX_BYTES`)."""
    limit = MAX_BYTES if limit is None else limit
    entries = []
    for path in directory.glob("*.npz"):
        try:
            status = path.stat()
        except OSError:   # deleted by another process meanwhile
            continue
        entries.append((status.st_mtime, status.st_size, path))
    total = sum(size for _, size, _ in entries)
    for _, size, path in sorted(entries, key=lambda entry: entry[0]):
        if total <= limit:
            break
        try:
            path.unlink()
        except OSError:
            pass
        total -= size


def store(key: str, arrays: dict) -> None:
    """Write ``arrays`` (name -> array) under ``key`` atomically (a temporary file renamed into place).

    A cache that cannot be written (a read-only or full disk) is skipped: it costs the next
    process a recomputation, nothing else.
    """
    temporary = None
    try:
        target = _path(key)
        fd, temporary = tempfile.mkstemp(suffix=".tmp", prefix=f".{key[:16]}_", dir=target.parent)
        with os.fdopen(fd, "wb") as handle:
            np.savez(handle, **{name: np.asarray(value) for name, value in arrays.items()})
        os.replace(temporary, target)
        prune(target.parent)
    except OSError:
        pass
    finally:
        if temporary is not None and os.path.exists(temporary):
            os.unlink(temporary)


def cached_arrays(name: str, inputs, names: Sequence[str], compute: Callable[[], dict]) -> dict:
    """``compute()`` (a dict with exactly the arrays ``names``), read from the disk cache when it holds ``inputs``' entry.

    ``compute`` runs when the key cannot be formed (:func:`reference_key` is ``None``) or no
    valid entry exists; its result is then stored (unless it is traced). It must raise for
    inputs it rejects, so only results of accepted inputs are ever stored. Tested in
    ``tests/test_startup.py`` (a second process reads the entry without tracing).
    """
    import jax

    key = reference_key(name, inputs)
    if key is not None:
        found = load(key, names)
        if found is not None:
            return found
    result = compute()
    if key is not None and not any(isinstance(value, jax.core.Tracer) for value in result.values()):
        store(key, result)   # (concrete inputs give traced results inside an enclosing jit: nothing to store)
    return result
