"""The planner: trigger, region and replan callables for `pyomo_ucav.RollingHorizon`.

Part of `models.ucav.online` (the package doc describes the method).
"""

from __future__ import annotations

import dataclasses
import logging
import math
import time
from dataclasses import asdict, dataclass

import numpy as np
import pyomo.environ as pyo

from pyomo_ucav.io import measured
from pyomo_ucav.reuse import ModelCache

from ..flycheck import fly_check
from ..solution import extract, mission, objective_terms
from ..variables import STATES, bounds
from .situation import Cause, Event, Situation, release_matches, replanning_region
from .trajectories import (
    ContingencyHold,
    FormationTrajectory,
    HeldTrajectory,
    PiecewiseTrajectory,
    ShiftedTrajectory,
    mission_end_time,
    plan_releases,
    segment_owner,
    without_holds,
)
from .window import (
    WindowData,
    build_window_model,
    continuous_guess,
    initial_intervals,
    initialize_window,
    reference_polynomials,
    set_window_data,
    window_key,
    window_scenario,
)

logger = logging.getLogger("pyomo_ucav")


class OnlinePlanner:
    """Trigger, region and replan callables for `pyomo_ucav.RollingHorizon` (module doc)."""

    def __init__(self, spec, base, offline, source="<online>"):
        from pyomo_ucav.horizon import Plan

        self.spec, self.base, self.source = spec, base, str(source)
        self.offline = offline
        held = HeldTrajectory(offline, spec.horizon.hold_s)
        self.plan = Plan(held.t0, held.t1, held, label="offline")
        self.vehicles = base.vehicle_names
        self.budget = spec.budget_s
        self.tau0 = spec.compute_time_s
        self.attempts = {}
        self.regions, self.windows = [], []
        self.announced = set()
        self.weapon_range_max = base.weapon.range_km[1]
        # window models and NLPs kept by structure and mesh, and the last mesh of each structure
        self.models = ModelCache(size=spec.window.kept_models)
        self.last_mesh = {}
        self.prepared = []  # the windows built ahead (`prepare`): times and seconds by stage
        self.allocations = {}  # event index -> the general control agent's decision (`allocate`)

    # ------------------------------------------------------------------ trigger (Definition 3)
    def situation_at(self, t):
        for k, ev in enumerate(self.spec.events):
            if ev.time_s > t:
                break
            if ev.allocate and k not in self.allocations:
                self.allocations[k] = self.allocate(k, ev)
        return Situation.build(self.spec, self.base, t, {k: a["targets"] for k, a in self.allocations.items()})

    def allocate(self, k, ev):
        """The general control agent's task allocation when event ``k`` becomes known (paper
        section 2, `allocation`): the open targets -- known after the event, not yet attacked on
        the executing plan -- to the members, each from its position on the plan at the event's
        time via the target to its withdrawal point (straight legs at the cruise-speed guess,
        plus the weighted eq (11) exposure to every threat known then). Made once per event, so
        the decision does not move with later plans. Returns the record kept in the result."""
        from ..allocation import assign, leg_costs, relative_threat_weight

        sit = Situation.build(self.spec, self.base, ev.time_s, {j: a["targets"] for j, a in self.allocations.items()})
        attacked = {r["target"] for r in plan_releases(self.plan) if r["time"] < ev.time_s}
        open_targets = [name for name in sit.targets if name not in attacked]
        at = self.plan(np.array([ev.time_s]))
        starts = [tuple(float(at[f"{v}.{c}"][0]) for c in "xyz") for v in self.vehicles]
        ends = [(w.x_km, w.y_km, w.z_km) for w in (self.base.vehicle(v).withdrawal for v in self.vehicles)]
        sites = [self.base.threat_site(th.name, th.type, th.position_km) for th in sit.threats]
        costs = leg_costs(
            starts,
            ends,
            [sit.targets[n] for n in open_targets],
            sites,
            self.base.mission.cruise_speed_guess_m_s,
            relative_threat_weight(self.base.weights),
        )
        per_row, total = assign(costs, partial=True) if open_targets else ([[] for _ in starts], 0.0)
        targets = {v: (open_targets[cols[0]] if cols else None) for v, cols in zip(self.vehicles, per_row)}
        left = [n for n in open_targets if n not in targets.values()]
        logger.info(
            "t=%.1f s: task allocation (event %d): %s%s",
            ev.time_s,
            k,
            targets,
            f"; left unassigned: {left}" if left else "",
        )
        return {
            "event": k,
            "time_s": ev.time_s,
            "targets": targets,
            "open_targets": open_targets,
            "attacked": sorted(attacked),
            "costs_s": costs,
            "cost_s": total,
            "left": left,
            "positions_km": dict(zip(self.vehicles, starts)),
        }

    def violations(self, plan, t, sit):
        """Causes (`Cause`) for which the plan from t on violates ``sit``."""
        step = self.spec.region.check_step_s
        end = mission_end_time(plan)  # not the held course after the withdrawal
        if t >= end:
            return []
        tt = np.unique(np.concatenate([np.arange(t, end, step), [end]]))
        vals = plan(tt)
        rels = plan_releases(plan)
        causes = []
        for v in self.vehicles:
            x, y, z = (vals[f"{v}.{k}"] for k in "xyz")
            for th in sit.threats:
                d = np.sqrt((x - th.position_km[0]) ** 2 + (y - th.position_km[1]) ** 2 + z**2)
                bad = d < th.clearance_km - 1e-6
                if bad.any():
                    # the window enforces clearance + the model's zone margin: time the violation by it
                    near = d < th.clearance_km + (self.base.threat_model.zone_margin_km if th.standoff_km else 0.0)
                    causes.append(
                        Cause(
                            "threat",
                            v,
                            th.name,
                            (*th.position_km, 0.0),
                            th.zone_radius_km,
                            th.standoff_km or self.base.threat_model.zone_margin_km,
                            float(tt[near][0]),
                            float(tt[near][-1]),
                            float(tt[np.argmin(d)]),
                            float(d.min()),
                            th.clearance_km,
                        )
                    )
            a = sit.assignments.get(v)
            r_d = self.spec.region.target_radius_km or self.weapon_range_max
            if a is not None and not any(release_matches(r, a) for r in rels):
                dh = np.hypot(x - a.position_km[0], y - a.position_km[1])
                causes.append(
                    Cause(
                        "target",
                        v,
                        a.target,
                        a.position_km,
                        r_d,
                        0.0,
                        float(t),
                        float(t),
                        float(tt[np.argmin(dh)]),
                        float(dh.min()),
                    )
                )
            stale = [r for r in rels if r["vehicle"] == v and r["time"] >= t and a is None]
            if stale:  # a release the member has no target for any more (a task allocation moved it)
                r = stale[0]
                dh = np.hypot(x - r["target_km"][0], y - r["target_km"][1])
                causes.append(
                    Cause(
                        "target",
                        v,
                        r["target"],
                        r["target_km"],
                        r_d,
                        0.0,
                        float(t),
                        float(t),
                        float(tt[np.argmin(dh)]),
                        float(dh.min()),
                    )
                )
        return causes

    def trigger(self, t, plan):
        self.settle(plan)
        sit = self.situation_at(t)
        for k in sit.detected:
            if k not in self.announced:
                self.announced.add(k)
                ev = self.spec.events[k]
                logger.info("t=%.1f s: event %d known (%s)", t, k, ev.description)
        if not sit.detected:
            return None
        causes = self.violations(plan, t, sit)
        if not causes:
            return None
        n = self.attempts.get(sit.detected, 0)
        if n >= self.spec.region.max_attempts:
            return None
        self.attempts[sit.detected] = n + 1
        return Event(float(t), sit, causes, n + 1)

    def interrupt(self, t, plan, event):
        """`RollingHorizon`'s interrupt: an event known at ``t`` that the region's ``event``
        did not know (a later entry of the scenario's events) and that the plan violates
        ends the region; it is handled as a trigger's (its own region from ``t``)."""
        if self.situation_at(t).detected == event.situation.detected:
            return None
        return self.trigger(t, plan)

    # ------------------------------------------------------------------ region (Definition 4)
    def region(self, event, t, plan):
        rs = self.spec.region
        step = rs.check_step_s
        tt = np.unique(np.concatenate([np.arange(t, plan.end, step), [plan.end]]))
        vals = plan(tt)
        parts = []
        for c in event.causes:
            xyz = np.column_stack([vals[f"{c.vehicle}.{k}"] for k in "xyz"])
            spec = replanning_region(tt, xyz, c.centre_km, c.r_d, c.delta_r, self.tau0)
            a, b = spec.t_start, spec.t_end
            if c.kind == "threat":  # ours: cover the whole violation, with a margin
                a, b = min(a, c.t_first - rs.edge_margin_s), max(b, c.t_last + rs.rejoin_room_s)
            else:  # ours: start before a release of the plan the new assignment makes obsolete
                asg = event.situation.assignments[c.vehicle]
                stale = [
                    r["time"]
                    for r in plan_releases(plan)
                    if r["vehicle"] == c.vehicle
                    and r["time"] >= t + self.tau0 + rs.edge_margin_s
                    and (asg is None or not release_matches(r, asg))
                ]
                if stale:
                    a = min(a, min(stale) - rs.edge_margin_s)
            parts.append({"cause": asdict(c), "eqs_13_15": asdict(spec), "t_start": a, "t_end": b})
        t_s = max(min(p["t_start"] for p in parts), t + self.tau0)
        t_e = max(max(p["t_end"] for p in parts), t_s + rs.min_length_s)
        end = mission_end_time(plan)
        t_e = min(t_e, end)  # a window must not fly past the withdrawal point
        # a region ending near the withdrawal runs to it: its last window ends the mission (a plan
        # that arrives there: not a window's held course, on which the formation never arrives)
        arrives = not getattr(plan.segments[segment_owner(plan, plan.end)][2], "contingency", False)
        final = rs.final_within_s is not None and end - t_e <= rs.final_within_s and arrives
        if final:
            t_e = end
        late = [p["cause"]["name"] for p in parts if p["cause"]["kind"] == "threat" and p["cause"]["t_first"] < t_s]
        rec = {
            "event_time": t,
            "attempt": event.attempt,
            "t_start": t_s,
            "t_end": t_e,
            "tau0_s": self.tau0,
            "parts": parts,
            "starts_inside_violation": late,
            "no_room": t_s >= t_e - 1e-9,
            "final": final,
        }
        self.regions.append(rec)
        if rec["no_room"]:  # no window: the horizon's loop runs none for it
            logger.warning(
                "event at %.1f s (attempt %d): no replanning region, it would start at "
                "%.1f s, after the mission's end at %.1f s; the plan continues",
                t,
                event.attempt,
                t_s,
                t_e,
            )
        if late:
            logger.warning("region [%.1f, %.1f]: starts after the plan already violates %s", t_s, t_e, late)
        return t_s, t_e

    # ------------------------------------------------------------------ replan (window problem)
    def window_releases(self, sit, plan, t0, t1, rejoin, x0):
        """Releases the window [t0, t1] must contain, in time order: [(vehicle, Assignment, t_guess)]."""
        rels = plan_releases(plan)
        w = self.spec.window
        out = []
        for v in self.vehicles:
            a = sit.assignments.get(v)
            if a is None:
                continue
            matching = [r for r in rels if release_matches(r, a)]
            if any(r["time"] < t0 for r in matching):
                continue  # already flown
            inside = [r for r in matching if t0 <= r["time"] < t1]
            if inside:
                out.append((v, a, inside[0]["time"]))
                continue
            if any(r["time"] >= t1 for r in matching):
                continue  # stays in the plan after the window
            dh = math.hypot(x0[v]["x"] - a.position_km[0], x0[v]["y"] - a.position_km[1])
            gap = max(0.0, dh - 0.8 * self.weapon_range_max)
            room = t1 - t0 - 2.0 * w.min_phase_s
            need = gap / max(0.8 * x0[v]["v"], 1e-3)
            if rejoin or need <= room:
                out.append((v, a, t0 + w.min_phase_s + min(need + 1.0, room)))
        out.sort(key=lambda r: r[2])
        # keep the guessed times inside the window and min_phase_s apart
        lo, hi = t0 + w.min_phase_s, t1 - w.min_phase_s
        fixed, last = [], lo - w.min_phase_s
        for v, a, tg in out:
            tg = min(max(tg, lo, last + 0.5 * w.min_phase_s), hi)
            fixed.append((v, a, tg))
            last = tg
        return fixed

    def replan(self, event, t0, t1, state0, plan, budget, rejoin):
        """Solve the window [t0, t1] (module doc); its record is appended to ``self.windows``."""
        start = time.perf_counter()
        info = {"t0": t0, "t1": t1, "rejoin": rejoin}
        self.windows.append(info)  # one entry per call, in the engine's record order
        try:
            return self._replan(event, t0, t1, state0, plan, budget, rejoin, info, start)
        except Exception as err:
            info.update(error=f"{type(err).__name__}: {err}", wall_s=time.perf_counter() - start)
            raise

    def prepare(self, event, t0, t1, state0, plan, rejoin):
        """`RollingHorizon`'s prepare: the next window's problem built ahead, from the plan as it
        stands once the window before is decided (the state at ``t0`` that window will start
        from): its model on its first mesh, its NLP and templates go into the kept models
        (`pyomo_ucav.prepare_hp`), so the window itself only writes its data and solves.
        Sequential planning prepares the first agent's (the others plan against its result).
        Deterministic: what is built depends on the plan alone. Returns the seconds by stage."""
        if not self.spec.window.reuse_models:
            return {}
        start = time.perf_counter()
        clock = self._replan(event, t0, t1, state0, plan, self.budget, rejoin, {}, start, prepare=True)
        self.prepared.append({"t0": t0, "t1": t1, "seconds": clock, "wall_s": time.perf_counter() - start})
        return clock

    def _replan(self, event, t0, t1, state0, plan, budget, rejoin, info, start, prepare=False):
        import pyomo_ucav

        w = self.spec.window
        # what is known when the window is computed (an event after the region's, which the
        # plan did not violate, is known to the windows after it)
        now = self.situation_at(max(t0 - budget, event.time))
        if now.detected != event.situation.detected:
            event = dataclasses.replace(event, situation=now)
        x0 = {v: {s: float(state0[f"{v}.{s}"][0]) for s in STATES} for v in self.vehicles}
        executing = plan
        plan = without_holds(plan)  # rejoin, track and guess the plan, not a held course
        # the window ends on the path of the plan that follows it (owner of t1), shift seconds late
        ref_traj = plan.segments[segment_owner(plan, t1)][2]
        releases = self.window_releases(event.situation, plan, t0, t1, rejoin, x0)
        wscn, spans, releases = window_scenario(self.base, event.situation, t0, t1, releases, w)
        # the last window of a region that runs to the withdrawal ends the mission (`region`)
        region = self.regions[-1] if self.regions else {}
        final = bool(rejoin and region.get("final") and abs(t1 - region["t_end"]) < 1e-9)
        ctx = _Window(event, t0, t1, rejoin, x0, plan, ref_traj, wscn, spans, releases, start + budget, final)
        info["reference"] = ref_traj
        info["final"] = final
        if prepare:
            from ..sequential import agent_order

            first = agent_order(self.base)[:1] if w.architecture == "sequential" else self.vehicles
            return self._solve_members(ctx, first, prepare=True)
        if w.architecture == "sequential":
            return self._replan_sequential(ctx, executing, info, start)
        agent = self._solve_members(ctx, self.vehicles)
        info.update(agent.info)
        info["wall_s"] = time.perf_counter() - start
        if not agent.ok:
            return pyomo_ucav.WindowPlan(
                False,
                None,
                status=agent.status,
                iterations=agent.iterations,
                info=info,
                reason=agent.reason,
                meshes=agent.meshes,
            )
        # past t1 the window holds course until a later window (or, for the last, the rejoined
        # plan's tail, `settle`) takes over: a refused window then leaves no gap. A final window
        # has arrived: it holds course past the withdrawal as the offline plan does
        if final:
            held = HeldTrajectory(agent.traj, max(executing.end - agent.traj.t1, 0.0))
            info["t_final"] = agent.traj.t1
        else:
            held = ContingencyHold(agent.traj, executing.end)
        info["trajectory"] = held
        return pyomo_ucav.WindowPlan(
            True,
            held,
            status=agent.status,
            objective=agent.objective,
            iterations=agent.iterations,
            info=info,
            meshes=agent.meshes,
            valid_until=executing.end,
        )

    def _replan_sequential(self, ctx, executing, info, start):
        """The window planned agent by agent (paper section 2, `sequential`): the leader's window
        problem first, then each follower's with the window plans of those before it as data
        (`escort.Escort`: R_safe to their tracks at its nodes, eq (8) against them). The window
        is used only if every agent's plan is, and their union flies (`flycheck.fly_check` of
        the formation: separation between the agents included)."""
        import pyomo_ucav

        from ..escort import Escort
        from ..objective import weighted_objective
        from ..sequential import agent_order, formation_objective, formation_terms

        w, sit = self.spec.window, ctx.event.situation
        agents, missions = {}, {}
        for name in agent_order(self.base):
            escort = Escort.from_missions(missions) if missions else None
            agent = agents[name] = self._solve_members(ctx, [name], escort)
            if escort is not None:  # what it planned against: the plans sent to it (their polynomials)
                agent.info["against_plans"] = {n: m.to_dict() for n, m in missions.items()}
            if not agent.ok:
                break
            missions[name] = mission(agent.sol, [name])
        info["architecture"] = "sequential"
        info["agents"] = {
            name: {k: v for k, v in a.info.items() if k != "solution"}  # in info["solution"]
            for name, a in agents.items()
        }
        info["meshes"] = sum(a.meshes for a in agents.values())
        info["mesh_history"] = [
            {"agent": name, **h} for name, a in agents.items() for h in a.info.get("mesh_history", [])
        ]
        info["hp_s"] = sum(a.info.get("hp_s") or 0.0 for a in agents.values())
        info["hp_reason"] = {name: a.info.get("hp_reason") for name, a in agents.items()}
        iterations = sum(a.iterations for a in agents.values())
        meshes = info["meshes"]
        failed = next(((n, a) for n, a in agents.items() if not a.ok), None)
        if failed is not None:
            info["wall_s"] = time.perf_counter() - start
            return pyomo_ucav.WindowPlan(
                False,
                None,
                status=failed[1].status,
                iterations=iterations,
                info=info,
                reason=f"agent {failed[0]}: " + (failed[1].reason or f"solver status {failed[1].status!r}"),
                meshes=meshes,
            )
        # the formation's window: every agent's plan, checked together (separation between them).
        # A final window: each agent arrives at its own free time (a later agent keeps its own
        # t_f, `escort`) and holds course after it, to the last one's arrival and past it as the
        # joint final window does; its bounds and envelope are checked to its own arrival
        ends = None
        if ctx.final:
            last = max(a.traj.t1 for a in agents.values())
            tail = max(executing.end - last, 0.0)
            parts = [HeldTrajectory(a.traj, last - a.traj.t1 + tail) for a in agents.values()]
            traj = FormationTrajectory(parts, "replan@%.1f" % ctx.t0)
            ends = traj.arrival  # each part's own end (`HeldTrajectory.arrival`)
            info["t_final"] = last
        else:
            traj = FormationTrajectory([a.traj for a in agents.values()], "replan@%.1f" % ctx.t0)
        t_c = time.perf_counter()
        fly = fly_check(
            traj,
            ctx.scenario,
            ctx.t0,
            info["t_final"] if ctx.final else ctx.t1,
            threats=sit.threats,
            envelope_tol=w.fly_tolerance,
            interval_times=traj.interval_times(),
            ends=ends,
        )
        info["fly_s"] = sum(a.info.get("fly_s", 0.0) for a in agents.values()) + time.perf_counter() - t_c
        info["fly_check"] = _fly_record(fly)
        # the formation's eq (12) over the window: the window's length once, the other terms summed
        objs = {name: a.info["objective"] for name, a in agents.items()}
        terms = formation_terms(list(objs.values()))
        wts = self.base.weights
        info.update(
            objective={
                "J": formation_objective(terms, wts),
                "terms": terms,
                "agents": objs,
                "J_paper": weighted_objective(
                    wts, terms["time"], terms["threat"], terms["collision"], terms["cooperative_time"], 1.0
                ),
            },
            nlp_objective=sum(a.objective for a in agents.values()),
            terminal_cost=sum(a.info["terminal_cost"] for a in agents.values()),
            shift_s={v: x for a in agents.values() for v, x in a.info["shift_s"].items()},
            standoff_cut={k: x for a in agents.values() for k, x in a.info["standoff_cut"].items()},
            solution={
                "architecture": "sequential",
                "vehicles": {v: ph for a in agents.values() for v, ph in a.sol["vehicles"].items()},
                "agents": {name: a.sol for name, a in agents.items()},
                "releases": sorted((r for a in agents.values() for r in a.sol["releases"]), key=lambda r: r["time"]),
            },
        )
        info["release_result"] = info["solution"]["releases"]
        info["wall_s"] = time.perf_counter() - start
        status = agents[next(iter(agents))].status
        if not fly.ok:
            return pyomo_ucav.WindowPlan(
                False,
                None,
                status=status,
                iterations=iterations,
                info=info,
                reason="the agents' plans together do not fly: " + "; ".join(fly.failures),
                meshes=meshes,
            )
        held = traj if ctx.final else ContingencyHold(traj, executing.end)
        info["trajectory"] = held
        return pyomo_ucav.WindowPlan(
            True,
            held,
            status=status,
            objective=info["nlp_objective"],
            iterations=iterations,
            info=info,
            meshes=meshes,
            valid_until=executing.end,
        )

    def _solve_members(self, ctx, members, escort=None, prepare=False):
        """The window problem of ``members`` (all of them: the joint window; one agent in
        sequential planning, with the ``escort`` of the agents before it) solved and judged:
        accepted only if its dynamics error passes ``window.accept_tol`` and its plan flies.
        ``prepare``: only built ahead (`prepare`); returns `pyomo_ucav.prepare_hp`'s seconds."""
        import pyomo_ucav

        sit, w, t0, t1 = ctx.event.situation, self.spec.window, ctx.t0, ctx.t1
        plan, x0, rejoin = ctx.plan, ctx.x0, ctx.rejoin
        info = {}
        ref = reference_polynomials(ctx.ref_traj, t1, w.max_shift_s, members, t1 - t0 - w.min_phase_s)
        wscn, bounds_t, releases = ctx.scenario, ctx.spans, ctx.releases
        if list(members) != list(self.vehicles):  # one agent's problem: the formation's window
            # scenario restricted to it (`Scenario.for_members`), its phases cut at its own releases
            cuts = [t0] + [bounds_t[q][1] for q, r in enumerate(releases) if r[0] in members] + [t1]
            wscn = wscn.for_members(list(members))
            bounds_t = list(zip(cuts[:-1], cuts[1:]))
            releases = [r for r in releases if r[0] in members]
        hard = rejoin and w.rejoin == "hard" and not ctx.final
        weight = w.rejoin_weight if rejoin else w.terminal_weight
        popups = [th for th in sit.threats if th.standoff_km]
        # standoff radius per member: R_zone + dR_d + margin, or less if the window starts closer
        # (then "no closer than at the start"); none if it starts inside the zone itself
        margin = self.base.threat_model.zone_margin_km
        radius, skipped = {}, []
        for th in popups:
            for v in members:
                d0 = math.dist((x0[v]["x"], x0[v]["y"], x0[v]["z"]), (*th.position_km, 0.0))
                r = th.clearance_km + margin
                if d0 <= th.zone_radius_km:
                    skipped.append((v, th.name))
                elif d0 < r:
                    radius[v, th.name] = d0 - 1e-3
                    skipped.append((v, th.name, "reduced to %.3f km" % (d0 - 1e-3)))
                else:
                    radius[v, th.name] = r
        commanded = [a.commanded_time_s is not None for _, a, _ in releases]
        # the structure is built once per key; each window writes its data (pyomo_ucav.reuse).
        # An agent planned against others' window plans has their tracks in its expressions:
        # its structure is its own (never kept)
        length = None
        if ctx.final:  # its length free, up to the executing plan's end
            f0, f1 = w.final_length
            length = (f0 * (t1 - t0), max(min(f1 * (t1 - t0), plan.end - t0), t1 - t0))
        data = WindowData(
            wscn,
            t0,
            t1,
            x0,
            ref,
            radius,
            bounds_t,
            track=lambda tt: continuous_guess(plan, tt, t0, t1),
            length_range=length,
        )
        key = window_key(wscn, hard, weight, popups, radius, commanded, final=ctx.final)
        build = lambda: build_window_model(  # noqa: E731
            wscn, hard, weight, popups, radius, commanded, w, escort=escort, final=ctx.final
        )
        reuse = pyomo_ucav.Reuse(
            self.models if w.reuse_models and escort is None else None, key, lambda m: set_window_data(m, data)
        )
        # the d/dtau start values only for a solver that sees them (cyipopt eliminates them)
        guess = lambda m: initialize_window(
            m,
            wscn,
            plan,
            bounds_t,
            releases,
            t0,  # noqa: E731
            derivatives=self.base.solver.name != "cyipopt",
        )
        # the first mesh: the last window's of the same structure (its final mesh, in normalised
        # phase time), else uniform; the meshes depend on the problem sequence, not the clock
        meshes = self.last_mesh.get(key) if w.start_mesh == "previous" and escort is None else None
        if meshes is None:
            meshes = {
                f"phase[{p + 1}].t": pyomo_ucav.Mesh.uniform(k, w.degree)
                for p, k in enumerate(initial_intervals(bounds_t, w.interval_s))
            }
        info["start_mesh"] = "previous" if meshes is self.last_mesh.get(key) else "uniform"
        options = {**self.base.solver.options, **w.solver_options}
        # meshes decided by the error and the refinement budget alone (deterministic); the wall
        # clock only enforces the deadline (IPOPT's max_wall_time, and the engine's budget check)
        config = pyomo_ucav.HPConfig(
            tol=w.tol,
            degree_range=tuple(w.node_range),
            strategy="curvature",
            max_iterations=w.max_refinements + 1,
            solver=self.base.solver.name,
            options=options,
            path_points=w.path_points,
            warm_options={**self.base.solver.warm_options, **w.warm_options},
            select=_WindowSelection(w.accept_tol),
            nlp=w.nlp,
            progress_ratio=w.progress_ratio,
            # no end_bounds (the offline plans' choice, `protocol.plan_spec`): a window's plan is
            # flown with its controls clipped to their bounds (`PiecewiseTrajectory`) and judged
            # by the fly check; with the rows case 2's second window took 48 IPOPT iterations, not 39
        )
        if prepare:
            return pyomo_ucav.prepare_hp(build, mesh=meshes, config=config, reuse=reuse) if reuse.cache else {}
        checks = {}  # mesh iteration -> (solution, trajectory, fly check, its seconds)

        def check(model, iteration):  # the plan of a solved mesh, flown (`flycheck.fly_check`)
            if iteration not in checks:
                t_c = time.perf_counter()
                sol = extract(model, wscn, objective=False)  # the cost only for the plan used
                traj = PiecewiseTrajectory(sol, sit.targets, "replan@%.1f" % t0, control_bounds=bounds(wscn))
                fly = fly_check(
                    traj,
                    wscn,
                    t0,
                    traj.t1 if ctx.final else t1,  # a final window: to its own end
                    threats=sit.threats,
                    envelope_tol=w.fly_tolerance,
                    interval_times=traj.interval_times(),
                )
                checks[iteration] = (sol, traj, fly, time.perf_counter() - t_c)
            return checks[iteration]

        # refine_until = "flies": a mesh whose dynamics error passes acceptance and whose plan
        # flies is used as it is (more refinement would only buy accuracy the check does not need)
        accept = (
            (lambda model, row: row.max_dynamics <= w.accept_tol and check(model, row.iteration)[2].ok)
            if w.refine_until == "flies"
            else None
        )
        hp = pyomo_ucav.solve_hp(
            build,
            mesh=meshes,
            config=config,
            initialize=guess,
            accept=accept,
            verbose=False,
            deadline=ctx.deadline,
            reuse=reuse,
        )
        res = hp.result
        if res is not None and res.ok and escort is None:
            self.last_mesh[key] = dict(hp.meshes)
        info["hp_s"] = hp.total_time
        info.update(
            {
                "rejoin_mode": ("hard" if hard else "soft") if rejoin else None,
                "releases": [
                    {
                        "vehicle": v,
                        "target": a.target,
                        "target_km": a.position_km,
                        "commanded_time_s": a.commanded_time_s,
                        "guess_s": tg,
                    }
                    for v, a, tg in releases
                ],
                "standoff_skipped": skipped,
                "hp_reason": hp.reason,
                "meshes": len(hp.history),
                "mesh_history": [
                    {
                        "iteration": h.iteration,
                        "points": h.n_collocation,
                        "variables": h.n_variables,
                        "constraints": h.n_constraints,
                        "status": h.status,
                        "max_error": measured(h.max_error),  # None: not estimated
                        "max_dynamics": measured(h.max_dynamics),
                        "max_path": measured(h.max_path),
                        "ipopt": h.ipopt_iterations,
                        "build_s": h.build_time,
                        "solve_s": h.solve_time,
                        "error_s": h.error_time,
                    }
                    for h in hp.history
                ],
                "state0": {v: x0[v] for v in members},
                "reference_label": getattr(ctx.ref_traj, "label", ""),
                "reference_fit_error": ref["fit_error"],
                "shift_range_s": ref["range"],
            }
        )
        if escort is not None:
            info["against"] = list(escort.names)
            info["track_fit_error_km"] = {tr.name: tr.fit_error_km for tr in escort.tracks}
        out = _Solved(
            members,
            hp=hp,
            info=info,
            iterations=sum(h.ipopt_iterations or 0 for h in hp.history),
            meshes=len(hp.history),
        )
        if res is None or not res.ok:
            out.status = res.status if res else "error"  # the engine reports the status
            return out
        out.status = res.status
        # the worst relative cut 1 - d^2/r^2 of each sudden threat's standoff (0: kept)
        info["standoff_cut"] = {
            f"{i}/{k}": float(pyo.value(hp.model.standoff_slack[i, k])) for i in members for k in hp.model.POPUP
        }
        # used only if it flies: dynamics error within tolerance, bounds and eq (6) between the nodes
        selected = hp.selected if hp.selected is not None else len(hp.history) - 1
        inside = sum(c[3] for c in checks.values())  # fly checks run by `accept` (in hp_s)
        sol, traj, fly, _ = check(hp.model, selected)
        info["fly_s"] = sum(c[3] for c in checks.values()) - inside  # the one after the hp loop
        info["fly_checks"] = len(checks)
        info["fly_check"] = _fly_record(fly)
        why = []
        # the estimate of the mesh whose solution is returned (a later mesh may have failed): its
        # dynamics error; the path constraints are judged by the fly check, against the true
        # limits on its fine grid (the window's own envelope rows are backed off)
        err = max((float(np.max(e.dynamics)) for e in (hp.errors or {}).values()), default=math.nan)
        if not err <= w.accept_tol:
            why.append("dynamics error %.2e > window.accept_tol %g after %d meshes" % (err, w.accept_tol, out.meshes))
        why += fly.failures
        if why:
            out.reason = "does not fly: " + "; ".join(why)
            return out
        sol["objective"] = objective_terms(hp.model, wscn)
        info.update(
            objective=sol["objective"],
            nlp_objective=res.objective,
            terminal_cost=pyo.value(hp.model.window_terminal),
            shift_s={v: pyo.value(hp.model.shift[v]) for v in members},
            solution=sol,
            release_result=sol["releases"],
        )
        out.ok, out.sol, out.traj, out.objective = True, sol, traj, res.objective
        return out

    # ------------------------------------------------------------------ the loop
    def run(self, verbose=True):
        """Run `pyomo_ucav.RollingHorizon` over the whole plan; returns its `HorizonResult`."""
        from pyomo_ucav.horizon import RollingHorizon

        h = self.spec.horizon
        rh = RollingHorizon(
            self.plan,
            self.trigger,
            self.region,
            self.replan,
            horizon=h.horizon_s,
            execution=h.execution_s,
            budget=self.budget,
            check_every=h.check_every_s,
            verbose=verbose,
            interrupt=self.interrupt,
            prepare=self.prepare if self.spec.window.prepare_ahead else None,
        )
        res = rh.run()
        self.settle(self.plan)
        return res

    def settle(self, plan):
        """Splice the tail behind every newly accepted rejoin window: the plan it rejoined, shifted.

        The window ended on the plan's path at ``t1 - shift`` (`build_window_model`);
        from ``t1`` on the formation flies that plan ``shift`` seconds late, with
        the masses offset by the window's (fuel, releases).  Called by the trigger
        before it looks at the plan, and after the run.
        """
        owners = {id(seg[2]) for seg in plan.segments}
        for w in self.windows:
            traj = w.get("trajectory")
            if not w["rejoin"] or w.get("final") or w.get("settled") or traj is None or id(traj) not in owners:
                continue
            w["settled"] = True
            t1, ref = w["t1"], w["reference"]
            end = traj(np.array([t1]))
            dm = {
                v: float(end[f"{v}.m"][0] - ref(np.array([t1 - w["shift_s"][v]]))[f"{v}.m"][0]) for v in self.vehicles
            }
            w["mass_offset_kg"] = {v: 1e3 * x for v, x in dm.items()}
            tail = ShiftedTrajectory(ref, w["shift_s"], dm, t1)
            w["tail"] = tail.label
            plan.splice(t1, plan.end, tail, tail.label)


# ============================================================================== window model
@dataclass(frozen=True)
class _WindowSelection:
    """Which mesh an unconverged window returns (`HPConfig.select`): one whose dynamics error
    passes ``window.accept_tol`` before one that does not, then the smallest path error
    (of the backed-off rows: the overshoot the fly check will judge), then the smallest
    dynamics error."""

    accept_tol: float

    def __call__(self, row):
        return (not row.max_dynamics <= self.accept_tol, row.max_path, row.max_dynamics)


@dataclass(frozen=True)
class _Window:
    """What every agent's problem of one window shares: the event, the window, the start
    state, the executing plan (holds cut back), the plan it rejoins, the formation's window
    scenario (`window_scenario`) with its guessed phase spans and the releases it must
    contain in phase order, the deadline."""

    event: Event
    t0: float
    t1: float
    rejoin: bool
    x0: dict
    plan: object
    ref_traj: object
    scenario: object
    spans: list
    releases: list
    deadline: float
    final: bool = False  # the window ends the mission (at the withdrawal, `region`)


@dataclass
class _Solved:
    """One window problem (the formation's, or one agent's) solved and judged (`_solve_members`)."""

    members: list
    hp: object = None
    info: dict = None
    iterations: int = 0
    meshes: int = 0
    ok: bool = False
    status: str = "error"
    reason: str | None = None
    objective: float | None = None
    sol: dict | None = None
    traj: object = None


def _fly_record(fly):
    return {
        "ok": fly.ok,
        "excess": fly.excess,
        "failures": fly.failures,
        "position_departure_m": fly.position_departure_m,
        "min_zone_clearance_km": measured(fly.min_zone_clearance_km),  # None: no zone
        "min_separation_km": measured(fly.min_separation_km),  # None: one member
    }
