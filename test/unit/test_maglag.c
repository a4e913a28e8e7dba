/* test_maglag.c - magnetometer latency estimate and compensation (om_maglag).
 *
 * Synthetic motion with a known answer: the body turns about a fixed tilted axis n with the
 * angle phi(t) = (A / W) (1 - cos(W t)) (rate A sin(W t) n), so the true body-frame field is
 * exactly R(phi(t))^T m_e and a reading lagged by tau is R(phi(t - tau))^T m_e. The gyro
 * reading of each step is its mean rate, (phi(t_k) - phi(t_k-1)) / dt n (the rate held over
 * the step that ends at the sample, as the filters integrate it). Noise from om_rng. */
#include <math.h>
#include <string.h>

#include "om_test.h"
#include "openmotion/om_maglag.h"
#include "openmotion/om_math.h"
#include "openmotion/om_rng.h"

#define RATE_HZ 200.0
#define A_RAD_S 6.0
#define W_RAD_S (2.0 * 3.14159265358979 * 1.5)

static const double N_AX[3] = {0.3, -0.5, 0.8124038404635961}; /* unit */
static const double M_E[3] = {20.0, 1.5, 44.0};                   /* uT */

static double phi(double t, double a) { return t <= 0.0 ? 0.0 : a / W_RAD_S * (1.0 - cos(W_RAD_S * t)); }

/* R(phi)^T v for the rotation by phi about N_AX (Rodrigues, transposed: angle -phi) */
static void rot_t(double ang, const double v[3], double out[3])
{
    double c = cos(ang), s = -sin(ang), d = N_AX[0] * v[0] + N_AX[1] * v[1] + N_AX[2] * v[2];
    double cx = N_AX[1] * v[2] - N_AX[2] * v[1], cy = N_AX[2] * v[0] - N_AX[0] * v[2],
           cz = N_AX[0] * v[1] - N_AX[1] * v[0];
    out[0] = v[0] * c + cx * s + N_AX[0] * d * (1.0 - c);
    out[1] = v[1] * c + cy * s + N_AX[1] * d * (1.0 - c);
    out[2] = v[2] * c + cz * s + N_AX[2] * d * (1.0 - c);
}

typedef struct {
    double lag_s, a_rad_s, mag_noise_ut, gyro_noise;
    int hold_every; /* > 1: the magnetometer has a new value every hold_every samples, held between */
} scene;

/* sample k of a scene; truth = the unlagged body-frame field at t_k */
static om_imu_sample make(const scene *sc, int k, om_rng *rng, double truth[3], om_vec3 *held)
{
    double dt = 1.0 / RATE_HZ, t = k * dt, m[3];
    double w = (phi(t, sc->a_rad_s) - phi(t - dt, sc->a_rad_s)) / dt;
    om_imu_sample s;
    s.t_us = (uint32_t)(k * (1e6 / RATE_HZ) + 0.5);
    s.has = OM_HAS_GYRO | OM_HAS_MAG;
    s.gyro_rad_s = om_v3((om_real)(w * N_AX[0] + sc->gyro_noise * (double)om_rng_normal(rng)),
                         (om_real)(w * N_AX[1] + sc->gyro_noise * (double)om_rng_normal(rng)),
                         (om_real)(w * N_AX[2] + sc->gyro_noise * (double)om_rng_normal(rng)));
    s.acc_m_s2 = om_v3(OM_R(0.0), OM_R(0.0), OM_R(9.8));
    rot_t(phi(t, sc->a_rad_s), M_E, truth);
    rot_t(phi(t - sc->lag_s, sc->a_rad_s), M_E, m);
    if (sc->hold_every > 1 && k % sc->hold_every != 0 && held != NULL) {
        s.mag_ut = *held;
    } else {
        s.mag_ut = om_v3((om_real)(m[0] + sc->mag_noise_ut * (double)om_rng_normal(rng)),
                         (om_real)(m[1] + sc->mag_noise_ut * (double)om_rng_normal(rng)),
                         (om_real)(m[2] + sc->mag_noise_ut * (double)om_rng_normal(rng)));
        if (held != NULL) {
            *held = s.mag_ut;
        }
    }
    return s;
}

static double err2(om_vec3 m, const double truth[3])
{
    double dx = (double)m.x - truth[0], dy = (double)m.y - truth[1], dz = (double)m.z - truth[2];
    return dx * dx + dy * dy + dz * dz;
}

/* run a scene for `seconds`; returns the estimate; *rms_in / *rms_out: RMS error of the raw
 * and the compensated readings against the truth over the last half */
static double run(om_maglag *l, const scene *sc, double seconds, uint64_t seed, double *rms_in, double *rms_out)
{
    om_rng rng;
    om_vec3 held = om_v3(OM_R(0.0), OM_R(0.0), OM_R(0.0));
    int k, n = (int)(seconds * RATE_HZ), cnt = 0;
    double e_in = 0.0, e_out = 0.0;
    om_rng_seed(&rng, seed);
    for (k = 0; k < n; k++) {
        double truth[3];
        om_imu_sample s = make(sc, k, &rng, truth, &held);
        om_vec3 raw = s.mag_ut;
        OM_CHECK(om_maglag_update(l, &s) == OM_OK);
        if (k >= n / 2) {
            e_in += err2(raw, truth);
            e_out += err2(s.mag_ut, truth);
            cnt++;
        }
    }
    if (rms_in != NULL) {
        *rms_in = sqrt(e_in / cnt);
    }
    if (rms_out != NULL) {
        *rms_out = sqrt(e_out / cnt);
    }
    return (double)om_maglag_get(l);
}

/* RMS error beyond white noise of std sigma per axis */
static double excess(double rms, double sigma)
{
    double x = rms * rms - 3.0 * sigma * sigma;
    return x > 0.0 ? sqrt(x) : 0.0;
}

static om_maglag fresh(void)
{
    om_maglag l;
    om_maglag_config c = OM_MAGLAG_CONFIG_DEFAULT;
    OM_CHECK(om_maglag_init(&l, &c) == OM_OK);
    return l;
}

static void test_maglag_config_checks(void)
{
    om_maglag l;
    om_maglag_config c = OM_MAGLAG_CONFIG_DEFAULT, b;
    om_imu_sample s = {0};
    OM_CHECK(om_maglag_init(NULL, &c) == OM_E_ARG);
    OM_CHECK(om_maglag_init(&l, NULL) == OM_E_ARG);
    b = c; b.memory_s = OM_R(0.0);
    OM_CHECK(om_maglag_init(&l, &b) == OM_E_ARG);
    b = c; b.max_lag_s = (om_real)NAN;
    OM_CHECK(om_maglag_init(&l, &b) == OM_E_ARG);
    b = c; b.prior_std_s = (om_real)INFINITY;
    OM_CHECK(om_maglag_init(&l, &b) == OM_E_ARG);
    b = c; b.learn = 2;
    OM_CHECK(om_maglag_init(&l, &b) == OM_E_ARG);
    b = c; b.lag_s = OM_R(0.06); /* beyond max_lag_s */
    OM_CHECK(om_maglag_init(&l, &b) == OM_E_ARG);
    OM_CHECK(om_maglag_init(&l, &c) == OM_OK);
    OM_CHECK(om_maglag_update(NULL, &s) == OM_E_ARG);
    OM_CHECK(om_maglag_update(&l, NULL) == OM_E_ARG);
    OM_CHECK(om_maglag_get(NULL) == OM_R(0.0));
    OM_CHECK(om_maglag_get_stats(NULL).pairs == 0u);
}

/* the estimate finds the latency (either sign), and the compensation removes most of the
 * reading error it caused: the known-answer test of eqs. (1)-(3) */
static void test_maglag_estimates_and_compensates_known_latency(void)
{
    static const double lags[] = {0.008, 0.015, -0.004};
    size_t i;
    for (i = 0; i < sizeof lags / sizeof lags[0]; i++) {
        scene sc = {lags[i], A_RAD_S, 0.3, 0.003, 1};
        om_maglag l = fresh();
        double in, out, est = run(&l, &sc, 90.0, 7u + i, &in, &out);
        printf("  lag %+.1f ms: estimate %+.2f ms, reading error %.3f -> %.3f uT\n", 1e3 * lags[i], 1e3 * est, in, out);
        OM_CHECK_NEAR(est, lags[i], 0.001);
        /* the error beyond the readings' own noise (0.3 uT per axis): mostly gone */
        OM_CHECK_LE(excess(out, 0.3), 0.25 * excess(in, 0.3));
        OM_CHECK(om_maglag_get_stats(&l).pairs > 10000u);
    }
}

/* no latency: the estimate stays at zero and the compensation adds (almost) nothing */
static void test_maglag_no_latency_leaves_readings_alone(void)
{
    scene sc = {0.0, A_RAD_S, 0.3, 0.003, 1};
    om_maglag l = fresh();
    double in, out, est = run(&l, &sc, 90.0, 3u, &in, &out);
    printf("  no lag: estimate %+.3f ms, reading error %.3f -> %.3f uT\n", 1e3 * est, in, out);
    OM_CHECK_NEAR(est, 0.0, 0.0005);
    OM_CHECK_LE(out, 1.05 * in);
}

/* at rest only gyro noise reaches z: the prior holds the estimate within a few ms (without
 * it the ratio of two noise averages wanders to the bounds), and a few ms at rest rotate a
 * reading by w tau = 0.005 rad/s x 3 ms, nothing */
static void test_maglag_rest_keeps_the_prior(void)
{
    scene sc = {0.0, 0.0, 0.5, 0.005, 1};
    om_maglag_config c = OM_MAGLAG_CONFIG_DEFAULT;
    om_maglag l;
    c.lag_s = OM_R(0.006);
    OM_CHECK(om_maglag_init(&l, &c) == OM_OK);
    OM_CHECK_NEAR(run(&l, &sc, 120.0, 5u, NULL, NULL), 0.006, 0.003);
    c.lag_s = OM_R(0.0);
    OM_CHECK(om_maglag_init(&l, &c) == OM_OK);
    OM_CHECK_NEAR(run(&l, &sc, 120.0, 6u, NULL, NULL), 0.0, 0.003);
}

/* a driver that repeats its last value (magnetometer at half the rate, held): the repeats
 * are counted, not paired, and the latency of the new readings is still found */
static void test_maglag_held_readings_are_not_new(void)
{
    scene sc = {0.008, A_RAD_S, 0.3, 0.003, 2};
    om_maglag l = fresh();
    om_maglag_stats st;
    double est = run(&l, &sc, 90.0, 9u, NULL, NULL);
    st = om_maglag_get_stats(&l);
    printf("  held every 2nd: estimate %+.2f ms, %u pairs, %u held\n", 1e3 * est, (unsigned)st.pairs, (unsigned)st.held);
    OM_CHECK(st.held == 9000u); /* 90 s at 200 Hz, every second sample a repeat */
    OM_CHECK(st.pairs == 8999u);
    OM_CHECK_NEAR(est, 0.008, 0.001);
}

/* a latency beyond the physical bound is clamped to it */
static void test_maglag_estimate_is_bounded(void)
{
    scene sc = {0.09, A_RAD_S, 0.3, 0.003, 1};
    om_maglag l = fresh();
    double est = run(&l, &sc, 60.0, 11u, NULL, NULL);
    OM_CHECK(est <= 0.05 + 1e-9 && est > 0.04);
}

/* learn = 0: the configured latency, exactly eq. (1) */
static void test_maglag_fixed_latency_is_eq1(void)
{
    om_maglag_config c = OM_MAGLAG_CONFIG_DEFAULT;
    om_maglag l;
    om_imu_sample s = {0};
    om_vec3 m = om_v3(OM_R(20.0), OM_R(-3.0), OM_R(40.0)), w = om_v3(OM_R(1.0), OM_R(-2.0), OM_R(3.0)), x;
    c.learn = 0;
    c.lag_s = OM_R(0.01);
    OM_CHECK(om_maglag_init(&l, &c) == OM_OK);
    s.has = OM_HAS_GYRO | OM_HAS_MAG;
    s.gyro_rad_s = w;
    s.mag_ut = m;
    OM_CHECK(om_maglag_update(&l, &s) == OM_OK);
    x = om_v3_add(m, om_v3_scale(om_v3_cross(m, w), OM_R(0.01)));
    OM_CHECK_NEAR(s.mag_ut.x, x.x, 1e-5);
    OM_CHECK_NEAR(s.mag_ut.y, x.y, 1e-5);
    OM_CHECK_NEAR(s.mag_ut.z, x.z, 1e-5);
    OM_CHECK(om_maglag_get(&l) == OM_R(0.01));
}

/* NaN / Inf / zero / absurd readings and bad time steps: the reading is passed on as it is
 * (the filter refuses it), nothing is learned from it, the state stays finite, and the
 * estimate still converges afterwards */
static void test_maglag_bad_input_is_passed_on_untouched_and_learning_recovers(void)
{
    scene sc = {0.008, A_RAD_S, 0.3, 0.003, 1};
    om_maglag l = fresh();
    om_rng rng;
    int k;
    const om_real bad[] = {(om_real)NAN, (om_real)INFINITY, (om_real)-INFINITY, OM_R(0.0), OM_R(1e30)};
    om_rng_seed(&rng, 13u);
    for (k = 0; k < (int)(90.0 * RATE_HZ); k++) {
        double truth[3];
        om_imu_sample s = make(&sc, k, &rng, truth, NULL);
        int kind = k % 97;
        if (kind == 5) {
            s.mag_ut.y = bad[(k / 97) % 5];
            if (s.mag_ut.y == OM_R(0.0)) {
                s.mag_ut = om_v3(OM_R(0.0), OM_R(0.0), OM_R(0.0));
            }
        } else if (kind == 11) {
            s.gyro_rad_s.z = bad[(k / 97) % 3];
        } else if (kind == 17) {
            s.t_us -= 5000u; /* backwards */
        } else if (kind == 23) {
            s.has = OM_HAS_GYRO; /* no magnetometer reading in this row */
        }
        {
            om_imu_sample before = s;
            OM_CHECK(om_maglag_update(&l, &s) == OM_OK);
            if (kind == 5 || kind == 23) {
                /* bit for bit unchanged */
                OM_CHECK(memcmp(&before.mag_ut, &s.mag_ut, sizeof s.mag_ut) == 0);
            }
        }
        OM_CHECK(om_isfinite(om_maglag_get(&l)) && om_isfinite(l.sez) && om_isfinite(l.szz) && om_isfinite(l.see));
        OM_CHECK(om_v3_isfinite(l.theta) && om_v3_isfinite(l.w) && om_v3_isfinite(l.prev_mag));
    }
    OM_CHECK(om_maglag_get_stats(&l).skipped > 100u);
    printf("  with bad input: estimate %+.2f ms, %u skipped\n", 1e3 * (double)om_maglag_get(&l),
           (unsigned)om_maglag_get_stats(&l).skipped);
    OM_CHECK_NEAR(om_maglag_get(&l), 0.008, 0.001);
}

static void test_maglag_reset_returns_to_the_prior(void)
{
    scene sc = {0.012, A_RAD_S, 0.3, 0.003, 1};
    om_maglag l = fresh();
    OM_CHECK(run(&l, &sc, 30.0, 17u, NULL, NULL) > 0.008);
    om_maglag_reset(&l);
    OM_CHECK(om_maglag_get(&l) == OM_R(0.0));
    OM_CHECK(om_maglag_get_stats(&l).pairs == 0u);
}

int main(void)
{
    OM_RUN(test_maglag_config_checks);
    OM_RUN(test_maglag_estimates_and_compensates_known_latency);
    OM_RUN(test_maglag_no_latency_leaves_readings_alone);
    OM_RUN(test_maglag_rest_keeps_the_prior);
    OM_RUN(test_maglag_held_readings_are_not_new);
    OM_RUN(test_maglag_estimate_is_bounded);
    OM_RUN(test_maglag_fixed_latency_is_eq1);
    OM_RUN(test_maglag_bad_input_is_passed_on_untouched_and_learning_recovers);
    OM_RUN(test_maglag_reset_returns_to_the_prior);
    OM_TEST_END("test_maglag");
}
