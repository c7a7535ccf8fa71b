"""Eq (7): the relative motion model agrees with the position difference rotated into the follower's wind frame."""

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from models.ucav import aero, atmosphere, dynamics, formation, vehicle
from models.ucav.mathops import NUMPY
from models.ucav.vehicle import STATES

N = len(STATES)


def test_relative_position_sanity_and_norm():
    d = formation.relative_position((3.0, 4.0, 2.0), (1.0, 1.0, 1.0), 0.0, 0.0, 0.0)
    np.testing.assert_allclose(d, (2.0, 3.0, -1.0))  # (dN, dE, -dU): z_d points down
    rng = np.random.default_rng(0)
    for _ in range(20):
        pl, pw, ang = rng.normal(size=3), rng.normal(size=3), rng.uniform(-1.5, 1.5, 3)
        r = np.array(formation.relative_position(pl, pw, *ang))
        assert np.linalg.norm(r) == pytest.approx(np.linalg.norm(pl - pw))


def test_member_pairs_cover_every_pair():
    assert formation.member_pairs(["a", "b", "c"]) == [("a", "b"), ("a", "c"), ("b", "c")]


def _controls(seed):
    """Smooth, bounded manoeuvres around trim: weaving bank, gentle pitch and throttle changes."""
    rng = np.random.default_rng(seed)
    freq, phase = rng.uniform(0.1, 0.3, 4), rng.uniform(0, 6, 4)
    amp = np.array([0.002, 0.004, 0.03, 0.1])  # alpha_dot, beta_dot, mu_dot [rad/s], delta [-]

    def u(t):
        w = amp * np.sin(freq * t + phase)
        return {"alpha_dot": w[0], "beta_dot": w[1], "mu_dot": w[2], "delta": 0.5 + w[3]}

    return u


def _trimmed(state):
    """alpha for lift = weight at the state (eq 5)."""
    mach = atmosphere.mach(state["v"], state["z"])
    qs = atmosphere.dynamic_pressure(state["v"], state["z"]) * 49.24
    return {**state, "alpha": state["m"] * 9.80665 / (qs * aero.lift_slope(mach))}


def _integrate(exact, wind_rate, t_end=60.0):
    """Leader + follower (eqs 1-2) and eq (7) side by side; returns max |eq7 - direct| [m]."""
    uL, uW = _controls(1), _controls(2)
    wind = (4.0, -3.0, 0.5)

    def split(y):
        return dict(zip(STATES, y[:N])), dict(zip(STATES, y[N : 2 * N])), y[2 * N :]

    def rhs(t, y):
        sl, sw, r_d = split(y)
        out = []
        for s, u in ((sl, uL(t)), (sw, uW(t))):
            f = vehicle.forces(s, u["delta"], ops=NUMPY)
            r = vehicle.state_rates(s, u, f, wind=wind, wind_rate=wind_rate, ops=NUMPY)
            out.append([r[k] for k in STATES])
        u = uW(t)
        f = vehicle.forces(sw, u["delta"], ops=NUMPY)
        rw = vehicle.state_rates(sw, u, f, wind=wind, wind_rate=wind_rate, ops=NUMPY)
        p_w, q_w, r_w = dynamics.wind_axes_rates(sw["gamma"], sw["mu"], rw["gamma"], rw["psi"], u["mu_dot"])
        if not exact:  # eq (7) as printed: no thrust or wind terms in the frame rates
            q_w, r_w = formation.paper_frame_rates(sw["v"], sw["gamma"], sw["mu"], sw["m"], f["lift"], f["side"])
        rd = formation.relative_motion_rates(
            r_d, sl["v"], sl["gamma"], sl["psi"], sw["v"], sw["gamma"], sw["psi"], sw["mu"], p_w, q_w, r_w
        )
        return np.concatenate([out[0], out[1], rd])

    # at 1-g trim so that 60 s of open-loop flight stays in the envelope
    sl0 = _trimmed(dict(x=0.0, y=800.0, z=2000.0, v=260.0, gamma=0.0, psi=0.9, m=15500.0, beta=0.0, mu=0.0))
    sw0 = _trimmed(dict(x=0.0, y=0.0, z=2500.0, v=240.0, gamma=0.0, psi=0.7, m=15600.0, beta=0.0, mu=0.0))
    rd0 = formation.relative_position((0.0, 800.0, 2000.0), (0.0, 0.0, 2500.0), sw0["gamma"], sw0["psi"], sw0["mu"])
    y0 = np.concatenate([[sl0[k] for k in STATES], [sw0[k] for k in STATES], rd0])
    sol = solve_ivp(rhs, (0.0, t_end), y0, method="DOP853", rtol=1e-11, atol=1e-9, t_eval=np.linspace(0, t_end, 121))
    assert sol.success, sol.message
    y = sol.y
    assert np.all(y[2] > 0) and np.all(y[N + 2] > 0) and np.all(y[3] > 82.0)  # still flying
    direct = np.array(formation.relative_position(y[0:3], y[N : N + 3], y[N + 4], y[N + 5], y[N + 9]))
    return float(np.max(np.abs(direct - y[2 * N :])))


@pytest.mark.parametrize("wind_rate", [(0.0, 0.0, 0.0), (0.3, -0.2, 0.1)])
def test_eq7_integrated_matches_rotated_position_difference(wind_rate):
    # integration tolerance rtol 1e-11 over 60 s; ucav_model.md §1.4 saw 2-3e-6 m
    assert _integrate(exact=True, wind_rate=wind_rate) < 1e-3


def test_eq7_with_the_papers_frame_rates_drifts():
    # the printed q_W, r_W omit T sin(alpha), T cos(alpha) sin(beta) and the wind terms (ref §1.4 item 3)
    assert _integrate(exact=False, wind_rate=(0.3, -0.2, 0.1)) > 10.0
