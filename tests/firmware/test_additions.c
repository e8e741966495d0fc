/*
 * test_additions.c - every addition to the paper has a switch that turns it off
 * (wn_config_t, docs/firmware.md section 3), and wn_config_paper turns them all off.
 *
 * Each test builds the case the addition was made for and runs it twice: with the
 * addition on (the defaults) the outcome differs, and with its switch off the leg does
 * what the paper's rules alone do there (the return stroke that only ground contact over
 * the AEP ends, the PEP that only the paper's influences move). The plant is ideal
 * (joint angles = the last joint targets) unless a case holds or slides the foot.
 * Units: mm and ticks of 10 ms in the cases; Q16 in the agent.
 */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

#include <cmocka.h>

#include "walknet/agent.h"

#define MM(x) WN_Q16_MILLI(x)

typedef struct {
    wn_agent_t a;
    wn_q16_t q[WN_JOINTS];
    wn_ms_t now;
    int ground; /* 0: no ground anywhere (a hole) */
} leg_t;

/* The agent on cfg with its foot at (x_mm, z_mm). */
static void leg_start(leg_t *l, const wn_config_t *cfg, int x_mm, int z_mm)
{
    wn_mmc_t m;
    wn_vec2_t t;
    wn_agent_init(&l->a, cfg);
    t.x = MM(x_mm);
    t.z = MM(z_mm);
    wn_mmc_init(&m, &cfg->geometry, cfg->geometry.q_rest);
    (void)wn_mmc_inverse(&m, &cfg->geometry, t, 200, 1, l->q);
    l->now = 0;
    l->ground = 1;
}

static wn_agent_output_t tick_nb(leg_t *l, int speed_mm_s, const wn_neighbour_table_t *nb)
{
    wn_sensors_t s;
    wn_body_command_t cmd;
    wn_agent_output_t out;
    const wn_vec2_t foot = wn_dk_foot(&l->a.cfg.geometry, l->q);
    memcpy(s.joint_angle, l->q, sizeof(s.joint_angle));
    s.ground_contact = l->ground && foot.z <= -l->a.cfg.movement.stance_height + MM(1) / 2;
    cmd.walk = 1;
    cmd.speed = MM(speed_mm_s);
    wn_agent_step(&l->a, l->now, &s, &cmd, nb, &out);
    memcpy(l->q, out.joint_target, sizeof(l->q));
    l->now += l->a.cfg.movement.control_period_ms;
    return out;
}

static wn_agent_output_t tick(leg_t *l, int speed_mm_s)
{
    wn_neighbour_table_t nb;
    memset(&nb, 0, sizeof(nb));
    return tick_nb(l, speed_mm_s, &nb);
}

/* Walk R2 from 5 mm in front of its PEP until its return stroke starts; held gets the
 * posture of the tick in which it started (the foot still on the ground). */
static void walk_to_liftoff(leg_t *l, const wn_config_t *cfg, wn_q16_t held[WN_JOINTS])
{
    int k;
    leg_start(l, cfg, -35, -110);
    for (k = 0; k < 200; k++) {
        memcpy(held, l->q, sizeof(l->q));
        if (tick(l, 120).own.swing) {
            return;
        }
    }
    fail_msg("no lift-off");
}

/* L2 in stance at the most posterior PEP with its foot there: it must lift now. */
static void neighbour_that_must_lift(wn_neighbour_table_t *nb, const wn_config_t *cfg)
{
    memset(nb, 0, sizeof(*nb));
    nb->leg[WN_LEG_L2].valid = 1;
    nb->leg[WN_LEG_L2].state.ground_contact = 1;
    nb->leg[WN_LEG_L2].state.pep_x = cfg->coordination.pep_min_x;
    nb->leg[WN_LEG_L2].state.foot_x = cfg->coordination.pep_min_x;
    nb->leg[WN_LEG_L2].state.held_back = 1;
    nb->leg[WN_LEG_L2].state.foot_z = MM(-110);
}

/* The leg held where it lifted off for `ticks` beside a neighbour that must lift: the tick
 * at which its return stroke ended (-1: never), and how often it started another. */
static int held_leg(const wn_config_t *cfg, int ticks, int *relifts, wn_q16_t *max_lead_seen)
{
    leg_t l;
    wn_neighbour_table_t nb;
    wn_q16_t held[WN_JOINTS];
    int k, ended = -1, last = 1;
    walk_to_liftoff(&l, cfg, held);
    neighbour_that_must_lift(&nb, cfg);
    *relifts = 0;
    *max_lead_seen = 0;
    for (k = 1; k <= ticks; k++) {
        const wn_vec2_t foot = wn_dk_foot(&cfg->geometry, held);
        wn_agent_output_t o;
        memcpy(l.q, held, sizeof(held));
        o = tick_nb(&l, 120, &nb);
        if (!o.own.swing && ended < 0) {
            ended = k;
        }
        *relifts += o.own.swing && !last;
        last = o.own.swing;
        if (o.own.swing && wn_abs(wn_sub(o.foot_target.x, foot.x)) > *max_lead_seen) {
            *max_lead_seen = wn_abs(wn_sub(o.foot_target.x, foot.x));
        }
    }
    return ended;
}

static void test_held_gives_way(void **state)
{
    wn_config_t cfg;
    int relifts, ended;
    wn_q16_t lead;
    (void)state;
    wn_config_default(&cfg, WN_LEG_R2);
    ended = held_leg(&cfg, 80, &relifts, &lead);
    assert_int_equal(ended, cfg.movement.min_swing_ms / cfg.movement.control_period_ms);
    cfg.movement.held_gives_way = 0; /* the paper: held, it keeps its return stroke */
    ended = held_leg(&cfg, 80, &relifts, &lead);
    assert_int_equal(ended, -1);
}

/* min_swing_ms: the give-up above waits for it; with 0 it comes at the first tick. */
static void test_min_swing(void **state)
{
    wn_config_t cfg;
    int relifts;
    wn_q16_t lead;
    (void)state;
    wn_config_default(&cfg, WN_LEG_R2);
    cfg.movement.min_swing_ms = 0;
    assert_int_equal(held_leg(&cfg, 80, &relifts, &lead), 1);
}

/* blocked_back: after giving up behind its PEP the leg does not lift again at once, while
 * held; without the lock-out it flaps between the two states. */
static void test_blocked_back(void **state)
{
    wn_config_t cfg;
    int relifts;
    wn_q16_t lead;
    (void)state;
    wn_config_default(&cfg, WN_LEG_R2);
    (void)held_leg(&cfg, 80, &relifts, &lead);
    assert_int_equal(relifts, 0);
    cfg.movement.blocked_back = 0;
    (void)held_leg(&cfg, 80, &relifts, &lead);
    assert_true(relifts >= 3);
}

/* anchor_until_lift: a held return stroke keeps its target at the foot (plus the tick's own
 * step); without it the
 * target integrates the swing the foot is not making (the paper's integrator). */
static void test_anchor_until_lift(void **state)
{
    wn_config_t cfg;
    int relifts;
    wn_q16_t lead;
    (void)state;
    wn_config_default(&cfg, WN_LEG_R2);
    cfg.movement.held_gives_way = 0;
    (void)held_leg(&cfg, 30, &relifts, &lead);
    /* re-anchored each tick: one tick of swing at its fastest, hurried 1.5 x 0.4 m/s */
    assert_true(lead <= MM(6));
    cfg.movement.anchor_until_lift = 0;
    (void)held_leg(&cfg, 30, &relifts, &lead);
    assert_true(lead > MM(30));
}

/* A return stroke whose foot slides forward on the ground (1 mm a tick) without lifting:
 * the tick at which it ended (-1: not within `ticks`) and the foot x there, mm. */
static int sliding_leg(const wn_config_t *cfg, int ticks, int *x_mm)
{
    leg_t l;
    wn_mmc_t m;
    wn_q16_t slid[WN_JOINTS], start[WN_JOINTS];
    int k;
    walk_to_liftoff(&l, cfg, start);
    memcpy(l.q, start, sizeof(l.q));
    wn_mmc_init(&m, &cfg->geometry, l.q);
    for (k = 1; k <= ticks; k++) {
        wn_vec2_t f = wn_dk_foot(&cfg->geometry, l.q);
        f.z = -cfg->movement.stance_height;
        f.x = wn_add(f.x, MM(1));
        (void)wn_mmc_inverse(&m, &cfg->geometry, f, 200, 1, slid);
        memcpy(l.q, slid, sizeof(l.q));
        if (!tick(&l, 120).own.swing) {
            *x_mm = (int)(wn_dk_foot(&cfg->geometry, l.q).x * 1000 / 65536);
            return k;
        }
    }
    return -1;
}

/* blocked_swing_ms: the sliding return stroke gives up after 300 ms; with 0 it goes on. */
static void test_blocked_swing(void **state)
{
    wn_config_t cfg;
    int x, ended;
    (void)state;
    wn_config_default(&cfg, WN_LEG_R2);
    ended = sliding_leg(&cfg, 70, &x);
    assert_true(ended >= 30 && ended <= 31);
    cfg.movement.blocked_swing_ms = 0;
    assert_int_equal(sliding_leg(&cfg, 70, &x), -1);
}

/* touchdown_needs_lift: with it, a foot that slid to the AEP without lifting has not
 * touched down; without it (the paper: ground contact over the AEP ends the return
 * stroke) the stroke ends there. */
static void test_touchdown_needs_lift(void **state)
{
    wn_config_t cfg;
    int x = 0, ended;
    (void)state;
    wn_config_default(&cfg, WN_LEG_R2);
    cfg.movement.blocked_swing_ms = 0;
    assert_int_equal(sliding_leg(&cfg, 100, &x), -1);
    cfg.movement.touchdown_needs_lift = 0;
    ended = sliding_leg(&cfg, 100, &x);
    assert_true(ended > 0);
    assert_true(x >= 40 && x <= 41); /* at the AEP */
}

/* ground_missed_ends: over a hole the return stroke ends at the bottom of the search; the
 * paper's leg keeps lowering its foot in the air. */
static int swing_over_a_hole(const wn_config_t *cfg, int ticks)
{
    leg_t l;
    wn_q16_t start[WN_JOINTS];
    int k;
    walk_to_liftoff(&l, cfg, start);
    l.ground = 0;
    for (k = 1; k <= ticks; k++) {
        if (!tick(&l, 120).own.swing) {
            return k;
        }
    }
    return -1;
}

static void test_ground_missed_ends(void **state)
{
    wn_config_t cfg;
    (void)state;
    wn_config_default(&cfg, WN_LEG_R2);
    assert_true(swing_over_a_hole(&cfg, 200) > 0);
    cfg.movement.ground_missed_ends = 0;
    assert_int_equal(swing_over_a_hole(&cfg, 200), -1);
}

/* max_lead: a leg held in its power stroke; its target stays within max_lead of the foot,
 * and with 0 it runs away at v (the paper's integrator). */
static wn_q16_t lead_after_hold(const wn_config_t *cfg)
{
    leg_t l;
    wn_q16_t held[WN_JOINTS];
    wn_agent_output_t o;
    int k;
    leg_start(&l, cfg, 30, -110);
    (void)tick(&l, 200);
    memcpy(held, l.q, sizeof(held));
    for (k = 0; k < 20; k++) { /* 0.2 s at 0.2 m/s: 40 mm of power stroke not made */
        memcpy(l.q, held, sizeof(held));
        o = tick(&l, 200);
        assert_int_equal(o.own.swing, 0);
    }
    return wn_sub(wn_dk_foot(&cfg->geometry, held).x, o.foot_target.x);
}

static void test_max_lead(void **state)
{
    wn_config_t cfg;
    (void)state;
    wn_config_default(&cfg, WN_LEG_R2);
    assert_true(lead_after_hold(&cfg) <= cfg.movement.max_lead);
    cfg.movement.max_lead = 0;
    assert_true(lead_after_hold(&cfg) > MM(30));
}

/* hurry_max: a return stroke hurries for a neighbour about to run out of stance; with 1 it
 * swings at swing_speed whatever comes. */
static void test_hurry(void **state)
{
    wn_config_t cfg;
    (void)state;
    wn_config_default(&cfg, WN_LEG_R2);
    /* 50 mm to the AEP, 0.1 s of stance left to the neighbour */
    assert_true(wn_leg_movement_swing_speed(&cfg.movement, MM(-10), MM(40), MM(100)) >
                cfg.movement.swing_speed);
    cfg.movement.hurry_max = WN_Q16_ONE;
    assert_int_equal(wn_leg_movement_swing_speed(&cfg.movement, MM(-10), MM(40), MM(100)),
                     cfg.movement.swing_speed);
}

/* The PEP of R2 after five ticks at 0.1 m/s with the given neighbour table. */
static wn_q16_t pep_with(const wn_config_t *cfg, const wn_neighbour_table_t *nb)
{
    wn_coordination_t c;
    int k;
    wn_coordination_init(&c, cfg);
    for (k = 0; k < 5; k++) {
        wn_coordination_step(&c, cfg, nb, MM(100));
    }
    return c.pep_x;
}

/* One neighbour in its return stroke (no GC), all others silent. */
static void swinging(wn_neighbour_table_t *nb, wn_leg_id_t who)
{
    memset(nb, 0, sizeof(*nb));
    nb->leg[who].valid = 1;
    nb->leg[who].state.swing = 1;
    nb->leg[who].state.foot_x = 0;
    nb->leg[who].state.foot_z = MM(-80);
}

/* r1_rostral and r1_contra: a swinging rostral or contralateral leg moves the PEP back by
 * the weight; at 0 the PEP is what it is with that leg unheard (in the paper rule 1 comes
 * from the caudal leg only, and a lifted leg exerts no rule 2, 3 or 4). */
static void test_rule1_rostral_and_contra(void **state)
{
    wn_config_t cfg;
    wn_neighbour_table_t nb, none;
    const wn_leg_id_t from[2] = {WN_LEG_R1, WN_LEG_L2};
    int i;
    (void)state;
    memset(&none, 0, sizeof(none));
    for (i = 0; i < 2; i++) {
        wn_config_default(&cfg, WN_LEG_R2);
        cfg.coordination.pep_min_x = MM(-100); /* room for the whole shift */
        swinging(&nb, from[i]);
        assert_int_equal(pep_with(&cfg, &nb),
                         wn_add(cfg.movement.pep_x, i == 0 ? cfg.coordination.r1_rostral
                                                           : cfg.coordination.r1_contra));
        cfg.coordination.r1_rostral = 0;
        cfg.coordination.r1_contra = 0;
        assert_int_equal(pep_with(&cfg, &nb), pep_with(&cfg, &none));
    }
}

/* r3_contra_min: a partner at the start of its stance (foot at the AEP) moves the PEP back
 * by up to half of r3_contra; clipped at 0 (the paper's NL read from 0 up) it does nothing. */
static void test_rule3_contra_lower_branch(void **state)
{
    wn_config_t cfg;
    wn_neighbour_table_t nb, none;
    (void)state;
    memset(&none, 0, sizeof(none));
    memset(&nb, 0, sizeof(nb));
    nb.leg[WN_LEG_L2].valid = 1;
    nb.leg[WN_LEG_L2].state.ground_contact = 1;
    nb.leg[WN_LEG_L2].state.foot_x = MM(40);
    nb.leg[WN_LEG_L2].state.foot_z = MM(-110);
    nb.leg[WN_LEG_L2].state.pep_x = MM(-40);
    wn_config_default(&cfg, WN_LEG_R2);
    cfg.coordination.r2_contra = 0; /* rule 2 apart: its touchdown pulse is the paper's */
    assert_true(pep_with(&cfg, &nb) < wn_sub(cfg.movement.pep_x, MM(5)));
    cfg.coordination.r3_contra_min = 0;
    assert_int_equal(pep_with(&cfg, &nb), pep_with(&cfg, &none));
}

/* wn_config_paper: every switch off, every leg with the same rule 2 gain, and a config that
 * wn_config_check accepts. */
static void test_paper_preset(void **state)
{
    wn_config_t d, p;
    int leg;
    (void)state;
    for (leg = 0; leg < WN_LEG_COUNT; leg++) {
        wn_config_default(&d, (wn_leg_id_t)leg);
        wn_config_paper(&p, (wn_leg_id_t)leg);
        assert_null(wn_config_check(&p));
        assert_int_equal(p.movement.hurry_max, WN_Q16_ONE);
        assert_int_equal(p.movement.max_lead, 0);
        assert_int_equal(p.movement.min_swing_ms, 0);
        assert_int_equal(p.movement.blocked_swing_ms, 0);
        assert_int_equal(p.movement.blocked_back, 0);
        assert_int_equal(p.movement.held_gives_way, 0);
        assert_int_equal(p.movement.ground_missed_ends, 0);
        assert_int_equal(p.movement.touchdown_needs_lift, 0);
        assert_int_equal(p.movement.anchor_until_lift, 0);
        assert_int_equal(p.coordination.r1_rostral, 0);
        assert_int_equal(p.coordination.r1_contra, 0);
        assert_int_equal(p.coordination.r1_yield, 0);
        assert_int_equal(p.coordination.r3_contra_min, 0);
        assert_int_equal(p.coordination.r2_ipsi, WN_Q16_ONE);
        /* the paper's own values stay */
        assert_int_equal(p.coordination.r1_ipsi, d.coordination.r1_ipsi);
        assert_int_equal(p.coordination.r3_contra, d.coordination.r3_contra);
        assert_int_equal(p.movement.pep_x, d.movement.pep_x);
    }
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_held_gives_way),
        cmocka_unit_test(test_min_swing),
        cmocka_unit_test(test_blocked_back),
        cmocka_unit_test(test_anchor_until_lift),
        cmocka_unit_test(test_blocked_swing),
        cmocka_unit_test(test_touchdown_needs_lift),
        cmocka_unit_test(test_ground_missed_ends),
        cmocka_unit_test(test_max_lead),
        cmocka_unit_test(test_hurry),
        cmocka_unit_test(test_rule1_rostral_and_contra),
        cmocka_unit_test(test_rule3_contra_lower_branch),
        cmocka_unit_test(test_paper_preset),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
