"""pyomo_ucav.residuals: constraint templates, and the error estimate built on them.

The templates' estimate must equal the original estimate (a second model with
N_k + 1 points per interval, evaluated through PyNumero) on every problem and
field; the explicit-time check must catch a model the templates cannot serve.
"""

import numpy as np
import pyomo.environ as pyo
import pytest
from pyomo.dae import ContinuousSet, DerivativeVar

import pyomo_ucav as pu
from pyomo_ucav.error import estimate_errors, fine_grid
from pyomo_ucav.residuals import ConstraintTemplates, NotCompilable

from .conftest import requires_cyipopt
from .hp_problems import benchmark, bryson_denham_indexed, lq, two_sets

pytestmark = requires_cyipopt

FIELDS = ("integrated", "defect", "path", "curvature_ratio")


def solved(build, meshes, scheme="LGR", initialize=None):
    m = build()
    pyo.TransformationFactory("pyomo_ucav.lgr").apply_to(m, mesh=meshes, scheme=scheme)
    if initialize is not None:
        initialize(m)
    res = pu.solve(m, options={"tol": 1e-10})
    assert res.ok, res
    return m, res


def assert_same_estimate(m, build, res=None, bounds="states"):
    traj = res.trajectories if res is not None else None
    copy = estimate_errors(m, build, method="copy", trajectories=traj, bounds=bounds)
    tpl = estimate_errors(m, build, method="template", trajectories=traj, bounds=bounds)
    assert set(copy) == set(tpl)
    for name in copy:
        assert tpl[name].method == "template" and copy[name].method == "copy"
        for f in FIELDS:
            np.testing.assert_allclose(
                getattr(tpl[name], f), getattr(copy[name], f), rtol=1e-9, atol=1e-14, err_msg="%s %s" % (name, f)
            )
        assert tpl[name].worst_state == copy[name].worst_state
    return tpl


BD = benchmark("bryson_denham")
HS = benchmark("hypersensitive")
CASES = {
    "bryson_denham": (BD.build, {"t": pu.Mesh.uniform(4, 4)}, "LGR", BD.initialize),
    "bryson_denham_flipped": (BD.build, {"t": pu.Mesh.uniform(4, 4)}, "LGR-flipped", BD.initialize),
    "hypersensitive": (HS.build, {"t": pu.Mesh([0, 0.01, 0.5, 0.99, 1], [4, 6, 3, 5])}, "LGR", HS.initialize),
    "indexed": (bryson_denham_indexed, {"t": pu.Mesh.uniform(4, 4)}, "LGR", None),
    "lq_mixed_degrees": (lq, {"t": pu.Mesh([0, 0.3, 1], [2, 5])}, "LGR", None),
    "two_sets": (two_sets, {"t1": pu.Mesh.uniform(2, 3), "t2": pu.Mesh.uniform(3, 4)}, "LGR", None),
}


@pytest.mark.parametrize("case", sorted(CASES))
def test_templates_reproduce_the_fine_copy_estimate(case):
    build, meshes, scheme, init = CASES[case]
    m, res = solved(build, meshes, scheme, init)
    est = assert_same_estimate(m, build, res)
    assert max(e.max_error for e in est.values()) > 0  # something was measured
    assert_same_estimate(m, build, res, bounds="all")
    assert_same_estimate(m, build, res, bounds="none")


def test_path_violation_is_located_where_it_is_largest():
    m, res = solved(BD.build, {"t": pu.Mesh.uniform(4, 4)}, initialize=BD.initialize)
    est = estimate_errors(m, method="template", trajectories=res.trajectories)["t"]
    # x <= 1/9 is crossed between the nodes of the intervals holding t = 1/3 and 2/3
    assert np.isnan(est.path_where[0]) and np.isnan(est.path_where[3])
    g = fine_grid(pu.get_grid(m.t))
    for k in (1, 2):
        pts = g.support[k][g.collocated[k]]
        x = res.trajectory.evaluate("x", pts)
        assert est.path_where[k] == pytest.approx(pts[np.argmax(x)])  # span [0, 1]
        assert est.path_rows[k] == "x_max"
        assert est.path[k] == pytest.approx((x.max() - 1 / 9) / (1 + 1 / 9))
    # the path drives the error in those intervals: that is where a split goes
    loc = est.path_location
    assert np.isfinite(loc[1]) == (est.path[1] >= est.dynamics[1])


def test_path_points_find_the_violation_between_the_nodes():
    """With path_points the path error is the max of the polynomial's violation on a dense grid."""
    m, res = solved(BD.build, {"t": pu.Mesh.uniform(4, 4)}, initialize=BD.initialize)
    base = estimate_errors(m, method="template", trajectories=res.trajectories)["t"]
    dense = estimate_errors(m, method="template", trajectories=res.trajectories, path_points=200)["t"]
    g = pu.get_grid(m.t)
    for k in range(4):
        a, b = g.breaks[k], g.breaks[k + 1]
        tt = np.linspace(a, b, 2001)[1:-1]
        true = max(0.0, (res.trajectory.evaluate("x", tt).max() - 1 / 9) / (1 + 1 / 9))
        assert dense.path[k] >= base.path[k] - 1e-15  # a superset of the points
        assert dense.path[k] == pytest.approx(true, rel=1e-3, abs=1e-12)
    assert dense.path[1] > base.path[1]  # the N + 1 points miss the peak
    np.testing.assert_array_equal(dense.dynamics, base.dynamics)  # eq 34 is unchanged
    with pytest.raises(ValueError, match="path_points"):
        estimate_errors(m, method="template", trajectories=res.trajectories, path_points=-1)


def test_templates_are_reused_on_another_mesh():
    m1, r1 = solved(BD.build, {"t": pu.Mesh.uniform(4, 4)}, initialize=BD.initialize)
    templates = ConstraintTemplates(m1)
    m2, r2 = solved(BD.build, {"t": pu.Mesh([0, 0.3, 0.4, 1], [5, 3, 6])}, initialize=BD.initialize)
    reused = estimate_errors(m2, method="template", templates=templates, trajectories=r2.trajectories)["t"]
    copy = estimate_errors(m2, BD.build, method="copy", trajectories=r2.trajectories)["t"]
    for f in FIELDS:
        np.testing.assert_allclose(getattr(reused, f), getattr(copy, f), rtol=1e-9, atol=1e-14)


def _explicit_time():
    """x' = u with u <= 1 + t: the bound changes with t (cannot be templated)."""
    m = pyo.ConcreteModel()
    m.t = ContinuousSet(bounds=(0, 1))
    m.x = pyo.Var(m.t, initialize=0.0)
    m.u = pyo.Var(m.t, initialize=0.0, bounds=(-5, 5))
    m.dx = DerivativeVar(m.x, wrt=m.t)
    m.ode = pyo.Constraint(m.t, rule=lambda m, t: m.dx[t] == m.u[t] * pyo.exp(-t))
    m.x[0].fix(0.0)
    m.obj = pyo.Objective(expr=-m.x[1] + 0.01 * sum(m.u[t] ** 2 for t in m.t))
    return m


def test_explicit_time_dependence_is_detected_and_the_copy_used():
    m, res = solved(_explicit_time, {"t": pu.Mesh.uniform(2, 3)})
    with pytest.raises(NotCompilable, match="time"):
        ConstraintTemplates(m)
    with pytest.raises(NotCompilable):
        estimate_errors(m, _explicit_time, method="template")
    auto = estimate_errors(m, _explicit_time, method="auto")["t"]
    assert auto.method == "copy"


def _shared_then_explicit_time():
    """Two ODE rows sharing a named sub-expression per node, the second with exp(-t):
    the rows at a checked time are compared at once (one walk), and the explicit time
    is still found row by row."""
    m = pyo.ConcreteModel()
    m.t = ContinuousSet(bounds=(0, 1))
    m.x = pyo.Var(m.t, initialize=0.0)
    m.y = pyo.Var(m.t, initialize=0.0)
    m.u = pyo.Var(m.t, initialize=0.0, bounds=(-5, 5))
    m.dx = DerivativeVar(m.x, wrt=m.t)
    m.dy = DerivativeVar(m.y, wrt=m.t)
    m.f = pyo.Expression(m.t, rule=lambda m, t: pyo.sin(m.u[t]) + m.x[t] ** 2)
    m.ode_x = pyo.Constraint(m.t, rule=lambda m, t: m.dx[t] == m.f[t])
    m.ode_y = pyo.Constraint(m.t, rule=lambda m, t: m.dy[t] == m.f[t] * pyo.exp(-t))
    m.x[0].fix(0.0)
    m.y[0].fix(0.0)
    m.obj = pyo.Objective(expr=-m.y[1] + 0.01 * sum(m.u[t] ** 2 for t in m.t))
    return m


def test_explicit_time_is_found_among_rows_checked_at_once():
    m, _ = solved(_shared_then_explicit_time, {"t": pu.Mesh.uniform(3, 3)})
    with pytest.raises(NotCompilable, match="ode_y.*time dependence"):
        ConstraintTemplates(m)


def _skips_the_start():
    """A path constraint skipped at t = 0 only: it must be skipped at t = 0 only."""
    m = lq()
    m.floor = pyo.Constraint(m.t, rule=lambda m, t: pyo.Constraint.Skip if t == 0 else m.x[t] >= 0.2)
    return m


def test_rows_skipped_at_a_node_are_skipped_only_there():
    m, res = solved(_skips_the_start, {"t": pu.Mesh.uniform(3, 3)})
    tpl = ConstraintTemplates(m)
    times = np.array([0.0, 0.05, 0.5, 0.9])
    vals = tpl.evaluate(m, res.trajectories, "t", times)
    i = [r.component for r in vals.rows].index("floor")
    assert vals.exists[i].tolist() == [False, True, True, True]
    np.testing.assert_allclose(vals.body[i], res.trajectory.evaluate("x", times))
    assert_same_estimate(m, _skips_the_start, res)


def test_ode_residual_is_zero_at_the_collocation_points():
    """At the solved nodes the collocation equations hold: dX/dt - f = 0 (eq 29)."""
    m, res = solved(lq, {"t": pu.Mesh.uniform(2, 4)})
    tpl = ConstraintTemplates(m)
    colloc = pu.get_grid(m.t).collocation_times()
    vals = tpl.evaluate(m, res.trajectories, "t", colloc)
    (i,) = tpl.sets["t"].odes.values()
    assert np.abs(vals.residual(i)).max() < 1e-8
    mid = (colloc[:-1] + colloc[1:]) / 2  # and not between them
    assert np.abs(tpl.evaluate(m, res.trajectories, "t", mid).residual(i)).max() > 1e-6
