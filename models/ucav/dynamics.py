"""Point-mass kinematics (eq 1), dynamics (eq 2) and the rates that eq (6) limits.

Frame conventions (ref §0): x = North, y = East, z = altitude (up); psi is the
azimuth of the air-relative velocity from +x towards +y; gamma > 0 climbing;
mu > 0 right wing down.  Wind W = (W_x, W_y, W_z) is given in (N, E, Up) and
W_dot is its material derivative along the trajectory.  All inputs SI / rad.
Eqs (1)-(2) were checked against m dV/dt = F (vectors) in ref §1.3 and in
tests/ucav/test_dynamics.py.
"""

from .mathops import ops_for
from .parameters import G0

ZERO3 = (0.0, 0.0, 0.0)


def kinematics(v, gamma, psi, wind=ZERO3, ops=None):
    """Ground-velocity components (x_dot, y_dot, z_dot) [m/s], eq (1)."""
    ops = ops or ops_for(v, gamma, psi, wind)
    cg = ops.cos(gamma)
    return (v * cg * ops.cos(psi) + wind[0], v * cg * ops.sin(psi) + wind[1], v * ops.sin(gamma) + wind[2])


def flight_path_rates(v, gamma, psi, mu, alpha, beta, mass, lift, drag, side, thrust, wind_rate=ZERO3, g=G0, ops=None):
    """(v_dot, gamma_dot, psi_dot) of eq (2) [m/s^2, rad/s, rad/s].

    The mu_dot line of eq (2) is the identity mu_dot = P + psi_dot sin(gamma)
    (ref §1.3); mu_dot is a control here, so it only defines the roll rate P
    (see `wind_axes_rates`).
    """
    ops = ops or ops_for(v, gamma, psi, mu, alpha, beta, mass, lift, drag, side, thrust, wind_rate)
    wx, wy, wz = wind_rate
    sg, cg = ops.sin(gamma), ops.cos(gamma)
    sp, cp = ops.sin(psi), ops.cos(psi)
    sm, cm = ops.sin(mu), ops.cos(mu)
    sa, ca = ops.sin(alpha), ops.cos(alpha)
    sb, cb = ops.sin(beta), ops.cos(beta)
    v_dot = (thrust * ca * cb - drag) / mass - g * sg - wx * cg * cp - wy * cg * sp - wz * sg
    gamma_dot = (
        (lift * cm - side * sm + (sa * cm + ca * sb * sm) * thrust) / (mass * v)
        - g / v * cg
        + (wx * sg * cp + wy * sg * sp - wz * cg) / v
    )
    psi_dot = (lift * sm + side * cm + (sa * sm - ca * sb * cm) * thrust) / (mass * v * cg) + (wx * sp - wy * cp) / (
        v * cg
    )
    return v_dot, gamma_dot, psi_dot


def wind_axes_rates(gamma, mu, gamma_dot, psi_dot, mu_dot, ops=None):
    """Angular velocity of the wind (velocity) frame in wind axes (P, q_w, r_w) [rad/s].

    P = mu_dot - psi_dot sin(gamma) is the paper's "projection of the rotation
    angular velocity on the air-flow axis" (eq 2, mu_dot line); q_w and r_w are
    the frame rates eq (7) needs (ref §1.3-1.4, verified against the DCM derivative).
    """
    ops = ops or ops_for(gamma, mu, gamma_dot, psi_dot, mu_dot)
    sm, cm, cg = ops.sin(mu), ops.cos(mu), ops.cos(gamma)
    p_w = mu_dot - psi_dot * ops.sin(gamma)
    q_w = gamma_dot * cm + psi_dot * cg * sm
    r_w = -gamma_dot * sm + psi_dot * cg * cm
    return p_w, q_w, r_w


def body_pitch_rate(alpha_dot, beta, p_w, q_w, ops=None):
    """Body pitch rate q_b = alpha_dot + q_w cos(beta) + p_w sin(beta) [rad/s], eq (6).

    The paper's t_1 + psi_dot cos(gamma) sin(mu) = alpha_dot + q_w is the
    beta = 0 case of this exact expression (ref §1.5).
    """
    ops = ops or ops_for(alpha_dot, beta, p_w, q_w)
    return alpha_dot + q_w * ops.cos(beta) + p_w * ops.sin(beta)


def load_factor(lift, thrust, alpha, mass, g=G0, ops=None):
    """Normal load factor n = (L + T sin(alpha)) / (m g), eq (6) "n_u" (ref §1.5)."""
    ops = ops or ops_for(lift, thrust, alpha, mass)
    return (lift + thrust * ops.sin(alpha)) / (mass * g)


def lateral_load_factor(side, thrust, alpha, beta, mass, g=G0, ops=None):
    """Lateral load factor n_y = (Y - T cos(alpha) sin(beta)) / (m g) along the wind y axis.

    Not in the paper; limited in `envelope` (see parameters.LATERAL_LOAD_FACTOR_MAX).
    """
    ops = ops or ops_for(side, thrust, alpha, beta, mass)
    return (side - thrust * ops.cos(alpha) * ops.sin(beta)) / (mass * g)
