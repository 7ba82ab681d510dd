"""The practical law sized from the airframe (controller.sizing = "airframe", vtolftc.sizing).

The rules against hand-computed values for RotorPy's crazyflie; explicit keys win; the RotorPy
presets are RotorPy's vehicles and meet the required hover and circle figures; airframes, rates and
faults that no preset uses still fly; the integral action removes the steady error a constant
torque bias leaves; bad input is named."""

import dataclasses
import math

import numpy as np
import pytest

from vtolftc import ConfigError, load_scenario, simulate
from vtolftc.cli import main


def _sized(scn) -> dict:
    return {k: v for k, v, _ in scn.sized}


def test_rules_for_rotorpys_crazyflie_by_hand():
    scn = load_scenario("crazyflie-fault")
    s = _sized(scn)
    m, g, jxx, jzz = 0.03, 9.81, 1.43e-5, 2.89e-5
    f_max, f_h = 2.3e-8 * 2500**2, 0.03 * 9.81 / 4  # k_eta w_max^2; m g / 4
    delta = min(f_h, f_max - f_h)  # f_min = 0: the rotor margin around hover
    d, c = 0.043 / math.sqrt(2.0), 7.8e-10 / 2.3e-8
    a_xy, a_z = 4 * d * delta, 4 * c * delta  # x layout: every rotor acts on every axis
    w_a = min(0.9 / (1e-3 + 0.072), 0.1 / 1e-3, math.sqrt(0.5 * a_xy / (jxx * 0.7)))
    assert w_a == pytest.approx(0.9 / 0.073)  # the 72 ms motors bound it
    assert s["c_a"] == pytest.approx(w_a, rel=1e-12)
    assert s["k_a"] == pytest.approx(w_a * jxx / jzz, rel=1e-12)  # k_a_scaling = "inertia"
    assert s["rho_a"] == pytest.approx((0.3 * a_xy, 0.3 * a_xy, 0.3 * a_z), rel=1e-9)
    w_p = w_a / 6
    assert s["c_p"] == s["k_p"] == pytest.approx(w_p) and s["ki_p"] == pytest.approx(w_p / 2)
    assert s["ki_a"] == pytest.approx(w_a / 6)
    assert s["filter_bandwidth"] == pytest.approx(1.25 * w_a)
    tw = 4 * f_max / (m * g)
    assert s["thrust_max_g"] == pytest.approx(0.85 * tw)
    rho_p = 0.1 * (0.85 * tw - 1) * g
    assert s["rho_p"] == pytest.approx((rho_p,) * 3)
    g1 = math.sqrt(3) * 0.15 / (math.sqrt(3) - 0.45) * g  # (23b) at varrho_p = g, eps_bar = 0.15
    assert s["eta_floor_p"] == pytest.approx((rho_p + g1) / w_p)
    assert s["tilt_max"] == pytest.approx(min(0.7, math.acos(1.1 / (0.85 * tw))))
    assert s["filter_yaw_rate_max"] == pytest.approx(2.0)  # 0.5 a_z / jzz / (2 w_f) = 5.5: capped
    assert scn.controller.c_a == s["c_a"] and scn.controller.rho_a == s["rho_a"]  # the law gets them


def test_explicit_keys_win_and_the_saved_scenario_is_the_same_law(tmp_path):
    user = tmp_path / "mine.toml"
    user.write_text('base = "airframe-fault"\n[vehicle]\nmass = 1.2\n[controller]\nc_a = 9.0\n')
    scn = load_scenario(user, ["controller.rho_p=[0.5,0.5,0.5]"])
    s = _sized(scn)
    assert "c_a" not in s and "rho_p" not in s and scn.controller.c_a == 9.0
    assert scn.controller.rho_p == (0.5, 0.5, 0.5)
    assert s["eta_floor_p"] == pytest.approx((0.5 + math.sqrt(3) * 0.15 / (math.sqrt(3) - 0.45) * 9.81) / s["k_p"])
    lighter = _sized(load_scenario("airframe-fault"))  # 0.85 kg
    assert s["thrust_max_g"] == lighter["thrust_max_g"]  # T/W is a ratio: the same
    assert s["rho_a"][0] == pytest.approx(lighter["rho_a"][0] * 1.2 / 0.85)  # rotor margin grows with m g
    from vtolftc.scenario.config import from_dict

    again = from_dict(scn.to_dict(), name=scn.name)  # what `run` saves as scenario.toml
    assert again.controller == scn.controller and again.sized == ()


def test_check_prints_every_derived_value_and_its_rule(capsys):
    assert main(["check", "crazyflie-fault"]) == 0
    out = capsys.readouterr().out
    assert "sized from the airframe" in out
    for key in ("c_a", "k_a", "rho_a", "eta_floor_p", "thrust_max_g", "filter_bandwidth", "ki_a"):
        assert f"controller.{key} " in out
    assert "0.9 / T" in out and "0.073" in out  # the rule that bounds it and its number


@pytest.mark.parametrize("params, preset", [("crazyflie_params", "crazyflie-fault"),
                                            ("hummingbird_params", "hummingbird-fault")])  # fmt: skip
def test_the_rotorpy_presets_are_rotorpys_vehicles(params, preset):
    rp = pytest.importorskip(f"rotorpy.vehicles.{params}")
    from vtolftc.integrations.rotorpy import scenario_overrides

    scn = load_scenario(preset)
    derived = load_scenario(preset, scenario_overrides(rp.quad_params))
    assert abs(scn.vehicle.arm - derived.vehicle.arm) < 1e-9
    assert scn.vehicle == dataclasses.replace(derived.vehicle, arm=scn.vehicle.arm)
    assert scn.actuators == derived.actuators


@pytest.mark.parametrize(
    "preset, bound",
    [("crazyflie-fault", 0.05), ("crazyflie-circle-fault", 0.1), ("hummingbird-fault", 0.05),
     ("hummingbird-circle-fault", 0.1), ("airframe-fault", 0.05)],
)  # fmt: skip
def test_the_sized_law_meets_the_requirements(preset, bound):
    """Completed; after-fault RMS under the bound (hover 0.05 m, circle 0.1 m); the allocator cuts in
    < 2 % of the control steps, from the first step on; se3 with the same vehicle does worse."""
    scn = load_scenario(preset)
    m = simulate(scn, "rftc").metrics()
    assert m["status"] == "completed"
    assert m["pos_err_rms_settled"] < bound
    assert m["rotor_saturation_fraction"] < 0.02
    se3 = simulate(scn, "se3").metrics()
    assert se3["pos_err_rms_settled"] > 3 * m["pos_err_rms_settled"]


UNSEEN = {
    # 2.4 kg, plus layout, slow 50 ms motors, T/W 2.2, flown at 400 Hz
    "heavy-plus-400Hz": ["vehicle.mass=2.4", "vehicle.inertia=[0.03,0.032,0.055]", "vehicle.layout='plus'",
                         "vehicle.arm=0.32", "vehicle.anti_torque=0.02", "actuators.thrust_to_weight=2.2",
                         "actuators.time_constant=0.05", "sim.dt=0.0025", "sim.control_dt=0.0025", "sim.log_dt=0.01"],
    # 0.35 kg racer, T/W 5, 20 ms, rotors that cannot stop (f_min > 0), rotor 3 losing 50 % + a bias
    "racer-rotor3": ["vehicle.mass=0.35", "vehicle.inertia=[4e-4,5e-4,8e-4]", "vehicle.arm=0.11",
                     "vehicle.anti_torque=0.015", "actuators.thrust_to_weight=5", "actuators.time_constant=0.02",
                     "actuators.f_min=0.05", "faults.rotor_eps=[0,0,0.5,0]", "faults.rotor_bias=[0,0,-0.05,0]"],
    # the paper's airframe from 7 m below and away, on quad-rotor-fault's circle with the wind (47)
    "paper-circle-far": ["vehicle.layout='plus'", "reference.kind='circle'", "reference.radius=5",
                         "reference.rate=0.2", "reference.altitude=5", "initial.position=[1,-1,0]",
                         "sim.t_final=30", "faults.onset=15", "disturbance.kind='expression'",
                         "disturbance.force=['0.5*cos(0.2*t)','0.4*exp(-0.2*t)','0.2*sin(0.1*t)']",
                         "disturbance.torque=['0.3*sin(0.4*t)','0.2*cos(0.2*t)','0.1*exp(-0.1*t)']"],
}  # fmt: skip


@pytest.mark.parametrize("case", UNSEEN)
def test_airframes_rates_and_faults_no_preset_uses(case):
    m = simulate(load_scenario("airframe-fault", UNSEEN[case]), "rftc").metrics()
    assert m["status"] == "completed"
    assert m["pos_err_rms_settled"] < 0.1
    assert m["rotor_saturation_fraction_after_1s"] < 0.02


def test_integral_action_removes_the_steady_error_of_a_torque_bias():
    """A constant body torque bias of 0.2 rho_a: without integral action the attitude error settles at
    the bias over the loop's stiffness; with it the error goes to zero (and the position with it)."""
    base = load_scenario("airframe-fault")
    bias = 0.2 * base.controller.rho_a[0]
    sets = ["faults.rotor_eps=[0,0,0,0]", "faults.onset=2", f"faults.tau_d=[{bias},0,0]", "sim.t_final=16"]
    with_i = simulate(load_scenario("airframe-fault", sets), "rftc")
    without = simulate(load_scenario("airframe-fault", [*sets, "controller.ki_a=0", "controller.ki_p=0"]), "rftc")
    tail = with_i.time > 14
    for r in (with_i, without):
        assert r.metrics()["status"] == "completed"
    e_with = np.abs(with_i.pos_err[tail]).max()
    e_without = np.abs(without.pos_err[tail]).max()
    assert e_without > 0.02  # roll bias: the position sags sideways and stays
    assert e_with < 0.01 * e_without


def test_bad_input_to_sizing_is_named():
    with pytest.raises(ConfigError, match="actuators.thrust_to_weight"):
        load_scenario("airframe-fault", ["actuators.thrust_to_weight=1.2"])  # cannot keep 1.1 g
    with pytest.raises(ConfigError, match="controller.sizing"):
        load_scenario("airframe-fault", ["controller.sizing='vehicle'"])
    assert main(["check", "airframe-fault", "--set", "actuators.thrust_to_weight=0.9"]) == 2
    # every rotor on the z axis: no lever, so no torque and no authority to size a gain from (it divided by zero)
    on_axis = ["vehicle.layout='custom'", "vehicle.rotor_positions=" + str([[0.0, 0.0, 0.01 * j] for j in range(6)]),
               "vehicle.spin='PNPNPN'", "faults.rotor_mode=[]"]  # fmt: skip
    with pytest.raises(ConfigError, match=r"vehicle.rotor_positions = .*torque about body x to size the law"):
        load_scenario("hexa-fault", on_axis)
    assert main(["check", "hexa-fault", "--controller", "se3", *[a for s in on_axis for a in ("--set", s)]]) == 2
    assert load_scenario("hexa-fault", [*on_axis, "controller.sizing='none'"]).vehicle.n_rotors == 6  # unsized: flies
