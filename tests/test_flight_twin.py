"""The twin: the exported C against the compiled law it was translated from (tests/test_flight.py: the sources).

The double build gives the compiled law's commands (thrust, torque, rotor thrusts, the allocator's cut,
every diagnostic) over 10,000 random states of every preset, and every controller with a C law on one;
flying the simulator's plant through the Python-controller path it gives ``simulate``'s log; the float
build flies the same runs to within 5 % of their metrics and keeps its boundary layer where float's exp
underflows.
"""

import numpy as np
import pytest

from vtolftc import Controller, load_scenario, simulate
from vtolftc.base import records as L
from vtolftc.control import ftc, registry
from vtolftc.flight import CController, csource
from vtolftc.flight.export import export_c
from vtolftc.flight.twin import compiler
from vtolftc.scenario.config import preset_names

needs_cc = pytest.mark.skipif(compiler() is None, reason="no C compiler (cc) on this machine")
LAW_INTERNALS = (
    "u_c",
    "gamma_c",
    "gamma_c_dot",
    "gamma_c_ddot",
    "s_a",
    "s_p",
    "eta",
)  # not logged for a Python controller


def _export(tmp_path, preset, controller=None, precision="double", sets=()):
    out = tmp_path / f"{preset}-{controller or 'own'}-{precision}"
    out.mkdir()
    export_c(load_scenario(preset, list(sets)), controller, precision, out)
    return out


def _random_states(ctrl, n, rng):
    """n states about the scenario's reference over its whole horizon (faults on), some far enough to saturate."""
    t_final = ctrl.scenario.sim.t_final
    for k in range(n):
        t = k * t_final / n
        sp = ctrl.setpoint_at(t)
        scale = 3.0 if k % 7 == 0 else 0.3  # every 7th far off: saturated rotors, the limits of the force command
        x = np.empty(L.N_X)
        x[0:3] = np.asarray(sp.position) + rng.normal(0.0, scale, 3)
        x[3:6] = np.asarray(sp.velocity) + rng.normal(0.0, scale, 3)
        q = rng.normal(0.0, scale, 4)
        q[0] += 2.0
        x[6:10] = q / np.linalg.norm(q)
        x[10:13] = rng.normal(0.0, 2.0 * scale, 3)
        yield t, x, sp


def _row(c):
    """A command as one row: thrust, torque, rotor thrusts, unallocated, flags, diagnostics."""
    f = c.rotor_thrusts if c.rotor_thrusts is not None else []
    u = c.unallocated if c.unallocated is not None else []
    flags = [c.u_cz_nonpositive, c.barrier_left, c.force_limited]
    return np.concatenate(([c.thrust], c.torque, f, u, flags, c.diagnostics))


def _twin(tmp_path, preset, controller=None, n=10_000, sets=()):
    """The exported double build and the compiled law stepped over the same n states; returns how many
    steps the allocator cut."""
    folder = _export(tmp_path, preset, controller, sets=sets)
    c = CController(folder)
    py = Controller(load_scenario(preset, list(sets)), c.manifest["controller"])
    rng = np.random.default_rng(7)
    a, b = [], []
    for t, x, sp in _random_states(py, n, rng):
        a.append(_row(py.step(t, x, sp)))
        b.append(_row(c.step(t, x, sp)))
    a, b = np.array(a), np.array(b)
    scale = np.maximum(np.max(np.abs(np.where(np.isfinite(a), a, 0.0)), axis=0), 1e-300)
    bad = ~(np.abs(b - a) <= 1e-12 * scale) & ~(np.isnan(a) & np.isnan(b))
    if np.any(bad):
        k, col = np.argwhere(bad)[0]
        raise AssertionError(
            f"{preset} with {c.manifest['controller']}: step {k}, column {col}: C {b[k, col]!r}, compiled {a[k, col]!r}"
        )
    if py.scenario.actuators.model != "rotors":
        return 0
    nr = py.n_rotors
    return int(np.sum(np.any(np.abs(a[:, 4 + nr : 8 + nr]) > 1e-9, axis=1)))


@needs_cc
@pytest.mark.parametrize("preset", preset_names())
def test_the_double_build_gives_the_compiled_laws_commands_over_10000_states(tmp_path, preset):
    cut = _twin(tmp_path, preset)
    rotors = load_scenario(preset).actuators.model == "rotors"
    assert not rotors or cut > 0  # the states reached the rotor limits: the allocator's cut was compared too


@needs_cc
@pytest.mark.parametrize(
    "preset, mode, spin",
    [("rotor-loss", 1, ()), ("rotor-pair-loss", ftc.MODE_PAIR, ()),
     ("hexa-rotor-loss", ftc.MODE_YAW_FREE, ("vehicle.spin='PNPNPN'",))],
)  # fmt: skip
def test_the_double_build_flies_ftcs_relaxed_hovers_as_the_compiled_law(tmp_path, preset, mode, spin):
    """With the oracle (fdi.model = "off": the rotors out at the onset, whatever the random states' rates) the
    states past the onset reach relaxed hover on three rotors, or on two, or a PNPNPN hexacopter's yaw given
    up: the C law there is the compiled one."""
    _twin(tmp_path, preset, n=4_000, sets=["fdi.model=off", *spin])
    py = Controller(load_scenario(preset, ["fdi.model=off", *spin]))
    rng = np.random.default_rng(7)
    for t, x, sp in _random_states(py, 4_000, rng):
        py.step(t, x, sp)
    assert py._cs[ftc.CS_FTC_MODE] == mode  # the law's state: relaxed hover reached


@needs_cc
@pytest.mark.parametrize("controller", [c for c, s in registry.CONTROLLERS.items() if s.law in csource.PORTED])
def test_every_controller_with_a_c_law_is_its_compiled_law(tmp_path, controller):
    _twin(tmp_path, "quad-rotor-fault", controller, n=2_000)


# the presets flown by the C law, each over 30 s with its fault at 10 s (practical-b's own 60 s, fault at 30 s, took
# twice as long and tests nothing more)
FLOWN = ("practical-b", "airframe-fault", "crazyflie-fault")
FLOWN_SETS = ["faults.onset=10", "sim.t_final=30"]
FLOAT_METRICS = ("pos_err_rms_settled", "pos_err_peak_after_fault", "alt_drop_max_after_fault", "thrust_max",
                 "theta_abs_max", "rotor_utilisation_max")  # fmt: skip


@needs_cc
@pytest.mark.parametrize("preset", FLOWN)
def test_the_c_law_flying_the_simulators_plant_gives_simulates_log_and_float_its_metrics(tmp_path, preset):
    folder = _export(tmp_path, preset, sets=FLOWN_SETS)
    scn = load_scenario(preset, FLOWN_SETS)
    assert scn.sim.t_final == 30.0 and scn.faults.onset == 10.0
    ref = simulate(scn)
    double = simulate(scn, controller=CController(folder, "double"))
    assert double.status.label == ref.status.label == "completed"
    a, b = ref.log, double.log
    assert a.shape == b.shape
    for name, fl in L.log_series().items():
        if name in LAW_INTERNALS:
            continue
        ca, cb = a[:, fl.offset : fl.offset + fl.width], b[:, fl.offset : fl.offset + fl.width]
        scale = max(float(np.max(np.abs(ca))), 1e-300)
        np.testing.assert_allclose(cb, ca, rtol=1e-9, atol=1e-9 * scale, err_msg=name)
    single = simulate(scn, controller=CController(folder, "float")).metrics()
    m = ref.metrics()
    assert single["recovered"] == m["recovered"] and single["status"] == m["status"]
    for k in FLOAT_METRICS:
        if m.get(k) is None:  # a metric of the rotors, on an airframe flown without them
            continue
        assert abs(single[k] - m[k]) <= 0.05 * abs(m[k]), (k, m[k], single[k])


@needs_cc
def test_float_keeps_the_boundary_layer_once_exp_underflows_in_float(tmp_path):
    """exp(-alpha t) is 0 in float32 past alpha t ~ 104: the law's floor on eta must hold it (1e-300 would not)."""
    folder = _export(tmp_path, "practical-b", precision="float", sets=["controller.alpha=2.0"])
    c = CController(folder)
    py = Controller(load_scenario("practical-b", ["controller.alpha=2.0"]))
    x = py.initial_state()
    x[0] += 0.01
    for t in (100.0, 200.0, 400.0):  # alpha t = 200 .. 800
        cmd = c.step(t, x, py.setpoint_at(t))
        ref = py.step(t, x, py.setpoint_at(t))
        assert np.all(np.isfinite(cmd.diagnostics)) and np.isfinite(cmd.thrust)
        assert abs(cmd.thrust - ref.thrust) <= 1e-4 * abs(ref.thrust)
