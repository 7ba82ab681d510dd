"""What one control step of the exported C law costs on this machine, beside the compiled (numba) law's.

    python benchmarks/bench_c.py

For rftc and se3 on airframe-fault (rotor stage on): the exported folder built with the system compiler
(``make``, -O2) in double and in float, its demo stepping the law N times from rest 0.5 m below the
setpoint (``./demo --time N``: law, allocator, the shell's packing; CPU time by ``clock()``), and the
compiled law and allocator stepped N times from the same start in a numba loop (``registry.control_step``
and ``actuators.allocate_wrench``, what ``Controller.step`` and the simulator call). Best of 3 runs each,
ns per step. Then the Cortex-M4F build's size and worst stack use (``vtolftc.flight.footprint``) where
``arm-none-eabi-gcc`` is installed.
"""

from __future__ import annotations

import platform
import shutil
import subprocess
import tempfile
import time
from pathlib import Path

import numpy as np
from numba import njit

from vtolftc import load_scenario
from vtolftc.base import records as L
from vtolftc.control.registry import N_CSTATE, control_step
from vtolftc.flight.export import export_c
from vtolftc.model.actuators import ALLOC_WORK, allocate_wrench
from vtolftc.sim.stepping import Controller

N = 200_000
CASES = (("airframe-fault", "rftc"), ("airframe-fault", "se3"))


@njit(cache=False)
def _steps(n, h, x, ref, veh, cveh, cp, cs, wk, vw, out, rf, held, f_prev, f, unalloc, work):
    total = 0.0
    for m in range(n):
        t = m * h
        for i in range(out.size):
            out[i] = 0.0
        control_step(x, t, ref, cveh, cp, cs, h, wk, vw, out)
        allocate_wrench(out[L.CO_T], out[L.CO_TAU : L.CO_TAU + 3], veh, t, rf, held, f_prev, f, unalloc, work)
        for j in range(f.size):
            f_prev[j] = f[j]
        total += out[L.CO_T]
    return total


def numba_ns(preset: str, controller: str) -> float:
    ctrl = Controller(load_scenario(preset), controller)
    p = ctrl.packed()
    x = ctrl.initial_state() * 0.0
    x[L.X_Q] = 1.0
    x[L.X_P + 2] = -0.5
    ref = np.zeros(L.N_REFOUT)
    args = (ctrl.period, x, ref, p["veh"], p["law_veh"], p["cp"])
    best = float("inf")
    for _ in range(4):  # the first compiles
        scratch = (np.zeros(N_CSTATE), np.empty((4, 3, 3)), np.empty((5, 3)), np.zeros(L.N_COUT), p["rf"],
                   np.full(L.MAX_ROTORS, np.nan), np.zeros(L.MAX_ROTORS), np.zeros(L.MAX_ROTORS), np.zeros(4),
                   np.empty(ALLOC_WORK))  # fmt: skip
        t0 = time.perf_counter()
        _steps(N, *args, *scratch)
        best = min(best, time.perf_counter() - t0)
    return 1e9 * best / N


def c_ns(folder: Path, precision: str) -> float:
    subprocess.run(["make", "-s", "-C", str(folder), "clean"], check=True, capture_output=True)
    subprocess.run(["make", "-s", "-C", str(folder), f"PRECISION={precision}"], check=True, capture_output=True)
    runs = []
    for _ in range(3):
        out = subprocess.run([str(folder / "demo"), "--time", str(N)], capture_output=True, text=True, check=True)
        runs.append(float(out.stdout.split()[0]))
    return min(runs)


def main() -> None:
    cpu = platform.processor() or platform.machine()
    cc = subprocess.run(["cc", "--version"], capture_output=True, text=True).stdout.splitlines()[0]
    print(f"# ns per control step (law + rotor allocation), best of 3 x {N:,} steps; {cpu}; {cc}")
    print(f"{'preset':16s} {'controller':10s} {'C double':>10s} {'C float':>10s} {'numba':>10s}")
    with tempfile.TemporaryDirectory() as tmp:
        for preset, controller in CASES:
            folder = Path(tmp) / f"{preset}-{controller}"
            folder.mkdir()
            export_c(load_scenario(preset), controller, "double", folder)
            d, f = c_ns(folder, "double"), c_ns(folder, "float")
            print(f"{preset:16s} {controller:10s} {d:10.0f} {f:10.0f} {numba_ns(preset, controller):10.0f}")
        if shutil.which("arm-none-eabi-gcc"):
            from vtolftc.flight.footprint import cortex_m4

            print("\n# Cortex-M4F library (float): bytes; worst stack from vt_step down (C library math not counted)")
            for preset, controller in (("crazyflie-fault", "rftc"), ("crazyflie-fault", "se3"), ("rotor-loss", "ftc")):
                folder = Path(tmp) / f"m4-{preset}-{controller}"
                folder.mkdir()
                export_c(load_scenario(preset), controller, "float", folder)
                fp = cortex_m4(folder)
                print(f"{preset:16s} {controller:5s} .text {fp['text']:6d}  .data {fp['data']}  .bss {fp['bss']}  "
                      f"stack {fp['stack']} ({' > '.join(fp['stack_chain'])})")  # fmt: skip


if __name__ == "__main__":
    main()
