"""The settings of an hp run as one typed object: :class:`HPConfig`.

One set of defaults for :func:`pyomo_ucav.solve_hp`, :class:`pyomo_ucav.PlanSpec`
(which a model builds from its scenario file) and the command line
(``pyomo-ucav plan --set tol=1e-5``). A setting that is out of range is refused
when the object is made, with its name and the allowed values, before any
solve.
"""

from __future__ import annotations

import dataclasses
import tomllib
from dataclasses import dataclass, field
from typing import Any, Mapping

from .mesh import SCHEMES
from .refine import STRATEGIES, RefineConfig

__all__ = ["HPConfig", "WARM_STARTS", "ERROR_MEASURES", "BOUND_MODES", "SELECTIONS"]

#: ``'cold'``: the builder's initial values (or the callback) every time;
#: ``'primal'``: interpolated values, IPOPT's default start (the quadrature states'
#: multipliers where the model has them, :func:`pyomo_ucav.costate.quadrature_multipliers`);
#: ``'full'``: values and multipliers, IPOPT's warm start (``mu_init`` 1e-6);
#: ``'auto'``: ``'full'`` when the previous mesh was accurate, else ``'primal'``
#: (see :data:`pyomo_ucav.driver.FULL_WARM_BELOW`).
WARM_STARTS = ("auto", "cold", "primal", "full")
#: :func:`pyomo_ucav.error.estimate_errors` measures (eqs 34-35)
ERROR_MEASURES = ("integrated", "defect")
#: which variable bounds count as path constraints
BOUND_MODES = ("states", "all", "none")

#: how cyipopt's NLP is evaluated (:attr:`HPConfig.nlp`; :data:`pyomo_ucav.solver.BACKENDS`)
NLP_BACKENDS = ("auto", "template", "asl", "asl-first")

#: what an unconverged hp run returns (:attr:`HPConfig.select`)
SELECTIONS = ("error", "dynamics", "last")


@dataclass(frozen=True)
class HPConfig:
    """Settings of :func:`pyomo_ucav.solve_hp`.

    Attributes
    ----------
    tol : mesh tolerance on the relative dynamics error (eqs 34-35).
    degree_range : ``(N_min, N_max)`` collocation points per interval (the
        paper's node ranges: (2, 3), (3, 5), (5, 8), (8, 12)).
    strategy : ``'curvature'`` (Darby-Hager-Rao 2011, the paper's) or ``'ph'``
        (Patterson-Hager-Rao 2015).
    max_iterations : most meshes solved, the first included.
    solver : ``'cyipopt'`` or a Pyomo solver name (:func:`pyomo_ucav.solve`).
    options : solver options, passed through.
    warm_options : options replacing ``options``' on warm-started meshes
        (every mesh after the first unless ``warm_start='cold'``).
    scheme : ``'LGR'`` or ``'LGR-flipped'``.
    end_bounds : the transformation's ``end_bounds``: the bounded non-state variables'
        polynomials kept within their bounds at the non-collocated point
        (:mod:`pyomo_ucav.transformation`).
    scaling : None, ``'auto'`` or characteristic values by variable name.
    warm_start : one of :data:`WARM_STARTS`.
    path_tol : tolerance on the relative path violation (None: ``tol``).
    error_measure : one of :data:`ERROR_MEASURES`.
    bounds : one of :data:`BOUND_MODES`.
    path_points : path constraints and bounds also checked at this many points
        inside every interval.
    refine_options : further :class:`~pyomo_ucav.refine.RefineConfig` fields.
    select : which solved mesh an unconverged run returns: ``'error'`` the smallest
        ``max(dynamics, path)`` error, ``'dynamics'`` the smallest dynamics error,
        ``'last'`` (:data:`SELECTIONS`), or ``callable(MeshIteration) -> key``, the
        smallest key (a tuple ranks lexicographically; the online windows rank
        first by whether the dynamics error passes their acceptance, then by the
        path error).
    nlp : how cyipopt's NLP is evaluated, one of :data:`pyomo_ucav.solver.BACKENDS`:
        ``'auto'`` (from the compiled templates where the model allows it, else an NL
        file), ``'template'`` or ``'asl'`` (:func:`pyomo_ucav.solve`'s ``backend``), or
        ``'asl-first'``: the first mesh's NLP from an NL file, the refined meshes' as
        ``'auto'`` (:meth:`backend`; a first mesh kept and solved again is evaluated
        faster by ASL, a refined mesh solved once is set up faster from templates).
    progress_ratio : refine only while refinement pays: a refined mesh whose
        ``max(dynamics, path)`` error is above ``progress_ratio`` times the error of
        the mesh before ends the run (reason ``'no_progress'``; the mesh ``select``
        prefers is returned). None (the default): off. An error that a finer mesh
        does not cut is not a resolution error (a path violation between nodes that
        moves as the mesh is split, a chattering control), and the next mesh is
        larger; on online case 2's last window 0.356 -> 0.317 at 12 -> 45 points, then
        126 points and 8 s without an answer (stop 26). But an error need not fall
        monotonically on the way to a mesh that is good enough: the online windows
        leave it off (``models/ucav/online/schema.py``, measured on 200 missions).
    """

    tol: float = 1e-6
    degree_range: tuple = (3, 10)
    strategy: str = "curvature"
    max_iterations: int = 15
    solver: str = "cyipopt"
    options: Mapping[str, Any] = field(default_factory=dict)
    warm_options: Mapping[str, Any] = field(default_factory=dict)
    scheme: str = "LGR"
    end_bounds: bool = False
    scaling: Any = None
    warm_start: str = "auto"
    path_tol: float | None = None
    error_measure: str = "integrated"
    bounds: str = "states"
    path_points: int = 0
    refine_options: Mapping[str, Any] = field(default_factory=dict)
    select: str = "error"
    nlp: str = "auto"
    progress_ratio: float | None = None

    def __post_init__(self):
        set_ = lambda name, v: object.__setattr__(self, name, v)  # noqa: E731 (frozen)
        set_("tol", _number("tol", self.tol, lower=0.0))
        if self.path_tol is not None:
            set_("path_tol", _number("path_tol", self.path_tol, lower=0.0))
        if self.progress_ratio is not None:
            ratio = _number("progress_ratio", self.progress_ratio, lower=0.0)
            if ratio > 1.0:
                raise ValueError("hp setting 'progress_ratio' must be in (0, 1], got %r" % (self.progress_ratio,))
            set_("progress_ratio", ratio)
        try:
            lo, hi = (int(v) for v in self.degree_range)
        except (TypeError, ValueError):
            raise ValueError(
                "hp setting 'degree_range' must be two integers (N_min, N_max), got %r" % (self.degree_range,)
            ) from None
        if not 1 <= lo <= hi:
            raise ValueError("hp setting 'degree_range' must have 1 <= N_min <= N_max, got %r" % (self.degree_range,))
        set_("degree_range", (lo, hi))
        for name, allowed in (
            ("strategy", STRATEGIES),
            ("warm_start", WARM_STARTS),
            ("error_measure", ERROR_MEASURES),
            ("bounds", BOUND_MODES),
            ("scheme", SCHEMES),
            ("select", SELECTIONS),
            ("nlp", NLP_BACKENDS),
        ):
            if name == "select" and callable(self.select):
                continue
            if getattr(self, name) not in allowed:
                raise ValueError(
                    "hp setting %r must be one of %s, got %r" % (name, ", ".join(allowed), getattr(self, name))
                )
        if not isinstance(self.end_bounds, bool):
            raise ValueError("hp setting 'end_bounds' must be true or false, got %r" % (self.end_bounds,))
        for name, lower in (("max_iterations", 1), ("path_points", 0)):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, int) or value < lower:
                raise ValueError("hp setting %r must be an integer >= %d, got %r" % (name, lower, value))
        if not isinstance(self.solver, str) or not self.solver:
            raise ValueError("hp setting 'solver' must be a solver name, got %r" % (self.solver,))
        for name in ("options", "warm_options", "refine_options"):
            value = getattr(self, name)
            if value is None:
                value = {}
            if not isinstance(value, Mapping):
                raise ValueError("hp setting %r must be a table of options, got %r" % (name, value))
            set_(name, dict(value))
        known = {f.name for f in dataclasses.fields(RefineConfig)} - {"tol", "degree_range", "strategy"}
        unknown = sorted(set(self.refine_options) - known)
        if unknown:
            raise ValueError(
                "hp setting 'refine_options' has unknown field(s) %s; allowed: %s"
                % (", ".join(unknown), ", ".join(sorted(known)))
            )

    # -- building ---------------------------------------------------------------------
    @classmethod
    def names(cls) -> tuple:
        """The setting names, in declaration order."""
        return tuple(f.name for f in dataclasses.fields(cls))

    def backend(self, iteration: int) -> str:
        """:func:`pyomo_ucav.solve`'s ``backend`` for mesh ``iteration`` (0: the first), from
        :attr:`nlp`."""
        if self.nlp == "asl-first":
            return "asl" if iteration == 0 else "auto"
        return self.nlp

    def replace(self, **settings) -> "HPConfig":
        """A copy with ``settings`` changed; an unknown name is refused with the list."""
        unknown = sorted(set(settings) - set(self.names()))
        if unknown:
            raise TypeError(
                "unknown hp setting(s) %s; the settings are: %s" % (", ".join(unknown), ", ".join(self.names()))
            )
        return dataclasses.replace(self, **settings) if settings else self

    def with_assignments(self, assignments) -> "HPConfig":
        """A copy with ``['name=value', ...]`` applied (the command line's ``--set``).

        Values are TOML (``tol=1e-5``, ``degree_range=[6, 12]``,
        ``options={max_iter = 50}``); a bare word is a string (``strategy=ph``).
        """
        settings = {}
        for text in assignments:
            name, sep, raw = str(text).partition("=")
            name = name.strip()
            if not sep or not name:
                raise ValueError("--set expects NAME=VALUE, got %r" % (text,))
            try:
                value = tomllib.loads("v = " + raw.strip())["v"]
            except tomllib.TOMLDecodeError:
                value = raw.strip()
            if name in ("options", "warm_options", "refine_options"):
                value = {**getattr(self, name), **value} if isinstance(value, dict) else value
            settings[name] = value
        return self.replace(**settings)

    def refine_config(self) -> RefineConfig:
        """The :class:`~pyomo_ucav.refine.RefineConfig` of these settings."""
        return RefineConfig(tol=self.tol, degree_range=self.degree_range, strategy=self.strategy, **self.refine_options)

    def as_dict(self) -> dict:
        """Plain values, for result files."""
        return {
            name: (dict(v) if isinstance(v, Mapping) else getattr(v, "__qualname__", repr(v)) if callable(v) else v)
            for name, v in ((n, getattr(self, n)) for n in self.names())
        }


def _number(name, value, lower):
    try:
        x = float(value)
    except (TypeError, ValueError):
        raise ValueError("hp setting %r must be a number, got %r" % (name, value)) from None
    if not x > lower or x != x or x == float("inf"):
        raise ValueError("hp setting %r must be a finite number > %g, got %r" % (name, lower, value))
    return x
