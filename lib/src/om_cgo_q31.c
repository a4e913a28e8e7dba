/* om_cgo_q31.c - fixed-point twin of om_cgo.c (explicit complementary filter with gyro bias,
 * Mahony, Hamel, Pflimlin 2008, eq. (32) with the quaternion kinematics of eq. (45)).
 *
 * The steps, gates and mode logic are those of lib/src/om_cgo.c, numbered the same way;
 * read that file for the reasoning. Formats are in om_cgo_q31.h. Numerics, for the whole
 * update: every product is 32x32 -> 64 bits and is rounded to nearest (ties up) once, when
 * it is shifted back; every sum that can leave int32 is formed in 64 bits and saturated;
 * squared norms are unsigned 64-bit (three squares of int32 cannot overflow them). The
 * only roots are om_fix_rsqrt64 (relative error < 2^-29). No floating point, no division
 * (the time constants come as precomputed rates), no libc.
 */
#include "openmotion/om_cgo_q31.h"

#define M_INIT     0x01u
#define M_TIME     0x02u
#define M_CONV     0x04u
#define M_MAGREF   0x10u
#define M_MAGCONV  0x20u
#define M_RESTED   0x40u
#define M_NOHEAD   0x08u /* started without a usable field (as om_cgo.c) */

#define ONE OM_Q30_ONE
/* accelerometer and magnetometer inputs are clamped to +-8192 units (Q16) so that the
 * squared norms and gate products fit their 64-bit accumulators */
#define MAG_CLAMP (1 << 29)

static void count(uint16_t *c)
{
    if (*c < 0xFFFFu) (*c)++;
}

static int32_t rsh(int64_t acc, unsigned sh) { return om_sat32((acc + (1LL << (sh - 1u))) >> sh); }
static int32_t mulsh(int32_t a, int32_t b, unsigned sh) { return rsh((int64_t)a * b, sh); }
static uint64_t sq(int32_t a) { return (uint64_t)((int64_t)a * a); }
static int32_t clampi(int32_t a, int32_t lo, int32_t hi) { return a < lo ? lo : (a > hi ? hi : a); }
static int32_t absi(int32_t a) { return a < 0 ? (a == INT32_MIN ? INT32_MAX : -a) : a; }

/* Q30 unit-vector components (r) dotted with any-format v, result in v's format */
static int32_t dot_r(const int32_t r[3], const int32_t v[3])
{
    return rsh((int64_t)r[0] * v[0] + (int64_t)r[1] * v[1] + (int64_t)r[2] * v[2], 30);
}

static void cross_q30(const int32_t a[3], const int32_t b[3], int32_t out[3], unsigned sh)
{
    int32_t x = rsh((int64_t)a[1] * b[2] - (int64_t)a[2] * b[1], sh);
    int32_t y = rsh((int64_t)a[2] * b[0] - (int64_t)a[0] * b[2], sh);
    int32_t z = rsh((int64_t)a[0] * b[1] - (int64_t)a[1] * b[0], sh);
    out[0] = x; out[1] = y; out[2] = z;
}

static int normalize3(const int32_t v[3], int32_t out[3])
{
    om_vec3_q30 u;
    if (om_v3_q30_normalize(v, &u) != OM_OK) return 0;
    out[0] = u.x; out[1] = u.y; out[2] = u.z;
    return 1;
}

/* dt / tau in Q30 from a rate constant (OM_CGO_Q31_RATE), clamped to [0, 1] */
static int32_t alpha(uint32_t dt_us, int32_t rate)
{
    int64_t a = ((int64_t)dt_us * rate + 512) >> 10;
    return a > ONE ? ONE : (int32_t)a;
}

/* NED <-> ENU: (0, h, h, 0) (x) q, canonical (w >= 0); its own inverse (as om_math.c) */
static void frame_turn(const om_quat_q30 *in, om_frame frame, om_quat_q30 *out)
{
    static const om_quat_q30 turn = {0, OM_FIX_CONST(0.70710678118654752, 30), OM_FIX_CONST(0.70710678118654752, 30), 0};
    out->w = in->w; out->x = in->x; out->y = in->y; out->z = in->z;
    if (frame != OM_FRAME_ENU) return;
    om_quat_q30_mul(&turn, out, out);
    if (out->w < 0) {
        out->w = -out->w; out->x = -out->x; out->y = -out->y; out->z = -out->z;
    }
}

/* rate == OM_CGO_Q31_RATE(tau) within rounding: |rate tau - 2^40| <= tau (no division) */
static int rate_ok(uint32_t tau_us, int32_t rate)
{
    int64_t e = (int64_t)rate * tau_us - (1LL << 40);
    return tau_us > 0u && rate > 0 && (e < 0 ? -e : e) <= (int64_t)tau_us;
}

om_status om_cgo_q31_init(om_cgo_q31 *f, const om_cgo_q31_config *c)
{
    if (f == NULL || c == NULL) return OM_E_ARG;
    if ((c->frame != OM_FRAME_NED && c->frame != OM_FRAME_ENU) || (c->use_mag != 0 && c->use_mag != 1) ||
        c->kp_q24 < 0 || c->ki_q24 < 0 || c->ki_rest_q24 < 0 || c->k_acc_q24 < 0 || c->k_mag_q24 < 0 ||
        c->kp_boost_q16 < OM_Q16_ONE || c->gravity_q16 < 65 || c->acc_gate_q16 <= 0 || c->bias_gate_q16 <= 0 ||
        (c->acc_tau_us != 0u && !rate_ok(c->acc_tau_us, c->acc_rate)) || c->mag_gate_q30 <= 0 ||
        !rate_ok(c->mag_tau_us, c->mag_rate) || c->rest_gyro_q24 < 0 || c->rest_acc_q16 < 0 ||
        c->rest_min_us == 0u || !rate_ok(c->rest_tau_us, c->rest_rate) || c->rest_tau_us > 100000000u ||
        c->rest_min_us > 100000000u || c->bias_max_q31 <= 0 || c->max_dt_us == 0u || c->max_dt_us > 1000000u) {
        return OM_E_ARG;
    }
    f->cfg = c;
    om_cgo_q31_reset(f);
    return OM_OK;
}

void om_cgo_q31_reset(om_cgo_q31 *f)
{
    if (f == NULL) return;
    om_quat_q30_identity(&f->q);
    f->bias[0] = f->bias[1] = f->bias[2] = 0;
    f->t_prev_us = 0u;
    f->mag_ref_h = f->mag_ref_v = 0;
    f->rest_us = 0u;
    f->acc_n = f->acc_e = 0;
    f->stats.input_rejected = f->stats.acc_rejected = f->stats.mag_rejected = 0u;
    f->mode = 0u;
    f->flags = 0u;
}

om_status om_cgo_q31_set_quat(om_cgo_q31 *f, const om_quat_q30 *q)
{
    om_quat_q30 n;
    if (f == NULL || f->cfg == NULL || q == NULL || (q->w == 0 && q->x == 0 && q->y == 0 && q->z == 0)) {
        return OM_E_ARG;
    }
    n.w = q->w; n.x = q->x; n.y = q->y; n.z = q->z;
    om_quat_q30_normalize(&n);
    frame_turn(&n, f->cfg->frame, &f->q);
    f->mode = (uint8_t)(f->mode | M_INIT | M_CONV | M_MAGCONV);
    return OM_OK;
}

static int nonzero3(const int32_t v[3]) { return v[0] != 0 || v[1] != 0 || v[2] != 0; }

/* om_quat_from_acc_mag in fixed point: TRIAD with gravity trusted, then the quaternion of
 * the rows (north, east, down) by Shepperd's pivot, normalised instead of divided. */
static om_status try_init(om_cgo_q31 *f, const om_imu_sample_q31 *s)
{
    const om_cgo_q31_config *c = f->cfg;
    int32_t d[3], e[3], n[3], m[3];
    int64_t tr, v[4];
    om_quat_q30 q;
    int i, have_east = 0;
    uint8_t nohead = 0u;
    if (!(s->has & OM_HAS_ACC) || !normalize3(s->acc_q16, d)) return OM_E_NODATA;
    for (i = 0; i < 3; i++) d[i] = -d[i]; /* down = -a/|a| (|d_i| <= 2^30: no overflow) */
    if (c->use_mag && (!(s->has & OM_HAS_MAG) || !nonzero3(s->mag_q16))) {
        /* 9D without a usable field yet (as om_cgo.c): tilt now, the heading from the first
           usable reading (M_NOHEAD) */
        nohead = M_NOHEAD;
    } else if (c->use_mag) {
        for (i = 0; i < 3; i++) m[i] = clampi(s->mag_q16[i], -MAG_CLAMP, MAG_CLAMP);
        cross_q30(d, m, e, 30);              /* Q16 */
        /* usable when |down x m| > ~1e-3 |m| (2^-10: 0.98e-3) */
        if (sq(e[0]) + sq(e[1]) + sq(e[2]) > ((sq(m[0]) + sq(m[1]) + sq(m[2])) >> 20) && normalize3(e, e)) {
            cross_q30(e, d, n, 30);          /* north = east x down, Q30 */
            have_east = 1;
        }
    }
    if (!have_east) {
        /* tilt only, yaw = 0: north = sensor x axis projected on the horizontal plane */
        int32_t p[3];
        p[0] = ONE - mulsh(d[0], d[0], 30);
        p[1] = -mulsh(d[0], d[1], 30);
        p[2] = -mulsh(d[0], d[2], 30);
        if (!normalize3(p, n)) {             /* x axis vertical: pitch +-90 deg, roll 0 */
            n[0] = 0; n[1] = 0; n[2] = -d[0];
        }
        cross_q30(d, n, e, 30);              /* east = down x north */
    }
    /* rows r1 = n, r2 = e, r3 = d: R[i][j]; Shepperd, each 4-vector is |4w| q, scaled by 1/4 */
    tr = (int64_t)n[0] + e[1] + d[2];
    if (tr >= n[0] && tr >= e[1] && tr >= d[2]) {
        v[0] = ONE + tr; v[1] = (int64_t)d[1] - e[2]; v[2] = (int64_t)n[2] - d[0]; v[3] = (int64_t)e[0] - n[1];
    } else if (n[0] >= e[1] && n[0] >= d[2]) {
        v[0] = (int64_t)d[1] - e[2]; v[1] = (int64_t)ONE + n[0] - e[1] - d[2]; v[2] = (int64_t)n[1] + e[0]; v[3] = (int64_t)n[2] + d[0];
    } else if (e[1] >= d[2]) {
        v[0] = (int64_t)n[2] - d[0]; v[1] = (int64_t)n[1] + e[0]; v[2] = (int64_t)ONE + e[1] - n[0] - d[2]; v[3] = (int64_t)e[2] + d[1];
    } else {
        v[0] = (int64_t)e[0] - n[1]; v[1] = (int64_t)n[2] + d[0]; v[2] = (int64_t)e[2] + d[1]; v[3] = (int64_t)ONE + d[2] - n[0] - e[1];
    }
    q.w = (int32_t)(v[0] / 4); q.x = (int32_t)(v[1] / 4); q.y = (int32_t)(v[2] / 4); q.z = (int32_t)(v[3] / 4);
    om_quat_q30_normalize(&q);
    if (q.w < 0) {
        q.w = -q.w; q.x = -q.x; q.y = -q.y; q.z = -q.z;
    }
    f->q.w = q.w; f->q.x = q.x; f->q.y = q.y; f->q.z = q.z; /* field copies: no memcpy on RV32 */
    f->t_prev_us = s->t_us;
    f->mode = (uint8_t)(f->mode | M_INIT | M_TIME | M_CONV | M_MAGCONV | nohead);
    f->flags = OM_CGO_Q31_INITIALISED | OM_CGO_Q31_CONVERGING;
    return OM_OK;
}

om_status om_cgo_q31_update(om_cgo_q31 *f, const om_imu_sample_q31 *s)
{
    const om_cgo_q31_config *c;
    om_status ret = OM_OK;
    int32_t r1[3], r2[3], r3[3], corr[3] = {0, 0, 0}, integ[3] = {0, 0, 0}, b[3];
    int32_t kp_a, kp_m, acc_dev = -1, ecx = 0, ecy = 0, ecz = 0;
    uint32_t dt_us = 0u, dt_q32;
    int has_g, acc_used = 0, i;
    uint8_t mode;
    om_quat_q30 qp;

    if (f == NULL || s == NULL || f->cfg == NULL) return OM_E_ARG;
    c = f->cfg;
    f->flags = 0u;
    has_g = (s->has & OM_HAS_GYRO) != 0u;

    /* 1. whole-sample checks (a Q24 gyro cannot be non-finite or absurd) */
    if (!(f->mode & M_INIT)) return try_init(f, s);
    if (!(f->mode & M_TIME)) {
        f->t_prev_us = s->t_us;
        f->mode = (uint8_t)(f->mode | M_TIME);
        return OM_OK;
    }
    {
        uint32_t du = s->t_us - f->t_prev_us;
        int bad = (du == 0u) || du > c->max_dt_us;
        if (has_g) {
            if (bad) {
                f->t_prev_us = s->t_us;
                f->flags = OM_CGO_Q31_INPUT_REJECTED;
                count(&f->stats.input_rejected);
                return OM_E_INPUT;
            }
            dt_us = du;
        } else if (!bad) {
            dt_us = du;
        }
    }
    /* dt in seconds, Q32 (dt <= 1 s): dt_us * 2^52/10^6 / 2^20, rel. error < 1e-10 */
    dt_q32 = (uint32_t)(((uint64_t)dt_us * 4503599627ULL + (1ULL << 19)) >> 20);

    mode = f->mode;
    kp_a = (mode & M_CONV) ? mulsh(c->kp_q24, c->kp_boost_q16, 16) : c->kp_q24;
    kp_m = (mode & (M_CONV | M_MAGCONV)) ? mulsh(c->kp_q24, c->kp_boost_q16, 16) : c->kp_q24;

    /* 7a. prediction with the gyro first: qp = q (x) exp(theta/2), theta = (gyro - b) dt */
    qp.w = f->q.w; qp.x = f->q.x; qp.y = f->q.y; qp.z = f->q.z;
    if (has_g) {
        om_vec3_q30 th;
        om_quat_q30 dq;
        int32_t w[3];
        for (i = 0; i < 3; i++) {
            int32_t wi = om_sat32((int64_t)s->gyro_q24[i] - rsh(f->bias[i], 7));
            w[i] = rsh((int64_t)wi * dt_q32, 26);              /* Q24 * Q32 -> Q30 rad */
        }
        th.x = w[0]; th.y = w[1]; th.z = w[2];
        om_quat_q30_from_rotvec_small(&th, &dq);
        om_quat_q30_mul(&qp, &dq, &qp);                          /* unit to 2^-28 */
    }

    /* 2. rows of R(qp) (Q30): 2ab terms as one 64-bit sum shifted by 29 */
    {
        const int64_t w = qp.w, x = qp.x, y = qp.y, z = qp.z;
        r1[0] = ONE - rsh(y * y + z * z, 29); r1[1] = rsh(x * y - w * z, 29); r1[2] = rsh(x * z + w * y, 29);
        r2[0] = rsh(x * y + w * z, 29); r2[1] = ONE - rsh(x * x + z * z, 29); r2[2] = rsh(y * z - w * x, 29);
        r3[0] = rsh(x * z - w * y, 29); r3[1] = rsh(y * z + w * x, 29); r3[2] = ONE - rsh(x * x + y * y, 29);
    }

    /* 3. gravity direction, from the low-passed earth-frame specific force */
    if (s->has & OM_HAS_ACC) {
        int32_t a[3], ah[3];
        for (i = 0; i < 3; i++) a[i] = clampi(s->acc_q16[i], -MAG_CLAMP, MAG_CLAMP);
        if (!normalize3(a, ah)) {
            f->flags |= OM_CGO_Q31_ACC_BAD;
            count(&f->stats.acc_rejected);
            ret = OM_PARTIAL;
        } else {
            const int32_t g = c->gravity_q16;
            int32_t na = dot_r(ah, a);                            /* |a| = a . a_hat, Q16 */
            int32_t an = dot_r(r1, a), ae = dot_r(r2, a), ad = dot_r(r3, a);
            int32_t ex, ey, k, e[3];
            uint32_t yg;
            unsigned shg;
            uint64_t e2;
            int use;
            acc_dev = absi(om_sat32((int64_t)na - g));
            use = acc_dev < c->acc_gate_q16 || (mode & M_CONV);
            if (!use) {
                f->flags |= OM_CGO_Q31_ACC_GATED;
                count(&f->stats.acc_rejected);
                ret = OM_PARTIAL;
            } else if (mode & M_CONV) {
                /* converged once the reading agrees within a chord of 0.05 (~3 deg) */
                int64_t dd = (int64_t)ad + na;
                uint64_t ch = sq(an) + sq(ae) + (uint64_t)(dd * dd);
                uint64_t n2 = sq(a[0]) + sq(a[1]) + sq(a[2]);
                f->acc_n = om_sat32((int64_t)an * 256);
                f->acc_e = om_sat32((int64_t)ae * 256);
                if (ch < ((n2 >> 12) * 2621u) >> 8) mode = (uint8_t)(mode & ~M_CONV);
            } else {
                int32_t al = c->acc_tau_us > 0u ? alpha(dt_us, c->acc_rate) : ONE;
                f->acc_n = om_q31_add_sat(f->acc_n, mulsh(al, om_q31_sub_sat(om_sat32((int64_t)an * 256), f->acc_n), 30));
                f->acc_e = om_q31_add_sat(f->acc_e, mulsh(al, om_q31_sub_sat(om_sat32((int64_t)ae * 256), f->acc_e), 30));
            }
            /* earth-frame error (-A_e, A_n, 0)/g, Q30: A (Q24) times 1/g = yg 2^-shg (raw Q16) */
            yg = om_fix_rsqrt64(sq(g), &shg);
            ex = rsh(-(int64_t)f->acc_e * (int64_t)yg, shg - 22u);
            ey = rsh((int64_t)f->acc_n * (int64_t)yg, shg - 22u);
            e2 = sq(ex) + sq(ey);
            if (((mode & M_CONV) && ad > 0) || e2 > (1ULL << 60)) {
                /* more than 90 deg off, or saturated: unit-length correction */
                if (e2 > 1152922u) {                              /* 1e-12 in Q60 */
                    int32_t v[3], u[3] = {0, 0, 0};
                    v[0] = ex; v[1] = ey; v[2] = 0;
                    if (normalize3(v, u)) { /* cannot fail: e2 > 0 */
                        ex = u[0];
                        ey = u[1];
                    }
                } else {
                    ex = ONE;
                }
            }
            k = mulsh(kp_a, c->k_acc_q24, 24);                  /* Q24 */
            ecx = mulsh(ex, k, 30);
            ecy = mulsh(ey, k, 30);
            for (i = 0; i < 3; i++) e[i] = rsh((int64_t)r1[i] * ex + (int64_t)r2[i] * ey, 30); /* R^T e */
            for (i = 0; i < 3; i++) corr[i] = mulsh(e[i], k, 30);
            {
                /* implied linear acceleration a - g vhat1 = a + g r3 (sensor frame) */
                int32_t lin[3];
                for (i = 0; i < 3; i++) lin[i] = om_sat32((int64_t)a[i] + mulsh(r3[i], g, 30));
                if (use && !(mode & M_CONV) && !(f->mode & M_CONV) &&
                    sq(lin[0]) + sq(lin[1]) + sq(lin[2]) < sq(c->bias_gate_q16)) {
                    for (i = 0; i < 3; i++) integ[i] = mulsh(e[i], c->k_acc_q24, 30);
                    acc_used = 1;
                }
            }
        }
    }

    /* 4. magnetometer: heading only */
    if (c->use_mag && (s->has & OM_HAS_MAG)) {
        int32_t m[3];
        for (i = 0; i < 3; i++) m[i] = clampi(s->mag_q16[i], -MAG_CLAMP, MAG_CLAMP);
        if (!nonzero3(m)) {
            f->flags |= OM_CGO_Q31_MAG_BAD;
            count(&f->stats.mag_rejected);
            ret = OM_PARTIAL;
        } else {
            int32_t mn = dot_r(r1, m), me = dot_r(r2, m), md = dot_r(r3, m), mh = 0, sn = 0;
            int32_t h[3], hu[3];
            uint64_t n2 = sq(m[0]) + sq(m[1]) + sq(m[2]);
            int ok = sq(mn) + sq(me) > (n2 >> 20);   /* vertical field: no heading */
            int took = 0;                             /* the heading was taken from it */
            h[0] = mn; h[1] = me; h[2] = 0;
            if (ok && (mode & M_NOHEAD) && normalize3(h, hu)) {
                /* the heading of a start without a field, from this reading (as om_cgo.c,
                   whose TRIAD with the vertical of qp kept is this turn): qp <- (cos t/2, 0,
                   0, sin t/2) (x) qp, cos t = hu[0], sin t = -hu[1]; the half-angle
                   quaternion (1 + cos t, 0, 0, sin t) halved (1 + cos t reaches 2^31 in Q30)
                   and normalised, a half turn (0, 0, 0, 1). The earth-frame low-pass and this
                   sample's earth-frame correction, referred to the old heading, start again;
                   no correction from this reading */
                om_quat_q30 t;
                t.w = (int32_t)(((int64_t)ONE + hu[0]) / 2);
                t.x = 0;
                t.y = 0;
                t.z = -hu[1] / 2;
                if (t.w < 1024 && absi(t.z) < 1024) {
                    t.w = 0;
                    t.z = ONE;
                }
                om_quat_q30_normalize(&t);
                om_quat_q30_mul(&t, &qp, &qp);
                f->acc_n = f->acc_e = ecx = ecy = 0;
                mode = (uint8_t)(mode & ~M_NOHEAD);
                took = 1;
            } else if (ok && normalize3(h, hu)) {
                mh = dot_r(hu, h);                     /* |m_h|, Q16 */
                sn = -hu[1];                           /* sin(heading error) = -m_e/|m_h| */
                if (!(mode & M_CONV) && (mode & M_MAGREF) && f->mag_ref_h >= 256) {
                    /* as the float CGO: |m_h| replaced by the learned |ref_h| (gated to
                       within mag_gate of it). 1/ref_h = y 2^-sh (raw Q16, sh >= 38 since
                       ref_h >= 2^8), so -m_e/ref_h in Q30 is -m_e y 2^(30 - sh);
                       |m_e| y < 2^62 */
                    unsigned shr;
                    uint32_t yr = om_fix_rsqrt64(sq(f->mag_ref_h), &shr);
                    sn = rsh(-(int64_t)me * (int64_t)yr, shr - 30u); /* as the float: unclamped */
                }
                if (!(mode & M_CONV)) {
                    if (!(mode & M_MAGREF)) {
                        /* the first reference at rest only, as the float CGO */
                        if (f->rest_us >= c->rest_min_us) {
                            f->mag_ref_h = mh;
                            f->mag_ref_v = md;
                            mode = (uint8_t)(mode | M_MAGREF);
                        }
                    } else {
                        /* |(dh, dv)|^2 <= gate^2 |ref|^2, in Q8 units (values < 2^22) */
                        int64_t dh = ((int64_t)mh - f->mag_ref_h) / 256, dv = ((int64_t)md - f->mag_ref_v) / 256;
                        int64_t rh = f->mag_ref_h / 256, rv = f->mag_ref_v / 256;
                        int64_t g2 = mulsh(c->mag_gate_q30, c->mag_gate_q30, 44); /* Q16 */
                        ok = (dh * dh + dv * dv) * 65536 <= g2 * (rh * rh + rv * rv);
                    }
                }
            } else {
                ok = 0;
            }
            if (ok && !took) {
                int32_t k;
                if (mn < 0) sn = me > 0 ? -ONE : ONE;
                k = mulsh(mulsh(kp_m, c->k_mag_q24, 24), sn, 30);  /* Q24 */
                for (i = 0; i < 3; i++) corr[i] = om_q31_add_sat(corr[i], mulsh(r3[i], k, 30));
                ecz = k;
                if (mode & M_MAGCONV) {
                    /* heading converged (1 deg), judged only once the vertical is right */
                    if (!(mode & M_CONV) && mn > 0 && absi(sn) < OM_FIX_CONST(0.0175, 30)) {
                        mode = (uint8_t)(mode & ~M_MAGCONV);
                    }
                } else if (!(mode & M_CONV)) {
                    k = mulsh(c->k_mag_q24, sn, 30);
                    for (i = 0; i < 3; i++) integ[i] = om_q31_add_sat(integ[i], mulsh(r3[i], k, 30));
                }
                if (acc_used) {
                    int32_t al = alpha(dt_us, c->mag_rate);
                    f->mag_ref_h = om_q31_add_sat(f->mag_ref_h, mulsh(al, om_q31_sub_sat(mh, f->mag_ref_h), 30));
                    f->mag_ref_v = om_q31_add_sat(f->mag_ref_v, mulsh(al, om_q31_sub_sat(md, f->mag_ref_v), 30));
                }
            } else if (!ok) {
                f->flags |= OM_CGO_Q31_MAG_GATED;
                count(&f->stats.mag_rejected);
                ret = OM_PARTIAL;
            }
        }
    }

    /* 5. bias integrator, eq. (32): db = -k_I omega_mes dt (Q31 rad/s) */
    {
        int32_t ki = (mode & M_RESTED) ? c->ki_rest_q24 : c->ki_q24;
        for (i = 0; i < 3; i++) {
            int32_t rate = rsh((int64_t)ki * integ[i], 17);           /* Q31 rad/s^2 */
            b[i] = om_sat32((int64_t)f->bias[i] - rsh((int64_t)rate * dt_q32, 32));
        }
    }
    /* 6. rest: the gyro reads the bias */
    if (has_g) {
        int32_t u[3];
        int still;
        /* the bias counts as measured after 3 rest_tau of learning; an outlier costs rest_min/4 */
        uint32_t full = c->rest_min_us + 3u * c->rest_tau_us, dec = c->rest_min_us / 4u;
        for (i = 0; i < 3; i++) u[i] = om_sat32((int64_t)s->gyro_q24[i] - rsh(f->bias[i], 7));
        still = sq(u[0]) + sq(u[1]) + sq(u[2]) < sq(c->rest_gyro_q24) && (acc_dev < 0 || acc_dev < c->rest_acc_q16);
        if (still) {
            uint32_t t = f->rest_us + dt_us;
            f->rest_us = t > full ? full : t;
        } else {
            f->rest_us = f->rest_us > dec ? f->rest_us - dec : 0u;
            if (f->rest_us > full) f->rest_us = full;
        }
        if (still && f->rest_us >= c->rest_min_us) {
            int32_t al = alpha(dt_us, c->rest_rate);
            for (i = 0; i < 3; i++) b[i] = om_sat32((int64_t)b[i] + rsh((int64_t)u[i] * al, 23));
            f->flags |= OM_CGO_Q31_REST;
            if (f->rest_us >= full) mode = (uint8_t)(mode | M_RESTED);
        }
    }
    for (i = 0; i < 3; i++) f->bias[i] = clampi(b[i], -c->bias_max_q31, c->bias_max_q31);

    /* 7b. correction, first order: q = qp + qp (x) (0, h), h = k_P omega_mes dt / 2, then
       renormalisation */
    {
        int32_t h[3];
        for (i = 0; i < 3; i++) h[i] = rsh((int64_t)corr[i] * dt_q32, 27);   /* Q30 rad / 2 */
        f->q.w = rsh((int64_t)qp.w * ONE - (int64_t)qp.x * h[0] - (int64_t)qp.y * h[1] - (int64_t)qp.z * h[2], 30);
        f->q.x = rsh((int64_t)qp.x * ONE + (int64_t)qp.w * h[0] + (int64_t)qp.y * h[2] - (int64_t)qp.z * h[1], 30);
        f->q.y = rsh((int64_t)qp.y * ONE + (int64_t)qp.w * h[1] - (int64_t)qp.x * h[2] + (int64_t)qp.z * h[0], 30);
        f->q.z = rsh((int64_t)qp.z * ONE + (int64_t)qp.w * h[2] + (int64_t)qp.x * h[1] - (int64_t)qp.y * h[0], 30);
        om_quat_q30_normalize(&f->q);
    }
    {
        /* the correction rotated the estimated earth frame by ecorr dt: rotate the stored
           low-passed specific force A = (acc_n, acc_e, -g) with it (A += w x A) */
        int32_t an = f->acc_n, ae = f->acc_e;
        int64_t dn = (int64_t)mulsh(c->gravity_q16, ecy, 16) + mulsh(ecz, ae, 24);   /* Q24 */
        int64_t de = (int64_t)mulsh(c->gravity_q16, ecx, 16) + mulsh(ecz, an, 24);
        f->acc_n = om_sat32((int64_t)an - rsh(om_sat32(dn) * (int64_t)dt_q32, 32));
        f->acc_e = om_sat32((int64_t)ae + rsh(om_sat32(de) * (int64_t)dt_q32, 32));
    }
    if (has_g) f->t_prev_us = s->t_us;
    f->mode = mode;
    if (mode & (M_CONV | M_MAGCONV)) f->flags |= OM_CGO_Q31_CONVERGING;
    return ret;
}

void om_cgo_q31_get_quat(const om_cgo_q31 *f, om_quat_q30 *q)
{
    if (q == NULL) return;
    if (f == NULL || f->cfg == NULL) {
        om_quat_q30_identity(q);
        return;
    }
    frame_turn(&f->q, f->cfg->frame, q);
}

void om_cgo_q31_get_bias(const om_cgo_q31 *f, int32_t bias_q31[3])
{
    int i;
    if (bias_q31 == NULL) return;
    for (i = 0; i < 3; i++) bias_q31[i] = f == NULL ? 0 : f->bias[i];
}

uint32_t om_cgo_q31_get_flags(const om_cgo_q31 *f) { return f == NULL ? 0u : (uint32_t)f->flags; }

om_cgo_q31_stats om_cgo_q31_get_stats(const om_cgo_q31 *f)
{
    om_cgo_q31_stats z = {0u, 0u, 0u};
    if (f != NULL) { /* field copies: a struct copy is a memcpy call on Cortex-M0+ */
        z.input_rejected = f->stats.input_rejected;
        z.acc_rejected = f->stats.acc_rejected;
        z.mag_rejected = f->stats.mag_rejected;
    }
    return z;
}

int om_cgo_q31_is_initialised(const om_cgo_q31 *f) { return f != NULL && (f->mode & M_INIT) != 0u; }
