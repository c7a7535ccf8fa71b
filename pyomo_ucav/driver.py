"""The hp-adaptive mesh refinement loop: :func:`solve_hp`.

Each mesh iteration (design rule "never refine in place"):
build -> transform (``pyomo_ucav.lgr``) -> initialise (the user's callback on
the first mesh, a warm start from the previous solution afterwards) -> solve
-> estimate the error per interval (:mod:`pyomo_ucav.error`, eqs 34-35) ->
refine (:mod:`pyomo_ucav.refine`) -> repeat until every interval meets the
tolerance, the iteration limit is reached, or a solve fails.
"""

from __future__ import annotations

import dataclasses
import logging
import math
import time
from dataclasses import dataclass, field

import numpy as np
from pyomo.core import TransformationFactory

from .error import estimate_errors, fresh_model as _fresh, path_location
from .hpconfig import WARM_STARTS, HPConfig
from .io import measured
from .mesh import Mesh
from .refine import refine
from .reuse import Reuse
from .residuals import ConstraintTemplates, NotCompilable
from .results import SolveResult, SolverUnavailable
from .solver import solve
from .warmstart import load_trajectories

logger = logging.getLogger("pyomo_ucav")

__all__ = ["solve_hp", "HPResult", "MeshIteration", "WARM_STARTS"]

#: previous max error below which ``'auto'`` transfers the multipliers (see
#: :data:`~pyomo_ucav.hpconfig.WARM_STARTS`): multipliers of a coarse mesh can
#: cost IPOPT more iterations than they save (bench/results_hp.md)
FULL_WARM_BELOW = 1e-3


@dataclass
class MeshIteration:
    """One row of the mesh history (numbers only).

    Attributes
    ----------
    iteration : 0 for the initial mesh.
    meshes : ``{set name: (breakpoints, degrees)}`` that was solved.
    n_collocation : total collocation points over all sets.
    n_variables, n_constraints : NLP size.
    status : solver status of this mesh.
    objective : objective value.
    max_error : ``max(dynamics, path)`` over all intervals of all sets.
    max_dynamics, max_path : the two parts of it.
    errors : ``{set name: (K,) interval error}``.
    ipopt_iterations : IPOPT iterations of the solve.
    build_time, solve_time, error_time : seconds (build includes the transformation
        and the warm start).
    warm_start : how this mesh was initialised.
    timings : seconds by stage: ``build`` (the builder), ``transform``
        (``pyomo_ucav.lgr``), ``initialize`` (callback or warm start),
        ``nlp_setup`` (NL writing, PyNumero set-up), ``quadrature`` (the quadrature
        states' multipliers of a start without multipliers), ``ipopt`` (evaluations
        included), ``evaluations`` (function and derivative calls), ``post``
        (trajectories, costates), ``error`` (eqs 34-35, templates included on
        the first mesh), ``refine``; a retried solve adds to its stages.
    """

    iteration: int
    meshes: dict
    n_collocation: int
    n_variables: int | None
    n_constraints: int | None
    status: str
    objective: float
    max_error: float = float("nan")
    max_dynamics: float = float("nan")
    max_path: float = float("nan")
    errors: dict = field(default_factory=dict)
    ipopt_iterations: int | None = None
    build_time: float = 0.0
    solve_time: float = 0.0
    error_time: float = 0.0
    warm_start: str = "cold"
    timings: dict = field(default_factory=dict)

    @property
    def n_intervals(self) -> int:
        return sum(len(d) for _, d in self.meshes.values())

    def as_record(self) -> dict:
        """The row as result-file data: a number that was not obtained (the objective
        of a failed solve, the error of a mesh not estimated, an interval's unknown
        error) is None, not NaN (:mod:`pyomo_ucav.io`)."""
        row = dataclasses.asdict(self)
        for key in ("objective", "max_error", "max_dynamics", "max_path"):
            row[key] = measured(row[key])
        row["errors"] = {name: [measured(e) for e in np.ravel(err)] for name, err in self.errors.items()}
        return row


@dataclass
class HPResult:
    """Outcome of :func:`solve_hp`.

    Attributes
    ----------
    reason : ``'converged'``, ``'max_iterations'``, ``'solve_failed'``,
        ``'stalled'`` (the refinement could not change the mesh),
        ``'no_progress'`` (a refined mesh did not cut the error enough,
        :attr:`~pyomo_ucav.hpconfig.HPConfig.progress_ratio`),
        ``'callback'`` (the callback asked to stop) or ``'accepted'``
        (``accept`` took an unconverged mesh; it is the one returned).
    result : :class:`SolveResult` of the mesh that is returned: the converged
        one; else the successful mesh with the smallest error estimate
        (``config.select``: a later mesh can be worse, a path violation moved by
        a split; measured on online case 2's first window: 1.1e-3 at the 4th
        mesh, 1.3e-2 at the 5th); the failed solve if no solve succeeded.
    model : the solved Pyomo model belonging to ``result``.
    meshes : ``{set name: Mesh}`` of ``result``.
    errors : ``{set name: ErrorEstimate}`` of ``result``.
    history : list of :class:`MeshIteration`, one per solve.
    tol : the mesh tolerance (``config.tol``).
    total_time : wall-clock seconds of the whole loop.
    config : the :class:`~pyomo_ucav.hpconfig.HPConfig` the run used.
    selected : index into ``history`` of the mesh returned (None if none was solved).
    """

    reason: str
    result: SolveResult | None
    model: object
    meshes: dict
    errors: dict
    history: list
    total_time: float = 0.0
    config: HPConfig = field(default_factory=HPConfig)
    selected: int | None = None

    @property
    def tol(self) -> float:
        return self.config.tol

    @property
    def converged(self) -> bool:
        return self.reason == "converged"

    @property
    def objective(self) -> float:
        return self.result.objective if self.result is not None else float("nan")

    @property
    def mesh(self) -> Mesh:
        """The final mesh of a one-set model."""
        if len(self.meshes) != 1:
            raise KeyError("model has %d sets: use .meshes[name]" % len(self.meshes))
        return next(iter(self.meshes.values()))

    def table(self) -> str:
        """The mesh report, one line per mesh iteration (as GPOPS-II prints it)."""
        return "\n".join([_HEADER, _RULE] + [_row(h) for h in self.history])

    def __str__(self) -> str:
        return "HPResult(reason=%s, iterations=%d, objective=%.10g, points=%s)" % (
            self.reason,
            len(self.history),
            self.objective,
            self.history[self.selected].n_collocation if self.selected is not None else None,
        )

    def plot(self, path, xlim=None):
        """Write a figure: mesh density against time and error per interval, per iteration.

        One column per ContinuousSet; top: collocation points per unit of the
        set (``N_k / width_k``), bottom: interval error with the tolerance.
        ``xlim``: ``(t0, t1)`` to zoom on part of the span. Returns the path written.
        """
        return _plot_history(self, path, xlim)


_HEADER = "%4s %5s %6s %13s %11s %11s %11s %16s %6s %6s %8s %8s %8s" % (
    "iter",
    "K",
    "points",
    "NLP var x con",
    "max error",
    "dynamics",
    "path",
    "objective",
    "start",
    "ipopt",
    "build s",
    "solve s",
    "error s",
)
_RULE = "-" * len(_HEADER)


def _row(h: MeshIteration) -> str:
    nlp = "%sx%s" % (h.n_variables, h.n_constraints)
    start = "retry" if h.warm_start.endswith("(retry)") else h.warm_start
    return "%4d %5d %6d %13s %11.3e %11.3e %11.3e %16.10g %6s %6s %8.3f %8.3f %8.3f%s" % (
        h.iteration,
        h.n_intervals,
        h.n_collocation,
        nlp,
        h.max_error,
        h.max_dynamics,
        h.max_path,
        h.objective,
        start,
        h.ipopt_iterations,
        h.build_time,
        h.solve_time,
        h.error_time,
        "" if h.status == "optimal" else "  " + h.status,
    )


# -- pieces of one iteration --------------------------------------------------------------
def _initial_meshes(model, mesh) -> dict:
    """``{set name: Mesh}`` for every ContinuousSet of ``model``."""
    from pyomo.dae import ContinuousSet

    names = [s.name for s in model.component_objects(ContinuousSet, descend_into=True)]
    if not names:
        raise ValueError("solve_hp: the model has no ContinuousSet")
    if isinstance(mesh, Mesh):
        if len(names) > 1:
            raise ValueError(
                "solve_hp: the model has %d ContinuousSets (%s); pass mesh as "
                "{set name: Mesh}" % (len(names), ", ".join(names))
            )
        return {names[0]: mesh}
    out = {}
    for key, m in dict(mesh).items():
        name = key if isinstance(key, str) else key.name
        if name not in names:
            raise ValueError("solve_hp: mesh key %r is not a ContinuousSet of the model (%s)" % (key, ", ".join(names)))
        if not isinstance(m, Mesh):
            raise TypeError("solve_hp: mesh for %r must be a Mesh, got %r" % (name, m))
        out[name] = m
    missing = set(names) - set(out)
    if missing:
        raise ValueError("solve_hp: no mesh for ContinuousSet(s) %s" % sorted(missing))
    return out


def _discretise(build, meshes, mesh, scheme, clock=None, reuse=None, busy=(), keep=True, end_bounds=False):
    """A model on ``meshes`` (the initial ``mesh`` argument when None): ``(model, meshes, kept)``.

    Fresh (``build``, then the LGR transformation, then ``reuse.update`` if
    given), or the kept model of ``(reuse.key, meshes)`` reset to its state
    after the transformation and given this run's data by ``reuse.update``
    (``kept``: its cache entry, else None). A kept model in ``busy`` (one an
    earlier mesh of this run solved: it holds a solution the run may return)
    is not reused; ``keep``: a fresh model goes into the
    cache. ``clock``: a dict that receives the seconds of ``build``,
    ``transform`` and ``reuse``."""
    clock = {} if clock is None else clock
    t0 = time.perf_counter()
    if reuse is not None and keep:
        if (
            meshes is None
            and isinstance(mesh, dict)
            and all(isinstance(k, str) and isinstance(m, Mesh) for k, m in mesh.items())
        ):
            meshes = dict(mesh)  # names given: no model needed to resolve them
        kept = reuse.cache.get(reuse.key, meshes) if meshes is not None else None
        if kept is not None and not any(kept.model is b for b in busy):
            kept.reset()
            reuse.update(kept.model)
            clock["reuse"] = clock.get("reuse", 0.0) + time.perf_counter() - t0
            return kept.model, meshes, kept
    model = _fresh(build)
    meshes = _initial_meshes(model, mesh if meshes is None else meshes)
    t1 = time.perf_counter()
    TransformationFactory("pyomo_ucav.lgr").apply_to(model, mesh=dict(meshes), scheme=scheme, end_bounds=end_bounds)
    t2 = time.perf_counter()
    clock["build"] = clock.get("build", 0.0) + t1 - t0
    clock["transform"] = clock.get("transform", 0.0) + t2 - t1
    kept = None
    if reuse is not None:
        kept = reuse.cache.put(reuse.key, meshes, model) if keep else None
        reuse.update(model)
        clock["reuse"] = clock.get("reuse", 0.0) + time.perf_counter() - t2
    return model, meshes, kept


def _initialise(model, prev, warm_start, initialize) -> str:
    """Cold (the user's callback) on the first mesh or when asked, else a warm start."""
    if prev is None or warm_start == "cold":
        if initialize is not None:
            initialize(model)
        return "cold"
    if warm_start == "auto":
        accurate = max((e.max_error for e in prev[3].values()), default=np.inf) <= FULL_WARM_BELOW
        warm_start = "full" if accurate else "primal"
    load_trajectories(model, prev[0], previous=prev[1], multipliers=(warm_start == "full"))
    return warm_start


def _plot_history(hp, path, xlim=None):
    from matplotlib import colormaps
    from matplotlib.figure import Figure
    from pathlib import Path

    names = list(hp.history[0].meshes) if hp.history else []
    fig = Figure(figsize=(7 * max(len(names), 1), 7))
    axes = fig.subplots(2, max(len(names), 1), squeeze=False, sharex="col")
    cmap = colormaps["viridis"]
    n = max(len(hp.history), 1)
    for col, name in enumerate(names):
        top, bottom = axes[0, col], axes[1, col]
        span = _span(hp, name)
        for h in hp.history:
            bp, deg = h.meshes[name]
            t = span[0] + (span[1] - span[0]) * np.asarray(bp)
            colour = cmap(h.iteration / max(n - 1, 1))
            dens = np.asarray(deg) / np.diff(t)
            top.stairs(dens, t, color=colour, label="mesh %d" % h.iteration)
            if name in h.errors:
                err = np.maximum(h.errors[name], 1e-17)
                bottom.stairs(err, t, color=colour)
        bottom.axhline(hp.tol, color="k", ls="--", lw=1, label="tol %.0e" % hp.tol)
        top.set(
            yscale="log",
            ylabel="collocation points per unit %s" % name,
            title="%s: %s after %d meshes" % (name, hp.reason, len(hp.history)),
        )
        bottom.set(yscale="log", ylabel="interval error", xlabel=name)
        if xlim is not None:
            bottom.set_xlim(*xlim)
        top.legend(fontsize=7, ncol=2)
        bottom.legend(fontsize=7)
    fig.tight_layout()
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=120)
    return path


def _span(hp, name):
    """(lower, upper) of set ``name`` from the final result's grid."""
    traj = hp.result.trajectories.get(name) if hp.result is not None else None
    return (traj.grid.lower, traj.grid.upper) if traj is not None else (0.0, 1.0)


def _solve(model, solver, options, scaling, warm, kept=None, backend="auto", templates=None) -> SolveResult:
    """:func:`pyomo_ucav.solve`; an exception (e.g. an evaluation error at the
    starting point) becomes a failed result so the loop keeps its last solution."""
    t0 = time.perf_counter()
    try:
        # built on first use, then refreshed
        nlp = kept.nlp(templates=templates if backend != "asl" else None) if kept is not None else None
        setup = time.perf_counter() - t0
        res = solve(
            model,
            solver=solver,
            options=options,
            scaling=scaling,
            warm_start=warm,
            nlp=nlp,
            backend=backend,
            templates=templates,
        )
        if nlp is not None:
            res.timings["nlp_setup"] = res.timings.get("nlp_setup", 0.0) + setup
        return res
    except SolverUnavailable:
        raise
    except Exception as err:
        logger.warning("solve_hp: solve raised %s: %s", type(err).__name__, err)
        return SolveResult(
            status="error",
            message="%s: %s" % (type(err).__name__, err),
            solver=solver,
            objective=float("nan"),
            iterations=None,
            wall_time=time.perf_counter() - t0,
            n_variables=None,
            n_constraints=None,
        )


def _record(it, meshes, res, errors, times, warm) -> MeshIteration:
    err = {n: e.interval_error for n, e in errors.items()}
    dyn = max((float(np.max(e.dynamics)) for e in errors.values()), default=float("nan"))
    pth = max((float(np.max(e.path)) for e in errors.values()), default=float("nan"))
    return MeshIteration(
        iteration=it,
        meshes={n: (m.breakpoints, m.degrees) for n, m in meshes.items()},
        n_collocation=sum(m.n_collocation for m in meshes.values()),
        n_variables=res.n_variables,
        n_constraints=res.n_constraints,
        status=res.status,
        objective=res.objective,
        max_error=max(dyn, pth) if errors else float("nan"),
        max_dynamics=dyn,
        max_path=pth,
        errors=err,
        ipopt_iterations=res.iterations,
        build_time=times[0],
        solve_time=times[1],
        error_time=times[2],
        warm_start=warm,
    )


# -- the loop ---------------------------------------------------------------------------------
def _no_progress(history, ratio) -> bool:
    """Whether the last mesh's error is above ``ratio`` times the one before's (both
    estimated; False for the first mesh)."""
    if len(history) < 2:
        return False
    before, now = history[-2].max_error, history[-1].max_error
    return bool(np.isfinite(before) and np.isfinite(now) and now > ratio * before)


def solve_hp(
    build,
    mesh=Mesh.uniform(4, 4),
    config: HPConfig | None = None,
    *,
    initialize=None,
    callback=None,
    accept=None,
    deadline: float | None = None,
    verbose: bool = True,
    reuse: Reuse | None = None,
    **settings,
) -> HPResult:
    """Solve a pyomo.dae model on an hp-adaptive LGR mesh.

    Parameters
    ----------
    build : callable returning a fresh undiscretised pyomo.dae model, or such a
        model (cloned for every mesh).
    mesh : initial :class:`Mesh`, or ``{set name: Mesh}`` for a model with
        several ContinuousSets.
    config : :class:`~pyomo_ucav.hpconfig.HPConfig`, the run's settings
        (tolerance, node range, strategy, limits, warm starts, solver and its
        options); None for the defaults.
    **settings : :class:`~pyomo_ucav.hpconfig.HPConfig` fields replacing
        ``config``'s (``solve_hp(build, tol=1e-8, strategy='ph')``); an unknown
        name raises TypeError.
    initialize : ``callable(model)`` run on the first discretised model.
    callback : ``callable(MeshIteration) -> bool`` after each successful mesh
        that did not converge; returning True stops the loop (reason ``'callback'``).
    accept : ``callable(model, MeshIteration) -> bool`` after each successful mesh
        that did not converge: True ends the run with this mesh, which is returned
        (reason ``'accepted'``; e.g. a plan that already passes an independent
        check needs no more refinement).
    deadline : a :func:`time.perf_counter` time: no mesh is started after it, nor
        one that cannot end by it as the mesh before took (a refined mesh is larger:
        it would only run into the deadline; reason ``'deadline'``), and IPOPT's
        ``max_wall_time`` is cut to what is left of it. The meshes depend on the
        clock only where the deadline would have cut them.
    verbose : print the mesh report line by line.
    reuse : a :class:`~pyomo_ucav.reuse.Reuse` (cache, structure key, data
        update): ``update(model)`` writes this run's data into every
        discretised model (after the transformation: data may be indexed by
        the mesh's points). A mesh whose model an earlier run with the same key
        built is solved on that model and its NLP (no build, transformation or
        NL file); the error templates are kept by key. Models are kept for
        cyipopt only and with a ``cache`` (other solvers, or ``cache=None``:
        every mesh is built, ``update`` still runs).

    A start without multipliers (the first mesh, ``'cold'``, ``'primal'``) begins from the
    multipliers of the model's quadrature states, if it has any (a cost written as a state
    with its own ODE; :func:`pyomo_ucav.solve`'s ``quadrature``). A failed ``'full'`` warm
    start is retried ``'primal'``; ``warm_options`` replace ``options``' on the
    warm-started meshes (e.g. ``{'mu_init': 1e-6}``: a start near the previous optimum
    needs no large barrier parameter, measured in ``bench/bench_ipopt.py``).

    Returns
    -------
    HPResult
    """
    hp = (config if config is not None else HPConfig()).replace(**settings)
    cfg = hp.refine_config()
    tol, path_tol = hp.tol, (hp.tol if hp.path_tol is None else hp.path_tol)
    solver, options, warm_options, scaling = hp.solver, hp.options, hp.warm_options, hp.scaling
    scheme, warm_start, max_iterations = hp.scheme, hp.warm_start, hp.max_iterations
    error_measure, bounds, path_points = hp.error_measure, hp.bounds, hp.path_points
    t_start = time.perf_counter()
    meshes = None
    history, good = [], None  # good: (result, model, meshes, errors)
    best, best_score, selected = None, None, None  # the successful mesh `select` prefers
    reason = "max_iterations"
    prev = None  # (result, model) to warm start from
    templates = None  # the model's constraints compiled on the first solved mesh
    solved: list = []  # the models of this run's meshes (a kept one is not reused within the run)
    # the kept NLPs are PyNumero's: other solvers write their own files (update still runs)
    cache = reuse.cache if solver == "cyipopt" and reuse is not None else None
    cache_key = reuse.key if reuse is not None else None
    keep = cache is not None
    if cache is not None:
        templates = cache.templates.get(cache_key)
    if verbose:
        print(_HEADER)
        print(_RULE)
    last = 0.0  # seconds of the mesh iteration before (build to refinement)
    for it in range(max_iterations):
        if deadline is not None and it > 0 and time.perf_counter() + last >= deadline:
            reason = "deadline"
            break
        clock: dict = {}
        t0 = time.perf_counter()
        model, meshes, kept = _discretise(build, meshes, mesh, scheme, clock, reuse, solved, keep, hp.end_bounds)
        t_init = time.perf_counter()
        warm = _initialise(model, prev, warm_start, initialize)
        clock["initialize"] = time.perf_counter() - t_init
        t1 = time.perf_counter()
        opts = options if warm == "cold" or not warm_options else {**(options or {}), **warm_options}
        if deadline is not None and solver == "cyipopt":
            left = max(deadline - time.perf_counter(), 0.01)
            opts = {**(opts or {}), "max_wall_time": min(float((opts or {}).get("max_wall_time", left)), left)}
        backend = hp.backend(it)
        if templates is None and solver == "cyipopt" and backend != "asl":
            templates = _templates(model, clock)
        res = _solve(model, solver, opts, scaling, warm == "full" and solver == "cyipopt", kept, backend, templates)
        _add(clock, res.timings)
        if not res.ok and warm == "full":
            # IPOPT's warm start can fail where its own start does not (e.g. a
            # singular first KKT factorisation); the primal warm start is kept
            logger.info("solve_hp: warm-started solve ended %s; retrying primal", res.status)
            model, _, kept = _discretise(build, meshes, mesh, scheme, clock, reuse, solved, keep, hp.end_bounds)
            warm = _initialise(model, prev, "primal", initialize) + " (retry)"
            res = _solve(model, solver, opts, scaling, False, kept, backend, templates)
            _add(clock, res.timings)
        solved.append(model)
        t2 = time.perf_counter()
        errors, templates = _estimate(model, build, res, templates, error_measure, bounds, path_points)
        if cache is not None and templates is not None:
            cache.templates[cache_key] = templates
        clock["error"] = time.perf_counter() - t2
        row = _record(it, meshes, res, errors, (t1 - t0, t2 - t1, time.perf_counter() - t2), warm)
        row.timings = clock
        history.append(row)
        if verbose:
            print(_row(row), flush=True)
        logger.info("solve_hp %s", _row(row))
        if not res.ok:
            reason = "solve_failed"
            good = good or (res, model, meshes, errors)
            break
        good = prev = (res, model, meshes, errors)
        score = _selection_score(hp.select, row)
        if score is not None and (best is None or score < best_score):
            best, best_score, selected = good, score, it
        if _met(errors, tol, path_tol):
            reason = "converged"
            break
        if accept is not None and accept(model, row):
            reason = "accepted"
            break
        if callback is not None and callback(row):
            reason = "callback"
            break
        if hp.progress_ratio is not None and _no_progress(history, hp.progress_ratio):
            reason = "no_progress"
            break
        t3 = time.perf_counter()
        new = {name: refine(meshes[name], _for_refine(errors[name], tol, path_tol), cfg) for name in meshes}
        clock["refine"] = time.perf_counter() - t3
        if new == meshes:
            reason = "stalled"
            break
        meshes = new
        last = time.perf_counter() - t0
    if reason not in ("converged", "accepted") and best is not None:
        good = best
    elif best is None:
        selected = None
    else:
        selected = len(history) - 1
    assert good is not None, "the first mesh is always solved (HPConfig.max_iterations >= 1)"
    res, model, final_meshes, errors = good
    out = HPResult(
        reason=reason,
        result=res,
        model=model,
        meshes=dict(final_meshes),
        errors=errors,
        history=history,
        total_time=time.perf_counter() - t_start,
        config=hp,
        selected=selected,
    )
    if verbose:
        print(
            "%s after %d mesh iteration(s): objective %.10g, %d collocation points, "
            "%.2f s"
            % (reason, len(history), out.objective, sum(m.n_collocation for m in final_meshes.values()), out.total_time)
        )
        if selected is not None and selected != len(history) - 1:
            print(
                "returned mesh iteration %d (select=%r; max error %.3e)"
                % (selected, hp.select, history[selected].max_error)
            )
    return out


def prepare_hp(build, mesh=Mesh.uniform(4, 4), config: HPConfig | None = None, *, reuse: Reuse, **settings) -> dict:
    """Build ahead what :func:`solve_hp`'s first mesh will need, into ``reuse``'s cache:
    the discretised model (kept, its data written by ``reuse.update``), the constraint
    templates of ``reuse.key`` (the NLP's where ``nlp`` allows, and the error estimate's)
    and the model's NLP. A later :func:`solve_hp` with the same key and first mesh then
    starts at the solve: the preparation phase of real-time iteration
    (:mod:`pyomo_ucav.horizon`'s ``prepare``). Nothing is solved.

    Arguments as :func:`solve_hp`'s. Returns the seconds of each stage (``build``,
    ``transform``, ``reuse``, ``templates``, ``nlp_setup``); empty when there is
    nothing to do: that model is kept already, there is no cache, or the solver is
    not cyipopt (only PyNumero's NLPs are kept)."""
    hp = (config if config is not None else HPConfig()).replace(**settings)
    clock: dict = {}
    cache = reuse.cache
    if cache is None or hp.solver != "cyipopt":
        return clock
    named = isinstance(mesh, dict) and all(isinstance(k, str) and isinstance(m, Mesh) for k, m in mesh.items())
    if named and cache.holds(reuse.key, mesh):
        return clock
    model, meshes, kept = _discretise(build, None, mesh, hp.scheme, clock, reuse, (), True, hp.end_bounds)
    templates = cache.templates.get(reuse.key)
    if templates is None:
        templates = cache.templates[reuse.key] = _templates(model, clock)
    t0 = time.perf_counter()
    kept.nlp(templates=templates if hp.backend(0) != "asl" else None)
    clock["nlp_setup"] = time.perf_counter() - t0
    if templates and hp.backend(0) == "asl" and hp.backend(1) != "asl":
        # the refined meshes' NLPs come from templates: their derivative code, the same
        # functions on any mesh of the structure, compiled now, so that the first refined
        # mesh only assembles its NLP
        from .templatenlp import NotCompilable, generate_code

        t0 = time.perf_counter()
        try:
            generate_code(templates)
        except NotCompilable as err:
            logger.info("prepare_hp: no template NLP for the refined meshes (%s)", err)
        clock["template_code"] = time.perf_counter() - t0
    return clock


def _templates(model, clock):
    """The model's constraints compiled (:class:`ConstraintTemplates`), once per run, before
    the first solve: the NLP and every error estimate use them; False if they cannot be."""
    t0 = time.perf_counter()
    try:
        return ConstraintTemplates(model)
    except NotCompilable as err:
        logger.info(
            "solve_hp: constraint templates unavailable (%s); NL files and the error estimate's fine copy are used", err
        )
        return False
    finally:
        clock["templates"] = time.perf_counter() - t0


def _estimate(model, build, res, templates, measure, bounds, path_points=0):
    """``(errors, templates)``: the estimate of a solved mesh from the templates of
    the first one (built here once); ``False`` templates: the model cannot be
    templated, so every mesh uses the fine copy."""
    if not res.ok:
        return {}, templates
    if templates is None:
        try:
            templates = ConstraintTemplates(model)
        except NotCompilable as err:
            logger.info(
                "solve_hp: constraint templates unavailable (%s); the error estimate builds a fine copy per mesh", err
            )
            templates = False
    method = "template" if templates else "copy"
    errors = estimate_errors(
        model,
        build,
        measure=measure,
        bounds=bounds,
        trajectories=res.trajectories,
        method=method,
        templates=templates or None,
        path_points=path_points,
    )
    return errors, templates


def _selection_score(select, row):
    """The key :attr:`HPConfig.select` ranks a solved mesh by (smaller is better), or None
    when it is unknown (a NaN error never wins)."""
    if callable(select):
        score = select(row)
    else:
        score = {"error": row.max_error, "dynamics": row.max_dynamics, "last": -row.iteration}[select]
    parts = score if isinstance(score, tuple) else (score,)
    if any(isinstance(x, float) and math.isnan(x) for x in parts):
        return None
    return score


def _add(clock, timings):
    for key, seconds in (timings or {}).items():
        if key != "solver":
            clock[key] = clock.get(key, 0.0) + seconds


def _met(errors, tol, path_tol) -> bool:
    return all(np.all(e.dynamics <= tol) and np.all(e.path <= path_tol) for e in errors.values())


class _Scaled:
    """An error estimate seen by the refinement: path violation rescaled to ``tol``."""

    def __init__(self, est, tol, path_tol):
        ratio = tol / path_tol if np.isfinite(path_tol) and path_tol > 0 else 0.0
        self.interval_error = np.fmax(est.dynamics, est.path * ratio)
        self.curvature_ratio = est.curvature_ratio
        self.path_location = path_location(est.path_where, est.path * ratio, est.dynamics)


def _for_refine(est, tol, path_tol):
    return est if path_tol == tol else _Scaled(est, tol, path_tol)
