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
 * | acc input, g, gates   | Q16 m/s^2              | |a| < 8192 m/s^2 (clamped)     |
 * | low-passed force      | Q24 m/s^2              | +-128 m/s^2                    |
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
 * Differences from the float filter, all below its float32 rounding noise: the prediction
 * uses the exponential map to 8th order (float: 4th); the "field nearly vertical" test of
 * the magnetometer uses |m_h|^2 > |m|^2 / 2^20 (float: 1e-6 |m|^2); the convergence test's
 * chord 0.05^2 is 2621/2^20; a time step whose rotation exceeds 2 rad per axis saturates
 * (float integrates it exactly).
 *
 * Memory: like om_cgo, the state keeps a pointer to the caller's configuration, which must
 * outlive the filter. State: 64 bytes on 32-bit targets.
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

/** Parameters, fixed-point. Meaning and defaults as om_cgo_config (same names); each time
 *  constant comes with its rate constant, which must be OM_CGO_Q31_RATE(tau) (checked by
 *  init to within rounding: the update divides by nothing). */
typedef struct om_cgo_q31_config {
    om_frame frame;            /**< earth frame of get_quat/set_quat. Default NED */
    int use_mag;               /**< 1: 9D, 0: 6D. Default 1 */
    int32_t kp_q24;            /**< k_P, rad/s, Q24. Default 0.5 */
    int32_t ki_q24;            /**< k_I before any rest, rad/s^2, Q24. Default 0.05 */
    int32_t k_acc_q24;         /**< k_1, Q24. Default 1 */
    int32_t k_mag_q24;         /**< k_2, Q24. Default 0.1 */
    int32_t kp_boost_q16;      /**< gain factor while converging, Q16, >= 1. Default 10 */
    int32_t gravity_q16;       /**< |g|, m/s^2, Q16. Default 9.80665 */
    int32_t acc_gate_q16;      /**< readings with ||a| - g| above this are not used, m/s^2, Q16. Default 50 */
    uint32_t acc_tau_us;       /**< earth-frame low-pass of the specific force, us (0: raw). Default 1 s */
    int32_t acc_rate;          /**< OM_CGO_Q31_RATE(acc_tau) (unused when acc_tau_us is 0) */
    int32_t mag_gate_q30;      /**< relative field gate, Q30. Default 0.2 */
    uint32_t mag_tau_us;       /**< reference-field learning time constant, us. Default 30 s */
    int32_t mag_rate;          /**< OM_CGO_Q31_RATE(mag_tau) */
    int32_t rest_gyro_q24;     /**< rest: |gyro - bias| below this, rad/s, Q24. Default 0.03 */
    int32_t rest_acc_q16;      /**< rest: ||a| - g| below this, m/s^2, Q16. Default 0.3 */
    uint32_t rest_min_us;      /**< rest declared after this long, us. Default 1 s */
    uint32_t rest_tau_us;      /**< bias learning time constant at rest, us. Default 2 s */
    int32_t rest_rate;         /**< OM_CGO_Q31_RATE(rest_tau) */
    int32_t bias_max_q31;      /**< bias clamp per axis, rad/s, Q31 (< 1). Default 0.2 */
    uint32_t max_dt_us;        /**< larger time steps are rejected, us (<= 1e6). Default 0.5 s */
    int32_t ki_rest_q24;       /**< k_I once a rest has measured the bias, Q24. Default 0.001 */
    int32_t bias_gate_q16;     /**< the bias integrator learns only below this implied linear
                                    acceleration |a + g r3|, m/s^2, Q16. Default 1 */
} om_cgo_q31_config;

/** Default configuration: OM_CGO_CONFIG_DEFAULT's values in fixed point (test_cgo_q31
 *  checks that the two stay equal). */
#define OM_CGO_Q31_CONFIG_DEFAULT                                                          \
    {                                                                                      \
        OM_FRAME_NED, 1, OM_FIX_CONST(0.5, 24), OM_FIX_CONST(0.05, 24),                    \
        OM_FIX_CONST(1.0, 24), OM_FIX_CONST(0.1, 24), OM_FIX_CONST(10.0, 16),              \
        OM_FIX_CONST(9.80665, 16), OM_FIX_CONST(50.0, 16), 1000000u, OM_CGO_Q31_RATE(1.0), \
        OM_FIX_CONST(0.2, 30), 30000000u, OM_CGO_Q31_RATE(30.0), OM_FIX_CONST(0.03, 24),   \
        OM_FIX_CONST(0.3, 16), 1000000u, 2000000u, OM_CGO_Q31_RATE(2.0),                   \
        OM_FIX_CONST(0.2, 31), 500000u, OM_FIX_CONST(0.001, 24), OM_FIX_CONST(1.0, 16)     \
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

/** Filter state: caller-owned, members private. 64 bytes on a 32-bit MCU. */
typedef struct om_cgo_q31 {
    const om_cgo_q31_config *cfg;
    om_quat_q30 q;             /* sensor-to-NED, Q30 */
    int32_t bias[3];           /* rad/s, Q31 */
    uint32_t t_prev_us;
    int32_t mag_ref_h;         /* Q16 */
    int32_t mag_ref_v;         /* Q16 */
    uint32_t rest_us;
    int32_t acc_n, acc_e;      /* low-passed horizontal specific force, earth frame, m/s^2, Q24 */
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

#ifdef OM_CGO_H
/**
 * @brief The fixed-point configuration of a float om_cgo_config (include om_cgo.h first).
 *        Inline and floating point: for start-up code or the host, never compiled into the
 *        fixed-point objects. Rounds every value to nearest.
 * @return OM_OK, OM_E_ARG (NULL), OM_E_RANGE (a value outside its fixed-point range: gains
 *         0..127, kp_boost 1..32767, bias_max < 1, times 1 ms .. 4000 s, max_dt <= 1 s).
 */
static inline om_status om_cgo_q31_config_from_real(const om_cgo_config *r, om_cgo_q31_config *q)
{
    struct { om_real v, lo, hi; int frac; int32_t *out; } t[12];
    struct { om_real s; uint32_t *us; int32_t *rate; } u[5];
    int i, j;
    if (r == NULL || q == NULL) return OM_E_ARG;
    q->frame = r->frame;
    q->use_mag = r->use_mag;
#define OM_CQ_(k, val, l, h, f, o) t[k].v = (val); t[k].lo = (l); t[k].hi = (h); t[k].frac = (f); t[k].out = (o)
    OM_CQ_(0, r->kp_rad_s, OM_R(0.0), OM_R(127.0), 24, &q->kp_q24);
    OM_CQ_(1, r->ki_rad_s2, OM_R(0.0), OM_R(127.0), 24, &q->ki_q24);
    OM_CQ_(2, r->k_acc, OM_R(0.0), OM_R(127.0), 24, &q->k_acc_q24);
    OM_CQ_(3, r->k_mag, OM_R(0.0), OM_R(127.0), 24, &q->k_mag_q24);
    OM_CQ_(4, r->kp_boost, OM_R(1.0), OM_R(32767.0), 16, &q->kp_boost_q16);
    OM_CQ_(5, r->gravity_m_s2, OM_R(0.001), OM_R(1000.0), 16, &q->gravity_q16);
    OM_CQ_(6, r->acc_gate_m_s2, OM_R(0.0), OM_R(8000.0), 16, &q->acc_gate_q16);
    OM_CQ_(7, r->mag_gate, OM_R(0.0), OM_R(1.99), 30, &q->mag_gate_q30);
    OM_CQ_(8, r->rest_gyro_rad_s, OM_R(0.0), OM_R(127.0), 24, &q->rest_gyro_q24);
    OM_CQ_(9, r->rest_acc_m_s2, OM_R(0.0), OM_R(8000.0), 16, &q->rest_acc_q16);
    OM_CQ_(10, r->bias_max_rad_s, OM_R(0.0), OM_R(0.9999), 31, &q->bias_max_q31);
    OM_CQ_(11, r->ki_rest_rad_s2, OM_R(0.0), OM_R(127.0), 24, &q->ki_rest_q24);
#undef OM_CQ_
    for (i = 0; i < 12; i++) {
        om_real x = t[i].v;
        if (!(x >= t[i].lo && x <= t[i].hi)) return OM_E_RANGE;
        for (j = 0; j < t[i].frac; j++) x *= OM_R(2.0);
        *t[i].out = (int32_t)(x + OM_R(0.5));
    }
    {
        om_real x = r->bias_gate_m_s2;
        if (!(x >= OM_R(0.0) && x <= OM_R(8000.0))) return OM_E_RANGE;
        q->bias_gate_q16 = (int32_t)(x * OM_R(65536.0) + OM_R(0.5));
    }
    u[0].s = r->acc_tau_s; u[0].us = &q->acc_tau_us; u[0].rate = &q->acc_rate;
    u[1].s = r->mag_tau_s; u[1].us = &q->mag_tau_us; u[1].rate = &q->mag_rate;
    u[2].s = r->rest_tau_s; u[2].us = &q->rest_tau_us; u[2].rate = &q->rest_rate;
    u[3].s = r->rest_min_s; u[3].us = &q->rest_min_us; u[3].rate = NULL;
    u[4].s = r->max_dt_s; u[4].us = &q->max_dt_us; u[4].rate = NULL;
    for (i = 0; i < 5; i++) {
        double sec = (double)u[i].s;
        if (i == 0 && sec == 0.0) { /* acc_tau 0: raw readings */
            q->acc_tau_us = 0u;
            q->acc_rate = 0;
            continue;
        }
        if (!(sec >= 1e-3 && sec <= (i == 4 ? 1.0 : 4000.0))) return OM_E_RANGE;
        *u[i].us = (uint32_t)(sec * 1e6 + 0.5);
        if (u[i].rate) *u[i].rate = (int32_t)(1099511627776.0 / (double)*u[i].us + 0.5);
    }
    return OM_OK;
}
#endif /* OM_CGO_H */

#ifdef __cplusplus
}
#endif
#endif /* OM_CGO_Q31_H */
