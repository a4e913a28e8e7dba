/**
 * @file om_pf.h
 * @brief Particle filter for attitude and gyro bias on a minimal local-error representation
 *        (Cheng & Crassidis 2010, JGCD 33(4); Chang 2014, arXiv:1411.6127), bootstrap
 *        (sampling-importance-resampling) form of Gordon, Salmond & Smith 1993.
 *
 * State. A reference quaternion q_ref (sensor-to-NED) and N particles, each a 3-parameter
 * attitude error and a gyro bias. The error is the generalised Rodrigues parameter vector with
 * a = 1, f = 4 (Crassidis & Markley 2003, as USQUE; equal to 4x the MRP and to the rotation
 * vector to first order), body-frame and multiplicative as in the MEKF:
 *     q_i = q_ref (x) dq(p_i),   dq(p) = ((16 - |p|^2), 8 p) / (16 + |p|^2),   p = 4 dq_v / (1 + dq_w).
 * After every update q_ref is reset to the particles' weighted mean (the local-error trick of
 * Cheng & Crassidis), so the p_i stay small and the chart is never near its singularity
 * (|p| = 4, 180 deg). The re-expression of the particles in the new chart is exact (a quaternion
 * product) and is folded into the next propagation.
 *
 * Propagation (their eq. for the bootstrap proposal): each particle integrates the gyro with its
 * own bias and a fresh process-noise draw, exactly (no small-angle linearisation):
 *     q_i <- q_i (x) exp((omega - b_i - eta_i) dt / 2),  eta_i ~ N(0, (sigma_g^2 + k^2 |omega|^2) / dt I),
 *     b_i <- b_i + N(0, sigma_b^2 dt I)   (drawn in 0.1 s blocks, see om_pf.c)
 * (sigma_g: angle random walk density, rad/s/sqrt(Hz); sigma_b: rate random walk, rad/s^2/sqrt(Hz);
 * k |omega|: the gyro's scale-factor and misalignment errors, modelled as rate-proportional white
 * noise so the cloud widens during fast rotation, when the heading is least certain).
 *
 * Weights. The accelerometer (gravity) and the heading-only magnetometer of om_attobs.h, with its
 * gates, adaptive noise and learned field. The accelerometer enters as its earth-frame low-pass
 * (acc_lp_tau_s; Laidig & Seel 2023, VQF sec. 3.2): each reading is rotated to NED with the
 * reference attitude and filtered there, where linear acceleration averages out (velocity is
 * bounded) while gravity does not; the filtered vector, rotated back with the current reference,
 * is the gravity observation and is gated on its own magnitude. For a unit reading b of a unit reference r,
 * the Gaussian on the unit vector gives log p = (r . R_i b - 1) / var; r . R_i b is a quadratic
 * form dq_i^T K dq_i in the particle's error quaternion (Davenport's K), so one 4x4 form per
 * particle evaluates both sensors. The magnetometer is levelled with q_ref and weighs the
 * heading alone: the north pair r . R_i b would fall with a tilt about east as fast as with
 * heading (a pseudo-measurement of the reference's own tilt, shrinking the cloud's tilt spread
 * without tilt evidence), so it is the north + east - down pairs with weights kappa/2, kappa/2,
 * -kappa/2, whose form is kappa (cos psi - 1) for a heading error psi and flat for any pure tilt
 * (tr R - 2 d.Rd = 2 cos psi - 1, resp. 1), still one K per particle. Optionally the heading
 * likelihood is the heavy-tailed mixture (1 - eps) N + eps U (mag_outlier_prob), which is what a
 * particle filter can do and a Kalman filter cannot. Weights are kept as logarithms, normalised
 * with a running log-sum; N_eff = (sum w)^2 / sum w^2.
 *
 * At rest (om_still.h: |omega - b| small and omega and a - lowpass(a) steady, on 0.1 s means, for
 * rest_time_s) the gyro measures the bias: each 0.1 s block of readings (learned one block late)
 * moves the cloud's bias by the running mean's step, and every later reading of the rest weighs
 * each particle by its own b against that block's mean z, z = b + N(0, rest_sigma^2 / dt) (the
 * zero-rate update of the Kalman filters, as a likelihood).
 *
 * Bias hold-off: for acc_lp_tau_s after a re-initialisation the attitude is being re-acquired,
 * and the weights that move the cloud would also select the bias that explains the acquisition's
 * error. The update keeps the cloud's bias mean then (each particle's bias shifted back by the
 * mean's change: spread and correlations kept); a rest still measures the bias. Not after the
 * first sample (unlike the MEKF's): the cloud learns a large initial bias only while it still has
 * its drawn bias spread, i.e. in its first seconds (see om_pf.c commit()).
 *
 * Resampling: systematic (Kitagawa 1996; Arulampalam et al. 2002 alg. 2), in place, when
 * N_eff < resample_frac N; then Liu & West (2001) kernel regularisation: every particle is
 * shrunk towards the weighted mean by a = sqrt(1 - h^2) and jittered with h L eps, L L^T the
 * weighted 6x6 covariance before resampling, which keeps the cloud's mean and covariance and
 * restores diversity (roughening against sample impoverishment). The bandwidth is split along
 * the body-frame vertical u: components of the attitude error and of the bias along u (heading,
 * and the bias that drives it) use roughen_h, those in the tilt plane roughen_tilt_h. Measured
 * why: with a single small h (0.2) the tilt/bias cloud collapses after a few seconds to far
 * below its true error (simulator, strong preset: bias spread 1e-4 rad/s against a bias error of
 * 0.03 rad/s, attitude spread 0.25 deg against an inclination error of 10 deg): the gravity
 * likelihood can then move the mean only by the cloud's width per step, and the bias never
 * reaches a value outside its initial support. Silverman's bandwidth in the tilt plane keeps it
 * spread; the same h about the vertical, where the magnetometer is often gated and the heading
 * runs on the gyro, makes the heading diffuse (BROAD trial 32, attached magnet: 1.6 -> 2.4 deg).
 *
 * Re-initialisation: when the best particle's log-likelihood of one update is below
 * reinit_loglik (every linear weight would underflow), or weights become non-finite, or after
 * a run of innovation-gate rejections longer than nis_lockout_s (the evidence has disagreed with
 * the cloud for that long: the cloud is wrong; the estimate is re-levelled to the gravity reading,
 * keeping its heading or taking the field's; the field restarts and the acc low-pass, the averaged
 * gravity evidence, is re-expressed through the new estimate), the cloud is redrawn
 * around the last estimate (spread sigma_reinit_rad, sigma_bias0_rad_s), the update is dropped,
 * and stats.reinits counts it. The output is never NaN.
 *
 * Memory: the caller passes the particle buffer: sizeof(om_pf_particle) = OM_PF_PARTICLE_BYTES =
 * 7 om_real = 28 bytes per particle (float build; 56 with OM_REAL=double), plus sizeof(om_pf) for
 * the state (812 bytes on Cortex-M4F, arm-none-eabi-gcc sizeof): RAM = 812 + 28 N bytes,
 * 7980 bytes at the default N = 256.
 * Flash does not grow with N (`make size`: the pf row counts the om_math, om_attobs and om_rng
 * code it pulls in). No heap, no VLA, no globals. Cost: O(N) per update (one pass, plus two on
 * resampling steps).
 */
#ifndef OM_PF_H
#define OM_PF_H

#include "om_still.h"
#include "om_types.h"
#include "om_attobs.h"
#include "om_rng.h"

#ifdef __cplusplus
extern "C" {
#endif

/** One particle (the caller declares an array of these). Members are private. */
typedef struct om_pf_particle {
    om_real x[6];  /**< x[0..2]: GRP attitude error (a = 1, f = 4) relative to the reference, body
                        frame; x[3..5]: gyro bias, rad/s */
    om_real lw;    /**< log weight (normalised with om_pf.lw_off) */
} om_pf_particle;

/** Bytes per particle of the caller's buffer. */
#define OM_PF_PARTICLE_BYTES (sizeof(om_pf_particle))
/** The particle count the defaults are tuned for (host adapter and benchmarks). */
#define OM_PF_DEFAULT_N 256u
#define OM_PF_MIN_N 4u
#define OM_PF_MAX_N 1000000u
/** Most modes om_pf_set_modes() accepts. */
#define OM_PF_MAX_MODES 8u

/** Flags of the last update (OR-ed). */
#define OM_PF_ACC_INVALID 0x001u  /**< accelerometer reading non-finite or zero: rejected */
#define OM_PF_ACC_GATED   0x002u  /**< accelerometer rejected by |a| or innovation gate */
#define OM_PF_MAG_INVALID 0x004u  /**< magnetometer reading non-finite or zero: rejected */
#define OM_PF_MAG_GATED   0x008u  /**< magnetometer rejected (norm, dip, innovation, no heading) */
#define OM_PF_BAD_DT      0x010u  /**< dt == 0 or > max_dt_s: sample rejected, timing restarted */
#define OM_PF_BAD_GYRO    0x020u  /**< non-finite gyro: sample rejected */
#define OM_PF_RESAMPLED   0x040u  /**< the cloud was resampled and regularised */
#define OM_PF_REINIT      0x080u  /**< the cloud was re-initialised (weights underflow, lock-out) */
#define OM_PF_INITIALISED 0x100u  /**< this sample initialised the attitude */
#define OM_PF_REST        0x200u  /**< rest detected: zero-rate bias likelihood applied */

typedef struct om_pf_config {
    om_frame frame;              /**< earth frame of get_quat/set_quat (default NED) */
    int use_mag;                 /**< 1: 9D (heading from the magnetometer), 0: 6D (default 1) */
    uint32_t seed;               /**< random stream seed (default 1) */
    om_real max_dt_s;            /**< largest accepted time step, s (default 0.5) */
    om_real gyro_noise_rad_s_rthz;  /**< sigma_g, angle random walk density, rad/s/sqrt(Hz) (default 0.003) */
    om_real bias_rw_rad_s2_rthz;    /**< sigma_b, bias random walk density, rad/s^2/sqrt(Hz) (default 1e-4) */
    om_real gyro_scale_noise_rthz;  /**< k: rate-proportional noise density k |omega| (scale factor and
                                         misalignment errors), 1/sqrt(Hz) (default 0) */
    om_real sigma_att0_rad;      /**< initial attitude spread (std per axis), rad (default 0.05) */
    om_real sigma_bias0_rad_s;   /**< initial bias spread (std per axis), rad/s (default 0.01) */
    om_real sigma_reinit_rad;    /**< attitude spread of a re-initialised cloud, rad (default 0.3) */
    om_real resample_frac;       /**< resample when N_eff < resample_frac * N, (0, 1] (default 0.5) */
    om_real roughen_h;           /**< Liu-West kernel bandwidth h about the body-frame vertical (heading
                                      error and the bias component that drives it), [0, 1) (default 0.2) */
    om_real reinit_loglik;       /**< re-initialise when the best log-likelihood < this (< 0, default -60) */
    om_real acc_nis_gate;        /**< 2-dof chi-square gate on the gravity innovation (0 = off, default 13.8) */
    om_real mag_nis_gate;        /**< 1-dof chi-square gate on the heading innovation (0 = off, default 10.8) */
    om_real nis_lockout_s;       /**< innovation rejections this long in a row lift the gate, s (0 = never; default 2) */
    om_real mag_outlier_prob;    /**< eps of the heading-likelihood mixture (1-eps) N + eps U, [0, 1) (default 0) */
    om_real mag_relearn_s;       /**< accept a steady field disturbance this long (time at rest not counted)
                                      as the new field, s (0 = never; default 5: a field learned with a
                                      wrong attitude is not kept; om_attobs_field_learn) */
    om_real acc_lp_tau_s;        /**< earth-frame low-pass of the specific force, s (0 = raw readings; default 2);
                                      a running mean until it is this old after initialisation */
    om_real rest_gyro_rad_s;     /**< rest: |omega - b| below this on its 0.1 s mean and below twice this on
                                      each reading, rad/s; wide enough for a bias not yet learned (0 = no
                                      rest detection; default 0.06, 3.4 deg/s) */
    om_real rest_acc_m_s2;       /**< rest: a - lowpass(a) steady: its 0.1 s mean moves by less than this
                                      from that mean 0.2 s into the rest, each reading by less than twice
                                      this, m/s^2 (default 0.5; om_still.h) */
    om_real rest_time_s;         /**< rest: all of it this long, s (default 0.5) */
    om_real rest_sigma_rad_s_rthz; /**< zero-rate likelihood at rest, per reading against the rest's last
                                      learned block mean z: z = b + N(0, sigma^2 / dt), a noise density,
                                      rad/s/sqrt(Hz) (default 3e-4: the 0.005 rad/s per reading of the
                                      earlier per-reading likelihood at BROAD's 285 Hz) */
    om_real roughen_tilt_h;      /**< Liu-West bandwidth in the tilt plane (attitude error and bias components
                                      perpendicular to the body-frame vertical), [0, 1); roughen_h is then
                                      the bandwidth about the vertical (default 0.54: Silverman's rule
                                      h = (4 / ((d + 2) N))^(1 / (d + 4)), d = 6, at N = 256) */
    om_attobs_config obs;        /**< measurement model, gates (om_attobs.h); the PF's defaults differ from
                                      OM_ATTOBS_CONFIG_DEFAULT: sigma_acc 1.5 m/s^2 (the low-passed gravity
                                      is lagged and time-correlated: a weak, slow correction), sigma_mag
                                      5 uT (heading errors of a real magnetometer are correlated too),
                                      dip gate 0.15 rad, field_confirm_s 0 (its mag_relearn_s already
                                      re-learns a field refused, steady, for 5 s in motion; the
                                      young-field rule added nothing on BROAD started in motion:
                                      15.53 deg without, 15.62 with) */
} om_pf_config;

#define OM_PF_CONFIG_DEFAULT                                                                        \
    {                                                                                              \
        OM_FRAME_NED, 1, 1u, OM_R(0.5), OM_R(0.003), OM_R(1e-4), OM_R(0.0), OM_R(0.05), OM_R(0.01), \
            OM_R(0.3), OM_R(0.5), OM_R(0.2), OM_R(-60.0), OM_R(13.816), OM_R(10.828), OM_R(2.0),     \
            OM_R(0.0), OM_R(5.0), OM_R(2.0), OM_R(0.06), OM_R(0.5), OM_R(0.5), OM_R(3e-4),            \
            OM_R(0.54),                                                                            \
        {                                                                                          \
            OM_GRAVITY_M_S2, OM_R(1.5), OM_R(1.0), OM_R(2.0), OM_R(5.0), OM_R(0.10), OM_R(0.15),     \
                OM_R(20.0), OM_R(2.0), OM_R(0.0), OM_R(0.0)                                        \
        }                                                                                          \
    }

/** Counters (saturating). */
typedef struct om_pf_stats {
    om_attobs_counters obs;     /**< per-reading rejections (invalid, gates, NIS) */
    uint32_t updates;           /**< samples that propagated the cloud */
    uint32_t input_rejected;    /**< samples rejected as a whole (bad dt, bad gyro) */
    uint32_t resamples;         /**< resampling steps */
    uint32_t reinits;           /**< cloud re-initialisations */
} om_pf_stats;

/** Scratch of one update, kept in the state so that the update's stack stays small (private). */
typedef struct om_pf_scratch {
    /* cleared at the start of every update: */
    om_real k[10], kk[10];  /* Davenport K of the Gaussian terms and of the mixture heading term */
    om_real kacc, kmag, mix, krest;
    uint8_t use_acc, use_mag, bypass;
    /* set before use: */
    om_real sg, sb, dt;
    om_real c[21], l[21];   /* resampling: weighted (p, b) covariance and its Cholesky factor */
    om_quat qp, lq;         /* propagated reference; chart change applied to the particles */
    om_vec3 acc_u;          /* gravity direction used (body frame, for a re-levelling) */
    om_real sum[18];        /* weighted sums of the particles: quaternion (4), bias (3), p (3),
                               p p^T packed {00, 01, 02, 11, 12, 22} (6), sum w, sum w^2 */
    om_real lwmax;
} om_pf_scratch;

/** Filter state (caller-owned; members private). */
typedef struct om_pf {
    om_pf_config cfg;
    om_pf_particle *part;   /* caller's buffer */
    uint32_t n;
    om_rng rng;
    om_quat q;              /* reference = weighted-mean attitude, NED */
    om_quat pend;           /* particles are stored relative to q (x) pend^* (pending re-expression) */
    om_vec3 bias;           /* weighted-mean bias */
    om_vec3 last_gyro;      /* zero-order hold for samples without a gyro reading */
    om_real patt[6];        /* attitude-error covariance of the cloud, packed upper, rad^2 */
    om_real lw_off;         /* log of the last weight sum */
    om_real neff;
    om_real nis_reject_s;   /* duration of the current run of acc innovation rejections */
    om_real mag_dt_s;       /* time since the last magnetometer reading */
    om_real acc_dt_s;       /* time since the last accelerometer reading */
    om_vec3 acc_lp;         /* earth-frame (NED) low-passed specific force, m/s^2 */
    om_real lp_age_s;       /* seconds acc_lp has averaged (0: one reading), up to acc_lp_tau_s */
    om_real hold_s;         /* bias hold-off left after a re-initialisation, s */
    om_vec3 acc_rest_lp;    /* body-frame low-pass of the accelerometer for rest detection */
    om_still still;         /* rest test and learning blocks (on a - acc_rest_lp) */
    om_real zr[3];          /* the current rest's last learned block: its gyro mean (zr_ok) */
    om_real brw_s;          /* time since the last bias random-walk draw */
    om_real mag_nis_reject_s; /* duration of the current run of heading innovation rejections */
    om_real mag_gap_s;      /* time between the last two magnetometer readings */
    uint8_t have_lp, zr_ok;
    uint8_t head_ok;        /* the heading is from a field reading or the caller (0: started without one) */
    uint32_t t_prev;
    uint32_t flags;
    uint8_t initialised, have_t, have_gyro;
    om_attobs_field field;
    om_pf_stats stats;
    om_pf_scratch scr;
} om_pf;

/**
 * @brief Validate cfg, bind the particle buffer, seed the generator; the filter starts
 *        uninitialised (the first usable sample or om_pf_set_quat() sets the attitude).
 * @param particles caller's buffer of n particles, kept for the filter's life
 * @param n OM_PF_MIN_N..OM_PF_MAX_N
 * @return OM_OK, OM_E_ARG (NULL, bad config value, n out of range).
 */
om_status om_pf_init(om_pf *f, const om_pf_config *cfg, om_pf_particle *particles, size_t n) OM_WARN_UNUSED;
/** @brief Back to uninitialised (keeps config, buffer; reseeds the generator). */
void om_pf_reset(om_pf *f);
/** @brief Caller-given attitude (cfg.frame): the cloud is drawn around it with sigma_att0_rad.
 *  @return OM_OK, OM_E_ARG (NULL, non-finite or zero quaternion). */
om_status om_pf_set_quat(om_pf *f, om_quat q) OM_WARN_UNUSED;
/**
 * @brief Multi-modal caller-given prior (cfg.frame): the attitude is one of the k modes, equally
 *        likely (e.g. a heading known only up to a symmetry of the mounting). Particle i is drawn
 *        around mode i mod k with sigma_att0_rad; the first readings weight the modes, the
 *        resampling keeps the one the evidence supports. A Kalman filter's Gaussian prior cannot
 *        represent this; it must start at one mode. k = 1 is om_pf_set_quat().
 * @param modes k quaternions (need not be unit); modes[0] is the reference until the first update
 * @param k 1..OM_PF_MAX_MODES and <= N
 * @return OM_OK, OM_E_ARG (NULL, k out of range, a non-finite or zero quaternion).
 */
om_status om_pf_set_modes(om_pf *f, const om_quat *modes, size_t k) OM_WARN_UNUSED;
/**
 * @brief One IMU sample: propagate the cloud with the gyro, weight it with the usable readings,
 *        resample when degenerate.
 * @return OM_OK; OM_PARTIAL (a reading rejected or gated, see flags); OM_E_INPUT (bad dt or
 *         non-finite gyro: sample not used, state untouched); OM_E_ARG (NULL); OM_E_NODATA
 *         (not initialised and the sample cannot initialise it, as every filter here).
 */
om_status om_pf_update(om_pf *f, const om_imu_sample *s) OM_WARN_UNUSED;
/** @brief Weighted-mean attitude, sensor-to-earth in cfg.frame (identity before init). */
om_quat om_pf_get_quat(const om_pf *f);
/** @brief Weighted-mean gyro bias, rad/s. */
om_vec3 om_pf_get_bias(const om_pf *f);
/** @brief OM_PF_* flags of the last update. */
uint32_t om_pf_get_flags(const om_pf *f);
/** @brief Effective sample size after the last weight update, in [1, N]. */
om_real om_pf_get_neff(const om_pf *f);
/** @brief Counters. */
om_pf_stats om_pf_get_stats(const om_pf *f);
/** @brief The filter's random generator (e.g. for a reference implementation to draw the same
 *  stream); NULL for NULL. */
const om_rng *om_pf_get_rng(const om_pf *f);

#ifdef __cplusplus
}
#endif
#endif /* OM_PF_H */
