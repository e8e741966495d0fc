/*
 * test_leg_movement.c - tarsus movement of one leg (paper section 2, Figs 2, 4a).
 *
 * Power stroke: x moves back at v once the low-pass has settled, z is held at
 * -stance_height; v = 0 holds. Return stroke: lift, forward at the speed-independent
 * swing speed, never past the AEP, then lower towards -stance_height - ground_search.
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
        t = wn_leg_movement_step(&m, &cfg.movement, t, 0, 0, 0, WN_Q16_ONE, v, MM(40));
    }
    /* settled: 1 mm back per tick (+-2 LSB), z at stance height (+-0.05 mm) */
    assert_true(prev.x - t.x >= MM(1) - 2 && prev.x - t.x <= MM(1) + 2);
    assert_true(wn_abs(t.z + cfg.movement.stance_height) < MM(1) / 20);
    /* v = 0 holds */
    prev = t;
    t = wn_leg_movement_step(&m, &cfg.movement, t, 0, 0, 0, WN_Q16_ONE, 0, MM(40));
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
    t = wn_leg_movement_step(&m, &cfg.movement, t, 1, 1, WN_Q16_ONE, 0, MM(100), MM(40));
    for (k = 0; k < 60; k++) {
        wn_vec2_t p = t;
        t = wn_leg_movement_step(&m, &cfg.movement, t, 1, 0, WN_Q16_ONE, 0, MM(100), MM(40));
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
    /* forward at the swing speed: 3.5 mm per tick (+-1 %) */
    assert_true(max_dx > MM(3465) / 1000 && max_dx <= MM(3535) / 1000);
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
        ta = wn_leg_movement_step(&a, &cfg.movement, ta, 1, 0, WN_Q16_ONE, 0, MM(30), MM(40));
        tb = wn_leg_movement_step(&b, &cfg.movement, tb, 1, 0, WN_Q16_ONE, 0, MM(250), MM(40));
    }
    assert_int_equal(ta.x, tb.x);
    assert_int_equal(ta.z, tb.z);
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
        t = wn_leg_movement_step(&m, &cfg.movement, foot, 0, 0, 0, WN_Q16_ONE, MM(200), MM(40));
    }
    assert_true(t.x < foot.x - MM(5));
    /* ... until the transition re-anchors it at the measured foot */
    t = wn_leg_movement_step(&m, &cfg.movement, foot, 1, 1, WN_Q16_ONE, 0, MM(200), MM(40));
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
        t = wn_leg_movement_step(&m, &cfg.movement, held, 0, 0, 0, WN_Q16_ONE, MM(200), MM(40));
        assert_true(t.x >= held.x - cfg.movement.max_lead);
    }
    assert_int_equal(t.x, held.x - cfg.movement.max_lead);
    /* released: the foot follows again, the target moves 2 mm a tick from where it was */
    foot = held;
    for (k = 0; k < 20; k++) {
        prev = t;
        foot.x = wn_sub(foot.x, MM(2));
        t = wn_leg_movement_step(&m, &cfg.movement, foot, 0, 0, 0, WN_Q16_ONE, MM(200), MM(40));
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
        cmocka_unit_test(test_transition_reanchors),
        cmocka_unit_test(test_held_power_stroke_does_not_wind_up),
    };
    return cmocka_run_group_tests(tests, setup, NULL);
}
