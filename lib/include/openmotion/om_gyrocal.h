/**
 * @file om_gyrocal.h
 * @brief Gyroscope multi-position calibration with turns (Zhang et al. 2009, "Improved
 *        multi-position calibration for inertial measurement units", the paper's section
 *        3.3.2): scale factors and misalignments from turns of a known angle about +x, -x,
 *        +y, -y, +z, -z, the bias from the rests.
 *
 * Measurement of one turn j about platform axis e (sign s = +-1), over [t0, t1]:
 *   v_j = integral of (raw - b) dt = K^-1 (s theta e + earth_j) + (b_true - b) T_j
 * The difference of two opposite turns about the same axis, D = v_+ - v_-, cancels the earth
 * rate's along-axis part (equal for both turns) and, for equal durations, the bias:
 *   D = K^-1 2 theta e.
 * Stacking D over the axes, K is the least-squares solution of K D_e = 2 theta e (with one
 * pair per axis this is K = 2 theta [D_x D_y D_z]^-1); several pairs per axis are averaged
 * by the least squares. K is a full 3x3 matrix: its diagonal holds the scale factors and its
 * off-diagonal the misalignments / cross-axis terms of the gyro axes with respect to the
 * turn axes (the platform). The bias is the time-weighted mean of the rests (it includes the
 * earth rate's projection, 7.3e-5 rad/s at most, below consumer MEMS bias stability).
 */
#ifndef OM_GYROCAL_H
#define OM_GYROCAL_H

#include "om_types.h"
#include "om_calib.h"

#ifdef __cplusplus
extern "C" {
#endif

/** One detected turn: the integral of the raw rate over it, its duration, and which
 *  platform axis (0 = x, 1 = y, 2 = z) and direction (+1 / -1) it was about. */
typedef struct om_gyrocal_turn {
    om_vec3 integral_rad;  /**< integral of raw gyro over the turn, rad (raw unit * s) */
    om_real duration_s;    /**< turn duration, s */
    int axis;              /**< 0, 1, 2 */
    int sign;              /**< +1 or -1 */
} om_gyrocal_turn;

typedef struct om_gyrocal_result {
    om_calib_sensor cal;        /**< corrected = K (raw - b) */
    om_real scale[3];           /**< 1 / K_ii: raw gain of each gyro axis */
    om_real misalign_rad[3][3]; /**< off-diagonal of K^-1 (axis i sensing rotation about j), rad */
    om_real residual_rad;       /**< RMS over the turns of |K v_j - s theta e| (angle units) */
    int pairs[3];               /**< opposite-turn pairs used per axis */
    uint32_t missing;           /**< bits 0..5: +x -x +y -y +z -z with no turn (on OM_E_NODATA) */
} om_gyrocal_result;

/**
 * Solve for K from turns and set b from the rest bias.
 * @param turns     detected turns (any order); skipped: non-finite or unlabelled ones, and those
 *                  whose bias-free integral is not within a factor 4 of angle_rad (no gyro's
 *                  gain is that far off: a glitch or a saturated integrator, not a turn)
 * @param n         number of turns (0 with turns NULL: no turn found, OM_E_NODATA)
 * @param bias      mean raw rate over the rests, rad/s (the bias estimate)
 * @param angle_rad nominal turn angle (2 pi for full turns), > 0
 * @param res       result
 * @return OM_OK; OM_E_ARG; OM_E_NODATA (some of +x -x +y -y +z -z has no turn: see
 *         res->missing); OM_E_DEGENERATE (the pair differences do not span 3-D, e.g. turns
 *         mislabelled); OM_E_NUMERIC.
 */
om_status om_gyrocal_solve(const om_gyrocal_turn *turns, size_t n, om_vec3 bias, om_real angle_rad,
                           om_gyrocal_result *res) OM_WARN_UNUSED;

/** Streaming accumulator for on-board use: add the bias-free raw rate each sample while a
 *  turn is in progress. Keeps the integral in two parts (sum and compensation) so that a
 *  long float integration loses no precision (Kahan summation). */
typedef struct om_gyrocal_integrator {
    om_vec3 sum, comp;   /* private */
    om_real duration_s;  /* private */
} om_gyrocal_integrator;

void om_gyrocal_integrator_reset(om_gyrocal_integrator *it);
/** Add raw_rad_s * dt_s (non-finite values or dt <= 0 are ignored and return OM_E_INPUT). */
om_status om_gyrocal_integrator_add(om_gyrocal_integrator *it, om_vec3 raw_rad_s, om_real dt_s) OM_WARN_UNUSED;
/** Current integral (rad) and duration (s). */
om_vec3 om_gyrocal_integrator_get(const om_gyrocal_integrator *it, om_real *duration_s);

#ifdef __cplusplus
}
#endif
#endif /* OM_GYROCAL_H */
