"""Pyomo expressions compiled once into one vectorised numpy function.

:func:`compile_expressions` walks a list of Pyomo expressions once and writes
a Python function that evaluates all of them with numpy, every leaf (a
variable or a mutable parameter) being an input that may be an array: the
same expressions at many points in one call, as ``pyomo.dae.Simulator``'s
templates do for its integrators. Shared sub-expressions (named
``Expression`` components, and any node object that occurs twice) are
evaluated once. The error estimate (:mod:`pyomo_ucav.error`) uses it to
evaluate a model's constraints at the ``N_k + 1`` points of every interval
without building a second model.

Supported nodes: sums (also linear), products, monomials, divisions, powers,
negation, ``abs``, ``min``/``max``, unary functions (``exp``, ``log``,
``sqrt``, trigonometric and hyperbolic ones, ``floor``, ``ceil``), and
``Expr_if`` with its relational conditions. An ``ExternalFunction`` (or any
other node) raises :class:`NotCompilable`.

Where Pyomo would raise on evaluation (``log`` of a number <= 0, a division by
zero) the compiled function gives NaN at that point, and the NaN propagates
(numpy's -inf or inf could turn finite downstream: exp(log 0) = 0, 1/(1/0) = 0)
-- except in the branch an ``Expr_if`` does not take, which Pyomo evaluates
(and fails on) and the compiled ``np.where`` discards.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np
from pyomo.core.expr import numeric_expr as ne
from pyomo.core.expr import relational_expr as rel

__all__ = ["NotCompilable", "CompiledExpressions", "compile_expressions", "node_code", "native_code", "NAMESPACE"]


class NotCompilable(ValueError):
    """An expression holds a node :func:`compile_expressions` cannot translate."""


#: Pyomo's unary function names -> numpy
_UNARY = {
    "exp": "np.exp",
    "log": "_log",
    "log10": "_log10",
    "sqrt": "np.sqrt",
    "sin": "np.sin",
    "cos": "np.cos",
    "tan": "np.tan",
    "asin": "np.arcsin",
    "acos": "np.arccos",
    "atan": "np.arctan",
    "sinh": "np.sinh",
    "cosh": "np.cosh",
    "tanh": "np.tanh",
    "asinh": "np.arcsinh",
    "acosh": "np.arccosh",
    "atanh": "np.arctanh",
    "floor": "np.floor",
    "ceil": "np.ceil",
}


@dataclass
class CompiledExpressions:
    """A compiled list of expressions.

    Attributes
    ----------
    inputs : the leaf keys, in argument order (what ``leaf_key`` returned).
    leaf_times : per expression, the set of tags ``leaf_key`` attached to its
        leaves (e.g. the time of each variable), for the caller to check.
    source : the generated Python source (for debugging).
    n_operations : number of generated assignments.
    """

    inputs: list
    leaf_times: list
    source: str = field(repr=False)
    n_operations: int = 0
    _fn: Any = field(default=None, repr=False)  # the compiled function

    def __call__(self, values) -> list:
        """Evaluate every expression: ``values`` in the order of :attr:`inputs`.

        Each value is a float or an array (all arrays of one shape); results
        broadcast to that shape.
        """
        args = [v if isinstance(v, np.ndarray) else np.float64(v) for v in values]
        with np.errstate(all="ignore"):
            out = self._fn(args)
        shape = np.broadcast_shapes(*(np.shape(a) for a in args)) if args else ()
        return [np.broadcast_to(np.asarray(o, dtype=float), shape) for o in out]


def compile_expressions(exprs, leaf_key) -> CompiledExpressions:
    """Compile ``exprs`` (Pyomo expressions or numbers) into one numpy function.

    ``leaf_key(leaf) -> (key, tag)`` is called once per distinct variable or
    mutable-parameter object: ``key`` (hashable) names the input (leaves with
    the same key share it), ``tag`` is collected per expression in
    :attr:`CompiledExpressions.leaf_times` (None is not collected). It may raise
    :class:`NotCompilable`.
    """
    names: dict = {}  # id(node) -> code name / frozenset of tags
    tags: dict = {}
    keep = []  # nodes whose id is memoised stay alive
    inputs: list = []
    input_name: dict = {}
    lines: list = []

    def leaf(node):
        key, tag = leaf_key(node)
        if key not in input_name:
            input_name[key] = "a%d" % len(inputs)
            inputs.append(key)
        return input_name[key], (frozenset() if tag is None else frozenset([tag]))

    def visit(root):
        stack = [(root, False)]
        while stack:
            node, ready = stack.pop()
            if _memo_hit(node, names):
                continue
            if not hasattr(node, "is_expression_type"):
                native_code(node)  # numbers are written inline
                continue
            if not node.is_expression_type():
                if node.is_variable_type() or (node.is_parameter_type() and node.mutable):
                    names[id(node)], tags[id(node)] = leaf(node)
                else:  # an immutable parameter or a numeric constant
                    names[id(node)], tags[id(node)] = repr(float(node.value)), frozenset()
                keep.append(node)
                continue
            args = node.args
            if not ready:
                stack.append((node, True))
                stack.extend((a, False) for a in args if not _memo_hit(a, names))
                continue
            refs = [_ref(a, names) for a in args]
            if node.is_named_expression_type():
                name = refs[0]  # an alias of its body
            else:
                name = "t%d" % len(lines)
                lines.append("    %s = %s" % (name, node_code(node, refs)))
            names[id(node)] = name
            tags[id(node)] = frozenset().union(*(tags.get(id(a), frozenset()) for a in args))
            keep.append(node)

    results, leaf_times = [], []
    for e in exprs:
        visit(e)
        results.append(_ref(e, names))
        leaf_times.append(set(tags.get(id(e), frozenset())))
    head = "    (%s,) = _in" % ", ".join(input_name[k] for k in inputs) if inputs else ""
    source = "def _compiled(_in):\n%s\n%s\n    return [%s]\n" % (head, "\n".join(lines), ", ".join(results))
    namespace = dict(NAMESPACE)
    exec(compile(source, "<pyomo_ucav.vectorize>", "exec"), namespace)
    return CompiledExpressions(inputs, leaf_times, source, len(lines), namespace["_compiled"])


def _div(a, b):
    """a / b, NaN where b == 0 (Pyomo raises ZeroDivisionError there)."""
    return a / np.where(b == 0, np.nan, b)


def _log(x):
    """log x, NaN where x <= 0 (math.log raises there; numpy's -inf at 0 could turn finite)."""
    return np.log(np.where(x > 0, x, np.nan))


def _log10(x):
    return np.log10(np.where(x > 0, x, np.nan))


#: the names the generated code uses besides its inputs
NAMESPACE = {"np": np, "_div": _div, "_log": _log, "_log10": _log10}


def _memo_hit(node, names) -> bool:
    return hasattr(node, "is_expression_type") and id(node) in names


def _ref(node, names) -> str:
    if not hasattr(node, "is_expression_type"):
        return native_code(node)
    return names[id(node)]


def native_code(number) -> str:
    """A native number as code (a bool, an int, a float; not a complex)."""
    if isinstance(number, (bool, int, float, np.integer, np.floating)):
        return "(%r)" % float(number)
    raise NotCompilable("constant %r of type %s" % (number, type(number).__name__))


def node_code(node, a) -> str:
    """The numpy code of one node from the code names of its arguments."""
    if isinstance(node, (ne.SumExpression, ne.LinearExpression)):
        return " + ".join(a) if a else "0.0"
    if isinstance(node, (ne.ProductExpression, ne.MonomialTermExpression)):
        return "%s * %s" % (a[0], a[1])
    if isinstance(node, ne.DivisionExpression):
        den = node.args[1]
        if isinstance(den, (int, float)) and den != 0:
            return "%s / %s" % (a[0], a[1])
        return "_div(%s, %s)" % (a[0], a[1])  # Pyomo raises on a zero divisor: NaN there
    if isinstance(node, ne.PowExpression):
        return "np.power(%s, %s)" % (a[0], a[1])
    if isinstance(node, ne.NegationExpression):
        return "-%s" % a[0]
    if isinstance(node, ne.AbsExpression):
        return "np.abs(%s)" % a[0]
    if isinstance(node, ne.UnaryFunctionExpression):
        fn = _UNARY.get(node.getname())
        if fn is None:
            raise NotCompilable("unary function %r" % node.getname())
        return "%s(%s)" % (fn, a[0])
    if isinstance(node, ne.MaxExpression):
        return "np.maximum.reduce(np.broadcast_arrays(%s))" % ", ".join(a)
    if isinstance(node, ne.MinExpression):
        return "np.minimum.reduce(np.broadcast_arrays(%s))" % ", ".join(a)
    if isinstance(node, ne.Expr_ifExpression):
        return "np.where(%s, %s, %s)" % (a[0], a[1], a[2])
    if isinstance(node, rel.EqualityExpression):
        return "(%s == %s)" % (a[0], a[1])
    if isinstance(node, rel.InequalityExpression):
        return "(%s %s %s)" % (a[0], "<" if node.strict else "<=", a[1])
    if isinstance(node, rel.RangedExpression):
        s1, s2 = node.strict
        return "((%s %s %s) & (%s %s %s))" % (a[0], "<" if s1 else "<=", a[1], a[1], "<" if s2 else "<=", a[2])
    raise NotCompilable("expression node %s" % type(node).__name__)
