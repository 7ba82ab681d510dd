"""The measurement stage between the plant and the controller (``[sensors]``, off in the paper presets).

With ``sensors.model = "noisy"`` the controller reads, at each control step k, a measurement of the
plant state: p + n_p, v + n_v, the attitude turned by a small random body rotation
q (x) exp(n_att / 2), and omega + b_g + n_w, with n ~ N(0, diag(std^2)) per axis and b_g a constant
gyro bias, each rate clipped to the gyro's range (``sensors.gyro_range_dps``, 0 = unlimited); ``sensors.delay`` (whole control periods) hands it the measurement of D steps before
(the first one until D have been taken). The logged state stays the plant's.

The noise is counter-based: the normal deviate of channel j at control step k is a pure function of
(seed, k, j) (splitmix64 hashing, Box-Muller), so a run is reproducible from its seed whatever
segment, thread or batch flies it, and no Python callback is needed.
"""

from __future__ import annotations

import math

import numpy as np

from .._jit import leaf
from ..base import elementary
from ..base import records as L

_GOLDEN = np.uint64(0x9E3779B97F4A7C15)
_M1 = np.uint64(0xBF58476D1CE4E5B9)
_M2 = np.uint64(0x94D049BB133111EB)
_K = np.uint64(0xD1B54A32D192ED03)
_J = np.uint64(0x8CB92BA72F3D8DD7)
_S30 = np.uint64(30)
_S27 = np.uint64(27)
_S31 = np.uint64(31)
_S11 = np.uint64(11)
_TWO_M53 = 2.0**-53


@leaf
def _mix(z):
    """splitmix64's finaliser: a bijection of uint64 that scrambles every bit."""
    z = (z ^ (z >> _S30)) * _M1
    z = (z ^ (z >> _S27)) * _M2
    return z ^ (z >> _S31)


@leaf
def gauss(seed, k, j):
    """A standard normal deviate for (seed, step k, channel j) (all >= 0 integers as floats)."""
    base = _mix(np.uint64(seed) * _GOLDEN + np.uint64(k) * _K + np.uint64(j) * _J)
    a = _mix(base)
    b = _mix(base ^ _GOLDEN)
    u1 = (float(a >> _S11) + 0.5) * _TWO_M53  # (0, 1)
    u2 = (float(b >> _S11) + 0.5) * _TWO_M53
    return math.sqrt(-2.0 * math.log(u1)) * elementary.cos(2.0 * math.pi * u2)


@leaf
def measure(x, sim, k, out):
    """The measurement of state ``x`` (N_X,) at control step ``k`` into ``out`` (N_X,)."""
    seed = sim[L.SIM_SEED]
    std = sim[L.SIM_STD : L.SIM_STD + 12]
    full_scale = sim[L.SIM_GYRO_RANGE]
    for i in range(3):
        out[L.X_P + i] = x[L.X_P + i] + std[i] * gauss(seed, k, i)
        out[L.X_V + i] = x[L.X_V + i] + std[3 + i] * gauss(seed, k, 3 + i)
        w = x[L.X_W + i] + sim[L.SIM_GYRO_BIAS + i] + std[9 + i] * gauss(seed, k, 9 + i)
        if full_scale > 0.0 and abs(w) > full_scale:  # the gyro saturates at its range
            w = math.copysign(full_scale, w)
        out[L.X_W + i] = w
    r0 = std[6] * gauss(seed, k, 6)
    r1 = std[7] * gauss(seed, k, 7)
    r2 = std[8] * gauss(seed, k, 8)
    ang = math.sqrt(r0 * r0 + r1 * r1 + r2 * r2)
    c = elementary.cos(0.5 * ang)
    s = 0.5 if ang == 0.0 else elementary.sin(0.5 * ang) / ang  # sin(|r|/2) / |r|, -> 1/2 at 0
    dw, dx, dy, dz = c, s * r0, s * r1, s * r2
    w, qx, qy, qz = x[L.X_Q], x[L.X_Q + 1], x[L.X_Q + 2], x[L.X_Q + 3]
    ow = w * dw - qx * dx - qy * dy - qz * dz  # q (x) dq: the small rotation in the body frame
    ox = w * dx + qx * dw + qy * dz - qz * dy
    oy = w * dy - qx * dz + qy * dw + qz * dx
    oz = w * dz + qx * dy - qy * dx + qz * dw
    n = math.sqrt(ow * ow + ox * ox + oy * oy + oz * oz)
    out[L.X_Q] = ow / n
    out[L.X_Q + 1] = ox / n
    out[L.X_Q + 2] = oy / n
    out[L.X_Q + 3] = oz / n


def pack_sensors(se, control_dt: float, sim: np.ndarray) -> None:
    """The ``[sensors]`` section into the simulation record ``sim`` (in place)."""
    sim[L.SIM_SENSORS] = 1.0 if se.model == "noisy" else 0.0
    sim[L.SIM_SEED] = se.seed
    sim[L.SIM_DELAY] = round(se.delay / control_dt)
    sim[L.SIM_STD : L.SIM_STD + 12] = [*se.position_std, *se.velocity_std, *se.attitude_std, *se.rate_std]
    sim[L.SIM_GYRO_BIAS : L.SIM_GYRO_BIAS + 3] = se.gyro_bias
    sim[L.SIM_GYRO_RANGE] = math.radians(se.gyro_range_dps)
