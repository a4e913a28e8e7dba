/**
 * @file om_usque.h
 * @brief USQUE, the UnScented QUaternion Estimator (Crassidis & Markley 2003,
 *        "Unscented filtering for spacecraft attitude estimation", J. Guidance 26(4)).
 *
 * State: attitude quaternion (sensor-to-earth) and gyro bias. The filter's 6-dimensional
 * error state is [dp; beta]: dp the generalised Rodrigues parameters (GRP, parameters a and
 * f, default a = 1, f = 2(a + 1) so that dp is the rotation vector to first order) of the
 * body-frame attitude error q_true = q_hat (x) dq, and the gyro bias beta (rad/s).
 *
 * One update (the paper's Sec. III, in this library's Hamilton convention):
 *  1. Q from sigma_v / sigma_u for the actual dt; sigma points
 *     chi = x_hat +- columns of chol((n + lambda)(P + Q/2)), n = 6.
 *  2. Each sigma point -> error quaternion (GRP inverse) -> q_hat (x) dq_i, propagated with its
 *     own bias-corrected rate omega - beta_i; back to GRPs relative to the propagated sigma 0.
 *  3. Predicted mean and covariance (+ Q), predicted gravity observation of every sigma point
 *     (the two informative components of the gravity direction, from the gyro-rotated
 *     accelerometer low-pass), cross-covariance, innovation gates (om_attobs: |a|, NIS),
 *     gain, update. Then, sequentially as in the MEKF, the magnetometer at the attitude the
 *     gravity update has corrected (gates |m|, dip, NIS; skipped while the gravity innovation
 *     fails its test): a heading-only observation, linear in the error state to first order,
 *     so the exact linear update is used, its gain kept on the earth vertical for attitude and
 *     bias. At rest, zero-rate bias updates. Q here is the discrete noise of the step; as in
 *     C&M, half of it is added before the sigma points and half after the propagation.
 *  4. Error reset: the mean GRP is folded into the quaternion and zeroed.
 * A failed Cholesky factorisation (or a non-finite result) aborts the step: quaternion,
 * bias and covariance stay exactly as before the call (OM_E_NUMERIC, counted).
 *
 * Input handling follows the library contract (om_types.h, README): multi-rate samples via
 * `has`; bad dt or non-finite gyro rejects the whole sample (OM_E_INPUT, state untouched);
 * a non-finite or zero acc/mag reading is rejected alone (OM_PARTIAL); gated readings
 * (linear acceleration, magnetic disturbance, innovation test) are not used, counted, and
 * flagged (OM_PARTIAL). The measurement model (om_attobs.h) and its defaults are shared with
 * the MEKF (om_mekf.h). Persistent innovation-only rejection re-opens the covariance (tilt:
 * attitude block, with the field re-learned; heading: about the vertical), counted.
 * Large temporaries live in the struct; the update runs in out-of-line stages, so its worst
 * stack (Cortex-M4F, -Os, make size) is one stage deep: <= 512 B; sizeof(om_usque) 1304 B there.
 */
#ifndef OM_USQUE_H
#define OM_USQUE_H

#include "om_types.h"
#include "om_attobs.h"

#ifdef __cplusplus
extern "C" {
#endif

/** Number of error-state components (3 attitude GRP + 3 gyro bias). */
#define OM_USQUE_N 6
/** Number of sigma points, 2n + 1. */
#define OM_USQUE_NSIG 13
/** Observation stacked in the unscented update: the 2 informative gravity components (the
 *  heading and the zero-rate bias observations are linear scalar updates). */
#define OM_USQUE_MMAX 2

/* flags of the last update (om_usque_get_flags) */
#define OM_USQUE_INIT         0x0001u  /**< attitude initialised from this sample */
#define OM_USQUE_ACC_USED     0x0002u  /**< accelerometer update applied */
#define OM_USQUE_MAG_USED     0x0004u  /**< magnetometer (heading) update applied */
#define OM_USQUE_REJECT_ACC   0x0008u  /**< acc reading non-finite or zero: rejected */
#define OM_USQUE_REJECT_MAG   0x0010u  /**< mag reading non-finite or zero: rejected */
#define OM_USQUE_GATE_ACC     0x0020u  /**< ||a| - g| gate: linear acceleration, not used */
#define OM_USQUE_GATE_ACC_NIS 0x0040u  /**< acc innovation failed the chi-square test */
#define OM_USQUE_GATE_MAG     0x0080u  /**< |m| / dip far from the learned field, or hold-off */
#define OM_USQUE_GATE_MAG_NIS 0x0100u  /**< heading innovation failed the chi-square test */
#define OM_USQUE_NUMERIC      0x0200u  /**< Cholesky failure / non-finite result: step aborted */
#define OM_USQUE_BAD_INPUT    0x0400u  /**< whole sample rejected (gyro or dt) */
#define OM_USQUE_RECOVER      0x0800u  /**< persistent innovation rejection: covariance re-opened */
#define OM_USQUE_MAG_DEGEN    0x1000u  /**< horizontal field too weak for a heading */
#define OM_USQUE_REST         0x2000u  /**< rest detected (zero-rate bias update window) */

/** Configuration. Units in the names; defaults in OM_USQUE_CONFIG_DEFAULT. */
typedef struct om_usque_config {
    om_frame frame;            /**< earth frame of get_quat/set_quat (default NED) */
    int use_mag;               /**< 1: 9D (heading from the magnetometer), 0: 6D */
    om_real sigma_v_rad_s;     /**< gyro angle random walk sigma_v, rad/s/sqrt(Hz) (> 0) */
    om_real sigma_u_rad_s2;    /**< gyro rate random walk sigma_u, rad/s^2/sqrt(Hz) (> 0) */
    om_real sigma_rel_sqrt_s;  /**< rate-proportional gyro noise (scale/misalignment), 1/sqrt(Hz) (>= 0) */
    om_attobs_config obs;      /**< shared measurement model: noise, gates, field learning */
    om_real acc_tau_s;         /**< time constant of the gyro-rotated accelerometer low-pass, s (>= 0; 0 = raw);
                                    a running mean until it is this old after initialisation */
    om_real nis_acc;           /**< chi-square (2 dof) threshold of the gravity innovation (> 0) */
    om_real nis_mag;           /**< chi-square (1 dof) threshold of the heading innovation (> 0) */
    om_real grp_a;             /**< GRP parameter a, in [0, 1] (default 1) */
    om_real grp_f;             /**< GRP parameter f (> 0); 0 selects f = 2(a + 1) */
    om_real lambda;            /**< unscented scaling lambda >= 0 (default 1; weights stay > 0) */
    om_real p0_att_rad;        /**< initial attitude sigma per axis, rad, (0, 2] */
    om_real p0_bias_rad_s;     /**< initial gyro bias sigma per axis, rad/s, (0, 1] */
    om_real max_dt_s;          /**< largest accepted time step, s, (0, 10] */
    om_real mag_holdoff_s;     /**< after a magnetic disturbance the field must be clean this long, s (>= 0) */
    om_real field_relearn_s;   /**< a steady disturbance lasting longer (time at rest not counted) is the
                                    new field, s; 0 = never (default 20; om_attobs_field_learn) */
    om_real rest_gyro_rad_s;   /**< rest: |w - b| below this, rad/s (>= 0; 0 disables rest detection) */
    om_real rest_acc_m_s2;     /**< rest: |a - lowpass(a)| below this, m/s^2 (> 0) */
    om_real rest_time_s;       /**< rest: both hold for this long, s (> 0) */
    om_real recover_s;         /**< innovation-only rejection longer than this re-opens P, s (> 0) */
    om_real recover_att_rad;   /**< attitude sigma of the re-opened covariance, rad, (0, 2] */
    om_real mag_doubt_tau_s;   /**< time constant of the magnetometer's doubt, s (>= 0; 0 = off;
                                    default 2): the share of recent readings the field gates
                                    refused, an EMA over this time; a reading they pass has
                                    its variance divided by 1 - doubt (as om_mekf.h) */
} om_usque_config;

/** Defaults: the same measurement model and noise figures as the MEKF (om_mekf.h, tuned once
 *  for a consumer MEMS IMU, the BROAD trials at 286 Hz; sigma_acc is the per-sample noise of the
 *  low-passed reading, sigma_mag includes residual field calibration error seen as heading
 *  noise, per reading at 3.5 ms intervals and scaled with the interval at other rates), the
 *  paper's GRP a = 1, f = 2(a + 1) and lambda = 1. */
#define OM_USQUE_OBS_DEFAULT                                                                 \
    {                                                                                        \
        OM_GRAVITY_M_S2, OM_R(0.1), OM_R(0.0), OM_R(2.0), OM_R(50.0), OM_R(0.07), OM_R(0.25), \
            OM_R(20.0), OM_R(2.0), OM_R(0.0035), OM_R(3.0)                                   \
    }
#define OM_USQUE_CONFIG_DEFAULT                                                                \
    {                                                                                          \
        OM_FRAME_NED, 1, OM_R(2e-4), OM_R(3e-5), OM_R(0.005), OM_USQUE_OBS_DEFAULT, OM_R(2.5), \
            OM_CHI2_2DOF_999, OM_CHI2_1DOF_999, OM_R(1.0), OM_R(0.0), OM_R(1.0), OM_R(0.2),     \
            OM_R(0.01), OM_R(0.5), OM_R(0.2), OM_R(20.0), OM_R(0.035), OM_R(0.5), OM_R(1.5),    \
            OM_R(1.5), OM_R(1.0), OM_R(2.0)                                                    \
    }

/** Rejection and fault counters since init (om_usque_get_stats), saturating. */
typedef struct om_usque_stats {
    om_attobs_counters obs;   /**< per-reading rejections: invalid, gates, NIS */
    uint32_t updates;         /**< samples that propagated the filter */
    uint32_t input_rejected;  /**< whole samples rejected (gyro non-finite, bad dt) */
    uint32_t numeric_fail;    /**< steps aborted by a failed factorisation (state restored) */
    uint32_t cov_resets;      /**< covariance reset to its diagonal after repeated failures */
    uint32_t recoveries;      /**< covariance re-opened after persistent innovation rejection */
    uint32_t rest_updates;    /**< zero-rate bias updates (rest detected) */
} om_usque_stats;

/** Filter state. Caller-owned; all members are private. */
typedef struct om_usque {
    om_usque_config cfg;
    om_real f_grp;                               /* resolved f */
    om_quat q;                                   /* sensor-to-NED */
    om_real bias[3];
    /* the small members first: within the short load/store offsets of Cortex-M (VLDR: 1020 B) */
    om_quat qp, e0;                              /* propagated sigma point 0, its gyro increment */
    om_attobs_field field;                       /* learned earth field */
    om_vec3 acc_lp;                              /* gyro-rotated accelerometer low-pass */
    om_vec3 last_gyro;
    uint32_t t_prev;
    om_real rest_sum[3];                         /* rest: sum of gyro x dt in the window */
    om_real acc_nis_s, mag_nis_s, mag_clean_s, mag_dt_s, rest_s, rest_win_s, relearn_s;
    om_real mag_doubt;                           /* share of recent magnetometer readings the gates refused */
    om_real lp_age_s;                            /* seconds the accelerometer low-pass has averaged */
    om_real acc_gap_s;                           /* time since the last usable accelerometer reading (multi-rate) */
    uint32_t flags;
    uint8_t have_t, inited, fail_prev, have_lp, head_ok; /* head_ok 0: heading re-alignment pending, 2: no heading yet */
    om_usque_stats stats;
    om_real xp[OM_USQUE_N];                      /* error-state mean: predicted, then updated */
    om_real P[OM_USQUE_N][OM_USQUE_N];
    /* scratch (kept here, not on the stack) */
    om_real Pm[OM_USQUE_N][OM_USQUE_N];          /* predicted covariance */
    om_real L[OM_USQUE_N][OM_USQUE_N];
    om_real K[OM_USQUE_N][OM_USQUE_MMAX];
    om_real chi[OM_USQUE_NSIG][3];               /* sigma points, attitude part (GRPs) */
    om_real gam[OM_USQUE_NSIG][OM_USQUE_MMAX];   /* predicted observations */
    om_quat dq[OM_USQUE_NSIG];                   /* propagated error quaternions */
} om_usque;

/**
 * @brief Validate and copy the configuration; the filter starts uninitialised.
 * @param f   filter state (out)
 * @param cfg configuration (in)
 * @return OM_OK, or OM_E_ARG for a null pointer or an invalid value (see om_usque_config).
 */
om_status om_usque_init(om_usque *f, const om_usque_config *cfg) OM_WARN_UNUSED;

/** @brief Back to uninitialised (no attitude, counters cleared); keeps the configuration. */
void om_usque_reset(om_usque *f);

/**
 * @brief Caller-given attitude (sensor-to-earth, in cfg.frame); bias zero, covariance initial.
 * @return OM_OK, OM_E_ARG for null or a non-finite / zero quaternion.
 */
om_status om_usque_set_quat(om_usque *f, om_quat q) OM_WARN_UNUSED;

/**
 * @brief Caller-given error-state covariance, 6x6 row-major, [GRP rad^2 | bias (rad/s)^2].
 * Must be finite and symmetric with a positive diagonal; positive definiteness is checked by
 * the next update (a failed factorisation aborts that step, see om_usque_update).
 * @return OM_OK, OM_E_ARG.
 */
om_status om_usque_set_covariance(om_usque *f, const om_real p[OM_USQUE_N * OM_USQUE_N]) OM_WARN_UNUSED;

/** @brief Current error-state covariance, 6x6 row-major (out). */
void om_usque_get_covariance(const om_usque *f, om_real p[OM_USQUE_N * OM_USQUE_N]);

/**
 * @brief One IMU sample: propagate with the gyro, update with acc and mag.
 * @return OM_OK; OM_PARTIAL (a reading rejected or gated, see flags); OM_E_INPUT (sample
 *         rejected: non-finite gyro, dt == 0 or dt > max_dt_s; dt faults restart timing);
 *         OM_E_NODATA (not initialised yet: waiting for a valid acc, and mag when use_mag);
 *         OM_E_NUMERIC (factorisation failed, step aborted, state restored);
 *         OM_E_ARG (null pointer).
 */
om_status om_usque_update(om_usque *f, const om_imu_sample *s) OM_WARN_UNUSED;

/** @brief Attitude, sensor-to-earth in cfg.frame (identity before initialisation). */
om_quat om_usque_get_quat(const om_usque *f);
/** @brief Gyro bias estimate, rad/s, sensor frame. */
om_vec3 om_usque_get_bias(const om_usque *f);
/** @brief OM_USQUE_* flags of the last update. */
uint32_t om_usque_get_flags(const om_usque *f);
/** @brief Counters since init/reset (out). */
void om_usque_get_stats(const om_usque *f, om_usque_stats *st);

#ifdef __cplusplus
}
#endif
#endif /* OM_USQUE_H */
