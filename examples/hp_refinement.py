"""hp-adaptive LGR collocation on the hyper-sensitive problem (Rao & Mease).

min ½∫(x² + u²) dt, ẋ = −x³ + u, x(0) = 1, x(10000) = 1.5: two boundary layers
of width ~10 time units at the ends of a 10000-unit horizon. Starting from
4 intervals x 4 points, :func:`pyomo_ucav.solve_hp` refines with the paper's
curvature rule (Darby, Hager & Rao 2011) until the relative dynamics error is
below 1e-6 everywhere; it prints the mesh report, compares the objective with
the published J* = 3.36206, and writes the mesh plot (whole horizon, and both
boundary layers zoomed) to ``runs/hp_refinement/``.

    python examples/hp_refinement.py [--strategy ph] [--tol 1e-6]
"""

import argparse
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
import pyomo_ucav as pu  # noqa: E402
from pyomo_ucav.driver import solve_hp  # noqa: E402
from models.benchmarks import hypersensitive as problem  # noqa: E402


def main(argv=None):
    ap = argparse.ArgumentParser(description="hp refinement of the hyper-sensitive problem")
    ap.add_argument("--strategy", default="curvature", choices=["curvature", "ph"])
    ap.add_argument("--tol", type=float, default=1e-6)
    ap.add_argument("--out", default=str(ROOT / "runs" / "hp_refinement"))
    args = ap.parse_args(argv)

    # one builder call per mesh; the analytic boundary-layer guess on the first
    hp = solve_hp(
        problem.build,
        mesh=pu.Mesh.uniform(4, 4),
        tol=args.tol,
        degree_range=(3, 10),
        strategy=args.strategy,
        initialize=problem.initialize,
    )

    J_star = problem.REFERENCE["objective"]
    print(
        "\nobjective %.8f, published %.5f (relative difference %.1e)"
        % (hp.objective, J_star, abs(hp.objective - J_star) / J_star)
    )
    mesh = hp.mesh
    print(
        "final mesh: %d intervals, %d collocation points; narrowest interval %.2e of the "
        "horizon (%.3g time units)" % (mesh.intervals, mesh.n_collocation, min(mesh.widths), min(mesh.widths) * 10000.0)
    )

    out = Path(args.out)
    paths = [hp.plot(out / ("mesh_%s.png" % args.strategy))]
    # the boundary layers are 1e-3 of the horizon: zoom on each end
    paths.append(hp.plot(out / ("mesh_%s_start.png" % args.strategy), xlim=(0.0, 2e-3)))
    paths.append(hp.plot(out / ("mesh_%s_end.png" % args.strategy), xlim=(1.0 - 2e-3, 1.0)))
    (out / ("mesh_report_%s.txt" % args.strategy)).write_text(hp.table() + "\n")
    for p in paths:
        print("wrote", p)
    return hp


if __name__ == "__main__":
    main()
