/* om_attobs.c - shared vector-measurement model; see om_attobs.h for the equations. */
#include "openmotion/om_attobs.h"

#include <stddef.h>

#define HUGE_NIS OM_R(1e30)

/* every member: finite and > 0, except the last three, acc_adapt, mag_noise_dt_s and
   field_confirm_s (>= 0) */
#define OBS_OFF(m) (uint8_t) offsetof(om_attobs_config, m)
static const uint8_t obs_off[] = {OBS_OFF(gravity_m_s2),  OBS_OFF(sigma_acc_m_s2), OBS_OFF(acc_gate_m_s2),
                                  OBS_OFF(sigma_mag_ut),  OBS_OFF(mag_norm_gate),  OBS_OFF(mag_dip_gate_rad),
                                  OBS_OFF(field_tau_s),   OBS_OFF(heading_min_ut), OBS_OFF(acc_adapt),
                                  OBS_OFF(mag_noise_dt_s), OBS_OFF(field_confirm_s)};

om_status om_attobs_config_check(const om_attobs_config *c)
{
    unsigned k;
    if (c == NULL) {
        return OM_E_ARG;
    }
    for (k = 0; k < sizeof obs_off; k++) {
        om_real v = *(const om_real *)(const void *)((const char *)c + obs_off[k]);
        if (!om_isfinite(v) || !(v > OM_R(0.0) || (k + 3u >= sizeof obs_off && v == OM_R(0.0)))) {
            return OM_E_ARG;
        }
    }
    return OM_OK;
}

void om_attobs_field_reset(om_attobs_field *fld)
{
    if (fld != NULL) {
        fld->norm_ut = OM_R(0.0);
        fld->dip_rad = OM_R(0.0);
        fld->age_s = OM_R(0.0);
        fld->dist_s = OM_R(0.0);
        fld->dist_ut = OM_R(0.0);
        fld->last_ut = OM_R(0.0);
        fld->noise_rel = OM_R(0.0);
        fld->avg[0] = fld->avg[1] = OM_R(0.0);
        fld->n_learned = OM_R(0.0);
    }
}

int om_attobs_field_valid(const om_attobs_field *fld)
{
    return fld != NULL && fld->n_learned > OM_R(0.0); /* set with a magnitude > 0 (field_learn) */
}

om_vec3 om_attobs_up(om_quat q)
{
    /* third row of R, negated: R^T (0,0,-1) */
    return om_v3(OM_R(-2.0) * (q.x * q.z - q.w * q.y), OM_R(-2.0) * (q.y * q.z + q.w * q.x),
                 OM_R(-1.0) + OM_R(2.0) * (q.x * q.x + q.y * q.y));
}

om_vec3 om_attobs_mag_ref(const om_attobs_field *fld)
{
    om_real dip = om_attobs_field_valid(fld) ? fld->dip_rad : OM_R(0.0);
    return om_v3(om_cos(dip), OM_R(0.0), om_sin(dip));
}

om_real om_attobs_dip(om_vec3 m, om_vec3 up)
{
    om_real n = om_v3_norm(m);
    om_real s;
    if (!(n > OM_R(0.0)) || !om_isfinite(n)) {
        return OM_R(0.0);
    }
    s = om_clamp(-om_v3_dot(m, up) / n, OM_R(-1.0), OM_R(1.0));
    return om_asin(s);
}

int om_attobs_valid(om_vec3 v)
{
    /* the norm bounds of check_vec on |v|^2 (1e-12 and 1e12 are normal floats): no sqrt */
    /* a NaN or Inf component makes |v|^2 NaN or Inf: both fail the range test */
    om_real n2 = om_v3_dot(v, v);
    return n2 > OM_R(1e-12) && n2 < OM_R(1e12);
}

static uint32_t check_vec(om_vec3 v, om_attobs_vec *out)
{
    om_real n2 = om_v3_dot(v, v), n;
    /* a norm that overflows or underflows to 0 carries no direction; beyond 1e6 (1e5 g,
     * 1 T) no accelerometer or magnetometer reads: a corrupted word, not a measurement.
     * Tested on |v|^2 (1e-12 < |v|^2 < 1e12), which a NaN or Inf component also fails. */
    if (!(n2 > OM_R(1e-12)) || !(n2 < OM_R(1e12))) {
        return OM_ATTOBS_INVALID;
    }
    n = om_sqrt(n2);
    out->u = om_v3_scale(v, OM_R(1.0) / n);
    out->norm = n;
    return 0u;
}

uint32_t om_attobs_acc(const om_attobs_config *cfg, om_vec3 acc, om_attobs_vec *out)
{
    om_attobs_vec tmp;
    om_real e;
    if (cfg == NULL || check_vec(acc, &tmp) != 0u) {
        return OM_ATTOBS_INVALID;
    }
    e = tmp.norm - cfg->gravity_m_s2;
    /* adaptive R: the measured linear acceleration is a lower bound of the unmodelled one */
    tmp.var = (cfg->sigma_acc_m_s2 * cfg->sigma_acc_m_s2 + cfg->acc_adapt * e * e) / (tmp.norm * tmp.norm);
    if (out != NULL) {
        *out = tmp;
    }
    return om_fabs(e) > cfg->acc_gate_m_s2 ? OM_ATTOBS_ACC_GATE : 0u;
}

/* The magnetometer gates of om_attobs.h for one reading: flags, and the averaged deviations
 * avg[0] (relative norm) and avg[1] (dip, rad) including it. dn = |m| - B, dev = (dn/B, dip
 * deviation), ks = K s (s = estimated per-reading noise). Per channel, the reading is refused if
 * its deviation exceeds max(tol, ks) (noise cannot explain it), or if the average is beyond tol
 * and beyond ks/sqrt(n) (the learned field, a mean of n readings, is itself off by
 * ~s/sqrt(n)). The average is an EMA of weight 1 while ks <= tol (it is the reading: a quiet
 * sensor is gated on each reading, and the -O2 callers take that case inline), else of weight
 * a = 2 r^2/(1 + r^2), r = tol/ks, whose noise s sqrt(a/(2 - a)) is tol/K. */
static uint32_t judge(const om_attobs_config *cfg, const om_attobs_field *fld, om_real norm, om_real dip,
                      om_real avg[2])
{
    const om_real ks = OM_ATTOBS_NOISE_K * fld->noise_rel, b = fld->norm_ut;
    const om_real dev[2] = {(norm - b) / b, dip - fld->dip_rad};
    const om_real tol[2] = {cfg->mag_norm_gate, cfg->mag_dip_gate_rad};
    const om_real scale[2] = {b, OM_R(1.0)}, mag[2] = {om_fabs(norm - b), om_fabs(dev[1])};
    uint32_t fl = 0u;
    unsigned k;
    for (k = 0; k < 2u; k++) {
        om_real w = OM_R(1.0), g = tol[k], r2, a;
        if (ks > g) {
            r2 = (g / ks) * (g / ks);
            w = OM_R(2.0) * r2 / (OM_R(1.0) + r2);
            g = ks;
        }
        a = fld->avg[k] + w * (dev[k] - fld->avg[k]);
        avg[k] = a;
        if (mag[k] > g * scale[k] || (om_fabs(a) > tol[k] && a * a * fld->n_learned > ks * ks)) {
            fl |= k ? OM_ATTOBS_MAG_DIP : OM_ATTOBS_MAG_NORM;
        }
    }
    return fl;
}

/* 1 when the estimated noise is within both tolerances (judge() reduces to the tolerances) */
#define QUIET(cfg, ks) ((ks) <= (cfg)->mag_norm_gate && (ks) <= (cfg)->mag_dip_gate_rad)

uint32_t om_attobs_mag(const om_attobs_config *cfg, const om_attobs_field *fld, om_vec3 mag, om_vec3 up,
                       om_attobs_vec *out, om_real *dip_rad)
{
    om_attobs_vec tmp;
    om_real dip;
    uint32_t fl = 0u;
    if (cfg == NULL || check_vec(mag, &tmp) != 0u) {
        return OM_ATTOBS_INVALID;
    }
    tmp.var = cfg->sigma_mag_ut * cfg->sigma_mag_ut / (tmp.norm * tmp.norm);
    /* om_attobs_dip(mag, up) on the unit vector already at hand (no second norm) */
    dip = om_asin(om_clamp(-om_v3_dot(tmp.u, up), OM_R(-1.0), OM_R(1.0)));
    /* gates once the field is a mean of OM_ATTOBS_WARMUP readings: a field set from the
     * first reading alone, gated before the noise is known, would keep only the readings
     * near that first one (om_attobs.h) */
    if (fld != NULL && fld->n_learned >= OM_ATTOBS_WARMUP) { /* n_learned > 0: a valid field */
        om_real avg[2];
#ifndef __OPTIMIZE_SIZE__
        om_real ks = OM_ATTOBS_NOISE_K * fld->noise_rel;
        if (QUIET(cfg, ks)) {
            fl = (om_fabs(tmp.norm - fld->norm_ut) > cfg->mag_norm_gate * fld->norm_ut ? OM_ATTOBS_MAG_NORM : 0u) |
                 (om_fabs(dip - fld->dip_rad) > cfg->mag_dip_gate_rad ? OM_ATTOBS_MAG_DIP : 0u);
        } else
#endif
        {
            fl = judge(cfg, fld, tmp.norm, dip, avg);
        }
    }
    if (out != NULL) {
        *out = tmp;
    }
    if (dip_rad != NULL) {
        *dip_rad = dip;
    }
    return fl;
}

uint32_t om_attobs_field_learn(om_attobs_field *fld, const om_attobs_config *cfg, uint32_t flags,
                               om_real norm_ut, om_real dip_rad, om_real dt_s, om_real relearn_s)
{
    om_real a, cap, last = norm_ut;
    uint32_t ret = 0u;
    if (fld == NULL || cfg == NULL || (flags & OM_ATTOBS_INVALID) != 0u || !om_isfinite(norm_ut) ||
        !om_isfinite(dip_rad) || !(norm_ut > OM_R(0.0))) {
        return 0u;
    }
    if (!om_isfinite(dt_s) || dt_s < OM_R(0.0)) {
        dt_s = OM_R(0.0);
    }
    /* relative change of |m| that noise does not explain */
    cap = OM_R(5.0) * fld->noise_rel;
    if (cap < cfg->mag_norm_gate) {
        cap = cfg->mag_norm_gate;
    }
    if (fld->n_learned > OM_R(0.0)) { /* a valid field */
        /* the averaged deviations as om_attobs_mag judged them, before this reading moves
         * the noise estimate or the field. A quiet sensor needs none (its gate is the reading
         * against the tolerance), so -O2 builds skip them; when the noise rises past a
         * tolerance the EMA weight starts from 1 (judge()), so a stale average does not count. */
#ifndef __OPTIMIZE_SIZE__
        if (!QUIET(cfg, OM_ATTOBS_NOISE_K * fld->noise_rel))
#endif
        {
            (void)judge(cfg, fld, norm_ut, dip_rad, fld->avg);
        }
        if (fld->last_ut > OM_R(0.0)) {
            /* per-reading noise from disjoint pairs of consecutive readings (om_attobs.h):
             * sqrt(pi)/2 mean |d|, a running mean over the first pairs, then an EMA over 32
             * pairs; d clipped so that the onset of a disturbance is not noise */
            om_real d = om_fabs(norm_ut - fld->last_ut) / fld->norm_ut, m;
            if (d > cap) {
                d = cap;
            }
            m = fld->n_learned < OM_R(62.0) ? OM_R(0.5) * fld->n_learned + OM_R(1.0) : OM_R(32.0);
            fld->noise_rel += (OM_R(0.88622693) * d - fld->noise_rel) / m;
            last = OM_R(0.0); /* the pair is used: the next reading starts a new one */
        }
    }
    fld->last_ut = last;
    if ((flags & (OM_ATTOBS_MAG_NORM | OM_ATTOBS_MAG_DIP)) != 0u) {
        /* count a steady disturbance only (om_attobs.h): a magnitude off the disturbance's
         * first reading by more than twice that change starts the count again */
        if (om_fabs(norm_ut - fld->dist_ut) > OM_R(2.0) * cap * fld->dist_ut) {
            fld->dist_s = OM_R(0.0);
            fld->dist_ut = norm_ut;
        }
        fld->dist_s += dt_s;
        if (cfg->field_confirm_s > OM_R(0.0) && fld->age_s < cfg->field_tau_s && fld->dist_s > cfg->field_confirm_s &&
            (flags & (OM_ATTOBS_MAG_NORM | OM_ATTOBS_MAG_DIP)) == OM_ATTOBS_MAG_DIP) {
            ret = OM_ATTOBS_FIELD_RESTART; /* a young field referred to a wrong vertical */
            goto start;
        }
        if (relearn_s > OM_R(0.0) && fld->dist_s > relearn_s) {
            goto start; /* a "disturbance" this long is the new field: start learning again */
        }
        return 0u;
    }
    fld->dist_s = OM_R(0.0);
    if (!(fld->n_learned > OM_R(0.0))) { /* no field yet */
    start: /* the first field (or a new one) */
        fld->norm_ut = norm_ut;
        fld->dip_rad = dip_rad;
        fld->age_s = OM_R(1e-6);
        fld->dist_s = OM_R(0.0);
        fld->avg[0] = fld->avg[1] = OM_R(0.0);
        fld->n_learned = OM_R(1.0);
        return ret;
    }
    fld->n_learned += OM_R(1.0); /* stops growing at 2^24 in float: still "many" */
    /* running mean while young (time constant = age), exponential forgetting afterwards */
    fld->age_s += dt_s;
    if (fld->age_s > cfg->field_tau_s) {
        fld->age_s = cfg->field_tau_s; /* mature: older makes no difference */
    }
    a = dt_s / (fld->age_s + dt_s);
    fld->norm_ut += a * (norm_ut - fld->norm_ut);
    fld->dip_rad += a * (dip_rad - fld->dip_rad);
    return 0u;
}

/* atan2(y, x) for x > 0 and |y| <= x/8 by the odd series of atan(y/x) to the 9th power
 * (first omitted term t^11/11 <= 1.1e-11 rad at t = 1/8: below float resolution), libm otherwise; the double
 * build always uses libm. A converged heading innovation is small, so the common case
 * costs one division. */
static om_real atan2_small(om_real y, om_real x)
{
#ifndef __OPTIMIZE_SIZE__ /* size builds: libm's atan2 only (the same value to float rounding) */
    if (!OM_REAL_IS_DOUBLE && x > OM_R(0.0) && om_fabs(y) <= OM_R(0.125) * x) {
        om_real t = y / x, t2 = t * t;
        return t * (OM_R(1.0) -
                    t2 * (OM_R(1.0) / OM_R(3.0) -
                          t2 * (OM_R(0.2) - t2 * (OM_R(1.0) / OM_R(7.0) - t2 * (OM_R(1.0) / OM_R(9.0))))));
    }
#endif
    return om_atan2(y, x);
}

om_status om_attobs_mag_heading(const om_attobs_config *cfg, om_quat q, om_vec3 mag, om_real tilt_var_rad2,
                                om_real noise_scale, om_attobs_heading *out)
{
    om_vec3 m;
    om_real mh2, tn;
    if (cfg == NULL || out == NULL) {
        return OM_E_ARG;
    }
    m = om_quat_rotate(q, mag); /* levelled reading, NED */
    mh2 = m.x * m.x + m.y * m.y;
    if (!om_isfinite(mh2) || !(mh2 >= cfg->heading_min_ut * cfg->heading_min_ut)) {
        return OM_E_DEGENERATE;
    }
    /* tan^2(dip) = m_D^2 / m_h^2 */
    tn = m.z * m.z / mh2;
    if (!om_isfinite(tilt_var_rad2) || tilt_var_rad2 < OM_R(0.0)) {
        tilt_var_rad2 = OM_R(0.0);
    }
    out->y_rad = -atan2_small(m.y, m.x);
    out->h = om_v3_scale(om_attobs_up(q), OM_R(-1.0)); /* d = R^T (0,0,1) = -up */
    out->var_rad2 = noise_scale * cfg->sigma_mag_ut * cfg->sigma_mag_ut / mh2 + tn * tilt_var_rad2;
    return OM_OK;
}

om_vec3 om_attobs_project_vertical(om_quat q, om_vec3 dtheta)
{
    om_vec3 d = om_v3_scale(om_attobs_up(q), OM_R(-1.0));
    return om_v3_scale(d, om_v3_dot(d, dtheta));
}

void om_attobs_acc_basis(om_vec3 v, om_vec3 *e1, om_vec3 *e2)
{
    om_vec3 t;
    om_real n, ax = om_fabs(v.x), ay = om_fabs(v.y), az = om_fabs(v.z);
    /* cross with the axis least aligned with v (v x e_x, v x e_y or v x e_z, written out):
     * |t| >= sqrt(2/3) for unit v */
    if (ax <= ay && ax <= az) {
        t = om_v3(OM_R(0.0), v.z, -v.y);
    } else if (ay <= az) {
        t = om_v3(-v.z, OM_R(0.0), v.x);
    } else {
        t = om_v3(v.y, -v.x, OM_R(0.0));
    }
    n = om_v3_norm(t);
    if (!(n > OM_R(0.0)) || !om_isfinite(n)) {
        t = om_v3(OM_R(0.0), OM_R(0.0), OM_R(1.0));
        n = OM_R(1.0);
    }
    t = om_v3_scale(t, OM_R(1.0) / n);
    if (e1 != NULL) {
        *e1 = t;
    }
    if (e2 != NULL) {
        *e2 = om_v3_cross(v, t);
    }
}

om_real om_attobs_nis_scalar(om_real y, om_real s)
{
    om_real r;
    if (!(s > OM_R(0.0)) || !om_isfinite(s) || !om_isfinite(y)) {
        return HUGE_NIS;
    }
    r = y * y / s;
    return om_isfinite(r) ? r : HUGE_NIS;
}

om_real om_attobs_nis2(om_real y0, om_real y1, om_real s00, om_real s01, om_real s11)
{
    om_real det = s00 * s11 - s01 * s01;
    om_real r;
    if (!(s00 > OM_R(0.0)) || !(det > OM_R(0.0)) || !om_isfinite(det)) {
        return HUGE_NIS;
    }
    r = (s11 * y0 * y0 - OM_R(2.0) * s01 * y0 * y1 + s00 * y1 * y1) / det;
    return om_isfinite(r) ? r : HUGE_NIS;
}

om_real om_attobs_nis3(om_vec3 y, const om_real s[6])
{
    /* LDL^T of the packed symmetric S; not PD => huge */
    om_real d0, l10, l20, d1, l21, d2, z0, z1, z2, r;
    if (s == NULL) {
        return HUGE_NIS;
    }
    d0 = s[0];
    if (!(d0 > OM_R(0.0))) {
        return HUGE_NIS;
    }
    l10 = s[1] / d0;
    l20 = s[2] / d0;
    d1 = s[3] - l10 * s[1];
    if (!(d1 > OM_R(0.0))) {
        return HUGE_NIS;
    }
    l21 = (s[4] - l20 * s[1]) / d1;
    d2 = s[5] - l20 * s[2] - l21 * l21 * d1;
    if (!(d2 > OM_R(0.0))) {
        return HUGE_NIS;
    }
    z0 = y.x;
    z1 = y.y - l10 * z0;
    z2 = y.z - l20 * z0 - l21 * z1;
    r = z0 * z0 / d0 + z1 * z1 / d1 + z2 * z2 / d2;
    return om_isfinite(r) ? r : HUGE_NIS;
}

uint32_t om_attobs_nis_gate(om_real nis, om_real threshold)
{
    return (om_isfinite(nis) && nis <= threshold) ? 0u : OM_ATTOBS_NIS;
}

static void inc(uint32_t *c)
{
    if (*c != 0xFFFFFFFFu) {
        (*c)++;
    }
}

/* the counter of each flag bit (INVALID, ACC_GATE, MAG_NORM, MAG_DIP, NIS, DEGEN) for an
 * accelerometer and a magnetometer observation; 0xFF: the flag does not occur */
#define CNT(m) (uint8_t) offsetof(om_attobs_counters, m)
static const uint8_t cnt_off[2][6] = {
    {CNT(acc_invalid), CNT(acc_gated), 0xFFu, 0xFFu, CNT(acc_nis), 0xFFu},
    {CNT(mag_invalid), 0xFFu, CNT(mag_norm), CNT(mag_dip), CNT(mag_nis), CNT(mag_degenerate)}};

void om_attobs_count(om_attobs_counters *c, int is_mag, uint32_t fl)
{
    unsigned b;
    if (c == NULL) {
        return;
    }
    for (b = 0; b < 6u; b++) {
        uint8_t off = cnt_off[is_mag != 0][b];
        if ((fl & (1u << b)) != 0u && off != 0xFFu) {
            inc((uint32_t *)(void *)((char *)c + off));
        }
    }
}
