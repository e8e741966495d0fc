/*
 * test_board_calib.c - the leg board's joint calibration (port/stm32f103/calib.h) and
 * CRC32 (crc32.h), compiled for the host from the same files as the board image.
 *
 * The expected numbers are worked out from the documented formulas (board_config.h) in
 * floating point here in the test, not copied from the implementation: the fixed-point
 * result must be within 1 LSB (angles) or exact (microseconds, rounded).
 */
#include <math.h>
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <string.h>

#include <cmocka.h>

#include "calib.h"
#include "crc32.h"

#define M_PI_ 3.14159265358979323846
#define RAD_PER_COUNT (1.5 * M_PI_ / 4095.0) /* 270 degrees over 0..4095 */

static wn_board_joint_cal_t joint(double centre_rad, int dir)
{
    wn_board_joint_cal_t c;
    memset(&c, 0, sizeof c);
    c.adc_centre_rad = (int32_t)lround(centre_rad * 65536.0);
    c.adc_rad_per_count = (int32_t)lround(dir * RAD_PER_COUNT * 268435456.0);
    c.pulse_centre_rad = c.adc_centre_rad;
    c.pulse_us_per_rad = (int32_t)lround(2000.0 / M_PI_ * 65536.0);
    c.adc_centre_counts = 2048;
    c.adc_min_counts = 32;
    c.adc_max_counts = 4063;
    c.pulse_centre_us = 1500;
    c.pulse_min_us = 500;
    c.pulse_max_us = 2500;
    c.direction = (int8_t)dir;
    return c;
}

static double q16(wn_q16_t v)
{
    return v / 65536.0;
}

static void test_adc_centre_and_slope(void **st)
{
    const wn_board_joint_cal_t c = joint(1.454, 1);
    wn_q16_t r = 0;
    int counts;
    (void)st;
    assert_int_equal(wn_calib_adc_to_rad(&c, 2048, &r), 0);
    assert_int_equal(r, c.adc_centre_rad);
    for (counts = 32; counts <= 4063; counts += 97) {
        double want = q16(c.adc_centre_rad) + (counts - 2048) * (c.adc_rad_per_count / 268435456.0);
        if (want > M_PI_) {
            want -= 2.0 * M_PI_; /* the agent's angles live in (-pi, pi] */
        }
        assert_int_equal(wn_calib_adc_to_rad(&c, (uint16_t)counts, &r), 0);
        assert_true(fabs(q16(r) - want) <= 1.0 / 65536.0);
    }
    /* 1000 counts are 1000 * 270/4095 degrees = 1.1508 rad */
    assert_int_equal(wn_calib_adc_to_rad(&c, 3048, &r), 0);
    assert_true(fabs(q16(r) - 1.454 - 1.15077) < 1e-4);
}

static void test_adc_direction_and_wrap(void **st)
{
    const wn_board_joint_cal_t left = joint(-2.373, -1);
    wn_q16_t r = 0;
    (void)st;
    /* counts above centre turn the joint the other way on a mirrored leg */
    assert_int_equal(wn_calib_adc_to_rad(&left, 2548, &r), 0);
    assert_true(fabs(q16(r) - (-2.373 - 500 * RAD_PER_COUNT)) <= 1.0 / 65536.0);
    /* -2.373 - 1.5 rad = -3.873 rad is beyond -pi: the angle comes back wrapped */
    assert_int_equal(wn_calib_adc_to_rad(&left, (uint16_t)(2048 + 1303), &r), 0);
    assert_true(q16(r) > 0.0 && q16(r) <= M_PI_);
    assert_true(fabs(q16(r) - (-2.373 - 1303 * RAD_PER_COUNT + 2.0 * M_PI_)) < 2.0 / 65536.0);
}

static void test_adc_outside_window_is_invalid(void **st)
{
    const wn_board_joint_cal_t c = joint(0.0, 1);
    wn_q16_t r = 12345;
    (void)st;
    assert_int_equal(wn_calib_adc_to_rad(&c, 31, &r), -1);
    assert_int_equal(wn_calib_adc_to_rad(&c, 4064, &r), -1);
    assert_int_equal(wn_calib_adc_to_rad(&c, 0xFFFF, &r), -1);
    assert_int_equal(r, 12345); /* untouched */
    assert_int_equal(wn_calib_adc_to_rad(&c, 32, &r), 0);
    assert_int_equal(wn_calib_adc_to_rad(&c, 4063, &r), 0);
}

static void test_pulse_centre_gain_and_clip(void **st)
{
    const wn_board_joint_cal_t c = joint(-1.571, 1);
    (void)st;
    assert_int_equal(wn_calib_rad_to_pulse_us(&c, c.pulse_centre_rad), 1500);
    /* +0.5 rad: 1500 + 0.5 * 2000/pi = 1818.3 -> 1818 */
    assert_int_equal(wn_calib_rad_to_pulse_us(&c, c.pulse_centre_rad + WN_Q16_MILLI(500)), 1818);
    assert_int_equal(wn_calib_rad_to_pulse_us(&c, c.pulse_centre_rad - WN_Q16_MILLI(500)), 1182);
    /* pi/2 away is exactly the end of the 500..2500 range; beyond it clips */
    assert_int_equal(wn_calib_rad_to_pulse_us(&c, c.pulse_centre_rad + WN_Q16_HALF_PI), 2500);
    assert_int_equal(wn_calib_rad_to_pulse_us(&c, c.pulse_centre_rad + WN_Q16_MILLI(2000)), 2500);
    assert_int_equal(wn_calib_rad_to_pulse_us(&c, c.pulse_centre_rad - WN_Q16_MILLI(2000)), 500);
}

static void test_pulse_direction_and_seam(void **st)
{
    wn_board_joint_cal_t c = joint(-2.373, 1);
    const wn_q16_t plus = c.pulse_centre_rad + WN_Q16_MILLI(300);
    uint16_t up;
    (void)st;
    up = wn_calib_rad_to_pulse_us(&c, plus);
    c.direction = -1;
    assert_int_equal(wn_calib_rad_to_pulse_us(&c, plus), 3000 - up); /* mirrored about 1500 */
    /* -2.373 - 1.0 rad wraps to +2.910 rad in the agent's (-pi, pi]: still 1.0 rad below
     * the centre for the servo, not 5.28 rad above it */
    c.direction = 1;
    assert_int_equal(wn_calib_rad_to_pulse_us(&c, wn_wrap_angle(c.pulse_centre_rad - WN_Q16_INT(1))),
                     (uint16_t)lround(1500.0 - 2000.0 / M_PI_));
}

static void test_sensors_all_or_nothing(void **st)
{
    wn_board_config_t cfg;
    wn_sensors_t s;
    uint16_t counts[WN_JOINTS] = {2048, 2100, 2000};
    int j;
    (void)st;
    memset(&cfg, 0, sizeof cfg);
    cfg.joint[0] = joint(-1.571, 1);
    cfg.joint[1] = joint(1.454, 1);
    cfg.joint[2] = joint(-2.373, 1);
    memset(&s, 0x55, sizeof s);
    assert_int_equal(wn_calib_sensors(&cfg, counts, 1u, &s), 0);
    assert_int_equal(s.ground_contact, 1);
    for (j = 0; j < WN_JOINTS; ++j) {
        wn_q16_t r;
        (void)wn_calib_adc_to_rad(&cfg.joint[j], counts[j], &r);
        assert_int_equal(s.joint_angle[j], r);
    }
    counts[1] = 4090; /* beta's wire broken */
    counts[2] = 5;
    {
        const wn_sensors_t before = s;
        assert_int_equal(wn_calib_sensors(&cfg, counts, 0u, &s), (1 << 1) | (1 << 2));
        assert_memory_equal(&before, &s, sizeof s);
    }
}

static void test_crc32_is_zlib(void **st)
{
    uint8_t b[256];
    unsigned i;
    (void)st;
    for (i = 0; i < 256u; ++i) {
        b[i] = (uint8_t)i;
    }
    /* values from Python: zlib.crc32(...) */
    assert_int_equal(wn_crc32((const uint8_t *)"123456789", 9), 0xCBF43926u);
    assert_int_equal(wn_crc32(b, 256), 0x29058C73u);
    assert_int_equal(wn_crc32(b, 0), 0u);
    assert_int_equal(wn_crc32((const uint8_t *)"walknet", 7), 0xCA45CB87u);
    /* incremental = whole */
    assert_int_equal(wn_crc32_update(wn_crc32(b, 100), b + 100, 156), 0x29058C73u);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_adc_centre_and_slope),
        cmocka_unit_test(test_adc_direction_and_wrap),
        cmocka_unit_test(test_adc_outside_window_is_invalid),
        cmocka_unit_test(test_pulse_centre_gain_and_clip),
        cmocka_unit_test(test_pulse_direction_and_seam),
        cmocka_unit_test(test_sensors_all_or_nothing),
        cmocka_unit_test(test_crc32_is_zlib),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
