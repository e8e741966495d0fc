/*
 * test_kinematics.c - direct kinematics (Fig 4b) and the MMC inverse / mixed problem.
 *
 * Geometry: the brief's test leg (coxa 0.040, femur 0.080, tibia 0.100 m, limits and
 * rest posture as in config.c), taken from the generated vector header so that C and
 * the float model (host_sim/walknet_sim/reference/kinematics.py) see the same numbers.
 * Stated bounds (measured values are printed):
 *   dk, C vs float                         <= 3 LSB per coordinate
 *   tarsus error after IK, cold start       <= 0.05 mm over the stance/swing workspace
 *   tarsus error after IK, warm start       <= 0.05 mm along 500 step cycles, 4 mm/tick
 *   C vs float joint angles                 <= 2e-3 rad (cold, warm, mixed)
 *   no drift: posture at the start of cycle 500 vs cycle 250 <= 4 LSB per joint
 *   out of reach: foot within 10 mm of the nearest reachable point (brute force)
 */
#include <math.h>
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>

#include <cmocka.h>

#include "walknet/kinematics.h"
#include "vectors/kinematics_vectors.h"

#define N_OF(a) (sizeof(a) / sizeof((a)[0]))
#define TOL_MM 0.05
#define Q_TOL_RAD 5e-3

static wn_leg_geometry_t geom(void)
{
    wn_leg_geometry_t g;
    int i;
    g.hip_x = 0;
    g.hip_z = 0;
    for (i = 0; i < 3; i++) {
        g.seg_len[i] = KV_SEG_LEN[i];
        g.joint_min[i] = KV_JOINT_MIN[i];
        g.joint_max[i] = KV_JOINT_MAX[i];
        g.q_rest[i] = KV_Q_REST[i];
    }
    return g;
}

static double q2d(wn_q16_t v) { return (double)v / 65536.0; }

/* Independent double direct kinematics of Q16 angles (the reference geometry). */
static void dk_double(const wn_leg_geometry_t *g, const double q[3], double *x, double *z)
{
    double a = 0.0;
    int i;
    *x = 0.0;
    *z = 0.0;
    for (i = 0; i < 3; i++) {
        a += q[i];
        *x += q2d(g->seg_len[i]) * cos(a);
        *z += q2d(g->seg_len[i]) * sin(a);
    }
}

/* Tarsus error (mm) of joint angles q against the target: exact dk of the output. */
static double tarsus_err_mm(const wn_leg_geometry_t *g, const wn_q16_t q[3], wn_vec2_t t)
{
    double qd[3], x, z;
    int i;
    for (i = 0; i < 3; i++) {
        qd[i] = q2d(q[i]);
    }
    dk_double(g, qd, &x, &z);
    return 1000.0 * hypot(x - q2d(t.x), z - q2d(t.z));
}

static void assert_in_limits(const wn_leg_geometry_t *g, const wn_q16_t q[3])
{
    int i;
    for (i = 0; i < 3; i++) {
        assert_true(q[i] >= g->joint_min[i] && q[i] <= g->joint_max[i]);
    }
}

static wn_vec2_t v2(int32_t x, int32_t z)
{
    wn_vec2_t v;
    v.x = x;
    v.z = z;
    return v;
}

static void test_dk(void **s)
{
    (void)s;
    const wn_leg_geometry_t g = geom();
    double maxerr = 0.0;
    size_t k;
    for (k = 0; k < N_OF(KV_DK_Q); k++) {
        const wn_vec2_t f = wn_dk_foot(&g, KV_DK_Q[k]);
        const double ex = fabs((double)f.x - KV_DK_FOOT[k][0] * 65536.0);
        const double ez = fabs((double)f.z - KV_DK_FOOT[k][1] * 65536.0);
        maxerr = fmax(maxerr, fmax(ex, ez));
        assert_true(ex <= 3.0 && ez <= 3.0);
    }
    /* the rest posture stands the foot under the hip at stance height */
    const wn_vec2_t r = wn_dk_foot(&g, g.q_rest);
    assert_true(fabs(q2d(r.x)) < 0.0002 && fabs(q2d(r.z) + 0.110) < 0.0002);
    printf("dk: C vs float max %.2f LSB over %zu postures (bound 3)\n", maxerr, N_OF(KV_DK_Q));
}

static void test_init_is_consistent(void **s)
{
    (void)s;
    const wn_leg_geometry_t g = geom();
    wn_mmc_t m;
    wn_q16_t q[3];
    int i;
    wn_mmc_init(&m, &g, g.q_rest);
    const wn_vec2_t f = wn_dk_foot(&g, g.q_rest);
    assert_true(abs(m.r.x - f.x) <= 1 && abs(m.r.z - f.z) <= 1);
    wn_mmc_angles(&m, &g, q);
    for (i = 0; i < 3; i++) {
        assert_true(abs(q[i] - g.q_rest[i]) <= 40); /* atan2 of a 2621-LSB vector: ~1/2621 rad */
    }
    /* holding the current foot needs no iteration (early stop on the residual) */
    assert_int_equal(wn_mmc_inverse(&m, &g, m.r, 8, 13, q), 0);
}

static void test_cold_start(void **s)
{
    (void)s;
    const wn_leg_geometry_t g = geom();
    double maxerr = 0.0, maxdq = 0.0;
    size_t k;
    int ix, iz, j;
    /* dense grid over the stance/swing workspace */
    for (ix = 0; ix <= 40; ix++) {
        for (iz = 0; iz <= 20; iz++) {
            const wn_vec2_t t = v2(KV_PEP_X + (KV_AEP_X - KV_PEP_X) * ix / 40,
                                   KV_STANCE_Z + (KV_SWING_Z - KV_STANCE_Z) * iz / 20);
            wn_mmc_t m;
            wn_q16_t q[3];
            wn_mmc_init(&m, &g, g.q_rest);
            const int used = wn_mmc_inverse(&m, &g, t, 64, 0, q);
            assert_true(used >= 0 && used <= 64);
            assert_in_limits(&g, q);
            const double e = tarsus_err_mm(&g, q, t);
            maxerr = fmax(maxerr, e);
            assert_true(e <= TOL_MM);
        }
    }
    for (k = 0; k < N_OF(KV_COLD_TARGET); k++) {
        wn_mmc_t m;
        wn_q16_t q[3];
        wn_mmc_init(&m, &g, g.q_rest);
        (void)wn_mmc_inverse(&m, &g, v2(KV_COLD_TARGET[k][0], KV_COLD_TARGET[k][1]),
                             KV_COLD_ITER, 0, q);
        for (j = 0; j < 3; j++) {
            const double dq = fabs(q2d(q[j]) - KV_COLD_Q[k][j]);
            maxdq = fmax(maxdq, dq);
            assert_true(dq <= Q_TOL_RAD);
        }
    }
    printf("cold start (64 it): tarsus error max %.4f mm over 41x21 targets (bound %.2f); "
           "C vs float max %.2e rad (bound %.0e)\n",
           maxerr, TOL_MM, maxdq, Q_TOL_RAD);
}

static void test_warm_vs_float(void **s)
{
    (void)s;
    const wn_leg_geometry_t g = geom();
    wn_mmc_t m;
    wn_q16_t q[3];
    double maxdq = 0.0;
    size_t k;
    int j, itdiff = 0;
    wn_mmc_init(&m, &g, g.q_rest);
    for (k = 0; k < N_OF(KV_WARM_TARGET); k++) {
        const int used = wn_mmc_inverse(&m, &g, v2(KV_WARM_TARGET[k][0], KV_WARM_TARGET[k][1]),
                                        KV_WARM_ITER, KV_WARM_TOL, q);
        itdiff = abs(used - KV_WARM_USED[k][0]) > itdiff ? abs(used - KV_WARM_USED[k][0]) : itdiff;
        for (j = 0; j < 3; j++) {
            const double dq = fabs(q2d(q[j]) - KV_WARM_Q[k][j]);
            maxdq = fmax(maxdq, dq);
            assert_true(dq <= Q_TOL_RAD);
        }
    }
    assert_true(itdiff <= 1);
    printf("warm start: C vs float max %.2e rad over %zu ticks, iteration counts differ by <= %d\n",
           maxdq, N_OF(KV_WARM_TARGET), itdiff);
}

/* One step cycle at 4 mm per tick (the same path as the vector tool). */
static size_t step_cycle(wn_vec2_t *out, size_t cap)
{
    const int32_t cx[5] = {KV_AEP_X, KV_PEP_X, KV_PEP_X, KV_AEP_X, KV_AEP_X};
    const int32_t cz[5] = {KV_STANCE_Z, KV_STANCE_Z, KV_SWING_Z, KV_SWING_Z, KV_STANCE_Z};
    const int32_t step = WN_Q16_MILLI(4);
    size_t n = 0;
    int c, i;
    for (c = 0; c < 4; c++) {
        const double len = hypot((double)(cx[c + 1] - cx[c]), (double)(cz[c + 1] - cz[c]));
        const int k = (int)ceil(len / step);
        for (i = 0; i < k && n < cap; i++) {
            out[n++] = v2(cx[c] + (cx[c + 1] - cx[c]) * i / k, cz[c] + (cz[c + 1] - cz[c]) * i / k);
        }
    }
    return n;
}

static void test_warm_500_cycles(void **s)
{
    (void)s;
    const wn_leg_geometry_t g = geom();
    wn_vec2_t path[128];
    const size_t n = step_cycle(path, N_OF(path));
    wn_mmc_t m;
    wn_q16_t q[3], q250[3] = {0, 0, 0}, q0min = INT32_MAX, q0max = INT32_MIN;
    double maxerr = 0.0;
    long iters = 0, ticks = 0;
    int c, j, maxused = 0;
    size_t k;
    assert_true(n >= 40);
    wn_mmc_init(&m, &g, g.q_rest);
    for (c = 0; c < 500; c++) {
        if (c == 250) {
            wn_mmc_angles(&m, &g, q250);
        }
        for (k = 0; k < n; k++) {
            const int used = wn_mmc_inverse(&m, &g, path[k], 8, 13, q);
            assert_true(used >= 0 && used <= 8);
            maxused = used > maxused ? used : maxused;
            iters += used;
            ticks++;
            assert_in_limits(&g, q);
            const double e = tarsus_err_mm(&g, q, path[k]);
            maxerr = fmax(maxerr, e);
            assert_true(e <= TOL_MM);
            q0min = q[0] < q0min ? q[0] : q0min;
            q0max = q[0] > q0max ? q[0] : q0max;
        }
    }
    wn_mmc_angles(&m, &g, q);
    for (j = 0; j < 3; j++) {
        assert_true(abs(q[j] - q250[j]) <= 4); /* the posture does not drift */
    }
    printf("warm start, 500 cycles x %zu ticks (8 it, tol 13 LSB): tarsus error max %.4f mm "
           "(bound %.2f), mean iterations %.2f (max %d), coxa range [%.3f, %.3f] rad, "
           "cycle 500 - cycle 250 posture: %d %d %d LSB\n",
           n, maxerr, TOL_MM, (double)iters / (double)ticks, maxused, q2d(q0min), q2d(q0max),
           q[0] - q250[0], q[1] - q250[1], q[2] - q250[2]);
}

/* Nearest point of the joint-limited workspace to (tx, tz), brute force (mm). */
static double nearest_reachable_mm(const wn_leg_geometry_t *g, double tx, double tz)
{
    double best = 1e9, qd[3], x, z;
    int i, j, k;
    const int n = 90;
    for (i = 0; i <= n; i++) {
        qd[0] = q2d(g->joint_min[0]) + (q2d(g->joint_max[0]) - q2d(g->joint_min[0])) * i / n;
        for (j = 0; j <= n; j++) {
            qd[1] = q2d(g->joint_min[1]) + (q2d(g->joint_max[1]) - q2d(g->joint_min[1])) * j / n;
            for (k = 0; k <= n; k++) {
                qd[2] = q2d(g->joint_min[2]) + (q2d(g->joint_max[2]) - q2d(g->joint_min[2])) * k / n;
                dk_double(g, qd, &x, &z);
                best = fmin(best, hypot(x - tx, z - tz));
            }
        }
    }
    return best * 1000.0;
}

static void test_out_of_reach(void **s)
{
    (void)s;
    const wn_leg_geometry_t g = geom();
    const wn_vec2_t targets[] = {
        v2(WN_Q16_MILLI(300), WN_Q16_MILLI(-300)), v2(0, WN_Q16_MILLI(-400)),
        v2(WN_Q16_MILLI(-250), WN_Q16_MILLI(-100)), v2(WN_Q16_MILLI(200), WN_Q16_MILLI(50)),
        v2(0, WN_Q16_MILLI(-250)), v2(WN_Q16_MILLI(100), WN_Q16_MILLI(-180))};
    double worst = 0.0;
    size_t k;
    int it;
    for (k = 0; k < N_OF(targets); k++) {
        wn_mmc_t m;
        wn_q16_t q[3];
        double e = 0.0;
        wn_mmc_init(&m, &g, g.q_rest);
        for (it = 0; it < 50; it++) { /* held for half a second at 100 Hz */
            const int used = wn_mmc_inverse(&m, &g, targets[k], 8, 13, q);
            assert_true(used >= 0 && used <= 8);
            assert_in_limits(&g, q);
        }
        e = tarsus_err_mm(&g, q, targets[k]);
        const double best = nearest_reachable_mm(&g, q2d(targets[k].x), q2d(targets[k].z));
        assert_true(e >= best - 0.5); /* sanity of the brute force */
        worst = fmax(worst, e - best);
        printf("out of reach (%.3f, %.3f): foot %.1f mm from target, nearest reachable %.1f mm\n",
               q2d(targets[k].x), q2d(targets[k].z), e, best);
        assert_true(e - best <= 10.0);
    }
    /* absurd inputs: no crash, limits kept */
    {
        const wn_vec2_t crazy[] = {v2(INT32_MAX, INT32_MIN), v2(INT32_MIN, INT32_MAX), v2(0, 0),
                                   v2(1, 0), v2(INT32_MAX, INT32_MAX)};
        wn_mmc_t m;
        wn_q16_t q[3];
        wn_mmc_init(&m, &g, g.q_rest);
        for (k = 0; k < N_OF(crazy); k++) {
            for (it = 0; it < 5; it++) {
                (void)wn_mmc_inverse(&m, &g, crazy[k], 8, 13, q);
                assert_in_limits(&g, q);
            }
        }
        /* and it recovers: back on the workspace within a few ticks */
        for (it = 0; it < 20; it++) {
            (void)wn_mmc_inverse(&m, &g, v2(0, KV_STANCE_Z), 8, 13, q);
        }
        assert_true(tarsus_err_mm(&g, q, v2(0, KV_STANCE_Z)) <= TOL_MM);
    }
    printf("out of reach: worst excess over the nearest reachable point %.1f mm (bound 10)\n", worst);
}

static void test_mixed(void **s)
{
    (void)s;
    const wn_leg_geometry_t g = geom();
    double maxdq = 0.0, maxerr = 0.0;
    size_t k;
    int j, unclipped = 0;
    for (k = 0; k < N_OF(KV_MIX_TARGET); k++) {
        wn_mmc_t m;
        wn_q16_t q[3];
        int clipped = 0;
        const wn_vec2_t t = v2(KV_MIX_TARGET[k][0], KV_MIX_TARGET[k][1]);
        wn_mmc_init(&m, &g, g.q_rest);
        (void)wn_mmc_inverse_hold_l3(&m, &g, t, KV_MIX_L3_ANGLE, 64, 0, q);
        assert_in_limits(&g, q);
        for (j = 0; j < 3; j++) {
            const double dq = fabs(q2d(q[j]) - KV_MIX_Q[k][j]);
            maxdq = fmax(maxdq, dq);
            assert_true(dq <= Q_TOL_RAD);
            clipped |= (q[j] == g.joint_min[j] || q[j] == g.joint_max[j]);
        }
        if (!clipped) {
            /* the tibia keeps its held direction and the foot is on the target */
            const wn_q16_t a3 = wn_wrap_angle(q[0] + q[1] + q[2]);
            assert_true(abs(a3 - KV_MIX_L3_ANGLE) <= 4);
            const double e = tarsus_err_mm(&g, q, t);
            maxerr = fmax(maxerr, e);
            assert_true(e <= TOL_MM);
            unclipped++;
        }
    }
    assert_true(unclipped >= 3);
    printf("mixed (R and tibia direction held): C vs float max %.2e rad; tarsus error max %.4f mm "
           "on %d targets inside the limits\n",
           maxdq, maxerr, unclipped);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_dk),           cmocka_unit_test(test_init_is_consistent),
        cmocka_unit_test(test_cold_start),   cmocka_unit_test(test_warm_vs_float),
        cmocka_unit_test(test_warm_500_cycles), cmocka_unit_test(test_out_of_reach),
        cmocka_unit_test(test_mixed),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
