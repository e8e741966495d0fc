/*
 * walknet/types.h - the data that flows through one control tick of one leg.
 *
 * Coordinates: sagittal plane of the body, x forward, z up, origin at the leg's
 * own hip (basal joint), in metres (Q16). Joint angles in radians (Q16):
 *   q[0] (alpha) angle of segment 1 (coxa) against the body x axis,
 *   q[1] (beta)  angle of segment 2 (femur) against segment 1,
 *   q[2] (gamma) angle of segment 3 (tibia) against segment 2,
 * all counter-clockwise positive when seen from the leg's side with x to the right
 * and z up (the view of Figs 7, 8). Time in milliseconds.
 */
#ifndef WALKNET_TYPES_H
#define WALKNET_TYPES_H

#include <stdint.h>
#include "walknet/fixed.h"

/* Legs: front, middle, hind on the left (L1 L2 L3), then on the right (R1 R2 R3). */
typedef enum {
    WN_LEG_L1 = 0,
    WN_LEG_L2 = 1,
    WN_LEG_L3 = 2,
    WN_LEG_R1 = 3,
    WN_LEG_R2 = 4,
    WN_LEG_R3 = 5,
    WN_LEG_COUNT = 6
} wn_leg_id_t;

#define WN_JOINTS 3

/* What the leg's own sense organs report each tick. */
typedef struct {
    wn_q16_t joint_angle[WN_JOINTS]; /* rad, see the convention above */
    uint8_t ground_contact;          /* 1 = the tarsus touches the ground (GC, Fig 4) */
} wn_sensors_t;

/* The central command of the body node (BODY_COMMAND on the bus). */
typedef struct {
    uint8_t walk;   /* 1 = walk, 0 = stand (finish a swing first, then hold) */
    wn_q16_t speed; /* the central velocity command v, m/s (>= 0) */
} wn_body_command_t;

/*
 * The state that a leg broadcasts every tick (LEG_STATE_<leg> on the bus) and that
 * its neighbours' coordination mechanisms read (section 2, Fig 5).
 */
typedef struct {
    uint8_t swing;                /* 1 = return stroke (RS unit active) */
    uint8_t ground_contact;       /* GC */
    wn_q16_t foot_x;              /* tarsus relative to the sender's hip, m */
    wn_q16_t foot_z;              /* m */
    wn_q16_t pep_x;               /* the sender's current PEP threshold, m */
    uint16_t ms_since_touchdown;  /* since the last start of stance, saturating */
    uint8_t held_back;            /* 1 = its PEP is at its own most posterior position
                                   * (coordination.pep_min_x): no rule can hold it back any
                                   * further (an addition: read by the give-up and the hurry) */
} wn_leg_state_t;

#define WN_MS_SINCE_TOUCHDOWN_MAX ((uint16_t)0xFFFFu)

/* One entry of the neighbour table: the last state heard from a leg. */
typedef struct {
    wn_leg_state_t state;
    uint8_t valid;   /* 1 = heard and not stale; 0 = never heard or stale (no influence) */
    uint16_t age_ms; /* time since the frame that carried this state, saturating */
} wn_neighbour_t;

/* Indexed by wn_leg_id_t; the entry of the leg itself is ignored. */
typedef struct {
    wn_neighbour_t leg[WN_LEG_COUNT];
} wn_neighbour_table_t;

#endif /* WALKNET_TYPES_H */
