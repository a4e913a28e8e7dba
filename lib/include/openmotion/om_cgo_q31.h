/**
 * @file om_cgo_q31.h
 * @brief Fixed-point twin of the CGO (om_cgo.h): the same explicit complementary filter
 *        with gyro bias, gates, rest detection and heading-only magnetometer, in integer
 *        arithmetic only (no floating point, no libc, no libm) for cores without an FPU.
 *
 * It follows lib/src/om_cgo.c step by step (same equations, same gates, same mode logic;
 * test_cgo_q31 and test/scenario/test_cgo_q_broad.cpp hold the two within 0.1 deg mean);
 * read that file for the algorithm. Only the number formats differ:
 *
 * | quantity              | format                 | range                          |
 * |-----------------------|------------------------|--------------------------------|
 * | attitude q            | Q30 (om_quat_q30)      | unit                           |
 * | gyro input, rates     | Q24 rad/s (int32)      | +-128 rad/s                    |
 * | gyro bias (state)     | Q31 rad/s              | +-1 rad/s (bias_max <= 1)      |
 * | acc input, g, gates   | Q16 m/s^2              | +-32768 m/s^2                  |
 * | mag input, reference  | Q16 uT (any unit)      | |m| < 16384 units              |
 * | gains kp, ki, k_acc.. | Q24                    | < 128                          |
 * | kp_boost              | Q16                    | >= 1                           |
 * | mag_gate              | Q30 (relative)         | < 2                            |
 * | times                 | uint32 microseconds    | max_dt <= 1 s                  |
 * | 1/time constants      | "rates": Q40 per us    | OM_CGO_Q31_RATE(tau_s)         |
 *
 * Input: om_imu_sample_q31 (om_fix.h), what om_calib_q31_apply() produces from int16
 * sensor counts. Output: om_cgo_q31_get_quat() in Q30, cfg->frame.
 *
 * Differences from the float filter, all below its float32 rounding noise: the propagation
 * uses the exponential map to 8th order (float: 4th); the "field nearly vertical" test of
 * the magnetometer uses |m_h|^2 > |m|^2 / 2^20 (float: 1e-6 |m|^2); a time step whose
 * rotation exceeds 2 rad per axis saturates (float integrates it exactly).
 *
 * Memory: like om_cgo, the state keeps a pointer to the caller's configuration, which must
 * outlive the filter. State: 60 bytes on 32-bit targets.
 */
#ifndef OM_CGO_Q31_H
#define OM_CGO_Q31_H

#include "om_types.h"
#include "om_fix.h"

#ifdef __cplusplus
extern "C" {
#endif

/** Rate constant of a time constant tau (seconds, a compile-time literal): 2^40 / (tau 1e6),
 *  so that dt_us * rate / 2^10 is dt / tau in Q30. */
#define OM_CGO_Q31_RATE(tau_s) ((int32_t)(1099511627776.0 / ((tau_s) * 1e6) + 0.5))

/** Parameters, fixed-point. Meaning and defaults as om_cgo_config (same names). */
typedef struct om_cgo_q31_config {
    om_frame frame;            /**< earth frame of get_quat/set_quat. Default NED */
    int use_mag;               /**< 1: 9D, 0: 6D. Default 1 */
    int32_t kp_q24;            /**< k_P, rad/s, Q24. Default 0.4 */
    int32_t ki_q24;            /**< k_I, rad/s^2, Q24. Default 0.004 */
    int32_t k_acc_q24;         /**< k_1, Q24. Default 1 */
    int32_t k_mag_q24;         /**< k_2, Q24. Default 1 */
    int32_t kp_boost_q16;      /**< gain factor while converging, Q16, >= 1. Default 10 */
    int32_t gravity_q16;       /**< |g|, m/s^2, Q16. Default 9.80665 */
    int32_t acc_gate_q16;      /**< max implied linear acceleration, m/s^2, Q16. Default 1 */
    uint32_t acc_recover_us;   /**< see om_cgo_config.acc_recover_s, us. Default 5 s */
    int32_t mag_gate_q30;      /**< relative field gate, Q30. Default 0.15 */
    int32_t mag_rate;          /**< OM_CGO_Q31_RATE(mag_tau_s). Default tau 30 s */
    int32_t rest_gyro_q24;     /**< rest: |gyro - bias| below this, rad/s, Q24. Default 0.03 */
    int32_t rest_acc_q16;      /**< rest: ||a| - g| below this, m/s^2, Q16. Default 0.3 */
    uint32_t rest_min_us;      /**< rest declared after this long, us. Default 1 s */
    int32_t rest_rate;         /**< OM_CGO_Q31_RATE(rest_tau_s). Default tau 2 s */
    int32_t bias_max_q31;      /**< bias clamp per axis, rad/s, Q31 (<= 1). Default 0.2 */
    uint32_t max_dt_us;        /**< larger time steps are rejected, us (<= 1e6). Default 0.5 s */
} om_cgo_q31_config;

/** Default configuration: OM_CGO_CONFIG_DEFAULT's values in fixed point. */
#define OM_CGO_Q31_CONFIG_DEFAULT                                                          \
    {                                                                                      \
        OM_FRAME_NED, 1, OM_FIX_CONST(0.4, 24), OM_FIX_CONST(0.004, 24),                   \
        OM_FIX_CONST(1.0, 24), OM_FIX_CONST(1.0, 24), OM_FIX_CONST(10.0, 16),              \
        OM_FIX_CONST(9.80665, 16), OM_FIX_CONST(1.0, 16), 5000000u,                        \
        OM_FIX_CONST(0.15, 30), OM_CGO_Q31_RATE(30.0), OM_FIX_CONST(0.03, 24),             \
        OM_FIX_CONST(0.3, 16), 1000000u, OM_CGO_Q31_RATE(2.0), OM_FIX_CONST(0.2, 31),      \
        500000u                                                                            \
    }

/* om_cgo_q31_get_flags() bits: the same values as om_cgo.h's OM_CGO_* */
#define OM_CGO_Q31_INPUT_REJECTED 0x01u
#define OM_CGO_Q31_ACC_BAD        0x02u
#define OM_CGO_Q31_ACC_GATED      0x04u
#define OM_CGO_Q31_MAG_BAD        0x08u
#define OM_CGO_Q31_MAG_GATED      0x10u
#define OM_CGO_Q31_REST           0x20u
#define OM_CGO_Q31_CONVERGING     0x40u
#define OM_CGO_Q31_INITIALISED    0x80u

/** Rejection counters (saturate at 65535). */
typedef struct om_cgo_q31_stats {
    uint16_t input_rejected;
    uint16_t acc_rejected;
    uint16_t mag_rejected;
} om_cgo_q31_stats;

/** Filter state: caller-owned, members private. 60 bytes on a 32-bit MCU. */
typedef struct om_cgo_q31 {
    const om_cgo_q31_config *cfg;
    om_quat_q30 q;             /* sensor-to-NED, Q30 */
    int32_t bias[3];           /* rad/s, Q31 */
    uint32_t t_prev_us;
    int32_t mag_ref_h;         /* Q16 */
    int32_t mag_ref_v;         /* Q16 */
    uint32_t acc_rej_us;
    uint32_t rest_us;
    om_cgo_q31_stats stats;
    uint8_t mode;
    uint8_t flags;
} om_cgo_q31;

/** @brief Validate cfg, make f uninitialised. @return OM_OK, OM_E_ARG (NULL, bad value). */
om_status om_cgo_q31_init(om_cgo_q31 *f, const om_cgo_q31_config *cfg) OM_WARN_UNUSED;
/** @brief Back to uninitialised, keeping the config. */
void om_cgo_q31_reset(om_cgo_q31 *f);
/** @brief Caller-given attitude (Q30, cfg->frame; normalised here).
 *  @return OM_OK, OM_E_ARG (NULL or zero quaternion). */
om_status om_cgo_q31_set_quat(om_cgo_q31 *f, const om_quat_q30 *q) OM_WARN_UNUSED;
/**
 * @brief One sample (see om_cgo_update for the rules).
 * @return OM_OK, OM_PARTIAL (acc/mag reading rejected), OM_E_INPUT (sample refused: gyro
 *         beyond +-128 rad/s is impossible in Q24, so only a bad dt refuses it),
 *         OM_E_ARG (NULL), OM_E_NODATA (not initialised yet).
 */
om_status om_cgo_q31_update(om_cgo_q31 *f, const om_imu_sample_q31 *s) OM_WARN_UNUSED;
/** @brief Attitude, sensor-to-earth in cfg->frame, Q30 (identity before init). */
void om_cgo_q31_get_quat(const om_cgo_q31 *f, om_quat_q30 *q);
/** @brief Gyro bias estimate, rad/s, Q31. */
void om_cgo_q31_get_bias(const om_cgo_q31 *f, int32_t bias_q31[3]);
/** @brief OM_CGO_Q31_* bits of the last update. */
uint32_t om_cgo_q31_get_flags(const om_cgo_q31 *f);
/** @brief Rejection counters since init/reset. */
om_cgo_q31_stats om_cgo_q31_get_stats(const om_cgo_q31 *f);
/** @brief 1 once initialised. */
int om_cgo_q31_is_initialised(const om_cgo_q31 *f);

#ifdef __cplusplus
}
#endif
#endif /* OM_CGO_Q31_H */
