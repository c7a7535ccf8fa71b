r"""Goddard rocket, COPS normalised version: maximise the final altitude.

.. math::

    \max h(t_f) \quad\text{s.t.}\quad
    \dot h = v,\quad \dot v = \frac{T - D(h, v)}{m} - g(h),\quad \dot m = -\frac{T}{c},

    D = D_c v^2 e^{-h_c (h - h_0)/h_0},\quad g = g_0 (h_0/h)^2,

    0 \le T \le T_{max},\quad v \ge 0,\quad h \ge h_0,\quad m_f \le m \le m_0,\quad m(t_f) = m_f,

    h(0) = h_0 = 1,\ v(0) = 0,\ m(0) = m_0 = 1,\ t_f\ \text{free},

with g_0 = 1, T_c = 3.5, h_c = 500, v_c = 620, m_c = 0.6 and the derived
c = ½√(g_0 h_0), m_f = m_c m_0, D_c = ½ v_c m_0/g_0, T_max = T_c g_0 m_0.

Reference: **h(t_f)* = 1.0128** (OptimalControlProblems.jl ``docs/src/list_of_problems.md``;
JuMP tutorial constants, gist IainNZ/36b966eb59096b7646ba; ``algorithms.md`` §3.3).
The optimal thrust is bang-singular-bang (T_max, singular arc, T = 0); t_f* ≈ 0.199.

Model: dimensionless (all quantities normalised by h_0, m_0, g_0); normalised time
``t = time / tf`` with ``m.tf`` free. Simple bounds are Var bounds; ``m.obj`` maximises ``h[1]``.
"""

import math

from pyomo.dae import ContinuousSet, DerivativeVar
from pyomo.environ import ConcreteModel, Constraint, Expression, Objective, Param, Var, exp, maximize

from ._common import lerp, set_derivatives

__all__ = ["build", "initialize", "REFERENCE"]

REFERENCE = {
    "objective": 1.0128,
    "rtol": 1e-4,
    "source": "OptimalControlProblems.jl list_of_problems.md, h_f = 1.0128 (COPS 3.0 "
    "value 1.01283 unconfirmed; algorithms.md §3.3)",
    "notes": "published to 5 digits only (COPS: 1.01283); the singular arc makes T "
    "oscillate on collocation meshes and h(tf) converge slowly from above "
    "(1.012843 at nfe=100, 1.012838 at nfe=200, ncp=3)",
}


def _rhs(m, t):
    return {
        "h": m.tf * m.v[t],
        "v": m.tf * ((m.thrust[t] - m.drag[t]) / m.mass[t] - m.g0 * (m.h0 / m.h[t]) ** 2),
        "mass": -m.tf * m.thrust[t] / m.c,
    }


def build(h0=1.0, v0=0.0, m0=1.0, g0=1.0, Tc=3.5, hc=500.0, vc=620.0, mc=0.6):
    """Undiscretised COPS Goddard model (constants as in the JuMP tutorial)."""
    m = ConcreteModel(name="goddard")
    m.t = ContinuousSet(bounds=(0.0, 1.0))
    m.h0, m.g0, m.hc = Param(initialize=h0), Param(initialize=g0), Param(initialize=hc)
    m.c = Param(initialize=0.5 * math.sqrt(g0 * h0))
    m.mf = Param(initialize=mc * m0)
    m.Dc = Param(initialize=0.5 * vc * m0 / g0)
    m.m0, m.v0 = Param(initialize=m0), Param(initialize=v0)
    m.tf = Var(bounds=(0.01, 1.0), initialize=0.2)

    m.h = Var(m.t, bounds=(h0, None))
    m.v = Var(m.t, bounds=(0.0, None))
    m.mass = Var(m.t, bounds=(mc * m0, m0))
    m.thrust = Var(m.t, bounds=(0.0, Tc * g0 * m0))
    for name in ("h", "v", "mass"):
        m.add_component("d%sdt" % name, DerivativeVar(getattr(m, name), wrt=m.t))

    m.drag = Expression(m.t, rule=lambda m, t: m.Dc * m.v[t] ** 2 * exp(-m.hc * (m.h[t] - m.h0) / m.h0))
    m.ode_h = Constraint(m.t, rule=lambda m, t: m.dhdt[t] == _rhs(m, t)["h"])
    m.ode_v = Constraint(m.t, rule=lambda m, t: m.dvdt[t] == _rhs(m, t)["v"])
    m.ode_mass = Constraint(m.t, rule=lambda m, t: m.dmassdt[t] == _rhs(m, t)["mass"])

    m.h[0].fix(h0)
    m.v[0].fix(v0)
    m.mass[0].fix(m0)
    m.mass_final = Constraint(expr=m.mass[1] == m.mf)

    m.obj = Objective(expr=m.h[1], sense=maximize)
    return m


def initialize(m, derivatives=True):
    """JuMP tutorial guess: h = h0, v = t(1 - t), m linear from m0 to mf, T = T_max/2; tf = 0.2.

    ``derivatives``: also the derivative variables' start values (the right-hand sides at the
    guess); a solve that eliminates them (``pyomo_ucav.solve`` with cyipopt, the default) never
    reads them, so it may pass False.
    """
    for t in m.t:
        m.h[t].set_value(m.h0.value)
        m.v[t].set_value(t * (1.0 - t))
        m.mass[t].set_value(lerp(m.m0.value, m.mf.value, t))
        m.thrust[t].set_value(0.5 * m.thrust[t].ub)
    m.tf.set_value(0.2)
    if derivatives:
        set_derivatives(m, _rhs)
