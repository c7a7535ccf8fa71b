"""UCAV planning benchmark: where the time of an offline plan goes, and how it grows.

Two studies, every run in a fresh process (so imports, caches and peak memory
are the run's own), printed and written as Markdown (``--out``):

* ``plan`` (default): offline cases 1 and 2 and the 3-aircraft scenario end
  to end as ``pyomo-ucav plan`` runs them (imports, hp loop, extraction,
  independent re-check, figures), ``--reps`` times, interleaved case by case.
  For each: median total and hp time, meshes, objective, and the split of the
  hp loop by stage summed over its meshes (build, transformation,
  initialisation, NL writing and PyNumero set-up, IPOPT with its function
  and derivative evaluations, post-processing, error estimate, refinement),
  then the per-mesh report of the median run. ``--before DIR`` runs the same
  cases from another checkout (e.g. a ``git worktree`` of an older commit)
  interleaved with this one (A B A B ...), for a before/after table.
* ``scaling``: one fixed-mesh solve (no hp) per point: formations of 2, 3, 4
  and 6 aircraft on one layout (case 1's threats and target, the leader
  attacks, the others escort, starts and withdrawal points 1.5 km apart), at
  the scenario's initial mesh; and offline case 1 with 48 to 480 collocation
  points per phase (K x 6). Time by stage, IPOPT iterations, NLP size, peak
  resident memory; a plot (``--plot``).

    python bench/bench_ucav.py plan [--reps 3] [--before /tmp/before] [--cases case1 case2]
        [--variant LABEL='{"warm_options": {"mu_init": 1e-6}}']  (solver settings, interleaved)
        [--variant LABEL='{"mesh": {"intervals": [5, 2, 5]}}']  (the first mesh)
    python bench/bench_ucav.py scaling [--plot bench/scaling_ucav.png]
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import resource
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
SCENARIOS = {"case1": "offline_case1.toml", "case2": "offline_case2.toml", "formation3": "formation3.toml"}
STAGES = ("build", "transform", "initialize", "nlp_setup", "ipopt", "evaluations", "post", "error", "refine")
FORMATIONS = (2, 3, 4, 6)
POINTS_PER_PHASE = (48, 96, 192, 288, 480)


# -- children: one run each, JSON on the last stdout line ---------------------------------------
def child_plan(case, checkout, solver_update=None):
    """One ``pyomo-ucav plan`` of a case, timed; runs inside ``checkout``.

    ``solver_update``: fields of the scenario's ``[solver]`` table replaced (a variant); its
    key ``"mesh"``, if any, replaces fields of ``[mesh]`` instead (e.g. the first mesh's
    intervals).
    """
    t0 = time.perf_counter()
    sys.path.insert(0, str(checkout))
    os.chdir(checkout)
    import logging

    from pyomo_ucav.cli import load_model_module
    from pyomo_ucav.plan import run_plan

    logging.getLogger("pyomo.core").setLevel(logging.ERROR)
    path = Path(checkout) / "models" / "scenarios" / SCENARIOS[case]
    module = load_model_module(path)
    scenario = module.load_scenario(path)
    solver_update = dict(solver_update or {})
    mesh_update = solver_update.pop("mesh", None)
    if mesh_update:
        scenario = scenario.model_copy(update={"mesh": scenario.mesh.model_copy(update=mesh_update)})
    if solver_update:
        scenario = scenario.model_copy(update={"solver": scenario.solver.model_copy(update=solver_update)})
    t_import = time.perf_counter() - t0
    t1 = time.perf_counter()
    hp = run_plan(module.plan_spec(scenario), verbose=False)
    t_hp = time.perf_counter() - t1
    t2 = time.perf_counter()
    with tempfile.TemporaryDirectory() as out:
        part = module.report(hp, scenario, out)
    t_report = time.perf_counter() - t2
    meshes = []
    for h in hp.history:
        row = {
            "iteration": h.iteration,
            "points": h.n_collocation,
            "intervals": h.n_intervals,
            "nlp": [h.n_variables, h.n_constraints],
            "ipopt_iterations": h.ipopt_iterations,
            "max_error": h.max_error,
            "objective": h.objective,
            "warm": h.warm_start,
            "build_time": h.build_time,
            "solve_time": h.solve_time,
            "error_time": h.error_time,
        }
        row["timings"] = dict(getattr(h, "timings", {}) or {})
        meshes.append(row)
    violations = part.get("recheck", {}).get("violations")
    return {
        "case": case,
        "reason": hp.reason,
        "objective": hp.objective,
        "meshes": meshes,
        "import_s": t_import,
        "hp_s": t_hp,
        "report_s": t_report,
        "total_s": time.perf_counter() - t0,
        "recheck_violations": violations,
        "maxrss_mb": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024,
    }


def formation_scenario(n):
    """Case 1's layout with ``n`` aircraft: the leader attacks target-1, the rest escort."""
    from models.ucav.scenario import read_toml

    doc = read_toml(ROOT / "models" / "scenarios" / "offline_case1.toml")
    leader, follower = doc["vehicles"]
    vehicles = [leader]
    for i in range(1, n):
        v = json.loads(json.dumps(follower))
        v["name"] = "follower-%d" % i
        # followers in a row behind the leader's start, 1.5 km apart; withdrawal likewise
        v["start"].update(x_km=-1.5 * (i - 1), y_km=-1.5 * (i - 1) * 0.5, z_km=2.5 - 0.1 * i)
        v["withdrawal"].update(x_km=29.0 + 1.5 * (i - 1), y_km=30.0 - 1.5 * (i - 1) * 0.5, z_km=1.3 - 0.05 * i)
        vehicles.append(v)
    doc["vehicles"] = vehicles
    doc["title"] = "%d-aircraft formation on case 1's layout (bench)" % n
    return doc


def child_fixed(kind, size):
    """One fixed-mesh solve: ``kind`` 'formation' (size = aircraft) or 'points' (per phase)."""
    sys.path.insert(0, str(ROOT))
    import logging

    import pyomo.environ as pyo

    import pyomo_ucav as pu
    from models.ucav import plan_spec
    from models.ucav.scenario import load_scenario, scenario_from_dict

    logging.getLogger("pyomo.core").setLevel(logging.ERROR)
    if kind == "formation":
        scenario = scenario_from_dict(formation_scenario(size), source="<bench>")
        spec = plan_spec(scenario)
        meshes = spec.mesh
    else:
        scenario = load_scenario(ROOT / "models" / "scenarios" / "offline_case1.toml")
        spec = plan_spec(scenario)
        meshes = {name: pu.Mesh.uniform(size // 6, 6) for name in spec.mesh}
    t0 = time.perf_counter()
    m = spec.build()
    t1 = time.perf_counter()
    pyo.TransformationFactory("pyomo_ucav.lgr").apply_to(m, mesh=meshes)
    t2 = time.perf_counter()
    spec.initialize(m)
    t3 = time.perf_counter()
    res = pu.solve(m, options=spec.config.options)
    t4 = time.perf_counter()
    est = pu.estimate_errors(m, trajectories=res.trajectories) if res.ok else {}
    t5 = time.perf_counter()
    return {
        "kind": kind,
        "size": size,
        "status": res.status,
        "objective": res.objective,
        "ipopt_iterations": res.iterations,
        "nlp": [res.n_variables, res.n_constraints],
        "points": sum(mm.n_collocation for mm in meshes.values()),
        "build": t1 - t0,
        "transform": t2 - t1,
        "initialize": t3 - t2,
        "nlp_setup": res.timings.get("nlp_setup"),
        "ipopt": res.timings.get("ipopt"),
        "evaluations": res.timings.get("evaluations"),
        "post": res.timings.get("post"),
        "solve_call": t4 - t3,
        "error_estimate": t5 - t4,
        "max_error": max((e.max_error for e in est.values()), default=float("nan")),
        "maxrss_mb": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024,
    }


def spawn(args, checkout=ROOT, timeout=3600):
    """Run this script as a child in a fresh process; its JSON result."""
    env = dict(os.environ, PYTHONPATH=str(checkout))
    proc = subprocess.run(
        [sys.executable, str(Path(__file__).resolve()), "--child"] + args,
        capture_output=True,
        text=True,
        env=env,
        timeout=timeout,
    )
    lines = [ln for ln in proc.stdout.splitlines() if ln.startswith("{")]
    if proc.returncode != 0 or not lines:
        return {"error": (proc.stderr or proc.stdout)[-600:], "args": args}
    return json.loads(lines[-1])


# -- summaries -----------------------------------------------------------------------------------
def machine() -> str:
    load = os.getloadavg()
    return "%s, %d cores, Python %s, %s; load average at the end %.2f %.2f %.2f" % (
        platform.machine(),
        os.cpu_count(),
        platform.python_version(),
        platform.platform(),
        *load,
    )


def stage_sums(run):
    out = {s: 0.0 for s in STAGES}
    for h in run["meshes"]:
        for s in STAGES:
            out[s] += h["timings"].get(s, 0.0)
    return out


def median_run(runs):
    ok = sorted((r for r in runs if "error" not in r), key=lambda r: r["total_s"])
    return ok[len(ok) // 2] if ok else None


def plan_tables(results, reps):
    lines = [
        "| case | code | runs | total s (median) | min-max | hp loop s | re-check + figures s "
        "| meshes | points | IPOPT iterations | objective | reason |",
        "|---|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for (case, label), runs in results.items():
        ok = [r for r in runs if "error" not in r]
        if not ok:
            lines.append(
                "| %s | %s | 0/%d | failed | | | | | | | | %s |"
                % (case, label, len(runs), runs[0]["error"].splitlines()[-1][:60])
            )
            continue
        med = median_run(ok)
        tot = [r["total_s"] for r in ok]
        lines.append(
            "| %s | %s | %d | %.1f | %.1f-%.1f | %.1f | %.1f | %d | %d | %d | %.9f | %s |"
            % (
                case,
                label,
                len(ok),
                statistics.median(tot),
                min(tot),
                max(tot),
                statistics.median(r["hp_s"] for r in ok),
                statistics.median(r["report_s"] for r in ok),
                len(med["meshes"]),
                med["meshes"][-1]["points"],
                sum(h["ipopt_iterations"] or 0 for h in med["meshes"]),
                med["objective"],
                med["reason"],
            )
        )
    lines += [
        "",
        "Split of the hp loop, seconds summed over the meshes (median over runs; `ipopt` includes `evaluations`):",
        "",
        "| case | code | " + " | ".join(STAGES) + " |",
        "|---|---|" + "---|" * len(STAGES),
    ]
    for (case, label), runs in results.items():
        ok = [r for r in runs if "error" not in r and r["meshes"][0]["timings"]]
        if not ok:
            continue
        sums = [stage_sums(r) for r in ok]
        lines.append(
            "| %s | %s | " % (case, label)
            + " | ".join("%.2f" % statistics.median(s[k] for s in sums) for k in STAGES)
            + " |"
        )
    lines += ["", "Per mesh, the median run of each case:", ""]
    for (case, label), runs in results.items():
        med = median_run(runs)
        if med is None:
            continue
        lines += [
            "%s (%s): %s after %d meshes" % (case, label, med["reason"], len(med["meshes"])),
            "",
            "| mesh | K | points | NLP | IPOPT it | max error | objective | start | " + " | ".join(STAGES) + " |",
            "|---" * (8 + len(STAGES)) + "|",
        ]
        for h in med["meshes"]:
            t = h["timings"]
            split = (
                " | ".join("%.2f" % t.get(k, 0.0) for k in STAGES)
                if t
                else "build+init %.2f, solve %.2f, error %.2f | " % (h["build_time"], h["solve_time"], h["error_time"])
                + " | ".join("" for _ in STAGES[1:])
            )
            lines.append(
                "| %d | %d | %d | %dx%d | %s | %.2e | %.9f | %s | %s |"
                % (
                    h["iteration"],
                    h["intervals"],
                    h["points"],
                    h["nlp"][0] or 0,
                    h["nlp"][1] or 0,
                    h["ipopt_iterations"],
                    h["max_error"],
                    h["objective"],
                    h["warm"],
                    split,
                )
            )
        lines.append("")
    return lines


def run_plan_study(args):
    checkouts = [("this", ROOT, None)] + ([("before", Path(args.before), None)] if args.before else [])
    for v in args.variant or []:
        label, _, update = v.partition("=")
        checkouts.append((label, ROOT, update))
    results = {(c, label): [] for c in args.cases for label, _, _ in checkouts}
    for rep in range(args.reps):
        for case in args.cases:
            for label, checkout, update in checkouts:
                if label == "before" and rep >= args.before_reps:
                    continue
                t0 = time.perf_counter()
                r = spawn(["plan", case, str(checkout)] + ([update] if update else []), checkout)
                results[(case, label)].append(r)
                print(
                    "[%d/%d] %-10s %-6s %s"
                    % (
                        rep + 1,
                        args.reps,
                        case,
                        label,
                        r.get("error", "").splitlines()[-1][:80]
                        if "error" in r
                        else "%.1f s, %d meshes, J = %.9f" % (r["total_s"], len(r["meshes"]), r["objective"]),
                    ),
                    "(%.0f s wall)" % (time.perf_counter() - t0),
                    flush=True,
                )
    lines = [
        "# UCAV offline planning (`bench/bench_ucav.py plan`)",
        "",
        "Each run a fresh process: imports, hp loop, extraction, re-check and figures "
        "(`pyomo-ucav plan` minus writing result.json); %d runs per case, interleaved. "
        % args.reps
        + ("`before`: %s, %d run(s) per case. " % (args.before, args.before_reps) if args.before else "")
        + "".join("`%s`: this code with %s replaced. " % (label, update) for label, _, update in checkouts if update),
        "",
    ]
    lines += plan_tables(results, args.reps)
    lines += ["", machine()]
    return lines, results


def run_scaling_study(args):
    rows = []
    jobs = [("formation", n) for n in args.formations] + [("points", p) for p in args.points]
    partial = ROOT / "bench" / "results_ucav_scaling.partial.json"
    for kind, size in jobs:
        r = spawn(["fixed", kind, str(size)])
        rows.append(r)
        partial.write_text(json.dumps(rows, indent=1, default=str))  # kept if the study is cut
        print(
            "%-9s %4d %s"
            % (
                kind,
                size,
                r.get("error", "").splitlines()[-1][:80]
                if "error" in r
                else "%s, %d it, %.1f s, %.0f MB"
                % (
                    r["status"],
                    r["ipopt_iterations"] or 0,
                    r["solve_call"] + r["build"] + r["transform"],
                    r["maxrss_mb"],
                ),
            ),
            flush=True,
        )
    return scaling_table(rows, args.plot), rows


def scaling_table(rows, plot=None):
    """The Markdown lines of the scaling study (and its figure when ``plot`` is a path)."""
    lines = [
        "# How the cost grows (`bench/bench_ucav.py scaling`)",
        "",
        "One fixed-mesh solve per row, each in a fresh process; formations at the "
        "scenario's initial mesh (8 x 6 per phase), points per phase as K x 6 for case 1.",
        "",
        "| study | size | points | NLP vars x cons | status | IPOPT it | build s | transform s "
        "| NLP set-up s | IPOPT s | of which evaluations s | post s | error estimate s "
        "| peak MB |",
        "|---" * 14 + "|",
    ]
    for r in rows:
        if "error" in r:
            lines.append("| %s | %s | failed: %s |" % (r["args"][1], r["args"][2], r["error"].splitlines()[-1][:60]))
            continue
        lines.append(
            "| %s | %d | %d | %dx%d | %s | %s | %.2f | %.2f | %.2f | %.2f | %.2f | %.2f | "
            "%.2f | %.0f |"
            % (
                "aircraft" if r["kind"] == "formation" else "points/phase",
                r["size"],
                r["points"],
                r["nlp"][0] or 0,
                r["nlp"][1] or 0,
                r["status"],
                r["ipopt_iterations"],
                r["build"],
                r["transform"],
                r["nlp_setup"] or 0,
                r["ipopt"] or 0,
                r["evaluations"] or 0,
                r["post"] or 0,
                r["error_estimate"],
                r["maxrss_mb"],
            )
        )
    lines += ["", machine()]
    if plot:
        plot_scaling(rows, plot)
        lines += ["", "Figure: `%s`" % Path(plot).resolve().relative_to(ROOT)]
    return lines


def plot_scaling(rows, path):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 2, figsize=(12, 4.5))
    for ax, kind, xlabel in (
        (axes[0], "formation", "aircraft in the formation"),
        (axes[1], "points", "collocation points per phase"),
    ):
        rs = [r for r in rows if "error" not in r and r["kind"] == kind]
        x = [r["size"] for r in rs]
        parts = [
            ("model build + LGR transformation", lambda r: r["build"] + r["transform"]),
            ("NLP set-up (templates, or NL file + ASL)", lambda r: r["nlp_setup"] or 0),
            ("IPOPT (linear algebra)", lambda r: (r["ipopt"] or 0) - (r["evaluations"] or 0)),
            ("IPOPT's function/derivative calls", lambda r: r["evaluations"] or 0),
            ("post-processing + error estimate", lambda r: (r["post"] or 0) + r["error_estimate"]),
        ]
        bottom = [0.0] * len(rs)
        for label, f in parts:
            vals = [f(r) for r in rs]
            ax.bar([str(v) for v in x], vals, bottom=bottom, label=label)
            bottom = [b + v for b, v in zip(bottom, vals)]
        for i, r in enumerate(rs):
            ax.annotate(
                "%s it\n%.0f MB" % (r["ipopt_iterations"], r["maxrss_mb"]),
                (i, bottom[i]),
                ha="center",
                va="bottom",
                fontsize=8,
            )
        ax.set(xlabel=xlabel, ylabel="seconds (one fixed-mesh solve)")
        ax.set_ylim(0, max(bottom or [1]) * 1.25)
    axes[0].legend(fontsize=8, loc="upper left")
    axes[0].set_title("formation size (8 x 6 points per phase)")
    axes[1].set_title("offline case 1, K x 6 points per phase")
    fig.tight_layout()
    Path(path).parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=120)
    plt.close(fig)


def main(argv=None):
    argv = sys.argv[1:] if argv is None else argv
    if argv and argv[0] == "--child":
        what = argv[1]
        out = (
            child_plan(argv[2], Path(argv[3]), json.loads(argv[4]) if len(argv) > 4 else None)
            if what == "plan"
            else child_fixed(argv[2], int(argv[3]))
        )
        print(json.dumps(out))
        return 0
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("study", nargs="?", default="plan", choices=("plan", "scaling"))
    p.add_argument("--cases", nargs="+", default=list(SCENARIOS), choices=list(SCENARIOS))
    p.add_argument("--reps", type=int, default=3)
    p.add_argument("--before", default=None, help="another checkout to race (before/after)")
    p.add_argument("--before-reps", type=int, default=1)
    p.add_argument(
        "--variant",
        action="append",
        metavar="LABEL=JSON",
        help='plan: also run with [solver] fields replaced, e.g. warm=\'{"warm_options": {"mu_init": 1e-6}}\'',
    )
    p.add_argument("--out", default=None, help="Markdown file (default bench/results_ucav[_scaling].md)")
    p.add_argument("--plot", default=str(ROOT / "bench" / "scaling_ucav.png"))
    p.add_argument(
        "--formations", nargs="+", type=int, default=list(FORMATIONS), help="scaling: formation sizes (aircraft)"
    )
    p.add_argument(
        "--points",
        nargs="+",
        type=int,
        default=list(POINTS_PER_PHASE),
        help="scaling: collocation points per phase (multiples of 6)",
    )
    p.add_argument(
        "--from-json", default=None, help="scaling: only tabulate and plot the rows of a (partial) JSON file"
    )
    args = p.parse_args(argv)
    if args.study == "scaling" and args.from_json:
        raw = json.loads(Path(args.from_json).read_text())
        lines = scaling_table(raw, args.plot)
    else:
        lines, raw = run_plan_study(args) if args.study == "plan" else run_scaling_study(args)
    text = "\n".join(lines) + "\n"
    print(text)
    out = Path(args.out or ROOT / "bench" / ("results_ucav.md" if args.study == "plan" else "results_ucav_scaling.md"))
    out.write_text(text)
    raw = {"%s|%s" % k: v for k, v in raw.items()} if isinstance(raw, dict) else raw
    out.with_suffix(".json").write_text(json.dumps(raw, indent=1, default=str))
    return 0


if __name__ == "__main__":
    sys.exit(main())
