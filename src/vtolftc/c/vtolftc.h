/*
 * vtolftc.h: a vtolftc control law, in C99, for a flight computer.
 *
 * The law is the one vtolftc simulates and tests, translated from its compiled source (the
 * law_<name>.c and vtolftc_stage.c beside this header are generated from it, never edited by hand); the numbers of one
 * airframe and scenario (gains, sizing, the rotors' allocation matrix) are in vtolftc_params.c,
 * written by `vtolftc export-c`.
 *
 * Conventions (the same as vtolftc's):
 *   - earth frame z up; position [m] and velocity [m/s] in the earth frame;
 *   - attitude: the body-to-earth unit quaternion, scalar first [w, x, y, z];
 *   - body rates [rad/s] in the body frame (forward-left-up);
 *   - output: collective thrust along body z [N], body torque [N m], and, where the scenario has a
 *     rotor stage (actuators.model = "rotors"), one thrust command per rotor [N], vtolftc's numbering.
 *
 * Precision: vt_real is double, or float where VT_FLOAT is defined (-DVT_FLOAT).
 * Nothing here allocates, keeps globals or does I/O: all state is in the vt_ctx the caller owns.
 *
 * Use, at the control rate 1 / VT_PARAMS.control_dt (the derivative estimators assume it):
 *
 *     static vt_ctx ctx;
 *     vt_init(&ctx, &VT_PARAMS);
 *     ...every control period:
 *     vt_step(&ctx, t, &state, &setpoint, &out);
 */
#ifndef VTOLFTC_H
#define VTOLFTC_H

#include <stdbool.h>
#include <stdint.h>

#ifdef VT_FLOAT
typedef float vt_real;
#else
typedef double vt_real;
#endif

#include "vtolftc_records.h"

/* The measured state of the vehicle. */
typedef struct {
    vt_real position[3];   /* p [m], earth frame, z up */
    vt_real velocity[3];   /* v [m/s], earth frame */
    vt_real quaternion[4]; /* body to earth, [w, x, y, z], unit norm */
    vt_real omega[3];      /* body rates [rad/s], body frame */
} vt_state;

/* What the vehicle is to track at this instant. */
typedef struct {
    vt_real position[3];     /* p_r [m] */
    vt_real velocity[3];     /* p_r' [m/s] */
    vt_real acceleration[3]; /* p_r'' [m/s^2] */
    vt_real jerk[3];         /* p_r''' [m/s^3]: 0 if unknown (the laws of the paper do not read it) */
    vt_real snap[3];         /* p_r'''' [m/s^4]: 0 if unknown */
    vt_real yaw;             /* psi_r [rad] */
    vt_real yaw_rate;        /* psi_r' [rad/s] */
    vt_real yaw_acceleration; /* psi_r'' [rad/s^2] */
} vt_setpoint;

/* One control step's command. */
typedef struct {
    vt_real thrust;                        /* desired collective thrust T_n of (20) [N], along body z */
    vt_real torque[3];                     /* desired body torque tau_n of (28) [N m] */
    vt_real rotor_thrusts[VT_MAX_ROTORS];  /* rotor commands after allocation [N] (the first n_rotors) */
    vt_real unallocated[4];                /* desired minus allocated [T, tau_x, tau_y, tau_z] [N, N m] */
    int n_rotors;                          /* rotors of the airframe; 0 without a rotor stage */
    bool u_cz_nonpositive;                 /* u_c,z <= 0: the extraction (21) is meaningless this step */
    bool barrier_left;                     /* |theta_e| >= k_theta: outside the barrier of (26) */
    bool force_limited;                    /* a practical limit of the force command acted */
    bool allocation_cut;                   /* the rotors could not make the wrench: something was cut */
    int rotors_detected;                   /* rotors the detector has found lost (bit j: rotor j, 0-based) */
    vt_real diagnostics[VT_N_COUT];        /* the law's whole output record (VT_CO_* offsets) */
} vt_output;

/* One airframe's and scenario's law: written by `vtolftc export-c` (vtolftc_params.c). */
typedef struct {
    const char *scenario;             /* the scenario it was exported from */
    const char *controller;           /* the controller's name */
    vt_real control_dt;               /* the control period the law was sized for [s] */
    int n_rotors;                     /* rotors of the airframe */
    bool rotors;                      /* a rotor stage: allocate rotor thrusts (actuators.model = "rotors") */
    bool fdi;                         /* run the rotor-loss detector of [fdi] */
    bool fdi_isolates;                /* a rotor the detector finds lost leaves the allocation */
    vt_real veh[VT_N_VEH];            /* the airframe the allocator drives */
    vt_real law_veh[VT_N_VEH];        /* the vehicle as the law knows it (model mass, inertia) */
    vt_real cp[VT_N_CTRL];            /* the law's parameters (VT_<LAW>_C_* offsets) */
    vt_real rf[VT_N_RF];              /* rotor faults the scenario takes out of the allocation (oracle) */
    vt_real fdi_sim[VT_N_SIM];        /* the detector's settings (VT_SIM_FDI_*) */
    vt_real fdi_stats0[VT_N_STAT];    /* the detector's statistics before its first step */
} vt_params;

/* Everything the law remembers between steps. Owned by the caller; opaque. */
typedef struct {
    const vt_params *params;
    vt_real law_veh[VT_N_VEH];
    vt_real cs[VT_N_CSTATE];
    vt_real wk[36];
    vt_real vw[15];
    vt_real alloc_work[VT_ALLOC_WORK];
    vt_real held[VT_MAX_ROTORS];
    vt_real f_prev[VT_MAX_ROTORS];
    vt_real fdi_loop[VT_N_LOOP];
    vt_real fdi_stats[VT_N_STAT];
    vt_real fdi_work[VT_FDI_WORK];
    int fdi_steps;
} vt_ctx;

/* Bind ctx to params and reset it. */
void vt_init(vt_ctx *ctx, const vt_params *params);
/* Forget the law's memory (filters, integrals, the detector's verdicts): the next step is a first step. */
void vt_reset(vt_ctx *ctx);
/* One control step at time t [s] (eta(t) = exp(-alpha t) of the law reads it). */
void vt_step(vt_ctx *ctx, vt_real t, const vt_state *state, const vt_setpoint *setpoint, vt_output *out);
/* sizeof(vt_ctx), for bindings that allocate it. */
int vt_ctx_size(void);

#endif
