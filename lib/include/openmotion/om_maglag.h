/**
 * @file om_maglag.h
 * @brief Magnetometer-to-gyroscope latency: estimated on line from the two raw streams and
 *        compensated in each magnetometer reading, before any attitude filter.
 *
 * Why. A magnetometer's reading is often older than the gyro reading it arrives with: its
 * internal filtering and conversion, a lower output rate whose last value the driver holds,
 * or a separate bus transaction. A reading that lags by tau describes the attitude of tau
 * ago, so while the device turns at w about the vertical, every heading measurement is off
 * by w tau: 10 ms at 400 deg/s is 4 deg, pulling every filter's heading the same way for as
 * long as the turn lasts. (On the shared BROAD recordings the magnetometer lags the gyro by
 * 7-9 ms on every trial, fitted over each whole trial; 4.5 ms where a magnet is attached to
 * the sensor, see the hard-iron note below.)
 *
 * Model. A constant earth field, seen from the sensor, turns with the body rate w:
 * dm/dt = m x w. A reading r(t) = m(t - tau) is therefore, to first order in w tau,
 *     m(t) = r(t) + tau (r(t) x w(t))                                          (1)
 * which is the compensation applied (om_maglag_update). Over the interval between two new
 * readings p = r(t0) and r = r(t1), the gyro predicts r - p = p x theta, theta = the integral
 * of w over [t0, t1] (each gyro reading held over the step that ends at it, the filters'
 * own rule, so that tau is the latency relative to the attitude they compute); with the latency the reading integrates w over
 * [t0 - tau, t1 - tau] instead, which differs by tau (w(t1) - w(t0)). So the unexplained part
 *     e = r - p - p x theta  =  tau z + noise,   z = -p x (w(t1) - w(t0))        (2)
 * and tau is its least-squares solution over the pairs of consecutive new readings, with a
 * Gaussian prior tau ~ N(lag_s, prior_std_s^2) (Bayesian shrinkage: little information, as at
 * rest, where z is gyro noise only, leaves the estimate at the prior instead of at a noisy
 * ratio):
 *     tau = (n <e.z> + c lag_s) / (n <z.z> + c),   c = <e.e> / prior_std_s^2       (3)
 * <.> are averages over the pairs (a running mean over the first memory_s / (pair interval)
 * pairs, then an exponential average of memory memory_s; n = pairs averaged, capped there),
 * <e.e> stands for the noise variance of (2). It needs no attitude estimate (so no filter's
 * errors feed back into it), and only angular acceleration informs it: at rest, or turning
 * at a constant rate, z is zero and the estimate stays at what it had learned. (The last
 * gyro reading is in both theta and z, so gyro noise alone would pull the ratio towards half
 * a sample period; at rest the prior outweighs it, in motion the signal does.)
 *
 * Safeguards: a reading bit-identical to the previous one is a held value, not a new reading
 * (not paired; it is still compensated); a pair whose unexplained change |e| exceeds
 * jump_rel |p| (a disturbance starting, a spike) or that spans more than max_gap_s, a bad time
 * step or a missing/invalid gyro is not learned from; the estimate is bounded by
 * max_lag_s. A body-fixed field offset (uncorrected hard iron) biases the estimate (towards
 * zero on BROAD's attached-magnet trial): calibrate the magnetometer first (om_calib_apply,
 * om_magonline_apply), then call this.
 *
 * Firmware loop:
 * @code
 *   om_calib_apply(&cal, &s);          // corrected readings (optional)
 *   om_maglag_update(&lag, &s);        // learns, and compensates s.mag_ut in place
 *   om_mekf_update(&att, &s);
 * @endcode
 * Cost: about 60 floating-point operations and four divisions per new magnetometer reading,
 * 10 per other sample, no square root (215 instructions per sample on Cortex-M4F over BROAD
 * samples, `make test-qemu`); no libm.
 */
#ifndef OM_MAGLAG_H
#define OM_MAGLAG_H

#include "om_types.h"

#ifdef __cplusplus
extern "C" {
#endif

typedef struct om_maglag_config {
    int learn;           /**< 1: estimate the latency on line (default); 0: keep lag_s fixed */
    om_real lag_s;       /**< initial (learn = 1) or fixed (learn = 0) latency, s (default 0) */
    om_real memory_s;    /**< averaging memory of the estimate, s (> 0, default 60) */
    om_real max_lag_s;   /**< bound on |estimate|, s (> 0, default 0.05: latencies are a few ms) */
    om_real max_gap_s;   /**< readings further apart are not paired, s (> 0, default 0.1) */
    om_real jump_rel;    /**< pairs with |e| > jump_rel |p| are not learned from (> 0, default 0.1) */
    om_real prior_std_s; /**< prior std of the latency about lag_s, s (> 0, default 0.01) */
} om_maglag_config;

#define OM_MAGLAG_CONFIG_DEFAULT {1, OM_R(0.0), OM_R(60.0), OM_R(0.05), OM_R(0.1), OM_R(0.1), OM_R(0.01)}

typedef struct om_maglag_stats {
    uint32_t pairs;     /**< pairs of readings learned from */
    uint32_t held;      /**< readings identical to the previous one (held values) */
    uint32_t skipped;   /**< pairs refused (jump, gap, bad time, no gyro) */
} om_maglag_stats;

/** State (caller-owned; om_maglag_init fills it). */
typedef struct om_maglag {
    om_maglag_config cfg;
    om_vec3 prev_mag;    /* previous new reading, uT */
    om_vec3 prev_w;      /* gyro at that reading, rad/s */
    om_vec3 w;           /* latest gyro reading, rad/s */
    om_vec3 theta;       /* trapezoidal gyro integral since prev_mag, rad */
    om_real gap_s;       /* time since prev_mag, s */
    om_real sez, szz, see; /* averaged e.z, z.z, e.e of (2): uT^2 s, uT^2, uT^2 */
    om_real n;           /* pairs in the running mean (capped once the memory is reached) */
    om_real lag_s;       /* current estimate, s */
    om_maglag_stats stats;
    uint32_t t_prev_us;
    uint8_t have;        /* bit 0 time, bit 1 gyro, bit 2 prev_mag */
} om_maglag;

/** Check cfg, copy it and reset. @return OM_OK or OM_E_ARG (NULL, out of range, non-finite). */
om_status om_maglag_init(om_maglag *l, const om_maglag_config *cfg) OM_WARN_UNUSED;
/** Forget everything learned; the estimate returns to cfg.lag_s. */
void om_maglag_reset(om_maglag *l);
/** One sample, in time order: learns from it, then replaces s->mag_ut (when s has a finite
 *  magnetometer reading and a gyro reading is known) by the compensated reading (1). Nothing
 *  else in s changes; a non-finite reading is left as it is for the filter to refuse.
 *  @return OM_OK, OM_E_ARG (NULL). */
om_status om_maglag_update(om_maglag *l, om_imu_sample *s);
/** Current latency estimate, s (0 for NULL). Positive: the magnetometer lags the gyro. */
om_real om_maglag_get(const om_maglag *l);
/** Counters (zeros for NULL). */
om_maglag_stats om_maglag_get_stats(const om_maglag *l);

#ifdef __cplusplus
}
#endif
#endif /* OM_MAGLAG_H */
