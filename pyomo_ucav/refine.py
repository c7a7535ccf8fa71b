"""hp mesh refinement decisions: ``(mesh, errors, config) -> new Mesh``. No Pyomo.

Two strategies, as their authors' codes implement them
(``../shared/reference/algorithms.md`` §1.1-1.2). Notation: interval ``k``
has ``N_k`` collocation points and error ``e_k``; ``eps`` is the tolerance and
``[N_min, N_max]`` the node range (``degree_range``).

* ``'curvature'`` -- Darby, Hager & Rao, "An hp-adaptive pseudospectral method
  for solving optimal control problems", Optim. Control Appl. Meth. 32 (2011)
  476-502 (the paper's rule, section 4.2.1): the relative curvature of the
  worst state decides between raising the degree and subdividing.
* ``'ph'`` -- Patterson, Hager & Rao, "A ph mesh refinement method for optimal
  control", Optim. Control Appl. Meth. 36 (2015) 398-421 (GPOPS-II default):
  the predicted degree increase from the convergence rate of the error.

Intervals with ``e_k <= eps`` are kept; optionally (``reduce=True``) their
degree is lowered where the error is far below the tolerance.

Path constraints (``path_split=True``, the default): where the violation of a
path constraint or bound between the nodes drives ``e_k`` (it is at least the
dynamics error) and its location ``s*`` is known, the interval is split
through ``s*`` instead of following either rule: into as many pieces as the
curvature rule's split makes, ``P = max(2, ceil(1.2 L))`` (at most
``path_max_pieces``), with ``N_min`` points each, one breakpoint at ``s*`` and
the others equally spaced on either side of it.
The violation comes from an arc where a constraint becomes active or
inactive -- a corner of the control, a kink of the state -- that a
polynomial cannot follow inside one interval: raising the degree buys about
one decimal per mesh there (measured on the UCAV cases, issue 7). A single
breakpoint at ``s*`` was tried first: on an arc where a constraint stays
active up to the phase end (the follower's dynamic-pressure limit at t_f of
offline case 1) it shrank the interval by a third per mesh and the violation
by about 1.5, and case 1's node range [2-3] stopped at 20 meshes short of the
tolerance; with ``P`` pieces it converges in 7. (``P = ceil(2 e_k / eps)``,
from a linear rate, was tried too: same mesh count on [2-3], 1.7x the points
on [6-12].) This is the idea of the path-aware rules
of the hp literature (breakpoints where the constraints switch, e.g. Liu,
Hager & Rao's discontinuity detection, 2018, and Zhao & Shang's
switching-point detection); the exact rule here is ours. ``s*`` is clipped
to ``[path_edge, 1 - path_edge]`` of the interval.
"""

from __future__ import annotations

import logging
import math
from dataclasses import dataclass

import numpy as np

from .mesh import Mesh

logger = logging.getLogger("pyomo_ucav")

__all__ = [
    "RefineConfig",
    "Decision",
    "STRATEGIES",
    "decide",
    "apply_decisions",
    "refine",
    "refine_curvature",
    "refine_ph",
]

STRATEGIES = ("curvature", "ph")


@dataclass(frozen=True)
class RefineConfig:
    """Settings of the refinement.

    Attributes
    ----------
    tol : mesh tolerance ``eps`` on the interval error.
    degree_range : ``(N_min, N_max)`` collocation points per interval.
    strategy : ``'curvature'`` (Darby-Hager-Rao 2011) or ``'ph'`` (Patterson-Hager-Rao 2015).
    curvature_ratio : threshold ``r_max`` on ``max kappa / mean kappa`` (GPOPS: 2).
    split_multiplier : subintervals ``max(2, ceil(split_multiplier * L))`` (GPOPS: 1.2).
    overflow : ``'split'`` -- the curvature rule subdivides when ``N_k + L``
        would pass ``N_max``; ``'cap'`` -- raise to ``N_max`` first, as GPOPS 4 does.
    reduce : lower the degree of intervals far more accurate than needed.
    min_width : never create intervals narrower than this fraction of the span.
    path_split : split at the location of a path violation that drives the
        error (module doc); needs an error object with ``path_location``.
    path_edge : closest a path split comes to an interval end (fraction of it).
    path_max_pieces : most pieces a path split makes of one interval.
    """

    tol: float = 1e-6
    degree_range: tuple = (3, 10)
    strategy: str = "curvature"
    curvature_ratio: float = 2.0
    split_multiplier: float = 1.2
    overflow: str = "split"
    reduce: bool = False
    min_width: float = 1e-9
    path_split: bool = True
    path_edge: float = 0.02
    path_max_pieces: int = 8

    def __post_init__(self):
        lo, hi = self.degree_range
        if not (1 <= int(lo) <= int(hi)):
            raise ValueError(
                "degree_range must be (N_min, N_max) with 1 <= N_min <= N_max, got %r" % (self.degree_range,)
            )
        object.__setattr__(self, "degree_range", (int(lo), int(hi)))
        if self.strategy not in STRATEGIES:
            raise ValueError("strategy must be one of %s, got %r" % (STRATEGIES, self.strategy))
        if self.overflow not in ("split", "cap"):
            raise ValueError("overflow must be 'split' or 'cap', got %r" % (self.overflow,))
        if not self.tol > 0:
            raise ValueError("tol must be positive, got %r" % (self.tol,))
        if not 0.0 < self.path_edge < 0.5:
            raise ValueError("path_edge must be in (0, 0.5), got %r" % (self.path_edge,))
        if int(self.path_max_pieces) < 2:
            raise ValueError("path_max_pieces must be >= 2, got %r" % (self.path_max_pieces,))


@dataclass(frozen=True)
class Decision:
    """What happens to one interval: ``action`` in keep/raise/lower/split.

    ``degree`` is the new degree (of every subinterval for a split) and
    ``pieces`` the number of subintervals (1 unless split): equal widths, or
    split at the fractions ``at`` of the interval (``len(at) == pieces - 1``).
    """

    action: str
    degree: int
    pieces: int = 1
    at: tuple = ()


# -- the two rules ------------------------------------------------------------------------
def _digits(e: float, tol: float) -> int:
    """``L = max(0, ceil(log10(e / eps)))`` (algorithms.md §1.1)."""
    return max(0, math.ceil(math.log10(e / tol)))


def _curvature_decision(n, e, ratio, cfg) -> Decision:
    """Darby-Hager-Rao 2011 for one interval with ``e > eps`` (gpopsModifySegment.m)."""
    n_min, n_max = cfg.degree_range
    L = max(1, _digits(e, cfg.tol))
    smooth = np.isfinite(ratio) and ratio < cfg.curvature_ratio
    target = max(n + L, n_min)
    if smooth and n < n_max and (target <= n_max or cfg.overflow == "cap"):
        return Decision("raise", min(target, n_max))
    return Decision("split", n_min, max(2, math.ceil(cfg.split_multiplier * L)))


def _ph_decision(n, e, cfg) -> Decision:
    """Patterson-Hager-Rao 2015 for one interval with ``e > eps`` (gpopsMeshModifySegmentHP1.m).

    ``P = ceil(log(e/eps) / log(N))`` (at least 1); raise to ``N + P`` if that
    stays within ``N_max``, else split into ``max(ceil((N+P)/N_min), 2)`` pieces.
    """
    n_min, n_max = cfg.degree_range
    P = max(1, math.ceil(math.log(e / cfg.tol) / math.log(max(n, 2))))
    if n + P <= n_max:
        return Decision("raise", max(n + P, n_min))
    return Decision("split", n_min, max(math.ceil((n + P) / n_min), 2))


def _path_decision(where, e, cfg) -> Decision:
    """Split a path-driven interval through the place of its violation (module doc).

    ``P = min(path_max_pieces, max(2, ceil(split_multiplier * L)))`` pieces,
    ``L = ceil(log10(e / eps))``: the piece count of the curvature rule's split.
    One breakpoint at ``s*``, the others equally spaced on each side in
    proportion to its length; every piece gets ``N_min`` points, as both
    rules' splits do.
    """
    s = min(max(where, cfg.path_edge), 1.0 - cfg.path_edge)
    pieces = min(cfg.path_max_pieces, max(2, math.ceil(cfg.split_multiplier * max(1, _digits(e, cfg.tol)))))
    left = min(max(1, round(pieces * s)), pieces - 1)
    right = pieces - left
    at = [s * (i + 1) / left for i in range(left)] + [s + (1.0 - s) * (i + 1) / right for i in range(right - 1)]
    return Decision("split", cfg.degree_range[0], pieces, tuple(at))


def _reduce_decision(n, e, cfg) -> Decision:
    """Lower the degree of a converged interval (heuristic, ph error model).

    Inverts the ph model ``e ~ N^-P``: dropping ``P`` points multiplies the
    error by about ``N^P``; keep a factor 10 of margin below ``eps``.
    Not from a paper; Liu, Hager & Rao (2015) lower degrees from modal
    coefficients instead.
    """
    n_min = cfg.degree_range[0]
    if e <= 0:
        drop = n - n_min
    else:
        drop = math.floor(math.log(cfg.tol / (10.0 * e)) / math.log(max(n, 2)))
    new = max(n_min, n - max(drop, 0))
    return Decision("lower", new) if new < n else Decision("keep", n)


# -- deciding and applying --------------------------------------------------------------
def _as_arrays(mesh, errors, curvature):
    """``(e, ratio)`` arrays of length K from an ErrorEstimate-like object or arrays."""
    if hasattr(errors, "interval_error"):
        if curvature is None:
            curvature = getattr(errors, "curvature_ratio", None)
        errors = errors.interval_error
    e = np.asarray(errors, dtype=float).ravel()
    if e.shape != (mesh.intervals,):
        raise ValueError("errors has %d entries but the mesh has %d intervals" % (e.size, mesh.intervals))
    e = np.where(np.isfinite(e), e, np.inf)  # an unknown error is refined
    ratio = None if curvature is None else np.asarray(curvature, dtype=float).ravel()
    if ratio is not None and ratio.shape != e.shape:
        raise ValueError("curvature_ratio has %d entries, expected %d" % (ratio.size, e.size))
    return e, ratio


def decide(mesh: Mesh, errors, config: RefineConfig, curvature=None) -> list:
    """One :class:`Decision` per interval.

    Parameters
    ----------
    mesh : the mesh that was solved.
    errors : (K,) interval errors, or an object with ``interval_error`` (and
        ``curvature_ratio``), e.g. :class:`pyomo_ucav.error.ErrorEstimate`.
    config : :class:`RefineConfig`.
    curvature : (K,) curvature ratios of the worst state; needed by ``'curvature'``.
    """
    e, ratio = _as_arrays(mesh, errors, curvature)
    if config.strategy == "curvature" and ratio is None:
        raise ValueError("strategy 'curvature' needs the curvature ratio of each interval")
    where = _path_locations(mesh, errors) if config.path_split else None
    out = []
    for k, (n, ek) in enumerate(zip(mesh.degrees, e)):
        if ek <= config.tol:
            out.append(_reduce_decision(n, ek, config) if config.reduce else Decision("keep", n))
            continue
        if where is not None and np.isfinite(where[k]):
            out.append(_guard_width(_path_decision(where[k], ek, config), mesh.widths[k], n, config))
            continue
        if config.strategy == "curvature":
            dec = _curvature_decision(n, min(ek, 1e300), ratio[k], config)
        else:
            dec = _ph_decision(n, min(ek, 1e300), config)
        out.append(_guard_width(dec, mesh.widths[k], n, config))
    return out


def _path_locations(mesh, errors):
    """(K,) where in each interval (fraction of it) a path violation drives the
    error, NaN elsewhere; None when ``errors`` does not say."""
    loc = getattr(errors, "path_location", None)
    if loc is None:
        return None
    loc = np.asarray(loc, dtype=float).ravel()
    if loc.shape != (mesh.intervals,):
        raise ValueError("path_location has %d entries, expected %d" % (loc.size, mesh.intervals))
    bp = np.asarray(mesh.breakpoints)
    return (loc - bp[:-1]) / np.diff(bp)


def _guard_width(dec, width, n, cfg) -> Decision:
    """Replace a split below ``min_width`` by the largest allowed degree raise."""
    smallest = width * min(np.diff((0.0,) + tuple(dec.at) + (1.0,))) if dec.at else width / dec.pieces
    if dec.action != "split" or smallest >= cfg.min_width:
        return dec
    if dec.at:
        dec = Decision("split", dec.degree, dec.pieces)
        if width / dec.pieces >= cfg.min_width:
            return dec
    pieces = int(width // cfg.min_width)
    if pieces >= 2:
        return Decision("split", dec.degree, pieces)
    n_max = cfg.degree_range[1]
    logger.warning("refine: interval of width %.3g cannot be split below min_width %.3g", width, cfg.min_width)
    return Decision("raise", n_max) if n < n_max else Decision("keep", n)


def apply_decisions(mesh: Mesh, decisions) -> Mesh:
    """The new :class:`Mesh`: equal-width subintervals where split (algorithms.md §1.1-1.2)."""
    bp, deg = [0.0], []
    for k, dec in enumerate(decisions):
        a, b = mesh.breakpoints[k], mesh.breakpoints[k + 1]
        if dec.at:
            inner = a + (b - a) * np.array(tuple(dec.at) + (1.0,))
        else:
            inner = np.linspace(a, b, dec.pieces + 1)[1:]
        inner[-1] = b  # keep the old breakpoint exactly
        bp.extend(float(x) for x in inner)
        deg.extend([dec.degree] * dec.pieces)
    return Mesh(bp, deg)


def refine(mesh: Mesh, errors, config: RefineConfig, curvature=None) -> Mesh:
    """The next mesh under ``config.strategy`` (see :func:`decide`)."""
    return apply_decisions(mesh, decide(mesh, errors, config, curvature))


def refine_curvature(mesh: Mesh, errors, curvature, tol: float = 1e-6, degree_range=(3, 10), **options) -> Mesh:
    """Darby, Hager & Rao (2011) curvature-based hp refinement (algorithms.md §1.1).

    Where ``e_k > eps``, with ``L = ceil(log10(e_k/eps))`` and the curvature
    ratio ``r_k = max kappa / mean kappa`` of the worst state: if ``r_k < 2``
    raise the degree to ``max(N_k + L, N_min)``; subdivide instead when
    ``r_k >= 2`` or that degree would pass ``N_max``, into
    ``max(2, ceil(1.2 L))`` equal subintervals with ``N_min`` points each.
    """
    cfg = RefineConfig(tol=tol, degree_range=degree_range, strategy="curvature", **options)
    return refine(mesh, errors, cfg, curvature)


def refine_ph(mesh: Mesh, errors, tol: float = 1e-6, degree_range=(3, 10), **options) -> Mesh:
    """Patterson, Hager & Rao (2015) ph refinement (algorithms.md §1.2).

    Where ``e_k > eps``: ``P = ceil(log(e_k/eps)/log(N_k))``; if
    ``N_k + P <= N_max`` raise to ``N_k + P``, else split into
    ``max(ceil((N_k + P)/N_min), 2)`` equal subintervals with ``N_min`` points.
    """
    cfg = RefineConfig(tol=tol, degree_range=degree_range, strategy="ph", **options)
    return refine(mesh, errors, cfg)
