"""pyomo_ucav.indexing: index tuples, the time position, the key of a series."""

import pyomo.dae as dae
import pyomo.environ as pe
import pytest

from pyomo_ucav.indexing import component_key, join_time, key_of, rows_by_rest, split_time, time_position


def test_time_position_counts_every_dimension_before_the_set():
    """A 2-D set before t takes two places; a set that does not index the component has none."""
    m = pe.ConcreteModel()
    m.t = dae.ContinuousSet(bounds=(0, 1))
    m.s = dae.ContinuousSet(bounds=(0, 1))
    m.P = pe.Set(initialize=[(1, "a"), (2, "b")], dimen=2)
    m.V = pe.Set(initialize=["u", "v"])
    m.x = pe.Var(m.P, m.V, m.t)
    m.y = pe.Var(m.t)
    m.z = pe.Var(m.V)
    assert time_position(m.x, m.t) == 3 and time_position(m.y, m.t) == 0
    assert time_position(m.x, m.s) is None and time_position(m.z, m.t) is None
    assert time_position(m.x[1, "a", "u", 0], m.t) is None  # an item is not indexed


def test_split_and_join_are_inverse_and_rows_group_by_the_other_indices():
    for idx, loc in (((2, "a", 0.5), 2), ((0.25, "leader"), 0), (0.75, 0)):
        rest, t = split_time(idx, loc)
        assert isinstance(t, float) and join_time(rest, loc, t) == idx
    m = pe.ConcreteModel()
    m.t = dae.ContinuousSet(initialize=[0.0, 0.5, 1.0])
    m.V = pe.Set(initialize=["leader", "f1"])
    m.x = pe.Var(m.V, m.t)
    rows = rows_by_rest(m.x, m.t)
    assert sorted(rows) == [("f1",), ("leader",)]
    assert [t for t, _ in rows[("leader",)]] == [0.0, 0.5, 1.0]
    assert all(cd is m.x["leader", t] for t, cd in rows[("leader",)])
    assert component_key("b.x", ("leader",)) == "b.x[leader]" and component_key("y", ()) == "y"


def test_key_of_addresses_variables_as_pyomo_dae_users_write_them():
    """A Var indexed by time only, a slice with time open, or an item at any time give the
    trajectory key; the block path is dropped only when asked; no ContinuousSet is an error."""
    m = pe.ConcreteModel()
    m.phase = pe.Block([1])
    b = m.phase[1]
    b.V = pe.Set(initialize=["leader", "f1"])
    b.t = dae.ContinuousSet(bounds=(0, 1))
    b.x = pe.Var(b.V, b.t)
    b.y = pe.Var(b.t)
    b.z = pe.Var(b.V)
    assert key_of("anything") == "anything"
    assert key_of(b.y) == "phase[1].y" and key_of(b.y, local=True) == "y"
    assert key_of(b.x["f1", :]) == "phase[1].x[f1]"
    assert key_of(b.x["leader", 1], local=True) == "x[leader]"
    with pytest.raises(ValueError, match="indices besides time"):
        key_of(b.x)
    with pytest.raises(ValueError, match="0 ContinuousSets"):
        key_of(b.z["f1"])
