"""The smooth interpolants of ``models.benchmarks._interp`` and the F-4 tables they fit."""

import csv
import math

import numpy as np
import pyomo.environ as pyo
import pytest
from scipy.interpolate import CubicSpline, RBFInterpolator

from models.benchmarks import min_time_climb
from models.benchmarks._interp import SmoothRBF, SmoothSpline

FT = 0.3048


def test_smooth_spline_reproduces_cubic_spline():
    rng = np.random.default_rng(0)
    x = np.sort(rng.uniform(0.0, 2.0, 12))
    y = rng.normal(size=12)
    s = SmoothSpline(x, y, delta=1e-7)
    grid = np.linspace(x[0] - 0.1, x[-1] + 0.1, 4001)  # includes extrapolation
    np.testing.assert_allclose(s(grid), CubicSpline(x, y)(grid), atol=1e-9)


def test_smooth_spline_merges_double_knots():
    eps = 1e-5
    x = [0.0, 0.4, 0.8, 0.84 - eps, 0.84, 0.9, 1.0, 1.2, 1.8]
    y = [3.44, 3.44, 3.44, 3.44, 3.44, 3.58, 4.44, 3.44, 2.44]
    s = SmoothSpline(x, y, delta=1e-7)
    assert len(s.terms) == len(x) - 3  # one knot less
    assert max(abs(c) for _, a, b in s.terms for c in (a, b)) < 1e3
    grid = np.linspace(0.0, 1.8, 18001)
    np.testing.assert_allclose(s(grid), CubicSpline(x, y)(grid), atol=1e-7)


def test_smooth_rbf_interpolates_and_matches_scipy():
    rng = np.random.default_rng(1)
    nodes = rng.uniform(size=(30, 2))
    vals = np.sin(3 * nodes[:, 0]) + nodes[:, 1] ** 2
    f = SmoothRBF(nodes, vals, delta=1e-6)
    np.testing.assert_allclose(f(nodes[:, 0], nodes[:, 1]), vals, atol=1e-10)
    q = rng.uniform(size=(200, 2))
    ref = RBFInterpolator(nodes, vals, kernel="cubic")(q)
    np.testing.assert_allclose(f(q[:, 0], q[:, 1]), ref, atol=1e-8)


def test_interpolants_build_pyomo_expressions():
    s = SmoothSpline([0.0, 1.0, 2.0, 3.0], [0.0, 1.0, 0.0, 2.0])
    f = SmoothRBF([[0.0, 0.0], [1.0, 0.0], [0.0, 1.0], [1.0, 1.0]], [1.0, 2.0, 3.0, 5.0])
    m = pyo.ConcreteModel()
    m.x = pyo.Var(initialize=1.3)
    m.y = pyo.Var(initialize=0.4)
    assert pyo.value(s(m.x)) == pytest.approx(s(1.3), rel=1e-14)
    assert pyo.value(f(m.x, m.y)) == pytest.approx(f(1.3, 0.4), rel=1e-14)


# -- F-4 data -------------------------------------------------------------------------------


def _rows(name):
    with open(min_time_climb.DATA_DIR / name, newline="") as fh:
        lines = [line for line in fh if not line.startswith("#")]
    return list(csv.reader(lines))[1:]


def test_data_dir_is_found_relative_to_the_repository():
    assert min_time_climb.DATA_DIR.name == "f4"
    assert (min_time_climb.DATA_DIR / "thrust_bryson1969_raw_klbf.csv").is_file()
    f = min_time_climb.fits(str(min_time_climb.DATA_DIR))  # an explicit path works too
    assert (f.S, f.isp, f.w0, f.g0) == (530.0, 1600.0, 42000.0, 32.174)


def test_thrust_fit_interpolates_the_raw_table():
    f = min_time_climb.fits()
    pts = np.array(f.raw["thrust"])
    assert len(pts) == 77
    np.testing.assert_allclose(f.thrust(pts[:, 0], pts[:, 1]), pts[:, 2], atol=1e-9)
    assert f.thrust(1.0, 30.0) == pytest.approx(16.8, abs=1e-9)


def test_aero_fits_pass_through_the_table():
    f = min_time_climb.fits()
    for mach, cla, cd0, eta in f.raw["aero"]:
        assert f.cla(mach) == pytest.approx(cla, abs=1e-6)
        assert f.cd0(mach) == pytest.approx(cd0, abs=1e-6)
        # yapss's shaping uses eta(0.9) = 0.74 instead of the table's 0.75
        assert f.eta(mach) == pytest.approx(0.74 if mach == 0.9 else eta, abs=1e-6)
    # flat subsonic plateaus of the shaped splines
    for mach in (0.5, 0.7, 0.83):
        assert f.cla(mach) == pytest.approx(3.44, abs=1e-5)
        assert f.cd0(mach) == pytest.approx(0.013, abs=1e-6)


def test_atmosphere_fits_pass_through_the_table():
    f = min_time_climb.fits()
    for h_m, rho, a in (map(float, r) for r in _rows("us1976_gpops2_table_si.csv")):
        h = h_m / FT / 1000.0
        assert f.rho(h) * 515.378818 / 1000.0 == pytest.approx(rho, rel=1e-6, abs=1e-10)
        assert f.sound(h) * 1000.0 * FT == pytest.approx(a, rel=1e-9)
    assert f.rho(0.0) == pytest.approx(2.377, rel=1e-3)  # slug/ft^3 * 1000 at sea level


def test_boundary_conditions_agree_with_vehicle_csv():
    si = {
        r[0]: float(r[1])
        for r in _rows("vehicle_and_bc.csv")
        if r[2] in ("m", "m/s", "rad") and r[0] in ("h0", "v0", "hf", "vf", "gamma0", "gammaf")
    }
    mtc = min_time_climb
    assert mtc.H0 * 1000 * FT == pytest.approx(si["h0"], abs=1e-9)
    assert mtc.HF * 1000 * FT == pytest.approx(si["hf"], rel=1e-6)
    assert mtc.V0 * 1000 * FT == pytest.approx(si["v0"], rel=1e-5)
    assert mtc.VF * 1000 * FT == pytest.approx(si["vf"], rel=1e-5)
    assert si["gamma0"] == si["gammaf"] == 0.0
    assert mtc.ALPHA_MAX == pytest.approx(math.pi / 4)
