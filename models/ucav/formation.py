"""Formation geometry: pairwise separation and the relative motion model, eq (7).

Eq (7) describes r_d = (x_d, y_d, z_d), the leader relative to the follower
("W" = wingman) in the follower's *wind* frame (x along its air velocity,
y right, z DOWN), ref §1.4.  Relative position is an algebraic output of the
solved states (`relative_position`); `relative_motion_rates` is the eq (7)
right-hand side, and `recheck.open_loop_phase` integrates it to show it
agrees with the rotated position difference.  The paper's frame rates omit the
thrust and wind terms (ref §1.4 item 3); `paper_frame_rates` gives them for
comparison, `dynamics.wind_axes_rates` gives the exact ones.
"""

from itertools import combinations

from .mathops import ops_for
from .parameters import G0


def member_pairs(names):
    """Every unordered pair of formation members (separation and collision run over these)."""
    return list(combinations(names, 2))


def separation_sq(pa, pb):
    """Squared distance between two members, pa/pb = (x, y, z)."""
    return (pa[0] - pb[0]) ** 2 + (pa[1] - pb[1]) ** 2 + (pa[2] - pb[2]) ** 2


def relative_position(p_leader, p_follower, gamma_w, psi_w, mu_w, ops=None):
    """(x_d, y_d, z_d): leader minus follower, rotated into the follower's wind frame.

    Direct formula of ref §1.4: C_{W<-NED}(gamma, psi, mu) applied to the
    difference in paper axes (N, E, Up); gamma = psi = mu = 0 gives (dN, dE, -dU).
    """
    ops = ops or ops_for(gamma_w, psi_w, mu_w, p_leader, p_follower)
    dn, de, du = (p_leader[k] - p_follower[k] for k in range(3))
    sg, cg, sp, cp = ops.sin(gamma_w), ops.cos(gamma_w), ops.sin(psi_w), ops.cos(psi_w)
    sm, cm = ops.sin(mu_w), ops.cos(mu_w)
    x_d = cg * cp * dn + cg * sp * de + sg * du
    y_d = (sm * sg * cp - cm * sp) * dn + (cm * cp + sm * sg * sp) * de - sm * cg * du
    z_d = (cm * sg * cp + sm * sp) * dn + (cm * sg * sp - sm * cp) * de - cm * cg * du
    return x_d, y_d, z_d


def relative_motion_rates(
    r_d,
    v_leader,
    gamma_leader,
    psi_leader,
    v_follower,
    gamma_follower,
    psi_follower,
    mu_follower,
    p_w,
    q_w,
    r_w,
    ops=None,
):
    """Right-hand side (x_d_dot, y_d_dot, z_d_dot) of eq (7).

    Eq (7) is r_d_dot = V_L - V_W - omega_W x r_d in the follower's wind frame,
    with omega_W = (P_W, q_W, r_W) (ref §1.4).  Pass the exact rates of
    `dynamics.wind_axes_rates` or the paper's literal ones (`paper_frame_rates`).
    Uniform wind cancels; airspeeds are used.
    """
    ops = ops or ops_for(*r_d, v_leader, gamma_leader, psi_leader, gamma_follower, mu_follower)
    x_d, y_d, z_d = r_d
    sgw, cgw, sgl, cgl = (
        ops.sin(gamma_follower),
        ops.cos(gamma_follower),
        ops.sin(gamma_leader),
        ops.cos(gamma_leader),
    )
    smw, cmw = ops.sin(mu_follower), ops.cos(mu_follower)
    spe, cpe = ops.sin(psi_leader - psi_follower), ops.cos(psi_leader - psi_follower)
    vl = v_leader
    xd_dot = r_w * y_d - q_w * z_d - v_follower + vl * (sgw * sgl + cgw * cgl * cpe)
    yd_dot = p_w * z_d - r_w * x_d + vl * (smw * sgw * cgl * cpe + cmw * cgl * spe - smw * cgw * sgl)
    zd_dot = q_w * x_d - p_w * y_d + vl * (cmw * sgw * cgl * cpe - smw * cgl * spe - cmw * cgw * sgl)
    return xd_dot, yd_dot, zd_dot


def paper_frame_rates(v_follower, gamma_follower, mu_follower, mass, lift, side, g=G0, ops=None):
    """The frame rates (q_W, r_W) exactly as printed in eq (7) (no thrust, no wind terms).

    q_W = L/(M V) - (g/V) cos(gamma) cos(mu),  r_W = (g/V) cos(gamma) sin(mu) + Y/(M V).
    """
    ops = ops or ops_for(v_follower, gamma_follower, mu_follower, mass, lift, side)
    cg = ops.cos(gamma_follower)
    q_w = lift / (mass * v_follower) - g / v_follower * cg * ops.cos(mu_follower)
    r_w = g / v_follower * cg * ops.sin(mu_follower) + side / (mass * v_follower)
    return q_w, r_w
