"""A planning run as data: :class:`PlanSpec`, and :func:`run_plan`.

A model module returns a ``PlanSpec`` from its scenario (see
:mod:`pyomo_ucav.cli`); :func:`run_plan` hands it to the hp-adaptive driver.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Callable

__all__ = ["PlanSpec", "run_plan"]


@dataclass
class PlanSpec:
    """Everything the hp driver needs for one planning problem.

    Attributes
    ----------
    build : callable returning a fresh, undiscretised pyomo.dae model.
    mesh : initial Mesh, or ``{set name: Mesh}`` for several ContinuousSets.
    initialize : callable(model) setting the first initial guess, or None.
    tol : mesh tolerance (eqs 34-35).
    degree_range : node range (N_min, N_max) per interval, e.g. (6, 12).
    strategy : 'curvature' (Darby-Hager-Rao, the paper's) or 'ph'.
    max_iterations : mesh iterations at most.
    solver, options : NLP solver name and pass-through options.
    warm_options : options replacing ``options``' on warm-started meshes.
    scheme : 'LGR' or 'LGR-flipped'.
    scaling : None, 'auto' or characteristic values by variable name.
    """

    build: Callable[[], Any]
    mesh: Any
    initialize: Callable[[Any], None] | None = None
    tol: float = 1e-6
    degree_range: tuple = (3, 10)
    strategy: str = "curvature"
    max_iterations: int = 10
    solver: str = "cyipopt"
    options: dict = field(default_factory=dict)
    scheme: str = "LGR"
    scaling: Any = None
    warm_options: dict = field(default_factory=dict)


def run_plan(spec: PlanSpec, verbose: bool = True):
    """Run :func:`pyomo_ucav.solve_hp` on ``spec``; returns its HPResult."""
    from .driver import solve_hp

    return solve_hp(spec.build, mesh=spec.mesh, tol=spec.tol, degree_range=spec.degree_range,
                    strategy=spec.strategy, max_iterations=spec.max_iterations,
                    solver=spec.solver, options=spec.options, scheme=spec.scheme,
                    initialize=spec.initialize, scaling=spec.scaling, verbose=verbose,
                    warm_options=spec.warm_options)
