/**
 * @file om_attobs.h
 * @brief Shared vector-measurement model of the attitude filters (MEKF, USQUE, particle
 *        filter): gravity and earth-field references in NED, the physical gates, the
 *        heading-only magnetometer observation, measurement noise, chi-square NIS test.
 *
 * Everything here is a pure function of its arguments except the small learned-field
 * struct (om_attobs_field), which the filter owns and updates with om_attobs_field_learn().
 *
 * Conventions (om_types.h): q is sensor-to-NED, R = om_quat_to_mat(q), v_ned = R v_sensor.
 *
 * Gravity. At rest the accelerometer reads the specific force R^T (0, 0, -g): the "up"
 * direction. Measurement: u = a/|a| (unit, sensor frame), prediction v = R^T (0,0,-1)
 * (om_attobs_up()). For the body-frame small-angle error of the MEKF/USQUE
 * (q_true = q_est (x) dq(dtheta), Markley 2003 eq. 8/Crassidis & Markley 2003 eq. 14)
 *     u = v + [v x] dtheta + noise,   H_att = [v x]          (om_mat3_skew(v))
 * The component of u along v carries no attitude information; om_attobs_acc_basis() gives
 * two unit vectors e1, e2 orthogonal to v so that a filter can use the two informative
 * scalar components z_i = e_i . (u - v), H_i = (e_i x v)^T (sequential scalar updates with
 * isotropic noise are then exactly the 3-vector update).
 *
 * Earth field. NED reference (B cos(dip), 0, B sin(dip)), dip > 0 when the field points
 * down. Magnitude B and dip are learned online (om_attobs_field) from accepted readings.
 *
 * Heading-only magnetometer. The reading is levelled with the current attitude,
 * m_ned = R m, and only its horizontal direction is used, as a yaw (heading) measurement
 * about the earth vertical (om_attobs_mag_heading()):
 *     y = -atan2(m_ned.E, m_ned.N)   (the earth-frame yaw correction, rad),
 *     h(dtheta) = d . dtheta with d = R^T (0,0,1) (earth down expressed in the sensor frame).
 * A filter that wants no tilt corruption from a disturbed field must also keep the gain
 * on the vertical: om_attobs_project_vertical() removes the horizontal (tilt) part of a
 * body-frame attitude correction. With that, a magnetometer can only ever move heading
 * (and, through the cross-covariance, the gyro bias).
 *
 * Gates (all return OM_ATTOBS_* flags; 0 = reading usable):
 * - invalid: non-finite or zero-norm vector;
 * - linear acceleration: ||a| - g| > acc_gate_m_s2;
 * - magnetic disturbance, once the learned field is the mean of OM_ATTOBS_WARMUP readings
 *   (all readings are learned until then). Per channel c (relative norm (|m| - B)/B, and dip -
 *   learned dip in rad) with tolerance tol_c (mag_norm_gate, mag_dip_gate_rad), a reading is
 *   refused if
 *   (a) |c| > max(tol_c, K s): noise cannot explain its deviation (K = OM_ATTOBS_NOISE_K), or
 *   (b) the average A_c of the recent deviations has |A_c| > tol_c and |A_c| > K s/sqrt(n):
 *       a persistent disturbance, even one smaller than a single reading's noise (n =
 *       n_learned: the learned field is itself off by ~s/sqrt(n)).
 *   s is the per-reading noise of |m|/B, estimated online (om_attobs_field.noise_rel): for
 *   isotropic white noise sigma per axis both |m|/B and the dip carry noise sigma/B. A is an
 *   EMA of weight 1 while K s <= tol (A is the reading: a quiet sensor is gated on each reading
 *   against the tolerance, as without the noise estimate), else of weight a = 2 r^2/(1 + r^2),
 *   r = tol/(K s), which makes A's own noise s sqrt(a/(2 - a)) = tol/K. Without this a noisy or
 *   fast-sampled magnetometer (the same noise density gives sqrt(rate) more noise per
 *   reading) had most readings refused for noise, and the heading drifted;
 * - innovation test: NIS = y^T S^-1 y > threshold (om_attobs_nis_scalar / _nis2, OM_CHI2_*).
 *
 * Measurement noise from the sensor specification: a white noise std sigma on each axis of
 * a vector of norm n gives a unit-vector direction noise std sigma/n per axis. The
 * accelerometer variance is also inflated by the measured linear acceleration,
 * var = (sigma_acc^2 + acc_adapt * (|a| - g)^2) / |a|^2 (adaptive R).
 */
#ifndef OM_ATTOBS_H
#define OM_ATTOBS_H

#include "om_types.h"
#include "om_math.h"

#ifdef __cplusplus
extern "C" {
#endif

/* ---- flags of one observation (OR-ed; 0 = usable) -------------------------- */
#define OM_ATTOBS_INVALID   0x01u  /**< non-finite or zero-norm reading */
#define OM_ATTOBS_ACC_GATE  0x02u  /**< ||a| - g| too large: linear acceleration */
#define OM_ATTOBS_MAG_NORM  0x04u  /**< |m| far from the learned field magnitude */
#define OM_ATTOBS_MAG_DIP   0x08u  /**< dip angle far from the learned dip */
#define OM_ATTOBS_NIS       0x10u  /**< innovation failed the chi-square test */
#define OM_ATTOBS_DEGEN     0x20u  /**< horizontal field too weak for a heading (field ~ vertical) */

/* ---- chi-square thresholds, P(chi2_k > x) = 1 - p ----------------------------- */
#define OM_CHI2_1DOF_99  OM_R(6.635)
#define OM_CHI2_1DOF_999 OM_R(10.828)
#define OM_CHI2_2DOF_99  OM_R(9.210)
#define OM_CHI2_2DOF_999 OM_R(13.816)
#define OM_CHI2_3DOF_99  OM_R(11.345)
#define OM_CHI2_3DOF_999 OM_R(16.266)

/** Measurement-model configuration (copied into each filter's config). */
typedef struct om_attobs_config {
    om_real gravity_m_s2;      /**< local gravity, m/s^2 (default 9.80665) */
    om_real sigma_acc_m_s2;    /**< accelerometer noise std per axis and sample, m/s^2 (> 0) */
    om_real acc_adapt;         /**< adaptive-R factor on (|a|-g)^2, dimensionless (>= 0) */
    om_real acc_gate_m_s2;     /**< linear-acceleration gate on ||a| - g|, m/s^2 (> 0) */
    om_real sigma_mag_ut;      /**< magnetometer noise std per axis and sample, uT (> 0) */
    om_real mag_norm_gate;     /**< relative gate on ||m| - B| / B (> 0) */
    om_real mag_dip_gate_rad;  /**< gate on |dip - learned dip|, rad (> 0) */
    om_real field_tau_s;       /**< time constant of the field learning, s (> 0) */
    om_real heading_min_ut;    /**< smallest usable horizontal field, uT (> 0) */
    om_real mag_noise_dt_s;    /**< reading interval sigma_mag_ut refers to, s (>= 0; 0 = sigma_mag_ut
                                    per reading at any rate): a reading dt after the previous one
                                    has variance sigma_mag^2 mag_noise_dt_s / dt, a noise density
                                    (om_attobs_mag_var_scale) */
    om_real field_confirm_s;   /**< a young field (learned from less than field_tau_s of readings)
                                    whose dip every reading has contradicted for this long, with
                                    the magnitude agreeing, was referred to a wrong vertical (a
                                    start in motion): it is learned again, s (>= 0; 0 = never) */
} om_attobs_config;

/** Defaults: a consumer MEMS IMU (about 0.02 m/s^2 and 0.3 uT per sample) with gates
 *  sized for ~10% magnitude / 4 deg dip disturbances. */
#define OM_ATTOBS_CONFIG_DEFAULT                                                      \
    {                                                                                 \
        OM_GRAVITY_M_S2, OM_R(0.5), OM_R(1.0), OM_R(2.0), OM_R(1.0), OM_R(0.10),    \
            OM_R(0.07), OM_R(20.0), OM_R(2.0), OM_R(0.0), OM_R(3.0)                    \
    }

/** Validate a measurement configuration: OM_OK or OM_E_ARG (NULL, non-finite, out of range). */
om_status om_attobs_config_check(const om_attobs_config *cfg) OM_WARN_UNUSED;

/** Gate widening in units of the estimated per-reading noise (Gaussian 4 sigma: a clean
 *  reading is refused for noise with probability 6e-5). */
#define OM_ATTOBS_NOISE_K OM_R(4.0)

/** The magnetometer gates start once the learned field is the mean of this many readings
 *  (all accepted until then), so that the field and the noise estimate are known first. */
#define OM_ATTOBS_WARMUP OM_R(32.0)

/** Learned earth field (filter-owned). Zero-initialise or call om_attobs_field_reset(). */
typedef struct om_attobs_field {
    om_real norm_ut;    /**< learned magnitude B, uT */
    om_real dip_rad;    /**< learned dip, rad (> 0: field points down) */
    om_real age_s;      /**< seconds of accepted readings learned, at most field_tau_s (0 = nothing learned) */
    om_real dist_s;     /**< seconds of the current uninterrupted, steady disturbance */
    om_real dist_ut;    /**< |m| of that disturbance's first reading (its steadiness reference), uT */
    om_real last_ut;    /**< |m| of the previous valid reading, uT (0 = none) */
    om_real noise_rel;  /**< per-reading noise of |m| / B, estimated (see OM_ATTOBS_NOISE_K) */
    om_real avg[2];     /**< averaged (|m| - B)/B and dip - learned dip (rad) of recent readings */
    om_real n_learned;  /**< readings learned since the field was (re)started; > 0 iff a field is set */
} om_attobs_field;

void om_attobs_field_reset(om_attobs_field *fld);
/** 1 once a field has been learned (gates active). */
int om_attobs_field_valid(const om_attobs_field *fld);

/** A checked unit-vector reading. */
typedef struct om_attobs_vec {
    om_vec3 u;      /**< unit vector, sensor frame */
    om_real norm;   /**< |reading| in its unit */
    om_real var;    /**< variance of each component of u (isotropic), dimensionless */
} om_attobs_vec;

/* ---- references and predictions ------------------------------------------- */
/** Up direction (unit) in the sensor frame, R^T (0,0,-1): the accelerometer prediction. */
om_vec3 om_attobs_up(om_quat q_ned);
/** Unit earth-field reference in NED, (cos dip, 0, sin dip), from the learned dip
 *  (dip = 0 while nothing is learned). */
om_vec3 om_attobs_mag_ref(const om_attobs_field *fld);
/** Dip angle of a field reading given the up direction in the same frame, rad:
 *  asin(-m.up/|m|) (positive: field points down). m must be non-zero. */
om_real om_attobs_dip(om_vec3 m, om_vec3 up);

/* ---- readings and gates ----------------------------------------------------- */
/** 1 when a reading is usable as a direction (finite, 1e-6 < norm < 1e6, the validity test
 *  of om_attobs_acc/om_attobs_mag), without computing its norm. */
int om_attobs_valid(om_vec3 v);
/** Check an accelerometer reading (valid = finite with 1e-6 < norm < 1e6). Fills *out when the
 *  vector is valid (even if gated).
 *  @return 0 (usable) or OM_ATTOBS_INVALID / OM_ATTOBS_ACC_GATE. */
uint32_t om_attobs_acc(const om_attobs_config *cfg, om_vec3 acc_m_s2, om_attobs_vec *out);

/** Check a magnetometer reading against the learned field. up = estimated up direction in
 *  the sensor frame (om_attobs_up of the current attitude). Fills *out and *dip_rad when the
 *  vector is valid. Before any field is learned only validity is checked.
 *  @return 0 or OM_ATTOBS_INVALID / OM_ATTOBS_MAG_NORM / OM_ATTOBS_MAG_DIP. */
uint32_t om_attobs_mag(const om_attobs_config *cfg, const om_attobs_field *fld, om_vec3 mag_ut,
                       om_vec3 up, om_attobs_vec *out, om_real *dip_rad);

/** Learn the field from a reading checked by om_attobs_mag. flags = its result. A usable
 *  reading moves B and dip towards the measured values with time constant field_tau_s
 *  (the first sets them; learning is fast while age_s < field_tau_s); a gated one only
 *  accumulates dist_s. dt_s = time since the previous magnetometer reading.
 *  Every valid reading, gated or not, also updates the averages A (see the gates) and the
 *  noise estimate noise_rel: from disjoint pairs of consecutive readings, sqrt(pi)/2 times the
 *  mean of |(|m_k| - |m_k-1|)| / B (the difference of two readings with white noise sigma has
 *  mean absolute value 2 sigma/sqrt(pi); a disturbance, a slow departure of the field, barely
 *  moves it), a running mean over the first pairs and then an EMA over 32 pairs; each
 *  difference is clipped to max(5 noise_rel, mag_norm_gate) first, so the step at the onset
 *  of a disturbance does not count as noise.
 *  relearn_s > 0: a steady disturbance that lasts longer than relearn_s (counted in the
 *  dt_s passed) is accepted as the new field (re-learned from scratch); 0 = never. Steady:
 *  every gated reading's magnitude within 2 max(mag_norm_gate, 5 noise_rel) of the first
 *  one's, relative; a reading outside starts the count again from itself. An earth-fixed
 *  field has one magnitude in every attitude: a lasting change of the site's field passes, a
 *  magnet carried with the sensor (its magnitude changes as the sensor turns) or a moving one
 *  does not. At rest every disturbance is steady, so the filters pass dt_s = 0 for a gated
 *  reading while they detect a rest: that time does not count (nor towards field_confirm_s).
 *  cfg->field_confirm_s > 0: a field that is still young (age_s < field_tau_s) and that every
 *  reading has contradicted for longer than field_confirm_s is learned again from a reading
 *  whose magnitude agrees with it and whose dip does not. The dip is measured against the
 *  estimated vertical, the magnitude is not: a dip-only disagreement is the signature of a
 *  field learned while the vertical was wrong (a filter started or restarted while the device
 *  accelerated), not of a magnetic disturbance, which changes the magnitude too. A mature
 *  field is only re-learned through relearn_s.
 *  @return OM_ATTOBS_FIELD_RESTART when that happened, else 0. */
uint32_t om_attobs_field_learn(om_attobs_field *fld, const om_attobs_config *cfg, uint32_t flags,
                               om_real norm_ut, om_real dip_rad, om_real dt_s, om_real relearn_s);

/** om_attobs_field_learn() result: a young field was learned again from this reading
 *  (field_confirm_s): the vertical it was referred to was wrong, and so was any heading
 *  taken from it; the filter should take its heading afresh. */
#define OM_ATTOBS_FIELD_RESTART 0x1u

/* ---- heading-only magnetometer observation ------------------------------ */
typedef struct om_attobs_heading {
    om_real y_rad;    /**< innovation: earth-frame yaw correction -atan2(m_E, m_N), (-pi, pi] */
    om_vec3 h;        /**< H for a body-frame small-angle error: R^T (0,0,1) (unit) */
    om_real var_rad2; /**< measurement variance of y, rad^2 */
} om_attobs_heading;

/** Heading observation of a (checked) magnetometer reading at attitude q_ned.
 *  var = noise_scale sigma_mag^2/|m_h|^2 + tan(dip)^2 tilt_var_rad2 (tilt uncertainty leaks
 *  into the levelled heading through the vertical field; pass 0 to ignore). noise_scale:
 *  om_attobs_mag_var_scale() of the reading's interval, or 1 (sigma_mag per reading).
 *  @return OM_OK, OM_E_ARG (NULL), OM_E_DEGENERATE (|m_h| < heading_min_ut or non-finite;
 *          *out untouched). */
om_status om_attobs_mag_heading(const om_attobs_config *cfg, om_quat q_ned, om_vec3 mag_ut,
                                om_real tilt_var_rad2, om_real noise_scale, om_attobs_heading *out) OM_WARN_UNUSED;

/** Scale of the magnetometer noise variance for a reading dt_s after the previous one:
 *  mag_noise_dt_s / min(dt_s, max_dt_s) (1 when mag_noise_dt_s or dt_s is 0: per-reading
 *  noise, or no interval known). max_dt_s: the filter's largest accepted time step, so a
 *  reading after a gap is not worth more than one after max_dt.
 *  Why: the filters treat readings as independent, so with a per-reading sigma the heading
 *  information per second, and with it the heading time constant, would grow with the
 *  magnetometer's rate; the effective noise of a real magnetometer (calibration residuals,
 *  disturbances, latency) is correlated over far longer than a sample, so its information
 *  per second does not grow with the rate. sigma^2 mag_noise_dt_s is then a density, and a
 *  filter tuned at one rate behaves the same at any other. */
static inline om_real om_attobs_mag_var_scale(const om_attobs_config *cfg, om_real dt_s, om_real max_dt_s)
{
    om_real dt = dt_s < max_dt_s ? dt_s : max_dt_s;
    return cfg->mag_noise_dt_s > OM_R(0.0) && dt > OM_R(0.0) ? cfg->mag_noise_dt_s / dt : OM_R(1.0);
}

/** Gain of the filters' accelerometer low-pass (time constant tau_s), started as a running
 *  mean: while it is younger than tau_s its time constant is its age *age_s (seconds
 *  averaged; 0: it holds one reading, counted as one interval dt_s), so its first reading
 *  weighs 1/n after n readings instead of e^(-t/tau_s). Why: a first reading taken while
 *  the device accelerates (a start in motion) would otherwise hold the tilt wrong for
 *  seconds (67 % of its weight after 1 s at tau 2.5 s). Advances *age_s (to at most
 *  tau_s + dt_s) and returns dt_s / (min(age, tau_s) + dt_s), or 1 when that is 0/0. */
static inline om_real om_attobs_lp_gain(om_real *age_s, om_real dt_s, om_real tau_s)
{
    om_real tau = *age_s > OM_R(0.0) ? *age_s : dt_s;
    if (tau > tau_s) {
        tau = tau_s;
    }
    *age_s = tau + dt_s;
    return tau > OM_R(0.0) ? dt_s / (tau + dt_s) : OM_R(1.0);
}

/** Keep only the part of a body-frame attitude correction dtheta that rotates about the
 *  earth vertical: d (d . dtheta), d = R^T (0,0,1). Used on magnetometer gains so a
 *  disturbed field cannot change tilt. */
om_vec3 om_attobs_project_vertical(om_quat q_ned, om_vec3 dtheta);

/** Two unit vectors e1, e2 completing the unit vector v to an orthonormal basis (for the
 *  two informative scalar components of a unit-vector measurement). */
void om_attobs_acc_basis(om_vec3 v, om_vec3 *e1, om_vec3 *e2);

/* ---- innovation test ------------------------------------------------------- */
/** Scalar NIS y^2 / s; +inf-safe: returns a huge value when s <= 0 or non-finite. */
om_real om_attobs_nis_scalar(om_real y, om_real s);
/** 2-dof NIS y^T S^-1 y for S = [[s00, s01], [s01, s11]]; huge when S is not PD. */
om_real om_attobs_nis2(om_real y0, om_real y1, om_real s00, om_real s01, om_real s11);
/** 3-dof NIS for S packed upper triangle {s00, s01, s02, s11, s12, s22}; huge when not PD. */
om_real om_attobs_nis3(om_vec3 y, const om_real s[6]);
/** OM_ATTOBS_NIS when nis > threshold (or not finite), else 0. */
uint32_t om_attobs_nis_gate(om_real nis, om_real threshold);

/* ---- rejection counters ---------------------------------------------------- */
/** Per-filter rejection counters; om_attobs_count() adds one observation's flags. */
typedef struct om_attobs_counters {
    uint32_t acc_invalid, acc_gated, acc_nis;
    uint32_t mag_invalid, mag_norm, mag_dip, mag_nis, mag_degenerate;
} om_attobs_counters;

/** Count one accelerometer (is_mag = 0) or magnetometer (is_mag = 1) observation's flags
 *  (saturating counters). */
void om_attobs_count(om_attobs_counters *c, int is_mag, uint32_t flags);

#ifdef __cplusplus
}
#endif
#endif /* OM_ATTOBS_H */
