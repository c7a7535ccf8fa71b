"""Flight-envelope path constraints of eq (6), as scaled quantities with bounds.

Simple bounds (gamma, mu, alpha, beta, delta, m_min, H_safe, v, control rates)
are variable bounds in the model; this module owns the coupled limits, written
the way ref §1.5 corrects them:

* pitch rate: |alpha_dot + q_w cos(beta) + p_w sin(beta)| <= Q_max
  (the paper's t_1 form is its beta = 0 case);
* roll rate:  |P| = |mu_dot - psi_dot sin(gamma)| <= P_max
  (the paper's "|mu_dot| <= P_max" is a typo);
* lift coefficient: C_L_alpha(Ma) alpha <= C_L,max(Ma);
* load factor: n_min <= (L + T sin(alpha)) / (m g) <= n_max;
* lateral load factor |(Y - T cos(alpha) sin(beta)) / (m g)| <= n_y,max (ours,
  not in the paper: it stops skid turns on the side force, see `parameters`);
* dynamic pressure: 0.5 rho v^2 <= q_max;  Mach: Ma <= Ma_max (validity of the fits).

Each term is scaled to O(1) for IPOPT.
"""

from dataclasses import dataclass

from . import aero, dynamics
from .mathops import ops_for
from .parameters import (
    DYNAMIC_PRESSURE_MAX_PA,
    LATERAL_LOAD_FACTOR_MAX,
    LOAD_FACTOR_MAX,
    LOAD_FACTOR_MIN,
    MACH_MAX,
    PITCH_RATE_MAX_RAD_S,
    ROLL_RATE_MAX_RAD_S,
)


@dataclass(frozen=True)
class EnvelopeLimits:
    """Limits of the coupled eq (6) constraints (values and sources in `parameters`)."""

    load_factor_max: float = LOAD_FACTOR_MAX
    load_factor_min: float = LOAD_FACTOR_MIN
    lateral_load_factor_max: float = LATERAL_LOAD_FACTOR_MAX
    pitch_rate_max: float = PITCH_RATE_MAX_RAD_S  # Q_max [rad/s]
    roll_rate_max: float = ROLL_RATE_MAX_RAD_S  # P_max [rad/s]
    dynamic_pressure_max: float = DYNAMIC_PRESSURE_MAX_PA  # q_max [Pa]
    mach_max: float = MACH_MAX


def envelope_terms(state, control, f, rates, limits=EnvelopeLimits(), g=dynamics.G0, ops=None):
    """Eq (6) coupled constraints as {name: (value, lower, upper)}, all O(1).

    ``state``/``control`` map names to SI values, ``f`` is `vehicle.forces`,
    ``rates`` is `vehicle.state_rates`.  A bound of None means unbounded.
    """
    s = state
    ops = ops or ops_for(s["gamma"], s["mu"], s["alpha"], s["beta"], control["mu_dot"])
    p_w, q_w, _ = dynamics.wind_axes_rates(s["gamma"], s["mu"], rates["gamma"], rates["psi"], control["mu_dot"], ops)
    q_b = dynamics.body_pitch_rate(control["alpha_dot"], s["beta"], p_w, q_w, ops)
    n = dynamics.load_factor(f["lift"], f["thrust"], s["alpha"], s["m"], g, ops)
    n_y = dynamics.lateral_load_factor(f["side"], f["thrust"], s["alpha"], s["beta"], s["m"], g, ops)
    return {
        "pitch_rate": (q_b / limits.pitch_rate_max, -1.0, 1.0),
        "roll_rate": (p_w / limits.roll_rate_max, -1.0, 1.0),
        "lift_coefficient": (f["CL"] - aero.max_lift_coefficient(f["mach"], ops), None, 0.0),
        "load_factor": (n, limits.load_factor_min, limits.load_factor_max),
        "lateral_load_factor": (n_y / limits.lateral_load_factor_max, -1.0, 1.0),
        "dynamic_pressure": (f["qbar"] / limits.dynamic_pressure_max, None, 1.0),
        "mach": (f["mach"], None, limits.mach_max),
    }


ENVELOPE_TERMS = (
    "pitch_rate",
    "roll_rate",
    "lift_coefficient",
    "load_factor",
    "lateral_load_factor",
    "dynamic_pressure",
    "mach",
)
# terms that depend on the controls (through the rates or the thrust); the others on the state only
CONTROL_TERMS = ("pitch_rate", "roll_rate", "load_factor", "lateral_load_factor")
