/*
 * coordination.c - coordination mechanisms 1-4 (paper section 2, Fig 5; band-pass Fig 6).
 *
 * Receiver side: every influence is a function of the SENDER's broadcast state
 * (wn_leg_state_t in the neighbour table) and the receiver's own weights; an invalid
 * entry (never heard, stale) has no influence. The sender's default PEP/AEP are the
 * common robot configuration, so the receiver uses its own defaults for them.
 *   1 ipsi, caudal sender:  while it swings / has no GC, PEP += r1_ipsi (< 0: back)
 *     rostral sender (an addition to the paper): the same with r1_rostral
 *     contralateral sender (an addition, as in the later Walknet): the same with r1_contra
 *   2 ipsi caudal + contra: band-pass of GC * (foot_x - pep0), rectified, gated by GC,
 *                           times r2 -> PEP forward shortly after the sender's touchdown
 *   3 ipsi rostral + contra: zero while the sender is lifted; in its power stroke a ramp
 *                           (the NL characteristic) of its stance fraction
 *                           f = (aep0 - foot_x) / L, from threshold th over r3_width,
 *                           clipped to [0, r3]. ipsi: th = start - log_v * log2(v/v_ref);
 *                           contra: th = start - r3_contra_v * v (linear in v), clipped to
 *                           [r3_contra_min * r3, r3]: below th it moves the PEP back (an
 *                           addition: the paper leaves the bounds of its clipping function
 *                           open, and r3_contra_min = 0, the paper preset, is the plain
 *                           reading: the ramp from 0 up)
 *   4 ipsi rostral:         AEP += min((r4_gain + r4_v * v) * (foot_x - mid), r4_max),
 *                           zero while the sender is lifted (clipped in the positive
 *                           range only, as the paper says)
 * PEP = clamp(pep0 + s1 + s2 + s3, pep_min_x, AEP - min_step); AEP = aep0 + s4.
 * Rule 1 one tick ahead (r1_yield, an addition): a leg sees its neighbours' states of the
 * last tick, so two legs that reach their PEPs in the same tick would both lift before
 * either could inhibit the other (and stay in phase: the lockstep simulator aligns every
 * tick exactly). Each step sets sender_lifting when a sender whose rule 1 inhibits this
 * leg is about to lift: in stance, the gap between its foot and the PEP it
 * broadcast (foot_x - pep_x, m) closes within one tick, at the rate it closed in the last
 * tick (the foot moves back and the PEP of a leg whose partner moves through its stance
 * moves forward) but at least one tick of stance travel (v dt); the agent waits while that
 * holds, at most r1_yield ticks in a row (leg_agent.c). Between ipsilateral legs the caudal
 * one goes first (the direction of the paper's rule 1); between contralateral partners the
 * one further along goes first, so that the rule favours neither side: partner_gap is the gap
 * the partner broadcast last tick (m; WN_NO_GAP: it is not about to lift), and the agent waits
 * only if it is smaller than its own gap of that tick. Both partners compare the same two
 * numbers of the same tick (the partner's to the 0.1 mm of the bus), so that one of them
 * waits, and while both wait in stance the comparison stays the same. An exact
 * tie (a mirror-symmetric start) waits on neither side, as without the rule.
 * A neighbour must lift (neighbour_must_lift, for a held leg: leg_agent.c): in its power
 * stroke, its PEP at its most posterior position (its own pep_min_x, where no rule can hold it
 * back any longer: it says so in its frame, held_back) and its foot within one tick of stance
 * travel of it. stance_left: how long,
 * s, until the first such neighbour must lift, (foot_x - pep_x) / v, so that a return
 * stroke can hurry to land before it (leg_movement.c, an addition).
 * Units: metres, m/s, Q16; the band-pass time constants in Q16 ms.
 */
#include "walknet/coordination.h"

static int sender_in_stance(const wn_leg_state_t *s)
{
    return !s->swing && s->ground_contact;
}

static const wn_leg_state_t *entry(const wn_neighbour_table_t *nb, wn_leg_id_t id)
{
    if (id >= WN_LEG_COUNT || !nb->leg[id].valid) {
        return 0;
    }
    return &nb->leg[id].state;
}

/* Rule 1: the weight w (< 0: PEP back) while the sender swings or has no GC. */
static wn_q16_t rule1(wn_q16_t w, const wn_leg_state_t *s)
{
    return sender_in_stance(s) ? 0 : w;
}

/* Rule 2 input: the sender's position against its default PEP, gated by its GC. */
static wn_q16_t rule2_input(const wn_config_t *cfg, const wn_leg_state_t *s)
{
    if (s == 0 || !s->ground_contact) {
        return 0;
    }
    return wn_sub(s->foot_x, cfg->movement.pep_x);
}

static wn_q16_t rule2_output(wn_q16_t w, const wn_leg_state_t *s, wn_q16_t bp)
{
    if (s == 0 || !s->ground_contact) {
        return 0;
    }
    return wn_mul(w, wn_max(bp, 0));
}

/* NL characteristic: ramp of the stance fraction from the threshold over r3_width,
 * clipped to [lo, 1], times the largest shift. */
static wn_q16_t ramp(const wn_config_t *cfg, wn_q16_t gain, wn_q16_t foot_x, wn_q16_t th,
                     wn_q16_t lo)
{
    const wn_movement_params_t *m = &cfg->movement;
    wn_q16_t frac = wn_div(wn_sub(m->aep_x, foot_x), wn_sub(m->aep_x, m->pep_x));
    wn_q16_t r = wn_div(wn_sub(frac, th), cfg->coordination.r3_width);
    return wn_mul(gain, wn_clamp(r, lo, WN_Q16_ONE));
}

static wn_q16_t rule3_ipsi(const wn_config_t *cfg, wn_q16_t v, const wn_leg_state_t *s)
{
    const wn_coordination_params_t *c = &cfg->coordination;
    wn_q16_t th;
    if (!sender_in_stance(s)) {
        return 0;
    }
    th = wn_sub(c->r3_ipsi_start,
                wn_mul(c->r3_ipsi_log_v, wn_log2(wn_div(wn_max(v, c->v_min_log), c->v_ref))));
    return ramp(cfg, c->r3_ipsi, s->foot_x, th, 0);
}

static wn_q16_t rule3_contra(const wn_config_t *cfg, wn_q16_t v, const wn_leg_state_t *s)
{
    const wn_coordination_params_t *c = &cfg->coordination;
    wn_q16_t th;
    if (c->r3_contra == 0 || !sender_in_stance(s)) {
        return 0;
    }
    th = wn_sub(c->r3_contra_start, wn_mul(c->r3_contra_v, v));
    return ramp(cfg, c->r3_contra, s->foot_x, th, c->r3_contra_min);
}

static wn_q16_t rule4(const wn_config_t *cfg, wn_q16_t v, const wn_leg_state_t *s)
{
    const wn_coordination_params_t *c = &cfg->coordination;
    const wn_movement_params_t *m = &cfg->movement;
    wn_q16_t mid, off;
    if (!sender_in_stance(s)) {
        return 0;
    }
    /* mid-stroke = (aep + pep) / 2, rounded like the float model's 0.5 * (a + b) */
    mid = wn_mul(wn_add(m->aep_x, m->pep_x), WN_Q16_HALF);
    off = wn_mul(wn_add(c->r4_gain, wn_mul(c->r4_v, v)), wn_sub(s->foot_x, mid));
    return wn_min(off, c->r4_max);
}

/* Will the sender start its return stroke in this tick? (see the header comment); k is its
 * slot in the receiver's gap memory, travel one tick of stance travel (m). Returns its gap
 * (foot_x - pep_x as it broadcast them, m) if it will, or WN_NO_GAP if it does not or w, the
 * weight of the rule 1 it anticipates, is 0; the memory follows the sender all the same. */
static wn_q16_t sender_lift_gap(wn_coordination_t *c, int k, const wn_leg_state_t *s,
                                 wn_q16_t travel, wn_q16_t w)
{
    wn_q16_t gap, closing = travel;
    int seen = c->yield_seen[k];
    if (s == 0 || !sender_in_stance(s)) {
        c->yield_seen[k] = 0;
        return WN_NO_GAP;
    }
    gap = wn_sub(s->foot_x, s->pep_x);
    if (seen) {
        closing = wn_max(closing, wn_sub(c->yield_gap[k], gap));
    }
    c->yield_gap[k] = gap;
    c->yield_seen[k] = 1;
    return (w != 0 && gap <= closing) ? gap : WN_NO_GAP;
}

/* Is the neighbour s (0: none) held back as far as it can be: in its power stroke with its
 * PEP at its own most posterior position? It says so itself (HELD_BACK): its pep_min_x is its
 * own configuration, which need not be this leg's. */
static int held_back(const wn_leg_state_t *s)
{
    return s != 0 && sender_in_stance(s) && s->held_back;
}

/* Does the neighbour s have to start its return stroke now, whatever holds it? */
static int must_lift(const wn_leg_state_t *s, wn_q16_t travel)
{
    return held_back(s) && wn_sub(s->foot_x, s->pep_x) <= travel;
}

/* The smaller of gap, the stance travel left so far (m, -1: no neighbour held back yet), and
 * that of the neighbour s if it is held back, foot_x - pep_x, at least 0. */
static wn_q16_t nearer(wn_q16_t gap, const wn_leg_state_t *s)
{
    wn_q16_t g;
    if (!held_back(s)) {
        return gap;
    }
    g = wn_max(wn_sub(s->foot_x, s->pep_x), 0);
    return gap < 0 ? g : wn_min(gap, g);
}

/* stance_left (s, Q16): the travel left to the nearest held-back neighbour over v; -1 if none,
 * or v below 1 mm/s (a leg standing still has no stance to run out of). One divide for the
 * three neighbours: wn_div is monotonic in its dividend, so it is the smallest of theirs. */
static wn_q16_t stance_left(const wn_leg_state_t *cau, const wn_leg_state_t *ros,
                            const wn_leg_state_t *con, wn_q16_t v)
{
    const wn_q16_t gap = nearer(nearer(nearer(-1, cau), ros), con);
    return (gap < 0 || v < WN_Q16_MILLI(1)) ? -1 : wn_div(gap, v);
}

/* v dt, m: one tick of stance travel. In 32 bits (a 64-bit divide is a library call of about
 * 100 instructions on the M3): v clipped to [0, 100 m/s] and dt <= 100 ms keep v dt below
 * 2^30. */
static wn_q16_t tick_travel(const wn_config_t *cfg, wn_q16_t v)
{
    return (wn_max(wn_min(v, WN_Q16_INT(100)), 0) * (int32_t)cfg->movement.control_period_ms) / 1000;
}

/* Rule 1 one tick ahead from the caudal sender and the contralateral partner (their entries,
 * 0 if none): sender_lifting (the caudal one is about to lift) and partner_gap (the gap of a
 * partner about to lift, WN_NO_GAP: none). travel: v dt (tick_travel). */
static void senders_lifting(wn_coordination_t *c, const wn_config_t *cfg,
                            const wn_leg_state_t *cau, const wn_leg_state_t *con, wn_q16_t travel)
{
    const wn_coordination_params_t *p = &cfg->coordination;
    /* both senders every tick, so that each one's gap memory stays current */
    const wn_q16_t from_cau = sender_lift_gap(c, 0, cau, travel, p->r1_ipsi);
    const wn_q16_t from_con = sender_lift_gap(c, 1, con, travel, p->r1_contra);
    c->sender_lifting = (uint8_t)(p->r1_yield != 0 && from_cau != WN_NO_GAP);
    c->partner_gap = p->r1_yield != 0 ? from_con : WN_NO_GAP;
}

void wn_coordination_init(wn_coordination_t *c, const wn_config_t *cfg)
{
    int i;
    wn_bandpass_init(&c->bp_caudal);
    wn_bandpass_init(&c->bp_contra);
    for (i = 0; i < 4; i++) {
        c->shift[i] = 0;
    }
    for (i = 0; i < 2; i++) {
        c->yield_gap[i] = 0;
        c->yield_seen[i] = 0;
    }
    c->sender_lifting = 0;
    c->partner_gap = WN_NO_GAP;
    c->neighbour_must_lift = 0;
    c->stance_left = -1;
    c->pep_x = cfg->movement.pep_x;
    c->aep_x = cfg->movement.aep_x;
}

void wn_coordination_step(wn_coordination_t *c, const wn_config_t *cfg,
                          const wn_neighbour_table_t *nb, wn_q16_t v)
{
    const wn_coordination_params_t *p = &cfg->coordination;
    const uint16_t dt = cfg->movement.control_period_ms;
    const wn_leg_state_t *cau = entry(nb, wn_leg_caudal(cfg->leg));
    const wn_leg_state_t *ros = entry(nb, wn_leg_rostral(cfg->leg));
    const wn_leg_state_t *con = entry(nb, wn_leg_contralateral(cfg->leg));
    wn_q16_t s[4] = {0, 0, 0, 0};
    wn_q16_t bp_cau, bp_con, pep, travel;
    int i;

    /* The band-pass nets run every tick so that their state stays continuous; an
     * absent sender feeds 0 (no ground contact, no influence). */
    bp_cau = wn_bandpass_step(&c->bp_caudal, rule2_input(cfg, cau), p->bp_tau_low_ms,
                              p->bp_tau_high_ms, dt);
    bp_con = wn_bandpass_step(&c->bp_contra, rule2_input(cfg, con), p->bp_tau_low_ms,
                              p->bp_tau_high_ms, dt);
    if (cau != 0) {
        s[0] = wn_add(s[0], rule1(p->r1_ipsi, cau));
        s[1] = wn_add(s[1], rule2_output(p->r2_ipsi, cau, bp_cau));
    }
    if (con != 0) {
        s[0] = wn_add(s[0], rule1(p->r1_contra, con));
        s[1] = wn_add(s[1], rule2_output(p->r2_contra, con, bp_con));
        s[2] = wn_add(s[2], rule3_contra(cfg, v, con));
    }
    if (ros != 0) {
        s[0] = wn_add(s[0], rule1(p->r1_rostral, ros));
        s[2] = wn_add(s[2], rule3_ipsi(cfg, v, ros));
        s[3] = rule4(cfg, v, ros);
    }
    for (i = 0; i < 4; i++) {
        c->shift[i] = s[i];
    }
    travel = tick_travel(cfg, v);
    senders_lifting(c, cfg, cau, con, travel);
    c->neighbour_must_lift = (uint8_t)(must_lift(cau, travel) || must_lift(ros, travel) ||
                                       must_lift(con, travel));
    c->stance_left = stance_left(cau, ros, con, v);
    /* The paper clips influence 4 in the positive range only; its negative range is bounded
     * here by the workspace, so that no sender (a bad foot value, a very high v) can pull the
     * AEP behind the most posterior PEP and leave no stroke: AEP >= pep_min_x + min_step. */
    c->aep_x = wn_max(wn_add(cfg->movement.aep_x, s[3]), wn_add(p->pep_min_x, p->min_step));
    pep = wn_add(wn_add(wn_add(cfg->movement.pep_x, s[0]), s[1]), s[2]);
    c->pep_x = wn_min(wn_max(pep, p->pep_min_x), wn_sub(c->aep_x, p->min_step));
}
