r"""Brachistochrone, yapss version: fastest slide from rest to the vertical line x = x_f.

.. math::

    \min t_f \quad\text{s.t.}\quad
    \dot x = v\cos u,\quad \dot y = v\sin u,\quad \dot v = g \sin u,\quad 0 \le u \le \pi/2,

    x(0) = y(0) = v(0) = 0,\quad x(t_f) = x_f,\quad y(t_f)\ \text{free}

(``y`` points down, ``u`` is the angle of the path below the horizontal). The optimal path is
the cycloid that ends horizontally, with :math:`y_f = 2x_f/\pi` and
:math:`t_f^* = \sqrt{\pi x_f / g}` = **0.312480130708665 s** for x_f = 1 ft, g = 32.174 ft/s²
(yapss ``J``, tol 1e-8; ``algorithms.md`` §3.4).

Units: ft, ft/s, s, rad. Time is normalised, ``t = time / tf``, with ``m.tf`` a free Var.
"""

import math

from pyomo.dae import ContinuousSet, DerivativeVar
from pyomo.environ import ConcreteModel, Constraint, Objective, Param, Var, cos, sin

from ._common import set_derivatives

__all__ = ["build", "initialize", "optimum", "REFERENCE"]


def optimum(g=32.174, xf=1.0):
    """Analytic minimum time sqrt(pi xf / g) (cycloid with horizontal end)."""
    return math.sqrt(math.pi * xf / g)


REFERENCE = {
    "objective": optimum(),
    "rtol": 1e-8,
    "source": "yapss brachistochrone J = sqrt(pi/g) = 0.312480130708665 (algorithms.md §3.4)",
    "notes": "smooth solution (u linear in time); spectral accuracy is expected",
}


def _rhs(m, t):
    return {"x": m.tf * m.v[t] * cos(m.u[t]), "y": m.tf * m.v[t] * sin(m.u[t]), "v": m.tf * m.g * sin(m.u[t])}


def build(g=32.174, xf=1.0):
    """Undiscretised brachistochrone; ``m.obj`` is the final time in s."""
    m = ConcreteModel(name="brachistochrone")
    m.t = ContinuousSet(bounds=(0.0, 1.0))
    m.g = Param(initialize=g)
    m.xf = Param(initialize=xf)
    m.tf = Var(bounds=(1e-3 * optimum(g, xf), 100.0 * optimum(g, xf)), initialize=optimum(g, xf))

    m.x = Var(m.t)
    m.y = Var(m.t)
    m.v = Var(m.t)
    m.u = Var(m.t, bounds=(0.0, math.pi / 2))
    for name in ("x", "y", "v"):
        m.add_component("d%sdt" % name, DerivativeVar(getattr(m, name), wrt=m.t))
    m.ode_x = Constraint(m.t, rule=lambda m, t: m.dxdt[t] == _rhs(m, t)["x"])
    m.ode_y = Constraint(m.t, rule=lambda m, t: m.dydt[t] == _rhs(m, t)["y"])
    m.ode_v = Constraint(m.t, rule=lambda m, t: m.dvdt[t] == _rhs(m, t)["v"])

    for var in (m.x, m.y, m.v):
        var[0].fix(0.0)
    m.x_final = Constraint(expr=m.x[1] == m.xf)

    m.obj = Objective(expr=m.tf)
    return m


def initialize(m, derivatives=True):
    """Straight line to (x_f, 2 x_f/pi), v from energy, u from pi/2 to 0.

    ``tf`` is the time of the straight slide along that line.

    ``derivatives``: also the derivative variables' start values (the right-hand sides at the
    guess); a solve that eliminates them (``pyomo_ucav.solve`` with cyipopt, the default) never
    reads them, so it may pass False.
    """
    xf, g = m.xf.value, m.g.value
    yf = 2.0 * xf / math.pi
    for t in m.t:
        m.x[t].set_value(xf * t)
        m.y[t].set_value(yf * t)
        m.v[t].set_value(math.sqrt(2.0 * g * yf * t))
        m.u[t].set_value(0.5 * math.pi * (1.0 - t))
    length = math.hypot(xf, yf)
    m.tf.set_value(math.sqrt(2.0 * length**2 / (g * yf)))
    if derivatives:
        set_derivatives(m, _rhs)
