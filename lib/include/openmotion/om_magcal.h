/**
 * @file om_magcal.h
 * @brief Magnetometer batch calibration (hard and soft iron): TWOSTEP's centred
 *        least-squares ellipsoid (Gebre-Egziabher et al. 2001) as the initial estimate,
 *        then a maximum-likelihood refinement (after Vasconcelos et al. 2011): Newton steps
 *        on the negative log-likelihood with analytic gradient and Hessian, an Armijo line
 *        search and a gradient fallback, bounded iterations. Static memory: the caller owns
 *        the sample buffer and the workspace.
 *
 * Model: corrected = K (raw - b), |corrected| = F for every reading, K symmetric positive
 * definite. Magnitudes alone cannot tell a rotation of the sensor axes (K -> R K gives the
 * same |corrected|), so the symmetric K is the fit with no rotation: the misalignment of the
 * magnetometer with the other sensors is not observable here.
 *
 * Likelihood: the residual e_i = |K (raw_i - b)| - F is modelled as zero-mean Gaussian with
 * one variance s^2 (isotropic noise on the corrected field, the paper's eq. 1 where n is
 * added after M S). The negative log-likelihood is (n/2) log(2 pi s^2) + sum e_i^2 / (2 s^2);
 * with s^2 profiled out at its ML value sum e_i^2 / n, minimising it over (b, K) is
 * minimising sum e_i^2, which is what the Newton iterations do.
 *
 * Scale F: cfg.field > 0 sets it (e.g. the local field in the log's unit, or 1 for a unit
 * vector); cfg.field == 0 keeps the sensor's own mean gain: F is the geometric mean of the
 * fitted ellipsoid's semi-axes (det K = 1), i.e. the field magnitude as the raw sensor
 * measures it on average.
 */
#ifndef OM_MAGCAL_H
#define OM_MAGCAL_H

#include "om_types.h"
#include "om_calib.h"

#ifdef __cplusplus
extern "C" {
#endif

typedef struct om_magcal_config {
    om_real field;        /**< target |corrected|, raw unit; 0 = the sensor's mean gain (det K = 1). Default 0 */
    int max_iter;         /**< ML iterations (each one Newton or gradient step), 1..500. Default 50 */
    om_real min_spread;   /**< refuse clouds whose smallest/largest std ratio is below this (planar). Default 0.1 */
    int refine;           /**< 1 = ML refinement after TWOSTEP, 0 = TWOSTEP only. Default 1 */
} om_magcal_config;

#define OM_MAGCAL_CONFIG_DEFAULT { OM_R(0.0), 50, OM_R(0.1), 1 }

typedef struct om_magcal_result {
    om_calib_sensor cal;       /**< corrected = K (raw - b) */
    om_real field;             /**< F, |corrected| the fit targets, raw unit */
    om_real residual_rms;      /**< RMS of |corrected| - F over the used samples, raw unit */
    om_real residual_twostep;  /**< the same for the TWOSTEP estimate alone */
    om_real nll;               /**< negative log-likelihood per sample at the solution (s^2 profiled) */
    om_real spread_ratio;      /**< smallest/largest std of the cloud (1 = isotropic, 0 = planar) */
    om_real cond;              /**< condition number of the likelihood's Hessian at the solution */
    int iterations;            /**< ML iterations done */
    int newton_steps;          /**< of which Newton steps */
    int gradient_steps;        /**< of which gradient fallback steps */
    int converged;             /**< 1 if the gradient/step test passed before max_iter */
    uint32_t n_used;           /**< finite samples used */
    uint32_t n_rejected;       /**< non-finite samples skipped */
} om_magcal_result;

/** Solver workspace (private; caller-owned, 844 B in float, 1688 B in double). Every
 *  temporary of the solver larger than a few scalars lives here, not on the stack, so that
 *  the solve runs in a small, bounded stack (see om_magcal_solve()). */
typedef struct om_magcal {
    om_real H[81], g[9], th[9], step[9], trial[9];
    om_real c0[3], s0;
    om_real Hc[45], gc[9];   /* one chunk's partial sums (Hessian / normal matrix: packed upper triangle) */
    om_real J[3][9], gr[9];  /* one reading's Jacobian dy/dth and gradient of its residual */
} om_magcal;

/**
 * Fit hard and soft iron to a cloud of raw magnetometer readings.
 * @param ws   workspace
 * @param cfg  configuration (NULL = defaults)
 * @param raw  readings, raw unit (non-finite ones are skipped and counted)
 * @param n    number of readings (>= 12 finite ones needed)
 * @param res  result (filled on OM_OK; on OM_E_DEGENERATE spread_ratio/n_used are set)
 * @return OM_OK; OM_E_ARG (NULL, bad config); OM_E_NODATA (fewer than 12 finite readings);
 *         OM_E_DEGENERATE (planar or too narrow cloud: the ellipsoid is not determined);
 *         OM_E_NUMERIC (the least-squares ellipsoid is not an ellipsoid).
 * Stack: bounded and independent of n (worst case through the call graph, -Os: see
 * `make size` / tools/stack.py; ~350 B on Cortex-M4F); the matrices are in ws.
 */
om_status om_magcal_solve(om_magcal *ws, const om_magcal_config *cfg, const om_vec3 *raw, size_t n,
                          om_magcal_result *res) OM_WARN_UNUSED;

/** Fit quality of a given correction on a cloud: RMS of |K (raw - b)| - field and the
 *  mean of |K (raw - b)| (both raw unit); non-finite readings skipped.
 *  @return OM_OK, OM_E_ARG, OM_E_NODATA (no finite reading). */
om_status om_magcal_residual(const om_calib_sensor *cal, const om_vec3 *raw, size_t n, om_real field,
                             om_real *rms, om_real *mean) OM_WARN_UNUSED;

#ifdef __cplusplus
}
#endif
#endif /* OM_MAGCAL_H */
