"""What ``Controller.step`` costs per call from a Python loop (the stepping API, the RotorPy adapter).

    python benchmarks/bench_controller_step.py

For three scenarios (a quadrotor's rotor stage; practical-a's ideal actuators; rotor-loss flown by ftc,
its detector on), 20,000 calls with the state as float64 arrays (a ``State`` of arrays, and the 13
numbers as one array) and as Python lists (``State`` of lists: the general path, every field checked),
with the scenario's reference as the setpoint; microseconds per call, best of 5, after a warm-up.
"""

from __future__ import annotations

import time
import warnings

import numpy as np

from vtolftc import Controller, State, load_scenario

CASES = (("quad-rotor-fault", "rftc"), ("practical-a", "rftc"), ("rotor-loss", "ftc"))
N = 20_000


def _us(ctrl, state, sp) -> float:
    ctrl.step(0.0, state, sp)
    best = float("inf")
    for _ in range(5):
        t0 = time.perf_counter()
        for k in range(N):
            ctrl.step(k * 1e-3, state, sp)
        best = min(best, time.perf_counter() - t0)
    return 1e6 * best / N


def main() -> None:
    warnings.simplefilter("ignore")
    print(f"{'scenario':18s} {'law':5s} {'State of arrays':>16s} {'(13,) array':>12s} {'State of lists':>15s}  us per call")
    for name, law in CASES:
        ctrl = Controller(load_scenario(name), law)
        x = ctrl.initial_state()
        sp = ctrl.setpoint_at(0.0)
        arrays = State(x[0:3], x[3:6], x[6:10], x[10:13])
        lists = State(*(np.asarray(a).tolist() for a in (x[0:3], x[3:6], x[6:10], x[10:13])))
        print(f"{name:18s} {law:5s} {_us(ctrl, arrays, sp):16.1f} {_us(ctrl, x, sp):12.1f} {_us(ctrl, lists, sp):15.1f}")


if __name__ == "__main__":
    main()
