/* test_calib_q31.c - om_calib_q31: int16 counts -> calibrated fixed-point readings, against
 * the float om_calib's K (raw - b) evaluated in double. Host and bare metal. */
#include <stdint.h>
#include "om_test.h"
#include "openmotion/om_calib_q31.h"

static uint64_t lcg_s = 0x0123456789ABCDEFULL;
static int16_t rnd16(void)
{
    lcg_s = lcg_s * 6364136223846793005ULL + 1442695040888963407ULL;
    return (int16_t)(uint16_t)(lcg_s >> 48);
}

/* a realistic accelerometer correction: +-16 g counts, small cross-axis terms, 1 % scale
 * errors, bias of a few hundred counts (in m/s^2: b is in SI units, as om_calib stores it) */
static const om_real K[3][3] = {{OM_R(1.012), OM_R(0.004), OM_R(-0.003)},
                                {OM_R(0.002), OM_R(0.991), OM_R(0.006)},
                                {OM_R(-0.005), OM_R(0.001), OM_R(1.007)}};
static const om_real B[3] = {OM_R(0.35), OM_R(-0.81), OM_R(1.2)};
#define LSB 4.78840332e-3 /* m/s^2 per count */

/* Output error budget, Q16: Kq rounding (relative 2^-30 after the shift search), bias
 * rounding to 1/256 count (1.9e-5 m/s^2 = 1.2 LSB of Q16 times |K| ~1), final rounding 0.5
 * LSB: < 3 LSB of Q16 (4.6e-5 m/s^2), checked over 20000 random readings incl. extremes. */
static void test_calib_q31_matches_float_correction_within_3_lsb(void)
{
    om_calib_q31_sensor c;
    unsigned n;
    double worst = 0;
    OM_CHECK(om_calib_q31_sensor_from_real(B, K, (om_real)LSB, OM_CALIB_Q31_ACC_FRAC, &c) == OM_OK);
    OM_CHECK(om_calib_q31_sensor_validate(&c) == OM_OK);
    for (n = 0; n < 20000; n++) {
        int16_t raw[3];
        int32_t out[3];
        int i, j;
        for (i = 0; i < 3; i++) raw[i] = n < 8 ? (int16_t)((n >> i) & 1 ? 32767 : -32768) : rnd16();
        om_calib_q31_sensor_apply(&c, raw, out);
        for (i = 0; i < 3; i++) {
            double ref = 0;
            for (j = 0; j < 3; j++) ref += (double)K[i][j] * (raw[j] * LSB - (double)B[j]);
            ref *= 65536.0;
            if (fabs(out[i] - ref) > worst) worst = fabs(out[i] - ref);
        }
    }
    OM_CHECK_LE(worst, 3.0);
}

static void test_calib_q31_apply_converts_only_present_sensors(void)
{
    static const om_real I[3][3] = {{OM_R(1.0), OM_R(0.0), OM_R(0.0)}, {OM_R(0.0), OM_R(1.0), OM_R(0.0)}, {OM_R(0.0), OM_R(0.0), OM_R(1.0)}};
    static const om_real Z[3] = {OM_R(0.0), OM_R(0.0), OM_R(0.0)};
    om_calib_q31 c;
    om_imu_raw r = {1234u, OM_HAS_GYRO | OM_HAS_MAG, {100, -200, 300}, {1, 2, 3}, {-1000, 0, 1000}};
    om_imu_sample_q31 s;
    double gl = 0.061 * 3.14159265358979323846 / 180.0;
    OM_CHECK(om_calib_q31_sensor_from_real(Z, I, (om_real)gl, OM_CALIB_Q31_GYRO_FRAC, &c.gyro) == OM_OK);
    OM_CHECK(om_calib_q31_sensor_from_real(Z, I, (om_real)LSB, OM_CALIB_Q31_ACC_FRAC, &c.acc) == OM_OK);
    OM_CHECK(om_calib_q31_sensor_from_real(Z, I, OM_R(0.15), OM_CALIB_Q31_MAG_FRAC, &c.mag) == OM_OK);
    OM_CHECK(om_calib_q31_apply(&c, &r, &s) == OM_OK);
    OM_CHECK(s.t_us == 1234u && s.has == (OM_HAS_GYRO | OM_HAS_MAG));
    /* float32 lsb (rel. 6e-8) times 300 counts in Q24: < 2 LSB */
    OM_CHECK_NEAR(s.gyro_q24[2], 300 * gl * 16777216.0, 2.0);
    OM_CHECK(s.acc_q16[0] == 0 && s.acc_q16[1] == 0 && s.acc_q16[2] == 0);
    OM_CHECK_NEAR(s.mag_q16[0], -1000 * 0.15 * 65536.0, 2.0);
    OM_CHECK(om_calib_q31_apply(NULL, &r, &s) == OM_E_ARG);
}

static void test_calib_q31_refuses_out_of_range_tables(void)
{
    om_calib_q31_sensor c;
    static const om_real huge[3][3] = {{OM_R(1e9), OM_R(0.0), OM_R(0.0)}, {OM_R(0.0), OM_R(1.0), OM_R(0.0)}, {OM_R(0.0), OM_R(0.0), OM_R(1.0)}};
    static const om_real farb[3] = {OM_R(1e6), OM_R(0.0), OM_R(0.0)};
    OM_CHECK(om_calib_q31_sensor_from_real(B, huge, (om_real)LSB, 16, &c) == OM_E_RANGE);
    OM_CHECK(om_calib_q31_sensor_from_real(farb, K, (om_real)LSB, 16, &c) == OM_E_RANGE);
    OM_CHECK(om_calib_q31_sensor_from_real(B, K, OM_R(0.0), 16, &c) == OM_E_ARG);
    OM_CHECK(om_calib_q31_sensor_from_real(B, K, (om_real)LSB, 16, &c) == OM_OK);
    c.k_shift = 50;
    OM_CHECK(om_calib_q31_sensor_validate(&c) == OM_E_RANGE);
    c.k_shift = 10;
    c.b_q8[1] = (int32_t)OM_CALIB_Q31_BIAS_MAX + 1;
    OM_CHECK(om_calib_q31_sensor_validate(&c) == OM_E_RANGE);
}

/* saturation instead of wrap: a gain that maps full-scale counts beyond int32 */
static void test_calib_q31_saturates_instead_of_wrapping(void)
{
    om_calib_q31_sensor c;
    int16_t raw[3] = {32767, -32768, 0};
    int32_t out[3];
    int i, j;
    for (i = 0; i < 3; i++) {
        c.b_q8[i] = 0;
        for (j = 0; j < 3; j++) c.k[i][j] = i == j ? INT32_MAX : 0;
    }
    c.k_shift = 0;
    om_calib_q31_sensor_apply(&c, raw, out);
    OM_CHECK(out[0] == INT32_MAX && out[1] == INT32_MIN && out[2] == 0);
}

int main(void)
{
    OM_RUN(test_calib_q31_matches_float_correction_within_3_lsb);
    OM_RUN(test_calib_q31_apply_converts_only_present_sensors);
    OM_RUN(test_calib_q31_refuses_out_of_range_tables);
    OM_RUN(test_calib_q31_saturates_instead_of_wrapping);
    OM_TEST_END("test_calib_q31");
}
