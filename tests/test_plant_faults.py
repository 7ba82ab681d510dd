"""Plant (4)-(7), RK4, faults (8)-(9) and the mixer (12)-(14)."""

import math

import numpy as np
from conftest import quiet
from numpy.testing import assert_allclose

from vtolftc import load_scenario, simulate
from vtolftc.base.expressions import parse_terms
from vtolftc.model.actuators import mix, rotor_thrusts, unmix
from vtolftc.model.dynamics import applied_wrench, plant_derivative, rk4_step
from vtolftc.model.rotation import quat_of, quat_rotation_of
from vtolftc.sim import records as L
from vtolftc.sim.packing import build_bank, pack_rotor_faults, pack_vehicle


def _veh(inertia=(4.856e-3, 4.856e-3, 8.801e-3)):
    return pack_vehicle(load_scenario("paper-a", [f"vehicle.inertia={list(inertia)}"]).vehicle)


def _fly_free(x, veh, n, h, thrust=0.0, tau=(0.0, 0.0, 0.0)):
    ks, xs, r, dist = np.empty((4, L.N_X)), np.empty(L.N_X), np.empty((3, 3)), np.empty(6)
    sig = np.zeros((3, L.N_CH))
    wrench = np.tile(np.array([thrust, *tau]), (3, 1))
    for _ in range(n):
        rk4_step(x, h, veh, sig, wrench, np.zeros((3, L.MAX_ROTORS)), ks, xs, r, dist)
    return x


def test_torque_free_body_conserves_momentum_and_energy():
    veh = _veh((3e-3, 5e-3, 8e-3))  # distinct moments: the tumbling is not trivial
    x = np.zeros(L.N_X)
    x[6:10] = quat_of([0.1, 0.2, 0.3])
    x[10:13] = [3.0, -1.0, 2.0]
    J = veh[L.VEH_J : L.VEH_J + 9].reshape(3, 3)

    def momentum(x):
        return quat_rotation_of(x[6:10]) @ (J @ x[10:13])

    def energy(x):
        return 0.5 * x[10:13] @ J @ x[10:13]

    h0, e0 = momentum(x), energy(x)
    x = _fly_free(x.copy(), veh, 20000, 1e-4)
    x[3:6] = 0.0
    assert_allclose(momentum(x), h0, rtol=1e-9)
    assert math.isclose(energy(x), e0, rel_tol=1e-9)
    assert math.isclose(np.linalg.norm(x[6:10]), 1.0, abs_tol=1e-14)
    assert np.linalg.norm(x[10:13] - [3.0, -1.0, 2.0]) > 0.1  # it did tumble


def test_hover_is_an_equilibrium():
    veh = _veh()
    x = np.zeros(L.N_X)
    x[2] = 5.0
    x[6] = 1.0
    out = np.empty(L.N_X)
    plant_derivative(x, 0.85 * 9.81, np.zeros(3), np.zeros(L.MAX_ROTORS), np.zeros(3), np.zeros(3), veh, np.empty((3, 3)), out)
    assert_allclose(out, 0.0, atol=1e-15)
    x2 = _fly_free(x.copy(), veh, 1000, 1e-3, thrust=0.85 * 9.81)
    assert_allclose(x2, x, atol=1e-12)


def test_wrench_faults_are_equations_8_and_9():
    veh = _veh()
    sig = np.zeros(L.N_CH)
    sig[L.CH_EPS], sig[L.CH_T_D] = 0.3, -0.2
    sig[L.CH_EPS_TAU : L.CH_EPS_TAU + 3] = [0.4, 0.1, 0.0]
    sig[L.CH_TAU_D : L.CH_TAU_D + 3] = [0.05, -0.02, 0.01]
    out, rot = np.empty(4), np.zeros(4)
    applied_wrench(10.0, np.array([1.0, 2.0, 3.0]), rot, sig, veh, False, out)
    assert_allclose(out, [0.7 * 10 - 0.2, 0.6 * 1 + 0.05, 0.9 * 2 - 0.02, 3 + 0.01], rtol=1e-15)


def test_mixer_round_trip_and_rotor_faults(rng):
    arm, anti = 0.225, 0.016
    for _ in range(20):
        f = rng.uniform(0, 5, 4)
        w = np.empty(4)
        mix(f, arm, anti, w, False)
        assert_allclose(w, [f.sum(), arm * (f[3] - f[1]), arm * (f[0] - f[2]), anti * (f[0] - f[1] + f[2] - f[3])])
        back = np.empty(4)
        unmix(w[0], w[1:], arm, anti, back, False)
        assert_allclose(back, f, rtol=1e-12, atol=1e-12)
    # (13)-(14): rotors 1 and 3 lose 20 % and gain a bias; the wrench is the mix of the faulted rotors
    veh = _veh()
    sig = np.zeros(L.N_CH)
    sig[L.CH_ROTOR_EPS + 0] = sig[L.CH_ROTOR_EPS + 2] = 0.2
    sig[L.CH_ROTOR_BIAS + 0], sig[L.CH_ROTOR_BIAS + 2] = 0.1, -0.05
    rotors, out = np.empty(4), np.empty(4)
    tau = np.array([0.1, -0.2, 0.03])
    fn = np.empty(4)
    unmix(9.0, tau, veh[L.VEH_ARM], veh[L.VEH_ANTI_TORQUE], fn, False)
    rf = pack_rotor_faults(load_scenario("paper-a").faults)
    rotor_thrusts(fn, fn, 0.0, 0.0, 40.0, sig, rf, np.full(4, np.nan), veh, rotors)
    applied_wrench(9.0, tau, rotors, np.zeros(L.N_CH), veh, True, out)
    expect = fn * [0.8, 1, 0.8, 1] + [0.1, 0, -0.05, 0]
    assert_allclose(rotors, expect, rtol=1e-14)
    mixed = np.empty(4)
    mix(expect, veh[L.VEH_ARM], veh[L.VEH_ANTI_TORQUE], mixed, False)
    assert_allclose(out, mixed, rtol=1e-14)


def test_signal_expressions_parse_to_the_paper_terms():
    from vtolftc.model.signals import SignalBank

    expr = "0.4*sin(2*t + 0.2) - 0.4*exp(-0.3*t)"
    bank = SignalBank.build([parse_terms(expr, "x")], [0.0], [0.0])
    t = np.linspace(0, 50, 101)
    assert_allclose(bank.evaluate(t)[:, 0], 0.4 * np.sin(2 * t + 0.2) - 0.4 * np.exp(-0.3 * t), rtol=1e-14, atol=1e-15)
    onset = SignalBank.build([parse_terms("t", "x")], [30.0], [1.0])
    assert_allclose(onset.evaluate([10.0, 30.0, 35.0])[:, 0], [0.0, 0.0, 5.0])


def test_the_loop_evaluates_the_channels_up_to_the_last_with_terms():
    """The loop is given the bank's head (``SignalBank.head``): the channels up to the last one with terms.
    eval_channels writes those (an empty one before the last: 0) and leaves the tail as it is (the loop's
    buffers hold 0 there); a bank with no terms gives none. A run's log has every signal all the same, as
    the whole bank evaluates it."""
    from vtolftc.model.signals import SignalBank, eval_channels

    bank = SignalBank.build([[], parse_terms("2", "x"), [], parse_terms("t", "x"), []], [0.0] * 5, [0.0] * 5)
    assert bank.in_use() == 4
    terms, start, onset, since = bank.head()
    assert start.tolist() == bank.start[:5].tolist() and onset.shape == since.shape == (4,)
    out = np.full(5, np.nan)
    eval_channels(terms, start, onset, since, onset.shape[0], 3.0, out)
    assert out[0:4].tolist() == [0.0, 2.0, 0.0, 3.0] and np.isnan(out[4])
    assert bank.evaluate([3.0]).tolist() == [[0.0, 2.0, 0.0, 3.0, 0.0]]  # the whole bank, every channel written
    silent = SignalBank.build([[], []], [0.0] * 2, [0.0] * 2)
    assert silent.in_use() == 0 and silent.head()[2].shape == (0,)
    fault = load_scenario("quad-rotor-fault")  # rotor 1's loss of efficiency and bias, the wind (47)
    res = simulate(fault)
    want = build_bank(fault).evaluate(res.time)
    for name in ("rotor_eps", "rotor_bias", "d_f", "d_tau", "eps", "eps_tau"):
        got = res[name]
        first = {"rotor_eps": L.CH_ROTOR_EPS, "rotor_bias": L.CH_ROTOR_BIAS, "d_f": L.CH_D_F, "d_tau": L.CH_D_TAU,
                 "eps": L.CH_EPS, "eps_tau": L.CH_EPS_TAU}[name]  # fmt: skip
        width = 1 if got.ndim == 1 else got.shape[1]
        np.testing.assert_array_equal(got.reshape(len(res.time), width), want[:, first : first + width], err_msg=name)
    assert res["rotor_bias"][:, 0].any() and res["d_f"].any()


def test_a_fault_acts_from_its_onset_exactly_and_not_before():
    """A real fault (30 % thrust LoE, a bias, torque LoE) with onset 0.5 s: the log before 0.5 s is the
    nominal run's bit for bit, the applied thrust changes at the first logged instant at or after the
    onset, and a fault whose onset is past the horizon leaves the whole run nominal."""
    fault = ["faults.eps=0.3", "faults.T_d='0.2*sin(t)'", "faults.eps_tau=[0.2,0.1,0.3]"]
    a = simulate(quiet("paper-a", "sim.t_final=1", "sim.log_dt=0.01"), "baseline")
    b = simulate(quiet("paper-a", "sim.t_final=1", "sim.log_dt=0.01", "faults.onset=0.5", *fault), "baseline")
    late = simulate(quiet("paper-a", "sim.t_final=1", "sim.log_dt=0.01", "faults.onset=1.5", *fault), "baseline")
    t = a.time
    before = t < 0.5 - 1e-12
    assert_allclose(b.log[before], a.log[before], rtol=0, atol=0)
    k = int(np.argmax(~before))
    assert t[k] == 0.5 and abs(b["T_bar"][k] - a["T_bar"][k]) > 0.1 * a["T_bar"][k]  # (8) at the onset
    assert_allclose(b["eps"][k:], 0.3)
    assert_allclose(late.log, a.log, rtol=0, atol=0)
