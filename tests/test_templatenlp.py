"""TemplateNLP: the NLP from compiled templates is PyNumero's NLP, without an NL file.

Checked against ``PyomoNLP`` (ASL) on the same model at a perturbed point with
random multipliers: the same variables and rows, the same constraint values,
objective, gradient, Jacobian and Lagrangian Hessian (to rounding; the derivatives
themselves are checked in ``test_autodiff.py``). Solving through either
backend gives the same optimum; a model the templates cannot serve falls back
to ASL (``backend='auto'``) or is refused (``'template'``); new data are read
by ``refresh``.
"""

import numpy as np
import pyomo.dae as dae
import pyomo.environ as pe
import pytest

import pyomo_ucav as pu
from pyomo_ucav.templatenlp import NotCompilable, TemplateNLP

from .conftest import requires_cyipopt
from .hp_problems import bryson_denham_indexed
from .test_elimination import free_time


# -- the NLP against PyomoNLP -----------------------------------------------------------------
def _compare(m, seed=0, tn=None):
    from pyomo.contrib.pynumero.interfaces.pyomo_nlp import PyomoNLP

    tn, pn = tn or TemplateNLP(m), PyomoNLP(m)
    assert (tn.n_primals(), tn.n_constraints()) == (pn.n_primals(), pn.n_constraints())
    pv = np.array(tn.get_primal_indices(pn.get_pyomo_variables()))
    pc = np.array(tn.get_constraint_indices(pn.get_pyomo_constraints()))
    assert sorted(pv) == list(range(tn.n_primals()))
    assert sorted(pc) == list(range(tn.n_constraints()))
    rng = np.random.default_rng(seed)
    x = pn.init_primals() * (1 + 0.01 * rng.standard_normal(pn.n_primals())) + 0.01 * rng.standard_normal(
        pn.n_primals()
    )
    y = rng.standard_normal(pn.n_constraints())
    xt, yt = np.empty_like(x), np.empty_like(y)
    xt[pv], yt[pc] = x, y
    pn.set_primals(x), pn.set_duals(y), pn.set_obj_factor(0.7)
    tn.set_primals(xt), tn.set_duals(yt), tn.set_obj_factor(0.7)
    assert tn.evaluate_objective() == pytest.approx(pn.evaluate_objective(), rel=1e-12)
    # ASL moves a row's constants into its bounds: compare body - bound
    lo_p, lo_t = pn.constraints_lb(), tn.constraints_lb()[pc]
    up_p, up_t = pn.constraints_ub(), tn.constraints_ub()[pc]
    with np.errstate(invalid="ignore"):
        shift = np.where(np.isfinite(lo_p), lo_p - lo_t, np.where(np.isfinite(up_p), up_p - up_t, 0))
    np.testing.assert_allclose(tn.evaluate_constraints()[pc] + shift, pn.evaluate_constraints(), rtol=1e-11, atol=1e-11)
    np.testing.assert_array_equal(tn.primals_lb()[pv], pn.primals_lb())
    np.testing.assert_array_equal(tn.primals_ub()[pv], pn.primals_ub())
    np.testing.assert_allclose(tn.evaluate_grad_objective()[pv], pn.evaluate_grad_objective(), rtol=1e-11, atol=1e-12)
    J = tn.evaluate_jacobian().toarray()[np.ix_(pc, pv)]
    Jp = pn.evaluate_jacobian().toarray()
    np.testing.assert_allclose(J, Jp, rtol=1e-11, atol=1e-11 * np.abs(Jp).max())
    H = tn.evaluate_hessian_lag().toarray()[np.ix_(pv, pv)]
    Hp = pn.evaluate_hessian_lag().toarray()
    np.testing.assert_allclose(H, H.T, rtol=0, atol=0)
    np.testing.assert_allclose(H, Hp, rtol=1e-10, atol=1e-10 * np.abs(Hp).max())
    return tn, pn


@requires_cyipopt
def test_same_nlp_as_asl_free_time_with_integral_and_nonlinear_derivative():
    _compare(free_time())


@requires_cyipopt
def test_same_nlp_as_asl_bryson_denham_indexed():
    m = bryson_denham_indexed()
    pe.TransformationFactory("pyomo_ucav.lgr").apply_to(m, wrt=m.t, mesh=pu.Mesh([0, 0.3, 1], [3, 5]))
    _compare(m, seed=1)


@requires_cyipopt
def test_same_nlp_as_asl_ucav_case1_two_phases_two_aircraft():
    from models.ucav.guess import initialize
    from models.ucav.model import build_model
    from models.ucav.scenario import load_scenario
    from models.ucav.transcribe import discretize

    s = load_scenario("models/scenarios/offline_case1.toml")
    m = build_model(s)
    discretize(m, s, 3, 4)
    initialize(m, s)
    tn, _ = _compare(m, seed=2)
    assert len(tn.templates.sets) == 2
    # the two aircraft's rows are one function evaluated on both aircraft's nodes (per phase:
    # the fused block, then the separation row and the integrands)
    n_nodes = [len(s) for s in (m.phase[1].t, m.phase[2].t)]
    assert [p["P"] for p in tn._sets] == [2 * n_nodes[0], n_nodes[0], 2 * n_nodes[1], n_nodes[1]]
    # and the two phases' parts are the same functions: one call each on both phases' nodes
    assert sorted(tn._groups) == [[0, 2], [1, 3]]


@requires_cyipopt
@pytest.mark.parametrize("name", ["bryson_denham", "goddard", "min_time_climb"])
def test_both_backends_reach_the_same_optimum(name):
    import importlib

    mod = importlib.import_module("models.benchmarks." + name)
    out, models = {}, {}
    for backend in ("template", "asl"):
        m = mod.build()
        pe.TransformationFactory("pyomo_ucav.lgr").apply_to(m, wrt=m.t, mesh=pu.Mesh.uniform(6, 5))
        mod.initialize(m)
        res = pu.solve(m, options={"tol": 1e-10}, backend=backend)
        assert res.ok, res
        out[backend], models[backend] = res, m
    assert out["template"].objective == pytest.approx(out["asl"].objective, rel=1e-9)
    # the same variables; the rows that bound one free variable (Bryson-Denham's x <= l at
    # the 30 points where x is free) are that variable's bounds in the template NLP
    bound_rows = [
        cd for cd in models["asl"].component_data_objects(pe.Constraint, active=True) if _bounds_a_variable(cd)
    ]
    assert len(bound_rows) == (30 if name == "bryson_denham" else 0)
    assert out["template"].n_variables == out["asl"].n_variables
    assert out["template"].n_constraints == out["asl"].n_constraints - len(bound_rows)
    assert out["template"].objective == pytest.approx(mod.REFERENCE["objective"], rel=2e-3)
    # and their multipliers are the rows': the bound multipliers where the row sets the bound
    tm, am = models["template"], models["asl"]
    for cd in bound_rows:
        twin = tm.find_component(cd.name)
        assert tm.dual[twin] == pytest.approx(am.dual[cd], rel=1e-5, abs=1e-7), cd.name
        var = twin.body  # its bound multiplier is the row's, reported on the row only
        assert tm.ipopt_zU_out[var] == pytest.approx(am.ipopt_zU_out[cd.body], abs=1e-7)
    if name == "bryson_denham":  # the arc x = l is active: multipliers that could be wrong
        assert max(abs(am.dual[cd]) for cd in bound_rows) > 0.1


def _bounds_a_variable(cd):
    body = cd.body
    return not cd.equality and body.is_variable_type() and not body.fixed


def _track_one(rhs, u_bounds, rows=None):
    """x' = rhs(m, t), x(0) = 0, min int (x - 1)^2 + 0.1 u^2 on [0, 2], on a 4 x 4 LGR mesh;
    ``rows(m)`` adds rows before the transformation."""
    m = pe.ConcreteModel()
    m.t = dae.ContinuousSet(bounds=(0, 2))
    m.x = pe.Var(m.t, initialize=0.0)
    m.u = pe.Var(m.t, bounds=u_bounds, initialize=0.0)
    m.dx = dae.DerivativeVar(m.x, wrt=m.t)
    m.ode = pe.Constraint(m.t, rule=lambda m, t: m.dx[t] == rhs(m, t))
    if rows is not None:
        rows(m)
    m.x[0].fix(0.0)
    m.L = dae.Integral(m.t, wrt=m.t, rule=lambda m, t: (m.x[t] - 1) ** 2 + 0.1 * m.u[t] ** 2)
    m.obj = pe.Objective(expr=m.L)
    pe.TransformationFactory("pyomo_ucav.lgr").apply_to(m, wrt=m.t, mesh=pu.Mesh.uniform(4, 4))
    return m


def _bound_rows_model():
    """x' = u with bounds written as rows: x <= 0.3 (an arc), -2 <= u <= 0.2 against u's own
    bounds (-1, 10) (the row's upper side binds at the start, u's own lower bound is the
    tighter one), and w <= 3 on a variable no other row uses."""

    def rows(m):
        m.w = pe.Var(initialize=0.0)
        m.x_cap = pe.Constraint(m.t, rule=lambda m, t: m.x[t] <= 0.3)
        m.u_band = pe.Constraint(m.t, rule=lambda m, t: pe.inequality(-2.0, m.u[t], 0.2))
        m.w_cap = pe.Constraint(expr=m.w <= 3.0)

    return _track_one(lambda m, t: m.u[t], (-1, 10), rows)


@requires_cyipopt
def test_bound_rows_are_bounds_with_the_rows_multipliers():
    """Rows that bound one variable go to IPOPT as its bounds; the optimum, the rows'
    multipliers and the variables' bound multipliers are ASL's (which has them as rows)."""
    tn = TemplateNLP(_bound_rows_model())
    rows = {cd.parent_component().name for cd in tn._bound_rows}
    assert rows == {"x_cap", "u_band", "w_cap"}
    col_w = tn.get_primal_indices([tn.model.w])[0]
    assert tn.primals_ub()[col_w] == 3.0 and tn.primals_lb()[col_w] == -np.inf
    col_u = tn.get_primal_indices([tn.model.u[0.0]])[0]
    assert (tn.primals_lb()[col_u], tn.primals_ub()[col_u]) == (-1.0, 0.2)  # the tighter of each
    models, res = {}, {}
    for backend in ("template", "asl"):
        m = _bound_rows_model()
        res[backend] = pu.solve(m, options={"tol": 1e-10}, backend=backend)
        assert res[backend].ok, res[backend]
        models[backend] = m
    t, a = models["template"], models["asl"]
    assert res["template"].objective == pytest.approx(res["asl"].objective, rel=1e-8)
    assert res["template"].n_variables == res["asl"].n_variables
    n_bound = sum(1 for cd in a.component_data_objects(pe.Constraint, active=True) if _bounds_a_variable(cd))
    assert n_bound == 16 + 17 + 1  # x free at 16 points, u at 17 (its end value too), w
    assert res["template"].n_constraints == res["asl"].n_constraints - n_bound
    binding = 0
    for cd in a.component_data_objects(pe.Constraint, active=True):
        twin = t.find_component(cd.name)
        assert t.dual[twin] == pytest.approx(a.dual[cd], rel=1e-4, abs=1e-5), cd.name  # 1e-5: mu_final
        binding += abs(a.dual[cd]) > 1e-3 and cd.parent_component().name in ("x_cap", "u_band")
    assert binding >= 4  # both kinds of row are active somewhere: multipliers that could be wrong
    for v in a.component_data_objects(pe.Var):
        if v.fixed:
            continue
        twin = t.find_component(v.name)
        for suffix in ("ipopt_zL_out", "ipopt_zU_out"):
            assert abs(getattr(t, suffix).get(twin, 0.0)) == pytest.approx(
                abs(getattr(a, suffix).get(v, 0.0)), abs=1e-6
            ), (v.name, suffix)
    assert t.w.value <= 3.0 + 1e-8


def _explicit_time():
    """x' = u - sin(t): the time itself in a row, which a template cannot hold."""
    return _track_one(lambda m, t: m.u[t] - pe.sin(t), (-3, 3))


@requires_cyipopt
def test_explicit_time_is_refused_by_templates_and_auto_falls_back():
    with pytest.raises(NotCompilable):
        TemplateNLP(_explicit_time())
    refused = pu.solve(_explicit_time(), backend="template")
    assert refused.status == "error" and "time" in refused.message and "NotCompilable" in refused.message
    res = pu.solve(_explicit_time(), backend="auto", options={"tol": 1e-10})
    ref = pu.solve(_explicit_time(), backend="asl", options={"tol": 1e-10})
    assert res.ok and res.objective == pytest.approx(ref.objective, rel=1e-10)


@requires_cyipopt
def test_refresh_reads_new_data_and_bounds():
    """A fixed variable's value and a bound changed in the model reach the NLP."""
    m = free_time()
    nlp = TemplateNLP(m)
    before = nlp.evaluate_constraints().copy()
    m.x[1.0].fix(1.5)
    m.T.setub(3.0)
    nlp.refresh()
    col = nlp.get_primal_indices([m.T])[0]
    assert nlp.primals_ub()[col] == 3.0
    after = nlp.evaluate_constraints()
    assert not np.allclose(before, after)
    _compare(m, tn=nlp)  # the refreshed NLP is the one ASL writes for the new data


def test_a_rule_that_branches_on_t_is_refused():
    """A path row written differently after t = 1.5: the template (from an interior node)
    is not that row at the last nodes, which the structural check sees."""
    m = pe.ConcreteModel()
    m.t = dae.ContinuousSet(bounds=(0, 2))
    m.x = pe.Var(m.t, initialize=0.0)
    m.u = pe.Var(m.t, bounds=(-3, 3), initialize=0.1)
    m.dx = dae.DerivativeVar(m.x, wrt=m.t)
    m.ode = pe.Constraint(m.t, rule=lambda m, t: m.dx[t] == m.u[t])
    m.cap = pe.Constraint(m.t, rule=lambda m, t: (m.x[t] <= 1) if t < 1.5 else (m.x[t] + m.u[t] <= 1))
    m.x[0].fix(0.0)
    m.obj = pe.Objective(expr=-m.x[2])
    pe.TransformationFactory("pyomo_ucav.lgr").apply_to(m, wrt=m.t, mesh=pu.Mesh.uniform(4, 3))
    with pytest.raises(NotCompilable, match="cap"):
        TemplateNLP(m)


def test_one_compiled_pass_per_point():
    """Values and derivatives at a point come from one call of each compiled function: the
    constraints, objective, gradient, Jacobian and Hessian at one point, in IPOPT's order,
    call them once; a new point calls them again; the values equal those of a fresh NLP
    asked for values alone at that point."""
    m = free_time()
    tn = TemplateNLP(m)
    calls = []
    for d in {id(part["derivs"]): part["derivs"] for part in tn._sets}.values():
        d.into = lambda args, out, _into=d.into: calls.append(1) or _into(args, out)
    per_point = len(tn._groups)  # one call per group of parts that share a function
    x = tn.init_primals() + 0.01
    for k in range(2):
        tn.set_primals(x + 0.01 * k)
        g = tn.evaluate_constraints()
        tn.evaluate_objective(), tn.evaluate_grad_objective(), tn.evaluate_jacobian(), tn.evaluate_hessian_lag()
        assert len(calls) == per_point * (k + 1)
    fresh = TemplateNLP(m)
    fresh.set_primals(x + 0.01)
    np.testing.assert_array_equal(fresh.evaluate_constraints(), g)
