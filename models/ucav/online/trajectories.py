"""The trajectories a formation flies online: a window's plan, held courses, shifted tails.

Part of `models.ucav.online` (the package doc describes the method).
"""

from __future__ import annotations

import logging
import math

import numpy as np


from ..solution import mission
from ..variables import CONTROLS, STATES, bounds

logger = logging.getLogger("pyomo_ucav")


# ============================================================================== trajectories
class _Pchip:
    """PCHIP (monotone piecewise cubic, Fritsch-Carlson) through the collocated nodes of a
    phase, all its intervals at once (an LGR interval's first point is a node, so the curve
    runs across the interval boundary, once differentiable), held at its end nodes. It never
    passes the values at its two neighbouring nodes: a bound that holds at the nodes holds
    between them."""

    def __init__(self, t, values, use):
        from scipy.interpolate import PchipInterpolator

        nodes, first = np.unique(t[use], return_index=True)
        self.lo, self.hi = nodes[0], nodes[-1]
        self.f = PchipInterpolator(nodes, values[use][first], axis=0) if nodes.size > 1 else None
        self.value = values[use][first][0]

    def __call__(self, tq):
        tq = np.clip(np.asarray(tq, float), self.lo, self.hi)
        return self.f(tq) if self.f is not None else np.tile(self.value, (tq.size, 1))


#: how a flown plan's controls run between their collocated nodes (`PiecewiseTrajectory`)
CONTROL_INTERPOLATIONS = ("pchip", "polynomial")


class PiecewiseTrajectory:
    """``t -> {"vehicle.var": values}`` of an extracted solution (`solution.extract`, or its JSON).

    States are the interpolating polynomials through their ``N_k + 1`` support
    values, controls through their ``N_k`` collocation values (paper eqs
    26-27); a time on a phase boundary (a release) belongs to the later phase.
    ``releases``: ``[{"time", "vehicle", "target", "target_km"}]``.
    ``control_bounds`` ({control: (lower, upper)}, model units): the controls are
    flown saturated at them (the polynomial may pass a bound between its nodes).
    After the last collocated node of a phase (LGR leaves the phase's end point
    without a control) the control is held there, not extrapolated.

    ``controls``: ``"pchip"`` (default) -- monotone piecewise cubic through the
    collocated nodes of each phase; ``"polynomial"`` -- each interval's Lagrange
    polynomial through its nodes (eq 27), extrapolated over the interval's last
    stretch after its last LGR node. The NLP defines the controls at the nodes
    only; between them the polynomial of a degree-3 window overshot the
    pitch-rate limit by 15 % (a window of the pop-up study), while PCHIP never
    passes its neighbouring node values (every bound holds between the nodes),
    and the back-off (`build_model`) absorbs what the states add to the coupled
    limits. Either is flown through the specified dynamics by the fly check
    (25 m; straight lines, tried too, departed by 42 m where PCHIP kept within it).
    """

    def __init__(self, solution, target_positions, label="", control_bounds=None, controls="pchip"):
        if controls not in CONTROL_INTERPOLATIONS:
            raise ValueError("controls must be one of %s, got %r" % (CONTROL_INTERPOLATIONS, controls))
        self.label, self.controls = label, controls
        cb = control_bounds or {}
        self._u_lo = np.array([cb.get(c, (-np.inf, np.inf))[0] for c in CONTROLS], float)
        self._u_hi = np.array([cb.get(c, (-np.inf, np.inf))[1] for c in CONTROLS], float)
        self.vehicles = list(solution["vehicles"])
        #: the plan as the engine's trajectory (real time, phases joined): its polynomials
        self.mission = mission(solution)
        self.phase_t0 = np.array([ph.t0 for ph in self.mission.phases], float)
        self.t0, self.t1 = self.mission.t0, self.mission.t1
        self._state_keys = [f"{s}[{v}]" for v in self.vehicles for s in STATES]
        self._control_keys = {v: [f"{c}[{v}]" for c in CONTROLS] for v in self.vehicles}
        self._last, self._pchip = {}, {}  # per (vehicle, phase): last collocated node, PCHIP
        for v in self.vehicles:
            for p, ph in enumerate(solution["vehicles"][v]):
                t = np.asarray(ph["t"], float)
                mask = np.asarray(ph["collocated"], bool)
                self._last[v, p] = float(t[mask].max())
                if controls == "pchip":
                    us = np.column_stack([np.asarray(ph[c], float) for c in CONTROLS])
                    self._pchip[v, p] = _Pchip(t, us, mask)
        self.releases = [
            {
                "time": float(r["time"]),
                "vehicle": r["vehicle"],
                "target": r["target"],
                "target_km": tuple(float(c) for c in target_positions[r["target"]]),
            }
            for r in solution["releases"]
        ]
        self._breaks = np.unique(
            np.concatenate([np.asarray(ph["breaks"], float) for v in self.vehicles for ph in solution["vehicles"][v]])
        )

    def interval_times(self):
        """The mesh intervals' end points of every member and phase (real time, sorted): where
        the polynomials change, which a check grid must cover (`flycheck.check_grid`)."""
        return self._breaks

    def smooth_interval(self, t):
        """(start, end) of the phase containing t: the states are smooth inside it."""
        p = int(np.clip(np.searchsorted(self.phase_t0, t, side="right") - 1, 0, len(self.phase_t0) - 1))
        return (
            float(self.phase_t0[p]) if p else -math.inf,
            float(self.phase_t0[p + 1]) if p + 1 < len(self.phase_t0) else self.t1,
        )

    def __call__(self, t):
        t = np.atleast_1d(np.asarray(t, float))
        xs = self.mission.sample(self._state_keys, t, side="right")  # eq 26, a release to the later phase
        pairs = [(v, n) for v in self.vehicles for n in STATES]
        out = {f"{v}.{n}": xs[:, i].copy() for i, (v, n) in enumerate(pairs)}
        for n in CONTROLS:
            for v in self.vehicles:
                out[f"{v}.{n}"] = np.empty(t.shape)
        p_of = self.mission.phase_of(t, side="right")
        for p in np.unique(p_of):
            sel = p_of == p
            phase = self.mission.phases[p]
            for v in self.vehicles:
                held = np.minimum(t[sel], self._last[v, p])  # held after the phase's last node
                if self.controls == "pchip":
                    uv = self._pchip[v, p](held)
                else:  # eq 27: the interval's polynomial through its collocated nodes
                    uv = phase.trajectory.sample(self._control_keys[v], phase.local(held))
                uv = np.clip(uv, self._u_lo, self._u_hi)
                for j, c in enumerate(CONTROLS):
                    out[f"{v}.{c}"][sel] = uv[:, j]
        return out


class FormationTrajectory:
    """The formation's trajectory made of its members' planned apart (sequential planning,
    one window plan per agent): each member's values from the part that planned it.

    The parts cover the same window; the union covers what all of them cover."""

    def __init__(self, parts, label=""):
        self.parts, self.label = list(parts), label
        self.vehicles = [v for part in self.parts for v in part.vehicles]
        if len(set(self.vehicles)) != len(self.vehicles):
            raise ValueError("FormationTrajectory: a member is planned by two parts: %s" % self.vehicles)
        self.t0 = max(part.t0 for part in self.parts)
        self.t1 = min(part.t1 for part in self.parts)
        self.releases = sorted((r for part in self.parts for r in part.releases), key=lambda r: r["time"])
        #: when each member reaches its withdrawal point: its part's, if the part says
        #: (a `HeldTrajectory` of a final window), else the parts' common end
        self.arrival = {
            v: float(getattr(part, "arrival", {}).get(v, self.t1)) for part in self.parts for v in part.vehicles
        }

    def interval_times(self):
        return np.unique(np.concatenate([interval_times(part) for part in self.parts]))

    def smooth_interval(self, t):
        ends = [part.smooth_interval(t) for part in self.parts]
        return max(a for a, _ in ends), min(b for _, b in ends)

    def __call__(self, t):
        out = {}
        for part in self.parts:
            out.update(part(t))
        return out


class HeldTrajectory:
    """A trajectory continued after its end by holding course (dead reckoning, controls held).

    The plan runs ``hold_s`` past the offline end so that a tail rejoined with
    a delay (`ShiftedTrajectory`) can still reach the withdrawal point.
    """

    #: fly the hold level and wings level (gamma = mu = 0) instead of on the last flight path
    level = False

    def __init__(self, base, hold_s):
        self.base, self.hold_s = base, float(hold_s)
        self.t0, self.t_end, self.t1 = base.t0, base.t1, base.t1 + float(hold_s)
        self.arrival = {v: base.t1 for v in base.vehicles}
        self.releases = list(base.releases)
        self.vehicles = base.vehicles
        self.label = base.label
        self._last = base(np.array([base.t1]))

    def interval_times(self):
        return interval_times(self.base)

    def smooth_interval(self, t):
        if t >= self.t_end:
            return self.t_end, math.inf
        a, b = self.base.smooth_interval(t)
        return a, (b if b < self.t_end else self.t_end)

    def __call__(self, t):
        t = np.atleast_1d(np.asarray(t, float))
        late = t > self.t_end
        out = self.base(np.minimum(t, self.t_end))
        if late.any():
            dt = t[late] - self.t_end
            for v in self.vehicles:
                g, p, spd = (self._last[f"{v}.{k}"][0] for k in ("gamma", "psi", "v"))
                if self.level:
                    g = 0.0
                    out[f"{v}.gamma"][late] = 0.0
                    out[f"{v}.mu"][late] = 0.0
                for k, rate in (
                    ("x", spd * math.cos(g) * math.cos(p)),
                    ("y", spd * math.cos(g) * math.sin(p)),
                    ("z", spd * math.sin(g)),
                ):
                    out[f"{v}.{k}"][late] = self._last[f"{v}.{k}"][0] + rate * dt
                for c in ("alpha_dot", "beta_dot", "mu_dot"):
                    out[f"{v}.{c}"][late] = 0.0
        return out


class ContingencyHold(HeldTrajectory):
    """A window's plan continued by holding course to ``t_end``: what the formation flies if no
    later window is used, so that a refused window never leaves a gap in the plan.

    It is a contingency, never a reference: a later window rejoins, tracks and starts from
    the plan underneath it (`without_holds`), and the formation has not arrived while on it.
    """

    contingency = True
    level = True  # level flight on the last heading at the last altitude and speed, wings level

    def __init__(self, base, t_end):
        super().__init__(base, max(float(t_end) - base.t1, 0.0))
        self.arrival = {v: self.t1 for v in base.vehicles}
        self.label = base.label + " (held course after %.1f s)" % base.t1


def without_holds(plan):
    """``plan`` with every `ContingencyHold` cut back to its window: the plan a window rejoins,
    tracks and starts its guess from (the formation flies the holds only if no window is used)."""
    from pyomo_ucav.horizon import Plan

    a0, b0, ev0, lab0 = plan.segments[0]
    out = Plan(a0, b0, ev0, lab0)
    for a, b, ev, lab in plan.segments[1:]:
        if getattr(ev, "contingency", False):
            b = min(b, ev.t_end)
        if b > a:
            out.splice(a, b, ev, lab)
    return out


class ShiftedTrajectory:
    """``base`` delayed by ``shift[vehicle]`` seconds, masses offset per vehicle: the plan's tail after a rejoin."""

    def __init__(self, base, shift, mass_offset, t_from):
        self.base, self.shift, self.mass_offset = base, {v: float(x) for v, x in shift.items()}, dict(mass_offset)
        self.releases = [
            {**r, "time": r["time"] + self.shift[r["vehicle"]]}
            for r in getattr(base, "releases", [])
            if r["time"] + self.shift[r["vehicle"]] >= t_from
        ]
        self.vehicles = base.vehicles
        end = getattr(base, "arrival", None) or {v: getattr(base, "t_end", base.t1) for v in self.vehicles}
        self.arrival = {v: end[v] + self.shift[v] for v in self.vehicles}  # at the withdrawal point
        self.t_end = max(self.arrival.values())
        self.label = "%s shifted %s" % (
            getattr(base, "label", "plan"),
            ", ".join(f"{v} {x:+.2f} s" for v, x in self.shift.items()),
        )

    def interval_times(self):
        base = interval_times(self.base)
        return np.unique(np.concatenate([base + dt for dt in self.shift.values()])) if base.size else base

    def smooth_interval(self, t):
        lo, hi = -math.inf, math.inf
        for v, dt in self.shift.items():
            a, b = self.base.smooth_interval(t - dt)
            lo, hi = max(lo, a + dt), min(hi, b + dt)
        return lo, hi

    def __call__(self, t):
        t = np.atleast_1d(np.asarray(t, float))
        out = {}
        for v in self.vehicles:
            vals = self.base(t - self.shift[v])
            for k, x in vals.items():
                if k.startswith(v + "."):
                    out[k] = x
            out[f"{v}.m"] = out[f"{v}.m"] + self.mass_offset.get(v, 0.0)
        return out


def interval_times(traj):
    """Mesh interval end points of a trajectory (`PiecewiseTrajectory.interval_times`), or of
    every segment of a spliced `pyomo_ucav.horizon.Plan` within the time it flies; empty
    when the trajectory has no mesh."""
    segments = getattr(traj, "segments", None)
    if segments is not None:
        parts = []
        for a, b, ev, _ in segments:
            x = interval_times(ev)
            parts.append(np.concatenate([[a, b], x[(x > a) & (x < b)]]))
        return np.unique(np.concatenate(parts)) if parts else np.zeros(0)
    method = getattr(traj, "interval_times", None)
    return np.asarray(method(), float) if method is not None else np.zeros(0)


def offline_trajectory(solution, scenario):
    """The offline plan's trajectory (from `solution.extract` or the ``model.solution`` of a result file)."""
    return PiecewiseTrajectory(
        solution, {t.name: t.position_km for t in scenario.targets}, "offline", control_bounds=bounds(scenario)
    )


def segment_owner(plan, t):
    """Index of the plan segment that owns time t (the newest covering it, as `Plan.__call__`)."""
    for i in range(len(plan.segments) - 1, -1, -1):
        a, b, _, _ = plan.segments[i]
        if a <= t < b or (t == b == plan.end):
            return i
    return None


def plan_releases(plan):
    """Releases that the plan flies: those of each segment at times the segment owns."""
    out = []
    for i, (_, _, ev, label) in enumerate(plan.segments):
        for r in getattr(ev, "releases", []):
            if segment_owner(plan, r["time"]) == i:
                out.append({**r, "segment": label})
    return sorted(out, key=lambda r: r["time"])


def arrival_times(plan):
    """{vehicle: when the executed plan reaches its withdrawal point} (the tail owning the plan's end)."""
    seg = plan.segments[segment_owner(plan, plan.end)][2]
    arrival = getattr(seg, "arrival", None) or {v: getattr(seg, "t1", plan.end) for v in seg.vehicles}
    return {v: float(x) for v, x in arrival.items()}


def mission_end_time(plan):
    """When the formation has withdrawn (the last member's arrival): eq (12)'s t_f."""
    return max(arrival_times(plan).values())
