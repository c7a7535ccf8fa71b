"""Joint against sequential planning (paper section 2): offline cases 1 and 2, formation3, online cases 1 and 2.

    python examples/architecture_comparison.py [--cases offline_case1 offline_case2 formation3]
        [--online online_case1 online_case2]

Joint: every aircraft in one NLP (``pyomo-ucav plan``). Sequential: the leader
plans alone, each follower against the tracks of those before it
(``pyomo-ucav plan --architecture sequential``, `models.ucav.sequential`). For
each: the formation's objective J and its eq (12) terms, the worst separation
(flown: re-integrated through `specified`'s physics), wall time per agent and in
total. Writes ``runs/architecture/comparison.md`` (and .json) and the
separation figures of the sequential plans; the README quotes the table.

Online (``pyomo-ucav online --architecture joint|sequential``): every window
planned jointly, or agent by agent (the leader's window first, each follower's
against the window plans before it). For each: windows used, window wall times
(per agent summed over the windows), the executed mission's eq (12) terms, its
worst separation and standoff margin (`online.executed_checks`, on the spliced
flown trajectory).
"""

import argparse
import json
import platform
import os
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from models.ucav import load_scenario, plan_spec, recheck  # noqa: E402
from models.ucav.sequential import (
    check_separation,
    plan_sequential,  # noqa: E402
    plot_separation_over_time,
)
from models.ucav.solution import extract  # noqa: E402
from pyomo_ucav.plan import run_plan  # noqa: E402

TERMS = ("time", "threat", "collision", "cooperative_time", "smoothing")


def joint(scn):
    t0 = time.perf_counter()
    hp = run_plan(plan_spec(scn), verbose=False)
    wall = time.perf_counter() - t0
    if not hp.result.ok:
        return {"architecture": "joint", "ok": False, "reason": hp.reason}
    sol = extract(hp.model, scn)
    worst = recheck(sol, scn).worst()
    obj = sol["objective"]
    return {
        "architecture": "joint",
        "ok": True,
        "J": obj["J"],
        "meshes": len(hp.history),
        "terms": {**obj["terms"], "smoothing": obj["smoothing"]},
        "min_separation_km": worst["min_separation_km"],
        "wall_s": wall,
        "agents": {"all": wall},
        "reason": hp.reason,
    }


def sequential(scn, out):
    t0 = time.perf_counter()
    plan = plan_sequential(scn, verbose=False)
    wall = time.perf_counter() - t0
    if not plan.ok:
        return {"architecture": "sequential", "ok": False, "reason": plan.agents[-1].hp.reason}
    pairs, _ = check_separation(plan, scn.formation.safe_distance_km)
    fig = plot_separation_over_time(plan, scn.formation.safe_distance_km, out / "separation.png")
    return {
        "architecture": "sequential",
        "ok": True,
        "J": plan.objective(scn.weights),
        "meshes": sum(len(a.hp.history) for a in plan.agents),
        "terms": plan.terms(),
        "min_separation_km": min(min(p["planned_min_km"], p["flown_min_km"]) for p in pairs.values()),
        "wall_s": wall,
        "agents": {a.name: a.wall_s for a in plan.agents},
        "reason": ", ".join(a.hp.reason for a in plan.agents),
        "figure": str(fig),
    }


def online(case, architecture, out):
    from models.ucav.online import ensure_offline, run_online

    scenario = ROOT / "models" / "scenarios" / f"{case}.toml"
    t0 = time.perf_counter()
    res = run_online(
        scenario,
        out_dir=out / case / architecture,
        offline=ensure_offline(scenario, verbose=False),
        verbose=False,
        overrides={"window": {"architecture": architecture}},
    )
    wall = time.perf_counter() - t0
    recs, windows = res.horizon.records, res.planner.windows
    agents = {}
    for w in windows:
        for name, a in (w.get("agents") or {"all": w}).items():
            agents[name] = agents.get(name, 0.0) + (a.get("hp_s") or 0.0)
    c, mission = res.checks, res.checks["objective"]["mission"]
    return {
        "architecture": architecture,
        "ok": True,
        "case": case,
        "J_paper": mission["J_paper"],
        "J": mission["J"],
        "terms": mission["terms"],
        "windows": len(recs),
        "used": sum(r.accepted for r in recs),
        "window_wall_s": [r.wall_time for r in recs],
        "min_separation_km": c["min_separation_km"],
        "standoff_margin_km": min(c["standoff_margin_km"].values(), default=float("nan")),
        "agents": agents,
        "wall_s": wall,
        "refused": [r.reason for r in recs if not r.accepted],
    }


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--cases", nargs="*", default=["offline_case1", "offline_case2", "formation3"])
    ap.add_argument("--online", nargs="*", default=["online_case1", "online_case2"])
    ap.add_argument("--out", default=str(ROOT / "runs" / "architecture"))
    args = ap.parse_args(argv)
    out = Path(args.out)
    rows = []
    for case in args.cases:
        scn = load_scenario(ROOT / "models" / "scenarios" / f"{case}.toml")
        for run in (joint, sequential):
            print(f"{case}: {run.__name__} ...", flush=True)
            r = run(scn) if run is joint else run(scn, out / case)
            r["case"] = case
            rows.append(r)
            print(
                "   ",
                "failed: " + r["reason"]
                if not r["ok"]
                else f"J = {r['J']:.7f}, min separation {r['min_separation_km']:.3f} km, "
                f"{r['wall_s']:.1f} s ({', '.join(f'{k} {v:.1f} s' for k, v in r['agents'].items())})",
                flush=True,
            )
    lines = [
        "# Joint against sequential planning (`examples/architecture_comparison.py`)",
        "",
        "J = eq (12) / T_ref plus the smoothing term (the joint model's objective formula; "
        "sequential: the agents' terms combined, `SequentialPlan.objective`). Terms in s. "
        "Separation: worst over the plan, flown (re-integrated) and planned. Wall time of "
        "the hp runs, per agent.",
        "",
        "| case | architecture | J | " + " | ".join(TERMS) + " | min separation km | meshes | wall s | per agent s |",
        "|---|---|---|" + "---|" * len(TERMS) + "---|---|---|---|",
    ]
    for r in rows:
        if not r["ok"]:
            lines.append(f"| {r['case']} | {r['architecture']} | failed ({r['reason']}) |" + " |" * (len(TERMS) + 4))
            continue
        lines.append(
            f"| {r['case']} | {r['architecture']} | {r['J']:.7f} | "
            + " | ".join(f"{r['terms'][k]:.4g}" for k in TERMS)
            + f" | {r['min_separation_km']:.3f} | {r['meshes']} | {r['wall_s']:.1f} | "
            + ", ".join(f"{k} {v:.1f}" for k, v in r["agents"].items())
            + " |"
        )
    online_rows = []
    for case in args.online:
        for arch in ("joint", "sequential"):
            print(f"{case}: {arch} ...", flush=True)
            r = online(case, arch, out)
            online_rows.append(r)
            print(
                f"    {r['used']} of {r['windows']} windows used, executed J_paper {r['J_paper']:.3f}, "
                f"min separation {r['min_separation_km']:.3f} km, windows "
                + ", ".join(f"{x:.2f}" for x in r["window_wall_s"])
                + " s",
                flush=True,
            )
    if online_rows:
        terms = ("time", "threat", "collision", "cooperative_time")
        lines += [
            "",
            "Online (`pyomo-ucav online --architecture ...`): the executed mission (the spliced flown "
            "trajectory, `executed_checks`); window wall times; hp time per agent summed over the windows.",
            "",
            "| case | architecture | windows used | J_paper (T_ref = 1 s) | "
            + " | ".join(terms)
            + " | min separation km | min standoff margin km | window wall s (median, max) | per agent s |",
            "|---|---|---|---|" + "---|" * len(terms) + "---|---|---|---|",
        ]
        for r in online_rows:
            ws = sorted(r["window_wall_s"])
            med = ws[len(ws) // 2] if len(ws) % 2 else 0.5 * (ws[len(ws) // 2 - 1] + ws[len(ws) // 2])
            lines.append(
                f"| {r['case']} | {r['architecture']} | {r['used']} of {r['windows']} | {r['J_paper']:.3f} | "
                + " | ".join(f"{r['terms'][k]:.4g}" for k in terms)
                + f" | {r['min_separation_km']:.3f} | {r['standoff_margin_km']:.3f} | {med:.2f}, {ws[-1]:.2f} | "
                + ", ".join(f"{k} {v:.1f}" for k, v in r["agents"].items())
                + " |"
            )
        for r in online_rows:
            for why in r["refused"]:
                lines.append(f"\n{r['case']} {r['architecture']}: a window not used: {why}")
    rows += online_rows
    lines += [
        "",
        "%s, %d cores, Python %s; load average at the end %.2f"
        % (platform.machine(), os.cpu_count(), platform.python_version(), os.getloadavg()[0]),
    ]
    out.mkdir(parents=True, exist_ok=True)
    (out / "comparison.md").write_text("\n".join(lines) + "\n")
    (out / "comparison.json").write_text(json.dumps(rows, indent=1, default=float))
    print("\n".join(lines))
    print(f"wrote {out / 'comparison.md'}")
    return 0 if all(r["ok"] for r in rows) else 1


if __name__ == "__main__":
    sys.exit(main())
