"""EliminatedNLP: the LGR NLP without its derivative variables is the same problem.

Checked three ways: the reduced first and second derivatives against finite
differences of the reduced functions (so the constant maps J P and P^T H P are
right, including a derivative that enters a constraint nonlinearly); solving
with and without elimination gives the same optimum, trajectories, costates
and collocation multipliers; a derivative variable that is bounded stays.
"""

import numpy as np
import pyomo.dae as dae
import pyomo.environ as pe
import pytest

import pyomo_ucav as pu
from pyomo_ucav.transformation import collocation_pairs

from .conftest import requires_cyipopt
from .hp_problems import bryson_denham_indexed


def free_time(dv_bounds=(None, None), breaks=(0, 0.5, 1)):
    """min T + ∫(u² + 0.1 v'²) with x' = T v, (1 + 0.1 x²) v' = T (u - sin x): the
    derivative of v enters its ODE and the objective nonlinearly."""
    m = pe.ConcreteModel()
    m.t = dae.ContinuousSet(bounds=(0, 1))
    m.T = pe.Var(bounds=(0.5, 5), initialize=2.0)
    m.x = pe.Var(m.t, initialize=lambda m, t: t)
    m.v = pe.Var(m.t, initialize=0.5)
    m.u = pe.Var(m.t, bounds=(-2, 2), initialize=0.1)
    m.dx = dae.DerivativeVar(m.x, wrt=m.t)
    m.dv = dae.DerivativeVar(m.v, wrt=m.t, bounds=dv_bounds)
    m.ode_x = pe.Constraint(m.t, rule=lambda m, t: m.dx[t] == m.T * m.v[t])
    m.ode_v = pe.Constraint(m.t, rule=lambda m, t: (1 + 0.1 * m.x[t] ** 2) * m.dv[t] == m.T * (m.u[t] - pe.sin(m.x[t])))
    m.x[0].fix(0.0)
    m.v[0].fix(0.0)
    m.x[1].fix(1.0)
    m.v[1].fix(0.0)
    m.L = dae.Integral(m.t, wrt=m.t, rule=lambda m, t: m.u[t] ** 2 + 0.1 * m.dv[t] ** 2)
    m.obj = pe.Objective(expr=m.T + m.L)
    pe.TransformationFactory("pyomo_ucav.lgr").apply_to(m, wrt=m.t, mesh=pu.Mesh(list(breaks), [4, 3]))
    return m


def reduced(m):
    from pyomo.contrib.pynumero.interfaces.pyomo_nlp import PyomoNLP

    from pyomo_ucav.elimination import EliminatedNLP

    nlp = PyomoNLP(m)
    pairs = collocation_pairs(m)
    rows = nlp.get_constraint_indices([c for c, _ in pairs])
    cols = nlp.get_primal_indices([v for _, v in pairs])
    return nlp, EliminatedNLP(nlp, zip(rows, cols))


@requires_cyipopt
def test_reduced_derivatives_match_finite_differences():
    m = free_time()
    nlp, red = reduced(m)
    assert red.n_eliminated == 2 * 7  # two states, 4 + 3 collocation points
    assert red.n_primals() == nlp.n_primals() - 14
    assert red.n_constraints() == nlp.n_constraints() - 14
    rng = np.random.default_rng(7)
    z = red.init_primals() + 0.1 * rng.standard_normal(red.n_primals())
    y = rng.standard_normal(red.n_constraints())
    h = 1e-6

    def at(point):
        red.set_primals(point)
        return red.evaluate_constraints().copy(), red.evaluate_grad_objective().copy()

    red.set_primals(z)
    red.set_duals(y)
    red.set_obj_factor(1.0)
    J = red.evaluate_jacobian().toarray()
    H = red.evaluate_hessian_lag().toarray()
    g0 = red.evaluate_grad_objective().copy()
    J_fd, H_fd = np.zeros_like(J), np.zeros_like(H)
    for j in range(z.size):
        e = np.zeros_like(z)
        e[j] = h
        (cp, gp), (cm, gm) = at(z + e), at(z - e)
        J_fd[:, j] = (cp - cm) / (2 * h)
        red.set_primals(z + e)
        Jp = red.evaluate_jacobian().toarray()
        red.set_primals(z - e)
        Jm = red.evaluate_jacobian().toarray()
        H_fd[:, j] = (gp - gm + (Jp - Jm).T @ y) / (2 * h)
    np.testing.assert_allclose(J, J_fd, atol=1e-6 * max(1.0, abs(J).max()))
    np.testing.assert_allclose(H, H_fd, atol=1e-5 * max(1.0, abs(H).max()))
    # the objective gradient is the chain rule through the map, not the kept part of the full one
    red.set_primals(z)
    full_g = nlp.evaluate_grad_objective()
    assert not np.allclose(g0, full_g[red._kx])
    # the full point satisfies the eliminated collocation rows exactly
    c_full = nlp.evaluate_constraints()
    np.testing.assert_allclose(c_full[red._R], nlp.constraints_lb()[red._R], atol=1e-12)


@requires_cyipopt
@pytest.mark.parametrize("problem", ["free_time", "bryson_denham"])
def test_same_optimum_trajectories_costates_and_multipliers(problem):
    def build():
        if problem == "free_time":
            return free_time()
        m = bryson_denham_indexed()
        pe.TransformationFactory("pyomo_ucav.lgr").apply_to(m, wrt=m.t, mesh=pu.Mesh.uniform(5, 5))
        return m

    runs = {}
    for eliminate in (True, False):
        m = build()
        res = pu.solve(m, options={"tol": 1e-10}, eliminate=eliminate)
        assert res.ok, res.message
        duals = np.array([m.dual[c] for c, _ in collocation_pairs(m)])
        derivs = np.array([pe.value(v) for _, v in collocation_pairs(m)])
        runs[eliminate] = (m, res, duals, derivs)
    (_, a, da, va), (_, b, db, vb) = runs[True], runs[False]
    assert a.n_variables < b.n_variables and a.n_constraints < b.n_constraints
    assert a.objective == pytest.approx(b.objective, rel=1e-9)
    for key in b.trajectory.keys():
        np.testing.assert_allclose(a.trajectory[key], b.trajectory[key], atol=1e-6)
    np.testing.assert_allclose(va, vb, atol=1e-6 * max(1.0, abs(vb).max()))
    np.testing.assert_allclose(da, db, atol=1e-5 * max(1.0, abs(db).max()))
    for ds, lam in b.costates.items():
        for state, (t, values) in lam.items():
            np.testing.assert_allclose(a.costates[ds][state][1], values, atol=1e-5 * max(1.0, abs(values).max()))


@requires_cyipopt
def test_bounded_derivative_is_kept():
    _, red = reduced(free_time(dv_bounds=(-50, 50)))
    assert red.n_eliminated == 7  # only dx: dv has bounds that the NLP must keep
    m = free_time(dv_bounds=(-50, 50))
    res = pu.solve(m, options={"tol": 1e-10})
    ref = pu.solve(free_time(dv_bounds=(-50, 50)), options={"tol": 1e-10}, eliminate=False)
    assert res.ok and res.objective == pytest.approx(ref.objective, rel=1e-9)


@requires_cyipopt
def test_maps_are_built_once_per_structure():
    """A second model of the same structure reuses the constant maps (the same objects),
    and its reduced NLP evaluates as one built from nothing; another mesh (other
    coefficients in the collocation rows) gets maps of its own."""
    import pyomo_ucav.elimination as elim

    elim._MAPS.clear()
    _, first = reduced(free_time())
    nlp, again = reduced(free_time())
    assert again._maps is first._maps
    elim._MAPS.clear()
    _, fresh = reduced(free_time())
    assert fresh._maps is not first._maps
    z = fresh.init_primals() + 0.01 * np.arange(fresh.n_primals())
    for red in (again, fresh):
        red.set_primals(z)
        red.set_duals(np.linspace(-1.0, 1.0, red.n_constraints()))
    for name in ("evaluate_constraints", "evaluate_grad_objective"):
        np.testing.assert_array_equal(getattr(again, name)(), getattr(fresh, name)())
    for name in ("evaluate_jacobian", "evaluate_hessian_lag"):
        np.testing.assert_array_equal(getattr(again, name)().toarray(), getattr(fresh, name)().toarray())
    _, moved = reduced(free_time(breaks=(0, 0.3, 1)))  # same pattern, other h_k
    assert moved._maps is not fresh._maps
    assert len(elim._MAPS) <= elim.MAPS_KEPT
