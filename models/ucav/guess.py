"""Initial guess: straight lines in plan view, flown at cruise speed.

Each member flies straight from its start to its withdrawal point; an attacker
flies via a release point chosen on the launch basket around its target
(outside every zone, target inside the launch cone).  Event times follow
from the path lengths at ``mission.cruise_speed_guess_m_s``.  By default
(``mission.guess_over_zones``) the altitude profile is lifted over every
threat hemisphere the line crosses; otherwise the lines avoid nothing.
Along the paths alpha is the 1-g trim value and delta the trim throttle;
speed, gamma and psi relax from their initial values with a 10 s / 5 s time
constant.  Values are written by looping over the points of every
(discretised) phase set, and the d/dtau variables get the right-hand sides,
so only the collocation defects and the path constraints start violated.
"""

import math
from dataclasses import dataclass

import numpy as np
import pyomo.environ as pyo

from . import aero, atmosphere, propulsion
from .model import initial_state
from .variables import STATES, si_scale

SPEED_RELAX_S = 10.0
ANGLE_RELAX_S = 5.0
DENSE_STEP_S = 0.5  # time step of the guessed paths
ZONE_CLEARANCE_KM = 0.2  # extra height over a hemisphere (beyond its margin) when lifting a path
SMOOTHING_WINDOW_S = 5.0  # half-width of the moving average of the lifted altitude


@dataclass
class GuessPath:
    """One vehicle's guessed path on a dense time grid."""

    t: np.ndarray  # [s]
    pos: np.ndarray  # (n x 3) [km]
    vel: np.ndarray  # (n x 3) [km/s]
    psi: np.ndarray  # unwrapped heading of the path, continuous from the initial heading [rad]
    fuel: np.ndarray  # fuel burnt up to t [kg]


@dataclass
class GuessPlan:
    """The straight-line guess: phase layout [s] and one `GuessPath` per vehicle."""

    phase_start: list
    phase_duration: list
    paths: dict


def release_point_guess(scenario, vehicle_spec):
    """A point of the launch basket of ``vehicle_spec``'s target (km), reached by a straight line.

    Searches rings of horizontal range around the target for the point that
    is outside every threat zone, sees the target inside the launch cone from
    the straight approach, and minimises start -> point -> withdrawal length.
    """
    s, v = scenario, vehicle_spec
    p_t = np.array(s.target(v.target).position_km, float)
    p0 = np.array([v.start.x_km, v.start.y_km, v.start.z_km])
    p1 = np.array([v.withdrawal.x_km, v.withdrawal.y_km, v.withdrawal.z_km])
    r_lo, r_hi = s.weapon.range_km
    cos_cone = math.cos(math.radians(0.8 * s.weapon.cone_deg))
    margin = s.threat_model.zone_margin_km + 0.2
    zones = [(np.array([*t.position_km, 0.0]), s.threat_types[t.type].zone_radius_km + margin) for t in s.threats]
    best, best_cost = None, math.inf
    for d_h in np.linspace(r_lo + 0.3 * (r_hi - r_lo), r_hi - 0.1 * (r_hi - r_lo), 6):
        z = float(np.clip(0.3 * d_h, s.airframe.safe_altitude_km + 0.2, s.airframe.altitude_max_km))
        if not r_lo <= math.hypot(d_h, z) <= r_hi:
            continue
        for theta in np.radians(np.arange(0.0, 360.0, 5.0)):
            c = p_t + np.array([d_h * math.cos(theta), d_h * math.sin(theta), 0.0])
            c[2] = z
            if any(np.linalg.norm(c - ctr) < r for ctr, r in zones):
                continue
            approach, look = c - p0, p_t - c
            cone_ok = approach @ look >= cos_cone * np.linalg.norm(approach) * np.linalg.norm(look)
            cost = np.linalg.norm(approach) + np.linalg.norm(p1 - c) + (0.0 if cone_ok else 1e3)
            if cost < best_cost:
                best, best_cost = c, cost
    if best is None:  # no basket point outside the zones: aim short of the target
        best = p_t + (p0 - p_t) / np.linalg.norm(p0 - p_t) * 0.5 * (r_lo + r_hi)
        best[2] = 0.3 * 0.5 * (r_lo + r_hi)
    return best


def straight_line_plan(scenario, clear_zones=None):
    """Phase layout and dense paths of the guess (see module doc).

    ``clear_zones`` (default ``mission.guess_over_zones``) lifts the straight
    lines over every hemisphere they cross, smoothed over ~10 s, the way the
    paper's formation "uses the height advantage"; False = avoid nothing.
    """
    s = scenario
    clear_zones = s.mission.guess_over_zones if clear_zones is None else clear_zones
    v_c = s.mission.cruise_speed_guess_m_s / 1e3
    t0 = s.mission.start_time_s
    gap = max(s.mission.min_event_gap_s, 1.0)
    events = s.release_events()
    attack = {e.vehicle: k for k, e in enumerate(events)}
    corners = {}
    for v in s.vehicles:
        pts = [np.array([v.start.x_km, v.start.y_km, v.start.z_km])]
        if v.target:
            pts.append(release_point_guess(s, v))
        pts.append(np.array([v.withdrawal.x_km, v.withdrawal.y_km, v.withdrawal.z_km]))
        corners[v.name] = pts
    # release times at cruise speed, forced into the a-priori order and the window
    t_events = []
    for e in events:
        p = corners[e.vehicle]
        t_e = float(np.clip(t0 + np.linalg.norm(p[1] - p[0]) / v_c, *s.mission.release_window_s))
        t_events.append(max(t_e, t_events[-1] + gap) if t_events else t_e)
    # final time: every member reaches its withdrawal point at cruise speed
    t_f = max([s.mission.final_time_guess_s] + [t + gap for t in t_events[-1:]])
    for v in s.vehicles:
        p = corners[v.name]
        t_last = t_events[attack[v.name]] if v.name in attack else t0
        t_f = max(t_f, t_last + np.linalg.norm(p[-1] - p[-2]) / v_c)
    t_f = float(np.clip(t_f, *s.mission.final_time_s))
    t = np.linspace(t0, t_f, int(np.ceil((t_f - t0) / DENSE_STEP_S)) + 1)
    paths = {}
    for v in s.vehicles:
        times = [t0] + ([t_events[attack[v.name]]] if v.name in attack else []) + [t_f]
        pos = np.column_stack([np.interp(t, times, [c[k] for c in corners[v.name]]) for k in range(3)])
        if clear_zones:
            pos[:, 2] = _over_zones(s, t, pos)
        vel = np.gradient(pos, t, axis=0)
        psi = np.unwrap(np.arctan2(vel[:, 1], vel[:, 0]))
        psi += _unwrap_near(psi[0], math.radians(v.start.psi_deg)) - psi[0]
        paths[v.name] = GuessPath(t, pos, vel, psi, _fuel_burnt(s, t, pos, vel, v.start.m_kg / 1e3))
    bounds = [t0] + t_events + [t_f]
    return GuessPlan(bounds[:-1], list(np.diff(bounds)), paths)


def _over_zones(scenario, t, pos):
    """Altitude of the path lifted over every hemisphere it crosses, smoothed (km)."""
    s = scenario
    z = pos[:, 2].copy()
    for th in s.threats:
        r = s.threat_types[th.type].zone_radius_km + s.threat_model.zone_margin_km + ZONE_CLEARANCE_KM
        r_h2 = (pos[:, 0] - th.position_km[0]) ** 2 + (pos[:, 1] - th.position_km[1]) ** 2
        z = np.maximum(z, np.sqrt(np.clip(r**2 - r_h2, 0.0, None)))
    width = max(int(round(SMOOTHING_WINDOW_S / max(t[1] - t[0], 1e-9))), 1)
    padded = np.pad(z, width, mode="edge")
    smooth = np.convolve(padded, np.ones(2 * width + 1) / (2 * width + 1), mode="same")[width:-width]
    z = np.maximum(smooth, z)  # never back into a zone
    z[0], z[-1] = pos[0, 2], pos[-1, 2]  # boundary conditions
    return np.clip(z, s.airframe.safe_altitude_km, s.airframe.altitude_max_km)


def _unwrap_near(angle, reference):
    """The representative of ``angle`` (mod 2 pi) closest to ``reference``."""
    return reference + (angle - reference + math.pi) % (2.0 * math.pi) - math.pi


def _fuel_burnt(scenario, t, pos, vel, m0):
    """Fuel burnt [kg] along a guessed path at trim thrust (eq 2: m_dot = -c T); m0 in t."""
    speed = np.clip(
        np.linalg.norm(vel, axis=1), scenario.airframe.speed_min_m_s / 1e3, scenario.airframe.speed_max_m_s / 1e3
    )
    gamma = np.arctan2(vel[:, 2], np.hypot(vel[:, 0], vel[:, 1]))
    thrust = np.array(
        [_trim(scenario, {"z": p[2], "v": v, "m": m0, "gamma": g})[2] for p, v, g in zip(pos, speed, gamma)]
    )
    c = scenario.airframe.fuel_coeff_kg_per_n_s
    return np.concatenate([[0.0], np.cumsum(0.5 * c * (thrust[1:] + thrust[:-1]) * np.diff(t))])


def guess_state(scenario, vehicle_spec, path, t, released):
    """State dict (model units) of the guess of one vehicle at time t [s].

    ``path`` is the vehicle's `GuessPath`; ``released`` says
    whether its weapon is gone.  Speed, gamma and psi relax from their initial
    values; alpha and delta are the 1-g trim values.
    """
    x0 = initial_state(vehicle_spec)
    tt, a = path.t, scenario.airframe
    p = [float(np.interp(t, tt, path.pos[:, k])) for k in range(3)]
    vx, vy, vz = (float(np.interp(t, tt, path.vel[:, k])) for k in range(3))
    v_path = float(np.clip(math.sqrt(vx**2 + vy**2 + vz**2), a.speed_min_m_s / 1e3, a.speed_max_m_s / 1e3))
    gamma_path = math.atan2(vz, math.hypot(vx, vy))
    dt = t - scenario.mission.start_time_s
    relax_v, relax_a = math.exp(-dt / SPEED_RELAX_S), math.exp(-dt / ANGLE_RELAX_S)
    lost = float(np.interp(t, tt, path.fuel)) + (scenario.weapon.mass_kg if released else 0.0)
    state = {
        "x": p[0],
        "y": p[1],
        "z": p[2],
        "v": v_path + (x0["v"] - v_path) * relax_v,
        "gamma": gamma_path + (x0["gamma"] - gamma_path) * relax_a,
        "psi": float(np.interp(t, tt, path.psi)) + (x0["psi"] - path.psi[0]) * relax_a,
        "m": x0["m"] - lost / 1e3,
        "beta": 0.0,
        "mu": 0.0,
    }
    state["alpha"], state["delta"], _ = _trim(scenario, state)
    return state


def _trim(scenario, state):
    """1-g trim angle of attack, throttle and thrust [N] at a guessed state (eqs 3-5)."""
    h, v, m_kg = 1e3 * state["z"], 1e3 * state["v"], 1e3 * state["m"]
    mach = float(atmosphere.mach(v, h))
    qs = float(atmosphere.dynamic_pressure(v, h)) * scenario.airframe.wing_area_m2
    g = scenario.vehicle_params().g
    alpha = m_kg * g * math.cos(state["gamma"]) / (qs * float(aero.lift_slope(mach)))
    alpha = float(np.clip(alpha, math.radians(scenario.airframe.alpha_min_deg), math.radians(12.0)))
    drag = qs * float(aero.drag_coefficient(alpha, mach))
    t_max = float(propulsion.max_thrust(mach, h, scenario.airframe.thrust_scale))
    delta = float(np.clip((drag + m_kg * g * math.sin(state["gamma"])) / t_max, 0.05, 1.0))
    return alpha, delta, delta * t_max


def initialize(model, scenario=None, clear_zones=None):
    """Write the straight-line guess into a discretised model (fixed variables are kept)."""
    scenario = scenario or model.ucav.scenario
    plan = straight_line_plan(scenario, clear_zones)
    data = model.ucav
    for p in model.P:
        b = model.phase[p]
        b.T.set_value(plan.phase_duration[p - 1])
        for v in scenario.vehicles:
            released = any(data.releasing_vehicle(q) == v.name for q in range(1, p))
            for tau in b.t:
                t = plan.phase_start[p - 1] + plan.phase_duration[p - 1] * tau
                st = guess_state(scenario, v, plan.paths[v.name], t, released)
                for name in STATES:
                    var = getattr(b, name)[v.name, tau]
                    if not var.fixed:
                        var.set_value(_clip(st[name], var))
                b.delta[v.name, tau].set_value(st["delta"])
                for name in ("alpha_dot", "beta_dot", "mu_dot"):
                    getattr(b, name)[v.name, tau].set_value(0.0)
    if data.escort is not None:  # sequential planning: node times inside the tracks' window
        t0 = scenario.mission.start_time_s
        total = sum(pyo.value(model.phase[p].T) for p in model.P)
        scale = min(1.0, 0.98 * (data.escort.window_s[1] - t0) / total)
        start = t0
        for p in model.P:
            b = model.phase[p]
            b.T.set_value(_clip(scale * pyo.value(b.T), b.T))
            for tau in b.t:
                if not b.escort_time[tau].fixed:
                    b.escort_time[tau].set_value(_clip(start + pyo.value(b.T) * tau, b.escort_time[tau]))
            start += pyo.value(b.T)
    for e in model.E_TIMED:  # phase_start[e] is the time of release e
        err = plan.phase_start[e] - data.events[e - 1].commanded_time_s
        model.s_plus[e].set_value(max(err, 0.0))
        model.s_minus[e].set_value(max(-err, 0.0))
    set_derivatives_from_rates(model)
    return model


def _clip(value, var):
    lo, hi = var.lb, var.ub
    if lo is not None:
        value = max(value, lo)
    if hi is not None:
        value = min(value, hi)
    return value


def set_derivatives_from_rates(model):
    """Set every d<state>/dtau variable to T * f(state, control), so the ODE rows hold."""
    for p in model.P:
        b = model.phase[p]
        for s in model.STATE:
            d = getattr(b, "d" + s)
            for i in model.V:
                for t in b.t:
                    d[i, t].set_value(pyo.value(b.T * b.rate[s, i, t]) / si_scale(s))
