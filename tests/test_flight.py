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
from vtolftc.flight import csource
from vtolftc.flight.export import export_c
from vtolftc.flight.transpile import INT, REAL, Transpiler
from vtolftc.flight.twin import compiler

CC = compiler()
needs_cc = pytest.mark.skipif(CC is None, reason="no C compiler (cc) on this machine")
STRICT = ["-std=c99", "-Wall", "-Wextra", "-Werror", "-pedantic"]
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
def test_every_law_builds_clean_under_strict_c99_in_float(tmp_path):
    """In float (each law's double build is strict too: CController builds with these flags, and
    tests/test_flight_twin.py builds every law)."""
    flags = STRICT + ["-DVT_FLOAT", "-Wdouble-promotion"]
    for law in csource.PORTED:
        for src in (f"law_{law}.c", "vtolftc_stage.c", "vtolftc_elementary.c", "vtolftc.c"):
            done = subprocess.run([CC, *flags, "-O2", "-c", str(csource.C_DIR / src), "-o", str(tmp_path / "x.o")],
                                  capture_output=True, text=True)  # fmt: skip
            assert done.returncode == 0, done.stderr


@pytest.mark.skipif(shutil.which("cppcheck") is None, reason="no cppcheck on this machine (CI installs it)")
def test_cppcheck_finds_nothing():
    for law in csource.PORTED:
        for define in ("-UVT_FLOAT", "-DVT_FLOAT"):
            done = subprocess.run(
                ["cppcheck", "--std=c99", define, "--enable=warning,performance,portability", "--error-exitcode=1",
                 "--quiet", str(csource.C_DIR / f"law_{law}.c"), str(csource.C_DIR / "vtolftc_stage.c"),
                 str(csource.C_DIR / "vtolftc_elementary.c"), str(csource.C_DIR / "vtolftc.c")],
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
    src.write_text(
        '#include "vtolftc_internal.h"\n' + tr.functions_c().replace("static void vt_semantics", "void vt_semantics")
    )
    lib = tmp_path / "s.so"
    done = subprocess.run([CC, *STRICT, "-shared", "-fPIC", "-I", str(csource.C_DIR), str(src), "-o", str(lib), "-lm"],
                          capture_output=True, text=True)  # fmt: skip
    assert done.returncode == 0, done.stderr
    f = getattr(ctypes.CDLL(str(lib)), spec.cname)
    out = (ctypes.c_double * 9)()
    for a, b, n in [(-7.5, 2.0, -7), (7.5, -2.0, 8), (-0.0, 3.0, 0), (5.0, 5.0, -1), (-1e-17, 1.0, 13)]:
        f(ctypes.c_double(a), ctypes.c_double(b), ctypes.c_int(n), out)
        assert list(out) == [float(v) for v in _semantics(a, b, n)], (a, b, n)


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


# ---- a flight computer's processor -------------------------------------------------------------------

ARM_EABI = shutil.which("arm-none-eabi-gcc")
ARM_LINUX = shutil.which("arm-linux-gnueabihf-gcc") and shutil.which("qemu-arm")


@pytest.mark.skipif(ARM_EABI is None, reason="no arm-none-eabi-gcc on this machine (CI installs gcc-arm-none-eabi)")
def test_the_cortex_m4_build_is_clean_keeps_no_globals_and_bounds_its_stack(tmp_path):
    from vtolftc.flight.footprint import cortex_m4

    for preset, controller in (("crazyflie-fault", None), ("rotor-loss", None), ("hexa-fault", "se3")):
        fp = cortex_m4(_export(tmp_path, preset, controller, "float"))
        assert fp["data"] == 0 and fp["bss"] == 0  # nothing but the constant parameters: no globals
        assert 0 < fp["text"] < 64 * 1024
        assert fp["stack_chain"][0] == "vt_step" and 0 < fp["stack"] < 2048, fp


def _replay_lines(preset, n_steps):
    """A recorded run's states and setpoints as the demo's replay lines, every 5th control step."""
    h = load_scenario(preset).sim.control_dt
    scn = load_scenario(preset, [f"sim.t_final={n_steps * h}", f"sim.log_dt={h}", "metrics.settle_time=0.5"])
    ctrl = Controller(scn)
    r = simulate(scn)
    out = []
    for row in r.log[::5]:
        t = row[L.LOG_T]
        sp = ctrl.setpoint_at(t)
        vals = [t, *row[L.LOG_P : L.LOG_P + 3], *row[L.LOG_V : L.LOG_V + 3], *row[L.LOG_Q : L.LOG_Q + 4],
                *row[L.LOG_W : L.LOG_W + 3], *sp.position, *sp.velocity, *sp.acceleration, sp.yaw, sp.yaw_rate,
                sp.yaw_acceleration]  # fmt: skip
        out.append(" ".join(repr(float(v)) for v in vals))
    return "\n".join(out) + "\n"


@pytest.mark.skipif(not ARM_LINUX, reason="no arm-linux-gnueabihf-gcc and qemu-arm here (CI installs them)")
@pytest.mark.parametrize("precision, rtol", [("double", 1e-12), ("float", 1e-6)])
def test_the_arm_build_under_qemu_replays_a_recorded_run_as_the_x86_build(tmp_path, precision, rtol):
    folder = _export(tmp_path, "crazyflie-fault", precision=precision)
    arm = tmp_path / "arm"
    shutil.copytree(folder, arm)
    subprocess.run(["make", "-s", "-C", str(folder)], check=True, capture_output=True)
    subprocess.run(["make", "-s", "-C", str(arm), "CC=arm-linux-gnueabihf-gcc", "CFLAGS=-O2 -static"], check=True,
                   capture_output=True)  # fmt: skip
    steps = _replay_lines("crazyflie-fault", 12_000)  # through the fault at 10 s
    x86 = subprocess.run([str(folder / "demo"), "-"], input=steps, capture_output=True, text=True, check=True).stdout
    on_arm = subprocess.run(["qemu-arm", str(arm / "demo"), "-"], input=steps, capture_output=True, text=True,
                            check=True).stdout  # fmt: skip
    a = np.loadtxt(x86.splitlines())
    b = np.loadtxt(on_arm.splitlines())
    assert a.shape == b.shape == (len(steps.splitlines()), 9)
    scale = np.maximum(np.max(np.abs(a), axis=0), 1e-300)
    assert np.all(np.abs(b - a) <= rtol * scale)
    assert np.ptp(a[:, 4:8]) > 0  # the rotor commands moved: the fault was in the replay


@needs_cc
def test_the_docs_recipe_for_checking_a_port_runs_as_written(tmp_path, monkeypatch):
    """docs/flight.md's twin recipe, on a crazyflie-fault export in a folder named as it names it."""
    from pathlib import Path

    text = (Path(__file__).parents[1] / "docs" / "flight.md").read_text()
    start = text.index("    import numpy as np", text.index("## Checking a port of your own"))
    lines = []
    for ln in text[start:].splitlines():
        if ln and not ln.startswith("    "):
            break  # the indented block ends at the first line of text
        lines.append(ln[4:])
    block = "\n".join(lines)
    assert "c.step(t, x, sp)" in block and "assert np.allclose" in block
    monkeypatch.chdir(tmp_path)
    assert main(["export-c", "crazyflie-fault", "--out", "cf"]) == 0
    exec(compile(block, "docs/flight.md", "exec"), {})
