/*
 * test_coordination_vectors.c - coordination mechanisms 1-4 (paper section 2, Figs 5, 6)
 * against the float reference model (host_sim/walknet_sim/reference/coordination.py).
 *
 * tools/vectors/coordination.py runs the float model for a front (L1), a middle (R2)
 * and a hind (L3) receiver on 2500 ticks of scripted neighbour tables (stance, swing,
 * touchdown pulses, lost/early ground contact, feet past the defaults, silent senders,
 * v = 0 and 0.03..0.25 m/s); this test replays the same Q16 inputs to
 * wn_coordination_step and compares tick by tick.
 * Bounds: shifts 1, 3, 4 and the AEP within 2 LSB (31 nm) of the float model; shift 2
 * and the PEP (which contains it) within 6 LSB times the larger rule-2 gain plus 2: the
 * band-pass of rule 2 rounds every unit to an LSB, which leaves its high-pass state a dead
 * band of 0.5 / k_H = 6 LSB (k_H = 10 ms / 120 ms, filters.c), scaled by the gain r2,
 * plus the two low-passes (measured: 8 LSB for the front leg's r2_ipsi 1.5, 11 allowed).
 * The sequence must exercise every mechanism (counts of ticks with each float
 * contribution and each C shift non-zero, the lower branch of the contralateral rule 3
 * and the contralateral rule 1 included), and the neighbour structure must show: no
 * rule 4 for a front leg, no rule 2 from behind for a hind leg.
 * Rule 1 one tick ahead (sender_lifting, which follows the senders' gaps from tick to
 * tick): the same answer as the float model on every tick, except where a sender's gap to
 * its PEP lies within 1 LSB of one tick of travel v dt (truncated to an LSB in the C); the
 * front and the middle receiver wait on some ticks, the left hind leg (no caudal
 * neighbour, left before right) never.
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
#include "walknet/coordination.h"
#include "vectors/coordination_vectors.h"

#define BOUND_LSB 2      /* shifts 1, 3, 4, AEP */
/* shift 2, PEP: the band-pass dead band times the larger rule-2 gain, see above */
static int32_t bound_rule2_lsb(const wn_config_t *cfg)
{
    const wn_q16_t g = wn_max(cfg->coordination.r2_ipsi, cfg->coordination.r2_contra);
    return (6 * g + WN_Q16_ONE - 1) / WN_Q16_ONE + 2;
}
#define MIN_TICKS 25 /* a mechanism counts as exercised when it acts on this many ticks */

static void test_config_matches_float_model(void **state)
{
    int r;
    (void)state;
    for (r = 0; r < CV_NRECV; r++) {
        wn_config_t c;
        wn_config_default(&c, (wn_leg_id_t)CV_RECV[r]);
#define SAME(a, b) assert_true(abs((int)((a) - (b))) <= 1)
        SAME(c.movement.pep_x, CV_CFG_PEP_X[r]);
        SAME(c.movement.aep_x, CV_CFG_AEP_X[r]);
        SAME(c.coordination.r1_ipsi, CV_CFG_R1_IPSI[r]);
        SAME(c.coordination.r1_rostral, CV_CFG_R1_ROSTRAL[r]);
        SAME(c.coordination.r1_contra, CV_CFG_R1_CONTRA[r]);
        SAME(c.coordination.r2_ipsi, CV_CFG_R2_IPSI[r]);
        SAME(c.coordination.r2_contra, CV_CFG_R2_CONTRA[r]);
        SAME(c.coordination.bp_tau_low_ms, CV_CFG_BP_TAU_LOW_MS[r]);
        SAME(c.coordination.bp_tau_high_ms, CV_CFG_BP_TAU_HIGH_MS[r]);
        SAME(c.coordination.r3_ipsi, CV_CFG_R3_IPSI[r]);
        SAME(c.coordination.r3_ipsi_start, CV_CFG_R3_IPSI_START[r]);
        SAME(c.coordination.r3_ipsi_log_v, CV_CFG_R3_IPSI_LOG_V[r]);
        SAME(c.coordination.r3_contra, CV_CFG_R3_CONTRA[r]);
        SAME(c.coordination.r3_contra_start, CV_CFG_R3_CONTRA_START[r]);
        SAME(c.coordination.r3_contra_v, CV_CFG_R3_CONTRA_V[r]);
        SAME(c.coordination.r3_contra_min, CV_CFG_R3_CONTRA_MIN[r]);
        SAME(c.coordination.r4_gain, CV_CFG_R4_GAIN[r]);
        SAME(c.coordination.r4_v, CV_CFG_R4_V[r]);
        SAME(c.coordination.r4_max, CV_CFG_R4_MAX[r]);
        SAME(c.coordination.v_ref, CV_CFG_V_REF[r]);
        SAME(c.coordination.pep_min_x, CV_CFG_PEP_MIN_X[r]);
        SAME(c.coordination.min_step, CV_CFG_MIN_STEP[r]);
        SAME(c.coordination.r3_width, CV_CFG_R3_WIDTH[r]);
        SAME(c.coordination.v_min_log, CV_CFG_V_MIN_LOG[r]);
#undef SAME
        assert_int_equal(c.movement.control_period_ms, CV_CFG_CONTROL_PERIOD_MS);
    }
}

static void load_table(wn_neighbour_table_t *nb, const cv_row_t *row)
{
    int i;
    memset(nb, 0, sizeof(*nb));
    for (i = 0; i < WN_LEG_COUNT; i++) {
        nb->leg[i].valid = row->nb[i].valid;
        nb->leg[i].state.swing = row->nb[i].swing;
        nb->leg[i].state.ground_contact = row->nb[i].gc;
        nb->leg[i].state.foot_x = row->nb[i].foot_x;
        nb->leg[i].state.foot_z = row->nb[i].foot_z;
        nb->leg[i].state.pep_x = row->nb[i].pep_x;
        nb->leg[i].state.ms_since_touchdown = row->nb[i].ms;
        nb->leg[i].state.held_back = row->nb[i].held;
    }
}

static int32_t track(int32_t max, int32_t a, int32_t b)
{
    int32_t d = abs(a - b);
    return d > max ? d : max;
}

static int count_flag(int r, unsigned flag)
{
    int k, n = 0;
    for (k = 0; k < CV_TICKS; k++) {
        n += (CV_ROWS[r][k].flags & flag) != 0;
    }
    return n;
}

/* A priority sender of this receiver whose gap is within 1 LSB of one tick of travel,
 * foot_x - pep_x == v dt (where the float and the truncated Q16 travel may differ). */
static int yield_boundary(const wn_config_t *cfg, const wn_neighbour_table_t *nb, wn_q16_t v)
{
    const wn_leg_id_t ids[2] = {wn_leg_caudal(cfg->leg), wn_leg_contralateral(cfg->leg)};
    const wn_q16_t travel = (wn_q16_t)(((int64_t)v * cfg->movement.control_period_ms) / 1000);
    int i;
    for (i = 0; i < 2; i++) {
        if (ids[i] < WN_LEG_COUNT && nb->leg[ids[i]].valid) {
            const wn_leg_state_t *s = &nb->leg[ids[i]].state;
            if (abs(s->foot_x - travel - s->pep_x) <= 1) {
                return 1;
            }
        }
    }
    return 0;
}

static void test_against_float_model(void **state)
{
    int r;
    (void)state;
    for (r = 0; r < CV_NRECV; r++) {
        const wn_leg_id_t leg = (wn_leg_id_t)CV_RECV[r];
        wn_config_t cfg;
        wn_coordination_t co;
        int k, i, nonzero[4] = {0, 0, 0, 0}, waits = 0, boundary = 0;
        int32_t max_shift[4] = {0, 0, 0, 0}, max_pep = 0, max_aep = 0;
        wn_config_default(&cfg, leg);
        wn_coordination_init(&co, &cfg);
        for (k = 0; k < CV_TICKS; k++) {
            const cv_row_t *row = &CV_ROWS[r][k];
            wn_neighbour_table_t nb;
            load_table(&nb, row);
            wn_coordination_step(&co, &cfg, &nb, row->v);
            for (i = 0; i < 4; i++) {
                max_shift[i] = track(max_shift[i], co.shift[i], row->shift[i]);
                nonzero[i] += co.shift[i] != 0;
            }
            max_pep = track(max_pep, co.pep_x, row->pep_x);
            max_aep = track(max_aep, co.aep_x, row->aep_x);
            /* rule 1 one tick ahead: the float model's answer but at a 1-LSB boundary */
            i = co.sender_lifting;
            waits += i;
            if (i != row->yield) {
                assert_true(yield_boundary(&cfg, &nb, row->v));
                boundary++;
            }
        }
        printf("coordination %s vs float (%d ticks): max |d shift1..4| %d %d %d %d LSB, "
               "max |dPEP| %d LSB, max |dAEP| %d LSB; ticks with shift1..4 != 0: %d %d %d %d\n",
               wn_leg_name(leg), CV_TICKS, max_shift[0], max_shift[1], max_shift[2], max_shift[3],
               max_pep, max_aep, nonzero[0], nonzero[1], nonzero[2], nonzero[3]);
        assert_true(max_shift[0] <= BOUND_LSB);
        assert_true(max_shift[1] <= bound_rule2_lsb(&cfg));
        assert_true(max_shift[2] <= BOUND_LSB);
        assert_true(max_shift[3] <= BOUND_LSB);
        assert_true(max_pep <= bound_rule2_lsb(&cfg));
        assert_true(max_aep <= BOUND_LSB);
        printf("rule 1 one tick ahead, %s: %d ticks of waiting, %d at a 1-LSB boundary\n",
               wn_leg_name(leg), waits, boundary);
        if (leg == WN_LEG_L3) {
            assert_int_equal(waits, 0); /* no caudal neighbour, and left before right */
        } else {
            assert_true(waits >= 10);
        }

        /* the sequence exercises what this receiver has neighbours for */
        assert_true(nonzero[1] >= MIN_TICKS);
        assert_true(nonzero[2] >= MIN_TICKS);
        assert_true(count_flag(r, CV_F_R2_CONTRA) >= MIN_TICKS);
        assert_true(count_flag(r, CV_F_R3_CONTRA) >= MIN_TICKS);
        assert_true(count_flag(r, CV_F_R3_CONTRA_BACK) >= MIN_TICKS); /* its lower branch */
        assert_true(count_flag(r, CV_F_R1_CONTRA) >= MIN_TICKS);
        /* rule 1 reaches every leg: from the caudal leg, or (r1_rostral) the rostral one */
        assert_true(nonzero[0] >= MIN_TICKS);
        assert_true(count_flag(r, CV_F_R1) >= MIN_TICKS);
        if (wn_leg_caudal(leg) != WN_LEG_COUNT) {
            assert_true(count_flag(r, CV_F_R2_IPSI) >= MIN_TICKS);
            assert_true(count_flag(r, CV_F_PEP_CLIP_LO) >= MIN_TICKS);
        } else {
            assert_int_equal(count_flag(r, CV_F_R2_IPSI), 0); /* a hind leg has no caudal neighbour */
        }
        if (wn_leg_rostral(leg) != WN_LEG_COUNT) {
            assert_true(nonzero[3] >= MIN_TICKS);
            assert_true(count_flag(r, CV_F_R3_IPSI) >= MIN_TICKS);
            assert_true(count_flag(r, CV_F_R4) >= MIN_TICKS);
            assert_true(count_flag(r, CV_F_R4_CLIP) >= 10);
            assert_true(count_flag(r, CV_F_PEP_CLIP_HI) >= 10);
        } else {
            assert_int_equal(nonzero[3], 0); /* a front leg has no rostral neighbour */
            assert_int_equal(count_flag(r, CV_F_R3_IPSI), 0);
        }
    }
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_config_matches_float_model),
        cmocka_unit_test(test_against_float_model),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
