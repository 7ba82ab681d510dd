"""vtolftc's batch engine beside crazyflow (JAX), in one process, one sitting.

    pip install -e '.[peers]'          # crazyflow and JAX: for this benchmark only
    python benchmarks/bench_peers.py [--n 100 1000] [--seconds 30]

vtolftc: practical-a (float64, RK4 at 1 ms, the paper's practical law at 1 kHz, every vehicle with
its own fault onset) flown N times by ``simulate_batch`` on every core, wall time including the
packing of the N scenarios: by the scalar engine (each run through ``run_loop``, as before the lanes)
and by the lanes (``engine="lanes"``), alternately, best of ``--repeat``. crazyflow (``Sim(n_worlds=N)``, its defaults: float32, explicit Euler at
500 Hz, its first-principles Crazyflie): with its state controller (a Mellinger-type controller at
100 Hz over an attitude loop at 500 Hz, a hover setpoint), and with no controller (rotor speeds
given), after a warm-up that compiles it; best of 3. Figures are vehicle-steps per second
(vehicles x integration steps / wall time); the two engines do different work per step, so the
ratio says what a user of each can afford, not which is written better.
"""

from __future__ import annotations

import argparse
import importlib.util
import os
import time
import warnings

if importlib.util.find_spec("crazyflow") is not None:
    os.environ.setdefault("SCIPY_ARRAY_API", "1")  # crazyflow asks for it before SciPy is first imported

import numba  # noqa: E402
from machine import instruction_sets  # noqa: E402

from vtolftc import load_scenario  # noqa: E402
from vtolftc.sim.batch import ENGINES, simulate_batch  # noqa: E402


def _vtolftc(n: int, seconds: float, repeat: int) -> dict[str, float]:
    runs = [(load_scenario("practical-a", [f"sim.t_final={seconds}", f"faults.onset={seconds * (0.3 + 0.4 * i / n):.6f}"]),
             "rftc") for i in range(n)]  # fmt: skip
    best = {}
    for engine in ENGINES:
        simulate_batch(runs[:2], threads=numba.config.NUMBA_NUM_THREADS, engine=engine)  # load the compiled code
    for _ in range(repeat):
        for engine in ENGINES:  # alternately: the machine's speed drifts
            t0 = time.perf_counter()
            res = simulate_batch(runs, engine=engine)
            wall = time.perf_counter() - t0
            best[engine] = max(best.get(engine, 0.0), sum(r.steps for r in res) / wall)
    return best


def _crazyflow(n: int, control: str, steps: int = 2000) -> float:
    import jax
    import numpy as np
    from crazyflow.control import Control
    from crazyflow.sim import Sim
    from crazyflow.sim.integration import Integrator

    sim = Sim(n_worlds=n, n_drones=1, control=Control(control), integrator=Integrator.euler, device="cpu")
    sim.reset()
    if control == "state":
        cmd = np.zeros((n, 1, 16))
        cmd[..., 2] = 1.0  # hover at 1 m
        cmd[..., 12] = 1.0  # qw
        sim.state_control(cmd)
    else:
        sim.rotor_vel_control(np.full((n, 1, 4), 15000.0))
    sim.step(steps // 4)  # compiles
    jax.block_until_ready(sim.data.states.pos)
    best = float("inf")
    for _ in range(3):
        t0 = time.perf_counter()
        sim.step(steps)
        jax.block_until_ready(sim.data.states.pos)
        best = min(best, time.perf_counter() - t0)
    return n * steps / best


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, nargs="+", default=[100, 1000])
    ap.add_argument("--seconds", type=float, default=30.0, help="vtolftc's flight length [s]")
    ap.add_argument("--repeat", type=int, default=2, help="vtolftc's flights per engine and N (the best is shown)")
    a = ap.parse_args()
    warnings.simplefilter("ignore")  # the scenarios' notes (short settled windows), crazyflow's
    try:
        import crazyflow
    except ImportError:
        crazyflow = None
        print("crazyflow is not installed (pip install -e '.[peers]'): vtolftc's figures only")
    cores = numba.config.NUMBA_NUM_THREADS
    print(f"instruction sets: {instruction_sets()}; vtolftc on {cores} threads")
    head = f"{'N':>6} {'vtolftc scalar':>15} {'vtolftc lanes':>14} {'lanes/scalar':>13}"
    if crazyflow is not None:
        head += f" {'crazyflow state ctrl':>21} {'crazyflow no ctrl':>18} {'lanes / state':>14}"
    print(head + "   (M vehicle-steps/s)")
    for n in a.n:
        ours = _vtolftc(n, a.seconds, a.repeat)
        line = f"{n:>6} {ours['scalar'] / 1e6:>15.2f} {ours['lanes'] / 1e6:>14.2f} {ours['lanes'] / ours['scalar']:>13.2f}"
        if crazyflow is not None:
            state, bare = _crazyflow(n, "state"), _crazyflow(n, "rotor_vel")
            line += f" {state / 1e6:>21.2f} {bare / 1e6:>18.2f} {ours['lanes'] / state:>14.2f}"
        print(line, flush=True)


if __name__ == "__main__":
    main()
