/**
 * @file om_request.h
 * @brief REQUEST: recursive QUEST (Bar-Itzhack 1996); the QUEST solver itself (and one-shot
 *        QUEST, om_quest_solve) is om_quest.h.
 *
 * Wahba's problem for the vector pairs b_i (sensor) ~ R r_i (earth): maximise
 * g(q) = q^T K q with Davenport's K (paper eqs. 13-15). REQUEST keeps K (through its
 * 3x3 attitude profile matrix B) between observations: propagation with the gyro's
 * rotation (K <- Phi K Phi^T, paper's REQUEST step), then fading-memory blending with new
 * observations, K <- (rho m K + dK) / (rho m + dm), and the optimal quaternion as the
 * eigenvector of K's largest eigenvalue found as QUEST does (Newton-Raphson on the
 * characteristic polynomial, capped, with a repeated-squaring power method as fallback, and Shuster's
 * sequential rotations near 180 deg).
 *
 * Observations: gravity from the accelerometer, and the magnetometer's component
 * orthogonal to gravity paired with magnetic north, so the magnetometer sets heading
 * only. REQUEST has no bias state (the paper says so); this implementation offers an
 * optional gyro-bias estimate learned at rest (config.estimate_bias).
 */
#ifndef OM_REQUEST_H
#define OM_REQUEST_H

#include "om_quest.h"
#include "om_still.h"
#include "om_types.h"

#ifdef __cplusplus
extern "C" {
#endif

/** Flags of the last update (om_request_get_flags). */
#define OM_REQUEST_REJECT_ACC 0x01u   /**< accelerometer reading not finite / zero */
#define OM_REQUEST_GATE_ACC 0x02u     /**< | |a| - g | too large: linear acceleration */
#define OM_REQUEST_REJECT_MAG 0x04u   /**< magnetometer reading not finite / zero / parallel to g */
#define OM_REQUEST_GATE_MAG 0x08u     /**< |m| or dip far from the learned field: disturbance */
#define OM_REQUEST_REJECT_GYRO 0x10u  /**< gyro not finite: sample rejected */
#define OM_REQUEST_BAD_DT 0x20u       /**< dt <= 0 or > max_dt_s: no propagation */
#define OM_REQUEST_AT_REST 0x40u      /**< rest detected (bias learning active) */
#define OM_REQUEST_FALLBACK 0x80u     /**< Newton did not converge: lambda from the squaring fallback */

typedef struct om_request_config {
    om_frame frame;            /**< earth frame of get_quat/set_quat (default NED) */
    int use_mag;               /**< 1: 9D, 0: 6D (heading held by the gyro) (default 1) */
    om_real memory_s;          /**< fading-memory time constant tau, s: rho = exp(-dt/tau) (default 1) */
    om_real weight_acc;        /**< trust in the measured vertical, (0, 1]: the rest of each step's tilt
                                    observation is the gyro-propagated vertical; tilt time constant
                                    = memory_s / weight_acc (default 1) */
    om_real weight_mag;        /**< trust in the measured heading, (0, 1], likewise: heading time
                                    constant = memory_s / weight_mag (default 0.05: 20 s) */
    om_real init_s;            /**< convergence phase after init/set_quat, s: the heading trust ramps
                                    linearly from 1 down to weight_mag over it (default 5) */
    om_real acc_lp_tau_s;      /**< low-pass of the specific force in the earth frame, s: linear
                                    accelerations average out there, gravity does not (0 = raw) (default 3) */
    om_real acc_gate_m_s2;     /**< gravity used while | |a| - g | <= gate, m/s^2, on the low-passed
                                    vector when acc_lp_tau_s > 0, else on each reading (default 1) */
    om_real mag_gate_rel;      /**< field used while | |m|/B - 1 | <= gate (default 0.15) */
    om_real mag_dip_gate_rad;  /**< ... and |dip - learned dip| <= gate, rad (default 0.14, 8 deg) */
    om_real field_tau_s;       /**< time constant learning |B| and dip, s (default 20) */
    int estimate_bias;         /**< 1: learn the gyro bias at rest (default 1) */
    om_real rest_gyro_rad_s;   /**< rest: |gyro - bias| below this on its 0.1 s mean, and below twice
                                    this on each reading, rad/s; wide enough for a bias not yet
                                    learned (default 0.06, 3.4 deg/s) */
    om_real rest_acc_m_s2;     /**< rest: R a - acc_e, the reading's deviation from the gravity
                                    low-pass, steady: its 0.1 s mean moves by less than this from
                                    that mean 0.2 s into the rest, each reading by less than twice
                                    this, m/s^2 (default 0.5) */
    om_real rest_time_s;       /**< rest must last this long before bias learning (default 0.5) */
    om_real bias_tau_s;        /**< the bias is the mean of the rest readings until this much rest
                                    has been learned, then their exponential average with this time
                                    constant, s (default 2) */
    om_real max_bias_rad_s;    /**< bias estimate clamp, rad/s (default 0.1) */
    om_real max_dt_s;          /**< larger time steps are refused, s (default 0.25) */
    int newton_max_iter;       /**< QUEST Newton-Raphson iteration cap (default 8) */
    om_real solve_fraction;    /**< QUEST solve once the observation weight added since the last
                                    solve reaches this fraction of the memory, [0, 1]; in between
                                    the estimate is the last solution propagated with the gyro
                                    (0 = every sample) (default 0.02: every 6th sample at
                                    285 Hz, every 3rd at 100 Hz) */
    om_real field_relearn_s;   /**< a lasting change of the field: a disturbance whose |m| stays within
                                    mag_gate_rel of its first reading's this long is the new field,
                                    s; a detected rest starts the count again (at rest every
                                    disturbance is steady) (0 = never; default 20; as
                                    om_attobs_field_learn, which pauses the count instead) */
    om_real heading_min_ut;    /**< smallest usable horizontal field |m_h|, uT: a reading closer to
                                    vertical has no heading information and is refused (as
                                    om_attobs_config::heading_min_ut) (>= 0; default 2: |dip| up
                                    to 87.7 deg in a 50 uT field) */
} om_request_config;

#define OM_REQUEST_CONFIG_DEFAULT                                                          \
    {                                                                                      \
        OM_FRAME_NED, 1, OM_R(1.0), OM_R(1.0), OM_R(0.05), OM_R(5.0), OM_R(3.0), OM_R(1.0), \
            OM_R(0.15), OM_R(0.14), OM_R(20.0), 1, OM_R(0.06), OM_R(0.5), OM_R(0.5),       \
            OM_R(2.0), OM_R(0.1), OM_R(0.25), 8, OM_R(0.02), OM_R(20.0), OM_R(2.0)         \
    }

/** Counters since init (monotonic, saturating). */
typedef struct om_request_stats {
    uint32_t updates;
    uint32_t rejected_samples;  /**< gyro not finite or bad dt */
    uint32_t acc_rejected;      /**< not finite / zero */
    uint32_t acc_gated;
    uint32_t mag_rejected;
    uint32_t mag_gated;
    uint32_t fallbacks;         /**< squaring fallback used */
    uint32_t rotations;         /**< Shuster sequential rotation: changes of the turned frame */
} om_request_stats;

/** REQUEST state: caller-owned, members private. */
typedef struct om_request {
    om_request_config cfg; /* first: om_request_reset clears everything after it */
    om_mat3 b;            /* normalised attitude profile matrix B (K = K(B)), NED */
    om_real m;            /* accumulated weight (fading) */
    om_quat q;            /* sensor-to-NED estimate */
    om_real lam_ub;       /* upper bound of K's largest eigenvalue (Newton start) */
    om_real since;        /* observation weight (fraction of the memory) added since the last solve */
    om_real k_rho, k_new, k_rest; /* coefficients of the sample period dus */
    uint32_t dus;         /* sample period the coefficients are for, us */
    om_vec3 bias;         /* gyro bias estimate, rad/s */
    om_vec3 acc_e;        /* earth-frame low-passed specific force, NED, m/s^2 */
    om_still still;       /* rest test and bias learning (on R a - acc_e) */
    om_real run_s;        /* time since init (saturates at init_s) */
    om_real field_ut;     /* learned field magnitude */
    om_real dip_sin;      /* learned sin(dip) */
    om_real acc_gap_s, mag_gap_s; /* time since the last accelerometer / magnetometer reading (multi-rate) */
    uint32_t dist_t0_us;  /* start of the current steady disturbance */
    om_real dist_ut;      /* |m| of its first reading (0: no disturbance) */
    uint32_t t_prev_us;
    uint8_t initialised;
    uint8_t have_t;
    uint8_t have_field;
    uint8_t head_seen;    /* a heading has been observed (or set) since init */
    int axis;             /* earth-frame 180 deg turn QUEST solves in (-1: none) */
    uint32_t flags;
    om_request_stats stats;
    om_quest_terms terms; /* solver scratch */
} om_request;

/** Validate cfg and initialise. OM_E_ARG for NULL or out-of-range values. */
om_status om_request_init(om_request *f, const om_request_config *cfg) OM_WARN_UNUSED;
/** Forget the attitude, K, bias and learned field; keep the config. */
void om_request_reset(om_request *f);
/** Start from a caller-given attitude (in cfg.frame); K is seeded with it. */
om_status om_request_set_quat(om_request *f, om_quat q) OM_WARN_UNUSED;
/**
 * One sample. @return OM_OK; OM_PARTIAL when the acc or mag reading was rejected or gated
 * (flags say which); OM_E_INPUT when the sample was refused (gyro not finite, bad dt) with
 * the state unchanged; OM_E_NODATA before the first usable accelerometer reading; OM_E_ARG.
 */
om_status om_request_update(om_request *f, const om_imu_sample *s);
om_quat om_request_get_quat(const om_request *f);
om_vec3 om_request_get_bias(const om_request *f);
uint32_t om_request_get_flags(const om_request *f);
const om_request_stats *om_request_get_stats(const om_request *f);

/** Davenport's K of a profile matrix: om_quest_k_from_b (kept under this name for callers). */
static inline void om_request_k_from_b(const om_mat3 *b, om_real k[4][4]) { om_quest_k_from_b(b, k); }

#ifdef __cplusplus
}
#endif
#endif /* OM_REQUEST_H */
