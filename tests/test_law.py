"""The rftc law against hand computations: (20), (21), (23), (27), Lemma 3."""

import math

import numpy as np
import pytest
from numpy.testing import assert_allclose

from vtolftc import load_scenario
from vtolftc.model import rotation as rot
from vtolftc.sim import records as L
from vtolftc.sim.run import control_at, control_steps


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


def test_robust_position_term_obeys_lemma3_in_the_compiled_law(rng):
    """Lemma 3 on the law's own (23c): |v| rho + v u_p,2 <= k_q eta rho per axis, with v = vartheta_p.

    u_p,2 = -rho tanh(v / eta) is read off the compiled law as the difference of two runs at the
    same state: eps_bar = 0 (no (23b)) with rho_p against rho_p = 0. k_q = 0.2785 solves
    k_q = exp(-k_q - 1). A law whose tanh argument were not v / eta breaks the bound or its
    tightness.
    """
    kq = 0.2785
    assert abs(kq - math.exp(-kq - 1)) < 1e-4
    rho = 2.0
    with_p = load_scenario("paper-b", ["controller.eps_bar=0", f"controller.rho_p=[{rho},{rho},{rho}]"])
    without = load_scenario("paper-b", ["controller.eps_bar=0", "controller.rho_p=[0,0,0]"])
    c_p, k_p = with_p.controller.c_p, with_p.controller.k_p
    worst = 0.0
    for _ in range(300):
        x = np.zeros(L.N_X)
        x[6] = 1.0
        t = rng.uniform(0, 60)
        eta = math.exp(-with_p.controller.alpha * t)
        x[0:3] = with_p.reference.position + rng.normal(0, 0.05, 3) * eta
        x[3:6] = rng.normal(0, 0.05, 3) * eta
        u_p2 = control_at(with_p, t, x=x)[L.CO_UC : L.CO_UC + 3] - control_at(without, t, x=x)[L.CO_UC : L.CO_UC + 3]
        p_e = x[0:3] - np.array(with_p.reference.position)
        v_e = x[3:6]
        v = np.tanh(c_p * p_e + v_e) + np.tanh(v_e) + c_p * v_e / k_p  # vartheta_p
        gap = np.abs(v) * rho + v * u_p2  # = rho (|v| - v tanh(v / eta)) <= k_q eta rho
        assert np.all(gap <= kq * eta * rho * (1 + 1e-9) + 1e-12)
        worst = max(worst, float(np.max(gap / (kq * eta * rho))))
    assert worst > 0.9  # the samples reach near the bound, so a wrong boundary layer would break it


def test_finite_difference_estimates_are_exact_on_a_quadratic_command():
    """DERIV_DIFFERENCE: on gamma_c(t) = a t^2 + b t the first difference is 2 a t - a h + b and the
    second 2 a, from the third step on (the first steps give zeros: no history yet)."""
    from vtolftc.control.registry import N_CSTATE, pack_controller
    from vtolftc.control.rftc import _estimate_derivatives

    scn = load_scenario("paper-a", ["sim.dt=1e-3", "sim.control_dt=1e-3"])
    h = scn.sim.control_dt
    cp = pack_controller(scn.controller, h, scn.vehicle)
    cs = np.zeros(N_CSTATE)
    out = np.zeros((2, 3))
    a, b = np.array([0.7, -1.3]), np.array([0.2, 0.5])
    for k in range(6):
        t = k * h
        cmd = a * t * t + b * t
        _estimate_derivatives(cp, cs, h, cmd[0], cmd[1], out)
        if k >= 2:
            assert_allclose(out[0, :2], 2 * a * t - a * h + b, rtol=1e-9)
            assert_allclose(out[1, :2], 2 * a, rtol=1e-6)
        elif k == 0:
            assert np.all(out[:, :2] == 0.0)


def test_derivative_filter_estimates_the_rate_and_acceleration_of_a_slow_command():
    """DERIV_FILTER (w_n = 100 rad/s, h = 0.1 ms): on phi_c = sin t, theta_c = 0.5 cos t the estimates
    settle on the true derivatives within the filter's lag (2 zeta / w_n = 0.02 s: 0.02 on a unit rate)
    and the sampling (measured 0.02 on the acceleration at this h, 0.19 at h = 1 ms)."""
    from vtolftc.control.registry import N_CSTATE, pack_controller
    from vtolftc.control.rftc import _estimate_derivatives

    scn = load_scenario("paper-a", ["controller.derivatives='filter'", "sim.dt=1e-4", "sim.control_dt=1e-4"])
    h = scn.sim.control_dt
    cp = pack_controller(scn.controller, h, scn.vehicle)
    cs = np.zeros(N_CSTATE)
    out = np.zeros((2, 3))
    t = np.arange(30000) * h
    est = np.empty((t.size, 2, 2))
    for k in range(t.size):
        _estimate_derivatives(cp, cs, h, math.sin(t[k]), 0.5 * math.cos(t[k]), out)
        est[k] = out[:, :2]
    late = t > 0.5  # every step past the filter's settling, each checked
    assert_allclose(est[late, 0], np.column_stack([np.cos(t), -0.5 * np.sin(t)])[late], atol=0.04)
    assert_allclose(est[late, 1], np.column_stack([-np.sin(t), -0.5 * np.cos(t)])[late], atol=0.06)


def test_filtered_command_extraction_uses_the_filters_yaw_not_the_reference():
    """(21) with the command filter: roll and pitch are extracted for the yaw the filter tracks, which
    starts at the measured yaw. On the first step the filter's acceleration is w_n^2 (raw - attitude), so
    the raw (21) command is recovered and R(phi_c, theta_c, psi_meas) e3 must be u_c / |u_c|."""
    scn = load_scenario("practical-a", ["reference.yaw_value=2.5"])
    wn = scn.controller.filter_bandwidth
    x = np.zeros(L.N_X)
    x[0:3] = [4.0, 1.0, 5.5]
    x[3:6] = [0.3, -0.2, 0.1]
    psi_meas = -0.4  # far from psi_r = 2.5
    x[6:10] = rot.quat_of([0.05, -0.08, psi_meas])
    out = control_at(scn, 0.0, x=x)
    gam = out[L.CO_GAMMA : L.CO_GAMMA + 3]
    raw = gam[:2] + out[L.CO_GCDD : L.CO_GCDD + 2] / wn**2
    u_c = out[L.CO_UC : L.CO_UC + 3]
    assert np.linalg.norm(u_c[:2]) > 0.5  # a real tilt, so the yaw it is extracted for matters
    assert_allclose(rot.rotation_of([raw[0], raw[1], psi_meas])[:, 2], u_c / np.linalg.norm(u_c), atol=1e-9)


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


def _transcribed_torque(scn, gam, w, t, gc, gcd, gcdd, rho_sat):
    """(26), (28a)-(28c) written again in NumPy from the paper, for attitude gam, body rates w,
    command gc and its derivatives.

    ``rho_sat`` > 0 is on_barrier_left = "saturate": theta_e and its rate evaluated at rho_sat k_theta.
    """
    c = scn.controller
    J = scn.vehicle.J
    gd = rot.theta_inverse_of(gam) @ w
    ge = gam - gc
    ge[2] = (ge[2] + math.pi) % (2 * math.pi) - math.pi  # the yaw error, wrapped
    ged = gd - gcd
    k = math.pi / 2 - abs(gc[1])
    kd = -np.sign(gc[1]) * gcd[1]
    kdd = -np.sign(gc[1]) * gcdd[1]
    the, the_d = ge[1], ged[1]
    if rho_sat > 0 and abs(the) > rho_sat * k:
        the, the_d = np.sign(the) * rho_sat * k, np.sign(the) * rho_sat * kd
    den = k * k - the**2
    g1, g1d = 1 / den, -(2 * k * kd - 2 * the * the_d) / den**2
    g2, g2d = abs(kd / k), np.sign(kd / k) * (kdd * k - kd * kd) / k**2
    K = np.diag([c.c_a, c.c_a * (1 + g1) + g2, c.c_a])
    Kd = np.diag([0, c.c_a * g1d + g2d, 0])
    s_a = ged + K @ ge  # (26)
    th, thd = rot.theta_of(gam), rot.theta_dot_of(gam, gd)
    varpi = th @ K @ ged + (thd @ K + th @ Kd) @ ge - (thd @ gcd + th @ gcdd)  # (27)
    eta = math.exp(-c.alpha * t)
    tau_nom = np.cross(w, J @ w) - J @ varpi - c.k_a * rot.theta_inverse_of(gam).T @ s_a  # (28a)
    tau_a2 = -np.tanh(th @ s_a / eta) * np.array(c.rho_a)  # (28c)
    psi_a = np.abs(tau_nom + tau_a2)
    tau_a1 = -(c.eps_bar_tau / (1 - c.eps_bar_tau)) * psi_a * np.tanh(psi_a * (th @ s_a) / eta)  # (28b)
    return s_a, tau_nom + tau_a1 + tau_a2


@pytest.mark.parametrize("barrier", ["stop", "saturate"])
def test_compiled_torque_matches_numpy_transcription(rng, barrier):
    """The compiled (26)-(28) against the NumPy transcription over three consecutive control steps.

    The states move along a quadratic in the step index, so the finite-difference command rates and
    accelerations of (21) are nonzero from the third step on (Gamma_2, its rate and the (27) terms in
    gamma_c'' all act); the transcription takes them from the law's own commands. Half the samples put
    the measured yaw across +-pi from psi_r (the wrap); with "saturate" some put theta_e past the
    saturation point of the barrier.
    """
    h = 1e-3
    sets = ["sim.dt=1e-3", "sim.control_dt=1e-3", f"controller.on_barrier_left='{barrier}'"]
    checked = {"derivs": 0, "wrap": 0, "saturated": 0}
    scenarios = {psi_r: load_scenario("paper-a", [*sets, f"reference.yaw_value={psi_r}"]) for psi_r in (-3.05, math.pi / 3)}
    for n in range(100):
        wrap = n % 2 == 1
        psi_r = -3.05 if wrap else math.pi / 3
        scn = scenarios[psi_r]
        rho_sat = scn.controller.barrier_saturation if barrier == "saturate" else 0.0
        x0 = np.zeros(L.N_X)
        x0[0:3] = np.array([5.0, 0.0, 5.0]) + rng.uniform(-0.5, 0.5, 3)
        x0[3:6] = np.array([0.0, 1.0, 0.0]) + rng.uniform(-0.5, 0.5, 3)
        pitch_span = 1.2 if barrier == "saturate" else 0.2
        g0 = np.array([rng.uniform(-0.2, 0.2), rng.uniform(-pitch_span, pitch_span), 3.08 if wrap else psi_r])
        dp, ddp = rng.uniform(-2, 2, 3), rng.uniform(-300, 300, 3)
        dg, ddg = rng.uniform(-0.5, 0.5, 3), rng.uniform(-50, 50, 3)
        w0, dw = rng.uniform(-0.5, 0.5, 3), rng.uniform(-2, 2, 3)
        t0 = rng.uniform(0, 20)
        times, states, gammas = [], [], []
        for k in range(3):
            tk = k * h
            x = x0.copy()
            x[0:3] += dp * tk + 0.5 * ddp * tk * tk
            gammas.append(g0 + dg * tk + 0.5 * ddg * tk * tk)
            x[6:10] = rot.quat_of(gammas[-1])
            x[10:13] = w0 + dw * tk
            times.append(t0 + tk)
            states.append(x)
        outs = control_steps(scn, times, states)
        gc = outs[:, L.CO_GC : L.CO_GC + 3]
        if int(outs[2, L.CO_FLAG]) & (L.FLAG_UCZ | (L.FLAG_BARRIER if barrier == "stop" else 0)):
            continue
        rates = np.diff(gc[:, :2], axis=0) / h
        gcd = np.array([*rates[1], 0.0])  # psi_r constant: yaw rate and acceleration 0
        gcdd = np.array([*(rates[1] - rates[0]) / h, 0.0])
        s_a, tau = _transcribed_torque(scn, gammas[2], states[2][10:13], times[2], gc[2], gcd, gcdd, rho_sat)
        assert_allclose(outs[2, L.CO_GCD : L.CO_GCD + 3], gcd, rtol=1e-9, atol=1e-9)
        assert_allclose(outs[2, L.CO_GCDD : L.CO_GCDD + 3], gcdd, rtol=1e-7, atol=1e-7)
        assert_allclose(outs[2, L.CO_SA : L.CO_SA + 3], s_a, rtol=1e-9, atol=1e-9)
        assert_allclose(outs[2, L.CO_TAU : L.CO_TAU + 3], tau, rtol=1e-8, atol=1e-8)
        checked["derivs"] += abs(gcd[1]) > 1e-2 and abs(gcdd[1]) > 1.0
        checked["wrap"] += abs(gammas[2][2] - gc[2, 2]) > math.pi
        k_th = math.pi / 2 - abs(gc[2, 1])
        checked["saturated"] += abs(gammas[2][1] - gc[2, 1]) > rho_sat * k_th > 0
    assert checked["derivs"] >= 10 and checked["wrap"] >= 8  # the samples exercise what they claim to
    if barrier == "saturate":
        assert checked["saturated"] >= 3
