/*
 * walknet/filters.h - the filter units of the leg agent.
 *
 * wn_lowpass_*: first-order low-pass unit, y += (x - y) * dt / tau, used to smooth
 * the state output before it becomes the velocity reference (section 2) and as the
 * building block of the band-pass.
 * wn_bandpass_*: the asymmetric band-pass of Fig 6, two low-pass units (time
 * constant 1/x_L) and one high-pass unit (1/x_H), six linear units in all, used by
 * coordination mechanism 2 on the gated position of the caudal leg.
 * Signals Q16 in any unit (the output has the unit of the input); time constants
 * and dt in ms (tau in Q16 ms, dt in integer ms).
 */
#ifndef WALKNET_FILTERS_H
#define WALKNET_FILTERS_H

#include "walknet/fixed.h"

/* Memo of the gain k = dt / tau (Q8.24, see filters.c) for the (tau, dt) it was computed
 * for: the division runs only when a time constant or the period changes, not on every
 * step. Set by the init functions; callers need not touch it. */
typedef struct {
    wn_q16_t tau_ms;
    uint16_t dt_ms;
    int32_t k;
} wn_filter_gain_t;

typedef struct {
    wn_q16_t y;
    wn_filter_gain_t gain;
} wn_lowpass_t;

void wn_lowpass_init(wn_lowpass_t *f, wn_q16_t y0);
wn_q16_t wn_lowpass_step(wn_lowpass_t *f, wn_q16_t x, wn_q16_t tau_ms, uint16_t dt_ms);

typedef struct {
    wn_q16_t unit[6]; /* the six linear units of Fig 6 (see filters.c for their roles) */
    wn_filter_gain_t gain_low, gain_high; /* memos of k_L and k_H */
} wn_bandpass_t;

void wn_bandpass_init(wn_bandpass_t *f);
wn_q16_t wn_bandpass_step(wn_bandpass_t *f, wn_q16_t x, wn_q16_t tau_low_ms, wn_q16_t tau_high_ms,
                          uint16_t dt_ms);

#endif
