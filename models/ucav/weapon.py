"""Weapon release: the release condition on the target at a phase boundary (ref §4).

The paper drops a 300 kg semi-active laser-guided missile (Table 2) at 60 s
(case 1) or 67.75/67.95 s (case 2) and gives no release condition; we
require a Hellfire-class launch basket (chosen by us, ref §4):
R_min <= |p - p_T| <= R_max and the target inside a cone of half-angle eta
about the air velocity, written square-free:  v_hat . (p_T - p) >= cos(eta) |p - p_T|.
"""

from .mathops import ops_for


def release_range_sq(p, p_target):
    """Squared distance from the aircraft p = (x, y, z) to the target."""
    return sum((p[k] - p_target[k]) ** 2 for k in range(3))


def release_cone_margin(p, gamma, psi, p_target, cone_half_angle, ops=None):
    """v_hat . (p_T - p) - cos(eta) |p_T - p|: >= 0 when the target is inside the launch cone.

    v_hat = (cos g cos psi, cos g sin psi, sin g) is the air-velocity direction (eq 1).
    """
    ops = ops or ops_for(p, gamma, psi)
    cg = ops.cos(gamma)
    along = (
        cg * ops.cos(psi) * (p_target[0] - p[0])
        + cg * ops.sin(psi) * (p_target[1] - p[1])
        + ops.sin(gamma) * (p_target[2] - p[2])
    )
    return along - ops.cos(cone_half_angle) * ops.sqrt(release_range_sq(p, p_target))
