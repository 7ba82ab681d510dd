"""vtolftc's controllers inside RotorPy's own Environment and vehicle model (its rotor speed limits
and motor lag): the adapter against RotorPy's SE3Control, and the paper's law flying there."""

import numpy as np
import pytest

from vtolftc import ConfigError, load_scenario
from vtolftc.errors import ConfigTypeError

pytest.importorskip("rotorpy")
from rotorpy.controllers.quadrotor_control import SE3Control  # noqa: E402
from rotorpy.environments import Environment  # noqa: E402
from rotorpy.trajectories.hover_traj import HoverTraj  # noqa: E402
from rotorpy.vehicles.crazyflie_params import quad_params as CRAZYFLIE  # noqa: E402
from rotorpy.vehicles.hummingbird_params import quad_params as HUMMINGBIRD  # noqa: E402
from rotorpy.vehicles.multirotor import Multirotor  # noqa: E402

from vtolftc.integrations.rotorpy import RotorPyController, scenario_overrides  # noqa: E402

COMPILED_LOOP = False  # the step API only (RotorPyController): run while another worker compiles the loop (conftest)
RATE = 500
# RotorPy integrates each of its steps with solve_ivp, which by default guesses a first step at every call: after
# a fault, 2-5 RK45 steps per 2 ms step (14-32 evaluations of the dynamics). Its period as the first step is one
# RK45 step (7 evaluations) under the same error control, which still shrinks a step that fails it. Measured in
# one process, best of 2: the crazyflie's rotor fault 25.6 s -> 18.5 s with its RMS errors equal to 1e-15
# relative, ftc's lost rotor 21.0 s -> 11.5 s with its path within 2e-8 m; the hummingbird's flight without a
# fault is the same to the last bit (there the guess is the period already). The README's example keeps
# RotorPy's default.
ONE_STEP = {"method": "RK45", "first_step": 1 / RATE}


class _Unread:
    """Stands in for RotorPy's IMU and motion capture in the flights below, whose controllers read the true
    state (RotorPy's default, ``use_mocap=False``): their noisy measurements are drawn and recorded each step but
    nothing reads them (19-29 % of a flight's time, measured). The README's example keeps RotorPy's own sensors."""

    with_artifacts = False

    def measurement(self, state, *_, **__):
        return {k: np.zeros(3) for k in ("accel", "gyro", "x", "v", "w")} | {"q": np.array([0, 0, 0, 1.0])}


def _environment(vehicle, controller, hover_at):
    return Environment(vehicle=vehicle, controller=controller, trajectory=HoverTraj(x0=np.asarray(hover_at, float)),
                       imu=_Unread(), mocap=_Unread(), sim_rate=RATE)  # fmt: skip


def _fly(qp, controller, t_final=2.0):
    hover = np.sqrt(qp["mass"] * 9.81 / 4 / qp["k_eta"])
    x0 = {"x": np.array([0.2, -0.1, 0.9]), "v": np.zeros(3), "q": np.array([0, 0, 0, 1.0]), "w": np.zeros(3),
          "wind": np.zeros(3), "rotor_speeds": np.full(4, hover)}  # fmt: skip
    env = _environment(Multirotor(qp, initial_state=x0, integrator_kwargs=ONE_STEP), controller, [0.0, 0.0, 1.0])
    return env.run(t_final=t_final, plot=False, verbose=False)


def test_se3_through_the_adapter_flies_rotorpys_se3control_trajectory():
    theirs = _fly(HUMMINGBIRD, SE3Control(HUMMINGBIRD))
    ours = _fly(HUMMINGBIRD, RotorPyController(HUMMINGBIRD, "se3", control_dt=1 / RATE))
    assert ours["exit"].name == theirs["exit"].name == "TIMEOUT"  # both flew to the end
    np.testing.assert_allclose(ours["state"]["x"], theirs["state"]["x"], rtol=0, atol=1e-9)
    np.testing.assert_allclose(ours["control"]["cmd_motor_speeds"], theirs["control"]["cmd_motor_speeds"], rtol=1e-7)


@pytest.mark.parametrize("qp", [HUMMINGBIRD, CRAZYFLIE], ids=["hummingbird", "crazyflie"])
def test_the_sized_law_holds_rotorpys_stock_vehicles(qp):
    import warnings

    with warnings.catch_warnings():
        warnings.simplefilter("error")  # the adapter's scenario is clean: no fault that never acts
        ctrl = RotorPyController(qp, "rftc", control_dt=1 / RATE)
    res = _fly(qp, ctrl, t_final=6.0)
    assert res["exit"].name == "TIMEOUT"  # RotorPy ended it only at t_final
    err = np.linalg.norm(res["state"]["x"] - res["flat"]["x"], axis=1)
    # 0.24 m away; the sized position loop is slow (w_p ~ 2 rad/s): 1.5 s time constant, no overshoot
    assert err[0] > 0.2 and err[len(err) // 2 :].max() < 0.04 and err[-1] < 0.012
    assert np.all(np.diff(err[:: RATE // 10]) < 0)


def test_quad_params_missing_a_key_or_of_another_layout_is_named():
    qp = dict(HUMMINGBIRD)
    del qp["k_m"]
    with pytest.raises(ConfigError, match="k_m"):
        scenario_overrides(qp)
    three = dict(HUMMINGBIRD, rotor_pos={k: v for k, v in list(HUMMINGBIRD["rotor_pos"].items())[:3]})
    with pytest.raises(ConfigError, match="num_rotors = 4"):
        scenario_overrides(three)
    with pytest.raises(ConfigError, match="rotor_directions"):
        scenario_overrides(dict(HUMMINGBIRD, rotor_directions=[1, -1, 1]))
    # a quadrotor that is not one of vtolftc's closed-form frames flies as a rotor table
    odd = dict(HUMMINGBIRD, rotor_pos={k: v * np.array([1.0, 0.5, 1.0]) for k, v in HUMMINGBIRD["rotor_pos"].items()})
    sets = scenario_overrides(odd)
    assert "vehicle.layout='custom'" in sets and "vehicle.spin='PNPN'" in sets
    with pytest.raises(ConfigError):
        RotorPyController(HUMMINGBIRD, "nope")


def _faults(*sets):
    from vtolftc import load_scenario

    base = [
        "faults.onset=1",
        "faults.rotor_onset=[1,1,1,1]",
        "faults.rotor_eps=[0.3,0,0,0]",
        "faults.rotor_bias=[0,0,0,0]",
    ]
    return load_scenario("quad-rotor-fault", [*base, *sets]).faults


def test_faulty_multirotor_applies_the_rotor_fault_from_its_onset():
    from vtolftc.integrations.rotorpy import FaultyMultirotor

    qp = HUMMINGBIRD
    v = FaultyMultirotor(qp, _faults("faults.rotor_bias=['0.2',0,0,0]"), aero=False)
    w = np.full(4, 1000.0)
    f0, m0 = v.compute_body_wrench(np.zeros(3), w, np.zeros(3))  # before the onset: RotorPy's own
    np.testing.assert_allclose(f0, [0, 0, 4 * qp["k_eta"] * 1e6])
    v.t = 1.0
    v.signals_now()
    f1, m1 = v.compute_body_wrench(np.zeros(3), w, np.zeros(3))
    lost = 0.3 * qp["k_eta"] * 1e6
    assert np.isclose(f1[2], f0[2] - lost + 0.2)  # (13)-(14): (1 - eps) f + f_d
    r1 = qp["rotor_pos"]["r1"]
    d = -lost + 0.2  # rotor 1's change of thrust, at (+x, +y)
    np.testing.assert_allclose(m1[:2], m0[:2] + np.array([r1[1] * d, -r1[0] * d]), atol=1e-12)
    with pytest.raises(ConfigTypeError, match="faults"):
        FaultyMultirotor(qp, {"rotor_eps": [0.3, 0, 0, 0]})


def test_faulty_multirotor_locks_a_stuck_and_a_held_rotor_from_its_onset():
    """Rotor 1 stuck at 2 N, rotor 2 held at its speed at the onset (1 s): the wrench RotorPy computes
    uses those speeds whatever the rotors are commanded; the other two rotors are RotorPy's own."""
    from vtolftc.integrations.rotorpy import FaultyMultirotor

    qp, k = HUMMINGBIRD, HUMMINGBIRD["k_eta"]
    faults = _faults("faults.rotor_eps=[0,0,0,0]", "faults.rotor_mode=['stuck','hold','ok','ok']",
                     "faults.rotor_stuck_value=[2.0,0,0,0]")  # fmt: skip
    v = FaultyMultirotor(qp, faults, aero=False)
    state = {"x": np.zeros(3), "v": np.zeros(3), "q": np.array([0, 0, 0, 1.0]), "w": np.zeros(3),
             "wind": np.zeros(3), "rotor_speeds": np.array([900.0, 950.0, 1000.0, 1050.0])}  # fmt: skip
    ctrl = {"cmd_motor_speeds": np.full(4, 1000.0)}
    state = v.step(state, ctrl, 0.5)  # before the onset: nothing locked
    w = np.array([1100.0, 1200.0, 1300.0, 1400.0])
    f, _ = v.compute_body_wrench(np.zeros(3), w, np.zeros(3))
    assert np.isclose(f[2], k * np.sum(w**2))
    state = v.step(state, ctrl, 0.5)  # t = 0.5 -> 1.0
    held = float(state["rotor_speeds"][1])  # what rotor 2 turns at when its fault starts
    state = v.step(state, ctrl, 0.01)  # the first step at t >= 1 locks them
    f, _ = v.compute_body_wrench(np.zeros(3), w, np.zeros(3))
    assert np.isclose(f[2], 2.0 + k * held**2 + k * (w[2] ** 2 + w[3] ** 2), rtol=1e-12)
    state = v.step(state, {"cmd_motor_speeds": np.full(4, 200.0)}, 0.2)
    f2, _ = v.compute_body_wrench(np.zeros(3), w, np.zeros(3))
    assert np.isclose(f2[2], f[2], rtol=1e-12)  # still locked


@pytest.mark.parametrize("qp", [HUMMINGBIRD, CRAZYFLIE], ids=["hummingbird", "crazyflie"])
def test_the_sized_law_rejects_a_rotor_fault_inside_rotorpy_better_than_se3control(qp):
    """Hover, rotor 1 loses 30 % at 1 s, through RotorPy's rotor model (speed limits, motor lag,
    its aerodynamic drag): the law sized from ``quad_params`` against RotorPy's SE3Control."""
    from vtolftc.integrations.rotorpy import FaultyMultirotor

    rms = {}
    for name, ctrl in (("SE3Control", SE3Control(qp)), ("rftc", RotorPyController(qp, "rftc", 1 / RATE))):
        hover = np.sqrt(qp["mass"] * 9.81 / 4 / qp["k_eta"])
        x0 = {"x": np.array([0.0, 0.0, 1.0]), "v": np.zeros(3), "q": np.array([0, 0, 0, 1.0]), "w": np.zeros(3),
              "wind": np.zeros(3), "rotor_speeds": np.full(4, hover)}  # fmt: skip
        env = _environment(
            FaultyMultirotor(qp, _faults(), initial_state=x0, integrator_kwargs=ONE_STEP), ctrl, [0.0, 0.0, 1.0]
        )
        res = env.run(t_final=7.0, plot=False, verbose=False)
        assert res["exit"].name == "TIMEOUT"
        e = np.linalg.norm(res["state"]["x"] - res["flat"]["x"], axis=1)[res["time"] >= 1.0]
        rms[name] = float(np.sqrt(np.mean(e**2)))
    print(f"after-fault RMS in RotorPy ({qp['mass']} kg): {rms}")
    assert rms["rftc"] < 0.1 and rms["SE3Control"] > 1.5 * rms["rftc"]


def test_the_readmes_rotorpy_example_runs_as_written():
    """The README's block (at most 15 lines of code): RotorPy's hummingbird on RotorPy's circle, rotor 1
    losing 30 % at 4 s inside RotorPy's vehicle, flown to the end and within 10 cm after the fault."""
    from pathlib import Path

    text = (Path(__file__).parents[1] / "README.md").read_text()
    start = text.index("```python", text.index("Inside RotorPy"))
    block = text[start + len("```python") : text.index("```", start + 9)]
    assert len([ln for ln in block.splitlines() if ln.strip()]) <= 15
    scope: dict = {}
    exec(compile(block, "README.md", "exec"), scope)
    res = scope["result"]
    assert res["exit"].name == "TIMEOUT"
    err = np.linalg.norm(res["state"]["x"] - res["flat"]["x"], axis=1)[res["time"] >= 4.0]
    assert err.max() < 0.1


def _hexacopter():
    """A 2 kg hexacopter as RotorPy describes one: six rotors on a ring (hexa-fault's airframe, PPNNPN)."""
    d, k_eta = 0.275, 6.54e-6
    pos = {f"r{j + 1}": np.array([d * np.cos(np.pi * (2 * j + 1) / 6), d * np.sin(np.pi * (2 * j + 1) / 6), 0.0])
           for j in range(6)}  # fmt: skip
    return dict(HUMMINGBIRD, mass=2.0, Ixx=0.03, Iyy=0.03, Izz=0.055, num_rotors=6, rotor_pos=pos,
                rotor_directions=np.array([1, 1, -1, -1, 1, -1]), k_eta=k_eta, k_m=0.016 * k_eta,
                rotor_speed_min=0, rotor_speed_max=1000, tau_m=0.04, rotor_radius=0.127)  # fmt: skip


def test_a_hexacopter_in_rotorpys_environment_holds_position_and_yaw_through_a_lost_rotor():
    from vtolftc import load_scenario
    from vtolftc.integrations.rotorpy import FaultyMultirotor

    qp = _hexacopter()
    sets = scenario_overrides(qp)
    assert "vehicle.layout='custom'" in sets and "vehicle.spin='PPNNPN'" in sets
    faults = load_scenario("hexa-fault", ["faults.onset=0.5"]).faults  # rotor 2 lost at 0.5 s
    hover = np.sqrt(qp["mass"] * 9.81 / 6 / qp["k_eta"])
    x0 = {"x": np.array([0.0, 0.0, 1.0]), "v": np.zeros(3), "q": np.array([0, 0, 0, 1.0]), "w": np.zeros(3),
          "wind": np.zeros(3), "rotor_speeds": np.full(6, hover)}  # fmt: skip
    ctrl = RotorPyController(qp, "rftc", 1 / RATE, faults=faults)  # rotor 2 leaves the allocation at 0.5 s
    env = _environment(
        FaultyMultirotor(qp, faults, initial_state=x0, integrator_kwargs=ONE_STEP), ctrl, [0.0, 0.0, 1.0]
    )
    res = env.run(t_final=3.0, plot=False, verbose=False)
    assert res["exit"].name == "TIMEOUT"
    t = res["time"]
    e = np.linalg.norm(res["state"]["x"] - res["flat"]["x"], axis=1)
    q = res["state"]["q"]  # x, y, z, w
    yaw = np.arctan2(2 * (q[:, 3] * q[:, 2] + q[:, 0] * q[:, 1]), 1 - 2 * (q[:, 1] ** 2 + q[:, 2] ** 2))
    assert res["control"]["cmd_motor_speeds"].shape[1] == 6
    assert np.all(res["control"]["cmd_motor_speeds"][t >= 0.51, 1] == 0.0)  # rotor 2 commanded nothing
    assert e[t >= 0.5].max() > 1e-3  # the loss was felt
    assert e[t >= 0.5].max() < 0.05 and e[-1] < 0.01 and abs(yaw[-1]) < 0.01


def test_ftc_survives_a_rotor_lost_inside_rotorpy():
    """RotorPy's hummingbird, its own vehicle and rotor model (FaultyMultirotor: rotor 1 makes nothing from 3 s),
    hovering at 2 m: ftc's detector names rotor 1 within 0.1 s from the states RotorPy hands it and the commands it
    sent, and relaxed hover holds the vehicle within 0.6 m of its hover point to the end, 0.1 m from 10 s. RotorPy's
    rotor drag damps the spin (it settles near 16 rad/s, not the 29 the law's model of the airframe, without yaw
    drag, predicts): the law holds the vehicle through that model error, and the spin shows yaw is given up."""
    from vtolftc.integrations.rotorpy import FaultyMultirotor

    qp = HUMMINGBIRD
    faults = load_scenario("rotor-loss", ["faults.onset=3.0"]).faults
    hover = np.sqrt(qp["mass"] * 9.81 / 4 / qp["k_eta"])
    x0 = {"x": np.array([0.0, 0.0, 2.0]), "v": np.zeros(3), "q": np.array([0, 0, 0, 1.0]), "w": np.zeros(3),
          "wind": np.zeros(3), "rotor_speeds": np.full(4, hover)}  # fmt: skip
    ctrl = RotorPyController(qp, "ftc", 1 / RATE)
    env = _environment(
        FaultyMultirotor(qp, faults, initial_state=x0, integrator_kwargs=ONE_STEP), ctrl, [0.0, 0.0, 2.0]
    )
    res = env.run(t_final=12.0, plot=False, verbose=False)
    assert res["exit"].name == "TIMEOUT"
    (rotor, t_det), *others = ctrl.controller.detected
    assert rotor == 1 and not others and 3.0 < t_det < 3.1
    t = res["time"]
    e = np.linalg.norm(res["state"]["x"] - res["flat"]["x"], axis=1)
    assert e[t >= 3.0].max() < 0.6 and e[t >= 10.0].max() < 0.1
    assert np.abs(res["state"]["w"][t >= 6.0, 2]).min() > 10.0  # it spins: yaw given up
