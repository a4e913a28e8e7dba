/**
 * @file om_calib_q31.h
 * @brief Fixed-point twin of om_calib: int16 sensor counts in, calibrated fixed-point
 *        readings out (om_imu_sample_q31, the input of om_cgo_q31), corrected = K (raw - b)
 *        applied in integer arithmetic. No floating point, no libc.
 *
 * The per-sensor scale (units per count, e.g. 2000 dps / 32768 for a +-2000 dps gyro) is
 * folded into K: Kq = K * lsb * 2^out_frac * 2^k_shift, with the output formats of
 * om_imu_sample_q31 (gyro Q24 rad/s, acc Q16 m/s^2, mag Q16 uT). The bias is kept in
 * counts with 8 fraction bits. om_calib_q31_sensor_from_real() builds these numbers from
 * om_calib's K and b (in SI units, as `openmotion calibrate` writes them); it is inline
 * and uses om_real, so firmware calls it once at start-up or precomputes the table on the
 * host (it is never compiled into the fixed-point objects).
 *
 * Numerics of om_calib_q31_sensor_apply: d_j = raw_j 2^8 - b_j (int32, |d| < 2^25 since
 * |b| <= 2^24 is enforced at build time), out_i = sum_j Kq_ij d_j in a 64-bit accumulator
 * (|sum| < 3 * 2^31 * 2^25 < 2^58: no overflow), + 2^(s-1), arithmetic shift right
 * s = k_shift + 8 (round to nearest, ties up), saturated to int32.
 */
#ifndef OM_CALIB_Q31_H
#define OM_CALIB_Q31_H

#include "om_types.h"
#include "om_fix.h"

#ifdef __cplusplus
extern "C" {
#endif

/** Output fraction bits per sensor (the formats of om_imu_sample_q31). */
#define OM_CALIB_Q31_GYRO_FRAC 24
#define OM_CALIB_Q31_ACC_FRAC 16
#define OM_CALIB_Q31_MAG_FRAC 16
/** Largest accepted bias magnitude, counts * 2^8. */
#define OM_CALIB_Q31_BIAS_MAX (1L << 24)

/** One sensor: out = (Kq (raw 2^8 - b_q8)) / 2^(k_shift + 8). */
typedef struct om_calib_q31_sensor {
    int32_t b_q8[3];       /**< bias, counts, 8 fraction bits, |b| <= 2^24 */
    int32_t k[3][3];       /**< K * lsb * 2^out_frac * 2^k_shift, row-major */
    uint8_t k_shift;       /**< 0 .. 40 */
} om_calib_q31_sensor;

typedef struct om_calib_q31 {
    om_calib_q31_sensor gyro;
    om_calib_q31_sensor acc;
    om_calib_q31_sensor mag;
} om_calib_q31;

/** Raw sample: int16 counts as a sensor's registers give them. */
typedef struct om_imu_raw {
    uint32_t t_us;         /**< timestamp, us */
    uint8_t has;           /**< OM_HAS_* bits */
    int16_t gyro[3];
    int16_t acc[3];
    int16_t mag[3];
} om_imu_raw;

/** @brief Check a sensor's numbers (shift range, bias bound). @return OM_OK, OM_E_ARG, OM_E_RANGE. */
om_status om_calib_q31_sensor_validate(const om_calib_q31_sensor *c) OM_WARN_UNUSED;

/** @brief Apply one sensor's correction (see the file comment for the numerics). */
void om_calib_q31_sensor_apply(const om_calib_q31_sensor *c, const int16_t raw[3], int32_t out[3]);

/** @brief Convert a raw sample into a fixed-point sample: each sensor whose OM_HAS_* bit is
 *  set is corrected, the others are zeroed. @return OM_OK, OM_E_ARG (NULL). */
om_status om_calib_q31_apply(const om_calib_q31 *c, const om_imu_raw *raw, om_imu_sample_q31 *out) OM_WARN_UNUSED;

/**
 * @brief Build a sensor's fixed-point correction from om_calib's b (SI units) and K, the
 *        sensor's count size lsb (SI units per count) and the output fraction bits.
 *        Inline, floating point: start-up or host use only.
 * @return OM_OK, OM_E_ARG (NULL, lsb <= 0), OM_E_RANGE (bias or K out of range).
 */
static inline om_status om_calib_q31_sensor_from_real(const om_real b[3], const om_real K[3][3], om_real lsb,
                                                      int out_frac, om_calib_q31_sensor *out)
{
    om_real kmax = OM_R(0.0), scale = OM_R(1.0), sh = OM_R(1.0);
    int i, j, n = 0;
    if (b == NULL || K == NULL || out == NULL || !(lsb > OM_R(0.0)) || out_frac < 0 || out_frac > 30) return OM_E_ARG;
    for (i = 0; i < out_frac; i++) scale *= OM_R(2.0);
    for (i = 0; i < 3; i++)
        for (j = 0; j < 3; j++) {
            om_real v = K[i][j] * lsb * scale;
            if (!(v == v)) return OM_E_RANGE;
            if (v < OM_R(0.0)) v = -v;
            if (v > kmax) kmax = v;
        }
    if (!(kmax > OM_R(0.0)) || !(kmax < OM_R(1073741824.0))) return OM_E_RANGE;
    while (n < 40 && kmax * sh * OM_R(2.0) < OM_R(1073741824.0)) { sh *= OM_R(2.0); n++; }
    for (i = 0; i < 3; i++) {
        om_real bq = b[i] / lsb * OM_R(256.0);
        if (!(bq == bq) || bq > OM_R(16777216.0) || bq < OM_R(-16777216.0)) return OM_E_RANGE;
        out->b_q8[i] = (int32_t)(bq + (bq >= OM_R(0.0) ? OM_R(0.5) : OM_R(-0.5)));
        for (j = 0; j < 3; j++) {
            om_real v = K[i][j] * lsb * scale * sh;
            out->k[i][j] = (int32_t)(v + (v >= OM_R(0.0) ? OM_R(0.5) : OM_R(-0.5)));
        }
    }
    out->k_shift = (uint8_t)n;
    return OM_OK;
}

#ifdef __cplusplus
}
#endif
#endif /* OM_CALIB_Q31_H */
