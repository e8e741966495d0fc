/*
 * leg_movement.c - tarsus movement of one leg (paper section 2, Figs 2 and 4a).
 *
 * The state outputs RS, PS (0..1) pass a low-pass (tau lowpass_tau_ms) so that the
 * reversals are rounded, then become velocity references; the commanded tarsus
 * position integrates them (the integrator of Fig 2). The target is re-anchored to the
 * measured foot at every state transition, so it can never wind up against the plant.
 *   Power stroke:  x: target.x -= v * lp(PS) * dt   (velocity control, gain v)
 *                  z: target.z += k * (-stance_height - target.z)  (height control,
 *                     k = height_gain * dt <= 1): each leg holds the body at stance
 *                     height above its own foot.
 *                  x is kept within max_lead of the measured foot (anti-windup, an
 *                  addition to the paper; max_lead 0: unbounded, as in the paper): a leg
 *                  that is held or stuck does not integrate
 *                  a power stroke it is not making, and once free it goes on from where it
 *                  is at v instead of snapping back by v * (time held). Walking leaves
 *                  about v * 30 ms of servo lag (7 mm at 0.25 m/s) inside the bound.
 *   Return stroke: x: target.x += s * lp(RS) * dt up to the AEP; never backwards.
 *                     s = swing_speed (speed independent), except that the swing hurries
 *                     (an addition to the paper) while a neighbour is held back as far as
 *                     it can be (its PEP at pep_min_x: stance_left of coordination.c):
 *                     s = (AEP - target.x) / (stance_left - HURRY_LOWER_MS), within
 *                     [swing_speed, hurry_max * swing_speed], so that the leg lands before
 *                     the neighbour has to lift beside it. At 0.22 m/s the room behind the
 *                     PEP (0.02 m) is 0.09 s of stance, a third of a swing: a leg delayed by
 *                     a disturbance passes the whole delay on to the next neighbour, and
 *                     the one that runs out of room lifts beside a swinging one
 *                     (experiment 3, docs/experiments.md).
 *                  z: lift towards -stance_height + swing_height; once target.x is at
 *                     or over the AEP the leg is "lowering": z goes towards
 *                     -stance_height - ground_search until ground contact, which the
 *                     agent turns into the end of the return stroke (AEP unit).
 * Units: m, m/s, 1/s, ms; all Q16 except the integer dt.
 */
#include "walknet/leg_movement.h"

/* The hurry's allowance for the lowering, ms: from the AEP the foot still has to come down
 * to the ground (about 60 ms at height_gain 30/s from swing height; the target reaches the
 * AEP a little before the foot). 40 ms is the value measured in experiment 3. */
#define HURRY_LOWER_MS 40

void wn_leg_movement_init(wn_leg_movement_t *m, wn_vec2_t foot, int in_return_stroke)
{
    wn_lowpass_init(&m->rs_lp, in_return_stroke ? WN_Q16_ONE : 0);
    wn_lowpass_init(&m->ps_lp, in_return_stroke ? 0 : WN_Q16_ONE);
    m->target = foot;
    m->x_sub = 0;
    m->lowering = 0;
}

/*
 * x += vel * dt. The step is computed in Q32 (2^-32 m) and the part of the position
 * below one Q16 LSB is carried to the next tick, so that a slow power stroke (0.03 m/s
 * moves 19.66 LSB a tick) is not rounded to a faster or slower one tick after tick.
 * dt in Q32 s without a divide by 1000 in 64 bits: dt_ms * 2^32 / 1000 =
 * dt_ms * 4294967.296. dt is capped at 1 s and |vel| at 16 m/s so nothing overflows.
 */
static wn_q16_t integrate_x(wn_leg_movement_t *m, wn_q16_t x, wn_q16_t vel, uint16_t dt_ms)
{
    const uint32_t ms = dt_ms > 1000u ? 1000u : dt_ms;
    const int64_t dt_q32 = (int64_t)ms * 4294967 + (int64_t)((ms * 296u + 500u) / 1000u);
    const int64_t v16 = wn_clamp(vel, -WN_Q16_INT(16), WN_Q16_INT(16));
    const int64_t step_q32 = (v16 * dt_q32 + ((int64_t)1 << 15)) >> 16;
    const int64_t xq = (int64_t)x * 65536 + (int64_t)m->x_sub + step_q32;
    m->x_sub = (uint16_t)(xq & 0xFFFF);
    return wn_sat32(xq >> 16);
}

wn_q16_t wn_leg_movement_swing_speed(const wn_movement_params_t *p, wn_q16_t x, wn_q16_t aep_x,
                                     wn_q16_t stance_left)
{
    const wn_q16_t fastest = wn_mul(p->swing_speed, p->hurry_max);
    const wn_q16_t dist = wn_sub(aep_x, x);
    wn_q16_t t;
    if (stance_left < 0 || dist <= 0) {
        return p->swing_speed;
    }
    t = wn_sub(stance_left, WN_Q16_MILLI(HURRY_LOWER_MS));
    if (t <= 0) {
        return fastest; /* too late to land in time: as fast as it may */
    }
    return wn_max(p->swing_speed, wn_min(wn_div(dist, t), fastest));
}

wn_vec2_t wn_leg_movement_step(wn_leg_movement_t *m, const wn_movement_params_t *p,
                               wn_vec2_t foot, int return_stroke, int transition,
                               wn_q16_t rs, wn_q16_t ps, wn_q16_t v, wn_q16_t aep_x,
                               wn_q16_t stance_left)
{
    const uint16_t dt_ms = p->control_period_ms;
    /* dt in s: dt_ms / 1000 rounded, what wn_div(dt_ms, 1000) gives, in one 32-bit
     * divide (dt_ms * 2^16 + 500 < 2^32 for every uint16 dt_ms) */
    const wn_q16_t dt = (wn_q16_t)(((uint32_t)dt_ms * 65536u + 500u) / 1000u);
    const wn_q16_t k = wn_min(wn_mul(p->height_gain, dt), WN_Q16_ONE);
    const wn_q16_t lrs = wn_lowpass_step(&m->rs_lp, rs, p->lowpass_tau_ms, dt_ms);
    const wn_q16_t lps = wn_lowpass_step(&m->ps_lp, ps, p->lowpass_tau_ms, dt_ms);
    wn_vec2_t t;
    wn_q16_t zref;

    if (transition) {
        m->target = foot;
        m->x_sub = 0;
        m->lowering = 0;
    }
    t = m->target;
    if (!return_stroke) {
        t.x = integrate_x(m, t.x, wn_neg(wn_mul(v, lps)), dt_ms);
        if (p->max_lead > 0 &&
            (t.x < wn_sub(foot.x, p->max_lead) || t.x > wn_add(foot.x, p->max_lead))) {
            t.x = wn_clamp(t.x, wn_sub(foot.x, p->max_lead), wn_add(foot.x, p->max_lead));
            m->x_sub = 0;
        }
        zref = wn_neg(p->stance_height);
    } else {
        if (!m->lowering && t.x >= aep_x) {
            m->lowering = 1;
        }
        if (t.x < aep_x) {
            const wn_q16_t s = wn_leg_movement_swing_speed(p, t.x, aep_x, stance_left);
            t.x = wn_min(integrate_x(m, t.x, wn_mul(s, lrs), dt_ms), aep_x);
        }
        zref = m->lowering ? wn_neg(wn_add(p->stance_height, p->ground_search))
                           : wn_sub(p->swing_height, p->stance_height);
    }
    t.z = wn_add(t.z, wn_mul(k, wn_sub(zref, t.z)));
    m->target = t;
    return t;
}
