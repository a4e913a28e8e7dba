/**
 * @file om_math.h
 * @brief Vectors, quaternions, 3x3 matrices and attitude conversions
 *        (quaternion <-> rotation matrix <-> ZYX Euler <-> MRP <-> rotation vector).
 *
 * Conventions are those of om_types.h: Hamilton quaternions, scalar first, rotating
 * sensor vectors into the earth frame; R = om_quat_to_mat(q) is sensor-to-earth.
 * Euler angles are ZYX (yaw psi about earth z, then pitch theta, then roll phi):
 * R = Rz(yaw) Ry(pitch) Rx(roll).
 *
 * Small hot operations are static inline so that filters compiled in one translation
 * unit pay no call overhead; the others live in om_math.c. No function here can divide
 * by zero: normalisations of (near-)zero or non-finite input return a documented value.
 */
#ifndef OM_MATH_H
#define OM_MATH_H

#include "om_types.h"
#if !OM_FREESTANDING
#include <math.h>
#endif

#ifdef __cplusplus
extern "C" {
#endif

/* ---- the library's own float kernels ---------------------------------------
 * sin, cos, atan2, asin, acos, exp, log and floor in float without libm, for firmware that
 * links no libm or wants the smaller total: Cephes polynomials (Moshier 1989) with Cody-Waite
 * argument reduction, 1.4 KB on Cortex-M4F for the lot against 3.4-6.2 KB of newlib's (its
 * sinf/cosf reduction alone carries a 792-byte table), and no errno. Errors against double
 * libm (test_math, dense sweeps): sin/cos 1.6 ulp on [-8, 8], 2 ulp + 3e-11 up to |x| = 6400,
 * 1e-6 absolute below 65536 and within ulp(x) beyond (10^4 turns: no angle of use); atan2 3.0 ulp
 * (every octant, magnitudes 1e-30..1e30), asin/acos 3.6 ulp, exp 1.0 ulp (results below
 * FLT_MIN flushed to 0), log 0.8 ulp. NaN gives NaN; zeros and infinities as C's functions.
 * OM_OWN_FLOAT_MATH=1 makes them the om_sin ... om_floor of a float build (default: libm,
 * except in a freestanding build, which has none; `make size` shows both, `make test` runs
 * the C unit tests with both and freestanding). */
float om_sinf(float x);
float om_cosf(float x);
float om_atan2f(float y, float x);
float om_asinf(float x);
float om_acosf(float x);
float om_expf(float x);
float om_logf(float x);
float om_floorf(float x);
/** Correctly rounded square root (bit by bit on the significand, as fdlibm's e_sqrtf): the
 *  om_sqrt of a float build on a core without a single-precision FPU that has no libm. */
float om_sqrtf(float x);

#ifndef OM_OWN_FLOAT_MATH
#define OM_OWN_FLOAT_MATH OM_FREESTANDING /* without libm headers there is no other choice */
#endif
#if OM_FREESTANDING && (OM_REAL_IS_DOUBLE || !OM_OWN_FLOAT_MATH)
#error "a freestanding build (no libm) is float with OM_OWN_FLOAT_MATH=1"
#endif

/* ---- scalar wrappers (float or double by om_real) ------------------------ */
#if OM_REAL_IS_DOUBLE
#define om_sqrt sqrt
#define om_sin sin
#define om_cos cos
#define om_tan tan
#define om_atan2 atan2
#define om_asin asin
#define om_acos acos
#define om_fabs fabs
#define om_exp exp
#define om_log log
#define om_floor floor
#else
#if defined(__GNUC__) && defined(__ARM_FP) && (__ARM_FP & 4)
/* A core with a single-precision FPU (Cortex-M4F, M7, M33): the square root is the VSQRT
 * instruction itself. sqrtf() must also set errno for a negative argument, so without
 * -fno-math-errno GCC emits VSQRT, a NaN test and a call to libm's sqrtf at every call site
 * (~16 bytes each, 256 bytes in the CGO) and links sqrtf. The library never reads errno, and
 * the result is the same (NaN for x < 0), whatever flags the firmware is built with. */
static inline float om_sqrt(float x)
{
    float r;
    __asm__("vsqrt.f32 %0, %1" : "=t"(r) : "t"(x));
    return r;
}
#elif OM_FREESTANDING
#define om_sqrt om_sqrtf
#else
#define om_sqrt sqrtf
#endif
#if OM_OWN_FLOAT_MATH
#define om_sin om_sinf
#define om_cos om_cosf
#define om_atan2 om_atan2f
#define om_asin om_asinf
#define om_acos om_acosf
#define om_exp om_expf
#define om_log om_logf
#define om_floor om_floorf
#else
#define om_sin sinf
#define om_cos cosf
#define om_atan2 atan2f
#define om_asin asinf
#define om_acos acosf
#define om_exp expf
#define om_log logf
#define om_floor floorf
#endif
#if OM_FREESTANDING
#define om_fabs __builtin_fabsf /* a bit operation, no library call */
#else
#define om_tan tanf
#define om_fabs fabsf
#endif
#endif

/** Finite test that survives any optimisation level (no -ffast-math here): a - a is 0 for
 *  every finite a and NaN for NaN and +-inf, so one subtraction and one comparison (small
 *  enough that -Os inlines it instead of keeping an out-of-line copy per file). */
static inline int om_isfinite(om_real a) { return a - a == OM_R(0.0); }

static inline om_real om_clamp(om_real a, om_real lo, om_real hi)
{
    return a < lo ? lo : (a > hi ? hi : a);
}

/* ---- vectors ------------------------------------------------------------- */
static inline om_vec3 om_v3(om_real x, om_real y, om_real z)
{
    om_vec3 v; v.x = x; v.y = y; v.z = z; return v;
}
static inline om_vec3 om_v3_add(om_vec3 a, om_vec3 b) { return om_v3(a.x + b.x, a.y + b.y, a.z + b.z); }
static inline om_vec3 om_v3_sub(om_vec3 a, om_vec3 b) { return om_v3(a.x - b.x, a.y - b.y, a.z - b.z); }
static inline om_vec3 om_v3_scale(om_vec3 a, om_real s) { return om_v3(a.x * s, a.y * s, a.z * s); }
static inline om_real om_v3_dot(om_vec3 a, om_vec3 b) { return a.x * b.x + a.y * b.y + a.z * b.z; }
static inline om_vec3 om_v3_cross(om_vec3 a, om_vec3 b)
{
    return om_v3(a.y * b.z - a.z * b.y, a.z * b.x - a.x * b.z, a.x * b.y - a.y * b.x);
}
static inline om_real om_v3_norm(om_vec3 a) { return om_sqrt(om_v3_dot(a, a)); }
static inline int om_v3_isfinite(om_vec3 a)
{
    return om_isfinite(a.x) && om_isfinite(a.y) && om_isfinite(a.z);
}
/** Unit vector along a; returns OM_E_DEGENERATE and leaves *out untouched when a is
 *  non-finite or its norm is below min_norm (>= 0). */
om_status om_v3_normalize(om_vec3 a, om_real min_norm, om_vec3 *out) OM_WARN_UNUSED;

/* ---- quaternions --------------------------------------------------------- */
static inline om_quat om_q(om_real w, om_real x, om_real y, om_real z)
{
    om_quat q; q.w = w; q.x = x; q.y = y; q.z = z; return q;
}
static inline om_quat om_quat_identity(void) { return om_q(OM_R(1.0), OM_R(0.0), OM_R(0.0), OM_R(0.0)); }
/** Hamilton product a (x) b. */
static inline om_quat om_quat_mul(om_quat a, om_quat b)
{
    return om_q(a.w * b.w - a.x * b.x - a.y * b.y - a.z * b.z,
                a.w * b.x + a.x * b.w + a.y * b.z - a.z * b.y,
                a.w * b.y - a.x * b.z + a.y * b.w + a.z * b.x,
                a.w * b.z + a.x * b.y - a.y * b.x + a.z * b.w);
}
static inline om_quat om_quat_conj(om_quat q) { return om_q(q.w, -q.x, -q.y, -q.z); }
static inline om_real om_quat_dot(om_quat a, om_quat b) { return a.w * b.w + a.x * b.x + a.y * b.y + a.z * b.z; }
static inline om_real om_quat_norm(om_quat q) { return om_sqrt(om_quat_dot(q, q)); }
static inline int om_quat_isfinite(om_quat q)
{
    return om_isfinite(q.w) && om_isfinite(q.x) && om_isfinite(q.y) && om_isfinite(q.z);
}
/** Rotate a sensor vector into the earth frame: q (x) v (x) q*. */
static inline om_vec3 om_quat_rotate(om_quat q, om_vec3 v)
{
    /* v' = v + 2 w (u x v) + 2 u x (u x v), u = vector part */
    om_vec3 u = om_v3(q.x, q.y, q.z);
    om_vec3 t = om_v3_scale(om_v3_cross(u, v), OM_R(2.0));
    return om_v3_add(om_v3_add(v, om_v3_scale(t, q.w)), om_v3_cross(u, t));
}
/** Rotate an earth vector into the sensor frame: q* (x) v (x) q. */
static inline om_vec3 om_quat_rotate_inv(om_quat q, om_vec3 v) { return om_quat_rotate(om_quat_conj(q), v); }

/** Unit quaternion; a zero, tiny or non-finite input gives the identity. */
om_quat om_quat_normalize(om_quat q);
/** Same sign convention everywhere: returns q or -q, whichever has w >= 0. */
om_quat om_quat_canonical(om_quat q);
/** Rotation angle between two attitudes, rad, in [0, pi]: 2 atan2(|dv|, |dw|). */
om_real om_quat_angle(om_quat a, om_quat b);
/** Quaternion of a rotation vector (axis * angle, rad): exact exponential map. */
om_quat om_quat_from_rotvec(om_vec3 rv);
/** Rotation vector (axis * angle, rad, angle in [0, pi]) of a unit quaternion. */
om_vec3 om_quat_to_rotvec(om_quat q);
/** Integrate a body-frame angular rate over dt: q (x) exp(omega dt / 2), normalised. */
om_quat om_quat_integrate(om_quat q, om_vec3 omega_rad_s, om_real dt_s);
/** Normalised linear interpolation helper used by tests and resamplers: slerp(a, b, t). */
om_quat om_quat_slerp(om_quat a, om_quat b, om_real t);

/* ---- 3x3 matrices (row-major) -------------------------------------------- */
om_mat3 om_mat3_identity(void);
om_mat3 om_mat3_mul(const om_mat3 *a, const om_mat3 *b);
om_mat3 om_mat3_transpose(const om_mat3 *a);
om_vec3 om_mat3_mul_vec(const om_mat3 *a, om_vec3 v);
/** Cross-product matrix [v]x with [v]x w = v x w (the usual sign; see om_paper_* for eq. 3's). */
om_mat3 om_mat3_skew(om_vec3 v);
om_real om_mat3_det(const om_mat3 *a);

/* ---- conversions ---------------------------------------------------------- */
/** Sensor-to-earth rotation matrix of q (q need not be exactly unit: it is normalised). */
om_mat3 om_quat_to_mat(om_quat q);
/** Quaternion of a rotation matrix (Shepperd's method, stable at 180 deg); w >= 0. */
om_quat om_quat_from_mat(const om_mat3 *r);
/** ZYX Euler angles, rad: roll in (-pi, pi], pitch in [-pi/2, pi/2], yaw in (-pi, pi].
 *  At gimbal lock (|pitch| = 90 deg) roll is set to 0 and yaw carries the rotation. */
void om_quat_to_euler(om_quat q, om_real *roll, om_real *pitch, om_real *yaw);
om_quat om_quat_from_euler(om_real roll, om_real pitch, om_real yaw);
/** Modified Rodrigues parameters p = v / (1 + w) of the w >= 0 representative (|p| <= 1). */
om_vec3 om_quat_to_mrp(om_quat q);
om_quat om_quat_from_mrp(om_vec3 p);

/* ---- earth frames ---------------------------------------------------------- */
/** Re-express a sensor-to-NED attitude in `frame` (identity for NED). */
om_quat om_quat_from_ned(om_quat q_ned, om_frame frame);
/** Re-express a sensor-to-`frame` attitude as sensor-to-NED. */
om_quat om_quat_to_ned(om_quat q_frame, om_frame frame);

/**
 * Attitude from one accelerometer (and optionally one magnetometer) reading, NED.
 * The accelerometer gives down = -a/|a|; with mag, east = down x m and north = east x down
 * (TRIAD with gravity as the trusted vector, so the magnetometer only sets heading), computed
 * as ZYX half angles: roll and pitch from down, yaw from the levelled field (no atan2).
 * @param acc_m_s2 specific force (any unit), @param mag  field or NULL for yaw = 0
 * @return OM_OK, OM_E_DEGENERATE for zero/non-finite acc, or mag parallel to gravity
 *         (then *q_ned is the acc-only attitude and OM_PARTIAL is returned).
 */
om_status om_quat_from_acc_mag(om_vec3 acc_m_s2, const om_vec3 *mag, om_quat *q_ned) OM_WARN_UNUSED;

/* ---- the paper's vector-first form (its eqs. 2-3) -------------------------- */
/** The paper writes q = (q_vec, q_w). For a Hamilton scalar-first sensor-to-earth q,
 *  om_quat_to_paper gives qbar = {x, y, z, w}; then the paper's eq. 2 evaluated with its
 *  eq. 3 skew matrix (as printed) equals om_quat_to_mat(q). Tested in test_math. */
void om_quat_to_paper(om_quat q, om_real qbar[4]);
om_quat om_quat_from_paper(const om_real qbar[4]);
/** Eq. 2: A = (qw^2 - |q|^2) I + 2 q q^T - 2 qw [q x], with eq. 3's [v x]. */
om_mat3 om_paper_attitude_matrix(const om_real qbar[4]);

#ifdef __cplusplus
}
#endif
#endif /* OM_MATH_H */
