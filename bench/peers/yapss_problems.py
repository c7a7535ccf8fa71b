"""The benchmark problems written for yapss (https://pypi.org/project/yapss/), from its API.

Each ``build_<problem>(K, N, tol)`` returns a ``yapss.Problem`` that states the same
optimal-control problem as the pyomo.dae model the bench races it against (same units,
bounds, boundary conditions and initial guess), discretised by LGR on K equal intervals
of N collocation points each (``spectral_method = 'lgr'``, yapss's default is 'lgl'),
with CasADi's exact first and second derivatives (``derivatives.method = 'auto'``,
yapss's default). Written for this bench from yapss's documented ``Problem`` interface;
no yapss example code is copied.

``build_min_time_climb_shipped`` is the exception on purpose: it runs yapss's own
example (``yapss.examples.minimum_time_to_climb.setup()``, its data, fits, scaling and
central-difference derivatives) with only the mesh, the method and the tolerance changed.
"""

from __future__ import annotations

import math
import sys
from pathlib import Path

import numpy as np
import yapss
from yapss.math import cos, exp, sin

ROOT = Path(__file__).resolve().parents[2]
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))

__all__ = ["PROBLEMS", "build"]


def _mesh(ocp, K, N, phases=1, breakpoints=None):
    """K equal intervals of N points, or the intervals between ``breakpoints`` (in [0, 1])."""
    for p in range(phases):
        frac = [float(w) for w in np.diff(breakpoints)] if breakpoints is not None else [1.0 / K] * K
        ocp.mesh.phase[p].fraction = list(frac)
        ocp.mesh.phase[p].collocation_points = [N] * len(frac)


def _common(ocp, tol):
    ocp.spectral_method = "lgr"
    ocp.derivatives.method = "auto"
    ocp.derivatives.order = "second"
    ocp.ipopt_options.tol = tol
    ocp.ipopt_options.max_iter = 3000
    ocp.ipopt_options.print_level = 0


# ----------------------------------------------------------------- brachistochrone
def build_brachistochrone(K, N, tol=1e-8, g=32.174, xf=1.0):
    """min tf, x' = v cos u, y' = v sin u, v' = g sin u, u in [0, pi/2]; x(tf) = xf."""
    ocp = yapss.Problem(name="brachistochrone", nx=[3], nu=[1])
    ocp.auxdata.g = g

    def objective(arg):
        arg.objective = arg.phase[0].final_time

    def continuous(arg):
        _, _, v = arg.phase[0].state
        (u,) = arg.phase[0].control
        arg.phase[0].dynamics[:] = (v * cos(u), v * sin(u), arg.auxdata.g * sin(u))

    ocp.functions.objective = objective
    ocp.functions.continuous = continuous
    opt = math.sqrt(math.pi * xf / g)
    b = ocp.bounds.phase[0]
    b.initial_time.lower = b.initial_time.upper = 0.0
    b.final_time.lower, b.final_time.upper = 1e-3 * opt, 100.0 * opt
    b.initial_state.lower[:] = b.initial_state.upper[:] = (0.0, 0.0, 0.0)
    b.final_state.lower[0] = b.final_state.upper[0] = xf
    b.control.lower[:] = (0.0,)
    b.control.upper[:] = (math.pi / 2,)
    # the pyomo model's guess: straight line to (xf, 2 xf/pi), v from energy, u: pi/2 -> 0
    yf = 2.0 * xf / math.pi
    tf = math.sqrt(2.0 * math.hypot(xf, yf) ** 2 / (g * yf))
    s = np.linspace(0.0, 1.0, 21)
    guess = ocp.guess.phase[0]
    guess.time = tf * s
    guess.state = np.vstack([xf * s, yf * s, np.sqrt(2.0 * g * yf * s)])
    guess.control = np.vstack([0.5 * math.pi * (1.0 - s)])
    _mesh(ocp, K, N)
    _common(ocp, tol)
    return ocp


# ----------------------------------------------------------------- Bryson-Denham
def build_bryson_denham(K, N, tol=1e-8, ell=1.0 / 9.0):
    """min 1/2 int u^2, x' = v, v' = u, x <= ell; x(0)=x(1)=0, v(0)=1, v(1)=-1."""
    ocp = yapss.Problem(name="bryson_denham", nx=[2], nu=[1], nq=[1])

    def objective(arg):
        arg.objective = arg.phase[0].integral[0]

    def continuous(arg):
        _, v = arg.phase[0].state
        (u,) = arg.phase[0].control
        arg.phase[0].dynamics[:] = (v, u)
        arg.phase[0].integrand[:] = (0.5 * u**2,)

    ocp.functions.objective = objective
    ocp.functions.continuous = continuous
    b = ocp.bounds.phase[0]
    b.initial_time.lower = b.initial_time.upper = 0.0
    b.final_time.lower = b.final_time.upper = 1.0
    b.initial_state.lower[:] = b.initial_state.upper[:] = (0.0, 1.0)
    b.final_state.lower[:] = b.final_state.upper[:] = (0.0, -1.0)
    b.state.upper[0] = ell  # the pyomo model's path constraint x <= ell
    s = np.linspace(0.0, 1.0, 21)
    guess = ocp.guess.phase[0]
    guess.time = s
    guess.state = np.vstack([np.minimum(s * (1 - s), ell), 1 - 2 * s])
    guess.control = np.vstack([-2.0 * np.ones_like(s)])
    guess.integral = [4.0]
    _mesh(ocp, K, N)
    _common(ocp, tol)
    return ocp


# ----------------------------------------------------------------- hyper-sensitive
def build_hypersensitive(K, N, tol=1e-8, tf=10000.0, x0=1.0, xf=1.5, breakpoints=None):
    """min 1/2 int (x^2 + u^2), x' = -x^3 + u, x(0) = 1, x(tf) = 1.5, tf = 10000."""
    ocp = yapss.Problem(name="hypersensitive", nx=[1], nu=[1], nq=[1])

    def objective(arg):
        arg.objective = arg.phase[0].integral[0]

    def continuous(arg):
        (x,) = arg.phase[0].state
        (u,) = arg.phase[0].control
        arg.phase[0].dynamics[:] = (-(x**3) + u,)
        arg.phase[0].integrand[:] = (0.5 * (x**2 + u**2),)

    ocp.functions.objective = objective
    ocp.functions.continuous = continuous
    b = ocp.bounds.phase[0]
    b.initial_time.lower = b.initial_time.upper = 0.0
    b.final_time.lower = b.final_time.upper = tf
    b.initial_state.lower[:] = b.initial_state.upper[:] = (x0,)
    b.final_state.lower[:] = b.final_state.upper[:] = (xf,)
    # the pyomo model's guess: two decoupled boundary layers, sampled densely near the ends
    layer = np.concatenate([np.linspace(0, 40, 81), np.linspace(40, tf - 40, 3)[1:-1], tf - np.linspace(40, 0, 81)])
    left, right = x0 * np.exp(-layer), xf * np.exp(-(tf - layer))
    x = left + right
    guess = ocp.guess.phase[0]
    guess.time = layer
    guess.state = np.vstack([x])
    guess.control = np.vstack([-left + right + x**3])
    guess.integral = [3.4]
    _mesh(ocp, K, N, breakpoints=breakpoints)
    _common(ocp, tol)
    return ocp


# ----------------------------------------------------------------- Goddard (COPS)
def build_goddard(K, N, tol=1e-8, h0=1.0, v0=0.0, m0=1.0, g0=1.0, Tc=3.5, hc=500.0, vc=620.0, mc=0.6):
    """COPS normalised Goddard rocket: max h(tf), tf free (models/benchmarks/goddard.py)."""
    ocp = yapss.Problem(name="goddard_cops", nx=[3], nu=[1])
    c, mf, Dc = 0.5 * math.sqrt(g0 * h0), mc * m0, 0.5 * vc * m0 / g0

    def objective(arg):
        arg.objective = arg.phase[0].final_state[0]

    def continuous(arg):
        h, v, mass = arg.phase[0].state
        (T,) = arg.phase[0].control
        drag = Dc * v**2 * exp(-hc * (h - h0) / h0)
        arg.phase[0].dynamics[:] = (v, (T - drag) / mass - g0 * (h0 / h) ** 2, -T / c)

    ocp.functions.objective = objective
    ocp.functions.continuous = continuous
    ocp.sense = "maximize"
    b = ocp.bounds.phase[0]
    b.initial_time.lower = b.initial_time.upper = 0.0
    b.final_time.lower, b.final_time.upper = 0.01, 1.0
    b.initial_state.lower[:] = b.initial_state.upper[:] = (h0, v0, m0)
    b.state.lower[:] = (h0, 0.0, mf)
    b.state.upper[:] = (np.inf, np.inf, m0)
    b.final_state.lower[2] = b.final_state.upper[2] = mf
    b.control.lower[:] = (0.0,)
    b.control.upper[:] = (Tc * g0 * m0,)
    s = np.linspace(0.0, 1.0, 21)
    guess = ocp.guess.phase[0]
    guess.time = 0.2 * s
    guess.state = np.vstack([h0 * np.ones_like(s), s * (1 - s), m0 + (mf - m0) * s])
    guess.control = np.vstack([0.5 * Tc * g0 * m0 * np.ones_like(s)])
    _mesh(ocp, K, N)
    _common(ocp, tol)
    return ocp


# ----------------------------------------------------------------- Goddard (Betts, 3 phases)
#: constants of Betts' Goddard rocket (ft, lb, s), as in yapss's 3-phase example
BETTS = dict(Tm=193.044, g=32.174, sigma=5.49153484923381010e-05, c=1580.9425279876559, hr=23800.0, m0=3.0, mf=1.0)


def build_goddard_betts(K, N, tol=1e-8):
    """Betts' Goddard rocket in 3 phases: T = Tm, singular arc, coast; max h(tf).

    Phase 2 carries the singular-arc condition m g - (1 + v/c) D = 0 as a path
    constraint with T in [0.01, 0.99] Tm; phase times are linked by event constraints.
    J* = 18550.8718638 ft (yapss tests, rel 1e-8).
    """
    k = BETTS
    ocp = yapss.Problem(name="goddard_betts", nx=[3, 3, 3], nu=[1, 1, 1], nh=[0, 1, 0], nq=[0, 0, 0], nd=8)

    def objective(arg):
        arg.objective = arg.phase[2].final_state[0]

    def continuous(arg):
        for p in arg.phase_list:
            h, v, mass = arg.phase[p].state
            (T,) = arg.phase[p].control
            drag = k["sigma"] * v**2 * exp(-h / k["hr"])
            arg.phase[p].dynamics[:] = (v, (T - drag) / mass - k["g"], -T / k["c"])
            if p == 1:
                arg.phase[p].path[:] = (mass * k["g"] - (1 + v / k["c"]) * drag,)

    def discrete(arg):
        ph = arg.phase
        arg.discrete = [
            ph[0].final_time - ph[1].initial_time,
            *(ph[0].final_state - ph[1].initial_state),
            ph[1].final_time - ph[2].initial_time,
            *(ph[1].final_state - ph[2].initial_state),
        ]

    ocp.functions.objective = objective
    ocp.functions.continuous = continuous
    ocp.functions.discrete = discrete
    ocp.sense = "maximize"
    ocp.bounds.discrete.lower[:] = ocp.bounds.discrete.upper[:] = 0.0
    for p in range(3):
        b = ocp.bounds.phase[p]
        b.initial_time.lower, b.initial_time.upper = 0.0, 100.0
        b.final_time.lower, b.final_time.upper = 0.0, 100.0
        b.state.lower[:] = (0.0, 0.0, k["mf"])
        b.state.upper[:] = (20000.0, 10000.0, k["m0"])
    b0, b1, b2 = ocp.bounds.phase
    b0.initial_time.upper = 0.0
    b0.initial_state.lower[:] = b0.initial_state.upper[:] = (0.0, 0.0, k["m0"])
    b0.control.lower[:] = b0.control.upper[:] = (k["Tm"],)
    b1.control.lower[:], b1.control.upper[:] = (0.01 * k["Tm"],), (0.99 * k["Tm"],)
    b1.path.lower[:] = b1.path.upper[:] = (0.0,)
    b2.control.lower[:] = b2.control.upper[:] = (0.0,)
    b2.final_state.lower[2] = b2.final_state.upper[2] = k["mf"]
    for p, (t0, t1, h0, h1, m0, m1, T) in enumerate(GODDARD_BETTS_GUESS):
        guess = ocp.guess.phase[p]
        guess.time = (t0, t1)
        guess.state = ((h0, h1), (500.0, 500.0), (m0, m1))
        guess.control = ((T, T),)
    for p in range(3):
        ocp.mesh.phase[p].fraction = [1.0 / K] * K
        ocp.mesh.phase[p].collocation_points = [N] * K
    _common(ocp, tol)
    return ocp


#: per phase (t0, t1, h0, h1, m0, m1, T): linear guess shared with the pyomo model
GODDARD_BETTS_GUESS = [
    (
        15.0 * p,
        15.0 * (p + 1),
        6000.0 * p,
        6000.0 * (p + 1),
        3.0 - 2.0 / 3.0 * p,
        3.0 - 2.0 / 3.0 * (p + 1),
        BETTS["Tm"] * (2 - p) / 2,
    )
    for p in range(3)
]


# ----------------------------------------------------------------- minimum time to climb
def build_min_time_climb(K, N, tol=1e-8):
    """The pyomo model of models/benchmarks/min_time_climb.py in yapss: same units (kft,
    kft/s, W0), same closed-form fits (they accept CasADi symbols), same bounds and guess."""
    from models.benchmarks import min_time_climb as mtc

    f = mtc.fits()
    g, isp, S, w0 = f.g0 / 1000.0, f.isp, f.S, f.w0
    ocp = yapss.Problem(name="min_time_climb", nx=[4], nu=[1])

    def objective(arg):
        arg.objective = arg.phase[0].final_time

    def continuous(arg):
        h, v, gamma, mass = arg.phase[0].state
        (alpha,) = arg.phase[0].control
        mach = v / f.sound(h)
        qs = 0.5e3 * f.rho(h) * v**2 * S / w0
        cla = f.cla(mach)
        lift = qs * cla * alpha
        drag = qs * (f.cd0(mach) + f.eta(mach) * cla * alpha**2)
        thrust = 1000.0 * f.thrust(mach, h) / w0
        arg.phase[0].dynamics[:] = (
            v * sin(gamma),
            g * ((thrust * cos(alpha) - drag) / mass - sin(gamma)),
            g / v * ((thrust * sin(alpha) + lift) / mass - cos(gamma)),
            -thrust / isp,
        )

    ocp.functions.objective = objective
    ocp.functions.continuous = continuous
    b = ocp.bounds.phase[0]
    b.initial_time.lower = b.initial_time.upper = 0.0
    b.final_time.lower, b.final_time.upper = mtc.TF_BOUNDS
    b.initial_state.lower[:] = b.initial_state.upper[:] = (mtc.H0, mtc.V0, 0.0, 1.0)
    b.state.lower[:] = (0.0, mtc.V_MIN, -mtc.GAMMA_MAX, 10.0 * f.g0 / w0)
    b.state.upper[:] = (mtc.H_MAX, mtc.V_MAX, mtc.GAMMA_MAX, 45000.0 / w0)
    b.final_state.lower[:3] = b.final_state.upper[:3] = (mtc.HF, mtc.VF, 0.0)
    b.control.lower[:], b.control.upper[:] = (-mtc.ALPHA_MAX,), (mtc.ALPHA_MAX,)
    guess = ocp.guess.phase[0]
    guess.time = (0.0, mtc.TF_GUESS)
    guess.state = ((mtc.H0, mtc.HF), (mtc.V0, mtc.VF), (0.0, 0.0), (1.0, 1.0))
    guess.control = ((0.0, 0.0),)
    _mesh(ocp, K, N)
    _common(ocp, tol)
    return ocp


def build_min_time_climb_shipped(K, N, tol=1e-8):
    """yapss's own example (its data, fits, scaling, central differences) on our mesh."""
    from yapss.examples import minimum_time_to_climb

    ocp = minimum_time_to_climb.setup()
    _mesh(ocp, K, N)
    ocp.spectral_method = "lgr"
    ocp.ipopt_options.tol = tol
    ocp.ipopt_options.print_level = 0
    return ocp


PROBLEMS = {
    "brachistochrone": build_brachistochrone,
    "bryson_denham": build_bryson_denham,
    "hypersensitive": build_hypersensitive,
    "goddard": build_goddard,
    "goddard_betts": build_goddard_betts,
    "min_time_climb": build_min_time_climb,
    "min_time_climb_shipped": build_min_time_climb_shipped,
}


def build(name, K, N, tol=1e-8, **kw):
    """The yapss Problem ``name`` on K intervals x N LGR points."""
    return PROBLEMS[name](K, N, tol, **kw)
