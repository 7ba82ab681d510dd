"""Steps per second of the compiled loop, after compilation; compile time separately.

    python benchmarks/bench_steps.py

1. paper-a at sim.dt = sim.control_dt = 1e-4 (600,000 steps) with rftc: the paper's law
   diverges within milliseconds at this period (see docs/design.md), so the figure is printed
   with the point where it stopped;
2. the same 600,000-step workload with the baseline (the same compiled law, fault-tolerant
   gains at zero), which flies the whole 60 s;
3. paper-a as shipped (1e-5 s, 6,000,000 steps) with rftc;
4. the cost of running the loop in segments (what lets Ctrl-C and SIGTERM stop a run): the
   shipped paper-a flown in one call against the default segments of about 50 ms, five
   alternating trials each, best of each.
"""

from __future__ import annotations

import os
import subprocess
import sys
import tempfile

from vtolftc import load_scenario, simulate

FIRST_RUN = (
    "import time; t=time.perf_counter(); from vtolftc import load_scenario, simulate; "
    "simulate(load_scenario('paper-a', ['sim.t_final=0.001'])); print(time.perf_counter() - t)"
)


def _first_run_s(cache_dir: str) -> float:
    env = dict(os.environ, NUMBA_CACHE_DIR=cache_dir)
    out = subprocess.run([sys.executable, "-c", FIRST_RUN], env=env, capture_output=True, text=True, check=True)
    return float(out.stdout.strip().splitlines()[-1])


def main() -> None:
    with tempfile.TemporaryDirectory() as cache:
        cold = _first_run_s(cache)
        warm = _first_run_s(cache)
    print(f"import + compile + tiny run, empty cache: {cold:.2f} s; with the on-disk cache: {warm:.2f} s")
    coarse = ["sim.dt=1e-4", "sim.control_dt=1e-4"]
    for label, scn, ctrl in (
        ("paper-a, dt = control_dt = 1e-4, rftc", load_scenario("paper-a", coarse), "rftc"),
        ("paper-a, dt = control_dt = 1e-4, baseline", load_scenario("paper-a", coarse), "baseline"),
        ("paper-a as shipped (1e-5), rftc", load_scenario("paper-a"), "rftc"),
    ):
        best = None
        for _ in range(3):
            r = simulate(scn, ctrl)
            if best is None or r.wall_time_s < best.wall_time_s:
                best = r
        m = best.metrics()
        print(
            f"{label:<44} {m['steps']:>9,} steps in {m['wall_time_s']:.3f} s = {m['steps_per_s']:>11,.0f} steps/s "
            f"({m['status']} at t = {m['t_end']:.4g} s)"
        )
    scn = load_scenario("paper-a")
    one, seg = [], []
    for _ in range(5):
        one.append(simulate(scn, segment_steps=10**12).wall_time_s)
        seg.append(simulate(scn).wall_time_s)
    print(
        f"segmented loop: one call {min(one):.3f} s, default segments {min(seg):.3f} s: "
        f"cost {100 * (min(seg) / min(one) - 1):+.2f} % (best of 5 each)"
    )


if __name__ == "__main__":
    main()
