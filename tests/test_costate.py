"""pyomo_ucav.costate: costate estimates from the LGR defect multipliers (Garg et al. 2010).

Against analytic costates: the LQ problem x' = a x + u of tests/hp_problems.py, whose
costate is lambda = P x with P the Riccati solution (scipy), on two ContinuousSets at
once; and Bryson-Denham with x <= 1/9 (algorithms.md §3.4), whose costates are piecewise
polynomial (lambda_x = 18, 0, -18 and lambda_v = 6 |1 - 3t| off the arc x = 1/9, 0 on
it), with named and with indexed states, in both LGR orientations.
"""

import numpy as np
import pyomo.environ as pyo
import pytest
from scipy.integrate import solve_ivp

import pyomo_ucav as pu
from pyomo_ucav.costate import estimate_costates

from .conftest import requires_cyipopt
from .hp_problems import benchmark, bryson_denham_indexed, discretised, two_sets

BD = benchmark("bryson_denham")


def riccati(T=2.0, c=2.0, a=1.0):
    """P(t) of -P' = 2 a P - P² + 1, P(T) = c: the costate of the LQ problem is P x."""
    sol = solve_ivp(lambda t, p: -(2 * a * p - p**2 + 1.0), (T, 0.0), [c], dense_output=True, rtol=1e-12, atol=1e-12)
    return lambda t: sol.sol(np.asarray(t, dtype=float))[0]


def test_unsolved_model_has_no_costates():
    """Without a ``dual`` suffix (no solve yet) there is nothing to map: an empty dict."""
    m = discretised(BD.build, pu.Mesh.uniform(2, 3))
    assert estimate_costates(m) == {}


@requires_cyipopt
def test_lq_costate_is_the_riccati_solution_on_each_set():
    """On two independent LQ problems (a = 1 and a = -1, T = 2, c = 2, each on its own set),
    lambda(t_i) = P(t_i) x(t_i) at every collocation point and lambda(t_f) = c x(t_f):
    the final, non-collocated LGR point from -D_{:,N+1}^T Lambda."""
    T, c = 2.0, 2.0
    m = two_sets(a1=1.0, a2=-1.0)
    meshes = {"t1": pu.Mesh.uniform(3, 10), "t2": pu.Mesh([0, 0.3, 1], [10, 12])}  # errors ~1e-12
    pyo.TransformationFactory("pyomo_ucav.lgr").apply_to(m, mesh=meshes)
    res = pu.solve(m, options={"tol": 1e-12})
    assert res.ok
    lam = estimate_costates(m)
    assert set(lam) == {"t1", "t2"}
    assert set(lam["t1"]) == {"x1"} and set(lam["t2"]) == {"x2"}
    for name, a in (("1", 1.0), ("2", -1.0)):
        s, est = lam["t" + name]["x" + name]
        grid = pu.get_grid(m.component("t" + name))
        # LGR: every collocation point (each interval's left end) plus t_f, i.e. all nodes
        np.testing.assert_allclose(s, grid.points, atol=1e-15)
        x = res.trajectories["t" + name].evaluate("x" + name, s)
        expect = riccati(T, c, a)(s * T) * x  # normalised time s = t / T: the same lambda
        np.testing.assert_allclose(est, expect, rtol=1e-9, atol=1e-10)
        assert est[-1] == pytest.approx(c * x[-1], rel=1e-9)  # transversality lambda(T) = c x(T)
        assert est[0] > 0.1  # a real, non-trivial value


def bryson_denham_costates(t):
    """Analytic (lambda_x, lambda_v) of Bryson-Denham for l = 1/9 away from the junctions.

    u = -6 (1 - 3t) on [0, 1/3], 0 on [1/3, 2/3], -6 (3t - 2) on [2/3, 1]; H_u = 0 gives
    lambda_v = -u and lambda_v' = -lambda_x gives lambda_x (lambda_v = 0 on the arc x = l)."""
    t = np.asarray(t)
    first, last = t < 1.0 / 3.0, t > 2.0 / 3.0
    lam_x = np.where(first, 18.0, np.where(last, -18.0, 0.0))
    lam_v = np.where(first, 6.0 * (1 - 3 * t), np.where(last, 6.0 * (3 * t - 2), 0.0))
    return lam_x, lam_v


@requires_cyipopt
@pytest.mark.parametrize("scheme", ["LGR", "LGR-flipped"])
@pytest.mark.parametrize("indexed", [False, True], ids=["named", "indexed"])
def test_bryson_denham_costates_are_the_analytic_ones(scheme, indexed):
    """With breakpoints at the junctions t = 1/3 and 2/3 the solution is polynomial on
    every interval, so the estimates hit the analytic costates at every point off the
    junctions (where the path multiplier's atoms sit). Keys are the states' names,
    ``'s[1]'``, ``'s[2]'`` for an indexed state. LGR estimates at t_0 and t_f; the flipped
    scheme collocates t_f but not t_0, so it has no estimate there."""
    build, keys = (bryson_denham_indexed, ("s[1]", "s[2]")) if indexed else (BD.build, ("x", "v"))
    mesh = pu.Mesh([0.0, 1.0 / 3.0, 2.0 / 3.0, 1.0], [4, 4, 4])
    m = discretised(build, mesh, scheme=scheme)
    if not indexed:
        BD.initialize(m)
    assert pu.solve(m, options={"tol": 1e-12}).ok
    lam = estimate_costates(m)["t"]
    assert set(lam) == set(keys)
    (tx, lx), (tv, lv) = lam[keys[0]], lam[keys[1]]
    np.testing.assert_array_equal(tx, tv)
    nodes = pu.get_grid(m.t).points
    np.testing.assert_allclose(tx, nodes if scheme == "LGR" else nodes[1:], atol=1e-15)
    exact_x, exact_v = bryson_denham_costates(tx)
    away = np.min(np.abs(tx[:, None] - [1.0 / 3.0, 2.0 / 3.0]), axis=1) > 1e-9
    assert away.sum() == len(tx) - 2
    np.testing.assert_allclose(lx[away], exact_x[away], atol=1e-4)
    np.testing.assert_allclose(lv[away], exact_v[away], atol=1e-4)
    assert lx[-1] == pytest.approx(-18.0, abs=1e-4) and lv[-1] == pytest.approx(6.0, abs=1e-4)


def test_square_solve_is_the_same_dense_and_sparse_and_nan_when_singular(monkeypatch):
    import scipy.sparse as sp

    from pyomo_ucav import costate

    rng = np.random.default_rng(3)
    a = sp.random(60, 60, density=0.1, random_state=4, format="csc") + sp.eye(60) * 5.0
    rhs = rng.standard_normal(60)
    dense = costate._solve_square(a, rhs)
    monkeypatch.setattr(costate, "DENSE_BELOW", 0)
    sparse = costate._solve_square(a, rhs)
    np.testing.assert_allclose(a @ dense, rhs, atol=1e-12)
    np.testing.assert_allclose(dense, sparse, atol=1e-12)
    singular = sp.csc_matrix(np.diag([1.0, 0.0, 2.0]))
    assert np.isnan(costate._solve_square(singular, np.ones(3))).all()
    monkeypatch.setattr(costate, "DENSE_BELOW", 400)
    assert np.isnan(costate._solve_square(singular, np.ones(3))).all()
