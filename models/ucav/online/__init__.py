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
Step 1), at most ``region.max_attempts`` times. An event that becomes known
during a region (a later entry of the file's events) ends that region if the plan
violates it (`OnlinePlanner.interrupt`, before each later window), else the
windows after it know it. An event may add, move or withdraw targets
(``remove_targets``), assign them, or let the general control agent allocate the
open ones (``allocate``, `OnlinePlanner.allocate`: once per event, from the
members' positions then; `allocation`).

**Who plans a window** (``window.architecture``, paper section 2): ``"joint"``,
every member in one NLP; ``"sequential"``, the leader's window problem first,
then each follower's with the window plans before it as escort tracks
(`OnlinePlanner._replan_sequential`), used only if every agent's plan is and
their union flies.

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

**The final window** (``region.final_within_s``, 15 s by default): a region that
would end less than that before the formation's withdrawal (the plan's last
arrival) runs to it, and its last window ends the mission as the offline
problem does (`model.WindowForm`'s ``final``): every member at its withdrawal
point (Table 3), the window's length free between ``window.final_length`` times
its nominal length, eq (12)'s time term counting again; no rejoin, no terminal
cost, no shift and no tracking cost (the plan it would track jumps back onto
the offline path at the window's start: tracking it pulled online case 2's
final window into +6 / -2.7 g oscillations and did not fly). After it the
formation holds course past the withdrawal, as the offline plan does
(`HeldTrajectory`); the mission ends at the window's own end. Without it a
region ending there rejoins the plan's last seconds, the hardest window of all:
online case 2's, 1-2 km above and behind the plan after the climb over the
SAM-B's standoff sphere, was refused on every mesh and setting tried, and the
formation then held course at 3 km past the withdrawal point. Sequential
windows (``window.architecture = "sequential"``, since stop 30; they kept the
rejoin before and online case 2's last one was refused the same way): the
leader's final window, then the follower's against the leader's plan (its
track held on its final course past its arrival, `escort`), each member
arriving at its own free time and holding course after it
(`FormationTrajectory` of `HeldTrajectory` parts, ``arrival`` per member);
the union is flown to the last arrival, each member's bounds and envelope
to its own.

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
``window.path_points`` points inside each interval, exceeds ``window.tol``,
and only until a mesh's plan is accepted and flies (``window.refine_until =
"flies"``, `solve_hp`'s ``accept``: more refinement would buy accuracy no
check asks for): the meshes depend on the problem alone, never on the wall
clock, so the same scenario flies the same trajectory on every run.

**Built once** (`window`, `pyomo_ucav.reuse`): a window's structure
(`window.build_window_model`, named by `window.window_key`) is kept apart from
its data (`window.WindowData`, written by `window.set_window_data` as fixed
Vars and bounds). The planner keeps the discretised models and their NLPs by
structure and mesh (``window.reuse_models``, ``window.kept_models``): every
window of a structure after its first starts on a kept model (the uniform first
mesh, ``window.start_mesh``), and when that mesh flies the window is one IPOPT
solve on an NLP already written, with its own data.  The wall clock is the
deadline only (`solve_hp`'s ``deadline``: no mesh started after it, IPOPT's
``max_wall_time`` cut to what is left; and the engine's budget check); an
unconverged window returns the mesh `_WindowSelection` prefers.  The window's control-dependent
envelope rows are tightened by ``window.envelope_backoff`` (10 %) at its nodes
(`build_model`'s back-off): between the nodes of a coarse window the
interpolated controls overshoot by a few per cent (pitch and roll rates 2.4
and 2.8 % in a window of the pop-up study). A window is used only if it flies:
the dynamics error of its estimate at most ``window.accept_tol`` (0.05 by
default; the refinement's ``tol`` is 1e-3) and `flycheck.fly_check` passed (its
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


Modules: `schema` (the scenario file), `situation` (what is known, triggers, region),
`trajectories` (what is flown), `window` (the window problem: structure, data, guess),
`planner` (`OnlinePlanner`), `run` (`run_online`, checks, result file), `plots`.
"""

from .schema import HorizonSettings, OnlineScenario, RegionSettings, WindowSettings, check_online, load_online
from .trajectories import (
    ContingencyHold,
    FormationTrajectory,
    HeldTrajectory,
    PiecewiseTrajectory,
    ShiftedTrajectory,
    arrival_times,
    interval_times,
    mission_end_time,
    offline_trajectory,
    plan_releases,
)
from .situation import Cause, Event, RegionSpec, Situation, arc_length, replanning_region
from .window import (
    WindowData,
    build_window_model,
    initialize_window,
    reference_polynomials,
    set_window_data,
    window_key,
    window_scenario,
)
from .planner import OnlinePlanner
from .run import (
    PAPER,
    OnlineResult,
    ensure_offline,
    executed_checks,
    executed_objective,
    load_offline_solution,
    resolve_offline_result,
    run_online,
    sample,
    solve_offline,
)
from .plots import plot_online

__all__ = [
    "OnlineScenario",
    "load_online",
    "check_online",
    "PiecewiseTrajectory",
    "offline_trajectory",
    "HeldTrajectory",
    "ShiftedTrajectory",
    "ContingencyHold",
    "FormationTrajectory",
    "plan_releases",
    "ensure_offline",
    "executed_checks",
    "Situation",
    "Cause",
    "Event",
    "RegionSpec",
    "replanning_region",
    "arc_length",
    "OnlinePlanner",
    "OnlineResult",
    "run_online",
    "plot_online",
    "PAPER",
    "mission_end_time",
    "arrival_times",
    "interval_times",
    "WindowData",
    "build_window_model",
    "set_window_data",
    "window_key",
    "window_scenario",
    "reference_polynomials",
    "initialize_window",
    "WindowSettings",
    "HorizonSettings",
    "RegionSettings",
    "load_offline_solution",
    "resolve_offline_result",
    "solve_offline",
    "sample",
    "executed_objective",
]
