/*
 * test_mirror.c - no rule decides by a leg's side: a walk and its mirror image are mirrored.
 *
 * Six agents on the ideal kinematic plant (ideal_plant.h: joint angles = the last joint
 * targets, ground contact at or below -stance_height + 0.5 mm, every leg hearing the others'
 * states of the last tick). Run A starts from x[L1..R3], run B from the same stand
 * with left and right swapped. The plant and the bus are exactly symmetric, so every tick of
 * B must be A with the sides swapped: the state (swing), the PEP and the joint targets of
 * L_i in A equal those of R_i in B, bit for bit. The starts include near ties, where two
 * partners reach their PEPs in the same tick 0.2 mm apart and rule 1 one tick ahead decides
 * which lifts first (a fixed priority, left before right, would pick the same side in both
 * runs), and an exact tie, where neither side may go first. Both presets: the defaults and
 * the paper's controller.
 */
#include <math.h>
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <stdio.h>
#include <string.h>

#include <cmocka.h>

#include "walknet/agent.h"
#include "ideal_plant.h"

#define TICKS 1500 /* 15 s */

typedef struct {
    uint8_t swing[TICKS][WN_LEG_COUNT];
    wn_q16_t pep[TICKS][WN_LEG_COUNT];
    wn_q16_t jt[TICKS][WN_LEG_COUNT][WN_JOINTS];
    int steps[WN_LEG_COUNT];
} walk_t;

static void walk(int paper, int speed_mm_s, const wn_q16_t x[WN_LEG_COUNT], walk_t *w)
{
    static ideal_plant_t plant;
    wn_config_t cfg[WN_LEG_COUNT];
    wn_body_command_t cmd;
    int i, k, last[WN_LEG_COUNT] = {0};
    memset(w, 0, sizeof(*w));
    cmd.walk = 1;
    cmd.speed = WN_Q16_MILLI(speed_mm_s);
    for (i = 0; i < WN_LEG_COUNT; i++) {
        if (paper) {
            wn_config_paper(&cfg[i], (wn_leg_id_t)i);
        } else {
            wn_config_default(&cfg[i], (wn_leg_id_t)i);
        }
    }
    ideal_plant_init(&plant, cfg, x);
    for (k = 0; k < TICKS; k++) {
        wn_agent_output_t out[WN_LEG_COUNT];
        ideal_plant_tick(&plant, &cmd, out);
        for (i = 0; i < WN_LEG_COUNT; i++) {
            w->swing[k][i] = out[i].own.swing;
            w->pep[k][i] = out[i].own.pep_x;
            memcpy(w->jt[k][i], out[i].joint_target, sizeof(w->jt[k][i]));
            w->steps[i] += last[i] && !out[i].own.swing;
            last[i] = out[i].own.swing;
        }
    }
}

/* The partner of leg i on the other side. */
static int other_side(int i) { return (i + 3) % WN_LEG_COUNT; }

/* Run the stand and its mirror image; both walks must be mirror images tick by tick.
 * Returns the tick of the first lift-off in which two partners lift together in A (-1: none). */
static int check_mirrored(int paper, int speed_mm_s, const wn_q16_t x[WN_LEG_COUNT])
{
    static walk_t a, b;
    wn_q16_t xm[WN_LEG_COUNT];
    int i, k, together = -1;
    for (i = 0; i < WN_LEG_COUNT; i++) {
        xm[i] = x[other_side(i)];
    }
    walk(paper, speed_mm_s, x, &a);
    walk(paper, speed_mm_s, xm, &b);
    for (k = 0; k < TICKS; k++) {
        for (i = 0; i < WN_LEG_COUNT; i++) {
            const int m = other_side(i);
            if (a.swing[k][i] != b.swing[k][m] || a.pep[k][i] != b.pep[k][m] ||
                memcmp(a.jt[k][i], b.jt[k][m], sizeof(a.jt[k][i])) != 0) {
                fail_msg("%s, %d mm/s: tick %d, leg %s of the walk is not its mirror's %s",
                         paper ? "paper" : "defaults", speed_mm_s, k, wn_leg_name((wn_leg_id_t)i),
                         wn_leg_name((wn_leg_id_t)m));
            }
            if (k > 0 && together < 0 && i < 3 && a.swing[k][i] && !a.swing[k - 1][i] &&
                a.swing[k][m] && !a.swing[k - 1][m]) {
                together = k;
            }
        }
    }
    for (i = 0; i < WN_LEG_COUNT; i++) {
        assert_int_equal(a.steps[i], b.steps[other_side(i)]);
        assert_true(a.steps[i] >= 10);
    }
    return together;
}

#define MM(x) WN_Q16_MILLI(x)
#define UM(x) (WN_Q16_MILLI(x) / 1000)

/* Near ties: each contralateral pair 0.2 mm apart, the left leg behind in one segment and
 * the right leg in the others. */
static void test_near_ties_are_mirrored(void **state)
{
    const wn_q16_t x[WN_LEG_COUNT] = {MM(30) - UM(200), MM(0), MM(-30) - UM(200),
                                      MM(30), MM(0) - UM(200), MM(-30)};
    int speed;
    (void)state;
    for (speed = 60; speed <= 240; speed += 60) {
        (void)check_mirrored(0, speed, x);
        (void)check_mirrored(1, speed, x);
    }
}

/* An exact tie (Fig 7b's same-x start without noise): the walk is its own mirror image, so
 * partners that start together lift together; no side is preferred. */
static void test_exact_tie_favours_no_side(void **state)
{
    const wn_q16_t x[WN_LEG_COUNT] = {MM(24), MM(0), MM(-24), MM(24), MM(0), MM(-24)};
    (void)state;
    assert_true(check_mirrored(0, 120, x) > 0);
    assert_true(check_mirrored(1, 120, x) > 0);
}

/* Stands without a tie, seeded (xorshift), at three speeds. */
static void test_random_stands_are_mirrored(void **state)
{
    uint32_t r = 12345u;
    int n, i;
    (void)state;
    for (n = 0; n < 6; n++) {
        wn_q16_t x[WN_LEG_COUNT];
        for (i = 0; i < WN_LEG_COUNT; i++) {
            r ^= r << 13;
            r ^= r >> 17;
            r ^= r << 5;
            x[i] = MM(-35) + (wn_q16_t)(r % (uint32_t)MM(70));
        }
        (void)check_mirrored(n % 2, 60 + 60 * (n % 3), x);
    }
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_near_ties_are_mirrored),
        cmocka_unit_test(test_exact_tie_favours_no_side),
        cmocka_unit_test(test_random_stands_are_mirrored),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
