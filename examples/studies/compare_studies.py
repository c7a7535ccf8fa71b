"""Two runs of the same online study, run by run: which missions changed, and how.

    python examples/studies/compare_studies.py DIR_A DIR_B [--labels A B] [--out FILE.md]

``DIR_A`` and ``DIR_B`` are output folders of ``pyomo-ucav sweep`` (or any folders of
``rNNNN/status.json`` and ``rNNNN/out/result.json``) over the same draws, e.g. a study
run before and after a change of the window settings. Printed and written as
Markdown: the runs compared, how many pass in each, every run whose status differs
with its windows side by side (start, used, meshes, IPOPT iterations, wall time, why
not used), and the runs whose used windows differ. With common random numbers (the
same seed and draws) a difference is the change's, or the wall clock's where a
window was late in one of the two (the line says so).

The windows' error sequences of ``DIR_A`` are summarised too: for each window solved on
more than one mesh, the largest ratio of a mesh's ``max(dynamics, path)`` error to the
mesh before's, for the windows used and for those not used (what a refinement stop
rule such as ``HPConfig.progress_ratio`` would see).
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path


def load(folder: Path) -> dict:
    """``{run name: (status, message, windows)}``, windows as tuples (None without a result)."""
    out = {}
    for run in sorted(folder.glob("r[0-9]*")):
        status_file = run / "status.json"
        if not status_file.exists():
            continue
        status = json.loads(status_file.read_text())
        result = run / "out" / "result.json"
        windows = None
        if result.exists():
            windows = [
                (
                    round(w["t0"], 2),
                    bool(w["accepted"]),
                    w["window"].get("meshes"),
                    w.get("ipopt_iterations"),
                    round(w["wall_time_s"], 2),
                    (w.get("reason") or "")[:70],
                    [h.get("max_error") for h in w["window"].get("mesh_history", [])],
                )
                for w in json.loads(result.read_text())["replans"]
            ]
        out[run.name] = (status["status"], status.get("message", ""), windows)
    return out


def largest_ratios(runs: dict) -> tuple[list, list]:
    """For each window on more than one mesh: the largest error ratio (used, not used)."""
    used, refused = [], []
    for _, _, windows in runs.values():
        for w in windows or []:
            errors = w[6]
            ratios = [b / a for a, b in zip(errors, errors[1:]) if a and b is not None]
            if ratios:
                (used if w[1] else refused).append(max(ratios))
    return sorted(used), sorted(refused)


def compare(a: dict, b: dict, labels=("A", "B")) -> list[str]:
    common = [k for k in a if k in b]
    la, lb = labels
    lines = [
        "# Two runs of a study, run by run (`examples/studies/compare_studies.py`)",
        "",
        "%d runs in both; pass: %s %d, %s %d."
        % (
            len(common),
            la,
            sum(a[k][0] == "ok" for k in common),
            lb,
            sum(b[k][0] == "ok" for k in common),
        ),
        "",
    ]
    flips = [k for k in common if a[k][0] != b[k][0]]
    lines += ["## Status differs (%d)" % len(flips), ""]
    for k in flips:
        lines += [
            "- **%s**: %s %s, %s %s" % (k, la, a[k][0], lb, b[k][0]),
            "",
            "  | %s: t0, used, meshes, it, wall s, why not | %s: t0, used, meshes, it, wall s, why not |" % (la, lb),
            "  |---|---|",
        ]
        for wa, wb in zip(a[k][2] or [], b[k][2] or []):
            lines.append("  | %s | %s |" % (", ".join(map(str, wa[:6])), ", ".join(map(str, wb[:6]))))
        lines.append("")
    moved = [
        k
        for k in common
        if k not in flips and a[k][2] and b[k][2] and [w[:2] for w in a[k][2]] != [w[:2] for w in b[k][2]]
    ]
    lines += ["## Same status, other windows used (%d)" % len(moved), "", ", ".join(moved) or "-", ""]
    used, refused = largest_ratios(a)
    lines += [
        "## %s: largest error ratio between consecutive meshes of a window" % la,
        "",
        "| windows on 2+ meshes | count | ratio > 1 (the error grew) | median | ratios |",
        "|---|---|---|---|---|",
    ]
    for name, xs in (("used", used), ("not used", refused)):
        median = xs[len(xs) // 2] if xs else float("nan")
        lines.append(
            "| %s | %d | %d | %.2f | %s |"
            % (name, len(xs), sum(x > 1 for x in xs), median, " ".join("%.2f" % x for x in xs))
        )
    return lines


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("a", type=Path)
    p.add_argument("b", type=Path)
    p.add_argument("--labels", nargs=2, default=["A", "B"])
    p.add_argument("--out", type=Path)
    args = p.parse_args(argv)
    for folder in (args.a, args.b):
        if not folder.is_dir():
            print("compare_studies: %s is not a folder" % folder, file=sys.stderr)
            return 2
    lines = compare(load(args.a), load(args.b), tuple(args.labels))
    text = "\n".join(lines) + "\n"
    print(text)
    if args.out:
        tmp = args.out.with_suffix(args.out.suffix + ".tmp")
        tmp.write_text(text)
        tmp.replace(args.out)  # whole or not at all
    return 0


if __name__ == "__main__":
    sys.exit(main())
