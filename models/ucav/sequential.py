"""Sequential planning, paper section 2 (Figs 1-2): the leader plans first, each follower against it.

``plan_sequential(scenario)`` runs the agents in order -- the leader, then the
followers in file order. Each solves its own Bolza problem (its dynamics,
envelope, threats, targets and cooperative-time term: the scenario restricted to
it, `Scenario.for_members`) with the hp driver; every agent after the first
also has the planned tracks of all the agents before it as data
(`escort.Escort`: R_safe to them at its nodes, eq (8)'s collision term against
them; its own t_f, inside the time their tracks cover). The joint problem (all aircraft in one
NLP, `pyomo-ucav plan` by default) is the alternative;
``pyomo-ucav plan --architecture sequential`` runs this one.

`check_separation` compares the agents pairwise on a fine time grid, both as
planned (the state polynomials) and as flown (each agent's plan re-integrated
open loop by `recheck.open_loop_phase` through `specified`'s physics, controls
saturated), so the space coordination is checked by code that does not share
the model.
"""

from __future__ import annotations

import importlib
import time
from dataclasses import dataclass, field

import numpy as np

from .escort import Escort
from .objective import weighted_objective
from .solution import extract, mission

__all__ = [
    "AgentPlan",
    "SequentialPlan",
    "plan_sequential",
    "check_separation",
    "agent_order",
    "formation_terms",
    "formation_objective",
]

#: grid step of the separation check [s]
CHECK_STEP_S = 0.05


@dataclass
class AgentPlan:
    """One agent's planning: its scenario, hp run, extracted solution and wall time."""

    name: str
    scenario: object
    hp: object
    solution: dict
    wall_s: float
    escort: Escort | None = None
    mission: object = None  # its plan as a pyomo_ucav.MissionTrajectory (what a message carries)


@dataclass
class SequentialPlan:
    """The agents' plans in planning order, and the formation's objective terms."""

    agents: list = field(default_factory=list)

    @property
    def ok(self):
        return bool(self.agents) and all(a.hp.result is not None and a.hp.result.ok for a in self.agents)

    def terms(self):
        """Eq (12)'s terms of the formation [s] (`formation_terms` of the agents')."""
        return formation_terms([a.solution["objective"] for a in self.agents])

    def objective(self, weights):
        """The formation's J (the joint model's objective formula on `terms`)."""
        return formation_objective(self.terms(), weights)


def formation_terms(objectives):
    """Eq (12)'s terms of a formation planned agent by agent, from each agent's objective
    (`solution.extract`'s ``"objective"``) [s]: t_f - t_0 of the last to arrive; threat,
    collision (each agent against those before it), cooperative time and smoothing summed."""
    return {
        "time": max(o["terms"]["time"] for o in objectives),
        "threat": sum(o["terms"]["threat"] for o in objectives),
        "collision": sum(o["terms"]["collision"] for o in objectives),
        "cooperative_time": sum(o["terms"]["cooperative_time"] for o in objectives),
        "smoothing": sum(o["smoothing"] for o in objectives),
    }


def formation_objective(terms, weights):
    """J of `formation_terms`: the joint model's objective formula (eq 12 / T_ref plus the
    control smoothing)."""
    return (
        weighted_objective(
            weights, terms["time"], terms["threat"], terms["collision"], terms["cooperative_time"], weights.time_scale_s
        )
        + weights.control_smoothing * terms["smoothing"] / weights.time_scale_s
    )


def agent_order(scenario):
    """Planning order: the leader, then the followers in file order."""
    lead = [v.name for v in scenario.vehicles if v.role == "leader"]
    return lead + [v.name for v in scenario.vehicles if v.role != "leader"]


def plan_sequential(scenario, settings=(), verbose=True):
    """Plan ``scenario`` agent by agent (module doc). ``settings``: ``NAME=VALUE``
    hp overrides (`pyomo_ucav.HPConfig.with_assignments`) for every agent.

    Stops at the first agent whose plan fails; the returned plan says so (``ok``).
    """
    from pyomo_ucav.plan import run_plan

    from .protocol import plan_spec

    plan = SequentialPlan()
    for name in agent_order(scenario):
        sub = scenario.for_members([name])
        escort = Escort.from_missions({a.name: a.mission for a in plan.agents}) if plan.agents else None
        spec = plan_spec(sub, escort)
        spec.config = spec.config.with_assignments(settings)
        if verbose:
            print(
                f"agent {name}"
                + (
                    f": against {', '.join(escort.names)} "
                    f"(tracks fitted to {max(t.fit_error_km for t in escort.tracks) * 1e3:.2f} m, "
                    f"to t = {escort.window_s[1]:.1f} s)"
                    if escort
                    else ": plans first"
                )
            )
        t0 = time.perf_counter()
        hp = run_plan(spec, verbose=verbose)
        wall = time.perf_counter() - t0
        ok = hp.result is not None and hp.result.ok
        solution = extract(hp.model, sub) if ok else {}
        agent = AgentPlan(name, sub, hp, solution, wall, escort)
        if ok:
            agent.mission = mission(solution, [name])
        plan.agents.append(agent)
        if not ok:
            break
    return plan


def _planned_positions(agent, t):
    """(n, 3) km: the agent's state polynomials at absolute times ``t`` (NaN outside its plan)."""
    planned = agent.mission if agent.mission is not None else mission(agent.solution)
    out = np.full((t.size, 3), np.nan)
    sel = (t >= planned.t0) & (t <= planned.t1)
    if sel.any():
        out[sel] = planned.sample([f"{c}[{agent.name}]" for c in ("x", "y", "z")], t[sel])
    return out


def _flown_positions(agent, t):
    """(n, 3) km: the agent's plan re-integrated open loop, phase by phase (`recheck.open_loop_phase`)."""
    recheck = importlib.import_module("models.ucav.recheck")
    phases_of = agent.solution["vehicles"]
    out = np.full((t.size, 3), np.nan)
    for p, ph in enumerate(agent.solution["phases"]):
        sel = (t >= ph["t0"]) & (t <= ph["tf"])
        if sel.any():
            traj, _ = recheck.open_loop_phase(agent.scenario, phases_of, p, [agent.name], agent.name)
            out[sel] = traj(t[sel])[:3].T / 1e3
    return out


def check_separation(plan, safe_distance_km):
    """Pairwise distances of the agents on a ``CHECK_STEP_S`` grid, planned and flown.

    Returns ``{"a/b": {"planned_min_km", "flown_min_km", "t_planned_s", "t_flown_s"}}`` and
    the worst margin over R_safe (km, negative when violated).
    """
    agents = plan.agents
    t_end = min(a.solution["phases"][-1]["tf"] for a in agents)
    t_start = max(a.solution["phases"][0]["t0"] for a in agents)
    t = np.arange(t_start, t_end, CHECK_STEP_S)
    planned = {a.name: _planned_positions(a, t) for a in agents}
    flown = {a.name: _flown_positions(a, t) for a in agents}
    pairs, worst = {}, np.inf
    for i, a in enumerate(agents):
        for b in agents[i + 1 :]:
            dp = np.linalg.norm(planned[a.name] - planned[b.name], axis=1)
            df = np.linalg.norm(flown[a.name] - flown[b.name], axis=1)
            pairs[f"{a.name}/{b.name}"] = {
                "planned_min_km": float(np.nanmin(dp)),
                "t_planned_s": float(t[np.nanargmin(dp)]),
                "flown_min_km": float(np.nanmin(df)),
                "t_flown_s": float(t[np.nanargmin(df)]),
            }
            worst = min(worst, float(np.nanmin(dp)) - safe_distance_km, float(np.nanmin(df)) - safe_distance_km)
    return pairs, worst


def plot_separation_over_time(plan, safe_distance_km, path):
    """Distance between every pair of agents over time, planned and flown, with R_safe."""
    from .plots import new_figure, save_figure

    agents = plan.agents
    t_end = min(a.solution["phases"][-1]["tf"] for a in agents)
    t = np.arange(agents[0].solution["phases"][0]["t0"], t_end, 0.25)
    fig = new_figure(figsize=(8, 4.5))
    ax = fig.subplots()
    for i, a in enumerate(agents):
        for b in agents[i + 1 :]:
            dp = np.linalg.norm(_planned_positions(a, t) - _planned_positions(b, t), axis=1)
            df = np.linalg.norm(_flown_positions(a, t) - _flown_positions(b, t), axis=1)
            ax.plot(t, dp, label=f"{a.name}/{b.name} planned")
            ax.plot(t, df, ls="--", label=f"{a.name}/{b.name} flown (re-integrated)")
    ax.axhline(safe_distance_km, color="k", ls=":", label="R_safe")
    ax.set(
        xlabel="time [s]",
        ylabel="distance [km]",
        title="Sequential plan: separation of each agent from those planned before it",
    )
    ax.legend(fontsize=8)
    return save_figure(fig, path)


def run_sequential(scenario, out_dir, settings=(), verbose=True):
    """``pyomo-ucav plan --architecture sequential``: plan, re-check, figures.

    Returns ``(ok, document, message)``: the model's part of ``result.json`` (per
    agent its hp run, solution, independent re-check and figures; the separation
    between the agents planned and flown; the formation's objective terms), or the
    failure message of the agent that did not plan (nothing written then).
    """
    from pathlib import Path

    from .plots import plot_all_in_background
    from .recheck import recheck

    t0 = time.perf_counter()
    plan = plan_sequential(scenario, settings, verbose)
    if not plan.ok:
        bad = plan.agents[-1]
        res = bad.hp.result
        return (
            False,
            None,
            (
                f"agent {bad.name}: planning failed ({bad.hp.reason}); solver status "
                f"{res.status if res else None!r}: {res.message if res else ''}"
            ),
        )
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    agents = []
    for a in plan.agents:
        figures = plot_all_in_background(a.solution, a.scenario, out, prefix=f"{a.name}_")
        check = recheck(a.solution, a.scenario)
        agents.append(
            {
                "name": a.name,
                "wall_time_s": a.wall_s,
                "hp_reason": a.hp.reason,
                "mesh_tolerance_met": a.hp.converged,
                "objective": a.hp.result.objective,
                "hp_config": a.hp.config.as_dict(),
                "mesh_history": a.hp.history,
                "against": list(a.escort.names) if a.escort else [],
                "track_fit_error_km": ({tr.name: tr.fit_error_km for tr in a.escort.tracks} if a.escort else {}),
                "solution": a.solution,
                "recheck": check.as_dict(),
                "figures": [str(f) for f in figures.result()],
            }
        )
    r_safe = scenario.formation.safe_distance_km
    pairs, worst = check_separation(plan, r_safe)
    fig = plot_separation_over_time(plan, r_safe, out / "sequential_separation.png")
    doc = {
        "architecture": "sequential",
        "order": [a.name for a in plan.agents],
        "agents": agents,
        "separation": pairs,
        "worst_separation_margin_km": worst,
        "terms": plan.terms(),
        "objective": plan.objective(scenario.weights),
        "wall_time_s": time.perf_counter() - t0,
        "figures": [str(fig)],
    }
    return True, doc, ""
