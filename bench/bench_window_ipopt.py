"""IPOPT settings for the online windows, chosen by measurement: every window NLP of a run re-solved.

An online case is run once (`models.ucav.online.run_online`) with a hook on
the hp driver's solve that records, for every mesh of every window, the NLP's
input: the kept model (`pyomo_ucav.reuse`), the values, bounds and fixed
flags of its variables (data and start point) and the options used. Each
recorded NLP is then solved again from that input with each variant of the
options, interleaved (A B C A B C ...) over ``--reps`` repetitions: status,
IPOPT iterations and time (median), the objective against the recorded
solve's. Printed and written as Markdown (``--out``).

    python bench/bench_window_ipopt.py [--cases case1 case2] [--reps 3]
"""

from __future__ import annotations

import argparse
import logging
import statistics
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "bench"))

from report import finish  # noqa: E402

CASES = {"case1": "online_case1.toml", "case2": "online_case2.toml"}

#: option changes compared against the recorded options (the scenario's, with the window's warm ones)
VARIANTS = {
    "recorded": {},
    "mu_init=1e-2": {"mu_init": 1e-2},
    "mu_init=1e-6": {"mu_init": 1e-6},
    "mu_strategy=adaptive": {"mu_strategy": "adaptive"},
    "mumps_pivot_order=0 (AMD)": {"mumps_pivot_order": 0},
    "bound_push=1e-2": {"bound_push": 1e-2, "bound_frac": 1e-2},
    "no obj_scaling": {"obj_scaling_factor": 1.0},
    "tol=1e-5": {"tol": 1e-5},
    "mu_init=1e-3": {"mu_init": 1e-3},
    "bound_push=1e-3": {"bound_push": 1e-3, "bound_frac": 1e-3},
    "least_square_init_duals": {"least_square_init_duals": "yes"},
    "mu_oracle=quality-function": {"mu_strategy": "adaptive", "mu_oracle": "quality-function"},
    "mu_oracle=probing": {"mu_strategy": "adaptive", "mu_oracle": "probing"},
    "mu_oracle=loqo": {"mu_strategy": "adaptive", "mu_oracle": "loqo"},
    "monotone": {"mu_strategy": "monotone"},
    "corrector=affine": {"corrector_type": "affine"},
    "mumps_mem_percent=100": {"mumps_mem_percent": 100},
    "corrector=affine, push 1e-3": {"corrector_type": "affine", "bound_push": 1e-3, "bound_frac": 1e-3},
    "adaptive_mu_globalization=never-monotone": {
        "mu_strategy": "adaptive",
        "adaptive_mu_globalization": "never-monotone-mode",
    },
}


def record(case):
    """Run ``case``; returns [(label, kept entry, snapshot, options, recorded SolveResult)]."""
    import pyomo_ucav.driver as driver
    from models.ucav.online import ensure_offline, run_online

    logging.getLogger("pyomo.core").setLevel(logging.ERROR)
    logging.getLogger("pyomo_ucav").setLevel(logging.ERROR)
    solves, original = [], driver._solve

    def hooked(model, solver, options, scaling, warm, kept=None, *args, **kwargs):
        snap = None
        if kept is not None:
            nlp = kept.nlp()
            snap = [(v, v.value, v.lb, v.ub, v.fixed) for v in nlp.variables]
        res = original(model, solver, options, scaling, warm, kept, *args, **kwargs)
        if snap is not None:
            solves.append(("%s solve %d" % (case, len(solves) + 1), kept, snap, dict(options or {}), res))
        return res

    driver._solve = hooked
    path = ROOT / "models" / "scenarios" / CASES[case]
    try:
        run_online(path, offline=ensure_offline(path, verbose=False), verbose=False, figures=False)
    finally:
        driver._solve = original
    return solves


def replay(kept, snap, options):
    import pyomo_ucav as pu

    for v, val, lb, ub, fixed in snap:
        v.set_value(val, skip_validation=True)
        v.setlb(lb)
        v.setub(ub)
        if fixed != v.fixed:
            v.fix() if fixed else v.unfix()
    t0 = time.perf_counter()
    res = pu.solve(kept.model, options=options, nlp=kept.nlp())
    return res, time.perf_counter() - t0


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--cases", nargs="+", default=list(CASES), choices=list(CASES))
    p.add_argument("--reps", type=int, default=3)
    p.add_argument("--variants", nargs="+", default=list(VARIANTS), choices=list(VARIANTS))
    p.add_argument("--out", default=str(ROOT / "bench" / "results_window_ipopt.md"))
    args = p.parse_args(argv)
    solves = [s for case in args.cases for s in record(case)]
    print("%d window NLPs recorded" % len(solves), flush=True)
    rows = {}  # (solve label, variant) -> list of (status, iterations, seconds, objective)
    for rep in range(args.reps):
        for label, kept, snap, options, _ in solves:
            for name in args.variants:
                res, wall = replay(kept, snap, {**options, **VARIANTS[name]})
                rows.setdefault((label, name), []).append(
                    (res.status, res.iterations, res.timings.get("ipopt", wall), res.objective)
                )
        print("repetition %d of %d done" % (rep + 1, args.reps), flush=True)
    lines = [
        "# IPOPT settings on the online windows (`bench/bench_window_ipopt.py`)",
        "",
        "Every mesh of every window of %s, re-solved from its recorded start with each variant "
        "(interleaved, %d repetitions; time = median IPOPT seconds, summed over the NLPs)."
        % (", ".join(args.cases), args.reps),
        "",
        "| variant | NLPs solved | not optimal | IPOPT it (sum) | IPOPT s (sum of medians) | "
        "largest objective change vs recorded |",
        "|---|---|---|---|---|---|",
    ]
    for name in args.variants:
        runs = [(label, rows[label, name]) for label, *_ in solves]
        bad = sum(1 for _, r in runs if r[0][0] != "optimal")
        its = sum(r[0][1] or 0 for _, r in runs)
        secs = sum(statistics.median(x[2] for x in r) for _, r in runs)
        ref = {label: res.objective for label, *_, res in solves}
        change = max(
            (
                abs(r[0][3] - ref[label]) / max(abs(ref[label]), 1e-12)
                for label, r in runs
                if r[0][0] == "optimal" and ref[label] == ref[label]
            ),
            default=float("nan"),
        )
        lines.append("| %s | %d | %d | %d | %.2f | %.1e |" % (name, len(runs), bad, its, secs, change))
    lines += [
        "",
        "Per NLP (iterations, median IPOPT seconds, status if not optimal):",
        "",
        "| NLP | " + " | ".join(args.variants) + " |",
        "|---|" + "---|" * len(args.variants),
    ]
    for label, *_ in solves:
        cells = []
        for name in args.variants:
            st, it, _, _ = rows[label, name][0]
            secs = statistics.median(x[2] for x in rows[label, name])
            cells.append("%s, %.3f s" % (it, secs) + ("" if st == "optimal" else " " + st))
        lines.append("| %s | %s |" % (label, " | ".join(cells)))
    finish(lines, args.out)
    return 0


if __name__ == "__main__":
    sys.exit(main())
