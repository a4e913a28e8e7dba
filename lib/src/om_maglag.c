/* om_maglag.c - magnetometer-to-gyroscope latency, estimated from the raw streams and
 * compensated per reading. Model and equations (1)-(3): om_maglag.h. */
#include "openmotion/om_maglag.h"

#include <stddef.h>

#include "openmotion/om_math.h"

#define HAVE_TIME 0x01u
#define HAVE_GYRO 0x02u
#define HAVE_PREV 0x04u

/* readings beyond these (|v|^2) are not measurements: not learned from, not compensated */
#define GYRO_MAX2 OM_R(1e12) /* (1e6 rad/s)^2 */
#define MAG_MAX2 OM_R(1e12)  /* (1e6 uT)^2 */

static void count(uint32_t *c)
{
    if (*c != 0xFFFFFFFFu) {
        (*c)++;
    }
}

/* |v|^2 when every component is finite and |v|^2 <= max2, else -1 (NaN/Inf make it fail) */
static om_real norm2_below(om_vec3 v, om_real max2)
{
    om_real n2 = om_v3_dot(v, v);
    return n2 <= max2 ? n2 : OM_R(-1.0);
}

om_status om_maglag_init(om_maglag *l, const om_maglag_config *cfg)
{
    if (l == NULL || cfg == NULL || (cfg->learn != 0 && cfg->learn != 1) || !(cfg->memory_s > OM_R(0.0)) ||
        !(cfg->max_lag_s > OM_R(0.0)) || !(cfg->max_gap_s > OM_R(0.0)) || !(cfg->jump_rel > OM_R(0.0)) ||
        !(cfg->prior_std_s > OM_R(0.0)) || !om_isfinite(cfg->memory_s + cfg->max_lag_s + cfg->max_gap_s) ||
        !om_isfinite(cfg->jump_rel + cfg->prior_std_s) || !(om_fabs(cfg->lag_s) <= cfg->max_lag_s)) {
        return OM_E_ARG;
    }
    l->cfg = *cfg;
    om_maglag_reset(l);
    return OM_OK;
}

void om_maglag_reset(om_maglag *l)
{
    const om_vec3 z = {OM_R(0.0), OM_R(0.0), OM_R(0.0)};
    const om_maglag_stats zs = {0u, 0u, 0u};
    if (l == NULL) {
        return;
    }
    l->prev_mag = z;
    l->prev_w = z;
    l->w = z;
    l->theta = z;
    l->gap_s = OM_R(0.0);
    l->sez = OM_R(0.0);
    l->szz = OM_R(0.0);
    l->see = OM_R(0.0);
    l->n = OM_R(0.0);
    l->lag_s = l->cfg.lag_s;
    l->stats = zs;
    l->t_prev_us = 0u;
    l->have = 0u;
}

/* learn from the pair (prev_mag, m): (2) and (3) of om_maglag.h */
static void learn_pair(om_maglag *l, om_vec3 m)
{
    const om_maglag_config *c = &l->cfg;
    om_vec3 p = l->prev_mag;
    om_vec3 e = om_v3_sub(om_v3_sub(m, p), om_v3_cross(p, l->theta));
    om_vec3 z = om_v3_cross(om_v3_sub(l->w, l->prev_w), p); /* -p x dw */
    om_real ee = om_v3_dot(e, e), a, nmax, prior;
    if (!(ee <= c->jump_rel * c->jump_rel * om_v3_dot(p, p))) {
        count(&l->stats.skipped); /* a disturbance starting, or a spike */
        return;
    }
    /* running mean over the first memory_s / gap pairs, then an exponential average */
    nmax = c->memory_s / l->gap_s;
    l->n = l->n + OM_R(1.0) < nmax ? l->n + OM_R(1.0) : (nmax > OM_R(1.0) ? nmax : OM_R(1.0));
    a = OM_R(1.0) / l->n;
    l->sez += a * (om_v3_dot(e, z) - l->sez);
    l->szz += a * (om_v3_dot(z, z) - l->szz);
    l->see += a * (ee - l->see);
    count(&l->stats.pairs);
    /* (3): least squares with the Gaussian prior N(lag_s, prior_std^2) */
    prior = l->see / (c->prior_std_s * c->prior_std_s);
    if (l->n * l->szz + prior > OM_R(0.0)) {
        om_real t = (l->n * l->sez + prior * c->lag_s) / (l->n * l->szz + prior);
        l->lag_s = om_clamp(t, -c->max_lag_s, c->max_lag_s);
    }
}

om_status om_maglag_update(om_maglag *l, om_imu_sample *s)
{
    om_real dt = OM_R(0.0);
    if (l == NULL || s == NULL) {
        return OM_E_ARG;
    }
    if (l->have & HAVE_TIME) {
        uint32_t du = s->t_us - l->t_prev_us; /* modular: a wrap is fine, backwards is huge */
        dt = (om_real)du * OM_R(1e-6);
        if (du == 0u || !(dt <= l->cfg.max_gap_s)) {
            dt = OM_R(0.0);
            if (l->have & HAVE_PREV) {
                count(&l->stats.skipped);
            }
            l->have &= (uint8_t)~HAVE_PREV; /* no pair across a bad or long step */
        }
    }
    l->t_prev_us = s->t_us;
    l->have |= HAVE_TIME;

    if (s->has & OM_HAS_GYRO) {
        om_vec3 g = s->gyro_rad_s;
        if (norm2_below(g, GYRO_MAX2) < OM_R(0.0)) {
            if (l->have & HAVE_PREV) {
                count(&l->stats.skipped);
            }
            l->have &= (uint8_t)~HAVE_PREV; /* the integral is lost */
        } else {
            /* integral of w since the previous reading, each rate held over the step that
               ends at its sample, as the filters integrate it (see om_maglag.h) */
            l->theta = om_v3_add(l->theta, om_v3_scale(g, dt));
            l->w = g;
            l->have |= HAVE_GYRO;
        }
    } else {
        l->theta = om_v3_add(l->theta, om_v3_scale(l->w, dt)); /* held gyro */
    }
    l->gap_s += dt;

    if (s->has & OM_HAS_MAG) {
        om_vec3 m = s->mag_ut;
        om_real n2 = norm2_below(m, MAG_MAX2);
        if (n2 > OM_R(1e-12) && (l->have & HAVE_GYRO)) {
            int held = (l->have & HAVE_PREV) && m.x == l->prev_mag.x && m.y == l->prev_mag.y && m.z == l->prev_mag.z;
            if (held) {
                count(&l->stats.held); /* the driver repeated its last value: not a new reading */
            } else {
                if (l->cfg.learn && (l->have & HAVE_PREV)) {
                    if (l->gap_s > OM_R(0.0) && l->gap_s <= l->cfg.max_gap_s) {
                        learn_pair(l, m);
                    } else {
                        count(&l->stats.skipped);
                    }
                }
                l->prev_mag = m;
                l->prev_w = l->w;
                l->theta = om_v3(OM_R(0.0), OM_R(0.0), OM_R(0.0));
                l->gap_s = OM_R(0.0);
                l->have |= HAVE_PREV;
            }
            /* (1): the reading brought forward by the latency, with the latest rate */
            s->mag_ut = om_v3_add(m, om_v3_scale(om_v3_cross(m, l->w), l->lag_s));
        }
    }
    return OM_OK;
}

om_real om_maglag_get(const om_maglag *l) { return l == NULL ? OM_R(0.0) : l->lag_s; }

om_maglag_stats om_maglag_get_stats(const om_maglag *l)
{
    const om_maglag_stats z = {0u, 0u, 0u};
    return l == NULL ? z : l->stats;
}
