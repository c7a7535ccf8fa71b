"""Running an online scenario end to end: the offline plan, the rolling horizon, the checks of the
flown mission, the result file.

Part of `models.ucav.online` (the package doc describes the method).
"""

from __future__ import annotations

import logging
import math
import time
from dataclasses import asdict, dataclass, field
from pathlib import Path

import numpy as np
from pyomo_ucav.io import measured


from .. import formation, threats as thr
from .. import objective as obj_terms
from ..flycheck import fly_check
from ..mathops import NUMPY
from ..scenario import Scenario
from ..solution import extract
from .planner import OnlinePlanner
from .plots import plot_online
from .schema import OnlineScenario, load_online
from .situation import release_matches
from .trajectories import (
    arrival_times,
    interval_times,
    mission_end_time,
    offline_trajectory,
    plan_releases,
    segment_owner,
)

logger = logging.getLogger("pyomo_ucav")


#: the paper's reported online results (§5.3): replanning runtime [s] and objective value
PAPER = {
    "online_case1": {"runtime_s": 14.74, "objective": 56.34, "region_s": (25.0, 45.0)},
    "online_case2": {"runtime_s": 14.67, "objective": 56.37, "region_s": (65.0, 85.0)},
}

STANDOFF_TOL_KM = 2e-3  # a flown path may cut a sudden threat's standoff by 2 m (the windows' node tolerance)


# ============================================================================== run, checks, output
@dataclass
class OnlineResult:
    """What `run_online` produced (the JSON document is ``doc``)."""

    spec: OnlineScenario
    base: Scenario
    planner: OnlinePlanner
    horizon: object  # pyomo_ucav.horizon.HorizonResult
    checks: dict
    doc: dict
    figures: list = field(default_factory=list)
    out_dir: Path | None = None

    @property
    def plan(self):
        return self.planner.plan

    @property
    def records(self):
        return self.horizon.records

    @property
    def failures(self):
        """What the executed (flown) trajectory breaks: zones, standoffs, separation, envelope, assignments."""
        c, out = self.checks, []
        out += [f"inside the zone of {k} by {-v:.3f} km" for k, v in c["zone_clearance_km"].items() if v <= 0.0]
        out += [
            f"standoff of {k} short by {-v:.3f} km" for k, v in c["standoff_margin_km"].items() if v < -STANDOFF_TOL_KM
        ]
        if c["min_separation_km"] is not None and c["min_separation_km"] < c["safe_distance_km"]:
            out.append(f"separation {c['min_separation_km']:.3f} km < R_safe {c['safe_distance_km']} km")
        out += c["envelope_failures"]
        out += [f"{v}'s assignment not met" for v, ok in c["assignments_met"].items() if not ok]
        return out

    @property
    def ok(self):
        """The mission was flown without breaking any check (windows may have been refused)."""
        return not self.failures


def repo_root():
    return Path(__file__).resolve().parents[3]


def resolve_offline_result(spec, source):
    """Path of the offline result file named by the online scenario, or None if absent."""
    if not spec.offline_result:
        return None
    for base in (Path.cwd(), repo_root(), Path(source).parent):
        p = base / spec.offline_result
        if p.exists():
            return p
    return None


def load_offline_solution(path, offline_toml):
    """``(solution, reason)`` from a ``pyomo-ucav plan`` result file; solution None if unusable."""
    from pyomo_ucav.io import read_json

    doc = read_json(path)
    if doc.get("status") not in ("optimal", "acceptable"):
        return None, f"{path}: status {doc.get('status')!r}"
    if doc.get("scenario") is not None and doc["scenario"] != Path(offline_toml).read_text():
        return None, f"{path} was planned for another version of {offline_toml}"
    return doc["model"]["solution"], f"loaded {path}"


def ensure_offline(scenario_path, verbose=True):
    """The offline result file the online scenario names; planned with ``pyomo-ucav plan`` if missing or stale.

    Returns its path (``offline_result``, relative to the repository when not
    found from the working directory).
    """
    from pyomo_ucav.cli import main as cli_main

    scenario_path = Path(scenario_path)
    spec, _ = load_online(scenario_path)
    offline_toml = scenario_path.parent / spec.offline
    path = resolve_offline_result(spec, scenario_path)
    why = "missing"
    if path is not None:
        solution, why = load_offline_solution(path, offline_toml)
        if solution is not None:
            return path
    path = path or (repo_root() / (spec.offline_result or f"runs/{offline_toml.stem}/result.json"))
    if verbose:
        print(f"offline plan {path}: {why}; planning {offline_toml} (pyomo-ucav plan)")
    rc = cli_main(["plan", str(offline_toml), "--out", str(path.parent)] + ([] if verbose else ["--quiet"]))
    if rc != 0 or not path.exists():
        raise RuntimeError(f"offline planning of {offline_toml} failed (exit status {rc})")
    return path


def solve_offline(base, verbose=True):
    """The offline plan with the hp planner (the scenario's mesh and node range); returns the solution dict."""
    from pyomo_ucav.plan import run_plan

    from ..protocol import plan_spec

    hp = run_plan(plan_spec(base), verbose=verbose)
    if hp.result is None or not hp.result.ok:
        raise RuntimeError(f"offline planning failed ({hp.reason})")
    return extract(hp.model, base)


def sample(plan, t):
    """The executed (spliced) trajectory at times t: {"vehicle.var": array}."""
    return plan(np.asarray(t, float))


def executed_checks(planner, res, dt=0.05):
    """Fine-grid checks of the executed trajectory (see the report's ``checks``)."""
    plan, base = planner.plan, planner.base
    mission_end = mission_end_time(plan)
    t = np.append(np.arange(plan.start, mission_end, dt), mission_end)
    vals = plan(t)
    sit = planner.situation_at(math.inf)
    out = {
        "grid_step_s": dt,
        "mission_end_s": mission_end,
        "offline_end_s": planner.offline.t1,
        "zone_clearance_km": {},
        "standoff_margin_km": {},
        "events_after_mission": [k for k, ev in enumerate(planner.spec.events) if ev.time_s >= mission_end],
    }
    for k in out["events_after_mission"]:
        logger.warning(
            "event %d at %.1f s comes after the mission's end (%.1f s): nothing to replan",
            k,
            planner.spec.events[k].time_s,
            mission_end,
        )
    for v in planner.vehicles:
        x, y, z = (vals[f"{v}.{k}"] for k in "xyz")
        for th in sit.threats:
            d = np.sqrt((x - th.position_km[0]) ** 2 + (y - th.position_km[1]) ** 2 + z**2)
            after = t >= (th.detected_s or 0.0)
            out["zone_clearance_km"][f"{v}/{th.name}"] = float((d - th.zone_radius_km).min())
            if th.standoff_km and after.any():  # a threat known only after the mission has no standoff
                out["standoff_margin_km"][f"{v}/{th.name}"] = float((d[after] - th.clearance_km).min())
    sep = []
    for a, b in formation.member_pairs(planner.vehicles):
        d = np.sqrt(sum((vals[f"{a}.{k}"] - vals[f"{b}.{k}"]) ** 2 for k in "xyz"))
        sep.append(float(d.min()))
    out["min_separation_km"] = min(sep) if sep else None  # a formation of one has no pair
    out["safe_distance_km"] = base.formation.safe_distance_km
    # jumps of the executed trajectory where its owner changes
    gaps = []
    for tb in sorted({s[0] for s in plan.segments[1:]} | {s[1] for s in plan.segments[1:]}):
        if not plan.start < tb < plan.end:
            continue
        a, b = plan(np.array([tb - 1e-7])), plan(np.array([tb]))
        g = {"t": tb, "from": plan.label_at(tb - 1e-7), "to": plan.label_at(tb)}
        for v in planner.vehicles:
            g[v] = {
                "position_m": 1e3 * float(math.sqrt(sum((a[f"{v}.{k}"][0] - b[f"{v}.{k}"][0]) ** 2 for k in "xyz"))),
                "speed_m_s": 1e3 * abs(float(a[f"{v}.v"][0] - b[f"{v}.v"][0])),
                "angle_deg": float(
                    np.degrees(
                        max(abs(a[f"{v}.{k}"][0] - b[f"{v}.{k}"][0]) for k in ("gamma", "psi", "alpha", "beta", "mu"))
                    )
                ),
                "mass_kg": 1e3 * abs(float(a[f"{v}.m"][0] - b[f"{v}.m"][0])),
            }
        gaps.append(g)
    out["splices"] = gaps
    out["max_splice_position_gap_m"] = max((g[v]["position_m"] for g in gaps for v in planner.vehicles), default=0.0)
    out["max_splice_angle_gap_deg"] = max((g[v]["angle_deg"] for g in gaps for v in planner.vehicles), default=0.0)
    wd, arrival = {}, arrival_times(plan)
    for v in base.vehicles:
        at = plan(np.array([arrival[v.name]]))
        p = np.array([at[f"{v.name}.{k}"][0] for k in "xyz"])
        wd[v.name] = 1e3 * float(np.linalg.norm(p - [v.withdrawal.x_km, v.withdrawal.y_km, v.withdrawal.z_km]))
    out["withdrawal_error_m"] = wd
    out["arrival_s"] = arrival
    # the mission's assignments as flown
    flown = plan_releases(plan)
    out["releases"] = flown
    out["assignments_met"] = {
        v: (a is None or any(release_matches(r, a) for r in flown)) for v, a in sit.assignments.items()
    }
    out["objective"] = executed_objective(planner, t, vals, flown, sit)
    # bounds and the specified eq (6) envelope on the same grid (the windows were checked as
    # flown), each member's to its own arrival: a member that has withdrawn waits for the others
    # on a held course (dead reckoning on its last flight path), which is no part of its plan
    fly = fly_check(
        plan,
        base,
        plan.start,
        mission_end,
        threats=sit.threats,
        dt=dt,
        integrate=False,
        interval_times=interval_times(plan),
        ends=arrival,
    )
    out["envelope_excess"] = fly.excess
    out["envelope_where"] = fly.where
    out["envelope_failures"] = fly.limit_failures  # zones and separation are checked above
    return out


def executed_objective(planner, t, vals, flown, sit):
    """Eq (12) terms of the executed trajectory, whole mission and inside the replanning regions."""
    from scipy.integrate import trapezoid

    base = planner.base
    sites = threat_sites(base, sit)
    w = base.weights
    r_safe, width = 1e3 * base.formation.safe_distance_km, 1e3 * base.formation.collision_width_km

    def terms(mask):
        tm = t[mask]
        p_thr = sum(
            thr.joint_probability(
                sites,
                1e3 * vals[f"{v}.x"][mask],
                1e3 * vals[f"{v}.y"][mask],
                1e3 * vals[f"{v}.z"][mask],
                1e3 * vals[f"{v}.v"][mask],
                NUMPY,
            )
            for v in planner.vehicles
        )
        col = 0.0
        for a, b in formation.member_pairs(planner.vehicles):
            dsq = 1e6 * sum((vals[f"{a}.{k}"][mask] - vals[f"{b}.{k}"][mask]) ** 2 for k in "xyz")
            col = col + obj_terms.collision_indicator(dsq, r_safe, width, NUMPY)
        return {
            "time": float(tm[-1] - tm[0]),
            "threat": float(trapezoid(p_thr, tm)),
            "collision": float(trapezoid(col, tm)),
        }

    whole = terms(np.ones_like(t, bool))
    coop = 0.0
    for r in flown:
        a = sit.assignments.get(r["vehicle"])
        if a is not None and release_matches(r, a) and a.commanded_time_s is not None:
            coop += abs(r["time"] - a.commanded_time_s)
    whole["cooperative_time"] = coop
    weights = {"time": w.time, "threat": w.threat, "collision": w.collision, "cooperative_time": w.cooperative_time}
    out = {
        "mission": {
            "terms": whole,
            "J_paper": sum(weights[k] * whole[k] for k in whole),
            "J": sum(weights[k] * whole[k] for k in whole) / w.time_scale_s,
        }
    }
    regions = []
    for reg in planner.regions:
        mask = (t >= reg["t_start"]) & (t <= reg["t_end"])
        if mask.sum() < 2:
            continue
        rt = terms(mask)
        rt["cooperative_time"] = 0.0
        regions.append(
            {
                "t_start": reg["t_start"],
                "t_end": reg["t_end"],
                "terms": rt,
                "J_paper": sum(weights[k] * rt[k] for k in rt),
            }
        )
    out["regions"] = regions
    return out


def threat_sites(base, sit):
    from ..threats import ThreatSite

    types = base.threat_types
    out = []
    for th in sit.threats:
        tt = types[th.type]
        out.append(
            ThreatSite(
                name=th.name,
                kind=tt.kind,
                x=1e3 * th.position_km[0],
                y=1e3 * th.position_km[1],
                zone_radius=1e3 * tt.zone_radius_km,
                r50=1e3 * tt.r50_km if tt.r50_km else None,
                exponent=tt.exponent_c1,
                p_max=tt.p_max,
                width=1e3 * tt.width_km,
                speed_scale=tt.speed_scale_m_s,
            )
        )
    return out


def _km(value):
    return "-" if value is None else "%.3f" % value


def _record_dict(r, window):
    return {
        "event": repr(r.event),
        "t0": r.t0,
        "t1": r.t1,
        "executed_until": r.executed_until,
        "status": r.status,
        "accepted": r.accepted,
        "wall_time_s": r.wall_time,
        # built ahead after the window before (pyomo_ucav.horizon's prepare), in its slack;
        # waited: the part past that slack, which delayed this window (judged with its wall time)
        "prepare_time_s": r.prepare_time,
        "waited_s": r.waited,
        "budget_s": r.budget,
        "faster_than_budget": r.wall_time + r.waited <= r.budget,
        "ipopt_iterations": r.iterations,
        "nlp_objective": measured(r.objective),  # None: the window's solve gave none
        "reason": r.reason,
        "window": {
            k: v
            for k, v in (window or {}).items()
            if k not in ("reference", "trajectory") and (k != "solution" or r.accepted)
        },
    }


def run_online(scenario_path, out_dir=None, offline=None, verbose=True, figures=True, overrides=None):
    """Run an online scenario end to end (module doc); returns an `OnlineResult`.

    ``offline``: the offline plan as a solution dict (`solution.extract`), a
    result file path, or None (the file's ``offline_result`` if present and
    planned for the current offline scenario, else solved with the hp planner).
    ``overrides``: ``{section: {field: value}}`` replacing settings of the file
    (``{"window": {"reuse_models": False}}``: an A/B without editing it),
    validated as the file is. Prints one line per window; with ``out_dir``
    writes the figures and ``result.json`` there.
    """
    core = logging.getLogger("pyomo.core")
    level = core.level
    core.setLevel(logging.ERROR)  # W1002 on values a hair outside bounds; restored on return
    try:
        return _run_online(scenario_path, out_dir, offline, verbose, figures, overrides)
    finally:
        core.setLevel(level)


def _run_online(scenario_path, out_dir, offline, verbose, figures, overrides=None):
    from pyomo_ucav.io import write_json

    scenario_path = Path(scenario_path)
    spec, base = load_online(scenario_path, overrides)
    offline_toml = scenario_path.parent / spec.offline
    t_start = time.perf_counter()
    if offline is None:
        path = resolve_offline_result(spec, scenario_path)
        solution, why = load_offline_solution(path, offline_toml) if path else (None, "no offline result file")
        if solution is None:
            if verbose:
                print(f"offline plan: {why}; solving {offline_toml} with the hp planner")
            solution, why = solve_offline(base, verbose), "solved with the hp planner"
    elif isinstance(offline, (str, Path)):
        solution, why = load_offline_solution(offline, offline_toml)
        if solution is None:
            raise ValueError(why)
    else:
        solution, why = offline, "given"
    offline_time = time.perf_counter() - t_start
    if verbose:
        print(f"{spec.title}\noffline plan: {why}")
    planner = OnlinePlanner(spec, base, offline_trajectory(solution, base), scenario_path)
    res = planner.run(verbose=verbose)
    checks = executed_checks(planner, res)
    recs = [_record_dict(r, w) for r, w in zip(res.records, planner.windows)]
    walls = [r.wall_time for r in res.records]
    key = scenario_path.stem
    summary = {
        "events": len(res.events),
        "windows": len(res.records),
        "accepted": sum(r.accepted for r in res.records),
        "all_accepted": all(r.accepted for r in res.records),
        "replan_wall_time_total_s": float(sum(walls)),
        "replan_wall_time_max_s": max(walls, default=0.0),
        "prepare_time_total_s": float(sum(r.prepare_time for r in res.records)),
        "budget_s": planner.budget,
        "all_within_budget": all(r.wall_time + r.waited <= r.budget for r in res.records),
        "regions": [(g["t_start"], g["t_end"]) for g in planner.regions],
        "window_objective_sum": float(sum(w["objective"]["J"] for w in planner.windows if "objective" in w)),
        "window_objective_paper_sum": float(
            sum(w["objective"]["J_paper"] for w in planner.windows if "objective" in w)
        ),
        "paper": PAPER.get(key),
    }
    doc = {
        "online_scenario_file": str(scenario_path),
        "online_scenario": scenario_path.read_text(),
        "offline_scenario_file": str(offline_toml),
        "offline_source": why,
        "offline_time_s": offline_time,
        "settings": spec.model_dump(mode="json"),
        "summary": summary,
        "events": [{"time": t, "event": repr(e), "causes": [asdict(c) for c in e.causes]} for t, e in res.events],
        "regions": planner.regions,
        "allocations": list(planner.allocations.values()),
        "replans": recs,
        "checks": checks,
        "flown_segments": _flown_segments(planner),
        "offline_solution": solution,
        "executed": _executed_samples(planner),
    }
    out = OnlineResult(spec, base, planner, res, checks, doc, [], Path(out_dir) if out_dir else None)
    if verbose:
        _print_summary(out)
    if out_dir:
        out_dir = Path(out_dir)
        out_dir.mkdir(parents=True, exist_ok=True)
        if figures:
            out.figures = plot_online(out, out_dir)
            doc["figures"] = [str(f) for f in out.figures]
        write_json(out_dir / "result.json", doc)
        if verbose:
            print(f"wrote {out_dir / 'result.json'} and {len(out.figures)} figures")
    return out


def _flown_segments(planner):
    """The pieces of the executed trajectory in time order: [{t0, t1, label, window}].

    ``window`` is the index of the accepted window (into ``replans``) whose
    polynomials (``replans[i].window.solution``) fly that piece, None for the
    offline plan (``offline_solution``) or its shifted tail.
    """
    plan = planner.plan
    end = mission_end_time(plan)
    cuts = sorted({plan.start, end} | {x for a, b, _, _ in plan.segments for x in (a, b) if plan.start < x < end})
    index = {id(w.get("trajectory")): k for k, w in enumerate(planner.windows) if w.get("trajectory") is not None}
    out = []
    for a, b in zip(cuts[:-1], cuts[1:]):
        seg = plan.segments[segment_owner(plan, 0.5 * (a + b))]
        k = index.get(id(seg[2]))
        if out and out[-1]["label"] == seg[3] and out[-1]["window"] == k:
            out[-1]["t1"] = b
        else:
            out.append({"t0": a, "t1": b, "label": seg[3], "window": k})
    return out


def _executed_samples(planner, dt=0.5):
    """The executed trajectory every ``dt`` s, to the mission's end (the last member's withdrawal)."""
    plan = planner.plan
    end = mission_end_time(plan)
    t = np.append(np.arange(plan.start, end, dt), end)
    vals = plan(t)
    labels = [plan.label_at(x) for x in t]
    return {
        "t": t,
        "segment": labels,
        "units": {s: u for s, u in (("x", "km"), ("y", "km"), ("z", "km"), ("v", "km/s"), ("m", "t"))},
        "values": {k: vals[k] for k in vals},
    }


def _print_summary(out):
    s, c = out.doc["summary"], out.checks
    print(
        f"windows: {s['windows']} ({s['accepted']} accepted), replanning wall time total "
        f"{s['replan_wall_time_total_s']:.2f} s, max {s['replan_wall_time_max_s']:.2f} s "
        f"(budget {s['budget_s']:.1f} s per window); built ahead between windows {s['prepare_time_total_s']:.2f} s"
    )
    for reg in out.planner.regions:
        if reg.get("no_room"):
            print(
                f"  no region for the event at {reg['event_time']:.1f} s (attempt {reg['attempt']}): it would "
                f"start at {reg['t_start']:.2f} s, after the mission's end at {reg['t_end']:.2f} s"
            )
        else:
            print(f"  region [{reg['t_start']:.2f}, {reg['t_end']:.2f}] s from the event at {reg['event_time']:.1f} s")
    print(
        f"  executed: min separation {_km(c['min_separation_km'])} km (R_safe {c['safe_distance_km']}), "
        f"min standoff margin {min(c['standoff_margin_km'].values(), default=math.nan):.3f} km, "
        f"min zone clearance {min(c['zone_clearance_km'].values()):.3f} km, "
        f"max splice gap {c['max_splice_position_gap_m']:.3g} m"
    )
    mo = c["objective"]["mission"]
    print(
        f"  objective of the executed mission: J_paper (T_ref = 1 s) {mo['J_paper']:.3f}; "
        f"windows: sum J_paper {s['window_objective_paper_sum']:.3f}"
    )
    if s.get("paper"):
        print(f"  paper: replanning runtime {s['paper']['runtime_s']} s, objective {s['paper']['objective']}")


def run_example(case, description, argv=None):
    """The command line of ``examples/<case>.py`` (``online_case1``, ``online_case2``): the
    offline plan (`ensure_offline`), the rolling horizon with ``--architecture`` joint or
    sequential, figures and ``result.json`` in ``runs/<case>[_sequential]/``. Returns the
    exit status: 0 when every window was used."""
    import argparse

    ap = argparse.ArgumentParser(description=description)
    ap.add_argument(
        "--architecture",
        choices=("joint", "sequential"),
        default="joint",
        help="who plans a window (paper section 2): every aircraft in one NLP, or the "
        "leader first and each follower against it (results in runs/%s_sequential/)" % case,
    )
    args = ap.parse_args(argv)
    scenario = repo_root() / "models" / "scenarios" / f"{case}.toml"
    offline = ensure_offline(scenario)
    name = case + ("" if args.architecture == "joint" else "_" + args.architecture)
    out = run_online(
        scenario,
        out_dir=repo_root() / "runs" / name,
        offline=offline,
        overrides={"window": {"architecture": args.architecture}},
    )
    return 0 if out.doc["summary"]["all_accepted"] else 1
