"""Per-interval error estimate of a solved LGR model (paper eqs 34-35).

The solution's polynomials are evaluated at more points than were
collocated -- the ``N_k + 1`` LGR points of each interval, as GPOPS-II does
(Patterson, Hager & Rao 2015; ``../shared/reference/algorithms.md`` §1.2) --
and the residuals are computed **from the model's own constraint
expressions**, in one of two ways:

* ``method='template'`` (the default through ``'auto'``): the constraints
  compiled once into a vectorised numpy function
  (:class:`pyomo_ucav.residuals.ConstraintTemplates`) and fed the
  polynomials at the fine points -- no second model, no NL file; the hp
  driver builds the templates on its first mesh and reuses them;
* ``method='copy'`` (the original, and the fallback for a model the templates
  cannot serve): a second copy of the problem is built from the same builder,
  discretised with the same breakpoints and degrees ``N_k + 1``, loaded with
  the interpolated values (states and controls through their polynomials,
  each DerivativeVar set to the derivative of its state polynomial), and the
  bodies of its constraints are evaluated through PyNumero.

Both give the same numbers (tested to 1e-9).

For every state ``i`` and fine collocation point ``s_l`` of interval ``k``:

* dynamics residual (eq 34): ``r_il = dX_i/dt(s_l) - f_i(X(s_l), U(s_l))``, read
  from the user's ODE constraint containing the DerivativeVar and divided by
  its coefficient there (the Jacobian entry for the copy, a central
  difference for the templates);
* ``'integrated'`` error (Patterson-Hager-Rao): ``X_i(s_l) - Y_i(s_l)`` with
  ``Y = X_1 + (h_k/2) A f``, the LGR integral of the dynamics over the fine
  points. Because ``X`` has degree ``N_k`` the fine integration matrix ``A``
  reproduces it exactly, so ``X - Y = (h_k/2) A r``;
* ``'defect'`` error (Darby-Hager-Rao, eq 34 in tau units): ``(h_k/2) |r_il|``.

Both are divided by ``1 + max |X_i|`` over the whole phase (the GPOPS-II
``'hp1'`` normalisation, algorithms.md §1.4), so they are relative to the
state's scale. Path constraints (eq 35): every other active constraint indexed
by the set and (by default) the bounds of the state variables, evaluated at
the same points; the violation beyond the bounds is divided by
``1 + |bound|``. The template method also records where in each interval the
path violation is largest (:attr:`ErrorEstimate.path_where`), which the
path-aware refinement (:mod:`pyomo_ucav.refine`) splits at.
"""

from __future__ import annotations

import functools
import logging
import time
from dataclasses import dataclass, field

import numpy as np
from pyomo.core import Constraint, TransformationFactory, Var, value
from pyomo.core.expr.calculus.derivatives import differentiate
from pyomo.core.expr.visitor import identify_variables
from pyomo.common.collections import ComponentMap, ComponentSet

from .mesh import Mesh
from .residuals import ConstraintTemplates, NotCompilable, relative_violation, variable_bounds
from .quadrature import interpolation_derivative_matrix
from .indexing import component_key, rows_by_rest, split_time, time_position
from .results import extract_trajectories
from .transformation import collocation_rows, derivative_vars, get_grid, lgr_sets
from .warmstart import interpolation_operator, load_trajectories

logger = logging.getLogger("pyomo_ucav")

__all__ = ["ErrorEstimate", "estimate_errors", "curvature_ratio", "fine_grid", "MEASURES", "METHODS"]

MEASURES = ("integrated", "defect")
METHODS = ("auto", "template", "copy")

#: number of equispaced samples of the curvature (gpopsCurvature.m uses 501)
CURVATURE_SAMPLES = 501


@dataclass
class ErrorEstimate:
    """Error estimate of one LGR-discretised set: plain arrays, one entry per interval.

    Attributes
    ----------
    set_name : the ContinuousSet.
    mesh : the mesh that was solved.
    measure : which of ``integrated`` / ``defect`` is the dynamics error.
    integrated : (K,) max relative integrated error (Patterson-Hager-Rao).
    defect : (K,) max relative scaled defect (eq 34 times ``h_k/2``).
    path : (K,) max relative path-constraint and state-bound violation (eq 35).
    per_state : ``{state key: (K,) dynamics error}`` in the chosen measure.
    worst_state : (K,) key of the state with the largest dynamics error.
    curvature_ratio : (K,) ``max kappa / mean kappa`` of the worst state
        (Darby, Hager & Rao 2011; algorithms.md §1.1).
    points : per interval, the fine points (set units) the errors refer to.
    scale : ``{state key: 1 + max |X|}`` used for the normalisation.
    elapsed : seconds spent in the estimate (build, load, evaluate).
    path_where : (K,) where the largest path violation of each interval is, as
        a fraction of the set's span (NaN where there is none): where the
        path-aware refinement puts its breakpoints.
    path_rows : (K,) name of the row (constraint or bound) with that violation.
    method : ``'template'`` or ``'copy'`` (see :func:`estimate_errors`).
    """

    set_name: str
    mesh: Mesh
    measure: str
    integrated: np.ndarray
    defect: np.ndarray
    path: np.ndarray
    per_state: dict
    worst_state: list
    curvature_ratio: np.ndarray
    points: list = field(repr=False, default_factory=list)
    scale: dict = field(default_factory=dict)
    elapsed: float = 0.0
    path_where: np.ndarray | None = None
    path_rows: list = field(default_factory=list)
    method: str = "copy"

    @property
    def dynamics(self) -> np.ndarray:
        """(K,) dynamics error in the chosen measure."""
        return self.integrated if self.measure == "integrated" else self.defect

    @property
    def interval_error(self) -> np.ndarray:
        """(K,) ``max(dynamics, path)``: what the refinement compares with the tolerance."""
        return np.fmax(self.dynamics, self.path)

    @property
    def max_error(self) -> float:
        return float(np.max(self.interval_error))

    @property
    def path_location(self) -> np.ndarray | None:
        """(K,) :attr:`path_where` where the path violation drives the interval
        error (``path >= dynamics``), NaN elsewhere; None if unknown."""
        return path_location(self.path_where, self.path, self.dynamics)


def path_location(where, path, dynamics):
    """``where`` where ``path > 0`` and ``path >= dynamics``, NaN elsewhere (None if unknown)."""
    if where is None:
        return None
    drives = (np.asarray(path) > 0) & (np.asarray(path) >= np.asarray(dynamics))
    return np.where(drives, where, np.nan)


# -- building and loading the fine copy ------------------------------------------
def fresh_model(build):
    """A new undiscretised model from a builder, or by cloning a model."""
    if hasattr(build, "component"):  # a Pyomo model
        return build.clone()
    if not callable(build):
        raise TypeError(
            "build must be a callable returning a pyomo.dae model, or a model; got %r" % (type(build).__name__,)
        )
    return build()


def _fine_copy(model, build):
    """The problem rebuilt on the same breakpoints with degrees ``N_k + 1``."""
    copy = fresh_model(build)
    meshes, schemes, ends = {}, set(), set()
    for ds in lgr_sets(model):
        ends.add(ds.get_discretization_info().get("end_bounds", False))
        g = get_grid(ds)
        target = copy.find_component(ds.name)
        if target is None:
            raise ValueError("estimate_errors: the builder's model has no set '%s'" % ds.name)
        meshes[ds.name] = Mesh(g.mesh.breakpoints, [n + 1 for n in g.mesh.degrees])
        schemes.add(g.scheme)
    if len(schemes) != 1:
        raise ValueError("estimate_errors: all sets must use one scheme, got %s" % schemes)
    TransformationFactory("pyomo_ucav.lgr").apply_to(copy, mesh=meshes, scheme=schemes.pop(), end_bounds=all(ends))
    return copy


def _set_derivatives(copy, ds, traj):
    """Each DerivativeVar of ``ds`` := d/dt of its state polynomial (eq 28)."""
    grid = get_grid(ds)
    op = interpolation_operator(traj.grid, grid.points, "derivative")
    column = grid.column
    for d in derivative_vars(copy, ds):
        state = d.get_state_var()
        for rest, items in rows_by_rest(d, ds).items():
            key = component_key(state.name, rest)
            if key not in traj.values:
                continue
            vals = op @ traj.values[key]
            for t, vd in items:
                vd.set_value(float(vals[column[t]]), skip_validation=True)


# -- constraint rows at the fine points ---------------------------------------------
@dataclass
class _Row:
    """One constraint at the loaded values: body, bounds (one frame), derivative coefficients."""

    body: float
    lower: float | None
    upper: float | None
    equality: bool
    coefs: list  # [(DerivativeVar data, d body / d it)]


def _candidates(copy, ds, times):
    """Active ConstraintData indexed by ``ds`` at ``times``, except the ``_disc_eq`` rows."""
    disc = ComponentSet(collocation_rows(d) for d in derivative_vars(copy, ds))
    times = set(times)
    out = []
    for con in copy.component_objects(Constraint, active=True, descend_into=True):
        loc = time_position(con, ds)
        if loc is None or con in disc:
            continue
        out.extend(cd for idx, cd in con.items() if cd.active and split_time(idx, loc)[1] in times)
    return out


def _rows_numeric(copy, rows, dvars):
    """Bodies and Jacobian entries through PyNumero's ASL (fast on large expressions)."""
    from pyomo.contrib.pynumero.interfaces.pyomo_nlp import PyomoNLP

    nlp = PyomoNLP(copy)
    row_of = ComponentMap((c, i) for i, c in enumerate(nlp.get_pyomo_constraints()))
    dcol = {i: v for i, v in enumerate(nlp.get_pyomo_variables()) if v in dvars}
    g, lb, ub = nlp.evaluate_constraints(), nlp.constraints_lb(), nlp.constraints_ub()
    jac = nlp.evaluate_jacobian().tocsr()
    out = ComponentMap()
    for cd in rows:
        i = row_of[cd]
        sl = slice(jac.indptr[i], jac.indptr[i + 1])
        coefs = [(dcol[j], float(v)) for j, v in zip(jac.indices[sl], jac.data[sl]) if j in dcol]
        out[cd] = _Row(
            float(g[i]),
            float(lb[i]) if np.isfinite(lb[i]) else None,
            float(ub[i]) if np.isfinite(ub[i]) else None,
            cd.equality,
            coefs,
        )
    return out


def _rows_symbolic(rows, dvars):
    """The same by walking the Pyomo expressions (slow on large trees).

    A row that cannot be evaluated at the interpolated values (a log or a
    square root of a negative overshoot) gets a NaN body: an unknown error.
    """
    out = ComponentMap()
    for cd in rows:
        found = [v for v in identify_variables(cd.body, include_fixed=False) if v in dvars]
        try:
            body = float(value(cd.body))
            coefs = [(v, float(differentiate(cd.body, wrt=v, mode=differentiate.Modes.reverse_numeric))) for v in found]
        except (ArithmeticError, ValueError):
            body, coefs = float("nan"), [(v, float("nan")) for v in found]
        out[cd] = _Row(body, value(cd.lower), value(cd.upper), cd.equality, coefs)
    return out


def _evaluate(copy, ds, times):
    """``({DerivativeVar data: (row, coefficient)}, [path rows])`` at the fine points.

    A derivative is matched to the active equality constraint indexed by ``ds``
    (not a ``_disc_eq`` row) whose only derivative of the set it is: the
    user's ODE; every other candidate row is a path constraint.
    """
    dvars = ComponentSet()
    for d in derivative_vars(copy, ds):
        dvars.update(d.values())
    cands = _candidates(copy, ds, times)
    try:
        rows = _rows_numeric(copy, cands, dvars)
    except Exception as err:  # no ASL, or a model PyNumero cannot take
        logger.info("estimate_errors: PyNumero unavailable (%s); walking expressions", err)
        rows = _rows_symbolic(cands, dvars)
    odes, path = ComponentMap(), []
    for cd in cands:
        row = rows[cd]
        if row.equality and len(row.coefs) == 1 and row.coefs[0][0] not in odes:
            odes[row.coefs[0][0]] = (cd, row)
        else:
            path.append((cd, row))
    return odes, path


def _residual(row, coef) -> float:
    """``dX/dt - f`` from an ODE row ``g(dX/dt, ...) = c``: ``(g - c) / (dg / d dX/dt)``.

    NaN (an unknown, hence refined, error) when the row cannot be evaluated or
    does not depend on the derivative there.
    """
    if not coef or not np.isfinite(coef):
        return float("nan")
    return (row.body - row.upper) / coef


def _violation(lower, body, upper, scale_lower=None, scale_upper=None) -> float:
    """Violation beyond the bounds, relative to ``1 + |bound|`` (inf if unknown)."""
    if not np.isfinite(body):
        return float("inf")
    v = 0.0
    if lower is not None and body < lower:
        ref = lower if scale_lower is None else scale_lower
        v = max(v, (lower - body) / (1.0 + abs(ref)))
    if upper is not None and body > upper:
        ref = upper if scale_upper is None else scale_upper
        v = max(v, (body - upper) / (1.0 + abs(ref)))
    return v


# -- curvature ----------------------------------------------------------------------------
@functools.lru_cache(maxsize=64)
def _curvature_matrices(tau_bytes, samples):
    """d/dtau at the support points and at ``samples`` equispaced points (one per degree)."""
    tau = np.frombuffer(tau_bytes)
    s = np.linspace(-1.0, 1.0, samples)
    return interpolation_derivative_matrix(tau, tau), interpolation_derivative_matrix(tau, s)


def curvature_ratio(tau, values, samples: int = CURVATURE_SAMPLES) -> float:
    """``max kappa / mean kappa`` of the interpolant through ``(tau, values)`` on [-1, 1].

    ``kappa = |x''| / (1 + x'^2)^{3/2}`` with derivatives in tau (Darby, Hager &
    Rao 2011, as GPOPS 4's ``gpopsCurvature.m``; derivatives here are exact
    polynomial derivatives instead of finite differences).
    """
    d_tau, d_s = _curvature_matrices(np.asarray(tau, dtype=float).tobytes(), samples)
    d_sup = d_tau @ values  # x' at the support
    x1 = d_s @ values
    x2 = d_s @ d_sup
    kappa = np.abs(x2) / (1.0 + x1**2) ** 1.5
    mean = kappa.mean()
    scale = np.abs(values).max() + 1.0
    if mean <= 1e-14 * scale:  # a straight line: no curvature to concentrate
        return 1.0
    return float(kappa.max() / mean)


# -- the estimate ---------------------------------------------------------------------------
def _residuals(copy, ds, odes, colloc_map) -> dict:
    """``{state key: {t: dX/dt - f}}`` at the fine collocation points (eq 34)."""
    states: dict = {}
    for d in derivative_vars(copy, ds):
        loc = time_position(d, ds)
        state = d.get_state_var()
        for idx, vd in d.items():
            rest, t = split_time(idx, loc)
            hit = odes.get(vd)
            if hit is None and t not in colloc_map:
                continue  # the non-collocated end carries no residual
            res = states.setdefault(component_key(state.name, rest), {})
            res[t] = float("nan") if hit is None else _residual(hit[1], hit[1].coefs[0][1])
    for key in [k for k, r in states.items() if all(np.isnan(v) for v in r.values())]:
        logger.warning(
            "estimate_errors: no ODE constraint found for state '%s' of set '%s'; its error is not estimated",
            key,
            ds.name,
        )
        del states[key]
    return states


def _dynamics_errors(grid, colloc, states, scale):
    """Per state, (K,) integrated ``|(h/2) A r|`` and defect ``|(h/2) r|``, relative."""
    K = grid.mesh.intervals
    integrated = {key: np.zeros(K) for key in states}
    defect = {key: np.zeros(K) for key in states}
    for k in range(K):
        # X_{2..} = X_1 + (h/2) A F with A = D[:, 1:]^-1 (both orientations)
        A = np.linalg.inv(grid.diff[k][:, 1:])
        h2 = grid.half_widths[k]
        for key, res in states.items():
            r = np.array([res.get(float(t), np.nan) for t in colloc[k]])
            if not np.all(np.isfinite(r)):  # not evaluable there: refine
                integrated[key][k] = defect[key][k] = np.inf
                continue
            integrated[key][k] = np.abs(h2 * (A @ r)).max() / scale[key]
            defect[key][k] = np.abs(h2 * r).max() / scale[key]
    return integrated, defect


def _path_errors(path_rows, ds, interval_of, K) -> np.ndarray:
    """(K,) relative violation of the path constraints at the fine points (eq 35)."""
    path = np.zeros(K)
    for cd, row in path_rows:
        t = split_time(cd.index(), time_position(cd.parent_component(), ds))[1]
        # bounds as written by the user set the scale (PyNumero shifts constants)
        v = _violation(row.lower, row.body, row.upper, value(cd.lower), value(cd.upper))
        k = interval_of[t]
        path[k] = max(path[k], v)
    return path


def _estimate_set(model_ds, copy_ds, copy, traj, measure, bounds):
    """The :class:`ErrorEstimate` of one set."""
    g_old, g = get_grid(model_ds), get_grid(copy_ds)
    K = g.mesh.intervals
    colloc = [g.support[k][g.collocated[k]] for k in range(K)]
    interval_of = {float(t): k for k in range(K) for t in colloc[k]}
    odes, path_rows = _evaluate(copy, copy_ds, list(interval_of))
    states = _residuals(copy, copy_ds, odes, g.colloc_map)
    scale = {key: 1.0 + float(np.nanmax(np.abs(traj.values[key]))) for key in states}
    integrated, defect = _dynamics_errors(g, colloc, states, scale)
    path = _path_errors(path_rows, copy_ds, interval_of, K)
    if bounds != "none":
        _bound_violations(copy, copy_ds, interval_of, bounds, traj, path)
    return _assemble(model_ds.name, g_old, g, traj, measure, integrated, defect, path, scale, method="copy")


def _assemble(set_name, g_old, g, traj, measure, integrated, defect, path, scale, **extra):
    """The :class:`ErrorEstimate` from per-state errors: worst state, curvature, maxima."""
    K = g_old.mesh.intervals
    chosen = integrated if measure == "integrated" else defect
    worst = [max(chosen, key=lambda s: chosen[s][k]) if chosen else None for k in range(K)]
    index = traj.column
    ratio = np.array([1.0 if w is None else _interval_curvature(traj, w, g_old, k, index) for k, w in enumerate(worst)])

    def stack(d):
        return np.max(np.vstack(list(d.values())), axis=0) if d else np.zeros(K)

    return ErrorEstimate(
        set_name=set_name,
        mesh=g_old.mesh,
        measure=measure,
        integrated=stack(integrated),
        defect=stack(defect),
        path=path,
        per_state=chosen,
        worst_state=worst,
        curvature_ratio=ratio,
        points=[g.support[k][1:] for k in range(K)],
        scale=scale,
        **extra,
    )


def _bound_violations(copy, ds, interval_of, bounds, traj, path):
    """Bounds of the Vars indexed by ``ds`` at the fine collocation points (eq 35)."""
    derivs = ComponentSet(derivative_vars(copy, ds))
    for var in copy.component_objects(Var, descend_into=True):
        loc = time_position(var, ds)
        if loc is None or var in derivs:
            continue
        for idx, vd in var.items():
            rest, t = split_time(idx, loc)
            k = interval_of.get(t)
            if k is None or vd.fixed or vd.value is None:
                continue
            if bounds == "states" and component_key(var.name, rest) not in traj.states:
                continue
            path[k] = max(path[k], _violation(vd.lb, vd.value, vd.ub))


def _interval_curvature(traj, key, grid, k, index) -> float:
    at = traj.support_positions(k) if grid is traj.grid else [index[float(p)] for p in grid.support[k]]
    y = traj.values[key][at]
    return curvature_ratio(grid.tau[k], y)


# -- the estimate from compiled templates (no second model) ----------------------------
def fine_grid(grid):
    """The grid with ``N_k + 1`` points on the same breakpoints (exactly the same floats)."""
    return Mesh(grid.mesh.breakpoints, [n + 1 for n in grid.mesh.degrees]).grid(
        grid.lower, grid.upper, grid.scheme, snap=[float(b) for b in grid.breaks[1:-1]]
    )


def _estimate_set_template(ds, templates, model, trajectories, measure, bounds, path_points=0):
    """The :class:`ErrorEstimate` of one set from :class:`~pyomo_ucav.residuals.ConstraintTemplates`."""
    g_old = get_grid(ds)
    g = fine_grid(g_old)
    K = g.mesh.intervals
    traj = trajectories[ds.name]
    colloc = [g.support[k][g.collocated[k]] for k in range(K)]
    times = np.concatenate(colloc)
    k_of = np.concatenate([np.full(len(c), k) for k, c in enumerate(colloc)])
    ops = {}
    vals = templates.evaluate(model, trajectories, ds.name, times, ops)
    # eq 34: dX/dt - f at the fine collocation points, per state
    states = {}
    for key, i in templates.sets[ds.name].odes.items():
        r = np.where(vals.exists[i], vals.residual(i), np.nan)
        states[key] = dict(zip(times.tolist(), r.tolist()))
    for key in sorted(traj.states - set(states)):
        logger.warning(
            "estimate_errors: no ODE constraint found for state '%s' of set '%s'; its error is not estimated",
            key,
            ds.name,
        )
    scale = {key: 1.0 + float(np.nanmax(np.abs(traj.values[key]))) for key in states}
    integrated, defect = _dynamics_errors(g, colloc, states, scale)
    # eq 35: path rows and variable bounds at the same points (and, with path_points, between them)
    worst, which = _path_worst(vals, model, ds, traj, bounds, times, ops)
    if path_points:
        b = np.asarray(g.breaks, dtype=float)
        frac = np.arange(1, path_points + 1) / (path_points + 1.0)
        extra = (b[:-1, None] + np.diff(b)[:, None] * frac[None, :]).ravel()
        w2, h2 = _path_worst(
            templates.evaluate(model, trajectories, ds.name, extra, {}), model, ds, traj, bounds, extra, {}
        )
        times, worst, which = (np.concatenate(a) for a in ((times, extra), (worst, w2), (which, h2)))
        k_of = np.concatenate([k_of, np.repeat(np.arange(K), path_points)])
    path = np.zeros(K)
    path_where = np.full(K, np.nan)
    path_rows = [None] * K
    for k in range(K):
        sel = np.flatnonzero(k_of == k)
        j = sel[int(np.argmax(worst[sel]))]
        path[k] = worst[j]
        if worst[j] > 0:
            path_where[k] = (times[j] - g.lower) / (g.upper - g.lower)
            path_rows[k] = which[j]
    return _assemble(
        ds.name,
        g_old,
        g,
        traj,
        measure,
        integrated,
        defect,
        path,
        scale,
        path_where=path_where,
        path_rows=path_rows,
        method="template",
    )


def _path_worst(vals, model, ds, traj, bounds, times, ops):
    """Per time, the largest relative violation of a path row or variable bound, and its name."""
    worst = np.zeros(times.size)
    which = np.full(times.size, "", dtype=object)
    for i, row in enumerate(vals.rows):
        if row.ode_of is not None:
            continue
        v = np.where(vals.exists[i], vals.violation(i), 0.0)
        better = v > worst
        worst, which = np.where(better, v, worst), np.where(better, row.name, which)
    if bounds != "none":
        derivs = [d.name for d in derivative_vars(model, ds)]
        keys = (
            set(traj.states)
            if bounds == "states"
            else {k for k in traj.values if not any(k == d or k.startswith(d + "[") for d in derivs)}
        )
        limits = variable_bounds(model, ds, keys, times)
        for key, (lb, ub) in limits.items():
            kind = "state" if key in traj.states else "control"
            if kind not in ops:
                ops[kind] = interpolation_operator(traj.grid, times, kind)
            v = relative_violation(lb, ops[kind] @ np.nan_to_num(traj.values[key]), ub)
            better = v > worst
            worst, which = np.where(better, v, worst), np.where(better, key, which)
    return worst, which


def estimate_errors(
    model,
    build=None,
    measure: str = "integrated",
    bounds: str = "states",
    trajectories=None,
    method: str = "auto",
    templates=None,
    path_points: int = 0,
) -> dict:
    """Per-interval error estimate of a solved model, ``{set name: ErrorEstimate}``.

    Parameters
    ----------
    model : the solved model (discretised by ``pyomo_ucav.lgr``).
    build : the builder that made it (a callable returning a fresh
        undiscretised model, or an undiscretised model, cloned); needed by
        ``method='copy'`` only.
    measure : ``'integrated'`` (Patterson-Hager-Rao, default) or ``'defect'``
        (eq 34 scaled by ``h_k/2``): which one is :attr:`ErrorEstimate.dynamics`.
        Both are always computed.
    bounds : ``'states'`` (default: check state bounds between the nodes),
        ``'all'`` (also controls and algebraic variables) or ``'none'``.
    trajectories : the solution's ``{set name: Trajectory}``; extracted from
        ``model`` when omitted.
    method : ``'template'`` -- the model's constraints compiled once
        (:class:`~pyomo_ucav.residuals.ConstraintTemplates`) and evaluated at
        the ``N_k + 1`` points of every interval; ``'copy'`` -- a second model
        with ``N_k + 1`` points per interval, loaded and evaluated through
        PyNumero (the original method; needs ``build``); ``'auto'`` (default)
        -- the templates, or the copy when the model cannot be templated.
    templates : :class:`~pyomo_ucav.residuals.ConstraintTemplates` built
        earlier from a model of the same builder (the hp driver passes the
        ones of its first mesh); built from ``model`` when omitted.
    path_points : the path constraints and bounds are also checked at this many
        equally spaced points inside every interval (templates only; 0, the
        default, checks the ``N_k + 1`` points of eq 35 alone). Between the nodes
        a polynomial can pass a limit that the ``N_k + 1`` points miss; a
        planner that must fly its plan (online windows) checks more points.
    """
    if measure not in MEASURES:
        raise ValueError("measure must be one of %s, got %r" % (MEASURES, measure))
    if bounds not in ("states", "all", "none"):
        raise ValueError("bounds must be 'states', 'all' or 'none', got %r" % (bounds,))
    if method not in METHODS:
        raise ValueError("method must be one of %s, got %r" % (METHODS, method))
    if int(path_points) != path_points or path_points < 0:
        raise ValueError("path_points must be a non-negative integer, got %r" % (path_points,))
    t0 = time.perf_counter()
    trajectories = trajectories or extract_trajectories(model)
    if method != "copy":
        try:
            templates = templates or ConstraintTemplates(model)
        except NotCompilable as err:
            if method == "template" or build is None:
                raise
            logger.info("estimate_errors: no templates (%s); using a fine copy", err)
            method = "copy"
    if method == "copy":
        if build is None:
            raise ValueError("estimate_errors(method='copy') needs the model's builder")
        if path_points:
            logger.warning(
                "estimate_errors: path_points needs the templates; the fine copy checks the N_k + 1 points only"
            )
        out = _estimate_copy(model, build, measure, bounds, trajectories)
    else:
        out = {
            ds.name: _estimate_set_template(ds, templates, model, trajectories, measure, bounds, int(path_points))
            for ds in lgr_sets(model)
        }
    elapsed = time.perf_counter() - t0
    for est in out.values():
        est.elapsed = elapsed
    return out


def _estimate_copy(model, build, measure, bounds, trajectories) -> dict:
    """The original estimate: a second model with ``N_k + 1`` points per interval."""
    copy = _fine_copy(model, build)
    load_trajectories(copy, trajectories, previous=model, multipliers=False, clip=False)
    out = {}
    for ds in lgr_sets(model):
        copy_ds = copy.find_component(ds.name)
        traj = trajectories[ds.name]
        _set_derivatives(copy, copy_ds, traj)
        out[ds.name] = _estimate_set(ds, copy_ds, copy, traj, measure, bounds)
    return out
