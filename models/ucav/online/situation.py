"""What is known at a time (threats, targets, assignments), triggers' causes and the replanning
region (eqs 13-15).

Part of `models.ucav.online` (the package doc describes the method).
"""

from __future__ import annotations

import logging
import math
from dataclasses import dataclass

import numpy as np


logger = logging.getLogger("pyomo_ucav")


MATCH_KM = 1e-3  # a release matches an assignment when aimed within 1 m of the target's position


# ============================================================================== situation
@dataclass(frozen=True)
class ThreatInfo:
    """A known threat: position (x, y) km, zone radius, and the standoff dR_d of a sudden one."""

    name: str
    type: str
    kind: str
    position_km: tuple
    zone_radius_km: float
    standoff_km: float | None = None  # None: an offline threat
    detected_s: float | None = None

    @property
    def clearance_km(self):
        """Distance a plan must keep: R_zone + dR_d for a sudden threat, R_zone otherwise."""
        return self.zone_radius_km + (self.standoff_km or 0.0)


@dataclass(frozen=True)
class Assignment:
    vehicle: str
    target: str
    position_km: tuple
    commanded_time_s: float | None


@dataclass(frozen=True)
class Situation:
    """What the formation knows at a time: threats, targets, assignments (offline + events so far)."""

    detected: tuple
    threats: tuple
    targets: dict
    assignments: dict

    @classmethod
    def build(cls, spec, base, t, allocations=None):
        """The situation at ``t``: the offline scenario plus every event known by then.

        ``allocations``: ``{event index: {vehicle: target or None}}``, the general control
        agent's decisions for the events with ``allocate`` (the planner makes them once, when
        the event becomes known: `OnlinePlanner.situation_at`); an event not in it leaves the
        assignments as they were."""
        types = base.threat_types
        threats = [
            ThreatInfo(th.name, th.type, types[th.type].kind, tuple(th.position_km), types[th.type].zone_radius_km)
            for th in base.threats
        ]
        targets = {tg.name: tuple(tg.position_km) for tg in base.targets}
        assignments = {
            v.name: (Assignment(v.name, v.target, targets[v.target], v.release_time_s) if v.target else None)
            for v in base.vehicles
        }
        detected = []
        for k, ev in enumerate(spec.events):
            if ev.time_s > t:
                break
            detected.append(k)
            for th in ev.threats:
                dr = th.standoff_km if th.standoff_km is not None else spec.region.standoff_km
                threats.append(
                    ThreatInfo(
                        th.name,
                        th.type,
                        types[th.type].kind,
                        tuple(th.position_km),
                        types[th.type].zone_radius_km,
                        dr,
                        ev.time_s,
                    )
                )
            for tg in ev.targets:
                targets[tg.name] = tuple(tg.position_km)
            for name in ev.remove_targets:  # withdrawn: an assignment on it ends
                targets.pop(name, None)
                for vname, a in list(assignments.items()):
                    if a is not None and a.target == name:
                        assignments[vname] = None
            chosen = dict(ev.assign)
            if ev.allocate and allocations is not None and k in allocations:
                chosen = allocations[k]
            for vname, tname in chosen.items():
                old = assignments.get(vname)
                if tname is None:
                    assignments[vname] = None
                    continue
                keep_tic = old is not None and old.target == tname and old.position_km == targets[tname]
                assignments[vname] = Assignment(
                    vname, tname, targets[tname], old.commanded_time_s if keep_tic else None
                )
            # a target that moved moves every assignment on it; t_ic no longer applies
            for vname, a in list(assignments.items()):
                if a is not None and targets[a.target] != a.position_km:
                    assignments[vname] = Assignment(vname, a.target, targets[a.target], None)
        return cls(tuple(detected), tuple(threats), targets, assignments)


def release_matches(release, assignment):
    return (
        release["vehicle"] == assignment.vehicle and math.dist(release["target_km"], assignment.position_km) < MATCH_KM
    )


# ============================================================================== region, eqs 13-15
def arc_length(t, xyz):
    """Cumulative 3-D path length [km] of positions ``xyz`` (n x 3) at times ``t``."""
    step = np.linalg.norm(np.diff(np.asarray(xyz, float), axis=0), axis=1)
    return np.concatenate([[0.0], np.cumsum(step)])


@dataclass
class RegionSpec:
    """The replanning region of one cause (Definition 4): lengths [km] along the path, times [s]."""

    d_i: float  # eq (13): 2 (r_d + dR_d)
    T_d: float  # arc length of the plan's point closest to the threat (target)
    t_Td: float
    x0_v0_tau0: float  # x_0 + v_0 tau_0
    S_0: float  # eq (14)
    S_f: float  # eq (15)
    t_start: float
    t_end: float
    branch: str  # "T_d - d_i/2" or "x_0 + v_0 tau_0" (which case of eq 14)
    v0_km_s: float


def replanning_region(t, xyz, centre_km, r_d, delta_r, tau0):
    """Eqs (13)-(15) along a planned path.

    ``t`` (n,) and ``xyz`` (n x 3, km) sample the member's plan from the
    current time ``t[0]`` (its position x_0) on; ``centre_km`` is the threat
    (target) position T_d on the ground; ``r_d`` its action radius, ``delta_r``
    the safe distance dR_d, ``tau0`` the replanning computing time.
    """
    t, xyz = np.asarray(t, float), np.asarray(xyz, float)
    s = arc_length(t, xyz)
    c = np.asarray(centre_km, float)
    k = int(np.argmin(np.linalg.norm(xyz - c[None, :], axis=1)))
    T_d = float(s[k])
    d_i = 2.0 * (r_d + delta_r)  # > 2 r_d + dR_d (eq 13) for dR_d > 0
    v0 = float((s[1] - s[0]) / (t[1] - t[0])) if len(t) > 1 else 0.0
    early = v0 * tau0  # x_0 = s(t[0]) = 0
    if early <= T_d - d_i / 2.0:
        S_0, branch = T_d - d_i / 2.0, "T_d - d_i/2"
    else:
        S_0, branch = early, "x_0 + v_0 tau_0"
    S_f = S_0 + d_i
    to_t = lambda S: float(np.interp(S, s, t)) if S <= s[-1] else float(t[-1])  # noqa: E731
    return RegionSpec(d_i, T_d, float(t[k]), early, S_0, S_f, to_t(S_0), to_t(S_f), branch, v0)


# ============================================================================== planner
@dataclass
class Cause:
    """Why the trigger fired: a member's plan violates a threat's clearance or misses an assignment."""

    kind: str  # "threat" or "target"
    vehicle: str
    name: str
    centre_km: tuple
    r_d: float
    delta_r: float
    t_first: float
    t_last: float
    t_closest: float
    distance_km: float  # threat: min slant range; target: min horizontal distance
    required_km: float | None = None


@dataclass
class Event:
    """A trigger event (Definition 3): when, the situation, and the causes."""

    time: float
    situation: Situation
    causes: list
    attempt: int

    def __repr__(self):
        return "Event(t=%.1f, %s)" % (self.time, ", ".join(f"{c.kind} {c.name} for {c.vehicle}" for c in self.causes))

    def __str__(self):
        return "%.1f s %s" % (self.time, ",".join(sorted({c.name for c in self.causes})))
