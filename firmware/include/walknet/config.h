/*
 * walknet/config.h - every parameter of one leg agent, in one place.
 *
 * wn_config_default() (firmware/core/config.c) holds the documented robot-scale
 * defaults; the simulator reads the same numbers through the host library to
 * build its Box2D model, so geometry is never written twice. Units are in the
 * field names or comments; all numbers are Q16 (see fixed.h) unless stated.
 * L below is the default step length, aep_x - pep_x.
 */
#ifndef WALKNET_CONFIG_H
#define WALKNET_CONFIG_H

#include <stdint.h>
#include "walknet/fixed.h"
#include "walknet/types.h"

/* Which trained state network drives the leg (section 2). */
typedef enum {
    WN_STATE_NET_EXCITATORY = 0, /* Fig 3a: the paper's choice, the default */
    WN_STATE_NET_INHIBITORY = 1, /* Fig 2: Brown half centre, mutual inhibition */
    WN_STATE_NET_MIXED = 2       /* Table 1: trained with +-0.5 coding */
} wn_state_net_kind_t;

/* Planar three-segment leg (Fig 1d reduced to the sagittal plane). */
typedef struct {
    wn_q16_t hip_x;                  /* hip in the body frame, m (body centre = 0) */
    wn_q16_t hip_z;                  /* m */
    wn_q16_t seg_len[WN_JOINTS];     /* coxa, femur, tibia, m */
    wn_q16_t joint_min[WN_JOINTS];   /* rad */
    wn_q16_t joint_max[WN_JOINTS];   /* rad */
    wn_q16_t q_rest[WN_JOINTS];      /* rest posture (foot at mid-stroke, stance height), rad */
} wn_leg_geometry_t;

/* Leg movement (section 2, Fig 4a): power stroke, return stroke, height control. */
typedef struct {
    wn_q16_t stance_height;   /* hip above ground in stance: foot z target = -stance_height, m */
    wn_q16_t pep_x;           /* default PEP, foot x relative to hip, m */
    wn_q16_t aep_x;           /* default AEP, m */
    wn_q16_t swing_height;    /* lift of the tarsus above stance level in return stroke, m */
    wn_q16_t swing_speed;     /* forward tarsus speed in return stroke (speed independent), m/s */
    wn_q16_t hurry_max;       /* a swing hurries for a neighbour that must lift (an addition,
                               * leg_movement.c) up to this times swing_speed; 1 = never, 1 */
    wn_q16_t height_gain;     /* gain of the z position controller, 1/s */
    wn_q16_t ground_search;   /* how far below stance level a swing may search for ground, m */
    wn_q16_t lowpass_tau_ms;  /* low-pass of the state output before it becomes a velocity, ms (Q16) */
    wn_q16_t max_lead;        /* power stroke: the target runs at most this far from the
                               * measured foot (anti-windup of the Fig 2 integrator, an
                               * addition), m; 0 = no bound (the paper) */
    uint16_t control_period_ms; /* dt of one step, integer ms */
    uint16_t min_swing_ms;    /* a return stroke lasts at least this long (an addition, from the
                               * later Walknet), ms; 0 = off */
    /* The leg that cannot lift or land (additions to the paper, leg_agent.c; 0 = off each): */
    uint16_t blocked_swing_ms; /* a return stroke whose foot slides on the ground without
                                * lifting gives up after this long, ms */
    wn_q16_t blocked_back;    /* after giving up, the next return stroke waits until the foot
                               * has moved this far back, m */
    uint8_t held_gives_way;   /* 1: a held return stroke gives up once a neighbour must lift */
    uint8_t ground_missed_ends; /* 1: a foot lowered to the end of its search without ground
                                 * ends its return stroke */
    uint8_t touchdown_needs_lift; /* 1: only ground contact after the foot has been off the
                                   * ground ends a return stroke */
    uint8_t anchor_until_lift; /* 1: a return stroke keeps its target on the foot until the
                                * foot has left the ground */
} wn_movement_params_t;

/* Coordination mechanisms 1-4 (section 2, Fig 5, Fig 6). Shifts in m unless stated. */
typedef struct {
    wn_q16_t r1_ipsi;          /* PEP shift while the caudal leg swings (< 0: backwards), m */
    wn_q16_t r1_rostral;       /* the same while the rostral leg swings (an addition to the
                                * paper, whose rule 1 acts rostrally only: docs/firmware.md), m */
    wn_q16_t r1_contra;        /* the same while the contralateral leg swings (an addition to
                                * the paper, as in the later Walknet: docs/firmware.md), m */
    uint8_t r1_yield;          /* rule 1 one tick ahead: the most ticks a leg waits while a
                                * sender that inhibits it is about to lift further past its
                                * PEP than this leg is (an addition: the tie-breaker of
                                * docs/firmware.md section 3), 0 = off */
    wn_q16_t r2_ipsi;          /* gain on the rectified band-pass output of the caudal leg, 1
                                * (1.5 at the front legs: an addition; 1.0 in the paper preset) */
    wn_q16_t r2_contra;        /* the same from the contralateral leg of the segment, 1 */
    wn_q16_t bp_tau_low_ms;    /* band-pass (Fig 6): low-pass time constant 1/x_L, ms (Q16) */
    wn_q16_t bp_tau_high_ms;   /* band-pass (Fig 6): high-pass time constant 1/x_H, ms (Q16) */
    wn_q16_t r3_ipsi;          /* largest forward PEP shift from the rostral leg, m */
    wn_q16_t r3_ipsi_start;    /* fraction of the sender's stance travel where rule 3 starts, 1 */
    wn_q16_t r3_ipsi_log_v;    /* start shift per doubling of v against v_ref (NL of Fig 5), 1 */
    wn_q16_t r3_contra;        /* largest forward PEP shift from the contralateral leg, m */
    wn_q16_t r3_contra_start;  /* fraction of the contralateral stance travel where it starts */
    wn_q16_t r3_contra_v;      /* linear dependence of the contralateral rule 3 on v, 1/(m/s) */
    wn_q16_t r3_contra_min;    /* lower clip of the contralateral NL ramp (< 0: a sender early
                                * in its stance moves the PEP back, an addition; 0 = the ramp
                                * from 0 up, the paper), in units of r3_contra, 1 */
    wn_q16_t r4_gain;          /* AEP follows the rostral foot: gain on its offset, 1 */
    wn_q16_t r4_v;             /* the rule 4 gain grows linearly with v (LC of Fig 5), s/m */
    wn_q16_t r4_max;           /* clip of the positive AEP shift, m */
    wn_q16_t v_ref;            /* reference speed of the logarithmic characteristic, m/s */
    wn_q16_t pep_min_x;        /* PEP clip: most posterior threshold, m */
    wn_q16_t min_step;         /* PEP clip: PEP <= AEP - min_step, m */
    wn_q16_t r3_width;         /* width of the NL ramp of rule 3, fraction of the stance travel */
    wn_q16_t v_min_log;        /* v is floored here before the logarithm of rule 3, m/s */
} wn_coordination_params_t;

typedef struct {
    wn_leg_id_t leg;
    wn_state_net_kind_t state_net;
    wn_leg_geometry_t geometry;
    wn_movement_params_t movement;
    wn_coordination_params_t coordination;
    uint8_t mmc_iterations;    /* bounded MMC iteration count per tick */
    wn_q16_t mmc_tol;          /* MMC stops early below this residual, m */
    uint16_t stale_after_ms;   /* a neighbour not heard for this long is stale (node layer) */
} wn_config_t;

/* The speed commands v that the defaults support (measured on the ideal kinematic
 * plant, tests/firmware/test_walk_kinematic.c, docs/firmware.md section 3), m/s, Q16. */
#define WN_SPEED_MIN WN_Q16_MILLI(30)
#define WN_SPEED_MAX WN_Q16_MILLI(250)

/* Fill cfg with the documented defaults for the given leg: the paper's controller plus the
 * additions of docs/firmware.md section 3. */
void wn_config_default(wn_config_t *cfg, wn_leg_id_t leg);

/* Fill cfg with the paper's controller alone: the defaults with every addition off and every
 * value that differs between legs without the paper saying so set to the common one. */
void wn_config_paper(wn_config_t *cfg, wn_leg_id_t leg);

/* The legal range of every field that a user may change (a scenario's [controller] table,
 * later a config page): NULL when cfg is usable, else the dotted name of the first field
 * out of its range ("coordination.r1_ipsi"). The ranges are the ones the mechanisms are
 * defined on (rule 1 moves the PEP back, so r1_ipsi <= 0; a fraction of the stance travel
 * lies in 0..1; a time constant is positive), listed once in config.c. */
const char *wn_config_check(const wn_config_t *cfg);

/* Neighbour relations of the coordination network (Fig 5). WN_LEG_COUNT = none. */
wn_leg_id_t wn_leg_rostral(wn_leg_id_t leg);       /* next leg in front, same side */
wn_leg_id_t wn_leg_caudal(wn_leg_id_t leg);        /* next leg behind, same side */
wn_leg_id_t wn_leg_contralateral(wn_leg_id_t leg); /* same segment, other side */
const char *wn_leg_name(wn_leg_id_t leg);          /* "L1" ... "R3" */

#endif /* WALKNET_CONFIG_H */
