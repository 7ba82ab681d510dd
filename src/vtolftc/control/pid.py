"""A PX4-style cascade (``mc_pos_control``, ``mc_att_control``, ``mc_rate_control``), in physical units::

    position P:     v_sp = v_r + K_p (p_r - p)
    velocity PID:   a_sp = a_r + K_v (v_sp - v) + K_i int(v_sp - v) dt      (integration stops while the
                    thrust vector is limited: anti-windup), then F = m (a_sp + g e3) with its tilt from
                    vertical limited to ``pid_tilt_max``; thrust u1 = F . R e3 (as the SE(3) law)
    attitude P:     the desired attitude of F and psi_r, reached with tilt priority (Brescianini,
                    Hehn, D'Andrea 2013, as PX4's AttitudeControl): the reduced attitude that aligns
                    the thrust axis first, then only ``pid_yaw_weight`` of the remaining yaw;
                    omega_sp = 2 K_att sign(q_e,w) q_e,xyz (+ the yaw rate of the reference)
    rate PI:        tau = J (K_w (omega_sp - omega) + K_wi int(omega_sp - omega) dt) + omega x J omega

PX4 writes its gains for normalised thrust and torque; here they are physical (1/s, 1/s^2), so one
set of gains means the same on every airframe. No fault tolerance beyond what the integrators give.
State (``cs``, ``CS_PID*`` below): the velocity and rate integrators.
"""

from __future__ import annotations

import math

from .._jit import kernel
from ..base import elementary
from ..base import records as L
from ..base.schema import key
from ..model.rotation import euler_quat, quat_to_rotation, rotation_to_euler
from .common import body_torque, desired_rotation
from .law import Law

PARAMS = L.law_params()  # physical gains
C_PID_KP_POS = PARAMS.field(3)  # position P [1/s]
C_PID_KP_VEL = PARAMS.field(3)  # velocity P [1/s]
C_PID_KI_VEL = PARAMS.field(3)  # velocity I [1/s^2]
C_PID_KP_ATT = PARAMS.field(3)  # attitude P [1/s]
C_PID_KP_RATE = PARAMS.field(3)  # rate P [1/s]
C_PID_KI_RATE = PARAMS.field(3)  # rate I [1/s^2]
C_PID_TILT = PARAMS.field(1)  # tilt limit of the thrust vector [rad]
C_PID_YAW_W = PARAMS.field(1)  # share of the yaw error the attitude P corrects at once (tilt priority)
STATE = L.law_state()
CS_PID_INIT = STATE.field(1)  # 0 before its first step
CS_PID_VI = STATE.field(3)  # velocity error integrator
CS_PID_WI = STATE.field(3)  # rate error integrator


@kernel
def _qmul(a0, a1, a2, a3, b0, b1, b2, b3):
    return (
        a0 * b0 - a1 * b1 - a2 * b2 - a3 * b3,
        a0 * b1 + a1 * b0 + a2 * b3 - a3 * b2,
        a0 * b2 - a1 * b3 + a2 * b0 + a3 * b1,
        a0 * b3 + a1 * b2 - a2 * b1 + a3 * b0,
    )


@kernel
def pid_step(x, t, ref, veh, cp, cs, h, wk, vw, out):
    """One control step of the cascade; arguments as ``rftc_step``."""
    m = veh[L.VEH_MASS]
    g = veh[L.VEH_G]
    first = cs[CS_PID_INIT] == 0.0
    if first:
        for i in range(6):
            cs[CS_PID_VI + i] = 0.0  # velocity (3) and rate (3) integrators
    a = vw[0]
    for i in range(3):
        v_sp = ref[L.RO_V + i] + cp[C_PID_KP_POS + i] * (ref[L.RO_P + i] - x[L.X_P + i])
        e_v = v_sp - x[L.X_V + i]
        a[i] = ref[L.RO_A + i] + cp[C_PID_KP_VEL + i] * e_v + cp[C_PID_KI_VEL + i] * cs[CS_PID_VI + i]
        vw[1, i] = e_v
    # thrust vector and its tilt limit
    fz = m * (a[2] + g)
    fx = m * a[0]
    fy = m * a[1]
    limited = False
    if fz < 0.1 * m * g:
        fz = 0.1 * m * g
        limited = True
    hxy = math.sqrt(fx * fx + fy * fy)
    hmax = elementary.tan(cp[C_PID_TILT]) * fz
    if hxy > hmax:
        fx *= hmax / hxy
        fy *= hmax / hxy
        limited = True
    if not limited:  # anti-windup: no integration while the thrust vector is limited
        for i in range(3):
            cs[CS_PID_VI + i] += vw[1, i] * h
    r = wk[0]
    quat_to_rotation(x[L.X_Q : L.X_Q + 4], r)
    u1 = fx * r[0, 2] + fy * r[1, 2] + fz * r[2, 2]

    # desired attitude: b3_d along F, yaw psi_r (as the SE(3) law), as a quaternion
    rd = wk[1]
    b3 = desired_rotation(fx, fy, fz, ref[L.RO_PSI], rd)
    gd = out[L.CO_GC : L.CO_GC + 3]
    rotation_to_euler(rd, gd)
    d0, d1, d2, d3 = euler_quat(gd[0], gd[1], gd[2])
    q0, q1, q2, q3 = x[L.X_Q], x[L.X_Q + 1], x[L.X_Q + 2], x[L.X_Q + 3]
    # tilt priority: the shortest rotation taking the current thrust axis R e3 to b3_d, applied to q
    ez = (r[0, 2], r[1, 2], r[2, 2])
    cx = (ez[1] * b3[2] - ez[2] * b3[1], ez[2] * b3[0] - ez[0] * b3[2], ez[0] * b3[1] - ez[1] * b3[0])
    dot = ez[0] * b3[0] + ez[1] * b3[1] + ez[2] * b3[2]
    w_red = 1.0 + dot
    if w_red > 1e-6:
        n = math.sqrt(w_red * w_red + cx[0] * cx[0] + cx[1] * cx[1] + cx[2] * cx[2])
        rq = (w_red / n, cx[0] / n, cx[1] / n, cx[2] / n)  # earth-frame rotation ez -> b3_d
        r0, r1, r2, r3 = _qmul(rq[0], rq[1], rq[2], rq[3], q0, q1, q2, q3)
        # the yaw left: q_mix = q_red^-1 q_d, of which only pid_yaw_weight is taken
        m0, m1, m2, m3 = _qmul(r0, -r1, -r2, -r3, d0, d1, d2, d3)
        if m0 < 0.0:
            m0, m3 = -m0, -m3
        yw = cp[C_PID_YAW_W]
        ang = yw * elementary.atan2(m3, m0)  # half the yaw angle, weighted (q_mix is a rotation about z)
        d0, d1, d2, d3 = _qmul(r0, r1, r2, r3, elementary.cos(ang), 0.0, 0.0, elementary.sin(ang))
    e0, e1, e2, e3 = _qmul(q0, -q1, -q2, -q3, d0, d1, d2, d3)  # q_e = q^-1 q_d
    sg = 1.0 if e0 >= 0.0 else -1.0
    w_sp = (
        2.0 * cp[C_PID_KP_ATT + 0] * sg * e1,
        2.0 * cp[C_PID_KP_ATT + 1] * sg * e2,
        2.0 * cp[C_PID_KP_ATT + 2] * sg * e3,
    )
    # the reference's yaw rate, from the earth z axis into the body frame (R^T e3 psi_r')
    yr = ref[L.RO_PSI_D]
    w_sp = (w_sp[0] + r[2, 0] * yr, w_sp[1] + r[2, 1] * yr, w_sp[2] + r[2, 2] * yr)

    w0, w1, w2 = x[L.X_W], x[L.X_W + 1], x[L.X_W + 2]
    e_w = (w_sp[0] - w0, w_sp[1] - w1, w_sp[2] - w2)
    acc = vw[1]
    for i in range(3):
        acc[i] = cp[C_PID_KP_RATE + i] * e_w[i] + cp[C_PID_KI_RATE + i] * cs[CS_PID_WI + i]
        cs[CS_PID_WI + i] += e_w[i] * h
    body_torque(veh[L.VEH_J : L.VEH_J + 9], acc, w0, w1, w2, out, L.CO_TAU)
    for i in range(3):
        out[L.CO_SA + i] = e_w[i]  # the rate error where rftc logs its manifold
        out[L.CO_GCD + i] = w_sp[i]  # the rate setpoint
        out[L.CO_GCDD + i] = 0.0
    out[L.CO_UC] = fx / m
    out[L.CO_UC + 1] = fy / m
    out[L.CO_UC + 2] = fz / m
    out[L.CO_SP] = 2.0 * sg * e1  # the attitude error q_e as a rotation vector (small angles)
    out[L.CO_SP + 1] = 2.0 * sg * e2
    out[L.CO_SP + 2] = 2.0 * sg * e3
    rotation_to_euler(r, out[L.CO_GAMMA : L.CO_GAMMA + 3])
    out[L.CO_T] = u1
    out[L.CO_ETA] = 0.0
    out[L.CO_KTHETA] = 0.0
    out[L.CO_THETA_E] = 0.0
    out[L.CO_FLAG] = float(L.FLAG_FORCE_LIMIT) if limited else 0.0
    cs[CS_PID_INIT] = 1.0


KEYS = {
    "pid_kp_pos": key((0.95, 0.95, 1.0), "vec3", lo=0.0, lo_open=False, doc="pid: position P [1/s] (PX4's MPC_*_P)"),
    "pid_kp_vel": key((3.0, 3.0, 4.0), "vec3", lo=0.0, lo_open=False, doc="pid: velocity P [1/s]"),
    "pid_ki_vel": key((1.0, 1.0, 2.0), "vec3", lo=0.0, lo_open=False, doc="pid: velocity I [1/s^2]"),
    "pid_kp_att": key((6.5, 6.5, 2.8), "vec3", lo=0.0, lo_open=False, doc="pid: attitude P [1/s] (PX4's MC_*_P)"),
    "pid_kp_rate": key((25.0, 25.0, 10.0), "vec3", lo=0.0, lo_open=False, doc="pid: rate P [1/s]"),
    "pid_ki_rate": key((10.0, 10.0, 5.0), "vec3", lo=0.0, lo_open=False, doc="pid: rate I [1/s^2]"),
    "pid_tilt_max": key(
        0.7854, "float", lo=0.0, hi=1.5, doc="pid: tilt limit of the thrust vector [rad] (PX4's 45 deg)"
    ),
    "pid_yaw_weight": key(
        0.4, "float", lo=0.0, hi=1.0, hi_open=False, doc="pid: tilt priority, share of the yaw error (PX4's 0.4)"
    ),
}


def pack(c, cp, ctx) -> None:
    """The cascade's gains and limits of the ``[controller]`` record ``c``."""
    for name, at in (
        ("pid_kp_pos", C_PID_KP_POS), ("pid_kp_vel", C_PID_KP_VEL), ("pid_ki_vel", C_PID_KI_VEL),
        ("pid_kp_att", C_PID_KP_ATT), ("pid_kp_rate", C_PID_KP_RATE), ("pid_ki_rate", C_PID_KI_RATE),
    ):  # fmt: skip
        cp[at : at + 3] = getattr(c, name)
    cp[C_PID_TILT] = c.pid_tilt_max
    cp[C_PID_YAW_W] = c.pid_yaw_weight


LAW = Law(
    name="pid",
    description="PX4-style cascade: position P, velocity PI with anti-windup, tilt-priority attitude P, rate PI",
    step=pid_step,
    params=PARAMS,
    state=STATE,
    keys=KEYS,
    pack=pack,
    outputs={"e_w": "s_a", "e_q": "s_p"},  # rate error; attitude error as a rotation vector
    metrics=("force_limit_fraction",),  # its tilt limit sets FLAG_FORCE_LIMIT
)
