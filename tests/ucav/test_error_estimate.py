"""The hp error estimate on the UCAV model: compiled templates against the fine copy.

The formation model is the hardest case for the templates: two phase blocks, named
Expressions shared between the ODE and the envelope rows, rows skipped at the
ends of a phase, a scalar phase duration in every row.
"""

import numpy as np
import pyomo.environ as pyo
import pytest

from .conftest import SCENARIOS, requires_cyipopt

pytestmark = requires_cyipopt


@pytest.fixture(scope="module")
def solved_case1():
    import pyomo_ucav as pu
    from models.ucav import load_scenario, plan_spec

    spec = plan_spec(load_scenario(SCENARIOS / "offline_case1.toml"))
    mesh = {name: pu.Mesh.uniform(4, 5) for name in spec.mesh}
    m = spec.build()
    pyo.TransformationFactory("pyomo_ucav.lgr").apply_to(m, mesh=mesh)
    spec.initialize(m)
    res = pu.solve(m, options=spec.config.options)
    assert res.ok, res
    return spec, m, res


@pytest.mark.parametrize("bounds", ["states", "all"])
def test_templates_give_the_fine_copy_estimate(solved_case1, bounds):
    from pyomo_ucav.error import estimate_errors

    spec, m, res = solved_case1
    copy = estimate_errors(m, spec.build, method="copy", trajectories=res.trajectories, bounds=bounds)
    tpl = estimate_errors(m, method="template", trajectories=res.trajectories, bounds=bounds)
    assert sorted(tpl) == ["phase[1].t", "phase[2].t"]
    for name in copy:
        for field in ("integrated", "defect", "path", "curvature_ratio"):
            np.testing.assert_allclose(
                getattr(tpl[name], field),
                getattr(copy[name], field),
                rtol=1e-7,
                atol=1e-12,
                err_msg="%s %s" % (name, field),
            )
        assert tpl[name].worst_state == copy[name].worst_state
    # every state with an ODE has its row: 9 (beta is 0 in coordinated flight) x 2 aircraft per phase
    assert all(len(e.per_state) == 18 for e in tpl.values())


def test_path_rows_are_named_where_they_are_violated(solved_case1):
    from pyomo_ucav.error import estimate_errors

    _, m, res = solved_case1
    for est in estimate_errors(m, trajectories=res.trajectories).values():
        for k in range(est.mesh.intervals):
            if est.path[k] > 0:
                lo, hi = est.mesh.breakpoints[k], est.mesh.breakpoints[k + 1]
                assert lo <= est.path_where[k] <= hi
                assert est.path_rows[k]  # a constraint row or a bounded state
            else:
                assert np.isnan(est.path_where[k])
