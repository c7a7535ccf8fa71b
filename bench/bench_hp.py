"""hp-adaptive benchmark: the two refinement strategies on the same problems.

For each problem (``models/benchmarks`` and the smooth LQ of
``tests/hp_problems.py``) and strategy (``'curvature'``, Darby-Hager-Rao 2011;
``'ph'``, Patterson-Hager-Rao 2015), run :func:`pyomo_ucav.solve_hp` from
``Mesh.uniform(4, 4)`` to the mesh tolerance and print: mesh iterations, final
collocation points, final max error, objective error against the published
optimum, IPOPT iterations and total time (median over ``--repeat`` runs); then
how many points a uniform mesh (N = 4 and N = 8 per interval) needs to reach the
same tolerance; then the IPOPT iterations of each warm-start mode, and the
mesh report of every run.

    python bench/bench_hp.py [--repeat 3] [--only hypersensitive goddard] [--max-points 1024]
"""

from __future__ import annotations

import argparse
import importlib
import platform
import statistics
import sys
import time
from pathlib import Path

import pyomo.environ as pe

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
import pyomo_ucav as pu  # noqa: E402
from pyomo_ucav.driver import solve_hp  # noqa: E402
from pyomo_ucav.error import estimate_errors  # noqa: E402
from tests.hp_problems import lq, lq_optimum  # noqa: E402

TOL = 1e-6
STRATEGIES = ("curvature", "ph")
WARM = ("cold", "primal", "full", "auto")


def _case(name, tol=TOL, mesh=None, note=""):
    mod = importlib.import_module("models.benchmarks." + name)
    return dict(
        name=name,
        build=mod.build,
        initialize=mod.initialize,
        reference=mod.REFERENCE["objective"],
        tol=tol,
        mesh=mesh or pu.Mesh.uniform(4, 4),
        note=note,
    )


def cases():
    """The problems, with their reference optimum (the modules' REFERENCE)."""
    return [
        _case("hypersensitive", note="tf = 10000; J* = 3.36206 (GPOPS-II)"),
        _case("bryson_denham", note="x <= 1/9; J* = 4"),
        _case("brachistochrone", note="free tf; J* = sqrt(pi/g)"),
        _case("goddard", note="free tf, bang-singular-bang; J* = 1.0128 (5 digits)"),
        _case("min_time_climb", note="F-4, yapss tables; J* = 320.45 s (yapss, rel 1e-3)"),
        _case("linear_quadratic", note="x' = u: the residual is zero on any mesh"),
        dict(
            name="lq_unstable",
            build=lq,
            initialize=None,
            reference=lq_optimum(),
            tol=TOL,
            mesh=pu.Mesh.uniform(4, 4),
            note="x' = x + u, T = 2; analytic J*",
        ),
    ]


def run_hp(case, strategy, warm="auto"):
    t0 = time.perf_counter()
    hp = solve_hp(
        case["build"],
        mesh=case["mesh"],
        tol=case["tol"],
        strategy=strategy,
        initialize=case["initialize"],
        warm_start=warm,
        verbose=False,
    )
    return hp, time.perf_counter() - t0


def uniform_points(case, degree, max_points):
    """Fewest points of ``Mesh.uniform(K, degree)`` with max error <= tol (None: > max_points)."""

    def ok(K):
        m = case["build"]()
        mesh = {"t": pu.Mesh.uniform(K, degree)}
        pe.TransformationFactory("pyomo_ucav.lgr").apply_to(m, mesh=mesh)
        if case["initialize"] is not None:
            case["initialize"](m)
        res = pu.solve(m)
        if not res.ok:
            return False
        return max(e.max_error for e in estimate_errors(m, case["build"]).values()) <= case["tol"]

    lo, K = 0, 1
    while not ok(K):
        lo, K = K, 2 * K
        if K * degree > max_points:
            return None
    while K - lo > 1:  # bisection between the last failure and the first success
        mid = (lo + K) // 2
        lo, K = (lo, mid) if ok(mid) else (mid, K)
    return K * degree


def _fmt_points(p, max_points):
    return "> %d" % max_points if p is None else str(p)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--only", nargs="*", help="problem names to run")
    ap.add_argument("--max-points", type=int, default=2048, help="largest uniform mesh tried (collocation points)")
    ap.add_argument("--no-uniform", action="store_true", help="skip the uniform-mesh search")
    ap.add_argument("--no-warm", action="store_true", help="skip the warm-start comparison")
    ap.add_argument("--out", default=str(Path(__file__).with_name("results_hp.md")))
    args = ap.parse_args(argv)
    selected = [c for c in cases() if not args.only or c["name"] in args.only]

    out = [
        "# hp-adaptive mesh refinement: curvature (Darby-Hager-Rao) vs ph (Patterson-Hager-Rao)",
        "",
        "Initial mesh 4 x 4, degree range (3, 10), tolerance %.0e on the relative "
        "integrated dynamics error and the path violation, warm start 'auto'." % TOL,
        "",
    ]
    head = "| problem | strategy | meshes | points | max error | objective | rel. obj. error | IPOPT iter | total s |"
    out += [head, "|" + "---|" * 9]
    print(head)
    reports, runs = [], {}
    for case in selected:
        for strategy in STRATEGIES:
            timed = [run_hp(case, strategy) for _ in range(max(args.repeat, 1))]
            hp = timed[0][0]
            runs[case["name"], strategy] = hp
            wall = statistics.median(t for _, t in timed)
            rel = abs(hp.objective - case["reference"]) / abs(case["reference"])
            row = "| %s | %s | %d | %d | %.2e | %.10g | %.2e | %d | %.2f |%s" % (
                case["name"],
                strategy,
                len(hp.history),
                hp.history[-1].n_collocation,
                hp.history[-1].max_error,
                hp.objective,
                rel,
                sum(h.ipopt_iterations or 0 for h in hp.history),
                wall,
                "" if hp.converged else " " + hp.reason,
            )
            print(row, flush=True)
            out.append(row)
            reports.append("### %s, %s (%s)\n\n```\n%s\n```\n" % (case["name"], strategy, case["note"], hp.table()))
    out += ["", "Objective errors are against each module's REFERENCE (published or analytic).", ""]

    if not args.no_uniform:
        head = "| problem | hp curvature | hp ph | uniform N=4 | uniform N=8 |"
        out += [
            "## Uniform mesh for the same tolerance",
            "",
            "Smallest `Mesh.uniform(K, N)` whose max error is <= %.0e (bisection on K)." % TOL,
            "",
            head,
            "|---|---|---|---|---|",
        ]
        print("\n" + head)
        for case in selected:
            pts = [uniform_points(case, n, args.max_points) for n in (4, 8)]
            row = "| %s | %d | %d | %s | %s |" % (
                case["name"],
                runs[case["name"], "curvature"].history[-1].n_collocation,
                runs[case["name"], "ph"].history[-1].n_collocation,
                *(_fmt_points(p, args.max_points) for p in pts),
            )
            print(row, flush=True)
            out.append(row)
        out.append("")

    if not args.no_warm:
        head = "| problem | strategy | " + " | ".join("%s: IPOPT iter (meshes, s)" % w for w in WARM) + " |"
        out += [
            "## Warm starts",
            "",
            "IPOPT iterations summed over the refined meshes (the first mesh is always cold), "
            "with the number of meshes and the total time of one run.",
            "",
            head,
            "|" + "---|" * (2 + len(WARM)),
        ]
        print("\n" + head)
        for case in selected:
            for strategy in STRATEGIES:
                cells = []
                for warm in WARM:
                    hp, wall = run_hp(case, strategy, warm)
                    its = sum(h.ipopt_iterations or 0 for h in hp.history[1:])
                    retry = sum(h.warm_start.endswith("(retry)") for h in hp.history)
                    cells.append("%d (%d, %.2f)%s" % (its, len(hp.history), wall, " %d retry" % retry if retry else ""))
                row = "| %s | %s | %s |" % (case["name"], strategy, " | ".join(cells))
                print(row, flush=True)
                out.append(row)
        out.append("")

    out += ["## Mesh reports", ""] + reports
    out.append(
        "medians over %d runs; %s, Python %s, %s"
        % (args.repeat, platform.machine(), platform.python_version(), platform.platform())
    )
    Path(args.out).write_text("\n".join(out) + "\n")
    print("\nwritten", args.out)


if __name__ == "__main__":
    main()
