"""The race's fixed-mesh problems written for pycollo (https://pypi.org/project/pycollo/).

Each ``build_<problem>(K, N)`` returns a ``pycollo.OptimalControlProblem`` stating the same
optimal-control problem as ``yapss_problems`` (same units, boundary conditions; pycollo
asks a finite box on every variable, given here wide enough not to bind), on K mesh
sections of N nodes (``number_mesh_sections``, ``number_mesh_section_nodes``; the graded
hyper-sensitive mesh as ``mesh_section_sizes``), one mesh iteration (no refinement),
exact second derivatives (``derivative_level = 2``), NLP tolerance 1e-8. Its guesses are
pycollo's: straight lines between the end values given. Written for this bench from
pycollo's documented interface.

``build_min_time_climb`` (raced by ``bench/race.py --hp`` only) states the F-4 minimum time to
climb of ``models/benchmarks/min_time_climb.py`` with our fits rebuilt in sympy by
``f4_fits`` (``python bench/peers/f4_fits.py --check`` compares its right-hand sides, as
pycollo processes them, with our model's).
"""

from __future__ import annotations

import math
import time

import numpy as np
import pycollo
import sympy as sym

__all__ = ["PROBLEMS", "solve"]


def _new(name):
    ocp = pycollo.OptimalControlProblem(name=name)
    return ocp, ocp.new_phase(name="A")


def build_brachistochrone(K, N, g=32.174, xf=1.0):
    x, y, v, u = sym.symbols("x y v u")
    ocp, ph = _new("brachistochrone")
    ph.state_variables = [x, y, v]
    ph.control_variables = [u]
    ph.state_equations = [v * sym.cos(u), v * sym.sin(u), g * sym.sin(u)]
    ph.auxiliary_data = {}
    opt = math.sqrt(math.pi * xf / g)
    yf = 2.0 * xf / math.pi
    b = ph.bounds
    b.initial_time = 0.0
    b.final_time = [1e-3 * opt, 100.0 * opt]
    b.state_variables = [[0, 10], [0, 10], [0, 50]]
    b.control_variables = [[0, math.pi / 2]]
    b.initial_state_constraints = [[0, 0], [0, 0], [0, 0]]
    b.final_state_constraints = [[xf, xf], [0, 10], [0, 50]]
    tf0 = math.sqrt(2.0 * math.hypot(xf, yf) ** 2 / (g * yf))
    ph.guess.time = np.array([0.0, tf0])
    ph.guess.state_variables = np.array([[0, xf], [0, yf], [0, math.sqrt(2 * g * yf)]])
    ph.guess.control_variables = np.array([[0.5 * math.pi, 0.0]])
    ocp.objective_function = ph.final_time_variable
    return ocp, ph, 1.0


def build_bryson_denham(K, N, ell=1.0 / 9.0):
    x, v, u = sym.symbols("x v u")
    ocp, ph = _new("bryson_denham")
    ph.state_variables = [x, v]
    ph.control_variables = [u]
    ph.state_equations = [v, u]
    ph.integrand_functions = [0.5 * u**2]
    ph.auxiliary_data = {}
    b = ph.bounds
    b.initial_time = 0.0
    b.final_time = 1.0
    b.state_variables = [[-10, ell], [-10, 10]]
    b.control_variables = [[-50, 50]]
    b.integral_variables = [[0, 100]]
    b.initial_state_constraints = [[0, 0], [1, 1]]
    b.final_state_constraints = [[0, 0], [-1, -1]]
    ph.guess.time = np.array([0.0, 1.0])
    ph.guess.state_variables = np.array([[0, 0], [1, -1]])
    ph.guess.control_variables = np.array([[-2, -2]])
    ph.guess.integral_variables = np.array([4])
    ocp.objective_function = ph.integral_variables[0]
    return ocp, ph, 1.0


def build_goddard(K, N, h0=1.0, v0=0.0, m0=1.0, g0=1.0, Tc=3.5, hc=500.0, vc=620.0, mc=0.6):
    h, v, m, T = sym.symbols("h v m T")
    c, mf, Dc = 0.5 * math.sqrt(g0 * h0), mc * m0, 0.5 * vc * m0 / g0
    ocp, ph = _new("goddard")
    ph.state_variables = [h, v, m]
    ph.control_variables = [T]
    drag = Dc * v**2 * sym.exp(-hc * (h - h0) / h0)
    ph.state_equations = [v, (T - drag) / m - g0 * (h0 / h) ** 2, -T / c]
    ph.auxiliary_data = {}
    b = ph.bounds
    b.initial_time = 0.0
    b.final_time = [0.01, 1.0]
    b.state_variables = [[h0, 2.0], [0, 2.0], [mf, m0]]
    b.control_variables = [[0, Tc * g0 * m0]]
    b.initial_state_constraints = [[h0, h0], [v0, v0], [m0, m0]]
    b.final_state_constraints = [[h0, 2.0], [0, 2.0], [mf, mf]]
    ph.guess.time = np.array([0.0, 0.2])
    ph.guess.state_variables = np.array([[h0, h0], [0, 0], [m0, mf]])
    ph.guess.control_variables = np.array([[0.5 * Tc * g0 * m0] * 2])
    ocp.objective_function = -ph.final_state_variables.h  # maximise h(tf)
    return ocp, ph, -1.0


def build_hypersensitive(K, N, tf=10000.0, x0=1.0, xf=1.5):
    y, u = sym.symbols("y u")
    ocp, ph = _new("hypersensitive")
    ph.state_variables = [y]
    ph.control_variables = [u]
    ph.state_equations = [-(y**3) + u]
    ph.integrand_functions = [0.5 * (y**2 + u**2)]
    ph.auxiliary_data = {}
    b = ph.bounds
    b.initial_time = 0.0
    b.final_time = tf
    b.state_variables = [[0, 2]]
    b.control_variables = [[-1, 8]]
    b.integral_variables = [[0, 2000]]
    b.initial_state_constraints = [[x0, x0]]
    b.final_state_constraints = [[xf, xf]]
    ph.guess.time = np.array([0.0, tf])
    ph.guess.state_variables = np.array([[x0, xf]])
    ph.guess.control_variables = np.array([[0.0, 0.0]])
    ph.guess.integral_variables = np.array([4])
    ocp.objective_function = ph.integral_variables[0]
    return ocp, ph, 1.0


def build_min_time_climb(K, N):
    """The F-4 minimum time to climb of ``models/benchmarks/min_time_climb.py``: same units
    (kft, kft/s, rad, m/m0, forces in W0; time in s), bounds, boundary conditions and fits --
    our closed forms rebuilt in sympy by ``f4_fits`` from our coefficients, constants as
    20-digit Floats (pycollo prints sympy expressions as text for CasADi: a Python float would
    be printed with 15 digits, 5e-12 relative off ours instead of 3e-13). The intermediate
    quantities are pycollo auxiliary data, so that CasADi shares them."""
    import f4_fits

    f = f4_fits.closed_forms(sqrt=sym.sqrt, num=lambda c: sym.Float(c, 20))
    bd = f.bounds
    h, v, gamma, mass, alpha = sym.symbols("h v gamma mass alpha")
    a, rho, M, qs, cla, lift, drag, thrust = sym.symbols("a rho M qs cla lift drag thrust")
    g, num = sym.Float(f.g0 / 1000.0, 20), lambda c: sym.Float(c, 20)  # kft/s^2
    ocp, ph = _new("min_time_climb")
    ph.state_variables = [h, v, gamma, mass]
    ph.control_variables = [alpha]
    ph.auxiliary_data = {
        a: f.sound(h),
        rho: f.rho(h),
        M: v / a,
        qs: num(0.5e3) * rho * v**2 * num(f.S) / num(f.w0),
        cla: f.cla(M),
        lift: qs * cla * alpha,
        drag: qs * (f.cd0(M) + f.eta(M) * cla * alpha**2),
        thrust: num(1000.0) * f.thrust(M, h) / num(f.w0),
    }
    ph.state_equations = [
        v * sym.sin(gamma),
        g * ((thrust * sym.cos(alpha) - drag) / mass - sym.sin(gamma)),
        g / v * ((thrust * sym.sin(alpha) + lift) / mass - sym.cos(gamma)),
        -thrust / num(f.isp),
    ]
    b = ph.bounds
    b.initial_time = 0.0
    b.final_time = list(bd.TF_BOUNDS)
    b.state_variables = [
        [0.0, bd.H_MAX],
        [bd.V_MIN, bd.V_MAX],
        [-bd.GAMMA_MAX, bd.GAMMA_MAX],
        [bd.MASS_MIN, bd.MASS_MAX],
    ]
    b.control_variables = [[-bd.ALPHA_MAX, bd.ALPHA_MAX]]
    b.initial_state_constraints = [[bd.H0, bd.H0], [bd.V0, bd.V0], [0.0, 0.0], [1.0, 1.0]]
    b.final_state_constraints = [[bd.HF, bd.HF], [bd.VF, bd.VF], [0.0, 0.0], [bd.MASS_MIN, bd.MASS_MAX]]
    ph.guess.time = np.array([0.0, bd.TF_GUESS])  # our initialize(): lines, gamma = alpha = 0, mass 1
    ph.guess.state_variables = np.array([[bd.H0, bd.HF], [bd.V0, bd.VF], [0.0, 0.0], [1.0, 1.0]])
    ph.guess.control_variables = np.array([[0.0, 0.0]])
    ocp.objective_function = ph.final_time_variable
    return ocp, ph, 1.0


def min_time_climb_rhs(points):
    """pycollo's right-hand sides of ``build_min_time_climb`` at ``points`` (rows h, v, gamma,
    mass, alpha), as pycollo computes them: its CasADi state equations after
    ``initialise()`` (the sympy -> CasADi conversion, auxiliary data substituted), with its
    variable scaling set to the identity (V = 1, r = 0)."""
    import casadi as ca

    ocp, ph, _ = build_min_time_climb(4, 4)
    ph.mesh.number_mesh_sections, ph.mesh.number_mesh_section_nodes = 4, 4
    ocp.settings.display_mesh_result_info = ocp.settings.display_mesh_result_graph = False
    ocp.initialise()
    y_eqn = ca.vertcat(*ocp._backend.p[0].y_eqn)
    syms = {s.name(): s for s in ca.symvar(y_eqn)}
    unit = [s for n, s in syms.items() if n.startswith("_V_")]
    zero = [s for n, s in syms.items() if n.startswith("_r_")]
    y_eqn = ca.substitute(y_eqn, ca.vertcat(*unit, *zero), ca.vertcat(*[1.0] * len(unit), *[0.0] * len(zero)))
    args = [syms.get(n, ca.SX.sym(n)) for n in ("_y0_P0", "_y1_P0", "_y2_P0", "_y3_P0", "_u0_P0")]
    fn = ca.Function("rhs", args, [y_eqn])
    return [np.asarray(fn(*p)).ravel().tolist() for p in points]


PROBLEMS = {
    "brachistochrone": build_brachistochrone,
    "bryson_denham": build_bryson_denham,
    "goddard": build_goddard,
    "hypersensitive": build_hypersensitive,
    "min_time_climb": build_min_time_climb,
}


def solve(problem, K, N, tol=1e-8, fractions=None):
    """Build, initialise (pycollo's symbolic processing and compilation) and solve one mesh;
    the race's result dict."""
    t0 = time.perf_counter()
    ocp, ph, sign = PROBLEMS[problem](K, N)
    if fractions is not None:
        widths = np.diff(np.asarray(fractions, float))
        ph.mesh.number_mesh_sections = len(widths)
        ph.mesh.mesh_section_sizes = widths / widths.sum()
    else:
        ph.mesh.number_mesh_sections = K
    ph.mesh.number_mesh_section_nodes = N
    s = ocp.settings
    s.max_mesh_iterations = 1
    s.nlp_tolerance = tol
    s.derivative_level = 2
    s.display_mesh_result_info = False
    s.display_mesh_result_graph = False
    ocp.initialise()
    build = time.perf_counter() - t0
    ocp.solve()
    total = time.perf_counter() - t0
    sol = ocp.solution
    solver = sol.backend.nlp_solver  # a CasADi nlpsol: its IPOPT's statistics
    stats = solver.stats()
    ok = bool(stats.get("success"))
    return dict(
        ok=ok,
        status="optimal" if ok else str(stats.get("return_status")),
        objective=sign * float(sol.objective),
        iterations=stats.get("iter_count"),
        n_vars=int(solver.nnz_in("x0")),
        n_cons=int(solver.nnz_in("lbg")),
        build=build,
        solve=total - build,
        total=total,
    )
