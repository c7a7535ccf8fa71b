r"""Scalar linear-quadratic problem with a terminal cost and a closed-form solution.

.. math::

    \min J = \tfrac12 c\, x(T)^2 + \tfrac12 \int_0^T (x^2 + u^2)\, dt
    \quad\text{s.t.}\quad \dot x = u,\quad x(0) = x_0,

with defaults T = 1, c = 2, x_0 = 1 (``algorithms.md`` §2.1).

**Solution.** Pontryagin with :math:`H = \tfrac12(x^2 + u^2) + \lambda u` gives
:math:`H_u = u + \lambda = 0 \Rightarrow u = -\lambda`, :math:`\dot\lambda = -H_x = -x`,
:math:`\lambda(T) = \partial_x \tfrac12 c x^2 = c\,x(T)`. Hence :math:`\ddot x = x` and

.. math::

    \lambda(t) = x_0\,[a \sinh(T - t) + b \cosh(T - t)],\qquad
    x(t) = x_0\,[a \cosh(T - t) + b \sinh(T - t)],\qquad u(t) = -\lambda(t),

    a = 1/(\cosh T + c \sinh T),\quad b = c\,a,

(check: :math:`\dot x = -x_0[a\sinh + b\cosh] = -\lambda = u`,
:math:`x(0) = x_0 a(\cosh T + c\sinh T) = x_0`, :math:`\lambda(T) = x_0 b = c\,x(T)`),
and :math:`J^* = \tfrac12 x_0 \lambda(0)` (Riccati: λ = P x),
i.e. **J* = 0.547242974874044** and λ(T) = 0.5136788804898 for the defaults.

**Costate sign convention:** λ is the Pontryagin costate of :math:`H = L + \lambda^T f`
(minimum principle, :math:`\dot\lambda = -H_x`, λ(T) = ∂Φ/∂x(T)); here λ > 0 and u = −λ.
For its estimate from NLP multipliers see ``algorithms.md`` §2.1 (defect ``(h/2) F − D X``,
Lagrangian ``J + Λᵀ g``: λ_i = Λ_i / w_i). With ``dae.collocation`` (LAGRANGE-RADAU), a
Radau-quadrature cost and cyipopt's duals it is λ(t_i) = −dual(ode_x[t_i]) / (h_k w_j)
(checked in ``tests/models/test_benchmarks_dae.py``).

Model: dimensionless, fixed final time ``m.tf = T`` (a fixed Var), normalised time
``t = time / T``; Lagrange cost ``m.J`` (rule :func:`running_cost`), ``m.obj = Φ + m.J``, or
with ``build(cost='mayer')`` the state ``m.cost`` and ``m.obj = Φ + m.cost[1]``.
"""

import numpy as np
from pyomo.dae import ContinuousSet, DerivativeVar
from pyomo.environ import ConcreteModel, Constraint, Objective, Param, Var

from ._common import add_cost, initialize_cost, set_derivatives

__all__ = ["build", "initialize", "running_cost", "analytic", "optimum", "REFERENCE"]


def _ab(T, c):
    a = 1.0 / (np.cosh(T) + c * np.sinh(T))
    return a, c * a


def analytic(t, T=1.0, c=2.0, x0=1.0):
    """Optimal ``x``, ``u`` and Pontryagin ``costate`` at real times ``t`` (numpy arrays)."""
    a, b = _ab(T, c)
    s = T - np.asarray(t, dtype=float)
    lam = x0 * (a * np.sinh(s) + b * np.cosh(s))
    return {"x": x0 * (a * np.cosh(s) + b * np.sinh(s)), "u": -lam, "costate": lam}


def optimum(T=1.0, c=2.0, x0=1.0):
    """J* = x0 lambda(0) / 2."""
    return float(0.5 * x0 * analytic(0.0, T, c, x0)["costate"])


REFERENCE = {
    "objective": optimum(),
    "rtol": 1e-8,
    "source": "closed form (Pontryagin/Riccati), algorithms.md §2.1",
    "notes": "analytic(t) gives x, u and the costate; lambda(T) = c x(T) = 0.5136788804898",
}


def _rhs(m, t):
    return {"x": m.tf * m.u[t]}


def running_cost(m, t):
    """Integrand of ``m.J`` in normalised time: tf (x^2 + u^2) / 2."""
    return 0.5 * m.tf * (m.x[t] ** 2 + m.u[t] ** 2)


def build(T=1.0, c=2.0, x0=1.0, cost="lagrange"):
    """Undiscretised LQ model on normalised time with ``m.tf = T`` fixed.

    ``cost``: ``'lagrange'`` (``m.J``) or ``'mayer'`` (the running cost as the state
    ``m.cost``, objective ``Φ + m.cost[1]``; :func:`models.benchmarks._common.add_cost`).
    """
    m = ConcreteModel(name="linear_quadratic")
    m.t = ContinuousSet(bounds=(0.0, 1.0))
    m.tf = Var(initialize=T)
    m.tf.fix()
    m.c = Param(initialize=c)
    m.x0 = Param(initialize=x0)

    m.x = Var(m.t)
    m.u = Var(m.t)
    m.dxdt = DerivativeVar(m.x, wrt=m.t)
    m.ode_x = Constraint(m.t, rule=lambda m, t: m.dxdt[t] == _rhs(m, t)["x"])
    m.x[0].fix(x0)

    m.obj = Objective(expr=0.5 * m.c * m.x[1] ** 2 + add_cost(m, running_cost, cost))
    return m


def initialize(m, derivatives=True):
    """x from x0 linearly to 0, u = -x0/T (the slope of that line); a Mayer cost state is
    the cumulative integral of its running cost.

    ``derivatives``: also the derivative variables' start values (the right-hand sides at the
    guess); a solve that eliminates them (``pyomo_ucav.solve`` with cyipopt, the default) never
    reads them, so it may pass False.
    """
    x0, T = m.x0.value, m.tf.value
    for t in m.t:
        m.x[t].set_value(x0 * (1.0 - t))
        m.u[t].set_value(-x0 / T)
    if derivatives:
        set_derivatives(m, _rhs)
    initialize_cost(m, running_cost, derivatives)
