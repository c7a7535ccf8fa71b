"""A phased mission in real time: :class:`MissionTrajectory`.

A solved multi-phase model has one :class:`~pyomo_ucav.results.Trajectory`
per ContinuousSet, in that set's own (often normalised) time and keyed with the
phase block's name (``'phase[2].x[leader]'``). A ``MissionTrajectory`` joins
them: phase ``p`` covers ``[t0_p, t0_p + duration_p]`` of real time, keys drop
the block prefix (``'x[leader]'``), and :meth:`evaluate` gives the
interpolating polynomials (eqs 26-27) at any real time. It is serialisable
(:meth:`to_dict` / :meth:`from_dict`: mesh, scheme, node values; the nodes are
rebuilt from the mesh, exactly) for result files and the agents' messages.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

import numpy as np

from .mesh import Mesh
from .indexing import key_of
from .results import Trajectory

__all__ = ["MissionPhase", "MissionTrajectory"]


@dataclass(frozen=True)
class MissionPhase:
    """One phase: its trajectory in set time, mapped to real time ``t0 + duration * s``
    where ``s`` is the fraction of the set's span."""

    trajectory: Trajectory
    t0: float
    duration: float
    prefix: str = ""

    @property
    def t1(self):
        return self.t0 + self.duration

    def local(self, t):
        """Set time of real times ``t``."""
        g = self.trajectory.grid
        return g.lower + (g.upper - g.lower) * (np.asarray(t, float) - self.t0) / self.duration


class MissionTrajectory:
    """Phases joined in real time (module doc). ``phases`` in time order."""

    def __init__(self, phases):
        self.phases = list(phases)
        if not self.phases:
            raise ValueError("MissionTrajectory needs at least one phase")

    @classmethod
    def from_trajectories(cls, trajectories, spans):
        """From ``{set name: Trajectory}`` and ``[(set name, t0, duration), ...]`` in time
        order; keys lose the set's block prefix (``'phase[1].'`` of ``'phase[1].t'``)."""
        phases = []
        for name, t0, duration in spans:
            prefix = name.rsplit(".", 1)[0] + "." if "." in name else ""
            phases.append(MissionPhase(trajectories[name], float(t0), float(duration), prefix))
        return cls(phases)

    @property
    def t0(self):
        return self.phases[0].t0

    @property
    def t1(self):
        return self.phases[-1].t1

    def keys(self):
        """Component keys (without block prefix) present in every phase."""
        sets = [{k[len(ph.prefix) :] for k in ph.trajectory.keys() if k.startswith(ph.prefix)} for ph in self.phases]
        first = [
            k[len(self.phases[0].prefix) :]
            for k in self.phases[0].trajectory.keys()
            if k.startswith(self.phases[0].prefix)
        ]
        return [k for k in first if all(k in s for s in sets)]

    def phase_of(self, t, side: Literal["left", "right"] = "left") -> np.ndarray:
        """Index of the phase holding each real time ``t``. On a phase boundary ``side``
        decides, as :func:`numpy.searchsorted`'s: ``'left'``, the phase that ends there;
        ``'right'``, the phase that starts there (e.g. the mass after a release). Times
        outside the mission belong to the first or last phase."""
        if side not in ("left", "right"):
            raise ValueError("side must be 'left' or 'right', got %r" % (side,))
        ends = np.array([ph.t1 for ph in self.phases[:-1]])
        return np.searchsorted(ends, np.atleast_1d(np.asarray(t, dtype=float)), side=side)

    def evaluate(self, key, t, side: Literal["left", "right"] = "left") -> np.ndarray:
        """The polynomials of ``key`` (a key such as ``'x[leader]'`` or a Pyomo variable of
        any phase, ``m.phase[1].x['leader', :]``: :func:`~pyomo_ucav.results.key_of`) at
        real times ``t``; ``side`` as :meth:`phase_of`, outside the mission the first or
        last phase extrapolates."""
        return self.sample([key], t, side)[:, 0]

    def sample(self, keys, t, side: Literal["left", "right"] = "left") -> np.ndarray:
        """``(len(t), len(keys))``: :meth:`evaluate` of every key, one interpolation per
        phase and interval for all of them."""
        keys = [key_of(k, local=True) for k in keys]
        t = np.atleast_1d(np.asarray(t, dtype=float))
        which = self.phase_of(t, side)
        out = np.empty((t.size, len(keys)))
        for p in np.unique(which):
            ph = self.phases[p]
            sel = which == p
            out[sel] = ph.trajectory.sample([ph.prefix + k for k in keys], ph.local(t[sel]))
        return out

    def final(self, key) -> float:
        """The value of ``key`` at the mission's end."""
        return float(self.evaluate(key, [self.t1])[0])

    # -- serialisation -------------------------------------------------------------------
    def to_dict(self, keys=None):
        """Plain data (lists and numbers); ``keys`` restricts the components written."""
        keys = set(self.keys() if keys is None else keys)
        out = []
        for ph in self.phases:
            tr, g = ph.trajectory, ph.trajectory.grid
            names = [k for k in tr.keys() if k[len(ph.prefix) :] in keys]
            out.append(
                {
                    "set": tr.set_name,
                    "t0": ph.t0,
                    "duration": ph.duration,
                    "prefix": ph.prefix,
                    "scheme": g.scheme,
                    "lower": g.lower,
                    "upper": g.upper,
                    "breakpoints": list(g.mesh.breakpoints),
                    "degrees": list(g.mesh.degrees),
                    "values": {k[len(ph.prefix) :]: [float(v) for v in tr.values[k]] for k in names},
                    "states": sorted(k[len(ph.prefix) :] for k in names if k in tr.states),
                }
            )
        return {"phases": out}

    @classmethod
    def from_dict(cls, doc):
        """The inverse of :meth:`to_dict`; raises ValueError on malformed data."""
        try:
            phases = []
            for ph in doc["phases"]:
                grid = Mesh(ph["breakpoints"], ph["degrees"]).grid(ph["lower"], ph["upper"], ph["scheme"])
                values = {ph["prefix"] + k: np.asarray(v, dtype=float) for k, v in ph["values"].items()}
                for k, v in values.items():
                    if v.shape != grid.points.shape:
                        raise ValueError(
                            "phase %r, %r: %d values for %d nodes" % (ph["set"], k, v.size, grid.points.size)
                        )
                tr = Trajectory(ph["set"], grid, grid.points, values, {ph["prefix"] + k for k in ph["states"]})
                phases.append(MissionPhase(tr, float(ph["t0"]), float(ph["duration"]), ph["prefix"]))
        except (KeyError, TypeError) as err:
            raise ValueError("malformed mission trajectory: %s %s" % (type(err).__name__, err)) from None
        return cls(phases)
