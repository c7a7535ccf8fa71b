"""Rolling horizon: windows, splicing, and never leaving the formation without a plan."""

import logging
import time

import numpy as np
import pytest

from pyomo_ucav.horizon import Plan, RollingHorizon, WindowPlan


def offline(t):
    return {"x": np.asarray(t, float), "y": np.zeros_like(np.asarray(t, float))}


def make(replan, region=(25.0, 45.0), horizon=15.0, execution=10.0, **kw):
    """A rolling horizon on the straight offline plan, one trigger at 10 s, the region given."""
    plan = Plan(0.0, 60.0, offline)
    fired = []

    def trigger(t, plan):
        if t >= 10 and not fired:
            fired.append(t)
            return "threat"
        return None

    rh = RollingHorizon(
        plan, trigger, lambda ev, t, p: region, replan, horizon=horizon, execution=execution, verbose=False, **kw
    )
    return rh, plan


def detour(event, t0, t1, state0, plan, budget, rejoin):
    # y bump that starts from the current state and, when rejoining, ends on the plan
    def ev(t):
        t = np.asarray(t, float)
        fade = (t1 - t) / (t1 - t0) if rejoin else 1.0
        return {"x": t, "y": state0["y"][0] * fade + np.sin(np.pi * (t - t0) / (t1 - t0)) ** 2}

    return WindowPlan(True, ev, status="optimal", objective=1.0, iterations=7)


def test_windows_cover_region_and_last_one_rejoins():
    seen = []

    def rec(event, t0, t1, state0, plan, budget, rejoin):
        seen.append((t0, t1, rejoin))
        return detour(event, t0, t1, state0, plan, budget, rejoin)

    rh, plan = make(rec)
    res = rh.run()
    assert seen == [(25.0, 40.0, False), (35.0, 45.0, True)]  # paper: T = 15 s, l = 10 s
    assert all(r.accepted for r in res.records)
    assert plan.label_at(30.0) == "replan@25.0" and plan.label_at(40.0) == "replan@35.0"
    assert plan.label_at(50.0) == "offline"
    # the second window starts from the state of the first at 35 s
    first = plan.segments[1][2]
    np.testing.assert_allclose(plan(35.0)["y"], first(np.array([35.0]))["y"])
    assert plan(45.0)["y"][0] == pytest.approx(plan(44.999999)["y"][0], abs=1e-6)


def test_a_new_event_during_a_region_starts_a_region_of_its_own():
    seen = []

    def rec(event, t0, t1, state0, plan, budget, rejoin):
        seen.append((event, t0, t1, rejoin))
        return detour(event, t0, t1, state0, plan, budget, rejoin)

    def region(event, t, plan):
        return (25.0, 45.0) if event == "threat" else (t + 10.0, t + 25.0)

    asked = []

    def interrupt(t, plan, event):  # something new is known from t = 24 s on
        asked.append((t, event))
        return "second" if t >= 24.0 and event == "threat" else None

    plan = Plan(0.0, 60.0, offline)
    fired = []
    rh = RollingHorizon(
        plan,
        lambda t, p: None if fired or t < 10 else fired.append(t) or "threat",
        region,
        rec,
        horizon=15.0,
        execution=10.0,
        verbose=False,
        interrupt=interrupt,
    )
    res = rh.run()
    # the second window of the first region (computed from 35 - l = 25 s) is not started: the
    # new event's region starts tau_0 = 10 s after it was seen, where the first window's
    # execution ends, and rejoins at its own end
    assert seen == [("threat", 25.0, 40.0, False), ("second", 35.0, 50.0, True)]
    assert [(t, e) for t, e in res.events] == [(10.0, "threat"), (25.0, "second")]
    assert asked == [(25.0, "threat")]  # asked before every later window of a region only
    assert plan.label_at(30.0) == "replan@25.0" and plan.label_at(45.0) == "replan@35.0"
    assert plan.label_at(55.0) == "offline"


def test_a_short_remainder_is_folded_into_the_last_window():
    seen = []

    def rec(event, t0, t1, state0, plan, budget, rejoin):
        seen.append((t0, t1, rejoin))
        return detour(event, t0, t1, state0, plan, budget, rejoin)

    plan = Plan(0.0, 60.0, offline)
    rh = RollingHorizon(
        plan,
        lambda t, p: "threat" if 10 <= t < 11 else None,
        lambda ev, t, p: (25.0, 41.5),
        rec,
        horizon=15.0,
        execution=10.0,
        verbose=False,
    )
    rh.run()
    # 25 + 15 = 40 leaves 1.5 s < T - l = 5 s: the first window runs to the region's end and rejoins
    assert seen == [(25.0, 41.5, True)]


def test_failed_or_late_or_raising_replans_keep_previous_plan(caplog):
    calls = []

    def flaky(event, t0, t1, state0, plan, budget, rejoin):
        calls.append(t0)
        if t0 == 25.0:
            return WindowPlan(False, None, status="infeasible")
        raise RuntimeError("solver crashed")

    rh, plan = make(flaky)
    with caplog.at_level(logging.WARNING, logger="pyomo_ucav"):
        res = rh.run()
    assert [r.accepted for r in res.records] == [False, False]
    assert "infeasible" in res.records[0].reason and "crashed" in res.records[1].reason
    assert plan.label_at(30.0) == "offline" and plan(30.0)["x"][0] == 30.0
    assert "previous plan continues" in caplog.text

    def slow(event, t0, t1, state0, plan, budget, rejoin):
        time.sleep(0.05)
        return detour(event, t0, t1, state0, plan, budget, rejoin)

    rh, plan = make(slow, budget=0.01)
    res = rh.run()
    # the first window had until the formation reached its start (25 s - 10 s): used; the
    # second had the budget while the first was flown: late
    assert [r.accepted for r in res.records] == [True, False]
    assert res.records[0].budget == pytest.approx(15.0) and res.records[1].budget == 0.01
    assert res.records[1].reason.startswith("late")
    assert plan.label_at(38.0) == "replan@25.0"


def test_plan_refuses_times_outside():
    with pytest.raises(ValueError, match="outside"):
        Plan(0, 1, offline)(2.0)


def test_next_window_is_prepared_from_the_plan_it_will_start_from():
    """`prepare` is asked after each window but the region's last, with the next window's
    times and the state the spliced plan gives there; its time shows on the next record."""
    asked = []

    def prepare(event, t0, t1, state0, plan, rejoin):
        asked.append((event, t0, t1, rejoin, float(state0["y"][0]), float(plan(t0)["y"][0])))
        time.sleep(0.05)

    rh, plan = make(detour, prepare=prepare)
    res = rh.run()
    assert [a[:4] for a in asked] == [("threat", 35.0, 45.0, True)]
    assert asked[0][4] == asked[0][5] and asked[0][4] != 0.0  # the first window's plan, spliced
    first, second = res.records
    assert first.prepare_time == 0.0 and second.prepare_time >= 0.05
    assert second.waited == 0.0 and all(r.accepted for r in res.records)  # well inside the slack


def test_preparation_past_the_slack_counts_against_the_next_window():
    """A preparation longer than what the window before left of its budget delays the next
    window: that window is late although its own computation is short."""

    def prepare(event, t0, t1, state0, plan, rejoin):
        time.sleep(0.3)

    # windows of 1 s, 0.25 s of each flown, 0.2 s to compute each: the second window's
    # computation starts at 10.05 s, 0.05 s after the first's began; its preparation ends ~10.3 s
    rh, plan = make(detour, (10.0, 13.0), horizon=1.0, execution=0.25, budget=0.2, prepare=prepare)
    res = rh.run()
    first, second = res.records[:2]
    assert first.accepted and first.waited == 0.0
    assert second.waited == pytest.approx(first.wall_time + second.prepare_time - 0.05, abs=1e-9)
    assert not second.accepted and "waiting for its preparation" in second.reason
    assert plan.label_at(10.3) == "replan@10.0"  # the previous plan continues


def test_a_raising_preparation_leaves_the_window_to_be_built_by_itself(caplog):
    def prepare(event, t0, t1, state0, plan, rejoin):
        raise RuntimeError("no room")

    rh, plan = make(detour, prepare=prepare)
    with caplog.at_level(logging.ERROR, logger="pyomo_ucav"):
        res = rh.run()
    assert all(r.accepted for r in res.records) and "preparing the window" in caplog.text
