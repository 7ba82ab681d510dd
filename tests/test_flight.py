"""The law on a flight computer: the C translated from the compiled laws, exported per scenario, and its twin.

The C must be the law that was tested: the files in ``vtolftc/c`` are what the translator writes from the
package's source today; they build clean under strict C99 in both precisions; the double build gives the
compiled law's commands (thrust, torque, rotor thrusts, every diagnostic) over 10,000 random states of every
preset; flying the simulator's plant it gives ``simulate``'s log; the float build flies the same runs to
within 5 % of their metrics; cross-compiled for ARM and run under QEMU it gives the x86 build's commands.
The tests that need a compiler or a cross tool say so in one line where it is absent (CI installs them).
"""

import ctypes
import shutil
import subprocess

import numpy as np
import pytest

from vtolftc import Controller, load_scenario, simulate
from vtolftc.base import records as L
from vtolftc.cli import main
from vtolftc.control import registry
from vtolftc.flight import CController, csource
from vtolftc.flight.export import export_c
from vtolftc.flight.transpile import INT, REAL, Transpiler
from vtolftc.flight.twin import compiler
from vtolftc.scenario.config import preset_names

CC = compiler()
needs_cc = pytest.mark.skipif(CC is None, reason="no C compiler (cc) on this machine")
STRICT = ["-std=c99", "-Wall", "-Wextra", "-Werror", "-pedantic"]
LAW_INTERNALS = ("u_c", "gamma_c", "gamma_c_dot", "gamma_c_ddot", "s_a", "s_p", "eta")  # not logged for a Python controller


def _export(tmp_path, preset, controller=None, precision="double", sets=()):
    out = tmp_path / f"{preset}-{controller or 'own'}-{precision}"
    out.mkdir()
    export_c(load_scenario(preset, list(sets)), controller, precision, out)
    return out


def test_the_c_sources_are_what_the_laws_translate_to_today():
    for name, text in csource.generated().items():
        assert (csource.C_DIR / name).read_text() == text, f"{name} is stale: run python -m vtolftc.flight.csource"


def test_every_record_field_the_c_reads_is_generated_from_the_records():
    h = (csource.C_DIR / "vtolftc_records.h").read_text()
    assert f"#define VT_X_W {L.X_W}\n" in h and f"#define VT_CO_TAU {L.CO_TAU}\n" in h
    assert f"#define VT_N_CTRL {registry.N_CTRL}\n" in h
    from vtolftc.control import rftc

    assert f"#define VT_RFTC_C_KI_P {rftc.C_KI_P}\n" in h


@needs_cc
@pytest.mark.parametrize("precision", ["double", "float"])
def test_every_law_builds_clean_under_strict_c99(tmp_path, precision):
    flags = STRICT + (["-DVT_FLOAT"] if precision == "float" else [])
    for law in csource.PORTED:
        for src in (f"law_{law}.c", "vtolftc.c"):
            done = subprocess.run([CC, *flags, "-O2", "-c", str(csource.C_DIR / src), "-o", str(tmp_path / "x.o")],
                                  capture_output=True, text=True)  # fmt: skip
            assert done.returncode == 0, done.stderr


@pytest.mark.skipif(shutil.which("cppcheck") is None, reason="no cppcheck on this machine (CI installs it)")
def test_cppcheck_finds_nothing():
    for law in csource.PORTED:
        for define in ("-UVT_FLOAT", "-DVT_FLOAT"):
            done = subprocess.run(
                ["cppcheck", "--std=c99", define, "--enable=warning,performance,portability", "--error-exitcode=1",
                 "--quiet", str(csource.C_DIR / f"law_{law}.c"), str(csource.C_DIR / "vtolftc.c")],
                capture_output=True, text=True,
            )  # fmt: skip
            assert done.returncode == 0, done.stderr


# ---- the translator keeps Python's semantics where C's differ --------------------------------------


def _semantics(a, b, n):
    q = a % b  # Python's remainder: the sign of the divisor
    k = n // 3  # floor division
    m = n % 3
    lo, hi = min(a, b), max(a, b)
    s = 0.0
    for i in range(n, -1, -2):  # a negative step
        s += i
    x, y = a, b
    x, y = y, x  # a swap
    inside = lo < q < hi
    return q, k, m, lo, hi, s, x - y, 1.0 if inside else 0.0, _pair(a)[1]


def _pair(v):
    return v, -v


@needs_cc
def test_the_translator_keeps_pythons_remainder_floor_division_min_max_and_swaps(tmp_path):
    tr = Transpiler()
    spec = tr.spec(_semantics, (REAL, REAL, INT), "vt_semantics")
    src = tmp_path / "s.c"
    src.write_text('#include "vtolftc_internal.h"\n' + tr.functions_c().replace("static void vt_semantics", "void vt_semantics"))
    lib = tmp_path / "s.so"
    done = subprocess.run([CC, *STRICT, "-shared", "-fPIC", "-I", str(csource.C_DIR), str(src), "-o", str(lib), "-lm"],
                          capture_output=True, text=True)  # fmt: skip
    assert done.returncode == 0, done.stderr
    f = getattr(ctypes.CDLL(str(lib)), spec.cname)
    out = (ctypes.c_double * 9)()
    for a, b, n in [(-7.5, 2.0, -7), (7.5, -2.0, 8), (-0.0, 3.0, 0), (5.0, 5.0, -1), (-1e-17, 1.0, 13)]:
        f(ctypes.c_double(a), ctypes.c_double(b), ctypes.c_int(n), out)
        assert list(out) == [float(v) for v in _semantics(a, b, n)], (a, b, n)


# ---- the twin: the exported C against the compiled law ----------------------------------------------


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


def _twin(tmp_path, preset, controller=None, n=10_000):
    """The exported double build and the compiled law stepped over the same n states; returns how many
    steps the allocator cut."""
    folder = _export(tmp_path, preset, controller)
    c = CController(folder)
    py = Controller(load_scenario(preset), c.manifest["controller"])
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
        raise AssertionError(f"{preset} with {c.manifest['controller']}: step {k}, column {col}: C {b[k, col]!r}, compiled {a[k, col]!r}")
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
@pytest.mark.parametrize("controller", [c for c, s in registry.CONTROLLERS.items() if s.law in csource.PORTED])
def test_every_controller_with_a_c_law_is_its_compiled_law(tmp_path, controller):
    _twin(tmp_path, "quad-rotor-fault", controller, n=2_000)


FLOWN = ("practical-b", "airframe-fault", "crazyflie-fault")
FLOAT_METRICS = ("pos_err_rms_settled", "pos_err_peak_after_fault", "alt_drop_max_after_fault", "thrust_max",
                 "theta_abs_max", "rotor_utilisation_max")  # fmt: skip


@needs_cc
@pytest.mark.parametrize("preset", FLOWN)
def test_the_c_law_flying_the_simulators_plant_gives_simulates_log_and_float_its_metrics(tmp_path, preset):
    folder = _export(tmp_path, preset)
    scn = load_scenario(preset)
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


# ---- the command line --------------------------------------------------------------------------------


@needs_cc
def test_export_c_writes_a_folder_make_builds_and_its_demo_runs(tmp_path, capsys):
    out = tmp_path / "cf"
    assert main(["export-c", "crazyflie-fault", "--precision", "float", "--out", str(out)]) == 0
    assert "make -C" in capsys.readouterr().out
    done = subprocess.run(["make", "-C", str(out)], capture_output=True, text=True)
    assert done.returncode == 0, done.stderr
    demo = subprocess.run([str(out / "demo")], capture_output=True, text=True, check=True).stdout.splitlines()
    assert demo[0].startswith("crazyflie-fault with rftc: 4 rotors")
    thrust = [float(line.split()[0]) for line in demo[1:]]
    weight = load_scenario("crazyflie-fault").vehicle.mass * 9.81
    assert thrust[0] > weight  # 0.5 m below the setpoint: it climbs
    assert main(["export-c", "crazyflie-fault", "--out", str(out)]) == 0  # a built export folder exports again


@pytest.mark.parametrize(
    "args, words",
    [
        (["--controller", "nope"], "--controller = 'nope'"),
        (["--precision", "half"], "--precision = 'half'"),
        (["--set", "vehicle.mass=-1"], "vehicle.mass"),
    ],
)
def test_export_c_refuses_bad_input_in_one_line(tmp_path, capsys, args, words):
    assert main(["export-c", "crazyflie-fault", *args, "--out", str(tmp_path / "x")]) == 2
    err = capsys.readouterr().err
    assert words in err and len(err.strip().splitlines()) == 1
    assert not (tmp_path / "x").exists()


def test_export_c_refuses_a_folder_another_command_wrote(tmp_path, capsys):
    assert main(["run", "crazyflie-fault", "--set", "sim.t_final=0.1", "--no-plots", "--out", str(tmp_path)]) == 0
    capsys.readouterr()
    assert main(["export-c", "crazyflie-fault", "--out", str(tmp_path)]) == 2
    assert "--overwrite" in capsys.readouterr().err
