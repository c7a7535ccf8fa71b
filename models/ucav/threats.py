"""Threat zones and the joint air-defence probability of eqs (10)-(11).

The paper models each radar and SAM as a ground hemisphere (Figs 7, 11) and
delegates parameters to its ref [21], which could not be found; every model
and value here is therefore chosen by us (ref §2, values in `parameters`):

* hemisphere constraint (x-x_i)^2 + (y-y_i)^2 + z^2 >= (R_zone + dR)^2;
* radar detection P_R = 1 / (1 + (R/R50)^(4 c1)), Kabamba-type (ref §2.2);
* SAM kill P_K = p_max 1/2 [1 - tanh((R - R_zone)/w_K)] / (1 + (v/v_K)^2):
  depends on distance and speed as paper Definition 2 asks (ref §2.3).

Distances in the functions below are in any consistent unit (the model uses km).
"""

from dataclasses import dataclass

from .mathops import ops_for
from .parameters import RADAR_EXPONENT_C1, SAM_P_MAX, SAM_SPEED_M_S, SAM_WIDTH_M


@dataclass(frozen=True)
class ThreatSite:
    """One threat on the ground: position (x, y) and its type's parameters, SI units."""

    name: str
    kind: str  # "radar" or "sam"
    x: float  # [m]
    y: float  # [m]
    zone_radius: float  # R_zone [m]
    r50: float | None = None  # radar range of 50 % detection [m]
    exponent: float = RADAR_EXPONENT_C1  # radar c1
    p_max: float = SAM_P_MAX
    width: float = SAM_WIDTH_M  # SAM w_K [m]
    speed_scale: float = SAM_SPEED_M_S  # SAM v_K [m/s]


def distance_sq(site, x, y, z):
    """Squared slant range from the emitter (on the ground, z = 0) to (x, y, z)."""
    return (x - site.x) ** 2 + (y - site.y) ** 2 + z**2


def zone_clearance_ratio(site, x, y, z, margin):
    """Squared distance over squared (R_zone + margin): >= 1 outside the hemisphere (ref §2.4)."""
    return distance_sq(site, x, y, z) / (site.zone_radius + margin) ** 2


def radar_detection(site, d_sq):
    """Radar detection probability P_R(R), R^2 = d_sq (ref §2.2, eq 10 subsystem)."""
    return 1.0 / (1.0 + (d_sq / site.r50**2) ** (2.0 * site.exponent))


def sam_kill(site, d_sq, v, ops=None):
    """SAM kill probability P_K(R, v) (ref §2.3, eq 10 subsystem); v [m/s]."""
    ops = ops or ops_for(d_sq, v)
    r = ops.sqrt(d_sq)
    return (
        site.p_max * 0.5 * (1.0 - ops.tanh((r - site.zone_radius) / site.width)) / (1.0 + (v / site.speed_scale) ** 2)
    )


def site_probability(site, x, y, z, v, ops=None):
    """Detection/kill probability |P_di| of one threat at (x, y, z) flying at v."""
    d_sq = distance_sq(site, x, y, z)
    if site.kind == "radar":
        return radar_detection(site, d_sq)
    return sam_kill(site, d_sq, v, ops or ops_for(x, y, z, v))


def joint_probability(sites, x, y, z, v, ops=None):
    """Joint air-defence probability |P_d| = 1 - prod_i (1 - |P_di|), eq (10)."""
    ops = ops or ops_for(x, y, z, v)
    miss = 1.0
    for site in sites:
        miss = miss * (1.0 - site_probability(site, x, y, z, v, ops))
    return 1.0 - miss
