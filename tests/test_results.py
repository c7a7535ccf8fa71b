"""pyomo_ucav.results: a set's trajectory and its polynomials (eqs 26-27)."""

import numpy as np

from pyomo_ucav.mesh import Mesh
from pyomo_ucav.indexing import component_key
from pyomo_ucav.results import Trajectory


def _trajectory(state_poly, control_poly):
    g = Mesh([0.0, 0.4, 1.0], [3, 5]).grid(1.0, 3.0)
    values = {"x": np.polyval(state_poly, g.points), "u": np.polyval(control_poly, g.points)}
    return g, Trajectory("t", g, g.points, values, {"x"})


def test_polynomials_are_exact_to_their_degree_between_the_nodes():
    """A state is the degree-N_k polynomial through N_k + 1 support points (eq 26), a control
    the degree-(N_k - 1) one through the N_k collocation points (eq 27): both reproduce a
    polynomial of that degree anywhere in the interval."""
    rng = np.random.default_rng(3)
    state, control = rng.normal(size=4), rng.normal(size=3)  # degrees 3 = min N_k, 2 = min N_k - 1
    g, tr = _trajectory(state, control)
    t = np.linspace(1.0, 3.0, 97)
    np.testing.assert_allclose(tr.evaluate("x", t), np.polyval(state, t), rtol=1e-11, atol=1e-11)
    inside = t < 3.0  # the control's last interval ends at the non-collocated t_f: extrapolated
    np.testing.assert_allclose(tr.evaluate("u", t[inside]), np.polyval(control, t[inside]), rtol=1e-10, atol=1e-10)
    # a state of too high a degree for the first interval (N = 3) is not reproduced there
    high = rng.normal(size=6)
    _, tr_high = _trajectory(high, control)
    first = t[t < 1.8]
    assert np.abs(tr_high.evaluate("x", first) - np.polyval(high, first)).max() > 1e-6


def test_values_at_the_nodes_are_the_nodes_values():
    g, tr = _trajectory([1.0, -2.0, 0.5], [0.3, 1.0])
    np.testing.assert_allclose(tr.evaluate("x", g.points), tr["x"], rtol=1e-14, atol=1e-15)
    assert tr.column is g.column  # the grid's map, not a copy


def test_component_key_names_the_other_indices():
    assert component_key("x", ()) == "x"
    assert component_key("x", ("leader", 2)) == "x[leader,2]"
