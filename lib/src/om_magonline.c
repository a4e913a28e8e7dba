/* om_magonline.c - recursive magnetometer calibration from normal use: direction buckets
 * with slow forgetting, periodic sphere (hard iron) or ellipsoid (om_magcal) fits, commit only
 * on a quality improvement, gate on the committed calibration's residual. */
#include "openmotion/om_magonline.h"
#include "openmotion/om_math.h"

#define NB OM_MAGONLINE_BUCKETS
#define NC OM_MAGONLINE_CELLS
#define RAW_ABSURD OM_R(1e6) /* |raw| beyond this is refused (see learn()) */

/* finite and >= lo / > lo (one out-of-line copy each under -Os: the checks below are many) */
OM_SIZE_NOINLINE static int ge(om_real x, om_real lo) { return om_isfinite(x) && x >= lo; }
OM_SIZE_NOINLINE static int gt(om_real x, om_real lo) { return om_isfinite(x) && x > lo; }

static int cfg_ok(const om_magonline_config *c)
{
    return ge(c->bucket_n, OM_R(1.0)) && gt(c->min_coverage_hard, OM_R(0.0)) && c->min_coverage_hard <= OM_R(1.0) &&
           ge(c->min_coverage_soft, c->min_coverage_hard) && c->min_coverage_soft <= OM_R(1.0) &&
           gt(c->gate_rel, OM_R(0.0)) && gt(c->outlier_rel, OM_R(0.0)) && ge(c->improve, OM_R(0.0)) &&
           c->improve < OM_R(1.0) && c->fit_every >= 1u && gt(c->max_resid_rel, OM_R(0.0)) && c->relearn_n >= 1u &&
           gt(c->min_field, OM_R(0.0)) && gt(c->max_field, c->min_field);
}

void om_magonline_reset(om_magonline *m)
{
    int i;
    if (!m) return;
    for (i = 0; i < NB; i++) {
        m->pts[i] = om_v3(OM_R(0.0), OM_R(0.0), OM_R(0.0));
        m->cnt[i] = OM_R(0.0);
    }
    om_calib_sensor_identity(&m->cal);
    m->mcfg = (om_magcal_config)OM_MAGCAL_CONFIG_DEFAULT;
    m->mcfg.max_iter = 30;
    m->field = OM_R(0.0);
    m->committed = 0;
    m->gating = 0;
    m->gated_run = 0;
    m->center = om_v3(OM_R(0.0), OM_R(0.0), OM_R(0.0));
    m->center_n = OM_R(0.0);
    m->since_fit = m->accepted = m->gated = m->rejected = m->fits = m->commits = m->relearns = 0;
}

om_status om_magonline_init(om_magonline *m, const om_magonline_config *cfg)
{
    om_magonline_config d = OM_MAGONLINE_CONFIG_DEFAULT;
    if (!m) return OM_E_ARG;
    if (cfg) d = *cfg;
    if (!cfg_ok(&d)) return OM_E_ARG;
    m->cfg = d;
    om_magonline_reset(m);
    return OM_OK;
}

/* direction bucket of a reading under calibration (cal, committed) or around the centre */
static int bucket_of(const om_magonline *m, const om_calib_sensor *cal, int use_cal, om_vec3 raw)
{
    om_vec3 v = use_cal ? om_calib_sensor_apply(cal, raw) : om_v3_sub(raw, m->center);
    om_real a[3], mx;
    int ax = 0, face, i, j, k, o1, o2;
    a[0] = v.x;
    a[1] = v.y;
    a[2] = v.z;
    for (k = 1; k < 3; k++)
        if (om_fabs(a[k]) > om_fabs(a[ax])) ax = k;
    mx = om_fabs(a[ax]);
    /* every component finite: a NaN one is never the largest, and floor(NaN) is no index */
    if (!(mx > OM_R(0.0)) || !om_v3_isfinite(v)) return -1;
    face = 2 * ax + (a[ax] < OM_R(0.0) ? 1 : 0);
    o1 = (ax + 1) % 3;
    o2 = (ax + 2) % 3;
    i = (int)om_floor((a[o1] / mx + OM_R(1.0)) * OM_R(0.5) * (om_real)NC);
    j = (int)om_floor((a[o2] / mx + OM_R(1.0)) * OM_R(0.5) * (om_real)NC);
    i = i < 0 ? 0 : (i >= NC ? NC - 1 : i);
    j = j < 0 ? 0 : (j >= NC ? NC - 1 : j);
    return (face * NC + i) * NC + j;
}

static void coverage(const om_magonline *m, int *filled, int *faces)
{
    int f, k, nf = 0, n = 0;
    for (f = 0; f < 6; f++) {
        int any = 0;
        for (k = 0; k < NC * NC; k++)
            if (m->cnt[f * NC * NC + k] > OM_R(0.0)) { any = 1; n++; }
        nf += any;
    }
    *filled = n;
    *faces = nf;
}

/* relative residual RMS(|K(h-b)| - F) / F over the filled buckets */
static om_real rel_resid(const om_magonline *m, const om_calib_sensor *cal, om_real F)
{
    om_real s = OM_R(0.0);
    int k, n = 0;
    if (!(F > OM_R(0.0))) return OM_R(1e30);
    for (k = 0; k < NB; k++) {
        om_real e;
        if (!(m->cnt[k] > OM_R(0.0))) continue;
        e = om_v3_norm(om_calib_sensor_apply(cal, m->pts[k])) - F;
        s += e * e;
        n++;
    }
    if (!n) return OM_R(1e30);
    return om_sqrt(s / (om_real)n) / F;
}

/* linear sphere fit in the space of the current K: |K h - c|^2 = F^2. Scratch: the normal
 * equations (N, y, x) and K^-1 in m->tcnt (free between fits), and out holds K (b = 0)
 * while the points are mapped */
static OM_NOINLINE om_status fit_hard(om_magonline *m, const om_real *K, om_calib_sensor *out, om_real *F)
{
    om_real *N = m->tcnt, *y = N + 16, *x = y + 4, *Ki = x + 4, cy[3] = { OM_R(0.0), OM_R(0.0), OM_R(0.0) };
    int k, a, b, n = 0;
    for (a = 0; a < 3; a++) {
        out->b[a] = OM_R(0.0);
        for (b = 0; b < 3; b++) out->K[a][b] = K[a * 3 + b];
    }
    for (k = 0; k < NB; k++) {
        om_vec3 v;
        if (!(m->cnt[k] > OM_R(0.0))) continue;
        v = om_calib_sensor_apply(out, m->pts[k]);
        cy[0] += v.x; cy[1] += v.y; cy[2] += v.z;
        n++;
    }
    if (n < 8) return OM_E_NODATA;
    for (a = 0; a < 3; a++) cy[a] /= (om_real)n;
    for (a = 0; a < 16; a++) N[a] = OM_R(0.0);
    for (a = 0; a < 4; a++) y[a] = OM_R(0.0);
    for (k = 0; k < NB; k++) {
        om_vec3 v;
        om_real z[4], r;
        if (!(m->cnt[k] > OM_R(0.0))) continue;
        v = om_calib_sensor_apply(out, m->pts[k]);
        z[0] = OM_R(2.0) * (v.x - cy[0]);
        z[1] = OM_R(2.0) * (v.y - cy[1]);
        z[2] = OM_R(2.0) * (v.z - cy[2]);
        z[3] = OM_R(1.0);
        r = OM_R(0.25) * (z[0] * z[0] + z[1] * z[1] + z[2] * z[2]);
        for (a = 0; a < 4; a++) {
            y[a] += z[a] * r;
            for (b = 0; b < 4; b++) N[a * 4 + b] += z[a] * z[b];
        }
    }
    if (om_calib_spd_solve_inplace(4, N, y, x) != OM_OK) return OM_E_DEGENERATE;
    {
        om_real r2 = x[3] + x[0] * x[0] + x[1] * x[1] + x[2] * x[2];
        om_real c[3];
        if (!(r2 > OM_R(0.0))) return OM_E_NUMERIC;
        *F = om_sqrt(r2);
        for (a = 0; a < 3; a++) c[a] = x[a] + cy[a];
        if (om_calib_mat3_inv(K, Ki) != OM_OK) return OM_E_NUMERIC;
        for (a = 0; a < 3; a++) out->b[a] = Ki[a * 3 + 0] * c[0] + Ki[a * 3 + 1] * c[1] + Ki[a * 3 + 2] * c[2];
    }
    return OM_OK;
}

/* hard and soft iron by om_magcal on the filled buckets (compacted into m->tmp); its
 * workspace and result are in the state */
static om_status fit_soft(om_magonline *m, om_calib_sensor *out, om_real *F)
{
    om_status st;
    int k, n = 0;
    for (k = 0; k < NB; k++)
        if (m->cnt[k] > OM_R(0.0)) m->tmp[n++] = m->pts[k];
    m->mcfg.field = m->committed ? m->field : OM_R(0.0); /* the rest is set by reset */
    st = om_magcal_solve(&m->ws, &m->mcfg, m->tmp, (size_t)n, &m->res);
    if (st != OM_OK) return st;
    *out = m->res.cal;
    *F = m->res.field;
    return OM_OK;
}

static om_status fit_candidate(om_magonline *m, int soft, om_calib_sensor *cand, om_real *F)
{
    static const om_real I[9] = { OM_R(1.0), OM_R(0.0), OM_R(0.0), OM_R(0.0), OM_R(1.0),
                                  OM_R(0.0), OM_R(0.0), OM_R(0.0), OM_R(1.0) };
    om_status st = OM_E_NODATA;
    if (soft) st = fit_soft(m, cand, F);
    if (st != OM_OK) st = fit_hard(m, m->committed ? &m->cal.K[0][0] : I, cand, F);
    return st;
}

static void rebucket(om_magonline *m)
{
    int k;
    for (k = 0; k < NB; k++) {
        m->tcnt[k] = OM_R(0.0);
        m->tmp[k] = om_v3(OM_R(0.0), OM_R(0.0), OM_R(0.0));
    }
    for (k = 0; k < NB; k++) {
        int j;
        if (!(m->cnt[k] > OM_R(0.0))) continue;
        j = bucket_of(m, &m->cal, 1, m->pts[k]);
        if (j < 0) continue;
        if (m->cnt[k] > m->tcnt[j]) {
            m->tmp[j] = m->pts[k];
            m->tcnt[j] = m->cnt[k];
        }
    }
    for (k = 0; k < NB; k++) {
        m->cnt[k] = m->tcnt[k];
        m->pts[k] = m->tmp[k];
    }
}

/* a fit attempt (every cfg.fit_every accepted readings); out of line, so that the update's
 * common path does not carry its frame. The candidate is m->cand. */
static OM_NOINLINE void try_fit(om_magonline *m)
{
    om_calib_sensor *cand = &m->cand;
    om_real F = OM_R(0.0), cr, old;
    int filled, faces, soft, k, pass;
    coverage(m, &filled, &faces);
    if ((om_real)filled < m->cfg.min_coverage_hard * (om_real)NB) return;
    soft = (om_real)filled >= m->cfg.min_coverage_soft * (om_real)NB && faces == 6;
    m->fits++;
    /* fit; buckets that the candidate cannot explain were spoiled (disturbance): forget them
     * and fit once more (one call site, so that the fit is inlined and its frame not stacked) */
    for (pass = 0;; pass++) {
        int emptied = 0;
        if (fit_candidate(m, soft, cand, &F) != OM_OK) return;
        if (pass) break;
        for (k = 0; k < NB; k++) {
            om_real e;
            if (!(m->cnt[k] > OM_R(0.0))) continue;
            e = om_v3_norm(om_calib_sensor_apply(cand, m->pts[k])) - F;
            if (om_fabs(e) > m->cfg.outlier_rel * F) {
                m->cnt[k] = OM_R(0.0);
                emptied++;
            }
        }
        if (!emptied) break;
        coverage(m, &filled, &faces);
        if ((om_real)filled < m->cfg.min_coverage_hard * (om_real)NB) return;
        soft = soft && (om_real)filled >= m->cfg.min_coverage_soft * (om_real)NB && faces == 6;
    }
    if (om_calib_sensor_validate(cand) != OM_OK || !(F > OM_R(0.0)) || !om_isfinite(F)) return;
    if (F < m->cfg.min_field || F > m->cfg.max_field) return;
    cr = rel_resid(m, cand, F);
    if (!(cr <= m->cfg.max_resid_rel)) return;
    {
        /* coverage as the candidate sees the data (tcnt as scratch) */
        int n = 0;
        for (k = 0; k < NB; k++) m->tcnt[k] = OM_R(0.0);
        for (k = 0; k < NB; k++) {
            int j;
            if (!(m->cnt[k] > OM_R(0.0))) continue;
            j = bucket_of(m, cand, 1, m->pts[k]);
            if (j >= 0 && m->tcnt[j] == OM_R(0.0)) {
                m->tcnt[j] = OM_R(1.0);
                n++;
            }
        }
        if ((om_real)n < m->cfg.min_coverage_hard * (om_real)NB) return;
    }
    old = (m->committed && m->gating) ? rel_resid(m, &m->cal, m->field) : OM_R(1e30);
    if (!(cr < old * (OM_R(1.0) - m->cfg.improve))) return;
    m->cal = *cand;
    m->field = F;
    m->committed = soft ? 2 : (m->committed == 2 ? 2 : 1);
    m->commits++;
    m->gating = 1;
    rebucket(m);
}

/* the reading's share of om_magonline_update() (gate, centre, bucket); OM_OK with
 * m->since_fit counted when it was bucketed. Out of line: its frame is not under the fit's. */
static OM_NOINLINE om_status learn(om_magonline *m, om_vec3 raw)
{
    int k;
    /* beyond RAW_ABSURD (any unit: 16-bit counts stay below 6e4, a magnetometer's range below
       1e4 uT) a reading is a fault, not a field; let in, it would push the running centre to
       infinity and then NaN (the fuzzer's FLT_MAX followed by -FLT_MAX) */
    om_real r2 = om_v3_dot(raw, raw);
    if (!om_v3_isfinite(raw) || r2 == OM_R(0.0) || !(r2 < RAW_ABSURD * RAW_ABSURD)) {
        m->rejected++;
        return OM_E_INPUT;
    }
    if (m->gating) {
        om_real e = om_v3_norm(om_calib_sensor_apply(&m->cal, raw)) - m->field;
        if (om_fabs(e) > m->cfg.gate_rel * m->field) {
            m->gated++;
            if (++m->gated_run < m->cfg.relearn_n) return OM_PARTIAL;
            /* not a transient: relearn from scratch around the current readings */
            for (k = 0; k < NB; k++) m->cnt[k] = OM_R(0.0);
            m->gating = 0;
            m->gated_run = 0;
            m->center = raw;
            m->center_n = OM_R(1.0);
            m->relearns++;
            return OM_PARTIAL;
        }
        m->gated_run = 0;
    } else {
        if (m->center_n < OM_R(1e6)) m->center_n += OM_R(1.0);
        m->center = om_v3_add(m->center, om_v3_scale(om_v3_sub(raw, m->center), OM_R(1.0) / m->center_n));
        if (om_v3_norm(om_v3_sub(raw, m->center)) < OM_R(0.5) * m->cfg.min_field) return OM_OK;
    }
    k = bucket_of(m, &m->cal, m->gating, raw);
    if (k < 0) {
        m->rejected++;
        return OM_E_INPUT;
    }
    if (!(m->cnt[k] > OM_R(0.0))) m->pts[k] = raw; /* an empty bucket's old content is void */
    if (m->cnt[k] < m->cfg.bucket_n) m->cnt[k] += OM_R(1.0);
    {
        om_real w = OM_R(1.0) / m->cnt[k];
        m->pts[k] = om_v3_add(m->pts[k], om_v3_scale(om_v3_sub(raw, m->pts[k]), w));
    }
    m->accepted++;
    m->since_fit++;
    return OM_OK;
}

om_status om_magonline_update(om_magonline *m, om_vec3 raw)
{
    om_status st;
    if (!m) return OM_E_ARG;
    st = learn(m, raw);
    /* since_fit < fit_every holds between updates, so only a bucketed reading can trigger */
    if (st == OM_OK && m->since_fit >= m->cfg.fit_every) {
        m->since_fit = 0;
        try_fit(m);
    }
    return st;
}

om_status om_magonline_get(const om_magonline *m, om_calib_sensor *cal)
{
    if (!m || !cal) return OM_E_ARG;
    if (!m->committed) {
        om_calib_sensor_identity(cal);
        return OM_E_NODATA;
    }
    *cal = m->cal;
    return OM_OK;
}

om_status om_magonline_set(om_magonline *m, const om_calib_sensor *cal, om_real field)
{
    if (!m || !cal || !om_isfinite(field) || !(field > OM_R(0.0))) return OM_E_ARG;
    if (om_calib_sensor_validate(cal) != OM_OK) return OM_E_RANGE;
    m->cal = *cal;
    m->field = field;
    m->committed = 2;
    m->gating = 1;
    rebucket(m);
    return OM_OK;
}

om_status om_magonline_apply(const om_magonline *m, om_imu_sample *s)
{
    if (!m || !s) return OM_E_ARG;
    if (!(s->has & OM_HAS_MAG)) return m->committed ? OM_OK : OM_E_NODATA;
    if (!m->committed) {
        if (!m->cfg.pass_uncalibrated) s->has = (uint8_t)(s->has & ~OM_HAS_MAG);
        return OM_E_NODATA;
    }
    s->mag_ut = om_calib_sensor_apply(&m->cal, s->mag_ut);
    return OM_OK;
}

void om_magonline_get_quality(const om_magonline *m, om_magonline_quality *q)
{
    int filled = 0, faces = 0;
    if (!m || !q) return;
    coverage(m, &filled, &faces);
    q->committed = m->committed;
    q->coverage = (om_real)filled / (om_real)NB;
    q->faces = faces;
    q->residual_rel = m->committed ? rel_resid(m, &m->cal, m->field) : OM_R(0.0);
    q->field = m->field;
    q->accepted = m->accepted;
    q->gated = m->gated;
    q->rejected = m->rejected;
    q->fits = m->fits;
    q->commits = m->commits;
    q->relearns = m->relearns;
}
