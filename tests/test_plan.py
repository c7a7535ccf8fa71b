"""pyomo_ucav.plan: a PlanSpec holds a planning run as data, run_plan hands it to solve_hp.

With the driver replaced by a recorder (no solve): the spec's build, mesh, initialize and
config reach solve_hp unchanged, keyword settings replace the config's fields (the spec's
own config is left alone), and a bad setting is refused by name before any solve. With
the real driver (IPOPT) the settings take effect in the run.
"""

import pytest

import pyomo_ucav as pu
import pyomo_ucav.driver as driver
from pyomo_ucav.hpconfig import HPConfig
from pyomo_ucav.plan import PlanSpec, run_plan

from .conftest import requires_cyipopt
from .hp_problems import lq, lq_optimum


@pytest.fixture
def recorder(monkeypatch):
    """solve_hp replaced: every call's arguments recorded, a sentinel returned."""
    calls = []

    def solve_hp(build, **kwargs):
        calls.append(dict(build=build, **kwargs))
        return "hp result"

    monkeypatch.setattr(driver, "solve_hp", solve_hp)
    return calls


def initialize(m):
    pass


def spec(**config):
    return PlanSpec(build=lq, mesh=pu.Mesh.uniform(2, 3), initialize=initialize, config=HPConfig(**config))


def test_plan_spec_defaults_are_the_default_settings():
    s = PlanSpec(build=lq, mesh=pu.Mesh.uniform(2, 3))
    assert s.initialize is None and s.config == HPConfig()


def test_run_plan_hands_the_spec_to_solve_hp(recorder):
    """build, mesh, initialize and config go to solve_hp as they are; its result comes back;
    verbose is True unless told."""
    s = spec(tol=1e-4, strategy="ph", options={"max_iter": 50})
    assert run_plan(s) == "hp result"
    assert run_plan(s, verbose=False) == "hp result"
    first, second = recorder
    assert first["build"] is lq and first["mesh"] is s.mesh and first["initialize"] is initialize
    assert first["config"] == s.config and first["verbose"] is True
    assert second["verbose"] is False
    assert set(first) == {"build", "mesh", "config", "initialize", "verbose"}


def test_settings_replace_the_specs_config(recorder):
    """Keyword settings win over the spec's HPConfig field by field; the rest is the spec's,
    and the spec itself is not changed."""
    s = spec(tol=1e-4, strategy="ph", max_iterations=7, options={"max_iter": 50})
    run_plan(s, verbose=False, max_iterations=2, tol=1e-9, options={"tol": 1e-12})
    cfg = recorder[0]["config"]
    assert cfg.max_iterations == 2 and cfg.tol == 1e-9 and cfg.options == {"tol": 1e-12}
    assert cfg.strategy == "ph" and cfg.degree_range == s.config.degree_range
    assert cfg == s.config.replace(max_iterations=2, tol=1e-9, options={"tol": 1e-12})
    assert s.config.max_iterations == 7 and s.config.tol == 1e-4 and s.config.options == {"max_iter": 50}


@pytest.mark.parametrize(
    "settings, error, message",
    [
        ({"tolerance": 1e-3}, TypeError, "unknown hp setting(s) tolerance"),
        ({"max_iterations": 0}, ValueError, "'max_iterations' must be an integer >= 1"),
        ({"strategy": "h"}, ValueError, "'strategy' must be one of curvature, ph"),
    ],
)
def test_a_bad_setting_is_refused_by_name_before_any_solve(recorder, settings, error, message):
    with pytest.raises(error) as err:
        run_plan(spec(), verbose=False, **settings)
    assert message in str(err.value)
    assert recorder == []


@requires_cyipopt
def test_the_driver_runs_with_every_setting_of_the_plan():
    """run_plan hands the whole config over: the run's config is the spec's, and two
    settings whose effect is visible (max_iterations, warm_start) take effect."""
    spec = pu.PlanSpec(
        build=lq,
        mesh=pu.Mesh.uniform(2, 3),
        config=HPConfig(tol=1e-12, max_iterations=2, strategy="ph", warm_start="primal", options={"tol": 1e-10}),
    )
    hp = pu.run_plan(spec, verbose=False)
    assert hp.config == spec.config
    assert len(hp.history) == 2 and hp.reason == "max_iterations"
    assert [h.warm_start for h in hp.history] == ["cold", "primal"]
    assert pu.run_plan(spec, verbose=False, max_iterations=1).config.max_iterations == 1
    # the defaults are one set: solve_hp without settings runs with HPConfig()
    assert pu.solve_hp(lq, mesh=pu.Mesh.uniform(2, 4), verbose=False).config == HPConfig()


@requires_cyipopt
def test_a_tolerance_setting_takes_effect_in_the_run():
    """The spec's tol = 1e-3 accepts the first mesh (its error is 5e-4); tol = 1e-9 given to
    run_plan refines on, meets 1e-9 and J* of x' = x + u (tests/hp_problems.py) to 1e-10."""
    s = PlanSpec(build=lq, mesh=pu.Mesh.uniform(2, 3), config=HPConfig(tol=1e-3))
    loose = run_plan(s, verbose=False)
    tight = run_plan(s, verbose=False, tol=1e-9)
    assert loose.converged and len(loose.history) == 1
    assert 1e-9 < loose.history[-1].max_error <= 1e-3
    assert tight.converged and len(tight.history) > 1 and tight.history[-1].max_error <= 1e-9
    assert sum(tight.mesh.degrees) > sum(loose.mesh.degrees)
    assert tight.objective == pytest.approx(lq_optimum(), rel=1e-10)
    assert loose.objective != pytest.approx(lq_optimum(), rel=1e-6)
