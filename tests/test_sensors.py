"""The measurement stage: off, bit for bit the exact-state runs; on, noise of the stated size from
(seed, step, channel) alone, a body-frame attitude error, the gyro bias, and a delay of whole periods."""

import numpy as np
import pytest

from vtolftc import ConfigError, Controller, load_scenario, simulate
from vtolftc.model.sensors import gauss, measure, pack_sensors
from vtolftc.sim import records as L
from vtolftc.sim.packing import pack_sim


def test_exact_model_ignores_every_sensor_figure_bit_for_bit():
    sets = ["sim.t_final=3", "sensors.position_std=[1,1,1]", "sensors.delay=0.01", "sensors.seed=4"]
    assert np.array_equal(simulate(load_scenario("practical-b", sets)).log,
                          simulate(load_scenario("practical-b", ["sim.t_final=3"])).log)  # fmt: skip


def test_the_generator_is_a_standard_normal_per_channel_and_reproducible():
    k = np.arange(40_000)
    a = np.array([gauss(7.0, float(i), 0.0) for i in k])
    b = np.array([gauss(7.0, float(i), 1.0) for i in k])
    assert abs(a.mean()) < 0.02 and abs(a.std() - 1.0) < 0.015  # 40k samples: 5 sigma bounds
    assert abs(np.corrcoef(a, b)[0, 1]) < 0.025  # channels independent
    assert abs(np.corrcoef(a[1:], a[:-1])[0, 1]) < 0.025  # steps independent
    assert gauss(7.0, 5.0, 0.0) == a[5] and gauss(8.0, 5.0, 0.0) != a[5]


def test_a_measurement_has_the_stated_sizes_and_rotates_in_the_body_frame():
    scn = load_scenario("practical-b", ["sensors.model='noisy'", "sensors.position_std=[0.1,0.2,0.3]",
                                        "sensors.attitude_std=[0.01,0,0]", "sensors.gyro_bias=[0.5,0,0]"])  # fmt: skip
    sim = pack_sim(scn.sim, 0.0, 0)
    pack_sensors(scn.sensors, scn.sim.control_dt, sim)
    x = Controller.from_scenario(scn).initial_state()
    x[L.X_Q : L.X_Q + 4] = [np.cos(0.3), 0.0, 0.0, np.sin(0.3)]  # yawed 0.6 rad
    out = np.empty(L.N_X)
    p, roll, w = [], [], []
    for k in range(20_000):
        measure(x, sim, float(k), out)
        p.append(out[0:3] - x[0:3])
        qw, qx, qy, qz = out[L.X_Q : L.X_Q + 4]
        d = np.array([qw, qx, qy, qz])
        # body-frame error: q^-1 (x) q_meas, its vector part ~ half the rotation
        q0 = x[L.X_Q : L.X_Q + 4]
        e = np.array([q0[0] * d[1] - q0[1] * d[0] - q0[2] * d[3] + q0[3] * d[2],
                      q0[0] * d[2] + q0[1] * d[3] - q0[2] * d[0] - q0[3] * d[1],
                      q0[0] * d[3] - q0[1] * d[2] + q0[2] * d[1] - q0[3] * d[0]])  # fmt: skip
        roll.append(2 * e)
        w.append(out[L.X_W : L.X_W + 3] - x[L.X_W : L.X_W + 3])
    p, roll, w = np.array(p), np.array(roll), np.array(w)
    np.testing.assert_allclose(p.std(axis=0), [0.1, 0.2, 0.3], rtol=0.03)
    assert roll[:, 0].std() == pytest.approx(0.01, rel=0.03) and np.abs(roll[:, 1:]).max() < 1e-12
    np.testing.assert_allclose(w.mean(axis=0), [0.5, 0, 0], atol=1e-12)  # bias, no rate noise


def test_a_delay_hands_the_law_the_state_of_d_periods_before():
    """No noise, 3 ms delay: the thrust logged at step k is the law stepped on the state logged at k - 3."""
    sets = ["sim.t_final=0.2", "sim.log_dt=0.001", "sensors.model='noisy'", "sensors.delay=0.003"]
    scn = load_scenario("practical-b", sets)
    r = simulate(scn)
    ctrl = Controller.from_scenario(load_scenario("practical-b", sets[:2]))
    states = np.column_stack([r["p"], r["v"], r["q"], r["omega"]])
    for k in range(60):
        cmd = ctrl.step(r.time[k], states[max(k - 3, 0)])
        assert cmd.thrust == r["T_n"][k]


def test_bad_sensor_figures_are_named():
    with pytest.raises(ConfigError, match="sensors.position_std"):
        load_scenario("practical-b", ["sensors.position_std=[0.1,-0.1,0]"])
    with pytest.raises(ConfigError, match="sensors.delay"):
        load_scenario("practical-b", ["sensors.delay=0.0015"])  # not a whole number of 1 ms periods
    with pytest.raises(ConfigError, match="sensors.delay"):
        load_scenario("practical-b", ["sensors.delay=0.2"])  # beyond 50 periods
    with pytest.raises(ConfigError, match="sensors.seed"):
        load_scenario("practical-b", ["sensors.seed=1.5"])


def test_noisy_presets_chatter_where_the_exact_ones_do_not():
    """practical-a-noisy: the law completes but its torque increments per 1 ms step grow from
    millinewton-metres to tens of N m (chattering); the sized law on airframe-fault keeps them small."""
    exact = simulate(load_scenario("practical-a", ["sim.t_final=45"])).metrics()
    noisy = simulate(load_scenario("practical-a-noisy", ["sim.t_final=45"])).metrics()
    assert noisy["status"] == "completed"
    assert min(noisy["torque_increment_rms_after_1s"][:2]) > 1000 * max(exact["torque_increment_rms_after_1s"][:2])
    sized = simulate(load_scenario("airframe-fault", [f"sensors.{k}" for k in (
        "model='noisy'", "position_std=[0.02,0.02,0.03]", "velocity_std=[0.05,0.05,0.05]",
        "attitude_std=[0.0035,0.0035,0.0087]", "rate_std=[0.0055,0.0055,0.0055]", "delay=0.002")])).metrics()  # fmt: skip
    assert sized["status"] == "completed" and sized["pos_err_rms_settled"] < 0.01
    assert max(sized["torque_increment_rms_after_1s"]) < 0.2 and sized["rotor_saturation_fraction"] < 0.01
