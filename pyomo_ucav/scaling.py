"""Scaling of the transcription: characteristic values -> IPOPT user scaling.

Conditioning decides speed. ``apply_scaling(model, scaling)`` writes a
``scaling_factor`` Suffix that IPOPT uses with ``nlp_scaling_method =
user-scaling``:

* variables: ``1 / c_v``, with ``c_v`` the characteristic value given by name
  in ``scaling`` (a dict), or, for ``'auto'`` and names not given, the larger
  finite bound magnitude, else the magnitude of the initial value, else 1;
* constraints: each row is divided by its largest scaled Jacobian entry
  ``max_j |dc/dx_j| c_j`` at the initial point, so every row is O(1) in the
  scaled variables;
* objective: divided by its largest scaled gradient entry (at least 1e-8), never
  multiplied: the factor is at most 1, as IPOPT's tolerances are relative to it.

A derivative variable not given by name whose state is given by name takes the
state's value divided by the span of the ContinuousSet. Otherwise (``'auto'``,
or the state not given) it is a variable like any other: its bounds, else its
initial value (what ``initialize`` computed from the dynamics, its actual
magnitude, which the state over the span can miss by orders: the
hyper-sensitive problem's dx/dt is t_f = 1e4 times its state), else 1.
"""

from __future__ import annotations

import numpy as np
from pyomo.common.collections import ComponentMap
from pyomo.core import Suffix, Var

__all__ = ["characteristic_values", "apply_scaling"]

_CLIP = (1e-8, 1e8)


def _char(vd, given):
    if given is not None:
        return abs(float(given))
    lb, ub = vd.lb, vd.ub
    mags = [abs(b) for b in (lb, ub) if b is not None and np.isfinite(b) and b != 0]
    if mags:
        return max(mags)
    if vd.value is not None and vd.value != 0:
        return abs(vd.value)
    return 1.0


def characteristic_values(model, scaling) -> dict:
    """``{VarData: characteristic value}`` for every variable of ``model``."""
    from pyomo.dae import DerivativeVar

    given = {} if scaling in (None, "auto") else dict(scaling)
    out = ComponentMap()
    for var in model.component_objects(Var, descend_into=True):
        name = var.name
        if name not in given and var.local_name in given:
            name = var.local_name
        state_scale = None
        if isinstance(var, DerivativeVar) and name not in given:
            st = var.get_state_var()
            sname = st.name if st.name in given else st.local_name
            if sname in given:
                span = max(s.last() - s.first() for s in var.get_continuousset_list())
                state_scale = abs(given[sname]) / span
        for vd in var.values():
            c = _char(vd, given.get(name, state_scale))
            out[vd] = float(np.clip(c, *_CLIP))
    return out


def apply_scaling(model, scaling="auto"):
    """Write the ``scaling_factor`` Suffix of ``model`` from characteristic values."""
    from pyomo.contrib.pynumero.interfaces.pyomo_nlp import PyomoNLP

    chars = characteristic_values(model, scaling)
    sf = model.component("scaling_factor")
    if sf is None:
        model.scaling_factor = sf = Suffix(direction=Suffix.EXPORT)
    sf.clear()
    for vd, c in chars.items():
        if not vd.fixed:
            sf[vd] = 1.0 / c
    nlp = PyomoNLP(model)
    cvec = np.array([chars.get(v, 1.0) for v in nlp.get_pyomo_variables()])
    jac = nlp.evaluate_jacobian().tocoo()
    scaled = np.abs(jac.data) * cvec[jac.col]
    rowmax = np.zeros(nlp.n_constraints())
    np.maximum.at(rowmax, jac.row, scaled)
    rowmax[rowmax == 0] = 1.0
    for con, r in zip(nlp.get_pyomo_constraints(), rowmax):
        sf[con] = float(np.clip(1.0 / r, *_CLIP))
    grad = np.abs(nlp.evaluate_grad_objective()) * cvec
    obj = nlp.get_pyomo_objective()
    # never scale the objective up: IPOPT's tolerances are relative to it
    sf[obj] = float(min(1.0, 1.0 / max(grad.max(initial=0.0), 1e-8)))
    return sf
