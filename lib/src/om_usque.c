/* om_usque.c - USQUE, the UnScented QUaternion Estimator.
 *
 * Crassidis, J. L. & Markley, F. L. (2003), "Unscented filtering for spacecraft attitude
 * estimation", J. Guidance, Control, and Dynamics 26(4), 536-542 ("C&M" below).
 *
 * Convention map. C&M write q = [rho; q4], attitude matrix earth-to-body, error quaternion
 * on the left (q = dq (x) q_hat with their product). In this library q is Hamilton,
 * scalar first, sensor-to-earth; the same body-frame error is q_true = q_hat (x) dq with the
 * Hamilton product, and the body rate multiplies on the right, q(t+dt) = q (x) e(omega dt).
 * Everything below is C&M's algorithm restated in that convention.
 *
 * Error state x = [dp; beta] (n = 6): dp the GRPs of dq (C&M Sec. III, the GRP pair
 *   dp = f rho / (a + q4)  and its inverse
 *   q4 = (-a |dp|^2 + f sqrt(f^2 + (1 - a^2) |dp|^2)) / (f^2 + |dp|^2),  rho = (a + q4) dp / f),
 * beta the gyro bias. With f = 2(a + 1), dp equals the rotation vector to first order, so the
 * covariance is in rad^2.
 */
#include "openmotion/om_usque.h"

#include "openmotion/om_math.h"

#include <stddef.h>

#define N OM_USQUE_N
#define NS OM_USQUE_NSIG

/* covariance floors/ceilings: keep P representable in float without changing what it
 * says where it is healthy (attitude sigma 1e-5 rad .. 2 rad, bias 1e-7 .. 1 rad/s) */
#define P_ATT_MIN OM_R(1e-10)
#define P_ATT_MAX OM_R(4.0)
#define P_BIAS_MIN OM_R(1e-14)
#define P_BIAS_MAX OM_R(1.0)
static const om_real P_LIM[2][2] = {{P_ATT_MIN, P_ATT_MAX}, {P_BIAS_MIN, P_BIAS_MAX}};

/* ROLLED before a short loop: size builds (GCC) keep it a loop instead of unrolling it */
#if defined(__OPTIMIZE_SIZE__) && defined(__GNUC__) && !defined(__clang__) && __GNUC__ >= 8
#define ROLLED _Pragma("GCC unroll 1")
#else
#define ROLLED
#endif

/* f->flags |= b: one out-of-line copy in size builds (flags sits beyond the short offsets) */
static OM_SIZE_NOINLINE void flag(om_usque *f, uint32_t b) { f->flags |= b; }

/* Ranges of the real-valued configuration members (a table: one loop instead of nineteen
 * tests). Every lower bound is 0; OPEN: 0 excluded. The upper bounds are a short table of
 * their own; BIG stands for "no upper bound" and rejects infinities. Every comparison is
 * false for NaN, so NaN is rejected too. */
#define BIG OM_R(1e30)
static const om_real CFG_HI[] = {BIG, OM_R(1000.0), OM_R(1.0), OM_R(100.0), OM_R(2.0), OM_R(10.0)};
enum { H_BIG, H_1000, H_1, H_100, H_2, H_10, OPEN = 8 };
#define RNG(m, code) {(unsigned char)offsetof(om_usque_config, m), code}
static const unsigned char CFG_RANGES[][2] = {
    RNG(sigma_v_rad_s, H_BIG | OPEN), RNG(sigma_u_rad_s2, H_BIG | OPEN),
    RNG(sigma_rel_sqrt_s, H_BIG), RNG(acc_tau_s, H_1000),
    RNG(nis_acc, H_BIG | OPEN), RNG(nis_mag, H_BIG | OPEN),
    RNG(grp_a, H_1), RNG(grp_f, H_BIG),
    /* lambda < 0 gives a negative centre weight and can make P^- indefinite */
    RNG(lambda, H_100),
    RNG(p0_att_rad, H_2 | OPEN), RNG(p0_bias_rad_s, H_1 | OPEN),
    RNG(max_dt_s, H_10 | OPEN), RNG(mag_holdoff_s, H_BIG),
    RNG(field_relearn_s, H_BIG), RNG(rest_gyro_rad_s, H_BIG),
    RNG(rest_acc_m_s2, H_BIG | OPEN), RNG(rest_time_s, H_BIG | OPEN),
    RNG(recover_s, H_BIG | OPEN), RNG(recover_att_rad, H_2 | OPEN),
    RNG(mag_doubt_tau_s, H_BIG),
};

static int config_ok(const om_usque_config *c)
{
    unsigned i;
    if (c->frame != OM_FRAME_NED && c->frame != OM_FRAME_ENU) return 0;
    if (c->use_mag != 0 && c->use_mag != 1) return 0;
    if (om_attobs_config_check(&c->obs) != OM_OK) return 0;
    for (i = 0; i < sizeof CFG_RANGES / sizeof CFG_RANGES[0]; i++) {
        unsigned code = CFG_RANGES[i][1];
        om_real v = *(const om_real *)(const void *)((const char *)c + CFG_RANGES[i][0]);
        if (!((code & OPEN) ? v > OM_R(0.0) : v >= OM_R(0.0)) || !(v <= CFG_HI[code & 7u])) return 0;
    }
    return 1;
}

/* rows and columns 0..n-1 of P zeroed, their diagonal set to the initial variance (p0 != 0:
 * set_p0) or kept within the floors/ceilings (p0 == 0; NaN gives the floor) */
static void isolate(om_usque *f, int n, int p0)
{
    int i, j;
    for (i = 0; i < n; i++) {
        om_real s = i < 3 ? f->cfg.p0_att_rad : f->cfg.p0_bias_rad_s, d = f->P[i][i];
        if (p0) {
            d = s * s;
        } else {
            if (!(d >= P_LIM[i >= 3][0])) d = P_LIM[i >= 3][0];
            if (d > P_LIM[i >= 3][1]) d = P_LIM[i >= 3][1];
        }
        /* (row and column i hold the diagonal only at [i][i]: later ones are still intact) */
        for (j = 0; j < N; j++) f->P[i][j] = f->P[j][i] = OM_R(0.0);
        f->P[i][i] = d;
    }
}

/* the first n rows/columns of P back to their initial (diagonal) value */
#define set_p0(f, n) isolate((f), (n), 1)

void om_usque_reset(om_usque *f)
{
    if (!f) return;
    /* everything after the configuration is state or scratch whose reset value is zero
     * (0.0 is all-zero bits in IEEE 754; the learned field too, om_attobs_field_reset), except
     * the quaternion and P */
    om_memset(&f->q, 0, sizeof *f - offsetof(om_usque, q));
    f->q = om_quat_identity();
    set_p0(f, N);
}

om_status om_usque_init(om_usque *f, const om_usque_config *cfg)
{
    if (!f || !cfg) return OM_E_ARG;
    if (!config_ok(cfg)) return OM_E_ARG;
    f->cfg = *cfg;
    f->f_grp = cfg->grp_f > OM_R(0.0) ? cfg->grp_f : OM_R(2.0) * (cfg->grp_a + OM_R(1.0));
    om_usque_reset(f);
    return OM_OK;
}

om_status om_usque_set_quat(om_usque *f, om_quat q)
{
    om_real n2 = om_quat_dot(q, q); /* NaN, infinite (or overflowing) components make it non-finite */
    if (!f || !(n2 > OM_R(1e-12)) || !om_isfinite(n2)) return OM_E_ARG;
    f->q = om_quat_normalize(om_quat_to_ned(q, f->cfg.frame));
    set_p0(f, 3); /* attitude block back to its initial value, its correlations dropped; bias kept */
    f->inited = 1;
    f->head_ok = 1u; /* the caller's heading: kept */
    om_attobs_field_reset(&f->field); /* the dip is re-learned in the new attitude */
    return OM_OK;
}

om_status om_usque_set_covariance(om_usque *f, const om_real p[N * N])
{
    int i, j;
    if (!f || !p) return OM_E_ARG;
    for (i = 0; i < N; i++) {
        for (j = 0; j < N; j++) {
            om_real v = p[i * N + j];
            if (!om_isfinite(v) || v != p[j * N + i] || (i == j && !(v > OM_R(0.0)))) return OM_E_ARG;
        }
    }
    om_memcpy(f->P, p, sizeof f->P);
    return OM_OK;
}

void om_usque_get_covariance(const om_usque *f, om_real p[N * N])
{
    if (f && p) om_memcpy(p, f->P, sizeof f->P);
}

om_quat om_usque_get_quat(const om_usque *f)
{
    if (!f) return om_quat_identity();
    return om_quat_from_ned(f->q, f->cfg.frame);
}

om_vec3 om_usque_get_bias(const om_usque *f)
{
    if (!f) return om_v3(OM_R(0.0), OM_R(0.0), OM_R(0.0));
    return om_v3(f->bias[0], f->bias[1], f->bias[2]);
}

uint32_t om_usque_get_flags(const om_usque *f) { return f ? f->flags : 0u; }

void om_usque_get_stats(const om_usque *f, om_usque_stats *st)
{
    if (f && st) *st = f->stats;
}

/* ---- numerics ------------------------------------------------------------- */

/* GRP -> error quaternion (C&M Sec. III, inverse GRP map) */
static om_quat grp_to_quat(const om_real *p, int stride, om_real a, om_real fg)
{
    om_real p0 = p[0], p1 = p[stride], p2 = p[2 * stride];
    om_real s = p0 * p0 + p1 * p1 + p2 * p2;
    om_real c = OM_R(1.0) - a * a;
    om_real ff = fg * fg;
    om_real root = c > OM_R(0.0) ? om_sqrt(ff + c * s) : fg;
    om_real q4 = (-a * s + fg * root) / (ff + s);
    om_real k = (a + q4) / fg;
    return om_q(q4, k * p0, k * p1, k * p2);
}

/* the propagated attitude corrected by the current error-state mean, q_0+ (x) dq(dp+) */
static om_quat fold(const om_usque *f) { return om_quat_mul(f->qp, grp_to_quat(f->xp, 1, f->cfg.grp_a, f->f_grp)); }

/* error quaternion -> GRP, dp = f rho / (a + q4) (C&M Sec. III). The denominator vanishes only
 * for a full-turn error with a = 1, far outside any sigma-point spread; it is bounded so the
 * result stays finite regardless. */
static void quat_to_grp(om_quat dq, om_real a, om_real fg, om_real p[3])
{
    om_real den = a + dq.w;
    om_real k;
    if (den < OM_R(1e-6)) den = OM_R(1e-6);
    k = fg / den;
    p[0] = k * dq.x;
    p[1] = k * dq.y;
    p[2] = k * dq.z;
}

/* Quaternion of the rotation vector w dt (exact exponential map, C&M's Omega(omega)
 * discrete propagation). Below 0.1 rad half angle a series to h^6 is used: its truncation
 * error h^8/8! < 3e-13 is below double rounding of the result. */
static om_quat exp_rot(om_vec3 w, om_real dt)
{
    om_vec3 v = om_v3_scale(w, dt);
    om_real t2 = om_v3_dot(v, v);
    om_real h2 = OM_R(0.25) * t2;
    om_real c, k;
    if (h2 < OM_R(0.01)) {
#if defined(__OPTIMIZE_SIZE__) && !(defined(OM_REAL_DOUBLE) && OM_REAL_DOUBLE)
        /* float size builds: to h^4; the h^6 terms (< 1.4e-9 relative) are 1/40 of float's
         * rounding */
        c = OM_R(1.0) - h2 * (OM_R(0.5) - h2 * (OM_R(1.0) / OM_R(24.0)));
        k = OM_R(0.5) * (OM_R(1.0) - h2 * (OM_R(1.0) / OM_R(6.0) - h2 * (OM_R(1.0) / OM_R(120.0))));
#else
        c = OM_R(1.0) - h2 * (OM_R(0.5) - h2 * (OM_R(1.0) / OM_R(24.0) - h2 * (OM_R(1.0) / OM_R(720.0))));
        k = OM_R(0.5) * (OM_R(1.0) - h2 * (OM_R(1.0) / OM_R(6.0) - h2 * (OM_R(1.0) / OM_R(120.0) -
                                                                          h2 * (OM_R(1.0) / OM_R(5040.0)))));
#endif
    } else {
        om_real t = om_sqrt(t2);
        om_real h = OM_R(0.5) * t;
        c = om_cos(h);
        k = om_sin(h) / t;
    }
    return om_q(c, k * v.x, k * v.y, k * v.z);
}

/* In-place lower Cholesky of the leading n x n block of a (row stride N): a = L L^T, L in the
 * lower triangle (upper left untouched). 0 if a is not numerically positive definite. */
static int chol(om_real a[][N], int n)
{
    int i, j, k;
    for (j = 0; j < n; j++) {
        om_real d = a[j][j];
        for (k = 0; k < j; k++) d -= a[j][k] * a[j][k];
        if (!(d > OM_R(0.0)) || !om_isfinite(d)) return 0;
        d = om_sqrt(d);
        a[j][j] = d;
        for (i = j + 1; i < n; i++) {
            om_real s = a[i][j];
            for (k = 0; k < j; k++) s -= a[i][k] * a[j][k];
            a[i][j] = s / d;
        }
    }
    return 1;
}

/* One linear scalar update on the error state (x+ = f->xp, P+ = f->Pm): z = h . x + v, var r,
 * innovation y relative to x+. vert != 0: the attitude and the bias parts of the gain are
 * projected on the attitude part of h (the heading-only magnetometer, h = earth down in the
 * sensor frame, om_attobs_project_vertical). For any gain the general (Joseph) form
 *   P+ = P - K b^T - b K^T + s K K^T,  b = P H^T, s = H P H^T + r
 * keeps P consistent; it is P - K b^T for the optimal gain. 0 if s < r or not finite (P is
 * no longer PSD along H): nothing changed. */
/* b = Pm h (b may be NULL: not wanted); returns h^T Pm h */
static OM_SIZE_NOINLINE om_real pm_h(om_real (*restrict pm)[N], const om_real h[N], om_real *b)
{
    om_real sv = OM_R(0.0), t[N];
    int i, j;
    if (!b) b = t;
    for (i = 0; i < N; i++) {
        b[i] = OM_R(0.0);
        for (j = 0; j < N; j++) b[i] += pm[i][j] * h[j];
    }
    for (i = 0; i < N; i++) sv += b[i] * h[i];
    return sv;
}

static int scalar_update(om_usque *f, const om_real h[N], om_real r, om_real y, int vert)
{
    om_real(*restrict pm)[N] = f->Pm;
    om_real *restrict xp = f->xp;
    om_real b[N], kg[N], sv = pm_h(pm, h, b);
    int i, j;
    sv += r;
    if (!(sv >= r) || !om_isfinite(sv)) return 0;
    for (i = 0; i < N; i++) kg[i] = b[i] / sv;
    if (vert) {
        for (i = 0; i < N; i += 3) {
            om_real p = kg[i] * h[0] + kg[i + 1] * h[1] + kg[i + 2] * h[2];
            ROLLED for (j = 0; j < 3; j++) kg[i + j] = p * h[j];
        }
    }
    for (i = 0; i < N; i++) {
        for (j = 0; j <= i; j++)
            pm[i][j] = pm[j][i] = pm[i][j] + sv * kg[i] * kg[j] - kg[i] * b[j] - b[i] * kg[j];
        xp[i] += kg[i] * y;
    }
    return 1;
}

/* Aborted step: nothing was committed, so quaternion, bias, covariance and timing are as
 * before the call. A second failure in a row means P itself is bad: keep its diagonal. */
static om_status numeric_abort(om_usque *f)
{
    f->stats.numeric_fail++;
    flag(f, OM_USQUE_NUMERIC);
    if (f->fail_prev) {
        isolate(f, N, 0); /* (an infinite variance: the ceiling) */
        f->stats.cov_resets++;
        f->fail_prev = 0;
    } else {
        f->fail_prev = 1;
    }
    return OM_E_NUMERIC;
}

/* every component finite. Size builds: one comparison, a - a being 0 for a finite a and NaN
 * otherwise, so the sum is 0 exactly when all three are finite (no overflow: 0 + 0 + 0) */
static int v3_finite(om_vec3 v)
{
#ifdef __OPTIMIZE_SIZE__
    return (v.x - v.x) + (v.y - v.y) + (v.z - v.z) == OM_R(0.0);
#else
    return om_v3_isfinite(v);
#endif
}
static int vec_ok(om_vec3 v) { return v3_finite(v) && om_v3_dot(v, v) > OM_R(1e-12); }

/* check a valid magnetometer reading at attitude q against the learned field (om_attobs gates)
 * and learn from it. The first field is only learned once the tilt is known well enough for
 * its dip to mean something (tilt sigma below a third of the dip gate): a dip learned with a
 * wrong tilt would gate out every later reading. A young field learned again
 * (om_attobs_field_learn: its dip contradicted by every reading, the signature of a start in
 * motion) marks the heading, taken with the same wrong vertical, for re-alignment
 * (head_ok = 0, mag_stage). */
static uint32_t mag_check_learn(om_usque *f, om_quat q, om_vec3 mag, om_real dt_mag, om_real tilt_var,
                                om_attobs_vec *mv)
{
    om_real dip = OM_R(0.0), g3 = f->cfg.obs.mag_dip_gate_rad / OM_R(3.0);
    uint32_t fl = om_attobs_mag(&f->cfg.obs, &f->field, mag, om_attobs_up(q), mv, &dip);
    if ((om_attobs_field_valid(&f->field) || tilt_var < g3 * g3) &&
        om_attobs_field_learn(&f->field, &f->cfg.obs, fl, mv->norm, dip,
                              fl != 0u && f->rest_s >= f->cfg.rest_time_s ? OM_R(0.0) : dt_mag, /* as om_mekf */
                              f->cfg.field_relearn_s) != 0u) {
        fl = 0u; /* this reading is the field now */
        f->head_ok = 0u;
    }
    return fl;
}

/* The update is split in stages that are kept out of line (GCC/Clang: noinline): the worst
 * stack of om_usque_update is then the deepest single stage, not the sum of all their locals
 * (issue 7 goal: <= 512 B on Cortex-M4F). Portable C needs no inlining control, so elsewhere
 * the macro is empty. */
#if defined(__GNUC__)
#define NOINLINE __attribute__((noinline))
#else
#define NOINLINE
#endif

/* First sample with a valid acc (+ mag): attitude from om_quat_from_acc_mag, P0. */
static NOINLINE om_status start(om_usque *f, const om_imu_sample *s, int have_acc, int have_mag, om_status ret)
{
    om_quat q0;
    om_attobs_vec mv;
    if (!f->inited) {
        /* 9D without a magnetometer reading (one that starts late, or is withheld until an
         * on-board calibration commits): tilt from gravity now, the heading that of the
         * sensor x axis, head_ok = 2, until the first field restarts the filter from it
         * (om_usque_update) */
        if (!have_acc) return OM_E_NODATA;
        if (om_quat_from_acc_mag(s->acc_m_s2, have_mag ? &s->mag_ut : (const om_vec3 *)0, &q0) < 0) return OM_E_NODATA;
        f->q = om_quat_normalize(q0);
        set_p0(f, N);
        /* the bias: zero after init or reset, or the one learned before a restart (above) */
        f->acc_lp = s->acc_m_s2;
        f->lp_age_s = OM_R(0.0);
        f->have_lp = 1;
        f->head_ok = (uint8_t)(2 - have_mag); /* om_quat_from_acc_mag's heading, or none yet (2) */
        f->inited = 1;
        flag(f, OM_USQUE_INIT);
    } /* else: the first sample after set_quat only starts the clock */
    if (have_mag) (void)mag_check_learn(f, f->q, s->mag_ut, OM_R(0.0), f->P[0][0], &mv);
    f->have_t = 1;
    f->t_prev = s->t_us;
    if (s->has & OM_HAS_GYRO) f->last_gyro = s->gyro_rad_s;
    return ret;
}

/* R(q)^T v: one out-of-line copy in size builds */
static OM_SIZE_NOINLINE om_vec3 rot_inv(om_quat q, om_vec3 v) { return om_quat_rotate_inv(q, v); }

/* ---- sigma points and propagation (C&M Sec. II-III) -----------------------------------
 * Q for this dt: the attitude error obeys d(dth)/dt = -[w x] dth - dbeta - eta_v,
 * d(dbeta)/dt = eta_u, whose covariance over dt (the [w x] coupling neglected, |w dt| << 1;
 * Farrenkopf's closed form) is
 *   Q = [ (sv^2 dt + su^2 dt^3 / 3) I   -(su^2 dt^2 / 2) I ;  -(su^2 dt^2 / 2) I   su^2 dt I ].
 * C&M's Q-bar (their Sec. III) is half of that integral (a trapezoidal split, dt/2): it is
 * added once before the sigma points are drawn and once after their propagation, so the step
 * adds Q in total. qa, qab, qb below are that half.
 * Sigma points chi = x_hat +- columns of chol((n + lambda)(P + Q-bar)). Sigma point i:
 * q_i = q_hat (x) dq_i, q_i+ = q_i (x) e(omega - beta_i), dq_i+ = (q_0+)^-1 (x) q_i+
 * = e_0^-1 (x) dq_i (x) e_i (q_hat cancels exactly). Structure used: the +-column pair shares
 * |dp|, so one GRP inverse serves both (the vector part changes sign); the Cholesky factor is
 * lower triangular, so the three bias columns have dp = 0, dq_i = 1 exactly. Fills xp (the
 * predicted mean x-), Pm, chi (deviations from x-), dq, qp = q_0+, e0. 0 if the factorisation
 * fails. */
static NOINLINE int predict(om_usque *f, om_vec3 gyro, om_real dt)
{
    const om_usque_config *c = &f->cfg;
    om_real(*restrict L)[N] = f->L;
    om_real(*restrict chi)[3] = f->chi;
    om_real(*restrict Pm)[N] = f->Pm;
    om_real *restrict xm = f->xp;
    om_real qa, qab, qb, sc, w0, wi, a = c->grp_a, fg = f->f_grp;
    om_quat e0c;
    int i, j, k, col;
    {
        /* a MEMS gyro's scale and misalignment errors add noise proportional to the rate */
        om_real w2 = om_v3_dot(gyro, gyro);
        om_real sv2 = c->sigma_v_rad_s * c->sigma_v_rad_s + c->sigma_rel_sqrt_s * c->sigma_rel_sqrt_s * w2;
        om_real su2 = c->sigma_u_rad_s2 * c->sigma_u_rad_s2;
        qa = OM_R(0.5) * (sv2 * dt + su2 * dt * dt * dt / OM_R(3.0));
        qab = -OM_R(0.25) * su2 * dt * dt;
        qb = OM_R(0.5) * su2 * dt;
    }
    sc = c->lambda + (om_real)N;
    for (i = 0; i < N; i++)
        for (j = 0; j <= i; j++) L[i][j] = sc * f->P[i][j];
    for (i = 0; i < 3; i++) {
        L[i][i] += sc * qa;
        L[i + 3][i + 3] += sc * qb;
        L[i + 3][i] += sc * qab;
    }
    if (!chol(L, N)) return 0;

    f->e0 = exp_rot(om_v3(gyro.x - f->bias[0], gyro.y - f->bias[1], gyro.z - f->bias[2]), dt);
    e0c = om_quat_conj(f->e0);
    f->qp = om_quat_normalize(om_quat_mul(f->q, f->e0));
    chi[0][0] = chi[0][1] = chi[0][2] = OM_R(0.0);
    f->dq[0] = om_quat_identity();
    /* L's strict upper triangle is zero (reset clears it, nothing writes it) */
    for (col = 0; col < N; col++) {
        om_quat dqc = om_quat_identity(); /* bias columns: dp = 0, dq = 1 */
        int sg;
        if (col < 3) dqc = grp_to_quat(L[0] + col, N, a, fg); /* dp = L[0..2][col] */
        for (sg = 0; sg < 2; sg++) {
            om_real *x = chi[1 + col + sg * N], b[3];
            om_quat d;
            for (i = 0; i < 3; i++) b[i] = f->bias[i] + (sg ? -L[i + 3][col] : L[i + 3][col]);
            /* q_hat cancels: dq_i+ = e_0^-1 (x) dq_i (x) e_i */
            d = exp_rot(om_v3(gyro.x - b[0], gyro.y - b[1], gyro.z - b[2]), dt);
#ifdef __OPTIMIZE_SIZE__ /* dqc = 1 exactly for the bias columns: the product is d exactly */
            d = om_quat_mul(dqc, d);
#else
            if (col < 3) d = om_quat_mul(dqc, d);
#endif
            d = om_quat_mul(e0c, d);
            f->dq[1 + col + sg * N] = d;
            quat_to_grp(d, a, fg, x);
            dqc.x = -dqc.x; /* the - sigma point: dp -> -dp, same |dp| */
            dqc.y = -dqc.y;
            dqc.z = -dqc.z;
        }
    }

    /* predicted mean and covariance (+ Q-bar), weights lambda/(n+lambda), 1/(2(n+lambda)).
     * The bias is not changed by the propagation, so its part of the sigma points is still
     * b +- (column of L): its mean is b and its deviations are +-L exactly, which gives
     *   P_bb- = sum 2 wi L_b L_b^T = (P + Q-bar)_bb  (2 wi (n + lambda) = 1),
     *   P_ab- = sum_col wi (d_a(+col) - d_a(-col)) L_b,col^T,
     * and only the attitude part needs all 13 points (chi keeps only that part). */
    w0 = c->lambda / sc;
    wi = OM_R(0.5) / sc;
    for (i = 0; i < 3; i++) {
        om_real acc_s = OM_R(0.0);
        for (j = 1; j < NS; j++) acc_s += chi[j][i];
        xm[i] = w0 * chi[0][i] + wi * acc_s;
        xm[i + 3] = f->bias[i];
    }
#ifdef __OPTIMIZE_SIZE__ /* the same, the long loop inside (not unrolled) */
    for (i = 0; i < 3; i++)
        for (j = 0; j < NS; j++) chi[j][i] -= xm[i]; /* deviations from here on */
#else
    for (j = 0; j < NS; j++)
        for (i = 0; i < 3; i++) chi[j][i] -= xm[i]; /* deviations from here on */
#endif
    /* each entry + its Q-bar term (qa, qab, qb on the block diagonals), both triangles */
    for (i = 0; i < N; i++) {
        for (k = 0; k <= i; k++) {
            om_real acc_s = OM_R(0.0), v;
            if (i < 3) {
                for (j = 1; j < NS; j++) acc_s += chi[j][i] * chi[j][k];
                v = w0 * chi[0][i] * chi[0][k] + wi * acc_s + (i == k ? qa : OM_R(0.0));
            } else if (k < 3) {
                for (col = 0; col <= i; col++) acc_s += L[i][col] * (chi[1 + col][k] - chi[1 + col + N][k]);
                v = wi * acc_s + (i == k + 3 ? qab : OM_R(0.0));
            } else {
                om_real qd = i == k ? qb : OM_R(0.0);
                v = f->P[i][k] + qd + qd;
            }
            Pm[i][k] = Pm[k][i] = v;
        }
    }
    return 1;
}

/* ---- accelerometer: low-pass in the sensor frame, the state rotated with the gyro increment
 * of sigma point 0 (l <- R(e0)^T l): gravity, fixed in inertial space, passes unchanged, linear
 * acceleration (zero mean over any back-and-forth motion) averages out (VQF's idea, Laidig &
 * Seel 2023; same model as om_mekf). ~2 tau/dt successive outputs share one noise sample, so
 * the per-sample variance is scaled by that count. Then the unscented gravity update with the
 * two informative components of u = l/|l| against R_i^T (0,0,-1) = dq_i^* ub dq_i of every
 * sigma point (om_attobs.h). Returns the om_attobs flags of the reading (0: used), -1 on a
 * numeric failure. */
static NOINLINE long acc_stage(om_usque *f, const om_imu_sample *s, int have_acc, om_real dt)
{
    const om_usque_config *c = &f->cfg;
    const om_real(*restrict chi)[3] = (const om_real(*)[3])f->chi;
    om_real(*restrict Pm)[N] = f->Pm;
    om_real(*restrict K)[OM_USQUE_MMAX] = f->K;
    om_real(*restrict gam)[OM_USQUE_MMAX] = f->gam;
    om_real *restrict xp = f->xp;
    om_real px[N][2], y[2] = {OM_R(0.0), OM_R(0.0)}, sv[2][2] = {{OM_R(0.0)}}, si[2][2], nu[2], det;
    om_real sc = c->lambda + (om_real)N, w0 = c->lambda / sc, wi = OM_R(0.5) / sc;
    om_vec3 lp, ub, e[2];
    om_attobs_vec av;
    uint32_t afl;
    int i, j, m, n;
#ifdef __OPTIMIZE_SIZE__
    om_real dx[N];
#endif

    f->acc_lp = rot_inv(f->e0, f->acc_lp);
    /* multi-rate: a reading stands for the time since the last usable one (its low-pass gain
     * and noise density: the same per second at any accelerometer rate), dt at the full rate;
     * a missing or invalid reading lets it run on */
    f->acc_gap_s += dt;
    if (!have_acc) return 0;
    dt = f->acc_gap_s;
    f->acc_gap_s = OM_R(0.0);
    {
        /* a running mean until it is acc_tau_s old, then the first-order low-pass */
        om_real al = OM_R(1.0);
        if (f->have_lp) {
            al = om_attobs_lp_gain(&f->lp_age_s, dt, c->acc_tau_s);
        } else {
            f->lp_age_s = OM_R(0.0); /* 0: the low-pass holds one reading */
        }
        lp = om_v3_add(f->acc_lp, om_v3_scale(om_v3_sub(s->acc_m_s2, f->acc_lp), al));
    }
    /* an invalid low-pass (overflowed) restarts from this reading. Size builds: the same as
     * a loop, which runs at most twice (the reading itself is valid: have_acc) */
#ifdef __OPTIMIZE_SIZE__
    while ((afl = om_attobs_acc(&c->obs, lp, &av)) & OM_ATTOBS_INVALID) lp = s->acc_m_s2;
#else
    afl = om_attobs_acc(&c->obs, lp, &av);
    if (afl & OM_ATTOBS_INVALID) {
        lp = s->acc_m_s2;
        afl = om_attobs_acc(&c->obs, lp, &av);
    }
#endif
    f->acc_lp = lp;
    f->have_lp = 1;
    if (c->acc_tau_s > OM_R(0.0)) {
        om_real nc = OM_R(2.0) * c->acc_tau_s / dt;
        av.var *= nc > OM_R(1.0) ? nc : OM_R(1.0);
    }
    if (afl) {
        flag(f, OM_USQUE_GATE_ACC);
        return (long)afl;
    }

    /* the two components of the predicted up along e1, e2 (m = 0, 1) */
    ub = om_attobs_up(f->qp); /* predicted up of sigma point 0 (sensor frame) */
    om_attobs_acc_basis(ub, &e[0], &e[1]);
    for (j = 0; j < NS; j++) {
        om_vec3 gv = rot_inv(f->dq[j], ub);
        om_real w = j == 0 ? w0 : wi;
        for (m = 0; m < 2; m++) {
            gam[j][m] = om_v3_dot(e[m], gv);
            y[m] += w * gam[j][m];
        }
    }
    for (i = 0; i < N; i++) px[i][0] = px[i][1] = OM_R(0.0);
    for (j = 0; j < NS; j++) {
        om_real w = j == 0 ? w0 : wi, g[2];
        for (m = 0; m < 2; m++) g[m] = gam[j][m] - y[m];
        for (m = 0; m < 2; m++)
            for (n = 0; n <= m; n++) sv[m][n] += w * g[n] * g[m];
        for (m = 0; m < 2; m++) g[m] *= w;
        for (i = 0; i < 3; i++)
            for (m = 0; m < 2; m++) px[i][m] += chi[j][i] * g[m];
    }
    /* bias rows: deviations +-L (see predict), so P_by = wi sum_col L_b,col (g(+col) - g(-col)) */
    for (i = 3; i < N; i++) {
        for (j = 0; j <= i; j++) {
            om_real l = wi * f->L[i][j];
            for (m = 0; m < 2; m++) px[i][m] += l * (gam[1 + j][m] - gam[1 + j + N][m]);
        }
    }
    for (m = 0; m < 2; m++) {
        sv[m][m] += av.var;
        nu[m] = om_v3_dot(e[m], av.u) - y[m];
    }
    afl = om_attobs_nis_gate(om_attobs_nis2(nu[0], nu[1], sv[0][0], sv[1][0], sv[1][1]), c->nis_acc);
    if (afl) {
        flag(f, OM_USQUE_GATE_ACC_NIS);
        f->acc_nis_s += dt;
        return (long)afl;
    }
    /* K = Pxy Pvv^-1 (closed-form 2x2 inverse), x+ = x- + K nu,
     * P+ = P- - K Pvv K^T = P- - K Pxy^T (C&M's update, optimal gain) */
    det = sv[0][0] * sv[1][1] - sv[1][0] * sv[1][0];
    if (!(det > OM_R(0.0)) || !om_isfinite(det)) return -1;
    si[0][0] = sv[1][1] / det;
    si[0][1] = si[1][0] = -sv[1][0] / det;
    si[1][1] = sv[0][0] / det;
    for (i = 0; i < N; i++) {
        for (m = 0; m < 2; m++) K[i][m] = px[i][0] * si[0][m] + px[i][1] * si[1][m];
#ifdef __OPTIMIZE_SIZE__ /* the correction kept for the low-pass below (same values) */
        dx[i] = K[i][0] * nu[0] + K[i][1] * nu[1];
        xp[i] += dx[i];
#else
        xp[i] += K[i][0] * nu[0] + K[i][1] * nu[1];
#endif
    }
    /* half of this (non-gross) attitude correction carried into the accelerometer low-pass,
     * l <- l - (dp/2) x l (dp the GRP correction, = the rotation vector to first order): as
     * the MEKF (om_mekf.c fold()), a low-pass turned with the gyro only lags its drift */
#ifdef __OPTIMIZE_SIZE__
    ub = om_v3(dx[0], dx[1], dx[2]);
#else
    ub = om_v3(K[0][0] * nu[0] + K[0][1] * nu[1], K[1][0] * nu[0] + K[1][1] * nu[1], K[2][0] * nu[0] + K[2][1] * nu[1]);
#endif
    if (om_v3_dot(ub, ub) <= OM_R(1e-4)) {
        f->acc_lp = om_v3_sub(f->acc_lp, om_v3_cross(om_v3_scale(ub, OM_R(0.5)), f->acc_lp));
    }
    for (i = 0; i < N; i++) {
        for (j = 0; j <= i; j++) {
            om_real t = Pm[i][j];
            for (m = 0; m < 2; m++) t -= K[i][m] * px[j][m];
            Pm[i][j] = Pm[j][i] = t;
        }
    }
    f->acc_nis_s = OM_R(0.0);
    flag(f, OM_USQUE_ACC_USED);
    return 0;
}

/* h = [earth down in the sensor frame; 0]: the heading observation's H (and the vertical) */
static OM_SIZE_NOINLINE void earth_down(om_quat q, om_real h[N])
{
    om_vec3 u = om_attobs_up(q);
    h[0] = -u.x;
    h[1] = -u.y;
    h[2] = -u.z;
    h[3] = h[4] = h[5] = OM_R(0.0);
}

/* the attitude block of m += e h h^T (variance e added about the axis h) */
static OM_SIZE_NOINLINE void widen(om_real (*m)[N], const om_real h[N], om_real e)
{
    int i, j;
    for (i = 0; i < 3; i++)
        for (j = 0; j < 3; j++) m[i][j] += e * h[i] * h[j];
}

/* ---- magnetometer, after the gravity update (sequential, as the MEKF): the field gates and
 * the levelled heading use the tilt the accelerometer has just corrected, q1 = q0+ (x) dq(dp+),
 * and the tilt variance left after that update. Returns the om_attobs flags (0 with *used set
 * when applied), -1 on a numeric failure. */
static NOINLINE long mag_stage(om_usque *f, om_vec3 mag, int *used)
{
    const om_usque_config *c = &f->cfg;
    om_quat q1 = om_quat_normalize(fold(f));
    om_real h[N], tv, ph = OM_R(0.0), dtm = f->mag_dt_s; /* reset below, before the heading */
    om_attobs_vec mv;
    om_attobs_heading hd;
    uint32_t mfl;
    int realign;
#ifndef __OPTIMIZE_SIZE__
    int i, j;
#endif
    earth_down(q1, h);
#ifdef __OPTIMIZE_SIZE__ /* the same sum, over the attitude block (h is zero on the bias) */
    ph = pm_h(f->Pm, h, NULL);
#else
    for (i = 0; i < 3; i++) {
        om_real t = OM_R(0.0);
        for (j = 0; j < 3; j++) t += f->Pm[i][j] * h[j];
        ph += h[i] * t;
    }
#endif
    /* tilt variance: attitude variance off the vertical axis, averaged per axis */
    tv = OM_R(0.5) * (f->Pm[0][0] + f->Pm[1][1] + f->Pm[2][2] - ph);
    if (tv < OM_R(0.0)) tv = OM_R(0.0);
    mfl = mag_check_learn(f, q1, mag, dtm, tv, &mv);
    {
        /* the doubt (om_mekf.c): an EMA over mag_doubt_tau_s of 0.999 for a gated reading,
         * 0 for a passed one; tau 0: a = 1, 0 for every reading used (off). (dtm > 0: the
         * gain of the first-order low-pass, as om_mekf's to O(dt^2)) */
        om_real a = dtm / (c->mag_doubt_tau_s + dtm);
        f->mag_doubt -= a * f->mag_doubt;
        if (mfl) f->mag_doubt += a * OM_R(0.999);
    }
    if (mfl & (OM_ATTOBS_MAG_NORM | OM_ATTOBS_MAG_DIP)) {
        f->mag_clean_s = OM_R(0.0);
    } else {
        f->mag_clean_s += dtm;
    }
    f->mag_dt_s = OM_R(0.0);
    if (mfl || f->mag_clean_s < c->mag_holdoff_s) { /* gated, or the disturbance hold-off */
        flag(f, OM_USQUE_GATE_MAG);
        return (long)mfl;
    }
    /* the reading's noise for its interval (a density, om_attobs_mag_var_scale); none for a
     * re-alignment (below) */
    realign = !f->head_ok && om_attobs_field_valid(&f->field);
    if (om_attobs_mag_heading(&c->obs, q1, mag, tv,
                              realign ? OM_R(0.0) : om_attobs_mag_var_scale(&c->obs, dtm, c->max_dt_s) / (OM_R(1.0) - f->mag_doubt),
                              &hd) != OM_OK) {
        flag(f, OM_USQUE_MAG_DEGEN);
        return (long)OM_ATTOBS_DEGEN;
    }
    /* the heading is linear in the error state to first order, y = d . (dp - dp+)
     * (om_attobs.h): its unscented transform is the linear update up to O(|dp|^3), so the
     * exact linear Kalman update is used on (x+, P+), gain kept on the vertical */
#ifdef __OPTIMIZE_SIZE__
    /* the 2-component test with y1 = 0 and an independent unit s11 is y^2 / s with the same
     * rejections (s not > 0 or not finite, y not finite): bit for bit the scalar test, and
     * om_attobs_nis_scalar is not linked in */
    mfl = om_attobs_nis_gate(om_attobs_nis2(hd.y_rad, OM_R(0.0), ph + hd.var_rad2, OM_R(0.0), OM_R(1.0)), c->nis_mag);
#else
    mfl = om_attobs_nis_gate(om_attobs_nis_scalar(hd.y_rad, ph + hd.var_rad2), c->nis_mag);
#endif
    if (realign) {
        /* heading re-alignment, once the field is learned again with the vertical of now
         * (a young field learned again, mag_check_learn, or a re-levelling, recover): the
         * heading made unknown (1 rad^2 more about the vertical) and then measured with only
         * the error this reading's heading has, the tilt seen through the dip (no reading
         * noise): the update takes the measured heading, and its variance is what that
         * leaves */
        widen(f->Pm, h, OM_R(1.0));
        hd.var_rad2 += OM_R(1e-6);
        mfl = 0u;
        f->head_ok = 1u;
    }
    if (mfl) {
        flag(f, OM_USQUE_GATE_MAG_NIS);
        return (long)mfl;
    }
    if (!scalar_update(f, h, hd.var_rad2, hd.y_rad, 1)) return -1;
    flag(f, OM_USQUE_MAG_USED);
    *used = 1;
    return 0;
}

/* ---- rest: the mean gyro over each 0.1 s window of a detected rest measures the bias
 * directly (zero-rate update, z = beta + noise, var sv^2 / T per axis). Linear in the state
 * with diagonal noise: three sequential scalar updates are the exact vector Kalman update on
 * (x+, P+), no sigma points (same model as om_mekf). 0 on a numeric failure. */
static NOINLINE int rest_stage(om_usque *f, const om_imu_sample *s, om_vec3 gyro, int have_acc, om_real dt)
{
    const om_usque_config *c = &f->cfg;
    om_vec3 wc = om_v3(gyro.x - f->bias[0], gyro.y - f->bias[1], gyro.z - f->bias[2]);
    om_real g[3];
    int k, still = om_v3_norm(wc) < c->rest_gyro_rad_s;
    if (have_acc) still = still && om_v3_norm(om_v3_sub(s->acc_m_s2, f->acc_lp)) < c->rest_acc_m_s2;
    if (!still) {
        f->rest_s = OM_R(0.0);
    } else {
        if ((f->rest_s += dt) < c->rest_time_s) return 1;
        f->rest_s = c->rest_time_s;
        flag(f, OM_USQUE_REST);
        g[0] = gyro.x;
        g[1] = gyro.y;
        g[2] = gyro.z;
        for (k = 0; k < 3; k++) f->rest_sum[k] += g[k] * dt;
        if ((f->rest_win_s += dt) < OM_R(0.1)) return 1;
        {
            om_real r = c->sigma_v_rad_s * c->sigma_v_rad_s / f->rest_win_s, iw = OM_R(1.0) / f->rest_win_s;
            for (k = 0; k < 3; k++) {
                om_real e[N] = {OM_R(0.0)};
                e[3 + k] = OM_R(1.0);
                if (!scalar_update(f, e, r, f->rest_sum[k] * iw - f->xp[3 + k], 0)) return 0;
            }
        }
        if (f->stats.rest_updates != 0xFFFFFFFFu) f->stats.rest_updates++;
    }
    /* a new window */
    f->rest_win_s = OM_R(0.0);
    for (k = 0; k < 3; k++) f->rest_sum[k] = OM_R(0.0);
    return 1;
}

/* ---- error reset (C&M Sec. III): fold the mean GRP into the quaternion, zero it; variance
 * floors/ceilings; commit. 0 if anything is not finite (nothing committed). */
static NOINLINE int commit(om_usque *f)
{
    om_quat qn = fold(f);
    om_real sum = qn.w + qn.x + qn.y + qn.z;
    int i, j;
    /* one test for all: a NaN or an infinity anywhere (or an overflowing sum) makes the sum
     * non-finite; Pm is exactly symmetric, so its lower triangle is all of it */
    for (i = 0; i < N; i++) {
        sum += f->xp[i];
        for (j = 0; j <= i; j++) sum += f->Pm[i][j];
    }
    if (!om_isfinite(sum)) return 0;
    for (i = 0; i < N; i++) {
        om_real lo = P_LIM[i >= 3][0], hi = P_LIM[i >= 3][1];
        om_real d = f->Pm[i][i];
        if (!(d > OM_R(0.0))) return 0;
        if (d > hi) { /* D P D congruence keeps P positive definite */
            om_real sdev = om_sqrt(hi / d);
            for (j = 0; j < N; j++) {
                f->Pm[i][j] *= sdev;
                f->Pm[j][i] *= sdev;
            }
        } else if (d < lo) {
            f->Pm[i][i] = lo;
        }
    }
    f->q = om_quat_normalize(qn);
    for (i = 0; i < 3; i++) f->bias[i] = f->xp[i + 3];
    om_memcpy(f->P, f->Pm, sizeof f->P);
    return 1;
}

/* persistent innovation rejection while the physical checks pass: the estimate, not the
 * sensor, is wrong (e.g. started upside down). Re-open the covariance it concerns. */
static NOINLINE void recover(om_usque *f)
{
    om_real r2 = f->cfg.recover_att_rad * f->cfg.recover_att_rad, v[N];
    int i, n = 0;
    if (f->acc_nis_s > f->cfg.recover_s) {
        ROLLED for (i = 0; i < 3; i++)
            if (f->P[i][i] < r2) f->P[i][i] = r2;
        f->acc_nis_s = OM_R(0.0);
        /* the field's dip was learned with the wrong tilt: learn it again once the tilt has
         * had time to converge (the field is forgotten for the next 2 recover_s) */
        f->relearn_s = OM_R(2.0) * f->cfg.recover_s;
        f->head_ok = 0u; /* and so was the heading: re-aligned with the new field */
        n++;
    }
    if (f->mag_nis_s > f->cfg.recover_s) { /* heading only: P += r^2 nb nb^T, nb = earth down */
        earth_down(f->qp, v);
        widen(f->P, v, r2);
        f->mag_nis_s = OM_R(0.0);
        n++;
    }
    if (n) {
        f->stats.recoveries += (uint32_t)n;
        flag(f, OM_USQUE_RECOVER);
    }
}

om_status om_usque_update(om_usque *f, const om_imu_sample *s)
{
    const om_usque_config *c;
    om_real dt;
    om_vec3 gyro;
    long afl = 0, mfl = 0;
    int have_acc = 0, have_mag = 0;
    om_status ret = OM_OK;

    if (!f || !s) return OM_E_ARG;
    c = &f->cfg;
    f->flags = 0;

    /* ---- input screening (contract in om_types.h / README) ---- */
    if ((s->has & OM_HAS_GYRO) && !v3_finite(s->gyro_rad_s)) goto bad_input;
    if (s->has & OM_HAS_ACC) {
        if (om_attobs_acc(&c->obs, s->acc_m_s2, (om_attobs_vec *)0) & OM_ATTOBS_INVALID) {
            flag(f, OM_USQUE_REJECT_ACC);
            om_attobs_count(&f->stats.obs, 0, OM_ATTOBS_INVALID);
            ret = OM_PARTIAL;
        } else {
            have_acc = 1;
        }
    }
    if (c->use_mag && (s->has & OM_HAS_MAG)) {
        if (vec_ok(s->mag_ut)) {
            have_mag = 1;
        } else {
            flag(f, OM_USQUE_REJECT_MAG);
            om_attobs_count(&f->stats.obs, 1, OM_ATTOBS_INVALID);
            ret = OM_PARTIAL;
        }
    }
    /* started without a field (start()): the first reading restarts the filter from it and
     * this sample's gravity, the bias learned meanwhile kept (TRIAD: the heading exactly,
     * however far off) */
    if (f->head_ok == 2u && have_mag && have_acc) f->inited = 0;
    if (!f->inited || !f->have_t) return start(f, s, have_acc, have_mag, ret);
    dt = (om_real)(uint32_t)(s->t_us - f->t_prev) * OM_R(1e-6);
    if (!(dt > OM_R(0.0)) || dt > c->max_dt_s) {
        f->t_prev = s->t_us; /* timing restarts */
        goto bad_input;
    }
    gyro = (s->has & OM_HAS_GYRO) ? s->gyro_rad_s : f->last_gyro; /* zero-order hold */

    if (!predict(f, gyro, dt) || (afl = acc_stage(f, s, have_acc, dt)) < 0) goto numeric;
    if (afl) ret = OM_PARTIAL;

    f->mag_dt_s += dt;
    if (f->relearn_s > OM_R(0.0)) {
        f->relearn_s -= dt;
        om_attobs_field_reset(&f->field);
    }
    if (have_mag && f->acc_nis_s > OM_R(0.0)) {
        /* the gravity innovation is failing its test: the tilt is in doubt and a levelled
         * heading would be wrong; the reading waits (as in om_mekf) */
        flag(f, OM_USQUE_GATE_MAG);
        ret = OM_PARTIAL;
    } else if (have_mag) {
        int used = 0;
        mfl = mag_stage(f, s->mag_ut, &used);
        if (mfl < 0) goto numeric;
        if ((uint32_t)mfl & OM_ATTOBS_NIS) {
            f->mag_nis_s += dt;
        } else if (used) {
            f->mag_nis_s = OM_R(0.0);
        }
        if (!used) ret = OM_PARTIAL;
    }
    if ((c->rest_gyro_rad_s > OM_R(0.0) && (s->has & OM_HAS_GYRO) && !rest_stage(f, s, gyro, have_acc, dt)) ||
        !commit(f))
        goto numeric;

    f->t_prev = s->t_us;
    f->last_gyro = gyro;
    f->fail_prev = 0;
    if (f->stats.updates != 0xFFFFFFFFu) f->stats.updates++;
    /* (afl, mfl are 0 without a reading: counting them is then a no-op) */
    om_attobs_count(&f->stats.obs, 0, (uint32_t)afl);
    om_attobs_count(&f->stats.obs, 1, (uint32_t)mfl);
    recover(f);
    return ret;
numeric:
    return numeric_abort(f);
bad_input:
    flag(f, OM_USQUE_BAD_INPUT);
    f->stats.input_rejected++;
    return OM_E_INPUT;
}
