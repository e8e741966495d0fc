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
 *   Return stroke: x: target.x += swing_speed * lp(RS) * dt up to the AEP (speed
 *                     independent); never backwards.
 *                  z: lift towards -stance_height + swing_height; once target.x is at
 *                     or over the AEP the leg is "lowering": z goes towards
 *                     -stance_height - ground_search until ground contact, which the
 *                     agent turns into the end of the return stroke (AEP unit).
 * Units: m, m/s, 1/s, ms; all Q16 except the integer dt.
 */
#include "walknet/leg_movement.h"

void wn_leg_movement_init(wn_leg_movement_t *m, wn_vec2_t foot, int in_return_stroke)
{
    wn_lowpass_init(&m->rs_lp, in_return_stroke ? WN_Q16_ONE : 0);
    wn_lowpass_init(&m->ps_lp, in_return_stroke ? 0 : WN_Q16_ONE);
    m->target = foot;
    m->lowering = 0;
}

wn_vec2_t wn_leg_movement_step(wn_leg_movement_t *m, const wn_movement_params_t *p,
                               wn_vec2_t foot, int return_stroke, int transition,
                               wn_q16_t rs, wn_q16_t ps, wn_q16_t v, wn_q16_t aep_x)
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
        m->lowering = 0;
    }
    t = m->target;
    if (!return_stroke) {
        t.x = wn_sub(t.x, wn_mul(wn_mul(v, lps), dt));
        zref = wn_neg(p->stance_height);
    } else {
        if (!m->lowering && t.x >= aep_x) {
            m->lowering = 1;
        }
        if (t.x < aep_x) {
            t.x = wn_min(wn_add(t.x, wn_mul(wn_mul(p->swing_speed, lrs), dt)), aep_x);
        }
        zref = m->lowering ? wn_neg(wn_add(p->stance_height, p->ground_search))
                           : wn_sub(p->swing_height, p->stance_height);
    }
    t.z = wn_add(t.z, wn_mul(k, wn_sub(zref, t.z)));
    m->target = t;
    return t;
}
