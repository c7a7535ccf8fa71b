"""A minimal model module implementing the plan protocol (for CLI tests).

Scenario keys: ``[model] module``, ``[problem] T`` (s, 0 < T <= 10),
``[mesh] intervals, degree``. Problem: the LQ benchmark of
``models/benchmarks/linear_quadratic.py`` with horizon T.
"""

import tomllib

import pyomo_ucav as pu
from models.benchmarks import linear_quadratic as lq


def load_scenario(path):
    with open(path, "rb") as fh:
        doc = tomllib.load(fh)
    T = doc.get("problem", {}).get("T")
    if not isinstance(T, (int, float)) or not 0 < T <= 10:
        raise ValueError("%s: field 'problem.T' must be a number in (0, 10], got %r" % (path, T))
    return doc


def plan_spec(scenario):
    mesh = scenario.get("mesh", {})
    return pu.PlanSpec(
        build=lambda: lq.build(T=scenario["problem"]["T"]),
        mesh=pu.Mesh.uniform(mesh.get("intervals", 2), mesh.get("degree", 4)),
        initialize=lq.initialize,
        config=pu.HPConfig(tol=1e-8, degree_range=(3, 10), options={"tol": 1e-11}),
    )


def report(hp, scenario, out_dir):
    traj = hp.result.trajectory
    (out_dir / "toy.txt").write_text("objective %.12g\n" % hp.objective)
    return {"time": traj.time, "x": traj["x"], "optimum": lq.optimum(T=scenario["problem"]["T"])}
