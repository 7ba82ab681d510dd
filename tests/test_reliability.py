"""Runs that never lie: exit statuses, bad input, stops, atomic and locked folders, the segmented loop."""

import dataclasses
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
from conftest import quiet

from vtolftc import ExitStatus, load_scenario, simulate
from vtolftc.base.expressions import parse_terms
from vtolftc.base.outputs import LOCK_NAME, MANIFEST_NAME, OutputFolder, write_text
from vtolftc.cli import EXIT_ENDED_EARLY, EXIT_OK, EXIT_USAGE, main
from vtolftc.errors import ConfigError, ConfigTypeError, OutputError, ScenarioNotFound, ScenarioWarning
from vtolftc.scenario.config import Scenario, Sim, Vehicle

ROOT = Path(__file__).resolve().parents[1]
TINY = ["--set", "sim.t_final=0.01", "--set", "sim.dt=1e-4", "--set", "sim.control_dt=1e-4", "--set", "sim.log_dt=1e-3"]
NEG = "-" * 3000 + "1"
HUGE = "+".join(["1"] * 2_500_000)  # a 5 MB expression


@pytest.mark.parametrize(
    "args, fragment",
    [
        (["--set", "sim.t_final=1.0004", "--set", "sim.dt=1e-3", "--set", "sim.control_dt=1e-3"], "whole multiple"),
        (["--set", "faults.T_d='10**10**10'"], "too large"),
        (["--set", "faults.T_d='exp(1000)'"], "too large"),
        (["--set", "faults.T_d='(-8)**0.5'"], "not a real number"),
        (["--set", "faults.T_d='0**-1'"], "divides by zero"),
        (["--set", f"faults.T_d='{NEG}'"], "nested"),
        (["--set", f"faults.T_d='{HUGE}'"], "at most 100,000 characters"),
        (["--set", "faults.T_d='exp(20*t)'"], "overflows at t"),
        (["--set", "faults.T_d='1e200*1e200'"], "faults.T_d"),
        (["--set", "faults.T_d='log(t)'"], "faults.T_d"),
        (["--set", "faults.T_d='1if 2'"], "faults.T_d"),
        (["--set", "vehicle.mass=1e308"], "vehicle.mass"),
        (["--set", "vehicle.gravity=1e308"], "vehicle.gravity"),
        (["--set", "vehicle.inertia=[1e-300,1e-300,1e-300]"], "principal moments"),
        (["--set", "vehicle.mass=abc", "--set", "vehicle.mass=2"], "vehicle.mass = 'abc'"),
        (["--set", "sim.log_dt=1e-5", "--set", "sim.dt=1e-5", "--set", "sim.control_dt=1e-5"], "log_limit_mib"),
        (
            [
                "--set",
                "sim.t_final=5000",
                "--set",
                "sim.log_dt=1e-5",
                "--set",
                "sim.dt=1e-5",
                "--set",
                "sim.control_dt=1e-5",
            ],
            "sim.log_dt",
        ),
        (["--set", 'name="a\\u0000b"'], "name"),
        (["--set", "sim.dt=2"], "sim.dt"),
        (["--controller", "nope"], "--controller"),
        (["--set", "faults.rotor_mode=['ok','ok','ok','gone']"], "faults.rotor_mode[3]"),
    ],
)
def test_bad_input_is_one_line_exit_2_and_nothing_written(args, fragment, capsys, tmp_path):
    out = tmp_path / "out"
    rc = main(["run", "paper-a", "--no-plots", "--out", str(out), *args])
    err = capsys.readouterr().err
    lines = err.strip().splitlines()
    assert rc == EXIT_USAGE
    assert "Traceback" not in err and len(lines) == 1 and lines[0].startswith("vtolftc: error:")
    assert fragment in lines[0] and len(lines[0]) < 600  # a huge value is quoted cut short
    assert not out.exists()  # refused before the folder was touched


@pytest.mark.parametrize("make", ["file", "under_file", "proc"])
def test_an_unusable_out_is_refused_before_the_run(make, tmp_path, capsys):
    f = tmp_path / "afile"
    f.write_text("x")
    out = {"file": f, "under_file": f / "sub", "proc": Path("/proc/vtolftc-nope")}[make]
    t0 = time.perf_counter()
    assert main(["run", "paper-a", "--no-plots", "--out", str(out)]) == EXIT_USAGE
    assert time.perf_counter() - t0 < 30  # refused up front: the 6e6-step run did not start
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "--out" in err[0]


def test_exit_status_says_whether_the_run_reached_t_final(tmp_path, capsys):
    assert (
        main(["run", "paper-b", "--controller", "baseline", "--no-plots", "--out", str(tmp_path / "a"), *TINY])
        == EXIT_OK
    )
    # the paper's law at a 1e-4 s control period diverges within milliseconds (docs/design.md)
    sets = ["--set", "sim.t_final=1", "--set", "sim.dt=1e-4", "--set", "sim.control_dt=1e-4"]
    assert main(["run", "paper-b", "--no-plots", "--out", str(tmp_path / "b"), *sets]) == EXIT_ENDED_EARLY
    m = json.loads((tmp_path / "b" / "metrics.json").read_text())
    assert m["status"] != "completed" and m["t_end"] < 1.0


def test_api_errors_are_the_packages_own_types():
    scn = quiet("paper-b", "sim.t_final=0.01")
    cases = [
        (lambda: load_scenario("paper-b", [1]), ConfigTypeError),
        (lambda: load_scenario("paper-b", "sim.t_final=1"), ConfigTypeError),
        (lambda: load_scenario(123), ConfigTypeError),
        (lambda: simulate(123), ConfigTypeError),
        (lambda: simulate("no-such-preset"), ScenarioNotFound),
        (lambda: simulate(scn, disturbance_fn=123), ConfigTypeError),
        (lambda: simulate(scn, controller="nope"), ConfigError),
        (lambda: simulate(scn, segment_steps=0), ConfigTypeError),
        (lambda: dataclasses.replace(scn.sim, dt=0), ConfigError),
        (lambda: dataclasses.replace(scn, sim=dataclasses.replace(scn.sim, dt=3e-5)), ConfigError),
        (lambda: Scenario(vehicle=Vehicle(mass=-1.0)), ConfigError),
        (lambda: Scenario(vehicle=3), ConfigTypeError),
        (lambda: Sim(t_final=float("nan")), ConfigError),
        (lambda: Scenario(name="../x\0"), ConfigError),
    ]
    for make, kind in cases:
        with pytest.raises(kind):
            make()
    assert issubclass(ConfigTypeError, TypeError) and issubclass(ConfigError, ValueError)
    r = simulate("practical-b", controller="baseline")  # a preset name is a scenario too
    assert r.scenario.name == "practical-b" and r.status is ExitStatus.COMPLETED


def test_legal_but_unintended_input_warns_once_each(capsys):
    with pytest.warns(ScenarioWarning, match="never act"):
        load_scenario("paper-b", ["sim.t_final=10"])
    with pytest.warns(ScenarioWarning, match="rotor 1's fault onset 100 s"):
        load_scenario("quad-rotor-fault", ["faults.rotor_onset=[100,5,5,5]"])
    with pytest.warns(ScenarioWarning, match=r"settled window .* = \[40, 35\] s is empty"):
        load_scenario("paper-b", ["sim.t_final=35"])  # faults at 30 s: no RMS after them
    with pytest.warns(ScenarioWarning, match="keeps only 3 rows"):
        load_scenario("paper-b", ["sim.log_dt=50", "faults.onset=10"])
    assert load_scenario("paper-b").warnings() == []
    assert main(["check", "paper-b", "--set", "sim.t_final=10"]) == 3  # the paper's parameters break (24)-(25)
    err = capsys.readouterr().err.strip().splitlines()
    assert err == ["vtolftc: warning: faults.onset = 30 s is at or after sim.t_final = 10 s: the faults never act"]


def test_legitimate_input_is_accepted(tmp_path):
    long_sum = "+".join(f"0.001*sin({k}*t)" for k in range(1, 996))  # 995 terms
    assert len(parse_terms(long_sum, "x")) == 995
    longer = "+".join(f"0.001*sin({k}*t)-1e-5*cos({k}*t)" for k in range(1, 2201))  # past Python's own parser
    assert len(parse_terms(longer, "x")) == 4400
    assert parse_terms("-" * 40 + "2", "x") == [(0, 2.0, 0.0, 0.0)]
    bom = tmp_path / "bom.toml"
    bom.write_bytes('\ufeffbase = "paper-b"\n[sim]\nt_final = 5\n'.encode())
    assert load_scenario(str(bom)).sim.t_final == 5.0
    prev = "paper-b"
    for i in range(18):  # a chain of 18 base files without a cycle
        f = tmp_path / f"c{i}.toml"
        f.write_text(f'base = "{prev}"\n[sim]\nt_final = {i + 1}\n')
        prev = f.name
    assert load_scenario(str(tmp_path / "c17.toml")).sim.t_final == 18.0
    for i in range(18, 40):
        (tmp_path / f"c{i}.toml").write_text(f'base = "c{i - 1}.toml"\n')
    with pytest.raises(ConfigError, match="at most 32"):
        load_scenario(str(tmp_path / "c39.toml"))


def test_segments_give_the_one_call_run_bit_for_bit():
    """Rotor stage with lag, faults and a hold rotor; a control period of 3 steps, so segments of 1 and 7
    steps cut through control periods and log periods."""
    scn = load_scenario(
        "quad-rotor-fault",
        [
            "sim.t_final=0.6",
            "sim.dt=2e-4",
            "sim.control_dt=6e-4",
            "sim.log_dt=6e-3",
            "faults.onset=0.2",
            "faults.rotor_onset=[0.2,0.3,0.2,0.2]",
            "faults.rotor_mode=['ok','hold','ok','ok']",
        ],
    )
    one = simulate(scn, segment_steps=10**12)
    assert one.status is ExitStatus.COMPLETED
    for seg in (1, 7, None):
        r = simulate(scn, segment_steps=seg)
        assert np.array_equal(r.log, one.log) and np.array_equal(r.stats, one.stats, equal_nan=True)
        assert (r.t_end, r.steps, r.status) == (one.t_end, one.steps, one.status)


def test_a_run_the_last_step_of_a_segment_ends_keeps_its_final_row():
    """The loop logs the state a run ended at on its next pass; where the run ends at the last step of a
    segment, that pass is the same call's, not a next segment's (which never comes: the run has ended).
    A run the omega limit ends at its 4th step, flown in segments of 1 to 4 steps and in one: the same log,
    to the bit, its last row at the step it ended (segments of 1 step lost that row)."""
    scn = load_scenario("practical-a", ["sim.t_final=0.05", "faults.onset=0.02", "sim.max_pos_err=20", "sim.max_omega=20"])
    whole = simulate(scn, "rftc", segment_steps=10_000)
    assert whole.status is ExitStatus.OMEGA_LIMIT and whole.steps == 3
    assert whole.log.shape[0] == 2 and whole.time[-1] == pytest.approx(3 * scn.sim.dt)
    for seg in (1, 2, 3, 4):
        res = simulate(scn, "rftc", segment_steps=seg)
        assert np.array_equal(res.log, whole.log) and np.array_equal(res.stats, whole.stats, equal_nan=True), seg
        assert (res.t_end, res.steps, res.status) == (whole.t_end, whole.steps, whole.status)


def test_a_stop_request_ends_the_run_as_interrupted_with_the_data_so_far():
    scn = quiet("paper-b", "sim.t_final=5", "sim.log_dt=1e-3")
    calls = []
    r = simulate(
        scn, "baseline", stop=lambda: len(calls) > 3, progress=lambda t, tf: calls.append((t, tf)), segment_steps=500
    )
    assert r.status is ExitStatus.INTERRUPTED and not r.status.ok
    assert 0 < r.t_end < 5 and r.time[-1] == r.t_end and r.steps == round(r.t_end / 1e-4)
    full = simulate(scn, "baseline")
    n = r.log.shape[0] - 1  # every row before the stop's own row is the full run's
    assert np.array_equal(r.log[:n], full.log[:n])
    assert r.metrics()["status"] == "interrupted"
    assert all(b == 5 for _, b in calls) and [a for a, _ in calls] == sorted(a for a, _ in calls)


def test_an_output_folder_cleans_what_vtolftc_wrote_and_refuses_the_rest(tmp_path):
    d = tmp_path / "o"
    with OutputFolder(d):
        write_text(d / "a.txt", "1")
        (d / "sub").mkdir()
        write_text(d / "sub" / "b.txt", "2")
    assert json.loads((d / MANIFEST_NAME).read_text())["files"] == ["a.txt", "sub/b.txt"]
    (d / ".vtolftc-tmp-x.json").write_text("left by a killed writer")
    with OutputFolder(d):  # the old files and the leftover go
        assert not (d / "a.txt").exists() and not (d / "sub").exists() and not (d / ".vtolftc-tmp-x.json").exists()
        write_text(d / "c.txt", "3")
    (d / "mine.txt").write_text("a user's file")
    with pytest.raises(OutputError, match="mine.txt"):
        OutputFolder(d).open()
    assert (d / "c.txt").exists() and (d / "mine.txt").exists()  # nothing removed on a refusal
    (d / MANIFEST_NAME).write_text("{not json")
    with pytest.raises(OutputError, match="corrupt"):
        OutputFolder(d).open()


def test_run_into_its_old_folder_leaves_no_stale_figures(tmp_path, capsys):
    out = tmp_path / "r"
    base = ["run", "paper-b", "--controller", "baseline", "--out", str(out), *TINY]
    assert main(base) == EXIT_OK
    assert (out / "fig2_position_yaw.png").is_file()
    assert main([*base, "--no-plots"]) == EXIT_OK
    assert sorted(p.name for p in out.iterdir()) == sorted(
        [LOCK_NAME, MANIFEST_NAME, "metrics.json", "scenario.toml", "timeseries.csv", "timeseries.npz"]
    )


def test_reproduce_refuses_a_folder_it_did_not_write_at_once(tmp_path, capsys):
    (tmp_path / "paper-a_rftc").write_text("a file where a run folder goes")
    t0 = time.perf_counter()
    assert main(["reproduce", "--out", str(tmp_path)]) == EXIT_USAGE
    assert time.perf_counter() - t0 < 30
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "paper-a_rftc" in err[0]


def test_a_scenario_name_cannot_write_outside_the_runs_folder(tmp_path, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)
    f = tmp_path / "s.toml"
    f.write_text('base = "paper-b"\nname = "../../../../elsewhere/x"\n')
    assert main(["run", str(f), "--controller", "baseline", "--no-plots", *TINY]) == EXIT_OK
    written = [p for p in tmp_path.rglob("metrics.json")]
    assert len(written) == 1 and written[0].parent.parent == tmp_path / "runs"


# ---- real processes ----------------------------------------------------------------------


def _start_run(out: Path, *extra) -> subprocess.Popen:
    code = "import sys; from vtolftc.cli import main; sys.exit(main(sys.argv[1:]))"
    return subprocess.Popen(
        [sys.executable, "-c", code, "run", "paper-a", "--out", str(out), *extra],
        cwd=ROOT,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )


def _wait_until_running(proc: subprocess.Popen, out: Path) -> None:
    t0 = time.time()
    while not (out / LOCK_NAME).exists():  # the lock is taken just before the loop starts
        assert proc.poll() is None and time.time() - t0 < 120, proc.communicate()
        time.sleep(0.05)
    time.sleep(1.5)


@pytest.mark.parametrize("sig, code", [(signal.SIGINT, 130), (signal.SIGTERM, 143)])
def test_a_signal_stops_the_run_with_consistent_files(tmp_path, sig, code):
    out = tmp_path / "r"
    proc = _start_run(out)
    _wait_until_running(proc, out)
    if sig == signal.SIGINT:  # a second writer is refused while the first holds the folder
        second = subprocess.run(
            [sys.executable, "-m", "vtolftc.cli", "run", "paper-b", "--out", str(out), "--no-plots"],
            cwd=ROOT,
            capture_output=True,
            text=True,
            timeout=120,
        )
        assert second.returncode == EXIT_USAGE and "another one holds its lock" in second.stderr
    t_sig = time.time()
    proc.send_signal(sig)
    stdout, stderr = proc.communicate(timeout=60)
    took = time.time() - t_sig
    assert proc.returncode == code, stderr
    assert "Traceback" not in stderr
    assert took < 15  # the whole 60 s horizon would take far longer
    m = json.loads((out / "metrics.json").read_text())
    series = np.load(out / "timeseries.npz")
    rows = (out / "timeseries.csv").read_text().strip().splitlines()
    assert m["status"] == "interrupted" and 0 < m["t_end"] < 60
    assert series["t"][-1] == m["t_end"] and len(rows) == len(series["t"]) + 1
    leftovers = [p.name for p in out.iterdir() if p.name.startswith(".vtolftc-tmp-")]
    assert leftovers == []


SIGNAL_WHILE_COMPILING = r"""
import os, signal, sys, time
from numba import njit
from numba.core import event
from vtolftc.cli import StopFlag

class Interrupt(event.Listener):  # the signal arrives while numba compiles
    def on_start(self, ev):
        os.kill(os.getpid(), getattr(signal, sys.argv[1]))
    def on_end(self, ev):
        pass

@njit
def fresh(x):
    return x + 1.0

with StopFlag() as stop:
    event.register("numba:compile", Interrupt())
    try:
        fresh(1.0)
        print("compiled to the end")
    except KeyboardInterrupt:
        print("raised at once", stop.exit_code(), fresh.signatures == [])
with StopFlag() as stop:  # not compiling: the first signal only asks the run to stop
    os.kill(os.getpid(), signal.SIGINT)
    time.sleep(0.05)
    print("flag", stop())
"""


@pytest.mark.parametrize("sig, code", [("SIGINT", 130), ("SIGTERM", 143)])
def test_a_signal_while_numba_compiles_stops_at_once(sig, code):
    """The loop's first compile takes about a minute on a fresh install, and nothing has been flown while it
    runs: the first Ctrl-C (or SIGTERM) stops the command there, rather than after the compile (it once took the
    whole minute); once flying, the first signal only asks the run to stop at its next segment."""
    out = subprocess.run([sys.executable, "-c", SIGNAL_WHILE_COMPILING, sig], cwd=ROOT, capture_output=True,
                         text=True, timeout=120)  # fmt: skip
    assert out.returncode == 0, out.stderr
    assert out.stdout.split("\n")[:2] == [f"raised at once {code} True", "flag True"], out.stdout


def test_an_interrupted_command_exits_with_its_signals_status(capsys):
    """KeyboardInterrupt out of a command (a second signal, or one while compiling) exits 128 + the signal that
    stopped it, with one line and no traceback."""
    from vtolftc.cli import _run_handler

    def stopped_by(signum):
        def handler(args, stop):
            stop.signum = signum
            raise KeyboardInterrupt

        return handler

    assert _run_handler(stopped_by(signal.SIGTERM), None) == 143
    assert _run_handler(stopped_by(signal.SIGINT), None) == 130
    err = capsys.readouterr().err
    assert err.count("vtolftc: interrupted") == 2 and "Traceback" not in err


def test_without_a_writable_cache_the_tool_still_runs_and_says_so_once(tmp_path):
    """No folder to keep compiled code in: the command compiles in memory, works, and says so in one
    line. ``vtolftc fdi`` over a saved rotor loss compiles only the detector's step (a few seconds; ``check``
    compiles every law's step, about 35 s), and its verdict is that compiled step's output."""
    run = tmp_path / "run"
    flown = simulate(load_scenario("rotor-loss", ["faults.onset=2", "sim.t_final=5", "sim.log_dt=1e-3"]))
    flown.save(run, formats=())
    t_det = flown.metrics()["fdi_detected_t"]
    blocker = tmp_path / "a_file"
    blocker.write_text("not a folder")
    tmpdir = tmp_path / "tmp"
    tmpdir.mkdir()
    (tmpdir / f"vtolftc-cache-{os.getuid()}").write_text("not a folder either")
    env = {k: v for k, v in os.environ.items() if k not in ("VTOLFTC_CACHE_DIR", "NUMBA_CACHE_DIR", "XDG_CACHE_HOME")}
    env.update(HOME=str(blocker / "home"), TMPDIR=str(tmpdir))
    out = subprocess.run(
        [sys.executable, "-m", "vtolftc.cli", "fdi", str(run), "--json"],
        cwd=ROOT,
        env=env,
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert out.returncode == EXIT_OK, out.stderr
    assert json.loads(out.stdout)["detections"] == [{"rotor": 1, "t": t_det}]  # the compiled detector's verdict
    notes = [ln for ln in out.stderr.splitlines() if "no writable cache folder" in ln]
    assert len(notes) == 1 and notes[0].startswith("vtolftc: warning:") and "Traceback" not in out.stderr
