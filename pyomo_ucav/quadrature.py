"""Legendre-Gauss-Radau numerics on the reference interval [-1, 1] (no Pyomo inside).

The paper's orientation (eqs 26-33): the N collocation points
``tau_1 = -1 < tau_2 < ... < tau_N < 1`` are the roots of ``P_{N-1} + P_N``;
the non-collocated support point is ``tau_{N+1} = +1``.

* nodes: interior roots are the Gauss-Jacobi roots of ``P^{(0,1)}_{N-1}``
  (Golub-Welsch: eigenvalues of the Jacobi matrix, :func:`jacobi_matrix`), never
  monomial roots, polished by Newton's method in 40-digit decimal to the correctly
  rounded roots (:func:`_radau_newton`); numpy only, so importing the engine does not
  load ``scipy.special`` (0.05 s of every process, issue 9);
* weights (eq 33): ``w_1 = 2/N**2``, ``w_i = (1 - tau_i) / (N**2 P_{N-1}(tau_i)**2)``;
* differentiation matrix D (eq 29), ``N x (N+1)``, from barycentric weights;
* integration matrix ``A = D[:, 1:]^{-1}`` (integral form, ``X_{2..N+1} = X_1 + A F``);
* barycentric Lagrange interpolation and differentiation at arbitrary points.

Every function is memoised on the degree and returns fresh copies, so callers
may modify the arrays they get.
"""

from __future__ import annotations

import decimal
import functools

import numpy as np
from numpy.polynomial import legendre

__all__ = [
    "lgr_nodes",
    "lgr_weights",
    "lgr_support",
    "barycentric_weights",
    "differentiation_matrix",
    "integration_matrix",
    "interpolation_matrix",
    "interpolation_derivative_matrix",
]


def _copying(fn):
    """Memoise ``fn`` on its arguments and return copies of the cached arrays."""
    cached = functools.lru_cache(maxsize=None)(fn)

    @functools.wraps(fn)
    def wrapper(*args):
        out = cached(*args)
        return tuple(a.copy() for a in out) if isinstance(out, tuple) else out.copy()

    wrapper.cache_clear = cached.cache_clear
    return wrapper


def _check_degree(n: int) -> int:
    if int(n) != n or n < 1:
        raise ValueError("LGR degree must be a positive integer, got %r" % (n,))
    return int(n)


def jacobi_matrix(n: int, alpha: float, beta: float) -> np.ndarray:
    """The symmetric tridiagonal ``n x n`` Jacobi matrix of the orthonormal Jacobi
    polynomials ``P^{(alpha, beta)}``; its eigenvalues are the roots of
    ``P^{(alpha, beta)}_n`` (Golub & Welsch 1969, Math. Comp. 23: 221-230; the
    three-term recurrence of Abramowitz & Stegun 22.7.1 made monic).
    ``alpha + beta != 0`` is assumed for the ``k = 0`` diagonal."""
    k = np.arange(n, dtype=float)
    s = 2.0 * k + alpha + beta
    diag = (beta**2 - alpha**2) / (s * (s + 2.0))
    k = k[1:]
    s = s[1:]
    off = np.sqrt(4.0 * k * (k + alpha) * (k + beta) * (k + alpha + beta) / (s**2 * (s + 1.0) * (s - 1.0)))
    return np.diag(diag) + np.diag(off, 1) + np.diag(off, -1)


@_copying
def lgr_nodes(n: int) -> np.ndarray:
    """The ``n`` LGR collocation points on [-1, 1), ``tau_1 = -1`` included (eq 26)."""
    n = _check_degree(n)
    if n == 1:
        return np.array([-1.0])
    interior = np.sort(np.linalg.eigvalsh(jacobi_matrix(n - 1, 0.0, 1.0)))  # roots of P^{(0,1)}_{n-1}
    return np.concatenate(([-1.0], _radau_newton(interior, n)))


#: Newton steps of :func:`_radau_newton`: the eigenvalues are within a few ulps, so one
#: step already gives the correctly rounded roots of every tested degree (2-40, 50, 60);
#: the second squares the error again, a margin for the untested degrees
NEWTON_STEPS = 2

#: decimal digits of :func:`_radau_newton`'s arithmetic (a double needs 17)
NEWTON_DIGITS = 40


def _radau_newton(x, n: int) -> np.ndarray:
    """Newton's method on ``P_{n-1} + P_n`` from ``x``, in 40-digit ``decimal``.

    ``P_k`` and ``P_k'`` come from the three-term recurrence (Abramowitz & Stegun
    22.7.10, and its derivative); ``float(Decimal)`` rounds correctly, so the nodes
    are the correctly rounded roots: equal to the 50-digit mpmath roots for every
    degree 2-40, 50 and 60 (``tests/data/lgr_nodes_exact.json``). The eigenvalues
    alone, or a Newton step in double, leave about one node in seven one ulp off,
    and that is enough to change an ill-conditioned solve: the third mesh of the
    minimum time to climb took 58, 156 or 137 IPOPT iterations from nodes one ulp
    apart (stop 25).

    Not ``np.longdouble``: its x87 arithmetic follows the FPU's precision control,
    which an AMPL solver library sets to 53 bits when it loads an NL file, so the
    nodes of a degree first used after a solve came out one ulp apart from the
    same degree's nodes before it (stop 26). ``decimal`` is software arithmetic.
    About 2 n**2 decimal operations per degree (0.5 ms for n = 8, 12 ms for n = 60), memoised."""
    with decimal.localcontext() as ctx:
        ctx.prec = NEWTON_DIGITS
        one = decimal.Decimal(1)
        out = []
        for x0 in np.asarray(x, dtype=float):
            t = decimal.Decimal(float(x0))
            for _ in range(NEWTON_STEPS):
                p_prev, p = one, t  # P_0, P_1
                d_prev, d = decimal.Decimal(0), one
                for k in range(1, n):
                    p_next = ((2 * k + 1) * t * p - k * p_prev) / (k + 1)
                    d_next = ((2 * k + 1) * (p + t * d) - k * d_prev) / (k + 1)
                    p_prev, p, d_prev, d = p, p_next, d, d_next
                t = t - (p_prev + p) / (d_prev + d)  # P_{n-1} + P_n over its derivative
            out.append(float(t))
    return np.array(out)


@_copying
def lgr_weights(n: int) -> np.ndarray:
    """LGR quadrature weights (eq 33), exact for polynomials of degree <= 2n - 2."""
    n = _check_degree(n)
    tau = lgr_nodes(n)
    p = legendre.legval(tau, np.eye(n)[n - 1])  # P_{n-1}(tau)
    w = (1.0 - tau) / (n**2 * p**2)
    w[0] = 2.0 / n**2
    return w


@_copying
def lgr_support(n: int) -> np.ndarray:
    """The ``n + 1`` support points of the state polynomial: nodes and +1 (eq 26)."""
    return np.append(lgr_nodes(n), 1.0)


def _bary(points: np.ndarray) -> np.ndarray:
    diff = points[:, None] - points[None, :]
    np.fill_diagonal(diff, 1.0)
    # scale to avoid overflow for large n; the common factor cancels
    b = 1.0 / np.prod(diff * (4.0 / (points.max() - points.min())), axis=1)
    return b / np.abs(b).max()


@_copying
def barycentric_weights(n: int) -> np.ndarray:
    """Barycentric weights of the ``n + 1`` support points of degree ``n``."""
    return _bary(lgr_support(_check_degree(n)))


def _diff_matrix(points: np.ndarray, b: np.ndarray) -> np.ndarray:
    diff = points[:, None] - points[None, :]
    np.fill_diagonal(diff, 1.0)
    d = (b[None, :] / b[:, None]) / diff
    np.fill_diagonal(d, 0.0)
    np.fill_diagonal(d, -d.sum(axis=1))  # negative-sum trick
    return d


@_copying
def differentiation_matrix(n: int) -> np.ndarray:
    """Radau pseudospectral differentiation matrix ``D`` (eq 29), ``n x (n+1)``.

    ``D[i, j] = dL_j/dtau(tau_i)`` for the Lagrange basis on the ``n + 1``
    support points, evaluated at the ``n`` collocation points.
    """
    n = _check_degree(n)
    return _diff_matrix(lgr_support(n), barycentric_weights(n))[:n, :]


@_copying
def integration_matrix(n: int) -> np.ndarray:
    """Integration matrix ``A = D[:, 1:]^{-1}`` (``n x n``).

    ``X_{2..n+1} = X_1 + A F`` for the integral form of the collocation; its
    last row equals the quadrature weights.
    """
    return np.linalg.inv(differentiation_matrix(n)[:, 1:])


def interpolation_matrix(points, tau, weights=None) -> np.ndarray:
    """Barycentric Lagrange interpolation matrix from ``points`` to ``tau``.

    ``L[i, j] = L_j(tau_i)``; ``L @ values`` evaluates the interpolant.
    Points of ``tau`` that coincide with a support point get an exact row.
    """
    points = np.asarray(points, dtype=float)
    tau = np.atleast_1d(np.asarray(tau, dtype=float))
    b = _bary(points) if weights is None else np.asarray(weights, dtype=float)
    diff = tau[:, None] - points[None, :]
    exact = diff == 0.0
    diff[exact] = 1.0
    terms = b[None, :] / diff
    mat = terms / terms.sum(axis=1, keepdims=True)
    rows = exact.any(axis=1)
    mat[rows] = exact[rows].astype(float)
    return mat


def interpolation_derivative_matrix(points, tau, weights=None) -> np.ndarray:
    """Matrix of ``dL_j/dtau`` at ``tau`` for the Lagrange basis on ``points``."""
    points = np.asarray(points, dtype=float)
    tau = np.atleast_1d(np.asarray(tau, dtype=float))
    b = _bary(points) if weights is None else np.asarray(weights, dtype=float)
    dsup = _diff_matrix(points, b)  # derivatives at the support points
    # derivative of the interpolant = interpolant of the derivative values
    # (exact: the derivative of a degree-n polynomial has degree n - 1 <= n)
    return interpolation_matrix(points, tau, b) @ dsup
