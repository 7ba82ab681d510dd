"""Attitude conventions of the paper, compiled.

One convention for the whole package (the paper's, Section III-A):

* earth frame E with z up, body frame B forward-left-up;
* ``R = R(gamma)`` maps body vectors to earth vectors, ``R = Rz(psi) Ry(theta) Rx(phi)``
  (Z-Y-X Euler angles ``gamma = [phi, theta, psi]``: roll, pitch, yaw);
* ``Theta(gamma) gamma_dot = omega`` (6), ``omega`` the body rates in B;
* the simulated vehicle carries a unit quaternion ``q = [w, x, y, z]`` (scalar first,
  body to earth), so the plant itself never meets the Euler singularity; the controller
  reads Euler angles extracted from ``R(q)``.

Every function writes into a caller-provided ``out`` array so the per-step kernels allocate
nothing; the ``*_of`` helpers allocate and are for tests and the Python shell.
"""

from __future__ import annotations

import math

import numpy as np

from .._jit import leaf
from ..base import elementary


@leaf
def euler_to_rotation(phi: float, theta: float, psi: float, out: np.ndarray) -> None:
    """R(gamma) of Section III-A into ``out`` (3, 3)."""
    cf, sf = elementary.cos(phi), elementary.sin(phi)
    ct, st = elementary.cos(theta), elementary.sin(theta)
    cp, sp = elementary.cos(psi), elementary.sin(psi)
    out[0, 0] = ct * cp
    out[0, 1] = sf * st * cp - cf * sp
    out[0, 2] = cf * st * cp + sf * sp
    out[1, 0] = ct * sp
    out[1, 1] = sf * st * sp + cf * cp
    out[1, 2] = cf * st * sp - sf * cp
    out[2, 0] = -st
    out[2, 1] = sf * ct
    out[2, 2] = cf * ct


@leaf
def rotation_to_euler(r: np.ndarray, out: np.ndarray) -> None:
    """Z-Y-X Euler angles [phi, theta, psi] of a rotation matrix, into ``out`` (3,).

    theta in [-pi/2, pi/2], phi and psi in (-pi, pi].
    """
    s = -r[2, 0]
    if s > 1.0:
        s = 1.0
    elif s < -1.0:
        s = -1.0
    out[0] = elementary.atan2(r[2, 1], r[2, 2])
    out[1] = elementary.asin(s)
    out[2] = elementary.atan2(r[1, 0], r[0, 0])


@leaf
def quat_to_rotation(q: np.ndarray, out: np.ndarray) -> None:
    """Rotation matrix (body to earth) of a unit quaternion [w, x, y, z], into ``out``."""
    w, x, y, z = q[0], q[1], q[2], q[3]
    out[0, 0] = 1.0 - 2.0 * (y * y + z * z)
    out[0, 1] = 2.0 * (x * y - w * z)
    out[0, 2] = 2.0 * (x * z + w * y)
    out[1, 0] = 2.0 * (x * y + w * z)
    out[1, 1] = 1.0 - 2.0 * (x * x + z * z)
    out[1, 2] = 2.0 * (y * z - w * x)
    out[2, 0] = 2.0 * (x * z - w * y)
    out[2, 1] = 2.0 * (y * z + w * x)
    out[2, 2] = 1.0 - 2.0 * (x * x + y * y)


@leaf
def euler_quat(phi: float, theta: float, psi: float):
    """Unit quaternion (w, x, y, z) of R(gamma) = Rz(psi) Ry(theta) Rx(phi), as a tuple."""
    cf, sf = elementary.cos(0.5 * phi), elementary.sin(0.5 * phi)
    ct, st = elementary.cos(0.5 * theta), elementary.sin(0.5 * theta)
    cp, sp = elementary.cos(0.5 * psi), elementary.sin(0.5 * psi)
    return (
        cp * ct * cf + sp * st * sf,
        cp * ct * sf - sp * st * cf,
        cp * st * cf + sp * ct * sf,
        sp * ct * cf - cp * st * sf,
    )


@leaf
def euler_to_quat(phi: float, theta: float, psi: float, out: np.ndarray) -> None:
    """Unit quaternion [w, x, y, z] of R(gamma) = Rz(psi) Ry(theta) Rx(phi), into ``out``."""
    out[0], out[1], out[2], out[3] = euler_quat(phi, theta, psi)


@leaf
def theta_matrix(phi: float, theta: float, out: np.ndarray) -> None:
    """Theta(gamma) of (6): body rates = Theta(gamma) gamma_dot."""
    cf, sf = elementary.cos(phi), elementary.sin(phi)
    ct, st = elementary.cos(theta), elementary.sin(theta)
    out[0, 0] = 1.0
    out[0, 1] = 0.0
    out[0, 2] = -st
    out[1, 0] = 0.0
    out[1, 1] = cf
    out[1, 2] = sf * ct
    out[2, 0] = 0.0
    out[2, 1] = -sf
    out[2, 2] = cf * ct


@leaf
def theta_dot_matrix(phi: float, theta: float, phi_dot: float, theta_dot: float, out: np.ndarray) -> None:
    """d/dt Theta(gamma) of Section III-A."""
    cf, sf = elementary.cos(phi), elementary.sin(phi)
    ct, st = elementary.cos(theta), elementary.sin(theta)
    out[0, 0] = 0.0
    out[0, 1] = 0.0
    out[0, 2] = -theta_dot * ct
    out[1, 0] = 0.0
    out[1, 1] = -phi_dot * sf
    out[1, 2] = phi_dot * cf * ct - theta_dot * sf * st
    out[2, 0] = 0.0
    out[2, 1] = -phi_dot * cf
    out[2, 2] = -phi_dot * sf * ct - theta_dot * cf * st


@leaf
def theta_inverse(phi: float, theta: float, out: np.ndarray) -> None:
    """Theta(gamma)^-1 in closed form (det Theta = cos theta, Section III-A)."""
    cf, sf = elementary.cos(phi), elementary.sin(phi)
    ct, st = elementary.cos(theta), elementary.sin(theta)
    tt = st / ct
    out[0, 0] = 1.0
    out[0, 1] = sf * tt
    out[0, 2] = cf * tt
    out[1, 0] = 0.0
    out[1, 1] = cf
    out[1, 2] = -sf
    out[2, 0] = 0.0
    out[2, 1] = sf / ct
    out[2, 2] = cf / ct


_TWO_PI = 2.0 * math.pi


@leaf
def wrap_angle(a: float) -> float:
    """Angle wrapped to [-pi, pi]: (a + pi) mod 2 pi - pi, with Python's float modulo (pi only by rounding,
    for an angle just below -pi).

    An angle already in range skips the modulo, which numba compiles to a call of the C library's
    ``fmod`` (1.5 % of a quad-rotor-fault run's time, two calls a control step): for 0 < x < 2 pi,
    x mod 2 pi is x itself, so the result is the same to the bit either way."""
    x = a + math.pi
    if 0.0 < x < _TWO_PI:
        return x - math.pi
    return x % _TWO_PI - math.pi


# --- allocating helpers for tests and the Python shell -------------------------------


def rotation_of(gamma) -> np.ndarray:
    """R(gamma) as a new (3, 3) array."""
    out = np.empty((3, 3))
    euler_to_rotation(float(gamma[0]), float(gamma[1]), float(gamma[2]), out)
    return out


def euler_of(r) -> np.ndarray:
    """Z-Y-X Euler angles of a rotation matrix as a new (3,) array."""
    out = np.empty(3)
    rotation_to_euler(np.ascontiguousarray(r, dtype=np.float64), out)
    return out


def quat_of(gamma) -> np.ndarray:
    """Unit quaternion [w, x, y, z] of R(gamma) as a new (4,) array."""
    out = np.empty(4)
    euler_to_quat(float(gamma[0]), float(gamma[1]), float(gamma[2]), out)
    return out


def quat_rotation_of(q) -> np.ndarray:
    """Rotation matrix of a quaternion as a new (3, 3) array."""
    out = np.empty((3, 3))
    quat_to_rotation(np.ascontiguousarray(q, dtype=np.float64), out)
    return out


def theta_of(gamma) -> np.ndarray:
    """Theta(gamma) as a new (3, 3) array."""
    out = np.empty((3, 3))
    theta_matrix(float(gamma[0]), float(gamma[1]), out)
    return out


def theta_dot_of(gamma, gamma_dot) -> np.ndarray:
    """d/dt Theta(gamma) as a new (3, 3) array."""
    out = np.empty((3, 3))
    theta_dot_matrix(float(gamma[0]), float(gamma[1]), float(gamma_dot[0]), float(gamma_dot[1]), out)
    return out


def theta_inverse_of(gamma) -> np.ndarray:
    """Theta(gamma)^-1 as a new (3, 3) array."""
    out = np.empty((3, 3))
    theta_inverse(float(gamma[0]), float(gamma[1]), out)
    return out
