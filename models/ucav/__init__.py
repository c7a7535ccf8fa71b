"""The UCAV formation trajectory-planning model of the paper, for pyomo.dae / pyomo_ucav.

Typical use::

    from models.ucav import load_scenario, build_model, discretize, initialize, solve, extract, recheck
    scn = load_scenario("models/scenarios/offline_case1.toml")
    m = build_model(scn)           # undiscretised multi-phase pyomo.dae model
    discretize(m, scn)             # pyomo_ucav.lgr if available, else dae.collocation (Radau)
    initialize(m, scn)             # straight-line guess
    summary = solve(m, scn)        # IPOPT (cyipopt)
    sol = extract(m, scn)          # numpy arrays per vehicle and phase, objective terms
    report = recheck(sol, scn)     # independent re-integration and constraint re-check
    plot_all(sol, scn, "figures")  # the paper's Figs 7-14

or ``python -m models.ucav SCENARIO.toml --out DIR`` (fixed mesh) and
``pyomo-ucav plan SCENARIO.toml --out DIR`` (hp-adaptive, via `plan_spec`/`report`) and
``pyomo-ucav online ONLINE.toml --out DIR`` (rolling horizon, via `load_online`/`run_online`).
"""

from .guess import initialize
from .model import build_model
from .plots import plot_all
from .online import load_online, run_online
from .protocol import plan_spec, report
from .recheck import RecheckReport, recheck
from .run import run_scenario
from .sequential import plan_sequential, run_sequential
from .scenario import Scenario, ScenarioError, load_scenario, scenario_from_dict
from .solution import extract, relative_motion
from .transcribe import SolveSummary, discretize, solve

__all__ = [
    "Scenario",
    "ScenarioError",
    "load_scenario",
    "scenario_from_dict",
    "build_model",
    "discretize",
    "initialize",
    "solve",
    "SolveSummary",
    "extract",
    "relative_motion",
    "recheck",
    "RecheckReport",
    "plot_all",
    "run_scenario",
    "plan_spec",
    "report",
    "load_online",
    "run_online",
    "plan_sequential",
    "run_sequential",
]
