"""Steps per second of this checkout against another, alternating processes in one sitting.

    python benchmarks/ab_steps.py OTHER_SRC [--rounds 4]

OTHER_SRC is the ``src`` folder of another checkout (e.g. ``git worktree add /tmp/base <commit>``:
``/tmp/base/src``). Each round runs one process of each (the order alternates), each process
flying every scenario below with rftc three times after a warm-up and keeping its best; the
figure per side is the median over rounds, and the ratio is this checkout's over the other's.
Each side compiles once into its own cache folder first (not timed).
"""

from __future__ import annotations

import argparse
import os
import statistics
import subprocess
import sys
import tempfile
from pathlib import Path

SCENARIOS = ("practical-a", "quad-rotor-fault", "airframe-fault", "crazyflie-fault")
CHILD = """
import json, sys
from vtolftc import load_scenario, simulate
out = {}
for name in sys.argv[1:]:
    scn = load_scenario(name)
    simulate(scn, "rftc")
    out[name] = max(simulate(scn, "rftc").metrics()["steps_per_s"] for _ in range(3))
print(json.dumps(out))
"""


def _run(src: str | None, cache: str) -> dict:
    import json

    env = dict(os.environ, XDG_CACHE_HOME=cache)
    env.pop("VTOLFTC_CACHE_DIR", None)
    env.pop("NUMBA_CACHE_DIR", None)
    if src is not None:
        env["PYTHONPATH"] = src
    out = subprocess.run([sys.executable, "-c", CHILD, *SCENARIOS], env=env, capture_output=True, text=True, check=True)
    return json.loads(out.stdout.strip().splitlines()[-1])


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("other_src")
    ap.add_argument("--rounds", type=int, default=4)
    a = ap.parse_args()
    other = str(Path(a.other_src).resolve())
    with tempfile.TemporaryDirectory() as c_here, tempfile.TemporaryDirectory() as c_other:
        _run(None, c_here)  # compile each side once
        _run(other, c_other)
        here, there = [], []
        for r in range(a.rounds):
            order = ((None, c_here, here), (other, c_other, there))
            for src, cache, acc in order if r % 2 == 0 else order[::-1]:
                acc.append(_run(src, cache))
    print(f"steps/s, median of {a.rounds} rounds (each the best of 3 runs), rftc:")
    for name in SCENARIOS:
        h = statistics.median(x[name] for x in here)
        o = statistics.median(x[name] for x in there)
        print(f"  {name:<20} this {h:12,.0f}   other {o:12,.0f}   ratio {h / o:.3f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
