/* om_rest.c - rest detection (windowed variance with hysteresis) and gyro-bias learning at
 * rest (scalar Kalman filter per axis on a random-walk bias). */
#include "openmotion/om_rest.h"
#include "openmotion/om_math.h"

static int cfg_ok(const om_rest_config *c)
{
    return om_isfinite(c->window_s) && c->window_s > OM_R(0.0) && om_isfinite(c->gyro_std_rad_s) &&
           c->gyro_std_rad_s > OM_R(0.0) && om_isfinite(c->acc_std_m_s2) && c->acc_std_m_s2 > OM_R(0.0) &&
           om_isfinite(c->gyro_rate_rad_s) && c->gyro_rate_rad_s > OM_R(0.0) && om_isfinite(c->enter_s) &&
           c->enter_s >= OM_R(0.0) && om_isfinite(c->exit_factor) && c->exit_factor >= OM_R(1.0) &&
           om_isfinite(c->bias_rw_rad_s_sqrt_s) && c->bias_rw_rad_s_sqrt_s >= OM_R(0.0) &&
           om_isfinite(c->max_bias_rad_s) && c->max_bias_rad_s > OM_R(0.0) && om_isfinite(c->max_dt_s) &&
           c->max_dt_s > OM_R(0.0);
}

static void restart_stats(om_rest *r)
{
    int i;
    for (i = 0; i < 3; i++) r->gm[i] = r->am[i] = OM_R(0.0);
    /* start "noisy": the window has to fill with still data before rest is possible */
    r->gvar = OM_R(100.0) * r->cfg.gyro_std_rad_s * r->cfg.gyro_std_rad_s;
    r->avar = OM_R(100.0) * r->cfg.acc_std_m_s2 * r->cfg.acc_std_m_s2;
    r->still_s = OM_R(0.0);
    r->at_rest = 0;
    r->have_t = 0;
    r->dl_n = 0;
    r->dl_head = 0;
}

void om_rest_reset(om_rest *r)
{
    int i;
    if (!r) return;
    restart_stats(r);
    for (i = 0; i < 3; i++) r->bias[i] = OM_R(0.0);
    r->bias_var = r->cfg.max_bias_rad_s * r->cfg.max_bias_rad_s;
    r->n_learned = r->n_rest_entries = r->n_rejected = 0;
    r->gm[0] = r->gm[1] = r->gm[2] = OM_R(0.0);
    r->t_prev = 0;
}

om_status om_rest_init(om_rest *r, const om_rest_config *cfg)
{
    om_rest_config d = OM_REST_CONFIG_DEFAULT;
    if (!r) return OM_E_ARG;
    if (cfg) d = *cfg;
    if (!cfg_ok(&d)) return OM_E_ARG;
    r->cfg = d;
    om_rest_reset(r);
    return OM_OK;
}

/* West's exponentially weighted mean and variance of a vector (variance = sum over axes) */
static void ew_update(om_real *m, om_real *var, om_vec3 x, om_real a)
{
    om_real d0 = x.x - m[0], d1 = x.y - m[1], d2 = x.z - m[2];
    m[0] += a * d0;
    m[1] += a * d1;
    m[2] += a * d2;
    *var = (OM_R(1.0) - a) * (*var + a * (d0 * d0 + d1 * d1 + d2 * d2));
}

om_status om_rest_update(om_rest *r, const om_imu_sample *s)
{
    om_real dt, a, f, gstd, astd, rate;
    int has_g, has_a, still;
    if (!r || !s) return OM_E_ARG;
    has_g = (s->has & OM_HAS_GYRO) != 0;
    has_a = (s->has & OM_HAS_ACC) != 0;
    if ((has_g && !om_v3_isfinite(s->gyro_rad_s)) || (has_a && !om_v3_isfinite(s->acc_m_s2))) {
        r->n_rejected++;
        return OM_E_INPUT;
    }
    if (!r->have_t) {
        r->have_t = 1;
        r->t_prev = s->t_us;
        if (has_g) { r->gm[0] = s->gyro_rad_s.x; r->gm[1] = s->gyro_rad_s.y; r->gm[2] = s->gyro_rad_s.z; }
        if (has_a) { r->am[0] = s->acc_m_s2.x; r->am[1] = s->acc_m_s2.y; r->am[2] = s->acc_m_s2.z; }
        return OM_OK;
    }
    dt = (om_real)(uint32_t)(s->t_us - r->t_prev) * OM_R(1e-6);
    if (!(dt > OM_R(0.0)) || dt > r->cfg.max_dt_s) {
        uint32_t t = s->t_us;
        restart_stats(r);
        r->have_t = 1;
        r->t_prev = t;
        r->n_rejected++;
        return OM_E_INPUT;
    }
    r->t_prev = s->t_us;
    a = dt / r->cfg.window_s;
    if (a > OM_R(1.0)) a = OM_R(1.0);
    {
        /* a gross deviation from the window mean (10 x the std threshold) is plain motion: the
         * old window would only delay the next rest by its exponential memory (from a 3 rad/s
         * motion to a 0.02 rad/s threshold takes ~10 time constants), so restart it here, "at
         * the threshold": the rest must then prove itself for enter_s */
        om_real gt = OM_R(10.0) * r->cfg.gyro_std_rad_s, at = OM_R(10.0) * r->cfg.acc_std_m_s2;
        int gross = 0;
        if (has_g && om_v3_norm(om_v3_sub(s->gyro_rad_s, om_v3(r->gm[0], r->gm[1], r->gm[2]))) > gt) gross = 1;
        if (has_a && om_v3_norm(om_v3_sub(s->acc_m_s2, om_v3(r->am[0], r->am[1], r->am[2]))) > at) gross = 1;
        if (gross) {
            if (has_g) { r->gm[0] = s->gyro_rad_s.x; r->gm[1] = s->gyro_rad_s.y; r->gm[2] = s->gyro_rad_s.z; }
            if (has_a) { r->am[0] = s->acc_m_s2.x; r->am[1] = s->acc_m_s2.y; r->am[2] = s->acc_m_s2.z; }
            r->gvar = r->cfg.gyro_std_rad_s * r->cfg.gyro_std_rad_s;
            r->avar = r->cfg.acc_std_m_s2 * r->cfg.acc_std_m_s2;
        } else {
            if (has_g) ew_update(r->gm, &r->gvar, s->gyro_rad_s, a);
            if (has_a) ew_update(r->am, &r->avar, s->acc_m_s2, a);
        }
    }
    /* bias forgetting: random walk variance growth */
    r->bias_var += r->cfg.bias_rw_rad_s_sqrt_s * r->cfg.bias_rw_rad_s_sqrt_s * dt;
    if (r->bias_var > r->cfg.max_bias_rad_s * r->cfg.max_bias_rad_s)
        r->bias_var = r->cfg.max_bias_rad_s * r->cfg.max_bias_rad_s;

    f = r->at_rest ? r->cfg.exit_factor : OM_R(1.0);
    gstd = om_sqrt(r->gvar);
    astd = om_sqrt(r->avar);
    {
        om_real e0 = r->gm[0] - r->bias[0], e1 = r->gm[1] - r->bias[1], e2 = r->gm[2] - r->bias[2];
        rate = om_sqrt(e0 * e0 + e1 * e1 + e2 * e2);
    }
    still = gstd < f * r->cfg.gyro_std_rad_s && astd < f * r->cfg.acc_std_m_s2 && rate < f * r->cfg.gyro_rate_rad_s;
    if (!still) {
        r->still_s = OM_R(0.0);
        r->at_rest = 0;
    } else {
        r->still_s += dt;
        if (!r->at_rest && r->still_s >= r->cfg.enter_s) {
            r->at_rest = 1;
            r->n_rest_entries++;
        }
    }
    if (!r->at_rest) r->dl_n = 0; /* the held-back tail of the rest is the motion's onset */
    if (r->at_rest && has_g) {
        /* measurement noise per axis: the window's gyro variance (sum of the three axes) / 3,
         * floored so a quantised, perfectly flat signal cannot make the filter overconfident */
        om_real R = r->gvar / OM_R(3.0), floor_ = r->cfg.gyro_std_rad_s * OM_R(1e-3);
        int slot;
        if (R < floor_ * floor_) R = floor_ * floor_;
        if (r->dl_n == OM_REST_DELAY) {
            /* the oldest held-back sample is now confirmed rest: learn from it */
            om_vec3 g = r->dl[r->dl_head];
            om_real Rg = r->dl_r[r->dl_head], K, lim = r->cfg.max_bias_rad_s;
            K = r->bias_var / (r->bias_var + Rg);
            r->bias[0] = om_clamp(r->bias[0] + K * (g.x - r->bias[0]), -lim, lim);
            r->bias[1] = om_clamp(r->bias[1] + K * (g.y - r->bias[1]), -lim, lim);
            r->bias[2] = om_clamp(r->bias[2] + K * (g.z - r->bias[2]), -lim, lim);
            r->bias_var *= (OM_R(1.0) - K);
            r->n_learned++;
            slot = r->dl_head;
            r->dl_head = (r->dl_head + 1) % OM_REST_DELAY;
        } else {
            slot = (r->dl_head + r->dl_n) % OM_REST_DELAY;
            r->dl_n++;
        }
        r->dl[slot] = s->gyro_rad_s;
        r->dl_r[slot] = R;
    }
    return OM_OK;
}

int om_rest_is_rest(const om_rest *r) { return r ? r->at_rest : 0; }

om_vec3 om_rest_get_bias(const om_rest *r)
{
    if (!r) return om_v3(OM_R(0.0), OM_R(0.0), OM_R(0.0));
    return om_v3(r->bias[0], r->bias[1], r->bias[2]);
}

om_real om_rest_get_bias_std(const om_rest *r) { return r ? om_sqrt(r->bias_var) : OM_R(0.0); }

int om_rest_bias_valid(const om_rest *r) { return r ? r->n_learned >= 20u : 0; }

om_status om_rest_set_bias(om_rest *r, om_vec3 b, om_real std_rad_s)
{
    om_real lim;
    if (!r || !om_v3_isfinite(b) || !om_isfinite(std_rad_s) || !(std_rad_s >= OM_R(0.0))) return OM_E_ARG;
    lim = r->cfg.max_bias_rad_s;
    r->bias[0] = om_clamp(b.x, -lim, lim);
    r->bias[1] = om_clamp(b.y, -lim, lim);
    r->bias[2] = om_clamp(b.z, -lim, lim);
    r->bias_var = std_rad_s * std_rad_s;
    if (r->n_learned < 20u) r->n_learned = 20u;
    return OM_OK;
}

om_status om_rest_correct(const om_rest *r, om_imu_sample *s)
{
    if (!r || !s) return OM_E_ARG;
    if (s->has & OM_HAS_GYRO) {
        s->gyro_rad_s.x -= r->bias[0];
        s->gyro_rad_s.y -= r->bias[1];
        s->gyro_rad_s.z -= r->bias[2];
    }
    return OM_OK;
}

void om_rest_get_counts(const om_rest *r, uint32_t *entries, uint32_t *learned, uint32_t *rejected)
{
    if (!r) return;
    if (entries) *entries = r->n_rest_entries;
    if (learned) *learned = r->n_learned;
    if (rejected) *rejected = r->n_rejected;
}
