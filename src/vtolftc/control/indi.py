"""Incremental nonlinear dynamic inversion at the torque level (Smeur, Chu, de Croon 2016), over
the SE(3) law's position and attitude loops (``control.se3.geometric_outer_loop``).

The attitude loops ask for an angular acceleration nu = -k_R e_R - k_w e_w. Instead of inverting
the model (J nu + omega x J omega, as the SE(3) law does), INDI adds to the torque the actuators
produce now the increment that changes the measured angular acceleration into nu:

    tau = tau_f + J (nu - omega_dot_f)

omega_dot_f is the body rate's derivative through a second-order low-pass filter (w_n, zeta:
``controller.indi_filter_bandwidth``, ``indi_filter_damping``), and tau_f the torque the
actuators produce, from the law's own model of them (the rotors' first-order lag, ``actuators.
time_constant``; none with ideal actuators) through the same filter, so that both are delayed
alike (actuator feedback). Whatever torque the model misses, a fault's or a disturbance's,
shows in omega_dot_f and is cancelled within the filter's bandwidth: INDI is a passive
fault-tolerant law without any fault model, the strongest practical baseline of its kind. The
filters are discretised exactly (ZOH) at the control period.

State (``cs``, ``CS_INDI*`` below): the filters of omega and tau (3 axes x 2 each), the actuator
model's torque (3) and a first-step flag.

Actuator feedback of saturation: where the rotor allocator cannot produce the commanded torque,
the loop calls ``indi_allocated`` (the law's ``allocated`` hook) with what it cut, so the model follows the torque actually
commanded to the rotors. Without it the model runs ahead of saturated rotors and the increments
wind up (measured: a 1.7 m approach on quad-rotor-fault with the rotors saturated in 99.6 % of
the steps, diverging at 9.5 s).
"""

from __future__ import annotations

import math

from .._jit import kernel
from ..base import elementary
from ..base import records as L
from ..base.records import Record
from ..base.schema import key
from ..errors import ConfigError
from . import se3
from .common import derivative_filter
from .law import Law
from .se3 import geometric_outer_loop

PARAMS = Record(se3.PARAMS.size)  # the SE(3) law's gains (its outer loops), then INDI's filter
C_INDI_AD = PARAMS.field(4)  # filter ZOH transition matrix (row-major)
C_INDI_BD = PARAMS.field(2)  # filter ZOH input vector
C_INDI_WN = PARAMS.field(1)  # filter natural frequency [rad/s]
C_INDI_ZETA = PARAMS.field(1)  # filter damping
STATE = L.law_state()
CS_INDI_INIT = STATE.field(1)  # 0 before its first step
CS_INDI_W = STATE.field(6)  # filter of the body rates (x: z1, z2, y: z1, z2, z: z1, z2)
CS_INDI_TAU = STATE.field(6)  # filter of the actuators' torque, as omega's
CS_INDI_ACT = STATE.field(3)  # the torque its actuator model produces now


@kernel
def indi_step(x, t, ref, veh, cp, cs, h, wk, vw, out):
    """One control step of INDI; arguments as ``rftc_step``."""
    geometric_outer_loop(x, ref, veh, cp, wk, vw, out)
    nu = vw[1]
    a = cp[C_INDI_AD : C_INDI_AD + 4]
    b = cp[C_INDI_BD : C_INDI_BD + 2]
    tc = veh[L.VEH_ROTOR_TAU]
    decay = elementary.exp(-h / tc) if tc > 0.0 else 0.0
    first = cs[CS_INDI_INIT] == 0.0
    j = veh[L.VEH_J : L.VEH_J + 9]
    acc_f = vw[2]
    for i in range(3):
        kw = CS_INDI_W + 2 * i
        kt = CS_INDI_TAU + 2 * i
        w = x[L.X_W + i]
        if first:  # start at rest: the filter at the measured rate, the actuators at zero torque
            cs[kw] = w
            cs[kw + 1] = 0.0
            cs[kt] = 0.0
            cs[kt + 1] = 0.0
            cs[CS_INDI_ACT + i] = 0.0
        # the filter's derivative with the input of the period that just ended, as the state saw it
        acc_f[i] = cs[kw + 1]
    for i in range(3):
        kt = CS_INDI_TAU + 2 * i
        dv = (nu[0] - acc_f[0], nu[1] - acc_f[1], nu[2] - acc_f[2])
        out[L.CO_TAU + i] = cs[kt] + j[3 * i] * dv[0] + j[3 * i + 1] * dv[1] + j[3 * i + 2] * dv[2]
    for i in range(3):  # advance the actuator model and both filters over the control period
        kw = CS_INDI_W + 2 * i
        kt = CS_INDI_TAU + 2 * i
        act = cs[CS_INDI_ACT + i]
        w = x[L.X_W + i]
        z1, z2 = cs[kw], cs[kw + 1]
        cs[kw] = a[0] * z1 + a[1] * z2 + b[0] * w
        cs[kw + 1] = a[2] * z1 + a[3] * z2 + b[1] * w
        z1, z2 = cs[kt], cs[kt + 1]
        cs[kt] = a[0] * z1 + a[1] * z2 + b[0] * act
        cs[kt + 1] = a[2] * z1 + a[3] * z2 + b[1] * act
        cs[CS_INDI_ACT + i] = out[L.CO_TAU + i] + (act - out[L.CO_TAU + i]) * decay
    cs[CS_INDI_INIT] = 1.0


@kernel
def indi_allocated(cs, veh, h, unallocated):
    """Actuator feedback: the rotors were commanded the torque minus ``unallocated[1:4]``; the
    actuator model, advanced by ``indi_step`` toward the commanded torque, moves by the same part
    (1 - exp(-h / time constant)) of the cut."""
    tc = veh[L.VEH_ROTOR_TAU]
    gain = 1.0 - (elementary.exp(-h / tc) if tc > 0.0 else 0.0)
    for i in range(3):
        cs[CS_INDI_ACT + i] -= gain * unallocated[1 + i]


KEYS = {
    "indi_filter_bandwidth": key(
        50.0, "float", lo=0.0, doc="indi: natural frequency of its rate and torque filters [rad/s]"
    ),
    "indi_filter_damping": key(0.7, "float", lo=0.0, doc="indi: damping of its filters"),
}


def pack(c, cp, ctx) -> None:
    """The SE(3) gains and INDI's filter, discretised at the control period."""
    se3.pack(c, cp, ctx)
    ad, bd = derivative_filter(c.indi_filter_bandwidth, c.indi_filter_damping, ctx.control_dt)
    cp[C_INDI_AD : C_INDI_AD + 4] = ad.ravel()
    cp[C_INDI_BD : C_INDI_BD + 2] = bd
    cp[C_INDI_WN] = c.indi_filter_bandwidth
    cp[C_INDI_ZETA] = c.indi_filter_damping


def check(scn) -> None:
    """The filter must be slower than the sampling allows."""
    c, h = scn.controller, scn.sim.control_dt
    if c.indi_filter_bandwidth * h >= math.pi:
        raise ConfigError(
            "controller.indi_filter_bandwidth",
            c.indi_filter_bandwidth,
            f"a bandwidth below pi / sim.control_dt = {math.pi / h:.4g} rad/s (the sampling limit)",
        )


LAW = Law(
    name="indi",
    description="incremental nonlinear dynamic inversion of the torque (Smeur et al. 2016) over the SE(3) outer loops",
    step=indi_step,
    params=PARAMS,
    state=STATE,
    keys=KEYS,
    pack=pack,
    allocated=indi_allocated,
    check=check,
    outputs={"e_R": "s_a", "e_w": "s_p"},  # its outer loops are the SE(3) law's
)
