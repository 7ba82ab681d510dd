"""The lane form against the scalar kernels: a law and the plant, closed, in vehicle-steps per second.

    python benchmarks/bench_lanes.py [--law rftc] [--preset practical-a] [--runs 1024] [--steps 200]

Each vehicle runs ``--steps`` steps of the closed loop ``vtolftc.sim.lane_check.closed_loop`` flies: the
reference at t, the law on the exact state, its wrench applied as it is, one RK4 step of the plant
(no rotor stage, faults, wind, logs or statistics: the part of a step the lane form covers today).

* scalar: one compiled loop over the vehicles, each through the package's kernels (the C library's
  elementary functions), as the batch engine flies a run;
* lanes: the same vehicles as blocks of ``LANES`` lanes (``vtolftc.sim.lane_kernels``), one compiled loop
  over the blocks, each block's steps through the ``*_block`` functions.

One thread each, in one process, best of ``--repeat``. It also prints the largest difference of the
final states (lanes against scalar, relative), which the elementary functions' few ulp explain, and the
machine's vector instruction set. The drivers are compiled here, not cached (about a minute); the lane
kernels the first time only, then they come from the package's cache (rftc's block: 378 s on a 2-core
machine, se3's with the plant and the reference: 101 s).
"""

from __future__ import annotations

import argparse
import sys
import time

import numpy as np
from numba import njit

from vtolftc.base import records as L
from vtolftc.control.registry import control_step
from vtolftc.model.dynamics import rk4_step
from vtolftc.model.references import eval_reference
from vtolftc.scenario.config import as_scenario
from vtolftc.sim import lane_kernels as lk
from vtolftc.sim.packing import pack_run

CO_T, CO_TAU = L.CO_T, L.CO_TAU


@njit(error_model="numpy", _nrt=False)
def fly_scalar(x, ref, cveh, veh, cp, cs, steps, h, ro, wk, vw, out, sig, wr, rot, ks, xs, rw, dist):
    for i in range(x.shape[0]):
        for k in range(steps):
            t = k * h
            eval_reference(ref[i], t, ro)
            control_step(x[i], t, ro, cveh[i], cp[i], cs[i], h, wk, vw, out)
            for s in range(3):
                wr[s, 0] = out[CO_T]
                for j in range(3):
                    wr[s, 1 + j] = out[CO_TAU + j]
            rk4_step(x[i], h, veh[i], sig, wr, rot, ks, xs, rw, dist)


def lane_driver(law_block):
    @njit(error_model="numpy", _nrt=False)
    def fly_lanes(x, ref, cveh, veh, cp, cs, steps, h, t, hs, ro, wk, vw, out, sig, wr, rot, ks, xs, rw, dist):
        w = lk.LANES
        for b in range(x.shape[0]):
            for k in range(steps):
                for lane in range(w):
                    t[lane] = k * h
                    hs[lane] = h
                lk.eval_reference_block(ref[b], t, ro)
                law_block(x[b], t, ro, cveh[b], cp[b], cs[b], hs, wk, vw, out)
                for s in range(3):
                    for lane in range(w):
                        wr[(s * 4) * w + lane] = out[CO_T * w + lane]
                        for j in range(3):
                            wr[(s * 4 + 1 + j) * w + lane] = out[(CO_TAU + j) * w + lane]
                lk.rk4_step_block(x[b], hs, veh[b], sig, wr, rot, ks, xs, rw, dist)

    return fly_lanes


def _isa() -> str:
    try:
        flags = next(ln for ln in open("/proc/cpuinfo") if ln.startswith("flags")).split()
    except (OSError, StopIteration):
        return "unknown"
    return "AVX-512" if "avx512f" in flags else "AVX2" if "avx2" in flags else "SSE"


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--law", default="rftc")
    ap.add_argument("--preset", default="practical-a")
    ap.add_argument("--runs", type=int, default=1024)
    ap.add_argument("--steps", type=int, default=200)
    ap.add_argument("--repeat", type=int, default=3)
    a = ap.parse_args(argv)
    w = lk.LANES
    if a.runs < 1 or a.steps < 1 or a.runs % w:
        print(f"bench_lanes: --runs a multiple of {w} (the lanes of a block), --steps >= 1", file=sys.stderr)
        return 2
    block = getattr(lk, f"{a.law}_step_block", None)
    if block is None:
        print(f"bench_lanes: no lane form of law {a.law!r}", file=sys.stderr)
        return 2
    scn = as_scenario(a.preset).with_controller(a.law)
    h = scn.sim.control_dt
    rng = np.random.default_rng(2026)
    packed = []
    for _ in range(a.runs):
        p = pack_run(scn, a.law)
        p.x[:3] += rng.normal(scale=0.3, size=3)  # every vehicle its own start: no two lanes alike
        packed.append(p)
    keys = ("x", "ref", "cveh", "veh", "cp", "cs")
    aos = {k: np.ascontiguousarray(np.stack([getattr(p, k) for p in packed])) for k in keys}

    def scalar_args(d, steps):
        z = np.zeros
        return (*(d[k] for k in keys), steps, h, z(L.N_REFOUT), z((4, 3, 3)), z((5, 3)), z(L.N_COUT),
                z((3, L.N_CH)), z((3, 4)), z((3, L.MAX_ROTORS)), z((4, L.N_X)), z(L.N_X), z((3, 3)), z(6))  # fmt: skip

    def lane_args(d, steps):
        n = len(d["x"])

        def blocks(arr):  # (n, k) -> (n / w, k w): every vehicle's record a lane of its block, flat
            return np.ascontiguousarray(np.moveaxis(arr.reshape(n // w, w, -1), 1, -1)).reshape(n // w, -1)

        def z(*shape):
            return np.zeros(int(np.prod(shape)) * w)

        return (*(blocks(d[k]) for k in keys), steps, h, np.zeros(w), np.zeros(w), z(L.N_REFOUT), z(4, 3, 3),
                z(5, 3), z(L.N_COUT), z(3, L.N_CH), z(3, 4), z(3, L.MAX_ROTORS), z(4, L.N_X), z(L.N_X), z(3, 3),
                z(6))  # fmt: skip

    print(f"{a.preset}, law {a.law}: {a.runs} vehicles x {a.steps} steps of {h} s; vector units: {_isa()}; "
          f"one thread; blocks of {w} lanes")  # fmt: skip
    t0 = time.perf_counter()
    fly_scalar(*scalar_args({k: v[:1].copy() for k, v in aos.items()}, 1))
    driver = lane_driver(block)
    driver(*lane_args({k: v[:w].copy() for k, v in aos.items()}, 1))
    print(f"compiled in {time.perf_counter() - t0:.1f} s (the drivers; the lane kernels the first time too)")

    best = {"scalar": np.inf, "lanes": np.inf}
    finals = {}
    for _ in range(a.repeat):
        for kind in best:
            d = {k: v.copy() for k, v in aos.items()}
            args = scalar_args(d, a.steps) if kind == "scalar" else lane_args(d, a.steps)
            t0 = time.perf_counter()
            (fly_scalar if kind == "scalar" else driver)(*args)
            best[kind] = min(best[kind], time.perf_counter() - t0)
            x = args[0]
            finals[kind] = x if kind == "scalar" else np.moveaxis(x.reshape(-1, L.N_X, w), -1, 1).reshape(-1, L.N_X)
    base = a.runs * a.steps / best["scalar"]
    rate = a.runs * a.steps / best["lanes"]
    x, ref = finals["lanes"], finals["scalar"]
    rel = float(np.max(np.abs(x - ref) / np.maximum(np.abs(ref), 1e-300)))
    print(f"  scalar: {base / 1e6:6.3f} M vehicle-steps/s")
    print(f"  lanes:  {rate / 1e6:6.3f} M vehicle-steps/s, {rate / base:4.2f}x scalar; the final states within "
          f"{rel:.1e} (relative) of scalar")  # fmt: skip
    return 0


if __name__ == "__main__":
    sys.exit(main())
