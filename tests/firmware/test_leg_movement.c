/*
 * test_leg_movement.c - tarsus movement of one leg (paper section 2, Figs 2, 4a).
 *
 * Power stroke: x moves back at v once the low-pass has settled, z is held at
 * -stance_height; v = 0 holds. Return stroke: lift, forward at the speed-independent
 * swing speed, never past the AEP, then lower towards -stance_height - ground_search;
 * while a neighbour held back at its most posterior PEP must lift in stance_left s, the swing
 * hurries to reach the AEP 40 ms (the lowering) before that, never slower than the swing
 * speed and never faster than hurry_max times it.
 * A transition re-anchors the integrator to the measured foot; in the power stroke the
 * target never runs more than max_lead from it (a held leg does not wind it up).
 */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <stdio.h>

#include <cmocka.h>

#include "walknet/config.h"
#include "walknet/leg_movement.h"

#define MM(x) WN_Q16_MILLI(x)

static wn_config_t cfg;

static int setup(void **state)
{
    (void)state;
    wn_config_default(&cfg, WN_LEG_L2);
    return 0;
}

static wn_vec2_t at(int x_mm, int z_mm)
{
    wn_vec2_t v;
    v.x = MM(x_mm);
    v.z = MM(z_mm);
    return v;
}

static void test_power_stroke_velocity_and_height(void **state)
{
    wn_leg_movement_t m;
    wn_vec2_t t = at(30, -100), prev;
    const wn_q16_t v = MM(100); /* 0.1 m/s: 1 mm per 10 ms tick */
    int k;
    (void)state;
    wn_leg_movement_init(&m, t, 0);
    for (k = 0; k < 50; k++) {
        prev = t;
        t = wn_leg_movement_step(&m, &cfg.movement, t, 0, 0, 0, WN_Q16_ONE, v, MM(40), -1);
    }
    /* settled: 1 mm back per tick (+-2 LSB), z at stance height (+-0.05 mm) */
    assert_true(prev.x - t.x >= MM(1) - 2 && prev.x - t.x <= MM(1) + 2);
    assert_true(wn_abs(t.z + cfg.movement.stance_height) < MM(1) / 20);
    /* v = 0 holds */
    prev = t;
    t = wn_leg_movement_step(&m, &cfg.movement, t, 0, 0, 0, WN_Q16_ONE, 0, MM(40), -1);
    assert_int_equal(t.x, prev.x);
}

static void test_return_stroke_lift_forward_lower(void **state)
{
    wn_leg_movement_t m;
    wn_vec2_t t = at(-40, -110);
    wn_q16_t top = WN_Q16_MIN, max_dx = 0, lowest;
    int k, lowering_at = -1;
    (void)state;
    wn_leg_movement_init(&m, t, 0);
    /* the state net switched to RS this tick: a transition */
    t = wn_leg_movement_step(&m, &cfg.movement, t, 1, 1, WN_Q16_ONE, 0, MM(100), MM(40), -1);
    for (k = 0; k < 60; k++) {
        wn_vec2_t p = t;
        t = wn_leg_movement_step(&m, &cfg.movement, t, 1, 0, WN_Q16_ONE, 0, MM(100), MM(40), -1);
        assert_true(t.x >= p.x);        /* never backwards */
        assert_true(t.x <= MM(40));     /* never past the AEP */
        top = wn_max(top, t.z);
        max_dx = wn_max(max_dx, t.x - p.x);
        if (m.lowering && lowering_at < 0) {
            lowering_at = k;
        }
    }
    assert_true(top > MM(-110) + MM(30)); /* lifted towards swing height */
    assert_true(top <= MM(-110) + cfg.movement.swing_height);
    /* forward at the swing speed: swing_speed dt per tick (4 mm at 0.4 m/s, +-1 %) */
    {
        const wn_q16_t per_tick = cfg.movement.swing_speed * cfg.movement.control_period_ms / 1000;
        assert_true(max_dx > per_tick - per_tick / 100 && max_dx <= per_tick + per_tick / 100);
    }
    assert_true(lowering_at > 0);
    lowest = t.z;
    /* lowering searches below stance level */
    assert_true(lowest < MM(-110) - MM(15));
    assert_true(lowest >= MM(-110) - cfg.movement.ground_search - 2);
}

static void test_swing_speed_independent_of_v(void **state)
{
    wn_leg_movement_t a, b;
    wn_vec2_t ta = at(-40, -110), tb = ta;
    int k;
    (void)state;
    wn_leg_movement_init(&a, ta, 1);
    wn_leg_movement_init(&b, tb, 1);
    for (k = 0; k < 10; k++) {
        ta = wn_leg_movement_step(&a, &cfg.movement, ta, 1, 0, WN_Q16_ONE, 0, MM(30), MM(40), -1);
        tb = wn_leg_movement_step(&b, &cfg.movement, tb, 1, 0, WN_Q16_ONE, 0, MM(250), MM(40), -1);
    }
    assert_int_equal(ta.x, tb.x);
    assert_int_equal(ta.z, tb.z);
}

/* |a - b| within 1 % of b */
static int near(wn_q16_t a, wn_q16_t b)
{
    const wn_q16_t d = a > b ? a - b : b - a;
    return d <= b / 100;
}

static void test_hurry_speed(void **state)
{
    const wn_movement_params_t *p = &cfg.movement;
    const wn_q16_t fastest = wn_mul(p->swing_speed, p->hurry_max);
    wn_movement_params_t off = cfg.movement;
    (void)state;
    assert_true(p->hurry_max > WN_Q16_ONE);
    /* no neighbour must lift, or already at the AEP: the swing speed */
    assert_int_equal(wn_leg_movement_swing_speed(p, MM(-40), MM(40), -1), p->swing_speed);
    assert_int_equal(wn_leg_movement_swing_speed(p, MM(40), MM(40), MM(200)), p->swing_speed);
    /* 80 mm to go, the neighbour must lift in 0.2 s: 80 mm in 0.16 s, 0.5 m/s */
    assert_true(near(wn_leg_movement_swing_speed(p, MM(-40), MM(40), MM(200)), MM(500)));
    /* 20 mm to go in the same time: slower than the swing speed, so the swing speed */
    assert_int_equal(wn_leg_movement_swing_speed(p, MM(20), MM(40), MM(200)), p->swing_speed);
    /* 80 mm in 0.1 s would need 1.33 m/s: hurry_max times the swing speed */
    assert_int_equal(wn_leg_movement_swing_speed(p, MM(-40), MM(40), MM(100)), fastest);
    /* no time left at all (within the lowering, or 0): as fast as it may */
    assert_int_equal(wn_leg_movement_swing_speed(p, MM(-40), MM(40), MM(30)), fastest);
    assert_int_equal(wn_leg_movement_swing_speed(p, MM(-40), MM(40), 0), fastest);
    /* hurry_max 1: never */
    off.hurry_max = WN_Q16_ONE;
    assert_int_equal(wn_leg_movement_swing_speed(&off, MM(-40), MM(40), MM(100)), p->swing_speed);
}

/* Ticks of return stroke from (-40, -110) until the target reaches the AEP (40 mm) with a
 * neighbour that must lift in stance_left s (as the coordination counts it down: one tick less
 * each tick), or -1 for none. */
static int ticks_to_aep(wn_q16_t stance_left)
{
    wn_leg_movement_t m;
    wn_vec2_t t = at(-40, -110);
    int k;
    const wn_q16_t dt = MM(cfg.movement.control_period_ms);
    wn_leg_movement_init(&m, t, 0);
    t = wn_leg_movement_step(&m, &cfg.movement, t, 1, 1, WN_Q16_ONE, 0, MM(220), MM(40), stance_left);
    for (k = 1; k < 100 && t.x < MM(40); k++) {
        if (stance_left > 0) {
            stance_left = wn_max(stance_left - dt, 0);
        }
        t = wn_leg_movement_step(&m, &cfg.movement, t, 1, 0, WN_Q16_ONE, 0, MM(220), MM(40), stance_left);
    }
    return k;
}

static void test_swing_hurries_to_land_before_a_neighbour_must_lift(void **state)
{
    const int plain = ticks_to_aep(-1);
    const int hurried = ticks_to_aep(MM(200));
    const int late = ticks_to_aep(MM(60));
    const int period = cfg.movement.control_period_ms;
    (void)state;
    print_message("ticks to the AEP: %d plain, %d hurried (0.2 s), %d late (60 ms)\n", plain, hurried, late);
    /* 80 mm at 0.4 m/s and the low-pass of RS: about 0.2 s + 3 ticks */
    assert_true(plain * period > 200 && plain * period <= 260);
    /* in time for a neighbour that must lift in 0.2 s: at the AEP by 0.16 s, plus the
     * low-pass's start */
    assert_true(hurried < plain);
    assert_true(hurried * period <= 160 + 3 * period);
    /* one that must lift in 60 ms cannot be waited for: at the fastest, but no faster */
    assert_true(late <= hurried);
    assert_true(late * period * wn_mul(cfg.movement.swing_speed, cfg.movement.hurry_max) / 1000 >=
                MM(80));
}

static void test_transition_reanchors(void **state)
{
    wn_leg_movement_t m;
    wn_vec2_t t = at(0, -110), foot = at(-12, -105);
    int k;
    (void)state;
    wn_leg_movement_init(&m, t, 0);
    /* the plant lags: the commanded target runs away from the measured foot ... */
    for (k = 0; k < 30; k++) {
        t = wn_leg_movement_step(&m, &cfg.movement, foot, 0, 0, 0, WN_Q16_ONE, MM(200), MM(40), -1);
    }
    assert_true(t.x < foot.x - MM(5));
    /* ... until the transition re-anchors it at the measured foot */
    t = wn_leg_movement_step(&m, &cfg.movement, foot, 1, 1, WN_Q16_ONE, 0, MM(200), MM(40), -1);
    assert_true(wn_abs(t.x - foot.x) < MM(2)); /* one tick of swing from there */
    assert_true(t.z > foot.z); /* and lifting starts from there */
}

/* A held leg (Fig 7a): the power-stroke target stops max_lead behind the measured foot
 * instead of integrating on for as long as the hold lasts, so that on release the leg
 * goes on from where it is at the commanded speed instead of snapping back by v * hold. */
static void test_held_power_stroke_does_not_wind_up(void **state)
{
    wn_leg_movement_t m;
    const wn_vec2_t held = at(10, -110);
    wn_vec2_t t = held, prev, foot;
    int k;
    (void)state;
    wn_leg_movement_init(&m, t, 0);
    for (k = 0; k < 100; k++) { /* 1 s at 0.2 m/s: 200 mm of commanded travel */
        t = wn_leg_movement_step(&m, &cfg.movement, held, 0, 0, 0, WN_Q16_ONE, MM(200), MM(40), -1);
        assert_true(t.x >= held.x - cfg.movement.max_lead);
    }
    assert_int_equal(t.x, held.x - cfg.movement.max_lead);
    /* released: the foot follows again, the target moves 2 mm a tick from where it was */
    foot = held;
    for (k = 0; k < 20; k++) {
        prev = t;
        foot.x = wn_sub(foot.x, MM(2));
        t = wn_leg_movement_step(&m, &cfg.movement, foot, 0, 0, 0, WN_Q16_ONE, MM(200), MM(40), -1);
        assert_true(prev.x - t.x <= MM(2) + 2);
        assert_true(t.x >= foot.x - cfg.movement.max_lead);
    }
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_power_stroke_velocity_and_height),
        cmocka_unit_test(test_return_stroke_lift_forward_lower),
        cmocka_unit_test(test_swing_speed_independent_of_v),
        cmocka_unit_test(test_hurry_speed),
        cmocka_unit_test(test_swing_hurries_to_land_before_a_neighbour_must_lift),
        cmocka_unit_test(test_transition_reanchors),
        cmocka_unit_test(test_held_power_stroke_does_not_wind_up),
    };
    return cmocka_run_group_tests(tests, setup, NULL);
}
