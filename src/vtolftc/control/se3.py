"""The geometric tracking controller on SE(3) (Lee, Leok, McClamroch 2010), in the form of RotorPy's
``SE3Control`` (``rotorpy/controllers/quadrotor_control.py``): same gains, same attitude error.

    F_des = m (-K_p (p - p_r) - K_d (v - v_r) + a_r + g e3)          force command, earth frame
    u1    = F_des . R e3                                             thrust along the body z axis
    b3_d  = F_des / |F_des|;  b2_d = b3_d x [cos psi_r, sin psi_r, 0] (normalised);  b1_d = b2_d x b3_d
    e_R   = vee(R_d^T R - R^T R_d) / 2;   e_w = omega - [0, 0, psi_r']
    u2    = J (-k_R e_R - k_w e_w) + omega x J omega                 torque, body frame

It has no fault-tolerant terms: a peer to compare the paper's law with. Outputs at the wrench
level, like ``rftc_step``, into the same controller output record (``records.CO_*``): the force
command F_des / m goes where (23)'s u_c goes and the Euler angles of R_d where gamma_c goes, so
the loop, the log and the metrics read every law alike. No flag is raised: the law is defined
for any F_des != 0, as RotorPy's is (F_des,z <= 0 asks for an upside-down attitude).
"""

from __future__ import annotations

from .._jit import kernel
from ..base import records as L
from ..base.schema import key
from ..model.rotation import quat_to_rotation, rotation_to_euler
from .common import body_torque, desired_rotation
from .law import Law

PARAMS = L.law_params()  # RotorPy's SE3Control gains
C_SE3_KP_POS = PARAMS.field(3)  # position gain K_p [1/s^2]
C_SE3_KD_POS = PARAMS.field(3)  # velocity gain K_d [1/s]
C_SE3_KP_ATT = PARAMS.field(1)  # attitude gain k_R [1/s^2]
C_SE3_KD_ATT = PARAMS.field(1)  # rate gain k_w [1/s]
STATE = L.law_state()  # none


@kernel
def geometric_outer_loop(x, ref, veh, cp, wk, vw, out):
    """The part of the SE(3) law the SE(3) and INDI laws share: F_des, u1, R_d, e_R, e_w.

    Writes ``out``'s CO_UC (F_des / m), CO_GC (Euler angles of R_d), CO_GAMMA, CO_SA (e_R), CO_SP
    (e_w), CO_T (u1) and clears the rest of what neither law uses. Returns the desired angular
    acceleration -k_R e_R - k_w e_w (3,) in ``vw[1]``; ``wk[0]`` holds R.
    """
    m = veh[L.VEH_MASS]
    g = veh[L.VEH_G]
    f = vw[0]
    for i in range(3):
        p_e = x[L.X_P + i] - ref[L.RO_P + i]
        v_e = x[L.X_V + i] - ref[L.RO_V + i]
        f[i] = m * (-cp[C_SE3_KP_POS + i] * p_e - cp[C_SE3_KD_POS + i] * v_e + ref[L.RO_A + i] + (g if i == 2 else 0.0))
    r = wk[0]
    quat_to_rotation(x[L.X_Q : L.X_Q + 4], r)
    u1 = f[0] * r[0, 2] + f[1] * r[1, 2] + f[2] * r[2, 2]

    rd = wk[1]  # columns b1_d, b2_d, b3_d
    desired_rotation(f[0], f[1], f[2], ref[L.RO_PSI], rd)
    # S = (R_d^T R - R^T R_d) / 2 and its vee map [-S12, S02, -S01]
    s = wk[2]
    for i in range(3):
        for j in range(3):
            a = 0.0
            b = 0.0
            for k in range(3):
                a += rd[k, i] * r[k, j]
                b += r[k, i] * rd[k, j]
            s[i, j] = 0.5 * (a - b)
    e_r = (-s[1, 2], s[0, 2], -s[0, 1])
    e_w = (x[L.X_W], x[L.X_W + 1], x[L.X_W + 2] - ref[L.RO_PSI_D])
    kr = cp[C_SE3_KP_ATT]
    kw = cp[C_SE3_KD_ATT]
    nu = vw[1]
    for i in range(3):
        nu[i] = -kr * e_r[i] - kw * e_w[i]
        out[L.CO_UC + i] = f[i] / m
        out[L.CO_GCD + i] = 0.0
        out[L.CO_GCDD + i] = 0.0
        out[L.CO_SA + i] = e_r[i]  # the attitude error e_R where rftc logs its manifold
        out[L.CO_SP + i] = e_w[i]  # the rate error e_w
    rotation_to_euler(rd, out[L.CO_GC : L.CO_GC + 3])
    rotation_to_euler(r, out[L.CO_GAMMA : L.CO_GAMMA + 3])
    out[L.CO_T] = u1
    out[L.CO_ETA] = 0.0
    out[L.CO_KTHETA] = 0.0
    out[L.CO_THETA_E] = 0.0
    out[L.CO_FLAG] = 0.0


@kernel
def se3_step(x, t, ref, veh, cp, cs, h, wk, vw, out):
    """One control step of the SE(3) law; arguments as ``rftc_step`` (``cs``, ``h`` unused)."""
    geometric_outer_loop(x, ref, veh, cp, wk, vw, out)
    body_torque(veh[L.VEH_J : L.VEH_J + 9], vw[1], x[L.X_W], x[L.X_W + 1], x[L.X_W + 2], out, L.CO_TAU)


KEYS = {
    "se3_kp_pos": key(
        (6.5, 6.5, 15.0), "vec3", lo=0.0, lo_open=False, doc="se3: position gain K_p [1/s^2] (RotorPy's default)"
    ),
    "se3_kd_pos": key(
        (4.0, 4.0, 9.0), "vec3", lo=0.0, lo_open=False, doc="se3: velocity gain K_d [1/s] (RotorPy's default)"
    ),
    "se3_kp_att": key(310.0, "float", lo=0.0, lo_open=False, doc="se3: attitude gain k_R [1/s^2] (RotorPy's)"),
    "se3_kd_att": key(57.0, "float", lo=0.0, lo_open=False, doc="se3: rate gain k_w [1/s] (RotorPy's)"),
}


def pack(c, cp, ctx) -> None:
    """The SE(3) gains of the ``[controller]`` record ``c``."""
    cp[C_SE3_KP_POS : C_SE3_KP_POS + 3] = c.se3_kp_pos
    cp[C_SE3_KD_POS : C_SE3_KD_POS + 3] = c.se3_kd_pos
    cp[C_SE3_KP_ATT] = c.se3_kp_att
    cp[C_SE3_KD_ATT] = c.se3_kd_att


LAW = Law(
    name="se3",
    description="geometric tracking on SE(3) (Lee, Leok, McClamroch 2010), as RotorPy's SE3Control; no fault tolerance",
    step=se3_step,
    params=PARAMS,
    state=STATE,
    keys=KEYS,
    pack=pack,
    outputs={"e_R": "s_a", "e_w": "s_p"},
)
