"""The practical modifications of the law and the practical presets (docs/practical.md)."""

import math

import numpy as np
import pytest
from numpy.testing import assert_allclose

from vtolftc import Controller, load_scenario, simulate
from vtolftc.cli import main
from vtolftc.control import rftc
from vtolftc.control.rftc import limit_force_command
from vtolftc.sim import records as L
from vtolftc.sim.run import control_at
from vtolftc.studies.reproduce import BASELINE_WORSE, PRACTICAL_REQUIREMENTS

OFF = [
    "controller.eta_floor_p=0",
    "controller.thrust_max_g=0",
    "controller.tilt_max=0",
    "controller.thrust_min_g=0",
    "controller.kappa_a=0",
    "controller.k_a_scaling='none'",
    "controller.derivatives='difference'",
    "controller.filter_yaw_rate_max=0",
    "actuators.model='ideal'",
]


_FLOWN = {}


def _flown_states(rng, n):
    """(t, x) from paper-a as flown: states near the reference, where the law is meant to act."""
    if "a" not in _FLOWN:
        _FLOWN["a"] = simulate(load_scenario("paper-a", ["sim.t_final=25", "sim.log_dt=0.05"]))
    r = _FLOWN["a"]
    for k in rng.integers(20, len(r.time), n):
        yield float(r.time[k]), r.log[k, L.LOG_P : L.LOG_P + L.N_X].copy()


def test_every_modification_off_is_the_paper_law_exactly():
    """A run with every new key written out at its 'off' value is bit for bit the preset's."""
    short = ["sim.t_final=0.3"]
    a = simulate(load_scenario("paper-a", short))
    b = simulate(load_scenario("paper-a", short + OFF))
    assert_allclose(b.log, a.log, rtol=0, atol=0)
    assert_allclose(b.stats, a.stats, rtol=0, atol=0)


@pytest.mark.parametrize(
    "sets, when",
    [
        # a boundary layer below eta(t) = exp(-alpha t) does not act
        (["controller.eta_floor_p=0.01"], lambda t: math.exp(-0.1 * t) > 0.01),
        # force-command limits that do not bind
        (["controller.thrust_max_g=1000", "controller.tilt_max=1.5", "controller.thrust_min_g=1e-9"], None),
        # (28a) with k_a lambda_max(J) is the paper's k_a
        (["controller.k_a_scaling='inertia'", f"controller.k_a={12.0 / 8.801e-3!r}"], None),
        # a kappa boundary layer narrower than eta(t) does not act
        (["controller.kappa_a=0.9", "sim.dt=1e-6", "sim.control_dt=1e-6"], lambda t: t < 20.0),
    ],
)
def test_a_modification_that_does_not_act_gives_the_paper_law(rng, sets, when):
    paper = load_scenario("paper-a", [s for s in sets if s.startswith("sim.")])
    modified = load_scenario("paper-a", sets)
    n = 0
    for t, x in _flown_states(rng, 200):
        if when is not None and not when(t):
            continue
        a, b = control_at(paper, t, x), control_at(modified, t, x)
        if a[L.CO_UC + 2] <= 0.0 or not abs(a[L.CO_THETA_E]) < 0.99 * a[L.CO_KTHETA]:
            continue  # outside the law's domain the limits act by design
        if np.abs(a[L.CO_TAU : L.CO_TAU + 3]).max() > 10.0:
            continue  # Psi_a of (28b) that large widens the kappa layer (where tanh is saturated anyway)
        assert_allclose(b, a, rtol=1e-12, atol=1e-12)
        n += 1
    assert n > 10


def test_force_command_limits_by_hand():
    u = np.array([30.0, 40.0, 5.0])
    assert limit_force_command(u, 0.0, 2.0, math.tan(0.5))
    assert_allclose(u[2], 5.0)
    assert math.isclose(math.atan2(math.hypot(u[0], u[1]), u[2]), 0.5, rel_tol=1e-12)
    assert math.isclose(u[1] / u[0], 40.0 / 30.0, rel_tol=1e-12)  # the horizontal direction is kept
    u = np.array([3.0, 4.0, -20.0])
    assert limit_force_command(u, 0.0, 2.0, math.tan(0.5))
    assert u[2] == 2.0 and math.isclose(math.hypot(u[0], u[1]), 2.0 * math.tan(0.5), rel_tol=1e-12)
    u = np.array([30.0, 0.0, 30.0])
    assert limit_force_command(u, 20.0, 0.0, 0.0)
    assert math.isclose(np.linalg.norm(u), 20.0, rel_tol=1e-12) and u[2] == 20.0  # vertical first
    u = np.array([1.0, 2.0, 9.0])
    assert not limit_force_command(u, 20.0, 1.0, 1.0)
    assert_allclose(u, [1.0, 2.0, 9.0], rtol=0, atol=0)


def test_limits_keep_ucz_positive_where_the_paper_law_does_not():
    x = np.zeros(L.N_X)
    x[2], x[5], x[6] = 40.0, 5.0, 1.0  # far above the reference, climbing
    paper = control_at(load_scenario("paper-b"), 10.0, x)
    practical = control_at(load_scenario("practical-b"), 10.0, x)
    assert paper[L.CO_UC + 2] <= 0.0 and int(paper[L.CO_FLAG]) & L.FLAG_UCZ
    u = practical[L.CO_UC : L.CO_UC + 3]
    assert u[2] >= 0.3 * 9.81 - 1e-12 and int(practical[L.CO_FLAG]) & L.FLAG_FORCE_LIMIT
    assert np.linalg.norm(u) <= 3.5 * 9.81 + 1e-12


def test_filtered_command_starts_at_the_measured_attitude_and_points_the_thrust_along_u_c():
    from vtolftc.model import rotation as rot

    scn = load_scenario("practical-a", ["initial.euler=[0.1,-0.05,0.3]"])
    out = control_at(scn, 0.0)
    assert_allclose(out[L.CO_GC : L.CO_GC + 3], [0.1, -0.05, 0.3], atol=1e-14)
    assert_allclose(out[L.CO_GCD : L.CO_GCD + 3], 0.0, atol=0)
    raw = control_at(load_scenario("paper-a", ["initial.euler=[0.1,-0.05,0.3]"]), 0.0)
    assert abs(raw[L.CO_GC + 1] - (-0.05)) > 0.1  # the raw (21) command is far from it
    # (21) is built on the yaw that is tracked: after a few steps the filtered command's thrust
    # axis is the direction the filter is heading for, u_c / |u_c|, once the filter has settled
    r = simulate(load_scenario("practical-b", ["sim.t_final=25", "sim.log_dt=0.001"]))
    k = -1
    u_c, g_c = r["u_c"][k], r["gamma_c"][k]
    assert_allclose(rot.rotation_of(g_c)[:, 2], u_c / np.linalg.norm(u_c), atol=1e-3)


def test_the_filtered_yaw_turns_no_faster_than_its_limit():
    r = simulate(load_scenario("practical-a", ["sim.t_final=3", "sim.log_dt=0.001"]))
    rate = r["gamma_c_dot"][:, 2]
    assert np.abs(rate).max() <= 1.0 + 1e-9
    assert np.abs(rate).max() > 0.9  # it did turn at the limit (pi/3 to go)
    assert abs(r.yaw_err[-1]) < 0.05


def _check_requirements(m):
    for key, test, shown in PRACTICAL_REQUIREMENTS:
        assert m[key] is not None and test(m[key]), f"{m['scenario']}: {key} = {m[key]}, required {shown}"


@pytest.mark.parametrize("name", ["practical-a", "practical-b"])
def test_practical_presets_meet_their_numbers_at_a_coarse_horizon(name):
    """45 s instead of 60 s: the fault at 30 s and the RMS window [40 s, 45 s] are in it."""
    scn = load_scenario(name, ["sim.t_final=45"])
    assert scn.sim.control_dt >= 1e-3
    m = simulate(scn).metrics()
    _check_requirements(m)
    base = simulate(scn, "baseline").metrics()
    assert base["pos_err_rms_settled"] >= BASELINE_WORSE * m["pos_err_rms_settled"]


def test_quad_rotor_fault_keeps_the_error_small_inside_the_rotor_limits():
    scn = load_scenario("quad-rotor-fault", ["sim.t_final=35"])
    r = simulate(scn)
    m = r.metrics()
    assert m["status"] == "completed" and m["pos_err_rms_settled"] < 0.1
    f_max = scn.actuators.f_max(scn.vehicle)
    assert m["rotor_utilisation_max"] <= 1.0 and max(m["rotor_thrust_max"]) <= f_max
    assert min(m["rotor_thrust_min"]) >= scn.actuators.f_min
    b = simulate(scn, "baseline").metrics()
    assert b["pos_err_rms_settled"] > 1.5 * m["pos_err_rms_settled"]


def test_presets_build_on_their_base():
    a, b = load_scenario("practical-a"), load_scenario("practical-b")
    assert b.controller == a.controller and b.sim == a.sim
    assert b.reference.kind == "hover" and a.reference.kind == "circle"
    assert load_scenario("paper-b").initial == b.initial


@pytest.mark.parametrize(
    "args, fragment",
    [
        (["--set", "controller.thrust_min_g=0"], "controller.thrust_min_g"),
        (["--set", "controller.tilt_max=2"], "controller.tilt_max"),
        (["--set", "controller.kappa_a=2"], "controller.kappa_a"),
        (["--set", "controller.derivatives='spline'"], "filtered_command"),
        (["--set", "actuators.model='rotors'", "--set", "actuators.thrust_to_weight=0.9"], "must lift"),
        (["--set", "actuators.model='rotors'", "--set", "actuators.f_min=100"], "actuators.f_min"),
        (["--set", "faults.rotor_mode=['ok','jammed','ok','ok']"], "faults.rotor_mode[1]"),
        (["--set", "faults.rotor_mode=['ok','ok']"], "a list of 4"),
        (["--set", "faults.rotor_onset=[1,2]"], "faults.rotor_onset"),
        (
            [
                "--set",
                "actuators.model='rotors'",
                "--set",
                "faults.rotor_mode=['stuck','ok','ok','ok']",
                "--set",
                "faults.rotor_stuck_value=[99,0,0,0]",
            ],
            "faults.rotor_stuck_value[0]",
        ),
        (["--set", "faults.rotor_eps=[0,0,1.0,0]"], "faults.rotor_eps[2]"),
    ],
)
def test_bad_practical_input_is_one_line_and_exit_2(args, fragment, capsys):
    rc = main(["check", "practical-a", *args])
    err = capsys.readouterr().err
    assert rc == 2 and fragment in err
    assert "Traceback" not in err and len(err.strip().splitlines()) == 1


def test_a_base_that_names_itself_is_an_error(tmp_path, capsys):
    (tmp_path / "a.toml").write_text('base = "b.toml"\n')
    (tmp_path / "b.toml").write_text('base = "a.toml"\n')
    assert main(["check", str(tmp_path / "a.toml")]) == 2
    assert "base" in capsys.readouterr().err
    (tmp_path / "c.toml").write_text('base = "practical-a"\n[sim]\nt_final = 5.0\n')
    scn = load_scenario(str(tmp_path / "c.toml"))
    assert scn.sim.t_final == 5.0 and scn.controller == load_scenario("practical-a").controller


PURE_DELAY = ["sensors.model='noisy'", "sensors.position_std=[0,0,0]", "sensors.velocity_std=[0,0,0]",
              "sensors.attitude_std=[0,0,0]", "sensors.rate_std=[0,0,0]", "sensors.gyro_bias=[0,0,0]"]  # fmt: skip


def test_the_torque_paths_time_scale_counts_the_measurements_delay():
    """kappa_a's T = control_dt + rotor lag + sensors.delay (by hand), and with it practical-a flies a 5 ms old
    state, which it lost at its barrier (26) when T left the delay out (docs/practical.md, "A delayed
    measurement")."""
    for preset, lag in [("practical-a", 0.0), ("quad-rotor-fault", 0.03)]:
        for d in (0.0, 0.005):
            scn = load_scenario(preset, PURE_DELAY + [f"sensors.delay={d}"] if d else [])
            cp = Controller(scn, "rftc").packed()["cp"]
            assert cp[rftc.C_TORQUE_PERIOD] == pytest.approx(scn.sim.control_dt + lag + d, rel=1e-15)
    res = simulate(load_scenario("practical-a", PURE_DELAY + ["sensors.delay=0.005"]), "rftc")
    assert res.status.label == "completed"
    assert res.metrics()["pos_err_rms_settled"] < 0.02
