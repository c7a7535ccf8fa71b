"""The online scenario file: its sections, validation and the checks against the offline scenario.

Part of `models.ucav.online` (the package doc describes the method).
"""

from __future__ import annotations

import logging
import math
from pathlib import Path
from typing import Annotated, Literal

from pydantic import Field, ValidationError


from ..flycheck import ENVELOPE_TOL
from ..scenario import Name, ScenarioError, _Section, describe_error, load_scenario, out_of_range, read_toml
from .situation import Situation

logger = logging.getLogger("pyomo_ucav")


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
    """What becomes known at ``time_s``: threats, target updates, new assignments vehicle -> target.

    ``remove_targets``: targets withdrawn; an assignment on one ends (a member's planned
    release there is dropped by the next window). ``allocate``: the general control agent
    assigns the open targets (known after this event, not yet attacked) to the members again
    (paper section 2; `allocation`), from their positions on the executing plan at
    ``time_s``; instead of ``assign``.
    """

    time_s: float = Field(ge=0.0, le=3600.0)
    description: str = ""
    threats: list[PopupThreat] = []
    targets: list[TargetUpdate] = []
    remove_targets: list[Name] = []
    assign: dict[Name, Name] = {}
    allocate: bool = False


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
    # a region that would end less than this before the formation's withdrawal runs to it: its
    # last window then plans to the withdrawal point at a free time (the mission's end, a final
    # window), not back onto the plan (ours: a rejoin there, on the plan's last seconds, is the
    # hardest window of all; online case 2's was refused on every setting tried); None: never
    final_within_s: float | None = Field(15.0, ge=0.0, le=600.0)


class WindowSettings(_Section):
    """The window NLP: mesh (paper §5.3: node range [3, 5]), hp settings, rejoin and terminal costs."""

    node_range: tuple[Annotated[int, Field(ge=1, le=30)], Annotated[int, Field(ge=1, le=30)]] = (3, 5)
    degree: int = Field(3, ge=1, le=30)
    interval_s: float = Field(3.0, ge=0.1, le=100.0)
    tol: float = Field(1e-3, gt=0.0, lt=1.0)
    max_refinements: int = Field(2, ge=0, le=20)
    # refine a window only while refinement pays (pyomo_ucav.HPConfig.progress_ratio): a refined
    # mesh whose worst error is above this fraction of the mesh before's ends the window's
    # refinement (the best mesh is then judged as always). Off by measurement (stop 26): on the
    # 200 pop-up draws (examples/studies/popup_threats.toml) 0.5 lost 9 missions (114 -> 105
    # clean) and saved none; a window's error is not monotone in its meshes (of 144 windows used
    # after refinement, 41 had a mesh whose error grew), so no ratio tells a window that will fly
    # from one that will not. It did cut online case 2's refused last window from 3 meshes and
    # 11.3 s to 2 meshes (0.356 -> 0.317, 12 -> 45 points). A number in (0, 1] turns it on
    progress_ratio: float | None = Field(None, gt=0.0, le=1.0)
    rejoin: Literal["hard", "soft"] = "hard"
    # a sudden threat's standoff R_zone + dR_d: an exact penalty on its worst cut, or a constraint
    standoff: Literal["soft", "hard"] = "soft"
    standoff_weight: float = Field(10.0, gt=0.0, le=1e6)  # per unit of 1 - d^2/r^2 (J is O(0.1))
    # the control-dependent eq (6) limits tightened at the window's nodes (`build_model`): the
    # interpolated controls of a coarse window overshoot them between the nodes by a few %.
    # 0.1 by measurement: on 100 pop-up draws of online case 1 (examples/studies/popup_backoff.toml,
    # the same draws for both) 54 missions flew clean against 50 with 0.05 (5 saved, 1 lost), the
    # median window 1.68 against 2.55 s; online case 2's median window 1.76 against 2.23 s
    envelope_backoff: float = Field(0.1, ge=0.0, lt=0.5)
    # with rejoin = "hard": the states equal to the plan at the rejoin; the others get rejoin_weight
    rejoin_states: list[Literal["x", "y", "z", "v", "gamma", "psi", "alpha", "beta", "mu"]] = ["x", "y", "z"]
    terminal_weight: float = Field(0.01, ge=0.0, le=1e3)
    rejoin_weight: float = Field(10.0, ge=0.0, le=1e6)
    min_phase_s: float = Field(1.0, ge=0.01, le=30.0)
    max_shift_s: float = Field(8.0, ge=0.0, le=60.0)  # |delay| of the rejoin along the plan's path
    # the final window's free length, as fractions of its nominal length (the region's end minus
    # its start); ours: half of it to twice it
    final_length: tuple[Annotated[float, Field(gt=0.0, le=10.0)], Annotated[float, Field(gt=0.0, le=10.0)]] = (
        0.5,
        2.0,
    )
    tracking_weight: float = Field(0.1, ge=0.0, le=1e3)  # pull of the whole window towards the plan
    # the hp estimate also checks the path constraints and bounds at this many points inside
    # every interval, so that the refinement sees what the fly check will see
    path_points: int = Field(8, ge=0, le=100)
    fly_tolerance: float = Field(ENVELOPE_TOL, ge=0.0, le=1.0)  # envelope excess a flown plan may have
    # a window is used only if its dynamics error is at most this (refinement aims at tol) and it
    # flies (flycheck): its controls through the specified dynamics stay within 25 m of its path,
    # and bounds, envelope, zones and separation hold on a fine grid. 0.05 (was 0.01, stop 25):
    # the fly check is what judges the plan; with 0.01 the mesh-0 plans of case 1's first and
    # case 2's first windows, which fly, were refined 2 and 1 more times (bench/results_online_accept.md)
    accept_tol: float = Field(5e-2, gt=0.0, lt=1.0)
    # who plans a window (paper section 2): "joint", every member in one NLP; "sequential", the
    # leader's window first, then each follower's against the window plans before it
    architecture: Literal["joint", "sequential"] = "joint"
    solver_options: dict[str, float | int | str] = {}
    warm_options: dict[str, float | int | str] = {}  # on the window's warm meshes, over the offline file's
    # build once: a window whose structure and mesh an earlier window had is solved on that
    # window's model and NLP with its own data (pyomo_ucav.reuse); at most kept_models are kept
    reuse_models: bool = True
    kept_models: int = Field(12, ge=1, le=200)
    # build ahead: once a window is decided, the next window of the region is built (model on its
    # first mesh, NLP, templates) from the plan as it then stands, in the slack of the window
    # before (pyomo_ucav.horizon's prepare; real-time iteration's preparation phase). Time past
    # that slack counts against the next window's budget. Needs reuse_models
    prepare_ahead: bool = True
    # the first mesh of a window: uniform, or the final mesh of the last window of the same structure
    # (uniform measured faster with refine_until = "flies": its coarse mesh often flies, and it is
    # the kept model of every window of the structure; bench/results_online.md)
    start_mesh: Literal["uniform", "previous"] = "uniform"
    # refine while above tol ("tol"), or only until a mesh's plan is accepted and flies ("flies")
    refine_until: Literal["flies", "tol"] = "flies"
    # how a window's NLP is evaluated (pyomo_ucav.HPConfig.nlp): an NL file through ASL (kept
    # models: written once), from the compiled templates (no NL file), "auto" (templates where
    # the model allows), or "asl-first": the first (kept) mesh through ASL, whose evaluations are
    # faster on a small window NLP solved again and again, the refined meshes (built once) from
    # templates, whose derivative code is generated when the window is built ahead
    # (pyomo_ucav.prepare_hp), so a refined mesh writes no NL file: the set-up of case 2's second
    # window's refined mesh 0.09 against 0.32 s; that window 1.13 against 1.78 s with stop 28's
    # settings, the adaptive first mesh included (bench/results_online_session29_quiet.md)
    nlp: Literal["auto", "template", "asl", "asl-first"] = "asl-first"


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


def load_online(path, overrides=None):
    """Read an online scenario file; returns ``(OnlineScenario, offline Scenario)``.

    ``overrides``: ``{section: {field: value}}`` merged into the file's tables
    before validation. Raises `ScenarioError` naming the file and the field
    (dotted path), as `scenario.load_scenario` does for the offline file it names.
    """
    path = Path(path)
    data = read_toml(path)
    for section, values in (overrides or {}).items():
        data[section] = {**data.get(section, {}), **values}
    try:
        spec = OnlineScenario.model_validate(data)
    except ValidationError as exc:
        field_, message = describe_error(exc.errors()[0], OnlineScenario)
        if len(exc.errors()) > 1:
            message += f" (and {len(exc.errors()) - 1} more error(s))"
        raise ScenarioError(path, field_, message) from None
    offline_path = path.parent / spec.offline
    if not offline_path.is_file():
        raise ScenarioError(path, "offline", f"offline scenario {spec.offline!r} not found (looked for {offline_path})")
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
        fail(
            "window.min_phase_s",
            out_of_range(
                w.min_phase_s,
                f"< horizon.horizon_s / 2 = {h.horizon_s / 2:g} "
                "(a window must hold a release min_phase_s from both ends)",
            ),
        )
    if w.node_range[0] > w.node_range[1]:
        fail("window.node_range", out_of_range(list(w.node_range), "lower bound <= upper bound"))
    if not w.node_range[0] <= w.degree <= w.node_range[1]:
        fail("window.degree", out_of_range(w.degree, f"inside window.node_range {list(w.node_range)}"))
    if w.final_length[0] > w.final_length[1]:
        fail("window.final_length", out_of_range(list(w.final_length), "lower fraction <= upper fraction"))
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
            fail(
                f"{f}.time_s",
                out_of_range(
                    ev.time_s,
                    f"inside the mission [{t_lo:g}, {t_hi:g}) s (the offline scenario's start_time_s, final_time_s)",
                ),
            )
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
        for j, name in enumerate(ev.remove_targets):
            if name not in targets:
                fail(f"{f}.remove_targets[{j}]", f"unknown target {name!r}; known then: {sorted(targets)}")
            targets.discard(name)
        if ev.allocate and ev.assign:
            fail(
                f"{f}.allocate",
                "an event either assigns targets (assign) or lets the general control "
                "agent allocate them (allocate = true), not both",
            )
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
