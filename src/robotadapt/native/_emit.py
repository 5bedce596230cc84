"""C99 from the scalar graph of :func:`robotadapt.sim.scalarize.scalar_graph`.

Every node becomes one ``const`` local of a straight-line function; the primitives map to C
operators and ``<math.h>`` functions with the semantics XLA gives them (NaN-propagating
``max``/``min``, ``integer_pow`` by the same square-and-multiply JAX lowers it to, ``sign``
keeping ``-0`` and NaN). Nothing is re-associated or contracted: the generated code must be
compiled without ``-ffast-math`` and with ``-ffp-contract=off``. ``integer_pow`` is written
out as its square-and-multiply statements (no loop, no helper call), so the function is one
basic block apart from selects: a vectoriser can run it across SIMD lanes
(:mod:`robotadapt.native._program`'s lane loop). Values known at trace time
are written as exact hexadecimal floating-point literals. Materialisations (``x / one``,
:mod:`robotadapt.sim.scalarize`) are plain reads of ``x``: ``x / 1.0 == x`` for every ``x``.

Outputs are written after every value is computed, so an output array may alias an input
array (a controller state updated in place).
"""

from __future__ import annotations

import math

import numpy as np

from ..sim.scalarize import ScalarGraph, _Node
from ._errors import UnsupportedOperation

HELPERS = """\
static inline double ra_max(double a, double b) { return ((a > b) | (a != a)) ? a : b; }
static inline double ra_min(double a, double b) { return ((a < b) | (a != a)) ? a : b; }
static inline double ra_sign(double x) { return x > 0.0 ? 1.0 : (x < 0.0 ? -1.0 : x); }
"""
"""Helpers of every generated file. ``ra_max``/``ra_min`` propagate a NaN of either operand
(XLA's semantics: ``a`` if it is NaN or the larger, else ``b``) in one select on one
comparison mask, which a vectoriser if-converts (a chain of selects on booleans it does not)."""

_LIBM_UNARY = {
    "sin": "sin", "cos": "cos", "tan": "tan", "asin": "asin", "acos": "acos", "atan": "atan",
    "sinh": "sinh", "cosh": "cosh", "tanh": "tanh", "asinh": "asinh", "acosh": "acosh", "atanh": "atanh",
    "exp": "exp", "exp2": "exp2", "expm1": "expm1", "log": "log", "log1p": "log1p", "sqrt": "sqrt",
    "cbrt": "cbrt", "erf": "erf", "erfc": "erfc", "floor": "floor", "ceil": "ceil", "abs": "fabs",
}
_LIBM_BINARY = {"atan2": "atan2", "pow": "pow", "nextafter": "nextafter", "rem": "fmod"}
_INFIX = {"add": "+", "add_any": "+", "sub": "-", "mul": "*", "div": "/",
          "eq": "==", "ne": "!=", "lt": "<", "le": "<=", "gt": ">", "ge": ">="}
_BITWISE = {"and": "&", "or": "|", "xor": "^"}
_IDENTITY = frozenset({"copy", "copy_p", "stop_gradient", "real", "conj"})


def c_type(dtype, what: str) -> str:
    """The C type of a graph value of ``dtype`` (``what`` names the value in an error)."""
    dtype = np.dtype(dtype)
    if dtype == np.float64:
        return "double"
    if dtype == np.int64:
        return "long long"
    if dtype in (np.int32, np.bool_):
        return "int"
    raise UnsupportedOperation(
        f"{what} has dtype {dtype}; the native backend computes in float64, int32/int64 and bool only. "
        "Use the JAX backend for this function.")


def read_double(array: str, k, dtype, what: str) -> str:
    """The C expression reading element ``k`` (an int, or a C index expression) of the ``double`` array ``array`` as a value of ``dtype``.

    Inputs and state travel as ``double``; integers are cast back and booleans compared with
    zero. ``what`` names the value in :func:`c_type`'s error.

    Examples
    --------
    >>> import numpy as np
    >>> read_double("in", 2, np.float64, "input 2"), read_double("x", 0, np.bool_, "x[0]")
    ('in[2]', '(x[0] != 0.0)')
    """
    ctype = c_type(dtype, what)
    if ctype == "double":
        return f"{array}[{k}]"
    if np.dtype(dtype) == np.bool_:
        return f"({array}[{k}] != 0.0)"
    return f"(({ctype}){array}[{k}])"


def literal(value) -> str:
    """An exact C literal of a NumPy scalar known at trace time."""
    dtype = value.dtype
    if dtype == np.bool_:
        return "1" if bool(value) else "0"
    if np.issubdtype(dtype, np.integer):
        number = int(value)
        if dtype == np.int64 and number == -2 ** 63:
            return "(-9223372036854775807LL - 1)"
        return f"{number}LL" if dtype == np.int64 else str(number)
    number = float(value)
    c_type(dtype, f"the constant {value!r}")
    if math.isnan(number):
        return "NAN"
    if math.isinf(number):
        return "INFINITY" if number > 0 else "(-INFINITY)"
    text = number.hex()
    return f"({text})" if number < 0 else text


def _unsupported(name: str, why: str = "") -> UnsupportedOperation:
    return UnsupportedOperation(
        f"the native backend has no exact C translation of the JAX operation {name!r}{why}; "
        "use the JAX backend for this function (it gives the same results, more slowly)")


def _expression(node: _Node, args: list[str]) -> str:
    """The C expression of one operation node on its operands' C expressions."""
    name = node.primitive.name
    params = node.params or {}
    floating = np.issubdtype(np.dtype(node.dtype), np.floating)
    operand_dtypes = [np.dtype(a.dtype) for a in node.args]
    operands_floating = bool(operand_dtypes) and np.issubdtype(operand_dtypes[0], np.floating)
    if name in _INFIX:
        return f"({args[0]} {_INFIX[name]} {args[1]})"
    if name == "neg":
        return f"(-{args[0]})"
    if name == "square":
        return f"({args[0]} * {args[0]})"
    if name in _IDENTITY:
        return args[0]
    if name == "reduce_precision":
        if (params.get("exponent_bits"), params.get("mantissa_bits")) == (11, 52):
            return args[0]
        raise _unsupported(name, f" to {params.get('exponent_bits')} exponent and {params.get('mantissa_bits')} "
                                 "mantissa bits")
    if name == "convert_element_type":
        target = c_type(node.dtype, "a converted value")
        if np.dtype(node.dtype) == np.bool_:
            return f"({args[0]} != 0)"
        return f"(({target})({args[0]}))"
    if name == "select_n":
        which, *cases = args
        expression = cases[-1]
        for index in range(len(cases) - 2, -1, -1):
            expression = f"({which} == {index} ? {cases[index]} : {expression})"
        return expression
    if name in ("max", "min"):
        if floating:
            return f"ra_{name}({args[0]}, {args[1]})"
        op = ">" if name == "max" else "<"
        return f"({args[0]} {op} {args[1]} ? {args[0]} : {args[1]})"
    if name == "clamp":
        low, x, high = args
        if floating:
            return f"ra_min(ra_max({x}, {low}), {high})"
        return f"({x} < {low} ? {low} : ({x} > {high} ? {high} : {x}))"
    if name == "integer_pow":
        raise ValueError("integer_pow is written by _integer_power")   # function_body's own case
    if name == "abs" and not floating:
        return f"({args[0]} < 0 ? -{args[0]} : {args[0]})"
    if name == "sign":
        return f"ra_sign({args[0]})" if floating else f"(({args[0]} > 0) - ({args[0]} < 0))"
    if name == "is_finite":
        return f"(isfinite({args[0]}) != 0)"
    if name == "rem" and not floating:
        return f"({args[0]} % {args[1]})"
    if name in _BITWISE:
        return f"({args[0]} {_BITWISE[name]} {args[1]})"
    if name == "not":
        return f"(!{args[0]})" if operand_dtypes[0] == np.bool_ else f"(~{args[0]})"
    if floating and operands_floating:
        if name in _LIBM_UNARY:
            return f"{_LIBM_UNARY[name]}({args[0]})"
        if name in _LIBM_BINARY:
            return f"{_LIBM_BINARY[name]}({args[0]}, {args[1]})"
        if name == "rsqrt":
            return f"(1.0 / sqrt({args[0]}))"
        if name == "logistic":
            return f"(1.0 / (1.0 + exp(-{args[0]})))"
        if name == "round":
            # RoundingMethod.AWAY_FROM_ZERO (0) is C's round; TO_NEAREST_EVEN (1) is nearbyint
            # in the default rounding mode.
            return f"{'nearbyint' if int(params.get('rounding_method', 0)) == 1 else 'round'}({args[0]})"
    if name == "pow" and floating:
        return f"pow({args[0]}, (double)({args[1]}))"
    raise _unsupported(name, f" on {', '.join(map(str, operand_dtypes))} operands")


def _integer_power(name: str, x: str, y: int, ctype: str, floating: bool, indent: str) -> list[str]:
    """The statements of ``name = x ** y`` as JAX lowers ``lax.integer_pow``.

    Square and multiply from the lowest bit (``acc`` takes the first factor as is, then
    ``acc * x``), and ``1 / acc`` for ``y < 0``: the same IEEE operations in the same order.
    Intermediate squares are locals ``<name>_<k>``.

    Examples
    --------
    >>> print("\\n".join(_integer_power("v3", "v1", -3, "double", True, "")))
    const double v3_1 = (v1 * v1);
    const double v3 = (1.0 / (v1 * v3_1));
    """
    if y < 0 and not floating:
        raise _unsupported("integer_pow", f" with a negative exponent {y} on integers")
    if y == 0:
        return [f"{indent}const {ctype} {name} = {'1.0' if floating else '1'};"]
    lines, acc, power, k, remaining = [], None, x, 0, abs(y)
    while remaining > 0:
        if remaining & 1:
            acc = power if acc is None else f"({acc} * {power})"
        remaining >>= 1
        if remaining > 0:
            k += 1
            lines.append(f"{indent}const {ctype} {name}_{k} = ({power} * {power});")
            power = f"{name}_{k}"
    lines.append(f"{indent}const {ctype} {name} = {f'(1.0 / {acc})' if y < 0 else acc};")
    return lines


def needed(graph: ScalarGraph, outputs, given=frozenset()) -> list[_Node]:
    """The nodes of ``graph.order`` the ``outputs`` (values) depend on, stopping at the ids in ``given``."""
    seen, stack = set(), [value for value in outputs if isinstance(value, _Node)]
    while stack:
        node = stack.pop()
        if id(node) in seen:
            continue
        seen.add(id(node))
        if id(node) in given or node.kind == "input":
            continue
        operands = node.args if node.kind == "op" else [e for a in node.source.operands for e in a.reshape(-1)]
        stack.extend(a for a in operands if isinstance(a, _Node) and id(a) not in seen)
    return [node for node in graph.order if id(node) in seen]


def function_body(graph: ScalarGraph, input_exprs: dict, outputs: list[tuple[str, object]],
                  indent: str = "    ", given: dict | None = None, load_inputs: bool = False) -> list[str]:
    """The statements of a straight-line C function computing ``graph``'s outputs.

    Parameters
    ----------
    graph : ScalarGraph
    input_exprs : dict
        ``id(input node) -> C expression`` reading that input (e.g. ``"in[3]"``, ``"s->theta[1]"``).
    outputs : list of (str, value)
        ``(assignable C target, graph value)`` for every output scalar; a value is a node or
        a NumPy scalar known at trace time. Written after everything is computed.
    indent : str
    given : dict, optional
        ``id(node) -> C expression`` of values computed elsewhere (any node, e.g. random
        numbers drawn by JAX beforehand): read, not computed, and their operands not needed.
        Only the nodes the outputs need are emitted.
    load_inputs : bool
        Read every input (and given value) into a ``const`` local first, so that selects choose
        between values rather than between memory reads (which a vectoriser does not
        if-convert).

    Returns
    -------
    list of str
        One line per statement.

    Raises
    ------
    UnsupportedOperation
        For a fallback primitive (a loop, a gather with traced indices, random numbers...), an
        operation or a dtype without a C translation: the message names it.
    """
    names: dict[int, str] = {}

    def ref(x) -> str:
        if isinstance(x, _Node):
            return names[id(x)]
        return literal(x)

    given = given or {}
    lines = []
    for node in needed(graph, [value for _, value in outputs], given):
        if id(node) in given or node.kind == "input":
            if node is graph.one:
                names[id(node)] = "1.0"
                continue
            if id(node) in given:
                expression = given[id(node)]
            elif id(node) in input_exprs:
                expression = input_exprs[id(node)]
            else:
                raise ValueError("an input node of the graph has no C expression")   # a caller's bug
            if load_inputs:
                name = f"v{len(lines)}"
                lines.append(f"{indent}const {c_type(node.dtype, 'an input')} {name} = {expression};")
                expression = name
            names[id(node)] = expression
            continue
        if node.kind == "part":
            raise _unsupported(node.source.primitive.name, " (it has no elementwise rule, so the scalar graph "
                                                           "evaluates it on whole arrays)")
        if node.primitive.name == "div" and node.args[1] is graph.one:
            names[id(node)] = ref(node.args[0])      # a materialisation: x / 1.0 == x
            continue
        name = f"v{len(lines)}"
        ctype = c_type(node.dtype, f"the result of {node.primitive.name!r}")
        if node.primitive.name == "integer_pow":
            lines.extend(_integer_power(name, ref(node.args[0]), int(node.params["y"]), ctype,
                                        bool(np.issubdtype(np.dtype(node.dtype), np.floating)), indent))
        else:
            lines.append(f"{indent}const {ctype} {name} = {_expression(node, [ref(a) for a in node.args])};")
        names[id(node)] = name
    # An output that is an input (or a given value) is read into a local first: the targets may
    # alias the arrays the inputs are read from (a state updated in place).
    for _, value in outputs:
        if isinstance(value, _Node) and (value.kind == "input" or id(value) in given) and value is not graph.one \
                and not names[id(value)].startswith("v"):
            name = f"v{len(lines)}"
            lines.append(f"{indent}const {c_type(value.dtype, 'an output')} {name} = {names[id(value)]};")
            names[id(value)] = name
    for target, value in outputs:
        lines.append(f"{indent}{target} = {ref(value)};")
    return lines


def count_operations(graph: ScalarGraph) -> int:
    """The number of operation nodes C evaluates (materialisations excluded)."""
    return sum(1 for node in graph.order if node.kind == "op"
               and not (node.primitive.name == "div" and node.args[1] is graph.one))
