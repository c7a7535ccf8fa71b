"""Race the peers: pyomo_ucav.lgr against yapss and dymos on the same problems and meshes.

Run it in the peers' own environment (``bash bench/peers/setup.sh`` makes it)::

    bench/peers/.venv/bin/python bench/bench_peers.py --repeat 5 [--only goddard ...]

Every (problem, tool) pair runs in its own subprocess (a fresh interpreter, imports not
timed), so that the IPOPT copies of cyipopt-wheels and of CasADi (yapss) never share a
process and no tool's caches help another. Each run builds the problem from scratch and
solves it; the table gives the median over ``--repeat`` runs of build + solve time
(a pair whose first run takes longer than ``--slow`` seconds is run once), IPOPT (or
SLSQP) iterations, the NLP size as each tool states it, and the objective's relative
error against the published optimum. Tools:

* ``pyomo_ucav.lgr``: ``models/benchmarks`` (and the 3-phase Goddard model below),
  ``TransformationFactory('pyomo_ucav.lgr')`` on the uniform mesh K x N, in-process
  IPOPT through cyipopt (exact Hessian from ASL), tol 1e-8, IPOPT's default options;
* ``yapss``: ``bench/peers/yapss_problems.py``, LGR, CasADi derivatives (exact Hessian),
  tol 1e-8, yapss's defaults otherwise (it sets ``mu_strategy = adaptive``);
* ``dymos+ipopt``: ``bench/peers/dymos_problems.py``, ``Radau(num_segments=K, order=N)``,
  IPOPT through ``bench/peers/om_ipopt.py`` (L-BFGS Hessian, as with pyOptSparse), tol 1e-8;
* ``dymos+slsqp``: the same dymos model under ``ScipyOptimizeDriver(optimizer='SLSQP')``,
  tol 1e-8 (SLSQP's own criterion, a change in the objective).

The results and notes are written to ``bench/results_peers.md``.
"""

from __future__ import annotations

import argparse
import json
import math
import functools
import os
import platform
import re
import statistics
import subprocess
import sys
import tempfile
import time
import warnings
from pathlib import Path

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent
PEERS = HERE / "peers"
for _p in (str(ROOT), str(PEERS)):
    if _p not in sys.path:
        sys.path.insert(0, _p)

TOL = 1e-8

#: published optima (see models/benchmarks and /work/shared/reference/algorithms.md §3, §5)
REFERENCE = {
    "brachistochrone": (math.sqrt(math.pi / 32.174), "yapss: sqrt(pi x_f/g) = 0.312480130708665"),
    "bryson_denham": (4.0, "Bryson & Ho: 4/(9 l) = 4"),
    "goddard": (1.0128, "COPS normalised, OptimalControlProblems.jl: 1.0128 (5 digits)"),
    "goddard_betts": (18550.8718638, "yapss 3-phase Betts Goddard: 18550.8718638 ft"),
    "min_time_climb": (320.45, "yapss: 320.45 s (its fits; ours converge to 320.400 s)"),
    "min_time_climb_shipped": (320.45, "yapss: 320.45 s"),
    "hypersensitive": (3.36206, "GPOPS-II via pycollo: 3.36206 (asymptotic 3.3620569)"),
}


def hypersensitive_fractions():
    """Breakpoints graded towards both boundary layers (30 intervals, smallest 0.25 s)."""
    from models.benchmarks.hypersensitive import boundary_layer_mesh

    return boundary_layer_mesh(10000.0, first=0.25, ratio=2.0)


#: (problem, K intervals, N points per interval); K = None: the graded hypersensitive mesh
CASES = [
    ("brachistochrone", 4, 8),
    ("bryson_denham", 10, 6),
    ("goddard", 10, 6),
    ("goddard_betts", 10, 6),
    ("min_time_climb", 10, 6),
    ("min_time_climb_shipped", 10, 6),
    ("hypersensitive", None, 8),
]
TOOLS = ("pyomo_ucav.lgr", "yapss", "dymos+ipopt", "dymos+slsqp")
#: pairs not raced, and why (written into the table)
SKIP = {
    ("min_time_climb_shipped", "pyomo_ucav.lgr"): "yapss's own example only",
    ("min_time_climb_shipped", "dymos+ipopt"): "yapss's own example only",
    ("min_time_climb_shipped", "dymos+slsqp"): "yapss's own example only",
    ("goddard_betts", "dymos+ipopt"): "n/a: see note 6",
    ("goddard_betts", "dymos+slsqp"): "n/a: see note 6",
}


# ---------------------------------------------------------------- Goddard, Betts, 3 phases
def _betts_drag(m, p, t):
    import pyomo.environ as pe
    from yapss_problems import BETTS as k

    return k["sigma"] * m.v[p, t] ** 2 * pe.exp(-m.h[p, t] / k["hr"])


def _betts_rhs(m, p, t):
    """(dh, dv, dm) / d(normalised time) of phase p: the phase duration times f."""
    from yapss_problems import BETTS as k

    dur = m.t1[p] - m.t0[p]
    return (
        dur * m.v[p, t],
        dur * ((m.T[p, t] - _betts_drag(m, p, t)) / m.mass[p, t] - k["g"]),
        -dur * m.T[p, t] / k["c"],
    )


def build_goddard_betts_pyomo():
    """Betts' 3-phase Goddard rocket as one pyomo.dae model (the same NLP as yapss's).

    One normalised ContinuousSet ``t`` in [0, 1] serves the three phases: every state and
    the control are indexed by (phase, t), each phase has its own start and end time
    ``t0[p]``, ``t1[p]`` (Vars in [0, 100] s), so ``d x[p, t]/dt = (t1[p] - t0[p]) f``, and
    event constraints link the phases (time and states continuous). Phase 0 burns at full
    thrust, phase 1 is the singular arc (path constraint m g - (1 + v/c) D = 0 at the
    collocation points, T in [0.01, 0.99] Tm), phase 2 coasts. Maximise h at the end.
    Units ft, lb, s; the constants are ``yapss_problems.BETTS``.
    """
    import pyomo.environ as pe
    from pyomo.dae import ContinuousSet, DerivativeVar
    from yapss_problems import BETTS as k

    m = pe.ConcreteModel(name="goddard_betts")
    m.t = ContinuousSet(bounds=(0.0, 1.0))
    m.P = pe.Set(initialize=[0, 1, 2], ordered=True)
    m.t0 = pe.Var(m.P, bounds=(0.0, 100.0))
    m.t1 = pe.Var(m.P, bounds=(0.0, 100.0))
    m.h = pe.Var(m.P, m.t, bounds=(0.0, 20000.0))
    m.v = pe.Var(m.P, m.t, bounds=(0.0, 10000.0))
    m.mass = pe.Var(m.P, m.t, bounds=(k["mf"], k["m0"]))
    # thrust: T = Tm in phase 0, [0.01, 0.99] Tm on the singular arc, 0 in phase 2, as
    # bounds (a rule, so that the points the discretisation adds get them too)
    tb = {0: (k["Tm"], k["Tm"]), 1: (0.01 * k["Tm"], 0.99 * k["Tm"]), 2: (0.0, 0.0)}
    m.T = pe.Var(m.P, m.t, bounds=lambda m, p, t: tb[p])
    m.dhdt = DerivativeVar(m.h, wrt=m.t)
    m.dvdt = DerivativeVar(m.v, wrt=m.t)
    m.dmassdt = DerivativeVar(m.mass, wrt=m.t)

    m.ode_h = pe.Constraint(m.P, m.t, rule=lambda m, p, t: m.dhdt[p, t] == _betts_rhs(m, p, t)[0])
    m.ode_v = pe.Constraint(m.P, m.t, rule=lambda m, p, t: m.dvdt[p, t] == _betts_rhs(m, p, t)[1])
    m.ode_mass = pe.Constraint(m.P, m.t, rule=lambda m, p, t: m.dmassdt[p, t] == _betts_rhs(m, p, t)[2])

    def singular(m, t):
        if t == m.t.last():  # LGR: the interval end is not a collocation point (as in yapss)
            return pe.Constraint.Skip
        return m.mass[1, t] * k["g"] - (1 + m.v[1, t] / k["c"]) * _betts_drag(m, 1, t) == 0

    m.singular = pe.Constraint(m.t, rule=singular)

    m.t0[0].fix(0.0)
    m.h[0, 0].fix(0.0)
    m.v[0, 0].fix(0.0)
    m.mass[0, 0].fix(k["m0"])
    m.duration = pe.Constraint(m.P, rule=lambda m, p: m.t1[p] - m.t0[p] >= 0)  # as yapss
    m.link_t = pe.Constraint([0, 1], rule=lambda m, p: m.t1[p] == m.t0[p + 1])
    m.link_h = pe.Constraint([0, 1], rule=lambda m, p: m.h[p, 1] == m.h[p + 1, 0])
    m.link_v = pe.Constraint([0, 1], rule=lambda m, p: m.v[p, 1] == m.v[p + 1, 0])
    m.link_m = pe.Constraint([0, 1], rule=lambda m, p: m.mass[p, 1] == m.mass[p + 1, 0])
    m.mass_final = pe.Constraint(expr=m.mass[2, 1] == k["mf"])
    m.obj = pe.Objective(expr=m.h[2, 1], sense=pe.maximize)
    return m


def initialize_goddard_betts_pyomo(m):
    """yapss's guess (linear in each phase, v = 500 ft/s), derivatives from the ODEs."""
    import pyomo.environ as pe
    from yapss_problems import GODDARD_BETTS_GUESS

    for p, (t0, t1, h0, h1, m0, m1, T) in enumerate(GODDARD_BETTS_GUESS):
        if not m.t0[p].fixed:
            m.t0[p].set_value(t0)
        m.t1[p].set_value(t1)
        for t in m.t:
            for var, val in ((m.h, h0 + (h1 - h0) * t), (m.v, 500.0), (m.mass, m0 + (m1 - m0) * t), (m.T, T)):
                if not var[p, t].fixed:
                    var[p, t].set_value(val)
    for p in m.P:
        for t in m.t:
            for name, rhs in zip(("h", "v", "mass"), _betts_rhs(m, p, t)):
                dvar = getattr(m, "d%sdt" % name)
                if (p, t) in dvar:
                    dvar[p, t].set_value(pe.value(rhs))


# ---------------------------------------------------------------- one run of each tool
def _mesh_args(problem, K, N):
    if K is None:
        fr = hypersensitive_fractions()
        return len(fr) - 1, N, fr
    return K, N, None


def _ipopt_log(path):
    """(iterations, n_vars, n_cons, banner) from an IPOPT output file."""
    txt = Path(path).read_text(errors="replace")
    it = re.findall(r"Number of Iterations\.*:\s*(\d+)", txt)
    nv = re.findall(r"Total number of variables\.*:\s*(\d+)", txt)
    ne = re.findall(r"Total number of equality constraints\.*:\s*(\d+)", txt)
    ni = re.findall(r"Total number of inequality constraints\.*:\s*(\d+)", txt)
    ban = re.findall(r"This is Ipopt version ([^\n]*)", txt)
    ls = re.findall(r"running with linear solver (.*?)\.?\n", txt)
    return (
        int(it[-1]) if it else None,
        int(nv[-1]) if nv else None,
        int(ne[-1]) + int(ni[-1]) if ne and ni else None,
        (ban[-1].split(",")[0] + (" / " + ls[-1] if ls else "")) if ban else None,
    )


def run_ours(problem, K, N):
    import pyomo.environ as pe
    import pyomo_ucav as pu

    K, N, fr = _mesh_args(problem, K, N)
    t0 = time.perf_counter()
    if problem == "goddard_betts":
        m = build_goddard_betts_pyomo()
        init = initialize_goddard_betts_pyomo
    else:
        import importlib

        mod = importlib.import_module("models.benchmarks." + problem)
        m = mod.build()
        # no derivative start values: the solve eliminates the derivative variables (cyipopt)
        init = functools.partial(mod.initialize, derivatives=False)
    mesh = pu.Mesh(fr, N) if fr is not None else pu.Mesh.uniform(K, N)
    pe.TransformationFactory("pyomo_ucav.lgr").apply_to(m, wrt=m.t, mesh=mesh)
    init(m)
    build = time.perf_counter() - t0
    res = pu.solve(m, options={"tol": TOL})
    total = time.perf_counter() - t0
    return dict(
        ok=res.ok,
        status=res.status,
        objective=res.objective,
        iterations=res.iterations,
        n_vars=res.n_variables,
        n_cons=res.n_constraints,
        build=build,
        solve=res.wall_time,
        total=total,
    )


def run_yapss(problem, K, N, log=True):
    """yapss's build + solve. ``log``: IPOPT also writes its output file (print level 5), read
    for the iterations and the NLP size (yapss reports neither); without it those are None and
    the timed span holds no file writing (ours writes none: `race.py` times runs without it)."""
    import yapss_problems as yp

    K, N, fr = _mesh_args(problem, K, N)
    kw = {"breakpoints": fr} if fr is not None else {}
    with tempfile.TemporaryDirectory() as tmp:
        path = os.path.join(tmp, "ipopt.out")
        t0 = time.perf_counter()
        ocp = yp.build(problem, K, N, TOL, **kw)
        if log:
            ocp.ipopt_options.output_file = path
            ocp.ipopt_options.file_print_level = 5
        build = time.perf_counter() - t0
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            sol = ocp.solve()
        total = time.perf_counter() - t0
        it, nv, nc, banner = _ipopt_log(path) if log else (None, None, None, None)
    status = int(sol.nlp_info.ipopt_status)
    return dict(
        ok=status in (0, 1),
        status={0: "optimal", 1: "acceptable"}.get(status, str(status)),
        objective=float(sol.objective),
        iterations=it,
        n_vars=nv,
        n_cons=nc,
        build=build,
        solve=total - build,
        total=total,
        ipopt=banner,
    )


def run_dymos(problem, K, N, driver):
    import numpy as np
    import dymos_problems as dp

    K, N, fr = _mesh_args(problem, K, N)
    kw = {"breakpoints": fr} if fr is not None else {}
    t0 = time.perf_counter()
    p, path, _ = dp.build(problem, K, N, driver=driver, tol=TOL, **kw)
    build = time.perf_counter() - t0
    res = p.run_driver()
    total = time.perf_counter() - t0
    drv = p.driver
    nv = sum(np.size(v) for v in drv.get_design_var_values().values())
    nc = sum(np.size(v) for v in drv.get_constraint_values().values())
    obj = float(np.asarray(p.get_val(path)).ravel()[-1])
    if driver == "ipopt":
        it, status = drv.ipopt_iterations, drv.ipopt_message
        ok = drv.ipopt_status in (0, 1)
        status = "optimal" if drv.ipopt_status == 0 else status
    else:
        r = getattr(drv, "_scipy_optimize_result", None)
        it = int(getattr(r, "nit", 0)) if r is not None else None
        ok = bool(res.success)
        status = "optimal" if ok else (str(getattr(r, "message", "failed")) if r else "failed")
    return dict(
        ok=ok,
        status=status,
        objective=obj,
        iterations=it,
        n_vars=nv,
        n_cons=nc,
        build=build,
        solve=total - build,
        total=total,
    )


def run_tool(problem, tool, K, N):
    if tool == "pyomo_ucav.lgr":
        return run_ours(problem, K, N)
    if tool == "yapss":
        return run_yapss(problem, K, N)
    if tool == "dymos+ipopt":
        return run_dymos(problem, K, N, "ipopt")
    if tool == "dymos+slsqp":
        return run_dymos(problem, K, N, "slsqp")
    raise ValueError(tool)


def worker(problem, tool, K, N, repeat, slow):
    """Runs in a subprocess: import the tool, run it ``repeat`` times, print JSON."""
    warnings.simplefilter("ignore")
    import logging

    logging.getLogger("pyomo_ucav").setLevel(logging.ERROR)
    logging.getLogger("pyomo").setLevel(logging.ERROR)
    if tool == "pyomo_ucav.lgr":
        import pyomo_ucav  # noqa: F401
    elif tool == "yapss":
        import yapss_problems  # noqa: F401
    else:
        import dymos_problems  # noqa: F401
    runs = []
    for i in range(repeat):
        out = run_tool(problem, tool, K, N)
        runs.append(out)
        if out["total"] > slow:
            break
    last = dict(runs[-1])
    for key in ("build", "solve", "total"):
        last[key] = statistics.median(r[key] for r in runs)
    last["runs"] = len(runs)
    print("@@RESULT " + json.dumps(last), flush=True)


def race(problem, tool, K, N, repeat, slow, timeout):
    cmd = [
        sys.executable,
        __file__,
        "--worker",
        problem,
        tool,
        str(K),
        str(N),
        "--repeat",
        str(repeat),
        "--slow",
        str(slow),
    ]
    with tempfile.TemporaryDirectory(prefix="bench_peers_") as work:
        # OpenMDAO writes <problem>_out folders into its work dir: keep them out of the repo
        env = dict(os.environ, OPENMDAO_REPORTS="0", OPENMDAO_WORKDIR=work, PYTHONWARNINGS="ignore")
        try:
            cp = subprocess.run(cmd, capture_output=True, text=True, timeout=timeout, env=env, cwd=work)
        except subprocess.TimeoutExpired:
            return {"ok": False, "status": "timeout (%d s)" % timeout}
    for line in cp.stdout.splitlines():
        if line.startswith("@@RESULT "):
            return json.loads(line[len("@@RESULT ") :])
    tail = (cp.stderr or cp.stdout).strip().splitlines()[-1:] or ["no output"]
    return {"ok": False, "status": "error: " + tail[0][:120]}


# ---------------------------------------------------------------- table
HEAD = "| problem | tool | mesh K x N | NLP vars x cons | iter | build + solve s | runs | objective | rel. error |"


def row(problem, tool, K, N, r):
    mesh = "%dx%d" % (K, N) if K else "graded %dx%d" % (len(hypersensitive_fractions()) - 1, N)
    if "objective" not in r:
        return "| %s | %s | %s | | | | | %s | |" % (problem, tool, mesh, r["status"])
    ref = REFERENCE[problem][0]
    err = abs(r["objective"] - ref) / abs(ref)
    size = "%sx%s" % (r.get("n_vars"), r.get("n_cons"))
    status = r["status"]
    for long, short in (
        ("Maximum number of iterations", "max_iter"),
        ("Iteration limit reached", "maxiter"),
        ("too few degrees of freedom", "too few degrees of freedom"),
    ):
        if long in status:
            status = short
    flag = "" if r["ok"] else " (%s)" % status[:60]
    return "| %s | %s | %s | %s | %s | %.3f | %d | %.10g | %.2e%s |" % (
        problem,
        tool,
        mesh,
        size,
        r.get("iterations"),
        r["total"],
        r.get("runs", 1),
        r["objective"],
        err,
        flag,
    )


def machine():
    cpu = ""
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    import importlib.metadata as md

    vers = []
    for p in ("pyomo", "cyipopt-wheels", "yapss", "casadi", "dymos", "openmdao", "numpy", "scipy"):
        try:
            vers.append("%s %s" % (p, md.version(p)))
        except md.PackageNotFoundError:
            vers.append("%s (not installed)" % p)
    try:
        import cyipopt

        ipopt = "IPOPT %s (cyipopt-wheels)" % ".".join(map(str, cyipopt.IPOPT_VERSION))
    except Exception:  # noqa: BLE001
        ipopt = "IPOPT (cyipopt unavailable)"
    return (
        "%s; %d cores (os.cpu_count); %s; Python %s; %s"
        % (
            cpu or platform.processor() or platform.machine(),
            os.cpu_count() or 0,
            platform.platform(),
            platform.python_version(),
            ipopt,
        ),
        ", ".join(vers),
    )


NOTES = """
## Notes: what is and is not the same

1. **Mesh.** Every tool gets the same K equal intervals of N LGR collocation points (yapss
   `spectral_method = 'lgr'`, its default is 'lgl'; dymos `Radau(num_segments=K, order=N)`:
   N LGR nodes plus the segment end, states shared at segment ends, controls at the N
   collocation nodes). Goddard (Betts) has K x N in each of its 3 phases. The
   hyper-sensitive problem (t_f = 10000) uses the same graded breakpoints in all tools
   (`boundary_layer_mesh(10000, first=0.25, ratio=2.0)`: 30 intervals, 0.25 s at both ends);
   on a uniform mesh no tool resolves its boundary layers. dymos's controls get
   `continuity=False, rate_continuity=False` (its defaults add continuity constraints that
   the other two do not have).
2. **NLP size** is each tool's own count, so it is not comparable one to one:
   ours is PyNumero's (free variables, with the derivative variables dx/dt at every
   collocation point and the ODE equalities that define them; yapss and dymos substitute
   them, hence about one variable and one constraint more per state and point), yapss's
   is IPOPT's (variables fixed by equal bounds removed), dymos's is the driver's design
   variables and constraints. **iter** is IPOPT's iteration count (SLSQP's `nit` for
   dymos+slsqp).
3. **Derivatives.** Ours: exact first and second derivatives from ASL. yapss: exact
   first and second derivatives from CasADi (`derivatives.method = 'auto'`); its shipped
   climb example uses central differences. dymos: complex-step partials with partial
   coloring, total derivatives from OpenMDAO's colored linear solves, **no Hessian**, so
   IPOPT runs with `hessian_approximation = limited-memory` (what dymos gets through
   pyOptSparse too). Control experiment with our own engine and
   `hessian_approximation = limited-memory` (same meshes, tol 1e-8, max_iter 3000):
   Goddard (COPS) and hyper-sensitive also stop at max_iter (h_f = 1.00520, J = 93.8),
   Bryson-Denham converges in 27 iterations, the climb in 131. So dymos+ipopt's failures
   on Goddard and the hyper-sensitive problem are the L-BFGS Hessian, not the driver;
   on the climb dymos's NLP (its own scaling of defects and time) also fails with L-BFGS
   where ours converges.
4. **IPOPT builds and options.** Ours and dymos+ipopt: IPOPT 3.14.11 with MUMPS 5.5.1
   from cyipopt-wheels; yapss: the IPOPT 3.14.11 with MUMPS 5.4.1 that CasADi 3.7.2
   bundles (yapss drives it through its own ctypes interface; outside conda it does not
   use cyipopt). All at `tol = 1e-8`, IPOPT defaults otherwise, except that yapss always
   sets `mu_strategy = adaptive` and `nlp_scaling_method = user-scaling` (scale factors 1
   here), while ours and dymos+ipopt use IPOPT's monotone mu and gradient-based scaling.
   dymos+slsqp: SciPy's dense SLSQP, `maxiter = 500`, and its `tol = 1e-8` is SciPy's
   `ftol` (a change in the objective), not a KKT tolerance.
5. **Problem definitions.** The yapss and dymos versions (`bench/peers/yapss_problems.py`,
   `bench/peers/dymos_problems.py`) are written from the pyomo.dae models in
   `models/benchmarks` with their units, bounds, boundary conditions and initial guesses.
   * brachistochrone: x_f = 1 ft, y_f free, g = 32.174, u in [0, pi/2] (yapss's own
     example has u in [-pi/2, pi/2] and y, v >= 0; same optimum).
   * Bryson-Denham: x <= 1/9 is a Constraint at every node in ours and a state bound at
     every state node in yapss and dymos (the same points).
   * goddard: the COPS normalised rocket of `models/benchmarks/goddard.py`, written for
     yapss and dymos here (yapss ships only Betts' version). The published 1.0128 has five
     digits: ours and yapss converge to 1.012836 at 10x6, so their 3.6e-5 is that
     rounding plus the singular arc's slow convergence, not a difference between them.
   * goddard_betts: yapss's 3-phase Betts problem (ft, lb, s; T = Tm, singular arc with
     the path constraint m g - (1 + v/c) D = 0 and T in [0.01, 0.99] Tm, coast; phase
     times in [0, 100] s, durations >= 0 as yapss imposes by default), written for yapss
     and as a pyomo.dae model in `bench/bench_peers.py` (one normalised time set, states
     indexed by (phase, t), the path constraint at the collocation points as in yapss).
     J* = 18550.8718638 ft.
   * min_time_climb: all three tools use the same closed-form fits
     (`models.benchmarks.min_time_climb.fits()`: cubic RBF thrust, yapss's shaped aero
     splines, the GPOPS-II atmosphere table; they accept Pyomo, CasADi and complex numpy
     arguments) in the same units (kft, kft/s, W0). That model's converged optimum is
     320.400 s (320.431 at 10x6), so its error against yapss's published 320.45 s is the
     fits', identical in all tools. `min_time_climb_shipped` is yapss's own example
     (`yapss.examples.minimum_time_to_climb.setup()`: its 5-kft atmosphere table, SciPy
     splines and RBF, central differences, its scaling) with only the mesh, LGR and
     tol changed.
   * hypersensitive: x(0) = 1, x(10000) = 1.5; the published 3.36206 has six digits, the
     asymptotic value is 3.3620569, which every converged row reaches: the 9.2e-7 is
     the reference's rounding.
6. **Not raced.** Goddard (Betts) with dymos: dymos evaluates a path constraint at every
   node, both copies of each segment end and the phase's last node included, so the
   states-only singular-arc equality is imposed at 70 nodes on 61 state nodes (60 in
   yapss and ours, the collocation points): IPOPT stops at once with "too few degrees of
   freedom" (619 equalities-and-inequalities on 611 variables). GPOPS-II is MATLAB and
   commercial: not installable here. pyOptSparse (dymos's usual route to IPOPT and SNOPT)
   is not on PyPI, hence `bench/peers/om_ipopt.py`.
7. **Timing.** build + solve = building the problem (the pyomo model, its transformation
   and guess; yapss's `Problem`; dymos's `Problem.setup()` and initial values) plus
   solving it (yapss: its CasADi functions, the NLP and IPOPT; dymos: `final_setup`,
   total coloring and the driver). Each (problem, tool) pair runs in a fresh process
   whose imports are not timed; the first run of a process pays one-time costs (the
   climb's fits are built once per process and cached, for every tool alike), which
   the median over 5 runs leaves out. A pair whose first run took more than 30 s ran once.
   The machine is 2 cores shared with other work (load average about 3 during the runs):
   the same pair varied by up to 4x between sessions (dymos+slsqp brachistochrone 6.9 s
   and 27.0 s), so read orders of magnitude, not small differences. The slow dymos rows
   come from the first full run (`--keep` keeps them in `bench/peers/results_peers.json`),
   the others from a re-run after the engine commit named in the footer.
8. **Converged or not.** A row without a status converged by its solver's own test.
   dymos+slsqp's Goddard "success" (1.0127604) is SLSQP's `ftol` test stopping 7.5e-5
   below the KKT point that the IPOPT tools reach (1.0128362); its climb stopped at
   `maxiter = 500` (321.06 s). dymos+ipopt's failures are at IPOPT's max_iter = 3000.
"""


def engine_version():
    """Our package's version and git commit (with '+dirty' for uncommitted changes)."""
    import pyomo_ucav

    try:
        rev = subprocess.run(
            ["git", "rev-parse", "--short", "HEAD"], cwd=ROOT, text=True, capture_output=True
        ).stdout.strip()
        dirty = subprocess.run(
            ["git", "status", "--porcelain", "pyomo_ucav"], cwd=ROOT, text=True, capture_output=True
        ).stdout.strip()
    except OSError:
        rev, dirty = "", ""
    return "pyomo_ucav %s (commit %s%s)" % (pyomo_ucav.__version__, rev or "?", "+dirty" if dirty else "")


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--repeat", type=int, default=5)
    ap.add_argument(
        "--slow", type=float, default=30.0, help="a pair whose first run takes longer than this many s runs once"
    )
    ap.add_argument("--timeout", type=float, default=1200.0, help="per (problem, tool), s")
    ap.add_argument("--only", nargs="*", help="problems to run")
    ap.add_argument("--tools", nargs="*", default=list(TOOLS))
    ap.add_argument(
        "--keep", action="store_true", help="take the pairs not run now from --json (e.g. the slow dymos rows)"
    )
    ap.add_argument(
        "--json",
        default=str(PEERS / "results_peers.json"),
        help="every pair's result, read by --keep, rewritten after each run",
    )
    ap.add_argument("--out", default=str(HERE / "results_peers.md"))
    ap.add_argument("--worker", nargs=4, metavar=("PROBLEM", "TOOL", "K", "N"))
    args = ap.parse_args(argv)
    if args.worker:
        problem, tool, K, N = args.worker
        worker(problem, tool, None if K == "None" else int(K), int(N), args.repeat, args.slow)
        return
    stored = {}
    if args.keep and Path(args.json).exists():
        stored = json.loads(Path(args.json).read_text())
    lines = [HEAD, "|" + "---|" * 9]
    print(HEAD, flush=True)
    for problem, K, N in CASES:
        for tool in TOOLS:
            key = "%s|%s" % (problem, tool)
            if (problem, tool) in SKIP:
                mesh = "%dx%d" % (K, N) if K else "graded"
                line = "| %s | %s | %s | | | | | %s | |" % (problem, tool, mesh, SKIP[(problem, tool)])
                if SKIP[(problem, tool)].startswith("yapss's own"):
                    continue
            elif (not args.only or problem in args.only) and tool in args.tools:
                r = race(problem, tool, K, N, args.repeat, args.slow, args.timeout)
                r["engine"] = engine_version() if tool == "pyomo_ucav.lgr" else None
                r["date"] = time.strftime("%Y-%m-%d")
                stored[key] = r
                line = row(problem, tool, K, N, r)
            elif key in stored:
                line = row(problem, tool, K, N, stored[key])
            else:
                continue
            print(line, flush=True)
            lines.append(line)
    Path(args.json).write_text(json.dumps(stored, indent=1, sort_keys=True) + "\n")
    host, vers = machine()
    eng = sorted({r.get("engine") for r in stored.values() if r.get("engine")})
    dates = sorted({r.get("date") for r in stored.values() if r.get("date")})
    footer = (
        "\nbuild + solve: median over the runs (max %d; a pair whose first run took more "
        "than %.0f s ran once), each pair in a fresh subprocess, imports not timed.\n\n"
        "Machine: %s.\n\nPackages: %s; %s; run %s.\n"
        % (args.repeat, args.slow, host, vers, ", ".join(eng) or engine_version(), ", ".join(dates))
    )
    ipopt_banner = next((r.get("ipopt") for r in stored.values() if r.get("ipopt")), None)
    if ipopt_banner:
        footer += "\nyapss's IPOPT (bundled with CasADi): %s.\n" % ipopt_banner
    print(footer)
    title = (
        "# Peers raced: pyomo_ucav.lgr vs yapss vs dymos\n\n"
        "`bench/peers/.venv/bin/python bench/bench_peers.py --repeat %d` "
        "(environment: `bash bench/peers/setup.sh`). Relative error against the "
        "published optimum (see note 5 for what each reference is).\n\n" % args.repeat
    )
    Path(args.out).write_text(title + "\n".join(lines) + "\n" + footer + NOTES)
    print("written to %s" % args.out)


if __name__ == "__main__":
    main()
