/**
 * @file om_rest.h
 * @brief Rest (stationarity) detection from gyroscope and accelerometer statistics, and
 *        gyroscope-bias learning at rest: on-board calibration that needs no effort from
 *        the user (the paper's section 3.3.4 and its introduction's "dynamic" calibration).
 *
 * Detection: exponentially windowed mean and variance (West's incremental form) of the gyro
 * and accelerometer vectors over cfg.window_s. The sample is "still" when the gyro std, the
 * accelerometer std, and |mean gyro - learned bias| are all below their thresholds; rest is
 * entered after cfg.enter_s of continuous stillness and left as soon as one statistic exceeds
 * cfg.exit_factor times its threshold (hysteresis, so noise at the threshold does not chatter).
 *
 * Bias learning: a per-axis scalar Kalman filter on the bias, b_k = b_{k-1} + w (random walk,
 * cfg.bias_rw), measured by every gyro sample at rest with the measured window variance as
 * its noise. Out of rest the variance grows, so old rests are slowly forgotten. Samples are
 * learned OM_REST_DELAY samples late, and the held-back ones are dropped when the rest ends,
 * so the slow onset of a motion (below the thresholds for a moment) does not leak in.
 *
 * Using it in front of a filter (firmware loop):
 * @code
 *   st = om_rest_update(&rest, &s);          // before any bias correction of s
 *   if (om_rest_bias_valid(&rest))
 *       st = om_rest_correct(&rest, &s);    // s.gyro -= learned bias
 *   st = om_cgo_update(&att, &s);           // the filter sees a bias-free gyro
 * @endcode
 * A filter that estimates its own bias (CGO, MEKF, USQUE) can instead be left on the raw gyro
 * and seeded once, e.g. by calling om_rest_correct() only until the filter's own estimate has
 * converged, or by giving om_rest_get_bias() to its bias state where it has a setter. Do not do
 * both at once with different biases: the filter would estimate the difference.
 * om_rest_is_rest() is also the natural moment to trust the accelerometer fully (zero linear
 * acceleration) or to freeze the attitude (zero-rate update).
 */
#ifndef OM_REST_H
#define OM_REST_H

#include "om_types.h"

#ifdef __cplusplus
extern "C" {
#endif

typedef struct om_rest_config {
    om_real window_s;             /**< statistics window (EMA time constant), s. Default 0.5 */
    om_real gyro_std_rad_s;       /**< gyro std threshold (vector norm), rad/s. Default 0.02 */
    om_real acc_std_m_s2;         /**< accelerometer std threshold (vector norm), m/s^2. Default 0.15 */
    om_real gyro_rate_rad_s;      /**< |mean gyro - bias| threshold, rad/s. Default 0.1 */
    om_real enter_s;              /**< stillness needed to enter rest, s. Default 0.5 */
    om_real exit_factor;          /**< leave when a statistic exceeds factor x threshold, >= 1. Default 1.5 */
    om_real bias_rw_rad_s_sqrt_s; /**< bias random walk, (rad/s)/sqrt(s). Default 1e-4 */
    om_real max_bias_rad_s;       /**< learned bias saturates at this (per axis), rad/s. Default 0.5 */
    om_real max_dt_s;             /**< larger or zero time steps restart the statistics, s. Default 0.5 */
} om_rest_config;

#define OM_REST_CONFIG_DEFAULT \
    { OM_R(0.5), OM_R(0.02), OM_R(0.15), OM_R(0.1), OM_R(0.5), OM_R(1.5), OM_R(1e-4), OM_R(0.5), OM_R(0.5) }

/** Samples held back before they are learned from: when motion is detected, the last
 *  OM_REST_DELAY rest samples (the onset of motion hides in them) are discarded. */
#define OM_REST_DELAY 32

/** Rest detector and bias learner (private; caller-owned). */
typedef struct om_rest {
    om_rest_config cfg;
    int have_t, at_rest;
    uint32_t t_prev;
    om_real gm[3], gvar, am[3], avar;
    om_real still_s;
    om_real bias[3], bias_var;
    om_vec3 dl[OM_REST_DELAY];
    om_real dl_r[OM_REST_DELAY];
    int dl_n, dl_head;
    uint32_t n_learned, n_rest_entries, n_rejected;
} om_rest;

/** Validate and copy the configuration, reset the state. @return OM_OK, OM_E_ARG. */
om_status om_rest_init(om_rest *r, const om_rest_config *cfg) OM_WARN_UNUSED;
/** Forget statistics and the learned bias (keeps the configuration). */
void om_rest_reset(om_rest *r);
/**
 * Feed one sample (raw gyro, rad/s; accelerometer in any consistent unit). Needs both
 * OM_HAS_GYRO and OM_HAS_ACC for the statistics; a sample with only one of them updates that
 * sensor's statistics and time only.
 * @return OM_OK; OM_E_ARG; OM_E_INPUT (non-finite reading or bad time step: the sample is
 *         ignored, a bad time step restarts the statistics and leaves rest).
 */
om_status om_rest_update(om_rest *r, const om_imu_sample *s) OM_WARN_UNUSED;
/** 1 while at rest. */
int om_rest_is_rest(const om_rest *r);
/** Learned gyro bias, rad/s (zero until learned). */
om_vec3 om_rest_get_bias(const om_rest *r);
/** Std of the learned bias per axis, rad/s. */
om_real om_rest_get_bias_std(const om_rest *r);
/** 1 once the bias has been learned from at least one rest (>= 20 samples). */
int om_rest_bias_valid(const om_rest *r);
/** Seed the bias (e.g. from flash) with its std, rad/s. @return OM_OK, OM_E_ARG. */
om_status om_rest_set_bias(om_rest *r, om_vec3 bias_rad_s, om_real std_rad_s) OM_WARN_UNUSED;
/** Subtract the learned bias from s->gyro_rad_s (if OM_HAS_GYRO). @return OM_OK, OM_E_ARG. */
om_status om_rest_correct(const om_rest *r, om_imu_sample *s) OM_WARN_UNUSED;
/** Counters: rest segments entered, samples learned from, samples rejected. */
void om_rest_get_counts(const om_rest *r, uint32_t *entries, uint32_t *learned, uint32_t *rejected);

#ifdef __cplusplus
}
#endif
#endif /* OM_REST_H */
