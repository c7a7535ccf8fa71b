"""Costate estimates from the collocation multipliers (transformed adjoint mapping).

Garg et al. (Automatica 46, 2010) show that the KKT multipliers of the LGR
defect constraints map to the costate of the continuous problem. With the
collocation row of eq 29 written as ``sum_j D_ij X_j - (h_k/2) V_i = 0`` and
IPOPT's Lagrangian ``L = J + Lambda^T c``, the estimate at collocation point i
of interval k is ``lambda_i = -Lambda_i / w_i`` (``w_i`` the LGR weight on
[-1, 1]); for ``'LGR'`` the final, non-collocated point gets
``lambda(t_f) = -D_{:,N+1}^T Lambda`` of the last interval
(``../shared/reference/algorithms.md`` §2.1). The sign convention is that of
Pontryagin's ``H = g + lambda^T f``.

The other direction, before a solve: :func:`quadrature_multipliers` gives the multipliers
that the primal point alone determines, those of states no other row uses (a cost written
as a state), for IPOPT's start (:func:`pyomo_ucav.solve`'s ``quadrature``).
"""

from __future__ import annotations

import numpy as np

from .indexing import component_key, split_time, time_items, time_position
from .transformation import collocation_rows, derivative_vars, get_grid, lgr_sets

__all__ = ["estimate_costates", "quadrature_multipliers"]


def estimate_costates(model) -> dict:
    """``{set name: {state key: (times, costate)}}`` from the ``dual`` suffix."""
    dual = model.component("dual")
    if dual is None or len(dual) == 0:
        return {}
    out = {}
    for ds in lgr_sets(model):
        grid = get_grid(ds)
        per_state = {}
        for d in derivative_vars(model, ds):
            eq = collocation_rows(d)
            state = d.get_state_var()
            loc = time_position(state, ds)
            rows: dict = {}
            for idx, con in eq.items():
                rest, t = split_time(idx, loc)
                rows.setdefault(rest, {})[t] = dual.get(con, np.nan)
            for rest, lam_by_t in rows.items():
                times, lam = [], []
                for k in range(grid.mesh.intervals):
                    pts = grid.support[k][grid.collocated[k]]
                    Lk = np.array([lam_by_t[float(t)] for t in pts])
                    times.append(pts)
                    lam.append(-Lk / grid.weights[k])
                    if grid.scheme == "LGR" and k == grid.mesh.intervals - 1:
                        times.append([grid.upper])
                        lam.append([-grid.diff[k][:, -1] @ Lk])
                out_key = component_key(state.name, rest)
                per_state[out_key] = (np.concatenate(times), np.concatenate(lam))
        out[ds.name] = per_state
    return out


def _state_series(model):
    """``[[state and derivative VarData]]``: one list per state of every LGR set and index
    of the state's other sets (the state's values and its derivative's)."""
    series = {}
    for ds in lgr_sets(model):
        for d in derivative_vars(model, ds):
            state = d.get_state_var()
            loc = time_position(state, ds)
            for comp in (state, d):
                for rest, _, vd in time_items(comp, loc):
                    series.setdefault((id(state), rest), []).append(vd)
    return list(series.values())


#: below this many unknowns :func:`_solve_square` solves densely: no ``scipy.sparse.linalg``
#: (and ``scipy.linalg``) import, 0.05 s of a process on this machine (issue 9)
DENSE_BELOW = 400


def _solve_square(a, rhs) -> np.ndarray:
    """``a x = rhs`` for a square sparse ``a``; NaN where ``a`` is singular."""
    try:
        if a.shape[0] < DENSE_BELOW:
            return np.linalg.solve(a.toarray(), rhs)
        import scipy.sparse as sp
        from scipy.sparse.linalg import splu

        return splu(sp.csc_matrix(a)).solve(rhs)
    except (RuntimeError, np.linalg.LinAlgError):  # singular
        return np.full(a.shape[0], np.nan)


def quadrature_multipliers(model, nlp) -> dict:
    r"""``{row index: multiplier}`` of ``nlp`` for the rows of the *quadrature states* of
    ``model`` at the NLP's current point; ``{}`` if it has none (or all are zero).

    A quadrature state here is a state whose free variables ``V`` (values and derivative
    at every node, without bounds) appear in no row but a set ``R`` of equality rows, one
    per variable, once the rows of the quadrature states found before are taken as known:
    its collocation rows (eq 29), its ODE rows and the rows joining it to another one (a
    phase's cost continued by the next phase's). The typical one is a running cost written
    as a state, ``dJ/dt = L``, ``J(t_0) = 0``, objective ``J(t_f)`` (a Bolza problem's
    Lagrange term in Mayer form, ``../shared/reference/ucav_model.md`` §5); an integrator
    that only the objective reads is another. KKT stationarity in ``V`` involves the rows
    ``R`` (and known ones) only,

    .. math:: \nabla_V f + J_{RV}^T \Lambda_R + J_{KV}^T \Lambda_K = 0,

    with ``J_RV`` square, so ``Lambda_R`` is a function of the primal point, and at the
    solution the solution's: for the cost state ``-w_i dJ/dJ(t_f)`` on its collocation rows
    and ``-w_i (h_k/2) dJ/dJ(t_f)`` on its ODE rows (its costate is constant; the
    transformed adjoint of :func:`estimate_costates`). IPOPT's own start does not find
    them: its least-squares estimate also weighs stationarity in the variables of ``L``,
    whose columns are larger by the horizon's scale (``t_f`` in normalised time), and
    returns ~0 for ``R``. The objective being linear, the Lagrangian's Hessian then lacks
    all of ``L``'s curvature and IPOPT's first steps are unbounded ones (measured on the
    hyper-sensitive problem, t_f = 1e4, in Mayer form, on the 14-interval second mesh of
    its hp run: least-squares multipliers of the cost rows 1e-25 .. 8e-4, a first step of
    norm 100, restoration failed after 2076 iterations; from these multipliers it converges
    in 6; ``bench/results_mayer.md``).

    ``nlp``: the full NLP of ``model`` (PyNumero's interface: ``get_pyomo_variables``,
    bounds, ``evaluate_grad_objective``, ``evaluate_jacobian``), its point set.
    """
    # a quadrature state's values are in the objective: none of them there (a minimum time,
    # a Lagrange cost on the controls), none to find, without walking the states' series
    grad = np.asarray(nlp.evaluate_grad_objective(), dtype=float)
    variables = nlp.get_pyomo_variables()
    states = {id(c) for ds in lgr_sets(model) for d in derivative_vars(model, ds) for c in (d, d.get_state_var())}
    if not any(id(variables[i].parent_component()) in states for i in np.flatnonzero(grad)):
        return {}
    series = _state_series(model)
    column = {id(v): i for i, v in enumerate(variables)}
    lb, ub = nlp.primals_lb(), nlp.primals_ub()
    groups = []
    for data in series:
        cols = np.array(sorted({column[id(v)] for v in data if id(v) in column}), dtype=np.int64)
        if cols.size and np.all(np.isneginf(lb[cols])) and np.all(np.isposinf(ub[cols])):
            groups.append(cols)
    if not groups:  # every state bounded (the UCAV models): nothing is evaluated
        return {}
    if not any(np.any(grad[cols]) for cols in groups):
        return {}
    jac = nlp.evaluate_jacobian().tocsc()
    glb, gub = nlp.constraints_lb(), nlp.constraints_ub()
    rows_of = [np.unique(jac[:, cols].indices) for cols in groups]
    lam = np.full(jac.shape[0], np.nan)  # NaN: not determined
    # a state whose rows other determined states share (a phase's cost joined to the
    # next phase's, which determines the joining row) is solved once they are
    pending = list(range(len(groups)))
    while pending:
        left = []
        for g in pending:
            cols, rows = groups[g], rows_of[g]
            unknown = rows[np.isnan(lam[rows])]
            if unknown.size != cols.size or np.any(glb[unknown] != gub[unknown]):
                left.append(g)  # another row uses it (a bound on the final cost, the dynamics of x)
                continue
            known = rows[~np.isnan(lam[rows])]
            rhs = -grad[cols] - jac[known][:, cols].T @ lam[known]
            sol = _solve_square(jac[unknown][:, cols].T, rhs)
            if np.all(np.isfinite(sol)):
                lam[unknown] = sol
            else:
                left.append(g)
        if len(left) == len(pending):
            break
        pending = left
    rows = np.flatnonzero(np.isfinite(lam))
    if not np.any(lam[rows]):  # all zero (a state the objective does not use): IPOPT's own start
        return {}
    return dict(zip(rows.tolist(), lam[rows].tolist()))
