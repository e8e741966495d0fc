/*
 * test_filters.c - the low-pass unit (section 2) and the band-pass net of Fig 6:
 * step response of the low-pass (63 % at tau), the band-pass removes DC, turns a
 * touchdown (jump then ramp down, as rule 2 sees the caudal leg) into a delayed pulse,
 * matches the float model (reference/filters.py) on golden vectors, and saturates
 * instead of wrapping at the edges of the Q range.
 */
#include <math.h>
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>

#include <cmocka.h>

#include "walknet/filters.h"
#include "vectors/filters_vectors.h"

static wn_q16_t ms(int v) { return WN_Q16_INT(v); }

/* Number of updates until a unit step reaches 1 - 1/e. */
static int lowpass_rise_updates(int tau_ms, uint16_t dt_ms, wn_q16_t amplitude)
{
    wn_lowpass_t f;
    const int64_t goal = (int64_t)amplitude * 632121 / 1000000; /* 1 - 1/e */
    int k;
    wn_lowpass_init(&f, 0);
    for (k = 1; k < 100000; k++) {
        const wn_q16_t y = wn_lowpass_step(&f, amplitude, ms(tau_ms), dt_ms);
        if ((amplitude > 0 && y >= goal) || (amplitude < 0 && y <= goal)) {
            return k;
        }
    }
    return -1;
}

static void test_lowpass_63_percent_at_tau(void **state)
{
    static const int taus[] = {30, 50, 100, 150, 300, 1000};
    static const uint16_t dts[] = {1, 5, 10};
    size_t i, j;
    (void)state;
    for (i = 0; i < sizeof taus / sizeof taus[0]; i++) {
        for (j = 0; j < sizeof dts / sizeof dts[0]; j++) {
            const int tau_ticks = taus[i] / dts[j];
            const int up = lowpass_rise_updates(taus[i], dts[j], WN_Q16_ONE);
            const int down = lowpass_rise_updates(taus[i], dts[j], -WN_Q16_INT(3));
            if (dts[j] == 10 && taus[i] == 100) {
                printf("  tau 100 ms, dt 10 ms: 63.2 %% after %d updates (tau = %d ticks)\n", up,
                       tau_ticks);
            }
            if (up < tau_ticks - 1 || up > tau_ticks + 1 || down < tau_ticks - 1 || down > tau_ticks + 1) {
                printf("  tau %d dt %d: up %d down %d\n", taus[i], dts[j], up, down);
            }
            assert_true(up >= tau_ticks - 1 && up <= tau_ticks + 1);
            assert_true(down >= tau_ticks - 1 && down <= tau_ticks + 1);
        }
    }
}

static void test_lowpass_settles_and_fast_tau(void **state)
{
    wn_lowpass_t f;
    int k;
    (void)state;
    wn_lowpass_init(&f, WN_Q16_INT(-2));
    for (k = 0; k < 2000; k++) {
        (void)wn_lowpass_step(&f, WN_Q16_ONE, ms(100), 10);
    }
    /* rounding dead band: 0.5 / k LSB = 5 LSB for k = 0.1 */
    printf("  settled at %d LSB from the input (tau 100 ms, dt 10 ms)\n", (int)(WN_Q16_ONE - f.y));
    assert_true(abs(WN_Q16_ONE - f.y) <= 5);
    /* a time constant of at most one tick follows the input at once */
    assert_int_equal(wn_lowpass_step(&f, 12345, ms(10), 10), 12345);
    assert_int_equal(wn_lowpass_step(&f, -777, 0, 10), -777);
}

static void test_bandpass_dc_decays(void **state)
{
    wn_bandpass_t f;
    wn_q16_t y = 0, first = 0;
    int k;
    (void)state;
    wn_bandpass_init(&f);
    for (k = 0; k < 600; k++) {
        y = wn_bandpass_step(&f, WN_Q16_MILLI(120), ms(50), ms(150), 10);
        if (k == 12) {
            first = y;
        }
    }
    printf("  DC 0.12: output %.4f at tick 12, %d LSB after 6 s\n", (double)first / 65536.0, (int)y);
    assert_true(first > WN_Q16_MILLI(40));
    /* dead bands of the three units: a few LSB at most */
    assert_true(abs(y) <= 16);
}

/* Touchdown of the caudal leg as rule 2 sees it: GC * (foot_x - pep), jumping to the
 * step length at touchdown and ramping down at the stance speed. */
static int bandpass_touchdown_peak(wn_q16_t step, int speed_mm_per_s, wn_q16_t *peak,
                                   int *went_negative)
{
    wn_bandpass_t f;
    int k, peak_k = -1;
    *peak = WN_Q16_MIN;
    *went_negative = 0;
    wn_bandpass_init(&f);
    for (k = 0; k < 200; k++) {
        const wn_q16_t x = wn_max(
            0, wn_sub(step, (wn_q16_t)((int64_t)speed_mm_per_s * k * FL_DT_MS * 65536 / 1000000)));
        const wn_q16_t y = wn_bandpass_step(&f, x, ms(FL_TAU_LOW_MS), ms(FL_TAU_HIGH_MS), FL_DT_MS);
        if (y > *peak) {
            *peak = y;
            peak_k = k;
        }
        if (y < 0) {
            *went_negative = 1;
        }
    }
    return peak_k;
}

static void test_bandpass_touchdown_pulse(void **state)
{
    wn_q16_t peak;
    int neg;
    const int k = bandpass_touchdown_peak(WN_Q16_MILLI(120), 100, &peak, &neg);
    (void)state;
    printf("  touchdown 0.12 m at 0.1 m/s, tau 50/150 ms: peak %.4f m at tick %d (%d ms after "
           "touchdown); float model: %.4f at tick %d\n",
           (double)peak / 65536.0, k, k * FL_DT_MS, FL_TOUCHDOWN_PEAK_VALUE, FL_TOUCHDOWN_PEAK_TICK);
    /* a pulse some time after touchdown, not at it */
    assert_true(k >= 5);
    assert_true(abs(k - FL_TOUCHDOWN_PEAK_TICK) <= 1);
    assert_true(fabs((double)peak / 65536.0 - FL_TOUCHDOWN_PEAK_VALUE) < 1e-3);
    /* the ramp down makes the output negative later: the caller's rectifier ends the pulse */
    assert_true(neg);
    /* a pure step (speed 0): the slowest case of the pulse */
    {
        const int ks = bandpass_touchdown_peak(WN_Q16_ONE, 0, &peak, &neg);
        printf("  unit step: peak %.4f at tick %d (%d ms); float model %.4f at tick %d\n",
               (double)peak / 65536.0, ks, ks * FL_DT_MS, FL_STEP_PEAK_VALUE, FL_STEP_PEAK_TICK);
        assert_true(abs(ks - FL_STEP_PEAK_TICK) <= 1);
        assert_true(fabs((double)peak / 65536.0 - FL_STEP_PEAK_VALUE) < 1e-3);
        assert_true(ks >= k);
    }
}

static void test_matches_float_model(void **state)
{
    wn_lowpass_t lp;
    wn_bandpass_t bp;
    double e_lp = 0.0, e_bp = 0.0;
    int k;
    (void)state;
    wn_lowpass_init(&lp, 0);
    wn_bandpass_init(&bp);
    for (k = 0; k < FL_VECTOR_TICKS; k++) {
        const wn_q16_t x = FL_VECTORS[k].x;
        const wn_q16_t y = wn_lowpass_step(&lp, x, ms(FL_TAU_LP_MS), FL_DT_MS);
        const wn_q16_t b = wn_bandpass_step(&bp, x, ms(FL_TAU_LOW_MS), ms(FL_TAU_HIGH_MS), FL_DT_MS);
        e_lp = fmax(e_lp, fabs((double)y / 65536.0 - FL_VECTORS[k].lowpass) * 65536.0);
        e_bp = fmax(e_bp, fabs((double)b / 65536.0 - FL_VECTORS[k].bandpass) * 65536.0);
    }
    printf("  %d ticks: largest |C - float| low-pass %.2f LSB, band-pass %.2f LSB\n",
           FL_VECTOR_TICKS, e_lp, e_bp);
    /* Bound: the rounding dead bands (0.5/k LSB per unit: 5, 2.5 + 2.5 + 7.5) */
    assert_true(e_lp <= 6.0);
    assert_true(e_bp <= 16.0);
}

static void test_edges_of_q_range(void **state)
{
    wn_lowpass_t lp;
    wn_bandpass_t bp;
    wn_q16_t prev;
    int k, i;
    (void)state;
    /* full-scale step from MIN to MAX: rises monotonically, never wraps */
    wn_lowpass_init(&lp, WN_Q16_MIN);
    prev = WN_Q16_MIN;
    for (k = 0; k < 500; k++) {
        const wn_q16_t y = wn_lowpass_step(&lp, WN_Q16_MAX, ms(100), 10);
        assert_true(y >= prev);
        prev = y;
    }
    assert_true(prev > WN_Q16_MAX - 16);
    /* and back down */
    for (k = 0; k < 500; k++) {
        const wn_q16_t y = wn_lowpass_step(&lp, WN_Q16_MIN, ms(100), 10);
        assert_true(y <= prev);
        prev = y;
    }
    assert_true(prev < WN_Q16_MIN + 16);
    /* band-pass: full-scale steps give outputs of the right sign (saturated, not wrapped) */
    wn_bandpass_init(&bp);
    for (i = 0; i < 4; i++) {
        const wn_q16_t x = (i & 1) ? WN_Q16_MIN : WN_Q16_MAX;
        for (k = 0; k < 150; k++) {
            const wn_q16_t y = wn_bandpass_step(&bp, x, ms(50), ms(150), 10);
            if (k >= 1 && k <= 20) {
                assert_true(x > 0 ? y > 0 : y < 0);
            }
        }
    }
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_lowpass_63_percent_at_tau),
        cmocka_unit_test(test_lowpass_settles_and_fast_tau),
        cmocka_unit_test(test_bandpass_dc_decays),
        cmocka_unit_test(test_bandpass_touchdown_pulse),
        cmocka_unit_test(test_matches_float_model),
        cmocka_unit_test(test_edges_of_q_range),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
