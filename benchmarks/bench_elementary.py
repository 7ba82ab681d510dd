"""The inlinable elementary functions (vtolftc.base.elementary) against the C library's, per element.

    python benchmarks/bench_elementary.py

For each function, a compiled loop over 1,000 float64 arguments (a batch of 1,000 vehicles' worth)
calls vtolftc's function or ``math``'s; ns per element, best of 200 calls. "vector" is the loop as
LLVM compiles it (vtolftc's vectorises, the C library's cannot); "scalar" the same loop with a
dependency from one element to the next, so that nothing runs in parallel: the cost of one call
inside a vehicle's step. Last, a loop of a step's kind (``_step_like``) with either. Prints the instruction sets the machine has.
"""

from __future__ import annotations

import math
import time

import numpy as np
from machine import instruction_sets
from numba import njit

from vtolftc.base import elementary as el

N = 1000


def _loops(f, two: bool):
    if two:

        @njit(error_model="numpy")
        def vector(x, out):
            for i in range(x.size):
                out[i] = f(x[i], 0.5)

        @njit(error_model="numpy")
        def scalar(x, out):
            acc = 0.0
            for i in range(x.size):
                acc = f(x[i] + acc * 1e-300, 0.5)
                out[i] = acc

    else:

        @njit(error_model="numpy")
        def vector(x, out):
            for i in range(x.size):
                out[i] = f(x[i])

        @njit(error_model="numpy")
        def scalar(x, out):
            acc = 0.0
            for i in range(x.size):
                acc = f(x[i] + acc * 1e-300)
                out[i] = acc

    return vector, scalar


def _timed(fn, *args) -> float:
    t0 = time.perf_counter()
    fn(*args)
    return time.perf_counter() - t0


def _ns(fn, x, out) -> float:
    fn(x, out)
    best = math.inf
    for _ in range(200):
        t0 = time.perf_counter()
        fn(x, out)
        best = min(best, time.perf_counter() - t0)
    return 1e9 * best / x.size


def _step_like(s, c, e, th):
    """A loop of a scalar step's kind: per row the sines and cosines of three angles (a rotation matrix),
    a lone sine and cosine (a signal's), three tanh and an exp (a law's robust terms and eta)."""

    @njit(error_model="numpy")
    def rows(a, out):
        acc = 0.0
        for i in range(a.shape[0]):
            p, t, y = a[i, 0] + acc * 1e-300, a[i, 1], a[i, 2]
            cp, sp, ct, st, cy, sy = c(p), s(p), c(t), s(t), c(y), s(y)
            r = cp * ct + sp * st * cy - sy * ct * sp + cy * sp
            w = s(a[i, 3] * 2.0 + 0.1) + c(a[i, 3])
            acc = r + w + th(a[i, 4]) + th(a[i, 5]) + th(a[i, 6]) + e(-a[i, 3])
            out[i] = acc

    return rows


def main() -> None:
    x = np.random.default_rng(0).uniform(-3.0, 3.0, N)
    out = np.empty(N)
    print(f"instruction sets: {instruction_sets()}; {N:,} arguments in [-3, 3]; ns per element")
    print(f"{'':8s} {'vtolftc vector':>15s} {'C lib vector':>13s} {'ratio':>6s}   {'vtolftc scalar':>15s} {'C lib scalar':>13s}")
    for name in ("exp", "tanh", "sin", "cos", "atan2"):
        ours, lib = getattr(el, name), getattr(math, name)
        ov, os_ = _loops(ours, name == "atan2")
        lv, ls = _loops(lib, name == "atan2")
        a, b, c, d = _ns(ov, x, out), _ns(lv, x, out), _ns(os_, x, out), _ns(ls, x, out)
        print(f"{name:8s} {a:15.2f} {b:13.2f} {b / a:5.1f}x   {c:15.2f} {d:13.2f}")
    rows = np.random.default_rng(1).uniform(-1.0, 1.0, (20_000, 7))
    got = np.empty(len(rows))
    forms = {"the C library's": (math.sin, math.cos, math.exp, math.tanh),
             "vtolftc's": (el.sin, el.cos, el.exp, el.tanh)}  # fmt: skip
    print("a loop of a step's kind (20,000 rows, one thread, best of 30; see _step_like), ns a row:")
    for label, fs in forms.items():
        f = _step_like(*fs)
        f(rows, got)
        best = min(_timed(f, rows, got) for _ in range(30))
        print(f"  {label:22s} {1e9 * best / len(rows):7.1f}")


if __name__ == "__main__":
    main()
