"""Thrust (eq 3) and fuel flow (eq 2, last line).

T_max(Ma, h) is a log-polynomial fitted to Bryson's F-4 table (2 x J79, afterburner;
models/data/f4/thrust_bryson1969_raw_klbf.csv, 63 valid cells with 0.2 <= Ma <= 1.8,
h <= 12.19 km): always positive and C-infinity; max error 3.7 %, rms 1.7 kN (ref §3.5).
"""

from .mathops import ops_for
from .parameters import FUEL_COEFF_KG_PER_N_S, THRUST_SCALE

# B[i][j] multiplies Ma^i h_km^j inside exp(); ref §3.5
THRUST_LOGPOLY = (
    (1.18126926e01, -9.03230103e-02, -3.02327193e-04, -2.26119358e-04),
    (-7.22534967e-01, 1.84231904e-02, -4.70556320e-04, 3.11572939e-04),
    (1.79383726e00, -9.24890125e-02, 5.00588103e-03, -3.34334604e-04),
    (-8.71625257e-01, 1.19540325e-01, -9.80030098e-03, 3.51069863e-04),
)


def max_thrust(mach, h, scale=THRUST_SCALE, ops=None):
    """Maximum available thrust T_max(Ma, h) [N] of eq (3); h in m.

    ``scale`` is k_T (1 = Bryson's data; ref §3.5 "thrust realism").
    """
    ops = ops or ops_for(mach, h)
    h_km = h / 1000.0
    exponent = 0.0
    for i, row in enumerate(THRUST_LOGPOLY):
        # Horner in h_km for each power of Ma
        poly_h = row[3]
        for coef in reversed(row[:3]):
            poly_h = poly_h * h_km + coef
        exponent = exponent + poly_h * mach**i
    return scale * ops.exp(exponent)


def thrust(delta, mach, h, scale=THRUST_SCALE, ops=None):
    """Thrust T = delta T_max(Ma, h) [N] (eq 3), delta = throttle in [0, 1]."""
    return delta * max_thrust(mach, h, scale, ops or ops_for(delta, mach, h))


def fuel_flow(thrust_n, fuel_coeff=FUEL_COEFF_KG_PER_N_S):
    """Mass rate m_dot = -c T [kg/s] (eq 2, last line); c in kg/(N s) (ref §3.5)."""
    return -fuel_coeff * thrust_n
