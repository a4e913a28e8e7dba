/* test_rest.c - om_rest: rest detection with hysteresis and gyro-bias learning at rest. */
#include "openmotion/om_rest.h"
#include "openmotion/om_math.h"
#include "om_test.h"

static unsigned long long s_lcg = 1;
static double nrand(void) { return om_test_gauss(&s_lcg); }

static const double BIAS[3] = { 0.012, -0.02, 0.007 };
#define SG 0.003  /* gyro noise per sample, rad/s (consumer MEMS at 100 Hz) */
#define SA 0.02   /* acc noise per sample, m/s^2 */

/* k-th sample at 100 Hz; rate w (rad/s about z) added to the bias, acc rotating with it */
static om_imu_sample sample(long k, double w)
{
    om_imu_sample s;
    double ang = w * (double)k * 0.01;
    s.t_us = (uint32_t)(k * 10000);
    s.has = OM_HAS_GYRO | OM_HAS_ACC;
    s.gyro_rad_s = om_v3((om_real)(BIAS[0] + SG * nrand()), (om_real)(BIAS[1] + SG * nrand()),
                         (om_real)(BIAS[2] + w + SG * nrand()));
    s.acc_m_s2 = om_v3((om_real)(3.0 * cos(ang) + SA * nrand()), (om_real)(3.0 * sin(ang) + SA * nrand()),
                       (om_real)(9.33 + SA * nrand()));
    return s;
}

static void test_rest_detects_rest_and_learns_bias(void)
{
    om_rest r;
    long k;
    om_vec3 b;
    OM_CHECK(om_rest_init(&r, NULL) == OM_OK);
    for (k = 0; k < 1000; k++) {
        om_imu_sample s = sample(k, 0.0);
        OM_CHECK(om_rest_update(&r, &s) == OM_OK);
    }
    OM_CHECK(om_rest_is_rest(&r) == 1);
    OM_CHECK(om_rest_bias_valid(&r) == 1);
    b = om_rest_get_bias(&r);
    /* ~9 s learned, 900 samples: std SG / 30 = 1e-4 per axis; 5 sigma */
    OM_CHECK_NEAR(b.x, BIAS[0], 5 * SG / 30);
    OM_CHECK_NEAR(b.y, BIAS[1], 5 * SG / 30);
    OM_CHECK_NEAR(b.z, BIAS[2], 5 * SG / 30);
    OM_CHECK_LE(om_rest_get_bias_std(&r), 2 * SG / 30);
}

static void test_rest_not_entered_while_rotating(void)
{
    om_rest r;
    long k;
    int ever = 0;
    OM_CHECK(om_rest_init(&r, NULL) == OM_OK);
    /* slow steady rotation 0.15 rad/s: low variance, but the rate gate (0.1) refuses it */
    for (k = 0; k < 1000; k++) {
        om_imu_sample s = sample(k, 0.15);
        OM_CHECK(om_rest_update(&r, &s) == OM_OK);
        ever |= om_rest_is_rest(&r);
    }
    OM_CHECK(ever == 0);
    OM_CHECK(om_rest_bias_valid(&r) == 0);
}

static void test_rest_leaves_rest_on_motion_and_keeps_bias(void)
{
    om_rest r;
    long k;
    uint32_t entries;
    om_vec3 b0, b1;
    OM_CHECK(om_rest_init(&r, NULL) == OM_OK);
    for (k = 0; k < 600; k++) {
        om_imu_sample s = sample(k, 0.0);
        OM_CHECK(om_rest_update(&r, &s) == OM_OK);
    }
    b0 = om_rest_get_bias(&r);
    for (; k < 700; k++) {
        om_imu_sample s = sample(k, 2.0);
        OM_CHECK(om_rest_update(&r, &s) == OM_OK);
    }
    OM_CHECK(om_rest_is_rest(&r) == 0);
    b1 = om_rest_get_bias(&r);
    /* the motion onset must not leak into the bias: at most a few samples of 2 rad/s are
     * absorbed before the exit, each weighted by the Kalman gain ~1/500 -> < 1e-3 */
    OM_CHECK_NEAR(b1.z, b0.z, 1e-3);
    om_rest_get_counts(&r, &entries, NULL, NULL);
    OM_CHECK(entries == 1);
}

static void test_rest_hysteresis_prevents_chatter(void)
{
    /* gyro noise right at the threshold: std ~ 0.02 rad/s (norm), 0.0115 per axis */
    om_rest_config c = OM_REST_CONFIG_DEFAULT;
    om_rest r;
    long k;
    uint32_t entries;
    c.gyro_std_rad_s = OM_R(0.0205);
    OM_CHECK(om_rest_init(&r, &c) == OM_OK);
    for (k = 0; k < 3000; k++) {
        om_imu_sample s = sample(k, 0.0);
        s.gyro_rad_s.x += (om_real)(0.0115 * nrand());
        s.gyro_rad_s.y += (om_real)(0.0115 * nrand());
        s.gyro_rad_s.z += (om_real)(0.0115 * nrand());
        OM_CHECK(om_rest_update(&r, &s) == OM_OK);
    }
    om_rest_get_counts(&r, &entries, NULL, NULL);
    OM_CHECK_LE(entries, 3);
}

static void test_rest_rejects_nan_and_bad_dt(void)
{
    om_rest r;
    om_imu_sample s;
    long k;
    OM_CHECK(om_rest_init(&r, NULL) == OM_OK);
    for (k = 0; k < 300; k++) {
        s = sample(k, 0.0);
        OM_CHECK(om_rest_update(&r, &s) == OM_OK);
    }
    s = sample(k, 0.0);
    s.gyro_rad_s.y = (om_real)NAN;
    OM_CHECK(om_rest_update(&r, &s) == OM_E_INPUT);
    OM_CHECK(om_v3_isfinite(om_rest_get_bias(&r)));
    OM_CHECK(om_rest_is_rest(&r) == 1);
    s = sample(k - 5, 0.0); /* time going backwards */
    OM_CHECK(om_rest_update(&r, &s) == OM_E_INPUT);
    OM_CHECK(om_rest_is_rest(&r) == 0);
    OM_CHECK(om_rest_update(NULL, &s) == OM_E_ARG);
}

static void test_rest_config_validated_and_seed_and_correct(void)
{
    om_rest_config c = OM_REST_CONFIG_DEFAULT;
    om_rest r;
    om_imu_sample s;
    c.exit_factor = OM_R(0.5);
    OM_CHECK(om_rest_init(&r, &c) == OM_E_ARG);
    c = (om_rest_config)OM_REST_CONFIG_DEFAULT;
    c.window_s = (om_real)NAN;
    OM_CHECK(om_rest_init(&r, &c) == OM_E_ARG);
    OM_CHECK(om_rest_init(&r, NULL) == OM_OK);
    OM_CHECK(om_rest_set_bias(&r, om_v3(OM_R(0.01), OM_R(0.02), OM_R(0.03)), OM_R(0.001)) == OM_OK);
    OM_CHECK(om_rest_bias_valid(&r) == 1);
    s = sample(0, 0.0);
    s.gyro_rad_s = om_v3(OM_R(0.01), OM_R(0.02), OM_R(0.03));
    OM_CHECK(om_rest_correct(&r, &s) == OM_OK);
    OM_CHECK_NEAR(om_v3_norm(s.gyro_rad_s), 0.0, 1e-7);
}

int main(void)
{
    OM_RUN(test_rest_detects_rest_and_learns_bias);
    OM_RUN(test_rest_not_entered_while_rotating);
    OM_RUN(test_rest_leaves_rest_on_motion_and_keeps_bias);
    OM_RUN(test_rest_hysteresis_prevents_chatter);
    OM_RUN(test_rest_rejects_nan_and_bad_dt);
    OM_RUN(test_rest_config_validated_and_seed_and_correct);
    OM_TEST_END("test_rest");
}
