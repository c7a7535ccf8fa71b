"""MUMPS settings inside IPOPT on the race's fixed meshes: IPOPT's own time, paired in one process.

Each problem is built, transformed and solved again and again in one process, the
settings alternating solve by solve (A B C A B C ...); the table gives the median of
IPOPT's own seconds (its wall time less the NLP's evaluations, which the settings do
not touch) and the iterations, which must not change. ``default`` is the engine's
`IPOPT_DEFAULTS` (``mumps_mem_percent`` 100, since stop 29); the others change one
MUMPS option over them (IPOPT's own ``mumps_mem_percent`` is 1000).

    python bench/bench_mumps.py [--rounds 12] [--out bench/results_mumps.md]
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

from race import PROBLEMS  # noqa: E402  (the race's fixed meshes; K None: the graded hyper-sensitive one)

SETTINGS = {
    "default": {},
    "mem_percent 1000 (IPOPT's)": {"mumps_mem_percent": 1000},
    "mem_percent 10": {"mumps_mem_percent": 10},
    "no MUMPS scaling": {"mumps_scaling": 0, "mumps_permuting_scaling": 0},
}


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--rounds", type=int, default=12)
    p.add_argument("--out", default=str(ROOT / "bench" / "results_mumps.md"))
    args = p.parse_args(argv)
    logging.getLogger("pyomo").setLevel(logging.ERROR)
    from bench_ipopt_defaults import fixed_once

    lines = [
        "# MUMPS settings inside IPOPT (`bench/bench_mumps.py`)",
        "",
        "IPOPT's own ms per solve (wall less evaluations), median of %d solves per setting, "
        "alternating in one process after one warm-up round; IPOPT iterations in brackets." % args.rounds,
        "",
        "| problem | " + " | ".join(SETTINGS) + " |",
        "|---|" + "---|" * len(SETTINGS),
    ]
    for name, K, N in PROBLEMS:
        own = {s: [] for s in SETTINGS}
        its = {}
        for r in range(args.rounds + 1):
            for label, opts in SETTINGS.items():
                _, (res, _) = fixed_once(name, K, N, opts)  # build, transform, initialise, solve
                if r:  # the first round warms up
                    own[label].append(res.timings["ipopt"] - res.timings.get("evaluations", 0.0))
                    its.setdefault(label, set()).add(res.iterations)
        cells = ["%.2f (%s)" % (1000 * statistics.median(own[s]), "/".join(map(str, sorted(its[s])))) for s in SETTINGS]
        lines.append("| %s %sx%d | %s |" % (name, K or "graded 30", N, " | ".join(cells)))
        print(lines[-1], flush=True)
    finish(lines, args.out)
    return 0


if __name__ == "__main__":
    sys.exit(main())
