/**
 * @file om_still.h
 * @brief The rest test and the gyro-bias learning at rest that REQUEST and the particle
 *        filter run inside their updates: stillness on short means, learned in blocks one
 *        block late.
 *
 * om_rest.h is the stand-alone detector to put in front of any filter (windowed variances,
 * its own bias); this is the part of a filter's update that decides when the gyro reads its
 * bias, and hands the filter the readings to learn it from. The filter owns the bias.
 *
 * The test (all on OM_STILL_LP_S means, so that the white noise of a noisy MEMS part, a few
 * hundredths of a rad/s or tenths of a m/s^2 per reading at 100 Hz, does not break a rest;
 * each single reading must still be within OM_STILL_SPIKE times the threshold, so that a
 * motion's onset is seen at once):
 * - the gyro less the filter's bias below rest_gyro. The bias is not learned before a rest,
 *   so rest_gyro must admit an unlearned one (a consumer gyro's zero-rate offset is
 *   specified at 1-3 deg/s);
 * - drift: at rest the gyro reads a constant, its bias, so its mean may move by at most
 *   OM_STILL_DRIFT from its value OM_STILL_REF_S into the rest. A slow turn whose rate
 *   creeps up through rest_gyro is told from a rest by it, which the size of the rate alone
 *   cannot do while the bias is unknown;
 * - steadiness of the accelerometer: the filter's measure of the reading's deviation from a
 *   gravity low-pass (om_still_acc), whose mean may move by at most rest_acc from its value
 *   OM_STILL_REF_S into the rest. Not the size of that mean: after a motion a low-pass (and
 *   an estimate whose bias is not yet learned) takes seconds to settle, and a rest of 2-3 s
 *   after a motion was no rest;
 * - all of it for rest_time.
 * "OM_STILL_REF_S into the rest" (2 time constants): a mean that starts at one noisy reading
 * (at a start) or at the tail of a motion moves by more than OM_STILL_DRIFT as it settles.
 *
 * Learning: the rest's gyro readings are summed in OM_STILL_BLOCK_S blocks, and a block is
 * handed to the filter only when the rest has lasted one more block, so the last 0.1-0.2 s of
 * every rest, where a motion begins below the thresholds and the means lag, is never learned.
 * om_still_gain() gives the weight of a block: the mean of every block learned until tau
 * seconds of rest have been, their exponential average with time constant tau after (the
 * first rest sets the bias at once).
 *
 * Cost: three loops of three components per sample, one division (om_still_acc), no square
 * root; 88 bytes of state.
 */
#ifndef OM_STILL_H
#define OM_STILL_H

#include "om_types.h"

#ifdef __cplusplus
extern "C" {
#endif

#define OM_STILL_LP_S OM_R(0.1)    /**< time constant of the short means, s */
#define OM_STILL_SPIKE OM_R(2.0)   /**< a single reading may be this many thresholds off */
#define OM_STILL_DRIFT OM_R(0.02)  /**< the gyro mean's largest move during a rest, rad/s */
#define OM_STILL_REF_S OM_R(0.2)   /**< the means' reference is taken this long into a rest, s */
#define OM_STILL_BLOCK_S OM_R(0.1) /**< readings are learned in blocks this long, one late, s */

/** State (private; a member of the filter's state). */
typedef struct om_still {
    om_real w_m[3], da_m[3];           /* short means of the gyro and of the accelerometer deviation */
    om_real w_ref[3], da_ref[3];       /* ... OM_STILL_REF_S into the rest */
    om_real blk_sum[3], prev_sum[3];   /* rest readings (sum of gyro dt): the block being filled, the one before */
    om_real rest_s, blk_t, prev_t;     /* time at rest; the two blocks' durations, s (0: none) */
    om_real learned_s;                 /* rest time learned (saturates at the gain's tau) */
    uint8_t acc_still;                 /* the last accelerometer reading passed (multi-rate) */
} om_still;

/** Start: no rest, nothing learned, the gyro mean at the first reading g (not at 0, which
 *  a biased gyro's mean would take seconds to leave). */
void om_still_start(om_still *st, const om_vec3 *g);

/** The accelerometer's part, for a reading's deviation da from the filter's gravity low-pass,
 *  ia seconds since the last reading; sets st->acc_still (kept by samples without one). */
void om_still_acc(om_still *st, om_vec3 da, om_real ia, om_real rest_acc);

/**
 * The gyro's part, for the reading g over dt with the filter's bias estimate b; k = dt /
 * (OM_STILL_LP_S + dt) (the caller's, it may cache it per sample period).
 * @return 0: no rest (or not for rest_time yet); 1: at rest; 2: at rest, and a block is to be
 *         learned: sum[] (the sum of gyro x dt per axis) over *t seconds (both written only then).
 */
int om_still_gyro(om_still *st, const om_vec3 *g, const om_vec3 *b, om_real dt, om_real k, om_real rest_gyro,
                  om_real rest_time, om_real sum[3], om_real *t);

/** The weight of a learned block of t seconds, tau the bias's time constant (see above):
 *  the bias moves by gain (sum - t b). */
om_real om_still_gain(om_still *st, om_real t, om_real tau);

#ifdef __cplusplus
}
#endif
#endif /* OM_STILL_H */
