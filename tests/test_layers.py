"""The layers hold: import-linter's contracts (setup.cfg), ruff's lint and format and mypy's types (pyproject.toml) pass on the tree."""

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


SOURCES = ["pyomo_ucav", "models", "tests", "bench", "examples", "scripts"]


def test_ruff_finds_no_errors():
    """Pyflakes-class errors (unused or undefined names) and syntax errors, everywhere
    (the rules are pyproject.toml's ``[tool.ruff.lint]``)."""
    proc = run([sys.executable, "-m", "ruff", "check", "--output-format", "concise", *SOURCES])
    assert proc.returncode == 0, proc.stdout[-3000:]


def test_ruff_format_is_kept():
    """Every source file is as ``ruff format`` writes it (pyproject.toml's ``[tool.ruff]``)."""
    proc = run([sys.executable, "-m", "ruff", "format", "--check", *SOURCES])
    assert proc.returncode == 0, proc.stdout[-3000:] + proc.stderr[-2000:]


def test_the_engine_type_checks():
    """mypy finds no type error in the engine (pyproject.toml's ``[tool.mypy]``: ``pyomo_ucav``)."""
    proc = run([sys.executable, "-m", "mypy", "--no-error-summary"])
    assert proc.returncode == 0, proc.stdout[-3000:] + proc.stderr[-2000:]
