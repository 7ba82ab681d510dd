"""``ftc``: the law for every fault this project knows, partial or a rotor lost.

One controller, three parts, switched by what the vehicle knows of its rotors (``veh[VEH_OUT]``, written
by the loop from the detector of ``[fdi]``, which is on for this law unless ``fdi.model = "off"``):

1. **Partial faults, all rotors in the allocation: the L1-augmented SE(3) law** (``vtolftc.control.l1``,
   its keys ``se3_*`` and ``l1_*``). Measured on ``random-faults`` (1,000 runs of loss of efficiency and
   bias) it recovers more runs than every other law of the registry, the paper's included (797 against
   rftc's 626), so it is the part that carries partial faults; a rotor loss below ``fdi.loss_threshold``
   of its thrust stays with it. Not on every fault class: on ``loe-map`` (wrench-level loss of
   efficiency up to 0.95 in the torque) the paper's law recovers 380 of 400 points and this part 240
   (docs/rotor-loss.md).
2. **A quadrotor that lost one rotor: relaxed hover** (Mueller and D'Andrea, ICRA 2014 and IJRR 2016;
   ``vtolftc.control.relaxed_hover`` computes, at packing, each rotor's equilibrium (RH1)-(RH2): the spin
   omega_bar about a body-fixed primary axis n_bar and the three thrusts). The vehicle gives up yaw and
   spins; the position loop's force F_des (PD with its own, softer gains ``ftc_kp_pos``/``ftc_kd_pos``,
   an integral term, the circle the centre of mass runs at the spin's frequency taken out: ``_circle``)
   sets the earth direction the primary axis is to point along, n_des = F_des / |F_des|:

       n      = R^T n_des                                 n_des seen from the body
       n_x,y' = -k_n (n - n_bar)_x,y                      the reduced attitude (Sun et al., RA-L 2018)
       omega_d: the body rates that make it, spin as it is; tau_x,y from (7) with a rate loop k_w
       T      = |F_des| / n_z                             the thrust's component along n_des is |F_des|
       f_R    = M^-1 [T, tau_x, tau_y],  tau_z = B_z,R f_R  yaw is what the three rotors make

   (``primary_axis_torque``). With the axis held the spin settles by itself at omega_bar (the equilibrium
   is stable in yaw: ``relaxed_hover.spin_rate``). The wrench (T, tau) goes to the rotor stage, whose
   allocator has taken the lost rotor out: it reproduces f_R while it fits the rotors' limits, and cuts
   by its priority where it does not. The switch is made once, at the control step after the detection,
   bumpless: that step sends the L1 law's last thrust and roll and pitch torque, and the difference decays
   over the rotors' time constant (``_bumpless``); the position loop's integral starts at zero.
3. **A quadrotor that lost two opposite rotors: relaxed hover on two** (Mueller and D'Andrea, ICRA 2014;
   the case Sun, Wang, Chu and de Visser fly in a wind tunnel, T-RO 2021), where the airframe has one
   (``relaxed_hover.pair_equilibrium``: the two rotors left spin the same way, and only the body's yaw drag
   balances their yaw torque, so it needs a yaw drag that sets a spin within ``ftc_spin_max``). The
   position loop is part 2's; the two rotors make one roll and pitch torque only, u along the body
   direction c across their line, and the gyroscopic coupling of the spin carries it to the other axis.
   u is linear state feedback about the hover (LQR on the linearisation with the rotors' lag,
   ``relaxed_hover.pair_law``, Bryson's scales ``ftc_pair_lqr``), the rotors' thrusts in its state
   estimated from the law's own commands through the rotors' lag (``CS_FTC_FEST``):

       u   = u_bar - K (z - z_bar),  z = (omega, n_x, n_y, f_a, f_b)     (``pair_torque``)
       f_R = M_2^-1 [T, u],  tau = B_tau,R f_R                           yaw is what the two make

4. **Six or more rotors: reallocation.** The allocator takes the detected rotor out (``actuators.isolate``)
   and the L1-augmented SE(3) law flies on, yaw kept where the airframe allows it (``vtolftc check``).
5. **Six or more rotors, one lost, where yaw cannot be held without it: yaw given up.** The standard
   PNPNPN hexacopter after any single loss: the rotors left just make the hover, with no yaw torque of
   one sign to spare (ACAI 0, Du et al. 2015). Which losses these are is decided at packing
   (``yaw_lost_without``: the least and the most yaw torque the rotors left make at hover, two linear
   programs a rotor). After such a loss the L1-augmented SE(3) law flies on with the heading the vehicle
   has as its yaw reference and no yaw rate (``_yaw_free``). So its attitude error is the thrust
   direction's alone, and its yaw torque only damps the yaw rate. Kept on the scenario's yaw, the
   geometric attitude error mixes a large yaw error into roll and pitch, and the vehicle leaves its
   position (docs/multirotors.md measures both).

Any other loss on a quadrotor (two neighbouring rotors, three, or a pair whose airframe has no relaxed
hover) is not flown: the law stays in its first part, and the run ends as any other law's would.
"""

from __future__ import annotations

import functools
import math

import numpy as np

from .._jit import kernel
from ..base import elementary
from ..base import records as L
from ..base.records import Record
from ..base.schema import key
from ..model import airframe
from . import l1, relaxed_hover
from .common import rotor_lag
from .l1 import l1_step
from .law import Law
from .se3 import geometric_outer_loop

# each rotor's relaxed hover, a block of the parameters
RH_VALID = 0  # 1: the airframe has a relaxed hover without this rotor
RH_W = 1  # omega_bar (3) [rad/s]
RH_N = 4  # n_bar (3), n_z > 0
RH_H = 7  # the rotors' angular momentum at f_bar (3) [N m s]
RH_MINV = 10  # M^-1 (3 x 3), row-major: [T, tau_x, tau_y] -> the three remaining rotors
RH_BZ = 19  # the yaw row of B on the three remaining rotors (3)
RH_SIZE = 22
# each opposite pair's relaxed hover (two rotors lost), a block with RH_W and RH_N where a rotor's has them
RP_VALID = 0  # 1: the airframe has a relaxed hover without this pair and the LQR holds it
RP_W = RH_W  # omega_bar (3) [rad/s]
RP_N = RH_N  # n_bar (3)
RP_KEEP = 7  # the two rotors left (2), 0-based
RP_LOST = 9  # the two lost (2), 0-based
RP_C = 11  # c (2): the body direction of the only roll and pitch torque they make
RP_MINV = 13  # (2 x 2), row-major: [T, u] -> their thrusts
RP_U0 = 17  # u_bar [N m]
RP_ZBAR = 18  # z_bar (7): omega_bar, n_bar_x,y, their thrusts [N]
RP_K = 25  # the LQR gain K (7); its last two 0 where the rotors do not lag
RP_SIZE = 32
MAX_PAIRS = 2  # a quadrotor's

PARAMS = Record(l1.PARAMS.size)  # the L1-augmented SE(3) law's, then relaxed hover's
C_FTC_KP = PARAMS.field(3)  # relaxed hover's position gain [1/s^2]
C_FTC_KD = PARAMS.field(3)  # its velocity gain [1/s]
C_FTC_KI = PARAMS.field(1)  # its position integral gain [1/s^3]
C_FTC_IMAX = PARAMS.field(1)  # the integral term's bound [m/s^2]
C_FTC_TILT = PARAMS.field(1)  # tan of the primary axis' largest tilt from the vertical
C_FTC_K_AXIS = PARAMS.field(1)  # k_n: the primary axis' rate [1/s]
C_FTC_K_RATE = PARAMS.field(1)  # k_w: the body rates' [1/s]
C_FTC_BUMP_DECAY = PARAMS.field(1)  # exp(-h / the rotors' time constant): the switch's step decays so
C_FTC_RH = PARAMS.field(4 * RH_SIZE)  # one block per rotor that may be lost (quadrotors)
C_FTC_PAIR = PARAMS.field(MAX_PAIRS * RP_SIZE)  # one block per opposite pair that may be lost (quadrotors)
C_FTC_YAW_FREE = PARAMS.field(L.MAX_ROTORS)  # 1: without this rotor yaw cannot be held (more than four rotors)
STATE = Record(l1.STATE.size)
CS_FTC_MODE = STATE.field(1)  # 0: all rotors (L1 SE(3)); 1 + j: relaxed hover without rotor j; 5 + p: without pair
# p; MODE_YAW_FREE: more than four rotors, yaw given up
CS_FTC_INT = STATE.field(3)  # the integral of the position error [m s]
CS_FTC_T = STATE.field(1)  # the collective thrust of the last step [N]
CS_FTC_SEED = STATE.field(1)  # 1 at the switch: the command's step is to be taken up
CS_FTC_TAU_PREV = STATE.field(2)  # the L1 law's last roll and pitch torque [N m]
CS_FTC_BUMP = STATE.field(3)  # what is left of the step at the switch: thrust [N], roll and pitch torque [N m]
CS_FTC_FEST = STATE.field(2)  # two rotors left: their thrusts [N], the commands through the rotors' lag
CS_FTC_REF = STATE.field(L.N_REFOUT)  # yaw given up: the reference the L1 law is given (the heading it has)
MODE_PAIR = 5  # CS_FTC_MODE of the first pair
MODE_YAW_FREE = MODE_PAIR + MAX_PAIRS  # more than four rotors, one lost, yaw given up


@kernel
def primary_axis_torque(w0, w1, w2, n0, n1, n2, veh, cp, blk, tau):
    """The roll and pitch torque of relaxed hover into ``tau[0:2]`` [N m] (``tau[2]`` = 0): body rates
    (w0, w1, w2) [rad/s], n the desired primary axis seen from the body (unit), ``blk`` the lost rotor's block
    of the parameters ``cp``.

    The reduced attitude is steered as Sun, Sijbers, Wang and de Visser do (RA-L 2018): n' = -omega x n, so the
    rates that make n_x,y' = -k_n (n - n_bar)_x,y with the spin omega_z as it is are

        p_d = (n_y' + r n_x) / n_z,   q_d = (r n_y - n_x') / n_z;

    the rate loop asks omega_x,y' = k_w (omega_d - omega)_x,y + omega_d' (its rate with r held) and the torque
    is (7) solved for it, tau = J omega' + omega x (J omega + h) + D(omega) (h the rotors' momentum at f_bar).
    """
    kn = cp[C_FTC_K_AXIS]
    nz = max(n2, 0.1)
    ex = -kn * (n0 - cp[blk + RH_N])
    ey = -kn * (n1 - cp[blk + RH_N + 1])
    pd = (ey + w2 * n0) / nz
    qd = (w2 * n1 - ex) / nz
    d0 = -(w1 * n2 - w2 * n1)  # n' = -omega x n
    d1 = -(w2 * n0 - w0 * n2)
    d2 = -(w0 * n1 - w1 * n0)
    kw = cp[C_FTC_K_RATE]
    ax = kw * (pd - w0) + (-kn * d1 + w2 * d0 - pd * d2) / nz
    ay = kw * (qd - w1) + (w2 * d1 + kn * d0 - qd * d2) / nz
    j = veh[L.VEH_J : L.VEH_J + 9]
    hx = j[0] * w0 + j[1] * w1 + j[2] * w2 + cp[blk + RH_H]  # J omega + h
    hy = j[3] * w0 + j[4] * w1 + j[5] * w2 + cp[blk + RH_H + 1]
    hz = j[6] * w0 + j[7] * w1 + j[8] * w2 + cp[blk + RH_H + 2]
    tau[0] = j[0] * ax + j[1] * ay + (w1 * hz - w2 * hy)
    tau[1] = j[3] * ax + j[4] * ay + (w2 * hx - w0 * hz)
    tau[2] = 0.0
    if veh[L.VEH_RATE_DRAG_ON] != 0.0:
        tau[0] += veh[L.VEH_RATE_DRAG_LIN] * w0 + veh[L.VEH_RATE_DRAG_QUAD] * abs(w0) * w0
        tau[1] += veh[L.VEH_RATE_DRAG_LIN + 1] * w1 + veh[L.VEH_RATE_DRAG_QUAD + 1] * abs(w1) * w1


CIRCLE_SPIN = 0.3  # the circle is taken out of the position error once the spin is this share of the hover's


@kernel
def _circle(x, veh, cp, cs, blk, r, f):
    """F_des without the centre of mass' circle: spinning at s about the earth direction n_e, the thrust's part
    across n_e, a = (T / m) (z_B - (z_B . n_e) n_e), turns with the body (a' = s n_e x a), so the centre of mass
    runs p_c = -a / s^2, v_c = -(n_e x a) / s about its mean, at the spin's frequency. The position loop is to
    move the mean: p - p_c, v - v_c in its PD term, i.e. F_des + m (K_p p_c + K_d v_c); left in, the circle
    reaches the axis at the spin's frequency, which the body sees as a constant error, and the hover drifts
    off its equilibrium. Only once the spin is CIRCLE_SPIN of the hover's (the circle's radius is then small)."""
    nbx = cp[blk + RH_N]
    nby = cp[blk + RH_N + 1]
    nbz = cp[blk + RH_N + 2]
    sb = cp[blk + RH_W] * nbx + cp[blk + RH_W + 1] * nby + cp[blk + RH_W + 2] * nbz
    sp = x[L.X_W] * nbx + x[L.X_W + 1] * nby + x[L.X_W + 2] * nbz
    if not abs(sp) > CIRCLE_SPIN * abs(sb):
        return
    ne0 = r[0, 0] * nbx + r[0, 1] * nby + r[0, 2] * nbz
    ne1 = r[1, 0] * nbx + r[1, 1] * nby + r[1, 2] * nbz
    ne2 = r[2, 0] * nbx + r[2, 1] * nby + r[2, 2] * nbz
    c = r[0, 2] * ne0 + r[1, 2] * ne1 + r[2, 2] * ne2
    k = cs[CS_FTC_T] / veh[L.VEH_MASS]
    a0 = k * (r[0, 2] - c * ne0)
    a1 = k * (r[1, 2] - c * ne1)
    a2 = k * (r[2, 2] - c * ne2)
    s2 = sp * sp
    m = veh[L.VEH_MASS]
    f[0] += m * (cp[C_FTC_KP] * (-a0 / s2) - cp[C_FTC_KD] * (ne1 * a2 - ne2 * a1) / sp)
    f[1] += m * (cp[C_FTC_KP + 1] * (-a1 / s2) - cp[C_FTC_KD + 1] * (ne2 * a0 - ne0 * a2) / sp)
    f[2] += m * (cp[C_FTC_KP + 2] * (-a2 / s2) - cp[C_FTC_KD + 2] * (ne0 * a1 - ne1 * a0) / sp)


@kernel
def _force(x, ref, veh, cp, cs, h, f):
    """Relaxed hover's force command F_des (earth frame) [N] into ``f``: PD with its own (softer) gains and the
    integral term (from zero at the switch)."""
    m = veh[L.VEH_MASS]
    ki = cp[C_FTC_KI]
    imax = cp[C_FTC_IMAX]
    for i in range(3):
        p_e = x[L.X_P + i] - ref[L.RO_P + i]
        v_e = x[L.X_V + i] - ref[L.RO_V + i]
        f[i] = m * (-cp[C_FTC_KP + i] * p_e - cp[C_FTC_KD + i] * v_e + ref[L.RO_A + i] + (veh[L.VEH_G] if i == 2 else 0.0))
        if ki > 0.0:
            cs[CS_FTC_INT + i] = min(max(cs[CS_FTC_INT + i] + h * p_e, -imax / ki), imax / ki)
            f[i] -= m * ki * cs[CS_FTC_INT + i]


@kernel
def _bumpless(thrust, a, cs, cp):
    """The switch without a step: at the first step of relaxed hover the difference between what the L1 law sent
    last and what relaxed hover asks (collective thrust, roll and pitch torque) is kept, then decays by
    ``C_FTC_BUMP_DECAY`` a step (the rotors' time constant); ``a[0:2]`` gets its torque part added."""
    if cs[CS_FTC_SEED] != 0.0:
        cs[CS_FTC_BUMP] = cs[CS_FTC_T] - thrust
        cs[CS_FTC_BUMP + 1] = cs[CS_FTC_TAU_PREV] - a[0]
        cs[CS_FTC_BUMP + 2] = cs[CS_FTC_TAU_PREV + 1] - a[1]
        cs[CS_FTC_SEED] = 0.0
    else:
        for i in range(3):
            cs[CS_FTC_BUMP + i] *= cp[C_FTC_BUMP_DECAY]
    a[0] += cs[CS_FTC_BUMP + 1]
    a[1] += cs[CS_FTC_BUMP + 2]


@kernel
def _axis_command(x, ref, veh, cp, cs, h, wk, vw, out, blk):
    """Relaxed hover's position loop, for a rotor's hover or a pair's (its block at ``blk``): the desired primary
    axis seen from the body, n = R^T F_des / |F_des|, into ``vw[2]``; returns the collective thrust, whose
    component along n_des is |F_des|."""
    geometric_outer_loop(x, ref, veh, cp, wk, vw, out)  # R in wk[0] and the diagnostics; F_des again below
    m = veh[L.VEH_MASS]
    f = vw[0]
    _force(x, ref, veh, cp, cs, h, f)
    r = wk[0]
    _circle(x, veh, cp, cs, blk, r, f)
    tilt = cp[C_FTC_TILT]  # the primary axis' tilt bounded: the horizontal force at most tan(tilt) F_z
    fz = max(f[2], 0.1 * m * veh[L.VEH_G])
    fxy = math.sqrt(f[0] * f[0] + f[1] * f[1])
    if fxy > tilt * fz:
        f[0] *= tilt * fz / fxy
        f[1] *= tilt * fz / fxy
    f[2] = fz
    fn = math.sqrt(f[0] * f[0] + f[1] * f[1] + f[2] * f[2])
    nb = vw[2]
    for i in range(3):
        nb[i] = (r[0, i] * f[0] + r[1, i] * f[1] + r[2, i] * f[2]) / fn  # n = R^T n_des
        out[L.CO_UC + i] = f[i] / m
    return fn / max(nb[2], 0.5)


@kernel
def _diagnostics(x, cp, blk, nb, out):
    """Where rftc logs its manifolds: the primary axis' error from n_bar, the rates' from omega_bar."""
    for i in range(3):
        out[L.CO_SA + i] = nb[i] - cp[blk + RH_N + i]
        out[L.CO_SP + i] = x[L.X_W + i] - cp[blk + RH_W + i]


@kernel
def _relaxed_hover(x, ref, veh, cp, cs, h, wk, vw, out, lost):
    """One control step of relaxed hover without rotor ``lost`` (see the module's doc)."""
    blk = C_FTC_RH + lost * RH_SIZE
    thrust = _axis_command(x, ref, veh, cp, cs, h, wk, vw, out, blk)
    nb = vw[2]
    a = vw[3]
    w0, w1, w2 = x[L.X_W], x[L.X_W + 1], x[L.X_W + 2]
    primary_axis_torque(w0, w1, w2, nb[0], nb[1], nb[2], veh, cp, blk, a)
    _bumpless(thrust, a, cs, cp)
    thrust += cs[CS_FTC_BUMP]
    tz = 0.0
    for i in range(3):  # yaw: what the three rotors make of (T, tau_x, tau_y)
        mi = blk + RH_MINV + 3 * i
        tz += cp[blk + RH_BZ + i] * (cp[mi] * thrust + cp[mi + 1] * a[0] + cp[mi + 2] * a[1])
    out[L.CO_T] = thrust
    out[L.CO_TAU] = a[0]
    out[L.CO_TAU + 1] = a[1]
    out[L.CO_TAU + 2] = tz
    cs[CS_FTC_T] = thrust
    _diagnostics(x, cp, blk, nb, out)


@kernel
def pair_torque(x, nb, cp, cs, blk):
    """u [N m], the roll and pitch torque along c of a quadrotor on two opposite rotors (their pair's block at
    ``blk``): u = u_bar - K (z - z_bar), z = (omega, n_x, n_y, the two thrusts as ``CS_FTC_FEST`` has them),
    ``nb`` the desired primary axis seen from the body (``relaxed_hover.PairLaw``)."""
    u = cp[blk + RP_U0]
    for i in range(3):
        u -= cp[blk + RP_K + i] * (x[L.X_W + i] - cp[blk + RP_ZBAR + i])
    for i in range(2):
        u -= cp[blk + RP_K + 3 + i] * (nb[i] - cp[blk + RP_ZBAR + 3 + i])
        u -= cp[blk + RP_K + 5 + i] * (cs[CS_FTC_FEST + i] - cp[blk + RP_ZBAR + 5 + i])
    return u


@kernel
def _pair_hover(x, ref, veh, cp, cs, h, wk, vw, out, pair):
    """One control step of relaxed hover on the two rotors left after opposite pair ``pair`` was lost: the
    position loop of the three-rotor hover (``_axis_command``), the torque across the two rotors' line from
    ``pair_torque``, and the two thrusts f = M^-1 [T, u]; tau is what they make (yaw given up)."""
    blk = C_FTC_PAIR + pair * RP_SIZE
    thrust = _axis_command(x, ref, veh, cp, cs, h, wk, vw, out, blk)
    nb = vw[2]
    if cs[CS_FTC_SEED] != 0.0:  # the switch: the two left share what the L1 law's thrust was
        cs[CS_FTC_FEST] = 0.5 * cs[CS_FTC_T]
        cs[CS_FTC_FEST + 1] = 0.5 * cs[CS_FTC_T]
    u = pair_torque(x, nb, cp, cs, blk)
    c0, c1 = cp[blk + RP_C], cp[blk + RP_C + 1]
    a = vw[3]
    a[0] = u * c0
    a[1] = u * c1
    _bumpless(thrust, a, cs, cp)  # what of the switch's torque step lies along c is taken up
    thrust += cs[CS_FTC_BUMP]
    u = a[0] * c0 + a[1] * c1
    out[L.CO_T] = thrust
    for i in range(3):
        out[L.CO_TAU + i] = 0.0
    decay = cp[C_FTC_BUMP_DECAY]
    for i in range(2):
        j = int(cp[blk + RP_KEEP + i])
        fj = cp[blk + RP_MINV + 2 * i] * thrust + cp[blk + RP_MINV + 2 * i + 1] * u
        for k in range(3):
            out[L.CO_TAU + k] += veh[L.VEH_B + (1 + k) * L.MAX_ROTORS + j] * fj
        fj = min(max(fj, veh[L.VEH_F_MIN]), veh[L.VEH_F_MAX])
        cs[CS_FTC_FEST + i] = fj + (cs[CS_FTC_FEST + i] - fj) * decay  # the rotor's lag over the next period
    cs[CS_FTC_T] = thrust
    _diagnostics(x, cp, blk, nb, out)


@kernel
def _yaw_free(x, t, ref, veh, cp, cs, h, wk, vw, out):
    """One control step of the L1-augmented SE(3) law with yaw given up (part 5 of the module's doc): its
    reference is the scenario's with the heading the vehicle has and no yaw rate, so that its attitude error
    is the thrust direction's alone and its yaw torque only damps the yaw rate (which the allocator, yaw
    last, gives what the rotors left allow)."""
    rc = cs[CS_FTC_REF : CS_FTC_REF + L.N_REFOUT]
    for i in range(L.N_REFOUT):
        rc[i] = ref[i]
    qw, qx, qy, qz = x[L.X_Q], x[L.X_Q + 1], x[L.X_Q + 2], x[L.X_Q + 3]
    rc[L.RO_PSI] = elementary.atan2(2.0 * (qw * qz + qx * qy), 1.0 - 2.0 * (qy * qy + qz * qz))  # Z-Y-X yaw
    rc[L.RO_PSI_D] = 0.0
    rc[L.RO_PSI_DD] = 0.0
    l1_step(x, t, rc, veh, cp, cs, h, wk, vw, out)


@kernel
def ftc_step(x, t, ref, veh, cp, cs, h, wk, vw, out):
    """One control step of ``ftc``; arguments as ``rftc_step``."""
    mode = int(cs[CS_FTC_MODE])
    n_rot = int(veh[L.VEH_N_ROTORS])
    if mode == 0:
        n_out = 0
        lost = -1
        for j in range(n_rot):  # the rotors out of the allocation now (detected, or the oracle's)
            if veh[L.VEH_OUT + j] != 0.0:
                n_out += 1
                lost = j
        if n_rot > 4:  # one rotor out where yaw cannot be held without it: yaw given up, once
            if n_out == 1 and cp[C_FTC_YAW_FREE + lost] != 0.0:
                mode = MODE_YAW_FREE
                cs[CS_FTC_MODE] = mode
        elif n_rot == 4:
            if n_out == 1 and cp[C_FTC_RH + lost * RH_SIZE + RH_VALID] != 0.0:
                mode = 1 + lost
            elif n_out == 2:
                for p in range(MAX_PAIRS):
                    blk = C_FTC_PAIR + p * RP_SIZE
                    if cp[blk + RP_VALID] != 0.0 and veh[L.VEH_OUT + int(cp[blk + RP_LOST])] != 0.0 \
                            and veh[L.VEH_OUT + int(cp[blk + RP_LOST + 1])] != 0.0:  # fmt: skip
                        mode = MODE_PAIR + p
            if mode != 0:  # the switch: the step from what the L1 law sent last is taken up (bumpless)
                cs[CS_FTC_MODE] = mode
                cs[CS_FTC_SEED] = 1.0
    if mode == 0:
        l1_step(x, t, ref, veh, cp, cs, h, wk, vw, out)
        cs[CS_FTC_T] = out[L.CO_T]  # what it sent: the switch starts from it, and the circle's estimate
        cs[CS_FTC_TAU_PREV] = out[L.CO_TAU]
        cs[CS_FTC_TAU_PREV + 1] = out[L.CO_TAU + 1]
    elif mode < MODE_PAIR:
        _relaxed_hover(x, ref, veh, cp, cs, h, wk, vw, out, mode - 1)
    elif mode < MODE_YAW_FREE:
        _pair_hover(x, ref, veh, cp, cs, h, wk, vw, out, mode - MODE_PAIR)
    else:
        _yaw_free(x, t, ref, veh, cp, cs, h, wk, vw, out)


KEYS = {
    "ftc_spin_max": key(
        30.0, "float", lo=0.0, hi=1e3,
        doc="ftc: the fastest spin a relaxed hover may have [rad/s]; below a MEMS gyro's range (2000 deg/s = "
        "34.9 rad/s, sensors.gyro_range_dps). A 450-class quad without yaw drag needs about 25",
    ),
    "ftc_axis_gain": key(
        0.0, "float", lo=0.0, lo_open=False,
        doc="ftc: relaxed hover, k_n: the rate at which the primary axis is steered to n_bar [1/s]; "
        "0 = ftc_rate_gain / AXIS_SEPARATION (5)",
    ),
    "ftc_rate_gain": key(
        0.0, "float", lo=0.0, lo_open=False,
        doc="ftc: relaxed hover, k_w: the body-rate loop's gain [1/s]; 0 = RATE_LAG (1.25) / (actuators.time_constant "
        "+ sim.control_dt + the measurement's delay, sensors.delay), at most 60",
    ),
    "ftc_kp_pos": key(
        (2.0, 2.0, 6.0), "vec3", lo=0.0, lo_open=False,
        doc="ftc: relaxed hover's position gain [1/s^2] (softer than se3_kp_pos: the spin axis turns slowly)",
    ),
    "ftc_kd_pos": key((2.5, 2.5, 4.5), "vec3", lo=0.0, lo_open=False, doc="ftc: relaxed hover's velocity gain [1/s]"),
    "ftc_ki_pos": key(1.0, "float", lo=0.0, lo_open=False, doc="ftc: relaxed hover's position integral gain [1/s^3]"),
    "ftc_integral_max": key(2.0, "float", lo=0.0, lo_open=False, doc="ftc: the bound of the integral term [m/s^2]"),
    "ftc_pair_lqr": key(
        (3.0, 0.02, 0.1), "vec3", lo=0.0,
        doc="ftc: two opposite rotors lost, the LQR's scales (Bryson's rule): body rates [rad/s], primary axis [-], "
        "the torque across the two rotors' line as a share of what one rotor's hover thrust makes there",
    ),
    "ftc_tilt_max": key(0.5, "float", lo=0.0, hi=1.4, doc="ftc: the primary axis' largest tilt from the vertical [rad]"),
}  # fmt: skip

RATE_LAG = 1.25  # k_w (tau + h): the rate loop against the torque path's time scale
RATE_CAP = 60.0  # [1/s]
AXIS_SEPARATION = 5.0  # k_w / k_n


def gains(c, control_dt: float, actuators, delay: float = 0.0) -> tuple[float, float]:
    """(k_n, k_w) [1/s] of relaxed hover: as set, or from the torque path's lag (``KEYS``): the rotors', the
    control period and the measurement's delay ``delay`` [s]. Without the delay a 20 ms old measurement
    left rotor-loss-noisy's three-rotor hover at 8 m settled RMS; with it, 0.07 m."""
    kw = c.ftc_rate_gain or min(RATE_CAP, RATE_LAG / (rotor_lag(actuators) + control_dt + delay))
    return c.ftc_axis_gain or kw / AXIS_SEPARATION, kw


@functools.lru_cache(maxsize=64)
def _hover(vehicle, lost: int, f_min: float, f_max: float, spin_max: float):
    return relaxed_hover.equilibrium(vehicle, lost, f_min, f_max, spin_max)


def relaxed_hovers(vehicle, f_min: float, f_max: float, spin_max: float) -> tuple:
    """Each rotor's relaxed hover (``relaxed_hover.equilibrium``, None where there is none) for a quadrotor. The
    one without an upper thrust limit is the one with it wherever its thrusts are below f_max, so that a
    campaign over the thrust-to-weight ratio computes each airframe's hovers once."""
    out = []
    for lost in range(4):
        free = _hover(vehicle, lost, f_min, math.inf, spin_max)
        out.append(free if free is not None and free.f.max() <= f_max else _hover(vehicle, lost, f_min, f_max, spin_max))
    return tuple(out)


@functools.lru_cache(maxsize=64)
def _pair(vehicle, lost: tuple[int, int], f_min: float, f_max: float, spin_max: float, time_constant: float, scales):
    eq = relaxed_hover.pair_equilibrium(vehicle, lost, f_min, f_max, spin_max)
    return None if eq is None else relaxed_hover.pair_law(vehicle, eq, time_constant, scales)


def pair_laws(vehicle, actuators, spin_max: float, scales) -> list:
    """For each opposite pair of a quadrotor (``relaxed_hover.opposite_pairs``): its ``PairLaw``, None where the
    airframe has no relaxed hover without it or the LQR does not hold it. The LQR's model lag is the slower of
    spinning up and down: designed on a 30 ms spin-up, it lost rotor-pair-loss on rotors that brake in 150 ms
    (docs/design.md, "Rotors that brake slowly")."""
    tau = rotor_lag(actuators, slower=True)
    return [_pair(vehicle, lost, actuators.f_min, actuators.f_max(vehicle), spin_max, tau, tuple(scales))
            for lost in relaxed_hover.opposite_pairs(vehicle)]  # fmt: skip


@functools.lru_cache(maxsize=64)
def yaw_lost_without(vehicle, f_min: float, f_max: float) -> tuple[bool, ...]:
    """For each rotor: whether, without it, the rotors left can hover but cannot make a yaw torque of both
    signs there (``airframe.unheld_yaw``), so that yaw is to be given up: the standard PNPNPN hexacopter after
    any single loss (its ACAI is 0, docs/multirotors.md). False where hover itself is out of reach or yaw can
    be held both ways."""
    return tuple(airframe.unheld_yaw(vehicle, f_min, f_max, lost) is not None for lost in range(vehicle.n_rotors))


def pack(c, cp, ctx) -> None:
    """The L1-augmented SE(3) law's parameters, then relaxed hover's: its gains and, for a quadrotor with
    rotors, each rotor's equilibrium; for more rotors, the losses after which yaw is given up."""
    l1.pack(c, cp, ctx)
    cp[C_FTC_KP : C_FTC_KP + 3] = c.ftc_kp_pos
    cp[C_FTC_KD : C_FTC_KD + 3] = c.ftc_kd_pos
    cp[C_FTC_KI] = c.ftc_ki_pos
    cp[C_FTC_IMAX] = c.ftc_integral_max
    cp[C_FTC_TILT] = math.tan(c.ftc_tilt_max)
    cp[C_FTC_K_AXIS], cp[C_FTC_K_RATE] = gains(c, ctx.control_dt, ctx.actuators, ctx.measurement_delay)
    tau = rotor_lag(ctx.actuators)
    cp[C_FTC_BUMP_DECAY] = math.exp(-ctx.control_dt / tau) if tau > 0.0 else 0.0
    v, a = ctx.vehicle, ctx.actuators
    if v.n_rotors > 4 and a is not None and a.model == "rotors":
        for lost, free in enumerate(yaw_lost_without(v, a.f_min, a.f_max(v))):
            cp[C_FTC_YAW_FREE + lost] = 1.0 if free else 0.0
    if v.n_rotors != 4 or a is None or a.model != "rotors":
        return
    b = airframe.effectiveness(v)
    gv = airframe.gyro_vectors(v)
    for lost, eq in enumerate(relaxed_hovers(v, a.f_min, a.f_max(v), c.ftc_spin_max)):
        if eq is None:
            continue
        blk = C_FTC_RH + lost * RH_SIZE
        cp[blk + RH_VALID] = 1.0
        cp[blk + RH_W : blk + RH_W + 3] = eq.omega
        cp[blk + RH_N : blk + RH_N + 3] = eq.axis
        cp[blk + RH_H : blk + RH_H + 3] = gv.T @ np.sqrt(np.maximum(eq.f, 0.0))
        cp[blk + RH_MINV : blk + RH_MINV + 9] = relaxed_hover.reduced_map(b, lost).ravel()
        cp[blk + RH_BZ : blk + RH_BZ + 3] = np.delete(b[3], lost)
    for p, law in enumerate(pair_laws(v, a, c.ftc_spin_max, c.ftc_pair_lqr)[:MAX_PAIRS]):
        if law is None:
            continue
        blk = C_FTC_PAIR + p * RP_SIZE
        cp[blk + RP_VALID] = 1.0
        cp[blk + RP_W : blk + RP_W + 3] = law.eq.omega
        cp[blk + RP_N : blk + RP_N + 3] = law.eq.axis
        cp[blk + RP_KEEP : blk + RP_KEEP + 2] = law.keep
        cp[blk + RP_LOST : blk + RP_LOST + 2] = law.eq.lost
        cp[blk + RP_C : blk + RP_C + 2] = law.c
        cp[blk + RP_MINV : blk + RP_MINV + 4] = law.minv.ravel()
        cp[blk + RP_U0] = law.u_bar
        cp[blk + RP_ZBAR : blk + RP_ZBAR + len(law.z_bar)] = law.z_bar
        cp[blk + RP_K : blk + RP_K + len(law.gain)] = law.gain


LAW = Law(
    name="ftc",
    description="fault-tolerant for every fault here: L1 SE(3) for partial faults, the detector, relaxed hover "
    "on three rotors or two opposite ones (Mueller and D'Andrea 2014), reallocation for six or more (yaw given "
    "up where the rotors left cannot hold it)",
    step=ftc_step,
    params=PARAMS,
    state=STATE,
    keys=KEYS,
    pack=pack,
    allocated=l1.l1_allocated,
    outputs={"e_R": "s_a", "e_w": "s_p"},
    rotor_loss=True,
)
