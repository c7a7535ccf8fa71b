"""Costs in Mayer form (a state with its own ODE, the objective its final value) under the engine's defaults.

The benchmark modules with a running cost build it either way (``build(cost='mayer')``,
``models.benchmarks._common.add_cost``). IPOPT's own start leaves the Mayer form's
Lagrangian without the running cost's curvature; :func:`pyomo_ucav.solve` starts it from
the quadrature state's multipliers instead (:func:`pyomo_ucav.costate.quadrature_multipliers`).
"""

import functools
import importlib

import numpy as np
import pyomo.environ as pe
import pytest
from pyomo.dae import ContinuousSet, DerivativeVar

import pyomo_ucav as pu
from models.benchmarks import brachistochrone, bryson_denham, goddard, hypersensitive, linear_quadratic
from pyomo_ucav.costate import quadrature_multipliers
from pyomo_ucav.solver import cold_start_as_warm, full_nlp

from ..conftest import requires_cyipopt

pytestmark = requires_cyipopt

WITH_RUNNING_COST = [hypersensitive, bryson_denham, linear_quadratic]


def discretised(mod, mesh, **build):
    m = mod.build(**build)
    pe.TransformationFactory("pyomo_ucav.lgr").apply_to(m, wrt=m.t, mesh=mesh)
    mod.initialize(m)
    return m


@pytest.mark.parametrize("mod", WITH_RUNNING_COST, ids=lambda m: m.__name__.rsplit(".", 1)[-1])
def test_mayer_form_has_the_lagrange_forms_optimum(mod):
    """LGR integrates ``dJ/dt = L`` exactly as its quadrature (eq 33) sums ``L``: the cost
    polynomial's derivative has degree N - 1, inside the weights' exactness. One mesh, one NLP optimum."""
    objective = {}
    for form in ("lagrange", "mayer"):
        res = pu.solve(discretised(mod, pu.Mesh.uniform(6, 5), cost=form), options={"tol": 1e-10})
        assert res.ok, res
        objective[form] = res.objective
    assert objective["mayer"] == pytest.approx(objective["lagrange"], rel=1e-8)


def test_initial_cost_state_is_the_cumulative_integral_of_the_guess():
    m = discretised(bryson_denham, pu.Mesh.uniform(4, 4), cost="mayer")  # guess u = -2: L = 2
    times = sorted(m.t)
    np.testing.assert_allclose([m.cost[t].value for t in times], 2.0 * np.array(times), atol=1e-12)
    assert all(m.dcostdt[t].value == pytest.approx(2.0) for t in m.dcostdt)
    with pytest.raises(ValueError, match="cost must be one of"):
        bryson_denham.build(cost="bolza")


# -- the multipliers of a quadrature state ----------------------------------------------------
def test_quadrature_multipliers_are_the_solutions_and_the_adjoint_weights():
    """``-w_i (h_k/2)`` on the cost's ODE rows, ``-w_i`` on its collocation rows (constant
    costate 1), at the start as at the solution (IPOPT's duals)."""
    m = discretised(hypersensitive, pu.Mesh([0, 0.1, 0.5, 1], [3, 4, 5]), cost="mayer")
    start = quadrature_multipliers(m, full_nlp(m, "asl"))
    res = pu.solve(m, options={"tol": 1e-10})
    assert res.ok, res
    nlp = full_nlp(m, "asl")
    cons = nlp.get_pyomo_constraints()
    rows = {cons[i]: v for i, v in start.items()}
    assert {c.parent_component().name for c in rows} == {"ode_cost", "dcostdt_disc_eq"}
    grid = pu.get_grid(m.t)
    for k in range(grid.mesh.intervals):
        for j, w in zip(grid.collocated[k], grid.weights[k]):
            t = float(grid.support[k][j])
            assert rows[m.ode_cost[t]] == pytest.approx(-w * grid.half_widths[k], rel=1e-12)
            assert rows[m.dcostdt_disc_eq[t]] == pytest.approx(-w, rel=1e-12)
    for con, v in rows.items():
        assert m.dual[con] == pytest.approx(v, rel=1e-6, abs=1e-9)


def _two_phase_cost():
    """x' = u on two phases joined in x and in the cost state c (c' = (x^2 + u^2)/2 on each,
    c(0) = 0 in the first, c continuous), x(t_f) = 1/2, objective c(t_f)."""
    m = pe.ConcreteModel()
    for p in ("a", "b"):
        t = ContinuousSet(bounds=(0.0, 1.0))
        m.add_component("t" + p, t)
        for name in ("x", "u", "c"):
            m.add_component(name + p, pe.Var(t, initialize=0.5))
        x, u, c = (getattr(m, n + p) for n in "xuc")
        dx, dc = DerivativeVar(x, wrt=t), DerivativeVar(c, wrt=t)
        m.add_component("dx" + p, dx)
        m.add_component("dc" + p, dc)
        m.add_component("ode_x" + p, pe.Constraint(t, rule=lambda m, s, dx=dx, u=u: dx[s] == u[s]))
        m.add_component(
            "ode_c" + p, pe.Constraint(t, rule=lambda m, s, dc=dc, x=x, u=u: dc[s] == 0.5 * (x[s] ** 2 + u[s] ** 2))
        )
    m.xa[0].fix(1.0)
    m.ca[0].fix(0.0)
    m.join_x = pe.Constraint(expr=m.xb[0] == m.xa[1])
    m.join_c = pe.Constraint(expr=m.cb[0] == m.ca[1])
    m.x_final = pe.Constraint(expr=m.xb[1] == 0.5)
    m.obj = pe.Objective(expr=m.cb[1])
    pe.TransformationFactory("pyomo_ucav.lgr").apply_to(
        m, mesh={"ta": pu.Mesh.uniform(2, 4), "tb": pu.Mesh.uniform(3, 3)}
    )
    return m


def test_quadrature_multipliers_of_a_cost_joined_across_phases():
    """The second phase's cost state determines the joining row's multiplier, and then the first's."""
    m = _two_phase_cost()
    start = quadrature_multipliers(m, full_nlp(m, "asl"))
    res = pu.solve(m, options={"tol": 1e-10})
    assert res.ok, res
    cons = full_nlp(m, "asl").get_pyomo_constraints()
    names = {cons[i].parent_component().name for i in start}
    assert names == {"ode_ca", "dca_disc_eq", "join_c", "ode_cb", "dcb_disc_eq"}
    for i, v in start.items():
        assert m.dual[cons[i]] == pytest.approx(v, rel=1e-6, abs=1e-9), cons[i].name


@pytest.mark.parametrize(
    "mod, build",
    [
        (hypersensitive, {}),  # x has its final condition: not determined by its own rows
        (bryson_denham, {}),  # v drives x; x has its path constraint
        (brachistochrone, {}),  # y is free and not in the objective: multipliers 0, IPOPT's own start
        (goddard, {}),  # bounded states
    ],
    ids=["hypersensitive", "bryson_denham", "brachistochrone", "goddard"],
)
def test_no_quadrature_multipliers_without_a_quadrature_state(mod, build):
    m = discretised(mod, pu.Mesh.uniform(4, 4), **build)
    assert quadrature_multipliers(m, full_nlp(m, "asl")) == {}


def testcold_start_as_warm_keeps_ipopts_cold_pushes_and_the_users():
    opts = cold_start_as_warm({})
    assert opts == {
        "warm_start_init_point": "yes",
        "warm_start_bound_push": 1e-2,
        "warm_start_bound_frac": 1e-2,
        "warm_start_slack_bound_push": 1e-2,
        "warm_start_slack_bound_frac": 1e-2,
        "warm_start_mult_bound_push": 1.0,
    }
    assert "mu_init" not in opts  # IPOPT's (or the user's) barrier start, not the warm 1e-6
    assert cold_start_as_warm({"bound_push": 1e-5})["warm_start_bound_push"] == 1e-5


# -- the failure this fixes -------------------------------------------------------------------
def test_hypersensitive_mayer_second_mesh_solves_from_the_interpolated_start():
    """The hp run's second mesh (14 intervals, started from the coarse mesh's polynomials,
    no multipliers): IPOPT's own start fails (restoration failed after ~2000 iterations with
    the defaults); from the quadrature state's multipliers it takes a few iterations."""
    build = functools.partial(hypersensitive.build, cost="mayer")
    first = pu.solve_hp(build, initialize=hypersensitive.initialize, strategy="ph", max_iterations=1, verbose=False)
    mesh = pu.refine(first.mesh, first.errors["t"], first.config.refine_config())

    def start():
        m = build()
        pe.TransformationFactory("pyomo_ucav.lgr").apply_to(m, wrt=m.t, mesh=mesh)
        pu.load_trajectories(m, first.result, previous=first.model, multipliers=False)
        return m

    own = pu.solve(start(), quadrature=False, options={"max_iter": 200})
    assert not own.ok
    res = pu.solve(start())
    assert res.ok, res
    assert res.iterations <= 15  # 6 measured (the Lagrange form from the same start: 8)


# -- every benchmark from its coarse mesh, cold, with the defaults --------------------------------
CASES = [
    ("brachistochrone", "-"),
    ("bryson_denham", "lagrange"),
    ("bryson_denham", "mayer"),
    ("goddard", "-"),
    ("hypersensitive", "lagrange"),
    ("hypersensitive", "mayer"),
    ("linear_quadratic", "lagrange"),
    ("linear_quadratic", "mayer"),
    pytest.param("min_time_climb", "-", marks=pytest.mark.slow),  # 8-13 s per strategy
]


@pytest.mark.parametrize("strategy", ["curvature", "ph"])
@pytest.mark.parametrize("name, form", CASES)
def test_hp_from_the_coarse_mesh_reaches_the_published_optimum(name, form, strategy):
    """``Mesh.uniform(4, 4)``, cold, no options, no scaling: every mesh solves and the run
    converges to the module's REFERENCE (bench/results_mayer.md)."""
    mod = importlib.import_module("models.benchmarks." + name)
    build = mod.build if form == "-" else functools.partial(mod.build, cost=form)
    hp = pu.solve_hp(
        build, mesh=pu.Mesh.uniform(4, 4), initialize=mod.initialize, tol=1e-6, strategy=strategy, verbose=False
    )
    assert hp.converged, hp.table()
    assert all(h.status == "optimal" for h in hp.history), hp.table()
    assert hp.objective == pytest.approx(mod.REFERENCE["objective"], rel=mod.REFERENCE["rtol"])
