"""pyomo_ucav.vectorize: compiled numpy functions against Pyomo's own evaluation."""

import math

import numpy as np
import pyomo.environ as pyo
import pytest
from hypothesis import assume, example, given, settings, strategies as st

from pyomo_ucav.vectorize import NotCompilable, compile_expressions

POINTS = [(-1.3, 0.4), (0.0, 2.0), (0.7, -0.2), (2.5, 1.1), (-0.4, -3.0)]


def model():
    m = pyo.ConcreteModel()
    m.x = pyo.Var(initialize=0.5)
    m.y = pyo.Var(initialize=0.5)
    m.p = pyo.Param(mutable=True, initialize=1.7)
    m.e = pyo.Expression(expr=m.x * m.y + m.p)  # a named, shared sub-expression
    return m


def pyomo_values(m, expr):
    out = []
    for x, y in POINTS:
        m.x.value, m.y.value = x, y
        try:
            v = pyo.value(expr)
            out.append(float(v) if isinstance(v, (int, float)) and math.isfinite(v) else np.nan)
        except (ArithmeticError, ValueError, TypeError):  # TypeError: a complex power
            out.append(np.nan)
    return np.array(out)


def compiled_values(m, exprs):
    fn = compile_expressions(exprs, lambda leaf: (leaf.name, None))
    arrays = {"x": np.array([p[0] for p in POINTS]), "y": np.array([p[1] for p in POINTS]), "p": pyo.value(m.p)}
    return fn([arrays[k] for k in fn.inputs]), fn


UNARY = [pyo.exp, pyo.log, pyo.sqrt, pyo.sin, pyo.cos, pyo.tanh, pyo.atan, abs]
BINARY = ["+", "-", "*", "/", "**"]


def _expr_strategy():
    """Random expression trees over x, y, the mutable p, the named e and constants."""
    leaves = st.sampled_from(["x", "y", "p", "e", 0.5, 2.0, -1.5, 3])

    def extend(children):
        unary = st.tuples(st.sampled_from(range(len(UNARY))), children)
        binary = st.tuples(st.sampled_from(BINARY), children, children)
        cond = st.tuples(st.just("if"), children, children, children)
        return unary | binary | cond

    return st.recursive(leaves, extend, max_leaves=12)


def _to_pyomo(m, tree):
    if isinstance(tree, str):
        return {"x": m.x, "y": m.y, "p": m.p, "e": m.e}[tree]
    if isinstance(tree, (int, float)):
        return tree
    if tree[0] == "if":
        a, b, c = (_to_pyomo(m, t) for t in tree[1:])
        return pyo.Expr_if(IF=a <= 0.3, THEN=b, ELSE=c)
    if isinstance(tree[0], int):
        return UNARY[tree[0]](_to_pyomo(m, tree[1]))
    op, a, b = tree[0], _to_pyomo(m, tree[1]), _to_pyomo(m, tree[2])
    if op == "**":
        b = 2 if not isinstance(b, (int, float)) else b  # keep powers real where Pyomo's are
    return {"+": lambda: a + b, "-": lambda: a - b, "*": lambda: a * b, "/": lambda: a / b, "**": lambda: a**b}[op]()


@settings(max_examples=150, deadline=None, derandomize=True)  # the same examples in every CI run
@given(_expr_strategy())
@example(("if", "x", "x", ("**", -1.5, 0.5)))  # found in CI: a complex constant under an Expr_if
def test_random_expressions_match_pyomo(tree):
    m = model()
    try:
        expr = _to_pyomo(m, tree)
    except (ArithmeticError, ValueError, TypeError):  # Pyomo folds constants: log(-1.5)
        assume(False)
    assume(not isinstance(expr, complex))  # (-1.5) ** 0.5 folded by Python
    if isinstance(expr, (int, float)):
        expr = expr + 0 * m.x
    ref = pyomo_values(m, expr)
    try:
        (got,), _ = compiled_values(m, [expr])
    except NotCompilable as err:  # a complex constant Python folded inside the tree: refused, said so
        assert "complex" in str(err), err
        return
    got = np.broadcast_to(got, ref.shape)  # an expression of p alone is a scalar
    finite = np.isfinite(ref)
    # where Pyomo evaluates, the same number; where it cannot, NaN (or inf)
    np.testing.assert_allclose(got[finite], ref[finite], rtol=1e-12, atol=1e-12)
    # where Pyomo cannot, neither can the compiled function -- except under an Expr_if,
    # whose untaken branch Pyomo evaluates (and fails on) and np.where discards
    if not _has_if(tree):
        assert not np.any(np.isfinite(got[~finite])), (got, ref)


def _has_if(tree):
    return isinstance(tree, tuple) and (tree[0] == "if" or any(_has_if(t) for t in tree[1:]))


def test_named_expressions_are_evaluated_once():
    m = model()
    exprs = [m.e + 1, m.e * m.e, pyo.exp(m.e)]
    vals, fn = compiled_values(m, exprs)
    x, y = ("a%d" % fn.inputs.index(k) for k in ("x", "y"))
    assert fn.source.count("%s * %s" % (x, y)) + fn.source.count("%s * %s" % (y, x)) == 1
    for v, e in zip(vals, exprs):
        np.testing.assert_allclose(v, pyomo_values(m, e), rtol=1e-14)


def test_leaf_tags_are_collected_per_expression():
    m = pyo.ConcreteModel()
    m.v = pyo.Var([0, 1, 2], initialize=1.0)
    fn = compile_expressions([m.v[0] + m.v[1], 2 * m.v[2]], lambda leaf: (leaf.name, leaf.index()))
    assert fn.leaf_times == [{0, 1}, {2}]
    assert len(fn.inputs) == 3


def test_mutable_parameters_are_inputs():
    m = model()
    vals, fn = compiled_values(m, [m.p * m.x])
    assert "p" in fn.inputs
    m.p.value = 5.0
    x = np.array([p[0] for p in POINTS])
    (got,) = fn([{"x": x, "p": 5.0}[k] for k in fn.inputs])
    np.testing.assert_allclose(got, 5.0 * x)


def test_scalars_broadcast_to_the_points():
    m = model()
    fn = compile_expressions([m.p + 1.0, m.x * 0 + 2], lambda leaf: (leaf.name, None))
    out = fn([{"p": 2.0, "x": np.zeros(4)}[k] for k in fn.inputs])
    assert out[0].shape == (4,) and np.all(out[0] == 3.0) and np.all(out[1] == 2.0)


def test_external_functions_are_refused():
    m = model()
    m.f = pyo.ExternalFunction(library="nowhere.so", function="f")
    with pytest.raises(NotCompilable, match="ExternalFunction"):
        compile_expressions([m.f(m.x)], lambda leaf: (leaf.name, None))
