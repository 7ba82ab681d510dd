"""The law stepped from outside the simulator: the same compiled step, to the last bit."""

import math

import numpy as np
import pytest
from numpy.testing import assert_allclose

from vtolftc import Command, ConfigError, Controller, Setpoint, State, load_scenario, plant_step, simulate
from vtolftc.model import rotation as rot

NOMINAL = ["faults.onset=100", "disturbance.kind='none'", "sim.t_final=3", "sim.log_dt=1e-3"]


@pytest.mark.parametrize("name", ["rftc", "baseline"])
def test_a_run_stepped_through_the_api_is_the_simulators_bit_for_bit(name):
    """practical-b (command filter, limits, boundary layers), no faults: Controller.step and plant_step
    in a user's loop give the simulator's states and commands exactly."""
    scn = load_scenario("practical-b", NOMINAL)
    log = simulate(scn, name)
    ctrl = Controller.from_scenario(scn, name)
    x = ctrl.initial_state()
    dt = scn.sim.dt
    rows = []
    for k in range(log.log.shape[0]):
        t = k * dt
        cmd = ctrl.step(t, x)
        rows.append(np.concatenate([x, [cmd.thrust], cmd.torque]))
        x = plant_step(x, cmd.thrust, cmd.torque, dt, scn.vehicle)
    rows = np.array(rows)
    sim = np.column_stack([log["p"], log["v"], log["q"], log["omega"], log["T_n"], log["tau_n"]])
    assert np.array_equal(rows, sim)


@pytest.mark.parametrize(
    "name, start",
    [
        ("rftc", ["initial.position=[0,0,0]", "initial.velocity=[0,0,0]", "initial.euler=[0,0,0]"]),  # 7 m below
        ("indi", ["initial.position=[1,-1,4]"]),
        ("l1", ["initial.position=[1,-1,4]"]),
    ],
)
def test_replaying_logged_states_gives_the_logged_rotor_commands(name, start):
    """quad-rotor-fault (allocator, limits, lag, a rotor fault): the logged states fed to step one by one
    give the logged thrust, torque and rotor commands exactly, memory included (INDI's actuator
    feedback of the allocator's cuts too, and L1's of its predictor: the approach saturates rotors)."""
    scn = load_scenario("quad-rotor-fault", ["faults.onset=2", "sim.t_final=4", "sim.log_dt=1e-3", *start])
    log = simulate(scn, name)
    assert log.status.ok and log.metrics()["rotor_saturation_fraction"] > 0.001
    ctrl = Controller.from_scenario(scn, name)
    states = np.column_stack([log["p"], log["v"], log["q"], log["omega"]])
    got = np.array(
        [
            np.concatenate([[c.thrust], c.torque, c.rotor_thrusts])
            for c in (ctrl.step(t, s) for t, s in zip(log.time, states, strict=True))
        ]
    )
    want = np.column_stack([log["T_n"], log["tau_n"], log["rotor_cmd"]])
    assert np.array_equal(got, want)
    ctrl.reset()
    assert ctrl.step(log.time[0], states[0]).thrust == want[0, 0]  # a reset forgets the filter's memory


def test_quaternion_order_and_explicit_setpoint():
    scn = load_scenario("practical-b")
    g = np.array([0.1, -0.2, 0.7])
    q = rot.quat_of(g)
    state = State([1.0, -2.0, 4.0], [0.2, 0.1, -0.3], q, [0.1, 0.0, -0.2])
    xyzw = State(state.position, state.velocity, [q[1], q[2], q[3], q[0]], state.omega)
    a = Controller.from_scenario(scn).step(2.0, state)
    b = Controller.from_scenario(scn).step(2.0, xyzw, quat_order="xyzw")
    assert a.thrust == b.thrust and np.array_equal(a.torque, b.torque)
    ctrl = Controller.from_scenario(scn)
    sp = ctrl.setpoint_at(2.0)
    c = Controller.from_scenario(scn).step(2.0, state, sp)
    assert c.thrust == a.thrust and np.array_equal(c.torque, a.torque)
    moved = Setpoint([5.0, 5.0, 5.0], yaw=1.0)
    d = Controller.from_scenario(scn).step(2.0, state, moved)
    assert isinstance(d, Command) and np.abs(d.torque - a.torque).max() > 0.1  # it tracks the setpoint given


def test_the_command_says_when_the_law_left_its_domain():
    scn = load_scenario("paper-b", ["controller.on_ucz_nonpositive='continue'"])
    high = State([0.0, 0.0, 40.0], [0.0, 0.0, 5.0], [1, 0, 0, 0], [0, 0, 0])  # far above: u_c,z < 0
    cmd = Controller.from_scenario(scn).step(10.0, high)
    assert cmd.u_cz_nonpositive and not cmd.in_domain
    assert np.all(np.isfinite(cmd.torque))
    tilted = State([-5.0, 5.0, 0.0], [0, 0, 0], rot.quat_of([0.0, -1.45, 0.0]), [0, 0, 0])
    strict = load_scenario("paper-b", ["controller.on_barrier_left='stop'"])
    assert Controller.from_scenario(strict).step(0.0, tilted).barrier_left


def test_plant_step_is_rk4_of_the_rigid_body():
    """Hover thrust holds a level vehicle still; a torque about x spins it up at tau / J_xx."""
    scn = load_scenario("paper-b")
    v = scn.vehicle
    x = np.zeros(13)
    x[6] = 1.0
    x1 = plant_step(x, v.mass * v.gravity, [0, 0, 0], 0.01, v)
    assert_allclose(x1, x, atol=1e-15)
    x2 = plant_step(x, v.mass * v.gravity, [0.01, 0, 0], 0.01, v)
    assert math.isclose(x2[10], 0.01 / v.J[0, 0] * 0.01, rel_tol=1e-9)
    x3 = plant_step(x, v.mass * v.gravity, [0, 0, 0], 0.01, v, disturbance_force=[0.85, 0, 0])
    assert math.isclose(x3[3], 1.0 * 0.01, rel_tol=1e-12)  # 0.85 N on 0.85 kg


@pytest.mark.parametrize(
    "call",
    [
        lambda c: c.step(0.0, State([0, 0, 0], [0, 0, 0], [0, 0, 0, 0], [0, 0, 0])),
        lambda c: c.step(0.0, State([0, 0, 0], [0, 0, 0], [1, 0, 0], [0, 0, 0])),
        lambda c: c.step(0.0, State([0, 0, np.nan], [0, 0, 0], [1, 0, 0, 0], [0, 0, 0])),
        lambda c: c.step(float("inf"), State([0, 0, 0], [0, 0, 0], [1, 0, 0, 0], [0, 0, 0])),
        lambda c: c.step(0.0, np.zeros(12)),
        lambda c: c.step(0.0, State([0, 0, 0], [0, 0, 0], [1, 0, 0, 0], [0, 0, 0]), quat_order="zyxw"),
        lambda c: c.step(0.0, State([0, 0, 0], [0, 0, 0], [1, 0, 0, 0], [0, 0, 0]), Setpoint([0, 0, math.inf])),
        lambda c: c.step(0.0, State([0, 0, 0], [0, 0, 0], [1, 0, 0, 0], [0, 0, 0]), {"position": [0, 0, 1]}),
        lambda c: Controller.from_scenario(c.scenario, "nope"),
        lambda c: plant_step(np.zeros(13), 1.0, [0, 0, 0], 0.01),
        lambda c: plant_step(np.eye(13)[6], 1.0, [0, 0], 0.01),
        lambda c: plant_step(np.eye(13)[6], 1.0, [0, 0, 0], 0.0),
    ],
)
def test_bad_input_to_the_api_is_a_config_error(call):
    ctrl = Controller.from_scenario(load_scenario("practical-b"))
    with pytest.raises(ConfigError):
        call(ctrl)


def _command_fields(c: Command) -> np.ndarray:
    return np.concatenate([[c.thrust], c.torque, c.rotor_thrusts, c.unallocated, c.diagnostics,
                           [c.u_cz_nonpositive, c.barrier_left, c.force_limited]])  # fmt: skip


@pytest.mark.parametrize("preset, name", [("quad-rotor-fault", "l1"), ("rotor-loss", "ftc")])
def test_states_and_setpoints_of_any_form_give_the_same_commands_to_the_last_bit(preset, name):
    """float64 arrays take Controller.step's compiled gathers; lists, tuples and a non-unit quaternion the
    checks and normalisation of State.as_array and Setpoint.as_array: the same commands, detector and all
    (rotor-loss: the detector names the lost rotor and the law flies on)."""
    scn = load_scenario(preset, ["sim.t_final=11"])
    scn = load_scenario(preset, ["sim.t_final=11", f"sim.log_dt={scn.sim.control_dt}"])  # a row per control step
    log = simulate(scn, name)
    fast, slow = Controller.from_scenario(scn, name), Controller.from_scenario(scn, name)
    for k, t in enumerate(log.time):
        p, v, q, w = log["p"][k], log["v"][k], log["q"][k], log["omega"][k]
        q = q * (1.0 + 1e-6) if k % 3 == 0 else q  # normalised, on both sides
        sp = fast.setpoint_at(t)
        if k % 2:  # the quaternion as RotorPy orders it
            a = fast.step(t, State(p, v, np.r_[q[1:], q[0]], w), sp, quat_order="xyzw")
        else:
            a = fast.step(t, np.concatenate([p, v, q, w]), sp)
        lists = Setpoint(*(np.asarray(f).tolist() for f in (sp.position, sp.velocity, sp.acceleration)), float(sp.yaw),
                         float(sp.yaw_rate), float(sp.yaw_acceleration), tuple(sp.jerk), tuple(sp.snap))  # fmt: skip
        if k % 2:
            b = slow.step(t, State(p.tolist(), tuple(v), np.r_[q[1:], q[0]].tolist(), w.tolist()), lists, "xyzw")
        else:
            b = slow.step(t, State(p.tolist(), tuple(v), q.tolist(), w.tolist()), lists)
        assert np.array_equal(_command_fields(a), _command_fields(b), equal_nan=True), t
    assert fast.detected == slow.detected
    if preset == "rotor-loss":
        assert [r for r, _ in fast.detected] == [1]


def test_a_commands_arrays_are_the_callers_to_keep():
    ctrl = Controller.from_scenario(load_scenario("quad-rotor-fault"))
    x = ctrl.initial_state()
    first = ctrl.step(0.0, x)
    kept = _command_fields(first).copy()
    x[0] += 0.5
    second = ctrl.step(0.001, x)
    assert np.array_equal(_command_fields(first), kept) and not np.array_equal(_command_fields(second), kept)


def test_a_controller_says_what_it_is():
    assert repr(Controller.from_scenario("hexa-rotor-loss")) == (
        "Controller('ftc', scenario='hexa-rotor-loss', 6 rotors, period=0.001 s, detector on)"
    )
    assert repr(Controller.from_scenario("paper-a")) == "Controller('rftc', scenario='paper-a', ideal actuators, period=1e-05 s)"
