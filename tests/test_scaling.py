"""pyomo_ucav.scaling: characteristic values and the ``scaling_factor`` suffix IPOPT reads.

What the module documents, on small hand-checkable models: a variable's characteristic
value is the one given by name (full or local), else its larger finite non-zero bound
magnitude, else its initial value's magnitude, else 1, clipped to [1e-8, 1e8]; a
derivative takes its state's value over the set's span; a row is divided by its largest
scaled Jacobian entry, the objective by its largest scaled gradient entry. And the
scaled NLP has the same optimum as the unscaled one.
"""

import numpy as np
import pyomo.dae as dae
import pyomo.environ as pe
import pytest

import pyomo_ucav as pu
from pyomo_ucav.scaling import apply_scaling, characteristic_values

from .conftest import requires_cyipopt
from .hp_problems import benchmark, discretised, solved

HS = benchmark("hypersensitive")


def algebraic():
    """Variables with every kind of characteristic value; rows whose Jacobian is known."""
    m = pe.ConcreteModel()
    m.x = pe.Var(bounds=(-50, 20), initialize=2.0)  # bounds: 50
    m.y = pe.Var(initialize=-300.0)  # no bounds: |value| 300
    m.z = pe.Var()  # nothing: 1
    m.w = pe.Var(bounds=(0, 4), initialize=1.0)  # the zero bound does not count: 4
    m.f = pe.Var(initialize=3.0)
    m.f.fix()
    m.b = pe.Block()
    m.b.q = pe.Var(initialize=-0.5)
    m.c1 = pe.Constraint(expr=2 * m.x + 0.01 * m.y == 1)  # |J| c: 2 * 50, 0.01 * 300
    m.c2 = pe.Constraint(expr=m.x * m.y + m.z <= 5)  # |y| 50 = 15000, |x| 300 = 600, 1
    m.c3 = pe.Constraint(expr=m.w + m.b.q + 1e3 * m.f == 2)  # 4, 0.5; the fixed f does not count
    m.obj = pe.Objective(expr=m.x**2 + 1e-3 * m.y)  # |2x| 50 = 200, 1e-3 * 300
    return m


def by_name(chars):
    return {v.name: c for v, c in chars.items()}


def test_characteristic_values_bounds_then_value_then_one():
    """'auto' (and None): the larger finite non-zero bound magnitude, else |initial value|, else 1."""
    m = algebraic()
    expect = {"x": 50.0, "y": 300.0, "z": 1.0, "w": 4.0, "f": 3.0, "b.q": 0.5}
    assert by_name(characteristic_values(m, "auto")) == expect
    assert by_name(characteristic_values(m, None)) == expect


def test_characteristic_values_given_by_full_or_local_name_and_clipped():
    """A value given by name wins over the bounds (its magnitude; a Block's Var by its local
    or its full name), and every value is clipped to [1e-8, 1e8]."""
    m = algebraic()
    chars = by_name(characteristic_values(m, {"x": -7.0, "q": 2.0, "y": 1e-12, "z": 1e12}))
    assert chars == {"x": 7.0, "y": 1e-8, "z": 1e8, "w": 4.0, "f": 3.0, "b.q": 2.0}
    assert by_name(characteristic_values(m, {"b.q": 5.0}))["b.q"] == 5.0
    m.w.setub(1e10)
    assert by_name(characteristic_values(m, "auto"))["w"] == 1e8


def dae_model(span=100.0):
    m = pe.ConcreteModel()
    m.t = dae.ContinuousSet(bounds=(0, span))
    m.x = pe.Var(m.t, initialize=1e3)
    m.u = pe.Var(m.t)
    m.dx = dae.DerivativeVar(m.x, wrt=m.t)
    m.ode = pe.Constraint(m.t, rule=lambda m, t: m.dx[t] == m.u[t])
    m.x[0].fix(1000.0)
    pe.TransformationFactory("pyomo_ucav.lgr").apply_to(m, wrt=m.t, mesh=pu.Mesh.uniform(2, 3))
    return m


def test_derivative_takes_its_states_value_over_the_span():
    """x given as 1000 on a set of span 100: dx/dt's characteristic value is 10, unless dx is
    given by name itself."""
    m = dae_model(span=100.0)
    dx = lambda chars: {c for v, c in chars.items() if v.parent_component() is m.dx}  # noqa: E731
    assert dx(characteristic_values(m, {"x": 1000.0})) == {10.0}
    assert dx(characteristic_values(m, {"x": 1000.0, "dx": 3.0})) == {3.0}


def test_auto_derivative_is_a_variable_like_any_other():
    """With ``'auto'`` (the state not given) dx/dt takes its own initial value, not the state's
    over the span (scaling.py's doc): here the state's 1000 and dx/dt's given start 250."""
    m = dae_model(span=100.0)
    for vd in m.dx.values():
        vd.set_value(250.0)
    chars = characteristic_values(m, "auto")
    assert {c for v, c in chars.items() if v.parent_component() is m.x} == {1000.0}
    assert {c for v, c in chars.items() if v.parent_component() is m.dx} == {250.0}
    for vd in m.dx.values():
        vd.set_value(None)
    assert {c for v, c in characteristic_values(m, "auto").items() if v.parent_component() is m.dx} == {1.0}


@requires_cyipopt
def test_apply_scaling_writes_variable_row_and_objective_factors():
    """Variables 1 / c_v (none for a fixed one); each row 1 / max_j |dc/dx_j| c_j at the
    initial point; the objective 1 / max_j |df/dx_j| c_j."""
    m = algebraic()
    m.z.set_value(1.0)  # the initial point must be complete for the Jacobian
    sf = apply_scaling(m, "auto")
    assert sf is m.scaling_factor
    got = {k.name: v for k, v in sf.items()}
    assert m.f not in sf
    expect = {"x": 1 / 50, "y": 1 / 300, "z": 1.0, "w": 1 / 4, "b.q": 2.0}
    expect.update({"c1": 1 / 100, "c2": 1 / 15000, "c3": 1 / 4, "obj": 1 / 200})
    assert got.keys() == expect.keys()
    for name, value in expect.items():
        assert got[name] == pytest.approx(value, rel=1e-12), name


@requires_cyipopt
def test_apply_scaling_never_scales_the_objective_up_and_clips_rows():
    """A flat objective (largest scaled gradient 0.003) keeps the factor 1 -- the module's
    comment: IPOPT's tolerances are relative to it (its docstring only says 'divided by
    its largest scaled gradient entry (at least 1e-8)'). A row factor is clipped at 1e-8."""
    m = algebraic()
    m.z.set_value(1.0)
    m.obj.set_value(1e-5 * m.y)  # scaled gradient 1e-5 * 300
    m.huge = pe.Constraint(expr=1e12 * m.x >= -1.0)  # 1e12 * 50: 1 / 5e13 < 1e-8
    sf = apply_scaling(m, "auto")
    assert sf[m.obj] == 1.0
    assert sf[m.huge] == 1e-8


@requires_cyipopt
def test_apply_scaling_again_replaces_the_factors():
    """A second call clears the suffix: a Var fixed since has no factor left, a new value replaces."""
    m = algebraic()
    m.z.set_value(1.0)
    apply_scaling(m, {"x": 10.0})
    assert m.scaling_factor[m.x] == pytest.approx(0.1)
    m.y.fix()
    sf = apply_scaling(m, "auto")
    assert sf[m.x] == pytest.approx(1 / 50) and m.y not in sf
    assert sf[m.c1] == pytest.approx(1 / 100)  # only x left in c1: |2| * 50


@requires_cyipopt
def test_user_scaling_keeps_the_optimum():
    """Badly scaled copy: x in mm. Scaling by characteristic values recovers it."""
    m = pe.ConcreteModel()
    m.t = dae.ContinuousSet(bounds=(0, 100.0))
    m.x = pe.Var(m.t, initialize=1e3)
    m.u = pe.Var(m.t)
    m.dx = dae.DerivativeVar(m.x, wrt=m.t)
    m.ode = pe.Constraint(m.t, rule=lambda m, t: m.dx[t] == m.u[t])
    m.x[0].fix(1000.0)
    m.L = dae.Integral(m.t, wrt=m.t, rule=lambda m, t: 0.5e-6 * (m.x[t] ** 2 + 1e4 * m.u[t] ** 2))
    m.obj = pe.Objective(expr=m.L)
    pe.TransformationFactory("pyomo_ucav.lgr").apply_to(m, wrt=m.t, mesh=pu.Mesh.uniform(4, 8))
    res = pu.solve(m, scaling={"x": 1000.0, "u": 10.0, "dx": 10.0})
    assert res.ok
    # infinite-horizon-like LQ: x = 1000 exp(-t/100) approx; J -> ½ x0² 1e-6 * 100
    assert res.objective == pytest.approx(0.5e-6 * 1e6 * 100 * np.tanh(1.0), rel=1e-6)


@requires_cyipopt
@pytest.mark.parametrize("scaling", ["auto", {"x": 1.5, "u": 1.0}, {"x": 1.5, "u": 1.0, "dxdt": 1e4}])
def test_scaled_nlp_has_the_unscaled_optimum(scaling):
    """The hyper-sensitive problem (x' = tf (-x³ + u), tf = 1e4: nonlinear, and badly scaled
    in its derivatives): every scaling reaches the unscaled solve's optimum and trajectories."""
    mesh = pu.Mesh.uniform(16, 4)
    _, plain = solved(HS.build, mesh, HS.initialize, tol=1e-10)
    m = discretised(HS.build, mesh)
    HS.initialize(m)
    res = pu.solve(m, scaling=scaling, options={"tol": 1e-10})
    assert res.ok and m.scaling_factor[m.obj] > 0
    assert res.objective == pytest.approx(plain.objective, rel=1e-10)
    for key in ("x", "u"):
        np.testing.assert_allclose(res.trajectory[key], plain.trajectory[key], rtol=1e-8, atol=1e-10, err_msg=key)
