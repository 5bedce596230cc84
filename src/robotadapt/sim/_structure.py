"""A model's geometry split from its parameters, so the compiled loop folds it as constants.

:func:`split_structure` takes out of a model the array leaves its parameters do not depend on
(DH constants, gravity, parameter maps) as a hashable :class:`Structure`, which the jit cache
keys on; :func:`merge_structure` puts them back inside the compiled function. :func:`split_parts`
does it for a plant and a controller's model, remembered per model's leaf objects
(:func:`_split_structure_of`) so batches and sweeps split each model once.
"""

from __future__ import annotations

from collections.abc import Callable

import equinox as eqx
import jax
import numpy as np


class Structure:
    """The array leaves of a model that its :attr:`~AbstractModel.parameters` do not depend on.

    DH constants, gravity, the affine map of a linear-in-parameters model: numbers that fix
    the model's geometry rather than its parameters. Compiled as constants, they let the
    scalarized step fold ``cos(0)``, ``sin(pi/2)`` and the zero entries of a parameter map; a
    different geometry compiles anew (it is part of the jit cache key), a different parameter
    value does not. Hashable by value.
    """

    def __init__(self, leaves):
        self.leaves = tuple(None if leaf is None else np.asarray(leaf) for leaf in leaves)
        self._key = tuple(None if leaf is None else (leaf.shape, leaf.dtype.str, leaf.tobytes()) for leaf in self.leaves)

    def __hash__(self):
        return hash(self._key)

    def __eq__(self, other):
        return isinstance(other, Structure) and self._key == other._key


_FIXED_POSITIONS: dict = {}


def _fixed_positions(leaves, treedef):
    """Positions of the array leaves ``parameters`` does not depend on (cached per tree structure)."""
    array_positions = [i for i, leaf in enumerate(leaves) if eqx.is_array(leaf)]
    key = (treedef, tuple((np.shape(leaves[i]), str(leaves[i].dtype)) for i in array_positions))
    if key not in _FIXED_POSITIONS:
        def parameters(*arrays):
            rebuilt = list(leaves)
            for position, array in zip(array_positions, arrays):
                rebuilt[position] = array
            return jax.tree.unflatten(treedef, rebuilt).parameters

        closed = jax.make_jaxpr(parameters)(*[leaves[i] for i in array_positions])
        used = {id(v) for eqn in closed.jaxpr.eqns for v in eqn.invars} | {id(v) for v in closed.jaxpr.outvars}
        if len(_FIXED_POSITIONS) > 256:
            _FIXED_POSITIONS.clear()
        _FIXED_POSITIONS[key] = tuple(position for position, var in zip(array_positions, closed.jaxpr.invars)
                                      if id(var) not in used)
    return _FIXED_POSITIONS[key]


def split_structure(model):
    """``(rest, split)``: ``model`` without its geometry leaves, and those leaves as a :class:`Structure`.

    ``merge_structure(rest, split)`` rebuilds ``model``. A leaf belongs to the structure when
    ``model.parameters`` does not depend on it (found once per tree structure by tracing
    ``parameters``) and its value is known (not traced).
    """
    leaves, treedef = jax.tree.flatten(model)
    fixed = {i for i in _fixed_positions(leaves, treedef) if not isinstance(leaves[i], jax.core.Tracer)}
    rest = [_MOVED if i in fixed else leaf for i, leaf in enumerate(leaves)]
    structure = Structure([leaves[i] if i in fixed else None for i in range(len(leaves))])
    return jax.tree.unflatten(treedef, rest), (treedef, structure)


class _Moved:
    """Placeholder for a leaf moved into a :class:`Structure` (static, hashable by identity)."""

    def __repr__(self):
        return "<moved to Structure>"


_MOVED = _Moved()


def merge_structure(rest, split):
    """Inverse of :func:`split_structure`: put the structure leaves (NumPy constants) back into ``rest``."""
    treedef, structure = split
    leaves = jax.tree.leaves(rest)
    merged = [fixed if fixed is not None else leaf for leaf, fixed in zip(leaves, structure.leaves)]
    return jax.tree.unflatten(treedef, merged)


def _memo_by_identity(cache: dict, objects: tuple, build: Callable, limit: int = 1024):
    """``build()``, remembered in ``cache`` for these very ``objects`` (compared by identity).

    The objects are kept alive with the entry, so an ``id`` is never reused for another object
    while its entry exists; the cache is emptied when it outgrows ``limit``.
    """
    key = tuple(map(id, objects))
    hit = cache.get(key)
    if hit is None or any(kept is not given for kept, given in zip(hit[0], objects)):
        if len(cache) > limit:
            cache.clear()
        hit = cache[key] = (objects, build())
    return hit[1]


_SPLIT_MODELS: dict = {}


def _split_structure_of(model):
    """:func:`split_structure`, remembered per tree structure and leaf objects: runs made by
    ``eqx.tree_at`` or built from equal settings hold copies of one model whose leaves are the very
    same arrays (the copy's split is the original's), and batches and sweeps share their models."""
    leaves, treedef = jax.tree.flatten(model)
    key = (treedef, tuple(map(id, leaves)))
    hit = _SPLIT_MODELS.get(key)
    if hit is None or any(kept is not leaf for kept, leaf in zip(hit[0], leaves)):
        if len(_SPLIT_MODELS) > 1024:
            _SPLIT_MODELS.clear()
        hit = _SPLIT_MODELS[key] = (leaves, split_structure(model))
    return hit[1]


def _with_model(controller, model):
    """``eqx.tree_at(lambda c: c.model, controller, model)`` (a copy of ``controller`` whose ``model`` field is
    ``model``), by one level of flattening instead of ``tree_at``'s walk of the whole controller (~0.6 ms)."""
    children, treedef = jax.tree_util.tree_flatten_with_path(controller, is_leaf=lambda node: node is not controller)
    fields = [i for i, (path, _) in enumerate(children) if path == (jax.tree_util.GetAttrKey("model"),)]
    if len(fields) != 1:
        return eqx.tree_at(lambda c: c.model, controller, model)
    leaves = [leaf for _, leaf in children]
    leaves[fields[0]] = model
    return jax.tree.unflatten(treedef, leaves)


def split_parts(plant, controller):
    """:func:`split_structure` of the plant and of the controller's model, each remembered
    (:func:`_split_structure_of`), so a run costs one :func:`_with_model`.

    Returns ``(plant_rest, controller_rest, splits)``, the first three arguments of
    :func:`robotadapt.sim.simulate._simulate_structured`.
    """
    plant_rest, plant_split = _split_structure_of(plant)
    model_rest, model_split = _split_structure_of(controller.model)
    return plant_rest, _with_model(controller, model_rest), (plant_split, model_split)


def _static_key(value):
    """A hashable key of a static (non-array) leaf; functions compare by code and captured values."""
    if callable(value) and hasattr(value, "__code__"):
        cells = tuple(_static_key(cell.cell_contents) for cell in (value.__closure__ or ()))
        return ("function", value.__code__, cells, _static_key(value.__defaults__))
    if isinstance(value, (tuple, list)):
        return (type(value).__name__,) + tuple(_static_key(v) for v in value)
    try:
        hash(value)
        return value
    except TypeError:
        return ("id", id(value))


class _Static:
    """The static part of a batch, hashed by :func:`_static_key` so equal code means one program."""

    def __init__(self, tree):
        self.tree = tree
        self._key = (jax.tree.structure(tree), _static_key(jax.tree.leaves(tree)))

    def __hash__(self):
        return hash(self._key)

    def __eq__(self, other):
        return isinstance(other, _Static) and self._key == other._key
