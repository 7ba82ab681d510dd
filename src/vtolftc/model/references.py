"""Reference trajectories p_r(t), psi_r(t) with analytic derivatives.

Every reference gives position, velocity, acceleration, jerk and snap (earth frame, z up)
and yaw with two derivatives, exactly (no numerical differentiation). The rftc law needs
p_r, p_r' , p_r'' and psi_r, psi_r', psi_r''; jerk and snap are there for controllers that
use differential flatness.

Kinds (``REF_KIND``) and their numbers (``REF_A + i``):

* ``hover``: [x, y, z]
* ``circle``: [radius, rate, altitude, centre_x, centre_y, phase]:
  p = [cx + r cos(w t + ph), cy + r sin(w t + ph), altitude] (Section V-A)
* ``figure8``: [amp_x, amp_y, rate, altitude, centre_x, centre_y]:
  p = [cx + ax sin(w t), cy + ay sin(2 w t), altitude]

A circle or figure-eight with a start time t_s (``REF_A + 6``, ``reference.start``) is flown in
t - t_s from t_s on and holds its starting point before it: the reference's velocity and
acceleration step at t_s from 0 to the curve's (what a mission that hovers, then sets off, asks).

Yaw kinds (``REF_YAW_KIND``): ``constant`` [psi]; ``ramp`` [psi0, rate]: psi = psi0 + rate t.
"""

from __future__ import annotations

import math

import numpy as np

from .._jit import leaf
from ..base import elementary
from ..base import records as L

REFERENCE_KINDS = {"hover": 0, "circle": 1, "figure8": 2}
YAW_KINDS = {"constant": 0, "ramp": 1}


@leaf
def _harmonic(out, col, offset, amp, w, phase, cosine):
    """Write amp*f(w t + phase) and four derivatives, f = cos or sin, into out[col + 3n].

    d^n/dt^n cos(w t + ph) = w^n cos(w t + ph + n pi/2), so the five values cycle through
    (c, -s, -c, s, c) for cosine and (s, c, -s, -c, s) for sine: one sin and one cos in all.
    """
    ang = elementary.angle(phase)  # w t + phase grows with time
    c = elementary.cos(ang)
    s = elementary.sin(ang)
    if cosine:
        f0, f1 = c, -s
    else:
        f0, f1 = s, c
    wn = amp
    out[col] = wn * f0 + offset
    wn *= w
    out[col + 3] = wn * f1
    wn *= w
    out[col + 6] = -wn * f0
    wn *= w
    out[col + 9] = -wn * f1
    wn *= w
    out[col + 12] = wn * f0


@leaf
def eval_reference(ref, t, out):
    """Reference at time ``t`` into ``out`` (N_REFOUT,), layout ``RO_*``."""
    for i in range(L.N_REFOUT):
        out[i] = 0.0
    kind = int(ref[L.REF_KIND])
    a = L.REF_A
    if kind == 0:
        out[L.RO_P + 0] = ref[a + 0]
        out[L.RO_P + 1] = ref[a + 1]
        out[L.RO_P + 2] = ref[a + 2]
    elif kind == 1:
        r, w, h, cx, cy, ph = ref[a], ref[a + 1], ref[a + 2], ref[a + 3], ref[a + 4], ref[a + 5]
        if ref[a + 6] > 0.0 and t < ref[a + 6]:  # before the start: the starting point, still
            w, t = 0.0, 0.0
        else:
            t = t - ref[a + 6]
        _harmonic(out, 0, cx, r, w, w * t + ph, True)
        _harmonic(out, 1, cy, r, w, w * t + ph, False)
        out[L.RO_P + 2] = h
    else:
        ax, ay, w, h, cx, cy = ref[a], ref[a + 1], ref[a + 2], ref[a + 3], ref[a + 4], ref[a + 5]
        if ref[a + 6] > 0.0 and t < ref[a + 6]:
            w, t = 0.0, 0.0
        else:
            t = t - ref[a + 6]
        _harmonic(out, 0, cx, ax, w, w * t, False)
        _harmonic(out, 1, cy, ay, 2.0 * w, 2.0 * w * t, False)
        out[L.RO_P + 2] = h
    yk = int(ref[L.REF_YAW_KIND])
    y = L.REF_YAW_A
    if yk == 0:
        out[L.RO_PSI] = ref[y]
    else:
        out[L.RO_PSI] = ref[y] + ref[y + 1] * t
        out[L.RO_PSI_D] = ref[y + 1]


def reference_of(ref: np.ndarray, t: float) -> np.ndarray:
    """Reference at time ``t`` as a new (N_REFOUT,) array."""
    out = np.empty(L.N_REFOUT)
    eval_reference(ref, float(t), out)
    return out


def reference_bounds(ref: np.ndarray) -> dict[str, float]:
    """sup over t >= 0 of ||p_r,xy''(t)|| and |p_r,z''(t)|, as conditions (24)-(25) need.

    Circle: r w^2 exactly. Figure-eight: the maximum over one period on a fine grid.
    """
    kind = int(ref[L.REF_KIND])
    a = L.REF_A
    if kind == 1:
        return {"acc_xy_sup": abs(ref[a]) * ref[a + 1] ** 2, "acc_z_sup": 0.0}
    if kind == 2:
        ax, ay, w = ref[a], ref[a + 1], ref[a + 2]
        if w == 0.0:
            return {"acc_xy_sup": 0.0, "acc_z_sup": 0.0}
        s = np.linspace(0.0, 2.0 * math.pi, 100001)
        acc = np.hypot(ax * w**2 * np.sin(s), ay * 4.0 * w**2 * np.sin(2.0 * s))
        return {"acc_xy_sup": float(acc.max()), "acc_z_sup": 0.0}
    return {"acc_xy_sup": 0.0, "acc_z_sup": 0.0}
