"""Online replanning of the formation (paper §4.1, §5.3) on the engine's rolling horizon.

The formation flies its offline plan (a `pyomo_ucav.horizon.Plan`; values
``"vehicle.var"`` in model units).  This module supplies the three callables
of `pyomo_ucav.RollingHorizon` and the glue (`run_online`).

**Trigger** (Definition 3).  An event of the online scenario file becomes
known at its time: sudden threats, new or moved targets, new assignments
(vehicle -> target).  From then on, at every check, the *remaining* plan (to
the formation's withdrawal, on a ``region.check_step_s`` grid) is tested
against the known situation; the trigger fires when a member's plan

* comes closer to a sudden threat than ``R_zone + dR_d`` (slant range from the
  site on the ground, the model's hemispheres; ``dR_d`` = ``region.standoff_km``
  or the threat's ``standoff_km``), or closer than ``R_zone`` to any other threat;
* does not meet the member's assignment: no release of the plan by that member
  at the target's current position (a moved target, a new target or assignment).

A situation still violated after replanning fires again (paper Step 3 ->
Step 1), at most ``region.max_attempts`` times.

**Region** (Definition 4, eqs 13-15), per cause, along the member's planned
path (3-D arc length s; `replanning_region`):

* ``d_i = 2 (r_d + dR_d)``: the diameter of the standoff sphere, the shortest
  region that covers a straight path's whole passage through it; it meets
  eq (13) ``d_i > 2 r_d + dR_d`` for ``dR_d > 0``.  Threat: ``r_d`` = zone
  radius.  Target (our analogue; the paper defines the region for threats):
  ``r_d`` = the weapon's maximum release range, ``dR_d = 0`` -- the stretch
  of path from which the target is in range;
* ``T_d`` = arc length of the plan's point closest to the site (target);
  ``x_0 = s(t)``, ``v_0 = ds/dt`` at the detection, ``tau_0`` =
  ``region.compute_time_s``, by default the replanning budget (a window must
  be computed before it is flown);
* eq (14): ``S_0 = T_d - d_i/2`` if ``x_0 + v_0 tau_0 <= T_d - d_i/2``, else
  ``x_0 + v_0 tau_0``; eq (15): ``S_f = S_0 + d_i``; converted to times on the plan.

Ours, on top: a threat's region starts at least ``region.edge_margin_s``
before the plan first violates the enforced radius and ends at least
``region.rejoin_room_s`` after it last does (room for the last window to get
back onto the plan; a curved path can also stay inside longer than a chord);
a target's region starts before a release of the plan that the change made
obsolete, when it can.  The event's region is the union over its causes
(one window covers the whole formation), never starts before ``t + tau_0``,
lasts at least ``region.min_length_s`` and ends at the formation's withdrawal at the latest.

**Window problem** (`build_window_model`): the same formation model
(`model.build_model` on a window scenario, `window_scenario`) over
``[t0, t1]`` with a fixed duration; every state at ``t0`` fixed from the
executing plan; the known threats, targets and assignments; an hp-adaptive
LGR mesh in the paper's online node range [3, 5] (`pyomo_ucav.solve_hp`).
Additions to eq (12) over the window (whose time term is then a constant):

* a sudden threat's zone (+ the model's zone margin) is a hard constraint, as
  every threat's is; its standoff ``R_zone + dR_d`` (+ the margin; for a member
  starting closer: "no closer than at the start") is, by default
  (``window.standoff = "soft"``), an exact penalty: one slack ``sigma_ik`` in
  [0, 1] per member and threat, ``d^2 / r^2 >= 1 - sigma_ik`` at every node,
  ``window.standoff_weight * sum sigma_ik`` added to the cost -- zero whenever
  the standoff can be kept, the smallest worst cut when it cannot. A hard
  standoff (``"hard"``) made the window infeasible whenever it could not be
  kept: a target within the standoff, a member heading at the threat from
  just outside it; in the 200-run pop-up study 154 of the windows of the
  failed missions ended infeasible, and the formation flew on into the
  threat. The flown mission's checks still report every standoff cut;
* the window ends on the path of the plan that follows it, each member ``k``
  ``shift_k`` seconds late (``|shift| <= window.max_shift_s``; the plan's states
  as polynomials in the shift, not across a release).  The offline plan is
  time optimal -- full throttle throughout, on the q_max boundary at times -- so
  after a detour no member can be back on it *at the same time*, and an exact
  match of every state is out of reach of a coarse window mesh.  Hence, in
  the region's last window (``rejoin``): the positions are equal
  (``window.rejoin_states``), the other states cost ``window.rejoin_weight``;
  in the others: ``window.terminal_weight`` on position, speed and angles;
* the delay costs eq (12)'s time term: ``omega_1 max_k shift_k / T_ref``;
* ``window.tracking_weight * int sum((x - plan) / scale)^2 dt / T_ref``: keeps a
  member that need not change on its plan (without it the short, myopic
  window re-trims an unaffected member -- bank against sideslip -- and its
  rejoin fails).

Releases: an assignment that the window overrides is flown inside it (a phase
boundary with the model's launch basket and mass drop): a matching release of
the plan inside ``[t0, t1)``, or, for an assignment the plan does not meet,
when the target is reachable in the window (always in the last window).  A
release of the plan that no longer matches (a moved target) and lies in the
window is dropped with the plan it belonged to.  The commanded time ``t_ic``
(eq 9) stays for the offline scenario's assignments; new ones have none.

The window NLP is small (``window.interval_s`` per interval, degree 3 to
start); hp refinements (at most ``window.max_refinements``) while the error
estimate, which also checks the path constraints and every bound at
``window.path_points`` points inside each interval, exceeds ``window.tol``:
the meshes depend on the problem alone, never on the wall clock, so the same
scenario flies the same trajectory on every run.  The wall clock is the
deadline only (`solve_hp`'s ``deadline``: no mesh started after it, IPOPT's
``max_wall_time`` cut to what is left; and the engine's budget check); an
unconverged window returns the mesh `_WindowSelection` prefers.  The window's control-dependent
envelope rows are tightened by ``window.envelope_backoff`` (5 %) at its nodes
(`build_model`'s back-off): between the nodes of a coarse window the
interpolated controls overshoot by a few per cent (pitch and roll rates 2.4
and 2.8 % in a window of the pop-up study). A window is used only if it flies:
the dynamics error of its estimate at most ``window.accept_tol`` (ten times the
refinement's ``tol`` by default) and `flycheck.fly_check` passed (its
controls, saturated at their bounds, flown through the specified eqs 1-2 stay
within 25 m of its path; bounds, the true eq (6) envelope to 1 % of each limit,
zones and separation hold on a 0.05 s grid: the path constraints are judged
there, not by the estimate of the tightened rows); one that fails, is late or
does not fly is not used and the previous plan continues, logged.

**Contingency**: a used window's plan continues past its end by holding
course (level, wings level; `ContingencyHold`) until a later window takes over,
so a refused window never leaves a gap in the executed plan; the windows
rejoin, track and start from the plan underneath the holds (`_without_holds`).

**After the region** (`OnlinePlanner.settle`): behind an accepted last window
the formation flies the plan it rejoined, each member shifted by its delay,
masses offset by the window's (fuel, weapons): a `ShiftedTrajectory`.  The
plan is held ``horizon.hold_s`` past the offline end (`HeldTrajectory`, dead
reckoning) so that a delayed member still reaches its withdrawal point.

`run_online(path)` loads the online scenario (`load_online`), the offline
plan (``offline_result`` if it was planned for the current offline file, else
the hp planner), runs the rolling horizon (one printed line per window),
re-checks the executed (spliced) trajectory on a fine grid
(`executed_checks`) and writes figures like Figs 17-24 (`plot_online`) and
``result.json`` (`pyomo_ucav.io.write_json`).
"""
from __future__ import annotations

import logging
import math
import time
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Annotated, Literal

import numpy as np
import pyomo.environ as pyo
from pydantic import Field, ValidationError

from pyomo_ucav.reuse import ModelCache

from . import formation, threats as thr
from . import objective as obj_terms
from .guess import set_derivatives_from_rates
from .flycheck import ENVELOPE_TOL, fly_check
from .mathops import NUMPY
from .scenario import (Name, Scenario, ScenarioError, _Section, describe_error, load_scenario,
                       out_of_range, read_toml)
from .plots import _hemisphere, _save
from .solution import extract
from .variables import CONTROLS, STATES, bounds, si_scale
from .window import (REJOIN_STATES, TRACKING_SCALE, WindowData, build_window_model, initial_intervals,  # noqa: F401
                     reference_polynomials, set_window_data, window_key, window_scenario)

logger = logging.getLogger("pyomo_ucav")

__all__ = ["OnlineScenario", "load_online", "check_online", "PiecewiseTrajectory", "offline_trajectory",
           "HeldTrajectory", "ShiftedTrajectory", "plan_releases", "ensure_offline", "executed_checks",
           "Situation", "Cause", "Event", "RegionSpec", "replanning_region", "arc_length",
           "OnlinePlanner", "OnlineResult", "run_online", "plot_online", "PAPER"]

#: the paper's reported online results (§5.3): replanning runtime [s] and objective value
PAPER = {"online_case1": {"runtime_s": 14.74, "objective": 56.34, "region_s": (25.0, 45.0)},
         "online_case2": {"runtime_s": 14.67, "objective": 56.37, "region_s": (65.0, 85.0)}}

STANDOFF_TOL_KM = 2e-3  # a flown path may cut a sudden threat's standoff by 2 m (the windows' node tolerance)
MATCH_KM = 1e-3  # a release matches an assignment when aimed within 1 m of the target's position


# ============================================================================== schema
class PopupThreat(_Section):
    """A sudden threat (Definition 3): a threat type of the offline scenario at (x, y) km."""

    name: Name
    type: Name
    position_km: tuple[float, float]
    standoff_km: float | None = Field(None, ge=0.0, le=50.0)  # dR_d of this threat; default region.standoff_km


class TargetUpdate(_Section):
    """A new target, or a known target's new position (x, y, z) km."""

    name: Name
    position_km: tuple[float, float, float]


class OnlineEventSpec(_Section):
    """What becomes known at ``time_s``: threats, target updates, new assignments vehicle -> target."""

    time_s: float = Field(ge=0.0, le=3600.0)
    description: str = ""
    threats: list[PopupThreat] = []
    targets: list[TargetUpdate] = []
    assign: dict[Name, Name] = {}


class HorizonSettings(_Section):
    """Rolling horizon (paper §4.1.1): T, l, the wall-clock budget per window, trigger spacing."""

    horizon_s: float = Field(15.0, ge=0.5, le=600.0)  # T
    execution_s: float = Field(10.0, ge=0.1, le=600.0)  # l
    budget_s: float | None = Field(None, ge=0.01, le=3600.0)  # default: execution_s
    check_every_s: float = Field(1.0, ge=0.01, le=60.0)
    hold_s: float = Field(30.0, ge=0.0, le=600.0)  # plan continued past the offline end (HeldTrajectory)


class RegionSettings(_Section):
    """Replanning region (Definition 4, eqs 13-15) and trigger settings (see module doc)."""

    standoff_km: float = Field(3.0, ge=0.0, le=50.0)  # dR_d
    compute_time_s: float | None = Field(None, ge=0.0, le=600.0)  # tau_0; default: the budget
    target_radius_km: float | None = Field(None, ge=0.01, le=50.0)  # r_d of a target; default weapon range max
    edge_margin_s: float = Field(1.0, ge=0.0, le=60.0)  # lead before the first violation
    rejoin_room_s: float = Field(15.0, ge=0.0, le=600.0)  # room after the last violation
    min_length_s: float = Field(6.0, ge=0.1, le=600.0)
    max_attempts: int = Field(2, ge=1, le=10)
    check_step_s: float = Field(0.25, ge=0.01, le=10.0)


class WindowSettings(_Section):
    """The window NLP: mesh (paper §5.3: node range [3, 5]), hp settings, rejoin and terminal costs."""

    node_range: tuple[Annotated[int, Field(ge=1, le=30)], Annotated[int, Field(ge=1, le=30)]] = (3, 5)
    degree: int = Field(3, ge=1, le=30)
    interval_s: float = Field(3.0, ge=0.1, le=100.0)
    tol: float = Field(1e-3, gt=0.0, lt=1.0)
    max_refinements: int = Field(2, ge=0, le=20)
    rejoin: Literal["hard", "soft"] = "hard"
    # a sudden threat's standoff R_zone + dR_d: an exact penalty on its worst cut, or a constraint
    standoff: Literal["soft", "hard"] = "soft"
    standoff_weight: float = Field(10.0, gt=0.0, le=1e6)  # per unit of 1 - d^2/r^2 (J is O(0.1))
    # the control-dependent eq (6) limits tightened at the window's nodes (`build_model`): the
    # interpolated controls of a coarse window overshoot them between the nodes by a few %
    envelope_backoff: float = Field(0.05, ge=0.0, lt=0.5)
    # with rejoin = "hard": the states equal to the plan at the rejoin; the others get rejoin_weight
    rejoin_states: list[Literal["x", "y", "z", "v", "gamma", "psi", "alpha", "beta", "mu"]] = ["x", "y", "z"]
    terminal_weight: float = Field(0.01, ge=0.0, le=1e3)
    rejoin_weight: float = Field(10.0, ge=0.0, le=1e6)
    min_phase_s: float = Field(1.0, ge=0.01, le=30.0)
    max_shift_s: float = Field(8.0, ge=0.0, le=60.0)  # |delay| of the rejoin along the plan's path
    tracking_weight: float = Field(0.1, ge=0.0, le=1e3)  # pull of the whole window towards the plan
    # the hp estimate also checks the path constraints and bounds at this many points inside
    # every interval, so that the refinement sees what the fly check will see
    path_points: int = Field(8, ge=0, le=100)
    fly_tolerance: float = Field(ENVELOPE_TOL, ge=0.0, le=1.0)  # envelope excess a flown plan may have
    # a window is used only if its dynamics error is at most this (refinement aims at tol) and it
    # flies (flycheck): its controls through the specified dynamics stay within 25 m of its path,
    # and bounds, envelope, zones and separation hold on a fine grid
    accept_tol: float = Field(1e-2, gt=0.0, lt=1.0)
    solver_options: dict[str, float | int | str] = {}
    warm_options: dict[str, float | int | str] = {}  # on the window's warm meshes, over the offline file's
    # build once: a window whose structure and mesh an earlier window had is solved on that
    # window's model and NLP with its own data (pyomo_ucav.reuse); at most kept_models are kept
    reuse_models: bool = True
    kept_models: int = Field(12, ge=1, le=200)
    # the first mesh of a window: the final mesh of the last window of the same structure, or uniform
    start_mesh: Literal["previous", "uniform"] = "previous"
    # refine while above tol ("tol"), or only until a mesh's plan is accepted and flies ("flies")
    refine_until: Literal["flies", "tol"] = "flies"


class OnlineScenario(_Section):
    """An online experiment: the offline scenario it starts from, events, horizon, region, window."""

    title: str
    description: str = ""
    offline: str  # offline scenario TOML, relative to this file
    offline_result: str | None = None  # result.json of the offline plan, relative to the cwd or the repo
    horizon: HorizonSettings = HorizonSettings()
    region: RegionSettings = RegionSettings()
    window: WindowSettings = WindowSettings()
    events: list[OnlineEventSpec] = Field(min_length=1, max_length=50)

    @property
    def budget_s(self):
        return self.horizon.budget_s if self.horizon.budget_s is not None else self.horizon.execution_s

    @property
    def compute_time_s(self):
        return self.region.compute_time_s if self.region.compute_time_s is not None else self.budget_s


def load_online(path):
    """Read an online scenario file; returns ``(OnlineScenario, offline Scenario)``.

    Raises `ScenarioError` naming the file and the field (dotted path), as
    `scenario.load_scenario` does for the offline file it names.
    """
    path = Path(path)
    data = read_toml(path)
    try:
        spec = OnlineScenario.model_validate(data)
    except ValidationError as exc:
        field_, message = describe_error(exc.errors()[0], OnlineScenario)
        if len(exc.errors()) > 1:
            message += f" (and {len(exc.errors()) - 1} more error(s))"
        raise ScenarioError(path, field_, message) from None
    offline_path = (path.parent / spec.offline)
    if not offline_path.is_file():
        raise ScenarioError(path, "offline", f"offline scenario {spec.offline!r} not found "
                            f"(looked for {offline_path})")
    base = load_scenario(offline_path)
    check_online(spec, base, path)
    return spec, base


def check_online(spec, base, source="<online>"):
    """Refuse online settings the planner cannot use (names, types, ranges); `ScenarioError`."""
    def fail(field_, message):
        raise ScenarioError(source, field_, message)

    h = spec.horizon
    if h.execution_s > h.horizon_s:
        fail("horizon.execution_s", out_of_range(h.execution_s, f"<= horizon.horizon_s = {h.horizon_s}"))
    w = spec.window
    if 2.0 * w.min_phase_s >= h.horizon_s:
        fail("window.min_phase_s", out_of_range(w.min_phase_s, f"< horizon.horizon_s / 2 = {h.horizon_s / 2:g} "
                                                "(a window must hold a release min_phase_s from both ends)"))
    if w.node_range[0] > w.node_range[1]:
        fail("window.node_range", out_of_range(list(w.node_range), "lower bound <= upper bound"))
    if not w.node_range[0] <= w.degree <= w.node_range[1]:
        fail("window.degree", out_of_range(w.degree, f"inside window.node_range {list(w.node_range)}"))
    names = {t.name for t in base.threats}
    targets = {t.name for t in base.targets}
    vehicles = set(base.vehicle_names)
    last = -math.inf
    margin = base.threat_model.zone_margin_km
    for k, ev in enumerate(spec.events):
        f = f"events[{k}]"
        if ev.time_s < last:
            fail(f"{f}.time_s", f"events must be in time order ({ev.time_s} < {last})")
        t_lo, t_hi = base.mission.start_time_s, base.mission.final_time_s[1]
        if not t_lo <= ev.time_s < t_hi:
            fail(f"{f}.time_s", out_of_range(ev.time_s, f"inside the mission [{t_lo:g}, {t_hi:g}) s "
                                             "(the offline scenario's start_time_s, final_time_s)"))
        last = ev.time_s
        for j, t in enumerate(ev.threats):
            if t.type not in base.threat_types:
                fail(f"{f}.threats[{j}].type", f"unknown threat type {t.type!r}; known: {sorted(base.threat_types)}")
            if t.name in names:
                fail(f"{f}.threats[{j}].name", f"duplicate threat name {t.name!r}")
            names.add(t.name)
            r = base.threat_types[t.type].zone_radius_km + margin
            for v in base.vehicles:
                for which in ("start", "withdrawal"):
                    p = getattr(v, which)
                    if math.dist((p.x_km, p.y_km, p.z_km), (*t.position_km, 0.0)) < r:
                        fail(f"{f}.threats[{j}].position_km", f"{v.name}'s {which} point lies inside its zone")
        for j, t in enumerate(ev.targets):
            targets.add(t.name)
        for vname, tname in ev.assign.items():
            if vname not in vehicles:
                fail(f"{f}.assign.{vname}", f"unknown vehicle {vname!r}; known: {sorted(vehicles)}")
            if tname not in targets:
                fail(f"{f}.assign.{vname}", f"unknown target {tname!r}; known: {sorted(targets)}")
    # every target must stay attackable from outside every zone once all events are known
    sit = Situation.build(spec, base, math.inf)
    for name, pos in sit.targets.items():
        for th in sit.threats:
            if math.dist(pos, (*th.position_km, 0.0)) < th.zone_radius_km + margin:
                fail("events", f"target {name} at {pos} km lies inside the zone of {th.name}")


# ============================================================================== trajectories
class _Lagrange:
    """Per mesh interval, the polynomial through given nodes (barycentric form), vectorised."""

    def __init__(self, breaks, t, values, use, closed):
        self.breaks = np.asarray(breaks, float)
        eps = 1e-9 * max(1.0, abs(self.breaks[-1]))
        self.pieces = []
        for a, b in zip(self.breaks[:-1], self.breaks[1:]):
            sel = use & (t >= a - eps) & ((t <= b + eps) if closed else (t < b - eps))
            nodes, vals = t[sel], values[sel]
            nodes, first = np.unique(nodes, return_index=True)
            vals = vals[first]
            diff = nodes[:, None] - nodes[None, :]
            np.fill_diagonal(diff, 1.0)
            self.pieces.append((nodes, 1.0 / diff.prod(axis=1), vals))

    def __call__(self, tq):
        tq = np.asarray(tq, float)
        k_of = np.clip(np.searchsorted(self.breaks, tq, side="right") - 1, 0, len(self.pieces) - 1)
        out = np.empty((tq.size, self.pieces[0][2].shape[1]))
        for k in np.unique(k_of):
            sel = k_of == k
            nodes, w, vals = self.pieces[k]
            d = tq[sel][:, None] - nodes[None, :]
            hit = d == 0.0
            d[hit] = 1.0
            q = w[None, :] / d
            rows = hit.any(axis=1)
            q[rows] = hit[rows].astype(float)
            out[sel] = (q @ vals) / q.sum(axis=1, keepdims=True)
        return out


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
        self.label = label
        cb = control_bounds or {}
        self._u_lo = np.array([cb.get(c, (-np.inf, np.inf))[0] for c in CONTROLS], float)
        self._u_hi = np.array([cb.get(c, (-np.inf, np.inf))[1] for c in CONTROLS], float)
        self.vehicles = list(solution["vehicles"])
        phases = solution["phases"]
        self.phase_t0 = np.array([ph["t0"] for ph in phases], float)
        self.t0, self.t1 = float(phases[0]["t0"]), float(phases[-1]["tf"])
        self.pieces = {}
        for v in self.vehicles:
            for p, ph in enumerate(solution["vehicles"][v]):
                t = np.asarray(ph["t"], float)
                mask = np.asarray(ph["collocated"], bool)
                xs = np.column_stack([np.asarray(ph[s], float) for s in STATES])
                us = np.column_stack([np.asarray(ph[c], float) for c in CONTROLS])
                u = (_Lagrange(ph["breaks"], t, us, mask, False) if controls == "polynomial"
                     else _Pchip(t, us, mask))
                self.pieces[v, p] = (_Lagrange(ph["breaks"], t, xs, np.ones_like(mask), True), u,
                                     float(t[mask].max()))
        self.releases = [{"time": float(r["time"]), "vehicle": r["vehicle"], "target": r["target"],
                          "target_km": tuple(float(c) for c in target_positions[r["target"]])}
                         for r in solution["releases"]]
        self._breaks = np.unique(np.concatenate([np.asarray(ph["breaks"], float)
                                                 for v in self.vehicles for ph in solution["vehicles"][v]]))

    def interval_times(self):
        """The mesh intervals' end points of every member and phase (real time, sorted): where
        the polynomials change, which a check grid must cover (`flycheck.check_grid`)."""
        return self._breaks

    def smooth_interval(self, t):
        """(start, end) of the phase containing t: the states are smooth inside it."""
        p = int(np.clip(np.searchsorted(self.phase_t0, t, side="right") - 1, 0, len(self.phase_t0) - 1))
        return (float(self.phase_t0[p]) if p else -math.inf,
                float(self.phase_t0[p + 1]) if p + 1 < len(self.phase_t0) else self.t1)

    def __call__(self, t):
        t = np.atleast_1d(np.asarray(t, float))
        p_of = np.clip(np.searchsorted(self.phase_t0, t, side="right") - 1, 0, len(self.phase_t0) - 1)
        out = {f"{v}.{n}": np.empty(t.shape) for v in self.vehicles for n in STATES + CONTROLS}
        for p in np.unique(p_of):
            sel = p_of == p
            for v in self.vehicles:
                xs, us, last = self.pieces[v, p]
                xv, uv = xs(t[sel]), np.clip(us(np.minimum(t[sel], last)), self._u_lo, self._u_hi)
                for j, s in enumerate(STATES):
                    out[f"{v}.{s}"][sel] = xv[:, j]
                for j, c in enumerate(CONTROLS):
                    out[f"{v}.{c}"][sel] = uv[:, j]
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
                for k, rate in (("x", spd * math.cos(g) * math.cos(p)), ("y", spd * math.cos(g) * math.sin(p)),
                                ("z", spd * math.sin(g))):
                    out[f"{v}.{k}"][late] = self._last[f"{v}.{k}"][0] + rate * dt
                for c in ("alpha_dot", "beta_dot", "mu_dot"):
                    out[f"{v}.{c}"][late] = 0.0
        return out


class ContingencyHold(HeldTrajectory):
    """A window's plan continued by holding course to ``t_end``: what the formation flies if no
    later window is used, so that a refused window never leaves a gap in the plan.

    It is a contingency, never a reference: a later window rejoins, tracks and starts from
    the plan underneath it (`_without_holds`), and the formation has not arrived while on it.
    """

    contingency = True
    level = True  # level flight on the last heading at the last altitude and speed, wings level

    def __init__(self, base, t_end):
        super().__init__(base, max(float(t_end) - base.t1, 0.0))
        self.arrival = {v: self.t1 for v in base.vehicles}
        self.label = base.label + " (held course after %.1f s)" % base.t1


def _without_holds(plan):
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
        self.releases = [{**r, "time": r["time"] + self.shift[r["vehicle"]]} for r in getattr(base, "releases", [])
                         if r["time"] + self.shift[r["vehicle"]] >= t_from]
        self.vehicles = base.vehicles
        end = getattr(base, "arrival", None) or {v: getattr(base, "t_end", base.t1) for v in self.vehicles}
        self.arrival = {v: end[v] + self.shift[v] for v in self.vehicles}  # at the withdrawal point
        self.t_end = max(self.arrival.values())
        self.label = "%s shifted %s" % (getattr(base, "label", "plan"), ", ".join(
            f"{v} {x:+.2f} s" for v, x in self.shift.items()))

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
    return PiecewiseTrajectory(solution, {t.name: t.position_km for t in scenario.targets}, "offline",
                               control_bounds=bounds(scenario))


def _owner(plan, t):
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
            if _owner(plan, r["time"]) == i:
                out.append({**r, "segment": label})
    return sorted(out, key=lambda r: r["time"])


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
    def build(cls, spec, base, t):
        types = base.threat_types
        threats = [ThreatInfo(th.name, th.type, types[th.type].kind, tuple(th.position_km),
                              types[th.type].zone_radius_km) for th in base.threats]
        targets = {tg.name: tuple(tg.position_km) for tg in base.targets}
        assignments = {v.name: (Assignment(v.name, v.target, targets[v.target], v.release_time_s)
                                if v.target else None) for v in base.vehicles}
        detected = []
        for k, ev in enumerate(spec.events):
            if ev.time_s > t:
                break
            detected.append(k)
            for th in ev.threats:
                dr = th.standoff_km if th.standoff_km is not None else spec.region.standoff_km
                threats.append(ThreatInfo(th.name, th.type, types[th.type].kind, tuple(th.position_km),
                                          types[th.type].zone_radius_km, dr, ev.time_s))
            for tg in ev.targets:
                targets[tg.name] = tuple(tg.position_km)
            for vname, tname in ev.assign.items():
                old = assignments.get(vname)
                keep_tic = old is not None and old.target == tname and old.position_km == targets[tname]
                assignments[vname] = Assignment(vname, tname, targets[tname],
                                                old.commanded_time_s if keep_tic else None)
            # a target that moved moves every assignment on it; t_ic no longer applies
            for vname, a in list(assignments.items()):
                if a is not None and targets[a.target] != a.position_km:
                    assignments[vname] = Assignment(vname, a.target, targets[a.target], None)
        return cls(tuple(detected), tuple(threats), targets, assignments)


def _matches(release, assignment):
    return (release["vehicle"] == assignment.vehicle
            and math.dist(release["target_km"], assignment.position_km) < MATCH_KM)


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
        return "Event(t=%.1f, %s)" % (self.time, ", ".join(
            f"{c.kind} {c.name} for {c.vehicle}" for c in self.causes))

    def __str__(self):
        return "%.1f s %s" % (self.time, ",".join(sorted({c.name for c in self.causes})))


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

    # ------------------------------------------------------------------ trigger (Definition 3)
    def situation_at(self, t):
        return Situation.build(self.spec, self.base, t)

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
                    causes.append(Cause("threat", v, th.name, (*th.position_km, 0.0), th.zone_radius_km,
                                        th.standoff_km or self.base.threat_model.zone_margin_km,
                                        float(tt[near][0]), float(tt[near][-1]), float(tt[np.argmin(d)]),
                                        float(d.min()), th.clearance_km))
            a = sit.assignments.get(v)
            if a is not None and not any(_matches(r, a) for r in rels):
                dh = np.hypot(x - a.position_km[0], y - a.position_km[1])
                r_d = self.spec.region.target_radius_km or self.weapon_range_max
                causes.append(Cause("target", v, a.target, a.position_km, r_d, 0.0, float(t), float(t),
                                    float(tt[np.argmin(dh)]), float(dh.min())))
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
                stale = [r["time"] for r in plan_releases(plan) if r["vehicle"] == c.vehicle
                         and r["time"] >= t + self.tau0 + rs.edge_margin_s and not _matches(r, asg)]
                if stale:
                    a = min(a, min(stale) - rs.edge_margin_s)
            parts.append({"cause": asdict(c), "eqs_13_15": asdict(spec), "t_start": a, "t_end": b})
        t_s = max(min(p["t_start"] for p in parts), t + self.tau0)
        t_e = max(max(p["t_end"] for p in parts), t_s + rs.min_length_s)
        t_e = min(t_e, mission_end_time(plan))  # a window must not fly past the withdrawal point
        late = [p["cause"]["name"] for p in parts if p["cause"]["kind"] == "threat"
                and p["cause"]["t_first"] < t_s]
        rec = {"event_time": t, "attempt": event.attempt, "t_start": t_s, "t_end": t_e,
               "tau0_s": self.tau0, "parts": parts, "starts_inside_violation": late,
               "no_room": t_s >= t_e - 1e-9}
        self.regions.append(rec)
        if rec["no_room"]:  # no window: the horizon's loop runs none for it
            logger.warning("event at %.1f s (attempt %d): no replanning region, it would start at "
                           "%.1f s, after the mission's end at %.1f s; the plan continues",
                           t, event.attempt, t_s, t_e)
        if late:
            logger.warning("region [%.1f, %.1f]: starts after the plan already violates %s",
                           t_s, t_e, late)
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
            matching = [r for r in rels if _matches(r, a)]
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

    def _replan(self, event, t0, t1, state0, plan, budget, rejoin, info, start):
        import pyomo_ucav

        sit, w = event.situation, self.spec.window
        x0 = {v: {s: float(state0[f"{v}.{s}"][0]) for s in STATES} for v in self.vehicles}
        executing = plan
        plan = _without_holds(plan)  # rejoin, track and guess the plan, not a held course
        # the window ends on the path of the plan that follows it (owner of t1), shift seconds late
        ref_traj = plan.segments[_owner(plan, t1)][2]
        ref = reference_polynomials(ref_traj, t1, w.max_shift_s, self.vehicles, t1 - t0 - w.min_phase_s)
        releases = self.window_releases(sit, plan, t0, t1, rejoin, x0)
        wscn, bounds_t, releases = window_scenario(self.base, sit, t0, t1, releases, w)
        hard = rejoin and w.rejoin == "hard"
        weight = w.rejoin_weight if rejoin else w.terminal_weight
        popups = [th for th in sit.threats if th.standoff_km]
        # standoff radius per member: R_zone + dR_d + margin, or less if the window starts closer
        # (then "no closer than at the start"); none if it starts inside the zone itself
        margin = self.base.threat_model.zone_margin_km
        radius, skipped = {}, []
        for th in popups:
            for v in self.vehicles:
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
        # the structure is built once per key; each window writes its data (pyomo_ucav.reuse)
        data = WindowData(wscn, t0, t1, x0, ref, radius, bounds_t,
                          track=lambda tt: _continuous_guess(plan, tt, t0, t1))
        key = window_key(wscn, hard, weight, popups, radius, commanded, tracking=True)
        build = lambda: build_window_model(  # noqa: E731
            wscn, hard, weight, popups, radius, commanded, self.base.threat_model.zone_margin_km, w)
        reuse = pyomo_ucav.Reuse(self.models if w.reuse_models else None, key,
                                 lambda m: set_window_data(m, data))
        # the d/dtau start values only for a solver that sees them (cyipopt eliminates them)
        guess = lambda m: initialize_window(m, wscn, plan, bounds_t, releases, t0,  # noqa: E731
                                            derivatives=self.base.solver.name != "cyipopt")
        # the first mesh: the last window's of the same structure (its final mesh, in normalised
        # phase time), else uniform; the meshes depend on the problem sequence, not the clock
        meshes = self.last_mesh.get(key) if w.start_mesh == "previous" else None
        if meshes is None:
            meshes = {f"phase[{p + 1}].t": pyomo_ucav.Mesh.uniform(k, w.degree)
                      for p, k in enumerate(initial_intervals(bounds_t, w.interval_s))}
        info["start_mesh"] = "previous" if meshes is self.last_mesh.get(key) else "uniform"
        options = {**self.base.solver.options, **w.solver_options}
        # meshes decided by the error and the refinement budget alone (deterministic); the wall
        # clock only enforces the deadline (IPOPT's max_wall_time, and the engine's budget check)
        config = pyomo_ucav.HPConfig(
            tol=w.tol, degree_range=tuple(w.node_range), strategy="curvature",
            max_iterations=w.max_refinements + 1, solver=self.base.solver.name, options=options,
            path_points=w.path_points, warm_options={**self.base.solver.warm_options, **w.warm_options},
            select=_WindowSelection(w.accept_tol))
        checks = {}  # mesh iteration -> (solution, trajectory, fly check, its seconds)

        def check(model, iteration):  # the plan of a solved mesh, flown (`flycheck.fly_check`)
            if iteration not in checks:
                t_c = time.perf_counter()
                sol = extract(model, wscn)
                traj = PiecewiseTrajectory(sol, sit.targets, "replan@%.1f" % t0, control_bounds=bounds(wscn))
                fly = fly_check(traj, wscn, t0, t1, threats=sit.threats, envelope_tol=w.fly_tolerance,
                                interval_times=traj.interval_times())
                checks[iteration] = (sol, traj, fly, time.perf_counter() - t_c)
            return checks[iteration]
        # refine_until = "flies": a mesh whose dynamics error passes acceptance and whose plan
        # flies is used as it is (more refinement would only buy accuracy the check does not need)
        accept = (lambda model, row: row.max_dynamics <= w.accept_tol and check(model, row.iteration)[2].ok) \
            if w.refine_until == "flies" else None
        hp = pyomo_ucav.solve_hp(build, mesh=meshes, config=config, initialize=guess, accept=accept,
                                 verbose=False, deadline=start + budget, reuse=reuse)
        res = hp.result
        if res is not None and res.ok:
            self.last_mesh[key] = dict(hp.meshes)
        info["hp_s"] = hp.total_time
        info.update({"rejoin_mode": ("hard" if hard else "soft") if rejoin else None,
                "releases": [{"vehicle": v, "target": a.target, "target_km": a.position_km,
                              "commanded_time_s": a.commanded_time_s, "guess_s": tg} for v, a, tg in releases],
                "standoff_skipped": skipped, "hp_reason": hp.reason, "meshes": len(hp.history),
                "mesh_history": [{"iteration": h.iteration, "points": h.n_collocation,
                                  "variables": h.n_variables, "constraints": h.n_constraints,
                                  "status": h.status, "max_error": h.max_error, "max_dynamics": h.max_dynamics,
                                  "max_path": h.max_path, "ipopt": h.ipopt_iterations,
                                  "build_s": h.build_time, "solve_s": h.solve_time, "error_s": h.error_time}
                                 for h in hp.history],
                "state0": x0, "reference": ref_traj, "reference_label": getattr(ref_traj, "label", ""),
                "reference_fit_error": ref["fit_error"], "shift_range_s": ref["range"]})
        iterations = sum(h.ipopt_iterations or 0 for h in hp.history)
        meshes_used = len(hp.history)
        if res is None or not res.ok:
            info["wall_s"] = time.perf_counter() - start
            return pyomo_ucav.WindowPlan(False, None, status=res.status if res else "error",
                                         iterations=iterations, info=info, meshes=meshes_used)
        # the worst relative cut 1 - d^2/r^2 of each sudden threat's standoff (0: kept)
        info["standoff_cut"] = {f"{i}/{k}": float(pyo.value(hp.model.standoff_slack[i, k]))
                                for i in self.vehicles for k in hp.model.POPUP}
        # used only if it flies: dynamics error within tolerance, bounds and eq (6) between the nodes
        selected = hp.selected if hp.selected is not None else len(hp.history) - 1
        inside = sum(c[3] for c in checks.values())  # fly checks run by `accept` (in hp_s)
        sol, traj, fly, _ = check(hp.model, selected)
        info["fly_s"] = sum(c[3] for c in checks.values()) - inside  # the one after the hp loop
        info["fly_checks"] = len(checks)
        info["fly_check"] = {"ok": fly.ok, "excess": fly.excess, "failures": fly.failures,
                             "position_departure_m": fly.position_departure_m,
                             "min_zone_clearance_km": fly.min_zone_clearance_km,
                             "min_separation_km": fly.min_separation_km}
        why = []
        # the estimate of the mesh whose solution is returned (a later mesh may have failed): its
        # dynamics error; the path constraints are judged by the fly check, against the true
        # limits on its fine grid (the window's own envelope rows are backed off)
        err = max((float(np.max(e.dynamics)) for e in (hp.errors or {}).values()), default=math.nan)
        if not err <= w.accept_tol:
            why.append("dynamics error %.2e > window.accept_tol %g after %d meshes" % (
                err, w.accept_tol, meshes_used))
        why += fly.failures
        if why:
            info["wall_s"] = time.perf_counter() - start
            return pyomo_ucav.WindowPlan(False, None, status=res.status, iterations=iterations, info=info,
                                         reason="does not fly: " + "; ".join(why), meshes=meshes_used)
        info.update(objective=sol["objective"], nlp_objective=res.objective,
                    terminal_cost=pyo.value(hp.model.window_terminal),
                    shift_s={v: pyo.value(hp.model.shift[v]) for v in self.vehicles},
                    solution=sol, release_result=sol["releases"])
        # past t1 the window holds course until a later window (or, for the last, the rejoined
        # plan's tail, `settle`) takes over: a refused window then leaves no gap
        held = ContingencyHold(traj, executing.end)
        info["trajectory"] = held
        info["wall_s"] = time.perf_counter() - start
        return pyomo_ucav.WindowPlan(True, held, status=res.status, objective=res.objective,
                                     iterations=iterations, info=info, meshes=meshes_used,
                                     valid_until=executing.end)

    # ------------------------------------------------------------------ the loop
    def run(self, verbose=True):
        """Run `pyomo_ucav.RollingHorizon` over the whole plan; returns its `HorizonResult`."""
        from pyomo_ucav.horizon import RollingHorizon

        h = self.spec.horizon
        rh = RollingHorizon(self.plan, self.trigger, self.region, self.replan, horizon=h.horizon_s,
                            execution=h.execution_s, budget=self.budget, check_every=h.check_every_s,
                            verbose=verbose)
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
            if not w["rejoin"] or w.get("settled") or traj is None or id(traj) not in owners:
                continue
            w["settled"] = True
            t1, ref = w["t1"], w["reference"]
            end = traj(np.array([t1]))
            dm = {v: float(end[f"{v}.m"][0] - ref(np.array([t1 - w["shift_s"][v]]))[f"{v}.m"][0])
                  for v in self.vehicles}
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


def _continuous_guess(plan, tt, t0, t1):
    """The plan at times tt, with every jump where its owner changes inside (t0, t1) faded out by t1.

    (A window's plan ends off the following plan when that one could not be
    met; the guess of the next window starts on the former and ends on the latter.)
    """
    vals = plan(tt)
    for tb in sorted({seg[0] for seg in plan.segments} | {seg[1] for seg in plan.segments}):
        if not t0 < tb < t1 - 1e-9:
            continue
        before, after = plan(np.array([tb - 1e-9])), plan(np.array([tb]))
        fade = np.where(tt >= tb, (t1 - tt) / (t1 - tb), 0.0)
        for k in vals:
            if k.rsplit(".", 1)[1] in STATES and not k.endswith(".m"):
                vals[k] = vals[k] + (before[k][0] - after[k][0]) * fade
    return vals


def initialize_window(m, wscn, plan, spans, releases, t0, derivatives=True):
    """Initial guess of a window from the executing plan (masses shifted by the window's releases).

    ``derivatives``: also set the d/dtau variables from the rates (an evaluation of
    every right-hand side in Python); without it they keep their values -- IPOPT
    through `pyomo_ucav.solve`'s elimination never sees them (x = P z + q).
    """
    rels = plan_releases(plan)
    drop = wscn.weapon.mass_kg / si_scale("m")
    lim = bounds(wscn)
    for p in m.P:
        b = m.phase[p]
        a, e = spans[p - 1]
        if not b.T.fixed:
            b.T.set_value(e - a)
        taus = list(b.t)
        tt = a + (e - a) * np.array(taus)
        vals = _continuous_guess(plan, tt, t0, spans[-1][1])
        for v in m.V:
            jumps = np.array([sum(1 for r in rels if r["vehicle"] == v and t0 < r["time"] <= t) for t in tt])
            done = sum(1 for q, (rv, _, _) in enumerate(releases) if rv == v and q < p - 1)
            for j, tau in enumerate(taus):
                for s in STATES:
                    var = getattr(b, s)[v, tau]
                    if var.fixed:
                        continue
                    val = vals[f"{v}.{s}"][j]
                    if s == "m":
                        val = val + drop * jumps[j] - drop * done
                    lo, hi = lim[s]
                    var.set_value(float(np.clip(val, lo if lo is not None else -np.inf,
                                                hi if hi is not None else np.inf)))
                for c in CONTROLS:
                    lo, hi = lim[c]
                    getattr(b, c)[v, tau].set_value(float(np.clip(vals[f"{v}.{c}"][j], lo, hi)))
    for e in m.E_TIMED:
        if not m.s_plus[e].fixed:
            err = spans[e - 1][1] - m.ucav.events[e - 1].commanded_time_s
            m.s_plus[e].set_value(max(err, 0.0))
            m.s_minus[e].set_value(max(-err, 0.0))
    if derivatives:
        set_derivatives_from_rates(m)
    return m


# ============================================================================== run, checks, output
@dataclass
class OnlineResult:
    """What `run_online` produced (the JSON document is ``doc``)."""

    spec: OnlineScenario
    base: Scenario
    planner: OnlinePlanner
    horizon: object  # pyomo_ucav.horizon.HorizonResult
    checks: dict
    doc: dict
    figures: list = field(default_factory=list)
    out_dir: Path | None = None

    @property
    def plan(self):
        return self.planner.plan

    @property
    def records(self):
        return self.horizon.records

    @property
    def failures(self):
        """What the executed (flown) trajectory breaks: zones, standoffs, separation, envelope, assignments."""
        c, out = self.checks, []
        out += [f"inside the zone of {k} by {-v:.3f} km" for k, v in c["zone_clearance_km"].items() if v <= 0.0]
        out += [f"standoff of {k} short by {-v:.3f} km" for k, v in c["standoff_margin_km"].items()
                if v < -STANDOFF_TOL_KM]
        if c["min_separation_km"] < c["safe_distance_km"]:
            out.append(f"separation {c['min_separation_km']:.3f} km < R_safe {c['safe_distance_km']} km")
        out += c["envelope_failures"]
        out += [f"{v}'s assignment not met" for v, ok in c["assignments_met"].items() if not ok]
        return out

    @property
    def ok(self):
        """The mission was flown without breaking any check (windows may have been refused)."""
        return not self.failures


def _repo_root():
    return Path(__file__).resolve().parents[2]


def resolve_offline_result(spec, source):
    """Path of the offline result file named by the online scenario, or None if absent."""
    if not spec.offline_result:
        return None
    for base in (Path.cwd(), _repo_root(), Path(source).parent):
        p = base / spec.offline_result
        if p.exists():
            return p
    return None


def load_offline_solution(path, offline_toml):
    """``(solution, reason)`` from a ``pyomo-ucav plan`` result file; solution None if unusable."""
    from pyomo_ucav.io import read_json

    doc = read_json(path)
    if doc.get("status") not in ("optimal", "acceptable"):
        return None, f"{path}: status {doc.get('status')!r}"
    if doc.get("scenario") is not None and doc["scenario"] != Path(offline_toml).read_text():
        return None, f"{path} was planned for another version of {offline_toml}"
    return doc["model"]["solution"], f"loaded {path}"


def ensure_offline(scenario_path, verbose=True):
    """The offline result file the online scenario names; planned with ``pyomo-ucav plan`` if missing or stale.

    Returns its path (``offline_result``, relative to the repository when not
    found from the working directory).
    """
    from pyomo_ucav.cli import main as cli_main

    scenario_path = Path(scenario_path)
    spec, _ = load_online(scenario_path)
    offline_toml = scenario_path.parent / spec.offline
    path = resolve_offline_result(spec, scenario_path)
    why = "missing"
    if path is not None:
        solution, why = load_offline_solution(path, offline_toml)
        if solution is not None:
            return path
    path = path or (_repo_root() / (spec.offline_result or f"runs/{offline_toml.stem}/result.json"))
    if verbose:
        print(f"offline plan {path}: {why}; planning {offline_toml} (pyomo-ucav plan)")
    rc = cli_main(["plan", str(offline_toml), "--out", str(path.parent)] + ([] if verbose else ["--quiet"]))
    if rc != 0 or not path.exists():
        raise RuntimeError(f"offline planning of {offline_toml} failed (exit status {rc})")
    return path


def solve_offline(base, verbose=True):
    """The offline plan with the hp planner (the scenario's mesh and node range); returns the solution dict."""
    from pyomo_ucav.plan import run_plan

    from .protocol import plan_spec

    hp = run_plan(plan_spec(base), verbose=verbose)
    if hp.result is None or not hp.result.ok:
        raise RuntimeError(f"offline planning failed ({hp.reason})")
    return extract(hp.model, base)


def sample(plan, t):
    """The executed (spliced) trajectory at times t: {"vehicle.var": array}."""
    return plan(np.asarray(t, float))


def executed_checks(planner, res, dt=0.05):
    """Fine-grid checks of the executed trajectory (see the report's ``checks``)."""
    plan, base = planner.plan, planner.base
    mission_end = mission_end_time(plan)
    t = np.append(np.arange(plan.start, mission_end, dt), mission_end)
    vals = plan(t)
    sit = planner.situation_at(math.inf)
    out = {"grid_step_s": dt, "mission_end_s": mission_end, "offline_end_s": planner.offline.t1,
           "zone_clearance_km": {}, "standoff_margin_km": {},
           "events_after_mission": [k for k, ev in enumerate(planner.spec.events) if ev.time_s >= mission_end]}
    for k in out["events_after_mission"]:
        logger.warning("event %d at %.1f s comes after the mission's end (%.1f s): nothing to replan",
                       k, planner.spec.events[k].time_s, mission_end)
    for v in planner.vehicles:
        x, y, z = (vals[f"{v}.{k}"] for k in "xyz")
        for th in sit.threats:
            d = np.sqrt((x - th.position_km[0]) ** 2 + (y - th.position_km[1]) ** 2 + z**2)
            after = t >= (th.detected_s or 0.0)
            out["zone_clearance_km"][f"{v}/{th.name}"] = float((d - th.zone_radius_km).min())
            if th.standoff_km and after.any():  # a threat known only after the mission has no standoff
                out["standoff_margin_km"][f"{v}/{th.name}"] = float((d[after] - th.clearance_km).min())
    sep = []
    for a, b in formation.member_pairs(planner.vehicles):
        d = np.sqrt(sum((vals[f"{a}.{k}"] - vals[f"{b}.{k}"]) ** 2 for k in "xyz"))
        sep.append(float(d.min()))
    out["min_separation_km"] = min(sep) if sep else math.inf
    out["safe_distance_km"] = base.formation.safe_distance_km
    # jumps of the executed trajectory where its owner changes
    gaps = []
    for tb in sorted({s[0] for s in plan.segments[1:]} | {s[1] for s in plan.segments[1:]}):
        if not plan.start < tb < plan.end:
            continue
        a, b = plan(np.array([tb - 1e-7])), plan(np.array([tb]))
        g = {"t": tb, "from": plan.label_at(tb - 1e-7), "to": plan.label_at(tb)}
        for v in planner.vehicles:
            g[v] = {"position_m": 1e3 * float(math.sqrt(sum((a[f"{v}.{k}"][0] - b[f"{v}.{k}"][0]) ** 2 for k in "xyz"))),
                    "speed_m_s": 1e3 * abs(float(a[f"{v}.v"][0] - b[f"{v}.v"][0])),
                    "angle_deg": float(np.degrees(max(abs(a[f"{v}.{k}"][0] - b[f"{v}.{k}"][0])
                                                      for k in ("gamma", "psi", "alpha", "beta", "mu")))),
                    "mass_kg": 1e3 * abs(float(a[f"{v}.m"][0] - b[f"{v}.m"][0]))}
        gaps.append(g)
    out["splices"] = gaps
    out["max_splice_position_gap_m"] = max((g[v]["position_m"] for g in gaps for v in planner.vehicles), default=0.0)
    out["max_splice_angle_gap_deg"] = max((g[v]["angle_deg"] for g in gaps for v in planner.vehicles), default=0.0)
    wd, arrival = {}, arrival_times(plan)
    for v in base.vehicles:
        at = plan(np.array([arrival[v.name]]))
        p = np.array([at[f"{v.name}.{k}"][0] for k in "xyz"])
        wd[v.name] = 1e3 * float(np.linalg.norm(p - [v.withdrawal.x_km, v.withdrawal.y_km, v.withdrawal.z_km]))
    out["withdrawal_error_m"] = wd
    out["arrival_s"] = arrival
    # the mission's assignments as flown
    flown = plan_releases(plan)
    out["releases"] = flown
    out["assignments_met"] = {v: (a is None or any(_matches(r, a) for r in flown))
                              for v, a in sit.assignments.items()}
    out["objective"] = executed_objective(planner, t, vals, flown, sit)
    # bounds and the specified eq (6) envelope on the same grid (the windows were checked as flown)
    fly = fly_check(plan, base, plan.start, mission_end, threats=sit.threats, dt=dt, integrate=False,
                    interval_times=interval_times(plan))
    out["envelope_excess"] = fly.excess
    out["envelope_where"] = fly.where
    out["envelope_failures"] = fly.limit_failures  # zones and separation are checked above
    return out


def arrival_times(plan):
    """{vehicle: when the executed plan reaches its withdrawal point} (the tail owning the plan's end)."""
    seg = plan.segments[_owner(plan, plan.end)][2]
    arrival = getattr(seg, "arrival", None) or {v: getattr(seg, "t1", plan.end) for v in seg.vehicles}
    return {v: float(x) for v, x in arrival.items()}


def mission_end_time(plan):
    """When the formation has withdrawn (the last member's arrival): eq (12)'s t_f."""
    return max(arrival_times(plan).values())


def executed_objective(planner, t, vals, flown, sit):
    """Eq (12) terms of the executed trajectory, whole mission and inside the replanning regions."""
    from scipy.integrate import trapezoid

    base = planner.base
    sites = _sites(base, sit)
    w = base.weights
    r_safe, width = 1e3 * base.formation.safe_distance_km, 1e3 * base.formation.collision_width_km

    def terms(mask):
        tm = t[mask]
        p_thr = sum(thr.joint_probability(sites, 1e3 * vals[f"{v}.x"][mask], 1e3 * vals[f"{v}.y"][mask],
                                          1e3 * vals[f"{v}.z"][mask], 1e3 * vals[f"{v}.v"][mask], NUMPY)
                    for v in planner.vehicles)
        col = 0.0
        for a, b in formation.member_pairs(planner.vehicles):
            dsq = 1e6 * sum((vals[f"{a}.{k}"][mask] - vals[f"{b}.{k}"][mask]) ** 2 for k in "xyz")
            col = col + obj_terms.collision_indicator(dsq, r_safe, width, NUMPY)
        return {"time": float(tm[-1] - tm[0]), "threat": float(trapezoid(p_thr, tm)),
                "collision": float(trapezoid(col, tm))}

    whole = terms(np.ones_like(t, bool))
    coop = 0.0
    for r in flown:
        a = sit.assignments.get(r["vehicle"])
        if a is not None and _matches(r, a) and a.commanded_time_s is not None:
            coop += abs(r["time"] - a.commanded_time_s)
    whole["cooperative_time"] = coop
    weights = {"time": w.time, "threat": w.threat, "collision": w.collision, "cooperative_time": w.cooperative_time}
    out = {"mission": {"terms": whole, "J_paper": sum(weights[k] * whole[k] for k in whole),
                       "J": sum(weights[k] * whole[k] for k in whole) / w.time_scale_s}}
    regions = []
    for reg in planner.regions:
        mask = (t >= reg["t_start"]) & (t <= reg["t_end"])
        if mask.sum() < 2:
            continue
        rt = terms(mask)
        rt["cooperative_time"] = 0.0
        regions.append({"t_start": reg["t_start"], "t_end": reg["t_end"], "terms": rt,
                        "J_paper": sum(weights[k] * rt[k] for k in rt)})
    out["regions"] = regions
    return out


def _sites(base, sit):
    from .threats import ThreatSite

    types = base.threat_types
    out = []
    for th in sit.threats:
        tt = types[th.type]
        out.append(ThreatSite(name=th.name, kind=tt.kind, x=1e3 * th.position_km[0], y=1e3 * th.position_km[1],
                              zone_radius=1e3 * tt.zone_radius_km, r50=1e3 * tt.r50_km if tt.r50_km else None,
                              exponent=tt.exponent_c1, p_max=tt.p_max, width=1e3 * tt.width_km,
                              speed_scale=tt.speed_scale_m_s))
    return out


def _record_dict(r, window):
    return {"event": repr(r.event), "t0": r.t0, "t1": r.t1, "executed_until": r.executed_until,
            "status": r.status, "accepted": r.accepted, "wall_time_s": r.wall_time, "budget_s": r.budget,
            "faster_than_budget": r.wall_time <= r.budget, "ipopt_iterations": r.iterations,
            "nlp_objective": r.objective, "reason": r.reason,
            "window": {k: v for k, v in (window or {}).items()
                       if k not in ("reference", "trajectory") and (k != "solution" or r.accepted)}}


def run_online(scenario_path, out_dir=None, offline=None, verbose=True, figures=True):
    """Run an online scenario end to end (module doc); returns an `OnlineResult`.

    ``offline``: the offline plan as a solution dict (`solution.extract`), a
    result file path, or None (the file's ``offline_result`` if present and
    planned for the current offline scenario, else solved with the hp planner).
    Prints one line per window; with ``out_dir`` writes the figures and
    ``result.json`` there.
    """
    core = logging.getLogger("pyomo.core")
    level = core.level
    core.setLevel(logging.ERROR)  # W1002 on values a hair outside bounds; restored on return
    try:
        return _run_online(scenario_path, out_dir, offline, verbose, figures)
    finally:
        core.setLevel(level)


def _run_online(scenario_path, out_dir, offline, verbose, figures):
    from pyomo_ucav.io import write_json

    scenario_path = Path(scenario_path)
    spec, base = load_online(scenario_path)
    offline_toml = scenario_path.parent / spec.offline
    t_start = time.perf_counter()
    if offline is None:
        path = resolve_offline_result(spec, scenario_path)
        solution, why = (load_offline_solution(path, offline_toml) if path else (None, "no offline result file"))
        if solution is None:
            if verbose:
                print(f"offline plan: {why}; solving {offline_toml} with the hp planner")
            solution, why = solve_offline(base, verbose), "solved with the hp planner"
    elif isinstance(offline, (str, Path)):
        solution, why = load_offline_solution(offline, offline_toml)
        if solution is None:
            raise ValueError(why)
    else:
        solution, why = offline, "given"
    offline_time = time.perf_counter() - t_start
    if verbose:
        print(f"{spec.title}\noffline plan: {why}")
    planner = OnlinePlanner(spec, base, offline_trajectory(solution, base), scenario_path)
    res = planner.run(verbose=verbose)
    checks = executed_checks(planner, res)
    recs = [_record_dict(r, w) for r, w in zip(res.records, planner.windows)]
    walls = [r.wall_time for r in res.records]
    key = scenario_path.stem
    summary = {
        "events": len(res.events), "windows": len(res.records),
        "accepted": sum(r.accepted for r in res.records),
        "all_accepted": all(r.accepted for r in res.records),
        "replan_wall_time_total_s": float(sum(walls)), "replan_wall_time_max_s": max(walls, default=0.0),
        "budget_s": planner.budget, "all_within_budget": all(r.wall_time <= r.budget for r in res.records),
        "regions": [(g["t_start"], g["t_end"]) for g in planner.regions],
        "window_objective_sum": float(sum(w["objective"]["J"] for w in planner.windows if "objective" in w)),
        "window_objective_paper_sum": float(sum(w["objective"]["J_paper"] for w in planner.windows
                                                if "objective" in w)),
        "paper": PAPER.get(key),
    }
    doc = {"online_scenario_file": str(scenario_path), "online_scenario": scenario_path.read_text(),
           "offline_scenario_file": str(offline_toml), "offline_source": why, "offline_time_s": offline_time,
           "settings": spec.model_dump(mode="json"), "summary": summary,
           "events": [{"time": t, "event": repr(e), "causes": [asdict(c) for c in e.causes]} for t, e in res.events],
           "regions": planner.regions, "replans": recs, "checks": checks,
           "flown_segments": _flown_segments(planner), "offline_solution": solution,
           "executed": _executed_samples(planner)}
    out = OnlineResult(spec, base, planner, res, checks, doc, [], Path(out_dir) if out_dir else None)
    if verbose:
        _print_summary(out)
    if out_dir:
        out_dir = Path(out_dir)
        out_dir.mkdir(parents=True, exist_ok=True)
        if figures:
            out.figures = plot_online(out, out_dir)
            doc["figures"] = [str(f) for f in out.figures]
        write_json(out_dir / "result.json", doc)
        if verbose:
            print(f"wrote {out_dir / 'result.json'} and {len(out.figures)} figures")
    return out


def _flown_segments(planner):
    """The pieces of the executed trajectory in time order: [{t0, t1, label, window}].

    ``window`` is the index of the accepted window (into ``replans``) whose
    polynomials (``replans[i].window.solution``) fly that piece, None for the
    offline plan (``offline_solution``) or its shifted tail.
    """
    plan = planner.plan
    end = mission_end_time(plan)
    cuts = sorted({plan.start, end} | {x for a, b, _, _ in plan.segments for x in (a, b) if plan.start < x < end})
    index = {id(w.get("trajectory")): k for k, w in enumerate(planner.windows) if w.get("trajectory") is not None}
    out = []
    for a, b in zip(cuts[:-1], cuts[1:]):
        seg = plan.segments[_owner(plan, 0.5 * (a + b))]
        k = index.get(id(seg[2]))
        if out and out[-1]["label"] == seg[3] and out[-1]["window"] == k:
            out[-1]["t1"] = b
        else:
            out.append({"t0": a, "t1": b, "label": seg[3], "window": k})
    return out


def _executed_samples(planner, dt=0.5):
    """The executed trajectory every ``dt`` s, to the mission's end (the last member's withdrawal)."""
    plan = planner.plan
    end = mission_end_time(plan)
    t = np.append(np.arange(plan.start, end, dt), end)
    vals = plan(t)
    labels = [plan.label_at(x) for x in t]
    return {"t": t, "segment": labels, "units": {s: u for s, u in (("x", "km"), ("y", "km"), ("z", "km"),
                                                                   ("v", "km/s"), ("m", "t"))},
            "values": {k: vals[k] for k in vals}}


def _print_summary(out):
    s, c = out.doc["summary"], out.checks
    print(f"windows: {s['windows']} ({s['accepted']} accepted), replanning wall time total "
          f"{s['replan_wall_time_total_s']:.2f} s, max {s['replan_wall_time_max_s']:.2f} s "
          f"(budget {s['budget_s']:.1f} s per window)")
    for reg in out.planner.regions:
        if reg.get("no_room"):
            print(f"  no region for the event at {reg['event_time']:.1f} s (attempt {reg['attempt']}): it would "
                  f"start at {reg['t_start']:.2f} s, after the mission's end at {reg['t_end']:.2f} s")
        else:
            print(f"  region [{reg['t_start']:.2f}, {reg['t_end']:.2f}] s from the event at {reg['event_time']:.1f} s")
    print(f"  executed: min separation {c['min_separation_km']:.3f} km (R_safe {c['safe_distance_km']}), "
          f"min standoff margin {min(c['standoff_margin_km'].values(), default=math.nan):.3f} km, "
          f"min zone clearance {min(c['zone_clearance_km'].values()):.3f} km, "
          f"max splice gap {c['max_splice_position_gap_m']:.3g} m")
    mo = c["objective"]["mission"]
    print(f"  objective of the executed mission: J_paper (T_ref = 1 s) {mo['J_paper']:.3f}; "
          f"windows: sum J_paper {s['window_objective_paper_sum']:.3f}")
    if s.get("paper"):
        print(f"  paper: replanning runtime {s['paper']['runtime_s']} s, objective {s['paper']['objective']}")


# ============================================================================== figures
LEADER_OFF, FOLLOWER_OFF = "tab:blue", "tab:cyan"  # paper Figs 17-24: offline blue / cyan
LEADER_ON, FOLLOWER_ON = "red", "magenta"  # replanned: red / magenta


def _colours(base):
    names = sorted(base.vehicle_names, key=lambda n: base.vehicle(n).role != "leader")
    off = [LEADER_OFF, FOLLOWER_OFF, "tab:green", "tab:olive"]
    on = [LEADER_ON, FOLLOWER_ON, "darkorange", "purple"]
    return ({n: off[k % 4] for k, n in enumerate(names)}, {n: on[k % 4] for k, n in enumerate(names)})


def _replanned_mask(plan, t):
    return np.array([plan.label_at(x).startswith("replan") for x in t])


def plot_online(out, out_dir):
    """Figures like the paper's Figs 17-20 (case 1) / 21-24 (case 2); returns their paths."""
    from matplotlib.figure import Figure
    from matplotlib.patches import Circle

    planner, base = out.planner, out.base
    plan = planner.plan
    offline = plan.segments[0][2]  # the offline plan, held past its end
    t_end = max(mission_end_time(plan), planner.offline.t1)
    t = np.append(np.arange(plan.start, t_end, 0.1), t_end)
    ex, off = plan(t), offline(t)
    t_off = t <= planner.offline.t1
    off = {k: np.where(t_off, x, np.nan) for k, x in off.items()}
    rep = _replanned_mask(plan, t)
    c_off, c_on = _colours(base)
    sit = planner.situation_at(math.inf)
    title = out.spec.title
    paths = []

    # -- Fig 17 / 21: trajectories (2-D, zoom with every window's plan, 3-D)
    fig = Figure(figsize=(19, 6.4))
    ax2, axz = fig.add_subplot(1, 3, 1), fig.add_subplot(1, 3, 2)
    ax3 = fig.add_subplot(1, 3, 3, projection="3d")
    for th in sit.threats:
        tt = base.threat_types[th.type]
        col = "tab:red" if tt.kind == "radar" else "tab:olive"
        new = th.detected_s is not None
        for ax in (ax2, axz):
            ax.add_patch(Circle(th.position_km, th.zone_radius_km, fill=True, alpha=0.10, color=col))
            ax.add_patch(Circle(th.position_km, th.zone_radius_km, fill=False, color=col,
                                    ls=":" if new else ("--" if tt.kind == "radar" else "-"), lw=1.6 if new else 1.0))
            if new:
                ax.add_patch(Circle(th.position_km, th.clearance_km, fill=False, color="k", ls=":", lw=0.8))
            ax.annotate(th.name + (f" (new, {th.detected_s:g} s)" if new else ""), th.position_km,
                        ha="center", va="center", fontsize=7, color=col)
        _hemisphere(ax3, th.position_km, th.zone_radius_km, col, ":" if new else "-")
    old_targets = {tg.name: tg.position_km for tg in base.targets}
    for ax in (ax2, axz):
        for n, p in sit.targets.items():
            ax.plot(p[0], p[1], "k.", ms=10)
            ax.annotate(n, p[:2], xytext=(4, 4), textcoords="offset points", fontsize=8)
            if n in old_targets and tuple(old_targets[n]) != tuple(p):
                q = old_targets[n]
                ax.plot(q[0], q[1], "x", color="grey", ms=7)
                ax.annotate("", p[:2], q[:2], arrowprops={"arrowstyle": "->", "color": "grey"})
    for v in planner.vehicles:
        for ax in (ax2, axz):
            ax.plot(off[f"{v}.x"], off[f"{v}.y"], color=c_off[v], lw=1.6, label=f"{v} offline")
            xe, ye = np.where(rep, ex[f"{v}.x"], np.nan), np.where(rep, ex[f"{v}.y"], np.nan)
            ax.plot(xe, ye, color=c_on[v], lw=2.2, label=f"{v} replanned (executed)")
        ax3.plot(off[f"{v}.x"], off[f"{v}.y"], off[f"{v}.z"], color=c_off[v], lw=1.4)
        ax3.plot(np.where(rep, ex[f"{v}.x"], np.nan), np.where(rep, ex[f"{v}.y"], np.nan),
                 np.where(rep, ex[f"{v}.z"], np.nan), color=c_on[v], lw=2.2)
    for w in planner.windows:  # every window's whole plan (dotted), in the zoom
        if "solution" not in w:
            continue
        for v in planner.vehicles:
            xs = np.concatenate([ph["x"] for ph in w["solution"]["vehicles"][v]])
            ys = np.concatenate([ph["y"] for ph in w["solution"]["vehicles"][v]])
            axz.plot(xs, ys, ":", color=c_on[v], lw=0.9)
            axz.plot(xs[0], ys[0], "|", color="k", ms=8)
    for r in plan_releases(plan):
        v = r["vehicle"]
        p = plan(np.array([r["time"] - 1e-9]))
        for ax in (ax2, axz):
            ax.plot(p[f"{v}.x"][0], p[f"{v}.y"][0], "*", color=c_on[v] if r["segment"].startswith("replan")
                    else c_off[v], ms=13, mec="k", label=f"release {v} -> {r['target']} ({r['time']:.1f} s)")
    for ax in (ax2, axz):
        ax.set(xlabel="x (North) [km]", ylabel="y (East) [km]")
        ax.set_aspect("equal")
        ax.grid(alpha=0.3)
    ax2.set_title("(a) 2-D: offline and executed replanned trajectories")
    ax2.legend(fontsize=6.5, loc="lower right")
    if rep.any():
        sel = rep
        xs = np.concatenate([ex[f"{v}.x"][sel] for v in planner.vehicles])
        ys = np.concatenate([ex[f"{v}.y"][sel] for v in planner.vehicles])
        pad = 3.0
        axz.set_xlim(xs.min() - pad, xs.max() + pad)
        axz.set_ylim(ys.min() - pad, ys.max() + pad)
    axz.set_title("(b) replanning region: windows' plans (dotted, | = window start)")
    lo, hi = np.array(ax3.get_xlim3d()), np.array(ax3.get_ylim3d())
    ax3.set_zlim3d(0, ax3.get_zlim3d()[1])
    ax3.set_box_aspect((np.ptp(lo), np.ptp(hi), 3.0 * ax3.get_zlim3d()[1]))
    ax3.set(xlabel="x [km]", ylabel="y [km]", zlabel="z [km]", title="(c) 3-D (altitude x3)")
    ax3.view_init(elev=28, azim=-125)
    fig.suptitle(f"{title}: replanned trajectories (cf. paper Fig 17 / 21)")
    paths.append(_save(fig, out_dir / "online_trajectories.png"))

    # -- Figs 18 / 22 and 19 / 23: controls and states
    spans = [(g["t_start"], g["t_end"]) for g in planner.regions]
    panels_u = [("alpha_dot", "(a) alpha rate [deg/s]", np.degrees), ("beta_dot", "(b) beta rate [deg/s]", np.degrees),
                ("mu_dot", "(c) mu rate [deg/s]", np.degrees), ("delta", "(d) throttle [-]", lambda a: a)]
    panels_x = [("v", "(a) v [m/s]", lambda a: 1e3 * a), ("gamma", "(b) gamma [deg]", np.degrees),
                ("psi", "(c) psi [deg]", np.degrees), ("m", "(d) m [kg]", lambda a: 1e3 * a),
                ("alpha", "(e) alpha [deg]", np.degrees), ("beta", "(f) beta [deg]", np.degrees),
                ("mu", "(g) mu [deg]", np.degrees), ("z", "(h) z [km]", lambda a: a)]
    for name, panels, shape, fname in (("controls", panels_u, (2, 2), "online_controls.png"),
                                       ("states", panels_x, (2, 4), "online_states.png")):
        fig = Figure(figsize=(max(14, 5 * shape[1]), 3.8 * shape[0]))
        axes = fig.subplots(*shape, sharex=True)
        for ax, (key, ttl, conv) in zip(np.atleast_1d(axes).flat, panels):
            for v in planner.vehicles:
                ax.plot(t, conv(off[f"{v}.{key}"]), color=c_off[v], lw=1.2, label=f"{v} offline")
                ax.plot(t, conv(np.where(rep, ex[f"{v}.{key}"], np.nan)), color=c_on[v], lw=1.6,
                        label=f"{v} replanned")
            for a, b in spans:
                ax.axvspan(a, b, color="grey", alpha=0.1)
            ax.set(title=ttl)
            ax.grid(alpha=0.3)
        np.atleast_1d(axes).flat[0].legend(fontsize=7)
        fig.suptitle(f"{title}\n{name} (grey: replanning region; cf. paper Fig {18 if name == 'controls' else 19}"
                     f" / {22 if name == 'controls' else 23})")
        paths.append(_save(fig, out_dir / fname))

    # -- Fig 20 / 24: relative distance with R_safe
    fig = Figure(figsize=(9, 4.6))
    ax = fig.subplots()
    for a, b in formation.member_pairs(planner.vehicles):
        d_off = np.sqrt(sum((off[f"{a}.{k}"] - off[f"{b}.{k}"]) ** 2 for k in "xyz"))
        d_ex = np.sqrt(sum((ex[f"{a}.{k}"] - ex[f"{b}.{k}"]) ** 2 for k in "xyz"))
        ax.plot(t, d_off, color="tab:blue", lw=1.4, label=f"|{a} - {b}| offline")
        ax.plot(t, np.where(rep, d_ex, np.nan), color="red", lw=2.0, label=f"|{a} - {b}| replanned (executed)")
    ax.axhline(base.formation.safe_distance_km, color="tab:blue", ls="--",
               label=f"R_safe = {base.formation.safe_distance_km} km")
    for a, b in spans:
        ax.axvspan(a, b, color="grey", alpha=0.1)
    ax.set(xlabel="time [s]", ylabel="relative distance [km]",
           title=f"{title}: relative distance (cf. paper Fig 20 / 24)")
    ax.set_ylim(bottom=0)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    paths.append(_save(fig, out_dir / "online_separation.png"))
    return paths
