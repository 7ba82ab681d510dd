"""What an exported law costs a microcontroller: its code and data size and its worst stack use.

``cortex_m4(folder)`` builds the folder's library with ``arm-none-eabi-gcc`` for a Cortex-M4F (float,
``-mcpu=cortex-m4 -mthumb -mfpu=fpv4-sp-d16 -mfloat-abi=hard -O2``) in a temporary folder, reads the
sizes with ``arm-none-eabi-size`` and the stack from GCC's call graph (``-fcallgraph-info=su``): the
deepest chain of frames from ``vt_step`` down. The C library's math functions (``sinf``, ``tanhf`` ...) are
outside that figure: newlib's are small and leaf functions, but their frames are not counted.
"""

from __future__ import annotations

import json
import re
import shutil
import subprocess
import tempfile
from pathlib import Path

from .twin import BuildError

M4_FLAGS = "-O2 -mcpu=cortex-m4 -mthumb -mfpu=fpv4-sp-d16 -mfloat-abi=hard -Wdouble-promotion"


def worst_stack(ci_files, root: str = "vt_step") -> tuple[int, list[str]]:
    """The largest sum of stack frames along a call chain from ``root`` in GCC's ``.ci`` call graphs, and that chain."""
    frames: dict[str, int] = {}
    calls: dict[str, set[str]] = {}
    short: dict[str, str] = {}
    for path in ci_files:
        text = Path(path).read_text()
        for title, label in re.findall(r'node: \{ title: "([^"]+)" label: "([^"]*)"', text):
            m = re.search(r"(\d+) bytes", label)
            if m:
                frames[title] = int(m.group(1))
            short.setdefault(title.rsplit(":", 1)[-1], title)
        for src, dst in re.findall(r'edge: \{ sourcename: "([^"]+)" targetname: "([^"]+)"', text):
            calls.setdefault(src, set()).add(dst)

    def resolve(name: str) -> str:
        return name if name in frames else short.get(name, name)

    memo: dict[str, tuple[int, list[str]]] = {}

    def deepest(name: str, seen: frozenset) -> tuple[int, list[str]]:
        name = resolve(name)
        if name in memo:
            return memo[name]
        if name in seen:
            raise BuildError(f"recursion through {name}: no bound on the stack")
        best = (0, [])
        for callee in calls.get(name, ()):
            if resolve(callee) in frames:
                best = max(best, deepest(callee, seen | {name}), key=lambda b: b[0])
        out = (frames.get(name, 0) + best[0], [name.rsplit(":", 1)[-1], *best[1]])
        memo[name] = out
        return out

    return deepest(root, frozenset())


def cortex_m4(folder, cc: str = "arm-none-eabi-gcc") -> dict:
    """Build an exported folder's library for a Cortex-M4F; its sizes [bytes] and worst stack use [bytes]."""
    if shutil.which(cc) is None:
        raise BuildError(f"no {cc} on this machine (Debian: gcc-arm-none-eabi)")
    folder = Path(folder)
    manifest = json.loads((folder / "export.json").read_text())
    with tempfile.TemporaryDirectory() as tmp:
        work = Path(tmp)
        for f in folder.glob("*.[ch]"):
            shutil.copyfile(f, work / f.name)
        objs = []
        for src in manifest["sources"]:
            obj = work / (Path(src).stem + ".o")
            cmd = [cc, "-std=c99", "-Wall", "-Wextra", "-Werror", "-pedantic", "-DVT_FLOAT", *M4_FLAGS.split(),
                   "-fstack-usage", "-fcallgraph-info=su", "-c", src, "-o", obj.name]  # fmt: skip
            done = subprocess.run(cmd, cwd=work, capture_output=True, text=True)
            if done.returncode != 0:
                raise BuildError(f"{cc} could not build {src}: {(done.stderr.strip().splitlines() or [''])[0]}")
            objs.append(obj)
        size = subprocess.run([cc.replace("gcc", "size"), *map(str, objs)], capture_output=True, text=True, check=True)
        totals = {"text": 0, "data": 0, "bss": 0}
        for line in size.stdout.splitlines()[1:]:
            text, data, bss = (int(v) for v in line.split()[:3])
            totals["text"] += text
            totals["data"] += data
            totals["bss"] += bss
        stack, chain = worst_stack(sorted(work.glob("*.ci")))
    return {**totals, "stack": stack, "stack_chain": chain, "flags": M4_FLAGS, "law": manifest["law"]}
