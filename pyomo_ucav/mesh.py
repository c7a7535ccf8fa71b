"""The mesh: interval breakpoints and per-interval LGR degree (eq 20), and its node grid.

A :class:`Mesh` is immutable validated data. Breakpoints are fractions of the
span of the ContinuousSet it is applied to, so one mesh serves a normalised
time set ``[0, 1]`` with a free final time as well as a set in seconds.
:meth:`Mesh.grid` places the nodes of a scheme on a real span; the resulting
:class:`Grid` is what the transformation writes into the set and what
interpolation, error estimation and warm starts read back.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Sequence

import numpy.typing as npt

import numpy as np

from . import quadrature as q

__all__ = ["Mesh", "Grid", "SCHEMES"]

#: ``'LGR'``: the paper's orientation, tau = -1 collocated, +1 a support point.
#: ``'LGR-flipped'``: collocated at +1 (pyomo.dae's ``LAGRANGE-RADAU``).
SCHEMES = ("LGR", "LGR-flipped")

#: Smallest interval width (as a fraction of the span) a mesh accepts.
MIN_WIDTH = 1e-12


@dataclass(frozen=True)
class Mesh:
    """Breakpoints ``0 = s_0 < s_1 < ... < s_K = 1`` and degrees ``N_1..N_K``.

    Parameters
    ----------
    breakpoints : sequence of float
        Interval boundaries as fractions of the span, starting at 0, ending at 1.
    degrees : sequence of int
        Number of LGR collocation points in each interval (``N_k >= 1``).
    """

    breakpoints: tuple
    degrees: tuple

    def __init__(self, breakpoints: Sequence[float] | npt.NDArray[np.float64], degrees: Sequence[int] | int):
        bp = tuple(float(b) for b in breakpoints)
        if isinstance(degrees, (int, np.integer)):
            degrees = [int(degrees)] * (len(bp) - 1)
        deg = tuple(int(d) for d in degrees)
        if len(bp) < 2:
            raise ValueError("Mesh needs at least two breakpoints, got %r" % (bp,))
        if bp[0] != 0.0 or bp[-1] != 1.0:
            raise ValueError(
                "Mesh breakpoints are fractions of the span: they must start at 0 and end at 1, got %r" % (bp,)
            )
        widths = np.diff(bp)
        bad = np.flatnonzero(widths < MIN_WIDTH)
        if bad.size:
            raise ValueError(
                "Mesh interval %d has width %g: breakpoints must increase by at "
                "least %g" % (bad[0], widths[bad[0]], MIN_WIDTH)
            )
        if len(deg) != len(bp) - 1:
            raise ValueError("Mesh has %d intervals but %d degrees" % (len(bp) - 1, len(deg)))
        for k, d in enumerate(deg):
            if d < 1:
                raise ValueError("Mesh interval %d has degree %d; need >= 1" % (k, d))
        object.__setattr__(self, "breakpoints", bp)
        object.__setattr__(self, "degrees", deg)

    @classmethod
    def uniform(cls, intervals: int, degree: int) -> "Mesh":
        """``intervals`` equal intervals, each with ``degree`` collocation points."""
        if intervals < 1:
            raise ValueError("Mesh.uniform needs intervals >= 1, got %r" % intervals)
        return cls(np.linspace(0.0, 1.0, intervals + 1), [degree] * intervals)

    @property
    def intervals(self) -> int:
        """Number of mesh intervals K."""
        return len(self.degrees)

    @property
    def widths(self) -> np.ndarray:
        """Interval widths as fractions of the span."""
        return np.diff(self.breakpoints)

    @property
    def n_collocation(self) -> int:
        """Total number of collocation points, sum of N_k."""
        return int(sum(self.degrees))

    @property
    def is_uniform_degree(self) -> bool:
        return len(set(self.degrees)) == 1

    def interval_of(self, s) -> np.ndarray:
        """Index of the interval holding each fraction ``s`` (right end -> last)."""
        idx = np.searchsorted(self.breakpoints, np.asarray(s, dtype=float), side="right") - 1
        return np.clip(idx, 0, self.intervals - 1)

    def grid(self, lower: float, upper: float, scheme: str = "LGR", snap=()) -> "Grid":
        """Place the nodes of ``scheme`` on the real span ``[lower, upper]``.

        ``snap``: times that must appear exactly (a set's existing points);
        each replaces the breakpoint it matches to 1e-12 of the span.
        """
        return Grid.build(self, float(lower), float(upper), scheme, snap)

    def __str__(self) -> str:
        return "Mesh(K=%d, N=%s, points=%d)" % (self.intervals, list(self.degrees), self.n_collocation)


def _reference_interval(degree: int, scheme: str):
    """Support points, collocation indices, D rows and weights on [-1, 1]."""
    if scheme == "LGR":
        return (q.lgr_support(degree), np.arange(degree), q.differentiation_matrix(degree), q.lgr_weights(degree))
    if scheme == "LGR-flipped":
        # reflect tau -> -tau: collocate on (-1, 1], support -1 is not collocated
        support = -q.lgr_support(degree)[::-1]
        d = -q.differentiation_matrix(degree)[::-1, ::-1]
        return support, np.arange(1, degree + 1), d, q.lgr_weights(degree)[::-1]
    raise ValueError("scheme must be one of %s, got %r" % (SCHEMES, scheme))


@dataclass(frozen=True)
class Grid:
    """The node grid of a mesh on a real span: what the transformation writes.

    Attributes
    ----------
    mesh, scheme, lower, upper
        What the grid was built from.
    breaks : ndarray (K+1,)
        Interval boundaries in the set's units (exact at both ends).
    support : list of ndarray
        Per interval, the ``N_k + 1`` support times of the state polynomial.
    tau : list of ndarray
        The same support points on the reference interval [-1, 1].
    collocated : list of ndarray
        Per interval, indices (into ``support``) of the collocation points.
    diff : list of ndarray
        Per interval, the ``N_k x (N_k+1)`` matrix D on [-1, 1] (eq 29).
    weights : list of ndarray
        Per interval, the LGR weights on [-1, 1] at the collocation points.
    points : ndarray
        All distinct times of the grid, sorted.
    colloc_map : dict
        time -> (interval, row of D) for every collocation point.
    """

    mesh: Mesh
    scheme: str
    lower: float
    upper: float
    breaks: np.ndarray
    support: list
    tau: list
    collocated: list
    diff: list
    weights: list
    points: np.ndarray
    colloc_map: dict = field(repr=False)

    @classmethod
    def build(cls, mesh: Mesh, lower: float, upper: float, scheme: str, snap=()) -> "Grid":
        if not upper > lower:
            raise ValueError("Grid span must have upper > lower, got [%r, %r]" % (lower, upper))
        span = upper - lower
        breaks = lower + span * np.asarray(mesh.breakpoints)
        breaks[0], breaks[-1] = lower, upper
        for p in snap:
            k = int(np.argmin(np.abs(breaks - p)))
            if abs(breaks[k] - p) > 1e-12 * span:
                raise ValueError(
                    "point %r is not a mesh breakpoint (nearest %r); add its fraction "
                    "%r of the span to the Mesh breakpoints" % (p, breaks[k], (p - lower) / span)
                )
            breaks[k] = p
        support, taus, colloc, diffs, weights = [], [], [], [], []
        cmap = {}
        for k, n in enumerate(mesh.degrees):
            tau, ci, d, w = _reference_interval(n, scheme)
            a, b = breaks[k], breaks[k + 1]
            t = a + (b - a) * (tau + 1.0) / 2.0
            t[0], t[-1] = a, b  # shared boundaries are the same float (eq 32)
            if np.any(np.diff(t) <= 0):
                raise ValueError(
                    "Mesh interval %d ([%r, %r]) is too narrow for degree %d in floating point" % (k, a, b, n)
                )
            support.append(t)
            taus.append(tau)
            colloc.append(ci)
            diffs.append(d)
            weights.append(w)
            for row, j in enumerate(ci):
                cmap[float(t[j])] = (k, row)
        points = np.unique(np.concatenate(support))
        return cls(mesh, scheme, lower, upper, breaks, support, taus, colloc, diffs, weights, points, cmap)

    @property
    def column(self) -> dict:
        """``{time: its position in points}`` for every grid time (built once per grid)."""
        cached = self.__dict__.get("_column")
        if cached is None:
            cached = self.__dict__["_column"] = {float(p): i for i, p in enumerate(self.points)}
        return cached

    @property
    def support_index(self) -> list:
        """Per interval, the positions in :attr:`points` of its ``N_k + 1`` support times
        (integer arrays; ``support_index[k][collocated[k]]`` are its collocation points):
        what reads an interval's values out of an array over ``points`` (built once)."""
        cached = self.__dict__.get("_support_index")
        if cached is None:
            cached = [np.searchsorted(self.points, s) for s in self.support]
            self.__dict__["_support_index"] = cached
        return cached

    def locate(self, t) -> np.ndarray:
        """Index of the interval holding each time ``t`` (in the set's units): a break belongs
        to the interval it starts, the span's end (and beyond) to the last, a time before the
        span to the first. Compared with the grid's own breaks, so a break is never misplaced
        by rounding a fraction of the span."""
        k = np.searchsorted(self.breaks, np.asarray(t, dtype=float), side="right") - 1
        return np.clip(k, 0, self.mesh.intervals - 1)

    @property
    def half_widths(self) -> np.ndarray:
        """``(t_k - t_{k-1}) / 2`` per interval, in the set's units (eq 21)."""
        return np.diff(self.breaks) / 2.0

    @property
    def non_collocated(self) -> list:
        """Times that carry a state value but no collocation equation."""
        return [float(t) for t in self.points if float(t) not in self.colloc_map]

    def collocation_times(self) -> np.ndarray:
        """All collocation times, sorted."""
        return np.array(sorted(self.colloc_map))

    def quadrature(self):
        """(times, weights) of the composite LGR quadrature on the span (eq 33)."""
        times, wts = [], []
        for k in range(self.mesh.intervals):
            times.append(self.support[k][self.collocated[k]])
            wts.append(self.weights[k] * self.half_widths[k])
        return np.concatenate(times), np.concatenate(wts)
