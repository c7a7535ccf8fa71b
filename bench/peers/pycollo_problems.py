"""The race's fixed-mesh problems written for pycollo (https://pypi.org/project/pycollo/).

Each ``build_<problem>(K, N)`` returns a ``pycollo.OptimalControlProblem`` stating the same
optimal-control problem as ``yapss_problems`` (same units, boundary conditions; pycollo
asks a finite box on every variable, given here wide enough not to bind), on K mesh
sections of N nodes (``number_mesh_sections``, ``number_mesh_section_nodes``; the graded
hyper-sensitive mesh as ``mesh_section_sizes``), one mesh iteration (no refinement),
exact second derivatives (``derivative_level = 2``), NLP tolerance 1e-8. Its guesses are
pycollo's: straight lines between the end values given. Written for this bench from
pycollo's documented interface.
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


PROBLEMS = {
    "brachistochrone": build_brachistochrone,
    "bryson_denham": build_bryson_denham,
    "goddard": build_goddard,
    "hypersensitive": build_hypersensitive,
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
