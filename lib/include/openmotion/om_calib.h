/**
 * @file om_calib.h
 * @brief Sensor calibration applied in front of any filter: corrected = K (raw - b),
 *        per sensor (gyroscope, accelerometer, magnetometer), plus the small dense
 *        linear algebra the calibration solvers (om_acccal, om_gyrocal, om_magcal,
 *        om_magonline) share.
 *
 * The paper's error model (section 3.2, eq. 1) is X = M S (X_raw - b) + n; a calibration
 * result inverts it as corrected = K (raw - b) with K = (M S)^-1 up to what the data can
 * observe. The host's JSON result format ("b": [3], "K": [[3],[3],[3]] per sensor, see
 * host/common/calfile.hpp) stores exactly these numbers, in the log's units.
 *
 * Firmware use:
 * @code
 *   static om_calib s_cal = OM_CALIB_IDENTITY;     // or filled from flash
 *   om_imu_sample s = read_imu();
 *   st = om_calib_apply(&s_cal, &s);               // in place, before om_X_update()
 *   st = om_mekf_update(&s_att, &s);
 * @endcode
 */
#ifndef OM_CALIB_H
#define OM_CALIB_H

#include "om_types.h"

#ifdef __cplusplus
extern "C" {
#endif

/** One sensor's correction: corrected = K (raw - b). b in the raw unit, K dimensionless
 *  (or unit conversion), row-major K[row][col]. */
typedef struct om_calib_sensor {
    om_real b[3];
    om_real K[3][3];
} om_calib_sensor;

/** The three sensors' corrections. */
typedef struct om_calib {
    om_calib_sensor acc;
    om_calib_sensor gyro;
    om_calib_sensor mag;
} om_calib;

/** Identity correction (b = 0, K = I), usable as a static initializer. */
#define OM_CALIB_SENSOR_IDENTITY                                                              \
    {                                                                                         \
        {OM_R(0.0), OM_R(0.0), OM_R(0.0)},                                                    \
        {{OM_R(1.0), OM_R(0.0), OM_R(0.0)}, {OM_R(0.0), OM_R(1.0), OM_R(0.0)},                 \
         {OM_R(0.0), OM_R(0.0), OM_R(1.0)}}                                                   \
    }
#define OM_CALIB_IDENTITY { OM_CALIB_SENSOR_IDENTITY, OM_CALIB_SENSOR_IDENTITY, OM_CALIB_SENSOR_IDENTITY }

/** Set one sensor's correction to the identity. */
void om_calib_sensor_identity(om_calib_sensor *c);
/** Set all three corrections to the identity. */
void om_calib_identity(om_calib *c);

/** Check a correction: every number finite and K invertible (|det K| above a relative
 *  threshold of its scale). @return OM_OK, OM_E_ARG (NULL), OM_E_RANGE (non-finite or
 *  singular). */
om_status om_calib_sensor_validate(const om_calib_sensor *c) OM_WARN_UNUSED;
/** om_calib_sensor_validate() of all three. */
om_status om_calib_validate(const om_calib *c) OM_WARN_UNUSED;

/** K (raw - b). A non-finite raw reading gives a non-finite result (so the filter that
 *  receives it rejects it, as for an uncalibrated reading). */
om_vec3 om_calib_sensor_apply(const om_calib_sensor *c, om_vec3 raw);

/** Inverse correction: raw = K^-1 corrected + b (simulation, re-distortion).
 *  @return OM_OK, OM_E_ARG, OM_E_RANGE (K singular; *raw untouched). */
om_status om_calib_sensor_unapply(const om_calib_sensor *c, om_vec3 corrected, om_vec3 *raw) OM_WARN_UNUSED;

/** Correct a sample in place: each sensor whose OM_HAS_* bit is set is replaced by its
 *  corrected reading; the others are left as they are. Call it before the filter's update.
 *  @return OM_OK, OM_E_ARG (NULL). */
om_status om_calib_apply(const om_calib *c, om_imu_sample *s) OM_WARN_UNUSED;

/* ---- shared dense linear algebra of the calibration solvers (n <= OM_CALIB_NMAX) ---- */
#define OM_CALIB_NMAX 10

/** Solve A x = y for a symmetric positive-definite n x n matrix A (row-major, n*n
 *  values, not modified) by a Cholesky factorisation with a relative pivot floor.
 *  @return OM_OK, OM_E_ARG (n out of range), OM_E_NUMERIC (not positive definite). */
om_status om_calib_spd_solve(int n, const om_real *A, const om_real *y, om_real *x) OM_WARN_UNUSED;

/** om_calib_spd_solve() without its n x n copy on the stack (same result, bit for bit):
 *  A's lower triangle (diagonal included) is overwritten by the Cholesky factor L
 *  (A = L L^T), its strict upper triangle is left as it was; x may alias y.
 *  @return as om_calib_spd_solve() (after an error A's lower triangle is undefined). */
om_status om_calib_spd_solve_inplace(int n, om_real *A, const om_real *y, om_real *x) OM_WARN_UNUSED;

/** Eigenvalues (ascending) and optionally eigenvectors (columns of V, row-major n x n) of a
 *  symmetric n x n matrix, cyclic Jacobi with a bounded number of sweeps. V is used as the
 *  rotation accumulator (not a stack copy), so after an error its content is undefined.
 *  @return OM_OK, OM_E_ARG, OM_E_NUMERIC (non-finite input or no convergence). */
om_status om_calib_sym_eig(int n, const om_real *A, om_real *eval, om_real *V) OM_WARN_UNUSED;

/** om_calib_sym_eig() without its n x n copy on the stack (same result, bit for bit): the
 *  Jacobi rotations are applied to A itself, which is destroyed (its diagonal ends up
 *  holding the unsorted eigenvalues). V may be NULL: eigenvalues only, and no work is spent
 *  on the eigenvectors. @return as om_calib_sym_eig(). */
om_status om_calib_sym_eig_inplace(int n, om_real *A, om_real *eval, om_real *V) OM_WARN_UNUSED;

/** Symmetric positive-definite square root and its inverse of a 3x3 symmetric matrix
 *  (9 values row-major, e.g. &K[0][0]; either output may be NULL).
 *  @return OM_OK, OM_E_NUMERIC (not positive definite). */
om_status om_calib_sym3_sqrt(const om_real *A, om_real *S, om_real *Sinv) OM_WARN_UNUSED;

/** om_calib_sym3_sqrt() of an exactly symmetric A without its copies on the stack: A is
 *  destroyed, V (9 values) is the caller's scratch for the eigenvectors; S and Sinv (either
 *  may be NULL) must not alias A or V. @return OM_OK, OM_E_ARG (A or V NULL),
 *  OM_E_NUMERIC (not positive definite). */
om_status om_calib_sym3_sqrt_inplace(om_real *A, om_real *V, om_real *S, om_real *Sinv) OM_WARN_UNUSED;

/** Inverse of a 3x3 matrix (9 values row-major; inv may alias A).
 *  @return OM_OK, OM_E_RANGE (singular or non-finite; inv untouched). */
om_status om_calib_mat3_inv(const om_real *A, om_real *inv) OM_WARN_UNUSED;

#ifdef __cplusplus
}
#endif
#endif /* OM_CALIB_H */
