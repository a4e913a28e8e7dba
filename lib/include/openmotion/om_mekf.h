/**
 * @file om_mekf.h
 * @brief Multiplicative extended Kalman filter (Markley 2003, "Attitude error
 *        representations for Kalman filtering", JGCD 26(2)) for attitude + gyro bias.
 *
 * Model (the usual "gyro as model replacement"):
 *  - state: reference quaternion q (sensor-to-NED) and gyro bias b (rad/s);
 *  - error state (6): x = [a; db], a = 2 x Gibbs vector of the body-frame error quaternion
 *    dq = q_ref^-1 (x) q_true (Markley 2003 Sec. III: a = 2 dq_v / dq_w, which equals the
 *    rotation vector to second order), db = b_true - b;
 *  - gyro: w_meas = w + b + n_v (angle random walk sigma_v, rad/s/sqrt(Hz) = rad/sqrt(s)),
 *    b' = n_u (rate random walk sigma_u, rad/s^2/sqrt(Hz) = rad/s^(3/2)).
 *
 * Propagation over the actual dt (w = w_meas - b, theta = |w| dt, W = [w x]):
 *   q <- q (x) exp(w dt / 2)
 *   Phi = [[exp(-W dt), -I dt], [0, I]]  (the coupling block to first order: the exact
 *   -(I dt - W (1 - cos theta)/|w|^2 + W^2 (theta - sin theta)/|w|^3) differs by O(|w| dt^2);
 *   exp(-W dt) = R(dq)^T is kept exact, see om_mekf.c propagate()), written out blockwise
 *   on the packed upper triangle of P (no 6x6 products); OM_MEKF_UNROLL=0 (default at -Os)
 *   is the compact form: P <- Phi (Phi P)^T, one column operation on the unpacked P applied
 *   to its columns, then its rows, with A x as the rotation of x by dq*
 *   Q = [[(sv^2 dt + su^2 dt^3/3) I, -(su^2 dt^2/2) I], [-(su^2 dt^2/2) I, su^2 dt I]]
 *   (the closed form of Farrenkopf 1978 as given in Crassidis & Junkins, "Optimal
 *   Estimation of Dynamic Systems", Sec. 7.2), P <- Phi P Phi^T + Q.
 *   A MEMS gyro's scale-factor and misalignment errors add a rate error proportional to
 *   the rate: sv^2 is replaced by sv^2 + (sigma_rel |w|)^2 (sigma_rel = 0 gives the paper's
 *   model).
 *
 * Measurements (om_attobs.h), processed as sequential scalar updates (exact for the
 * independent, isotropic noises used here, with each row linearised at the same reference
 * and the innovation corrected by the error already estimated in this step):
 *  - accelerometer: the reading is first low-passed (time constant acc_tau_s) in the sensor
 *    frame while the low-pass state is rotated with the gyro increments, l <- exp(-W dt) l
 *    + alpha (a - exp(-W dt) l): gravity, fixed in an inertial frame, passes unchanged, the
 *    linear acceleration (zero mean over any back-and-forth motion) is averaged out (the
 *    idea of VQF, Laidig & Seel 2023, in the sensor frame); its variance is scaled by the
 *    number of correlated samples, 2 tau / dt. Half of each attitude correction a is
 *    carried into the low-pass, l <- l - (a/2) x l (om_mekf.c fold(): an earth-frame
 *    low-pass would carry all of it and not lag the gyro drift, but closes an under-damped
 *    loop through the low-pass; half is better than both on BROAD and the simulator).
 *    Then the two components of u = l/|l|
 *    orthogonal to the predicted up v,
 *    H = [(e_i x v)^T, 0], variance from om_attobs_acc (adaptive R); gated on ||a| - g| and a
 *    2-dof chi-square NIS test;
 *  - magnetometer: heading only (om_attobs_mag_heading); the attitude and the bias parts of
 *    the gain are both restricted to the earth vertical (om_attobs_project_vertical) so a
 *    disturbed or miscalibrated field can neither tilt the estimate nor bend the bias of
 *    the horizontal axes;
 *    gated on the learned field magnitude and dip, a hold-off after any disturbance, and a
 *    1-dof NIS test;
 *  - at rest (|w - b| and accelerometer change small for rest_time_s): the mean gyro over
 *    each 0.1 s of rest is a direct bias measurement (zero-rate update), var sv^2 / T.
 * Every scalar update uses the Joseph form P = (I-KH) P (I-KH)^T + K r K^T (valid for the
 * projected, non-optimal magnetometer gain too), evaluated on the upper triangle only so
 * P stays exactly symmetric; variances are kept between floors and ceilings (a variance
 * above its ceiling scales its row and column, one below its floor is raised: both keep P
 * positive definite). An innovation variance smaller than the measurement variance means P
 * is no longer positive semi-definite: the update is skipped, P reset to its initial value
 * and the reset counted.
 * All scalar updates of a sample share one linearisation point (the propagated q), so
 * the sequence equals the batch update (Markley 2003; Crassidis & Junkins Sec. 7.2);
 * only an accelerometer correction above 0.01 rad (convergence from a gross error) is
 * folded before the heading update, which is then re-linearised.
 * After each sample's updates the error is folded into the reference once (multiplicative
 * reset): q <- q (x) [a/2; 1]/sqrt(1 + |a|^2/4), b <- b + db, a <- 0 (P unchanged to first
 * order, Markley 2003 Sec. III).
 *
 * Large errors: when the measured and predicted up directions stay more than relevel_rad
 * apart for relevel_time_s with a plausible |a|, the tilt is re-initialised from the
 * accelerometer (the linearised update cannot turn an upside-down estimate); a heading that
 * keeps failing its NIS test with a clean field for relevel_time_s is re-initialised from
 * the magnetometer. Both are counted.
 *
 * Multi-rate: a sensor whose OM_HAS_* bit is clear is skipped; without a new gyro reading
 * the last one is held for propagation.
 */
#ifndef OM_MEKF_H
#define OM_MEKF_H

#include "om_types.h"
#include "om_attobs.h"

#ifdef __cplusplus
extern "C" {
#endif

/* ---- flags of the last update (om_mekf_get_flags) -------------------------- */
#define OM_MEKF_ACC_REJECTED 0x0001u  /**< accelerometer reading non-finite or zero */
#define OM_MEKF_ACC_GATED    0x0002u  /**< ||a| - g| gate: linear acceleration */
#define OM_MEKF_ACC_NIS      0x0004u  /**< accelerometer innovation failed chi-square */
#define OM_MEKF_MAG_REJECTED 0x0008u  /**< magnetometer reading non-finite or zero */
#define OM_MEKF_MAG_DISTURB  0x0010u  /**< |m| / dip gate or disturbance hold-off */
#define OM_MEKF_MAG_NIS      0x0020u  /**< heading innovation failed chi-square */
#define OM_MEKF_COV_RESET    0x0040u  /**< covariance found bad and reset */
#define OM_MEKF_RELEVEL      0x0080u  /**< tilt or heading re-initialised (large error) */
#define OM_MEKF_REST         0x0100u  /**< rest detected (zero-rate bias updates) */
#define OM_MEKF_INIT         0x0200u  /**< this sample initialised the filter */
#define OM_MEKF_ACC_USED     0x0400u  /**< accelerometer update applied */
#define OM_MEKF_MAG_USED     0x0800u  /**< heading update applied */
#define OM_MEKF_MAG_DEGEN    0x1000u  /**< horizontal field too weak for a heading */

/** Configuration; units in the names. Validated at init (OM_E_ARG) and kept by pointer,
 *  not copied: it must outlive the filter and not change while the filter runs
 *  (`static om_mekf_config s_cfg = OM_MEKF_CONFIG_DEFAULT;`). */
typedef struct om_mekf_config {
    om_frame frame;            /**< earth frame of get_quat/set_quat (default NED) */
    int use_mag;               /**< 1: 9D (magnetometer heading), 0: 6D */
    om_real sigma_v_rad_s;     /**< gyro angle random walk, rad/s/sqrt(Hz) (> 0) */
    om_real sigma_u_rad_s2;    /**< gyro rate random walk, rad/s^2/sqrt(Hz) (> 0) */
    om_real sigma_rel_sqrt_s;  /**< rate-proportional gyro noise (scale/misalignment), 1/sqrt(Hz) (>= 0) */
    om_attobs_config obs;      /**< measurement model, gates, noise (om_attobs.h) */
    om_real acc_tau_s;         /**< time constant of the gyro-rotated accelerometer low-pass, s (>= 0; 0 = raw);
                                    a running mean until it is this old after initialisation, and
                                    the gyro bias is kept out of the vector updates meanwhile */
    om_real nis_acc;           /**< chi-square (2 dof) threshold of the acc innovation; 0 = off */
    om_real nis_mag;           /**< chi-square (1 dof) threshold of the heading innovation; 0 = off */
    om_real p0_att_rad;        /**< initial attitude std per axis, rad (> 0) */
    om_real p0_bias_rad_s;     /**< initial bias std per axis, rad/s (> 0) */
    om_real max_dt_s;          /**< largest accepted time step, s (> 0) */
    om_real mag_holdoff_s;     /**< after a magnetic disturbance, the field must be clean this long, s (>= 0) */
    om_real field_relearn_s;   /**< a steady disturbance lasting longer (time at rest not counted) is the
                                    new field, s; 0 = never (default 20; om_attobs_field_learn) */
    om_real rest_gyro_rad_s;   /**< rest: |w - b| below this, rad/s (>= 0; 0 disables rest detection) */
    om_real rest_acc_m_s2;     /**< rest: |a - lowpass(a)| below this, m/s^2 (> 0) */
    om_real rest_time_s;       /**< rest: both hold for this long, s (> 0) */
    om_real relevel_rad;       /**< large-error re-initialisation threshold, rad (0, pi] */
    om_real relevel_time_s;    /**< ... persisting this long, s (> 0) */
    int mag_vector;            /**< 0 (default): the magnetometer corrects heading only;
                                    1: the field DIRECTION as a 3-vector observation (Markley's
                                    MEKF with vector measurements): it also carries tilt
                                    information, which makes it optimal for an undisturbed,
                                    well-calibrated field (the PCRB experiment) but lets a
                                    disturbed field tilt the estimate, so it is not the
                                    default. The gates apply; no heading NIS test. */
    om_real mag_doubt_tau_s;   /**< time constant of the magnetometer's doubt, s (>= 0; 0 = off;
                                    default 2): the share of recent readings the field gates
                                    refused, an EMA over this time. A reading the gates pass
                                    counts 1 - doubt of one (its variance / (1 - doubt)): next
                                    to a magnet the gates refuse most readings, and the ones
                                    they pass are disturbed too, only in a way the norm and
                                    dip cannot show (a turn of the field about the vertical),
                                    by an error that lasts as long as the disturbance, so
                                    filtering does not average it away */
} om_mekf_config;

/** Defaults tuned once for a consumer MEMS IMU (the BROAD trials, 286 Hz); the noise
 *  figures are effective ones: sigma_acc is the per-sample noise of the low-passed reading,
 *  sigma_mag includes the residual calibration error of the field seen as heading noise,
 *  per reading at 3.5 ms intervals (mag_noise_dt_s, the rate it was tuned at): at any other
 *  magnetometer rate the variance scales with the interval, so the heading time constant
 *  stays what it is at 286 Hz (om_attobs_mag_var_scale). */
#define OM_MEKF_OBS_DEFAULT                                                                  \
    {                                                                                        \
        OM_GRAVITY_M_S2, OM_R(0.1), OM_R(0.0), OM_R(2.0), OM_R(50.0), OM_R(0.07), OM_R(0.25), \
            OM_R(20.0), OM_R(2.0), OM_R(0.0035), OM_R(3.0)                                   \
    }
#define OM_MEKF_CONFIG_DEFAULT                                                            \
    {                                                                                     \
        OM_FRAME_NED, 1, OM_R(2e-4), OM_R(3e-5), OM_R(0.005), OM_MEKF_OBS_DEFAULT, OM_R(2.5), \
            OM_CHI2_2DOF_999, OM_CHI2_1DOF_999, OM_R(0.2), OM_R(0.01), OM_R(0.5),         \
            OM_R(0.2), OM_R(20.0), OM_R(0.035), OM_R(0.5), OM_R(1.5), OM_R(0.7854),        \
            OM_R(0.5), 0, OM_R(2.0)                                                       \
    }

/** Per-reading rejection counters (saturating at 65535), since init. */
typedef struct om_mekf_counters {
    uint16_t acc_invalid, acc_gated, acc_nis;                          /**< accelerometer */
    uint16_t mag_invalid, mag_norm, mag_dip, mag_nis, mag_degenerate;  /**< magnetometer */
} om_mekf_counters;

/** Counters (saturating at 65535), since init. */
typedef struct om_mekf_stats {
    om_mekf_counters obs;      /**< per-reading rejections (invalid, gates, NIS) */
    uint16_t input_rejected;   /**< whole samples refused (bad dt, non-finite gyro) */
    uint16_t cov_resets;       /**< covariance resets (innovation variance < R) */
    uint16_t relevels;         /**< large-error tilt/heading re-initialisations */
    uint16_t rest_updates;     /**< zero-rate bias updates */
} om_mekf_stats;

/** Filter state: caller-owned; all members private. */
typedef struct om_mekf {
    const om_mekf_config *cfg; /* the caller's config (kept by pointer: must outlive the filter) */
    om_quat q;               /* reference, sensor-to-NED */
    om_vec3 b;               /* gyro bias, rad/s */
    om_real P[21];           /* covariance of [a; db], packed upper triangle, row-major */
    om_vec3 gyro;            /* last gyro reading (held when a sample has none) */
    om_vec3 acc_lp;          /* accelerometer low-pass, sensor frame, rotated with the gyro */
    om_vec3 rest_sum;        /* rest: sum of gyro readings x dt in the current window */
    om_real rest_s;          /* rest: time still until a rest is declared, then the current window's time */
    om_real mag_dt_s, mag_clean_s, big_acc_s, big_mag_s;
    om_real mag_doubt;       /* share of recent magnetometer readings the gates refused, [0, 0.999] */
    om_real lp_age_s;        /* seconds the accelerometer low-pass has averaged (to acc_tau_s) */
    om_real cos_relevel;     /* cos(cfg->relevel_rad) */
    om_attobs_field field;
    om_mekf_stats stats;
    uint32_t t_prev;
    uint16_t flags;
    uint8_t state;           /* bit0 initialised, bit1 have time, bit2 heading set, bit3 have gyro, bit4 low-pass, bit5 at rest */
    uint8_t acc_gap;         /* time steps since the last usable accelerometer reading (multi-rate, saturates at 255) */
} om_mekf;

/** Validate cfg and keep the pointer (cfg must outlive f), reset the state.
 *  @return OM_OK or OM_E_ARG. */
om_status om_mekf_init(om_mekf *f, const om_mekf_config *cfg) OM_WARN_UNUSED;
/** Back to uninitialised (next valid sample initialises), keeps the config. */
void om_mekf_reset(om_mekf *f);
/** Caller-given attitude (in cfg.frame); covariance reset to the configured P0; the heading
 *  is taken as set. @return OM_OK, OM_E_ARG (NULL or non-finite/zero q). */
om_status om_mekf_set_quat(om_mekf *f, om_quat q) OM_WARN_UNUSED;
/** Caller-given diagonal covariance: attitude std (rad) and bias std (rad/s) per axis.
 *  @return OM_OK or OM_E_ARG (not finite / not > 0). */
om_status om_mekf_set_cov(om_mekf *f, om_real att_std_rad, om_real bias_std_rad_s) OM_WARN_UNUSED;
/** Caller-given gyro bias, rad/s. @return OM_OK or OM_E_ARG. */
om_status om_mekf_set_bias(om_mekf *f, om_vec3 bias_rad_s) OM_WARN_UNUSED;
/** Known earth field (magnitude uT > 0, dip rad in (-pi/2, pi/2), > 0 pointing down) instead
 *  of the one learned from the first readings; learning then refines it with
 *  cfg->obs.field_tau_s (a very long time constant keeps it fixed). For a surveyed site, or
 *  the vector magnetometer model (mag_vector), whose tilt information is only as good as the
 *  reference dip. @return OM_OK, OM_E_ARG for NULL or values out of range. */
om_status om_mekf_set_field(om_mekf *f, om_real norm_ut, om_real dip_rad) OM_WARN_UNUSED;
/** One sample. A gyro reading that is not finite or exceeds 1000 rad/s on an axis refuses
 *  the whole sample. @return OM_OK, OM_PARTIAL (a reading rejected or gated: see flags),
 *  OM_E_INPUT (whole sample refused: bad dt or non-finite gyro; state untouched),
 *  OM_E_NODATA (not initialised yet: no valid accelerometer so far), OM_E_ARG (NULL). */
om_status om_mekf_update(om_mekf *f, const om_imu_sample *s) OM_WARN_UNUSED;
/** Attitude, sensor-to-earth in cfg.frame (identity before init). */
om_quat om_mekf_get_quat(const om_mekf *f);
/** Gyro bias estimate, rad/s. */
om_vec3 om_mekf_get_bias(const om_mekf *f);
/** OM_MEKF_* flags of the last update. */
uint32_t om_mekf_get_flags(const om_mekf *f);
/** Counters since init. */
om_mekf_stats om_mekf_get_stats(const om_mekf *f);
/** Full 6x6 covariance of [attitude error (rad, body frame); bias error (rad/s)], row-major. */
void om_mekf_get_cov(const om_mekf *f, om_real p[36]);
/** 1 once initialised. */
int om_mekf_initialized(const om_mekf *f);

#ifdef __cplusplus
}
#endif
#endif /* OM_MEKF_H */
