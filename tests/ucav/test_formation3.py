"""A three-aircraft formation solves: separation, collision and timing run over every pair / member."""

import numpy as np
import pytest

from models.ucav import run_scenario

from .conftest import requires_cyipopt

pytestmark = [requires_cyipopt, pytest.mark.solver]


@pytest.fixture(scope="module")
def formation3(scenario_dir):
    # 4 intervals x 4 points per phase (~100 IPOPT iterations); the scenario's own mesh is in test_slow
    return run_scenario(scenario_dir / "formation3.toml", intervals=4, degree=4, check=False)


def test_three_aircraft_solve(formation3):
    s, sol, scn = formation3.summary, formation3.solution, formation3.scenario
    assert s.optimal, s.message
    assert sol["objective"]["terms"]["time"] < 130.0  # the direct basin (118 s), not a detour
    names = scn.vehicle_names
    for k, a in enumerate(names):
        for b in names[k + 1 :]:
            d = np.sqrt(
                sum(
                    (
                        np.concatenate([p[c] for p in sol["vehicles"][a]])
                        - np.concatenate([p[c] for p in sol["vehicles"][b]])
                    )
                    ** 2
                    for c in "xyz"
                )
            )
            assert d.min() >= scn.formation.safe_distance_km - 1e-6, (a, b)
    assert [(r["vehicle"], round(r["mass_before_kg"] - r["mass_after_kg"], 6)) for r in sol["releases"]] == [
        ("leader", 300.0),
        ("follower-2", 300.0),
    ]
    assert sol["releases"][0]["time"] <= sol["releases"][1]["time"]
