"""Small test problems for the hp driver, in the benchmark-module convention.

Each builder returns an undiscretised pyomo.dae model on a normalised
ContinuousSet ``t`` in [0, 1]; ``REFERENCE`` holds the published or analytic
optimum with its source. ``models/benchmarks`` (another helper's package)
takes precedence where it has the same problem: see :func:`benchmark`.
"""
from __future__ import annotations

import importlib

import numpy as np
import pyomo.environ as pyo
from scipy.linalg import expm
from pyomo.dae import ContinuousSet, DerivativeVar, Integral

__all__ = ["hypersensitive", "bryson_denham", "lq", "lq_optimum", "REFERENCE", "benchmark"]


def hypersensitive(tf: float = 10000.0, x0: float = 1.0, xf: float = 1.5):
    """Rao & Mease hyper-sensitive problem: min ½∫(x²+u²), ẋ = −x³ + u.

    Time is normalised, ``t = s / tf``: ``dx/dt = tf (−x³ + u)``.
    """
    m = pyo.ConcreteModel(name="hypersensitive")
    m.t = ContinuousSet(bounds=(0.0, 1.0))
    m.x = pyo.Var(m.t, initialize=1.0)
    m.u = pyo.Var(m.t, initialize=0.0)
    m.dxdt = DerivativeVar(m.x, wrt=m.t)
    m.ode = pyo.Constraint(m.t, rule=lambda m, t: m.dxdt[t] == tf * (-m.x[t] ** 3 + m.u[t]))
    m.x[0.0].fix(x0)
    m.x[1.0].fix(xf)
    m.cost = Integral(m.t, wrt=m.t, rule=lambda m, t: 0.5 * tf * (m.x[t] ** 2 + m.u[t] ** 2))
    m.obj = pyo.Objective(expr=m.cost)
    return m


def bryson_denham(ell: float = 1.0 / 9.0):
    """Bryson-Denham: min ½∫u², ẋ = v, v̇ = u, x ≤ ℓ (a path Constraint)."""
    m = pyo.ConcreteModel(name="bryson_denham")
    m.t = ContinuousSet(bounds=(0.0, 1.0))
    m.x = pyo.Var(m.t, initialize=0.0)
    m.v = pyo.Var(m.t, initialize=0.0)
    m.u = pyo.Var(m.t, initialize=0.0)
    m.dx = DerivativeVar(m.x, wrt=m.t)
    m.dv = DerivativeVar(m.v, wrt=m.t)
    m.ode_x = pyo.Constraint(m.t, rule=lambda m, t: m.dx[t] == m.v[t])
    m.ode_v = pyo.Constraint(m.t, rule=lambda m, t: m.dv[t] == m.u[t])
    m.path = pyo.Constraint(m.t, rule=lambda m, t: m.x[t] <= ell)
    for var, a, b in ((m.x, 0.0, 0.0), (m.v, 1.0, -1.0)):
        var[0.0].fix(a)
        var[1.0].fix(b)
    m.cost = Integral(m.t, wrt=m.t, rule=lambda m, t: 0.5 * m.u[t] ** 2)
    m.obj = pyo.Objective(expr=m.cost)
    return m


def lq(T: float = 1.0, c: float = 2.0, a: float = 0.0):
    """min ½ c x(T)² + ½∫(x²+u²), ẋ = a x + u, x(0) = 1 (algorithms.md §2.1 for a = 0).

    With ``a = 0`` the dynamics residual vanishes identically on any mesh (ẋ and
    the control polynomial have the same degree), so only ``a != 0`` gives
    the error estimate something to see.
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


def lq_optimum(T: float = 1.0, c: float = 2.0, a: float = 0.0) -> float:
    """J* = ½ λ(0) x(0) (= ½ P(0), Riccati), from the Hamiltonian system.

    ``u = −λ``, ``[ẋ, λ̇] = [[a, −1], [−1, −a]] [x, λ]``, ``λ(T) = c x(T)``:
    ``λ(0) = (c Φ11 − Φ21) / (Φ22 − c Φ12)`` with ``Φ = expm(M T)``. For a = 0 this
    is algorithms.md §2.1's ``λ = α sinh(T−t) + β cosh(T−t)``, α = 1/(cosh T + c sinh T), β = c α.
    """
    phi = expm(np.array([[a, -1.0], [-1.0, -a]]) * T)
    lam0 = (c * phi[0, 0] - phi[1, 0]) / (phi[1, 1] - c * phi[0, 1])
    return 0.5 * lam0


REFERENCE = {
    # algorithms.md §3.1: GPOPS-II value in pycollo's test; 3.3620569 asymptotic
    "hypersensitive": {"objective": 3.36206, "rtol": 1e-5},
    # algorithms.md §3.4: J* = 4/(9 ℓ) = 4 for ℓ = 1/9 (Bryson & Ho 1975)
    "bryson_denham": {"objective": 4.0, "rtol": 1e-6},
    # analytic Riccati solution, algorithms.md §2.1
    "lq": {"objective": lq_optimum(), "rtol": 1e-10},
    "lq_unstable": {"objective": lq_optimum(T=2.0, a=1.0), "rtol": 1e-10},
}


def benchmark(name: str):
    """``(build, initialize)`` from ``models.benchmarks.<name>`` if it exists, else ours."""
    try:
        mod = importlib.import_module("models.benchmarks." + name)
        return mod.build, getattr(mod, "initialize", None)
    except ImportError:
        return globals()[name], None
