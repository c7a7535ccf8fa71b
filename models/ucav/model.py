"""The formation optimal-control problem as an undiscretised multi-phase pyomo.dae model.

Structure (N aircraft on one time axis, paper §3 and ref §4):

* ``m.V`` formation members, ``m.PAIR`` every unordered pair (labels "a/b",
  members in ``m.ucav.pairs``), ``m.P`` phases.
  A weapon release ends a phase, so K releases give K + 1 phases, in the order
  of `Scenario.release_events`.
* ``m.phase[p]`` (a Block) owns ``t``, a ContinuousSet on [0, 1] (normalised
  time tau), the phase duration ``T`` [s], the states x, y, z [km], v [km/s],
  gamma, psi, alpha, beta, mu [rad], m [t] and controls alpha_dot, beta_dot,
  mu_dot [rad/s], delta [-], all indexed by (vehicle, tau); ``d<state>`` are the
  DerivativeVars d/dtau, and ``ode`` is d state/dtau = T f(state, control)
  (eqs 1-2).  The path constraints are ``envelope`` (eq 6), ``zone``
  (threat hemispheres) and ``separation`` (R_safe, every pair); the Lagrange
  terms are the Integrals ``J_threat`` (eq 11) and ``J_collision`` (eq 8).
* ``m.link`` joins the phases: every state is continuous except the mass of
  the releasing aircraft, which drops by the weapon mass.
* ``m.t_start`` (t_0, a fixed Var), ``m.t_final`` = t_0 + the phase durations.
* ``m.release_range`` / ``m.release_cone`` are the release condition at the end
  of the phase that a release closes (ref §4); ``m.time_error`` splits
  t_i - t_ic into s+ - s- (eq 9).
* ``m.objective`` is ``m.mission_cost``, eq (12) divided by T_ref (ref §5),
  plus a small control-smoothing term (``weights.control_smoothing``, not in
  the paper; see `objective`), plus ``m.extra_cost`` (0 unless a caller adds
  terms: a window's, `WindowForm`).

Boundary conditions (paper Table 3) are fixed variables: all states at the
start of phase 1, the positions at the end of the last phase.
"""

import math
from dataclasses import dataclass

import pyomo.environ as pyo
from pyomo.dae import ContinuousSet, DerivativeVar, Integral

from . import atmosphere, vehicle, weapon
from . import objective as obj_terms
from . import threats as thr
from .escort import Escort
from .envelope import CONTROL_TERMS, ENVELOPE_TERMS, EnvelopeLimits, envelope_terms
from .formation import member_pairs, separation_sq
from .mathops import PYOMO
from .scenario import ReleaseEvent, Scenario
from .threats import ThreatSite
from .variables import CONTROLS, STATES, bounds, si_scale
from .vehicle import VehicleParams

FORCES = ("CL", "lift", "drag", "side", "thrust")
RATE_CONTROLS = ("alpha_dot", "beta_dot", "mu_dot")
# held at zero in coordinated flight (airframe.sideslip, see parameters.SIDESLIP_MODEL)
SIDESLIP_STATE, SIDESLIP_RATE = "beta", "beta_dot"


@dataclass(frozen=True)
class WindowForm:
    """What makes the mission model a receding-horizon window (online replanning, paper §4.1).

    The window starts at ``m.t_start`` (data) with every state given (data:
    the fixed values of phase 1's first node) and lasts ``m.window_length``
    (data; a fixed Var), instead of the mission's free t_f in
    ``mission.final_time_s``. Its end is free (no withdrawal point); with
    ``end_constraints`` the threat zones and the separation hold at its last
    node too (without: the caller pins the end, e.g. to a reference path).
    Phase 1 lasts at least ``min_phase_s`` and every release happens at least
    ``min_phase_s`` after the start and before the end (``window_release``,
    relative to ``t_start``). ``commanded[e]``: release e (1-based order of
    `Scenario.release_events`) keeps eq (9)'s commanded time (None: every
    release that has one). ``m.extra_cost`` (a named Expression, 0 here) is
    added to the objective: the window's own terms (`models.ucav.online.window`).

    ``final``: the window that ends the mission: its end is the mission's (the
    withdrawal positions of Table 3 at t_f, as the offline model's) and its length
    ``m.window_length`` is free, between bounds the caller gives (data), so eq
    (12)'s time term counts again; the end being pinned, ``end_constraints`` is
    not needed there.
    """

    end_constraints: bool = True
    min_phase_s: float = 1.0
    commanded: tuple | None = None
    final: bool = False


@dataclass(frozen=True)
class ModelData:
    """What the rules, `initialize`, `extract` and the re-check read from a model (``m.ucav``)."""

    scenario: Scenario
    events: tuple[ReleaseEvent, ...]
    sites: tuple[ThreatSite, ...]
    params: VehicleParams
    limits: EnvelopeLimits
    bounds: dict
    pairs: dict  # label "a/b" -> (a, b), every unordered pair of members
    coordinated: bool = True  # airframe.sideslip == "coordinated": beta = beta_dot = 0, not variables
    escort: Escort | None = None  # the planned paths of the agents before this one (sequential)
    envelope_backoff: float = 0.0  # CONTROL_TERMS' limits tightened by this fraction (`build_model`)
    window: WindowForm | None = None  # a receding-horizon window (`build_model`), not the whole mission

    @property
    def states(self):
        """The states with an ODE: all of `STATES`, less beta in coordinated flight."""
        return tuple(s for s in STATES if not (self.coordinated and s == SIDESLIP_STATE))

    @property
    def rate_controls(self):
        """The rate controls that are variables: less beta_dot in coordinated flight."""
        return tuple(c for c in RATE_CONTROLS if not (self.coordinated and c == SIDESLIP_RATE))

    @property
    def envelope_terms(self):
        """The eq (6) rows: the lateral load factor is identically 0 in coordinated flight."""
        return tuple(e for e in ENVELOPE_TERMS if not (self.coordinated and e == "lateral_load_factor"))

    def releasing_vehicle(self, phase):
        """Name of the vehicle whose release ends ``phase`` (1-based), or None."""
        return self.events[phase - 1].vehicle if phase <= len(self.events) else None


def _fraction(x):
    x = float(x)
    if not 0.0 <= x < 0.5:
        raise ValueError("envelope_backoff must be a fraction in [0, 0.5), got %r" % (x,))
    return x


def build_model(scenario, escort=None, envelope_backoff=0.0, window=None):
    """Build the undiscretised multi-phase formation model of ``scenario`` (see module doc).

    ``escort`` (an `escort.Escort`, sequential planning, paper section 2): the
    members also keep R_safe to the planned tracks of the aircraft that planned
    before them (``escort_separation``, and eq (8)'s collision term against
    them); their node times stay inside the time the tracks cover.

    ``envelope_backoff`` (a fraction in [0, 0.5)): the eq (6) rows that depend on
    the controls (`envelope.CONTROL_TERMS`: pitch and roll rates, load factors)
    hold at the nodes with their limits tightened by this fraction, except at
    the first node of phase 1 (its state is given; its controls keep the full
    envelope). Constraint tightening ("back-off", as robust MPC does it): the
    interpolated controls overshoot a limit between the nodes of a coarse mesh,
    and a plan that is to be flown (an online window, `online`) must stay
    inside the true envelope everywhere.

    ``window`` (a `WindowForm`): the model of one receding-horizon window of
    the mission instead of the whole mission: a given start time, initial state
    and duration (data: fixed Vars), a free end, releases relative to the start.

    Discretise each ``m.phase[p].t`` afterwards (`transcribe.discretize`), then
    call `initialize`.
    """
    data = ModelData(
        escort=escort,
        scenario=scenario,
        events=tuple(scenario.release_events()),
        sites=tuple(scenario.threat_sites()),
        params=scenario.vehicle_params(),
        limits=scenario.envelope_limits(),
        bounds=bounds(scenario),
        pairs={f"{a}/{b}": (a, b) for a, b in member_pairs(scenario.vehicle_names)},
        coordinated=scenario.airframe.sideslip == "coordinated",
        envelope_backoff=_fraction(envelope_backoff),
        window=window,
    )
    m = pyo.ConcreteModel(name=scenario.title)
    m.ucav = data
    m.V = pyo.Set(initialize=scenario.vehicle_names, ordered=True, doc="formation members")
    # 1-D labels rather than a dimen-2 set: pyomo_ucav's error estimate locates t by subset position
    m.PAIR = pyo.Set(initialize=list(data.pairs), ordered=True, doc="member pairs 'a/b'")
    m.THREAT = pyo.Set(initialize=[s.name for s in data.sites], ordered=True)
    m.ESCORTED = pyo.Set(
        initialize=list(escort.names) if escort else [],
        ordered=True,
        doc="aircraft planned before these members (data, not variables)",
    )
    m.STATE = pyo.Set(initialize=data.states, ordered=True, doc="states with an ODE")
    m.FORCE = pyo.Set(initialize=FORCES, ordered=True)
    m.ENVELOPE = pyo.Set(initialize=data.envelope_terms, ordered=True)
    m.E = pyo.RangeSet(len(data.events), doc="release events; event e ends phase e")
    m.P = pyo.RangeSet(len(data.events) + 1, doc="phases")
    m.phase = pyo.Block(m.P, rule=_phase_block)
    _add_linkage(m)
    _add_boundary_conditions(m)
    _add_timing(m)
    _add_release_conditions(m)
    _add_objective(m)
    return m


# ----------------------------------------------------------------------------- one phase
def _var(b, name, i, t):
    """A state/control variable in SI units (scaled model Var times its unit).

    In coordinated flight beta and beta_dot are the number 0, not the (zero) Var,
    so that no constraint holds a variable without freedom.
    """
    if b.model().ucav.coordinated and name in (SIDESLIP_STATE, SIDESLIP_RATE):
        return 0.0
    scale = si_scale(name)
    v = getattr(b, name)[i, t]
    return v if scale == 1.0 else scale * v


def _si_state(b, i, t):
    return {s: _var(b, s, i, t) for s in STATES}


def _si_control(b, i, t):
    return {c: _var(b, c, i, t) for c in CONTROLS}


def _forces(b, i, t):
    """Named force Expressions of one point as the dict `vehicle.state_rates` expects."""
    f = {name: b.force[name, i, t] for name in FORCES}
    f.update(mach=b.mach[i, t], qbar=b.qbar[i, t])
    return f


def _phase_block(b, p):
    """Phase p on normalised time: states, controls, eqs (1)-(6) as constraints, eqs (8), (11) integrands."""
    m = b.model()
    data = m.ucav
    scn = data.scenario
    last = p == len(data.events) + 1
    b.t = ContinuousSet(bounds=(0.0, 1.0), doc="normalised phase time tau")
    tf_hi = scn.mission.final_time_s[1]
    lo = scn.mission.release_window_s[0] if p == 1 and data.events else scn.mission.min_event_gap_s
    if data.window is not None and p == 1:
        lo = data.window.min_phase_s  # (the mission's bound is an absolute time: a start at 0)
    b.T = pyo.Var(bounds=(lo, tf_hi), initialize=scn.mission.final_time_guess_s / len(m.P), doc="phase duration [s]")

    # states, controls (paper §5.1) and d/dtau of the states
    for name in STATES + CONTROLS:
        b.add_component(name, pyo.Var(m.V, b.t, bounds=data.bounds[name], initialize=_inside(data.bounds[name])))
    for name in data.states:
        b.add_component("d" + name, DerivativeVar(getattr(b, name), wrt=b.t))

    # eqs (3)-(5): Mach, dynamic pressure [Pa] and forces [N] as shared Expressions.
    # `vehicle.forces`, `state_rates` and `envelope_terms` return every term of one
    # point at once; `_per_point` computes them once per (vehicle, tau) for all the
    # Expression/Constraint entries of that point (5 forces, 10 rates, 8 envelope terms)
    b.mach = pyo.Expression(m.V, b.t, rule=lambda b, i, t: atmosphere.mach(1e3 * b.v[i, t], 1e3 * b.z[i, t], PYOMO))
    b.qbar = pyo.Expression(
        m.V, b.t, rule=lambda b, i, t: atmosphere.dynamic_pressure(1e3 * b.v[i, t], 1e3 * b.z[i, t])
    )
    forces_at = _per_point(
        lambda i, t: vehicle.forces(
            _si_state(b, i, t), b.delta[i, t], data.params, PYOMO, mach=b.mach[i, t], qbar=b.qbar[i, t]
        )
    )
    b.force = pyo.Expression(m.FORCE, m.V, b.t, rule=lambda b, name, i, t: forces_at(i, t)[name])

    # eqs (1)-(2): SI rates of every state, and the collocated ODE in model units
    wind, wind_rate = scn.wind.velocity_m_s, scn.wind.acceleration_m_s2
    rates_at = _per_point(
        lambda i, t: vehicle.state_rates(
            _si_state(b, i, t), _si_control(b, i, t), _forces(b, i, t), data.params, wind, wind_rate, PYOMO
        )
    )
    b.rate = pyo.Expression(m.STATE, m.V, b.t, rule=lambda b, s, i, t: rates_at(i, t)[s])
    b.ode = pyo.Constraint(
        m.STATE, m.V, b.t, rule=lambda b, s, i, t: getattr(b, "d" + s)[i, t] == b.T * b.rate[s, i, t] / si_scale(s)
    )

    # eq (6): coupled envelope limits (simple bounds are Var bounds)
    envelope_at = _per_point(
        lambda i, t: envelope_terms(
            _si_state(b, i, t),
            _si_control(b, i, t),
            _forces(b, i, t),
            {"gamma": b.rate["gamma", i, t], "psi": b.rate["psi", i, t]},
            data.limits,
            data.params.g,
            PYOMO,
        )
    )

    def envelope_rule(b, name, i, t):
        if t == b.t.first() and name not in CONTROL_TERMS:
            return pyo.Constraint.Skip  # fixed initial state / equal to the previous phase's end
        value, lo, hi = envelope_at(i, t)[name]
        if name in CONTROL_TERMS and data.envelope_backoff and not (p == 1 and t == b.t.first()):
            keep = 1.0 - data.envelope_backoff  # both bounds towards 0 (n_min < 0 < 1 < n_max)
            lo, hi = (None if lo is None else keep * lo), (None if hi is None else keep * hi)
        return (lo, value, hi)

    b.envelope = pyo.Constraint(m.ENVELOPE, m.V, b.t, rule=envelope_rule)

    end_free = data.window is not None and data.window.end_constraints

    def free_position(b, t):
        # positions are fixed at tau = 0 of phase 1 and tau = 1 of the last phase (a window
        # with end_constraints: free there), and tau = 0 of a later phase equals tau = 1 of the previous one
        # (the set's bounds: ContinuousSet.last() walks the whole set backwards per call)
        return t != b.t.first() and not (last and t == b.t.bounds()[1] and not end_free)

    # threat hemispheres, ref §2.4: every vehicle outside every zone (+ margin)
    site_of = {s.name: s for s in data.sites}
    margin = 1e3 * scn.threat_model.zone_margin_km
    b.zone = pyo.Constraint(
        m.V,
        m.THREAT,
        b.t,
        rule=lambda b, i, k, t: (
            (thr.zone_clearance_ratio(site_of[k], 1e3 * b.x[i, t], 1e3 * b.y[i, t], 1e3 * b.z[i, t], margin) >= 1.0)
            if free_position(b, t)
            else pyo.Constraint.Skip
        ),
    )

    # separation >= R_safe for every pair (ref §5, hard form of eq 8)
    r_sep = scn.formation.safe_distance_km + scn.formation.separation_margin_km
    b.separation = pyo.Constraint(
        m.PAIR,
        b.t,
        rule=lambda b, k, t: (
            (separation_sq(*(_pos(b, i, t) for i in data.pairs[k])) / r_sep**2 >= 1.0)
            if free_position(b, t)
            else pyo.Constraint.Skip
        ),
    )

    # sequential planning (paper section 2): R_safe to the tracks of the agents planned before
    # The absolute time of a node is a bounded state, d/dtau = T, so that IPOPT's iterates never
    # evaluate a track (a Chebyshev series) outside the time it was fitted on; a state rather
    # than t_0 + T tau keeps every row free of explicit tau (the error estimate's templates)
    tracks = {tr.name: tr for tr in data.escort.tracks} if data.escort else {}
    if tracks:
        lo_t, hi_t = data.escort.window_s
        b.escort_time = pyo.Var(
            b.t, bounds=(lo_t, hi_t), initialize=lo_t, doc="absolute time of tau [s] (sequential planning)"
        )
        b.d_escort_time = DerivativeVar(b.escort_time, wrt=b.t)
        b.escort_clock = pyo.Constraint(b.t, rule=lambda b, t: b.d_escort_time[t] == b.T)
        if p == 1:
            b.escort_time[b.t.first()].fix(scn.mission.start_time_s)
        else:
            prev = m.phase[p - 1]
            b.escort_join = pyo.Constraint(expr=b.escort_time[b.t.first()] == prev.escort_time[prev.t.last()])

        # each track's position once per node (named Expressions: written and evaluated once,
        # used by the separation rows and the collision integrand)
        track_at = _per_point(lambda k, t: tracks[k].position(b.escort_time[t], PYOMO))
        b.escort_xyz = pyo.Expression(m.ESCORTED, [0, 1, 2], b.t, rule=lambda b, k, c, t: track_at(k, t)[c])

    def escort_pos(k, t):  # km, at the absolute time of tau = t
        return (b.escort_xyz[k, 0, t], b.escort_xyz[k, 1, t], b.escort_xyz[k, 2, t])

    b.escort_separation = pyo.Constraint(
        m.V,
        m.ESCORTED,
        b.t,
        rule=lambda b, i, k, t: (
            (separation_sq(_pos(b, i, t), escort_pos(k, t)) / (r_sep + tracks[k].fit_error_km) ** 2 >= 1.0)
            if free_position(b, t)
            else pyo.Constraint.Skip
        ),
    )

    # Lagrange terms: eq (11) threat (sum over members, ref §2.3) and eq (8) collision
    b.threat_rate = pyo.Expression(
        m.V,
        b.t,
        rule=lambda b, i, t: thr.joint_probability(
            data.sites, 1e3 * b.x[i, t], 1e3 * b.y[i, t], 1e3 * b.z[i, t], 1e3 * b.v[i, t], PYOMO
        ),
    )
    r_safe, width = 1e3 * scn.formation.safe_distance_km, 1e3 * scn.formation.collision_width_km
    b.collision_rate = pyo.Expression(
        b.t,
        rule=lambda b, t: (
            sum(  # SI: the indicator's eps is 1 m
                obj_terms.collision_indicator(
                    1e6 * separation_sq(*(_pos(b, i, t) for i in data.pairs[k])), r_safe, width, PYOMO
                )
                for k in m.PAIR
            )
            + sum(
                obj_terms.collision_indicator(
                    1e6 * separation_sq(_pos(b, i, t), escort_pos(k, t)), r_safe, width, PYOMO
                )
                for i in m.V
                for k in m.ESCORTED
            )
        ),
    )
    # T inside each sum (one Hessian block per term, not one dense block per node)
    b.J_threat = Integral(b.t, wrt=b.t, rule=lambda b, t: sum(b.T * b.threat_rate[i, t] for i in m.V))
    b.J_collision = Integral(b.t, wrt=b.t, rule=lambda b, t: b.T * b.collision_rate[t])
    # control smoothing (not in the paper, see objective.py): rate controls over their limits, squared
    rate_max = {c: data.bounds[c][1] for c in data.rate_controls}
    b.J_smoothing = Integral(
        b.t,
        wrt=b.t,
        rule=lambda b, t: sum(b.T * (getattr(b, c)[i, t] / rate_max[c]) ** 2 for c in data.rate_controls for i in m.V),
    )


def _per_point(terms):
    """``terms(i, t)`` (a dict of every term at one point) computed once per ``(i, t)``.

    The rules of ``force``, ``rate`` and ``envelope`` are called once per term and
    point; without this each call rebuilt all the terms of its point (a 5x, 10x
    and 8x repetition measured in the model build and the LGR transformation).
    """
    cache = {}

    def at(i, t):
        key = (i, t)
        if key not in cache:
            cache[key] = terms(i, t)
        return cache[key]

    return at


def _pos(b, i, t):
    """Position (x, y, z) [km] of member i at tau = t."""
    return (b.x[i, t], b.y[i, t], b.z[i, t])


# ----------------------------------------------------------------------------- coupling
def _add_linkage(m):
    """State continuity between phases; the releasing aircraft loses the weapon mass (ref §4)."""
    data = m.ucav
    drop = data.scenario.weapon.mass_kg / si_scale("m")

    def rule(m, p, s, i):
        if p == 1:
            return pyo.Constraint.Skip
        prev, cur = m.phase[p - 1], m.phase[p]
        jump = drop if (s == "m" and data.releasing_vehicle(p - 1) == i) else 0.0
        return getattr(cur, s)[i, cur.t.first()] == getattr(prev, s)[i, prev.t.last()] - jump

    m.link = pyo.Constraint(m.P, m.STATE, m.V, rule=rule)


def _add_boundary_conditions(m):
    """Paper Table 3: full initial state; withdrawal position at t_f (other final states free)."""
    scn = m.ucav.scenario
    first, last = m.phase[m.P.first()], m.phase[m.P.last()]
    for v in scn.vehicles:
        for s, value in initial_state(v).items():
            getattr(first, s)[v.name, first.t.first()].fix(value)
        if m.ucav.window is not None and not m.ucav.window.final:
            continue  # a window's end is free (the mission's final window ends at the withdrawal)
        end = {"x": v.withdrawal.x_km, "y": v.withdrawal.y_km, "z": v.withdrawal.z_km}
        for s, value in end.items():
            getattr(last, s)[v.name, last.t.last()].fix(value)


def initial_state(vehicle_spec):
    """Initial state of one `scenario.Vehicle` in model units (km, km/s, t, rad)."""
    st, r = vehicle_spec.start, math.radians
    return {
        "x": st.x_km,
        "y": st.y_km,
        "z": st.z_km,
        "v": st.v_m_s / 1e3,
        "gamma": r(st.gamma_deg),
        "psi": r(st.psi_deg),
        "m": st.m_kg / 1e3,
        "alpha": r(st.alpha_deg),
        "beta": r(st.beta_deg),
        "mu": r(st.mu_deg),
    }


def _add_timing(m):
    """t_f = t_0 + sum of durations (free, bounded); release times t_i; eq (9) slacks."""
    scn, data = m.ucav.scenario, m.ucav
    # t_0 a fixed Var (data, not a number in the expressions: a window planner solving this
    # model again from another start time updates it in place, pyomo_ucav.reuse)
    m.t_start = pyo.Var(initialize=scn.mission.start_time_s, doc="t_0 [s]")
    m.t_start.fix()
    t0 = m.t_start
    m.t_final = pyo.Expression(expr=t0 + sum(m.phase[p].T for p in m.P), doc="t_f [s]")
    lo, hi = scn.mission.final_time_s
    m.t_release = pyo.Expression(m.E, rule=lambda m, e: t0 + sum(m.phase[q].T for q in range(1, e + 1)))
    win = data.window
    if win is None:
        m.final_time = pyo.Constraint(expr=pyo.inequality(lo, m.t_final, hi))
        wlo, whi = scn.mission.release_window_s
        m.release_window = pyo.Constraint(m.E, rule=lambda m, e: pyo.inequality(wlo, m.t_release[e], whi))
    else:  # a window of fixed length (data; free in the final window), releases min_phase_s
        # inside both of its ends
        m.window_length = pyo.Var(
            initialize=scn.mission.final_time_guess_s - scn.mission.start_time_s,
            doc="t_1 - t_0 of the window [s] (data; bounded, free, in the final window)",
        )
        if not win.final:
            m.window_length.fix()
        ms = win.min_phase_s
        m.window_release = pyo.Constraint(m.E, rule=lambda m, e: (ms, m.t_release[e] - m.t_start, None))
        m.window_release_end = pyo.Constraint(
            m.E, rule=lambda m, e: (None, m.t_release[e] - m.t_start - m.window_length, -ms)
        )
        if len(m.P) > 1 or win.final:  # one phase of fixed length: its T is fixed by the caller's data
            m.window_duration = pyo.Constraint(expr=m.t_final - m.t_start == m.window_length)

    # eq (9): |t_i - t_ic| = s+ + s- at the optimum (ref §5); only events with a commanded time
    # (a window: those its form keeps)
    kept = (lambda e: True) if win is None or win.commanded is None else (lambda e: bool(win.commanded[e - 1]))
    m.E_TIMED = pyo.Set(initialize=[e for e in m.E if data.events[e - 1].commanded_time_s is not None and kept(e)])
    m.s_plus = pyo.Var(m.E_TIMED, bounds=(0.0, hi), initialize=0.0, doc="late release [s]")
    m.s_minus = pyo.Var(m.E_TIMED, bounds=(0.0, hi), initialize=0.0, doc="early release [s]")
    m.time_error = pyo.Constraint(
        m.E_TIMED, rule=lambda m, e: m.t_release[e] - data.events[e - 1].commanded_time_s == m.s_plus[e] - m.s_minus[e]
    )


def _release_point(m, e):
    """Position (km), gamma and psi of the releasing aircraft at the end of phase e."""
    b, i = m.phase[e], m.ucav.events[e - 1].vehicle
    t = b.t.last()
    return (b.x[i, t], b.y[i, t], b.z[i, t]), b.gamma[i, t], b.psi[i, t]


def _add_release_conditions(m):
    """Launch basket at each release (ref §4): range window and target inside the cone."""
    scn = m.ucav.scenario
    r_lo, r_hi = scn.weapon.range_km
    cone = math.radians(scn.weapon.cone_deg)

    def target_km(e):
        return scn.target(m.ucav.events[e - 1].target).position_km

    m.release_range = pyo.Constraint(
        m.E,
        rule=lambda m, e: pyo.inequality(
            r_lo**2, weapon.release_range_sq(_release_point(m, e)[0], target_km(e)), r_hi**2
        ),
    )
    m.release_cone = pyo.Constraint(
        m.E, rule=lambda m, e: weapon.release_cone_margin(*_release_point(m, e), target_km(e), cone, PYOMO) >= 0.0
    )


def _add_objective(m):
    """Eq (12) with the smooth terms of ref §5, divided by T_ref."""
    w = m.ucav.scenario.weights
    m.J_time = pyo.Expression(expr=m.t_final - m.t_start, doc="t_f - t_0 [s]")
    m.J_threat = pyo.Expression(expr=sum(m.phase[p].J_threat for p in m.P), doc="eq (11) [s]")
    m.J_collision = pyo.Expression(expr=sum(m.phase[p].J_collision for p in m.P), doc="eq (8) [s]")
    m.J_cooperative = pyo.Expression(expr=sum(m.s_plus[e] + m.s_minus[e] for e in m.E_TIMED), doc="eq (9) [s]")
    m.J_smoothing = pyo.Expression(
        expr=sum(m.phase[p].J_smoothing for p in m.P), doc="integral of squared normalised rate controls [s]"
    )
    m.mission_cost = pyo.Expression(
        expr=obj_terms.weighted_objective(w, m.J_time, m.J_threat, m.J_collision, m.J_cooperative, w.time_scale_s)
        + w.control_smoothing * m.J_smoothing / w.time_scale_s,
        doc="eq (12) / T_ref + smoothing",
    )
    m.extra_cost = pyo.Expression(expr=0.0, doc="terms added by a caller (a window's, `WindowForm`)")
    m.objective = pyo.Objective(expr=m.mission_cost + m.extra_cost)


def _inside(bounds_pair):
    """A start value inside (lower, upper): the lower bound if any, else 0 (clipped to upper)."""
    lo, hi = bounds_pair
    value = lo if lo is not None else 0.0
    return min(value, hi) if hi is not None else value
