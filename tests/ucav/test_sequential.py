"""Sequential planning (paper section 2): tracks as data, R_safe kept to them, the command line."""

import json

import numpy as np
import pyomo.environ as pyo
import pytest

from models.ucav import load_scenario
from models.ucav.escort import Escort, Track
from models.ucav.protocol import plan_spec
from models.ucav.sequential import _planned_positions, AgentPlan, SequentialPlan
from models.ucav.solution import extract
from pyomo_ucav import cli
from pyomo_ucav.plan import run_plan

from .conftest import SCENARIOS, requires_cyipopt


def test_track_fits_and_evaluates_the_same_in_numpy_and_pyomo():
    t = np.linspace(0.0, 100.0, 801)
    xyz = np.column_stack([0.3 * t, 10.0 * np.sin(t / 17.0), 2.0 + 0.001 * (t - 40.0) ** 2 / 10])
    track = Track.fit("a", t, xyz)
    assert track.fit_error_km <= 1e-3
    np.testing.assert_allclose(np.column_stack(track.position(t)), xyz, atol=track.fit_error_km)
    m = pyo.ConcreteModel()
    m.s = pyo.Var(initialize=37.25)
    expr = track.position(m.s)
    assert [pyo.value(e) for e in expr] == pytest.approx([float(v) for v in track.position(37.25)], abs=1e-12)
    with pytest.raises(ValueError, match="cannot be fitted"):
        Track.fit("noise", t, np.random.default_rng(0).normal(size=(t.size, 3)))


def test_for_members_keeps_the_phases_of_the_members_own_releases():
    scn = load_scenario(SCENARIOS / "offline_case2.toml")  # joint: [8, 2, 8] over 3 phases
    assert scn.intervals_per_phase() == [8, 2, 8]
    lead, follow = scn.for_members(["leader"]), scn.for_members(["follower"])
    assert lead.vehicle_names == ["leader"] and lead.intervals_per_phase() == [8, 10]
    assert follow.vehicle_names == ["follower"] and follow.intervals_per_phase() == [10, 8]
    with pytest.raises(ValueError, match="no vehicle"):
        scn.for_members(["wingman"])


@requires_cyipopt
def test_follower_keeps_r_safe_to_a_track_on_its_own_path():
    """An aircraft parked (as a track) where the follower's unconstrained plan passes at
    mid-mission: with the track as data the follower's planned path keeps R_safe from it
    on a fine grid, between the nodes too; without it the plan went through it."""
    scn = load_scenario(SCENARIOS / "offline_case1.toml").for_members(["follower"])
    settings = dict(max_iterations=3, tol=1e-3)
    free = run_plan(plan_spec(scn), verbose=False, **settings)
    assert free.result.ok
    sol = extract(free.model, scn)
    free_plan = AgentPlan("follower", scn, free, sol, 0.0)
    t_mid = 0.5 * sol["phases"][-1]["tf"]
    where = _planned_positions(free_plan, np.array([t_mid]))[0]
    t = np.linspace(0.0, sol["phases"][-1]["tf"] + 40.0, 400)
    parked = Track.fit("parked", t, np.tile(where, (t.size, 1)))
    hp = run_plan(plan_spec(scn, Escort((parked,))), verbose=False, **settings)
    assert hp.result.ok
    flown = AgentPlan("follower", scn, hp, extract(hp.model, scn), 0.0, Escort((parked,)))
    grid = np.arange(0.0, flown.solution["phases"][-1]["tf"], 0.02)
    d = np.linalg.norm(_planned_positions(flown, grid) - where, axis=1)
    r_safe = scn.formation.safe_distance_km
    assert d.min() >= r_safe - 5e-3  # at the nodes exactly; between them within 5 m
    d_free = np.linalg.norm(_planned_positions(free_plan, grid[grid <= sol["phases"][-1]["tf"]]) - where, axis=1)
    assert d_free.min() < 0.01  # the unconstrained plan flew through it (grid step 0.02 s: 6 m)
    assert SequentialPlan([flown]).ok


@requires_cyipopt
def test_sequential_command_line_offline_case1(tmp_path):
    out = tmp_path / "seq"
    assert (
        cli.main(
            [
                "plan",
                str(SCENARIOS / "offline_case1.toml"),
                "--architecture",
                "sequential",
                "--out",
                str(out),
                "--quiet",
            ]
        )
        == 0
    )
    doc = json.loads((out / "result.json").read_text())
    model = doc["model"]
    assert doc["architecture"] == "sequential" and model["order"] == ["leader", "follower"]
    lead, follow = model["agents"]
    assert lead["against"] == [] and follow["against"] == ["leader"]
    assert follow["track_fit_error_km"]["leader"] <= 5e-3
    for agent in model["agents"]:
        assert agent["hp_reason"] == "converged" and agent["mesh_tolerance_met"]
        assert agent["recheck"]["violations"] == []  # the independent re-check of each plan
    pair = model["separation"]["leader/follower"]
    r_safe = 0.7  # offline_case1.toml [formation] safe_distance_km
    assert pair["planned_min_km"] >= r_safe and pair["flown_min_km"] >= r_safe
    assert model["worst_separation_margin_km"] >= 0.0
    assert (out / "sequential_separation.png").exists() and (out / "follower_trajectories.png").exists()
    assert not (out / "follower_separation.png").exists()  # one aircraft has no pair to plot
    # the formation's terms: the follower arrives last, both agents' threat terms add up
    assert model["terms"]["time"] == pytest.approx(
        max(a["solution"]["objective"]["terms"]["time"] for a in model["agents"])
    )
    assert model["terms"]["threat"] == pytest.approx(
        sum(a["solution"]["objective"]["terms"]["threat"] for a in model["agents"])
    )
    # the joint problem has more freedom: its optimum is never worse (paper section 2's price)
    joint = tmp_path / "joint"
    assert cli.main(["plan", str(SCENARIOS / "offline_case1.toml"), "--out", str(joint), "--quiet"]) == 0
    j = json.loads((joint / "result.json").read_text())
    assert j["architecture"] == "joint" and j["mesh_tolerance_met"]
    assert j["objective"] <= model["objective"]
    assert model["objective"] - j["objective"] < 0.02 * j["objective"]  # by about 0.5 % (README)
