"""The repository stands alone: nothing it runs reads outside it (issue 13).

The tracked files are copied into an empty directory (nothing beside the copy,
no reading material next to it), and the tests that read data files run there.
"""

import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]

#: the tests that read data tables, and the min-time-climb model that loads them
DATA_TESTS = ["tests/ucav/test_vehicle.py", "tests/models/test_benchmark_fits.py"]


def _tracked_files():
    try:
        out = subprocess.run(["git", "ls-files", "-z"], cwd=ROOT, capture_output=True, check=True).stdout
    except (OSError, subprocess.CalledProcessError):
        pytest.skip("not a git checkout")
    return [f for f in out.decode().split("\0") if f]


def test_data_tests_pass_in_a_copy_with_nothing_beside_it(tmp_path):
    clone = tmp_path / "alone" / "repo"
    for name in _tracked_files():
        src = ROOT / name
        if src.is_file():
            dst = clone / name
            dst.parent.mkdir(parents=True, exist_ok=True)
            shutil.copy2(src, dst)
    assert list(clone.parent.iterdir()) == [clone]  # nothing beside the copy
    env = {k: v for k, v in os.environ.items() if k != "PYTHONPATH"}
    env["PYTHONPATH"] = str(clone)
    proc = subprocess.run(
        [sys.executable, "-m", "pytest", "-q", "-p", "no:cacheprovider", "-rs", *DATA_TESTS],
        cwd=clone,
        env=env,
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert proc.returncode == 0, proc.stdout[-3000:] + proc.stderr[-2000:]
    assert "skipped" not in proc.stdout.splitlines()[-1], proc.stdout[-2000:]
