"""Start-up time: a fresh ``python -c "import pyomo_ucav"`` and a first tiny solve, this
checkout against another (``--before DIR``, e.g. a ``git worktree`` of an older commit),
interleaved A B A B, medians over ``--reps`` (issue 9: Pyomo's deferred-import hook).

    python bench/bench_startup.py [--reps 9] [--before /tmp/before] [--out bench/results_startup.md]
"""

from __future__ import annotations

import argparse
import os
import statistics
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "bench"))

from report import finish  # noqa: E402

SCRIPTS = {
    "import pyomo_ucav": "import pyomo_ucav",
    "import + first solve": (
        "import pyomo_ucav, pyomo.environ as pyo\n"
        "m = pyo.ConcreteModel(); m.x = pyo.Var(initialize=0.0)\n"
        "m.o = pyo.Objective(expr=(m.x - 2) ** 2)\n"
        "assert pyomo_ucav.solve(m).ok"
    ),
    # the race's script row (bench/race.py): imports, build, transformation, solve
    "race script: Bryson-Denham 10x6": (
        "import pyomo.environ as pe, pyomo_ucav as pu\n"
        "from models.benchmarks import bryson_denham as mod\n"
        "m = mod.build()\n"
        "pe.TransformationFactory('pyomo_ucav.lgr').apply_to(m, wrt=m.t, mesh=pu.Mesh.uniform(10, 6))\n"
        "mod.initialize(m)\n"
        "assert pu.solve(m, options={'tol': 1e-8}).ok"
    ),
}


def timed(checkout, code):
    env = dict(os.environ, PYTHONPATH=str(checkout))
    t0 = time.perf_counter()
    subprocess.run([sys.executable, "-c", code], cwd=checkout, env=env, check=True, capture_output=True)
    return time.perf_counter() - t0


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--reps", type=int, default=9)
    ap.add_argument("--before", type=Path)
    ap.add_argument("--out", type=Path, default=ROOT / "bench" / "results_startup.md")
    args = ap.parse_args(argv)
    codes = {"this": ROOT} | ({"before": args.before.resolve()} if args.before else {})
    times = {(s, c): [] for s in SCRIPTS for c in codes}
    for _ in range(args.reps):
        for s, code in SCRIPTS.items():
            for c, checkout in codes.items():
                times[s, c].append(timed(checkout, code))
    lines = [
        "# Start-up (`bench/bench_startup.py`)",
        "",
        "Fresh `python -c` processes, %d runs each, interleaved; seconds." % args.reps,
        "",
        "| script | code | median | min-max |",
        "|---|---|---|---|",
    ]
    for (s, c), t in times.items():
        lines.append("| %s | %s | %.2f | %.2f-%.2f |" % (s, c, statistics.median(t), min(t), max(t)))
    finish(lines, args.out)


if __name__ == "__main__":
    main()
