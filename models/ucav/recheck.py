"""Independent re-check of a solved formation trajectory.

Shares no transcription and no physics with the NLP: it only reads the node
values of the solution (`solution.extract`), interpolates the controls with the
polynomials through the collocated points of every mesh interval (the
representation of paper eq 27; PCHIP is available too) and flies them as an
actuator would, saturated at their bounds (Table 2); it re-integrates eqs (1)-(2)
**as the reference note specifies them** (`specified`, its own implementation of
eqs 1-6, sharing no function with the model) with `scipy.integrate.solve_ivp`
(DOP853, rtol 1e-9) from the solved state at the start of every mesh interval
(and, for the open-loop drift, of every phase), and on a fine time grid of the
re-integrated trajectory recomputes:

* the state deviation from the solution (at the solution's points);
* the clearance to every threat hemisphere and every pairwise separation;
* every bound (Table 2) and eq (6) limit (`specified.envelope`);
* the overshoot of the control interpolants beyond their bounds (what saturation cut);
* boundary conditions (Table 3), the weapon release (range, cone, mass drop);
* the objective integrals (eqs 8, 11) by fine quadrature;
* eq (7): integrated next to eqs (1)-(2) for each follower, compared with the
  leader's position rotated into the follower's wind frame;
* the size of every term the model adds beyond the specification
  (`specified.model_additions`) along the plan (those terms are the model's, so
  they are sized with its own `aero` and `dynamics` functions; nothing integrated
  or checked above uses them).

`recheck(solution, scenario)` returns a `RecheckReport`; ``report.worst()``
summarises it and ``report.violations(tol)`` lists what exceeds a tolerance.
"""

import bisect
import math
from dataclasses import dataclass, field

import numpy as np
from scipy.integrate import solve_ivp, trapezoid
from scipy.interpolate import PchipInterpolator

from . import aero, dynamics, formation, specified, threats, weapon
from . import objective as obj_terms
from .mathops import NUMPY
from .model import initial_state
from .variables import CONTROLS, STATES, bounds, si_scale

FINE_POINTS_PER_PHASE = 400
RTOL, ATOL = 1e-9, 1e-9
POSITION_TOL_M = 25.0  # a quarter of the model's 100 m zone margin (parameters.ZONE_MARGIN_M)
NODE_TOL = 1e-5  # above IPOPT's tol = 1e-6 on O(1)-scaled constraints
CONTROL_OVERSHOOT_TOL = 0.05  # of a control's range: more than this cut by saturation is reported
STATE_BOUND_FRACTION = 0.01  # between nodes, a state may pass a bound by 1 % of its range ...
ALTITUDE_TOL_KM = 0.02  # ... except altitude: 20 m below H_safe = 200 m leaves >= 180 m to the ground


@dataclass
class RecheckReport:
    """Worst violations found by `recheck` (distances in km unless the name says m).

    state_error: state -> max |re-integrated - solved| at the solution's points, model
        units (km, km/s, rad, t); the re-integration restarts at every mesh interval
    position_error_m: the same for the 3-D position [m] (local, per interval)
    drift_m: open-loop position drift [m] when integrating whole phases (information:
        the point-mass dynamics amplify any error, so this grows with the phase length)
    zone_clearance_km: (vehicle, threat) -> min over time of distance - R_zone (< 0: inside)
    separation_km: (a, b) -> min distance between members
    bound_violation: name -> max amount beyond a bound on the fine grid (between nodes;
        model units, eq 6 terms scaled as in the model)
    bound_violation_nodes: the same at the solution's own points (controls where collocated)
    boundary: start / withdrawal errors of the solution
    releases: per release: range_km, cone_margin_km, mass_drop_kg, time_s
    objective: model vs re-computed terms [s]
    relative_motion_error_m: eq (7) integrated vs rotated position difference
    failures: re-integrations that did not reach their interval end
    state_tolerance: default between-node tolerance of each state bound (model units)
    control_overshoot: control -> max amount its interpolant passes a bound between nodes,
        as a fraction of the control's range (the flown control is saturated there)
    model_terms: what the model adds beyond the specification (`specified.model_additions`)
        and its size along the plan: sideslip drag as a fraction of the drag, |n_y| [g],
        the control-smoothing share of the objective
    """

    state_error: dict = field(default_factory=dict)
    position_error_m: float = 0.0
    drift_m: float = 0.0
    zone_clearance_km: dict = field(default_factory=dict)
    separation_km: dict = field(default_factory=dict)
    bound_violation: dict = field(default_factory=dict)
    bound_violation_nodes: dict = field(default_factory=dict)
    boundary: dict = field(default_factory=dict)
    releases: list = field(default_factory=list)
    objective: dict = field(default_factory=dict)
    relative_motion_error_m: float = 0.0
    safe_distance_km: float = 0.0
    failures: list = field(default_factory=list)
    state_tolerance: dict = field(default_factory=dict)
    control_overshoot: dict = field(default_factory=dict)
    model_terms: dict = field(default_factory=dict)

    def as_dict(self):
        """The report as result-file data: worst values, violations and the detail tables."""
        from pyomo_ucav.io import measured

        worst = {k: measured(v) if isinstance(v, float) else v for k, v in self.worst().items()}
        return {
            "worst": worst,  # None: nothing to measure (no threat zone, no pair of members)
            "violations": self.violations(),
            "state_error": self.state_error,
            "releases": self.releases,
            "objective": self.objective,
            "control_overshoot": self.control_overshoot,
            "model_terms": self.model_terms,
        }

    def worst(self):
        """Flat summary of the worst numbers."""

        def top(d):
            return (max(d.values(), default=0.0), max(d, key=d.get, default=None))

        fine, fine_name = top(self.bound_violation)
        nodes, nodes_name = top(self.bound_violation_nodes)
        return {
            "position_error_m": self.position_error_m,
            "drift_m": self.drift_m,
            "min_zone_clearance_km": min(self.zone_clearance_km.values(), default=math.inf),
            "min_separation_km": min(self.separation_km.values(), default=math.inf),
            "max_bound_violation_nodes": nodes,
            "worst_bound_nodes": nodes_name,
            "max_bound_violation_between_nodes": fine,
            "worst_bound_between_nodes": fine_name,
            "start_error": self.boundary.get("start_error", 0.0),
            "withdrawal_error_m": self.boundary.get("withdrawal_error_m", 0.0),
            "relative_motion_error_m": self.relative_motion_error_m,
            "max_control_overshoot": max(self.control_overshoot.values(), default=0.0),
        }

    def violations(
        self,
        position_m=POSITION_TOL_M,
        node_tol=NODE_TOL,
        state_tol=None,
        path_tol=None,
        control_tol=CONTROL_OVERSHOOT_TOL,
    ):
        """Human-readable list of the checks that fail the tolerances (empty: passed).

        position_m: local re-integration error; default a quarter of the 100 m zone
            margin, so the flown path keeps >= 75 m of it.
        node_tol: bounds and eq (6) at the solution's points (the NLP's own tolerance).
        state_tol: state bounds between nodes, {state: model units}; default
            ``state_tolerance`` (STATE_BOUND_FRACTION of each range, ALTITUDE_TOL_KM for z).
        path_tol: control bounds and eq (6) terms between nodes (scaled); None = not
            checked (they are the discretisation error the hp refinement reduces).
        control_tol: how far a control polynomial may pass its bound between nodes, as a
            fraction of the control's range (the flown control is saturated there).
        """
        w, out = self.worst(), [f"re-integration failed: {f}" for f in self.failures]
        if w["position_error_m"] > position_m:
            out.append(f"re-integrated position deviates {w['position_error_m']:.1f} m > {position_m} m")
        if w["min_zone_clearance_km"] < 0.0:
            out.append(f"inside a threat zone by {-w['min_zone_clearance_km']:.3f} km")
        if w["min_separation_km"] < self.safe_distance_km:
            out.append(f"separation {w['min_separation_km']:.3f} km < R_safe {self.safe_distance_km} km")
        if w["max_bound_violation_nodes"] > node_tol:
            out.append(f"at the nodes, {w['worst_bound_nodes']} exceeded by {w['max_bound_violation_nodes']:.2e}")
        state_tol = self.state_tolerance if state_tol is None else state_tol
        for name, value in self.bound_violation.items():
            tol = state_tol.get(name) if name in STATES else path_tol
            if tol is not None and value > tol:
                out.append(f"between nodes, {name} exceeded by {value:.2e} > {tol}")
        for r in self.releases:
            if r["range_violation_km"] > 1e-3 or r["cone_margin_km"] < -1e-3 or r["mass_drop_error_kg"] > 1e-3:
                out.append(f"release of {r['vehicle']} violates its condition: {r}")
        if w["start_error"] > node_tol or w["withdrawal_error_m"] > 1e3 * node_tol:
            out.append(f"boundary conditions off: {self.boundary}")
        for name, value in self.control_overshoot.items():
            if value > control_tol:
                out.append(
                    f"between nodes, the {name} interpolant passes its bound by {value:.1%} of its "
                    f"range > {control_tol:.1%} (saturated in flight)"
                )
        if w["relative_motion_error_m"] > 1e-2:
            out.append(f"eq (7) disagrees with the rotated position by {w['relative_motion_error_m']:.2e} m")
        return out


# ----------------------------------------------------------------------------- helpers
class PiecewisePolynomial:
    """Per mesh interval, the polynomial through the control values at its collocated points.

    This is how a collocation method represents a control (paper eq 27); it
    makes alpha, beta, mu (integrals of their rate controls) exact at the nodes.
    ``values`` is (points x controls); evaluation returns one value per control
    (barycentric formula, second form).
    """

    def __init__(self, breaks, t, values, left_collocated=True):
        self.breaks = np.asarray(breaks)
        self._breaks = [float(b) for b in self.breaks]
        self.pieces = []
        eps = 1e-9 * max(abs(self.breaks[-1]), 1.0)
        for a, b in zip(self.breaks[:-1], self.breaks[1:]):
            # LGR owns [a, b) (paper), flipped Radau owns (a, b] (pyomo.dae)
            inside = ((t >= a - eps) & (t < b - eps)) if left_collocated else ((t > a + eps) & (t <= b + eps))
            nodes = t[inside]
            diff = nodes[:, None] - nodes[None, :]
            np.fill_diagonal(diff, 1.0)
            self.pieces.append((nodes, 1.0 / diff.prod(axis=1), values[inside]))

    def __call__(self, t):
        # bisect on a list: np.searchsorted + np.clip cost more than the formula (solve_ivp
        # calls this for every vehicle at every stage of every step)
        k = min(max(bisect.bisect_right(self._breaks, t) - 1, 0), len(self.pieces) - 1)
        nodes, w, y = self.pieces[k]
        d = t - nodes
        hit = d == 0.0
        if hit.any():
            return y[hit.argmax()]
        q = w / d
        return q @ y / q.sum()

    def on_pieces(self, t):
        """Piece k's polynomial at ``t[k]``, for every piece at once ((pieces x controls)).

        Each piece is evaluated on its own closed interval (at its right end too, where
        ``__call__`` gives the next piece), as the batched re-integration needs."""
        if not hasattr(self, "_padded"):
            size = max(len(nodes) for nodes, _, _ in self.pieces)
            k, c = len(self.pieces), self.pieces[0][2].shape[1]
            nodes, w, y = np.full((k, size), np.inf), np.zeros((k, size)), np.zeros((k, size, c))
            for j, (nj, wj, yj) in enumerate(self.pieces):  # padding: weight 0 at infinity
                nodes[j, : nj.size], w[j, : nj.size], y[j, : nj.size] = nj, wj, yj
            self._padded = nodes, w, y
        nodes, w, y = self._padded
        d = np.asarray(t, float)[:, None] - nodes
        hit = d == 0.0
        d[hit] = 1.0
        q = w / d
        out = np.einsum("kp,kpc->kc", q, y) / q.sum(axis=1)[:, None]
        rows, cols = np.nonzero(hit)
        out[rows] = y[rows, cols]
        return out


class _Pchip:
    """PCHIP through all collocated points of a phase (the alternative `_control_interpolants` offers)."""

    def __init__(self, t, values):
        self.f = PchipInterpolator(t, values, axis=0, extrapolate=True)

    def __call__(self, t):
        return self.f(t)

    def on_pieces(self, t):
        return self.f(np.asarray(t, float))


class Saturated:
    """A control interpolant flown through actuators: its value clipped to the bounds (SI)."""

    def __init__(self, raw, lower, upper):
        self.raw, self.lower, self.upper = raw, np.asarray(lower, float), np.asarray(upper, float)

    def __call__(self, t):
        return np.clip(self.raw(t), self.lower, self.upper)

    def on_pieces(self, t):
        """``raw.on_pieces(t)`` clipped: piece k's flown control at ``t[k]``."""
        return np.clip(self.raw.on_pieces(t), self.lower, self.upper)


def _control_interpolants(ph, scenario, method="polynomial"):
    """One callable t -> array of the flown controls (SI, order `CONTROLS`) for one phase (real time).

    ``method``: "polynomial" (`PiecewisePolynomial`, default) or "pchip" (monotone
    piecewise cubic through all collocated points of the phase); either is
    saturated at the control bounds of Table 2 (`Saturated`).
    """
    mask = ph["collocated"]
    t = ph["t"][mask]
    values = np.column_stack([ph[c][mask] * si_scale(c) for c in CONTROLS])
    raw = (
        _Pchip(t, values)
        if method == "pchip"
        else PiecewisePolynomial(ph["breaks"], t, values, left_collocated=bool(mask[0]))
    )
    lim = bounds(scenario)
    return Saturated(raw, [lim[c][0] * si_scale(c) for c in CONTROLS], [lim[c][1] * si_scale(c) for c in CONTROLS])


class _Piecewise:
    """A re-integrated trajectory made of one dense solve_ivp solution per time slice."""

    def __init__(self, breaks, pieces):
        self.breaks, self.pieces = np.asarray(breaks), pieces

    def __call__(self, t):
        t = np.atleast_1d(t)
        k = np.clip(np.searchsorted(self.breaks, t, side="right") - 1, 0, len(self.pieces) - 1)
        out = np.empty((self.pieces[0].sol(t[:1]).shape[0], t.size))
        for j in np.unique(k):
            out[:, k == j] = self.pieces[j].sol(t[k == j])
        return out


def _node_states(phases_of, name, p, t):
    """Solved states (SI) of ``name`` at the node of phase p closest to time t."""
    ph = phases_of[name][p]
    j = int(np.argmin(np.abs(ph["t"] - t)))
    return [ph[s][j] * si_scale(s) for s in STATES]


class _Batched:
    """The re-integrated trajectory of `_simulate_phase`: interval k's states at time t are
    the batched solution's block k at sigma = (t - a_k) / h_k; a break belongs to the interval
    it starts (where the states restart from the solution)."""

    def __init__(self, breaks, sol, width):
        self.breaks, self.sol, self.width = np.asarray(breaks, float), sol, width

    def __call__(self, t):
        t = np.atleast_1d(np.asarray(t, float))
        a, h = self.breaks[:-1], np.diff(self.breaks)
        k = np.clip(np.searchsorted(self.breaks, t, side="right") - 1, 0, a.size - 1)
        y = self.sol.sol((t - a[k]) / h[k]).reshape(a.size, self.width, t.size)
        return y[k, :, np.arange(t.size)].T


def _simulate_phase(scenario, phases_of, p, names, ctrl, failures):
    """Re-integrate all ``names`` over phase p with their flown controls ``ctrl``, starting
    again from the solved state at every mesh interval (the local error a collocation method
    controls; `open_loop_phase` gives the open-loop drift).  Returns the trajectory (`_Batched`).

    The K intervals are integrated together, as one system in normalised time: interval k's
    states ``y_k`` obey dy_k/dsigma = h_k f(a_k + sigma h_k, y_k) on sigma in [0, 1], each with
    its own interval's control polynomials (`PiecewisePolynomial.on_pieces`), so one
    vectorised right-hand side serves every interval and vehicle.  solve_ivp's error norm is
    the RMS over all components; with rtol and atol divided by sqrt(K), every interval's own
    RMS norm stays within RTOL and ATOL, as if it were integrated alone.
    """
    a_f, wind, wind_rate = scenario.airframe, scenario.wind.velocity_m_s, scenario.wind.acceleration_m_s2
    breaks = np.asarray(phases_of[names[0]][p]["breaks"], float)
    a, h = breaks[:-1], np.diff(breaks)
    n, nv, k = len(STATES), len(names), a.size

    def rhs(sigma, y):
        t = a + sigma * h
        u = np.stack([ctrl[name].on_pieces(t) for name in names], axis=1)  # (K, vehicles, controls)
        s = y.reshape(k, nv, n)
        r, _ = specified.rates(
            {x: s[:, :, i] for i, x in enumerate(STATES)},
            {c: u[:, :, j] for j, c in enumerate(CONTROLS)},
            a_f,
            wind,
            wind_rate,
        )
        return (np.stack([r[x] for x in STATES], axis=2) * h[:, None, None]).ravel()

    y0 = np.concatenate([_node_states(phases_of, name, p, t) for t in a for name in names])
    scale = 1.0 / math.sqrt(k)
    sol = solve_ivp(rhs, (0.0, 1.0), y0, method="DOP853", rtol=RTOL * scale, atol=ATOL * scale, dense_output=True)
    if not sol.success:  # kept (extrapolated past the failure) and reported
        failures.append(f"phase {p + 1}, its {k} intervals from {a[0]:.2f} s: {sol.message}")
    return _Batched(breaks, sol, nv * n)


def _states_on(traj, t, k):
    """State dict (SI arrays) of vehicle number k of a re-integrated trajectory at times t."""
    n = len(STATES)
    return dict(zip(STATES, traj(t)[k * n : (k + 1) * n]))


# ----------------------------------------------------------------------------- the check
def recheck(solution, scenario):
    """Re-integrate and re-check a solution from `solution.extract` (see module doc)."""
    lim = bounds(scenario)
    tol = {
        s: STATE_BOUND_FRACTION * (hi - lo)
        for s, (lo, hi) in lim.items()
        if s in STATES and lo is not None and hi is not None
    }
    rep = RecheckReport(
        safe_distance_km=scenario.formation.safe_distance_km, state_tolerance={**tol, "z": ALTITUDE_TOL_KM}
    )
    names = scenario.vehicle_names
    phases_of = solution["vehicles"]
    sites = scenario.threat_sites()
    r_safe, width = 1e3 * scenario.formation.safe_distance_km, 1e3 * scenario.formation.collision_width_km
    # eq (7) is checked relative to the leader; a follower planned on its own (sequential
    # planning, `Scenario.for_members`) has none, and its first member stands in
    leader = next((v.name for v in scenario.vehicles if v.role == "leader"), names[0])
    rep.state_error = {s: 0.0 for s in STATES}
    thr_int = col_int = 0.0
    for p in range(len(solution["phases"])):
        ctrl = {name: _control_interpolants(phases_of[name][p], scenario) for name in names}
        traj = _simulate_phase(scenario, phases_of, p, names, ctrl, rep.failures)
        drift, rel_errors = open_loop_phase(scenario, phases_of, p, names, leader, ctrl)
        ph0 = phases_of[names[0]][p]
        t_fine = np.linspace(ph0["t"][0], ph0["t"][-1], FINE_POINTS_PER_PHASE)
        fine = {}
        for k, name in enumerate(names):
            ph = phases_of[name][p]
            _node_checks(rep, ph, scenario)
            at_nodes = _states_on(traj, ph["t"], k)
            for s in STATES:
                rep.state_error[s] = max(rep.state_error[s], float(np.max(np.abs(at_nodes[s] / si_scale(s) - ph[s]))))
            rep.position_error_m = max(rep.position_error_m, _position_gap(at_nodes, ph))
            rep.drift_m = max(rep.drift_m, _position_gap(_states_on(drift, ph["t"], k), ph))
            st = _states_on(traj, t_fine, k)
            fine[name] = st
            raw = np.array([ctrl[name].raw(t) for t in t_fine])
            flown = np.clip(raw, ctrl[name].lower, ctrl[name].upper)
            u = {c: flown[:, j] for j, c in enumerate(CONTROLS)}
            _check_bounds(rep.bound_violation, st, u, lim)
            _check_envelope(rep.bound_violation, st, u, scenario)
            for j, c in enumerate(CONTROLS):
                lo, hi = (b * si_scale(c) for b in lim[c])
                over = _excess(raw[:, j], lo, hi) / max(hi - lo, 1e-12) if hi > lo else 0.0
                _worse(rep.control_overshoot, c, over)
            _size_model_terms(rep.model_terms, st, u, scenario)
            for site in sites:
                d = np.sqrt(threats.distance_sq(site, st["x"], st["y"], st["z"]))
                key = (name, site.name)
                clearance = float((d - site.zone_radius).min()) / 1e3
                rep.zone_clearance_km[key] = min(rep.zone_clearance_km.get(key, math.inf), clearance)
            thr_int += trapezoid(threats.joint_probability(sites, st["x"], st["y"], st["z"], st["v"], NUMPY), t_fine)
        for a, b in formation.member_pairs(names):
            d_sq = formation.separation_sq(*((fine[n]["x"], fine[n]["y"], fine[n]["z"]) for n in (a, b)))
            rep.separation_km[(a, b)] = min(rep.separation_km.get((a, b), math.inf), float(np.sqrt(d_sq.min())) / 1e3)
            col_int += trapezoid(obj_terms.collision_indicator(d_sq, r_safe, width, NUMPY), t_fine)
        rep.relative_motion_error_m = max([rep.relative_motion_error_m, *rel_errors.values()])
    _check_boundaries(rep, solution, scenario)
    _check_releases(rep, solution, scenario)
    terms = solution["objective"]["terms"]
    obj = solution["objective"]
    if obj.get("J"):
        rep.model_terms["control_smoothing_share"] = obj["smoothing_weighted"] / obj["J"]
    rep.model_terms["added"] = specified.model_additions(scenario.airframe)
    rep.objective = {
        "threat_model": terms["threat"],
        "threat_recomputed": thr_int,
        "collision_model": terms["collision"],
        "collision_recomputed": col_int,
        "time_model": terms["time"],
        "time_recomputed": solution["phases"][-1]["tf"] - scenario.mission.start_time_s,
    }
    return rep


def _position_gap(states_si, ph):
    """Max 3-D distance [m] between re-integrated and solved positions at the solution's points."""
    return float(np.max(np.sqrt(sum((states_si[s] - ph[s] * 1e3) ** 2 for s in ("x", "y", "z")))))


def _node_checks(rep, ph, scenario):
    """Bounds and eq (6) at the solution's own points (states everywhere, controls where collocated)."""
    state = {s: ph[s] * si_scale(s) for s in STATES}
    mask = ph["collocated"]
    _check_bounds(rep.bound_violation_nodes, state, {c: ph[c] * si_scale(c) for c in CONTROLS}, bounds(scenario), mask)
    sub = {k: (v[mask] if isinstance(v, np.ndarray) and v.shape == mask.shape else v) for k, v in ph.items()}
    st = {s: sub[s] * si_scale(s) for s in STATES}
    u = {c: sub[c] * si_scale(c) for c in CONTROLS}
    _check_envelope(rep.bound_violation_nodes, st, u, scenario)


def _check_envelope(store, st, u, scenario):
    """Eq (6) coupled limits as specified (`specified.envelope`)."""
    terms = specified.envelope(st, u, scenario.airframe, scenario.wind.velocity_m_s, scenario.wind.acceleration_m_s2)
    for term, (val, lo, hi) in terms.items():
        _worse(store, term, _excess(val, lo, hi))


def _size_model_terms(store, st, u, scenario):
    """Largest size along the plan of the dynamic terms the model adds (free sideslip only)."""
    a = scenario.airframe
    if a.sideslip == "coordinated":
        _worse(store, "max_abs_beta_deg", float(np.degrees(np.max(np.abs(st["beta"])))))
        return
    # the added terms are the model's: sized with its own functions, on the specified forces
    f = specified.forces(st["z"], st["v"], st["alpha"], st["beta"], u["delta"], a)
    added = (
        f["qbar"]
        * a.wing_area_m2
        * aero.sideslip_drag_coefficient(st["beta"], a.side_force_slope_per_rad, a.sideslip_drag_factor)
    )
    _worse(store, "sideslip_drag_fraction_of_drag", float(np.max(added / (f["drag"] + added))))
    n_y = dynamics.lateral_load_factor(
        f["side"], f["thrust"], st["alpha"], st["beta"], st["m"], specified.STANDARD_GRAVITY, NUMPY
    )
    _worse(store, "lateral_load_factor_g", float(np.max(np.abs(n_y))))
    _worse(store, "max_abs_beta_deg", float(np.degrees(np.max(np.abs(st["beta"])))))


def _excess(val, lo, hi):
    out = 0.0
    if lo is not None:
        out = max(out, float(np.max(lo - val)))
    if hi is not None:
        out = max(out, float(np.max(val - hi)))
    return out


def _worse(store, key, value):
    store[key] = max(store.get(key, 0.0), value)


def _check_bounds(store, st, u, lim, control_mask=None):
    """Table 2 bounds in model units (controls only where ``control_mask`` is True)."""
    for name in STATES + CONTROLS:
        lo, hi = lim[name]
        val = (st[name] if name in STATES else u[name]) / si_scale(name)
        if name in CONTROLS and control_mask is not None:
            val = val[control_mask]
        _worse(store, name, _excess(val, lo, hi))


def _check_boundaries(rep, solution, scenario):
    """Initial state and withdrawal position (paper Table 3) of the solution."""
    start_err = wd_sol = 0.0
    for v in scenario.vehicles:
        first, last = solution["vehicles"][v.name][0], solution["vehicles"][v.name][-1]
        for s, value in initial_state(v).items():
            start_err = max(start_err, abs(first[s][0] - value))
        goal = 1e3 * np.array([v.withdrawal.x_km, v.withdrawal.y_km, v.withdrawal.z_km])
        wd_sol = max(wd_sol, float(np.linalg.norm(1e3 * np.array([last[s][-1] for s in "xyz"]) - goal)))
    rep.boundary = {"start_error": start_err, "withdrawal_error_m": wd_sol}


def _check_releases(rep, solution, scenario):
    """Release condition (ref §4) and the mass jump at each phase boundary."""
    r_lo, r_hi = scenario.weapon.range_km
    cone = math.radians(scenario.weapon.cone_deg)
    for e, rel in enumerate(solution["releases"]):
        ph = solution["vehicles"][rel["vehicle"]][e]
        p = np.array([ph[s][-1] for s in "xyz"])
        p_t = np.array(scenario.target(rel["target"]).position_km)
        d = float(np.linalg.norm(p - p_t))
        margin = float(weapon.release_cone_margin(p, ph["gamma"][-1], ph["psi"][-1], p_t, cone, NUMPY))
        drop = rel["mass_before_kg"] - rel["mass_after_kg"]
        rep.releases.append(
            {
                "vehicle": rel["vehicle"],
                "time_s": rel["time"],
                "range_km": d,
                "range_violation_km": max(r_lo - d, d - r_hi, 0.0),
                "cone_margin_km": margin,
                "mass_drop_kg": drop,
                "mass_drop_error_kg": abs(drop - scenario.weapon.mass_kg),
            }
        )


def open_loop_phase(scenario, phases_of, p, names, leader, ctrl=None):
    """One open-loop integration of phase p from its first node: every member's eqs (1)-(2) and,
    for every follower, eq (7) relative to the leader (exact frame rates, ref §1.4); eq (7)
    starts from the leader's position rotated into the follower's wind frame.

    ``ctrl``: the members' flown controls (`_control_interpolants`), built here if omitted.
    Returns (trajectory of the members, {follower: max |eq 7 - rotated difference| [m]}).
    """
    if ctrl is None:
        ctrl = {name: _control_interpolants(phases_of[name][p], scenario) for name in names}
    a_f, wind, wind_rate = scenario.airframe, scenario.wind.velocity_m_s, scenario.wind.acceleration_m_s2
    n, nv = len(STATES), len(names)
    ig, ip = STATES.index("gamma"), STATES.index("psi")
    i_lead = names.index(leader)
    followers = [k for k, name in enumerate(names) if name != leader]
    nf = len(followers)

    def rhs(t, y):  # every member, then eq (7) for every follower, in one vectorised call
        u = np.array([ctrl[name](t) for name in names]).T  # (controls, members)
        st = dict(zip(STATES, y[: nv * n].reshape(nv, n).T))
        r, _ = specified.rates(st, dict(zip(CONTROLS, u)), a_f, wind, wind_rate)
        base = np.array([r[x] for x in STATES])  # (states, members)
        if not nf:
            return base.T.ravel()
        sw = {x: st[x][followers] for x in STATES}
        p_w, q_w, r_w = specified.frame_rates(
            sw,
            {"mu_dot": u[CONTROLS.index("mu_dot")][followers]},
            {"gamma": r["gamma"][followers], "psi": r["psi"][followers]},
        )
        rel = formation.relative_motion_rates(
            y[nv * n :].reshape(nf, 3).T,
            st["v"][i_lead],
            st["gamma"][i_lead],
            st["psi"][i_lead],
            sw["v"],
            sw["gamma"],
            sw["psi"],
            sw["mu"],
            p_w,
            q_w,
            r_w,
            NUMPY,
        )
        return np.concatenate([base.T.ravel(), np.array(rel).T.ravel()])

    y0 = np.concatenate([[phases_of[name][p][s][0] * si_scale(s) for s in STATES] for name in names])
    s0 = [dict(zip(STATES, y0[k * n : (k + 1) * n])) for k in range(nv)]
    rd0 = [
        formation.relative_position(
            (s0[i_lead]["x"], s0[i_lead]["y"], s0[i_lead]["z"]),
            (s0[k]["x"], s0[k]["y"], s0[k]["z"]),
            s0[k]["gamma"],
            s0[k]["psi"],
            s0[k]["mu"],
            NUMPY,
        )
        for k in followers
    ]
    t = phases_of[leader][p]["t"]
    sol = solve_ivp(
        rhs,
        (t[0], t[-1]),
        np.concatenate([y0] + [np.asarray(r) for r in rd0]),
        method="DOP853",
        rtol=RTOL,
        atol=ATOL,
        dense_output=True,
    )
    tt = np.linspace(t[0], t[-1], 200)
    y = sol.sol(tt)
    lead = y[i_lead * n : (i_lead + 1) * n]
    errors = {}
    for j, k in enumerate(followers):
        w = y[k * n : (k + 1) * n]
        direct = np.array(
            formation.relative_position(
                (lead[0], lead[1], lead[2]), (w[0], w[1], w[2]), w[ig], w[ip], w[STATES.index("mu")], NUMPY
            )
        )
        errors[names[k]] = float(np.max(np.abs(direct - y[nv * n + 3 * j : nv * n + 3 * j + 3])))
    return _Piecewise([t[0], t[-1]], [_Truncated(sol, nv * n)]), errors


class _Truncated:
    """A solve_ivp solution with only its first ``m`` components (the members' states)."""

    def __init__(self, sol, m):
        self._sol, self._m = sol, m

    def sol(self, t):
        return self._sol.sol(t)[: self._m]
