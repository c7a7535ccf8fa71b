"""The ``pyomo-ucav plan`` protocol (see pyomo_ucav/cli.py): `plan_spec` and `report`.

``pyomo-ucav plan models/scenarios/offline_case1.toml --out runs/case1`` imports
this package (``[model] module = "models.ucav"``), calls ``load_scenario``,
hands `plan_spec` to the engine's hp-adaptive driver and finally calls
`report` with the driver's result.
"""

from pathlib import Path

from .guess import initialize
from .model import build_model
from .plots import plot_all_in_background
from .recheck import recheck
from .solution import extract


def plan_spec(scenario, escort=None):
    """A `pyomo_ucav.PlanSpec` for ``scenario``: builder, one mesh per phase set, hp settings.

    ``escort``: the tracks of the agents planned before (`build_model`, sequential planning)."""
    import pyomo_ucav
    from pyomo_ucav.hpconfig import HPConfig
    from pyomo_ucav.plan import PlanSpec

    degree = scenario.mesh.degree
    meshes = {
        f"phase[{p}].t": pyomo_ucav.Mesh.uniform(k, degree)
        for p, k in enumerate(scenario.intervals_per_phase(), start=1)
    }
    return PlanSpec(
        build=lambda: build_model(scenario, escort),
        mesh=meshes,
        initialize=lambda model: initialize(model, scenario),
        config=HPConfig(
            tol=scenario.mesh.tol,
            degree_range=tuple(scenario.mesh.node_range),
            strategy="curvature",
            max_iterations=scenario.mesh.max_refinements,
            solver=scenario.solver.name,
            options=dict(scenario.solver.options),
            scheme="LGR",
            end_bounds=True,  # the controls' polynomials within their bounds at each phase's end (recheck)
            warm_options=dict(scenario.solver.warm_options),
            nlp=scenario.solver.nlp,
        ),
    )


def report(hp_result, scenario, out_dir):
    """Figures into ``out_dir`` and the model's part of the result document."""
    sol = extract(hp_result.model, scenario)
    figures = plot_all_in_background(sol, scenario, Path(out_dir))  # on the other core
    check = recheck(sol, scenario)
    figures = figures.result()
    return {"solution": sol, "recheck": check.as_dict(), "figures": [str(f) for f in figures]}
