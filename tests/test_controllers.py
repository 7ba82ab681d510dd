"""Every registered controller: a contract test that flies each one, and the SE(3) law against its twin."""

import json
import math

import numpy as np
import pytest

from vtolftc import Controller, ExitStatus, Setpoint, State, load_scenario, simulate
from vtolftc.control.registry import CONTROLLERS, LAW_CODES
from vtolftc.sim import records as L


@pytest.mark.parametrize("name", sorted(CONTROLLERS))
def test_every_registered_controller_flies_a_nominal_hover_and_returns_to_it(name):
    """Contract: each controller is a wrench-level law of a known code that, with no fault, brings the
    vehicle from 1.7 m away back to the hover point; its commands are finite; the loop logs them."""
    spec = CONTROLLERS[name]
    assert spec.law in LAW_CODES and spec.output_level == "wrench"
    scn = load_scenario(
        "quad-rotor-fault",
        [
            "faults.rotor_eps=[0,0,0,0]",
            "faults.rotor_bias=[0,0,0,0]",
            "disturbance.kind='none'",
            "sim.t_final=15",
            "initial.position=[1,-1,4]",
        ],
    )
    r = simulate(scn, name)
    assert r.status is ExitStatus.COMPLETED
    assert np.linalg.norm(r.pos_err[0]) > 1.5 and r.metrics()["pos_err_final"] < 0.02
    assert np.all(np.isfinite(r["T_n"])) and np.all(np.isfinite(r["tau_n"]))
    ctrl = Controller.from_scenario(scn, name)  # the same law through the stepping API
    cmd = ctrl.step(0.0, ctrl.initial_state())
    assert cmd.thrust == r["T_n"][0] and np.array_equal(cmd.torque, r["tau_n"][0])


def _random_state(rng):
    q = rng.normal(size=4)
    q[0] = abs(q[0]) + 1.0  # within about 90 degrees of level
    return State(rng.uniform(-3, 3, 3), rng.uniform(-2, 2, 3), q / np.linalg.norm(q), rng.uniform(-3, 3, 3))


@pytest.mark.parametrize("params", ["crazyflie_params", "hummingbird_params"])
def test_se3_equals_rotorpys_se3control(rng, params):
    """The compiled se3 law against RotorPy's SE3Control itself on random states and references."""
    rotorpy = pytest.importorskip("rotorpy")
    import importlib

    from rotorpy.controllers.quadrotor_control import SE3Control

    qp = importlib.import_module(f"rotorpy.vehicles.{params}").quad_params
    inertia = [[qp["Ixx"], qp["Ixy"], qp["Ixz"]], [qp["Ixy"], qp["Iyy"], qp["Iyz"]], [qp["Ixz"], qp["Iyz"], qp["Izz"]]]
    gains = [f"controller.se3_kp_att={qp.get('kp_att', 310)}", f"controller.se3_kd_att={qp.get('kd_att', 57.0)}"]
    scn = load_scenario(
        "paper-b", [f"vehicle.mass={qp['mass']}", f"vehicle.inertia={inertia}", "vehicle.gravity=9.81", *gains]
    )
    theirs = SE3Control(qp)
    ours = Controller.from_scenario(scn, "se3")
    assert rotorpy is not None
    for _ in range(200):
        s = _random_state(rng)
        sp = Setpoint(
            rng.uniform(-3, 3, 3),
            rng.uniform(-2, 2, 3),
            rng.uniform(-4, 4, 3),
            yaw=rng.uniform(-math.pi, math.pi),
            yaw_rate=rng.uniform(-1, 1),
        )
        q = np.asarray(s.quaternion)
        state = {
            "x": np.asarray(s.position),
            "v": np.asarray(s.velocity),
            "q": np.r_[q[1:], q[0]],
            "w": np.asarray(s.omega),
        }
        flat = {
            "x": np.asarray(sp.position),
            "x_dot": np.asarray(sp.velocity),
            "x_ddot": np.asarray(sp.acceleration),
            "x_dddot": np.zeros(3),
            "x_ddddot": np.zeros(3),
            "yaw": sp.yaw,
            "yaw_dot": sp.yaw_rate,
        }
        want = theirs.update(0.0, state, flat)
        got = ours.step(0.0, s, sp)
        scale = abs(want["cmd_thrust"]) + 1e-3
        assert abs(got.thrust - want["cmd_thrust"]) <= 1e-9 * scale
        np.testing.assert_allclose(
            got.torque, want["cmd_moment"], rtol=1e-8, atol=1e-12 * np.abs(want["cmd_moment"]).max()
        )
        np.testing.assert_allclose(got.diagnostics[L.CO_UC : L.CO_UC + 3], want["cmd_acc"], rtol=1e-12, atol=1e-12)


def test_compare_flies_every_controller_on_the_same_scenario(tmp_path, capsys):
    from vtolftc.cli import EXIT_OK, EXIT_USAGE, main

    out = tmp_path / "c"
    sets = ["--set", "sim.t_final=3", "--set", "faults.onset=1", "--set", "faults.rotor_onset=[1,1,1,1]"]
    assert main(["compare", "quad-rotor-fault", "--controllers", "rftc,se3", "--out", str(out), *sets]) == EXIT_OK
    text = (out / "COMPARE.md").read_text()
    assert "| metric | unit | window | rftc | se3 |" in text and "| pos_err_rms_settled | m |" in text
    for name in ("rftc", "se3"):
        m = json.loads((out / name / "metrics.json").read_text())
        assert m["controller"] == name and m["status"] == "completed"
    assert (out / "rotor_commands.png").stat().st_size > 1000
    capsys.readouterr()
    for bad in ("rftc,nope", "rftc,rftc"):
        assert (
            main(["compare", "quad-rotor-fault", "--controllers", bad, "--out", str(tmp_path / "x"), *sets])
            == EXIT_USAGE
        )
        err = [line for line in capsys.readouterr().err.strip().splitlines() if "warning" not in line]
        assert len(err) == 1 and "--controller" in err[0]  # one line (beside the scenario's warnings)
    assert not (tmp_path / "x").exists()


@pytest.mark.parametrize("actuators", ["ideal", "rotors"])
def test_indi_cancels_a_torque_fault_that_se3_must_carry_as_an_attitude_error(actuators):
    """A torque bias with 30 % torque loss of efficiency from 5 s, hover: the SE(3) law, a PD on the
    attitude, holds the bias with a steady attitude error (e_R = tau_d / (J k_R)); INDI sees it in the
    filtered angular acceleration and cancels it, with ideal actuators and through 30 ms rotor lag."""
    yaw = "1.0471975511965976"
    scn = load_scenario(
        "quad-rotor-fault",
        [f"actuators.model='{actuators}'", "faults.rotor_eps=[0,0,0,0]", "faults.rotor_bias=[0,0,0,0]",
         "disturbance.kind='none'", "faults.onset=5", "faults.tau_d=[0.05,-0.04,0.01]", "faults.eps_tau=[0.3,0.3,0.3]",
         "sim.t_final=10", "reference.kind='hover'", "reference.position=[0,0,5]", "initial.position=[0,0,5]",
         "initial.velocity=[0,0,0]", f"initial.euler=[0,0,{yaw}]", f"reference.yaw_value={yaw}"],
    )  # fmt: skip
    late = {}
    for name in ("se3", "indi"):
        r = simulate(scn, name)
        assert r.status is ExitStatus.COMPLETED
        late[name] = float(np.linalg.norm(r["s_a"], axis=1)[r.time > 7].max())  # e_R after the transient
    j_kr = scn.vehicle.J[0, 0] * scn.controller.se3_kp_att
    assert late["se3"] > 0.5 * 0.05 / j_kr  # the PD's steady error, about tau_d / (J k_R)
    assert late["indi"] < late["se3"] / 50


def test_pid_integrators_remove_the_sag_a_thrust_loss_leaves_in_se3():
    """20 % thrust loss from 2 s on a hover: the SE(3) law (PD) settles 0.25 g / K_p,z = 0.16 m low; the
    cascade's velocity integrator brings the error back to zero."""
    scn = load_scenario(
        "quad-rotor-fault",
        ["actuators.model='ideal'", "faults.rotor_eps=[0,0,0,0]", "faults.rotor_bias=[0,0,0,0]", "disturbance.kind='none'",
         "faults.onset=2", "faults.eps=0.2", "sim.t_final=20", "reference.kind='hover'", "reference.position=[0,0,5]",
         "initial.position=[0,0,5]", "initial.velocity=[0,0,0]", "initial.euler=[0,0,0]", "reference.yaw_value=0"],
    )  # fmt: skip
    se3, pid = simulate(scn, "se3"), simulate(scn, "pid")
    assert se3.status is pid.status is ExitStatus.COMPLETED
    sag = 0.25 * 9.81 / scn.controller.se3_kp_pos[2]
    assert abs(se3.pos_err[-1, 2] + sag) < 0.1 * sag
    assert abs(pid.pos_err[-1, 2]) < 0.01 * sag


def test_a_law_reads_its_own_outputs_under_its_own_names():
    """se3 writes its attitude error e_R where rftc writes s_a of (26): ``result["e_R"]`` is that series,
    and it is the attitude error (vee of (R_d^T R - R^T R_d) / 2) of the logged attitude and command;
    a name no series and no law of the run has is a KeyError that lists the law's own names."""
    from vtolftc.control.registry import CONTROLLERS, law
    from vtolftc.model.rotation import rotation_of

    scn = load_scenario("quad-rotor-fault", ["sim.t_final=2", "initial.position=[0.5,-0.5,4.5]"])
    r = simulate(scn, "se3")
    assert np.array_equal(r["e_R"], r["s_a"]) and np.array_equal(r["e_w"], r["s_p"])
    k = len(r.time) // 2  # a row with a command well away from the attitude
    rot, rd = rotation_of(r["gamma"][k]), rotation_of(r["gamma_c"][k])
    s = 0.5 * (rd.T @ rot - rot.T @ rd)
    assert np.allclose(r["e_R"][k], [-s[1, 2], s[0, 2], -s[0, 1]], atol=1e-12)
    assert np.linalg.norm(r["e_R"][k]) > 0.0
    with pytest.raises(KeyError, match="e_R"):
        simulate(scn, "rftc")["e_R"]  # rftc's s_a is its manifold, not an attitude error
    for name, c in CONTROLLERS.items():  # every law's own names point at a shared series
        from vtolftc.sim.result import SERIES

        assert set(law(name).outputs.values()) <= set(SERIES), (name, c.law)
