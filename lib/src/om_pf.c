/* om_pf.c - particle filter on the GRP local attitude error and gyro bias; see om_pf.h.
 * References: Cheng & Crassidis 2010 (CC), Chang 2014 (arXiv:1411.6127), Gordon et al. 1993,
 * Arulampalam et al. 2002 (A), Liu & West 2001 (LW), Crassidis & Markley 2003 (GRP). */
#include "openmotion/om_pf.h"
#include "openmotion/om_math.h"

#define GRP_MAX OM_R(3.9) /* |p| = 4 is 180 deg; 3.9 is 177 deg */

/* ---- small helpers ---------------------------------------------------------- */

/* GRP (a = 1, f = 4) -> unit quaternion, exact: ((16 - |p|^2), 8 p) / (16 + |p|^2) */
static om_quat grp_to_quat(const om_real p[3])
{
    om_real p2 = p[0] * p[0] + p[1] * p[1] + p[2] * p[2];
    om_real s = OM_R(1.0) / (OM_R(16.0) + p2);
    om_real k = OM_R(8.0) * s;
    return om_q((OM_R(16.0) - p2) * s, p[0] * k, p[1] * k, p[2] * k);
}

/* unit quaternion -> GRP of its w >= 0 representative: p = 4 v / (1 + w) */
static void quat_to_grp(om_quat q, om_real p[3])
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

/* exp(c/2) for a rotation vector c; series to 4th order below 0.1 rad (error < 1e-11) */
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

static om_vec3 normal3(om_rng *r, om_real s)
{
    om_real e[3];
    om_rng_normal_n(r, e, 3);
    return om_v3(e[0] * s, e[1] * s, e[2] * s);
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

static int pos_finite(om_real x) { return om_isfinite(x) && x > OM_R(0.0); }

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

static om_real k_form(const om_real k[10], om_quat q)
{
    return q.w * (k[0] * q.w + OM_R(2.0) * (k[1] * q.x + k[2] * q.y + k[3] * q.z)) +
           q.x * (k[4] * q.x + OM_R(2.0) * (k[5] * q.y + k[6] * q.z)) +
           q.y * (k[7] * q.y + OM_R(2.0) * k[8] * q.z) + q.z * k[9] * q.z;
}

/* ---- cloud drawing ---------------------------------------------------------- */

/* Draws the cloud around f->q (spread sig_att per axis, bias around `bias`). With k > 1 modes
   (NED, mode[0] == f->q), particle i is centred on mode i mod k: p_i = GRP(q^* (x) mode_j (x) dq(e_i)),
   the w >= 0 representative, so |p| <= 4 (180 deg) holds without a clamp; patt is then the cloud's
   sample covariance (wide: the innovation gates let every mode meet the evidence). */
static void draw_cloud(om_pf *f, om_real sig_att, om_vec3 bias, const om_quat *mode, uint32_t k)
{
    uint32_t i;
    om_real s2 = sig_att * sig_att, sp[6] = {OM_R(0.0), OM_R(0.0), OM_R(0.0), OM_R(0.0), OM_R(0.0), OM_R(0.0)};
    for (i = 0; i < f->n; i++) {
        om_pf_particle *p = &f->part[i];
        om_vec3 e = normal3(&f->rng, sig_att);
        om_vec3 b = om_v3_add(bias, normal3(&f->rng, f->cfg.sigma_bias0_rad_s));
        om_real m = om_v3_norm(e);
        if (m > GRP_MAX) {
            e = om_v3_scale(e, GRP_MAX / m);
        }
        p->p[0] = e.x; p->p[1] = e.y; p->p[2] = e.z;
        if (k > 1u) {
            om_quat d = om_quat_mul(om_quat_mul(om_quat_conj(f->q), mode[i % k]), grp_to_quat(p->p));
            quat_to_grp(om_quat_normalize(d), p->p);
            sp[0] += p->p[0] * p->p[0]; sp[1] += p->p[0] * p->p[1]; sp[2] += p->p[0] * p->p[2];
            sp[3] += p->p[1] * p->p[1]; sp[4] += p->p[1] * p->p[2]; sp[5] += p->p[2] * p->p[2];
        }
        p->b[0] = b.x; p->b[1] = b.y; p->b[2] = b.z;
        p->lw = OM_R(0.0);
    }
    f->lw_off = om_log((om_real)f->n);
    f->neff = (om_real)f->n;
    f->pend = om_quat_identity();
    f->bias = bias;
    f->patt[0] = s2; f->patt[1] = OM_R(0.0); f->patt[2] = OM_R(0.0);
    f->patt[3] = s2; f->patt[4] = OM_R(0.0); f->patt[5] = s2;
    if (k > 1u) {
        for (i = 0; i < 6u; i++) {
            f->patt[i] = sp[i] / (om_real)f->n; /* second moment about the reference: conservative */
        }
    }
    f->nis_reject_s = OM_R(0.0);
}

/* Tilt from a gravity reading (and heading from a field reading, when given), else the yaw of q:
   where a cloud that the evidence has rejected for nis_lockout_s is redrawn. */
static om_quat relevel(om_quat q, om_vec3 up_body, const om_vec3 *mag)
{
    om_quat r;
    om_real roll, pitch, yaw, r0, p0;
    if (mag != NULL && om_quat_from_acc_mag(up_body, mag, &r) == OM_OK) {
        return om_quat_canonical(r);
    }
    if (om_quat_from_acc_mag(up_body, NULL, &r) != OM_OK) {
        return q;
    }
    om_quat_to_euler(r, &r0, &p0, NULL);
    om_quat_to_euler(q, &roll, &pitch, &yaw);
    return om_quat_canonical(om_quat_from_euler(r0, p0, yaw));
}

static void reinit(om_pf *f)
{
    draw_cloud(f, f->cfg.sigma_reinit_rad, f->bias, NULL, 1u);
    inc(&f->stats.reinits);
    f->flags |= OM_PF_REINIT;
}

/* ---- configuration ------------------------------------------------------------ */

static om_status check_config(const om_pf_config *c)
{
    if (c->frame != OM_FRAME_NED && c->frame != OM_FRAME_ENU) {
        return OM_E_ARG;
    }
    if (c->use_mag != 0 && c->use_mag != 1) {
        return OM_E_ARG;
    }
    if (!pos_finite(c->max_dt_s) || !pos_finite(c->gyro_noise_rad_s_rthz) || !pos_finite(c->sigma_att0_rad) ||
        !pos_finite(c->sigma_reinit_rad) || !pos_finite(c->resample_frac) || c->resample_frac > OM_R(1.0)) {
        return OM_E_ARG;
    }
    if (!om_isfinite(c->gyro_scale_noise_rthz) || c->gyro_scale_noise_rthz < OM_R(0.0) ||
        !om_isfinite(c->bias_rw_rad_s2_rthz) || c->bias_rw_rad_s2_rthz < OM_R(0.0) ||
        !om_isfinite(c->sigma_bias0_rad_s) || c->sigma_bias0_rad_s < OM_R(0.0)) {
        return OM_E_ARG;
    }
    if (!om_isfinite(c->roughen_h) || c->roughen_h < OM_R(0.0) || !(c->roughen_h < OM_R(1.0))) {
        return OM_E_ARG;
    }
    if (!om_isfinite(c->reinit_loglik) || !(c->reinit_loglik < OM_R(0.0))) {
        return OM_E_ARG;
    }
    if (!om_isfinite(c->acc_nis_gate) || c->acc_nis_gate < OM_R(0.0) || !om_isfinite(c->mag_nis_gate) ||
        c->mag_nis_gate < OM_R(0.0) || !om_isfinite(c->nis_lockout_s) || c->nis_lockout_s < OM_R(0.0)) {
        return OM_E_ARG;
    }
    if (!om_isfinite(c->mag_outlier_prob) || c->mag_outlier_prob < OM_R(0.0) ||
        !(c->mag_outlier_prob < OM_R(1.0)) || !om_isfinite(c->mag_relearn_s) || c->mag_relearn_s < OM_R(0.0) ||
        !om_isfinite(c->acc_lp_tau_s) || c->acc_lp_tau_s < OM_R(0.0) || !om_isfinite(c->rest_gyro_rad_s) ||
        c->rest_gyro_rad_s < OM_R(0.0) || !pos_finite(c->rest_acc_m_s2) || !pos_finite(c->rest_time_s) ||
        !pos_finite(c->rest_sigma_rad_s)) {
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
    om_pf_stats z = {{0u, 0u, 0u, 0u, 0u, 0u, 0u, 0u}, 0u, 0u, 0u, 0u};
    if (f == NULL) {
        return;
    }
    om_rng_seed(&f->rng, (uint64_t)f->cfg.seed);
    f->q = om_quat_identity();
    f->pend = om_quat_identity();
    f->bias = om_v3(OM_R(0.0), OM_R(0.0), OM_R(0.0));
    f->last_gyro = f->bias;
    f->lw_off = OM_R(0.0);
    f->neff = (om_real)f->n;
    f->nis_reject_s = OM_R(0.0);
    f->mag_dt_s = OM_R(0.0);
    f->acc_dt_s = OM_R(0.0);
    f->acc_lp = f->bias;
    f->have_lp = 0u;
    f->acc_rest_lp = f->bias;
    f->rest_s = OM_R(0.0);
    f->brw_s = OM_R(0.0);
    f->mag_nis_reject_s = OM_R(0.0);
    f->mag_gap_s = OM_R(0.0);
    f->t_prev = 0u;
    f->flags = 0u;
    f->initialised = 0u;
    f->have_t = 0u;
    f->have_gyro = 0u;
    om_attobs_field_reset(&f->field);
    f->stats = z;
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
        om_real n2;
        if (!om_quat_isfinite(modes[j])) {
            return OM_E_ARG;
        }
        n2 = om_quat_dot(modes[j], modes[j]);
        if (!om_isfinite(n2) || !(n2 > OM_R(1e-12))) {
            return OM_E_ARG;
        }
        m[j] = om_quat_canonical(om_quat_normalize(om_quat_to_ned(om_quat_normalize(modes[j]), f->cfg.frame)));
    }
    f->q = m[0];
    draw_cloud(f, f->cfg.sigma_att0_rad, f->bias, m, (uint32_t)k);
    f->initialised = 1u;
    f->have_t = 0u;
    f->have_lp = 0u;
    return OM_OK;
}

/* ---- resampling ------------------------------------------------------------------ */

/* Systematic resampling (A, alg. 2) in place, then Liu-West shrink + jitter (LW sec. 3). */
static void resample(om_pf *f, const om_real pbar[3])
{
    uint32_t i, j, n = f->n, dst;
    om_real c[21], l[21], cum, u0, nn = (om_real)n, h = f->cfg.roughen_h;
    om_real a = om_sqrt(OM_R(1.0) - h * h);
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
        x[0] = p->p[0] - xb[0]; x[1] = p->p[1] - xb[1]; x[2] = p->p[2] - xb[2];
        x[3] = p->b[0] - xb[3]; x[4] = p->b[1] - xb[4]; x[5] = p->b[2] - xb[5];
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
    /* Liu-West kernel: x <- a x + (1 - a) xbar + h L eps keeps mean and covariance */
    for (i = 0; i < n; i++) {
        om_pf_particle *p = &f->part[i];
        om_real e[6], x[6];
        om_real pm;
        for (k = 0; k < 6; k++) {
            e[k] = om_rng_normal(&f->rng);
        }
        x[0] = p->p[0]; x[1] = p->p[1]; x[2] = p->p[2];
        x[3] = p->b[0]; x[4] = p->b[1]; x[5] = p->b[2];
        for (r = 0; r < 6; r++) {
            om_real j6 = OM_R(0.0);
            for (m = 0; m <= r; m++) {
                j6 += l[r * (r + 1) / 2 + m] * e[m];
            }
            x[r] = xb[r] + a * (x[r] - xb[r]) + h * j6;
        }
        pm = om_sqrt(x[0] * x[0] + x[1] * x[1] + x[2] * x[2]);
        if (pm > GRP_MAX) {
            x[0] *= GRP_MAX / pm; x[1] *= GRP_MAX / pm; x[2] *= GRP_MAX / pm;
        }
        p->p[0] = x[0]; p->p[1] = x[1]; p->p[2] = x[2];
        p->b[0] = x[3]; p->b[1] = x[4]; p->b[2] = x[5];
        p->lw = OM_R(0.0);
    }
    f->lw_off = om_log(nn);
    inc(&f->stats.resamples);
    f->flags |= OM_PF_RESAMPLED;
}

/* ---- update -------------------------------------------------------------------------- */

om_status om_pf_update(om_pf *f, const om_imu_sample *s)
{
    const om_pf_config *cfg;
    om_vec3 gyro, up, down, north;
    om_quat qp, lq;
    om_real dt = OM_R(0.0), k[10], kacc, krest, sg, sb, kmag = OM_R(0.0), mix = OM_R(0.0), kk[10];
    om_real s0 = OM_R(0.0), s2 = OM_R(0.0), sp[3], spp[6], lwmax, lw_off;
    om_quat sq = {OM_R(0.0), OM_R(0.0), OM_R(0.0), OM_R(0.0)};
    om_vec3 sbias = {OM_R(0.0), OM_R(0.0), OM_R(0.0)};
    om_attobs_vec av, mv;
    uint32_t afl = 0u, mfl = 0u, i;
    int use_acc = 0, use_mag = 0, has_acc, has_mag, bypass = 0;
    om_status ret = OM_OK;

    if (f == NULL || s == NULL || f->part == NULL) {
        return OM_E_ARG;
    }
    cfg = &f->cfg;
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
        om_quat q0;
        om_vec3 mg = s->mag_ut;
        if (!has_acc || om_attobs_acc(&cfg->obs, s->acc_m_s2, &av) == OM_ATTOBS_INVALID) {
            f->flags = has_acc ? OM_PF_ACC_INVALID : 0u;
            return OM_E_STATE;
        }
        if (cfg->use_mag && (!has_mag || om_quat_from_acc_mag(s->acc_m_s2, &mg, &q0) != OM_OK)) {
            f->flags = has_mag ? OM_PF_MAG_INVALID : 0u;
            return OM_E_STATE;
        }
        if (!cfg->use_mag && om_quat_from_acc_mag(s->acc_m_s2, NULL, &q0) != OM_OK) {
            return OM_E_STATE;
        }
        f->q = om_quat_canonical(q0);
        draw_cloud(f, cfg->sigma_att0_rad, om_v3(OM_R(0.0), OM_R(0.0), OM_R(0.0)), NULL, 1u);
        if (cfg->use_mag) {
            om_real dip;
            uint32_t fl = om_attobs_mag(&cfg->obs, &f->field, s->mag_ut, om_attobs_up(f->q), &mv, &dip);
            om_attobs_field_learn(&f->field, &cfg->obs, fl, mv.norm, dip, OM_R(0.0), cfg->mag_relearn_s);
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
        f->acc_lp = om_quat_rotate(f->q, s->acc_m_s2);
        f->have_lp = 1u;
        f->acc_rest_lp = s->acc_m_s2;
        f->rest_s = OM_R(0.0);
        f->flags = OM_PF_INITIALISED;
        return OM_OK;
    }
    f->t_prev = s->t_us;
    f->have_t = 1u;
    if ((s->has & OM_HAS_GYRO) != 0u) {
        f->last_gyro = s->gyro_rad_s;
        f->have_gyro = 1u;
    }
    gyro = f->last_gyro;

    /* nominal propagation q- = q (x) exp((omega - b) dt / 2); L = exp(-a/2) (x) pend^* */
    {
        om_vec3 a = om_v3_scale(om_v3_sub(gyro, f->bias), dt);
        om_quat da = om_quat_from_rotvec(a);
        qp = om_quat_normalize(om_quat_mul(f->q, da));
        lq = om_quat_mul(om_quat_conj(da), om_quat_conj(f->pend));
    }
    {
        om_real wn = cfg->gyro_scale_noise_rthz * om_v3_norm(gyro);
        sg = om_sqrt((cfg->gyro_noise_rad_s_rthz * cfg->gyro_noise_rad_s_rthz + wn * wn) * dt);
    }
    f->brw_s += dt;
    sb = OM_R(0.0);
    if (f->brw_s >= BRW_BLOCK_S) {
        sb = cfg->bias_rw_rad_s2_rthz * om_sqrt(f->brw_s);
        f->brw_s = OM_R(0.0);
    }
    f->mag_dt_s += dt;
    f->acc_dt_s += dt;

    /* predicted attitude-error covariance for the innovation gates: cloud + gyro noise */
    {
        om_real qn = sg * sg;
        f->patt[0] += qn; f->patt[3] += qn; f->patt[5] += qn;
    }
    up = om_attobs_up(qp);
    down = om_v3_scale(up, OM_R(-1.0));
    for (i = 0; i < 10u; i++) {
        k[i] = OM_R(0.0);
        kk[i] = OM_R(0.0);
    }
    kacc = OM_R(0.0);

    /* accelerometer: validity, |a| gate, 2-dof innovation gate */
    if (has_acc) {
        afl = om_attobs_acc(&cfg->obs, s->acc_m_s2, &av);
        if ((afl & OM_ATTOBS_INVALID) == 0u && cfg->acc_lp_tau_s > OM_R(0.0)) {
            /* earth-frame low-pass (VQF): linear acceleration averages out in NED, gravity does not */
            om_vec3 ae = om_quat_rotate(qp, s->acc_m_s2);
            if (!f->have_lp) {
                f->acc_lp = ae;
                f->have_lp = 1u;
            } else {
                om_real al = f->acc_dt_s / (cfg->acc_lp_tau_s + f->acc_dt_s);
                f->acc_lp = om_v3_add(f->acc_lp, om_v3_scale(om_v3_sub(ae, f->acc_lp), al));
            }
            f->acc_dt_s = OM_R(0.0);
            afl = om_attobs_acc(&cfg->obs, om_quat_rotate_inv(qp, f->acc_lp), &av);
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
            afl = om_attobs_nis_gate(om_attobs_nis2(om_v3_dot(e1, av.u), om_v3_dot(e2, av.u), s00, s01, s11),
                                     cfg->acc_nis_gate);
            if (afl != 0u) {
                /* a run of innovation rejections longer than nis_lockout_s means the cloud, not the
                   reading, is wrong: bypass the gate until a reading passes it again */
                f->nis_reject_s += dt;
                if (cfg->nis_lockout_s > OM_R(0.0) && f->nis_reject_s > cfg->nis_lockout_s) {
                    afl = 0u;
                    bypass = 1;
                }
            } else {
                f->nis_reject_s = OM_R(0.0);
            }
        }
        if (afl == 0u) {
            om_real kap = OM_R(1.0) / av.var;
            k_add(k, up, av.u, kap);
            kacc = kap;
            use_acc = 1;
        } else {
            om_attobs_count(&f->stats.obs, 0, afl);
            f->flags |= (afl & OM_ATTOBS_INVALID) ? OM_PF_ACC_INVALID : OM_PF_ACC_GATED;
            ret = OM_PARTIAL;
        }
    }
    /* magnetometer: validity, field gates, heading-only observation, 1-dof innovation gate */
    if (has_mag) {
        om_real dip = OM_R(0.0);
        om_attobs_heading hd;
        mfl = om_attobs_mag(&cfg->obs, &f->field, s->mag_ut, up, &mv, &dip);
        f->mag_gap_s = f->mag_dt_s;
        if ((mfl & OM_ATTOBS_INVALID) == 0u) {
            om_attobs_field_learn(&f->field, &cfg->obs, mfl, mv.norm, dip, f->mag_dt_s, cfg->mag_relearn_s);
            f->mag_dt_s = OM_R(0.0);
        }
        if (mfl == 0u) {
            const om_real *P = f->patt;
            om_real pdd = quad3(P, down, down);
            om_real tilt = OM_R(0.5) * (P[0] + P[3] + P[5] - pdd);
            if (om_attobs_mag_heading(&cfg->obs, qp, s->mag_ut, tilt, &hd) != OM_OK) {
                mfl = OM_ATTOBS_DEGEN;
            } else if (cfg->mag_nis_gate > OM_R(0.0)) {
                mfl = om_attobs_nis_gate(om_attobs_nis_scalar(hd.y_rad, pdd + hd.var_rad2), cfg->mag_nis_gate);
                if (mfl != 0u) {
                    f->mag_nis_reject_s += f->mag_gap_s;
                    if (cfg->nis_lockout_s > OM_R(0.0) && f->mag_nis_reject_s > cfg->nis_lockout_s) {
                        mfl = 0u; /* heading lock-out: bypass, as for gravity */
                        bypass = 1;
                    }
                } else {
                    f->mag_nis_reject_s = OM_R(0.0);
                }
            }
        }
        if (mfl == 0u) {
            /* heading only: horizontal part of m in the nominal frame against north */
            om_vec3 mh = om_v3_sub(s->mag_ut, om_v3_scale(down, om_v3_dot(s->mag_ut, down)));
            om_vec3 mhu;
            om_mat3 rm = om_quat_to_mat(qp);
            north = om_v3(rm.m[0][0], rm.m[0][1], rm.m[0][2]); /* R^T (1,0,0) */
            if (om_v3_normalize(mh, OM_R(0.0), &mhu) == OM_OK) {
                kmag = OM_R(1.0) / hd.var_rad2;
                if (cfg->mag_outlier_prob > OM_R(0.0)) {
                    /* (1-eps) N(psi; 0, var) + eps / (2 pi), relative to the Gaussian's peak */
                    mix = cfg->mag_outlier_prob / (OM_R(1.0) - cfg->mag_outlier_prob) *
                          om_sqrt(hd.var_rad2 / (OM_R(2.0) * OM_PI));
                    k_add(kk, north, mhu, kmag);
                } else {
                    k_add(k, north, mhu, kmag);
                }
                use_mag = 1;
            } else {
                mfl = OM_ATTOBS_DEGEN;
            }
        }
        if (mfl != 0u) {
            om_attobs_count(&f->stats.obs, 1, mfl);
            f->flags |= (mfl & OM_ATTOBS_INVALID) ? OM_PF_MAG_INVALID : OM_PF_MAG_GATED;
            ret = OM_PARTIAL;
        }
    }
    if (!use_mag) {
        kmag = OM_R(0.0);
        mix = OM_R(0.0);
    }
    /* rest detection: small bias-corrected rate and steady accelerometer for rest_time_s */
    krest = OM_R(0.0);
    if (cfg->rest_gyro_rad_s > OM_R(0.0) && (s->has & OM_HAS_GYRO) != 0u) {
        int still = om_v3_norm(om_v3_sub(gyro, f->bias)) < cfg->rest_gyro_rad_s;
        if (has_acc && (afl & OM_ATTOBS_INVALID) == 0u) {
            om_real al = dt / (OM_R(0.5) + dt);
            f->acc_rest_lp = om_v3_add(f->acc_rest_lp, om_v3_scale(om_v3_sub(s->acc_m_s2, f->acc_rest_lp), al));
            still = still && om_v3_norm(om_v3_sub(s->acc_m_s2, f->acc_rest_lp)) < cfg->rest_acc_m_s2;
        }
        f->rest_s = still ? f->rest_s + dt : OM_R(0.0);
        if (f->rest_s >= cfg->rest_time_s) {
            krest = OM_R(0.5) / (cfg->rest_sigma_rad_s * cfg->rest_sigma_rad_s);
            f->flags |= OM_PF_REST;
        }
    }

    /* one pass: propagate each particle exactly (CC eq. 20-22 with the bootstrap proposal),
       weight it, accumulate the weighted sums for the mean (reference reset) and covariance */
    lwmax = OM_R(-1e30);
    lw_off = f->lw_off;
    sp[0] = sp[1] = sp[2] = OM_R(0.0);
    for (i = 0; i < 6u; i++) {
        spp[i] = OM_R(0.0);
    }
    for (i = 0; i < f->n; i++) {
        om_pf_particle *p = &f->part[i];
        om_vec3 c, nb;
        om_quat d = om_quat_mul(lq, grp_to_quat(p->p));
        om_real w, lw = p->lw - lw_off;
        c = om_v3_scale(om_v3(gyro.x - p->b[0], gyro.y - p->b[1], gyro.z - p->b[2]), dt);
        c = om_v3_add(c, normal3(&f->rng, sg));
        d = om_quat_mul(d, dq_small(c));
        if (d.w < OM_R(0.0)) {
            d = om_q(-d.w, -d.x, -d.y, -d.z);
        }
        if (sb > OM_R(0.0)) {
            nb = normal3(&f->rng, sb);
            p->b[0] += nb.x; p->b[1] += nb.y; p->b[2] += nb.z;
        }
        if (krest > OM_R(0.0)) {
            /* zero-rate likelihood: omega = b + N(0, rest_sigma^2) */
            om_real ex = gyro.x - p->b[0], ey = gyro.y - p->b[1], ez = gyro.z - p->b[2];
            lw -= krest * (ex * ex + ey * ey + ez * ez);
        }
        if (use_acc || use_mag) {
            /* log-likelihood relative to a perfect fit: r.Rb - 1 <= 0 per observation */
            lw += k_form(k, d) - kacc - (mix > OM_R(0.0) ? OM_R(0.0) : kmag);
            if (mix > OM_R(0.0)) {
                lw += om_log(om_exp(k_form(kk, d) - kmag) + mix);
            }
        }
        if (lw > lwmax) {
            lwmax = lw;
        }
        p->lw = lw;
        w = om_exp(lw);
        quat_to_grp(d, p->p);
        s0 += w;
        s2 += w * w;
        sq.w += w * d.w; sq.x += w * d.x; sq.y += w * d.y; sq.z += w * d.z;
        sbias.x += w * p->b[0]; sbias.y += w * p->b[1]; sbias.z += w * p->b[2];
        sp[0] += w * p->p[0]; sp[1] += w * p->p[1]; sp[2] += w * p->p[2];
        spp[0] += w * p->p[0] * p->p[0]; spp[1] += w * p->p[0] * p->p[1]; spp[2] += w * p->p[0] * p->p[2];
        spp[3] += w * p->p[1] * p->p[1]; spp[4] += w * p->p[1] * p->p[2]; spp[5] += w * p->p[2] * p->p[2];
    }
    inc(&f->stats.updates);

    if (!om_isfinite(s0) || !(s0 > OM_R(0.0)) || !om_isfinite(s2) || !om_quat_isfinite(sq) ||
        !om_v3_isfinite(sbias) || ((use_acc || use_mag || krest > OM_R(0.0)) && lwmax < cfg->reinit_loglik)) {
        /* every weight underflowed (no particle explains the reading) or something went non-finite:
           redraw around the last good estimate, propagated; this update's readings are dropped */
        f->q = qp;
        if (bypass) {
            /* a gate was lifted because the cloud kept disagreeing with the evidence: redraw it
               around the re-levelled estimate (tilt from gravity when used, heading from the field
               when used, the rest kept) */
            f->q = relevel(qp, use_acc ? av.u : up, use_mag ? &s->mag_ut : NULL);
            om_attobs_field_reset(&f->field); /* its dip was measured with the wrong attitude */
        }
        if (!om_v3_isfinite(f->bias)) {
            f->bias = om_v3(OM_R(0.0), OM_R(0.0), OM_R(0.0));
        }
        reinit(f);
        return ret;
    }
    {
        om_real inv = OM_R(1.0) / s0;
        om_quat qbar = om_quat_normalize(sq);
        om_real pbar[3];
        f->lw_off = om_log(s0);
        f->neff = s0 * s0 / s2;
        if (f->neff > (om_real)f->n) {
            f->neff = (om_real)f->n;
        }
        f->bias = om_v3_scale(sbias, inv);
        pbar[0] = sp[0] * inv; pbar[1] = sp[1] * inv; pbar[2] = sp[2] * inv;
        f->patt[0] = spp[0] * inv - pbar[0] * pbar[0];
        f->patt[1] = spp[1] * inv - pbar[0] * pbar[1];
        f->patt[2] = spp[2] * inv - pbar[0] * pbar[2];
        f->patt[3] = spp[3] * inv - pbar[1] * pbar[1];
        f->patt[4] = spp[4] * inv - pbar[1] * pbar[2];
        f->patt[5] = spp[5] * inv - pbar[2] * pbar[2];
        for (i = 0; i < 6u; i++) {
            if (!om_isfinite(f->patt[i])) {
                f->patt[i] = OM_R(0.0);
            }
        }
        if (f->patt[0] < OM_R(0.0)) { f->patt[0] = OM_R(0.0); }
        if (f->patt[3] < OM_R(0.0)) { f->patt[3] = OM_R(0.0); }
        if (f->patt[5] < OM_R(0.0)) { f->patt[5] = OM_R(0.0); }
        /* reference reset to the weighted mean (CC sec. III): q = q- (x) qbar; the particles'
           re-expression qbar^* (x) dq_i is folded into the next propagation through pend */
        f->q = om_quat_canonical(om_quat_normalize(om_quat_mul(qp, qbar)));
        f->pend = qbar;
        if (qbar.w < OM_R(0.996)) {
            /* the reference jumped > 10 deg (a mode of a multi-modal cloud won): the earth-frame
               low-pass was accumulated in the old frame, restart it */
            f->have_lp = 0u;
        }
        if (f->neff < cfg->resample_frac * (om_real)f->n) {
            resample(f, pbar);
        }
    }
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
