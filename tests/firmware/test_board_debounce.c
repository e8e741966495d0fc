/*
 * test_board_debounce.c - the foot switch debouncer (port/stm32f103/debounce.h): not valid
 * before WN_DEBOUNCE_SAMPLES equal samples, a change needs that many equal samples in a
 * row, bounces shorter than that never reach the agent.
 */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>

#include <cmocka.h>

#include "debounce.h"

static void test_valid_after_n_equal_samples(void **st)
{
    wn_debounce_t d;
    unsigned i;
    (void)st;
    wn_debounce_init(&d);
    for (i = 1; i < WN_DEBOUNCE_SAMPLES; ++i) {
        assert_int_equal(wn_debounce_sample(&d, 1), 0);
        assert_int_equal(d.valid, 0);
    }
    assert_int_equal(wn_debounce_sample(&d, 1), 1);
    assert_int_equal(d.valid, 1);
}

static void test_start_bouncing_delays_validity(void **st)
{
    wn_debounce_t d;
    unsigned i;
    (void)st;
    wn_debounce_init(&d);
    for (i = 0; i < 3u * WN_DEBOUNCE_SAMPLES; ++i) {
        (void)wn_debounce_sample(&d, (uint8_t)(i & 1u));
        assert_int_equal(d.valid, 0);
    }
    for (i = 0; i < WN_DEBOUNCE_SAMPLES; ++i) {
        (void)wn_debounce_sample(&d, 0);
    }
    assert_int_equal(d.valid, 1);
    assert_int_equal(d.state, 0);
}

static void test_bounces_are_filtered_edges_pass(void **st)
{
    wn_debounce_t d;
    unsigned i, k;
    (void)st;
    wn_debounce_init(&d);
    for (i = 0; i < WN_DEBOUNCE_SAMPLES; ++i) {
        (void)wn_debounce_sample(&d, 0);
    }
    /* touchdown with bounces of 1..N-1 samples: the state stays 0 through all of them */
    for (k = 1; k < WN_DEBOUNCE_SAMPLES; ++k) {
        for (i = 0; i < k; ++i) {
            assert_int_equal(wn_debounce_sample(&d, 1), 0);
        }
        assert_int_equal(wn_debounce_sample(&d, 0), 0);
    }
    /* a clean contact: exactly N samples later */
    for (i = 1; i < WN_DEBOUNCE_SAMPLES; ++i) {
        assert_int_equal(wn_debounce_sample(&d, 1), 0);
    }
    assert_int_equal(wn_debounce_sample(&d, 1), 1);
    /* a one-sample drop-out in stance is ignored, and restarts the count */
    assert_int_equal(wn_debounce_sample(&d, 0), 1);
    assert_int_equal(wn_debounce_sample(&d, 1), 1);
    for (i = 1; i < WN_DEBOUNCE_SAMPLES; ++i) {
        assert_int_equal(wn_debounce_sample(&d, 0), 1);
    }
    assert_int_equal(wn_debounce_sample(&d, 0), 0); /* lift-off */
    /* any non-zero raw value is contact */
    for (i = 0; i < WN_DEBOUNCE_SAMPLES; ++i) {
        (void)wn_debounce_sample(&d, 0x80);
    }
    assert_int_equal(d.state, 1);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_valid_after_n_equal_samples),
        cmocka_unit_test(test_start_bouncing_delays_validity),
        cmocka_unit_test(test_bounces_are_filtered_edges_pass),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
