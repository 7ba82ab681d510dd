"""The batch engine's lanes (``simulate_batch(..., engine="lanes")``, vtolftc.sim.lane_batch): the loop in lane
form flies each run as the scalar engine's ``run_loop`` does, to the bit, whatever its lanes do
(runs that end early, diverge, are stopped, or differ in vehicle, rotor stage, horizon and log period)."""

from __future__ import annotations

import copy
import json
import os
import subprocess
import sys

import numpy as np
import pytest

from vtolftc import load_scenario, simulate
from vtolftc.base import records as L
from vtolftc.errors import ConfigError
from vtolftc.scenario.config import log_rows
from vtolftc.sim.packing import pack_run

COMPILED_LOOP = True  # the engine's refusals and the scalar loop's segments fly compiled (conftest._compiled_once)
T = 0.04  # [s] of flight a case flies: 40 steps at the presets' 1 ms, as Python
# (preset, settings): every airframe and stage the presets have, a rotor fault that starts mid-flight, a rotor
# locked in place, the exact split, an isolated lost rotor, a run the omega limit ends at its 4th step, a law
# that stops where its barrier is left, and horizons and log periods of their own
CASES = (
    ("practical-a", [f"sim.t_final={T}"]),
    ("quad-rotor-fault-sized", [f"sim.t_final={T}", "faults.onset=0.01", "faults.rotor_eps=[0.5,0,0,0]"]),
    ("quad-rotor-fault", [f"sim.t_final={T * 0.8}", "faults.onset=0.012", 'faults.rotor_mode=["hold","ok","ok","ok"]']),
    ("practical-a", [f"sim.t_final={T}", "faults.onset=0.01", "faults.rotor_eps=[0.3,0,0,0]", "sim.log_dt=0.004"]),
    ("hexa-rotor-loss", [f"sim.t_final={T * 0.7}", "sim.log_dt=0.003", "faults.onset=0.01"]),
    ("practical-a", [f"sim.t_final={T}", "sim.max_pos_err=20", "sim.max_omega=20"]),
    ("crazyflie-fault", [f"sim.t_final={T * 1.3}"]),
    ("paper-a", [f"sim.t_final={T / 40}", 'controller.on_barrier_left="stop"', "initial.euler=[0.3,0.2,0.0]"]),
)


# a campaign's block: one mission, each run's faults of its own size and onset (the lanes' banks of one shape)
CAMPAIGN = tuple(("quad-rotor-fault-sized", [f"sim.t_final={T}", f"faults.onset={0.004 * i:.3f}", f"faults.eps={0.05 * (i + 1):.2f}",
                                             f"faults.rotor_eps=[{0.1 * (i + 1):.1f},0,0,0]"]) for i in range(6))  # fmt: skip


def packed_cases(law: str, cases=CASES) -> list:
    out = []
    for name, sets in cases:
        scn = load_scenario(name, sets).with_controller(law)
        out.append((scn, pack_run(scn, law)))
    return out


def scalar_run(scn, p, stop_at: int | None = None) -> tuple:
    """One run through the scalar engine's ``run_loop``, in one segment, or stopped at step ``stop_at``
    (interrupted there, as ``simulate_batch``'s stop does)."""
    from vtolftc.sim import loop

    p = copy.deepcopy(p)
    rows = log_rows(scn.sim)
    log, stats, lp = np.zeros((rows, L.N_LOG)), np.zeros(L.N_STAT), np.zeros(L.N_LOOP)
    loop.init_loop(lp, stats, p.ref)
    fly = loop.run_loop
    code = fly(*p.loop_args(log, stats, lp), p.n_steps + 1 if stop_at is None else stop_at)
    if stop_at is not None and code == L.EXIT_RUNNING:
        lp[L.LOOP_STATUS] = L.EXIT_INTERRUPTED
        code = fly(*p.loop_args(log, stats, lp), p.n_steps + 1)
    return code, log[: int(lp[L.LOOP_N_LOG])], stats, lp


def same(a, b) -> bool:
    return bool(np.array_equal(a, b, equal_nan=True))


def compare(law: str, segment: int | None = None, stop_at: int | None = None, campaign: bool = False,
            cases=None) -> dict:  # fmt: skip
    """Every case of ``CASES`` (or ``CAMPAIGN``) flown by ``law`` in one block, in segments of ``segment`` steps
    (one: the whole flight), stopped at ``stop_at``; each run against ``scalar_run``: [code, log, stats, loop
    state] equal. ``uniform``: whether the block took the signals' pass for banks of one shape."""
    from vtolftc.sim import lane_loop
    from vtolftc.sim.lane_batch import Block

    cases = packed_cases(law, cases or (CAMPAIGN if campaign else CASES))
    rows = max(log_rows(s.sim) for s, _ in cases)
    block = Block([copy.deepcopy(p) for _, p in cases], list(range(len(cases))), rows)
    uniform = bool(block.bo[lane_loop.BO_UNIFORM].all())
    while block.live:
        if stop_at is not None and block.k == stop_at:
            block.interrupt()
        block.advance(segment or (stop_at if stop_at is not None and block.k < stop_at else block.k_end))
    out = {}
    for (scn, p), (code, series, stats, lp) in zip(cases, block.results(), strict=True):
        t_code, t_series, t_stats, t_lp = scalar_run(scn, p, stop_at)
        out[f"{scn.name} {len(out)}"] = [code == t_code, same(series, t_series), same(stats, t_stats), same(lp, t_lp),
                                         int(code), int(lp[L.LOOP_K])]  # fmt: skip
    return {"uniform": uniform, "runs": out}


def test_a_block_of_lanes_flies_each_run_as_the_scalar_loop():
    """As Python (NUMBA_DISABLE_JIT=1: no compile), for every law and the baseline: the eight cases in one block
    (eight lanes repeat its first run), against each run alone through ``run_loop`` (the same source and elementary
    functions). Equal to the bit: exit code, every log row, every statistic, the loop's whole state.
    rftc again in segments of 7 steps (the runs that end at a segment's last step end in the next), and stopped
    at step 17 (every run still flying ends there, interrupted, with its row). se3 and rftc again on a campaign's
    block (one mission, faults of their own sizes and onsets): its signals in one pass for every lane."""
    code = (
        "import json, sys; sys.path.insert(0, sys.argv[1]); import test_lane_batch as t; out = {}\n"
        "for law in ('rftc', 'baseline', 'se3', 'indi', 'pid', 'l1', 'ftc'):\n"
        "    out[law] = t.compare(law)\n"
        "out['rftc, segments of 7'] = t.compare('rftc', segment=7)\n"
        "out['rftc, stopped at 17'] = t.compare('rftc', stop_at=17)\n"
        "out['se3, a campaign'] = t.compare('se3', campaign=True)\n"
        "out['rftc, a campaign'] = t.compare('rftc', campaign=True)\n"
        "print(json.dumps(out))\n"
    )
    done = subprocess.run([sys.executable, "-c", code, os.path.dirname(__file__)], capture_output=True, text=True,
                          env=dict(os.environ, NUMBA_DISABLE_JIT="1"), timeout=300)  # fmt: skip
    assert done.returncode == 0, done.stderr[-3000:]
    got = json.loads(done.stdout.strip().splitlines()[-1])
    codes = set()
    for what, block in got.items():
        assert block["uniform"] == what.endswith("campaign"), f"{what}: the signals' pass for banks of one shape"
        for run, (c, log, stats, lp, code, steps) in block["runs"].items():
            assert c and log and stats and lp, f"{what}, {run}: [code, log, stats, loop state] equal: {[c, log, stats, lp]}"
            codes.add(code)
            if what == "rftc, stopped at 17" and steps >= 17:
                assert code == L.EXIT_INTERRUPTED and steps == 17, (run, code, steps)
    # the cases end as they are meant to: completed, the omega limit, the barrier left, interrupted
    assert {L.EXIT_COMPLETED, L.EXIT_OMEGA_LIMIT, L.EXIT_BARRIER_LEFT, L.EXIT_INTERRUPTED} <= codes, codes


def test_the_lanes_refuse_what_they_do_not_cover_and_the_engine_must_be_named():
    """A run the lane form does not cover (here: a measurement stage) flies the scalar engine, as without
    ``engine="lanes"``: the same result to the bit. An unknown engine is refused, naming the field."""
    from vtolftc.sim.batch import simulate_batch
    from vtolftc.sim.lane_batch import lane_reason

    scn = load_scenario("quad-rotor-fault-noisy", ["sim.t_final=0.05"])
    assert "[sensors]" in lane_reason(pack_run(scn.with_controller("se3"), "se3"))
    assert lane_reason(pack_run(load_scenario("practical-a").with_controller("se3"), "se3")) is None
    a = simulate_batch([(scn, "se3")], engine="lanes")[0]
    b = simulate_batch([(scn, "se3")])[0]
    assert same(a.log, b.log) and same(a.stats, b.stats)
    with pytest.raises(ConfigError, match=r"engine.*'fast'.*one of 'scalar', 'lanes'"):
        simulate_batch([(scn, "se3")], engine="fast")


FAR = (("quad-rotor-fault", ["sim.t_final=0.05", "faults.onset=0.01", 'faults.T_d="0.1*sin(1e8*t + 0.5)"']),)


def test_a_signal_whose_angle_passes_the_sines_domain_flies_finite_and_alike_in_both_engines():
    """A fault signal sin(1e8 t + 0.5) reaches 6e6 rad, past the straight-line sine's domain (1.6e6 rad):
    the bank's angle goes through ``elementary.angle`` first (whole turns off), so the run flies to its
    horizon, finite, on the scalar engine (compiled), and in lanes as on the scalar loop, to the bit (as
    Python: the suite compiles no lane block)."""
    from vtolftc.sim.lane_batch import lane_reason

    scn = load_scenario(*FAR[0])
    assert lane_reason(pack_run(scn.with_controller("se3"), "se3")) is None  # flown in lanes
    res = simulate(scn, "se3")
    assert res.status.label == "completed" and np.isfinite(res.log).all()
    t, t_d = res["t"], res["T_d"]
    on = t >= 0.01
    assert np.ptp(t_d[on]) > 0.05 and np.all(t_d[~on] == 0.0)  # the fault acted, from its onset
    assert np.abs(t_d[on] - 0.1 * np.sin(1e8 * t[on] + 0.5)).max() < 1e-15  # as the C library's sine of 6e6 rad
    code = ("import json, sys; sys.path.insert(0, sys.argv[1]); import test_lane_batch as t\n"
            "print(json.dumps(t.compare('se3', cases=t.FAR)))\n")  # fmt: skip
    done = subprocess.run([sys.executable, "-c", code, os.path.dirname(__file__)], capture_output=True, text=True,
                          env=dict(os.environ, NUMBA_DISABLE_JIT="1"), timeout=300)  # fmt: skip
    assert done.returncode == 0, done.stderr[-3000:]
    (run,) = json.loads(done.stdout.strip().splitlines()[-1])["runs"].values()
    assert run[:4] == [True, True, True, True] and run[4] == 0  # code, log, stats, loop state; completed
