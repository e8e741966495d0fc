/*
 * walknet/kinematics.h - kinematics of the planar three-segment leg.
 *
 * wn_dk_*: the hard-wired direct kinematics net of Fig 4b: joint angles in,
 * tarsus position out (sums of segment vectors), used every tick to turn the joint
 * sensors into the foot position that the PEP/AEP units and coordination see.
 * wn_mmc_*: the MMC net (mean of multiple computations, Cruse & Steinkuehler, see
 * section 2 and ../shared/reference/walknet-parameters.md) for the inverse and mixed
 * problems: the target tarsus position (R) is held, the segment vectors relax
 * towards a geometrically consistent posture, warm-started from the last tick.
 * Lengths in m (Q16) relative to the hip, angles in rad (Q16), convention in types.h.
 */
#ifndef WALKNET_KINEMATICS_H
#define WALKNET_KINEMATICS_H

#include "walknet/fixed.h"
#include "walknet/config.h"

/* Direct kinematics (Fig 4b): foot position from the three joint angles. */
wn_vec2_t wn_dk_foot(const wn_leg_geometry_t *g, const wn_q16_t q[WN_JOINTS]);

/* The MMC net state: the six vectors L1 L2 L3 D1 D2 R of the planar leg. */
typedef struct {
    wn_vec2_t l[WN_JOINTS]; /* segment vectors */
    wn_vec2_t d1, d2;       /* diagonals L1+L2, L2+L3 */
    wn_vec2_t r;            /* hip to tarsus */
} wn_mmc_t;

/* Set the MMC state to the posture of joint angles q. */
void wn_mmc_init(wn_mmc_t *m, const wn_leg_geometry_t *g, const wn_q16_t q[WN_JOINTS]);
/*
 * Inverse kinematics: hold R at target and relax for at most max_iter iterations
 * (stops early when the residual is below tol, m). Writes the joint angles (clipped
 * to the joint limits) and returns the number of iterations used. The result is the
 * warm start of the next call.
 * Implementation (kinematics.c, docs/firmware.md section 5): d = 4, a weak pull of L1
 * towards the rest direction resolves the redundancy; after the relaxation the coxa
 * direction is kept and femur and tibia are closed exactly onto the target, so the
 * tarsus error is a few um whatever max_iter is (max_iter only shapes how the coxa
 * moves). Out of reach: the nearest posture within the limits, approximately.
 */
int wn_mmc_inverse(wn_mmc_t *m, const wn_leg_geometry_t *g, wn_vec2_t target, int max_iter,
                   wn_q16_t tol, wn_q16_t q_out[WN_JOINTS]);
/*
 * The mixed problem: hold R at target and the tibia (L3) at the absolute angle
 * l3_angle (rad, against the body x axis); the net relaxes L1, L2, D1, D2. Same
 * contract as wn_mmc_inverse otherwise. Added by mathkin (additive).
 */
int wn_mmc_inverse_hold_l3(wn_mmc_t *m, const wn_leg_geometry_t *g, wn_vec2_t target,
                           wn_q16_t l3_angle, int max_iter, wn_q16_t tol,
                           wn_q16_t q_out[WN_JOINTS]);
/* Joint angles of the current MMC posture (clipped to the joint limits). */
void wn_mmc_angles(const wn_mmc_t *m, const wn_leg_geometry_t *g, wn_q16_t q_out[WN_JOINTS]);

#endif
