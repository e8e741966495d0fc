/*
 * walknet/fixed.h - fixed-point arithmetic for the leg agent.
 *
 * Every quantity of the controller is a signed 32-bit Q15.16 number (wn_q16_t):
 * value = raw / 65536. The unit depends on the quantity and is part of its name:
 *   lengths          metres        LSB 15.26 um,   range +-32768 m
 *   angles           radians       LSB 15.26 urad, angles are kept in (-pi, pi]
 *   velocities       m/s           LSB 15.26 um/s
 *   activations      1             (the units of the state net, Figs 2, 3)
 *   weights, gains   1 or 1/s      (documented at each parameter)
 * Time is an integer count of milliseconds (wn_ms_t), never a Q number.
 *
 * All operations saturate at the int32 range instead of wrapping and round to
 * nearest (ties away from zero) instead of truncating, so that a host build and a
 * Cortex-M build give bit-identical results and an overflow shows up as a clipped
 * value, not as a sign flip. Products and quotients use 64-bit intermediates.
 *
 * Constants are written in integer milli-units (WN_Q16_MILLI(120) = 0.120) so that
 * no floating-point literal ever appears in the firmware.
 */
#ifndef WALKNET_FIXED_H
#define WALKNET_FIXED_H

#include <stdint.h>

typedef int32_t wn_q16_t;
typedef uint32_t wn_ms_t;

#define WN_Q16_ONE ((wn_q16_t)65536)
#define WN_Q16_HALF ((wn_q16_t)32768)
#define WN_Q16_MAX ((wn_q16_t)INT32_MAX)
#define WN_Q16_MIN ((wn_q16_t)INT32_MIN)
#define WN_Q16_INT(n) ((wn_q16_t)((n) * 65536))
/* x/1000 as Q16, rounded to nearest: WN_Q16_MILLI(120) is 0.120 (m, rad, ...). */
#define WN_Q16_MILLI(m) \
    ((wn_q16_t)((((int64_t)(m)) * 65536 + (((m) >= 0) ? 500 : -500)) / 1000))
/* pi and friends in Q16 radians (rounded). */
#define WN_Q16_PI ((wn_q16_t)205887)
#define WN_Q16_HALF_PI ((wn_q16_t)102944)
#define WN_Q16_TWO_PI ((wn_q16_t)411775)

typedef struct {
    wn_q16_t x; /* forward, m (body frame unless stated) */
    wn_q16_t z; /* up, m */
} wn_vec2_t;

/* Saturate a 64-bit intermediate to the Q16 range. */
wn_q16_t wn_sat32(int64_t v);
wn_q16_t wn_add(wn_q16_t a, wn_q16_t b);
wn_q16_t wn_sub(wn_q16_t a, wn_q16_t b);
wn_q16_t wn_neg(wn_q16_t a);
wn_q16_t wn_abs(wn_q16_t a);
/* a*b, rounded to nearest, saturating. */
wn_q16_t wn_mul(wn_q16_t a, wn_q16_t b);
/* a/b, rounded to nearest, saturating; b == 0 gives the saturated sign of a. */
wn_q16_t wn_div(wn_q16_t a, wn_q16_t b);
wn_q16_t wn_clamp(wn_q16_t x, wn_q16_t lo, wn_q16_t hi);
wn_q16_t wn_min(wn_q16_t a, wn_q16_t b);
wn_q16_t wn_max(wn_q16_t a, wn_q16_t b);
/* sqrt of a non-negative Q16 number (negative input gives 0). */
wn_q16_t wn_sqrt(wn_q16_t a);
/* round(sqrt(n)) of an unsigned 64-bit integer (exact; the raw helper behind wn_sqrt and
 * wn_vnorm, for callers that keep more fraction bits than Q16). */
uint64_t wn_isqrt_u64(uint64_t n);
/* sin, cos of a Q16 angle in radians (any value; reduced internally); result Q16. */
wn_q16_t wn_sin(wn_q16_t angle);
wn_q16_t wn_cos(wn_q16_t angle);
/* atan2(y, x) in Q16 radians, (-pi, pi]; atan2(0, 0) is 0. */
wn_q16_t wn_atan2(wn_q16_t y, wn_q16_t x);
/* Wrap an angle into (-pi, pi]. */
wn_q16_t wn_wrap_angle(wn_q16_t angle);
/* log2 of a positive Q16 number, Q16 result (non-positive input gives WN_Q16_MIN). */
wn_q16_t wn_log2(wn_q16_t a);

/* Vector helpers (saturating). */
wn_vec2_t wn_vadd(wn_vec2_t a, wn_vec2_t b);
wn_vec2_t wn_vsub(wn_vec2_t a, wn_vec2_t b);
wn_vec2_t wn_vscale(wn_vec2_t a, wn_q16_t s);
wn_q16_t wn_vnorm(wn_vec2_t a);

/* The portable core must never use floating point: poison the keywords there. */
#ifdef WN_CORE_BUILD
#pragma GCC poison float double
#endif

#endif /* WALKNET_FIXED_H */
