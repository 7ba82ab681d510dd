"""The loop in lane form: ``sim.loop``'s steps over a block of ``LANES`` vehicles, written once for every law.

``fly_block`` is not called from here: ``vtolftc.flight.lanes`` copies its source into
``vtolftc.sim.lane_kernels`` once for each law, as ``<law>_fly``, with ``law_step_block`` and
``law_allocated_block`` renamed to that law's blocks (a law without an ``allocated`` hook gets
``no_allocated_block``, which does nothing). So the loop's structure is written here, its phases are
``sim.loop``'s kernels in lane form, and a law is still written once.

A block's lanes step together: step k of every lane at once, each phase one loop over the lanes
(``<phase>_block``), which is the form LLVM vectorises. They need not share anything but the law and
the control period in steps; each has its own time step, horizon, vehicle, faults and log period.
A lane whose run ended keeps its last state: its final row is logged and its loop state and statistics
copied out (``out_lp``, ``out_stats``), and the lane is then given a copy of a lane still flying, whose
steps it repeats (so no lane flies a state that diverged, and the loop over the lanes stays whole).
"""

from __future__ import annotations

from ..base import elementary as _elementary
from ..base import records as _records
from ..model import signals as _signals
from . import lane_kernels as _lk

# The blocks of each law (the generator writes each law's into its copy of fly_block): here, none.
law_step_block = law_allocated_block = None
after_step_block, advance_rotors_block, capture_held_block = _lk.after_step_block, _lk.advance_rotors_block, _lk.capture_held_block
control_status_block, log_now_block, mark_out_block = _lk.control_status_block, _lk.log_now_block, _lk.mark_out_block
fdi_step_block = _lk.fdi_step_block
rk4_step_block, stage_command_block = _lk.rk4_step_block, _lk.stage_command_block
stage_signals_block, stage_wrench_block = _lk.stage_signals_block, _lk.stage_wrench_block
ln_stage_time, LANES = _lk.ln_stage_time, _lk.LANES

# the rows of a block's per-lane numbers (``fl`` float64, ``it`` int64, ``bo`` bool, each (rows, LANES))
FL_T, FL_T_NEW, FL_H, FL_H_CTRL, FL_DECAY_UP, FL_DECAY_DOWN, N_FL = range(7)
IT_K, IT_N_CTRL, IT_N, IT_N_ROT, IT_N_CH, IT_LOG_EVERY, IT_STATUS, IT_OWNER, IT_DETECTED, N_IT = range(10)
BO_CUT, BO_REUSE, BO_ROTOR_STAGE, BO_ISOLATING, BO_HOLDING, BO_MASK, BO_FDI, BO_FDI_ISOLATE, BO_UNIFORM, N_BO = range(10)
# helpers that return views, inlined where they are called (``vtolftc.flight.lanes`` decorates them ``leaf``): numba's
# code without reference counting returns no view from a call
INLINED = ("loop_views", "field")
# the block's float arrays, each flat (number i of lane l at i * LANES + l), in ``fly_block``'s order
ARRAYS = ("x", "sim", "veh", "cveh", "ref", "cp", "cs", "terms", "onset", "since", "rf", "lp", "stats", "ks", "xs",
          "r_work", "sig3", "wrench3", "rotor3", "dist", "wk", "vw", "sig_log", "wrench_log", "rotor_log", "gam",
          "a_work", "decay", "row", "fdi_work", "rf_alloc", "acc", "tau")  # fmt: skip


def fly_block(arrays, start, fl, it, bo, log, out_lp, out_stats, k0, k_stop, every):
    """Steps ``k0`` to ``k_stop`` (excluded) of a block's runs, in ``sim.loop._steps_impl``'s phases and order.

    ``arrays``: the block's float arrays (``ARRAYS``); ``start`` its signal channels' term ranges (int64,
    flat); ``fl``, ``it``, ``bo``: its per-lane numbers (``FL_*``, ``IT_*``, ``BO_*``); ``log`` (LANES, rows,
    N_LOG): each run's log, a ring of rows as the loop's. ``it[IT_OWNER]`` is the run each lane flies (its
    place in ``log``, ``out_lp`` and ``out_stats``), -1 where the lane repeats another. Every control
    instant is at a step that ``every`` divides. Returns how many runs are still flying."""
    W = LANES
    x, sim, veh, cveh, ref, cp, cs, terms, onset, since, rf, lp, stats = arrays[:13]
    ks, xs, r_work, sig3, wrench3, rotor3, dist, wk, vw, sig_log, wrench_log, rotor_log, gam = arrays[13:26]
    a_work, decay, row, fdi_work, rf_alloc, acc, tau = arrays[26:33]
    thrust_n, cout, refout, tau_n, f_cmd, f_act, unalloc, held = loop_views(lp)
    fdi_rf = field(lp, _records.LOOP_FDI_RF, _records.N_RF)  # the detector's verdicts
    t, t_new, h, h_ctrl, decay_up, decay_down = fl[FL_T], fl[FL_T_NEW], fl[FL_H], fl[FL_H_CTRL], fl[FL_DECAY_UP], fl[FL_DECAY_DOWN]
    kk, n_ctrl, n, n_rot, n_ch = it[IT_K], it[IT_N_CTRL], it[IT_N], it[IT_N_ROT], it[IT_N_CH]
    status, owner = it[IT_STATUS], it[IT_OWNER]
    cut, reuse, rotor_stage, isolating, holding = bo[BO_CUT], bo[BO_REUSE], bo[BO_ROTOR_STAGE], bo[BO_ISOLATING], bo[BO_HOLDING]
    mask, fdi, fdi_isolate = bo[BO_MASK], bo[BO_FDI], bo[BO_FDI_ISOLATE]
    any_rotor_stage = any_isolating = any_holding = any_fdi = False
    for ln in range(W):
        any_rotor_stage = any_rotor_stage or rotor_stage[ln]
        any_isolating = any_isolating or isolating[ln]
        any_holding = any_holding or holding[ln]
        any_fdi = any_fdi or fdi[ln]
    live = 0
    for ln in range(W):
        if owner[ln] >= 0:
            live += 1
    for k in range(k0, k_stop):
        ended = False
        for ln in range(W):
            kk[ln] = k
            t[ln] = ln_stage_time(k, h[ln], 0)
            ended = ended or (owner[ln] >= 0 and status[ln] != _records.EXIT_RUNNING)
        if ended:  # the runs the last step ended (or a stop request): as the loop's next pass, their final row
            for ln in range(W):
                mask[ln] = holding[ln] and status[ln] != _records.EXIT_RUNNING
            capture_held_block(mask, t, rf, held, f_act, n_rot)
            live = log_and_end(arrays, start, fl, it, bo, log, out_lp, out_stats, k, True)
            if live == 0:
                return 0
        if k % every == 0:
            if any_isolating:
                mark_out_block(isolating, t, rf_alloc, n_rot, cveh)
            for ln in range(W):
                n_ctrl[ln] = int(lp[_records.LOOP_N_CTRL * W + ln])
            law_step_block(x, t, refout, cveh, cp, cs, h_ctrl, wk, vw, cout)
            for ln in range(W):
                lp[_records.LOOP_N_CTRL * W + ln] = n_ctrl[ln] + 1
            stage_command_block(kk, t, n_ctrl, sim, veh, cout, tau_n, f_cmd, f_act, unalloc, a_work, rf_alloc, held,
                                stats, cut)  # fmt: skip
            hooked = False
            for ln in range(W):
                hooked = hooked or cut[ln]
            if hooked:
                law_allocated_block(cut, cs, cveh, h_ctrl, unalloc)
            control_status_block(kk, n, t, sim, veh, cp, cout, cut, unalloc, f_cmd, stats, status)
            if any_fdi:  # the rotor-loss detector, and the rotors its verdicts take out of the allocation
                fdi_step_block(fdi, x, t, n_ctrl, f_cmd, sim, cveh, lp, stats, fdi_work, it[IT_DETECTED])
                for ln in range(W):
                    if fdi_isolate[ln]:
                        for i in range(_records.N_RF):
                            rf_alloc[i * W + ln] = fdi_rf[i * W + ln]
            for ln in range(W):
                thrust_n[ln] = cout[_records.CO_T * W + ln]
        for ln in range(W):
            if status[ln] == _records.EXIT_RUNNING and k == n[ln]:
                status[ln] = _records.EXIT_COMPLETED
        if any_holding:
            capture_held_block(holding, t, rf, held, f_act, n_rot)
        live = log_and_end(arrays, start, fl, it, bo, log, out_lp, out_stats, k, False)
        if live == 0:
            return 0
        if bo[BO_UNIFORM, 0]:  # the lanes' banks of one shape: one pass over the terms, the lanes innermost
            uniform_signals_block(kk, reuse, h, terms, start, onset, since, n_ch, sig3, t_new, acc, tau)
        else:
            stage_signals_block(kk, reuse, h, terms, start, onset, since, n_ch, sig3)
        stage_wrench_block(kk, h, thrust_n, tau_n, veh, rotor_stage, f_cmd, f_act, decay, rf, held, sig3, wrench3, rotor3)
        for ln in range(W):
            reuse[ln] = True
        rk4_step_block(x, h, veh, sig3, wrench3, rotor3, ks, xs, r_work, dist)
        if any_rotor_stage:
            advance_rotors_block(rotor_stage, stats, rotor3, f_cmd, f_act, decay_up, decay_down, n_rot)
        for ln in range(W):
            t_new[ln] = ln_stage_time(k, h[ln], 2)
            lp[_records.LOOP_K * W + ln] = k + 1
        after_step_block(x, t_new, ref, refout, sim, stats, status)
    return live


def loop_views(lp):
    """The loop state's fields a step reads and writes, each a view of ``lp`` (flat, as ``sim.loop``'s are of its
    loop state): the held thrust, the law's output, the reference, the held torque, the rotors' commands and
    thrusts, the unallocated wrench, the held thrusts of 'hold' rotors."""
    return (field(lp, _records.LOOP_THRUST, 1), field(lp, _records.LOOP_COUT, _records.N_COUT),
            field(lp, _records.LOOP_REFOUT, _records.N_REFOUT), field(lp, _records.LOOP_TAU, 3),
            field(lp, _records.LOOP_F_CMD, _records.MAX_ROTORS), field(lp, _records.LOOP_F_ACT, _records.MAX_ROTORS),
            field(lp, _records.LOOP_UNALLOC, 4), field(lp, _records.LOOP_HELD, _records.MAX_ROTORS))  # fmt: skip


def field(lp, offset, n):
    """Numbers ``offset`` to ``offset + n`` of every lane of a flat array: a view."""
    return lp[offset * LANES : (offset + n) * LANES]


def log_and_end(arrays, start, fl, it, bo, log, out_lp, out_stats, k, ended_only):
    """The log rows at step ``k`` (of the runs that ended, and with ``ended_only`` False of those whose log period
    divides k), then the end of every run that ended: its loop state and statistics copied out, its lane given
    a copy of a lane still flying. Returns how many runs are still flying."""
    W = LANES
    x, veh, terms, onset, since, rf, lp, stats = arrays[0], arrays[2], arrays[7], arrays[8], arrays[9], arrays[10], arrays[11], arrays[12]
    sig_log, wrench_log, rotor_log, gam, decay, row = arrays[22], arrays[23], arrays[24], arrays[25], arrays[27], arrays[28]
    r_work = arrays[15]
    thrust_n, cout, refout, tau_n, f_cmd, f_act, unalloc, held = loop_views(lp)
    t, n_ch, log_every, status, owner = fl[FL_T], it[IT_N_CH], it[IT_LOG_EVERY], it[IT_STATUS], it[IT_OWNER]
    rotor_stage, mask = bo[BO_ROTOR_STAGE], bo[BO_MASK]
    logging = False
    for ln in range(W):
        mask[ln] = owner[ln] >= 0 and (status[ln] != _records.EXIT_RUNNING or (not ended_only and k % log_every[ln] == 0))
        logging = logging or mask[ln]
    if logging:
        log_now_block(row, t, x, veh, terms, start, onset, since, n_ch, rf, refout, cout, thrust_n, tau_n, f_cmd, f_act,
                      held, decay, unalloc, stats, rotor_stage, sig_log, wrench_log, rotor_log, r_work, gam)  # fmt: skip
        rows = log.shape[1]
        for ln in range(W):
            if mask[ln]:
                n_log = int(lp[_records.LOOP_N_LOG * W + ln])
                for i in range(_records.N_LOG):
                    log[owner[ln], n_log % rows, i] = row[i * W + ln]
                lp[_records.LOOP_N_LOG * W + ln] = n_log + 1
    live, src = 0, -1
    for ln in range(W):
        if owner[ln] >= 0 and status[ln] != _records.EXIT_RUNNING:  # as the loop leaves a run that ended at k
            lp[_records.LOOP_K * W + ln] = k
            lp[_records.LOOP_STATUS * W + ln] = status[ln]
            for i in range(_records.N_LOOP):
                out_lp[owner[ln], i] = lp[i * W + ln]
            for i in range(_records.N_STAT):
                out_stats[owner[ln], i] = stats[i * W + ln]
            owner[ln] = -1
        elif owner[ln] >= 0:
            live += 1
            src = ln
    if live > 0:
        for ln in range(W):
            if status[ln] != _records.EXIT_RUNNING:  # a lane that ended, or repeated one that did
                copy_lane(arrays, start, fl, it, bo, src, ln)
    return live


def copy_lane(arrays, start, fl, it, bo, src, dst):
    """Lane ``src`` of every array of a block into lane ``dst``, but its run (``it[IT_OWNER]``)."""
    W = LANES
    for a in arrays:
        for i in range(a.shape[0] // W):
            a[i * W + dst] = a[i * W + src]
    for i in range(start.shape[0] // W):
        start[i * W + dst] = start[i * W + src]
    for i in range(fl.shape[0]):
        fl[i, dst] = fl[i, src]
    for i in range(it.shape[0]):
        if i != IT_OWNER:
            it[i, dst] = it[i, src]
    for i in range(bo.shape[0]):
        bo[i, dst] = bo[i, src]


def uniform_signals_block(k, reuse, h, terms, start, onset, since, n_ch, sig, t, acc, tau):
    """``stage_signals_block`` for a block whose lanes' banks have one shape: the same channels, each of the same
    terms of the same kinds (``lane_batch.Block``), so that one pass over the terms serves every lane, the lanes
    innermost (the form LLVM vectorises). A lane's signals are ``stage_signals``' to the bit: its terms summed
    in the same order, and 0 before its channel's onset. ``t``, ``acc``, ``tau`` (LANES,): scratch."""
    W = LANES
    for i in range(3):
        if i == 0 and reuse[0]:  # every lane's, at once
            for c in range(n_ch[0]):
                for ln in range(W):
                    sig[c * W + ln] = sig[(2 * _records.N_CH + c) * W + ln]
            continue
        for ln in range(W):
            t[ln] = ln_stage_time(k[ln], h[ln], i)
        for ch in range(n_ch[0]):
            o = (i * _records.N_CH + ch) * W
            s0, s1 = start[ch * W], start[(ch + 1) * W]
            on = False  # whether any lane is at or past the channel's onset: else its terms are not evaluated
            for ln in range(W):
                acc[ln] = 0.0
                tau[ln] = t[ln] - onset[ch * W + ln] if since[ch * W + ln] != 0.0 else t[ln]
                on = on or not t[ln] < onset[ch * W + ln]
            for j in range(s0, s1 if on else s0):
                kind = int(terms[j * 4 * W])
                c, a, b = (j * 4 + 1) * W, (j * 4 + 2) * W, (j * 4 + 3) * W
                if kind == _signals.TERM_CONST:
                    for ln in range(W):
                        acc[ln] += terms[c + ln]
                elif kind == _signals.TERM_RAMP:
                    for ln in range(W):
                        acc[ln] += terms[c + ln] * tau[ln]
                elif kind == _signals.TERM_SIN:
                    for ln in range(W):
                        acc[ln] += terms[c + ln] * _elementary.sin(_elementary.angle(terms[a + ln] * tau[ln] + terms[b + ln]))
                elif kind == _signals.TERM_COS:
                    for ln in range(W):
                        acc[ln] += terms[c + ln] * _elementary.cos(_elementary.angle(terms[a + ln] * tau[ln] + terms[b + ln]))
                else:
                    for ln in range(W):
                        acc[ln] += terms[c + ln] * _elementary.exp(terms[a + ln] * tau[ln])
            for ln in range(W):
                sig[o + ln] = 0.0 if s0 == s1 or t[ln] < onset[ch * W + ln] else acc[ln]
