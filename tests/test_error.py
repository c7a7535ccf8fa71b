"""pyomo_ucav.error: the per-interval error estimate of a solved mesh (eqs 34-35).

Against the true error of a smooth LQ problem x' = a x + u (its optimum from the
Hamiltonian system, tests/hp_problems.py), its blind spot (polynomial dynamics), its
independence of how the ODE row is scaled, the numeric and symbolic row evaluations,
Bryson-Denham's path violation between the nodes (x <= 1/9, algorithms.md §3.4), and
the flipped scheme.
"""

import numpy as np
import pyomo.environ as pyo
import pytest
from scipy.linalg import expm

import pyomo_ucav as pu
import pyomo_ucav.error as error_mod
from pyomo_ucav.error import estimate_errors

from .conftest import requires_cyipopt
from .hp_problems import benchmark, discretised, lq, solved

pytestmark = requires_cyipopt

BD = benchmark("bryson_denham")


def test_error_estimate_follows_the_true_error():
    """On x' = a x + u the integrated estimate tracks the true state error.

    Measured: estimate / true = 0.28 (2 x 4 points) and 0.27 (3 x 5): the local
    estimate sees the defect, not its propagation through the costate.
    """
    T, c, a = 2.0, 2.0, 1.0
    M = np.array([[a, -1.0], [-1.0, -a]])
    phi = expm(M * T)
    lam0 = (c * phi[0, 0] - phi[1, 0]) / (phi[1, 1] - c * phi[0, 1])
    s = np.linspace(0, 1, 201)
    x_star = np.array([(expm(M * T * si) @ [1.0, lam0])[0] for si in s])
    for mesh in (pu.Mesh.uniform(2, 4), pu.Mesh.uniform(3, 5)):
        m, res = solved(lq, mesh, tol=1e-12)
        est = estimate_errors(m, lq)["t"]
        true = np.abs(res.trajectory.evaluate("x", s) - x_star).max() / (1 + np.abs(x_star).max())
        assert true / 10 < est.integrated.max() < true, (est.integrated.max(), true)
        assert est.defect.max() > est.integrated.max()


def test_error_is_zero_when_the_dynamics_are_polynomial():
    """x' = u: the state derivative and the control polynomial have the same degree.

    A known blind spot of residual-based estimates: the defect vanishes identically.
    """
    m, _ = solved(lambda: lq(a=0.0), pu.Mesh.uniform(2, 3))
    est = estimate_errors(m, lambda: lq(a=0.0))["t"]
    assert est.max_error < 1e-13


def test_error_uses_the_constraint_as_written():
    """Scaling the ODE row (2 x' == 2 f) leaves the errors unchanged: r = body / coefficient."""

    def scaled():
        m = lq()
        m.ode.deactivate()
        m.ode2 = pyo.Constraint(m.t, rule=lambda m, t: 2 * m.dxdt[t] == 2 * 2.0 * (m.x[t] + m.u[t]))
        return m

    m1, _ = solved(lq, pu.Mesh.uniform(2, 4), tol=1e-12)
    m2, _ = solved(scaled, pu.Mesh.uniform(2, 4), tol=1e-12)
    e1, e2 = estimate_errors(m1, lq)["t"], estimate_errors(m2, scaled)["t"]
    assert e1.integrated.max() > 1e-8
    np.testing.assert_allclose(e2.integrated, e1.integrated, rtol=1e-5)
    np.testing.assert_allclose(e2.defect, e1.defect, rtol=1e-5)


def test_numeric_and_symbolic_evaluation_agree(monkeypatch):
    m, _ = solved(BD.build, pu.Mesh.uniform(4, 4), BD.initialize)
    numeric = estimate_errors(m, BD.build)["t"]

    def unavailable(*args):
        raise RuntimeError("no ASL")

    monkeypatch.setattr(error_mod, "_rows_numeric", unavailable)
    symbolic = estimate_errors(m, BD.build)["t"]
    for field in ("integrated", "defect", "path", "curvature_ratio"):
        np.testing.assert_allclose(
            getattr(symbolic, field), getattr(numeric, field), rtol=1e-8, atol=1e-15, err_msg=field
        )


def test_bryson_denham_path_violation_where_the_corners_are():
    m, _ = solved(BD.build, pu.Mesh.uniform(4, 4), BD.initialize)
    est = estimate_errors(m, BD.build)["t"]
    # x <= 1/9 holds at the nodes but the state polynomial crosses it between them
    # in the intervals holding the junctions t = 1/3 and 2/3
    assert est.path[1] > 1e-5 and est.path[2] > 1e-5
    assert est.path[0] == 0.0 and est.path[3] == 0.0
    assert est.worst_state[1] in ("x", "v")
    with pytest.raises(ValueError, match="measure"):
        estimate_errors(m, BD.build, measure="max")


def test_flipped_scheme_error_estimate():
    mesh = pu.Mesh.uniform(2, 4)
    m = discretised(lq, mesh, scheme="LGR-flipped")
    assert pu.solve(m, options={"tol": 1e-12}).ok
    e_flip = estimate_errors(m, lq)["t"]
    m2, _ = solved(lq, mesh, tol=1e-12)
    e_lgr = estimate_errors(m2, lq)["t"]
    # both orientations discretise to the same accuracy order
    assert 0.1 < e_flip.integrated.max() / e_lgr.integrated.max() < 10
