"""Online case 1 of the paper (§5.3 (1), Figs 17-20): a sudden SAM-B at (10, 7) km, detected at 10 s.

    python examples/online_case1.py [--architecture joint|sequential]

Uses the offline plan of offline case 1 in runs/offline_case1/result.json when it
was planned for the current scenario file, otherwise plans it first with the hp
planner (``pyomo-ucav plan``, about 2 minutes); then runs the rolling horizon
(T = 15 s, l = 10 s, node range [3, 5]; one line per replanned window) and writes
the figures and result.json into runs/online_case1/.
"""
import argparse
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from models.ucav.online import ensure_offline, run_online  # noqa: E402


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--architecture", choices=("joint", "sequential"), default="joint",
                    help="who plans a window (paper section 2): every aircraft in one NLP, or the leader "
                         "first and the follower against it (results in runs/online_case1_sequential/)")
    args = ap.parse_args(argv)
    scenario = ROOT / "models" / "scenarios" / "online_case1.toml"
    offline = ensure_offline(scenario)
    name = "online_case1" + ("" if args.architecture == "joint" else "_" + args.architecture)
    out = run_online(scenario, out_dir=ROOT / "runs" / name, offline=offline,
                     overrides={"window": {"architecture": args.architecture}})
    return 0 if out.doc["summary"]["all_accepted"] else 1


if __name__ == "__main__":
    sys.exit(main())
