/*
 * test_walk_kinematic.c - six leg agents closed loop against an ideal kinematic plant.
 *
 * The plant: each leg's joint angles are its last joint targets (perfect servos); a leg
 * has ground contact when its foot is at or below -stance_height (plus a 0.5 mm
 * switching margin of the contact sensor, since the MMC net leaves a small residual).
 * Each tick every agent sees the other legs' broadcast states of the previous tick, as
 * on the bus. There is no phase offset anywhere: whatever gait appears EMERGES from the
 * coordination rules (paper section 3). Asserted:
 *   - at a high speed the tripod class dominates ({L1,R2,L3} / {R1,L2,R3} in swing),
 *     at a low speed wave + tetrapod dominate;
 *   - swing duration nearly constant across speeds, stance duration falls with speed;
 *   - from a same-x start (Fig 7b) and seeded random starts the same gait class
 *     dominates after a few steps as from the default start;
 *   - in the settled walk never fewer than 3 legs on the ground.
 * The measured numbers are printed (docs/firmware.md section 7 quotes them).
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

enum { C_TRIPOD, C_TETRAPOD, C_WAVE, C_ALL_DOWN, C_OTHER, C_N };
static const char *const class_name[C_N] = {"tripod", "tetrapod", "wave", "all_down", "other"};

#define TICK_MS IDEAL_PLANT_TICK_MS
#define SIM_S 40
#define SETTLE_STEPS 5 /* steps of every leg before the gait is measured */
#define MAX_EVENTS 512

typedef struct {
    double v;
    double frac[C_N];            /* share of settled ticks in each class */
    double swing_s, stance_s;    /* mean durations in the settled part, s */
    int min_stance_legs;         /* fewest legs on the ground, settled part */
    int min_stance_legs_all;     /* fewest legs on the ground, whole run after 1 s */
    double settle_s;             /* time when every leg had made SETTLE_STEPS steps */
    int steps[WN_LEG_COUNT];
    int dominant;
} result_t;

static int classify(const int sw[WN_LEG_COUNT])
{
    int n = 0, i, a = -1, b = -1;
    for (i = 0; i < WN_LEG_COUNT; i++) {
        if (sw[i]) {
            if (a < 0) {
                a = i;
            } else if (b < 0) {
                b = i;
            }
            n++;
        }
    }
    if (n == 0) {
        return C_ALL_DOWN;
    }
    if (n == 1) {
        return C_WAVE;
    }
    if (n == 2) {
        /* a diagonal pair: opposite sides, different segments */
        return ((a < 3) != (b < 3) && a % 3 != b % 3) ? C_TETRAPOD : C_OTHER;
    }
    if (n == 3 && ((sw[0] && sw[4] && sw[2]) || (sw[3] && sw[1] && sw[5]))) {
        return C_TRIPOD;
    }
    return C_OTHER;
}

static void simulate(double v, const double start_x[WN_LEG_COUNT], result_t *r)
{
    static ideal_plant_t plant;
    wn_config_t cfg[WN_LEG_COUNT];
    wn_q16_t x0[WN_LEG_COUNT];
    int last_sw[WN_LEG_COUNT] = {0};
    int lo_n[WN_LEG_COUNT] = {0}, td_n[WN_LEG_COUNT] = {0};
    static int lo[WN_LEG_COUNT][MAX_EVENTS], td[WN_LEG_COUNT][MAX_EVENTS];
    long cls[C_N] = {0}, settled_ticks = 0;
    int settle_tick = -1, i, j, k, c;
    const int ticks = SIM_S * 1000 / TICK_MS;
    double sw_sum = 0.0, st_sum = 0.0;
    int sw_n = 0, st_n = 0;
    wn_body_command_t cmd;

    memset(r, 0, sizeof(*r));
    r->v = v;
    r->min_stance_legs = WN_LEG_COUNT;
    r->min_stance_legs_all = WN_LEG_COUNT;
    cmd.walk = 1;
    cmd.speed = (wn_q16_t)lround(v * 65536.0);
    for (i = 0; i < WN_LEG_COUNT; i++) {
        wn_config_default(&cfg[i], (wn_leg_id_t)i);
        x0[i] = (wn_q16_t)lround(start_x[i] * 65536.0);
    }
    ideal_plant_init(&plant, cfg, x0);
    for (k = 0; k < ticks; k++) {
        wn_agent_output_t out[WN_LEG_COUNT];
        int sw[WN_LEG_COUNT], down = 0;
        ideal_plant_tick(&plant, &cmd, out);
        for (i = 0; i < WN_LEG_COUNT; i++) {
            sw[i] = out[i].own.swing;
            down += !sw[i];
            if (sw[i] && !last_sw[i] && lo_n[i] < MAX_EVENTS) {
                lo[i][lo_n[i]++] = k;
            }
            if (!sw[i] && last_sw[i] && td_n[i] < MAX_EVENTS) {
                td[i][td_n[i]++] = k;
            }
            last_sw[i] = sw[i];
        }
        if (settle_tick < 0) {
            int all = 1;
            for (i = 0; i < WN_LEG_COUNT; i++) {
                all = all && td_n[i] >= SETTLE_STEPS;
            }
            if (all) {
                settle_tick = k;
            }
        }
        if (k >= 100 && down < r->min_stance_legs_all) {
            r->min_stance_legs_all = down;
        }
        if (settle_tick >= 0) {
            cls[classify(sw)]++;
            settled_ticks++;
            if (down < r->min_stance_legs) {
                r->min_stance_legs = down;
            }
        }
    }
    r->settle_s = settle_tick < 0 ? -1.0 : settle_tick * TICK_MS / 1000.0;
    r->dominant = 0;
    for (c = 0; c < C_N; c++) {
        r->frac[c] = settled_ticks ? (double)cls[c] / (double)settled_ticks : 0.0;
        if (r->frac[c] > r->frac[r->dominant]) {
            r->dominant = c;
        }
    }
    for (i = 0; i < WN_LEG_COUNT; i++) {
        r->steps[i] = td_n[i];
        for (j = 0; j < lo_n[i]; j++) {
            int t0 = lo[i][j], m;
            if (t0 < settle_tick) {
                continue;
            }
            for (m = 0; m < td_n[i]; m++) {
                if (td[i][m] > t0) {
                    sw_sum += (td[i][m] - t0) * TICK_MS / 1000.0;
                    sw_n++;
                    break;
                }
            }
        }
        for (j = 0; j < td_n[i]; j++) {
            int t0 = td[i][j], m;
            if (t0 < settle_tick) {
                continue;
            }
            for (m = 0; m < lo_n[i]; m++) {
                if (lo[i][m] > t0) {
                    st_sum += (lo[i][m] - t0) * TICK_MS / 1000.0;
                    st_n++;
                    break;
                }
            }
        }
    }
    r->swing_s = sw_n ? sw_sum / sw_n : 0.0;
    r->stance_s = st_n ? st_sum / st_n : 0.0;
}

static void print_result(const char *start, const result_t *r)
{
    int c;
    printf("v=%.3f start=%-8s settle=%5.2fs swing=%.3fs stance=%.3fs min_down=%d (all %d) ",
           r->v, start, r->settle_s, r->swing_s, r->stance_s, r->min_stance_legs,
           r->min_stance_legs_all);
    for (c = 0; c < C_N; c++) {
        printf("%s=%.3f ", class_name[c], r->frac[c]);
    }
    printf("steps L1=%d\n", r->steps[0]);
}

/* Default start: a plain spread of start positions, no gait built in. */
static const double START_DEFAULT[WN_LEG_COUNT] = {0.030, 0.000, -0.030, -0.010, 0.020, 0.000};
/* Same-x: contralateral legs at the same x (Fig 7b), to within 2.5 mm. The ideal plant is
 * perfectly symmetric and time is discrete, so an exactly symmetric start is a fixed point
 * that only the world can break: two legs whose PEP crossings fall into the same 10 ms tick
 * are indistinguishable to any rule. 2.5 mm is one tick of stance travel at the fastest
 * speed (0.25 m/s); in the Box2D simulator an exactly symmetric start breaks by itself and
 * the agents are the same on both sides. The test asks whether the rules turn this small
 * difference into the normal alternation, as in Fig 7b. */
static const double START_SAMEX[WN_LEG_COUNT] = {0.030, 0.000, -0.030, 0.0275, -0.0025, -0.0325};

static void random_start(unsigned seed, double x[WN_LEG_COUNT])
{
    uint32_t s = seed * 2654435761u + 12345u;
    int i;
    for (i = 0; i < WN_LEG_COUNT; i++) {
        s = s * 1664525u + 1013904223u;
        x[i] = -0.035 + 0.070 * (double)(s >> 8) / 16777216.0;
    }
}

#define V_SLOW 0.05
#define V_MID 0.12
#define V_FAST 0.25

static result_t res_default[3];
static const double speeds[3] = {V_SLOW, V_MID, V_FAST};

static int group_setup(void **state)
{
    int i;
    (void)state;
    for (i = 0; i < 3; i++) {
        simulate(speeds[i], START_DEFAULT, &res_default[i]);
        print_result("default", &res_default[i]);
    }
    return 0;
}

static void test_gait_by_speed(void **state)
{
    const result_t *slow = &res_default[0], *fast = &res_default[2];
    (void)state;
    /* fast: tripod dominates */
    assert_int_equal(fast->dominant, C_TRIPOD);
    assert_true(fast->frac[C_TRIPOD] > 0.6);
    /* slow: wave + tetrapod dominate, hardly any tripod */
    assert_true(slow->frac[C_WAVE] + slow->frac[C_TETRAPOD] > 0.5);
    assert_true(slow->frac[C_TRIPOD] < 0.05);
    assert_true(slow->frac[C_WAVE] + slow->frac[C_TETRAPOD] >
                slow->frac[C_TRIPOD] + slow->frac[C_OTHER]);
}

static void test_swing_constant_stance_falls(void **state)
{
    double lo = 1e9, hi = 0.0;
    int i;
    (void)state;
    for (i = 0; i < 3; i++) {
        lo = fmin(lo, res_default[i].swing_s);
        hi = fmax(hi, res_default[i].swing_s);
        assert_true(res_default[i].swing_s > 0.0);
    }
    assert_true(hi / lo < 1.25); /* swing nearly speed independent */
    assert_true(res_default[0].stance_s > res_default[1].stance_s);
    assert_true(res_default[1].stance_s > res_default[2].stance_s);
    assert_true(res_default[0].stance_s > 3.0 * res_default[2].stance_s);
}

static void test_support(void **state)
{
    (void)state;
    assert_true(res_default[0].min_stance_legs >= 3);
    assert_true(res_default[1].min_stance_legs >= 3);
    assert_true(res_default[2].min_stance_legs >= 3);
}

/* The dominant class among the walking classes tripod, tetrapod, wave. */
static int walking_class(const result_t *r)
{
    int best = C_TRIPOD, c;
    for (c = C_TETRAPOD; c <= C_WAVE; c++) {
        if (r->frac[c] > r->frac[best]) {
            best = c;
        }
    }
    return best;
}

static void check_start(const char *name, const double x[WN_LEG_COUNT])
{
    int i;
    for (i = 0; i < 3; i++) {
        result_t r;
        simulate(speeds[i], x, &r);
        print_result(name, &r);
        assert_true(r.settle_s > 0.0);
        /* "a few steps": once every leg has made SETTLE_STEPS steps the same gait
         * class (of tripod, tetrapod, wave) dominates as from the default start, and
         * the tripod share is similar (at a low speed wave and a wave/tetrapod mix
         * are both stable, so only the class is compared there) */
        assert_int_equal(walking_class(&r), walking_class(&res_default[i]));
        assert_true(fabs(r.frac[C_TRIPOD] - res_default[i].frac[C_TRIPOD]) < 0.15);
        assert_true(r.min_stance_legs >= 3);
    }
}

static void test_same_x_start(void **state)
{
    (void)state;
    check_start("same-x", START_SAMEX);
}

static void test_random_starts(void **state)
{
    unsigned seed;
    (void)state;
    for (seed = 1; seed <= 3; seed++) {
        double x[WN_LEG_COUNT];
        char name[16];
        random_start(seed, x);
        snprintf(name, sizeof(name), "random%u", seed);
        check_start(name, x);
    }
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_gait_by_speed),
        cmocka_unit_test(test_swing_constant_stance_falls),
        cmocka_unit_test(test_support),
        cmocka_unit_test(test_same_x_start),
        cmocka_unit_test(test_random_starts),
    };
    return cmocka_run_group_tests(tests, group_setup, NULL);
}
