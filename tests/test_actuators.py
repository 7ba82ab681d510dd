"""The actuator stage: allocation with priorities and limits, rotor lag, rotor faults."""

import math

import numpy as np
import pytest
from numpy.testing import assert_allclose

from vtolftc import load_scenario, simulate
from vtolftc.model.actuators import ROTOR_HOLD, ROTOR_LOST, ROTOR_STUCK, allocate, mix, rotor_thrusts, unmix
from vtolftc.sim import records as L
from vtolftc.sim.packing import pack_rotor_faults, pack_vehicle

ARM, ANTI, F_MIN, F_MAX = 0.225, 0.0383, 0.0, 5.0


def _allocate(thrust, tau):
    f, un, work = np.empty(4), np.empty(4), np.empty(4)
    cut = allocate(thrust, np.asarray(tau, dtype=float), ARM, ANTI, F_MIN, F_MAX, f, un, work, False)
    return f, un, cut


def _mixed(f):
    w = np.empty(4)
    mix(f, ARM, ANTI, w, False)
    return w


def test_allocator_never_exceeds_a_limit_and_reports_the_rest(rng):
    for _ in range(2000):
        thrust = rng.uniform(-5.0, 30.0)
        tau = rng.normal(0.0, 1.0, 3) * rng.choice([0.01, 0.3, 3.0, 300.0])
        f, un, cut = _allocate(thrust, tau)
        assert np.all(f >= F_MIN) and np.all(f <= F_MAX)
        assert_allclose(un, np.array([thrust, *tau]) - _mixed(f), atol=1e-12)
        # thrust first: whatever the torque, the thrust is what could be had of it
        assert math.isclose(_mixed(f)[0], min(max(thrust, 4 * F_MIN), 4 * F_MAX), abs_tol=1e-9)
        # roll/pitch are scaled as one: the produced (tau_x, tau_y) is parallel to the desired one
        got = _mixed(f)[1:3]
        assert abs(got[0] * tau[1] - got[1] * tau[0]) <= 1e-9 * max(1.0, np.abs(tau).max() ** 2)
        assert got @ tau[:2] >= -1e-12
        if not cut:
            assert_allclose(un, 0.0, atol=1e-9)


def test_allocator_round_trips_every_unsaturated_wrench(rng):
    for _ in range(500):
        f0 = rng.uniform(F_MIN + 0.2, F_MAX - 0.2, 4)
        w = _mixed(f0)
        f, un, cut = _allocate(w[0], w[1:])
        assert not cut
        assert_allclose(f, f0, rtol=0, atol=1e-12)
        assert_allclose(un, 0.0, atol=1e-12)
        back = np.empty(4)
        unmix(w[0], w[1:], ARM, ANTI, back, False)
        assert_allclose(back, f0, atol=1e-12)


def test_yaw_is_given_up_before_roll_and_pitch():
    # hover thrust with a feasible roll torque and an impossible yaw torque
    f, un, cut = _allocate(10.0, [0.3, 0.0, 5.0])
    got = _mixed(f)
    assert cut
    assert math.isclose(got[0], 10.0, abs_tol=1e-12) and math.isclose(got[1], 0.3, abs_tol=1e-12)
    assert 0.0 < got[3] < 5.0 and math.isclose(un[3], 5.0 - got[3], abs_tol=1e-12)
    # at full thrust there is no room left: roll and pitch are cut, the thrust is kept
    f, un, cut = _allocate(4 * F_MAX, [0.3, 0.2, 0.0])
    assert cut and np.allclose(f, F_MAX, atol=1e-12)
    assert_allclose(un[1:3], [0.3, 0.2], atol=1e-12)


def _rotor(f_cmd, f_act, decay, t, sig, rf, held, veh, decay_down=None):
    out = np.empty(4)
    down = decay if decay_down is None else decay_down
    rotor_thrusts(np.asarray(f_cmd, float), np.asarray(f_act, float), decay, down, t, sig, rf, held, veh, out)
    return out


def _veh(model="rotors"):
    scn = load_scenario("quad-rotor-fault", [f"actuators.model='{model}'"])
    return pack_vehicle(scn.vehicle, scn.actuators), scn


def test_rotor_lag_is_the_exact_first_order_response():
    veh, scn = _veh()
    rf = pack_rotor_faults(load_scenario("paper-a").faults)
    sig = np.zeros(L.N_CH)
    tc = scn.actuators.time_constant
    for t in (0.0, 0.004, 0.03, 0.2):
        got = _rotor(
            [3.0, 1.0, 2.0, 4.0], [1.0, 1.0, 3.0, 0.5], math.exp(-t / tc), 0.0, sig, rf, np.full(4, np.nan), veh
        )
        expect = np.array([3.0, 1.0, 2.0, 4.0]) + (np.array([1.0, 1.0, 3.0, 0.5]) - [3.0, 1.0, 2.0, 4.0]) * math.exp(
            -t / tc
        )
        assert_allclose(got, expect, rtol=1e-15)


def test_loss_of_efficiency_scales_the_rotor_exactly_and_faults_start_at_their_onset():
    veh, _ = _veh("ideal")
    rf = pack_rotor_faults(load_scenario("paper-a").faults)
    rf[L.RF_ONSET : L.RF_ONSET + 4] = [1.0, 1.0, 5.0, 1.0]
    sig = np.zeros(L.N_CH)
    sig[L.CH_ROTOR_EPS : L.CH_ROTOR_EPS + 4] = [0.4, 0.0, 0.25, 0.0]
    sig[L.CH_ROTOR_BIAS + 1] = -0.1
    f = np.array([2.0, 2.5, 3.0, 1.5])
    got = _rotor(f, f, 0.0, 2.0, sig, rf, np.full(4, np.nan), veh)
    assert_allclose(got, [0.6 * 2.0, 2.5 - 0.1, 0.75 * 3.0, 1.5], rtol=1e-15)


@pytest.mark.parametrize("mode", [ROTOR_STUCK, ROTOR_HOLD, ROTOR_LOST])
def test_locked_rotor_modes(mode):
    veh, _ = _veh()
    rf = pack_rotor_faults(load_scenario("paper-a").faults)
    rf[L.RF_MODE + 2] = mode
    rf[L.RF_VALUE + 2] = 1.7
    rf[L.RF_ONSET + 2] = 1.0
    sig = np.zeros(L.N_CH)
    held = np.array([np.nan, np.nan, 2.9, np.nan])
    f = np.array([2.0, 2.5, 3.0, 1.5])
    before = _rotor(f, f, 0.0, 0.5, sig, rf, held, veh)
    after = _rotor(f, f, 0.0, 1.5, sig, rf, held, veh)
    assert_allclose(before, f)
    assert after[2] == {ROTOR_STUCK: 1.7, ROTOR_HOLD: 2.9, ROTOR_LOST: 0.0}[mode]
    assert_allclose(after[[0, 1, 3]], f[[0, 1, 3]])


def _short_rotor_run(*sets):
    base = ["sim.t_final=3", "faults.rotor_eps=[0,0,0,0]", "faults.rotor_bias=[0,0,0,0]", "faults.onset=1"]
    return simulate(load_scenario("quad-rotor-fault", base + list(sets)))


def test_a_stuck_rotor_holds_its_value_in_a_run():
    r = _short_rotor_run("faults.rotor_mode=['ok','stuck','ok','ok']", "faults.rotor_stuck_value=[0,2.4,0,0]")
    t, f = r.time, r["rotor_thrust"]
    assert np.all(f[t >= 1.0, 1] == 2.4)
    assert np.ptp(f[t < 1.0, 1]) > 0.01  # it moved before the onset
    assert r.status.label == "completed"


def test_a_rotor_held_in_place_keeps_the_thrust_it_had_at_onset():
    r = _short_rotor_run("faults.rotor_mode=['hold','ok','ok','ok']")
    t, f = r.time, r["rotor_thrust"]
    after = f[t >= 1.0, 0]
    assert np.all(after == after[0])
    k = int(np.searchsorted(t, 1.0))
    assert abs(after[0] - f[k - 1, 0]) < 0.2  # the value it had just before, within one log period


def test_a_lost_rotor_produces_nothing_and_loss_of_efficiency_is_exact_in_a_run():
    r = _short_rotor_run("faults.rotor_mode=['ok','ok','ok','lost']")
    assert np.all(r["rotor_thrust"][r.time >= 1.0, 3] == 0.0)
    # the paper's mixer (no limits, no lag): the produced thrust is (1 - eps) f + f_d of the command exactly
    r = simulate(load_scenario("quad-rotor-fault", ["actuators.model='ideal'", "sim.t_final=22", "sim.log_dt=0.001"]))
    assert r.status.label == "completed"
    t, f, cmd = r.time, r["rotor_thrust"], r["rotor_cmd"]
    bias = -0.1 + 0.05 * np.sin(10 * t)
    after = t >= 20.0
    assert_allclose(f[after, 0], 0.6 * cmd[after, 0] + bias[after], rtol=0, atol=1e-12)
    assert_allclose(f[:, 1:], cmd[:, 1:], rtol=0, atol=0)
    assert_allclose(f[~after, 0], cmd[~after, 0], rtol=0, atol=0)


def test_rotor_limits_hold_over_a_whole_run():
    r = simulate(load_scenario("quad-rotor-fault", ["sim.t_final=25"]))
    a = r.scenario.actuators
    f_max = a.f_max(r.scenario.vehicle)
    s = r.stats
    assert s[L.STAT_FCMD_MIN : L.STAT_FCMD_MIN + 4].min() >= a.f_min
    assert s[L.STAT_FCMD_MAX : L.STAT_FCMD_MAX + 4].max() <= f_max
    assert s[L.STAT_ROTOR_MIN : L.STAT_ROTOR_MIN + 4].min() >= a.f_min
    assert s[L.STAT_ROTOR_MAX : L.STAT_ROTOR_MAX + 4].max() <= f_max
    m = r.metrics()
    assert 0.0 <= m["rotor_saturation_fraction"] <= 1.0 and m["rotor_utilisation_max"] <= 1.0


def test_plain_python_matches_the_compiled_rotor_stage(tmp_path):
    """NUMBA_DISABLE_JIT=1 runs the same code: allocation, lag, LoE, bias and a held rotor, practical law."""
    import os
    import subprocess
    import sys

    sets = [
        "sim.t_final=0.4",
        "sim.log_dt=0.001",
        "faults.onset=0.1",
        "faults.rotor_mode=['ok','hold','ok','ok']",
        "controller.thrust_max_g=1.5",  # the allocator and the force limit both act in the first steps
    ]
    code = (
        "import sys, numpy as np; from vtolftc import load_scenario, simulate;"
        f"r = simulate(load_scenario('quad-rotor-fault', {sets!r})); np.save(sys.argv[1], r.log)"
    )
    out = tmp_path / "plain.npy"
    env = dict(os.environ, NUMBA_DISABLE_JIT="1")
    subprocess.run([sys.executable, "-c", code, str(out)], check=True, env=env)
    fast = simulate(load_scenario("quad-rotor-fault", sets))
    assert fast.status.label == "completed" and fast.stats[L.STAT_SAT_STEPS] > 0
    assert_allclose(fast.log, np.load(out), rtol=1e-9, atol=1e-9)


@pytest.mark.parametrize("params", ["crazyflie_params", "hummingbird_params"])
def test_x_layout_mixer_is_rotorpys_allocation_matrix(params, rng):
    """The "x" mixer against RotorPy's own f_to_TM of its stock vehicles, and its inverse."""
    pytest.importorskip("rotorpy")
    import importlib

    qp = importlib.import_module(f"rotorpy.vehicles.{params}").quad_params
    pos = np.array([qp["rotor_pos"][k] for k in ("r1", "r2", "r3", "r4")])
    arm = float(np.linalg.norm(pos[0, :2]))
    anti = qp["k_m"] / qp["k_eta"]
    f_to_tm = np.vstack([np.ones(4), np.cross(pos, [0, 0, 1])[:, :2].T, anti * np.asarray(qp["rotor_directions"])])
    for _ in range(50):
        f = rng.uniform(0.0, 1.0, 4)
        w = np.zeros(4)
        mix(f, arm, anti, w, True)
        np.testing.assert_allclose(w, f_to_tm @ f, rtol=1e-12, atol=1e-15)
        back = np.zeros(4)
        unmix(w[0], w[1:], arm, anti, back, True)
        np.testing.assert_allclose(back, f, rtol=1e-10, atol=1e-12)
        g, un, work = np.zeros(4), np.zeros(4), np.zeros(4)
        assert not allocate(w[0], w[1:].copy(), arm, anti, 0.0, 1.0, g, un, work, True)  # it fits: exact
        np.testing.assert_allclose(g, f, rtol=1e-9, atol=1e-12)
