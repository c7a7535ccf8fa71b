"""Engine benchmark: pyomo_ucav.lgr against dae.collocation at equal node counts.

For each benchmark problem of ``models/benchmarks`` and each discretiser
(``pyomo_ucav.lgr`` with the paper's LGR scheme, ``dae.collocation`` with
``LAGRANGE-RADAU``) on the same uniform mesh (K intervals x N points), print:
NLP size, IPOPT iterations, model build time, solve time (medians over
``--repeat`` runs) and the objective error against the published optimum.

    python bench/bench_engine.py [--repeat 5] [--out bench/results_engine.md]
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

#: (module, K intervals, N points per interval, solver options)
CASES = [
    ("bryson_denham", 10, 6, {}),
    ("brachistochrone", 4, 8, {}),
    ("linear_quadratic", 2, 8, {}),
    ("goddard", 10, 6, {}),
    ("min_time_climb", 10, 6, {}),
    ("hypersensitive", 20, 8, {}),
]


def run_once(mod, method, K, N, options):
    t0 = time.perf_counter()
    m = mod.build()
    if method == "pyomo_ucav.lgr":
        pe.TransformationFactory("pyomo_ucav.lgr").apply_to(m, wrt=m.t, mesh=pu.Mesh.uniform(K, N))
    else:
        pe.TransformationFactory("dae.collocation").apply_to(m, wrt=m.t, nfe=K, ncp=N, scheme="LAGRANGE-RADAU")
    mod.initialize(m)
    build = time.perf_counter() - t0
    res = pu.solve(m, options={"tol": 1e-8, **options})
    return build, res


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--repeat", type=int, default=5)
    ap.add_argument("--only", nargs="*", help="problem modules to run")
    ap.add_argument("--out", default=str(Path(__file__).with_name("results_engine.md")))
    args = ap.parse_args(argv)
    head = (
        "| problem | discretiser | K x N | NLP vars x cons | IPOPT iter | build s | solve s | objective | rel. error |"
    )
    lines = [head, "|" + "---|" * 9]
    print(head)
    for name, K, N, options in CASES:
        if args.only and name not in args.only:
            continue
        mod = importlib.import_module("models.benchmarks." + name)
        ref = mod.REFERENCE["objective"]
        for method in ("pyomo_ucav.lgr", "dae.collocation"):
            builds, solves, res = [], [], None
            for _ in range(args.repeat):
                b, res = run_once(mod, method, K, N, options)
                builds.append(b)
                solves.append(res.wall_time)
            err = abs(res.objective - ref) / max(abs(ref), 1e-12)
            row = "| %s | %s | %dx%d | %sx%s | %s | %.3f | %.3f | %.8g | %.2e%s |" % (
                name,
                method,
                K,
                N,
                res.n_variables,
                res.n_constraints,
                res.iterations,
                statistics.median(builds),
                statistics.median(solves),
                res.objective,
                err,
                "" if res.ok else " (%s)" % res.status,
            )
            print(row, flush=True)
            lines.append(row)
    footer = "\nmedians over %d runs; %s, Python %s, %s" % (
        args.repeat,
        platform.processor() or platform.machine(),
        platform.python_version(),
        platform.platform(),
    )
    print(footer)
    Path(args.out).write_text("\n".join(lines) + "\n" + footer + "\n")


if __name__ == "__main__":
    main()
