"""One fixed-mesh solve of a scenario, end to end, and its command line.

``python -m models.ucav models/scenarios/offline_case1.toml --out runs/case1``
builds, discretises (scenario ``[mesh]`` or ``--intervals/--degree``),
initialises, solves, extracts, re-checks and plots.  For the hp-adaptive
planner use ``pyomo-ucav plan`` (`protocol`).
"""

import argparse
import json
import logging
import time
from dataclasses import dataclass
from pathlib import Path

from .guess import initialize
from .model import build_model
from .plots import plot_all
from .recheck import RecheckReport, recheck
from .scenario import Scenario, load_scenario
from .solution import extract
from .transcribe import SolveSummary, discretize, solve


@dataclass
class RunResult:
    """What `run_scenario` produced: the solved model, its summary, extracted solution and re-check."""

    scenario: Scenario
    model: object
    summary: SolveSummary
    solution: dict
    check: RecheckReport | None
    build_time: float
    figures: list


def run_scenario(scenario, intervals=None, degree=None, out_dir=None, check=True, **solver_options):
    """Solve ``scenario`` (a `Scenario` or a path) on a fixed mesh; see module doc."""
    scenario = scenario if isinstance(scenario, Scenario) else load_scenario(scenario)
    start = time.perf_counter()
    model = build_model(scenario)
    discretize(model, scenario, intervals, degree)
    initialize(model, scenario)
    build_time = time.perf_counter() - start
    summary = solve(model, scenario, **solver_options)
    solution = extract(model, scenario)
    report = recheck(solution, scenario) if check and summary.optimal else None
    figures = plot_all(solution, scenario, out_dir) if out_dir else []
    return RunResult(scenario, model, summary, solution, report, build_time, figures)


def main(argv=None):
    """Command line of ``python -m models.ucav``; returns 0 on an optimal solve."""
    parser = argparse.ArgumentParser(prog="python -m models.ucav", description=__doc__.split("\n")[0])
    parser.add_argument("scenario", help="scenario TOML file")
    parser.add_argument("--out", default=None, help="directory for the figures and summary.txt")
    parser.add_argument("--intervals", type=int, default=None, help="mesh intervals per phase")
    parser.add_argument("--degree", type=int, default=None, help="LGR points per interval")
    args = parser.parse_args(argv)
    logging.getLogger("pyomo.core").setLevel(logging.ERROR)  # W1002 on loading bound-touching values
    res = run_scenario(args.scenario, args.intervals, args.degree, args.out)
    s, obj = res.summary, res.solution["objective"]
    lines = [
        f"{res.scenario.title}",
        f"  {s.termination}: {s.iterations} IPOPT iterations, {s.wall_time:.1f} s (build {res.build_time:.1f} s)",
        f"  J = {obj['J']:.6f}  (paper convention, T_ref = 1 s: {obj['J_paper']:.3f})",
        "  terms [s]: " + ", ".join(f"{k} {v:.3f}" for k, v in obj["terms"].items()),
    ]
    for rel in res.solution["releases"]:
        lines.append(
            f"  release {rel['vehicle']} -> {rel['target']} at {rel['time']:.2f} s "
            f"(t_ic {rel['commanded_time']}), range {rel['range_km']:.2f} km"
        )
    if res.check is not None:
        lines.append(
            "  re-check: "
            + json.dumps({k: (round(v, 4) if isinstance(v, float) else v) for k, v in res.check.worst().items()})
        )
        lines.append("  violations: " + ("none" if not res.check.violations() else "; ".join(res.check.violations())))
    print("\n".join(lines))
    if args.out:
        Path(args.out, "summary.txt").write_text("\n".join(lines) + "\n")
    return 0 if s.optimal else 1
