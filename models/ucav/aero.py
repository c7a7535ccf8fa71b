"""Aerodynamic coefficients and forces of eqs (4)-(5), plus C_L,max of eq (6).

Smooth closed forms fitted to Bryson's F-4 table (models/data/f4/aero_bryson1969.csv,
ref §3.3): dymos' tanh fits, with dymos' linear branch at Ma = 1.15 replaced by a
softplus so that every coefficient is C-infinity.  Fit error against the table:
C_L_alpha within 0.11, C_D0 within 0.001, eta within 0.07 (tests/ucav/test_vehicle.py).
Model:  C_L = C_L_alpha(Ma) alpha,  C_D = C_D0(Ma) + eta(Ma) C_L_alpha(Ma) alpha^2 + C_D_beta,
        Y = q S C_Y_beta beta,  C_D_beta = eta_Y |C_Y_beta| beta^2 (ours, see parameters).
"""

from .mathops import ops_for
from .parameters import SIDE_FORCE_SLOPE_PER_RAD, SIDESLIP_DRAG_FACTOR

SOFTPLUS_WIDTH = 0.05  # w of the softplus corner at Ma = 1.15 (ref §3.3)


def softplus(x, ops=None):
    """sp(x) = ln(1 + e^x), the smooth ramp used by the supersonic branches."""
    ops = ops or ops_for(x)
    return ops.log(1.0 + ops.exp(x))


def _ramp(mach, ops):
    w = SOFTPLUS_WIDTH
    return w * softplus((mach - 1.15) / w, ops)


def lift_slope(mach, ops=None):
    """C_L_alpha(Ma) [1/rad] (Bryson table, ref §3.3)."""
    ops = ops or ops_for(mach)
    return 3.44 + 1.0 / ops.cosh((mach - 1.0) / 0.06) ** 2 - (0.96 / 0.63) * _ramp(mach, ops)


def zero_lift_drag(mach, ops=None):
    """C_D0(Ma) (Bryson table, ref §3.3)."""
    ops = ops or ops_for(mach)
    return 0.013 + 0.0144 * (1.0 + ops.tanh((mach - 0.98) / 0.06)) - 0.011 * _ramp(mach, ops)


def induced_drag_factor(mach, ops=None):
    """eta(Ma), induced-drag factor (Bryson table, ref §3.3)."""
    ops = ops or ops_for(mach)
    return 0.54 + 0.15 * (1.0 + ops.tanh((mach - 0.90) / 0.06)) + 0.14 * _ramp(mach, ops)


def lift_coefficient(alpha, mach, ops=None):
    """C_L(alpha, Ma) = C_L_alpha(Ma) alpha (eq 5)."""
    return lift_slope(mach, ops or ops_for(alpha, mach)) * alpha


def drag_coefficient(alpha, mach, ops=None):
    """C_D(alpha, Ma) = C_D0 + eta C_L_alpha alpha^2 (eq 4)."""
    ops = ops or ops_for(alpha, mach)
    return zero_lift_drag(mach, ops) + induced_drag_factor(mach, ops) * lift_slope(mach, ops) * alpha**2


def sideslip_drag_coefficient(beta, side_force_slope=SIDE_FORCE_SLOPE_PER_RAD, factor=SIDESLIP_DRAG_FACTOR):
    """C_D_beta = eta_Y |C_Y_beta| beta^2, the drag of the side force (not in the paper; see parameters)."""
    return factor * abs(side_force_slope) * beta**2


def max_lift_coefficient(mach, ops=None):
    """C_L,max(Ma) of eq (6): 1.0 subsonic -> 0.70 supersonic.

    Chosen by us (Bryson's model has no stall): 1-g stall speed 71.5 m/s at
    sea level and 15,680 kg, so the paper's v_min = 82 m/s is ~1.15 v_s (ref §3.3).
    The paper's C_L,max(alpha, Ma) cannot depend on alpha (ref §7 item 4).
    """
    ops = ops or ops_for(mach)
    return 0.70 + 0.15 * (1.0 - ops.tanh((mach - 0.85) / 0.10))


def aero_forces(
    qbar,
    alpha,
    beta,
    mach,
    wing_area,
    side_force_slope=SIDE_FORCE_SLOPE_PER_RAD,
    sideslip_drag_factor=SIDESLIP_DRAG_FACTOR,
    ops=None,
):
    """Lift, drag and side force [N] of eqs (4)-(5): (L, D, Y) = q S (C_L, C_D + C_D_beta, C_Y_beta beta)."""
    ops = ops or ops_for(qbar, alpha, beta, mach)
    qs = qbar * wing_area
    c_d = drag_coefficient(alpha, mach, ops) + sideslip_drag_coefficient(beta, side_force_slope, sideslip_drag_factor)
    return qs * lift_coefficient(alpha, mach, ops), qs * c_d, qs * side_force_slope * beta
