"""The checklist of ``vtolftc.control.law`` is true: a new law is one file plus one registry line.

A copy of the package gets one new module (``control/damped.py``: the SE(3) law's outer loops with a
rate damping of its own, a key, a parameter and a state field) and one line in
``control/registry.py``; nothing else is edited. The copy then flies the new law through every
entry point: ``vtolftc keys`` and ``--controller`` help name it, ``vtolftc run --controller
damped`` and ``vtolftc compare`` (whose default is every registered controller) fly it,
``Controller.step`` gives the simulator's first command and ``simulate_batch`` its metrics, and
its key changes what it commands.

The entry points run with numba's JIT off (``NUMBA_DISABLE_JIT=1``: the same source executed by Python, over
0.2 s of flight), so that the copy compiles nothing it does not need; a second process with the JIT on
compiles the new law's step kernel and checks it gives the first command the entry points gave.
"""

import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
COMPILED_LOOP = False  # its copies run in subprocesses of their own (conftest._compiled_once)

NEW_LAW = '''"""A test law: the SE(3) law's outer loops with a rate damping of its own."""

from .._jit import kernel
from ..base.schema import key
from ..base import records as L
from ..base.records import Record
from . import se3
from .common import body_torque
from .law import Law

PARAMS = Record(se3.PARAMS.size)  # the SE(3) gains, then this law's
C_DAMP = PARAMS.field(1)
STATE = L.law_state()
CS_STEPS = STATE.field(1)  # control steps taken


@kernel
def damped_step(x, t, ref, veh, cp, cs, h, wk, vw, out):
    se3.geometric_outer_loop(x, ref, veh, cp, wk, vw, out)
    nu = vw[1]
    for i in range(3):
        nu[i] -= cp[C_DAMP] * x[L.X_W + i]
    body_torque(veh[L.VEH_J : L.VEH_J + 9], nu, x[L.X_W], x[L.X_W + 1], x[L.X_W + 2], out, L.CO_TAU)
    cs[CS_STEPS] += 1.0


KEYS = {"damped_rate_gain": key(5.0, "float", lo=0.0, lo_open=False, doc="damped: extra rate damping [1/s]")}


def pack(c, cp, ctx):
    se3.pack(c, cp, ctx)
    cp[C_DAMP] = c.damped_rate_gain


LAW = Law("damped", "SE(3) with extra rate damping (a test law)", damped_step, PARAMS, STATE, KEYS, pack)
'''

SCRIPT = r"""
import json, subprocess, sys
from pathlib import Path
import numpy as np
import vtolftc
from vtolftc import Controller, load_scenario, simulate
from vtolftc.sim.batch import simulate_batch
from vtolftc.control.registry import CONTROLLERS

assert vtolftc.__file__.startswith(sys.argv[1]), vtolftc.__file__
out = Path(sys.argv[2])
cli = [sys.executable, "-m", "vtolftc.cli"]
sets = ["--set", "sim.t_final=0.2", "--set", "initial.position=[0.5,-0.5,4.5]"]
res = {"controllers": list(CONTROLLERS)}
res["keys"] = subprocess.run(cli + ["keys"], capture_output=True, text=True).stdout
res["help"] = subprocess.run(cli + ["run", "--help"], capture_output=True, text=True).stdout
run = subprocess.run(cli + ["run", "quad-rotor-fault", "--controller", "damped", "--no-plots", "--out", str(out / "run")] + sets,
                     capture_output=True, text=True)
res["run_rc"] = run.returncode
res["run_metrics"] = json.loads((out / "run" / "metrics.json").read_text())
cmp = subprocess.run(cli + ["compare", "quad-rotor-fault", "--no-plots", "--out", str(out / "cmp")] + sets, capture_output=True,
                     text=True)
res["compare_rc"] = cmp.returncode
res["compare_md"] = (out / "cmp" / "COMPARE.md").read_text()
scn = load_scenario("quad-rotor-fault", ["sim.t_final=0.2", "initial.position=[0.5,-0.5,4.5]"])
r = simulate(scn, "damped")
c = Controller(scn, "damped")
cmd = c.step(0.0, c.initial_state())
res["step_equals_simulate"] = bool(cmd.thrust == r["T_n"][0] and np.array_equal(cmd.torque, r["tau_n"][0]))
res["first_command"] = [cmd.thrust, *cmd.torque.tolist()]
res["state_counts_steps"] = float(c._cs[0])
b = simulate_batch([(scn, "damped")])[0]
timing = ("wall_time_s", "compile_time_s", "steps_per_s", "realtime_factor")
res["batch_equals_simulate"] = {k: v for k, v in b.metrics().items() if k not in timing} == {
    k: v for k, v in r.metrics().items() if k not in timing}
undamped = load_scenario("quad-rotor-fault", ["sim.t_final=0.2", "initial.position=[0.5,-0.5,4.5]",
                                              "controller.damped_rate_gain=0"])
se3 = simulate(undamped, "se3")
res["gain_zero_is_se3"] = bool(np.array_equal(simulate(undamped, "damped")["tau_n"], se3["tau_n"]))
res["gain_changes_torque"] = not np.array_equal(r["tau_n"], se3["tau_n"])
print(json.dumps(res))
"""


COMPILED = r"""
import json, sys
import numba
import numpy as np
from vtolftc import Controller, load_scenario
from vtolftc.base import records as L
from vtolftc.control import damped


assert numba.config.DISABLE_JIT == 0
c = Controller(load_scenario("quad-rotor-fault", ["sim.t_final=0.2", "initial.position=[0.5,-0.5,4.5]"]), "damped")
p = c.packed()
out = np.zeros(L.N_COUT)
ref = np.empty(L.N_REFOUT)
sp = c.setpoint_at(0.0).as_array()
damped.damped_step(c.initial_state(), 0.0, sp, p["law_veh"], p["cp"], np.zeros(4), c.period, np.empty((4, 3, 3)),
                   np.empty((5, 3)), out)
print(json.dumps({"compiled": damped.damped_step.signatures != [], "command": [out[L.CO_T], *out[L.CO_TAU:L.CO_TAU + 3]]}))
"""


def test_a_new_law_is_one_file_plus_one_registry_line_and_flies_in_every_entry_point(tmp_path):
    src = tmp_path / "src"
    pkg = src / "vtolftc"
    shutil.copytree(ROOT / "src" / "vtolftc", pkg, ignore=shutil.ignore_patterns("__pycache__"))
    (pkg / "control" / "damped.py").write_text(NEW_LAW)
    reg = pkg / "control" / "registry.py"
    text = reg.read_text()
    head = "LAW_MODULES = (\n"
    at = text.index("\n)\n", text.index(head)) + 1  # the end of the list of law modules
    reg.write_text(text[:at] + '    "damped",\n' + text[at:])  # the one registry line

    env = dict(os.environ, PYTHONPATH=str(src), VTOLFTC_CACHE_DIR=str(tmp_path / "cache"), NUMBA_DISABLE_JIT="1")
    p = subprocess.run(
        [sys.executable, "-c", SCRIPT, str(src), str(tmp_path / "out")],
        cwd=tmp_path,
        env=env,
        capture_output=True,
        text=True,
        timeout=900,
    )
    assert p.returncode == 0, p.stderr[-3000:]
    res = json.loads(p.stdout.strip().splitlines()[-1])
    env.pop("NUMBA_DISABLE_JIT")
    q = subprocess.run(
        [sys.executable, "-c", COMPILED], cwd=tmp_path, env=env, capture_output=True, text=True, timeout=600
    )
    assert q.returncode == 0, q.stderr[-3000:]
    compiled = json.loads(q.stdout.strip().splitlines()[-1])
    assert (
        compiled["compiled"] and compiled["command"] == res["first_command"]
    )  # numba compiles it, to the same command
    assert res["controllers"][-1] == "damped"
    assert "controller.damped_rate_gain" in res["keys"]
    assert "damped: SE(3) with extra rate damping" in " ".join(res["help"].split())  # argparse wraps it
    assert res["run_rc"] == 0 and res["run_metrics"]["controller"] == "damped"
    assert res["compare_rc"] == 0 and "damped" in res["compare_md"]
    assert res["step_equals_simulate"] and res["state_counts_steps"] == 1.0
    assert res["batch_equals_simulate"]
    assert res["gain_zero_is_se3"] and res["gain_changes_torque"]
