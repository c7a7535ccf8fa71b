"""Online replanning benchmark: how long a window takes, and where the time goes.

Each run is a fresh process running ``models.ucav.online.run_online`` on an
online case (no figures), from one offline plan fixed for the whole study (the
case's ``offline_result`` if it is current, else planned once here with
``pyomo-ucav plan`` into ``runs/``).  ``--reps`` runs per case, interleaved.
Printed and written as Markdown (``--out``, default ``bench/results_online.md``):
per case the windows, how many were used and why not, the median and worst
window wall time over all runs (the issue's targets: median <= 0.5 s, worst <=
1.5 s), and the split of a window by stage (hp loop: build + transformation +
initialisation, IPOPT and its NLP set-up, error estimate; the fly check; the
rest: window set-up, extraction), medians over windows and runs; and whether
the runs flew the same trajectory (they must: the meshes depend on the error
alone).

    python bench/bench_online.py [--cases case1 case2] [--reps 3] [--variants default rebuilt ...]

``--variants`` compares window settings in one interleaved run, the order reversed every
other repetition (A B B A ...; `VARIANTS`:
the models kept or rebuilt, the first mesh the last window's or uniform).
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
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
CASES = {"case1": "online_case1.toml", "case2": "online_case2.toml"}
#: window settings compared by ``--variants`` (an A/B in one interleaved run)
VARIANTS = {
    "default": {},  # the scenario's settings: kept models, uniform first meshes, the next window built ahead
    "no-prepare": {"prepare_ahead": False},  # every window built when its computation starts
    "rebuilt": {"reuse_models": False},  # every mesh built and written
    "kept-previous-mesh": {"start_mesh": "previous"},  # kept models, from the last window's final mesh
    "rebuilt-previous-mesh": {"reuse_models": False, "start_mesh": "previous"},
    "refine-to-tol": {"refine_until": "tol"},  # refine to window.tol, not only until the plan flies
    "interval-2s": {"interval_s": 2.0},  # a finer first mesh
    "interval-1.5s": {"interval_s": 1.5},
    "degree-4": {"degree": 4},
    "asl": {"nlp": "asl"},  # NL files through ASL (kept models: written once), not the templates
    "asl-rebuilt": {"nlp": "asl", "reuse_models": False},  # the NLP of stop 19's `rebuilt`
    "templates": {"nlp": "auto"},  # the NLP from compiled templates, no NL file
    "asl-first": {"nlp": "asl-first"},  # the first (kept) mesh on an NL file, refined meshes on templates
    "backoff-0.1": {"envelope_backoff": 0.1},  # the window's control-dependent eq 6 rows at 90 % of their limits
    "accept-0.02": {"accept_tol": 0.02},  # a mesh whose dynamics error is <= 2 % goes to the fly check
    "accept-0.05": {"accept_tol": 0.05},
    "progress-0.5": {"progress_ratio": 0.5},  # a refined mesh must halve the worst error
    "sequential": {"architecture": "sequential"},  # the leader's window, then the follower's against it
    "sequential-stop28": {
        "architecture": "sequential",
        "nlp": "asl",
        "solver_options": {"bound_push": 1e-2, "bound_frac": 1e-2},
    },
    # IPOPT's adaptive barrier update on a window's first (cold) mesh; the warm meshes keep the
    # offline file's monotone warm options (the scenario's bound_push kept)
    "adaptive": {"solver_options": {"bound_push": 1e-2, "bound_frac": 1e-2, "mu_strategy": "adaptive"}},
    # stop 28's window settings: every mesh through ASL, the monotone barrier on the first mesh too
    "stop28": {"nlp": "asl", "solver_options": {"bound_push": 1e-2, "bound_frac": 1e-2}},
    "adaptive-asl-first": {
        "nlp": "asl-first",
        "solver_options": {"bound_push": 1e-2, "bound_frac": 1e-2, "mu_strategy": "adaptive"},
    },
    "adaptive-never-monotone": {
        "solver_options": {
            "bound_push": 1e-2,
            "bound_frac": 1e-2,
            "mu_strategy": "adaptive",
            "adaptive_mu_globalization": "never-monotone-mode",
        }
    },
    "sequential-templates": {"architecture": "sequential", "nlp": "auto"},
    # IPOPT's tolerance on every window mesh (the offline file's 1e-6 otherwise)
    "ipopt-tol-1e-5": {
        "solver_options": {"bound_push": 1e-2, "bound_frac": 1e-2, "mu_strategy": "adaptive", "tol": 1e-5},
        "warm_options": {"tol": 1e-5},
    },
    "ipopt-tol-1e-4": {
        "solver_options": {"bound_push": 1e-2, "bound_frac": 1e-2, "mu_strategy": "adaptive", "tol": 1e-4},
        "warm_options": {"tol": 1e-4},
    },
}


def child(case, variant="default"):
    """One online run; JSON with per-window records and a digest of the flown trajectory."""
    sys.path.insert(0, str(ROOT))
    import hashlib
    import logging

    import numpy as np

    from models.ucav.online import ensure_offline, mission_end_time, run_online

    logging.getLogger("pyomo.core").setLevel(logging.ERROR)
    logging.getLogger("pyomo_ucav").setLevel(logging.ERROR)
    path = ROOT / "models" / "scenarios" / CASES[case]
    offline = ensure_offline(path, verbose=False)
    t0 = time.perf_counter()
    out = run_online(path, offline=offline, verbose=False, figures=False, overrides={"window": VARIANTS[variant]})
    total = time.perf_counter() - t0
    windows = []
    for r, w in zip(out.records, out.planner.windows):
        hist = w.get("mesh_history", [])
        windows.append(
            {
                "t0": r.t0,
                "accepted": r.accepted,
                "reason": r.reason,
                "wall_s": r.wall_time,
                "meshes": len(hist),
                "ipopt_iterations": r.iterations,
                "build_s": sum(h["build_s"] for h in hist),
                "solve_s": sum(h["solve_s"] for h in hist),
                "error_s": sum(h["error_s"] for h in hist),
                "hp_s": w.get("hp_s"),
                "fly_s": w.get("fly_s"),
                "prepare_s": r.prepare_time,
                "waited_s": r.waited,
            }
        )
    t = np.linspace(out.plan.start, mission_end_time(out.plan), 4001)
    vals = out.plan(t)
    digest = hashlib.sha256(b"".join(np.ascontiguousarray(vals[k]).tobytes() for k in sorted(vals))).hexdigest()
    return {
        "case": case,
        "variant": variant,
        "windows": windows,
        "total_s": total,
        "ok": out.ok,
        "failures": out.failures,
        "digest": digest[:16],
        "mission_J_paper": out.checks["objective"]["mission"]["J_paper"],
        "kept_models": {"hits": out.planner.models.hits, "misses": out.planner.models.misses},
        "peak_rss_mb": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0,
    }


def spawn(case, variant="default", timeout=3600):
    proc = subprocess.run(
        [sys.executable, str(Path(__file__).resolve()), "--child", case, variant],
        capture_output=True,
        text=True,
        timeout=timeout,
        env=dict(os.environ, PYTHONPATH=str(ROOT)),
    )
    lines = [ln for ln in proc.stdout.splitlines() if ln.startswith("{")]
    if proc.returncode != 0 or not lines:
        return {"case": case, "error": (proc.stderr or proc.stdout)[-800:]}
    return json.loads(lines[-1])


def _med(xs):
    xs = [x for x in xs if x is not None]
    return statistics.median(xs) if xs else float("nan")


def tables(results, reps):
    lines = [
        "| case | runs | windows per run | used | median window s | worst window s | worst window s, median over runs | "
        "median meshes | kept models: hits / misses | peak memory MB | same trajectory every run | flown mission ok | "
        "flown mission J_paper | not used, why (first run) |",
        "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for case, runs in results.items():
        ok = [r for r in runs if "error" not in r]
        if not ok:
            lines.append(
                "| %s | 0/%d | failed: %s | | | | | | | | | | | |"
                % (case, len(runs), runs[0]["error"].splitlines()[-1][:60])
            )
            continue
        walls = [w["wall_s"] for r in ok for w in r["windows"]]
        why = "; ".join(sorted({w["reason"][:70] for w in ok[0]["windows"] if not w["accepted"]})) or "-"
        kept = ok[0].get("kept_models", {})
        lines.append(
            "| %s | %d | %d | %d of %d | %.2f | %.2f | %.2f | %g | %s / %s | %.0f | %s | %s | %s | %s |"
            % (
                case,
                len(ok),
                len(ok[0]["windows"]),
                sum(w["accepted"] for w in ok[0]["windows"]),
                len(ok[0]["windows"]),
                _med(walls),
                max(walls),
                _med([max(w["wall_s"] for w in r["windows"]) for r in ok if r["windows"]]),
                _med([w["meshes"] for r in ok for w in r["windows"]]),
                kept.get("hits", "-"),
                kept.get("misses", "-"),
                _med([r.get("peak_rss_mb") for r in ok]),
                "yes" if len({r["digest"] for r in ok}) == 1 else "NO (%d digests)" % len({r["digest"] for r in ok}),
                "yes" if all(r["ok"] for r in ok) else "no",
                "%.3f" % ok[0]["mission_J_paper"] if "mission_J_paper" in ok[0] else "-",
                why,
            )
        )
    lines += [
        "",
        "Split of a window, seconds (medians over windows and runs): the hp loop is build + "
        "transformation + initialisation (`build`), NLP set-up and IPOPT (`solve`), error estimate "
        "(`error`); `rest` = wall - hp loop - fly check (window set-up, extraction). `built ahead`: "
        "the window's model, NLP and templates built after the window before it was decided, in "
        "that window's slack (`window.prepare_ahead`); not in `wall`.",
        "",
        "| case | wall | hp loop | build | solve | error | fly check | rest | built ahead (before the window) |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    for case, runs in results.items():
        ws = [w for r in runs if "error" not in r for w in r["windows"]]
        if not ws:
            continue
        rest = [w["wall_s"] - (w["hp_s"] or 0.0) - (w["fly_s"] or 0.0) for w in ws]
        lines.append(
            "| %s | %.2f | %.2f | %.2f | %.2f | %.2f | %.2f | %.2f | %.2f |"
            % (
                case,
                _med([w["wall_s"] for w in ws]),
                _med([w["hp_s"] for w in ws]),
                _med([w["build_s"] for w in ws]),
                _med([w["solve_s"] for w in ws]),
                _med([w["error_s"] for w in ws]),
                _med([w["fly_s"] for w in ws]),
                _med(rest),
                _med([w.get("prepare_s", 0.0) for w in ws]),
            )
        )
    lines += [
        "",
        "Windows of the first run of each case:",
        "",
        "| case | t0 s | used | wall s | built ahead s | meshes | IPOPT it | reason |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for case, runs in results.items():
        ok = [r for r in runs if "error" not in r]
        for w in ok[0]["windows"] if ok else []:
            lines.append(
                "| %s | %.2f | %s | %.2f | %.2f | %d | %s | %s |"
                % (
                    case,
                    w["t0"],
                    "yes" if w["accepted"] else "no",
                    w["wall_s"],
                    w.get("prepare_s", 0.0),
                    w["meshes"],
                    w["ipopt_iterations"],
                    w["reason"] or "-",
                )
            )
    load = os.getloadavg()
    lines += [
        "",
        "%s, %d cores, Python %s, %s; load average at the end %.2f %.2f %.2f; %d runs per case, "
        "interleaved"
        % (platform.machine(), os.cpu_count(), platform.python_version(), platform.platform(), *load, reps),
    ]
    return lines


def main(argv=None):
    argv = sys.argv[1:] if argv is None else argv
    if argv and argv[0] == "--child":
        print(json.dumps(child(*argv[1:3]), default=float))
        return 0
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--cases", nargs="+", default=list(CASES), choices=list(CASES))
    p.add_argument("--reps", type=int, default=3)
    p.add_argument(
        "--variants",
        nargs="+",
        default=["default"],
        choices=list(VARIANTS),
        help="window settings to compare, interleaved (VARIANTS)",
    )
    p.add_argument("--out", default=str(ROOT / "bench" / "results_online.md"))
    args = p.parse_args(argv)
    label = lambda c, v: c if args.variants == ["default"] else "%s %s" % (c, v)  # noqa: E731
    results = {label(c, v): [] for c in args.cases for v in args.variants}
    runs = [(case, variant) for case in args.cases for variant in args.variants]
    for rep in range(args.reps):
        # A B ... then ... B A: a slot that is systematically slower (the process after another
        # one's exit) falls on every variant alike
        for case, variant in runs if rep % 2 == 0 else runs[::-1]:
            t0 = time.perf_counter()
            r = spawn(case, variant)
            results[label(case, variant)].append(r)
            print(
                "[%d/%d] %s: %s (%.0f s wall)"
                % (
                    rep + 1,
                    args.reps,
                    label(case, variant),
                    r["error"].splitlines()[-1][:80]
                    if "error" in r
                    else "%d windows, %d used, %.1f s"
                    % (len(r["windows"]), sum(w["accepted"] for w in r["windows"]), r["total_s"]),
                    time.perf_counter() - t0,
                ),
                flush=True,
            )
    text = "\n".join(["# Online replanning (`bench/bench_online.py`)", ""] + tables(results, args.reps)) + "\n"
    print(text)
    Path(args.out).write_text(text)
    Path(args.out).with_suffix(".json").write_text(json.dumps(results, indent=1, default=float))
    return 0


if __name__ == "__main__":
    sys.exit(main())
