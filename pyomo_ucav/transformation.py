"""``TransformationFactory('pyomo_ucav.lgr')``: LGR collocation of a pyomo.dae model.

Mirrors ``dae.collocation``'s pipeline (add points, expand components, build
``<d>_disc_eq`` for every DerivativeVar, rebuild Integrals) with three
differences: every mesh interval has its own degree, points are added exactly
(no rounding to 6 decimals), and ``dae.Integral`` becomes the LGR quadrature
of eq 33 instead of the trapezoid rule.

The transcription (paper eqs 26-33), interval ``k`` of half-width ``h_k/2``:

* state polynomial through the ``N_k + 1`` support points (eq 26);
* collocation (eq 29), written in the paper's form
  ``sum_j D_ij X_j = (h_k/2) dX/dt(t_i)`` at the ``N_k`` collocation points;
  the user's ODE constraint ``dxdt[t] == f(...)`` closes it;
* state continuity (eq 32) holds by construction: the interval end and the
  next interval's start are the same point of the ContinuousSet;
* path constraints (eq 30) are the user's Constraints at the collocation points.

What holds at the non-collocated point (``t_K`` for ``'LGR'``, ``t_0`` for
``'LGR-flipped'``): the state there is the polynomial's end value, so
boundary conditions and every state-only constraint hold at it exactly. No
collocation equation is written there, so every constraint that uses a
derivative variable at that time (the user's ODE there) is deactivated
(listed in ``disc_info['ucav_deactivated']``): it would only tie a free
derivative to a free control, a singular direction of the KKT matrix. Path
constraints on controls at that time stay active with the control value
there a free NLP variable; it is not part of any interpolating polynomial
(an interval's control polynomial passes through its ``N_k`` collocation
values).

The value a control has at the non-collocated point, as the results report
it, is that polynomial extrapolated there, which nothing in the plain LGR
transcription keeps within the control's bounds (a throttle polynomial of
offline case 2 reached -0.099 against its bound 0). With ``end_bounds=True``
every bounded variable that is neither a state nor a
derivative gets one linear row per index at that point,
``lb <= sum_j L_j(tau_end) u_j <= ub`` over its ``N_k`` collocation values
(``<var>_end_bound``; the bounds of ``var`` at that time, read when the
transformation runs), so the reported trajectory keeps its bounds at the
end too. Off by default: the plain transcription, as GPOPS-II's and yapss'
(the race's problems are raced on it); the UCAV model turns it on.
"""

from __future__ import annotations

import logging
from collections.abc import Mapping


from pyomo.common.config import ConfigDict, ConfigValue, In
from pyomo.common.gc_manager import PauseGC
from pyomo.common.collections import ComponentMap, ComponentSet
from pyomo.core.expr.visitor import identify_variables
from pyomo.core import Constraint, Expression, TransformationFactory, Var
from pyomo.core.base.transformation import Transformation
from pyomo.core.expr.numeric_expr import LinearExpression, MonomialTermExpression
from pyomo.core.expr.relational_expr import EqualityExpression
from pyomo.dae import ContinuousSet, DerivativeVar, Integral
from pyomo.dae.diffvar import DAE_Error
from pyomo.dae.misc import expand_components

from .indexing import index_tuple, join_time, time_items, time_position
from .mesh import SCHEMES, Grid, Mesh
from .quadrature import interpolation_matrix

logger = logging.getLogger("pyomo_ucav")

__all__ = ["LGRTransformation", "get_grid", "lgr_sets", "integrands", "collocation_terms"]

#: key under which the Grid is stored in ``ContinuousSet.get_discretization_info()``
GRID_KEY = "ucav_grid"
#: key of the list of constraint names deactivated at non-collocated times
DEACTIVATED_KEY = "ucav_deactivated"
#: key of the list of ``(Integral name, integrand rule, time position)`` of the set
INTEGRANDS_KEY = "ucav_integrands"
#: suffix of the rows bounding a variable's polynomial at the non-collocated point (module doc)
END_BOUND_SUFFIX = "_end_bound"
#: key of the terms of the collocation rows of the set, ``{id(body): (body, variables, coefficients)}``
TERMS_KEY = "ucav_collocation_terms"


def get_grid(ds) -> Grid:
    """The :class:`Grid` that ``pyomo_ucav.lgr`` recorded on ContinuousSet ``ds``."""
    info = ds.get_discretization_info()
    if GRID_KEY not in info:
        raise DAE_Error("ContinuousSet '%s' was not discretised by pyomo_ucav.lgr" % ds.name)
    return info[GRID_KEY]


def integrands(ds):
    """``[(Integral name, integrand rule, time position)]`` of the Integrals over ``ds``
    that ``pyomo_ucav.lgr`` replaced by their quadrature (eq 33)."""
    return list(ds.get_discretization_info().get(INTEGRANDS_KEY, []))


def collocation_terms(ds) -> dict:
    """``{id(body): (body, variables, coefficients)}`` of the collocation rows (eq 29) that
    ``pyomo_ucav.lgr`` wrote over ``ds``: the terms of each row's ``LinearExpression`` as
    built, so an NLP reads them without walking the expressions (a row whose body is no
    longer ``body`` was rewritten since, and must be read from its expression)."""
    return ds.get_discretization_info().get(TERMS_KEY, {})


def lgr_sets(model):
    """All ContinuousSets of ``model`` discretised by ``pyomo_ucav.lgr``."""
    return [
        ds
        for ds in model.component_objects(ContinuousSet, descend_into=True)
        if GRID_KEY in ds.get_discretization_info()
    ]


@TransformationFactory.register(
    "pyomo_ucav.lgr", doc="Legendre-Gauss-Radau collocation with a degree per mesh interval"
)
class LGRTransformation(Transformation):
    """Discretise a pyomo.dae model by LGR collocation on a :class:`Mesh`.

    Keyword arguments
    -----------------
    wrt : ContinuousSet, optional
        The set to discretise; may be omitted when the model has exactly one,
        or when ``mesh`` is a dict keyed by set.
    mesh : Mesh, or a dict {set name: Mesh} (or a ComponentMap {set: Mesh})
        Breakpoints (fractions of the span) and per-interval degrees.
    scheme : 'LGR' (default, the paper's) or 'LGR-flipped'
    end_bounds : bool, default False
        Bound the polynomials of the bounded non-state variables at the
        non-collocated point (module doc).
    """

    CONFIG = ConfigDict("pyomo_ucav.lgr")
    CONFIG.declare("wrt", ConfigValue(default=None, description="ContinuousSet to discretise"))
    CONFIG.declare("mesh", ConfigValue(default=None, description="Mesh or {set: Mesh}"))
    CONFIG.declare("scheme", ConfigValue(default="LGR", domain=In(SCHEMES), description="collocation orientation"))
    CONFIG.declare(
        "end_bounds",
        ConfigValue(
            default=False, domain=bool, description="bound the controls' polynomials at the non-collocated point"
        ),
    )

    def _apply_to(self, model, **kwds):
        config = self.CONFIG(kwds)
        with PauseGC():  # every object made here lives as long as the model (as `solve`)
            sets = self._meshes(model, config.wrt, config.mesh)
            for ds, mesh in sets.items():
                self._discretize_set(model, ds, mesh, config.scheme)
                ds.get_discretization_info()["end_bounds"] = bool(config.end_bounds)  # the error copy's
            # per Integral, once its own set is discretised (pyomo.dae waits for the
            # whole block, and misses sets on sub-blocks transformed one at a time)
            self._rebuild_integrals(model)
            if config.end_bounds:  # once every set's rows are written: which variables they read
                for ds in sets:
                    self._add_end_bounds(model, ds, get_grid(ds), derivative_vars(model, ds))

    # -- which sets, which meshes -------------------------------------------------
    @staticmethod
    def _meshes(model, wrt, mesh):
        sets = list(model.component_objects(ContinuousSet, descend_into=True))
        if not sets:
            raise DAE_Error("Model '%s' has no ContinuousSet to discretise" % model.name)
        if isinstance(mesh, Mapping):
            out = ComponentMap()
            for key, m in mesh.items():
                ds = model.find_component(key) if isinstance(key, str) else key
                if ds is None or ds.ctype is not ContinuousSet:
                    raise DAE_Error("mesh key %r is not a ContinuousSet of the model" % (key,))
                out[ds] = m
        else:
            if wrt is None:
                if len(sets) > 1:
                    raise DAE_Error(
                        "Model has %d ContinuousSets (%s): pass wrt=<set> or a mesh "
                        "dict {set: Mesh}" % (len(sets), ", ".join(s.name for s in sets))
                    )
                wrt = sets[0]
            if getattr(wrt, "ctype", None) is not ContinuousSet:
                raise DAE_Error("wrt must be a ContinuousSet, got %r" % (wrt,))
            out = ComponentMap([(wrt, mesh if mesh is not None else Mesh.uniform(10, 4))])
        for ds, m in out.items():
            if not isinstance(m, Mesh):
                raise TypeError("mesh for '%s' must be a pyomo_ucav.Mesh, got %r" % (ds.name, m))
        return out

    # -- one set ----------------------------------------------------------------
    def _discretize_set(self, model, ds, mesh, scheme):
        info = ds.get_discretization_info()
        if "scheme" in info:
            raise DAE_Error(
                "ContinuousSet '%s' is already discretised (scheme %r); build a fresh "
                "model for each mesh" % (ds.name, info["scheme"])
            )
        lo, hi = ds.first(), ds.last()
        try:
            grid = mesh.grid(lo, hi, scheme, snap=[p for p in ds if p not in (lo, hi)])
        except ValueError as err:
            raise DAE_Error("ContinuousSet '%s': %s" % (ds.name, err)) from None
        for p in grid.points:
            ds.add(float(p))
        ds.set_changed(True)
        ds._fe = [float(b) for b in grid.breaks]  # as pyomo.dae does (misc.py)
        info.update(
            {
                # 'LAGRANGE-RADAU' keeps pyomo.dae's element-boundary semantics for
                # the flipped scheme; 'ncp' is an int only for a uniform degree
                "scheme": "LAGRANGE-RADAU" if scheme == "LGR-flipped" else "LGR",
                "nfe": mesh.intervals,
                "ncp": mesh.degrees[0] if mesh.is_uniform_degree else None,
                GRID_KEY: grid,
            }
        )
        _add_variable_points(model, ds)
        expand_components(model)
        derivs = []
        for d in list(model.component_objects(DerivativeVar, descend_into=True)):
            wrts = d.get_continuousset_list()
            if not any(s is ds for s in wrts):
                continue
            if sum(1 for s in wrts if s is ds) > 1:
                raise DAE_Error(
                    "DerivativeVar '%s' is a higher-order derivative; pyomo_ucav.lgr "
                    "supports first-order systems only: introduce an extra state" % d.name
                )
            self._add_collocation_equations(d, ds, grid)
            derivs.append(d)
            if d.is_fully_discretized():
                block = d.parent_block()
                block.reclassify_component_type(d, Var)
                lst = getattr(block, "_pyomo_dae_reclassified_derivativevars", None)
                if lst is None:
                    block._pyomo_dae_reclassified_derivativevars = lst = []
                lst.append(d)
        info[DEACTIVATED_KEY] = self._deactivate_loose_derivatives(model, ds, grid, derivs)

    @staticmethod
    def _deactivate_loose_derivatives(model, ds, grid, derivs):
        """Deactivate constraints that use a derivative at a non-collocated time.

        No collocation equation defines the derivative there, so a constraint
        using it (typically the user's ODE at t_f) would only tie a free
        derivative to a free control: a zero-curvature direction that makes
        the KKT matrix singular. Returns the names of what was deactivated.
        """
        loose = set(grid.non_collocated)
        if not loose or not derivs:
            return []
        dvars = ComponentSet()
        for d in derivs:
            loc = d.get_state_var()._contset[ds]
            for idx, vd in d.items():
                if index_tuple(idx)[loc] in loose:
                    dvars.add(vd)
        names = []
        cache: dict = {}  # the variables of each named Expression, walked once for all rows

        def uses_one(cd):
            # the ODE row as usually written has the derivative alone on one side: found
            # without walking the other (min_time_climb's right-hand sides are 80 000 nodes)
            for arg in cd.expr.args:
                if getattr(arg, "is_variable_type", None) is not None and arg.is_variable_type() and arg in dvars:
                    return True
            return any(
                v in dvars for v in identify_variables(cd.expr, include_fixed=True, named_expression_cache=cache)
            )

        for con in model.component_objects(Constraint, active=True, descend_into=True):
            if not con.is_indexed() or con.local_name.endswith(COLLOCATION_SUFFIX):
                continue
            loc = time_position(con, ds)
            if loc is None:
                continue
            for idx, cd in con.items():
                if index_tuple(idx)[loc] in loose and cd.active and uses_one(cd):
                    cd.deactivate()
                    names.append(cd.name)
        return names

    @staticmethod
    def _add_end_bounds(model, ds, grid, derivs):
        """``<var>_end_bound``: ``lb <= sum_j L_j(tau_end) u_j <= ub`` for every bounded
        variable indexed by ``ds`` that is neither a state nor a derivative, at each
        non-collocated time, over the collocation values of the interval holding it
        (module doc). Only where the model's rows read the variable at the collocation
        point next to that time: a variable the model holds but never reads (the UCAV's
        sideslip) stays out of the NLP, and one read by the objective alone gets no row.
        An interval of one point is its own bounded value: no row."""
        loose = grid.non_collocated
        if not loose:
            return
        skip = {id(d) for d in derivs} | {id(d.get_state_var()) for d in derivs}
        ends = []  # (time, [collocation times], weights)
        for t in loose:
            k = int(grid.locate(t))
            ci = grid.collocated[k]
            if len(ci) < 2:
                continue
            s = 1.0 if t >= grid.breaks[k + 1] else -1.0
            w = interpolation_matrix(grid.tau[k][ci], [s])[0]
            ends.append((t, [float(p) for p in grid.support[k][ci]], [float(x) for x in w]))
        if not ends:
            return
        used = _used_at(model, ds, {min(times, key=lambda p: abs(p - t)) for t, times, _ in ends})
        for var in list(model.component_objects(Var, descend_into=True)):
            if id(var) in skip or isinstance(var, DerivativeVar) or not var.is_indexed():
                continue
            loc = time_position(var, ds)
            if loc is None:
                continue
            rows = []  # (lb, [(weight, VarData)], ub)
            data = dict(var.items())
            for rest in sorted({r for r, _, _ in time_items(var, loc)}, key=repr):
                for t, times, w in ends:
                    end = data.get(join_time(rest, loc, t))
                    if end is None or end.fixed or (end.lb is None and end.ub is None):
                        continue
                    xs = [data.get(join_time(rest, loc, p)) for p in times]
                    if any(x is None for x in xs) or all(x.fixed for x in xs) or not any(id(x) in used for x in xs):
                        continue
                    rows.append((end.lower, list(zip(w, xs)), end.upper))
            if not rows:
                continue

            def rule(b, i, rows=rows):
                lb, terms, ub = rows[i]
                return (lb, LinearExpression([MonomialTermExpression(term) for term in terms]), ub)

            block = var.parent_block()
            name = var.local_name + END_BOUND_SUFFIX
            if block.component(name) is not None:
                block.del_component(name)
            block.add_component(name, Constraint(range(len(rows)), rule=rule))

    @staticmethod
    def _add_collocation_equations(d, ds, grid):
        """``<d>_disc_eq``: sum_j D_ij X_j == (h_k/2) dX/dt(t_i) (eq 29)."""
        state = d.get_state_var()
        loc = state._contset[ds]
        half = grid.half_widths
        cmap = grid.colloc_map
        # the state's data by index, read once: a row's N + 1 support values are then dict
        # look-ups, not indexed-component look-ups with their validation (issue 9)
        data, ddata = dict(state.items()), dict(d.items())
        support = [[float(p) for p in grid.support[k]] for k in range(len(grid.support))]
        coefs_of, support_of = {}, {}

        def data_at(var, by_index, idx):  # var[idx], from its dict where it is constructed
            key = idx if len(idx) > 1 else idx[0]
            vd = by_index.get(key)
            return var[key] if vd is None else vd

        written = ds.get_discretization_info().setdefault(TERMS_KEY, {})

        def rule(b, *idx):
            t = idx[loc]
            hit = cmap.get(t)
            if hit is None:
                return Constraint.Skip
            k, row = hit
            coefs = coefs_of.get(hit)
            if coefs is None:
                coefs = coefs_of[hit] = [float(c) for c in grid.diff[k][row]] + [-float(half[k])]
            head, tail = idx[:loc], idx[loc + 1 :]
            key = (head, tail, k)  # the interval's support values: shared by its N_k rows
            base = support_of.get(key)
            if base is None:
                base = support_of[key] = [data_at(state, data, head + (p,) + tail) for p in support[k]]
            xs = base + [data_at(d, ddata, idx)]
            # one linear node (sum_j D_ij X_j - (h_k/2) dX/dt) of its terms, built directly: a
            # sum of products would create N + 1 intermediate expressions per row
            body = LinearExpression([MonomialTermExpression(term) for term in zip(coefs, xs)])
            written[id(body)] = (body, xs, coefs)
            return EqualityExpression((body, 0.0))

        block = d.parent_block()
        name = d.local_name + COLLOCATION_SUFFIX
        if block.component(name) is not None:
            block.del_component(name)
        block.add_component(name, Constraint(d.index_set(), rule=rule))

    # -- integrals --------------------------------------------------------------
    @staticmethod
    def _rebuild_integrals(model):
        """Replace every ``dae.Integral`` by its LGR quadrature (eq 33)."""
        for integral in list(model.component_objects(Integral, descend_into=True)):
            ds = integral.get_continuousset()
            info = ds.get_discretization_info()
            if "scheme" not in info:
                continue  # its set is not discretised yet: a later apply_to does it
            rule = _integrand(integral)
            block = integral.parent_block()
            block.reclassify_component_type(integral, Expression)
            if GRID_KEY not in info:
                # discretised by another transformation: keep pyomo.dae's rule
                integral.clear()
                integral._constructed = False
                integral.construct()
                continue
            times, wts = info[GRID_KEY].quadrature()
            loc = integral.loc
            # the integrand stays known: the templates of an NLP evaluate it at any time
            info.setdefault(INTEGRANDS_KEY, []).append((integral.name, rule, loc))
            for idx in list(integral.keys()):
                rest = () if idx is None else index_tuple(idx)
                expr = sum(float(w) * rule(block, *(rest[:loc] + (float(t),) + rest[loc:])) for t, w in zip(times, wts))
                integral[idx].set_value(expr)


def _add_variable_points(model, ds):
    """The data of every variable indexed by ``ds`` at its new points, before pyomo.dae's
    ``expand_components`` (which then finds them there): created as Pyomo creates a missing
    index, with the variable's domain, bounds and initial value rules, without going through
    ``v.add(index)``'s look-up, validation and KeyError for each (1.4 instead of 2.5 ms for
    the hyper-sensitive problem's 3 x 239 new points)."""
    for v in model.component_objects((Var, DerivativeVar), descend_into=True):
        if not v.is_indexed() or not any(s is ds for s in v.index_set().subsets()):
            continue
        data, create = v._data, v._getitem_when_not_present
        for idx in v.index_set():
            if idx not in data:
                create(idx)


def _integrand(integral):
    """The user's integrand rule of a ``dae.Integral``.

    pyomo.dae wraps it with ``rule_wrapper``, whose generated function keeps the
    original as ``rule`` in its globals.
    """
    fcn = getattr(integral._rule, "_fcn", None)
    rule = getattr(fcn, "__globals__", {}).get("rule")
    if not callable(rule):
        raise DAE_Error(
            "Cannot recover the integrand of Integral '%s' (pyomo %s changed "
            "rule_wrapper); please report" % (integral.name, __import__("pyomo").__version__)
        )
    return rule


def _used_at(model, ds, near) -> set:
    """``id`` of every variable in the active rows of ``ds`` at the times ``near``: a time
    slice, not the whole model (walking the objective too, a sum over every node, took a
    fifth of offline case 1's transformation)."""
    cache: dict = {}
    used: set[int] = set()
    for con in model.component_objects(Constraint, active=True, descend_into=True):
        loc = time_position(con, ds)
        if loc is None:
            continue
        for _, t, cd in time_items(con, loc):
            if t in near and cd.active:
                used.update(
                    id(v) for v in identify_variables(cd.body, include_fixed=False, named_expression_cache=cache)
                )
    return used


def derivative_vars(model, ds):
    """DerivativeVars of ``model`` taken with respect to ``ds`` (also after reclassification)."""
    return [
        v
        for v in model.component_objects(Var, descend_into=True)
        if isinstance(v, DerivativeVar) and any(s is ds for s in v.get_continuousset_list())
    ]


#: the name of a derivative's collocation rows: ``<d>_disc_eq``, as pyomo.dae names them
COLLOCATION_SUFFIX = "_disc_eq"


def collocation_rows(d):
    """The collocation Constraint ``<d>_disc_eq`` (eq 29) of DerivativeVar ``d``, or None."""
    return d.parent_block().component(d.local_name + COLLOCATION_SUFFIX)


def collocation_pairs(model):
    """``(collocation row, derivative variable)`` data pairs of every LGR set of
    ``model``: row ``sum_j D_ij X_j - (h_k/2) dX_i = 0`` (eq 29) and its ``dX_i``."""
    out = []
    for ds in lgr_sets(model):
        for d in derivative_vars(model, ds):
            eq = collocation_rows(d)
            if eq is not None:
                out.extend((cd, d[idx]) for idx, cd in eq.items())
    return out
