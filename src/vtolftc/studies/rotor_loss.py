"""Can this quadrotor fly on after losing a rotor? Relaxed hover for ``vtolftc check`` (docs/rotor-loss.md).

The static controllability index (``studies.controllability``) says a quadrotor that lost a rotor cannot
hold even its thrust and tilt at rest: with no roll or pitch torque the three rotors left put all their
thrust on the pair whose torques cancel, and the third sits at its lower limit, so one direction of
torque is gone. Spinning, the gyroscopic torque of the body takes that direction over: the relaxed hover
of ``vtolftc.control.relaxed_hover``. For each rotor this reports that hover (its spin, the primary
axis' tilt from body z, the thrusts), how fast a spin error settles with the axis held, the eigenvalue
of ftc's attitude loop (with the rotors' lag) nearest instability, and two thrust-to-weight bounds:

* **hover**: the least T/W at which the relaxed hover exists at all (``relaxed_hover.tw_bound``, spin at
  most ``controller.ftc_spin_max``); below it no law holds the vehicle;
* **spin-up**: the least T/W at which the rotors left can lift the weight with no roll or pitch torque
  (``spin_up_bound``), which is what they must do at the loss, before the body spins: n / kappa, kappa
  the largest collective (in units of f_max) with zero roll and pitch torque. Between the two bounds the
  vehicle falls while it spins up, and survives if it has the height.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..control import ftc, relaxed_hover
from ..model import airframe


@dataclass(frozen=True)
class Hover:
    """The relaxed hover after losing rotor ``rotor`` (1-based); ``exists`` False: none within the limits."""

    rotor: int
    exists: bool
    spin: float = math.nan  # [rad/s], signed along the primary axis
    tilt_deg: float = math.nan  # the primary axis from body z [deg]
    thrusts: tuple = ()  # [N], the lost rotor's 0
    thrust_share_max: float = math.nan  # the largest thrust over f_max
    spin_rate: float = math.nan  # [1/s]: how fast a spin error decays with the axis held (> 0: settles)
    eig_max: float = math.nan  # [1/s]: the largest real part of ftc's attitude loop about the hover
    tw_bound: float = math.nan  # the least T/W with a relaxed hover

    def as_dict(self) -> dict:
        return _as_dict(self)


def _as_dict(row) -> dict:
    """A Hover's or Pair's fields for JSON: tuples as lists, NaN (not computed) as None."""
    return {k: (list(v) if isinstance(v, tuple) else (None if isinstance(v, float) and math.isnan(v) else v))
            for k, v in row.__dict__.items()}  # fmt: skip


def spin_up_bound(vehicle, lost: int) -> float:
    """n / kappa: the least T/W at which the rotors left (``lost`` 0-based out) lift m g with zero roll and pitch
    torque, kappa = max sum_j f_j / f_max over 0 <= f <= f_max with B_tau,xy f = 0 (a linear program)."""
    from scipy.optimize import linprog

    b = np.delete(airframe.effectiveness(vehicle), lost, axis=1)
    r = linprog(-b[0], A_eq=b[1:3], b_eq=np.zeros(2), bounds=[(0.0, 1.0)] * b.shape[1], method="highs")
    kappa = -r.fun if r.status == 0 else 0.0
    return b.shape[1] + 1 if kappa <= 0.0 else (b.shape[1] + 1) / kappa


def opposing_pairs(vehicle) -> list[tuple[int, int, float]]:
    """For each pair of opposite rotors (r_j = -r_k) spinning the same way, the yaw spin [rad/s] a relaxed hover
    on the two others needs (0-based rotors; inf without yaw drag): those two spin the same way too, so their
    yaw torque, about C m g, is balanced by the body's yaw drag alone, k1 s + k2 s^2 = C m g (Mueller and
    D'Andrea 2014, two propellers lost; n_z taken as 1, so a lower bound)."""
    spin = relaxed_hover.drag_balance_spin(vehicle, vehicle.anti_torque * vehicle.mass * vehicle.gravity)
    return [(j, k, spin) for j, k in relaxed_hover.opposite_pairs(vehicle)]


@dataclass(frozen=True)
class Pair:
    """The relaxed hover after losing the opposite rotors ``rotors`` (1-based), as ftc flies it
    (``ftc.pair_laws``); ``exists`` False: none within the rotor limits and ``ftc_spin_max``, or the LQR does
    not hold it."""

    rotors: tuple
    spin_needed: float  # [rad/s]: the drag balance's lower bound (``opposing_pairs``; inf without yaw drag)
    exists: bool
    spin: float = math.nan  # [rad/s], signed along the primary axis
    tilt_deg: float = math.nan
    thrusts: tuple = ()  # [N], the lost rotors' 0
    thrust_share_max: float = math.nan
    eig_max: float = math.nan  # [1/s]: the largest real part of the LQR loop (with the rotors' lag), yaw's mode in
    yaw_rate_gain: float = math.nan  # [N m s/rad]: the LQR's gain on the yaw rate (0 where yaw decouples)

    def as_dict(self) -> dict:
        return dict(_as_dict(self), spin_needed=None if math.isinf(self.spin_needed) else self.spin_needed)


def pairs_of(scn) -> list[Pair]:
    """Each opposite pair of the scenario's quadrotor: the spin its loss needs and the hover ftc would fly."""
    v, a, c = scn.model_vehicle(), scn.actuators, scn.controller
    out = []
    laws = ftc.pair_laws(v, a, c.ftc_spin_max, c.ftc_pair_lqr)
    for (j, k, need), law in zip(opposing_pairs(v), laws, strict=True):
        if law is None:
            out.append(Pair((j + 1, k + 1), need, False))
            continue
        eq = law.eq
        out.append(Pair(
            (j + 1, k + 1), need, True, spin=float(eq.omega @ eq.axis),
            tilt_deg=math.degrees(math.acos(min(eq.axis[2], 1.0))), thrusts=tuple(float(f) for f in eq.f),
            thrust_share_max=float(eq.f.max() / a.f_max(v)), eig_max=float(law.eigenvalues.real.max()),
            yaw_rate_gain=float(law.gain[2]),
        ))  # fmt: skip
    return out


def _ftc_torque(scn):
    """ftc's roll and pitch torque of relaxed hover, as a function (lost, omega, n) -> (tau_x, tau_y)."""
    from ..control.registry import pack_controller
    from ..sim.packing import pack_model, pack_vehicle

    flown = scn.with_controller("ftc")
    model = flown.model_vehicle()
    veh = pack_model(pack_vehicle(flown.vehicle, flown.actuators, flown.isolates()), model)
    cp = pack_controller(flown.controller, flown.sim.control_dt, model, flown.actuators, "ftc", flown.measurement_delay())

    def torque(lost, w, n):
        out = np.zeros(3)
        blk = ftc.C_FTC_RH + lost * ftc.RH_SIZE
        ftc.primary_axis_torque(w[0], w[1], w[2], n[0], n[1], n[2], veh, cp, blk, out)
        return out[0], out[1]

    return torque


def of_scenario(scn) -> tuple[list[Hover], list[float], list] | None:
    """Each rotor's relaxed hover and spin-up bound, and the spin each opposite pair's loss needs
    (``opposing_pairs``), for a quadrotor with rotor limits; else None."""
    v, a = scn.model_vehicle(), scn.actuators
    if v.n_rotors != 4 or a.model != "rotors":
        return None
    spin_max = scn.controller.ftc_spin_max
    f_max = a.f_max(v)
    torque = _ftc_torque(scn)
    rows = []
    for lost, eq in enumerate(ftc.relaxed_hovers(v, a.f_min, f_max, spin_max)):  # the hovers ftc packs, cached
        bound = relaxed_hover.tw_bound(v, lost, a.f_min, spin_max)
        if eq is None:
            rows.append(Hover(lost + 1, False, tw_bound=bound))
            continue
        jac = relaxed_hover.closed_loop(v, eq, lambda w, n, j=lost: torque(j, w, n), a.time_constant)
        rows.append(Hover(
            lost + 1, True, spin=float(eq.omega @ eq.axis), tilt_deg=math.degrees(math.acos(min(eq.axis[2], 1.0))),
            thrusts=tuple(float(f) for f in eq.f), thrust_share_max=float(eq.f.max() / f_max),
            spin_rate=relaxed_hover.spin_rate(v, eq), eig_max=float(np.linalg.eigvals(jac).real.max()),
            tw_bound=bound,
        ))  # fmt: skip
    return rows, [spin_up_bound(v, j) for j in range(4)], pairs_of(scn)


def lines(scn, table: tuple[list[Hover], list[float], list]) -> list[str]:
    """The table in words, one line per rotor and per opposite pair."""
    rows, spin_up, pairs = table
    tw = scn.actuators.thrust_to_weight
    out = [f"relaxed hover on three rotors (Mueller and D'Andrea 2014; spin at most {scn.controller.ftc_spin_max:g} rad/s), "
           f"T/W {tw:.3g}; ftc's attitude loop linearised with the rotors' lag:"]  # fmt: skip
    for h, su in zip(rows, spin_up, strict=True):
        what = f"  rotor {h.rotor} lost"
        bounds = f"T/W bounds: hover {h.tw_bound:.3g}, spin-up {su:.3g}"
        if not h.exists:
            out.append(f"{what:<16} no relaxed hover within the rotor limits ({bounds}): not survivable")
            continue
        fate = ("survivable" if h.eig_max < 0.0 and tw >= su else
                "survivable with a fall while it spins up" if h.eig_max < 0.0 else "the law does not hold it")
        out.append(f"{what:<16} spin {h.spin:7.2f} rad/s, axis {h.tilt_deg:5.1f} deg off body z, thrusts "
                   f"[{', '.join(f'{f:.3g}' for f in h.thrusts)}] N ({h.thrust_share_max:.0%} of f_max), spin settles "
                   f"at {h.spin_rate:.3g}/s, loop {h.eig_max:.3g}/s; {bounds}: {fate}")  # fmt: skip
    gyro = scn.sensors.gyro_range_dps
    spin_max = scn.controller.ftc_spin_max
    for p in pairs:
        what = f"  rotors {p.rotors[0]} and {p.rotors[1]} lost:"
        if p.exists:
            fate = "survivable"  # the pair's law exists only where its loop is stable (ftc.pair_laws)
            if gyro > 0.0 and abs(p.spin) > math.radians(gyro):
                fate += (f", though the spin is beyond the gyro's range ({math.radians(gyro):.3g} rad/s): the measured yaw "
                         f"rate clips, and the law's gain on it is {p.yaw_rate_gain:.3g} N m s/rad")  # fmt: skip
            out.append(f"{what} spin {p.spin:7.2f} rad/s, axis {p.tilt_deg:5.1f} deg off body z, thrusts "
                       f"[{', '.join(f'{f:.3g}' for f in p.thrusts)}] N ({p.thrust_share_max:.0%} of f_max), LQR loop "
                       f"{p.eig_max:.3g}/s: {fate}")  # fmt: skip
            continue
        if math.isinf(p.spin_needed):
            why = "no yaw drag balances the two left's yaw torque"
        elif p.spin_needed > spin_max:
            why = f"the two left's yaw torque needs a spin of at least {p.spin_needed:.3g} rad/s against the yaw drag, " \
                  f"beyond ftc_spin_max ({spin_max:g} rad/s)"  # fmt: skip
            if gyro > 0.0 and p.spin_needed > math.radians(gyro):
                why += f" and the gyro's range ({math.radians(gyro):.3g} rad/s)"
        else:
            why = "no relaxed hover on the two left within the rotor limits"
        out.append(f"{what} {why}: ftc does not fly it")
    return out


__all__ = ["Hover", "Pair", "of_scenario", "lines", "pairs_of", "spin_up_bound"]
