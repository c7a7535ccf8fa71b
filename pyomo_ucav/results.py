"""Plain result objects (numbers, arrays, meshes; no Pyomo objects inside).

:class:`Trajectory` holds every variable indexed by one LGR-discretised
ContinuousSet as arrays on its node grid and evaluates the interpolating
polynomials at any time (eqs 26-27): a state through its ``N_k + 1`` support
values, every other variable (controls, algebraic variables) through its
``N_k`` collocation values.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from pyomo.core import Var
from pyomo.dae import ContinuousSet

from pyomo.common.collections import ComponentSet
from pyomo.core import Constraint
from pyomo.core.expr.visitor import identify_variables
from pyomo.dae import DerivativeVar

from .mesh import Grid
from .quadrature import interpolation_derivative_matrix, interpolation_matrix
from .indexing import component_key, index_tuple, key_of, rows_by_rest, time_items, time_position
from .transformation import GRID_KEY, derivative_vars, get_grid, lgr_sets

__all__ = ["SolveResult", "Trajectory", "SolverUnavailable", "extract_trajectories", "scalar_values", "key_of"]


class SolverUnavailable(RuntimeError):
    """The requested solver is not installed; the message says how to install it."""


@dataclass
class Trajectory:
    """Values of the variables indexed by one ContinuousSet, and their polynomials.

    Attributes
    ----------
    set_name : name of the ContinuousSet.
    grid : the :class:`Grid` (mesh, scheme, node times).
    time : all node times (``grid.points``).
    values : ``{key: array over time}``; key is the variable name, with the
        other indices in brackets for multi-indexed variables (``'x[2]'``).
        A non-state variable (control, algebraic) has no polynomial value at
        the non-collocated point; there ``values`` holds the extrapolation of
        its interval's polynomial (the raw NLP value, which only the user's
        constraints at that time tie down, stays on the Pyomo model).
    states : keys of differential states (those with a DerivativeVar).
    """

    set_name: str
    grid: Grid
    time: np.ndarray
    values: dict
    states: set = field(default_factory=set)

    def __getitem__(self, key) -> np.ndarray:
        """The node values of ``key`` (a key or a Pyomo variable: :func:`key_of`)."""
        return self.values[key_of(key)]

    @property
    def column(self) -> dict:
        """``{time: its position in time}`` (the grid's map when ``time`` is its points)."""
        if self.time is self.grid.points:
            return self.grid.column
        cached = self.__dict__.get("_column")
        if cached is None:
            cached = self.__dict__["_column"] = {float(p): i for i, p in enumerate(self.time)}
        return cached

    def keys(self):
        return self.values.keys()

    def support_positions(self, k: int) -> np.ndarray:
        """Positions in :attr:`time` of interval ``k``'s support times (the grid's
        :attr:`~pyomo_ucav.mesh.Grid.support_index` when ``time`` is its points)."""
        if self.time is self.grid.points:
            return self.grid.support_index[k]
        column = self.column
        return np.array([column[float(p)] for p in self.grid.support[k]], dtype=np.intp)

    def evaluate(self, key, t) -> np.ndarray:
        """The interpolating polynomial of ``key`` (a key or a Pyomo variable:
        :func:`key_of`) at times ``t`` (eq 26/27)."""
        return self.sample([key], t)[:, 0]

    def sample(self, keys, t) -> np.ndarray:
        """``(len(t), len(keys))``: the polynomials of ``keys`` at times ``t`` (eqs 26-27),
        one interpolation matrix per interval for all states and one for all others. A
        time outside the span extrapolates the first or last interval."""
        keys = [key_of(k) for k in keys]
        t = np.atleast_1d(np.asarray(t, dtype=float))
        g = self.grid
        k_of = g.locate(t)
        is_state = np.array([k in self.states for k in keys], dtype=bool)
        vals = np.array([self.values[k] for k in keys], dtype=float).reshape(len(keys), -1)
        out = np.empty((t.size, len(keys)))
        for k in np.unique(k_of):
            sel = k_of == k
            a, b = g.breaks[k], g.breaks[k + 1]
            s = 2.0 * (t[sel] - a) / (b - a) - 1.0
            pos, tau, ci = self.support_positions(k), g.tau[k], g.collocated[k]
            for state, cols in ((True, np.flatnonzero(is_state)), (False, np.flatnonzero(~is_state))):
                if cols.size == 0:
                    continue
                at, nodes = (pos, tau) if state else (pos[ci], tau[ci])
                y = vals[np.ix_(cols, at)]
                out[np.ix_(np.flatnonzero(sel), cols)] = interpolation_matrix(nodes, s) @ y.T
        return out

    def __call__(self, t) -> dict:
        """All variables at times ``t``: ``{key: array}``."""
        return {k: self.evaluate(k, t) for k in self.values}


@dataclass
class SolveResult:
    """Outcome of :func:`pyomo_ucav.solve`.

    Attributes
    ----------
    status : 'optimal', 'acceptable', 'infeasible', 'max_iterations',
        'max_time', 'unbounded', 'interrupted', 'restoration_failed',
        'step_too_small', 'error', ...
    ok : True only for 'optimal'.
    message : the solver's own termination message.
    solver : solver name.
    objective : value of the active objective at the returned point.
    iterations : IPOPT iterations (None when the solver does not report them).
    wall_time : seconds spent in the solve call.
    n_variables, n_constraints : NLP size.
    trajectories : ``{set name: Trajectory}`` for every LGR-discretised set.
    scalars : ``{name: value}`` of every scalar Var (e.g. a free final time).
    costates : ``{set name: {state key: (times, costate)}}`` at the
        collocation times (and t_f for 'LGR'), from the collocation
        multipliers (:func:`pyomo_ucav.costate.estimate_costates`).
    timings : seconds by stage: ``nlp_setup`` (NL writing and PyNumero's ASL
        set-up), ``ipopt`` (the solve, evaluations included), ``evaluations``
        (IPOPT's calls for functions and derivatives), ``post`` (trajectories,
        costates); ``solver`` for the whole solver call.
    """

    status: str
    message: str
    solver: str
    objective: float
    iterations: int | None
    wall_time: float
    n_variables: int | None
    n_constraints: int | None
    trajectories: dict = field(default_factory=dict)
    costates: dict = field(default_factory=dict)
    scalars: dict = field(default_factory=dict)
    timings: dict = field(default_factory=dict)

    @property
    def ok(self) -> bool:
        return self.status == "optimal"

    @property
    def trajectory(self) -> "Trajectory":
        """The single trajectory of a one-phase model."""
        if len(self.trajectories) != 1:
            raise KeyError("model has %d trajectories: use .trajectories[name]" % len(self.trajectories))
        return next(iter(self.trajectories.values()))

    def __str__(self) -> str:
        return "SolveResult(status=%s, objective=%.10g, iterations=%s, wall=%.3fs, nlp=%sx%s)" % (
            self.status,
            self.objective,
            self.iterations,
            self.wall_time,
            self.n_variables,
            self.n_constraints,
        )


def scalar_values(model) -> dict:
    """``{name: value}`` of every non-indexed Var of ``model``."""
    return {v.name: v.value for v in model.component_objects(Var, descend_into=True) if not v.is_indexed()}


def extract_trajectories(model) -> dict:
    """``{set name: Trajectory}`` for every set discretised by ``pyomo_ucav.lgr``."""
    out = {}
    for ds in model.component_objects(ContinuousSet, descend_into=True):
        info = ds.get_discretization_info()
        if GRID_KEY not in info:
            continue
        grid = info[GRID_KEY]
        times = grid.points
        values = {}
        for var in model.component_objects(Var, descend_into=True):
            for key, series in _series(var, ds, times).items():
                values[key] = series
        traj = Trajectory(ds.name, grid, times, values, state_keys(model, ds))
        _extrapolate_noncollocated(traj)
        out[ds.name] = traj
    return out


def _extrapolate_noncollocated(traj: Trajectory) -> None:
    """Replace non-state values at non-collocated times by their polynomial."""
    loose = traj.grid.non_collocated
    if not loose:
        return
    where = [int(np.flatnonzero(traj.time == t)[0]) for t in loose]
    others = np.ones(traj.time.size, dtype=bool)
    others[where] = False
    for key, vals in traj.values.items():
        if key not in traj.states and np.all(np.isfinite(vals[others])):
            vals[where] = traj.evaluate(key, loose)


def _series(var, ds, times) -> dict:
    """``{key: array over times}`` for a Var indexed by ``ds`` (and possibly more)."""
    loc = time_position(var, ds)
    if loc is None:
        return {}
    rows: dict = {}
    for rest, t, vd in time_items(var, loc):
        rows.setdefault(rest, {})[t] = vd.value
    out = {}
    for rest, d in rows.items():
        out[component_key(var.name, rest)] = np.array(
            [np.nan if d.get(float(t)) is None else d[float(t)] for t in times], dtype=float
        )
    return out


# -- reading a solved model back (post-solve; was in transformation) ---------------------
def state_keys(model, ds) -> set:
    """Trajectory keys (see :mod:`pyomo_ucav.results`) of the states differentiated wrt ``ds``."""
    keys: set = set()
    for d in derivative_vars(model, ds):
        state = d.get_state_var()
        keys.update(component_key(state.name, rest) for rest in rows_by_rest(state, ds))
    return keys


def fill_noncollocated(model, trajectories, used=None) -> int:
    """Give the variables left out of the NLP at non-collocated times their polynomial value.

    After a solve, a control (or derivative) at ``t_f`` (``'LGR'``) that no
    active constraint uses keeps a stale value; it is set to its interval's
    polynomial extrapolated there (a derivative: the derivative of its state
    polynomial), so that reading ``m.u[t_f].value`` gives the reported value.
    Variables the NLP did use keep the solver's value.

    ``used``: the variables of the NLP (``PyomoNLP.get_pyomo_variables()``, as
    :func:`pyomo_ucav.solve` passes them); without it they are found by
    walking the active constraints that are not indexed by an LGR set or sit
    at a non-collocated time. Returns how many were set.
    """
    sets = [ds for ds in lgr_sets(model) if get_grid(ds).non_collocated]
    if not sets:
        return 0
    if used is None:
        used = _used_at_loose_times(model, sets)
    elif not isinstance(used, ComponentSet):
        used = ComponentSet(used)
    count = 0
    for ds in sets:
        grid, traj = get_grid(ds), trajectories.get(ds.name)
        loose = set(grid.non_collocated)
        if traj is None:
            continue
        for var in model.component_objects(Var, descend_into=True):
            loc = time_position(var, ds)
            if loc is None:
                continue
            state_of = var.get_state_var() if isinstance(var, DerivativeVar) else None
            for idx, vd in var.items():
                it = index_tuple(idx)
                t = it[loc]
                if t not in loose or vd.fixed or vd in used:
                    continue
                rest = it[:loc] + it[loc + 1 :]
                if state_of is not None:
                    key = component_key(state_of.name, rest)
                    k = int(grid.locate(t))
                    ys = traj.values[key][traj.support_positions(k)]
                    s = 2.0 * (t - grid.breaks[k]) / (grid.breaks[k + 1] - grid.breaks[k]) - 1.0
                    val = float(interpolation_derivative_matrix(grid.tau[k], [s])[0] @ ys / grid.half_widths[k])
                else:
                    key = component_key(var.name, rest)
                    if key in traj.states:
                        continue
                    val = float(traj.evaluate(key, [t])[0])
                if np.isfinite(val):
                    vd.set_value(val, skip_validation=True)
                    count += 1
    return count


def _used_at_loose_times(model, sets) -> ComponentSet:
    """Variables of the active constraints that could hold a variable at a
    non-collocated time: those not indexed by an LGR set, and those at such a time."""
    loose = {id(ds): set(get_grid(ds).non_collocated) for ds in lgr_sets(model)}
    lgr = lgr_sets(model)
    used = ComponentSet()
    for con in model.component_objects(Constraint, active=True, descend_into=True):
        hits = [(ds, time_position(con, ds)) for ds in lgr]
        hits = [(ds, loc) for ds, loc in hits if loc is not None]
        for idx, cd in con.items():
            if not cd.active:
                continue
            it = index_tuple(idx)
            if hits and not any(it[loc] in loose[id(ds)] for ds, loc in hits):
                continue
            used.update(identify_variables(cd.body, include_fixed=False))
    return used
