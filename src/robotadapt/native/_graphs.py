"""The on-disk cache of traced closed loops: a second process skips the trace and the compile.

Tracing a closed loop to its scalar graph and emitting C costs seconds in a fresh process (most
of it JAX's first trace); compiling the C is cached by :func:`robotadapt.native._build.build`.
This module caches what the trace produced -- the generated source and the layout of the
loop's state and records (:class:`~robotadapt.native._program.LoopProgram`'s
:meth:`~robotadapt.native._program.LoopProgram.layout`) -- under a key computed from the run's
*structure* without tracing (:func:`structure_key`):

* the tree structures (with their static fields: joint kinds, law options, names) of the
  run's array inputs and of its static part, the shapes and dtypes of the inputs, the static
  leaves' values, the models' geometry (:class:`~robotadapt.sim._structure.Structure`, by
  value), the sensor kind, ``substeps`` and the number of coordinates;
* the versions of JAX, equinox and NumPy, and a hash of the sources of robotadapt's physics
  (:data:`robotadapt._source.CORE`) and of the modules defining the run's classes (:func:`robotadapt._source.source_hash`), so a
  change of the code that builds the graph is a new key.

A run is cached only when every part of it is known to the key: every class of its pytrees
and every static leaf comes from robotadapt itself (or is a plain number, string, bool or
``None``), and no text of the key shows an object address. A user-defined controller class,
whose code the key cannot see, is traced in every process (the in-process cache still holds).

Files: ``<native cache>/graphs/<sha256>.pkl`` (:func:`robotadapt.native.cache_dir`, which
follows ``ROBOTADAPT_CACHE_DIR``), written to a temporary file in that directory and renamed
into place (atomic on POSIX), so concurrent processes read either nothing or a whole entry; an
entry that cannot be read is ignored and rewritten.
"""

from __future__ import annotations

import enum
import hashlib
import os
import pickle
import tempfile
from pathlib import Path

import jax

from .._source import is_ours, node_types, source_hash
from ._build import cache_dir

FORMAT = 1
"""Version of the entries' layout (part of every key)."""

_PLAIN = (type(None), bool, int, float, str)


def _static_text(leaf) -> str | None:
    """The exact text of a static leaf, or ``None`` when the key cannot capture it."""
    if isinstance(leaf, _PLAIN):
        return repr(leaf)
    if isinstance(leaf, enum.Enum):
        return f"{type(leaf).__module__}.{type(leaf).__qualname__}.{leaf.name}"
    if isinstance(leaf, tuple) and all(isinstance(item, _PLAIN) for item in leaf):
        return repr(leaf)
    if is_ours(type(leaf)) and type(leaf).__repr__ is not object.__repr__:
        return f"{type(leaf).__module__}.{type(leaf).__qualname__}:{leaf!r}"
    return None


def structure_key(dynamic, static_tree, splits, sensor_static, substeps: int, n_coordinates: int,
                  summary=None) -> str | None:
    """The cache key of a run structure (module docstring), or ``None`` when it cannot be keyed safely.

    Parameters
    ----------
    dynamic : pytree
        One run's array inputs (arrays or ``jax.ShapeDtypeStruct``; values unused).
    static_tree : pytree
        The run's static part (``robotadapt.sim.batch._Static.tree``).
    splits : tuple
        The plant's and the controller model's ``(treedef, Structure)``.
    sensor_static : pytree
        The sensor options without their arrays.
    substeps, n_coordinates : int
    summary : optional
        The metrics the loop accumulates (a frozen dataclass of robotadapt's, keyed by its
        ``repr`` and its module's source), or ``None``.

    Returns
    -------
    str or None
        64 hex digits.
    """
    import equinox as eqx
    import numpy as np

    types = set()
    for tree in (dynamic, static_tree, sensor_static):
        types |= node_types(tree)
    if summary is not None:
        if not is_ours(type(summary)):
            return None
        types.add(type(summary))
    allowed = _PLAIN + (tuple, list, dict, np.ndarray, jax.ShapeDtypeStruct, jax.Array)
    if any(not (is_ours(kind) or issubclass(kind, allowed)) for kind in types):
        return None
    statics = [_static_text(leaf) for leaf in jax.tree.leaves(static_tree) + jax.tree.leaves(sensor_static)]
    if any(text is None for text in statics):
        return None
    parts = [
        f"format {FORMAT}", f"jax {jax.__version__}", f"equinox {eqx.__version__}", f"numpy {np.__version__}",
        f"robotadapt {source_hash(tuple(sorted({kind.__module__ for kind in types if is_ours(kind)})))}",
        "types " + " ".join(sorted(f"{kind.__module__}.{kind.__qualname__}" for kind in types)),
        "dynamic " + str(jax.tree.structure(dynamic)),
        "shapes " + repr([(tuple(np.shape(leaf)), str(np.dtype(leaf.dtype))) for leaf in jax.tree.leaves(dynamic)]),
        "static " + str(jax.tree.structure(static_tree)), "statics " + repr(statics),
        "sensor " + str(jax.tree.structure(sensor_static)),
        f"substeps {int(substeps)}", f"coordinates {int(n_coordinates)}",
        f"summary {summary!r}",
    ]
    for treedef, structure in splits:
        parts.append("split " + str(treedef))
        parts.append("geometry " + hashlib.sha256(repr(structure._key).encode()).hexdigest())
    text = "\n".join(parts)
    if " at 0x" in text or "..." in text:   # an object address or a truncated array: not a stable key
        return None
    return hashlib.sha256(text.encode()).hexdigest()


def _path(key: str) -> Path:
    directory = cache_dir() / "graphs"
    directory.mkdir(parents=True, exist_ok=True)
    return directory / f"{key}.pkl"


def load(key: str):
    """The entry stored under ``key``, or ``None`` (missing or unreadable)."""
    try:
        with open(_path(key), "rb") as handle:
            entry = pickle.load(handle)
    except (OSError, EOFError, pickle.UnpicklingError, AttributeError, ImportError, TypeError, ValueError):
        return None
    return entry if isinstance(entry, dict) and entry.get("format") == FORMAT else None


def store(key: str, entry: dict) -> None:
    """Write ``entry`` under ``key`` atomically (a temporary file renamed into place)."""
    target = _path(key)
    fd, temporary = tempfile.mkstemp(suffix=".tmp", prefix=f".{key[:16]}_", dir=target.parent)
    try:
        with os.fdopen(fd, "wb") as handle:
            pickle.dump({**entry, "format": FORMAT}, handle, protocol=pickle.HIGHEST_PROTOCOL)
        os.replace(temporary, target)
    finally:
        if os.path.exists(temporary):
            os.unlink(temporary)
