"""The robust fault-tolerant law of the paper, Section IV (equations (20)-(28)).

Position loop: the saturated force command (23) with the robust terms (23b)-(23c), the
thrust (20) and the roll/pitch extraction (21). Attitude loop: the barrier sliding manifold
(26) and the torque (28) with (28a)-(28c). eta(t) = exp(-alpha t) in both loops.

The baseline of Fig. 5 is this same function with eps_bar = eps_bar_tau = 0 and
rho_p = rho_a = 0: (23b), (23c), (28b), (28c) vanish and what is left is the nominal
hierarchical law. There is one code path for both.

What the paper leaves open, and what is done here (see docs/design.md):

* The derivatives of the attitude command gamma_c = [phi_c, theta_c, psi_r] that (27) needs.
  Yaw is the reference's and its derivatives are analytic. phi_c and theta_c come out of (21)
  from u_c, which depends on the state; two estimators are offered: finite differences at the
  control rate, or a second-order linear filter with natural frequency w_n and damping zeta,
  discretised exactly (zero-order hold) at the control rate. The command itself is always the
  raw (21); only its derivatives are estimated.
* The yaw error psi - psi_r is wrapped to [-pi, pi).
* u_c,z <= 0 makes (21) meaningless: flagged (``FLAG_UCZ``); the runner stops or goes on
  as ``controller.on_ucz_nonpositive`` says.
* |theta_e| >= k_theta leaves the domain of the barrier manifold (26) (Gamma_1 has a pole
  there): flagged (``FLAG_BARRIER``); the runner stops, or with
  ``controller.on_barrier_left = "saturate"`` Gamma_1 is evaluated at
  |theta_e| = barrier_saturation * k_theta whenever |theta_e| exceeds that.

The practical modifications (docs/practical.md), each off unless its parameter is set:
a floor on eta in (23b)-(23c) (``C_ETA_FLOOR_P``); a per-axis floor on eta in (28b)-(28c)
from the inertia and the control period (``C_KAPPA_A``); tilt and magnitude limits on u_c
after (23) (``limit_force_command``); roll, pitch and yaw commands through a filter started
at the attitude, the yaw rate-limited, with (21) built on the filter's yaw
(``DERIV_FILTERED_COMMAND``, ``_command_filter``). The J-scaled k_a of (28a) is packed into
``C_KA``. Integral action (``C_KI_P``, ``C_KI_A``): an estimate of the lumped disturbance of
Assumptions 1-2 added to (23) and to (28), u_I' = -ki_p k_p vartheta_p and
tau_I' = -ki_a k_a Theta s_a (Euler, at the control rate), each held within the bound it
estimates (rho_p,i + eps_bar g; rho_a,i). Through a rotor lag the robust terms cannot be made
steep enough to cancel a rotor fault's torque (their boundary layer must stay wide, ``kappa_a``);
without the integrals a 30 % rotor loss leaves a 0.2 rad tilt error on a 72 ms-motor airframe.
"""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np

from .._jit import kernel, leaf
from ..base import elementary
from ..base import records as L
from ..base.schema import SQRT3_3, key
from ..errors import ConfigError
from ..model.rotation import (
    quat_to_rotation,
    rotation_to_euler,
    theta_dot_matrix,
    theta_inverse,
    theta_matrix,
    wrap_angle,
)
from .common import derivative_filter, gyroscopic, rotor_lag
from .law import Law, Variant

# ---- records: the law's parameters (``C_*``, after the header of ``sim.records``) and state (``CS_*``)
PARAMS = L.law_params()
C_CP = PARAMS.field(1)
C_KP = PARAMS.field(1)
C_CA = PARAMS.field(1)
C_KA = PARAMS.field(1)
C_EPS_BAR = PARAMS.field(1)
C_EPS_BAR_TAU = PARAMS.field(1)
C_RHO_P = PARAMS.field(3)
C_RHO_A = PARAMS.field(3)
C_ALPHA = PARAMS.field(1)
C_DERIV = PARAMS.field(1)  # 0: finite differences, 1: second-order filter, 2: filtered command (see DERIV_*)
C_FILT_AD = PARAMS.field(4)  # filter ZOH transition matrix (row-major)
C_FILT_BD = PARAMS.field(2)  # filter ZOH input vector
C_FILT_WN = PARAMS.field(1)
C_FILT_ZETA = PARAMS.field(1)
C_BARRIER_SAT = PARAMS.field(1)  # 0: stop when the barrier of (26) is left; in (0, 1): saturate theta_e there
# practical modifications; each value here turns its modification off
C_ETA_FLOOR_P = PARAMS.field(1)  # boundary layer of the position loop: eta >= this in (23b)-(23c) (0: off)
C_U_MAX = PARAMS.field(1)  # |u_c| <= this [m/s^2] after (23) (0: off)
C_U_Z_MIN = PARAMS.field(1)  # u_c,z >= this [m/s^2] after (23) (used with the tilt limit)
C_TAN_TILT = PARAMS.field(1)  # |u_c,xy| <= tan(tilt_max) u_c,z after (23) (0: off)
C_KAPPA_A = PARAMS.field(1)  # per-step gain allowed to each of (28b), (28c): widens their eta per axis (0: off)
C_TORQUE_PERIOD = PARAMS.field(1)  # time scale of the torque path for kappa_a: control_dt + rotor lag + measurement delay [s]
C_FILT_RATE = PARAMS.field(1)  # rate limit of the yaw command filter [rad/s] (0: none)
C_KI_A = PARAMS.field(1)  # integral gain on Theta s_a of the attitude loop [1/s] (0: off)
C_KI_P = PARAMS.field(1)  # integral gain on vartheta_p of the position loop [1/s] (0: off)

DERIV_DIFFERENCE = 0
DERIV_FILTER = 1
DERIV_FILTERED_COMMAND = 2  # roll, pitch and yaw commands through the command filter
DERIV_CODES = {"difference": DERIV_DIFFERENCE, "filter": DERIV_FILTER, "filtered_command": DERIV_FILTERED_COMMAND}

STATE = L.law_state()
CS_INIT = STATE.field(1)  # 0 before the first control step
CS_GC_PREV = STATE.field(2)  # previous (phi_c, theta_c)
CS_GCD_PREV = STATE.field(2)  # previous finite-difference rates
CS_FILT = STATE.field(4)  # derivative filter states (phi: z1, z2, theta: z1, z2)
CS_CMD = STATE.field(6)  # command filter states (phi: z1, z2, theta: z1, z2, psi: z1, z2)
CS_IA = STATE.field(3)  # integral torque of the attitude loop [N m] (ki_a)
CS_IP = STATE.field(3)  # integral force of the position loop [m/s^2] (ki_p)

SQRT3 = math.sqrt(3.0)
FILTER_SUBSTEPS = 4  # the command filter's RK4 substeps a control period, at most (``check``: w_n h <= 1)
FILTER_SUBSTEP = 0.25  # w_n times a substep's length, at most
# the loops of a bounded trip count, for their lane form (vtolftc.flight.lanes): run to the bound, each pass guarded
LANE_BOUNDS = {"n_sub": FILTER_SUBSTEPS}
ETA_FLOOR = 1e-300  # numerical guard only: exp(-alpha t) underflows to 0 past alpha t ~ 745 (float32 C build: 1e-30, past alpha t ~ 87)


@leaf
def _estimate_derivatives(cp, cs, h, phi_c, theta_c, out2):
    """First and second derivatives of the (21) command (phi_c, theta_c): out2[0] = rates, out2[1] = accelerations.

    ``DERIV_DIFFERENCE``: finite differences at the control rate. ``DERIV_FILTER``: the
    second-order filter z1'' = w_n^2 (u - z1) - 2 zeta w_n z1', discretised exactly (ZOH),
    started at the command; its z1', z1'' are the estimates. The state at t was driven by the
    previous sample held over the last period, i.e. by the command delayed by h/2 on average;
    z1'' is therefore taken with the mid-period input (u_k + u_{k-1}) / 2. With u_k alone it
    would carry a bias of w_n^2 h / 2 times the command's rate (5 u' at w_n = 100 rad/s, h = 1 ms).
    """
    mode = int(cp[C_DERIV])
    n_seen = cs[CS_INIT]
    cmd = (phi_c, theta_c)
    if mode == DERIV_DIFFERENCE:
        for i in range(2):
            if n_seen == 0.0:
                d1 = 0.0
                d2 = 0.0
            else:
                d1 = (cmd[i] - cs[CS_GC_PREV + i]) / h
                d2 = (d1 - cs[CS_GCD_PREV + i]) / h if n_seen >= 2.0 else 0.0
            out2[0, i] = d1
            out2[1, i] = d2
            cs[CS_GC_PREV + i] = cmd[i]
            cs[CS_GCD_PREV + i] = d1
    else:
        wn = cp[C_FILT_WN]
        zeta = cp[C_FILT_ZETA]
        a = cp[C_FILT_AD : C_FILT_AD + 4]
        b = cp[C_FILT_BD : C_FILT_BD + 2]
        for i in range(2):
            k = CS_FILT + 2 * i
            if n_seen == 0.0:
                cs[k] = cmd[i]
                cs[k + 1] = 0.0
            z1 = cs[k]
            z2 = cs[k + 1]
            u_mid = 0.5 * (cmd[i] + (cs[CS_GC_PREV + i] if n_seen > 0.0 else cmd[i]))
            out2[0, i] = z2
            out2[1, i] = wn * wn * (u_mid - z1) - 2.0 * zeta * wn * z2
            cs[k] = a[0] * z1 + a[1] * z2 + b[0] * cmd[i]
            cs[k + 1] = a[2] * z1 + a[3] * z2 + b[1] * cmd[i]
            cs[CS_GC_PREV + i] = cmd[i]
    cs[CS_INIT] = n_seen + 1.0


@leaf
def _filter_rate(z1, z2, u, wn, zeta, rate_max):
    """z2' of the command filter: 2 zeta w_n (sat(w_n / (2 zeta) (u - z1)) - z2), sat at rate_max (0: none).

    Unsaturated it is the linear filter w_n^2 (u - z1) - 2 zeta w_n z2. Saturated, the rate the
    filter heads for is rate_max, so |z2| <= rate_max once reached and |z2'| <= 4 zeta w_n rate_max.
    """
    r = wn / (2.0 * zeta) * (u - z1)
    if rate_max > 0.0:
        r = min(rate_max, max(-rate_max, r))
    return 2.0 * zeta * wn * (r - z2)


@leaf
def _filter_axis(cs, k, cmd, start, first, unwrap, wn, zeta, rate_max, h, out2, i):
    """One axis of the command filter: outputs its rate and acceleration into out2[0, i] and
    out2[1, i], advances its state cs[k], cs[k + 1] over the control period, returns the command."""
    if first:
        cs[k] = start
        cs[k + 1] = 0.0
    z1 = cs[k]
    z2 = cs[k + 1]
    u = z1 + wrap_angle(cmd - z1) if unwrap else cmd
    out2[0, i] = z2
    out2[1, i] = _filter_rate(z1, z2, u, wn, zeta, rate_max)
    command = z1
    n_sub = max(1, int(math.ceil(wn * h / FILTER_SUBSTEP)))  # <= FILTER_SUBSTEPS (check)
    hs = h / n_sub
    for _ in range(n_sub):  # RK4 of (z1, z2) with u held
        a1 = z2
        b1 = _filter_rate(z1, z2, u, wn, zeta, rate_max)
        a2 = z2 + 0.5 * hs * b1
        b2 = _filter_rate(z1 + 0.5 * hs * a1, a2, u, wn, zeta, rate_max)
        a3 = z2 + 0.5 * hs * b2
        b3 = _filter_rate(z1 + 0.5 * hs * a2, a3, u, wn, zeta, rate_max)
        a4 = z2 + hs * b3
        b4 = _filter_rate(z1 + hs * a3, a4, u, wn, zeta, rate_max)
        z1 += hs / 6.0 * (a1 + 2.0 * a2 + 2.0 * a3 + a4)
        z2 += hs / 6.0 * (b1 + 2.0 * b2 + 2.0 * b3 + b4)
    cs[k] = z1
    cs[k + 1] = z2
    return command


@leaf
def _command_filter(cp, cs, h, cmd0, cmd1, cmd2, att0, att1, att2, out2):
    """The practical command filter (``DERIV_FILTERED_COMMAND``) on roll, pitch and yaw.

    Each command passes through z1' = z2, z2' = _filter_rate(...), whose state starts at the
    measured attitude with zero rate; the law tracks z1 with the filter's own z2 and z2' as the
    command's derivatives (command-filtered backstepping). Only the yaw filter is rate limited
    (``C_FILT_RATE``): a rate limit on roll and pitch slowed the tilt in the transients enough
    to lose the reference (docs/practical.md). The held input is integrated over the control
    period with classical RK4 (sub-steps so that w_n h_sub <= 0.25). Yaw is fed unwrapped
    against the filter's state. Returns the three filtered commands; out2[0] = rates, out2[1] =
    accelerations.
    """
    wn = cp[C_FILT_WN]
    zeta = cp[C_FILT_ZETA]
    first = cs[CS_INIT] == 0.0
    c0 = _filter_axis(cs, CS_CMD, cmd0, att0, first, False, wn, zeta, 0.0, h, out2, 0)
    c1 = _filter_axis(cs, CS_CMD + 2, cmd1, att1, first, False, wn, zeta, 0.0, h, out2, 1)
    c2 = _filter_axis(cs, CS_CMD + 4, cmd2, att2, first, True, wn, zeta, cp[C_FILT_RATE], h, out2, 2)
    cs[CS_INIT] += 1.0
    return c0, c1, c2


@leaf
def limit_force_command(u, u_max, u_z_min, tan_tilt):
    """Tilt and magnitude limits on the force command u (3,), in place (practical; off at 0).

    With ``tan_tilt > 0``: u_z is raised to at least ``u_z_min`` and the horizontal part is
    scaled so that |u_xy| <= tan(tilt_max) u_z. With ``u_max > 0``: |u| <= u_max, the vertical
    part first (u_z <= u_max), the horizontal part scaled into what is left. The direction of
    the horizontal part is kept. Returns True if a limit acted.
    """
    acted = False
    if tan_tilt > 0.0:
        if u[2] < u_z_min:
            u[2] = u_z_min
            acted = True
        hxy = math.sqrt(u[0] * u[0] + u[1] * u[1])
        hmax = tan_tilt * u[2]
        if hxy > hmax:
            u[0] *= hmax / hxy
            u[1] *= hmax / hxy
            acted = True
    if u_max > 0.0:
        n2 = u[0] * u[0] + u[1] * u[1] + u[2] * u[2]
        if n2 > u_max * u_max:
            if u[2] > u_max:
                u[2] = u_max
            hxy = math.sqrt(u[0] * u[0] + u[1] * u[1])
            hmax = math.sqrt(max(0.0, u_max * u_max - u[2] * u[2]))
            if hxy > hmax:
                u[0] *= hmax / hxy
                u[1] *= hmax / hxy
            acted = True
    return acted


@leaf
def position_loop(x, ref, cp, cs, g, eta_p, h, out):
    """The force command (23) before the practical limits: s_p = c_p p_e + v_e, u_nom (23a),
    vartheta_p, the bias term (23c) and the efficiency term (23b), plus the practical integral
    action (``C_KI_P``). Writes s_p into ``out[CO_SP]``; returns u_c."""
    c_p = cp[C_CP]
    k_p = cp[C_KP]
    eps_bar = cp[C_EPS_BAR]
    u_bar0 = 0.0
    u_bar1 = 0.0
    u_bar2 = 0.0
    for i in range(3):
        p_e = x[L.X_P + i] - ref[L.RO_P + i]
        v_e = x[L.X_V + i] - ref[L.RO_V + i]
        s_p = c_p * p_e + v_e
        out[L.CO_SP + i] = s_p
        ts = elementary.tanh(s_p)
        tv = elementary.tanh(v_e)
        u_nom = ref[L.RO_A + i] - k_p * (ts + tv) + (g if i == 2 else 0.0)  # (23a)
        vartheta = ts + tv + c_p * v_e / k_p
        tq = elementary.tanh(vartheta / eta_p)
        out[L.CO_UC + i] = tq  # hold tanh(vartheta_p / eta) until varrho_p is known
        u_p2 = -tq * cp[C_RHO_P + i]  # (23c)
        if cp[C_KI_P] > 0.0:  # practical integral action, held within rho_p,i + eps_bar g
            u_p2 += cs[CS_IP + i]
            lim = cp[C_RHO_P + i] + eps_bar * g
            cs[CS_IP + i] = min(lim, max(-lim, cs[CS_IP + i] - cp[C_KI_P] * k_p * vartheta * h))
        if i == 0:
            u_bar0 = u_nom + u_p2
        elif i == 1:
            u_bar1 = u_nom + u_p2
        else:
            u_bar2 = u_nom + u_p2
    varrho_p = math.sqrt(u_bar0 * u_bar0 + u_bar1 * u_bar1 + u_bar2 * u_bar2)
    gain_p1 = SQRT3 * eps_bar / (SQRT3 - 3.0 * eps_bar) * varrho_p
    u_c0 = u_bar0 - gain_p1 * out[L.CO_UC + 0]  # (23) with (23b)
    u_c1 = u_bar1 - gain_p1 * out[L.CO_UC + 1]
    u_c2 = u_bar2 - gain_p1 * out[L.CO_UC + 2]
    return u_c0, u_c1, u_c2


@leaf
def attitude_command(u_c0, u_c1, u_c2, u_norm, psi):
    """(21): the roll and pitch commands (phi_c, theta_c) that point the thrust along u_c for yaw psi."""
    ang = elementary.angle(psi)  # a yaw ramp's grows with time
    cr = elementary.cos(ang)
    sr = elementary.sin(ang)
    if u_norm > 0.0:
        arg = (u_c0 * sr - u_c1 * cr) / u_norm
        arg = min(1.0, max(-1.0, arg))
    else:
        arg = 0.0
    phi_c = elementary.asin(arg)
    num = u_c0 * cr + u_c1 * sr
    if u_c2 != 0.0:
        theta_c = elementary.atan(num / u_c2)
    else:
        theta_c = math.copysign(0.5 * math.pi, num) if num != 0.0 else 0.0
    return phi_c, theta_c


@leaf
def barrier_gains(theta_c, theta_c_d, theta_c_dd, the, the_d, c_a, sat):
    """The pitch gain of the barrier manifold (26), c_a (1 + Gamma_1) + Gamma_2, and its derivative.

    k_theta = pi/2 - |theta_c|; Gamma_1 = 1 / (k_theta^2 - theta_e^2), Gamma_2 = |k_theta' / k_theta|.
    ``sat`` > 0 (``on_barrier_left = "saturate"``): Gamma_1 is evaluated at |theta_e| = sat k_theta
    whenever |theta_e| exceeds it. Returns (gain, its time derivative, k_theta, left) with ``left``
    true when |theta_e| >= k_theta (the domain of (26) is left).
    """
    sgn = 1.0 if theta_c > 0.0 else (-1.0 if theta_c < 0.0 else 0.0)
    k_th = 0.5 * math.pi - abs(theta_c)
    k_th_d = -sgn * theta_c_d
    k_th_dd = -sgn * theta_c_dd
    left = not abs(the) < k_th
    if sat > 0.0 and abs(the) > sat * k_th:
        sg = 1.0 if the > 0.0 else -1.0
        the = sg * sat * k_th
        the_d = sg * sat * k_th_d
    den = k_th * k_th - the * the
    g1 = 1.0 / den
    g1_d = -(2.0 * k_th * k_th_d - 2.0 * the * the_d) / (den * den)
    ratio = k_th_d / k_th
    g2 = abs(ratio)
    g2_d = (1.0 if ratio > 0.0 else (-1.0 if ratio < 0.0 else 0.0)) * (k_th_dd * k_th - k_th_d * k_th_d) / (k_th * k_th)
    return c_a * (1.0 + g1) + g2, c_a * g1_d + g2_d, k_th, left


@leaf
def attitude_torque(cp, cs, j, wxjw, th_m, tinv, s_a, varpi, eta_a, h, tau_nom, vth_a, out):
    """(28): tau = tau_nom (28a) + tau_a,1 (28b) + tau_a,2 (28c) into ``out[CO_TAU]``, from varpi of
    (27) and s_a of (26), with the practical boundary layer (``C_KAPPA_A``) and integral action
    (``C_KI_A``)."""
    k_a = cp[C_KA]
    for i in range(3):
        jv = j[3 * i] * varpi[0] + j[3 * i + 1] * varpi[1] + j[3 * i + 2] * varpi[2]
        tis = tinv[0, i] * s_a[0] + tinv[1, i] * s_a[1] + tinv[2, i] * s_a[2]  # Theta^-T s_a
        tau_nom[i] = wxjw[i] - jv - k_a * tis  # (28a)
        vth_a[i] = th_m[i, 0] * s_a[0] + th_m[i, 1] * s_a[1] + th_m[i, 2] * s_a[2]  # Theta s_a
    eps_bar_tau = cp[C_EPS_BAR_TAU]
    gain_a1 = eps_bar_tau / (1.0 - eps_bar_tau)
    kappa = cp[C_KAPPA_A]
    for i in range(3):
        rho_a = cp[C_RHO_A + i]
        # practical (kappa > 0): the slope of each robust term at 0, over J_ii, times the time
        # scale T of the torque path (control period + rotor lag + measurement delay) is at most kappa, i.e.
        # eta_i >= T slope / (kappa J_ii); off, eta_i = eta_a
        h_j = cp[C_TORQUE_PERIOD] / (kappa * j[4 * i]) if kappa > 0.0 else 0.0
        eta_c = max(eta_a, h_j * rho_a)
        tau_a2 = -elementary.tanh(vth_a[i] / eta_c) * rho_a  # (28c)
        psi_a = abs(tau_nom[i] + tau_a2)  # Psi_a = diag|varrho_a|, varrho_a = tau_nom + tau_a,2
        eta_b = max(eta_a, h_j * gain_a1 * psi_a * psi_a)
        tau_a1 = -gain_a1 * psi_a * elementary.tanh(psi_a * vth_a[i] / eta_b)  # (28b)
        tau = tau_nom[i] + tau_a1 + tau_a2  # (28)
        if cp[C_KI_A] > 0.0:  # practical integral action, held within rho_a,i
            tau += cs[CS_IA + i]
            cs[CS_IA + i] = min(rho_a, max(-rho_a, cs[CS_IA + i] - cp[C_KI_A] * k_a * vth_a[i] * h))
        out[L.CO_TAU + i] = tau


@leaf
def _attitude_errors(tinv, w0, w1, w2, gam, gc, gcd):
    """gamma_dot = Theta^-1 omega (6) (its first two components), the attitude error gamma - gamma_c
    (yaw wrapped) and its rate gamma_dot - gamma_c'."""
    gd0 = tinv[0, 0] * w0 + tinv[0, 1] * w1 + tinv[0, 2] * w2
    gd1 = tinv[1, 0] * w0 + tinv[1, 1] * w1 + tinv[1, 2] * w2
    gd2 = tinv[2, 0] * w0 + tinv[2, 1] * w1 + tinv[2, 2] * w2
    ge = (gam[0] - gc[0], gam[1] - gc[1], wrap_angle(gam[2] - gc[2]))
    ged = (gd0 - gcd[0], gd1 - gcd[1], gd2 - gcd[2])
    return gd0, gd1, ge, ged


@leaf
def _varpi(th_m, thd_m, kk, kk_d, ge, ged, gcd, gcdd, out3):
    """varpi of (27) into ``out3``: Theta (K ged + K' ge) + Theta' K ge - Theta' gamma_c' - Theta gamma_c''."""
    for i in range(3):
        acc = 0.0
        for k in range(3):
            acc += th_m[i, k] * kk[k] * ged[k]
            acc += (thd_m[i, k] * kk[k] + th_m[i, k] * kk_d[k]) * ge[k]
            acc -= thd_m[i, k] * gcd[k] + th_m[i, k] * gcdd[k]
        out3[i] = acc


@kernel
def rftc_step(x, t, ref, veh, cp, cs, h, wk, vw, out):
    """One control step of (20)-(28): the position loop (23), the thrust (20), the extraction (21),
    the command's derivatives, the barrier manifold (26), varpi (27) and the torque (28).

    Args:
        x: plant state (N_X,), see ``vtolftc.base.records``.
        t: time [s].
        ref: reference output (N_REFOUT,) at ``t``.
        veh: vehicle parameters (N_VEH,).
        cp: controller parameters (N_CTRL,).
        cs: controller state (N_CSTATE,), updated in place.
        h: control period [s], used by the derivative estimator.
        wk: scratch (4, 3, 3); vw: scratch (5, 3).
        out: controller output (N_COUT,), layout ``CO_*``.
    """
    m = veh[L.VEH_MASS]
    g = veh[L.VEH_G]
    eta0 = elementary.exp(-cp[C_ALPHA] * t)
    eta_p = max(eta0, cp[C_ETA_FLOOR_P], ETA_FLOOR)  # the boundary layer is a floor on eta
    eta_a = max(eta0, ETA_FLOOR)
    flag = 0.0

    # ---- position loop: (23), the practical limits on u_c, (20) ---------------------------
    u_c0, u_c1, u_c2 = position_loop(x, ref, cp, cs, g, eta_p, h, out)
    uc = out[L.CO_UC : L.CO_UC + 3]
    uc[0] = u_c0
    uc[1] = u_c1
    uc[2] = u_c2
    if limit_force_command(uc, cp[C_U_MAX], cp[C_U_Z_MIN], cp[C_TAN_TILT]):
        flag += L.FLAG_FORCE_LIMIT
        u_c0, u_c1, u_c2 = uc[0], uc[1], uc[2]
    u_norm = math.sqrt(u_c0 * u_c0 + u_c1 * u_c1 + u_c2 * u_c2)
    thrust = m * u_norm  # (20)

    # the measured attitude (6): Z-Y-X Euler angles of R(q)
    r = wk[0]
    quat_to_rotation(x[L.X_Q : L.X_Q + 4], r)
    gam = out[L.CO_GAMMA : L.CO_GAMMA + 3]
    rotation_to_euler(r, gam)
    phi, theta = gam[0], gam[1]

    # (21) for the yaw that is tracked: the reference's, or with the command filter the
    # filter's yaw (the measured yaw at the start)
    psi_r = ref[L.RO_PSI]
    filtered = int(cp[C_DERIV]) == DERIV_FILTERED_COMMAND
    psi_21 = psi_r
    if filtered:
        psi_21 = cs[CS_CMD + 4] if cs[CS_INIT] > 0.0 else gam[2]
    phi_c, theta_c = attitude_command(u_c0, u_c1, u_c2, u_norm, psi_21)
    if not u_c2 > 0.0:
        flag += L.FLAG_UCZ

    # ---- attitude loop -----------------------------------------------------------
    # the command tracked: (21) and psi_r themselves with estimated derivatives of (21), or all
    # three through the practical command filter with the filter's own derivatives
    if filtered:
        phi_c, theta_c, psi_c = _command_filter(cp, cs, h, phi_c, theta_c, psi_r, phi, theta, gam[2], vw)
        gc = (phi_c, theta_c, psi_c)
        gcd = (vw[0, 0], vw[0, 1], vw[0, 2])
        gcdd = (vw[1, 0], vw[1, 1], vw[1, 2])
    else:
        _estimate_derivatives(cp, cs, h, phi_c, theta_c, vw)
        gc = (phi_c, theta_c, psi_r)
        gcd = (vw[0, 0], vw[0, 1], ref[L.RO_PSI_D])
        gcdd = (vw[1, 0], vw[1, 1], ref[L.RO_PSI_DD])
    tinv = wk[3]
    theta_inverse(phi, theta, tinv)
    w0, w1, w2 = x[L.X_W], x[L.X_W + 1], x[L.X_W + 2]
    gd0, gd1, ge, ged = _attitude_errors(tinv, w0, w1, w2, gam, gc, gcd)

    # (26): s_a = ged + (c_a (I + Gamma_1) + Gamma_2) ge
    c_a = cp[C_CA]
    k1, k1_d, k_th, left = barrier_gains(theta_c, gcd[1], gcdd[1], ge[1], ged[1], c_a, cp[C_BARRIER_SAT])
    if left:
        flag += L.FLAG_BARRIER
    kk = (c_a, k1, c_a)
    kk_d = (0.0, k1_d, 0.0)
    s_a = (ged[0] + kk[0] * ge[0], ged[1] + kk[1] * ge[1], ged[2] + kk[2] * ge[2])

    th_m = wk[1]
    thd_m = wk[2]
    theta_matrix(phi, theta, th_m)
    theta_dot_matrix(phi, theta, gd0, gd1, thd_m)
    j = veh[L.VEH_J : L.VEH_J + 9]
    wxjw = gyroscopic(j, w0, w1, w2)

    varpi = vw[2]
    _varpi(th_m, thd_m, kk, kk_d, ge, ged, gcd, gcdd, varpi)  # (27)
    attitude_torque(cp, cs, j, wxjw, th_m, tinv, s_a, varpi, eta_a, h, vw[3], vw[4], out)  # (28)
    for i in range(3):
        out[L.CO_GC + i] = gc[i]
        out[L.CO_GCD + i] = gcd[i]
        out[L.CO_GCDD + i] = gcdd[i]
        out[L.CO_SA + i] = s_a[i]
    out[L.CO_T] = thrust
    out[L.CO_ETA] = eta_a
    out[L.CO_KTHETA] = k_th
    out[L.CO_THETA_E] = ge[1]
    out[L.CO_FLAG] = flag


# ---- the law's declaration (vtolftc.control.law) --------------------------------------------

KEYS = {
    "c_p": key(8.0, "float", lo=0.0, doc="c_p of s_p = c_p p_e + v_e"),
    "k_p": key(4.0, "float", lo=0.0, doc="k_p of (23a)"),
    "c_a": key(12.0, "float", lo=0.0, doc="c_a of (26)"),
    "k_a": key(12.0, "float", lo=0.0, doc="k_a of (28a)"),
    "eps_bar": key(
        0.5,
        "float",
        lo=0.0,
        lo_open=False,
        hi=SQRT3_3,
        doc="thrust efficiency bound of Assumption 1, in [0, sqrt(3)/3)",
        why="at sqrt(3)/3 = 0.57735 the gain of (23b) divides by zero, beyond it changes sign",
    ),
    "eps_bar_tau": key(
        0.8,
        "float",
        lo=0.0,
        lo_open=False,
        hi=1.0,
        doc="torque efficiency bound, in [0, 1)",
        why="at 1 the gain of (28b) divides by zero, beyond it changes sign",
    ),
    "rho_p": key((5.0, 5.0, 5.0), "vec3", lo=0.0, lo_open=False, doc="bar rho_p of Assumption 2 [m/s^2]"),
    "rho_a": key((5.0, 5.0, 5.0), "vec3", lo=0.0, lo_open=False, doc="bar rho_a of Assumption 2 [N m]"),
    "alpha": key(0.1, "float", lo=0.0, doc="eta(t) = exp(-alpha t); not given by the paper [1/s]"),
    "derivatives": key(
        "difference",
        "choice",
        choices=("filter", "difference", "filtered_command"),
        doc="estimator of gamma_c', gamma_c'': finite differences, a filter of (21), or track the filtered command",
    ),
    "filter_bandwidth": key(100.0, "float", lo=0.0, doc="natural frequency of the derivative filter [rad/s]"),
    "filter_damping": key(1.0, "float", lo=0.0, doc="damping ratio of the derivative filter"),
    "filter_yaw_rate_max": key(
        0.0,
        "float",
        lo=0.0,
        lo_open=False,
        doc="rate limit of the filtered yaw command (derivatives = 'filtered_command') [rad/s]; 0 = none",
    ),
    "on_ucz_nonpositive": key("stop", "choice", choices=("stop", "continue"), doc="what a run does when u_c,z <= 0"),
    "on_barrier_left": key(
        "stop", "choice", choices=("stop", "saturate"), doc="what a run does when |theta_e| >= k_theta in (26)"
    ),
    "barrier_saturation": key(0.99, "float", lo=0.0, hi=1.0, doc="|theta_e| / k_theta where 'saturate' holds Gamma_1"),
    "eta_floor_p": key(
        0.0, "float", lo=0.0, lo_open=False, doc="boundary layer: eta >= this in (23b)-(23c); 0 = paper"
    ),
    "thrust_max_g": key(
        0.0,
        "float",
        lo=0.0,
        lo_open=False,
        doc="|u_c| <= thrust_max_g g after (23), i.e. T_n <= thrust_max_g m g; 0 = none",
    ),
    "tilt_max": key(
        0.0,
        "float",
        lo=0.0,
        lo_open=False,
        hi=math.pi / 2,
        doc="angle of u_c from vertical <= tilt_max after (23) [rad]; 0 = none",
        why="u_c,z > 0 needs a tilt below pi/2",
    ),
    "thrust_min_g": key(
        0.0, "float", lo=0.0, lo_open=False, doc="u_c,z >= thrust_min_g g with the tilt limit (keeps (21) defined)"
    ),
    "kappa_a": key(
        0.0,
        "float",
        lo=0.0,
        lo_open=False,
        hi=1.0,
        doc="per-axis boundary layer of (28b)-(28c): (control_dt + rotor lag) slope / J_ii <= kappa_a; 0 = off",
        why="a sampled first-order loop with a per-step gain of 2 or more is unstable",
    ),
    "ki_a": key(
        0.0,
        "float",
        lo=0.0,
        lo_open=False,
        doc="integral action in (28): tau_I' = -ki_a k_a Theta s_a, |tau_I,i| <= rho_a,i [1/s]; 0 = paper",
    ),
    "ki_p": key(
        0.0,
        "float",
        lo=0.0,
        lo_open=False,
        doc="integral action in (23): u_I' = -ki_p k_p vartheta_p, |u_I,i| <= rho_p,i + eps_bar g [1/s]; 0 = paper",
    ),
    "k_a_scaling": key(
        "none",
        "choice",
        choices=("none", "inertia"),
        doc="'inertia': (28a) uses k_a lambda_max(J), k_a in 1/s; 'none': k_a as the paper [N m s]",
    ),
}


def effective_k_a(c, vehicle) -> float:
    """k_a as (28a) uses it: the paper's k_a, or k_a lambda_max(J) with ``k_a_scaling = 'inertia'``.

    The paper's own bound (34) has the rate k_bar_a = k_a / lambda_max(J); the scaled gain
    makes that rate k_a [1/s] for every airframe, so its discrete-time limit no longer
    depends on the size of J.
    """
    if c.k_a_scaling == "inertia":
        return c.k_a * float(np.linalg.eigvalsh(vehicle.J).max())
    return c.k_a


def pack(c, cp, ctx) -> None:
    """The ``[controller]`` record ``c`` as this law's parameters; ``ctx.actuators`` (model
    ``"rotors"``) adds its rotor time constant, and ``ctx.measurement_delay`` the age of the state the law
    is given (``sensors.delay``), to the time scale of the torque path that ``kappa_a`` uses: a delay
    lags the loop as a lag of the same length does at low frequency, and without it the robust terms'
    boundary layers were too thin for 5-20 ms (docs/practical.md, "A delayed measurement")."""
    cp[L.C_UCZ_STOP] = 1.0 if c.on_ucz_nonpositive == "stop" else 0.0
    cp[L.C_BARRIER_STOP] = 1.0 if c.on_barrier_left == "stop" else 0.0
    cp[C_CP] = c.c_p
    cp[C_KP] = c.k_p
    cp[C_CA] = c.c_a
    cp[C_KA] = effective_k_a(c, ctx.vehicle)
    cp[C_EPS_BAR] = c.eps_bar
    cp[C_EPS_BAR_TAU] = c.eps_bar_tau
    cp[C_RHO_P : C_RHO_P + 3] = c.rho_p
    cp[C_RHO_A : C_RHO_A + 3] = c.rho_a
    cp[C_ALPHA] = c.alpha
    cp[C_DERIV] = DERIV_CODES[c.derivatives]
    ad, bd = derivative_filter(c.filter_bandwidth, c.filter_damping, ctx.control_dt)
    cp[C_FILT_AD : C_FILT_AD + 4] = ad.ravel()
    cp[C_FILT_BD : C_FILT_BD + 2] = bd
    cp[C_FILT_WN] = c.filter_bandwidth
    cp[C_FILT_ZETA] = c.filter_damping
    cp[C_BARRIER_SAT] = 0.0 if c.on_barrier_left == "stop" else c.barrier_saturation
    g = ctx.vehicle.gravity
    cp[C_ETA_FLOOR_P] = c.eta_floor_p
    cp[C_U_MAX] = c.thrust_max_g * g
    cp[C_U_Z_MIN] = c.thrust_min_g * g
    cp[C_TAN_TILT] = math.tan(c.tilt_max) if c.tilt_max > 0.0 else 0.0
    cp[C_KAPPA_A] = c.kappa_a
    cp[C_TORQUE_PERIOD] = ctx.control_dt + rotor_lag(ctx.actuators) + ctx.measurement_delay
    cp[C_FILT_RATE] = c.filter_yaw_rate_max
    cp[C_KI_A] = c.ki_a
    cp[C_KI_P] = c.ki_p


def check(scn) -> None:
    """The practical limits of the force command that go together, and a command filter the control
    period can integrate (w_n h <= FILTER_SUBSTEPS FILTER_SUBSTEP: above, it is faster than the samples)."""
    c = scn.controller
    most = FILTER_SUBSTEPS * FILTER_SUBSTEP * (1.0 - 1e-9) / scn.sim.control_dt  # the margin: h's rounding
    if c.derivatives == "filtered_command" and c.filter_bandwidth > most:
        raise ConfigError(
            "controller.filter_bandwidth", c.filter_bandwidth,
            f"at most {most:g} rad/s at sim.control_dt = {scn.sim.control_dt:g} s (one radian a control period)",
        )  # fmt: skip
    if c.tilt_max > 0.0 and c.thrust_min_g <= 0.0:
        raise ConfigError(
            "controller.thrust_min_g", c.thrust_min_g, "a number > 0 when controller.tilt_max is set (u_c,z > 0)"
        )
    if c.thrust_max_g > 0.0 and c.thrust_min_g >= c.thrust_max_g:
        raise ConfigError(
            "controller.thrust_min_g", c.thrust_min_g, f"a number below controller.thrust_max_g = {c.thrust_max_g:g}"
        )


def size(c, raw, model, actuators, sim, plant) -> dict:
    """The practical law's vehicle-dependent keys not set in ``raw``, from the airframe (``vtolftc.control.sizing``)."""
    from .sizing import size as size_from_airframe

    return size_from_airframe(c, raw, model, actuators, sim, plant=plant)


def baseline_section(c):
    """Fig. 5's comparison: the same hierarchical law without its fault-tolerant terms:
    eps_bar = eps_bar_tau = 0 and rho_p = rho_a = 0 remove (23b), (23c), (28b), (28c)."""
    return replace(c, eps_bar=0.0, eps_bar_tau=0.0, rho_p=(0.0, 0.0, 0.0), rho_a=(0.0, 0.0, 0.0))


LAW = Law(
    name="rftc",
    description="the paper's robust fault-tolerant law (20)-(28)",
    step=rftc_step,
    params=PARAMS,
    state=STATE,
    keys=KEYS,
    pack=pack,
    check=check,
    metrics=L.LAW_METRICS,  # its output defines u_c of (23), the barrier of (26) and the force limit
    size=size,
    variants=(Variant("baseline", "(20)-(28) without fault-tolerant terms (Fig. 5)", baseline_section),),
)
