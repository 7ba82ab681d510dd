"""L1 adaptive augmentation of the geometric SE(3) law (Wu, Cheng, Zhao, Gahlawat, Ackerman,
Lakshmanan, Yang, Yu, Hovakimyan, "L1Quad: L1 Adaptive Augmentation of Geometric Control for
Agile Quadrotors with Performance Guarantees", 2023): the adaptive peer of fault-tolerant laws.

The baseline is the SE(3) law of ``se3.py`` (its gains, ``controller.se3_*``): u_b = [f_b; M_b],
thrust along body z [N] and body torque [N m]. The L1 part estimates, at the control period T_s,
what acts on the translational and rotational dynamics beyond the nominal model, and cancels the
matched part of it within the bandwidth of a low-pass filter. With z = [v; omega] (earth-frame
velocity, body rates), z up:

    z'  = f(z) + B(R) (u + sigma_m) + B_perp(R) sigma_um
    f   = [-g e3;  -J^-1 (omega x J omega)]
    B   = [R e3 / m, 0;  0, J^-1]            (6 x 4, u = [f; M])
    B_perp = [R e1 / m, R e2 / m;  0, 0]     (6 x 2: forces across the thrust axis, unmatched)

State predictor, with A_s = -diag(lambda_v I3, lambda_w I3) Hurwitz and z~ = z^ - z:

    z^' = f(z) + B (u + sigma^_m) + B_perp sigma^_um + A_s z~

Piecewise-constant adaptation law (sampling T_s = sim.control_dt):

    Phi = A_s^-1 (e^{A_s T_s} - I),   mu = e^{A_s T_s} z~,   [sigma^_m; sigma^_um] = -[B B_perp]^-1 Phi^-1 mu

with A_s diagonal, Phi^-1 mu = k z~ per channel, k = lambda e^{-lambda T_s} / (1 - e^{-lambda T_s}).
Control law: u = u_b + u_ad, u_ad = -C(s) sigma^_m, with C(s) first-order low-pass filters of
cutoff ``l1_cutoff_force`` on the thrust channel and ``l1_cutoff_moment`` on the three moments,
discretised exactly at T_s (by default from the rotor lag: ``cutoffs``). The unmatched estimate sigma^_um is estimated (the predictor needs
it) but cannot be cancelled by thrust and torque.

What the paper leaves to the implementation, and what is done here:

* The predictor is advanced by one explicit Euler step of T_s per control step with the input
  actually sent (u = u_b + u_ad), from z^ = z at the first step. Since [B B_perp] sigma^ = -k z~
  exactly, the predictor's uncertainty term is computed as -k z~ (no matrix inverse).
* With rotor limits (``actuators.model = "rotors"``) the law's ``allocated`` hook takes back from
  the predictor the part of u the allocator cut (as INDI's actuator feedback does), so that
  saturation is not learnt as an uncertainty and u_ad does not wind up. The rotor lag is not
  modelled: it is part of what the estimate absorbs.
* The output record is the SE(3) law's (e_R in ``CO_SA``, e_w in ``CO_SP``, read as ``"e_R"``,
  ``"e_w"``); ``CO_T`` and ``CO_TAU`` hold the augmented command.
"""

from __future__ import annotations

import math

from .._jit import kernel
from ..base import records as L
from ..base.records import Record
from ..base.schema import key
from . import se3
from .common import body_torque, gyroscopic, rotor_lag
from .law import Law
from .se3 import geometric_outer_loop

PARAMS = Record(se3.PARAMS.size)  # the SE(3) gains (the baseline), then the L1 part's
C_L1_LAM_V = PARAMS.field(1)  # lambda_v of A_s, velocity channels [1/s]
C_L1_LAM_W = PARAMS.field(1)  # lambda_w of A_s, rate channels [1/s]
C_L1_K_V = PARAMS.field(1)  # Phi^-1 e^{A_s T_s} of the velocity channels [1/s]
C_L1_K_W = PARAMS.field(1)  # the same for the rate channels [1/s]
C_L1_DECAY_F = PARAMS.field(1)  # exp(-cutoff_force T_s): the thrust channel's filter
C_L1_DECAY_M = PARAMS.field(1)  # exp(-cutoff_moment T_s): the moment channels' filter
STATE = L.law_state()
CS_L1_INIT = STATE.field(1)  # 0 before the first step
CS_L1_ZHAT = STATE.field(6)  # the predictor's state z^ = [v^ (earth frame), omega^ (body)]
CS_L1_UAD = STATE.field(4)  # u_ad = [f_ad; M_ad] [N, N m]: the filtered cancellation
CS_L1_B3 = STATE.field(3)  # R e3 of the last step (the allocated hook's B)


@kernel
def l1_step(x, t, ref, veh, cp, cs, h, wk, vw, out):
    """One control step of SE(3) + L1; arguments as ``rftc_step``."""
    geometric_outer_loop(x, ref, veh, cp, wk, vw, out)  # F_des, f_b = CO_T, nu = vw[1], R = wk[0]
    j = veh[L.VEH_J : L.VEH_J + 9]
    jinv = veh[L.VEH_JINV : L.VEH_JINV + 9]
    w0, w1, w2 = x[L.X_W], x[L.X_W + 1], x[L.X_W + 2]
    body_torque(j, vw[1], w0, w1, w2, out, L.CO_TAU)  # M_b
    m = veh[L.VEH_MASS]
    g = veh[L.VEH_G]
    r = wk[0]
    zh = cs[CS_L1_ZHAT : CS_L1_ZHAT + 6]
    uad = cs[CS_L1_UAD : CS_L1_UAD + 4]
    if cs[CS_L1_INIT] == 0.0:  # the predictor starts at the measured state, u_ad at zero
        for i in range(3):
            zh[i] = x[L.X_V + i]
            zh[3 + i] = x[L.X_W + i]
        for i in range(4):
            uad[i] = 0.0
        cs[CS_L1_INIT] = 1.0
    kv = cp[C_L1_K_V]
    kw = cp[C_L1_K_W]
    zt = vw[2]  # z~ of the velocity channels; vw[3]: of the rates
    ztw = vw[3]
    for i in range(3):
        zt[i] = zh[i] - x[L.X_V + i]
        ztw[i] = zh[3 + i] - x[L.X_W + i]
    # [sigma^_m; sigma^_um] = -[B B_perp]^-1 k z~: the velocity rows of [B B_perp] are R [e3 e1 e2] / m,
    # the rate rows J^-1, so sigma^_m,f = -m k_v (R e3) . z~_v and sigma^_m,M = -J k_w z~_w
    sig_f = -m * kv * (r[0, 2] * zt[0] + r[1, 2] * zt[1] + r[2, 2] * zt[2])
    df = cp[C_L1_DECAY_F]
    dm = cp[C_L1_DECAY_M]
    uad[0] = df * uad[0] + (1.0 - df) * (-sig_f)
    for i in range(3):
        sig_m = -kw * (j[3 * i] * ztw[0] + j[3 * i + 1] * ztw[1] + j[3 * i + 2] * ztw[2])
        uad[1 + i] = dm * uad[1 + i] + (1.0 - dm) * (-sig_m)
    out[L.CO_T] += uad[0]
    for i in range(3):
        out[L.CO_TAU + i] += uad[1 + i]
    # the predictor over T_s with the input sent: B sigma^_m + B_perp sigma^_um = -k z~
    f = out[L.CO_T]
    lv = cp[C_L1_LAM_V]
    lw = cp[C_L1_LAM_W]
    for i in range(3):
        acc = r[i, 2] * f / m - (g if i == 2 else 0.0)
        zh[i] += h * (acc - kv * zt[i] - lv * zt[i])
        cs[CS_L1_B3 + i] = r[i, 2]
    wxjw = gyroscopic(j, w0, w1, w2)
    for i in range(3):
        net = (
            jinv[3 * i] * (out[L.CO_TAU] - wxjw[0])
            + jinv[3 * i + 1] * (out[L.CO_TAU + 1] - wxjw[1])
            + jinv[3 * i + 2] * (out[L.CO_TAU + 2] - wxjw[2])
        )
        zh[3 + i] += h * (net - kw * ztw[i] - lw * ztw[i])


@kernel
def l1_allocated(cs, veh, h, unallocated):
    """Actuator feedback: the rotors got u minus ``unallocated`` = [f, M] cut; the predictor's last
    step takes back B(R) times the cut, so saturation is not estimated as an uncertainty."""
    m = veh[L.VEH_MASS]
    jinv = veh[L.VEH_JINV : L.VEH_JINV + 9]
    for i in range(3):
        cs[CS_L1_ZHAT + i] -= h * cs[CS_L1_B3 + i] * unallocated[0] / m
        cs[CS_L1_ZHAT + 3 + i] -= h * (
            jinv[3 * i] * unallocated[1] + jinv[3 * i + 1] * unallocated[2] + jinv[3 * i + 2] * unallocated[3]
        )


KEYS = {
    "l1_predictor_rate_v": key(
        5.0, "float", lo=0.0, doc="l1: lambda_v of A_s = -diag(lambda_v I, lambda_w I), velocity channels [1/s]"
    ),
    "l1_predictor_rate_w": key(5.0, "float", lo=0.0, doc="l1: lambda_w of A_s, body-rate channels [1/s]"),
    "l1_cutoff_force": key(
        0.0,
        "float",
        lo=0.0,
        lo_open=False,
        doc="l1: cutoff of the low-pass filter C(s) of the thrust channel [rad/s]; "
        "0 = min(10, 1 / (2 actuators.time_constant))",
    ),
    "l1_cutoff_moment": key(
        0.0,
        "float",
        lo=0.0,
        lo_open=False,
        doc="l1: cutoff of the low-pass filter C(s) of the three moments [rad/s]; "
        "0 = min(20, 1 / (2 actuators.time_constant))",
    ),
}


def adaptation_gain(lam: float, ts: float) -> float:
    """Phi^-1 e^{A T_s} of one channel with A = -lam: lam e^{-lam T_s} / (1 - e^{-lam T_s}) [1/s]."""
    e = math.exp(-lam * ts)
    return lam * e / -math.expm1(-lam * ts)


CUTOFF_FORCE = 10.0  # [rad/s] the filters' cutoffs with ideal actuators, and their ceilings
CUTOFF_MOMENT = 20.0
LAG_MARGIN = 2.0  # a cutoff 0 means min(ceiling, 1 / (LAG_MARGIN tau)) for rotors of time constant tau


def cutoffs(c, actuators) -> tuple[float, float]:
    """The cutoffs of C(s) [rad/s], force and moment: as set, or from the rotor lag where 0.

    C(s) must stay below the bandwidth of what it acts through: measured on the Crazyflie preset
    (72 ms rotors) under a 30 % rotor loss, a moment cutoff of 1 / (0.9 tau) diverges, 1 / (1.2 tau)
    recovers to 0.16 m and 1 / (2 tau) to 0.002 m RMS; hence 1 / (2 tau), capped where the lag is
    short (docs/design.md). The slower of the spin-up and spin-down lags: C(s) acts through both, and
    a cutoff sized on a 30 ms spin-up over a 100 ms spin-down chattered from f_min to f_max (rotor
    commands' standard deviation 1.3-1.5 N at a 2 N hover, noisy sensors; docs/design.md, "Rotors that
    brake slowly").
    """
    tau = rotor_lag(actuators, slower=True)

    def auto(ceiling: float) -> float:
        return min(ceiling, 1.0 / (LAG_MARGIN * tau)) if tau > 0.0 else ceiling

    return (c.l1_cutoff_force or auto(CUTOFF_FORCE), c.l1_cutoff_moment or auto(CUTOFF_MOMENT))


def pack(c, cp, ctx) -> None:
    """The SE(3) gains, A_s, the adaptation gains and the filters at the control period."""
    se3.pack(c, cp, ctx)
    h = ctx.control_dt
    wf, wm = cutoffs(c, ctx.actuators)
    cp[C_L1_LAM_V] = c.l1_predictor_rate_v
    cp[C_L1_LAM_W] = c.l1_predictor_rate_w
    cp[C_L1_K_V] = adaptation_gain(c.l1_predictor_rate_v, h)
    cp[C_L1_K_W] = adaptation_gain(c.l1_predictor_rate_w, h)
    cp[C_L1_DECAY_F] = math.exp(-wf * h)
    cp[C_L1_DECAY_M] = math.exp(-wm * h)


LAW = Law(
    name="l1",
    description="L1 adaptive augmentation of the SE(3) law (Wu et al. 2023, L1Quad): predictor, adaptation, filter",
    step=l1_step,
    params=PARAMS,
    state=STATE,
    keys=KEYS,
    pack=pack,
    allocated=l1_allocated,
    outputs={"e_R": "s_a", "e_w": "s_p"},
)
