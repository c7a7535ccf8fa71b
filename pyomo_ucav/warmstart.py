"""Warm starts across meshes: move a solution onto a freshly discretised model.

pyomo.dae cannot re-discretise a set, so every hp mesh is a new model (design
rule "never refine in place"). :func:`load_trajectories` fills that model from
a previous solution:

* primal values: every Var indexed by an LGR set is given the previous
  interpolating polynomials (eqs 26-27) at the new node times -- a state
  through its ``N_k + 1`` support values, every other variable through its
  ``N_k`` collocation values; keys match by name (``'x'``, ``'x[2]'``);
* Vars not indexed by an LGR set (a free final time ``tf``, parameters) are
  copied by name from the previous model;
* multipliers (optional) for IPOPT's warm start. A multiplier of a constraint
  enforced at collocation point ``t_i`` approximates a density times the
  composite quadrature weight ``W_i = w_i h_k / 2`` (the LGR weights of eq 33),
  as the costate mapping of Garg et al. (2010) shows for the defect rows
  (``../shared/reference/algorithms.md`` §2.1). Densities ``dual / W`` are
  interpolated through the collocation values of each old interval and
  multiplied by the new weights. The collocation rows ``<d>_disc_eq`` carry the
  factor ``h_k / 2`` themselves, so their density is ``dual / w_i``. Bound
  multipliers move the same way; multipliers at non-collocated times and of
  constraints not indexed by a set are copied by name and time.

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

from .mesh import Grid
from .quadrature import interpolation_derivative_matrix
from .results import SolveResult, Trajectory, _key, extract_trajectories
from .transformation import derivative_vars, get_grid, lgr_sets

logger = logging.getLogger("pyomo_ucav")

__all__ = ["load_trajectories", "WarmStartReport", "evaluate_derivative",
           "time_location", "MULTIPLIER_SUFFIXES"]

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


# -- indexing helpers -------------------------------------------------------------
def time_location(component, ds):
    """Position of ContinuousSet ``ds`` in the index of ``component``, or None."""
    if not component.is_indexed():
        return None
    iset = component.index_set()
    sets = list(iset.subsets()) if iset.dimen != 1 else [iset]
    return next((i for i, s in enumerate(sets) if s is ds), None)


def _split(idx, loc):
    """``(rest, t)`` of an index tuple, ``t`` at position ``loc``."""
    idx = idx if isinstance(idx, tuple) else (idx,)
    return idx[:loc] + idx[loc + 1:], float(idx[loc])


def _set_of(component):
    """The single ContinuousSet of ``component``'s index that is LGR-discretised."""
    if not component.is_indexed():
        return None
    iset = component.index_set()
    sets = list(iset.subsets()) if iset.dimen != 1 else [iset]
    found = [s for s in sets if s.ctype is ContinuousSet]
    return found[0] if len(found) == 1 else None


# -- polynomial evaluation ------------------------------------------------------------
def evaluate_derivative(traj: Trajectory, key: str, t) -> np.ndarray:
    """d/dt of the state polynomial of ``key`` at times ``t`` (set units, eq 28)."""
    t = np.atleast_1d(np.asarray(t, dtype=float))
    g = traj.grid
    k_of = g.mesh.interval_of((t - g.lower) / (g.upper - g.lower))
    index = {float(p): i for i, p in enumerate(traj.time)}
    vals = traj.values[key]
    out = np.empty_like(t)
    for k in np.unique(k_of):
        sel = k_of == k
        y = vals[[index[float(p)] for p in g.support[k]]]
        a, b = g.breaks[k], g.breaks[k + 1]
        s = 2.0 * (t[sel] - a) / (b - a) - 1.0
        out[sel] = interpolation_derivative_matrix(g.tau[k], s) @ y * (2.0 / (b - a))
    return out


def _weights_by_time(grid: Grid, composite: bool) -> dict:
    """time -> quadrature weight of every collocation point (``w_i`` or ``w_i h_k/2``)."""
    out = {}
    for k in range(grid.mesh.intervals):
        scale = grid.half_widths[k] if composite else 1.0
        for j, w in zip(grid.collocated[k], grid.weights[k]):
            out[float(grid.support[k][j])] = float(w) * scale
    return out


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
    raise TypeError("load_trajectories: source must be a SolveResult, a Trajectory, a "
                    "dict of them or a solved model, got %r" % (type(source).__name__,))


def _assign(vd, val) -> bool:
    """Set ``vd`` to ``val`` clipped into its bounds; fixed or non-finite: no."""
    if vd.fixed or not np.isfinite(val):
        return False
    lb, ub = vd.lb, vd.ub
    if lb is not None:
        val = max(val, lb)
    if ub is not None:
        val = min(val, ub)
    vd.set_value(float(val), skip_validation=True)
    return True


# -- primal values ------------------------------------------------------------------
def _load_indexed(model, ds, traj, report):
    """Interpolate every Var indexed by ``ds`` from ``traj`` at the new node times."""
    grid = get_grid(ds)
    for var in model.component_objects(Var, descend_into=True):
        loc = time_location(var, ds)
        if loc is None:
            continue
        rows = {}
        for idx, vd in var.items():
            rest, t = _split(idx, loc)
            rows.setdefault(rest, []).append((t, vd))
        for rest, items in rows.items():
            key = _key(var.name, rest)
            if key not in traj.values:
                report.missing += len(items)
                continue
            times = np.array([t for t, _ in items])
            vals = _evaluate_clamped(traj, key, times, grid)
            report.values += sum(_assign(vd, v) for (_, vd), v in zip(items, vals))


def _evaluate_clamped(traj, key, times, grid):
    """Polynomial values at ``times``; a non-state keeps its own value at the old
    non-collocated point (no polynomial passes through it)."""
    vals = traj.evaluate(key, np.clip(times, traj.grid.lower, traj.grid.upper))
    if key not in traj.states:
        old = {float(t): v for t, v in zip(traj.time, traj.values[key])}
        cmap = traj.grid.colloc_map
        for i, t in enumerate(times):
            if float(t) not in cmap and float(t) in old and np.isfinite(old[float(t)]):
                vals[i] = old[float(t)]
    return vals


def _load_scalars(model, previous, report):
    """Copy every Var not indexed by an LGR set from ``previous`` by name."""
    sets = lgr_sets(model)
    for var in model.component_objects(Var, descend_into=True):
        if any(time_location(var, ds) is not None for ds in sets):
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
def _density_series(grid, items, suffix, weights):
    """Multiplier densities of one row of component data over ``grid.points``."""
    by_time = {t: suffix.get(cd) for t, cd in items}
    vals = np.full(len(grid.points), np.nan)
    exact = {}
    for i, p in enumerate(grid.points):
        v = by_time.get(float(p))
        if v is None:
            continue
        exact[float(p)] = v
        w = weights.get(float(p))
        if w is not None:
            vals[i] = v / w
    return vals, exact


def _transfer(new_items, old_items, old_grid, new_grid, old_suffix, new_suffix,
              composite) -> int:
    """Move the multipliers of one row (fixed ``rest`` index) to the new model."""
    w_old = _weights_by_time(old_grid, composite)
    w_new = _weights_by_time(new_grid, composite)
    dens, exact = _density_series(old_grid, old_items, old_suffix, w_old)
    colloc = [i for i, p in enumerate(old_grid.points) if float(p) in w_old]
    if not colloc or np.isnan(dens[colloc]).any():
        dens = None  # the row is not enforced at every collocation point
    interp = None
    if dens is not None:
        probe = Trajectory("multiplier", old_grid, old_grid.points, {"m": dens}, set())
        interp = probe.evaluate("m", np.array([t for t, _ in new_items]))
    n = 0
    for i, (t, cd) in enumerate(new_items):
        if interp is not None and t in w_new:
            val = interp[i] * w_new[t]
        elif t in exact:
            val = exact[t]
        else:
            continue
        if np.isfinite(val):
            new_suffix[cd] = float(val)
            n += 1
    return n


def _rows(component, ds):
    """``{rest: [(t, data), ...]}`` of a component indexed by ``ds``."""
    loc = time_location(component, ds)
    rows = {}
    for idx, cd in component.items():
        rest, t = _split(idx, loc)
        rows.setdefault(rest, []).append((t, cd))
    return rows


def _ensure_suffixes(model):
    for name in MULTIPLIER_SUFFIXES:
        if model.component(name) is None:
            model.add_component(name, Suffix(direction=Suffix.IMPORT))
    return [model.component(n) for n in MULTIPLIER_SUFFIXES]


def _load_multipliers(model, previous, report):
    """Constraint duals and bound multipliers, as densities where indexed by a set."""
    old_sfx = [previous.component(n) for n in MULTIPLIER_SUFFIXES]
    if old_sfx[0] is None or len(old_sfx[0]) == 0:
        return
    new_sfx = _ensure_suffixes(model)
    new_sets = {ds.name: ds for ds in lgr_sets(model)}
    old_sets = {ds.name: ds for ds in lgr_sets(previous)}
    disc = ComponentSet(d.parent_block().component(d.local_name + "_disc_eq")
                        for ds in new_sets.values() for d in derivative_vars(model, ds))
    for con in model.component_objects(Constraint, active=True, descend_into=True):
        old = previous.find_component(con.name)
        if old is None:
            continue
        ds = _set_of(con)
        if ds is not None and ds.name in new_sets and ds.name in old_sets:
            old_ds = old_sets[ds.name]
            composite = con not in disc
            old_rows = _rows(old, old_ds)
            for rest, items in _rows(con, ds).items():
                if rest in old_rows:
                    report.duals += _transfer(items, old_rows[rest], get_grid(old_ds),
                                              get_grid(ds), old_sfx[0], new_sfx[0], composite)
            continue
        for idx, cd in con.items():
            od = old[idx] if old.is_indexed() else old
            v = old_sfx[0].get(od) if (not old.is_indexed() or idx in old) else None
            if v is not None:
                new_sfx[0][cd] = v
                report.duals += 1
    for var in model.component_objects(Var, descend_into=True):
        old = previous.find_component(var.name)
        ds = _set_of(var)
        if old is None or ds is None or ds.name not in old_sets:
            continue
        old_rows = _rows(old, old_sets[ds.name])
        for rest, items in _rows(var, ds).items():
            if rest not in old_rows:
                continue
            for o, n in ((old_sfx[1], new_sfx[1]), (old_sfx[2], new_sfx[2])):
                if o is not None:
                    report.bound_multipliers += _transfer(
                        items, old_rows[rest], get_grid(old_sets[ds.name]), get_grid(ds),
                        o, n, True)


# -- public entry -------------------------------------------------------------------
def load_trajectories(model, source, previous=None, multipliers: bool = True
                      ) -> WarmStartReport:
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

    Returns
    -------
    WarmStartReport : counts of what was loaded.
    """
    trajectories, prev = _as_trajectories(source)
    previous = previous if previous is not None else prev
    report = WarmStartReport()
    for ds in lgr_sets(model):
        traj = trajectories.get(ds.name)
        if traj is None:
            logger.warning("load_trajectories: no trajectory for set '%s'", ds.name)
            continue
        _load_indexed(model, ds, traj, report)
    if previous is not None:
        _load_scalars(model, previous, report)
        if multipliers:
            _load_multipliers(model, previous, report)
    logger.debug("load_trajectories: %s", report)
    return report
