"""pyomo_ucav.warmstart: moving a solution onto a freshly discretised mesh.

The interpolation operators (eqs 26-28) are exact on the grid and for polynomials of
their degree; a reload on the same mesh is exact; primal values and multipliers (as
quadrature densities) moved to a finer mesh make IPOPT converge in fewer iterations,
alone and in an hp run; scalar Vars are copied by name; the source may be the solved
model itself.
"""

import numpy as np
import pyomo.environ as pyo
import pytest

import pyomo_ucav as pu
from pyomo_ucav.driver import solve_hp
from pyomo_ucav.warmstart import interpolation_operator, load_trajectories

from .conftest import requires_cyipopt
from .hp_problems import benchmark, bryson_denham_indexed, discretised, lq, solved

pytestmark = requires_cyipopt

HS = benchmark("hypersensitive")
BD = benchmark("bryson_denham")


def test_interpolation_operator_is_exact_on_the_grid():
    m = discretised(lq, pu.Mesh([0, 0.3, 1], [4, 6]))
    grid = pu.get_grid(m.t)
    op = interpolation_operator(grid, grid.points, "state").toarray()
    np.testing.assert_allclose(op, np.eye(len(grid.points)), atol=1e-14)
    # a cubic is reproduced exactly by the degree-4/6 polynomials, derivative too
    f = grid.points**3 - grid.points
    t = np.linspace(0, 1, 37)
    np.testing.assert_allclose(interpolation_operator(grid, t, "state") @ f, t**3 - t, atol=1e-13)
    np.testing.assert_allclose(interpolation_operator(grid, t, "derivative") @ f, 3 * t**2 - 1, atol=1e-11)


def test_reload_on_the_same_mesh_is_exact():
    mesh = pu.Mesh.uniform(16, 4)
    a, ra = solved(HS.build, mesh, HS.initialize)
    b = discretised(HS.build, mesh)
    report = load_trajectories(b, ra, previous=a)
    assert report.missing == 0 and report.values > 0
    reloaded = pu.results.extract_trajectories(b)["t"]
    for key, vals in ra.trajectory.values.items():
        np.testing.assert_allclose(reloaded[key], vals, rtol=1e-12, atol=1e-12, err_msg=key)
    res = pu.solve(b, warm_start=True)
    # at most the free non-collocated pair (u, dx/dt at t_f) to re-tie
    assert res.ok and res.iterations <= 2


@pytest.mark.parametrize("problem, warm", [("goddard", "full"), ("brachistochrone", "full"), ("bryson_denham", "full")])
def test_warm_start_beats_cold_start_on_the_same_mesh(problem, warm):
    """Measured (16x4 -> 16x6): Goddard 24 -> 16, brachistochrone 22 -> 15,
    Bryson-Denham 14 -> 9 IPOPT iterations. A primal-only warm start gains little
    here (IPOPT's barrier start pushes the point off its bounds again)."""
    bench = benchmark(problem)
    coarse, fine = pu.Mesh.uniform(16, 4), pu.Mesh.uniform(16, 6)
    a, ra = solved(bench.build, coarse, bench.initialize)
    cold = pu.solve(discretised_init(bench, fine))
    b = discretised(bench.build, fine)
    load_trajectories(b, ra, previous=a, multipliers=(warm == "full"))
    hot = pu.solve(b, warm_start=(warm == "full"))
    assert cold.ok and hot.ok
    assert hot.objective == pytest.approx(cold.objective, rel=1e-6)  # IPOPT tol 1e-8
    assert hot.iterations < 0.8 * cold.iterations, (hot.iterations, cold.iterations)


def discretised_init(bench, mesh):
    m = discretised(bench.build, mesh)
    if bench.initialize is not None:
        bench.initialize(m)
    return m


# 'primal' is not in the list: on Bryson-Denham's path-split mesh sequence it
# takes 44 iterations after the first mesh against cold's 43 (values alone do
# not help IPOPT there; with multipliers: 38)
@pytest.mark.parametrize("warm", ["full", "auto"])
def test_warm_started_hp_run_needs_fewer_iterations(warm):
    kw = dict(tol=1e-6, verbose=False, initialize=BD.initialize)
    cold = solve_hp(BD.build, warm_start="cold", **kw)
    hot = solve_hp(BD.build, warm_start=warm, **kw)
    assert cold.converged and hot.converged
    assert [h.meshes for h in hot.history] == [h.meshes for h in cold.history]
    total = lambda hp: sum(h.ipopt_iterations for h in hp.history[1:])  # noqa: E731
    assert total(hot) < total(cold), (total(hot), total(cold))


def test_multipliers_move_as_quadrature_densities():
    """Transferred duals of the ODE and collocation rows match the solved ones on a new mesh."""
    a, ra = solved(lq, pu.Mesh.uniform(2, 6), tol=1e-12)
    b = discretised(lq, pu.Mesh([0, 0.2, 0.6, 1], [7, 5, 8]))  # other widths and degrees
    report = load_trajectories(b, ra, previous=a)
    assert report.duals > 0
    guess = {c.name: b.dual[c] for c in b.dual}
    assert pu.solve(b, options={"tol": 1e-12}).ok
    for name in ("ode", "dxdt_disc_eq"):
        con = b.component(name)
        g = np.array([guess[c.name] for c in con.values() if c.name in guess])
        s = np.array([b.dual[c] for c in con.values() if c.name in guess])
        assert np.abs(g - s).max() < 1e-3 * np.abs(s).max(), name


def test_scalar_variables_are_copied():
    def build():
        m = lq()
        m.z = pyo.Var(initialize=0.0)
        m.z_def = pyo.Constraint(expr=m.z == m.x[1.0])
        return m

    a, ra = solved(build, pu.Mesh.uniform(2, 4))
    b = discretised(build, pu.Mesh.uniform(3, 5))
    assert load_trajectories(b, ra, previous=a).scalars == 1
    assert b.z.value == pytest.approx(a.z.value, rel=1e-14) and b.z.value != 0.0
    assert b.dual[b.z_def] == pytest.approx(a.dual[a.z_def])


def test_source_may_be_the_solved_model():
    a, ra = solved(bryson_denham_indexed, pu.Mesh.uniform(4, 4))
    b = discretised(bryson_denham_indexed, pu.Mesh.uniform(5, 5))
    report = load_trajectories(b, a)
    assert report.missing == 0 and report.scalars == 0 and report.bound_multipliers > 0
    x = np.array([b.s[1, t].value for t in b.t])
    assert x.max() <= 1.0 / 9.0  # clipped into the Var bound
