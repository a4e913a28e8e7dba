/* test_fix.c - om_fix: saturation, rounding, roots, small angles and the Q30 quaternion
 * kernel, each against a double-precision reference computed here. Runs on the host and
 * bare metal (make test-qemu), so it uses only printf and libm. */
#include <stdint.h>
#include <stdlib.h>
#include "om_test.h"
#include "openmotion/om_fix.h"

#define Q30F (1073741824.0) /* 2^30 */
#define LSB30 (1.0 / Q30F)

static double q30d(om_q30 a) { return (double)a / Q30F; }
static om_q30 toq30(double a) { return (om_q30)floor(a * Q30F + 0.5); }

/* deterministic 64-bit LCG (Knuth MMIX constants) for sweeps */
static uint64_t lcg_state = 0x9E3779B97F4A7C15ULL;
static uint64_t lcg(void)
{
    lcg_state = lcg_state * 6364136223846793005ULL + 1442695040888963407ULL;
    return lcg_state;
}
/* uniform in [-a, a] */
static double urand(double a) { return a * ((double)(lcg() >> 11) / 4503599627370496.0 - 1.0); }

static int quick(void)
{
    const char *e = getenv("OM_TEST_QUICK"); /* bare metal: set by test/qemu/startup.c */
    return e != NULL && e[0] == '1';
}

static void test_q31_add_saturates_instead_of_wrapping(void)
{
    OM_CHECK(om_q31_add_sat(OM_Q31_MAX, 1) == OM_Q31_MAX);
    OM_CHECK(om_q31_add_sat(OM_Q31_MIN, -1) == OM_Q31_MIN);
    OM_CHECK(om_q31_sub_sat(OM_Q31_MIN, 1) == OM_Q31_MIN);
    OM_CHECK(om_q31_sub_sat(0, OM_Q31_MIN) == OM_Q31_MAX);
    OM_CHECK(om_q31_add_sat(1000, -999) == 1);
    OM_CHECK(om_q15_add_sat(OM_Q15_MAX, 1) == OM_Q15_MAX);
    OM_CHECK(om_q15_add_sat(OM_Q15_MIN, -5) == OM_Q15_MIN);
}

static void test_q31_mul_rounds_to_nearest_and_saturates_minus_one_squared(void)
{
    OM_CHECK(om_q31_mul(OM_Q31_MIN, OM_Q31_MIN) == OM_Q31_MAX);
    OM_CHECK(om_q31_mul(1 << 30, 1 << 30) == (1 << 29));            /* 0.5 * 0.5 = 0.25 exact */
    OM_CHECK(om_q31_mul(OM_Q31_MIN, 1 << 30) == -(1 << 30));        /* -1 * 0.5 */
    /* 3 * 2^30 / 2^31 = 1.5 LSB -> ties up to 2; -1.5 LSB -> -1 (ties toward +inf) */
    OM_CHECK(om_q31_mul(3, 1 << 30) == 2);
    OM_CHECK(om_q31_mul(-3, 1 << 30) == -1);
    OM_CHECK(om_q15_mul(OM_Q15_MIN, OM_Q15_MIN) == OM_Q15_MAX);
    OM_CHECK(om_q15_mul(16384, 16384) == 8192);
    OM_CHECK(om_q16_mul(3 * OM_Q16_ONE, -2 * OM_Q16_ONE) == -6 * OM_Q16_ONE);
    OM_CHECK(om_q16_mul(30000 * OM_Q16_ONE, 30000 * OM_Q16_ONE) == INT32_MAX);
    OM_CHECK(om_q30_mul(OM_Q30_ONE, -OM_Q30_ONE) == -OM_Q30_ONE);
    OM_CHECK(om_q30_mul(INT32_MIN, INT32_MIN) == INT32_MAX);         /* (-2)^2 = 4 saturates */
    OM_CHECK(om_fix_mul_shift(7, 9, 1) == 32);                       /* 63/2 = 31.5 -> 32 */
    OM_CHECK(om_q31_to_q15(OM_Q31_MAX) == OM_Q15_MAX);
    OM_CHECK(om_q15_to_q31(-16384) == -(1 << 30));
}

static void test_fix_clz64_matches_definition(void)
{
    unsigned i;
    OM_CHECK(om_fix_clz64(0) == 64u);
    for (i = 0; i < 64; i++) {
        OM_CHECK(om_fix_clz64(1ULL << i) == 63u - i);
        OM_CHECK(om_fix_clz64((1ULL << i) | 1ULL) == 63u - i);
    }
}

/* om_fix_rsqrt64 promises relative error < 2^-29 (Newton from a 2.8 % table, three steps:
 * 0.028 -> 1.2e-3 -> 2e-6 -> 6e-12, so Q30 rounding of the steps dominates: a few LSB of
 * 2^30 relative to y >= 2^30). Checked over every power of two and 20000 random values of
 * random magnitude. */
static void test_fix_rsqrt64_relative_error_below_2e_29(void)
{
    double worst = 0.0;
    unsigned i, n = quick() ? 2000u : 20000u;
    for (i = 0; i < 64u + n; i++) {
        uint64_t s;
        unsigned sh;
        uint32_t y;
        double ref, got, e;
        if (i < 64u) s = 1ULL << i;
        else s = lcg() >> (lcg() % 64u);
        if (s == 0) continue;
        y = om_fix_rsqrt64(s, &sh);
        OM_CHECK(y >= (1u << 30) && y <= (1u << 31));
        got = (double)y * pow(2.0, -(double)sh);
        ref = 1.0 / sqrt((double)s);
        e = fabs(got / ref - 1.0);
        if (e > worst) worst = e;
    }
    OM_CHECK_LE(worst, 1.0 / 536870912.0); /* 2^-29 */
    {
        unsigned sh = 7;
        OM_CHECK(om_fix_rsqrt64(0, &sh) == 0 && sh == 0);
    }
}

static void test_fix_isqrt64_is_exact_floor(void)
{
    unsigned i;
    OM_CHECK(om_fix_isqrt64(0) == 0);
    OM_CHECK(om_fix_isqrt64(1) == 1);
    OM_CHECK(om_fix_isqrt64(3) == 1);
    OM_CHECK(om_fix_isqrt64(4) == 2);
    OM_CHECK(om_fix_isqrt64(UINT64_MAX) == UINT32_MAX);
    for (i = 0; i < 5000; i++) {
        uint64_t s = lcg() >> (lcg() % 64u);
        uint64_t r = om_fix_isqrt64(s);
        /* floor property: r^2 <= s < (r+1)^2, evaluated without overflow */
        OM_CHECK(r * r <= s);
        OM_CHECK(r == UINT32_MAX || (r + 1) * (r + 1) > s);
    }
    OM_CHECK(om_q30_sqrt(toq30(0.25)) == toq30(0.5));
    OM_CHECK(om_q30_sqrt(-5) == 0);
    OM_CHECK_NEAR((double)om_q30_rsqrt_q16(toq30(0.25)) / 65536.0, 2.0, 1.0 / 65536.0);
    OM_CHECK(om_q30_rsqrt_q16(0) == INT32_MAX);
}

static void test_v3_q30_normalize_unit_for_any_scale_and_rejects_zero(void)
{
    om_vec3_q30 u = {1, 2, 3};
    int32_t z[3] = {0, 0, 0};
    int32_t big[3] = {INT32_MIN, INT32_MIN, INT32_MIN};
    unsigned i;
    double worst = 0.0;
    OM_CHECK(om_v3_q30_normalize(z, &u) == OM_E_DEGENERATE);
    OM_CHECK(u.x == 1 && u.y == 2 && u.z == 3);                      /* untouched */
    OM_CHECK(om_v3_q30_normalize(big, &u) == OM_OK);
    OM_CHECK_NEAR(q30d(u.x), -1.0 / sqrt(3.0), 4 * LSB30);
    for (i = 0; i < 3000; i++) {
        int32_t v[3];
        double n, e;
        unsigned sh = (unsigned)(lcg() % 31u);
        v[0] = (int32_t)((int64_t)(lcg() >> 33) - (1LL << 30)) >> sh;
        v[1] = (int32_t)((int64_t)(lcg() >> 33) - (1LL << 30)) >> sh;
        v[2] = (int32_t)((int64_t)(lcg() >> 33) - (1LL << 30)) >> sh;
        if (v[0] == 0 && v[1] == 0 && v[2] == 0) continue;
        OM_CHECK(om_v3_q30_normalize(v, &u) == OM_OK);
        n = sqrt((double)v[0] * v[0] + (double)v[1] * v[1] + (double)v[2] * v[2]);
        e = fabs(q30d(u.x) - v[0] / n) + fabs(q30d(u.y) - v[1] / n) + fabs(q30d(u.z) - v[2] / n);
        if (e > worst) worst = e;
    }
    OM_CHECK_LE(worst, 3 * 3 * LSB30); /* header: < 3 LSB per component */
}

static void test_q30_sincos_small_within_8_lsb_on_half_radian(void)
{
    int i;
    double worst = 0.0;
    for (i = -500; i <= 500; i++) {
        double x = i / 1000.0;
        om_q30 s, c;
        om_q30_sincos_small(toq30(x), &s, &c);
        x = q30d(toq30(x));
        if (fabs(q30d(s) - sin(x)) > worst) worst = fabs(q30d(s) - sin(x));
        if (fabs(q30d(c) - cos(x)) > worst) worst = fabs(q30d(c) - cos(x));
    }
    OM_CHECK_LE(worst, 8 * LSB30);
}

/* exact quaternion of a rotation vector, double */
static void rotvec_quat(const double th[3], double q[4])
{
    double a = sqrt(th[0] * th[0] + th[1] * th[1] + th[2] * th[2]);
    double k = a > 1e-12 ? sin(0.5 * a) / a : 0.5;
    q[0] = cos(0.5 * a);
    q[1] = th[0] * k; q[2] = th[1] * k; q[3] = th[2] * k;
}

static double quat_angle_d(const double a[4], const double b[4])
{
    /* angle of a (x) b^-1 by its atan2 form (small angles exact) */
    double w = a[0] * b[0] + a[1] * b[1] + a[2] * b[2] + a[3] * b[3];
    double x = -a[0] * b[1] + a[1] * b[0] - a[2] * b[3] + a[3] * b[2];
    double y = -a[0] * b[2] + a[1] * b[3] + a[2] * b[0] - a[3] * b[1];
    double z = -a[0] * b[3] - a[1] * b[2] + a[2] * b[1] + a[3] * b[0];
    return 2.0 * atan2(sqrt(x * x + y * y + z * z), fabs(w));
}

static void qd(const om_quat_q30 *q, double d[4])
{
    d[0] = q30d(q->w); d[1] = q30d(q->x); d[2] = q30d(q->y); d[3] = q30d(q->z);
}

/* series truncation < 2^-32 at |theta| <= 0.5; Q30 arithmetic ~6 rounded products on each
 * component (<= 0.5 LSB each) plus up to 3 squarings for |theta| up to 2.8 rad, each
 * doubling the error: 8 x 4 LSB ~ 3e-8 rad bounds the angle error. */
static void test_quat_q30_from_rotvec_small_matches_exponential_map(void)
{
    unsigned i;
    double worst = 0.0, worst_norm = 0.0;
    for (i = 0; i < 2000; i++) {
        double amax = (i % 2) ? 0.5 : 1.6;
        double th[3], ref[4], got[4], n;
        om_vec3_q30 t;
        om_quat_q30 q;
        th[0] = urand(amax); th[1] = urand(amax); th[2] = urand(amax);
        t.x = toq30(th[0]); t.y = toq30(th[1]); t.z = toq30(th[2]);
        th[0] = q30d(t.x); th[1] = q30d(t.y); th[2] = q30d(t.z);
        om_quat_q30_from_rotvec_small(&t, &q);
        qd(&q, got);
        rotvec_quat(th, ref);
        if (quat_angle_d(got, ref) > worst) worst = quat_angle_d(got, ref);
        n = fabs(sqrt(got[0] * got[0] + got[1] * got[1] + got[2] * got[2] + got[3] * got[3]) - 1.0);
        if (n > worst_norm) worst_norm = n;
    }
    OM_CHECK_LE(worst, 32 * LSB30);
    OM_CHECK_LE(worst_norm, 32 * LSB30);
}

/* found by fuzz_filters: a full-scale rotation vector (every component near +-2 rad, Q30's
 * limit) overflowed the int64 sum of squares (3 x 2^62), undefined behaviour that UBSan
 * reports. Now summed unsigned: the result is the exponential map of |theta| = 3.46 rad,
 * halved 3 times and squared back (the 3 squarings bound the error as above) */
static void test_quat_q30_from_rotvec_small_full_scale_vector_does_not_overflow(void)
{
    static const int32_t v[4][3] = {{INT32_MAX, INT32_MAX, INT32_MAX},
                                    {INT32_MIN, INT32_MIN, INT32_MIN},
                                    {INT32_MAX, INT32_MIN, INT32_MAX},
                                    {INT32_MIN, 0, INT32_MAX}};
    unsigned i;
    for (i = 0; i < 4; i++) {
        double th[3], ref[4], got[4];
        om_vec3_q30 t;
        om_quat_q30 q;
        t.x = v[i][0]; t.y = v[i][1]; t.z = v[i][2];
        th[0] = q30d(t.x); th[1] = q30d(t.y); th[2] = q30d(t.z);
        om_quat_q30_from_rotvec_small(&t, &q);
        qd(&q, got);
        rotvec_quat(th, ref);
        OM_CHECK_LE(quat_angle_d(got, ref), 32 * LSB30);
    }
}

static void test_quat_q30_mul_normalize_rotate_match_double(void)
{
    unsigned i;
    double wm = 0.0, wr = 0.0, wn = 0.0, wi = 0.0;
    for (i = 0; i < 2000; i++) {
        double a[4], b[4], n, ref[4], got[4], v[3], rv[3], t[3];
        om_quat_q30 qa, qb, qr;
        int32_t vi[3], vo[3], vb[3];
        unsigned k;
        for (k = 0, n = 0; k < 4; k++) { a[k] = urand(1.0); n += a[k] * a[k]; }
        for (k = 0; k < 4; k++) a[k] /= sqrt(n);
        for (k = 0, n = 0; k < 4; k++) { b[k] = urand(1.0); n += b[k] * b[k]; }
        for (k = 0; k < 4; k++) b[k] /= sqrt(n);
        qa.w = toq30(a[0]); qa.x = toq30(a[1]); qa.y = toq30(a[2]); qa.z = toq30(a[3]);
        qb.w = toq30(b[0]); qb.x = toq30(b[1]); qb.y = toq30(b[2]); qb.z = toq30(b[3]);
        qd(&qa, a); qd(&qb, b);
        /* product */
        ref[0] = a[0] * b[0] - a[1] * b[1] - a[2] * b[2] - a[3] * b[3];
        ref[1] = a[0] * b[1] + a[1] * b[0] + a[2] * b[3] - a[3] * b[2];
        ref[2] = a[0] * b[2] - a[1] * b[3] + a[2] * b[0] + a[3] * b[1];
        ref[3] = a[0] * b[3] + a[1] * b[2] - a[2] * b[1] + a[3] * b[0];
        om_quat_q30_mul(&qa, &qb, &qr);
        qd(&qr, got);
        for (k = 0; k < 4; k++) if (fabs(got[k] - ref[k]) > wm) wm = fabs(got[k] - ref[k]);
        /* normalise a scaled copy (|q| from 0.01 to 1.9) */
        {
            double sc = 0.01 + (double)(i % 190) / 100.0;
            om_quat_q30 qs;
            double in[4];
            qs.w = toq30(a[0] * sc); qs.x = toq30(a[1] * sc); qs.y = toq30(a[2] * sc); qs.z = toq30(a[3] * sc);
            qd(&qs, in); /* reference: the quantised input's own direction */
            n = sqrt(in[0] * in[0] + in[1] * in[1] + in[2] * in[2] + in[3] * in[3]);
            for (k = 0; k < 4; k++) in[k] /= n;
            om_quat_q30_normalize(&qs);
            qd(&qs, got);
            if (quat_angle_d(got, in) > wn) wn = quat_angle_d(got, in);
            n = fabs(sqrt(got[0] * got[0] + got[1] * got[1] + got[2] * got[2] + got[3] * got[3]) - 1.0);
            if (n > wn) wn = n;
        }
        /* rotate a unit-scale vector in Q16 and in Q30 */
        v[0] = urand(0.55); v[1] = urand(0.55); v[2] = urand(0.55); /* |v| < 0.96 (header: |v| <= 1 in Q30) */
        vi[0] = toq30(v[0]); vi[1] = toq30(v[1]); vi[2] = toq30(v[2]);
        v[0] = q30d(vi[0]); v[1] = q30d(vi[1]); v[2] = q30d(vi[2]);
        om_quat_q30_rotate(&qa, vi, vo);
        /* reference: v + 2w(u x v) + 2u x (u x v), double */
        t[0] = 2 * (a[2] * v[2] - a[3] * v[1]);
        t[1] = 2 * (a[3] * v[0] - a[1] * v[2]);
        t[2] = 2 * (a[1] * v[1] - a[2] * v[0]);
        rv[0] = v[0] + a[0] * t[0] + a[2] * t[2] - a[3] * t[1];
        rv[1] = v[1] + a[0] * t[1] + a[3] * t[0] - a[1] * t[2];
        rv[2] = v[2] + a[0] * t[2] + a[1] * t[1] - a[2] * t[0];
        for (k = 0; k < 3; k++) if (fabs(q30d(vo[k]) - rv[k]) > wr) wr = fabs(q30d(vo[k]) - rv[k]);
        om_quat_q30_rotate_inv(&qa, vo, vb);
        for (k = 0; k < 3; k++) if (fabs(q30d(vb[k]) - v[k]) > wi) wi = fabs(q30d(vb[k]) - v[k]);
    }
    OM_CHECK_LE(wm, 0.5 * LSB30 + 1e-15);  /* one rounding of an exact 64-bit sum */
    OM_CHECK_LE(wn, 8 * LSB30);             /* header: norm within 2^-27 */
    OM_CHECK_LE(wr, 4 * LSB30);             /* t rounded (x2 through w, u), final rounding */
    OM_CHECK_LE(wi, 8 * LSB30);             /* two rotations */
}

/* 1 rad/s about a fixed tilted axis for 10 s in 1 ms steps: the exact result is known.
 * Each step adds <= ~4 LSB (3.7e-9 rad) of error; 10^4 steps bound the drift by 4e-5 rad
 * even if all errors had the same sign. */
static void test_quat_q30_integrate_constant_rate_matches_exact_rotation(void)
{
    om_quat_q30 q;
    om_vec3_q30 th;
    double axis[3] = {0.48, -0.6, 0.64}; /* unit */
    double rv[3], ref[4], got[4];
    unsigned i, n = 10000;
    om_quat_q30_identity(&q);
    th.x = toq30(axis[0] * 1e-3); th.y = toq30(axis[1] * 1e-3); th.z = toq30(axis[2] * 1e-3);
    for (i = 0; i < n; i++) om_quat_q30_integrate(&q, &th);
    rv[0] = q30d(th.x) * n; rv[1] = q30d(th.y) * n; rv[2] = q30d(th.z) * n;
    rotvec_quat(rv, ref);
    qd(&q, got);
    OM_CHECK_LE(quat_angle_d(got, ref), 4e-5);
    OM_CHECK(om_quat_q30_one_minus_absdot(&q, &q) <= 4);
}

static void test_quat_q30_normalize_zero_gives_identity(void)
{
    om_quat_q30 q = {0, 0, 0, 0};
    om_quat_q30_normalize(&q);
    OM_CHECK(q.w == OM_Q30_ONE && q.x == 0 && q.y == 0 && q.z == 0);
    q.w = INT32_MIN; q.x = INT32_MIN; q.y = INT32_MIN; q.z = INT32_MIN; /* |q| = 4: no overflow */
    om_quat_q30_normalize(&q);
    OM_CHECK_NEAR(q30d(q.w), -0.5, 4 * LSB30);
    om_quat_q30_conj(&q);
    OM_CHECK(q.x > 0);
}

int main(void)
{
    OM_RUN(test_q31_add_saturates_instead_of_wrapping);
    OM_RUN(test_q31_mul_rounds_to_nearest_and_saturates_minus_one_squared);
    OM_RUN(test_fix_clz64_matches_definition);
    OM_RUN(test_fix_rsqrt64_relative_error_below_2e_29);
    OM_RUN(test_fix_isqrt64_is_exact_floor);
    OM_RUN(test_v3_q30_normalize_unit_for_any_scale_and_rejects_zero);
    OM_RUN(test_q30_sincos_small_within_8_lsb_on_half_radian);
    OM_RUN(test_quat_q30_from_rotvec_small_matches_exponential_map);
    OM_RUN(test_quat_q30_from_rotvec_small_full_scale_vector_does_not_overflow);
    OM_RUN(test_quat_q30_mul_normalize_rotate_match_double);
    OM_RUN(test_quat_q30_integrate_constant_rate_matches_exact_rotation);
    OM_RUN(test_quat_q30_normalize_zero_gives_identity);
    OM_TEST_END("test_fix");
}
