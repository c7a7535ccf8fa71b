"""pyomo_ucav.autodiff: compiled values, exact gradients and Hessians, code shared by structure.

Checked against Pyomo's own values, central differences of them (the gradient) and
central differences of the checked gradient (the Hessian), on expressions using every
unary function the compiler knows, a named sub-expression and a mutable parameter.
"""

import numpy as np
import pyomo.environ as pe
import pytest
from hypothesis import given, settings, strategies as st

from pyomo_ucav.autodiff import compile_derivatives


def _expressions(m):
    m.e = pe.Expression(expr=pe.sin(m.x * m.y) + m.x**3)  # a shared, named sub-expression
    return [
        m.e * m.y / (1 + m.x**2),
        pe.exp(m.p * m.x) - pe.log(m.y) * pe.sqrt(m.x),
        m.x**m.y + 2.0**m.x,
        pe.atan(m.x - m.y) ** 2 + pe.tanh(m.x * m.y) - pe.cos(m.y) / m.x,
        pe.asin(m.x / 3) * pe.acos(m.y / 3) + pe.asinh(m.x) + pe.log10(m.x + m.y),
        m.e**2 - m.p * m.x * m.y,
    ]


@given(x=st.floats(0.2, 2.0), y=st.floats(0.2, 2.0))
@settings(max_examples=25, deadline=None)
def test_autodiff_gradient_and_hessian_are_exact(x, y):
    """Values against Pyomo; the gradient against central differences of Pyomo's values;
    the Hessian against central differences of the (so checked) gradient."""
    m = pe.ConcreteModel()
    m.x = pe.Var(initialize=x)
    m.y = pe.Var(initialize=y)
    m.p = pe.Param(mutable=True, initialize=0.7)
    exprs = _expressions(m)
    c = compile_derivatives(exprs, lambda leaf: (leaf.name, None))
    assert c.inputs.count("p") == 1 and not c.differentiable[c.inputs.index("p")]
    order = ["x", "y"]

    def run(at):
        vals = {"x": at[0], "y": at[1], "p": 0.7}
        out = c([vals[k] for k in c.inputs])
        grads, hess = np.zeros((len(exprs), 2)), np.zeros((len(exprs), 2, 2))
        for e in range(len(exprs)):
            for i, o in c.gradients[e]:
                grads[e, order.index(c.inputs[i])] = out[o]
            for i, j, o in c.hessians[e]:
                a, b = order.index(c.inputs[i]), order.index(c.inputs[j])
                hess[e, a, b] = hess[e, b, a] = out[o]
        return np.array([out[v] for v in c.values]), grads, hess

    def pyomo_values(at):
        m.x.set_value(at[0]), m.y.set_value(at[1])
        out = np.array([pe.value(e) for e in exprs])
        m.x.set_value(x), m.y.set_value(y)
        return out

    vals, grads, hess = run((x, y))
    np.testing.assert_allclose(vals, pyomo_values((x, y)), rtol=1e-12, atol=1e-14)
    h = 1e-6
    steps = [np.array([h, 0.0]), np.array([0.0, h])]
    fd = np.column_stack([(pyomo_values((x, y) + d) - pyomo_values((x, y) - d)) / (2 * h) for d in steps])
    np.testing.assert_allclose(grads, fd, rtol=1e-6, atol=1e-7)
    fd2 = np.stack([(run((x, y) + d)[1] - run((x, y) - d)[1]) / (2 * h) for d in steps], axis=2)
    np.testing.assert_allclose(hess, fd2, rtol=1e-6, atol=1e-6)


def test_autodiff_pattern_is_structural():
    m = pe.ConcreteModel()
    m.x = pe.Var(initialize=0.0)
    m.y = pe.Var(initialize=0.0)
    m.z = pe.Var(initialize=1.0)
    # zero values do not remove entries; linear terms leave no Hessian entry
    c = compile_derivatives([m.x * m.y + 3 * m.z, m.z**2], lambda v: (v.name, None))
    names = lambda e: sorted((c.inputs[i], c.inputs[j]) for i, j, _ in c.hessians[e])
    assert names(0) == [("y", "x")] or names(0) == [("x", "y")]
    assert sorted(c.inputs[i] for i, _ in c.gradients[0]) == ["x", "y", "z"]
    assert names(1) == [("z", "z")]


def test_autodiff_reuses_the_code_of_a_structure_seen_before():
    """Same expressions over other variables (another mesh's nodes): the same code, the new
    inputs; another constant is another structure."""
    m = pe.ConcreteModel()
    m.x = pe.Var([0, 1], initialize=0.5)
    m.y = pe.Var([0, 1], initialize=1.5)
    key = lambda v: (v.name, None)  # noqa: E731
    rows = lambda k, c: [pe.sin(m.x[k]) * m.y[k] ** 2, m.x[k] / (c + m.y[k])]  # noqa: E731
    first = compile_derivatives(rows(0, 1.0), key)
    again = compile_derivatives(rows(1, 1.0), key)
    other = compile_derivatives(rows(1, 2.0), key)
    assert again._fn is first._fn and other._fn is not first._fn
    assert sorted(again.inputs) == ["x[1]", "y[1]"]
    vals = {"x[1]": 0.3, "y[1]": 0.8}
    out = again([vals[k] for k in again.inputs])
    assert out[again.values[0]] == pytest.approx(np.sin(0.3) * 0.8**2, rel=1e-14)
    grad_y = dict((again.inputs[i], out[o]) for i, o in again.gradients[0])["y[1]"]
    assert grad_y == pytest.approx(2 * np.sin(0.3) * 0.8, rel=1e-14)
