/*
 * walknet/coordination.h - coordination mechanisms 1-4 (section 2, Fig 5).
 *
 * The receiver computes every influence from the senders' broadcast states
 * (the neighbour table) and its own weights:
 *   1 rostrally directed inhibition while the caudal leg is in return stroke -> PEP back
 *   2 rostrally directed excitation when the caudal leg starts its power stroke
 *     (band-pass of its gated position, Fig 6, rectified) -> PEP forward; also contralateral
 *   3 caudally directed influence from the position of the rostral leg in its power
 *     stroke (NL characteristic, logarithmic in v) -> PEP forward; also contralateral
 *     (linear in v)
 *   4 caudally directed targeting: the AEP follows the rostral leg's position (LC,
 *     linear in v), clipped in the positive range
 * PEP = default + influences 1-3, clipped; AEP = default + influence 4. Metres, Q16.
 * Rule 1 one tick ahead (an addition, r1_yield): sender_lifting says whether the caudal leg
 * starts its return stroke in this tick, partner_gap the last broadcast gap (foot_x - pep_x)
 * of a contralateral partner that does; the agent waits for the caudal leg, and for a partner
 * further along (a smaller gap than its own of that tick), at most r1_yield ticks in a row.
 * A neighbour held back as far as it can be (an addition): neighbour_must_lift says that one
 * lifts now, stance_left how long until it must; a return stroke hurries to land before then.
 */
#ifndef WALKNET_COORDINATION_H
#define WALKNET_COORDINATION_H

#include "walknet/fixed.h"
#include "walknet/config.h"
#include "walknet/filters.h"
#include "walknet/types.h"

/* partner_gap of a partner that is not about to lift */
#define WN_NO_GAP WN_Q16_MAX

typedef struct {
    wn_bandpass_t bp_caudal;  /* rule 2 from the ipsilateral caudal leg */
    wn_bandpass_t bp_contra;  /* rule 2 from the contralateral leg */
    wn_q16_t shift[4];        /* the last influences 1..4 (index 0..3), m, for diagnostics */
    wn_q16_t pep_x;           /* resulting thresholds, m */
    wn_q16_t aep_x;
    wn_q16_t yield_gap[2];    /* rule 1 one tick ahead: foot_x - pep_x last heard from the
                               * caudal [0] and the contralateral [1] sender, m */
    uint8_t yield_seen[2];    /* 1 = that gap is from the last tick, in stance */
    uint8_t sender_lifting;   /* 1 = the caudal leg (it goes before its rostral neighbour) is
                               * about to start its return stroke: in stance, and the gap
                               * between its foot and the PEP it broadcast closes within one
                               * tick (at its last tick's rate, at least v dt); 0 when r1_yield
                               * is off or that rule 1 weight is 0 */
    wn_q16_t partner_gap;     /* the contralateral partner about to lift in the same way: the
                               * gap foot_x - pep_x it broadcast, m; WN_NO_GAP if it is not,
                               * or r1_yield or r1_contra is 0 */
    uint8_t neighbour_must_lift; /* 1 = a neighbour in stance has its PEP at pep_min_x and its
                                  * foot within v dt of it: it lifts now, whatever holds it */
    wn_q16_t stance_left;     /* the power stroke left to the neighbour that must lift soonest:
                               * in stance with its PEP at pep_min_x, (foot_x - pep_x) / v, s;
                               * -1 if no neighbour is held back so far (the swing's hurry,
                               * leg_movement.c) */
} wn_coordination_t;

void wn_coordination_init(wn_coordination_t *c, const wn_config_t *cfg);
/* One tick: update the thresholds and sender_lifting from the neighbour table and the
 * speed command v. */
void wn_coordination_step(wn_coordination_t *c, const wn_config_t *cfg,
                          const wn_neighbour_table_t *nb, wn_q16_t v);

#endif
