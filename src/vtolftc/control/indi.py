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

State (``cs``, ``layout.CS_INDI*``): the filters of omega and tau (3 axes x 2 each), the actuator
model's torque (3) and a first-step flag.

Actuator feedback of saturation: where the rotor allocator cannot produce the commanded torque,
the loop calls ``indi_allocated`` with what it cut, so the model follows the torque actually
commanded to the rotors. Without it the model runs ahead of saturated rotors and the increments
wind up (measured: a 1.7 m approach on quad-rotor-fault with the rotors saturated in 99.6 % of
the steps, diverging at 9.5 s).
"""

from __future__ import annotations

import math

from .. import layout as L
from .._jit import kernel
from .se3 import geometric_outer_loop


@kernel
def indi_step(x, t, ref, veh, cp, cs, h, wk, vw, out):
    """One control step of INDI; arguments as ``rftc_step``."""
    geometric_outer_loop(x, ref, veh, cp, wk, vw, out)
    nu = vw[1]
    a = cp[L.C_INDI_AD : L.C_INDI_AD + 4]
    b = cp[L.C_INDI_BD : L.C_INDI_BD + 2]
    tc = veh[L.VEH_ROTOR_TAU]
    decay = math.exp(-h / tc) if tc > 0.0 else 0.0
    first = cs[L.CS_INDI_INIT] == 0.0
    j = veh[L.VEH_J : L.VEH_J + 9]
    acc_f = vw[2]
    for i in range(3):
        kw = L.CS_INDI_W + 2 * i
        kt = L.CS_INDI_TAU + 2 * i
        w = x[L.X_W + i]
        if first:  # start at rest: the filter at the measured rate, the actuators at zero torque
            cs[kw] = w
            cs[kw + 1] = 0.0
            cs[kt] = 0.0
            cs[kt + 1] = 0.0
            cs[L.CS_INDI_ACT + i] = 0.0
        # the filter's derivative with the input of the period that just ended, as the state saw it
        acc_f[i] = cs[kw + 1]
    for i in range(3):
        kt = L.CS_INDI_TAU + 2 * i
        dv = (nu[0] - acc_f[0], nu[1] - acc_f[1], nu[2] - acc_f[2])
        out[L.CO_TAU + i] = cs[kt] + j[3 * i] * dv[0] + j[3 * i + 1] * dv[1] + j[3 * i + 2] * dv[2]
    for i in range(3):  # advance the actuator model and both filters over the control period
        kw = L.CS_INDI_W + 2 * i
        kt = L.CS_INDI_TAU + 2 * i
        act = cs[L.CS_INDI_ACT + i]
        w = x[L.X_W + i]
        z1, z2 = cs[kw], cs[kw + 1]
        cs[kw] = a[0] * z1 + a[1] * z2 + b[0] * w
        cs[kw + 1] = a[2] * z1 + a[3] * z2 + b[1] * w
        z1, z2 = cs[kt], cs[kt + 1]
        cs[kt] = a[0] * z1 + a[1] * z2 + b[0] * act
        cs[kt + 1] = a[2] * z1 + a[3] * z2 + b[1] * act
        cs[L.CS_INDI_ACT + i] = out[L.CO_TAU + i] + (act - out[L.CO_TAU + i]) * decay
    cs[L.CS_INDI_INIT] = 1.0


@kernel
def indi_allocated(cs, veh, h, unallocated):
    """Actuator feedback: the rotors were commanded the torque minus ``unallocated[1:4]``; the
    actuator model, advanced by ``indi_step`` toward the commanded torque, moves by the same part
    (1 - exp(-h / time constant)) of the cut."""
    tc = veh[L.VEH_ROTOR_TAU]
    gain = 1.0 - (math.exp(-h / tc) if tc > 0.0 else 0.0)
    for i in range(3):
        cs[L.CS_INDI_ACT + i] -= gain * unallocated[1 + i]
