/**
 * @file om_cgo.h
 * @brief CGO: explicit complementary filter on SO(3) with gyro-bias estimate
 *        (Mahony, Hamel, Pflimlin 2008, "Nonlinear complementary filters on the special
 *        orthogonal group", IEEE TAC 53(5), explicit form with vector measurements),
 *        with measurement gating, rest detection and heading-only magnetometer correction.
 *
 * Usage:
 * @code
 *   static om_cgo_config s_cfg = OM_CGO_CONFIG_DEFAULT;   // must outlive the filter
 *   static om_cgo s_att;
 *   s_cfg.use_mag = 0;                                    // 6D
 *   if (om_cgo_init(&s_att, &s_cfg) != OM_OK) { ... }
 *   for (;;) { (void)om_cgo_update(&s_att, &sample); q = om_cgo_get_quat(&s_att); }
 * @endcode
 *
 * Memory: the state keeps a POINTER to the caller's configuration instead of a copy, so
 * that it fits in 64 bytes on a 32-bit MCU. The configuration passed to om_cgo_init()
 * must stay valid, and unchanged, for as long as the filter is used (a `static const`
 * or `static` object is the intended use). To change a parameter, edit the config and
 * call om_cgo_init() again (it re-validates; the attitude is then re-initialised).
 *
 * Frames: om_cgo_get_quat()/om_cgo_set_quat() are sensor-to-earth in cfg->frame (NED by
 * default, ENU on request); the filter works in NED internally.
 *
 * Magnetometer: only heading is corrected from it (the correction is about the estimated
 * earth-vertical axis), so a magnetometer reading can never change the inclination.
 * Readings whose horizontal/vertical components (in the estimated earth frame) disagree
 * with a slowly learned reference field are rejected as magnetic disturbances.
 */
#ifndef OM_CGO_H
#define OM_CGO_H

#include "om_types.h"

#ifdef __cplusplus
extern "C" {
#endif

/** Filter parameters. Units in each member's comment; defaults in OM_CGO_CONFIG_DEFAULT. */
typedef struct om_cgo_config {
    om_frame frame;            /**< earth frame of get_quat/set_quat. Default OM_FRAME_NED */
    int use_mag;               /**< 1: 9D (heading from the magnetometer), 0: 6D. Default 1 */
    om_real kp_rad_s;          /**< proportional gain k_P of the paper's eq. (32), rad/s per unit
                                    error (1/kp is the tilt time constant, s). Default 0.5 */
    om_real ki_rad_s2;         /**< bias integral gain k_I, rad/s^2 per unit error, until the bias
                                    has been measured at rest once. Default 0.05 */
    om_real k_acc;             /**< weight k_1 of the gravity direction in omega_mes. Default 1 */
    om_real k_mag;             /**< weight k_2 of the horizontal magnetic direction (heading time
                                    constant 1/(kp k_mag), s). Default 0.1 */
    om_real kp_boost;          /**< gain factor while converging (after init/set_quat, until the
                                    accelerometer agrees within ~3 deg). Default 10 */
    om_real gravity_m_s2;      /**< magnitude of gravity, m/s^2. Default 9.80665 */
    om_real acc_gate_m_s2;     /**< accelerometer readings with ||a| - g| above this are not used
                                    (shocks, saturation; every other reading counts, since the
                                    low-pass relies on linear acceleration averaging to zero),
                                    m/s^2. Default 50 (~5 g) */
    om_real acc_tau_s;         /**< low-pass time constant of the specific force expressed in the
                                    estimated earth frame, where linear accelerations average
                                    out (0: raw readings, the paper's filter), s. Default 1 */
    om_real mag_gate;          /**< max distance of the measured (horizontal, vertical) field
                                    from the learned reference, relative to |reference|. Default 0.2 */
    om_real mag_tau_s;         /**< time constant of the reference-field learning, s. Default 30 */
    om_real rest_gyro_rad_s;   /**< rest: |gyro - bias| below this, rad/s. Default 0.03 */
    om_real rest_acc_m_s2;     /**< rest: ||a| - g| below this, m/s^2. Default 0.3 */
    om_real rest_min_s;        /**< rest declared after this long, s. Default 1.0 */
    om_real rest_tau_s;        /**< time constant of the bias learning at rest, s. Default 2 */
    om_real bias_max_rad_s;    /**< bias estimate clamped to +-this per axis, rad/s. Default 0.2 */
    om_real max_dt_s;          /**< larger time steps are rejected (timing restarts), s. Default 0.5 */
    om_real ki_rest_rad_s2;    /**< k_I once a rest has measured the bias: only slow drift is
                                    left to track, and a large k_I would let linear acceleration
                                    and magnetic errors leak into the bias. Default 0.001 */
    om_real bias_gate_m_s2;    /**< the bias integrator only learns from samples whose implied
                                    linear acceleration |a - g vhat| is below this, m/s^2.
                                    Default 1.0 */
} om_cgo_config;

/** Default configuration (one parameter set for all data). */
#define OM_CGO_CONFIG_DEFAULT                                                              \
    {                                                                                      \
        OM_FRAME_NED, 1, OM_R(0.5), OM_R(0.05), OM_R(1.0), OM_R(0.1), OM_R(10.0),          \
        OM_GRAVITY_M_S2, OM_R(50.0), OM_R(1.0), OM_R(0.2), OM_R(30.0), OM_R(0.03),         \
        OM_R(0.3), OM_R(1.0), OM_R(2.0), OM_R(0.2), OM_R(0.5), OM_R(0.001), OM_R(1.0)      \
    }

/* om_cgo_get_flags() bits: what happened in the last om_cgo_update(). */
#define OM_CGO_INPUT_REJECTED 0x01u /**< whole sample rejected (bad gyro or time step) */
#define OM_CGO_ACC_BAD        0x02u /**< accelerometer reading non-finite or zero */
#define OM_CGO_ACC_GATED      0x04u /**< accelerometer reading not used: linear acceleration */
#define OM_CGO_MAG_BAD        0x08u /**< magnetometer reading non-finite or zero */
#define OM_CGO_MAG_GATED      0x10u /**< magnetometer reading not used: magnetic disturbance */
#define OM_CGO_REST           0x20u /**< at rest: gyro bias learned directly */
#define OM_CGO_CONVERGING     0x40u /**< boosted gains (initial convergence) */
#define OM_CGO_INITIALISED    0x80u /**< the attitude was initialised by this update */

/** Rejection counters (saturate at 65535). */
typedef struct om_cgo_stats {
    uint16_t input_rejected;   /**< samples refused whole (OM_E_INPUT) */
    uint16_t acc_rejected;     /**< accelerometer readings not used (bad or gated) */
    uint16_t mag_rejected;     /**< magnetometer readings not used (bad or gated) */
} om_cgo_stats;

/** Filter state: caller-owned, members private. 64 bytes on a 32-bit MCU. */
typedef struct om_cgo {
    const om_cgo_config *cfg;  /* caller's config, must outlive the filter */
    om_quat q;                 /* sensor-to-NED attitude */
    om_vec3 bias;              /* gyro bias estimate, rad/s */
    uint32_t t_prev_us;        /* timestamp of the last propagated sample */
    om_real mag_ref_h;         /* learned reference field: horizontal component, uT */
    om_real mag_ref_v;         /* ... vertical (down) component, uT */
    om_real rest_s;            /* time at rest so far, s */
    om_real acc_n, acc_e;      /* low-passed horizontal specific force, earth frame, m/s^2 */
    om_cgo_stats stats;
    uint8_t mode;              /* private mode bits */
    uint8_t flags;             /* OM_CGO_* of the last update */
} om_cgo;

/**
 * @brief Validate cfg and make f uninitialised (attitude set by the first valid sample).
 * @param f   filter state (out)
 * @param cfg configuration; kept by pointer, must outlive f (see file comment)
 * @return OM_OK, OM_E_ARG for a NULL pointer or an invalid value (non-finite, negative
 *         gain, zero/negative time constant or gate, bad frame).
 */
om_status om_cgo_init(om_cgo *f, const om_cgo_config *cfg) OM_WARN_UNUSED;

/** @brief Back to uninitialised (attitude, bias, reference field, timing, counters), keeping the config. */
void om_cgo_reset(om_cgo *f);

/**
 * @brief Caller-given attitude (sensor-to-earth in cfg->frame); the filter then converges
 *        from it with boosted gains. @return OM_OK, OM_E_ARG for NULL or a non-finite/zero q.
 */
om_status om_cgo_set_quat(om_cgo *f, om_quat q) OM_WARN_UNUSED;

/**
 * @brief One IMU sample: propagate with the gyro, correct with acc (and mag when use_mag).
 * dt comes from the timestamps. Multi-rate input: a sensor whose OM_HAS_* bit is clear is
 * skipped silently; a sample without a gyro reading only corrects (no propagation, the
 * clock is not advanced), with its corrections weighted by the time since the last gyro
 * sample; with the usual layout (gyro in every sample, acc/mag in some) the acc/mag
 * corrections act at their own rate and the effective gain scales with that rate (the
 * state has no room for the readings' intervals): om_cgo_config_for_rates() sets the
 * gains for sensors slower than the gyro.
 * @return OM_OK; OM_PARTIAL if an acc/mag reading was rejected (bad or gated, see flags);
 *         OM_E_INPUT if the whole sample was refused (non-finite gyro, dt == 0 or > max_dt;
 *         the state is untouched, except that a bad dt restarts timing); OM_E_ARG for NULL;
 *         OM_E_NODATA while not initialised and the sample cannot initialise it.
 */
om_status om_cgo_update(om_cgo *f, const om_imu_sample *s) OM_WARN_UNUSED;

/**
 * @brief Multi-rate configuration: the gains and time constants of c, given for a reading of
 * every sensor in every sample, turned into those for an accelerometer read once every
 * acc_every samples and a magnetometer once every mag_every (the update's gains act per
 * reading): k_acc and k_mag are multiplied by them, acc_tau_s and mag_tau_s divided, so that
 * the tilt and heading time constants, the low-pass and the field learning stay the same in
 * seconds. Call once on the config, before om_cgo_init. Ratios need not be integers (a
 * 100 Hz magnetometer beside a 285.7 Hz gyro: 2.857); 1 leaves c as it is.
 * @return OM_OK, OM_E_ARG for NULL or a ratio not in [1, 1000] (c unchanged).
 */
om_status om_cgo_config_for_rates(om_cgo_config *c, om_real acc_every, om_real mag_every) OM_WARN_UNUSED;

/** @brief Attitude, sensor-to-earth in cfg->frame (identity before initialisation). */
om_quat om_cgo_get_quat(const om_cgo *f);
/** @brief Gyro bias estimate, sensor frame, rad/s (subtracted from the gyro readings). */
om_vec3 om_cgo_get_bias(const om_cgo *f);
/** @brief OM_CGO_* bits describing the last update. */
uint32_t om_cgo_get_flags(const om_cgo *f);
/** @brief Rejection counters since init/reset. */
om_cgo_stats om_cgo_get_stats(const om_cgo *f);
/** @brief 1 once the attitude has been initialised (first valid sample or set_quat). */
int om_cgo_is_initialised(const om_cgo *f);

#ifdef __cplusplus
}
#endif
#endif /* OM_CGO_H */
