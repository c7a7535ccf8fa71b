"""A model's own constraints evaluated at any times, from templates compiled once.

After a solve, the error estimate (eqs 34-35) and every check "between the
nodes" need the user's ODE right-hand sides and path constraints at times
that are not nodes of the NLP. :class:`ConstraintTemplates` takes, for every
constraint indexed by an LGR set and every value of its other indices (a
*row*: ``ode['x', 'leader', t]`` for all ``t``), the constraint at one
collocation time, and compiles all rows of the set into one vectorised numpy
function (:mod:`pyomo_ucav.vectorize`) whose inputs are the time series of the
variables it uses (``'phase[1].x[leader]'``) and the scalars (``phase[1].T``).
:meth:`ConstraintTemplates.evaluate` then feeds it the solved polynomials
(eqs 26-28: states through their support values, derivatives as the
derivative of their state polynomial, every other variable through its
collocation values) at any array of times.

Templates refer to components by name, so one set of templates serves every
model the same builder makes: the hp driver builds it on the first mesh and
reuses it on all the others.

The assumption, as for ``pyomo.dae.Simulator``'s templates: the constraint at
time ``t`` is the same function of the variables at ``t`` for every ``t`` (no
``t`` written into the expression, no rule that branches on ``t`` except to
skip a time). It is checked when the templates are built: at three times
spread over each set, every row must have its template's structure (nodes,
constants, functions, and the same series and scalars as leaves, all at that
time); a model that breaks it raises :class:`NotCompilable` (the error estimate
then falls back to its second-model method).

Which rows exist at a time that is not a node: the rows that exist (and are
active) at a node strictly inside the same interval, else at the interval's
start -- so a rule that skips ``t = t_0`` or ``t = t_f`` skips only there.
"""

from __future__ import annotations

import logging
import time
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from pyomo.common.collections import ComponentSet
from pyomo.core import Constraint, Var, value
from pyomo.dae import ContinuousSet, DerivativeVar

from .indexing import component_key, index_subsets, index_tuple, join_time, rows_by_rest, split_time, time_position
from .results import state_keys
from .transformation import collocation_rows, derivative_vars, get_grid, integrands, lgr_sets
from .vectorize import NotCompilable, compile_expressions
from .warmstart import interpolation_operator

logger = logging.getLogger("pyomo_ucav")

__all__ = [
    "ConstraintTemplates",
    "SetTemplate",
    "Row",
    "RowValues",
    "NotCompilable",
    "relative_violation",
    "variable_bounds",
]

#: relative step of the central difference giving an ODE row's derivative coefficient
DERIVATIVE_STEP = 1e-4


@dataclass(frozen=True)
class Row:
    """One constraint family at fixed other indices, as a function of time.

    ``ode_of`` is the state key whose derivative this row defines (an active
    equality using exactly one derivative of the set, not yet claimed by
    another row, as the user's ODE ``dxdt[t] == f``), else None (a path
    constraint). ``lower``/``upper``: the constraint's bounds (None: none).
    """

    component: str
    rest: tuple
    equality: bool
    lower: float | None
    upper: float | None
    ode_of: str | None = None

    @property
    def name(self) -> str:
        return component_key(self.component, self.rest)


@dataclass(frozen=True)
class _Slot:
    """An input of the compiled function: a series of the set, or a scalar by name."""

    key: str  # series key ('phase[1].x[leader]') or component data name
    component: str = ""  # the Var's name (series only)
    rest: tuple = ()
    kind: str = "scalar"  # 'state' | 'control' | 'derivative' | 'scalar'
    state_key: str = ""  # for 'derivative': the key of its state series


@dataclass
class RowValues:
    """Rows of one set evaluated at ``times``.

    ``body[i]``, ``exists[i]``: arrays over ``times`` for :attr:`SetTemplate.rows`
    ``[i]``; ``coefficient[i]``: ``d body / d (dx/dt)`` for ODE rows (else None).
    """

    times: np.ndarray
    rows: list
    body: list
    exists: list
    coefficient: list

    def residual(self, i) -> np.ndarray:
        """``dx/dt - f`` of ODE row ``i``: ``(body - rhs) / coefficient`` (eq 34)."""
        row = self.rows[i]
        coef = self.coefficient[i]
        with np.errstate(all="ignore"):
            r = (self.body[i] - row.upper) / coef
        return np.where(np.isfinite(coef) & (coef != 0), r, np.nan)

    def violation(self, i) -> np.ndarray:
        """Violation beyond the bounds relative to ``1 + |bound|`` (inf where not evaluable)."""
        row = self.rows[i]
        return relative_violation(row.lower, self.body[i], row.upper)


def relative_violation(lower, body, upper) -> np.ndarray:
    """``max(lower - body, body - upper, 0) / (1 + |bound|)`` elementwise (eq 35).

    ``lower``/``upper``: None, a number or an array (NaN = no bound there);
    inf where ``body`` is not finite (not evaluable there: an unknown violation).
    """
    body = np.asarray(body, dtype=float)
    v = np.zeros_like(body)
    with np.errstate(invalid="ignore"):
        for bound, excess in ((lower, lambda b: b - body), (upper, lambda b: body - b)):
            if bound is not None:
                b = np.asarray(bound, dtype=float)
                v = np.fmax(v, np.where(np.isnan(b), 0.0, excess(b) / (1.0 + np.abs(b))))
    return np.where(np.isfinite(body), v, np.inf)


@dataclass
class SetTemplate:
    """The compiled rows of one ContinuousSet: bodies, and the ODE rows' coefficients."""

    set_name: str
    rows: list
    slots: list
    bodies: Any = field(repr=False)  # a compiled vectorize/autodiff function
    # () -> the ODE rows' compiled function, built on first use (:attr:`coefficients`): only the
    # error estimate reads it, so a plain solve's NLP does not compile it (issue 9)
    coefficients_build: Any = field(repr=False)
    coefficient_rows: list = field(default_factory=list)
    derivative_of: dict = field(default_factory=dict)  # ODE row index -> its derivative's slot key
    integrals: list = field(default_factory=list)  # [(Integral name, index)] over the set
    _nlp_source: object = field(default=None, repr=False)
    _nlp: object = field(default=None, repr=False)
    signatures: list = field(default_factory=list, repr=False)  # set by nlp_source
    blocks: object = field(default=None, repr=False)  # pyomo_ucav.templatenlp's fusion plan
    _coefficients: Any = field(default=None, repr=False)

    @property
    def coefficients(self):
        """The ODE rows' bodies compiled alone (for their d body / d (dx/dt)), built once."""
        if self._coefficients is None:
            self._coefficients = self.coefficients_build()
        return self._coefficients

    def nlp_source(self):
        """``(exprs, leaf_key)``: the rows' bodies, then the integrands of :attr:`integrals`
        (at a representative time), and the leaf naming of the templates (slot keys; new
        leaves of the integrands become slots); :attr:`signatures` set on the first call.
        Raises :class:`NotCompilable` for an integrand using variables at other times."""
        if self._nlp is None:
            from .autodiff import structure_key

            exprs, leaf_key, t_rep = self._nlp_source()
            # each row's and integrand's own structure, inputs named by slot: what the same
            # row at another node must have (pyomo_ucav.templatenlp checks it)
            keys = [structure_key([e], leaf_key) for e in exprs]
            self.signatures = [k for k, _ in keys]
            for e in range(len(self.rows), len(exprs)):
                if {tag[0] for tag in keys[e][1][0]} - {t_rep}:
                    raise NotCompilable(
                        "the integrand of %s uses variables at other times" % (self.integrals[e - len(self.rows)][0],)
                    )
            self._nlp = (exprs, leaf_key, {})
        return self._nlp[0], self._nlp[1]

    def nlp_functions(self, indices=None):
        """The expressions ``indices`` of :meth:`nlp_source` (all if None) compiled with
        their gradients and Hessians (:func:`pyomo_ucav.autodiff.compile_derivatives`; the
        values come with them), once per selection."""
        exprs, leaf_key = self.nlp_source()
        indices = tuple(range(len(exprs))) if indices is None else tuple(indices)
        cache = self._nlp[2]
        if indices not in cache:
            from .autodiff import compile_derivatives

            cache[indices] = compile_derivatives([exprs[i] for i in indices], leaf_key)
        return cache[indices]

    @property
    def derivative_keys(self) -> set:
        return set(self.derivative_of.values())

    @property
    def odes(self) -> dict:
        """``{state key: row index}``."""
        return {r.ode_of: i for i, r in enumerate(self.rows) if r.ode_of is not None}

    def __call__(self, inputs: dict, coefficients: bool = True):
        """``(bodies, coefficients)`` from ``{slot key: value}``: lists over the rows
        (a coefficient is None for a path row).

        The coefficient ``d body / d (dx/dt)`` of an ODE row is a central
        difference with step ``DERIVATIVE_STEP * (1 + |dx/dt|)``, every
        derivative input moved at once (each ODE row holds exactly one): exact
        to rounding for the usual ODE row, linear in its derivative.
        """
        bodies = [np.array(b, dtype=float) for b in self.bodies([inputs[k] for k in self.bodies.inputs])]
        coefs = [None] * len(self.rows)
        if coefficients and self.coefficient_rows:
            moved = {}
            for sign in (1.0, -1.0):
                args = []
                for k in self.coefficients.inputs:
                    v = inputs[k]
                    if k in self.derivative_keys:
                        v = np.asarray(v, dtype=float)
                        v = v + sign * DERIVATIVE_STEP * (1.0 + np.abs(v))
                    args.append(v)
                moved[sign] = self.coefficients(args)
            steps = {
                k: 2.0 * DERIVATIVE_STEP * (1.0 + np.abs(np.asarray(inputs[k], dtype=float)))
                for k in self.derivative_keys
            }
            for j, i in enumerate(self.coefficient_rows):
                coefs[i] = (moved[1.0][j] - moved[-1.0][j]) / steps[self.derivative_of[i]]
        return bodies, coefs


class ConstraintTemplates:
    """Templates of every row indexed by an LGR set of ``model`` (see module doc).

    Parameters
    ----------
    model : a model discretised by ``pyomo_ucav.lgr`` (values at the nodes are
        used for the check; a solved model is the natural choice).
    """

    def __init__(self, model):
        t0 = time.perf_counter()
        self.sets = {}
        for ds in lgr_sets(model):
            self.sets[ds.name] = _build_set(model, ds)
        self.build_time = time.perf_counter() - t0
        logger.debug(
            "ConstraintTemplates: %s in %.3f s",
            {n: "%d rows, %d ops" % (len(s.rows), s.bodies.n_operations) for n, s in self.sets.items()},
            self.build_time,
        )

    def evaluate(self, model, trajectories, set_name: str, times, ops=None) -> RowValues:
        """Every row of ``set_name`` at ``times`` (set units) from the polynomials of
        ``trajectories[set_name]``; scalars and which rows exist are read from ``model``.

        ``ops``: a dict caching the interpolation operators to ``times`` by kind
        (filled here; pass the same dict to reuse them for these times)."""
        tpl = self.sets[set_name]
        traj = trajectories[set_name]
        ds = model.find_component(set_name)
        times = np.asarray(times, dtype=float)
        ops = {} if ops is None else ops

        def op(kind):
            if kind not in ops:
                ops[kind] = interpolation_operator(traj.grid, times, kind)
            return ops[kind]

        inputs = {}
        for s in tpl.slots:
            if s.kind == "scalar":
                inputs[s.key] = _scalar(model, s.key)
            elif s.kind == "derivative":
                inputs[s.key] = op("derivative") @ traj.values[s.state_key]
            else:
                inputs[s.key] = op(s.kind) @ np.nan_to_num(traj.values[s.key])
        bodies, coefs = tpl(inputs)
        exists = _existence(model, ds, tpl.rows, times)
        return RowValues(times, tpl.rows, bodies, exists, coefs)


# -- building ------------------------------------------------------------------------------
def _scalar(model, name):
    comp = model.find_component(name)
    if comp is None:
        raise KeyError("ConstraintTemplates: the model has no component %r" % name)
    return float(value(comp))


def _indexed_by_continuous_set(component) -> bool:
    return component.is_indexed() and any(isinstance(s, ContinuousSet) for s in index_subsets(component))


def _representative(items, grid, breaks):
    """The row's data at a collocation time strictly inside an interval (else any collocated)."""
    inner = [(t, cd) for t, cd in items if t in grid.colloc_map and t not in breaks]
    pool = inner or [(t, cd) for t, cd in items if t in grid.colloc_map]
    return pool[len(pool) // 2] if pool else None


def _build_set(model, ds) -> SetTemplate:
    grid = get_grid(ds)
    derivs = derivative_vars(model, ds)
    disc = ComponentSet(collocation_rows(d) for d in derivs)
    states = state_keys(model, ds)
    slots: list = []
    slot_of: dict = {}
    locs = {}
    breaks = set(float(b) for b in grid.breaks)

    def leaf_key(leaf):
        parent = leaf.parent_component()
        if leaf.is_parameter_type():
            if _indexed_by_continuous_set(parent):
                raise NotCompilable("parameter %s is indexed by a ContinuousSet" % parent.name)
            return _slot(slots, slot_of, _Slot(leaf.name)), None
        pid = id(parent)
        if pid not in locs:
            locs[pid] = time_position(parent, ds)
        loc = locs[pid]
        if loc is None:
            if _indexed_by_continuous_set(parent):
                raise NotCompilable("%s is indexed by another ContinuousSet" % leaf.name)
            return _slot(slots, slot_of, _Slot(leaf.name)), None
        rest, t = split_time(leaf.index(), loc)
        key = component_key(parent.name, rest)
        if isinstance(parent, DerivativeVar):
            sv = parent.get_state_var()
            slot = _Slot(key, parent.name, rest, "derivative", component_key(sv.name, rest))
            return _slot(slots, slot_of, slot), (t, key)
        kind = "state" if key in states else "control"
        return _slot(slots, slot_of, _Slot(key, parent.name, rest, kind)), (t, None)

    reps = []  # (component, rest, t, ConstraintData)
    for con in model.component_objects(Constraint, active=True, descend_into=True):
        loc = time_position(con, ds)
        if loc is None or con in disc:
            continue
        for rest, items in rows_by_rest(con, ds, loc).items():
            rep = _representative([(t, cd) for t, cd in items if cd.active], grid, breaks)
            if rep is not None:
                reps.append((con, rest, rep[0], rep[1]))
    bodies = compile_expressions([cd.body for _, _, _, cd in reps], leaf_key)
    rows, claimed, coef_rows, derivative_of = [], set(), [], {}
    for i, (con, rest, t, cd) in enumerate(reps):
        tags = bodies.leaf_times[i]
        times = {tag[0] for tag in tags}
        if times - {t}:
            raise NotCompilable("%s uses variables at other times (%s)" % (cd.name, sorted(times - {t})[:3]))
        dkeys = {tag[1] for tag in tags if tag[1] is not None}
        lower, upper = value(cd.lower), value(cd.upper)
        ode_of = None
        if cd.equality and len(dkeys) == 1:
            dkey = dkeys.pop()
            dslot = slots[slot_of[dkey]]
            if dslot.state_key not in claimed:
                ode_of = dslot.state_key
                claimed.add(ode_of)
                coef_rows.append(i)
                derivative_of[i] = dkey
        rows.append(
            Row(
                con.name,
                rest,
                bool(cd.equality),
                None if lower is None else float(lower),
                None if upper is None else float(upper),
                ode_of,
            )
        )
    # the ODE rows alone, for d body / d (dx/dt) by central differences (compiled when first read)
    ode_bodies = [reps[i][3].body for i in coef_rows]
    coefficients = lambda: compile_expressions(ode_bodies, leaf_key)  # noqa: E731
    t_rep = _representative_time(grid, breaks)
    integrals: list = []
    for name, rule, loc in integrands(ds):
        comp = model.find_component(name)
        integrals.extend(
            (name, rest, rule, loc, comp.parent_block())
            for rest in (() if idx is None else index_tuple(idx) for idx in comp.keys())
        )

    def nlp_source():
        exprs = [cd.body for _, _, _, cd in reps]
        for _, rest, rule, loc, block in integrals:
            exprs.append(rule(block, *(rest[:loc] + (t_rep,) + rest[loc:])))
        return exprs, leaf_key, t_rep

    tpl = SetTemplate(
        ds.name,
        rows,
        slots,
        bodies,
        coefficients,
        coef_rows,
        derivative_of,
        [(name, rest) for name, rest, *_ in integrals],
        nlp_source,
    )
    _check(model, ds, tpl, reps, leaf_key)
    return tpl


def _representative_time(grid, breaks) -> float:
    """A collocation time strictly inside an interval (the middle one), else the middle one."""
    colloc = [float(t) for t in grid.collocation_times()]
    inner = [t for t in colloc if t not in breaks] or colloc
    return inner[len(inner) // 2]


def _slot(slots, slot_of, slot) -> str:
    if slot.key not in slot_of:
        slot_of[slot.key] = len(slots)
        slots.append(slot)
    return slot.key


def _check(model, ds, tpl, reps, leaf_key):
    """Every row at three collocation times against its template, by structure
    (:func:`pyomo_ucav.autodiff.structure_key`: the same nodes, constants and
    functions, each leaf the same series or scalar, all at that time), and its
    bounds (module doc). Exact without values, and one memoised walk per row,
    where Pyomo's own evaluation walks shared sub-expressions again each time.

    When every template row sits at one time, the rows at a checked time are first
    compared all at once: one walk shares the named sub-expressions the rows have in
    common (a UCAV window's envelope rows share each node's forces and rates, about
    eight times their own size), and an equal key means every row equals its template.
    Otherwise, or if that key differs, each row is compared on its own."""
    from .autodiff import structure_key

    colloc = get_grid(ds).collocation_times()
    picks = sorted({float(colloc[i]) for i in (1 % colloc.size, colloc.size // 2, -1)})
    n_slots = len(tpl.slots)
    one_time = len({t for _, _, t, _ in reps}) == 1
    joint = structure_key([cd.body for _, _, _, cd in reps], leaf_key)[0] if one_time else None
    signature = None
    for t in picks:
        rows = []
        for i, (con, rest, _, _) in enumerate(reps):
            idx = join_time(rest, time_position(con, ds), t)
            if idx in con and con[idx].active:
                rows.append((i, con[idx]))
        for i, cd in rows:
            lo, hi = value(cd.lower), value(cd.upper)
            if (lo, hi) != (tpl.rows[i].lower, tpl.rows[i].upper):
                raise NotCompilable("%s: bounds of %s change with time" % (ds.name, cd.name))
        if joint is not None and len(rows) == len(reps):
            key, tags = structure_key([cd.body for _, cd in rows], leaf_key)
            if key == joint and len(tpl.slots) == n_slots and all(not {tag[0] for tag in tg} - {t} for tg in tags):
                continue
        if signature is None:
            signature = [structure_key([cd.body], leaf_key)[0] for _, _, _, cd in reps]
        for i, cd in rows:
            key, tags = structure_key([cd.body], leaf_key)
            if key != signature[i] or {tag[0] for tag in tags[0]} - {t} or len(tpl.slots) != n_slots:
                raise NotCompilable(
                    "%s: row %s at t=%r is not the function of its template (an explicit "
                    "time dependence?)" % (ds.name, tpl.rows[i].name, t)
                )


def _existence(model, ds, rows, times) -> list:
    """Per row, a boolean array over ``times`` (module doc)."""
    grid = get_grid(ds)
    K = grid.mesh.intervals
    pts = grid.points
    column = grid.column
    node_k = grid.locate(pts)
    is_break = np.isin(pts, grid.breaks)
    start_k = np.searchsorted(grid.breaks, pts)  # interval a breakpoint starts
    has_interior = np.array([len(grid.support[k]) > 2 for k in range(K)])
    k_of = grid.locate(times)
    at_node = np.array([column.get(float(t), -1) for t in times])
    by_component: dict = {}
    for row in rows:
        by_component.setdefault(row.component, []).append(row)
    out = {}
    for name, rws in by_component.items():
        con = model.find_component(name)
        loc = time_position(con, ds)
        active = {
            rest: [column[t] for t, cd in items if cd.active] for rest, items in rows_by_rest(con, ds, loc).items()
        }
        for row in rws:
            on = np.zeros(pts.size, bool)
            on[active.get(row.rest, [])] = True
            interior = np.zeros(K, bool)
            interior[node_k[on & ~is_break]] = True
            start = np.zeros(K + 1, bool)
            start[start_k[on & is_break]] = True
            new = np.where(has_interior, interior, start[:K])
            out[id(row)] = np.where(at_node >= 0, on[np.maximum(at_node, 0)], new[k_of])
    return [out[id(r)] for r in rows]


def variable_bounds(model, ds, keys, times):
    """``{key: (lb, ub)}`` arrays over ``times`` for Var series ``keys`` of set ``ds``:
    the bounds at the nearest node (NaN where none, or where that node is fixed)."""
    grid = get_grid(ds)
    pts = grid.points
    nearest = np.clip(np.searchsorted(pts, times), 0, pts.size - 1)
    left = np.clip(nearest - 1, 0, pts.size - 1)
    nearest = np.where(np.abs(pts[left] - times) < np.abs(pts[nearest] - times), left, nearest)
    column = grid.column
    exact = np.isin(times, pts)
    out = {}
    for var in model.component_objects(Var, descend_into=True):
        loc = time_position(var, ds)
        if loc is None or isinstance(var, DerivativeVar):
            continue
        series = {}
        name = var.name
        for idx, vd in var.items():
            rest, t = split_time(idx, loc)
            key = component_key(name, rest)
            if key not in keys:
                continue
            lb, ub, fx = series.setdefault(
                key, (np.full(pts.size, np.nan), np.full(pts.size, np.nan), np.zeros(pts.size, bool))
            )
            j = column[t]
            lb[j] = np.nan if vd.lb is None else vd.lb
            ub[j] = np.nan if vd.ub is None else vd.ub
            fx[j] = vd.fixed
        for key, (lb, ub, fx) in series.items():
            lo, hi = lb[nearest], ub[nearest]
            skip = exact & fx[nearest]
            out[key] = (np.where(skip, np.nan, lo), np.where(skip, np.nan, hi))
    return out
