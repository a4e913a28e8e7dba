/* test_pf.c - particle filter (om_pf): configuration and buffer validation, convergence from a
 * large initial error, N_eff behaviour, resampling keeps the weighted mean, all-weights-underflow
 * re-initialisation, bad input (NaN/Inf/zero vectors, bad dt) and multi-rate input.
 * Synthetic data from a small generator here (truth integrated with the same om_quat_integrate the
 * filter uses, so the only errors are the injected noises); fixed seeds throughout. */
#include <stdlib.h>
#include <string.h>
#include "openmotion/om_math.h"
#include "openmotion/om_pf.h"
#include "om_test.h"

#define NP 128
#define DT_US 3500u
static om_pf_particle g_buf[NP], g_copy[NP];

static int quick(void)
{
    const char *q = getenv("OM_TEST_QUICK");
    return q != NULL && q[0] == '1';
}

/* ---- synthetic IMU ---------------------------------------------------------------- */
typedef struct {
    om_rng rng;
    om_quat q;      /* truth, sensor-to-NED */
    om_vec3 bias;   /* true gyro bias */
    uint32_t t_us;
    long k;
    int still;      /* 1: no rotation */
} sim_t;

static const om_vec3 *mag_ned(void)
{
    /* 48 uT, dip 60 deg */
    static const om_vec3 m = {OM_R(24.0), OM_R(0.0), OM_R(41.569)};
    return &m;
}

static void sim_init(sim_t *s, uint64_t seed, om_quat q0, om_vec3 bias, int still)
{
    om_rng_seed(&s->rng, seed);
    s->q = q0;
    s->bias = bias;
    s->t_us = 1000u;
    s->k = 0;
    s->still = still;
}

static om_vec3 noise3(om_rng *r, om_real sd)
{
    om_real a = om_rng_normal(r), b = om_rng_normal(r), c = om_rng_normal(r);
    return om_v3(a * sd, b * sd, c * sd);
}

/* next sample; truth advanced by the noise-free rate over DT */
static om_imu_sample sim_next(sim_t *s)
{
    om_imu_sample o;
    om_real t = (om_real)s->k * OM_R(0.0035);
    om_vec3 w = s->still ? om_v3(OM_R(0.0), OM_R(0.0), OM_R(0.0))
                         : om_v3(OM_R(0.6) * om_sin(OM_R(0.5) * t), OM_R(0.5) * om_cos(OM_R(0.3) * t), OM_R(0.4));
    if (s->k > 0) {
        s->q = om_quat_integrate(s->q, w, OM_R(0.0035));
    }
    o.t_us = s->t_us;
    o.has = OM_HAS_GYRO | OM_HAS_ACC | OM_HAS_MAG;
    o.gyro_rad_s = om_v3_add(om_v3_add(w, s->bias), noise3(&s->rng, OM_R(0.002)));
    o.acc_m_s2 = om_v3_add(om_quat_rotate_inv(s->q, om_v3(OM_R(0.0), OM_R(0.0), -OM_GRAVITY_M_S2)),
                           noise3(&s->rng, OM_R(0.05)));
    o.mag_ut = om_v3_add(om_quat_rotate_inv(s->q, *mag_ned()), noise3(&s->rng, OM_R(0.3)));
    s->t_us += DT_US;
    s->k++;
    return o;
}

static void step(om_pf *f, const om_imu_sample *x)
{
    om_status st = om_pf_update(f, x);
    (void)st;
}

static om_pf_config cfg_default(void)
{
    om_pf_config c = OM_PF_CONFIG_DEFAULT;
    return c;
}

/* the model matched to the simulated sensors (the defaults are tuned for real data, whose errors
 * are larger and correlated): raw accelerometer, its noise levels, and bias dynamics for the
 * particle cloud (see test_pf_tracks_rotating_trajectory) */
static om_pf_config cfg_matched(void)
{
    om_pf_config c = OM_PF_CONFIG_DEFAULT;
    c.acc_lp_tau_s = OM_R(0.0);
    c.obs.sigma_acc_m_s2 = OM_R(0.1);
    c.obs.sigma_mag_ut = OM_R(0.6);
    c.bias_rw_rad_s2_rthz = OM_R(3e-3);
    return c;
}

static double err_deg(const om_pf *f, om_quat truth)
{
    return (double)(om_quat_angle(om_pf_get_quat(f), truth) * OM_RAD2DEG);
}

/* ---- tests ------------------------------------------------------------------------------- */

static void test_pf_init_validates_config_and_buffer(void)
{
    om_pf f;
    om_pf_config c = cfg_default();
    OM_CHECK(om_pf_init(&f, &c, g_buf, NP) == OM_OK);
    OM_CHECK(om_pf_init(NULL, &c, g_buf, NP) == OM_E_ARG);
    OM_CHECK(om_pf_init(&f, NULL, g_buf, NP) == OM_E_ARG);
    OM_CHECK(om_pf_init(&f, &c, NULL, NP) == OM_E_ARG);
    OM_CHECK(om_pf_init(&f, &c, g_buf, OM_PF_MIN_N - 1u) == OM_E_ARG);
    OM_CHECK(om_pf_init(&f, &c, g_buf, OM_PF_MIN_N) == OM_OK);
    c.resample_frac = OM_R(0.0);
    OM_CHECK(om_pf_init(&f, &c, g_buf, NP) == OM_E_ARG);
    c = cfg_default(); c.resample_frac = OM_R(1.5);
    OM_CHECK(om_pf_init(&f, &c, g_buf, NP) == OM_E_ARG);
    c = cfg_default(); c.roughen_h = OM_R(1.0);
    OM_CHECK(om_pf_init(&f, &c, g_buf, NP) == OM_E_ARG);
    c = cfg_default(); c.roughen_tilt_h = OM_R(1.0);
    OM_CHECK(om_pf_init(&f, &c, g_buf, NP) == OM_E_ARG);
    c = cfg_default(); c.roughen_tilt_h = OM_R(-0.1);
    OM_CHECK(om_pf_init(&f, &c, g_buf, NP) == OM_E_ARG);
    c = cfg_default(); c.gyro_noise_rad_s_rthz = OM_R(0.0);
    OM_CHECK(om_pf_init(&f, &c, g_buf, NP) == OM_E_ARG);
    c = cfg_default(); c.reinit_loglik = OM_R(1.0);
    OM_CHECK(om_pf_init(&f, &c, g_buf, NP) == OM_E_ARG);
    c = cfg_default(); c.max_dt_s = OM_R(0.0) / OM_R(0.0);
    OM_CHECK(om_pf_init(&f, &c, g_buf, NP) == OM_E_ARG);
    c = cfg_default(); c.obs.sigma_acc_m_s2 = OM_R(-1.0);
    OM_CHECK(om_pf_init(&f, &c, g_buf, NP) == OM_E_ARG);
    c = cfg_default(); c.use_mag = 2;
    OM_CHECK(om_pf_init(&f, &c, g_buf, NP) == OM_E_ARG);
    c = cfg_default(); c.mag_outlier_prob = OM_R(1.0);
    OM_CHECK(om_pf_init(&f, &c, g_buf, NP) == OM_E_ARG);
    OM_CHECK(OM_PF_PARTICLE_BYTES == 7u * sizeof(om_real));
}

static void test_pf_rejects_set_quat_nan_and_zero(void)
{
    om_pf f;
    om_pf_config c = cfg_default();
    OM_CHECK(om_pf_init(&f, &c, g_buf, NP) == OM_OK);
    OM_CHECK(om_pf_set_quat(&f, om_q(OM_R(0.0), OM_R(0.0), OM_R(0.0), OM_R(0.0))) == OM_E_ARG);
    OM_CHECK(om_pf_set_quat(&f, om_q(OM_R(0.0) / OM_R(0.0), OM_R(0.0), OM_R(0.0), OM_R(0.0))) == OM_E_ARG);
    OM_CHECK(om_pf_set_quat(&f, om_q(OM_R(2.0), OM_R(0.0), OM_R(0.0), OM_R(0.0))) == OM_OK);
    OM_CHECK(om_quat_angle(om_pf_get_quat(&f), om_quat_identity()) < OM_R(1e-6));
}

/* Tracking on the rotating 9D trajectory with the model matched to the simulation: the RMS error
 * over the second half of 20 s. With 0.05 m/s^2 / 0.3 uT sensor noise the attitude is determined
 * to ~0.1 deg; the bound 1 deg leaves room for the Monte-Carlo error of N = 128 particles and
 * the bias still converging (a wrong bias of 0.005 rad/s costs ~0.3 deg of lag). */
static void test_pf_tracks_rotating_trajectory(void)
{
    om_pf f;
    om_pf_config c = cfg_default();
    sim_t s;
    long k, n = 285 * 20;
    double e2 = 0;
    long m = 0;
    int nonfinite = 0;
    c.seed = 11u;
    /* the model matched to the simulation: raw accelerometer, its noise levels */
    c.acc_lp_tau_s = OM_R(0.0);
    c.obs.sigma_acc_m_s2 = OM_R(0.1);
    c.obs.sigma_mag_ut = OM_R(0.6);
    /* a static parameter (the bias) needs artificial dynamics in a particle filter, or its cloud
       collapses onto the first survivors (Liu & West 2001); BROAD's defaults lean on the
       zero-rate likelihood at rest instead, which this trajectory never offers */
    c.bias_rw_rad_s2_rthz = OM_R(3e-3);
    sim_init(&s, 5, om_quat_from_euler(OM_R(0.3), OM_R(-0.2), OM_R(1.0)), om_v3(OM_R(0.01), OM_R(-0.02), OM_R(0.015)), 0);
    OM_CHECK(om_pf_init(&f, &c, g_buf, NP) == OM_OK);
    for (k = 0; k < n; k++) {
        om_imu_sample x = sim_next(&s);
        step(&f, &x);
        if (!om_quat_isfinite(om_pf_get_quat(&f))) nonfinite++;
        if (getenv("PF_DEBUG") && k % 285 == 0) {
            om_vec3 b = om_pf_get_bias(&f);
            printf("t %ld err %.2f bias %.4f %.4f %.4f\n", k / 285, err_deg(&f, s.q), (double)b.x, (double)b.y, (double)b.z);
        }
        if (k > n / 2) {
            double e = err_deg(&f, s.q);
            e2 += e * e;
            m++;
        }
    }
    OM_CHECK(nonfinite == 0);
    OM_CHECK_LE(sqrt(e2 / (double)m), 1.0);
}

/* Start 90 deg away (set_quat) on the static trajectory: the filter must find the truth. The
 * cloud (sigma_att0 = 3 deg) cannot explain gravity 90 deg away, so the innovation gate rejects it,
 * the lock-out (2 s) lets it through, every weight underflows and the cloud is redrawn wide
 * (sigma_reinit = 17 deg) until the truth is inside: all counted. Bound 2 deg after 30 s. */
static void test_pf_converges_from_large_initial_error(void)
{
    om_pf f;
    om_pf_config c = cfg_default();
    sim_t s;
    long k, n = 285 * 30;
    om_quat q0 = om_quat_from_euler(OM_R(0.2), OM_R(0.1), OM_R(-0.5));
    c = cfg_matched();
    c.seed = 3u;
    sim_init(&s, 9, q0, om_v3(OM_R(0.005), OM_R(0.0), OM_R(-0.01)), 1);
    OM_CHECK(om_pf_init(&f, &c, g_buf, NP) == OM_OK);
    OM_CHECK(om_pf_set_quat(&f, om_quat_mul(q0, om_quat_from_rotvec(om_v3(OM_R(1.2), OM_R(0.0), OM_R(0.9))))) == OM_OK);
    OM_CHECK(err_deg(&f, q0) > 85.0);
    for (k = 0; k < n; k++) {
        om_imu_sample x = sim_next(&s);
        step(&f, &x);
    }
    OM_CHECK_LE(err_deg(&f, s.q), 2.0);
    OM_CHECK(om_pf_get_stats(&f).reinits >= 1u);
}

/* N_eff: a wide cloud meeting an informative reading collapses (N_eff << N) and is resampled;
 * it never leaves [1, N]; without a reading the weights do not change (N_eff = N after a
 * resample). */
static void test_pf_neff_collapses_on_informative_reading_and_stays_in_range(void)
{
    om_pf f;
    om_pf_config c = cfg_default();
    sim_t s;
    long k;
    int out_of_range = 0;
    om_imu_sample x;
    c.sigma_att0_rad = OM_R(0.5);
    c.acc_nis_gate = OM_R(0.0);
    c.mag_nis_gate = OM_R(0.0);
    c.rest_gyro_rad_s = OM_R(0.0); /* no zero-rate likelihood: gyro-only steps carry no evidence */
    sim_init(&s, 21, om_quat_identity(), om_v3(OM_R(0.0), OM_R(0.0), OM_R(0.0)), 1);
    OM_CHECK(om_pf_init(&f, &c, g_buf, NP) == OM_OK);
    OM_CHECK(om_pf_set_quat(&f, om_quat_identity()) == OM_OK);
    x = sim_next(&s);
    step(&f, &x);
    /* 29 deg of spread per axis against a 9 deg gravity likelihood: most particles die */
    OM_CHECK_LE(om_pf_get_neff(&f), 0.5 * NP);
    OM_CHECK((om_pf_get_flags(&f) & OM_PF_RESAMPLED) != 0u);
    for (k = 0; k < 2000; k++) {
        om_real ne;
        x = sim_next(&s);
        step(&f, &x);
        ne = om_pf_get_neff(&f);
        if (!(ne >= OM_R(1.0) && ne <= (om_real)NP)) out_of_range++;
    }
    OM_CHECK(out_of_range == 0);
    /* gyro only: weights unchanged; the last step resampled or had N_eff >= frac N before */
    x = sim_next(&s);
    x.has = OM_HAS_GYRO;
    {
        om_real before = om_pf_get_neff(&f);
        uint32_t fl;
        step(&f, &x);
        fl = om_pf_get_flags(&f);
        if ((fl & OM_PF_RESAMPLED) == 0u) {
            OM_CHECK_NEAR(om_pf_get_neff(&f), before, 1e-3 * (double)before);
        }
    }
}

/* Resampling keeps the weighted mean: after a resampling step the equally weighted cloud's mean
 * (read from the caller's buffer) equals the weighted mean the filter reported. Tolerance: the
 * mean of N resampled + jittered particles differs from the weighted mean by about
 * sigma_cloud sqrt((1 + h^2) / N_eff-ish); 5 sigma_cloud / sqrt(N) per axis is > 4 standard errors. */
static void test_pf_resampling_preserves_weighted_mean(void)
{
    om_pf f;
    om_pf_config c = cfg_default();
    sim_t s;
    long k;
    int checked = 0, bad = 0;
    c.sigma_att0_rad = OM_R(0.2);
    sim_init(&s, 33, om_quat_identity(), om_v3(OM_R(0.0), OM_R(0.0), OM_R(0.0)), 0);
    OM_CHECK(om_pf_init(&f, &c, g_buf, NP) == OM_OK);
    OM_CHECK(om_pf_set_quat(&f, om_quat_identity()) == OM_OK);
    for (k = 0; k < 3000 && checked < 20; k++) {
        om_imu_sample x = sim_next(&s);
        step(&f, &x);
        if ((om_pf_get_flags(&f) & OM_PF_RESAMPLED) != 0u) {
            /* stored errors are relative to q (x) pend^* */
            om_quat qp = om_quat_mul(om_pf_get_quat(&f), om_quat_conj(f.pend));
            double m[3] = {0, 0, 0}, v = 0, mb[3] = {0, 0, 0}, vb = 0;
            om_real pm[3];
            om_quat dq;
            om_vec3 b = om_pf_get_bias(&f);
            int i, j;
            for (i = 0; i < NP; i++)
                for (j = 0; j < 3; j++) {
                    m[j] += (double)g_buf[i].x[j] / NP;
                    mb[j] += (double)g_buf[i].x[3 + j] / NP;
                }
            for (i = 0; i < NP; i++)
                for (j = 0; j < 3; j++) {
                    v += ((double)g_buf[i].x[j] - m[j]) * ((double)g_buf[i].x[j] - m[j]) / (3.0 * NP);
                    vb += ((double)g_buf[i].x[3 + j] - mb[j]) * ((double)g_buf[i].x[3 + j] - mb[j]) / (3.0 * NP);
                }
            pm[0] = (om_real)m[0]; pm[1] = (om_real)m[1]; pm[2] = (om_real)m[2];
            {
                /* GRP of the cloud mean -> quaternion (a = 1, f = 4) */
                om_real p2 = pm[0] * pm[0] + pm[1] * pm[1] + pm[2] * pm[2];
                om_real sc = OM_R(1.0) / (OM_R(16.0) + p2);
                dq = om_q((OM_R(16.0) - p2) * sc, OM_R(8.0) * pm[0] * sc, OM_R(8.0) * pm[1] * sc, OM_R(8.0) * pm[2] * sc);
            }
            if ((double)om_quat_angle(om_quat_mul(qp, dq), om_pf_get_quat(&f)) > 5.0 * sqrt(3.0 * v / NP) + 1e-5) bad++;
            if (fabs((double)b.x - mb[0]) > 5.0 * sqrt(vb / NP) + 1e-7) bad++;
            checked++;
        }
    }
    OM_CHECK(checked >= 5);
    OM_CHECK(bad == 0);
}

/* A reading no particle can explain (gravity upside down, innovation gate off): every weight
 * underflows; the cloud is re-initialised around the last estimate, counted, never NaN. */
static void test_pf_all_weights_underflow_reinitialises(void)
{
    om_pf f;
    om_pf_config c = cfg_default();
    sim_t s;
    long k;
    om_imu_sample x;
    om_quat before;
    c = cfg_matched();
    c.acc_nis_gate = OM_R(0.0);
    c.mag_nis_gate = OM_R(0.0);
    c = cfg_matched(); /* raw readings, so one reading is the whole evidence */
    sim_init(&s, 44, om_quat_identity(), om_v3(OM_R(0.0), OM_R(0.0), OM_R(0.0)), 1);
    OM_CHECK(om_pf_init(&f, &c, g_buf, NP) == OM_OK);
    for (k = 0; k < 500; k++) {
        x = sim_next(&s);
        step(&f, &x);
    }
    OM_CHECK(om_pf_get_stats(&f).reinits == 0u);
    before = om_pf_get_quat(&f);
    x = sim_next(&s);
    x.acc_m_s2 = om_v3_scale(x.acc_m_s2, OM_R(-1.0));
    x.has = OM_HAS_GYRO | OM_HAS_ACC;
    step(&f, &x);
    OM_CHECK((om_pf_get_flags(&f) & OM_PF_REINIT) != 0u);
    OM_CHECK(om_pf_get_stats(&f).reinits == 1u);
    OM_CHECK(om_quat_isfinite(om_pf_get_quat(&f)));
    /* around the last good estimate: only one step of propagation away */
    OM_CHECK_LE(om_quat_angle(om_pf_get_quat(&f), before), OM_R(0.01));
    for (k = 0; k < 285 * 30; k++) {
        x = sim_next(&s);
        step(&f, &x);
    }
    OM_CHECK_LE(err_deg(&f, s.q), 2.0);
}

/* Runs two filters on the same data, one getting a corrupted reading, the other the same sample
 * with that sensor's bit cleared (or the sample skipped): they must stay identical. */
static void run_pair(int what, int *identical, int *status_ok, int *flag_ok)
{
    static om_pf_particle b1[NP], b2[NP];
    om_pf f1, f2;
    om_pf_config c = cfg_default();
    sim_t s;
    long k;
    const om_real nan = OM_R(0.0) / OM_R(0.0), inf = OM_R(1.0) / OM_R(0.0);
    *identical = 1; *status_ok = 1; *flag_ok = 1;
    sim_init(&s, 55, om_quat_from_euler(OM_R(0.1), OM_R(0.2), OM_R(0.3)), om_v3(OM_R(0.01), OM_R(0.0), OM_R(0.0)), 0);
    if (om_pf_init(&f1, &c, b1, NP) != OM_OK || om_pf_init(&f2, &c, b2, NP) != OM_OK) {
        *identical = 0;
        return;
    }
    for (k = 0; k < 3000; k++) {
        om_imu_sample x = sim_next(&s), y = x;
        om_status st1, st2 = OM_OK;
        int bad = k > 100 && k % 7 == 0;
        if (bad) {
            switch (what) {
            case 0: x.acc_m_s2.y = nan; y.has &= (uint8_t)~OM_HAS_ACC; break;
            case 1: x.acc_m_s2 = om_v3(OM_R(0.0), OM_R(0.0), OM_R(0.0)); y.has &= (uint8_t)~OM_HAS_ACC; break;
            case 2: x.mag_ut.z = inf; y.has &= (uint8_t)~OM_HAS_MAG; break;
            case 3: x.mag_ut = om_v3(OM_R(0.0), OM_R(0.0), OM_R(0.0)); y.has &= (uint8_t)~OM_HAS_MAG; break;
            default: x.gyro_rad_s.x = nan; break; /* the whole sample is rejected: f2 skips it */
            }
        }
        st1 = om_pf_update(&f1, &x);
        if (!(bad && what == 4)) st2 = om_pf_update(&f2, &y);
        if (bad) {
            uint32_t fl = om_pf_get_flags(&f1);
            if (what <= 1 && !(st1 == OM_PARTIAL && (fl & OM_PF_ACC_INVALID))) *flag_ok = 0;
            if ((what == 2 || what == 3) && !(st1 == OM_PARTIAL && (fl & OM_PF_MAG_INVALID))) *flag_ok = 0;
            if (what == 4 && !(st1 == OM_E_INPUT && (fl & OM_PF_BAD_GYRO))) *flag_ok = 0;
        } else if (st1 != st2) {
            *status_ok = 0;
        }
        {
            om_quat q1 = om_pf_get_quat(&f1), q2 = om_pf_get_quat(&f2);
            if (!om_quat_isfinite(q1) || q1.w != q2.w || q1.x != q2.x || q1.y != q2.y || q1.z != q2.z) *identical = 0;
        }
    }
    /* and it kept tracking: the error at this one instant (10.5 s) is seed-noisy; over 24 sim and
       filter seeds it spanned 0.25-5.7 deg with either normal generator of om_rng (mean 2.3), so
       the bound is 8 deg; a filter that lost track is tens of degrees off */
    if (!(err_deg(&f1, s.q) < 8.0)) *identical = 0;
}

static void test_pf_rejects_nan_and_zero_acc_like_a_missing_reading(void)
{
    int id, st, fl;
    run_pair(0, &id, &st, &fl);
    OM_CHECK(id && st && fl);
    run_pair(1, &id, &st, &fl);
    OM_CHECK(id && st && fl);
}

static void test_pf_rejects_inf_and_zero_mag_like_a_missing_reading(void)
{
    int id, st, fl;
    run_pair(2, &id, &st, &fl);
    OM_CHECK(id && st && fl);
    run_pair(3, &id, &st, &fl);
    OM_CHECK(id && st && fl);
}

static void test_pf_rejects_nan_gyro_sample_state_unchanged(void)
{
    int id, st, fl;
    run_pair(4, &id, &st, &fl);
    OM_CHECK(id && st && fl);
}

static void test_pf_rejects_bad_dt_and_restarts_timing(void)
{
    om_pf f;
    om_pf_config c = cfg_default();
    sim_t s;
    om_imu_sample x;
    om_quat q;
    int k;
    sim_init(&s, 66, om_quat_identity(), om_v3(OM_R(0.0), OM_R(0.0), OM_R(0.0)), 0);
    OM_CHECK(om_pf_init(&f, &c, g_buf, NP) == OM_OK);
    for (k = 0; k < 100; k++) {
        x = sim_next(&s);
        step(&f, &x);
    }
    q = om_pf_get_quat(&f);
    memcpy(g_copy, g_buf, sizeof g_buf);
    /* same timestamp again: dt = 0 */
    OM_CHECK(om_pf_update(&f, &x) == OM_E_INPUT);
    OM_CHECK((om_pf_get_flags(&f) & OM_PF_BAD_DT) != 0u);
    {
        om_quat q2 = om_pf_get_quat(&f);
        OM_CHECK(memcmp(&q, &q2, sizeof q) == 0);
    }
    /* backwards in time wraps to a huge dt */
    x.t_us -= 10000u;
    OM_CHECK(om_pf_update(&f, &x) == OM_E_INPUT);
    {
        om_quat q2 = om_pf_get_quat(&f);
        OM_CHECK(memcmp(&q, &q2, sizeof q) == 0);
        OM_CHECK(memcmp(g_copy, g_buf, sizeof g_buf) == 0); /* the cloud untouched */
    }
    /* a 2 s gap (> max_dt_s) */
    x.t_us += 2000000u;
    OM_CHECK(om_pf_update(&f, &x) == OM_E_INPUT);
    OM_CHECK(om_pf_get_stats(&f).input_rejected == 3u);
    /* timing restarted at that sample: the next regular step is accepted */
    x.t_us += DT_US;
    OM_CHECK(om_pf_update(&f, &x) >= OM_OK);
}

/* Random garbage on every channel for many steps: never a non-finite or non-unit output. */
static void test_pf_output_finite_under_garbage(void)
{
    om_pf f;
    om_pf_config c = cfg_default();
    om_rng r;
    long k, n = quick() ? 5000 : 30000;
    int bad = 0;
    const om_real vals[8] = {OM_R(0.0) / OM_R(0.0), OM_R(1.0) / OM_R(0.0), -OM_R(1.0) / OM_R(0.0), OM_R(0.0),
                             OM_R(1e30), OM_R(-1e-30), OM_R(9.8), OM_R(40.0)};
    uint32_t t = 0;
    om_rng_seed(&r, 77);
    OM_CHECK(om_pf_init(&f, &c, g_buf, NP) == OM_OK);
    for (k = 0; k < n; k++) {
        om_imu_sample x;
        om_real *v = &x.gyro_rad_s.x;
        int i;
        x.has = (uint8_t)(om_rng_u32(&r) & 7u);
        x.gyro_rad_s = om_v3(OM_R(0.1), OM_R(-0.2), OM_R(0.05));
        x.acc_m_s2 = om_v3(OM_R(0.0), OM_R(0.5), OM_R(-9.7));
        x.mag_ut = om_v3(OM_R(20.0), OM_R(3.0), OM_R(40.0));
        for (i = 0; i < 9; i++) {
            uint32_t u = om_rng_u32(&r);
            if ((u & 15u) == 0u) (&v[0])[i] = vals[(u >> 4) & 7u];
            else (&v[0])[i] += (om_rng_uniform(&r) - OM_R(0.5)) * OM_R(4.0);
        }
        t += (om_rng_u32(&r) & 63u) == 0u ? om_rng_u32(&r) : DT_US;
        x.t_us = t;
        step(&f, &x);
        {
            om_quat q = om_pf_get_quat(&f);
            om_vec3 b = om_pf_get_bias(&f);
            if (!om_quat_isfinite(q) || om_fabs(om_quat_norm(q) - OM_R(1.0)) > OM_R(1e-4) || !om_v3_isfinite(b) ||
                !om_isfinite(om_pf_get_neff(&f)))
                bad++;
        }
    }
    OM_CHECK(bad == 0);
}

/* Multi-rate: magnetometer at 1/10 of the gyro rate, accelerometer at 1/2: still tracks. */
static void test_pf_multirate_input_tracks(void)
{
    om_pf f;
    om_pf_config c = cfg_default();
    sim_t s;
    long k, n = 285 * 20;
    sim_init(&s, 88, om_quat_from_euler(OM_R(-0.4), OM_R(0.3), OM_R(2.0)), om_v3(OM_R(0.0), OM_R(0.01), OM_R(0.0)), 0);
    OM_CHECK(om_pf_init(&f, &c, g_buf, NP) == OM_OK);
    for (k = 0; k < n; k++) {
        om_imu_sample x = sim_next(&s);
        om_status st;
        if (k % 10 != 0) x.has &= (uint8_t)~OM_HAS_MAG;
        if (k % 2 != 0) x.has &= (uint8_t)~OM_HAS_ACC;
        st = om_pf_update(&f, &x);
        if (k > 0 && st == OM_E_NODATA) break;
    }
    OM_CHECK_LE(err_deg(&f, s.q), 3.0);
}

/* Mean tilt error (deg) over the 10 s after a 3 deg step of the gravity direction (turned
 * about the sensor x axis) on a still device whose accelerometer has a reading every
 * `every`-th sample only (gyro 285 Hz), random stream `seed`. */
static double tilt_step_mean_err(int every, uint64_t seed)
{
    om_pf f;
    om_pf_config c = cfg_default();
    sim_t s;
    const om_quat turn = om_quat_from_rotvec(om_v3(OM_R(3.0) * OM_DEG2RAD, OM_R(0.0), OM_R(0.0)));
    om_quat q_new = om_quat_identity();
    double sum = 0.0;
    long k, n0 = 285 * 10, n = n0 + 285 * 10;
    c.rest_gyro_rad_s = OM_R(0.0); /* no rest updates: the same model at every rate */
    c.seed = (uint32_t)seed;
    sim_init(&s, seed, om_quat_from_euler(OM_R(0.1), OM_R(-0.05), OM_R(0.3)), om_v3(OM_R(0.0), OM_R(0.0), OM_R(0.0)), 1);
    OM_CHECK(om_pf_init(&f, &c, g_buf, NP) == OM_OK);
    for (k = 0; k < n; k++) {
        om_imu_sample x = sim_next(&s);
        if (k == n0) q_new = om_quat_mul(s.q, om_quat_conj(turn));
        if (k >= n0) x.acc_m_s2 = om_quat_rotate(turn, x.acc_m_s2);
        if (k % every != 0) x.has &= (uint8_t)~OM_HAS_ACC;
        step(&f, &x);
        if (k >= n0) {
            om_vec3 ue = om_quat_rotate_inv(om_pf_get_quat(&f), om_v3(OM_R(0.0), OM_R(0.0), OM_R(1.0)));
            om_vec3 ut = om_quat_rotate_inv(q_new, om_v3(OM_R(0.0), OM_R(0.0), OM_R(1.0)));
            sum += (double)(om_atan2(om_v3_norm(om_v3_cross(ue, ut)), om_v3_dot(ue, ut)) * OM_RAD2DEG);
        }
    }
    return sum / (double)(n - n0);
}

/* Multi-rate input, as om_mekf: an accelerometer reading every n-th sample carries the
 * information of the n samples since the last one (its likelihood, and the low-pass over
 * that time), so the tilt responds as with a reading every sample. Mean over seeds 1-12 of
 * the mean error after the step (a particle cloud is chaotic: one seed moves it by 20 %):
 * measured 1.194 deg with the accelerometer at 285 Hz, 1.203 deg at 71 Hz (the double, -Os and
 * own-math builds within 6 %); before (each reading as one sample), 1.510 deg at 71 Hz. */
#ifndef NSEED
#define NSEED 12
#endif
static void test_pf_tilt_response_independent_of_acc_rate(void)
{
    double a = 0.0, b = 0.0;
    uint64_t seed;
    for (seed = 1; seed <= NSEED; seed++) {
        a += tilt_step_mean_err(1, seed) / NSEED;
        b += tilt_step_mean_err(4, seed) / NSEED;
    }
    if (getenv("OM_PF_PRINT") != NULL) {
        printf("tilt step: mean error, acc every sample %.3f deg, every 4th %.3f deg\n", a, b);
    }
    OM_CHECK_LE(fabs(b / a - 1.0), 0.12);
}

static void test_pf_same_seed_same_output(void)
{
    static om_pf_particle b1[NP], b2[NP];
    om_pf f1, f2;
    om_pf_config c = cfg_default();
    sim_t s;
    long k;
    int same = 1;
    sim_init(&s, 99, om_quat_identity(), om_v3(OM_R(0.0), OM_R(0.0), OM_R(0.0)), 0);
    OM_CHECK(om_pf_init(&f1, &c, b1, NP) == OM_OK);
    OM_CHECK(om_pf_init(&f2, &c, b2, NP) == OM_OK);
    for (k = 0; k < 1000; k++) {
        om_imu_sample x = sim_next(&s);
        om_quat q1, q2;
        step(&f1, &x);
        step(&f2, &x);
        q1 = om_pf_get_quat(&f1);
        q2 = om_pf_get_quat(&f2);
        if (memcmp(&q1, &q2, sizeof q1) != 0) same = 0;
    }
    OM_CHECK(same);
}

/* Multi-modal prior: the truth is one of four headings 90 deg apart (om_pf_set_modes). At rest the
 * first readings weight the modes (the others' heading error is >= 90 deg: log-likelihood <= -1/var
 * of the heading, var ~ (sigma_mag / B_h)^2 ~ 0.04 rad^2 -> <= -25 per reading), so after 1 s the
 * estimate is at the true mode: within 3 deg (the cloud's sigma_att0 spread, 3 deg, with the
 * static readings' noise averaging it down). Bad arguments are refused. */
static void test_pf_set_modes_selects_the_true_mode(void)
{
    om_pf f;
    om_pf_config c = cfg_matched();
    sim_t s;
    long k;
    int j;
    om_quat q0 = om_quat_from_euler(OM_R(0.1), OM_R(-0.2), OM_R(0.7)), m[4];
    for (j = 0; j < 4; j++) {
        /* the truth is mode 2: modes R_z(90 deg (j - 2)) q0 */
        m[j] = om_quat_mul(om_quat_from_rotvec(om_v3(OM_R(0.0), OM_R(0.0), OM_R(1.5707963) * (om_real)(j - 2))), q0);
    }
    OM_CHECK(om_pf_init(&f, &c, g_buf, NP) == OM_OK);
    OM_CHECK(om_pf_set_modes(NULL, m, 4u) == OM_E_ARG);
    OM_CHECK(om_pf_set_modes(&f, NULL, 4u) == OM_E_ARG);
    OM_CHECK(om_pf_set_modes(&f, m, 0u) == OM_E_ARG);
    OM_CHECK(om_pf_set_modes(&f, m, OM_PF_MAX_MODES + 1u) == OM_E_ARG);
    {
        om_quat bad[2];
        bad[0] = m[0];
        bad[1] = om_q(OM_R(0.0), OM_R(0.0), OM_R(0.0), OM_R(0.0));
        OM_CHECK(om_pf_set_modes(&f, bad, 2u) == OM_E_ARG);
    }
    OM_CHECK(om_pf_set_modes(&f, m, 4u) == OM_OK);
    OM_CHECK(err_deg(&f, q0) > 170.0); /* the reference starts at modes[0], 180 deg off */
    sim_init(&s, 5, q0, om_v3(OM_R(0.0), OM_R(0.0), OM_R(0.0)), 1);
    for (k = 0; k < 285; k++) {
        om_imu_sample x = sim_next(&s);
        step(&f, &x);
    }
    OM_CHECK_LE(err_deg(&f, s.q), 3.0);
    OM_CHECK(om_pf_get_stats(&f).reinits == 0u);
}

/* Gyro-only steps of 2.5 rad (10 rad/s for 0.25 s): the nominal and every particle's propagation
 * take the large-angle path of the step rotation (om_quat_from_rotvec; halving, series and
 * squaring when built for size). With the noise and the initial spread at 1e-6 the cloud stays a
 * point, so the estimate is the exact rotation exp(w T / 2) about the fixed axis up to float
 * rounding: ~1e-7 rad per operation, a few dozen per step, 8 steps: < 1e-5 rad; the bound is
 * 1e-4 rad. A 4th-order series without the halving is 5e-3 rad off per step at 2.5 rad. */
static void test_pf_propagates_large_gyro_steps_exactly(void)
{
    static om_pf_particle buf[OM_PF_MIN_N * 8u];
    om_pf f;
    om_pf_config c = OM_PF_CONFIG_DEFAULT;
    om_imu_sample x;
    const double w[3] = {6.0, -4.0, 6.928203230275509}; /* |w| = 10 rad/s */
    double th, n;
    om_quat truth;
    int k;
    c.gyro_noise_rad_s_rthz = OM_R(1e-6);
    c.bias_rw_rad_s2_rthz = OM_R(0.0);
    c.sigma_att0_rad = OM_R(1e-6);
    c.sigma_bias0_rad_s = OM_R(0.0);
    c.rest_gyro_rad_s = OM_R(0.0);
    OM_CHECK(om_pf_init(&f, &c, buf, OM_COUNTOF(buf)) == OM_OK);
    OM_CHECK(om_pf_set_quat(&f, om_quat_identity()) == OM_OK);
    memset(&x, 0, sizeof(x));
    x.has = OM_HAS_GYRO;
    x.gyro_rad_s = om_v3((om_real)w[0], (om_real)w[1], (om_real)w[2]);
    for (k = 0; k <= 8; k++) {
        x.t_us = 1000u + (uint32_t)k * 250000u; /* the first update starts the clock */
        OM_CHECK(om_pf_update(&f, &x) == OM_OK);
    }
    n = sqrt(w[0] * w[0] + w[1] * w[1] + w[2] * w[2]);
    th = n * 8.0 * 0.25;
    truth = om_q((om_real)cos(th / 2.0), (om_real)(sin(th / 2.0) * w[0] / n), (om_real)(sin(th / 2.0) * w[1] / n),
                 (om_real)(sin(th / 2.0) * w[2] / n));
    OM_CHECK_LE(om_quat_angle(om_pf_get_quat(&f), truth), OM_R(1e-4));
    OM_CHECK(om_pf_get_stats(&f).reinits == 0u);
}

/* tilt and heading spread of the cloud (white-box: patt, the cloud's attitude-error
 * covariance in the body frame, and the body vertical of the estimate), deg */
static void cloud_spread(const om_pf *f, double *tilt_deg, double *head_deg)
{
    om_vec3 u = om_attobs_up(om_quat_to_ned(om_pf_get_quat(f), f->cfg.frame));
    const om_real *P = f->patt;
    double uu = (double)(u.x * (P[0] * u.x + P[1] * u.y + P[2] * u.z) + u.y * (P[1] * u.x + P[3] * u.y + P[4] * u.z) +
                         u.z * (P[2] * u.x + P[4] * u.y + P[5] * u.z));
    double tr = (double)(P[0] + P[3] + P[5]);
    *tilt_deg = sqrt(tr - uu > 0 ? tr - uu : 0) * (double)OM_RAD2DEG;
    *head_deg = sqrt(uu > 0 ? uu : 0) * (double)OM_RAD2DEG;
}

/* The heading likelihood carries no tilt information: a static device seen by the gyro and
 * the magnetometer alone for 1 s (no accelerometer) must narrow the cloud's heading and leave
 * its tilt spread as drawn (plus the gyro's noise). The north pair alone, r.R(d)b, falls with
 * the tilt about east as fast as with heading: measured 4.1 -> 2.7 deg of tilt spread in 1 s
 * that way, 4.1 -> 4.4 now (the gyro's noise); heading 2.9 -> 0.8 both ways. Bounds: tilt spread >= 80 % of
 * drawn, heading <= 50 %. */
static void test_pf_heading_likelihood_leaves_tilt_spread(void)
{
    om_pf f;
    om_pf_config c = cfg_default();
    sim_t s;
    double t0, h0, t1, h1;
    long k;
    om_quat q0 = om_quat_from_euler(OM_R(0.3), OM_R(-0.2), OM_R(1.0));
    c.mag_nis_gate = OM_R(0.0);
    sim_init(&s, 21, q0, om_v3(OM_R(0.0), OM_R(0.0), OM_R(0.0)), 1);
    OM_CHECK(om_pf_init(&f, &c, g_buf, NP) == OM_OK);
    OM_CHECK(om_pf_set_quat(&f, q0) == OM_OK);
    cloud_spread(&f, &t0, &h0);
    for (k = 0; k < 286; k++) {
        om_imu_sample x = sim_next(&s);
        x.has = OM_HAS_GYRO | OM_HAS_MAG;
        step(&f, &x);
    }
    cloud_spread(&f, &t1, &h1);
    if (getenv("PF_DEBUG")) {
        printf("tilt spread %.2f -> %.2f deg, heading %.2f -> %.2f deg\n", t0, t1, h0, h1);
    }
    OM_CHECK(t1 >= 0.8 * t0);
    OM_CHECK_LE(h1, 0.5 * h0);
}

/* A gyro bias beyond the cloud's initial spread (0.055 rad/s, sigma_bias0 = 0.01 per axis),
 * through the noise of the simulator's `strong` preset (0.01 rad/s and 0.2 m/s^2 per axis per
 * reading at 100 Hz, here at 285 Hz), at a 2 s rest: the rest test (om_still, on 0.1 s means,
 * wide enough for an unlearned bias) finds the rest and its learned blocks move the cloud's bias
 * (1.5e-3 rad/s off, measured). Until the twentieth landing no single reading passed the old test
 * (|omega - b| < 0.035 rad/s each) and the weights alone could not reach a bias 3-4 spreads
 * off: 4.7e-2 rad/s off after 2 s. */
static void test_pf_learns_a_large_bias_at_a_noisy_rest(void)
{
    om_pf f;
    om_pf_config c = cfg_default();
    sim_t s;
    const om_vec3 b = om_v3(OM_R(0.03), OM_R(-0.03), OM_R(0.035));
    double e;
    long k;
    OM_CHECK(om_pf_init(&f, &c, g_buf, NP) == OM_OK);
    sim_init(&s, 11u, om_quat_from_euler(OM_R(0.2), OM_R(-0.1), OM_R(0.7)), b, 1);
    for (k = 0; k < 571; k++) { /* 2 s */
        om_imu_sample x = sim_next(&s);
        x.gyro_rad_s = om_v3_add(x.gyro_rad_s, noise3(&s.rng, OM_R(0.0098))); /* 0.01 with sim's 0.002 */
        x.acc_m_s2 = om_v3_add(x.acc_m_s2, noise3(&s.rng, OM_R(0.194)));
        step(&f, &x);
    }
    e = (double)om_v3_norm(om_v3_sub(om_pf_get_bias(&f), b));
    printf("  bias 0.055 rad/s at a 2 s noisy rest: learned to %.2g rad/s\n", e);
    OM_CHECK_LE(e, 3e-3);
}

/* After a lock-out the cloud is redrawn wide around the re-levelled estimate and re-acquires
 * the attitude; the weights that move it would also select the bias that explains the
 * acquisition's error. Static device, true bias 0, the start 90 deg off (set_quat), default
 * model with the rest detection off (the zero-rate likelihood would measure the bias anyway):
 * the bias mean is held for acc_lp_tau_s after the redraw. Single runs are chaotic, so the
 * statistic is the mean over filter seeds 1-8 at 10 s. Measured: |bias| 0.54 deg/s without the
 * hold, 0.35 with; error 2.45 / 1.61 deg. Bounds 0.45 deg/s and 2.0 deg (both fail without). */
static void test_pf_reinit_holds_bias_while_reacquiring(void)
{
    om_quat q0 = om_quat_from_euler(OM_R(0.2), OM_R(0.1), OM_R(-0.5));
    double sb = 0.0, se = 0.0;
    unsigned reinits = 0u;
    uint32_t seed;
    for (seed = 1u; seed <= 8u; seed++) {
        om_pf f;
        om_pf_config c = cfg_default();
        sim_t s;
        long k;
        c.rest_gyro_rad_s = OM_R(0.0);
        c.seed = (uint32_t)seed;
        sim_init(&s, 31, q0, om_v3(OM_R(0.0), OM_R(0.0), OM_R(0.0)), 1);
        OM_CHECK(om_pf_init(&f, &c, g_buf, NP) == OM_OK);
        OM_CHECK(om_pf_set_quat(&f, om_quat_mul(q0, om_quat_from_rotvec(om_v3(OM_R(1.2), OM_R(0.0), OM_R(0.9))))) ==
                 OM_OK);
        for (k = 0; k < 10 * 286; k++) {
            om_imu_sample x = sim_next(&s);
            step(&f, &x);
        }
        sb += (double)om_v3_norm(om_pf_get_bias(&f)) * (double)OM_RAD2DEG;
        se += err_deg(&f, q0);
        reinits += om_pf_get_stats(&f).reinits >= 1u ? 1u : 0u;
    }
    if (getenv("PF_DEBUG")) {
        printf("re-acquired: mean err %.2f deg, mean |bias| %.3f deg/s\n", se / 8.0, sb / 8.0);
    }
    OM_CHECK(reinits == 8u);
    OM_CHECK_LE(sb / 8.0, 0.45);
    OM_CHECK_LE(se / 8.0, 2.0);
}

/* As om_mekf (test_mekf_lasting_field_change_relearned_in_motion_not_at_rest), with the PF's
 * mag_relearn_s of 5 s: a lasting change of the field, 30 % stronger, is learned again after
 * 5 s of it in motion; at rest (the field also turned 30 deg in heading) it is never learned
 * and the heading holds. */
static void test_pf_lasting_field_change_relearned_in_motion_not_at_rest(void)
{
    int moving;
    for (moving = 0; moving < 2; moving++) {
        om_pf f;
        om_pf_config c = cfg_default();
        sim_t s;
        om_quat q0 = om_quat_from_euler(OM_R(0.2), OM_R(0.1), OM_R(-0.5));
        om_vec3 fnew = om_v3_scale(*mag_ned(), OM_R(1.3));
        long k, used = 0, late = 0;
        OM_CHECK_NEAR(c.mag_relearn_s, 5.0, 0.0); /* the default this test is written for */
        if (!moving) fnew = om_quat_rotate(om_quat_from_euler(OM_R(0.0), OM_R(0.0), OM_R(0.5236)), fnew);
        sim_init(&s, 41, q0, om_v3(OM_R(0.0), OM_R(0.0), OM_R(0.0)), !moving);
        OM_CHECK(om_pf_init(&f, &c, g_buf, NP) == OM_OK);
        for (k = 0; k < 40 * 286; k++) {
            om_imu_sample x = sim_next(&s);
            double t = (double)k * 0.0035;
            if (t >= 10.0) x.mag_ut = om_v3_add(om_quat_rotate_inv(s.q, fnew), noise3(&s.rng, OM_R(0.3)));
            step(&f, &x);
            if (t >= 25.0) {
                late++;
                used += (om_pf_get_flags(&f) & (OM_PF_MAG_GATED | OM_PF_MAG_INVALID)) == 0u;
            }
        }
        if (moving) {
            OM_CHECK(used > late * 9 / 10);
        } else {
            OM_CHECK(used == 0);
        }
        OM_CHECK_LE(err_deg(&f, s.q), 2.0);
    }
}

int main(void)
{
    OM_RUN(test_pf_init_validates_config_and_buffer);
    OM_RUN(test_pf_rejects_set_quat_nan_and_zero);
    OM_RUN(test_pf_tracks_rotating_trajectory);
    OM_RUN(test_pf_propagates_large_gyro_steps_exactly);
    OM_RUN(test_pf_converges_from_large_initial_error);
    OM_RUN(test_pf_set_modes_selects_the_true_mode);
    OM_RUN(test_pf_neff_collapses_on_informative_reading_and_stays_in_range);
    OM_RUN(test_pf_resampling_preserves_weighted_mean);
    OM_RUN(test_pf_all_weights_underflow_reinitialises);
    OM_RUN(test_pf_rejects_nan_and_zero_acc_like_a_missing_reading);
    OM_RUN(test_pf_rejects_inf_and_zero_mag_like_a_missing_reading);
    OM_RUN(test_pf_rejects_nan_gyro_sample_state_unchanged);
    OM_RUN(test_pf_rejects_bad_dt_and_restarts_timing);
    OM_RUN(test_pf_output_finite_under_garbage);
    OM_RUN(test_pf_multirate_input_tracks);
    OM_RUN(test_pf_tilt_response_independent_of_acc_rate);
    OM_RUN(test_pf_same_seed_same_output);
    OM_RUN(test_pf_heading_likelihood_leaves_tilt_spread);
    OM_RUN(test_pf_learns_a_large_bias_at_a_noisy_rest);
    OM_RUN(test_pf_reinit_holds_bias_while_reacquiring);
    OM_RUN(test_pf_lasting_field_change_relearned_in_motion_not_at_rest);
    OM_TEST_END("test_pf");
}
