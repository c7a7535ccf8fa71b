"""Eqs (1)-(6) as the reference note specifies them, written again for the re-check (numpy, SI).

This module shares no function or constant with the model (`atmosphere`, `aero`,
`propulsion`, `dynamics`, `vehicle`, `envelope`, `parameters`): every formula and
fit coefficient below is copied from the reference note ``ucav_model.md`` (the
section is given at each one), so that `recheck` re-integrating a plan with it sees
any departure of the model from the specified physics.  Airframe numbers that a
scenario may change (S, c, k_T, C_Y_beta, the eq (6) limits) are read from the
scenario's ``airframe`` table, which is data, not model code.

What the model adds beyond this specification is listed in `model_additions`
and sized along a plan by `recheck` (``RecheckReport.model_terms``).
"""

import numpy as np

STANDARD_GRAVITY = 9.80665  # m/s^2, ISO 80000-3 (ref §6 rounds it to 9.81)

# ref §3.2: ISA troposphere, used up to 12 km
_T0, _LAPSE, _RHO0, _DENSITY_EXP = 288.15, 0.0065, 1.225, 4.25588
_GAMMA_AIR, _R_AIR = 1.4, 287.053

# ref §3.3: smooth fits of Bryson's F-4 table, softplus corner width
_W = 0.05

# ref §3.5: log-polynomial of T_max [N], B[i][j] multiplies Ma^i h_km^j
_B = np.array(
    [
        [1.18126926e01, -9.03230103e-02, -3.02327193e-04, -2.26119358e-04],
        [-7.22534967e-01, 1.84231904e-02, -4.70556320e-04, 3.11572939e-04],
        [1.79383726e00, -9.24890125e-02, 5.00588103e-03, -3.34334604e-04],
        [-8.71625257e-01, 1.19540325e-01, -9.80030098e-03, 3.51069863e-04],
    ]
)


def model_additions(airframe):
    """{term: what the model adds beyond the specification}, for the airframe of a scenario."""
    out = {
        "control_smoothing": "objective term w_s int sum (u_rate / u_rate_max)^2 dt / T_ref (objective.py)",
        "area_box": "x, y bounded to 20 km around the scenario's points (variables.py)",
    }
    if airframe.sideslip == "coordinated":
        out["coordinated_flight"] = "beta = beta_dot = 0 (the spec's beta state is held at zero)"
    else:
        out["sideslip_drag"] = "C_D_beta = eta_Y |C_Y_beta| beta^2 added to C_D (aero.py)"
        out["lateral_load_factor"] = "|(Y - T cos(alpha) sin(beta)) / (m g)| <= n_y,max (envelope.py)"
    return out


def atmosphere(h):
    """(rho [kg/m^3], a [m/s]) at altitude h [m], ref §3.2."""
    temp = _T0 - _LAPSE * h
    return _RHO0 * (temp / _T0) ** _DENSITY_EXP, np.sqrt(_GAMMA_AIR * _R_AIR * temp)


def _sp(x):
    return np.logaddexp(0.0, x)  # ln(1 + e^x), overflow-free


def coefficients(mach):
    """(C_L_alpha [1/rad], C_D0, eta, C_L,max) at Mach ``mach``, ref §3.3."""
    ramp = _W * _sp((mach - 1.15) / _W)
    cla = 3.44 + 1.0 / np.cosh((mach - 1.0) / 0.06) ** 2 - (0.96 / 0.63) * ramp
    cd0 = 0.013 + 0.0144 * (1.0 + np.tanh((mach - 0.98) / 0.06)) - 0.011 * ramp
    eta = 0.54 + 0.15 * (1.0 + np.tanh((mach - 0.90) / 0.06)) + 0.14 * ramp
    cl_max = 0.70 + 0.15 * (1.0 - np.tanh((mach - 0.85) / 0.10))
    return cla, cd0, eta, cl_max


_B_ROWS = tuple(tuple(float(c) for c in row) for row in _B)


def max_thrust(mach, h, k_t):
    """T_max(Ma, h) [N] = k_T exp(sum B_ij Ma^i h_km^j), ref §3.5 (Horner in h_km, then in Ma)."""
    h_km = np.asarray(h) / 1000.0
    expo = 0.0
    for row in reversed(_B_ROWS):
        expo = expo * mach + (((row[3] * h_km + row[2]) * h_km + row[1]) * h_km + row[0])
    return k_t * np.exp(expo)


def forces(z, v, alpha, beta, delta, airframe):
    """Eqs (3)-(5): dict of mach, qbar [Pa], CL, CL_max, lift, drag, side, thrust [N]; SI inputs."""
    rho, a = atmosphere(z)
    mach = v / a
    qbar = 0.5 * rho * v**2
    cla, cd0, eta, cl_max = coefficients(mach)
    qs = qbar * airframe.wing_area_m2
    cl = cla * alpha
    return {
        "mach": mach,
        "qbar": qbar,
        "CL": cl,
        "CL_max": cl_max,
        "lift": qs * cl,
        "drag": qs * (cd0 + eta * cla * alpha**2),
        "side": qs * airframe.side_force_slope_per_rad * beta,
        "thrust": delta * max_thrust(mach, z, airframe.thrust_scale),
    }


def rates(s, u, airframe, wind=(0.0, 0.0, 0.0), wind_rate=(0.0, 0.0, 0.0)):
    """Eqs (1)-(2) (ref §1.2-1.3): d/dt of x, y, z, v, gamma, psi, m, alpha, beta, mu in SI.

    ``s`` maps the state names to SI values (m, m/s, rad, kg), ``u`` the controls
    (alpha_dot, beta_dot, mu_dot [rad/s], delta).  Returns (rates, forces).
    """
    g = STANDARD_GRAVITY
    v, gam, psi, mu, alpha, beta, m = (s[k] for k in ("v", "gamma", "psi", "mu", "alpha", "beta", "m"))
    f = forces(s["z"], v, alpha, beta, u["delta"], airframe)
    lift, drag, side, thrust = f["lift"], f["drag"], f["side"], f["thrust"]
    wx, wy, wz = wind_rate
    sg, cg, sp, cp = np.sin(gam), np.cos(gam), np.sin(psi), np.cos(psi)
    sm, cm, sa, ca, sb, cb = np.sin(mu), np.cos(mu), np.sin(alpha), np.cos(alpha), np.sin(beta), np.cos(beta)
    out = {
        "x": v * cg * cp + wind[0],
        "y": v * cg * sp + wind[1],
        "z": v * sg + wind[2],
        "v": (thrust * ca * cb - drag) / m - g * sg - wx * cg * cp - wy * cg * sp - wz * sg,
        "gamma": (
            (lift * cm - side * sm + thrust * (sa * cm + ca * sb * sm)) / (m * v)
            - g / v * cg
            + (wx * sg * cp + wy * sg * sp - wz * cg) / v
        ),
        "psi": (
            (lift * sm + side * cm + thrust * (sa * sm - ca * sb * cm)) / (m * v * cg) + (wx * sp - wy * cp) / (v * cg)
        ),
        "m": -airframe.fuel_coeff_kg_per_n_s * thrust,
        "alpha": u["alpha_dot"],
        "beta": u["beta_dot"],
        "mu": u["mu_dot"],
    }
    return out, f


def frame_rates(s, u, r):
    """(p_w, q_w, r_w) [rad/s] of the wind frame, ref §1.3 (P = mu_dot - psi_dot sin gamma)."""
    gam, mu = s["gamma"], s["mu"]
    p_w = u["mu_dot"] - r["psi"] * np.sin(gam)
    q_w = r["gamma"] * np.cos(mu) + r["psi"] * np.cos(gam) * np.sin(mu)
    r_w = -r["gamma"] * np.sin(mu) + r["psi"] * np.cos(gam) * np.cos(mu)
    return p_w, q_w, r_w


def envelope(s, u, airframe, wind=(0.0, 0.0, 0.0), wind_rate=(0.0, 0.0, 0.0)):
    """Eq (6) as ref §1.5 corrects it and §3.4 bounds it: {name: (value, lower, upper)}.

    Rates are divided by their limit (bounds -1, 1), as the model states them, so
    the excess reads the same in both; C_L - C_L,max <= 0; n in [n_min, n_max];
    q / q_max <= 1; Ma <= Ma_max.
    """
    a = airframe
    r, f = rates(s, u, a, wind, wind_rate)
    p_w, q_w, _ = frame_rates(s, u, r)
    q_b = u["alpha_dot"] + q_w * np.cos(s["beta"]) + p_w * np.sin(s["beta"])
    n = (f["lift"] + f["thrust"] * np.sin(s["alpha"])) / (s["m"] * STANDARD_GRAVITY)
    return {
        "pitch_rate": (q_b / np.radians(a.pitch_rate_max_deg_s), -1.0, 1.0),
        "roll_rate": (p_w / np.radians(a.roll_rate_max_deg_s), -1.0, 1.0),
        "lift_coefficient": (f["CL"] - f["CL_max"], None, 0.0),
        "load_factor": (n, a.load_factor_min, a.load_factor_max),
        "dynamic_pressure": (f["qbar"] / (1e3 * a.dynamic_pressure_max_kpa), None, 1.0),
        "mach": (f["mach"], None, a.mach_max),
    }
