"""Benchmark optimal-control problems with known optima, as undiscretised pyomo.dae models.

========================  =====================================  ===========================
module                    problem                                reference optimum
========================  =====================================  ===========================
``bryson_denham``         double integrator, x <= 1/9            J = 4 (analytic)
``brachistochrone``       yapss, x_f = 1 ft, y_f free            t_f = sqrt(pi/g) = 0.3124801
``linear_quadratic``      scalar LQ with terminal cost           J = 0.5472430 (closed form)
``goddard``               COPS normalised Goddard rocket         h_f = 1.0128
``min_time_climb``        Bryson F-4, yapss flat Earth           t_f = 320.45 s
``hypersensitive``        Rao & Mease, t_f = 10000               J = 3.36206
========================  =====================================  ===========================

Every module exposes ``build(**params)`` (an undiscretised ``ConcreteModel``),
``initialize(m)`` (a guess on the discretised model) and ``REFERENCE`` (``objective``,
``rtol``, ``source``, ``notes``); problems with a Lagrange cost also expose
``running_cost(m, t)``, the rule of their ``Integral`` ``m.J``, and build the same cost in
Mayer form with ``build(cost='mayer')``: a state ``m.cost`` with ``m.dcostdt == running_cost``,
``m.cost[0] = 0``, and ``m.cost[1]`` in the objective (``_common.add_cost``; ``initialize``
sets it to the cumulative integral of the guess).

Conventions of the models:

* time is the normalised ``m.t`` = ContinuousSet on [0, 1]; the final time is the Var
  ``m.tf`` (fixed when the horizon is fixed) and multiplies every right-hand side,
  ``m.d<x>dt[t] == m.tf * f(...)``;
* ODEs are Constraints ``m.ode_<x>`` over all of ``m.t``; the discretiser decides which
  points are collocated;
* the objective is ``m.obj``; its value is in the units of ``REFERENCE['objective']``.
"""

import importlib

__all__ = ["PROBLEMS", "load"]

PROBLEMS = (
    "bryson_denham",
    "brachistochrone",
    "linear_quadratic",
    "goddard",
    "min_time_climb",
    "hypersensitive",
)


def load(name):
    """The benchmark module ``models.benchmarks.<name>``."""
    if name not in PROBLEMS:
        raise KeyError("unknown benchmark %r; choose from %s" % (name, ", ".join(PROBLEMS)))
    return importlib.import_module("%s.%s" % (__name__, name))
