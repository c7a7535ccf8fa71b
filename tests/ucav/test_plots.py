"""The figures use matplotlib's object API: importing the package leaves matplotlib's backend alone.

(Pyomo's own deferred-import hook imports ``matplotlib.pyplot`` once matplotlib is
imported; our code neither imports pyplot nor selects a backend.)
"""

import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]


def test_importing_the_model_keeps_the_users_backend():
    code = (
        "import matplotlib; before = matplotlib.get_backend(); "
        "import models.ucav, models.ucav.online, pyomo_ucav.driver; "
        "print(before, matplotlib.get_backend())"
    )
    proc = subprocess.run(
        [sys.executable, "-c", code],
        cwd=ROOT,
        capture_output=True,
        text=True,
        timeout=120,
        env={"PYTHONPATH": str(ROOT), "MPLBACKEND": "svg", "PATH": "/usr/bin:/bin"},
    )
    assert proc.returncode == 0, proc.stderr[-2000:]
    assert proc.stdout.split() == ["svg", "svg"]


def test_library_code_uses_no_pyplot():
    for folder in ("pyomo_ucav", "models/ucav"):
        for path in (ROOT / folder).glob("*.py"):
            text = path.read_text()
            assert "import matplotlib.pyplot" not in text and "matplotlib.use(" not in text, path
