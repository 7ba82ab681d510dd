"""ftc: a rotor lost completely, detected, isolated and flown on (relaxed hover on three rotors, reallocation on
six); the relaxed hover's equilibrium against a hand computation, its stability, the bounds `check` prints."""

import math

import numpy as np
import pytest

from vtolftc import Controller, load_scenario, simulate
from vtolftc.control import ftc, relaxed_hover
from vtolftc.model import airframe
from vtolftc.model.actuators import ALLOC_WORK, allocate_matrix
from vtolftc.sim.packing import pack_vehicle
from vtolftc.studies import rotor_loss

LOST = ['"lost"', '"ok"', '"ok"', '"ok"']


def _mode(j: int, n: int = 4) -> str:
    modes = ['"ok"'] * n
    modes[j] = '"lost"'
    return "faults.rotor_mode=[" + ",".join(modes) + "]"


def _after_loss(res, scn):
    """Over the run after the first onset: the lowest altitude below the reference [m], the rotor commands' range."""
    t = res.time
    a = t >= scn.faults.first_onset()
    dz = float((res["p"][a, 2] - res["p_r"][a, 2]).min())
    cmd = res["rotor_cmd"][a]
    return dz, float(cmd.min()), float(cmd.max())


# ---- the equilibrium -------------------------------------------------------------------------


def test_equilibrium_without_drag_is_the_hand_computed_one():
    """The x-quad of rotor-loss without yaw drag, rotor 1 (front right) lost. By symmetry f2 = f4 = a, f3 = b and
    n_x = n_y; no drag: the yaw torque C (b - 2a) must vanish, b = 2a; (RH2): 4 a n_z = m g; (RH1)'s roll row:
    (J_z - J_p) s^2 n_z n_y = tau_x = -c b (c = D / sqrt 2), at the spin bound s (the least squared thrusts
    want the least tilt, the fastest spin). A fixed point in n_z, computed here by hand."""
    v = load_scenario("rotor-loss", ["vehicle.rate_drag_linear=[0,0,0]"]).vehicle
    s_max = 30.0
    c = v.arm / math.sqrt(2.0)
    jp, jz = v.J[0, 0], v.J[2, 2]
    mg = v.mass * v.gravity
    nz = 1.0
    for _ in range(100):
        nx = -c * mg / (2.0 * (jz - jp) * s_max**2 * nz**2)
        nz = math.sqrt(1.0 - 2.0 * nx * nx)
    a = mg / (4.0 * nz)
    eq = relaxed_hover.equilibrium(v, 0, 0.0, 5.2115625, s_max)
    np.testing.assert_allclose(eq.f, [0.0, a, 2.0 * a, a], rtol=1e-6, atol=1e-9)
    np.testing.assert_allclose(eq.axis, [nx, nx, nz], atol=1e-6)
    assert abs(abs(eq.spin) - s_max) < 1e-6 and eq.residual < 1e-9


@pytest.mark.parametrize(
    "preset, sets",
    [
        ("rotor-loss", []),
        ("hummingbird-rotor-loss", []),
        ("rotor-loss", ["vehicle.layout=plus", "vehicle.rotor_inertia=3e-5", "vehicle.thrust_coefficient=1.2e-5"]),
        ("rotor-loss", ["vehicle.rate_drag_linear=[0,0,0]", "vehicle.rate_drag_quadratic=[0,0,2e-4]"]),
    ],
)
def test_equilibrium_solves_the_hover_equations_within_the_limits(preset, sets):
    """Yaw drag, rotor inertia (the gyroscopic torque), quadratic drag, the plus layout: for every rotor, (7) with
    omega' = 0 and the averaged (5) hold at the equilibrium, the spin is within its bound and the thrusts within
    [f_min, f_max]; the rotor lost makes nothing."""
    scn = load_scenario(preset, sets)
    v, act = scn.vehicle, scn.actuators
    f_max = act.f_max(v)
    for lost in range(4):
        eq = relaxed_hover.equilibrium(v, lost, act.f_min, f_max, 30.0)
        r = relaxed_hover.residuals(v, eq.f, eq.omega)
        assert np.abs(r).max() < 1e-8 * v.mass * v.gravity
        assert eq.f[lost] == 0.0 and eq.spin <= 30.0 + 1e-9
        assert np.all(eq.f >= act.f_min - 1e-12) and np.all(eq.f <= f_max + 1e-12)
        assert eq.axis[2] > 0.9


def test_the_thrust_to_weight_bounds():
    """The spin-up bound of a quadrotor (plus or x) is 2: with no roll or pitch torque only the pair whose torques
    cancel carries thrust. The hover bound: a relaxed hover exists just above it, none just below."""
    for layout in ("x", "plus"):
        v = load_scenario("rotor-loss", [f"vehicle.layout={layout}"]).vehicle
        for lost in range(4):
            assert rotor_loss.spin_up_bound(v, lost) == pytest.approx(2.0, rel=1e-9)
    v = load_scenario("rotor-loss").vehicle
    bound = relaxed_hover.tw_bound(v, 0, 0.0, 30.0)
    hover = v.mass * v.gravity / 4
    assert 1.0 < bound < 2.0
    assert relaxed_hover.equilibrium(v, 0, 0.0, 1.01 * bound * hover, 30.0) is not None
    assert relaxed_hover.equilibrium(v, 0, 0.0, 0.99 * bound * hover, 30.0) is None


@pytest.mark.parametrize("preset", ["rotor-loss", "airframe-fault", "hummingbird-fault", "quad-rotor-fault-sized"])
def test_ftcs_attitude_loop_is_stable_about_every_rotors_hover(preset):
    """Each preset quadrotor with rotors: ftc's attitude loop, linearised about each rotor's relaxed hover with the
    rotors' lag, has every eigenvalue in the left half-plane, and the spin settles by itself with the axis held."""
    scn = load_scenario(preset, ["vehicle.rate_drag_linear=[0,0,2.75e-3]"])
    table = rotor_loss.of_scenario(scn)
    for h in table[0]:
        assert h.exists and h.eig_max < -0.5 and h.spin_rate > 0.1, h
    text = "\n".join(rotor_loss.lines(scn, table))
    assert text.count("survivable") == 4 and "not survivable" not in text


def test_check_says_the_crazyflie_cannot_survive_a_rotor_loss():
    """crazyflie-fault has T/W 1.95, below the spin-up bound 2 and with no relaxed hover at a spin the law allows:
    `check` says so, for every rotor."""
    scn = load_scenario("crazyflie-fault")
    table = rotor_loss.of_scenario(scn)
    rows, spin_up, _ = table
    assert not any(h.exists for h in rows) and min(spin_up) == pytest.approx(2.0)
    assert "\n".join(rotor_loss.lines(scn, table)).count("not survivable") == 4


def test_two_opposite_rotors_need_the_spin_the_yaw_drag_sets():
    """rotor-loss's opposite pairs (1-3, 2-4 of the x layout, each spinning one way): the two rotors left make a
    yaw torque C m g that only the yaw drag balances, at C m g / k_z = 116 rad/s, beyond the law's spin bound
    and a 2000 deg/s gyro; without yaw drag, at no spin."""
    v = load_scenario("rotor-loss").vehicle
    pairs = rotor_loss.opposing_pairs(v)
    assert [(j, k) for j, k, _ in pairs] == [(0, 2), (1, 3)]
    assert all(s == pytest.approx(v.anti_torque * v.mass * v.gravity / 2.75e-3) for _, _, s in pairs)
    assert all(math.isinf(s) for _, _, s in rotor_loss.opposing_pairs(
        load_scenario("rotor-loss", ["vehicle.rate_drag_linear=[0,0,0]"]).vehicle))  # fmt: skip


# ---- two opposite rotors lost -----------------------------------------------------------------


@pytest.mark.parametrize("drag", ["rate_drag_linear", "rate_drag_quadratic"])
def test_pair_equilibrium_is_the_hand_computed_one(drag):
    """rotor-loss's x quad (J_xx = J_yy) without rotors 1 and 3: by symmetry the axis is body z and rotors 2 and 4
    share the weight, f = m g / 2; the two make the yaw torque 2 B_z,2 f = -C m g, which the yaw drag alone
    balances: k_1 s = -C m g (linear), k_2 |s| s = -C m g (quadratic)."""
    k = 1.28e-2 if drag == "rate_drag_linear" else 5e-4
    v = load_scenario("rotor-loss", [f"vehicle.{drag}=[0,0,{k}]"] + (
        ["vehicle.rate_drag_linear=[0,0,0]"] if drag != "rate_drag_linear" else [])).vehicle  # fmt: skip
    mg = v.mass * v.gravity
    cmg = v.anti_torque * mg
    s = -cmg / k if drag == "rate_drag_linear" else -math.sqrt(cmg / k)
    eq = relaxed_hover.pair_equilibrium(v, (0, 2), 0.0, 5.2115625, 30.0)
    np.testing.assert_allclose(eq.f, [0.0, mg / 2, 0.0, mg / 2], rtol=1e-9, atol=1e-12)
    np.testing.assert_allclose(eq.omega, [0.0, 0.0, s], rtol=1e-9, atol=1e-9)
    assert eq.residual < 1e-12 and eq.lost == (0, 2)
    assert relaxed_hover.pair_equilibrium(v, (0, 2), 0.0, 5.2115625, 0.9 * abs(s)) is None  # beyond the spin bound
    assert relaxed_hover.pair_equilibrium(v, (0, 2), 0.0, 0.99 * mg / 2, 30.0) is None  # beyond the rotors' limit


def test_pair_equilibrium_of_an_unsymmetric_frame_solves_the_hover_equations():
    """J_xx != J_yy and a plus layout: no closed form; the solution makes (RH1)-(RH2) vanish within the limits."""
    scn = load_scenario("rotor-loss", ["vehicle.inertia=[4.0e-3,5.5e-3,8.8e-3]", "vehicle.layout=plus",
                                       "vehicle.rate_drag_linear=[0,0,1.28e-2]"])  # fmt: skip
    v, act = scn.vehicle, scn.actuators
    for lost in relaxed_hover.opposite_pairs(v):
        eq = relaxed_hover.pair_equilibrium(v, lost, act.f_min, act.f_max(v), 30.0)
        assert np.max(np.abs(relaxed_hover.residuals(v, eq.f, eq.omega))) < 1e-9
        assert eq.f[list(lost)].tolist() == [0.0, 0.0] and 0.0 < eq.f.max() <= act.f_max(v)


@pytest.mark.parametrize("preset", ["rotor-loss", "airframe-fault", "hummingbird-fault", "quad-rotor-fault-sized"])
def test_the_pair_law_is_stable_about_each_pairs_hover(preset):
    """Each preset quadrotor with rotors, given the yaw drag that sets a 20 rad/s spin on two rotors: ftc's LQR
    about each opposite pair's relaxed hover, linearised with the rotors' lag, has every eigenvalue in the left
    half-plane, and `check` calls both pairs survivable."""
    v = load_scenario(preset).vehicle
    k = v.anti_torque * v.mass * v.gravity / 20.0
    scn = load_scenario(preset, [f"vehicle.rate_drag_linear=[0,0,{k}]"])
    pairs = rotor_loss.pairs_of(scn)
    assert len(pairs) == 2 and all(p.exists and p.eig_max < -0.5 for p in pairs), pairs
    assert all(abs(abs(p.spin) - 20.0) < 0.5 for p in pairs)
    text = "\n".join(rotor_loss.lines(scn, rotor_loss.of_scenario(scn)))
    assert text.count("lost: spin") == 2 and "ftc does not fly it" not in text


def test_relaxed_hovers_rate_gain_counts_the_measurements_delay():
    # k_w = 1.25 / (rotor lag + control period + measurement delay), by hand; rotor-loss-noisy with a 20 ms old
    # measurement: sized without the delay the three-rotor hover drifted to 8 m settled RMS
    scn = load_scenario("rotor-loss-noisy", ["sensors.delay=0.02"])
    assert scn.measurement_delay() == 0.02 and load_scenario("rotor-loss").measurement_delay() == 0.0
    k_n, k_w = ftc.gains(scn.controller, 0.001, scn.actuators, scn.measurement_delay())
    assert k_w == pytest.approx(1.25 / (0.03 + 0.001 + 0.02)) and k_n == pytest.approx(k_w / 5.0)
    m = simulate(scn).metrics()
    assert m["fdi_rotors"] == [1] and m["pos_err_rms_settled"] < 0.1 and m["pos_err_peak_after_fault"] < 2.5


def test_a_pair_lost_on_rotors_that_brake_slowly_is_held():
    # rotor-pair-loss on rotors that spin up in 30 ms and down in 150 ms: the pair's LQR designed on the
    # spin-up lag lost the vehicle (settled RMS 11 m); on the slower lag it holds
    m = simulate(load_scenario("rotor-pair-loss", ["actuators.time_constant_down=0.15"])).metrics()
    assert m["fdi_rotors"] == [1, 3] and m["pos_err_peak_after_fault"] < 0.3 and m["pos_err_rms_settled"] < 0.1


def test_the_compiled_pair_law_is_the_designs_linear_law():
    """ftc's compiled pair_torque at states off the hover is u_bar - K (z - z_bar) of the design
    (relaxed_hover.pair_law), the thrust estimates of its state included."""
    from vtolftc.base import records as L
    from vtolftc.control.registry import pack_controller

    scn = load_scenario("rotor-pair-loss")
    v, act = scn.model_vehicle(), scn.actuators
    cp = pack_controller(scn.controller, scn.sim.control_dt, v, act, "ftc")
    rng = np.random.default_rng(3)
    for p, lost in enumerate(relaxed_hover.opposite_pairs(v)):
        law = relaxed_hover.pair_law(v, relaxed_hover.pair_equilibrium(v, lost, act.f_min, act.f_max(v), 30.0),
                                     act.time_constant, scn.controller.ftc_pair_lqr)  # fmt: skip
        for _ in range(5):
            z = law.z_bar + rng.normal(0.0, [1.0, 1.0, 2.0, 0.05, 0.05, 0.3, 0.3])
            x = np.zeros(L.N_X)
            x[L.X_W : L.X_W + 3] = z[0:3]
            nb = np.array([z[3], z[4], math.sqrt(1.0 - z[3] ** 2 - z[4] ** 2)])
            cs = np.zeros(ftc.STATE.size)
            cs[ftc.CS_FTC_FEST : ftc.CS_FTC_FEST + 2] = z[5:7]
            u = ftc.pair_torque(x, nb, cp, cs, ftc.C_FTC_PAIR + p * ftc.RP_SIZE)
            assert u == pytest.approx(law.u_bar - law.gain @ (z - law.z_bar), rel=1e-12, abs=1e-15)


def test_check_says_which_airframes_fly_two_opposite_rotors_lost():
    """rotor-loss needs 116 rad/s for either pair: not flown; rotor-pair-loss's yaw drag sets C m g / k = 25 rad/s."""
    off = "\n".join(rotor_loss.lines(*(lambda s: (s, rotor_loss.of_scenario(s)))(load_scenario("rotor-loss"))))
    assert off.count("needs a spin of at least 116 rad/s") == 2 and off.count("ftc does not fly it") == 2
    scn = load_scenario("rotor-pair-loss")
    v = scn.vehicle
    for p in rotor_loss.pairs_of(scn):
        assert p.exists and abs(p.spin) == pytest.approx(v.anti_torque * v.mass * v.gravity / 1.28e-2, rel=1e-9)


def test_ftc_flies_two_opposite_rotors_lost_on_a_frame_no_preset_names():
    """A 250-class frame (0.5 kg, J_xx != J_yy, 20 ms rotors, T/W 3), rotors 2 and 4 lost at 8.1 s on a circle."""
    scn = load_scenario("rotor-loss", [
        "vehicle.mass=0.5", "vehicle.arm=0.12", "vehicle.inertia=[1.5e-3,1.7e-3,2.9e-3]", "vehicle.anti_torque=0.016",
        "vehicle.rate_drag_linear=[0,0,0.004]", "actuators.time_constant=0.02", "actuators.thrust_to_weight=3.0",
        'faults.rotor_mode=["ok","lost","ok","lost"]', "faults.onset=8.1", 'reference.kind="circle"',
    ])  # fmt: skip
    res = simulate(scn)
    m = res.metrics()
    assert m["status"] == "completed" and m["pos_err_rms_settled"] < 0.2 and m["pos_err_peak_after_fault"] < 1.5
    assert m["alt_drop_max_after_fault"] < 1.0 and m["fdi_rotors"] == [2, 4]
    _, lo, hi = _after_loss(res, scn)
    assert lo >= 0.0 and hi <= scn.actuators.f_max(scn.vehicle) + 1e-12


# ---- flying it -------------------------------------------------------------------------------


ROTOR_LOSS_PRESETS = [
    ("rotor-loss", 0.2),
    ("rotor-loss-circle", 0.2),
    ("rotor-loss-noisy", 0.35),
    ("hummingbird-rotor-loss", 0.2),
    ("hexa-rotor-loss", 0.2),
    ("rotor-pair-loss", 0.35),
]


@pytest.mark.parametrize("preset, rms", ROTOR_LOSS_PRESETS)
def test_ftc_flies_through_a_rotor_loss(preset, rms):
    """The issue's numbers: completed; settled RMS below 0.2 m (0.35 m noisy); peak after the loss below 1.5 m;
    never more than 1 m below the reference; the rotor commands within their limits; the lost rotor named
    within 0.1 s."""
    scn = load_scenario(preset)
    res = simulate(scn)
    m = res.metrics()
    assert m["status"] == "completed"
    assert m["pos_err_rms_settled"] < rms and m["pos_err_peak_after_fault"] < 1.5
    dz, lo, hi = _after_loss(res, scn)
    assert m["alt_drop_max_after_fault"] < 1.0 and m["alt_drop_max_after_fault"] >= -dz - 1e-12  # every step vs the log
    assert lo >= scn.actuators.f_min and hi <= scn.actuators.f_max(scn.vehicle) + 1e-12
    lost = [j + 1 for j, mode in enumerate(scn.faults.rotor_mode) if mode == "lost"]
    assert m["fdi_rotors"] == lost and 0.0 < m["fdi_delay_s"] < 0.1 and m["rotor_isolation"] == "detection"


@pytest.mark.parametrize(
    "sets",
    [
        ["vehicle.layout=plus", _mode(3), "vehicle.rate_drag_linear=[0,0,0]"],  # plus, no yaw drag, rotor 4
        ["vehicle.mass=1.4", "vehicle.inertia=[0.012,0.012,0.021]", "vehicle.arm=0.3", _mode(1), "faults.onset=17.71"],
        ["actuators.thrust_to_weight=3.3", "actuators.time_constant=0.045", _mode(2), "faults.onset=6.2"],
        ["vehicle.rotor_inertia=2e-5", "vehicle.thrust_coefficient=1e-5", "controller.model_mass=0.93"],
    ],
    ids=["plus-no-drag", "heavier-frame", "slower-rotors", "rotor-inertia-mass-error"],
)
def test_ftc_flies_through_a_rotor_loss_no_preset_names(sets):
    scn = load_scenario("rotor-loss", sets)
    res = simulate(scn)
    m = res.metrics()
    assert m["status"] == "completed" and m["pos_err_rms_settled"] < 0.05 and m["pos_err_peak_after_fault"] < 1.5
    assert m["alt_drop_max_after_fault"] < 1.0


def test_relaxed_hover_settles_at_the_computed_equilibrium():
    """Started in rotor-loss's relaxed hover (its spin, the primary axis up), ftc stays there: the spin within
    0.5 % of omega_bar and the primary axis within 0.005 of n_bar over the last 5 s. Not without taking the
    circle the centre of mass runs out of the position error (``ftc._circle``): left in, it settles elsewhere."""
    base = load_scenario("rotor-loss")
    eq = ftc.relaxed_hovers(base.vehicle, 0.0, base.actuators.f_max(base.vehicle), 30.0)[0]
    n = eq.axis
    euler = [math.atan2(n[1], n[2]), -math.asin(n[0]), 0.0]  # R^T e3 = n_bar: the axis points up
    scn = load_scenario("rotor-loss", ["faults.onset=0", "actuators.isolate=onset", "fdi.model=off", "sim.t_final=12",
                                       f"initial.euler={euler}", f"initial.omega={eq.omega.tolist()}"])  # fmt: skip
    res = simulate(scn)
    late = res.time >= 7.0
    w = res["omega"][late]
    assert np.abs(w - eq.omega).max() < 0.005 * eq.spin
    assert np.abs(res["s_a"][late]).max() < 0.005  # n - n_bar, as the law logs it
    assert res.metrics()["rotor_isolation"] == "oracle"


def test_the_altitude_drop_is_the_logs_lowest_point_below_the_reference():
    """alt_drop_max_after_fault, kept at every integration step, against the log at every step."""
    scn = load_scenario("rotor-loss", ["actuators.thrust_to_weight=2.0", "sim.log_dt=1e-3", "sim.t_final=14"])
    res = simulate(scn)
    a = res.time >= scn.faults.first_onset()
    want = float((res["p_r"][a, 2] - res["p"][a, 2]).max())
    assert want > 1.0 and res.metrics()["alt_drop_max_after_fault"] == pytest.approx(want, abs=1e-6)
    assert simulate(load_scenario("rotor-loss", ["faults.onset=50"])).metrics()["alt_drop_max_after_fault"] is None


def test_the_integral_term_carries_a_mass_error():
    """The law's mass 12 % above the vehicle's: relaxed hover settles on its reference with the integral term, and
    stays about (delta m) g / (m k_p,z) off without it."""
    sets = ["controller.model_mass=0.95"]
    with_i = simulate(load_scenario("rotor-loss", sets)).metrics()["pos_err_rms_settled"]
    without = simulate(load_scenario("rotor-loss", [*sets, "controller.ftc_ki_pos=0"])).metrics()["pos_err_rms_settled"]
    bounded = simulate(load_scenario("rotor-loss", [*sets, "controller.ftc_integral_max=0.2"])).metrics()
    assert with_i < 0.02 and without > 0.1
    assert 0.05 < bounded["pos_err_rms_settled"] < without  # the bound holds the integral below what it needs


def test_the_primary_axis_tilt_is_bounded():
    """ftc_tilt_max bounds the force command's tilt from the vertical in relaxed hover (here 0.1 rad, against the
    0.2 rad or more the loss' transient asks for)."""
    scn = load_scenario("rotor-loss", ["controller.ftc_tilt_max=0.1", "sim.t_final=14", "sim.log_dt=1e-3"])
    res = simulate(scn)
    after = res.time > res.metrics()["fdi_detected_t"] + 2e-3
    uc = res["u_c"][after]
    tilt = np.arctan2(np.hypot(uc[:, 0], uc[:, 1]), uc[:, 2])
    free = simulate(load_scenario("rotor-loss", ["sim.t_final=14", "sim.log_dt=1e-3"]))
    uf = free["u_c"][free.time > free.metrics()["fdi_detected_t"] + 2e-3]
    assert tilt.max() <= 0.1 + 1e-9 and np.arctan2(np.hypot(uf[:, 0], uf[:, 1]), uf[:, 2]).max() > 0.2


@pytest.mark.parametrize("preset", ["rotor-loss", "rotor-pair-loss"])
@pytest.mark.parametrize("name", ["rftc", "se3", "l1", "indi", "pid"])
def test_every_other_law_loses_the_vehicle(name, preset):
    """Crashed, or off the reference by metres and not recovered (rftc on rotor-pair-loss: 7.6 m off, spinning)."""
    m = simulate(load_scenario(preset), name).metrics()
    assert m["status"] != "completed" or (m["pos_err_peak_after_fault"] > 5.0 and m["recovered"] is False)


def test_ftc_without_a_rotor_loss_is_l1_to_the_last_bit():
    """Partial faults only (quad-rotor-fault-sized: a rotor losing 40 % plus a bias, the wind (47)): the detector
    runs for ftc and names nothing, and ftc flies the L1-augmented SE(3) law's flight exactly."""
    scn = load_scenario("quad-rotor-fault-sized", ["sim.t_final=30"])
    a, b = simulate(scn, "ftc"), simulate(scn, "l1")
    assert a.metrics()["fdi_detected_t"] is None and "fdi_detected_t" not in b.metrics()
    assert np.array_equal(a.log, b.log)


def test_the_detector_is_on_for_ftc_and_its_oracle_without_it():
    """fdi.model = 'auto' runs the detector for ftc only; with it off, ftc's quadrotor loses its rotor at the
    fault's onset (the oracle, named so in the metrics) and still flies on."""
    on = load_scenario("rotor-loss")
    assert on.fdi_on() and on.isolates_at_detection() and not on.with_controller("l1").fdi_on()
    assert not on.with_controller("l1").isolates()  # a quadrotor under another law keeps commanding the rotor
    m = simulate(load_scenario("rotor-loss", ["fdi.model=off"])).metrics()
    assert m["rotor_isolation"] == "oracle" and m["status"] == "completed" and "fdi_detected_t" not in m


@pytest.mark.parametrize("preset, rotors", [("rotor-loss", [1]), ("rotor-pair-loss", [1, 3])])
def test_a_rotor_loss_stepped_through_the_api_is_the_simulators_bit_for_bit(preset, rotors):
    """The logged states of a rotor-loss run fed to Controller.step one by one: the detector, the switch and relaxed
    hover (on three rotors, or on two) give the logged commands exactly; the controller says which rotors it found,
    when. rotor-pair-loss is flown with exact, undelayed sensors and no turbulence, so that its law saw the logged
    states, and on a circle, so that the loss perturbs the attitude."""
    sets = ["faults.onset=2", "sim.t_final=4", "sim.log_dt=1e-3", "metrics.settle_time=1"]
    if preset == "rotor-pair-loss":
        sets += ['sensors.model="exact"', "sensors.gyro_range_dps=0", "sensors.delay=0", 'disturbance.turbulence="none"',
                 'reference.kind="circle"', "reference.radius=2.0", "reference.rate=0.3"]  # fmt: skip
    scn = load_scenario(preset, sets)
    log = simulate(scn)
    ctrl = Controller.from_scenario(scn)
    states = np.column_stack([log["p"], log["v"], log["q"], log["omega"]])
    got = np.array([np.concatenate([[c.thrust], c.torque, c.rotor_thrusts])
                    for c in (ctrl.step(t, s) for t, s in zip(log.time, states, strict=True))])  # fmt: skip
    want = np.column_stack([log["T_n"], log["tau_n"], log["rotor_cmd"]])
    assert np.array_equal(got, want)
    t_detect = log.metrics()["fdi_detected_t"]
    assert ctrl.detected == [(j, pytest.approx(t_detect)) for j in rotors]
    assert ctrl._cs[ftc.CS_FTC_MODE] == (1 if len(rotors) == 1 else ftc.MODE_PAIR)  # the law's state: it switched
    ctrl.reset()
    assert ctrl.detected == []


def test_three_rotors_make_a_wrench_whose_yaw_is_theirs_without_a_cut():
    """The allocator with rotor 1 out: a wrench whose yaw is what the three rotors make of its thrust, roll and
    pitch (as ftc asks) is made exactly and is not a cut; one asking for another yaw is cut, yaw last."""
    scn = load_scenario("rotor-loss")
    veh = pack_vehicle(scn.vehicle, scn.actuators, True)
    b = airframe.effectiveness(scn.vehicle)
    fr = np.array([2.5, 3.1, 2.7])
    w = np.delete(b, 0, axis=1) @ fr
    fixed = np.full(8, np.nan)
    fixed[0] = 0.0
    f, un, work = np.zeros(8), np.zeros(4), np.empty(ALLOC_WORK)
    f_max = scn.actuators.f_max(scn.vehicle)
    assert not allocate_matrix(w[0], w[1:4].copy(), veh, fixed, 0.0, f_max, f, un, work)
    np.testing.assert_allclose(f[:4], [0.0, *fr], atol=1e-9)
    assert allocate_matrix(w[0], np.array([w[1], w[2], w[3] + 0.05]), veh, fixed, 0.0, f_max, f, un, work)
    assert abs(un[3]) > 0.04 and np.abs(un[:3]).max() < 1e-3


# ---- the offline replay and check ------------------------------------------------------------


def test_the_replay_of_a_saved_run_finds_what_the_detector_found_in_flight(tmp_path, capsys):
    """`vtolftc fdi RUN_DIR` over a rotor-loss run logged at every control step: rotor 1 at the very time the
    detector named it in flight (exact sensors); with a threshold above what the loss showed, nothing; a run
    logged more coarsely and a key that is not the detector's are one-line errors."""
    from vtolftc.cli import main
    from vtolftc.errors import ConfigError
    from vtolftc.studies.fdi_replay import replay

    scn = load_scenario("rotor-loss", ["faults.onset=2", "sim.t_final=3", "sim.log_dt=1e-3", "metrics.settle_time=0.5"])
    res = simulate(scn)
    res.save(tmp_path / "run", formats=())
    r = replay(tmp_path / "run")
    assert r.detections == [(1, res.metrics()["fdi_detected_t"])] and r.exact and r.first_loss == 2.0
    assert r.peak_share > scn.fdi.loss_threshold
    high = replay(tmp_path / "run", [f"fdi.loss_threshold={min(r.peak_share + 0.05, 2.0)}"])
    assert high.detections == [] and high.peak_share < high.threshold
    assert main(["fdi", str(tmp_path / "run")]) == 0
    t = res.metrics()["fdi_detected_t"]
    assert 2.04 < t < 2.07  # the flight's own detection, printed as the replay found it
    assert f"rotor 1 detected at t = {t:.3f} s, {t - 2.0:.3f} s after the first complete loss" in capsys.readouterr().out
    with pytest.raises(ConfigError, match="an \\[fdi\\] key"):
        replay(tmp_path / "run", ["sim.dt=1e-4"])
    simulate(load_scenario("rotor-loss", ["faults.onset=2", "sim.t_final=3", "metrics.settle_time=0.5"])).save(
        tmp_path / "coarse", formats=())
    with pytest.raises(ConfigError, match="sim.log_dt=0.001"):
        replay(tmp_path / "coarse")


def test_check_json_has_each_rotors_relaxed_hover(capsys):
    import json

    from vtolftc.cli import main

    assert main(["check", "rotor-loss", "--json"]) == 0
    doc = json.loads(capsys.readouterr().out)
    rows = doc["relaxed_hover"]
    assert [r["rotor"] for r in rows] == [1, 2, 3, 4] and all(r["exists"] for r in rows)
    assert all(r["tw_spin_up"] == pytest.approx(2.0) and 1.5 < r["tw_bound"] < 1.6 for r in rows)
    assert all(abs(abs(r["spin"]) - 30.0) < 1e-6 and r["eig_max"] < 0 for r in rows)


def test_the_switch_to_relaxed_hover_is_bumpless():
    """At the control step of the switch the command is the L1 law's last (thrust, roll and pitch torque), and
    the step between the two laws is taken up over the rotors' time constant: a tenth of it left 2.3 time
    constants on."""
    scn = load_scenario("rotor-loss", ["sim.log_dt=1e-3", "sim.t_final=11", "metrics.settle_time=0.5"])
    res = simulate(scn)
    k = int(np.searchsorted(res.time, res.metrics()["fdi_detected_t"] + 1e-9))  # the first step after the detection
    cmd = np.column_stack([res["T_n"], res["tau_n"][:, :2]])
    assert np.array_equal(cmd[k], cmd[k - 1])
    assert np.abs(cmd[k + 1] - cmd[k]).max() < 0.2 * np.abs(cmd[k + 70] - cmd[k]).max()


# ---- six or more rotors: yaw given up where the rotors left cannot hold it -------------------------


@pytest.mark.parametrize("preset, spin", [("hexa-fault", "PNPNPN"), ("hexa-fault", "PPNNPN"), ("octo-fault", "")])
def test_yaw_is_given_up_after_exactly_the_losses_check_says_leave_no_yaw(preset, spin):
    """Du et al.'s verdicts: PNPNPN loses yaw after every single loss (ACAI 0, the opposite rotor idles),
    PPNNPN after rotor 5 or 6 only, an octo-x PNPNPNPN after none; ftc's linear programs agree with check's
    ACAI case by case."""
    from vtolftc.studies import controllability as C

    scn = load_scenario(preset, [f"vehicle.spin='{spin}'"] if spin else [])
    v, a = scn.vehicle, scn.actuators
    mine = ftc.yaw_lost_without(v, a.f_min, a.f_max(v))
    checks = [c for c in C.of_scenario(scn) if len(c.lost) == 1]
    assert mine == tuple(c.verdict == C.YAW_GIVEN_UP for c in checks)
    assert mine == {"PNPNPN": (True,) * 6, "PPNNPN": (False,) * 4 + (True,) * 2, "": (False,) * 8}[spin]


def test_ftc_gives_up_yaw_on_a_standard_hexacopter_that_lost_a_rotor_and_holds_its_position():
    """hexa-fault on the standard PNPNPN spin: rotor 2 lost at 10 s, detected, out of the allocation. ftc kept the
    scenario's yaw (the L1-augmented SE(3) law) and left its position by metres (measured 9.7 m settled RMS);
    with the heading it has as its yaw reference it holds the circle within millimetres, its yaw let go."""
    scn = load_scenario("hexa-fault", ["vehicle.spin='PNPNPN'"])
    m = simulate(scn, "ftc").metrics()
    assert m["status"] == "completed" and m["rotor_isolation"] == "detection" and m["fdi_rotors"] == [2]
    assert m["pos_err_rms_settled"] < 0.01 and m["pos_err_peak_after_fault"] < 0.5
    assert abs(m["yaw_err_final"]) > 0.05  # yaw given up, not held
    kept = simulate(scn, "l1").metrics()  # the law ftc flew on before: yaw kept, the rotor out at its onset
    assert not kept["pos_err_rms_settled"] < 0.1
    upright = simulate(load_scenario("hexa-fault"), "ftc").metrics()  # PPNNPN: yaw kept as before
    assert abs(upright["yaw_err_final"]) < 0.05 and upright["pos_err_rms_settled"] < 0.05
