/*
 * test_fixed.c - fixed.c against a double-precision reference.
 *
 * Each function is swept densely over the part of its domain the controller uses,
 * sampled (deterministic pseudo-random and strided) over the whole int32 domain, and
 * probed at the edges of the Q range. The largest error is printed in LSB (1 LSB =
 * 2^-16) and asserted against the bound stated next to each test.
 */
#include <math.h>
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <stdio.h>

#include <cmocka.h>

#include "walknet/fixed.h"

#define TEST_PI 3.14159265358979323846 /* M_PI is not C99 */

static double q2d(wn_q16_t v) { return (double)v / 65536.0; }

/* Round to nearest, ties away from zero, saturate: the exact spec of every op. */
static double sat_lsb(double lsb)
{
    if (lsb > 2147483647.0) {
        return 2147483647.0;
    }
    if (lsb < -2147483648.0) {
        return -2147483648.0;
    }
    return lsb;
}

/* Deterministic generator (xorshift64*), so a failure is reproducible. */
static uint64_t rng_state = 0x9E3779B97F4A7C15ull;
static uint32_t rng32(void)
{
    rng_state ^= rng_state >> 12;
    rng_state ^= rng_state << 25;
    rng_state ^= rng_state >> 27;
    return (uint32_t)((rng_state * 0x2545F4914F6CDD1Dull) >> 32);
}
/* A random int32 with a log-uniform magnitude (all bit lengths equally likely). */
static int32_t rng_logq(void)
{
    const unsigned bits = rng32() % 32u;
    const uint32_t mask = bits >= 31u ? 0x7FFFFFFFu : ((1u << bits) - 1u) | (1u << bits);
    int32_t v = (int32_t)(rng32() & mask & 0x7FFFFFFFu);
    return (rng32() & 1u) ? -v : v;
}

static const int32_t edges[] = {0, 1, -1, 2, -2, 32767, 32768, -32768, 65535, 65536, -65536,
                                65537, 46340, 46341, 0x7FFF, 0x10000, 0x7FFFFF, 0x1000000,
                                INT32_MAX, INT32_MIN, INT32_MAX - 1, INT32_MIN + 1, 0x40000000,
                                -0x40000000, 205887, -205887, 102944, 411775};
#define N_EDGES (sizeof(edges) / sizeof(edges[0]))

static void track(double *maxerr, double err)
{
    err = fabs(err);
    if (err > *maxerr) {
        *maxerr = err;
    }
}

/* ---- add, sub, neg, abs, clamp, min, max, sat32: exact ---- */
static void test_add_sub_neg_abs(void **s)
{
    (void)s;
    for (size_t i = 0; i < N_EDGES; i++) {
        for (size_t j = 0; j < N_EDGES; j++) {
            const int64_t a = edges[i], b = edges[j];
            assert_int_equal(wn_add(edges[i], edges[j]), (int32_t)sat_lsb((double)(a + b)));
            assert_int_equal(wn_sub(edges[i], edges[j]), (int32_t)sat_lsb((double)(a - b)));
        }
        assert_int_equal(wn_neg(edges[i]), (int32_t)sat_lsb(-(double)edges[i]));
        assert_int_equal(wn_abs(edges[i]), (int32_t)sat_lsb(fabs((double)edges[i])));
    }
    for (int k = 0; k < 200000; k++) {
        const int32_t a = (int32_t)rng32(), b = (int32_t)rng32();
        assert_int_equal(wn_add(a, b), (int32_t)sat_lsb((double)a + (double)b));
        assert_int_equal(wn_sub(a, b), (int32_t)sat_lsb((double)a - (double)b));
    }
    assert_int_equal(wn_add(INT32_MAX, 1), INT32_MAX);
    assert_int_equal(wn_sub(INT32_MIN, 1), INT32_MIN);
    assert_int_equal(wn_neg(INT32_MIN), INT32_MAX);
    assert_int_equal(wn_abs(INT32_MIN), INT32_MAX);
    assert_int_equal(wn_sat32((int64_t)1 << 40), INT32_MAX);
    assert_int_equal(wn_sat32(-((int64_t)1 << 40)), INT32_MIN);
    assert_int_equal(wn_sat32(-12345), -12345);
    assert_int_equal(wn_clamp(5, -3, 3), 3);
    assert_int_equal(wn_clamp(-5, -3, 3), -3);
    assert_int_equal(wn_clamp(2, -3, 3), 2);
    assert_int_equal(wn_min(INT32_MIN, 0), INT32_MIN);
    assert_int_equal(wn_max(INT32_MIN, INT32_MAX), INT32_MAX);
}

/* ---- mul: bound 0.5 LSB (correct rounding), exact ties away from zero ---- */
static void check_mul(int32_t a, int32_t b, double *maxerr)
{
    const double ref = sat_lsb((double)a * (double)b / 65536.0);
    const wn_q16_t r = wn_mul(a, b);
    double err = (double)r - ref;
    /* at saturation the error is the clipped distance, which must be 0 */
    track(maxerr, err);
    assert_true(fabs(err) <= 0.5 + 1e-6);
}

static void test_mul(void **s)
{
    (void)s;
    double maxerr = 0.0;
    for (size_t i = 0; i < N_EDGES; i++) {
        for (size_t j = 0; j < N_EDGES; j++) {
            check_mul(edges[i], edges[j], &maxerr);
        }
    }
    for (int32_t a = -3000; a <= 3000; a += 7) { /* dense: small operands, many ties */
        for (int32_t b = -70000; b <= 70000; b += 13) {
            check_mul(a, b, &maxerr);
        }
    }
    for (int k = 0; k < 2000000; k++) {
        check_mul(rng_logq(), rng_logq(), &maxerr);
    }
    /* ties: 1 * 0.5 LSB -> away from zero */
    assert_int_equal(wn_mul(1, WN_Q16_HALF), 1);
    assert_int_equal(wn_mul(-1, WN_Q16_HALF), -1);
    assert_int_equal(wn_mul(3, WN_Q16_HALF), 2);
    assert_int_equal(wn_mul(-3, WN_Q16_HALF), -2);
    /* overflowing products saturate with the right sign */
    assert_int_equal(wn_mul(INT32_MAX, INT32_MAX), INT32_MAX);
    assert_int_equal(wn_mul(INT32_MIN, INT32_MIN), INT32_MAX);
    assert_int_equal(wn_mul(INT32_MIN, INT32_MAX), INT32_MIN);
    assert_int_equal(wn_mul(WN_Q16_INT(200), WN_Q16_INT(200)), INT32_MAX);
    assert_int_equal(wn_mul(WN_Q16_INT(-200), WN_Q16_INT(200)), INT32_MIN);
    assert_int_equal(wn_mul(INT32_MIN, WN_Q16_ONE), INT32_MIN);
    assert_int_equal(wn_mul(INT32_MAX, -WN_Q16_ONE), -INT32_MAX);
    printf("wn_mul  max error %.4f LSB (bound 0.5)\n", maxerr);
}

/* ---- div: bound 0.5 LSB, b == 0 gives the saturated sign of a ---- */
static void check_div(int32_t a, int32_t b, double *maxerr)
{
    if (b == 0) {
        return;
    }
    const double ref = sat_lsb((double)a * 65536.0 / (double)b);
    const double err = (double)wn_div(a, b) - ref;
    track(maxerr, err);
    assert_true(fabs(err) <= 0.5 + 1e-6);
}

static void test_div(void **s)
{
    (void)s;
    double maxerr = 0.0;
    for (size_t i = 0; i < N_EDGES; i++) {
        for (size_t j = 0; j < N_EDGES; j++) {
            check_div(edges[i], edges[j], &maxerr);
        }
    }
    for (int32_t a = -70000; a <= 70000; a += 11) {
        for (int32_t b = -3000; b <= 3000; b += 17) {
            check_div(a, b, &maxerr);
        }
    }
    for (int k = 0; k < 2000000; k++) {
        check_div(rng_logq(), rng_logq(), &maxerr);
    }
    assert_int_equal(wn_div(WN_Q16_ONE, 0), INT32_MAX);
    assert_int_equal(wn_div(-WN_Q16_ONE, 0), INT32_MIN);
    assert_int_equal(wn_div(INT32_MIN, 0), INT32_MIN);
    assert_int_equal(wn_div(0, 0), 0);
    assert_int_equal(wn_div(INT32_MAX, 1), INT32_MAX);
    assert_int_equal(wn_div(INT32_MIN, 1), INT32_MIN);
    assert_int_equal(wn_div(INT32_MIN, -1), INT32_MAX);
    assert_int_equal(wn_div(INT32_MIN, INT32_MIN), WN_Q16_ONE);
    assert_int_equal(wn_div(1, 2 * WN_Q16_ONE), 1);   /* 0.5 LSB tie -> away from zero */
    assert_int_equal(wn_div(-1, 2 * WN_Q16_ONE), -1);
    assert_int_equal(wn_div(WN_Q16_INT(3), WN_Q16_INT(-4)), -WN_Q16_MILLI(750));
    printf("wn_div  max error %.4f LSB (bound 0.5)\n", maxerr);
}

/* ---- sqrt: bound 0.5 LSB over [0, INT32_MAX] ---- */
static void check_sqrt(int32_t a, double *maxerr)
{
    const double ref = sqrt((double)a * 65536.0);
    const double err = (double)wn_sqrt(a) - ref;
    track(maxerr, err);
    assert_true(fabs(err) <= 0.5 + 1e-6);
}

static void test_sqrt(void **s)
{
    (void)s;
    double maxerr = 0.0;
    for (int32_t a = 0; a <= (1 << 21); a++) {
        check_sqrt(a, &maxerr);
    }
    for (int64_t a = 1 << 21; a <= INT32_MAX; a += 4093) {
        check_sqrt((int32_t)a, &maxerr);
    }
    for (size_t i = 0; i < N_EDGES; i++) {
        if (edges[i] >= 0) {
            check_sqrt(edges[i], &maxerr);
        }
    }
    assert_int_equal(wn_sqrt(-1), 0);
    assert_int_equal(wn_sqrt(INT32_MIN), 0);
    assert_int_equal(wn_sqrt(WN_Q16_INT(4)), WN_Q16_INT(2));
    printf("wn_sqrt max error %.4f LSB (bound 0.5)\n", maxerr);
}

/* ---- sin, cos: bound 1 LSB for |angle| <= 64 rad (dense), 1.5 LSB beyond ---- */
static void test_sin_cos(void **s)
{
    (void)s;
    double maxs = 0.0, maxc = 0.0, maxfar = 0.0;
    for (int32_t a = -4 * WN_Q16_PI - 100; a <= 4 * WN_Q16_PI + 100; a++) {
        const double es = (double)wn_sin(a) - sin(q2d(a)) * 65536.0;
        const double ec = (double)wn_cos(a) - cos(q2d(a)) * 65536.0;
        track(&maxs, es);
        track(&maxc, ec);
        assert_true(fabs(es) <= 1.0);
        assert_true(fabs(ec) <= 1.0);
    }
    for (int32_t a = -WN_Q16_INT(64); a <= WN_Q16_INT(64); a += 3) {
        const double es = (double)wn_sin(a) - sin(q2d(a)) * 65536.0;
        track(&maxs, es);
        assert_true(fabs(es) <= 1.0);
    }
    for (int64_t a = INT32_MIN; a <= INT32_MAX; a += 32749) {
        const double es = (double)wn_sin((int32_t)a) - sin(q2d((int32_t)a)) * 65536.0;
        const double ec = (double)wn_cos((int32_t)a) - cos(q2d((int32_t)a)) * 65536.0;
        track(&maxfar, es);
        track(&maxfar, ec);
        assert_true(fabs(es) <= 1.5);
        assert_true(fabs(ec) <= 1.5);
    }
    for (size_t i = 0; i < N_EDGES; i++) {
        assert_true(fabs((double)wn_sin(edges[i]) - sin(q2d(edges[i])) * 65536.0) <= 1.5);
        if (edges[i] != INT32_MIN) { /* odd symmetry, bit for bit */
            assert_int_equal(wn_sin(-edges[i]), -wn_sin(edges[i]));
            assert_int_equal(wn_cos(-edges[i]), wn_cos(edges[i]));
        }
    }
    assert_int_equal(wn_sin(0), 0);
    assert_int_equal(wn_cos(0), WN_Q16_ONE);
    assert_int_equal(wn_sin(WN_Q16_HALF_PI), WN_Q16_ONE);
    printf("wn_sin  max error %.4f LSB, wn_cos %.4f LSB (|a| <= 64 rad, bound 1); "
           "whole int32 range %.4f LSB (bound 1.5)\n",
           maxs, maxc, maxfar);
}

/* ---- atan2: bound 1 LSB, result in [-WN_Q16_PI, WN_Q16_PI] ---- */
static void check_atan2(int32_t y, int32_t x, double *maxerr)
{
    const wn_q16_t r = wn_atan2(y, x);
    double ref = atan2((double)y, (double)x) * 65536.0;
    double err = (double)r - ref;
    if (err > 2.0 * WN_Q16_PI) { /* -pi vs pi at the cut are the same angle */
        err -= 2.0 * TEST_PI * 65536.0;
    } else if (err < -2.0 * WN_Q16_PI) {
        err += 2.0 * TEST_PI * 65536.0;
    }
    track(maxerr, err);
    assert_true(fabs(err) <= 1.0);
    assert_true(r >= -WN_Q16_PI && r <= WN_Q16_PI);
}

static void test_atan2(void **s)
{
    (void)s;
    double maxerr = 0.0;
    /* dense over the leg's range (|coordinates| < 0.35 m = 22938 raw) */
    for (int32_t y = -23000; y <= 23000; y += 37) {
        for (int32_t x = -23000; x <= 23000; x += 41) {
            check_atan2(y, x, &maxerr);
        }
    }
    for (int32_t y = -300; y <= 300; y++) { /* tiny vectors: exact ratios matter */
        for (int32_t x = -300; x <= 300; x += 3) {
            check_atan2(y, x, &maxerr);
        }
    }
    for (int k = 0; k < 1000000; k++) {
        check_atan2(rng_logq(), rng_logq(), &maxerr);
    }
    for (size_t i = 0; i < N_EDGES; i++) {
        for (size_t j = 0; j < N_EDGES; j++) {
            check_atan2(edges[i], edges[j], &maxerr);
        }
    }
    assert_int_equal(wn_atan2(0, 0), 0);
    assert_int_equal(wn_atan2(0, -1), WN_Q16_PI);
    assert_int_equal(wn_atan2(0, INT32_MIN), WN_Q16_PI);
    assert_int_equal(wn_atan2(1, 0), WN_Q16_HALF_PI);
    assert_int_equal(wn_atan2(INT32_MIN, 0), -WN_Q16_HALF_PI);
    printf("wn_atan2 max error %.4f LSB (bound 1)\n", maxerr);
}

/* ---- wrap: identity inside the range; bound 1 LSB over the whole int32 range ---- */
static void test_wrap(void **s)
{
    (void)s;
    double maxerr = 0.0;
    for (int64_t a = INT32_MIN; a <= INT32_MAX; a += 9973) {
        const wn_q16_t r = wn_wrap_angle((int32_t)a);
        double ref = remainder(q2d((int32_t)a), 2.0 * TEST_PI) * 65536.0;
        double err = (double)r - ref;
        if (err > WN_Q16_PI) {
            err -= 2.0 * TEST_PI * 65536.0;
        } else if (err < -WN_Q16_PI) {
            err += 2.0 * TEST_PI * 65536.0;
        }
        track(&maxerr, err);
        assert_true(fabs(err) <= 1.0);
        assert_true(r >= -WN_Q16_PI && r <= WN_Q16_PI);
    }
    for (int32_t a = -WN_Q16_PI; a <= WN_Q16_PI; a++) { /* identity inside the range */
        assert_int_equal(wn_wrap_angle(a), a);
    }
    for (int32_t a = WN_Q16_PI + 1; a <= WN_Q16_PI + 2000; a++) {
        assert_int_equal(wn_wrap_angle(a), a - WN_Q16_TWO_PI);
        assert_int_equal(wn_wrap_angle(-a), -(a - WN_Q16_TWO_PI));
    }
    printf("wn_wrap_angle max error %.4f LSB (bound 1)\n", maxerr);
}

/* ---- log2: bound 1 LSB over (0, INT32_MAX] ---- */
static void check_log2(int32_t a, double *maxerr)
{
    const double err = (double)wn_log2(a) - log2(q2d(a)) * 65536.0;
    track(maxerr, err);
    assert_true(fabs(err) <= 1.0);
}

static void test_log2(void **s)
{
    (void)s;
    double maxerr = 0.0;
    for (int32_t a = 1; a <= (1 << 21); a++) {
        check_log2(a, &maxerr);
    }
    for (int64_t a = 1 << 21; a <= INT32_MAX; a += 1021) {
        check_log2((int32_t)a, &maxerr);
    }
    check_log2(INT32_MAX, &maxerr);
    assert_int_equal(wn_log2(0), INT32_MIN);
    assert_int_equal(wn_log2(-5), INT32_MIN);
    assert_int_equal(wn_log2(INT32_MIN), INT32_MIN);
    assert_int_equal(wn_log2(WN_Q16_ONE), 0);
    assert_int_equal(wn_log2(1), WN_Q16_INT(-16));
    assert_int_equal(wn_log2(WN_Q16_INT(1024)), WN_Q16_INT(10));
    printf("wn_log2 max error %.4f LSB (bound 1)\n", maxerr);
}

/* ---- vectors ---- */
static void test_vectors(void **s)
{
    (void)s;
    double maxerr = 0.0;
    wn_vec2_t a = {WN_Q16_INT(3), WN_Q16_INT(-4)}, b = {INT32_MAX, INT32_MIN};
    wn_vec2_t r = wn_vadd(a, b);
    assert_int_equal(r.x, INT32_MAX);
    assert_int_equal(r.z, INT32_MIN); /* -4 + INT32_MIN saturates */
    r = wn_vsub(a, b);
    assert_int_equal(r.x, WN_Q16_INT(3) - INT32_MAX);
    assert_int_equal(r.z, WN_Q16_INT(-4) - INT32_MIN);
    r = wn_vsub(b, wn_vscale(a, -WN_Q16_ONE));
    assert_int_equal(r.x, INT32_MAX); /* INT32_MAX + 3 saturates */
    assert_int_equal(r.z, INT32_MIN); /* INT32_MIN - 4 saturates */
    r = wn_vscale(a, WN_Q16_HALF);
    assert_int_equal(r.x, WN_Q16_MILLI(1500));
    assert_int_equal(r.z, WN_Q16_INT(-2));
    assert_int_equal(wn_vnorm(a), WN_Q16_INT(5));
    wn_vec2_t big = {INT32_MIN, INT32_MIN};
    assert_int_equal(wn_vnorm(big), INT32_MAX);
    for (int k = 0; k < 1000000; k++) {
        wn_vec2_t v = {rng_logq(), rng_logq()};
        const double ref = sat_lsb(hypot((double)v.x, (double)v.z));
        const double err = (double)wn_vnorm(v) - ref;
        track(&maxerr, err);
        assert_true(fabs(err) <= 0.5 + 1e-6);
    }
    printf("wn_vnorm max error %.4f LSB (bound 0.5)\n", maxerr);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_add_sub_neg_abs), cmocka_unit_test(test_mul),
        cmocka_unit_test(test_div),             cmocka_unit_test(test_sqrt),
        cmocka_unit_test(test_sin_cos),         cmocka_unit_test(test_atan2),
        cmocka_unit_test(test_wrap),            cmocka_unit_test(test_log2),
        cmocka_unit_test(test_vectors),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
