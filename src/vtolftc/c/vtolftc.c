/*
 * vtolftc.c: one control step as vtolftc's Controller.step takes it (vtolftc/sim/stepping.py):
 *
 *   1. the rotors out of the allocation (the detector's verdicts, or the scenario's faults as an
 *      oracle) are marked for a law that flies on after a rotor is lost;
 *   2. the law's step (law_<name>.c): thrust and body torque;
 *   3. with a rotor stage (vtolftc_stage.c), the rotor allocator (thrust first, then roll and pitch, yaw last, within
 *      the rotor limits), the law's hook when the allocator cut the command, and the rotor-loss
 *      detector of [fdi] on the state just measured and the commands just allocated.
 */
#include "vtolftc_internal.h"

int vt_ctx_size(void) { return (int)sizeof(vt_ctx); }

void vt_init(vt_ctx *ctx, const vt_params *params) {
    ctx->params = params;
    vt_reset(ctx);
}

void vt_reset(vt_ctx *ctx) {
    const vt_params *p = ctx->params;
    int i;
    for (i = 0; i < VT_N_VEH; ++i) {
        ctx->law_veh[i] = p->law_veh[i];
    }
    for (i = 0; i < VT_N_CSTATE; ++i) {
        ctx->cs[i] = VT_R(0.0);
    }
    for (i = 0; i < VT_MAX_ROTORS; ++i) {
        ctx->held[i] = VT_NAN;
        ctx->f_prev[i] = VT_R(0.0);
    }
    for (i = 0; i < VT_N_LOOP; ++i) {
        ctx->fdi_loop[i] = VT_R(0.0);
    }
    ctx->fdi_loop[VT_LOOP_FDI_CAND] = VT_R(-1.0);
    for (i = 0; i < VT_N_STAT; ++i) {
        ctx->fdi_stats[i] = p->fdi_stats0[i];
    }
    ctx->fdi_steps = 0;
}

void vt_step(vt_ctx *ctx, vt_real t, const vt_state *state, const vt_setpoint *setpoint, vt_output *out) {
    const vt_params *p = ctx->params;
    vt_real x[VT_N_X];
    vt_real ref[VT_N_REFOUT];
    vt_real *rf;
    vt_real norm;
    int i;
    int j;
    int flag;
    bool cut = false;
    for (i = 0; i < 3; ++i) {
        x[VT_X_P + i] = state->position[i];
        x[VT_X_V + i] = state->velocity[i];
        x[VT_X_W + i] = state->omega[i];
        ref[VT_RO_P + i] = setpoint->position[i];
        ref[VT_RO_V + i] = setpoint->velocity[i];
        ref[VT_RO_A + i] = setpoint->acceleration[i];
        ref[VT_RO_J + i] = setpoint->jerk[i];
        ref[VT_RO_S + i] = setpoint->snap[i];
    }
    norm = VT_SQRT(state->quaternion[0] * state->quaternion[0] + state->quaternion[1] * state->quaternion[1] +
                   state->quaternion[2] * state->quaternion[2] + state->quaternion[3] * state->quaternion[3]);
    if (!(VT_FABS(norm - VT_R(1.0)) > VT_R(1e-9))) {
        norm = VT_R(1.0); /* a unit quaternion is taken as it is */
    }
    for (i = 0; i < 4; ++i) {
        x[VT_X_Q + i] = state->quaternion[i] / norm;
    }
    ref[VT_RO_PSI] = setpoint->yaw;
    ref[VT_RO_PSI_D] = setpoint->yaw_rate;
    ref[VT_RO_PSI_DD] = setpoint->yaw_acceleration;
    /* 1. the rotors out: the detector's verdicts, or the scenario's faults (an oracle) */
    rf = p->fdi_isolates ? ctx->fdi_loop + VT_LOOP_FDI_RF : (vt_real *)p->rf; /* never written */
    if (p->rotors && p->veh[VT_VEH_ISOLATE] != VT_R(0.0)) {
        vtl_mark_out(t, rf, p->n_rotors, ctx->law_veh);
    }
    for (i = 0; i < VT_N_COUT; ++i) {
        out->diagnostics[i] = VT_R(0.0);
    }
    /* 2. the law */
    vtl_law_step(x, t, ref, ctx->law_veh, (vt_real *)p->cp, ctx->cs, p->control_dt, ctx->wk, ctx->vw, out->diagnostics);
    out->thrust = out->diagnostics[VT_CO_T];
    for (i = 0; i < 3; ++i) {
        out->torque[i] = out->diagnostics[VT_CO_TAU + i];
    }
    for (i = 0; i < VT_MAX_ROTORS; ++i) {
        out->rotor_thrusts[i] = VT_R(0.0);
    }
    for (i = 0; i < 4; ++i) {
        out->unallocated[i] = VT_R(0.0);
    }
    out->n_rotors = 0;
    /* 3. the rotors */
    if (p->rotors) {
        for (j = 0; j < p->n_rotors; ++j) { /* a 'hold' rotor keeps the command it had at its onset */
            if ((int)p->rf[VT_RF_MODE + j] == VT_ROTOR_HOLD && t >= p->rf[VT_RF_ONSET + j] && ctx->held[j] != ctx->held[j]) {
                ctx->held[j] = ctx->f_prev[j];
            }
        }
        cut = vtl_allocate_wrench(out->thrust, out->torque, (vt_real *)p->veh, t, rf, ctx->held, ctx->f_prev, out->rotor_thrusts,
                                  out->unallocated, ctx->alloc_work);
        for (j = 0; j < VT_MAX_ROTORS; ++j) {
            ctx->f_prev[j] = out->rotor_thrusts[j];
        }
        out->n_rotors = p->n_rotors;
        if (cut) {
            vtl_law_allocated((vt_real *)p->cp, ctx->cs, ctx->law_veh, p->control_dt, out->unallocated);
        }
        if (p->fdi) {
            vtl_fdi_step(x, t, ctx->fdi_steps, out->rotor_thrusts, (vt_real *)p->fdi_sim, ctx->law_veh, ctx->fdi_loop,
                         ctx->fdi_stats, ctx->fdi_work);
            ctx->fdi_steps += 1;
        }
    }
    flag = (int)out->diagnostics[VT_CO_FLAG];
    out->u_cz_nonpositive = (flag & VT_FLAG_UCZ) != 0;
    out->barrier_left = (flag & VT_FLAG_BARRIER) != 0;
    out->force_limited = (flag & VT_FLAG_FORCE_LIMIT) != 0;
    out->allocation_cut = cut;
    out->rotors_detected = 0;
    for (j = 0; j < p->n_rotors; ++j) {
        if ((int)ctx->fdi_loop[VT_LOOP_FDI_RF + VT_RF_MODE + j] == VT_ROTOR_LOST) {
            out->rotors_detected |= 1 << j;
        }
    }
}
