"""Names, model units and bounds of the states and controls (paper §5.1, Table 2).

The NLP works in scaled units (km, km/s, tonnes, rad, rad/s) so that every
variable is O(0.1-10); the physics functions work in SI.  ``SI[name]`` converts:
SI value = model value * SI[name].
"""

import math

from .vehicle import CONTROLS, STATES

SI = {"x": 1e3, "y": 1e3, "z": 1e3, "v": 1e3, "m": 1e3}  # others: 1
UNITS = {
    "x": "km",
    "y": "km",
    "z": "km",
    "v": "km/s",
    "gamma": "rad",
    "psi": "rad",
    "m": "t",
    "alpha": "rad",
    "beta": "rad",
    "mu": "rad",
    "alpha_dot": "rad/s",
    "beta_dot": "rad/s",
    "mu_dot": "rad/s",
    "delta": "-",
}
LABELS = {
    "x": "x (North)",
    "y": "y (East)",
    "z": "altitude z",
    "v": "airspeed v",
    "gamma": "flight-path angle gamma",
    "psi": "heading psi",
    "m": "mass m",
    "alpha": "angle of attack alpha",
    "beta": "sideslip beta",
    "mu": "bank mu",
    "alpha_dot": "alpha rate",
    "beta_dot": "beta rate",
    "mu_dot": "mu rate",
    "delta": "throttle delta",
}


def si_scale(name):
    """Factor from model units to SI for a state or control name."""
    return SI.get(name, 1.0)


AREA_MARGIN_KM = 20.0  # x, y box around every scenario point; only keeps IPOPT's iterates finite


def bounds(scenario):
    """{name: (lower, upper)} in model units (paper Table 2, eq 6) for ``scenario``.

    x and y get a box AREA_MARGIN_KM around every start, withdrawal, target and
    threat point (not in the paper: it keeps IPOPT out of far-away regions);
    the mass is capped at the largest initial mass (fuel only burns); in
    coordinated flight (``airframe.sideslip``) beta and beta_dot are held at 0.
    """
    a, r = scenario.airframe, math.radians
    pts = (
        [(v.start.x_km, v.start.y_km) for v in scenario.vehicles]
        + [(v.withdrawal.x_km, v.withdrawal.y_km) for v in scenario.vehicles]
        + [tuple(t.position_km[:2]) for t in scenario.targets]
        + [tuple(t.position_km) for t in scenario.threats]
    )
    xs, ys = [p[0] for p in pts], [p[1] for p in pts]
    beta_max = 0.0 if a.sideslip == "coordinated" else r(a.beta_max_deg)
    beta_rate_max = 0.0 if a.sideslip == "coordinated" else r(a.beta_rate_max_deg_s)
    return {
        "x": (min(xs) - AREA_MARGIN_KM, max(xs) + AREA_MARGIN_KM),
        "y": (min(ys) - AREA_MARGIN_KM, max(ys) + AREA_MARGIN_KM),
        "z": (a.safe_altitude_km, a.altitude_max_km),  # H_safe <= z <= h_max
        "v": (a.speed_min_m_s / 1e3, a.speed_max_m_s / 1e3),
        "gamma": (-r(a.gamma_max_deg), r(a.gamma_max_deg)),
        "psi": (-r(a.psi_max_deg), r(a.psi_max_deg)),
        "m": (a.mass_min_kg / 1e3, max(v.start.m_kg for v in scenario.vehicles) / 1e3),  # m >= m_min
        "alpha": (r(a.alpha_min_deg), r(a.alpha_max_deg)),
        "beta": (-beta_max, beta_max),
        "mu": (-r(a.mu_max_deg), r(a.mu_max_deg)),
        "alpha_dot": (-r(a.alpha_rate_max_deg_s), r(a.alpha_rate_max_deg_s)),
        "beta_dot": (-beta_rate_max, beta_rate_max),
        "mu_dot": (-r(a.mu_rate_max_deg_s), r(a.mu_rate_max_deg_s)),
        "delta": (0.0, 1.0),
    }


__all__ = ["STATES", "CONTROLS", "SI", "UNITS", "LABELS", "si_scale", "bounds"]
