"""Shared fixtures of the UCAV model tests: scenario paths and one coarse solve per case."""

from pathlib import Path

import pytest

from ..conftest import requires_cyipopt  # noqa: F401 (one definition, tests/conftest.py)

SCENARIOS = Path(__file__).resolve().parents[2] / "models" / "scenarios"


@pytest.fixture(scope="session")
def scenario_dir():
    return SCENARIOS


@pytest.fixture(scope="session")
def case1_coarse():
    """Offline case 1 solved once on a coarse mesh (8 intervals x 4 LGR points per phase)."""
    from models.ucav import run_scenario

    return run_scenario(SCENARIOS / "offline_case1.toml", intervals=8, degree=4)
