/*
 * vtolftc_internal.h: what the generated law_<name>.c and vtolftc_stage.c and vtolftc.c share. Not part of the API.
 *
 * The math of the precision chosen (float or double: VT_FLOAT), and Python's semantics where C's
 * differ: min and max return the first argument unless the second is strictly beyond it, and the
 * remainder of a division has the sign of the divisor.
 */
#ifndef VTOLFTC_INTERNAL_H
#define VTOLFTC_INTERNAL_H

#include <math.h>

#include "vtolftc.h"

#ifdef VT_FLOAT
#define VT_R(x) ((float)(x))
#define VT_SQRT sqrtf
#define VT_TANH tanhf
#define VT_EXP expf
#define VT_SIN sinf
#define VT_COS cosf
#define VT_TAN tanf
#define VT_ASIN asinf
#define VT_ACOS acosf
#define VT_ATAN atanf
#define VT_ATAN2 atan2f
#define VT_COPYSIGN copysignf
#define VT_CEIL ceilf
#define VT_FLOOR floorf
#define VT_FABS fabsf
#define VT_LOG logf
#define VT_HYPOT hypotf
#define VT_POW powf
#define VT_FMOD fmodf
#define VT_ANGLE(x) (x) /* the C library's float functions reduce any angle themselves */
#else
#include <stdint.h>
#include <string.h>
#define VT_R(x) ((double)(x))
#define VT_SQRT sqrt
/* exp, tanh, sin, cos, tan, asin, atan and atan2 as the compiled code computes them (vtolftc_elementary.c,
 * translated from vtolftc.base.elementary): a double build computes simulate's numbers, whatever its C
 * library. A float build calls the C library's float functions. */
#define VT_TANH vt_elementary_tanh
#define VT_EXP vt_elementary_exp
#define VT_SIN vt_elementary_sin
#define VT_COS vt_elementary_cos
#define VT_TAN vt_elementary_tan
#define VT_ASIN vt_elementary_asin
#define VT_ACOS acos
#define VT_ATAN vt_elementary_atan
#define VT_ATAN2 vt_elementary_atan2
#define VT_ANGLE vt_elementary_angle /* whole turns off an angle past the sine's domain */
double vt_elementary_exp(double x);
double vt_elementary_tanh(double x);
double vt_elementary_sin(double x);
double vt_elementary_cos(double x);
double vt_elementary_tan(double x);
double vt_elementary_asin(double x);
double vt_elementary_atan(double x);
double vt_elementary_atan2(double y, double x);
double vt_elementary_angle(double x);
/* The two functions on a float's bits (vtolftc.base.elementary._pow2 and _rounded): 2^k for k in
 * [-1022, 1023], and the integer k of t = k + 1.5 2^52 (its bits less those of 1.5 2^52). */
static inline double vt_pow2(int k) {
    int64_t bits = ((int64_t)k + 1023) * ((int64_t)1 << 52);
    double v;
    memcpy(&v, &bits, sizeof v);
    return v;
}
static inline int vt_rounded(double t) {
    const double shift = 6755399441055744.0;
    uint64_t a, b;  /* unsigned: the difference wraps, as numba's int64 does, for a t far from 1.5 2^52 */
    memcpy(&a, &t, sizeof a);
    memcpy(&b, &shift, sizeof b);
    return (int)(int64_t)(a - b);
}
#define VT_COPYSIGN copysign
#define VT_CEIL ceil
#define VT_FLOOR floor
#define VT_FABS fabs
#define VT_LOG log
#define VT_HYPOT hypot
#define VT_POW pow
#define VT_FMOD fmod
#endif
#define VT_NAN ((vt_real)NAN)
#define VT_INF ((vt_real)INFINITY)
#define VT_PI VT_R(3.141592653589793)

static inline vt_real vt_min(vt_real a, vt_real b) { return b < a ? b : a; }
static inline vt_real vt_max(vt_real a, vt_real b) { return b > a ? b : a; }
static inline int vt_imin(int a, int b) { return b < a ? b : a; }
static inline int vt_imax(int a, int b) { return b > a ? b : a; }
static inline int vt_iabs(int a) { return a < 0 ? -a : a; }
static inline int vt_ifloordiv(int a, int b) {
    int q = a / b;
    return (a % b != 0 && ((a < 0) != (b < 0))) ? q - 1 : q;
}
static inline int vt_imod(int a, int b) {
    int r = a % b;
    return (r != 0 && ((r < 0) != (b < 0))) ? r + b : r;
}
static inline vt_real vt_mod(vt_real a, vt_real b) {
    vt_real r = VT_FMOD(a, b);
    if (r != VT_R(0.0)) {
        if ((b < VT_R(0.0)) != (r < VT_R(0.0))) {
            r += b;
        }
    } else {
        r = VT_COPYSIGN(VT_R(0.0), b);
    }
    return r;
}

/* the entry points of the generated law_<name>.c (the law) and vtolftc_stage.c (the rotor stage) */
void vtl_law_step(vt_real *x, vt_real t, vt_real *ref, vt_real *veh, vt_real *cp, vt_real *cs, vt_real h,
                  vt_real *wk, vt_real *vw, vt_real *out);
void vtl_law_allocated(vt_real *cp, vt_real *cs, vt_real *veh, vt_real h, vt_real *unallocated);
bool vtl_allocate_wrench(vt_real thrust, vt_real *tau, vt_real *veh, vt_real t, vt_real *rf, vt_real *held,
                         vt_real *f_act, vt_real *f, vt_real *unallocated, vt_real *work);
void vtl_mark_out(vt_real t, vt_real *rf, int n, vt_real *veh);
void vtl_fdi_step(vt_real *xm, vt_real t, int n_ctrl, vt_real *f_cmd, vt_real *sim, vt_real *veh, vt_real *lp,
                  vt_real *stats, vt_real *work);

#endif
