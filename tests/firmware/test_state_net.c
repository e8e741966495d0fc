/*
 * test_state_net.c - the state network (paper section 2, Figs 2, 3, Table 1) as behaviour:
 * each net oscillates with the integrator plant of Figs 2c/3b, holds its state without
 * sensory input, switches on the right sensor, ignores the wrong one, stays in its
 * coding range under held sensors and huge inputs; the excitatory net is switched on
 * by a short impulse; and every net matches the float model (reference/state_net.py)
 * on golden vectors within a stated bound.
 */
#include <math.h>
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <stdio.h>

#include <cmocka.h>

#include "walknet/state_net.h"
#include "vectors/state_net_vectors.h"

static const wn_state_net_kind_t KINDS[3] = {WN_STATE_NET_EXCITATORY, WN_STATE_NET_INHIBITORY,
                                             WN_STATE_NET_MIXED};
static const char *const NAMES[3] = {"excitatory", "inhibitory", "mixed"};

/* Ticks a sensor needs to switch the net: the inhibitory net of Fig 2 goes through the
 * "both off" intermediate vector of Fig 2c (starred there), the trained nets do not. */
static int switch_ticks(wn_state_net_kind_t kind) { return kind == WN_STATE_NET_INHIBITORY ? 2 : 1; }

/* The integrator plant: position (Q16, in ticks of full speed) integrates RS - PS. */
typedef struct {
    wn_q16_t pos, length;
} plant_t;

static int plant_pep(const plant_t *p) { return p->pos <= 0; }
static int plant_aep(const plant_t *p) { return p->pos >= p->length; }

static void assert_net_in_range(const wn_state_net_t *n)
{
    const wn_q16_t off = wn_state_net_off(n->kind), on = wn_state_net_on(n->kind);
    assert_true(n->act[WN_UNIT_RS] >= off && n->act[WN_UNIT_RS] <= on);
    assert_true(n->act[WN_UNIT_PS] >= off && n->act[WN_UNIT_PS] <= on);
    assert_true(wn_state_net_rs(n) >= 0 && wn_state_net_rs(n) <= WN_Q16_ONE);
    assert_true(wn_state_net_ps(n) >= 0 && wn_state_net_ps(n) <= WN_Q16_ONE);
}

static void test_oscillates_with_integrator(void **state)
{
    int k;
    (void)state;
    for (k = 0; k < 3; k++) {
        wn_state_net_t n;
        plant_t p = {WN_Q16_INT(10), WN_Q16_INT(10)};
        int t, steps = 0, swings = 0, last_swing = 0, at_pep = 0;
        wn_q16_t lo = p.pos, hi = p.pos;
        wn_state_net_init(&n, KINDS[k], 0);
        for (t = 0; t < 240; t++) {
            int swing;
            wn_state_net_step(&n, plant_pep(&p), plant_aep(&p));
            p.pos = wn_add(p.pos, wn_sub(wn_state_net_rs(&n), wn_state_net_ps(&n)));
            lo = wn_min(lo, p.pos);
            hi = wn_max(hi, p.pos);
            swing = wn_state_net_in_return_stroke(&n);
            if (swing && !last_swing) {
                swings++;
                /* a return stroke starts only at the PEP */
                assert_true(p.pos <= WN_Q16_ONE);
            }
            if (plant_pep(&p)) {
                at_pep = 1;
            }
            if (plant_aep(&p) && at_pep) {
                steps++;
                at_pep = 0;
            }
            last_swing = swing;
            assert_net_in_range(&n);
        }
        printf("  %s: %d complete steps, %d return strokes in 240 ticks, position %.2f..%.2f\n",
               NAMES[k], steps, swings, (double)lo / 65536.0, (double)hi / 65536.0);
        /* One step is 2 x 10 ticks of travel plus 0..2 switching ticks. */
        assert_true(steps >= 10);
        assert_true(swings >= 10);
        /* The leg turns at the thresholds: at most one tick of overshoot. */
        assert_true(lo >= -WN_Q16_ONE && hi <= WN_Q16_INT(11));
    }
}

static void test_holds_state_without_sensors(void **state)
{
    int k, rs, t;
    (void)state;
    for (k = 0; k < 3; k++) {
        for (rs = 0; rs < 2; rs++) {
            wn_state_net_t n;
            wn_state_net_init(&n, KINDS[k], rs);
            for (t = 0; t < 200; t++) {
                wn_state_net_step(&n, 0, 0);
                assert_int_equal(wn_state_net_in_return_stroke(&n), rs);
                assert_int_equal(wn_state_net_rs(&n), rs ? WN_Q16_ONE : 0);
                assert_int_equal(wn_state_net_ps(&n), rs ? 0 : WN_Q16_ONE);
            }
        }
    }
}

static void test_switches_on_right_sensor(void **state)
{
    int k, t;
    (void)state;
    for (k = 0; k < 3; k++) {
        const int ticks = switch_ticks(KINDS[k]);
        wn_state_net_t n;
        /* power stroke + PEP reached -> return stroke */
        wn_state_net_init(&n, KINDS[k], 0);
        for (t = 1; t <= ticks; t++) {
            wn_state_net_step(&n, 1, 0);
            assert_int_equal(wn_state_net_in_return_stroke(&n), t == ticks);
        }
        assert_int_equal(wn_state_net_rs(&n), WN_Q16_ONE);
        assert_int_equal(wn_state_net_ps(&n), 0);
        /* return stroke + AEP reached -> power stroke */
        wn_state_net_init(&n, KINDS[k], 1);
        for (t = 1; t <= ticks; t++) {
            wn_state_net_step(&n, 0, 1);
            /* the both-off intermediate already counts as power stroke (a tie) */
            assert_int_equal(wn_state_net_in_return_stroke(&n), 0);
        }
        assert_int_equal(wn_state_net_rs(&n), 0);
        assert_int_equal(wn_state_net_ps(&n), WN_Q16_ONE);
        if (ticks == 2) {
            /* the Fig 2c intermediate: one tick with both motor units off */
            wn_state_net_init(&n, KINDS[k], 0);
            wn_state_net_step(&n, 1, 0);
            assert_int_equal(wn_state_net_rs(&n), 0);
            assert_int_equal(wn_state_net_ps(&n), 0);
        }
    }
}

static void test_ignores_wrong_sensor(void **state)
{
    int k, t;
    (void)state;
    for (k = 0; k < 3; k++) {
        wn_state_net_t n;
        wn_state_net_init(&n, KINDS[k], 0); /* power stroke: the AEP is behind us */
        for (t = 0; t < 100; t++) {
            wn_state_net_step(&n, 0, 1);
            assert_int_equal(wn_state_net_ps(&n), WN_Q16_ONE);
            assert_int_equal(wn_state_net_rs(&n), 0);
        }
        wn_state_net_init(&n, KINDS[k], 1); /* return stroke: the PEP is behind us */
        for (t = 0; t < 100; t++) {
            wn_state_net_step(&n, 1, 0);
            assert_int_equal(wn_state_net_rs(&n), WN_Q16_ONE);
            assert_int_equal(wn_state_net_ps(&n), 0);
        }
    }
}

static void test_excitatory_switched_on_by_impulse(void **state)
{
    int unit, t;
    (void)state;
    for (unit = 0; unit < 2; unit++) {
        wn_state_net_t n;
        wn_state_net_init_off(&n, WN_STATE_NET_EXCITATORY);
        for (t = 0; t < 50; t++) { /* off is a state too: nothing starts by itself */
            wn_state_net_step(&n, 0, 0);
            assert_int_equal(wn_state_net_rs(&n), 0);
            assert_int_equal(wn_state_net_ps(&n), 0);
        }
        /* one tick of input on one motor unit */
        wn_state_net_step_input(&n, 0, 0, unit == 0 ? WN_Q16_ONE : 0, unit == 1 ? WN_Q16_ONE : 0);
        for (t = 0; t < 100; t++) {
            wn_state_net_step(&n, 0, 0);
            assert_int_equal(wn_state_net_in_return_stroke(&n), unit == 0);
            assert_int_equal(unit == 0 ? wn_state_net_rs(&n) : wn_state_net_ps(&n), WN_Q16_ONE);
        }
    }
}

static void test_saturation_held_sensors(void **state)
{
    int k, rs, sensors, t;
    (void)state;
    for (k = 0; k < 3; k++) {
        for (rs = 0; rs < 2; rs++) {
            for (sensors = 1; sensors < 4; sensors++) {
                wn_state_net_t n;
                wn_state_net_init(&n, KINDS[k], rs);
                for (t = 0; t < 100; t++) {
                    wn_state_net_step(&n, sensors & 1, (sensors >> 1) & 1);
                    assert_net_in_range(&n);
                }
            }
            { /* huge external inputs saturate, never wrap */
                wn_state_net_t n;
                wn_state_net_init(&n, KINDS[k], rs);
                for (t = 0; t < 100; t++) {
                    const wn_q16_t e = (t & 1) ? WN_Q16_MAX : WN_Q16_MIN;
                    wn_state_net_step_input(&n, t & 2, t & 4, e, e);
                    assert_net_in_range(&n);
                    assert_int_equal(wn_state_net_ps(&n), (t & 1) ? WN_Q16_ONE : 0);
                }
            }
        }
    }
}

static void test_weights_of_fig3a(void **state)
{
    const wn_q16_t(*w)[WN_UNITS] = wn_state_net_weights(WN_STATE_NET_EXCITATORY);
    (void)state;
    /* Fig 3a: self-excitation, AEP inhibits RS and excites PS, PEP the opposite. */
    assert_int_equal(w[WN_UNIT_RS][WN_UNIT_RS], WN_Q16_ONE);
    assert_int_equal(w[WN_UNIT_PS][WN_UNIT_PS], WN_Q16_ONE);
    assert_int_equal(w[WN_UNIT_RS][WN_UNIT_AEP], -WN_Q16_ONE);
    assert_int_equal(w[WN_UNIT_PS][WN_UNIT_AEP], WN_Q16_ONE);
    assert_int_equal(w[WN_UNIT_RS][WN_UNIT_PEP], WN_Q16_ONE);
    assert_int_equal(w[WN_UNIT_PS][WN_UNIT_PEP], -WN_Q16_ONE);
    assert_int_equal(w[WN_UNIT_RS][WN_UNIT_PS], 0);
    /* Fig 2a: mutual inhibition plus tonic excitation */
    w = wn_state_net_weights(WN_STATE_NET_INHIBITORY);
    assert_true(w[WN_UNIT_RS][WN_UNIT_PS] < 0 && w[WN_UNIT_PS][WN_UNIT_RS] < 0);
    assert_true(wn_state_net_bias(WN_STATE_NET_INHIBITORY)[WN_UNIT_RS] > 0);
}

static void check_vectors(wn_state_net_kind_t kind, const sn_vector_t *v, const char *name)
{
    wn_state_net_t n;
    double max_err = 0.0;
    int t;
    wn_state_net_init(&n, kind, 0);
    for (t = 0; t < SN_VECTOR_TICKS; t++) {
        double e_rs, e_ps;
        wn_state_net_step_input(&n, v[t].pep, v[t].aep, v[t].ext_rs, v[t].ext_ps);
        e_rs = fabs((double)n.act[WN_UNIT_RS] / 65536.0 - v[t].rs) * 65536.0;
        e_ps = fabs((double)n.act[WN_UNIT_PS] / 65536.0 - v[t].ps) * 65536.0;
        max_err = fmax(max_err, fmax(e_rs, e_ps));
        /* the state decision must agree wherever the float model is not on a tie */
        if (fabs(v[t].rs - v[t].ps) > 1e-3) {
            assert_int_equal(wn_state_net_in_return_stroke(&n), v[t].rs > v[t].ps);
        }
    }
    printf("  %s: %d ticks, largest |C - float| = %.2f LSB\n", name, SN_VECTOR_TICKS, max_err);
    /* Bound: 4 rounded products per unit and tick, errors fed back through weights of
     * at most 1 in magnitude and the clamp: 16 LSB. */
    assert_true(max_err <= 16.0);
}

static void test_matches_float_model(void **state)
{
    (void)state;
    check_vectors(WN_STATE_NET_EXCITATORY, SN_VECTORS_EXCITATORY, "excitatory");
    check_vectors(WN_STATE_NET_INHIBITORY, SN_VECTORS_INHIBITORY, "inhibitory");
    check_vectors(WN_STATE_NET_MIXED, SN_VECTORS_MIXED, "mixed");
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_oscillates_with_integrator),
        cmocka_unit_test(test_holds_state_without_sensors),
        cmocka_unit_test(test_switches_on_right_sensor),
        cmocka_unit_test(test_ignores_wrong_sensor),
        cmocka_unit_test(test_excitatory_switched_on_by_impulse),
        cmocka_unit_test(test_saturation_held_sensors),
        cmocka_unit_test(test_weights_of_fig3a),
        cmocka_unit_test(test_matches_float_model),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
