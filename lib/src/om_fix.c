/* om_fix.c - fixed-point kernel (no floating point, no libc, no libm); see om_fix.h for the
 * formats and the per-function "Numerics:" contracts. */
#include "openmotion/om_fix.h"

#define Q30_HALF_LSB (1LL << 29)

/* round-to-nearest (ties up) arithmetic shift of a 64-bit accumulator, saturated to int32 */
static int32_t rshift_sat(int64_t acc, unsigned sh)
{
    return om_sat32((acc + (1LL << (sh - 1u))) >> sh);
}

unsigned om_fix_clz64(uint64_t a)
{
    /* binary search: no __builtin_clzll, whose libgcc fallback (__clzdi2) a freestanding
     * RV32 or M0+ image would otherwise have to link */
    unsigned n = 0;
    if (a == 0) return 64u;
    if (!(a >> 32)) { n += 32u; a <<= 32; }
    if (!(a >> 48)) { n += 16u; a <<= 16; }
    if (!(a >> 56)) { n += 8u; a <<= 8; }
    if (!(a >> 60)) { n += 4u; a <<= 4; }
    if (!(a >> 62)) { n += 2u; a <<= 2; }
    if (!(a >> 63)) { n += 1u; }
    return n;
}

/* (1/sqrt(m) - 1) * 2^16 at the midpoint m = (i + 8.5) / 32 of each interval
 * [i+8, i+9)/32 of the normalised argument u in [1/4, 1). */
static const uint16_t rsqrt_tab[24] = {
    61623, 54744, 48873, 43786, 39322, 35363, 31822, 28629, 25731, 23085, 20656, 18417,
    16344, 14417, 12620, 10939, 9362, 7879, 6480, 5159, 3908, 2720, 1592, 518};

uint32_t om_fix_rsqrt64(uint64_t s, unsigned *shift)
{
    unsigned n, i;
    uint32_t u;
    uint64_t y;
    if (s == 0) {
        if (shift) *shift = 0;
        return 0;
    }
    n = om_fix_clz64(s) & ~1u;               /* even, so the root's exponent is an integer */
    u = (uint32_t)((s << n) >> 32);          /* u / 2^32 in [1/4, 1) */
    y = (1ULL << 30) + ((uint64_t)rsqrt_tab[(u >> 27) - 8u] << 14);  /* Q30, 2.8 % */
    for (i = 0; i < 3; i++) {
        /* Newton on f(y) = 1/y^2 - u: y <- y (3 - u y^2) / 2 */
        uint64_t y2 = (y * y) >> 30;         /* Q30, < 2^33 */
        uint64_t t = ((uint64_t)u * y2) >> 32; /* u y^2, Q30, ~2^30 */
        int64_t h = (int64_t)(3ULL << 30) - (int64_t)t;
        if (h < 0) h = 0;
        y = (y * (uint64_t)h) >> 31;
    }
    if (y > (1ULL << 31)) y = 1ULL << 31;
    if (y < (1ULL << 30)) y = 1ULL << 30;
    if (shift) *shift = 62u - n / 2u;
    return (uint32_t)y;
}

uint32_t om_fix_isqrt64(uint64_t s)
{
    uint64_t rem = s, root = 0, bit = 1ULL << 62;
    while (bit > rem) bit >>= 2;
    while (bit != 0) {
        if (rem >= root + bit) {
            rem -= root + bit;
            root = (root >> 1) + bit;
        } else {
            root >>= 1;
        }
        bit >>= 2;
    }
    return (uint32_t)root;
}

om_q30 om_q30_sqrt(om_q30 a)
{
    if (a <= 0) return 0;
    return (om_q30)om_fix_isqrt64((uint64_t)a << 30);
}

om_q16 om_q30_rsqrt_q16(om_q30 a)
{
    unsigned sh;
    uint32_t y;
    uint64_t r;
    if (a <= 0) return INT32_MAX;
    y = om_fix_rsqrt64((uint64_t)a, &sh);    /* 1/sqrt(raw) = y 2^-sh; result raw = 2^31 y 2^-sh */
    r = (((uint64_t)y << 31) + (1ULL << (sh - 1u))) >> sh;
    return r > (uint64_t)INT32_MAX ? INT32_MAX : (om_q16)r;
}

/* ---- vectors ----------------------------------------------------------------- */

static uint64_t sq(int32_t a) { return (uint64_t)((int64_t)a * a); }

/* a * y / 2^sh, rounded, clamped to [-2^30, 2^30] (unit-vector component range in Q30) */
static om_q30 scale_unit(int32_t a, uint32_t y, unsigned sh)
{
    int64_t r = ((int64_t)a * (int64_t)y + (1LL << (sh - 1u))) >> sh;
    return r > OM_Q30_ONE ? OM_Q30_ONE : (r < -OM_Q30_ONE ? -OM_Q30_ONE : (om_q30)r);
}

om_status om_v3_q30_normalize(const int32_t v[3], om_vec3_q30 *out)
{
    unsigned sh;
    uint32_t r;
    uint64_t s;
    if (v == NULL || out == NULL) return OM_E_DEGENERATE;
    s = sq(v[0]) + sq(v[1]) + sq(v[2]);
    if (s == 0) return OM_E_DEGENERATE;
    r = om_fix_rsqrt64(s, &sh);              /* 1/|v| = r 2^-sh; sh >= 31 so sh - 30 >= 1 */
    out->x = scale_unit(v[0], r, sh - 30u);
    out->y = scale_unit(v[1], r, sh - 30u);
    out->z = scale_unit(v[2], r, sh - 30u);
    return OM_OK;
}

void om_v3_q30_cross(const om_vec3_q30 *a, const om_vec3_q30 *b, om_vec3_q30 *out)
{
    int32_t cx = rshift_sat((int64_t)a->y * b->z - (int64_t)a->z * b->y, 30);
    int32_t cy = rshift_sat((int64_t)a->z * b->x - (int64_t)a->x * b->z, 30);
    int32_t cz = rshift_sat((int64_t)a->x * b->y - (int64_t)a->y * b->x, 30);
    out->x = cx; out->y = cy; out->z = cz;   /* out may alias a or b */
}

om_q30 om_v3_q30_dot(const om_vec3_q30 *a, const om_vec3_q30 *b)
{
    return rshift_sat((int64_t)a->x * b->x + (int64_t)a->y * b->y + (int64_t)a->z * b->z, 30);
}

/* ---- small angles -------------------------------------------------------------- */

#define Q30(x) OM_FIX_CONST(x, 30)

void om_q30_sincos_small(om_q30 x, om_q30 *s, om_q30 *c)
{
    om_q30 x2, p;
    const om_q30 lim = Q30(0.5);
    if (x > lim) x = lim;
    if (x < -lim) x = -lim;
    x2 = om_q30_mul(x, x);
    if (s) {
        /* x (1 - x^2/3! + x^4/5! - x^6/7! + x^8/9!) */
        p = Q30(1.0 / 5040.0) - om_q30_mul(x2, Q30(1.0 / 362880.0));
        p = Q30(1.0 / 120.0) - om_q30_mul(x2, p);
        p = Q30(1.0 / 6.0) - om_q30_mul(x2, p);
        p = OM_Q30_ONE - om_q30_mul(x2, p);
        *s = om_q30_mul(x, p);
    }
    if (c) {
        /* 1 - x^2/2! + x^4/4! - x^6/6! + x^8/8! */
        p = Q30(1.0 / 720.0) - om_q30_mul(x2, Q30(1.0 / 40320.0));
        p = Q30(1.0 / 24.0) - om_q30_mul(x2, p);
        p = Q30(0.5) - om_q30_mul(x2, p);
        *c = OM_Q30_ONE - om_q30_mul(x2, p);
    }
}

void om_quat_q30_from_rotvec_small(const om_vec3_q30 *theta, om_quat_q30 *out)
{
    om_quat_q30 q;
    om_vec3_q30 th;
    om_q30 t2, p;
    unsigned k = 0, i;
    int64_t n2;
    th.x = theta->x; th.y = theta->y; th.z = theta->z;
    /* |theta|^2 in Q30. Each square is at most 2^62 (Q60, < 4), their sum up to 3 * 2^62: beyond
       int64 (the fuzzer found a full-scale step), within uint64, so summed unsigned; the same
       rounding as before, and n2 < 3 * 2^32 */
    n2 = (int64_t)(((uint64_t)((int64_t)th.x * th.x) + (uint64_t)((int64_t)th.y * th.y) +
                    (uint64_t)((int64_t)th.z * th.z) + (uint64_t)Q30_HALF_LSB) >> 30);
    /* halve the angle until |theta| <= 0.5 rad; square the result back k times below */
    while (n2 > (int64_t)Q30(0.25) && k < 3u) {
        th.x /= 2; th.y /= 2; th.z /= 2;
        n2 = (n2 + 2) / 4;
        k++;
    }
    t2 = (om_q30)n2;
    /* w = cos(|th|/2) = 1 - t2/8 + t2^2/384 - t2^3/46080 + t2^4/10321920 */
    p = Q30(1.0 / 46080.0) - om_q30_mul(t2, Q30(1.0 / 10321920.0));
    p = Q30(1.0 / 384.0) - om_q30_mul(t2, p);
    p = Q30(1.0 / 8.0) - om_q30_mul(t2, p);
    q.w = OM_Q30_ONE - om_q30_mul(t2, p);
    /* sin(|th|/2)/|th| = 1/2 - t2/48 + t2^2/3840 - t2^3/645120 + t2^4/185794560 */
    p = Q30(1.0 / 645120.0) - om_q30_mul(t2, Q30(1.0 / 185794560.0));
    p = Q30(1.0 / 3840.0) - om_q30_mul(t2, p);
    p = Q30(1.0 / 48.0) - om_q30_mul(t2, p);
    p = Q30(0.5) - om_q30_mul(t2, p);
    q.x = om_q30_mul(th.x, p);
    q.y = om_q30_mul(th.y, p);
    q.z = om_q30_mul(th.z, p);
    for (i = 0; i < k; i++) om_quat_q30_mul(&q, &q, &q);
    out->w = q.w; out->x = q.x; out->y = q.y; out->z = q.z;
}

/* ---- quaternions ------------------------------------------------------------------ */

static om_q30 neg_sat(om_q30 a) { return a == INT32_MIN ? INT32_MAX : -a; }

void om_quat_q30_conj(om_quat_q30 *q)
{
    q->x = neg_sat(q->x);
    q->y = neg_sat(q->y);
    q->z = neg_sat(q->z);
}

void om_quat_q30_mul(const om_quat_q30 *pa, const om_quat_q30 *pb, om_quat_q30 *out)
{
    /* locals: out may alias a or b */
    const int32_t aw = pa->w, ax = pa->x, ay = pa->y, az = pa->z;
    const int32_t bw = pb->w, bx = pb->x, by = pb->y, bz = pb->z;
    out->w = rshift_sat((int64_t)aw * bw - (int64_t)ax * bx - (int64_t)ay * by - (int64_t)az * bz, 30);
    out->x = rshift_sat((int64_t)aw * bx + (int64_t)ax * bw + (int64_t)ay * bz - (int64_t)az * by, 30);
    out->y = rshift_sat((int64_t)aw * by - (int64_t)ax * bz + (int64_t)ay * bw + (int64_t)az * bx, 30);
    out->z = rshift_sat((int64_t)aw * bz + (int64_t)ax * by - (int64_t)ay * bx + (int64_t)az * bw, 30);
}

void om_quat_q30_normalize(om_quat_q30 *q)
{
    unsigned sh;
    uint32_t r;
    /* each square < 2^62; pre-shifted by 2 the sum of four is < 2^62 */
    uint64_t s = (sq(q->w) >> 2) + (sq(q->x) >> 2) + (sq(q->y) >> 2) + (sq(q->z) >> 2);
    if (s == 0) {
        om_quat_q30_identity(q);
        return;
    }
    r = om_fix_rsqrt64(s, &sh);              /* 1/|q| = r 2^-(sh+1) */
    q->w = scale_unit(q->w, r, sh + 1u - 30u);
    q->x = scale_unit(q->x, r, sh + 1u - 30u);
    q->y = scale_unit(q->y, r, sh + 1u - 30u);
    q->z = scale_unit(q->z, r, sh + 1u - 30u);
}

void om_quat_q30_rotate(const om_quat_q30 *q, const int32_t v[3], int32_t out[3])
{
    /* v' = v + w t + u x t, t = 2 u x v  (u = vector part) */
    const int64_t one = 1LL << 30;
    const int32_t v0 = v[0], v1 = v[1], v2 = v[2];   /* out may alias v */
    int32_t t0 = rshift_sat(2 * ((int64_t)q->y * v2 - (int64_t)q->z * v1), 30);
    int32_t t1 = rshift_sat(2 * ((int64_t)q->z * v0 - (int64_t)q->x * v2), 30);
    int32_t t2 = rshift_sat(2 * ((int64_t)q->x * v1 - (int64_t)q->y * v0), 30);
    out[0] = rshift_sat((int64_t)v0 * one + (int64_t)q->w * t0 + (int64_t)q->y * t2 - (int64_t)q->z * t1, 30);
    out[1] = rshift_sat((int64_t)v1 * one + (int64_t)q->w * t1 + (int64_t)q->z * t0 - (int64_t)q->x * t2, 30);
    out[2] = rshift_sat((int64_t)v2 * one + (int64_t)q->w * t2 + (int64_t)q->x * t1 - (int64_t)q->y * t0, 30);
}

void om_quat_q30_rotate_inv(const om_quat_q30 *q, const int32_t v[3], int32_t out[3])
{
    om_quat_q30 c;
    c.w = q->w; c.x = q->x; c.y = q->y; c.z = q->z;   /* field copies: no memcpy on RV32 -Os */
    om_quat_q30_conj(&c);
    om_quat_q30_rotate(&c, v, out);
}

void om_quat_q30_integrate(om_quat_q30 *q, const om_vec3_q30 *theta)
{
    om_quat_q30 dq;
    om_quat_q30_from_rotvec_small(theta, &dq);
    om_quat_q30_mul(q, &dq, q);
    om_quat_q30_normalize(q);
}

om_q30 om_quat_q30_one_minus_absdot(const om_quat_q30 *a, const om_quat_q30 *b)
{
    int64_t d = ((int64_t)a->w * b->w + (int64_t)a->x * b->x + (int64_t)a->y * b->y + (int64_t)a->z * b->z + Q30_HALF_LSB) >> 30;
    if (d < 0) d = -d;
    return om_sat32((int64_t)OM_Q30_ONE - d);
}
