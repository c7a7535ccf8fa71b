"""ISA troposphere: density and speed of sound for eqs (4)-(5) and the Mach number.

The tropospheric formula is used up to the paper's h_max = 12 km: it errs by
<= 2.8 % in density and <= 1.5 % in speed of sound at 12 km, but stays
C-infinity (a stratosphere branch at 11 km would only be C0) (ref §3.2).
"""

from .mathops import ops_for
from .parameters import G0

SEA_LEVEL_TEMPERATURE_K = 288.15  # ISA
LAPSE_RATE_K_PER_M = 0.0065  # ISA troposphere
SEA_LEVEL_DENSITY_KG_M3 = 1.225  # ISA
GAS_CONSTANT_J_KG_K = 287.053  # dry air
HEAT_RATIO = 1.4
DENSITY_EXPONENT = G0 / (GAS_CONSTANT_J_KG_K * LAPSE_RATE_K_PER_M) - 1.0  # 4.2559


def temperature(h):
    """Air temperature [K] at altitude h [m] (ISA troposphere)."""
    return SEA_LEVEL_TEMPERATURE_K - LAPSE_RATE_K_PER_M * h


def density(h):
    """Air density rho(h) [kg/m^3] of eqs (4)-(5)."""
    return SEA_LEVEL_DENSITY_KG_M3 * (temperature(h) / SEA_LEVEL_TEMPERATURE_K) ** DENSITY_EXPONENT


def speed_of_sound(h, ops=None):
    """Speed of sound a(h) [m/s]."""
    ops = ops or ops_for(h)
    return ops.sqrt(HEAT_RATIO * GAS_CONSTANT_J_KG_K * temperature(h))


def mach(v, h, ops=None):
    """Mach number Ma(h, v) = v / a(h) used by eqs (3) and (6)."""
    ops = ops or ops_for(v, h)
    return v / speed_of_sound(h, ops)


def dynamic_pressure(v, h):
    """Dynamic pressure q = 0.5 rho(h) v^2 [Pa] (eqs 4-6)."""
    return 0.5 * density(h) * v**2
