"""Where the compiled loop's time goes, this checkout against another, in one process (Linux ``perf``).

    python benchmarks/perf_ab.py OTHER_SRC [--scenario quad-rotor-fault] [--law rftc] [--runs 120]

OTHER_SRC is the ``src`` folder of another checkout (``git worktree add /tmp/base <commit>``), imported
beside this one as ``vtolftc_other1`` (as ``ab_steps.py`` does). Both are compiled afresh into an empty
cache folder (LLVM's text of a compiled function is only there after a compile, and it names the
functions), then the scenario is flown ``--runs`` times on each side, alternating, under ``perf record``;
the script writes perf's map of the JIT code (``/tmp/perf-<pid>.map``: each compiled function's address
and size) so that perf names the samples. It prints the samples of every compiled function on each
side and of the C library's functions (shared by both sides), and the wall-time ratio.

Why one process: two processes on these machines differ by up to 30 % in speed, so that two profiles
taken apart cannot be compared function by function; here both sides share the same minutes. A
sample's function is exact; within the step (one large inlined function) perf alone says nothing
finer: ``perf annotate`` needs the code, which goes with the process (the script keeps no copy).
"""

from __future__ import annotations

import argparse
import collections
import importlib
import os
import re
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from ab_steps import _copy_as

CHILD = "VTOLFTC_PERF_AB_CHILD"


def _short(name: str) -> str:
    """A compiled function's mangled name without numba's per-process tags, the package folded to one."""
    name = re.sub(r"B\d+v\d+B.*", "", name)
    return name.replace("14vtolftc_other1", "7vtolftc")


def _child(a) -> None:
    tmp = tempfile.mkdtemp()
    _copy_as(Path(a.other_src).resolve(), "vtolftc_other1", Path(tmp))
    sys.path.insert(0, tmp)
    mods = {"this": importlib.import_module("vtolftc"), "other": importlib.import_module("vtolftc_other1")}
    scen = {k: m.load_scenario(a.scenario) for k, m in mods.items()}
    rows = []
    for k, m in mods.items():
        m.simulate(scen[k], a.law)  # compiles the loop
        d = importlib.import_module(m.__name__ + ".sim.loop").run_loop
        lib = d.overloads[d.signatures[0]].library
        engine = lib._codegen._engine
        for name in re.findall(r"^define [^@]*@([A-Za-z_][\w.$]*)", lib.get_llvm_str(), re.M):
            address = engine.get_function_address(name)
            if address:
                rows.append((address, f"{k}:{_short(name)}"))
    rows.sort()
    with open(f"/tmp/perf-{os.getpid()}.map", "w") as f:
        for (address, name), (following, _) in zip(rows, [*rows[1:], (rows[-1][0] + 65536, "")], strict=True):
            f.write(f"{address:x} {min(following - address, 1 << 20):x} {name}\n")
    wall = dict.fromkeys(mods, 0.0)
    for i in range(a.runs):
        for k in ("this", "other") if i % 2 else ("other", "this"):
            t = time.perf_counter()
            mods[k].simulate(scen[k], a.law)
            wall[k] += time.perf_counter() - t
    print(f"wall: this {wall['this']:.2f} s, other {wall['other']:.2f} s, this / other {wall['this'] / wall['other']:.3f}")


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("other_src")
    ap.add_argument("--scenario", default="quad-rotor-fault")
    ap.add_argument("--law", default="rftc")
    ap.add_argument("--runs", type=int, default=120)
    a = ap.parse_args()
    if os.environ.get(CHILD):
        _child(a)
        return 0
    if shutil.which("perf") is None:
        print("perf_ab.py needs Linux perf (apt-get install linux-perf); it is not on this machine")
        return 2
    with tempfile.TemporaryDirectory() as tmp:
        data = Path(tmp) / "perf.data"
        env = dict(os.environ, **{CHILD: "1", "VTOLFTC_CACHE_DIR": str(Path(tmp) / "cache"), "OPENBLAS_NUM_THREADS": "1"})
        run = subprocess.run(["perf", "record", "-q", "-F", "4000", "-o", str(data), sys.executable, *sys.argv],
                             env=env, capture_output=True, text=True)  # fmt: skip
        print(run.stdout.strip())
        if run.returncode != 0:
            print(run.stderr[-2000:])
            return run.returncode
        script = subprocess.run(["perf", "script", "-i", str(data), "-F", "ip,sym"], capture_output=True, text=True)
    counts = collections.Counter(line.split(None, 1)[1].strip() for line in script.stdout.splitlines() if " " in line.strip())
    sides = collections.defaultdict(dict)
    for sym, n in counts.items():
        if sym.startswith(("this:", "other:")):
            side, name = sym.split(":", 1)
            sides[name][side] = n
    print(f"{'compiled function':<60} {'this':>7} {'other':>7} {'ratio':>6}")
    for name, by in sorted(sides.items(), key=lambda kv: -max(kv[1].values())):
        if max(by.values()) >= 20:
            this, other = by.get("this", 0), by.get("other", 0)
            ratio = f"{this / other:6.3f}" if other else "     -"
            print(f"{name[-60:]:<60} {this:>7} {other:>7} {ratio}")
    libm = [(n, s) for s, n in counts.items() if re.match(r"(numba_|_*(ieee754_)?)(sin|cos|tanh|expm1|exp|atan|asin|log|fmod)", s)]
    print("the C library (both sides): " + ", ".join(f"{s} {n}" for n, s in sorted(libm, reverse=True)[:8]))
    return 0


if __name__ == "__main__":
    sys.exit(main())
