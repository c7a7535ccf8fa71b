"""Outcomes of the pop-up threat study, split by how much warning the formation had.

    python examples/studies/popup_outcomes.py [runs/popup_threats] [--out FILE.md]

Reads every run of a finished ``popup_threats`` study (``pyomo-ucav sweep``) and
puts it in a table of outcome against warning:

* outcome, from the run's status and the flown mission's checks (the worst one
  counts): refused before any solve (the scenario check), flown clean (with no
  replanning, or after it), an assignment not met, the standoff (zone + dR_d)
  cut, a bound or the eq (6) envelope exceeded, the separation lost, inside the
  new zone;
* warning, from the event's causes (the replanning region's eqs 13-15, recorded
  in ``result.json``) and the offline plan: the plan never comes within the
  standoff (nothing to avoid); it enters the new zone, or the standoff, before
  the first replanned window can be flown (detection time + the window budget:
  no replanner could avoid it); or the warning is at least the budget (avoidable
  in principle). The zone entry is read from the offline plan's nodes, the
  hemisphere of the threat's type (``models.ucav.parameters.THREAT_TYPES``).
"""

from __future__ import annotations

import argparse
import json
import sys
from collections import Counter
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT))

OUTCOMES = (
    "refused",
    "clean, no replanning",
    "clean after replanning",
    "assignment not met",
    "standoff cut",
    "envelope or bound exceeded",
    "separation lost",
    "inside the zone",
)
WARNINGS = (
    "nothing to avoid",
    "zone entered before a window can fly",
    "standoff entered before a window can fly",
    "warning >= budget",
)


def outcome(status: dict) -> str:
    """The run's outcome (module doc); the worst broken check decides."""
    if status["status"] == "ok":
        return "clean after replanning" if (status.get("summary") or {}).get("windows") else "clean, no replanning"
    msg = status.get("message", "")
    if "scenario.toml" in msg.split("breaks")[0]:
        return "refused"
    for key, name in (
        ("inside the zone", "inside the zone"),
        ("separation", "separation lost"),
        ("exceeded", "envelope or bound exceeded"),
        ("standoff", "standoff cut"),
        ("assignment", "assignment not met"),
    ):
        if key in msg:
            return name
    return "other: " + msg[:60]


def zone_entry(result: dict, centre_km, radius_km) -> float:
    """First node time at which the offline plan is inside the hemisphere (inf if never)."""
    first = np.inf
    for phases in result["offline_solution"]["vehicles"].values():
        for ph in phases:
            d = np.sqrt(
                (np.asarray(ph["x"]) - centre_km[0]) ** 2
                + (np.asarray(ph["y"]) - centre_km[1]) ** 2
                + np.asarray(ph["z"]) ** 2
            )
            inside = np.nonzero(d < radius_km)[0]
            if inside.size:
                first = min(first, float(np.asarray(ph["t"])[inside[0]]))
    return first


def warning(result: dict) -> str:
    """The run's warning class (module doc)."""
    budget = result["settings"]["horizon"]["budget_s"]
    causes = [(e["time"], c) for e in result["events"] for c in e["causes"] if c["kind"] == "threat"]
    if not causes:
        return "nothing to avoid"
    t_event = min(t for t, _ in causes)
    c = causes[0][1]
    if zone_entry(result, c["centre_km"], c["r_d"]) < t_event + budget:
        return "zone entered before a window can fly"
    if min(c["t_first"] for _, c in causes) < t_event + budget:
        return "standoff entered before a window can fly"
    return "warning >= budget"


def table(folder: Path) -> str:
    counts, runs = Counter(), 0
    for status_file in sorted(folder.glob("r*/status.json")):
        status = json.loads(status_file.read_text())
        runs += 1
        out = outcome(status)
        result_file = status_file.parent / "out" / "result.json"
        warn = warning(json.loads(result_file.read_text())) if result_file.exists() else "-"
        counts[out, warn] += 1
    warns = [w for w in WARNINGS if any(k[1] == w for k in counts)] + (
        ["-"] if any(k[1] == "-" for k in counts) else []
    )
    outs = [o for o in OUTCOMES if any(k[0] == o for k in counts)] + sorted({k[0] for k in counts} - set(OUTCOMES))
    lines = [
        f"# Pop-up threat study: outcome by warning ({runs} runs, `{folder}`)",
        "",
        "| outcome | " + " | ".join(warns) + " | all |",
        "|---" * (len(warns) + 2) + "|",
    ]
    for o in outs:
        row = [counts[o, w] for w in warns]
        lines.append(f"| {o} | " + " | ".join(str(n) for n in row) + f" | {sum(row)} |")
    col = [sum(counts[o, w] for o in outs) for w in warns]
    lines.append("| all | " + " | ".join(str(n) for n in col) + f" | {sum(col)} |")
    lines += ["", "('-': refused before any solve, no result file.)"]
    return "\n".join(lines) + "\n"


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("folder", nargs="?", type=Path, default=ROOT / "runs" / "popup_threats")
    ap.add_argument("--out", type=Path)
    args = ap.parse_args(argv)
    text = table(args.folder)
    print(text)
    if args.out:
        args.out.write_text(text)


if __name__ == "__main__":
    main()
