/* om_mekf.c - multiplicative EKF (Markley 2003); model and equations in om_mekf.h. */
#include "openmotion/om_mekf.h"

#include <stddef.h>

#define ST_INIT 0x01u
#define ST_TIME 0x02u
#define ST_HEAD 0x04u
#define ST_GYRO 0x08u
#define ST_LP 0x10u /* accelerometer low-pass holds a reading */
#define ST_REST 0x20u /* a rest is declared: rest_s times the current zero-rate window */
/* gyro readings beyond this are not physical (MEMS full scale is ~70 rad/s): refused */
#define MAX_RATE_RAD_S OM_R(1000.0)

/* Variance floors and ceilings: numerics, not tuning. The floors stay far above float
 * underflow and below any physical steady state (1e-7 rad, 1e-10 rad/s std); the
 * ceilings are a ~3 rad attitude std and 1 rad/s bias std. */
#define VAR_ATT_MIN OM_R(1e-14)
#define VAR_ATT_MAX OM_R(10.0)
#define VAR_BIAS_MIN OM_R(1e-20)
#define VAR_BIAS_MAX OM_R(1.0)
/* rest detection: time constant of the accelerometer low-pass, s; zero-rate update window, s */
#define REST_WIN_S OM_R(0.1)
/* Re-linearisation: the accelerometer correction of a sample is folded into q before the
 * heading update only when it exceeds 0.01 rad, where the neglected second-order term of
 * the heading prediction (~|dx|^2 = 1e-4 rad) reaches a tenth of the heading noise;
 * otherwise both use the same linearisation point and the sequential updates equal the
 * batch update (one reset per sample). */
#define RELIN_RAD2 OM_R(1e-4)
/* internal: acc_update asks update() for a tilt re-initialisation (not a public flag) */
#define RELEVEL_NOW 0x80000000u

/* OM_MEKF_UNROLL: the covariance kernels (propagation, Joseph update) written out entry by
 * entry (speed, ~1 KB more code) or as loops (size). Default: loops when the compiler
 * optimises for size (-Os), written out otherwise; define it to 0 or 1 to choose. Both
 * forms evaluate the same expressions. */
#ifndef OM_MEKF_UNROLL
#ifdef __OPTIMIZE_SIZE__
#define OM_MEKF_UNROLL 0
#else
#define OM_MEKF_UNROLL 1
#endif
#endif
/* cold paths kept out of line: their locals do not add to the update's stack frame */
#if defined(__GNUC__)
#define COLD __attribute__((noinline, cold))
#define NOINL __attribute__((noinline))
#else
#define COLD
#define NOINL
#endif

/* packed upper-triangle index of (i, j), i <= j; P is only ever used in this form (no
 * 6x6 temporaries: the update's stack is a few vectors) */
#define PIDX(i, j) ((i) * (11 - (i)) / 2 + (j))
static const uint8_t IX[6][6] = {{0, 1, 2, 3, 4, 5},      {1, 6, 7, 8, 9, 10},     {2, 7, 11, 12, 13, 14},
                                 {3, 8, 12, 15, 16, 17}, {4, 9, 13, 16, 18, 19}, {5, 10, 14, 17, 19, 20}};
#define PE(P, i, j) ((P)[IX[i][j]])

/* diagonal P: attitude variance va, bias variance vb */
static void cov_diag(om_real P[21], om_real va, om_real vb)
{
    int i;
    for (i = 0; i < 21; i++) {
        P[i] = OM_R(0.0);
    }
    for (i = 0; i < 6; i++) {
        PE(P, i, i) = i < 3 ? va : vb;
    }
}

static void cov_init(const om_mekf_config *c, om_real P[21])
{
    cov_diag(P, c->p0_att_rad * c->p0_att_rad, c->p0_bias_rad_s * c->p0_bias_rad_s);
}

/* Floors/ceilings on the diagonal, PD-preserving; 0 if P is not finite (caller resets). */
static int condition(om_real P[21])
{
    int i, k;
    om_real sum = OM_R(0.0);
    /* one test for all 21: a NaN or Inf anywhere makes the sum non-finite (Inf - Inf =
     * NaN); finite entries cannot overflow it (|P_ij| <= sqrt(P_ii P_jj) <= 10) */
#if OM_MEKF_UNROLL
    sum = ((P[0] + P[1]) + (P[2] + P[3])) + ((P[4] + P[5]) + (P[6] + P[7])) + ((P[8] + P[9]) + (P[10] + P[11])) +
          ((P[12] + P[13]) + (P[14] + P[15])) + ((P[16] + P[17]) + (P[18] + P[19])) + P[20];
#else
    for (i = 0; i < 21; i++) {
        sum += P[i];
    }
#endif
    if (!om_isfinite(sum)) {
        return 0;
    }
#if OM_MEKF_UNROLL
    /* the usual case: every variance inside its bounds */
    if (P[0] >= VAR_ATT_MIN && P[0] <= VAR_ATT_MAX && P[6] >= VAR_ATT_MIN && P[6] <= VAR_ATT_MAX &&
        P[11] >= VAR_ATT_MIN && P[11] <= VAR_ATT_MAX && P[15] >= VAR_BIAS_MIN && P[15] <= VAR_BIAS_MAX &&
        P[18] >= VAR_BIAS_MIN && P[18] <= VAR_BIAS_MAX && P[20] >= VAR_BIAS_MIN && P[20] <= VAR_BIAS_MAX) {
        return 1;
    }
#endif
    for (i = 0; i < 6; i++) {
        om_real lo = i < 3 ? VAR_ATT_MIN : VAR_BIAS_MIN;
        om_real hi = i < 3 ? VAR_ATT_MAX : VAR_BIAS_MAX;
        om_real d = PE(P, i, i);
        if (d > hi) {
            /* congruence with diag(1..s..1): P_ii -> hi, PD kept */
            om_real sc = om_sqrt(hi / d);
            for (k = 0; k < 6; k++) {
                PE(P, i, k) *= sc;
            }
            PE(P, i, i) = hi;
        } else if (d < lo) {
            PE(P, i, i) = lo; /* adds a PSD term */
        }
    }
    return 1;
}

static void inc(uint16_t *c)
{
    if (*c != 0xFFFFu) {
        (*c)++;
    }
}

/* one observation's OM_ATTOBS_* flags into the saturating counters: flag bit k (INVALID,
 * ACC_GATE, MAG_NORM, MAG_DIP, NIS, DEGEN) counts in member CNT_OFF[is_mag][k] (bits a
 * sensor never sets map to its invalid counter) */
#define CNT_OFF(m) (uint8_t) offsetof(om_mekf_counters, m)
static const uint8_t CNT_OFF[2][6] = {
    {CNT_OFF(acc_invalid), CNT_OFF(acc_gated), CNT_OFF(acc_invalid), CNT_OFF(acc_invalid), CNT_OFF(acc_nis),
     CNT_OFF(acc_invalid)},
    {CNT_OFF(mag_invalid), CNT_OFF(mag_invalid), CNT_OFF(mag_norm), CNT_OFF(mag_dip), CNT_OFF(mag_nis),
     CNT_OFF(mag_degenerate)}};

static void count(om_mekf_counters *c, int is_mag, uint32_t fl)
{
    int k;
    for (k = 0; k < 6; k++) {
        if (fl & (1u << k)) {
            inc((uint16_t *)(void *)((char *)c + CNT_OFF[is_mag][k]));
        }
    }
}

/* unit axes (rows of I) */
static const om_vec3 AXIS[3] = {{OM_R(1.0), OM_R(0.0), OM_R(0.0)}, {OM_R(0.0), OM_R(1.0), OM_R(0.0)},
                                {OM_R(0.0), OM_R(0.0), OM_R(1.0)}};

static void cov_reset(om_mekf *f)
{
    cov_init(f->cfg, f->P);
    inc(&f->stats.cov_resets);
    f->flags |= OM_MEKF_COV_RESET;
}

/* E(n, i, j) for the 21 packed entries n = PIDX(i, j), i <= j, in storage order */
#define JOSEPH_PACKED(E)                                                                  \
    E(0, 0, 0); E(1, 0, 1); E(2, 0, 2); E(3, 0, 3); E(4, 0, 4); E(5, 0, 5);              \
    E(6, 1, 1); E(7, 1, 2); E(8, 1, 3); E(9, 1, 4); E(10, 1, 5);                         \
    E(11, 2, 2); E(12, 2, 3); E(13, 2, 4); E(14, 2, 5);                                  \
    E(15, 3, 3); E(16, 3, 4); E(17, 3, 5);                                               \
    E(18, 4, 4); E(19, 4, 5);                                                            \
    E(20, 5, 5)

/*
 * One scalar update z = h . x[off..off+2] + v, var r, innovation y (already corrected by
 * the error estimated earlier in this step: sequential processing, Crassidis & Junkins
 * Sec. 7.2 / Markley 2003). h has its three non-zeros at columns off..off+2 (attitude
 * block: off = 0, bias block: off = 3), so b = P h^T costs 18 products. proj != NULL:
 * the gain's attitude and bias parts are kept along proj only (heading-only magnetometer).
 * Joseph form P <- (I - k h) P (I - k h)^T + k r k^T, written for a scalar measurement:
 *   P <- P - k b^T - b k^T + s k k^T,  b = P h^T, s = h b + r,
 * valid for any gain k (also the projected one), evaluated on the packed upper triangle
 * (exactly symmetric by construction). Returns 0 when s < r (P lost PSD): nothing changed.
 */
static void joseph(om_real P[21], const om_real b[6], const om_real k[6], om_real s)
{
    /* s k_i k_j - k_i b_j - b_i k_j = c_i k_j - k_i b_j, c_i = s k_i - b_i, over the 21
     * packed entries */
#if !OM_MEKF_UNROLL
    int i, j;
    for (i = 0; i < 6; i++) {
        om_real c = s * k[i] - b[i];
        for (j = i; j < 6; j++) {
            *P++ += c * k[j] - k[i] * b[j];
        }
    }
#else
    om_real c0 = s * k[0] - b[0], c1 = s * k[1] - b[1], c2 = s * k[2] - b[2];
    om_real c3 = s * k[3] - b[3], c4 = s * k[4] - b[4], c5 = s * k[5] - b[5];
#define JU(n, i, j) P[n] += c##i * k[j] - k[i] * b[j]
    JOSEPH_PACKED(JU);
#undef JU
#endif
}

/* OM_MEKF_SCALAR_ATT: scalar_update() on the attitude block (off = 0: every accelerometer
 * and magnetometer row) as scalar_update_att(), the same operations in the same order on
 * named scalars (bit-identical results). With b[off] and loops over arrays GCC keeps b and k
 * in memory (stored, reloaded, looped over): on Cortex-M4F, with 32 single registers, the
 * scalar form takes 3 x ~95 instructions fewer per sample (make test-qemu: 2556 -> 2275
 * insn/update). x86-64 has 16 and spills them instead (callgrind: +4.5 % instructions per
 * update): default on for ARM cores with an FPU, in speed builds. */
#ifndef OM_MEKF_SCALAR_ATT
#if OM_MEKF_UNROLL && defined(__ARM_FP)
#define OM_MEKF_SCALAR_ATT 1
#else
#define OM_MEKF_SCALAR_ATT 0
#endif
#endif

#if OM_MEKF_SCALAR_ATT
static inline int scalar_update_att(om_real P[21], om_vec3 h, om_real r, om_real y, const om_vec3 *proj, int nb,
                                    om_real dx[6])
{
    /* b = P h^T on columns 0..2 of P, packed */
    om_real b0 = P[0] * h.x + P[1] * h.y + P[2] * h.z;
    om_real b1 = P[1] * h.x + P[6] * h.y + P[7] * h.z;
    om_real b2 = P[2] * h.x + P[7] * h.y + P[11] * h.z;
    om_real b3 = P[3] * h.x + P[8] * h.y + P[12] * h.z;
    om_real b4 = P[4] * h.x + P[9] * h.y + P[13] * h.z;
    om_real b5 = P[5] * h.x + P[10] * h.y + P[14] * h.z;
    om_real s = b0 * h.x + b1 * h.y + b2 * h.z + r, is;
    om_real k0, k1, k2, k3, k4, k5, c0, c1, c2, c3, c4, c5;
    if (!(s >= r) || !om_isfinite(s)) {
        return 0;
    }
    is = OM_R(1.0) / s;
    k0 = b0 * is; k1 = b1 * is; k2 = b2 * is;
    k3 = b3 * is; k4 = b4 * is; k5 = b5 * is;
    if (proj != NULL) {
        om_real ka = k0 * proj->x + k1 * proj->y + k2 * proj->z;
        om_real kb = k3 * proj->x + k4 * proj->y + k5 * proj->z;
        k0 = ka * proj->x; k1 = ka * proj->y; k2 = ka * proj->z;
        k3 = kb * proj->x; k4 = kb * proj->y; k5 = kb * proj->z;
    }
    if (nb) {
        k3 = k4 = k5 = OM_R(0.0);
    }
    /* joseph(), written on the scalars */
    c0 = s * k0 - b0; c1 = s * k1 - b1; c2 = s * k2 - b2;
    c3 = s * k3 - b3; c4 = s * k4 - b4; c5 = s * k5 - b5;
#define JS(n, i, j) P[n] += c##i * k##j - k##i * b##j
    JOSEPH_PACKED(JS);
#undef JS
    dx[0] += k0 * y; dx[1] += k1 * y; dx[2] += k2 * y;
    dx[3] += k3 * y; dx[4] += k4 * y; dx[5] += k5 * y;
    return 1;
}
#endif

static int scalar_update(om_real P[21], int off, om_vec3 h, om_real r, om_real y, const om_vec3 *proj, int nb,
                         om_real dx[6])
{
    om_real b[6], k[6], s, is;
    int i;
#if OM_MEKF_SCALAR_ATT
    if (off == 0) {
        return scalar_update_att(P, h, r, y, proj, nb, dx);
    }
#endif
    if (OM_MEKF_UNROLL && off == 0) {
        /* attitude block: columns 0..2 of P, packed */
        b[0] = P[0] * h.x + P[1] * h.y + P[2] * h.z;
        b[1] = P[1] * h.x + P[6] * h.y + P[7] * h.z;
        b[2] = P[2] * h.x + P[7] * h.y + P[11] * h.z;
        b[3] = P[3] * h.x + P[8] * h.y + P[12] * h.z;
        b[4] = P[4] * h.x + P[9] * h.y + P[13] * h.z;
        b[5] = P[5] * h.x + P[10] * h.y + P[14] * h.z;
    } else {
        for (i = 0; i < 6; i++) {
            b[i] = PE(P, i, off) * h.x + PE(P, i, off + 1) * h.y + PE(P, i, off + 2) * h.z;
        }
    }
    s = b[off] * h.x + b[off + 1] * h.y + b[off + 2] * h.z + r;
    if (!(s >= r) || !om_isfinite(s)) {
        return 0;
    }
    is = OM_R(1.0) / s;
    for (i = 0; i < 6; i++) {
        k[i] = b[i] * is;
    }
#if !OM_MEKF_UNROLL
    /* size builds: the same projection of both 3-blocks as a loop */
    if (proj != NULL) {
        int o;
        for (o = 0; o < 6; o += 3) {
            om_real kp = k[o] * proj->x + k[o + 1] * proj->y + k[o + 2] * proj->z;
            k[o] = kp * proj->x;
            k[o + 1] = kp * proj->y;
            k[o + 2] = kp * proj->z;
        }
    }
#else
    if (proj != NULL) {
        om_real ka = k[0] * proj->x + k[1] * proj->y + k[2] * proj->z;
        om_real kb = k[3] * proj->x + k[4] * proj->y + k[5] * proj->z;
        k[0] = ka * proj->x;
        k[1] = ka * proj->y;
        k[2] = ka * proj->z;
        k[3] = kb * proj->x;
        k[4] = kb * proj->y;
        k[5] = kb * proj->z;
    }
#endif
    if (nb) {
        k[3] = k[4] = k[5] = OM_R(0.0);
    }
    joseph(P, b, k, s);
    for (i = 0; i < 6; i++) {
        dx[i] += k[i] * y;
    }
    return 1;
}

static void clear(om_real dx[6])
{
    int i;
    for (i = 0; i < 6; i++) {
        dx[i] = OM_R(0.0);
    }
}

/* Bias hold-off: until the accelerometer low-pass has averaged over a whole acc_tau_s after
 * initialisation (lp_age_s), the vertical rests on the first readings, which a start in motion
 * leaves wrong by up to tens of degrees; a persistent innovation then is the tilt's error, not
 * a bias, and a bias learning from it (the cross-covariance winds up) would hold the tilt
 * wrong after the device is still (measured without the hold-off, on a 0.6 s push at power-up:
 * 5.7 deg/s of false bias, the tilt 18 deg off 6 s later). Meanwhile the attitude rows keep the bias out of their
 * gain (a Schmidt "consider" update, exact for that gain in the Joseph form); rest updates
 * still measure it. */
static int warming(const om_mekf *f) { return f->lp_age_s < f->cfg->acc_tau_s; }

/* n sequential scalar updates of rows h[j] on the error block at off, one linearisation
 * point per sample: innovation y[j] minus the part h[j] . dx already estimated in this step.
 * A failed update (P no longer PSD) resets P, drops this step's error and returns 0. */
static int rows(om_mekf *f, int off, const om_vec3 *h, const om_real *y, int n, om_real r, const om_vec3 *proj,
                om_real dx[6])
{
    int j;
    for (j = 0; j < n; j++) {
        if (!scalar_update(f->P, off, h[j], r, y[j] - om_v3_dot(h[j], om_v3(dx[off], dx[off + 1], dx[off + 2])), proj,
                           off == 0 && warming(f), dx)) {
            cov_reset(f);
            clear(dx);
            return 0;
        }
    }
    return 1;
}

/* q <- q (x) [a/2; 1]/sqrt(1+|a|^2/4) (2 x Gibbs reset, Markley 2003), b <- b + db.
 * The accelerometer low-pass l (sensor frame) holds readings levelled with earlier
 * estimates; an earth-frame low-pass L = R l would keep them fixed while q is corrected,
 * i.e. l <- exp(-[a x]) l, and then no longer lag the gyro drift (a gyro-rotated l, as in
 * VQF, settles at the drift accumulated over ~acc_tau_s: the 1.2-1.8 deg of BROAD's fast
 * trials). Carrying the full correction closes a loop through the low-pass' lag (under-
 * damped); half of it is carried, l <- l - (a/2) x l (in acc_update(), for the
 * accelerometer's own correction): BROAD 6D incl 0.87 -> 0.80, simulator (consumer preset, fast/mixed/smooth/translation,
 * 286 Hz) 0.83 -> 0.76 deg; 0 and 1 are both worse on both. */
static void fold(om_mekf *f, om_real dx[6])
{
    om_quat d = om_q(OM_R(1.0), OM_R(0.5) * dx[0], OM_R(0.5) * dx[1], OM_R(0.5) * dx[2]);
    om_vec3 nb = om_v3(f->b.x + dx[3], f->b.y + dx[4], f->b.z + dx[5]);
    om_quat nq = om_quat_mul(f->q, d);
    om_real in = OM_R(1.0) / om_sqrt(om_quat_dot(nq, nq)); /* |nq| = 0 or NaN: caught below */
    nq = om_q(nq.w * in, nq.x * in, nq.y * in, nq.z * in);
    /* a NaN/Inf in any of the 7 makes their sum non-finite */
    if (om_isfinite(nq.w + nq.x + nq.y + nq.z + nb.x + nb.y + nb.z)) {
        f->q = nq;
        f->b = nb;
    }
    clear(dx);
}

/* all three components finite (om_v3_isfinite); size builds: 0 x is 0 for a finite x and
 * NaN for an infinite or NaN one, so one test on the sum */
#if !OM_MEKF_UNROLL
static int finite3(om_vec3 v) { return om_isfinite(OM_R(0.0) * v.x + OM_R(0.0) * v.y + OM_R(0.0) * v.z); }
#else
#define finite3 om_v3_isfinite
#endif

static om_real pos(om_real x) { return x > OM_R(0.0) ? x : OM_R(0.0); }

/* Paa h for the attitude block of the packed P */
static om_vec3 paa_mul(const om_real P[21], om_vec3 h)
{
    return om_v3(P[0] * h.x + P[1] * h.y + P[2] * h.z, P[1] * h.x + P[6] * h.y + P[7] * h.z,
                 P[2] * h.x + P[7] * h.y + P[11] * h.z);
}

#if !OM_MEKF_UNROLL
/* b^T Paa a (size builds) */
NOINL static om_real hph(const om_real P[21], om_vec3 a, om_vec3 b) { return om_v3_dot(b, paa_mul(P, a)); }
#endif

/* rotation by q (out of line in size builds: one copy for every caller) */
OM_SIZE_NOINLINE static om_vec3 rot(om_quat q, om_vec3 v) { return om_quat_rotate(q, v); }

/* NED <-> ENU, the frame turn of om_quat_to_ned/om_quat_from_ned (its own inverse) written
 * out: (0, h, h, 0) (x) q, h = 1/sqrt2 (180 deg about (1,1,0)/sqrt2), sign w >= 0; here so
 * that the filter does not link the general conversion */
OM_SIZE_NOINLINE static om_quat frame_turn(om_quat q, om_frame frame)
{
    const om_real h = OM_R(0.70710678118654752);
    om_real s;
    if (frame != OM_FRAME_ENU) {
        return q;
    }
    s = q.x + q.y > OM_R(0.0) ? -h : h; /* w' = -s (x + y) >= 0 */
    return om_q(-s * (q.x + q.y), s * (q.w + q.z), s * (q.w - q.z), s * (q.y - q.x));
}

/* The om_real members that must be finite and > 0, then those finite and >= 0 (offsets;
 * one loop instead of a test per member) */
#define CFG_OFF(m) (uint8_t) offsetof(om_mekf_config, m)
#define CFG_NPOS 9
static const uint8_t cfg_off[] = {
    CFG_OFF(sigma_v_rad_s),   CFG_OFF(sigma_u_rad_s2), CFG_OFF(p0_att_rad),      CFG_OFF(p0_bias_rad_s),
    CFG_OFF(max_dt_s),        CFG_OFF(rest_acc_m_s2),  CFG_OFF(rest_time_s),     CFG_OFF(relevel_rad),
    CFG_OFF(relevel_time_s),  CFG_OFF(sigma_rel_sqrt_s), CFG_OFF(nis_acc),       CFG_OFF(nis_mag),
    CFG_OFF(acc_tau_s),       CFG_OFF(mag_holdoff_s),  CFG_OFF(field_relearn_s), CFG_OFF(rest_gyro_rad_s),
    CFG_OFF(mag_doubt_tau_s),
};

static int cfg_ok(const om_mekf_config *c)
{
    unsigned k;
    if (((unsigned)c->frame | (unsigned)c->use_mag | (unsigned)c->mag_vector) > 1u) {
        return 0;
    }
    for (k = 0; k < sizeof cfg_off; k++) {
        om_real v = *(const om_real *)(const void *)((const char *)c + cfg_off[k]);
        if (!om_isfinite(v) || !(v > OM_R(0.0) || (k >= CFG_NPOS && v == OM_R(0.0)))) {
            return 0;
        }
    }
    /* variances must be representable above the floors */
    if (!(c->relevel_rad <= OM_PI) || c->p0_att_rad * c->p0_att_rad > VAR_ATT_MAX ||
        c->p0_bias_rad_s * c->p0_bias_rad_s > VAR_BIAS_MAX) {
        return 0;
    }
    return om_attobs_config_check(&c->obs) == OM_OK;
}

om_status om_mekf_init(om_mekf *f, const om_mekf_config *cfg)
{
    if (f == NULL || cfg == NULL || !cfg_ok(cfg)) {
        return OM_E_ARG;
    }
    f->cfg = cfg;
    om_mekf_reset(f);
    return OM_OK;
}

void om_mekf_reset(om_mekf *f)
{
    if (f == NULL || f->cfg == NULL) {
        return;
    }
    /* every member after cfg zero (bias, low-passes, timers, field, counters, flags, state)
     * except the few set below */
    om_memset(&f->q, 0, sizeof(*f) - offsetof(om_mekf, q));
    f->q.w = OM_R(1.0);
    cov_init(f->cfg, f->P);
    f->cos_relevel = om_cos(f->cfg->relevel_rad);
    f->mag_clean_s = f->cfg->mag_holdoff_s;
}

om_status om_mekf_set_quat(om_mekf *f, om_quat q)
{
    /* a non-finite component makes |q|^2 NaN or Inf; |q| > 1e-6 */
    om_real n2 = om_quat_dot(q, q);
    if (f == NULL || f->cfg == NULL || !om_isfinite(n2) || !(n2 > OM_R(1e-12))) {
        return OM_E_ARG;
    }
    f->q = om_quat_normalize(frame_turn(q, f->cfg->frame));
    cov_init(f->cfg, f->P);
    f->state |= ST_INIT | ST_HEAD;
    return OM_OK;
}

om_status om_mekf_set_cov(om_mekf *f, om_real att_std_rad, om_real bias_std_rad_s)
{
    if (f == NULL || !om_isfinite(att_std_rad) || !om_isfinite(bias_std_rad_s) || !(att_std_rad > OM_R(0.0)) ||
        !(bias_std_rad_s > OM_R(0.0))) {
        return OM_E_ARG;
    }
    cov_diag(f->P, att_std_rad * att_std_rad, bias_std_rad_s * bias_std_rad_s);
    (void)condition(f->P);
    return OM_OK;
}

om_status om_mekf_set_field(om_mekf *f, om_real norm_ut, om_real dip_rad)
{
    if (f == NULL || !(norm_ut > OM_R(0.0)) || !(norm_ut < OM_R(1e4)) || !(om_fabs(dip_rad) < OM_R(1.5707963))) {
        return OM_E_ARG; /* NaN fails every comparison */
    }
    f->field.norm_ut = norm_ut;
    f->field.dip_rad = dip_rad;
    f->field.age_s = f->cfg->obs.field_tau_s; /* a full time constant: learning is slow */
    f->field.dist_s = OM_R(0.0);
    f->field.n_learned = OM_R(1e6); /* known: gates at once (om_attobs.h) */
    f->field.avg[0] = f->field.avg[1] = OM_R(0.0);
    return OM_OK;
}

om_status om_mekf_set_bias(om_mekf *f, om_vec3 bias)
{
    if (f == NULL || !finite3(bias)) {
        return OM_E_ARG;
    }
    f->b = bias;
    return OM_OK;
}

/*
 * Propagation over dt with w = w_meas - b (Markley 2003 Sec. IV; Crassidis & Junkins
 * Sec. 7.2). Quaternion: q <- q (x) exp(w dt / 2) (om_quat_from_rotvec: series, no trig).
 * Covariance, written out blockwise (no 6x6 products):
 *   Phi = [[A, -dt I], [0, I]],  A = exp(-[w x] dt) = R(dq)^T (exact, orthogonal),
 *   Paa <- A Paa A^T - dt (C + C^T) + dt^2 Pbb + Q11,   C = A Pab,
 *   Pab <- C - dt Pbb + Q12,   Pbb <- Pbb + Q22,
 * Q the Farrenkopf closed form (om_mekf.h). Phi12 is taken to first order: the exact
 * -(I dt - [w x] c1 + [w x]^2 c2) differs by O(|w| dt^2), a relative 1e-2 of the step's
 * coupling at 5 rad/s and 286 Hz (BROAD results unchanged to 0.01 deg). A itself is kept
 * exact: the first-order I - [w x] dt is not orthogonal and inflates Paa by |w dt|^2 per
 * step in fast rotation, measurably (BROAD 9D mean 2.28 -> 2.37 deg).
 */
#if !OM_MEKF_UNROLL
/* size builds: exp(rv/2) = [cos(th/2); sin(th/2)/th rv], th = |rv|, by libm's sin/cos (which
 * the filter links anyway) instead of om_quat_from_rotvec's series branch; the same
 * quaternion to float rounding (the series there is exact to float below 0.1 rad) */
static om_quat rv_quat(om_vec3 rv)
{
    om_real th = om_sqrt(om_v3_dot(rv, rv));
    om_real s = th > OM_R(0.0) ? om_sin(OM_R(0.5) * th) / th : OM_R(0.5);
    return om_q(om_cos(OM_R(0.5) * th), rv.x * s, rv.y * s, rv.z * s);
}
#endif

NOINL static void propagate(om_mekf *f, om_vec3 w, om_real dt)
{
    const om_mekf_config *c = f->cfg;
    om_real *P = f->P;
#if !OM_MEKF_UNROLL
    om_quat dq = rv_quat(om_v3_scale(w, dt));
#else
    om_quat dq = om_quat_from_rotvec(om_v3_scale(w, dt));
#endif
    om_real w2 = om_v3_dot(w, w);
    om_real sv2 = c->sigma_v_rad_s * c->sigma_v_rad_s + c->sigma_rel_sqrt_s * c->sigma_rel_sqrt_s * w2;
    om_real su2 = c->sigma_u_rad_s2 * c->sigma_u_rad_s2, dt2 = dt * dt;
    om_real q11 = sv2 * dt + su2 * dt2 * dt * (OM_R(1.0) / OM_R(3.0)), q12 = OM_R(-0.5) * su2 * dt2, q22 = su2 * dt;
#if !OM_MEKF_UNROLL
    /* compact form (size builds): A x = R(dq)^T x is the rotation by dq*, no matrix; P <-
     * Phi P Phi^T as Phi (Phi P)^T (P symmetric): one column operation [xa; xb] <- [A xa -
     * dt xb; xb] on the columns of the unpacked P, then on its rows (the same products as
     * the blockwise form below) */
    om_quat dc = om_quat_conj(dq);
    om_real F[36];
    int i, j, pass;
    f->q = om_quat_mul(f->q, dq);
    f->acc_lp = rot(dc, f->acc_lp);
    for (i = 0; i < 6; i++) {
        for (j = 0; j < 6; j++) {
            F[6 * i + j] = PE(P, i, j);
        }
    }
    for (pass = 0; pass < 2; pass++) {
        for (j = 0; j < 6; j++) {
            om_real *x = pass ? F + 6 * j : F + j;
            int st = pass ? 1 : 6;
            om_vec3 r = rot(dc, om_v3(x[0], x[st], x[2 * st]));
            x[0] = r.x - dt * x[3 * st];
            x[st] = r.y - dt * x[4 * st];
            x[2 * st] = r.z - dt * x[5 * st];
        }
    }
    for (i = 0; i < 6; i++) {
        for (j = i; j < 6; j++) {
            PE(P, i, j) = F[6 * i + j];
        }
    }
    for (i = 0; i < 3; i++) {
        PE(P, i, i) += q11;
        PE(P, i, 3 + i) += q12;
        PE(P, 3 + i, 3 + i) += q22;
    }
#else
    om_mat3 rd = om_quat_to_mat(dq); /* exp([w x] dt); A = rd^T */
    f->q = om_quat_mul(f->q, dq); /* normalised by the caller once per sample */
    /* the accelerometer low-pass is a vector fixed in inertial space: R(dq)^T l */
    f->acc_lp = om_v3(rd.m[0][0] * f->acc_lp.x + rd.m[1][0] * f->acc_lp.y + rd.m[2][0] * f->acc_lp.z,
                      rd.m[0][1] * f->acc_lp.x + rd.m[1][1] * f->acc_lp.y + rd.m[2][1] * f->acc_lp.z,
                      rd.m[0][2] * f->acc_lp.x + rd.m[1][2] * f->acc_lp.y + rd.m[2][2] * f->acc_lp.z);
    /* T = A Paa, C = A Pab with A = R(dq)^T (A_ik = rd_ki); then T A^T, upper triangle;
     * written out (no loops, no index arithmetic) */
    {
        /* Paa = S, Pab = B read in place (all reads of the old P happen before any write) */
        om_real T[3][3], C[3][3], dt2b = dt * OM_R(2.0);
#define S_(i, j) PE(P, i, j)
#define B_(i, j) PE(P, i, 3 + j)
#define AX(X, i, j) (rd.m[0][i] * X(0, j) + rd.m[1][i] * X(1, j) + rd.m[2][i] * X(2, j))
#define XAT(i, j) (T[i][0] * rd.m[0][j] + T[i][1] * rd.m[1][j] + T[i][2] * rd.m[2][j])
        T[0][0] = AX(S_, 0, 0); T[0][1] = AX(S_, 0, 1); T[0][2] = AX(S_, 0, 2);
        T[1][0] = AX(S_, 1, 0); T[1][1] = AX(S_, 1, 1); T[1][2] = AX(S_, 1, 2);
        T[2][0] = AX(S_, 2, 0); T[2][1] = AX(S_, 2, 1); T[2][2] = AX(S_, 2, 2);
        C[0][0] = AX(B_, 0, 0); C[0][1] = AX(B_, 0, 1); C[0][2] = AX(B_, 0, 2);
        C[1][0] = AX(B_, 1, 0); C[1][1] = AX(B_, 1, 1); C[1][2] = AX(B_, 1, 2);
        C[2][0] = AX(B_, 2, 0); C[2][1] = AX(B_, 2, 1); C[2][2] = AX(B_, 2, 2);
        P[0] = XAT(0, 0) - dt2b * C[0][0] + dt2 * P[15] + q11;
        P[1] = XAT(0, 1) - dt * (C[0][1] + C[1][0]) + dt2 * P[16];
        P[2] = XAT(0, 2) - dt * (C[0][2] + C[2][0]) + dt2 * P[17];
        P[6] = XAT(1, 1) - dt2b * C[1][1] + dt2 * P[18] + q11;
        P[7] = XAT(1, 2) - dt * (C[1][2] + C[2][1]) + dt2 * P[19];
        P[11] = XAT(2, 2) - dt2b * C[2][2] + dt2 * P[20] + q11;
        P[3] = C[0][0] - dt * P[15] + q12;
        P[4] = C[0][1] - dt * P[16];
        P[5] = C[0][2] - dt * P[17];
        P[8] = C[1][0] - dt * P[16];
        P[9] = C[1][1] - dt * P[18] + q12;
        P[10] = C[1][2] - dt * P[19];
        P[12] = C[2][0] - dt * P[17];
        P[13] = C[2][1] - dt * P[19];
        P[14] = C[2][2] - dt * P[20] + q12;
        P[15] += q22;
        P[18] += q22;
        P[20] += q22;
#undef AX
#undef XAT
#undef S_
#undef B_
    }
#endif
}

/* The shortest rotation taking the unit vector u to the unit vector v: [1 + u.v; u x v]
 * normalised (half-angle form of the rotation by atan2(|u x v|, u.v) about u x v); u and v
 * opposite (1 + u.v <= 1e-6): the half turn about a unit axis orthogonal to v. */
static om_quat arc(om_vec3 u, om_vec3 v)
{
    om_real c = OM_R(1.0) + om_v3_dot(u, v);
    om_vec3 ax = om_v3_cross(u, v);
    if (!(c > OM_R(1e-6))) {
        om_attobs_acc_basis(v, &ax, NULL);
        c = OM_R(0.0);
    }
    return om_quat_normalize(om_q(c, ax.x, ax.y, ax.z));
}

/* Tilt re-initialisation: the body-frame rotation taking the low-passed measured up u to
 * the predicted up v (so that the new prediction is u). */
/* (called from update() after acc_update() returned, so its frame does not stack on that
 * one's; u is the low-passed reading that failed, v the predicted up) */
COLD static void relevel(om_mekf *f)
{
    om_attobs_vec a;
    om_real va = f->cfg->p0_att_rad * f->cfg->p0_att_rad;
    int i, j;
    om_real *P = f->P;
    (void)om_attobs_acc(&f->cfg->obs, f->acc_lp, &a);
    f->q = om_quat_normalize(om_quat_mul(f->q, arc(a.u, om_attobs_up(f->q))));
    for (i = 0; i < 3; i++) {
        for (j = 0; j < 6; j++) {
            PE(P, i, j) = OM_R(0.0);
        }
        PE(P, i, i) = va;
    }
    /* the learned field and the heading were referred to a wrong vertical: start again */
    om_attobs_field_reset(&f->field);
    f->state &= (uint8_t)~ST_HEAD;
    inc(&f->stats.relevels);
    f->flags |= OM_MEKF_RELEVEL;
}

/* returns 1 if the reading was used */
NOINL static int acc_update(om_mekf *f, om_vec3 acc, om_real dt, uint32_t *fl, om_real dx[6])
{
    om_attobs_vec u;
    om_real *P = f->P;
    uint32_t g = om_attobs_valid(acc) ? 0u : OM_ATTOBS_INVALID;
    if (g == 0u) {
        /* multi-rate: the reading stands for the acc_gap steps since the last usable one (its
         * low-pass gain and noise density below: the same per second at any accelerometer
         * rate), dt at the full rate; a missing or invalid reading lets the count run on */
        dt *= (om_real)f->acc_gap;
        f->acc_gap = 0u;
        /* a running mean until it is acc_tau_s old, then the first-order low-pass */
        om_real al = OM_R(1.0);
        if (!(f->state & ST_LP)) {
            f->state |= ST_LP;
            f->lp_age_s = OM_R(0.0); /* 0: the low-pass holds one reading */
        } else {
            al = om_attobs_lp_gain(&f->lp_age_s, dt, f->cfg->acc_tau_s);
        }
        f->acc_lp = om_v3_add(f->acc_lp, om_v3_scale(om_v3_sub(acc, f->acc_lp), al));
        g = om_attobs_acc(&f->cfg->obs, f->acc_lp, &u);
        if (f->cfg->acc_tau_s > OM_R(0.0) && dt > OM_R(0.0)) {
            /* ~2 tau/dt successive low-pass outputs share the same noise */
            om_real nc = OM_R(2.0) * f->cfg->acc_tau_s / dt;
            u.var *= nc > OM_R(1.0) ? nc : OM_R(1.0);
        }
    }
    om_vec3 v, e1, e2, h1, h2;
    om_real z1, z2, s11, s12, s22;
    int bad = 0, big;
    if (g != 0u) {
        count(&f->stats.obs, 0, g);
        *fl |= (g & OM_ATTOBS_INVALID) ? OM_MEKF_ACC_REJECTED : OM_MEKF_ACC_GATED;
        if (g & OM_ATTOBS_INVALID) {
            return 0;
        }
        f->big_acc_s = OM_R(0.0);
        return 0;
    }
    v = om_attobs_up(f->q);
    om_attobs_acc_basis(v, &e1, &e2);
    /* H_i = (e_i x v)^T; with e2 = v x e1 (om_attobs_acc_basis) and v unit, e1 x v = -e2
     * and e2 x v = e1 */
    h1 = om_v3_scale(e2, OM_R(-1.0));
    h2 = e1;
    z1 = om_v3_dot(e1, u.u);
    z2 = om_v3_dot(e2, u.u);
    /* 2-dof NIS with S = H Paa H^T + r I */
    big = om_v3_dot(u.u, v) < f->cos_relevel;
    if (f->cfg->nis_acc > OM_R(0.0) || big) {
        om_real nis;
#if !OM_MEKF_UNROLL
        /* size builds: each entry of H Paa H^T by one helper (s12 as h2 . Paa h1, equal by
         * symmetry to rounding) */
        s11 = hph(P, h1, h1) + u.var;
        s12 = hph(P, h1, h2);
        s22 = hph(P, h2, h2) + u.var;
#else
        om_vec3 p1 = paa_mul(P, h1), p2 = paa_mul(P, h2);
        s11 = om_v3_dot(h1, p1) + u.var;
        s12 = om_v3_dot(h1, p2);
        s22 = om_v3_dot(h2, p2) + u.var;
#endif
        nis = om_attobs_nis2(z1, z2, s11, s12, s22);
        if (big || om_attobs_nis_gate(nis, f->cfg->nis_acc) != 0u) {
            count(&f->stats.obs, 0, big ? 0u : OM_ATTOBS_NIS);
            *fl |= OM_MEKF_ACC_NIS;
            f->big_acc_s += dt;
            if (f->big_acc_s > f->cfg->relevel_time_s) {
                f->big_acc_s = OM_R(0.0);
                if (big) {
                    *fl |= RELEVEL_NOW;
                } else {
                    /* persistent inconsistency below the re-level angle: widen the attitude
                     * covariance by the observed misalignment so the next readings are used */
                    om_real e2v = z1 * z1 + z2 * z2;
                    PE(P, 0, 0) += e2v;
                    PE(P, 1, 1) += e2v;
                    PE(P, 2, 2) += e2v;
                    inc(&f->stats.relevels);
                    *fl |= OM_MEKF_RELEVEL;
                }
            }
            return 0;
        }
    }
    f->big_acc_s = OM_R(0.0);
#if !OM_MEKF_UNROLL
    {
        /* size builds: the two rows through rows() (dx is 0 here, so the first innovation
         * is z1 exactly, the second the same z2 - h2 . dx as below) */
        const om_vec3 h[2] = {h1, h2};
        const om_real z[2] = {z1, z2};
        (void)bad;
        if (!rows(f, 0, h, z, 2, u.var, NULL, dx)) {
            return 0;
        }
    }
#else
    const int nb = warming(f); /* the bias hold-off, once for both rows */
    if (!scalar_update(P, 0, h1, u.var, z1, NULL, nb, dx)) {
        bad = 1;
    } else if (!scalar_update(P, 0, h2, u.var, z2 - (h2.x * dx[0] + h2.y * dx[1] + h2.z * dx[2]), NULL, nb, dx)) {
        bad = 1;
    }
    if (bad) {
        cov_reset(f);
        clear(dx);
        return 0;
    }
#endif
    /* half of this correction carried into the low-pass (see fold()); not a gross one
     * (convergence from a large error, RELIN_RAD2): the readings were right, q was not */
    if (dx[0] * dx[0] + dx[1] * dx[1] + dx[2] * dx[2] <= RELIN_RAD2) {
        f->acc_lp = om_v3_sub(f->acc_lp, om_v3_cross(om_v3(OM_R(0.5) * dx[0], OM_R(0.5) * dx[1], OM_R(0.5) * dx[2]),
                                                     f->acc_lp));
    }
    *fl |= OM_MEKF_ACC_USED;
    return 1;
}

/* Paa <- Paa + e h h^T: variance e added about the (unit) axis h */
static void widen(om_real P[21], om_vec3 h, om_real e)
{
    const om_real hv[3] = {h.x, h.y, h.z};
    int i, j;
    for (i = 0; i < 3; i++) {
        for (j = i; j < 3; j++) {
            PE(P, i, j) += e * hv[i] * hv[j];
        }
    }
}

/* yaw rotation about the earth vertical applied on the earth side: q <- qz(y) (x) q */
static om_quat yaw_turn(om_quat q, om_real y)
{
    /* (c, 0, 0, s) (x) q written out */
    om_real c = om_cos(OM_R(0.5) * y), s = om_sin(OM_R(0.5) * y);
    return om_quat_normalize(om_q(c * q.w - s * q.z, c * q.x - s * q.y, c * q.y + s * q.x, c * q.z + s * q.w));
}

/* cfg->mag_vector: the field direction as a vector observation (Markley 2003 with vector
 * measurements). Measured u = R^T b + noise, b the learned unit field in NED; for a body-
 * frame error u = bhat - dtheta x bhat = bhat + [bhat x] dtheta, so H = [bhat x]. Its three
 * rows are dependent (rank 2), but u's three components carry independent noise of variance
 * var(u) = (sigma_mag/|m|)^2, so three sequential scalar updates give exactly the batch
 * information H^T H / var = (I - bhat bhat^T) / var: none about rotations about the field.
 * One linearisation point per sample: innovation u_j - bhat_j - h_j . dx (dx holds this
 * sample's accelerometer correction). */
NOINL static int mag_vector_update(om_mekf *f, const om_attobs_vec *mv, uint32_t *fl, om_real dx[6])
{
    om_vec3 bh = rot(om_quat_conj(f->q), om_attobs_mag_ref(&f->field));
    const om_real u[3] = {mv->u.x - bh.x, mv->u.y - bh.y, mv->u.z - bh.z};
    /* the rows of [bhat x]: e_j x bhat */
    const om_vec3 h[3] = {{OM_R(0.0), -bh.z, bh.y}, {bh.z, OM_R(0.0), -bh.x}, {-bh.y, bh.x, OM_R(0.0)}};
    if (!rows(f, 0, h, u, 3, mv->var, NULL, dx)) {
        return 0;
    }
    *fl |= OM_MEKF_MAG_USED;
    return 1;
}

NOINL static int mag_update(om_mekf *f, om_vec3 mag, uint32_t *fl, om_real dx[6])
{
    om_attobs_vec mv;
    om_attobs_heading hd;
    om_real *P = f->P;
    om_vec3 up = om_attobs_up(f->q);
    om_real dip, dtm = f->mag_dt_s, tilt, ph, y, ns, a;
    uint32_t g = om_attobs_mag(&f->cfg->obs, &f->field, mag, up, &mv, &dip);
    if (g & OM_ATTOBS_INVALID) {
        /* exactly as if the reading had not been there (mag_dt_s keeps running) */
        count(&f->stats.obs, 1, g);
        *fl |= OM_MEKF_MAG_REJECTED;
        return 0;
    }
    f->mag_dt_s = OM_R(0.0);
    /* the doubt: an EMA over mag_doubt_tau_s of 0.999 for a gated reading and 0 for a passed
     * one (at most 0.999: a reading keeps 1/1000 of its weight); tau 0 gives a = 1, the last
     * verdict, which is 0 for every reading used (off) */
    a = dtm < f->cfg->mag_doubt_tau_s ? dtm / f->cfg->mag_doubt_tau_s : OM_R(1.0);
    f->mag_doubt -= a * f->mag_doubt;
    if (g != 0u) {
        f->mag_doubt += a * OM_R(0.999);
    }
    /* at rest any disturbance is steady: its time does not count towards re-learning
     * (om_attobs_field_learn gets dt 0 for it) */
    if (om_attobs_field_learn(&f->field, &f->cfg->obs, g, mv.norm, dip,
                              g != 0u && (f->state & ST_REST) ? OM_R(0.0) : dtm,
                              f->cfg->field_relearn_s) != 0u) {
        /* the field was learned again, referred to the vertical of now: so was the heading
         * taken at initialisation, set it afresh from the next clean reading */
        f->state &= (uint8_t)~ST_HEAD;
        g = 0u;
    }
    if (g != 0u) {
        count(&f->stats.obs, 1, g);
        f->mag_clean_s = OM_R(0.0);
        *fl |= OM_MEKF_MAG_DISTURB;
        return 0;
    }
    f->mag_clean_s += dtm;
    if (f->mag_clean_s < f->cfg->mag_holdoff_s) {
        *fl |= OM_MEKF_MAG_DISTURB;
        return 0;
    }
    f->mag_clean_s = f->cfg->mag_holdoff_s; /* saturate */
    /* H = d^T = (R^T (0,0,1))^T = -up^T (om_attobs_mag_heading); tilt uncertainty (the
     * horizontal part of Paa) leaks into the levelled heading */
#if !OM_MEKF_UNROLL
    ph = hph(P, up, up); /* d^T Paa d, d = -up */
#else
    ph = om_v3_dot(up, paa_mul(P, up)); /* d^T Paa d, d = -up */
#endif
    tilt = pos(OM_R(0.5) * (P[0] + P[6] + P[11]) - OM_R(0.5) * ph);
    /* the reading's noise for its interval (a density, om_attobs_mag_var_scale): the heading
     * time constant does not depend on the magnetometer's rate; widened by the doubt
     * (mag_doubt_tau_s: next to a magnet, a reading the gates pass is suspect too) */
    ns = om_attobs_mag_var_scale(&f->cfg->obs, dtm, f->cfg->max_dt_s) / (OM_R(1.0) - f->mag_doubt);
    if (om_attobs_mag_heading(&f->cfg->obs, f->q, mag, tilt, ns, &hd) != OM_OK) {
        count(&f->stats.obs, 1, OM_ATTOBS_DEGEN);
        *fl |= OM_MEKF_MAG_DEGEN;
        return 0;
    }
    if (!(f->state & ST_HEAD)) {
        /* first heading: set it directly (an earth-frame yaw), no filtering. Its error is the
         * tilt error seen through the field's dip, tan(dip) times it: the heading variance
         * grows by tan^2(dip) tilt (a re-alignment after a start in motion must not be held
         * to the variance of the heading it replaces) */
        om_real c = om_v3_dot(mv.u, up), s2 = OM_R(1.0) - c * c;
        f->q = yaw_turn(f->q, hd.y_rad);
        f->state |= ST_HEAD;
        *fl |= OM_MEKF_MAG_USED;
        if (s2 > OM_R(1e-3)) {
            widen(P, hd.h, c * c / s2 * tilt);
        }
        return 0;
    }
    if (f->cfg->mag_vector) {
        mv.var *= ns;
        return mag_vector_update(f, &mv, fl, dx);
    }
    /* the heading predicted after this step's accelerometer correction (not folded yet):
     * same linearisation point for every scalar of the sample */
    y = hd.y_rad - om_v3_dot(hd.h, om_v3(dx[0], dx[1], dx[2]));
    if (f->cfg->nis_mag > OM_R(0.0) &&
        om_attobs_nis_gate(om_attobs_nis_scalar(y, ph + hd.var_rad2), f->cfg->nis_mag) != 0u) {
        count(&f->stats.obs, 1, OM_ATTOBS_NIS);
        *fl |= OM_MEKF_MAG_NIS;
        f->big_mag_s += dtm;
        if (f->big_mag_s > f->cfg->relevel_time_s) {
            /* a clean field that keeps disagreeing: widen the heading variance by it */
            widen(P, hd.h, y * y);
            f->big_mag_s = OM_R(0.0);
            inc(&f->stats.relevels);
            *fl |= OM_MEKF_RELEVEL;
        }
        return 0;
    }
    f->big_mag_s = OM_R(0.0);
    if (!scalar_update(P, 0, hd.h, hd.var_rad2, y, &hd.h, warming(f), dx)) {
        cov_reset(f);
        clear(dx);
        return 0;
    }
    *fl |= OM_MEKF_MAG_USED;
    return 1;
}

/* zero-rate update: mean gyro over a rest window measures the bias directly */
NOINL static void rest_update(om_mekf *f, const om_imu_sample *s, int acc_ok, om_real dt, uint32_t *fl)
{
    om_vec3 w_meas = s->gyro_rad_s, acc = s->acc_m_s2;
    om_vec3 wc = om_v3_sub(w_meas, f->b);
    int still;
    if (f->cfg->rest_gyro_rad_s <= OM_R(0.0)) {
        return;
    }
    /* |x| < t as |x|^2 < t^2: no square roots */
    still = om_v3_dot(wc, wc) < f->cfg->rest_gyro_rad_s * f->cfg->rest_gyro_rad_s;
    if (acc_ok && still) {
        om_vec3 da = om_v3_sub(acc, f->acc_lp);
        still = om_v3_dot(da, da) < f->cfg->rest_acc_m_s2 * f->cfg->rest_acc_m_s2;
    }
    if (!still) {
        f->rest_s = OM_R(0.0);
        f->state &= (uint8_t)~ST_REST;
        f->rest_sum = om_v3(OM_R(0.0), OM_R(0.0), OM_R(0.0));
        return;
    }
    /* rest_s: the time still until a rest is declared, then the time of the current window */
    f->rest_s += dt;
    if (!(f->state & ST_REST)) {
        if (f->rest_s < f->cfg->rest_time_s) {
            return;
        }
        f->state |= ST_REST;
        f->rest_s = dt;
    }
    *fl |= OM_MEKF_REST;
    f->rest_sum = om_v3_add(f->rest_sum, om_v3_scale(w_meas, dt));
    if (f->rest_s >= REST_WIN_S) {
        om_real T = f->rest_s;
        om_vec3 z = om_v3_scale(f->rest_sum, OM_R(1.0) / T);
        om_real r = f->cfg->sigma_v_rad_s * f->cfg->sigma_v_rad_s / T;
        om_real dx[6] = {0, 0, 0, 0, 0, 0};
        const om_real y[3] = {z.x - f->b.x, z.y - f->b.y, z.z - f->b.z};
        if (rows(f, 3, AXIS, y, 3, r, NULL, dx)) {
            fold(f, dx);
            inc(&f->stats.rest_updates);
        }
        f->rest_s = OM_R(0.0);
        f->rest_sum = om_v3(OM_R(0.0), OM_R(0.0), OM_R(0.0));
    }
}

/*
 * First attitude from one accelerometer (and magnetometer) reading, the TRIAD solution of
 * om_quat_from_acc_mag written for this filter: tilt = the shortest rotation taking the
 * measured up u to the NED up (0,0,-1), q ~ [1 - u_z, -u_y, u_x, 0]; heading = the yaw
 * that turns the levelled field to north, or yaw 0 (ZYX) without a usable field.
 */
COLD static int try_init(om_mekf *f, const om_imu_sample *s, uint32_t *fl)
{
    om_attobs_vec a, mv;
    om_quat q;
    om_vec3 u, m = {OM_R(0.0), OM_R(0.0), OM_R(0.0)};
    om_real y, dip = OM_R(0.0);
    int mag_ok, head = 0;
    if (!(s->has & OM_HAS_ACC) || om_attobs_acc(&f->cfg->obs, s->acc_m_s2, &a) == OM_ATTOBS_INVALID) {
        return 0;
    }
    u = a.u;
    /* dip relative to the measured up, which is the up of the attitude set below */
    mag_ok = f->cfg->use_mag && (s->has & OM_HAS_MAG) &&
             om_attobs_mag(&f->cfg->obs, &f->field, s->mag_ut, u, &mv, &dip) == 0u;
    /* tilt: u to the NED up (0,0,-1), q ~ [1 - u_z, -u_y, u_x, 0] */
    q = arc(u, om_v3(OM_R(0.0), OM_R(0.0), OM_R(-1.0)));
    if (mag_ok) {
        m = rot(q, s->mag_ut); /* levelled field, NED */
        /* a field within 1e-3 of the vertical gives no heading (as om_quat_from_acc_mag) */
        head = m.x * m.x + m.y * m.y > OM_R(1e-6) * mv.norm * mv.norm;
    }
    /* no heading: the ZYX yaw of the tilt quaternion (its z is 0), atan2(2 (w z + x y),
     * 1 - 2 (y^2 + z^2)), turned back to 0 */
    if (!head) {
        m = om_v3(OM_R(1.0) - OM_R(2.0) * q.y * q.y, OM_R(2.0) * q.x * q.y, OM_R(0.0));
    }
    y = -om_atan2(m.y, m.x);
    q = yaw_turn(q, y);
    if (!om_isfinite(q.w + q.x + q.y + q.z)) {
        return 0;
    }
    f->q = q;
    f->state |= ST_INIT;
    if (head) {
        /* the heading of one reading carries its tilt's error through the dip: tan(dip)
         * times it, so its variance is p0^2 + tan^2(dip) p0^2 (a reading taken while the
         * device accelerates is off in tilt by up to p0 and more) */
        om_real sd = om_v3_dot(mv.u, u), c2 = OM_R(1.0) - sd * sd; /* -sin(dip) */
        if (c2 > OM_R(1e-3)) {
            widen(f->P, u, sd * sd / c2 * f->cfg->p0_att_rad * f->cfg->p0_att_rad); /* u: up, sensor frame */
        }
        f->state |= ST_HEAD;
        om_attobs_field_learn(&f->field, &f->cfg->obs, 0u, mv.norm, dip, OM_R(0.0), OM_R(0.0));
    }
    f->acc_lp = s->acc_m_s2;
    f->lp_age_s = OM_R(0.0);
    f->state |= ST_LP;
    *fl |= OM_MEKF_INIT;
    return 1;
}

om_status om_mekf_update(om_mekf *f, const om_imu_sample *s)
{
    uint32_t fl = 0u;
    om_real dt = OM_R(0.0);
    om_vec3 w;
    int has_g, has_a, has_m, acc_valid = 0, used = 0;
    om_real dx[6] = {0, 0, 0, 0, 0, 0};
    if (f == NULL || s == NULL || f->cfg == NULL) {
        return OM_E_ARG;
    }
    has_g = (s->has & OM_HAS_GYRO) != 0u;
    has_a = (s->has & OM_HAS_ACC) != 0u;
    has_m = f->cfg->use_mag && (s->has & OM_HAS_MAG) != 0u;
    /* |w_i| <= max is false for NaN too: no separate finiteness test */
    if (has_g && (!(om_fabs(s->gyro_rad_s.x) <= MAX_RATE_RAD_S) ||
                  !(om_fabs(s->gyro_rad_s.y) <= MAX_RATE_RAD_S) || !(om_fabs(s->gyro_rad_s.z) <= MAX_RATE_RAD_S))) {
        inc(&f->stats.input_rejected);
        f->flags = 0u;
        return OM_E_INPUT;
    }
    if (f->state & ST_TIME) {
        dt = (om_real)(uint32_t)(s->t_us - f->t_prev) * OM_R(1e-6);
        if (!(dt > OM_R(0.0)) || dt > f->cfg->max_dt_s) {
            f->t_prev = s->t_us;
            inc(&f->stats.input_rejected);
            f->flags = 0u;
            return OM_E_INPUT;
        }
    }
    f->t_prev = s->t_us;
    f->state |= ST_TIME;
    if (has_g) {
        f->gyro = s->gyro_rad_s;
        f->state |= ST_GYRO;
    }
    if (!(f->state & ST_INIT)) {
        f->flags = 0u;
        if (!try_init(f, s, &fl)) {
            f->flags = (uint16_t)fl;
            return OM_E_NODATA;
        }
        f->flags = (uint16_t)fl;
        return OM_OK;
    }
    f->flags = 0u; /* cov_reset() marks it during this update */
    if (dt > OM_R(0.0) && (f->state & ST_GYRO)) {
        w = om_v3_sub(f->gyro, f->b);
        propagate(f, w, dt);
        f->mag_dt_s += dt;
    }
    if (dt > OM_R(0.0) && f->acc_gap < 255u) {
        f->acc_gap++; /* one more step the next usable accelerometer reading stands for */
    }
    /* q stays within a few eps of unit through the propagation (|dq| = 1): the measurements
     * below use it as is, and the fold (or the line after it) normalises once per sample */
    if (has_a) {
        used = acc_update(f, s->acc_m_s2, dt, &fl, dx);
        if (fl & RELEVEL_NOW) {
            fl &= ~RELEVEL_NOW;
            relevel(f);
        }
        acc_valid = !(fl & OM_MEKF_ACC_REJECTED);
    }
    if (has_m && f->big_acc_s > OM_R(0.0) && finite3(s->mag_ut)) {
        /* tilt in doubt (accelerometer inconsistent): a levelled heading would be wrong */
        fl |= OM_MEKF_MAG_DISTURB;
    } else if (has_m) {
        if (used && dx[0] * dx[0] + dx[1] * dx[1] + dx[2] * dx[2] > RELIN_RAD2) {
            /* a large correction (convergence from a gross error): re-linearise before the
             * heading, whose prediction is not linear over such an angle */
            fold(f, dx);
        }
        used |= mag_update(f, s->mag_ut, &fl, dx);
    }
    if (used) {
        fold(f, dx); /* one multiplicative reset per sample */
    } else {
        f->q = om_quat_normalize(f->q);
    }
    if (has_g && dt > OM_R(0.0)) {
        rest_update(f, s, acc_valid, dt, &fl);
    }
    if (!condition(f->P)) {
        cov_reset(f);
    }
    fl |= f->flags;
    f->flags = (uint16_t)fl;
    if (fl & (OM_MEKF_ACC_REJECTED | OM_MEKF_ACC_GATED | OM_MEKF_ACC_NIS | OM_MEKF_MAG_REJECTED |
              OM_MEKF_MAG_DISTURB | OM_MEKF_MAG_NIS | OM_MEKF_MAG_DEGEN)) {
        return OM_PARTIAL;
    }
    return OM_OK;
}

om_quat om_mekf_get_quat(const om_mekf *f)
{
    if (f == NULL || f->cfg == NULL) {
        return om_quat_identity();
    }
    return frame_turn(f->q, f->cfg->frame);
}

om_vec3 om_mekf_get_bias(const om_mekf *f)
{
    return f == NULL ? om_v3(OM_R(0.0), OM_R(0.0), OM_R(0.0)) : f->b;
}

uint32_t om_mekf_get_flags(const om_mekf *f) { return f == NULL ? 0u : f->flags; }

om_mekf_stats om_mekf_get_stats(const om_mekf *f)
{
    om_mekf_stats z;
    if (f == NULL) {
        om_memset(&z, 0, sizeof z);
        return z;
    }
    return f->stats;
}

void om_mekf_get_cov(const om_mekf *f, om_real p[36])
{
    int i, j;
    if (f == NULL || p == NULL) {
        return;
    }
    for (i = 0; i < 6; i++) {
        for (j = 0; j < 6; j++) {
            p[i * 6 + j] = PE(f->P, i, j); /* IX is symmetric */
        }
    }
}

int om_mekf_initialized(const om_mekf *f) { return f != NULL && (f->state & ST_INIT) != 0u; }
