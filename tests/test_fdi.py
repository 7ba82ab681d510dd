"""The rotor-loss detector of [fdi] (vtolftc.model.fdi): detection, isolation, no false alarms."""


import numpy as np
import pytest

from vtolftc import load_scenario, simulate
from vtolftc.base import records as L
from vtolftc.errors import ConfigError
from vtolftc.model.fdi import _expected, _measured_torque, baseline_every, lag_factors
from vtolftc.scenario.config import preset_names

# quad-rotor-fault-noisy's measurement stage (estimator-grade noise, gyro bias, 2 ms delay)
NOISY = [
    "sensors.model=noisy",
    "sensors.position_std=[0.02,0.02,0.03]",
    "sensors.velocity_std=[0.05,0.05,0.05]",
    "sensors.attitude_std=[0.0035,0.0035,0.0087]",
    "sensors.rate_std=[0.0055,0.0055,0.0055]",
    "sensors.gyro_bias=[0.001,-0.001,0.0005]",
    "sensors.delay=0.002",
    "sensors.seed=1",
]
HOVER = ["reference.kind=hover", "reference.position=[5,0,5]"]


def _lost(rotor, *extra, t_final=20.5):
    """quad-rotor-fault-sized with rotor ``rotor`` (0-based) lost at 20 s and nothing else wrong."""
    modes = ["'ok'"] * 4
    modes[rotor] = "'lost'"
    return load_scenario(
        "quad-rotor-fault-sized",
        [f"faults.rotor_mode=[{','.join(modes)}]", "faults.rotor_eps=[0,0,0,0]", "faults.rotor_bias=[0,0,0,0]",
         f"sim.t_final={t_final}", "metrics.settle_time=0.1", "fdi.model=on", *extra],
    )  # fmt: skip


@pytest.mark.parametrize("rotor", range(4))
@pytest.mark.parametrize("where", ["hover", "circle"])
def test_a_lost_rotor_is_detected_and_named_within_0_1_s_with_noisy_sensors(where, rotor):
    m = simulate(_lost(rotor, *NOISY, *(HOVER if where == "hover" else []))).metrics()
    assert m["fdi_rotors"] == [rotor + 1] and m["fdi_rotor"] == rotor + 1
    assert 0.0 < m["fdi_delay_s"] < 0.1
    assert m["fdi_false_alarm"] is False
    assert m["fdi_detected_t"] == pytest.approx(20.0 + m["fdi_delay_s"])


def _rotor_presets():
    return [p for p in preset_names() if load_scenario(p).actuators.model == "rotors"]


@pytest.mark.parametrize("preset", _rotor_presets())
def test_no_partial_fault_of_a_shipped_preset_triggers_it_and_every_complete_loss_is_named(preset):
    for extra in ([], NOISY):
        scn = load_scenario(preset, ["fdi.model=on", *extra])
        m = simulate(scn).metrics()
        lost = [j + 1 for j, mode in enumerate(scn.faults.rotor_mode) if mode == "lost"]
        assert m["fdi_rotors"] == lost, (preset, extra)
        assert m["fdi_false_alarm"] is False
        if lost:
            assert 0.0 < m["fdi_delay_s"] < 0.1
        else:
            assert m["fdi_detected_t"] is None and m["fdi_peak_share"] < scn.fdi.loss_threshold - 0.2


@pytest.mark.parametrize("preset", ["hexa-fault", "octo-fault"])
def test_a_hexa_and_an_octo_fly_through_their_losses_with_the_rotors_out_at_their_detection(preset):
    scn = load_scenario(preset, ["fdi.model=on"])
    m = simulate(scn).metrics()
    assert m["rotor_isolation"] == "detection"
    assert m["rotors_isolated"] == m["fdi_rotors"] == [j + 1 for j, mode in enumerate(scn.faults.rotor_mode)
                                                      if mode == "lost"]  # fmt: skip
    assert m["status"] == "completed" and m["pos_err_rms_settled"] < 0.05 and m["yaw_err_final"] < 0.05
    oracle = simulate(load_scenario(preset)).metrics()
    assert oracle["rotor_isolation"] == "oracle"
    assert m["pos_err_peak_after_fault"] > oracle["pos_err_peak_after_fault"]  # the detection delay costs a little


def test_two_adjacent_rotors_lost_at_once_are_named_as_a_pair_not_as_the_single_rotor_nearest_their_sum():
    named = simulate(load_scenario("octo-fault", ["fdi.model=on"])).metrics()
    assert named["fdi_rotors"] == [1, 2] and named["fdi_false_alarm"] is False
    # the single rotor between the pair's columns shows about 1.8 of its thrust missing, and before the
    # pair's shares reach the threshold it is the best hypothesis for a while: with a fast filter and a
    # short persistence only the upper bound on a single rotor's share keeps it from being named (and
    # the wrong expectations that follow name more)
    fast = ["fdi.model=on", "fdi.filter_time_constant=0.01", "fdi.persistence=0.01"]
    assert simulate(load_scenario("octo-fault", fast)).metrics()["fdi_rotors"] == [1, 2]
    loose = simulate(load_scenario("octo-fault", [*fast, "fdi.max_share=9"])).metrics()
    assert loose["fdi_false_alarm"] is True and loose["fdi_rotors"] != [1, 2]


def test_the_baseline_keeps_the_disturbance_torque_out_of_the_missing_share():
    # quad-rotor-fault-sized flies through (47)'s torque (up to 0.3 N m, slow): with the baseline each
    # lost rotor's missing share at its detection is 1 within 0.1; without, (47) shifts some by more
    shares = {}
    for base in (0.5, 0.0):
        shares[base] = [simulate(_lost(j, *HOVER, f"fdi.baseline_time_constant={base}")).metrics()["fdi_peak_share"]
                        for j in range(4)]  # fmt: skip
    assert all(abs(s - 1.0) < 0.1 for s in shares[0.5]), shares
    assert max(abs(s - 1.0) for s in shares[0.0]) > 0.1, shares


def test_the_baseline_follows_the_residual_of_before_the_loss_so_a_loss_shows_its_whole_share():
    # rotor 1 of quad-rotor-fault-sized loses 90 % of its thrust at 20 s (ftc, exact sensors): a baseline that
    # follows the residual of now takes in part of the loss's residual while the filter builds it up, so the
    # rotor shows 0.81 and is not named although the loss is above fdi.loss_threshold (0.85); following the
    # residual of 0.1 s ago it shows 0.88 and is named
    sets = ["faults.rotor_bias=[0,0,0,0]", "faults.rotor_eps=[0.9,0,0,0]", "faults.onset=20", "sim.t_final=21"]
    now = simulate(load_scenario("quad-rotor-fault-sized", [*sets, "fdi.baseline_delay=0"]), "ftc").metrics()
    assert now["fdi_rotors"] == [] and now["fdi_peak_share"] < 0.83
    late = simulate(load_scenario("quad-rotor-fault-sized", sets), "ftc").metrics()
    assert late["fdi_rotors"] == [1] and abs(late["fdi_peak_share"] - 0.9) < 0.03 and late["fdi_detected_t"] < 20.1


def test_the_baseline_delay_line_samples_whole_control_periods_and_at_least_the_delay():
    # 16 samples; every n control steps: n = ceil(delay / (16 h)), so 16 n h >= delay > 16 (n - 1) h
    assert [baseline_every(d, 1e-3) for d in (0.0, 0.001, 0.016, 0.0161, 0.032, 0.1)] == [0, 1, 1, 2, 2, 7]
    assert baseline_every(0.1, 2e-3) == 4 and baseline_every(0.1, 1e-4) == 63
    for d, h in ((0.1, 1e-3), (0.05, 2e-3), (0.3, 1e-4)):
        n = baseline_every(d, h)
        assert L.FDI_LINE_SLOTS * n * h >= d > L.FDI_LINE_SLOTS * (n - 1) * h


def test_the_measured_torque_is_7_solved_for_tau_with_the_body_rate_drag():
    """(7) solved for the torque over one period, by hand: J (w - om) / h + w_bar x J w_bar + D(w_bar), w_bar the
    mean rate, D the yaw drag of rotor-pair-loss (linear) and a quadratic one; without D a steady spin reads
    as the rotors making no yaw torque, and two opposite rotors lost read as less than lost."""
    from vtolftc.sim.packing import pack_model, pack_vehicle

    for sets in ([], ["vehicle.rate_drag_linear=[0,0,0]", "vehicle.rate_drag_quadratic=[1e-4,2e-4,6e-4]"]):
        scn = load_scenario("rotor-pair-loss", sets)
        v = scn.model_vehicle()
        veh = pack_model(pack_vehicle(scn.vehicle, scn.actuators, scn.isolates()), v)
        om, w, h = np.array([0.3, -0.2, 24.0]), np.array([0.31, -0.18, 24.05]), 1e-3
        out, wb = np.zeros(3), np.zeros(3)
        _measured_torque(w, om, veh, h, wb, out)
        m = 0.5 * (w + om)
        drag = (np.asarray(v.rate_drag_linear) + np.asarray(v.rate_drag_quadratic) * np.abs(m)) * m
        want = v.J @ (w - om) / h + np.cross(m, v.J @ m) + drag
        np.testing.assert_allclose(out, want, rtol=1e-12)
        assert abs(drag[2]) > 0.1 * abs(want[2])  # the drag is no rounding term here


def test_the_persistence_delays_the_detection_by_its_length():
    d = [simulate(_lost(0, *HOVER, f"fdi.persistence={p}")).metrics()["fdi_delay_s"] for p in (0.02, 0.05)]
    assert d[1] - d[0] == pytest.approx(0.03, abs=0.002)


def test_a_rotor_expected_to_make_less_than_min_expected_of_hover_is_not_judged():
    m = simulate(_lost(0, *HOVER, "fdi.min_expected=3")).metrics()  # T/W 2.5: no rotor ever expected at 3x hover
    assert m["fdi_detected_t"] is None


def test_the_expected_thrust_is_the_exact_mean_of_the_lagged_rotor_over_the_period():
    h = 0.002
    sim = np.zeros(L.N_SIM)
    for i, tc in enumerate((0.03, 0.08)):  # spinning up, down
        sim[L.SIM_FDI_LAG + i], sim[L.SIM_FDI_LAG_MEAN + i] = lag_factors(tc, h)
    held = np.zeros(L.MAX_ROTORS)
    held[:2] = (3.0, 0.5)  # rotor 0 spins up towards 3 N, rotor 1 down towards 0.5 N
    fe = np.zeros(L.MAX_ROTORS)
    fe[:2] = (1.0, 2.0)
    rf = np.zeros(L.N_RF)
    means = np.zeros(L.MAX_ROTORS)
    _expected(np.full(L.MAX_ROTORS, 7.0), sim, 2, fe, held, rf, means)
    s = np.linspace(0.0, h, 20_001)
    for j, (c, f0, tc) in enumerate([(3.0, 1.0, 0.03), (0.5, 2.0, 0.08)]):
        f = c + (f0 - c) * np.exp(-s / tc)
        assert means[j] == pytest.approx(np.trapezoid(f, s) / h, rel=1e-9)
        assert fe[j] == pytest.approx(f[-1], rel=1e-12)
    assert held[0] == 7.0  # the new command is held over the next period
    rf[L.RF_MODE + 1] = 3  # a rotor named lost is expected to make nothing
    _expected(np.full(L.MAX_ROTORS, 7.0), sim, 2, fe, held, rf, means)
    assert means[1] == 0.0 and means[0] > 0.0
    assert lag_factors(0.0, h) == (0.0, 0.0)  # without lag the rotor is at its command: the mean is it


@pytest.mark.parametrize(
    "sets, field",
    [
        (["fdi.model=on", "actuators.model=ideal"], "fdi.model"),
        (["actuators.isolate=detection"], "actuators.isolate"),
        (["fdi.model=on", "fdi.persistence=0.0001"], "fdi.persistence"),
    ],
)
def test_a_detector_that_cannot_work_is_refused_naming_the_key(sets, field):
    with pytest.raises(ConfigError) as e:
        load_scenario("hexa-fault", sets)
    assert e.value.field == field


def test_a_rotor_lost_before_the_detector_arms_is_warned_of_and_named_once_it_may_judge_from_the_start():
    """fdi.arm_time: a loss before it is warned of (the baseline takes it in: rotor-loss lost at 0.5 s is never
    named); no warning at or after it, or where no detector runs; with the detector judging from 0, a rotor lost
    at 0 s is named within 0.1 s and the vehicle held."""

    def lost_early(*sets):
        return [w for w in load_scenario("rotor-loss", list(sets)).warnings() if "fdi.arm_time" in w]

    (w,) = lost_early("faults.onset=0.5")
    assert w.startswith("rotor 1 is lost at 0.5 s, before fdi.arm_time = 1 s") and "fdi.arm_time <= 0.5" in w
    assert lost_early("faults.onset=1") == lost_early("faults.onset=0.5", "fdi.arm_time=0.5") == []
    assert lost_early("faults.onset=0.5", "controller.name=rftc") == []  # no detector runs for rftc
    late = simulate(load_scenario("rotor-loss", ["faults.onset=0.5", "sim.t_final=3"]))
    assert late.metrics()["fdi_detected_t"] is None  # what the warning is about
    r = simulate(load_scenario("rotor-loss", ["faults.onset=0", "fdi.arm_time=0", "sim.t_final=3"]))
    m = r.metrics()
    assert r.status.ok and m["fdi_rotor"] == 1 and m["fdi_detected_t"] < 0.1
    assert np.abs(r["p"] - [0.0, 0.0, 2.0]).max() < 0.5
