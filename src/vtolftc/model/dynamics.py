"""Plant (4)-(7), actuator faults (8)-(9) and (12)-(14), and the fixed-step RK4 integrator.

The plant state is ``x = [p, v, q, omega]`` (13,), see ``vtolftc.base.records``: position and
velocity in the earth frame (z up), the body-to-earth unit quaternion (scalar first) and the
body rates. Thrust acts along body z; tilted rotors (``vehicle.rotor_axes``) add their body-x/y
push where the rotor stage makes their thrusts. The disturbance force d_f is in the earth frame (5),
the disturbance torque d_tau in the body frame (7).

The control (T_n, tau_n) is held over each control period; faults and disturbances are
functions of time evaluated at every Runge-Kutta stage.
"""

from __future__ import annotations

import math

from .._jit import leaf
from ..base import records as L
from .actuators import lateral_push, mix_vehicle, rotor_thrusts
from .rotation import quat_to_rotation
from .signals import eval_channels

MR = L.MAX_ROTORS


@leaf
def plant_derivative(x, thrust, tau, rotor, d_f, d_tau, veh, r_work, out):
    """dx/dt of (4)-(7) for applied thrust T_bar and torque tau_bar, into ``out`` (13,).

    (4) p' = v;  (5) m v' = -m g e3 + T_bar R e3 + d_f;
    (6) as the quaternion kinematics q' = q (x) [0, omega] / 2;  (7) J w' = -w x J w + tau + d_tau,
    to which a spinning vehicle's two terms add where the vehicle has them (both off in the paper):
    the body's rotational drag -(k1_i w_i + k2_i |w_i| w_i) per axis (``vehicle.rate_drag_*``) and
    the rotors' gyroscopic torque -w x h, h = sum_j g_j sqrt(f_j) their angular momentum at the
    thrusts ``rotor`` (MAX_ROTORS,) they produce (``vtolftc.model.airframe.gyro_vectors``).
    Tilted rotors also push along body x and y: (5) takes R [f_x, f_y, T_bar], (f_x, f_y) =
    sum_j f_j (n_j,x, n_j,y) at those thrusts (``actuators.lateral_push``; zero at hover for a symmetric
    cant, not after a rotor is lost). The wrench-level faults (8)-(9) act on T_bar and tau only.
    """
    m = veh[L.VEH_MASS]
    g = veh[L.VEH_G]
    extra = veh[L.VEH_PLANT_TERMS] != 0.0  # any term below beyond (4)-(7): one test for a vehicle with none
    quat_to_rotation(x[L.X_Q : L.X_Q + 4], r_work)
    p, v, q, w = L.X_P, L.X_V, L.X_Q, L.X_W
    out[p] = x[v]
    out[p + 1] = x[v + 1]
    out[p + 2] = x[v + 2]
    if extra and veh[L.VEH_LATERAL_ON] != 0.0:  # tilted rotors: their body-x/y push, R [fx, fy, T]
        fx, fy = lateral_push(rotor, veh)
        out[v] = (fx * r_work[0, 0] + fy * r_work[0, 1] + thrust * r_work[0, 2] + d_f[0]) / m
        out[v + 1] = (fx * r_work[1, 0] + fy * r_work[1, 1] + thrust * r_work[1, 2] + d_f[1]) / m
        out[v + 2] = (fx * r_work[2, 0] + fy * r_work[2, 1] + thrust * r_work[2, 2] + d_f[2]) / m - g
    else:
        out[v] = (thrust * r_work[0, 2] + d_f[0]) / m
        out[v + 1] = (thrust * r_work[1, 2] + d_f[1]) / m
        out[v + 2] = (thrust * r_work[2, 2] + d_f[2]) / m - g
    qw, qx, qy, qz = x[q], x[q + 1], x[q + 2], x[q + 3]
    wx, wy, wz = x[w], x[w + 1], x[w + 2]
    out[q] = 0.5 * (-qx * wx - qy * wy - qz * wz)
    out[q + 1] = 0.5 * (qw * wx + qy * wz - qz * wy)
    out[q + 2] = 0.5 * (qw * wy - qx * wz + qz * wx)
    out[q + 3] = 0.5 * (qw * wz + qx * wy - qy * wx)
    j = veh[L.VEH_J : L.VEH_J + 9]
    jw0 = j[0] * wx + j[1] * wy + j[2] * wz
    jw1 = j[3] * wx + j[4] * wy + j[5] * wz
    jw2 = j[6] * wx + j[7] * wy + j[8] * wz
    m0 = -(wy * jw2 - wz * jw1) + tau[0] + d_tau[0]
    m1 = -(wz * jw0 - wx * jw2) + tau[1] + d_tau[1]
    m2 = -(wx * jw1 - wy * jw0) + tau[2] + d_tau[2]
    if extra:
        if veh[L.VEH_RATE_DRAG_ON] != 0.0:
            kl = veh[L.VEH_RATE_DRAG_LIN : L.VEH_RATE_DRAG_LIN + 3]
            kq = veh[L.VEH_RATE_DRAG_QUAD : L.VEH_RATE_DRAG_QUAD + 3]
            m0 -= (kl[0] + kq[0] * abs(wx)) * wx
            m1 -= (kl[1] + kq[1] * abs(wy)) * wy
            m2 -= (kl[2] + kq[2] * abs(wz)) * wz
        if veh[L.VEH_GYRO_ON] != 0.0:
            h0 = 0.0
            h1 = 0.0
            h2 = 0.0
            gy = L.VEH_GYRO
            for r in range(int(veh[L.VEH_N_ROTORS])):
                om = math.sqrt(max(rotor[r], 0.0))
                h0 += veh[gy + r] * om
                h1 += veh[gy + MR + r] * om
                h2 += veh[gy + 2 * MR + r] * om
            m0 -= wy * h2 - wz * h1
            m1 -= wz * h0 - wx * h2
            m2 -= wx * h1 - wy * h0
    ji = veh[L.VEH_JINV : L.VEH_JINV + 9]
    out[w] = ji[0] * m0 + ji[1] * m1 + ji[2] * m2
    out[w + 1] = ji[3] * m0 + ji[4] * m1 + ji[5] * m2
    out[w + 2] = ji[6] * m0 + ji[7] * m1 + ji[8] * m2


@leaf
def applied_wrench(thrust_n, tau_n, rotor, sig, veh, rotor_stage, wrench_out):
    """The wrench [T_bar, tau_bar] (4,) the body receives, into ``wrench_out``.

    With a rotor stage the rotor thrusts ``rotor`` (n,), faulted as in (13)-(14)
    (``vtolftc.model.actuators.rotor_thrusts``), are mixed by (12) (any airframe: its effectiveness
    matrix, ``vtolftc.model.airframe``); without one the desired
    (T_n, tau_n) is used as it is. Then the wrench-level faults act:
    (8) T_bar = (1 - eps) T_n + T_d,  (9) tau_bar = (I - Upsilon) tau_n + tau_d.
    """
    t_n = thrust_n
    tx, ty, tz = tau_n[0], tau_n[1], tau_n[2]
    if rotor_stage:
        mix_vehicle(rotor, veh, wrench_out)
        t_n, tx, ty, tz = wrench_out[0], wrench_out[1], wrench_out[2], wrench_out[3]
    wrench_out[0] = (1.0 - sig[L.CH_EPS]) * t_n + sig[L.CH_T_D]
    wrench_out[1] = (1.0 - sig[L.CH_EPS_TAU + 0]) * tx + sig[L.CH_TAU_D + 0]
    wrench_out[2] = (1.0 - sig[L.CH_EPS_TAU + 1]) * ty + sig[L.CH_TAU_D + 1]
    wrench_out[3] = (1.0 - sig[L.CH_EPS_TAU + 2]) * tz + sig[L.CH_TAU_D + 2]


@leaf
def stage_time(k, h, half_steps):
    """Time of step ``k`` plus ``half_steps`` half steps: (2k + half_steps) (h/2).

    One rounding only (h/2 is exact), so a step's t + h is exactly the next step's t (k h plus
    h, rounded twice, can differ from (k + 1) h in the last bit): the signals reused from the
    previous step and the fault onsets compared with both times agree.
    """
    return (2 * k + half_steps) * (0.5 * h)


@leaf
def stage_signals(k, reuse, h, terms, start, onset, since, n_ch, sig):
    """The signals at the RK4 stage times of step ``k``, t, t + h/2, t + h, into ``sig`` (3, N_CH).

    ``terms, start, onset, since`` are the signal bank, of which the first ``n_ch`` channels are
    evaluated (``SignalBank.head``); the others stay as they are (0). With ``reuse`` (every step but
    the first of a loop segment) the signals at t are taken from ``sig[2]`` as the previous step left
    them: its t + h is this step's t, exactly (``stage_time``), so the value is the one a fresh
    evaluation gives, and each step evaluates the signals twice, not three times.
    """
    for i in range(3):
        if i == 0 and reuse:
            for c in range(n_ch):
                sig[0, c] = sig[2, c]
        else:
            eval_channels(terms, start, onset, since, n_ch, stage_time(k, h, i), sig[i])


@leaf
def stage_wrench(k, h, thrust_n, tau_n, veh, rotor_stage, f_cmd, f_act, decay, rf, held, sig, wrench, rotor):
    """The rotor thrusts and the applied wrench at the RK4 stage times of step ``k`` under the signals
    ``sig`` (``stage_signals``), into ``rotor`` (3, MAX_ROTORS) and ``wrench`` (3, 4).

    ``f_cmd, f_act, decay (2, 3), rf, held`` are the rotors: their held command, their thrust at t,
    the lag factors spinning up and down at each stage time, the fault modes and the held values
    (``vtolftc.model.actuators``). Recomputed at every step: the command may have changed.
    """
    if rotor_stage:
        for i in range(3):
            rotor_thrusts(f_cmd, f_act, decay[0, i], decay[1, i], stage_time(k, h, i), sig[i], rf, held, veh, rotor[i])
    for i in range(3):
        applied_wrench(thrust_n, tau_n, rotor[i], sig[i], veh, rotor_stage, wrench[i])


@leaf
def rk4_stage_half_steps(s):
    """Half steps into the step at which classical RK4 stage ``s`` (0..3) is evaluated: 0, 1, 1, 2."""
    return 0 if s == 0 else (1 if s < 3 else 2)


@leaf
def rk4_stage_state(x, ks, s, h, xs):
    """The state at which RK4 stage ``s`` (0..3) evaluates the derivative, into ``xs``."""
    c = 0.5 * rk4_stage_half_steps(s)
    for i in range(L.N_X):
        xs[i] = x[i] + c * h * ks[s - 1, i] if s > 0 else x[i]


@leaf
def rk4_stage_disturbance(sig, s, dist):
    """The scenario's disturbance at RK4 stage ``s`` from the signals at t, t + h/2, t + h."""
    w = rk4_stage_half_steps(s)  # index of t, t + h/2, t + h in ``sig``
    for i in range(3):
        dist[i] = sig[w, L.CH_D_F + i]
        dist[3 + i] = sig[w, L.CH_D_TAU + i]
    return w


@leaf
def rk4_combine(x, ks, h):
    """x += h/6 (k1 + 2 k2 + 2 k3 + k4), then renormalise the quaternion."""
    for i in range(L.N_X):
        x[i] += h / 6.0 * (ks[0, i] + 2.0 * ks[1, i] + 2.0 * ks[2, i] + ks[3, i])
    q = L.X_Q
    qn = math.sqrt(x[q] * x[q] + x[q + 1] * x[q + 1] + x[q + 2] * x[q + 2] + x[q + 3] * x[q + 3])
    for i in range(q, q + 4):
        x[i] /= qn


@leaf
def rk4_step(x, h, veh, sig, wrench, rotor, ks, xs, r_work, dist):
    """Advance ``x`` in place by one classical RK4 step of length ``h`` (no user disturbance).

    ``sig``, ``wrench`` and ``rotor`` hold the signals, the applied wrench and the rotor thrusts at
    t, t + h/2, t + h (``stage_signals``, ``stage_wrench``). The runner's loop does the same stages with a user
    disturbance added.
    """
    for s in range(4):
        rk4_stage_state(x, ks, s, h, xs)
        w = rk4_stage_disturbance(sig, s, dist)
        plant_derivative(xs, wrench[w, 0], wrench[w, 1:4], rotor[w], dist[0:3], dist[3:6], veh, r_work, ks[s])
    rk4_combine(x, ks, h)
