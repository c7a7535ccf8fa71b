"""Solve a discretised model and report honestly: :func:`pyomo_ucav.solve` (this module is `pyomo_ucav.solver`).

Two back ends behind one call:

* ``'cyipopt'`` (default): IPOPT in-process through PyNumero's ``PyomoNLP`` and
  ``CyIpoptNLP``. Driving it directly (rather than through ``SolverFactory``)
  gives the iteration count, a wall-clock deadline, and IPOPT's warm start
  with constraint and bound multipliers.
* any other name: a Pyomo solver from ``SolverFactory`` (e.g. ``'ripopt'``,
  ``'ipopt'``); options pass through unchanged.

A non-optimal termination is returned with ``ok = False``, its status and the
solver's message; it is never reported as a solution.
"""

from __future__ import annotations

import functools
import importlib
import io
import logging
import re
import signal
import threading
import time
from contextlib import contextmanager, redirect_stdout

import numpy as np
from pyomo.common.gc_manager import PauseGC
from pyomo.core import Objective, Suffix, maximize, value
from pyomo.opt import SolverFactory, TerminationCondition as TC

from .results import SolveResult, SolverUnavailable, extract_trajectories, fill_noncollocated, scalar_values
from .costate import estimate_costates, quadrature_multipliers
from .scaling import apply_scaling

logger = logging.getLogger("pyomo_ucav")

__all__ = [
    "solve",
    "solver_available",
    "eliminated_nlp",
    "full_nlp",
    "cold_start_as_warm",
    "ipopt_options",
    "BACKENDS",
    "IPOPT_DEFAULTS",
    "SETUP_HINT",
]

#: how cyipopt's NLP is evaluated (:func:`solve`)
BACKENDS = ("auto", "template", "asl")

#: the engine's IPOPT settings under the caller's options, for the solvers that are IPOPT
#: (``'cyipopt'``, ``'ipopt'``): the adaptive barrier update with Mehrotra's probing
#: (IPOPT's ``mu_strategy``, ``mu_oracle``) and the start pushed 1e-3 inside its bounds
#: (``bound_push``, ``bound_frac``; IPOPT's 1e-2), unless the caller names a ``mu_strategy``
#: (the UCAV scenario files name ``monotone``): then the caller's barrier settings are taken
#: whole. IPOPT's own default (monotone) took 19, 14, 22 iterations on the fixed-mesh
#: brachistochrone, Bryson-Denham and Goddard problems of the race, the adaptive update
#: with probing 11, 13, 22 (stop 24), with the smaller push 8, 13, 22 (stop 29; yapss,
#: adaptive with the quality function: 11, 12, 70); hp runs in `bench/bench_ipopt_defaults.py`,
#: `bench/results_ipopt_defaults.md`. Measured, not adopted (stop 29): the affine corrector
#: step (``corrector_type``) took these to 7, 10, 14 but the minimum time to climb on its
#: fixed 10 x 6 mesh from 17 to 130 iterations. And MUMPS's working space at twice its
#: estimate (``mumps_mem_percent`` 100; IPOPT's 1000, eleven times, allocated at every
#: factorisation): IPOPT's own time on the race's four fixed meshes 5-22 % lower, the same
#: iterations and solutions, also on the online windows (IPOPT grows the space itself when
#: a factorisation needs more). It is not a barrier setting: it applies under a caller's
#: ``mu_strategy`` too
IPOPT_DEFAULTS = {
    "mu_strategy": "adaptive",
    "mu_oracle": "probing",
    "bound_push": 1e-3,
    "bound_frac": 1e-3,
    "mumps_mem_percent": 100,
}
#: the defaults a caller's ``mu_strategy`` replaces whole
BARRIER_DEFAULTS = ("mu_strategy", "mu_oracle", "bound_push", "bound_frac")
IPOPT_SOLVERS = ("cyipopt", "ipopt")


def ipopt_options(solver: str, options: dict | None) -> dict:
    """``options`` over :data:`IPOPT_DEFAULTS` for an IPOPT ``solver`` (a caller's
    ``mu_strategy`` takes the barrier settings, :data:`BARRIER_DEFAULTS`, whole); other
    solvers' as given."""
    out = dict(options or {})
    if solver in IPOPT_SOLVERS:
        own_barrier = "mu_strategy" in out
        for name, default in IPOPT_DEFAULTS.items():
            if not (own_barrier and name in BARRIER_DEFAULTS):
                out.setdefault(name, default)
    return out


SETUP_HINT = {
    "cyipopt": "run `bash scripts/setup.sh` (installs cyipopt-wheels and builds "
    "PyNumero's ASL library against Debian's libamplsolver-dev)",
    "ripopt": "run `.venv/bin/pip install pyomo-ripopt` (or `bash scripts/setup.sh`)",
}

_STATUS = {
    TC.optimal: "optimal",
    TC.locallyOptimal: "optimal",
    TC.globallyOptimal: "optimal",
    TC.feasible: "acceptable",
    TC.maxIterations: "max_iterations",
    TC.maxTimeLimit: "max_time",
    TC.infeasible: "infeasible",
    TC.invalidProblem: "invalid_problem",
    TC.unbounded: "unbounded",
    TC.userInterrupt: "interrupted",
}

_IPOPT_STATUS = {
    0: "optimal",
    1: "acceptable",
    2: "infeasible",
    3: "step_too_small",
    4: "unbounded",
    5: "interrupted",
    6: "feasible_point",
    -1: "max_iterations",
    -2: "restoration_failed",
    -3: "error",
    -4: "max_time",
}


#: solvers shipped as separate Pyomo plugin packages, imported on first use
PLUGINS = {"ripopt": "pyomo_ripopt"}


def solver_available(name: str) -> bool:
    """Whether solver ``name`` can run here (for 'cyipopt': cyipopt and ASL)."""
    if name in PLUGINS:
        try:
            importlib.import_module(PLUGINS[name])
        except ImportError:
            return False
    if name == "cyipopt":
        try:
            import cyipopt  # noqa: F401
            from pyomo.contrib.pynumero.asl import AmplInterface
        except ImportError:
            return False
        return bool(AmplInterface.available())
    try:
        return bool(SolverFactory(name).available(exception_flag=False))
    except Exception:
        return False


def _require(name: str):
    if not solver_available(name):
        hint = SETUP_HINT.get(name, "install it so that pyomo.environ.SolverFactory(%r).available() is True" % name)
        raise SolverUnavailable("solver %r is not available: %s" % (name, hint))


def _gc_paused(fn):
    """``fn`` run with the cyclic garbage collector paused, as in Pyomo's own writers
    (``PauseGC``): the model's objects are alive throughout, and the collections that only
    walk them (16 per solve of the race's hyper-sensitive problem, 2 with the pause) cost it
    8 of 67 ms, Goddard 8 of 97 (paired in one process, a slow spell of the machine:
    ``bench/bench_gc.py``, ``bench/results_gc.md``)."""

    @functools.wraps(fn)
    def paused(*args, **kwargs):
        with PauseGC():
            return fn(*args, **kwargs)

    return paused


@_gc_paused
def solve(
    model,
    solver: str = "cyipopt",
    options: dict | None = None,
    tee: bool = False,
    scaling=None,
    warm_start: bool = False,
    time_limit: float | None = None,
    progress=None,
    eliminate: bool = True,
    nlp=None,
    backend: str = "auto",
    templates=None,
    quadrature: bool = True,
) -> SolveResult:
    """Solve ``model`` and return a :class:`SolveResult`.

    Parameters
    ----------
    model : a discretised Pyomo model (``pyomo_ucav.lgr`` or any other).
    solver : ``'cyipopt'`` (in-process IPOPT) or any Pyomo NLP solver name.
    options : solver options (e.g. ``{'tol': 1e-8}``), over the engine's
        :data:`IPOPT_DEFAULTS` for IPOPT (:func:`ipopt_options`).
    tee : print the solver log.
    scaling : None (IPOPT's own gradient scaling), ``'auto'``, or a dict of
        characteristic values by variable name (``{'x': 1e4, 'tf': 100}``);
        see :func:`pyomo_ucav.scaling.apply_scaling`.
    warm_start : start IPOPT from the multipliers stored on the model
        (suffixes ``dual``, ``ipopt_zL_out``, ``ipopt_zU_out``), cyipopt only.
    time_limit : wall-clock seconds; IPOPT stops at the next iteration after it
        (status ``'max_time'``), cyipopt only.
    progress : callable(iteration, objective, infeasibility) called each IPOPT
        iteration, cyipopt only.
    eliminate : cyipopt only: IPOPT solves the NLP without the derivative
        variables and collocation rows of ``pyomo_ucav.lgr`` (the same problem,
        a smaller KKT matrix; :mod:`pyomo_ucav.elimination`). Their values and
        multipliers are still loaded into the model.
    nlp : cyipopt only: a :class:`~pyomo_ucav.reuse.ReusableNLP` of ``model``,
        written earlier and refreshed (bounds, fixed values, start) from the
        model here: no NL file is written (:mod:`pyomo_ucav.reuse`); its own
        ``eliminate`` setting applies.
    backend : cyipopt only: how the NLP is evaluated. ``'template'``: assembled from
        the model's compiled templates (:class:`~pyomo_ucav.templatenlp.TemplateNLP`:
        no NL file, vectorised exact derivatives); ``'asl'``: PyNumero's
        ``PyomoNLP`` (an NL file, ASL); ``'auto'`` (default): the templates where
        the model allows them (:class:`~pyomo_ucav.vectorize.NotCompilable`
        otherwise, logged), else ASL. Both give the same NLP.
    templates : :class:`~pyomo_ucav.residuals.ConstraintTemplates` of a model of
        this structure (any mesh) for the template backend; built here if None.
    quadrature : cyipopt only, a start without ``warm_start``: if the model has
        quadrature states (a cost written as a state with its own ODE, the objective
        its final value: :func:`pyomo_ucav.costate.quadrature_multipliers`), IPOPT
        starts from their rows' multipliers, which the primal point determines, and
        zero for the other rows, in its warm-start mode set to its cold start's
        pushes and ``mu_init``; without them its least-squares estimate leaves the
        Lagrangian without the running cost's curvature (the hyper-sensitive problem
        in that form failed on the second mesh of its hp run). No effect on models
        without them; the seconds are ``timings['quadrature']``.
    """
    if backend not in BACKENDS:
        raise ValueError("solve: backend must be one of %s, got %r" % (BACKENDS, backend))
    _require(solver)
    options = ipopt_options(solver, options)
    if scaling is not None:
        apply_scaling(model, scaling)
        options.setdefault("nlp_scaling_method", "user-scaling")
    for name in ("dual", "ipopt_zL_out", "ipopt_zU_out"):
        if model.component(name) is None:
            model.add_component(name, Suffix(direction=Suffix.IMPORT))
    t0 = time.perf_counter()
    timings: dict = {}
    if solver == "cyipopt":
        out = _solve_cyipopt(
            model,
            options,
            tee,
            warm_start,
            time_limit,
            progress,
            timings,
            eliminate,
            nlp,
            backend,
            templates,
            quadrature,
        )
    else:
        if nlp is not None:
            raise ValueError("solve: a ReusableNLP (nlp=) needs solver 'cyipopt', not %r" % solver)
        out = _solve_factory(model, solver, options, tee)
    wall = time.perf_counter() - t0
    timings.setdefault("solver", wall)
    t1 = time.perf_counter()
    # every back end returns (status, message, iterations, n_x, n_g, NLP variables, objective);
    # the objective is the NLP's own value at the solution where the back end has it (walking
    # the Pyomo objective tree again cost 0.1 s per solve on a UCAV window), else the model's
    status, message, iterations, nx, ng, used, objective = out
    trajectories = extract_trajectories(model)
    if status in ("optimal", "acceptable"):
        fill_noncollocated(model, trajectories, used)
    if objective is None:
        obj = next(model.component_data_objects(Objective, active=True), None)
        objective = float(value(obj)) if obj is not None else float("nan")
    costates = estimate_costates(model) if status in ("optimal", "acceptable") else {}
    timings["post"] = time.perf_counter() - t1
    result = SolveResult(
        status=status,
        message=message,
        solver=solver,
        objective=objective,
        iterations=iterations,
        wall_time=wall,
        n_variables=nx,
        n_constraints=ng,
        trajectories=trajectories,
        scalars=scalar_values(model),
        costates=costates,
        timings=timings,
    )
    if not result.ok:
        logger.warning("solve ended with status %r: %s", status, message)
    return result


def _timed_problem(base, clock):
    """``base`` (CyIpoptNLP) with its evaluation callbacks timed into ``clock['evaluations']``."""

    def timed(name):
        method = getattr(base, name)

        def call(self, *args):
            t0 = time.perf_counter()
            try:
                return method(self, *args)
            finally:
                clock["evaluations"] += time.perf_counter() - t0

        return call

    names = ("objective", "gradient", "constraints", "jacobian", "hessian")
    return type("TimedCyIpoptNLP", (base,), {n: timed(n) for n in names})


#: set by the signal handlers installed around IPOPT's solve (see `_signals_to_flag`)
_INTERRUPTED = threading.Event()
#: the signals `_signals_to_flag` turns into the flag, with what the stop then says
_STOP_SIGNALS = {"SIGINT": "interrupted during IPOPT", "SIGTERM": "terminated (SIGTERM) during IPOPT"}


@contextmanager
def _signals_to_flag():
    """While IPOPT runs, Ctrl-C or SIGTERM sets a flag the iteration callback turns into a
    stop: an exception raised by a handler inside IPOPT's callbacks would be swallowed there
    (a SIGTERM that fell into an evaluation let the run go on to its end). Once IPOPT has
    returned, the signal is passed on as ``KeyboardInterrupt``, whether or not IPOPT saw it.
    A signal the process ignores stays ignored (a job started in the background by a
    non-interactive shell has SIGINT ignored: it is not stopped by one inside IPOPT only)."""
    _INTERRUPTED.clear()
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    caught: list = []

    def flag(signum, frame):
        caught.append(signal.Signals(signum).name)
        _INTERRUPTED.set()

    names = [n for n in _STOP_SIGNALS if signal.getsignal(getattr(signal, n)) is not signal.SIG_IGN]
    previous = {name: signal.signal(getattr(signal, name), flag) for name in names}
    try:
        yield
    finally:
        for name, handler in previous.items():
            signal.signal(getattr(signal, name), handler)
    if caught:
        raise KeyboardInterrupt(_STOP_SIGNALS[caught[0]])


def full_nlp(model, backend="auto", templates=None):
    """The NLP of ``model`` for cyipopt: a :class:`~pyomo_ucav.templatenlp.TemplateNLP`
    or PyNumero's ``PyomoNLP`` (see :func:`solve`'s ``backend``). ``templates=False``:
    the caller knows the model cannot be templated (ASL, unless ``'template'``)."""
    from pyomo.contrib.pynumero.interfaces.pyomo_nlp import PyomoNLP

    if backend == "template" or (backend == "auto" and templates is not False):
        from .templatenlp import NotCompilable, TemplateNLP

        try:
            return TemplateNLP(model, templates or None)
        except NotCompilable as err:
            if backend == "template":
                raise
            logger.info("solve: the NLP from templates is not available (%s); writing an NL file", err)
    return PyomoNLP(model)


def _solve_cyipopt(
    model,
    options,
    tee,
    warm_start,
    time_limit,
    progress,
    timings=None,
    eliminate=True,
    reusable=None,
    backend="auto",
    templates=None,
    quadrature=True,
):
    from pyomo.contrib.pynumero.interfaces.cyipopt_interface import CyIpoptNLP

    timings = {} if timings is None else timings
    timings["evaluations"] = 0.0
    t0 = time.perf_counter()
    try:
        if reusable is not None:
            if reusable.model is not model:
                raise ValueError("the ReusableNLP was written for another model")
            full = reusable.refresh()
            nlp = reusable.reduced or full  # its own elimination setting
        else:
            full = full_nlp(model, backend, templates)
            nlp = eliminated_nlp(full, model) if eliminate else full
    except Exception as err:  # e.g. PyNumeroEvaluationError at the initial point
        return ("error", "building the NLP failed: %s: %s" % (type(err).__name__, err), 0, None, None, None, None)
    timings["nlp_setup"] = time.perf_counter() - t0
    counter = {"iter": 0}
    deadline = None if time_limit is None else time.perf_counter() + time_limit

    def intermediate(
        _nlp,
        _iface,
        alg_mod,
        iter_count,
        obj_value,
        inf_pr,
        inf_du,
        mu,
        d_norm,
        regularization_size,
        alpha_du,
        alpha_pr,
        ls_trials,
    ):
        counter["iter"] = iter_count
        if _INTERRUPTED.is_set():  # a stop signal (`_signals_to_flag`)
            return False
        if progress is not None:
            progress(iter_count, obj_value, inf_pr)
        return deadline is None or time.perf_counter() < deadline

    # before CyIpoptNLP, which caches the point it last gave the NLP
    quad = {} if warm_start or not quadrature else _quadrature_start(model, full, nlp, timings)
    try:
        problem = _timed_problem(CyIpoptNLP, timings)(nlp, intermediate_callback=intermediate)
    except Exception as err:
        return (
            "error",
            "evaluation at the initial point failed: %s: %s" % (type(err).__name__, err),
            0,
            nlp.n_primals(),
            nlp.n_constraints(),
            None,
            None,
        )
    obj_s, x_s, g_s = problem.scaling_factors()
    if any(s is not None for s in (obj_s, x_s, g_s)):
        problem.set_problem_scaling(
            1.0 if obj_s is None else obj_s,
            np.ones(nlp.n_primals()) if x_s is None else x_s,
            np.ones(nlp.n_constraints()) if g_s is None else g_s,
        )
    opts = {"print_level": 5 if tee else 0, "sb": "yes"}
    opts.update(options)
    if warm_start:
        opts.setdefault("warm_start_init_point", "yes")
        opts.setdefault("warm_start_bound_push", 1e-9)
        opts.setdefault("warm_start_mult_bound_push", 1e-9)
        opts.setdefault("mu_init", 1e-6)
    elif quad:
        for k, v in cold_start_as_warm(opts).items():
            opts.setdefault(k, v)
    for k, v in opts.items():
        problem.add_option(k, v)
    if warm_start:
        lagrange, zl, zu = _initial_multipliers(model, full)
    elif quad:
        lagrange, zl, zu = np.zeros(full.n_constraints()), np.zeros(full.n_primals()), np.zeros(full.n_primals())
        lagrange[list(quad)] = list(quad.values())
    else:
        lagrange, zl, zu = [], [], []
    if (warm_start or quad) and nlp is not full:
        lagrange, zl, zu = nlp.restrict_duals(lagrange), nlp.restrict(zl), nlp.restrict(zu)
    buf = io.StringIO()
    t1 = time.perf_counter()
    try:
        with _signals_to_flag():
            if tee:
                x, info = problem.solve(nlp.init_primals(), lagrange=lagrange, zl=zl, zu=zu)
            else:
                with redirect_stdout(buf):
                    x, info = problem.solve(nlp.init_primals(), lagrange=lagrange, zl=zl, zu=zu)
    except Exception as err:  # evaluation errors, bad options
        return (
            "error",
            "cyipopt raised %s: %s" % (type(err).__name__, err),
            counter["iter"],
            nlp.n_primals(),
            nlp.n_constraints(),
            None,
            None,
        )
    finally:
        problem.close()
        timings["ipopt"] = time.perf_counter() - t1
    if nlp is not full:
        zl, zu = nlp.full_bound_multipliers(info["mult_x_L"], info["mult_x_U"])
        info = dict(info, mult_g=nlp.full_duals(x, info["mult_g"]), mult_x_L=zl, mult_x_U=zu)
        x = nlp.full_primals(x)
    _load(model, full, x, info)
    full.set_primals(x)
    objective = float(full.evaluate_objective())  # PyNumero minimises: -f for a maximised f
    if full.get_pyomo_objective().sense == maximize:
        objective = -objective
    status = _IPOPT_STATUS.get(info["status"], "error")
    if status == "interrupted" and deadline is not None and time.perf_counter() >= deadline:
        status = "max_time"
    msg = info["status_msg"]
    msg = msg.decode() if isinstance(msg, bytes) else str(msg)
    return (status, msg, counter["iter"], nlp.n_primals(), nlp.n_constraints(), full.get_pyomo_variables(), objective)


#: IPOPT's defaults for its own (cold) start, which :func:`cold_start_as_warm` gives its warm
#: start: the primal push from the bounds and the bound multipliers' initial value
#: (IPOPT's options ``bound_push``, ``bound_frac``, ``slack_bound_push``,
#: ``slack_bound_frac``: 1e-2; ``bound_mult_init_val``: 1)
_IPOPT_COLD = {"bound_push": 1e-2, "bound_frac": 1e-2, "slack_bound_push": 1e-2, "slack_bound_frac": 1e-2}


def cold_start_as_warm(opts) -> dict:
    """IPOPT options for a start from the primal point and given constraint multipliers
    that is otherwise IPOPT's cold start: its warm-start mode (the only way to pass
    multipliers) with the cold start's pushes, every bound multiplier at
    ``bound_mult_init_val`` (the warm start's ``mult_bound_push`` lifts the zeros given),
    and ``mu_init`` left at the user's or IPOPT's default (0.1), not the warm 1e-6."""
    out = {"warm_start_init_point": "yes"}
    for name, default in _IPOPT_COLD.items():
        out["warm_start_" + name] = opts.get(name, default)
    out["warm_start_mult_bound_push"] = opts.get("bound_mult_init_val", 1.0)
    return out


def _quadrature_start(model, full, nlp, timings) -> dict:
    """The quadrature states' multipliers (:func:`pyomo_ucav.costate.quadrature_multipliers`)
    of ``full`` at the point where IPOPT starts ``nlp`` (``full`` or its reduction), for a
    start without multipliers; ``{}`` if none."""
    t0 = time.perf_counter()
    try:
        full.set_primals(full.init_primals() if nlp is full else nlp.full_primals(nlp.init_primals()))
        quad = quadrature_multipliers(model, full)
    except Exception as err:  # an evaluation error at the start: IPOPT's own start reports it
        logger.info("solve: no quadrature-state multipliers (%s: %s)", type(err).__name__, err)
        quad = {}
    timings["quadrature"] = time.perf_counter() - t0
    if quad:
        logger.info("solve: IPOPT starts from the multipliers of %d quadrature-state rows", len(quad))
    return quad


def eliminated_nlp(nlp, model, fixed=(), collocation=True):
    """``nlp`` without the collocation rows' derivative variables (``collocation``) and
    the variables of index ``fixed`` (data), or ``nlp`` itself when there are none
    (:mod:`pyomo_ucav.elimination`)."""
    from .elimination import EliminatedNLP
    from .transformation import collocation_pairs

    pairs = [(c, v) for c, v in collocation_pairs(model) if c.active and not v.fixed] if collocation else []
    if not pairs and not len(fixed):
        return nlp
    rows = nlp.get_constraint_indices([c for c, _ in pairs]) if pairs else []
    cols = nlp.get_primal_indices([v for _, v in pairs]) if pairs else []
    reduced = EliminatedNLP(nlp, zip(rows, cols), fixed=fixed)
    return reduced if reduced.n_eliminated or reduced.n_fixed else nlp


def _load(model, nlp, x, info):
    """Primals and multipliers into the model (IPOPT may sit 1e-8 outside a bound
    after its bound relaxation; that is not a user error, so no validation)."""
    variables = nlp.get_pyomo_variables()
    for var, val in zip(variables, x):
        var.set_value(float(val), skip_validation=True)
    dual, zl, zu = (model.component(n) for n in ("dual", "ipopt_zL_out", "ipopt_zU_out"))
    dual.clear()
    dual.update(zip(nlp.get_pyomo_constraints(), info["mult_g"]))
    mult_l, mult_u = info["mult_x_L"], info["mult_x_U"]
    if hasattr(nlp, "bound_row_multipliers"):  # rows IPOPT saw as bounds (TemplateNLP)
        rows, mult_l, mult_u = nlp.bound_row_multipliers(mult_l, mult_u)
        dual.update(rows)
    zl.clear()
    zl.update(zip(variables, mult_l))
    zu.clear()
    zu.update(zip(variables, mult_u))


def _initial_multipliers(model, nlp):
    """Multipliers for IPOPT's warm start, read from the model's suffixes."""
    dual, zl_s, zu_s = (model.component(n) for n in ("dual", "ipopt_zL_out", "ipopt_zU_out"))
    cons = nlp.get_pyomo_constraints()
    lam = np.array([dual.get(c, 0.0) for c in cons], dtype=float)
    # PyNumero's duals follow Pyomo's sign; IPOPT's lambda is the same for
    # cyipopt (pynumero passes mult_g straight to set_duals)
    varlist = nlp.get_pyomo_variables()
    zl = np.array([max(zl_s.get(v, 0.0), 0.0) for v in varlist], dtype=float)
    zu = np.array([abs(zu_s.get(v, 0.0)) for v in varlist], dtype=float)
    if hasattr(nlp, "bound_row_starts"):  # rows IPOPT sees as bounds (TemplateNLP)
        zl, zu = nlp.bound_row_starts(dual, zl, zu)
    return lam, zl, zu


def _solve_factory(model, solver, options, tee):
    opt = SolverFactory(solver)
    buf = io.StringIO()
    try:
        with redirect_stdout(buf):
            res = opt.solve(model, tee=True, options=options, load_solutions=False)
    except Exception as err:
        return ("error", "%s raised %s: %s" % (solver, type(err).__name__, err), None, None, None, None, None)
    log = buf.getvalue()
    if tee:
        print(log)
    tc = res.solver.termination_condition
    status = _STATUS.get(tc, "error")
    if len(res.solution) > 0:
        model.solutions.load_from(res)
    elif status == "optimal":
        status = "error"
    iters = re.findall(r"Number of Iterations\.*:\s*(\d+)", log)
    nx = getattr(res.problem, "number_of_variables", None)
    ng = getattr(res.problem, "number_of_constraints", None)
    return (status, str(res.solver.message or tc), (int(iters[-1]) if iters else None), nx, ng, None, None)
