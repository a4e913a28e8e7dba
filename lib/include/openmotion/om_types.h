/**
 * @file om_types.h
 * @brief OpenMotion base types: scalar, vectors, quaternions, status codes, IMU sample.
 *
 * Conventions (all of OpenMotion):
 * - Quaternions are Hamilton, scalar first (w, x, y, z), unit norm, and rotate
 *   sensor-frame vectors into the earth frame: v_earth = q (x) v_sensor (x) q*.
 * - The earth frame is NED (x north, y east, z down) by default, ENU on request
 *   (OM_FRAME_ENU, x east, y north, z up).
 * - Matrices are row-major, m[row][col]; om_quat_to_mat() gives the sensor-to-earth
 *   rotation matrix R, v_earth = R v_sensor.
 * - Units: rad/s for the gyroscope, m/s^2 for the accelerometer (specific force: reads
 *   +9.81 on the axis pointing up at rest), uT for the magnetometer (any unit works for
 *   the filters, which only use its direction, but gates on |m| assume the learned field).
 */
#ifndef OM_TYPES_H
#define OM_TYPES_H

#include <stdint.h>
#include <stddef.h>

/* OM_FREESTANDING: a build without the C library's headers (-ffreestanding: bare metal with no
 * libc, such as this project's RV32IMAC target). Only the freestanding headers are included
 * then (stdint.h, stddef.h); memcpy/memset are GCC's builtins, which GCC backs with calls to
 * memcpy/memset, the two functions it requires of every freestanding environment; the float
 * math is the library's own (om_math.h). */
#if defined(__STDC_HOSTED__) && __STDC_HOSTED__ == 0 && (defined(__GNUC__) || defined(__clang__))
#define OM_FREESTANDING 1
#define om_memcpy __builtin_memcpy
#define om_memset __builtin_memset
#else
#define OM_FREESTANDING 0
#include <string.h>
#define om_memcpy memcpy
#define om_memset memset
#endif

#ifdef __cplusplus
extern "C" {
#endif

/* ---- scalar type -------------------------------------------------------- */
#if defined(OM_REAL_DOUBLE) && OM_REAL_DOUBLE
typedef double om_real;
#define OM_R(x) (x)
#define OM_REAL_IS_DOUBLE 1
#define OM_REAL_EPS 2.220446049250313e-16
#else
typedef float om_real;
/** Literal of type om_real: OM_R(1.5) is 1.5f in the float build. */
#define OM_R(x) (x##f)
#define OM_REAL_IS_DOUBLE 0
#define OM_REAL_EPS 1.1920929e-07f
#endif

#define OM_PI OM_R(3.14159265358979323846)
#define OM_DEG2RAD (OM_PI / OM_R(180.0))
#define OM_RAD2DEG (OM_R(180.0) / OM_PI)
/** Standard gravity, m/s^2. */
#define OM_GRAVITY_M_S2 OM_R(9.80665)

#define OM_COUNTOF(a) (sizeof(a) / sizeof((a)[0]))

#if defined(__GNUC__) || defined(__clang__)
#define OM_WARN_UNUSED __attribute__((warn_unused_result))
/* keeps a rarely used path out of its caller's stack frame (worst-case stack) */
#define OM_NOINLINE __attribute__((noinline))
#else
#define OM_WARN_UNUSED
#define OM_NOINLINE
#endif

/* OM_SIZE_NOINLINE: a helper used several times on a hot path. Built for size (-Os, GCC and
   clang define __OPTIMIZE_SIZE__) it stays one out-of-line copy; built for speed it is left
   to the compiler, which inlines it. Same arithmetic either way. */
#if defined(__OPTIMIZE_SIZE__) && (defined(__GNUC__) || defined(__clang__))
#define OM_SIZE_NOINLINE __attribute__((noinline))
#else
#define OM_SIZE_NOINLINE
#endif

/* ---- status codes ------------------------------------------------------- */
/** One status enum for the whole library: 0 is success, negative is an error,
 *  positive is success with a remark (part of the input was not used). */
typedef enum om_status {
    OM_OK = 0,
    OM_PARTIAL = 1,        /**< sample used, but one reading (acc or mag) was rejected: see flags */
    OM_E_ARG = -1,         /**< null pointer or invalid argument/config value */
    OM_E_INPUT = -2,       /**< the whole sample was rejected (NaN/Inf gyro, bad time step) */
    OM_E_NUMERIC = -3,     /**< numerical failure (factorisation, non-convergence); state restored */
    OM_E_STATE = -4,       /**< call not valid in this state (not initialised...) */
    OM_E_RANGE = -5,       /**< value out of range, saturated or refused */
    OM_E_FRAME = -6,       /**< malformed frame or record (decoders) */
    OM_E_DEGENERATE = -7,  /**< degenerate geometry (parallel vectors, too few observations) */
    OM_E_NODATA = -8,      /**< not enough data yet */
    OM_E_IO = -9           /**< I/O error (host back ends) */
} om_status;

/** Short constant string naming a status code. */
const char *om_status_str(om_status st);

/* ---- geometry ----------------------------------------------------------- */
typedef struct om_vec3 { om_real x, y, z; } om_vec3;
typedef struct om_quat { om_real w, x, y, z; } om_quat;
typedef struct om_mat3 { om_real m[3][3]; } om_mat3;

/** Earth frame of a filter's output and of caller-given attitudes. */
typedef enum om_frame {
    OM_FRAME_NED = 0,  /**< north-east-down (default, as in the paper) */
    OM_FRAME_ENU = 1   /**< east-north-up */
} om_frame;

/* ---- IMU sample --------------------------------------------------------- */
#define OM_HAS_GYRO 0x01u
#define OM_HAS_ACC  0x02u
#define OM_HAS_MAG  0x04u

/** One IMU sample. A sensor whose bit is clear in `has` has no new reading in this
 *  sample (multi-rate input); its vector is then ignored. */
typedef struct om_imu_sample {
    uint32_t t_us;        /**< timestamp, microseconds; may wrap (differences are taken mod 2^32) */
    uint8_t has;          /**< OM_HAS_* bits */
    om_vec3 gyro_rad_s;   /**< angular rate, sensor frame, rad/s */
    om_vec3 acc_m_s2;     /**< specific force, sensor frame, m/s^2 */
    om_vec3 mag_ut;       /**< magnetic field, sensor frame, uT */
} om_imu_sample;

#ifdef __cplusplus
}
#endif
#endif /* OM_TYPES_H */
