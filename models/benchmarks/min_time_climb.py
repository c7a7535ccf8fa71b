r"""Minimum time to climb of an F-4 (Bryson, Desai & Hoffman 1969), yapss flat-Earth variant.

.. math::

    \min t_f \quad\text{s.t.}\quad
    \dot h = v \sin\gamma,\qquad
    \dot v = \frac{T\cos\alpha - D}{m} - g \sin\gamma,\qquad
    \dot\gamma = \frac{T\sin\alpha + L}{m v} - \frac{g\cos\gamma}{v},\qquad
    \dot m = -\frac{T}{g I_{sp}},

    L = q S C_{L\alpha}(M)\,\alpha,\quad
    D = q S \bigl(C_{D0}(M) + \eta(M) C_{L\alpha}(M)\,\alpha^2\bigr),

    q = \tfrac12 \rho(h) v^2,\quad M = v / a(h),\quad T = T_{max}(M, h),

with S = 530 ft², I_sp = 1600 s, g = 32.174 ft/s², W_0 = 42000 lbf, and
h: 0 → 65600 ft, v: 424.26 → 968.148 ft/s, γ: 0 → 0, m(0) = W_0/g, t_f ∈ [100, 800] s,
|α| ≤ 45°, |γ| ≤ 40°, 1 ≤ v ≤ 2000 ft/s, 0 ≤ h ≤ 69000 ft (all as yapss).

Reference: **t_f* = 320.45 s** (yapss ``tests/examples/test_minimum_time_to_climb.py``,
rel 5e-5; ``algorithms.md`` §3.2 and §5). PSOPT (spherical gravity) gets 321.1089 s.

Units and scaling of the model (all O(1)–O(100)):

* ``h`` in 1000 ft, ``v`` in 1000 ft/s, ``gamma`` and ``alpha`` in rad,
  ``mass`` = m/m_0 (dimensionless), forces (``thrust``, ``drag``, ``lift``) in units of W_0,
  ``tf`` in seconds, normalised time ``t = time/tf``; the objective is ``tf`` in s.

Tables (read from ``models/data/f4/`` in this repository) and fits. Every
fit is a closed-form expression of :mod:`._interp` (exact identities of cubic splines and
cubic RBFs, with |u| regularised as sqrt(u^2 + delta^2), delta = 1e-4): IPOPT gets exact first
and second derivatives (the functions are C2 like the splines they reproduce), and thrust and
aerodynamics are yapss's interpolants.

* **thrust**: cubic RBF with linear tail through the 77 non-empty entries of
  ``thrust_bryson1969_raw_klbf.csv`` in (M/1.8, h/70 kft), as yapss does. It interpolates the
  data to 3e-12 klbf and differs from scipy's cubic ``RBFInterpolator`` (yapss) by at most
  1.6e-5 klbf on M in [0, 1.8], h in [0, 70] kft. A least-squares bivariate polynomial of total
  degree 6 (28 terms) would miss the data by up to 0.84 klbf (22 % near h = 70 kft), which is
  why it is not used.
* **aerodynamics**: not-a-knot cubic splines of ``aero_bryson1969.csv`` with yapss's shaping:
  double knots 1e-5 apart flatten C_La up to M = 0.84, C_D0 up to M = 0.86, and eta on
  [0, 0.8], [1.0, 1.2], [1.6, 1.8]; eta(0.9) = 0.74 instead of the table's 0.75 (yapss
  ``src/yapss/examples/minimum_time_to_climb.py``, commit 9e9ff45). The double knots are
  merged into single knots with a jump of s'' (see ``SmoothSpline``). Max deviation from those
  splines: 5e-7 (C_La), 1e-8 (C_D0), 2e-7 (eta). The shaping matters: with natural splines through
  the nine raw points t_f is about 322.2 s, with PCHIP about 320.0-320.6 s.
* **atmosphere**: not-a-knot cubic splines of rho(h) and a(h) through the US 1976 table
  ``us1976_gpops2_table_si.csv`` (2 km steps, geometric altitude; GPOPS-II does the same), fits
  exact to 3e-12. Those splines deviate from the 1976 formulas by up to 1.0 % in rho and
  4.9 ft/s in a at the tropopause kink (36 kft); yapss splines the 5-kft PDAS table instead
  (0.45 %, 2.5 ft/s). This is why this model's converged optimum is **320.400 s**
  (-1.6e-4 relative to yapss); the 1976 formulas sampled at 5 kft give about 320.52 s.

IPOPT needs about 20-30 iterations from :func:`initialize` at tol 1e-8.
"""

import csv
import functools
import math
from pathlib import Path
from types import SimpleNamespace

from pyomo.dae import ContinuousSet, DerivativeVar
from pyomo.environ import ConcreteModel, Constraint, Expression, Objective, Param, Var, cos, sin

from ._common import lerp
from ._interp import SmoothRBF, SmoothSpline

__all__ = ["build", "initialize", "fits", "DATA_DIR", "REFERENCE"]

#: the F-4 tables, inside the repository (``models/data/f4``, sources in its README)
DATA_DIR = Path(__file__).resolve().parents[1] / "data" / "f4"

REFERENCE = {
    "objective": 320.45,
    "rtol": 1e-3,
    "source": "yapss tests/examples/test_minimum_time_to_climb.py, t_f = 320.45 s (algorithms.md §3.2, §5)",
    "notes": "this model's own converged optimum is 320.400 s (dae.collocation Radau, "
    "nfe=80/ncp=5 and nfe=160/ncp=3); the -1.6e-4 offset is the atmosphere table "
    "(GPOPS-II 2 km vs yapss PDAS 5 kft)",
    "model_optimum": 320.400,
}

FT = 0.3048  # m per ft
SLUG_FT3 = 515.378818  # kg/m^3 per slug/ft^3
DELTA = 1e-4  # regularisation of |u| in the fits (see _interp)

# yapss's aero shaping: extra knots (1e-5 apart) that pin the slope to ~0, and eta(0.9) = 0.74
_EPS = 1e-5
_AERO_SHAPING = {
    "cla": {0.84 - _EPS: 3.44, 0.84: 3.44},
    "cd0": {0.86 - _EPS: 0.013, 0.86: 0.013},
    "eta": {
        0.8 - _EPS: 0.54,
        0.9: 0.74,
        1.0 + _EPS: 0.79 - _EPS / 10,
        1.2 - _EPS: 0.78 + _EPS / 10,
        1.6 + _EPS: 0.93,
        1.8 - _EPS: 0.93,
    },
}

# boundary conditions and bounds in the model's units (yapss values; vehicle_and_bc.csv)
H0, V0, HF, VF = 0.0, 0.42426, 65.6, 0.968148  # kft, kft/s
H_MAX, V_MIN, V_MAX = 69.0, 0.001, 2.0
GAMMA_MAX, ALPHA_MAX = math.radians(40.0), math.radians(45.0)
TF_BOUNDS, TF_GUESS = (100.0, 800.0), 300.0  # s


def _read_csv(path):
    """Rows of a data CSV whose first line is a ``#`` comment and second line the header."""
    with open(path, newline="") as f:
        lines = [line for line in f if not line.startswith("#")]
    rows = list(csv.reader(lines))
    return rows[0], rows[1:]


@functools.lru_cache(maxsize=None)
def fits(data_dir=None):
    """The tables and their smooth fits, as callables that accept floats or Pyomo expressions.

    Returns a namespace with ``S`` [ft²], ``isp`` [s], ``w0`` [lbf], ``g0`` [ft/s²] and
    ``thrust(M, h)`` [klbf], ``cla(M)``, ``cd0(M)``, ``eta(M)``, ``rho(h)`` [slug/ft³ * 1000],
    ``sound(h)`` [kft/s] with ``h`` in kft; ``raw`` holds the table data.
    """
    root = Path(data_dir) if data_dir is not None else DATA_DIR
    const = {(r[0], r[2]): r[1] for r in _read_csv(root / "vehicle_and_bc.csv")[1]}

    header, rows = _read_csv(root / "thrust_bryson1969_raw_klbf.csv")
    alts = [float(name[2:-2]) / 1000.0 for name in header[1:]]  # 'h_5000ft' -> 5 kft
    pts = [(float(r[0]), h, float(v)) for r in rows for h, v in zip(alts, r[1:]) if v.strip()]
    thrust_rbf = SmoothRBF([(mach / 1.8, h / 70.0) for mach, h, _ in pts], [v for _, _, v in pts], DELTA)

    aero = {}
    _, aero_rows = _read_csv(root / "aero_bryson1969.csv")
    for col, name in enumerate(("cla", "cd0", "eta"), start=1):
        knots = {float(r[0]): float(r[col]) for r in aero_rows}
        knots.update(_AERO_SHAPING[name])
        xs = sorted(knots)
        aero[name] = SmoothSpline(xs, [knots[x] for x in xs], DELTA)

    _, rows = _read_csv(root / "us1976_gpops2_table_si.csv")
    h_kft = [float(r[0]) / FT / 1000.0 for r in rows]
    rho = SmoothSpline(h_kft, [1000.0 * float(r[1]) / SLUG_FT3 for r in rows], DELTA)
    sound = SmoothSpline(h_kft, [float(r[2]) / FT / 1000.0 for r in rows], DELTA)

    return SimpleNamespace(
        S=float(const["wing_area_S", "ft^2"]),
        isp=float(const["specific_impulse_Isp", "s"]),
        w0=float(const["initial_weight", "lbf"]),
        g0=float(const["g0", "ft/s^2"]),
        thrust=lambda mach, h: thrust_rbf(mach / 1.8, h / 70.0),
        rho=rho,
        sound=sound,
        **aero,
        raw={"thrust": pts, "aero": [[float(v) for v in r] for r in aero_rows]},
    )


def _rhs(m, t):
    g = m.g / 1000.0  # kft/s^2
    return {
        "h": m.tf * m.v[t] * sin(m.gamma[t]),
        "v": m.tf * g * ((m.thrust[t] * cos(m.alpha[t]) - m.drag[t]) / m.mass[t] - sin(m.gamma[t])),
        "gamma": m.tf * g / m.v[t] * ((m.thrust[t] * sin(m.alpha[t]) + m.lift[t]) / m.mass[t] - cos(m.gamma[t])),
        "mass": -m.tf * m.thrust[t] / m.isp,
    }


def build(data_dir=None):
    """Undiscretised minimum-time-to-climb model (units: see the module docstring)."""
    f = fits(None if data_dir is None else str(data_dir))
    m = ConcreteModel(name="min_time_climb")
    m.t = ContinuousSet(bounds=(0.0, 1.0))
    m.tf = Var(bounds=TF_BOUNDS, initialize=TF_GUESS)
    m.isp = Param(initialize=f.isp)  # s
    m.g = Param(initialize=f.g0)  # ft/s^2, flat Earth

    m.h = Var(m.t, bounds=(0.0, H_MAX))
    m.v = Var(m.t, bounds=(V_MIN, V_MAX))
    m.gamma = Var(m.t, bounds=(-GAMMA_MAX, GAMMA_MAX))
    m.mass = Var(m.t, bounds=(10.0 * f.g0 / f.w0, 45000.0 / f.w0))  # 10 slug .. 45000 lb
    m.alpha = Var(m.t, bounds=(-ALPHA_MAX, ALPHA_MAX))
    for name in ("h", "v", "gamma", "mass"):
        m.add_component("d%sdt" % name, DerivativeVar(getattr(m, name), wrt=m.t))

    # aerodynamics and propulsion, shared by the ODEs (forces in units of W0)
    m.mach = Expression(m.t, rule=lambda m, t: m.v[t] / f.sound(m.h[t]))
    m.qs = Expression(m.t, rule=lambda m, t: 0.5e3 * f.rho(m.h[t]) * m.v[t] ** 2 * f.S / f.w0)
    m.cla = Expression(m.t, rule=lambda m, t: f.cla(m.mach[t]))
    m.lift = Expression(m.t, rule=lambda m, t: m.qs[t] * m.cla[t] * m.alpha[t])
    m.drag = Expression(
        m.t, rule=lambda m, t: m.qs[t] * (f.cd0(m.mach[t]) + f.eta(m.mach[t]) * m.cla[t] * m.alpha[t] ** 2)
    )
    m.thrust = Expression(m.t, rule=lambda m, t: 1000.0 * f.thrust(m.mach[t], m.h[t]) / f.w0)

    m.ode_h = Constraint(m.t, rule=lambda m, t: m.dhdt[t] == _rhs(m, t)["h"])
    m.ode_v = Constraint(m.t, rule=lambda m, t: m.dvdt[t] == _rhs(m, t)["v"])
    m.ode_gamma = Constraint(m.t, rule=lambda m, t: m.dgammadt[t] == _rhs(m, t)["gamma"])
    m.ode_mass = Constraint(m.t, rule=lambda m, t: m.dmassdt[t] == _rhs(m, t)["mass"])

    m.h[0].fix(H0)
    m.v[0].fix(V0)
    m.gamma[0].fix(0.0)
    m.mass[0].fix(1.0)
    m.h_final = Constraint(expr=m.h[1] == HF)
    m.v_final = Constraint(expr=m.v[1] == VF)
    m.gamma_final = Constraint(expr=m.gamma[1] == 0.0)

    m.obj = Objective(expr=m.tf)
    return m


def initialize(m, derivatives=True):
    """yapss's guess: h and v linear between the boundary values, gamma = alpha = 0, mass = 1.

    The derivatives get the slopes of that guess (evaluating the ODE right-hand sides
    in Python would take seconds for the RBF thrust).

    ``derivatives``: also the derivative variables' start values (those slopes); a solve that eliminates them (``pyomo_ucav.solve`` with cyipopt, the default) never
    reads them, so it may pass False.
    """
    slopes = {"h": HF - H0, "v": VF - V0, "gamma": 0.0, "mass": 0.0}
    for t in m.t:
        m.h[t].set_value(lerp(H0, HF, t))
        m.v[t].set_value(lerp(V0, VF, t))
        m.gamma[t].set_value(0.0)
        m.mass[t].set_value(1.0)
        m.alpha[t].set_value(0.0)
        for name, slope in slopes.items() if derivatives else ():
            dvar = getattr(m, "d%sdt" % name)
            if t in dvar:
                dvar[t].set_value(slope)
    m.tf.set_value(TF_GUESS)
