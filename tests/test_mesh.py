"""pyomo_ucav.mesh: the node grid a mesh places on a span (what the transformation writes)."""

import numpy as np
import pytest
from hypothesis import given, settings, strategies as st

from pyomo_ucav.mesh import Mesh


def test_column_maps_every_grid_time_to_its_position():
    g = Mesh([0.0, 0.3, 1.0], [3, 4]).grid(2.0, 12.0)
    assert len(g.column) == g.points.size
    assert all(g.points[g.column[float(t)]] == t for t in g.points)
    assert g.column is g.column  # built once


def test_locate_puts_a_break_in_the_interval_it_starts():
    g = Mesh([0.0, 0.3, 1.0], [3, 4]).grid(2.0, 12.0)  # breaks 2, 5, 12
    got = g.locate([2.0, 4.999, 5.0, 11.9, 12.0, 13.0, 1.0])
    assert list(got) == [0, 0, 1, 1, 1, 1, 0]  # the end (and beyond) in the last, before in the first


@settings(max_examples=50, deadline=None, derandomize=True)
@given(st.lists(st.floats(0.05, 1.0), min_size=1, max_size=6), st.floats(-50.0, 50.0), st.floats(0.1, 100.0))
def test_locate_finds_the_interval_of_every_support_point(widths, lower, span):
    """Every support time lies in its interval's closed span, and the grid's own breaks (snapped
    floats) are placed in the interval they start, which a fraction of the span may miss."""
    cuts = np.concatenate([[0.0], np.cumsum(widths)])
    mesh = Mesh(cuts / cuts[-1], [3] * len(widths))
    g = mesh.grid(lower, lower + span)
    for k, sup in enumerate(g.support):
        inner = g.locate(sup[:-1])  # all but the right end (that is the next interval's start)
        assert np.all(inner == k)
    assert list(g.locate(g.breaks[:-1])) == list(range(mesh.intervals))


@pytest.mark.parametrize("degrees", [[3, 5], [2, 2, 6], [7]])
def test_quadrature_is_exact_to_degree_2n_minus_2(degrees):
    """Composite LGR quadrature (eq 33): exact for polynomials of degree 2 min(N_k) - 2."""
    n = len(degrees)
    g = Mesh(np.linspace(0.0, 1.0, n + 1), degrees).grid(-1.5, 2.5)
    t, w = g.quadrature()
    assert 2.0 * g.half_widths.sum() == pytest.approx(g.upper - g.lower)
    for m in range(2 * min(degrees) - 1):
        exact = (g.upper ** (m + 1) - g.lower ** (m + 1)) / (m + 1)
        assert w @ t**m == pytest.approx(exact, rel=1e-12, abs=1e-12)


def test_lgr_leaves_only_the_span_end_without_collocation():
    g = Mesh([0.0, 0.5, 1.0], [3, 3]).grid(0.0, 10.0)
    assert g.non_collocated == [10.0]
    assert g.collocation_times().size == 6 and g.points.size == 7


def test_support_index_reads_each_interval_out_of_the_points():
    """``points[support_index[k]]`` is interval k's support, exactly; its collocated subset
    and the non-collocated end partition the grid's times."""
    g = Mesh([0.0, 0.2, 0.7, 1.0], [3, 5, 2]).grid(-1.0, 4.0)
    for k in range(3):
        np.testing.assert_array_equal(g.points[g.support_index[k]], g.support[k])
        assert g.support_index[k].dtype.kind == "i"
    coll = np.concatenate([g.support_index[k][g.collocated[k]] for k in range(3)])
    assert sorted(coll.tolist() + [len(g.points) - 1]) == list(range(len(g.points)))
