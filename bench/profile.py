"""Where the time of one solve and of one hp run goes, for each way of evaluating the NLP.

Every measurement runs in a fresh process (so imports and the compiled-code cache are
its own), interleaved backend by backend (A B A B ...), ``--reps`` times; the table gives
medians. Stages:

* ``import``: ``import pyomo_ucav`` (and the problem's module);
* ``build``: the problem's Pyomo model; ``transform``: ``pyomo_ucav.lgr``; ``initialize``;
* ``nlp_setup``: the NLP (templates compiled and the TemplateNLP assembled, or the NL
  file written and read by PyNumero's ASL), with the derivative elimination;
* ``ipopt``: IPOPT's solve, of which ``evaluations`` are the NLP's function and
  derivative calls; ``post``: trajectories, costates, non-collocated values;
* for the hp run, the same summed over its meshes, plus ``templates`` (compiled
  before the first mesh), ``error`` (eqs 34-35) and ``refine``.

    python bench/profile.py [--problem goddard] [--mesh 10x6] [--reps 3] [--out FILE]

``--problem`` is a module of ``models/benchmarks`` (its ``build``, ``initialize`` and
``REFERENCE``); the hp run starts from a 4 x 4 mesh with tolerance 1e-6.
"""

from __future__ import annotations

import argparse
import functools
import json
import statistics
import subprocess
import sys
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent
BACKENDS = ("template", "asl")
SOLVE_STAGES = ("import", "build", "transform", "initialize", "nlp_setup", "ipopt", "evaluations", "post")
HP_STAGES = (
    "templates",
    "build",
    "transform",
    "initialize",
    "nlp_setup",
    "ipopt",
    "evaluations",
    "post",
    "error",
    "refine",
)


def child(problem, mesh, backend):
    """One fixed-mesh solve and one hp run in this (fresh) process; JSON on stdout."""
    t0 = time.perf_counter()
    sys.path.insert(0, str(ROOT))
    import importlib

    import pyomo.environ as pe

    import pyomo_ucav as pu

    mod = importlib.import_module("models.benchmarks." + problem)
    out = {"import": time.perf_counter() - t0}
    K, N = mesh
    t = time.perf_counter()
    m = mod.build()
    out["build"] = time.perf_counter() - t
    t = time.perf_counter()
    pe.TransformationFactory("pyomo_ucav.lgr").apply_to(m, wrt=m.t, mesh=pu.Mesh.uniform(K, N))
    out["transform"] = time.perf_counter() - t
    t = time.perf_counter()
    mod.initialize(m, derivatives=False)  # the solve eliminates the derivative variables
    out["initialize"] = time.perf_counter() - t
    res = pu.solve(m, options={"tol": 1e-8}, backend=backend)
    for k in ("nlp_setup", "ipopt", "evaluations", "post"):
        out[k] = res.timings.get(k, 0.0)
    solve = {
        "stages": out,
        "status": res.status,
        "iterations": res.iterations,
        "objective": res.objective,
        "nlp": [res.n_variables, res.n_constraints],
    }

    def build():
        return mod.build()

    t = time.perf_counter()
    hp = pu.solve_hp(
        build,
        mesh={"t": pu.Mesh.uniform(4, 4)},
        tol=1e-6,
        options={"tol": 1e-8},
        initialize=functools.partial(mod.initialize, derivatives=False),
        verbose=False,
        nlp=backend,
    )
    wall = time.perf_counter() - t
    stages = {k: sum(h.timings.get(k, 0.0) for h in hp.history) for k in HP_STAGES}
    hp_out = {
        "stages": stages,
        "wall": wall,
        "reason": hp.reason,
        "meshes": len(hp.history),
        "objective": hp.objective,
        "iterations": sum(h.ipopt_iterations or 0 for h in hp.history),
    }
    print(json.dumps({"solve": solve, "hp": hp_out, "reference": mod.REFERENCE["objective"]}))


def spawn(problem, mesh, backend):
    cmd = [sys.executable, str(Path(__file__).resolve()), "--worker", problem, "%dx%d" % mesh, backend]
    proc = subprocess.run(cmd, capture_output=True, text=True, timeout=900, cwd=str(ROOT))
    if proc.returncode != 0:
        return {"error": proc.stderr.strip().splitlines()[-1] if proc.stderr.strip() else "failed"}
    return json.loads(proc.stdout.strip().splitlines()[-1])


def _median(rows, *path):
    vals = []
    for r in rows:
        v = r
        for p in path:
            v = v[p]
        vals.append(v)
    return statistics.median(vals)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--problem", default="goddard")
    ap.add_argument("--mesh", default="10x6", help="K x N of the fixed-mesh solve")
    ap.add_argument("--reps", type=int, default=3)
    ap.add_argument("--out", default=str(HERE / "results_profile.md"))
    ap.add_argument("--worker", nargs=3, metavar=("PROBLEM", "MESH", "BACKEND"))
    args = ap.parse_args(argv)
    if args.worker:
        problem, mesh, backend = args.worker
        child(problem, tuple(int(v) for v in mesh.split("x")), backend)
        return 0
    mesh = tuple(int(v) for v in args.mesh.split("x"))
    runs = {b: [] for b in BACKENDS}
    for rep in range(args.reps):
        for b in BACKENDS:
            r = spawn(args.problem, mesh, b)
            if "error" in r:
                print("[%d/%d] %s: %s" % (rep + 1, args.reps, b, r["error"]), flush=True)
                continue
            runs[b].append(r)
            print(
                "[%d/%d] %-8s solve %.3f s (%s), hp %.3f s (%d meshes, %s)"
                % (
                    rep + 1,
                    args.reps,
                    b,
                    sum(r["solve"]["stages"].values()),
                    r["solve"]["status"],
                    r["hp"]["wall"],
                    r["hp"]["meshes"],
                    r["hp"]["reason"],
                ),
                flush=True,
            )
    lines = [
        "# Where the time goes (`bench/profile.py`)",
        "",
        "Problem `%s`: one solve on a uniform %d x %d mesh, and one hp run from 4 x 4 to "
        "1e-6; each in a fresh process, %d runs per backend, interleaved; medians (s). "
        "`template`: the NLP from compiled templates; `asl`: an NL file through ASL."
        % (args.problem, mesh[0], mesh[1], args.reps),
        "",
        "## One solve",
        "",
        "| backend | runs | IPOPT it | objective | total | " + " | ".join(SOLVE_STAGES) + " |",
        "|---|---|---|---|---|" + "---|" * len(SOLVE_STAGES),
    ]
    for b, rows in runs.items():
        if not rows:
            continue
        total = statistics.median(sum(r["solve"]["stages"].values()) for r in rows)
        lines.append(
            "| %s | %d | %d | %.9g | %.3f | %s |"
            % (
                b,
                len(rows),
                rows[0]["solve"]["iterations"],
                rows[0]["solve"]["objective"],
                total,
                " | ".join("%.3f" % _median(rows, "solve", "stages", k) for k in SOLVE_STAGES),
            )
        )
    lines += [
        "",
        "## One hp run (stages summed over its meshes)",
        "",
        "| backend | runs | meshes | IPOPT it | objective | rel. error | wall | " + " | ".join(HP_STAGES) + " |",
        "|---|---|---|---|---|---|---|" + "---|" * len(HP_STAGES),
    ]
    for b, rows in runs.items():
        if not rows:
            continue
        obj, ref = rows[0]["hp"]["objective"], rows[0]["reference"]
        lines.append(
            "| %s | %d | %d | %d | %.9g | %.2e | %.3f | %s |"
            % (
                b,
                len(rows),
                rows[0]["hp"]["meshes"],
                rows[0]["hp"]["iterations"],
                obj,
                abs(obj - ref) / abs(ref),
                _median(rows, "hp", "wall"),
                " | ".join("%.3f" % _median(rows, "hp", "stages", k) for k in HP_STAGES),
            )
        )
    sys.path.insert(0, str(HERE))
    from report import finish

    finish(lines, args.out)
    return 0


if __name__ == "__main__":
    sys.exit(main())
