"""pyomo_ucav.lgr on the benchmark problems with known optima (models/benchmarks)."""

import numpy as np
import pyomo.environ as pe
import pytest

import pyomo_ucav as pu
from pyomo_ucav.transformation import derivative_vars
from models.benchmarks import brachistochrone, bryson_denham, goddard, hypersensitive, linear_quadratic, min_time_climb

from ..conftest import requires_cyipopt

pytestmark = requires_cyipopt


def solve_on(mod, mesh, scheme="LGR", tol=1e-10, **build):
    m = mod.build(**build)
    pe.TransformationFactory("pyomo_ucav.lgr").apply_to(m, wrt=m.t, mesh=mesh, scheme=scheme)
    mod.initialize(m)
    res = pu.solve(m, options={"tol": tol})
    assert res.ok, res
    return m, res


@pytest.mark.parametrize(
    "mod, mesh, rtol, tol",
    [
        # analytic J = 4/(9 l) = 4; the state constraint x <= 1/9 makes corners
        # at t = 3l and 1 - 3l, so a uniform mesh converges algebraically
        (bryson_denham, pu.Mesh.uniform(12, 6), 5e-5, 1e-10),
        # cycloid: t_f = sqrt(pi x_f / g); smooth, spectral accuracy on one interval
        (brachistochrone, pu.Mesh.uniform(1, 10), 1e-9, 1e-10),
        # COPS Goddard h_f = 1.0128 (published to 4 digits)
        (goddard, pu.Mesh.uniform(10, 6), 5e-5, 1e-10),
        # Bryson F-4 minimum time to climb, yapss flat-Earth 320.45 s (our smooth fits
        # of the tables differ from yapss' RBF/splines; the fit error bounds the match)
        (min_time_climb, pu.Mesh.uniform(10, 6), 1e-3, 1e-8),
    ],
    ids=["bryson_denham", "brachistochrone", "goddard", "min_time_climb"],
)
def test_published_optimum(mod, mesh, rtol, tol):
    _, res = solve_on(mod, mesh, tol=tol)
    assert res.objective == pytest.approx(mod.REFERENCE["objective"], rel=rtol)
    assert res.iterations < 100  # scaled models converge in tens of iterations


@pytest.mark.parametrize("scheme", ["LGR", "LGR-flipped"])
def test_linear_quadratic_states_controls_costates_at_every_node(scheme):
    m, res = solve_on(linear_quadratic, pu.Mesh([0, 0.35, 1], [7, 9]), scheme=scheme, tol=1e-12)
    assert res.objective == pytest.approx(linear_quadratic.optimum(), rel=1e-11)
    tr = res.trajectory
    exact = linear_quadratic.analytic(tr.time)
    np.testing.assert_allclose(tr["x"], exact["x"], atol=1e-9)
    np.testing.assert_allclose(tr["u"], exact["u"], atol=1e-8)
    t_lam, lam = pu.estimate_costates(m)["t"]["x"]
    np.testing.assert_allclose(lam, linear_quadratic.analytic(t_lam)["costate"], atol=1e-8)


def test_accuracy_improves_exponentially_with_degree():
    """Brachistochrone on one interval: log10(error) falls at least linearly in N."""
    ref = brachistochrone.REFERENCE["objective"]
    degrees = [3, 4, 5, 6]
    errs = [abs(solve_on(brachistochrone, pu.Mesh.uniform(1, n), tol=1e-12)[1].objective - ref) for n in degrees]
    logs = np.log10(errs)
    slope = np.polyfit(degrees, logs, 1)[0]
    assert np.all(np.diff(logs) < -1.0), errs  # every added point wins a digit or more
    assert slope < -1.5, (slope, errs)  # ~ -2.4 measured: exponential, not algebraic


def test_hypersensitive_needs_a_refined_mesh():
    """A uniform mesh misses the boundary layers (why issue 3's hp driver exists)."""
    _, res = solve_on(hypersensitive, pu.Mesh.uniform(20, 8), tol=1e-8)
    assert abs(res.objective - hypersensitive.REFERENCE["objective"]) > 0.1


@pytest.mark.parametrize("mod", [bryson_denham, brachistochrone, goddard, hypersensitive, linear_quadratic])
def test_derivative_start_values_are_not_read_by_the_eliminated_solve(mod):
    """``initialize(m, derivatives=False)`` leaves every derivative variable without a value,
    and the default solve (cyipopt, derivative variables eliminated) is the same solve to the
    last bit: the same IPOPT iterations and optimum (the elimination's offset is the linear
    rows' exact constant, not an evaluation at the start point, whose round-off once changed
    min_time_climb's hp run from 110 to 200 iterations)."""
    mesh = pu.Mesh.uniform(6, 5)
    results = []
    for derivatives in (True, False):
        m = mod.build(cost="mayer") if mod in (bryson_denham, hypersensitive, linear_quadratic) else mod.build()
        pe.TransformationFactory("pyomo_ucav.lgr").apply_to(m, wrt=m.t, mesh=mesh)
        mod.initialize(m, derivatives=derivatives)
        dvars = [v for d in derivative_vars(m, m.t) for v in d.values()]
        assert dvars and all((v.value is None) != derivatives for v in dvars)
        res = pu.solve(m, options={"tol": 1e-10})
        assert res.ok, res
        results.append(res)
    with_d, without = results
    assert without.iterations == with_d.iterations
    assert without.objective == with_d.objective  # bit for bit
