"""Eqs (1)-(2) against Newton's law written with vectors and rotation matrices (ucav_model.md §0, §1.3)."""

import numpy as np
import pytest

from models.ucav import dynamics

G = 9.80665


def rx(a):
    c, s = np.cos(a), np.sin(a)
    return np.array([[1, 0, 0], [0, c, s], [0, -s, c]])


def ry(a):
    c, s = np.cos(a), np.sin(a)
    return np.array([[c, 0, -s], [0, 1, 0], [s, 0, c]])


def rz(a):
    c, s = np.cos(a), np.sin(a)
    return np.array([[c, s, 0], [-s, c, 0], [0, 0, 1]])


def c_wind_ned(gamma, psi, mu):
    """C_{W<-NED} = R_x(mu) R_y(gamma) R_z(psi) (wind frame: x along V_air, y right, z down)."""
    return rx(mu) @ ry(gamma) @ rz(psi)


def c_body_wind(alpha, beta):
    """C_{b<-w}, Stevens & Lewis."""
    ca, sa, cb, sb = np.cos(alpha), np.sin(alpha), np.cos(beta), np.sin(beta)
    return np.array([[ca * cb, -ca * sb, -sa], [sb, cb, 0.0], [sa * cb, -sa * sb, ca]])


def omega_from_dcm(c_of_t, t, h=1e-6):
    """Angular velocity (in the rotating frame) of a DCM C(t): [w x] = -C_dot C^T."""
    c_dot = (c_of_t(t + h) - c_of_t(t - h)) / (2 * h)
    w = -c_dot @ c_of_t(t).T
    return np.array([w[2, 1], w[0, 2], w[1, 0]])


def random_states(n, seed):
    rng = np.random.default_rng(seed)
    for _ in range(n):
        yield dict(
            v=rng.uniform(100, 500),
            gamma=rng.uniform(-1.2, 1.2),
            psi=rng.uniform(-3, 3),
            mu=rng.uniform(-1, 1),
            alpha=rng.uniform(-0.15, 0.5),
            beta=rng.uniform(-0.35, 0.35),
            m=rng.uniform(13e3, 16e3),
            lift=rng.uniform(-1e5, 6e5),
            drag=rng.uniform(1e3, 1e5),
            side=rng.uniform(-5e4, 5e4),
            thrust=rng.uniform(0, 1.7e5),
            wind_rate=tuple(rng.uniform(-3, 3, 3)),
        )


@pytest.mark.parametrize("with_wind", [False, True])
def test_eq2_is_newtons_law_in_vectors(with_wind):
    """m dV_air/dt = F_aero + F_thrust + m g - m W_dot, all in NED, V_air from (v, gamma, psi)."""
    for s in random_states(200, seed=7 + with_wind):
        w_dot = s["wind_rate"] if with_wind else (0.0, 0.0, 0.0)
        v_dot, g_dot, p_dot = dynamics.flight_path_rates(
            s["v"],
            s["gamma"],
            s["psi"],
            s["mu"],
            s["alpha"],
            s["beta"],
            s["m"],
            s["lift"],
            s["drag"],
            s["side"],
            s["thrust"],
            w_dot,
            G,
        )
        cg, sg, cp, sp = np.cos(s["gamma"]), np.sin(s["gamma"]), np.cos(s["psi"]), np.sin(s["psi"])
        e = np.array([cg * cp, cg * sp, -sg])
        de_dgamma = np.array([-sg * cp, -sg * sp, -cg])
        de_dpsi = np.array([-cg * sp, cg * cp, 0.0])
        lhs = v_dot * e + s["v"] * (de_dgamma * g_dot + de_dpsi * p_dot)
        ca, sa, cb, sb = np.cos(s["alpha"]), np.sin(s["alpha"]), np.cos(s["beta"]), np.sin(s["beta"])
        f_wind = np.array(
            [s["thrust"] * ca * cb - s["drag"], s["side"] - s["thrust"] * ca * sb, -s["lift"] - s["thrust"] * sa]
        )  # lift along -z_w (z_w down)
        f_ned = c_wind_ned(s["gamma"], s["psi"], s["mu"]).T @ f_wind
        w_dot_ned = np.array([w_dot[0], w_dot[1], -w_dot[2]])  # paper axes are (N, E, Up)
        rhs = f_ned / s["m"] + np.array([0.0, 0.0, G]) - w_dot_ned
        np.testing.assert_allclose(lhs, rhs, rtol=1e-10, atol=1e-9)


def test_eq1_kinematics_adds_wind_in_paper_axes():
    x_dot, y_dot, z_dot = dynamics.kinematics(300.0, 0.1, 0.7, (5.0, -3.0, 1.0))
    assert x_dot == pytest.approx(300 * np.cos(0.1) * np.cos(0.7) + 5.0)
    assert y_dot == pytest.approx(300 * np.cos(0.1) * np.sin(0.7) - 3.0)
    assert z_dot == pytest.approx(300 * np.sin(0.1) + 1.0)


def test_wind_frame_rates_and_mu_line_of_eq2():
    """(P, q_w, r_w) equal the angular velocity of C_{W<-NED}; eq 2's mu_dot line is mu_dot = P + psi_dot sin(gamma)."""
    rng = np.random.default_rng(3)
    for _ in range(50):
        ang = rng.uniform(-1.2, 1.2, 3)
        rates = rng.uniform(-0.5, 0.5, 3)  # gamma_dot, psi_dot, mu_dot
        c = lambda t: c_wind_ned(*(ang + rates * t))  # noqa: E731
        p_w, q_w, r_w = dynamics.wind_axes_rates(ang[0], ang[2], rates[0], rates[1], rates[2])
        np.testing.assert_allclose([p_w, q_w, r_w], omega_from_dcm(c, 0.0), atol=1e-8)
        # the paper's bracket equals psi_dot cos(gamma), so mu_dot = P + tan(gamma) psi_dot cos(gamma)
        assert rates[2] == pytest.approx(p_w + np.tan(ang[0]) * rates[1] * np.cos(ang[0]))


def test_body_pitch_rate_is_exact_for_sideslip():
    """q_b = alpha_dot + q_w cos(beta) + p_w sin(beta) (ref §1.5), from C_{b<-NED} = C_{b<-w} C_{w<-NED}."""
    rng = np.random.default_rng(5)
    for _ in range(50):
        ang = rng.uniform(-1.0, 1.0, 3)
        rates = rng.uniform(-0.5, 0.5, 3)
        ab, ab_rates = rng.uniform(-0.3, 0.4, 2), rng.uniform(-0.3, 0.3, 2)

        def c(t):
            return c_body_wind(*(ab + ab_rates * t)) @ c_wind_ned(*(ang + rates * t))

        p_w, q_w, _ = dynamics.wind_axes_rates(ang[0], ang[2], rates[0], rates[1], rates[2])
        q_b = dynamics.body_pitch_rate(ab_rates[0], ab[1], p_w, q_w)
        assert q_b == pytest.approx(omega_from_dcm(c, 0.0)[1], abs=1e-8)


def test_load_factors_are_the_wind_axis_force_components():
    lift, side, thrust, alpha, beta, m = 2e5, 1e4, 1e5, 0.1, 0.05, 15e3
    n = dynamics.load_factor(lift, thrust, alpha, m, G)
    n_y = dynamics.lateral_load_factor(side, thrust, alpha, beta, m, G)
    assert n == pytest.approx((lift + thrust * np.sin(alpha)) / (m * G))
    assert n_y == pytest.approx((side - thrust * np.cos(alpha) * np.sin(beta)) / (m * G))
