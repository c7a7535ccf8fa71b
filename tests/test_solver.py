"""solve(): honest statuses, solver swap, costates, trajectories (scaling: tests/test_scaling.py)."""

import numpy as np
import pyomo.dae as dae
import pyomo.environ as pe
import pytest

import pyomo_ucav as pu

from .conftest import requires_cyipopt

T, C = 1.0, 2.0
A = 1.0 / (np.cosh(T) + C * np.sinh(T))


def costate(t):
    """Analytic costate of min x(1)^2 + ½∫(x²+u²), x' = u, x(0) = 1."""
    return A * np.sinh(T - t) + C * A * np.cosh(T - t)


def lq(umax=None, x_final=None):
    m = pe.ConcreteModel()
    m.t = dae.ContinuousSet(bounds=(0, T))
    m.x = pe.Var(m.t, initialize=1.0)
    m.u = pe.Var(m.t, bounds=(None if umax is None else -umax, umax))
    m.dx = dae.DerivativeVar(m.x, wrt=m.t)
    m.ode = pe.Constraint(m.t, rule=lambda m, t: m.dx[t] == m.u[t])
    m.x[0].fix(1)
    if x_final is not None:
        m.x[T].fix(x_final)
    m.L = dae.Integral(m.t, wrt=m.t, rule=lambda m, t: 0.5 * (m.x[t] ** 2 + m.u[t] ** 2))
    m.obj = pe.Objective(expr=0.5 * C * m.x[T] ** 2 + m.L)
    return m


def discretised(scheme="LGR", mesh=None, **kw):
    m = lq(**kw)
    pe.TransformationFactory("pyomo_ucav.lgr").apply_to(
        m, wrt=m.t, mesh=mesh or pu.Mesh([0, 0.4, 1], [6, 9]), scheme=scheme
    )
    return m


@requires_cyipopt
@pytest.mark.parametrize("scheme", ["LGR", "LGR-flipped"])
def test_lq_states_controls_costates_match_analytic(scheme):
    m = discretised(scheme)
    res = pu.solve(m, options={"tol": 1e-12})
    assert res.ok and res.iterations < 10
    assert res.objective == pytest.approx(0.5 * costate(0.0) * 1.0, rel=1e-10)
    tr = res.trajectory
    # analytic: u = -lambda, x = lambda (from lambda' = -x and u = -lambda -> x' = -lambda)
    t = tr.time
    np.testing.assert_allclose(tr["u"], -costate(t), atol=1e-8)
    lam_t, lam = res.costates["t"]["x"]
    np.testing.assert_allclose(lam, costate(lam_t), atol=1e-8)
    x_exact = np.cosh(T - t) * 0  # closed form of x: x = lambda' ... checked via ODE
    x_exact = -(A * -np.cosh(T - t) + C * A * -np.sinh(T - t))  # x = -lambda'
    np.testing.assert_allclose(tr["x"], x_exact, atol=1e-9)
    tt = np.linspace(0, 1, 33)
    np.testing.assert_allclose(tr.evaluate("u", tt), -costate(tt), atol=1e-7)


@requires_cyipopt
def test_infeasible_problem_is_reported_not_passed_off():
    m = discretised(umax=1.0, x_final=3.0)  # |u| <= 1 cannot move x by 2 in 1 s
    res = pu.solve(m)
    assert not res.ok
    assert res.status in ("infeasible", "restoration_failed", "step_too_small", "error")
    assert res.message


@requires_cyipopt
@pytest.mark.parametrize("name", ["SIGTERM", "SIGINT"])
def test_a_stop_signal_inside_ipopt_stops_the_solve(name):
    """A SIGTERM or Ctrl-C that arrives while IPOPT calls back into Python (here from the
    progress callback, at IPOPT's first iteration report) stops the solve there and is passed on as
    KeyboardInterrupt naming the signal, where a handler raising inside the callback would
    be swallowed and the solve run on (the CLI's SIGTERM handler raises); the caller's
    handlers are back afterwards."""
    import os
    import signal

    def raising(signum, frame):
        raise KeyboardInterrupt("handler")

    sig = getattr(signal, name)
    before = signal.signal(sig, raising)
    seen = []

    def progress(it, obj, inf):
        seen.append(it)
        if it == 0:
            os.kill(os.getpid(), sig)

    try:
        with pytest.raises(KeyboardInterrupt, match=name if name == "SIGTERM" else "interrupted"):
            pu.solve(discretised(), options={"tol": 1e-12}, progress=progress)
        assert seen == [0]  # stopped at once, not run to convergence
        assert signal.getsignal(sig) is raising
    finally:
        signal.signal(sig, before)


@requires_cyipopt
def test_an_ignored_stop_signal_stays_ignored_inside_ipopt():
    """A process that ignores SIGINT (a background job of a non-interactive shell) is not
    stopped by one that arrives while IPOPT runs: the solve runs on to its optimum."""
    import os
    import signal

    before = signal.signal(signal.SIGINT, signal.SIG_IGN)
    seen = []

    def progress(it, obj, inf):
        seen.append(it)
        if it == 0:
            os.kill(os.getpid(), signal.SIGINT)

    try:
        res = pu.solve(discretised(), options={"tol": 1e-12}, progress=progress)
        assert res.ok and len(seen) > 1
        assert signal.getsignal(signal.SIGINT) is signal.SIG_IGN
    finally:
        signal.signal(signal.SIGINT, before)


@requires_cyipopt
def test_iteration_limit_and_time_limit_statuses():
    m = discretised()
    assert pu.solve(m, options={"max_iter": 0}).status == "max_iterations"
    m = discretised()
    assert pu.solve(m, time_limit=0.0).status == "max_time"


def test_missing_solver_says_how_to_install():
    m = discretised()
    with pytest.raises(pu.SolverUnavailable, match="not available"):
        pu.solve(m, solver="no_such_solver_xyz")


@requires_cyipopt
@pytest.mark.skipif(not pu.solver_available("ripopt"), reason="pyomo-ripopt not installed")
def test_solver_swap_ripopt_gives_same_optimum():
    a, b = discretised(), discretised()
    ra = pu.solve(a, options={"tol": 1e-10})
    rb = pu.solve(b, solver="ripopt", options={"tol": 1e-10})
    assert ra.ok and rb.ok, rb.message
    assert rb.objective == pytest.approx(ra.objective, rel=1e-8)
    np.testing.assert_allclose(rb.trajectory["x"], ra.trajectory["x"], atol=1e-7)


@requires_cyipopt
def test_warm_start_from_own_solution_converges_immediately():
    m = discretised()
    pu.solve(m)
    res = pu.solve(m, warm_start=True)
    assert res.ok and res.iterations <= 2


def test_noncollocated_controls_get_their_polynomial_value():
    """A control at t_f that no constraint uses is set to its interval's polynomial there,
    whether the NLP's variable list is given (cyipopt) or found by walking constraints."""
    from pyomo_ucav.results import fill_noncollocated

    from .hp_problems import two_sets

    m = two_sets()
    pe.TransformationFactory("pyomo_ucav.lgr").apply_to(
        m, mesh={"t1": pu.Mesh.uniform(2, 3), "t2": pu.Mesh([0, 0.4, 1], [2, 4])}
    )
    res = pu.solve(m, options={"tol": 1e-10})
    assert res.ok
    for name in ("u1", "u2"):
        comp, ds = m.component(name), m.component("t" + name[1])
        tf = ds.last()
        expect = res.trajectories[ds.name].evaluate(name, [tf])[0]
        assert comp[tf].value == pytest.approx(expect, rel=1e-12)
        assert abs(expect) > 1e-6  # the extrapolation is a real value, not a zero
        comp[tf].set_value(123.0)
    walked = fill_noncollocated(m, res.trajectories)  # no variable list: the walk
    assert walked == 2 + 2  # u1, u2 and the two derivatives at t_f
    for name in ("u1", "u2"):
        comp, ds = m.component(name), m.component("t" + name[1])
        assert comp[ds.last()].value == pytest.approx(
            res.trajectories[ds.name].evaluate(name, [ds.last()])[0], rel=1e-12
        )


def test_the_module_and_the_function_have_their_own_names():
    """``pyomo_ucav.solve`` is the function, ``pyomo_ucav.solver`` the module that defines it."""
    import types

    import pyomo_ucav
    import pyomo_ucav.solver

    assert isinstance(pyomo_ucav.solver, types.ModuleType)
    assert callable(pyomo_ucav.solve) and pyomo_ucav.solve is pyomo_ucav.solver.solve


def test_engine_ipopt_defaults_sit_under_the_callers_options():
    """IPOPT solvers get `IPOPT_DEFAULTS` under the caller's options; a caller who names a
    mu_strategy has the barrier settings (`BARRIER_DEFAULTS`) whole, the others still apply;
    other solvers get exactly what was given."""
    from pyomo_ucav.solver import BARRIER_DEFAULTS, IPOPT_DEFAULTS, ipopt_options

    assert ipopt_options("cyipopt", None) == IPOPT_DEFAULTS
    assert ipopt_options("ipopt", {"tol": 1e-8}) == {"tol": 1e-8, **IPOPT_DEFAULTS}
    rest = {k: v for k, v in IPOPT_DEFAULTS.items() if k not in BARRIER_DEFAULTS}
    assert rest and set(BARRIER_DEFAULTS) < set(IPOPT_DEFAULTS)
    assert ipopt_options("cyipopt", {"mu_strategy": "monotone"}) == {"mu_strategy": "monotone", **rest}
    assert ipopt_options("cyipopt", {"mu_strategy": "monotone", "mumps_mem_percent": 1000})["mumps_mem_percent"] == 1000
    assert ipopt_options("cyipopt", {"mu_oracle": "loqo"})["mu_oracle"] == "loqo"
    assert ipopt_options("ripopt", {"tol": 1e-8}) == {"tol": 1e-8}
    given = {"tol": 1e-8}
    ipopt_options("cyipopt", given)
    assert given == {"tol": 1e-8}  # not changed in place


@requires_cyipopt
def test_engine_defaults_and_ipopts_own_reach_the_brachistochrone_optimum():
    """Both barrier updates solve the race's brachistochrone 4 x 8 to its analytic optimum
    sqrt(pi x_f / g); the engine's takes no more IPOPT iterations than IPOPT's own."""
    from models.benchmarks import brachistochrone as b

    runs = {}
    for name, options in (("engine", {}), ("own", {"mu_strategy": "monotone"})):
        m = b.build()
        pe.TransformationFactory("pyomo_ucav.lgr").apply_to(m, wrt=m.t, mesh=pu.Mesh.uniform(4, 8))
        b.initialize(m)
        runs[name] = pu.solve(m, options={"tol": 1e-8, **options})
        assert runs[name].ok and runs[name].objective == pytest.approx(b.optimum(), rel=1e-7)
    assert runs["engine"].iterations <= runs["own"].iterations
