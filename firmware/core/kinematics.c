/*
 * kinematics.c - kinematics of the planar three-segment leg (see walknet/kinematics.h).
 *
 * Paper: section 2, Fig 4b (the direct kinematics net: tarsus position as the sum of
 * the segment vectors) and the MMC net for the inverse and mixed problems
 * (Steinkuehler & Cruse 1998; equations in shared/reference/walknet-parameters.md).
 * Units: lengths m, angles rad, all Q16 (wn_q16_t); internal ratios Q27/Q30 as named.
 * Float mirror: host_sim/walknet_sim/reference/kinematics.py (same steps, same order).
 *
 * MMC design (docs/firmware.md section 5):
 * - damping d = 4: X' = (c1 + c2)/4 + X/2 = (c1 + c2 + 2X) >> 2 (rounded), Jacobi update;
 * - R held at the target (the inverse problem), optionally L3 held too (mixed problem);
 * - segment rescaling by one Newton step of 1/sqrt (lengths stay within 1/8 of their
 *   square per iteration in normal use), the exact factor outside that band;
 * - redundancy: three joints for a 2-D target. A weak pull of L1 towards its rest
 *   direction (1/16 per iteration) keeps the posture from drifting over many cycles
 *   (only for targets within the total leg length: out of reach there is no
 *   redundancy left and the net stretches the leg towards the target);
 * - closure: after the bounded relaxation the coxa direction chosen by the net (clipped
 *   to its limits) is kept and femur and tibia are placed exactly on the target by the
 *   two-segment construction (law of cosines, no acos). The tarsus error therefore does
 *   not depend on how far the relaxation got within its iteration budget; the net
 *   decides the redundant degree of freedom and handles targets out of reach;
 * - joint angles from the segment directions (atan2), clipped to the joint limits; a
 *   clipped or unreachable result re-initialises the net from the clipped posture so
 *   that the warm start of the next tick is a real posture.
 * No divide in the iteration loop (three 32-bit divides per call for the reciprocal
 * lengths); the closure uses two 64-bit divides and one integer square root.
 */
#include "walknet/kinematics.h"

#define MMC_PULL_SHIFT 4u                 /* pull of L1 towards rest: 1/16 per iteration */
#define TARGET_CLAMP WN_Q16_INT(8)        /* +-8 m: keeps every sum of the net in int32 */
#define Q27_SHIFT 27u

/* v / 2^n rounded to nearest, ties away from zero (symmetric in sign): floor of
 * (v + 2^(n-1) - [v < 0]) / 2^n. A macro so that -Os keeps it inline (it runs 10 times
 * per iteration); GCC's >> on a negative int is arithmetic (documented behaviour). */
#define RSHR32(v, n) (((v) + ((int32_t)1 << ((n)-1u)) - (int32_t)((v) < 0)) >> (n))

static int64_t rshr64(int64_t v, unsigned n)
{
    return (v + ((int64_t)1 << (n - 1u)) - (int64_t)(v < 0)) >> n; /* as RSHR32 */
}

/* floor(len * 2^30 / n) for 0 <= len (a segment length), n > 0. With n < 2^16
 * (vectors below 1 m) the 46-bit numerator is two 16-bit digits of 32-bit divides
 * (hardware UDIV on Cortex-M3), the same quotient as the 64-bit divide it replaces. */
static uint64_t udiv_len30(wn_q16_t len, wn_q16_t n)
{
    const uint64_t num = (uint64_t)(uint32_t)len << 30;
    const uint32_t d = (uint32_t)n;
    if (d <= 0xFFFFu && (uint32_t)len < 0x40000u) { /* num < 2^48: hi fits 32 bits */
        const uint32_t hi = (uint32_t)(num >> 16);
        const uint32_t q1 = hi / d;
        const uint32_t r1 = hi - q1 * d; /* < 2^16 */
        return ((uint64_t)q1 << 16) | (uint64_t)(((r1 << 16) | (uint32_t)(num & 0xFFFFu)) / d);
    }
    return num / d;
}

static wn_vec2_t vec(wn_q16_t x, wn_q16_t z)
{
    wn_vec2_t v;
    v.x = x;
    v.z = z;
    return v;
}

/* A segment of length len at absolute angle a. */
static wn_vec2_t polar(wn_q16_t len, wn_q16_t a)
{
    return vec(wn_mul(len, wn_cos(a)), wn_mul(len, wn_sin(a)));
}

static uint64_t norm2(wn_vec2_t v)
{
    return (uint64_t)((int64_t)v.x * v.x) + (uint64_t)((int64_t)v.z * v.z);
}

static void segments(const wn_leg_geometry_t *g, const wn_q16_t q[WN_JOINTS],
                     wn_vec2_t l[WN_JOINTS])
{
    wn_q16_t a = 0;
    int i;
    for (i = 0; i < WN_JOINTS; i++) {
        a = wn_wrap_angle(wn_add(a, q[i])); /* absolute angle = running sum */
        l[i] = polar(g->seg_len[i], a);
    }
}

wn_vec2_t wn_dk_foot(const wn_leg_geometry_t *g, const wn_q16_t q[WN_JOINTS])
{
    wn_vec2_t l[WN_JOINTS];
    segments(g, q, l);
    return wn_vadd(wn_vadd(l[0], l[1]), l[2]);
}

void wn_mmc_init(wn_mmc_t *m, const wn_leg_geometry_t *g, const wn_q16_t q[WN_JOINTS])
{
    segments(g, q, m->l);
    m->d1 = wn_vadd(m->l[0], m->l[1]);
    m->d2 = wn_vadd(m->l[1], m->l[2]);
    m->r = wn_vadd(m->d1, m->l[2]);
}

/* Joint angles from the segment directions, clipped; returns 1 if any was clipped. */
static int angles_of(const wn_leg_geometry_t *g, const wn_vec2_t l[WN_JOINTS],
                     wn_q16_t q[WN_JOINTS])
{
    const wn_q16_t p1 = wn_atan2(l[0].z, l[0].x);
    const wn_q16_t p2 = wn_atan2(l[1].z, l[1].x);
    const wn_q16_t p3 = wn_atan2(l[2].z, l[2].x);
    wn_q16_t raw[WN_JOINTS];
    int i, clipped = 0;
    raw[0] = p1;
    raw[1] = wn_wrap_angle(p2 - p1); /* |p2 - p1| < 2 pi: no overflow */
    raw[2] = wn_wrap_angle(p3 - p2);
    for (i = 0; i < WN_JOINTS; i++) {
        q[i] = wn_clamp(raw[i], g->joint_min[i], g->joint_max[i]);
        clipped |= (q[i] != raw[i]);
    }
    return clipped;
}

void wn_mmc_angles(const wn_mmc_t *m, const wn_leg_geometry_t *g, wn_q16_t q_out[WN_JOINTS])
{
    (void)angles_of(g, m->l, q_out);
}

/* Per-call constants of the rescaling: len^2 (raw^2) and 2^32 / len. */
typedef struct {
    uint64_t len2[WN_JOINTS];
    uint32_t inv[WN_JOINTS];
} rescale_t;

static void rescale_setup(rescale_t *rs, const wn_leg_geometry_t *g)
{
    int i;
    for (i = 0; i < WN_JOINTS; i++) {
        const uint32_t len = g->seg_len[i] > 0 ? (uint32_t)g->seg_len[i] : 1u;
        rs->len2[i] = (uint64_t)len * len;
        rs->inv[i] = 0xFFFFFFFFu / len; /* one 32-bit divide per segment and call */
    }
}

/* Scale v back to the length of segment i: f = (3 - s)/2 = 1 - (s - 1)/2 with
 * s = |v|^2 / len^2 when |s - 1| <= 1/8, the exact factor len / |v| otherwise. */
static wn_vec2_t rescale(wn_vec2_t v, const rescale_t *rs, int i, wn_q16_t len)
{
    const uint64_t x = norm2(v);
    const uint64_t band = rs->len2[i] >> 3;
    int64_t f30;
    if (x + band >= rs->len2[i] && x <= rs->len2[i] + band) {
        /* (s - 1) * 2^64 / 2 / 2^34 = e * inv^2 / 2^35, e = x - len2. |e| <= len2 / 8 and
         * inv ~ 2^32 / len keep both products 32 x 32 -> 64 bits (UMULL on Cortex-M3). */
        const int64_t e = (int64_t)x - (int64_t)rs->len2[i];
        const uint32_t ae = (uint32_t)(e < 0 ? -e : e);
        const uint32_t t1 = (uint32_t)(((uint64_t)ae * rs->inv[i]) >> 16);
        const uint64_t t = (uint64_t)t1 * rs->inv[i];
        const int64_t h = (int64_t)((t + ((uint64_t)1 << 18)) >> 19);
        f30 = ((int64_t)1 << 30) - (e < 0 ? -h : h);
    } else {
        const wn_q16_t n = wn_vnorm(v);
        if (n == 0) {
            return vec(len, 0);
        }
        f30 = (int64_t)udiv_len30(len, n); /* rare */
        if (f30 > (int64_t)INT32_MAX) {
            f30 = INT32_MAX; /* |v| < len / 2: grow by 2 now, the next iteration goes on */
        }
    }
    {
        const int32_t f = (int32_t)f30; /* < 2^31 by construction */
        return vec((wn_q16_t)rshr64((int64_t)v.x * f, 30u), (wn_q16_t)rshr64((int64_t)v.z * f, 30u));
    }
}

/* The five relaxed variables of one axis (x or z) of the net, d = 4:
 * X' = (c1 + c2 + 2 X) / 4 with the two computations of each variable (R held).
 * One axis at a time keeps all inputs in registers on a Cortex-M. */
static void mmc_axis(int32_t l1, int32_t l2, int32_t l3, int32_t d1, int32_t d2, int32_t r,
                     int32_t out[5])
{
    out[0] = RSHR32(d1 - l2 + r - d2 + 2 * l1, 2u); /* L1: D1 - L2, R - D2 */
    out[1] = RSHR32(d1 - l1 + d2 - l3 + 2 * l2, 2u); /* L2: D1 - L1, D2 - L3 */
    out[2] = RSHR32(d2 - l2 + r - d1 + 2 * l3, 2u); /* L3: D2 - L2, R - D1 */
    out[3] = RSHR32(l1 + l2 + r - l3 + 2 * d1, 2u); /* D1: L1 + L2, R - L3 */
    out[4] = RSHR32(r - l1 + l2 + l3 + 2 * d2, 2u); /* D2: R - L1, L2 + L3 */
}

/* One MMC step (d = 4) with R held at r and, if hold3, L3 held. The target is
 * clamped to +-8 m, so every sum stays far inside int32. */
static void mmc_iterate(wn_mmc_t *m, const wn_leg_geometry_t *g, const rescale_t *rs,
                        wn_vec2_t r, wn_vec2_t l1_rest, int hold3, int pull)
{
    int32_t ox[5], oz[5];
    wn_vec2_t n1, n2, n3;
    mmc_axis(m->l[0].x, m->l[1].x, m->l[2].x, m->d1.x, m->d2.x, r.x, ox);
    mmc_axis(m->l[0].z, m->l[1].z, m->l[2].z, m->d1.z, m->d2.z, r.z, oz);
    n1 = vec(ox[0], oz[0]);
    n2 = vec(ox[1], oz[1]);
    n3 = vec(ox[2], oz[2]);
    m->d1 = vec(ox[3], oz[3]);
    m->d2 = vec(ox[4], oz[4]);
    if (pull) {
        n1.x += RSHR32(l1_rest.x - n1.x, MMC_PULL_SHIFT);
        n1.z += RSHR32(l1_rest.z - n1.z, MMC_PULL_SHIFT);
    }
    if (!hold3) {
        m->l[2] = rescale(n3, rs, 2, g->seg_len[2]);
    }
    m->l[0] = rescale(n1, rs, 0, g->seg_len[0]);
    m->l[1] = rescale(n2, rs, 1, g->seg_len[1]);
    m->r = r;
}

/*
 * Closure: the first of two segments (lengths a, b) from a base to a target w away,
 * the second bent by the sign sigma of its relative joint angle:
 *   first = u w - sigma v w_perp,  w_perp = (-w.z, w.x),
 *   u = (a^2 - b^2 + |w|^2) / (2 |w|^2),  v = sqrt(a^2 / |w|^2 - u^2)   (Q27).
 * Out of reach (stretched or folded) the first segment lies along w. Returns 1 if
 * the target is reachable. Segment lengths must be below 1 m (Q27 headroom).
 */
static int two_segment(wn_vec2_t w, wn_q16_t a, wn_q16_t b, int sigma, wn_vec2_t *first)
{
    const uint64_t w2 = norm2(w);
    const int64_t a2 = (int64_t)a * a, b2 = (int64_t)b * b;
    const int64_t sum = (int64_t)a + b, dif = (int64_t)a - b;
    const int64_t num = a2 - b2 + (int64_t)w2;
    int64_t u, v2, v;
    if (w2 == 0u) {
        *first = vec(a, 0);
        return 0;
    }
    if (w2 > (uint64_t)(sum * sum) || w2 < (uint64_t)(dif * dif)) {
        const wn_q16_t n = wn_vnorm(w);
        const int64_t f30 = (int64_t)udiv_len30(a, n > 0 ? n : 1);
        const int64_t s30 = num > 0 ? f30 : -f30;
        *first = vec((wn_q16_t)rshr64((int64_t)w.x * s30, 30u),
                     (wn_q16_t)rshr64((int64_t)w.z * s30, 30u));
        return 0;
    }
    /* reachable: |w|^2 <= (a + b)^2 < 2^36, |num| < 2^37: num << 26 fits in int64 */
    u = (num < 0 ? -(int64_t)(((uint64_t)(-num) << 26) / w2) : (int64_t)(((uint64_t)num << 26) / w2));
    v2 = (int64_t)(((uint64_t)a2 << 27) / w2) - rshr64(u * u, 27u);
    v = 0;
    if (v2 > ((int64_t)1 << 36)) {
        v2 = (int64_t)1 << 36; /* degenerate (|w| -> 0 with a ~ b): keep the shift safe */
    }
    if (v2 > 0) {
        /* sqrt of a Q27 number in Q27: round(sqrt(v2 * 2^27)) */
        v = (int64_t)wn_isqrt_u64((uint64_t)v2 << 27);
    }
    if (sigma < 0) {
        v = -v;
    }
    first->x = (wn_q16_t)rshr64(u * w.x + v * w.z, Q27_SHIFT);
    first->z = (wn_q16_t)rshr64(u * w.z - v * w.x, Q27_SHIFT);
    return 1;
}

/*
 * A femur or tibia angle was clipped (target beyond the joint-limited workspace): with
 * the coxa kept, come as close to the target as the limits allow. If the tibia is at
 * its limit, femur and tibia form one rigid body about the knee: turn it so that the
 * foot points at the target. Then point the tibia at the target from the ankle.
 */
static void repair_limits(const wn_leg_geometry_t *g, wn_vec2_t target, wn_q16_t q[WN_JOINTS])
{
    const wn_vec2_t l1 = polar(g->seg_len[0], q[0]);
    const wn_vec2_t w = wn_vsub(target, l1);
    const wn_q16_t aw = wn_atan2(w.z, w.x);
    wn_vec2_t l2, r3;
    wn_q16_t a2;
    if (q[2] == g->joint_min[2] || q[2] == g->joint_max[2]) {
        /* knee -> foot in the femur frame: (l2 + l3 cos q2, l3 sin q2) */
        const wn_vec2_t v = wn_vadd(vec(g->seg_len[1], 0), polar(g->seg_len[2], q[2]));
        q[1] = wn_clamp(wn_wrap_angle(aw - wn_atan2(v.z, v.x) - q[0]), g->joint_min[1],
                        g->joint_max[1]);
    }
    a2 = wn_wrap_angle(q[0] + q[1]);
    l2 = polar(g->seg_len[1], a2);
    r3 = wn_vsub(w, l2);
    q[2] = wn_clamp(wn_wrap_angle(wn_atan2(r3.z, r3.x) - a2), g->joint_min[2], g->joint_max[2]);
}

static wn_vec2_t clamp_target(wn_vec2_t t)
{
    return vec(wn_clamp(t.x, -TARGET_CLAMP, TARGET_CLAMP), wn_clamp(t.z, -TARGET_CLAMP, TARGET_CLAMP));
}

static int64_t max_abs_residual(const wn_mmc_t *m, wn_vec2_t t)
{
    const int64_t ex = (int64_t)m->l[0].x + m->l[1].x + m->l[2].x - t.x;
    const int64_t ez = (int64_t)m->l[0].z + m->l[1].z + m->l[2].z - t.z;
    const int64_t ax = ex < 0 ? -ex : ex, az = ez < 0 ? -ez : ez;
    return ax > az ? ax : az;
}

/* The common solver: hold3 = 0 inverse problem, 1 mixed problem (L3 at angle a3). */
static int mmc_solve(wn_mmc_t *m, const wn_leg_geometry_t *g, wn_vec2_t target, int hold3,
                     wn_q16_t a3, int max_iter, wn_q16_t tol, wn_q16_t q_out[WN_JOINTS])
{
    rescale_t rs;
    wn_vec2_t l[WN_JOINTS], w;
    wn_vec2_t l1_rest = vec(0, 0);
    int used = 0, ok, clipped, pull;
    target = clamp_target(target);
    /* The pull resolves the redundancy; out of reach the leg is not redundant (it
     * stretches towards the target) and the pull would only bend it away. */
    {
        const int64_t reach = (int64_t)g->seg_len[0] + g->seg_len[1] + g->seg_len[2];
        pull = !hold3 && norm2(target) < (uint64_t)(reach * reach);
    }
    rescale_setup(&rs, g);
    if (hold3) {
        m->l[2] = polar(g->seg_len[2], a3);
    } else {
        l1_rest = polar(g->seg_len[0], g->q_rest[0]);
    }
    while (used < max_iter && max_abs_residual(m, target) > (int64_t)tol) {
        mmc_iterate(m, g, &rs, target, l1_rest, hold3, pull);
        used++;
    }
    if (!hold3) {
        /* keep the coxa direction the net chose (within its limits), exact length */
        const wn_q16_t q0 = wn_clamp(wn_atan2(m->l[0].z, m->l[0].x), g->joint_min[0],
                                     g->joint_max[0]);
        l[0] = polar(g->seg_len[0], q0);
        w = wn_vsub(target, l[0]);
        ok = two_segment(w, g->seg_len[1], g->seg_len[2], -1, &l[1]);
        l[2] = wn_vsub(w, l[1]);
    } else {
        l[2] = m->l[2];
        w = wn_vsub(target, l[2]);
        ok = two_segment(w, g->seg_len[0], g->seg_len[1], 1, &l[0]);
        l[1] = wn_vsub(w, l[0]);
    }
    clipped = angles_of(g, l, q_out);
    if (clipped && !hold3) {
        repair_limits(g, target, q_out);
    }
    if (clipped || !ok) {
        wn_mmc_init(m, g, q_out); /* the warm start must be a real posture */
    } else {
        m->l[0] = l[0];
        m->l[1] = l[1];
        m->l[2] = l[2];
        m->d1 = wn_vadd(l[0], l[1]);
        m->d2 = wn_vadd(l[1], l[2]);
        m->r = target;
    }
    return used;
}

int wn_mmc_inverse(wn_mmc_t *m, const wn_leg_geometry_t *g, wn_vec2_t target, int max_iter,
                   wn_q16_t tol, wn_q16_t q_out[WN_JOINTS])
{
    return mmc_solve(m, g, target, 0, 0, max_iter, tol, q_out);
}

int wn_mmc_inverse_hold_l3(wn_mmc_t *m, const wn_leg_geometry_t *g, wn_vec2_t target,
                           wn_q16_t l3_angle, int max_iter, wn_q16_t tol,
                           wn_q16_t q_out[WN_JOINTS])
{
    return mmc_solve(m, g, target, 1, l3_angle, max_iter, tol, q_out);
}
