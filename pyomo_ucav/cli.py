"""``pyomo-ucav``: the command line.

``pyomo-ucav plan SCENARIO.toml --out DIR`` loads the model module that the
scenario names in ``[model] module`` (a dotted module such as ``models.ucav``
or a path to a ``.py`` file, relative to the scenario or the working
directory), then runs the hp-adaptive planner and writes ``DIR/result.json``
(atomically, only for a successful solve) and the model's figures.

The engine knows nothing of the model; the module provides (the *plan
protocol*):

``load_scenario(path) -> scenario``
    parse and validate the file; raise an exception whose message names the
    file, the field and the allowed range.
``plan_spec(scenario) -> pyomo_ucav.PlanSpec``
    the builder, mesh and refinement settings.
``report(hp_result, scenario, out_dir) -> dict``
    write the figures into ``out_dir`` and return the model's part of the
    result document (trajectories with units, objective terms, re-checks).

``pyomo-ucav online ONLINE.toml --out DIR`` runs online replanning: the model
module is the one the online file names in ``[model] module``, or else the one
of the offline scenario its ``offline`` key names.  The module provides (the
*online protocol*):

``load_online(path)``
    parse and validate the online file (and the offline one it names); raise
    an exception whose message names the file, the field and the allowed range.
``run_online(path, out_dir=..., verbose=...) -> result``
    plan offline if needed, fly the rolling horizon (one progress line per
    window), write ``DIR/result.json`` and the figures; ``result.ok`` says
    whether the flown mission broke no check, ``result.failures`` what it broke.
"""

from __future__ import annotations

import argparse
import importlib
import importlib.util
import logging
import signal
import sys
import time
import tomllib
from pathlib import Path

__all__ = ["main", "load_model_module"]

logger = logging.getLogger("pyomo_ucav")


class CLIError(Exception):
    """A user error: printed as one line, exit status 2."""


PLAN_PROTOCOL = ("plan", ("load_scenario", "plan_spec", "report"))
ONLINE_PROTOCOL = ("online", ("load_online", "run_online"))


def _read(path: Path) -> dict:
    try:
        with open(path, "rb") as fh:
            return tomllib.load(fh)
    except FileNotFoundError:
        raise CLIError("%s: no such scenario file" % path) from None
    except IsADirectoryError:
        raise CLIError("%s: is a directory, not a scenario file" % path) from None
    except tomllib.TOMLDecodeError as err:
        raise CLIError("%s: not valid TOML: %s" % (path, err)) from None


def load_model_module(scenario_path: Path, protocol=PLAN_PROTOCOL, follow: str | None = None):
    """Import the module named by ``[model] module`` of a scenario file.

    ``follow``: a key of the file naming another scenario file (relative to it)
    whose ``[model] module`` is used when this one has none (an online file and
    its ``offline`` scenario). ``protocol``: (name, the functions the module must have).
    """
    doc = _read(scenario_path)
    model = doc.get("model", {})
    name = model.get("module") if isinstance(model, dict) else None
    if not name and follow and isinstance(doc.get(follow), str):
        other = scenario_path.parent / doc[follow]
        if not other.is_file():
            raise CLIError(
                "%s: %s: scenario file %r not found (looked for %s)" % (scenario_path, follow, doc[follow], other)
            )
        model = _read(other).get("model", {})
        name = model.get("module") if isinstance(model, dict) else None
        if isinstance(name, str) and name.endswith(".py"):
            name = str((other.parent / name).resolve())
    if not isinstance(name, str) or not name:
        raise CLIError(
            "%s: field 'model.module' is missing (a module such as "
            "'models.ucav' or a path to a .py file)" % scenario_path
        )
    if name.endswith(".py"):
        for base in (scenario_path.parent, Path.cwd()):
            path = (base / name).resolve()
            if path.exists():
                spec = importlib.util.spec_from_file_location(path.stem, path)
                if spec is None or spec.loader is None:
                    raise CLIError(
                        "%s: field 'model.module': cannot load %s as a Python module" % (scenario_path, path)
                    )
                module = importlib.util.module_from_spec(spec)
                spec.loader.exec_module(module)
                return module
        raise CLIError("%s: model.module file %r not found" % (scenario_path, name))
    _add_package_root(scenario_path, name.split(".")[0])
    try:
        module = importlib.import_module(name)
    except ImportError as err:
        raise CLIError("%s: cannot import model.module %r: %s" % (scenario_path, name, err)) from None
    kind, functions = protocol
    missing = [f for f in functions if not hasattr(module, f)]
    if missing:
        raise CLIError("model module %r lacks the %s protocol functions %s" % (name, kind, ", ".join(missing)))
    return module


def _add_package_root(scenario_path: Path, top: str) -> None:
    """Put on ``sys.path`` the nearest folder above the scenario file that holds package
    ``top`` (so ``models.ucav`` is found from any working directory), else the working
    directory; an installed package is found anyway."""
    for folder in [Path.cwd()] + list(Path(scenario_path).resolve().parents):
        if (folder / top / "__init__.py").exists() or (folder / (top + ".py")).exists():
            if str(folder) not in sys.path:
                sys.path.insert(0, str(folder))
            return


def cmd_plan(args) -> int:
    from .io import write_json
    from .plan import run_plan

    scenario_path = Path(args.scenario)
    module = load_model_module(scenario_path)
    try:
        scenario = module.load_scenario(scenario_path)
    except Exception as err:  # the model's validation error, shown as is
        raise CLIError(str(err)) from None
    out = Path(args.out)
    if args.architecture == "sequential":
        return _plan_sequential(module, scenario, scenario_path, out, args)
    spec = module.plan_spec(scenario)
    try:
        spec.config = spec.config.with_assignments(args.set)
    except (TypeError, ValueError) as err:
        raise CLIError("--set: %s" % err) from None
    t0 = time.perf_counter()
    hp = run_plan(spec, verbose=not args.quiet)
    if hp.result is None or not hp.result.ok:
        print(
            "pyomo-ucav: planning FAILED (%s); solver status %r: %s. No result written."
            % (hp.reason, hp.result.status if hp.result else None, hp.result.message if hp.result else ""),
            file=sys.stderr,
        )
        return 1
    if not hp.converged:
        print(
            "pyomo-ucav: warning: mesh tolerance %g not met (%s); the result (mesh iteration "
            "%s, the most accurate) says so" % (hp.tol, hp.reason, hp.selected),
            file=sys.stderr,
        )
    out.mkdir(parents=True, exist_ok=True)
    model_part = module.report(hp, scenario, out)
    doc = {
        "scenario_file": str(scenario_path),
        "scenario": scenario_path.read_text(),
        "status": hp.result.status,
        "message": hp.result.message,
        "reason": hp.reason,
        "mesh_tolerance": hp.tol,
        "hp_config": hp.config.as_dict() if hp.config is not None else None,
        "hp_config_overrides": list(args.set),
        "architecture": "joint",
        "mesh_tolerance_met": hp.converged,
        "objective": hp.result.objective,
        "wall_time_s": time.perf_counter() - t0,
        "mesh_history": hp.history,
        "selected_mesh": hp.selected,  # index into mesh_history of the mesh the result is on
        "model": model_part,
    }
    path = write_json(out / "result.json", doc)
    print("wrote %s and figures in %s" % (path, out))
    return 0


def _plan_sequential(module, scenario, scenario_path, out, args) -> int:
    from .hpconfig import HPConfig
    from .io import write_json

    runner = getattr(module, "run_sequential", None)
    if runner is None:
        raise CLIError(
            "%s: model module %s has no sequential planner (run_sequential)" % (scenario_path, module.__name__)
        )
    try:
        HPConfig().with_assignments(args.set)  # refuse a bad --set before any solve
    except (TypeError, ValueError) as err:
        raise CLIError("--set: %s" % err) from None
    t0 = time.perf_counter()
    ok, model_part, message = runner(scenario, out, settings=list(args.set), verbose=not args.quiet)
    if not ok:
        print("pyomo-ucav: planning FAILED: %s. No result written." % message, file=sys.stderr)
        return 1
    doc = {
        "scenario_file": str(scenario_path),
        "scenario": scenario_path.read_text(),
        "architecture": "sequential",
        "status": "optimal",
        "objective": model_part["objective"],
        "hp_config_overrides": list(args.set),
        "wall_time_s": time.perf_counter() - t0,
        "model": model_part,
    }
    path = write_json(out / "result.json", doc)
    print("wrote %s and figures in %s" % (path, out))
    return 0


def cmd_sweep(args) -> int:
    from . import sweep

    try:
        study = sweep.load_study(args.study)
    except sweep.StudyError as err:
        raise CLIError(str(err)) from None
    out = Path(args.out or Path("runs") / study.name)
    try:
        sweep.run_study(
            study, out, scheduler=args.scheduler, workers=args.workers, limit=args.limit, progress=not args.quiet
        )
    except sweep.StudyError as err:  # dask missing
        raise CLIError(str(err)) from None
    summary = sweep.summarise(study, out)
    c = summary["counts"]
    print(
        "study %s: %d ok, %d failed, %d error, %d timeout, %d pending; %s"
        % (study.name, c["ok"], c["failed"], c["error"], c["timeout"], c["pending"], out / "summary.md")
    )
    return 1 if (c["pending"] and not args.limit) else 0  # failed runs are results too


def cmd_online(args) -> int:
    path = Path(args.scenario)
    module = load_model_module(path, ONLINE_PROTOCOL, follow="offline")
    overrides = {"window": {"architecture": args.architecture}} if args.architecture else None
    try:
        module.load_online(path, overrides) if overrides else module.load_online(path)
    except Exception as err:  # the model's validation error, shown as is
        raise CLIError(str(err)) from None
    kwargs = {"overrides": overrides} if overrides else {}
    out = module.run_online(path, out_dir=Path(args.out), verbose=not args.quiet, **kwargs)
    if out.ok:
        return 0
    print(
        "pyomo-ucav: the flown mission breaks %d check(s): %s (written to %s)"
        % (len(out.failures), "; ".join(out.failures), Path(args.out) / "result.json"),
        file=sys.stderr,
    )
    return 1


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(
        prog="pyomo-ucav",
        description="Plan trajectories for a scenario file with the hp-adaptive LGR "
        "planner, offline (plan) or online (online).",
    )
    sub = parser.add_subparsers(dest="command", required=True)
    p = sub.add_parser("plan", help="plan trajectories for a scenario file")
    p.add_argument("scenario", help="scenario TOML file")
    p.add_argument("--out", default="runs/plan", help="output directory")
    p.add_argument("--quiet", action="store_true", help="no progress table")
    p.add_argument(
        "--architecture",
        choices=("joint", "sequential"),
        default="joint",
        help="joint: every aircraft in one NLP (default); sequential: the leader "
        "plans first, each follower against the plans before it (paper "
        "section 2; the model module's run_sequential)",
    )
    p.add_argument(
        "--set",
        action="append",
        default=[],
        metavar="NAME=VALUE",
        help="replace an hp setting of the scenario (pyomo_ucav.HPConfig: "
        "tol, degree_range, strategy, max_iterations, solver, options, ...), "
        "value in TOML: --set tol=1e-5 --set 'degree_range=[6, 12]'",
    )
    p.set_defaults(func=cmd_plan)
    w = sub.add_parser("sweep", help="a study: many runs of plan or online on Dask (pyomo_ucav.sweep)")
    w.add_argument("study", help="study TOML file")
    w.add_argument("--out", default=None, help="output directory (default runs/<study name>)")
    w.add_argument(
        "--scheduler",
        default=None,
        help="address of a running Dask scheduler (default: a LocalCluster on this machine)",
    )
    w.add_argument(
        "--workers", type=int, default=None, help="LocalCluster worker processes (default: the machine's cores)"
    )
    w.add_argument("--limit", type=int, default=None, help="run at most this many pending runs")
    w.add_argument("--quiet", action="store_true", help="no progress bar")
    w.set_defaults(func=cmd_sweep)
    o = sub.add_parser("online", help="online replanning (rolling horizon) for an online scenario file")
    o.add_argument("scenario", help="online scenario TOML file (names its offline scenario)")
    o.add_argument("--out", default="runs/online", help="output directory")
    o.add_argument("--quiet", action="store_true", help="no progress lines")
    o.add_argument(
        "--architecture",
        choices=("joint", "sequential"),
        default=None,
        help="who plans a window: joint, every aircraft in one NLP; sequential, the "
        "leader first, each follower against the window plans before it (paper "
        "section 2); default: the file's [window] architecture",
    )
    o.set_defaults(func=cmd_online)
    args = parser.parse_args(argv)
    logging.basicConfig(level=logging.WARNING, format="%(levelname)s %(name)s: %(message)s")
    previous = signal.signal(signal.SIGTERM, _terminated)
    try:
        return args.func(args)
    except CLIError as err:
        print("pyomo-ucav: %s" % err, file=sys.stderr)
        return 2
    except KeyboardInterrupt as err:
        # result files are written atomically at the very end: none is left half-written
        print("pyomo-ucav: %s; no result file written" % (str(err) or "interrupted"), file=sys.stderr)
        return 130
    finally:
        signal.signal(signal.SIGTERM, previous)


def _terminated(signum, frame):
    raise KeyboardInterrupt("terminated (SIGTERM)")


if __name__ == "__main__":
    sys.exit(main())
