/* test_mekf.c - the multiplicative EKF (om_mekf): configuration, initialisation, bad input,
 * timing, large-error recovery, covariance health, heading-only magnetometer. */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include "om_test.h"
#include "openmotion/om_mekf.h"

#define DT_US 3500u /* 285.7 Hz, the BROAD rate */
#define G OM_GRAVITY_M_S2

static const om_vec3 FIELD = {OM_R(16.0), OM_R(0.0), OM_R(41.0)}; /* NED, ~69 deg dip */

/* one update whose status the caller does not need (asserted elsewhere) */
static void step(om_mekf *f, const om_imu_sample *s)
{
    om_status st = om_mekf_update(f, s);
    (void)st;
}

static om_real deg(om_real rad) { return rad * OM_RAD2DEG; }

/* tiny deterministic generator (no libc rand: same sequence everywhere) */
static uint32_t rng_state = 12345u;
static om_real urand(void)
{
    rng_state = rng_state * 1664525u + 1013904223u;
    return (om_real)(rng_state >> 8) * (OM_R(1.0) / OM_R(16777216.0));
}

/* smooth random-ish motion: a sum of sines per axis */
static om_vec3 motion_rate(double t)
{
    return om_v3((om_real)(0.8 * sin(0.9 * t) + 0.3 * sin(2.3 * t + 1.0)),
                 (om_real)(-0.6 * cos(0.7 * t) + 0.2 * sin(1.9 * t)),
                 (om_real)(1.0 * sin(0.4 * t + 1.0) + 0.3 * cos(1.3 * t)));
}

static om_imu_sample make_sample(uint32_t t_us, om_quat qt, om_vec3 w_meas)
{
    om_imu_sample s;
    s.t_us = t_us;
    s.has = OM_HAS_GYRO | OM_HAS_ACC | OM_HAS_MAG;
    s.gyro_rad_s = w_meas;
    s.acc_m_s2 = om_quat_rotate_inv(qt, om_v3(OM_R(0.0), OM_R(0.0), -G));
    s.mag_ut = om_quat_rotate_inv(qt, FIELD);
    return s;
}

static om_mekf_config cfg_default(void)
{
    om_mekf_config c = OM_MEKF_CONFIG_DEFAULT;
    return c;
}

/* The paper's model on this file's noise-free synthetic data: raw accelerometer (no
 * low-pass), no rate-proportional noise, measurement noise at the sensor-spec level. The
 * defaults are tuned for real MEMS data, where they trade bias observability for
 * robustness to linear acceleration; the mechanics tested here do not depend on that. */
static om_mekf_config cfg_textbook(void)
{
    om_mekf_config c = OM_MEKF_CONFIG_DEFAULT;
    c.acc_tau_s = OM_R(0.0);
    c.sigma_rel_sqrt_s = OM_R(0.0);
    c.sigma_v_rad_s = OM_R(1e-3);
    c.obs.sigma_acc_m_s2 = OM_R(0.05);
    c.obs.sigma_mag_ut = OM_R(1.0);
    return c;
}

static om_real up_angle(om_quat a, om_quat b)
{
    om_vec3 ua = om_quat_rotate_inv(a, om_v3(OM_R(0.0), OM_R(0.0), OM_R(-1.0)));
    om_vec3 ub = om_quat_rotate_inv(b, om_v3(OM_R(0.0), OM_R(0.0), OM_R(-1.0)));
    return om_atan2(om_v3_norm(om_v3_cross(ua, ub)), om_v3_dot(ua, ub));
}

static int cov_symmetric_pd(const om_mekf *f)
{
    om_real p[36], l[36];
    int i, j, k;
    om_mekf_get_cov(f, p);
    for (i = 0; i < 6; i++) {
        for (j = 0; j < 6; j++) {
            if (p[i * 6 + j] != p[j * 6 + i] || !om_isfinite(p[i * 6 + j])) {
                return 0;
            }
        }
    }
    /* Cholesky in the working precision: every pivot must stay > 0 */
    for (j = 0; j < 6; j++) {
        om_real d = p[j * 6 + j];
        for (k = 0; k < j; k++) {
            d -= l[j * 6 + k] * l[j * 6 + k];
        }
        if (!(d > OM_R(0.0))) {
            return 0;
        }
        l[j * 6 + j] = om_sqrt(d);
        for (i = j + 1; i < 6; i++) {
            om_real s = p[i * 6 + j];
            for (k = 0; k < j; k++) {
                s -= l[i * 6 + k] * l[j * 6 + k];
            }
            l[i * 6 + j] = s / l[j * 6 + j];
        }
    }
    return 1;
}

/* the filter-owned numbers that define its estimate */
static int same_estimate(const om_mekf *a, const om_mekf *b)
{
    om_real pa[36], pb[36];
    om_quat qa = om_mekf_get_quat(a), qb = om_mekf_get_quat(b);
    om_vec3 ba = om_mekf_get_bias(a), bb = om_mekf_get_bias(b);
    om_mekf_get_cov(a, pa);
    om_mekf_get_cov(b, pb);
    return memcmp(&qa, &qb, sizeof qa) == 0 && memcmp(&ba, &bb, sizeof ba) == 0 && memcmp(pa, pb, sizeof pa) == 0;
}

static void test_mekf_config_validation(void)
{
    om_mekf f;
    om_mekf_config c = cfg_default();
    OM_CHECK(om_mekf_init(&f, &c) == OM_OK);
    OM_CHECK(om_mekf_init(NULL, &c) == OM_E_ARG);
    OM_CHECK(om_mekf_init(&f, NULL) == OM_E_ARG);
#define BAD(field, val)                                    \
    do {                                                   \
        c = cfg_default();                                 \
        c.field = val;                                     \
        OM_CHECK(om_mekf_init(&f, &c) == OM_E_ARG);        \
    } while (0)
    BAD(sigma_v_rad_s, OM_R(0.0));
    BAD(sigma_v_rad_s, (om_real)NAN);
    BAD(sigma_u_rad_s2, OM_R(-1.0));
    BAD(sigma_rel_sqrt_s, OM_R(-0.1));
    BAD(acc_tau_s, (om_real)INFINITY);
    BAD(nis_acc, OM_R(-1.0));
    BAD(p0_att_rad, OM_R(0.0));
    BAD(p0_att_rad, OM_R(100.0)); /* variance above the ceiling */
    BAD(p0_bias_rad_s, (om_real)NAN);
    BAD(max_dt_s, OM_R(0.0));
    BAD(rest_time_s, OM_R(0.0));
    BAD(relevel_rad, OM_R(4.0));
    BAD(use_mag, 2);
    BAD(frame, (om_frame)7);
    BAD(obs.sigma_acc_m_s2, OM_R(0.0));
    BAD(obs.mag_norm_gate, (om_real)NAN);
#undef BAD
}

static void test_mekf_initialises_from_first_acc_mag(void)
{
    om_mekf f;
    om_mekf_config c = cfg_default();
    om_quat qt = om_quat_from_euler(OM_R(0.4), OM_R(-0.3), OM_R(2.0));
    om_imu_sample s = make_sample(1000u, qt, om_v3(OM_R(0.0), OM_R(0.0), OM_R(0.0)));
    OM_CHECK(om_mekf_init(&f, &c) == OM_OK);
    OM_CHECK(!om_mekf_initialized(&f));
    /* gyro only: nothing to initialise from */
    s.has = OM_HAS_GYRO;
    OM_CHECK(om_mekf_update(&f, &s) == OM_E_NODATA);
    OM_CHECK(om_quat_angle(om_mekf_get_quat(&f), om_quat_identity()) == OM_R(0.0));
    s.has = OM_HAS_GYRO | OM_HAS_ACC | OM_HAS_MAG;
    s.t_us += DT_US;
    OM_CHECK(om_mekf_update(&f, &s) == OM_OK);
    OM_CHECK(om_mekf_get_flags(&f) & OM_MEKF_INIT);
    /* exact TRIAD on noise-free vectors: only rounding (a few float eps) remains */
    OM_CHECK_LE(om_quat_angle(om_mekf_get_quat(&f), qt), 1e-5);
}

static void test_mekf_enu_frame_is_a_frame_change_only(void)
{
    om_mekf a, b;
    om_mekf_config c = cfg_default(), ce = cfg_default(); /* kept by pointer: one per filter */
    om_quat qt = om_quat_from_euler(OM_R(0.1), OM_R(0.2), OM_R(0.3));
    om_imu_sample s = make_sample(0u, qt, om_v3(OM_R(0.01), OM_R(0.0), OM_R(0.0)));
    int k;
    OM_CHECK(om_mekf_init(&a, &c) == OM_OK);
    ce.frame = OM_FRAME_ENU;
    OM_CHECK(om_mekf_init(&b, &ce) == OM_OK);
    for (k = 0; k < 50; k++) {
        s.t_us = (uint32_t)k * DT_US;
        step(&a, &s);
        step(&b, &s);
    }
    OM_CHECK_LE(om_quat_angle(om_quat_from_ned(om_mekf_get_quat(&a), OM_FRAME_ENU), om_mekf_get_quat(&b)), 1e-6);
}

/* Runs a synthetic trajectory; returns the final attitude error (rad) and bias error. */
static om_real run_motion(om_mekf *f, om_quat q0, om_vec3 bias, double seconds, om_real *bias_err)
{
    om_quat qt = q0;
    int n = (int)(seconds / (DT_US * 1e-6)), k;
    for (k = 0; k < n; k++) {
        om_vec3 w = motion_rate(k * (DT_US * 1e-6));
        om_imu_sample s;
        qt = om_quat_integrate(qt, w, (om_real)(DT_US * 1e-6));
        s = make_sample((uint32_t)k * DT_US, qt, om_v3_add(w, bias));
        step(f, &s);
    }
    if (bias_err != NULL) {
        *bias_err = om_v3_norm(om_v3_sub(om_mekf_get_bias(f), bias));
    }
    return om_quat_angle(om_mekf_get_quat(f), qt);
}

static void test_mekf_tracks_rotation_and_learns_bias(void)
{
    om_mekf f;
    om_mekf_config c = cfg_textbook();
    om_real be, e;
    OM_CHECK(om_mekf_init(&f, &c) == OM_OK);
    e = run_motion(&f, om_quat_from_euler(OM_R(0.3), OM_R(-0.2), OM_R(1.0)),
                   om_v3(OM_R(0.01), OM_R(-0.02), OM_R(0.005)), 60.0, &be);
    /* noise-free vectors and gyro: the only error left is the filter's lag behind the bias
     * and float rounding; 0.1 deg / 1e-3 rad/s are an order above what the float build
     * reaches and far below the 1-2 deg a broken gain or sign would leave. */
    OM_CHECK_LE(deg(e), 0.1);
    OM_CHECK_LE(be, 1e-3);
    OM_CHECK(cov_symmetric_pd(&f));
}

static void test_mekf_defaults_track_rotation(void)
{
    /* the BROAD-tuned defaults on the same motion: the low-passed accelerometer observes
     * the bias only weakly without rests, so the bound is the 2 deg a consumer AHRS is
     * expected to hold, not the 0.1 deg of the paper's model; bias 0.3 deg/s per axis, a
     * MEMS turn-on bias (at 1.1 deg/s and no rest at all the error reaches ~2 deg) */
    om_mekf f;
    om_mekf_config c = cfg_default();
    OM_CHECK(om_mekf_init(&f, &c) == OM_OK);
    OM_CHECK_LE(deg(run_motion(&f, om_quat_from_euler(OM_R(0.3), OM_R(-0.2), OM_R(1.0)),
                               om_v3(OM_R(0.005), OM_R(-0.005), OM_R(0.005)), 60.0, NULL)),
                2.0);
}

static void test_mekf_rejects_nan_gyro(void)
{
    om_mekf f, ref;
    om_mekf_config c = cfg_default();
    om_quat qt = om_quat_from_euler(OM_R(0.3), OM_R(0.1), OM_R(0.0));
    om_imu_sample s = make_sample(0u, qt, om_v3(OM_R(0.0), OM_R(0.0), OM_R(0.0)));
    OM_CHECK(om_mekf_init(&f, &c) == OM_OK);
    OM_CHECK(om_mekf_update(&f, &s) == OM_OK);
    ref = f;
    s.t_us += DT_US;
    s.gyro_rad_s.y = (om_real)NAN;
    OM_CHECK(om_mekf_update(&f, &s) == OM_E_INPUT);
    OM_CHECK(same_estimate(&f, &ref));
    s.gyro_rad_s.y = (om_real)INFINITY;
    OM_CHECK(om_mekf_update(&f, &s) == OM_E_INPUT);
    OM_CHECK(same_estimate(&f, &ref));
    OM_CHECK(om_mekf_get_stats(&f).input_rejected == 2u);
}

/* NaN/Inf/zero vectors in any sensor at random steps: each is rejected exactly as if the
 * reading had not been there (a second filter fed the same samples without those readings
 * must hold bit-identical state), and the filter keeps tracking. */
static void test_mekf_bad_readings_equal_skipped_readings(void)
{
    om_mekf a, b;
    om_mekf_config c = cfg_textbook();
    om_quat qt = om_quat_from_euler(OM_R(0.2), OM_R(0.1), OM_R(-0.5));
    om_vec3 bias = om_v3(OM_R(0.005), OM_R(0.0), OM_R(-0.004));
    const om_real bad[5] = {(om_real)NAN, (om_real)INFINITY, -(om_real)INFINITY, OM_R(0.0), OM_R(1e38)};
    int k, n = 20000, identical = 1, partial = 0, finite = 1;
    OM_CHECK(om_mekf_init(&a, &c) == OM_OK);
    OM_CHECK(om_mekf_init(&b, &c) == OM_OK);
    rng_state = 7u;
    for (k = 0; k < n; k++) {
        om_vec3 w = motion_rate(k * (DT_US * 1e-6));
        om_imu_sample s, sb;
        om_status sa;
        qt = om_quat_integrate(qt, w, (om_real)(DT_US * 1e-6));
        s = make_sample((uint32_t)k * DT_US, qt, om_v3_add(w, bias));
        sb = s;
        if (k > 0 && urand() < OM_R(0.1)) {
            int which = (int)(urand() * OM_R(3.0)), kind = (int)(urand() * OM_R(5.0));
            om_real v = bad[kind > 4 ? 4 : kind];
            om_vec3 *vec = which == 0 ? &s.gyro_rad_s : (which == 1 ? &s.acc_m_s2 : &s.mag_ut);
            if (kind == 3) {
                *vec = om_v3(OM_R(0.0), OM_R(0.0), OM_R(0.0)); /* zero vector */
            } else if (kind == 4) {
                *vec = om_v3(v, v, v); /* norm overflows to +inf */
            } else {
                vec->x = v;
            }
            if (which == 1) {
                sb.has &= (uint8_t)~OM_HAS_ACC;
            } else if (which == 2) {
                sb.has &= (uint8_t)~OM_HAS_MAG;
            }
            if (which == 0 && kind == 3) {
                sb = s; /* a zero rate is a valid gyro reading */
            }
            sa = om_mekf_update(&a, &s);
            if (which == 0 && kind != 3) {
                OM_CHECK(sa == OM_E_INPUT); /* whole sample refused: b skips it */
            } else {
                step(&b, &sb);
                if (which != 0 && sa == OM_PARTIAL) {
                    partial++;
                }
            }
        } else {
            step(&a, &s);
            step(&b, &sb);
        }
        if (!same_estimate(&a, &b)) {
            identical = 0;
        }
        if (!om_quat_isfinite(om_mekf_get_quat(&a))) {
            finite = 0;
        }
    }
    OM_CHECK(identical);
    OM_CHECK(finite);
    OM_CHECK(partial > 100);
    OM_CHECK(om_mekf_get_stats(&a).obs.acc_invalid > 0u && om_mekf_get_stats(&a).obs.mag_invalid > 0u);
    /* still tracking (the bit-identical comparison above is the real check; this only
     * guards against a poisoned state, which would be tens of degrees off) */
    OM_CHECK_LE(deg(om_quat_angle(om_mekf_get_quat(&a), qt)), 1.0);
    OM_CHECK(cov_symmetric_pd(&a));
}

static void test_mekf_bad_dt_refused_state_untouched(void)
{
    om_mekf f, ref;
    om_mekf_config c = cfg_default();
    om_quat qt = om_quat_from_euler(OM_R(0.3), OM_R(0.1), OM_R(0.0));
    om_imu_sample s = make_sample(1000000u, qt, om_v3(OM_R(0.01), OM_R(0.0), OM_R(0.0)));
    OM_CHECK(om_mekf_init(&f, &c) == OM_OK);
    OM_CHECK(om_mekf_update(&f, &s) == OM_OK);
    s.t_us += DT_US;
    OM_CHECK(om_mekf_update(&f, &s) == OM_OK);
    ref = f;
    OM_CHECK(om_mekf_update(&f, &s) == OM_E_INPUT); /* dt = 0 */
    OM_CHECK(same_estimate(&f, &ref));
    s.t_us -= 5000u; /* backwards: wraps to a huge dt */
    OM_CHECK(om_mekf_update(&f, &s) == OM_E_INPUT);
    OM_CHECK(same_estimate(&f, &ref));
    s.t_us += 2000000u; /* 2 s gap > max_dt */
    OM_CHECK(om_mekf_update(&f, &s) == OM_E_INPUT);
    OM_CHECK(same_estimate(&f, &ref));
    /* timing restarted at the refused sample: the next regular step is used */
    s.t_us += DT_US;
    OM_CHECK(om_mekf_update(&f, &s) == OM_OK);
    OM_CHECK(om_mekf_get_stats(&f).input_rejected == 3u);
    /* the 32-bit timestamp may wrap: a regular step across the wrap is fine */
    s.t_us = 0xFFFFFFFFu - 1000u;
    OM_CHECK(om_mekf_update(&f, &s) == OM_E_INPUT);
    s.t_us += DT_US;
    OM_CHECK(om_mekf_update(&f, &s) == OM_OK);
}

static void test_mekf_upside_down_initial_attitude_converges(void)
{
    om_mekf f;
    om_mekf_config c = cfg_textbook();
    om_quat qt = om_quat_from_euler(OM_R(0.1), OM_R(-0.2), OM_R(0.7));
    om_real e0, e;
    OM_CHECK(om_mekf_init(&f, &c) == OM_OK);
    /* 180 deg about the body x axis: the estimate's up points down */
    OM_CHECK(om_mekf_set_quat(&f, om_quat_mul(qt, om_q(OM_R(0.0), OM_R(1.0), OM_R(0.0), OM_R(0.0)))) == OM_OK);
    e0 = om_quat_angle(om_mekf_get_quat(&f), qt);
    OM_CHECK_NEAR(deg(e0), 180.0, 1e-3);
    e = run_motion(&f, qt, om_v3(OM_R(0.0), OM_R(0.0), OM_R(0.0)), 30.0, NULL);
    OM_CHECK_LE(deg(e), 0.1); /* the clean-run bound */
    OM_CHECK(om_mekf_get_stats(&f).relevels >= 1u);
    OM_CHECK(cov_symmetric_pd(&f));
}

static void test_mekf_converges_from_large_random_errors(void)
{
    /* the paper's initial errors: |dq0| ~ N(20 deg, 50 deg^2), random axes */
    int trial, ok = 0;
    rng_state = 99u;
    for (trial = 0; trial < 10; trial++) {
        om_mekf f;
        om_mekf_config c = cfg_textbook();
        om_quat qt = om_quat_from_euler(urand() * OM_R(6.0) - OM_R(3.0), urand() - OM_R(0.5), urand() * OM_R(6.0));
        om_real u1 = urand(), u2 = urand();
        om_real gn = om_sqrt(OM_R(-2.0) * om_log(u1 + OM_R(1e-7))) * om_cos(OM_R(6.2831853) * u2);
        om_real ang = om_clamp((OM_R(20.0) + OM_R(50.0) * gn) * OM_DEG2RAD, -OM_PI, OM_PI);
        om_vec3 ax = om_v3(urand() - OM_R(0.5), urand() - OM_R(0.5), urand() - OM_R(0.5)), axn;
        if (om_v3_normalize(ax, OM_R(1e-3), &axn) != OM_OK) {
            axn = om_v3(OM_R(1.0), OM_R(0.0), OM_R(0.0));
        }
        OM_CHECK(om_mekf_init(&f, &c) == OM_OK);
        OM_CHECK(om_mekf_set_quat(&f, om_quat_mul(qt, om_quat_from_rotvec(om_v3_scale(axn, ang)))) == OM_OK);
        if (deg(run_motion(&f, qt, om_v3(OM_R(0.002), OM_R(-0.001), OM_R(0.003)), 30.0, NULL)) <= OM_R(0.1)) {
            ok++;
        }
    }
    OM_CHECK(ok == 10);
}

static void test_mekf_disturbed_field_cannot_tilt(void)
{
    /* static sensor; the field turns 6 deg about a horizontal axis (within the dip gate
     * in part) and 40 deg in heading: the tilt must stay where the accelerometer says */
    om_mekf f;
    om_mekf_config c = cfg_default();
    om_quat qt = om_quat_from_euler(OM_R(0.5), OM_R(0.3), OM_R(-1.0));
    om_imu_sample s = make_sample(0u, qt, om_v3(OM_R(0.0), OM_R(0.0), OM_R(0.0)));
    om_quat qd = om_quat_mul(om_quat_from_euler(OM_R(0.0), OM_R(0.0), OM_R(0.7)),
                             om_quat_from_euler(OM_R(0.1), OM_R(0.0), OM_R(0.0)));
    om_real worst = OM_R(0.0);
    int k;
    OM_CHECK(om_mekf_init(&f, &c) == OM_OK);
    for (k = 0; k < 20000; k++) {
        s.t_us = (uint32_t)k * DT_US;
        if (k > 2000) {
            s.mag_ut = om_quat_rotate_inv(qt, om_quat_rotate(qd, FIELD));
        }
        step(&f, &s);
        if (k > 2000) {
            om_real e = up_angle(om_mekf_get_quat(&f), qt);
            worst = e > worst ? e : worst;
        }
    }
    /* float rounding of the levelled heading update only: 1e-4 rad is ~100x that and
     * ~1000x below the 0.1 rad a tilting magnetometer would cause */
    OM_CHECK_LE(worst, 1e-4);
}

/* A lasting change of the site's field (here 30 % stronger, same direction) has one magnitude
 * in every attitude: after field_relearn_s of it in motion the field is learned again and the
 * heading measured once more. The same change seen at rest, the field also turned 30 deg in
 * heading, proves nothing (any field is steady when nothing turns): it is never learned and
 * the gyro keeps the heading (re-learning it would turn the heading by those 30 deg). */
static void test_mekf_lasting_field_change_relearned_in_motion_not_at_rest(void)
{
    om_mekf_config c = cfg_default();
    const double dt = DT_US * 1e-6;
    int moving;
    OM_CHECK_NEAR(c.field_relearn_s, 20.0, 0.0); /* the default this test is written for */
    for (moving = 0; moving < 2; moving++) {
        om_mekf f;
        om_quat qt = om_quat_from_euler(OM_R(0.3), OM_R(-0.2), OM_R(1.0));
        om_vec3 fnew = om_v3_scale(FIELD, OM_R(1.3));
        int k, n = (int)(70.0 / dt), used = 0, late = 0;
        if (!moving) {
            fnew = om_quat_rotate(om_quat_from_euler(OM_R(0.0), OM_R(0.0), OM_R(0.5236)), fnew);
        }
        OM_CHECK(om_mekf_init(&f, &c) == OM_OK);
        for (k = 0; k < n; k++) {
            double t = k * dt;
            om_vec3 w = moving ? motion_rate(t) : om_v3(OM_R(0.0), OM_R(0.0), OM_R(0.0));
            om_imu_sample s;
            qt = om_quat_integrate(qt, w, (om_real)dt);
            s = make_sample((uint32_t)k * DT_US, qt, w);
            if (t >= 10.0) {
                s.mag_ut = om_quat_rotate_inv(qt, fnew);
            }
            step(&f, &s);
            if (t >= 40.0) { /* 10 s of change learned after 20 s of it, and then some */
                late++;
                used += (om_mekf_get_flags(&f) & OM_MEKF_MAG_USED) != 0u;
            }
        }
        if (moving) {
            OM_CHECK(used > late * 9 / 10);
        } else {
            OM_CHECK(used == 0);
        }
        OM_CHECK_LE(deg(om_quat_angle(om_mekf_get_quat(&f), qt)), 0.5);
    }
}

/* A magnet carried with the sensor (a body-fixed offset added to every reading, here 0.4 of
 * BROAD trial 32's, 23 uT, against a 44 uT field) in motion: the gates refuse the readings
 * whose magnitude or dip it changes, and pass those where it mostly turns the field about the
 * vertical, a heading error the gates cannot see. The doubt (mag_doubt_tau_s) counts a passed
 * reading by the share of its neighbours the gates passed. Heading RMSE over the 40 s with the
 * magnet; 20 s after it is gone the doubt has decayed (the field counts in full again). */
static void magnet_run(om_real tau_s, om_real *rmse_deg, om_real *after_deg, int *gated, int *used, om_real *doubt)
{
    om_mekf f;
    om_mekf_config c = cfg_default();
    om_quat qt = om_quat_from_euler(OM_R(0.3), OM_R(-0.2), OM_R(1.0));
    const om_vec3 magnet = {OM_R(-2.6), OM_R(-0.5), OM_R(23.1)};
    const double dt = DT_US * 1e-6;
    double se = 0.0;
    int k, n = (int)(80.0 / dt), m = 0;
    c.mag_doubt_tau_s = tau_s;
    *gated = *used = 0;
    OM_CHECK(om_mekf_init(&f, &c) == OM_OK);
    for (k = 0; k < n; k++) {
        double t = k * dt;
        om_vec3 w = t < 5.0 ? om_v3(OM_R(0.0), OM_R(0.0), OM_R(0.0)) : motion_rate(t);
        om_imu_sample s;
        qt = om_quat_integrate(qt, w, (om_real)dt);
        s = make_sample((uint32_t)k * DT_US, qt, w);
        if (t >= 20.0 && t < 60.0) {
            uint32_t fl;
            s.mag_ut = om_v3_add(s.mag_ut, magnet);
            step(&f, &s);
            fl = om_mekf_get_flags(&f);
            *gated += (fl & OM_MEKF_MAG_DISTURB) != 0u;
            *used += (fl & OM_MEKF_MAG_USED) != 0u;
            {
                /* heading error: the yaw of q_est q_true^-1 (earth frame) */
                om_quat d = om_quat_mul(om_mekf_get_quat(&f), om_quat_conj(qt));
                om_real h = OM_R(2.0) * om_atan2(d.z, d.w);
                h = h > OM_PI ? h - OM_R(2.0) * OM_PI : (h < -OM_PI ? h + OM_R(2.0) * OM_PI : h);
                se += (double)(h * h);
                m++;
            }
        } else {
            step(&f, &s);
        }
    }
    *rmse_deg = deg((om_real)sqrt(se / m));
    *after_deg = deg(om_quat_angle(om_mekf_get_quat(&f), qt));
    *doubt = f.mag_doubt;
}

static void test_mekf_readings_next_to_a_magnet_are_doubted(void)
{
    om_real r0, r1, a0, a1, d0, d1;
    int g0, g1, u0, u1;
    om_mekf_config c = cfg_default();
    OM_CHECK_NEAR(c.mag_doubt_tau_s, 2.0, 0.0); /* the default */
    magnet_run(OM_R(0.0), &r0, &a0, &g0, &u0, &d0);
    magnet_run(c.mag_doubt_tau_s, &r1, &a1, &g1, &u1, &d1);
    if (getenv("OM_MEKF_PRINT") != NULL) {
        printf("magnet: off rmse %.3f after %.3f gated %d used %d; on rmse %.3f after %.3f gated %d used %d\n",
               (double)r0, (double)a0, g0, u0, (double)r1, (double)a1, g1, u1);
    }
    OM_CHECK(g1 > 0 && u1 > 0); /* both kinds of reading occur */
    OM_CHECK_LE(r1, OM_R(0.5) * r0); /* measured 0.28 against 1.82 deg */
    OM_CHECK_LE(a1, 0.5);
    OM_CHECK(d0 == OM_R(0.0));
    OM_CHECK_LE(d1, 1e-3); /* 10 time constants after the magnet: the field counts in full */
}

/* Without a disturbance the doubt stays 0: the default run equals the run with it off, bit
 * for bit */
static void test_mekf_doubt_leaves_a_clean_field_alone(void)
{
    om_mekf a, b;
    om_mekf_config ca = cfg_default(), cb = cfg_default();
    om_quat qt = om_quat_from_euler(OM_R(0.3), OM_R(-0.2), OM_R(1.0));
    const double dt = DT_US * 1e-6;
    int k;
    cb.mag_doubt_tau_s = OM_R(0.0);
    OM_CHECK(om_mekf_init(&a, &ca) == OM_OK);
    OM_CHECK(om_mekf_init(&b, &cb) == OM_OK);
    for (k = 0; k < 20000; k++) {
        om_vec3 w = motion_rate(k * dt);
        om_imu_sample s;
        qt = om_quat_integrate(qt, w, (om_real)dt);
        s = make_sample((uint32_t)k * DT_US, qt, w);
        step(&a, &s);
        step(&b, &s);
    }
    OM_CHECK(same_estimate(&a, &b));
}

static void test_mekf_multirate_input(void)
{
    /* gyro every step, acc every 2nd, mag every 10th: still converges and tracks */
    om_mekf f;
    om_mekf_config c = cfg_textbook();
    om_quat qt = om_quat_from_euler(OM_R(0.3), OM_R(-0.2), OM_R(1.0));
    om_vec3 bias = om_v3(OM_R(0.003), OM_R(0.002), OM_R(-0.004));
    int k, n = (int)(60.0 / (DT_US * 1e-6));
    OM_CHECK(om_mekf_init(&f, &c) == OM_OK);
    for (k = 0; k < n; k++) {
        om_vec3 w = motion_rate(k * (DT_US * 1e-6));
        om_imu_sample s;
        om_status st;
        qt = om_quat_integrate(qt, w, (om_real)(DT_US * 1e-6));
        s = make_sample((uint32_t)k * DT_US, qt, om_v3_add(w, bias));
        s.has = (uint8_t)(OM_HAS_GYRO | (k % 2 == 0 ? OM_HAS_ACC : 0u) | (k % 10 == 0 ? OM_HAS_MAG : 0u));
        if (k % 2) {
            s.acc_m_s2.x = (om_real)NAN; /* must be ignored: bit clear */
        }
        st = om_mekf_update(&f, &s);
        OM_CHECK(st == OM_OK || k == 0);
    }
    OM_CHECK_LE(deg(om_quat_angle(om_mekf_get_quat(&f), qt)), 0.1);
    OM_CHECK_LE(om_v3_norm(om_v3_sub(om_mekf_get_bias(&f), bias)), 1e-3);
}

static void test_mekf_linear_acceleration_gated_and_counted(void)
{
    om_mekf f;
    om_mekf_config c = cfg_default();
    om_quat qt = om_quat_identity();
    om_imu_sample s = make_sample(0u, qt, om_v3(OM_R(0.0), OM_R(0.0), OM_R(0.0)));
    int k;
    c.acc_tau_s = OM_R(0.0); /* raw readings: the gate sees each one */
    OM_CHECK(om_mekf_init(&f, &c) == OM_OK);
    for (k = 0; k < 100; k++) {
        om_status st;
        s.t_us = (uint32_t)k * DT_US;
        s.acc_m_s2 = om_v3(k > 10 ? OM_R(8.0) : OM_R(0.0), OM_R(0.0), -G); /* 8 m/s^2 push */
        st = om_mekf_update(&f, &s);
        if (k > 10) {
            OM_CHECK(st == OM_PARTIAL);
            OM_CHECK(om_mekf_get_flags(&f) & OM_MEKF_ACC_GATED);
        }
    }
    OM_CHECK(om_mekf_get_stats(&f).obs.acc_gated == 89u);
    OM_CHECK_LE(deg(om_quat_angle(om_mekf_get_quat(&f), qt)), 0.01);
}

static void test_mekf_soak_keeps_unit_quaternion_and_pd_covariance(void)
{
    /* random rate steps and noisy vectors, 2e5 steps (the 1e7-step soak is a scenario test) */
    om_mekf f;
    om_mekf_config c = cfg_textbook();
    om_quat qt = om_quat_identity();
    om_vec3 w = om_v3(OM_R(0.0), OM_R(0.0), OM_R(0.0));
    int k, n = 200000, unit = 1, pd = 1;
    rng_state = 3u;
    OM_CHECK(om_mekf_init(&f, &c) == OM_OK);
    for (k = 0; k < n; k++) {
        om_imu_sample s;
        om_quat q;
        if (k % 500 == 0) {
            w = om_v3(OM_R(8.0) * (urand() - OM_R(0.5)), OM_R(8.0) * (urand() - OM_R(0.5)),
                      OM_R(8.0) * (urand() - OM_R(0.5)));
        }
        qt = om_quat_integrate(qt, w, (om_real)(DT_US * 1e-6));
        s = make_sample((uint32_t)k * DT_US, qt, w);
        s.acc_m_s2 = om_v3_add(s.acc_m_s2, om_v3(OM_R(0.1) * (urand() - OM_R(0.5)), OM_R(0.1) * (urand() - OM_R(0.5)),
                                                 OM_R(0.1) * (urand() - OM_R(0.5))));
        step(&f, &s);
        q = om_mekf_get_quat(&f);
        /* normalised every step: |q| - 1 is a few float eps */
        if (!(om_fabs(om_quat_norm(q) - OM_R(1.0)) <= OM_R(1e-6))) {
            unit = 0;
        }
        if (k % 1000 == 999 && !cov_symmetric_pd(&f)) {
            pd = 0;
        }
    }
    OM_CHECK(unit);
    OM_CHECK(pd);
    OM_CHECK(om_mekf_get_stats(&f).cov_resets == 0u);
}

static void test_mekf_reset_and_set_quat(void)
{
    om_mekf f;
    om_mekf_config c = cfg_default();
    om_quat q = om_quat_from_euler(OM_R(0.2), OM_R(0.0), OM_R(0.0));
    OM_CHECK(om_mekf_init(&f, &c) == OM_OK);
    OM_CHECK(om_mekf_set_quat(&f, om_q(OM_R(0.0), OM_R(0.0), OM_R(0.0), OM_R(0.0))) == OM_E_ARG);
    OM_CHECK(om_mekf_set_quat(&f, om_q((om_real)NAN, OM_R(0.0), OM_R(0.0), OM_R(0.0))) == OM_E_ARG);
    OM_CHECK(om_mekf_set_quat(&f, q) == OM_OK);
    OM_CHECK(om_mekf_initialized(&f));
    OM_CHECK_LE(om_quat_angle(om_mekf_get_quat(&f), q), 1e-6);
    OM_CHECK(om_mekf_set_cov(&f, OM_R(0.0), OM_R(0.1)) == OM_E_ARG);
    OM_CHECK(om_mekf_set_cov(&f, OM_R(0.1), OM_R(0.001)) == OM_OK);
    OM_CHECK(cov_symmetric_pd(&f));
    OM_CHECK(om_mekf_set_bias(&f, om_v3((om_real)NAN, OM_R(0.0), OM_R(0.0))) == OM_E_ARG);
    OM_CHECK(om_mekf_set_bias(&f, om_v3(OM_R(0.0), (om_real)INFINITY, OM_R(0.0))) == OM_E_ARG);
    OM_CHECK(om_mekf_set_bias(&f, om_v3(OM_R(0.0), OM_R(0.0), -(om_real)INFINITY)) == OM_E_ARG);
    OM_CHECK(om_mekf_set_bias(&f, om_v3(OM_R(1e30), OM_R(-1e30), OM_R(0.01))) == OM_OK); /* finite: no overflow test */
    OM_CHECK(om_mekf_get_bias(&f).x == OM_R(1e30));
    om_mekf_reset(&f);
    OM_CHECK(!om_mekf_initialized(&f));
    OM_CHECK(om_quat_angle(om_mekf_get_quat(&f), om_quat_identity()) == OM_R(0.0));
    OM_CHECK(om_mekf_update(NULL, NULL) == OM_E_ARG);
}

/* Time (s) for the heading to cover 63 % of a 10 deg step of the field's direction (the
 * earth field turns about the vertical: same norm and dip, so no gate acts) on a static
 * device sampled every dt_us, with the magnetometer noise referred to noise_dt_s. */
static om_real heading_step_t63(uint32_t dt_us, om_real noise_dt_s)
{
    om_mekf f;
    om_mekf_config c = cfg_default();
    const om_quat qt = om_quat_from_euler(OM_R(0.1), OM_R(-0.05), OM_R(0.3));
    const om_real turn = OM_R(10.0) * OM_DEG2RAD;
    /* the field turned by +turn about down reads as the attitude turned by -turn */
    const om_quat qz = om_quat_from_rotvec(om_v3(OM_R(0.0), OM_R(0.0), turn));
    const om_quat q_new = om_quat_mul(om_quat_conj(qz), qt);
    const om_vec3 field2 = om_quat_rotate(qz, FIELD);
    om_real dt = (om_real)dt_us * OM_R(1e-6), t63 = OM_R(-1.0), e0 = OM_R(0.0);
    uint32_t t = 1000u;
    int k, n_conv = (int)(OM_R(20.0) / dt), n_step = (int)(OM_R(15.0) / dt);
    c.sigma_v_rad_s = OM_R(0.01); /* a heading time constant of seconds, not minutes */
    c.obs.sigma_mag_ut = OM_R(5.0);
    c.obs.mag_noise_dt_s = noise_dt_s;
    c.rest_gyro_rad_s = OM_R(0.0); /* no rest updates: the same model at every rate */
    OM_CHECK(om_mekf_init(&f, &c) == OM_OK);
    for (k = 0; k < n_conv + n_step; k++) {
        om_imu_sample s = make_sample(t, qt, om_v3(OM_R(0.0), OM_R(0.0), OM_R(0.0)));
        if (k >= n_conv) {
            om_real e;
            s.mag_ut = om_quat_rotate_inv(qt, field2);
            step(&f, &s);
            e = om_quat_angle(om_mekf_get_quat(&f), q_new);
            if (k == n_conv) {
                e0 = e;
            } else if (t63 < OM_R(0.0) && e < e0 * OM_R(0.3679)) {
                t63 = (om_real)(k - n_conv) * dt;
            }
        } else {
            step(&f, &s);
        }
        t += dt_us;
    }
    OM_CHECK(e0 > OM_R(9.0) * OM_DEG2RAD); /* the step was seen whole */
    OM_CHECK(t63 > OM_R(0.0));
    return t63;
}

/* The heading time constant does not depend on the magnetometer's rate: with the noise as a
 * density (mag_noise_dt_s, the default) the variance of each reading grows with the rate as
 * the number of readings does, so 50 Hz and 400 Hz respond alike (continuous limit: tau =
 * sqrt(r / q); measured 1.66 and 1.59 s). With sigma_mag per reading (mag_noise_dt_s = 0) the
 * same filter is 2.2 times faster at 400 Hz (3.02 s against 1.38 s; sqrt(8) in the continuous
 * limit): the contrast this test exists to catch, and it
 * was the MEKF's behaviour on BROAD decimated to 95/48 Hz (heading RMSE 1.0 -> 1.8 -> 2.4 deg
 * on trial 01, 1.0 -> 1.3 with the density). */
/* A start in motion: the first reading carries a linear acceleration of 5.4 m/s^2 (the device
 * bumped at power-up), so the tilt and heading taken from it are ~30 deg off; every later
 * reading is clean and the device still. The low-pass starts as a running mean, so that
 * reading weighs 1/n after n readings (an exponential low-pass started from it would keep
 * e^(-t/acc_tau_s): 45 % after 2 s), and the bias stays out of the updates until the low-pass
 * has averaged a whole acc_tau_s (a bias learned from the tilt's error would hold the tilt
 * wrong). Measured before both: 17.3 deg of tilt error and 1.27 deg/s of false bias after
 * 2 s, 18.2 deg of error after 10 s; after: 0.57 deg of tilt and no bias at 2 s, 0.83 deg at
 * 10 s. */
static void test_mekf_start_in_motion_first_reading_does_not_linger(void)
{
    om_mekf f;
    om_mekf_config c = cfg_default();
    om_quat qt = om_quat_from_euler(OM_R(0.2), OM_R(-0.3), OM_R(2.0));
    uint32_t t = 1000u;
    int k;
    OM_CHECK(om_mekf_init(&f, &c) == OM_OK);
    for (k = 0; k < 10 * 286; k++) {
        om_imu_sample s = make_sample(t, qt, om_v3(OM_R(0.0), OM_R(0.0), OM_R(0.0)));
        if (k == 0) {
            s.acc_m_s2 = om_v3_add(s.acc_m_s2, om_quat_rotate_inv(qt, om_v3(OM_R(5.0), OM_R(2.0), OM_R(0.0))));
        }
        step(&f, &s);
        t += DT_US;
        if (k == 0) {
            OM_CHECK(deg(up_angle(om_mekf_get_quat(&f), qt)) > OM_R(25.0)); /* the bad start */
        }
        if (k == 2 * 286) {
            om_vec3 b = om_mekf_get_bias(&f);
            if (getenv("OM_MEKF_PRINT") != NULL) {
                printf("start in motion: tilt %.3f deg, |bias| %.4f deg/s at 2 s\n",
                       (double)deg(up_angle(om_mekf_get_quat(&f), qt)), (double)deg(om_v3_norm(b)));
            }
            OM_CHECK_LE(deg(up_angle(om_mekf_get_quat(&f), qt)), 1.0);
            OM_CHECK_LE(deg(om_v3_norm(b)), 0.05);
        }
    }
    if (getenv("OM_MEKF_PRINT") != NULL) {
        printf("start in motion: %.3f deg at 10 s\n", (double)deg(om_quat_angle(om_mekf_get_quat(&f), qt)));
    }
    OM_CHECK_LE(deg(om_quat_angle(om_mekf_get_quat(&f), qt)), 1.5);
}

static void test_mekf_heading_time_constant_independent_of_rate(void)
{
    om_real ref = OM_R(0.0035);
    om_real a = heading_step_t63(20000u, ref), b = heading_step_t63(2500u, ref);
    om_real pa = heading_step_t63(20000u, OM_R(0.0)), pb = heading_step_t63(2500u, OM_R(0.0));
    if (getenv("OM_MEKF_PRINT") != NULL) {
        printf("t63 density: 50 Hz %.3f s, 400 Hz %.3f s; per reading: %.3f s, %.3f s\n", (double)a, (double)b,
               (double)pa, (double)pb);
    }
    OM_CHECK_LE(om_fabs(a / b - OM_R(1.0)), 0.15);
    OM_CHECK(pa / pb > OM_R(1.7));
}

/* Time (s) for the tilt to cover 63 % of a 5 deg step of the gravity direction (turned about
 * the sensor x axis: the reading of a device tilted back by 5 deg) on a static device at
 * 200 Hz whose accelerometer has a reading every `every`-th sample only. */
static om_real tilt_step_t63(int every)
{
    om_mekf f;
    om_mekf_config c = cfg_default();
    const om_quat qt = om_quat_from_euler(OM_R(0.1), OM_R(-0.05), OM_R(0.3));
    const om_quat turn = om_quat_from_rotvec(om_v3(OM_R(5.0) * OM_DEG2RAD, OM_R(0.0), OM_R(0.0)));
    const om_quat q_new = om_quat_mul(qt, om_quat_conj(turn));
    om_real t63 = OM_R(-1.0), e0 = OM_R(0.0);
    uint32_t t = 1000u;
    int k, n0 = 20 * 200, n = n0 + 15 * 200;
    c.sigma_v_rad_s = OM_R(0.01);  /* a tilt time constant of seconds */
    c.rest_gyro_rad_s = OM_R(0.0); /* no rest updates: the same model at every rate */
    OM_CHECK(om_mekf_init(&f, &c) == OM_OK);
    for (k = 0; k < n; k++) {
        om_imu_sample s = make_sample(t, qt, om_v3(OM_R(0.0), OM_R(0.0), OM_R(0.0)));
        if (k >= n0) s.acc_m_s2 = om_quat_rotate(turn, s.acc_m_s2);
        if (k % every != 0) s.has = (uint8_t)(s.has & ~OM_HAS_ACC);
        step(&f, &s);
        t += 5000u;
        if (k >= n0) {
            om_real e = up_angle(om_mekf_get_quat(&f), q_new);
            if (k == n0) {
                e0 = e;
            } else if (t63 < OM_R(0.0) && e < e0 * OM_R(0.3679)) {
                t63 = (om_real)(k - n0) * OM_R(0.005);
            }
        }
    }
    OM_CHECK(e0 > OM_R(4.5) * OM_DEG2RAD); /* the step was seen whole */
    OM_CHECK(t63 > OM_R(0.0));
    return t63;
}

/* Multi-rate input: an accelerometer reading every n-th sample stands for the n samples since
 * the last one (its low-pass gain and its noise density, acc_update), so the tilt responds
 * as with a reading every sample. Measured: 3.76 s with the accelerometer at 200 Hz and
 * at 50 Hz (gyro 200 Hz); before (each reading as one sample), 8.58 s at 50 Hz; on BROAD
 * with the accelerometer at a quarter rate, 2.73 deg mean before, 2.01 after (2.00 at the
 * full rate). */
static void test_mekf_tilt_time_constant_independent_of_acc_rate(void)
{
    om_real a = tilt_step_t63(1), b = tilt_step_t63(4);
    if (getenv("OM_MEKF_PRINT") != NULL) {
        printf("tilt t63: acc every sample %.3f s, every 4th %.3f s\n", (double)a, (double)b);
    }
    OM_CHECK_LE(om_fabs(b / a - OM_R(1.0)), 0.1);
}

/* One fixed run through every measurement path: initialisation from acc + mag, rest (zero-
 * rate bias updates), rotation with accelerometer and heading updates, one 0.25 s gap
 * (a 0.25 rad propagation step, beyond any series branch), a re-level after a gross tilt
 * error; and the same motion with the vector magnetometer. Recorded once from the -O2
 * float build (OM_MEKF_PRINT=1 prints the values); the size build (-Os: loop kernels,
 * the sin/cos step quaternion, one row routine for every measurement) and the double build
 * must reproduce them. Tolerances: the builds differ only in rounding (float eps 6e-8
 * per operation, accumulated over ~4000 steps of a contracting filter the measured spread
 * between -O2 float and double is 4e-6 rad / 1e-6 rad/s / 4e-5 relative on P: limits
 * 2e-5 rad, 1e-5 rad/s, 1e-3);
 * a wrong term in an equation moves them by more (measured in the size build: the heading
 * gain's bias part left unprojected moves a P diagonal by 5e-3, 10 % more angle random walk
 * in Q11 by 5e-3 relative). */
static void recorded_run(int vector, om_quat *q_out, om_vec3 *b_out, om_real pd[6], om_mekf_stats *st)
{
    om_mekf f;
    om_mekf_config c = cfg_default();
    om_quat qt = om_quat_from_euler(OM_R(0.3), OM_R(-0.2), OM_R(1.0));
    const om_vec3 bias = {OM_R(0.01), OM_R(-0.02), OM_R(0.005)};
    om_real p[36];
    uint32_t t = 1000u;
    int k, i;
    c.mag_vector = vector;
    rng_state = 777u;
    OM_CHECK(om_mekf_init(&f, &c) == OM_OK);
    for (k = 0; k < 4000; k++) {
        double tt = (double)k * 0.0035;
        om_vec3 w = k < 1200 ? om_v3(OM_R(0.0), OM_R(0.0), OM_R(0.0)) : motion_rate(tt);
        om_vec3 wm = om_v3_add(om_v3_add(w, bias), om_v3(OM_R(0.002) * (urand() - OM_R(0.5)),
                                                          OM_R(0.002) * (urand() - OM_R(0.5)),
                                                          OM_R(0.002) * (urand() - OM_R(0.5))));
        om_real dt = OM_R(0.0035);
        om_imu_sample s;
        if (k == 3000) {
            dt = OM_R(0.25); /* a gap: one long propagation step */
        }
        t += (uint32_t)(dt * OM_R(1e6) + OM_R(0.5));
        qt = om_quat_normalize(om_quat_mul(qt, om_quat_from_rotvec(om_v3_scale(w, dt))));
        s = make_sample(t, qt, wm);
        s.acc_m_s2 = om_v3_add(s.acc_m_s2, om_v3(OM_R(0.05) * (urand() - OM_R(0.5)),
                                                 OM_R(0.05) * (urand() - OM_R(0.5)), OM_R(0.0)));
        s.mag_ut = om_v3_add(s.mag_ut, om_v3(OM_R(0.5) * (urand() - OM_R(0.5)), OM_R(0.0), OM_R(0.0)));
        if (k == 2000) {
            /* a gross tilt error (90 deg about x): re-level after relevel_time_s */
            OM_CHECK(om_mekf_set_quat(&f, om_quat_mul(qt, om_quat_from_euler(OM_R(1.57), OM_R(0.0), OM_R(0.0)))) ==
                     OM_OK);
        }
        step(&f, &s);
    }
    *q_out = om_mekf_get_quat(&f);
    *b_out = om_mekf_get_bias(&f);
    om_mekf_get_cov(&f, p);
    for (i = 0; i < 6; i++) {
        pd[i] = p[i * 7];
    }
    *st = om_mekf_get_stats(&f);
}

/* Host builds (-O2, -Os, double) share glibc and do not contract a*b+c, and reproduce the
 * recording within 2e-5 rad / 1e-5 rad/s. On the bare-metal target newlib's sinf/cosf round
 * the test's own truth differently and the FPU fuses a*b+c (-ffp-contract=fast), and the
 * 90 deg re-level amplifies that: 2.9e-4 rad and 4.2e-5 rad/s measured on mps2-an386, so
 * there the bounds are 1e-3 rad and 1e-4 rad/s; the covariance, 1e-3 relative on the host,
 * there 2e-3 (measured 1.08e-3 on one attitude variance since the start-in-motion changes;
 * a wrong Q term moves a diagonal by 5e-3, so the bound still catches one) */
#if defined(OM_BARE_METAL)
#define REC_ATT_TOL 1e-3
#define REC_BIAS_TOL 1e-4
#define REC_P_TOL 2e-3
#else
#define REC_ATT_TOL 2e-5
#define REC_BIAS_TOL 1e-5
#define REC_P_TOL 1e-3
#endif

static void test_mekf_recorded_run_reproduced_by_every_build(void)
{
    /* recorded from build/float (-O2): q (w x y z), bias, diag P, per run (heading, vector);
     * re-recorded when the magnetometer noise became a density (om_attobs_mag_var_scale):
     * the reading after the 0.25 s gap now counts for its interval; and again for the start in
     * motion (the low-pass' running-mean start, the bias hold-off while it lasts, the initial
     * heading variance with its tilt's share) */
    static const double REC[2][13] = {
        {0.334096551, 0.568628192, 0.678863406, 0.322778493, 0.0100593045, -0.0200603642, 0.00492573204,
         0.000216519766, 0.00385238556, 0.0019921856, 4.03657941e-05, 5.45091243e-05, 5.57379935e-05},
        {0.334140599, 0.568682969, 0.678806663, 0.322755992, 0.0100894766, -0.0200648867, 0.00492601702,
         0.00021220975, 0.00435200147, 0.0019488507, 3.76851167e-05, 5.22789014e-05, 5.51688863e-05}};
    int v, i;
    for (v = 0; v < 2; v++) {
        om_quat q;
        om_vec3 b;
        om_real pd[6];
        om_mekf_stats st;
        om_quat qr = om_q((om_real)REC[v][0], (om_real)REC[v][1], (om_real)REC[v][2], (om_real)REC[v][3]);
        recorded_run(v, &q, &b, pd, &st);
        if (getenv("OM_MEKF_PRINT") != NULL) {
            printf("{%.9g, %.9g, %.9g, %.9g, %.9g, %.9g, %.9g", (double)q.w, (double)q.x, (double)q.y, (double)q.z,
                   (double)b.x, (double)b.y, (double)b.z);
            for (i = 0; i < 6; i++) {
                printf(", %.9g", (double)pd[i]);
            }
            printf("}, rest %u relevels %u resets %u\n", st.rest_updates, st.relevels, st.cov_resets);
        }
        /* every path ran */
        OM_CHECK(st.rest_updates > 0u);
        OM_CHECK(st.relevels > 0u);
        OM_CHECK_LE(om_quat_angle(q, qr), REC_ATT_TOL);
        OM_CHECK_LE(om_fabs(b.x - (om_real)REC[v][4]), REC_BIAS_TOL);
        OM_CHECK_LE(om_fabs(b.y - (om_real)REC[v][5]), REC_BIAS_TOL);
        OM_CHECK_LE(om_fabs(b.z - (om_real)REC[v][6]), REC_BIAS_TOL);
        for (i = 0; i < 6; i++) {
            OM_CHECK_LE(om_fabs(pd[i] / (om_real)REC[v][7 + i] - OM_R(1.0)), REC_P_TOL);
        }
    }
}

int main(void)
{
    OM_RUN(test_mekf_config_validation);
    OM_RUN(test_mekf_initialises_from_first_acc_mag);
    OM_RUN(test_mekf_enu_frame_is_a_frame_change_only);
    OM_RUN(test_mekf_tracks_rotation_and_learns_bias);
    OM_RUN(test_mekf_defaults_track_rotation);
    OM_RUN(test_mekf_rejects_nan_gyro);
    OM_RUN(test_mekf_bad_readings_equal_skipped_readings);
    OM_RUN(test_mekf_bad_dt_refused_state_untouched);
    OM_RUN(test_mekf_upside_down_initial_attitude_converges);
    OM_RUN(test_mekf_converges_from_large_random_errors);
    OM_RUN(test_mekf_disturbed_field_cannot_tilt);
    OM_RUN(test_mekf_lasting_field_change_relearned_in_motion_not_at_rest);
    OM_RUN(test_mekf_readings_next_to_a_magnet_are_doubted);
    OM_RUN(test_mekf_doubt_leaves_a_clean_field_alone);
    OM_RUN(test_mekf_multirate_input);
    OM_RUN(test_mekf_linear_acceleration_gated_and_counted);
    OM_RUN(test_mekf_soak_keeps_unit_quaternion_and_pd_covariance);
    OM_RUN(test_mekf_reset_and_set_quat);
    OM_RUN(test_mekf_heading_time_constant_independent_of_rate);
    OM_RUN(test_mekf_tilt_time_constant_independent_of_acc_rate);
    OM_RUN(test_mekf_start_in_motion_first_reading_does_not_linger);
    OM_RUN(test_mekf_recorded_run_reproduced_by_every_build);
    OM_TEST_END("test_mekf");
}
