"""Start-up cost: Pyomo's eager imports of scipy's and matplotlib's submodules, and
cyipopt's SciPy front end, made lazy.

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

``import cyipopt`` runs ``cyipopt/__init__.py``, which imports its
``scipy_interface`` (``minimize_ipopt``) and with it ``scipy.optimize``:
0.10 s of every solving process on this machine (``python -X importtime``;
issue 9), for a front end PyNumero never calls. PyNumero needs ``Problem``,
``STATUS_MESSAGES``, ``CyIpoptEvaluationError`` and ``__version__``, all in the
compiled ``ipopt_wrapper`` and the small ``cyipopt.version`` and
``cyipopt.exceptions``. :func:`defer_cyipopt_front_end` registers the package
``cyipopt`` with those names and without running its ``__init__``; the first
request for any other name (``cyipopt.minimize_ipopt``) runs the real
``__init__`` into the same module, so a user's code sees the whole package.
"""

from __future__ import annotations

import importlib
import importlib.util
import sys
import types

__all__ = ["defer_eager_imports", "defer_cyipopt_front_end"]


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


class _CyipoptCore(types.ModuleType):
    """The package ``cyipopt`` with its compiled core only (module doc); any other
    attribute runs the package's own ``__init__`` first."""

    def __getattr__(self, name):
        if name.startswith("__") or self.__dict__.get("_pyomo_ucav_whole"):
            raise AttributeError("module 'cyipopt' has no attribute %r" % name)
        self.__dict__["_pyomo_ucav_whole"] = True
        self.__spec__.loader.exec_module(self)  # the real __init__, into this module
        return getattr(self, name)


def defer_cyipopt_front_end() -> bool:
    """Register ``cyipopt`` without its SciPy front end (module doc); True if done.
    Left alone: cyipopt already imported, not installed, or laid out otherwise
    than cyipopt 1.x (a compiled top-level ``ipopt_wrapper``)."""
    if "cyipopt" in sys.modules:
        return False
    try:
        spec = importlib.util.find_spec("cyipopt")
        core = importlib.util.find_spec("ipopt_wrapper")
    except (ImportError, ValueError):
        return False
    if spec is None or spec.loader is None or not spec.submodule_search_locations or core is None:
        return False
    module = _CyipoptCore(spec.name)
    module.__spec__, module.__path__ = spec, list(spec.submodule_search_locations)
    module.__file__, module.__loader__, module.__package__ = spec.origin, spec.loader, spec.name
    sys.modules["cyipopt"] = module
    try:
        wrapper = importlib.import_module("ipopt_wrapper")  # imports cyipopt.exceptions, a submodule
        version = importlib.import_module("cyipopt.version")
        # what the package's `from ipopt_wrapper import *` gives, and what PyNumero reads
        names = list(getattr(wrapper, "__all__", ())) + ["Problem", "STATUS_MESSAGES", "CyIpoptEvaluationError"]
        for name in names:
            setattr(module, name, getattr(wrapper, name))
        setattr(module, "__version__", version.__version__)
    except Exception:
        for name in [n for n in sys.modules if n == "cyipopt" or n.startswith("cyipopt.")]:
            del sys.modules[name]
        return False
    return True
