"""Discretise and solve a formation model.

`discretize` discretises every phase set ``m.phase[p].t``: with
``pyomo_ucav.lgr`` (the paper's LGR, one mesh per set, one call) when the
engine is importable, otherwise with pyomo.dae's ``dae.collocation``
LAGRANGE-RADAU (flipped LGR), one call per set followed by
`rebuild_integrals`.  Controls at the non-collocated point of each phase
(tau = 1 for LGR, tau = 0 for flipped Radau) enter no collocation equation;
`tie_free_controls` equates them to the nearest collocated value so the NLP
has no free directions (the hp driver of pyomo_ucav, which discretises by
itself, works without this: those controls are bounded).

`solve` runs IPOPT (``pyomo_ucav.solve``, or ``SolverFactory('cyipopt')``
without the engine) with the scenario's options and returns a `SolveSummary`
(termination, iterations, wall time).
"""
import time
from dataclasses import dataclass

import pyomo.environ as pyo
from pyomo.common.collections import ComponentMap
from pyomo.dae import Integral

from .variables import CONTROLS, STATES


def lgr_engine():
    """The ``pyomo_ucav`` module if its LGR transformation is importable and registered, else None."""
    try:
        import pyomo_ucav
    except Exception:  # the engine is being written; any import failure means "not yet"
        return None
    if getattr(pyomo_ucav, "Mesh", None) is None or pyo.TransformationFactory("pyomo_ucav.lgr") is None:
        return None
    return pyomo_ucav


def discretize(model, scenario=None, intervals=None, degree=None, method="auto"):
    """Discretise every phase of ``model`` in place and return it.

    ``intervals`` (int or one int per phase) and ``degree`` (LGR points per
    interval) default to the scenario's ``[mesh]``.  ``method`` is "auto",
    "lgr" (pyomo_ucav) or "dae" (pyomo.dae collocation).
    """
    scenario = scenario or model.ucav.scenario
    n_phases = len(model.P)
    intervals = intervals or scenario.intervals_per_phase()
    if isinstance(intervals, int):
        intervals = [intervals] * n_phases
    degree = degree or scenario.mesh.degree
    engine = lgr_engine() if method in ("auto", "lgr") else None
    if method == "lgr" and engine is None:
        raise RuntimeError("method='lgr' needs pyomo_ucav with the 'pyomo_ucav.lgr' transformation")
    if engine is not None:
        # one call for all phase sets: pyomo.dae's block_fully_discretized() only looks at the
        # top-level block, so per-set calls would turn the Integrals of sets not yet discretised
        # into 2-point trapezoids (see `rebuild_integrals`)
        meshes = ComponentMap((model.phase[p].t, engine.Mesh.uniform(k, degree))
                              for p, k in zip(model.P, intervals))
        pyo.TransformationFactory("pyomo_ucav.lgr").apply_to(model, mesh=meshes)
    else:
        integrals = list(model.component_objects(Integral, descend_into=True))
        for p, k in zip(model.P, intervals):
            pyo.TransformationFactory("dae.collocation").apply_to(
                model, wrt=model.phase[p].t, nfe=k, ncp=degree, scheme="LAGRANGE-RADAU")
        rebuild_integrals(model, integrals)
    model.ucav_discretization = {"method": "lgr" if engine else "dae", "intervals": list(intervals),
                                 "degree": degree}
    tie_free_controls(model)
    return model


def rebuild_integrals(model, integrals):
    """Rebuild pyomo.dae Integrals (and the objective) once every phase set is discretised.

    pyomo.dae rebuilds Integrals as soon as ``block_fully_discretized(model)``
    holds, and that only checks ContinuousSets of the top-level block; with the
    sets on ``m.phase[p]`` it fires after the first ``apply_to`` and leaves every
    Integral as a trapezoid over tau = 0 and 1 only.  This redoes what pyomo.dae
    does (colloc.py: clear, reset ``_constructed``, construct) at the right time.
    """
    for comp in integrals + list(model.component_objects(pyo.Objective, descend_into=True)):
        comp.clear()
        comp._constructed = False
        comp.construct()


def collocated_points(block):
    """Points of ``block.t`` where the collocation equations hold (keys of the d<state> equations)."""
    disc = block.component("d" + STATES[0] + "_disc_eq")
    if disc is None:
        raise RuntimeError(f"{block.name}: no '{'d' + STATES[0]}_disc_eq'; discretise the model first")
    return sorted({t for (_, t) in disc.keys()})


def tie_free_controls(model):
    """Equate each control at a non-collocated point to its value at the nearest collocated point."""
    for p in model.P:
        b = model.phase[p]
        coll = collocated_points(b)
        free = [t for t in b.t if t not in set(coll)]
        pairs = [(t, min(coll, key=lambda c: abs(c - t))) for t in free]
        b.control_tie = pyo.Constraint(
            [(c, i, k) for c in CONTROLS for i in model.V for k in range(len(pairs))],
            rule=lambda b, c, i, k: getattr(b, c)[i, pairs[k][0]] == getattr(b, c)[i, pairs[k][1]])


@dataclass
class SolveSummary:
    """Outcome of one NLP solve.

    Attributes: termination (pyomo TerminationCondition as str), optimal (bool),
    iterations (IPOPT iterations), wall_time (s), objective (value of
    ``model.objective``), message (IPOPT status message).
    """

    termination: str  # "optimal" or the solver's status
    optimal: bool
    iterations: int
    wall_time: float
    objective: float
    message: str


def solve(model, scenario=None, tee=False, **options):
    """Solve a discretised, initialised model with the scenario's solver and options.

    Uses ``pyomo_ucav.solve`` when the engine is importable (in-process IPOPT
    with iteration count), else ``SolverFactory``.  Keyword ``options``
    override the scenario's ``[solver.options]``.
    """
    scenario = scenario or model.ucav.scenario
    opts = {**scenario.solver.options, **options}
    engine = lgr_engine()
    if engine is not None:
        res = engine.solve(model, solver=scenario.solver.name, options=opts, tee=tee)
        return SolveSummary(termination=res.status, optimal=res.ok, iterations=res.iterations or 0,
                            wall_time=res.wall_time, objective=res.objective, message=res.message)
    solver = pyo.SolverFactory(scenario.solver.name)
    iterations = [0]
    start = time.perf_counter()
    if scenario.solver.name == "cyipopt":
        for k, v in opts.items():
            solver.config.options[k] = v

        def count(*args):  # old-style callback: (nlp, alg_mod, iter_count, ...)
            iterations[0] = int(args[2])
            return True
        solver.config.intermediate_callback = count
        results = solver.solve(model, tee=tee)
    else:
        results = solver.solve(model, tee=tee, options=opts)
    ok = pyo.check_optimal_termination(results)
    return SolveSummary(termination="optimal" if ok else str(results.solver.termination_condition),
                        optimal=ok, iterations=iterations[0], wall_time=time.perf_counter() - start,
                        objective=pyo.value(model.objective),
                        message=str(getattr(results.solver, "message", "")))
