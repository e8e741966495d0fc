/*
 * test_coordination.c - coordination mechanisms 1-4 (paper section 2, Fig 5).
 *
 * Each mechanism must shift the receiver's PEP/AEP in the right direction when the
 * right neighbour sends the right state, and not at all for the other neighbours
 * (e.g. rule 1 from L2 acts on L1, not on L3 or R1); invalid neighbours have no effect;
 * the PEP stays inside its clip.
 */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <stdio.h>
#include <string.h>

#include <cmocka.h>

#include "walknet/config.h"
#include "walknet/coordination.h"

#define MM(x) WN_Q16_MILLI(x)
static const wn_q16_t V_MID = WN_Q16_MILLI(120);

/* A leg in mid stance at x (m, Q16). */
static wn_leg_state_t stance_at(wn_q16_t x)
{
    wn_leg_state_t s;
    memset(&s, 0, sizeof(s));
    s.ground_contact = 1;
    s.foot_x = x;
    s.foot_z = MM(-110);
    s.pep_x = MM(-40);
    s.ms_since_touchdown = 1000;
    return s;
}

static wn_leg_state_t swinging(void)
{
    wn_leg_state_t s = stance_at(MM(-40));
    s.swing = 1;
    s.ground_contact = 0;
    s.foot_z = MM(-80);
    s.ms_since_touchdown = 1000;
    return s;
}

/* Every leg in neutral mid stance (no rule active but the weak rule 4 offset). */
static void neutral(wn_neighbour_table_t *nb)
{
    int i;
    memset(nb, 0, sizeof(*nb));
    for (i = 0; i < WN_LEG_COUNT; i++) {
        nb->leg[i].state = stance_at(MM(20));
        nb->leg[i].valid = 1;
    }
}

typedef struct {
    wn_config_t cfg;
    wn_coordination_t c;
} rx_t;

static void rx_init(rx_t *r, wn_leg_id_t leg)
{
    wn_config_default(&r->cfg, leg);
    wn_coordination_init(&r->c, &r->cfg);
}

/* Run n ticks with the table; return the PEP of the last tick. */
static wn_q16_t run(rx_t *r, const wn_neighbour_table_t *nb, int n, wn_q16_t v)
{
    int i;
    for (i = 0; i < n; i++) {
        wn_coordination_step(&r->c, &r->cfg, nb, v);
    }
    return r->c.pep_x;
}

/* Put one sender in the given state, run one tick, return the receiver's rule-3 shift. */
static wn_q16_t shift3_after(rx_t *r, wn_neighbour_table_t *nb, wn_leg_id_t sender,
                             wn_leg_state_t st)
{
    nb->leg[sender].state = st;
    run(r, nb, 1, V_MID);
    return r->c.shift[2];
}

static void test_neighbour_relations(void **state)
{
    (void)state;
    assert_int_equal(wn_leg_rostral(WN_LEG_L2), WN_LEG_L1);
    assert_int_equal(wn_leg_rostral(WN_LEG_L1), WN_LEG_COUNT);
    assert_int_equal(wn_leg_caudal(WN_LEG_R2), WN_LEG_R3);
    assert_int_equal(wn_leg_caudal(WN_LEG_R3), WN_LEG_COUNT);
    assert_int_equal(wn_leg_contralateral(WN_LEG_L3), WN_LEG_R3);
    assert_int_equal(wn_leg_contralateral(WN_LEG_R1), WN_LEG_L1);
    assert_string_equal(wn_leg_name(WN_LEG_R2), "R2");
    assert_string_equal(wn_leg_name(WN_LEG_COUNT), "??");
}

/* Rule 1: L2 swinging moves L1's PEP back (r1_ipsi, the paper's rostrally directed rule 1),
 * L3's (r1_rostral) and R2's (r1_contra, the two additions); R1 and R3 are not affected. */
static void test_rule1_neighbours_only(void **state)
{
    wn_neighbour_table_t base, nb;
    wn_leg_id_t rx;
    (void)state;
    neutral(&base);
    nb = base;
    nb.leg[WN_LEG_L2].state = swinging();
    for (rx = WN_LEG_L1; rx < WN_LEG_COUNT; rx++) {
        rx_t a, b;
        wn_q16_t pa, pb;
        rx_init(&a, rx);
        rx_init(&b, rx);
        pa = run(&a, &base, 50, V_MID);
        pb = run(&b, &nb, 50, V_MID);
        if (rx == WN_LEG_L1) {
            assert_true(pb < pa - MM(10));
            assert_true(b.c.shift[0] < 0);
        } else if (rx == WN_LEG_L3) {
            assert_int_equal(b.c.shift[0], b.cfg.coordination.r1_rostral);
            assert_int_equal(a.c.shift[0], 0);
        } else if (rx == WN_LEG_R2) {
            assert_int_equal(b.c.shift[0], b.cfg.coordination.r1_contra);
            assert_true(b.c.shift[0] < 0);
            assert_int_equal(a.c.shift[0], 0);
        } else if (rx != WN_LEG_L2) {
            /* R1, R3: L2 is no neighbour of theirs */
            assert_int_equal(b.c.shift[0], 0);
            assert_int_equal(a.c.shift[0], 0);
            assert_int_equal(pb, pa);
        }
    }
}

/* One tick of the receiver: is its caudal leg (sender_lifting) or its partner (partner_gap)
 * about to lift? */
static int lifting_after(rx_t *r, const wn_neighbour_table_t *nb, wn_q16_t v)
{
    wn_coordination_step(&r->c, &r->cfg, nb, v);
    return r->c.sender_lifting || r->c.partner_gap != WN_NO_GAP;
}

/* Rule 1 one tick ahead, asked once of a fresh receiver (no gap heard before). */
static int yield_once(wn_leg_id_t leg, const wn_neighbour_table_t *nb, wn_q16_t v,
                      uint8_t r1_yield, wn_q16_t r1_contra)
{
    rx_t r;
    rx_init(&r, leg);
    r.cfg.coordination.r1_yield = r1_yield;
    r.cfg.coordination.r1_contra = r1_contra;
    return lifting_after(&r, nb, v);
}
#define YIELD1(leg, nb, v) yield_once(leg, nb, v, 1, WN_Q16_MILLI(-30))

/* Rule 1 one tick ahead: a sender in stance whose gap to its broadcast PEP closes within one
 * tick is about to lift (with no gap heard before: one tick of stance travel, v dt = 1.2 mm
 * at 0.12 m/s); its rostral neighbour and its partner on either side hear it (whether the
 * partner waits is the agent's comparison of the two overshoots, test_agent.c). */
static void test_rule1_yield_priority(void **state)
{
    wn_neighbour_table_t nb;
    wn_leg_state_t near = stance_at(MM(-39)), far = stance_at(MM(-38)); /* PEP -40 mm */
    (void)state;
    neutral(&nb);
    nb.leg[WN_LEG_L2].state = near;
    assert_int_equal(YIELD1(WN_LEG_R2, &nb, V_MID), 1); /* the partner */
    assert_int_equal(YIELD1(WN_LEG_L1, &nb, V_MID), 1); /* caudal before rostral */
    assert_int_equal(YIELD1(WN_LEG_L3, &nb, V_MID), 0); /* L2 is L3's rostral leg */
    assert_int_equal(YIELD1(WN_LEG_R1, &nb, V_MID), 0); /* no neighbour of R1 */
    {
        /* the partner's gap as it broadcast it: 1 mm */
        rx_t r;
        rx_init(&r, WN_LEG_R2);
        r.cfg.coordination.r1_yield = 1;
        (void)lifting_after(&r, &nb, V_MID);
        assert_int_equal(r.c.sender_lifting, 0);
        assert_int_equal(r.c.partner_gap, wn_sub(near.foot_x, near.pep_x));
    }
    /* the same on the right: its partner and its rostral neighbour hear it */
    neutral(&nb);
    nb.leg[WN_LEG_R2].state = near;
    assert_int_equal(YIELD1(WN_LEG_L2, &nb, V_MID), 1);
    assert_int_equal(YIELD1(WN_LEG_R1, &nb, V_MID), 1);
    /* one tick of travel and no more; faster walking looks further ahead */
    nb.leg[WN_LEG_R2].state = far;
    assert_int_equal(YIELD1(WN_LEG_R1, &nb, V_MID), 0);
    assert_int_equal(YIELD1(WN_LEG_R1, &nb, WN_Q16_MILLI(250)), 1);
    /* a sender already in its return stroke is rule 1 proper, not this; silent: nothing */
    nb.leg[WN_LEG_R2].state = swinging();
    assert_int_equal(YIELD1(WN_LEG_R1, &nb, V_MID), 0);
    nb.leg[WN_LEG_R2].state = near;
    nb.leg[WN_LEG_R2].valid = 0;
    assert_int_equal(YIELD1(WN_LEG_R1, &nb, V_MID), 0);
    /* off by its flag, and with the weight of the rule it anticipates */
    nb.leg[WN_LEG_R2].valid = 1;
    assert_int_equal(yield_once(WN_LEG_R1, &nb, V_MID, 0, WN_Q16_MILLI(-30)), 0);
    neutral(&nb);
    nb.leg[WN_LEG_L2].state = near;
    assert_int_equal(yield_once(WN_LEG_R2, &nb, V_MID, 1, 0), 0);
}

/* The gap closes faster than the foot travels when the sender's PEP moves forward too (its
 * own partner moving through its stance, rule 3): the rate of the last tick counts. */
static void test_rule1_yield_follows_the_gap(void **state)
{
    wn_neighbour_table_t nb;
    rx_t r;
    wn_leg_state_t s = stance_at(MM(-36)); /* gap 4 mm */
    (void)state;
    neutral(&nb);
    rx_init(&r, WN_LEG_R1);
    nb.leg[WN_LEG_R2].state = s;
    assert_int_equal(lifting_after(&r, &nb, V_MID), 0);
    s.foot_x = MM(-37);
    s.pep_x = MM(-39); /* gap 2 mm, closing 2 mm a tick: it lifts in the next */
    nb.leg[WN_LEG_R2].state = s;
    assert_int_equal(lifting_after(&r, &nb, V_MID), 1);
    /* the same gap seen first, or after a tick in which the sender was silent: v dt only */
    rx_init(&r, WN_LEG_R1);
    assert_int_equal(lifting_after(&r, &nb, V_MID), 0);
    rx_init(&r, WN_LEG_R1);
    nb.leg[WN_LEG_R2].state = stance_at(MM(-36));
    (void)lifting_after(&r, &nb, V_MID);
    nb.leg[WN_LEG_R2].valid = 0;
    (void)lifting_after(&r, &nb, V_MID);
    nb.leg[WN_LEG_R2].valid = 1;
    nb.leg[WN_LEG_R2].state = s;
    assert_int_equal(lifting_after(&r, &nb, V_MID), 0);
}

/* Rule 2: a touchdown of L3 (GC on, foot at the AEP) moves L2's PEP forward for a
 * window, then the influence decays; R3 touching down does it contralaterally for L3. */
static void test_rule2_pulse_after_touchdown(void **state)
{
    wn_neighbour_table_t nb;
    rx_t a, ctl;
    int k, peak_k = -1;
    wn_q16_t peak = 0, base;
    (void)state;
    neutral(&nb);
    nb.leg[WN_LEG_L3].state = swinging();
    rx_init(&a, WN_LEG_L2);
    rx_init(&ctl, WN_LEG_L2);
    run(&a, &nb, 100, V_MID); /* settle with L3 in the air */
    nb.leg[WN_LEG_L3].state = stance_at(MM(40));
    base = MM(-40);
    for (k = 0; k < 100; k++) {
        /* the sender moves back at v after touchdown */
        nb.leg[WN_LEG_L3].state.foot_x = MM(40) - (wn_q16_t)(k * 78); /* ~0.12 m/s */
        run(&a, &nb, 1, V_MID);
        if (a.c.shift[1] > peak) {
            peak = a.c.shift[1];
            peak_k = k;
        }
    }
    assert_true(peak > MM(5));           /* a real forward shift */
    assert_true(peak_k > 2 && peak_k < 60); /* a delayed pulse, not a step */
    assert_true(a.c.shift[1] < peak / 4);   /* and it ends */
    (void)ctl;
    (void)base;
    {
        /* contralateral: R3 -> L3 */
        rx_t h;
        wn_q16_t best = 0;
        neutral(&nb);
        nb.leg[WN_LEG_R3].state = swinging();
        rx_init(&h, WN_LEG_L3);
        run(&h, &nb, 100, V_MID);
        nb.leg[WN_LEG_R3].state = stance_at(MM(40));
        for (k = 0; k < 40; k++) {
            run(&h, &nb, 1, V_MID);
            best = wn_max(best, h.c.shift[1]);
        }
        assert_true(best > MM(2));
    }
    {
        /* not from the rostral leg: L1 touching down does nothing to L2's rule 2
         * (compared with a control receiver whose L1 stays in stance) */
        rx_t m, c;
        wn_neighbour_table_t nc;
        neutral(&nb);
        nc = nb;
        nb.leg[WN_LEG_L1].state = swinging();
        rx_init(&m, WN_LEG_L2);
        rx_init(&c, WN_LEG_L2);
        run(&m, &nb, 100, V_MID);
        run(&c, &nc, 100, V_MID);
        nb.leg[WN_LEG_L1].state = stance_at(MM(40));
        nc.leg[WN_LEG_L1].state = stance_at(MM(40));
        for (k = 0; k < 40; k++) {
            run(&m, &nb, 1, V_MID);
            run(&c, &nc, 1, V_MID);
            assert_int_equal(m.c.shift[1], c.c.shift[1]);
            /* no pulse: at most the band-pass dead band (a few LSB) times the gains */
            assert_true(m.c.shift[1] < MM(1) / 5);
        }
    }
}

/* Rule 3: L1 late in its stance moves L2's PEP forward; the further back, the more;
 * zero while L1 is lifted; nothing for L1 from L2 (wrong direction). */
static void test_rule3_ipsi(void **state)
{
    wn_neighbour_table_t nb;
    rx_t a;
    wn_q16_t early, late, lifted;
    (void)state;
    neutral(&nb);
    nb.leg[WN_LEG_R2].state = swinging(); /* keep contralateral rule 3 out of shift 2 */
    rx_init(&a, WN_LEG_L2);
    early = shift3_after(&a, &nb, WN_LEG_L1, stance_at(MM(30)));
    late = shift3_after(&a, &nb, WN_LEG_L1, stance_at(MM(-35)));
    lifted = shift3_after(&a, &nb, WN_LEG_L1, swinging());
    assert_true(late > early);
    assert_true(late > MM(10));
    assert_int_equal(lifted, 0);
    assert_true(late <= a.cfg.coordination.r3_ipsi); /* clipped */
    {
        /* L1 has no rostral leg: L2 late in its stance changes nothing (against a control
         * with L2 in mid stance; R1's contralateral rule 3 is the same for both) */
        rx_t f, g;
        wn_neighbour_table_t nc = nb;
        rx_init(&f, WN_LEG_L1);
        rx_init(&g, WN_LEG_L1);
        nb.leg[WN_LEG_L2].state = stance_at(MM(-35));
        nc.leg[WN_LEG_L2].state = stance_at(MM(20));
        run(&f, &nb, 1, V_MID);
        run(&g, &nc, 1, V_MID);
        assert_int_equal(f.c.shift[2], g.c.shift[2]);
    }
}

/* Rule 3 threshold depends on v: the same sender position gives a larger shift at a
 * higher speed (threshold earlier in the stance). */
static void test_rule3_speed_dependence(void **state)
{
    wn_neighbour_table_t nb;
    rx_t slow, fast;
    (void)state;
    neutral(&nb);
    nb.leg[WN_LEG_L1].state = stance_at(MM(-5));
    nb.leg[WN_LEG_R2].state = swinging(); /* keep contralateral rule 3 out */
    rx_init(&slow, WN_LEG_L2);
    rx_init(&fast, WN_LEG_L2);
    run(&slow, &nb, 1, WN_Q16_MILLI(30));
    run(&fast, &nb, 1, WN_Q16_MILLI(250));
    assert_true(fast.c.shift[2] > slow.c.shift[2]);
}

/* Contralateral rule 3: R1 in late stance moves L1's PEP forward, and R2 L2's (section 2:
 * influence 3 acts between contralateral legs of every segment); a lifted sender has none. */
static void test_rule3_contra(void **state)
{
    wn_neighbour_table_t nb;
    rx_t f, m;
    (void)state;
    neutral(&nb);
    nb.leg[WN_LEG_R1].state = stance_at(MM(-30));
    nb.leg[WN_LEG_R2].state = stance_at(MM(-30));
    rx_init(&f, WN_LEG_L1);
    rx_init(&m, WN_LEG_L2);
    nb.leg[WN_LEG_L1].state = swinging(); /* L2's rostral leg lifted: no ipsi rule 3 */
    run(&f, &nb, 1, V_MID);
    run(&m, &nb, 1, V_MID);
    assert_true(f.c.shift[2] > MM(10));
    assert_true(m.c.shift[2] > MM(10));
    nb.leg[WN_LEG_R2].state = swinging();
    run(&m, &nb, 1, V_MID);
    assert_int_equal(m.c.shift[2], 0);
}

/* The lower branch of the contralateral rule 3 (r3_contra_min): R1 early in its stance
 * moves L1's PEP back, at most by -r3_contra_min * r3_contra; the shift rises with R1's travel through the
 * threshold to the forward clip; a lifted R1 gives none (its rule 1 acts then). */
static void test_rule3_contra_holds_back_early(void **state)
{
    wn_neighbour_table_t nb;
    rx_t f;
    wn_q16_t early, mid, late;
    const wn_q16_t r3 = WN_Q16_MILLI(30);
    (void)state;
    neutral(&nb);
    nb.leg[WN_LEG_L2].state = swinging(); /* keep rule 2 from L2 out, rule 1 is in shift 0 */
    rx_init(&f, WN_LEG_L1);
    assert_int_equal(f.cfg.coordination.r3_contra, r3);
    early = shift3_after(&f, &nb, WN_LEG_R1, stance_at(MM(40))); /* just touched down */
    mid = shift3_after(&f, &nb, WN_LEG_R1, stance_at(MM(0)));
    late = shift3_after(&f, &nb, WN_LEG_R1, stance_at(MM(-38)));
    assert_true(early < 0);
    /* f = 0 is more than r3_width below the threshold 0.26: at the lower clip */
    assert_int_equal(early, wn_mul(f.cfg.coordination.r3_contra_min, r3));
    assert_true(mid > early && late > mid);
    assert_int_equal(late, r3);
    assert_int_equal(shift3_after(&f, &nb, WN_LEG_R1, swinging()), 0);
    /* rule 1 from both: L2 (r1_ipsi) and now R1 (r1_contra) */
    assert_int_equal(f.c.shift[0], f.cfg.coordination.r1_ipsi + f.cfg.coordination.r1_contra);
}

/* Rule 4: the AEP of L2 follows L1's foot; the positive shift is clipped. */
static void test_rule4_targeting(void **state)
{
    wn_neighbour_table_t nb;
    rx_t a;
    wn_q16_t back, front;
    (void)state;
    neutral(&nb);
    rx_init(&a, WN_LEG_L2);
    nb.leg[WN_LEG_L1].state = stance_at(MM(-30));
    run(&a, &nb, 1, 0);
    back = a.c.aep_x;
    nb.leg[WN_LEG_L1].state = stance_at(MM(30));
    run(&a, &nb, 1, 0);
    front = a.c.aep_x;
    assert_true(front > back);
    assert_true(back < a.cfg.movement.aep_x);
    nb.leg[WN_LEG_L1].state = stance_at(MM(3000)); /* absurd: must clip */
    run(&a, &nb, 1, WN_Q16_INT(5));
    assert_int_equal(a.c.aep_x, a.cfg.movement.aep_x + a.cfg.coordination.r4_max);
    {
        rx_t f; /* L1 has no rostral leg: AEP stays at the default */
        rx_init(&f, WN_LEG_L1);
        run(&f, &nb, 1, V_MID);
        assert_int_equal(f.c.aep_x, f.cfg.movement.aep_x);
    }
}

/* Invalid neighbours have no influence at all. */
static void test_invalid_no_effect(void **state)
{
    wn_neighbour_table_t nb;
    wn_leg_id_t rx;
    int i;
    (void)state;
    for (rx = WN_LEG_L1; rx < WN_LEG_COUNT; rx++) {
        rx_t a;
        neutral(&nb);
        for (i = 0; i < WN_LEG_COUNT; i++) {
            nb.leg[i].state = (i % 2) ? swinging() : stance_at(MM(-38));
            nb.leg[i].valid = 0;
        }
        rx_init(&a, rx);
        run(&a, &nb, 50, V_MID);
        for (i = 0; i < 4; i++) {
            assert_int_equal(a.c.shift[i], 0);
        }
        assert_int_equal(a.c.pep_x, a.cfg.movement.pep_x);
        assert_int_equal(a.c.aep_x, a.cfg.movement.aep_x);
    }
}

/* Clipping: PEP never below pep_min_x nor above AEP - min_step. */
static void test_clipping(void **state)
{
    wn_neighbour_table_t nb;
    rx_t a;
    (void)state;
    neutral(&nb);
    rx_init(&a, WN_LEG_L2);
    a.cfg.coordination.r1_ipsi = MM(-500);
    nb.leg[WN_LEG_L3].state = swinging();
    run(&a, &nb, 5, V_MID);
    assert_int_equal(a.c.pep_x, a.cfg.coordination.pep_min_x);
    rx_init(&a, WN_LEG_L2);
    a.cfg.coordination.r3_ipsi = MM(500);
    nb.leg[WN_LEG_L1].state = stance_at(MM(-39));
    nb.leg[WN_LEG_L3].state = stance_at(MM(0));
    run(&a, &nb, 5, V_MID);
    assert_int_equal(a.c.pep_x, a.c.aep_x - a.cfg.coordination.min_step);
}

/* R2's three neighbours: rostral, caudal, contralateral. */
static const wn_leg_id_t R2_NEIGHBOURS[] = {WN_LEG_R1, WN_LEG_R3, WN_LEG_L2};

/* a receiver R2 with the default config; returns its most posterior PEP, pep_min_x */
static wn_q16_t r2_receiver(rx_t *a)
{
    rx_init(a, WN_LEG_R2);
    return a->cfg.coordination.pep_min_x;
}

/* neighbour_must_lift: a neighbour (caudal, rostral or contralateral) in stance whose PEP is
 * at its most posterior position (it says so: held_back) and whose foot is within one tick of
 * stance travel (v dt) of it; not one whose PEP is above its limit, whose foot is further
 * ahead, that swings, or that is no neighbour. */
static void test_neighbour_must_lift(void **state)
{
    const wn_q16_t travel = V_MID * 10 / 1000; /* v dt at 10 ms */
    wn_neighbour_table_t nb;
    rx_t a;
    const wn_q16_t lim = r2_receiver(&a);
    int i;
    (void)state;
    for (i = 0; i < 3; i++) {
        neutral(&nb);
        nb.leg[R2_NEIGHBOURS[i]].state.pep_x = lim;
        nb.leg[R2_NEIGHBOURS[i]].state.held_back = 1;
        nb.leg[R2_NEIGHBOURS[i]].state.foot_x = lim + travel;
        wn_coordination_step(&a.c, &a.cfg, &nb, V_MID);
        assert_int_equal(a.c.neighbour_must_lift, 1);
        nb.leg[R2_NEIGHBOURS[i]].state.foot_x = lim + travel + MM(1);
        wn_coordination_step(&a.c, &a.cfg, &nb, V_MID);
        assert_int_equal(a.c.neighbour_must_lift, 0);
        nb.leg[R2_NEIGHBOURS[i]].state.foot_x = lim;
        nb.leg[R2_NEIGHBOURS[i]].state.pep_x = lim + MM(1);
        nb.leg[R2_NEIGHBOURS[i]].state.held_back = 0;
        wn_coordination_step(&a.c, &a.cfg, &nb, V_MID);
        assert_int_equal(a.c.neighbour_must_lift, 0);
        nb.leg[R2_NEIGHBOURS[i]].state = swinging();
        nb.leg[R2_NEIGHBOURS[i]].state.pep_x = lim;
        nb.leg[R2_NEIGHBOURS[i]].state.held_back = 1;
        nb.leg[R2_NEIGHBOURS[i]].state.foot_x = lim;
        wn_coordination_step(&a.c, &a.cfg, &nb, V_MID);
        assert_int_equal(a.c.neighbour_must_lift, 0);
    }
    neutral(&nb); /* L1 and L3 are no neighbours of R2 */
    nb.leg[WN_LEG_L1].state.pep_x = nb.leg[WN_LEG_L3].state.pep_x = lim;
    nb.leg[WN_LEG_L1].state.held_back = nb.leg[WN_LEG_L3].state.held_back = 1;
    nb.leg[WN_LEG_L1].state.foot_x = nb.leg[WN_LEG_L3].state.foot_x = lim;
    wn_coordination_step(&a.c, &a.cfg, &nb, V_MID);
    assert_int_equal(a.c.neighbour_must_lift, 0);
}

/* stance_left: the time until the soonest neighbour held back at pep_min_x must lift,
 * (foot_x - pep_x) / v; -1 when none is held back so far, when it swings, or at v = 0. */
static void test_stance_left(void **state)
{
    rx_t a;
    const wn_q16_t lim = r2_receiver(&a);
    wn_neighbour_table_t nb;
    wn_q16_t want;
    int i;
    (void)state;
    for (i = 0; i < 3; i++) {
        neutral(&nb);
        wn_coordination_step(&a.c, &a.cfg, &nb, V_MID);
        assert_int_equal(a.c.stance_left, -1);
        nb.leg[R2_NEIGHBOURS[i]].state.pep_x = lim;
        nb.leg[R2_NEIGHBOURS[i]].state.held_back = 1;
        nb.leg[R2_NEIGHBOURS[i]].state.foot_x = lim + MM(22);
        wn_coordination_step(&a.c, &a.cfg, &nb, V_MID);
        want = wn_div(MM(22), V_MID);
        assert_true(wn_abs(a.c.stance_left - want) <= 1);
        /* the foot already behind the PEP: it must lift now */
        nb.leg[R2_NEIGHBOURS[i]].state.foot_x = lim - MM(3);
        wn_coordination_step(&a.c, &a.cfg, &nb, V_MID);
        assert_int_equal(a.c.stance_left, 0);
        /* standing still: no stance runs out */
        wn_coordination_step(&a.c, &a.cfg, &nb, 0);
        assert_int_equal(a.c.stance_left, -1);
        /* a PEP not yet at the limit can still be held back: no hurry for it */
        nb.leg[R2_NEIGHBOURS[i]].state.pep_x = lim + MM(1);
        nb.leg[R2_NEIGHBOURS[i]].state.held_back = 0;
        wn_coordination_step(&a.c, &a.cfg, &nb, V_MID);
        assert_int_equal(a.c.stance_left, -1);
        nb.leg[R2_NEIGHBOURS[i]].state = swinging();
        nb.leg[R2_NEIGHBOURS[i]].state.pep_x = lim;
        nb.leg[R2_NEIGHBOURS[i]].state.held_back = 1;
        wn_coordination_step(&a.c, &a.cfg, &nb, V_MID);
        assert_int_equal(a.c.stance_left, -1);
    }
    /* two at the limit: the sooner one counts */
    neutral(&nb);
    nb.leg[WN_LEG_R1].state.pep_x = nb.leg[WN_LEG_L2].state.pep_x = lim;
    nb.leg[WN_LEG_R1].state.held_back = nb.leg[WN_LEG_L2].state.held_back = 1;
    nb.leg[WN_LEG_R1].state.foot_x = lim + MM(30);
    nb.leg[WN_LEG_L2].state.foot_x = lim + MM(10);
    wn_coordination_step(&a.c, &a.cfg, &nb, V_MID);
    assert_true(wn_abs(a.c.stance_left - wn_div(MM(10), V_MID)) <= 1);
    /* L1 and L3 are no neighbours of R2 */
    neutral(&nb);
    nb.leg[WN_LEG_L1].state.pep_x = nb.leg[WN_LEG_L3].state.pep_x = lim;
    nb.leg[WN_LEG_L1].state.held_back = nb.leg[WN_LEG_L3].state.held_back = 1;
    nb.leg[WN_LEG_L1].state.foot_x = nb.leg[WN_LEG_L3].state.foot_x = lim;
    wn_coordination_step(&a.c, &a.cfg, &nb, V_MID);
    assert_int_equal(a.c.stance_left, -1);
}

/* A neighbour's limit is its own: one configured with a PEP limit 10 mm in front of this
 * leg's is held back there (it says so), and one whose PEP is behind this leg's limit but not
 * at its own is not. The receiver never compares with its own pep_min_x. */
static void test_held_back_is_the_senders_own(void **state)
{
    rx_t a;
    const wn_q16_t lim = r2_receiver(&a);
    wn_neighbour_table_t nb;
    (void)state;
    neutral(&nb);
    nb.leg[WN_LEG_R3].state.pep_x = lim + MM(10);
    nb.leg[WN_LEG_R3].state.foot_x = lim + MM(10);
    nb.leg[WN_LEG_R3].state.held_back = 1;
    wn_coordination_step(&a.c, &a.cfg, &nb, V_MID);
    assert_int_equal(a.c.neighbour_must_lift, 1);
    assert_int_equal(a.c.stance_left, 0);
    nb.leg[WN_LEG_R3].state.pep_x = lim - MM(5);
    nb.leg[WN_LEG_R3].state.foot_x = lim - MM(5);
    nb.leg[WN_LEG_R3].state.held_back = 0;
    wn_coordination_step(&a.c, &a.cfg, &nb, V_MID);
    assert_int_equal(a.c.neighbour_must_lift, 0);
    assert_int_equal(a.c.stance_left, -1);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_neighbour_relations),
        cmocka_unit_test(test_held_back_is_the_senders_own),
        cmocka_unit_test(test_rule1_neighbours_only),
        cmocka_unit_test(test_rule1_yield_priority),
        cmocka_unit_test(test_rule1_yield_follows_the_gap),
        cmocka_unit_test(test_rule2_pulse_after_touchdown),
        cmocka_unit_test(test_rule3_ipsi),
        cmocka_unit_test(test_rule3_speed_dependence),
        cmocka_unit_test(test_rule3_contra),
        cmocka_unit_test(test_rule3_contra_holds_back_early),
        cmocka_unit_test(test_rule4_targeting),
        cmocka_unit_test(test_invalid_no_effect),
        cmocka_unit_test(test_clipping),
        cmocka_unit_test(test_neighbour_must_lift),
        cmocka_unit_test(test_stance_left),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
