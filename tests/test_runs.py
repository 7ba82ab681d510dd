"""Closed-loop behaviour, exit statuses, the compiled loop against plain Python."""

import os
import subprocess
import sys

import numpy as np
import pytest
from conftest import quiet
from numpy.testing import assert_allclose

from vtolftc import ConfigError, ExitStatus, simulate


def test_baseline_converges_on_hover_without_faults():
    r = simulate(quiet("paper-b", "sim.t_final=15", "initial.position=[1,-1,4]"), controller="baseline")
    m = r.metrics()
    assert r.status is ExitStatus.COMPLETED
    assert m["pos_err_final"] < 1e-3 and m["yaw_err_final"] < 1e-4
    assert np.linalg.norm(r.pos_err[0]) > 1.5  # it started away from the reference


def test_baseline_converges_on_circle_without_faults():
    r = simulate(
        quiet("paper-a", "sim.t_final=25", "initial.position=[5,0,5]", "initial.velocity=[0,1,0]"),
        controller="baseline",
    )
    m = r.metrics()
    assert r.status is ExitStatus.COMPLETED
    assert m["pos_err_final"] < 1e-3 and m["yaw_err_final"] < 1e-3


def test_rftc_recovers_from_the_fault_where_the_baseline_sinks():
    """Section V-B shortened: faults at 5 s, 10 s horizon, the presets' 1e-5 step."""
    scn = quiet(
        "paper-b",
        "sim.t_final=12",
        "faults.onset=5",
        "sim.dt=1e-5",
        "sim.control_dt=1e-5",
        "disturbance.kind='expression'",
        "initial.position=[-0.5,0.5,4.5]",
    )
    r = simulate(scn, "rftc")
    b = simulate(scn, "baseline")
    assert r.status is ExitStatus.COMPLETED
    assert r.metrics()["pos_err_final"] < 1e-2
    assert b.pos_err[-1, 2] < -0.1 and b.vel_err[-1, 2] < 0  # baseline sinking


def test_divergence_is_a_result_with_data_kept():
    """The paper's law at the coarse 1e-4 s control period: it diverges, and says how."""
    r = simulate(quiet("paper-b", "sim.t_final=1"))
    assert r.status is not ExitStatus.COMPLETED
    assert r.t_end < 1.0 and len(r.time) >= 1 and r.time[-1] == r.t_end
    assert r.metrics()["status"] == r.status.label


def test_compiled_matches_plain_python():
    code = (
        "import numpy as np, sys; sys.path.insert(0, 'tests');"
        "from conftest import quiet; from vtolftc import simulate;"
        "r = simulate(quiet('paper-a', 'sim.t_final=0.02', 'sim.dt=1e-5', 'sim.control_dt=1e-5', 'sim.log_dt=1e-4', 'disturbance.kind=\"expression\"', 'faults.onset=0.01'));"
        "np.save(sys.argv[1], r.log)"
    )
    out = os.path.join(os.environ.get("PYTEST_TMP", "/tmp"), f"plain_{os.getpid()}.npy")
    env = dict(os.environ, NUMBA_DISABLE_JIT="1")
    subprocess.run(
        [sys.executable, "-c", code, out], check=True, env=env, cwd=os.path.dirname(os.path.dirname(__file__))
    )
    plain = np.load(out)
    os.remove(out)
    fast = simulate(
        quiet(
            "paper-a",
            "sim.t_final=0.02",
            "sim.dt=1e-5",
            "sim.control_dt=1e-5",
            "sim.log_dt=1e-4",
            "disturbance.kind='expression'",
            "faults.onset=0.01",
        )
    ).log
    assert fast.shape[0] == 201  # the whole horizon was flown
    assert plain.shape == fast.shape
    assert_allclose(fast, plain, rtol=1e-9, atol=1e-9)


def test_user_disturbance_function_is_applied():
    """A user's ``disturbance_fn`` is added at every RK4 stage: 0.5 N along earth x flies as the scenario's own
    constant disturbance of 0.5 N, bit for bit. The loop that calls it is compiled once: a second function in the
    same process (pulling the other way, plain Python) is the one that acts; a function numba cannot compile, or
    one that raises in flight, is named."""
    from numba import njit

    @njit
    def push(t, x, out):
        out[:] = 0.0
        out[0] = 0.5  # N along earth x

    def pull(t, x, out):  # plain Python: compiled by simulate
        out[0] = -0.5

    def broken(t, x, out):
        out[0] = float(object())  # no type numba knows

    def beyond(t, x, out):  # plain Python, so compiled with its bounds checked
        out[6 if t > 0.2 else 0] = 1.0

    base = quiet("paper-b", "sim.t_final=3", "initial.position=[0,0,5]")
    r0 = simulate(base, "baseline")
    r1 = simulate(base, "baseline", disturbance_fn=push)
    same = simulate(quiet("paper-b", "sim.t_final=3", "initial.position=[0,0,5]", "disturbance.kind='constant'",
                          "disturbance.force=[0.5,0,0]", "disturbance.torque=[0,0,0]"), "baseline")  # fmt: skip
    assert np.array_equal(r1.pos_err, same.pos_err) and np.array_equal(r1["q"], same["q"])
    assert r1.pos_err[-1, 0] > r0.pos_err[-1, 0] + 1e-3  # pushed along +x, the error follows
    r2 = simulate(base, "baseline", disturbance_fn=pull)
    assert r2.pos_err[-1, 0] < r0.pos_err[-1, 0] - 1e-3
    with pytest.raises(ConfigError, match="disturbance_fn"):
        simulate(base, "baseline", disturbance_fn=broken)
    with pytest.raises(ConfigError, match=r"disturbance_fn = .*beyond.*it raised at t = 0\.200"):
        simulate(base, "baseline", disturbance_fn=beyond)  # an IndexError in compiled code: named, not ignored
    with pytest.raises(ConfigError, match=r"it raised at t = 0\.200"):
        simulate(base, "baseline", disturbance_fn=beyond, segment_steps=500)  # in the 5th segment of 500 steps
