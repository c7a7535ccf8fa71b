"""models.ucav.solution: the solved model read into plain data, and back into the engine's
trajectory type (`solution.mission`)."""

import json

import numpy as np
import pytest

from models.ucav.solution import mission
from models.ucav.variables import CONTROLS, STATES
from pyomo_ucav.mission import MissionTrajectory
from pyomo_ucav.results import extract_trajectories

from .conftest import requires_cyipopt


@requires_cyipopt
def test_mission_of_a_solution_is_the_models_own_polynomials(case1_coarse):
    """Rebuilt from the solution dict alone (or its JSON), the mission evaluates to the
    polynomials of the solved model's own trajectories (the engine's, keyed by Pyomo's
    names) at any time, states and controls, on both sides of every release."""
    res = case1_coarse
    assert res.summary.optimal
    sol = res.solution
    spans = [(f"phase[{p}].t", ph["t0"], ph["duration"]) for p, ph in enumerate(sol["phases"], start=1)]
    own = MissionTrajectory.from_trajectories(extract_trajectories(res.model), spans)
    rebuilt = mission(json.loads(json.dumps(sol, default=lambda a: a.tolist())))
    vehicles = list(sol["vehicles"])
    keys = [f"{n}[{v}]" for v in vehicles for n in STATES + CONTROLS]
    t = np.linspace(own.t0, own.t1, 997)
    releases = [r["time"] for r in sol["releases"]]
    t = np.sort(np.concatenate([t, releases]))
    for side in ("left", "right"):
        np.testing.assert_allclose(rebuilt.sample(keys, t, side), own.sample(keys, t, side), rtol=1e-10, atol=1e-12)
    # the mass drops at a release: the side decides which value the release time gets
    r = sol["releases"][0]
    m_key = "m[%s]" % r["vehicle"]
    before, after = (rebuilt.evaluate(m_key, [r["time"]], side)[0] for side in ("left", "right"))
    assert before - after == pytest.approx((r["mass_before_kg"] - r["mass_after_kg"]) / 1e3, rel=1e-9)
    assert before - after > 0.1  # t: a weapon's mass, not rounding
    only = mission(sol, [vehicles[-1]])
    assert all(k.endswith("[%s]" % vehicles[-1]) for k in only.keys())


def test_nodes_that_are_not_lgr_nodes_are_refused():
    """A solution whose node times are not the LGR nodes of its breaks has no polynomials."""
    t = np.linspace(0.0, 10.0, 5)  # equally spaced: not LGR nodes of the one interval [0, 10]
    ph = {"t": t, "collocated": np.array([True] * 4 + [False]), "breaks": np.array([0.0, 10.0])}
    ph.update({n: np.zeros(5) for n in STATES + CONTROLS})
    sol = {"vehicles": {"leader": [ph]}, "phases": [{"t0": 0.0, "tf": 10.0}], "releases": []}
    with pytest.raises(ValueError, match="not the LGR nodes"):
        mission(sol)


@requires_cyipopt
def test_extract_without_objective_is_the_same_data(case1_coarse):
    """`extract(objective=False)` (the online fly checks) leaves out only the cost, and
    `objective_terms` is the entry it leaves out: eq (12)'s J_paper the weighted sum of eqs 8-11."""
    from models.ucav.solution import extract, objective_terms

    model, full = case1_coarse.model, case1_coarse.solution
    lean = extract(model, objective=False)
    assert "objective" not in lean and set(full) - set(lean) == {"objective"}
    for v, phases in full["vehicles"].items():
        for p, ph in enumerate(phases):
            for k, a in ph.items():
                np.testing.assert_array_equal(lean["vehicles"][v][p][k], a)
    terms = objective_terms(model)
    assert terms == full["objective"]
    w = model.ucav.scenario.weights
    weights = {"time": w.time, "threat": w.threat, "collision": w.collision, "cooperative_time": w.cooperative_time}
    assert terms["J_paper"] == pytest.approx(sum(weights[k] * terms["terms"][k] for k in weights), rel=1e-12)
    assert terms["terms"]["time"] > 0 and terms["J_paper"] > 0
