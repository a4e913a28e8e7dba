/* om_pf.c - particle filter on the GRP local attitude error and gyro bias; see om_pf.h.
 * References: Cheng & Crassidis 2010 (CC), Chang 2014 (arXiv:1411.6127), Gordon et al. 1993,
 * Arulampalam et al. 2002 (A), Liu & West 2001 (LW), Crassidis & Markley 2003 (GRP). */
#include "openmotion/om_pf.h"
#include "openmotion/om_still.h"
#include "openmotion/om_math.h"

#include <stddef.h>

#define GRP_MAX OM_R(3.9) /* |p| = 4 is 180 deg; 3.9 is 177 deg */

/* The update is split into phases that are not inlined into each other, so the stack is the
   deepest phase, not their sum (scratch lives in f->scr). */
#if defined(__GNUC__)
#define NOINLINE __attribute__((noinline))
#else
#define NOINLINE
#endif
/* Phases with one caller whose inlining shrinks the -Os image without deepening its stack
   beyond 512 B (`make size`, M4F and M0+): separate in speed builds, inlined when built for
   size. (recover is not: inlined it saves 12 B on the M4F but takes the M0+ stack to 552 B.) */
#if defined(__OPTIMIZE_SIZE__)
#define NOINLINE_O2
#else
#define NOINLINE_O2 NOINLINE
#endif

/* UNROLL(n) before a short fixed loop of the per-particle pass: unrolled in speed builds (GCC
   does not unroll them at -O2 and they cost ~8 % of the update), left a loop under -Os. */
#if defined(__GNUC__) && !defined(__clang__) && !defined(__OPTIMIZE_SIZE__) && __GNUC__ >= 8
#define OM_PF_PRAGMA(x) _Pragma(#x)
#define UNROLL(n) OM_PF_PRAGMA(GCC unroll n)
#else
#define UNROLL(n)
#endif

/* ---- small helpers ---------------------------------------------------------- */

/* GRP (a = 1, f = 4) -> unit quaternion, exact: ((16 - |p|^2), 8 p) / (16 + |p|^2) */
static om_quat grp_to_quat(const om_real p[3])
{
    om_real p2 = p[0] * p[0] + p[1] * p[1] + p[2] * p[2];
    om_real s = OM_R(1.0) / (OM_R(16.0) + p2);
    om_real k = OM_R(8.0) * s;
    return om_q((OM_R(16.0) - p2) * s, p[0] * k, p[1] * k, p[2] * k);
}

/* a (x) dq(p): a quaternion times a particle's GRP rotation, one out-of-line copy in -Os builds */
static OM_SIZE_NOINLINE om_quat mul_grp(om_quat a, const om_real p[3]) { return om_quat_mul(a, grp_to_quat(p)); }

/* unit quaternion -> GRP of its w >= 0 representative: p = 4 v / (1 + w) */
static OM_SIZE_NOINLINE void quat_to_grp(om_quat q, om_real p[3])
{
    om_real k;
    if (q.w < OM_R(0.0)) {
        q = om_q(-q.w, -q.x, -q.y, -q.z);
    }
    k = OM_R(4.0) / (OM_R(1.0) + q.w);
    p[0] = q.x * k;
    p[1] = q.y * k;
    p[2] = q.z * k;
}

/* exp(c/2) for a rotation vector c; series to 4th order below 0.1 rad (error < 1e-11).
   Larger angles: om_quat_from_rotvec (sin, cos); built for size, instead c is halved k times
   to below 0.1 rad, the series taken and squared back k times, (w, v)^2 = (w^2 - |v|^2, 2 w v),
   and normalised: no om_quat_from_rotvec (172 bytes) and no sinf/cosf (~4 KB of libm) in the
   image; the angle error stays ~1e-7 of the angle (each squaring doubles the angle and its
   error alike). The halving is capped and a NaN stays NaN (the update's finiteness check
   catches it), as through om_quat_from_rotvec. */
#if defined(__OPTIMIZE_SIZE__)
/* scalars and an array, not om_quat temporaries: GCC -Os reserves dead stack slots for those */
static OM_NOINLINE void dq_pow(om_real q[4], om_real cx, om_real cy, om_real cz)
{
    om_real t2 = cx * cx + cy * cy + cz * cz, s, h = OM_R(1.0), w, n;
    unsigned k = 0u, j;
    for (; !(t2 < OM_R(0.01)) && k < 64u; k++) {
        h *= OM_R(0.5);
        t2 *= OM_R(0.25);
    }
    s = h * (OM_R(0.5) - t2 * (OM_R(1.0) / OM_R(48.0) - t2 * (OM_R(1.0) / OM_R(3840.0))));
    w = OM_R(1.0) - t2 * (OM_R(0.125) - t2 * (OM_R(1.0) / OM_R(384.0)));
    /* (w, s c)^2 = (w^2 - s^2 |c|^2, 2 w s c): only w and the scale s of c change */
    t2 = cx * cx + cy * cy + cz * cz;
    for (j = 0; j < k; j++) {
        n = w * w - s * s * t2;
        s *= OM_R(2.0) * w;
        w = n;
    }
    n = k != 0u ? OM_R(1.0) / om_sqrt(w * w + s * s * t2) : OM_R(1.0);
    s *= n;
    q[0] = w * n;
    q[1] = cx * s;
    q[2] = cy * s;
    q[3] = cz * s;
}

static om_quat dq_small(om_vec3 c)
{
    om_real q[4];
    dq_pow(q, c.x, c.y, c.z);
    return om_q(q[0], q[1], q[2], q[3]);
}
#else
static om_quat dq_small(om_vec3 c)
{
    om_real t2 = om_v3_dot(c, c);
    om_real s;
    if (!(t2 < OM_R(0.01))) {
        return om_quat_from_rotvec(c);
    }
    s = OM_R(0.5) - t2 * (OM_R(1.0) / OM_R(48.0) - t2 * (OM_R(1.0) / OM_R(3840.0)));
    return om_q(OM_R(1.0) - t2 * (OM_R(0.125) - t2 * (OM_R(1.0) / OM_R(384.0))), c.x * s, c.y * s, c.z * s);
}
#endif

/* Nominal step rotation exp(c/2): om_quat_from_rotvec, or dq_small when built for size. */
#if defined(__OPTIMIZE_SIZE__)
#define STEP_ROTATION(c) dq_small(c)
#else
#define STEP_ROTATION(c) om_quat_from_rotvec(c)
#endif

/* the weighted sums of om_pf_scratch.sum after the 16 moments */
#define SUM_S0 16u /* sum w */
#define SUM_S2 17u /* sum w^2 */

/* row and column of the packed symmetric 3x3 {00, 01, 02, 11, 12, 22} */
static const uint8_t SYM_I[6] = {0u, 0u, 0u, 1u, 1u, 2u};
static const uint8_t SYM_J[6] = {0u, 1u, 2u, 1u, 2u, 2u};

/* the GRP chart ends at |p| = 4 (180 deg): keep |p| <= GRP_MAX */
static void clamp_grp(om_real p[3])
{
    om_real m = om_sqrt(p[0] * p[0] + p[1] * p[1] + p[2] * p[2]);
    if (m > GRP_MAX) {
        om_real s = GRP_MAX / m;
        p[0] *= s;
        p[1] *= s;
        p[2] *= s;
    }
}

/* The bias random walk is drawn in blocks of this duration with the block's variance
   sigma_b^2 T (the bias law at block ends is exact; within a block the attitude effect of the
   deferred increment, < sigma_b sqrt(T) T / 2 ~ 2e-7 rad at the defaults, is far below the
   attitude noise). Halves the normal draws per particle and step. */
#define BRW_BLOCK_S OM_R(0.1)

/* a^T P b for the packed symmetric P {00, 01, 02, 11, 12, 22} */
static om_real quad3(const om_real P[6], om_vec3 a, om_vec3 b)
{
    return a.x * (P[0] * b.x + P[1] * b.y + P[2] * b.z) + a.y * (P[1] * b.x + P[3] * b.y + P[4] * b.z) +
           a.z * (P[2] * b.x + P[4] * b.y + P[5] * b.z);
}

static void inc(uint32_t *c)
{
    if (*c != 0xFFFFFFFFu) {
        (*c)++;
    }
}

/* Davenport's K for r . R(q) b with q = (w, v) Hamilton: r.Rb = q^T K q,
 * K = [[r.b, (b x r)^T], [b x r, r b^T + b r^T - (r.b) I]]; packed as k[10] =
 * {K00, K01, K02, K03, K11, K12, K13, K22, K23, K33}, accumulated with weight kappa. */
static void k_add(om_real k[10], om_vec3 r, om_vec3 b, om_real kappa)
{
    om_real rb = om_v3_dot(r, b);
    om_vec3 c = om_v3_scale(om_v3_cross(b, r), kappa);
    k[0] += kappa * rb;
    k[1] += c.x;
    k[2] += c.y;
    k[3] += c.z;
    k[4] += kappa * (OM_R(2.0) * r.x * b.x - rb);
    k[5] += kappa * (r.x * b.y + b.x * r.y);
    k[6] += kappa * (r.x * b.z + b.x * r.z);
    k[7] += kappa * (OM_R(2.0) * r.y * b.y - rb);
    k[8] += kappa * (r.y * b.z + b.y * r.z);
    k[9] += kappa * (OM_R(2.0) * r.z * b.z - rb);
}

/* canonical (w >= 0) unit quaternion of a (x) b */
static OM_SIZE_NOINLINE om_quat mul_unit(om_quat a, om_quat b)
{
    return om_quat_canonical(om_quat_normalize(om_quat_mul(a, b)));
}

/* The sensor-to-NED rotation of om_math.h, one out-of-line copy in -Os builds. */
static OM_SIZE_NOINLINE om_vec3 rotate(om_quat q, om_vec3 v) { return om_quat_rotate(q, v); }

static om_real k_form(const om_real k[10], om_quat q)
{
    return q.w * (k[0] * q.w + OM_R(2.0) * (k[1] * q.x + k[2] * q.y + k[3] * q.z)) +
           q.x * (k[4] * q.x + OM_R(2.0) * (k[5] * q.y + k[6] * q.z)) +
           q.y * (k[7] * q.y + OM_R(2.0) * k[8] * q.z) + q.z * k[9] * q.z;
}

/* ---- cloud drawing ---------------------------------------------------------- */

/* Draws the cloud around f->q (spread sig_att per axis, bias around `bias`). */
static NOINLINE void draw_cloud(om_pf *f, om_real sig_att, om_vec3 bias)
{
    uint32_t i, k;
    const om_real mean[6] = {OM_R(0.0), OM_R(0.0), OM_R(0.0), bias.x, bias.y, bias.z};
    for (i = 0; i < f->n; i++) {
        om_pf_particle *p = &f->part[i];
        for (k = 0; k < 6u; k++) {
            p->x[k] = mean[k] + om_rng_normal(&f->rng) * (k < 3u ? sig_att : f->cfg.sigma_bias0_rad_s);
        }
        clamp_grp(p->x);
        p->lw = OM_R(0.0);
    }
    f->lw_off = om_log((om_real)f->n);
    f->neff = (om_real)f->n;
    f->pend = om_quat_identity();
    f->bias = bias;
    for (k = 0; k < 6u; k++) {
        f->patt[k] = SYM_I[k] == SYM_J[k] ? sig_att * sig_att : OM_R(0.0);
    }
    f->nis_reject_s = OM_R(0.0);
}

/* k > 1 modes (NED, mode[0] == f->q): particle i of the drawn cloud is moved to mode i mod k,
   p_i = GRP(q^* (x) mode_j (x) dq(p_i)), the w >= 0 representative, so |p| <= 4 (180 deg) holds
   without a clamp; patt becomes the cloud's second moment about the reference (wide: the
   innovation gates let every mode meet the evidence). */
static void spread_modes(om_pf *f, const om_quat *mode, uint32_t k)
{
    uint32_t i, j;
    om_real *sp = f->patt;
    for (j = 0; j < 6u; j++) {
        sp[j] = OM_R(0.0);
    }
    for (i = 0; i < f->n; i++) {
        om_pf_particle *p = &f->part[i];
        om_quat d = mul_grp(om_quat_mul(om_quat_conj(f->q), mode[i % k]), p->x);
        quat_to_grp(om_quat_normalize(d), p->x);
        for (j = 0; j < 6u; j++) {
            sp[j] += p->x[SYM_I[j]] * p->x[SYM_J[j]];
        }
    }
    for (j = 0; j < 6u; j++) {
        sp[j] /= (om_real)f->n;
    }
}

/* The tilt of q corrected to a gravity reading (up_body, unit, body frame) by the shortest
   rotation in the earth frame, which turns about a horizontal axis and so keeps the heading:
   a (x) q with a = (1 + v.t, v x t) normalised, v = R(q) up_body, t = NED up (0, 0, -1). */
static NOINLINE om_quat tilt_align(om_quat q, om_vec3 up_body)
{
    om_vec3 v = rotate(q, up_body);
    om_quat a = om_q(OM_R(1.0) - v.z, -v.y, v.x, OM_R(0.0));
    if (!(a.w > OM_R(1e-6))) {
        a = om_q(OM_R(0.0), OM_R(1.0), OM_R(0.0), OM_R(0.0)); /* upside down: any horizontal half turn */
    }
    return mul_unit(om_quat_normalize(a), q);
}

static void reinit(om_pf *f)
{
    draw_cloud(f, f->cfg.sigma_reinit_rad, f->bias);
    inc(&f->stats.reinits);
    f->flags |= OM_PF_REINIT;
}

/* ---- configuration ------------------------------------------------------------ */

/* The om_real members max_dt_s .. roughen_tilt_h, in declaration order, must be finite and
   >= 0; those in CFG_POS strictly > 0; reinit_loglik (CFG_NEG) strictly < 0. Upper bounds below. */
#define CFG_NREAL 21u
#define CFG_NEG (1u << 9)
#define CFG_POS (1u << 0 | 1u << 1 | 1u << 4 | 1u << 6 | 1u << 7 | CFG_NEG | 1u << 17 | 1u << 18 | 1u << 19)
typedef char cfg_reals_are_contiguous[(offsetof(om_pf_config, roughen_tilt_h) - offsetof(om_pf_config, max_dt_s) ==
                                       (CFG_NREAL - 1u) * sizeof(om_real) &&
                                       offsetof(om_pf_config, reinit_loglik) - offsetof(om_pf_config, max_dt_s) ==
                                           9u * sizeof(om_real))
                                          ? 1
                                          : -1];

static om_status check_config(const om_pf_config *c)
{
    const char *base = (const char *)c + offsetof(om_pf_config, max_dt_s);
    unsigned i;
    if ((unsigned)c->frame > (unsigned)OM_FRAME_ENU || (unsigned)c->use_mag > 1u) {
        return OM_E_ARG;
    }
    for (i = 0; i < CFG_NREAL; i++) {
        om_real x = *(const om_real *)(const void *)(base + i * sizeof(om_real));
        if ((CFG_NEG >> i) & 1u) {
            x = -x;
        }
        if (!om_isfinite(x) || x < OM_R(0.0) || (((CFG_POS >> i) & 1u) && !(x > OM_R(0.0)))) {
            return OM_E_ARG;
        }
    }
    if (c->resample_frac > OM_R(1.0) || !(c->roughen_h < OM_R(1.0)) || !(c->roughen_tilt_h < OM_R(1.0)) ||
        !(c->mag_outlier_prob < OM_R(1.0))) {
        return OM_E_ARG;
    }
    return om_attobs_config_check(&c->obs);
}

om_status om_pf_init(om_pf *f, const om_pf_config *cfg, om_pf_particle *particles, size_t n)
{
    if (f == NULL || cfg == NULL || particles == NULL || n < OM_PF_MIN_N || n > OM_PF_MAX_N) {
        return OM_E_ARG;
    }
    if (check_config(cfg) != OM_OK) {
        return OM_E_ARG;
    }
    f->cfg = *cfg;
    f->part = particles;
    f->n = (uint32_t)n;
    om_pf_reset(f);
    return OM_OK;
}

void om_pf_reset(om_pf *f)
{
    if (f == NULL) {
        return;
    }
    /* everything after the buffer binding: 0 (0.0 in IEEE 754; counters, flags, field, sums) */
    om_memset(&f->rng, 0, sizeof(*f) - offsetof(om_pf, rng));
    om_rng_seed(&f->rng, (uint64_t)f->cfg.seed);
    f->q = om_quat_identity();
    f->pend = f->q;
    f->neff = (om_real)f->n;
}

om_status om_pf_set_quat(om_pf *f, om_quat q) { return om_pf_set_modes(f, &q, 1u); }

om_status om_pf_set_modes(om_pf *f, const om_quat *modes, size_t k)
{
    om_quat m[OM_PF_MAX_MODES];
    size_t j;
    if (f == NULL || f->part == NULL || modes == NULL || k < 1u || k > OM_PF_MAX_MODES || k > f->n) {
        return OM_E_ARG;
    }
    for (j = 0; j < k; j++) {
        /* a non-finite component makes the squared norm NaN or Inf */
        om_real n2 = om_quat_dot(modes[j], modes[j]);
        if (!om_isfinite(n2) || !(n2 > OM_R(1e-12))) {
            return OM_E_ARG;
        }
        m[j] = om_quat_canonical(om_quat_normalize(om_quat_to_ned(om_quat_normalize(modes[j]), f->cfg.frame)));
    }
    f->q = m[0];
    draw_cloud(f, f->cfg.sigma_att0_rad, f->bias);
    if (k > 1u) {
        spread_modes(f, m, (uint32_t)k);
    }
    f->initialised = 1u;
    f->have_t = 0u;
    f->have_lp = 0u;
    f->head_ok = 1u; /* the caller's heading (or headings) */
    return OM_OK;
}

/* ---- resampling ------------------------------------------------------------------ */

/* Systematic resampling (A, alg. 2) in place, then Liu-West shrink + jitter (LW sec. 3). */
static NOINLINE void resample(om_pf *f, const om_real pbar[3])
{
    uint32_t i, j, n = f->n, dst;
    om_real *c = f->scr.c, *l = f->scr.l, cum, u0, nn = (om_real)n, h = f->cfg.roughen_h;
    om_real a = om_sqrt(OM_R(1.0) - h * h), ht = f->cfg.roughen_tilt_h;
    om_real at = om_sqrt(OM_R(1.0) - ht * ht);
    const om_vec3 up = om_attobs_up(f->scr.qp);
    const om_real uu[3] = {up.x, up.y, up.z};
    om_real xb[6];
    int r, k, m;
    uint32_t prev = 0u;

    xb[0] = pbar[0]; xb[1] = pbar[1]; xb[2] = pbar[2];
    xb[3] = f->bias.x; xb[4] = f->bias.y; xb[5] = f->bias.z;
    for (k = 0; k < 21; k++) {
        c[k] = OM_R(0.0);
    }
    /* weighted covariance of (p, b) before resampling, lower triangle row-major */
    for (i = 0; i < n; i++) {
        om_pf_particle *p = &f->part[i];
        om_real w = om_exp(p->lw - f->lw_off);
        om_real x[6];
        for (r = 0; r < 6; r++) {
            x[r] = p->x[r] - xb[r];
        }
        for (r = 0, k = 0; r < 6; r++) {
            om_real wx = w * x[r];
            for (m = 0; m <= r; m++, k++) {
                c[k] += wx * x[m];
            }
        }
    }
    /* Cholesky C = L L^T; a non-positive pivot (a collapsed direction) gets a zero column */
    for (r = 0; r < 6; r++) {
        for (m = 0; m <= r; m++) {
            om_real s = c[r * (r + 1) / 2 + m];
            for (k = 0; k < m; k++) {
                s -= l[r * (r + 1) / 2 + k] * l[m * (m + 1) / 2 + k];
            }
            if (r == m) {
                l[r * (r + 1) / 2 + m] = (s > OM_R(0.0) && om_isfinite(s)) ? om_sqrt(s) : OM_R(0.0);
            } else {
                om_real d = l[m * (m + 1) / 2 + m];
                l[r * (r + 1) / 2 + m] = d > OM_R(0.0) ? s / d : OM_R(0.0);
            }
        }
    }
    /* copy counts n_i = #{j : (u0 + j)/N in [C_{i-1}, C_i)}, stored in lw */
    u0 = om_rng_uniform(&f->rng);
    cum = OM_R(0.0);
    for (i = 0; i < n; i++) {
        om_pf_particle *p = &f->part[i];
        om_real x;
        uint32_t below;
        cum += om_exp(p->lw - f->lw_off);
        x = i + 1u == n ? nn - u0 : cum * nn - u0;
        below = x > OM_R(0.0) ? (uint32_t)(-om_floor(-x)) : 0u;
        if (below > n || i + 1u == n) {
            below = n;
        }
        if (below < prev) {
            below = prev;
        }
        p->lw = (om_real)(below - prev);
        prev = below;
    }
    /* in place: particles with count 0 are overwritten by the extra copies of those with count > 1 */
    dst = 0u;
    for (i = 0; i < n; i++) {
        uint32_t cnt = (uint32_t)f->part[i].lw;
        for (j = 1u; j < cnt; j++) {
            while (dst < n && f->part[dst].lw != OM_R(0.0)) {
                dst++;
            }
            if (dst >= n) {
                break;
            }
            f->part[dst] = f->part[i];
            f->part[dst].lw = OM_R(1.0);
        }
    }
    /* Liu-West kernel: x <- a x + (1 - a) xbar + h L eps keeps mean and covariance. The
       bandwidth differs between the heading direction and the tilt plane (see om_pf.h,
       roughen_tilt_h): a wide kernel there keeps the bias diversity that lets the cloud follow
       the gravity evidence; about the vertical, where the heading is often unobserved
       (magnetometer gated), a narrow one keeps the estimate from diffusing. */
    for (i = 0; i < n; i++) {
        om_pf_particle *p = &f->part[i];
        om_real e[6], *d = p->x;
        for (k = 0; k < 6; k++) {
            e[k] = om_rng_normal(&f->rng);
        }
        /* e <- L e in place (row r reads e[0..r]: last row first) and x <- x - xbar, so that the
           kernel needs no further arrays on the stack */
        for (r = 5; r >= 0; r--) {
            om_real j6 = OM_R(0.0);
            for (m = 0; m <= r; m++) {
                j6 += l[r * (r + 1) / 2 + m] * e[m];
            }
            e[r] = j6;
            d[r] -= xb[r];
        }
        /* split along the body-frame vertical u: heading part (h, a), tilt plane (ht, at),
           for the attitude error and for the bias alike */
        for (k = 0; k < 6; k += 3) {
            om_real du = d[k] * uu[0] + d[k + 1] * uu[1] + d[k + 2] * uu[2];
            om_real ju = e[k] * uu[0] + e[k + 1] * uu[1] + e[k + 2] * uu[2];
            for (r = 0; r < 3; r++) {
                d[k + r] = xb[k + r] + at * (d[k + r] - du * uu[r]) + ht * (e[k + r] - ju * uu[r]) +
                           (a * du + h * ju) * uu[r];
            }
        }
        clamp_grp(p->x);
        p->lw = OM_R(0.0);
    }
    f->lw_off = om_log(nn);
    inc(&f->stats.resamples);
    f->flags |= OM_PF_RESAMPLED;
}

/* ---- update -------------------------------------------------------------------------- */

/* The field's magnitude and dip from the first reading (separate frame: see first_sample). */
static NOINLINE_O2 void learn_first_field(om_pf *f, om_vec3 mag)
{
    om_real dip;
    om_attobs_vec mv;
    uint32_t fl = om_attobs_mag(&f->cfg.obs, &f->field, mag, om_attobs_up(f->q), &mv, &dip);
    om_attobs_field_learn(&f->field, &f->cfg.obs, fl, mv.norm, dip, OM_R(0.0), f->cfg.mag_relearn_s);
}

/* First usable sample: attitude from gravity (and the field when 9D), cloud around it. */
static NOINLINE om_status first_sample(om_pf *f, const om_imu_sample *s, int has_acc, int has_mag)
{
    const om_pf_config *cfg = &f->cfg;
    om_quat q0;
    if (!has_acc || !om_attobs_valid(s->acc_m_s2)) {
        f->flags = has_acc ? OM_PF_ACC_INVALID : 0u;
        return OM_E_NODATA;
    }
    /* 9D without a magnetometer reading (one that starts late, or is withheld until an
       on-board calibration commits): tilt from gravity now, the heading from the first
       reading (take_heading) */
    if (om_quat_from_acc_mag(s->acc_m_s2, has_mag ? &s->mag_ut : NULL, &q0) != OM_OK) {
        f->flags = has_mag ? OM_PF_MAG_INVALID : 0u;
        return OM_E_NODATA;
    }
    f->q = om_quat_canonical(q0);
    draw_cloud(f, cfg->sigma_att0_rad, om_v3(OM_R(0.0), OM_R(0.0), OM_R(0.0)));
    if (has_mag) {
        learn_first_field(f, s->mag_ut);
        f->head_ok = 1u;
    }
    if ((s->has & OM_HAS_GYRO) != 0u) {
        f->last_gyro = s->gyro_rad_s;
        f->have_gyro = 1u;
    }
    f->initialised = 1u;
    f->have_t = 1u;
    f->t_prev = s->t_us;
    f->mag_dt_s = OM_R(0.0);
    f->acc_dt_s = OM_R(0.0);
    f->acc_lp = rotate(f->q, s->acc_m_s2);
    f->have_lp = 1u;
    f->lp_age_s = OM_R(0.0);
    f->acc_rest_lp = s->acc_m_s2;
    om_still_start(&f->still, &f->last_gyro);
    f->flags = OM_PF_INITIALISED;
    return OM_OK;
}

/* Nominal propagation q- = q (x) exp((omega - b) dt / 2); the particles' chart change
   L = exp(-a/2) (x) pend^*; this step's noise levels. dw2 = |gyro - previous gyro|^2
   (0 without a previous reading). */
static NOINLINE void predict(om_pf *f, om_vec3 gyro, om_real dt, om_real dw2)
{
    const om_pf_config *cfg = &f->cfg;
    om_pf_scratch *w = &f->scr;
    om_quat da = STEP_ROTATION(om_v3_scale(om_v3_sub(gyro, f->bias), dt));
    om_real wn = cfg->gyro_scale_noise_rthz * om_v3_norm(gyro), qn;
    w->qp = om_quat_normalize(om_quat_mul(f->q, da));
    w->lq = om_quat_mul(om_quat_conj(da), om_quat_conj(f->pend));
    {
        /* + the integration error of the held rate: the rate moves by dw over the step, so
         * holding one reading for dt misses a rotation of about dw dt / 2, i.e. a variance
         * |dw|^2 dt^2 / 12 per axis, of which the gyro's own white noise (|dw|^2 = 6 g^2 / dt
         * on average for density g) is already in g^2 dt. It vanishes as dt -> 0 (|dw| ~ dt)
         * and is what a lower sample rate adds: BROAD decimated to 95 / 48 Hz, mean 3.72 /
         * 5.37 deg without it, 2.48 / 3.24 with; at the native 286 Hz 2.79 -> 2.30 */
        om_real g2 = cfg->gyro_noise_rad_s_rthz * cfg->gyro_noise_rad_s_rthz;
        om_real ex = dw2 * dt - OM_R(6.0) * g2;
        w->sg = om_sqrt((g2 + wn * wn) * dt + (ex > OM_R(0.0) ? ex : OM_R(0.0)) * dt * (OM_R(1.0) / OM_R(12.0)));
    }
    f->brw_s += dt;
    w->sb = OM_R(0.0);
    if (f->brw_s >= BRW_BLOCK_S) {
        w->sb = cfg->bias_rw_rad_s2_rthz * om_sqrt(f->brw_s);
        f->brw_s = OM_R(0.0);
    }
    f->mag_dt_s += dt;
    f->acc_dt_s += dt;
    /* predicted attitude-error covariance for the innovation gates: cloud + gyro noise */
    qn = w->sg * w->sg;
    f->patt[0] += qn; f->patt[3] += qn; f->patt[5] += qn;
}

/* An innovation-gate result fl of one sensor. A run of rejections longer than nis_lockout_s
   (*run_s, advanced by dt) means the cloud, not the reading, is wrong: the gate is bypassed
   (the reading used, scr.bypass set: the cloud is redrawn) until a reading passes it again. */
static OM_SIZE_NOINLINE uint32_t lockout(om_pf *f, uint32_t fl, om_real *run_s, om_real dt)
{
    if (fl == 0u) {
        *run_s = OM_R(0.0);
        return 0u;
    }
    *run_s += dt;
    if (f->cfg.nis_lockout_s > OM_R(0.0) && *run_s > f->cfg.nis_lockout_s) {
        f->scr.bypass = 1u;
        return 0u;
    }
    return fl;
}

/* Accelerometer: validity, earth-frame low-pass, |a| gate, 2-dof innovation gate; adds its
   K to scr.k. Returns the reading's OM_ATTOBS_* flags (0: used). */
static NOINLINE uint32_t observe_acc(om_pf *f, const om_imu_sample *s, om_vec3 up)
{
    const om_pf_config *cfg = &f->cfg;
    om_pf_scratch *w = &f->scr;
    om_attobs_vec av;
    uint32_t afl = om_attobs_acc(&cfg->obs, s->acc_m_s2, &av);
    /* multi-rate: the reading stands for the time since the last usable one (acc_dt_s) in
     * units of this step, 1 at the full rate: its likelihood carries that many steps'
     * information, the same per second at any accelerometer rate (as om_mekf/om_usque) */
    om_real ia = f->acc_dt_s, share = w->dt > OM_R(0.0) ? ia / w->dt : OM_R(1.0);
    if ((afl & OM_ATTOBS_INVALID) == 0u) {
        f->acc_dt_s = OM_R(0.0);
    }
    if ((afl & OM_ATTOBS_INVALID) == 0u && cfg->acc_lp_tau_s > OM_R(0.0)) {
        /* earth-frame low-pass (VQF): linear acceleration averages out in NED, gravity does not */
        om_vec3 ae = rotate(w->qp, s->acc_m_s2);
        if (!f->have_lp) {
            f->acc_lp = ae;
            f->have_lp = 1u;
            f->lp_age_s = OM_R(0.0);
        } else {
            /* a running mean until it is acc_lp_tau_s old, then the first-order low-pass */
            om_real al = om_attobs_lp_gain(&f->lp_age_s, ia, cfg->acc_lp_tau_s);
            f->acc_lp = om_v3_add(f->acc_lp, om_v3_scale(om_v3_sub(ae, f->acc_lp), al));
        }
        afl = om_attobs_acc(&cfg->obs, rotate(om_quat_conj(w->qp), f->acc_lp), &av);
    }
    if (afl == 0u && cfg->acc_nis_gate > OM_R(0.0)) {
        om_vec3 e1, e2, h1, h2;
        const om_real *P = f->patt;
        om_real s00, s01, s11;
        om_attobs_acc_basis(up, &e1, &e2);
        h1 = om_v3_cross(e1, up);
        h2 = om_v3_cross(e2, up);
        /* S = H P H^T + var I, P packed {00,01,02,11,12,22} */
        s00 = quad3(P, h1, h1) + av.var;
        s01 = quad3(P, h1, h2);
        s11 = quad3(P, h2, h2) + av.var;
        afl = lockout(f, om_attobs_nis_gate(om_attobs_nis2(om_v3_dot(e1, av.u), om_v3_dot(e2, av.u), s00, s01, s11),
                                            cfg->acc_nis_gate),
                      &f->nis_reject_s, ia);
    }
    if (afl == 0u) {
        w->kacc = share / av.var;
        k_add(w->k, up, av.u, w->kacc);
        w->acc_u = av.u;
        w->use_acc = 1u;
    }
    return afl;
}

/* Magnetometer: validity, field gates, heading-only observation, 1-dof innovation gate; adds
   its K to scr.k (or scr.kk for the mixture likelihood). Returns its OM_ATTOBS_* flags. */
static NOINLINE uint32_t observe_mag(om_pf *f, const om_imu_sample *s, om_vec3 up)
{
    const om_pf_config *cfg = &f->cfg;
    om_pf_scratch *w = &f->scr;
    om_real dip = OM_R(0.0);
    om_attobs_heading hd;
    om_attobs_vec mv;
    om_vec3 down = om_v3_scale(up, OM_R(-1.0));
    uint32_t mfl = om_attobs_mag(&cfg->obs, &f->field, s->mag_ut, up, &mv, &dip);
    f->mag_gap_s = f->mag_dt_s;
    if ((mfl & OM_ATTOBS_INVALID) == 0u) {
        /* at rest any disturbance is steady: its time does not count towards re-learning */
        om_attobs_field_learn(&f->field, &cfg->obs, mfl, mv.norm, dip,
                              mfl != 0u && f->still.rest_s >= cfg->rest_time_s ? OM_R(0.0) : f->mag_dt_s,
                              cfg->mag_relearn_s);
        f->mag_dt_s = OM_R(0.0);
    }
    if (mfl == 0u) {
        const om_real *P = f->patt;
        om_real pdd = quad3(P, down, down);
        om_real tilt = OM_R(0.5) * (P[0] + P[3] + P[5] - pdd);
        om_real ns = om_attobs_mag_var_scale(&cfg->obs, f->mag_gap_s, cfg->max_dt_s);
        if (om_attobs_mag_heading(&cfg->obs, w->qp, s->mag_ut, tilt, ns, &hd) != OM_OK) {
            mfl = OM_ATTOBS_DEGEN;
        } else if (cfg->mag_nis_gate > OM_R(0.0)) {
            mfl = lockout(f, om_attobs_nis_gate(om_attobs_nis_scalar(hd.y_rad, pdd + hd.var_rad2), cfg->mag_nis_gate),
                          &f->mag_nis_reject_s, f->mag_gap_s);
        }
    }
    if (mfl == 0u) {
        /* heading only: horizontal part of m in the nominal frame against north */
        om_vec3 mh = om_v3_sub(s->mag_ut, om_v3_scale(down, om_v3_dot(s->mag_ut, down)));
        om_real n2 = om_v3_dot(mh, mh);
        if (om_isfinite(n2) && n2 > OM_R(0.0)) {
            /* north in the sensor frame, R^T (1,0,0): the first row of om_quat_to_mat */
            om_quat q = om_quat_normalize(w->qp);
            om_vec3 north = om_v3(OM_R(1.0) - OM_R(2.0) * (q.y * q.y + q.z * q.z), OM_R(2.0) * (q.x * q.y - q.w * q.z),
                                  OM_R(2.0) * (q.x * q.z + q.w * q.y));
            if (cfg->mag_outlier_prob > OM_R(0.0)) {
                /* (1-eps) N(psi; 0, var) + eps / (2 pi), relative to the Gaussian's peak */
                w->mix = cfg->mag_outlier_prob / (OM_R(1.0) - cfg->mag_outlier_prob) *
                         om_sqrt(hd.var_rad2 / (OM_R(2.0) * OM_PI));
            }
            {
                /* A likelihood of the heading error alone. r.R(d)b of the north pair falls by
                   the rotation perpendicular to north, i.e. heading and the tilt about east
                   alike: it would tell the cloud the tilt is the nominal one, shrinking its
                   tilt spread without any tilt evidence (the spread the gravity innovation
                   gate works from). North + east - down pairs: for an error rotation R,
                   tr R - 2 d.Rd = 2 cos(psi) - 1 for a pure heading error psi and 1 for any
                   pure tilt, so with weights kappa / 2 (the down pair negative) the form
                   relative to its perfect fit (kappa / 2, w->kmag) is kappa (cos psi - 1),
                   the north pair's for heading, and flat in tilt. */
                om_real *kt = cfg->mag_outlier_prob > OM_R(0.0) ? w->kk : w->k, hk = OM_R(0.5) / hd.var_rad2;
                om_vec3 mu = om_v3_scale(mh, OM_R(1.0) / om_sqrt(n2));
                k_add(kt, north, mu, hk);
                k_add(kt, om_v3_cross(down, north), om_v3_cross(down, mu), hk);
                k_add(kt, down, down, -hk);
                w->kmag = hk;
            }
            w->use_mag = 1u;
        } else {
            mfl = OM_ATTOBS_DEGEN;
        }
    }
    return mfl;
}

/* One pass: propagate each particle exactly (CC eq. 20-22 with the bootstrap proposal), weight
   it, accumulate the weighted sums for the mean (reference reset) and covariance. */
static NOINLINE void weigh(om_pf *f, om_vec3 gyro)
{
    om_pf_scratch *w = &f->scr;
    const om_real dt = w->dt, sg = w->sg, sb = w->sb, krest = w->krest, kmag = w->kmag, mix = w->mix;
    const om_real lw_off = f->lw_off, kacc = w->kacc;
    const int obs = w->use_acc || w->use_mag;
    const om_quat lq = w->lq;
    const om_real g[3] = {gyro.x, gyro.y, gyro.z};
    om_real s0 = OM_R(0.0), s2 = OM_R(0.0), lwmax = OM_R(-1e30);
    om_real *sum = w->sum;
    uint32_t i, j;
    om_memset(sum, 0, 16u * sizeof(om_real));
    for (i = 0; i < f->n; i++) {
        om_pf_particle *p = &f->part[i];
        om_real *b = p->x + 3;
        om_real c[3], dv[4];
        om_quat d = mul_grp(lq, p->x);
        om_real wi, lw = p->lw - lw_off;
        UNROLL(3)
        for (j = 0; j < 3u; j++) {
            c[j] = (g[j] - b[j]) * dt + om_rng_normal(&f->rng) * sg;
        }
        d = om_quat_mul(d, dq_small(om_v3(c[0], c[1], c[2])));
        if (d.w < OM_R(0.0)) {
            d = om_q(-d.w, -d.x, -d.y, -d.z);
        }
        if (sb > OM_R(0.0)) {
            UNROLL(3)
            for (j = 0; j < 3u; j++) {
                b[j] += om_rng_normal(&f->rng) * sb;
            }
        }
        if (krest > OM_R(0.0)) {
            /* zero-rate likelihood against the rest's last learned block mean z (detect_rest):
               z = b + N(0, rest_sigma^2 / dt) for this reading */
            om_real e2 = OM_R(0.0);
            UNROLL(3)
            for (j = 0; j < 3u; j++) {
                e2 += (f->zr[j] - b[j]) * (f->zr[j] - b[j]);
            }
            lw -= krest * e2;
        }
        if (obs) {
            /* log-likelihood relative to a perfect fit: r.Rb - 1 <= 0 per observation */
            lw += k_form(w->k, d) - kacc - (mix > OM_R(0.0) ? OM_R(0.0) : kmag);
            if (mix > OM_R(0.0)) {
                lw += om_log(om_exp(k_form(w->kk, d) - kmag) + mix);
            }
        }
        if (lw > lwmax) {
            lwmax = lw;
        }
        p->lw = lw;
        wi = om_exp(lw);
        quat_to_grp(d, p->x);
        s0 += wi;
        s2 += wi * wi;
        dv[0] = d.w; dv[1] = d.x; dv[2] = d.y; dv[3] = d.z;
        UNROLL(4)
        for (j = 0; j < 4u; j++) {
            sum[j] += wi * dv[j];
        }
        UNROLL(6)
        for (j = 0; j < 6u; j++) {
            sum[4u + j] += wi * p->x[j < 3u ? j + 3u : j - 3u]; /* bias, then p */
            sum[10u + j] += wi * p->x[SYM_I[j]] * p->x[SYM_J[j]];
        }
    }
    sum[SUM_S0] = s0;
    sum[SUM_S2] = s2;
    w->lwmax = lwmax;
}

/* The estimate changed from q_old to f->q by more than a correction (a re-levelling, a mode
   jump): the earth-frame low-pass holds specific force seen through q_old. Its vector in the
   sensor frame now, the averaged gravity evidence, is kept: re-expressed through f->q (with
   its age) rather than restarted from one reading, which in motion is off by the linear
   acceleration. */
static void keep_lp(om_pf *f, om_quat q_old)
{
    f->acc_lp = rotate(f->q, rotate(om_quat_conj(q_old), f->acc_lp));
}

/* The first usable field after a start without one: the heading from it, with the vertical
   of the estimate kept (TRIAD, gravity trusted). The particles are errors about f->q, so the
   turn of f->q carries the whole cloud (its tilt spread kept); the earth-frame low-pass
   turns with the estimate, the field is learned from this reading. A field (almost)
   parallel to the vertical gives no heading: the next reading is tried. */
static NOINLINE void take_heading(om_pf *f, om_vec3 mag)
{
    om_quat r, q_old = f->q;
    if (!om_attobs_valid(mag) || om_quat_from_acc_mag(om_attobs_up(f->q), &mag, &r) != OM_OK) {
        return;
    }
    f->q = om_quat_canonical(r);
    keep_lp(f, q_old);
    om_attobs_field_reset(&f->field);
    learn_first_field(f, mag);
    f->head_ok = 1u;
}

/* Every weight underflowed (no particle explains the reading) or something went non-finite:
   redraw around the last good estimate, propagated; this update's readings are dropped. */
static NOINLINE void recover(om_pf *f, const om_imu_sample *s)
{
    om_pf_scratch *w = &f->scr;
    f->q = w->qp;
    if (w->bypass) {
        /* a gate was lifted because the cloud kept disagreeing with the evidence: redraw it
           around the re-levelled estimate (tilt from gravity when used, heading from the field
           when used, the rest kept) */
        om_vec3 up_b = w->use_acc ? w->acc_u : om_attobs_up(w->qp);
        om_quat r;
        if (w->use_mag && om_quat_from_acc_mag(up_b, &s->mag_ut, &r) == OM_OK) {
            f->q = om_quat_canonical(r);
        } else {
            f->q = tilt_align(w->qp, up_b);
        }
        om_attobs_field_reset(&f->field); /* its dip was measured with the wrong attitude */
        keep_lp(f, w->qp);
    }
    if (!om_v3_isfinite(f->bias)) {
        f->bias = om_v3(OM_R(0.0), OM_R(0.0), OM_R(0.0));
    }
    reinit(f);
    f->hold_s = f->cfg.acc_lp_tau_s;
}

/* Weighted mean and covariance; reference reset; resampling when N_eff is low. */
static NOINLINE void commit(om_pf *f)
{
    om_pf_scratch *w = &f->scr;
    om_real inv = OM_R(1.0) / w->sum[SUM_S0], mean[6];
    const om_real *pbar = mean + 3;
    const om_real *sum = w->sum;
    om_quat qbar = om_quat_normalize(om_q(sum[0], sum[1], sum[2], sum[3]));
    uint32_t i;
    f->lw_off = om_log(w->sum[SUM_S0]);
    /* when every weight is tiny (all log-weights near reinit_loglik) s0^2 and s2 underflow to 0
       and the quotient is NaN: taken as N (no resampling; the next update renormalises) */
    f->neff = w->sum[SUM_S0] * w->sum[SUM_S0] / w->sum[SUM_S2];
    if (!(f->neff <= (om_real)f->n)) {
        f->neff = (om_real)f->n;
    }
    for (i = 0; i < 6u; i++) {
        mean[i] = sum[4u + i] * inv; /* bias, then p */
    }
    if (f->hold_s > OM_R(0.0)) {
        f->hold_s -= w->dt;
    }
    if (f->hold_s > OM_R(0.0) && !(w->krest > OM_R(0.0))) {
        /* bias hold-off, for acc_lp_tau_s after a re-initialisation (a cloud redrawn wide
           because the evidence disagreed with it, around an estimate re-levelled to the
           low-passed gravity): the attitude is being re-acquired then, and the weights that
           move it would also select the bias that explains the acquisition's error. The
           attitude is taken, the bias mean is not: the cloud's bias is shifted back to the
           previous mean (spread and attitude-bias correlation kept). A rest still measures
           the bias. Not after the first sample: a PF learns a large initial bias only while
           its cloud still has the drawn bias spread, i.e. in its first seconds (simulator,
           strong preset, 1.7 deg/s of bias per axis and 1 s of rest at the start: 7.0 deg
           mean without the first sample's hold, 9.7 with it); BROAD started in motion gains
           from it (15.5 -> 7.6 deg), a case a reset in motion makes, but not at this cost. */
        om_real d[3];
        d[0] = mean[0] - f->bias.x; d[1] = mean[1] - f->bias.y; d[2] = mean[2] - f->bias.z;
        for (i = 0; i < f->n; i++) {
            om_real *b = f->part[i].x + 3;
            b[0] -= d[0]; b[1] -= d[1]; b[2] -= d[2];
        }
    } else {
        f->bias = om_v3(mean[0], mean[1], mean[2]);
    }
    for (i = 0; i < 6u; i++) {
        om_real v = sum[10u + i] * inv - pbar[SYM_I[i]] * pbar[SYM_J[i]];
        /* a non-finite entry, or a negative variance (rounding of a collapsed cloud), is 0 */
        f->patt[i] = !om_isfinite(v) || (SYM_I[i] == SYM_J[i] && v < OM_R(0.0)) ? OM_R(0.0) : v;
    }
    /* reference reset to the weighted mean (CC sec. III): q = q- (x) qbar; the particles'
       re-expression qbar^* (x) dq_i is folded into the next propagation through pend */
    f->q = mul_unit(w->qp, qbar);
    f->pend = qbar;
    if (qbar.w < OM_R(0.996)) {
        /* the reference jumped > 10 deg (a mode of a multi-modal cloud won) */
        keep_lp(f, w->qp);
    }
    if (f->neff < f->cfg.resample_frac * (om_real)f->n) {
        resample(f, pbar);
    }
}

/* At rest the gyro reads the bias. Rest test and learning blocks: om_still (0.1 s means of
   the gyro and of a - acc_rest_lp, the reading's deviation from a 0.5 s sensor-frame low-pass;
   blocks of 0.1 s learned one block late). A learned block of t seconds with gyro mean z:
   - moves the cloud: every particle's bias by the same step, the running mean's (the mean of
     all rest blocks until PF_REST_TAU_S of rest, an exponential average after; spread and
     attitude-bias correlation kept). A cloud drawn with sigma_bias0 cannot reach a bias 3-4
     spreads off by weights alone (no particle is there), nor by its small random walk: on the
     simulator's `strong` preset (bias ~0.03 rad/s per axis) the cloud settled 0.01-0.02 rad/s
     off and the attitude drifted 15 deg;
   - is the zero-rate measurement every later reading of the rest weighs the particles by,
     z = b + N(0, rest_sigma^2 / dt) for each particle's own b (the Kalman filters' zero-rate
     update, as a likelihood). Against z, not the reading itself (until the twentieth
     landing): z leaves out the last 0.1-0.2 s of the rest, where a motion begins below the
     thresholds; with thresholds wide enough for an unlearned bias the readings of a motion's
     onset took every weight down at once and re-initialised the cloud (BROAD 25 deg). Per
     reading, not once per block with the block's information: that concentrated the weights
     in one step and cost the cloud its diversity (BROAD, magnetometer every 10th row, 2.55 ->
     2.78 deg over seeds 1-3; per reading 2.57). */
#define PF_REST_TAU_S OM_R(2.0)
static NOINLINE_O2 void detect_rest(om_pf *f, const om_imu_sample *s, om_vec3 gyro, int acc_valid)
{
    const om_pf_config *cfg = &f->cfg;
    om_pf_scratch *w = &f->scr;
    om_real dt = w->dt, sum[3], t = OM_R(0.0);
    int r;
    if (acc_valid) {
        om_vec3 da = om_v3_sub(s->acc_m_s2, f->acc_rest_lp);
        f->acc_rest_lp = om_v3_add(f->acc_rest_lp, om_v3_scale(da, dt / (OM_R(0.5) + dt)));
        om_still_acc(&f->still, da, dt, cfg->rest_acc_m_s2);
    }
    r = om_still_gyro(&f->still, &gyro, &f->bias, dt, dt / (OM_STILL_LP_S + dt), cfg->rest_gyro_rad_s,
                      cfg->rest_time_s, sum, &t);
    if (r == 0) {
        f->zr_ok = 0u;
        return;
    }
    f->flags |= OM_PF_REST;
    if (r == 2) {
        om_real k = om_still_gain(&f->still, t, PF_REST_TAU_S), d[3];
        const om_real bi[3] = {f->bias.x, f->bias.y, f->bias.z};
        uint32_t i, j;
        for (j = 0; j < 3u; j++) {
            d[j] = k * (sum[j] - t * bi[j]);
            f->zr[j] = sum[j] / t;
        }
        f->zr_ok = 1u;
        for (i = 0; i < f->n; i++) {
            om_real *b = f->part[i].x + 3;
            b[0] += d[0];
            b[1] += d[1];
            b[2] += d[2];
        }
        f->bias = om_v3(bi[0] + d[0], bi[1] + d[1], bi[2] + d[2]);
    }
    if (f->zr_ok) {
        w->krest = OM_R(0.5) * dt / (cfg->rest_sigma_rad_s_rthz * cfg->rest_sigma_rad_s_rthz);
    }
}

om_status om_pf_update(om_pf *f, const om_imu_sample *s)
{
    const om_pf_config *cfg;
    om_pf_scratch *w;
    om_real dt = OM_R(0.0), dw2 = OM_R(0.0);
    uint32_t afl = 0u, i;
    int has_acc, has_mag, bad;
    om_status ret = OM_OK;

    if (f == NULL || s == NULL || f->part == NULL) {
        return OM_E_ARG;
    }
    cfg = &f->cfg;
    w = &f->scr;
    f->flags = 0u;
    has_acc = (s->has & OM_HAS_ACC) != 0u;
    has_mag = cfg->use_mag && (s->has & OM_HAS_MAG) != 0u;

    /* whole-sample rejections first: the state is not touched */
    if ((s->has & OM_HAS_GYRO) != 0u && !om_v3_isfinite(s->gyro_rad_s)) {
        f->flags = OM_PF_BAD_GYRO;
        inc(&f->stats.input_rejected);
        return OM_E_INPUT;
    }
    if (f->initialised && f->have_t) {
        dt = (om_real)(uint32_t)(s->t_us - f->t_prev) * OM_R(1e-6);
        if (!(dt > OM_R(0.0)) || dt > cfg->max_dt_s) {
            f->t_prev = s->t_us; /* timing restarts */
            f->flags = OM_PF_BAD_DT;
            inc(&f->stats.input_rejected);
            return OM_E_INPUT;
        }
    }
    if (!f->initialised) {
        return first_sample(f, s, has_acc, has_mag);
    }
    f->t_prev = s->t_us;
    f->have_t = 1u;
    if ((s->has & OM_HAS_GYRO) != 0u) {
        if (f->have_gyro) {
            om_vec3 d = om_v3_sub(s->gyro_rad_s, f->last_gyro);
            dw2 = om_v3_dot(d, d);
        }
        f->last_gyro = s->gyro_rad_s;
        f->have_gyro = 1u;
    }

    if (has_mag && !f->head_ok) {
        take_heading(f, s->mag_ut);
    }
    predict(f, f->last_gyro, dt, dw2);
    w->dt = dt;
    om_memset(w, 0, offsetof(om_pf_scratch, sg)); /* K, kappas, use flags */
    for (i = 0; i < 2u; i++) { /* accelerometer, then magnetometer */
        if (i ? has_mag : has_acc) {
            uint32_t fl = i ? observe_mag(f, s, om_attobs_up(w->qp)) : observe_acc(f, s, om_attobs_up(w->qp));
            if (i == 0u) {
                afl = fl;
            }
            if (fl != 0u) {
                om_attobs_count(&f->stats.obs, (int)i, fl);
                /* OM_PF_MAG_* are OM_PF_ACC_* << 2 */
                f->flags |= ((fl & OM_ATTOBS_INVALID) ? OM_PF_ACC_INVALID : OM_PF_ACC_GATED) << (2u * i);
                ret = OM_PARTIAL;
            }
        }
    }
    if (!w->use_mag) {
        w->kmag = OM_R(0.0);
        w->mix = OM_R(0.0);
    }
    if (cfg->rest_gyro_rad_s > OM_R(0.0) && (s->has & OM_HAS_GYRO) != 0u) {
        detect_rest(f, s, f->last_gyro, has_acc && (afl & OM_ATTOBS_INVALID) == 0u);
    }

    weigh(f, f->last_gyro);
    inc(&f->stats.updates);

    bad = !(w->sum[SUM_S0] > OM_R(0.0));
    for (i = 0; i < 18u; i++) {
        bad |= !om_isfinite(w->sum[i]);
    }
    if (bad || ((w->use_acc || w->use_mag || w->krest > OM_R(0.0)) && w->lwmax < cfg->reinit_loglik) || w->bypass) {
        recover(f, s);
        return ret;
    }
    commit(f);
    return ret;
}

om_quat om_pf_get_quat(const om_pf *f)
{
    if (f == NULL) {
        return om_quat_identity();
    }
    return om_quat_from_ned(f->q, f->cfg.frame);
}

om_vec3 om_pf_get_bias(const om_pf *f)
{
    return f == NULL ? om_v3(OM_R(0.0), OM_R(0.0), OM_R(0.0)) : f->bias;
}

uint32_t om_pf_get_flags(const om_pf *f) { return f == NULL ? 0u : f->flags; }

om_real om_pf_get_neff(const om_pf *f) { return f == NULL ? OM_R(0.0) : f->neff; }

om_pf_stats om_pf_get_stats(const om_pf *f)
{
    om_pf_stats z = {{0u, 0u, 0u, 0u, 0u, 0u, 0u, 0u}, 0u, 0u, 0u, 0u};
    return f == NULL ? z : f->stats;
}

const om_rng *om_pf_get_rng(const om_pf *f) { return f == NULL ? NULL : &f->rng; }
