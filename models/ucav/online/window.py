"""The online window problem (paper §4.1): the formation model over one window, its data kept apart.

A window ``[t0, t1]`` solves `model.build_model` of a *window scenario*
(`window_scenario`: the known threats, targets and assignments, the window
times) with a fixed duration, every state at ``t0`` fixed, the end on the
path of the plan that follows it and the costs of `online`'s module doc.

Its components split in two (`pyomo_ucav.reuse`):

* **structure** (`build_window_model`): which phases, threats, targets,
  sudden threats and standoffs, rejoin mode, costs. Two windows with equal
  `window_key` build the same components;
* **data** (`WindowData`, written by `set_window_data` into a discretised
  model): the start time and duration, the initial state, the reference
  polynomials of the plan to rejoin and their shift range, the standoff radii,
  the tracked plan at every node, the phases' duration bounds. All of them are
  fixed Vars or bounds, never numbers inside an expression, so one NLP written
  for the first window of a structure serves every later one on the same
  mesh: only its bounds change.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from typing import Callable

import numpy as np
import pyomo.environ as pyo
from pyomo.dae import Integral

from ..guess import set_derivatives_from_rates
from ..model import WindowForm, build_model
from ..scenario import Scenario, scenario_from_dict
from ..variables import CONTROLS, STATES, bounds, si_scale
from .trajectories import plan_releases

__all__ = [
    "WindowData",
    "window_key",
    "window_scenario",
    "build_window_model",
    "set_window_data",
    "reference_polynomials",
    "initial_intervals",
    "TERMINAL_SCALE",
    "TRACKING_SCALE",
    "REJOIN_STATES",
    "SHIFT_DEGREE",
    "continuous_guess",
    "initialize_window",
]

# terminal-cost scales (model units: km, km/s, rad)
TERMINAL_SCALE = {"x": 1.0, "y": 1.0, "z": 1.0, "v": 0.05, "gamma": 0.2, "psi": 0.2}
# tracking-cost scales (model units): the terminal ones, and 0.1 rad for the aerodynamic angles
TRACKING_SCALE = {**TERMINAL_SCALE, "alpha": 0.1, "beta": 0.1, "mu": 0.1}


def initial_intervals(spans, interval_s):
    """Mesh intervals per phase: one per ``interval_s``; a release phase (free duration) at least 2."""
    if len(spans) == 1:
        return [max(1, math.ceil((spans[0][1] - spans[0][0]) / interval_s - 1e-9))]
    return [max(2, math.ceil((b - a) / interval_s - 1e-9)) for a, b in spans]


def window_scenario(base, sit, t0, t1, releases, w):
    """The offline scenario turned into the window problem's scenario.

    Known threats and targets, window times; members with a release in the
    window keep their assignment as ``target`` (``release_time_s`` = t_ic, or
    the guessed time just to order the phases), the others have none.
    Returns ``(scenario, guessed phase spans, releases in the model's phase order)``.
    """
    d = base.model_dump(mode="json")
    d["title"] = f"{base.title} | window [{t0:.2f}, {t1:.2f}] s"
    d["threats"] = [{"name": th.name, "type": th.type, "position_km": list(th.position_km)} for th in sit.threats]
    d["targets"] = [{"name": n, "position_km": list(p)} for n, p in sit.targets.items()]
    by_vehicle = {v: (a, tg) for v, a, tg in releases}
    for veh in d["vehicles"]:
        a, tg = by_vehicle.get(veh["name"], (None, None))
        veh["target"] = a.target if a else None
        veh["release_time_s"] = (a.commanded_time_s if a.commanded_time_s is not None else tg) if a else None
    ms = w.min_phase_s
    d["mission"].update(
        start_time_s=t0,
        final_time_s=[t0 + 0.5 * (t1 - t0), t1 + 1.0],
        final_time_guess_s=t1,
        release_window_s=[t0 + ms, t1 - ms],
    )
    cuts = [t0] + [tg for _, _, tg in releases] + [t1]
    d["mesh"] = {
        "intervals": initial_intervals(list(zip(cuts[:-1], cuts[1:])), w.interval_s),
        "degree": w.degree,
        "node_range": list(w.node_range),
        "tol": w.tol,
        "max_refinements": w.max_refinements,
    }
    scn = scenario_from_dict(d, source=f"window [{t0:.2f}, {t1:.2f}] s")
    # the model orders the phases by release_time_s, then file order: follow it
    order = [e.vehicle for e in scn.release_events()]
    releases = sorted(releases, key=lambda r: order.index(r[0]))
    cuts, last = [t0], t0
    for _, _, tg in releases:
        last = min(max(tg, last + 0.5 * ms), t1 - ms)
        cuts.append(last)
    cuts.append(t1)
    return scn, list(zip(cuts[:-1], cuts[1:])), releases


REJOIN_STATES = ("x", "y", "z", "v", "gamma", "psi", "alpha", "beta", "mu")
SHIFT_DEGREE = 6  # polynomial degree of the plan's states as functions of the shift


def reference_polynomials(traj, t1, max_shift, vehicles, max_delay):
    """The plan ``traj`` at ``t1 - shift`` as polynomials in ``u = shift / scale`` (power basis).

    ``shift`` lies in ``[-max_shift, min(max_shift, max_delay)]``, clipped to
    the trajectory's domain: > 0 rejoins behind (late), < 0 ahead.  Returns
    {"range", "scale", "coef": {(vehicle, state): coefficients}, "fit_error": max |fit - plan| per state}.
    """
    lo, hi = -max_shift, min(max_shift, max(max_delay, 0.0))
    lo = max(lo, t1 - getattr(traj, "t1", math.inf))
    hi = min(hi, t1 - getattr(traj, "t0", -math.inf))
    if hasattr(traj, "smooth_interval"):  # do not fit across a phase boundary (a release: kinks)
        a, b = traj.smooth_interval(t1)
        lo, hi = max(lo, t1 - b + 1e-6), min(hi, t1 - a - 1e-6)
    lo, hi = min(lo, 0.0), max(hi, 0.0)
    scale = max(abs(lo), abs(hi), 1e-9)
    shifts = np.linspace(lo, hi, 41)
    fine = np.linspace(lo, hi, 161)
    vals, check = traj(t1 - shifts), traj(t1 - fine)
    coef, err = {}, {}
    for v in vehicles:
        for st in REJOIN_STATES:
            if hi - lo < 1e-9:
                c = np.array([vals[f"{v}.{st}"][0]])
            else:
                c = (
                    np.polynomial.Chebyshev.fit(shifts / scale, vals[f"{v}.{st}"], SHIFT_DEGREE, domain=[-1, 1])
                    .convert(kind=np.polynomial.Polynomial)
                    .coef
                )
            coef[v, st] = c
            e = np.abs(np.polynomial.polynomial.polyval(fine / scale, c) - check[f"{v}.{st}"]).max()
            err[st] = max(err.get(st, 0.0), float(e))
    return {"range": (lo, hi), "scale": scale, "coef": coef, "fit_error": err}


@dataclass(frozen=True)
class WindowData:
    """What changes from one window to the next of the same structure (module doc).

    ``x0[vehicle][state]``: the state at ``t0`` (model units); ``ref``:
    `reference_polynomials` of the plan after the window; ``radius[(vehicle,
    threat)]``: the standoff kept from each sudden threat [km]; ``spans``: the
    guessed phase times; ``track(tt)``: the executing plan at the times ``tt``
    (``{"vehicle.state": array}``), or None without a tracking cost; ``length_range``:
    the bounds of the final window's free length [s] (`build_window_model`'s ``final``).
    """

    scenario: Scenario
    t0: float
    t1: float
    x0: dict
    ref: dict
    radius: dict
    spans: list
    track: Callable | None = None
    length_range: tuple | None = None


def window_key(wscn, hard, weight, popups, radius, commanded, final=False) -> tuple:
    """A hashable name of a window's structure: windows with equal keys build the same components."""
    threats = tuple((th.name, th.type, tuple(th.position_km)) for th in wscn.threats)
    events = tuple(
        (e.vehicle, e.target, tuple(wscn.target(e.target).position_km), e.commanded_time_s)
        for e in wscn.release_events()
    )
    return (
        tuple(wscn.vehicle_names),
        threats,
        events,
        bool(hard),
        float(weight),
        tuple((th.name, tuple(th.position_km)) for th in popups),
        tuple(sorted(radius)),
        tuple(commanded),
        bool(final),
    )


def build_window_model(wscn, hard, weight, popups, radius, commanded, w, escort=None, final=False):
    """The window problem's structure: `model.build_model` of the window scenario in its window
    form (`model.WindowForm`), plus the window's own constraints and costs (``m.extra_cost``).

    Undiscretised; discretise it, then write a window's data with
    `set_window_data` (`online` passes both to `pyomo_ucav.solve_hp`).
    ``hard``: the states ``w.rejoin_states`` at t1 equal the reference (the plan
    after the window at ``t1 - shift``, ``m.window_reference``), the others cost
    ``weight * ((x(t1) - ref) / scale)^2`` (without ``hard``: position, speed
    and angles do). The delay costs eq (12)'s time weight,
    ``omega_1 max_k shift_k / T_ref``; with ``w.tracking_weight`` > 0 the tracking
    cost over the window. ``radius`` (its keys): the members and sudden threats with a
    standoff; ``commanded[e]``: release e keeps its commanded time (eq 9). ``escort``
    (sequential planning, an `escort.Escort`): the window plans of the agents before
    this one, kept R_safe from and in eq (8) (`model.build_model`). ``final``: the
    window ends the mission (`model.WindowForm`'s ``final``: at the withdrawal
    positions, its length free in ``WindowData.length_range``): no rejoin, no terminal
    cost, no shift and no tracking cost (the package doc says why); eq (12)'s time term
    is the mission's again.
    """
    # the model's window form: start, initial state and length data, a free end (zones and
    # separation held there unless the end is pinned: to the plan, hard, or to the withdrawal,
    # final), releases inside
    form = WindowForm(
        end_constraints=not (hard or final), min_phase_s=w.min_phase_s, commanded=tuple(commanded), final=final
    )
    m = build_model(wscn, escort, envelope_backoff=w.envelope_backoff, window=form)
    last = m.phase[m.P.last()]
    t_b = last.t.last()
    # sudden threats: standoff R_zone + dR_d (+ the model's zone margin), an exact penalty on
    # one slack per member and threat (window.standoff = "soft", online module doc) or hard
    m.POPUP = pyo.Set(initialize=[th.name for th in popups], ordered=True)
    where = {th.name: th.position_km for th in popups}
    m.standoff_slack = pyo.Var(
        m.V, m.POPUP, bounds=(0.0, 1.0), initialize=0.0, doc="worst relative cut 1 - d^2/r^2 of each standoff (0: kept)"
    )
    if w.standoff == "hard":
        m.standoff_slack.fix(0.0)
    m.STANDOFF = pyo.Set(initialize=sorted(radius), dimen=2, ordered=True)
    m.standoff_radius = pyo.Var(m.STANDOFF, initialize=1.0, doc="standoff kept from a sudden threat [km]")
    m.standoff_radius.fix()

    def standoff(b, i, k, t):
        p = b.index()
        if (
            (i, k) not in radius
            or (p == m.P.first() and t == b.t.first())
            or (hard and p == m.P.last() and t == b.t.last())
        ):
            return pyo.Constraint.Skip
        cx, cy = where[k]
        return ((b.x[i, t] - cx) ** 2 + (b.y[i, t] - cy) ** 2 + b.z[i, t] ** 2) / m.standoff_radius[
            i, k
        ] ** 2 + m.standoff_slack[i, k] >= 1.0

    for p in m.P:
        b = m.phase[p]
        b.standoff = pyo.Constraint(m.V, m.POPUP, b.t, rule=standoff)
    m.window_standoff = pyo.Expression(
        expr=w.standoff_weight * pyo.quicksum(m.standoff_slack[i, k] for i in m.V for k in m.POPUP)
    )
    # the end of the window on the following plan's path, shift seconds late: the plan's states
    # there as polynomials in u = shift / scale (coefficients and 1 / scale are data)
    m.shift = pyo.Var(m.V, initialize=0.0, doc="delay of each member's rejoin along the plan [s]")
    m.shift_max = pyo.Var(initialize=0.0, doc="delay of the formation's withdrawal [s]")
    m.shift_bound = pyo.Constraint(m.V, rule=lambda m, i: m.shift[i] <= m.shift_max)
    m.REJOIN = pyo.Set(initialize=REJOIN_STATES, ordered=True)
    m.COEF = pyo.RangeSet(0, SHIFT_DEGREE)
    m.ref_coef = pyo.Var(
        m.V, m.REJOIN, m.COEF, initialize=0.0, doc="power-basis coefficients of the plan at t1 - shift (model units)"
    )
    m.ref_coef.fix()
    m.ref_inv_scale = pyo.Var(initialize=1.0, doc="1 / the shift's scale [1/s]")
    m.ref_inv_scale.fix()

    def horner(m, i, s):
        u = m.shift[i] * m.ref_inv_scale
        expr = m.ref_coef[i, s, SHIFT_DEGREE]
        for j in range(SHIFT_DEGREE - 1, -1, -1):
            expr = expr * u + m.ref_coef[i, s, j]
        return expr

    m.window_reference = pyo.Expression(m.V, m.REJOIN, rule=horner)
    # states without an ODE (beta in coordinated flight) are held at 0: nothing to rejoin
    equal = tuple(s for s in w.rejoin_states if s in m.STATE) if hard and not final else ()
    if equal:
        m.REJOIN_EQUAL = pyo.Set(initialize=equal, ordered=True)
        m.window_rejoin = pyo.Constraint(
            m.V,
            m.REJOIN_EQUAL,
            rule=lambda m, i, s: (getattr(last, s)[i, t_b] - m.window_reference[i, s]) / TRACKING_SCALE[s] == 0.0,
        )
    soft = [] if final else [s for s in (REJOIN_STATES if hard else TERMINAL_SCALE) if s not in equal and s in m.STATE]
    m.window_terminal = pyo.Expression(
        expr=weight
        * sum(
            ((getattr(last, s)[i, t_b] - m.window_reference[i, s]) / TRACKING_SCALE[s]) ** 2 for i in m.V for s in soft
        )
    )
    wts = wscn.weights
    m.window_delay = pyo.Expression(expr=wts.time * m.shift_max / wts.time_scale_s)  # eq (12): t_f grows
    # tracking: int sum ((x - plan) / scale)^2 dt, the plan (data) at every node of the guessed phases
    total = 0.0
    tracked = [s for s in TRACKING_SCALE if s in m.STATE]
    if w.tracking_weight > 0.0 and not final:
        m.TRACKED = pyo.Set(initialize=tracked, ordered=True)
        for p in m.P:
            b = m.phase[p]
            b.track_ref = pyo.Var(m.V, m.TRACKED, b.t, initialize=0.0, doc="the executing plan (data)")
            b.track_ref.fix()
            # T inside the sum: one small term per state (T times the whole sum made one dense
            # Hessian block of every state and reference of the node: 3x the NLP's Hessian)
            b.J_track = Integral(
                b.t,
                wrt=b.t,
                rule=lambda b, t: sum(
                    b.T * ((getattr(b, s)[i, t] - b.track_ref[i, s, t]) / TRACKING_SCALE[s]) ** 2
                    for i in m.V
                    for s in tracked
                ),
            )
            total = total + b.J_track
        total = w.tracking_weight * total / wts.time_scale_s
    m.window_tracking = pyo.Expression(expr=total)
    m.extra_cost.set_value(m.window_terminal + m.window_delay + m.window_tracking + m.window_standoff)
    return m


def set_window_data(m, data: WindowData):
    """Write one window's data (`WindowData`) into a discretised window model (module doc)."""
    wscn, t0, t1 = data.scenario, data.t0, data.t1
    m.ucav = dataclasses.replace(m.ucav, scenario=wscn)
    first = m.phase[m.P.first()]
    t_a = first.t.first()
    m.t_start.fix(t0)
    final = m.ucav.window.final
    if not final:
        m.window_length.fix(t1 - t0)
    for v in m.V:
        for s in STATES:
            getattr(first, s)[v, t_a].fix(data.x0[v][s])
    for p in m.P:  # as `build_model` bounds a duration: by the window scenario's latest t_f
        m.phase[p].T.setub(wscn.mission.final_time_s[1])
    if final:  # the mission's last window: its length free between the data's bounds
        lo, hi = data.length_range
        m.window_length.setlb(lo)
        m.window_length.setub(hi)
        m.window_length.set_value(min(max(t1 - t0, lo), hi))
    elif len(m.P) == 1:
        first.T.fix(t1 - t0)
    for key in m.STANDOFF:
        m.standoff_radius[key].fix(data.radius[key])
    ref = data.ref
    lo, hi = ref["range"]
    m.ref_inv_scale.fix(1.0 / ref["scale"])
    for (v, s), c in ref["coef"].items():
        c = np.concatenate([np.asarray(c, float), np.zeros(SHIFT_DEGREE + 1 - len(c))])
        for j in m.COEF:
            m.ref_coef[v, s, j].fix(float(c[j]))
    for var in list(m.shift.values()) + [m.shift_max]:
        var.setlb(lo)
        var.setub(hi)
        if hi - lo < 1e-9 or final:  # (the final window rejoins nothing)
            var.fix(0.0)
        elif var.fixed:
            var.unfix()
    if data.track is not None and m.component("TRACKED") is not None:
        for p in m.P:
            b = m.phase[p]
            a, e = data.spans[p - 1]
            taus = list(b.t)
            vals = data.track(a + (e - a) * np.array(taus))
            for i in m.V:
                for s in m.TRACKED:
                    series = vals[f"{i}.{s}"]
                    for j, tau in enumerate(taus):
                        b.track_ref[i, s, tau].fix(float(series[j]))
    return m


# ============================================================================== initial guess
def continuous_guess(plan, tt, t0, t1):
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
        vals = continuous_guess(plan, tt, t0, spans[-1][1])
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
                    var.set_value(
                        float(np.clip(val, lo if lo is not None else -np.inf, hi if hi is not None else np.inf))
                    )
                for c in CONTROLS:
                    lo, hi = lim[c]
                    getattr(b, c)[v, tau].set_value(float(np.clip(vals[f"{v}.{c}"][j], lo, hi)))
    if m.ucav.escort is not None:  # sequential planning: the absolute time of every node
        for p in m.P:
            b = m.phase[p]
            a, e = spans[p - 1]
            for tau in b.t:
                if not b.escort_time[tau].fixed:
                    b.escort_time[tau].set_value(a + (e - a) * tau)
    for e in m.E_TIMED:
        if not m.s_plus[e].fixed:
            err = spans[e - 1][1] - m.ucav.events[e - 1].commanded_time_s
            m.s_plus[e].set_value(max(err, 0.0))
            m.s_minus[e].set_value(max(-err, 0.0))
    if derivatives:
        set_derivatives_from_rates(m)
    return m
