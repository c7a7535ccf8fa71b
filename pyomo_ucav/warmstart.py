"""Warm starts across meshes: move a solution onto a freshly discretised model.

pyomo.dae cannot re-discretise a set, so every hp mesh is a new model (design
rule "never refine in place"). :func:`load_trajectories` fills that model from
a previous solution:

* primal values: every Var indexed by an LGR set is given the previous
  interpolating polynomials (eqs 26-27) at the new node times -- a state
  through its ``N_k + 1`` support values, every other variable through its
  ``N_k`` collocation values (extrapolated to a non-collocated end, as
  :class:`~pyomo_ucav.results.Trajectory` does); keys match by name
  (``'x'``, ``'x[2]'``);
* Vars not indexed by an LGR set (a free final time ``tf``, parameters) are
  copied by name from the previous model;
* multipliers (optional) for IPOPT's warm start. A multiplier of a constraint
  enforced at collocation point ``t_i`` approximates a density times the
  composite quadrature weight ``W_i = w_i h_k / 2`` (the LGR weights of eq 33),
  as the costate mapping of Garg et al. (2010) shows for the defect rows
  (``../shared/reference/algorithms.md`` §2.1). Densities ``dual / W`` are
  interpolated through the collocation values of each old interval and
  multiplied by the new weights. The collocation rows ``<d>_disc_eq`` carry the
  factor ``h_k / 2`` themselves, so their density is ``dual / w_i``.
  Equality rows (smooth costate-like densities) use the collocation
  polynomials; inequality rows and bound multipliers use piecewise-linear
  interpolation, which keeps their sign. Multipliers at non-collocated times
  and of constraints not indexed by a set are copied by name (and time).

Sources: a :class:`~pyomo_ucav.results.SolveResult`, its ``trajectories`` dict,
a single :class:`~pyomo_ucav.results.Trajectory`, or a solved model.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass

import numpy as np
from pyomo.common.collections import ComponentSet
from pyomo.core import Block, Constraint, Suffix, Var
from pyomo.dae import ContinuousSet
from scipy import sparse

from .indexing import component_key, index_subsets, rows_by_rest, time_position
from .mesh import Grid
from .quadrature import interpolation_derivative_matrix, interpolation_matrix
from .results import SolveResult, Trajectory, extract_trajectories
from .transformation import collocation_rows, derivative_vars, get_grid, lgr_sets

logger = logging.getLogger("pyomo_ucav")

__all__ = [
    "load_trajectories",
    "WarmStartReport",
    "interpolation_operator",
    "MULTIPLIER_SUFFIXES",
]

#: suffixes that :func:`pyomo_ucav.solve` reads with ``warm_start=True``
MULTIPLIER_SUFFIXES = ("dual", "ipopt_zL_out", "ipopt_zU_out")


@dataclass
class WarmStartReport:
    """What :func:`load_trajectories` loaded (counts of component data)."""

    values: int = 0
    scalars: int = 0
    missing: int = 0
    duals: int = 0
    bound_multipliers: int = 0


# -- interpolation operators ----------------------------------------------------------
def interpolation_operator(grid: Grid, times, kind: str = "state") -> sparse.csr_matrix:
    """Sparse ``(len(times), len(grid.points))`` matrix evaluating the polynomials.

    ``kind``: ``'state'`` (through the ``N_k + 1`` support values, eq 26),
    ``'control'`` (through the ``N_k`` collocation values, eq 27) or
    ``'derivative'`` (d/dt of the state polynomial in set units, eq 28).
    Times outside the span are clamped to it.
    """
    times = np.clip(np.atleast_1d(np.asarray(times, dtype=float)), grid.lower, grid.upper)
    k_of = grid.locate(times)
    rows, cols, vals = [], [], []
    memo = {}  # intervals of one degree at the same reference points share a matrix
    for k in np.unique(k_of):
        sel = np.flatnonzero(k_of == k)
        a, b = grid.breaks[k], grid.breaks[k + 1]
        s = 2.0 * (times[sel] - a) / (b - a) - 1.0
        pick = slice(None) if kind in ("state", "derivative") else grid.collocated[k]
        tau = grid.tau[k][pick]
        key = (tau.tobytes(), np.round(s, 13).tobytes())
        if key not in memo:
            memo[key] = (
                interpolation_derivative_matrix(tau, s) if kind == "derivative" else interpolation_matrix(tau, s)
            )
        mat = memo[key] * (2.0 / (b - a)) if kind == "derivative" else memo[key]
        idx = grid.support_index[k][pick]
        rows.append(np.repeat(sel, len(idx)))
        cols.append(np.tile(idx, len(sel)))
        vals.append(mat.ravel())
    shape = (len(times), len(grid.points))
    if not rows:
        return sparse.csr_matrix(shape)
    return sparse.csr_matrix((np.concatenate(vals), (np.concatenate(rows), np.concatenate(cols))), shape=shape)


def _weights(grid: Grid, composite: bool) -> np.ndarray:
    """Weight ``w_i h_k/2`` (composite) or ``w_i`` at each grid point, else NaN."""
    out = np.full(len(grid.points), np.nan)
    column = grid.column
    for k in range(grid.mesh.intervals):
        scale = grid.half_widths[k] if composite else 1.0
        for j, w in zip(grid.collocated[k], grid.weights[k]):
            out[column[float(grid.support[k][j])]] = float(w) * scale
    return out


class _SetMap:
    """Everything needed to move series from an old grid to a new one (one set)."""

    def __init__(self, old: Grid, new: Grid):
        self.old, self.new = old, new
        self.column = new.column
        self.old_column = old.column
        self.state = interpolation_operator(old, new.points, "state")
        self.control = interpolation_operator(old, new.points, "control")
        self.weights = {c: (_weights(old, c), _weights(new, c)) for c in (True, False)}
        self.old_colloc = ~np.isnan(self.weights[True][0])

    def move(self, series: np.ndarray, is_state: bool) -> np.ndarray:
        """``series`` over the old points -> values over the new points."""
        if is_state:
            return self.state @ series
        return self.control @ np.where(self.old_colloc, np.nan_to_num(series), 0.0)

    def move_multipliers(self, old_vals: np.ndarray, composite: bool, linear: bool) -> np.ndarray:
        """Multipliers over the old points -> new points, as quadrature densities.

        ``linear``: piecewise-linear instead of polynomial interpolation of the
        density; it keeps the sign, as inequality and bound multipliers need,
        and does not spread an isolated spike (a multiplier atom at a junction
        of a state constraint) over the whole interval.
        """
        w_old, w_new = self.weights[composite]
        out = np.full(len(self.new.points), np.nan)
        if np.all(np.isfinite(old_vals[self.old_colloc])):
            dens = np.where(self.old_colloc, old_vals / np.where(self.old_colloc, w_old, 1.0), 0.0)
            if linear:
                t_old = self.old.points[self.old_colloc]
                out = np.interp(self.new.points, t_old, dens[self.old_colloc]) * w_new
            else:
                out = (self.control @ dens) * w_new  # NaN where not collocated
        for t, i in self.column.items():  # the rest: same time, same value
            j = self.old_column.get(t)
            if np.isnan(out[i]) and j is not None and np.isfinite(old_vals[j]):
                out[i] = old_vals[j]
        return out


def _series(items, lookup, column, n) -> np.ndarray:
    """Array over a grid's points from ``[(t, data)]`` and ``lookup(data)``."""
    out = np.full(n, np.nan)
    for t, cd in items:
        v = lookup(cd)
        if v is not None:
            out[column[t]] = v
    return out


# -- sources and assignment -------------------------------------------------------------
def _as_trajectories(source):
    """``({set name: Trajectory}, previous model or None)`` from any accepted source."""
    if isinstance(source, SolveResult):
        return source.trajectories, None
    if isinstance(source, Trajectory):
        return {source.set_name: source}, None
    if isinstance(source, dict):
        return source, None
    if isinstance(source, Block):
        return extract_trajectories(source), source
    raise TypeError(
        "load_trajectories: source must be a SolveResult, a Trajectory, a "
        "dict of them or a solved model, got %r" % (type(source).__name__,)
    )


def _assign(vd, val, clip=True) -> bool:
    """Set ``vd`` to ``val`` (clipped into its bounds); fixed or non-finite: no."""
    if vd.fixed or not np.isfinite(val):
        return False
    if clip:
        if vd.lb is not None:
            val = max(val, vd.lb)
        if vd.ub is not None:
            val = min(val, vd.ub)
    vd.set_value(float(val), skip_validation=True)
    return True


# -- primal values ------------------------------------------------------------------
def _load_indexed(model, ds, traj, smap, report, clip):
    """Interpolate every Var indexed by ``ds`` from ``traj`` at the new node times."""
    for var in model.component_objects(Var, descend_into=True):
        loc = time_position(var, ds)
        if loc is None:
            continue
        for rest, items in rows_by_rest(var, ds, loc).items():
            key = component_key(var.name, rest)
            if key not in traj.values:
                report.missing += len(items)
                continue
            vals = smap.move(traj.values[key], key in traj.states)
            report.values += sum(_assign(vd, vals[smap.column[t]], clip) for t, vd in items)


def _load_scalars(model, previous, report):
    """Copy every Var not indexed by an LGR set from ``previous`` by name."""
    sets = lgr_sets(model)
    for var in model.component_objects(Var, descend_into=True):
        if any(time_position(var, ds) is not None for ds in sets):
            continue
        old = previous.find_component(var.name)
        if old is None:
            continue
        for idx, vd in var.items():
            if old.is_indexed() and idx not in old:
                continue
            val = (old[idx] if old.is_indexed() else old).value
            if val is not None:
                report.scalars += _assign(vd, val)


# -- multipliers ----------------------------------------------------------------------
def _set_of(component, sets):
    """The LGR set (by name, from ``sets``) indexing ``component``, or None."""
    if not component.is_indexed():
        return None
    found = [s for s in index_subsets(component) if s.ctype is ContinuousSet and s.name in sets]
    return found[0] if len(found) == 1 else None


def _ensure_suffixes(model):
    for name in MULTIPLIER_SUFFIXES:
        if model.component(name) is None:
            model.add_component(name, Suffix(direction=Suffix.IMPORT))
    return [model.component(n) for n in MULTIPLIER_SUFFIXES]


def _move_rows(new_comp, old_comp, ds, old_ds, smap, pairs, composite, linear) -> int:
    """Move the suffix values of every row of ``new_comp`` (indexed by ``ds``)."""
    n = 0
    old_rows = rows_by_rest(old_comp, old_ds)
    for rest, items in rows_by_rest(new_comp, ds).items():
        if rest not in old_rows:
            continue
        for old_sfx, new_sfx in pairs:
            old_vals = _series(old_rows[rest], old_sfx.get, smap.old_column, len(smap.old.points))
            if not np.any(np.isfinite(old_vals)):
                continue
            vals = smap.move_multipliers(old_vals, composite, linear)
            for t, cd in items:
                v = vals[smap.column[t]]
                if np.isfinite(v):
                    new_sfx[cd] = float(v)
                    n += 1
    return n


def _load_multipliers(model, previous, maps, report):
    """Constraint duals and bound multipliers, as densities where indexed by a set."""
    old_sfx = [previous.component(n) for n in MULTIPLIER_SUFFIXES]
    if old_sfx[0] is None or len(old_sfx[0]) == 0:
        return
    new_sfx = _ensure_suffixes(model)
    new_sets = {ds.name: ds for ds in lgr_sets(model) if ds.name in maps}
    old_sets = {ds.name: ds for ds in lgr_sets(previous)}
    disc = ComponentSet(collocation_rows(d) for ds in new_sets.values() for d in derivative_vars(model, ds))
    for con in model.component_objects(Constraint, active=True, descend_into=True):
        old = previous.find_component(con.name)
        if old is None:
            continue
        ds = _set_of(con, new_sets)
        if ds is not None:
            equality = all(cd.equality for cd in con.values())
            report.duals += _move_rows(
                con,
                old,
                ds,
                old_sets[ds.name],
                maps[ds.name],
                [(old_sfx[0], new_sfx[0])],
                con not in disc,
                not equality,
            )
            continue
        for idx, cd in con.items():
            if old.is_indexed() and idx not in old:
                continue
            v = old_sfx[0].get(old[idx] if old.is_indexed() else old)
            if v is not None:
                new_sfx[0][cd] = v
                report.duals += 1
    pairs = [(o, n) for o, n in zip(old_sfx[1:], new_sfx[1:]) if o is not None]
    for var in model.component_objects(Var, descend_into=True):
        ds = _set_of(var, new_sets)
        old = previous.find_component(var.name) if ds is not None else None
        if old is not None:
            report.bound_multipliers += _move_rows(var, old, ds, old_sets[ds.name], maps[ds.name], pairs, True, True)


# -- public entry -------------------------------------------------------------------
def load_trajectories(model, source, previous=None, multipliers: bool = True, clip: bool = True) -> WarmStartReport:
    """Initialise the freshly discretised ``model`` from a previous solution.

    Parameters
    ----------
    model : a model discretised by ``pyomo_ucav.lgr`` (not yet solved).
    source : :class:`SolveResult`, ``{set name: Trajectory}``, a
        :class:`Trajectory`, or the previous solved model itself.
    previous : the previous solved model, for Vars not indexed by an LGR set
        (copied by name) and for multipliers (``dual``, ``ipopt_zL_out``,
        ``ipopt_zU_out``). Implied when ``source`` is a model.
    multipliers : also transfer the multipliers (as quadrature densities, see
        the module docstring) for ``solve(..., warm_start=True)``.
    clip : clip interpolated values into the variables' bounds (IPOPT would
        push them inside anyway); :mod:`pyomo_ucav.error` loads unclipped.

    Returns
    -------
    WarmStartReport : counts of what was loaded.
    """
    trajectories, prev = _as_trajectories(source)
    previous = previous if previous is not None else prev
    report = WarmStartReport()
    maps = {}
    for ds in lgr_sets(model):
        traj = trajectories.get(ds.name)
        if traj is None:
            logger.warning("load_trajectories: no trajectory for set '%s'", ds.name)
            continue
        maps[ds.name] = _SetMap(traj.grid, get_grid(ds))
        _load_indexed(model, ds, traj, maps[ds.name], report, clip)
    if previous is not None:
        _load_scalars(model, previous, report)
        if multipliers:
            _load_multipliers(model, previous, maps, report)
    logger.debug("load_trajectories: %s", report)
    return report
