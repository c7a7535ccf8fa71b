"""How a time-indexed Pyomo component is addressed: one home for index handling.

A pyomo.dae variable ``b.x[v, t]`` is a family of series, one per value of its
other indices (``rest``), each over the ContinuousSet ``t``. The engine reads
and writes it by:

* :func:`time_position` -- where the set sits in the flattened index tuple;
* :func:`split_time` / :func:`join_time` -- ``(rest, t)`` of an index and back;
* :func:`time_items` -- ``(rest, t, data)`` of every data of a component;
* :func:`rows_by_rest` -- ``{rest: [(t, data), ...]}`` of a component;
* :func:`component_key` -- the key of one series (``'b.x[v]'``), the keys of a
  :class:`~pyomo_ucav.results.Trajectory`;
* :func:`key_of` -- that key from what a pyomo.dae user writes: a Var indexed by
  time only, a slice with time open (``b.x['leader', :]``), or an item at any
  time.

Positions in a :class:`~pyomo_ucav.mesh.Grid` (times to columns) are the grid's
own (:attr:`~pyomo_ucav.mesh.Grid.column`, :meth:`~pyomo_ucav.mesh.Grid.locate`,
:attr:`~pyomo_ucav.mesh.Grid.support_index`); this module only knows Pyomo's
indices. Sets are compared by identity: equal sets compare equal in Pyomo.
"""

from __future__ import annotations

from pyomo.core import Var
from pyomo.core.base.indexed_component_slice import IndexedComponent_slice
from pyomo.dae import ContinuousSet

__all__ = [
    "index_tuple",
    "index_subsets",
    "flat_subsets",
    "time_position",
    "split_time",
    "join_time",
    "time_items",
    "rows_by_rest",
    "component_key",
    "key_of",
]


def index_tuple(idx) -> tuple:
    """A component index as a tuple (Pyomo gives a scalar for one-dimensional indices)."""
    return idx if isinstance(idx, tuple) else (idx,)


def index_subsets(component) -> list:
    """The sets of ``component``'s index, in order (one set for a one-dimensional index)."""
    index = component.index_set()
    return list(index.subsets()) if index.dimen != 1 else [index]


def flat_subsets(component) -> list:
    """The index sets of ``component``, one entry per position of its flattened index tuple
    (a two-dimensional set takes two)."""
    out = []
    for st in index_subsets(component):
        out.extend([st] * (st.dimen if isinstance(st.dimen, int) else 1))
    return out


def time_position(component, ds):
    """Position of ``ds`` in the flattened index tuple of ``component``, or None.

    Counts the dimension of every set before it (a 2-D set before ``t`` takes
    two places).
    """
    if not component.is_indexed():
        return None
    pos = 0
    for st in index_subsets(component):
        if st is ds:
            return pos
        pos += st.dimen if isinstance(st.dimen, int) else 1
    return None


def split_time(idx, loc):
    """``(rest, t)`` of an index tuple, ``t`` at position ``loc``."""
    idx = index_tuple(idx)
    return idx[:loc] + idx[loc + 1 :], float(idx[loc])


def join_time(rest, loc, t):
    """The component index of ``rest`` with time ``t`` inserted at ``loc`` (inverse of
    :func:`split_time`)."""
    idx = rest[:loc] + (t,) + rest[loc:]
    return idx[0] if len(idx) == 1 else idx


def time_items(component, loc):
    """``(rest, t, data)`` of every data of ``component``, its time at position ``loc``
    (:func:`split_time`); a component indexed by the set alone has its time as its index,
    read without building index tuples (issue 9: per solve, every trajectory and row)."""
    if component.dim() == 1:
        return (((), float(idx), cd) for idx, cd in component.items())
    return ((*split_time(idx, loc), cd) for idx, cd in component.items())


def rows_by_rest(component, ds, loc=None) -> dict:
    """``{rest: [(t, data), ...]}`` of a component indexed by ``ds``."""
    loc = time_position(component, ds) if loc is None else loc
    rows: dict = {}
    for rest, t, cd in time_items(component, loc):
        rows.setdefault(rest, []).append((t, cd))
    return rows


def component_key(name: str, rest: tuple) -> str:
    """The trajectory key of a variable ``name`` with its non-time indices ``rest``: ``'x[2,a]'``."""
    return name if not rest else "%s[%s]" % (name, ",".join(str(r) for r in rest))


def key_of(item, local: bool = False) -> str:
    """The trajectory key of ``item``: a key (``str``) is itself; a Pyomo variable is
    addressed as pyomo.dae's users write it, the time index left open or at any time:

    * a Var indexed by its ContinuousSet only: ``b.y``;
    * a slice with the time position open: ``b.x['leader', :]``;
    * one of its items, at any time: ``b.x['leader', 0]``.

    The key is the variable's name with its other indices (:func:`component_key`);
    ``local`` drops the block path (``'x[leader]'`` instead of ``'phase[1].x[leader]'``:
    the keys of a :class:`~pyomo_ucav.mission.MissionTrajectory`). A variable indexed by
    no ContinuousSet, or by two, has no key: ValueError.
    """
    if isinstance(item, str):
        return item
    if isinstance(item, IndexedComponent_slice):
        item = next(iter(item), None)
        if item is None:
            raise ValueError("the slice matches no variable")
    comp = item.parent_component() if hasattr(item, "parent_component") else item
    if not isinstance(comp, Var):
        raise ValueError("a trajectory key is a str or a Pyomo Var, slice or VarData, got %r" % (item,))
    sets = [i for i, st in enumerate(flat_subsets(comp)) if isinstance(st, ContinuousSet)]
    if len(sets) != 1:
        raise ValueError(
            "%s is indexed by %d ContinuousSets; a trajectory key needs exactly one" % (comp.name, len(sets))
        )
    name = comp.local_name if local else comp.name
    if item is comp:
        if comp.index_set().dimen != 1:
            raise ValueError(
                "%s has indices besides time: address one series, e.g. %s[..., :] or an item of it" % (name, name)
            )
        return name
    idx = index_tuple(item.index())
    return component_key(name, idx[: sets[0]] + idx[sets[0] + 1 :])
