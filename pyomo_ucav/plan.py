"""A planning run as data: :class:`PlanSpec`, and :func:`run_plan`.

A model module returns a ``PlanSpec`` from its scenario (see
:mod:`pyomo_ucav.cli`); :func:`run_plan` hands it to the hp-adaptive driver.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Callable

from .hpconfig import HPConfig

__all__ = ["PlanSpec", "run_plan"]


@dataclass
class PlanSpec:
    """Everything the hp driver needs for one planning problem.

    Attributes
    ----------
    build : callable returning a fresh, undiscretised pyomo.dae model.
    mesh : initial Mesh, or ``{set name: Mesh}`` for several ContinuousSets.
    initialize : callable(model) setting the first initial guess, or None.
    config : the hp settings (:class:`~pyomo_ucav.hpconfig.HPConfig`: tolerance,
        node range, strategy, limits, solver and its options).
    """

    build: Callable[[], Any]
    mesh: Any
    initialize: Callable[[Any], None] | None = None
    config: HPConfig = field(default_factory=HPConfig)


def run_plan(spec: PlanSpec, verbose: bool = True, **settings):
    """:func:`pyomo_ucav.solve_hp` on ``spec``, with ``settings`` (HPConfig fields)
    replacing the spec's; returns its HPResult."""
    from .driver import solve_hp

    return solve_hp(
        spec.build, mesh=spec.mesh, config=spec.config.replace(**settings), initialize=spec.initialize, verbose=verbose
    )
