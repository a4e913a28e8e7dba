/* test_cgo_q31.c - the fixed-point CGO: agreement with the float CGO on simulated int16
 * sensor counts (both filters see exactly the same readings), the input rules, and the
 * heading-only magnetometer. Host and bare metal (make test-qemu): C99 + libm only. */
#include <stdint.h>
#include <stdlib.h>
#include "om_test.h"
#include "openmotion/om_calib_q31.h"
#include "openmotion/om_cgo.h"
#include "openmotion/om_cgo_q31.h"
#include "openmotion/om_math.h"

#define Q30F 1073741824.0
#define RAD2DEG 57.29577951308232

static int quick(void)
{
    const char *e = getenv("OM_TEST_QUICK"); /* bare metal: set by test/qemu/startup.c */
    return e != NULL && e[0] == '1';
}

static om_quat q30_to_quat(const om_quat_q30 *q)
{
    return om_q((om_real)(q->w / Q30F), (om_real)(q->x / Q30F), (om_real)(q->y / Q30F), (om_real)(q->z / Q30F));
}

/* ---- a small deterministic IMU simulator (double), int16 counts out ----------------- */
#define GYRO_LSB (0.061 * 3.14159265358979323846 / 180.0) /* rad/s per count, +-2000 dps */
#define ACC_LSB (16.0 * 9.80665 / 32768.0)                /* m/s^2 per count, +-16 g */
#define MAG_LSB 0.15                                      /* uT per count */

static uint64_t rng_s = 0x243F6A8885A308D3ULL;
static double gauss(void)
{
    /* sum of 12 uniforms - 6: unit variance, deterministic, no libm needed */
    double s = 0;
    int i;
    for (i = 0; i < 12; i++) {
        rng_s = rng_s * 6364136223846793005ULL + 1442695040888963407ULL;
        s += (double)(rng_s >> 11) / 9007199254740992.0;
    }
    return s - 6.0;
}

typedef struct sim {
    double q[4];    /* true sensor-to-NED */
    double t;
    double bias[3]; /* true gyro bias, rad/s */
} sim;

static int16_t cnt(double v, double lsb)
{
    double c = floor(v / lsb + 0.5);
    return (int16_t)(c > 32767 ? 32767 : (c < -32768 ? -32768 : c));
}

static void rot_inv(const double q[4], const double v[3], double o[3])
{
    double w = q[0], x = -q[1], y = -q[2], z = -q[3];
    double tx = 2 * (y * v[2] - z * v[1]), ty = 2 * (z * v[0] - x * v[2]), tz = 2 * (x * v[1] - y * v[0]);
    o[0] = v[0] + w * tx + y * tz - z * ty;
    o[1] = v[1] + w * ty + z * tx - x * tz;
    o[2] = v[2] + w * tz + x * ty - y * tx;
}

/* one step of dt: smooth rotation (rest for the first 3 s), NED gravity, 50 uT field with
 * 60 deg dip, consumer-MEMS noise; returns raw counts */
static void sim_step(sim *s, double dt, om_imu_raw *r)
{
    double w[3], g[3] = {0, 0, -9.80665}, m[3] = {25.0, 0.0, 43.30127}, a[3], mb[3], th[3], n, k, d[4], q[4];
    int i;
    double on = s->t > 3.0 ? 1.0 : 0.0;
    w[0] = on * 0.9 * sin(0.61 * s->t);
    w[1] = on * 0.7 * sin(1.13 * s->t + 1.0);
    w[2] = on * 1.1 * sin(0.37 * s->t + 2.0);
    rot_inv(s->q, g, a);
    rot_inv(s->q, m, mb);
    r->t_us = (uint32_t)(s->t * 1e6 + 0.5);
    r->has = OM_HAS_GYRO | OM_HAS_ACC | OM_HAS_MAG;
    for (i = 0; i < 3; i++) {
        r->gyro[i] = cnt(w[i] + s->bias[i] + 0.003 * gauss(), GYRO_LSB);
        r->acc[i] = cnt(a[i] + 0.03 * gauss(), ACC_LSB);
        r->mag[i] = cnt(mb[i] + 0.3 * gauss(), MAG_LSB);
    }
    /* propagate the truth: q (x) exp(w dt / 2) */
    for (i = 0; i < 3; i++) th[i] = w[i] * dt;
    n = sqrt(th[0] * th[0] + th[1] * th[1] + th[2] * th[2]);
    k = n > 1e-12 ? sin(0.5 * n) / n : 0.5;
    d[0] = cos(0.5 * n); d[1] = th[0] * k; d[2] = th[1] * k; d[3] = th[2] * k;
    q[0] = s->q[0] * d[0] - s->q[1] * d[1] - s->q[2] * d[2] - s->q[3] * d[3];
    q[1] = s->q[0] * d[1] + s->q[1] * d[0] + s->q[2] * d[3] - s->q[3] * d[2];
    q[2] = s->q[0] * d[2] - s->q[1] * d[3] + s->q[2] * d[0] + s->q[3] * d[1];
    q[3] = s->q[0] * d[3] + s->q[1] * d[2] - s->q[2] * d[1] + s->q[3] * d[0];
    n = sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3]);
    for (i = 0; i < 4; i++) s->q[i] = q[i] / n;
    s->t += dt;
}

static void to_float(const om_imu_raw *r, om_imu_sample *f)
{
    f->t_us = r->t_us;
    f->has = r->has;
    f->gyro_rad_s = om_v3((om_real)(r->gyro[0] * GYRO_LSB), (om_real)(r->gyro[1] * GYRO_LSB), (om_real)(r->gyro[2] * GYRO_LSB));
    f->acc_m_s2 = om_v3((om_real)(r->acc[0] * ACC_LSB), (om_real)(r->acc[1] * ACC_LSB), (om_real)(r->acc[2] * ACC_LSB));
    f->mag_ut = om_v3((om_real)(r->mag[0] * MAG_LSB), (om_real)(r->mag[1] * MAG_LSB), (om_real)(r->mag[2] * MAG_LSB));
}

static void make_cal(om_calib_q31 *c)
{
    const om_real id[3][3] = {{OM_R(1.0), OM_R(0.0), OM_R(0.0)}, {OM_R(0.0), OM_R(1.0), OM_R(0.0)}, {OM_R(0.0), OM_R(0.0), OM_R(1.0)}};
    const om_real z[3] = {OM_R(0.0), OM_R(0.0), OM_R(0.0)};
    OM_CHECK(om_calib_q31_sensor_from_real(z, id, (om_real)GYRO_LSB, OM_CALIB_Q31_GYRO_FRAC, &c->gyro) == OM_OK);
    OM_CHECK(om_calib_q31_sensor_from_real(z, id, (om_real)ACC_LSB, OM_CALIB_Q31_ACC_FRAC, &c->acc) == OM_OK);
    OM_CHECK(om_calib_q31_sensor_from_real(z, id, (om_real)MAG_LSB, OM_CALIB_Q31_MAG_FRAC, &c->mag) == OM_OK);
}

/* Same int16 counts into both filters (float: counts * lsb; fixed: om_calib_q31). The
 * difference is then arithmetic only: Q30/Q31 state (1e-9) against float32 (6e-8 relative
 * per op), both forgotten with the filter's time constant; measured ~1e-3 deg. Bounds:
 * mean <= 0.01 deg, max <= 0.1 deg after 10 s (the start-up boost phase, 4 time constants
 * of 1/k_P = 2.5 s), an order of magnitude above the float32 noise and far below what any
 * algorithmic divergence between om_cgo.c and om_cgo_q31.c produces (>= 0.1 deg). */
static void test_cgo_q31_matches_float_cgo_on_simulated_counts(void)
{
    static om_cgo_config cf = OM_CGO_CONFIG_DEFAULT;
    static const om_cgo_q31_config cq = OM_CGO_Q31_CONFIG_DEFAULT;
    om_cgo f;
    om_cgo_q31 q;
    om_calib_q31 cal;
    sim s = {{1, 0, 0, 0}, 0.0, {0.01, -0.02, 0.015}};
    double sum = 0, mx = 0, dt = 1.0 / 200.0, truth_err = 0;
    long n = 0, i, steps = quick() ? 8000 : 24000;
    make_cal(&cal);
    OM_CHECK(om_cgo_init(&f, &cf) == OM_OK);
    OM_CHECK(om_cgo_q31_init(&q, &cq) == OM_OK);
    for (i = 0; i < steps; i++) {
        om_imu_raw r;
        om_imu_sample fs;
        om_imu_sample_q31 qs;
        om_quat_q30 qq;
        double d;
        sim_step(&s, dt, &r);
        to_float(&r, &fs);
        OM_CHECK(om_calib_q31_apply(&cal, &r, &qs) == OM_OK);
        om_status st1 = om_cgo_update(&f, &fs), st2 = om_cgo_q31_update(&q, &qs);
        OM_CHECK(st1 >= 0 || st1 == OM_E_NODATA);
        OM_CHECK(st2 >= 0 || st2 == OM_E_NODATA);
        if (s.t < 10.0) continue;
        om_cgo_q31_get_quat(&q, &qq);
        d = (double)om_quat_angle(om_cgo_get_quat(&f), q30_to_quat(&qq)) * RAD2DEG;
        sum += d;
        n++;
        if (d > mx) mx = d;
        truth_err = (double)om_quat_angle(q30_to_quat(&qq),
                                          om_q((om_real)s.q[0], (om_real)s.q[1], (om_real)s.q[2], (om_real)s.q[3])) * RAD2DEG;
    }
    printf("  cgo-q vs cgo on simulated counts: mean %.5f deg, max %.5f deg; cgo-q vs truth at the end %.3f deg\n",
           sum / (double)n, mx, truth_err);
    OM_CHECK_LE(sum / (double)n, 0.01);
    OM_CHECK_LE(mx, 0.1);
    /* and it is tracking: a diverged estimate wanders over tens of degrees; this one carries
       only the CGO's own error (slow heading gain, bias still being learned), < 10 deg */
    OM_CHECK_LE(truth_err, 10.0);
}

static void test_cgo_q31_init_matches_float_triad(void)
{
    static const om_cgo_q31_config cq = OM_CGO_Q31_CONFIG_DEFAULT;
    om_cgo_q31 q;
    om_quat_q30 qq;
    om_quat ref;
    om_vec3 a = om_v3(OM_R(3.1), OM_R(-4.2), OM_R(-8.0)), m = om_v3(OM_R(20.0), OM_R(-11.0), OM_R(35.0));
    om_imu_sample_q31 s;
    int i;
    s.t_us = 1000u;
    s.has = OM_HAS_GYRO | OM_HAS_ACC | OM_HAS_MAG;
    for (i = 0; i < 3; i++) s.gyro_q24[i] = 0;
    s.acc_q16[0] = (int32_t)((double)a.x * 65536.0); s.acc_q16[1] = (int32_t)((double)a.y * 65536.0); s.acc_q16[2] = (int32_t)((double)a.z * 65536.0);
    s.mag_q16[0] = (int32_t)((double)m.x * 65536.0); s.mag_q16[1] = (int32_t)((double)m.y * 65536.0); s.mag_q16[2] = (int32_t)((double)m.z * 65536.0);
    OM_CHECK(om_cgo_q31_init(&q, &cq) == OM_OK);
    OM_CHECK(om_cgo_q31_update(&q, &s) == OM_OK);
    OM_CHECK(om_cgo_q31_get_flags(&q) & OM_CGO_Q31_INITIALISED);
    OM_CHECK(om_quat_from_acc_mag(a, &m, &ref) == OM_OK);
    om_cgo_q31_get_quat(&q, &qq);
    /* Q16 inputs (1.5e-5 relative) and Q30 arithmetic against float32: 1e-5 rad is generous */
    OM_CHECK_LE(om_quat_angle(q30_to_quat(&qq), ref), 1e-5);
    /* 6D: tilt only, yaw 0 as om_quat_from_acc_mag(a, NULL) */
    {
        om_cgo_q31_config c6 = OM_CGO_Q31_CONFIG_DEFAULT;
        c6.use_mag = 0;
        OM_CHECK(om_cgo_q31_init(&q, &c6) == OM_OK);
        OM_CHECK(om_cgo_q31_update(&q, &s) == OM_OK);
        OM_CHECK(om_quat_from_acc_mag(a, NULL, &ref) == OM_OK);
        om_cgo_q31_get_quat(&q, &qq);
        OM_CHECK_LE(om_quat_angle(q30_to_quat(&qq), ref), 1e-5);
    }
}

static om_status feed_rest(om_cgo_q31 *q, uint32_t t_us, om_imu_sample_q31 *s)
{
    s->t_us = t_us;
    s->has = OM_HAS_GYRO | OM_HAS_ACC | OM_HAS_MAG;
    s->gyro_q24[0] = s->gyro_q24[1] = s->gyro_q24[2] = 0;
    s->acc_q16[0] = 0; s->acc_q16[1] = 0; s->acc_q16[2] = -(int32_t)(9.80665 * 65536.0);
    s->mag_q16[0] = 25 * 65536; s->mag_q16[1] = 0; s->mag_q16[2] = 43 * 65536;
    return om_cgo_q31_update(q, s);
}

static void test_cgo_q31_rejects_bad_time_step_and_keeps_state(void)
{
    static const om_cgo_q31_config cq = OM_CGO_Q31_CONFIG_DEFAULT;
    om_cgo_q31 q;
    om_imu_sample_q31 s;
    om_quat_q30 before, after;
    OM_CHECK(om_cgo_q31_init(&q, &cq) == OM_OK);
    OM_CHECK(feed_rest(&q, 1000u, &s) == OM_OK);
    OM_CHECK(feed_rest(&q, 6000u, &s) >= 0);
    om_cgo_q31_get_quat(&q, &before);
    s.t_us = 6000u; /* dt == 0 */
    OM_CHECK(om_cgo_q31_update(&q, &s) == OM_E_INPUT);
    s.t_us = 2000u; /* backwards: wraps to ~71 minutes > max_dt */
    OM_CHECK(om_cgo_q31_update(&q, &s) == OM_E_INPUT);
    OM_CHECK(om_cgo_q31_get_flags(&q) & OM_CGO_Q31_INPUT_REJECTED);
    OM_CHECK(om_cgo_q31_get_stats(&q).input_rejected == 2u);
    om_cgo_q31_get_quat(&q, &after);
    OM_CHECK(before.w == after.w && before.x == after.x && before.y == after.y && before.z == after.z);
    OM_CHECK(om_cgo_q31_update(NULL, &s) == OM_E_ARG);
}

static void test_cgo_q31_zero_acc_and_mag_rejected_state_stays_unit(void)
{
    static const om_cgo_q31_config cq = OM_CGO_Q31_CONFIG_DEFAULT;
    om_cgo_q31 q;
    om_imu_sample_q31 s;
    om_quat_q30 qq;
    double n;
    uint32_t t = 1000u;
    int i;
    OM_CHECK(om_cgo_q31_init(&q, &cq) == OM_OK);
    OM_CHECK(feed_rest(&q, t, &s) == OM_OK);
    for (i = 0; i < 100; i++) {
        t += 5000u;
        s.t_us = t;
        s.gyro_q24[0] = 40000000; s.gyro_q24[1] = -INT32_MAX; s.gyro_q24[2] = INT32_MAX; /* extremes */
        s.acc_q16[0] = s.acc_q16[1] = s.acc_q16[2] = 0;
        s.mag_q16[0] = s.mag_q16[1] = s.mag_q16[2] = 0;
        OM_CHECK(om_cgo_q31_update(&q, &s) == OM_PARTIAL);
    }
    OM_CHECK(om_cgo_q31_get_flags(&q) & OM_CGO_Q31_ACC_BAD);
    OM_CHECK(om_cgo_q31_get_flags(&q) & OM_CGO_Q31_MAG_BAD);
    OM_CHECK(om_cgo_q31_get_stats(&q).acc_rejected == 100u);
    om_cgo_q31_get_quat(&q, &qq);
    n = sqrt((double)qq.w * qq.w + (double)qq.x * qq.x + (double)qq.y * qq.y + (double)qq.z * qq.z) / Q30F;
    OM_CHECK_NEAR(n, 1.0, 1e-7);
    /* extreme saturated acc/mag readings are handled too */
    s.acc_q16[0] = INT32_MIN; s.acc_q16[1] = INT32_MAX; s.acc_q16[2] = INT32_MIN;
    s.mag_q16[0] = INT32_MAX; s.mag_q16[1] = INT32_MIN; s.mag_q16[2] = INT32_MAX;
    t += 5000u;
    s.t_us = t;
    OM_CHECK(om_cgo_q31_update(&q, &s) >= 0);
    om_cgo_q31_get_quat(&q, &qq);
    n = sqrt((double)qq.w * qq.w + (double)qq.x * qq.x + (double)qq.y * qq.y + (double)qq.z * qq.z) / Q30F;
    OM_CHECK_NEAR(n, 1.0, 1e-7);
}

/* The magnetometer corrects heading only: start level with a 90 deg heading error and feed a
 * level accelerometer; the inclination must stay below the noise while heading converges
 * (boosted k_P k_mag = 0.5 rad/s down to 1 deg, then 0.05 rad/s: 60 s leave < 0.5 deg). */
static void test_cgo_q31_mag_corrects_heading_without_tilting(void)
{
    static const om_cgo_q31_config cq = OM_CGO_Q31_CONFIG_DEFAULT;
    om_cgo_q31 q;
    om_imu_sample_q31 s;
    om_quat_q30 q0, qq;
    uint32_t t = 1000u;
    int i;
    double worst_tilt = 0;
    OM_CHECK(om_cgo_q31_init(&q, &cq) == OM_OK);
    q0.w = (int32_t)(0.70710678 * Q30F); q0.x = 0; q0.y = 0; q0.z = (int32_t)(0.70710678 * Q30F); /* yaw 90 */
    OM_CHECK(om_cgo_q31_set_quat(&q, &q0) == OM_OK);
    for (i = 0; i < 12000; i++) {
        om_quat e;
        double tilt;
        OM_CHECK(feed_rest(&q, t, &s) >= 0);
        t += 5000u;
        om_cgo_q31_get_quat(&q, &qq);
        e = q30_to_quat(&qq);
        /* inclination of e: angle between its down axis and the true down */
        tilt = 2.0 * asin(sqrt((double)(e.x * e.x + e.y * e.y))) * RAD2DEG;
        if (tilt > worst_tilt) worst_tilt = tilt;
    }
    OM_CHECK_LE(worst_tilt, 0.01);
    OM_CHECK_LE(om_quat_angle(q30_to_quat(&qq), om_quat_identity()), 0.5 * 3.14159265 / 180.0);
}

/* The fixed-point defaults are the float defaults (so cgo-q is the same filter out of the box) */
static void test_cgo_q31_defaults_match_float_defaults(void)
{
    static const om_cgo_config r = OM_CGO_CONFIG_DEFAULT;
    static const om_cgo_q31_config d = OM_CGO_Q31_CONFIG_DEFAULT;
    om_cgo_q31_config q;
    om_cgo_q31 f;
    OM_CHECK(om_cgo_q31_config_from_real(&r, &q) == OM_OK);
    OM_CHECK(q.frame == d.frame && q.use_mag == d.use_mag);
    OM_CHECK(q.kp_q24 == d.kp_q24 && q.ki_q24 == d.ki_q24 && q.ki_rest_q24 == d.ki_rest_q24);
    OM_CHECK(q.k_acc_q24 == d.k_acc_q24 && q.k_mag_q24 == d.k_mag_q24 && q.kp_boost_q16 == d.kp_boost_q16);
    /* 9.80665 in float32 and then Q16 may round one LSB (1.5e-5 m/s^2) differently */
    OM_CHECK(q.gravity_q16 - d.gravity_q16 <= 1 && d.gravity_q16 - q.gravity_q16 <= 1);
    OM_CHECK(q.acc_gate_q16 == d.acc_gate_q16 && q.bias_gate_q16 == d.bias_gate_q16);
    OM_CHECK(q.acc_tau_us == d.acc_tau_us && q.acc_rate == d.acc_rate);
    OM_CHECK(q.mag_gate_q30 - d.mag_gate_q30 <= 64 && d.mag_gate_q30 - q.mag_gate_q30 <= 64); /* float32 0.2 */
    OM_CHECK(q.mag_tau_us == d.mag_tau_us && q.mag_rate == d.mag_rate);
    OM_CHECK(q.rest_gyro_q24 - d.rest_gyro_q24 <= 1 && d.rest_gyro_q24 - q.rest_gyro_q24 <= 1);
    OM_CHECK(q.rest_acc_q16 == d.rest_acc_q16 && q.rest_min_us == d.rest_min_us);
    OM_CHECK(q.rest_tau_us == d.rest_tau_us && q.rest_rate == d.rest_rate);
    OM_CHECK(q.bias_max_q31 - d.bias_max_q31 <= 128 && d.bias_max_q31 - q.bias_max_q31 <= 128);
    OM_CHECK(q.max_dt_us == d.max_dt_us);
    OM_CHECK(om_cgo_q31_init(&f, &q) == OM_OK);
}

static void test_cgo_q31_init_rejects_bad_config(void)
{
    om_cgo_q31 q;
    om_cgo_q31_config c = OM_CGO_Q31_CONFIG_DEFAULT;
    c.kp_boost_q16 = 1000;
    OM_CHECK(om_cgo_q31_init(&q, &c) == OM_E_ARG);
    c.kp_boost_q16 = OM_Q16_ONE;
    c.max_dt_us = 2000000u;
    OM_CHECK(om_cgo_q31_init(&q, &c) == OM_E_ARG);
    c.max_dt_us = 500000u;
    c.kp_q24 = -1;
    OM_CHECK(om_cgo_q31_init(&q, &c) == OM_E_ARG);
    c.kp_q24 = 1 << 24;
    c.rest_rate = c.rest_rate + 1000; /* rate inconsistent with its time constant */
    OM_CHECK(om_cgo_q31_init(&q, &c) == OM_E_ARG);
    OM_CHECK(om_cgo_q31_init(NULL, &c) == OM_E_ARG);
}

int main(void)
{
    OM_RUN(test_cgo_q31_matches_float_cgo_on_simulated_counts);
    OM_RUN(test_cgo_q31_init_matches_float_triad);
    OM_RUN(test_cgo_q31_rejects_bad_time_step_and_keeps_state);
    OM_RUN(test_cgo_q31_zero_acc_and_mag_rejected_state_stays_unit);
    OM_RUN(test_cgo_q31_mag_corrects_heading_without_tilting);
    OM_RUN(test_cgo_q31_defaults_match_float_defaults);
    OM_RUN(test_cgo_q31_init_rejects_bad_config);
    OM_TEST_END("test_cgo_q31");
}
