"""Elementary functions the compiler can inline and vectorise: exp, tanh, sin, cos, tan, atan2, atan, asin,
and a float's remainder (``mod``).

numba compiles ``math.exp``, ``math.tanh``, ``math.sin``, ``math.cos``, ``math.atan2`` (and a float's
``%``, through fmod) to calls of the C library: a loop that calls them stays scalar, one call at a time (LLVM has no vector form of
them here). These are the same functions written as straight-line float64 arithmetic on the
argument's bits: a range reduction, a polynomial, and selects where the C library branches. A loop
over vehicles or samples that calls them is vectorised by LLVM like a loop of plain arithmetic
(``benchmarks/bench_elementary.py`` prints the speed; ``tests/test_elementary.py`` the accuracy
against Python's ``math`` over the whole range of each and at its edges).

Every compiled function of the package calls these, never ``math``'s (``tests/test_house.py`` checks
the source): the scalar engine (``simulate``) and the lanes (``simulate_batch(..., engine="lanes")``)
then compute the same numbers, and a batch run equals its ``simulate`` run to the bit. Python code
that runs once per run (packing, sizing) keeps ``math``. The exported C's double build calls the same
functions, translated (``vtolftc_elementary.c``, docs/flight.md); its float build the C library's.

Accuracy (measured by the tests, in units in the last place of the C library's result):

* ``exp``: at most 1 ulp for every float64; overflow to inf above 709.78, gradual underflow
  to subnormals and 0 below -708.4, as the C library.
* ``tanh``: at most 4 ulp; exactly +-1 beyond |x| = 20; odd (tanh(-0) = -0).
* ``sin``, ``cos``: at most 2 ulp for |x| <= ``TRIG_DOMAIN`` (2^20 pi/2, about 1.6e6 rad: far past any
  angle or phase of a flight); NaN beyond it and for +-inf, so that a misuse shows rather than a
  silently inaccurate value. An angle that grows with time (a signal's, a reference's phase, a yaw
  ramp) goes through ``angle`` first, which takes whole turns off past the domain: then the sine and
  cosine of every angle up to 2^52 rad (4.5e15) are within 5e-16 of the C library's. No call: the C
  library's sine as a fallback, a call on a cold path, had cost ``simulate`` about 10 %
  (docs/design.md).
* ``atan2``: at most 2 ulp; the C library's values at +-0 and +-inf in either argument.
* ``atan`` (atan2(x, 1)): at most 2 ulp; ``asin`` (atan2(x, sqrt((1 - x)(1 + x)))): at most 3 ulp,
  NaN for |x| > 1; ``tan`` (sin/cos of one reduction): at most 3 ulp on the domain of sin and cos.
* ``mod(x, m)``: Python's ``x % m`` to the bit, for m > 0 and |x / m| < 2^52.

``sqrt`` needs nothing: ``math.sqrt`` is an LLVM intrinsic, one instruction, vectorised as it is.

The reductions: exp is e^x = 2^k e^r with k = round(x / ln 2) and |r| <= ln 2 / 2 (ln 2 in two
parts, Cody and Waite), 2^k made from its exponent bits; sin and cos reduce by pi/2 in three parts
of 33 bits (k times a part is exact for |k| < 2^20) and select the polynomial and sign by k mod 4;
tanh is expm1(2|x|) / (expm1(2|x|) + 2) with the sign put back; atan2 reduces min/max(|x|, |y|) to
|t| <= tan(pi/8) by atan(z) = pi/4 + atan((z - 1)/(z + 1)). The polynomials are Taylor series,
truncated where the next term is below 2^-60 of the result on the reduced range.
"""

from __future__ import annotations

import math
import struct

from numba import config, types
from numba.extending import intrinsic

from .._jit import leaf


def _bitcast(src, dst, src_format: str, dst_format: str):
    """A function from a ``src`` value to the ``dst`` value of the same 64 IEEE-754 bits: a bit cast
    in compiled code, ``struct`` in the same source run by Python (NUMBA_DISABLE_JIT=1)."""
    if config.DISABLE_JIT:

        def cast(v):
            return struct.unpack(dst_format, struct.pack(src_format, v))[0]

        return cast

    @intrinsic
    def cast(typingctx, v):
        sig = dst(src)

        def codegen(context, builder, signature, args):
            return builder.bitcast(args[0], context.get_value_type(dst))

        return sig, codegen

    return cast


_bits = _bitcast(types.float64, types.int64, "<d", "<q")  # the bits of a float64, as an int64
_from_bits = _bitcast(types.int64, types.float64, "<q", "<d")  # the float64 of those bits


STANDS_FOR = ("exp", "tanh", "sin", "cos", "atan2", "asin", "atan", "tan")  # the math functions of the same name
# the functions on a float's bits, which the exported C writes by hand (vtolftc_internal.h: vt_pow2, vt_rounded)
BIT_FUNCTIONS = {"_pow2": "vt_pow2", "_rounded": "vt_rounded"}


SHIFT = 6755399441055744.0  # 1.5 2^52: (x + SHIFT) - SHIFT is x rounded to an integer (|x| < 2^51)
INV_LN2 = 1.4426950408889634  # 1 / ln 2
LN2_HI = 0.6931471803691238  # ln 2 to 32 bits: k LN2_HI is exact for |k| < 2^21
LN2_LO = 1.9082149292705877e-10  # ln 2 - LN2_HI
EXP_LO, EXP_HI = -746.0, 710.0  # exp's argument is clamped here: 0 below, inf above, as e^x rounds
TANH_ONE = 20.0  # tanh(x) rounds to +-1 beyond this
TWO_OVER_PI = 0.6366197723675814
PIO2_1 = 1.5707963267341256  # pi/2 to 33 bits
PIO2_2 = 6.077100506303966e-11  # the next 33 bits
PIO2_3 = 2.0222662487959506e-21  # the rest, to 53 bits (pi/2 - the three: 1e-37)
TRIG_DOMAIN = 2.0**20 * 1.5707963267948966  # sin, cos: few-ulp accurate up to here, NaN beyond
PI_HI, PI_LO = 3.141592653589793, 1.2246467991473532e-16  # pi = PI_HI + PI_LO to 106 bits
PIO2_HI, PIO2_LO = 1.5707963267948966, 6.123233995736766e-17
PIO4_HI, PIO4_LO = 0.7853981633974483, 3.061616997868383e-17
TAN_PIO8 = 0.41421356237309503  # tan(pi/8): atan's reduction point
TWO_PI_HI, TWO_PI_LO = 6.283185307179586, 2.4492935982947064e-16  # 2 pi = HI + LO to 106 bits (6e-33 left)

# Taylor coefficients: e^r - 1 - r = r^2 (1/2! + r/3! + ... + r^11/13!)
_E = tuple(1.0 / math.factorial(n) for n in range(2, 14))
E2, E3, E4, E5, E6, E7, E8, E9, E10, E11, E12, E13 = _E
# sin r = r + r^3 (-1/3! + r^2/5! - ... + r^14/17!), cos r = 1 + r^2 (-1/2! + ... + r^16/18!)
S3, S5, S7, S9, S11, S13, S15, S17 = ((-1.0) ** n / math.factorial(2 * n + 1) for n in range(1, 9))
C2, C4, C6, C8, C10, C12, C14, C16, C18 = ((-1.0) ** n / math.factorial(2 * n) for n in range(1, 10))
# atan t = t + t^3 (-1/3 + t^2/5 - ...): |t| <= tan(pi/8), 21 terms
A3, A5, A7, A9, A11, A13, A15, A17, A19, A21, A23, A25, A27, A29, A31, A33, A35, A37, A39, A41 = (
    (-1.0) ** n / (2 * n + 1) for n in range(1, 21)
)


@leaf
def _expm1_reduced(r):
    """e^r - 1 for |r| <= ln 2 / 2 (Estrin's scheme: four multiply-adds deep rather than Horner's eleven)."""
    r2 = r * r
    r4 = r2 * r2
    b0 = (E2 + E3 * r) + (E4 + E5 * r) * r2
    b1 = (E6 + E7 * r) + (E8 + E9 * r) * r2
    b2 = (E10 + E11 * r) + (E12 + E13 * r) * r2
    return r + r2 * ((b0 + b1 * r4) + b2 * (r4 * r4))


@leaf
def _pow2(k):
    """2^k for an int64 k in [-1022, 1023], from its exponent bits. (One of the two functions on a float's
    bits: the exported C has its own, ``vt_pow2`` and ``vt_rounded``, and translates the rest.)"""
    return _from_bits((k + 1023) << 52)


@leaf
def _rounded(t):
    """The integer k of t = k + SHIFT (|k| < 2^51; garbage, never used, for t not finite): its bits less
    SHIFT's, exactly."""
    return _bits(t) - _bits(SHIFT)


@leaf
def _exp_parts(x):
    """(e^r - 1, k) with e^x = 2^k e^r, |r| <= ln 2 / 2, for x in [EXP_LO, EXP_HI]."""
    t = x * INV_LN2 + SHIFT
    k = t - SHIFT
    r = (x - k * LN2_HI) - k * LN2_LO
    return _expm1_reduced(r), _rounded(t)


@leaf
def exp(x):
    """e^x for every float64 (at most 1 ulp from the C library's)."""
    e, k = _exp_parts(min(max(x, EXP_LO), EXP_HI))
    k1 = k >> 1  # 2^k in two factors: each stays normal down to the subnormals and up to overflow
    y = (1.0 + e) * _pow2(k1) * _pow2(k - k1)
    return y if x == x else x


@leaf
def tanh(x):
    """tanh x for every float64 (at most 4 ulp from the C library's): expm1(2|x|) / (expm1(2|x|) + 2)."""
    e, k = _exp_parts(2.0 * min(abs(x), TANH_ONE))
    s = _pow2(k)
    em = e * s + (s - 1.0)  # e^(2|x|) - 1 = 2^k (e^r - 1) + (2^k - 1): the last term exact
    return math.copysign(em / (em + 2.0), x) if x == x else x


@leaf
def _reduce_pio2(x):
    """(r, k mod 4) with x = k pi/2 + r, |r| <= pi/4 (three-part Cody-Waite; exact products for |k| < 2^20)."""
    t = x * TWO_OVER_PI + SHIFT
    k = t - SHIFT
    r = ((x - k * PIO2_1) - k * PIO2_2) - k * PIO2_3
    return r, _rounded(t) & 3


@leaf
def _sin_reduced(r):
    """sin r for |r| <= pi/4 (Estrin in r^2)."""
    z = r * r
    z2 = z * z
    b0 = (S3 + S5 * z) + (S7 + S9 * z) * z2
    b1 = (S11 + S13 * z) + (S15 + S17 * z) * z2
    return r + r * z * (b0 + b1 * (z2 * z2))


@leaf
def _cos_reduced(r):
    """cos r for |r| <= pi/4 (Estrin in r^2)."""
    z = r * r
    z2 = z * z
    z4 = z2 * z2
    b0 = (C2 + C4 * z) + (C6 + C8 * z) * z2
    b1 = (C10 + C12 * z) + (C14 + C16 * z) * z2
    return 1.0 + z * ((b0 + b1 * z4) + C18 * (z4 * z4))


@leaf
def sin(x):
    """sin x for |x| <= TRIG_DOMAIN (at most 2 ulp from the C library's); NaN beyond and for +-inf (an angle
    that grows with time goes through ``angle`` first)."""
    r, q = _reduce_pio2(x)
    s = _sin_reduced(r)
    c = _cos_reduced(r)
    v = c if q & 1 else s
    v = -v if q & 2 else v
    v = v if x != 0.0 else x  # sin(-0) = -0
    return v if abs(x) <= TRIG_DOMAIN else math.nan


@leaf
def cos(x):
    """cos x for |x| <= TRIG_DOMAIN (at most 2 ulp from the C library's); NaN beyond and for +-inf (see ``sin``)."""
    r, q = _reduce_pio2(x)
    s = _sin_reduced(r)
    c = _cos_reduced(r)
    v = s if q & 1 else c
    v = -v if (q + 1) & 2 else v
    return v if abs(x) <= TRIG_DOMAIN else math.nan


@leaf
def _atan_reduced(t):
    """atan t for |t| <= tan(pi/8) (Estrin in t^2)."""
    z = t * t
    z2 = z * z
    z4 = z2 * z2
    b0 = (A3 + A5 * z) + (A7 + A9 * z) * z2
    b1 = (A11 + A13 * z) + (A15 + A17 * z) * z2
    b2 = (A19 + A21 * z) + (A23 + A25 * z) * z2
    b3 = (A27 + A29 * z) + (A31 + A33 * z) * z2
    b4 = (A35 + A37 * z) + (A39 + A41 * z) * z2
    c = ((b0 + b1 * z4) + (b2 + b3 * z4) * (z4 * z4)) + b4 * ((z4 * z4) * (z4 * z4))
    return t + t * z * c


@leaf
def atan2(y, x):
    """The angle of (x, y) in [-pi, pi] (at most 2 ulp from the C library's, its values at +-0 and +-inf)."""
    a = abs(x)
    b = abs(y)
    lo = min(a, b)
    hi = max(a, b)
    z = lo / hi if hi != lo else 1.0  # in [0, 1]; 0/0 and inf/inf are the diagonal
    z = z if hi != 0.0 else 0.0
    big = z > TAN_PIO8
    t = (z - 1.0) / (z + 1.0) if big else z
    th = _atan_reduced(t)
    th = (PIO4_HI + (th + PIO4_LO)) if big else th  # atan z in [0, pi/4]
    th = ((PIO2_HI - th) + PIO2_LO) if b > a else th  # the angle from the x axis, in [0, pi/2]
    th = ((PI_HI - th) + PI_LO) if math.copysign(1.0, x) < 0.0 else th  # x < 0, or x = -0
    th = math.copysign(th, y)
    return th if (x == x and y == y) else x + y


@leaf
def atan(x):
    """atan x for every float64: atan2(x, 1) (at most 2 ulp from the C library's; +-pi/2 at +-inf)."""
    return atan2(x, 1.0)


@leaf
def asin(x):
    """asin x for |x| <= 1, NaN beyond: atan2(x, sqrt((1 - x)(1 + x))) (both factors exact or within
    half an ulp, so the cosine keeps its relative accuracy up to |x| = 1)."""
    return atan2(x, math.sqrt((1.0 - x) * (1.0 + x)))


@leaf
def tan(x):
    """tan x for |x| <= TRIG_DOMAIN, NaN beyond: sin x / cos x from one reduction (near an odd multiple
    of pi/2 the cosine is the reduced sine, so the ratio keeps its relative accuracy)."""
    r, q = _reduce_pio2(x)
    s = _sin_reduced(r)
    c = _cos_reduced(r)
    v = -c / s if q & 1 else s / c
    v = v if x != 0.0 else x  # tan(-0) = -0
    return v if abs(x) <= TRIG_DOMAIN else math.nan


SPLIT = 134217729.0  # 2^27 + 1: Veltkamp's split of a float64 into two halves of 26 bits


@leaf
def _product_error(a, b, p):
    """a b - p exactly, for p = fl(a b) (Dekker's product, no fused multiply-add)."""
    ca = SPLIT * a
    a_hi = ca - (ca - a)
    a_lo = a - a_hi
    cb = SPLIT * b
    b_hi = cb - (cb - b)
    b_lo = b - b_hi
    return ((a_hi * b_hi - p) + a_hi * b_lo + a_lo * b_hi) + a_lo * b_lo


@leaf
def angle(x):
    """x where |x| <= TRIG_DOMAIN, else x less a whole number of turns, k 2 pi with k = floor(x / 2 pi)
    (within a radian of [0, 2 pi): the quotient rounds, by up to 0.3 rad at 2^52). An angle that grows
    with time (a signal's a t + b, a circle's phase, a yaw ramp) goes through it before ``sin`` and
    ``cos``, so that their straight-line reduction serves every finite angle: k fl(2 pi) comes off
    exactly (its error by Dekker's product, ``x - p`` exact by Sterbenz), then k times 2 pi's next 53
    bits, so that the sine and cosine of the result are within 5e-16 (absolute) of the C library's
    sine and cosine of x for |x| < 2^52 (tests/test_elementary.py); NaN for +-inf and NaN. A branch,
    which a scalar step predicts (its angles are within the domain) and a loop across vehicles turns
    into a select (LLVM if-converts arithmetic); no call."""
    if abs(x) <= TRIG_DOMAIN:
        return x
    if not abs(x) < math.inf:  # +-inf and NaN: NaN, as sin's (floor would make an int of them)
        return math.nan
    k = math.floor(x / TWO_PI_HI)
    p = k * TWO_PI_HI
    return ((x - p) - _product_error(k, TWO_PI_HI, p)) - k * TWO_PI_LO


@leaf
def mod(x, m):
    """Python's ``x % m`` for float64 x and m > 0, to the bit (the C library's fmod is a call): x - k m for
    k = floor(x / m), rounded once, the product k m exact (Dekker) and x - fl(k m) exact (the two are
    within a factor 2, or k m is exact); where x / m rounded up to k, the remainder is -(m - r) and
    exact, and adding m back is exact too. In [0, m] (m where Python's own rounds up to it: -1e-20 % 1);
    NaN for x = +-inf or NaN. For |x / m| < 2^52."""
    k = math.floor(x / m)
    p = k * m
    r = (x - p) - _product_error(k, m, p)
    r = r + m if r < 0.0 else r
    return r + 0.0  # -0 -> +0
