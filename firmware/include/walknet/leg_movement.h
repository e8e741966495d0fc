/*
 * walknet/leg_movement.h - tarsus movement of one leg (section 2, Fig 4a).
 *
 * Power stroke: a velocity controller along x whose reference is the low-pass
 * filtered PS output times the central command v (the gain of all power stroke
 * units), and a position (height) controller along z towards -stance_height.
 * Return stroke: lift, move towards the AEP at a speed-independent swing speed,
 * then lower until ground contact (GC) ends the return stroke. The swing hurries (up to
 * hurry_max times the swing speed, an addition) to land before a neighbour that has been
 * held back as far as it can be must lift (stance_left of coordination.h).
 * Output: the tarsus target for this tick, m relative to the hip (Q16).
 */
#ifndef WALKNET_LEG_MOVEMENT_H
#define WALKNET_LEG_MOVEMENT_H

#include "walknet/fixed.h"
#include "walknet/config.h"
#include "walknet/filters.h"

typedef struct {
    wn_lowpass_t rs_lp, ps_lp; /* the low-pass filtered state outputs */
    wn_vec2_t target;          /* commanded tarsus position (the integrator of Fig 2) */
    uint16_t x_sub;            /* target.x below one Q16 LSB, in 2^-32 m (carried, not rounded) */
    uint8_t lowering;          /* return stroke: in the final downward movement */
} wn_leg_movement_t;

void wn_leg_movement_init(wn_leg_movement_t *m, wn_vec2_t foot, int in_return_stroke);

/*
 * One tick. foot: measured tarsus (m); return_stroke: the state after this tick's
 * state-net step; transition: the state changed this tick (re-anchor the integrator
 * to the measured foot); rs, ps: the state outputs mapped to 0..1 (Q16); v: the
 * power-stroke gain (the speed command, 0 = hold), m/s; aep_x: the current AEP, m;
 * stance_left: s until a neighbour must lift (coordination.h), -1 if none: the swing hurries.
 * Returns the tarsus target (m, relative to the hip).
 */
wn_vec2_t wn_leg_movement_step(wn_leg_movement_t *m, const wn_movement_params_t *p,
                               wn_vec2_t foot, int return_stroke, int transition,
                               wn_q16_t rs, wn_q16_t ps, wn_q16_t v, wn_q16_t aep_x,
                               wn_q16_t stance_left);

/* The forward speed of a return stroke whose target is at x: swing_speed, or, when a
 * neighbour must lift in stance_left s (>= 0), the speed that reaches aep_x HURRY_LOWER_MS
 * before then, at most hurry_max * swing_speed. m/s. */
wn_q16_t wn_leg_movement_swing_speed(const wn_movement_params_t *p, wn_q16_t x, wn_q16_t aep_x,
                                     wn_q16_t stance_left);

#endif
