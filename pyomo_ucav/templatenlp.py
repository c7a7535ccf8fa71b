"""The NLP of a discretised model assembled from compiled templates: no NL file.

PyNumero's ``PyomoNLP`` writes the discretised model as an NL file and lets
ASL evaluate it: every constraint at every node is written, read and
evaluated as its own expression. But the rows of an LGR transcription are a
handful of *templates* repeated over the nodes (paper eqs 29-31: the ODE
right-hand sides and path constraints at every collocation point), plus
linear collocation rows and a few boundary rows. :class:`TemplateNLP` builds
the same NLP from them:

* every row indexed by an LGR set that :class:`~pyomo_ucav.residuals.ConstraintTemplates`
  compiled (eqs 30-31 at the collocation points, and wherever else the row
  exists) is evaluated at all nodes of its set in one vectorised call, with
  its exact gradient and Hessian (:mod:`pyomo_ucav.autodiff`); the templates
  are compiled once per model structure and serve every mesh;
* every Integral over an LGR set (eq 33) is the quadrature of its integrand
  template, ``I = sum_p w_p phi(t_p)``; the objective and the other rows may
  use an integral linearly (a weighted sum of terms, as eq 12 is);
* a row whose body is a ``LinearExpression`` (the collocation rows of eq 29
  that ``pyomo_ucav.lgr`` writes, their terms as it built them, and any other) is
  read as its coefficients;
* an inequality row whose body is one free variable (a state bound written as a
  path constraint, ``x[t] <= x_max``) is that variable's bound: IPOPT sees no row
  and no slack for it (:meth:`TemplateNLP.bound_row_multipliers` reports its
  multiplier on the row);
* the rest (boundary conditions, links between phases, the objective) is
  compiled with derivatives for this model, as scalars.

The variables and rows are those ``PyomoNLP`` would have (the active rows but
the bound rows, the unfixed variables they use; fixed variables and mutable
parameters are data), in another order; the object implements the part of PyNumero's NLP
interface that ``CyIpoptNLP``, :class:`~pyomo_ucav.elimination.EliminatedNLP`
and :func:`pyomo_ucav.solver.solve` use, and :meth:`refresh` re-reads the
data, bounds and start point from the model for another solve.

Rows that are the same functions of other inputs (one aircraft's rows and
another's, :func:`_blocks`) are evaluated as one function on all their nodes.

Assumptions, checked on every mesh (a failure raises :class:`NotCompilable`
and :func:`pyomo_ucav.solver.solve` falls back to ``PyomoNLP``): a template
row is the same function of the variables at ``t`` at every ``t`` where it
exists, and so is an integrand (checked by structure, exact and cheaper than
Pyomo's own evaluation: at :data:`CHECK_NODES` nodes of every row and
integrand its expression must have the template's structure with the
variables of that node as leaves; the templates were checked so at three
times when built); the objective and the scalar rows are linear in the
integrals; the variables are continuous.
"""

from __future__ import annotations

import logging
import time
from typing import Any

import numpy as np
import scipy.sparse as sp
from pyomo.core import Constraint, Objective, maximize, value
from pyomo.core.expr.numeric_expr import LinearExpression

from .autodiff import compile_derivatives, structure_key
from .residuals import ConstraintTemplates, NotCompilable
from .indexing import join_time, time_items, time_position
from .transformation import collocation_terms, derivative_vars, get_grid, integrands, lgr_sets

logger = logging.getLogger("pyomo_ucav")

__all__ = ["TemplateNLP", "NotCompilable"]

#: nodes of every row (and integrand) where its structure is checked against its
#: template's on every mesh: the first, the last and evenly spread ones between
CHECK_NODES = 3
#: evaluate isomorphic blocks of a set's rows (one aircraft's and another's) as one
#: function on all their nodes (:func:`_blocks`)
FUSE = True
#: multiplier kinds of a Hessian entry: a row's, the objective factor's, an integral's
_ROW, _OBJECTIVE, _INTEGRAL = 0, 1, 2


def _cat(arrays):
    return np.concatenate(arrays).astype(np.int64) if arrays else np.zeros(0, np.int64)


def _blocks(tpl, exprs, leaf_key):
    """``(groups, rest)``: rows of a set that are the same functions of other inputs, as
    the rows of one aircraft and those of another are, grouped to be evaluated as one
    function on all their nodes at once (fewer numpy operations on longer arrays).

    Candidates: the values of the rows' other indices (``'leader'``). A value's rows are
    those whose indices hold it, labelled by their component and indices with the
    value blanked; values whose rows have the same labels form a class (the aircraft),
    and each value's rows, in label order, a block (a row holding two values of the
    class belongs to no block). The class covering the most rows whose blocks have one
    structure (:func:`~pyomo_ucav.autodiff.structure`: the same expressions of inputs
    paired by position) is used. ``groups``: ``[(blocks, maps)]``, ``maps[j]`` block
    ``j``'s input for each of block 0's; ``rest``: the other rows."""
    from .autodiff import structure

    rows = tpl.rows
    holding = {}
    for r, row in enumerate(rows):
        for v in set(row.rest):
            holding.setdefault(v, []).append(r)

    def label(r, v):
        return repr((rows[r].component, tuple("*" if x == v else x for x in rows[r].rest)))

    classes = {}
    for v, rs in holding.items():
        classes.setdefault(frozenset(label(r, v) for r in rs), []).append(v)
    best = None
    for values in classes.values():
        if len(values) < 2:
            continue
        members = set(values)
        blocks = [
            sorted((r for r in holding[v] if len(members & set(rows[r].rest)) == 1), key=lambda r, v=v: label(r, v))
            for v in values
        ]
        labels = [[label(r, v) for r in b] for b, v in zip(blocks, values)]
        if not blocks[0] or any(lb != labels[0] for lb in labels[1:]):
            continue
        size = sum(len(b) for b in blocks)
        if best is not None and size <= best[0]:
            continue
        sigs = [structure([exprs[r] for r in b], leaf_key) for b in blocks]
        if any(sg[0] != sigs[0][0] for sg in sigs[1:]):
            continue
        best = (size, blocks, [dict(zip(sigs[0][1], sg[1])) for sg in sigs])
    if best is None:
        return [], list(range(len(rows)))
    _, blocks, maps = best
    fused = {r for b in blocks for r in b}
    return [(blocks, maps)], [r for r in range(len(rows)) if r not in fused]


def _same_functions(parts) -> list:
    """Indices of ``parts`` grouped by the function they evaluate: the same compiled
    derivative code (one structure, `compile_derivatives`' cache: another phase's rows;
    each part's inputs are read in that code's order). A group is evaluated as one call
    on all its parts' nodes (fewer numpy operations on longer arrays)."""
    groups: dict = {}
    for i, part in enumerate(parts):
        groups.setdefault(id(part["derivs"]._into), []).append(i)
    return list(groups.values())


def _spread(nodes):
    """:data:`CHECK_NODES` of ``nodes`` (node indices): the first, the last, evenly between."""
    if not len(nodes):
        return []
    return sorted({int(nodes[k]) for k in np.linspace(0, len(nodes) - 1, CHECK_NODES).round().astype(int)})


def _with_data(pattern, data, out=None):
    """``out`` (or a copy of the COO ``pattern``) holding ``data``."""
    target = pattern.copy() if out is None else out
    target.data = data
    return target


def _component_data(model, name, rest):
    comp = model.find_component(name)
    return comp[rest[0] if len(rest) == 1 else rest] if rest else comp


class _Data:
    """Where the inputs of a compiled function come from: a column of x, or a constant.

    ``cols`` (n_in, n_pt) int, -1 for a constant; ``objs`` the same shape of the Pyomo
    objects (None where there is none), read by :meth:`read` into ``const``.
    """

    def __init__(self, objs):
        self.objs = objs
        self.cols = np.full(objs.shape, -1, dtype=np.int64)
        self.const = np.full(objs.shape, np.nan)

    def read(self):
        """Constants from the objects: values of fixed variables and parameters."""
        flat, out = self.objs.ravel(), self.const.ravel()
        for k in np.flatnonzero(self.cols.ravel() < 0):
            o = flat[k]
            if o is not None:
                v = o.value
                out[k] = np.nan if v is None else float(v)
        self._mask = self.cols >= 0

    def inputs(self, x):
        v = self.const.copy()
        v[self._mask] = x[self.cols[self._mask]]
        return v


#: Python numbers a linear row's constant may be (anything else is evaluated at refresh)
_NUMBERS = (float, int)


def _layout(tpl) -> list:
    """``[(blocks, maps, with_integrals)]``: the parts a set's rows are evaluated in, each
    group of isomorphic row blocks (one aircraft's rows, :func:`_blocks`; found once per
    template) and then the other rows with the integrands."""
    exprs, leaf_key = tpl.nlp_source()  # built once; it also adds the NLP's slots
    if tpl.blocks is None:
        tpl.blocks = _blocks(tpl, exprs, leaf_key) if FUSE else ([], list(range(len(tpl.rows))))
    groups, rest_rows = tpl.blocks
    parts = [(blocks, maps, False) for blocks, maps in groups]
    if rest_rows or tpl.integrals:
        parts.append(([rest_rows], [{}], True))
    return parts


def _part_rows(tpl, blocks, with_integrals) -> list:
    """The template rows a part's function computes: its first block's rows, then the
    integrands (numbered after the rows) if it carries them."""
    first = len(tpl.rows)
    n_int = len(tpl.integrals) if with_integrals else 0
    return list(blocks[0]) + list(range(first, first + n_int))


def generate_code(templates: ConstraintTemplates) -> None:
    """Compile ahead the derivative functions of the set rows a :class:`TemplateNLP` of a
    model with ``templates`` evaluates (its parts, :func:`_layout`), kept on the templates
    and by structure (:mod:`~pyomo_ucav.autodiff`'s cache): a TemplateNLP of any mesh of
    the structure then only assembles. No model is read and nothing is left to collect;
    the scalar rows (the objective's) are compiled with the NLP."""
    for tpl in templates.sets.values():
        for blocks, _, with_integrals in _layout(tpl):
            tpl.nlp_functions(_part_rows(tpl, blocks, with_integrals))


class TemplateNLP:
    """The NLP of ``model`` (discretised by ``pyomo_ucav.lgr``) from ``templates``.

    Parameters
    ----------
    model : the discretised model, initialised.
    templates : :class:`~pyomo_ucav.residuals.ConstraintTemplates` of a model of the
        same structure (any mesh); built from ``model`` if None.
    """

    def __init__(self, model, templates: ConstraintTemplates | None = None):
        t0 = time.perf_counter()
        self.model = model
        self.templates = ConstraintTemplates(model) if templates is None else templates
        objs = list(model.component_data_objects(Objective, active=True))
        if len(objs) != 1:
            raise NotCompilable("TemplateNLP needs exactly one active objective, found %d" % len(objs))
        self._objective = objs[0]
        self._sign = -1.0 if self._objective.sense == maximize else 1.0
        self._vars: list = []
        self._col: dict = {}
        self._cons: list = []
        self._row: dict = {}
        self._glb: list = []
        self._gub: list = []
        # Jacobian entries: row, column, and where the value is in the stacked outputs
        self._jr: list = []
        self._jc: list = []
        self._js: list = []
        # Hessian entries: lower-triangle row and column, output, multiplier kind and
        # index (a row, OBJECTIVE, or an integral), weight
        self._hr: list = []
        self._hc: list = []
        self._hs: list = []
        self._hk: list = []
        self._hm: list = []
        self._hw: list = []
        self._objgrad: list = []  # (column, output) of the objective's direct gradient
        self._data_vars: dict = {}  # the fixed variables the NLP reads as constants
        self._src_offset = 0  # where the next part's outputs start
        self._n_integrals = 0
        covered: set = set()
        # the active rows, each standardised once: ``_std[id] = (lb, body, ub)``, bounds evaluated
        self._active = list(model.component_data_objects(Constraint, active=True, descend_into=True))
        self._std = {id(cd): cd.to_bounded_expression(True) for cd in self._active}
        self._bound_rows = self._find_bound_rows(model, covered)
        self._sets = [part for ds in lgr_sets(model) for part in self._set_parts(model, ds, covered)]
        self._linear = self._linear_part(model, covered)
        self._scalar = self._scalar_part(model, covered)
        self._finish()
        del self._std, self._active  # only the build reads them
        self.build_time = time.perf_counter() - t0
        logger.debug("TemplateNLP: %d x %d in %.3f s", self.n_primals(), self.n_constraints(), self.build_time)

    # -- numbering ---------------------------------------------------------------------
    def _column(self, var) -> int:
        key = id(var)
        col = self._col.get(key)
        if col is None:
            if not var.is_continuous():
                raise NotCompilable("variable %s is not continuous" % var.name)
            col = self._col[key] = len(self._vars)
            self._vars.append(var)
        return col

    def _add_rows(self, cds):
        """Number the rows ``cds``, their bounds from their standardisation (``cd.lb`` and
        ``cd.ub`` would standardise each row twice more)."""
        base = len(self._cons)
        row, cons, std = self._row, self._cons, self._std
        for n, cd in enumerate(cds):
            row[id(cd)] = base + n
            cons.append(cd)
            lb, _, ub = std[id(cd)]
            self._glb.append(-np.inf if lb is None else float(lb))
            self._gub.append(np.inf if ub is None else float(ub))
        return base

    # -- rows that are bounds --------------------------------------------------------------
    def _find_bound_rows(self, model, covered) -> list:
        """``[ConstraintData]`` of the inequality rows whose body is one free variable, as a
        state bound written as a path constraint is (``x[t] <= x_max``): IPOPT gets them as
        that variable's bounds (no row, no slack: a smaller KKT system; :meth:`refresh`
        reads them), their multipliers are the variable's bound multipliers
        (:meth:`bound_row_multipliers`). Not a derivative variable's (it would no longer
        be eliminable) and not an equality (a fixed variable: kept a row)."""
        derivative = {id(v) for ds in lgr_sets(model) for d in derivative_vars(model, ds) for v in d.values()}
        out = []
        for cd in self._active:
            if cd.equality:
                continue
            body = self._std[id(cd)][1]
            if (
                getattr(body, "is_variable_type", None) is not None
                and body.is_variable_type()
                and not body.fixed
                and body.is_continuous()
                and id(body) not in derivative
            ):
                out.append(cd)
                covered.add(id(cd))
        return out

    def _bound_sides(self):
        """``(row, column, sets upper, sets lower)`` of every bound row: the sides where the
        row's bound is the variable's (its own bound is not tighter)."""
        for (cd, col), (lb, ub) in zip(self._bound_cols, self._bound_values):
            yield cd, col, ub is not None and float(ub) <= self._xu[col], lb is not None and float(lb) >= self._xl[col]

    def bound_row_multipliers(self, zl, zu):
        """``([(ConstraintData, multiplier)], zl, zu)``: the bound rows' multipliers from the
        bound multipliers ``zl``, ``zu`` (>= 0, this NLP's columns), and these without them,
        as an NLP with the rows as rows would report them. A row's multiplier is that of the
        bound it sets (``zu - zl`` for a row body ``x``, Pyomo's sign as PyNumero's duals); a
        side where the variable's own bound is tighter keeps its multiplier."""
        zl, zu = np.array(zl, dtype=float), np.array(zu, dtype=float)
        out = []
        for cd, col, upper, lower in self._bound_sides():
            y = 0.0
            if upper:
                y += zu[col]
                zu[col] = 0.0
            if lower:
                y -= zl[col]
                zl[col] = 0.0
            out.append((cd, float(y)))
        return out, zl, zu

    def bound_row_starts(self, dual, zl, zu):
        """The bound multipliers ``zl``, ``zu`` of a warm start with the bound rows'
        multipliers from ``dual`` (a suffix) added where each row sets its variable's bound
        (the inverse of :meth:`bound_row_multipliers`)."""
        zl, zu = np.array(zl, dtype=float), np.array(zu, dtype=float)
        for cd, col, upper, lower in self._bound_sides():
            y = float(dual.get(cd, 0.0))
            if y > 0 and upper:
                zu[col] += y
            elif y < 0 and lower:
                zl[col] -= y
        return zl, zu

    # -- the rows of one LGR set ---------------------------------------------------------
    def _set_parts(self, model, ds, covered) -> list:
        """The parts of one set: each group of isomorphic row blocks (one aircraft's rows,
        :func:`_blocks`) as one part evaluated on all blocks' nodes at once, then the
        other rows with the integrands."""
        tpl = self.templates.sets.get(ds.name)
        if tpl is None:
            raise NotCompilable("no templates for set %s" % ds.name)
        layout = _layout(tpl)  # first: the NLP's source adds the templates' own slots
        grid = get_grid(ds)
        pts = [float(p) for p in grid.points]
        P = len(pts)
        column = grid.column
        # the rows that exist at each node
        nrow = len(tpl.rows)
        exists = np.zeros((nrow, P), bool)
        row_cds = [[None] * P for _ in range(nrow)]
        by_comp: dict = {}
        for r, row in enumerate(tpl.rows):
            by_comp.setdefault(row.component, []).append(r)
        for name, rs in by_comp.items():
            con = model.find_component(name)
            if con is None:
                raise NotCompilable("the model has no constraint %r" % name)
            loc = time_position(con, ds)
            want = {tpl.rows[r].rest: r for r in rs}
            for rest, t, cd in time_items(con, loc):
                row_at, p_at = want.get(rest), column.get(t)
                if row_at is None or p_at is None or not cd.active or id(cd) in covered:
                    continue
                exists[row_at, p_at] = True
                row_cds[row_at][p_at] = cd
        times_q, weights = grid.quadrature()
        wq = np.zeros(P)
        for t, wt in zip(times_q, weights):
            wq[column[float(t)]] += float(wt)
        setinfo = {
            "ds": ds,
            "tpl": tpl,
            "pts": pts,
            "exists": exists,
            "row_cds": row_cds,
            "wq": wq,
            "slots": {s.key: s for s in tpl.slots},
        }
        return [self._part(model, setinfo, blocks, maps, wi, covered) for blocks, maps, wi in layout]

    def _part(self, model, info, blocks, maps, with_integrals, covered):
        """One compiled function over ``k = len(blocks)`` aligned row blocks: its nodes are
        the set's nodes once per block (block-major); ``maps[j]`` names block ``j``'s input
        for each of block 0's (:func:`_blocks`)."""
        tpl, ds, pts = info["tpl"], info["ds"], info["pts"]
        P, k = len(pts), len(blocks)
        nrow = len(blocks[0])
        integrals = list(tpl.integrals) if with_integrals else []
        indices = _part_rows(tpl, blocks, with_integrals)
        derivs = tpl.nlp_functions(indices)
        PP = k * P
        # the object of every input at every node of every block
        objs = np.empty((len(derivs.inputs), PP), dtype=object)
        data_of = info.setdefault("data_of", {})  # a component's data by index, read once per set
        for i, key in enumerate(derivs.inputs):
            for j in range(k):
                s = info["slots"][maps[j].get(key, key)]
                cols = slice(j * P, (j + 1) * P)
                if s.kind == "scalar":
                    comp = model.find_component(s.key)
                    if comp is None:
                        raise NotCompilable("the model has no component %r" % s.key)
                    objs[i, cols] = comp
                    continue
                hit = data_of.get(s.component)
                if hit is None:
                    comp = model.find_component(s.component)
                    hit = data_of[s.component] = (dict(comp.items()), time_position(comp, ds))
                by_index, loc = hit
                get, rest = by_index.get, s.rest
                objs[i, cols] = [get(join_time(rest, loc, t)) for t in pts] if rest else [get(t) for t in pts]
        data = _Data(objs)
        exists = np.zeros((nrow, PP), bool)
        row_cds = [[None] * PP for _ in range(nrow)]
        for j, block in enumerate(blocks):
            for n, r in enumerate(block):
                exists[n, j * P : (j + 1) * P] = info["exists"][r]
                row_cds[n][j * P : (j + 1) * P] = info["row_cds"][r]
        wq = np.concatenate([info["wq"]] + [np.zeros(P)] * (k - 1)) if integrals else np.zeros(PP)
        # which inputs are used where: by rows that exist there, by the integrands' nodes
        used = np.zeros(objs.shape, bool)
        for e in range(nrow + len(integrals)):
            on = exists[e] if e < nrow else wq != 0
            dep = np.array(derivs.depends[e], dtype=np.int64)
            if dep.size and on.any():
                used[np.ix_(dep, np.flatnonzero(on))] = True
        col_of, new_column, data_vars = self._col.get, self._column, self._data_vars
        for i in range(objs.shape[0]):  # row-major, as the columns were always numbered
            cs = np.flatnonzero(used[i])
            row, found = objs[i], []
            for c in cs:
                o = row[c]
                if o is None:
                    raise NotCompilable("%s has no variable at t = %r" % (derivs.inputs[i], pts[c % P]))
                if not o.is_variable_type():
                    found.append(-1)
                elif o.fixed:
                    data_vars[id(o)] = o
                    found.append(-1)
                else:
                    col = col_of(id(o))
                    found.append(new_column(o) if col is None else col)
            if cs.size:
                data.cols[i, cs] = found
        data.read()
        # rows: numbering, bounds, and their Jacobian and Hessian entries
        rows_of = np.full((nrow, PP), -1, dtype=np.int64)
        for n in range(nrow):
            ps = np.flatnonzero(exists[n])
            if not ps.size:
                continue
            cds = [row_cds[n][c] for c in ps]
            covered.update(id(cd) for cd in cds)
            base = self._add_rows(cds)
            rows_of[n, ps] = base + np.arange(ps.size)
        part = {
            "ds": ds,
            "derivs": derivs,
            "data": data,
            "P": PP,
            "nrow": nrow,
            "integrals": integrals,
            "exists": exists,
            "rows_of": rows_of,
            "wq": wq,
            "quad": np.flatnonzero(wq != 0),
            "row_cds": row_cds,
            "signatures": [tpl.signatures[e] for e in indices],
            "pts": pts,
        }
        self._template_entries(part)
        self._check_set(part)
        return part

    def _template_entries(self, part):
        derivs, data, P = part["derivs"], part["data"], part["P"]
        exists, rows_of, nrow = part["exists"], part["rows_of"], part["nrow"]
        src0 = self._src_offset  # this part's outputs (n_out, P) start here, row-major
        cols = data.cols
        for r in range(nrow):
            ps = np.flatnonzero(exists[r])
            if not ps.size:
                continue
            rr = rows_of[r, ps]
            for i, o in derivs.gradients[r]:
                c = cols[i, ps]
                k = c >= 0
                self._jr.append(rr[k])
                self._jc.append(c[k])
                self._js.append(src0 + o * P + ps[k])
            for i, j, o in derivs.hessians[r]:
                self._hess_entries(cols[i, ps], cols[j, ps], i != j, src0 + o * P + ps, _ROW, rr)
        # the integrals: the pattern of their gradients, their Hessians times their multiplier
        wq = part["wq"]
        on = np.flatnonzero(wq != 0)
        part["integral_grads"] = []
        for n in range(len(part["integrals"])):
            e = nrow + n
            g_cols, g_src, g_w = [np.zeros(0, np.int64)], [np.zeros(0, np.int64)], [np.zeros(0)]
            for i, o in derivs.gradients[e]:
                c = cols[i, on]
                k = c >= 0
                g_cols.append(c[k])
                g_src.append(src0 + o * P + on[k])
                g_w.append(wq[on[k]])
            ucols, inv = np.unique(np.concatenate(g_cols), return_inverse=True)
            part["integral_grads"].append((ucols, inv, np.concatenate(g_src), np.concatenate(g_w)))
            number = np.full(on.size, self._n_integrals + n)
            for i, j, o in derivs.hessians[e]:
                self._hess_entries(
                    cols[i, on], cols[j, on], i != j, src0 + o * P + on, _INTEGRAL, number, weight=wq[on]
                )
        self._n_integrals += len(part["integrals"])
        self._src_offset += derivs.n_outputs * P

    def _hess_entries(self, ca, cb, distinct, src, kind, index, weight=None):
        """Lower-triangle Hessian entries ``(max, min)`` of columns ``ca``, ``cb`` with
        multiplier ``kind``/``index`` (arrays over the entries) and ``weight``."""
        k = (ca >= 0) & (cb >= 0)
        ca, cb = ca[k], cb[k]
        w = np.ones(ca.size) if weight is None else np.asarray(weight, float)[k]
        if distinct:
            w = np.where(ca == cb, 2.0 * w, w)  # two inputs, one variable: H_ab + H_ba
        self._hr.append(np.maximum(ca, cb))
        self._hc.append(np.minimum(ca, cb))
        self._hs.append(np.asarray(src)[k])
        self._hk.append(np.full(ca.size, kind, dtype=np.int8))
        self._hm.append(np.asarray(index, dtype=np.int64)[k])
        self._hw.append(w)

    def _check_set(self, part):
        """Every row's structure at :data:`CHECK_NODES` nodes, and every integrand's at as
        many quadrature nodes, against its template's (:func:`~pyomo_ucav.autodiff.structure_key`):
        the same nodes, constants and functions, each leaf the input the template reads
        at that node. Equal structures are the same function, so the template is exact
        there; a time written into a row (a constant that changes), a variable of another
        node or a rule that branches on t shows as another structure."""
        derivs, data = part["derivs"], part["data"]
        objs, nrow = data.objs, part["nrow"]

        def check(expr, e, p, what):
            names = {}
            for i in derivs.depends[e]:
                if objs[i, p] is not None:
                    names[id(objs[i, p])] = derivs.inputs[i]

            def leaf_key(leaf):
                if id(leaf) not in names:
                    raise NotCompilable("%s uses %s, which its template does not read there" % (what, leaf.name))
                return names[id(leaf)], None

            if structure_key([expr], leaf_key, tags=False)[0] != part["signatures"][e]:
                raise NotCompilable(
                    "%s is not its template's function there (a time written "
                    "into it, or a rule that branches on t?)" % what
                )

        for r in range(nrow):
            for p in _spread(np.flatnonzero(part["exists"][r])):
                cd = part["row_cds"][r][p]
                check(cd.body, r, p, cd.name)
        rules = {name: (rule, loc) for name, rule, loc in integrands(part["ds"])}
        pts = part["pts"]
        for n, (name, rest) in enumerate(part["integrals"]):
            rule, loc = rules[name]
            block = self.model.find_component(name).parent_block()
            for p in _spread(part["quad"]):
                expr = rule(block, *(rest[:loc] + (float(pts[p]),) + rest[loc:]))
                check(expr, nrow + n, p, "the integrand of %s at t = %r" % (name, float(pts[p])))

    # -- linear rows ------------------------------------------------------------------------
    def _linear_part(self, model, covered):
        # the collocation rows (eq 29) as `pyomo_ucav.lgr` wrote them: their terms known
        written = {}
        for ds in lgr_sets(model):
            written.update(collocation_terms(ds))
        cds, bodies = [], []
        for cd in self._active:
            body = self._std[id(cd)][1]
            if id(cd) not in covered and type(body) is LinearExpression:
                cds.append(cd)
                bodies.append(body)
        base = self._add_rows(cds)
        # every row's terms in one flat list, then each variable's column found once (a
        # collocation row's state values are in N + 1 rows); columns in order of appearance
        const, const_exprs = np.zeros(len(cds)), []  # constants that are not numbers: read at refresh
        flat_v, flat_c, lens = [], [], []
        for n, (cd, body) in enumerate(zip(cds, bodies)):
            covered.add(id(cd))
            known = written.get(id(body))
            if known is not None and known[0] is body:  # coefficients floats, constant 0
                vs, cs = known[1], known[2]
            else:
                c0 = body.constant
                if type(c0) in _NUMBERS:
                    const[n] = c0
                else:
                    const_exprs.append((n, c0))
                vs = list(body.linear_vars)
                cs = [c if type(c) is float else float(value(c)) for c in body.linear_coefs]
            flat_v.extend(vs)
            flat_c.extend(cs)
            lens.append(len(vs))
        ids = [id(v) for v in flat_v]
        col_of, new_column, column = self._col.get, self._column, {}
        for key, v in dict(zip(ids, flat_v)).items():
            if v.fixed:  # a datum: its terms go into the row's constant at every refresh
                self._data_vars[key] = v
                column[key] = -1
            else:
                c = col_of(key)
                column[key] = new_column(v) if c is None else c
        cols = np.fromiter((column[k] for k in ids), np.int64, len(ids))
        rows = np.repeat(np.arange(len(cds), dtype=np.int64), lens)
        coefs = np.array(flat_c, dtype=float)
        free = cols >= 0
        return {
            "cds": cds,
            "rows": np.arange(base, base + len(cds), dtype=np.int64),
            "jac": (rows[free], cols[free], coefs[free]),
            "const": const,
            "const_exprs": const_exprs,
            "fixed": (rows[~free], coefs[~free], [flat_v[i] for i in np.flatnonzero(~free)]),
        }

    def _linear_constants(self):
        """Per linear row, its constant plus the terms of its fixed variables (at their
        current values: the data a refresh reads)."""
        lin = self._linear
        const = lin["const"].copy()
        for n, c0 in lin["const_exprs"]:
            const[n] = float(value(c0))
        rows, coefs, fixed = lin["fixed"]
        if rows.size:
            vals = np.array([v.value for v in fixed], dtype=float)
            const += np.bincount(rows, weights=coefs * vals, minlength=const.size)
        return const

    def linear_row_constants(self, rows) -> np.ndarray:
        """The constants ``c`` of rows ``rows`` (this NLP's numbering) written ``a^T x + c``:
        a linear row's, with its fixed variables' terms at their current values (exact, no
        evaluation); NaN for a row that is not linear."""
        rows = np.asarray(rows, dtype=np.int64)
        lin = self._linear["rows"]
        out = np.full(rows.size, np.nan)
        if lin.size:
            k = rows - lin[0]  # the linear rows are numbered in one block
            inside = (k >= 0) & (k < lin.size)
            out[inside] = self._lin_const[k[inside]]
        return out

    # -- everything else: the objective and the scalar rows ------------------------------
    def _scalar_part(self, model, covered):
        cds = [cd for cd in self._active if id(cd) not in covered]
        integrals, n = {}, 0
        for part in self._sets:
            for name, rest in part["integrals"]:
                integrals[id(_component_data(model, name, rest))] = ("integral", n)
                n += 1
        leaves = {}

        def leaf_key(leaf):
            leaves[id(leaf)] = leaf
            return id(leaf), None

        exprs = [self._objective.expr] + [cd.body for cd in cds]
        derivs = compile_derivatives(exprs, leaf_key, extra_leaves=integrals)
        if logger.isEnabledFor(logging.DEBUG):
            from collections import Counter

            logger.debug(
                "TemplateNLP: %d scalar rows (%s), %d operations",
                len(cds),
                dict(Counter(cd.parent_component().name for cd in cds)),
                derivs.n_operations,
            )
        base = self._add_rows(cds)
        covered.update(id(cd) for cd in cds)
        n_in = len(derivs.inputs)
        objs = np.empty((n_in, 1), dtype=object)
        integral_of = np.full(n_in, -1, dtype=np.int64)
        for i, key in enumerate(derivs.inputs):
            if isinstance(key, tuple):
                integral_of[i] = key[1]
            else:
                objs[i, 0] = leaves[key]
        data = _Data(objs)
        for i in range(n_in):
            o = objs[i, 0]
            if o is not None and o.is_variable_type():
                if o.fixed:
                    self._data_vars[id(o)] = o
                else:
                    data.cols[i, 0] = self._column(o)
        src0 = self._src_offset
        coef = []  # (integral number, output of d objective / d I)
        for e in range(len(exprs)):
            row = base + e - 1
            for i, o in derivs.gradients[e]:
                if integral_of[i] >= 0:
                    if e > 0:
                        raise NotCompilable("row %s uses an integral" % cds[e - 1].name)
                    coef.append((int(integral_of[i]), src0 + o))
                    continue
                c = data.cols[i, 0]
                if c < 0:
                    continue
                if e == 0:
                    self._objgrad.append((c, src0 + o))
                else:
                    self._jr.append(np.array([row]))
                    self._jc.append(np.array([c]))
                    self._js.append(np.array([src0 + o]))
            for i, j, o in derivs.hessians[e]:
                if integral_of[i] >= 0 or integral_of[j] >= 0:
                    raise NotCompilable("the objective is not linear in the integrals")
                self._hess_entries(
                    data.cols[i, :1],
                    data.cols[j, :1],
                    i != j,
                    np.array([src0 + o]),
                    _OBJECTIVE if e == 0 else _ROW,
                    np.array([row]),
                )
        self._src_offset += derivs.n_outputs
        return {
            "derivs": derivs,
            "data": data,
            "coef": coef,
            "integral_of": integral_of,
            "rows": np.arange(base, base + len(cds), dtype=np.int64),
        }

    # -- the fixed structure -----------------------------------------------------------------
    def _finish(self):
        self._bound_cols = [(cd, self._column(self._std[id(cd)][1])) for cd in self._bound_rows]
        n, m = len(self._vars), len(self._cons)
        self._n, self._m = n, m
        nn = max(n, 1)
        self._glb, self._gub = np.array(self._glb, float), np.array(self._gub, float)
        lin_r, lin_c, lin_v = self._linear["jac"]
        jr = np.concatenate([_cat(self._jr), self._linear["rows"][lin_r]])
        jc = np.concatenate([_cat(self._jc), lin_c])
        self._jsrc = _cat(self._js)
        self._lin_jac = lin_v
        keys, self._jtarget = np.unique(jr * nn + jc, return_inverse=True)
        self._jac = sp.coo_matrix((np.zeros(keys.size), (keys // nn, keys % nn)), shape=(m, n))
        hr, hc = _cat(self._hr), _cat(self._hc)
        self._hsrc, self._hidx = _cat(self._hs), _cat(self._hm)
        self._hkind = np.concatenate(self._hk) if self._hk else np.zeros(0, np.int8)
        self._hweight = np.concatenate(self._hw) if self._hw else np.zeros(0)
        keys, self._htarget = np.unique(hr * nn + hc, return_inverse=True)
        lr, lc = keys // nn, keys % nn
        self._hlow = keys.size
        self._hoff = np.flatnonzero(lr != lc)
        self._hess = sp.coo_matrix(
            (
                np.zeros(keys.size + self._hoff.size),
                (np.concatenate([lr, lc[self._hoff]]), np.concatenate([lc, lr[self._hoff]])),
            ),
            shape=(n, n),
        )
        og = np.array(self._objgrad, dtype=np.int64).reshape(-1, 2)
        self._og_cols, self._og_src = og[:, 0], og[:, 1]
        self._int_grads = [g for part in self._sets for g in part["integral_grads"]]
        self._groups = _same_functions(self._sets) if FUSE else [[i] for i in range(len(self._sets))]
        self._y = np.zeros(m)
        self._sigma = 1.0
        self.refresh()

    # -- data from the model ---------------------------------------------------------------
    def stale(self) -> str | None:
        """Why this NLP no longer fits its model (None if it does): a variable fixed or
        freed since the build, a row deactivated or added, the objective changed."""
        if any(v.fixed for v in self._vars):
            return "a variable of the NLP was fixed after the build"
        if any(not v.fixed for v in self._data_vars.values()):
            return "a datum (fixed variable) was freed after the build"
        if not self._objective.active or any(not c.active for c in self._cons + self._bound_rows):
            return "a row or the objective was deactivated after the build"
        n = sum(1 for _ in self.model.component_data_objects(Constraint, active=True, descend_into=True))
        if n != self._m + len(self._bound_rows):
            return "the model has %d active rows, its NLP %d and %d bound rows" % (n, self._m, len(self._bound_rows))
        return None

    def _start_values(self):
        return np.array([0.0 if v.value is None else float(v.value) for v in self._vars])

    def refresh(self):
        """Data (fixed variables, parameters), bounds and the start point read from the
        model again: this NLP for the model as it is now. Its structure (which
        variables are fixed, which rows are active) must not have changed."""
        for part in self._sets:
            part["data"].read()
        self._scalar["data"].read()
        self._lin_const = self._linear_constants()
        self._xl = np.array([-np.inf if v.lb is None else float(v.lb) for v in self._vars])
        self._xu = np.array([np.inf if v.ub is None else float(v.ub) for v in self._vars])
        self._bound_values = []
        for cd, col in self._bound_cols:  # a bound row tightens its variable's bounds
            lb, _, ub = cd.to_bounded_expression(True)
            self._bound_values.append((lb, ub))
            if lb is not None:
                self._xl[col] = max(self._xl[col], float(lb))
            if ub is not None:
                self._xu[col] = min(self._xu[col], float(ub))
        self._x0 = self._start_values()
        self._x = self._x0.copy()
        self._at_point = None  # `_evaluate`'s result at the current point
        self._group_out = {}

    # -- evaluation ----------------------------------------------------------------------------
    def _evaluate(self):
        """Values (``g``, ``f``, integrals ``I``) and the stacked outputs ``src`` (first and
        second derivatives) of every compiled function at the current point, in one pass
        (cached until the point moves). A request for values alone computes the derivatives
        too: IPOPT asks for them at nearly every point whose values it asked for, and the
        compiled derivative function, which yields the values as well, takes less time than
        the values-only one (issue 9, stop 28: the four race problems' evaluations 12.8 ->
        6.6 ms per solve on Bryson-Denham, 3.5 -> 2.7 on the hyper-sensitive problem, 15.8
        -> 12.0 on Goddard, 7.0 -> 5.2 on the brachistochrone; offline case 1 the same
        iterations and optimum, to all digits)."""
        if self._at_point is not None:
            return self._at_point
        x = self._x
        n_sets = len(self._sets)
        chunks: list[Any] = [None] * n_sets  # per set part: its Jacobian entries, its row values
        set_vals: list[Any] = [None] * n_sets
        integrals: list[np.ndarray] = []
        for group in self._groups:  # parts of one function (another phase's rows): one call
            parts = [self._sets[i] for i in group]
            derivs = parts[0]["derivs"]
            ins = [part["data"].inputs(x) for part in parts]
            inputs = ins[0] if len(ins) == 1 else np.concatenate(ins, axis=1)
            ends = np.cumsum([0] + [part["P"] for part in parts])
            out = self._group_out.get(group[0])
            if out is None:
                out = self._group_out[group[0]] = np.empty((derivs.n_outputs, ends[-1]))
            derivs.into(list(inputs), out)
            vals = out[derivs.values]
            for i, a, b in zip(group, ends[:-1], ends[1:]):
                chunks[i] = out[:, a:b].ravel()
                set_vals[i] = vals[:, a:b]
        for part, vals in zip(self._sets, set_vals):
            nrow = part["nrow"]
            q = part["quad"]
            integrals.append(vals[nrow:, q] @ part["wq"][q])
        I = np.concatenate(integrals) if integrals else np.zeros(0)
        sc = self._scalar
        s_in = sc["data"].inputs(x)[:, 0]
        k = sc["integral_of"] >= 0
        s_in[k] = I[sc["integral_of"][k]]
        s_out = sc["derivs"].into(list(s_in), np.empty(sc["derivs"].n_outputs))
        g = np.empty(self._m)
        for part, vals in zip(self._sets, set_vals):
            ro = part["rows_of"]
            on = ro >= 0
            g[ro[on]] = vals[: ro.shape[0]][on]
        lin = self._linear
        if lin["rows"].size:
            r, c, v = lin["jac"]
            g[lin["rows"]] = (
                np.bincount(r, weights=v * x[c], minlength=lin["rows"].size).astype(float) + self._lin_const
            )
        dv = sc["derivs"].values
        g[sc["rows"]] = s_out[dv[1:]]
        res = {"g": g, "f": self._sign * s_out[dv[0]], "I": I, "src": np.concatenate(chunks + [s_out])}
        self._at_point = res
        return res

    def _checked(self, arr, what):
        if not np.all(np.isfinite(arr)):
            from pyomo.contrib.pynumero.exceptions import PyNumeroEvaluationError

            raise PyNumeroEvaluationError("TemplateNLP: %s not finite at the point" % what)
        return arr

    # -- the PyNumero NLP interface ------------------------------------------------------------
    def n_primals(self):
        return self._n

    def n_constraints(self):
        return self._m

    def init_primals(self):
        return self._x0.copy()

    def init_duals(self):
        return np.zeros(self._m)

    def primals_lb(self):
        return self._xl.copy()

    def primals_ub(self):
        return self._xu.copy()

    def constraints_lb(self):
        return self._glb.copy()

    def constraints_ub(self):
        return self._gub.copy()

    def get_obj_scaling(self):
        sf = self.model.component("scaling_factor")
        return None if sf is None else sf.get(self._objective, 1.0)

    def get_primals_scaling(self):
        sf = self.model.component("scaling_factor")
        return None if sf is None else np.array([sf.get(v, 1.0) for v in self._vars])

    def get_constraints_scaling(self):
        sf = self.model.component("scaling_factor")
        return None if sf is None else np.array([sf.get(c, 1.0) for c in self._cons])

    def set_primals(self, x):
        x = np.asarray(x, dtype=float)
        if not np.array_equal(x, self._x):
            self._x = x.copy()
            self._at_point = None  # `_evaluate`'s result at the current point

    def get_primals(self):
        return self._x.copy()

    def set_duals(self, y):
        self._y = np.asarray(y, dtype=float).copy()

    def set_obj_factor(self, factor):
        self._sigma = float(factor)

    def evaluate_objective(self):
        return float(self._checked(np.array([self._evaluate()["f"]]), "the objective")[0])

    def evaluate_constraints(self, out=None):
        g = self._checked(self._evaluate()["g"], "the constraints")
        if out is not None:
            out[:] = g
            return out
        return g.copy()

    def evaluate_grad_objective(self, out=None):
        src = self._evaluate()["src"]
        grad = np.bincount(self._og_cols, weights=src[self._og_src], minlength=self._n).astype(float)
        for n, o in self._scalar["coef"]:
            ucols, inv, isrc, w = self._int_grads[n]
            grad[ucols] += src[o] * np.bincount(inv, weights=w * src[isrc], minlength=ucols.size)
        grad = self._checked(self._sign * grad, "the objective gradient")
        if out is not None:
            out[:] = grad
            return out
        return grad

    def evaluate_jacobian(self, out=None):
        src = self._evaluate()["src"]
        raw = np.concatenate([src[self._jsrc], self._lin_jac])
        data = self._checked(
            np.bincount(self._jtarget, weights=raw, minlength=self._jac.nnz).astype(float), "the Jacobian"
        )
        return _with_data(self._jac, data, out)

    def evaluate_hessian_lag(self, out=None):
        src = self._evaluate()["src"]
        obj = self._sigma * self._sign
        mu = np.zeros(max(self._n_integrals, 1))  # d L / d I_n
        for n, o in self._scalar["coef"]:
            mu[n] += obj * src[o]
        y = np.concatenate([self._y, [0.0]])  # (a row index is never the padding)
        mult = np.select(
            [self._hkind == _ROW, self._hkind == _INTEGRAL],
            [y[np.where(self._hkind == _ROW, self._hidx, -1)], mu[np.where(self._hkind == _INTEGRAL, self._hidx, 0)]],
            obj,
        )
        low = np.bincount(self._htarget, weights=mult * self._hweight * src[self._hsrc], minlength=self._hlow).astype(
            float
        )
        data = np.concatenate([low, low[self._hoff]])
        return _with_data(self._hess, self._checked(data, "the Hessian"), out)

    # -- Pyomo side ---------------------------------------------------------------------
    def get_pyomo_variables(self):
        return list(self._vars)

    def get_pyomo_constraints(self):
        return list(self._cons)

    def get_pyomo_objective(self):
        return self._objective

    def get_primal_indices(self, variables):
        return [self._col[id(v)] for v in variables]

    def get_constraint_indices(self, constraints):
        return [self._row[id(c)] for c in constraints]
