"""Paper Tables 5 and 6, Figs 15 and 16: offline cases 1 and 2 over node ranges.

For each node range [N_min-N_max] of the paper ([2-3], [3-5], [5-8], [8-12])
the offline case is planned by the hp-adaptive driver (the paper's curvature
rule) with that degree range, starting from the scenario's intervals at
degree N_min. Printed and written to ``runs/node_range/``: runtime, objective
(ours, and the paper's eq 12 sum), mesh iterations, final points, whether the
mesh tolerance was met, next to the paper's numbers; one 3-D figure per case
with the formation trajectory of every node range.

    python examples/node_range_study.py [--cases 1 2] [--ranges 2-3 3-5 5-8 8-12]

A long study (about 2 to 10 minutes per run on 2 cores); ``make node-range``.
"""

import argparse
import platform
import sys
import time
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
from pyomo_ucav.plan import run_plan  # noqa: E402
from models.ucav import load_scenario  # noqa: E402
from models.ucav.plots import THREAT_COLOURS, hemisphere, aircraft_colours, series  # noqa: E402
from models.ucav.protocol import plan_spec  # noqa: E402
from models.ucav.solution import extract  # noqa: E402

#: paper Tables 5 and 6: node range -> (planning runtime s, objective)
PAPER = {
    1: {(2, 3): (48.50, 194.22), (3, 5): (73.00, 193.72), (5, 8): (120.63, 193.50), (8, 12): (173.11, 193.26)},
    2: {(2, 3): (194.34, 218.34), (3, 5): (456.34, 217.74), (5, 8): (540.00, 216.25), (8, 12): (981.75, 215.47)},
}


def with_range(scenario, lo, hi):
    """The scenario with node range [lo, hi], starting at degree lo."""
    mesh = scenario.mesh.model_copy(update={"node_range": (lo, hi), "degree": lo})
    return scenario.model_copy(update={"mesh": mesh})


def run(case, lo, hi):
    scn = with_range(load_scenario(ROOT / "models" / "scenarios" / f"offline_case{case}.toml"), lo, hi)
    print(f"\n== offline case {case}, node range [{lo}-{hi}]", flush=True)
    start = time.perf_counter()
    hp = run_plan(plan_spec(scn), verbose=True)
    runtime = time.perf_counter() - start
    row = {
        "case": case,
        "range": (lo, hi),
        "runtime": runtime,
        "reason": hp.reason,
        "status": hp.result.status if hp.result else "none",
        "meshes": len(hp.history),
        "points": hp.history[hp.selected].n_collocation if hp.selected is not None else 0,
        "J": float("nan"),
        "J_paper": float("nan"),
        "solution": None,
    }
    if hp.result is not None and hp.result.ok:
        sol = extract(hp.model, scn)
        row.update(J=sol["objective"]["J"], J_paper=sol["objective"]["J_paper"], solution=sol)
    return scn, row


def figure(case, scn, rows, path):
    """Figs 15/16: 3-D trajectories per node range."""
    fig = plt.figure(figsize=(13, 10))
    colours = aircraft_colours(scn)
    for i, row in enumerate(rows):
        ax = fig.add_subplot(2, 2, i + 1, projection="3d")
        for t in scn.threats:
            tt = scn.threat_types[t.type]
            hemisphere(
                ax, t.position_km, tt.zone_radius_km, THREAT_COLOURS[tt.kind], "--" if tt.kind == "radar" else "-"
            )
        if row["solution"] is not None:
            for name in scn.vehicle_names:
                xyz = [series(row["solution"], name, k)[1] for k in "xyz"]
                ax.plot(*xyz, color=colours[name], lw=2, label=name)
        for tg in scn.targets:
            ax.scatter(*tg.position_km, color="k", s=20)
        lo, hi = row["range"]
        ax.set(
            xlabel="x [km]",
            ylabel="y [km]",
            zlabel="z [km]",
            title=f"[{lo}-{hi}]: J = {row['J']:.5g}, {row['runtime']:.0f} s ({row['reason']})",
        )
        ax.view_init(elev=28, azim=-125)
        ax.legend(fontsize=7)
    fig.suptitle(f"Offline case {case}: 3-D trajectories under different node ranges (paper Fig {14 + case})")
    fig.tight_layout()
    fig.savefig(path, dpi=130)
    plt.close(fig)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--cases", nargs="*", type=int, default=[1, 2])
    ap.add_argument("--ranges", nargs="*", default=["2-3", "3-5", "5-8", "8-12"])
    ap.add_argument("--out", default=str(ROOT / "runs" / "node_range"))
    args = ap.parse_args(argv)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    ranges = [tuple(int(v) for v in r.split("-")) for r in args.ranges]
    lines = [
        "| case | node range | runtime s (ours) | J (ours, normalised) | eq 12 sum (ours) | "
        "meshes | points | mesh tol met | runtime s (paper) | objective (paper) |",
        "|" + "---|" * 10,
    ]
    for case in args.cases:
        rows, scn = [], None
        for lo, hi in ranges:
            scn, row = run(case, lo, hi)
            rows.append(row)
            paper = PAPER[case].get((lo, hi), (float("nan"), float("nan")))
            lines.append(
                "| %d | [%d-%d] | %.1f | %.6g | %.5g | %d | %d | %s | %.2f | %.2f |"
                % (
                    case,
                    lo,
                    hi,
                    row["runtime"],
                    row["J"],
                    row["J_paper"],
                    row["meshes"],
                    row["points"],
                    "yes" if row["reason"] == "converged" else row["reason"],
                    *paper,
                )
            )
            print(lines[-1], flush=True)
        figure(case, scn, rows, out / f"node_ranges_case{case}.png")
    footer = "\n%s, Python %s, %s; paper: machine not stated." % (
        platform.machine(),
        platform.python_version(),
        platform.platform(),
    )
    (out / "table.md").write_text("\n".join(lines) + "\n" + footer + "\n")
    print("\n".join(lines) + footer)


if __name__ == "__main__":
    main()
