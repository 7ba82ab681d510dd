"""Plant (4)-(7), actuator faults (8)-(9) and (12)-(14), and the fixed-step RK4 integrator.

The plant state is ``x = [p, v, q, omega]`` (13,), see ``vtolftc.layout``: position and
velocity in the earth frame (z up), the body-to-earth unit quaternion (scalar first) and the
body rates. Thrust acts along body z. The disturbance force d_f is in the earth frame (5),
the disturbance torque d_tau in the body frame (7).

The control (T_n, tau_n) is held over each control period; faults and disturbances are
functions of time evaluated at every Runge-Kutta stage.
"""

from __future__ import annotations

import math

from . import layout as L
from ._jit import kernel
from .rotation import quat_to_rotation
from .signals import eval_channels


@kernel
def plant_derivative(x, thrust, tau, d_f, d_tau, veh, r_work, out):
    """dx/dt of (4)-(7) for applied thrust T_bar and torque tau_bar, into ``out`` (13,).

    (4) p' = v;  (5) m v' = -m g e3 + T_bar R e3 + d_f;
    (6) as the quaternion kinematics q' = q (x) [0, omega] / 2;  (7) J w' = -w x J w + tau + d_tau.
    """
    m = veh[L.VEH_MASS]
    g = veh[L.VEH_G]
    quat_to_rotation(x[L.X_Q : L.X_Q + 4], r_work)
    out[0] = x[3]
    out[1] = x[4]
    out[2] = x[5]
    out[3] = (thrust * r_work[0, 2] + d_f[0]) / m
    out[4] = (thrust * r_work[1, 2] + d_f[1]) / m
    out[5] = (thrust * r_work[2, 2] + d_f[2]) / m - g
    qw, qx, qy, qz = x[6], x[7], x[8], x[9]
    wx, wy, wz = x[10], x[11], x[12]
    out[6] = 0.5 * (-qx * wx - qy * wy - qz * wz)
    out[7] = 0.5 * (qw * wx + qy * wz - qz * wy)
    out[8] = 0.5 * (qw * wy - qx * wz + qz * wx)
    out[9] = 0.5 * (qw * wz + qx * wy - qy * wx)
    j = veh[L.VEH_J : L.VEH_J + 9]
    jw0 = j[0] * wx + j[1] * wy + j[2] * wz
    jw1 = j[3] * wx + j[4] * wy + j[5] * wz
    jw2 = j[6] * wx + j[7] * wy + j[8] * wz
    m0 = -(wy * jw2 - wz * jw1) + tau[0] + d_tau[0]
    m1 = -(wz * jw0 - wx * jw2) + tau[1] + d_tau[1]
    m2 = -(wx * jw1 - wy * jw0) + tau[2] + d_tau[2]
    ji = veh[L.VEH_JINV : L.VEH_JINV + 9]
    out[10] = ji[0] * m0 + ji[1] * m1 + ji[2] * m2
    out[11] = ji[3] * m0 + ji[4] * m1 + ji[5] * m2
    out[12] = ji[6] * m0 + ji[7] * m1 + ji[8] * m2


@kernel
def mix(f, arm, anti, out):
    """(12): rotor thrusts f (4,) to [T, tau_x, tau_y, tau_z] into ``out`` (4,)."""
    out[0] = f[0] + f[1] + f[2] + f[3]
    out[1] = arm * (f[3] - f[1])
    out[2] = arm * (f[0] - f[2])
    out[3] = anti * (f[0] - f[1] + f[2] - f[3])


@kernel
def unmix(thrust, tau, arm, anti, out):
    """Inverse of (12): the rotor thrusts (4,) that produce T and tau exactly, no limits."""
    a = 0.25 * thrust
    bx = 0.5 * tau[0] / arm
    by = 0.5 * tau[1] / arm
    bz = 0.25 * tau[2] / anti
    out[0] = a + by + bz
    out[1] = a - bx - bz
    out[2] = a - by + bz
    out[3] = a + bx - bz


@kernel
def applied_wrench(thrust_n, tau_n, sig, veh, rotor_stage, rotor_out, wrench_out):
    """The wrench the body receives for the desired (T_n, tau_n) under the faults in ``sig``.

    With ``rotor_stage`` the desired wrench is split over the rotors by the inverse of (12),
    each rotor is faulted as in (13)-(14), f_j = (1 - eps_j) f_j,n + f_j,d, and the rotor
    thrusts are mixed back by (12). Then the wrench-level faults act:
    (8) T_bar = (1 - eps) T_n + T_d,  (9) tau_bar = (I - Upsilon) tau_n + tau_d.
    ``wrench_out`` (4,) receives [T_bar, tau_bar]; ``rotor_out`` (4,) the rotor thrusts.
    """
    t_n = thrust_n
    tx, ty, tz = tau_n[0], tau_n[1], tau_n[2]
    if rotor_stage:
        arm = veh[L.VEH_ARM]
        anti = veh[L.VEH_ANTI_TORQUE]
        unmix(thrust_n, tau_n, arm, anti, rotor_out)
        for k in range(4):
            rotor_out[k] = (1.0 - sig[L.CH_ROTOR_EPS + k]) * rotor_out[k] + sig[L.CH_ROTOR_BIAS + k]
        mix(rotor_out, arm, anti, wrench_out)
        t_n, tx, ty, tz = wrench_out[0], wrench_out[1], wrench_out[2], wrench_out[3]
    else:
        for k in range(4):
            rotor_out[k] = 0.0
    wrench_out[0] = (1.0 - sig[L.CH_EPS]) * t_n + sig[L.CH_T_D]
    wrench_out[1] = (1.0 - sig[L.CH_EPS_TAU + 0]) * tx + sig[L.CH_TAU_D + 0]
    wrench_out[2] = (1.0 - sig[L.CH_EPS_TAU + 1]) * ty + sig[L.CH_TAU_D + 1]
    wrench_out[3] = (1.0 - sig[L.CH_EPS_TAU + 2]) * tz + sig[L.CH_TAU_D + 2]


@kernel
def no_user_disturbance(t, x, out):
    """The default user disturbance: none. ``out`` (6,) = [d_f (earth), d_tau (body)]."""
    for i in range(6):
        out[i] = 0.0


@kernel
def stage_inputs(
    t, h, reuse_first, thrust_n, tau_n, bank_terms, bank_start, bank_onset, bank_since, veh, rotor_stage, sig, wrench, rotor
):
    """Signals and applied wrench at the three RK4 stage times t, t + h/2, t + h.

    With ``reuse_first`` the signals at t are taken from ``sig[2]`` as the previous step
    left them (its t + h is this step's t), so each step evaluates the signals twice, not three
    times. The applied wrench is always recomputed: the command may have changed at t.
    """
    for i in range(3):
        if i == 0 and reuse_first:
            for c in range(sig.shape[1]):
                sig[0, c] = sig[2, c]
        else:
            eval_channels(bank_terms, bank_start, bank_onset, bank_since, t + 0.5 * h * i, sig[i])
    for i in range(3):
        applied_wrench(thrust_n, tau_n, sig[i], veh, rotor_stage, rotor[i], wrench[i])


@kernel
def rk4_stage_offset(s):
    """Fraction of the step at which classical RK4 stage ``s`` (0..3) is evaluated: 0, 1/2, 1/2, 1."""
    return 0.0 if s == 0 else (0.5 if s < 3 else 1.0)


@kernel
def rk4_stage_state(x, ks, s, h, xs):
    """The state at which RK4 stage ``s`` (0..3) evaluates the derivative, into ``xs``."""
    c = rk4_stage_offset(s)
    for i in range(L.N_X):
        xs[i] = x[i] + c * h * ks[s - 1, i] if s > 0 else x[i]


@kernel
def rk4_stage_disturbance(sig, s, dist):
    """The scenario's disturbance at RK4 stage ``s`` from the signals at t, t + h/2, t + h."""
    w = 0 if s == 0 else (1 if s < 3 else 2)  # index of t, t + h/2, t + h
    for i in range(3):
        dist[i] = sig[w, L.CH_D_F + i]
        dist[3 + i] = sig[w, L.CH_D_TAU + i]
    return w


@kernel
def rk4_combine(x, ks, h):
    """x += h/6 (k1 + 2 k2 + 2 k3 + k4), then renormalise the quaternion."""
    for i in range(L.N_X):
        x[i] += h / 6.0 * (ks[0, i] + 2.0 * ks[1, i] + 2.0 * ks[2, i] + ks[3, i])
    qn = math.sqrt(x[6] * x[6] + x[7] * x[7] + x[8] * x[8] + x[9] * x[9])
    for i in range(6, 10):
        x[i] /= qn


@kernel
def rk4_step(x, h, veh, sig, wrench, ks, xs, r_work, dist):
    """Advance ``x`` in place by one classical RK4 step of length ``h`` (no user disturbance).

    ``sig`` and ``wrench`` hold the signals and applied wrench at t, t + h/2, t + h
    (``stage_inputs``). The runner's loop does the same stages with a user disturbance added.
    """
    for s in range(4):
        rk4_stage_state(x, ks, s, h, xs)
        w = rk4_stage_disturbance(sig, s, dist)
        plant_derivative(xs, wrench[w, 0], wrench[w, 1:4], dist[0:3], dist[3:6], veh, r_work, ks[s])
    rk4_combine(x, ks, h)
