/*
 * test_leg_movement_vectors.c - the tarsus movement (paper section 2, Figs 2, 4a)
 * against the float reference model (host_sim/walknet_sim/reference/movement.py).
 *
 * tools/vectors/movement.py drives the float model with a scripted leg for 4000 ticks
 * (stance at v = 0 and 0.03..0.25 m/s, swings with lifting and lowering, ground found
 * and ground missed, RS/PS ramps and partial values, an AEP that moves during the
 * swing and sometimes jumps behind the foot, re-anchoring transitions with a slipped
 * foot, every third swing hurried for a neighbour whose stance left runs down to 0); this
 * test replays the same Q16 inputs to wn_leg_movement_step.
 * Two comparisons:
 *  - one tick from the float state (teacher-forced: the C target, lowering flag and
 *    low-pass outputs are set to the float model's before each step): the target
 *    within 2 LSB, the lowering flag equal on every tick. This is the arithmetic of
 *    one tick.
 *  - free running (the C keeps its own state): the target integrates v * lp(PS) * dt
 *    in stance and (the hurried) swing speed * lp(RS) * dt in swing, so each tick's rounding (at most
 *    0.5 LSB for the product, plus the Q16 dt = 655/65536 s against 0.01 s, 5.5e-4
 *    relative) adds up until the next transition re-anchors it to the measured foot:
 *    |d target.x| <= 2 + ticks since the re-anchor / 2 LSB and at most 64 LSB (1 um);
 *    z is a contraction towards its reference, so |d target.z| <= 4 LSB always. The
 *    lowering flag equals the model's on every tick: both clamp x to exactly the AEP,
 *    so they could only differ if the AEP stopped within the x error of the target.
 * The sequence must exercise stance, swing, lifting, lowering and transitions.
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

#include "walknet/config.h"
#include "walknet/leg_movement.h"
#include "vectors/movement_vectors.h"

#define ONE_TICK_LSB 2
#define FREE_X_MAX_LSB 64
#define FREE_Z_LSB 4

static void test_config_matches_float_model(void **state)
{
    wn_config_t c;
    (void)state;
    wn_config_default(&c, (wn_leg_id_t)MV_LEG);
#define SAME(a, b) assert_true(abs((int)((a) - (b))) <= 1)
    SAME(c.movement.stance_height, MV_CFG_STANCE_HEIGHT);
    SAME(c.movement.pep_x, MV_CFG_PEP_X);
    SAME(c.movement.aep_x, MV_CFG_AEP_X);
    SAME(c.movement.swing_height, MV_CFG_SWING_HEIGHT);
    SAME(c.movement.swing_speed, MV_CFG_SWING_SPEED);
    SAME(c.movement.hurry_max, MV_CFG_HURRY_MAX);
    SAME(c.movement.height_gain, MV_CFG_HEIGHT_GAIN);
    SAME(c.movement.ground_search, MV_CFG_GROUND_SEARCH);
    SAME(c.movement.lowpass_tau_ms, MV_CFG_LOWPASS_TAU_MS);
    SAME(c.movement.max_lead, MV_CFG_MAX_LEAD);
#undef SAME
    assert_int_equal(c.movement.control_period_ms, MV_CFG_CONTROL_PERIOD_MS);
}

static wn_vec2_t step_row(wn_leg_movement_t *m, const wn_movement_params_t *p, const mv_row_t *r)
{
    wn_vec2_t foot;
    foot.x = r->fx;
    foot.z = r->fz;
    return wn_leg_movement_step(m, p, foot, r->rstroke, r->transition, r->rs, r->ps, r->v,
                                r->aep_x, r->sl);
}

static void init_leg(wn_leg_movement_t *m)
{
    wn_vec2_t foot0;
    foot0.x = MV_FOOT0_X;
    foot0.z = MV_FOOT0_Z;
    wn_leg_movement_init(m, foot0, 0);
}

static int32_t track(int32_t max, int32_t a, int32_t b)
{
    int32_t d = abs(a - b);
    return d > max ? d : max;
}

static void test_one_tick_from_float_state(void **state)
{
    wn_config_t cfg;
    wn_leg_movement_t m;
    int k;
    int32_t max_x = 0, max_z = 0;
    (void)state;
    wn_config_default(&cfg, (wn_leg_id_t)MV_LEG);
    init_leg(&m);
    for (k = 0; k < MV_TICKS; k++) {
        const mv_row_t *r = &MV_ROWS[k];
        wn_vec2_t t;
        if (k > 0) {
            const mv_row_t *prev = &MV_ROWS[k - 1];
            m.target.x = prev->tx;
            m.target.z = prev->tz;
            m.lowering = prev->lowering;
            m.rs_lp.y = prev->lrs;
            m.ps_lp.y = prev->lps;
        }
        t = step_row(&m, &cfg.movement, r);
        max_x = track(max_x, t.x, r->tx);
        max_z = track(max_z, t.z, r->tz);
        assert_int_equal(m.lowering, r->lowering);
    }
    printf("leg movement vs float, one tick from the float state (%d ticks): "
           "max |d target| x %d z %d LSB\n", MV_TICKS, max_x, max_z);
    assert_true(max_x <= ONE_TICK_LSB);
    assert_true(max_z <= ONE_TICK_LSB);
}

static void test_free_running(void **state)
{
    wn_config_t cfg;
    wn_leg_movement_t m;
    int k, since = 0, lowering_mismatch = 0;
    int n_stance = 0, n_swing = 0, n_lift = 0, n_lower = 0, n_trans = 0, n_hold = 0;
    int n_partial = 0, n_aep_behind = 0;
    int32_t max_x = 0, max_z = 0, max_x_excess = -1000;
    (void)state;
    wn_config_default(&cfg, (wn_leg_id_t)MV_LEG);
    init_leg(&m);
    for (k = 0; k < MV_TICKS; k++) {
        const mv_row_t *r = &MV_ROWS[k];
        const int32_t prev_tx = k > 0 ? MV_ROWS[k - 1].tx : MV_FOOT0_X;
        wn_vec2_t t = step_row(&m, &cfg.movement, r);
        int32_t dx = abs(t.x - r->tx), dz = abs(t.z - r->tz);
        since = r->transition ? 0 : since + 1;
        max_x = dx > max_x ? dx : max_x;
        max_z = dz > max_z ? dz : max_z;
        if (dx - (2 + since / 2) > max_x_excess) {
            max_x_excess = dx - (2 + since / 2);
        }
        lowering_mismatch += m.lowering != r->lowering;
        /* what the sequence covers (from the float model's side) */
        n_trans += r->transition;
        n_partial += r->rs > 0 && r->rs < WN_Q16_ONE;
        if (!r->rstroke) {
            n_stance++;
            n_hold += r->v == 0;
        } else {
            n_swing++;
            n_lower += r->lowering;
            n_lift += !r->lowering && r->tz > MV_ROWS[k > 0 ? k - 1 : 0].tz;
            /* the AEP moved behind the swinging foot (rule 4): lowering at once */
            n_aep_behind += !r->transition && prev_tx > r->aep_x + WN_Q16_MILLI(5);
        }
    }
    printf("leg movement vs float, free running (%d ticks, %d transitions): max |d target| "
           "x %d z %d LSB, x - (2 + ticks since re-anchor / 2) <= %d LSB, %d ticks of lowering "
           "mismatch\n", MV_TICKS, n_trans, max_x, max_z, max_x_excess, lowering_mismatch);
    printf("  covered: %d stance (%d at v = 0), %d swing (%d lifting, %d lowering), %d ticks "
           "of partial RS/PS, %d with the AEP behind the foot\n", n_stance, n_hold, n_swing, n_lift,
           n_lower, n_partial, n_aep_behind);
    assert_true(max_x_excess <= 0);
    assert_true(max_x <= FREE_X_MAX_LSB);
    assert_true(max_z <= FREE_Z_LSB);
    assert_int_equal(lowering_mismatch, 0);
    assert_true(n_trans >= 40);
    assert_true(n_stance >= 1000 && n_swing >= 500);
    assert_true(n_hold >= 100);
    assert_true(n_lift >= 100 && n_lower >= 100);
    assert_true(n_partial >= 100);
    assert_true(n_aep_behind >= 8);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_config_matches_float_model),
        cmocka_unit_test(test_one_tick_from_float_state),
        cmocka_unit_test(test_free_running),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
