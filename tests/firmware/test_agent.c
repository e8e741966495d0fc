/*
 * test_agent.c - one leg agent (agent.h, paper Figs 4a, 5).
 *
 * Behaviour with an ideal plant (joint angles = last joint targets, ground contact at
 * or below -stance_height + 0.5 mm): the leg oscillates between AEP and PEP; the first
 * step starts from the sensors (ground -> power stroke, air -> return stroke); with
 * walk = 0 a swing in progress finishes and the leg then stands.
 * Against the float model (tools/vectors/agent.py): the recorded inputs are replayed
 * open loop and the C outputs compared tick by tick. Bounds: the swing flag equals the
 * model's except within +-1 tick of a model transition; PEP/AEP within 64 LSB (1 mm /
 * 1000) away from transitions; the tarsus target within 64 LSB; the foot that the C joint
 * targets give within 1 mm of the float target; joint targets within 15 mrad (the
 * leg is redundant: the two MMC nets may pick slightly different postures).
 */
#include <math.h>
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include <cmocka.h>

#include "walknet/agent.h"
#include "vectors/agent_vectors.h"

#define MM(x) WN_Q16_MILLI(x)

typedef struct {
    wn_agent_t a;
    wn_q16_t q[WN_JOINTS];
    wn_ms_t now;
} leg_t;

static void leg_start(leg_t *l, wn_leg_id_t id, int x_mm, int z_mm)
{
    wn_config_t cfg;
    wn_mmc_t m;
    wn_vec2_t t;
    wn_config_default(&cfg, id);
    wn_agent_init(&l->a, &cfg);
    t.x = MM(x_mm);
    t.z = MM(z_mm);
    wn_mmc_init(&m, &cfg.geometry, cfg.geometry.q_rest);
    (void)wn_mmc_inverse(&m, &cfg.geometry, t, 200, 1, l->q);
    l->now = 0;
}

/* One tick of the ideal plant with the given neighbour table. */
static wn_agent_output_t leg_tick_nb(leg_t *l, int walk, int speed_mm_s,
                                     const wn_neighbour_table_t *nb)
{
    wn_sensors_t s;
    wn_body_command_t cmd;
    wn_agent_output_t out;
    wn_vec2_t foot = wn_dk_foot(&l->a.cfg.geometry, l->q);
    memcpy(s.joint_angle, l->q, sizeof(s.joint_angle));
    s.ground_contact = foot.z <= -l->a.cfg.movement.stance_height + MM(1) / 2;
    cmd.walk = (uint8_t)walk;
    cmd.speed = MM(speed_mm_s);
    wn_agent_step(&l->a, l->now, &s, &cmd, nb, &out);
    memcpy(l->q, out.joint_target, sizeof(l->q));
    l->now += l->a.cfg.movement.control_period_ms;
    return out;
}

/* One tick alone (no neighbour heard). */
static wn_agent_output_t leg_tick(leg_t *l, int walk, int speed_mm_s)
{
    wn_neighbour_table_t nb;
    memset(&nb, 0, sizeof(nb));
    return leg_tick_nb(l, walk, speed_mm_s, &nb);
}

static void test_oscillates_between_aep_and_pep(void **state)
{
    leg_t l;
    int k, lo = 0, td = 0, last = 0;
    wn_q16_t xmin = WN_Q16_MAX, xmax = WN_Q16_MIN;
    (void)state;
    leg_start(&l, WN_LEG_L1, 0, -110);
    for (k = 0; k < 1000; k++) {
        wn_agent_output_t o = leg_tick(&l, 1, 100);
        if (k > 200) {
            xmin = wn_min(xmin, o.own.foot_x);
            xmax = wn_max(xmax, o.own.foot_x);
        }
        if (o.own.swing && !last) {
            lo++;
            /* the swing starts at the PEP */
            assert_true(wn_abs(o.own.foot_x - o.own.pep_x) < MM(2));
        }
        if (!o.own.swing && last) {
            td++;
            /* the stance starts at the AEP, on the ground */
            assert_true(wn_abs(o.own.foot_x - o.aep_x) < MM(2));
            assert_true(o.own.ground_contact);
        }
        last = o.own.swing;
    }
    /* 10 s at 0.1 m/s, L = 0.08 m: period ~ 0.8 s + swing ~ 0.27 s -> ~9 steps */
    assert_true(lo >= 7 && lo <= 12);
    assert_true(td >= 7);
    assert_true(l.a.steps == (uint32_t)td);
    assert_true(xmin > MM(-42) && xmin < MM(-38));
    assert_true(xmax > MM(38) && xmax < MM(42));
}

static void test_starts_from_sensors(void **state)
{
    leg_t g, air;
    wn_agent_output_t og, oa;
    (void)state;
    leg_start(&g, WN_LEG_R2, 0, -110);
    leg_start(&air, WN_LEG_R2, -20, -80);
    og = leg_tick(&g, 1, 100);
    oa = leg_tick(&air, 1, 100);
    assert_int_equal(og.own.swing, 0);
    assert_int_equal(oa.own.swing, 1);
    assert_true(oa.foot_target.z > MM(-81)); /* keeps lifting / moving, not dropping */
}

static void test_walk_off_finishes_swing_then_stands(void **state)
{
    leg_t l;
    wn_agent_output_t o;
    int k, swung = 0;
    wn_q16_t x_before;
    (void)state;
    leg_start(&l, WN_LEG_L3, -30, -110);
    /* walk until the leg is in a swing */
    for (k = 0; k < 300; k++) {
        o = leg_tick(&l, 1, 100);
        if (o.own.swing) {
            break;
        }
    }
    assert_int_equal(o.own.swing, 1);
    /* walk off: the swing finishes ... */
    for (k = 0; k < 100; k++) {
        o = leg_tick(&l, 0, 100);
        swung |= o.own.swing;
        if (!o.own.swing) {
            break;
        }
    }
    assert_true(swung);
    assert_int_equal(o.own.swing, 0);
    assert_int_equal(o.own.ground_contact, 1);
    /* ... then the leg holds: no new swing, the foot does not move */
    x_before = o.own.foot_x;
    for (k = 0; k < 500; k++) {
        o = leg_tick(&l, 0, 100);
        assert_int_equal(o.own.swing, 0);
    }
    assert_true(wn_abs(o.own.foot_x - x_before) < MM(1));
    /* ms_since_touchdown saturates */
    for (k = 0; k < 7000; k++) {
        o = leg_tick(&l, 0, 100);
    }
    assert_int_equal(o.own.ms_since_touchdown, WN_MS_SINCE_TOUCHDOWN_MAX);
}

/* A leg held on the ground as it starts its return stroke (its servos do not follow:
 * Fig 7a's interrupted leg) does not take the contact it never lost for a touchdown. With
 * no neighbour that must lift it keeps trying for the whole hold (its return stroke goes on
 * inhibiting its neighbours) and swings the moment it is let go. */
static void test_held_leg_keeps_trying_and_swings_once_released(void **state)
{
    leg_t l;
    wn_q16_t held[WN_JOINTS];
    int k, left = 0, touchdown = -1;
    wn_agent_output_t o;
    (void)state;
    leg_start(&l, WN_LEG_R2, -35, -110);
    for (k = 0; k < 200; k++) { /* walk until it lifts off; hold it where it stood */
        memcpy(held, l.q, sizeof(held));
        o = leg_tick(&l, 1, 120);
        if (o.own.swing) {
            break;
        }
    }
    assert_int_equal(o.own.swing, 1);
    for (k = 1; k <= 80; k++) { /* 0.8 s held: the joints stay, the foot stays on the ground */
        memcpy(l.q, held, sizeof(held));
        o = leg_tick(&l, 1, 120);
        assert_int_equal(o.own.ground_contact, 1);
        assert_int_equal(o.own.swing, 1); /* still trying, longer than BLOCKED_SWING_MS */
    }
    for (k = 0; k < 100 && touchdown < 0; k++) { /* released */
        o = leg_tick(&l, 1, 120);
        left |= !o.own.ground_contact;
        if (!o.own.swing) {
            touchdown = k;
        }
    }
    assert_true(left);                     /* it lifted at once ... */
    assert_true(touchdown > 0 && touchdown < 60); /* ... and ended its swing by a touchdown */
    assert_true(o.own.foot_x > MM(20));    /* ahead, near the AEP: a real step */
}

/* The same held leg gives its return stroke up once a neighbour must lift (its PEP at the
 * most posterior position, its foot there: coordination.c), so that the neighbour steps on
 * a leg that supports the body; not before min_swing_ms (100 ms) of trying, and it does not
 * flap back into a return stroke while it is held. Released, it walks on. */
static void test_held_leg_gives_way_to_a_neighbour_that_must_lift(void **state)
{
    leg_t l;
    wn_neighbour_table_t nb;
    wn_q16_t held[WN_JOINTS];
    int k, touchdowns = 0, last, gave_up = -1;
    wn_agent_output_t o;
    (void)state;
    leg_start(&l, WN_LEG_R2, -35, -110);
    for (k = 0; k < 200; k++) {
        memcpy(held, l.q, sizeof(held));
        o = leg_tick(&l, 1, 120);
        if (o.own.swing) {
            break;
        }
    }
    assert_int_equal(o.own.swing, 1);
    memset(&nb, 0, sizeof(nb)); /* L2 in stance at its most posterior PEP, about to lift */
    nb.leg[WN_LEG_L2].valid = 1;
    nb.leg[WN_LEG_L2].state.ground_contact = 1;
    nb.leg[WN_LEG_L2].state.pep_x = l.a.cfg.coordination.pep_min_x;
    nb.leg[WN_LEG_L2].state.foot_x = l.a.cfg.coordination.pep_min_x;
    nb.leg[WN_LEG_L2].state.held_back = 1;
    nb.leg[WN_LEG_L2].state.foot_z = MM(-110);
    for (k = 1; k <= 80; k++) { /* 0.8 s held */
        memcpy(l.q, held, sizeof(held));
        o = leg_tick_nb(&l, 1, 120, &nb);
        assert_int_equal(o.own.ground_contact, 1);
        if (!o.own.swing && gave_up < 0) {
            gave_up = k;
        }
        if (gave_up > 0) {
            assert_int_equal(o.own.swing, 0); /* it stands while held */
        }
    }
    assert_int_equal(gave_up, l.a.cfg.movement.min_swing_ms / l.a.cfg.movement.control_period_ms);
    last = 0;
    for (k = 0; k < 200; k++) { /* released, alone again */
        o = leg_tick(&l, 1, 120);
        touchdowns += last && !o.own.swing;
        last = o.own.swing;
    }
    assert_true(touchdowns >= 1);
    assert_true(o.own.foot_x > MM(-45)); /* walking on: not stuck behind its PEP */
}

/* A leg whose foot cannot leave the ground but slides forward along it (folded to its
 * limit on top of an obstacle) does not hang in its return stroke either: once the stroke
 * has lasted BLOCKED_SWING_MS (300 ms) with contact throughout, it ends and the leg takes
 * up its power stroke where it is. */
static void test_blocked_sliding_return_stroke_ends(void **state)
{
    leg_t l;
    wn_mmc_t m;
    wn_vec2_t f;
    wn_q16_t slid[WN_JOINTS];
    int k, swing_ticks = -1;
    wn_agent_output_t o;
    (void)state;
    leg_start(&l, WN_LEG_R2, -35, -110);
    for (k = 0; k < 200; k++) {
        o = leg_tick(&l, 1, 120);
        if (o.own.swing) {
            break;
        }
    }
    assert_int_equal(o.own.swing, 1);
    wn_mmc_init(&m, &l.a.cfg.geometry, l.q);
    for (k = 1; k < 100; k++) {
        /* the foot follows the target forward but stays on the ground */
        f = wn_dk_foot(&l.a.cfg.geometry, l.q);
        f.z = -l.a.cfg.movement.stance_height;
        f.x = wn_add(f.x, MM(1)); /* 1 mm per tick: 0.1 m/s forward */
        (void)wn_mmc_inverse(&m, &l.a.cfg.geometry, f, 200, 1, slid);
        memcpy(l.q, slid, sizeof(l.q)); /* the plant: the sliding foot, not the target */
        o = leg_tick(&l, 1, 120);
        assert_int_equal(o.own.ground_contact, 1);
        if (!o.own.swing) {
            swing_ticks = k;
            break;
        }
    }
    assert_true(swing_ticks >= 30); /* not before 300 ms */
    assert_true(swing_ticks <= 31); /* and then at once */
}

/* Two contralateral legs (L2, R2) that start at x_l_um and x_r_um (micrometres) and hear
 * each other's last tick. Started close enough, they reach their PEPs in the same tick:
 * without rule 1 one tick ahead both lift in that tick (neither can see the other coming)
 * and swing together; with it the one that this tick takes less far past its PEP waits for
 * the other, and rule 1 then holds it through the other's swing. Returns the lift-off ticks
 * and the touchdown tick of the first to lift. */
static void contralateral_pair(int r1_yield, int x_l_um, int x_r_um, int *lo_left,
                               int *lo_right, int *td_first)
{
    leg_t l, r;
    wn_neighbour_table_t nb_l, nb_r;
    int k, td_l = -1, td_r = -1;
    memset(&nb_l, 0, sizeof(nb_l));
    memset(&nb_r, 0, sizeof(nb_r));
    leg_start(&l, WN_LEG_L2, 20, -110);
    leg_start(&r, WN_LEG_R2, 20, -110);
    {
        /* the start x to the micrometre */
        wn_mmc_t m;
        wn_vec2_t t;
        t.z = MM(-110);
        t.x = WN_Q16_MILLI(x_l_um) / 1000;
        wn_mmc_init(&m, &l.a.cfg.geometry, l.a.cfg.geometry.q_rest);
        (void)wn_mmc_inverse(&m, &l.a.cfg.geometry, t, 200, 1, l.q);
        t.x = WN_Q16_MILLI(x_r_um) / 1000;
        wn_mmc_init(&m, &r.a.cfg.geometry, r.a.cfg.geometry.q_rest);
        (void)wn_mmc_inverse(&m, &r.a.cfg.geometry, t, 200, 1, r.q);
    }
    l.a.cfg.coordination.r1_yield = (uint8_t)r1_yield;
    r.a.cfg.coordination.r1_yield = (uint8_t)r1_yield;
    *lo_left = *lo_right = *td_first = -1;
    for (k = 0; k < 400 && (*lo_right < 0 || *lo_left < 0 || *td_first < 0); k++) {
        wn_agent_output_t ol = leg_tick_nb(&l, 1, 100, &nb_l);
        wn_agent_output_t or_ = leg_tick_nb(&r, 1, 100, &nb_r);
        if (ol.own.swing && *lo_left < 0) {
            *lo_left = k;
        }
        if (!ol.own.swing && *lo_left >= 0 && td_l < 0) {
            td_l = k;
        }
        if (or_.own.swing && *lo_right < 0) {
            *lo_right = k;
        }
        if (!or_.own.swing && *lo_right >= 0 && td_r < 0) {
            td_r = k;
        }
        if (*lo_left >= 0 && *lo_right >= 0) {
            *td_first = *lo_left <= *lo_right ? td_l : td_r;
        }
        /* the bus: each hears the other's state of this tick at its next tick */
        nb_l.leg[WN_LEG_R2].state = or_.own;
        nb_l.leg[WN_LEG_R2].valid = 1;
        nb_r.leg[WN_LEG_L2].state = ol.own;
        nb_r.leg[WN_LEG_L2].valid = 1;
    }
}

/* The rule favours neither side: the leg further back (200 um) goes first, on the left and,
 * mirrored, on the right; an exact tie (a mirror-symmetric start) lifts both, as the paper's
 * rules alone do. */
static void test_rule1_one_tick_ahead_parts_a_tie(void **state)
{
    const int behind[2][2] = {{19800, 20000}, {20000, 19800}}; /* left behind, right behind */
    int lo_l, lo_r, td, side;
    (void)state;
    contralateral_pair(3, 20000, 20000, &lo_l, &lo_r, &td);
    assert_true(lo_l > 0);
    assert_int_equal(lo_r, lo_l); /* exact tie: no side has priority */
    for (side = 0; side < 2; side++) {
        const int *x = behind[side];
        contralateral_pair(0, x[0], x[1], &lo_l, &lo_r, &td);
        assert_true(lo_l > 0);
        assert_int_equal(lo_r, lo_l); /* the tie: the same tick */
        contralateral_pair(3, x[0], x[1], &lo_l, &lo_r, &td);
        printf("tie, %s leg 0.2 mm behind: left lifts at tick %d, right at %d, the first lands at %d\n",
               side == 0 ? "left" : "right", lo_l, lo_r, td);
        if (side == 0) {
            assert_true(lo_l > 0 && td > lo_l);
            assert_true(lo_r >= td); /* after the left leg's return stroke, not with it */
        } else {
            assert_true(lo_r > 0 && td > lo_r);
            assert_true(lo_l >= td); /* mirrored */
        }
    }
}

static void sender_in_stance_at(wn_neighbour_table_t *nb, wn_leg_id_t sender, wn_q16_t pep)
{
    nb->leg[sender].valid = 1;
    nb->leg[sender].state.swing = 0;
    nb->leg[sender].state.ground_contact = 1;
    nb->leg[sender].state.foot_x = MM(20);
    nb->leg[sender].state.foot_z = MM(-110);
    nb->leg[sender].state.pep_x = pep;
    nb->leg[sender].state.ms_since_touchdown = 1000;
}

/* The tick of rx's first lift-off beside a sender in stance at sender_pep (foot at 20 mm).
 * late >= 0: from tick late the sender looks about to lift (5 mm behind its PEP, further past
 * it than rx), lifts in tick late + 1 (rx hears it in the air from late + 2), swings
 * for 15 ticks and stands at sender_pep again. */
static int first_liftoff(wn_leg_id_t rx, wn_leg_id_t sender, wn_q16_t sender_pep, int r1_yield,
                         int late)
{
    leg_t l;
    wn_neighbour_table_t nb;
    int k;
    memset(&nb, 0, sizeof(nb));
    leg_start(&l, rx, -30, -110);
    l.a.cfg.coordination.r1_yield = (uint8_t)r1_yield;
    for (k = 0; k < 300; k++) {
        if (late < 0 || k < late || k >= late + 17) {
            sender_in_stance_at(&nb, sender, sender_pep);
        } else if (k < late + 2) {
            sender_in_stance_at(&nb, sender, MM(25));
        } else {
            nb.leg[sender].state.swing = 1;
            nb.leg[sender].state.ground_contact = 0;
        }
        if (leg_tick_nb(&l, 1, 100, &nb).own.swing) {
            return k;
        }
    }
    return -1;
}

/* The wait lasts at most r1_yield ticks in a row: a sender that stays behind its PEP without
 * lifting delays the leg by exactly that many ticks. Only the PEP that the sender
 * broadcasts differs between the runs (rules 2 and 3 read its foot, not its PEP). */
static int first_liftoff_with(wn_leg_id_t rx, wn_leg_id_t sender, wn_q16_t sender_pep, int r1_yield)
{
    return first_liftoff(rx, sender, sender_pep, r1_yield, -1);
}

static void test_yield_waits_at_most_r1_yield_ticks(void **state)
{
    int free_lo, n;
    (void)state;
    for (n = 1; n <= 3; n += 2) {
        /* a sender 5 mm behind its PEP (its foot at 20 mm, its PEP at 25: 6 mm past it when
         * it lifts, further than the leg is past its own): R2 waits for its partner L2, L2 for
         * R2 alike, R2 for R3 (caudal first) */
        free_lo = first_liftoff_with(WN_LEG_R2, WN_LEG_L2, MM(-40), n);
        assert_true(free_lo > 0);
        assert_int_equal(first_liftoff_with(WN_LEG_R2, WN_LEG_L2, MM(25), n), free_lo + n);
        free_lo = first_liftoff_with(WN_LEG_L2, WN_LEG_R2, MM(-40), n);
        assert_int_equal(first_liftoff_with(WN_LEG_L2, WN_LEG_R2, MM(25), n), free_lo + n);
        free_lo = first_liftoff_with(WN_LEG_R2, WN_LEG_R3, MM(-40), n);
        assert_int_equal(first_liftoff_with(WN_LEG_R2, WN_LEG_R3, MM(25), n), free_lo + n);
        /* R2 does not wait for its rostral neighbour R1, nor for a partner that its lift takes
         * less far past its PEP (gap of one tick of travel: 0 past it) */
        free_lo = first_liftoff_with(WN_LEG_R2, WN_LEG_R1, MM(-40), n);
        assert_int_equal(first_liftoff_with(WN_LEG_R2, WN_LEG_R1, MM(20), n), free_lo);
        free_lo = first_liftoff_with(WN_LEG_R2, WN_LEG_L2, MM(-40), n);
        assert_int_equal(first_liftoff_with(WN_LEG_R2, WN_LEG_L2, MM(19), n), free_lo);
    }
}

/* A sender that looks about to lift from the tick the leg reaches its PEP but lifts only a
 * tick later, as a sender whose PEP creeps towards its foot does (experiment 3: two hind legs
 * exciting each other through the contralateral rule 3). Waiting one tick, R2 lifts in the
 * very tick L2 does and both swing; waiting up to three, it sees L2 in the air and rule 1
 * holds it through L2's return stroke (15 ticks, short enough that R2 does not reach
 * pep_min_x meanwhile). */
static int liftoff_beside_a_late_sender(int r1_yield, int *sender_lo)
{
    const int f = first_liftoff_with(WN_LEG_R2, WN_LEG_L2, MM(-40), r1_yield);
    *sender_lo = f + 1;
    return first_liftoff(WN_LEG_R2, WN_LEG_L2, MM(-40), r1_yield, f);
}

static void test_yield_outlasts_a_sender_that_lifts_a_tick_late(void **state)
{
    int sender_lo, lo;
    (void)state;
    lo = liftoff_beside_a_late_sender(1, &sender_lo);
    assert_int_equal(lo, sender_lo); /* the tie */
    lo = liftoff_beside_a_late_sender(3, &sender_lo);
    printf("late sender: lifts at tick %d, in the air to %d; R2 lifts at %d\n", sender_lo,
           sender_lo + 15, lo);
    assert_true(lo > sender_lo + 15);
}

/* The C config equals the float model's, field by field (the generated lists hold every
 * field of movement and coordination): the defaults and the paper's controller. */
static void config_matches(const wn_config_t *c, int paper)
{
#define XQ(grp, f, v) assert_true(abs((int)(c->grp.f - (v))) <= 1);
#define XI(grp, f, v) assert_int_equal(c->grp.f, (v));
    if (paper) {
        AVP_CFG(XQ, XI)
        assert_int_equal(c->mmc_iterations, AVP_CFG_MMC_ITERATIONS);
    } else {
        AV_CFG(XQ, XI)
        assert_int_equal(c->mmc_iterations, AV_CFG_MMC_ITERATIONS);
    }
#undef XQ
#undef XI
}

static void test_config_matches_float_model(void **state)
{
    wn_config_t c;
    (void)state;
    wn_config_default(&c, (wn_leg_id_t)AV_LEG);
    config_matches(&c, 0);
    wn_config_paper(&c, (wn_leg_id_t)AV_LEG);
    config_matches(&c, 1);
}

/* Open-loop replay of the float model's inputs (rows), with the C agent on cfg. */
static void against_float_model(const wn_config_t *cfg, const av_row_t *rows, const char *name)
{
    static wn_agent_t a;
    int k, i, swing_mismatch = 0, near, transitions = 0;
    int32_t max_pep = 0, max_aep = 0, max_jt = 0, max_tgt = 0, max_foot = 0;
    wn_agent_init(&a, cfg);
    for (k = 0; k < AV_TICKS; k++) {
        const av_row_t *r = &rows[k];
        wn_sensors_t s;
        wn_body_command_t cmd;
        wn_neighbour_table_t nb;
        wn_agent_output_t o;
        memset(&nb, 0, sizeof(nb));
        for (i = 0; i < WN_JOINTS; i++) {
            s.joint_angle[i] = r->q[i];
        }
        s.ground_contact = r->gc;
        cmd.walk = r->walk;
        cmd.speed = r->speed;
        for (i = 0; i < WN_LEG_COUNT; i++) {
            nb.leg[i].valid = r->nb[i].valid;
            nb.leg[i].state.swing = r->nb[i].swing;
            nb.leg[i].state.ground_contact = r->nb[i].gc;
            nb.leg[i].state.foot_x = r->nb[i].foot_x;
            nb.leg[i].state.foot_z = r->nb[i].foot_z;
            nb.leg[i].state.pep_x = r->nb[i].pep_x;
            nb.leg[i].state.ms_since_touchdown = r->nb[i].ms;
        }
        wn_agent_step(&a, r->now, &s, &cmd, &nb, &o);
        /* near a transition of the model: +-1 tick of latitude for the state, and the
         * integrators are re-anchored one tick apart for a while (the next 30 ticks) */
        near = 0;
        for (i = -30; i <= 1; i++) {
            int j = k + i;
            if (j > 0 && j < AV_TICKS && rows[j].swing != rows[j - 1].swing) {
                near = (i >= -1) ? 2 : (near ? near : 1);
            }
        }
        if (k > 0 && r->swing != rows[k - 1].swing) {
            transitions++;
        }
        if (o.own.swing != r->swing) {
            swing_mismatch++;
            assert_int_equal(near, 2); /* only right at a model transition */
        }
        if (!near) {
            max_pep = abs(o.own.pep_x - r->pep_x) > max_pep ? abs(o.own.pep_x - r->pep_x) : max_pep;
            max_aep = abs(o.aep_x - r->aep_x) > max_aep ? abs(o.aep_x - r->aep_x) : max_aep;
            for (i = 0; i < WN_JOINTS; i++) {
                int32_t d = abs(o.joint_target[i] - r->jt[i]);
                max_jt = d > max_jt ? d : max_jt;
            }
            {
                /* the tarsus target, and where the joint targets put the foot */
                wn_vec2_t f = wn_dk_foot(&cfg->geometry, o.joint_target);
                int32_t d = abs(o.foot_target.x - r->tx);
                d = abs(o.foot_target.z - r->tz) > d ? abs(o.foot_target.z - r->tz) : d;
                max_tgt = d > max_tgt ? d : max_tgt;
                d = abs(f.x - r->tx);
                d = abs(f.z - r->tz) > d ? abs(f.z - r->tz) : d;
                max_foot = d > max_foot ? d : max_foot;
            }
        }
    }
    printf("agent vs float (%s): %d transitions, %d ticks of state mismatch, max |dPEP| %d LSB, "
           "max |dAEP| %d LSB, max |d target| %d LSB, max |DK(q) - float target| %.3f mm, "
           "max |dq| %.2f mrad (away from transitions)\n",
           name, transitions, swing_mismatch, max_pep, max_aep, max_tgt,
           max_foot * 1000.0 / 65536.0, max_jt * 1000.0 / 65536.0);
    assert_true(transitions >= 20);
    assert_true(max_pep <= 64);
    assert_true(max_aep <= 64);
    assert_true(max_tgt <= 64);   /* tarsus target: 1 um */
    assert_true(max_foot <= 66);  /* foot from the C joint targets: 1 mm (MMC accuracy) */
    /* joint targets: the planar leg is redundant, so the fixed-point and the float MMC
     * can settle on slightly different postures for the same foot: 15 mrad */
    assert_true(max_jt <= 983);
}

static void test_against_float_model(void **state)
{
    wn_config_t cfg;
    (void)state;
    wn_config_default(&cfg, (wn_leg_id_t)AV_LEG);
    against_float_model(&cfg, AV_ROWS, "defaults");
}

/* The paper's controller (every addition off) in both models: the switches act alike. */
static void test_paper_against_float_model(void **state)
{
    wn_config_t cfg;
    (void)state;
    wn_config_paper(&cfg, (wn_leg_id_t)AV_LEG);
    against_float_model(&cfg, AVP_ROWS, "paper");
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_oscillates_between_aep_and_pep),
        cmocka_unit_test(test_starts_from_sensors),
        cmocka_unit_test(test_walk_off_finishes_swing_then_stands),
        cmocka_unit_test(test_held_leg_keeps_trying_and_swings_once_released),
        cmocka_unit_test(test_held_leg_gives_way_to_a_neighbour_that_must_lift),
        cmocka_unit_test(test_blocked_sliding_return_stroke_ends),
        cmocka_unit_test(test_rule1_one_tick_ahead_parts_a_tie),
        cmocka_unit_test(test_yield_waits_at_most_r1_yield_ticks),
        cmocka_unit_test(test_yield_outlasts_a_sender_that_lifts_a_tick_late),
        cmocka_unit_test(test_config_matches_float_model),
        cmocka_unit_test(test_against_float_model),
        cmocka_unit_test(test_paper_against_float_model),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
