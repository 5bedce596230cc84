"""Evaluate a JAX function element by element: every small array becomes a tuple of scalars.

Why
---
The closed loop works on tiny arrays (2 coordinates, 3-vectors, 2x2 matrices). Compiled by
XLA for the CPU as they are, each operation on such arrays is a kernel of its own; under
``vmap`` they become ``(batch, 2)``, ``(batch, 2, 2)``... arrays whose short minor dimensions
defeat vectorisation. :func:`scalarize` removes both problems without rewriting the physics:
it traces a function to a jaxpr once and re-evaluates the jaxpr with every array replaced by
a NumPy object array of *scalars*.

How
---
1. **Scalar graph.** Elementwise primitives are applied scalar by scalar; structural ones
   (``reshape``, ``slice``, ``concatenate``, ``transpose``, ``broadcast``, ``stack``, ``pad``)
   only move references; contractions (``dot_general``, reductions) expand into sums of
   products. Values known at trace time (the ``0`` and ``1`` of unit vectors, identity
   matrices, the zero velocity of a mass-matrix column) are folded (``0 * x -> 0``,
   ``1 * x -> x``, ``x + 0 -> x``) and identical operations on identical operands are merged.
   (Folding ``0 * x`` to ``0`` drops a NaN in ``x``; the simulator checks the *state* for
   non-finite values, which this cannot hide.)
2. **Fusion control.** XLA's CPU compiler regards ``add``, ``mul``, ``sin`` and ``cos`` as
   cheap and copies a cheap value's whole expression into every kernel that uses it rather
   than storing it once. For one flat graph with tens of outputs (a closed-loop state) that
   repeats the same rigid-body recursion dozens of times. A value used more than once whose
   copied expression would be large is therefore *materialised*: divided by a run-time
   ``1.0`` (``one``). Division is an operation XLA does not copy, so the value is computed
   once and read where it is needed. ``x / 1.0 == x`` exactly for every ``x``.
3. **Emission.** The graph is emitted as JAX operations on 0-d values; under ``vmap`` each
   scalar becomes one contiguous ``(batch,)`` vector.

An operation without an elementwise rule (a ``while`` loop, a gather with traced indices,
random-number generation) is evaluated as it is: its operands are stacked back into arrays,
the primitive is bound, and its results are split into scalars again. The answer is the same;
only the speed differs.
"""

from __future__ import annotations

import functools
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

# Operations XLA never copies into several kernels (its "expensive" elementwise operations):
# a value they produce is stored once anyway.
_NOT_COPIED = frozenset({
    "atan2", "div", "exp", "expm1", "log", "log1p", "pow", "rsqrt", "sqrt", "tanh", "erf", "erf_inv",
    "lgamma", "digamma", "rem", "cbrt", "logistic", "acos", "asin", "atan", "tan", "acosh", "asinh", "atanh",
})

# Primitives whose only job is to call a sub-jaxpr: evaluated inline.
_CALLS = {
    "pjit": "jaxpr", "jit": "jaxpr", "closed_call": "call_jaxpr", "core_call": "call_jaxpr",
    "custom_jvp_call": "call_jaxpr", "custom_vjp_call": "call_jaxpr", "custom_vjp_call_jaxpr": "fun_jaxpr",
    "remat": "jaxpr", "remat2": "jaxpr", "checkpoint": "jaxpr",
}

_REDUCTIONS = {"reduce_sum": "add", "reduce_max": "max", "reduce_min": "min", "reduce_prod": "mul",
               "reduce_and": "and", "reduce_or": "or"}

# NumPy equivalents used to fold operations on known floating-point values at trace time.
_NUMPY = {
    "add": np.add, "add_any": np.add, "sub": np.subtract, "mul": np.multiply, "div": np.divide,
    "neg": np.negative, "sin": np.sin, "cos": np.cos, "sqrt": np.sqrt, "square": np.square,
    "abs": np.abs, "max": np.maximum, "min": np.minimum, "exp": np.exp, "log": np.log,
    "eq": np.equal, "ne": np.not_equal, "lt": np.less, "le": np.less_equal, "gt": np.greater,
    "ge": np.greater_equal,
}

# Relative cost of evaluating an operation (an addition or a multiplication counts 1).
_WEIGHT = {"sin": 8, "cos": 8, "tan": 12, "exp": 8, "log": 8, "atan2": 12, "acos": 12, "asin": 12, "atan": 10,
           "sqrt": 4, "rsqrt": 4, "div": 4, "pow": 16, "tanh": 10, "integer_pow": 2}

BATCH_COPY_LIMIT = 24
"""The ``copy_limit`` that measured fastest for batches of runs (``docs/performance.md``)."""


# ---------------------------------------------------------------------------------------------
# The scalar graph


class _Node:
    """One scalar of the graph: an input, an elementwise operation, or one output of a fallback."""

    __slots__ = ("kind", "primitive", "params", "args", "dtype", "value", "source", "index")

    def __init__(self, kind, dtype, primitive=None, params=None, args=(), value=None, source=None, index=0):
        self.kind = kind              # "input", "op" or "part"
        self.dtype = dtype            # a NumPy dtype, or JAX's extended dtypes (PRNG keys)
        self.primitive = primitive
        self.params = params
        self.args = args              # operand scalars (nodes or NumPy scalars)
        self.value = value            # the JAX value, once emitted (inputs: from the start)
        self.source = source          # "part": the _Fallback it belongs to
        self.index = index            # "part": (output number, flat element index)


class _Fallback:
    """A primitive evaluated on whole arrays; its operands are object arrays of scalars."""

    __slots__ = ("primitive", "params", "operands", "in_avals", "n_outputs", "results")

    def __init__(self, primitive, params, operands, in_avals, n_outputs):
        self.primitive = primitive
        self.params = params
        self.operands = operands
        self.in_avals = in_avals
        self.n_outputs = n_outputs
        self.results = None


def _is_floating(dtype) -> bool:
    return jnp.issubdtype(dtype, jnp.floating)


def _is_known(x) -> bool:
    """Whether a scalar is a value known at trace time (a NumPy scalar)."""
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
    """A NumPy object array holding the elements of ``values`` as NumPy scalars."""
    array = np.asarray(values)
    flat = array.reshape(-1)
    return _from_list([flat[i] for i in range(flat.size)], array.shape)


def _known(value, dtype):
    return np.asarray(value, dtype=dtype)[()]


def _params_key(params):
    try:
        key = tuple(sorted(params.items()))
        hash(key)
        return key
    except TypeError:
        return None


class _Graph:
    """Builds the scalar graph with folding and merging of identical operations.

    ``one`` is the input node of the run-time ``1.0`` that materialisations divide by.
    """

    def __init__(self, one, expand_scatters=False, rewrite_trigonometry=False):
        self.merged = {}
        self.one = one
        # Scatters with known indices become scalar operations, and sines and cosines of
        # angles made by atan2/acos are rewritten algebraically (_sin_cos), only for code
        # generators (scalar_graph): the JAX path keeps XLA's scatter and libm's round trips,
        # so its programs (and every metric) stay bit for bit what they were.
        self.expand_scatters = expand_scatters
        self.rewrite_trigonometry = rewrite_trigonometry
        self._trigonometry = {}

    def store(self, x):
        """``x`` materialised: ``x / one`` for a floating-point value that is not an input or known."""
        if not isinstance(x, _Node) or x.kind != "op" or not _is_floating(x.dtype):
            return x
        if x.primitive is jax.lax.div_p and x.args[1] is self.one:
            return x
        return _op(self, "div", (x, self.one), x.dtype)

    def _arg_key(self, a):
        return ("n", id(a)) if isinstance(a, _Node) else ("c", a.dtype.str, a.tobytes())

    def op(self, primitive, params, scalars, dtype):
        """The scalar ``primitive(*scalars)``, folded or merged where possible."""
        name = primitive.name
        if all(_is_known(s) for s in scalars):
            return self._fold(primitive, params, scalars, dtype)
        folded = self._simplify(name, params, scalars, dtype)
        if folded is not None:
            return folded
        if self.rewrite_trigonometry and name in ("sin", "cos") and _is_floating(dtype):
            pair = self._sin_cos(scalars[0], 4)
            if pair is not None:
                return pair[0] if name == "sin" else pair[1]
        params_key = _params_key(params)
        key = None
        if params_key is not None:
            key = (name, params_key, tuple(self._arg_key(s) for s in scalars))
            node = self.merged.get(key)
            if node is not None:
                return node
        node = _Node("op", dtype, primitive=primitive, params=params, args=tuple(scalars))
        if key is not None:
            self.merged[key] = node
        return node

    def _sin_cos(self, angle, depth):
        """``(sin(angle), cos(angle))`` without evaluating ``angle`` when it is made of angles of known sines.

        Generic rewrites of transcendental round trips (for code generators; equal to the
        direct evaluation to rounding, ``tests/test_native.py``):

        * ``atan2(y, x)``: ``y / r`` and ``x / r`` with ``r = sqrt(x*x + y*y)``, computed on ``x``
          and ``y`` divided by ``max(|x|, |y|)`` (no under- or overflow; ``y`` and ``1`` at
          ``x = y = 0``, where ``atan2(+-0, +0) = +-0``; ``atan2(+-0, -0) = +-pi`` gives ``cos = 1``
          instead of ``-1``, and infinite ``x`` or ``y`` give NaN: both only on a state that is
          already degenerate or non-finite);
        * ``acos(u)``: ``sqrt((1 - u) * (1 + u))`` and ``u`` (NaN for ``|u| > 1``, as ``acos``);
        * ``-a``, ``a + b``, ``a - b`` and known angles: the symmetry and the addition theorems.

        ``None`` when ``angle`` is of another form: it is then evaluated by ``sin``/``cos``.
        """
        if _is_known(angle):
            value = np.asarray(angle, dtype=float)[()]
            return _known(np.sin(value), angle.dtype), _known(np.cos(value), angle.dtype)
        if not isinstance(angle, _Node) or angle.kind != "op" or depth == 0:
            return None
        key = id(angle)
        if key in self._trigonometry:
            return self._trigonometry[key][1]
        pair = self._sin_cos_of(angle, depth)
        self._trigonometry[key] = (angle, pair)     # the angle is kept alive: its id stays its own
        return pair

    def _sin_cos_of(self, angle, depth):
        name, args, dtype = angle.primitive.name, angle.args, angle.dtype
        one = _known(1.0, dtype)
        if name == "atan2":
            y, x = args
            # Scaled by the larger magnitude m first, so that x*x + y*y neither under- nor overflows.
            m = _op(self, "max", (_op(self, "abs", (x,), dtype), _op(self, "abs", (y,), dtype)), dtype)
            xs, ys = _op(self, "div", (x, m), dtype), _op(self, "div", (y, m), dtype)
            r = _op(self, "sqrt", (_op(self, "add", (_op(self, "mul", (xs, xs), dtype),
                                                     _op(self, "mul", (ys, ys), dtype)), dtype),), dtype)
            at_zero = self.op(jax.lax.eq_p, {}, (m, _known(0.0, dtype)), np.dtype(bool))
            sin = self.op(jax.lax.select_n_p, {}, (at_zero, _op(self, "div", (ys, r), dtype), y), dtype)
            cos = self.op(jax.lax.select_n_p, {}, (at_zero, _op(self, "div", (xs, r), dtype), one), dtype)
            return sin, cos
        if name == "acos":
            (u,) = args
            root = _op(self, "sqrt", (_op(self, "mul", (_op(self, "sub", (one, u), dtype),
                                                        _op(self, "add", (one, u), dtype)), dtype),), dtype)
            # u itself, made NaN where acos is (|u| > 1) by adding root - root (0, or NaN).
            return root, _op(self, "add", (u, _op(self, "sub", (root, root), dtype)), dtype)
        negated = name == "neg" or (name == "mul" and any(_is_known(a) and a == -1 for a in args))
        if negated:
            inner = self._sin_cos(args[0] if name == "neg" or not _is_known(args[0]) else args[1], depth - 1)
            return None if inner is None else (_op(self, "neg", (inner[0],), dtype), inner[1])
        if name in ("add", "add_any", "sub"):
            a, b = (self._sin_cos(x, depth - 1) for x in args)
            if a is None or b is None:
                return None
            (sa, ca), (sb, cb) = a, b
            mul = lambda u, v: _op(self, "mul", (u, v), dtype)     # noqa: E731
            if name == "sub":
                return (_op(self, "sub", (mul(sa, cb), mul(ca, sb)), dtype),
                        _op(self, "add", (mul(ca, cb), mul(sa, sb)), dtype))
            return (_op(self, "add", (mul(sa, cb), mul(ca, sb)), dtype),
                    _op(self, "sub", (mul(ca, cb), mul(sa, sb)), dtype))
        return None

    @staticmethod
    def _fold(primitive, params, scalars, dtype):
        floating = all(np.issubdtype(s.dtype, np.floating) for s in scalars)
        if floating and primitive.name in _NUMPY:
            with np.errstate(all="ignore"):
                return _known(_NUMPY[primitive.name](*scalars), dtype)
        if primitive.name == "convert_element_type":
            return _known(scalars[0], dtype)
        with jax.ensure_compile_time_eval():
            value = primitive.bind(*(np.asarray(s) for s in scalars), **params)
        return _known(value, dtype)

    def _simplify(self, name, params, scalars, dtype):
        if len(scalars) == 2:
            a, b = scalars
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
                    return _op(self, "neg", (b,), dtype)
            elif name == "mul":
                if (ka and a == 0) or (kb and b == 0):
                    return _known(0, dtype)
                if ka and a == 1:
                    return b
                if kb and b == 1:
                    return a
            elif name == "div":
                if kb and b == 1:
                    return a
                if ka and a == 0:
                    return _known(0, dtype)
        if name == "select_n":
            which, *cases = scalars
            if _is_known(which):
                return cases[int(which)]
            if all(case is cases[0] for case in cases[1:]):
                return cases[0]
        if name == "integer_pow" and params.get("y") == 1:
            return scalars[0]
        if name in ("convert_element_type", "copy", "copy_p", "stop_gradient"):
            if getattr(scalars[0], "dtype", None) == dtype:
                return scalars[0]
        return None


# ---------------------------------------------------------------------------------------------
# Interpretation of a jaxpr on object arrays of scalars


_UNARY = frozenset({"abs", "neg", "sqrt", "sin", "cos"})


@functools.lru_cache(maxsize=None)
def _default_params(name: str):
    """The parameters JAX's own ``jax.lax.<name>`` binds its primitive with (e.g. ``mul``'s ``out_dtype``).

    The operations the scalarizer creates itself (the products and sums of a contraction, a
    reduction's combine, a scatter's update) carry them, so that JAX's transformations of the
    emitted program (the transpose rules of reverse-mode ``jax.grad``) find every parameter
    they expect. Operations without a ``jax.lax`` function of that name (the bitwise ``and``/``or``
    of boolean reductions) take none. The dict is shared: never modify it.
    """
    function = getattr(jax.lax, name, None)
    if function is None:
        return {}
    closed = jax.make_jaxpr(function)(*([np.float64(1.0)] * (1 if name in _UNARY else 2)))
    return dict(closed.jaxpr.eqns[0].params)


def _op(graph, name, scalars, dtype):
    """``graph.op`` of ``jax.lax.<name>`` with JAX's own parameters for it (:func:`_default_params`)."""
    return graph.op(getattr(jax.lax, name + "_p"), _default_params(name), scalars, dtype)


def _sum(graph, terms, dtype):
    total = None
    for term in terms:
        if _is_known(term) and term == 0:
            continue
        total = term if total is None else _op(graph, "add", (total, term), dtype)
    return _known(0, dtype) if total is None else total


def _elementwise(graph, eqn, operands):
    aval = eqn.outvars[0].aval
    broadcast = [np.broadcast_to(x, aval.shape).reshape(-1) for x in operands]
    items = [graph.op(eqn.primitive, eqn.params, tuple(b[i] for b in broadcast), aval.dtype)
             for i in range(math.prod(aval.shape))]
    return [_from_list(items, aval.shape)]


def _dot_general(graph, eqn, lhs, rhs):
    (lc, rc), (lb, rb) = eqn.params["dimension_numbers"]
    dtype = eqn.outvars[0].aval.dtype
    lf = [d for d in range(lhs.ndim) if d not in lc and d not in lb]
    rf = [d for d in range(rhs.ndim) if d not in rc and d not in rb]
    a = np.transpose(lhs, list(lb) + lf + list(lc))
    b = np.transpose(rhs, list(rb) + rf + list(rc))
    batch = a.shape[:len(lb)]
    a_free, b_free = a.shape[len(lb):len(lb) + len(lf)], b.shape[len(rb):len(rb) + len(rf)]
    k = math.prod(a.shape[len(lb) + len(lf):])
    a = a.reshape(batch + a_free + (k,))
    b = b.reshape(batch + b_free + (k,))
    items = []
    for bi in np.ndindex(*batch):
        for ai in np.ndindex(*a_free):
            for ci in np.ndindex(*b_free):
                x, y = a[bi + ai], b[bi + ci]
                items.append(_sum(graph, [_op(graph, "mul", (x[j], y[j]), dtype) for j in range(k)], dtype))
    return [_from_list(items, batch + a_free + b_free)]


def _reduce(graph, eqn, operand):
    axes = tuple(eqn.params["axes"])
    dtype = eqn.outvars[0].aval.dtype
    keep = [d for d in range(operand.ndim) if d not in axes]
    moved = np.transpose(operand, keep + list(axes))
    out_shape = moved.shape[:len(keep)]
    moved = moved.reshape(out_shape + (-1,))
    combine = _REDUCTIONS[eqn.primitive.name]
    results = []
    for index in np.ndindex(*out_shape):
        items = list(moved[index])
        if eqn.primitive.name == "reduce_sum":
            results.append(_sum(graph, items, dtype))
            continue
        value = items[0]
        for item in items[1:]:
            value = _op(graph, combine, (value, item), dtype)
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
        length = max(n - start_source + min(int(high), 0), 0)
        source.append(slice(start_source, start_source + length))
        target.append(slice(start_target, start_target + length))
    out[tuple(target)] = dilated[tuple(source)]
    return [out]


_SCATTERS = {"scatter": None, "scatter-add": "add", "scatter_add": "add", "scatter-mul": "mul",
             "scatter_mul": "mul", "scatter-min": "min", "scatter_min": "min", "scatter-max": "max",
             "scatter_max": "max"}


def _scatter(graph, eqn, operand, indices, updates):
    """``scatter`` (``x.at[i].set/add/mul/min/max``) with indices known at trace time, on object arrays.

    XLA's semantics: each element of ``updates`` goes to the operand index made of its scatter
    index's start (``indices``, index vector in the last dimension) and its window offset; an
    update whose window leaves the operand is dropped (``FILL_OR_DROP``, what ``.at[]`` uses)
    or its start is clamped (``CLIP``, ``PROMISE_IN_BOUNDS``). ``None`` (bound on whole arrays)
    for batching dimensions.
    """
    numbers = eqn.params["dimension_numbers"]
    if numbers.operand_batching_dims or numbers.scatter_indices_batching_dims:
        return None
    combine = _SCATTERS[eqn.primitive.name]
    dtype = eqn.outvars[0].aval.dtype
    window_dims, inserted = tuple(numbers.update_window_dims), tuple(numbers.inserted_window_dims)
    to_operand = tuple(numbers.scatter_dims_to_operand_dims)
    window_operand_dims = [d for d in range(operand.ndim) if d not in inserted]
    window_size = [1] * operand.ndim
    for d, u in zip(window_operand_dims, window_dims):
        window_size[d] = updates.shape[u]
    scatter_dims = [d for d in range(updates.ndim) if d not in window_dims]
    starts = np.vectorize(int, otypes=[np.int64])(indices) if indices.size else np.zeros(indices.shape, np.int64)
    clip = "FILL_OR_DROP" not in str(eqn.params.get("mode"))
    out = operand.copy()
    for update_index in np.ndindex(*updates.shape):
        scatter_index = tuple(update_index[d] for d in scatter_dims)
        vector = starts[scatter_index] if starts.ndim > 1 or scatter_dims else starts
        start = [0] * operand.ndim
        for k, d in enumerate(to_operand):
            start[d] = int(np.reshape(vector, (-1,))[k])
        if clip:
            start = [min(max(s, 0), n - w) for s, n, w in zip(start, operand.shape, window_size)]
        elif any(s < 0 or s + w > n for s, n, w in zip(start, operand.shape, window_size)):
            continue
        target = list(start)
        for d, u in zip(window_operand_dims, window_dims):
            target[d] += update_index[u]
        target = tuple(target)
        value = updates[update_index]
        if combine is not None:
            value = _op(graph, combine, (out[target], value), dtype)
        out[target] = value
    return [out]


def _structural(graph, eqn, operands):
    """Shape-only primitives and contractions on object arrays; ``None`` for any other."""
    name, params = eqn.primitive.name, eqn.params
    x = operands[0] if operands else None
    if name == "broadcast_in_dim":
        shape, dims = params["shape"], params["broadcast_dimensions"]
        expanded = [1] * len(shape)
        for axis, dim in enumerate(dims):
            expanded[dim] = x.shape[axis]
        return [np.broadcast_to(x.reshape(expanded), shape).copy()]
    if name == "reshape" and params.get("dimensions") is None:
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
        return [np.take(x, [i], axis=params["axis"]).squeeze(params["axis"]) for i in range(x.shape[params["axis"]])]
    if name == "split":
        bounds = np.cumsum((0,) + tuple(params["sizes"]))
        return [np.take(x, range(bounds[i], bounds[i + 1]), axis=params["axis"]) for i in range(len(params["sizes"]))]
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
        return _dot_general(graph, eqn, operands[0], operands[1])
    if name in _REDUCTIONS:
        return _reduce(graph, eqn, x)
    if name in _SCATTERS and graph.expand_scatters and all(_is_known(e) for e in operands[1].reshape(-1)):
        return _scatter(graph, eqn, *operands[:3])
    if name == "dynamic_slice" and all(_is_known(s[()]) for s in operands[1:]):
        sizes = params["slice_sizes"]
        starts = [min(max(int(s[()]), 0), n - size) for s, n, size in zip(operands[1:], x.shape, sizes)]
        return [x[tuple(slice(s, s + size) for s, size in zip(starts, sizes))]]
    return None


def _sub_jaxpr(eqn):
    key = _CALLS.get(eqn.primitive.name)
    if key is None or key not in eqn.params:
        return None
    sub = eqn.params[key]
    if isinstance(sub, jcore.ClosedJaxpr):
        return sub.jaxpr, sub.consts
    return sub, ()


def _fallback(eqn, operands):
    outvars = eqn.outvars
    call = _Fallback(eqn.primitive, eqn.params, operands, [v.aval for v in eqn.invars], len(outvars))
    outs = []
    for number, var in enumerate(outvars):
        shape, dtype = var.aval.shape, var.aval.dtype
        outs.append(_from_list([_Node("part", dtype, source=call, index=(number, i)) for i in range(math.prod(shape))],
                               shape))
    return outs


def _interpret(graph, jaxpr, consts, args):
    env = {}

    def read(v):
        if isinstance(v, jcore.Literal):
            return _objects(np.asarray(v.val, dtype=v.aval.dtype))
        return env[v]

    for var, value in zip(jaxpr.constvars, consts):
        env[var] = _inputs(value) if isinstance(value, jax.core.Tracer) else _objects(np.asarray(value))
    for var, value in zip(jaxpr.invars, args):
        env[var] = value
    for eqn in jaxpr.eqns:
        operands = [read(v) for v in eqn.invars]
        name = eqn.primitive.name
        if name in _ELEMENTWISE:
            outs = _elementwise(graph, eqn, operands)
        elif (sub := _sub_jaxpr(eqn)) is not None:
            outs = _interpret(graph, sub[0], sub[1], operands)
        elif name == "optimization_barrier":
            # Materialise what the program asks to be stored (XLA's CPU compiler ignores barriers).
            outs = [_from_list([graph.store(e) for e in x.reshape(-1)], x.shape) for x in operands]
        elif name == "cond" and all(_is_known(e) for e in operands[0].reshape(-1)):
            branch = eqn.params["branches"][int(operands[0][()])]
            outs = _interpret(graph, branch.jaxpr, branch.consts, operands[1:])
        else:
            outs = _structural(graph, eqn, operands)
            if outs is None:
                outs = _fallback(eqn, operands)
        for var, value in zip(eqn.outvars, outs):
            if not isinstance(var, jcore.DropVar):
                # NumPy indexing may hand back a bare element rather than a 0-d array.
                env[var] = value if isinstance(value, np.ndarray) else _from_list([value], ())
    return [read(v) for v in jaxpr.outvars]


# ---------------------------------------------------------------------------------------------
# Analysis and emission


def _operands(node):
    """The scalars ``node`` depends on directly."""
    if node.kind == "op":
        return node.args
    if node.kind == "part":
        return [x for array in node.source.operands for x in array.reshape(-1)]
    return ()


def _order(outputs):
    """Nodes reachable from ``outputs`` in dependency order, and each one's number of users."""
    order, users, state = [], {}, {}
    for root in outputs:
        if not isinstance(root, _Node) or id(root) in state:
            continue
        stack = [(root, False)]
        while stack:
            node, expanded = stack.pop()
            if expanded:
                if state.get(id(node)) != "done":
                    state[id(node)] = "done"
                    order.append(node)
                continue
            if id(node) in state:
                continue
            state[id(node)] = "open"
            stack.append((node, True))
            if node.kind == "part":
                # A fallback uses its operands once, however many of its results are used.
                if id(node.source) in state:
                    continue
                state[id(node.source)] = "done"
            for arg in _operands(node):
                if not isinstance(arg, _Node):
                    continue
                users[id(arg)] = users.get(id(arg), 0) + 1
                if id(arg) not in state:
                    stack.append((arg, False))
    return order, users


def _materialised(order, users, copy_limit, one):
    """The ids of the nodes to store once (see the module docstring, step 2)."""
    size, chosen = {}, set()
    for node in order:
        if node.kind != "op":
            size[id(node)] = 0
            continue
        if node.primitive is jax.lax.div_p and node.args[1] is one:
            size[id(node)] = 0      # already stored: an optimization_barrier's value
            continue
        local = _WEIGHT.get(node.primitive.name, 1) + sum(size[id(a)] for a in node.args if isinstance(a, _Node))
        count = users.get(id(node), 0)
        if count >= 2 and node.primitive.name in _NOT_COPIED:
            local = 0
        elif count >= 2 and _is_floating(node.dtype) and (count - 1) * local >= copy_limit:
            chosen.add(id(node))
            local = 0
        size[id(node)] = local
    return chosen


def _value(x, constants):
    if isinstance(x, _Node):
        return x.value
    key = (x.dtype.str, x.tobytes())
    if key not in constants:
        constants[key] = jnp.asarray(x)
    return constants[key]


def _assemble(elements: np.ndarray, aval, constants):
    """An array of ``aval``'s shape and dtype from an object array of emitted scalars."""
    flat = list(elements.reshape(-1))
    if all(_is_known(e) for e in flat):
        return jnp.asarray(np.array(flat, dtype=aval.dtype).reshape(aval.shape))
    parts = [_value(e, constants) for e in flat]
    if aval.shape == ():
        return parts[0]
    return jnp.stack([jnp.asarray(p, dtype=aval.dtype) if _is_known(e) else p
                      for p, e in zip(parts, flat)]).reshape(aval.shape)


def _emit(order, chosen, one, constants):
    for node in order:
        if node.kind == "op":
            value = node.primitive.bind(*(_value(a, constants) for a in node.args), **node.params)
            node.value = value / one.value if id(node) in chosen else value
        elif node.kind == "part":
            call = node.source
            if call.results is None:
                arrays = [_assemble(x, aval, constants) for x, aval in zip(call.operands, call.in_avals)]
                result = call.primitive.bind(*arrays, **call.params)
                results = result if call.primitive.multiple_results else [result]
                call.results = [jnp.reshape(r, (-1,)) if jnp.ndim(r) else r for r in results]
            number, index = node.index
            result = call.results[number]
            node.value = result[index] if jnp.ndim(result) else result


def _inputs(value) -> np.ndarray:
    """Input nodes for the scalars of a traced array."""
    shape = np.shape(value)
    flat = jnp.reshape(value, (-1,))
    return _from_list([_Node("input", flat.dtype, value=flat[i] if shape else value)
                       for i in range(math.prod(shape))], shape)


# ---------------------------------------------------------------------------------------------
# Public interface


def to_scalars(tree):
    """Split every array leaf of ``tree`` into an object array of 0-d JAX values.

    Examples
    --------
    >>> import jax.numpy as jnp
    >>> to_scalars(jnp.array([1.0, 2.0])).shape
    (2,)
    """
    def split(leaf):
        shape = np.shape(leaf)
        flat = jnp.reshape(leaf, (-1,))
        return _from_list([flat[i] if shape else leaf for i in range(math.prod(shape))], shape)

    return jax.tree.map(split, tree)


def is_scalar_array(x) -> bool:
    """Whether ``x`` is an object array of scalars (a leaf of :func:`scalarize`'s trees)."""
    return isinstance(x, np.ndarray) and x.dtype == object


def scalarize(fn: Callable, *example_args, copy_limit: int | None = None) -> Callable:
    """A version of ``fn`` that takes and returns pytrees of object arrays of scalars.

    Parameters
    ----------
    fn : callable
        A JAX-traceable function of array pytrees. Every number that may change between calls
        must reach it as an argument: arrays it closes over are folded in as constants.
    *example_args
        Arguments fixing the structure, shapes and dtypes of ``fn``'s inputs (their values are
        not used; ``jax.ShapeDtypeStruct`` leaves are fine).
    copy_limit : float, optional
        Fusion control (module docstring, step 2): a value used ``u >= 2`` times is stored once
        when copying it would repeat ``(u - 1) * size >= copy_limit`` operations (an addition
        weighs 1, a sine 8). Small values suit batches, where every kernel works on a long
        vector (:data:`BATCH_COPY_LIMIT`); ``None`` (default) stores only what ``fn`` passes
        through ``jax.lax.optimization_barrier``, which suits single runs, where every stored
        value costs a kernel launch.

    Returns
    -------
    callable
        ``scalar_fn(one, *args)``: ``one`` is a run-time scalar equal to 1.0 (it must not be a
        compile-time constant, or XLA folds the divisions away); each array leaf of ``args``
        is an object array of 0-d JAX values (see :func:`to_scalars`). Returns ``fn``'s output
        tree with object arrays of 0-d JAX values or NumPy scalars (known values) as leaves.
        Call it while tracing (inside ``jit``, ``scan`` or ``vmap``).

    Examples
    --------
    >>> import jax, jax.numpy as jnp
    >>> g = scalarize(lambda m, v: m @ v, jnp.zeros((2, 2)), jnp.zeros(2))
    >>> out = g(jnp.asarray(1.0), to_scalars(jnp.array([[1.0, 2.0], [3.0, 4.0]])), to_scalars(jnp.ones(2)))
    >>> [float(x) for x in out]
    [3.0, 7.0]
    """
    copy_limit = math.inf if copy_limit is None else copy_limit
    closed, out_shape = jax.make_jaxpr(fn, return_shape=True)(*example_args)
    in_tree = jax.tree.structure(example_args)
    out_tree = jax.tree.structure(out_shape)
    in_avals = [v.aval for v in closed.jaxpr.invars]

    def scalar_fn(one, *args):
        flat, tree = jax.tree.flatten(args, is_leaf=is_scalar_array)
        if tree != in_tree:
            raise TypeError(f"scalarized function called with structure {tree}, traced with {in_tree}")
        one_node = _Node("input", jnp.result_type(one), value=one)
        graph = _Graph(one_node)
        inputs = []
        for x, aval in zip(flat, in_avals):
            if tuple(x.shape) != tuple(aval.shape):
                raise TypeError(f"scalarized function called with shape {x.shape}, traced with {aval.shape}")
            inputs.append(_from_list([e if _is_known(e) else _Node("input", aval.dtype, value=e)
                                      for e in x.reshape(-1)], x.shape))
        outs = _interpret(graph, closed.jaxpr, closed.consts, inputs)
        roots = [e for array in outs for e in array.reshape(-1)]
        order, users = _order(roots)
        _emit(order, _materialised(order, users, copy_limit, one_node), one_node, {})
        emitted = [_from_list([e.value if isinstance(e, _Node) else e for e in array.reshape(-1)], array.shape)
                   for array in outs]
        return jax.tree.unflatten(out_tree, emitted)

    return scalar_fn


def _stacked(objects, shape):
    """An array of ``shape`` (a ``jax.ShapeDtypeStruct``) from an object array of scalars."""
    if objects.size == 0:
        return jnp.zeros(shape.shape, shape.dtype)
    return jnp.stack([jnp.asarray(x, dtype=shape.dtype) for x in objects.reshape(-1)]).reshape(shape.shape)


def scalar_jit(fn: Callable, *, batched: bool = False, copy_limit: float | None = BATCH_COPY_LIMIT) -> Callable:
    """``jax.jit`` of ``fn`` evaluated scalar by scalar (see the module docstring).

    Parameters
    ----------
    fn : callable
        A function of arrays (e.g. ``lambda q, qd, qdd: rnea(chain, q, qd, qdd)``) for one
        state; arrays it closes over are compiled in as constants.
    batched : bool
        Map ``fn`` over a leading axis of every argument (``vmap``): each scalar of ``fn``
        becomes one vector over the batch.
    copy_limit : float, optional
        Fusion control; the default suits batches and graphs with many outputs.

    Returns
    -------
    callable
        Same arguments and results as ``fn`` (with the leading batch axis if ``batched``).

    Examples
    --------
    >>> import jax.numpy as jnp, robotadapt as ra
    >>> chain = ra.sam.complex_chain(ra.sam.TABLE_4_1_TRUE)
    >>> fast = scalar_jit(lambda q: ra.mass_matrix(chain, q), batched=True)
    >>> q = jnp.zeros((5, 3))
    >>> bool(jnp.allclose(fast(q), ra.mass_matrix(chain, q)))
    True
    """
    def single(one, *args):
        shapes = jax.eval_shape(fn, *args)
        out = scalarize(fn, *args, copy_limit=copy_limit)(one, *to_scalars(args))
        return jax.tree.map(_stacked, out, shapes, is_leaf=is_scalar_array)

    def mapped(one, *args):
        return jax.vmap(lambda *arrays: single(one, *arrays))(*args)

    compiled = jax.jit(mapped if batched else single)
    one = np.ones((), dtype=float)    # a run-time argument: XLA must not fold the divisions by it
    return lambda *args: compiled(one, *args)


class ScalarGraph:
    """The scalar graph of one function, ordered for a code generator (see :func:`scalar_graph`).

    Attributes
    ----------
    inputs : list of object arrays
        One array per leaf of the flattened example arguments, holding that leaf's input nodes
        (row-major, the leaf's shape).
    one : _Node
        The input node of the run-time ``1.0`` that materialisations divide by: a generator
        may treat ``x / one`` as ``x`` (exact for every ``x``).
    order : list of _Node
        Every node the outputs depend on, operands before their users.
    users : dict
        ``id(node) -> number of uses`` within the graph.
    outputs : list of object arrays
        One array per leaf of the flattened output, holding nodes or NumPy scalars (values
        known at trace time).
    in_tree, out_tree : jax.tree_util.PyTreeDef
        Structures of the arguments and of the output.
    out_shape : pytree of jax.ShapeDtypeStruct
        The output's shapes and dtypes (what ``jax.eval_shape`` gives, without a second trace).
    """

    def __init__(self, inputs, one, order, users, outputs, in_tree, out_tree, out_shape=None):
        self.inputs = inputs
        self.one = one
        self.order = order
        self.users = users
        self.outputs = outputs
        self.in_tree = in_tree
        self.out_tree = out_tree
        self.out_shape = out_shape


def scalar_graph(fn: Callable, *example_args) -> ScalarGraph:
    """The ordered scalar graph :func:`scalarize` builds for ``fn``, for code generators.

    The same trace, interpretation, folding and merging as :func:`scalarize`; nothing is
    emitted. In addition, a scatter with indices known at trace time (``x.at[i].set/add/...``)
    is expanded into scalar operations (:func:`scalarize` binds it on the whole array, as
    before, so the JAX programs do not change). Every scalar of every argument is an input node (no value is folded in from the
    examples, whose values are not used).

    Parameters
    ----------
    fn : callable
        A JAX-traceable function of array pytrees; arrays it closes over are constants.
    *example_args
        Arguments fixing the structure, shapes and dtypes (``jax.ShapeDtypeStruct`` leaves are fine).

    Returns
    -------
    ScalarGraph

    Examples
    --------
    >>> import jax.numpy as jnp
    >>> g = scalar_graph(lambda m, v: m @ v, jnp.zeros((2, 2)), jnp.zeros(2))
    >>> [node.primitive.name for node in g.order if node.kind == "op"]
    ['mul', 'mul', 'add', 'mul', 'mul', 'add']
    >>> [a.shape for a in g.inputs], [a.shape for a in g.outputs]
    ([(2, 2), (2,)], [(2,)])
    """
    closed, out_shape = jax.make_jaxpr(fn, return_shape=True)(*example_args)
    in_tree = jax.tree.structure(example_args)
    out_tree = jax.tree.structure(out_shape)
    one = _Node("input", np.dtype(float))
    graph = _Graph(one, expand_scatters=True, rewrite_trigonometry=True)
    inputs = [_from_list([_Node("input", v.aval.dtype) for _ in range(math.prod(v.aval.shape))], v.aval.shape)
              for v in closed.jaxpr.invars]
    outputs = _interpret(graph, closed.jaxpr, closed.consts, inputs)
    order, users = _order([e for array in outputs for e in array.reshape(-1)])
    return ScalarGraph(inputs, one, order, users, outputs, in_tree, out_tree, out_shape)
