"""pyomo_ucav: Legendre-Gauss-Radau collocation and hp-adaptive meshes for Pyomo.

``import pyomo_ucav`` registers ``TransformationFactory('pyomo_ucav.lgr')`` and
exposes the public API:

* :class:`Mesh` -- breakpoints and per-interval degree;
* :func:`solve` -- solve a discretised model, returning a :class:`SolveResult`
  (the module is :mod:`pyomo_ucav.solver`);
* :func:`solve_hp` -- hp-adaptive mesh refinement driver;
* :class:`Reuse`, :class:`ModelCache`, :class:`ReusableNLP` -- build once and
  solve with other data (:mod:`pyomo_ucav.reuse`).
"""

from .startup import defer_cyipopt_front_end, defer_eager_imports

defer_eager_imports()  # before anything imports scipy or matplotlib (pyomo_ucav.startup)
defer_cyipopt_front_end()  # cyipopt without scipy.optimize (pyomo_ucav.startup)

from .mesh import Grid, Mesh
from .results import SolveResult, SolverUnavailable, Trajectory
from .transformation import LGRTransformation, get_grid, lgr_sets
from .solver import solve, solver_available
from .costate import estimate_costates
from .hpconfig import HPConfig
from .mission import MissionPhase, MissionTrajectory
from .messages import Inbox, Message, MessageError
from .plan import PlanSpec, run_plan
from .driver import HPResult, MeshIteration, prepare_hp, solve_hp
from .reuse import ModelCache, Reuse, ReusableNLP
from .error import ErrorEstimate, estimate_errors
from .refine import RefineConfig, refine
from .warmstart import load_trajectories
from .horizon import Plan, RollingHorizon, WindowPlan

__version__ = "0.1.0"

__all__ = [
    "Mesh",
    "Grid",
    "LGRTransformation",
    "get_grid",
    "lgr_sets",
    "solve",
    "solver_available",
    "SolveResult",
    "SolverUnavailable",
    "Trajectory",
    "estimate_costates",
    "HPConfig",
    "MissionTrajectory",
    "MissionPhase",
    "Message",
    "MessageError",
    "Inbox",
    "PlanSpec",
    "run_plan",
    "solve_hp",
    "prepare_hp",
    "HPResult",
    "MeshIteration",
    "Reuse",
    "ModelCache",
    "ReusableNLP",
    "ErrorEstimate",
    "estimate_errors",
    "RefineConfig",
    "refine",
    "load_trajectories",
    "Plan",
    "RollingHorizon",
    "WindowPlan",
    "__version__",
]
