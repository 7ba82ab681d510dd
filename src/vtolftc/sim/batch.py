"""Many runs in one compiled call: the batch engine (``simulate_batch``).

Each run is packed exactly as ``simulate`` packs it (``simulate.pack_run``), the packed arrays
are stacked along a leading axis (signal banks padded with unused rows), and one compiled kernel
advances every run by a segment with numba's ``prange`` over that axis: each run goes through
``run_loop``, the very loop ``simulate`` runs. Nothing is implemented a second time, and a run of
a batch gives ``simulate``'s ``metrics()`` to the last bit (tested; the timing keys excepted).

With ``engine="lanes"`` the runs the lane form covers fly 16 at a time through the vector units
instead (``vtolftc.sim.lane_batch``): each equal to the bit to ``run_loop``, so to ``simulate`` (both
call the same elementary functions, ``vtolftc.base.elementary``).

Runs need not share anything: each has its own time step, horizon, controller, vehicle and
faults. Memory is O(runs x statistics): a run keeps the running statistics of the loop and only
the last ``tail_rows`` rows of its log (what ``metrics()`` reads: the final state and the last
10 s of torque reversals), unless it is one of ``keep_series``, which keep their whole log.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence

import numpy as np
from numba import get_num_threads, set_num_threads

from .._jit import notice_if_uncached
from ..base import records as L
from ..base.windows import TAIL_S
from ..errors import ConfigError, ConfigTypeError
from ..scenario.config import Scenario, as_scenario, log_rows
from .lane_batch import fly_lanes, lane_reason
from .loop import batch_segment, init_loop, oldest_first
from .packing import pack_run
from .result import SimulationResult
from .segments import fly_in_segments

ENGINES = ("scalar", "lanes")
SEGMENT_SECONDS = 0.2  # wall time per batch segment: how soon a stop request is seen
TAIL_SECONDS = TAIL_S  # the window of the torque-reversal rate in metrics() (sim.windows)


def _tail_rows(scn: Scenario) -> int:
    """Log rows that hold the last ``TAIL_SECONDS`` of a run, its last row and one before."""
    return min(log_rows(scn.sim), int(math.ceil(TAIL_SECONDS / scn.sim.log_dt)) + 3)


def _runs(runs) -> list[tuple[Scenario, str]]:
    if isinstance(runs, (str, bytes)) or not isinstance(runs, Sequence) or len(runs) == 0:
        raise ConfigTypeError("runs", runs, "a non-empty list of (scenario, controller) pairs")
    out = []
    for i, item in enumerate(runs):
        if not (isinstance(item, tuple) and len(item) == 2 and isinstance(item[1], str)):
            raise ConfigTypeError(f"runs[{i}]", item, "a (scenario, controller name) pair")
        out.append((as_scenario(item[0]), item[1]))
    return out


def simulate_batch(
    runs: Sequence[tuple[Scenario | str, str]],
    *,
    keep_series: Sequence[int] = (),
    threads: int | None = None,
    stop: Callable[[], bool] | None = None,
    progress: Callable[[int, int], None] | None = None,
    engine: str = "scalar",
) -> list[SimulationResult]:
    """Fly every (scenario, controller) of ``runs`` in one compiled, parallel call.

    Args:
        runs: (scenario, controller name) pairs; a scenario may be a Scenario, a preset name or a path.
        keep_series: indices of the runs whose whole log is kept (the others keep its last
            ``TAIL_SECONDS``: enough for ``metrics()``, not for plots).
        threads: numba threads to use (default: numba's, i.e. every core).
        stop: called between segments; True ends every run still going with status INTERRUPTED.
        progress: called between segments with (runs ended, runs).
        engine: "scalar" (each run through ``run_loop``, ``simulate``'s loop: its results to the bit) or
            "lanes" (the runs the lane form covers flown ``LANES`` at a time by the loop in lane form,
            ``vtolftc.sim.lane_batch``, the same results to the bit; the others as with "scalar").

    Returns one SimulationResult per run, in order. ``wall_time_s`` is the batch's wall time
    shared out in proportion to each run's steps; ``compile_time_s`` the first segment's load.
    """
    notice_if_uncached()
    pairs = _runs(runs)
    keep = set()
    for k in keep_series:
        if isinstance(k, bool) or not isinstance(k, (int, np.integer)) or not 0 <= k < len(pairs):
            raise ConfigError("keep_series", k, f"indices of runs in [0, {len(pairs) - 1}]")
        keep.add(int(k))
    if threads is not None and (isinstance(threads, bool) or not isinstance(threads, int) or threads < 1):
        raise ConfigTypeError("threads", threads, "a whole number of threads >= 1, or None")
    if engine not in ENGINES:
        raise ConfigError("engine", engine, f"one of {', '.join(repr(e) for e in ENGINES)}")
    flown = [scn.with_controller(name) for scn, name in pairs]  # raises for an unknown controller
    packed = [pack_run(f, name) for f, (_, name) in zip(flown, pairs, strict=True)]
    n = len(packed)
    before = get_num_threads()
    if threads is not None:
        set_num_threads(min(threads, before))
    results: list = [None] * n
    wall = compile_s = 0.0
    try:
        kept = sorted(keep)
        tail = [i for i in range(n) if i not in keep]
        done = [0]

        def tick(k: int) -> None:
            if progress is not None:
                progress(done[0] + k, n)

        for whole in (tail, kept):
            if not whole:
                continue
            rows = max(log_rows(flown[i].sim) if i in keep else _tail_rows(flown[i]) for i in whole)
            laned = [i for i in whole if engine == "lanes" and lane_reason(packed[i]) is None]
            scalar = [i for i in whole if i not in set(laned)]
            for group, fly in ((laned, _fly_lanes), (scalar, _fly)):
                if group:
                    flew, took, loaded = fly([packed[i] for i in group], rows, stop, tick)
                    for i, res in zip(group, flew, strict=True):
                        results[i] = res
                    wall += took
                    compile_s += loaded
                    done[0] += len(group)
    finally:
        set_num_threads(before)

    total = max(sum(int(r[3][L.LOOP_K]) for r in results), 1)
    out = []
    for i, f in enumerate(flown):
        code, series, st, lp_i = results[i]
        share = wall * int(lp_i[L.LOOP_K]) / total
        out.append(
            SimulationResult.from_loop(f, pairs[i][1], code, series, st, lp_i, packed[i].stage_kind, share, compile_s)
        )
    return out


def _fly_lanes(packed: list, rows: int, stop, tick) -> tuple[list[tuple], float, float]:
    return fly_lanes(packed, rows, stop, tick, SEGMENT_SECONDS, get_num_threads())


def _fly(packed: list, rows: int, stop, tick) -> tuple[list[tuple], float, float]:
    """Fly the packed runs to their ends in segments, each log a ring of ``rows`` rows.

    Returns ([(exit code, log rows oldest first, stats, loop state) per run], wall s, compile s)."""
    n = len(packed)
    n_terms = max(1, max(p.bank.terms.shape[0] for p in packed))
    m = max(p.bank.in_use() for p in packed)  # the channels any run evaluates (SignalBank.head)

    def stack(get):
        return np.ascontiguousarray(np.stack([get(p) for p in packed]))

    terms = np.zeros((n, n_terms, 4))
    for i, p in enumerate(packed):
        terms[i, : p.bank.terms.shape[0]] = p.bank.terms
    log = np.zeros((n, rows, L.N_LOG))
    stats = np.zeros((n, L.N_STAT))
    lp = np.zeros((n, L.N_LOOP))
    for i, p in enumerate(packed):
        init_loop(lp[i], stats[i], p.ref)
    arrays = (
        stack(lambda p: p.x), stack(lambda p: p.sim), stack(lambda p: p.veh), stack(lambda p: p.cveh),
        stack(lambda p: p.ref), stack(lambda p: p.cp), stack(lambda p: p.cs), terms,
        stack(lambda p: p.bank.head(m)[1]), stack(lambda p: p.bank.head(m)[2]), stack(lambda p: p.bank.head(m)[3]),
        stack(lambda p: p.rf),
    )  # fmt: skip
    n_steps = np.array([p.n_steps for p in packed], dtype=np.int64)
    codes = np.full(n, L.EXIT_RUNNING, dtype=np.int64)
    k_stop = np.zeros(n, dtype=np.int64)

    def advance(seg: int) -> None:
        np.minimum(lp[:, L.LOOP_K].astype(np.int64) + seg, n_steps + 1, out=k_stop)
        batch_segment(*arrays, log, stats, lp, k_stop, codes)

    def interrupt() -> None:
        lp[codes == L.EXIT_RUNNING, L.LOOP_STATUS] = L.EXIT_INTERRUPTED

    wall, compile_s = fly_in_segments(
        advance, lambda: bool((codes == L.EXIT_RUNNING).any()), interrupt, seconds=SEGMENT_SECONDS, stop=stop,
        after=lambda: tick(int((codes != L.EXIT_RUNNING).sum())),
    )  # fmt: skip
    out = []
    for i in range(n):
        series = oldest_first(log[i], int(lp[i, L.LOOP_N_LOG]))
        out.append((int(codes[i]), series, stats[i].copy(), lp[i].copy()))
    return out, wall, compile_s
