"""Studies on Dask: ``pyomo-ucav sweep STUDY.toml --out DIR``.

A study file names a base scenario (for ``pyomo-ucav plan`` or ``online``) and
what to vary; :func:`expand` turns it into independent runs, :func:`run_study`
executes them with ``dask.distributed`` -- a ``LocalCluster`` sized to this
machine by default, or an existing scheduler -- and :func:`summarise` writes the
study's table and plots. ::

    [study]
    name = "popup-threats"
    base = "../models/scenarios/online_case1.toml"   # relative to the study file
    command = "online"          # "plan" (default) or "online"
    seed = 7                    # random draws are reproducible from it
    draws = 200                 # random draws (per grid point when both are given: the same ones)
    time_limit_s = 900          # per run; a run past it is recorded as 'timeout'
    [[vary]]                    # a grid: every value
    field = "mesh.node_range"   # a dotted path into the scenario; [i] indexes a list
    values = [[3, 5], [6, 12]]
    [[vary]]                    # several fields set together (one grid axis)
    fields = ["mesh.intervals", "mesh.degree"]
    values = [[[8], 6], [[16], 3]]
    [[vary]]                    # a random draw: uniform [low, high] or a choice
    field = "events[0].threats[0].position_km"
    uniform = [[5.0, 2.0], [15.0, 12.0]]

Each run lives in ``DIR/<run id>/``: its scenario file (the base with the
run's values written in), the command's own ``result.json``, and
``status.json`` (status ``ok``, ``failed`` with the command's message,
``error`` when it raised or crashed, or ``timeout``; wall time; the values),
written last and atomically. A study run again skips the runs that have a
``status.json``: an interrupted study resumes, no run is done twice or lost.
Each run is a fresh process (``python -m pyomo_ucav.cli``), so a crash or a
time limit never takes a worker down. ``dask[distributed]`` is the optional
extra ``studies`` (``pip install -e .[studies]``).
"""

from __future__ import annotations

import itertools
import json
import math
import os
import subprocess
import sys
import time
import tomllib
from dataclasses import dataclass, field
from pathlib import Path
from typing import NoReturn

import numpy as np

from .io import to_jsonable

__all__ = ["Study", "Run", "load_study", "expand", "run_study", "summarise", "StudyError", "INSTALL_HINT"]

INSTALL_HINT = (
    "the study runner needs the optional extra 'studies' "
    "(dask[distributed], tomli-w, tqdm): run `.venv/bin/pip install -e .[studies]` "
    "(bash scripts/setup.sh installs it)"
)
COMMANDS = ("plan", "online")
STATUS_FILE = "status.json"


class StudyError(ValueError):
    """A study file that cannot be run; the message names the file and field."""


@dataclass(frozen=True)
class Run:
    """One run: its id and the values it sets (``{dotted field: value}``)."""

    id: str
    values: dict


@dataclass
class Study:
    path: Path
    name: str
    base: Path
    command: str = "plan"
    seed: int = 0
    draws: int = 0
    time_limit_s: float = 3600.0
    vary: list = field(default_factory=list)


def _fail(path, fld, message) -> NoReturn:
    raise StudyError(f"{path}: field '{fld}': {message}")


def load_study(path) -> Study:
    """Read and check a study file (module doc); :class:`StudyError` names the field."""
    path = Path(path)
    try:
        doc = tomllib.loads(path.read_text())
    except OSError as err:
        raise StudyError(f"{path}: cannot read ({err.strerror})") from None
    except tomllib.TOMLDecodeError as err:
        raise StudyError(f"{path}: not valid TOML ({err})") from None
    st = doc.get("study")
    if not isinstance(st, dict):
        _fail(path, "study", "missing table [study]")
    unknown = sorted(set(st) - {"name", "base", "command", "seed", "draws", "time_limit_s"})
    if unknown:
        _fail(path, "study." + unknown[0], "unknown key")
    base = st.get("base")
    if not isinstance(base, str):
        _fail(path, "study.base", "the base scenario file (a path relative to the study file)")
    base_path = (path.parent / base).resolve()
    if not base_path.is_file():
        _fail(path, "study.base", f"scenario file {base!r} not found")
    command = st.get("command", "plan")
    if command not in COMMANDS:
        _fail(path, "study.command", f"must be one of {', '.join(COMMANDS)}, got {command!r}")
    for key, lo in (("seed", 0), ("draws", 0)):
        v = st.get(key, 0)
        if isinstance(v, bool) or not isinstance(v, int) or v < lo:
            _fail(path, f"study.{key}", f"an integer >= {lo}, got {v!r}")
    limit = st.get("time_limit_s", 3600.0)
    if isinstance(limit, bool) or not isinstance(limit, (int, float)) or not 0 < limit <= 86400:
        _fail(path, "study.time_limit_s", f"seconds in (0, 86400], got {limit!r}")
    vary = doc.get("vary", [])
    if not isinstance(vary, list):
        _fail(path, "vary", "an array of tables [[vary]]")
    base_doc = tomllib.loads(base_path.read_text())
    for i, v in enumerate(vary):
        where = f"vary[{i}]"
        if isinstance(v, dict) and isinstance(v.get("fields"), list) and "values" in v:
            # several fields set together: values are [value of field 1, value of field 2, ...]
            for j, f in enumerate(v["fields"]):
                try:
                    _get(base_doc, f)
                except (KeyError, IndexError, TypeError):
                    _fail(path, f"{where}.fields[{j}]", f"{f!r} is not a field of {base_path.name}")
            if not all(isinstance(x, list) and len(x) == len(v["fields"]) for x in v["values"]):
                _fail(path, where + ".values", f"an array of [{', '.join(v['fields'])}] values")
            v["field"] = "+".join(v["fields"])
            continue
        if not isinstance(v, dict) or not isinstance(v.get("field"), str):
            _fail(path, where + ".field", "a dotted path into the scenario")
        kinds = [k for k in ("values", "uniform", "choice") if k in v]
        if len(kinds) != 1:
            _fail(path, where, "exactly one of values (a grid), uniform [low, high] or choice [...]")
        try:
            _get(base_doc, v["field"])
        except (KeyError, IndexError, TypeError):
            _fail(path, where + ".field", f"{v['field']!r} is not a field of {base_path.name}")
        if kinds[0] == "uniform" and not (isinstance(v["uniform"], list) and len(v["uniform"]) == 2):
            _fail(path, where + ".uniform", "[low, high]")
        if kinds[0] in ("values", "choice") and not (isinstance(v[kinds[0]], list) and v[kinds[0]]):
            _fail(path, where + "." + kinds[0], "a non-empty array")
    if any("values" not in v for v in vary) and st.get("draws", 0) < 1:
        _fail(path, "study.draws", "random [[vary]] fields need draws >= 1")
    return Study(
        path,
        str(st.get("name", path.stem)),
        base_path,
        command,
        int(st.get("seed", 0)),
        int(st.get("draws", 0)),
        float(limit),
        vary,
    )


# -- dotted paths --------------------------------------------------------------------------
def _parts(dotted):
    out = []
    for piece in dotted.split("."):
        name, _, rest = piece.partition("[")
        if name:
            out.append(name)
        while rest:
            idx, _, rest = rest.partition("]")
            out.append(int(idx))
            rest = rest[1:] if rest.startswith("[") else rest
    return out


def _get(doc, dotted):
    for p in _parts(dotted):
        doc = doc[p]
    return doc


def _set(doc, dotted, value):
    parts = _parts(dotted)
    for p in parts[:-1]:
        doc = doc[p]
    doc[parts[-1]] = value


# -- expansion -----------------------------------------------------------------------------
def expand(study: Study) -> list:
    """The runs of ``study``: the grid's product, times ``draws`` random draws of the random
    fields (the same draws for the same seed). Every grid point gets the same draws (common
    random numbers: a grid value is compared with another on the same random cases, and a
    study of one grid value draws what the study without it draws)."""
    grid = [v for v in study.vary if "values" in v]
    rand = [v for v in study.vary if "values" not in v]

    def settings(v, x):  # one grid value as (field, value) pairs
        return tuple(zip(v["fields"], x)) if "fields" in v else ((v["field"], x),)

    points = [sum(p, ()) for p in itertools.product(*[[settings(v, x) for x in v["values"]] for v in grid])] or [()]
    runs: list = []
    for point in points:
        rng = np.random.default_rng(study.seed)
        for _ in range(study.draws if rand else 1):
            values = dict(point)
            for v in rand:
                if "uniform" in v:
                    lo, hi = (np.asarray(b, dtype=float) for b in v["uniform"])
                    x = lo + (hi - lo) * rng.random(lo.shape)
                    values[v["field"]] = x.tolist() if x.ndim else float(x)
                else:
                    values[v["field"]] = v["choice"][int(rng.integers(len(v["choice"])))]
            runs.append(Run("r%04d" % (len(runs) + 1), values))
    return runs


# -- one run (on a worker) ------------------------------------------------------------------
def _dumps(doc) -> str:
    """A study's table as JSON: a failed run has no number there, written as null (the
    NaN token is not JSON); objects JSON has no type for as their text."""
    return json.dumps(to_jsonable(doc, nonfinite="null"), indent=1, default=str, allow_nan=False)


def _write_atomic(path: Path, text: str):
    tmp = path.with_name("." + path.name + ".tmp")
    tmp.write_text(text)
    os.replace(tmp, path)


def run_one(run_dir, scenario_text, command, time_limit_s, values, pythonpath=None):
    """Execute one run in a fresh process; writes ``status.json`` last. Returns the status."""
    run_dir = Path(run_dir)
    run_dir.mkdir(parents=True, exist_ok=True)
    scenario = run_dir / "scenario.toml"
    scenario.write_text(scenario_text)
    env = dict(os.environ)
    if pythonpath:
        env["PYTHONPATH"] = os.pathsep.join([pythonpath] + [p for p in [env.get("PYTHONPATH")] if p])
    t0 = time.perf_counter()
    cmd = [sys.executable, "-m", "pyomo_ucav.cli", command, str(scenario), "--out", str(run_dir / "out"), "--quiet"]
    try:
        proc = subprocess.run(
            cmd, capture_output=True, text=True, timeout=time_limit_s, env=env, cwd=pythonpath or None
        )
        rc = proc.returncode
        tail = (proc.stderr.strip().splitlines() or [""])[-1]
        status = {0: "ok", 1: "failed", 2: "failed"}.get(rc, "error")
        message = "" if rc == 0 else tail
    except subprocess.TimeoutExpired:
        rc, status, message = None, "timeout", "passed its time limit of %g s" % time_limit_s
    result = run_dir / "out" / "result.json"
    doc = {
        "status": status,
        "returncode": rc,
        "message": message,
        "values": values,
        "wall_time_s": time.perf_counter() - t0,
        "result": str(result) if result.exists() else None,
    }
    if result.exists():
        try:
            res = json.loads(result.read_text())
            doc["objective"] = res.get("objective")
            summary = res.get("summary", {})
            if summary:
                doc["summary"] = summary
            doc.update(_worst_margins(res))
            replans = res.get("replans")  # an online run: every window's wall time and budget
            if isinstance(replans, list):
                doc["replan_wall_s"] = [r.get("wall_time_s") for r in replans]
                doc["replan_budget_s"] = [r.get("budget_s") for r in replans]
        except ValueError:
            pass
    _write_atomic(run_dir / STATUS_FILE, _dumps(doc))
    return doc


def _absolute_paths(node, folder):
    """Every string that names an existing file or folder relative to ``folder``, made
    absolute (a run's scenario file lives in its run folder, not beside the base)."""
    if isinstance(node, dict):
        return {k: _absolute_paths(v, folder) for k, v in node.items()}
    if isinstance(node, list):
        return [_absolute_paths(v, folder) for v in node]
    if isinstance(node, str) and node and not os.path.isabs(node) and "\n" not in node:
        try:
            candidate = folder / node
            if candidate.exists():
                return str(candidate.resolve())
        except (OSError, ValueError):
            pass
    return node


def _worst_margins(res):
    """Worst threat-zone clearance and separation [km] a result file reports: the
    re-check of a plan (``model.recheck.worst``), the checks of a flown online mission
    (``checks``); {} when it reports neither."""
    out = {}
    worst = (res.get("model") or {}).get("recheck", {}).get("worst", {}) if isinstance(res.get("model"), dict) else {}
    if "min_zone_clearance_km" in worst:
        out["min_zone_clearance_km"] = worst["min_zone_clearance_km"]
    if "min_separation_km" in worst:
        out["min_separation_km"] = worst["min_separation_km"]
    checks = res.get("checks")
    if isinstance(checks, dict):
        zones = checks.get("zone_clearance_km") or {}
        if zones:
            out["min_zone_clearance_km"] = min(zones.values())
        if "min_separation_km" in checks:
            out["min_separation_km"] = checks["min_separation_km"]
    return out


def _scenario_text(study, values):
    """The base scenario with ``values`` written in, as TOML."""
    import tomli_w

    doc = _absolute_paths(tomllib.loads(study.base.read_text()), study.base.parent)
    for k, v in values.items():
        _set(doc, k, v)
    return tomli_w.dumps(doc)


# -- the study -------------------------------------------------------------------------------
def run_study(study: Study, out_dir, scheduler=None, workers=None, limit=None, progress=True):
    """Run every run of ``study`` not already done in ``out_dir`` (module doc).

    ``scheduler``: address of an existing Dask scheduler; default a LocalCluster of
    ``workers`` processes (default: the machine's cores). ``limit``: submit at most that
    many pending runs (the rest stay pending: what an interrupted study leaves).
    Returns ``{run id: status document}`` of every run that has one.
    """
    try:
        from dask.distributed import Client, LocalCluster, as_completed
    except ImportError:
        raise StudyError(INSTALL_HINT) from None
    out = Path(out_dir).resolve()
    out.mkdir(parents=True, exist_ok=True)
    runs = expand(study)
    (out / "runs.json").write_text(json.dumps([{"id": r.id, "values": r.values} for r in runs], indent=1))
    todo = [r for r in runs if not (out / r.id / STATUS_FILE).exists()]
    pending = todo if limit is None else todo[:limit]
    root = str(Path(__file__).resolve().parents[1])
    cluster = None
    if scheduler is None:
        cluster = LocalCluster(
            n_workers=workers or os.cpu_count() or 1, threads_per_worker=1, processes=True, dashboard_address=":0"
        )
        client = Client(cluster)
    else:
        client = Client(scheduler)
    try:
        if progress:
            print(
                "study %s: %d runs, %d done before (skipped), %d to run; Dask dashboard %s"
                % (study.name, len(runs), len(runs) - len(todo), len(pending), client.dashboard_link),
                flush=True,
            )
        # the base scenario's folder on the path of a run: relative paths in it (offline plans)
        futures = {
            client.submit(
                run_one,
                str(out / r.id),
                _scenario_text(study, r.values),
                study.command,
                study.time_limit_s,
                r.values,
                root,
                key="run-%s-%s" % (study.name, r.id),
                pure=False,
            ): r
            for r in pending
        }
        bar = None
        if progress:
            from tqdm import tqdm

            bar = tqdm(total=len(futures), unit="run", desc=study.name)
        failed = 0
        t0 = time.perf_counter()
        for fut in as_completed(futures):
            r = futures[fut]
            try:
                doc = fut.result()
            except Exception as err:  # the worker itself failed: recorded, not lost
                doc = {"status": "error", "message": "%s: %s" % (type(err).__name__, err), "values": r.values}
                (out / r.id).mkdir(parents=True, exist_ok=True)
                _write_atomic(out / r.id / STATUS_FILE, _dumps(doc))
            failed += doc["status"] != "ok"
            if bar is not None:
                bar.set_postfix(failed=failed, elapsed="%.0fs" % (time.perf_counter() - t0))
                bar.update(1)
        if bar is not None:
            bar.close()
    finally:
        client.close()
        if cluster is not None:
            cluster.close()
    return collect(out)


def collect(out_dir) -> dict:
    """``{run id: status document}`` of every finished run in ``out_dir``."""
    out = Path(out_dir)
    docs = {}
    for status in sorted(out.glob("r*/" + STATUS_FILE)):
        doc = json.loads(status.read_text())
        result = doc.get("result")
        if result and "min_separation_km" not in doc and Path(result).exists():
            try:  # a status written before the margins were recorded: read them now
                doc.update(_worst_margins(json.loads(Path(result).read_text())))
            except ValueError:
                pass
        docs[status.parent.name] = doc
    return docs


def summarise(study: Study, out_dir) -> dict:
    """``summary.md``, ``summary.json``, ``summary.png`` and ``summary_parameters.png`` of the
    finished runs: counts by status, objective and wall time, replanning times, and per varied
    parameter (grid value, choice, or quantile bin of a random draw) the success rate,
    objective, run time and worst margins, as tables and one figure panel each."""
    out = Path(out_dir)
    docs = collect(out)
    runs = expand(study)
    counts = {s: sum(1 for d in docs.values() if d["status"] == s) for s in ("ok", "failed", "error", "timeout")}
    counts["pending"] = len(runs) - len(docs)
    ok = [d for d in docs.values() if d["status"] == "ok"]
    obj = np.array([d["objective"] for d in ok if isinstance(d.get("objective"), (int, float))])
    wall = np.array([d["wall_time_s"] for d in docs.values() if "wall_time_s" in d])
    lines = [
        f"# Study {study.name} (`pyomo-ucav sweep {study.path.name}`)",
        "",
        f"base {study.base.name}, command {study.command}, seed {study.seed}; {len(runs)} runs",
        "",
        "| ok | failed | error | timeout | pending |",
        "|---|---|---|---|---|",
        "| " + " | ".join(str(counts[k]) for k in ("ok", "failed", "error", "timeout", "pending")) + " |",
        "",
    ]
    if obj.size:
        lines.append(
            "objective: median %.7g, min %.7g, max %.7g (%d runs)" % (np.median(obj), obj.min(), obj.max(), obj.size)
        )
    if wall.size:
        lines.append(
            "wall time per run: median %.1f s, 90th percentile %.1f s, max %.1f s"
            % (np.median(wall), np.percentile(wall, 90), wall.max())
        )
    replan = np.array(
        [w for d in docs.values() for w in d.get("replan_wall_s", []) or [] if isinstance(w, (int, float))]
    )
    budget = np.zeros(0)
    if replan.size:
        budget = np.array(
            [b for d in docs.values() for b in d.get("replan_budget_s", []) or [] if isinstance(b, (int, float))]
        )
        lines.append(
            "replanning windows: %d; wall time per window: median %.2f s, 90th %.2f s, "
            "99th %.2f s, max %.2f s%s"
            % (
                replan.size,
                np.median(replan),
                np.percentile(replan, 90),
                np.percentile(replan, 99),
                replan.max(),
                "; within the window's budget: %.1f %%" % (100 * np.mean(replan <= budget))
                if budget.size == replan.size
                else "",
            )
        )
    per_value = {}
    fmt = lambda x, f: "-" if x is None else format(x, f)  # noqa: E731
    for label, groups in _parameter_groups(study, docs):
        rows = [{"value": value, **_group_row(sel)} for value, sel in groups]
        per_value[label] = rows
        lines += [
            "",
            f"| {label} | runs | ok | success rate | objective (median) | wall s "
            "(median) | worst zone clearance km | worst separation km |",
            "|---|---|---|---|---|---|---|---|",
        ]
        lines += [
            f"| {r['value']} | {r['runs']} | {r['ok']} | "
            f"{(r['ok'] / r['runs'] if r['runs'] else float('nan')):.0%} | "
            f"{fmt(r['objective_median'], '.7f')} | {fmt(r['wall_median_s'], '.1f')} | "
            f"{fmt(r['min_zone_clearance_km'], '.3f')} | {fmt(r['min_separation_km'], '.3f')} |"
            for r in rows
        ]
    clear = [
        d["min_zone_clearance_km"] for d in docs.values() if isinstance(d.get("min_zone_clearance_km"), (int, float))
    ]
    sep = [d["min_separation_km"] for d in docs.values() if isinstance(d.get("min_separation_km"), (int, float))]
    if clear or sep:
        lines.append("")
        lines.append(
            "worst over the runs: zone clearance %s km, separation %s km"
            % ("%.3f" % min(clear) if clear else "-", "%.3f" % min(sep) if sep else "-")
        )
    failures = [(k, d["status"], d.get("message", "")) for k, d in docs.items() if d["status"] != "ok"]
    if failures:
        lines += ["", "| run | status | message |", "|---|---|---|"]
        lines += [f"| {k} | {s} | {m[:120]} |" for k, s, m in failures]
    (out / "summary.md").write_text("\n".join(lines) + "\n")
    summary = {
        "counts": counts,
        "per_value": per_value,
        "objective": obj.tolist(),
        "wall_time_s": wall.tolist(),
        "replan_wall_s": replan.tolist(),
    }
    (out / "summary.json").write_text(_dumps(summary))
    if wall.size:
        from matplotlib.figure import Figure

        fig = Figure(figsize=(10, 4))
        ax1, ax2 = fig.subplots(1, 2)
        ax1.hist(wall, bins=min(30, max(5, wall.size // 3)))
        ax1.set(xlabel="wall time per run [s]", ylabel="runs", title=f"{study.name}: run times")
        if replan.size:  # an online study: the replanning windows against their budget
            ax2.hist(replan, bins=min(40, max(5, replan.size // 5)))
            if budget.size:
                ax2.axvline(float(np.median(budget)), color="k", ls="--", label="budget (median)")
                ax2.legend()
            ax2.set(
                xlabel="wall time per replanning window [s]",
                ylabel="windows",
                title=f"{replan.size} windows: median {np.median(replan):.2f} s",
            )
        else:
            if obj.size:
                ax2.hist(obj, bins=min(30, max(5, obj.size // 3)))
            ax2.set(xlabel="objective", ylabel="runs", title="objective of the successful runs")
        fig.tight_layout()
        fig.savefig(out / "summary.png", dpi=120)
    if docs and study.vary:
        _plot_parameters(study, docs, out / "summary_parameters.png")
    return summary


#: quantile bins of a random scalar field in the per-parameter tables
RANDOM_BINS = 4


def _values_of(v, doc):
    """The value a run gave the varied entry ``v`` (a tuple for joint ``fields``)."""
    if "fields" in v:
        return tuple(doc["values"].get(f) for f in v["fields"])
    return doc["values"].get(v["field"])


def _parameter_groups(study, docs):
    """``[(label, [(value label, [status documents])])]``: the runs grouped by each varied
    entry -- by grid value or choice, and in quantile bins (:data:`RANDOM_BINS`) of every
    component of a random uniform field."""
    out = []
    for v in study.vary:
        if "values" in v or "choice" in v:
            cats = v.get("values", v.get("choice"))
            groups = []
            for x in cats:
                want = tuple(x) if "fields" in v else x
                groups.append((x, [d for d in docs.values() if _values_of(v, d) == want]))
            out.append((v["field"], groups))
            continue
        draws = [
            (np.atleast_1d(np.asarray(_values_of(v, d), dtype=float)), d)
            for d in docs.values()
            if _values_of(v, d) is not None
        ]
        if not draws:
            continue
        width = draws[0][0].size
        for i in range(width):
            x = np.array([a[i] for a, _ in draws])
            edges = np.unique(np.quantile(x, np.linspace(0.0, 1.0, RANDOM_BINS + 1)))
            k = np.clip(np.searchsorted(edges, x, side="right") - 1, 0, max(len(edges) - 2, 0))
            label = v["field"] if width == 1 else f"{v['field']}[{i}]"
            groups = [
                (
                    "[%.4g, %.4g%s" % (edges[j], edges[j + 1], "]" if j == len(edges) - 2 else ")"),
                    [d for (_, d), kj in zip(draws, k) if kj == j],
                )
                for j in range(len(edges) - 1)
            ]
            out.append((label, groups))
    return out


def _group_row(sel) -> dict:
    """Counts, medians and worst margins of a group of runs (one row of a per-parameter table)."""

    def worst(key):
        vals = [d[key] for d in sel if isinstance(d.get(key), (int, float))]
        return min(vals) if vals else None

    objs = [d["objective"] for d in sel if d["status"] == "ok" and isinstance(d.get("objective"), (int, float))]
    walls = [d["wall_time_s"] for d in sel if "wall_time_s" in d]
    return {
        "runs": len(sel),
        "ok": sum(d["status"] == "ok" for d in sel),
        "objective_median": float(np.median(objs)) if objs else None,
        "wall_median_s": float(np.median(walls)) if walls else None,
        "min_zone_clearance_km": worst("min_zone_clearance_km"),
        "min_separation_km": worst("min_separation_km"),
    }


def _plot_parameters(study, docs, path):
    """One panel per varied entry: outcome against the value (``summary_parameters.png``).

    Categories (grid values, choices): runs per value, ok and not ok stacked. A random
    scalar: the worst zone clearance of each run (else its objective) against the value,
    coloured by status. A random pair (e.g. a position): the draws on the plane, coloured
    by status, with the worst zone clearance as the marker size where known."""
    from matplotlib.figure import Figure

    n = len(study.vary)
    cols = min(n, 3)
    fig = Figure(figsize=(5.2 * cols, 4.4 * math.ceil(n / cols)))
    axes = fig.subplots(math.ceil(n / cols), cols, squeeze=False).ravel()
    colour = {"ok": "tab:green", "failed": "tab:red", "error": "tab:purple", "timeout": "tab:orange"}
    groups = dict(_parameter_groups(study, docs))
    for ax, v in zip(axes, study.vary):
        runs = list(docs.values())
        if "values" in v or "choice" in v:
            cats = [value for value, _ in groups[v["field"]]]
            ok = [sum(d["status"] == "ok" for d in sel) for _, sel in groups[v["field"]]]
            bad = [len(sel) - n for (_, sel), n in zip(groups[v["field"]], ok)]
            pos = np.arange(len(cats))
            ax.bar(pos, ok, color=colour["ok"], label="ok")
            ax.bar(pos, bad, bottom=ok, color=colour["failed"], label="not ok")
            ax.set_xticks(pos, [str(c) for c in cats], rotation=30 if len(cats) > 4 else 0)
            ax.set(ylabel="runs", title=v["field"])
            ax.legend(fontsize=8)
            continue
        pts = [
            (np.atleast_1d(np.asarray(_values_of(v, d), dtype=float)), d) for d in runs if _values_of(v, d) is not None
        ]
        if not pts:
            ax.set_visible(False)
            continue
        if pts[0][0].size == 2:
            for status, c in colour.items():
                sel = [(a, d) for a, d in pts if d["status"] == status]
                if sel:
                    ax.scatter(
                        [a[0] for a, _ in sel],
                        [a[1] for a, _ in sel],
                        s=18,
                        color=c,
                        label=f"{status} ({len(sel)})",
                        alpha=0.8,
                    )
            ax.set(xlabel=f"{v['field']}[0]", ylabel=f"{v['field']}[1]", title=v["field"])
            ax.set_aspect("equal", adjustable="datalim")
        else:
            key = (
                "min_zone_clearance_km"
                if any(isinstance(d.get("min_zone_clearance_km"), (int, float)) for _, d in pts)
                else "objective"
            )
            for status, c in colour.items():
                sel = [(a[0], d[key]) for a, d in pts if d["status"] == status and isinstance(d.get(key), (int, float))]
                if sel:
                    ax.scatter(*zip(*sel), s=18, color=c, label=f"{status} ({len(sel)})", alpha=0.8)
            if key == "min_zone_clearance_km":
                ax.axhline(0.0, color="k", lw=0.8, ls=":")
            ax.set(xlabel=v["field"], ylabel=key.replace("_", " "), title=v["field"])
        ax.legend(fontsize=8)
    for ax in axes[n:]:
        ax.set_visible(False)
    fig.suptitle(f"{study.name}: outcome per varied parameter ({len(docs)} runs)")
    fig.tight_layout()
    fig.savefig(path, dpi=120)
