"""The runner: packs a Scenario into flat arrays, steps the compiled loop, returns a result.

The loop (``run_loop``) is compiled whole with numba: at every control instant the control
law runs on the exact state and its output (T_n, tau_n) is held (zero-order hold) for
``sim.control_dt``; between control instants the plant is advanced by classical RK4 with
step ``sim.dt``; faults and disturbances are evaluated at every RK4 stage. The loop logs a
row every ``sim.log_dt`` and keeps running statistics over every control step.

``run_loop`` advances one vehicle; its arguments are flat arrays, so a batch of vehicles
is the same call inside a parallel loop over a leading axis.
"""

from __future__ import annotations

import math
import time
import types
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from numba import errors, njit
from scipy.linalg import expm

from . import layout as L
from ._jit import allocating, kernel, notice_if_uncached
from .actuators import LAYOUTS, ROTOR_HOLD, ROTOR_MODES, allocate, rotor_thrusts, unmix
from .config import Scenario, log_rows
from .control.indi import indi_allocated, indi_step
from .control.pid import pid_step
from .control.registry import LAW_CODES, LAW_INDI, LAW_PID, LAW_SE3
from .control.registry import spec as controller_spec
from .control.rftc import rftc_step
from .control.se3 import se3_step
from .dynamics import (
    applied_wrench,
    no_user_disturbance,
    plant_derivative,
    rk4_combine,
    rk4_stage_disturbance,
    rk4_stage_half_steps,
    rk4_stage_state,
    stage_inputs,
    stage_time,
)
from .errors import ConfigError, ConfigTypeError
from .references import REFERENCE_KINDS, YAW_KINDS, eval_reference
from .result import ExitStatus, SimulationResult
from .rotation import euler_to_quat, quat_to_rotation, rotation_to_euler
from .sensors import measure, pack_sensors
from .signals import SignalBank, eval_channels, parse_terms
from .wind import drag_force, pack_wind, turbulence_advance, wind_velocity

# ---- packing -------------------------------------------------------------------------------


def pack_vehicle(v, actuators=None) -> np.ndarray:
    """The vehicle (and, with ``actuators.model = 'rotors'``, its rotor limits and lag)."""
    veh = np.zeros(L.N_VEH)
    j = v.J
    veh[L.VEH_MASS] = v.mass
    veh[L.VEH_G] = v.gravity
    veh[L.VEH_J : L.VEH_J + 9] = j.ravel()
    veh[L.VEH_JINV : L.VEH_JINV + 9] = np.linalg.inv(j).ravel()
    veh[L.VEH_ARM] = v.arm
    veh[L.VEH_ANTI_TORQUE] = v.anti_torque
    veh[L.VEH_LAYOUT] = LAYOUTS[v.layout]
    if actuators is not None and actuators.model == "rotors":
        veh[L.VEH_ROTOR_LIMITS] = 1.0
        veh[L.VEH_F_MIN] = actuators.f_min
        veh[L.VEH_F_MAX] = actuators.f_max(v)
        veh[L.VEH_ROTOR_TAU] = actuators.time_constant
    return veh


def pack_reference(r) -> np.ndarray:
    ref = np.zeros(L.N_REF)
    ref[L.REF_KIND] = REFERENCE_KINDS[r.kind]
    a = L.REF_A
    if r.kind == "hover":
        ref[a : a + 3] = r.position
    elif r.kind == "circle":
        ref[a : a + 6] = (r.radius, r.rate, r.altitude, r.centre[0], r.centre[1], r.phase)
    else:
        ref[a : a + 6] = (r.amplitude[0], r.amplitude[1], r.rate, r.altitude, r.centre[0], r.centre[1])
    ref[L.REF_YAW_KIND] = YAW_KINDS[r.yaw]
    ref[L.REF_YAW_A : L.REF_YAW_A + 2] = (r.yaw_value, r.yaw_rate)
    return ref


def derivative_filter(wn: float, zeta: float, h: float) -> tuple[np.ndarray, np.ndarray]:
    """Exact zero-order-hold discretisation of z1'' = wn^2 (u - z1) - 2 zeta wn z1'."""
    a = np.array([[0.0, 1.0], [-wn * wn, -2.0 * zeta * wn]])
    b = np.array([[0.0], [wn * wn]])
    big = np.zeros((3, 3))
    big[:2, :2] = a * h
    big[:2, 2:] = b * h
    e = expm(big)
    return e[:2, :2], e[:2, 2]


def pack_model(veh: np.ndarray, model) -> np.ndarray:
    """The vehicle record the controller gets: the plant's ``veh`` with the mass and inertia of
    ``model`` (``Scenario.model_vehicle``); ``veh`` itself when they are the plant's."""
    j = model.J
    if model.mass == veh[L.VEH_MASS] and np.array_equal(j.ravel(), veh[L.VEH_J : L.VEH_J + 9]):
        return veh
    out = veh.copy()
    out[L.VEH_MASS] = model.mass
    out[L.VEH_J : L.VEH_J + 9] = j.ravel()
    out[L.VEH_JINV : L.VEH_JINV + 9] = np.linalg.inv(j).ravel()
    return out


def effective_k_a(c, vehicle) -> float:
    """k_a as (28a) uses it: the paper's k_a, or k_a lambda_max(J) with ``k_a_scaling = 'inertia'``.

    The paper's own bound (34) has the rate k_bar_a = k_a / lambda_max(J); the scaled gain
    makes that rate k_a [1/s] for every airframe, so its discrete-time limit no longer
    depends on the size of J.
    """
    if c.k_a_scaling == "inertia":
        return c.k_a * float(np.linalg.eigvalsh(vehicle.J).max())
    return c.k_a


DERIV_CODES = {"difference": L.DERIV_DIFFERENCE, "filter": L.DERIV_FILTER, "filtered_command": L.DERIV_FILTERED_COMMAND}


def pack_controller(c, control_dt: float, vehicle, actuators=None, law: str = "rftc") -> np.ndarray:
    """The ``[controller]`` section as the parameters (N_CTRL,) of the compiled law ``law``.

    ``actuators`` (model ``"rotors"``) adds its rotor time constant to the time scale of the
    torque path that ``kappa_a`` uses.
    """
    cp = np.zeros(L.N_CTRL)
    cp[L.C_KIND] = LAW_CODES[law]
    cp[L.C_SE3_KP_POS : L.C_SE3_KP_POS + 3] = c.se3_kp_pos
    cp[L.C_SE3_KD_POS : L.C_SE3_KD_POS + 3] = c.se3_kd_pos
    cp[L.C_SE3_KP_ATT] = c.se3_kp_att
    cp[L.C_SE3_KD_ATT] = c.se3_kd_att
    ad, bd = derivative_filter(c.indi_filter_bandwidth, c.indi_filter_damping, control_dt)
    cp[L.C_INDI_AD : L.C_INDI_AD + 4] = ad.ravel()
    cp[L.C_INDI_BD : L.C_INDI_BD + 2] = bd
    cp[L.C_INDI_WN] = c.indi_filter_bandwidth
    cp[L.C_INDI_ZETA] = c.indi_filter_damping
    for key, at in (
        ("pid_kp_pos", L.C_PID_KP_POS), ("pid_kp_vel", L.C_PID_KP_VEL), ("pid_ki_vel", L.C_PID_KI_VEL),
        ("pid_kp_att", L.C_PID_KP_ATT), ("pid_kp_rate", L.C_PID_KP_RATE), ("pid_ki_rate", L.C_PID_KI_RATE),
    ):  # fmt: skip
        cp[at : at + 3] = getattr(c, key)
    cp[L.C_PID_TILT] = c.pid_tilt_max
    cp[L.C_PID_YAW_W] = c.pid_yaw_weight
    cp[L.C_CP] = c.c_p
    cp[L.C_KP] = c.k_p
    cp[L.C_CA] = c.c_a
    cp[L.C_KA] = effective_k_a(c, vehicle)
    cp[L.C_EPS_BAR] = c.eps_bar
    cp[L.C_EPS_BAR_TAU] = c.eps_bar_tau
    cp[L.C_RHO_P : L.C_RHO_P + 3] = c.rho_p
    cp[L.C_RHO_A : L.C_RHO_A + 3] = c.rho_a
    cp[L.C_ALPHA] = c.alpha
    cp[L.C_DERIV] = DERIV_CODES[c.derivatives]
    ad, bd = derivative_filter(c.filter_bandwidth, c.filter_damping, control_dt)
    cp[L.C_FILT_AD : L.C_FILT_AD + 4] = ad.ravel()
    cp[L.C_FILT_BD : L.C_FILT_BD + 2] = bd
    cp[L.C_FILT_WN] = c.filter_bandwidth
    cp[L.C_FILT_ZETA] = c.filter_damping
    cp[L.C_UCZ_STOP] = 1.0 if c.on_ucz_nonpositive == "stop" else 0.0
    cp[L.C_BARRIER_SAT] = 0.0 if c.on_barrier_left == "stop" else c.barrier_saturation
    g = vehicle.gravity
    cp[L.C_ETA_FLOOR_P] = c.eta_floor_p
    cp[L.C_U_MAX] = c.thrust_max_g * g
    cp[L.C_U_Z_MIN] = c.thrust_min_g * g
    cp[L.C_TAN_TILT] = math.tan(c.tilt_max) if c.tilt_max > 0.0 else 0.0
    cp[L.C_KAPPA_A] = c.kappa_a
    lag = actuators.time_constant if actuators is not None and actuators.model == "rotors" else 0.0
    cp[L.C_TORQUE_PERIOD] = control_dt + lag
    cp[L.C_FILT_RATE] = c.filter_yaw_rate_max
    cp[L.C_KI_A] = c.ki_a
    cp[L.C_KI_P] = c.ki_p
    return cp


def _disturbance_terms(d) -> list[list]:
    chans = []
    for part in (d.force, d.torque):
        for i, v in enumerate(part):
            key = f"disturbance.{'force' if part is d.force else 'torque'}[{i}]"
            if d.kind == "none":
                chans.append([])
            elif d.kind == "sinusoid":
                amp = float(v)
                chans.append([] if amp == 0.0 else [(2, amp, d.frequency, d.phase)])
            else:
                chans.append(parse_terms(v, key))
    if d.scale != 1.0:
        chans = [[(kind, c * d.scale, a, b) for kind, c, a, b in ch] for ch in chans]
    return chans


def build_bank(scn: Scenario) -> SignalBank:
    """Every fault and disturbance channel of the scenario, in the order of ``CH_*``."""
    f = scn.faults
    chans = [parse_terms(f.eps, "faults.eps")]
    chans += [parse_terms(e, f"faults.eps_tau[{i}]") for i, e in enumerate(f.eps_tau)]
    chans += [parse_terms(f.T_d, "faults.T_d")]
    chans += [parse_terms(e, f"faults.tau_d[{i}]") for i, e in enumerate(f.tau_d)]
    chans += _disturbance_terms(scn.disturbance)
    chans += [parse_terms(e, f"faults.rotor_eps[{i}]") for i, e in enumerate(f.rotor_eps)]
    chans += [parse_terms(e, f"faults.rotor_bias[{i}]") for i, e in enumerate(f.rotor_bias)]
    since = 1.0 if f.clock == "since_onset" else 0.0
    onset = np.full(L.N_CH, f.onset)
    since_v = np.full(L.N_CH, since)
    onset[L.CH_D_F : L.CH_D_TAU + 3] = 0.0  # disturbances act from t = 0, on absolute time
    since_v[L.CH_D_F : L.CH_D_TAU + 3] = 0.0
    for j, t_j in enumerate(f.rotor_onsets()):
        onset[L.CH_ROTOR_EPS + j] = t_j
        onset[L.CH_ROTOR_BIAS + j] = t_j
    return SignalBank.build(chans, onset, since_v)


def pack_rotor_faults(f) -> np.ndarray:
    """The rotor fault modes (N_RF,): mode, stuck value and onset of each rotor."""
    rf = np.zeros(L.N_RF)
    rf[L.RF_MODE : L.RF_MODE + 4] = [ROTOR_MODES[m] for m in f.rotor_mode]
    rf[L.RF_VALUE : L.RF_VALUE + 4] = f.rotor_stuck_value
    rf[L.RF_ONSET : L.RF_ONSET + 4] = f.rotor_onsets()
    return rf


def rotor_stage_kind(scn: Scenario, bank: SignalBank) -> int:
    """How the desired wrench reaches the body (``layout.ROTOR_STAGE_*``)."""
    if scn.actuators.model == "rotors":
        return L.ROTOR_STAGE_ALLOCATE
    lo, hi = L.CH_ROTOR_EPS, L.CH_ROTOR_BIAS + 4
    if bank.start[hi] > bank.start[lo] or any(m != "ok" for m in scn.faults.rotor_mode):
        return L.ROTOR_STAGE_SPLIT
    return L.ROTOR_STAGE_NONE


def pack_sim(s, faults_onset: float, stage_kind: int) -> np.ndarray:
    """The ``[sim]`` section for the loop (``pack_run`` adds the measurement stage and the wind)."""
    sim = np.zeros(L.N_SIM)
    sim[L.S_DT] = s.dt
    sim[L.S_N_STEPS] = round(s.t_final / s.dt)
    sim[L.S_CTRL_EVERY] = round(s.control_dt / s.dt)
    sim[L.S_LOG_EVERY] = round(s.log_dt / s.dt)
    sim[L.S_MAX_POS_ERR] = s.max_pos_err
    sim[L.S_MAX_OMEGA] = s.max_omega
    sim[L.S_PITCH_LIMIT] = 0.5 * math.pi - s.pitch_margin
    sim[L.S_WINDOW_START] = faults_onset + 10.0
    sim[L.S_FAULT_ONSET] = faults_onset
    sim[L.S_ROTOR_STAGE] = stage_kind
    return sim


def initial_state(init) -> np.ndarray:
    x = np.zeros(L.N_X)
    x[L.X_P : L.X_P + 3] = init.position
    x[L.X_V : L.X_V + 3] = init.velocity
    euler_to_quat(init.euler[0], init.euler[1], init.euler[2], x[L.X_Q : L.X_Q + 4])
    x[L.X_W : L.X_W + 3] = init.omega
    return x


# ---- the compiled loop ---------------------------------------------------------------------


@kernel
def _control(x, t, refout, veh, cp, cs, h, wk, vw, cout):
    """The control law named by ``cp[C_KIND]`` at time t for the reference ``refout`` at t."""
    kind = int(cp[L.C_KIND])
    if kind == LAW_SE3:
        se3_step(x, t, refout, veh, cp, cs, h, wk, vw, cout)
    elif kind == LAW_INDI:
        indi_step(x, t, refout, veh, cp, cs, h, wk, vw, cout)
    elif kind == LAW_PID:
        pid_step(x, t, refout, veh, cp, cs, h, wk, vw, cout)
    else:
        rftc_step(x, t, refout, veh, cp, cs, h, wk, vw, cout)


@kernel
def _log_row(row, t, x, refout, cout, sig, wrench, rotor, f_cmd, unalloc, stats, r_work, gam):
    row[L.L_T] = t
    for i in range(L.N_X):
        row[L.L_P + i] = x[i]
    quat_to_rotation(x[L.X_Q : L.X_Q + 4], r_work)
    rotation_to_euler(r_work, gam)
    for i in range(3):
        row[L.L_GAMMA + i] = gam[i]
        row[L.L_PR + i] = refout[L.RO_P + i]
        row[L.L_VR + i] = refout[L.RO_V + i]
        row[L.L_TAU_N + i] = cout[L.CO_TAU + i]
        row[L.L_TAU_BAR + i] = wrench[1 + i]
        row[L.L_UC + i] = cout[L.CO_UC + i]
        row[L.L_GC + i] = cout[L.CO_GC + i]
        row[L.L_GCD + i] = cout[L.CO_GCD + i]
        row[L.L_GCDD + i] = cout[L.CO_GCDD + i]
        row[L.L_SA + i] = cout[L.CO_SA + i]
        row[L.L_SP + i] = cout[L.CO_SP + i]
        row[L.L_REV + i] = stats[L.ST_REVERSALS + i]
    row[L.L_PSIR] = refout[L.RO_PSI]
    row[L.L_T_N] = cout[L.CO_T]
    row[L.L_T_BAR] = wrench[0]
    row[L.L_ETA] = cout[L.CO_ETA]
    for i in range(L.N_CH):
        row[L.L_SIG + i] = sig[i]
    for i in range(4):
        row[L.L_ROTOR + i] = rotor[i]
        row[L.L_ROTOR_CMD + i] = f_cmd[i]
        row[L.L_UNALLOC + i] = unalloc[i]


@kernel
def init_stats(stats):
    for i in range(L.N_STAT):
        stats[i] = 0.0
    for j in range(4):
        stats[L.ST_FCMD_MIN + j] = np.inf
        stats[L.ST_FCMD_MAX + j] = -np.inf
        stats[L.ST_ROTOR_MIN + j] = np.inf
        stats[L.ST_ROTOR_MAX + j] = -np.inf
        stats[L.ST_FCMD_MAX_AFTER_FAULT + j] = -np.inf
        stats[L.ST_FCMD_MIN_AFTER_FAULT + j] = np.inf
    stats[L.ST_UCZ_MIN] = np.inf
    stats[L.ST_UCZ_BAD_FIRST_T] = np.nan
    stats[L.ST_BARRIER_FIRST_T] = np.nan


@kernel
def _update_stats(stats, t, cout, cut, unalloc, f_cmd, rotor_stage, onset):
    stats[L.ST_CTRL_STEPS] += 1.0
    if cut:
        stats[L.ST_SAT_STEPS] += 1.0
    if t >= 1.0:
        stats[L.ST_CTRL_STEPS_AFTER_1S] += 1.0
        if cut:
            stats[L.ST_SAT_STEPS_AFTER_1S] += 1.0
    if int(cout[L.CO_FLAG]) & L.FLAG_FORCE_LIMIT:
        stats[L.ST_FORCE_LIMIT_STEPS] += 1.0
    if rotor_stage:
        for j in range(4):
            a = abs(unalloc[j])
            if a > stats[L.ST_UNALLOC_MAX + j]:
                stats[L.ST_UNALLOC_MAX + j] = a
            if f_cmd[j] < stats[L.ST_FCMD_MIN + j]:
                stats[L.ST_FCMD_MIN + j] = f_cmd[j]
            if f_cmd[j] > stats[L.ST_FCMD_MAX + j]:
                stats[L.ST_FCMD_MAX + j] = f_cmd[j]
            if t >= onset:
                if f_cmd[j] > stats[L.ST_FCMD_MAX_AFTER_FAULT + j]:
                    stats[L.ST_FCMD_MAX_AFTER_FAULT + j] = f_cmd[j]
                if f_cmd[j] < stats[L.ST_FCMD_MIN_AFTER_FAULT + j]:
                    stats[L.ST_FCMD_MIN_AFTER_FAULT + j] = f_cmd[j]
    thrust = cout[L.CO_T]
    if thrust > stats[L.ST_THRUST_MAX]:
        stats[L.ST_THRUST_MAX] = thrust
    for i in range(3):
        tau = cout[L.CO_TAU + i]
        a = abs(tau)
        if a > stats[L.ST_TORQUE_MAX + i]:
            stats[L.ST_TORQUE_MAX + i] = a
        if t >= 1.0 and a > stats[L.ST_TORQUE_MAX_AFTER_1S + i]:
            stats[L.ST_TORQUE_MAX_AFTER_1S + i] = a
        sgn = 1.0 if tau > 0.0 else (-1.0 if tau < 0.0 else 0.0)
        last = stats[L.ST_LAST_SIGN + i]
        if sgn != 0.0:
            if last != 0.0 and sgn != last:
                stats[L.ST_REVERSALS + i] += 1.0
            stats[L.ST_LAST_SIGN + i] = sgn
    ucz = cout[L.CO_UC + 2]
    if ucz < stats[L.ST_UCZ_MIN]:
        stats[L.ST_UCZ_MIN] = ucz
    if not ucz > 0.0:
        if stats[L.ST_UCZ_BAD_STEPS] == 0.0:
            stats[L.ST_UCZ_BAD_FIRST_T] = t
        stats[L.ST_UCZ_BAD_STEPS] += 1.0
    if int(cout[L.CO_FLAG]) & L.FLAG_BARRIER:
        if stats[L.ST_BARRIER_STEPS] == 0.0:
            stats[L.ST_BARRIER_FIRST_T] = t
        stats[L.ST_BARRIER_STEPS] += 1.0


@kernel
def _advance_rotors(stats, produced, f_cmd, f_act, decay):
    """After a step: the range of the thrusts the rotors produced, and each rotor's lagged thrust
    at the end of the step (``decay`` = exp(-dt / time constant), 0 without lag)."""
    for j in range(4):
        a = produced[j]
        if a < stats[L.ST_ROTOR_MIN + j]:
            stats[L.ST_ROTOR_MIN + j] = a
        if a > stats[L.ST_ROTOR_MAX + j]:
            stats[L.ST_ROTOR_MAX + j] = a
        f_act[j] = f_cmd[j] + (f_act[j] - f_cmd[j]) * decay


@kernel
def pitch_of_quat(q):
    """The Z-Y-X pitch theta of a unit quaternion: sin(theta) = -R[2, 0] = 2 (w y - x z)."""
    s = 2.0 * (q[0] * q[2] - q[1] * q[3])
    return math.asin(min(1.0, max(-1.0, s)))


@kernel
def _state_status(x, pos_err, theta, sim):
    """Divergence checks on a state, in order of severity."""
    for i in range(L.N_X):
        if not math.isfinite(x[i]):
            return L.EXIT_NONFINITE
    i = L.X_W
    w = math.sqrt(x[i] * x[i] + x[i + 1] * x[i + 1] + x[i + 2] * x[i + 2])
    if w > sim[L.S_MAX_OMEGA]:
        return L.EXIT_OMEGA_LIMIT
    if pos_err > sim[L.S_MAX_POS_ERR]:
        return L.EXIT_POSITION_LIMIT
    if abs(theta) >= sim[L.S_PITCH_LIMIT]:
        return L.EXIT_PITCH_SINGULAR
    return L.EXIT_RUNNING


@kernel
def init_loop(lp, stats, ref):
    """The loop state ``lp`` (N_LOOP,) and the statistics ``stats`` before the first step."""
    for i in range(L.N_LOOP):
        lp[i] = 0.0
    lp[L.LP_STATUS] = L.EXIT_RUNNING
    for j in range(4):
        lp[L.LP_HELD + j] = np.nan
    eval_reference(ref, 0.0, lp[L.LP_REFOUT : L.LP_REFOUT + L.N_REFOUT])  # the reference at the current t
    init_stats(stats)


# The steps below read these two globals. ``run_loop`` is compiled (and cached) with them as
# they are; ``loop_with_disturbance`` compiles the same code with a user function bound.
_HAS_USER = False
_user_disturbance = no_user_disturbance


def _steps_impl(x, sim, veh, cveh, ref, cp, cs, terms, start, onset, since, rf, log, stats, lp, k_stop, scratch):
    """``run_loop``'s steps, on the scratch arrays ``run_loop`` allocates (``scratch``, in the order
    unpacked below). Compiled as a kernel: it allocates nothing and counts no references."""
    dt = sim[L.S_DT]
    n = int(sim[L.S_N_STEPS])
    every = int(sim[L.S_CTRL_EVERY])
    log_every = int(sim[L.S_LOG_EVERY])
    h_ctrl = dt * every
    stage_kind = int(sim[L.S_ROTOR_STAGE])
    rotor_stage = stage_kind != L.ROTOR_STAGE_NONE
    ucz_stop = cp[L.C_UCZ_STOP] != 0.0
    barrier_stop = cp[L.C_BARRIER_SAT] == 0.0
    law = int(cp[L.C_KIND])
    bank = (terms, start, onset, since)

    # scratch: written before it is read within a step
    ks, xs, r_work, sig3, wrench3, rotor3, dist, user_buf, wk, vw, sig_log, wrench_log, rotor_log, gam, a_work = (
        scratch[:15]
    )
    xm, turb_work, air, decay = scratch[15:]
    # carried from segment to segment
    cout = lp[L.LP_COUT : L.LP_COUT + L.N_COUT]
    refout = lp[L.LP_REFOUT : L.LP_REFOUT + L.N_REFOUT]  # always the reference at the current t
    tau_n = lp[L.LP_TAU : L.LP_TAU + 3]
    f_cmd = lp[L.LP_F_CMD : L.LP_F_CMD + 4]  # the rotors: held command, thrust at the start of the step,
    f_act = lp[L.LP_F_ACT : L.LP_F_ACT + 4]
    unalloc = lp[L.LP_UNALLOC : L.LP_UNALLOC + 4]
    held = lp[L.LP_HELD : L.LP_HELD + 4]  # held values of 'hold' rotors
    meas = lp[L.LP_MEAS : L.LP_MEAS + (L.MAX_DELAY + 1) * L.N_X]  # the measurement ring
    sensed = sim[L.S_SENSORS] != 0.0
    delay = int(sim[L.S_DELAY])
    windy = sim[L.S_WIND_ON] != 0.0
    turbulent = windy and sim[L.S_TURB_ON] != 0.0
    turb = lp[L.LP_TURB : L.LP_TURB + 5]
    thrust_n = lp[L.LP_THRUST]
    status = int(lp[L.LP_STATUS])
    n_log = int(lp[L.LP_N_LOG])
    k0 = int(lp[L.LP_K])
    tc = veh[L.VEH_ROTOR_TAU]
    for i in range(3):  # exp(-(stage time - t) / time constant) at t, t + dt/2, t + dt; 0 without lag
        decay[i] = math.exp(-0.5 * i * dt / tc) if tc > 0.0 else 0.0
    rotors = (f_cmd, f_act, decay, rf, held)

    k_next = k0
    for k in range(k0, min(k_stop, n + 1)):
        k_next = k
        t = stage_time(k, dt, 0)
        if status == L.EXIT_RUNNING and k % every == 0:
            n_ctrl = int(lp[L.LP_N_CTRL])
            if sensed:  # the measurement stage: this step's measurement into the ring, the delayed one out
                slot = n_ctrl % (delay + 1)
                measure(x, sim, n_ctrl, meas[slot * L.N_X : (slot + 1) * L.N_X])
                old = (n_ctrl - delay if n_ctrl >= delay else 0) % (delay + 1)
                for i in range(L.N_X):
                    xm[i] = meas[old * L.N_X + i]
                _control(xm, t, refout, cveh, cp, cs, h_ctrl, wk, vw, cout)
            else:
                _control(x, t, refout, cveh, cp, cs, h_ctrl, wk, vw, cout)
            lp[L.LP_N_CTRL] = n_ctrl + 1
            thrust_n = cout[L.CO_T]
            for i in range(3):
                if t >= 1.0 and n_ctrl > 0:  # the torque's increments: its high-frequency content
                    d = cout[L.CO_TAU + i] - tau_n[i]
                    stats[L.ST_DTAU_SQ + i] += d * d
                tau_n[i] = cout[L.CO_TAU + i]
            cut = False
            if stage_kind == L.ROTOR_STAGE_ALLOCATE:
                cut = allocate(
                    thrust_n,
                    tau_n,
                    veh[L.VEH_ARM],
                    veh[L.VEH_ANTI_TORQUE],
                    veh[L.VEH_F_MIN],
                    veh[L.VEH_F_MAX],
                    f_cmd,
                    unalloc,
                    a_work,
                    veh[L.VEH_LAYOUT] != 0.0,
                )
                if cut and law == LAW_INDI:
                    indi_allocated(cs, veh, h_ctrl, unalloc)  # actuator feedback of saturation
            elif stage_kind == L.ROTOR_STAGE_SPLIT:
                unmix(thrust_n, tau_n, veh[L.VEH_ARM], veh[L.VEH_ANTI_TORQUE], f_cmd, veh[L.VEH_LAYOUT] != 0.0)
            if k == 0:
                for j in range(4):
                    f_act[j] = f_cmd[j]  # the rotors start at their first command
            if k < n:
                _update_stats(stats, t, cout, cut, unalloc, f_cmd, rotor_stage, sim[L.S_FAULT_ONSET])
            flag = int(cout[L.CO_FLAG])
            if flag & L.FLAG_BARRIER and barrier_stop:
                status = L.EXIT_BARRIER_LEFT
            elif flag & L.FLAG_UCZ and ucz_stop:
                status = L.EXIT_UCZ_NONPOSITIVE
            elif not (
                math.isfinite(thrust_n)
                and math.isfinite(tau_n[0])
                and math.isfinite(tau_n[1])
                and math.isfinite(tau_n[2])
            ):
                status = L.EXIT_NONFINITE
        if status == L.EXIT_RUNNING and k == n:
            status = L.EXIT_COMPLETED
        if rotor_stage:
            for j in range(4):  # lock-in-place: capture the thrust at the first step at or after onset
                if int(rf[L.RF_MODE + j]) == ROTOR_HOLD and t >= rf[L.RF_ONSET + j] and held[j] != held[j]:
                    held[j] = f_act[j]
        if k % log_every == 0 or status != L.EXIT_RUNNING:
            eval_channels(terms, start, onset, since, t, sig_log)
            if rotor_stage:
                rotor_thrusts(f_cmd, f_act, decay[0], t, sig_log, rf, held, veh, rotor_log)
            applied_wrench(thrust_n, tau_n, rotor_log, sig_log, veh, rotor_stage, wrench_log)
            _log_row(
                log[n_log % log.shape[0]],
                t,
                x,
                refout,
                cout,
                sig_log,
                wrench_log,
                rotor_log,
                f_cmd,
                unalloc,
                stats,
                r_work,
                gam,
            )
            n_log += 1
        if status != L.EXIT_RUNNING:
            break
        stage_inputs(k, k > k0, dt, thrust_n, tau_n, bank, veh, rotor_stage, rotors, sig3, wrench3, rotor3)
        for s in range(4):  # classical RK4, as dynamics.rk4_step, plus the user disturbance
            rk4_stage_state(x, ks, s, dt, xs)
            w = rk4_stage_disturbance(sig3, s, dist)
            if _HAS_USER:
                for i in range(6):
                    user_buf[i] = 0.0
                _user_disturbance(stage_time(k, dt, rk4_stage_half_steps(s)), xs, user_buf)
                for i in range(6):
                    dist[i] += user_buf[i]
            if windy:  # drag from the air's velocity at this stage
                wind_velocity(sim, turb, stage_time(k, dt, rk4_stage_half_steps(s)), air)
                drag_force(sim, xs[L.X_V : L.X_V + 3], air, dist)
            plant_derivative(xs, wrench3[w, 0], wrench3[w, 1:4], dist[0:3], dist[3:6], veh, r_work, ks[s])
        rk4_combine(x, ks, dt)
        if turbulent:
            turbulence_advance(sim, turb, k, turb_work)
        if rotor_stage:
            _advance_rotors(stats, rotor3[0], f_cmd, f_act, decay[2])
        k_next = k + 1
        t_new = stage_time(k, dt, 2)
        eval_reference(ref, t_new, refout)
        e2 = 0.0
        for i in range(3):
            e = x[i] - refout[L.RO_P + i]
            e2 += e * e
        e = math.sqrt(e2)
        theta = pitch_of_quat(x[L.X_Q : L.X_Q + 4])
        status = _state_status(x, e, theta, sim)
        if t_new >= sim[L.S_WINDOW_START]:
            stats[L.ST_SQ_ERR_SUM] += e2
            stats[L.ST_SQ_ERR_N] += 1.0
        if t_new >= sim[L.S_FAULT_ONSET] and e > stats[L.ST_PEAK_AFTER_FAULT]:
            stats[L.ST_PEAK_AFTER_FAULT] = e
        if abs(theta) > stats[L.ST_THETA_ABS_MAX]:
            stats[L.ST_THETA_ABS_MAX] = abs(theta)
    lp[L.LP_K] = k_next
    lp[L.LP_N_LOG] = n_log
    lp[L.LP_STATUS] = status
    lp[L.LP_THRUST] = thrust_n
    return status


def _run_loop_impl(x, sim, veh, cveh, ref, cp, cs, terms, start, onset, since, rf, log, stats, lp, k_stop):
    """Advance one vehicle from step ``lp[LP_K]`` up to step ``k_stop`` (a segment of its run).

    ``veh`` is the plant (and its rotors), ``cveh`` the vehicle as the controller knows it (its
    model mass and inertia, ``Scenario.model_vehicle``; the same values without model mismatch).

    ``x`` (N_X,), ``cs`` (controller state), ``log``, ``stats`` and the loop state ``lp``
    (N_LOOP, ``init_loop`` before the first segment) are updated in place and hold everything
    the next segment needs: a run flown in any number of segments is bit for bit the run
    flown in one (``k_stop = n_steps + 1``). ``terms, start, onset, since`` are the signal
    bank, ``rf`` (N_RF,) the rotor fault modes. ``log`` must have at least
    ``n_steps // log_every + 2`` rows of ``N_LOG``. Setting ``lp[LP_STATUS] = EXIT_INTERRUPTED``
    before a call logs the current state and ends the run there.
    Returns the exit status (EXIT_RUNNING while the run goes on).

    The only function of the loop that allocates (its scratch, once a segment): the steps
    themselves (``_steps``) and every kernel they call count no references (``vtolftc._jit``).
    """
    scratch = (
        np.empty((4, L.N_X)),  # ks: the RK4 stage derivatives
        np.empty(L.N_X),  # xs: the state at a stage
        np.empty((3, 3)),  # r_work: R(q)
        np.empty((3, L.N_CH)),  # sig3: the signals at t, t + h/2, t + h
        np.empty((3, 4)),  # wrench3: the applied wrench at those times
        np.zeros((3, 4)),  # rotor3: the rotor thrusts at those times (0 without a rotor stage)
        np.empty(6),  # dist: the disturbance at a stage
        np.zeros(6),  # user_buf: the user disturbance at a stage
        np.empty((4, 3, 3)),  # wk: the controller's matrices
        np.empty((5, 3)),  # vw: the controller's vectors
        np.empty(L.N_CH),  # sig_log, wrench_log, rotor_log: what a log row records
        np.empty(4),
        np.zeros(4),
        np.empty(3),  # gam: Euler angles of a log row
        np.empty(4),  # a_work: the allocator's
        np.empty(L.N_X),  # xm: the measured state
        np.empty(10),  # turb_work: the turbulence filters'
        np.empty(3),  # air: the air's velocity
        np.empty(3),  # decay: the rotor lag factors at the three stage times
    )
    return _steps(x, sim, veh, cveh, ref, cp, cs, terms, start, onset, since, rf, log, stats, lp, k_stop, scratch)


_steps = kernel(_steps_impl)
run_loop = allocating(_run_loop_impl)


def loop_with_disturbance(fn):
    """The loop of ``run_loop`` compiled with ``fn(t, x, out6)`` added at every RK4 stage."""
    from numba.core.registry import CPUDispatcher

    if not isinstance(fn, CPUDispatcher):
        if not callable(fn):
            raise ConfigTypeError("disturbance_fn", fn, "a function fn(t, x, out) that numba can compile, or None")
        fn = njit(fn)
    scope = dict(globals(), _HAS_USER=True, _user_disturbance=fn)
    # not cached: the cache would know these by their code, which is that of the loop without fn
    steps = njit(error_model="numpy", _nrt=False)(types.FunctionType(_steps_impl.__code__, scope, "steps_user"))
    loop = types.FunctionType(_run_loop_impl.__code__, dict(globals(), _steps=steps), "run_loop_user")
    return njit(error_model="numpy")(loop)


# ---- the Python shell ----------------------------------------------------------------------

SEGMENT_SECONDS = 0.05  # wall time a loop segment aims at: a stop request is seen within about this


def _as_scenario(scenario) -> Scenario:
    if isinstance(scenario, Scenario):
        return scenario
    if isinstance(scenario, (str, Path)):
        from .config import load_scenario

        return load_scenario(scenario)
    raise ConfigTypeError("scenario", scenario, "a vtolftc.Scenario, a preset name or the path of a TOML file")


@dataclass
class PackedRun:
    """One run as the compiled loop takes it: every array ``run_loop`` reads, packed from a
    scenario flown by a controller (``pack_run``). ``x`` and ``cs`` are updated in place."""

    x: np.ndarray
    sim: np.ndarray
    veh: np.ndarray
    cveh: np.ndarray
    ref: np.ndarray
    cp: np.ndarray
    cs: np.ndarray
    bank: SignalBank
    rf: np.ndarray
    stage_kind: int

    @property
    def n_steps(self) -> int:
        return int(self.sim[L.S_N_STEPS])

    def loop_args(self, log, stats, lp) -> tuple:
        """The arguments of ``run_loop`` but the last (``k_stop``)."""
        b = self.bank
        return (self.x, self.sim, self.veh, self.cveh, self.ref, self.cp, self.cs,
                b.terms, b.start, b.onset, b.since_onset, self.rf, log, stats, lp)  # fmt: skip


def pack_run(flown: Scenario, controller: str) -> PackedRun:
    """``flown`` (a scenario already ``with_controller(controller)``) packed for the loop."""
    bank = build_bank(flown)
    stage_kind = rotor_stage_kind(flown, bank)
    veh = pack_vehicle(flown.vehicle, flown.actuators)
    model = flown.model_vehicle()
    law = controller_spec(controller).law
    sim = pack_sim(flown.sim, flown.faults.first_onset(), stage_kind)
    pack_sensors(flown.sensors, flown.sim.control_dt, sim)
    pack_wind(flown.disturbance, flown.vehicle, flown.sim.dt, sim)
    return PackedRun(
        x=initial_state(flown.initial),
        sim=sim,
        veh=veh,
        cveh=pack_model(veh, model),
        ref=pack_reference(flown.reference),
        cp=pack_controller(flown.controller, flown.sim.control_dt, model, flown.actuators, law),
        cs=np.zeros(L.N_CSTATE),
        bank=bank,
        rf=pack_rotor_faults(flown.faults),
        stage_kind=stage_kind,
    )


def simulate(
    scenario: Scenario | str | Path,
    controller: str = "rftc",
    disturbance_fn=None,
    *,
    stop: Callable[[], bool] | None = None,
    progress: Callable[[float, float], None] | None = None,
    segment_steps: int | None = None,
) -> SimulationResult:
    """Fly ``scenario`` with the named controller and return the whole record.

    The compiled loop runs in segments of about ``SEGMENT_SECONDS`` of wall time and returns to
    Python between them, with its whole state kept: the result is bit for bit that of one call.

    Args:
        scenario: a Scenario (``vtolftc.load_scenario``), or a preset name or TOML path.
        controller: ``"rftc"`` (the paper's law) or ``"baseline"`` (without its
            fault-tolerant terms).
        disturbance_fn: optional extra disturbance ``fn(t, x, out)`` writing
            ``out[0:3] = d_f`` (earth frame, N) and ``out[3:6] = d_tau`` (body frame, N m) for
            time ``t`` and plant state ``x`` (13,); ``out`` is zero before each call. It is
            compiled with numba (nopython) and added at every RK4 stage to the scenario's own
            disturbance.
        stop: called between segments; when it returns True the run ends there with status
            ``INTERRUPTED`` and the data so far (the command line passes its Ctrl-C/SIGTERM flag).
        progress: called between segments with (t, t_final) [s].
        segment_steps: integration steps per segment; None adapts it to ``SEGMENT_SECONDS``.

    Raises:
        ConfigError / ConfigTypeError: a scenario, controller or function that is not allowed.
    """
    notice_if_uncached()
    flown = _as_scenario(scenario).with_controller(controller)  # raises ConfigError for an unknown name
    if segment_steps is not None and (
        isinstance(segment_steps, bool) or not isinstance(segment_steps, int) or segment_steps < 1
    ):
        raise ConfigTypeError("segment_steps", segment_steps, "a whole number of steps >= 1, or None")
    loop = run_loop if disturbance_fn is None else loop_with_disturbance(disturbance_fn)
    run = pack_run(flown, controller)
    n_steps = run.n_steps
    log = np.zeros((log_rows(flown.sim), L.N_LOG))
    stats = np.zeros(L.N_STAT)
    lp = np.zeros(L.N_LOOP)
    init_loop(lp, stats, run.ref)
    args = run.loop_args(log, stats, lp)
    stage_kind = run.stage_kind

    t0 = time.perf_counter()
    compile_s = 0.0
    seg = 1  # the first call loads (or compiles) the loop: it is timed apart, as compile_time_s
    code = L.EXIT_RUNNING
    first = True
    while code == L.EXIT_RUNNING:
        if stop is not None and stop():
            lp[L.LP_STATUS] = L.EXIT_INTERRUPTED
        k0 = int(lp[L.LP_K])
        ts = time.perf_counter()
        try:
            code = loop(*args, min(k0 + seg, n_steps + 1))
        except errors.TypingError as exc:
            raise ConfigError(
                "disturbance_fn", disturbance_fn, f"a function numba can compile: fn(t, x, out) ({str(exc)[:200]})"
            ) from None
        took = time.perf_counter() - ts
        if first:
            compile_s = took
            first = False
            seg = segment_steps or 256
        elif segment_steps is None and took > 0.0:
            seg = int(min(max(seg * SEGMENT_SECONDS / took, 256), 4 * seg))
        if progress is not None:
            progress(stage_time(int(lp[L.LP_K]), flown.sim.dt, 0), flown.sim.t_final)
    wall = time.perf_counter() - t0
    k_end = int(lp[L.LP_K])
    return SimulationResult(
        scenario=flown,
        controller=controller,
        status=ExitStatus(int(code)),
        log=log[: int(lp[L.LP_N_LOG])].copy(),
        stats=stats.copy(),
        t_end=float(stage_time(k_end, flown.sim.dt, 0)),
        steps=k_end,
        wall_time_s=wall - compile_s,
        rotor_stage=stage_kind != L.ROTOR_STAGE_NONE,
        compile_time_s=compile_s,
    )


def control_steps(scenario: Scenario, times, states, controller: str | None = None) -> np.ndarray:
    """The law stepped at each of ``times`` on the given plant states, its memory kept between steps.

    ``states`` (n, N_X), ``times`` (n,) [s], spaced by ``sim.control_dt`` as the law's estimators
    assume. The reference is the scenario's. Returns the controller outputs (n, N_COUT), layout
    ``layout.CO_*``. The first step starts from fresh controller state (zero command derivatives).
    The steps are ``vtolftc.Controller.step``'s: one stepping path.
    """
    from .stepping import Controller

    ctrl = Controller(scenario, controller or "rftc")
    states = np.atleast_2d(np.asarray(states, dtype=np.float64))
    return np.array([ctrl.step(float(t), states[i]).diagnostics for i, t in enumerate(np.asarray(times, dtype=float))])


def control_at(scenario: Scenario, t: float = 0.0, x=None, controller: str | None = None) -> np.ndarray:
    """One control step from the scenario's initial state (or ``x``) at time ``t``.

    Returns the controller output (N_COUT,), layout ``layout.CO_*``: what (20)-(28) command
    for that state with fresh controller state (zero command derivatives).
    """
    flown = scenario if controller is None else scenario.with_controller(controller)
    state = initial_state(flown.initial) if x is None else np.array(x, dtype=np.float64)
    return control_steps(flown, [t], [state])[0]
