/*
 * walknet/leg_movement.h - tarsus movement of one leg (section 2, Fig 4a).
 *
 * Power stroke: a velocity controller along x whose reference is the low-pass
 * filtered PS output times the central command v (the gain of all power stroke
 * units), and a position (height) controller along z towards -stance_height.
 * Return stroke: lift, move towards the AEP at a speed-independent swing speed,
 * then lower until ground contact (GC) ends the return stroke.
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
    uint8_t lowering;          /* return stroke: in the final downward movement */
} wn_leg_movement_t;

void wn_leg_movement_init(wn_leg_movement_t *m, wn_vec2_t foot, int in_return_stroke);

#endif
