"""The closed loop of :mod:`robotadapt.sim` as one C function: a whole run per foreign call.

A :class:`LoopProgram` is built from the very functions the JAX path scans,
:func:`robotadapt.sim._loop._initial_carry` and :func:`robotadapt.sim._loop._step`, traced to
their scalar graphs (:func:`robotadapt.sim.scalarize.scalar_graph`) with the same split of
run-time inputs and compile-time constants as the JAX path (every array leaf of the run is an
input; the models' geometry, a :class:`~robotadapt.sim._structure.Structure`, is folded in). The
generated C holds

* ``ra_init(dyn, ref0, carry)``: the loop's initial state;
* ``ra_step(dyn, cd, ci, x, xi, pre, rec, s)``: one controller sample (sensor, control law,
  adaptation, actuator limits, RK4 of the plant, the status checks that freeze a failed run),
  updating the state in place (its floating-point values in ``cd``, its integer and boolean
  values -- status, counters -- in the ``long long`` array ``ci``; the sample's inputs
  likewise in ``x`` and ``xi``) and writing the sample's record. Every value is read and written with the stride ``s``: ``s = 1`` is one run,
  ``s = L`` one lane of a struct-of-arrays block of ``L`` runs (the sample's inputs ``x``,
  the same for every run, are repeated in each lane: GCC 12 does not vectorise a select
  whose condition is the same in every lane);
* ``ra_run(runs, n, dyn, ref0, xs, pres, carry, recs)``: ``runs`` whole runs of ``n`` samples,
  one after the other (the scalar loop), or the same with the lane loop (``ra_run_lanes``).

Two libraries are built from the one emitted step, each when first needed:

* the scalar loop, for single runs and batches of fewer than :data:`LANES` runs;
* the lane loop, for larger batches: blocks of :data:`LANES` runs in struct-of-arrays layout,
  each sample one ``#pragma omp simd`` loop over the block's lanes around the inlined step
  (``-fopenmp-simd``). It is compiled for AVX-512F, AVX2 and the baseline ISA
  (``target_clones``; the loader's ``ifunc`` picks the clone the CPU supports when the
  library is loaded, so the cached library stays portable), on x86-64 with glibc and a
  compiler that has the attribute; elsewhere for the baseline only. A block whose runs
  are fewer than :data:`LANES` (a batch not a multiple of it) repeats its last run in the
  spare lanes and drops their results. The step's status checks are selects on each lane's
  own values, so a run that fails in one lane freezes there while the others go on. The
  lanes compute exactly what the scalar loop computes (the same IEEE operations, ``sqrt``
  and division correctly rounded in both), bit for bit: ``tests/test_native_lanes.py``.
  Integer state lives in ``ci`` because AVX2 has no vector conversion between ``double``
  and ``long long``; a loop whose step converts other run-time integers is not vectorised
  by the compiler and runs its lanes one after the other, at the scalar loop's speed.

  Vector math: ``sqrt``, ``fabs`` and the arithmetic are instructions, exact in every lane.
  Other ``<math.h>`` functions (``sin``, ``cos``, ``exp``... of the plant's kinematics or a
  summary's forward kinematics) have vector versions in glibc's ``libmvec`` (x86-64, glibc
  2.22 and later; ``atan2``, ``tan`` and the rest from 2.35), which GCC calls from the lane
  loop when the function is declared ``simd`` (:func:`_vector_math`). They are not
  correctly rounded: within 4 ulp of the exact value (glibc's stated bound; measured here,
  sin/cos on 8 million arguments: at most 3 ulp from libm's scalar result, 62 % of them
  differ in the last bits), so a lane loop that calls them agrees with the scalar loop to
  rounding, not bit for bit. Without ``libmvec`` (another libc, another compiler than GCC),
  a step with such a call is not vectorised.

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
from ._emit import HELPERS, c_type, count_operations, function_body, read_double
from ._errors import UnsupportedOperation

LANES = 8
"""Runs per block of the lane loop: one AVX-512 vector of doubles, two AVX2 vectors (measured
on the thesis loop, per sample and run: 203 ns with 8 lanes on AVX-512, 249 ns with 8 and
242 ns with 4 on AVX2, 737 ns scalar; ``docs/performance.md``)."""

LANE_FLAGS = ("-fno-tree-sink",)
"""Extra flags of the lane library: GCC's sinking pass moves a value used by one arm of a
select into that arm, and the if-conversion the vectoriser needs cannot compute a function
call there unconditionally; kept in place, the calls vectorise (an optimisation switch:
no value changes)."""

_VECTOR_MATH = {(2, 22): ("sin", "cos", "exp", "log"), (2, 35): (
    "tan", "asin", "acos", "atan", "sinh", "cosh", "tanh", "asinh", "acosh", "atanh", "exp2", "expm1", "log1p", "cbrt",
    "erf", "erfc")}
_VECTOR_MATH_BINARY = {(2, 22): ("pow",), (2, 35): ("atan2",)}
"""The double-precision functions of glibc's ``libmvec`` on x86-64 from each glibc version."""


def _vector_math() -> tuple[str, tuple]:
    """The lane library's declarations of ``libmvec``'s functions and the linker options (module docstring).

    Each function the emitter writes as ``<name>(...)`` is redeclared as ``ra_v_<name>`` with
    the assembler name ``<name>`` (scalar calls are libm's) and GCC's ``simd`` attribute (the
    lane loop calls ``_ZGV<isa>N<lanes>v_<name>``), then ``#define`` d over the name. The
    new name keeps GCC from fusing ``sin`` and ``cos`` into a scalar ``sincos`` call. Empty
    (no declarations, no ``-lmvec``) off x86-64 Linux with glibc 2.22 or later, and with
    compilers other than GCC (``#if``).
    """
    import platform

    libc, version = platform.libc_ver()
    if platform.system() != "Linux" or platform.machine() != "x86_64" or libc != "glibc":
        return "", ()
    try:
        release = tuple(int(part) for part in version.split(".")[:2])
    except ValueError:
        return "", ()
    lines = ["#if defined(__GNUC__) && !defined(__clang__)"]
    for table, arguments in ((_VECTOR_MATH, "double"), (_VECTOR_MATH_BINARY, "double, double")):
        for since, names in table.items():
            if release < since:
                continue
            for name in names:
                lines += [f'extern double ra_v_{name}({arguments}) __asm__("{name}") '
                          '__attribute__((simd("notinbranch"), const, nothrow));',
                          f"#define {name} ra_v_{name}"]
    if len(lines) == 1:
        return "", ()
    return "\n".join(["#include <math.h>", *lines, "#endif", ""]), ("-lmvec",)


_LANE_TARGETS = """\
#if defined(__x86_64__) && defined(__ELF__) && defined(__GLIBC__) && defined(__has_attribute)
#if __has_attribute(target_clones)
#define RA_LANE_TARGETS __attribute__((target_clones("avx512f", "avx2", "default")))
#endif
#endif
#ifndef RA_LANE_TARGETS
#define RA_LANE_TARGETS
#endif"""
"""The ISAs of the lane loop (module docstring): one clone each, chosen by the CPU at load."""


class _First(eqx.Module):
    """The first sample of a reference: what :func:`robotadapt.sim._loop._initial_carry` reads."""

    t: jax.Array
    q: jax.Array
    qd: jax.Array
    qdd: jax.Array


def _abstract(tree):
    return jax.tree.map(lambda leaf: jax.ShapeDtypeStruct(np.shape(leaf), jnp.result_type(leaf)), tree)


def _bind(nodes_arrays, array: str, exprs: dict, stride: str = "") -> int:
    """Map every input node of ``nodes_arrays`` to ``array[k<stride>]`` (numeric dtypes only); returns the count."""
    k = 0
    for nodes in nodes_arrays:
        for node in nodes.reshape(-1):
            if np.issubdtype(np.dtype(node.dtype), np.number) or np.dtype(node.dtype) == np.bool_:
                try:
                    exprs[id(node)] = read_double(array, f"{k}{stride}", node.dtype, f"{array}[{k}]")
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
    summary : robotadapt.study.metrics.RunMetrics, optional
        Accumulate these metrics' per-sample terms inside the loop (:meth:`~robotadapt.study.metrics.RunMetrics.terms`,
        :meth:`~robotadapt.study.metrics.RunMetrics.accumulate`) instead of recording the
        samples: ``dynamic`` is then ``(the run's parts, the interval ends of its events)``,
        the state ``(loop carry, (accumulators, previous tau))`` and the record empty.

    Raises
    ------
    UnsupportedOperation
        When the step holds an operation the emitter cannot translate (named).
    CompilerNotFound
        Without a working C compiler.
    """

    _LAYOUT = ("source", "step_operations", "n_dyn", "n_ref0", "n_carry", "n_x", "n_pre", "n_rec",
               "carry_integer", "x_integer", "carry_shape", "record_shape")

    def __init__(self, dynamic, static, first, x, substeps: int, cache_key: str | None = None, summary=None):
        entry = None if cache_key is None else _graphs.load(cache_key)
        if entry is not None:
            self.__dict__.update({name: entry[name] for name in self._LAYOUT})
            self.cached = True
        else:
            self._trace(dynamic, static, first, x, substeps, summary)
            self.cached = False
            if cache_key is not None and not self.n_pre:
                # Entries hold no JAX-evaluated part: a loop with noise draws is traced in every process.
                _graphs.store(cache_key, {name: getattr(self, name) for name in self._LAYOUT})
        self._loops = {}
        self._draw = None

    def _loop(self, lanes: bool):
        """The compiled scalar (``lanes=False``) or lane loop, built and loaded when first asked for."""
        loop = self._loops.get(lanes)
        if loop is None:
            preamble, libraries = _vector_math() if lanes else ("", ())
            library = load(str(build(preamble + self.source + self._driver(lanes), libraries,
                                     LANE_FLAGS if lanes else ())))
            loop = library.ra_run_lanes if lanes else library.ra_run
            loop.argtypes = (ctypes.c_long, ctypes.c_long) + (ctypes.c_void_p,) * 6
            loop.restype = None
            self._loops[lanes] = loop
        return loop

    def _driver(self, lanes: bool) -> str:
        """The C of one of the two loops over the step (module docstring)."""
        nd, nc, nx, npre, nr = self.n_dyn, self.n_carry, self.n_x, self.n_pre, self.n_rec
        integers = ", ".join(map(str, self.carry_integer)) or "0"
        count = len(self.carry_integer)
        x_integers = ", ".join(map(str, self.x_integer)) or "0"
        x_count = len(self.x_integer)
        slots = [f"static const int ra_integer[] = {{{integers}}};   /* the state's integer slots */",
                 f"static const int ra_x_integer[] = {{{x_integers}}};   /* the sample inputs' integer slots */"]
        if not lanes:
            return "\n".join(slots + [
                "void ra_run(long runs, long n, const double *dyn, const double *ref0, const double *xs,",
                "            const double *pres, double *carry, double *recs) {",
                "    long r, i;",
                "    int j;",
                f"    long long ci[{max(nc, 1)}], xi[{max(nx, 1)}];",
                "    for (r = 0; r < runs; ++r) {",
                f"        const double *d = dyn + r * {nd};",
                f"        double *c = carry + r * {nc};",
                f"        double *rec = recs + r * n * {nr};",
                f"        const double *pre = pres ? pres + r * n * {npre} : 0;",
                "        ra_init(d, ref0, c);",
                f"        for (j = 0; j < {count}; ++j) ci[ra_integer[j]] = (long long)c[ra_integer[j]];",
                "        for (i = 0; i < n; ++i) {",
                f"            for (j = 0; j < {x_count}; ++j) xi[ra_x_integer[j]] = (long long)xs[i * {nx} + ra_x_integer[j]];",
                f"            ra_step(d, c, ci, xs + i * {nx}, xi, pre ? pre + i * {npre} : 0, rec + i * {nr}, 1);",
                "        }",
                f"        for (j = 0; j < {count}; ++j) c[ra_integer[j]] = (double)ci[ra_integer[j]];",
                "    }",
                "}",
                "",
            ])
        L = LANES
        return "\n".join([_LANE_TARGETS] + slots + [
            "RA_LANE_TARGETS void ra_run_lanes(long runs, long n, const double *dyn, const double *ref0,",
            "                                  const double *xs, const double *pres, double *carry, double *recs) {",
            f"    double d[{max(nd, 1) * L}], cd[{max(nc, 1) * L}], pb[{max(npre, 1) * L}], rb[{max(nr, 1) * L}],",
            f"           xb[{max(nx, 1) * L}];",
            f"    double c0[{max(nc, 1)}];",
            f"    long long ci[{max(nc, 1) * L}], xi[{max(nx, 1) * L}];",
            "    long r, i, run;",
            "    int l, k, j, valid;",
            f"    for (r = 0; r < runs; r += {L}) {{",
            f"        valid = runs - r < {L} ? (int)(runs - r) : {L};",
            f"        for (l = 0; l < {L}; ++l) {{   /* spare lanes repeat the block's last run */",
            "            run = r + (l < valid ? l : valid - 1);",
            f"            ra_init(dyn + run * {nd}, ref0, c0);",
            f"            for (k = 0; k < {nd}; ++k) d[k * {L} + l] = dyn[run * {nd} + k];",
            f"            for (k = 0; k < {nc}; ++k) cd[k * {L} + l] = c0[k];",
            f"            for (j = 0; j < {count}; ++j) ci[ra_integer[j] * {L} + l] = (long long)c0[ra_integer[j]];",
            "        }",
            "        for (i = 0; i < n; ++i) {",
            f"            for (k = 0; k < {nx}; ++k)   /* the sample's inputs in every lane (no invariant selects) */",
            f"                for (l = 0; l < {L}; ++l) xb[k * {L} + l] = xs[i * {nx} + k];",
            f"            for (j = 0; j < {x_count}; ++j)",
            f"                for (l = 0; l < {L}; ++l) xi[ra_x_integer[j] * {L} + l] = (long long)xs[i * {nx} + ra_x_integer[j]];",
            "            if (pres)",
            f"                for (l = 0; l < {L}; ++l)",
            f"                    for (k = 0; k < {npre}; ++k)",
            f"                        pb[k * {L} + l] = pres[((r + (l < valid ? l : valid - 1)) * n + i) * {npre} + k];",
            "#pragma omp simd",
            f"            for (l = 0; l < {L}; ++l)",
            f"                ra_step(d + l, cd + l, ci + l, xb + l, xi + l, pb + l, rb + l, {L});",
            "            for (l = 0; l < valid; ++l)",
            f"                for (k = 0; k < {nr}; ++k) recs[((r + l) * n + i) * {nr} + k] = rb[k * {L} + l];",
            "        }",
            "        for (l = 0; l < valid; ++l) {",
            f"            for (k = 0; k < {nc}; ++k) carry[(r + l) * {nc} + k] = cd[k * {L} + l];",
            f"            for (j = 0; j < {count}; ++j)",
            f"                carry[(r + l) * {nc} + ra_integer[j]] = (double)ci[ra_integer[j] * {L} + l];",
            "        }",
            "    }",
            "}",
            "",
        ])

    def _trace(self, dynamic, static, first, x, substeps, summary=None):
        """Trace the loop to its scalar graphs and emit the C source (the work the cache saves)."""
        dynamic, first, x = (_abstract(tree) for tree in (dynamic, first, x))

        def init(dynamic, first):
            if summary is None:
                return _loop._initial_carry(eqx.combine(dynamic, static), first)
            parts = eqx.combine(dynamic[0], static)
            carry = _loop._initial_carry(parts, first)
            tau = jnp.zeros_like(first.q[0])
            terms = summary.terms(parts.plant, parts.schedule.times, dynamic[1], first.t[0], first.q[0], first.q[0],
                                  tau, tau, True, parts.controller.parameter_estimate(carry.controller_state),
                                  parts.controller.model.parameter_names)
            return carry, (summary.start(terms), tau)

        def step(dynamic, carry, x):
            if summary is None:
                return _loop._step(eqx.combine(dynamic, static), substeps, carry, x)
            parts = eqx.combine(dynamic[0], static)
            carry, (accumulators, tau_before) = carry
            carry, (q, _, _, tau, estimates) = _loop._step(parts, substeps, carry, x)
            first = x.index == 0
            terms = summary.terms(parts.plant, parts.schedule.times, dynamic[1], x.t, q, x.setpoint.q, tau,
                                  tau_before, first, estimates, parts.controller.model.parameter_names)
            return (carry, (summary.accumulate(accumulators, terms, first), tau)), ()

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

        # step(dyn, carry, x, pre) -> carry, rec; every per-run value at stride s (module docstring)
        exprs = {}
        _bind(step_graph.inputs[:n_dyn], "dyn", exprs, " * s")
        slots = [node for nodes in step_graph.inputs[n_dyn:n_dyn + n_carry] for node in nodes.reshape(-1)]
        self.carry_integer = tuple(k for k, node in enumerate(slots) if np.dtype(node.dtype) != np.float64)
        for k, node in enumerate(slots):
            try:
                exprs[id(node)] = _state_read("cd", "ci", k, node.dtype, k in self.carry_integer)
            except UnsupportedOperation:   # e.g. an unsigned key: named if the C code reads it
                pass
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
        k, integers = 0, []
        for nodes, numeric in zip(x_arrays, self._x_numeric):
            if numeric:
                for node in nodes.reshape(-1):
                    integer = np.dtype(node.dtype) != np.float64
                    exprs[id(node)] = _state_read("x", "xi", k, node.dtype, integer)
                    integers += [k] if integer else []
                    k += 1
        self.n_x, self.x_integer = k, tuple(integers)
        self.n_pre = len(self._frontier)
        given = {id(node): f"pre[{k} * s]" for k, node in enumerate(self._frontier)}
        step_out = [value for array in step_graph.outputs for value in array.reshape(-1)]
        carry_out, record_out = step_out[:self.n_carry], step_out[self.n_carry:]
        self.n_rec = len(record_out)
        step_body = function_body(step_graph, exprs,
                                  [(f"{'ci' if k in self.carry_integer else 'cd'}[{k} * s]", v)
                                   for k, v in enumerate(carry_out)]
                                  + [(f"rec[{k} * s]", v) for k, v in enumerate(record_out)],
                                  given=given, load_inputs=True)
        self.step_operations = count_operations(step_graph)
        self.source = "\n".join([
            "/* Generated by robotadapt.native: the closed loop of robotadapt.sim; compile without -ffast-math. */",
            "#include <math.h>",
            "#if defined(__GNUC__)",
            "#define RA_INLINE static inline __attribute__((always_inline))",
            "#else",
            "#define RA_INLINE static inline",
            "#endif",
            HELPERS,
            "static void ra_init(const double *dyn, const double *ref0, double *carry) {",
            *init_body,
            "}",
            f"/* {self.step_operations} operations per sample */",
            "RA_INLINE void ra_step(const double *dyn, double *cd, long long *ci, const double *x, const long long *xi,",
            "                       const double *pre, double *rec, const long s) {",
            "    (void)ci; (void)x; (void)xi; (void)pre;",
            *step_body,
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

    def run(self, dyn, ref0, xs, pres, threads: int = 1, lanes: bool | None = None):
        """Run ``dyn.shape[0]`` runs; returns ``(final carry (runs, n_carry), records (runs, n, n_rec))``.

        ``lanes`` picks the loop (default: the lane loop for at least :data:`LANES` runs, the
        scalar loop for fewer); the runs are shared among ``threads`` threads in whole blocks of
        :data:`LANES` runs on the lane loop. Both loops give the same numbers.
        """
        runs, n = dyn.shape[0], xs.shape[0]
        dyn = np.ascontiguousarray(dyn, dtype=float)
        ref0 = np.ascontiguousarray(ref0, dtype=float)
        carry = np.empty((runs, self.n_carry))
        recs = np.empty((runs, n, self.n_rec))
        lanes = runs >= LANES if lanes is None else bool(lanes)
        loop = self._loop(lanes)
        unit = LANES if lanes else 1
        blocks = -(-runs // unit)
        threads = max(1, min(int(threads), blocks))
        bounds = [min(runs, unit * (blocks * k // threads)) for k in range(threads + 1)]

        def call(lo, hi):
            if hi <= lo:
                return
            loop(hi - lo, n, dyn[lo:].ctypes.data, ref0.ctypes.data, xs.ctypes.data,
                 None if pres is None else pres[lo:].ctypes.data, carry[lo:].ctypes.data, recs[lo:].ctypes.data)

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


def _state_read(floats: str, integers: str, k: int, dtype, integer: bool) -> str:
    """The C expression of slot ``k`` of the step's state or sample inputs: ``floats[k * s]``, or
    from the ``long long`` array ``integers`` for an integer or boolean slot."""
    if not integer:
        return f"{floats}[{k} * s]"
    ctype = c_type(dtype, f"slot {k} of {floats}")
    if np.dtype(dtype) == np.bool_:
        return f"({integers}[{k} * s] != 0)"
    return f"{integers}[{k} * s]" if ctype == "long long" else f"(({ctype}){integers}[{k} * s])"


def sample_steps(reference, keys=None):
    """The ``_Step`` of a run's samples, as :func:`robotadapt.sim.simulate._run` builds it."""
    t = np.asarray(reference.t)
    dt = t[1] - t[0]
    return _loop._Step(index=np.arange(t.shape[0]), t=t, t_next=np.concatenate([t[1:], t[-1:] + dt]),
                       setpoint=Setpoint(np.asarray(reference.q), np.asarray(reference.qd),
                                         np.asarray(reference.qdd)), key=keys)
