"""Benchmarks of ``models.benchmarks`` solved with pyomo.dae's LAGRANGE-RADAU collocation.

pyomo.dae expands ``dae.Integral`` with the trapezoid rule over *all* points of the
ContinuousSet. With Radau collocation of degree ncp >= 2 that quadrature is not the one
implied by the collocation (the trapezoid weight of an element-end point is about twice the
Radau weight), so the discrete optimum converges to a *different* problem: -5.4 % on the LQ
problem, -10 % on Bryson-Denham, whatever the mesh (see the ``trapezoid`` tests below).
The solve tests therefore replace the expression of ``m.J`` by the Radau quadrature over the
collocation points (:func:`use_radau_quadrature`), which is what an LGR transcription does,
and compare with the reference tightly. The trapezoid-as-is behaviour is pinned separately.
"""

import math

import numpy as np
import pyomo.environ as pyo
import pytest
from pyomo.dae import Integral
from pyomo.environ import SolverFactory, TransformationFactory, check_optimal_termination, value

from models.benchmarks import (
    PROBLEMS,
    brachistochrone,
    bryson_denham,
    goddard,
    hypersensitive,
    linear_quadratic,
    load,
    min_time_climb,
)

from ..conftest import requires_cyipopt  # noqa: E402 (one definition, tests/conftest.py)

IPOPT_OPTIONS = {"tol": 1e-8, "print_level": 0, "max_iter": 500}


# -- helpers --------------------------------------------------------------------------------


def discretise(m, nfe, ncp):
    TransformationFactory("dae.collocation").apply_to(m, wrt=m.t, nfe=nfe, ncp=ncp, scheme="LAGRANGE-RADAU")
    # pyomo.dae rounds collocation points to 1e-6 and silently drops coinciding ones
    assert len(m.t) == nfe * ncp + 1, "collocation points were merged; use a coarser mesh"


def radau_weights(tau):
    """Quadrature weights on [0, 1] of the Lagrange basis through the points ``tau``."""
    tau = np.asarray(tau, float)
    k = np.arange(len(tau))
    return np.linalg.solve(np.vander(tau, increasing=True).T, 1.0 / (k + 1))


def collocation_points(m):
    """``(t, h_k * w_j)`` for every collocation point of a dae.collocation Radau model."""
    tau = m.t.get_discretization_info()["tau_points"][1:]
    w = radau_weights(tau)
    fe = m.t.get_finite_elements()
    for a, b in zip(fe[:-1], fe[1:]):
        for tj, wj in zip(tau, w):
            yield m.t.at(m.t.find_nearest_index(a + (b - a) * tj)), (b - a) * wj


def use_radau_quadrature(m, integrand):
    """Make ``m.J`` the Radau quadrature of ``integrand`` consistent with the collocation."""
    m.J.set_value(sum(wt * integrand(m, t) for t, wt in collocation_points(m)))


def solve(m, **options):
    """Solve with cyipopt; assert optimal termination; return (iterations, IPOPT seconds)."""
    solver = SolverFactory("cyipopt")
    for key, val in {**IPOPT_OPTIONS, **options}.items():
        solver.config.options[key] = val
    iters = [0]

    def count(nlp, alg_mod, iter_count, *args):
        iters[0] = iter_count
        return True

    solver.config.intermediate_callback = count
    results = solver.solve(m)
    assert check_optimal_termination(results), results.solver.termination_condition
    return iters[0], results.solver.wallclock_time


def solved(name, nfe, ncp, radau=True, options=None, **params):
    """Build, discretise, initialise and solve benchmark ``name``; print the statistics."""
    mod = load(name)
    m = mod.build(**params)
    discretise(m, nfe, ncp)
    if radau and hasattr(mod, "running_cost"):
        use_radau_quadrature(m, mod.running_cost)
    mod.initialize(m)
    iters, seconds = solve(m, **(options or {}))
    ref = mod.REFERENCE["objective"]
    print(
        "[benchmark] %-16s nfe=%3d ncp=%d J=%.10g ref=%.10g rel=%+.2e iter=%d ipopt=%.2fs"
        % (name, nfe, ncp, value(m.obj), ref, value(m.obj) / ref - 1, iters, seconds)
    )
    return m


def rel_err(m, ref):
    return abs(value(m.obj) / ref - 1.0)


# -- structure (no solver) ------------------------------------------------------------------


@pytest.mark.parametrize("name", PROBLEMS)
def test_module_interface(name):
    mod = load(name)
    ref = mod.REFERENCE
    assert {"objective", "rtol", "source"} <= set(ref) and ref["rtol"] > 0
    assert mod.__doc__ and len(mod.__doc__) > 200
    m = mod.build()
    # undiscretised, normalised time, tf present
    assert list(m.t) == [0.0, 1.0] and m.t.get_discretization_info() == {}
    assert isinstance(m.tf, pyo.Var) and m.tf.is_indexed() is False
    assert len(list(m.component_objects(pyo.Objective))) == 1
    integrals = list(m.component_objects(Integral))
    assert bool(integrals) == hasattr(mod, "running_cost")
    if integrals:
        assert integrals[0] is m.J


def test_unknown_problem():
    with pytest.raises(KeyError):
        load("nope")


def test_reference_values():
    assert bryson_denham.REFERENCE["objective"] == pytest.approx(4.0)
    assert brachistochrone.REFERENCE["objective"] == pytest.approx(0.312480130708665, rel=1e-14)
    # J* = x0 lambda(0)/2 and the terminal condition lambda(T) = c x(T) (algorithms.md §2.1)
    sol = linear_quadratic.analytic(np.array([0.0, 1.0]))
    assert linear_quadratic.REFERENCE["objective"] == pytest.approx(0.5 * sol["costate"][0])
    assert sol["costate"][1] == pytest.approx(0.5136788804898, rel=1e-12)
    assert sol["costate"][1] == pytest.approx(2.0 * sol["x"][1], rel=1e-14)


def test_lq_analytic_solution_is_optimal():
    """x' = u, x(0) = 1, u = -lambda, lambda' = -x, and J* equals the quadrature of the cost."""
    t = np.linspace(0.0, 1.0, 2001)
    sol = linear_quadratic.analytic(t)
    assert sol["x"][0] == pytest.approx(1.0, rel=1e-14)
    np.testing.assert_allclose(np.gradient(sol["x"], t, edge_order=2), sol["u"], atol=1e-6)
    np.testing.assert_allclose(np.gradient(sol["costate"], t, edge_order=2), -sol["x"], atol=1e-6)
    cost = 0.5 * np.trapezoid(sol["x"] ** 2 + sol["u"] ** 2, t) + sol["x"][-1] ** 2
    assert cost == pytest.approx(linear_quadratic.REFERENCE["objective"], rel=1e-7)


def test_hypersensitive_mesh_is_graded():
    pts = hypersensitive.boundary_layer_mesh(10000.0, first=0.2, ratio=1.2)
    h = np.diff(pts) * 10000.0
    assert pts[0] == 0.0 and pts[-1] == pytest.approx(1.0) and np.all(h > 0)
    assert h[0] == pytest.approx(0.2) and h[-1] == pytest.approx(0.2)
    np.testing.assert_allclose(h, h[::-1], rtol=1e-9)


# -- solves -----------------------------------------------------------------------------------


@requires_cyipopt
@pytest.mark.solver
def test_bryson_denham():
    m = solved("bryson_denham", 30, 3)  # the corners t = 1/3, 2/3 are element boundaries
    assert rel_err(m, bryson_denham.REFERENCE["objective"]) < 1e-6
    ell = m.ell.value
    assert max(m.x[t].value for t in m.t) == pytest.approx(ell, abs=1e-8)
    # analytic control on the first arc: u = -(2/(3 ell)) (1 - t/(3 ell))
    for t in m.t:
        if 0 < t < 3 * ell:
            assert m.u[t].value == pytest.approx(-2 / (3 * ell) * (1 - t / (3 * ell)), abs=1e-3)


@requires_cyipopt
@pytest.mark.solver
def test_brachistochrone():
    m = solved("brachistochrone", 10, 3)
    assert rel_err(m, brachistochrone.REFERENCE["objective"]) < 1e-8
    # the optimal cycloid ends horizontally at y_f = 2 x_f / pi (states are accurate to
    # ~3e-5 on this mesh; the objective is superconvergent)
    assert m.y[1].value == pytest.approx(2.0 / math.pi, rel=1e-4)
    assert m.u[1].value == pytest.approx(0.0, abs=1e-3)


@requires_cyipopt
@pytest.mark.solver
def test_linear_quadratic_against_analytic():
    m = linear_quadratic.build()
    discretise(m, 10, 3)
    use_radau_quadrature(m, linear_quadratic.running_cost)
    linear_quadratic.initialize(m)
    m.dual = pyo.Suffix(direction=pyo.Suffix.IMPORT)
    solve(m)
    assert rel_err(m, linear_quadratic.REFERENCE["objective"]) < 1e-8

    t = np.array(list(m.t))
    exact = linear_quadratic.analytic(t * m.tf.value)
    x = np.array([m.x[s].value for s in t])
    u = np.array([m.u[s].value for s in t])
    np.testing.assert_allclose(x, exact["x"], atol=1e-6)
    # u(0) is not collocated by Radau (it only enters the free dxdt[0]); skip it
    np.testing.assert_allclose(u[1:], exact["u"][1:], atol=1e-4)

    # costate from the ODE multipliers: lambda(t_i) = -dual(ode_x[t_i]) / (h_k w_j)
    pts = list(collocation_points(m))
    lam = np.array([-m.dual[m.ode_x[s]] / wt for s, wt in pts])
    exact_lam = linear_quadratic.analytic(np.array([s for s, _ in pts]))["costate"]
    np.testing.assert_allclose(lam, exact_lam, atol=1e-4)


@requires_cyipopt
@pytest.mark.solver
def test_goddard():
    m = solved("goddard", 100, 3)
    assert rel_err(m, goddard.REFERENCE["objective"]) < goddard.REFERENCE["rtol"]
    tmax = m.thrust[0].ub
    points = list(m.t)
    assert m.thrust[points[1]].value == pytest.approx(tmax, rel=1e-4)  # full thrust first
    assert max(m.thrust[t].value for t in points[-5:]) < 1e-3 * tmax  # coast at the end
    assert m.mass[1].value == pytest.approx(m.mf.value, rel=1e-9)
    assert 0.19 < m.tf.value < 0.21


@requires_cyipopt
@pytest.mark.solver
def test_min_time_climb():
    m = solved("min_time_climb", 20, 3)
    ref = min_time_climb.REFERENCE
    assert rel_err(m, ref["objective"]) < ref["rtol"]
    assert value(m.obj) == pytest.approx(ref["model_optimum"], rel=1e-4)
    assert m.h[1].value == pytest.approx(65.6) and m.v[1].value == pytest.approx(0.968148)
    assert max(m.mach[t]() for t in m.t) > 1.5  # the supersonic dash of Bryson's path


@requires_cyipopt
@pytest.mark.solver
def test_hypersensitive_tf10000_graded_mesh():
    pts = hypersensitive.boundary_layer_mesh(10000.0)
    m = solved("hypersensitive", len(pts) - 1, 5, tf=10000.0, time_points=pts)
    assert rel_err(m, hypersensitive.REFERENCE["objective"]) < hypersensitive.REFERENCE["rtol"]
    assert abs(value(m.obj) - 3.3620569) < 1e-5  # the asymptotic value
    mid = m.t.at(m.t.find_nearest_index(0.5))
    assert abs(m.x[mid].value) < 1e-8  # x rests at 0 in between


@requires_cyipopt
@pytest.mark.solver
def test_hypersensitive_optimum_does_not_depend_on_long_tf():
    """Same boundary-layer mesh in real time: tf = 50 and tf = 10000 give the same J."""
    values = []
    for tf in (50.0, 10000.0):
        pts = hypersensitive.boundary_layer_mesh(tf, first=0.25, ratio=1.3)
        values.append(value(solved("hypersensitive", len(pts) - 1, 5, tf=tf, time_points=pts).obj))
    assert values[0] == pytest.approx(values[1], rel=1e-9)
    assert values[0] == pytest.approx(hypersensitive.REFERENCE["objective"], rel=1e-5)


# -- pyomo.dae's trapezoid Integral, as is ------------------------------------------------------


@requires_cyipopt
@pytest.mark.solver
def test_trapezoid_integral_converges_with_ncp1():
    """Implicit Euler (ncp=1) on a uniform mesh: the trapezoid cost converges like O(h)."""
    ref = linear_quadratic.REFERENCE["objective"]
    errs = [rel_err(solved("linear_quadratic", nfe, 1, radau=False), ref) for nfe in (50, 100)]
    assert errs[1] < 3e-3
    assert errs[0] / errs[1] == pytest.approx(2.0, rel=0.05)
    m = solved("bryson_denham", 200, 1, radau=False)
    assert rel_err(m, bryson_denham.REFERENCE["objective"]) < 3e-2


@requires_cyipopt
@pytest.mark.solver
def test_trapezoid_integral_is_inconsistent_with_radau_ncp3():
    """With ncp=3 the trapezoid cost stays ~5.4 % low however fine the mesh (pyomo 6.11)."""
    ref = linear_quadratic.REFERENCE["objective"]
    errs = [value(solved("linear_quadratic", nfe, 3, radau=False).obj) / ref - 1 for nfe in (10, 40)]
    assert errs[0] == pytest.approx(-0.056, abs=0.003)
    assert errs[1] == pytest.approx(-0.055, abs=0.003)


# -- mesh studies ---------------------------------------------------------------------------


@pytest.mark.slow
@requires_cyipopt
@pytest.mark.solver
def test_min_time_climb_mesh_convergence():
    tfs = [value(solved("min_time_climb", nfe, ncp).obj) for nfe, ncp in ((40, 5), (80, 5), (160, 3))]
    assert max(tfs) - min(tfs) < 5e-3
    for tf in tfs:
        assert tf == pytest.approx(min_time_climb.REFERENCE["model_optimum"], abs=2e-3)
        assert tf == pytest.approx(min_time_climb.REFERENCE["objective"], rel=2e-4)


@requires_cyipopt
@pytest.mark.solver
def test_goddard_mesh_convergence():
    hf = [value(solved("goddard", nfe, 3).obj) for nfe in (100, 200, 400)]
    assert hf[0] > hf[1] > hf[2] > 1.01280  # converges from above ...
    assert hf[2] == pytest.approx(1.01283, abs=1e-5)  # ... towards the COPS value
