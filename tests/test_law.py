"""The rftc law against hand computations: (20), (21), (23), (27), Lemma 3."""

import math

import numpy as np
from numpy.testing import assert_allclose

from vtolftc import layout as L
from vtolftc import load_scenario
from vtolftc import rotation as rot
from vtolftc.simulate import control_at


def test_force_command_at_t0_matches_hand_computation():
    """paper-b at t = 0: p_e = [-5, 5, -5], v_e = 0, eta = 1 (worked by hand from (23))."""
    scn = load_scenario("paper-b")
    out = control_at(scn, 0.0)
    th = np.tanh(8 * np.array([-5.0, 5.0, -5.0]))
    u_nom = np.array([0, 0, 9.81]) - 4 * th
    tq = np.tanh(th)  # vartheta_p = tanh(s_p) with v_e = 0; eta = 1
    u_p2 = -tq * 5.0
    varrho = np.linalg.norm(u_nom + u_p2)
    u_p1 = -(math.sqrt(3) * 0.5 / (math.sqrt(3) - 1.5)) * varrho * tq
    u_c = u_nom + u_p1 + u_p2
    assert_allclose(out[L.CO_UC : L.CO_UC + 3], u_c, rtol=1e-13)
    assert math.isclose(out[L.CO_T], 0.85 * np.linalg.norm(u_c), rel_tol=1e-13)  # (20)


def test_extraction_points_thrust_along_u_c(rng):
    """(21): R_c e3 = u_c / |u_c| for any u_c with u_c,z > 0 and any yaw."""
    for _ in range(30):
        x = np.zeros(L.N_X)
        x[0:3] = rng.uniform(-6, 6, 3)
        x[3:6] = rng.uniform(-2, 2, 3)
        x[6] = 1.0
        psi = rng.uniform(-3, 3)
        s = load_scenario("paper-a", [f"reference.yaw_value={psi}"])
        out = control_at(s, rng.uniform(0, 60), x=x)
        u_c = out[L.CO_UC : L.CO_UC + 3]
        if u_c[2] <= 0:
            continue
        g_c = out[L.CO_GC : L.CO_GC + 3]
        assert math.isclose(g_c[2], psi, abs_tol=1e-15)
        assert_allclose(rot.rotation_of(g_c)[:, 2], u_c / np.linalg.norm(u_c), atol=1e-12)


def test_ucz_nonpositive_is_flagged_never_nan():
    """A state far above the reference drives u_c,z < 0: the flag is raised, outputs stay finite."""
    scn = load_scenario("paper-b")
    x = np.zeros(L.N_X)
    x[2] = 40.0
    x[5] = 5.0
    x[6] = 1.0
    out = control_at(scn, 10.0, x=x)
    assert out[L.CO_UC + 2] <= 0.0
    assert int(out[L.CO_FLAG]) & L.FLAG_UCZ
    assert np.all(np.isfinite(out))


def test_lemma3_inequality(rng):
    """|x| - x tanh(x/eta) <= k_q eta with k_q = 0.2785 (Lemma 3); k_q = exp(-k_q - 1)."""
    kq = 0.2785
    assert abs(kq - math.exp(-kq - 1)) < 1e-4
    x = rng.uniform(-10, 10, 100000)
    for eta in (1.0, 0.1, 1e-3):
        assert np.all(np.abs(x) - x * np.tanh(x / eta) <= kq * eta + 1e-15)
    xs = np.linspace(0, 5, 200001)
    assert np.max(xs - xs * np.tanh(xs)) > 0.27  # the bound is tight, so the check can fail


def test_identity_27_with_exact_derivatives():
    """(27): J d/dt(Theta s_a) = -w x J w + J varpi + tau, on analytic attitude trajectories.

    gamma(t) is flown exactly (omega = Theta gamma_dot); the command gamma_c(t) is analytic and
    its exact derivatives replace the estimator. The torque tau that produces gamma(t) is
    J w_dot + w x J w; (27) then says J d/dt(Theta s_a) - J varpi = J w_dot, i.e. the law's
    varpi is exactly the part of d/dt(Theta s_a) not due to w_dot.
    """
    c_a = 12.0

    def gamma(t):
        return np.array([0.2 * math.sin(t), 0.3 * math.cos(0.7 * t), 0.5 * t])

    def gamma_c(t):
        return np.array([0.1 * math.cos(t), 0.2 + 0.1 * math.sin(1.3 * t), 0.4 * t])

    def d(f, t, n=1, h=1e-4):
        if n == 1:
            return (f(t + h) - f(t - h)) / (2 * h)
        return (f(t + h) - 2 * f(t) + f(t - h)) / h**2

    def theta_s(t):
        g, gc = gamma(t), gamma_c(t)
        ge, ged = g - gc, d(gamma, t) - d(gamma_c, t)
        k = math.pi / 2 - abs(gc[1])
        kd = -math.copysign(1, gc[1]) * d(gamma_c, t)[1]
        g1 = 1 / (k * k - ge[1] ** 2)
        g2 = abs(kd / k)
        K = np.diag([c_a, c_a * (1 + g1) + g2, c_a])
        s = ged + K @ ge
        return rot.theta_of(g) @ s, s, K, ge, ged

    t = 0.8
    g, gd = gamma(t), d(gamma, t)
    gcd, gcdd = d(gamma_c, t), d(gamma_c, t, 2)
    th, thd = rot.theta_of(g), rot.theta_dot_of(g, gd)
    lhs = d(lambda s: theta_s(s)[0], t, h=1e-5)
    w_dot = d(lambda s: rot.theta_of(gamma(s)) @ d(gamma, s), t, h=1e-4)
    _, s_a, K, ge, ged = theta_s(t)
    Kd = d(lambda s: theta_s(s)[2], t, h=1e-5)
    varpi = th @ K @ ged + (thd @ K + th @ Kd) @ ge - (thd @ gcd + th @ gcdd)
    assert_allclose(lhs, w_dot + varpi, atol=2e-5)


def test_compiled_torque_matches_numpy_transcription(rng):
    """(26), (28a)-(28c) written again in NumPy from the paper, against the compiled law.

    On the first control step the estimated command derivatives are zero (yaw's come from the
    reference), so every input of (28) is known here.
    """
    scn = load_scenario("paper-a", ["controller.on_barrier_left='stop'"])  # no saturation of Gamma_1
    c = scn.controller
    J = scn.vehicle.J
    for _ in range(20):
        x = np.zeros(L.N_X)
        x[0:3] = np.array([5.0, 0.0, 5.0]) + rng.uniform(-0.3, 0.3, 3)
        x[3:6] = np.array([0.0, 1.0, 0.0]) + rng.uniform(-0.3, 0.3, 3)
        g = rng.uniform(-0.2, 0.2, 3) + np.array([0, 0, math.pi / 3])
        x[6:10] = rot.quat_of(g)
        x[10:13] = rng.uniform(-0.5, 0.5, 3)
        t = rng.uniform(0, 20)
        out = control_at(scn, t, x=x)
        if int(out[L.CO_FLAG]):
            continue
        gam = out[L.CO_GAMMA : L.CO_GAMMA + 3]
        gc = out[L.CO_GC : L.CO_GC + 3]
        gcd = np.array([0.0, 0.0, 0.0])
        gcdd = np.zeros(3)
        w = x[10:13]
        gd = rot.theta_inverse_of(gam) @ w
        ge = gam - gc
        ge[2] = (ge[2] + math.pi) % (2 * math.pi) - math.pi
        ged = gd - gcd
        k = math.pi / 2 - abs(gc[1])
        den = k * k - ge[1] ** 2
        g1, g1d = 1 / den, -(0 - 2 * ge[1] * ged[1]) / den**2
        K = np.diag([c.c_a, c.c_a * (1 + g1), c.c_a])
        Kd = np.diag([0, c.c_a * g1d, 0])
        s_a = ged + K @ ge  # (26)
        th, thd = rot.theta_of(gam), rot.theta_dot_of(gam, gd)
        varpi = th @ K @ ged + (thd @ K + th @ Kd) @ ge - (thd @ gcd + th @ gcdd)
        eta = math.exp(-c.alpha * t)
        tau_nom = np.cross(w, J @ w) - J @ varpi - c.k_a * rot.theta_inverse_of(gam).T @ s_a  # (28a)
        tau_a2 = -np.tanh(th @ s_a / eta) * np.array(c.rho_a)  # (28c)
        psi_a = np.abs(tau_nom + tau_a2)
        tau_a1 = -(c.eps_bar_tau / (1 - c.eps_bar_tau)) * psi_a * np.tanh(psi_a * (th @ s_a) / eta)  # (28b)
        assert_allclose(out[L.CO_SA : L.CO_SA + 3], s_a, rtol=1e-11, atol=1e-12)
        assert_allclose(out[L.CO_TAU : L.CO_TAU + 3], tau_nom + tau_a1 + tau_a2, rtol=1e-10, atol=1e-10)
