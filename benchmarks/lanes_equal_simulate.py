"""Every preset flown by every registered controller, by ``simulate`` and by the batch engine in lanes,
compiled: how far apart the two are over the whole flight.

    python benchmarks/lanes_equal_simulate.py [--t-final S] [--controllers rftc se3 ...]

For each (preset, controller): ``simulate``'s run and the same run in ``simulate_batch(...,
engine="lanes")``, all the pairs in one batch. Printed per pair: whether the lanes flew it (or why
not: ``sim.lane_batch.lane_reason``; those fly the scalar engine), whether the exit status, every log
row and every statistic are equal to the bit, and else the largest |lanes - simulate| / max(|simulate|,
1) over every logged value. The test suite holds the lanes to the scalar loop as Python
(``tests/test_lane_batch.py``); this is the same check on the compiled code, which the suite does not
compile (the lanes' blocks take 10-40 minutes from an empty cache). Exits 1 if any pair differs.
"""

from __future__ import annotations

import argparse
import sys
import time
import warnings

import numpy as np

from vtolftc import load_scenario, preset_names, simulate
from vtolftc.control.registry import CONTROLLERS
from vtolftc.sim.batch import simulate_batch
from vtolftc.sim.lane_batch import lane_reason
from vtolftc.sim.packing import pack_run


def _rel(a: np.ndarray, b: np.ndarray) -> float:
    if a.shape != b.shape:
        return float("inf")
    if np.array_equal(a, b, equal_nan=True):
        return 0.0
    with np.errstate(invalid="ignore"):
        return float(np.nanmax(np.abs(b - a) / np.maximum(np.abs(a), 1.0)))


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--t-final", type=float, default=None, help="every run's horizon [s] (default: the preset's)")
    ap.add_argument("--controllers", nargs="+", default=list(CONTROLLERS))
    a = ap.parse_args()
    warnings.simplefilter("ignore")  # short horizons' notes
    pairs = []
    for name in preset_names():
        scn = load_scenario(name, [f"sim.t_final={a.t_final}"] if a.t_final else None)
        pairs += [(name, scn, ctrl) for ctrl in a.controllers]
    t0 = time.perf_counter()
    lanes = simulate_batch([(s, c) for _, s, c in pairs], engine="lanes")
    print(f"lanes: {len(pairs)} runs in {time.perf_counter() - t0:.1f} s (compiling included)")
    differ, flown = 0, 0
    for (name, scn, ctrl), got in zip(pairs, lanes, strict=True):
        why = lane_reason(pack_run(scn.with_controller(ctrl), ctrl))
        want = simulate(scn, ctrl)
        same_status = int(got.status) == int(want.status)
        rel = max(_rel(want.log, got.log), _rel(want.stats, got.stats))
        flown += why is None
        differ += not (same_status and rel == 0.0)
        verdict = ("equal to the bit" if same_status and rel == 0.0
                   else f"status {int(want.status)} -> {int(got.status)}, {rel:.2e}")  # fmt: skip
        print(f"{name}/{ctrl}: {'lanes' if why is None else 'scalar (' + why + ')'}: {verdict}", flush=True)
    print(f"{len(pairs)} pairs, {flown} flown in lanes, {differ} differ from simulate")
    return 1 if differ else 0


if __name__ == "__main__":
    sys.exit(main())
