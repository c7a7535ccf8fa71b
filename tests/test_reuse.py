"""An NLP written once and solved with other data (``pyomo_ucav.reuse``).

The problem: min ½ c x(T)² + ½∫(x²+u²), ẋ = a x + u, with the horizon ``T``
and the initial state ``x0`` as data (fixed Vars) and a control bound
``u >= u_min`` as data (a Var bound). Its optimum without the bound is
x0² J*(T) (tests/hp_problems.lq_optimum, the Riccati value); a solve on a kept
NLP must equal a fresh build's solve with the same data.
"""

import numpy as np
import pyomo.environ as pyo
import pytest
from pyomo.dae import ContinuousSet, DerivativeVar, Integral

import pyomo_ucav as pu
from pyomo_ucav.reuse import ModelCache, Reuse, ReusableNLP, StaleNLP

from .conftest import requires_cyipopt
from .hp_problems import lq_optimum

pytestmark = requires_cyipopt

C, A = 2.0, 1.0
TOL = {"tol": 1e-10}


def build(T=2.0, x0=1.0, u_min=None):
    m = pyo.ConcreteModel(name="lq_data")
    m.t = ContinuousSet(bounds=(0.0, 1.0))
    m.T = pyo.Var(initialize=T)
    m.T.fix(T)
    m.x = pyo.Var(m.t, initialize=1.0)
    m.u = pyo.Var(m.t, initialize=0.0, bounds=(u_min, None))
    m.dxdt = DerivativeVar(m.x, wrt=m.t)
    m.ode = pyo.Constraint(m.t, rule=lambda m, t: m.dxdt[t] == m.T * (A * m.x[t] + m.u[t]))
    m.x[0.0].fix(x0)
    m.cost = Integral(m.t, wrt=m.t, rule=lambda m, t: 0.5 * m.T * (m.x[t] ** 2 + m.u[t] ** 2))
    m.obj = pyo.Objective(expr=0.5 * C * m.x[1.0] ** 2 + m.cost)
    return m


def update(m, T=2.0, x0=1.0, u_min=None):
    m.T.fix(T)
    m.x[0.0].fix(x0)
    for u in m.u.values():
        u.setlb(u_min)


MESH = pu.Mesh.uniform(4, 6)


def free_horizon(m):
    """The horizon T, a datum, freed within [0.5, 3]."""
    m.T.unfix()
    m.T.setlb(0.5)
    m.T.setub(3.0)
    return m


def discretised(**data):
    m = build(**data)
    pyo.TransformationFactory("pyomo_ucav.lgr").apply_to(m, mesh={"t": MESH})
    return m


@pytest.mark.parametrize("kind", ["nl-file", "templates"])
def test_kept_nlp_solves_new_data_as_a_fresh_build(kind):
    """Both kept NLPs: the NL file written once with the data as held variables, and the
    template NLP whose constants (and eliminated form's offset) are read again."""
    from pyomo_ucav.reuse import ReusableTemplateNLP

    m = discretised()
    nlp = ReusableNLP(m) if kind == "nl-file" else ReusableTemplateNLP(m)
    first = pu.solve(m, options=TOL, nlp=nlp)
    assert first.ok and first.objective == pytest.approx(lq_optimum(2.0, C, A), rel=1e-8)
    for data in ({"T": 1.5, "x0": 0.5}, {"T": 3.0, "x0": -2.0}, {"T": 2.0, "x0": 1.0, "u_min": -0.3}):
        update(m, **data)
        kept = pu.solve(m, options=TOL, nlp=nlp)
        fresh_model = discretised(**data)
        fresh = pu.solve(fresh_model, options=TOL, backend="asl")
        assert kept.ok and fresh.ok
        assert kept.objective == pytest.approx(fresh.objective, rel=1e-9, abs=1e-12)
        if "u_min" not in data:  # the Riccati value scales with x0^2
            assert kept.objective == pytest.approx(data["x0"] ** 2 * lq_optimum(data["T"], C, A), rel=1e-7)
        else:  # the bound binds: the optimum rises, and u stays above it
            assert kept.objective > lq_optimum(2.0, C, A) * (1 + 1e-6)
            assert min(pyo.value(u) for u in m.u.values()) >= -0.3 - 1e-7
        for t in m.t:
            assert pyo.value(m.x[t]) == pytest.approx(pyo.value(fresh_model.x[t]), abs=1e-7)
    if kind == "templates":
        assert nlp.reduced.n_primals() == first.n_variables and nlp.rebuilds == 0
        return
    # the fixed variables are NLP variables of the written file, still fixed in the model, and
    # held out of what IPOPT solves: it has the size of a fresh build's eliminated NLP
    from pyomo.common.collections import ComponentSet
    from pyomo.contrib.pynumero.interfaces.pyomo_nlp import PyomoNLP

    from pyomo_ucav.solver import eliminated_nlp

    written = ComponentSet(nlp.variables)
    assert m.T.fixed and m.x[0.0].fixed and m.T in written and m.x[0.0] in written
    assert nlp.reduced.n_primals() == eliminated_nlp(PyomoNLP(fresh_model), fresh_model).n_primals()


def test_structural_changes_are_refused():
    m = discretised()
    nlp = ReusableNLP(m)
    m.ode[m.t.at(3)].deactivate()
    with pytest.raises(StaleNLP, match="deactivated"):
        nlp.refresh()
    m.ode[m.t.at(3)].activate()
    m.extra = pyo.Constraint(expr=m.u[1.0] >= -10)
    with pytest.raises(StaleNLP, match="active constraints"):
        nlp.refresh()
    m.del_component(m.extra)
    nlp.refresh()
    m.p = pyo.Param(initialize=1.0, mutable=True)
    nlp2 = ReusableNLP(m)
    m.p = 2.0
    with pytest.raises(StaleNLP, match="mutable Param"):
        nlp2.refresh()


def test_hp_runs_on_kept_models_match_fresh_runs():
    cache = ModelCache()
    mesh = {"t": pu.Mesh.uniform(2, 3)}
    kw = dict(mesh=mesh, tol=1e-8, options=TOL, verbose=False)
    runs = []
    for T, x0 in ((2.0, 1.0), (2.5, 0.7)):
        reuse = Reuse(cache, "lq", lambda m, T=T, x0=x0: update(m, T, x0))
        kept = pu.solve_hp(lambda: build(T, x0), reuse=reuse, **kw)
        fresh = pu.solve_hp(lambda: build(T, x0), **kw)
        assert kept.reason == fresh.reason == "converged"
        assert kept.objective == pytest.approx(fresh.objective, rel=1e-9)
        assert kept.objective == pytest.approx(x0**2 * lq_optimum(T, C, A), rel=1e-7)
        assert [h.meshes for h in kept.history] == [h.meshes for h in fresh.history]
        runs.append(kept)
    # the second run found every mesh of the first kept: no build, no transformation
    shared = min(len(runs[0].history), len(runs[1].history))
    for h in runs[1].history[:shared]:
        assert "reuse" in h.timings and "build" not in h.timings and "transform" not in h.timings
    assert cache.hits >= shared and "lq" in cache.templates


def test_a_datum_unfixed_later_becomes_a_variable_again():
    """T fixed at the build (data), then freed within bounds: the kept NLP optimises it as a
    fresh build with T free does; fixed again, the NLP holds it out again."""
    m = discretised()
    nlp = ReusableNLP(m)
    n_held = nlp.reduced.n_primals()
    free_horizon(m)
    kept = pu.solve(m, options=TOL, nlp=nlp)
    fresh_model = free_horizon(discretised())
    fresh = pu.solve(fresh_model, options=TOL)
    assert kept.ok and fresh.ok and nlp.reduced.n_primals() == n_held + 1
    assert kept.objective == pytest.approx(fresh.objective, rel=1e-9)
    assert pyo.value(m.T) == pytest.approx(pyo.value(fresh_model.T), rel=1e-7)
    assert 0.5 - 1e-8 <= pyo.value(m.T) <= 3.0 + 1e-8
    m.T.fix(2.0)
    again = pu.solve(m, options=TOL, nlp=nlp)
    assert nlp.reduced.n_primals() == n_held
    assert again.objective == pytest.approx(lq_optimum(2.0, C, A), rel=1e-8)


def test_other_solvers_do_not_take_a_kept_nlp():
    if not pu.solver_available("ripopt"):
        pytest.skip("ripopt not installed")
    m = discretised()
    with pytest.raises(ValueError, match="cyipopt"):
        pu.solve(m, solver="ripopt", nlp=ReusableNLP(m))


# -- the kept NLP from templates (no NL file at all) --------------------------------------------
def test_kept_template_nlp_follows_structural_changes():
    """A row deactivated or added, a datum freed: the NLP is assembled again from the
    templates (no file), with the model's new structure, and solves as a fresh build."""
    from pyomo_ucav.reuse import ReusableTemplateNLP

    m = discretised()
    nlp = ReusableTemplateNLP(m)
    n_rows = nlp.refresh().n_constraints()
    m.ode[m.t.at(3)].deactivate()
    assert nlp.refresh().n_constraints() == n_rows - 1 and nlp.rebuilds == 1
    m.ode[m.t.at(3)].activate()
    free_horizon(m)
    kept = pu.solve(m, options=TOL, nlp=nlp)
    fresh_model = free_horizon(discretised())
    fresh = pu.solve(fresh_model, options=TOL, backend="asl")
    assert nlp.rebuilds == 2 and kept.ok and fresh.ok
    assert kept.objective == pytest.approx(fresh.objective, rel=1e-9)
    assert pyo.value(m.T) == pytest.approx(pyo.value(fresh_model.T), rel=1e-7)
    nlp.refresh()
    assert nlp.rebuilds == 2  # nothing changed since


def test_kept_template_nlp_reads_what_changed_after_its_build():
    """An NLP built ahead (`prepare_hp`) is refreshed at its first solve: data, bounds and
    start written after the build are the NLP's, not the values it was built from."""
    from pyomo_ucav.reuse import ReusableTemplateNLP

    m = discretised()
    nlp = ReusableTemplateNLP(m)
    update(m, T=1.5, x0=0.5, u_min=-0.3)
    for k, t in enumerate(m.t):
        m.x[t].set_value(0.5 - 0.01 * k)
    fresh = ReusableTemplateNLP(m).refresh()
    first = nlp.refresh()
    assert np.array_equal(first.init_primals(), fresh.init_primals())
    assert np.array_equal(first.primals_lb(), fresh.primals_lb())
    kept = pu.solve(m, options=TOL, nlp=nlp)
    assert kept.ok and kept.objective == pytest.approx(
        pu.solve(discretised(T=1.5, x0=0.5, u_min=-0.3), options=TOL, backend="asl").objective, rel=1e-9
    )


def test_prepared_model_is_the_next_runs_first_mesh():
    """`prepare_hp` builds the first mesh's model, NLP and templates without solving; the run
    that follows with that key and mesh solves it without a build, to a fresh run's optimum."""
    cache = ModelCache()
    mesh = {"t": pu.Mesh.uniform(2, 3)}
    prepared = pu.prepare_hp(lambda: build(2.0, 1.0), mesh=mesh, reuse=Reuse(cache, "lq", update))
    assert {"build", "transform", "nlp_setup"} <= set(prepared) and "lq" in cache.templates
    assert cache.holds("lq", mesh) and cache.hits == 0
    assert pu.prepare_hp(lambda: build(2.0, 1.0), mesh=mesh, reuse=Reuse(cache, "lq", update)) == {}  # kept
    reuse = Reuse(cache, "lq", lambda m: update(m, 2.5, 0.7))  # the run's own data, not the prepared
    kept = pu.solve_hp(lambda: build(2.5, 0.7), mesh=mesh, tol=1e-8, options=TOL, verbose=False, reuse=reuse)
    first = kept.history[0].timings
    assert "reuse" in first and "build" not in first and "transform" not in first and "templates" not in first
    assert kept.reason == "converged"
    assert kept.objective == pytest.approx(0.7**2 * lq_optimum(2.5, C, A), rel=1e-7)
    # nothing to keep: no cache, or a solver whose NLP is not PyNumero's
    assert pu.prepare_hp(lambda: build(), mesh=mesh, reuse=Reuse(None, "lq", update)) == {}
    assert pu.prepare_hp(lambda: build(), mesh=mesh, solver="ipopt", reuse=Reuse(ModelCache(), "lq", update)) == {}


def test_prepare_hp_generates_the_refined_meshes_template_code(monkeypatch):
    """With ``nlp='asl-first'`` (the first mesh through ASL, refined ones from templates)
    `prepare_hp` generates the derivative code of the template NLP's set rows: the run's
    refined meshes, other meshes of the same structure, then generate only their scalar
    part's (the objective's), where an unprepared run generates the set rows' too; with
    ``'asl'`` no code is generated. The optimum is the fresh one each time."""
    from pyomo_ucav import autodiff

    generated = []
    real = autodiff._generate
    monkeypatch.setattr(autodiff, "_generate", lambda *a: generated.append(1) or real(*a))
    monkeypatch.setattr(autodiff, "_CACHE", type(autodiff._CACHE)())
    mesh = {"t": pu.Mesh.uniform(2, 3)}
    for nlp, prepare, ahead, during in (
        ("asl-first", True, True, 1),
        ("asl-first", False, False, 2),
        ("asl", True, False, 0),
    ):
        autodiff._CACHE.clear()
        generated.clear()
        cache = ModelCache()
        if prepare:
            prepared = pu.prepare_hp(lambda: build(2.0, 1.0), mesh=mesh, nlp=nlp, reuse=Reuse(cache, "lq", update))
            assert ("template_code" in prepared) is ahead
        assert bool(generated) is ahead
        before = len(generated)
        run = pu.solve_hp(
            lambda: build(2.5, 0.7),
            mesh=mesh,
            tol=1e-9,
            nlp=nlp,
            options=TOL,
            verbose=False,
            reuse=Reuse(cache, "lq", lambda m: update(m, 2.5, 0.7)),
        )
        assert len(run.history) >= 2  # refined at least once
        assert len(generated) - before == during, (nlp, prepare)
        assert run.objective == pytest.approx(0.7**2 * lq_optimum(2.5, C, A), rel=1e-7)
