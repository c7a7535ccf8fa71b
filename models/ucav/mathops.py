"""One math namespace for numpy arrays and Pyomo expressions.

The vehicle, threat and formation functions are written once and evaluated
either on numpy arrays (re-checks, plots, tests) or on Pyomo components
(the optimal-control model).  They take ``ops=None`` and call
``ops = ops_for(...)`` on their arguments; pass ``ops=NUMPY`` or ``ops=PYOMO``
to force a backend.  Only smooth functions are offered (ref §8: no abs, max,
min or table look-ups inside the NLP).
"""

from types import SimpleNamespace

import numpy as np
import pyomo.environ as pyo

NUMPY = SimpleNamespace(
    name="numpy",
    exp=np.exp,
    log=np.log,
    sqrt=np.sqrt,
    tanh=np.tanh,
    cosh=np.cosh,
    sin=np.sin,
    cos=np.cos,
    tan=np.tan,
    acos=np.arccos,
)
PYOMO = SimpleNamespace(
    name="pyomo",
    exp=pyo.exp,
    log=pyo.log,
    sqrt=pyo.sqrt,
    tanh=pyo.tanh,
    cosh=pyo.cosh,
    sin=pyo.sin,
    cos=pyo.cos,
    tan=pyo.tan,
    acos=pyo.acos,
)


def _is_pyomo(value):
    """True for Pyomo Vars, Params and expressions (they carry this method)."""
    return hasattr(value, "is_potentially_variable")


def ops_for(*values):
    """Return PYOMO if any argument is a Pyomo object, else NUMPY."""
    for v in values:
        if isinstance(v, (tuple, list)):
            if any(_is_pyomo(w) for w in v):
                return PYOMO
        elif _is_pyomo(v):
            return PYOMO
    return NUMPY
