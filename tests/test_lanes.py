"""The lane form of the kernels (vtolftc.flight.lanes writes vtolftc.sim.lane_kernels; vtolftc.sim.lane_check
flies it): what the generator writes today, the same flight as the scalar kernels (to the bit with the
same elementary functions), and vectorised by the compiler."""

from __future__ import annotations

import json
import os
import re
import subprocess
import sys

import numpy as np
import pytest

from vtolftc.base import records as L
from vtolftc.errors import ConfigError
from vtolftc.flight import lanes
from vtolftc.scenario.config import load_scenario
from vtolftc.sim import lane_kernels as lk
from vtolftc.sim.packing import pack_run

COMPILED_LOOP = False  # its own small functions only (conftest._compiled_once)
PRESETS = ("quad-rotor-fault", "practical-a", "crazyflie-fault", "airframe-fault")
DERIVATIVES = ("filtered_command", "filter", "difference")  # rftc's three ways to the command's derivatives
DRAG = ["vehicle.rate_drag_linear=[2e-3, 2e-3, 4e-3]", "vehicle.rate_drag_quadratic=[1e-4, 1e-4, 2e-4]"]


def _runs(law: str, n: int = lk.LANES, seed: int = 1, modes: bool = False, drag: bool = False) -> list:
    """``n`` runs of ``law``: the presets in turn, each vehicle started off its point by its own offset;
    with ``modes``, rftc's derivative modes in turn too, with ``drag`` every other vehicle's body drag
    (blocks that cannot take their variants)."""
    rng = np.random.default_rng(seed)
    out = []
    for i in range(n):
        sets = [f"controller.derivatives={DERIVATIVES[i % 3]!r}".replace("'", '"')] if modes else []
        sets += DRAG if drag and i % 2 else []
        p = pack_run(load_scenario(PRESETS[i % len(PRESETS)], sets).with_controller(law), law)
        p.x[:3] += rng.normal(scale=0.3, size=3)
        p.x[L.X_W : L.X_W + 3] += rng.normal(scale=0.2, size=3)
        out.append(p)
    return out


def test_the_lane_kernels_are_what_the_generator_writes_today():
    assert lanes.generated() == lanes.TARGET.read_text(), "run: python -m vtolftc.flight.lanes"


def test_every_law_in_lanes_is_its_scalar_kernels_to_the_bit():
    """Run as Python (NUMBA_DISABLE_JIT=1: no compile), for every law: 16 lanes of four airframes, 25
    closed-loop steps, the lane form against each run alone through the package's own scalar kernels
    (the same elementary functions, ``vtolftc.base.elementary``). rftc twice: its block's variant (every
    lane's command filtered) and its general loop (the three modes mixed); se3 twice: the plant's
    variant (no drag) and its general loop (drag on every other lane)."""
    code = (
        "import json, sys; sys.path.insert(0, sys.argv[1]); import numpy as np; import test_lanes as t; "
        "from vtolftc.sim import lane_check; out = {}\n"
        "for case in ('rftc', 'rftc modes', 'se3', 'se3 drag', 'pid', 'indi', 'l1', 'ftc'):\n"
        "    law = case.split()[0]\n"
        "    runs = t._runs(law, modes=case.endswith('modes'), drag=case.endswith('drag'))\n"
        "    xl, ol = lane_check.closed_loop(runs, law, 25, 2e-3, 'lanes')\n"
        "    xs, os_ = lane_check.closed_loop(runs, law, 25, 2e-3, 'scalar')\n"
        "    out[case] = [bool(np.array_equal(xl, xs)), bool(np.array_equal(ol, os_)), float(np.abs(xl - xl[:, :1]).max())]\n"
        "short, _ = lane_check.closed_loop(t._runs('se3')[:5], 'se3', 25, 2e-3, 'lanes')\n"
        "x16, _ = lane_check.closed_loop(t._runs('se3'), 'se3', 25, 2e-3, 'lanes')\n"
        "out['short block'] = bool(np.array_equal(short, x16[:, :5]))\n"
        "print(json.dumps(out))\n"
    )
    done = subprocess.run([sys.executable, "-c", code, os.path.dirname(__file__)], capture_output=True, text=True,
                          env=dict(os.environ, NUMBA_DISABLE_JIT="1"), timeout=300)  # fmt: skip
    assert done.returncode == 0, done.stderr[-3000:]
    got = json.loads(done.stdout.strip().splitlines()[-1])
    assert got.pop("short block"), "a block of 5 runs (padded to 16) flies them as the block of 16 does"
    for law, (same_x, same_out, spread) in got.items():
        assert same_x and same_out, f"{law}: the lanes differ from the same source run one vehicle at a time"
        assert spread > 1e-3, f"{law}: the lanes flew alike, the test would not see a lane mixed up with another"


def _packed(f) -> int:
    """Packed float64 arithmetic instructions (SSE2, AVX, AVX-512) in the compiled code of ``f``."""
    asm = f.inspect_asm(f.signatures[0])
    return len(re.findall(r"^\s*v?(mul|add|sub|div)pd\s", asm, re.M))


def test_compiled_the_lanes_are_vectorised_and_fly_as_the_scalar_kernels():
    """Loops over the lanes of a block, compiled afresh here as the block functions are (arrays not
    aliasing; cached code cannot be inspected): the reference and the plant's RK4 step in its variant
    without drag, gyroscopic and tilt terms, 16 lanes, 300 steps under a wrench of their own. Their code
    is packed arithmetic, and their flight the package's scalar kernels' to the bit (the same elementary
    functions; no fast-math, so LLVM contracts nothing either way). (The
    laws' compiled blocks: benchmarks/bench_lanes.py prints their flight against the scalar kernels.)"""
    from numba import njit

    from vtolftc._jit import NoAliasCompiler
    from vtolftc.model.dynamics import rk4_step
    from vtolftc.model.references import eval_reference

    w = lk.LANES
    plant = lk.ln_rk4_step__veh_plant_terms0

    @njit(error_model="numpy", _nrt=False, pipeline_class=NoAliasCompiler)
    def fly(x, ref, veh, steps, h, ro, sig, wrench, rotor, ks, xs, r_work, dist):
        for k in range(steps):  # one loop over the lanes a root, as the block functions are
            for lane in range(lk.LANES):
                lk.ln_eval_reference(ref, 0, k * h, ro, 0, lane)
            for lane in range(lk.LANES):
                plant(x, 0, h, veh, 0, sig, 0, wrench, 0, rotor, 0, ks, 0, xs, 0, r_work, 0, dist, 0, lane)

    runs = _runs("se3", seed=4)
    rng = np.random.default_rng(5)
    wrench = np.repeat(rng.uniform([7.0, -0.02, -0.02, -0.01], [10.0, 0.02, 0.02, 0.01], (w, 1, 4)), 3, axis=1)

    def lanes_of(a):
        return np.ascontiguousarray(np.stack(a, axis=-1)).reshape(-1)

    def z(*shape):
        return np.zeros(int(np.prod(shape)) * w)

    x, ro = lanes_of([p.x for p in runs]), z(L.N_REFOUT)
    fly(x, lanes_of([p.ref for p in runs]), lanes_of([p.veh for p in runs]), 300, 2e-3, ro, z(3, L.N_CH),
        lanes_of(list(wrench)), z(3, L.MAX_ROTORS), z(4, L.N_X), z(L.N_X), z(3, 3), z(6))  # fmt: skip
    assert _packed(fly) >= 300, _packed(fly)
    for j, p in enumerate(runs):  # each alone, through the package's kernels
        xj, ro_j = p.x.copy(), np.zeros(L.N_REFOUT)
        scratch = (np.zeros((3, L.MAX_ROTORS)), np.zeros((4, L.N_X)), np.zeros(L.N_X), np.zeros((3, 3)), np.zeros(6))
        for k in range(300):
            eval_reference(p.ref, k * 2e-3, ro_j)
            rk4_step(xj, 2e-3, p.veh, np.zeros((3, L.N_CH)), wrench[j], *scratch)
        assert np.array_equal(x.reshape(L.N_X, w)[:, j], xj), j
        assert np.array_equal(ro.reshape(L.N_REFOUT, w)[:, j], ro_j), j
    assert np.abs(x.reshape(L.N_X, w) - x.reshape(L.N_X, w)[:, :1]).max() > 1e-3  # the lanes flew apart


def test_a_command_filter_faster_than_the_control_period_is_refused():
    """The lane form runs the command filter's substeps to FILTER_SUBSTEPS (rftc.LANE_BOUNDS): a filter
    that would need more is refused when the scenario is read, with the field and the largest value."""
    from vtolftc.control import rftc

    h = 2e-3
    ok = rftc.FILTER_SUBSTEPS * rftc.FILTER_SUBSTEP / h * 0.999
    scn = load_scenario("quad-rotor-fault", [f"sim.control_dt={h}", f"controller.filter_bandwidth={ok}"])
    assert scn.controller.filter_bandwidth == ok
    with pytest.raises(ConfigError, match=r"controller\.filter_bandwidth.*at most 500 rad/s at sim\.control_dt = 0\.002"):
        load_scenario("quad-rotor-fault", [f"sim.control_dt={h}", f"controller.filter_bandwidth={1.01 / h}"])
    fast = [f"sim.control_dt={h}", f"controller.filter_bandwidth={1.01 / h}", 'controller.derivatives="filter"']
    assert load_scenario("quad-rotor-fault", fast).controller.filter_bandwidth == 1.01 / h  # no substeps there
