"""Helpers shared by the benchmark modules (not part of their public interface)."""

from pyomo.dae import DerivativeVar, Integral
from pyomo.environ import Constraint, Var, value


def lerp(a, b, s):
    """Linear interpolation between ``a`` (s = 0) and ``b`` (s = 1)."""
    return a + (b - a) * s


def set_derivatives(m, rhs):
    """Set each ``m.d<x>dt[t]`` to the ODE right-hand side ``rhs(m, t)[x]`` at the current guess.

    Only points that exist in the DerivativeVar are touched, so this works after
    ``dae.collocation`` and after ``pyomo_ucav.lgr`` alike.
    """
    for t in m.t:
        for name, expr in rhs(m, t).items():
            dvar = getattr(m, "d%sdt" % name)
            if t in dvar:
                dvar[t].set_value(value(expr))


#: the cost forms of a problem with a running cost (``build(cost=...)``)
COST_FORMS = ("lagrange", "mayer")


def add_cost(m, running_cost, cost="lagrange"):
    r"""The running cost of ``m`` as a Lagrange term or a Mayer state; returns the cost term.

    ``'lagrange'``: ``m.J = Integral(m.t, rule=running_cost)``, which the discretiser turns
    into its quadrature. ``'mayer'``: the same cost as an extra state, a Bolza problem's
    Lagrange term in Mayer form (the quadrature states of ``../shared/reference/ucav_model.md``
    §5): ``m.cost`` with ``m.dcostdt == running_cost`` (``m.ode_cost``) and ``m.cost[0]``
    fixed to 0, so the cost is ``m.cost[1]``. On one LGR mesh both give the same NLP optimum
    (the LGR weights integrate the cost polynomial's derivative exactly).
    """
    if cost == "lagrange":
        m.J = Integral(m.t, wrt=m.t, rule=running_cost)
        return m.J
    if cost != "mayer":
        raise ValueError("cost must be one of %s, got %r" % (", ".join(COST_FORMS), cost))
    m.cost = Var(m.t)
    m.dcostdt = DerivativeVar(m.cost, wrt=m.t)
    m.ode_cost = Constraint(m.t, rule=lambda m, t: m.dcostdt[t] == running_cost(m, t))
    m.cost[m.t.first()].fix(0.0)
    return m.cost[m.t.last()]


def initialize_cost(m, running_cost, derivatives=True):
    """Set a Mayer cost state (:func:`add_cost`) consistently with the current guess: ``m.cost``
    the cumulative trapezoidal integral of ``running_cost`` over the points of ``m.t``,
    ``m.dcostdt`` the integrand itself (with ``derivatives``). No-op for a Lagrange cost."""
    if m.component("ode_cost") is None:
        return
    times = sorted(m.t)
    rates = [value(running_cost(m, t)) for t in times]
    total = 0.0
    for i, t in enumerate(times):
        if i:
            total += 0.5 * (rates[i] + rates[i - 1]) * (t - times[i - 1])
        if not m.cost[t].fixed:
            m.cost[t].set_value(total)
        if derivatives and t in m.dcostdt:
            m.dcostdt[t].set_value(rates[i])
