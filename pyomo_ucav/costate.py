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
"""

from __future__ import annotations

import numpy as np

from .transformation import collocation_rows, derivative_vars, get_grid, lgr_sets

__all__ = ["estimate_costates"]


def estimate_costates(model) -> dict:
    """``{set name: {state key: (times, costate)}}`` from the ``dual`` suffix."""
    from .indexing import component_key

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
            loc = state._contset[ds]
            rows: dict = {}
            for idx, con in eq.items():
                idx = idx if isinstance(idx, tuple) else (idx,)
                rest = idx[:loc] + idx[loc + 1 :]
                rows.setdefault(rest, {})[idx[loc]] = dual.get(con, np.nan)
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
