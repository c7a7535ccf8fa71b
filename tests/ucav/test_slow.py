"""Full offline cases on the scenarios' own meshes, and the hp-adaptive planner (``make study``)."""

import numpy as np
import pytest

from models.ucav import load_scenario, plan_spec, report, run_scenario

from .conftest import requires_cyipopt

pytestmark = [requires_cyipopt, pytest.mark.solver, pytest.mark.slow]


def test_case2_two_releases(scenario_dir):
    # on this fixed mesh the throttle polynomial of a phase's last interval went to -0.099 at
    # the phase's (non-collocated) end until the UCAV model bounded it there (end_bounds)
    res = run_scenario(scenario_dir / "offline_case2.toml")
    assert res.summary.optimal and res.check.violations() == []
    rel = res.solution["releases"]
    assert [r["vehicle"] for r in rel] == ["leader", "follower"]  # a-priori order (ref §4)
    assert rel[1]["time"] - rel[0]["time"] >= res.scenario.mission.min_event_gap_s - 1e-9
    assert all(r["mass_before_kg"] - r["mass_after_kg"] == pytest.approx(300.0) for r in rel)


def test_formation3_on_its_own_mesh(scenario_dir):
    res = run_scenario(scenario_dir / "formation3.toml")
    assert res.summary.optimal
    assert res.check.worst()["min_separation_km"] >= 0.7 and res.check.worst()["min_zone_clearance_km"] > 0


def test_hp_planner_converges_on_case1(scenario_dir, tmp_path):
    pytest.importorskip("pyomo_ucav")
    from pyomo_ucav.plan import run_plan

    scn = load_scenario(scenario_dir / "offline_case1.toml")
    hp = run_plan(plan_spec(scn), verbose=False)
    assert hp.result.ok and hp.converged
    fixed = run_scenario(scn, check=False)
    assert hp.objective == pytest.approx(fixed.summary.objective, rel=1e-3)
    part = report(hp, scn, tmp_path)
    assert part["recheck"]["violations"] == [] and len(part["figures"]) == 4
    assert np.isfinite(part["solution"]["objective"]["J"])
