r"""Bryson-Denham problem: a double integrator with a state inequality constraint.

.. math::

    \min J = \tfrac12 \int_0^1 u^2 \, dt
    \quad\text{s.t.}\quad \dot x = v,\ \dot v = u,\quad x \le \ell,

    x(0) = x(1) = 0,\quad v(0) = 1,\quad v(1) = -1.

For :math:`\ell \le 1/6` the state constraint is active on :math:`[3\ell, 1 - 3\ell]`
and :math:`J^* = 4/(9\ell)`, i.e. **J* = 4** for the default :math:`\ell = 1/9`
(Bryson & Ho 1975, §3.11; PSOPT reports 3.999539). Source: ``algorithms.md`` §3.4.

Model: dimensionless; the final time is fixed, ``m.tf = 1`` (a fixed Var), and the
time is the normalised ``t in [0, 1]``, so every right-hand side carries ``m.tf``.
Components: states ``x, v``, control ``u``, path constraint ``x_max``,
Lagrange cost ``m.J`` (rule :func:`running_cost`), objective ``m.obj = m.J``; with
``build(cost='mayer')`` the cost is the state ``m.cost`` and ``m.obj = m.cost[1]``.
"""

from pyomo.dae import ContinuousSet, DerivativeVar
from pyomo.environ import ConcreteModel, Constraint, Objective, Param, Var

from ._common import add_cost, initialize_cost, set_derivatives

__all__ = ["build", "initialize", "running_cost", "optimum", "REFERENCE"]


def optimum(ell=1.0 / 9.0):
    """Analytic optimal cost J* = 4/(9 ell), valid for ell <= 1/6."""
    if not 0 < ell <= 1.0 / 6.0:
        raise ValueError("J* = 4/(9 ell) holds for 0 < ell <= 1/6 only")
    return 4.0 / (9.0 * ell)


REFERENCE = {
    "objective": optimum(),
    "rtol": 1e-4,
    "source": "Bryson & Ho 1975 §3.11, J* = 4/(9 l) (algorithms.md §3.4; PSOPT run 3.999539)",
    "notes": "x = l on [1/3, 2/3]; u is continuous with corners at t = 1/3 and 2/3, so "
    "meshes with breakpoints there converge much faster (8e-8 with "
    "dae.collocation nfe=30, ncp=3)",
}


def _rhs(m, t):
    return {"x": m.tf * m.v[t], "v": m.tf * m.u[t]}


def running_cost(m, t):
    """Integrand of ``m.J`` in normalised time: tf * u^2 / 2."""
    return 0.5 * m.tf * m.u[t] ** 2


def build(ell=1.0 / 9.0, cost="lagrange"):
    """Undiscretised Bryson-Denham model with state bound ``x <= ell``.

    ``cost``: ``'lagrange'`` (``m.J``) or ``'mayer'`` (the state ``m.cost``, objective
    ``m.cost[1]``; :func:`models.benchmarks._common.add_cost`).
    """
    m = ConcreteModel(name="bryson_denham")
    m.t = ContinuousSet(bounds=(0.0, 1.0))
    m.tf = Var(initialize=1.0)
    m.tf.fix()
    m.ell = Param(initialize=ell)

    m.x = Var(m.t)
    m.v = Var(m.t)
    m.u = Var(m.t)
    m.dxdt = DerivativeVar(m.x, wrt=m.t)
    m.dvdt = DerivativeVar(m.v, wrt=m.t)
    m.ode_x = Constraint(m.t, rule=lambda m, t: m.dxdt[t] == _rhs(m, t)["x"])
    m.ode_v = Constraint(m.t, rule=lambda m, t: m.dvdt[t] == _rhs(m, t)["v"])

    # path constraint; at t = 0 and 1 it is implied by the boundary conditions
    m.x_max = Constraint(m.t, rule=lambda m, t: m.x[t] <= m.ell)

    m.x[0].fix(0.0)
    m.v[0].fix(1.0)
    m.x_final = Constraint(expr=m.x[1] == 0.0)
    m.v_final = Constraint(expr=m.v[1] == -1.0)

    m.obj = Objective(expr=add_cost(m, running_cost, cost))
    return m


def initialize(m, derivatives=True):
    """Unconstrained optimum x = t(1 - t), v = 1 - 2t, u = -2, with x clipped at ell (a Mayer
    cost state: the integral of its running cost, 2t).

    ``derivatives``: also the derivative variables' start values (the right-hand sides at the
    guess); a solve that eliminates them (``pyomo_ucav.solve`` with cyipopt, the default) never
    reads them, so it may pass False.
    """
    ell = m.ell.value
    for t in m.t:
        m.x[t].set_value(min(t * (1.0 - t), ell))
        m.v[t].set_value(1.0 - 2.0 * t)
        m.u[t].set_value(-2.0)
    if derivatives:
        set_derivatives(m, _rhs)
    initialize_cost(m, running_cost, derivatives)
