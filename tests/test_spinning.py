"""The physics a spinning vehicle needs: rotational drag, the rotors' gyroscopic torque, separate
spin-up and spin-down lags, the gyro's range, and a rate guard that lets a spinning flight fly."""

import math

import numpy as np
import pytest
from numpy.testing import assert_allclose

from vtolftc import simulate
from vtolftc.base import records as L
from vtolftc.errors import ConfigError
from vtolftc.model import airframe
from vtolftc.model.actuators import rotor_thrusts
from vtolftc.model.dynamics import plant_derivative
from vtolftc.model.sensors import measure, pack_sensors
from vtolftc.scenario.config import load_scenario
from vtolftc.sim.packing import pack_rotor_faults, pack_vehicle
from vtolftc.sim.stepping import plant_step

MR = L.MAX_ROTORS
K_F = 1.2e-5  # N s^2/rad^2
I_R = 3.0e-5  # kg m^2


def _hover_state(w):
    x = np.zeros(L.N_X)
    x[L.X_Q] = 1.0
    x[L.X_W : L.X_W + 3] = w
    return x


def _rates_dot(scn, w, rotor, tau=(0.0, 0.0, 0.0)):
    veh = pack_vehicle(scn.vehicle, scn.actuators)
    f = np.zeros(MR)
    f[: len(rotor)] = rotor
    out = np.empty(L.N_X)
    plant_derivative(_hover_state(w), 0.0, np.asarray(tau, float), f, np.zeros(3), np.zeros(3), veh, np.empty((3, 3)),
                     out)  # fmt: skip
    return out[L.X_W : L.X_W + 3]


def test_rotational_drag_is_linear_plus_quadratic_per_body_axis():
    k1, k2 = (1e-3, 2e-3, 3e-3), (4e-4, 5e-4, 6e-4)
    scn = load_scenario("paper-a", [f"vehicle.rate_drag_linear={list(k1)}", f"vehicle.rate_drag_quadratic={list(k2)}"])
    w = np.array([1.5, -2.0, 30.0])
    j = scn.vehicle.J
    drag = -(np.array(k1) + np.array(k2) * np.abs(w)) * w
    want = np.linalg.solve(j, -np.cross(w, j @ w) + drag)
    assert_allclose(_rates_dot(scn, w, []), want, rtol=1e-12)


def test_a_constant_yaw_torque_spins_the_body_up_to_where_the_drag_takes_it():
    # J_z w' = tau - k1 w - k2 w^2: the steady rate solves k2 w^2 + k1 w = tau (the relaxed hover's yaw rate)
    scn = load_scenario("paper-a", ["vehicle.rate_drag_linear=[0, 0, 1e-3]", "vehicle.rate_drag_quadratic=[0, 0, 2e-5]"])
    tau, k1, k2 = 0.03, 1e-3, 2e-5
    steady = (-k1 + math.sqrt(k1 * k1 + 4.0 * k2 * tau)) / (2.0 * k2)
    x = _hover_state([0.0, 0.0, 0.0])
    for _ in range(3000):  # 60 s: over 12 time constants of the linearised decay J_z / (k1 + 2 k2 w), 4.8 s
        x = plant_step(x, 0.0, [0.0, 0.0, tau], 0.02, scn.vehicle)
    assert x[L.X_W + 2] == pytest.approx(steady, rel=1e-5)
    assert steady > 20.0  # a relaxed-hover-like spin


def _lost_rotor_quad(extra=()):
    return load_scenario("quad-rotor-fault", ["actuators.model='rotors'", f"vehicle.rotor_inertia={I_R}",
                                              f"vehicle.thrust_coefficient={K_F}", *extra])  # fmt: skip


def test_gyroscopic_torque_by_hand_on_a_quad_that_lost_rotor_1():
    scn = _lost_rotor_quad()
    f = 2.0
    om = math.sqrt(f / K_F)
    # spin PNPN, rotor 1 ("P", clockwise seen from above: angular velocity along -z) lost:
    # h = I_r om (-(-1) - (+1) - (-1)) e3 ... that is -s_j I_r om e3 summed over rotors 2, 3, 4
    h = np.array([0.0, 0.0, -I_R * om * (-1.0 + 1.0 - 1.0)])
    w = np.array([2.0, -1.0, 25.0])
    j = scn.vehicle.J
    want = np.linalg.solve(j, -np.cross(w, j @ w) - np.cross(w, h))
    assert_allclose(_rates_dot(scn, w, [0.0, f, f, f]), want, rtol=1e-12)
    # all four rotors at one thrust: their momenta cancel, as without rotor inertia
    none = load_scenario("quad-rotor-fault", ["actuators.model='rotors'"])
    assert_allclose(_rates_dot(scn, w, [f] * 4), _rates_dot(none, w, [f] * 4), rtol=1e-14)


def test_gyroscopic_torque_does_no_work_and_drag_only_takes_energy():
    # d/dt (w^T J w / 2) = w^T (J w') = w^T tau: the gyroscopic term is orthogonal to w, the drag dissipates
    rng = np.random.default_rng(3)
    gyro = [f"vehicle.rotor_inertia={I_R}", f"vehicle.thrust_coefficient={K_F}"]
    scn = load_scenario("hexa-fault", [*gyro, "vehicle.rotor_axes=" + str([[0.1, 0, 1], [0, 0.2, 1]] * 3)])
    dragged = load_scenario("hexa-fault", [*gyro, "vehicle.rate_drag_linear=[1e-3, 1e-3, 2e-3]"])
    j = scn.vehicle.J
    for _ in range(20):
        w = rng.normal(0.0, 20.0, 3)
        f = rng.uniform(0.0, 8.0, 6)
        assert abs(w @ (j @ _rates_dot(scn, w, f))) < 1e-12 * (w @ j @ w)
        assert w @ (j @ _rates_dot(dragged, w, f)) < 0.0


def test_gyro_vectors_follow_spin_and_tilt():
    v = load_scenario("hexa-fault", [f"vehicle.rotor_inertia={I_R}", f"vehicle.thrust_coefficient={K_F}"]).vehicle
    g = airframe.gyro_vectors(v)
    s = airframe.spins(v)
    assert_allclose(g, -(s * I_R / math.sqrt(K_F))[:, None] * airframe.axes(v), rtol=1e-15)
    assert np.all(np.sign(g[:, 2]) == -s)
    assert not airframe.gyro_vectors(load_scenario("hexa-fault").vehicle).any()


def _scn_rotors(extra=()):
    return load_scenario("quad-rotor-fault", ["actuators.model='rotors'", "actuators.time_constant=0.05", *extra])


def test_spin_down_has_its_own_time_constant():
    scn = _scn_rotors(["actuators.time_constant_down=0.2"])
    veh = pack_vehicle(scn.vehicle, scn.actuators)
    assert veh[L.VEH_ROTOR_TAU] == 0.05 and veh[L.VEH_ROTOR_TAU_DOWN] == 0.2
    rf = pack_rotor_faults(load_scenario("paper-a").faults)
    sig = np.zeros(L.N_CH)
    dt = 0.01
    up, down = math.exp(-dt / 0.05), math.exp(-dt / 0.2)
    out = np.empty(MR)
    f_cmd, f_act = np.full(MR, 3.0), np.full(MR, 3.0)
    f_cmd[0], f_act[0] = 4.0, 2.0  # spinning up
    f_cmd[1], f_act[1] = 1.0, 2.0  # spinning down
    rotor_thrusts(f_cmd, f_act, up, down, 1.0, sig, rf, np.full(MR, np.nan), veh, out)
    assert out[0] == pytest.approx(4.0 - 2.0 * up, rel=1e-15)
    assert out[1] == pytest.approx(1.0 + 1.0 * down, rel=1e-15)
    assert out[2] == 3.0
    # 0 means the same lag both ways: the packed value is time_constant's
    assert pack_vehicle(_scn_rotors().vehicle, _scn_rotors().actuators)[L.VEH_ROTOR_TAU_DOWN] == 0.05


def test_a_slower_spin_down_changes_a_flight_and_equal_constants_change_nothing():
    base = ["actuators.model='rotors'", "sim.t_final=3", "faults.onset=1"]  # the preset's lag, 0.03 s
    a = simulate(load_scenario("quad-rotor-fault", base))
    same = simulate(load_scenario("quad-rotor-fault", [*base, "actuators.time_constant_down=0.03"]))
    slow = simulate(load_scenario("quad-rotor-fault", [*base, "actuators.time_constant_down=0.04"]))
    assert np.array_equal(a.log, same.log)
    assert slow.status.name == "COMPLETED" and not np.allclose(a["p"], slow["p"], atol=1e-6)


def _sensors(scn):
    sim = np.zeros(L.N_SIM)
    pack_sensors(scn.sensors, scn.sim.control_dt, sim)
    return sim


def test_gyro_range_clips_measured_rates_as_a_saturated_mems_gyro():
    scn = load_scenario("quad-rotor-fault-noisy", ["sensors.gyro_range_dps=2000", "sensors.rate_std=[0, 0, 0]",
                                                   "sensors.gyro_bias=[0, 0, 0]"])  # fmt: skip
    sim = _sensors(scn)
    fs = math.radians(2000.0)
    x = _hover_state([50.0, -50.0, 1.0])
    out = np.empty(L.N_X)
    measure(x, sim, 7, out)
    assert_allclose(out[L.X_W : L.X_W + 3], [fs, -fs, 1.0], rtol=1e-15)
    unlimited = _sensors(load_scenario("quad-rotor-fault-noisy", ["sensors.rate_std=[0, 0, 0]",
                                                                   "sensors.gyro_bias=[0, 0, 0]"]))  # fmt: skip
    measure(x, unlimited, 7, out)
    assert_allclose(out[L.X_W : L.X_W + 3], [50.0, -50.0, 1.0], rtol=1e-15)


@pytest.mark.parametrize(
    "sets, field",
    [
        (["sensors.gyro_range_dps=2000"], "sensors.gyro_range_dps"),
        ([f"vehicle.rotor_inertia={I_R}", "actuators.model='rotors'"], "vehicle.thrust_coefficient"),
        ([f"vehicle.rotor_inertia={I_R}", f"vehicle.thrust_coefficient={K_F}"], "vehicle.rotor_inertia"),
    ],
)
def test_a_spinning_key_without_what_it_needs_is_a_clear_error(sets, field):
    with pytest.raises(ConfigError) as e:
        load_scenario("paper-a", sets)
    assert e.value.field == field


def test_the_rate_guard_ends_no_spinning_flight_unless_asked():
    # a vehicle starting at 60 rad/s of yaw (beyond any relaxed hover's) flies on; a guard set below it stops
    sets = ["initial.omega=[0, 0, 60]", "sim.t_final=0.5"]
    assert simulate(load_scenario("paper-a", sets)).status.name != "OMEGA_LIMIT"
    stopped = simulate(load_scenario("paper-a", [*sets, "sim.max_omega=50"]))
    assert stopped.status.name == "OMEGA_LIMIT" and stopped.t_end < 0.1
