"""The engine's IPOPT defaults against IPOPT's own, on the benchmark problems.

`pyomo_ucav.solver.IPOPT_DEFAULTS` (the adaptive barrier update with Mehrotra's probing)
against IPOPT's own barrier update (``mu_strategy='monotone'``, what the engine passed
before), interleaved (A B A B ...) in one process per setting pair:

* **fixed**: the race's fixed meshes (brachistochrone 4x8, Bryson-Denham 10x6, Goddard
  10x6, the hyper-sensitive problem on its graded 30x8 mesh), tol 1e-8, a warm build +
  solve timed ``--repeat`` times after one untimed (what the race calls *warm*);
* **hp**: :func:`pyomo_ucav.solve_hp` from ``Mesh.uniform(4, 4)`` to 1e-6 with the ph
  and curvature rules, every benchmark problem and, where it has one, its Mayer form.

Prints and writes (``--out``, default ``bench/results_ipopt_defaults.md``) IPOPT
iterations, outcome, the objective's error against the module's ``REFERENCE`` and the
median seconds of each setting.

    python bench/bench_ipopt_defaults.py [--repeat 5] [--only goddard ...]
"""

from __future__ import annotations

import argparse
import importlib
import inspect
import logging
import statistics
import sys
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parent))
sys.path.insert(0, str(HERE))

import pyomo.environ as pe  # noqa: E402

import pyomo_ucav as pu  # noqa: E402
from pyomo_ucav.solver import IPOPT_DEFAULTS  # noqa: E402
from report import finish  # noqa: E402

#: what the engine's defaults (no options) are compared with (``--versus``): IPOPT's own barrier
#: update, or options over the defaults
CANDIDATES = {
    "ipopt-own": {"mu_strategy": "monotone"},
    # the engine's defaults of stops 24-28: IPOPT's own bound push
    "stop24": {"bound_push": 1e-2, "bound_frac": 1e-2},
    # the affine-scaling corrector step (measured at stop 29, not adopted)
    "affine-corrector": {"corrector_type": "affine"},
}
#: the race's fixed meshes (problem, K, N); K None: the graded hyper-sensitive mesh
FIXED = [("brachistochrone", 4, 8), ("bryson_denham", 10, 6), ("goddard", 10, 6), ("hypersensitive", None, 8)]
HP = ["brachistochrone", "bryson_denham", "goddard", "hypersensitive", "linear_quadratic", "min_time_climb"]


def _error(mod, objective):
    ref = mod.REFERENCE["objective"]
    return abs(objective - ref) / abs(ref)


def fixed_once(problem, K, N, options):
    from bench_peers import _mesh_args

    mod = importlib.import_module("models.benchmarks." + problem)
    K, N, fr = _mesh_args(problem, K, N)
    t0 = time.perf_counter()
    m = mod.build()
    mesh = pu.Mesh(fr, N) if fr is not None else pu.Mesh.uniform(K, N)
    pe.TransformationFactory("pyomo_ucav.lgr").apply_to(m, wrt=m.t, mesh=mesh)
    mod.initialize(m)
    res = pu.solve(m, options={"tol": 1e-8, **options})
    return time.perf_counter() - t0, (res, _error(mod, res.objective))


def hp_once(problem, form, strategy, options):
    mod = importlib.import_module("models.benchmarks." + problem)
    build = (lambda: mod.build(cost="mayer")) if form == "mayer" else mod.build
    t0 = time.perf_counter()
    hp = pu.solve_hp(
        build,
        mesh=pu.Mesh.uniform(4, 4),
        tol=1e-6,
        strategy=strategy,
        initialize=mod.initialize,
        verbose=False,
        options=options,
    )
    its = sum(h.ipopt_iterations or 0 for h in hp.history)
    return time.perf_counter() - t0, (hp, its, _error(mod, hp.objective))


def interleaved(reps, once, settings):
    """``{setting: (median seconds, last outcome)}``: ``once(options) -> (seconds, outcome)``
    run ``reps`` times per setting of ``settings`` (name -> options), A B A B ..."""
    times = {name: [] for name in settings}
    last = {}
    for _ in range(reps):
        for name, opts in settings.items():
            wall, last[name] = once(opts)
            times[name].append(wall)
    return {name: (statistics.median(times[name]), last[name]) for name in settings}


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=5)
    ap.add_argument("--only", nargs="*", default=None)
    ap.add_argument("--out", default=str(HERE / "results_ipopt_defaults.md"))
    ap.add_argument("--versus", default="ipopt-own", choices=list(CANDIDATES))
    args = ap.parse_args(argv)
    settings = {"engine": {}, args.versus: CANDIDATES[args.versus]}
    logging.getLogger("pyomo").setLevel(logging.ERROR)
    keep = lambda p: args.only is None or p in args.only
    lines = [
        "# The engine's IPOPT defaults (`bench/bench_ipopt_defaults.py`)",
        "",
        "`engine`: `pyomo_ucav.solver.IPOPT_DEFAULTS` = %r; `%s`: %r over them (`ipopt-own`: "
        "IPOPT's default barrier update, the engine's before). Interleaved in one process; medians of %d runs."
        % (IPOPT_DEFAULTS, args.versus, CANDIDATES[args.versus], args.repeat),
        "",
        "## Fixed meshes (the race's), tol 1e-8, warm build + solve",
        "",
        "| problem | setting | status | IPOPT it | error | s (median) |",
        "|---|---|---|---|---|---|",
    ]
    for problem, K, N in FIXED:
        if not keep(problem):
            continue
        for opts in settings.values():
            fixed_once(problem, K, N, opts)  # warm-up: imports, compiled code
        runs = interleaved(args.repeat, lambda o: fixed_once(problem, K, N, o), settings)
        for name, (wall, (res, err)) in runs.items():
            row = "| %s %sx%d | %s | %s | %s | %.1e | %.4f |" % (
                problem,
                K or "graded 30",
                N,
                name,
                res.status,
                res.iterations,
                err,
                wall,
            )
            lines.append(row)
            print(row, flush=True)
    lines += [
        "",
        "## hp runs from 4 x 4 to 1e-6 (IPOPT iterations summed over the meshes)",
        "",
        "| problem | cost | rule | setting | outcome | meshes | IPOPT it | error | s (median) |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    reps = max(1, args.repeat // 2)
    for problem in HP:
        if not keep(problem):
            continue
        mod = importlib.import_module("models.benchmarks." + problem)
        forms = ["lagrange"] + (["mayer"] if "cost" in inspect.signature(mod.build).parameters else [])
        for form in forms:
            for strategy in ("ph", "curvature"):
                runs = interleaved(reps, lambda o: hp_once(problem, form, strategy, o), settings)
                for name, (wall, (hp, its, err)) in runs.items():
                    row = "| %s | %s | %s | %s | %s | %d | %d | %.1e | %.3f |" % (
                        problem,
                        form,
                        strategy,
                        name,
                        hp.reason,
                        len(hp.history),
                        its,
                        err,
                        wall,
                    )
                    lines.append(row)
                    print(row, flush=True)
    finish(lines, args.out)


if __name__ == "__main__":
    main()
