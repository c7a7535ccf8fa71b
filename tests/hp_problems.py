"""Small test problems for the hp driver, in the benchmark-module convention.

Builders return an undiscretised pyomo.dae model on a normalised ContinuousSet
in [0, 1]. :func:`benchmark` prefers ``models.benchmarks.<name>`` (the
project's benchmark modules) and falls back to the minimal builders here.
:func:`discretised` and :func:`solved` put a builder on one LGR mesh (and solve it),
for the tests of the modules that work on a single solved mesh.
"""

from __future__ import annotations

import importlib
from types import SimpleNamespace

import numpy as np
import pyomo.environ as pyo
from pyomo.dae import ContinuousSet, DerivativeVar, Integral
from scipy.linalg import expm

import pyomo_ucav as pu

__all__ = ["benchmark", "discretised", "solved", "lq", "lq_optimum", "bryson_denham_indexed", "two_sets"]

#: published / analytic optima (algorithms.md §3.1, §3.4)
HYPERSENSITIVE_J = 3.36206  # GPOPS-II value in pycollo's test, rtol 1e-5; 3.3620569 asymptotic
BRYSON_DENHAM_J = 4.0  # 4 / (9 l) for l = 1/9 (Bryson & Ho 1975)


# -- fallbacks for models.benchmarks ------------------------------------------------------
def _hypersensitive(tf: float = 10000.0, x0: float = 1.0, xf: float = 1.5):
    """Rao & Mease: min ½∫(x²+u²), ẋ = −x³ + u in normalised time t = s / tf."""
    m = pyo.ConcreteModel(name="hypersensitive")
    m.t = ContinuousSet(bounds=(0.0, 1.0))
    m.x = pyo.Var(m.t, initialize=1.0)
    m.u = pyo.Var(m.t, initialize=0.0)
    m.dxdt = DerivativeVar(m.x, wrt=m.t)
    m.ode = pyo.Constraint(m.t, rule=lambda m, t: m.dxdt[t] == tf * (-(m.x[t] ** 3) + m.u[t]))
    m.x[0.0].fix(x0)
    m.x[1.0].fix(xf)
    m.cost = Integral(m.t, wrt=m.t, rule=lambda m, t: 0.5 * tf * (m.x[t] ** 2 + m.u[t] ** 2))
    m.obj = pyo.Objective(expr=m.cost)
    return m


def _bryson_denham(ell: float = 1.0 / 9.0):
    """Bryson-Denham: min ½∫u², ẋ = v, v̇ = u, x ≤ ℓ (a path Constraint)."""
    m = pyo.ConcreteModel(name="bryson_denham")
    m.t = ContinuousSet(bounds=(0.0, 1.0))
    m.x = pyo.Var(m.t, initialize=0.0)
    m.v = pyo.Var(m.t, initialize=0.0)
    m.u = pyo.Var(m.t, initialize=0.0)
    m.dxdt = DerivativeVar(m.x, wrt=m.t)
    m.dvdt = DerivativeVar(m.v, wrt=m.t)
    m.ode_x = pyo.Constraint(m.t, rule=lambda m, t: m.dxdt[t] == m.v[t])
    m.ode_v = pyo.Constraint(m.t, rule=lambda m, t: m.dvdt[t] == m.u[t])
    m.x_max = pyo.Constraint(m.t, rule=lambda m, t: m.x[t] <= ell)
    for var, a, b in ((m.x, 0.0, 0.0), (m.v, 1.0, -1.0)):
        var[0.0].fix(a)
        var[1.0].fix(b)
    m.J = Integral(m.t, wrt=m.t, rule=lambda m, t: 0.5 * m.u[t] ** 2)
    m.obj = pyo.Objective(expr=m.J)
    return m


_FALLBACK = {"hypersensitive": (_hypersensitive, HYPERSENSITIVE_J), "bryson_denham": (_bryson_denham, BRYSON_DENHAM_J)}


def benchmark(name: str) -> SimpleNamespace:
    """``build``, ``initialize`` and reference ``objective`` of a benchmark problem."""
    try:
        mod = importlib.import_module("models.benchmarks." + name)
    except ImportError:
        build, objective = _FALLBACK[name]
        return SimpleNamespace(build=build, initialize=None, objective=objective)
    return SimpleNamespace(
        build=mod.build, initialize=getattr(mod, "initialize", None), objective=mod.REFERENCE["objective"]
    )


def discretised(build, mesh, scheme="LGR"):
    """``build()`` discretised by ``pyomo_ucav.lgr`` on ``mesh`` (its set ``t``)."""
    m = build()
    pyo.TransformationFactory("pyomo_ucav.lgr").apply_to(m, mesh={"t": mesh}, scheme=scheme)
    return m


def solved(build, mesh, initialize=None, **opts):
    """``(model, SolveResult)`` of ``build()`` on ``mesh``, solved with IPOPT ``opts``."""
    m = discretised(build, mesh)
    if initialize is not None:
        initialize(m)
    res = pu.solve(m, options=opts)
    assert res.ok, res
    return m, res


# -- problems of our own --------------------------------------------------------------------
def lq(T: float = 2.0, c: float = 2.0, a: float = 1.0):
    """min ½ c x(T)² + ½∫(x²+u²), ẋ = a x + u, x(0) = 1 (algorithms.md §2.1 for a = 0).

    With ``a = 0`` the dynamics residual vanishes on every mesh (ẋ and the
    control polynomial have the same degree), so the error estimate has
    nothing to see; ``a != 0`` makes it a smooth problem the estimate resolves.
    """
    m = pyo.ConcreteModel(name="lq")
    m.t = ContinuousSet(bounds=(0.0, 1.0))
    m.x = pyo.Var(m.t, initialize=1.0)
    m.u = pyo.Var(m.t, initialize=0.0)
    m.dxdt = DerivativeVar(m.x, wrt=m.t)
    m.ode = pyo.Constraint(m.t, rule=lambda m, t: m.dxdt[t] == T * (a * m.x[t] + m.u[t]))
    m.x[0.0].fix(1.0)
    m.cost = Integral(m.t, wrt=m.t, rule=lambda m, t: 0.5 * T * (m.x[t] ** 2 + m.u[t] ** 2))
    m.obj = pyo.Objective(expr=0.5 * c * m.x[1.0] ** 2 + m.cost)
    return m


def lq_optimum(T: float = 2.0, c: float = 2.0, a: float = 1.0) -> float:
    """J* = ½ λ(0) x(0) (= ½ P(0), Riccati) from the Hamiltonian system.

    ``u = −λ``, ``[ẋ, λ̇] = [[a, −1], [−1, −a]] [x, λ]``, ``λ(T) = c x(T)``, so
    ``λ(0) = (c Φ11 − Φ21) / (Φ22 − c Φ12)`` with ``Φ = expm(M T)``. For a = 0
    this is algorithms.md §2.1's ``λ = α sinh(T−t) + β cosh(T−t)``,
    ``α = 1/(cosh T + c sinh T)``, ``β = c α``.
    """
    phi = expm(np.array([[a, -1.0], [-1.0, -a]]) * T)
    return 0.5 * (c * phi[0, 0] - phi[1, 0]) / (phi[1, 1] - c * phi[0, 1])


def bryson_denham_indexed(ell: float = 1.0 / 9.0):
    """Bryson-Denham with the states in one indexed Var ``s[i, t]`` (keys ``'s[1]'``, ``'s[2]'``).

    The bound ``x ≤ ℓ`` is a Var bound here (a path constraint through ``bounds='states'``).
    """
    m = pyo.ConcreteModel(name="bryson_denham_indexed")
    m.t = ContinuousSet(bounds=(0.0, 1.0))
    m.i = pyo.Set(initialize=[1, 2])
    m.s = pyo.Var(m.i, m.t, initialize=0.0, bounds=lambda m, i, t: (None, ell) if i == 1 else (None, None))
    m.u = pyo.Var(m.t, initialize=0.0)
    m.ds = DerivativeVar(m.s, wrt=m.t)
    m.ode = pyo.Constraint(m.i, m.t, rule=lambda m, i, t: m.ds[i, t] == (m.s[2, t] if i == 1 else m.u[t]))
    m.s[1, 0.0].fix(0.0)
    m.s[1, 1.0].fix(0.0)
    m.s[2, 0.0].fix(1.0)
    m.s[2, 1.0].fix(-1.0)
    m.J = Integral(m.t, wrt=m.t, rule=lambda m, t: 0.5 * m.u[t] ** 2)
    m.obj = pyo.Objective(expr=m.J)
    return m


def two_sets(a1: float = 1.0, a2: float = -1.0):
    """Two independent LQ problems on two ContinuousSets ``t1`` and ``t2`` (T = 2, c = 2).

    ``J* = lq_optimum(a=a1) + lq_optimum(a=a2)``.
    """
    m = pyo.ConcreteModel(name="two_sets")
    m.t1 = ContinuousSet(bounds=(0.0, 1.0))
    m.t2 = ContinuousSet(bounds=(0.0, 1.0))
    T = 2.0
    for name, ts, a in (("1", m.t1, a1), ("2", m.t2, a2)):
        x = pyo.Var(ts, initialize=1.0)
        u = pyo.Var(ts, initialize=0.0)
        m.add_component("x" + name, x)
        m.add_component("u" + name, u)
        dx = DerivativeVar(x, wrt=ts)
        m.add_component("dx" + name, dx)
        m.add_component(
            "ode" + name, pyo.Constraint(ts, rule=lambda m, t, x=x, u=u, dx=dx, a=a: dx[t] == T * (a * x[t] + u[t]))
        )
        x[0.0].fix(1.0)
        m.add_component("L" + name, Integral(ts, wrt=ts, rule=lambda m, t, x=x, u=u: 0.5 * T * (x[t] ** 2 + u[t] ** 2)))
    m.obj = pyo.Objective(expr=m.x1[1.0] ** 2 + m.x2[1.0] ** 2 + m.L1 + m.L2)
    return m
