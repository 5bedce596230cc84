"""What robotadapt's on-disk caches key their entries on: the hash of the code that computes them.

Used by the cached loop graphs (:mod:`robotadapt.native._graphs`) and the cached references
(:mod:`robotadapt.reference._cache`): an entry is valid only for the exact sources of the
physics (:data:`CORE`) and of the modules defining its inputs' classes.
"""

from __future__ import annotations

import functools
import hashlib
from pathlib import Path

import jax


CORE = ("control", "dynamics", "model", "native", "reference", "sim")
"""The subpackages (with ``_jax.py``, ``errors.py``, ``limits.py``) whose code builds every loop's
graph: their sources are part of every key."""


@functools.lru_cache(maxsize=64)
def source_hash(modules: tuple = ()) -> str:
    """SHA-256 of the sources of robotadapt's :data:`CORE` subpackages and of ``modules`` (dotted names).

    ``modules`` are the modules defining the classes of a run's pytrees (e.g. a plant's
    constraint in ``robotadapt.sam``): the code whose methods the trace runs besides the core;
    each enters with its whole top-level subpackage (all of ``robotadapt/sam/``).
    The rest of the package (commands, configuration, reports, studies, tuning) builds the
    run's objects, whose content the key records, and does not enter the trace.
    """
    root = Path(__file__).resolve().parent
    paths = {path for name in CORE for path in (root / name).rglob("*.py")}
    paths |= {root / name for name in ("_jax.py", "errors.py", "limits.py")}
    for module in modules:
        # The module's whole top-level subpackage: its classes read constants and helpers from
        # their siblings (the SAM's constraint reads sam/_data.py), not only from their own file.
        top = module.split(".")[1:2]
        if not top:
            continue
        package = root / top[0]
        paths |= set(package.rglob("*.py")) if package.is_dir() else {package.with_suffix(".py")}
    digest = hashlib.sha256()
    for path in sorted(p for p in paths if p.exists()):
        digest.update(str(path.relative_to(root)).encode())
        digest.update(b"\0")
        digest.update(path.read_bytes())
        digest.update(b"\0")
    return digest.hexdigest()


def is_ours(kind) -> bool:
    """Whether class ``kind`` is defined in robotadapt (its code is in :func:`source_hash`)."""
    module = getattr(kind, "__module__", "") or ""
    return module == "robotadapt" or module.startswith("robotadapt.")


def node_types(tree) -> set:
    """The types of every node and leaf of ``tree`` (``is_leaf`` sees each subtree)."""
    seen = set()

    def visit(node):
        seen.add(type(node))
        return False

    jax.tree.flatten(tree, is_leaf=visit)
    return seen
