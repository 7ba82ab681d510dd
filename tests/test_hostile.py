"""The last hostile inputs: huge initial states and biases, an unwritable home, a file without base.
Each is a one-line error or a clean run with nothing of NumPy's or Matplotlib's on the terminal."""

import dataclasses
import os
import subprocess
import sys
import warnings

import pytest

from vtolftc import ConfigError, load_scenario, simulate
from vtolftc._jit import CACHE_FOLDER
from vtolftc.scenario.config import to_toml


def _cli(args, tmp_path, home=None):
    env = dict(os.environ)
    env.pop("MPLCONFIGDIR", None)
    env.pop("XDG_CONFIG_HOME", None)
    if home is not None:
        env["HOME"] = home
    if CACHE_FOLDER is not None:  # the compiled loop of this process, wherever HOME points
        env["VTOLFTC_CACHE_DIR"] = str(CACHE_FOLDER.parent)
    return subprocess.run(
        [sys.executable, "-m", "vtolftc.cli", *args], capture_output=True, text=True, cwd=tmp_path, env=env, timeout=600
    )


@pytest.mark.parametrize(
    "setting, key",
    [
        ("initial.position=[1e308,0,0]", "initial.position[0]"),
        ("initial.velocity=[0,0,2e3]", "initial.velocity[2]"),
        ("initial.omega=[5e3,0,0]", "initial.omega[0]"),
        ("faults.T_d=1e300", "faults.T_d"),
        ("faults.tau_d=[0,'2e6*sin(t)',0]", "faults.tau_d[1]"),
        ("faults.rotor_bias=[3e6,0,0,0]", "faults.rotor_bias[0]"),
        ("sim.max_pos_err=1e300", "sim.max_pos_err"),
        ("disturbance.wind=[0,500,0]", "disturbance.wind[1]"),
        ("sensors.gyro_bias=[0,0,50]", "sensors.gyro_bias[2]"),
    ],
)
def test_a_huge_state_or_bias_is_a_one_line_error_naming_the_key(setting, key):
    with pytest.raises(ConfigError) as e:
        load_scenario("practical-b", [setting])
    assert str(e.value).startswith(key) and "\n" not in str(e.value)


def test_a_disturbance_is_bounded_as_it_is_scaled():
    """disturbance.scale multiplies every channel: 2e5 N constant is allowed, scaled by 10 it is not;
    a sinusoid's amplitude counts the same way."""
    base = ["disturbance.kind='constant'", "disturbance.force=[2e5,0,0]", "disturbance.torque=[0,0,0]"]
    load_scenario("practical-b", base)
    with pytest.raises(ConfigError, match="disturbance.force"):
        load_scenario("practical-b", [*base, "disturbance.scale=10"])
    with pytest.raises(ConfigError, match="disturbance.torque"):
        load_scenario(
            "practical-b", ["disturbance.kind='sinusoid'", "disturbance.force=[0,0,0]", "disturbance.torque=[0,0,2e6]"]
        )


def test_every_preset_is_within_the_ranges():
    from vtolftc import preset_names

    for name in preset_names():
        load_scenario(name)


def test_metrics_of_a_diverged_run_warn_of_nothing():
    """A run that ended with huge values: a metric that overflows is None (as every non-finite one), with
    no NumPy warning."""
    r = simulate(load_scenario("practical-a", ["sim.t_final=0.5"]))
    log = r.log.copy()
    log[:, 1:4] = 1e200  # positions past sqrt(max float): |p|^2 overflows
    huge = dataclasses.replace(r, log=log)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        m = huge.metrics()
    assert (
        m["pos_err_final"] is None
        and m["pos_err_final"] != simulate(load_scenario("practical-a", ["sim.t_final=0.5"])).metrics()["pos_err_final"]
    )


def test_a_file_without_base_is_refused_in_one_line_and_a_full_file_flies(tmp_path):
    (tmp_path / "empty.toml").write_text("")
    (tmp_path / "mass.toml").write_text("[vehicle]\nmass = 1.0\n")
    for name in ("empty.toml", "mass.toml"):
        p = _cli(["run", name, "--no-plots"], tmp_path)
        assert p.returncode == 2 and p.stderr.count("\n") == 1, p.stderr
        assert "no base" in p.stderr and "practical-a" in p.stderr and "[controller]" in p.stderr
    full = tmp_path / "full.toml"
    full.write_text(to_toml(load_scenario("practical-a", ["sim.t_final=1"])))  # as a run folder's scenario.toml
    assert load_scenario(full).sim.t_final == 1.0
    (tmp_path / "typo.toml").write_text("[controler]\nk_p = 1\n")
    with pytest.raises(ConfigError, match="controller"):  # the typo is still named, not the missing base
        load_scenario(tmp_path / "typo.toml")


def test_with_an_unwritable_home_nothing_of_matplotlib_reaches_the_terminal(tmp_path):
    """Commands that draw nothing print nothing of Matplotlib's and do not import it; a run with
    figures says in one line that Matplotlib works in a temporary folder, and writes its figures."""
    home = "/proc/vtolftc-no-home"  # a folder nobody can create
    for args in (["keys"], ["run", "practical-a", "--set", "sim.t_final=1", "--no-plots", "--out", "a"]):
        p = _cli(args, tmp_path, home)
        assert p.returncode == 0 and "atplotlib" not in p.stderr, p.stderr
    p = _cli(["run", "practical-a", "--set", "sim.t_final=1", "--out", "b"], tmp_path, home)
    lines = [ln for ln in p.stderr.splitlines() if "atplotlib" in ln]
    assert p.returncode == 0 and len(lines) == 1 and lines[0].startswith("vtolftc: warning:"), p.stderr
    assert (tmp_path / "b" / "fig1_trajectory.png").is_file()
    code = (
        "import sys; from vtolftc.cli import main; "
        "main(['run', 'practical-a', '--set', 'sim.t_final=1', '--no-plots', '--out', 'c']); "
        "print('matplotlib' in sys.modules)"
    )
    env = dict(os.environ, VTOLFTC_CACHE_DIR=str(CACHE_FOLDER.parent)) if CACHE_FOLDER else None
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=tmp_path, env=env)
    assert out.stdout.strip().splitlines()[-1] == "False"
