"""Helpers shared by the benchmark modules (not part of their public interface)."""

from pyomo.environ import value


def lerp(a, b, s):
    """Linear interpolation between ``a`` (s = 0) and ``b`` (s = 1)."""
    return a + (b - a) * s


def set_derivatives(m, rhs):
    """Set each ``m.d<x>dt[t]`` to the ODE right-hand side ``rhs(m, t)[x]`` at the current guess.

    Only points that exist in the DerivativeVar are touched, so this works after
    ``dae.collocation`` and after ``pyomo_ucav.lgr`` alike.
    """
    for t in m.t:
        for name, expr in rhs(m, t).items():
            dvar = getattr(m, "d%sdt" % name)
            if t in dvar:
                dvar[t].set_value(value(expr))
