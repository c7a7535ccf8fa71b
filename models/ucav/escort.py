"""The planned paths of the aircraft that planned before, as data of a later agent's problem.

Paper section 2 (Figs 1-2): the leader agent plans first and sends its
trajectory; the follower agent plans against it, keeping the space and time
coordination. In the follower's Bolza problem the leader is no longer a
variable: its position is a known function of absolute time, ``Track``, and
the follower's node times ``t_0 + sum_q T_q + T_p tau`` are expressions of the
follower's own phase durations. The separation ``|p_F(t) - p_L(t)| >= R_safe``
and the collision term of eq (8) are written with it.

``Track`` is one Chebyshev series per coordinate over the planner's whole
mission (plus a held course after it), fitted by least squares to the planned
polynomials sampled densely on every phase, and evaluated as
``sum_k c_k cos(k acos(s))``: the exact Chebyshev polynomials, stable at any
degree (the monomial form loses digits past degree 40 -- its coefficients
reach 1e10 -- and the noise in its derivatives kept IPOPT from terminating on
offline case 1's follower; the three-term recurrence would make an expression
tree that reuses every term twice). The fit's domain reaches ``PAD_S`` past
the samples at both ends, so that ``|s| < 1`` at every node and ``acos`` stays
differentiable. The degree is the smallest in ``DEGREES`` whose fit error on
the samples is below ``FIT_TOL_KM``; a plan that no degree fits is refused.
The separation to a track is asked with R_safe (plus the formation's
separation margin, as between the members of a joint problem) plus the track's
fit error, so that it holds to the planned path itself.

Choices (ours): one global polynomial rather than a piecewise one, because the
follower's node times are variables and a piece index cannot be chosen
smoothly. A later agent keeps its own t_f (asking it to arrive at the leader's
was infeasible on offline case 1: the leader alone arrives at 114.7 s, the
follower needs longer); the track goes on past the planner's t_f for
``HOLD_S`` on its final course, and the later agent's node times are bounded to
the time the tracks cover (the model's ``escort_time``). The time
coordination is eq (9)'s cooperative-time term on each agent's releases.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.polynomial import chebyshev as C

from .mathops import ops_for

__all__ = ["Track", "Escort", "FIT_TOL_KM", "DEGREES"]

#: largest fit error accepted for a track [km]: 5 m against R_safe of 0.7-1 km (the model
#: asks R_safe plus the fit error). The planned paths have corners of the controls, so the
#: fit converges slowly (offline case 1's leader: 23, 3.4, 1.2, 0.74 m at degrees 16, 32,
#: 48, 56; case 2's: 3.5 m at 96)
FIT_TOL_KM = 5e-3
#: degrees tried, in order
DEGREES = (16, 24, 32, 40, 48, 56, 64, 80, 96)
#: samples per phase of the planned polynomials for the fit
SAMPLES_PER_PHASE = 400
#: seconds a track continues past its plan's t_f on the final course (ours, as the online
#: plans hold course past the offline end): a later agent may arrive after the first
HOLD_S = 30.0
#: the fit's domain extends this far past the samples [s] (keeps |s| < 1 at the nodes)
PAD_S = 1.0


@dataclass(frozen=True)
class Track:
    """Position (x, y, z) [km] of one aircraft as Chebyshev series of absolute time.

    ``a``, ``b``: the times the samples cover (a later agent's nodes stay inside);
    the series' domain is ``[a - PAD_S, b + PAD_S]``.
    """

    name: str
    a: float
    b: float
    coefficients: tuple  # per coordinate: Chebyshev coefficients c_0 .. c_n
    fit_error_km: float

    @classmethod
    def fit(cls, name, t, xyz, tol_km=FIT_TOL_KM):
        """Least-squares fit of samples ``xyz`` (n x 3, km) at times ``t`` (s)."""
        t, xyz = np.asarray(t, float), np.asarray(xyz, float)
        a, b = float(t.min()), float(t.max())
        lo, hi = a - PAD_S, b + PAD_S
        s = (2.0 * t - lo - hi) / (hi - lo)
        err = np.inf
        for deg in DEGREES:
            coefs = tuple(tuple(float(c) for c in C.chebfit(s, xyz[:, j], deg)) for j in range(3))
            err = float(np.max(np.abs(np.column_stack(cls(name, a, b, coefs, 0.0).position(t)) - xyz)))
            if err <= tol_km:
                return cls(name, a, b, coefs, err)
        raise ValueError(
            f"the planned path of {name!r} over [{a:.1f}, {b:.1f}] s cannot be fitted "
            f"to {tol_km * 1e3:.1f} m by a Chebyshev series of degree <= {DEGREES[-1]} "
            f"(best {err * 1e3:.2f} m)"
        )

    def position(self, t, ops=None):
        """(x, y, z) [km] at time ``t``: a float, a numpy array or a Pyomo expression."""
        ops = ops or ops_for(t)
        lo, hi = self.a - PAD_S, self.b + PAD_S
        theta = ops.acos((2.0 * t - lo - hi) / (hi - lo))
        basis = [1.0] + [ops.cos(k * theta) for k in range(1, max(len(c) for c in self.coefficients))]
        return tuple(sum(c * tk for c, tk in zip(coefs, basis)) for coefs in self.coefficients)


@dataclass(frozen=True)
class Escort:
    """What a later agent's problem takes from the agents before it: their tracks."""

    tracks: tuple

    @property
    def names(self):
        return tuple(tr.name for tr in self.tracks)

    @property
    def window_s(self):
        """(first, last) absolute time every track covers: a later agent's nodes stay inside."""
        return max(tr.a for tr in self.tracks), min(tr.b for tr in self.tracks)

    @classmethod
    def from_missions(cls, missions):
        """From ``{name: pyomo_ucav.MissionTrajectory}`` of the agents that planned before
        (what their plan messages carry)."""
        return cls(tuple(track_of(name, mission) for name, mission in missions.items()))


def track_of(name, mission, hold_s=None):
    """The `Track` of ``name`` from its planned `pyomo_ucav.MissionTrajectory`: the state
    polynomials (eq 26) sampled densely on every phase in real time, then ``hold_s``
    seconds of its final course held (straight on at its final speed, flight-path angle
    and heading)."""
    hold_s = HOLD_S if hold_s is None else hold_s
    t = np.concatenate([np.linspace(ph.t0, ph.t1, SAMPLES_PER_PHASE) for ph in mission.phases])
    xyz = mission.sample([f"{c}[{name}]" for c in ("x", "y", "z")], t)
    if hold_s > 0:
        v, gam, psi = (mission.final(f"{c}[{name}]") for c in ("v", "gamma", "psi"))  # km/s, rad
        direction = np.array([np.cos(gam) * np.cos(psi), np.cos(gam) * np.sin(psi), np.sin(gam)])
        dt = np.linspace(0.0, hold_s, SAMPLES_PER_PHASE)[1:]
        t = np.concatenate([t, mission.t1 + dt])
        xyz = np.vstack([xyz, xyz[-1] + v * dt[:, None] * direction])
    return Track.fit(name, t, xyz)
