"""The benchmark problems written for dymos (https://pypi.org/project/dymos/), from its API.

Each ``build_<problem>(K, N, driver, tol)`` returns ``(problem, objective_path, sign)``: a
set-up ``openmdao.api.Problem`` holding one dymos trajectory that states the same optimal
control problem as the pyomo.dae model it is raced against (same units, bounds, boundary
conditions and initial guess), transcribed by ``dymos.Radau(num_segments=K, order=N)``
(N LGR collocation nodes plus the segment's end point, states shared at segment ends,
controls at the N collocation nodes), ready for ``problem.run_driver()``.

* ODEs are plain vectorised numpy functions wrapped in an ``ExplicitComponent`` whose
  partials OpenMDAO computes by complex step with partial coloring (dymos's documented
  route when no analytic partials are written); the min-time-to-climb ODE evaluates the
  same closed-form fits as the pyomo model (they accept complex numpy arrays).
* Controls get ``continuity=False, rate_continuity=False`` (dymos's defaults are True):
  the other tools impose no continuity on a Radau control across segment ends.
* ``driver``: ``'ipopt'`` (``om_ipopt.IpoptDriver``: IPOPT through cyipopt with the colored
  sparse total Jacobian and an L-BFGS Hessian, what pyOptSparse's IPOPT gives dymos) or
  ``'slsqp'`` (OpenMDAO's ``ScipyOptimizeDriver``, SciPy's dense SLSQP); both with total
  coloring (``declare_coloring``).

Written for this bench from dymos's and OpenMDAO's documented APIs; no example code copied.
"""

from __future__ import annotations

import math
import os
import sys
from pathlib import Path

import numpy as np

import tempfile  # noqa: E402

os.environ.setdefault("OPENMDAO_REPORTS", "0")
# OpenMDAO writes a <problem>_out folder per Problem into its work dir (default: the cwd)
os.environ.setdefault("OPENMDAO_WORKDIR", os.path.join(tempfile.gettempdir(), "openmdao_bench"))
import dymos as dm  # noqa: E402
import openmdao.api as om  # noqa: E402

HERE = Path(__file__).resolve().parent
ROOT = HERE.parents[1]
for p in (str(ROOT), str(HERE)):
    if p not in sys.path:
        sys.path.insert(0, p)
from om_ipopt import IpoptDriver  # noqa: E402

__all__ = ["PROBLEMS", "build", "make_ode"]


def make_ode(rhs, inputs, outputs):
    """An ExplicitComponent class for dymos: ``rhs(dict of arrays) -> dict of arrays``.

    ``inputs`` and ``outputs`` are names of per-node vectors (no units); partials by
    complex step, with partial coloring so that a Jacobian costs a few evaluations.
    """

    class ODE(om.ExplicitComponent):
        def initialize(self):
            self.options.declare("num_nodes", types=int)

        def setup(self):
            nn = self.options["num_nodes"]
            for name in inputs:
                self.add_input(name, val=np.ones(nn))
            for name in outputs:
                self.add_output(name, val=np.zeros(nn))
            self.declare_partials("*", "*", method="cs")
            self.declare_coloring(wrt="*", method="cs", show_summary=False, show_sparsity=False)

        def compute(self, i, o):
            res = rhs({k: i[k] for k in inputs})
            for k in outputs:
                o[k] = res[k]

    return ODE


def _problem(driver, tol):
    p = om.Problem(reports=False)
    if driver == "ipopt":
        p.driver = IpoptDriver(tol=tol)
    elif driver == "slsqp":
        p.driver = om.ScipyOptimizeDriver(optimizer="SLSQP", tol=tol, maxiter=500, disp=False)
    else:
        raise ValueError("driver must be 'ipopt' or 'slsqp', got %r" % driver)
    p.driver.declare_coloring(show_summary=False, show_sparsity=False)
    return p


def _radau(K, N, breakpoints=None):
    """K equal segments of order N, or the segments between ``breakpoints`` (in [0, 1])."""
    if breakpoints is None:
        return dm.Radau(num_segments=K, order=N, compressed=True)
    return dm.Radau(
        num_segments=len(breakpoints) - 1, order=N, compressed=True, segment_ends=np.asarray(breakpoints, float)
    )


def _finish(p, traj):
    p.model.add_subsystem("traj", traj)
    p.model.linear_solver = om.DirectSolver()
    p.setup(force_alloc_complex=True)


def _ctrl(phase, name, lower=None, upper=None):
    phase.add_control(name, lower=lower, upper=upper, continuity=False, rate_continuity=False)


# ----------------------------------------------------------------- brachistochrone
def build_brachistochrone(K, N, driver="ipopt", tol=1e-8, g=32.174, xf=1.0):
    ode = make_ode(
        lambda a: {"xdot": a["v"] * np.cos(a["u"]), "ydot": a["v"] * np.sin(a["u"]), "vdot": g * np.sin(a["u"])},
        ["v", "u"],
        ["xdot", "ydot", "vdot"],
    )
    p = _problem(driver, tol)
    traj = dm.Trajectory()
    ph = traj.add_phase("phase0", dm.Phase(ode_class=ode, transcription=_radau(K, N)))
    opt = math.sqrt(math.pi * xf / g)
    ph.set_time_options(fix_initial=True, duration_bounds=(1e-3 * opt, 100.0 * opt))
    for s in ("x", "y", "v"):
        ph.add_state(s, fix_initial=True, rate_source=s + "dot", targets=["v"] if s == "v" else [])
    ph.add_boundary_constraint("x", loc="final", equals=xf)
    _ctrl(ph, "u", 0.0, math.pi / 2)
    ph.add_objective("time", loc="final")
    _finish(p, traj)
    yf = 2.0 * xf / math.pi
    tf = math.sqrt(2.0 * math.hypot(xf, yf) ** 2 / (g * yf))
    s = np.linspace(0.0, 1.0, 21)
    ph.set_time_val(initial=0.0, duration=tf)
    ph.set_state_val("x", xf * s, time_vals=tf * s)
    ph.set_state_val("y", yf * s, time_vals=tf * s)
    ph.set_state_val("v", np.sqrt(2.0 * g * yf * s), time_vals=tf * s)
    ph.set_control_val("u", 0.5 * math.pi * (1.0 - s), time_vals=tf * s)
    return p, "traj.phase0.timeseries.time", 1.0


# ----------------------------------------------------------------- Bryson-Denham
def build_bryson_denham(K, N, driver="ipopt", tol=1e-8, ell=1.0 / 9.0):
    ode = make_ode(
        lambda a: {"xdot": a["v"], "vdot": a["u"], "Jdot": 0.5 * a["u"] ** 2}, ["v", "u"], ["xdot", "vdot", "Jdot"]
    )
    p = _problem(driver, tol)
    traj = dm.Trajectory()
    ph = traj.add_phase("phase0", dm.Phase(ode_class=ode, transcription=_radau(K, N)))
    ph.set_time_options(fix_initial=True, fix_duration=True)
    ph.add_state("x", fix_initial=True, upper=ell, rate_source="xdot", targets=[])
    ph.add_state("v", fix_initial=True, rate_source="vdot", targets=["v"])
    ph.add_state("J", fix_initial=True, rate_source="Jdot", targets=[])
    ph.add_boundary_constraint("x", loc="final", equals=0.0)
    ph.add_boundary_constraint("v", loc="final", equals=-1.0)
    _ctrl(ph, "u")
    ph.add_objective("J", loc="final")
    _finish(p, traj)
    s = np.linspace(0.0, 1.0, 21)
    ph.set_time_val(initial=0.0, duration=1.0)
    ph.set_state_val("x", np.minimum(s * (1 - s), ell), time_vals=s)
    ph.set_state_val("v", 1 - 2 * s, time_vals=s)
    ph.set_state_val("J", 2.0 * s, time_vals=s)
    ph.set_control_val("u", -2.0 * np.ones_like(s), time_vals=s)
    return p, "traj.phase0.timeseries.J", 1.0


# ----------------------------------------------------------------- hyper-sensitive
def build_hypersensitive(K, N, driver="ipopt", tol=1e-8, tf=10000.0, x0=1.0, xf=1.5, breakpoints=None):
    ode = make_ode(
        lambda a: {"xdot": -(a["x"] ** 3) + a["u"], "Jdot": 0.5 * (a["x"] ** 2 + a["u"] ** 2)},
        ["x", "u"],
        ["xdot", "Jdot"],
    )
    p = _problem(driver, tol)
    traj = dm.Trajectory()
    ph = traj.add_phase("phase0", dm.Phase(ode_class=ode, transcription=_radau(K, N, breakpoints)))
    ph.set_time_options(fix_initial=True, fix_duration=True)
    ph.add_state("x", fix_initial=True, rate_source="xdot", targets=["x"])
    ph.add_state("J", fix_initial=True, rate_source="Jdot", targets=[])
    ph.add_boundary_constraint("x", loc="final", equals=xf)
    _ctrl(ph, "u")
    ph.add_objective("J", loc="final")
    _finish(p, traj)
    t = np.concatenate([np.linspace(0, 40, 81), np.linspace(40, tf - 40, 3)[1:-1], tf - np.linspace(40, 0, 81)])
    left, right = x0 * np.exp(-t), xf * np.exp(-(tf - t))
    x = left + right
    ph.set_time_val(initial=0.0, duration=tf)
    ph.set_state_val("x", x, time_vals=t)
    ph.set_state_val("J", 3.4 * t / tf, time_vals=t)
    ph.set_control_val("u", -left + right + x**3, time_vals=t)
    return p, "traj.phase0.timeseries.J", 1.0


# ----------------------------------------------------------------- Goddard (COPS)
def build_goddard(K, N, driver="ipopt", tol=1e-8, h0=1.0, v0=0.0, m0=1.0, g0=1.0, Tc=3.5, hc=500.0, vc=620.0, mc=0.6):
    c, mf, Dc = 0.5 * math.sqrt(g0 * h0), mc * m0, 0.5 * vc * m0 / g0

    def rhs(a):
        drag = Dc * a["v"] ** 2 * np.exp(-hc * (a["h"] - h0) / h0)
        return {"hdot": a["v"], "vdot": (a["T"] - drag) / a["m"] - g0 * (h0 / a["h"]) ** 2, "mdot": -a["T"] / c}

    ode = make_ode(rhs, ["h", "v", "m", "T"], ["hdot", "vdot", "mdot"])
    p = _problem(driver, tol)
    traj = dm.Trajectory()
    ph = traj.add_phase("phase0", dm.Phase(ode_class=ode, transcription=_radau(K, N)))
    ph.set_time_options(fix_initial=True, duration_bounds=(0.01, 1.0))
    ph.add_state("h", fix_initial=True, lower=h0, rate_source="hdot", targets=["h"])
    ph.add_state("v", fix_initial=True, lower=0.0, rate_source="vdot", targets=["v"])
    ph.add_state("m", fix_initial=True, lower=mf, upper=m0, rate_source="mdot", targets=["m"])
    ph.add_boundary_constraint("m", loc="final", equals=mf)
    _ctrl(ph, "T", 0.0, Tc * g0 * m0)
    ph.add_objective("h", loc="final", ref=-1.0)
    _finish(p, traj)
    s = np.linspace(0.0, 1.0, 21)
    ph.set_time_val(initial=0.0, duration=0.2)
    ph.set_state_val("h", h0 * np.ones_like(s), time_vals=0.2 * s)
    ph.set_state_val("v", s * (1 - s), time_vals=0.2 * s)
    ph.set_state_val("m", m0 + (mf - m0) * s, time_vals=0.2 * s)
    ph.set_control_val("T", 0.5 * Tc * g0 * m0 * np.ones_like(s), time_vals=0.2 * s)
    return p, "traj.phase0.timeseries.h", 1.0


# ----------------------------------------------------------------- Goddard (Betts, 3 phases)
def build_goddard_betts(K, N, driver="ipopt", tol=1e-8):
    from yapss_problems import BETTS as k, GODDARD_BETTS_GUESS

    def rhs(a):
        drag = k["sigma"] * a["v"] ** 2 * np.exp(-a["h"] / k["hr"])
        return {
            "hdot": a["v"],
            "vdot": (a["T"] - drag) / a["m"] - k["g"],
            "mdot": -a["T"] / k["c"],
            "sing": a["m"] * k["g"] - (1 + a["v"] / k["c"]) * drag,
        }

    ode = make_ode(rhs, ["h", "v", "m", "T"], ["hdot", "vdot", "mdot", "sing"])
    p = _problem(driver, tol)
    traj = dm.Trajectory()
    phases = []
    for i in range(3):
        ph = traj.add_phase("p%d" % i, dm.Phase(ode_class=ode, transcription=_radau(K, N)))
        if i == 0:
            ph.set_time_options(fix_initial=True, duration_bounds=(0.0, 100.0))
        else:
            ph.set_time_options(initial_bounds=(0.0, 100.0), duration_bounds=(0.0, 100.0))
        ph.add_state("h", fix_initial=(i == 0), lower=0.0, upper=20000.0, rate_source="hdot", targets=["h"])
        ph.add_state("v", fix_initial=(i == 0), lower=0.0, upper=10000.0, rate_source="vdot", targets=["v"])
        ph.add_state("m", fix_initial=(i == 0), lower=k["mf"], upper=k["m0"], rate_source="mdot", targets=["m"])
        if i == 1:
            _ctrl(ph, "T", 0.01 * k["Tm"], 0.99 * k["Tm"])
            ph.add_path_constraint("sing", equals=0.0)
        else:
            ph.add_parameter("T", val=k["Tm"] if i == 0 else 0.0, opt=False, static_target=False)
        phases.append(ph)
    phases[2].add_boundary_constraint("m", loc="final", equals=k["mf"])
    phases[2].add_objective("h", loc="final", ref=-1.0)
    traj.link_phases(["p0", "p1", "p2"], vars=["time", "h", "v", "m"])
    _finish(p, traj)
    for ph, (t0, t1, h0, h1, m0, m1, T) in zip(phases, GODDARD_BETTS_GUESS):
        ph.set_time_val(initial=t0, duration=t1 - t0)
        ph.set_state_val("h", [h0, h1])
        ph.set_state_val("v", [500.0, 500.0])
        ph.set_state_val("m", [m0, m1])
        if ph is phases[1]:
            ph.set_control_val("T", [T, T])
    return p, "traj.p2.timeseries.h", 1.0


# ----------------------------------------------------------------- minimum time to climb
def build_min_time_climb(K, N, driver="ipopt", tol=1e-8):
    from models.benchmarks import min_time_climb as mtc

    f = mtc.fits()
    g, isp, S, w0 = f.g0 / 1000.0, f.isp, f.S, f.w0

    def rhs(a):
        h, v, gamma, mass, alpha = a["h"], a["v"], a["gamma"], a["mass"], a["alpha"]
        mach = v / f.sound(h)
        qs = 0.5e3 * f.rho(h) * v**2 * S / w0
        cla = f.cla(mach)
        lift = qs * cla * alpha
        drag = qs * (f.cd0(mach) + f.eta(mach) * cla * alpha**2)
        thrust = 1000.0 * f.thrust(mach, h) / w0
        return {
            "hdot": v * np.sin(gamma),
            "vdot": g * ((thrust * np.cos(alpha) - drag) / mass - np.sin(gamma)),
            "gammadot": g / v * ((thrust * np.sin(alpha) + lift) / mass - np.cos(gamma)),
            "massdot": -thrust / isp,
        }

    ode = make_ode(rhs, ["h", "v", "gamma", "mass", "alpha"], ["hdot", "vdot", "gammadot", "massdot"])
    p = _problem(driver, tol)
    traj = dm.Trajectory()
    ph = traj.add_phase("phase0", dm.Phase(ode_class=ode, transcription=_radau(K, N)))
    ph.set_time_options(fix_initial=True, duration_bounds=mtc.TF_BOUNDS)
    ph.add_state("h", fix_initial=True, lower=0.0, upper=mtc.H_MAX, rate_source="hdot", targets=["h"])
    ph.add_state("v", fix_initial=True, lower=mtc.V_MIN, upper=mtc.V_MAX, rate_source="vdot", targets=["v"])
    ph.add_state(
        "gamma", fix_initial=True, lower=-mtc.GAMMA_MAX, upper=mtc.GAMMA_MAX, rate_source="gammadot", targets=["gamma"]
    )
    ph.add_state(
        "mass", fix_initial=True, lower=10.0 * f.g0 / w0, upper=45000.0 / w0, rate_source="massdot", targets=["mass"]
    )
    for s, val in (("h", mtc.HF), ("v", mtc.VF), ("gamma", 0.0)):
        ph.add_boundary_constraint(s, loc="final", equals=val)
    _ctrl(ph, "alpha", -mtc.ALPHA_MAX, mtc.ALPHA_MAX)
    ph.add_objective("time", loc="final")
    _finish(p, traj)
    ph.set_time_val(initial=0.0, duration=mtc.TF_GUESS)
    ph.set_state_val("h", [mtc.H0, mtc.HF])
    ph.set_state_val("v", [mtc.V0, mtc.VF])
    ph.set_state_val("gamma", [0.0, 0.0])
    ph.set_state_val("mass", [1.0, 1.0])
    ph.set_control_val("alpha", [0.0, 0.0])
    return p, "traj.phase0.timeseries.time", 1.0


PROBLEMS = {
    "brachistochrone": build_brachistochrone,
    "bryson_denham": build_bryson_denham,
    "hypersensitive": build_hypersensitive,
    "goddard": build_goddard,
    "goddard_betts": build_goddard_betts,
    "min_time_climb": build_min_time_climb,
}


def build(name, K, N, driver="ipopt", tol=1e-8, **kw):
    return PROBLEMS[name](K, N, driver, tol, **kw)
