"""The race's fixed-mesh problems written for rockit (https://pypi.org/project/rockit-meco/).

Each ``build_<problem>(K, N, tol)`` returns ``(ocp, cost)``: a ``rockit.Ocp`` stating the
same optimal-control problem as ``yapss_problems`` and the pyomo.dae model (same units,
bounds, boundary conditions, initial guess), transcribed by rockit's
``DirectCollocation(N=K, M=1, degree=N, scheme='radau')`` -- Radau collocation of the
states on K intervals of N points -- and solved by the IPOPT CasADi bundles, exact
Hessian, tol ``tol``; ``cost`` is the expression whose value is the objective. Written
for this bench from rockit's documented ``Ocp`` interface.

The one difference that is rockit's and not ours: its controls are piecewise constant
over each of the K intervals (``M = 1``), where an LGR transcription has a control value
per collocation point; at the same K x N its accuracy is therefore lower, which the
race's error column shows. The graded hyper-sensitive mesh has no counterpart (rockit's
``DirectCollocation`` takes K equal intervals, or a ``grid`` of its own): it is run on K
equal intervals, and said so.
"""

from __future__ import annotations

import math

import casadi as ca
from rockit import DirectCollocation, FreeTime, Ocp

__all__ = ["PROBLEMS", "build", "solve"]


def _finish(ocp, K, N, tol):
    ocp.solver("ipopt", {"ipopt.tol": tol, "ipopt.max_iter": 3000, "ipopt.print_level": 0, "print_time": False})
    ocp.method(DirectCollocation(N=K, M=1, degree=N, scheme="radau"))


def build_brachistochrone(K, N, tol=1e-8, g=32.174, xf=1.0):
    opt = math.sqrt(math.pi * xf / g)
    yf = 2.0 * xf / math.pi
    tf0 = math.sqrt(2.0 * math.hypot(xf, yf) ** 2 / (g * yf))
    ocp = Ocp(T=FreeTime(tf0))
    x, y, v = ocp.state(), ocp.state(), ocp.state()
    u = ocp.control()
    ocp.set_der(x, v * ca.cos(u))
    ocp.set_der(y, v * ca.sin(u))
    ocp.set_der(v, g * ca.sin(u))
    for s, val in ((x, 0.0), (y, 0.0), (v, 0.0)):
        ocp.subject_to(ocp.at_t0(s) == val)
    ocp.subject_to(ocp.at_tf(x) == xf)
    ocp.subject_to(0.0 <= (u <= math.pi / 2))
    ocp.subject_to(1e-3 * opt <= (ocp.T <= 100.0 * opt))
    s = ocp.t / tf0  # the guesses as functions of time
    ocp.set_initial(x, xf * s)
    ocp.set_initial(y, yf * s)
    ocp.set_initial(v, ca.sqrt(2.0 * g * yf * s))
    ocp.set_initial(u, 0.5 * math.pi * (1.0 - s))
    ocp.add_objective(ocp.T)
    _finish(ocp, K, N, tol)
    return ocp, ocp.T


def build_bryson_denham(K, N, tol=1e-8, ell=1.0 / 9.0):
    ocp = Ocp(T=1.0)
    x, v = ocp.state(), ocp.state()
    u = ocp.control()
    ocp.set_der(x, v)
    ocp.set_der(v, u)
    ocp.subject_to(ocp.at_t0(x) == 0.0)
    ocp.subject_to(ocp.at_t0(v) == 1.0)
    ocp.subject_to(ocp.at_tf(x) == 0.0)
    ocp.subject_to(ocp.at_tf(v) == -1.0)
    ocp.subject_to(x <= ell)
    s = ocp.t
    ocp.set_initial(x, ca.fmin(s * (1 - s), ell))
    ocp.set_initial(v, 1 - 2 * s)
    ocp.set_initial(u, -2.0)
    cost = ocp.integral(0.5 * u**2)
    ocp.add_objective(cost)
    _finish(ocp, K, N, tol)
    return ocp, cost


def build_goddard(K, N, tol=1e-8, h0=1.0, v0=0.0, m0=1.0, g0=1.0, Tc=3.5, hc=500.0, vc=620.0, mc=0.6):
    c, mf, Dc = 0.5 * math.sqrt(g0 * h0), mc * m0, 0.5 * vc * m0 / g0
    ocp = Ocp(T=FreeTime(0.2))
    h, v, m = ocp.state(), ocp.state(), ocp.state()
    T = ocp.control()
    drag = Dc * v**2 * ca.exp(-hc * (h - h0) / h0)
    ocp.set_der(h, v)
    ocp.set_der(v, (T - drag) / m - g0 * (h0 / h) ** 2)
    ocp.set_der(m, -T / c)
    for s, val in ((h, h0), (v, v0), (m, m0)):
        ocp.subject_to(ocp.at_t0(s) == val)
    ocp.subject_to(ocp.at_tf(m) == mf)
    ocp.subject_to(h >= h0)
    ocp.subject_to(v >= 0.0)
    ocp.subject_to(mf <= (m <= m0))
    ocp.subject_to(0.0 <= (T <= Tc * g0 * m0))
    ocp.subject_to(0.01 <= (ocp.T <= 1.0))
    s = ocp.t / 0.2
    ocp.set_initial(h, h0)
    ocp.set_initial(v, s * (1 - s))
    ocp.set_initial(m, m0 + (mf - m0) * s)
    ocp.set_initial(T, 0.5 * Tc * g0 * m0)
    cost = ocp.at_tf(h)
    ocp.add_objective(-cost)  # maximise h(tf)
    _finish(ocp, K, N, tol)
    return ocp, cost


def build_hypersensitive(K, N, tol=1e-8, tf=10000.0, x0=1.0, xf=1.5):
    ocp = Ocp(T=tf)
    x = ocp.state()
    u = ocp.control()
    ocp.set_der(x, -(x**3) + u)
    ocp.subject_to(ocp.at_t0(x) == x0)
    ocp.subject_to(ocp.at_tf(x) == xf)
    left, right = x0 * ca.exp(-ocp.t), xf * ca.exp(-(tf - ocp.t))  # two boundary layers
    ocp.set_initial(x, left + right)
    ocp.set_initial(u, -left + right + (left + right) ** 3)
    cost = ocp.integral(0.5 * (x**2 + u**2))
    ocp.add_objective(cost)
    _finish(ocp, K, N, tol)
    return ocp, cost


PROBLEMS = {
    "brachistochrone": build_brachistochrone,
    "bryson_denham": build_bryson_denham,
    "goddard": build_goddard,
    "hypersensitive": build_hypersensitive,
}


def build(problem, K, N, tol=1e-8):
    return PROBLEMS[problem](K, N, tol)


def solve(problem, K, N, tol=1e-8):
    """Build and solve; the race's result dict (objective, iterations, NLP size, seconds)."""
    import time

    t0 = time.perf_counter()
    ocp, cost = build(problem, K, N, tol)
    build_s = time.perf_counter() - t0
    try:
        sol = ocp.solve()
        stats = sol.stats
        value = float(sol.value(cost))
    except Exception as err:  # rockit raises when IPOPT does not succeed
        stats = ocp._method.opti.stats() if hasattr(ocp._method, "opti") else {}
        return dict(
            ok=False,
            status="%s: %s" % (type(err).__name__, str(err)[:80]),
            iterations=stats.get("iter_count"),
            build=build_s,
            solve=time.perf_counter() - t0 - build_s,
            total=time.perf_counter() - t0,
        )
    total = time.perf_counter() - t0
    opti = ocp._method.opti
    return dict(
        ok=bool(stats.get("success")),
        status="optimal" if stats.get("success") else str(stats.get("return_status")),
        objective=value,
        iterations=stats.get("iter_count"),
        n_vars=int(opti.nx),
        n_cons=int(opti.ng),
        build=build_s,
        solve=total - build_s,
        total=total,
    )
