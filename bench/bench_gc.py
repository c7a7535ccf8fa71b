"""Garbage collection during a solve: the engine's `PauseGC` against none, paired in one process.

`pyomo_ucav.solve` and the ``pyomo_ucav.lgr`` transformation run with Python's cyclic
garbage collector paused (Pyomo's ``PauseGC``, as its own writers do): every object
they make lives as long as the model, and a collection only walks them. This
measures what that buys on the race's four fixed-mesh problems (`bench_peers.run_ours`:
the user's build, the transformation, the solve), in one process, alternating the
pause and no pause solve by solve (the pause replaced by a null context), so both
see the same machine state: medians of each and of the paired differences.
Fresh processes on this shared machine fall into fast and slow modes 40 % apart,
which swamps a few milliseconds; pairs within a process do not.

    python bench/bench_gc.py [--rounds 16] [--out bench/results_gc.md]
"""

from __future__ import annotations

import argparse
import contextlib
import gc
import logging
import statistics
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "bench"))

from report import finish  # noqa: E402

from race import PROBLEMS  # noqa: E402  (the race's fixed meshes; K None: the graded hyper-sensitive one)


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--rounds", type=int, default=16)
    p.add_argument("--out", default=str(ROOT / "bench" / "results_gc.md"))
    args = p.parse_args(argv)
    logging.getLogger("pyomo").setLevel(logging.ERROR)
    from pyomo.common.gc_manager import PauseGC

    import pyomo_ucav.solver as solver
    import pyomo_ucav.transformation as transformation
    from bench_peers import run_ours

    collections = {"n": 0}
    gc.callbacks.append(lambda phase, info: collections.__setitem__("n", collections["n"] + (phase == "start")))
    lines = [
        "# Garbage collection during a solve (`bench/bench_gc.py`)",
        "",
        "Build + transformation + solve of each problem (`bench_peers.run_ours`), in one process, "
        "the engine's `PauseGC` and none alternating solve by solve, %d pairs after two warm-up "
        "solves; medians, ms; collections per solve (any generation)." % args.rounds,
        "",
        "| problem | PauseGC ms | no pause ms | paired difference ms | collections per solve: paused / not |",
        "|---|---|---|---|---|",
    ]
    for name, K, N in PROBLEMS:
        run_ours(name, K, N)
        run_ours(name, K, N)
        times = {"pause": [], "none": []}
        counts = {"pause": 0, "none": 0}
        for _ in range(args.rounds):
            for mode in ("pause", "none"):
                solver.PauseGC = transformation.PauseGC = PauseGC if mode == "pause" else contextlib.nullcontext
                n0 = collections["n"]
                t0 = time.perf_counter()
                run_ours(name, K, N)
                times[mode].append(time.perf_counter() - t0)
                counts[mode] += collections["n"] - n0
        solver.PauseGC = transformation.PauseGC = PauseGC
        diff = [a - b for a, b in zip(times["pause"], times["none"])]
        lines.append(
            "| %s %sx%d | %.1f | %.1f | %+.1f | %.1f / %.1f |"
            % (
                name,
                K or "graded 30",
                N,
                1000 * statistics.median(times["pause"]),
                1000 * statistics.median(times["none"]),
                1000 * statistics.median(diff),
                counts["pause"] / args.rounds,
                counts["none"] / args.rounds,
            )
        )
        print(lines[-1], flush=True)
    finish(lines, args.out)
    return 0


if __name__ == "__main__":
    sys.exit(main())
