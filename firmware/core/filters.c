/*
 * filters.c - the filter units of the leg agent: paper section 2 (the low-pass that
 * smooths the state output before it becomes the velocity reference) and Fig 6 (the
 * asymmetric band-pass of coordination mechanism 2).
 *
 * Low-pass: y <- y + (x - y) * k with k = dt / tau (at most 1): forward Euler of
 * tau dy/dt = x - y. A first-order filter is two linear units: a difference unit
 * d = input - state and a recurrent unit state <- state + k d. Its low-pass output is
 * the recurrent unit, its high-pass output the difference unit.
 *
 * Band-pass (Fig 6): low-pass (tau_low = 1/x_L) -> low-pass (tau_low) -> high-pass
 * (tau_high = 1/x_H), in cascade within one tick; the six linear units are
 *   unit[0] d1 = x  - y1        difference unit of low-pass 1
 *   unit[1] y1 += k_L d1        recurrent unit of low-pass 1
 *   unit[2] d2 = y1 - y2        difference unit of low-pass 2
 *   unit[3] y2 += k_L d2        recurrent unit of low-pass 2
 *   unit[4] s  += k_H h         recurrent unit of the high-pass
 *   unit[5] h  = y2 - s         difference unit of the high-pass = the output
 * Rule 2 feeds it GC * (foot_x - pep_default) of the caudal leg and rectifies the
 * output; a touchdown (a jump, then a ramp down) gives a pulse that peaks 110 ms
 * after touchdown (0.12 m step, 0.1 m/s; 120 ms for a pure step) for tau_low = 50 ms,
 * tau_high = 150 ms, dt = 10 ms (the continuous filter: 143 ms for a step).
 *
 * Q formats: signals Q15.16 in the unit of the input (m for rule 2); tau in Q16 ms,
 * dt in integer ms; the gain k = dt/tau is held as Q8.24 (see filter_gain), memoised
 * in the filter state per (tau, dt) so that a step costs no division (Cortex-M cost).
 * Differences are formed in 64 bits (x - y needs 33 bits at the edges of the Q range),
 * every result rounds to nearest (ties away from zero) and saturates. Rounding leaves
 * a dead band: y stops within 0.5 / k LSB of a constant x (2.5 LSB for k = 0.2).
 */
#include "walknet/filters.h"

/* k = dt / tau as a Q8.24 fraction (1.0 = 2^24), at most 1: a time constant of at
 * most one tick follows the input at once. Q24 rather than Q16 keeps the relative
 * error of k below 2e-5 for dt/tau down to 1/1000 (a Q16 k of 1/1000 is 0.7 % off). */
#define GAIN_ONE ((int64_t)1 << 24)
static int64_t filter_gain(wn_q16_t tau_ms, uint16_t dt_ms)
{
    if (tau_ms <= 0 || ((int64_t)dt_ms << 16) >= (int64_t)tau_ms) {
        return GAIN_ONE;
    }
    /* dt * 2^40 / tau_q16, rounded: < 2^56. */
    return (((int64_t)dt_ms << 40) + (tau_ms / 2)) / tau_ms;
}

/* The memo starts as the gain of (tau 0, dt 0), which filter_gain gives as 1. */
static void gain_init(wn_filter_gain_t *g)
{
    g->tau_ms = 0;
    g->dt_ms = 0;
    g->k = (int32_t)GAIN_ONE;
}

/* k for (tau, dt): the 64-bit divide of filter_gain (a library call on Cortex-M) only
 * when tau or dt differ from the last call, i.e. once after init in normal use. */
static int64_t gain_of(wn_filter_gain_t *g, wn_q16_t tau_ms, uint16_t dt_ms)
{
    if (g->tau_ms != tau_ms || g->dt_ms != dt_ms) {
        g->tau_ms = tau_ms;
        g->dt_ms = dt_ms;
        g->k = (int32_t)filter_gain(tau_ms, dt_ms); /* <= 2^24 */
    }
    return (int64_t)g->k;
}

/* round(d * k / 2^24) for a 64-bit difference d (|d| < 2^33) and 0 <= k <= 2^24. */
static int64_t scale_diff(int64_t d, int64_t k)
{
    const int64_t p = d * k; /* < 2^57 */
    const int64_t half = (int64_t)1 << 23;
    return p >= 0 ? (p + half) >> 24 : -((-p + half) >> 24);
}

/* One first-order unit pair: returns the saturated difference input - *state and
 * moves *state towards input by k of it. */
static wn_q16_t first_order(wn_q16_t *state, wn_q16_t input, int64_t k)
{
    const int64_t d = (int64_t)input - (int64_t)*state;
    *state = wn_sat32((int64_t)*state + scale_diff(d, k));
    return wn_sat32(d);
}

void wn_lowpass_init(wn_lowpass_t *f, wn_q16_t y0)
{
    f->y = y0;
    gain_init(&f->gain);
}

wn_q16_t wn_lowpass_step(wn_lowpass_t *f, wn_q16_t x, wn_q16_t tau_ms, uint16_t dt_ms)
{
    (void)first_order(&f->y, x, gain_of(&f->gain, tau_ms, dt_ms));
    return f->y;
}

void wn_bandpass_init(wn_bandpass_t *f)
{
    int i;
    for (i = 0; i < 6; i++) {
        f->unit[i] = 0;
    }
    gain_init(&f->gain_low);
    gain_init(&f->gain_high);
}

wn_q16_t wn_bandpass_step(wn_bandpass_t *f, wn_q16_t x, wn_q16_t tau_low_ms, wn_q16_t tau_high_ms,
                          uint16_t dt_ms)
{
    const int64_t kl = gain_of(&f->gain_low, tau_low_ms, dt_ms);
    const int64_t kh = gain_of(&f->gain_high, tau_high_ms, dt_ms);
    wn_q16_t *u = f->unit;
    u[0] = first_order(&u[1], x, kl);    /* low-pass 1 */
    u[2] = first_order(&u[3], u[1], kl); /* low-pass 2 */
    u[5] = first_order(&u[4], u[3], kh); /* high-pass: output is the difference unit */
    return u[5];
}
