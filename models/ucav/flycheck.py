"""Does a plan fly?  Bounds and the eq (6) envelope on a fine time grid, with the specified physics.

A plan (any ``t -> {"vehicle.var": model-unit values}``, `online.PiecewiseTrajectory`
and the spliced `pyomo_ucav.horizon.Plan` among them) is sampled every ``dt``
seconds on [t0, t1) and, given its mesh intervals, at 16 points inside each
and just before each end (`check_grid`: an interval's last stretch, after
its last LGR node, is where a control polynomial overshoots, and a regular
grid steps over it in a short interval; found when a flown mission broke a
pitch-rate limit by 6.7 % that its window's 0.05 s grid had not seen).  Its controls are what the
actuators fly: saturated at their Table 2 bounds (`PiecewiseTrajectory` clips
them).  On that grid:

* every state bound of Table 2 (model units; altitude to ``ALTITUDE_TOL_KM``,
  the others to ``STATE_BOUND_FRACTION`` of their range, the tolerances of `recheck`);
* every eq (6) limit as the reference note specifies it (`specified.envelope`,
  not the model's code), to ``ENVELOPE_TOL`` in scaled units (rates over their
  limit, load factor over n_max, q over q_max; C_L - C_L,max and Mach as they are);
* the hemisphere of every known threat (slant range > R_zone) and the pairwise
  separation (>= R_safe);
* the flight itself: eqs (1)-(2) as specified, integrated with `scipy.integrate.solve_ivp`
  (RK45, rtol = atol = 1e-6 in SI: on the synthetic windows of the tests the departures
  equal DOP853's at 1e-8 to 2 cm, in a fifth of the time) with the plan's saturated
  controls from its state every ``RESTART_S`` seconds,
  may depart from the plan's positions by at most ``position_tol_m`` (``integrate=True``).

`fly_check` returns a `FlyReport`; an online window is used only if its report
is ``ok`` (`online.OnlinePlanner`), and the executed trajectory of an online run
is reported the same way (`online.executed_checks`).
"""

import math
from dataclasses import dataclass, field

import numpy as np
from scipy.integrate import solve_ivp

from . import specified
from .recheck import ALTITUDE_TOL_KM, POSITION_TOL_M, STATE_BOUND_FRACTION
from .variables import CONTROLS, STATES, bounds, si_scale

ENVELOPE_TOL = 0.01  # scaled eq (6) units: 1 % of a rate limit, of n_max, of q_max; 0.01 in C_L or Mach
GRID_STEP_S = 0.05
POINTS_PER_INTERVAL = 16  # equispaced check points inside every mesh interval (`check_grid`)
CONTROL_SAMPLE_S = 0.001
RESTART_S = 2.0  # the flight is restarted from the plan's state this often (about a window interval)


@dataclass
class FlyReport:
    """Worst excess beyond each limit on the grid (0: within), and what failed its tolerance."""

    t0: float
    t1: float
    dt: float
    excess: dict = field(default_factory=dict)
    where: dict = field(default_factory=dict)  # limit -> (time s, vehicle) of its worst excess
    min_zone_clearance_km: float = math.inf
    min_separation_km: float = math.inf
    position_departure_m: dict = field(default_factory=dict)  # vehicle -> max |integrated - plan|
    limit_failures: list = field(default_factory=list)  # bounds and eq (6) beyond their tolerance
    other_failures: list = field(default_factory=list)  # the flight itself, zones, separation

    @property
    def failures(self):
        return self.other_failures + self.limit_failures

    @property
    def ok(self):
        return not self.failures


def check_grid(t0, t1, dt=GRID_STEP_S, interval_times=(), per_interval=POINTS_PER_INTERVAL):
    """The times a plan is checked at over [t0, t1): every ``dt`` seconds, and inside every
    mesh interval of ``interval_times`` (its end points) ``per_interval`` equispaced points
    and its last instant (just before its end, where an LGR control is extrapolated from its
    last node): a regular grid alone can step over the overshoot of a short interval."""
    end = t1 - 1e-6 * max(dt, t1 - t0)
    if not t1 > t0:
        return np.array([t0])
    t = [np.arange(t0, t1, dt), [end]]
    b = np.asarray(interval_times, float)
    b = np.unique(np.concatenate([[t0], b[(b > t0) & (b < t1)], [t1]])) if b.size else np.zeros(0)
    for a, c in zip(b[:-1], b[1:]):
        t.append(a + (c - a) * np.linspace(0.0, 1.0, per_interval + 1)[:-1])
        t.append([c - 1e-6 * (c - a)])
    t = np.unique(np.concatenate(t))
    return t[(t >= t0) & (t <= end)]


def fly_check(
    plan,
    scenario,
    t0,
    t1,
    threats=(),
    dt=GRID_STEP_S,
    envelope_tol=ENVELOPE_TOL,
    integrate=True,
    position_tol_m=POSITION_TOL_M,
    interval_times=(),
    ends=None,
):
    """`FlyReport` of ``plan`` over [t0, t1) for the formation of ``scenario`` (see module doc).

    ``ends``: ``{vehicle: time}`` after which that vehicle's bounds and envelope are not
    checked (a member that has reached its withdrawal point waits for the others on a
    held course that is no part of its plan); zones and separation are checked to t1.

    ``threats``: objects with ``position_km`` (x, y) and ``zone_radius_km``
    (the known threats; default the scenario's own).  ``integrate``: also fly
    the controls through the specified dynamics (a plan's own segments only:
    a spliced plan jumps where its owner changes). ``interval_times``: the
    plan's mesh interval end points, checked densely too (`check_grid`).
    """
    # [t0, t1): the plan owns its window up to, not including, t1 (the next segment flies t1)
    t = check_grid(t0, t1, dt, interval_times)
    vals = plan(t)
    rep = FlyReport(t0, t1, dt)
    lim = bounds(scenario)
    a = scenario.airframe
    wind, wind_rate = scenario.wind.velocity_m_s, scenario.wind.acceleration_m_s2
    sites = list(threats) or [
        _Site(th.position_km, scenario.threat_types[th.type].zone_radius_km) for th in scenario.threats
    ]
    tol = {s: STATE_BOUND_FRACTION * (hi - lo) for s, (lo, hi) in lim.items() if s in STATES}
    tol["z"] = ALTITUDE_TOL_KM
    names = scenario.vehicle_names
    for v in names:
        s = {k: vals[f"{v}.{k}"] * si_scale(k) for k in STATES}
        u = {c: vals[f"{v}.{c}"] * si_scale(c) for c in CONTROLS}
        own = t <= (ends or {}).get(v, math.inf)  # the vehicle's own plan (see ``ends``)
        for k in STATES + CONTROLS:
            lo, hi = lim[k]
            x = vals[f"{v}.{k}"]
            _worse(rep, k, np.where(own, np.maximum(lo - x, x - hi), -np.inf), t, v)
        for term, (value, lo, hi) in specified.envelope(s, u, a, wind, wind_rate).items():
            over = np.zeros_like(t)
            if lo is not None:
                over = np.maximum(over, lo - value)
            if hi is not None:
                over = np.maximum(over, value - hi)
            if term == "load_factor":  # in g: as a fraction of the limit, like the other terms
                over = over / max(abs(a.load_factor_max), abs(a.load_factor_min))
            _worse(rep, term, np.where(own, over, -np.inf), t, v)
        for site in sites:
            d = np.sqrt(
                (s["x"] / 1e3 - site.position_km[0]) ** 2
                + (s["y"] / 1e3 - site.position_km[1]) ** 2
                + (s["z"] / 1e3) ** 2
            )
            rep.min_zone_clearance_km = min(rep.min_zone_clearance_km, float((d - site.zone_radius_km).min()))
    for i, v in enumerate(names):
        for w in names[i + 1 :]:
            d = np.sqrt(sum((vals[f"{v}.{k}"] - vals[f"{w}.{k}"]) ** 2 for k in "xyz"))
            rep.min_separation_km = min(rep.min_separation_km, float(d.min()))
    if integrate and t1 > t0:
        rep.position_departure_m = _departure_m(plan, scenario, names, t, vals)
        for v, dev in rep.position_departure_m.items():
            if dev > position_tol_m:
                rep.other_failures.append(
                    "flown with its controls, %s departs from the plan by %.1f m > %g m" % (v, dev, position_tol_m)
                )
    for name in sorted(rep.excess):
        limit = tol.get(name, 1e-9) if name in STATES + CONTROLS else envelope_tol
        if rep.excess[name] > limit:
            when, who = rep.where[name]
            rep.limit_failures.append(
                "%s exceeded by %.3g at t = %.2f s (%s; tolerance %g)" % (name, rep.excess[name], when, who, limit)
            )
    if rep.min_zone_clearance_km <= 0.0:
        rep.other_failures.append("inside a threat zone by %.3f km" % -rep.min_zone_clearance_km)
    if rep.min_separation_km < scenario.formation.safe_distance_km:
        rep.other_failures.append(
            "separation %.3f km < R_safe %g km" % (rep.min_separation_km, scenario.formation.safe_distance_km)
        )
    return rep


def _departure_m(plan, scenario, names, t, vals):
    """{vehicle: max distance [m]} between ``plan``'s positions and its controls flown through
    `specified.rates`, from the plan's state every ``RESTART_S`` seconds (the point-mass dynamics
    amplify any error open loop; an autopilot tracks the plan, so the local departure is what a
    plan must keep small, as `recheck` measures it per mesh interval)."""
    a = scenario.airframe
    wind, wind_rate = scenario.wind.velocity_m_s, scenario.wind.acceleration_m_s2
    n = len(STATES)
    # the controls sampled once every CONTROL_SAMPLE_S and interpolated linearly (at 10 ms the
    # departure of a window read 15 m where exact evaluation gives 1.3 m, at 1 ms 1.5 m; calling
    # the plan at every step instead costs 10x the flight)
    tc = np.append(np.arange(t[0], t[-1], CONTROL_SAMPLE_S), t[-1])
    uc = plan(tc)
    table = np.array([uc[f"{v}.{c}"] * si_scale(c) for v in names for c in CONTROLS])

    nv, nc = len(names), len(CONTROLS)

    def rhs(tq, y):  # every member at once (specified.rates takes arrays)
        j = min(max(int(np.searchsorted(tc, tq)) - 1, 0), tc.size - 2)
        w = (tq - tc[j]) / (tc[j + 1] - tc[j])
        u = ((1.0 - w) * table[:, j] + w * table[:, j + 1]).reshape(nv, nc)
        r, _ = specified.rates(dict(zip(STATES, y.reshape(nv, n).T)), dict(zip(CONTROLS, u.T)), a, wind, wind_rate)
        return np.array([r[k] for k in STATES]).T.ravel()

    out = {v: 0.0 for v in names}
    starts = np.arange(t[0], t[-1], RESTART_S)
    for a_, b_ in zip(starts, np.append(starts[1:], t[-1])):
        k = np.flatnonzero((t >= a_) & (t <= b_))
        if k.size < 2:
            continue
        y0 = [vals[f"{v}.{s}"][k[0]] * si_scale(s) for v in names for s in STATES]
        sol = solve_ivp(rhs, (t[k[0]], t[k[-1]]), y0, method="RK45", rtol=1e-6, atol=1e-6, t_eval=t[k])
        for i, v in enumerate(names):
            if not sol.success:
                out[v] = math.inf
                continue
            planned = np.array([vals[f"{v}.{s}"][k] * 1e3 for s in "xyz"])
            out[v] = max(out[v], float(np.max(np.linalg.norm(sol.y[i * n : i * n + 3] - planned, axis=0))))
    return out


@dataclass(frozen=True)
class _Site:
    position_km: tuple
    zone_radius_km: float


def _worse(rep, name, over, t, vehicle):
    j = int(np.argmax(over))
    value = max(float(over[j]), 0.0)
    if value > rep.excess.get(name, -1.0):
        rep.excess[name] = value
        rep.where[name] = (float(t[j]), vehicle)
