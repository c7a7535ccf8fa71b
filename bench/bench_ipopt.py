"""IPOPT settings for the UCAV problems, chosen by measurement (issue 7).

The first (cold) mesh of offline case 1 (8 x 6 LGR points per phase, the
scenario's guess) and a warm-started later mesh (the hp run's second mesh,
from the first mesh's solution) are solved with the scenario's IPOPT options
plus one variant at a time: MUMPS orderings (``mumps_pivot_order``), pivot
tolerance, scaling and permutation, iterative refinement, the negative
curvature test, the barrier strategy. Variants run interleaved (A B C ... A B
C ...), ``--reps`` times, each in the same process on a freshly built model.
Printed and written to ``bench/results_ipopt.md``: median IPOPT wall time,
iterations, objective (a variant that lands on another local optimum says
so).

    python bench/bench_ipopt.py [--reps 3] [--only base amf]
"""

from __future__ import annotations

import argparse
import logging
import statistics
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "bench"))

from report import finish  # noqa: E402

VARIANTS = {
    "scenario options": {},
    "mumps_pivot_order=0 (AMD)": {"mumps_pivot_order": 0},
    "mumps_pivot_order=2 (AMF)": {"mumps_pivot_order": 2},
    "mumps_pivot_order=4 (PORD)": {"mumps_pivot_order": 4},
    "mumps_pivot_order=5 (METIS)": {"mumps_pivot_order": 5},
    "mumps_pivot_order=6 (QAMD)": {"mumps_pivot_order": 6},
    "mumps_pivtol=1e-8": {"mumps_pivtol": 1e-8},
    "mumps_pivtolmax=1e-6 (pivot tolerance never raised)": {"mumps_pivtolmax": 1e-6},
    "mumps_pivtolmax=1e-4": {"mumps_pivtolmax": 1e-4},
    "mumps_scaling=0": {"mumps_scaling": 0},
    "mumps_permuting_scaling=0": {"mumps_permuting_scaling": 0},
    "min_refinement_steps=0": {"min_refinement_steps": 0},
    "neg_curv_test_reg=no": {"neg_curv_test_reg": "no"},
    "mu_strategy=adaptive": {"mu_strategy": "adaptive"},
    "mu_init=1e-2": {"mu_init": 1e-2},
    "mu_init=1e-6": {"mu_init": 1e-6},
    "warm start with multipliers (mu_init 1e-6)": {"_full": True},
}


def meshes_and_start(spec):
    """The cold first mesh, and a second mesh with a warm start from the first's solution."""
    import pyomo.environ as pyo

    import pyomo_ucav as pu
    from pyomo_ucav.error import estimate_errors
    from pyomo_ucav.refine import RefineConfig, refine

    m0 = spec.build()
    pyo.TransformationFactory("pyomo_ucav.lgr").apply_to(m0, mesh=spec.mesh)
    spec.initialize(m0)
    r0 = pu.solve(m0, options=spec.config.options)
    est = estimate_errors(m0, trajectories=r0.trajectories)
    cfg = RefineConfig(tol=spec.config.tol, degree_range=spec.config.degree_range, strategy=spec.config.strategy)
    second = {name: refine(spec.mesh[name], est[name], cfg) for name in spec.mesh}
    return r0, m0, second


def solve_once(spec, which, variant, start):
    import pyomo.environ as pyo

    import pyomo_ucav as pu

    m = spec.build()
    if which == "cold mesh 0":
        pyo.TransformationFactory("pyomo_ucav.lgr").apply_to(m, mesh=spec.mesh)
        spec.initialize(m)
    else:
        r0, m0, second = start
        pyo.TransformationFactory("pyomo_ucav.lgr").apply_to(m, mesh=second)
        pu.load_trajectories(m, r0, previous=m0, multipliers=bool(VARIANTS[variant].get("_full")))
    opts = dict(spec.config.options)
    opts.update({k: v for k, v in VARIANTS[variant].items() if not k.startswith("_")})
    full = bool(VARIANTS[variant].get("_full")) and which != "cold mesh 0"
    return pu.solve(m, options=opts, warm_start=full)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--reps", type=int, default=3)
    ap.add_argument("--only", nargs="*", default=None)
    ap.add_argument("--out", default=str(ROOT / "bench" / "results_ipopt.md"))
    args = ap.parse_args(argv)
    logging.getLogger("pyomo.core").setLevel(logging.ERROR)
    from models.ucav import load_scenario, plan_spec

    spec = plan_spec(load_scenario(ROOT / "models" / "scenarios" / "offline_case1.toml"))
    names = [v for v in VARIANTS if args.only is None or any(o in v for o in args.only)]
    start = meshes_and_start(spec)
    rows = {(w, v): [] for w in ("cold mesh 0", "warm mesh 1") for v in names}
    for rep in range(args.reps):
        for which in ("cold mesh 0", "warm mesh 1"):
            for v in names:
                res = solve_once(spec, which, v, start)
                rows[(which, v)].append(res)
                print(
                    "[%d] %-12s %-30s %-10s %4s it %6.2f s  J = %.9f"
                    % (rep + 1, which, v, res.status, res.iterations, res.timings.get("ipopt", 0), res.objective),
                    flush=True,
                )
    base = {
        w: statistics.median(r.objective for r in rows[(w, "scenario options")])
        for w in ("cold mesh 0", "warm mesh 1")
        if (w, "scenario options") in rows
    }
    lines = [
        "# IPOPT settings on offline case 1 (`bench/bench_ipopt.py`)",
        "",
        "Scenario options (models/scenarios/offline_case1.toml) plus one variant; "
        "median of %d interleaved runs; IPOPT 3.14 with MUMPS (cyipopt-wheels)." % args.reps,
        "",
        "| mesh | variant | status | IPOPT it | IPOPT s (median) | min-max | "
        "evaluations s | objective | same optimum |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    for (which, v), rs in rows.items():
        t = [r.timings.get("ipopt", float("nan")) for r in rs]
        same = abs(rs[0].objective - base.get(which, rs[0].objective)) <= 1e-7 * abs(rs[0].objective)
        lines.append(
            "| %s | %s | %s | %s | %.2f | %.2f-%.2f | %.2f | %.9f | %s |"
            % (
                which,
                v,
                rs[0].status,
                rs[0].iterations,
                statistics.median(t),
                min(t),
                max(t),
                statistics.median(r.timings.get("evaluations", 0.0) for r in rs),
                rs[0].objective,
                "yes" if same else "**no**",
            )
        )
    finish(lines, args.out)
    return 0


if __name__ == "__main__":
    sys.exit(main())
