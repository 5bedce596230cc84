"""The closed loop of :mod:`robotadapt.sim` as one C function: a whole run per foreign call.

A :class:`LoopProgram` is built from the very functions the JAX path scans,
:func:`robotadapt.sim._loop._initial_carry` and :func:`robotadapt.sim._loop._step`, traced to
their scalar graphs (:func:`robotadapt.sim.scalarize.scalar_graph`) with the same split of
run-time inputs and compile-time constants as the JAX path (every array leaf of the run is an
input; the models' geometry, a :class:`~robotadapt.sim._structure.Structure`, is folded in). The
generated C holds

* ``ra_init(dyn, ref0, carry)``: the loop's initial state;
* ``ra_step(dyn, carry, x, pre, rec)``: one controller sample (sensor, control law,
  adaptation, actuator limits, RK4 of the plant, the status checks that freeze a failed run),
  updating ``carry`` in place and writing the sample's record;
* ``ra_run(runs, n, dyn, ref0, xs, pres, carry, recs)``: ``runs`` whole runs of ``n`` samples.

Measurement noise: JAX's random numbers (threefry bits turned into normals through
``erf_inv``) are not translated to C. The values of the step that depend only on the sample's
inputs and on a random-number operation (the normal draws of
:meth:`~robotadapt.sim.events.MeasurementNoise.apply`) are computed by JAX beforehand for all
samples, from the same keys the JAX path derives (``fold_in(key, sample)``), and read by the
step from ``pres``. Every other operation of the step runs in C.
"""

from __future__ import annotations

import ctypes
import math

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np

from ..control.base import Setpoint
from ..sim import _loop
from ..sim.scalarize import _Node, scalar_graph
from . import _graphs
from ._build import build, load
from ._emit import HELPERS, count_operations, function_body, read_double
from ._errors import UnsupportedOperation


class _First(eqx.Module):
    """The first sample of a reference: what :func:`robotadapt.sim._loop._initial_carry` reads."""

    t: jax.Array
    q: jax.Array
    qd: jax.Array
    qdd: jax.Array


def _abstract(tree):
    return jax.tree.map(lambda leaf: jax.ShapeDtypeStruct(np.shape(leaf), jnp.result_type(leaf)), tree)


def _bind(nodes_arrays, array: str, exprs: dict) -> int:
    """Map every input node of ``nodes_arrays`` to ``array[k]`` (numeric dtypes only); returns the count."""
    k = 0
    for nodes in nodes_arrays:
        for node in nodes.reshape(-1):
            if np.issubdtype(np.dtype(node.dtype), np.number) or np.dtype(node.dtype) == np.bool_:
                try:
                    exprs[id(node)] = read_double(array, k, node.dtype, f"{array}[{k}]")
                except UnsupportedOperation:   # e.g. an unsigned key: named if the C code reads it
                    pass
            k += 1
    return k


def _presampled(graph, x_arrays):
    """The step's values drawn by JAX beforehand: ``(frontier nodes, nodes to evaluate, x input nodes)``.

    A node is drawn beforehand when it depends only on the per-sample inputs ``x`` and on the
    result of an operation without an elementwise rule (a random-number primitive, or any
    other such operation of the sample's time, setpoint or key alone); the frontier is the
    subset the rest of the step reads.
    """
    x_ids = {id(node) for nodes in x_arrays for node in nodes.reshape(-1)}
    per_sample, tainted = {}, set()
    for node in graph.order:
        if node.kind == "input":
            per_sample[id(node)] = id(node) in x_ids
            continue
        operands = node.args if node.kind == "op" else [e for a in node.source.operands for e in a.reshape(-1)]
        per_sample[id(node)] = all(per_sample.get(id(a), False) for a in operands if isinstance(a, _Node))
        if per_sample[id(node)] and (node.kind == "part" or any(id(a) in tainted for a in operands
                                                                 if isinstance(a, _Node))):
            tainted.add(id(node))
    frontier, seen = [], set()
    outputs = [e for array in graph.outputs for e in array.reshape(-1)]
    users = [n for n in graph.order if n.kind == "op" and id(n) not in tainted]
    for value in outputs + [a for n in users for a in n.args]:
        if isinstance(value, _Node) and id(value) in tainted and id(value) not in seen:
            seen.add(id(value))
            frontier.append(value)
    # Everything the frontier depends on (all of it per-sample), for JAX to evaluate.
    wanted, stack = set(), list(frontier)
    while stack:
        node = stack.pop()
        if id(node) in wanted:
            continue
        wanted.add(id(node))
        operands = node.args if node.kind == "op" else (
            [e for a in node.source.operands for e in a.reshape(-1)] if node.kind == "part" else [])
        stack.extend(a for a in operands if isinstance(a, _Node))
    evaluate = [n for n in graph.order if id(n) in wanted or (n.kind == "input" and id(n) in x_ids)]
    return frontier, evaluate


class LoopProgram:
    """The compiled closed loop of one run structure (see the module docstring).

    Parameters
    ----------
    dynamic, static
        The run's ``_Parts`` split by ``eqx.partition`` into its run-time array leaves (examples
        or ``jax.ShapeDtypeStruct``) and the rest.
    first, x
        Example (or abstract) first reference sample (:class:`_First`) and one sample's inputs
        (``robotadapt.sim._loop._Step``).
    substeps : int
    cache_key : str, optional
        The run structure's :func:`robotadapt.native._graphs.structure_key`: the traced and
        emitted loop is read from the on-disk cache under it when there (``cached`` is then
        true, and nothing is traced), and stored there otherwise (loops without noise draws).

    Raises
    ------
    UnsupportedOperation
        When the step holds an operation the emitter cannot translate (named).
    CompilerNotFound
        Without a working C compiler.
    """

    _LAYOUT = ("source", "step_operations", "n_dyn", "n_ref0", "n_carry", "n_x", "n_pre", "n_rec",
               "carry_shape", "record_shape")

    def __init__(self, dynamic, static, first, x, substeps: int, cache_key: str | None = None):
        entry = None if cache_key is None else _graphs.load(cache_key)
        if entry is not None:
            self.__dict__.update({name: entry[name] for name in self._LAYOUT})
            self.cached = True
        else:
            self._trace(dynamic, static, first, x, substeps)
            self.cached = False
            if cache_key is not None and not self.n_pre:
                # Entries hold no JAX-evaluated part: a loop with noise draws is traced in every process.
                _graphs.store(cache_key, {name: getattr(self, name) for name in self._LAYOUT})
        library = load(str(build(self.source)))
        self._run = library.ra_run
        self._run.argtypes = (ctypes.c_long, ctypes.c_long) + (ctypes.c_void_p,) * 6
        self._run.restype = None
        self._draw = None

    def _trace(self, dynamic, static, first, x, substeps):
        """Trace the loop to its scalar graphs and emit the C source (the work the cache saves)."""
        dynamic, first, x = (_abstract(tree) for tree in (dynamic, first, x))

        def init(dynamic, first):
            return _loop._initial_carry(eqx.combine(dynamic, static), first)

        def step(dynamic, carry, x):
            return _loop._step(eqx.combine(dynamic, static), substeps, carry, x)

        init_graph = scalar_graph(init, dynamic, first)
        carry = self.carry_shape = init_graph.out_shape
        step_graph = scalar_graph(step, dynamic, carry, x)
        self.record_shape = step_graph.out_shape[1]
        n_dyn = len(jax.tree.leaves(dynamic))
        n_carry = len(jax.tree.leaves(carry))

        # init(dyn, ref0) -> carry
        exprs = {}
        self.n_dyn = _bind(init_graph.inputs[:n_dyn], "dyn", exprs)
        self.n_ref0 = _bind(init_graph.inputs[n_dyn:], "ref0", exprs)
        init_out = [value for array in init_graph.outputs for value in array.reshape(-1)]
        self.n_carry = len(init_out)
        init_body = function_body(init_graph, exprs, [(f"carry[{k}]", v) for k, v in enumerate(init_out)])

        # step(dyn, carry, x, pre) -> carry, rec
        exprs = {}
        _bind(step_graph.inputs[:n_dyn], "dyn", exprs)
        _bind(step_graph.inputs[n_dyn:n_dyn + n_carry], "carry", exprs)
        x_arrays = step_graph.inputs[n_dyn + n_carry:]
        self._x_leaves = jax.tree.leaves(x)
        # The key (unsigned bits of JAX's PRNG) is the one non-numeric per-sample input: the last leaf.
        self._x_numeric = [np.issubdtype(leaf.dtype, np.floating) or np.issubdtype(leaf.dtype, np.signedinteger)
                           for leaf in self._x_leaves]
        if any(self._x_numeric[k] < self._x_numeric[k + 1] for k in range(len(self._x_numeric) - 1)):
            raise UnsupportedOperation("the step's per-sample inputs have a non-numeric leaf before a numeric one; "
                                       "use the JAX backend")
        self._frontier, self._evaluate = _presampled(step_graph, x_arrays)
        self._x_arrays = x_arrays
        k = 0
        for nodes, numeric in zip(x_arrays, self._x_numeric):
            if numeric:
                for node in nodes.reshape(-1):
                    exprs[id(node)] = read_double("x", k, node.dtype, f"x[{k}]")
                    k += 1
        self.n_x = k
        self.n_pre = len(self._frontier)
        given = {id(node): f"pre[{k}]" for k, node in enumerate(self._frontier)}
        step_out = [value for array in step_graph.outputs for value in array.reshape(-1)]
        carry_out, record_out = step_out[:self.n_carry], step_out[self.n_carry:]
        self.n_rec = len(record_out)
        step_body = function_body(step_graph, exprs, [(f"carry[{k}]", v) for k, v in enumerate(carry_out)]
                                  + [(f"rec[{k}]", v) for k, v in enumerate(record_out)], given=given)
        self.step_operations = count_operations(step_graph)
        self.source = "\n".join([
            "/* Generated by robotadapt.native: the closed loop of robotadapt.sim; compile without -ffast-math. */",
            "#include <math.h>",
            HELPERS,
            "static void ra_init(const double *dyn, const double *ref0, double *carry) {",
            *init_body,
            "}",
            f"/* {self.step_operations} operations per sample */",
            "static void ra_step(const double *dyn, double *carry, const double *x, const double *pre, double *rec) {",
            *step_body,
            "}",
            "void ra_run(long runs, long n, const double *dyn, const double *ref0, const double *xs,",
            "            const double *pres, double *carry, double *recs) {",
            "    long r, i;",
            "    for (r = 0; r < runs; ++r) {",
            f"        const double *d = dyn + r * {self.n_dyn};",
            f"        double *c = carry + r * {self.n_carry};",
            f"        double *rec = recs + r * n * {self.n_rec};",
            f"        const double *pre = pres ? pres + r * n * {self.n_pre} : 0;",
            "        ra_init(d, ref0, c);",
            "        for (i = 0; i < n; ++i)",
            f"            ra_step(d, c, xs + i * {self.n_x}, pre ? pre + i * {self.n_pre} : 0,",
            f"                    rec + i * {self.n_rec});",
            "    }",
            "}",
            "",
        ])

    # -- inputs ------------------------------------------------------------------------------

    @staticmethod
    def flat(tree) -> np.ndarray:
        """The numeric leaves of ``tree`` as one ``double`` vector (row-major, leaf after leaf)."""
        leaves = [np.asarray(leaf, dtype=float).reshape(-1) for leaf in jax.tree.leaves(tree)]
        return np.concatenate(leaves) if leaves else np.zeros(0)

    @staticmethod
    def sample_inputs(reference) -> np.ndarray:
        """``(n, n_x)``: the numeric per-sample inputs of a run (every ``_Step`` leaf but the key)."""
        x = sample_steps(reference)
        n = x.t.shape[0]
        columns = [np.asarray(leaf, dtype=float).reshape(n, -1) for leaf in jax.tree.leaves(x)]
        return np.ascontiguousarray(np.concatenate(columns, axis=1))

    def draws(self, xs, keys):
        """``(runs, n, n_pre)``: the values drawn by JAX beforehand (``None`` if none).

        ``xs`` is :meth:`sample_inputs`' ``(n, n_x)``, ``keys`` the per-sample keys ``(runs, n, 2)``.
        """
        if not self.n_pre:
            return None
        if self._draw is None:
            self._draw = jax.jit(jax.vmap(jax.vmap(self._frontier_values), in_axes=(None, 0)))
        return np.ascontiguousarray(np.asarray(self._draw(jnp.asarray(xs), keys), dtype=float))

    def _frontier_values(self, row, key):
        from ..sim.scalarize import _emit

        position = 0
        for nodes, numeric in zip(self._x_arrays, self._x_numeric):
            flat = jnp.reshape(key, (-1,)) if not numeric else None
            for i, node in enumerate(nodes.reshape(-1)):
                if numeric:
                    node.value = jnp.asarray(row[position], dtype=node.dtype)
                    position += 1
                else:
                    node.value = flat[i]
        for node in self._evaluate:
            if node.kind == "part":
                node.source.results = None
        _emit([n for n in self._evaluate if n.kind != "input"], set(), None, {})
        values = jnp.stack([jnp.asarray(node.value, dtype=float) for node in self._frontier])
        for node in self._evaluate:
            node.value = None
            if node.kind == "part":
                node.source.results = None
        return values

    # -- running -----------------------------------------------------------------------------

    def run(self, dyn, ref0, xs, pres, threads: int = 1):
        """Run ``dyn.shape[0]`` runs; returns ``(final carry (runs, n_carry), records (runs, n, n_rec))``."""
        runs, n = dyn.shape[0], xs.shape[0]
        dyn = np.ascontiguousarray(dyn, dtype=float)
        ref0 = np.ascontiguousarray(ref0, dtype=float)
        carry = np.empty((runs, self.n_carry))
        recs = np.empty((runs, n, self.n_rec))
        threads = max(1, min(int(threads), runs))
        bounds = [runs * k // threads for k in range(threads + 1)]

        def call(lo, hi):
            if hi <= lo:
                return
            self._run(hi - lo, n, dyn[lo:].ctypes.data, ref0.ctypes.data, xs.ctypes.data,
                      None if pres is None else pres[lo:].ctypes.data, carry[lo:].ctypes.data,
                      recs[lo:].ctypes.data)

        if threads == 1:
            call(0, runs)
        else:
            from concurrent.futures import ThreadPoolExecutor

            with ThreadPoolExecutor(threads) as pool:
                list(pool.map(call, bounds[:-1], bounds[1:]))
        return carry, recs

    def unflatten(self, carry, recs):
        """The final carry tree and the records tree (leading axes ``(runs,)`` and ``(runs, n)``)."""
        def split(flat, shape, lead):
            out, position = [], 0
            for leaf in jax.tree.leaves(shape):
                size = math.prod(leaf.shape)
                part = flat[..., position:position + size].reshape(lead + tuple(leaf.shape))
                out.append(part if leaf.dtype == np.float64 else part.astype(leaf.dtype))
                position += size
            return jax.tree.unflatten(jax.tree.structure(shape), out)

        return split(carry, self.carry_shape, carry.shape[:1]), split(recs, self.record_shape, recs.shape[:2])


def sample_steps(reference, keys=None):
    """The ``_Step`` of a run's samples, as :func:`robotadapt.sim.simulate._run` builds it."""
    t = np.asarray(reference.t)
    dt = t[1] - t[0]
    return _loop._Step(index=np.arange(t.shape[0]), t=t, t_next=np.concatenate([t[1:], t[-1:] + dt]),
                       setpoint=Setpoint(np.asarray(reference.q), np.asarray(reference.qd),
                                         np.asarray(reference.qdd)), key=keys)
