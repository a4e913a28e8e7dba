/* om_calib_q31.c - fixed-point sensor correction K (raw - b) on int16 counts; numerics in
 * om_calib_q31.h. No floating point, no libc. */
#include "openmotion/om_calib_q31.h"

om_status om_calib_q31_sensor_validate(const om_calib_q31_sensor *c)
{
    int i;
    if (c == NULL) return OM_E_ARG;
    if (c->k_shift > 40u) return OM_E_RANGE;
    for (i = 0; i < 3; i++) {
        if (c->b_q8[i] > OM_CALIB_Q31_BIAS_MAX || c->b_q8[i] < -OM_CALIB_Q31_BIAS_MAX) return OM_E_RANGE;
    }
    return OM_OK;
}

void om_calib_q31_sensor_apply(const om_calib_q31_sensor *c, const int16_t raw[3], int32_t out[3])
{
    int32_t d[3];
    unsigned sh = (unsigned)c->k_shift + 8u;
    int i;
    for (i = 0; i < 3; i++) {
        /* raw * 2^8 by multiplication (no left shift of a negative value) */
        int32_t b = c->b_q8[i];
        if (b > OM_CALIB_Q31_BIAS_MAX) b = OM_CALIB_Q31_BIAS_MAX;
        if (b < -OM_CALIB_Q31_BIAS_MAX) b = -OM_CALIB_Q31_BIAS_MAX;
        d[i] = (int32_t)raw[i] * 256 - b;
    }
    for (i = 0; i < 3; i++) {
        int64_t acc = (int64_t)c->k[i][0] * d[0] + (int64_t)c->k[i][1] * d[1] + (int64_t)c->k[i][2] * d[2];
        out[i] = om_sat32((acc + (1LL << (sh - 1u))) >> sh);
    }
}

static void apply_or_zero(const om_calib_q31_sensor *c, int on, const int16_t raw[3], int32_t out[3])
{
    if (on) {
        om_calib_q31_sensor_apply(c, raw, out);
    } else {
        out[0] = out[1] = out[2] = 0;
    }
}

om_status om_calib_q31_apply(const om_calib_q31 *c, const om_imu_raw *raw, om_imu_sample_q31 *out)
{
    if (c == NULL || raw == NULL || out == NULL) return OM_E_ARG;
    out->t_us = raw->t_us;
    out->has = raw->has;
    apply_or_zero(&c->gyro, (raw->has & OM_HAS_GYRO) != 0u, raw->gyro, out->gyro_q24);
    apply_or_zero(&c->acc, (raw->has & OM_HAS_ACC) != 0u, raw->acc, out->acc_q16);
    apply_or_zero(&c->mag, (raw->has & OM_HAS_MAG) != 0u, raw->mag, out->mag_q16);
    return OM_OK;
}
