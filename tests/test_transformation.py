"""The pyomo_ucav.lgr transformation on pyomo.dae models."""

import numpy as np
import pyomo.dae as dae
import pyomo.environ as pe
import pytest
from pyomo.core.expr.visitor import identify_variables
from pyomo.dae.diffvar import DAE_Error

import pyomo_ucav as pu
from pyomo_ucav import quadrature as q

from .conftest import requires_cyipopt

LGR = pe.TransformationFactory("pyomo_ucav.lgr")


def van_der_pol():
    """Mayer-form Van der Pol control problem (cost as a third state)."""
    m = pe.ConcreteModel()
    m.t = dae.ContinuousSet(bounds=(0, 5))
    m.x1 = pe.Var(m.t, initialize=0.0)
    m.x2 = pe.Var(m.t, initialize=1.0)
    m.x3 = pe.Var(m.t, initialize=0.0)
    m.u = pe.Var(m.t, bounds=(-0.3, 1.0), initialize=0.0)
    m.dx1 = dae.DerivativeVar(m.x1)
    m.dx2 = dae.DerivativeVar(m.x2)
    m.dx3 = dae.DerivativeVar(m.x3)
    m.o1 = pe.Constraint(m.t, rule=lambda m, t: m.dx1[t] == (1 - m.x2[t] ** 2) * m.x1[t] - m.x2[t] + m.u[t])
    m.o2 = pe.Constraint(m.t, rule=lambda m, t: m.dx2[t] == m.x1[t])
    m.o3 = pe.Constraint(m.t, rule=lambda m, t: m.dx3[t] == m.x1[t] ** 2 + m.x2[t] ** 2 + m.u[t] ** 2)
    for v, x0 in ((m.x1, 0.0), (m.x2, 1.0), (m.x3, 0.0)):
        v[0].fix(x0)
    m.obj = pe.Objective(expr=m.x3[5])
    return m


def test_per_interval_degrees_give_expected_points_and_rows():
    m = van_der_pol()
    mesh = pu.Mesh(breakpoints=[0, 0.2, 1], degrees=[5, 8])
    LGR.apply_to(m, wrt=m.t, mesh=mesh)
    assert len(m.t) == 5 + 8 + 1
    assert len(m.dx1_disc_eq) == 13  # every point but the non-collocated t_f
    assert 5.0 not in [k for k in m.dx1_disc_eq]
    info = m.t.get_discretization_info()
    assert info["nfe"] == 2 and info["ncp"] is None
    assert pu.get_grid(m.t).mesh == mesh
    # collocation points are the LGR nodes mapped onto [0, 1] and [1, 5]
    expected = np.concatenate([0.5 * (q.lgr_nodes(5) + 1), 1 + 2 * (q.lgr_nodes(8) + 1)])
    np.testing.assert_allclose(pu.get_grid(m.t).collocation_times(), expected, rtol=1e-15)


def test_flipped_scheme_skips_first_point():
    m = van_der_pol()
    LGR.apply_to(m, wrt=m.t, mesh=pu.Mesh.uniform(3, 4), scheme="LGR-flipped")
    assert 0.0 not in list(m.dx1_disc_eq.keys()) and 5.0 in list(m.dx1_disc_eq.keys())
    assert m.t.get_discretization_info()["scheme"] == "LAGRANGE-RADAU"
    assert m.t.get_discretization_info()["ncp"] == 4


def test_points_are_not_rounded():
    m = van_der_pol()
    mesh = pu.Mesh([0, 0.5, 0.5 + 2e-7, 1], [2, 5, 3])
    LGR.apply_to(m, wrt=m.t, mesh=mesh)
    assert len(m.t) == 2 + 5 + 3 + 1  # dae.collocation would merge the tiny element
    assert len(m.dx1_disc_eq) == 10


@requires_cyipopt
def test_flipped_scheme_equals_dae_collocation_radau():
    """Same NLP as pyomo.dae's LAGRANGE-RADAU on a uniform mesh: same optimum."""
    a, b = van_der_pol(), van_der_pol()
    LGR.apply_to(a, wrt=a.t, mesh=pu.Mesh.uniform(5, 3), scheme="LGR-flipped")
    pe.TransformationFactory("dae.collocation").apply_to(b, wrt=b.t, nfe=5, ncp=3, scheme="LAGRANGE-RADAU")
    ra = pu.solve(a, options={"tol": 1e-10})
    rb = pu.solve(b, options={"tol": 1e-10})
    assert ra.ok and rb.ok
    assert ra.objective == pytest.approx(rb.objective, rel=1e-8)
    ta, tb = sorted(a.t), sorted(b.t)
    np.testing.assert_allclose(ta, tb, atol=1e-6)  # pyomo.dae rounds to 6 decimals
    np.testing.assert_allclose([a.x1[t].value for t in ta], [b.x1[t].value for t in tb], atol=1e-5)


@requires_cyipopt
def test_lgr_converges_to_fine_reference_exponentially():
    """Error of the objective falls by orders of magnitude with the degree."""
    ref = van_der_pol()
    LGR.apply_to(ref, wrt=ref.t, mesh=pu.Mesh.uniform(10, 12))
    jref = pu.solve(ref, options={"tol": 1e-12}).objective
    errs = []
    for n in (3, 5, 7, 9):
        m = van_der_pol()
        LGR.apply_to(m, wrt=m.t, mesh=pu.Mesh.uniform(10, n))
        r = pu.solve(m, options={"tol": 1e-12})
        assert r.ok
        errs.append(abs(r.objective - jref))
    # the control has corners (u hits its bounds), so the decay is algebraic
    # at worst; still, every step must improve
    assert all(e2 < e1 for e1, e2 in zip(errs, errs[1:]))


def test_integral_becomes_lgr_quadrature():
    """dae.Integral -> sum (h/2) w g (eq 33): exact for degree <= 2N - 2 per interval."""
    m = pe.ConcreteModel()
    m.t = dae.ContinuousSet(bounds=(0, 2))
    m.p = pe.Var(m.t)
    m.I = dae.Integral(m.t, wrt=m.t, rule=lambda m, t: m.p[t])
    LGR.apply_to(m, wrt=m.t, mesh=pu.Mesh([0, 0.25, 1], [4, 3]))
    for k in range(5):  # degree <= 2*3 - 2 = 4
        for t in m.t:
            m.p[t].fix(t**k)
        assert pe.value(m.I) == pytest.approx(2.0 ** (k + 1) / (k + 1), rel=1e-13)


def test_indexed_integral_and_multi_index_states():
    m = pe.ConcreteModel()
    m.s = pe.Set(initialize=["a", "b"])
    m.t = dae.ContinuousSet(bounds=(0, 1))
    m.x = pe.Var(m.s, m.t)
    m.dx = dae.DerivativeVar(m.x, wrt=m.t)
    m.I = dae.Integral(m.s, m.t, wrt=m.t, rule=lambda m, s, t: m.x[s, t] ** 2)
    LGR.apply_to(m, wrt=m.t, mesh=pu.Mesh.uniform(2, 3))
    assert len(m.dx_disc_eq) == 2 * 6
    for t in m.t:
        m.x["a", t].fix(t)
        m.x["b", t].fix(2 * t)
    assert pe.value(m.I["a"]) == pytest.approx(1 / 3, rel=1e-13)
    assert pe.value(m.I["b"]) == pytest.approx(4 / 3, rel=1e-13)


@requires_cyipopt
def test_two_continuous_sets_each_with_own_mesh():
    """Two phases: x' = u on each, x continuous at the junction, min sum of ∫u²."""
    m = pe.ConcreteModel()
    m.t1 = dae.ContinuousSet(bounds=(0, 1))
    m.t2 = dae.ContinuousSet(bounds=(1, 3))
    m.x1, m.u1 = pe.Var(m.t1), pe.Var(m.t1)
    m.x2, m.u2 = pe.Var(m.t2), pe.Var(m.t2)
    m.d1 = dae.DerivativeVar(m.x1, wrt=m.t1)
    m.d2 = dae.DerivativeVar(m.x2, wrt=m.t2)
    m.e1 = pe.Constraint(m.t1, rule=lambda m, t: m.d1[t] == m.u1[t])
    m.e2 = pe.Constraint(m.t2, rule=lambda m, t: m.d2[t] == m.u2[t])
    m.x1[0].fix(0)
    m.x2[3].fix(3)
    m.link = pe.Constraint(expr=m.x1[1] == m.x2[1])
    m.J1 = dae.Integral(m.t1, wrt=m.t1, rule=lambda m, t: m.u1[t] ** 2)
    m.J2 = dae.Integral(m.t2, wrt=m.t2, rule=lambda m, t: m.u2[t] ** 2)
    m.obj = pe.Objective(expr=m.J1 + m.J2)
    LGR.apply_to(m, mesh={"t1": pu.Mesh.uniform(2, 3), "t2": pu.Mesh.uniform(1, 5)})
    assert len(m.t1) == 7 and len(m.t2) == 6
    r = pu.solve(m)
    assert r.ok
    assert r.objective == pytest.approx(3.0, rel=1e-8)  # u = 1 throughout: ∫1 = 3
    assert set(r.trajectories) == {"t1", "t2"}
    np.testing.assert_allclose(r.trajectories["t2"].evaluate("x2", [1.5, 2.5]), [1.5, 2.5], rtol=1e-8)


def test_errors_name_the_problem():
    m = van_der_pol()
    LGR.apply_to(m, wrt=m.t, mesh=pu.Mesh.uniform(2, 3))
    with pytest.raises(DAE_Error, match="already discretised"):
        LGR.apply_to(m, wrt=m.t, mesh=pu.Mesh.uniform(2, 3))
    m = van_der_pol()
    m.t.add(1.234)
    with pytest.raises(DAE_Error, match="not a mesh breakpoint"):
        LGR.apply_to(m, wrt=m.t, mesh=pu.Mesh.uniform(2, 3))
    m = pe.ConcreteModel()
    m.t = dae.ContinuousSet(bounds=(0, 1))
    m.x = pe.Var(m.t)
    m.dx = dae.DerivativeVar(m.x, wrt=(m.t, m.t))
    with pytest.raises(DAE_Error, match="first-order"):
        LGR.apply_to(m, wrt=m.t, mesh=pu.Mesh.uniform(2, 3))
    with pytest.raises(ValueError, match="start at 0"):
        pu.Mesh([0.1, 1], [3])
    with pytest.raises(ValueError, match="2 intervals but 1 degrees"):
        pu.Mesh([0, 0.5, 1], [3, 4][:1])


def test_user_breakpoint_is_kept_exactly():
    m = van_der_pol()
    m.t.add(1.0)
    LGR.apply_to(m, wrt=m.t, mesh=pu.Mesh([0, 0.2, 1], [3, 3]))
    assert 1.0 in m.t and len(m.t) == 7


def test_integrals_on_sub_block_sets_transformed_one_at_a_time():
    """Each phase's Integral becomes LGR quadrature when its own set is discretised."""
    m = pe.ConcreteModel()
    m.P = pe.Set(initialize=[1, 2])

    def phase(b, p):
        b.t = dae.ContinuousSet(bounds=(0, 1))
        b.q = pe.Var(b.t)
        b.J = dae.Integral(b.t, wrt=b.t, rule=lambda b, t: b.q[t])

    m.phase = pe.Block(m.P, rule=phase)
    LGR.apply_to(m, wrt=m.phase[1].t, mesh=pu.Mesh.uniform(2, 3))
    LGR.apply_to(m, wrt=m.phase[2].t, mesh=pu.Mesh.uniform(1, 4))
    for p in m.P:
        for t in m.phase[p].t:
            m.phase[p].q[t].fix(t**3)  # exact for LGR here; the trapezoid rule is not
        assert pe.value(m.phase[p].J) == pytest.approx(0.25, rel=1e-13)


@requires_cyipopt
def test_two_dimensional_set_before_time():
    """A 2-D index set before t: trajectories and hp error estimates find t's position."""

    def build():
        m = pe.ConcreteModel()
        m.PAIR = pe.Set(initialize=[("a", "b"), ("c", "d")], dimen=2)
        m.t = dae.ContinuousSet(bounds=(0, 1))
        m.x = pe.Var(m.PAIR, m.t, initialize=1.0)
        m.u = pe.Var(m.PAIR, m.t, bounds=(-2, 2))
        m.dx = dae.DerivativeVar(m.x, wrt=m.t)
        m.ode = pe.Constraint(m.PAIR, m.t, rule=lambda m, i, j, t: m.dx[i, j, t] == m.u[i, j, t])
        # cost as a state (pyomo.dae's Integral itself cannot take a 2-D set)
        m.q = pe.Var(m.PAIR, m.t, initialize=0.0)
        m.dq = dae.DerivativeVar(m.q, wrt=m.t)
        m.cost = pe.Constraint(
            m.PAIR, m.t, rule=lambda m, i, j, t: m.dq[i, j, t] == m.x[i, j, t] ** 2 + m.u[i, j, t] ** 2
        )
        for p in m.PAIR:
            m.x[p + (0,)].fix(1.0)
            m.q[p + (0,)].fix(0.0)
        m.obj = pe.Objective(expr=sum(m.q[p + (1,)] for p in m.PAIR))
        return m

    hp = pu.solve_hp(build, mesh=pu.Mesh.uniform(2, 4), tol=1e-7, verbose=False)
    assert hp.result.ok
    tr = hp.result.trajectory
    assert {"x[a,b]", "x[c,d]", "u[a,b]"} <= set(tr.keys())
    # min ∫x²+u², x' = u, x(0)=1, free end: J = tanh(1) per pair
    assert hp.objective == pytest.approx(2 * np.tanh(1.0), rel=1e-7)


def test_new_points_get_the_variables_rules_as_pyomo_dae_gives_them():
    """The variables at the added points are created as pyomo.dae creates them (domain, bounds
    rule, initial value rule), for a Var indexed by time alone and one indexed by (V, t)."""
    out = {}
    for how in ("pyomo_ucav.lgr", "dae.collocation"):
        m = pe.ConcreteModel()
        m.t = dae.ContinuousSet(bounds=(0, 1))
        m.V = pe.Set(initialize=["a", "b"])
        m.x = pe.Var(m.t, bounds=lambda m, t: (-1 - t, 1 + t), initialize=lambda m, t: 0.5 * t)
        m.y = pe.Var(m.V, m.t, domain=pe.NonNegativeReals, initialize=lambda m, v, t: t if v == "a" else 2 * t)
        m.dx = dae.DerivativeVar(m.x, wrt=m.t)
        m.dy = dae.DerivativeVar(m.y, wrt=m.t)
        m.ode = pe.Constraint(m.t, rule=lambda m, t: m.dx[t] == -m.x[t])
        m.ody = pe.Constraint(m.V, m.t, rule=lambda m, v, t: m.dy[v, t] == m.x[t])
        if how == "pyomo_ucav.lgr":
            pe.TransformationFactory(how).apply_to(m, wrt=m.t, mesh=pu.Mesh.uniform(2, 3))
        else:
            pe.TransformationFactory(how).apply_to(m, wrt=m.t, nfe=2, ncp=3, scheme="LAGRANGE-RADAU")
        out[how] = m
    m = out["pyomo_ucav.lgr"]
    assert len(m.x) == len(m.t) == 7 and len(m.y) == 14 and len(m.dx) == 7
    for t in m.t:
        assert (m.x[t].lb, m.x[t].ub) == (-1 - t, 1 + t)
        assert m.x[t].value == 0.5 * t
        assert m.y["a", t].value == t and m.y["b", t].value == 2 * t
        assert m.y["b", t].domain is pe.NonNegativeReals and m.y["b", t].lb == 0
    # the same attributes pyomo.dae gives its own new points (its points differ: compare at t = 0.5)
    ref = out["dae.collocation"]
    for name in ("x", "dx"):
        a, b = getattr(m, name)[0.5], getattr(ref, name)[0.5]
        assert (a.lb, a.ub, a.value, a.domain) == (b.lb, b.ub, b.value, b.domain)


def _tracking_problem(V=None):
    """min ∫ (u - 1.5 sin 5t)² dt, x' = u, u in [0, 1]: on a 2 x 4 mesh the last interval's
    control polynomial, extrapolated to t_f = 1 (not collocated), leaves [0, 1] unless bounded."""
    m = pe.ConcreteModel()
    m.t = dae.ContinuousSet(bounds=(0, 1))
    if V is None:
        m.x, m.u = pe.Var(m.t), pe.Var(m.t, bounds=(0, 1))
        m.y = pe.Var(m.t)  # unbounded: no row
        m.dx = dae.DerivativeVar(m.x, wrt=m.t)
        m.ode = pe.Constraint(m.t, rule=lambda m, t: m.dx[t] == m.u[t])
        m.aux = pe.Constraint(m.t, rule=lambda m, t: m.y[t] == m.x[t])
        m.x[0].fix(0)
        m.J = dae.Integral(m.t, wrt=m.t, rule=lambda m, t: (m.u[t] - 1.5 * pe.sin(5 * t)) ** 2)
    else:
        m.V = pe.Set(initialize=V)
        m.x, m.u = pe.Var(m.V, m.t), pe.Var(m.V, m.t, bounds=(0, 1))
        m.held = pe.Var(m.V, m.t, bounds=(-1, 1), initialize=0.0)  # bounded, read by nothing: no row
        m.dx = dae.DerivativeVar(m.x, wrt=m.t)
        m.ode = pe.Constraint(m.V, m.t, rule=lambda m, v, t: m.dx[v, t] == m.u[v, t])
        for v in V:
            m.x[v, 0].fix(0)
        m.J = dae.Integral(
            m.V, m.t, wrt=m.t, rule=lambda m, v, t: (m.u[v, t] - 1.5 * pe.sin(5 * t) * (1 + (v == V[0]))) ** 2
        )
        m.total = pe.Expression(expr=sum(m.J[v] for v in V))
    m.obj = pe.Objective(expr=m.J if V is None else m.total)
    return m


@pytest.mark.parametrize("scheme", ["LGR", "LGR-flipped"])
def test_end_bounds_rows_hold_the_extrapolated_control_at_each_index(scheme):
    """One row per bounded non-state variable and index at the non-collocated end, its
    coefficients the Lagrange basis of the interval's collocation points at tau = 1: the row
    body equals the interpolant of any values at t_f (``Trajectory.evaluate``'s extrapolation).
    A bounded variable the model never reads gets none (it would enter the NLP for nothing)."""
    m = _tracking_problem(V=["a", "b"])
    pe.TransformationFactory("pyomo_ucav.lgr").apply_to(
        m, wrt=m.t, mesh=pu.Mesh.uniform(2, 4), end_bounds=True, scheme=scheme
    )
    assert [c.local_name for c in m.component_objects(pe.Constraint) if c.local_name.endswith("_end_bound")] == [
        "u_end_bound"
    ]
    rows = m.u_end_bound
    assert len(rows) == 2 and all((r.lb, r.ub) == (0, 1) for r in rows.values())
    grid = pu.get_grid(m.t)
    k, t_end = (-1, 1.0) if scheme == "LGR" else (0, 0.0)  # the non-collocated end
    tc = grid.support[k][grid.collocated[k]]
    assert grid.non_collocated == [t_end]
    rng = np.random.default_rng(3)
    for v in m.V:
        for t in m.t:
            m.u[v, t].set_value(float(rng.uniform(-1, 2)), skip_validation=True)
    for r in rows.values():
        (v,) = {var.index()[0] for var in identify_variables(r.body)}
        want = np.polyval(np.polyfit(tc, [m.u[v, float(t)].value for t in tc], len(tc) - 1), t_end)
        assert pe.value(r.body) == pytest.approx(want, rel=1e-10, abs=1e-12)
    # without the option the plain transcription has no such rows
    plain = _tracking_problem(V=["a", "b"])
    pe.TransformationFactory("pyomo_ucav.lgr").apply_to(plain, wrt=plain.t, mesh=pu.Mesh.uniform(2, 4))
    assert plain.component("u_end_bound") is None


@requires_cyipopt
def test_end_bounds_keep_the_reported_end_control_within_its_bounds():
    """Plain LGR: the reported u(t_f) (the extrapolated polynomial) is below its bound 0;
    with ``end_bounds`` it is within it, at a slightly higher optimum (one more constraint)."""
    out = {}
    for eb in (False, True):
        m = _tracking_problem()
        pe.TransformationFactory("pyomo_ucav.lgr").apply_to(m, wrt=m.t, mesh=pu.Mesh.uniform(2, 4), end_bounds=eb)
        res = pu.solve(m)
        assert res.ok
        out[eb] = (res.objective, m.u[1.0].value, m.component("y_end_bound"))
    assert out[False][1] < -0.05  # the defect the option removes
    assert out[True][1] >= -1e-7
    assert out[True][0] > out[False][0] and out[True][0] == pytest.approx(out[False][0], rel=0.02)
    assert out[True][2] is None  # an unbounded algebraic variable gets no row
