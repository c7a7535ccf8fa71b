"""The race: pyomo_ucav against its peers, problem by problem, as a script and warm.

One command sets up the peers' own environment (``bench/peers/setup.sh``: never the
package's ``.venv``) and races, interleaved (A B C ... A B C ...), every tool on the
same problems and the same K x N points:

    python bench/race.py [--rounds 5] [--only goddard ...] [--tools ours pyomo.dae ...] [--hp]

(run with any Python: it re-executes itself in ``bench/peers/.venv``). Every run is a
fresh process, timed twice:

* **script**: from spawning the interpreter to the answer (start-up, imports, build,
  solve), what a user running a script waits for;
* **warm**: a second build + solve in the same process (imports and caches warm), what a
  study of many solves pays per solve.

Printed and written: ``bench/results_race.md`` (the table: tool, problem, objective and
its error against the published optimum, NLP size, IPOPT iterations, script and warm
medians with their spread, ratio to ours), ``bench/results_race.csv`` (every run) and
``bench/race.png`` (script and warm time per problem and tool, log scale).

Tools (each where its environment has it; a missing one is said so, with how to get it):

* ``ours``: ``pyomo_ucav.lgr`` on ``models/benchmarks``, in-process IPOPT (cyipopt), the
  NLP from compiled templates where the model allows (the default backend);
* ``pyomo.dae``: the same Pyomo models discretised by ``dae.collocation``
  (``LAGRANGE-RADAU``, the same K x N; finite-element boundaries at the graded mesh for
  the hyper-sensitive problem) and solved by Pyomo's ``SolverFactory('cyipopt')``. Its
  ``Integral`` is the trapezoidal rule over the points (pyomo.dae has no other), so a
  Lagrange cost is less accurate than the collocation itself;
* ``rockit``: ``bench/peers/rockit_problems.py``, ``DirectCollocation`` (Radau, K x N;
  controls piecewise constant per interval, rockit's way; the graded hyper-sensitive mesh
  is run on K equal intervals), CasADi's exact derivatives and bundled IPOPT;
* ``yapss``, ``dymos+ipopt``, ``dymos+slsqp``: ``bench/peers/yapss_problems.py`` and
  ``dymos_problems.py`` through ``bench/bench_peers.py``'s runners (see its notes: dymos
  has no pyOptSparse from PyPI, so SciPy's SLSQP and a small cyipopt driver);
* ``mpopt``: ``bench/peers/mpopt_problems.py``, LGR on K segments of order N (the graded
  mesh as its segment widths), CasADi's exact derivatives and bundled IPOPT; it needs
  Python 3.12, so it runs in ``bench/peers/.venv312``, which the set-up makes when it
  finds a ``python3.12`` (on PATH or in pyenv), else the table says how.

* ``pycollo``: ``bench/peers/pycollo_problems.py``, K mesh sections of N nodes (the graded
  mesh as section sizes), one mesh iteration, exact second derivatives; its build time
  includes its symbolic processing and compilation (``initialise``).

``--hp``: the hp race, from 4 intervals x 4 points to mesh tolerance 1e-6, ours (the ph
rule) against the peers that refine -- pycollo (its mesh refinement) and mpopt
(``mpopt_h_adaptive``) -- each with its own error measure, so the table's error against
the published optimum is what compares them (with each tool's mesh count, summed IPOPT
iterations and final own error); on the four problems above and the minimum time to climb
(``HP_PROBLEMS``: the F-4 of ``models/benchmarks/min_time_climb.py``, whose fits pycollo and
mpopt rebuild from ours through ``bench/peers/f4_fits.py``); written to
``bench/results_race_hp.md``, ``.csv`` and ``bench/race_hp.png`` (``--out``, ``--csv``,
``--plot`` for other paths, e.g. for a partial race).

All tools solve to IPOPT tol 1e-8 (SLSQP: its own 1e-8); the objectives are compared
with the published optima of ``bench/bench_peers.py``'s ``REFERENCE``.
"""

from __future__ import annotations

import argparse
import functools
import csv
import json
import math
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent
PEERS = HERE / "peers"
PEERS_PY = PEERS / ".venv" / "bin" / "python"
#: mpopt needs Python 3.12: its own environment (`setup_mpopt`)
PEERS312 = PEERS / ".venv312"
PEERS312_PY = PEERS312 / "bin" / "python"
MPOPT_PINS = ("mpopt==1.0.2", "casadi==3.8.2", "pyomo==6.11.0")

#: (problem, K intervals, N points); K None: the graded hyper-sensitive mesh (bench_peers)
PROBLEMS = [("brachistochrone", 4, 8), ("bryson_denham", 10, 6), ("goddard", 10, 6), ("hypersensitive", None, 8)]
#: the hp race's problems (``--hp``; each from 4 x 4, the K x N here unused): the fixed-mesh
#: race's and the minimum time to climb (written for pycollo and mpopt only)
HP_PROBLEMS = PROBLEMS + [("min_time_climb", 4, 4)]
TOOLS = ("ours", "pyomo.dae", "yapss", "mpopt", "pycollo", "rockit", "dymos+ipopt", "dymos+slsqp")
#: the tools with mesh refinement, raced by ``--hp``
HP_TOOLS = ("ours", "pycollo", "mpopt")
#: bench_peers' names of the tools it runs
PEER_NAME = {"ours": "pyomo_ucav.lgr", "yapss": "yapss", "dymos+ipopt": "dymos+ipopt", "dymos+slsqp": "dymos+slsqp"}


# ---------------------------------------------------------------- in the child process
def run_dae(problem, K, N):
    """``dae.collocation`` (LAGRANGE-RADAU) on the benchmark's Pyomo model, Pyomo's cyipopt."""
    import importlib

    import pyomo.environ as pe

    import bench_peers as bp

    t0 = time.perf_counter()
    mod = importlib.import_module("models.benchmarks." + problem)
    K, N, fractions = bp._mesh_args(problem, K, N)
    if fractions is not None:
        m = mod.build(time_points=list(fractions))
    else:
        m = mod.build()
    pe.TransformationFactory("dae.collocation").apply_to(m, wrt=m.t, nfe=K, ncp=N, scheme="LAGRANGE-RADAU")
    mod.initialize(m)
    build = time.perf_counter() - t0
    solver = pe.SolverFactory("cyipopt")
    solver.config.options["tol"] = bp.TOL
    solver.config.options["print_level"] = 0
    count = [0]

    def it(*args):
        count[0] = int(args[2])
        return True

    solver.config.intermediate_callback = it
    res = solver.solve(m, tee=False)
    total = time.perf_counter() - t0
    ok = pe.check_optimal_termination(res)
    obj = next(m.component_data_objects(pe.Objective, active=True))
    n_vars = sum(1 for v in m.component_data_objects(pe.Var) if not v.fixed)
    n_cons = sum(1 for _ in m.component_data_objects(pe.Constraint, active=True))
    return dict(
        ok=ok,
        status="optimal" if ok else str(res.solver.termination_condition),
        objective=float(pe.value(obj)),
        iterations=count[0],
        n_vars=n_vars,
        n_cons=n_cons,
        build=build,
        solve=total - build,
        total=total,
    )


def run_hp(problem, tool, tol=1e-6):
    """hp refinement from 4 intervals x 4 points to mesh tolerance ``tol``, each tool with its
    own rule and error measure (ours: ``strategy='ph'``; pycollo: its mesh refinement;
    mpopt: ``mpopt_h_adaptive``)."""
    t0 = time.perf_counter()
    if tool == "ours":
        import importlib

        import pyomo_ucav as pu

        mod = importlib.import_module("models.benchmarks." + problem)
        hp = pu.solve_hp(
            mod.build,
            mesh=pu.Mesh.uniform(4, 4),
            initialize=functools.partial(mod.initialize, derivatives=False),  # eliminated (cyipopt)
            config=pu.HPConfig(tol=tol, strategy="ph", max_iterations=20),
            verbose=False,
        )
        last = hp.history[-1]
        return dict(
            ok=bool(hp.converged),
            status=hp.reason,
            objective=hp.objective,
            iterations=sum(h.ipopt_iterations or 0 for h in hp.history),
            meshes=len(hp.history),
            mesh_error=float(last.max_error),
            mesh_ok=bool(hp.converged),
            n_vars=last.n_variables,
            n_cons=last.n_constraints,
            points=last.n_collocation,
            build=0.0,
            solve=time.perf_counter() - t0,
            total=time.perf_counter() - t0,
        )
    if tool == "pycollo":
        import pycollo_problems

        ocp, ph, sign = pycollo_problems.PROBLEMS[problem](4, 4)
        ph.mesh.number_mesh_sections = 4
        ph.mesh.number_mesh_section_nodes = 4
        st = ocp.settings
        st.max_mesh_iterations, st.mesh_tolerance, st.nlp_tolerance = 20, tol, 1e-8
        st.derivative_level = 2
        st.display_mesh_result_info = st.display_mesh_result_graph = False
        ocp.initialise()
        backend, per_mesh = ocp._backend, []
        solve_nlp = backend.solve_nlp

        def counted():  # every mesh's IPOPT statistics (pycollo keeps only the last solver)
            out = solve_nlp()
            per_mesh.append(backend.nlp_solver.stats())
            return out

        backend.solve_nlp = counted
        ocp.solve()
        sol = ocp.solution
        solver = sol.backend.nlp_solver  # the last mesh's NLP: its IPOPT's statistics
        stats = solver.stats()
        last = backend.mesh_iterations[-1]
        errors = last.solution.mesh_refinement.maximum_relative_mesh_errors  # per phase, per section
        return dict(
            ok=bool(stats.get("success")),
            status=str(stats.get("return_status")),
            objective=sign * float(sol.objective),
            iterations=sum(int(r.get("iter_count", 0)) for r in per_mesh),
            meshes=len(per_mesh),
            mesh_error=max(float(max(e)) for e in errors),
            mesh_ok=bool(ocp.mesh_tolerance_met),
            n_vars=int(solver.nnz_in("x0")),
            n_cons=int(solver.nnz_in("lbg")),
            points=int(sum(last.mesh.N)),
            build=0.0,
            solve=time.perf_counter() - t0,
            total=time.perf_counter() - t0,
        )
    if tool == "mpopt":
        import mpopt_problems
        from mpopt import mp

        ocp, widths, sign = mpopt_problems.PROBLEMS[problem](4, 4)
        ocp.validate()
        opt = mp.mpopt_h_adaptive(ocp, 4, [4] * 4)
        opt.tol_residual = [tol] * ocp.n_phases
        opt.create_solver(options={"ipopt.tol": 1e-8, "ipopt.print_level": 0, "print_time": False})
        per_mesh, nlp = [], opt.nlp_solver

        class Counted:  # every NLP solve's IPOPT statistics (one solver, new widths each time)
            def __call__(self, **kw):
                out = nlp(**kw)
                per_mesh.append(nlp.stats())
                return out

            def __getattr__(self, name):
                return getattr(nlp, name)

        opt.nlp_solver = Counted()
        sol = opt.solve(max_iter=20)  # the solver made above: its options
        stats = nlp.stats()
        error = opt.iter_info.get(opt.iter_count)  # mpopt's own max residual after the last solve
        error = None if error is None else float(error)
        return dict(
            ok=bool(stats.get("success")),
            status=str(stats.get("return_status")),
            objective=sign * float(sol["f"]),
            iterations=sum(int(r.get("iter_count", 0)) for r in per_mesh),
            meshes=len(per_mesh),
            mesh_error=error,
            mesh_ok=error is not None and error < tol,
            n_vars=int(nlp.nnz_in("x0")),
            n_cons=int(nlp.nnz_in("lbg")),
            points=None,
            build=0.0,
            solve=time.perf_counter() - t0,
            total=time.perf_counter() - t0,
        )
    raise ValueError("no hp refinement for %r" % tool)


def child(problem, tool, K, N):
    """Import the tool, build + solve twice; JSON on the last stdout line."""
    import logging
    import warnings

    warnings.simplefilter("ignore")
    sys.path[:0] = [str(ROOT), str(HERE), str(PEERS)]
    logging.getLogger("pyomo").setLevel(logging.ERROR)
    logging.getLogger("pyomo_ucav").setLevel(logging.ERROR)
    import bench_peers as bp

    def once():
        if K == -1:  # the hp race
            return run_hp(problem, tool)
        if tool == "pyomo.dae":
            return run_dae(problem, K, N)
        if tool == "mpopt":
            import mpopt_problems

            k, n, fractions = bp._mesh_args(problem, K, N)
            return mpopt_problems.solve(problem, k, n, bp.TOL, fractions=fractions)
        if tool == "pycollo":
            import pycollo_problems

            k, n, fractions = bp._mesh_args(problem, K, N)
            return pycollo_problems.solve(problem, k, n, bp.TOL, fractions=fractions)
        if tool == "rockit":
            import rockit_problems

            k, n, fractions = bp._mesh_args(problem, K, N)  # no graded mesh: K equal intervals
            return rockit_problems.solve(problem, k, n, bp.TOL)
        if tool == "yapss":  # timed without the IPOPT log file (`bench_peers.run_yapss`)
            return bp.run_yapss(problem, K, N, log=False)
        return bp.run_tool(problem, PEER_NAME[tool], K, N)

    first = once()
    t_first = time.time()
    warm = once()
    if tool == "yapss" and K != -1:  # its iterations and NLP size from one more, untimed, logged run
        counted = bp.run_yapss(problem, K, N, log=True)
        for out in (first, warm):
            out.update({k: counted[k] for k in ("iterations", "n_vars", "n_cons", "ipopt")})
    print("@@RACE " + json.dumps({"first": first, "warm": warm, "first_done": t_first}), flush=True)


# ---------------------------------------------------------------- in the parent
def spawn(problem, tool, K, N, timeout):
    """One fresh process; ``script`` = spawn to the first answer (wall clock)."""
    with tempfile.TemporaryDirectory(prefix="race_") as work:
        env = dict(os.environ, OPENMDAO_REPORTS="0", OPENMDAO_WORKDIR=work, PYTHONWARNINGS="ignore")
        start = time.time()
        try:
            python = PEERS312_PY if tool == "mpopt" else PEERS_PY
            cp = subprocess.run(
                [str(python), str(Path(__file__).resolve()), "--child", problem, tool, str(K), str(N)],
                capture_output=True,
                text=True,
                timeout=timeout,
                env=env,
                cwd=work,
            )
        except subprocess.TimeoutExpired:
            return {"ok": False, "status": "timeout (%d s)" % timeout}
    for line in cp.stdout.splitlines():
        if line.startswith("@@RACE "):
            doc = json.loads(line[len("@@RACE ") :])
            first, warm = doc["first"], doc["warm"]
            return {**first, "script": doc["first_done"] - start, "warm": warm["total"], "warm_ok": warm["ok"]}
    tail = (cp.stderr or cp.stdout).strip().splitlines()[-1:] or ["no output"]
    return {"ok": False, "status": "error: " + tail[0][:160]}


def available(tool):
    """None if the peers' environment has ``tool``, else how to get it."""
    if tool == "mpopt":
        if not PEERS312_PY.exists():
            if _python312() is not None:  # found, but the set-up did not run (--no-setup)
                return "%s is not made yet: run once without --no-setup" % PEERS312
            return (
                "needs Python 3.12, none found: install one (e.g. pyenv install 3.12), then "
                "python3.12 -m venv %s && %s/bin/pip install %s" % (PEERS312, PEERS312, " ".join(MPOPT_PINS))
            )
        cp = subprocess.run([str(PEERS312_PY), "-c", "import mpopt"], capture_output=True, text=True)
        return None if cp.returncode == 0 else "mpopt does not import in %s" % PEERS312
    mod = {
        "yapss": "yapss",
        "dymos+ipopt": "dymos",
        "dymos+slsqp": "dymos",
        "ours": "pyomo_ucav",
        "pyomo.dae": "pyomo",
        "rockit": "rockit",
        "pycollo": "pycollo",
    }[tool]
    cp = subprocess.run([str(PEERS_PY), "-c", "import %s" % mod], capture_output=True, text=True)
    return None if cp.returncode == 0 else "not in bench/peers/.venv (bash bench/peers/setup.sh)"


def _python312():
    """A Python 3.12 interpreter that runs (pyenv's versions first), or None."""
    import shutil

    candidates = [str(q) for q in sorted(Path.home().glob(".pyenv/versions/3.12*/bin/python3.12"))]
    candidates += [shutil.which("python3.12")] if shutil.which("python3.12") else []
    return next(
        (
            c
            for c in candidates
            if subprocess.run(  # a pyenv shim may refuse to run
                [c, "-c", "import sys; sys.exit(sys.version_info[:2] != (3, 12))"], capture_output=True
            ).returncode
            == 0
        ),
        None,
    )


def setup_mpopt():
    """``bench/peers/.venv312`` with mpopt (pinned), if a Python 3.12 is found; else nothing
    (`available` says how)."""
    if PEERS312_PY.exists():
        return
    py = _python312()
    if py is None:
        return
    print("[peers] creating %s with %s for mpopt" % (PEERS312, py), flush=True)
    subprocess.run([py, "-m", "venv", str(PEERS312)], check=True)
    subprocess.run([str(PEERS312_PY), "-m", "pip", "install", "-q", *MPOPT_PINS], check=True)


def _median(xs):
    xs = [x for x in xs if x is not None and math.isfinite(x)]
    return statistics.median(xs) if xs else math.nan


def report(rows, problems, tools, rounds, out_md, out_csv, out_png, slow=30.0):
    import bench_peers as bp

    with open(out_csv, "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(
            [
                "round",
                "problem",
                "tool",
                "ok",
                "status",
                "objective",
                "iterations",
                "n_vars",
                "n_cons",
                "meshes",
                "points",
                "mesh_error",
                "mesh_ok",
                "script_s",
                "warm_s",
            ]
        )
        for r in rows:
            w.writerow(
                [
                    r["round"],
                    r["problem"],
                    r["tool"],
                    r["ok"],
                    r.get("status"),
                    r.get("objective"),
                    r.get("iterations"),
                    r.get("n_vars"),
                    r.get("n_cons"),
                    r.get("meshes"),
                    r.get("points"),
                    r.get("mesh_error"),
                    r.get("mesh_ok"),
                    r.get("script"),
                    r.get("warm"),
                ]
            )
    summary = {}
    for problem, _, _ in problems:
        for tool in tools:
            runs = [r for r in rows if r["problem"] == problem and r["tool"] == tool]
            if not runs:
                continue
            good = [r for r in runs if r["ok"]]
            last = (good or runs)[-1]
            summary[problem, tool] = {
                "ok": len(good),
                "runs": len(runs),
                "status": last.get("status"),
                "objective": last.get("objective"),
                "iterations": last.get("iterations"),
                "size": "%sx%s" % (last.get("n_vars"), last.get("n_cons")),
                "meshes": last.get("meshes"),
                "mesh_error": last.get("mesh_error"),
                "mesh_ok": last.get("mesh_ok"),
                "script": _median([r.get("script") for r in good]),
                "script_range": (
                    min((r["script"] for r in good), default=math.nan),
                    max((r["script"] for r in good), default=math.nan),
                ),
                "warm": _median([r.get("warm") for r in good if r.get("warm_ok")]),
                # the fastest warm run: the machine's fresh processes fall into a fast and a slow
                # mode about 40 % apart (stop 29), so with a dozen rounds the median of a tool
                # depends on how many of its processes were slow; the fastest does not
                "warm_min": min((r["warm"] for r in good if r.get("warm_ok") and r.get("warm")), default=math.nan),
            }
    hp = any(K == -1 for _, K, _ in problems)
    lines = [
        "# The hp race (`bench/race.py --hp`)" if hp else "# The race (`bench/race.py`)",
        "",
        "Every run a fresh process in the peers' environment (`bench/peers/.venv`), "
        "interleaved tool by tool, %d rounds; medians over the runs that reached an optimal "
        "status. **script**: spawning the interpreter to the answer (start-up, imports, build, "
        "solve); **warm**: a second build + solve in that process. Ratio: the tool's time over "
        "ours (above 1: ours is faster). Error: relative to the published optimum "
        "(`bench/bench_peers.py` `REFERENCE`). A pair that failed or took over %.0f s in its "
        "first round ran once (runs column). **fastest warm**: the fastest warm run of the "
        "tool (fresh processes here fall into a fast and a slow mode about 40 %% apart, which "
        "moves a median of a dozen runs by as much; the fastest is free of it)." % (rounds, slow),
        "",
    ]
    if hp:
        lines += [
            "hp: from 4 intervals x 4 points to mesh tolerance 1e-6, each tool's own refinement "
            "and error measure. **IPOPT it**: summed over the meshes; **meshes**: NLPs solved; "
            "**own error**: the tool's final mesh error by its own measure, *met* if below 1e-6 "
            "(ours: `HPResult.converged`; pycollo: its `mesh_tolerance_met`; mpopt: its last "
            "max residual); **NLP**: the last mesh's variables x constraints.",
            "",
        ]
    lines += [
        "| problem | tool | runs | objective | error | NLP | IPOPT it | "
        + ("meshes | own error | " if hp else "")
        + "script s (min-max) | warm s | script / ours | warm / ours | fastest warm s | fastest warm / ours |",
        "|---|---|---|---|---|---|---|" + ("---|---|" if hp else "") + "---|---|---|---|---|---|",
    ]
    for problem, K, N in problems:
        mesh = (
            "hp 4x4 -> 1e-6"
            if K == -1
            else "%dx%d" % (K, N)
            if K
            else "graded %dx%d" % (len(bp.hypersensitive_fractions()) - 1, N)
        )
        ours = summary.get((problem, "ours"))
        for tool in tools:
            s = summary.get((problem, tool))
            if s is None:
                continue
            if not s["ok"]:
                lines.append(
                    "| %s %s | %s | %d | failed: %s | | | | %s| | | | | |"
                    % (problem, mesh, tool, s["runs"], str(s["status"])[:70], "| | " if hp else "")
                )
                continue
            ref = bp.REFERENCE[problem][0]
            err = abs(s["objective"] - ref) / abs(ref)
            rs = s["script"] / ours["script"] if ours and ours["ok"] else math.nan
            rw = s["warm"] / ours["warm"] if ours and ours["ok"] else math.nan
            rf = s["warm_min"] / ours["warm_min"] if ours and ours["ok"] else math.nan
            own = ""
            if hp:
                e = s["mesh_error"]
                own = "%s | %s | " % (
                    s["meshes"],
                    "n/a" if e is None else "%.1e %s" % (e, "met" if s["mesh_ok"] else "**not met**"),
                )
            lines.append(
                "| %s %s | %s | %d | %.10g | %.1e | %s | %s | %s%.3f (%.3f-%.3f) | %.4f | %.2f | %.2f | %.4f | %.2f |"
                % (
                    problem,
                    mesh,
                    tool,
                    s["runs"],
                    s["objective"],
                    err,
                    s["size"],
                    s["iterations"],
                    own,
                    s["script"],
                    *s["script_range"],
                    s["warm"],
                    rs,
                    rw,
                    s["warm_min"],
                    rf,
                )
            )
    host, vers = bp.machine()
    lines += [
        "",
        "Machine: %s; load average at the end %.2f. Packages: %s; %s."
        % (host, os.getloadavg()[0], vers, _more_versions()),
        "",
    ]
    if hp:
        lines += _hp_notes(summary, [p for p, _, _ in problems], tools)
    Path(out_md).write_text("\n".join(lines) + "\n")
    _plot(
        summary,
        problems,
        tools,
        out_png,
        "hp refinement from 4 x 4 to mesh tolerance 1e-6, each tool's own rule"
        if hp
        else "pyomo_ucav against its peers, same K x N points, IPOPT tol 1e-8",
    )
    return lines


def _hp_notes(summary, problems, tools):
    """Notes under the hp table."""
    notes = [
        "Notes:",
        "",
        "* mpopt's `mpopt_h_adaptive` keeps the number of segments and their order (here 4 x 4) "
        "and moves only the segment widths; it stops after 20 NLPs or when the residual or the "
        "widths change by less than 5 %, so its final residual can stay far above 1e-6 (own "
        "error column); its last NLP's status is what the status says.",
    ]
    if "min_time_climb" in problems:
        from models.benchmarks.min_time_climb import REFERENCE as MTC

        opt = MTC["model_optimum"]
        dist = ", ".join(
            "%s %.1e" % (t, abs(summary[p, t]["objective"] - opt) / opt)
            for p in ("min_time_climb",)
            for t in tools
            if summary.get((p, t), {}).get("ok")
        )
        notes.append(
            "* min_time_climb (F-4, yapss flat-Earth variant, `models/benchmarks/min_time_climb.py`) "
            "starts from the same 4 x 4 mesh (ours converges from it) and each tool's straight-line "
            "guess (h, v linear, gamma = alpha = 0, mass 1, t_f = 300 s). All three tools use the "
            "same fits: ours, and pycollo (sympy) and mpopt (CasADi) rebuild them from our "
            "coefficients (`bench/peers/f4_fits.py`, `f4_fits.json`; their right-hand sides agree "
            "with our model's within 2e-12 relative at random points, `python bench/peers/f4_fits.py "
            "--check` in each peer's environment). The error column is against yapss's published "
            "320.45 s; those fits' converged optimum is %.3f s (%.1e below it: the atmosphere "
            "table, see the model's docstring), so their floor is 1.6e-4. Relative distance to "
            "%.3f s: %s. mpopt's formulation is not the cause of its gap: on fixed meshes "
            "(`mpopt_problems.solve`) it gives 323.013 s at 10 x 6 and 320.403 s at 40 x 6."
            % (opt, (320.45 - opt) / 320.45, opt, dist or "none converged")
        )
    return notes + [""]


def _more_versions():
    """Versions of the peers bench_peers.machine() does not list (mpopt from its own env)."""
    import importlib.metadata as md

    out = []
    for name in ("pycollo", "rockit-meco"):
        try:
            out.append("%s %s" % (name, md.version(name)))
        except md.PackageNotFoundError:
            out.append("%s (not installed)" % name)
    if PEERS312_PY.exists():
        cp = subprocess.run(
            [
                str(PEERS312_PY),
                "-c",
                "import importlib.metadata as m, sys; print('mpopt %s, "
                "casadi %s (Python %d.%d)' % (m.version('mpopt'), m.version('casadi'), "
                "*sys.version_info[:2]))",
            ],
            capture_output=True,
            text=True,
        )
        out.append(cp.stdout.strip() or "mpopt (not importable)")
    return ", ".join(out)


def _plot(summary, problems, tools, path, title):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np

    fig, axes = plt.subplots(1, 2, figsize=(13, 4.8))
    width = 0.8 / max(len(tools), 1)
    x = np.arange(len(problems))
    for ax, key, subtitle in (
        (axes[0], "script", "as a script (start-up to answer)"),
        (axes[1], "warm", "warm (second build + solve in the process)"),
    ):
        for j, tool in enumerate(tools):
            vals = [
                summary.get((p, tool), {}).get(key, math.nan) if summary.get((p, tool), {}).get("ok") else math.nan
                for p, _, _ in problems
            ]
            ax.bar(x + (j - (len(tools) - 1) / 2) * width, vals, width, label=tool)
        ax.set_xticks(x, [p for p, _, _ in problems], rotation=15)
        ax.set_yscale("log")
        ax.set_ylabel("seconds (median)")
        ax.set_title(subtitle)
        ax.grid(axis="y", which="both", alpha=0.3)
    axes[0].legend(fontsize=8)
    fig.suptitle(title)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--rounds", type=int, default=5)
    ap.add_argument("--only", nargs="*", help="problems")
    ap.add_argument("--tools", nargs="*", default=list(TOOLS), choices=list(TOOLS))
    ap.add_argument("--timeout", type=float, default=300.0, help="per run, s")
    ap.add_argument(
        "--slow",
        type=float,
        default=30.0,
        help="a pair whose first run fails or takes longer than this (s) is not run again",
    )
    ap.add_argument("--no-setup", action="store_true", help="do not run bench/peers/setup.sh first")
    ap.add_argument("--out", default=str(HERE / "results_race.md"))
    ap.add_argument("--csv", default=str(HERE / "results_race.csv"))
    ap.add_argument("--plot", default=str(HERE / "race.png"))
    ap.add_argument(
        "--hp",
        action="store_true",
        help="the hp race: from 4 x 4 to mesh tolerance 1e-6, ours against the peers "
        "that refine (pycollo, mpopt), HP_PROBLEMS; bench/results_race_hp.md",
    )
    ap.add_argument("--child", nargs=4, metavar=("PROBLEM", "TOOL", "K", "N"))
    args = ap.parse_args(argv)
    if args.child:
        problem, tool, K, N = args.child
        child(problem, tool, None if K == "None" else int(K), int(N))
        return 0
    if not args.no_setup or not PEERS_PY.exists():
        subprocess.run(["bash", str(PEERS / "setup.sh")], check=True)
        setup_mpopt()
    if Path(sys.prefix).resolve() != (PEERS / ".venv").resolve():  # run in the peers' environment
        os.execv(
            str(PEERS_PY),
            [
                str(PEERS_PY),
                str(Path(__file__).resolve()),
                "--no-setup",
                *[a for a in (argv if argv is not None else sys.argv[1:]) if a != "--no-setup"],
            ],
        )
    sys.path[:0] = [str(ROOT), str(HERE), str(PEERS)]
    problems = [p for p in (HP_PROBLEMS if args.hp else PROBLEMS) if not args.only or p[0] in args.only]
    if args.hp:
        problems = [(p, -1, 4) for p, _, _ in problems]  # K = -1: the child runs the hp race
        args.tools = [t for t in args.tools if t in HP_TOOLS]
        for key, default in (("out", "results_race.md"), ("csv", "results_race.csv"), ("plot", "race.png")):
            if getattr(args, key) == str(HERE / default):
                setattr(args, key, str(HERE / default.replace("race", "race_hp", 1)))
    tools = []
    for tool in args.tools:
        why = available(tool)
        if why:
            print("%s: %s" % (tool, why))
        else:
            tools.append(tool)
    rows = []
    total = args.rounds * len(problems) * len(tools)
    n = 0
    once = set()  # pairs that failed or were slow in their first round: not run again
    for rnd in range(args.rounds):
        for problem, K, N in problems:
            for tool in tools:  # interleaved: A B C ... every round
                n += 1
                if (problem, tool) in once:
                    continue
                r = spawn(problem, tool, K, N, args.timeout)
                if not r.get("ok") or r.get("script", 0.0) > args.slow:
                    once.add((problem, tool))
                r.update(round=rnd + 1, problem=problem, tool=tool)
                rows.append(r)
                print(
                    "[%d/%d] %-16s %-12s %s"
                    % (
                        n,
                        total,
                        problem,
                        tool,
                        "%s, script %.2f s, warm %.3f s, J = %.8g, %s it"
                        % (r["status"], r["script"], r["warm"], r["objective"], r["iterations"])
                        if "script" in r
                        else r["status"],
                    ),
                    flush=True,
                )
    lines = report(rows, problems, tools, args.rounds, args.out, args.csv, args.plot, args.slow)
    print("\n".join(lines))
    print("written: %s, %s, %s" % (args.out, args.csv, args.plot))
    return 0


if __name__ == "__main__":
    sys.exit(main())
