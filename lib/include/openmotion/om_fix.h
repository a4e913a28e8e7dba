/**
 * @file om_fix.h
 * @brief Fixed-point kernel: Q31/Q30/Q15/Q16 scalars, saturating arithmetic, integer
 *        (reciprocal) square roots, small-angle helpers and a Q30 quaternion kernel.
 *
 * Nothing here uses floating point, libc or libm: it builds freestanding (RV32IMAC without
 * libc, Cortex-M0+ without FPU) and needs only the compiler's 32x32->64 multiply (a single
 * instruction on M3/M4/RV32IM, a libgcc integer helper on M0+).
 *
 * Formats (CMSIS-DSP naming: Qm.n has n fraction bits):
 * - om_q31: int32, value = raw / 2^31, range [-1, 1 - 2^-31]. "1.0" saturates to 0x7FFFFFFF.
 * - om_q30: int32, value = raw / 2^30, range [-2, 2 - 2^-30]. Unit quaternions and unit
 *           vectors use Q30: 1.0 is exact and one guard bit absorbs the small excursions
 *           above 1 that integration steps produce before renormalisation.
 * - om_q15: int16, value = raw / 2^15, range [-1, 1 - 2^-15].
 * - om_q16: int32, Q15.16, value = raw / 2^16, range [-32768, 32768 - 2^-16].
 *
 * Conventions shared by every function (each "Numerics:" paragraph states the specifics):
 * - Rounding is to nearest with ties toward +infinity (add 2^(s-1), then arithmetic shift
 *   right by s). Arithmetic right shift of negative values is what GCC and Clang do on every
 *   target; it is implementation-defined in C99 and documented here as a requirement.
 * - Overflow never wraps: results saturate to the format's extremes.
 * - No left shift of a negative value is ever performed (undefined in C99): scaling up is
 *   done by multiplication.
 *
 * Quaternions follow om_types.h: Hamilton, scalar first, sensor-to-earth.
 */
#ifndef OM_FIX_H
#define OM_FIX_H

#include <stdint.h>
#include "om_types.h"

#ifdef __cplusplus
extern "C" {
#endif

typedef int32_t om_q31;
typedef int32_t om_q30;
typedef int16_t om_q15;
typedef int32_t om_q16;

#define OM_Q31_MAX ((om_q31)0x7FFFFFFF)
#define OM_Q31_MIN ((om_q31)(-0x7FFFFFFF - 1))
#define OM_Q30_ONE ((om_q30)0x40000000)
#define OM_Q15_MAX ((om_q15)0x7FFF)
#define OM_Q15_MIN ((om_q15)(-0x7FFF - 1))
#define OM_Q16_ONE ((om_q16)0x10000)

/** Integer Q constant from a literal, for compile-time use only (constant folding; the
 *  double arithmetic never reaches the object code): OM_FIX_CONST(0.5, 30) == 1 << 29. */
#define OM_FIX_CONST(x, frac)                                                      \
    ((int32_t)((x) * (double)(1LL << (frac)) + ((x) >= 0 ? 0.5 : -0.5)))

/** Vector of three Q30 components (unit vectors, rotation vectors in rad). */
typedef struct om_vec3_q30 { om_q30 x, y, z; } om_vec3_q30;
/** Quaternion, Q30 components (w, x, y, z), Hamilton, scalar first. */
typedef struct om_quat_q30 { om_q30 w, x, y, z; } om_quat_q30;

/** One IMU sample in fixed point: what om_calib_q31_apply() makes of int16 sensor counts,
 *  and what om_cgo_q31_update() takes. Bits of `has` as om_imu_sample (OM_HAS_*). */
typedef struct om_imu_sample_q31 {
    uint32_t t_us;         /**< timestamp, us, wraps mod 2^32 */
    uint8_t has;           /**< OM_HAS_* bits */
    int32_t gyro_q24[3];   /**< angular rate, sensor frame, rad/s, Q24 (+-128 rad/s) */
    int32_t acc_q16[3];    /**< specific force, sensor frame, m/s^2, Q16 */
    int32_t mag_q16[3];    /**< magnetic field, sensor frame, uT, Q16 (|m| < 16384 uT) */
} om_imu_sample_q31;

/* ---- saturation and basic arithmetic -------------------------------------- */

/** @brief Saturate a 64-bit value to int32.
 *  Numerics: exact inside [-2^31, 2^31-1], clamps outside. */
static inline int32_t om_sat32(int64_t a)
{
    return a > (int64_t)INT32_MAX ? INT32_MAX : (a < (int64_t)INT32_MIN ? INT32_MIN : (int32_t)a);
}

/** @brief Saturate a 32-bit value to int16.
 *  Numerics: exact inside [-2^15, 2^15-1], clamps outside. */
static inline int16_t om_sat16(int32_t a)
{
    return (int16_t)(a > 32767 ? 32767 : (a < -32768 ? -32768 : a));
}

/** @brief a + b, saturating (any common Q format: Q31, Q30, Q16).
 *  Numerics: 32-bit add with a 64-bit intermediate; exact unless the true sum leaves the
 *  int32 range, then it saturates to INT32_MAX / INT32_MIN. */
static inline int32_t om_q31_add_sat(int32_t a, int32_t b) { return om_sat32((int64_t)a + b); }

/** @brief a - b, saturating (any common Q format).
 *  Numerics: as om_q31_add_sat. */
static inline int32_t om_q31_sub_sat(int32_t a, int32_t b) { return om_sat32((int64_t)a - b); }

/** @brief Q31 x Q31 -> Q31 product, rounded, saturating.
 *  Numerics: full 62-bit product in a 64-bit accumulator, + 2^30, arithmetic shift right 31
 *  (round to nearest, ties up). The only overflow, (-1) x (-1), saturates to 0x7FFFFFFF.
 *  Error <= 2^-32 (half an LSB). */
static inline om_q31 om_q31_mul(om_q31 a, om_q31 b)
{
    return om_sat32(((int64_t)a * b + (1LL << 30)) >> 31);
}

/** @brief Q30 x Q30 -> Q30 product, rounded, saturating.
 *  Numerics: 64-bit accumulator, + 2^29, shift right 30; results outside [-2, 2)
 *  saturate. Error <= 2^-31. */
static inline om_q30 om_q30_mul(om_q30 a, om_q30 b)
{
    return om_sat32(((int64_t)a * b + (1LL << 29)) >> 30);
}

/** @brief Generic product (a * b) / 2^shift for any Qa x Qb -> Q(a+b-shift), rounded,
 *  saturating. shift in [1, 62].
 *  Numerics: 64-bit accumulator (the product of two int32 is exact in it), + 2^(shift-1),
 *  arithmetic shift right; saturates to int32. Error <= half an output LSB. */
static inline int32_t om_fix_mul_shift(int32_t a, int32_t b, unsigned shift)
{
    return om_sat32(((int64_t)a * b + (1LL << (shift - 1u))) >> shift);
}

/** @brief Q15 x Q15 -> Q15 product, rounded, saturating.
 *  Numerics: 32-bit accumulator (30-bit product), + 2^14, shift right 15; (-1)(-1)
 *  saturates to 0x7FFF. Error <= 2^-16. */
static inline om_q15 om_q15_mul(om_q15 a, om_q15 b)
{
    return om_sat16(((int32_t)a * b + (1 << 14)) >> 15);
}

/** @brief a + b in Q15, saturating.
 *  Numerics: 32-bit intermediate, exact unless outside [-1, 1 - 2^-15], then saturates. */
static inline om_q15 om_q15_add_sat(om_q15 a, om_q15 b) { return om_sat16((int32_t)a + b); }

/** @brief Q16 x Q16 -> Q16 product (Q15.16), rounded, saturating.
 *  Numerics: 64-bit accumulator, + 2^15, shift right 16; saturates to int32
 *  (|result| >= 32768 clamps). Error <= 2^-17. */
static inline om_q16 om_q16_mul(om_q16 a, om_q16 b)
{
    return om_sat32(((int64_t)a * b + (1LL << 15)) >> 16);
}

/** @brief Convert Q31 to Q15 (rounded, saturating: values rounding to 1.0 give 0x7FFF). */
static inline om_q15 om_q31_to_q15(om_q31 a)
{
    return om_sat16((int32_t)(((int64_t)a + (1 << 15)) >> 16));
}

/** @brief Convert Q15 to Q31 (exact). */
static inline om_q31 om_q15_to_q31(om_q15 a) { return (om_q31)a * 65536; }

/* ---- integer roots ---------------------------------------------------------- */

/** @brief Number of leading zero bits of a 64-bit value (64 for 0). */
unsigned om_fix_clz64(uint64_t a);

/**
 * @brief Reciprocal square root of a positive integer, as a Q30 mantissa and a shift:
 *        1/sqrt(s) = y * 2^-(*shift), with y in [2^30, 2^31] (i.e. 1.0 .. 2.0 in Q30).
 * Numerics: s is normalised by an even shift so its top 32 bits u lie in [2^30, 2^32)
 * (u/2^32 in [1/4, 1)); a 24-entry table gives 1/sqrt(u) to 2.8 %, three Newton steps
 * y <- y (3 - u y^2) / 2 in 64-bit unsigned accumulators bring it to < 2 LSB of Q30
 * (relative error < 2^-29; measured in test_fix). No overflow for any s > 0.
 * s == 0 returns y = 0, *shift = 0 (callers treat zero norm separately).
 */
uint32_t om_fix_rsqrt64(uint64_t s, unsigned *shift);

/** @brief floor(sqrt(s)) for a 64-bit unsigned s (exact, bit-by-bit, 32 iterations).
 *  Numerics: integer only, truncates (rounds toward zero); result < 2^32. */
uint32_t om_fix_isqrt64(uint64_t s);

/** @brief sqrt of a non-negative Q30 value, in Q30 (exact floor of the true root's Q30
 *  representation). Negative input gives 0.
 *  Numerics: isqrt of the Q60 value (raw * 2^30) in 64 bits; truncates; result < 2^31. */
om_q30 om_q30_sqrt(om_q30 a);

/** @brief 1/sqrt(a) of a positive Q30 value, in Q16 (range clamps at 32767.99...).
 *  a <= 0 saturates to INT32_MAX.
 *  Numerics: om_fix_rsqrt64 of raw; relative error < 2^-28 before the final rounding
 *  to Q16 (ties up). */
om_q16 om_q30_rsqrt_q16(om_q30 a);

/* ---- vectors ------------------------------------------------------------------ */

/**
 * @brief Unit vector of an integer 3-vector of any scale (sensor counts, Q products),
 *        in Q30. Returns OM_E_DEGENERATE (and leaves *out untouched) for the zero vector.
 * Numerics: sum of squares in a 64-bit unsigned accumulator (each square < 2^62 and the
 * sum of three < 3*2^62 < 2^64: no overflow for any int32 input, INT32_MIN included);
 * om_fix_rsqrt64; each component v * y shifted with rounding (ties up) and saturated to
 * [-1, 1] in Q30. Component error < 3 LSB of Q30.
 */
om_status om_v3_q30_normalize(const int32_t v[3], om_vec3_q30 *out) OM_WARN_UNUSED;

/** @brief Cross product a x b of Q30 vectors, Q30, rounded, saturating.
 *  Numerics: each component a difference of two 60-bit products in a 64-bit accumulator,
 *  rounded (ties up) and shifted by 30; |result| < 2 saturates. */
void om_v3_q30_cross(const om_vec3_q30 *a, const om_vec3_q30 *b, om_vec3_q30 *out);

/** @brief Dot product of Q30 vectors, Q30, rounded, saturating.
 *  Numerics: three 60-bit products summed in 64 bits (< 2^62.6, no overflow), rounded. */
om_q30 om_v3_q30_dot(const om_vec3_q30 *a, const om_vec3_q30 *b);

/* ---- small angles --------------------------------------------------------------- */

/** @brief sin(x) and cos(x) for |x| <= 0.5 rad, x in Q30 rad, results in Q30.
 *  Numerics: odd/even Taylor series to x^9 / x^8 in Horner form with Q30 products
 *  (64-bit accumulators, rounded); truncation error < 2^-31 at |x| = 0.5, arithmetic error
 *  < 8 LSB. |x| > 0.5 is clamped to +-0.5 (documented range; not a general sin/cos). */
void om_q30_sincos_small(om_q30 x, om_q30 *s, om_q30 *c);

/**
 * @brief Quaternion of a small rotation vector theta (rad, Q30), the exact exponential map
 *        exp(theta/2) evaluated by series: w = cos(|theta|/2), v = theta sin(|theta|/2)/|theta|.
 * |theta| in (0.5, 2.83] is halved (up to 3 times) and the result squared back.
 * Numerics: with t2 = |theta|^2 (Q30), w = 1 - t2/8 + t2^2/384 - t2^3/46080 and
 * v/theta = 1/2 - t2/48 + t2^2/3840 - t2^3/645120: series error < 2^-32 for |theta| <= 0.5
 * rad (the integrator's range; larger vectors are scaled into it by the caller or
 * saturated), arithmetic error a few LSB of Q30. Result is unit to < 2^-28.
 */
void om_quat_q30_from_rotvec_small(const om_vec3_q30 *theta, om_quat_q30 *out);

/* ---- quaternions (Q30) ------------------------------------------------------------ */

/* Quaternions and vectors go by pointer: 12- and 16-byte structs passed by value cost
 * memcpy calls on RV32 (ilp32 passes them by reference) and code on Cortex-M0+. Outputs
 * may alias inputs. */

static inline void om_quat_q30_identity(om_quat_q30 *q)
{
    q->w = OM_Q30_ONE; q->x = 0; q->y = 0; q->z = 0;
}

/** @brief Conjugate in place (exact; -(-2.0) saturates to 2 - 2^-30). */
void om_quat_q30_conj(om_quat_q30 *q);

/** @brief Hamilton product a (x) b, Q30.
 *  Numerics: each component sums four 60-bit products in a 64-bit accumulator (|sum| <
 *  2^62 for components in [-2, 2): no overflow), + 2^29, shift right 30 (ties up),
 *  saturate. Error <= 0.5 LSB of Q30 per component. */
void om_quat_q30_mul(const om_quat_q30 *a, const om_quat_q30 *b, om_quat_q30 *out);

/** @brief Normalise q in place; the zero quaternion becomes the identity.
 *  Numerics: squares summed in 64 bits after a 2-bit pre-shift (Q58, no overflow for any
 *  input), om_fix_rsqrt64, components rounded to Q30 and saturated to [-1, 1]. Result
 *  norm within 2^-27 of 1. */
void om_quat_q30_normalize(om_quat_q30 *q);

/** @brief Rotate v (any Q format F, |v| <= 2^30 in raw units, e.g. a unit vector in Q30,
 *  so that t = 2 u x v fits in int32) from sensor
 *  to earth: q (x) v (x) q*, result in the same format F.
 *  Numerics: v' = v + 2w (u x v) + 2 u x (u x v) with 64-bit accumulators; intermediate
 *  t = 2 u x v rounded to F, final sum rounded and saturated to int32. q should be unit
 *  (Q30); the error is then a few LSB of F. */
void om_quat_q30_rotate(const om_quat_q30 *q, const int32_t v[3], int32_t out[3]);

/** @brief Rotate v from earth to sensor: q* (x) v (x) q. Numerics as om_quat_q30_rotate. */
void om_quat_q30_rotate_inv(const om_quat_q30 *q, const int32_t v[3], int32_t out[3]);

/** @brief Integrate a body rotation vector theta = omega dt (rad, Q30) in place:
 *         q <- q (x) exp(theta/2), normalised.
 *  Numerics: om_quat_q30_from_rotvec_small (|theta| clamped to 0.5 rad per step), Q30
 *  product, om_quat_q30_normalize. Per-step error a few LSB of Q30 (~1e-8 rad). */
void om_quat_q30_integrate(om_quat_q30 *q, const om_vec3_q30 *theta);

/** @brief Rotation angle between two Q30 attitudes, as 1 - |a . b| in Q30 (monotone in the
 *  angle: 1 - cos(angle/2)); cheap closeness test without trigonometry.
 *  Numerics: 64-bit dot product, rounded; exact zero for equal inputs. */
om_q30 om_quat_q30_one_minus_absdot(const om_quat_q30 *a, const om_quat_q30 *b);

#ifdef __cplusplus
}
#endif
#endif /* OM_FIX_H */
