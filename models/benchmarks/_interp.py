r"""Closed-form, twice-differentiable interpolants that accept Pyomo expressions.

Both classes evaluate with plain ``+ - * **`` so that the same object works on floats,
numpy arrays and Pyomo expressions (IPOPT then gets exact derivatives through ASL).

* :class:`SmoothSpline`: a 1-D cubic spline written in truncated-power form,
  :math:`s(x) = p_3(x) + \sum_k \bigl(a_k\, u_k|u_k| + b_k |u_k|^3\bigr)`, :math:`u_k = x - x_k`,
  an exact identity for a cubic spline (:math:`b_k` = jump of :math:`s'''` at :math:`x_k` / 12,
  :math:`a_k` = jump of :math:`s''` / 4, zero except at merged double knots).
* :class:`SmoothRBF`: a cubic radial-basis-function interpolant with linear tail,
  :math:`f(x) = c_0 + c^T x + \sum_i w_i (\|x - x_i\|^2 + \delta^2)^{3/2}`, whose
  weights are solved with the regularised kernel, so it interpolates the data exactly.

:math:`|u|` is regularised as :math:`\sqrt{u^2 + \delta^2}`, which makes the expressions
analytic and keeps ASL away from ``0 * inf`` when it differentiates ``pow(u**2, 1.5)`` twice
at a node. The second derivatives stay bounded for any delta, so delta can be small:
the functions are then numerically the C2 spline / RBF (what yapss and GPOPS-II use),
with a third derivative that changes over a width delta at the knots.
For ``delta -> 0`` they are scipy's ``CubicSpline`` and ``RBFInterpolator(kernel='cubic')``.
"""

import numpy as np
from numpy.polynomial import Polynomial
from scipy.interpolate import CubicSpline

__all__ = ["SmoothSpline", "SmoothRBF"]


class SmoothSpline:
    """Smooth closed form of ``scipy.interpolate.CubicSpline(x, y, bc_type)``.

    Breakpoints closer than ``merge`` (such as double knots 1e-5 apart that pin a slope)
    are merged into one knot at which s'' may jump too. This limit form drops only the
    O(spacing) jumps of value and slope, and avoids the huge cancelling coefficients
    (up to 7e5) that the tiny interval would otherwise contribute.
    """

    def __init__(self, x, y, delta=1e-4, bc_type="not-a-knot", merge=1e-4):
        spline = CubicSpline(np.asarray(x, float), np.asarray(y, float), bc_type=bc_type)
        self.spline = spline
        bp, c = spline.x, spline.c  # c[j, i]: coefficient of (x - bp[i])**(3 - j) on piece i
        pieces = [sum(c[j, i] * Polynomial([-bp[i], 1.0]) ** (3 - j) for j in range(4)) for i in range(len(bp) - 1)]
        poly, self.terms = pieces[0], []
        i = 1
        while i < len(bp) - 1:  # interior breakpoints, grouped when closer than merge
            j = i
            while j + 1 < len(bp) - 1 and bp[j + 1] - bp[j] < merge:
                j += 1
            left, right, xk = pieces[i - 1], pieces[j], 0.5 * (bp[i] + bp[j])
            d2 = right.deriv(2)(xk) - left.deriv(2)(xk)
            d3 = right.deriv(3)(xk) - left.deriv(3)(xk)
            # d2/2 u_+^2 + d3/6 u_+^3, with u_+^2 = (u^2 + u|u|)/2 and u_+^3 = (u^3 + |u|^3)/2
            u = Polynomial([-xk, 1.0])
            poly = poly + d2 / 4.0 * u**2 + d3 / 12.0 * u**3
            self.terms.append((xk, d2 / 4.0 if j > i else 0.0, d3 / 12.0))
            i = j + 1
        self.poly = np.pad(poly.coef, (0, 4 - len(poly.coef)))
        self.delta2 = float(delta) ** 2

    def __call__(self, x):
        a = self.poly
        out = a[0] + x * (a[1] + x * (a[2] + x * a[3]))
        for xk, c2, c3 in self.terms:
            u = x - xk
            root = (u**2 + self.delta2) ** 0.5
            if c2:
                out = out + c2 * u * root
            out = out + c3 * root**3
        return out


class SmoothRBF:
    """Cubic RBF interpolant of scattered data ``values`` at ``nodes`` (n x d)."""

    def __init__(self, nodes, values, delta=1e-4):
        nodes = np.atleast_2d(np.asarray(nodes, float))
        n, d = nodes.shape
        r2 = ((nodes[:, None, :] - nodes[None, :, :]) ** 2).sum(axis=-1)
        tail = np.hstack([np.ones((n, 1)), nodes])
        lhs = np.block([[(r2 + delta**2) ** 1.5, tail], [tail.T, np.zeros((d + 1, d + 1))]])
        sol = np.linalg.solve(lhs, np.concatenate([np.asarray(values, float), np.zeros(d + 1)]))
        self.nodes, self.weights, self.tail = nodes, sol[:n], sol[n:]
        self.delta2 = float(delta) ** 2

    def __call__(self, *x):
        out = self.tail[0] + sum(ck * xk for ck, xk in zip(self.tail[1:], x))
        for node, w in zip(self.nodes, self.weights):
            r2 = sum((xk - nk) ** 2 for xk, nk in zip(x, node))
            out = out + w * (r2 + self.delta2) ** 1.5
        return out
