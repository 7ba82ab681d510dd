"""The rotor stage under the plant: allocation, rotor limits and lag, rotor faults, for n rotors.

With ``actuators.model = "rotors"`` the desired wrench (T_n, tau_n) of a controller is
allocated to the n rotor thrusts within [f_min, f_max] (``allocate_wrench``: the closed form
``allocate`` for the quadrotors of (12), the constrained allocator ``allocate_matrix`` for every
other airframe, ``vtolftc.model.airframe``), each rotor follows its
command with a first-order lag, the rotor faults act on each rotor (``rotor_thrusts``), and
the mixer (12) gives the wrench the body receives; the wrench-level faults (8)-(9) act after
that (``vtolftc.model.dynamics.applied_wrench``). With ``model = "ideal"`` (the paper presets) and
rotor faults present, the wrench is split by the exact inverse of (12) with no limits and no
lag, which is Remark 1's reading of (12)-(14).

The two quadrotor layouts evaluated in closed form (``vehicle.layout``), D the distance from the centre to each rotor
(``vehicle.arm``), C the yaw torque per unit thrust (``vehicle.anti_torque``):

* ``"plus"``, the paper's (12): rotors on the body axes,
  tau_x = D (f_4 - f_2), tau_y = D (f_1 - f_3), tau_z = C (f_1 - f_2 + f_3 - f_4);
* ``"x"``, RotorPy's numbering: rotor 1 front left (+x, +y), 2 front right (+x, -y), 3 rear right
  (-x, -y), 4 rear left (-x, +y), spinning +, -, +, -; with d = D / sqrt(2),
  tau_x = d (f_1 - f_2 - f_3 + f_4), tau_y = d (-f_1 - f_2 + f_3 + f_4), tau_z = C (f_1 - f_2 + f_3 - f_4).

        plus:      1 (-x)                 x:    4 (-x,+y)   1 (+x,+y)
             4 (+y)   2 (-y)                        [body, x forward]
                   3 (+x)                       3 (-x,-y)   2 (+x,-y)
"""

from __future__ import annotations

import math

import numpy as np

from .._jit import kernel, leaf
from ..base import records as L

ROTOR_OK = 0
ROTOR_STUCK = 1  # locked at a given thrust from its onset
ROTOR_HOLD = 2  # locked at the thrust it had at its onset (lock-in-place)
ROTOR_LOST = 3  # produces nothing from its onset
ROTOR_MODES = {"ok": ROTOR_OK, "stuck": ROTOR_STUCK, "hold": ROTOR_HOLD, "lost": ROTOR_LOST}


LAYOUT_PLUS = 0
LAYOUT_X = 1
LAYOUT_MATRIX = 2  # any other airframe: the effectiveness matrix veh[VEH_B] (vtolftc.model.airframe)
LAYOUTS = {"plus": LAYOUT_PLUS, "x": LAYOUT_X}
INV_SQRT2 = 0.7071067811865476
MR = L.MAX_ROTORS


@leaf
def mix(f, arm, anti, out, xl):
    """(12), or its "x" form with ``xl`` true: rotor thrusts f (4,) to [T, tau_x, tau_y, tau_z] into ``out``."""
    out[0] = f[0] + f[1] + f[2] + f[3]
    if xl:
        d = arm * INV_SQRT2
        out[1] = d * (f[0] - f[1] - f[2] + f[3])
        out[2] = d * (-f[0] - f[1] + f[2] + f[3])
    else:
        out[1] = arm * (f[3] - f[1])
        out[2] = arm * (f[0] - f[2])
    out[3] = anti * (f[0] - f[1] + f[2] - f[3])


@leaf
def _patterns(tau, arm, anti, xl):
    """The rotor patterns of the inverse of the mixer: roll/pitch f_rp(tau_x, tau_y) and yaw f_y(tau_z)."""
    bz = 0.25 * tau[2] / anti
    if xl:
        d = arm * INV_SQRT2
        bx = 0.25 * tau[0] / d
        by = 0.25 * tau[1] / d
        return (bx - by, -bx - by, -bx + by, bx + by), (bz, -bz, bz, -bz)
    bx = 0.5 * tau[0] / arm
    by = 0.5 * tau[1] / arm
    return (by, -bx, -by, bx), (bz, -bz, bz, -bz)


@leaf
def unmix(thrust, tau, arm, anti, out, xl):
    """Inverse of the mixer: the rotor thrusts (4,) that produce T and tau exactly, no limits."""
    rp, y = _patterns(tau, arm, anti, xl)
    for j in range(4):
        out[j] = 0.25 * thrust + rp[j] + y[j]


@leaf
def _yaw_room(f, rp, y, s_rp, f_min, f_max):
    """The interval of s_y in [0, 1] with f + s_rp rp + s_y y inside [f_min, f_max] (lo > hi: none)."""
    lo = 0.0
    hi = 1.0
    for j in range(4):
        v = f[j] + s_rp * rp[j]
        if y[j] > 0.0:
            lo = max(lo, (f_min - v) / y[j])
            hi = min(hi, (f_max - v) / y[j])
        elif y[j] < 0.0:
            lo = max(lo, (f_max - v) / y[j])
            hi = min(hi, (f_min - v) / y[j])
        elif v < f_min or v > f_max:
            return 1.0, 0.0
    return lo, hi


@leaf
def allocate(thrust, tau, arm, anti, f_min, f_max, f, unallocated, work, xl):
    """Rotor thrusts ``f`` (4,) for the wrench (T, tau) within [f_min, f_max], by priority.

    Thrust first, then roll and pitch, then yaw, as flight stacks do. With the rotor patterns
    of the inverse of (12), f = T/4 + s_rp f_rp(tau_x, tau_y) + s_y f_y(tau_z):

    1. T is clipped to [4 f_min, 4 f_max] and shared equally;
    2. s_rp in [0, 1] is the largest for which some s_y in [0, 1] fits: roll and pitch are
       scaled as one (the direction of the tilting torque is kept), and yaw may help them fit;
    3. s_y is then the largest that fits.

    A wrench that fits is reproduced exactly (s_rp = s_y = 1). ``unallocated`` (4,) receives the
    desired minus the produced [T, tau_x, tau_y, tau_z]; ``work`` is (4,) scratch; ``xl``: the "x"
    layout. Returns True if anything was cut.
    """
    t_alloc = min(max(thrust, 4.0 * f_min), 4.0 * f_max)
    rp, y = _patterns(tau, arm, anti, xl)
    for j in range(4):
        f[j] = 0.25 * t_alloc
    lo, hi = _yaw_room(f, rp, y, 1.0, f_min, f_max)
    s_rp = 1.0
    if lo > hi:  # roll/pitch do not fit whole: bisect on the largest s_rp that does (s_rp = 0 fits)
        a, b = 0.0, 1.0
        for _ in range(60):
            mid = 0.5 * (a + b)
            lo_m, hi_m = _yaw_room(f, rp, y, mid, f_min, f_max)
            if lo_m <= hi_m:
                a = mid
            else:
                b = mid
        s_rp = a
        lo, hi = _yaw_room(f, rp, y, s_rp, f_min, f_max)
    s_y = max(hi, 0.0)
    for j in range(4):
        f[j] = min(max(f[j] + s_rp * rp[j] + s_y * y[j], f_min), f_max)  # the clip is rounding only
    mix(f, arm, anti, work, xl)
    unallocated[0] = thrust - work[0]
    for i in range(3):
        unallocated[1 + i] = tau[i] - work[1 + i]
    return t_alloc != thrust or s_rp < 1.0 or s_y < 1.0


@leaf
def lag_decay(cmd, thrust, decay_up, decay_down):
    """The lag factor a rotor follows its held command ``cmd`` with from ``thrust``: ``decay_up``
    (the spin-up time constant's) where the command is at or above the thrust, else ``decay_down``."""
    return decay_up if cmd >= thrust else decay_down


@leaf
def rotor_thrusts(f_cmd, f_act, decay_up, decay_down, t, sig, rf, held, veh, out):
    """The thrust each of the n rotors produces at time ``t``, into ``out``.

    The rotor follows its held command with a first-order lag: ``out = f_cmd + (f_act -
    f_cmd) decay``, where ``f_act`` is its thrust at the start of the step and ``decay`` =
    exp(-(t - t_step) / time_constant) (0 without lag), which is exact for a held command:
    ``decay_up`` with the spin-up time constant where the command is above the thrust, ``decay_down``
    with the spin-down one where it is below (the lagged thrust moves monotonically towards the
    command within a step, so the direction holds the whole step).
    Then its fault, from its onset ``rf[RF_ONSET + j]`` on: ``stuck`` at ``rf[RF_VALUE + j]``,
    ``hold`` at ``held[j]`` (the thrust it had at the onset, once captured), ``lost`` at 0;
    else loss of efficiency and bias (13)-(14), f_j = (1 - eps_j) f_j + f_j,d. With rotor limits
    on, the result is clipped to [f_min, f_max]: no rotor produces more than it can.
    """
    f_lo, f_hi = -np.inf, np.inf  # read once, not at each rotor: the stores into ``out`` could alias ``veh``
    if veh[L.VEH_ROTOR_LIMITS] != 0.0:
        f_lo, f_hi = veh[L.VEH_F_MIN], veh[L.VEH_F_MAX]
    if veh[L.VEH_N_ROTORS] == 4.0:  # a quadrotor: a constant trip count, unrolled without a test per rotor
        for j in range(4):
            out[j] = _rotor_thrust(j, f_cmd, f_act, decay_up, decay_down, t, sig, rf, held, f_lo, f_hi)
    else:
        n = int(veh[L.VEH_N_ROTORS])
        for j in range(MR):  # a fixed trip count (the compiler unrolls it), the vehicle's n rotors
            if j < n:
                out[j] = _rotor_thrust(j, f_cmd, f_act, decay_up, decay_down, t, sig, rf, held, f_lo, f_hi)


@leaf
def _rotor_thrust(j, f_cmd, f_act, decay_up, decay_down, t, sig, rf, held, f_lo, f_hi):
    """Rotor j's thrust of ``rotor_thrusts``, clipped to [f_lo, f_hi] (+-inf without rotor limits)."""
    f = f_cmd[j] + (f_act[j] - f_cmd[j]) * lag_decay(f_cmd[j], f_act[j], decay_up, decay_down)
    mode = int(rf[L.RF_MODE + j])
    if mode != ROTOR_OK and t >= rf[L.RF_ONSET + j]:
        if mode == ROTOR_STUCK:
            f = rf[L.RF_VALUE + j]
        elif mode == ROTOR_LOST:
            f = 0.0
        elif held[j] == held[j]:  # ROTOR_HOLD, captured (not NaN)
            f = held[j]
    else:
        f = (1.0 - sig[L.CH_ROTOR_EPS + j]) * f + sig[L.CH_ROTOR_BIAS + j]
    return min(max(f, f_lo), f_hi)


# ---- any airframe: the effectiveness matrix ------------------------------------------------------


@kernel
def mix_matrix(f, veh, out):
    """B f: the n rotor thrusts ``f`` to [T, tau_x, tau_y, tau_z] into ``out``, B = veh[VEH_B]."""
    n = int(veh[L.VEH_N_ROTORS])
    for i in range(4):
        acc = 0.0
        for j in range(n):
            acc += veh[L.VEH_B + i * MR + j] * f[j]
        out[i] = acc


@leaf
def lateral_push(f, veh):
    """The body-x/y force [N] of tilted rotors at the thrusts ``f``: sum_j f_j (n_j,x, n_j,y), from
    ``veh[VEH_LATERAL]`` (vtolftc.model.airframe: it cancels only where the thrusts match the tilts)."""
    n = int(veh[L.VEH_N_ROTORS])
    fx = 0.0
    fy = 0.0
    for j in range(n):
        fx += veh[L.VEH_LATERAL + j] * f[j]
        fy += veh[L.VEH_LATERAL + MR + j] * f[j]
    return fx, fy


@leaf
def mix_vehicle(f, veh, out):
    """The vehicle's mixer: (12) in closed form for the quadrotors of ``mix``, else ``mix_matrix``."""
    if veh[L.VEH_LAYOUT] == LAYOUT_MATRIX:  # compared as floats: no conversion on the quadrotor's path
        mix_matrix(f, veh, out)
    else:
        mix(f, veh[L.VEH_ARM], veh[L.VEH_ANTI_TORQUE], out, veh[L.VEH_LAYOUT] != LAYOUT_PLUS)


# tolerances of the allocator's arithmetic in float64; the float32 C build uses its own (vtolftc.flight.csource.SINGLE)
CHOLESKY_TOL = 1e-13  # a pivot below this share of its diagonal is zero: B_F has rank < 4
MULTIPLIER_TOL = 1e-12  # a bound's multiplier above -this counts as nonnegative (the active set is optimal)
TINY = 1e-300  # a floor that only keeps a quotient finite


@kernel
def _cholesky(a, off, k):
    """In place, the lower Cholesky factor of the k x k matrix at ``a[off:]`` (row-major); False if it
    is not positive definite to working precision."""
    for j in range(k):
        s = a[off + j * k + j]
        for m in range(j):
            s -= a[off + j * k + m] * a[off + j * k + m]
        if not s > CHOLESKY_TOL * (1.0 + abs(a[off + j * k + j])):
            return False
        d = math.sqrt(s)
        a[off + j * k + j] = d
        for i in range(j + 1, k):
            s = a[off + i * k + j]
            for m in range(j):
                s -= a[off + i * k + m] * a[off + j * k + m]
            a[off + i * k + j] = s / d
    return True


@kernel
def _cholesky_solve(a, off, k, b, boff):
    """x of L L^T x = b, L the factor ``_cholesky`` left at ``a[off:]``; b at ``b[boff:boff + k]`` is overwritten."""
    for i in range(k):
        s = b[boff + i]
        for m in range(i):
            s -= a[off + i * k + m] * b[boff + m]
        b[boff + i] = s / a[off + i * k + i]
    for i in range(k - 1, -1, -1):
        s = b[boff + i]
        for m in range(i + 1, k):
            s -= a[off + m * k + i] * b[boff + m]
        b[boff + i] = s / a[off + i * k + i]


# the allocator's scratch ``work`` (ALLOC_WORK,): its regions
_W_MIX = 0  # 4: a mixed wrench
_W_G = 4  # 16: B_F B_F^T and its factor
_W_Y = 20  # 4
_W_V = 24  # 4: the wrench the free rotors must make
_W_STATE = 28  # MR: 0 free, -1 at f_min, +1 at f_max, 2 out of the allocation
_W_UD = 28 + MR  # MR: the preferred thrusts
_W_M = 28 + 2 * MR  # MR^2: the normal matrix of the weighted problem
_W_L = 28 + 2 * MR + MR * MR  # MR^2: its free block's factor
_W_R = 28 + 2 * MR + 2 * MR * MR  # MR: the step's right-hand side
_W_IDX = 28 + 3 * MR + 2 * MR * MR  # MR: the free rotors' indices
_W_Q = 28 + 4 * MR + 2 * MR * MR  # MR: B^T W^2 v + eps u_d
_W_KEEP = 28 + 5 * MR + 2 * MR * MR  # MR: a solution kept while another is tried
_W_FIX = 28 + 6 * MR + 2 * MR * MR  # MR: the thrusts of the rotors out of the allocation (NaN: in it)
ALLOC_WORK = 28 + 7 * MR + 2 * MR * MR
ALLOC_EPS = 1e-6  # weight of the preferred thrusts (per f_max^2) against the weighted wrench error
_ALLOC_ITER = 64  # active-set iterations at most (each frees or fixes one rotor; a handful in practice)


@kernel
def _min_norm(veh, n, v, work, f, toward):
    """The free rotors' (state 0) thrusts nearest their own ``f`` (``toward``) or nearest 0 that make,
    with the rotors at a limit (state +-1), the wrench ``v`` (4,) exactly: f_F = u_F + B_F^T (B_F
    B_F^T)^-1 (v - B_L f_L - B_F u_F), u_F = f_F or 0, into ``f``; False where B_F has rank < 4."""
    for a in range(4):
        for b in range(4):
            acc = 0.0
            for j in range(n):
                if work[_W_STATE + j] == 0.0:
                    acc += veh[L.VEH_B + a * MR + j] * veh[L.VEH_B + b * MR + j]
            work[_W_G + 4 * a + b] = acc
    if not _cholesky(work, _W_G, 4):
        return False
    for a in range(4):  # what the free rotors must add: v less the rotors at a limit (and, moving, their own)
        acc = v[a]
        for j in range(n):
            st = work[_W_STATE + j]
            if st == 1.0 or st == -1.0 or (st == 0.0 and toward):
                acc -= veh[L.VEH_B + a * MR + j] * f[j]
        work[_W_Y + a] = acc
    _cholesky_solve(work, _W_G, 4, work, _W_Y)
    for j in range(n):
        if work[_W_STATE + j] == 0.0:
            acc = f[j] if toward else 0.0
            for a in range(4):
                acc += veh[L.VEH_B + a * MR + j] * work[_W_Y + a]
            f[j] = acc
    return True


@kernel
def _within(work, n, f, f_min, f_max):
    for j in range(n):
        if work[_W_STATE + j] == 0.0 and (f[j] < f_min or f[j] > f_max):
            return False
    return True


@kernel
def _weighted_active_set(veh, n, v, f_min, f_max, f, work):
    """min norm(W (B f - v))^2 + eps norm((f - u_d) / f_max)^2 over f_min <= f <= f_max, by the primal active-set
    method (Haerkegaard 2002's WLS): the rotors out of the allocation (state 2) stay where they are."""
    eps = ALLOC_EPS / (f_max * f_max)
    for j in range(n):  # the normal matrix and B^T W^2 v + eps u_d
        if work[_W_STATE + j] == 2.0:
            continue
        q = eps * work[_W_UD + j]
        for a in range(4):
            c = veh[L.VEH_ALLOC_W + a] / veh[L.VEH_ALLOC_S + a]
            q += c * c * veh[L.VEH_B + a * MR + j] * v[a]
        work[_W_Q + j] = q
        for m in range(n):
            acc = eps if m == j else 0.0
            for a in range(4):
                c = veh[L.VEH_ALLOC_W + a] / veh[L.VEH_ALLOC_S + a]
                acc += c * c * veh[L.VEH_B + a * MR + j] * veh[L.VEH_B + a * MR + m]
            work[_W_M + j * MR + m] = acc
    for j in range(n):  # start: the preferred thrusts, clipped
        if work[_W_STATE + j] == 2.0:
            continue
        u = work[_W_UD + j]
        work[_W_STATE + j] = -1.0 if u <= f_min else (1.0 if u >= f_max else 0.0)
        f[j] = min(max(u, f_min), f_max)
    for _ in range(_ALLOC_ITER):
        k = 0
        for j in range(n):
            if work[_W_STATE + j] == 0.0:
                work[_W_IDX + k] = j
                k += 1
        for a in range(k):  # the free block and the negative gradient there
            ja = int(work[_W_IDX + a])
            r = work[_W_Q + ja]
            for m in range(n):
                if work[_W_STATE + m] != 2.0:
                    r -= work[_W_M + ja * MR + m] * f[m]
            work[_W_R + a] = r
            for b in range(k):
                work[_W_L + a * k + b] = work[_W_M + ja * MR + int(work[_W_IDX + b])]
        if k > 0:
            _cholesky(work, _W_L, k)  # positive definite: eps > 0
            _cholesky_solve(work, _W_L, k, work, _W_R)
        alpha = 1.0
        block = -1
        for a in range(k):
            ja = int(work[_W_IDX + a])
            p = work[_W_R + a]
            if f[ja] + p < f_min and p < 0.0:
                s = (f_min - f[ja]) / p
                if s < alpha:
                    alpha, block = s, a
            elif f[ja] + p > f_max and p > 0.0:
                s = (f_max - f[ja]) / p
                if s < alpha:
                    alpha, block = s, a
        for a in range(k):
            ja = int(work[_W_IDX + a])
            f[ja] += alpha * work[_W_R + a]
        if block >= 0:
            jb = int(work[_W_IDX + block])
            up = work[_W_R + block] > 0.0
            f[jb] = f_max if up else f_min
            work[_W_STATE + jb] = 1.0 if up else -1.0
            continue
        worst = -1  # a full step: optimal unless a bound's multiplier has the wrong sign
        lam_min = -MULTIPLIER_TOL
        for j in range(n):
            st = work[_W_STATE + j]
            if st == 0.0 or st == 2.0:
                continue
            g = -work[_W_Q + j]
            for m in range(n):
                if work[_W_STATE + m] != 2.0:
                    g += work[_W_M + j * MR + m] * f[m]
            lam = g if st < 0.0 else -g
            if lam < lam_min:
                lam_min, worst = lam, j
        if worst < 0:
            return
        work[_W_STATE + worst] = 0.0


MAKES_TOL = 1e-9  # a wrench component is made when its error is below this share of its scale (VEH_ALLOC_S)


@kernel
def _makes(veh, n, v, f, work):
    """Whether the free rotors' thrusts ``f`` make the wrench ``v`` (what they must add) within MAKES_TOL."""
    for a in range(4):
        acc = -v[a]
        for j in range(n):
            if work[_W_STATE + j] != 2.0:
                acc += veh[L.VEH_B + a * MR + j] * f[j]
        if abs(acc) > MAKES_TOL * veh[L.VEH_ALLOC_S + a]:
            return False
    return True


@kernel
def allocate_matrix(thrust, tau, veh, fixed, f_min, f_max, f, unallocated, work):
    """The n rotor thrusts ``f`` for the wrench (T, tau) within [f_min, f_max], for any effectiveness B.

    ``fixed[j]`` is NaN for a rotor the allocator may command, or the thrust rotor j is known to make
    (a rotor taken out of the allocation: 0 when lost). Thrust first, then roll and pitch, yaw last:

    1. T is clipped to what the free rotors can make (their thrust column sums times f_min, f_max);
    2. the least-norm thrusts f = B_F^+ v (v the wrench less the fixed rotors') are taken as they are
       when they lie within the limits: the wrench exactly, thrusts shared evenly;
    3. else the weighted least squares min norm(W (B f - v))^2 + eps norm((f - f_pn) / f_max)^2 within the
       limits is solved by the active-set method (Haerkegaard, "Efficient active set algorithms for
       solving constrained least squares problems in aircraft control allocation", CDC 2002), W =
       diag(VEH_ALLOC_W / VEH_ALLOC_S): the weights set the priority (yaw's weight the smallest), the
       redundancy of n > 4 rotors is used to keep the wrench whole;
    4. from there, the free rotors are moved to make the wrench exactly when they can within the
       limits (the wrench fits): then nothing was cut. With fewer free rotors than the wrench has
       components (a quadrotor's three), the wrench fits when the weighted solution makes it (a law that
       asks for the yaw the three rotors make of the rest: ``vtolftc.control.ftc``).

    ``unallocated`` (4,) receives the desired minus the produced [T, tau]; ``work`` (ALLOC_WORK,) is
    scratch. Returns True if anything was cut.
    """
    n = int(veh[L.VEH_N_ROTORS])
    v = work[_W_V : _W_V + 4]
    v[0] = thrust
    for i in range(3):
        v[1 + i] = tau[i]
    t_lo = 0.0
    t_hi = 0.0
    for j in range(n):
        if fixed[j] == fixed[j]:  # out of the allocation
            work[_W_STATE + j] = 2.0
            f[j] = fixed[j]
            for a in range(4):
                v[a] -= veh[L.VEH_B + a * MR + j] * fixed[j]
        else:
            work[_W_STATE + j] = 0.0
            t_lo += veh[L.VEH_B + j] * f_min
            t_hi += veh[L.VEH_B + j] * f_max
    t_clip = min(max(v[0], t_lo), t_hi)
    cut = t_clip != v[0]
    v[0] = t_clip
    exact = _min_norm(veh, n, v, work, f, False)
    if not (exact and _within(work, n, f, f_min, f_max)):
        for j in range(n):  # preferred: the least-norm thrusts, or an even share where B_F has rank < 4
            if work[_W_STATE + j] != 2.0:
                work[_W_UD + j] = f[j] if exact else v[0] / max(t_hi / f_max, TINY)
        _weighted_active_set(veh, n, v, f_min, f_max, f, work)
        for j in range(n):
            work[_W_KEEP + j] = f[j]
            if work[_W_STATE + j] != 2.0:
                work[_W_STATE + j] = 0.0 if f_min < f[j] < f_max else work[_W_STATE + j]
        exact = _min_norm(veh, n, v, work, f, True) and _within(work, n, f, f_min, f_max)
        if not exact:
            for j in range(n):
                f[j] = work[_W_KEEP + j]
            exact = _makes(veh, n, v, f, work)  # fewer free rotors than the wrench has components, v in their range
        cut = cut or not exact
    for j in range(n):
        if work[_W_STATE + j] != 2.0:
            f[j] = min(max(f[j], f_min), f_max)  # the clip is rounding only
    mix_matrix(f, veh, work)
    unallocated[0] = thrust - work[0]
    for i in range(3):
        unallocated[1 + i] = tau[i] - work[1 + i]
    return cut


@kernel
def unmix_matrix(thrust, tau, veh, out, work):
    """The least-norm rotor thrusts (n,) that make T and tau exactly, no limits (B^+ [T, tau])."""
    n = int(veh[L.VEH_N_ROTORS])
    v = work[_W_V : _W_V + 4]
    v[0] = thrust
    for i in range(3):
        v[1 + i] = tau[i]
    for j in range(n):
        work[_W_STATE + j] = 0.0
    _min_norm(veh, n, v, work, out, False)


@kernel
def isolated(t, rf, held, f_act, n, fixed):
    """``fixed`` (n,): NaN for a rotor in the allocation, else the thrust it makes now; a rotor leaves
    the allocation at its fault's onset when it is lost (0), stuck (its value) or held (the thrust
    it had, ``held``, or ``f_act`` until captured). The oracle of ``actuators.isolate``: the fault
    and its onset as the scenario states them. Returns whether any rotor left."""
    any_out = False
    for j in range(n):
        mode = int(rf[L.RF_MODE + j])
        fixed[j] = np.nan
        if mode != ROTOR_OK and t >= rf[L.RF_ONSET + j]:
            any_out = True
            if mode == ROTOR_LOST:
                fixed[j] = 0.0
            elif mode == ROTOR_STUCK:
                fixed[j] = rf[L.RF_VALUE + j]
            else:
                fixed[j] = held[j] if held[j] == held[j] else f_act[j]
    return any_out


@kernel
def any_isolated(t, rf, n):
    """Whether ``isolated`` takes any of the n rotors out of the allocation at time ``t``."""
    for j in range(n):
        if int(rf[L.RF_MODE + j]) != ROTOR_OK and t >= rf[L.RF_ONSET + j]:
            return True
    return False


@kernel
def mark_out(t, rf, n, veh):
    """``veh[VEH_OUT + j]`` = 1 for each of the n rotors out of the allocation at ``t`` by the fault record
    ``rf`` (the scenario's, an oracle, or the detector's verdicts), 0 for the others: what a law that flies
    on after a rotor is lost reads (``vtolftc.control.ftc``)."""
    for j in range(n):
        veh[L.VEH_OUT + j] = 1.0 if int(rf[L.RF_MODE + j]) != ROTOR_OK and t >= rf[L.RF_ONSET + j] else 0.0


@kernel
def _allocate_any(thrust, tau, veh, t, rf, held, f_act, f, unallocated, work):
    """``allocate_matrix`` with the rotors ``isolated`` takes out (where ``actuators.isolate`` is on)."""
    n = int(veh[L.VEH_N_ROTORS])
    fixed = work[_W_FIX : _W_FIX + MR]
    if veh[L.VEH_ISOLATE] != 0.0:
        isolated(t, rf, held, f_act, n, fixed)
    else:
        for j in range(n):
            fixed[j] = np.nan
    return allocate_matrix(thrust, tau, veh, fixed, veh[L.VEH_F_MIN], veh[L.VEH_F_MAX], f, unallocated, work)


@leaf
def allocate_wrench(thrust, tau, veh, t, rf, held, f_act, f, unallocated, work):
    """The rotor stage's allocation: the quadrotors of (12) in closed form (``allocate``, inlined) while
    every rotor is in the allocation, else ``allocate_matrix`` (any airframe; a rotor out, ``isolated``),
    one call of the compiled ``_allocate_any``, so that the loops that inline this stay small to
    compile and a quadrotor's step is the closed form's, as before any other airframe existed."""
    if veh[L.VEH_LAYOUT] != LAYOUT_MATRIX and (veh[L.VEH_ISOLATE] == 0.0 or not any_isolated(t, rf, int(veh[L.VEH_N_ROTORS]))):
        return allocate(thrust, tau, veh[L.VEH_ARM], veh[L.VEH_ANTI_TORQUE], veh[L.VEH_F_MIN], veh[L.VEH_F_MAX], f,
                        unallocated, work, veh[L.VEH_LAYOUT] != LAYOUT_PLUS)  # fmt: skip
    return _allocate_any(thrust, tau, veh, t, rf, held, f_act, f, unallocated, work)
