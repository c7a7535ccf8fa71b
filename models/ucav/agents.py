"""The agents of paper section 2 in separate processes, exchanging only messages.

`run_agents(scenario_path)`: this process is the general control agent; every
aircraft's agent is a child process (``multiprocessing``, spawn: nothing shared
but the scenario file's path). The general control agent sends each agent its
task (its target, and which agents it plans after: the leader none, each
follower all before it, `sequential.agent_order`); an agent plans once it holds
its task and the plans of those before it, and sends its plan to the general
control agent, which forwards it to the agents after it. Every message is a
`pyomo_ucav.messages.Message` as JSON text: a plan carries the aircraft's
`pyomo_ucav.MissionTrajectory` (mesh, node values of its states and controls,
units), its validity window, objective terms and wall time. Each receiver keeps
the last valid message per sender and refuses malformed, out-of-order and stale
ones with a logged reason (`pyomo_ucav.messages.Inbox`); an agent reports what
it refused in its plan.
"""

from __future__ import annotations

import multiprocessing as mp
import queue as queue_module
import time

from pyomo_ucav.messages import Inbox, Message

from .sequential import agent_order
from .variables import UNITS

__all__ = ["run_agents", "AgentsResult", "PLAN_MAX_AGE_S"]

#: a plan message older than this (receiver's clock) is stale [s]: offline planning (ours)
PLAN_MAX_AGE_S = 3600.0
#: the general control agent gives up on an agent after this long [s]
AGENT_TIMEOUT_S = 900.0


class AgentsResult:
    """The plan messages by agent (`Message`), the general control agent's refusals."""

    def __init__(self, plans, refused, order):
        self.plans, self.refused, self.order = plans, refused, order

    @property
    def ok(self):
        return all(n in self.plans and self.plans[n].body.get("ok") for n in self.order)

    def mission(self, name):
        from pyomo_ucav.mission import MissionTrajectory

        return MissionTrajectory.from_dict(self.plans[name].body["mission"])


def _agent_main(name, scenario_path, inbound, outbound, settings):
    """One aircraft's agent (a child process): wait for the task and the plans before it,
    plan, send the plan, until told to stop (``None``)."""
    from pyomo_ucav.mission import MissionTrajectory
    from pyomo_ucav.plan import run_plan

    from .escort import Escort
    from .solution import mission
    from .protocol import plan_spec
    from .scenario import load_scenario
    from .solution import extract

    scenario = load_scenario(scenario_path)
    inbox = Inbox(f"agent {name}", max_age_s=PLAN_MAX_AGE_S)
    task, seq = None, 0
    while True:
        text = inbound.get()
        if text is None:
            return
        msg = inbox.accept(text, now=time.time())
        if msg is None or (msg.kind == "task" and task is not None and task.get("done")):
            continue
        if msg.kind == "task":
            task = dict(msg.body)
        if task is None or task.get("done"):
            continue
        before = {n: inbox.latest(n) for n in task["after"]}
        if any(m is None or m.kind != "plan" for m in before.values()):
            continue
        t0 = time.perf_counter()
        try:
            missions = {n: MissionTrajectory.from_dict(m.body["mission"]) for n, m in before.items()}
        except ValueError as err:
            body = {"ok": False, "reason": f"a plan it received does not read: {err}"}
        else:
            escort = Escort.from_missions(missions) if missions else None
            sub = scenario.for_members([name])
            hp = run_plan(plan_spec(sub, escort), verbose=False, **dict(settings))
            ok = hp.result is not None and hp.result.ok
            body = {
                "ok": ok,
                "reason": hp.reason,
                "wall_s": time.perf_counter() - t0,
                "status": hp.result.status if hp.result else None,
                "against": list(task["after"]),
            }
            if ok:
                sol = extract(hp.model, sub)
                planned = mission(sol, [name])
                body.update(
                    mission=planned.to_dict(),
                    valid_from_s=planned.t0,
                    valid_until_s=planned.t1,
                    objective=sol["objective"],
                    units={k: UNITS.get(k.split("[")[0]) for k in planned.keys()},
                )
        body["refused"] = [reason for reason, _ in inbox.refused]
        seq += 1
        outbound.put(Message("plan", name, seq, time.time(), body).to_json())
        task["done"] = True


def run_agents(scenario_path, settings=None, inject=None, timeout_s=AGENT_TIMEOUT_S):
    """Plan ``scenario_path`` with one process per aircraft (module doc).

    ``settings``: HPConfig fields for every agent's hp run. ``inject``: ``{agent: [text,
    ...]}`` put in an agent's queue first (tests: malformed, out-of-order, stale messages).
    """
    from .scenario import load_scenario

    scenario = load_scenario(scenario_path)
    order = agent_order(scenario)
    ctx = mp.get_context("spawn")
    inbound = {n: ctx.Queue() for n in order}
    outbound = ctx.Queue()
    procs = [
        ctx.Process(
            target=_agent_main,
            name=f"agent-{n}",
            args=(n, str(scenario_path), inbound[n], outbound, tuple((settings or {}).items())),
        )
        for n in order
    ]
    for p in procs:
        p.start()
    seq = 0
    for n, texts in (inject or {}).items():
        for text in texts:
            inbound[n].put(text)
    for i, n in enumerate(order):
        seq += 1
        target = scenario.vehicle(n).target
        inbound[n].put(
            Message(
                "task", "general-control", seq, time.time(), {"vehicle": n, "target": target, "after": order[:i]}
            ).to_json()
        )
    inbox = Inbox("general control", max_age_s=PLAN_MAX_AGE_S)
    plans, deadline = {}, time.monotonic() + timeout_s
    try:
        while len(plans) < len(order) and time.monotonic() < deadline:
            try:
                text = outbound.get(timeout=1.0)
            except queue_module.Empty:
                if not any(p.is_alive() for p in procs):
                    break
                continue
            msg = inbox.accept(text, now=time.time())
            if msg is None or msg.kind != "plan":
                continue
            plans[msg.sender] = msg
            if not msg.body.get("ok"):
                break
            for later in order[order.index(msg.sender) + 1 :]:
                inbound[later].put(text)  # forwarded as received
    finally:
        for n in order:
            inbound[n].put(None)
        for p in procs:
            p.join(timeout=30)
            if p.is_alive():
                p.terminate()
    return AgentsResult(plans, inbox.refused, order)
