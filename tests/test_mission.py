"""MissionTrajectory: phases joined in real time, by component, serialisable."""

import numpy as np
import pyomo.dae as dae
import pyomo.environ as pe
import pytest

import pyomo_ucav as pu
from pyomo_ucav.mission import MissionTrajectory

from .conftest import requires_cyipopt


def two_phase(durations=(0.7, 1.3)):
    """min ∫ u² + x(end)², x' = T_p (x + u) on two phase blocks of durations T_p, x continuous."""
    m = pe.ConcreteModel()

    def phase(b, p):
        b.t = dae.ContinuousSet(bounds=(0, 1))
        b.x = pe.Var(b.t, initialize=1.0)
        b.u = pe.Var(b.t, initialize=0.0)
        b.dx = dae.DerivativeVar(b.x, wrt=b.t)
        T = durations[p - 1]
        b.ode = pe.Constraint(b.t, rule=lambda b, t: b.dx[t] == T * (b.x[t] + b.u[t]))
        b.L = dae.Integral(b.t, wrt=b.t, rule=lambda b, t: T * b.u[t] ** 2)

    m.phase = pe.Block([1, 2], rule=phase)
    m.link = pe.Constraint(expr=m.phase[2].x[0] == m.phase[1].x[1])
    m.phase[1].x[0].fix(1.0)
    m.obj = pe.Objective(expr=m.phase[1].L + m.phase[2].L + 10 * m.phase[2].x[1] ** 2)
    tf = pe.TransformationFactory("pyomo_ucav.lgr")
    tf.apply_to(m, mesh={"phase[1].t": pu.Mesh.uniform(2, 5), "phase[2].t": pu.Mesh([0, 0.3, 1], [4, 6])})
    return m


@pytest.fixture(scope="module")
def solved():
    """The two-phase model solved, and its mission (phases of 0.7 s and 1.3 s)."""
    durations = (0.7, 1.3)
    m = two_phase(durations)
    res = pu.solve(m, options={"tol": 1e-10})
    assert res.ok
    spans = [("phase[1].t", 0.0, durations[0]), ("phase[2].t", durations[0], durations[1])]
    return m, res, MissionTrajectory.from_trajectories(res.trajectories, spans)


@requires_cyipopt
def test_joined_phases_evaluate_round_trip_and_refuse_malformed_data(solved):
    m, res, mission = solved
    assert {"x", "u"} <= set(mission.keys()) and mission.t1 == pytest.approx(2.0)
    t = np.linspace(0.0, 2.0, 37)
    x = mission.evaluate("x", t)
    # the same as each phase's own trajectory at its own time
    own = np.where(
        t <= 0.7,
        res.trajectories["phase[1].t"].evaluate("phase[1].x", t / 0.7),
        res.trajectories["phase[2].t"].evaluate("phase[2].x", (t - 0.7) / 1.3),
    )
    np.testing.assert_allclose(x, own, atol=1e-12)
    # continuous across the phase boundary (the link), and the final value
    assert mission.evaluate("x", [0.7 - 1e-9])[0] == pytest.approx(mission.evaluate("x", [0.7 + 1e-9])[0], abs=1e-7)
    assert mission.final("x") == pytest.approx(pe.value(m.phase[2].x[1]), abs=1e-12)
    back = MissionTrajectory.from_dict(mission.to_dict())
    for key in ("x", "u"):
        np.testing.assert_array_equal(back.evaluate(key, t), mission.evaluate(key, t))
    only_x = MissionTrajectory.from_dict(mission.to_dict(["x"]))
    assert only_x.keys() == ["x"]
    doc = mission.to_dict()
    doc["phases"][1]["values"]["x"] = doc["phases"][1]["values"]["x"][:-1]
    with pytest.raises(ValueError, match="values for"):
        MissionTrajectory.from_dict(doc)
    with pytest.raises(ValueError, match="malformed"):
        MissionTrajectory.from_dict({"phases": [{"set": "t"}]})


@requires_cyipopt
def test_addressed_by_component_and_the_side_of_a_phase_boundary(solved):
    """A Pyomo variable of any phase addresses the mission's series (``b.x`` for ``'x'``);
    ``sample`` is ``evaluate`` of every key; on a phase boundary ``side`` picks the phase
    that ends there or the one that starts there (the control jumps there)."""
    m, res, mission = solved
    t = np.linspace(0.0, 2.0, 23)
    np.testing.assert_array_equal(mission.evaluate(m.phase[2].x, t), mission.evaluate("x", t))
    np.testing.assert_array_equal(mission.evaluate(m.phase[1].u[0.0], t), mission.evaluate("u", t))
    both = mission.sample(["x", m.phase[1].u], t)
    np.testing.assert_array_equal(both[:, 0], mission.evaluate("x", t))
    np.testing.assert_array_equal(both[:, 1], mission.evaluate("u", t))
    # at the boundary: phase 1's control polynomial at its end, phase 2's at its start
    end1 = res.trajectories["phase[1].t"].evaluate("phase[1].u", [1.0])[0]
    start2 = res.trajectories["phase[2].t"].evaluate("phase[2].u", [0.0])[0]
    assert abs(end1 - start2) > 1e-6  # two polynomials: they differ there (by 2e-5), beyond the 1e-12 below
    assert mission.evaluate("u", [0.7], side="left")[0] == pytest.approx(end1, abs=1e-12)
    assert mission.evaluate("u", [0.7], side="right")[0] == pytest.approx(start2, abs=1e-12)
    with pytest.raises(ValueError, match="side"):
        mission.evaluate("u", [0.7], side="middle")
