"""What a controller written in Python costs per control step beyond its own code (docs/own-controller.md).

    python benchmarks/bench_callback.py

quad-rotor-fault (1 kHz control, one integration step per control period, rotor stage on) flown for
20 s three ways: the built-in se3 law in the compiled loop; a Python controller whose step returns a
constant hover command (``Command.wrench``, built once); the same controller's step called alone in
a Python loop with the same arguments. vtolftc's own overhead per control step = (the Python-
controller run - the built-in run - the step alone) / control steps. The same again for a controller
that reads an element of every array it is shown (and keeps none of them), with NumPy arrays in the
state its step alone is given. Best of 9, after a warm-up (this
machine's processes vary by a factor of two from one minute to the next: compare figures of one sitting).
"""

from __future__ import annotations

import time
import warnings

import numpy as np

from vtolftc import load_scenario, simulate
from vtolftc.sim.stepping import Command, Setpoint, State


class Hover:
    name = "hover"

    def __init__(self, thrust: float):
        self.cmd = Command.wrench(thrust, (0.0, 0.0, 0.0))

    def step(self, t, state, setpoint):
        return self.cmd


class Reader(Hover):
    """Reads an element of every array it is shown, keeps none of them."""

    name = "reader"

    def step(self, t, state, setpoint):
        self.seen = (state.position[2] + state.velocity[2] + state.quaternion[0] + state.omega[2]
                     + setpoint.position[2] + setpoint.velocity[2] + setpoint.acceleration[2] + setpoint.yaw)  # fmt: skip
        return self.cmd


def best(fn, n=9) -> float:
    out = []
    for _ in range(n):
        t0 = time.perf_counter()
        fn()
        out.append(time.perf_counter() - t0)
    return min(out)


def main() -> None:
    warnings.simplefilter("ignore")
    scn = load_scenario("quad-rotor-fault", ["sim.t_final=20", "sim.max_pos_err=1e6"])
    hover = scn.vehicle.mass * scn.vehicle.gravity
    steps = round(scn.sim.t_final / scn.sim.control_dt)
    simulate(scn, "se3"), simulate(scn, Hover(hover))  # warm-up: load the compiled code
    builtin = best(lambda: simulate(scn, "se3"))
    per = lambda x: 1e6 * x / steps  # noqa: E731
    print(f"control steps per run: {steps:,}")
    print(f"built-in se3, compiled loop:       {per(builtin):7.2f} us per control step")
    a = np.array
    s = State(a([0.0, 0.0, 5.0]), a([0.0, 0.0, 0.0]), a([1.0, 0.0, 0.0, 0.0]), a([0.0, 0.0, 0.0]))
    sp = Setpoint(a([0.0, 0.0, 5.0]), a([0.0, 0.0, 0.0]), a([0.0, 0.0, 0.0]))
    for label, ctrl in (("constant", Hover(hover)), ("reading", Reader(hover))):
        python = best(lambda: simulate(scn, ctrl))  # noqa: B023

        def alone():
            for k in range(steps):
                ctrl.step(k * 1e-3, s, sp)  # noqa: B023

        user = best(alone)
        print(f"Python controller ({label}):{' ' * (14 - len(label))}{per(python):7.2f} us per control step")
        print(f"its step alone:                    {per(user):7.2f} us per control step")
        print(f"vtolftc's own overhead:            {per(python - builtin - user):7.2f} us per control step")


if __name__ == "__main__":
    main()
