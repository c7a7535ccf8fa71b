"""Linear elimination of defined variables from a PyNumero NLP: :class:`EliminatedNLP`.

The LGR transcription keeps a derivative variable ``dX`` and a collocation
row per state and collocation point (eq 29, written as in the paper)::

    sum_j D_ij X_j - (h_k/2) dX_i = 0

The row is linear and ``dX_i`` appears in no other collocation row, so
``dX_i`` is a linear function of the state values. IPOPT need not see either:
the NLP it solves keeps only the other variables ``z`` and the other rows,
with the full primal vector an affine map of them,

    x = P z + q,   P = [I; A] (reordered),   A_i = -J[r_i, z] / J[r_i, e_i],

and its derivatives the exact chain rule of that map: constraint Jacobian
``J_full[kept rows] P``, Lagrangian Hessian ``P^T H_full P``, objective
gradient ``P^T g``. The optimisation problem is the same; its KKT matrix
loses two rows and columns per state and point (28 % of UCAV case 1's), the
eliminated derivative being the defect ``(2/h_k) sum_j D_ij X_j`` that
GPOPS-II and yapss write directly in place of it. Because the Pyomo model is
unchanged, everything after the solve (trajectories, eqs 34-35, costates)
reads the same components.

``P`` is constant, so every entry of the reduced Jacobian and Hessian is a
fixed linear combination of the full ones: the combination is one sparse
matrix ``M`` built once, and an evaluation is ``M @ data``. The collocation
multipliers, which the costate estimate reads, are recovered after the
solve from stationarity in the eliminated variable (no bounds on it):
``g_e + sum_r J[r, e] y_r = 0``.

A variable is eliminated only if it is free (no bounds) and its defining row
is an equality whose Jacobian entry for it is non-zero; the other variables
of that row must not be eliminated themselves.
"""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp

__all__ = ["EliminatedNLP"]


def _expand(index, P):
    """For each entry ``t`` with index ``index[t]``, the nonzeros ``(k, w)`` of row
    ``index[t]`` of CSR ``P``: returns ``(t_rep, k, w)``."""
    starts = P.indptr[index]
    counts = P.indptr[index + 1] - starts
    t_rep = np.repeat(np.arange(index.size), counts)
    first = np.repeat(np.cumsum(counts) - counts, counts)
    pos = np.repeat(starts, counts) + (np.arange(t_rep.size) - first)
    return t_rep, P.indices[pos], P.data[pos]


def _product_map(rows, cols, left, right):
    """Sparse ``M`` and the pattern ``(r, c)`` with ``(left^T X right).data = M @ X.data``
    for every matrix ``X`` with the fixed pattern ``(rows, cols)``."""
    t1, c, w1 = _expand(cols, right)
    t2, r, w2 = _expand(rows[t1], left)
    t, c, w = t1[t2], c[t2], w1[t2] * w2
    ncol = right.shape[1]
    keys, target = np.unique(r.astype(np.int64) * ncol + c, return_inverse=True)
    M = sp.csr_matrix((w, (target, t)), shape=(keys.size, rows.size))
    return M, (keys // ncol).astype(np.int64), (keys % ncol).astype(np.int64)


#: how many NLP structures' constant maps are kept (:class:`EliminatedNLP`): a process that
#: solves the same structure again (a sweep, a benchmark's warm solve, a kept window) builds
#: them once; a new structure (a refined mesh) is one more entry, the oldest leaves
MAPS_KEPT = 4
_MAPS: dict = {}


def _structure_key(nlp, jac, hess, pairs, fixed) -> tuple:
    """What the constant maps of an elimination depend on: sizes, the pairs and the fixed
    variables, the Jacobian's and the Hessian's patterns, the values of the pairs' rows (the
    linear rows' coefficients, exact), the eliminated variables' bounds and the rows' sides."""
    r_all, e_all = pairs[:, 0], pairs[:, 1]
    on_pair_row = np.zeros(nlp.n_constraints(), bool)
    on_pair_row[r_all] = True
    return (
        nlp.n_primals(),
        nlp.n_constraints(),
        pairs.tobytes(),
        fixed.tobytes(),
        jac.row.tobytes(),
        jac.col.tobytes(),
        np.asarray(jac.data)[on_pair_row[jac.row]].tobytes(),
        hess.row.tobytes(),
        hess.col.tobytes(),
        nlp.primals_lb()[e_all].tobytes(),
        nlp.primals_ub()[e_all].tobytes(),
        nlp.constraints_lb()[r_all].tobytes(),
        nlp.constraints_ub()[r_all].tobytes(),
    )


class _Maps:
    """The constant part of an elimination (module doc): which variables and rows stay,
    ``P`` (kept and fixed columns), and the maps ``M`` of the Jacobian's and Hessian's data."""

    def __init__(self, nlp, jac, hess, pairs, F):
        n, m = nlp.n_primals(), nlp.n_constraints()
        J = jac.tocsr()
        lb, ub = nlp.primals_lb(), nlp.primals_ub()
        glb, gub = nlp.constraints_lb(), nlp.constraints_ub()
        is_fixed = np.zeros(n, bool)
        is_fixed[F] = True
        r_all, e_all = pairs[:, 0], pairs[:, 1]
        coefs = np.asarray(J[r_all, e_all]).ravel() if len(pairs) else np.zeros(0)
        ok = (
            np.isneginf(lb[e_all])
            & np.isposinf(ub[e_all])
            & (glb[r_all] == gub[r_all])
            & (coefs != 0)
            & ~is_fixed[e_all]
        )
        is_elim = np.zeros(n, bool)
        is_elim[e_all[ok]] = True
        # candidates per row; a row with another candidate than its own keeps its variable
        marks = sp.csr_matrix((is_elim[J.indices].astype(np.int64), J.indices, J.indptr), shape=J.shape)
        per_row = np.asarray(marks.sum(axis=1)).ravel()
        alone = per_row[r_all[ok]] <= 1
        R, E = r_all[ok][alone].astype(np.int64), e_all[ok][alone].astype(np.int64)
        keep_x = np.ones(n, bool)
        keep_x[E] = False
        keep_x[F] = False
        keep_g = np.ones(m, bool)
        keep_g[R] = False
        self.kx, self.kg, self.R, self.E = np.flatnonzero(keep_x), np.flatnonzero(keep_g), R, E
        # columns: the kept variables, then the fixed ones (their values enter q, set_fixed)
        nk = self.kx.size
        newcol = np.full(n, -1, dtype=np.int64)
        newcol[self.kx] = np.arange(nk)
        newcol[F] = nk + np.arange(F.size)
        # P: kept and fixed variables map to themselves; e = (rhs - J[r, z] z) / J[r, e]
        JR = J[R]
        diag = coefs[ok][alone]  # J[r, e] of each pair kept
        JRc = JR.tocoo()
        off = JRc.col != E[JRc.row]
        keepF = np.concatenate([self.kx, F])
        pr = np.concatenate([keepF, E[JRc.row[off]]])
        pc = np.concatenate([np.arange(keepF.size), newcol[JRc.col[off]]])
        pw = np.concatenate([np.ones(keepF.size), -JRc.data[off] / diag[JRc.row[off]]])
        P_all = sp.csr_matrix((pw, (pr, pc)), shape=(n, keepF.size)).tocsc()
        self.P = P_all[:, :nk].tocsr()
        self.PF = P_all[:, nk:].tocsr()
        self.PT = self.P.T.tocsr()
        self.JR, self.diag = JR, diag
        # the constant maps of the derivatives
        sel_g = sp.csr_matrix((np.ones(self.kg.size), (self.kg, np.arange(self.kg.size))), shape=(m, self.kg.size))
        self.MJ, self.jr, self.jc = _product_map(jac.row.astype(np.int64), jac.col.astype(np.int64), sel_g, self.P)
        self.MH, self.hr, self.hc = _product_map(hess.row.astype(np.int64), hess.col.astype(np.int64), self.P, self.P)


class EliminatedNLP:
    """``nlp`` (a PyNumero ``PyomoNLP``) with variables defined by linear rows eliminated.

    Parameters
    ----------
    nlp : the full NLP.
    pairs : ``[(constraint index, variable index)]`` in ``nlp``'s numbering:
        row ``r`` defines variable ``e``. Pairs that do not qualify (module
        doc) are left in the NLP.
    fixed : indices of variables held at given values (data, :meth:`set_fixed`;
        at first their start values): they leave the NLP too, their values
        entering ``q`` (:mod:`pyomo_ucav.reuse` writes data as such variables).

    The object implements the part of PyNumero's NLP interface that
    ``CyIpoptNLP`` calls; :meth:`full_primals` and :meth:`full_duals` give
    the solution in ``nlp``'s numbering.
    """

    def __init__(self, nlp, pairs, fixed=()):
        self._nlp = nlp
        n, m = nlp.n_primals(), nlp.n_constraints()
        x0 = nlp.init_primals().copy()
        nlp.set_primals(x0)
        jac = nlp.evaluate_jacobian()
        hess = nlp.evaluate_hessian_lag()
        F = np.unique(np.asarray(fixed, dtype=np.int64).ravel())
        pairs = np.array([(int(r), int(e)) for r, e in pairs], dtype=np.int64).reshape(-1, 2)
        key = _structure_key(nlp, jac, hess, pairs, F)
        maps = _MAPS.pop(key, None)
        if maps is None:
            maps = _Maps(nlp, jac, hess, pairs, F)
            if len(_MAPS) >= MAPS_KEPT:
                _MAPS.pop(next(iter(_MAPS)))
        _MAPS[key] = maps  # the most recently used last
        self._maps = maps
        self.n_eliminated, self.n_fixed = int(maps.E.size), F.size
        self._kx, self._kg, self._R, self._E, self._F = maps.kx, maps.kg, maps.R, maps.E, F
        self._P, self._PF, self._PT = maps.P, maps.PF, maps.PT
        self._JR, self._diag = maps.JR, maps.diag
        self._MJ, self._MH = maps.MJ, maps.MH
        self._jac = sp.coo_matrix((np.zeros(maps.jr.size), (maps.jr, maps.jc)), shape=(maps.kg.size, maps.kx.size))
        self._hess = sp.coo_matrix((np.zeros(maps.hr.size), (maps.hr, maps.hc)), shape=(maps.kx.size, maps.kx.size))
        self._jac_full, self._hess_full = jac, hess
        self._q0 = np.zeros(n)
        self._fixed_values = x0[F]
        self.refresh_offset()
        self._y = np.zeros(m)
        self._z = x0[self._kx].copy()

    def refresh_offset(self):
        """The constant part of ``q`` from the full NLP's rows as they are now:
        ``c_r(x) = J_r x + const_r`` (run again when the full NLP's constants change,
        e.g. the data of a kept :class:`~pyomo_ucav.templatenlp.TemplateNLP`)."""
        R, E = self._R, self._E
        if R.size:
            # exact where the NLP knows its linear rows' constants (TemplateNLP): then q does
            # not depend on the start point's round-off (body(x0) - J x0 would, in the last
            # digits, and the solve with it: a start value no row reads changed the answer)
            known = getattr(self._nlp, "linear_row_constants", None)
            const = known(R) if known is not None else np.full(R.size, np.nan)
            if np.isnan(const).any():
                x0 = self._nlp.init_primals().copy()
                self._nlp.set_primals(x0)
                numeric = self._nlp.evaluate_constraints()[R] - np.asarray(self._JR @ x0).ravel()
                const = np.where(np.isnan(const), numeric, const)
            self._q0[E] = (self._nlp.constraints_lb()[R] - const) / self._diag
        self.set_fixed(self._fixed_values)

    def set_fixed(self, values):
        """The values of the ``fixed`` variables (in their order, sorted): ``x = P z + q(values)``."""
        values = np.asarray(values, dtype=float)
        self._fixed_values = values
        self._q = self._q0 + (self._PF @ values if self._F.size else 0.0)

    # -- sizes, bounds, start ------------------------------------------------------
    def n_primals(self):
        return self._kx.size

    def n_constraints(self):
        return self._kg.size

    def init_primals(self):
        return self._nlp.init_primals()[self._kx]

    def init_duals(self):
        return self._nlp.init_duals()[self._kg]

    def primals_lb(self):
        return self._nlp.primals_lb()[self._kx]

    def primals_ub(self):
        return self._nlp.primals_ub()[self._kx]

    def constraints_lb(self):
        return self._nlp.constraints_lb()[self._kg]

    def constraints_ub(self):
        return self._nlp.constraints_ub()[self._kg]

    def get_obj_scaling(self):
        return self._nlp.get_obj_scaling()

    def get_primals_scaling(self):
        s = self._nlp.get_primals_scaling()
        return None if s is None else s[self._kx]

    def get_constraints_scaling(self):
        s = self._nlp.get_constraints_scaling()
        return None if s is None else s[self._kg]

    # -- the point -------------------------------------------------------------------
    def full_primals(self, z=None):
        """``x = P z + q`` in the full NLP's numbering."""
        z = self._z if z is None else np.asarray(z, dtype=float)
        return self._P @ z + self._q

    def set_primals(self, z):
        self._z = np.asarray(z, dtype=float).copy()
        self._nlp.set_primals(self.full_primals())

    def set_duals(self, y):
        self._y[:] = 0.0
        self._y[self._kg] = y
        self._nlp.set_duals(self._y)

    def set_obj_factor(self, factor):
        self._nlp.set_obj_factor(factor)

    # -- evaluations -------------------------------------------------------------------
    def evaluate_objective(self):
        return self._nlp.evaluate_objective()

    def evaluate_grad_objective(self):
        return self._PT @ self._nlp.evaluate_grad_objective()

    def evaluate_constraints(self):
        return self._nlp.evaluate_constraints()[self._kg]

    def evaluate_jacobian(self, out=None):
        self._nlp.evaluate_jacobian(out=self._jac_full)
        target = self._jac if out is None else out
        target.data = self._MJ @ self._jac_full.data
        return target

    def evaluate_hessian_lag(self, out=None):
        self._nlp.evaluate_hessian_lag(out=self._hess_full)
        target = self._hess if out is None else out
        target.data = self._MH @ self._hess_full.data
        return target

    def restrict(self, values):
        """A vector over the full NLP's variables, on the kept ones."""
        return np.asarray(values, dtype=float)[self._kx]

    def restrict_duals(self, values):
        """A vector over the full NLP's constraints, on the kept ones."""
        return np.asarray(values, dtype=float)[self._kg]

    # -- the solution in the full numbering ----------------------------------------------
    def full_bound_multipliers(self, zl, zu):
        """Bound multipliers of the full NLP (0 on the free eliminated and the fixed variables)."""
        n = self._nlp.n_primals()
        out_l, out_u = np.zeros(n), np.zeros(n)
        out_l[self._kx], out_u[self._kx] = zl, zu
        return out_l, out_u

    def full_duals(self, z, y):
        """Constraint multipliers of the full NLP at ``(z, y)``: the eliminated rows'
        from stationarity in their variable, ``g_e + sum_r J[r, e] y_r = 0``."""
        self._nlp.set_primals(self.full_primals(z))
        full = np.zeros(self._nlp.n_constraints())
        full[self._kg] = y
        if self._R.size:
            grad = self._nlp.evaluate_grad_objective()
            partial = self._nlp.evaluate_jacobian().T @ full
            # J[r, e] is the linear row's constant coefficient, found when the pair was kept
            full[self._R] = -(grad[self._E] + partial[self._E]) / self._diag
        return full
