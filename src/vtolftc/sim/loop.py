"""The compiled loop: one vehicle's run advanced step by step, in segments (``run_loop``).

At every control instant the control law (``control.registry.control_step``) runs on the state
as measured (the exact state, or the measurement stage's with ``[sensors]``) and its output
(T_n, tau_n) is held (zero-order hold) for ``sim.control_dt``; the rotor stage allocates it or
splits it over the rotors, and calls the law's ``allocated`` hook when it cut the command.
Between control instants the plant is advanced by classical RK4 with step ``sim.dt``; faults,
disturbances and wind are evaluated at every RK4 stage. The loop logs a row every
``sim.log_dt`` and keeps running statistics over every control step.

``run_loop`` advances one vehicle; its arguments are flat arrays, so a batch of vehicles is the
same call inside a parallel loop over a leading axis (``vtolftc.sim.batch``).
"""

from __future__ import annotations

import math

import numpy as np
from llvmlite import ir
from numba import carray, cfunc, njit, prange
from numba import types as nb
from numba.core import errors as nb_errors
from numba.extending import intrinsic

from .._jit import CACHE_FOLDER, allocating, kernel, leaf, releasing
from ..base import elementary
from ..base import records as L
from ..control.registry import allocated, control_step
from ..errors import ConfigError, ConfigTypeError
from ..model.actuators import (
    ALLOC_WORK,
    LAYOUT_MATRIX,
    ROTOR_HOLD,
    allocate_wrench,
    lag_decay,
    mark_out,
    rotor_thrusts,
    unmix,
    unmix_matrix,
)
from ..model.dynamics import (
    applied_wrench,
    plant_derivative,
    rk4_combine,
    rk4_stage_disturbance,
    rk4_stage_half_steps,
    rk4_stage_state,
    stage_signals,
    stage_time,
    stage_wrench,
)
from ..model.fdi import FDI_WORK, fdi_step
from ..model.references import eval_reference
from ..model.rotation import quat_to_rotation, rotation_to_euler
from ..model.sensors import measure
from ..model.signals import eval_channels
from ..model.wind import drag_force, turbulence_advance, wind_velocity


@kernel
def _log_row(row, t, x, refout, cout, sig, wrench, rotor, f_cmd, unalloc, stats, r_work, gam):
    row[L.LOG_T] = t
    for i in range(L.N_X):
        row[L.LOG_P + i] = x[i]
    quat_to_rotation(x[L.X_Q : L.X_Q + 4], r_work)
    rotation_to_euler(r_work, gam)
    for i in range(3):
        row[L.LOG_GAMMA + i] = gam[i]
        row[L.LOG_PR + i] = refout[L.RO_P + i]
        row[L.LOG_VR + i] = refout[L.RO_V + i]
        row[L.LOG_TAU_N + i] = cout[L.CO_TAU + i]
        row[L.LOG_TAU_BAR + i] = wrench[1 + i]
        row[L.LOG_UC + i] = cout[L.CO_UC + i]
        row[L.LOG_GC + i] = cout[L.CO_GC + i]
        row[L.LOG_GCD + i] = cout[L.CO_GCD + i]
        row[L.LOG_GCDD + i] = cout[L.CO_GCDD + i]
        row[L.LOG_SA + i] = cout[L.CO_SA + i]
        row[L.LOG_SP + i] = cout[L.CO_SP + i]
        row[L.LOG_REV + i] = stats[L.STAT_REVERSALS + i]
    row[L.LOG_PSIR] = refout[L.RO_PSI]
    row[L.LOG_T_N] = cout[L.CO_T]
    row[L.LOG_T_BAR] = wrench[0]
    row[L.LOG_ETA] = cout[L.CO_ETA]
    for i in range(L.N_CH):
        row[L.LOG_SIG + i] = sig[i]
    for i in range(L.MAX_ROTORS):
        row[L.LOG_ROTOR + i] = rotor[i]
        row[L.LOG_ROTOR_CMD + i] = f_cmd[i]
    for i in range(4):
        row[L.LOG_UNALLOC + i] = unalloc[i]


@kernel
def init_stats(stats):
    for i in range(L.N_STAT):
        stats[i] = 0.0
    for j in range(L.MAX_ROTORS):
        stats[L.STAT_FCMD_MIN + j] = np.inf
        stats[L.STAT_FCMD_MAX + j] = -np.inf
        stats[L.STAT_ROTOR_MIN + j] = np.inf
        stats[L.STAT_ROTOR_MAX + j] = -np.inf
        stats[L.STAT_FCMD_MAX_AFTER_FAULT + j] = -np.inf
        stats[L.STAT_FCMD_MIN_AFTER_FAULT + j] = np.inf
    stats[L.STAT_UCZ_MIN] = np.inf
    stats[L.STAT_UCZ_BAD_FIRST_T] = np.nan
    stats[L.STAT_BARRIER_FIRST_T] = np.nan
    stats[L.STAT_FDI_FIRST_T] = np.nan
    stats[L.STAT_FDI_FIRST_ROTOR] = np.nan


@kernel
def _update_stats(stats, t, cout, cut, unalloc, f_cmd, rotor_stage, onset, n_rot):
    stats[L.STAT_CTRL_STEPS] += 1.0
    if cut:
        stats[L.STAT_SAT_STEPS] += 1.0
    if t >= 1.0:
        stats[L.STAT_CTRL_STEPS_AFTER_1S] += 1.0
        if cut:
            stats[L.STAT_SAT_STEPS_AFTER_1S] += 1.0
    if int(cout[L.CO_FLAG]) & L.FLAG_FORCE_LIMIT:
        stats[L.STAT_FORCE_LIMIT_STEPS] += 1.0
    if rotor_stage:
        for j in range(4):
            a = abs(unalloc[j])
            if a > stats[L.STAT_UNALLOC_MAX + j]:
                stats[L.STAT_UNALLOC_MAX + j] = a
            if t >= onset and a > stats[L.STAT_UNALLOC_MAX_AFTER_FAULT + j]:
                stats[L.STAT_UNALLOC_MAX_AFTER_FAULT + j] = a
        if n_rot == 4:  # a quadrotor: a constant trip count, unrolled without a test per rotor
            for j in range(4):
                _command_range(stats, t, f_cmd, onset, j)
        else:
            for j in range(L.MAX_ROTORS):
                if j < n_rot:
                    _command_range(stats, t, f_cmd, onset, j)
    thrust = cout[L.CO_T]
    if thrust > stats[L.STAT_THRUST_MAX]:
        stats[L.STAT_THRUST_MAX] = thrust
    for i in range(3):
        tau = cout[L.CO_TAU + i]
        a = abs(tau)
        if a > stats[L.STAT_TORQUE_MAX + i]:
            stats[L.STAT_TORQUE_MAX + i] = a
        if t >= 1.0 and a > stats[L.STAT_TORQUE_MAX_AFTER_1S + i]:
            stats[L.STAT_TORQUE_MAX_AFTER_1S + i] = a
        sgn = 1.0 if tau > 0.0 else (-1.0 if tau < 0.0 else 0.0)
        last = stats[L.STAT_LAST_SIGN + i]
        if sgn != 0.0:
            if last != 0.0 and sgn != last:
                stats[L.STAT_REVERSALS + i] += 1.0
            stats[L.STAT_LAST_SIGN + i] = sgn
    ucz = cout[L.CO_UC + 2]
    if ucz < stats[L.STAT_UCZ_MIN]:
        stats[L.STAT_UCZ_MIN] = ucz
    if not ucz > 0.0:
        if stats[L.STAT_UCZ_BAD_STEPS] == 0.0:
            stats[L.STAT_UCZ_BAD_FIRST_T] = t
        stats[L.STAT_UCZ_BAD_STEPS] += 1.0
    if int(cout[L.CO_FLAG]) & L.FLAG_BARRIER:
        if stats[L.STAT_BARRIER_STEPS] == 0.0:
            stats[L.STAT_BARRIER_FIRST_T] = t
        stats[L.STAT_BARRIER_STEPS] += 1.0


@leaf
def _command_range(stats, t, f_cmd, onset, j):
    """Rotor j's command range, over the run and after the fault's onset."""
    if f_cmd[j] < stats[L.STAT_FCMD_MIN + j]:
        stats[L.STAT_FCMD_MIN + j] = f_cmd[j]
    if f_cmd[j] > stats[L.STAT_FCMD_MAX + j]:
        stats[L.STAT_FCMD_MAX + j] = f_cmd[j]
    if t >= onset:
        if f_cmd[j] > stats[L.STAT_FCMD_MAX_AFTER_FAULT + j]:
            stats[L.STAT_FCMD_MAX_AFTER_FAULT + j] = f_cmd[j]
        if f_cmd[j] < stats[L.STAT_FCMD_MIN_AFTER_FAULT + j]:
            stats[L.STAT_FCMD_MIN_AFTER_FAULT + j] = f_cmd[j]


@kernel
def advance_rotors(stats, produced, f_cmd, f_act, decay_up, decay_down, n_rot):
    """After a step: the range of the thrusts the rotors produced, and each rotor's lagged thrust
    at the end of the step (``decay_*`` = exp(-dt / time constant) spinning up and down, 0 without lag)."""
    if n_rot == 4:  # a quadrotor: a constant trip count, unrolled without a test per rotor
        for j in range(4):
            _advance_rotor(j, stats, produced, f_cmd, f_act, decay_up, decay_down)
    else:
        for j in range(L.MAX_ROTORS):  # a fixed trip count (the compiler unrolls it), the vehicle's n rotors
            if j < n_rot:
                _advance_rotor(j, stats, produced, f_cmd, f_act, decay_up, decay_down)


@leaf
def _advance_rotor(j, stats, produced, f_cmd, f_act, decay_up, decay_down):
    a = produced[j]
    if a < stats[L.STAT_ROTOR_MIN + j]:
        stats[L.STAT_ROTOR_MIN + j] = a
    if a > stats[L.STAT_ROTOR_MAX + j]:
        stats[L.STAT_ROTOR_MAX + j] = a
    f_act[j] = f_cmd[j] + (f_act[j] - f_cmd[j]) * lag_decay(f_cmd[j], f_act[j], decay_up, decay_down)


@kernel
def pitch_of_quat(q):
    """The Z-Y-X pitch theta of a unit quaternion: sin(theta) = -R[2, 0] = 2 (w y - x z)."""
    s = 2.0 * (q[0] * q[2] - q[1] * q[3])
    return elementary.asin(min(1.0, max(-1.0, s)))


@kernel
def _state_status(x, pos_err, theta, sim):
    """Divergence checks on a state, in order of severity."""
    for i in range(L.N_X):
        if not math.isfinite(x[i]):
            return L.EXIT_NONFINITE
    i = L.X_W
    w = math.sqrt(x[i] * x[i] + x[i + 1] * x[i + 1] + x[i + 2] * x[i + 2])
    if w > sim[L.SIM_MAX_OMEGA]:
        return L.EXIT_OMEGA_LIMIT
    if pos_err > sim[L.SIM_MAX_POS_ERR]:
        return L.EXIT_POSITION_LIMIT
    if abs(theta) >= sim[L.SIM_PITCH_LIMIT]:
        return L.EXIT_PITCH_SINGULAR
    return L.EXIT_RUNNING


@kernel
def init_loop(lp, stats, ref):
    """The loop state ``lp`` (N_LOOP,) and the statistics ``stats`` before the first step."""
    for i in range(L.N_LOOP):
        lp[i] = 0.0
    lp[L.LOOP_STATUS] = L.EXIT_RUNNING
    for j in range(L.MAX_ROTORS):
        lp[L.LOOP_HELD + j] = np.nan
    lp[L.LOOP_FDI_CAND] = -1.0
    eval_reference(ref, 0.0, lp[L.LOOP_REFOUT : L.LOOP_REFOUT + L.N_REFOUT])  # the reference at the current t
    init_stats(stats)


@leaf
def _ring_slots(n_ctrl, delay):
    """The measurement ring's slot control step ``n_ctrl`` writes, and the slot of the measurement
    it is given (``delay`` control periods old; the first measurement until there is one that old)."""
    return n_ctrl % (delay + 1), (n_ctrl - delay if n_ctrl >= delay else 0) % (delay + 1)


@leaf
def _measure_and_control(x, t, sim, cveh, cp, cs, h_ctrl, refout, wk, vw, cout, meas, xm, lp):
    """Phase 1, at a control instant: this step's measurement into the ring and the delayed one
    out (with ``[sensors]``), then the law on it (or on the exact state). Returns the number of
    control steps taken before this one."""
    n_ctrl = int(lp[L.LOOP_N_CTRL])
    if sim[L.SIM_SENSORS] != 0.0:
        slot, old = _ring_slots(n_ctrl, int(sim[L.SIM_DELAY]))
        measure(x, sim, n_ctrl, meas[slot * L.N_X : (slot + 1) * L.N_X])
        for i in range(L.N_X):
            xm[i] = meas[old * L.N_X + i]
        control_step(xm, t, refout, cveh, cp, cs, h_ctrl, wk, vw, cout)
    else:
        control_step(x, t, refout, cveh, cp, cs, h_ctrl, wk, vw, cout)
    lp[L.LOOP_N_CTRL] = n_ctrl + 1
    return n_ctrl


@leaf
def stage_command(k, t, n_ctrl, sim, veh, cout, tau_n, f_cmd, f_act, unalloc, a_work, rf, held, stats):
    """Phase 2, at a control instant: hold the law's wrench and bring it to the rotors (allocation, or
    the exact split); at the first step the rotors start at their command. Returns whether the
    allocation cut the command (the loop then calls the law's ``allocated`` hook: actuator feedback
    of saturation)."""
    for i in range(3):
        if t >= 1.0 and n_ctrl > 0:  # the torque's increments: its high-frequency content
            d = cout[L.CO_TAU + i] - tau_n[i]
            stats[L.STAT_DTAU_SQ + i] += d * d
        tau_n[i] = cout[L.CO_TAU + i]
    stage_kind = int(sim[L.SIM_ROTOR_STAGE])
    cut = False
    if stage_kind == L.ROTOR_STAGE_ALLOCATE:
        cut = allocate_wrench(cout[L.CO_T], tau_n, veh, t, rf, held, f_act, f_cmd, unalloc, a_work)
    elif stage_kind == L.ROTOR_STAGE_SPLIT:
        if int(veh[L.VEH_LAYOUT]) == LAYOUT_MATRIX:
            unmix_matrix(cout[L.CO_T], tau_n, veh, f_cmd, a_work)
        else:
            unmix(cout[L.CO_T], tau_n, veh[L.VEH_ARM], veh[L.VEH_ANTI_TORQUE], f_cmd, veh[L.VEH_LAYOUT] != 0.0)
    if k == 0:
        n_rot = int(veh[L.VEH_N_ROTORS])
        for j in range(n_rot):
            f_act[j] = f_cmd[j]  # the rotors start at their first command
    return cut


@leaf
def control_status(k, n, t, sim, veh, cp, cout, cut, unalloc, f_cmd, stats):
    """Phase 2, after the law's hook: the control statistics (before the last step), and the exit
    status the law's output asks for (EXIT_RUNNING to go on)."""
    if k < n:
        _update_stats(stats, t, cout, cut, unalloc, f_cmd, int(sim[L.SIM_ROTOR_STAGE]) != L.ROTOR_STAGE_NONE,
                      sim[L.SIM_FAULT_ONSET], int(veh[L.VEH_N_ROTORS]))  # fmt: skip
    flag = int(cout[L.CO_FLAG])
    if flag & L.FLAG_BARRIER and cp[L.C_BARRIER_STOP] != 0.0:
        return L.EXIT_BARRIER_LEFT
    if flag & L.FLAG_UCZ and cp[L.C_UCZ_STOP] != 0.0:
        return L.EXIT_UCZ_NONPOSITIVE
    thrust_n = cout[L.CO_T]
    tau = L.CO_TAU
    if not (math.isfinite(thrust_n) and math.isfinite(cout[tau]) and math.isfinite(cout[tau + 1])
            and math.isfinite(cout[tau + 2])):  # fmt: skip
        return L.EXIT_NONFINITE
    return L.EXIT_RUNNING


@leaf
def _allocate(k, n, t, n_ctrl, sim, veh, cveh, cp, cs, h_ctrl, cout, tau_n, f_cmd, f_act, unalloc, a_work, stats, rf,
              held):  # fmt: skip
    """Phase 2, at a control instant: the rotor stage (``stage_command``), the law's ``allocated``
    hook where it cut the command, the statistics and the exit status (``control_status``)."""
    cut = stage_command(k, t, n_ctrl, sim, veh, cout, tau_n, f_cmd, f_act, unalloc, a_work, rf, held, stats)
    if cut:
        allocated(cp, cs, cveh, h_ctrl, unalloc)  # the law's hook: actuator feedback of saturation
    return control_status(k, n, t, sim, veh, cp, cout, cut, unalloc, f_cmd, stats)


@leaf
def capture_held(t, rf, held, f_act, n_rot):
    """Lock-in-place: a 'hold' rotor's thrust is captured at the first step at or after its onset."""
    for j in range(L.MAX_ROTORS):
        if j < n_rot and int(rf[L.RF_MODE + j]) == ROTOR_HOLD and t >= rf[L.RF_ONSET + j] and held[j] != held[j]:
            held[j] = f_act[j]


@leaf
def log_now(row, t, x, veh, terms, start, onset, since, n_ch, rf, refout, cout, thrust_n, tau_n, f_cmd, f_act, held,
            decay, unalloc, stats, rotor_stage, sig_log, wrench_log, rotor_log, r_work, gam):  # fmt: skip
    """Phase 3: one log row at t (the first ``n_ch`` signals, the rotors and the wrench as applied now)."""
    eval_channels(terms, start, onset, since, n_ch, t, sig_log)
    if rotor_stage:
        rotor_thrusts(f_cmd, f_act, decay[0, 0], decay[1, 0], t, sig_log, rf, held, veh, rotor_log)
    applied_wrench(thrust_n, tau_n, rotor_log, sig_log, veh, rotor_stage, wrench_log)
    _log_row(row, t, x, refout, cout, sig_log, wrench_log, rotor_log, f_cmd, unalloc, stats, r_work, gam)


# The scratch's user_buf (``make_scratch``): [0:6] the user's disturbance at a stage; [USER_ADDRESS] the address of
# the user's compiled function (``UserDisturbanceLoop``; 0: none, the loop calls nothing); [USER_RAISED] the time
# [s] of the first stage at which it raised (NaN: it has not)
USER_ADDRESS = 6
USER_RAISED = 7


@intrinsic
def _call_c(typingctx, address, t, x, out):
    """Call the C function ``void f(double t, double *x, double *out)`` at ``address`` (a float64 holding
    the integer address, exact below 2**53) with the data of the arrays ``x`` and ``out``."""
    sig = nb.void(address, t, x, out)

    def codegen(context, builder, signature, args):
        addr, tt, xa, oa = args
        xp = context.make_array(signature.args[2])(context, builder, xa).data
        op = context.make_array(signature.args[3])(context, builder, oa).data
        fnty = ir.FunctionType(ir.VoidType(), [ir.DoubleType(), xp.type, op.type])
        fptr = builder.inttoptr(builder.fptoui(addr, ir.IntType(64)), fnty.as_pointer())
        builder.call(fptr, [tt, xp, op])
        return context.get_dummy_value()

    return sig, codegen


def _integrate_impl(x, k, dt, sim, veh, turb, ks, xs, sig3, wrench3, rotor3, dist, user_buf, air, r_work):
    """Phase 4: one classical RK4 step of the plant (as ``dynamics.rk4_step``) with the stage inputs
    ``sig3``/``wrench3``/``rotor3``, the user disturbance and the drag of the air at every stage."""
    windy = sim[L.SIM_WIND_ON] != 0.0
    user = user_buf[USER_ADDRESS]  # read once a step: the user's function writes user_buf[0:6] only
    for s in range(4):
        rk4_stage_state(x, ks, s, dt, xs)
        w = rk4_stage_disturbance(sig3, s, dist)
        if user != 0.0:  # a user's function (UserDisturbanceLoop): [d_f, d_tau] into user_buf[0:6]
            _call_c(user, stage_time(k, dt, rk4_stage_half_steps(s)), xs, user_buf)
            for i in range(6):
                dist[i] += user_buf[i]
        if windy:  # drag from the air's velocity at this stage
            wind_velocity(sim, turb, stage_time(k, dt, rk4_stage_half_steps(s)), air)
            drag_force(sim, xs[L.X_V : L.X_V + 3], air, dist)
        plant_derivative(xs, wrench3[w, 0], wrench3[w, 1:4], rotor3[w], dist[0:3], dist[3:6], veh, r_work, ks[s])
    rk4_combine(x, ks, dt)


@leaf
def after_step(x, t_new, ref, refout, sim, stats):
    """Phase 5, after a step: the reference at the new time, the error statistics, the divergence
    checks; the exit status (EXIT_RUNNING to go on)."""
    eval_reference(ref, t_new, refout)
    e2 = 0.0
    for i in range(3):
        e = x[i] - refout[L.RO_P + i]
        e2 += e * e
    e = math.sqrt(e2)
    theta = pitch_of_quat(x[L.X_Q : L.X_Q + 4])
    status = _state_status(x, e, theta, sim)
    if t_new >= sim[L.SIM_WINDOW_START]:
        stats[L.STAT_SQ_ERR_SUM] += e2
        stats[L.STAT_SQ_ERR_N] += 1.0
    if t_new >= sim[L.SIM_FAULT_ONSET]:
        if e > stats[L.STAT_PEAK_AFTER_FAULT]:
            stats[L.STAT_PEAK_AFTER_FAULT] = e
        drop = refout[L.RO_P + 2] - x[L.X_P + 2]
        if drop > stats[L.STAT_DROP_AFTER_FAULT]:
            stats[L.STAT_DROP_AFTER_FAULT] = drop
    if abs(theta) > stats[L.STAT_THETA_ABS_MAX]:
        stats[L.STAT_THETA_ABS_MAX] = abs(theta)
    return status


_integrate = leaf(_integrate_impl)


def _steps_impl(x, sim, veh, cveh, ref, cp, cs, terms, start, onset, since, rf, log, stats, lp, k_stop, scratch):
    """``run_loop``'s steps, on the scratch arrays ``run_loop`` allocates (``scratch``, in the order
    unpacked below), each step in five inlined phases: measure and control, allocate (at control
    instants), log, integrate, statistics. Compiled as a kernel: it allocates nothing and counts no
    references."""
    dt = sim[L.SIM_DT]
    n = int(sim[L.SIM_N_STEPS])
    every = int(sim[L.SIM_CTRL_EVERY])
    log_every = int(sim[L.SIM_LOG_EVERY])
    h_ctrl = dt * every
    rotor_stage = int(sim[L.SIM_ROTOR_STAGE]) != L.ROTOR_STAGE_NONE
    n_ch = onset.shape[0]

    # scratch: written before it is read within a step
    ks, xs, r_work, sig3, wrench3, rotor3, dist, user_buf, wk, vw, sig_log, wrench_log, rotor_log, gam, a_work = (
        scratch[:15]
    )
    xm, turb_work, air, decay, fdi_work, carried = scratch[15:]
    # carried from segment to segment
    cout = lp[L.LOOP_COUT : L.LOOP_COUT + L.N_COUT]
    refout = lp[L.LOOP_REFOUT : L.LOOP_REFOUT + L.N_REFOUT]  # always the reference at the current t
    tau_n = lp[L.LOOP_TAU : L.LOOP_TAU + 3]
    f_cmd = lp[L.LOOP_F_CMD : L.LOOP_F_CMD + L.MAX_ROTORS]  # the rotors: held command, thrust at the start of the step,
    f_act = lp[L.LOOP_F_ACT : L.LOOP_F_ACT + L.MAX_ROTORS]
    unalloc = lp[L.LOOP_UNALLOC : L.LOOP_UNALLOC + 4]
    held = lp[L.LOOP_HELD : L.LOOP_HELD + L.MAX_ROTORS]  # held values of 'hold' rotors
    n_rot = int(veh[L.VEH_N_ROTORS])
    meas = lp[L.LOOP_MEAS : L.LOOP_MEAS + (L.MAX_DELAY + 1) * L.N_X]  # the measurement ring
    turbulent = sim[L.SIM_WIND_ON] != 0.0 and sim[L.SIM_TURB_ON] != 0.0
    turb = lp[L.LOOP_TURB : L.LOOP_TURB + 5]
    thrust_n = lp[L.LOOP_THRUST]
    status = int(lp[L.LOOP_STATUS])
    n_log = int(lp[L.LOOP_N_LOG])
    k0 = int(lp[L.LOOP_K])
    # scratch held from the last segment (run_steps' callers) that ended at k0: its signals at k0's t and lag factors
    resumed = carried[0] == k0
    for d in range(0 if resumed else 2):  # spinning up, down: exp(-(stage time - t) / time constant) at t, t + dt/2,
        tc = veh[L.VEH_ROTOR_TAU] if d == 0 else veh[L.VEH_ROTOR_TAU_DOWN]  # t + dt; 0 without lag
        for i in range(3):
            decay[d, i] = elementary.exp(-0.5 * i * dt / tc) if tc > 0.0 else 0.0
    fdi = sim[L.SIM_FDI_ON] != 0.0
    # the rotors the allocation takes out: the detector's verdicts, or the scenario's faults (an oracle)
    rf_alloc = lp[L.LOOP_FDI_RF : L.LOOP_FDI_RF + L.N_RF] if sim[L.SIM_FDI_ISOLATE] != 0.0 else rf[L.RF_MODE : L.N_RF]
    x_fdi = xm if sim[L.SIM_SENSORS] != 0.0 else x
    isolating = rotor_stage and veh[L.VEH_ISOLATE] != 0.0  # then the law is told which rotors are out
    holding = False  # a rotor whose fault locks it in place: its thrust is captured at the onset
    if rotor_stage:
        for j in range(n_rot):
            holding = holding or int(rf[L.RF_MODE + j]) == ROTOR_HOLD

    k_next = k0
    k_end = min(k_stop, n + 1)
    for k in range(k0, k_end + 1):  # one more where the segment's last step ended the run: its final row
        if k == k_end and status == L.EXIT_RUNNING:
            break
        k_next = k
        t = stage_time(k, dt, 0)
        if status == L.EXIT_RUNNING and k % every == 0:
            if isolating:
                mark_out(t, rf_alloc, n_rot, cveh)
            n_ctrl = _measure_and_control(x, t, sim, cveh, cp, cs, h_ctrl, refout, wk, vw, cout, meas, xm, lp)
            thrust_n = cout[L.CO_T]
            status = _allocate(k, n, t, n_ctrl, sim, veh, cveh, cp, cs, h_ctrl, cout, tau_n, f_cmd, f_act, unalloc,
                               a_work, stats, rf_alloc, held)  # fmt: skip
            if fdi:
                fdi_step(x_fdi, t, n_ctrl, f_cmd, sim, cveh, lp, stats, fdi_work)
        if status == L.EXIT_RUNNING and k == n:
            status = L.EXIT_COMPLETED
        if holding:
            capture_held(t, rf, held, f_act, n_rot)
        if k % log_every == 0 or status != L.EXIT_RUNNING:
            log_now(log[n_log % log.shape[0]], t, x, veh, terms, start, onset, since, n_ch, rf, refout, cout, thrust_n,
                    tau_n, f_cmd, f_act, held, decay, unalloc, stats, rotor_stage, sig_log, wrench_log, rotor_log, r_work,
                    gam)  # fmt: skip
            n_log += 1
        if status != L.EXIT_RUNNING:
            break
        stage_signals(k, k > k0 or resumed, dt, terms, start, onset, since, n_ch, sig3)
        stage_wrench(k, dt, thrust_n, tau_n, veh, rotor_stage, f_cmd, f_act, decay, rf, held, sig3, wrench3, rotor3)
        _integrate(x, k, dt, sim, veh, turb, ks, xs, sig3, wrench3, rotor3, dist, user_buf, air, r_work)
        if turbulent:
            turbulence_advance(sim, turb, k, turb_work)
        if rotor_stage:
            advance_rotors(stats, rotor3[0], f_cmd, f_act, decay[0, 2], decay[1, 2], n_rot)
        k_next = k + 1
        status = after_step(x, stage_time(k, dt, 2), ref, refout, sim, stats)
    if k_next > k0:
        carried[0] = k_next  # sig3[2] holds the signals at k_next's t
    lp[L.LOOP_K] = k_next
    lp[L.LOOP_N_LOG] = n_log
    lp[L.LOOP_STATUS] = status
    lp[L.LOOP_THRUST] = thrust_n
    return status


def _run_loop_impl(x, sim, veh, cveh, ref, cp, cs, terms, start, onset, since, rf, log, stats, lp, k_stop):
    """Advance one vehicle from step ``lp[LOOP_K]`` up to step ``k_stop`` (a segment of its run).

    ``veh`` is the plant (and its rotors), ``cveh`` the vehicle as the controller knows it (its
    model mass and inertia, ``Scenario.model_vehicle``; the same values without model mismatch).

    ``x`` (N_X,), ``cs`` (controller state), ``log``, ``stats`` and the loop state ``lp``
    (N_LOOP, ``init_loop`` before the first segment) are updated in place and hold everything
    the next segment needs: a run flown in any number of segments is bit for bit the run
    flown in one (``k_stop = n_steps + 1``). ``terms, start, onset, since`` are the signal
    bank, ``rf`` (N_RF,) the rotor fault modes. ``log`` must have at least
    ``n_steps // log_every + 2`` rows of ``N_LOG``. Setting ``lp[LOOP_STATUS] = EXIT_INTERRUPTED``
    before a call logs the current state and ends the run there.
    Returns the exit status (EXIT_RUNNING while the run goes on).

    The only function of the loop that allocates (its scratch, once a segment): the steps
    themselves (``_steps``) and every kernel they call count no references (``vtolftc._jit``).
    """
    scratch = make_scratch()
    return _steps(x, sim, veh, cveh, ref, cp, cs, terms, start, onset, since, rf, log, stats, lp, k_stop, scratch)


def oldest_first(log: np.ndarray, n_log: int) -> np.ndarray:
    """A run's log rows, oldest first, from its log (``rows`` rows, written as a ring once a run has logged
    more, ``log_now``) and the number of rows it logged."""
    rows = log.shape[0]
    if n_log <= rows:
        return log[:n_log].copy()
    k = n_log % rows
    return np.concatenate([log[k:], log[:k]])


def _make_scratch_impl():
    """The scratch arrays of ``_steps`` (written before they are read within a step), in its order."""
    return (
        np.empty((4, L.N_X)),  # ks: the RK4 stage derivatives
        np.empty(L.N_X),  # xs: the state at a stage
        np.empty((3, 3)),  # r_work: R(q)
        np.zeros((3, L.N_CH)),  # sig3: the signals at t, t + h/2, t + h (zeros: eval_channels leaves an empty tail)
        np.empty((3, 4)),  # wrench3: the applied wrench at those times
        np.zeros((3, L.MAX_ROTORS)),  # rotor3: the rotor thrusts at those times (0 without a rotor stage)
        np.empty(6),  # dist: the disturbance at a stage
        np.zeros(USER_RAISED + 1),  # user_buf: the user disturbance at a stage; where the user's function is, and
        # whether it raised
        np.empty((4, 3, 3)),  # wk: the controller's matrices
        np.empty((5, 3)),  # vw: the controller's vectors
        np.zeros(L.N_CH),  # sig_log, wrench_log, rotor_log: what a log row records
        np.empty(4),
        np.zeros(L.MAX_ROTORS),
        np.empty(3),  # gam: Euler angles of a log row
        np.empty(ALLOC_WORK),  # a_work: the allocator's
        np.empty(L.N_X),  # xm: the measured state
        np.empty(10),  # turb_work: the turbulence filters'
        np.empty(3),  # air: the air's velocity
        np.empty((2, 3)),  # decay: the rotor lag factors spinning up and down at the three stage times
        np.empty(FDI_WORK),  # fdi_work: the detector's
        np.full(1, -1.0),  # carried: the step whose t sig3[2] and decay hold from the last segment (-1: none)
    )


make_scratch = allocating(_make_scratch_impl)
SCRATCH_NAMES = ("ks", "xs", "r_work", "sig3", "wrench3", "rotor3", "dist", "user_buf", "wk", "vw", "sig_log",
                 "wrench_log", "rotor_log", "gam", "a_work", "xm", "turb_work", "air", "decay", "fdi_work",
                 "carried")  # make_scratch's arrays, in its order, by the names ``_steps_impl`` gives them  # fmt: skip
SCRATCH_USER_BUF = SCRATCH_NAMES.index("user_buf")  # where ``_steps_impl`` unpacks it
_steps = kernel(_steps_impl)
run_loop = releasing(_run_loop_impl)  # without the GIL: runs in threads fly at once
run_steps = _steps  # the steps on a caller's scratch (``make_scratch``, one per run): one call per control period,
# nothing allocated; a segment that starts where the last one on the same scratch ended reuses its signals at t


@kernel
def control_measurement(x, sim, lp, xm):
    """The state the law is given at the coming control step into ``xm`` (N_X,): the measurement
    the loop will take there (``[sensors]``, its delay ring included), or the exact state; the
    loop's state is not changed. What a controller written in Python is shown (``sim.callback``)."""
    if sim[L.SIM_SENSORS] == 0.0:
        for i in range(L.N_X):
            xm[i] = x[i]
        return
    n_ctrl = int(lp[L.LOOP_N_CTRL])
    slot, old = _ring_slots(n_ctrl, int(sim[L.SIM_DELAY]))
    if old == slot:  # this step's own measurement (no delay yet)
        measure(x, sim, n_ctrl, xm)
    else:
        for i in range(L.N_X):
            xm[i] = lp[L.LOOP_MEAS + old * L.N_X + i]


_USER_SIG = nb.void(nb.float64, nb.CPointer(nb.float64), nb.CPointer(nb.float64))


class UserDisturbanceLoop:
    """``run_loop``'s call, with a user's ``fn(t, x, out6)`` added at every RK4 stage: ``fn`` is compiled (if it
    is not already a numba function; then with bounds checked) behind a C entry point, whose address the loop's
    own steps (``run_steps``, on a scratch kept for the run: a segment resumes where the last one ended) are
    handed in their scratch's user_buf and call: nothing else is compiled. The entry hands ``fn`` an array of
    its own to write; where ``fn`` raises, it writes NaN (the run ends there, ``nonfinite_state``) and the
    time, which ``raised_at()`` then tells."""

    def __init__(self, fn):
        from numba.core.registry import CPUDispatcher

        given = fn
        if not isinstance(fn, CPUDispatcher):
            if not callable(fn):
                raise ConfigTypeError("disturbance_fn", fn, "a function fn(t, x, out) that numba can compile, or None")
            fn = njit(boundscheck=True)(fn)

        def entry(t, xp, outp):
            buf = carray(outp, (USER_RAISED + 1,))
            out = np.zeros(6)
            try:
                fn(t, carray(xp, (L.N_X,)), out)
            except Exception:  # noqa: BLE001 - any exception of the user's code ends the run, named by raised_at
                for i in range(6):
                    out[i] = np.nan
                if buf[USER_RAISED] != buf[USER_RAISED]:
                    buf[USER_RAISED] = t
            for i in range(6):
                buf[i] = out[i]

        try:
            self.c_entry = cfunc(_USER_SIG)(entry)  # lives as long as the loop that calls it
        except nb_errors.TypingError as exc:
            why = " ".join(ln.strip() for ln in str(exc).splitlines() if ln.strip() and not ln.startswith("Failed in"))
            raise ConfigError("disturbance_fn", given, f"a function numba can compile: fn(t, x, out) ({why[:200]})") from None
        if not 0 < self.c_entry.address < 2**53:
            raise RuntimeError(f"the address of the user's function ({self.c_entry.address:#x}) does not fit a float64")
        self.scratch = make_scratch()
        self.user_buf = self.scratch[SCRATCH_USER_BUF]
        self.user_buf[USER_ADDRESS] = float(self.c_entry.address)
        self.user_buf[USER_RAISED] = np.nan

    def __call__(self, *args):
        return run_steps(*args, self.scratch)

    def raised_at(self) -> float | None:
        """The time [s] at which the user's function first raised, or None."""
        t = float(self.user_buf[USER_RAISED])
        return None if t != t else t


@njit(parallel=True, cache=CACHE_FOLDER is not None, error_model="numpy")
def batch_segment(X, SIM, VEH, CVEH, REF, CP, CS, TERMS, START, ONSET, SINCE, RF, LOG, STATS, LP, K_STOP, codes):
    """The batch engine's segment (``sim.batch``): every run i not yet ended advanced to step
    ``K_STOP[i]`` by ``run_loop``, in parallel over numba's threads (``prange``)."""
    for i in prange(X.shape[0]):
        if codes[i] == L.EXIT_RUNNING:
            codes[i] = run_loop(X[i], SIM[i], VEH[i], CVEH[i], REF[i], CP[i], CS[i], TERMS[i], START[i], ONSET[i],
                                SINCE[i], RF[i], LOG[i], STATS[i], LP[i], K_STOP[i])  # fmt: skip
