"""Offline case 1 solved on a coarse mesh (8 intervals x 4 LGR points per phase), checked two ways.

Tolerances: constraints at the nodes hold to 1e-6 (IPOPT tol 1e-6 on O(1)-scaled rows);
the independent re-check (`recheck.violations` defaults) allows 25 m of local
re-integration error, a quarter of the 100 m zone margin, so the flown path
keeps >= 75 m of it; bounds between nodes are reported, not asserted, except
for the states (they are the discretisation error the hp refinement reduces).
"""

import numpy as np
import pytest

from models.ucav import plot_all, relative_motion

from .conftest import requires_cyipopt

pytestmark = [requires_cyipopt, pytest.mark.solver]


def _nodes(sol, name, key):
    return np.concatenate([ph[key] for ph in sol["vehicles"][name]])


def test_reaches_optimal_termination_quickly(case1_coarse):
    s = case1_coarse.summary
    assert s.optimal, s.message
    assert s.iterations <= 200  # 45-70 observed on meshes from 4x4 to 12x6


def test_objective_terms_add_up(case1_coarse):
    scn, obj = case1_coarse.scenario, case1_coarse.solution["objective"]
    assert obj["J"] == pytest.approx(sum(obj["weighted"].values()) + obj["smoothing_weighted"], rel=1e-9)
    assert obj["J_paper"] == pytest.approx(100.0 * sum(obj["weighted"].values()), rel=1e-9)  # T_ref = 100 s
    lo, hi = scn.mission.final_time_s
    assert lo <= obj["terms"]["time"] <= hi
    assert obj["terms"]["collision"] < 1e-3  # members stay well beyond R_safe + 3 w


def test_every_zone_avoided_at_the_nodes(case1_coarse):
    scn, sol = case1_coarse.scenario, case1_coarse.solution
    margin = scn.threat_model.zone_margin_km
    for name in scn.vehicle_names:
        x, y, z = (_nodes(sol, name, k) for k in "xyz")
        for t in scn.threats:
            d = np.sqrt((x - t.position_km[0]) ** 2 + (y - t.position_km[1]) ** 2 + z**2)
            assert d.min() >= scn.threat_types[t.type].zone_radius_km + margin - 1e-6, (name, t.name)


def test_separation_kept_at_the_nodes(case1_coarse):
    scn, sol = case1_coarse.scenario, case1_coarse.solution
    d = np.sqrt(sum((_nodes(sol, "leader", k) - _nodes(sol, "follower", k)) ** 2 for k in "xyz"))
    assert d.min() >= scn.formation.safe_distance_km - 1e-6


def test_weapon_release_with_mass_drop(case1_coarse):
    scn, sol = case1_coarse.scenario, case1_coarse.solution
    (rel,) = sol["releases"]
    assert rel["vehicle"] == "leader" and rel["target"] == "target-1"
    assert rel["mass_before_kg"] - rel["mass_after_kg"] == pytest.approx(300.0, abs=1e-6)  # paper Table 2
    assert rel["time"] == pytest.approx(sol["phases"][0]["tf"])
    r_lo, r_hi = scn.weapon.range_km
    assert r_lo - 1e-6 <= rel["range_km"] <= r_hi + 1e-6
    # the follower's mass is continuous across the release boundary
    f1, f2 = sol["vehicles"]["follower"]
    assert f1["m"][-1] == pytest.approx(f2["m"][0], abs=1e-9)
    # fuel burns: mass decreases monotonically inside each phase
    for ph in sol["vehicles"]["leader"]:
        assert np.all(np.diff(ph["m"]) <= 1e-9)


def test_passes_the_independent_recheck(case1_coarse):
    check = case1_coarse.check
    assert check.violations() == []
    w = check.worst()
    assert w["min_zone_clearance_km"] > 0.0 and w["min_separation_km"] > 0.7
    assert w["relative_motion_error_m"] < 1e-2  # eq (7) vs rotated position difference
    assert all(r["cone_margin_km"] >= -1e-6 for r in check.releases)
    # threat integral by the model's LGR quadrature vs a 400-point trapezoid of the re-integrated path
    assert check.objective["threat_recomputed"] == pytest.approx(check.objective["threat_model"], rel=0.05)


def test_relative_motion_output_is_the_separation(case1_coarse):
    sol, scn = case1_coarse.solution, case1_coarse.scenario
    phases = zip(sol["vehicles"]["leader"], sol["vehicles"]["follower"], relative_motion(sol, scn, "follower"))
    for ph_l, ph_w, rel in phases:
        d = np.linalg.norm(rel["r_d"], axis=0) / 1e3  # the norm does not depend on the frame
        np.testing.assert_allclose(rel["t"], ph_l["t"])
        direct = np.sqrt(sum((ph_l[k] - ph_w[k]) ** 2 for k in "xyz"))
        np.testing.assert_allclose(d, direct, rtol=1e-12)


def test_figures_are_written(case1_coarse, tmp_path):
    paths = plot_all(case1_coarse.solution, case1_coarse.scenario, tmp_path)
    assert [p.name for p in paths] == ["trajectories.png", "controls.png", "states.png", "separation.png"]
    assert all(p.stat().st_size > 20_000 for p in paths)
