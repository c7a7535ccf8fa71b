"""Online replanning (paper §4.1, §5.3): region eqs 13-15, trigger, window solves, online cases 1 and 2.

Fast tests use a synthetic plan (two members in straight, level, trimmed flight)
so that the trigger, the region and one real rolling-horizon run (two window
NLPs) take seconds.  The full online cases start from the offline case-1 plan on
a coarse mesh (the session fixture ``case1_coarse``) and are marked slow.

Wall times are reported (printed and in the result), never asserted: the
tests assert the solver status and the engine's acceptance.  The synthetic run
uses a generous budget so that a loaded machine does not turn "late" into a
failure; the scenario files use the paper's l = 10 s.
"""

import json
import math

import numpy as np
import pytest
from scipy.optimize import fsolve

import pyomo_ucav as pu

from models.ucav import ScenarioError, load_scenario, scenario_from_dict, vehicle
from models.ucav.mathops import NUMPY
from models.ucav.flycheck import POINTS_PER_INTERVAL, check_grid, fly_check
from models.ucav.online import (
    OnlinePlanner,
    OnlineScenario,
    PiecewiseTrajectory,
    check_online,
    load_online,
    mission_end_time,
    plan_releases,
    replanning_region,
    run_online,
)
from models.ucav.variables import STATES, si_scale

from .conftest import SCENARIOS, requires_cyipopt

SPEED_KM_S = 0.3
ALTITUDE_KM = 3.0
LANES_KM = {"leader": 3.0, "follower": 0.0}  # y of each member's straight track


# ----------------------------------------------------------------------------- a synthetic plan
def synthetic_base():
    """Offline case 1 without threats and attacks; members start level on parallel northbound tracks."""
    doc = load_scenario(SCENARIOS / "offline_case1.toml").model_dump(mode="json")
    doc["threats"] = []
    for v in doc["vehicles"]:
        y = LANES_KM[v["name"]]
        v.update(target=None, release_time_s=None)
        v["start"].update(x_km=0.0, y_km=y, z_km=ALTITUDE_KM, v_m_s=1e3 * SPEED_KM_S, gamma_deg=0.0, psi_deg=0.0)
        v["withdrawal"].update(x_km=18.0, y_km=y, z_km=ALTITUDE_KM)
    return scenario_from_dict(doc, "synthetic")


def trim(base, mass_t):
    """alpha, delta of straight level flight at SPEED_KM_S and ALTITUDE_KM (v_dot = gamma_dot = 0)."""
    params = base.vehicle_params()

    def residual(u):
        s = {
            "x": 0.0,
            "y": 0.0,
            "z": 1e3 * ALTITUDE_KM,
            "v": 1e3 * SPEED_KM_S,
            "gamma": 0.0,
            "psi": 0.0,
            "m": 1e3 * mass_t,
            "alpha": u[0],
            "beta": 0.0,
            "mu": 0.0,
        }
        c = {"alpha_dot": 0.0, "beta_dot": 0.0, "mu_dot": 0.0, "delta": u[1]}
        r = vehicle.state_rates(s, c, vehicle.forces(s, u[1], params, NUMPY), params, (0, 0, 0), (0, 0, 0), NUMPY)
        return [r["v"], r["gamma"]]

    return fsolve(residual, [0.05, 0.5])


def straight_level_solution(base, duration=70.0):
    """An extracted-solution-like dict of steady straight level flight (positions linear in time)
    on the LGR nodes of 7 intervals of degree 4."""
    grid = pu.Mesh.uniform(7, 4).grid(0.0, duration)
    t, breaks = grid.points, grid.breaks
    colloc = np.ones_like(t, bool)
    colloc[-1] = False
    vehicles = {}
    for v in base.vehicles:
        m = v.start.m_kg / 1e3
        alpha, delta = trim(base, m)
        ph = {
            "t": t,
            "collocated": colloc,
            "breaks": breaks,
            "x": SPEED_KM_S * t,
            "y": np.full_like(t, LANES_KM[v.name]),
            "z": np.full_like(t, ALTITUDE_KM),
            "v": np.full_like(t, SPEED_KM_S),
            "gamma": 0 * t,
            "psi": 0 * t,
            "m": np.full_like(t, m),
            "alpha": np.full_like(t, alpha),
            "beta": 0 * t,
            "mu": 0 * t,
            "alpha_dot": 0 * t,
            "beta_dot": 0 * t,
            "mu_dot": 0 * t,
            "delta": np.full_like(t, delta),
        }
        vehicles[v.name] = [ph]
    return {"vehicles": vehicles, "phases": [{"index": 1, "t0": 0.0, "tf": duration}], "releases": []}


def synthetic_spec(base, popup_km=(9.0, 0.0), window=None, region=None, **events):
    spec = OnlineScenario.model_validate(
        {
            "title": "synthetic",
            "offline": "(synthetic)",
            "horizon": {"budget_s": 120.0},  # generous: wall time is reported, not asserted
            "region": {"standoff_km": 1.5, "compute_time_s": 5.0, "rejoin_room_s": 5.0, **(region or {})},
            **({"window": window} if window else {}),
            "events": [
                {
                    "time_s": 5.0,
                    "threats": [{"name": "popup", "type": "SAM-B", "position_km": list(popup_km)}],
                    **events,
                }
            ],
        }
    )
    check_online(spec, base, "synthetic")
    return spec


@pytest.fixture(scope="module")
def synthetic():
    base = synthetic_base()
    return base, straight_level_solution(base)


def planner_for(base, sol, spec):
    return OnlinePlanner(spec, base, PiecewiseTrajectory(sol, {t.name: t.position_km for t in base.targets}))


# ----------------------------------------------------------------------------- flying a plan
def test_check_grid_covers_every_interval_and_its_last_instant():
    t = check_grid(0.0, 10.0, dt=0.5, interval_times=[0.0, 0.3, 0.35, 4.0, 10.0, 12.0])
    assert t[0] == 0.0 and t[-1] < 10.0 and np.all(np.diff(t) > 0)
    assert set(np.round(np.arange(0.0, 10.0, 0.5), 9)) <= set(np.round(t, 9))  # the regular grid
    short = t[(t >= 0.3) & (t < 0.35)]
    assert short.size >= POINTS_PER_INTERVAL and short.max() > 0.35 - 1e-6  # a 0.05 s interval, densely
    for end in (0.3, 0.35, 4.0):
        assert np.any((t < end) & (t > end - 1e-5)), end  # just before every interval's end
    assert np.array_equal(check_grid(0.0, 10.0, 0.5), np.append(np.arange(0.0, 10.0, 0.5), 10.0 - 1e-5))


def _one_phase(controls_at_nodes):
    """A one-member, one-interval solution of degree 3 whose alpha_dot takes the given node values."""
    tau = np.array([-1.0, -0.2898979485566356, 0.6898979485566357])  # LGR, N = 3
    t = np.append(5.0 * (tau + 1.0), 10.0)
    ph = {"t": t, "collocated": np.array([True, True, True, False]), "breaks": np.array([0.0, 10.0])}
    for s in STATES:
        ph[s] = np.linspace(0.0, 1.0, 4)
    for c in ("alpha_dot", "beta_dot", "mu_dot", "delta"):
        ph[c] = np.append(controls_at_nodes, np.nan) if c == "alpha_dot" else np.full(4, 0.5)
    return {"vehicles": {"leader": [ph]}, "phases": [{"index": 1, "t0": 0.0, "tf": 10.0}], "releases": []}


def test_flown_controls_never_pass_their_node_values():
    """The node values 0, 1, 1 of a degree-3 interval: its polynomial rises past 1 between the
    last two nodes and goes on rising to the interval's end; PCHIP does not."""
    sol = _one_phase([0.0, 1.0, 1.0])
    tt = np.linspace(0.0, 10.0, 2001)
    flown = PiecewiseTrajectory(sol, {})(tt)["leader.alpha_dot"]
    poly = PiecewiseTrajectory(sol, {}, controls="polynomial")(tt)["leader.alpha_dot"]
    assert poly.max() > 1.05  # what the fly check found in a window: the overshoot is real
    assert flown.min() >= -1e-12 and flown.max() <= 1.0 + 1e-12
    nodes = sol["vehicles"]["leader"][0]["t"][:3]
    np.testing.assert_allclose(PiecewiseTrajectory(sol, {})(nodes)["leader.alpha_dot"], [0.0, 1.0, 1.0], atol=1e-12)
    with pytest.raises(ValueError, match="controls must be one of"):
        PiecewiseTrajectory(sol, {}, controls="spline")


# ----------------------------------------------------------------------------- eqs 13-15
class _Descending:
    """A plan whose follower drops below the safe height after ``t_a`` (as a member that has
    withdrawn and waits on its last flight path)."""

    def __init__(self, plan, t_a):
        self.plan, self.t_a = plan, t_a

    def __call__(self, t):
        out = self.plan(t)
        late = np.atleast_1d(t) > self.t_a
        out["follower.z"] = np.where(late, -0.5, out["follower.z"])
        return out


def test_a_members_bounds_are_checked_to_its_own_end(synthetic):
    """`fly_check(ends=)`: the follower's excess after its end is not its plan's; the leader's
    bounds, and zones and separation for both, are still checked to t1."""
    base, sol = synthetic
    plan = _Descending(PiecewiseTrajectory(sol, {}), 40.0)
    whole = fly_check(plan, base, 0.0, 60.0, integrate=False)
    assert any(f.startswith("z exceeded") and "follower" in f for f in whole.limit_failures)
    own = fly_check(plan, base, 0.0, 60.0, integrate=False, ends={"follower": 40.0})
    assert own.limit_failures == [] and own.excess["z"] == 0.0
    early = fly_check(plan, base, 0.0, 60.0, integrate=False, ends={"follower": 41.0})
    assert any("follower" in f for f in early.limit_failures)  # 40-41 s is still its plan
    assert own.min_separation_km == whole.min_separation_km  # separation: to t1 for both


def test_region_eqs_13_to_15_on_a_straight_path():
    # a path along x at 0.3 km/s and 3 km altitude; the threat T_d on the ground at (9, 0) km
    t = np.arange(0.0, 100.25, 0.25)
    xyz = np.column_stack([0.3 * t, 0 * t, 3.0 + 0 * t])
    r = replanning_region(t, xyz, (9.0, 0.0, 0.0), r_d=2.0, delta_r=1.0, tau0=10.0)
    assert r.d_i == pytest.approx(6.0) and r.d_i > 2 * 2.0 + 1.0  # eq (13)
    assert r.T_d == pytest.approx(9.0) and r.t_Td == pytest.approx(30.0)  # closest point (9, 0, 3)
    # eq (14): x0 + v0 tau0 = 3 km <= T_d - d_i/2 = 6 km, so S_0 = 6 km (t = 20 s); eq (15): S_f = 12 km
    assert r.branch == "T_d - d_i/2"
    assert (r.S_0, r.S_f) == pytest.approx((6.0, 12.0))
    assert (r.t_start, r.t_end) == pytest.approx((20.0, 40.0))
    # a longer computing time: x0 + v0 tau0 = 7.5 km > 6 km, the region starts there
    r = replanning_region(t, xyz, (9.0, 0.0, 0.0), r_d=2.0, delta_r=1.0, tau0=25.0)
    assert r.branch == "x_0 + v_0 tau_0"
    assert (r.S_0, r.S_f, r.t_start, r.t_end) == pytest.approx((7.5, 13.5, 25.0, 45.0))
    # measured from the current position: the same times when the plan is sampled from t = 5 s
    k = t >= 5.0
    r = replanning_region(t[k], xyz[k], (9.0, 0.0, 0.0), r_d=2.0, delta_r=1.0, tau0=10.0)
    assert (r.T_d, r.t_start, r.t_end) == pytest.approx((7.5, 20.0, 40.0))


# ----------------------------------------------------------------------------- trigger
def test_trigger_fires_for_a_threat_on_the_path_and_not_for_one_far_away(synthetic):
    base, sol = synthetic
    pl = planner_for(base, sol, synthetic_spec(base))
    assert pl.trigger(4.0, pl.plan) is None  # not yet detected
    ev = pl.trigger(5.0, pl.plan)
    assert ev is not None and [(c.kind, c.vehicle, c.name) for c in ev.causes] == [("threat", "follower", "popup")]
    c = ev.causes[0]
    assert c.distance_km == pytest.approx(ALTITUDE_KM, abs=1e-6)  # straight over the site
    assert c.required_km == pytest.approx(2.0 + 1.5)  # SAM-B zone + standoff
    assert c.t_closest == pytest.approx(30.0)
    # the region: eqs 13-15 from t = 5 s (d_i = 7 km: 18.33 to 41.67 s), then ours: the plan is within
    # the enforced 3.6 km while |x - 9| < 1.99 km (23.4 to 36.6 s) and rejoin_room_s = 5 s
    t_s, t_e = pl.region(ev, 5.0, pl.plan)
    assert t_s == pytest.approx(5.0 + (7.5 - 3.5) / SPEED_KM_S, abs=1e-6)
    assert t_e == pytest.approx(5.0 + (7.5 + 3.5) / SPEED_KM_S, abs=1e-6)
    part = pl.regions[-1]["parts"][0]
    assert part["eqs_13_15"]["branch"] == "T_d - d_i/2" and part["eqs_13_15"]["d_i"] == pytest.approx(7.0)
    assert pl.regions[-1]["no_room"] is False
    # the same event found too late: a region would start after the mission's end; it is said so
    end = pl.plan.end
    t_s, t_e = pl.region(ev, end - 1.0, pl.plan)
    assert t_s >= t_e and pl.regions[-1]["no_room"] is True

    far = planner_for(base, sol, synthetic_spec(base, popup_km=(9.0, 40.0)))
    assert all(far.trigger(t, far.plan) is None for t in np.arange(0.0, 70.0, 1.0))


def test_trigger_fires_when_a_target_moves_or_is_assigned(synthetic):
    base, sol = synthetic
    spec = synthetic_spec(
        base,
        popup_km=(9.0, 40.0),
        targets=[{"name": "target-1", "position_km": [20.0, 1.0, 0.0]}],
        assign={"follower": "target-1"},
    )
    pl = planner_for(base, sol, spec)
    ev = pl.trigger(5.0, pl.plan)
    assert [(c.kind, c.vehicle, c.name) for c in ev.causes] == [("target", "follower", "target-1")]
    assert ev.situation.assignments["follower"].position_km == (20.0, 1.0, 0.0)


def test_online_files_load_and_errors_name_file_and_field(tmp_path):
    for case in (1, 2):
        spec, base = load_online(SCENARIOS / f"online_case{case}.toml")
        assert (spec.horizon.horizon_s, spec.horizon.execution_s, tuple(spec.window.node_range)) == (15.0, 10.0, (3, 5))
    bad = tmp_path / "bad.toml"
    text = (
        (SCENARIOS / "online_case1.toml")
        .read_text()
        .replace('offline = "offline_case1.toml"', f'offline = "{SCENARIOS / "offline_case1.toml"}"')
    )
    cases = [  # (what is written instead, what the one-line error says)
        (("horizon_s = 15.0", "horizon_s = -1.0"), r"horizon\.horizon_s: value -1\.0 is out of range"),
        (("[window]", "[window]\nnodes = 4"), r"window\.nodes: unknown key 'nodes'"),
        (("[window]", "[window]\nprogress_ratio = 1.5"), r"window\.progress_ratio: value 1\.5 is out of range"),
        (("[window]", "[window]\nfinal_length = [2.0, 1.5]"), r"window\.final_length: .*lower fraction <= upper"),
        (("[region]", "[region]\nfinal_within_s = -1.0"), r"region\.final_within_s: value -1\.0 is out of range"),
        (('type = "SAM-B"', 'type = "SAM-Z"'), r"events\[0\]\.threats\[0\]\.type: unknown threat type 'SAM-Z'"),
    ]
    for (old, new), message in cases:
        bad.write_text(text.replace(old, new))
        with pytest.raises(ScenarioError, match=r"bad\.toml: " + message):
            load_online(bad)


# ----------------------------------------------------------------------------- executed-trajectory checks
def _fine(plan, t0, t1, dt=0.02):
    t = np.append(np.arange(t0, t1, dt), t1)
    return t, plan(t)


def _distance(vals, v, centre):
    return np.sqrt((vals[f"{v}.x"] - centre[0]) ** 2 + (vals[f"{v}.y"] - centre[1]) ** 2 + vals[f"{v}.z"] ** 2)


def assert_windows_continuous(plan, records, tol_m=1e-3):
    """At every accepted window start the executed trajectory does not jump (every state)."""
    for r in records:
        if not r.accepted:
            continue
        a, b = plan(np.array([r.t0 - 1e-7])), plan(np.array([r.t0]))
        for k in a:
            name = k.rsplit(".", 1)[1]
            if name in STATES:
                assert abs(a[k][0] - b[k][0]) * si_scale(name) < (tol_m if name in "xyz" else 1e-3), (r.t0, k)


@requires_cyipopt
@pytest.mark.solver
def test_rolling_horizon_replans_around_a_popup(synthetic, capsys):
    """Two real window solves: detour around the sudden threat, rejoin the plan's path."""
    base, sol = synthetic
    pl = planner_for(base, sol, synthetic_spec(base))
    res = pl.run(verbose=True)
    printed = capsys.readouterr().out
    windows = [x for r in res.records for x in (r.t0, r.t1, r.executed_until)]
    assert windows == pytest.approx([18.333, 33.333, 28.333, 28.333, 41.667, 41.667], abs=1e-3)  # T = 15, l = 10 s
    assert all(r.accepted and r.status in ("optimal", "acceptable") for r in res.records), printed
    assert len(res.events) == 1 and "replan@18.3" in pl.plan.label_at(25.0)
    t, vals = _fine(pl.plan, 5.0, 60.0)
    popup = (9.0, 0.0)
    for v in ("leader", "follower"):
        assert _distance(vals, v, popup).min() >= 2.0 + 1.5 - 1e-3, v  # zone + standoff, on a fine grid
    sep = np.sqrt(sum((vals[f"leader.{k}"] - vals[f"follower.{k}"]) ** 2 for k in "xyz"))
    assert sep.min() >= base.formation.safe_distance_km
    assert_windows_continuous(pl.plan, res.records)
    for w in pl.windows:  # every used window flew: its controls through eqs 1-2 stay on its path
        assert w["fly_check"]["ok"] and max(w["fly_check"]["position_departure_m"].values()) < 25.0
    fly = fly_check(pl.plan, base, pl.plan.start, mission_end_time(pl.plan), integrate=False)
    assert fly.failures == [], fly.failures  # bounds and the specified envelope between the nodes
    # at the region's end: back on the plan's path (positions equal, the other states close)
    t_e = res.records[-1].t1
    a, b = pl.plan(np.array([t_e - 1e-7])), pl.plan(np.array([t_e]))
    assert "shifted" in pl.plan.label_at(t_e)
    for v in ("leader", "follower"):
        assert 1e3 * math.dist([a[f"{v}.{k}"][0] for k in "xyz"], [b[f"{v}.{k}"][0] for k in "xyz"]) < 1.0
        assert abs(np.degrees(a[f"{v}.psi"][0] - b[f"{v}.psi"][0])) < 1.0
    print("window wall times [s]:", [round(r.wall_time, 2) for r in res.records])


@requires_cyipopt
@pytest.mark.solver
@pytest.mark.parametrize("architecture", ["joint", "sequential"])
def test_a_region_near_the_withdrawal_ends_with_a_final_window(synthetic, architecture):
    """A pop-up late in the mission: the region would end less than `region.final_within_s`
    before the withdrawal, so it runs to it, and its last window plans to the withdrawal
    points at a free time (the mission's end condition), instead of rejoining the plan's last
    seconds; with the rule off the same region ends on the plan again (its shifted tail).
    Sequential planning: the leader's final window, then the follower's against it, each
    arriving at its own free time and holding course after it."""
    from models.ucav.online import arrival_times

    base, sol = synthetic
    doc = base.model_dump(mode="json")
    for v in doc["vehicles"]:  # the straight plan's own end: SPEED_KM_S * 70 s north
        v["withdrawal"].update(x_km=SPEED_KM_S * 70.0)
    base = scenario_from_dict(doc, "synthetic")
    popup = (15.0, 0.0)

    def run(final_within_s):
        spec = synthetic_spec(
            base, popup_km=popup, region={"final_within_s": final_within_s}, window={"architecture": architecture}
        )
        pl = planner_for(base, sol, spec)
        return pl, pl.run(verbose=False)

    pl, res = run(15.0)
    (reg,) = pl.regions
    assert reg["final"] and reg["t_end"] == pytest.approx(70.0)  # the plan's arrival
    assert all(r.accepted for r in res.records), [r.reason for r in res.records]
    last = pl.windows[-1]
    assert last["final"] and not any(w["final"] for w in pl.windows[:-1])
    t_f = last["t_final"]
    assert t_f != pytest.approx(res.records[-1].t1, abs=1e-3)  # its length was free
    assert mission_end_time(pl.plan) == pytest.approx(t_f)  # the formation arrives at its end ...
    arrival = arrival_times(pl.plan)
    assert max(arrival.values()) == pytest.approx(t_f)
    if architecture == "joint":
        assert set(arrival.values()) == {t_f}
    for v in base.vehicles:  # ... each member at its withdrawal point
        at = pl.plan(np.array([arrival[v.name]]))
        wd = (v.withdrawal.x_km, v.withdrawal.y_km, v.withdrawal.z_km)
        assert 1e3 * math.dist([at[f"{v.name}.{k}"][0] for k in "xyz"], wd) < 1.0, v.name
    t, vals = _fine(pl.plan, 5.0, t_f)
    for v in ("leader", "follower"):
        assert _distance(vals, v, popup).min() >= 2.0 + 1.5 - 1e-3, v  # zone + standoff, on a fine grid
    sep = np.sqrt(sum((vals[f"leader.{k}"] - vals[f"follower.{k}"]) ** 2 for k in "xyz"))
    assert sep.min() >= base.formation.safe_distance_km
    assert_windows_continuous(pl.plan, res.records)
    fly = fly_check(pl.plan, base, pl.plan.start, t_f, integrate=False, ends=arrival)
    assert fly.failures == [], fly.failures  # bounds and the specified envelope between the nodes
    if architecture == "sequential":
        w = pl.windows[-1]
        assert list(w["agents"]) == ["leader", "follower"] and w["fly_check"]["ok"]
        return
    # the rule off: the region ends before the withdrawal and its last window rejoins the plan
    pl_off, res_off = run(None)
    (reg_off,) = pl_off.regions
    assert not reg_off["final"] and reg_off["t_end"] < 70.0 - 1e-6
    assert not any(w["final"] for w in pl_off.windows)
    assert all(r.accepted for r in res_off.records) and "shifted" in pl_off.plan.label_at(reg_off["t_end"])


@requires_cyipopt
@pytest.mark.solver
def test_sequential_windows_plan_the_leader_first_and_the_follower_against_it(synthetic):
    """Paper section 2 online: every window is the leader's problem, then the follower's with the
    leader's window plan as data; used only if both are and their union flies."""
    from models.ucav.escort import FIT_TOL_KM
    from pyomo_ucav.mission import MissionTrajectory

    base, sol = synthetic
    pl = planner_for(base, sol, synthetic_spec(base, window={"architecture": "sequential"}))
    res = pl.run(verbose=False)
    assert len(res.records) == 2 and all(r.accepted and r.status in ("optimal", "acceptable") for r in res.records), [
        r.reason for r in res.records
    ]
    r_safe = base.formation.safe_distance_km
    for r, w in zip(res.records, pl.windows):
        assert w["architecture"] == "sequential" and list(w["agents"]) == ["leader", "follower"]
        assert "against" not in w["agents"]["leader"] and w["agents"]["follower"]["against"] == ["leader"]
        assert w["agents"]["follower"]["track_fit_error_km"]["leader"] <= FIT_TOL_KM
        # ... against the leader's plan of this window: the polynomials sent to it are the ones flown
        sent = MissionTrajectory.from_dict(w["agents"]["follower"]["against_plans"]["leader"])
        tt = np.linspace(r.t0, r.t1 - 1e-6, 301)
        flown = w["trajectory"](tt)
        for k in ("x", "y", "z", "v", "psi"):
            np.testing.assert_allclose(sent.evaluate(f"{k}[leader]", tt), flown[f"leader.{k}"], atol=1e-9)
        assert w["fly_check"]["ok"] and w["solution"]["architecture"] == "sequential"
        # the follower's window plan keeps R_safe from the leader's, between the nodes too
        tt = np.linspace(r.t0, r.t1, 1501)
        plan = w["trajectory"](tt)
        sep = np.sqrt(sum((plan[f"leader.{k}"] - plan[f"follower.{k}"]) ** 2 for k in "xyz"))
        assert sep.min() >= r_safe
        # the window's J counts its length once (not once per agent)
        agents = w["objective"]["agents"]
        assert w["objective"]["J"] < agents["leader"]["J"] + agents["follower"]["J"]
        assert w["objective"]["terms"]["time"] == pytest.approx(r.t1 - r.t0, abs=1e-6)
    assert "replan@18.3" in pl.plan.label_at(25.0)
    t, vals = _fine(pl.plan, 5.0, 60.0)  # the executed plan: standoff and separation
    for v in ("leader", "follower"):
        assert _distance(vals, v, (9.0, 0.0)).min() >= 2.0 + 1.5 - 1e-3, v
    sep = np.sqrt(sum((vals[f"leader.{k}"] - vals[f"follower.{k}"]) ** 2 for k in "xyz"))
    assert sep.min() >= r_safe
    assert_windows_continuous(pl.plan, res.records)
    fly = fly_check(pl.plan, base, pl.plan.start, mission_end_time(pl.plan), integrate=False)
    assert fly.failures == [], fly.failures


@requires_cyipopt
@pytest.mark.solver
def test_a_target_withdrawn_during_a_region_is_not_attacked(synthetic):
    """An event during a region (a later entry of the events) ends that region when the plan
    violates it (`RollingHorizon`'s interrupt): the target the follower was replanned for is
    withdrawn before its release, and the windows from then on drop the release."""
    base, sol = synthetic
    doc = base.model_dump(mode="json")
    doc["targets"] = []
    base = scenario_from_dict(doc, "synthetic")
    spec = OnlineScenario.model_validate(
        {
            "title": "synthetic",
            "offline": "(synthetic)",
            "horizon": {"budget_s": 10.0},
            "region": {"standoff_km": 1.5, "compute_time_s": 5.0, "rejoin_room_s": 5.0},
            "events": [
                {
                    "time_s": 5.0,
                    "targets": [{"name": "t-b", "position_km": [19.5, -0.5, 0.0]}],
                    "assign": {"follower": "t-b"},
                },
                {"time_s": 30.0, "remove_targets": ["t-b"]},
            ],
        }
    )
    check_online(spec, base, "synthetic")
    pl = planner_for(base, sol, spec)
    res = pl.run(verbose=False)
    (t1, first), (t2, second) = res.events
    assert t1 == 5.0 and 30.0 <= t2 < 40.0  # seen when the region's second window was due
    assert [(c.kind, c.vehicle, c.name) for c in second.causes] == [("target", "follower", "t-b")]
    assert second.situation.assignments["follower"] is None and "t-b" not in second.situation.targets
    planned = [r for w in pl.windows for r in w.get("releases", [])]
    assert planned and planned[0]["target"] == "t-b"  # the first window flew towards it ...
    assert plan_releases(pl.plan) == []  # ... and nothing was released at it
    assert all(r.accepted for r in res.records), [r.reason for r in res.records]
    assert_windows_continuous(pl.plan, res.records)
    fly = fly_check(pl.plan, base, pl.plan.start, mission_end_time(pl.plan), integrate=False)
    assert fly.failures == [], fly.failures


def test_a_removed_target_must_be_known(synthetic):
    base, _ = synthetic
    with pytest.raises(ScenarioError, match=r"events\[0\]\.remove_targets\[0\]"):
        synthetic_spec(base, remove_targets=["nowhere"])


def test_an_event_either_assigns_or_allocates(synthetic):
    base, _ = synthetic
    with pytest.raises(ScenarioError, match=r"events\[0\]\.allocate"):
        synthetic_spec(base, allocate=True, assign={"leader": "target-1"})


@requires_cyipopt
@pytest.mark.solver
def test_new_targets_are_allocated_online_and_attacked(synthetic):
    """Paper section 2 online: two targets appear at 5 s; the general control agent assigns them
    (the minimum-cost assignment from the members' positions then) and each is attacked."""
    import itertools

    base, sol = synthetic
    doc = base.model_dump(mode="json")
    doc["targets"] = []  # only the two new ones are open
    base = scenario_from_dict(doc, "synthetic")
    new = {"t-b": (14.0, -0.5, 0.0), "t-a": (15.0, 3.5, 0.0)}
    spec = synthetic_spec(
        base, threats=[], allocate=True, targets=[{"name": n, "position_km": list(p)} for n, p in new.items()]
    )
    pl = planner_for(base, sol, spec)
    res = pl.run(verbose=False)
    (alloc,) = pl.allocations.values()  # made once, when the event became known
    assert alloc["time_s"] == 5.0 and alloc["open_targets"] == ["t-b", "t-a"]
    at = pl.plan(np.array([5.0]))
    for v, pos in alloc["positions_km"].items():  # costed from where the members were then
        assert pos == pytest.approx([at[f"{v}.{c}"][0] for c in "xyz"])
    costs = np.asarray(alloc["costs_s"])
    best = min(itertools.permutations(range(2)), key=lambda cols: sum(costs[r, c] for r, c in enumerate(cols)))
    assert alloc["targets"] == {v: alloc["open_targets"][c] for v, c in zip(pl.vehicles, best)}
    assert alloc["targets"] == {"leader": "t-a", "follower": "t-b"}  # each the one on its side
    assert all(r.accepted for r in res.records), [r.reason for r in res.records]
    rels = {r["vehicle"]: r for r in plan_releases(pl.plan)}
    assert {v: r["target"] for v, r in rels.items()} == alloc["targets"]
    for v, r in rels.items():  # released in a replanned window, at the target's position
        assert pl.plan.label_at(r["time"]).startswith("replan") and r["target_km"] == new[r["target"]]


@requires_cyipopt
@pytest.mark.solver
@pytest.mark.parametrize("standoff", ["soft", "hard"])
def test_a_standoff_that_cannot_be_kept_is_cut_not_infeasible(synthetic, standoff):
    """A 6 km standoff round a SAM-B the follower flies straight over, seen 13 s ahead: no
    window can keep it. Soft (the default): the window solves, cuts the standoff as little
    as it can (its slack says by how much) and keeps out of the zone; hard: infeasible."""
    base, sol = synthetic
    spec = synthetic_spec(base)
    spec = spec.model_copy(
        update={
            "region": spec.region.model_copy(update={"standoff_km": 6.0}),
            "window": spec.window.model_copy(update={"standoff": standoff, "max_refinements": 1}),
        }
    )
    pl = planner_for(base, sol, spec)
    res = pl.run(verbose=False)
    first = res.records[0]
    if standoff == "hard":
        assert first.status == "infeasible" and not first.accepted
        return
    assert first.status in ("optimal", "acceptable"), first.reason
    assert pl.windows[0]["standoff_cut"]["follower/popup"] > 0.0
    if first.accepted:  # flown: out of the zone itself, inside the standoff
        t, vals = _fine(pl.plan, first.t0, first.t1)
        d = _distance(vals, "follower", (9.0, 0.0))
        assert 2.0 < d.min() < 2.0 + 6.0


def test_an_event_after_the_mission_is_reported_not_crashed_on(synthetic):
    from models.ucav.online import executed_checks

    base, sol = synthetic
    spec = synthetic_spec(base)
    spec = spec.model_copy(update={"events": [spec.events[0].model_copy(update={"time_s": 150.0})]})
    pl = planner_for(base, sol, spec)
    res = pl.run(verbose=False)
    assert res.records == [] and res.events == []
    checks = executed_checks(pl, res)
    assert checks["events_after_mission"] == [0] and checks["standoff_margin_km"] == {}


_DIGEST_RUN = """
import hashlib, logging, numpy as np
logging.getLogger("pyomo.core").setLevel(logging.ERROR)
from tests.ucav.test_online import planner_for, straight_level_solution, synthetic_base, synthetic_spec
from models.ucav.online import mission_end_time
base = synthetic_base()
pl = planner_for(base, straight_level_solution(base), synthetic_spec(base))
pl.run(verbose=False)
t = np.linspace(pl.plan.start, mission_end_time(pl.plan), 2001)
v = pl.plan(t)
print([len(w["mesh_history"]) for w in pl.windows],
      hashlib.sha256(b"".join(np.ascontiguousarray(v[k]).tobytes() for k in sorted(v))).hexdigest())
"""


@requires_cyipopt
@pytest.mark.solver
def test_same_scenario_flies_the_same_trajectory(synthetic):
    """Meshes per window depend on the error alone, not the wall clock. Two fresh processes (what
    two runs of `pyomo-ucav online` are) fly bit for bit the same trajectory; two runs in one
    process the same meshes and trajectory to rounding (measured: 2e-14 km; Pyomo's NL writer
    keys variables by object identity, which differs between the two runs)."""
    import subprocess
    import sys

    root = SCENARIOS.parents[1]
    outs = [
        subprocess.run([sys.executable, "-c", _DIGEST_RUN], cwd=root, capture_output=True, text=True, timeout=600)
        for _ in range(2)
    ]
    for out in outs:
        assert out.returncode == 0, out.stderr[-2000:]
    assert outs[0].stdout.strip().splitlines()[-1] == outs[1].stdout.strip().splitlines()[-1]
    base, sol = synthetic
    runs = [planner_for(base, sol, synthetic_spec(base)) for _ in range(2)]
    for pl in runs:
        pl.run(verbose=False)
    assert [len(w["mesh_history"]) for w in runs[0].windows] == [len(w["mesh_history"]) for w in runs[1].windows]
    t = np.linspace(runs[0].plan.start, mission_end_time(runs[0].plan), 2001)
    a, b = runs[0].plan(t), runs[1].plan(t)
    for k in a:
        np.testing.assert_allclose(a[k], b[k], rtol=1e-10, atol=1e-12, err_msg=k)


@requires_cyipopt
@pytest.mark.solver
def test_a_kept_window_model_flies_what_a_fresh_build_flies(synthetic):
    """Three windows, the first two of one structure: the second starts on the first's kept
    model and NLP (its uniform first mesh) with its own data (pyomo_ucav.reuse). With every
    model built afresh the windows, their meshes and the flown trajectory are the same."""
    base, sol = synthetic
    spec = synthetic_spec(base)
    spec = spec.model_copy(update={"region": spec.region.model_copy(update={"rejoin_room_s": 18.0})})
    runs = {}
    for reuse in (True, False):
        s = spec.model_copy(update={"window": spec.window.model_copy(update={"reuse_models": reuse})})
        pl = planner_for(base, sol, s)
        res = pl.run(verbose=False)
        runs[reuse] = (pl, res)
    kept, fresh = runs[True][0], runs[False][0]
    assert len(runs[True][1].records) >= 3 and all(r.accepted for r in runs[True][1].records)
    assert kept.models.hits >= 1
    assert fresh.models.hits == 0 and len(fresh.models) == 0 and fresh.prepared == []
    # each later window was built ahead from the plan it then started from: its first mesh kept
    assert [p["t0"] for p in kept.prepared] == [r.t0 for r in runs[True][1].records[1:]]
    assert kept.models.hits >= len(kept.prepared)
    for w in kept.windows[1:]:
        assert w["mesh_history"][0]["build_s"] < 0.5 * fresh.windows[1]["mesh_history"][0]["build_s"]
    assert [w["mesh_history"][-1]["points"] for w in kept.windows] == [
        w["mesh_history"][-1]["points"] for w in fresh.windows
    ]
    for a, b in zip(kept.windows, fresh.windows):
        assert a["nlp_objective"] == pytest.approx(b["nlp_objective"], rel=1e-7, abs=1e-9)
    t = np.linspace(kept.plan.start, mission_end_time(kept.plan), 2001)
    va, vb = kept.plan(t), fresh.plan(t)
    for k in va:
        np.testing.assert_allclose(va[k], vb[k], rtol=0, atol=1e-6, err_msg=k)


# ----------------------------------------------------------------------------- the paper's online cases
def _check_case(out, new_threat, n_releases):
    res, plan, scn = out.horizon, out.plan, out.base
    assert len(res.events) >= 1 and res.records
    assert all(r.accepted and r.status in ("optimal", "acceptable") for r in res.records), [
        (r.t0, r.status, r.reason) for r in res.records
    ]
    sit = out.planner.situation_at(math.inf)
    th = next(x for x in sit.threats if x.name == new_threat)
    t_det = th.detected_s
    t, vals = _fine(plan, t_det, out.checks["mission_end_s"])
    for v in scn.vehicle_names:  # recomputed here on a 0.02 s grid
        d = _distance(vals, v, th.position_km)
        assert d.min() > th.zone_radius_km, v  # outside the new threat's zone ...
        assert d.min() >= th.clearance_km - 2e-3, v  # ... and its standoff
        for other in sit.threats:
            assert _distance(vals, v, other.position_km).min() > other.zone_radius_km, (v, other.name)
    sep = np.sqrt(sum((vals[f"leader.{k}"] - vals[f"follower.{k}"]) ** 2 for k in "xyz"))
    assert sep.min() >= scn.formation.safe_distance_km
    assert_windows_continuous(plan, res.records)
    for reg in out.planner.regions:  # the region's end: on the offline plan's path again
        t_e = reg["t_end"]
        if reg["final"]:  # or the mission's end: the final window's plan to the withdrawal point
            assert plan.label_at(out.checks["mission_end_s"] - 1e-6).startswith("replan")
            continue
        a, b = plan(np.array([t_e - 1e-7])), plan(np.array([t_e]))
        assert plan.label_at(t_e).startswith("offline shifted")
        for v in scn.vehicle_names:
            assert 1e3 * math.dist([a[f"{v}.{k}"][0] for k in "xyz"], [b[f"{v}.{k}"][0] for k in "xyz"]) < 5.0
    assert all(out.checks["assignments_met"].values())
    assert out.checks["envelope_failures"] == [], out.checks["envelope_excess"]
    assert max(out.checks["withdrawal_error_m"].values()) < 1.0
    assert len(plan_releases(plan)) == n_releases
    doc = json.loads((out.out_dir / "result.json").read_text())
    assert doc["format"] == "pyomo_ucav.result/1" and len(doc["replans"]) == len(res.records)
    assert all({"status", "wall_time_s", "budget_s", "accepted"} <= set(r) for r in doc["replans"])
    assert all(f.stat().st_size > 20_000 for f in out.figures)
    print("window wall times [s]:", [round(r.wall_time, 2) for r in res.records], "budget", res.records[0].budget)


@requires_cyipopt
@pytest.mark.solver
@pytest.mark.slow
def test_online_case1_sudden_threat(case1_coarse, tmp_path):
    assert case1_coarse.summary.optimal
    out = run_online(SCENARIOS / "online_case1.toml", out_dir=tmp_path, offline=case1_coarse.solution)
    ev = out.horizon.events[0]
    assert ev[0] == pytest.approx(10.0)  # detected at 10 s (paper)
    assert {(c.kind, c.name) for c in ev[1].causes} == {("threat", "Threat-7")}
    _check_case(out, "Threat-7", n_releases=1)
    (rel,) = plan_releases(out.plan)  # the leader's attack on target-1 survives the replanning
    assert rel["vehicle"] == "leader" and rel["target"] == "target-1"


@requires_cyipopt
@pytest.mark.solver
@pytest.mark.slow
def test_online_case2_mission_change(case1_coarse, tmp_path):
    out = run_online(SCENARIOS / "online_case2.toml", out_dir=tmp_path, offline=case1_coarse.solution)
    ev = out.horizon.events[0]
    assert ev[0] == pytest.approx(50.0)  # the new mission and threat at 50 s (paper)
    assert {("target", "leader", "target-2"), ("target", "follower", "target-1")} <= {
        (c.kind, c.vehicle, c.name) for c in ev[1].causes
    }
    _check_case(out, "Threat-7", n_releases=2)
    rels = {r["vehicle"]: r for r in plan_releases(out.plan)}
    assert rels["leader"]["target_km"] == (17.0, 22.0, 0.0) and rels["follower"]["target_km"] == (20.0, 18.5, 0.0)
    # every release happened inside a replanned window, with the 300 kg mass drop
    for v, r in rels.items():
        assert out.plan.label_at(r["time"]).startswith("replan")
        before, after = out.plan(np.array([r["time"] - 1e-6])), out.plan(np.array([r["time"]]))
        assert 1e3 * (before[f"{v}.m"][0] - after[f"{v}.m"][0]) == pytest.approx(300.0, abs=0.5)
