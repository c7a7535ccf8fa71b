"""Task allocation of the general control agent (paper section 2, Figs 1-2): targets to aircraft.

The general control agent assigns the targets to the formation's members before
any trajectory is planned, from a cost estimate of each (aircraft, target) pair:

    c_ij = (straight-line flight time start_i -> target_j -> withdrawal_i at cruise speed)
           + w_threat * (integral of the joint threat probability, eq 10, along that path)

in seconds, the two time-like terms of eq (12) (the threat integral is eq 11 on
the straight path).  The assignment minimises the total cost with
`scipy.optimize.linear_sum_assignment` (Hungarian method) on the matrix whose
rows are aircraft *slots*: each aircraft appears ``capacity`` times, so an
aircraft may take up to ``capacity`` targets; with fewer targets than slots the
aircraft left without one escort.  More targets than slots is an error offline; online
(`assign`'s ``partial``) the cheapest targets are taken and the others left, logged.

Chosen by us (the paper names the agent's task, not its method): the cost is a
straight-line estimate, as a planner's first guess is (`guess.straight_line_plan`
also flies straight lines); a scenario may fix the assignment instead
(``vehicles[k].target``).
"""

from dataclasses import dataclass

import numpy as np
from scipy.optimize import linear_sum_assignment

from . import threats

PATH_SAMPLES = 200  # points per straight leg for the threat integral (trapezoid)


@dataclass(frozen=True)
class Allocation:
    """The general control agent's decision: ``targets[vehicle]`` (a tuple, maybe empty), costs."""

    targets: dict
    cost_s: float  # total estimated cost [s]
    costs: np.ndarray  # (vehicles, targets) pair costs [s]
    vehicles: tuple
    target_names: tuple


def leg_cost_s(start_km, via_km, end_km, speed_m_s, sites, threat_weight=1.0, samples=PATH_SAMPLES):
    """Estimated cost [s] of flying start -> via -> end straight at ``speed_m_s``: time + weighted eq (11)."""
    total = 0.0
    for a, b in ((start_km, via_km), (via_km, end_km)):
        a, b = np.asarray(a, float), np.asarray(b, float)
        length_m = 1e3 * float(np.linalg.norm(b - a))
        duration = length_m / speed_m_s
        total += duration
        if sites and duration > 0.0:
            s = np.linspace(0.0, 1.0, samples)
            p = 1e3 * (a[None, :] + s[:, None] * (b - a)[None, :])
            prob = threats.joint_probability(
                sites, p[:, 0], p[:, 1], np.maximum(p[:, 2], 0.0), np.full(samples, speed_m_s)
            )
            total += threat_weight * float(np.trapezoid(prob, s * duration))
    return total


def leg_costs(starts_km, ends_km, targets_km, sites, speed_m_s, threat_weight):
    """(aircraft x targets) matrix of `leg_cost_s`: aircraft i from ``starts_km[i]`` via target j
    to ``ends_km[i]`` (the general control agent's estimate, offline from the start points,
    online from the positions when an event is known)."""
    out = np.empty((len(starts_km), len(targets_km)))
    for i, (start, end) in enumerate(zip(starts_km, ends_km)):
        for j, target in enumerate(targets_km):
            out[i, j] = leg_cost_s(start, target, end, speed_m_s, sites, threat_weight)
    return out


def relative_threat_weight(weights):
    """omega_2 / omega_1 of eq (12): the threat term's weight relative to the time term's (1
    without a time term), so that a leg's cost is in seconds."""
    return weights.threat / weights.time if weights.time > 0 else 1.0


def cost_matrix(scenario, target_names=None, threat_weight=None, speed_m_s=None):
    """(vehicles x targets) matrix of `leg_cost_s` for ``scenario`` (default: all its targets).

    ``threat_weight`` defaults to omega_2 / omega_1 of eq (12) (the threat term's weight
    relative to the time term); ``speed_m_s`` to the mission's cruise-speed guess.
    """
    weight = relative_threat_weight(scenario.weights) if threat_weight is None else threat_weight
    speed = scenario.mission.cruise_speed_guess_m_s if speed_m_s is None else speed_m_s
    names = tuple(target_names if target_names is not None else (t.name for t in scenario.targets))
    return leg_costs(
        [(v.start.x_km, v.start.y_km, v.start.z_km) for v in scenario.vehicles],
        [(v.withdrawal.x_km, v.withdrawal.y_km, v.withdrawal.z_km) for v in scenario.vehicles],
        [scenario.target(name).position_km for name in names],
        scenario.threat_sites(),
        speed,
        weight,
    )


def assign(costs, capacity=1, partial=False):
    """Minimum-cost assignment of columns (targets) to rows (aircraft), each row taking at most
    ``capacity`` columns and every column assigned; returns (list of column lists per row, cost).

    ``partial``: more columns than slots is allowed; then every slot takes one column, the
    set of columns of least total cost (the others are left unassigned)."""
    costs = np.asarray(costs, float)
    n_rows, n_cols = costs.shape
    if capacity < 1:
        raise ValueError("capacity must be >= 1, got %r" % (capacity,))
    if n_cols > capacity * n_rows and not partial:
        raise ValueError("%d targets for %d aircraft taking at most %d each" % (n_cols, n_rows, capacity))
    if not np.all(np.isfinite(costs)):
        raise ValueError("the cost matrix has non-finite entries")
    slots = np.repeat(costs, capacity, axis=0)  # row r*capacity + k: the k-th target of aircraft r
    rows, cols = linear_sum_assignment(slots)
    out = [[] for _ in range(n_rows)]
    for r, c in sorted(zip(rows, cols), key=lambda rc: rc[0]):
        out[r // capacity].append(int(c))
    return out, float(slots[rows, cols].sum())


def allocate(scenario, target_names=None, capacity=1, threat_weight=None):
    """The general control agent: `Allocation` of ``scenario``'s targets to its members."""
    names = tuple(target_names if target_names is not None else (t.name for t in scenario.targets))
    costs = cost_matrix(scenario, names, threat_weight)
    per_row, total = assign(costs, capacity)
    vehicles = tuple(scenario.vehicle_names)
    targets = {vehicles[i]: tuple(names[j] for j in cols) for i, cols in enumerate(per_row)}
    return Allocation(targets, total, costs, vehicles, names)
