/**
 * @file om_acccal.h
 * @brief Accelerometer multi-position calibration (the Freescale/NXP application-note
 *        method the paper cites in section 3.3.1, AN4399): the device rests in several
 *        orientations; the means of the static segments are fitted by least squares so that
 *        |K (a - b)| = g at every pose.
 *
 * Gauss-Newton on r_i = |K (a_i - b)| - g with backtracking and bounded iterations.
 * Models (parameters): OM_ACCCAL_GAIN b + one gain (4), OM_ACCCAL_DIAG b + per-axis scale (6),
 * OM_ACCCAL_SYM b + symmetric K (9: scales and cross-axis terms), OM_ACCCAL_AUTO the
 * richest model the poses determine.
 *
 * What the data can and cannot determine:
 * - A rotation of the accelerometer axes (misalignment with the platform or the gyroscope,
 *   rotation about gravity) never changes |a|: it is not observable by this method (the
 *   paper: "cette methode ne permet pas de determiner les misalignements"). K is therefore
 *   returned symmetric (the polar factor with no rotation); cross-axis *sensitivity* is
 *   observable, misalignment is not.
 * - Each parameter is determined only if the poses excite it: 6 poses along +-x, +-y, +-z
 *   determine b and the diagonal but not the cross-axis terms (those need poses between the
 *   axes, e.g. 9 or more poses with tilted ones). The result lists the parameters in the
 *   poorly conditioned directions of the normal matrix J^T J (eigenvalue below
 *   lambda_max / max_cond) as undetermined and the model is reduced accordingly.
 */
#ifndef OM_ACCCAL_H
#define OM_ACCCAL_H

#include "om_types.h"
#include "om_calib.h"

#ifdef __cplusplus
extern "C" {
#endif

typedef enum om_acccal_model {
    OM_ACCCAL_AUTO = 0,  /**< richest determined model: SYM, else DIAG, else GAIN */
    OM_ACCCAL_GAIN = 4,  /**< b + one common gain */
    OM_ACCCAL_DIAG = 6,  /**< b + per-axis scale factors */
    OM_ACCCAL_SYM = 9    /**< b + symmetric K (scale factors and cross-axis sensitivity) */
} om_acccal_model;

/* bits of om_acccal_result.undetermined, one per parameter of the SYM model */
#define OM_ACCCAL_P_BX  0x001u
#define OM_ACCCAL_P_BY  0x002u
#define OM_ACCCAL_P_BZ  0x004u
#define OM_ACCCAL_P_KXX 0x008u
#define OM_ACCCAL_P_KYY 0x010u
#define OM_ACCCAL_P_KZZ 0x020u
#define OM_ACCCAL_P_KXY 0x040u
#define OM_ACCCAL_P_KXZ 0x080u
#define OM_ACCCAL_P_KYZ 0x100u

typedef struct om_acccal_config {
    om_real g_m_s2;     /**< local gravity, m/s^2 (log unit). Default OM_GRAVITY_M_S2 */
    int model;          /**< om_acccal_model. Default OM_ACCCAL_AUTO */
    int max_iter;       /**< Gauss-Newton iterations, 1..200. Default 50 */
    om_real max_cond;   /**< largest accepted condition number of J^T J (scaled). Default 1e6 */
} om_acccal_config;

#define OM_ACCCAL_CONFIG_DEFAULT { OM_GRAVITY_M_S2, OM_ACCCAL_AUTO, 50, OM_R(1e6) }

typedef struct om_acccal_result {
    om_calib_sensor cal;       /**< corrected = K (raw - b), K symmetric */
    int model;                 /**< model fitted (OM_ACCCAL_GAIN/DIAG/SYM) */
    int n_poses;               /**< finite pose means used */
    int dof;                   /**< n_poses - parameters (0: exactly determined, no check of the fit) */
    om_real cond;              /**< condition number of the fitted model's J^T J (scaled) */
    om_real cond_sym;          /**< the same for the full SYM model at the solution (1/eps: singular) */
    uint32_t undetermined;     /**< OM_ACCCAL_P_* bits the poses cannot determine (SYM analysis) */
    om_real residual_rms_m_s2; /**< RMS of |K (a_i - b)| - g over the poses */
    om_real residual_max_m_s2; /**< largest |.| of the same */
    int iterations;
} om_acccal_result;

/**
 * Fit bias and K to static-segment means.
 * @param cfg    configuration (NULL = defaults)
 * @param means  one mean specific force per pose, m/s^2 (non-finite ones are skipped)
 * @param n      number of poses
 * @param res    result
 * @return OM_OK; OM_E_ARG; OM_E_NODATA (fewer poses than the requested model has parameters,
 *         or fewer than 4 for AUTO); OM_E_DEGENERATE (the poses determine no model: e.g. all
 *         in one orientation, or the requested model is not determined); OM_E_NUMERIC.
 */
om_status om_acccal_solve(const om_acccal_config *cfg, const om_vec3 *means, size_t n,
                          om_acccal_result *res) OM_WARN_UNUSED;

#ifdef __cplusplus
}
#endif
#endif /* OM_ACCCAL_H */
