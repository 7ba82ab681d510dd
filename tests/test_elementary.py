"""The inlinable elementary functions (vtolftc.base.elementary) against Python's math (the C library)
over their whole range and at their edges, and vectorised by the compiler."""

from __future__ import annotations

import functools
import math
import re

import numpy as np
import pytest
from numba import njit

from vtolftc.base import elementary as el

COMPILED_LOOP = False  # its own small loops only (conftest._compiled_once)

MAX_ULP = {"exp": 1, "tanh": 4, "sin": 2, "cos": 2, "atan2": 2, "atan": 2, "asin": 3, "tan": 3}
ONE_ARG = ["exp", "tanh", "sin", "cos", "tan", "atan", "asin"]


@functools.cache  # one compiled loop per function and process, whichever test asks first (each compile ~0.4 s)
def _loop(f):
    @njit(error_model="numpy")
    def g(x, out):
        for i in range(x.size):
            out[i] = f(x[i])

    return g


@functools.cache
def _loop2(f):
    @njit(error_model="numpy")
    def g(y, x, out):
        for i in range(x.size):
            out[i] = f(y[i], x[i])

    return g


def _ulps(got: np.ndarray, want: np.ndarray) -> np.ndarray:
    """|got - want| in units of the last place of ``want`` (the smallest subnormal at 0); 0 where
    they are equal (inf included) or both NaN."""
    unit = np.spacing(np.abs(want))
    with np.errstate(invalid="ignore"):
        d = np.abs(got - want) / np.where(unit > 0, unit, 5e-324)
    d[(got == want) | (np.isnan(got) & np.isnan(want))] = 0.0
    return d


def _magnitudes(rng, lo_exp: float, hi_exp: float, n: int) -> np.ndarray:
    """``n`` numbers of both signs, their magnitudes log-uniform in [10^lo_exp, 10^hi_exp]."""
    return rng.choice([-1.0, 1.0], n) * 10.0 ** rng.uniform(lo_exp, hi_exp, n)


def _reference(name: str, x: np.ndarray) -> np.ndarray:
    f = getattr(math, name)
    out = np.empty_like(x)
    for i, v in enumerate(x.tolist()):
        try:
            out[i] = f(v)
        except OverflowError:
            out[i] = math.inf
        except ValueError:  # sin, cos, tan of +-inf, asin beyond [-1, 1]
            out[i] = math.nan
    return out


RANGES = {
    # the whole range of each: where it rounds to a constant, the constant is checked at the edges
    "exp": lambda rng, n: np.r_[rng.uniform(-745.2, 709.8, n), rng.uniform(-1.0, 1.0, n), _magnitudes(rng, -320, 0, n)],
    "tanh": lambda rng, n: np.r_[rng.uniform(-25.0, 25.0, n), _magnitudes(rng, -320, 2, n)],
    "sin": lambda rng, n: np.r_[rng.uniform(-10.0, 10.0, n), _magnitudes(rng, -320, math.log10(el.TRIG_DOMAIN), n)],
    "cos": lambda rng, n: np.r_[rng.uniform(-10.0, 10.0, n), _magnitudes(rng, -320, math.log10(el.TRIG_DOMAIN), n)],
    "tan": lambda rng, n: np.r_[rng.uniform(-10.0, 10.0, n), _magnitudes(rng, -320, math.log10(el.TRIG_DOMAIN), n),
                                 np.pi / 2 + rng.uniform(-1e-6, 1e-6, n)],
    "atan": lambda rng, n: np.r_[rng.uniform(-3.0, 3.0, n), _magnitudes(rng, -320, 308, n)],
    "asin": lambda rng, n: np.r_[rng.uniform(-1.0, 1.0, n), _magnitudes(rng, -320, 0, n), 1.0 - np.abs(_magnitudes(rng, -16, -1, n))],
}

EDGES = np.array([0.0, -0.0, 5e-324, -5e-324, 2.2250738585072014e-308, -1e-310, 1e-8, math.inf, -math.inf, math.nan,
                  709.782712893384, 709.7827128933841, -708.3964185322641, -745.1332191019411, -745.1332191019412,
                  1e300, -1e300, 19.9, 20.0, 20.1, math.pi / 4, math.pi / 2, math.pi, 1e5, el.TRIG_DOMAIN, 1.0, -1.0, 0.5,
                  1.0 - 2.0**-53, -1.0 + 2.0**-53, 1.0 + 2.0**-52])  # fmt: skip


@pytest.mark.parametrize("name", ONE_ARG)
def test_each_function_is_within_its_ulps_of_the_c_library_over_its_whole_range(name):
    rng = np.random.default_rng(7)
    x = RANGES[name](rng, 40_000)
    got = np.empty_like(x)
    _loop(getattr(el, name))(x, got)
    err = _ulps(got, _reference(name, x))
    assert err.max() <= MAX_ULP[name], f"{name}: {err.max()} ulp at x = {x[np.argmax(err)]!r}"
    assert np.all(np.isfinite(got))


def test_an_angle_past_the_domain_goes_through_angle_to_the_c_librarys_sine_and_cosine():
    """``angle`` takes whole turns off an angle past TRIG_DOMAIN (a signal's a t + b, a circle's phase,
    a yaw ramp): sin and cos of the result are within 5e-16 of the C library's sine and cosine of the
    angle itself, up to 2^52 rad (the angle's own rounding there: 2e-10 rad and more); within the
    domain it is the angle to the bit; NaN for +-inf and NaN, as sin's."""
    rng = np.random.default_rng(9)
    far = rng.choice([-1.0, 1.0], 100_000) * 10.0 ** rng.uniform(math.log10(el.TRIG_DOMAIN), 52 * math.log10(2), 100_000)
    near = np.r_[RANGES["sin"](rng, 10_000), el.TRIG_DOMAIN, -el.TRIG_DOMAIN]
    a = np.empty_like(far)
    _loop(el.angle)(far, a)
    s, c = np.empty_like(far), np.empty_like(far)
    _loop(el.sin)(a, s)
    _loop(el.cos)(a, c)
    assert np.all((a > -1.0) & (a < 2 * math.pi + 1.0))  # whole turns off: within a radian of [0, 2 pi)
    assert np.abs(s - _reference("sin", far)).max() <= 5e-16 and np.abs(c - _reference("cos", far)).max() <= 5e-16
    kept = np.empty_like(near)
    _loop(el.angle)(near, kept)
    assert np.array_equal(kept.view(np.int64), near.view(np.int64))
    edges = np.array([math.inf, -math.inf, math.nan])
    _loop(el.angle)(edges, out := np.empty(3))
    assert np.isnan(out).all()


@pytest.mark.parametrize("name", ONE_ARG)
def test_each_function_gives_the_c_librarys_value_at_its_edges(name):
    got = np.empty_like(EDGES)
    _loop(getattr(el, name))(EDGES, got)
    want = _reference(name, EDGES)
    if name in ("sin", "cos", "tan"):  # beyond the domain: NaN by design (an angle goes through ``angle`` first)
        want = np.where(np.abs(EDGES) <= el.TRIG_DOMAIN, want, math.nan)
    err = _ulps(got, want)
    assert err.max() <= MAX_ULP[name], f"{name}: {err.max()} ulp at x = {EDGES[np.argmax(err)]!r}"
    zero = want == 0.0
    assert np.array_equal(np.signbit(got[zero]), np.signbit(want[zero])), f"{name}: the sign of a zero"
    assert np.array_equal(np.isnan(got), np.isnan(want))


def test_exp_rounds_to_the_c_librarys_overflow_and_subnormals():
    x = np.array([709.78, 709.79, 710.0, -708.0, -740.0, -745.0, -745.2, -800.0])
    got = np.empty_like(x)
    _loop(el.exp)(x, got)
    assert got[1] == got[2] == math.inf and got[0] < math.inf
    assert 0.0 < got[4] < 2.2250738585072014e-308 and got[6] == got[7] == 0.0  # gradual underflow, then 0
    assert np.all(_ulps(got, _reference("exp", x)) <= 1)


def test_atan2_is_within_its_ulps_of_the_c_library_in_every_quadrant_and_at_its_edges():
    rng = np.random.default_rng(11)
    y = np.r_[rng.uniform(-5, 5, 40_000), _magnitudes(rng, -320, 300, 40_000)]
    x = np.r_[rng.uniform(-5, 5, 40_000), _magnitudes(rng, -320, 300, 40_000)]
    special = [0.0, -0.0, 5e-324, -5e-324, 1.0, -1.0, math.inf, -math.inf, math.nan]
    ey, ex = (np.array(v) for v in zip(*[(a, b) for a in special for b in special], strict=True))
    y, x = np.r_[y, ey], np.r_[x, ex]
    got = np.empty_like(x)
    _loop2(el.atan2)(y, x, got)
    want = np.array([math.atan2(a, b) for a, b in zip(y.tolist(), x.tolist(), strict=True)])
    err = _ulps(got, want)
    assert err.max() <= MAX_ULP["atan2"], f"{err.max()} ulp at (y, x) = ({y[np.argmax(err)]!r}, {x[np.argmax(err)]!r})"
    zero = want == 0.0
    assert np.array_equal(np.signbit(got[zero]), np.signbit(want[zero]))
    assert np.array_equal(np.isnan(got), np.isnan(want))


@pytest.mark.parametrize("name", ["exp", "tanh", "sin", "cos", "tan", "atan", "asin", "atan2"])
def test_a_loop_of_each_is_vectorised_where_the_c_librarys_is_not(name):
    f = getattr(el, name)
    ours = _loop2(f) if name == "atan2" else _loop(f)
    lib = _loop2(math.atan2) if name == "atan2" else _loop(getattr(math, name))
    x = np.linspace(-1.0, 1.0, 64)
    args = (x, x, np.empty_like(x)) if name == "atan2" else (x, np.empty_like(x))
    ours(*args)
    lib(*args)
    packed = re.compile(r"^\s*v?(mul|add|fmadd\w*|sub)pd\s", re.M)  # SIMD float64 arithmetic: SSE2/AVX/AVX-512
    assert len(packed.findall(ours.inspect_asm(ours.signatures[0]))) >= 10
    assert not packed.findall(lib.inspect_asm(lib.signatures[0]))


def test_the_same_source_run_by_python_gives_the_compiled_values():
    """With numba's JIT off (the mutation tests, a debugger) the functions are Python on the same bits."""
    import json
    import os
    import subprocess
    import sys

    x = [0.0, -0.0, 1e-310, 0.3, -2.5, 17.0, 709.5, -744.0, 1e5]
    code = ("import json, sys; from vtolftc.base import elementary as el; x = json.loads(sys.argv[1]); "
            "print(json.dumps([[f(v) for v in x] for f in (el.exp, el.tanh, el.sin, el.cos)] "
            "+ [[el.atan2(v, 0.7) for v in x]]))")  # fmt: skip
    out = subprocess.run([sys.executable, "-c", code, json.dumps(x)], capture_output=True, text=True, check=True,
                         env=dict(os.environ, NUMBA_DISABLE_JIT="1"))  # fmt: skip
    python = json.loads(out.stdout)
    for row, name in zip(python[:4], ("exp", "tanh", "sin", "cos"), strict=True):
        got = np.empty(len(x))
        _loop(getattr(el, name))(np.array(x), got)
        assert row == got.tolist(), name
    got = np.empty(len(x))
    _loop2(el.atan2)(np.array(x), np.full(len(x), 0.7), got)
    assert python[4] == got.tolist()


def test_mod_is_pythons_float_remainder_to_the_bit():
    """elementary.mod(x, m) against Python's x % m (m > 0): random magnitudes over the whole range the
    function takes (|x / m| < 2^52), both signs, next to every multiple of m in [-1000 m, 1000 m], the edges."""

    @njit(error_model="numpy")
    def loop(x, m, out):
        for i in range(x.size):
            out[i] = el.mod(x[i], m)

    rng = np.random.default_rng(3)
    for m in (2.0 * math.pi, 1.0, 0.1, 3.0, 1e-3, 7.5e5):
        near = np.arange(-1000, 1000)[:, None] * m + np.array([-1e-13, -1e-16, 0.0, 1e-16, 1e-13]) * m
        x = np.r_[rng.uniform(-20.0, 20.0, 20_000) * m, _magnitudes(rng, -300, 15, 20_000) * m, near.ravel(),
                  [0.0, -0.0, -1e-20, 1e-20, m, -m, math.inf, -math.inf, math.nan]]  # fmt: skip
        x = x[~(np.abs(x / m) >= 2.0**52)]
        got = np.empty_like(x)
        loop(x, m, got)
        want = np.array([v % m for v in x.tolist()])
        same = ((got == want) & (np.signbit(got) == np.signbit(want))) | (np.isnan(got) & np.isnan(want))
        assert same.all(), f"m = {m}: x = {x[~same][:3]}, got {got[~same][:3]}, Python {want[~same][:3]}"
    assert el.mod(-1e-20, 1.0) == (-1e-20) % 1.0 == 1.0  # Python's own rounding up to m, kept
