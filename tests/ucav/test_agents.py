"""The agents of paper section 2 in separate processes, exchanging only JSON messages."""

import time

import numpy as np

from models.ucav.agents import run_agents
from pyomo_ucav.messages import Message

from .conftest import SCENARIOS, requires_cyipopt


@requires_cyipopt
def test_leader_and_follower_processes_plan_from_messages_only():
    now = time.time()
    junk = [
        "{not json",
        Message("plan", "leader", 9, now - 7200.0, {"ok": True}).to_json(),  # two hours old
        Message("note", "intruder", 3, now, {}).to_json(),
        Message("note", "intruder", 2, now, {}).to_json(),
    ]  # behind the one before
    res = run_agents(SCENARIOS / "offline_case1.toml", inject={"follower": junk})
    assert res.ok and res.order == ["leader", "follower"] and not res.refused
    lead, follow = res.plans["leader"].body, res.plans["follower"].body
    assert lead["against"] == [] and follow["against"] == ["leader"]
    reasons = follow["refused"]
    assert len(reasons) == 3 and reasons[0].startswith("malformed")
    assert reasons[1].startswith("stale: leader seq 9") and reasons[2].startswith("out of order: intruder")
    assert lead["refused"] == []
    assert follow["units"]["x[follower]"] == "km" and "x[leader]" not in follow["units"]
    # what the messages carry is enough to check the space coordination
    a, b = res.mission("leader"), res.mission("follower")
    assert a.t0 == b.t0 == 0.0 and lead["valid_until_s"] == a.t1
    t = np.arange(0.0, min(a.t1, b.t1), 0.05)
    d = np.linalg.norm(
        np.column_stack([a.evaluate(f"{c}[leader]", t) - b.evaluate(f"{c}[follower]", t) for c in "xyz"]), axis=1
    )
    assert d.min() >= 0.7  # R_safe of offline_case1.toml
