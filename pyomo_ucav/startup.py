"""Start-up cost: Pyomo's eager imports of scipy's and matplotlib's submodules, made lazy.

Pyomo's ``pyomo.common.dependencies`` declares scipy and matplotlib deferred
imports whose callbacks import more the moment anyone first imports them:
``_finalize_scipy`` loads ``scipy.stats``, ``scipy.integrate``,
``scipy.sparse`` and ``scipy.spatial`` (here triggered by
:mod:`pyomo_ucav.quadrature`'s ``scipy.special``), ``_finalize_matplotlib``
loads ``matplotlib.pyplot`` and ``matplotlib.pylab``. ``scipy.stats`` alone is
0.4-0.7 s of every process on this machine (``python -X importtime -c "import
pyomo_ucav"``; issue 9), and none of it is used on our path: SciPy >= 1.9
loads a submodule on first attribute access (``scipy.stats`` works without an
import), and our figures use matplotlib's object API (``Figure``), never
pyplot. :func:`defer_eager_imports` replaces the two callbacks: scipy's
imports ``scipy.sparse`` only (PyNumero's matrices), matplotlib's keeps
Pyomo's switch to the Agg backend under test and imports nothing.
``bench/bench_startup.py`` measures the effect.

It must run before scipy and matplotlib are imported: :mod:`pyomo_ucav` calls
it first. A module already loaded, or Pyomo internals other than expected
here, are left alone (the cost is then Pyomo's usual one).
"""

from __future__ import annotations

import sys

__all__ = ["defer_eager_imports"]


def _scipy_sparse_only(module, available):
    if available:
        import scipy.sparse  # noqa: F401


def _matplotlib_nothing(module, available):
    from pyomo.common.dependencies import in_testing_environment

    if available and in_testing_environment():
        module.use("Agg")  # as Pyomo's own callback does


#: module -> (Pyomo's availability indicator, Pyomo's callback, the replacement)
_REPLACEMENTS = {
    "scipy": ("scipy_available", "_finalize_scipy", _scipy_sparse_only),
    "matplotlib": ("matplotlib_available", "_finalize_matplotlib", _matplotlib_nothing),
}


def defer_eager_imports() -> list:
    """Replace Pyomo's callbacks (module doc); returns the modules whose callback changed."""
    from pyomo.common import dependencies as deps

    changed = []
    for module, (indicator_name, original_name, replacement) in _REPLACEMENTS.items():
        if module in sys.modules:
            continue
        indicator = getattr(deps, indicator_name, None)
        original = getattr(deps, original_name, None)
        if original is None or indicator is None or getattr(indicator, "_callback", None) is not original:
            continue
        indicator._callback = replacement
        changed.append(module)
    return changed
