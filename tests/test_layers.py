"""The layers hold: import-linter's contracts (setup.cfg) and ruff's error rules pass on the tree."""
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
BIN = Path(sys.executable).parent


def run(args):
    return subprocess.run(args, cwd=ROOT, capture_output=True, text=True, timeout=300)


def test_import_contracts_are_kept():
    """The engine never imports the models; numerics and refinement import no Pyomo; engine layers."""
    proc = run([str(BIN / "lint-imports")])
    assert proc.returncode == 0, proc.stdout[-3000:] + proc.stderr[-2000:]
    assert "3 kept, 0 broken" in proc.stdout


def test_ruff_finds_no_errors():
    """Pyflakes-class errors (unused or undefined names) and syntax errors, everywhere."""
    proc = run([sys.executable, "-m", "ruff", "check", "--select", "F,E9", "--output-format", "concise",
                "pyomo_ucav", "models", "tests", "bench", "examples", "scripts"])
    assert proc.returncode == 0, proc.stdout[-3000:]
