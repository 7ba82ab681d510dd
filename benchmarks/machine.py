"""What the benchmarks say about the machine they ran on."""

from __future__ import annotations


def instruction_sets() -> str:
    """The vector instruction sets this x86 machine has (from /proc/cpuinfo), or "unknown"."""
    try:
        with open("/proc/cpuinfo") as f:
            flags = next(line for line in f if line.startswith("flags")).split()
    except (OSError, StopIteration):
        return "unknown"
    return " ".join(f for f in ("sse2", "avx", "avx2", "fma", "avx512f") if f in flags)
