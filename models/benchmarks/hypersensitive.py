r"""Hyper-sensitive problem (Rao & Mease): long horizon with boundary layers at both ends.

.. math::

    \min J = \tfrac12 \int_0^{t_f} (x^2 + u^2)\, dt
    \quad\text{s.t.}\quad \dot x = -x^3 + u,\quad x(0) = 1,\quad x(t_f) = 1.5,\quad t_f = 10000.

Reference: **J* = 3.36206** (GPOPS-II value in pycollo
``tests/integration/test_hypersensitive_problem.py``, rtol 1e-5; ``algorithms.md`` §3.1);
the t_f → ∞ limit, the sum of the two boundary-layer costs, is 3.3620569. The solution
decays like e^{-t} (the linearisation about x = 0) to x ≈ 0 within ≈ 20 time units of
each end, so J(t_f) equals that limit to double precision for every t_f ≳ 40:
``build(tf=50)`` is the same benchmark on a horizon that needs far less mesh grading
(on the same real-time mesh, t_f = 50 and 10000 give J equal to 1e-9).

Model: dimensionless, fixed ``m.tf`` (a fixed Var), normalised time ``t = time / tf``, so the
ODE reads ``dxdt == tf (-x^3 + u)``; Lagrange cost ``m.J`` (rule :func:`running_cost`), or
with ``build(cost='mayer')`` the state ``m.cost``, ``dcost/dt = running_cost`` (of order
tf = 1e4 in the boundary layers while the cost reaches 3.36), objective ``m.cost[1]``.
:func:`boundary_layer_mesh` gives element boundaries graded towards both ends; pass them as
``build(time_points=...)`` to make them finite-element boundaries for ``dae.collocation``.
"""

import math

from pyomo.dae import ContinuousSet, DerivativeVar
from pyomo.environ import ConcreteModel, Constraint, Objective, Param, Var

from ._common import add_cost, initialize_cost, set_derivatives

__all__ = ["build", "initialize", "running_cost", "boundary_layer_mesh", "REFERENCE"]

REFERENCE = {
    "objective": 3.36206,
    "rtol": 1e-5,
    "source": "pycollo test_hypersensitive_problem.py (GPOPS-II solution), J = 3.36206; "
    "asymptotic 3.3620569 (algorithms.md §3.1)",
    "notes": "valid for x(0) = 1, x(tf) = 1.5 and any tf >~ 40 (boundary layers decouple)",
}


def _rhs(m, t):
    return {"x": m.tf * (-(m.x[t] ** 3) + m.u[t])}


def running_cost(m, t):
    """Integrand of ``m.J`` in normalised time: tf (x^2 + u^2) / 2."""
    return 0.5 * m.tf * (m.x[t] ** 2 + m.u[t] ** 2)


def boundary_layer_mesh(tf=10000.0, first=0.2, ratio=1.2):
    """Normalised element boundaries: lengths ``first * ratio**k`` (in time units) from both ends.

    The defaults give 94 elements for tf = 10000 (the smallest is 2e-5 in normalised time:
    ``dae.collocation`` rounds collocation points to 1e-6 and silently drops coinciding
    ones, so do not go much smaller with it).
    """
    left, h = [0.0], first
    while left[-1] + h < 0.5 * tf:
        left.append(left[-1] + h)
        h *= ratio
    times = left + [0.5 * tf] + [tf - s for s in reversed(left)]
    return [s / tf for s in times]


def build(tf=10000.0, x0=1.0, xf=1.5, time_points=None, cost="lagrange"):
    """Undiscretised hyper-sensitive model; ``time_points`` (in [0, 1]) initialise ``m.t``.

    ``cost``: ``'lagrange'`` (``m.J``) or ``'mayer'`` (the state ``m.cost``, objective
    ``m.cost[1]``; :func:`models.benchmarks._common.add_cost`).
    """
    m = ConcreteModel(name="hypersensitive")
    m.t = ContinuousSet(bounds=(0.0, 1.0), initialize=time_points)
    m.tf = Var(initialize=tf)
    m.tf.fix()
    m.x0, m.xf = Param(initialize=x0), Param(initialize=xf)

    m.x = Var(m.t)
    m.u = Var(m.t)
    m.dxdt = DerivativeVar(m.x, wrt=m.t)
    m.ode_x = Constraint(m.t, rule=lambda m, t: m.dxdt[t] == _rhs(m, t)["x"])
    m.x[0].fix(x0)
    m.x_final = Constraint(expr=m.x[1] == m.xf)

    m.obj = Objective(expr=add_cost(m, running_cost, cost))
    return m


def initialize(m, derivatives=True):
    """Two decoupled boundary layers: x = x0 e^{-s} + xf e^{-(tf - s)}, u = x' + x^3.

    ``s`` is the real time ``t * tf``; a Mayer cost state is the cumulative integral of the
    running cost of this guess.

    ``derivatives``: also the derivative variables' start values (the right-hand sides at the
    guess); a solve that eliminates them (``pyomo_ucav.solve`` with cyipopt, the default) never
    reads them, so it may pass False.
    """
    tf, x0, xf = m.tf.value, m.x0.value, m.xf.value
    for t in m.t:
        s = t * tf
        left, right = x0 * math.exp(-s), xf * math.exp(-(tf - s))
        x = left + right
        m.x[t].set_value(x)
        m.u[t].set_value(-left + right + x**3)
    if derivatives:
        set_derivatives(m, _rhs)
    initialize_cost(m, running_cost, derivatives)
