"""Read a solved, discretised formation model into plain numpy data.

`extract` returns a dict (no Pyomo objects, so it can be pickled, plotted
and re-checked)::

    {"scenario": title,
     "vehicles": {name: [phase_dict, ...]},    # one dict per phase
     "phases": [{"index", "t0", "tf", "duration", "release"}, ...],
     "releases": [{"vehicle", "target", "time", "commanded_time", "range_km",
                   "mass_before_kg", "mass_after_kg"}, ...],
     "objective": {"J": the model's objective, "J_paper": eq (12) with T_ref = 1 s,
                   "terms": {"time", "threat", "collision", "cooperative_time"} [s],
                   "weighted": {...: omega_k * term / T_ref},
                   "smoothing", "smoothing_weighted": the control-smoothing term},
     "units": {name: unit}}

Each phase_dict holds "t" (real time, s; collocation points of the phase) and
one array per state and control in model units (km, km/s, t, rad, rad/s; see
`variables.UNITS`), plus "collocated" (bool mask of the collocated points: a
control value elsewhere belongs to no interpolating polynomial) and "breaks"
(mesh interval boundaries, s).

`mission` turns it (or its JSON) into the engine's trajectory type, a
`pyomo_ucav.MissionTrajectory` in real time with keys ``'x[leader]'``: the
interpolating polynomials of eqs 26-27 that everything else evaluates.
"""

import numpy as np
import pyomo.environ as pyo

from . import dynamics, formation, vehicle
from .envelope import envelope_terms
from .mathops import NUMPY
from .transcribe import collocated_points
from .variables import CONTROLS, STATES, UNITS, si_scale


def extract(model, scenario=None, objective=True):
    """Numpy view of a solved model (see module doc); without ``objective`` no
    ``"objective"`` entry (`objective_terms`: evaluating the cost Expressions is most of
    the time of an extract, and a plan that is only checked does not need them)."""
    scenario = scenario or model.ucav.scenario
    data = model.ucav
    t_start = scenario.mission.start_time_s
    phases, vehicles = [], {name: [] for name in model.V}
    t0 = t_start
    for p in model.P:
        b = model.phase[p]
        T = pyo.value(b.T)
        tau = np.array(list(b.t))
        coll = set(collocated_points(b))
        release = data.events[p - 1] if p <= len(data.events) else None
        phases.append(
            {
                "index": p,
                "t0": t0,
                "tf": t0 + T,
                "duration": T,
                "release": (release.vehicle, release.target) if release else None,
            }
        )
        for i in model.V:
            d = {
                "t": t0 + T * tau,
                "tau": tau,
                "collocated": np.array([t in coll for t in b.t]),
                "breaks": t0 + T * np.array(b.t.get_finite_elements()),
            }
            for name in STATES + CONTROLS:
                var = getattr(b, name)
                d[name] = np.array([pyo.value(var[i, t]) for t in b.t])
            vehicles[i].append(d)
        t0 += T
    releases = []
    for e, ev in enumerate(data.events, start=1):
        before, after = vehicles[ev.vehicle][e - 1], vehicles[ev.vehicle][e]
        p_t = np.array(scenario.target(ev.target).position_km)
        pos = np.array([before["x"][-1], before["y"][-1], before["z"][-1]])
        releases.append(
            {
                "vehicle": ev.vehicle,
                "target": ev.target,
                "time": phases[e - 1]["tf"],
                "commanded_time": ev.commanded_time_s,
                "range_km": float(np.linalg.norm(pos - p_t)),
                "mass_before_kg": 1e3 * before["m"][-1],
                "mass_after_kg": 1e3 * after["m"][0],
            }
        )
    out = {
        "scenario": scenario.title,
        "vehicles": vehicles,
        "phases": phases,
        "releases": releases,
        "units": dict(UNITS),
    }
    if objective:
        out["objective"] = objective_terms(model, scenario)
    return out


def objective_terms(model, scenario=None):
    """The ``"objective"`` entry of `extract`: J, eq (12)'s J_paper, its terms (eqs 8-11)
    and their weighted values, and the control-smoothing term."""
    w = (scenario or model.ucav.scenario).weights
    terms = {
        "time": pyo.value(model.J_time),
        "threat": pyo.value(model.J_threat),
        "collision": pyo.value(model.J_collision),
        "cooperative_time": pyo.value(model.J_cooperative) if len(model.E_TIMED) else 0.0,
    }
    weight = {"time": w.time, "threat": w.threat, "collision": w.collision, "cooperative_time": w.cooperative_time}
    smoothing = pyo.value(model.J_smoothing)
    return {
        "J": pyo.value(model.mission_cost),
        "J_paper": sum(weight[k] * v for k, v in terms.items()),
        "terms": terms,
        "weighted": {k: weight[k] * v / w.time_scale_s for k, v in terms.items()},
        "smoothing": smoothing,
        "smoothing_weighted": w.control_smoothing * smoothing / w.time_scale_s,
    }


def mission(solution, vehicles=None):
    """The solution (`extract`, or its JSON) as a `pyomo_ucav.MissionTrajectory`: phase ``p``
    spans ``[t0, t0 + duration]`` of real time, its mesh rebuilt from the phase's breaks and
    the number of collocated nodes in each interval (checked against the node times), keys
    ``'<state or control>[<vehicle>]'`` for ``vehicles`` (default all); raises ValueError
    when the nodes are not the LGR nodes of their mesh."""
    from pyomo_ucav import Mesh, MissionPhase, MissionTrajectory, Trajectory

    names = list(solution["vehicles"]) if vehicles is None else list(vehicles)
    phases = []
    for p, ph in enumerate(solution["phases"]):
        t0 = float(ph["t0"])
        duration = float(ph["duration"]) if "duration" in ph else float(ph["tf"]) - t0
        first = solution["vehicles"][names[0]][p]
        t = np.asarray(first["t"], float)
        breaks = np.asarray(first["breaks"], float)
        fractions = (breaks - t0) / duration
        fractions[0], fractions[-1] = 0.0, 1.0
        nodes = t[np.asarray(first["collocated"], bool)]
        k_of = np.clip(np.searchsorted(breaks, nodes, side="right") - 1, 0, breaks.size - 2)
        grid = Mesh(fractions, np.bincount(k_of, minlength=breaks.size - 1)).grid(0.0, 1.0, "LGR")
        tau = (t - t0) / duration
        if grid.points.shape != tau.shape or np.max(np.abs(grid.points - tau)) > 1e-9:
            raise ValueError("solution phase %d: its node times are not the LGR nodes of its breaks" % (p + 1))
        values = {
            f"{name}[{v}]": np.asarray(solution["vehicles"][v][p][name], float)
            for v in names
            for name in STATES + CONTROLS
        }
        states = {f"{name}[{v}]" for v in names for name in STATES}
        trajectory = Trajectory(f"phase[{p + 1}].t", grid, grid.points, values, states)
        phases.append(MissionPhase(trajectory, t0, duration))
    return MissionTrajectory(phases)


def joined(solution, vehicle, name):
    """One vehicle's (t, values) over all phases, concatenated (phase ends appear twice)."""
    phases = solution["vehicles"][vehicle]
    return (np.concatenate([ph["t"] for ph in phases]), np.concatenate([ph[name] for ph in phases]))


def si_arrays(phase_dict):
    """(state, control) dicts of SI numpy arrays from one extracted phase."""
    state = {s: phase_dict[s] * si_scale(s) for s in STATES}
    control = {c: phase_dict[c] * si_scale(c) for c in CONTROLS}
    return state, control


def evaluate_physics(phase_dict, scenario):
    """Forces (eqs 3-5), rates (eqs 1-2) and eq (6) terms at the points of one extracted phase."""
    state, control = si_arrays(phase_dict)
    params = scenario.vehicle_params()
    f = vehicle.forces(state, control["delta"], params, NUMPY)
    rates = vehicle.state_rates(
        state, control, f, params, scenario.wind.velocity_m_s, scenario.wind.acceleration_m_s2, NUMPY
    )
    env = envelope_terms(state, control, f, rates, scenario.envelope_limits(), params.g, NUMPY)
    return state, control, f, rates, env


def relative_motion(solution, scenario, follower, leader=None):
    """Eq (7) as an output: the leader relative to ``follower`` in the follower's wind frame.

    Per phase: "t" [s], "r_d" (3 x n, m) from the rotated position difference
    (`formation.relative_position`) and "r_d_dot" (3 x n, m/s), the eq (7)
    right-hand side with the exact frame rates, evaluated at the solved states.
    """
    leader = leader or next(v.name for v in scenario.vehicles if v.role == "leader")
    out = []
    for ph_l, ph_w in zip(solution["vehicles"][leader], solution["vehicles"][follower]):
        sl, _, _, _, _ = evaluate_physics(ph_l, scenario)
        sw, cw, _, rw, _ = evaluate_physics(ph_w, scenario)
        r_d = np.array(
            formation.relative_position(
                (sl["x"], sl["y"], sl["z"]), (sw["x"], sw["y"], sw["z"]), sw["gamma"], sw["psi"], sw["mu"], NUMPY
            )
        )
        p_w, q_w, r_w = dynamics.wind_axes_rates(sw["gamma"], sw["mu"], rw["gamma"], rw["psi"], cw["mu_dot"], NUMPY)
        r_d_dot = np.array(
            formation.relative_motion_rates(
                r_d, sl["v"], sl["gamma"], sl["psi"], sw["v"], sw["gamma"], sw["psi"], sw["mu"], p_w, q_w, r_w, NUMPY
            )
        )
        out.append({"t": ph_w["t"], "r_d": r_d, "r_d_dot": r_d_dot})
    return out
