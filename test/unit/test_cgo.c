/* test_cgo.c - om_cgo: config validation, initialisation, bad input, convergence from
 * 180 deg, heading-only magnetometer, rest bias learning, multi-rate input, frames.
 * Synthetic noise-free sensor readings from a known attitude (NED, field 50 uT, dip 60 deg). */
#include "om_test.h"

#include <math.h>
#include <stddef.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include "openmotion/om_cgo.h"
#include "openmotion/om_math.h"

#define DEG (OM_PI / OM_R(180.0))
/* float: the filter's per-step rounding (~1e-7 rad) accumulates over ~1e4 steps as a random
   walk, well below 1e-4 rad; the tolerances below are far above that and far below the
   effects they pin */

static om_vec3 acc_of(om_quat q) { return om_quat_rotate_inv(q, om_v3(OM_R(0.0), OM_R(0.0), -OM_GRAVITY_M_S2)); }
static om_vec3 mag_of(om_quat q)
{
    return om_quat_rotate_inv(q, om_v3(OM_R(25.0), OM_R(0.0), OM_R(43.30127)));
}
static om_imu_sample sample_of(om_quat q, om_vec3 gyro, uint32_t t_us)
{
    om_imu_sample s;
    s.t_us = t_us;
    s.has = OM_HAS_GYRO | OM_HAS_ACC | OM_HAS_MAG;
    s.gyro_rad_s = gyro;
    s.acc_m_s2 = acc_of(q);
    s.mag_ut = mag_of(q);
    return s;
}
static double deg(om_quat a, om_quat b) { return (double)(om_quat_angle(a, b) * OM_RAD2DEG); }
/* inclination of an attitude: angle between its down axis (in the sensor frame) and another's */
static double incl_deg(om_quat a, om_quat b)
{
    om_vec3 da = om_quat_rotate_inv(a, om_v3(OM_R(0.0), OM_R(0.0), OM_R(1.0)));
    om_vec3 db = om_quat_rotate_inv(b, om_v3(OM_R(0.0), OM_R(0.0), OM_R(1.0)));
    om_real c = om_v3_norm(om_v3_cross(da, db)), d = om_v3_dot(da, db);
    return (double)(om_atan2(c, d) * OM_RAD2DEG);
}
static int quat_ok(om_quat q)
{
    return om_quat_isfinite(q) && om_fabs(om_quat_norm(q) - OM_R(1.0)) < OM_R(1e-5);
}

static om_cgo_config g_cfg = OM_CGO_CONFIG_DEFAULT;

/* update whose status this test does not need (checked elsewhere) */
static void upd(om_cgo *f, const om_imu_sample *s)
{
    om_status st = om_cgo_update(f, s);
    (void)st;
}

/* every om_real member against its documented range: all refuse NaN, +inf and -1; the
   rates, thresholds and time constants that may be 0 (gains, acc_tau_s = raw readings, rest
   thresholds, k_I) accept 0, the others refuse it; kp_boost must be >= 1 */
static void test_cgo_init_validates_every_real_member(void)
{
#define M(name, zero_ok) {offsetof(om_cgo_config, name), zero_ok}
    static const struct { size_t off; int zero_ok; } members[] = {
        M(kp_rad_s, 1), M(ki_rad_s2, 1), M(k_acc, 1), M(k_mag, 1), M(kp_boost, 0),
        M(gravity_m_s2, 0), M(acc_gate_m_s2, 0), M(acc_tau_s, 1), M(mag_gate, 0), M(mag_tau_s, 0),
        M(rest_gyro_rad_s, 1), M(rest_acc_m_s2, 1), M(rest_min_s, 0), M(rest_tau_s, 0),
        M(bias_max_rad_s, 0), M(max_dt_s, 0), M(ki_rest_rad_s2, 1), M(bias_gate_m_s2, 0)};
#undef M
    const om_real bad[3] = {(om_real)NAN, (om_real)INFINITY, OM_R(-1.0)};
    size_t i;
    int j;
    for (i = 0; i < sizeof members / sizeof members[0]; i++) {
        om_cgo f;
        om_cgo_config c = g_cfg;
        om_real *v = (om_real *)(void *)((char *)&c + members[i].off);
        for (j = 0; j < 3; j++) {
            *v = bad[j];
            OM_CHECK(om_cgo_init(&f, &c) == OM_E_ARG);
        }
        *v = OM_R(0.0);
        OM_CHECK(om_cgo_init(&f, &c) == (members[i].zero_ok ? OM_OK : OM_E_ARG));
        *v = OM_R(0.99);
        OM_CHECK(om_cgo_init(&f, &c) == (members[i].off == offsetof(om_cgo_config, kp_boost) ? OM_E_ARG : OM_OK));
    }
    /* 18 om_real members: a new one must be added here (and to the library's table) */
    OM_CHECK(sizeof members / sizeof members[0] * sizeof(om_real) ==
             sizeof(om_cgo_config) - offsetof(om_cgo_config, kp_rad_s));
}

static void test_cgo_init_validates_config(void)
{
    om_cgo f;
    om_cgo_config c = OM_CGO_CONFIG_DEFAULT;
    OM_CHECK(om_cgo_init(&f, &c) == OM_OK);
    OM_CHECK(om_cgo_init(NULL, &c) == OM_E_ARG);
    OM_CHECK(om_cgo_init(&f, NULL) == OM_E_ARG);
    c.kp_rad_s = OM_R(-1.0);
    OM_CHECK(om_cgo_init(&f, &c) == OM_E_ARG);
    c = g_cfg;
    c.ki_rad_s2 = (om_real)NAN;
    OM_CHECK(om_cgo_init(&f, &c) == OM_E_ARG);
    c = g_cfg;
    c.kp_boost = OM_R(0.5);
    OM_CHECK(om_cgo_init(&f, &c) == OM_E_ARG);
    c = g_cfg;
    c.max_dt_s = OM_R(0.0);
    OM_CHECK(om_cgo_init(&f, &c) == OM_E_ARG);
    c = g_cfg;
    c.mag_tau_s = (om_real)INFINITY;
    OM_CHECK(om_cgo_init(&f, &c) == OM_E_ARG);
    c = g_cfg;
    c.frame = (om_frame)7;
    OM_CHECK(om_cgo_init(&f, &c) == OM_E_ARG);
    c = g_cfg;
    c.use_mag = 2;
    OM_CHECK(om_cgo_init(&f, &c) == OM_E_ARG);
    c = g_cfg;
    c.acc_tau_s = OM_R(0.0); /* 0 is valid: the paper's raw-reading filter */
    OM_CHECK(om_cgo_init(&f, &c) == OM_OK);
}

static void test_cgo_first_sample_initialises_attitude(void)
{
    om_cgo f;
    om_quat qt = om_quat_from_euler(OM_R(20.0) * DEG, OM_R(-35.0) * DEG, OM_R(120.0) * DEG);
    om_imu_sample s = sample_of(qt, om_v3(OM_R(0.0), OM_R(0.0), OM_R(0.0)), 1000u);
    OM_CHECK(om_cgo_init(&f, &g_cfg) == OM_OK);
    OM_CHECK(!om_cgo_is_initialised(&f));
    OM_CHECK(om_cgo_update(&f, &s) == OM_OK);
    OM_CHECK(om_cgo_is_initialised(&f));
    OM_CHECK((om_cgo_get_flags(&f) & OM_CGO_INITIALISED) != 0u);
    OM_CHECK_LE(deg(om_cgo_get_quat(&f), qt), 0.01); /* TRIAD on exact readings */
}

/* Runs n samples of a constant-rate rotation; bad samples are inserted where `inject`
   says so. Returns the final attitude. */
enum { INJ_NONE, INJ_NAN_GYRO, INJ_INF_GYRO, INJ_DUP_TIME };
static om_quat run_rotation(int inject, int n, om_status *worst)
{
    om_cgo f;
    om_quat qt = om_quat_from_euler(OM_R(10.0) * DEG, OM_R(5.0) * DEG, OM_R(30.0) * DEG);
    om_vec3 w = om_v3(OM_R(0.3), OM_R(-0.2), OM_R(0.5));
    uint32_t t = 0u;
    int i;
    *worst = OM_OK;
    if (om_cgo_init(&f, &g_cfg) != OM_OK) {
        return om_quat_identity();
    }
    for (i = 0; i < n; i++) {
        om_imu_sample s;
        om_status st;
        if (i > 0) {
            qt = om_quat_integrate(qt, w, OM_R(0.01));
            t += 10000u;
        }
        s = sample_of(qt, w, t);
        if (inject != INJ_NONE && i % 7 == 3) {
            om_imu_sample b = s;
            if (inject == INJ_NAN_GYRO) {
                b.gyro_rad_s.y = (om_real)NAN;
            } else if (inject == INJ_INF_GYRO) {
                b.gyro_rad_s.z = -(om_real)INFINITY;
            } else {
                b.t_us = t - 10000u; /* same time as the previous sample: dt == 0 */
                b.gyro_rad_s = om_v3(OM_R(9.0), OM_R(9.0), OM_R(9.0));
            }
            st = om_cgo_update(&f, &b);
            if (st < *worst) {
                *worst = st;
            }
            if (!quat_ok(om_cgo_get_quat(&f))) {
                *worst = OM_E_NUMERIC;
            }
        }
        upd(&f, &s);
    }
    return om_cgo_get_quat(&f);
}

/* identical computation: bit-exact (om_quat_angle(q, q) itself is only ~1e-7 rad from 0
   in float, so the check compares the components exactly) */
static int same_quat(om_quat a, om_quat b) { return a.w == b.w && a.x == b.x && a.y == b.y && a.z == b.z; }

static void test_cgo_rejected_samples_leave_no_trace(void)
{
    om_status st;
    om_quat ref = run_rotation(INJ_NONE, 500, &st);
    om_quat q;
    q = run_rotation(INJ_NAN_GYRO, 500, &st);
    OM_CHECK(st == OM_E_INPUT);
    OM_CHECK(same_quat(q, ref));
    q = run_rotation(INJ_INF_GYRO, 500, &st);
    OM_CHECK(st == OM_E_INPUT);
    OM_CHECK(same_quat(q, ref));
    q = run_rotation(INJ_DUP_TIME, 500, &st);
    OM_CHECK(st == OM_E_INPUT);
    OM_CHECK(same_quat(q, ref));
}

/* A bad acc or mag reading is dropped, the rest of the sample used: the same as a sample
   without that sensor. */
static void test_cgo_bad_acc_or_mag_equals_missing_reading(void)
{
    int which;
    for (which = 0; which < 6; which++) {
        om_cgo a, b;
        om_quat qt = om_quat_from_euler(OM_R(10.0) * DEG, OM_R(5.0) * DEG, OM_R(30.0) * DEG);
        om_vec3 w = om_v3(OM_R(0.3), OM_R(-0.2), OM_R(0.5));
        uint32_t t = 0u;
        int i, partial = 0;
        OM_CHECK(om_cgo_init(&a, &g_cfg) == OM_OK);
        OM_CHECK(om_cgo_init(&b, &g_cfg) == OM_OK);
        for (i = 0; i < 400; i++) {
            om_imu_sample s = sample_of(qt, w, t), sb = s, sa = s;
            if (i > 5 && i % 5 == 0) {
                switch (which) {
                case 0: sb.acc_m_s2.x = (om_real)NAN; sa.has = OM_HAS_GYRO | OM_HAS_MAG; break;
                case 1: sb.acc_m_s2 = om_v3(OM_R(0.0), OM_R(0.0), OM_R(0.0)); sa.has = OM_HAS_GYRO | OM_HAS_MAG; break;
                case 2: sb.acc_m_s2.z = (om_real)INFINITY; sa.has = OM_HAS_GYRO | OM_HAS_MAG; break;
                case 3: sb.mag_ut.y = (om_real)NAN; sa.has = OM_HAS_GYRO | OM_HAS_ACC; break;
                case 4: sb.mag_ut = om_v3(OM_R(0.0), OM_R(0.0), OM_R(0.0)); sa.has = OM_HAS_GYRO | OM_HAS_ACC; break;
                default: sb.mag_ut.x = -(om_real)INFINITY; sa.has = OM_HAS_GYRO | OM_HAS_ACC; break;
                }
                if (om_cgo_update(&b, &sb) == OM_PARTIAL) {
                    partial++;
                }
                OM_CHECK((om_cgo_get_flags(&b) & (which < 3 ? OM_CGO_ACC_BAD : OM_CGO_MAG_BAD)) != 0u);
                upd(&a, &sa);
            } else {
                upd(&a, &sa);
                upd(&b, &sb);
            }
            qt = om_quat_integrate(qt, w, OM_R(0.01));
            t += 10000u;
        }
        OM_CHECK(partial == 78); /* i = 10, 15, ..., 395 */
        OM_CHECK(quat_ok(om_cgo_get_quat(&b)));
        OM_CHECK(same_quat(om_cgo_get_quat(&a), om_cgo_get_quat(&b)));
        OM_CHECK(which < 3 ? om_cgo_get_stats(&b).acc_rejected == 78u : om_cgo_get_stats(&b).mag_rejected == 78u);
    }
}

static void test_cgo_bad_time_steps_are_refused(void)
{
    om_cgo f;
    om_quat qt = om_quat_identity();
    om_imu_sample s = sample_of(qt, om_v3(OM_R(0.0), OM_R(0.0), OM_R(0.0)), 5000000u);
    om_quat q0;
    OM_CHECK(om_cgo_init(&f, &g_cfg) == OM_OK);
    OM_CHECK(om_cgo_update(&f, &s) == OM_OK);
    q0 = om_cgo_get_quat(&f);
    s.gyro_rad_s = om_v3(OM_R(5.0), OM_R(0.0), OM_R(0.0)); /* would rotate if integrated */
    OM_CHECK(om_cgo_update(&f, &s) == OM_E_INPUT);          /* dt == 0 */
    s.t_us = 4990000u;                                       /* backwards: wraps to ~71 min */
    OM_CHECK(om_cgo_update(&f, &s) == OM_E_INPUT);
    s.t_us = 4990000u + 2000000u;                            /* 2 s > max_dt 0.5 s */
    OM_CHECK(om_cgo_update(&f, &s) == OM_E_INPUT);
    OM_CHECK((om_cgo_get_flags(&f) & OM_CGO_INPUT_REJECTED) != 0u);
    OM_CHECK(same_quat(om_cgo_get_quat(&f), q0));
    OM_CHECK(om_cgo_get_stats(&f).input_rejected == 3u);
    /* timing restarted at the last refused sample: the next one 10 ms later is fine */
    s.t_us += 10000u;
    s.gyro_rad_s = om_v3(OM_R(0.0), OM_R(0.0), OM_R(0.0));
    OM_CHECK(om_cgo_update(&f, &s) == OM_OK);
    /* absurd but finite values: the state stays finite and unit */
    s.t_us += 10000u;
    s.gyro_rad_s = om_v3(OM_R(3e5), OM_R(-2e5), OM_R(1e5));
    s.acc_m_s2 = om_v3(OM_R(1e30), OM_R(1e30), OM_R(-1e30));
    s.mag_ut = om_v3(OM_R(1e-30), OM_R(0.0), OM_R(0.0));
    upd(&f, &s);
    OM_CHECK(quat_ok(om_cgo_get_quat(&f)));
    OM_CHECK(om_v3_isfinite(om_cgo_get_bias(&f)));
    OM_CHECK(om_cgo_update(NULL, &s) == OM_E_ARG);
    OM_CHECK(om_cgo_update(&f, NULL) == OM_E_ARG);
}

/* Converges from a caller-given attitude 180 deg off, both about a horizontal axis (tilt,
   where the cross-product correction vanishes) and about the vertical (heading). */
static void test_cgo_converges_from_180deg_error(void)
{
    int axis;
    for (axis = 0; axis < 2; axis++) {
        om_cgo f;
        om_quat qt = om_quat_from_euler(OM_R(5.0) * DEG, OM_R(-10.0) * DEG, OM_R(40.0) * DEG);
        om_quat err = axis == 0 ? om_q(OM_R(0.0), OM_R(1.0), OM_R(0.0), OM_R(0.0))
                                : om_q(OM_R(0.0), OM_R(0.0), OM_R(0.0), OM_R(1.0));
        uint32_t t = 0u;
        int i;
        OM_CHECK(om_cgo_init(&f, &g_cfg) == OM_OK);
        OM_CHECK(om_cgo_set_quat(&f, om_quat_mul(err, qt)) == OM_OK);
        OM_CHECK_NEAR(deg(om_cgo_get_quat(&f), qt), 180.0, 1e-3);
        /* boosted gain kp*boost = 5 rad/s: ~0.3 s to 90 deg at unit-length correction, then
           exponential; heading at 0.5 rad/s boosted. 30 s leave a wide margin. */
        for (i = 0; i < 3000; i++) {
            om_imu_sample s = sample_of(qt, om_v3(OM_R(0.0), OM_R(0.0), OM_R(0.0)), t);
            upd(&f, &s);
            t += 10000u;
        }
        OM_CHECK_LE(deg(om_cgo_get_quat(&f), qt), 0.5);
    }
}

/* A magnetometer reading alone cannot change the inclination, however wrong it is. */
static void test_cgo_mag_corrects_heading_only(void)
{
    om_cgo f;
    om_quat qt = om_quat_from_euler(OM_R(25.0) * DEG, OM_R(15.0) * DEG, OM_R(0.0));
    om_quat wrong = om_quat_from_euler(OM_R(-40.0) * DEG, OM_R(30.0) * DEG, OM_R(100.0) * DEG);
    om_imu_sample s = sample_of(qt, om_v3(OM_R(0.0), OM_R(0.0), OM_R(0.0)), 0u);
    om_quat q0, q1;
    double yaw_change;
    int i;
    om_cgo_config c = g_cfg;
    c.mag_gate = OM_R(100.0); /* let the wrong field in: only its heading effect is tested */
    OM_CHECK(om_cgo_init(&f, &c) == OM_OK);
    OM_CHECK(om_cgo_update(&f, &s) == OM_OK);
    for (i = 1; i < 50; i++) { /* settle (leave the converging phase) */
        s.t_us += 10000u;
        upd(&f, &s);
    }
    q0 = om_cgo_get_quat(&f);
    s.has = OM_HAS_GYRO | OM_HAS_MAG;
    s.mag_ut = mag_of(wrong); /* field of a very different attitude */
    for (i = 0; i < 500; i++) {
        s.t_us += 10000u;
        upd(&f, &s);
    }
    q1 = om_cgo_get_quat(&f);
    yaw_change = deg(q0, q1);
    OM_CHECK_LE(incl_deg(q0, q1), 1e-3); /* float rounding over 500 steps */
    OM_CHECK(yaw_change > 5.0);         /* but the heading did move */
}

/* At rest the gyro bias is learned directly (rest detection), on all three axes. */
static void test_cgo_learns_bias_at_rest(void)
{
    om_cgo f;
    om_quat qt = om_quat_from_euler(OM_R(3.0) * DEG, OM_R(-4.0) * DEG, OM_R(50.0) * DEG);
    om_vec3 b = om_v3(OM_R(0.01), OM_R(-0.02), OM_R(0.015));
    om_vec3 e;
    uint32_t t = 0u;
    int i;
    OM_CHECK(om_cgo_init(&f, &g_cfg) == OM_OK);
    for (i = 0; i < 1500; i++) { /* 15 s: rest after 1 s, then tau 2 s: e^-7 of the bias left */
        om_imu_sample s = sample_of(qt, b, t);
        upd(&f, &s);
        t += 10000u;
    }
    OM_CHECK((om_cgo_get_flags(&f) & OM_CGO_REST) != 0u);
    e = om_v3_sub(om_cgo_get_bias(&f), b);
    OM_CHECK_LE(om_v3_norm(e), 1e-4);
    /* the drift before the bias is learned (|b| 1.5 deg/s for ~1 s plus ~2 s of rest_tau) is
       corrected afterwards: tilt at kp 0.5/s through the 2 s low-pass (< 0.2 deg left after
       12 s), heading at kp k_mag = 0.05/s (~2.6 deg of drift, about half left after 12 s) */
    OM_CHECK_LE(incl_deg(om_cgo_get_quat(&f), qt), 0.2);
    OM_CHECK_LE(deg(om_cgo_get_quat(&f), qt), 3.0);
}

/* Multi-rate input: gyro at 200 Hz, acc at 100 Hz, mag at 50 Hz, plus samples carrying acc
   only (no gyro: correction without propagation). The estimate tracks a rotation. */
static void test_cgo_multirate_input_tracks(void)
{
    om_cgo f;
    om_quat qt = om_quat_from_euler(OM_R(10.0) * DEG, OM_R(5.0) * DEG, OM_R(30.0) * DEG);
    om_vec3 w = om_v3(OM_R(0.4), OM_R(0.3), OM_R(-0.6));
    uint32_t t = 0u;
    int i;
    double worst = 0.0;
    OM_CHECK(om_cgo_init(&f, &g_cfg) == OM_OK);
    for (i = 0; i < 4000; i++) {
        om_imu_sample s = sample_of(qt, w, t);
        s.has = (uint8_t)(OM_HAS_GYRO | (i % 2 == 0 ? OM_HAS_ACC : 0u) | (i % 4 == 0 ? OM_HAS_MAG : 0u));
        if (i % 2 == 1) {
            s.acc_m_s2 = om_v3((om_real)NAN, (om_real)NAN, (om_real)NAN); /* ignored: bit clear */
        }
        OM_CHECK(om_cgo_update(&f, &s) >= OM_OK || i == 0);
        if (i % 10 == 5) {
            om_imu_sample a = sample_of(qt, w, t);
            a.has = OM_HAS_ACC;
            OM_CHECK(om_cgo_update(&f, &a) == OM_OK);
        }
        if (i > 400) {
            double d = deg(om_cgo_get_quat(&f), qt);
            worst = d > worst ? d : worst;
        }
        qt = om_quat_integrate(qt, w, OM_R(0.005));
        t += 5000u;
    }
    /* noise-free, exact gyro: only float rounding remains */
    OM_CHECK_LE(worst, 0.01);
}

/* ENU output is the NED estimate re-expressed, and set_quat takes cfg.frame. */
/* Time (s) for the estimate to cover 63 % of a 10 deg step of the observed direction (gravity
 * turned about the sensor x axis, or the field about the vertical) on a static device at
 * 200 Hz whose accelerometer (or magnetometer) reads every `every`-th sample, with the
 * config set for that rate by om_cgo_config_for_rates when `scaled`. */
static double step_t63(int heading, int every, int scaled)
{
    om_cgo f;
    om_cgo_config c = g_cfg;
    const om_quat qt = om_quat_from_euler(OM_R(0.1), OM_R(-0.05), OM_R(0.3));
    const om_quat turn = heading ? om_quat_from_rotvec(om_v3(OM_R(0.0), OM_R(0.0), OM_R(10.0) * DEG))
                                 : om_quat_from_rotvec(om_v3(OM_R(10.0) * DEG, OM_R(0.0), OM_R(0.0)));
    const om_quat q_new = heading ? om_quat_mul(om_quat_conj(turn), qt) : om_quat_mul(qt, om_quat_conj(turn));
    double e0 = 0.0, t63 = -1.0;
    int k, n0 = 20 * 200, n = n0 + (heading ? 120 : 20) * 200;
    c.rest_gyro_rad_s = OM_R(0.0); /* a static run: no rest learning in the way */
    c.ki_rad_s2 = OM_R(0.0);
    if (scaled) {
        OM_CHECK(om_cgo_config_for_rates(&c, heading ? OM_R(1.0) : (om_real)every, heading ? (om_real)every : OM_R(1.0)) ==
                 OM_OK);
    }
    OM_CHECK(om_cgo_init(&f, &c) == OM_OK);
    for (k = 0; k < n; k++) {
        om_imu_sample s = sample_of(qt, om_v3(OM_R(0.0), OM_R(0.0), OM_R(0.0)), (uint32_t)k * 5000u);
        double e;
        if (k >= n0) {
            if (heading) {
                s.mag_ut = om_quat_rotate_inv(qt, om_quat_rotate(turn, om_v3(OM_R(25.0), OM_R(0.0), OM_R(43.30127))));
            } else {
                s.acc_m_s2 = om_quat_rotate(turn, s.acc_m_s2);
            }
        }
        if (k % every != 0) s.has = (uint8_t)(s.has & ~(heading ? OM_HAS_MAG : OM_HAS_ACC));
        upd(&f, &s);
        if (k < n0) continue;
        e = heading ? deg(om_cgo_get_quat(&f), q_new) : incl_deg(om_cgo_get_quat(&f), q_new);
        if (k == n0) e0 = e;
        if (t63 < 0.0 && e < e0 * 0.3679) t63 = (k - n0) * 0.005;
    }
    OM_CHECK(e0 > 9.0); /* the step was seen whole */
    return t63;
}

/* Multi-rate: the CGO's gains act per reading (its 64-byte state has no room to time the
 * readings), so a sensor at a fraction of the gyro's rate needs its gains set for that rate:
 * om_cgo_config_for_rates (what the CLI does, from the readings counted so far). Measured: tilt
 * 3.17 s with the accelerometer at 200 Hz, 3.14 s at 50 Hz with the scaled config, 12.7 s
 * without; heading 20.0 s at 200 Hz, 20.1 s at 20 Hz scaled, beyond the 120 s run without. */
static void test_cgo_config_for_rates_keeps_time_constants(void)
{
    om_cgo_config c = g_cfg, d;
    double t1 = step_t63(0, 1, 0), t4 = step_t63(0, 4, 1), t4u = step_t63(0, 4, 0);
    double h1 = step_t63(1, 1, 0), h10 = step_t63(1, 10, 1), h10u = step_t63(1, 10, 0);
    if (getenv("OM_CGO_PRINT") != NULL) {
        printf("t63 tilt %.3f s, acc every 4th %.3f s (unscaled %.3f); heading %.3f s, mag every 10th %.3f s (unscaled %.3f)\n",
               t1, t4, t4u, h1, h10, h10u);
    }
    OM_CHECK(t1 > 0.0 && h1 > 0.0);
    OM_CHECK_LE(fabs(t4 / t1 - 1.0), 0.1);
    OM_CHECK_LE(fabs(h10 / h1 - 1.0), 0.1);
    OM_CHECK(t4u < 0.0 || t4u > 2.0 * t1);  /* without: slower by about the rate ratio */
    OM_CHECK(h10u < 0.0 || h10u > 2.0 * h1);
    /* ratios outside [1, 1000] (and NaN) are refused, the config untouched; 1 changes nothing */
    d = c;
    OM_CHECK(om_cgo_config_for_rates(&d, OM_R(0.5), OM_R(1.0)) == OM_E_ARG);
    OM_CHECK(om_cgo_config_for_rates(&d, OM_R(1.0), OM_R(1001.0)) == OM_E_ARG);
    OM_CHECK(om_cgo_config_for_rates(&d, (om_real)NAN, OM_R(1.0)) == OM_E_ARG);
    OM_CHECK(om_cgo_config_for_rates(NULL, OM_R(1.0), OM_R(1.0)) == OM_E_ARG);
    OM_CHECK(om_cgo_config_for_rates(&d, OM_R(1.0), OM_R(1.0)) == OM_OK);
    OM_CHECK(memcmp(&c, &d, sizeof c) == 0);
}

static void test_cgo_enu_frame_matches_ned(void)
{
    om_cgo n, e;
    om_cgo_config ce = g_cfg;
    om_quat qt = om_quat_from_euler(OM_R(10.0) * DEG, OM_R(-20.0) * DEG, OM_R(75.0) * DEG);
    om_vec3 w = om_v3(OM_R(0.1), OM_R(0.2), OM_R(0.3));
    uint32_t t = 0u;
    int i;
    ce.frame = OM_FRAME_ENU;
    OM_CHECK(om_cgo_init(&n, &g_cfg) == OM_OK);
    OM_CHECK(om_cgo_init(&e, &ce) == OM_OK);
    for (i = 0; i < 300; i++) {
        om_imu_sample s = sample_of(qt, w, t);
        upd(&n, &s);
        upd(&e, &s);
        qt = om_quat_integrate(qt, w, OM_R(0.01));
        t += 10000u;
    }
    OM_CHECK_LE(deg(om_cgo_get_quat(&e), om_quat_from_ned(om_cgo_get_quat(&n), OM_FRAME_ENU)), 1e-4); /* float rounding of the frame turn */
    OM_CHECK(om_cgo_set_quat(&e, om_quat_from_ned(qt, OM_FRAME_ENU)) == OM_OK);
    OM_CHECK_LE(deg(om_quat_to_ned(om_cgo_get_quat(&e), OM_FRAME_ENU), qt), 1e-4);
    OM_CHECK(om_cgo_set_quat(&e, om_q(OM_R(0.0), OM_R(0.0), OM_R(0.0), OM_R(0.0))) == OM_E_ARG);
    OM_CHECK(om_cgo_set_quat(&e, om_q((om_real)NAN, OM_R(0.0), OM_R(0.0), OM_R(1.0))) == OM_E_ARG);
}

static void test_cgo_reset_forgets_state_keeps_config(void)
{
    om_cgo f;
    om_quat qt = om_quat_from_euler(OM_R(30.0) * DEG, OM_R(0.0), OM_R(0.0));
    om_imu_sample s = sample_of(qt, om_v3(OM_R(0.0), OM_R(0.0), OM_R(0.0)), 0u);
    OM_CHECK(om_cgo_init(&f, &g_cfg) == OM_OK);
    OM_CHECK(om_cgo_update(&f, &s) == OM_OK);
    om_cgo_reset(&f);
    OM_CHECK(!om_cgo_is_initialised(&f));
    OM_CHECK_LE(deg(om_cgo_get_quat(&f), om_quat_identity()), 1e-9);
    OM_CHECK(om_cgo_update(&f, &s) == OM_OK); /* re-initialises with the same config */
    OM_CHECK_LE(deg(om_cgo_get_quat(&f), qt), 0.01);
}

/* Gyro-only steps beyond the common series (|theta| > 0.05 rad per step): the step rotation
 * comes from theta/2^k by its series, squared k times. Without readings nothing corrects the
 * attitude, so after n steps about a fixed axis it must be exp(n theta / 2) up to rounding:
 * float ~1e-7 rad per operation, the k squarings double it k times (k <= 5 here: 3e-6 rad per
 * step), over 10 steps < 5e-5 rad. A 4th-order series without the halving is 0.7 rad off at
 * 13.5 rad per step; one squaring missing, a factor 2 in the angle. */
static void test_cgo_large_gyro_steps_are_exact_rotations(void)
{
    const double w[3] = {0.48, -0.6, 0.64}; /* unit axis */
    const double rate[3] = {20.0, 20.0, 30.0}, dts[3] = {0.004, 0.1, 0.45}; /* 0.08, 2, 13.5 rad */
    int c;
    for (c = 0; c < 3; c++) {
        om_cgo f;
        om_imu_sample x;
        om_quat truth;
        double th = rate[c] * dts[c] * 10.0;
        int k;
        OM_CHECK(om_cgo_init(&f, &g_cfg) == OM_OK);
        OM_CHECK(om_cgo_set_quat(&f, om_quat_identity()) == OM_OK);
        x.has = OM_HAS_GYRO;
        x.gyro_rad_s = om_v3((om_real)(rate[c] * w[0]), (om_real)(rate[c] * w[1]), (om_real)(rate[c] * w[2]));
        x.acc_m_s2 = x.mag_ut = om_v3(OM_R(0.0), OM_R(0.0), OM_R(0.0));
        for (k = 0; k <= 10; k++) {
            x.t_us = 1000u + (uint32_t)(k * (int)(dts[c] * 1e6 + 0.5)); /* the first sample starts the clock */
            OM_CHECK(om_cgo_update(&f, &x) == OM_OK);
        }
        truth = om_q((om_real)cos(th / 2.0), (om_real)(sin(th / 2.0) * w[0]), (om_real)(sin(th / 2.0) * w[1]),
                     (om_real)(sin(th / 2.0) * w[2]));
        printf("  %.2f rad per step: %.3g rad from the exact rotation\n", rate[c] * dts[c],
               (double)om_quat_angle(om_cgo_get_quat(&f), truth));
        OM_CHECK_LE(om_quat_angle(om_cgo_get_quat(&f), truth), OM_R(5e-5));
        OM_CHECK(quat_ok(om_cgo_get_quat(&f)));
    }
}

int main(void)
{
    OM_RUN(test_cgo_init_validates_config);
    OM_RUN(test_cgo_init_validates_every_real_member);
    OM_RUN(test_cgo_first_sample_initialises_attitude);
    OM_RUN(test_cgo_rejected_samples_leave_no_trace);
    OM_RUN(test_cgo_bad_acc_or_mag_equals_missing_reading);
    OM_RUN(test_cgo_bad_time_steps_are_refused);
    OM_RUN(test_cgo_converges_from_180deg_error);
    OM_RUN(test_cgo_mag_corrects_heading_only);
    OM_RUN(test_cgo_learns_bias_at_rest);
    OM_RUN(test_cgo_multirate_input_tracks);
    OM_RUN(test_cgo_config_for_rates_keeps_time_constants);
    OM_RUN(test_cgo_enu_frame_matches_ned);
    OM_RUN(test_cgo_reset_forgets_state_keeps_config);
    OM_RUN(test_cgo_large_gyro_steps_are_exact_rotations);
    OM_TEST_END("test_cgo");
}
