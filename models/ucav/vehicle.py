"""One UCAV as a point mass: forces (eqs 3-5) and state rates (eqs 1-2), in SI.

`forces` and `state_rates` are the single implementation used by the Pyomo
model (with Pyomo expressions) and by the independent re-check, plots and
tests (with numpy arrays).  State names follow paper §5.1:
X = [x y z v gamma psi m alpha beta mu], U = [alpha_dot beta_dot mu_dot delta].
"""

from dataclasses import dataclass

from . import aero, atmosphere, dynamics, propulsion
from .mathops import ops_for
from .parameters import (
    FUEL_COEFF_KG_PER_N_S,
    G0,
    SIDE_FORCE_SLOPE_PER_RAD,
    SIDESLIP_DRAG_FACTOR,
    THRUST_SCALE,
    WING_AREA_M2,
)

STATES = ("x", "y", "z", "v", "gamma", "psi", "m", "alpha", "beta", "mu")
CONTROLS = ("alpha_dot", "beta_dot", "mu_dot", "delta")


@dataclass(frozen=True)
class VehicleParams:
    """Airframe constants the equations of motion need (paper Table 2, ref §6)."""

    wing_area: float = WING_AREA_M2  # S [m^2]
    fuel_coeff: float = FUEL_COEFF_KG_PER_N_S  # c [kg/(N s)]
    thrust_scale: float = THRUST_SCALE  # k_T [-]
    side_force_slope: float = SIDE_FORCE_SLOPE_PER_RAD  # C_Y_beta [1/rad]
    sideslip_drag_factor: float = SIDESLIP_DRAG_FACTOR  # eta_Y [-]
    g: float = G0  # [m/s^2]


def forces(state, delta, params=VehicleParams(), ops=None, mach=None, qbar=None):
    """Atmosphere, Mach number and forces at one state, eqs (3)-(5).

    ``state`` maps the names of `STATES` to SI values (only z, v, alpha, beta
    are read).  ``mach``/``qbar`` may be passed in when already computed (the
    Pyomo model holds them as named Expressions).  Returns a dict with rho,
    mach, qbar [Pa], CL, lift, drag, side, thrust_max, thrust [N].
    """
    h, v, alpha, beta = state["z"], state["v"], state["alpha"], state["beta"]
    ops = ops or ops_for(h, v, alpha, beta, delta)
    mach = atmosphere.mach(v, h, ops) if mach is None else mach
    qbar = atmosphere.dynamic_pressure(v, h) if qbar is None else qbar
    lift, drag, side = aero.aero_forces(
        qbar, alpha, beta, mach, params.wing_area, params.side_force_slope, params.sideslip_drag_factor, ops
    )
    t_max = propulsion.max_thrust(mach, h, params.thrust_scale, ops)
    return {
        "rho": atmosphere.density(h),
        "mach": mach,
        "qbar": qbar,
        "CL": aero.lift_coefficient(alpha, mach, ops),
        "lift": lift,
        "drag": drag,
        "side": side,
        "thrust_max": t_max,
        "thrust": delta * t_max,
    }


def state_rates(state, control, f, params=VehicleParams(), wind=dynamics.ZERO3, wind_rate=dynamics.ZERO3, ops=None):
    """Time derivatives of every state [SI/s], eqs (1)-(2).

    ``f`` is the dict returned by `forces` (pass it in so that a Pyomo model can
    hold the forces as named Expressions).  alpha, beta, mu are driven by their
    rate controls (paper §5.1).
    """
    s = state
    ops = ops or ops_for(*(s[k] for k in STATES), *(control[k] for k in CONTROLS))
    x_dot, y_dot, z_dot = dynamics.kinematics(s["v"], s["gamma"], s["psi"], wind, ops)
    v_dot, gamma_dot, psi_dot = dynamics.flight_path_rates(
        s["v"],
        s["gamma"],
        s["psi"],
        s["mu"],
        s["alpha"],
        s["beta"],
        s["m"],
        f["lift"],
        f["drag"],
        f["side"],
        f["thrust"],
        wind_rate,
        params.g,
        ops,
    )
    return {
        "x": x_dot,
        "y": y_dot,
        "z": z_dot,
        "v": v_dot,
        "gamma": gamma_dot,
        "psi": psi_dot,
        "m": propulsion.fuel_flow(f["thrust"], params.fuel_coeff),
        "alpha": control["alpha_dot"],
        "beta": control["beta_dot"],
        "mu": control["mu_dot"],
    }
