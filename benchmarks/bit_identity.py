"""Fingerprints of every preset flown by every registered controller: a refactor changes none.

    python benchmarks/bit_identity.py record FILE [--t-final S]   # write the fingerprints
    python benchmarks/bit_identity.py check FILE                  # compare with them, print the differences
    python benchmarks/bit_identity.py dump DIR [--t-final S]      # every run's series, one .npz per pair
    python benchmarks/bit_identity.py compare DIR_A DIR_B         # the largest change between two dumps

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

Where a change is meant to move the flights (new elementary functions, a fixed bug), ``dump`` the
runs before and after it (the code before from a checkout of its own, ``PYTHONPATH=that/src``) and
``compare`` prints, per pair and over all, the largest change of any series: max |b - a| over the
whole flight divided by max(max |a|, 1) of that series (the same measure as the batch engines'),
and the pairs whose exit status or length differ.
"""

from __future__ import annotations

import argparse
import hashlib
import json
import sys
from pathlib import Path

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


def dump(folder: str, t_final: float | None) -> int:
    out = Path(folder)
    out.mkdir(parents=True, exist_ok=True)
    for name in preset_names():
        scn = load_scenario(name, [f"sim.t_final={t_final}"] if t_final else None)
        for ctrl in CONTROLLERS:
            res = simulate(scn, ctrl)
            np.savez(out / f"{name}+{ctrl}.npz", status=int(res.status), **{s: res[s] for s in SERIES})
            print(name, ctrl, flush=True)
    return 0


def compare(a_dir: str, b_dir: str) -> int:
    worst, odd = (0.0, ""), []
    for fa in sorted(Path(a_dir).glob("*.npz")):
        fb = Path(b_dir) / fa.name
        if not fb.exists():
            continue
        a, b = np.load(fa), np.load(fb)
        if int(a["status"]) != int(b["status"]) or any(a[s].shape != b[s].shape for s in SERIES):
            odd.append(fa.stem)
            print(f"{fa.stem}: status {int(a['status'])} -> {int(b['status'])}, "
                  f"{len(a['t'])} -> {len(b['t'])} rows")  # fmt: skip
            continue
        rel, where = 0.0, ""
        for s in SERIES:
            if a[s].size and not np.array_equal(a[s], b[s], equal_nan=True):
                d = float(np.nanmax(np.abs(b[s] - a[s])) / max(float(np.nanmax(np.abs(a[s]))), 1.0))
                if d > rel:
                    rel, where = d, s
        print(f"{fa.stem}: {rel:.2e}" + (f" ({where})" if where else ""))
        worst = max(worst, (rel, f"{fa.stem} {where}"))
    print(f"largest change {worst[0]:.2e} ({worst[1]}); {len(odd)} pairs of another status or length")
    return 0


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("mode", choices=("record", "check", "dump", "compare"))
    ap.add_argument("file")
    ap.add_argument("other", nargs="?")
    ap.add_argument("--t-final", type=float, default=None)
    a = ap.parse_args()
    if a.mode == "dump":
        return dump(a.file, a.t_final)
    if a.mode == "compare":
        return compare(a.file, a.other)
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
