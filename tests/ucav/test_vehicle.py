"""Vehicle closed forms (eqs 3-5): fits against the F-4 data, atmosphere, one code for numpy and Pyomo."""

import csv
import math

import numpy as np
import pyomo.environ as pyo
import pytest

from models.benchmarks.min_time_climb import DATA_DIR
from models.ucav import aero, atmosphere, propulsion, vehicle
from models.ucav.mathops import NUMPY, PYOMO, ops_for

DATA = DATA_DIR  # the F-4 tables in the repository


def _rows(name):
    with open(DATA / name) as fh:
        return [r for r in csv.reader(fh) if r and not r[0].startswith("#")]


def test_aero_fits_match_bryson_table_within_ref_errors():
    # ucav_model.md §3.3: C_L_alpha within 0.11, C_D0 within 0.001, eta within 0.07
    rows = np.array(_rows("aero_bryson1969.csv")[1:], float)
    mach = rows[:, 0]
    assert np.max(np.abs(aero.lift_slope(mach) - rows[:, 1])) < 0.11
    assert np.max(np.abs(aero.zero_lift_drag(mach) - rows[:, 2])) < 0.0011
    assert np.max(np.abs(aero.induced_drag_factor(mach) - rows[:, 3])) < 0.07


def test_thrust_fit_matches_bryson_table_within_ref_errors():
    # ucav_model.md §3.5: max relative error 3.7 %, max absolute 5.9 kN over the valid cells
    rows = _rows("thrust_bryson1969_raw_klbf.csv")
    alts = [float(h[2:-2]) * 0.3048 for h in rows[0][1:]]
    rel, absolute = [], []
    for r in rows[1:]:
        mach = float(r[0])
        for h, cell in zip(alts, r[1:]):
            if cell and 0.2 <= mach <= 1.8 and h <= 12200.0:
                table = float(cell) * 4448.222
                fit = float(propulsion.max_thrust(mach, h))
                rel.append(abs(fit - table) / table)
                absolute.append(abs(fit - table))
    assert len(rel) >= 60
    assert max(rel) < 0.037 and max(absolute) < 5.9e3


def test_isa_sea_level_and_tropopause_values():
    assert atmosphere.density(0.0) == pytest.approx(1.225)
    assert atmosphere.speed_of_sound(0.0) == pytest.approx(340.29, abs=0.01)
    # 11 km ISA: rho = 0.3639 kg/m^3, a = 295.07 m/s
    assert atmosphere.density(11000.0) == pytest.approx(0.3639, rel=2e-3)
    assert atmosphere.speed_of_sound(11000.0) == pytest.approx(295.07, abs=0.05)


def test_stall_speed_of_max_lift_coefficient_is_ref_value():
    # ucav_model.md §3.3: 1-g stall speed 71.5 m/s at sea level and 15,680 kg
    v = 71.5
    cl_max = float(aero.max_lift_coefficient(atmosphere.mach(v, 0.0)))
    lift = atmosphere.dynamic_pressure(v, 0.0) * 49.24 * cl_max
    assert lift == pytest.approx(15680 * 9.80665, rel=0.01)


def test_ops_dispatch():
    m = pyo.ConcreteModel()
    m.v = pyo.Var()
    assert ops_for(1.0, np.ones(2)) is NUMPY
    assert ops_for(1.0, m.v) is PYOMO
    assert ops_for((0.0, m.v)) is PYOMO


def test_same_code_evaluates_numpy_arrays_and_pyomo_expressions():
    rng = np.random.default_rng(1)
    state = {
        "x": 0.0,
        "y": 0.0,
        "z": 3000.0,
        "v": 280.0,
        "gamma": 0.1,
        "psi": 0.4,
        "m": 15000.0,
        "alpha": 0.05,
        "beta": 0.02,
        "mu": 0.3,
    }
    control = {"alpha_dot": 0.01, "beta_dot": -0.01, "mu_dot": 0.05, "delta": 0.8}
    m = pyo.ConcreteModel()
    m.s = pyo.Var(list(state), initialize=state)
    m.u = pyo.Var(list(control), initialize=control)
    ps = {k: m.s[k] for k in state}
    pu = {k: m.u[k] for k in control}
    f_num = vehicle.forces(state, control["delta"])
    f_pyo = vehicle.forces(ps, pu["delta"])
    r_num = vehicle.state_rates(state, control, f_num)
    r_pyo = vehicle.state_rates(ps, pu, f_pyo)
    for k in ("lift", "drag", "side", "thrust", "mach"):
        assert pyo.value(f_pyo[k]) == pytest.approx(float(f_num[k]), rel=1e-12)
    for k in r_num:
        assert pyo.value(r_pyo[k]) == pytest.approx(float(r_num[k]), rel=1e-12, abs=1e-15)
    # vectorised numpy call
    arr = {k: np.full(5, v) + 0.0 * rng.random(5) for k, v in state.items()}
    assert vehicle.forces(arr, np.full(5, 0.8))["lift"].shape == (5,)


def test_fuel_coefficient_is_the_corrected_value():
    # ucav_model.md §3.5: 1/(9.8 * 1600 s) = 6.3776e-5 kg/(N s); the paper prints 6.377e-6
    assert propulsion.fuel_flow(1.0) == pytest.approx(-1.0 / (9.8 * 1600.0), rel=1e-3)
    assert math.isclose(propulsion.fuel_flow(1.0, 6.377e-6), -6.377e-6)
