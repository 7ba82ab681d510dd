"""Instructions per step of this checkout against other checkouts, counted by valgrind: the same on every run.

    python benchmarks/ir_steps.py OTHER_SRC [OTHER_SRC ...] [--scenario quad-rotor-fault] [--law rftc]

Steps per second on these 2-core machines move by up to 30 % from one process to the next and by 2-3 %
between sittings of ``ab_steps.py``; an instruction count does not move at all. It is not the speed
(a step of fewer instructions can be laid out worse), but it shows to the instruction where a change
added or removed work, and a gap in steps per second that the count does not show is the layout's.

Each side is compiled for a CPU valgrind can run (``NUMBA_CPU_NAME=haswell``, AVX2: valgrind has no
AVX-512), into its own cache folder, then flown under cachegrind once and three times; the difference of
the two counts over the steps of two flights is what a step costs, without the start-up: whole flights
(with each flight's Python: packing, the result), the step itself (the compiled code, numba's, which has
no symbols, and the C library's sin, tanh, ... it calls), and each of those. Needs ``valgrind``
(``apt-get install valgrind``: a benchmark's tool, not the package's); a minute a side after compiling.
"""

from __future__ import annotations

import argparse
import collections
import os
import shutil
import subprocess
import sys
import tempfile
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

HASWELL = ("+64bit,+avx,+avx2,+bmi,+bmi2,+cmov,+cx16,+f16c,+fma,+lzcnt,+mmx,+movbe,+popcnt,+sse,+sse2,+sse3,"
           "+sse4.1,+sse4.2,+ssse3,+xsave")  # fmt: skip
FLY = """
import sys, vtolftc
scn = vtolftc.load_scenario(sys.argv[1])
for _ in range(int(sys.argv[3])):
    r = vtolftc.simulate(scn, sys.argv[2])
print(r.steps)
"""


def _counts(path: Path) -> collections.Counter:
    """Instructions per function of a cachegrind output file: ``{"???": n, "<source file>:<function>": n, ...}``
    (``???``: code with neither a file nor a name, numba's)."""
    out: collections.Counter = collections.Counter()
    obj = fn = "?"
    for line in path.read_text().splitlines():
        if line.startswith(("fl=", "fi=", "fe=")):
            obj = line[3:]
        elif line.startswith("fn="):
            fn = line[3:]
        elif line[:1].isdigit():
            name = "???" if obj == fn == "???" else f"{obj}:{fn}"
            out[name] += int(line.split()[1])
    return out


def _side(src: Path, work: Path, scenario: str, law: str) -> tuple[collections.Counter, int]:
    env = dict(os.environ, PYTHONPATH=str(src), VTOLFTC_CACHE_DIR=str(work / "cache"), NUMBA_CPU_NAME="haswell",
               NUMBA_CPU_FEATURES=HASWELL, OPENBLAS_NUM_THREADS="1")  # fmt: skip
    fly = [sys.executable, "-c", FLY, scenario, law]
    subprocess.run([*fly, "1"], env=env, check=True, capture_output=True)  # compile, not counted

    def counted(n: int) -> tuple[collections.Counter, int]:
        out = work / f"cg.{n}"
        done = subprocess.run(["valgrind", "--tool=cachegrind", "--cache-sim=no", f"--cachegrind-out-file={out}",
                               *fly, str(n)], env=env, check=True, capture_output=True, text=True)  # fmt: skip
        return _counts(out), int(done.stdout.split()[-1])

    with ThreadPoolExecutor(2) as pool:
        (one, steps), (three, _) = pool.map(counted, (1, 3))
    return collections.Counter({k: three[k] - one[k] for k in three}), 2 * steps


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("other_src", nargs="+")
    ap.add_argument("--scenario", default="quad-rotor-fault")
    ap.add_argument("--law", default="rftc")
    a = ap.parse_args()
    if shutil.which("valgrind") is None:
        print("ir_steps: needs valgrind (apt-get install valgrind)", file=sys.stderr)
        return 2
    here = Path(__file__).resolve().parents[1] / "src"
    sides = {"this": here} | {f"other{i + 1}": Path(s).resolve() for i, s in enumerate(a.other_src)}
    for src in sides.values():
        if not (src / "vtolftc" / "__init__.py").is_file():
            print(f"ir_steps: {src} has no vtolftc package: give the src folder of a checkout", file=sys.stderr)
            return 2
    per_step = {}
    with tempfile.TemporaryDirectory() as tmp:
        for name, src in sides.items():
            (Path(tmp) / name).mkdir()
            try:
                counts, steps = _side(src, Path(tmp) / name, a.scenario, a.law)
            except subprocess.CalledProcessError as exc:
                tail = (exc.stderr or b"")[-600:]
                tail = tail.decode(errors="replace") if isinstance(tail, bytes) else tail
                print(f"ir_steps: flying {a.scenario} with {a.law} from {src} failed:\n{tail}", file=sys.stderr)
                return 1
            per_step[name] = {k: v / steps for k, v in counts.items()}
    print(f"instructions per step, {a.scenario} with {a.law} (valgrind, code compiled for haswell):")
    names = list(per_step)

    def libm(k: str) -> bool:  # the C library's mathematics (glibc's sysdeps/ieee754)
        return "ieee754" in k or k.startswith("./math/")

    def total(n: str, keep=lambda k: True) -> float:
        return sum(v for k, v in per_step[n].items() if keep(k))

    rows = [
        ("whole flights (Python too)", total),
        ("the step: compiled + libm", lambda n: total(n, lambda k: k == "???" or libm(k))),
        ("compiled code (numba's)", lambda n: per_step[n].get("???", 0.0)),
    ]
    top = sorted((k for k in per_step["this"] if libm(k)), key=lambda k: -per_step["this"][k])[:8]
    rows += [(f"  {k.split(':')[-1]} ({Path(k.split(':')[0]).name})", lambda n, k=k: per_step[n].get(k, 0.0)) for k in top]
    print(f"  {'':34s}" + "".join(f"{n:>12s}" for n in names))
    for label, get in rows:
        print(f"  {label[:34]:34s}" + "".join(f"{get(n):12.1f}" for n in names))
    for n in names[1:]:
        print(f"  this / {n}: the step {rows[1][1]('this') / rows[1][1](n):.4f}, "
              f"its compiled code {rows[2][1]('this') / rows[2][1](n):.4f}")  # fmt: skip
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
