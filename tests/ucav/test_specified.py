"""The re-check's own implementation of the specified eqs (1)-(6) (`models.ucav.specified`).

Two implementations written apart (the model's physics modules and `specified`)
must agree where the model adds nothing, and differ by exactly the added term
where it does; the re-check built on `specified` must see a departure of the
physics.
"""

import numpy as np
import pytest

from models.ucav import envelope, load_scenario, recheck, specified, vehicle
from models.ucav.mathops import NUMPY

from .conftest import SCENARIOS, requires_cyipopt

RNG = np.random.default_rng(7)
N = 400


def _random_points(beta_scale):
    s = {
        "x": RNG.uniform(-1e4, 1e4, N),
        "y": RNG.uniform(-1e4, 1e4, N),
        "z": RNG.uniform(200, 11000, N),
        "v": RNG.uniform(100, 500, N),
        "gamma": RNG.uniform(-0.6, 0.6, N),
        "psi": RNG.uniform(-3, 3, N),
        "m": RNG.uniform(13800, 15700, N),
        "alpha": RNG.uniform(-0.15, 0.45, N),
        "beta": beta_scale * RNG.uniform(-0.3, 0.3, N),
        "mu": RNG.uniform(-1, 1, N),
    }
    u = {
        "alpha_dot": RNG.uniform(-0.5, 0.5, N),
        "beta_dot": RNG.uniform(-0.17, 0.17, N),
        "mu_dot": RNG.uniform(-0.5, 0.5, N),
        "delta": RNG.uniform(0, 1, N),
    }
    return s, u


def _airframe(**update):
    a = load_scenario(SCENARIOS / "offline_case1.toml").airframe
    return a.model_copy(update=update)


@pytest.mark.parametrize("wind", [((0.0, 0.0, 0.0), (0.0, 0.0, 0.0)), ((8.0, -5.0, 1.0), (0.3, -0.2, 0.05))])
def test_model_physics_equals_the_specification_without_sideslip_drag(wind):
    s, u = _random_points(1.0)
    a = _airframe(sideslip="free", sideslip_drag_factor=0.0)
    scn = load_scenario(SCENARIOS / "offline_case1.toml")
    params = scn.model_copy(update={"airframe": a}).vehicle_params()
    f = vehicle.forces(s, u["delta"], params, NUMPY)
    r_model = vehicle.state_rates(s, u, f, params, *wind, NUMPY)
    r_spec, f_spec = specified.rates(s, u, a, *wind)
    # the note rounds the density exponent g / (R L) - 1 to 4.25588 (the model computes it): that is
    # up to 3e-6 relative in q = 0.5 rho v^2 at 11 km, 1e-5 m/s^2 in v_dot, nothing else differs
    for k in ("lift", "drag", "side", "qbar"):
        np.testing.assert_allclose(f[k], f_spec[k], rtol=5e-6, err_msg=k)
    for k in ("thrust", "mach"):
        np.testing.assert_allclose(f[k], f_spec[k], rtol=1e-12, err_msg=k)
    for k in r_model:
        np.testing.assert_allclose(r_model[k], r_spec[k], rtol=1e-5, atol=1e-4, err_msg=k)
    env_model = envelope.envelope_terms(s, u, f, r_model, scn.envelope_limits(), params.g, NUMPY)
    env_spec = specified.envelope(s, u, a, *wind)
    for k, (value, lo, hi) in env_spec.items():
        np.testing.assert_allclose(env_model[k][0], value, rtol=1e-5, atol=1e-6, err_msg=k)
        assert (env_model[k][1], env_model[k][2]) == pytest.approx((lo, hi))


def test_the_only_departure_is_the_sideslip_drag():
    """With the model's sideslip drag on, v_dot differs by exactly -C_D_beta q S / m, nothing else."""
    s, u = _random_points(1.0)
    a = _airframe(sideslip="free")
    scn = load_scenario(SCENARIOS / "offline_case1.toml").model_copy(update={"airframe": a})
    params = scn.vehicle_params()
    r_model = vehicle.state_rates(s, u, vehicle.forces(s, u["delta"], params, NUMPY), params, ops=NUMPY)
    r_spec, f_spec = specified.rates(s, u, a)
    added = f_spec["qbar"] * a.wing_area_m2 * a.sideslip_drag_factor * abs(a.side_force_slope_per_rad) * s["beta"] ** 2
    np.testing.assert_allclose(r_spec["v"] - r_model["v"], added / s["m"], atol=1e-4)  # the rounding above
    assert np.max(added / s["m"]) > 1.0  # m/s^2: the term is large enough for the comparison to bite
    for k in ("x", "y", "z", "gamma", "psi", "m", "alpha", "beta", "mu"):
        np.testing.assert_allclose(r_model[k], r_spec[k], rtol=1e-5, atol=1e-5, err_msg=k)
    assert np.max(added / (f_spec["drag"] + added)) > 0.05  # not a small term at |beta| ~ 17 deg


def test_specified_fits_against_published_points():
    # ref §3.3: C_L,max 1.0 subsonic -> 0.70 supersonic; the fits equal the table at Ma 0 to 0.001
    cla, cd0, eta, cl_max = specified.coefficients(np.array([0.0, 1.8]))
    assert cl_max == pytest.approx([1.0, 0.70], abs=2e-3)
    assert cla[0] == pytest.approx(3.44, abs=1e-3) and cd0[0] == pytest.approx(0.013, abs=1e-3)
    assert eta[0] == pytest.approx(0.54, abs=1e-3)
    # ISA sea level and 11 km: rho 1.225 / 0.3639 kg/m^3, a 340.3 / 295.1 m/s
    rho, a = specified.atmosphere(np.array([0.0, 11000.0]))
    assert rho == pytest.approx([1.225, 0.3639], rel=2e-3) and a == pytest.approx([340.3, 295.1], rel=1e-3)
    # Bryson's F-4 thrust at Ma 0.2, sea level and 30,000 ft: 28.0 and 10.7 klbf (models/data/f4),
    # within the fit's 3.7 %
    assert specified.max_thrust(0.2, 0.0, 1.0) == pytest.approx(28.0e3 * 4.448222, rel=0.037)
    assert specified.max_thrust(0.2, 9144.0, 1.0) == pytest.approx(10.7e3 * 4.448222, rel=0.037)


@requires_cyipopt
@pytest.mark.solver
def test_recheck_sees_a_departure_of_the_physics(case1_coarse):
    """The same plan re-checked against 10 % less thrust than it was planned with fails the re-check."""
    scn, sol = case1_coarse.scenario, case1_coarse.solution
    assert case1_coarse.check.violations() == []
    weak = scn.model_copy(update={"airframe": scn.airframe.model_copy(update={"thrust_scale": 0.9})})
    check = recheck(sol, weak)
    assert check.worst()["position_error_m"] > 3 * case1_coarse.check.worst()["position_error_m"]
    assert any("deviates" in v for v in check.violations())


@requires_cyipopt
@pytest.mark.solver
def test_coordinated_turns(case1_coarse):
    """Default coordinated flight: no sideslip anywhere, the turns flown by bank (|mu| up to the limit)."""
    check, sol = case1_coarse.check, case1_coarse.solution
    assert check.model_terms["max_abs_beta_deg"] == 0.0
    assert "coordinated_flight" in check.model_terms["added"]
    mu = np.concatenate([ph["mu"] for ph in sol["vehicles"]["leader"]])
    assert np.degrees(np.abs(mu)).max() > 20.0  # it turns (threat wall at the start), and by banking
    assert 0.0 < check.model_terms["control_smoothing_share"] < 0.1


def test_saturated_controls_stay_in_their_bounds():
    from models.ucav.recheck import PiecewisePolynomial, Saturated

    t = np.array([0.0, 0.4, 0.8])  # a parabola through (0, 0), (0.4, 1), (0.8, 0): 1.0 at the nodes' max
    raw = PiecewisePolynomial([0.0, 1.0], t, np.array([[0.0], [1.0], [0.0]]))
    assert raw(0.3)[0] > 0.9 and raw(1.0)[0] < -1.0  # the polynomial leaves [0, 1] after 0.8
    flown = Saturated(raw, [0.0], [1.0])
    values = np.array([flown(x)[0] for x in np.linspace(0.0, 1.0, 101)])
    assert values.min() == 0.0 and values.max() <= 1.0


def test_piecewise_polynomial_on_pieces_is_each_pieces_own_polynomial():
    """The batched re-integration's evaluation: piece k at t[k], its right end included."""
    from models.ucav.recheck import PiecewisePolynomial

    rng = np.random.default_rng(7)
    breaks = np.array([0.0, 1.0, 2.5])
    t = np.array([0.0, 0.3, 0.7, 1.0, 1.4, 1.9, 2.2])  # 3 points, then 4 (LGR: left end collocated)
    values = rng.normal(size=(t.size, 2))
    raw = PiecewisePolynomial(breaks, t, values)
    exact = [np.polyfit(t[:3], values[:3], 2), np.polyfit(t[3:], values[3:], 3)]
    for x0, x1 in [(0.5, 2.0), (0.3, 1.4), (1.0, 2.5), (0.0, 1.0)]:  # inside, nodes, right ends
        got = raw.on_pieces(np.array([x0, x1]))
        want = np.array([[np.polyval(exact[k][:, c], x) for c in range(2)] for k, x in enumerate((x0, x1))])
        assert np.allclose(got, want, atol=1e-12)
    assert np.allclose(raw.on_pieces(np.array([0.5, 2.0])), [raw(0.5), raw(2.0)], atol=1e-14)
    assert not np.allclose(raw.on_pieces(np.array([1.0, 2.0]))[0], raw(1.0))  # __call__: the next piece


@requires_cyipopt
@pytest.mark.solver
def test_control_overshoot_is_reported(case1_coarse):
    check = case1_coarse.check
    assert set(check.control_overshoot) == {"alpha_dot", "beta_dot", "mu_dot", "delta"}
    worst = max(check.control_overshoot.values())
    assert worst == check.worst()["max_control_overshoot"]
    # the coarse mesh's throttle polynomial passes 1 between nodes (2e-4 of its range): said so
    assert worst > 0.0 and check.control_overshoot["delta"] == worst
    assert any("saturated in flight" in v for v in check.violations(control_tol=0.5 * worst))
    assert not any("saturated in flight" in v for v in check.violations(control_tol=2.0 * worst))
