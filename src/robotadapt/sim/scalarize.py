"""Evaluate a JAX function element by element: every small array becomes a tuple of scalars.

The closed loop works on tiny arrays (2 coordinates, 3-vectors, 2x2 matrices). On the CPU,
XLA turns each operation on such arrays into its own kernel, and inside a ``lax.scan`` the
cost of launching thousands of tiny kernels per sample dwarfs the arithmetic. Under ``vmap``
the arrays become ``(batch, 2)``, ``(batch, 2, 2)``... whose short minor dimensions defeat
vectorisation.

:func:`scalarize` removes both problems without rewriting the physics. It traces a function
to a jaxpr once and re-evaluates that jaxpr with every array replaced by a NumPy object
array of *scalars*: elementwise operations are applied scalar by scalar, structural ones
(``reshape``, ``slice``, ``concatenate``, ``transpose``, ``broadcast``, ``stack``) only move
references and cost nothing, contractions (``dot_general``, reductions) are expanded into
sums of products. What reaches XLA is one flat graph of scalar operations that fuses into a
few kernels; under ``vmap`` every scalar becomes one contiguous ``(batch,)`` vector.

Values known at trace time (the literal ``0`` and ``1`` of unit vectors, identity matrices,
zero velocities of a mass-matrix column) are folded: ``0 * x -> 0``, ``1 * x -> x``,
``x + 0 -> x``. This is where a mass matrix computed as inverse dynamics on unit
accelerations sheds its dead arithmetic. (Folding ``0 * x`` to ``0`` drops a NaN in ``x``;
the simulator checks the *state* for non-finite values, which this cannot hide.)

An operation without an elementwise rule (a ``while`` loop, a gather with traced indices,
random-number generation) is evaluated as it is: its operands are stacked back into arrays,
the primitive is bound, and its results are split into scalars again. The answer is the same;
only the speed differs.
"""

from __future__ import annotations

import math
from collections.abc import Callable

import jax
import jax.numpy as jnp
import numpy as np
from jax.extend import core as jcore

# Operations that act on each element independently (operands broadcast to one shape).
_ELEMENTWISE = frozenset({
    "abs", "acos", "acosh", "add", "add_any", "and", "asin", "asinh", "atan", "atan2", "atanh", "cbrt",
    "ceil", "clamp", "conj", "convert_element_type", "copy", "copy_p", "cos", "cosh", "digamma", "div",
    "eq", "erf", "erf_inv", "erfc", "exp", "exp2", "expm1", "floor", "ge", "gt", "imag", "integer_pow",
    "is_finite", "le", "lgamma", "log", "log1p", "logistic", "lt", "max", "min", "mul", "ne", "neg",
    "nextafter", "not", "or", "population_count", "pow", "real", "reduce_precision", "rem", "round",
    "rsqrt", "select_n", "shift_left", "shift_right_arithmetic", "shift_right_logical", "sign", "sin",
    "sinh", "sqrt", "square", "stop_gradient", "sub", "tan", "tanh", "xor",
})

# Primitives whose only job is to call a sub-jaxpr: evaluated inline.
_CALLS = {
    "pjit": "jaxpr", "jit": "jaxpr", "closed_call": "call_jaxpr", "core_call": "call_jaxpr",
    "custom_jvp_call": "call_jaxpr", "custom_vjp_call": "call_jaxpr", "custom_vjp_call_jaxpr": "fun_jaxpr",
    "remat": "jaxpr", "checkpoint": "jaxpr", "custom_lin": None,
}

_REDUCTIONS = {"reduce_sum": "add", "reduce_max": "max", "reduce_min": "min", "reduce_prod": "mul",
               "reduce_and": "and", "reduce_or": "or"}


def _is_known(x) -> bool:
    """Whether a scalar is a value known at trace time (a NumPy scalar), not a traced one."""
    return isinstance(x, np.generic)


def _from_list(items, shape) -> np.ndarray:
    """An object array of ``shape`` holding ``items`` (row-major) as they are.

    Filled through a 1-D array: assigning into a 0-d object array would make NumPy try to
    convert a traced value to an array.
    """
    out = np.empty(len(items), dtype=object)
    for i, item in enumerate(items):
        out[i] = item
    return out.reshape(shape)


def _objects(values) -> np.ndarray:
    """A NumPy object array holding the elements of ``values`` (NumPy scalars stay NumPy scalars)."""
    array = np.asarray(values)
    flat = array.reshape(-1)
    return _from_list([flat[i] for i in range(flat.size)], array.shape)


def _known_result(value, dtype):
    return np.asarray(value, dtype=dtype)[()]


class _Binary:
    """Elementwise ``add``, ``sub``, ``mul``, ``div`` with constant folding of 0 and 1."""

    @staticmethod
    def fold(name, a, b, dtype):
        ka, kb = _is_known(a), _is_known(b)
        if name in ("add", "add_any"):
            if kb and b == 0:
                return a
            if ka and a == 0:
                return b
        elif name == "sub":
            if kb and b == 0:
                return a
            if ka and a == 0:
                return _apply(jax.lax.neg_p, {}, (b,), dtype)
        elif name == "mul":
            if (ka and a == 0) or (kb and b == 0):
                return _known_result(0, dtype)
            if ka and a == 1:
                return b
            if kb and b == 1:
                return a
        elif name == "div":
            if kb and b == 1:
                return a
            if ka and a == 0 and not kb:
                return _known_result(0, dtype)
        return None


# NumPy equivalents used to fold operations on known floating-point values at trace time.
_NUMPY = {
    "add": np.add, "add_any": np.add, "sub": np.subtract, "mul": np.multiply, "div": np.divide,
    "neg": np.negative, "sin": np.sin, "cos": np.cos, "sqrt": np.sqrt, "square": np.square,
    "abs": np.abs, "max": np.maximum, "min": np.minimum, "exp": np.exp, "log": np.log,
    "eq": np.equal, "ne": np.not_equal, "lt": np.less, "le": np.less_equal, "gt": np.greater,
    "ge": np.greater_equal,
}


def _fold(primitive, params, scalars, dtype):
    """The value of an elementwise operation on known scalars."""
    floating = all(np.issubdtype(np.asarray(s).dtype, np.floating) for s in scalars)
    if floating and primitive.name in _NUMPY:
        with np.errstate(all="ignore"):
            return _known_result(_NUMPY[primitive.name](*scalars), dtype)
    if primitive.name == "convert_element_type":
        return _known_result(scalars[0], dtype)
    with jax.ensure_compile_time_eval():
        value = primitive.bind(*(np.asarray(s) for s in scalars), **params)
    return _known_result(value, dtype)


def _apply(primitive, params, scalars, dtype):
    """Bind an elementwise primitive to scalars, folding what is known."""
    name = primitive.name
    if all(_is_known(s) for s in scalars):
        return _fold(primitive, params, scalars, dtype)
    if len(scalars) == 2 and name in ("add", "add_any", "sub", "mul", "div"):
        folded = _Binary.fold(name, scalars[0], scalars[1], dtype)
        if folded is not None:
            return folded
    if name == "select_n":
        which, *cases = scalars
        if _is_known(which):
            return cases[int(which)]
        if all(case is cases[0] for case in cases[1:]):
            return cases[0]
    if name == "neg" and _is_known(scalars[0]):
        return _known_result(-scalars[0], dtype)
    if name == "integer_pow" and params.get("y") == 1:
        return scalars[0]
    if name in ("convert_element_type", "copy", "copy_p", "reduce_precision") and not _is_known(scalars[0]):
        if getattr(scalars[0], "dtype", None) == dtype:
            return scalars[0]
    operands = [jnp.asarray(s) if _is_known(s) else s for s in scalars]
    return primitive.bind(*operands, **params)


def _assemble(elements: np.ndarray, aval):
    """An array (of ``aval``'s shape and dtype) from an object array of scalars."""
    flat = list(elements.reshape(-1))
    if all(_is_known(e) for e in flat):
        return jnp.asarray(np.array(flat, dtype=aval.dtype).reshape(aval.shape))
    if aval.shape == ():
        return flat[0] if not _is_known(flat[0]) else jnp.asarray(flat[0])
    parts = [jnp.asarray(e, dtype=aval.dtype) if _is_known(e) else e for e in flat]
    return jnp.stack(parts).reshape(aval.shape)


def _split(array) -> np.ndarray:
    """An object array of the scalars of ``array``."""
    shape = np.shape(array)
    if shape == ():
        return _from_list([array], ())
    flat = jnp.reshape(array, (-1,))
    return _from_list([flat[i] for i in range(math.prod(shape))], shape)


def _elementwise(eqn, operands):
    dtype = eqn.outvars[0].aval.dtype
    shape = eqn.outvars[0].aval.shape
    broadcast = [np.broadcast_to(x, shape).reshape(-1) for x in operands]
    size = math.prod(shape)
    items = [_apply(eqn.primitive, eqn.params, tuple(b[i] for b in broadcast), dtype) for i in range(size)]
    return [_from_list(items, shape)]


def _sum(terms, dtype):
    total = None
    for term in terms:
        if _is_known(term) and term == 0:
            continue
        total = term if total is None else _apply(jax.lax.add_p, {}, (total, term), dtype)
    return _known_result(0, dtype) if total is None else total


def _dot_general(eqn, lhs, rhs):
    (lc, rc), (lb, rb) = eqn.params["dimension_numbers"]
    dtype = eqn.outvars[0].aval.dtype
    lf = [d for d in range(lhs.ndim) if d not in lc and d not in lb]
    rf = [d for d in range(rhs.ndim) if d not in rc and d not in rb]
    a = np.transpose(lhs, list(lb) + lf + list(lc))
    b = np.transpose(rhs, list(rb) + rf + list(rc))
    batch = a.shape[:len(lb)]
    a_free, b_free = a.shape[len(lb):len(lb) + len(lf)], b.shape[len(rb):len(rb) + len(rf)]
    k = int(np.prod(a.shape[len(lb) + len(lf):], dtype=int))
    a = a.reshape(batch + a_free + (k,))
    b = b.reshape(batch + b_free + (k,))
    items = []
    for bi in np.ndindex(*batch):
        for ai in np.ndindex(*a_free):
            for ci in np.ndindex(*b_free):
                x, y = a[bi + ai], b[bi + ci]
                items.append(_sum([_apply(jax.lax.mul_p, {}, (x[j], y[j]), dtype) for j in range(k)], dtype))
    return [_from_list(items, batch + a_free + b_free)]


def _reduce(eqn, operand):
    axes = tuple(eqn.params["axes"])
    dtype = eqn.outvars[0].aval.dtype
    keep = [d for d in range(operand.ndim) if d not in axes]
    moved = np.transpose(operand, keep + list(axes))
    out_shape = moved.shape[:len(keep)]
    moved = moved.reshape(out_shape + (-1,))
    combine = getattr(jax.lax, _REDUCTIONS[eqn.primitive.name] + "_p")
    results = []
    for index in np.ndindex(*out_shape):
        items = list(moved[index])
        if eqn.primitive.name == "reduce_sum":
            results.append(_sum(items, dtype))
            continue
        value = items[0]
        for item in items[1:]:
            value = _apply(combine, {}, (value, item), dtype)
        results.append(value)
    return [_from_list(results, out_shape)]


def _pad(eqn, operand, padding_value):
    config = eqn.params["padding_config"]
    value = padding_value[()]
    shape = eqn.outvars[0].aval.shape
    # Place the operand on an interior-dilated grid, then crop or extend each edge.
    dilated_shape = tuple(n + max(n - 1, 0) * int(interior) for n, (_, _, interior) in zip(operand.shape, config))
    dilated = _from_list([value] * math.prod(dilated_shape), dilated_shape)
    dilated[tuple(slice(None, None, int(interior) + 1) for (_, _, interior) in config)] = operand
    out = _from_list([value] * math.prod(shape), shape)
    source, target = [], []
    for n, (low, high, _) in zip(dilated_shape, config):
        low = int(low)
        start_source, start_target = max(-low, 0), max(low, 0)
        length = n - start_source + min(int(high), 0)
        source.append(slice(start_source, start_source + max(length, 0)))
        target.append(slice(start_target, start_target + max(length, 0)))
    out[tuple(target)] = dilated[tuple(source)]
    return [out]


def _structural(eqn, operands):
    """Shape-only primitives on object arrays; ``None`` if ``eqn`` is not one of them."""
    name, params = eqn.primitive.name, eqn.params
    x = operands[0] if operands else None
    if name == "broadcast_in_dim":
        shape, dims = params["shape"], params["broadcast_dimensions"]
        expanded = [1] * len(shape)
        for axis, dim in zip(range(x.ndim), dims):
            expanded[dim] = x.shape[axis]
        return [np.broadcast_to(x.reshape(expanded), shape).copy()]
    if name == "reshape":
        if params.get("dimensions") is not None:
            return None
        return [x.reshape(params["new_sizes"])]
    if name == "squeeze":
        return [np.squeeze(x, axis=tuple(params["dimensions"]))]
    if name == "expand_dims":
        return [np.expand_dims(x, tuple(params["dimensions"]))]
    if name == "transpose":
        return [np.transpose(x, params["permutation"])]
    if name == "slice":
        strides = params["strides"] or (1,) * x.ndim
        index = tuple(slice(s, e, k) for s, e, k in zip(params["start_indices"], params["limit_indices"], strides))
        return [x[index]]
    if name == "concatenate":
        return [np.concatenate(operands, axis=params["dimension"])]
    if name == "stack":
        return [np.stack(operands, axis=params["axis"])]
    if name == "unstack":
        return [np.take(x, i, axis=params["axis"]) for i in range(x.shape[params["axis"]])]
    if name == "rev":
        return [np.flip(x, axis=tuple(params["dimensions"]))]
    if name == "pad":
        return _pad(eqn, x, operands[1])
    if name == "iota":
        aval = eqn.outvars[0].aval
        dim = params["dimension"]
        ramp = np.arange(aval.shape[dim], dtype=aval.dtype).reshape([-1 if d == dim else 1 for d in range(len(aval.shape))])
        return [_objects(np.broadcast_to(ramp, aval.shape))]
    if name == "dot_general":
        return _dot_general(eqn, operands[0], operands[1])
    if name in _REDUCTIONS:
        return _reduce(eqn, x)
    if name == "dynamic_slice":
        starts = operands[1:]
        if not all(_is_known(s[()]) for s in starts):
            return None
        sizes = params["slice_sizes"]
        clamped = [min(max(int(s[()]), 0), n - size) for s, n, size in zip(starts, x.shape, sizes)]
        return [x[tuple(slice(s, s + size) for s, size in zip(clamped, sizes))]]
    if name == "split":
        sizes, axis = params["sizes"], params["axis"]
        bounds = np.cumsum((0,) + tuple(sizes))
        return [np.take(x, range(bounds[i], bounds[i + 1]), axis=axis) for i in range(len(sizes))]
    return None


def _sub_jaxpr(eqn):
    key = _CALLS.get(eqn.primitive.name)
    if key is None or key not in eqn.params:
        return None
    sub = eqn.params[key]
    if isinstance(sub, jcore.ClosedJaxpr):
        return sub.jaxpr, sub.consts
    return sub, ()


def _evaluate(jaxpr, consts, args):
    env = {}

    def read(v):
        if isinstance(v, jcore.Literal):
            return _objects(np.asarray(v.val, dtype=v.aval.dtype))
        return env[v]

    for var, value in zip(jaxpr.constvars, consts):
        env[var] = _split(value) if isinstance(value, jax.core.Tracer) else _objects(np.asarray(value))
    for var, value in zip(jaxpr.invars, args):
        env[var] = value
    for eqn in jaxpr.eqns:
        operands = [read(v) for v in eqn.invars]
        name = eqn.primitive.name
        if name in _ELEMENTWISE:
            outs = _elementwise(eqn, operands)
        elif (sub := _sub_jaxpr(eqn)) is not None:
            outs = _evaluate(sub[0], sub[1], operands)
        elif name == "cond" and all(_is_known(e) for e in operands[0].reshape(-1)):
            branch = eqn.params["branches"][int(operands[0][()])]
            outs = _evaluate(branch.jaxpr, branch.consts, operands[1:])
        else:
            outs = _structural(eqn, operands)
            if outs is None:
                arrays = [_assemble(x, v.aval) for x, v in zip(operands, eqn.invars)]
                result = eqn.primitive.bind(*arrays, **eqn.params)
                outs = [_split(r) for r in (result if eqn.primitive.multiple_results else [result])]
        for var, value in zip(eqn.outvars, outs):
            if not isinstance(var, jcore.DropVar):
                # NumPy indexing may hand back a bare element rather than a 0-d array.
                env[var] = value if isinstance(value, np.ndarray) else _from_list([value], ())
    return [read(v) for v in jaxpr.outvars]


def to_scalars(tree):
    """Split every array leaf of ``tree`` into an object array of scalars (0-d JAX values)."""
    return jax.tree.map(_split, tree)


def from_scalars(tree, like):
    """Stack the object arrays of ``tree`` back into JAX arrays with the shapes and dtypes of ``like``."""
    return jax.tree.map(lambda x, ref: _assemble(x, jax.core.get_aval(ref) if not hasattr(ref, "aval") else ref.aval),
                        tree, like, is_leaf=lambda x: isinstance(x, np.ndarray) and x.dtype == object)


def scalarize(fn: Callable, *example_args) -> Callable:
    """A version of ``fn`` that takes and returns pytrees of object arrays of scalars.

    Parameters
    ----------
    fn : callable
        A JAX-traceable function of array pytrees. Every number that may change between calls
        must reach it as an argument (closed-over arrays are folded in as constants).
    *example_args
        Arguments fixing the structure, shapes and dtypes of ``fn``'s inputs (values unused;
        ``jax.ShapeDtypeStruct`` leaves are fine).

    Returns
    -------
    callable
        ``scalar_fn(*args)`` where each array leaf of ``args`` is an object array (see
        :func:`to_scalars`) of 0-d JAX values or NumPy scalars, returning ``fn``'s output
        tree with object arrays of scalars as leaves. Call it while tracing (inside ``jit``,
        ``scan`` or ``vmap``): it emits one scalar operation per element.

    Examples
    --------
    >>> import jax, jax.numpy as jnp
    >>> def f(m, v):
    ...     return m @ v
    >>> g = scalarize(f, jnp.zeros((2, 2)), jnp.zeros(2))
    >>> out = g(to_scalars(jnp.array([[1.0, 2.0], [3.0, 4.0]])), to_scalars(jnp.array([1.0, 1.0])))
    >>> [float(x) for x in out]
    [3.0, 7.0]
    """
    closed = jax.make_jaxpr(fn, return_shape=True)(*example_args)
    closed, out_shape = closed
    leaves_in = jax.tree.structure(example_args)
    _, out_tree = jax.tree.flatten(out_shape)

    def scalar_fn(*args):
        flat, tree = jax.tree.flatten(args, is_leaf=lambda x: isinstance(x, np.ndarray) and x.dtype == object)
        if tree != leaves_in:
            raise TypeError(f"scalarized function called with structure {tree}, traced with {leaves_in}")
        for x, var in zip(flat, closed.jaxpr.invars):
            if tuple(x.shape) != tuple(var.aval.shape):
                raise TypeError(f"scalarized function called with shape {x.shape}, traced with {var.aval.shape}")
        outs = _evaluate(closed.jaxpr, closed.consts, flat)
        return jax.tree.unflatten(out_tree, outs)

    return scalar_fn


def element_count(tree) -> int:
    """Number of scalars in the array leaves of ``tree``."""
    return sum(math.prod(np.shape(leaf)) for leaf in jax.tree.leaves(tree))
