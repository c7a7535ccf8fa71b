"""One pyomo.dae model, two discretisers, two solvers.

The brachistochrone of ``models/benchmarks/brachistochrone.py`` (published
optimum t_f = sqrt(pi x_f / g)) is discretised by pyomo.dae's
``dae.collocation`` (LAGRANGE-RADAU) and by ``pyomo_ucav.lgr`` (the paper's
LGR scheme) on the same mesh, and each NLP is solved by in-process IPOPT
(``cyipopt``) and, if installed, by ``ripopt``.

    python examples/compare_dae_lgr.py
"""

import sys
from pathlib import Path

import pyomo.environ as pe

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
import pyomo_ucav as pu  # noqa: E402
from models.benchmarks import brachistochrone as problem  # noqa: E402

K, N = 4, 6


def discretise(method):
    m = problem.build()
    if method == "dae.collocation":
        pe.TransformationFactory("dae.collocation").apply_to(m, wrt=m.t, nfe=K, ncp=N, scheme="LAGRANGE-RADAU")
    else:
        pe.TransformationFactory("pyomo_ucav.lgr").apply_to(m, wrt=m.t, mesh=pu.Mesh.uniform(K, N), scheme="LGR")
    problem.initialize(m)
    return m


def main():
    ref = problem.REFERENCE["objective"]
    print("brachistochrone, %d intervals x %d points; published optimum %.12f" % (K, N, ref))
    print("%-16s %-8s %-10s %6s %16s %10s" % ("discretiser", "solver", "status", "iter", "objective", "rel.err"))
    for method in ("dae.collocation", "pyomo_ucav.lgr"):
        for solver in ("cyipopt", "ripopt"):
            if not pu.solver_available(solver):
                print("%-16s %-8s not installed: %s" % (method, solver, pu.solver.SETUP_HINT[solver]))
                continue
            res = pu.solve(discretise(method), solver=solver, options={"tol": 1e-10})
            print(
                "%-16s %-8s %-10s %6s %16.12f %10.2e"
                % (method, solver, res.status, res.iterations, res.objective, abs(res.objective - ref) / ref)
            )


if __name__ == "__main__":
    main()
