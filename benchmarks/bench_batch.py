"""Vehicle-steps per second of the batch engine (``vtolftc.batch.simulate_batch``).

    python benchmarks/bench_batch.py [--max-n 1000] [--big 10000 --big-seconds 6] [--engine scalar lanes]

practical-a (1 ms, 60 s, rftc) flown N = 1, 10, 100, 1000 times, each vehicle with its own fault
onset (so no two runs are the same), with 1 thread and with every core; parallel efficiency =
(all-core rate / 1-thread rate) / cores. The single run of ``simulate`` on the same scenario is
printed for reference. Compilation is done first and kept out of every figure. ``--big N`` adds N
vehicles on shorter flights (``--big-seconds``). Each row's memory per vehicle is the peak that
``tracemalloc`` sees during a third, untimed all-core run (packing, the stacked arrays, the
results), over N.
The machine's instruction sets are printed first. ``--engine`` names the engines to fly (``scalar``, the
default: each run through ``run_loop``; ``lanes``: the loop in lane form, ``sim.lane_batch``); with both,
each row flies them alternately and adds their ratio and the largest difference of the lanes' logs from
the scalar engine's, relative to each column's largest magnitude over the flight.

Last, what the machine itself gives: N = 100 flown by one thread in each of ``cores`` separate
processes at once (nothing shared but the hardware), their summed rate against one process
alone. Where that ratio is no better than the threads' efficiency, the bound is the machine
(cores that slow each other down), not the engine.
"""

from __future__ import annotations

import argparse
import subprocess
import sys
import time

import numba
from machine import instruction_sets

from vtolftc import load_scenario, simulate
from vtolftc.sim.batch import simulate_batch


def _runs(n: int, seconds: float = 60.0) -> list:
    return [(load_scenario("practical-a", [f"sim.t_final={seconds}", f"faults.onset={seconds * (1 + i / max(n, 1)) / 3:.6f}"]),
             "rftc") for i in range(n)]  # fmt: skip


def main() -> None:
    import tracemalloc
    import warnings

    ap = argparse.ArgumentParser()
    ap.add_argument("--max-n", type=int, default=1000)
    ap.add_argument("--big", type=int, default=0, help="also fly this many vehicles on --big-seconds flights")
    ap.add_argument("--big-seconds", type=float, default=6.0)
    ap.add_argument("--engine", nargs="+", choices=("scalar", "lanes"), default=["scalar"])
    ap.add_argument("--no-machine", action="store_true", help="skip the separate processes at the end")
    a = ap.parse_args()
    warnings.simplefilter("ignore")  # the short flights' notes (a settled window too short for an RMS)
    cores = numba.config.NUMBA_NUM_THREADS
    print(f"instruction sets: {instruction_sets()}")
    for engine in a.engine:
        t0 = time.perf_counter()
        simulate_batch(_runs(2), threads=1, engine=engine)  # compile / load, kept out of the figures
        print(f"{engine}: compiled or loaded in {time.perf_counter() - t0:.1f} s")
    single = simulate(load_scenario("practical-a"))
    print(f"simulate, one run: {single.steps / single.wall_time_s:,.0f} steps/s")
    cols = "".join(f" {e + ', 1 thread':>17} {e + f', {cores} threads':>17} {'efficiency':>11}" for e in a.engine)
    both = len(a.engine) == 2
    print(f"{'N':>6} {'flight':>7}{cols} {'kB/vehicle':>11}" + (f" {'lanes / scalar':>15} {'difference':>11}" if both else ""))
    rows = [(n, 60.0) for n in (1, 10, 100, 1000) if n <= a.max_n] + ([(a.big, a.big_seconds)] if a.big else [])
    for n, seconds in rows:
        runs = _runs(n, seconds)
        rates, logs = {}, {}
        for threads in (1, cores):
            for engine in a.engine:  # alternately: the machine's speed drifts
                t0 = time.perf_counter()
                res = simulate_batch(runs, threads=threads, engine=engine)
                wall = time.perf_counter() - t0
                rates[engine, threads] = sum(r.steps for r in res) / wall
                logs[engine] = [r.log for r in res]
            del res
        tracemalloc.start()  # a third run, not timed (tracemalloc slows the packing)
        simulate_batch(runs, threads=cores, engine=a.engine[-1])
        peak = tracemalloc.get_traced_memory()[1]
        tracemalloc.stop()
        line = f"{n:>6} {seconds:>6g}s"
        for e in a.engine:
            line += f" {rates[e, 1]:>17,.0f} {rates[e, cores]:>17,.0f} {rates[e, cores] / rates[e, 1] / cores:>10.0%}"
        line += f" {peak / n / 1e3:>11.1f}"
        if both:
            diff = max(_difference(x, y) for x, y in zip(logs["lanes"], logs["scalar"], strict=True))
            line += f" {rates['lanes', cores] / rates['scalar', cores]:>15.2f} {diff:>11.1e}"
        print(line, flush=True)


def _difference(x, y) -> float:
    """The largest |x - y| over a log, each column's relative to its largest magnitude over the flight."""
    import numpy as np

    if x.shape != y.shape:
        return float("inf")
    scale = np.maximum(np.nanmax(np.abs(y), axis=0), 1e-300)
    return float(np.nanmax(np.abs(x - y) / scale))


ONE_PROCESS = (
    "import sys, time; sys.path.insert(0, {here!r}); from bench_batch import _runs; "
    "from vtolftc.sim.batch import simulate_batch; runs = _runs(100); simulate_batch(runs[:1], threads=1); "
    "time.sleep({wait}); t = time.perf_counter(); res = simulate_batch(runs, threads=1); "
    "print(sum(r.steps for r in res) / (time.perf_counter() - t))"
)


def _processes(n: int, wait: float) -> float:
    """Summed vehicle-steps/s of ``n`` one-thread processes flying N = 100 each, started together."""
    from pathlib import Path

    code = ONE_PROCESS.format(here=str(Path(__file__).resolve().parent), wait=wait)
    procs = [subprocess.Popen([sys.executable, "-c", code], stdout=subprocess.PIPE, text=True) for _ in range(n)]
    return sum(float(p.communicate()[0].strip().splitlines()[-1]) for p in procs)


def machine(cores: int) -> None:
    alone = _processes(1, 0.0)
    together = _processes(cores, 3.0)  # every process loaded before any starts flying
    print(f"N = 100, one thread per process: 1 process {alone:,.0f}, {cores} processes at once {together:,.0f} "
          f"in all ({together / alone / cores:.0%} of {cores} x one)")  # fmt: skip


if __name__ == "__main__":
    main()
    if "--no-machine" not in sys.argv:
        machine(numba.config.NUMBA_NUM_THREADS)
