"""Online case 2 of the paper (§5.3 (2), Figs 21-24): at 50 s a new target for the leader, the follower's
target moved, and a sudden SAM-B at (19.5, 21) km.

    python examples/online_case2.py [--architecture joint|sequential]

Uses the offline plan of offline case 1 in runs/offline_case1/result.json when it
was planned for the current scenario file, otherwise plans it first with the hp
planner (``pyomo-ucav plan``, about 2 minutes); then runs the rolling horizon
(T = 15 s, l = 10 s, node range [3, 5]; one line per replanned window) and writes
the figures and result.json into runs/online_case2/.
"""

import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from models.ucav.online.run import run_example  # noqa: E402

if __name__ == "__main__":
    sys.exit(run_example("online_case2", __doc__.split("\n")[0]))
