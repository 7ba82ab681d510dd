"""The practical law sized from the airframe (``controller.sizing = "airframe"``).

Every parameter of the practical law that depends on the vehicle is computed here from the
vehicle (mass, inertia, layout, arm, anti-torque coefficient), the actuators (f_min, f_max, rotor
time constant) and the control period, by the rules below (docs/practical.md, "Sized from the
airframe", gives the reasoning). A key the scenario sets itself (in any file of its ``base``
chain or by ``--set``) is not derived: explicit keys win.

The rules, with h = control_dt, T = h + rotor time constant (the time scale of the torque
path), n the number of rotors, f_h = m g / n the hover thrust of a rotor, delta = min(f_h - f_min, f_max - f_h) the
margin every rotor has around hover, and B the effectiveness matrix of the airframe
(``vtolftc.model.airframe``; the mixer (12) for the quadrotors):

* authority at hover: A_i = delta sum_j |B_ij| for roll, pitch, yaw (the torque the rotors
  make about axis i with the thrust held at hover);
* attitude rate: w_a = min(LAG_W / T, RATE_W / h); c_a = w_a, k_a such that the stiffest axis
  has k_a,eff / J_ii = w_a; ki_a = w_a / INTEGRAL_A;
* position rate: w_p = w_a / SEPARATION; c_p = k_p = w_p; ki_p = w_p / INTEGRAL_P;
* command filter: filter_bandwidth = FILTER_W w_a; yaw rate limit so that the filter's largest
  yaw acceleration (about 2 zeta w_f r) is YAW_SHARE of the yaw authority A_z / J_zz, at most YAW_RATE_CAP;
* bounds of Assumption 2: rho_a,i = RHO_A_SHARE A_i; rho_p = RHO_P_SHARE of the spare
  acceleration (0.85 T/W - 1) g, the same on each axis;
* boundary layer of (23b)-(23c): eta_floor_p = (rho_p + g_1(g)) / k_p, so that the robust terms
  are no steeper than the nominal (23a) (g_1 the gain of (23b) at varrho_p = g);
* limits: thrust_max_g = THRUST_SHARE T/W (the rest is kept for the torque); tilt_max the
  angle at which the limited thrust still holds TILT_HOLD m g, at most TILT_CAP; thrust_min_g =
  max(0.3, n f_min / (m g) + 0.1).

The rules size the law for all n rotors; a vehicle that loses one flies on the same gains with
less authority (docs/multirotors.md).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from ..errors import ConfigError
from ..model import airframe
from .common import rotor_lag

LAG_W = 0.9  # w_a T: the attitude rate against the torque path's time scale
RATE_W = 0.1  # w_a h: the attitude rate against the control period
SEPARATION = 6.0  # w_a / w_p
INTEGRAL_A = 6.0  # w_a / ki_a
INTEGRAL_P = 2.0  # w_p / ki_p
FILTER_W = 1.25  # w_f / w_a
YAW_SHARE = 0.5
AUTH_SHARE = 0.5  # share of the authority a tilt_max step of the command may ask for
YAW_RATE_CAP = 2.0  # [rad/s]
RHO_A_SHARE = 0.3
RHO_P_SHARE = 0.1
THRUST_SHARE = 0.85
TILT_HOLD = 1.1
TILT_CAP = 0.7  # [rad]

SIZED_KEYS = (
    "c_a", "k_a", "ki_a", "c_p", "k_p", "ki_p", "filter_bandwidth", "filter_yaw_rate_max",
    "rho_a", "rho_p", "eta_floor_p", "thrust_max_g", "tilt_max", "thrust_min_g",
)  # fmt: skip


def _gain_23b(eps_bar: float) -> float:
    s3 = math.sqrt(3.0)
    return s3 * eps_bar / (s3 - 3.0 * eps_bar)


def size(controller, set_keys, vehicle, actuators, sim, plant=None) -> dict[str, tuple[Any, str]]:
    """The derived controller keys: {key: (value, where it came from)} for every sized key not in
    ``set_keys`` (the keys the scenario sets). ``controller``: the validated [controller] record as
    set (its values for the keys that are not derived); ``vehicle``: the vehicle as the controller
    knows it (its model mass and inertia); ``plant``: the real one, whose mass with
    ``actuators.thrust_to_weight`` gives the rotors' f_max (default: ``vehicle``)."""
    m, g = vehicle.mass, vehicle.gravity
    J = vehicle.J
    jd = np.diag(J)
    h = sim.control_dt
    tau_m = rotor_lag(actuators)
    T = h + tau_m
    f_max = actuators.f_max(plant if plant is not None else vehicle)
    f_min = actuators.f_min
    B = airframe.effectiveness(vehicle)
    n = B.shape[1]
    f_h = m * g / n
    delta = min(f_h - f_min, f_max - f_h)
    if not delta > 0.0:
        raise ConfigError(
            "actuators.thrust_to_weight",
            actuators.thrust_to_weight,
            f"a value that lets the rotors hover with a margin (f_min = {f_min:.4g} N < m g / {n} = {f_h:.4g} N"
            f" < f_max = {f_max:.4g} N) to size the law from the airframe",
        )
    tw = n * f_max / (m * g)  # thrust-to-weight as the controller knows the mass
    if not THRUST_SHARE * tw > TILT_HOLD:
        raise ConfigError(
            "actuators.thrust_to_weight",
            actuators.thrust_to_weight,
            f"more than {TILT_HOLD / THRUST_SHARE:.3g} to size the law from the airframe"
            f" ({THRUST_SHARE} of it must hold {TILT_HOLD} m g)",
        )
    auth = delta * np.abs(B[1:]).sum(axis=1)
    if not np.all(auth > 0.0):  # every rotor on the axis: no lever, no torque, nothing to size a gain from
        axis = "xyz"[int(np.argmin(auth))]
        key = "vehicle.rotor_positions" if vehicle.layout == "custom" else "vehicle.layout"
        raise ConfigError(
            key, vehicle.rotor_positions if vehicle.layout == "custom" else vehicle.layout,
            f"rotors that make a torque about body {axis} to size the law from the airframe (these make none at "
            "hover; `vtolftc check` prints the airframe's controllability)",
        )
    c, given = controller, set(set_keys)
    eps_bar = c.eps_bar
    scaling = c.k_a_scaling
    lam = float(np.linalg.eigvalsh(J).max())

    out: dict[str, tuple[Any, str]] = {}
    t_max = THRUST_SHARE * tw
    tilt = min(TILT_CAP, math.acos(min(1.0, TILT_HOLD / t_max)))
    tilt_ref = (c.tilt_max if "tilt_max" in given else 0.0) or tilt  # the tilt the law is allowed
    w_auth = float(np.min(np.sqrt(AUTH_SHARE * auth[:2] / (jd[:2] * tilt_ref))))
    limits = {
        f"{LAG_W} / T, T = control_dt + rotor lag = {T:.4g} s": LAG_W / T,
        f"{RATE_W} / control_dt": RATE_W / h,
        f"sqrt({AUTH_SHARE} A_i / (J_ii tilt_max)) (a tilt_max step through the filter within the authority)": w_auth,
    }
    rule = min(limits, key=limits.get)
    w_a = limits[rule]
    why_a = f"w_a = {rule} = {w_a:.4g} rad/s"
    w_p = w_a / SEPARATION
    out["c_a"] = (w_a, why_a)
    j_min = float(jd.min())
    if scaling == "inertia":
        out["k_a"] = (w_a * j_min / lam, "w_a J_min / lambda_max(J): k_a lambda_max(J) / J_ii <= w_a on every axis")
    else:
        out["k_a"] = (w_a * j_min, "w_a J_min [N m s]: k_a / J_ii <= w_a on every axis")
    out["ki_a"] = (w_a / INTEGRAL_A, f"w_a / {INTEGRAL_A}")
    out["c_p"] = (w_p, f"w_p = w_a / {SEPARATION}")
    out["k_p"] = (w_p, f"w_p = w_a / {SEPARATION}")
    out["ki_p"] = (w_p / INTEGRAL_P, f"w_p / {INTEGRAL_P}")
    w_f = FILTER_W * w_a
    out["filter_bandwidth"] = (w_f, f"{FILTER_W} w_a")
    zeta = c.filter_damping
    r_yaw = min(YAW_RATE_CAP, YAW_SHARE * auth[2] / jd[2] / (2.0 * zeta * w_f))
    out["filter_yaw_rate_max"] = (
        r_yaw,
        f"{YAW_SHARE} A_z / J_zz / (2 zeta w_f), A_z = {auth[2]:.4g} N m, at most {YAW_RATE_CAP} rad/s",
    )
    out["rho_a"] = (
        tuple(float(RHO_A_SHARE * a) for a in auth),
        f"{RHO_A_SHARE} of the authority at hover A = [{auth[0]:.4g}, {auth[1]:.4g}, {auth[2]:.4g}] N m"
        f" (rotor margin {delta:.4g} N)",
    )
    spare = max(0.0, THRUST_SHARE * tw - 1.0) * g
    rho_p = RHO_P_SHARE * spare
    rp = c.rho_p if "rho_p" in given else (rho_p,) * 3
    out["rho_p"] = (
        (rho_p,) * 3,
        f"{RHO_P_SHARE} of the spare acceleration ({THRUST_SHARE} T/W - 1) g = {spare:.4g} m/s^2",
    )
    k_p = c.k_p if "k_p" in given else w_p
    out["eta_floor_p"] = (
        (max(rp) + _gain_23b(eps_bar) * g) / k_p,
        "(max rho_p + g_1(g)) / k_p: the robust terms (23b)-(23c) no steeper than (23a)",
    )
    out["thrust_max_g"] = (t_max, f"{THRUST_SHARE} T/W (T/W = {tw:.4g})")
    out["tilt_max"] = (tilt, f"the limited thrust still holds {TILT_HOLD} m g, at most {TILT_CAP} rad")
    out["thrust_min_g"] = (max(0.3, n * f_min / (m * g) + 0.1), f"max(0.3, {n} f_min / (m g) + 0.1)")
    return {k: v for k, v in out.items() if k not in given}
