"""The batch engine's lanes: runs flown ``LANES`` at a time by the loop in lane form (``sim.lane_loop``).

``simulate_batch(..., engine="lanes")`` flies here every run the lane form covers (``lane_reason`` says
why one is not: it then flies the scalar engine, ``run_loop``, as every run does by default). The runs
are sorted by what their lanes must share (the law, the control period in steps) and then by what
makes a block's loops take one path (the rotor stage, the plant's terms, rftc's derivative mode, the
horizon), and cut into blocks of ``LANES``; a short block is filled with copies of its first run,
which fly but are not returned. Each block's arrays are the packed runs side by side (number i of
lane l at i * LANES + l), and its law's driver (``lane_kernels.<law>_fly``) advances it a segment at
a time, the blocks spread over threads (the drivers release the GIL).

A run flown here gives what ``run_loop`` gives, to the bit (``tests/test_lane_batch.py``; compiled,
``benchmarks/lanes_equal_simulate.py``): both call the elementary functions of ``vtolftc.base.elementary``.
"""

from __future__ import annotations

import math
from concurrent.futures import ThreadPoolExecutor

import numpy as np

from ..base import elementary
from ..base import records as L
from ..control import registry, rftc
from ..model.actuators import ROTOR_HOLD
from . import lane_kernels as lk
from . import lane_loop as ll
from .loop import SCRATCH_NAMES, init_loop, make_scratch, oldest_first
from .segments import fly_in_segments

LANES = lk.LANES


def lane_reason(p) -> str | None:
    """Why the packed run ``p`` cannot fly in lanes, or None where it can."""
    law = registry.LAWS[int(p.cp[L.C_KIND])]
    if not law.selectable:
        return f"its law {law.name!r} is stepped from Python"
    for field, what in ((L.SIM_SENSORS, "[sensors]"), (L.SIM_WIND_ON, "wind")):
        if p.sim[field] != 0.0:
            return f"{what} has no lane form yet"
    return None


def _order(p) -> tuple:
    """What a block's lanes must share first, then what makes its loops take one path."""
    return (int(p.cp[L.C_KIND]), int(p.sim[L.SIM_CTRL_EVERY]), p.stage_kind, p.veh[L.VEH_PLANT_TERMS],
            p.cp[rftc.C_DERIV] if int(p.cp[L.C_KIND]) == registry.LAW_CODES["rftc"] else 0.0, -p.n_steps)  # fmt: skip


def blocks_of(packed: list) -> list[list[int]]:
    """The runs (their indices) of each block: sorted by ``_order``, cut where the law or the control period
    changes and every ``LANES`` runs."""
    order = sorted(range(len(packed)), key=lambda i: _order(packed[i]))
    out: list[list[int]] = []
    for i in order:
        key = _order(packed[i])[:2]
        if out and len(out[-1]) < LANES and _order(packed[out[-1][0]])[:2] == key:
            out[-1].append(i)
        else:
            out.append([i])
    return out


def _decay(veh: np.ndarray, dt: float) -> np.ndarray:
    """The rotor lag factors spinning up and down at the three stage times, as the loop computes them."""
    d = np.zeros((2, 3))
    for j, tc in enumerate((veh[L.VEH_ROTOR_TAU], veh[L.VEH_ROTOR_TAU_DOWN])):
        for i in range(3):
            d[j, i] = elementary.exp(-0.5 * i * dt / tc) if tc > 0.0 else 0.0
    return d


class Block:
    """One block's arrays (``lane_loop.ARRAYS``, each flat), its per-lane numbers and its runs' logs."""

    def __init__(self, packed: list, runs: list[int], rows: int):
        self.runs = runs
        lanes = [packed[i] for i in runs] + [packed[runs[0]]] * (LANES - len(runs))
        n_terms = max(1, max(p.bank.terms.shape[0] for p in lanes))
        m = max(p.bank.in_use() for p in lanes)  # the channels any lane evaluates (SignalBank.head)
        self.law = registry.LAWS[int(lanes[0].cp[L.C_KIND])].name
        self.every = int(lanes[0].sim[L.SIM_CTRL_EVERY])
        self.k_end = max(p.n_steps for p in lanes) + 1

        def flat(vectors) -> np.ndarray:
            return np.ascontiguousarray(np.stack(vectors, axis=-1)).reshape(-1)

        def terms(p):
            out = np.zeros((n_terms, 4))
            out[: p.bank.terms.shape[0]] = p.bank.terms
            return out

        decays = [_decay(p.veh, p.sim[L.SIM_DT]) for p in lanes]
        lp, stats = np.zeros((LANES, L.N_LOOP)), np.zeros((LANES, L.N_STAT))
        for ln, p in enumerate(lanes):
            init_loop(lp[ln], stats[ln], p.ref)
        got = {
            "x": [p.x for p in lanes], "sim": [p.sim for p in lanes], "veh": [p.veh for p in lanes],
            "cveh": [p.cveh for p in lanes], "ref": [p.ref for p in lanes], "cp": [p.cp for p in lanes],
            "cs": [p.cs for p in lanes], "terms": [terms(p) for p in lanes],
            "onset": [p.bank.head(m)[2] for p in lanes], "since": [p.bank.head(m)[3] for p in lanes],
            "rf": [p.rf for p in lanes], "lp": list(lp), "stats": list(stats),
            "decay": decays,
            "rf_alloc": [lp[ln, L.LOOP_FDI_RF : L.LOOP_FDI_RF + L.N_RF] if p.sim[L.SIM_FDI_ISOLATE] != 0.0 else p.rf
                         for ln, p in enumerate(lanes)],  # the rotors the allocation takes out
        }  # fmt: skip
        # the scratch as the scalar loop's (its arrays by name), and the lanes' own: a log row, two numbers
        zeros = dict(zip(SCRATCH_NAMES, (a.shape for a in make_scratch()), strict=True))
        zeros.update(row=(L.N_LOG,), acc=(), tau=())
        self.arrays = tuple(flat(got[a]) if a in got else np.zeros(math.prod(zeros[a]) * LANES) for a in ll.ARRAYS)
        self.start = flat([p.bank.head(m)[1].astype(np.int64) for p in lanes])
        self.fl = np.zeros((ll.N_FL, LANES))
        self.it = np.zeros((ll.N_IT, LANES), dtype=np.int64)
        self.bo = np.zeros((ll.N_BO, LANES), dtype=np.bool_)
        for ln, p in enumerate(lanes):
            dt, veh, n_rot = p.sim[L.SIM_DT], p.veh, int(p.veh[L.VEH_N_ROTORS])
            self.fl[[ll.FL_H, ll.FL_H_CTRL, ll.FL_DECAY_UP, ll.FL_DECAY_DOWN], ln] = dt, dt * self.every, *decays[ln][:, 2]
            self.it[[ll.IT_N, ll.IT_N_ROT, ll.IT_N_CH, ll.IT_LOG_EVERY], ln] = p.n_steps, n_rot, m, int(p.sim[L.SIM_LOG_EVERY])
            self.it[ll.IT_OWNER, ln] = ln if ln < len(runs) else -1
            staged = p.stage_kind != L.ROTOR_STAGE_NONE
            self.bo[ll.BO_ROTOR_STAGE, ln] = staged
            self.bo[ll.BO_ISOLATING, ln] = staged and veh[L.VEH_ISOLATE] != 0.0
            self.bo[ll.BO_HOLDING, ln] = staged and any(int(p.rf[L.RF_MODE + j]) == ROTOR_HOLD for j in range(n_rot))
            self.bo[ll.BO_FDI, ln] = p.sim[L.SIM_FDI_ON] != 0.0
            self.bo[ll.BO_FDI_ISOLATE, ln] = p.sim[L.SIM_FDI_ISOLATE] != 0.0
        self.it[ll.IT_STATUS] = L.EXIT_RUNNING
        first = lanes[0].bank
        self.bo[ll.BO_UNIFORM] = all(np.array_equal(p.bank.head(m)[1], first.head(m)[1])
                                     and np.array_equal(p.bank.terms[:, 0], first.terms[:, 0]) for p in lanes)  # fmt: skip
        self.log = np.zeros((LANES, rows, L.N_LOG))
        self.out_lp, self.out_stats = np.zeros((LANES, L.N_LOOP)), np.zeros((LANES, L.N_STAT))
        self.fly = getattr(lk, f"{self.law}_fly")
        self.k = 0
        self.live = len(runs)

    def advance(self, steps: int) -> None:
        if self.live:
            k_stop = min(self.k + steps, self.k_end)
            self.live = self.fly(self.arrays, self.start, self.fl, self.it, self.bo, self.log, self.out_lp,
                                 self.out_stats, self.k, k_stop, self.every)  # fmt: skip
            self.k = k_stop

    def interrupt(self) -> None:
        running = (self.it[ll.IT_OWNER] >= 0) & (self.it[ll.IT_STATUS] == L.EXIT_RUNNING)
        self.it[ll.IT_STATUS, running] = L.EXIT_INTERRUPTED

    def results(self) -> list[tuple]:
        """(exit code, log rows oldest first, stats, loop state) of each of its runs, in its order."""
        out = []
        for o in range(len(self.runs)):
            lp = self.out_lp[o].copy()
            series = oldest_first(self.log[o], int(lp[L.LOOP_N_LOG]))
            out.append((int(lp[L.LOOP_STATUS]), series, self.out_stats[o].copy(), lp))
        return out


def fly_lanes(packed: list, rows: int, stop, tick, seconds: float, threads: int) -> tuple[list[tuple], float, float]:
    """Fly the packed runs (each ``lane_reason`` None) to their ends in blocks, each log a ring of ``rows``
    rows: ``batch._fly``'s contract. Returns ([(exit code, log rows, stats, loop state) per run], wall s,
    the first segment's s)."""
    blocks = [Block(packed, runs, rows) for runs in blocks_of(packed)]
    pool = ThreadPoolExecutor(max_workers=max(1, threads))

    def advance(seg: int) -> None:
        list(pool.map(lambda b: b.advance(seg), [b for b in blocks if b.live]))

    def interrupt() -> None:
        for b in blocks:
            b.interrupt()

    def ended() -> int:
        return len(packed) - sum(b.live for b in blocks)

    try:
        wall, first_s = fly_in_segments(advance, lambda: any(b.live for b in blocks), interrupt, seconds=seconds,
                                         stop=stop, after=lambda: tick(ended()))  # fmt: skip
    finally:
        pool.shutdown()
    out: list = [None] * len(packed)
    for b in blocks:
        for i, res in zip(b.runs, b.results(), strict=True):
            out[i] = res
    return out, wall, first_s
