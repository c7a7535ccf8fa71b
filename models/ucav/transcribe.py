"""Discretise and solve a formation model on a fixed mesh.

`discretize` discretises every phase set ``m.phase[p].t`` with the engine's
``pyomo_ucav.lgr`` (the paper's LGR, one mesh per set, in one call): the same
transcription the hp driver applies to every mesh, so a fixed-mesh run and an
hp run of one mesh solve the same NLP. The controls at the non-collocated end
of each phase (tau = 1) enter no row and are not NLP variables; after a solve
they hold their interval's polynomial extrapolated there
(`pyomo_ucav.results.fill_noncollocated`).

`solve` runs IPOPT in process (``pyomo_ucav.solve``) with the scenario's
options and returns a `SolveSummary` (termination, iterations, wall time).
"""

from dataclasses import dataclass

import pyomo.environ as pyo
from pyomo.common.collections import ComponentMap

from .variables import STATES


def discretize(model, scenario=None, intervals=None, degree=None):
    """Discretise every phase of ``model`` in place by ``pyomo_ucav.lgr`` and return it.

    ``intervals`` (int or one int per phase) and ``degree`` (LGR points per
    interval) default to the scenario's ``[mesh]``.
    """
    import pyomo_ucav

    scenario = scenario or model.ucav.scenario
    n_phases = len(model.P)
    intervals = intervals or scenario.intervals_per_phase()
    if isinstance(intervals, int):
        intervals = [intervals] * n_phases
    degree = degree or scenario.mesh.degree
    # one call for all phase sets (every Integral is rebuilt once all sets are discretised)
    meshes = ComponentMap((model.phase[p].t, pyomo_ucav.Mesh.uniform(k, degree)) for p, k in zip(model.P, intervals))
    # the controls' polynomials within their bounds at each phase's non-collocated end too
    # (pyomo_ucav.transformation: end_bounds), as the re-check reads them
    pyo.TransformationFactory("pyomo_ucav.lgr").apply_to(model, mesh=meshes, end_bounds=True)
    model.ucav_discretization = {"method": "lgr", "intervals": list(intervals), "degree": degree}
    return model


def collocated_points(block):
    """Points of ``block.t`` where the collocation equations hold (keys of the d<state> equations)."""
    disc = block.component("d" + STATES[0] + "_disc_eq")
    if disc is None:
        raise RuntimeError(f"{block.name}: no '{'d' + STATES[0]}_disc_eq'; discretise the model first")
    return sorted({t for (_, t) in disc.keys()})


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
    """Solve a discretised, initialised model with the scenario's solver and options
    (``pyomo_ucav.solve``: in-process IPOPT with its iteration count). Keyword
    ``options`` override the scenario's ``[solver.options]``.
    """
    import pyomo_ucav

    scenario = scenario or model.ucav.scenario
    opts = {**scenario.solver.options, **options}
    res = pyomo_ucav.solve(model, solver=scenario.solver.name, options=opts, tee=tee)
    return SolveSummary(
        termination=res.status,
        optimal=res.ok,
        iterations=res.iterations or 0,
        wall_time=res.wall_time,
        objective=res.objective,
        message=res.message,
    )
