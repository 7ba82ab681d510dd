"""Fingerprints of every preset flown by every registered controller: a refactor changes none.

    python benchmarks/bit_identity.py record FILE [--t-final S]   # write the fingerprints
    python benchmarks/bit_identity.py check FILE                  # compare with them, print the differences

Each (preset, controller) is flown with ``simulate`` (horizon ``--t-final`` if given, else the
preset's); its fingerprint is the SHA-256 of every named series (``SimulationResult[name]`` for
each of ``SERIES``: a per-rotor one at the vehicle's n rotors, so that the log's layout may grow
without a flight changing its fingerprint), of its exit status and of its ``metrics()`` without
the timing keys (``/flight``: the same without the metrics, so that a change of what the metrics
are shows apart from a change of the flight).
``simulate_batch`` and the stepping
``Controller`` are checked too: a batch of every run, and the first 200 control steps of every
pair stepped through ``Controller.step``. Prints one line per pair and the number that differ
(pairs of a controller registered after the record are new, not compared); exits 1 if any differs.
"""

from __future__ import annotations

import argparse
import hashlib
import json
import sys

import numpy as np

from vtolftc import Controller, load_scenario, preset_names, simulate
from vtolftc.control.registry import CONTROLLERS
from vtolftc.sim.batch import simulate_batch
from vtolftc.sim.result import SERIES

TIMING = ("wall_time_s", "compile_time_s", "steps_per_s", "realtime_factor")


def _digest(*parts) -> str:
    h = hashlib.sha256()
    for p in parts:
        h.update(np.ascontiguousarray(p).tobytes() if isinstance(p, np.ndarray) else repr(p).encode())
        h.update(b"\0")
    return h.hexdigest()[:24]


def _metrics(res) -> dict:
    return {k: v for k, v in res.metrics().items() if k not in TIMING}


def fingerprints(t_final: float | None) -> dict:
    out = {}
    runs = []
    for name in preset_names():
        scn = load_scenario(name, [f"sim.t_final={t_final}"] if t_final else None)
        for ctrl in CONTROLLERS:
            res = simulate(scn, ctrl)
            key = f"{name}/{ctrl}"
            series = [res[name] for name in SERIES]
            out[key] = _digest(*series, int(res.status), json.dumps(_metrics(res), sort_keys=True))
            out[key + "/flight"] = _digest(*series, int(res.status))  # the flight alone, no metric
            runs.append((key, scn, ctrl))
            c = Controller(scn, ctrl)
            x = c.initial_state()
            steps = [c.step(i * c.period, x).diagnostics for i in range(200)]
            out[key + "/stepping"] = _digest(np.array(steps))
            print(key, out[key], flush=True)
    batch = simulate_batch([(s, c) for _, s, c in runs])
    for (key, _, _), res in zip(runs, batch, strict=True):
        out[key + "/batch"] = _digest(int(res.status), json.dumps(_metrics(res), sort_keys=True))
    return out


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("mode", choices=("record", "check"))
    ap.add_argument("file")
    ap.add_argument("--t-final", type=float, default=None)
    a = ap.parse_args()
    if a.mode == "record":
        fp = {"t_final": a.t_final, "runs": fingerprints(a.t_final)}
        with open(a.file, "w") as fh:
            json.dump(fp, fh, indent=1, sort_keys=True)
        print(f"{len(fp['runs'])} fingerprints into {a.file}")
        return 0
    with open(a.file) as fh:
        old = json.load(fh)
    new = fingerprints(old["t_final"])
    bad = [k for k in sorted(old["runs"]) if old["runs"][k] != new.get(k)]
    for k in bad:
        print(f"DIFFERS {k}: {old['runs'][k]} -> {new.get(k)}")
    added = sorted(set(new) - set(old["runs"]))  # a controller registered since the record: nothing to compare
    print(f"{len(old['runs'])} fingerprints, {len(bad)} differ; {len(added)} new (not in the record)")
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main())
