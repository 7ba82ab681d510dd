"""The quadrotor actuator stage under the plant: allocation, rotor limits and lag, rotor faults.

With ``actuators.model = "rotors"`` the desired wrench (T_n, tau_n) of a controller is
allocated to four rotor thrusts within [f_min, f_max] (``allocate``), each rotor follows its
command with a first-order lag, the rotor faults act on each rotor (``rotor_thrusts``), and
the mixer (12) gives the wrench the body receives; the wrench-level faults (8)-(9) act after
that (``vtolftc.model.dynamics.applied_wrench``). With ``model = "ideal"`` (the paper presets) and
rotor faults present, the wrench is split by the exact inverse of (12) with no limits and no
lag, which is Remark 1's reading of (12)-(14).

Two rotor layouts (``vehicle.layout``), D the distance from the centre to each rotor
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

from .._jit import leaf
from ..base import records as L

ROTOR_OK = 0
ROTOR_STUCK = 1  # locked at a given thrust from its onset
ROTOR_HOLD = 2  # locked at the thrust it had at its onset (lock-in-place)
ROTOR_LOST = 3  # produces nothing from its onset
ROTOR_MODES = {"ok": ROTOR_OK, "stuck": ROTOR_STUCK, "hold": ROTOR_HOLD, "lost": ROTOR_LOST}


LAYOUT_PLUS = 0
LAYOUT_X = 1
LAYOUTS = {"plus": LAYOUT_PLUS, "x": LAYOUT_X}
INV_SQRT2 = 0.7071067811865476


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
def rotor_thrusts(f_cmd, f_act, decay, t, sig, rf, held, veh, out):
    """The thrust each rotor produces at time ``t`` (4,), into ``out``.

    The rotor follows its held command with a first-order lag: ``out = f_cmd + (f_act -
    f_cmd) decay``, where ``f_act`` is its thrust at the start of the step and ``decay`` =
    exp(-(t - t_step) / time_constant) (0 without lag), which is exact for a held command.
    Then its fault, from its onset ``rf[RF_ONSET + j]`` on: ``stuck`` at ``rf[RF_VALUE + j]``,
    ``hold`` at ``held[j]`` (the thrust it had at the onset, once captured), ``lost`` at 0;
    else loss of efficiency and bias (13)-(14), f_j = (1 - eps_j) f_j + f_j,d. With rotor limits
    on, the result is clipped to [f_min, f_max]: no rotor produces more than it can.
    """
    limits = veh[L.VEH_ROTOR_LIMITS] != 0.0
    f_min = veh[L.VEH_F_MIN]
    f_max = veh[L.VEH_F_MAX]
    for j in range(4):
        f = f_cmd[j] + (f_act[j] - f_cmd[j]) * decay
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
        if limits:
            f = min(max(f, f_min), f_max)
        out[j] = f
