"""The race's fixed-mesh problems written for mpopt (https://pypi.org/project/mpopt/).

mpopt needs Python 3.12: it runs in its own environment, ``bench/peers/.venv312``, which
``bench/race.py`` makes when it finds a ``python3.12`` (else it says how). Each
``build_<problem>(K, N)`` returns ``(ocp, widths, sign)``: an ``mp.OCP`` stating the same
optimal-control problem as ``yapss_problems`` (same units, bounds, boundary conditions),
the segment widths (None: K equal segments; the hyper-sensitive problem's graded mesh
otherwise, as mpopt's ``nlp_sw_params``) and the sign that turns mpopt's minimised value
into the problem's objective. Transcribed by ``mp.mpopt(ocp, K, [N] * K, scheme='LGR')``
-- LGR on K segments of polynomial order N -- and solved by the IPOPT CasADi bundles with
exact derivatives, tol 1e-8. Written for this bench from mpopt's documented ``OCP``
interface.

``build_min_time_climb`` (raced by ``bench/race.py --hp`` only) states the F-4 minimum time to
climb of ``models/benchmarks/min_time_climb.py`` with our fits rebuilt on CasADi symbols by
``f4_fits`` (``python bench/peers/f4_fits.py --check`` compares its right-hand sides with our
model's).

mpopt's initial guess is its own: states linear from ``x00`` to ``xf0``, controls
``u00``, final time ``tf0`` (the guesses below are those values of the other tools'
guesses), not the other tools' time series.
"""

from __future__ import annotations

import math
import time

import casadi as ca
import numpy as np
from mpopt import mp

__all__ = ["PROBLEMS", "solve"]

mp.mpopt._MUTE_ = True


def build_brachistochrone(K, N, g=32.174, xf=1.0):
    opt = math.sqrt(math.pi * xf / g)
    yf = 2.0 * xf / math.pi
    ocp = mp.OCP(n_states=3, n_controls=1, n_phases=1)
    ocp.dynamics[0] = lambda x, u, t: [x[2] * ca.cos(u[0]), x[2] * ca.sin(u[0]), g * ca.sin(u[0])]
    ocp.terminal_costs[0] = lambda xf_, tf, x0, t0: tf
    ocp.terminal_constraints[0] = lambda xf_, tf, x0, t0: [xf_[0] - xf]
    ocp.x00[0] = [0.0, 0.0, 0.0]
    ocp.xf0[0] = [xf, yf, math.sqrt(2.0 * g * yf)]
    ocp.u00[0] = [0.25 * math.pi]
    ocp.lbu[0], ocp.ubu[0] = [0.0], [math.pi / 2]
    ocp.lbtf[0], ocp.ubtf[0] = 1e-3 * opt, 100.0 * opt
    ocp.tf0[0] = math.sqrt(2.0 * math.hypot(xf, yf) ** 2 / (g * yf))
    return ocp, None, 1.0


def build_bryson_denham(K, N, ell=1.0 / 9.0):
    ocp = mp.OCP(n_states=2, n_controls=1, n_phases=1)
    ocp.dynamics[0] = lambda x, u, t: [x[1], u[0]]
    ocp.running_costs[0] = lambda x, u, t: 0.5 * u[0] * u[0]
    ocp.terminal_constraints[0] = lambda xf, tf, x0, t0: [xf[0], xf[1] + 1.0]
    ocp.x00[0] = [0.0, 1.0]
    ocp.xf0[0] = [0.0, -1.0]
    ocp.u00[0] = [-2.0]
    ocp.ubx[0] = [ell, np.inf]
    ocp.lbtf[0] = ocp.ubtf[0] = 1.0
    ocp.tf0[0] = 1.0
    return ocp, None, 1.0


def build_goddard(K, N, h0=1.0, v0=0.0, m0=1.0, g0=1.0, Tc=3.5, hc=500.0, vc=620.0, mc=0.6):
    c, mf, Dc = 0.5 * math.sqrt(g0 * h0), mc * m0, 0.5 * vc * m0 / g0
    ocp = mp.OCP(n_states=3, n_controls=1, n_phases=1)

    def dynamics(x, u, t):
        h, v, m = x[0], x[1], x[2]
        drag = Dc * v * v * ca.exp(-hc * (h - h0) / h0)
        return [v, (u[0] - drag) / m - g0 * (h0 / h) ** 2, -u[0] / c]

    ocp.dynamics[0] = dynamics
    ocp.terminal_costs[0] = lambda xf, tf, x0, t0: -xf[0]  # maximise h(tf)
    ocp.terminal_constraints[0] = lambda xf, tf, x0, t0: [xf[2] - mf]
    ocp.x00[0] = [h0, v0, m0]
    ocp.xf0[0] = [h0, 0.0, mf]
    ocp.u00[0] = [0.5 * Tc * g0 * m0]
    ocp.lbx[0], ocp.ubx[0] = [h0, 0.0, mf], [np.inf, np.inf, m0]
    ocp.lbu[0], ocp.ubu[0] = [0.0], [Tc * g0 * m0]
    ocp.lbtf[0], ocp.ubtf[0] = 0.01, 1.0
    ocp.tf0[0] = 0.2
    return ocp, None, -1.0


def build_hypersensitive(K, N, tf=10000.0, x0=1.0, xf=1.5, fractions=None):
    ocp = mp.OCP(n_states=1, n_controls=1, n_phases=1)
    ocp.dynamics[0] = lambda x, u, t: [-(x[0] ** 3) + u[0]]
    ocp.running_costs[0] = lambda x, u, t: 0.5 * (x[0] * x[0] + u[0] * u[0])
    ocp.terminal_constraints[0] = lambda xf_, tf_, x0_, t0: [xf_[0] - xf]
    ocp.x00[0] = [x0]
    ocp.xf0[0] = [xf]
    ocp.u00[0] = [0.0]
    ocp.lbtf[0] = ocp.ubtf[0] = tf
    ocp.tf0[0] = tf
    widths = None if fractions is None else np.diff(np.asarray(fractions, float)).reshape(-1, 1)
    return ocp, widths, 1.0


def build_min_time_climb(K, N):
    """The F-4 minimum time to climb of ``models/benchmarks/min_time_climb.py``: same units
    (kft, kft/s, rad, m/m0, forces in W0; time in s), bounds, boundary conditions and fits --
    our closed forms rebuilt on CasADi symbols by ``f4_fits`` from our coefficients.
    Guess: our ``initialize()`` (h, v linear, gamma = alpha = 0, mass 1, tf 300 s)."""
    import f4_fits

    f = f4_fits.closed_forms(sqrt=ca.sqrt)
    bd = f.bounds
    ocp = mp.OCP(n_states=4, n_controls=1, n_phases=1)
    ocp.dynamics[0] = lambda x, u, t: list(f4_fits.rhs(f, x[0], x[1], x[2], x[3], u[0], ca.sin, ca.cos))
    ocp.terminal_costs[0] = lambda xf, tf, x0, t0: tf
    ocp.terminal_constraints[0] = lambda xf, tf, x0, t0: [xf[0] - bd.HF, xf[1] - bd.VF, xf[2]]
    ocp.x00[0] = [bd.H0, bd.V0, 0.0, 1.0]
    ocp.xf0[0] = [bd.HF, bd.VF, 0.0, 1.0]
    ocp.u00[0] = [0.0]
    ocp.lbx[0] = [0.0, bd.V_MIN, -bd.GAMMA_MAX, bd.MASS_MIN]
    ocp.ubx[0] = [bd.H_MAX, bd.V_MAX, bd.GAMMA_MAX, bd.MASS_MAX]
    ocp.lbu[0], ocp.ubu[0] = [-bd.ALPHA_MAX], [bd.ALPHA_MAX]
    ocp.lbtf[0], ocp.ubtf[0] = bd.TF_BOUNDS
    ocp.tf0[0] = bd.TF_GUESS
    return ocp, None, 1.0


def min_time_climb_rhs(points):
    """mpopt's right-hand sides of ``build_min_time_climb`` at ``points`` (rows h, v, gamma,
    mass, alpha): its ``ocp.dynamics`` on CasADi SX symbols, as mpopt calls it."""
    ocp, _, _ = build_min_time_climb(4, 4)
    x, u, t = ca.SX.sym("x", 4), ca.SX.sym("u", 1), ca.SX.sym("t")
    fn = ca.Function("rhs", [x, u, t], [ca.vertcat(*ocp.dynamics[0](x, u, t))])
    return [np.asarray(fn(p[:4], p[4:], 0.0)).ravel().tolist() for p in points]


PROBLEMS = {
    "brachistochrone": build_brachistochrone,
    "bryson_denham": build_bryson_denham,
    "goddard": build_goddard,
    "hypersensitive": build_hypersensitive,
    "min_time_climb": build_min_time_climb,
}


def solve(problem, K, N, tol=1e-8, fractions=None):
    """Build and solve; the race's result dict (objective, iterations, NLP size, seconds)."""
    t0 = time.perf_counter()
    kw = {"fractions": fractions} if problem == "hypersensitive" else {}
    ocp, widths, sign = PROBLEMS[problem](K, N, **kw)
    ocp.validate()
    opt = mp.mpopt(ocp, n_segments=K, poly_orders=[N] * K, scheme="LGR")
    build = time.perf_counter() - t0
    options = {"ipopt.tol": tol, "ipopt.max_iter": 3000, "ipopt.print_level": 0, "print_time": False}
    extra = {"mpopt_options": {"nlp_sw_params": widths}} if widths is not None else {}
    sol = opt.solve(nlp_solver_options=options, **extra)
    total = time.perf_counter() - t0
    stats = opt.nlp_solver.stats()
    ok = bool(stats.get("success"))
    return dict(
        ok=ok,
        status="optimal" if ok else str(stats.get("return_status")),
        objective=sign * float(sol["f"]),
        iterations=stats.get("iter_count"),
        n_vars=int(opt.nlp_solver.nnz_in("x0")),
        n_cons=int(opt.nlp_solver.nnz_in("lbg")),
        build=build,
        solve=total - build,
        total=total,
    )
