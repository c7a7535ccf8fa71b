"""LGR numerics: published tables, polynomial exactness, interpolation identities."""

import numpy as np
import pytest

from pyomo_ucav import quadrature as q

# Published LGR nodes/weights (closed forms for N = 2, 3; 30-digit mpmath roots
# of P_3 + P_4 for N = 4, as tabulated e.g. in Garg et al. 2010)
TABLES = {
    2: ([-1.0, 1.0 / 3.0], [0.5, 1.5]),
    3: ([-1.0, (1 - np.sqrt(6)) / 5, (1 + np.sqrt(6)) / 5], [2 / 9, (16 + np.sqrt(6)) / 18, (16 - np.sqrt(6)) / 18]),
    4: (
        [-1.0, -0.575318923521694112, 0.181066271118530578, 0.822824080974592105],
        [0.125, 0.657688639960119488, 0.776386937686343762, 0.440924422353536751],
    ),
}


@pytest.mark.parametrize("n", sorted(TABLES))
def test_nodes_and_weights_match_published_tables(n):
    nodes, weights = TABLES[n]
    np.testing.assert_allclose(q.lgr_nodes(n), nodes, atol=1e-15)
    np.testing.assert_allclose(q.lgr_weights(n), weights, atol=1e-15)


@pytest.mark.parametrize("n", [1, 2, 3, 5, 8, 13, 21, 34, 45, 60])
def test_quadrature_exact_to_degree_2n_minus_2(n):
    tau, w = q.lgr_nodes(n), q.lgr_weights(n)
    for k in range(2 * n - 1):
        exact = (1 - (-1) ** (k + 1)) / (k + 1)
        assert w @ tau**k == pytest.approx(exact, abs=1e-13)
    # and not beyond: P_{2n-1} (integral 0) is not integrated exactly
    p = np.polynomial.Legendre.basis(2 * n - 1)
    assert abs(w @ p(tau)) > 1e-3


@pytest.mark.parametrize("n", [1, 2, 3, 5, 8, 13, 21, 34, 45, 60])
def test_differentiation_matrix_exact_to_degree_n(n):
    s, tau, D = q.lgr_support(n), q.lgr_nodes(n), q.differentiation_matrix(n)
    assert D.shape == (n, n + 1)
    rng = np.random.default_rng(n)
    coef = rng.standard_normal(n + 1)  # a random polynomial of degree n
    p = np.polynomial.Legendre(coef)
    err = np.abs(D @ p(s) - p.deriv()(tau)).max()
    assert err < 1e-13 * n**2 * np.abs(coef).sum()


@pytest.mark.parametrize("alpha,beta", [(0.0, 1.0), (1.0, 0.0), (0.5, 1.5), (2.0, 3.0)])
def test_jacobi_matrix_eigenvalues_are_the_gauss_jacobi_roots(alpha, beta):
    from scipy.special import roots_jacobi  # an independent implementation, test-only

    for n in (1, 2, 7, 30):
        mine = np.sort(np.linalg.eigvalsh(q.jacobi_matrix(n, alpha, beta)))
        np.testing.assert_allclose(mine, np.sort(roots_jacobi(n, alpha, beta)[0]), atol=1e-13)


def _exact_nodes():
    import json
    from pathlib import Path

    table = json.loads((Path(__file__).parent / "data" / "lgr_nodes_exact.json").read_text())["interior_nodes"]
    return {int(n): np.array([float.fromhex(h) for h in hexes]) for n, hexes in table.items()}


def test_nodes_are_the_correctly_rounded_roots():
    """Every interior node is the 50-digit root of P_{n-1} + P_n rounded to double
    (tests/data/lgr_nodes_exact.json, mpmath)."""
    for n, exact in _exact_nodes().items():
        mine = q.lgr_nodes(n)
        assert mine[0] == -1.0 and mine.size == n
        np.testing.assert_array_equal(mine[1:], exact, err_msg="degree %s" % n)


def test_nodes_do_not_depend_on_the_fpu_state_a_solve_leaves():
    """An AMPL solver library sets the x87 precision control to 53 bits when it reads
    an NL file; nodes computed after an IPOPT solve are the same correctly rounded roots
    (they were one ulp off with long-double Newton, stop 26)."""
    pytest.importorskip("cyipopt")
    import pyomo.environ as pe

    m = pe.ConcreteModel()
    m.x = pe.Var(initialize=1.0)
    m.obj = pe.Objective(expr=(m.x - 2.0) ** 2)
    pe.SolverFactory("cyipopt").solve(m)
    exact = _exact_nodes()
    for n in (2, 7, 30, 60):
        interior = np.sort(np.linalg.eigvalsh(q.jacobi_matrix(n - 1, 0.0, 1.0)))
        np.testing.assert_array_equal(q._radau_newton(interior, n), exact[n], err_msg="degree %s" % n)


def test_nodes_accurate_at_high_degree():
    for n in (40, 60, 80):
        tau = q.lgr_nodes(n)
        c = np.zeros(n + 1)
        c[n - 1] = c[n] = 1.0
        assert np.abs(np.polynomial.legendre.legval(tau, c)).max() < 1e-12
        assert np.all(np.diff(tau) > 0) and tau[0] == -1.0 and tau[-1] < 1.0


@pytest.mark.parametrize("n", [3, 10, 30])
def test_integration_matrix_last_row_is_weights(n):
    A = q.integration_matrix(n)
    np.testing.assert_allclose(A[-1], q.lgr_weights(n), atol=1e-13)
    # integral form: X(s_j) - X(-1) = A @ X'(tau) for a degree-n polynomial
    p = np.polynomial.Polynomial(np.arange(1.0, n + 2))
    s, tau = q.lgr_support(n), q.lgr_nodes(n)
    np.testing.assert_allclose(p(s[1:]) - p(-1.0), A @ p.deriv()(tau), rtol=1e-11, atol=1e-11)


def test_interpolation_reproduces_polynomials_and_support_values():
    n = 7
    s = q.lgr_support(n)
    p = np.polynomial.Polynomial([0.3, -1, 2, 0.5, -0.2, 1, 0.1, -0.7])  # degree n
    x = np.linspace(-1, 1, 41)
    L = q.interpolation_matrix(s, x)
    np.testing.assert_allclose(L @ p(s), p(x), atol=1e-12)
    np.testing.assert_allclose(L.sum(axis=1), 1.0, atol=1e-14)  # partition of unity
    np.testing.assert_array_equal(q.interpolation_matrix(s, s), np.eye(n + 1))
    dL = q.interpolation_derivative_matrix(s, x)
    np.testing.assert_allclose(dL @ p(s), p.deriv()(x), atol=1e-10)


def test_memoised_results_are_copies():
    a = q.lgr_nodes(5)
    a[:] = 0.0
    assert q.lgr_nodes(5)[0] == -1.0


def test_bad_degree_is_refused():
    with pytest.raises(ValueError, match="positive integer"):
        q.lgr_nodes(0)
