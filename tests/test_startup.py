"""pyomo_ucav.startup: Pyomo's eager scipy and matplotlib submodules and cyipopt's SciPy front
end are not loaded, and nothing misses them."""

import subprocess
import sys

CHILD = r"""
import sys
import pyomo_ucav
import pyomo.environ as pyo
from pyomo.common.dependencies import scipy, scipy_available
assert 'scipy.stats' not in sys.modules, 'scipy.stats loaded at import'
assert 'scipy.special' not in sys.modules, 'scipy.special loaded at import (quadrature is numpy only)'
m = pyo.ConcreteModel()
m.x = pyo.Var(initialize=0.0)
m.o = pyo.Objective(expr=(m.x - 2.0) ** 2)
res = pyomo_ucav.solve(m)
assert res.ok and abs(pyo.value(m.x) - 2.0) < 1e-6, res
assert 'scipy.sparse' in sys.modules and bool(scipy_available)
assert 'scipy.stats' not in sys.modules, 'scipy.stats loaded by a solve'
assert 'scipy.optimize' not in sys.modules and 'cyipopt.scipy_interface' not in sys.modules
import cyipopt
assert cyipopt.__version__ and cyipopt.Problem is not None
from cyipopt import minimize_ipopt  # the rest of the package, loaded on first use
import numpy as np
assert np.allclose(minimize_ipopt(lambda x: ((x - 3.0) ** 2).sum(), np.zeros(2)).x, 3.0)
assert 'scipy.optimize' in sys.modules
assert scipy.stats.norm.cdf(0.0) == 0.5  # still there, loaded on first use
import matplotlib
from matplotlib.figure import Figure
fig = Figure(); fig.add_subplot().plot([0, 1], [1, 0])
assert 'matplotlib.pyplot' not in sys.modules and 'matplotlib.pylab' not in sys.modules
import matplotlib.pyplot as plt  # a user's explicit import still works
assert plt.figure is not None
print('ok')
"""


def run(code):
    return subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)


def test_import_and_solve_without_scipy_stats():
    proc = run(CHILD)
    assert proc.returncode == 0 and proc.stdout.strip() == "ok", proc.stderr[-2000:]


def test_scipy_imported_first_is_left_alone():
    proc = run(
        "import scipy.special, matplotlib\nfrom pyomo_ucav.startup import defer_eager_imports\n"
        "print(defer_eager_imports())"
    )
    assert proc.returncode == 0 and proc.stdout.strip() == "[]", proc.stderr[-2000:]


def test_cyipopt_imported_first_is_left_alone():
    proc = run(
        "import cyipopt\nfrom pyomo_ucav.startup import defer_cyipopt_front_end\n"
        "print(defer_cyipopt_front_end(), 'scipy.optimize' in __import__('sys').modules)"
    )
    assert proc.returncode == 0 and proc.stdout.strip() == "False True", proc.stderr[-2000:]
