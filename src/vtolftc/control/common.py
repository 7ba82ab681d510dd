"""Pieces more than one law computes: the gyroscopic term, a rigid-body torque, a desired attitude,
the exact discretisation of a second-order filter."""

from __future__ import annotations

import math

import numpy as np
from scipy.linalg import expm

from .._jit import leaf
from ..base import elementary


@leaf
def gyroscopic(j, w0, w1, w2):
    """omega x J omega (3,) for J (9,) row-major and body rates omega, as a tuple."""
    jw0 = j[0] * w0 + j[1] * w1 + j[2] * w2
    jw1 = j[3] * w0 + j[4] * w1 + j[5] * w2
    jw2 = j[6] * w0 + j[7] * w1 + j[8] * w2
    return (w1 * jw2 - w2 * jw1, w2 * jw0 - w0 * jw2, w0 * jw1 - w1 * jw0)


@leaf
def body_torque(j, acc, w0, w1, w2, out, at):
    """tau = J acc + omega x J omega into ``out[at:at + 3]``: the torque that gives the body the
    angular acceleration ``acc`` (3,) at body rates omega."""
    wxjw = gyroscopic(j, w0, w1, w2)
    for i in range(3):
        out[at + i] = j[3 * i] * acc[0] + j[3 * i + 1] * acc[1] + j[3 * i + 2] * acc[2] + wxjw[i]


@leaf
def desired_rotation(fx, fy, fz, psi, rd):
    """R_d (3, 3) with b3_d along the force (fx, fy, fz) and heading psi (Lee et al. 2010):
    b2_d = b3_d x [cos psi, sin psi, 0] normalised, b1_d = b2_d x b3_d; the columns of ``rd``.
    Returns b3_d."""
    nf = math.sqrt(fx * fx + fy * fy + fz * fz)
    b3 = (fx / nf, fy / nf, fz / nf)
    ang = elementary.angle(psi)  # a yaw ramp's grows with time
    c1 = (elementary.cos(ang), elementary.sin(ang), 0.0)
    b2 = (b3[1] * c1[2] - b3[2] * c1[1], b3[2] * c1[0] - b3[0] * c1[2], b3[0] * c1[1] - b3[1] * c1[0])
    nb2 = math.sqrt(b2[0] * b2[0] + b2[1] * b2[1] + b2[2] * b2[2])
    b2 = (b2[0] / nb2, b2[1] / nb2, b2[2] / nb2)
    b1 = (b2[1] * b3[2] - b2[2] * b3[1], b2[2] * b3[0] - b2[0] * b3[2], b2[0] * b3[1] - b2[1] * b3[0])
    for i in range(3):
        rd[i, 0] = b1[i]
        rd[i, 1] = b2[i]
        rd[i, 2] = b3[i]
    return b3


def rotor_lag(actuators, slower: bool = False) -> float:
    """The rotors' time constant [s] a law sizes against: spinning up (``actuators.time_constant``), or with
    ``slower`` the slower of up and down (``actuators.time_constant_down``, 0: the same); 0 without a rotor
    stage (``actuators`` None, or its model "ideal")."""
    if actuators is None or actuators.model != "rotors":
        return 0.0
    return max(actuators.time_constant, actuators.time_constant_down) if slower else actuators.time_constant


def derivative_filter(wn: float, zeta: float, h: float) -> tuple[np.ndarray, np.ndarray]:
    """Exact zero-order-hold discretisation of z1'' = wn^2 (u - z1) - 2 zeta wn z1' at period h [s]:
    the transition matrix (2, 2) and input vector (2,) of the state (z1, z1')."""
    a = np.array([[0.0, 1.0], [-wn * wn, -2.0 * zeta * wn]])
    b = np.array([[0.0], [wn * wn]])
    big = np.zeros((3, 3))
    big[:2, :2] = a * h
    big[:2, 2:] = b * h
    e = expm(big)
    return e[:2, :2], e[:2, 2]
