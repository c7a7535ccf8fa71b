"""Online case 1 of the paper (§5.3 (1), Figs 17-20): a sudden SAM-B at (10, 7) km, detected at 10 s.

    python examples/online_case1.py [--architecture joint|sequential]

Uses the offline plan of offline case 1 in runs/offline_case1/result.json when it
was planned for the current scenario file, otherwise plans it first with the hp
planner (``pyomo-ucav plan``, about 2 minutes); then runs the rolling horizon
(T = 15 s, l = 10 s, node range [3, 5]; one line per replanned window) and writes
the figures and result.json into runs/online_case1/.
"""

import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from models.ucav.online.run import run_example  # noqa: E402

if __name__ == "__main__":
    sys.exit(run_example("online_case1", __doc__.split("\n")[0]))
