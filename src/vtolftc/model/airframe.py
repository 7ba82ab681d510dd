"""A multirotor's rotors from its geometry: positions, thrust axes, spin directions, the effectiveness matrix.

A rotor j at body position r_j, thrusting f_j >= 0 along the unit body axis n_j and spinning with
sign s_j (+1 "P", -1 "N"), puts on the body the force f_j n_j and the torque

    f_j (r_j x n_j + s_j C n_j),

C the yaw (drag) torque per unit thrust (``vehicle.anti_torque``). The plant (5) takes the thrust
along body z, so the effectiveness matrix B (4 x n) maps the rotor thrusts to

    [T, tau_x, tau_y, tau_z] = B f,   column j = [n_j,z;  r_j x n_j + s_j C n_j].

With n_j = e3 (untilted rotors) this is the paper's (12) for the four rotors of "plus" and its
"x" form (``vtolftc.model.actuators``). The body-x/y force of a tilted rotor, f_j (n_j,x, n_j,y),
is outside B (the laws command thrust along body z and torque): the plant applies it where the
rotor stage makes the thrusts (``vtolftc.model.dynamics.plant_derivative``), so the laws meet it
as a disturbance. It cancels at hover in the symmetric cant patterns multirotors use, not once a
rotor is lost; ``vtolftc check`` prints it at hover.

Named layouts (``vehicle.layout``), D = ``vehicle.arm``:

* ``"plus"``, ``"x"``: the quadrotors of (12) and of RotorPy, numbered as there (see
  ``vtolftc.model.actuators``); spin "PNPN".
* ``"hex-plus"``, ``"hex-x"``, ``"octo-plus"``, ``"octo-x"``: n = 6 or 8 rotors on a ring of radius
  D, numbered counter-clockwise seen from above; rotor 1 on the +x (front) arm for "-plus", half
  a spacing counter-clockwise of it (at 180/n deg) for "-x"; spin alternating, "PNPNPN" /
  "PNPNPNPN" (the standard pattern of PX4's and ArduPilot's hexa- and octocopters), or
  ``vehicle.spin``, e.g. "PPNNPN" (Du et al. 2015's fault-tolerant hexacopter).
* ``"custom"``: ``vehicle.rotor_positions`` (n x 3) and ``vehicle.spin`` (n letters).

"P" means the rotor's drag torque on the body is +C f about body z (a propeller turning clockwise
seen from above); "N" the opposite. ``vehicle.rotor_axes`` (n x 3, optional for any layout) tilts
each thrust axis.

A spinning rotor also carries angular momentum: turning at Omega_j = sqrt(f_j / k_f) (k_f =
``vehicle.thrust_coefficient``) about -s_j n_j (the drag torque opposes the rotor's spin, and the
body takes it), it has h_j = -s_j I_r Omega_j n_j, I_r = ``vehicle.rotor_inertia``; the body then feels
the gyroscopic torque -omega x sum_j h_j (``vtolftc.model.dynamics.plant_derivative``).
``gyro_vectors`` gives g_j = -s_j n_j I_r / sqrt(k_f), so that h_j = g_j sqrt(f_j).
"""

from __future__ import annotations

import math

import numpy as np

from ..base.records import MAX_ROTORS

RING_LAYOUTS = {"hex-plus": (6, 0.0), "hex-x": (6, 0.5), "octo-plus": (8, 0.0), "octo-x": (8, 0.5)}
LAYOUT_NAMES = ("plus", "x", *RING_LAYOUTS, "custom")
DEFAULT_SPIN = {"plus": "PNPN", "x": "PNPN", "hex-plus": "PNPNPN", "hex-x": "PNPNPN", "octo-plus": "PNPNPNPN",
                "octo-x": "PNPNPNPN"}  # fmt: skip
# the quadrotors' rotor directions (x, y) from the centre, in (12)'s and RotorPy's order; written exactly so
# that B is (12) to the last bit (the "x" arm's components are D / sqrt(2), as the closed form takes them)
_QUAD_DIRS = {"plus": ((-1.0, 0.0), (0.0, -1.0), (1.0, 0.0), (0.0, 1.0)),
              "x": ((1.0, 1.0), (1.0, -1.0), (-1.0, -1.0), (-1.0, 1.0))}  # fmt: skip
_INV_SQRT2 = 0.7071067811865476
QUAD_LAYOUTS = tuple(_QUAD_DIRS)  # the closed-form quadrotors, spinning P, N, P, N


def n_rotors(vehicle) -> int:
    """How many rotors ``vehicle`` has."""
    if vehicle.layout == "custom":
        return len(vehicle.rotor_positions)
    if vehicle.layout in RING_LAYOUTS:
        return RING_LAYOUTS[vehicle.layout][0]
    return 4


def spins(vehicle) -> np.ndarray:
    """s_j of each rotor, +1 ("P") or -1 ("N")."""
    pattern = vehicle.spin or DEFAULT_SPIN.get(vehicle.layout, "")
    return np.array([1.0 if ch == "P" else -1.0 for ch in pattern])


def positions(vehicle) -> np.ndarray:
    """r_j, (n, 3) [m], body frame (x forward, z up)."""
    if vehicle.layout == "custom":
        return np.array(vehicle.rotor_positions, dtype=float)
    d = vehicle.arm
    if vehicle.layout in RING_LAYOUTS:
        n, half = RING_LAYOUTS[vehicle.layout]
        ang = [2.0 * math.pi * (j + half) / n for j in range(n)]
        return np.array([[d * math.cos(a), d * math.sin(a), 0.0] for a in ang])
    return quad_positions(vehicle.layout, d)


def quad_positions(layout: str, arm: float) -> np.ndarray:
    """r_j (4, 3) [m] of the closed-form quadrotor ``layout`` ("plus" or "x") with arm D, in (12)'s order."""
    c = arm * _INV_SQRT2 if layout == "x" else arm
    return np.array([[c * x, c * y, 0.0] for x, y in _QUAD_DIRS[layout]])


def axes(vehicle) -> np.ndarray:
    """n_j, (n, 3): each rotor's unit thrust axis in the body frame (+z unless ``vehicle.rotor_axes``)."""
    if not vehicle.rotor_axes:
        return np.tile([0.0, 0.0, 1.0], (n_rotors(vehicle), 1))
    a = np.array(vehicle.rotor_axes, dtype=float)
    return a / np.linalg.norm(a, axis=1, keepdims=True)


def tilted(vehicle) -> bool:
    """Whether a rotor's thrust axis leans off body z, so that its thrust also pushes the body along x or y:
    the plant applies that push (with the rotor stage), ``check`` reports it, and an ideal actuator drops it."""
    return bool(np.any(axes(vehicle)[:, :2] != 0.0))


def effectiveness(vehicle) -> np.ndarray:
    """B (4, n): rotor thrusts [N] -> [T, tau_x, tau_y, tau_z] [N, N m] (see the module's doc)."""
    r, nv, s = positions(vehicle), axes(vehicle), spins(vehicle)
    torque = np.cross(r, nv) + (s * vehicle.anti_torque)[:, None] * nv
    return np.vstack([nv[:, 2], torque.T])


def gyro_vectors(vehicle) -> np.ndarray:
    """g_j (n, 3) [N m s / sqrt(N)]: rotor j's angular momentum is g_j sqrt(f_j) (zeros without rotor inertia)."""
    if not vehicle.rotor_inertia > 0.0:
        return np.zeros((n_rotors(vehicle), 3))
    scale = vehicle.rotor_inertia / math.sqrt(vehicle.thrust_coefficient)
    return -(spins(vehicle) * scale)[:, None] * axes(vehicle)


def closed_form(vehicle) -> bool:
    """Whether the vehicle is one of the quadrotors whose mixer (12) the kernels evaluate in closed form
    (``vtolftc.model.actuators.mix``): "plus" or "x", spin "PNPN", untilted. Every other airframe
    flies through its effectiveness matrix."""
    return vehicle.layout in _QUAD_DIRS and vehicle.spin in ("", "PNPN") and not vehicle.rotor_axes


YAW_ROOM = 1e-6  # a yaw torque this share of the most the rotors make, or less, is none to hold yaw with


def yaw_room_at_hover(vehicle, f_min: float, f_max: float, lost: int | None = None) -> float | None:
    """The yaw torque [N m] the rotors (all, or all but ``lost``, 0-based) can make of either sign while they
    hover (T = m g, no roll or pitch torque, each thrust within [f_min, f_max]): the smaller of the most yaw
    torque of each sign, two linear programs. Negative where hover needs a yaw torque of one sign (one the
    vehicle spins up with), about 0 where hover leaves no yaw torque of one sign to spare (the standard PNPNPN
    hexacopter after any single loss), None where hover itself is out of reach."""
    from scipy.optimize import linprog

    b = effectiveness(vehicle)
    keep = [j for j in range(b.shape[1]) if j != lost]
    rhs = [vehicle.mass * vehicle.gravity, 0.0, 0.0]
    most = []
    for sign in (1.0, -1.0):
        res = linprog(-sign * b[3, keep], A_eq=b[:3, keep], b_eq=rhs, bounds=[(f_min, f_max)] * len(keep),
                      method="highs")  # fmt: skip
        if res.status != 0:
            return None
        most.append(sign * float(b[3, keep] @ res.x))
    return min(most)


def unheld_yaw(vehicle, f_min: float, f_max: float, lost: int | None = None) -> float | None:
    """``yaw_room_at_hover`` where it is too little to hold yaw with (at most ``YAW_ROOM`` of the most yaw torque
    the rotors make), else None (yaw held both ways, or hover out of reach)."""
    room = yaw_room_at_hover(vehicle, f_min, f_max, lost)
    scale = float(np.abs(effectiveness(vehicle)[3]).sum() * f_max)
    return room if room is not None and room <= YAW_ROOM * scale else None


def lateral_force_at_hover(vehicle) -> np.ndarray:
    """The body-x/y force [N] tilted rotors put on the body at equal thrusts lifting m g."""
    nv = axes(vehicle)
    f = vehicle.mass * vehicle.gravity / nv[:, 2].sum()
    return f * nv[:, :2].sum(axis=0)


__all__ = ["MAX_ROTORS", "LAYOUT_NAMES", "QUAD_LAYOUTS", "n_rotors", "spins", "positions", "quad_positions", "axes",
           "tilted", "effectiveness", "gyro_vectors", "closed_form", "yaw_room_at_hover", "unheld_yaw"]
