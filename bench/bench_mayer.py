"""Lagrange and Mayer forms of the benchmark costs under the hp driver's defaults.

For every problem of ``models/benchmarks`` (and, where it has a running cost, its
Mayer form ``build(cost='mayer')``: the cost as a state with its own ODE, the
objective its final value), run :func:`pyomo_ucav.solve_hp` cold from
``Mesh.uniform(4, 4)`` with the engine's defaults (no options, no scaling) and
each refinement strategy to mesh tolerance 1e-6, twice, interleaved: with IPOPT's
own start on every start without multipliers (``solve(quadrature=False)``, the
engine before the quadrature-state start) and with the defaults (the quadrature
states' multipliers, :func:`pyomo_ucav.costate.quadrature_multipliers`). Prints the
outcome, meshes, IPOPT iterations summed over the meshes, the objective, its
relative error against the module's REFERENCE and the wall time (median of
``--repeat`` runs).

    python bench/bench_mayer.py [--only hypersensitive bryson_denham] [--strategy ph] [--repeat 3]
"""

from __future__ import annotations

import argparse
import functools
import importlib
import platform
import statistics
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
import pyomo_ucav as pu  # noqa: E402
import pyomo_ucav.driver as driver  # noqa: E402
from pyomo_ucav.solver import solve  # noqa: E402

#: the modules of ``models/benchmarks`` and the cost forms each has (``'-'``: no running cost)
PROBLEMS = {
    "brachistochrone": ("-",),
    "bryson_denham": ("lagrange", "mayer"),
    "goddard": ("-",),
    "hypersensitive": ("lagrange", "mayer"),
    "linear_quadratic": ("lagrange", "mayer"),
    "min_time_climb": ("-",),
}
#: the two engines compared: ``solve``'s ``quadrature`` setting
STARTS = {"IPOPT's own": False, "quadrature": True}


def run(name, form, strategy, quadrature=True, tol=1e-6):
    """One cold hp run; a row of the table."""
    mod = importlib.import_module("models.benchmarks." + name)
    build = mod.build if form == "-" else functools.partial(mod.build, cost=form)
    driver.solve = functools.partial(solve, quadrature=quadrature)  # the driver's solve
    try:
        t0 = time.perf_counter()
        hp = pu.solve_hp(
            build,
            mesh=pu.Mesh.uniform(4, 4),
            initialize=mod.initialize,
            config=pu.HPConfig(tol=tol, strategy=strategy, max_iterations=20),
            verbose=False,
        )
        wall = time.perf_counter() - t0
    finally:
        driver.solve = solve
    ref = mod.REFERENCE["objective"]
    return dict(
        reason=hp.reason,
        meshes=len(hp.history),
        ipopt=sum(h.ipopt_iterations or 0 for h in hp.history),
        objective=hp.objective,
        error=abs(hp.objective - ref) / abs(ref),
        wall=wall,
    )


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--only", nargs="*", default=None)
    ap.add_argument("--strategy", nargs="*", default=["curvature", "ph"])
    ap.add_argument("--repeat", type=int, default=1)
    args = ap.parse_args(argv)
    run("linear_quadratic", "lagrange", "ph")  # imports and first compilations, untimed
    print("| problem | form | strategy | start | outcome | meshes | IPOPT it | objective | rel. error | wall s |")
    print("|---|---|---|---|---|---|---|---|---|---|")
    for name, forms in PROBLEMS.items():
        if args.only and name not in args.only:
            continue
        for form in forms:
            for strategy in args.strategy:
                runs = {label: [] for label in STARTS}
                for _ in range(args.repeat):
                    for label, quadrature in STARTS.items():
                        runs[label].append(run(name, form, strategy, quadrature))
                for label, rs in runs.items():
                    r = rs[0]
                    print(
                        "| %s | %s | %s | %s | %s | %d | %d | %.10g | %.1e | %.2f |"
                        % (
                            name,
                            form,
                            strategy,
                            label,
                            r["reason"],
                            r["meshes"],
                            r["ipopt"],
                            r["objective"],
                            r["error"],
                            statistics.median(x["wall"] for x in rs),
                        ),
                        flush=True,
                    )
    print(
        "\nMachine: %s, Python %s; %d run(s) each, interleaved."
        % (platform.platform(), platform.python_version(), args.repeat)
    )


if __name__ == "__main__":
    main()
