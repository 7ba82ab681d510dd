"""Relaxed hover: how a multirotor hovers on the rotors it has left, spinning, and how to hold it there.

Computed once, at packing (NumPy and SciPy; the search over the primary axis is one compiled pass per
grid, ``_score``), for the law ``ftc`` (``vtolftc.control.ftc``) and for ``vtolftc check``. The method
is Mueller and D'Andrea's ("Stability and control of a quadrocopter despite the complete loss of one,
two, or three propellers", ICRA 2014; "Relaxed hover solutions for multicopters: application to
algorithmic redundancy and novel vehicles", IJRR 2016); the equations are written here in vtolftc's
conventions (z up, body rates omega, thrust along body z, the rotors of ``vtolftc.model.airframe``).

**Equilibrium.** With rotor ``lost`` producing nothing, a relaxed hover is a constant body rate
omega_bar about a body-fixed primary axis n_bar = omega_bar / |omega_bar| that points up in the earth
frame, with constant rotor thrusts f_bar (the remaining rotors) such that

    B_tau f_bar - omega_bar x (J omega_bar + h(f_bar)) - D(omega_bar) = 0      (7) with omega' = 0   (RH1)
    (B_T f_bar) n_bar,z = m g                                                 (5) averaged over a turn (RH2)

B_tau, B_T the torque and thrust rows of the effectiveness matrix, h(f) = sum_j g_j sqrt(f_j) the
rotors' angular momentum (``airframe.gyro_vectors``; 0 without rotor inertia) and D the body's
rotational drag (``vehicle.rate_drag_*``). The thrust's component across n_bar turns with the body
and averages out: the centre of mass runs a circle of radius (B_T f_bar) |n_bar x e3| / (m |omega_bar|^2)
(millimetres at the spin rates below). (RH1)-(RH2) are 4 equations in the 6 unknowns (f_bar, omega_bar);
of that two-dimensional family vtolftc takes the solution with the least sum of squared thrusts
(the most even thrusts, the least power) whose spin |omega_bar| does not exceed ``spin_max`` and
whose thrusts lie within [f_min, f_max] (``equilibrium``: for a given axis (RH1) is linear in the
thrusts and (RH2) a quadratic in the spin, so the family is searched over the axis, on a grid zoomed
about its best point, ``_search``). Without rotational drag the yaw
torque of the remaining rotors must vanish by itself (the rotor opposite the lost one then makes the
other two's sum); with drag the yaw torque is what the drag balances at the spin rate.

**Stability.** The reduced attitude is (omega, n_x, n_y): the body rates and the first two body
components of the desired primary axis n (a fixed earth direction seen from the body, n' = -omega x n,
n_z = sqrt(1 - n_x^2 - n_y^2)). The law (``vtolftc.control.ftc``) sets the roll and pitch torques; the
collective thrust is the position loop's, and the yaw torque is what the three rotors make of
(T, tau_x, tau_y): yaw is given up. With the axis held, the spin settles by itself where the
equilibrium is stable in yaw (``spin_rate`` > 0: a faster spin asks for more roll and pitch torque,
which the three rotors make with less yaw torque). ``closed_loop`` linearises (7), the kinematics, the
rotors' lag and a given law about the equilibrium (central differences) for its eigenvalues.

**The bound.** The least thrust-to-weight ratio at which the airframe has a relaxed hover after losing
the rotor at all: n max_j f_j / (m g) minimised over the family (RH1)-(RH2) (``tw_bound``). Below it
no law holds the vehicle; above it the margin left for control is what the law flies on.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .._jit import kernel
from ..base import elementary
from ..model import airframe


@dataclass(frozen=True)
class Equilibrium:
    """A relaxed hover after losing rotor ``lost`` (0-based), or the two opposite rotors ``lost`` (a pair).

    Attributes:
        lost: the rotor that makes nothing (``equilibrium``), or the two (``pair_equilibrium``).
        f: (n,) the rotor thrusts [N] (0 for ``lost``).
        omega: (3,) the body rate [rad/s]; n = omega / |omega| the primary axis (body frame).
        torque: (3,) B_tau f [N m], what the rotors make.
        residual: the largest |RH1|, |RH2| at the solution [N m, N].
    """

    lost: int | tuple[int, int]
    f: np.ndarray
    omega: np.ndarray
    torque: np.ndarray
    residual: float

    @property
    def axis(self) -> np.ndarray:
        """n_bar: the primary axis, the unit body vector along omega_bar with n_z > 0 (it points up)."""
        return self.omega / (math.copysign(1.0, self.omega[2]) * np.linalg.norm(self.omega))

    @property
    def spin(self) -> float:
        return float(np.linalg.norm(self.omega))


def _drag(vehicle, w: np.ndarray) -> np.ndarray:
    k1 = np.asarray(vehicle.rate_drag_linear, dtype=float)
    k2 = np.asarray(vehicle.rate_drag_quadratic, dtype=float)
    return k1 * w + k2 * np.abs(w) * w


def _momentum(gv: np.ndarray, f: np.ndarray) -> np.ndarray:
    return gv.T @ np.sqrt(np.maximum(f, 0.0))


def angular_acceleration(vehicle, b: np.ndarray, gv: np.ndarray, f: np.ndarray, w: np.ndarray) -> np.ndarray:
    """omega' of (7) with the rotors' gyroscopic torque and the rotational drag: J^-1 (B_tau f - omega x (J omega
    + h(f)) - D(omega))."""
    j = vehicle.J
    return np.linalg.solve(j, b[1:4] @ f - np.cross(w, j @ w + _momentum(gv, f)) - _drag(vehicle, w))


def residuals(vehicle, f: np.ndarray, w: np.ndarray) -> np.ndarray:
    """(RH1) [N m] and (RH2) [N] at the rotor thrusts ``f`` (n,) and the body rate ``w`` (3,)."""
    b = airframe.effectiveness(vehicle)
    tau = vehicle.J @ angular_acceleration(vehicle, b, airframe.gyro_vectors(vehicle), f, w)
    nz = abs(w[2]) / max(float(np.linalg.norm(w)), 1e-300)  # the mean thrust lies along the axis that points up
    return np.r_[tau, (b[0] @ f) * nz - vehicle.mass * vehicle.gravity]


_GYRO_ITER = 8  # fixed-point passes for the rotors' angular momentum (a few percent of the torque at most)


class _Left:
    """What the search needs of the rotors left after losing ``lost``, computed once a search."""

    def __init__(self, vehicle, b, gv, lost):
        self.tinv = np.linalg.inv(np.delete(b[1:4], lost, axis=1))  # torque -> the three rotors' thrusts
        self.tr = np.delete(b[0], lost) @ self.tinv  # torque -> collective thrust
        self.gr = np.ascontiguousarray(np.delete(gv, lost, axis=0))
        self.passes = _GYRO_ITER if gv.any() else 1
        self.j = np.ascontiguousarray(vehicle.J, dtype=float)
        self.k1 = np.asarray(vehicle.rate_drag_linear, dtype=float)
        self.k2 = np.asarray(vehicle.rate_drag_quadratic, dtype=float)
        self.mg = vehicle.mass * vehicle.gravity


@kernel
def _spin_along(n, sign, tinv, tr, gr, j, k1, k2, mg, passes, f):
    """The spin rate s of sign ``sign`` that solves (RH1)-(RH2) with omega = s n about the unit axis ``n``
    (n_z > 0), NaN where there is none, and the thrusts of the three rotors left into ``f``.

    For a given axis (RH1) is linear in the thrusts, f_R = B_tau,R^-1 (s^2 n x J n + D(s n) + s n x h(f)), so
    the collective B_T f_R is a quadratic in s (the gyroscopic term by fixed-point passes) and (RH2) its root."""
    jn0 = j[0, 0] * n[0] + j[0, 1] * n[1] + j[0, 2] * n[2]
    jn1 = j[1, 0] * n[0] + j[1, 1] * n[1] + j[1, 2] * n[2]
    jn2 = j[2, 0] * n[0] + j[2, 1] * n[1] + j[2, 2] * n[2]
    gy0 = n[1] * jn2 - n[2] * jn1  # n x J n
    gy1 = n[2] * jn0 - n[0] * jn2
    gy2 = n[0] * jn1 - n[1] * jn0
    c2 = gy0 * tr[0] + gy1 * tr[1] + gy2 * tr[2]
    for i in range(3):
        c2 += sign * k2[i] * abs(n[i]) * n[i] * tr[i]
    lin1 = k1[0] * n[0] * tr[0] + k1[1] * n[1] * tr[1] + k1[2] * n[2] * tr[2]
    e0 = e1 = e2 = 0.0  # s n x h(f) / s, from the last pass
    s = np.nan
    for _ in range(passes):
        c1 = lin1 + e0 * tr[0] + e1 * tr[1] + e2 * tr[2]
        # c2 s^2 + c1 s - mg / n_z = 0 with sign(s) = sign
        r1 = r2 = np.nan  # no real root: tested for, not left to sqrt's NaN, which uncompiled Python raises on
        disc = c1 * c1 + 4.0 * c2 * mg / n[2]
        if abs(c2) < 1e-300:
            if c1 != 0.0:
                r1 = mg / n[2] / c1
        elif disc >= 0.0:
            root = math.sqrt(disc)
            r1, r2 = (-c1 + root) / (2.0 * c2), (-c1 - root) / (2.0 * c2)
        s = r1 if r1 * sign > 0.0 else (r2 if r2 * sign > 0.0 else np.nan)
        if passes == 1:  # no rotor inertia: no gyroscopic term
            break
        _thrusts_at(s, n, gy0, gy1, gy2, e0, e1, e2, tinv, k1, k2, f)
        h0 = h1 = h2 = 0.0
        for r in range(3):
            om = math.sqrt(max(f[r], 0.0)) if f[r] == f[r] else 0.0
            h0 += om * gr[r, 0]
            h1 += om * gr[r, 1]
            h2 += om * gr[r, 2]
        e0, e1, e2 = n[1] * h2 - n[2] * h1, n[2] * h0 - n[0] * h2, n[0] * h1 - n[1] * h0
    _thrusts_at(s, n, gy0, gy1, gy2, e0, e1, e2, tinv, k1, k2, f)
    return s


@kernel
def _thrusts_at(s, n, gy0, gy1, gy2, e0, e1, e2, tinv, k1, k2, f):
    """f_R = B_tau,R^-1 (s^2 n x J n + D(s n) + s e) into ``f`` (3,)."""
    w0, w1, w2 = s * n[0], s * n[1], s * n[2]
    t0 = s * s * gy0 + (k1[0] * w0 + k2[0] * abs(w0) * w0) + s * e0
    t1 = s * s * gy1 + (k1[1] * w1 + k2[1] * abs(w1) * w1) + s * e1
    t2 = s * s * gy2 + (k1[2] * w2 + k2[2] * abs(w2) * w2) + s * e2
    for r in range(3):
        f[r] = tinv[r, 0] * t0 + tinv[r, 1] * t1 + tinv[r, 2] * t2


@kernel
def _score(pols, azs, tinv, tr, gr, j, k1, k2, mg, passes, f_lo, f_hi, spin_max, use_max, c, s, f, work):
    """For each axis of the grid polar ``pols`` x azimuth ``azs`` (point k = ia len(pols) + ip, the order of
    ``np.meshgrid(pols, azs)`` raveled), the better of its two spins (``_spin_along``): the cost ``c`` (the
    thrusts' sum of squares, or their largest with ``use_max``; inf where the spin or a thrust is out of its
    bounds), the spin ``s`` and the thrusts ``f`` (k, 3). ``work`` (6,): scratch."""
    n = work[0:3]
    fs = work[3:6]
    for ia in range(azs.shape[0]):
        for ip in range(pols.shape[0]):
            k = ia * pols.shape[0] + ip
            n[0] = elementary.sin(pols[ip]) * elementary.cos(azs[ia])
            n[1] = elementary.sin(pols[ip]) * elementary.sin(azs[ia])
            n[2] = elementary.cos(pols[ip])
            c[k] = np.inf
            s[k] = np.nan
            for r in range(3):
                f[k, r] = np.nan
            for sign in (1.0, -1.0):
                sk = _spin_along(n, sign, tinv, tr, gr, j, k1, k2, mg, passes, fs)
                if not (abs(sk) <= spin_max):  # NaN: no spin of this sign
                    continue
                ck = 0.0
                for r in range(3):
                    if not (f_lo <= fs[r] <= f_hi):
                        ck = np.inf
                    elif use_max:
                        ck = max(ck, fs[r])
                    else:
                        ck += fs[r] * fs[r]
                if ck < c[k]:
                    c[k] = ck
                    s[k] = sk
                    for r in range(3):
                        f[k, r] = fs[r]


def _axes(polar: np.ndarray, azimuth: np.ndarray) -> np.ndarray:
    return np.stack([np.sin(polar) * np.cos(azimuth), np.sin(polar) * np.sin(azimuth), np.cos(polar)], axis=-1)


_GRID = (41, 51)  # the first grid of axes: polar angle in (0, 1.4] rad, azimuth over the turn
_ZOOM = 15  # each further grid: this many points a side, over two cells of the last about its best
_ZOOMS = 12  # each shrinks the cell seven times: 1e-11 of the first in the end


def _search(vehicle, lost, f_min, f_max, spin_max, use_max):
    """The axis (polar, azimuth) and spin of the family (RH1)-(RH2) that minimise the thrusts' sum of squares
    (or, ``use_max``, their largest) with the thrusts in [f_min, f_max] and |s| <= spin_max: a grid of axes,
    then grids zoomed about the best point (the optimum often lies on the spin bound, where the cost is not
    smooth and a simplex stalls). Returns (cost, omega (3,), thrusts of the rotors left (3,)) or None."""
    b = airframe.effectiveness(vehicle)
    left = _Left(vehicle, b, airframe.gyro_vectors(vehicle), lost)
    fh = vehicle.mass * vehicle.gravity / (b.shape[1] - 1)
    bounds = (f_min - 1e-9 * fh, f_max + 1e-9 * fh, spin_max, use_max)

    def score(pols, azs):  # the grid pols x azs: its best point (polar, azimuth) and its cost, spin, thrusts
        k = len(pols) * len(azs)
        c, s, f = np.empty(k), np.empty(k), np.empty((k, 3))
        _score(pols, azs, left.tinv, left.tr, left.gr, left.j, left.k1, left.k2, left.mg, left.passes, *bounds, c, s,
               f, np.empty(6))  # fmt: skip
        i = int(np.argmin(c))  # the first of equal costs, as over the raveled grid
        return (pols[i % len(pols)], azs[i // len(pols)]), c[i], s[i], f[i]

    dp, da = 1.4 / (_GRID[0] - 1), 2.0 * math.pi / (_GRID[1] - 1)
    y, c, _, _ = score(np.linspace(1e-3, 1.4, _GRID[0]), np.linspace(0.0, 2.0 * math.pi, _GRID[1]))
    if not np.isfinite(c):
        return None
    for _ in range(_ZOOMS):
        pols = np.clip(np.linspace(y[0] - dp, y[0] + dp, _ZOOM), 1e-6, 1.5)
        y, _, _, _ = score(pols, np.linspace(y[1] - da, y[1] + da, _ZOOM))
        dp, da = 2.0 * dp / (_ZOOM - 1), 2.0 * da / (_ZOOM - 1)
    _, c, s, f = score(np.array([y[0]]), np.array([y[1]]))
    return float(c), float(s) * _axes(y[0], y[1]), f


def equilibrium(vehicle, lost: int, f_min: float, f_max: float, spin_max: float) -> Equilibrium | None:
    """The relaxed hover of ``vehicle`` after losing rotor ``lost`` (0-based), or None if it has none with
    thrusts in [f_min, f_max] and a spin rate of at most ``spin_max`` [rad/s] (see the module's doc)."""
    if vehicle.n_rotors != 4:
        raise ValueError("a relaxed hover on three rotors needs a quadrotor")
    best = _search(vehicle, lost, f_min, f_max, spin_max, False)
    if best is None:
        return None
    _, w, fr = best
    f = np.insert(fr, lost, 0.0)
    b = airframe.effectiveness(vehicle)
    return Equilibrium(lost, f, w, b[1:4] @ f, float(np.max(np.abs(residuals(vehicle, f, w)))))


def tw_bound(vehicle, lost: int, f_min: float, spin_max: float) -> float:
    """The least thrust-to-weight ratio n f_max / (m g) at which a relaxed hover exists after losing rotor
    ``lost`` with a spin of at most ``spin_max`` (inf if none at all)."""
    best = _search(vehicle, lost, f_min, math.inf, spin_max, True)
    if best is None:
        return math.inf
    return float(4 * best[2].max() / (vehicle.mass * vehicle.gravity))


def reduced_map(b: np.ndarray, lost: int) -> np.ndarray:
    """M^-1 (3, 3): [T, tau_x, tau_y] -> the thrusts of the three remaining rotors (in their order)."""
    m = np.delete(b[0:3], lost, axis=1)
    return np.linalg.inv(m)


def yaw_balance(vehicle, lost: int, nvec: np.ndarray, spin: float) -> float:
    """J_zz omega_z' [N m] with the primary axis held at ``nvec`` (body, unit, n_z > 0) and the spin ``spin``
    [rad/s] along it: the rotors make the roll and pitch torque that holds omega = spin n (RH1's x, y rows) and
    the thrust of (RH2); yaw is what the three rotors then make, less what the spin needs. Zero at the
    equilibrium; its slope in the spin, negative, is why the spin settles by itself (``spin_rate``)."""
    b = airframe.effectiveness(vehicle)
    gv = airframe.gyro_vectors(vehicle)
    j = vehicle.J
    w = spin * np.asarray(nvec, dtype=float)
    mg = vehicle.mass * vehicle.gravity
    minv = reduced_map(b, lost)
    f = np.zeros(4)
    for _ in range(_GYRO_ITER if gv.any() else 1):
        need = np.cross(w, j @ w + _momentum(gv, f)) + _drag(vehicle, w)
        f = np.insert(minv @ np.r_[mg / nvec[2], need[0:2]], lost, 0.0)
    need = np.cross(w, j @ w + _momentum(gv, f)) + _drag(vehicle, w)
    return float(b[3] @ f - need[2])


def spin_rate(vehicle, eq: Equilibrium) -> float:
    """The rate [1/s] at which a spin error decays with the primary axis held at n_bar: -(d yaw_balance / d s)
    / J_zz about the equilibrium (negative: the spin runs away, and a law must hold it)."""
    n0 = eq.axis
    s0 = float(eq.omega @ n0)
    e = 1e-5 * max(abs(s0), 1.0)
    slope = (yaw_balance(vehicle, eq.lost, n0, s0 + e) - yaw_balance(vehicle, eq.lost, n0, s0 - e)) / (2 * e)
    return -slope / vehicle.J[2, 2]


def closed_loop(vehicle, eq: Equilibrium, torque, time_constant: float) -> np.ndarray:
    """The Jacobian (8, 8) of relaxed hover's attitude closed loop about ``eq``: state (omega (3), n_x, n_y, the
    three remaining rotors' thrusts), n the desired primary axis seen from the body (the earth direction
    held), the rotors first-order lags of ``time_constant`` [s] (none at 0: their rows are then the
    commands'). ``torque(omega, n) -> (tau_x, tau_y)`` is the law's roll and pitch torque; the collective
    thrust is m g / n_z; the rotors follow through ``reduced_map``. Its eigenvalues say whether the law
    holds the equilibrium (all real parts negative)."""
    b = airframe.effectiveness(vehicle)
    gv = airframe.gyro_vectors(vehicle)
    minv = reduced_map(b, eq.lost)
    mg = vehicle.mass * vehicle.gravity

    def command(w, n):
        tx, ty = torque(w, n)
        return minv @ np.array([mg / n[2], tx, ty])

    def deriv(z):
        w = z[0:3]
        nz = math.sqrt(max(1.0 - z[3] ** 2 - z[4] ** 2, 0.0))
        n = np.array([z[3], z[4], nz])
        fa = z[5:8] if time_constant > 0.0 else command(w, n)
        wd = angular_acceleration(vehicle, b, gv, np.insert(fa, eq.lost, 0.0), w)
        fd = (command(w, n) - z[5:8]) / time_constant if time_constant > 0.0 else -z[5:8]
        return np.r_[wd, -np.cross(w, n)[0:2], fd]

    z0 = np.r_[eq.omega, eq.axis[0:2], np.delete(eq.f, eq.lost)]
    steps = np.r_[[1e-6 * max(eq.spin, 1.0)] * 3, [1e-7] * 2, [1e-6 * max(eq.f.max(), 1.0)] * 3]
    a = np.zeros((8, 8))
    for i in range(8):
        d = np.zeros(8)
        d[i] = steps[i]
        a[:, i] = (deriv(z0 + d) - deriv(z0 - d)) / (2 * steps[i])
    return a


# ---- two opposite rotors lost --------------------------------------------------------------------------------


def drag_balance_spin(vehicle, torque: float) -> float:
    """The yaw spin s >= 0 [rad/s] at which the body's yaw drag balances a yaw torque of magnitude ``torque``
    [N m]: k_1 s + k_2 s^2 = torque (``vehicle.rate_drag_*``, body z); inf without yaw drag."""
    k1, k2 = float(vehicle.rate_drag_linear[2]), float(vehicle.rate_drag_quadratic[2])
    if k2 > 0.0:
        return (-k1 + math.sqrt(k1 * k1 + 4.0 * k2 * torque)) / (2.0 * k2)
    return torque / k1 if k1 > 0.0 else math.inf


def opposite_pairs(vehicle) -> list[tuple[int, int]]:
    """The pairs of opposite rotors (r_j = -r_k, 0-based) that spin the same way: those whose loss leaves the
    other two spinning the same way too (``pair_equilibrium``)."""
    r = airframe.positions(vehicle)
    s = airframe.spins(vehicle)
    return [(j, k) for j in range(len(r)) for k in range(j + 1, len(r)) if np.allclose(r[j], -r[k]) and s[j] == s[k]]


def pair_equilibrium(vehicle, lost: tuple[int, int], f_min: float, f_max: float, spin_max: float) -> Equilibrium | None:
    """The relaxed hover of a quadrotor after losing the two opposite rotors ``lost`` (0-based; r_j = -r_k, the
    same spin), or None if it has none with thrusts in [f_min, f_max] and a spin of at most ``spin_max``
    [rad/s]. Mueller and D'Andrea (ICRA 2014) fly this case too; Sun, Wang, Chu and de Visser (T-RO 2021)
    in a wind tunnel.

    The two rotors left lie on a line through the centre of mass and spin the same way, so their roll and
    pitch torque has one direction only (across that line) and their yaw torque, about C m g, is balanced by
    the body's yaw drag alone: without yaw drag there is no relaxed hover (the spin would grow without end).
    (RH1)-(RH2) are then 4 equations in 5 unknowns (the two thrusts, the spin, the axis' two components); of
    that one-dimensional family the solution with the least sum of squared thrusts is taken (SLSQP from the
    symmetric guess n_bar = e3, f_bar = m g / 2 each, k_1 s + k_2 s^2 = C m g: the exact solution of a frame
    with J_xx = J_yy and its centre of mass on the rotors' line)."""
    from scipy.optimize import minimize

    keep = [j for j in range(vehicle.n_rotors) if j not in lost]
    if vehicle.n_rotors != 4 or len(keep) != 2:
        raise ValueError("a relaxed hover on two rotors needs a quadrotor and two rotors lost")
    b = airframe.effectiveness(vehicle)
    mg = vehicle.mass * vehicle.gravity
    tz = float(b[3, keep].sum()) * mg / 2.0
    s0 = drag_balance_spin(vehicle, abs(tz))
    if tz == 0.0 or math.isinf(s0):
        return None  # the two left spin opposite ways (no spin, no control across their line), or no yaw drag
    s0 = math.copysign(s0, tz)

    def unpack(y):
        f = np.zeros(4)
        f[keep] = y[0:2]
        n = np.array([y[3], y[4], 1.0])
        return f, y[2] * n / np.linalg.norm(n)

    scale = np.r_[[mg / 2.0] * 2, [max(abs(s0), 1.0)], [1.0, 1.0]]
    res = minimize(lambda z: float(np.sum((z[0:2] * scale[0:2]) ** 2)) / (mg * mg), np.array([1.0, 1.0, s0 / scale[2], 0.0, 0.0]),
                   constraints=[{"type": "eq", "fun": lambda z: residuals(vehicle, *unpack(z * scale))}],
                   method="SLSQP", options={"ftol": 1e-15, "maxiter": 200})  # fmt: skip
    f, w = unpack(res.x * scale)
    resid = float(np.max(np.abs(residuals(vehicle, f, w))))
    if not res.success or resid > 1e-9 * mg or abs(np.linalg.norm(w)) > spin_max:
        return None
    if np.any(f[keep] < f_min - 1e-9 * mg) or np.any(f[keep] > f_max + 1e-9 * mg):
        return None
    return Equilibrium(tuple(lost), f, w, b[1:4] @ f, resid)


@dataclass(frozen=True)
class PairLaw:
    """ftc's attitude law for a quadrotor on two opposite rotors: linear state feedback (LQR) about the relaxed
    hover ``eq``, as Mueller and D'Andrea (ICRA 2014) stabilise it.

    The input is u, the roll and pitch torque along ``c`` (the body direction across the two rotors' line, the
    only one they make); with the collective T the two thrusts are f = ``minv`` [T, u]. The state is
    z = (omega (3), n_x, n_y, the two rotors' thrusts (their lag, when it has one)), n the desired primary
    axis seen from the body; the law is u = u_bar - K (z - z_bar). ``a``, ``b`` are the linearisation of (7),
    n' = -omega x n and the rotors' lag about the equilibrium (collective T = m g / n_z), K the LQR gain for
    Q = diag(1/scales) and R (Bryson's rule, ``design``)."""

    eq: Equilibrium
    keep: tuple[int, int]
    c: np.ndarray
    minv: np.ndarray
    u_bar: float
    z_bar: np.ndarray
    gain: np.ndarray
    a: np.ndarray
    b: np.ndarray

    @property
    def eigenvalues(self) -> np.ndarray:
        """Of the closed loop a - b K (the yaw rate's own mode, set by the drag, among them)."""
        return np.linalg.eigvals(self.a - np.outer(self.b, self.gain))


def pair_linearisation(vehicle, eq: Equilibrium, time_constant: float):
    """(a, b, z_bar, u_bar, keep, c, minv) of ``PairLaw`` about ``eq`` (central differences); the rotors' rows
    only where they lag (``time_constant`` > 0 [s])."""
    keep = tuple(j for j in range(4) if j not in eq.lost)
    b = airframe.effectiveness(vehicle)
    gv = airframe.gyro_vectors(vehicle)
    c = b[1:3, keep[0]] - b[1:3, keep[1]]
    c = c / np.linalg.norm(c)
    minv = np.linalg.inv(np.vstack([b[0, list(keep)], c @ b[1:3, list(keep)]]))
    mg = vehicle.mass * vehicle.gravity
    lag = time_constant > 0.0
    ns = 7 if lag else 5

    def deriv(z, u):
        nz = math.sqrt(max(1.0 - z[3] ** 2 - z[4] ** 2, 0.0))
        n = np.array([z[3], z[4], nz])
        cmd = minv @ np.array([mg / nz, u])
        f = np.zeros(4)
        f[list(keep)] = z[5:7] if lag else cmd
        d = np.r_[angular_acceleration(vehicle, b, gv, f, z[0:3]), -np.cross(z[0:3], n)[0:2]]
        return np.r_[d, (cmd - z[5:7]) / time_constant] if lag else d

    z0 = np.r_[eq.omega, eq.axis[0:2], eq.f[list(keep)]][:ns]
    u0 = float(c @ eq.torque[0:2])
    a = np.zeros((ns, ns))
    for i in range(ns):
        d = np.zeros(ns)
        d[i] = 1e-6 * max(abs(z0[i]), 1.0)
        a[:, i] = (deriv(z0 + d, u0) - deriv(z0 - d, u0)) / (2.0 * d[i])
    e = 1e-6 * max(abs(u0), 1.0)
    bu = (deriv(z0, u0 + e) - deriv(z0, u0 - e)) / (2.0 * e)
    return a, bu, z0, u0, keep, c, minv


def pair_law(vehicle, eq: Equilibrium, time_constant: float, scales) -> PairLaw | None:
    """``PairLaw`` about ``eq`` with the LQR weights of Bryson's rule: ``scales`` = (the body rates' [rad/s], the
    primary axis' [-], the torque's as a share of u_ref = |c . B_tau,j| f_bar_j, the torque one rotor's hover
    thrust makes across the line); each rotor's thrust weighted at its hover value, the yaw rate not at all
    (its mode is the drag's). None where the Riccati equation has no stabilising solution."""
    from scipy.linalg import solve_continuous_are

    a, bu, z0, u0, keep, c, minv = pair_linearisation(vehicle, eq, time_constant)
    bt = airframe.effectiveness(vehicle)
    u_ref = abs(float(c @ bt[1:3, keep[0]])) * float(eq.f[keep[0]])
    ws, ns, us = (float(s) for s in scales)
    q = [ws**-2, ws**-2, 0.0, ns**-2, ns**-2] + [float(eq.f[keep[0]]) ** -2] * (len(z0) - 5)
    try:
        p = solve_continuous_are(a, bu[:, None], np.diag(q), np.array([[(us * u_ref) ** -2]]))
    except (np.linalg.LinAlgError, ValueError):
        return None
    gain = (us * u_ref) ** 2 * (bu @ p)
    law = PairLaw(eq, keep, c, minv, u0, z0, gain, a, bu)
    return law if law.eigenvalues.real.max() < 0.0 else None
