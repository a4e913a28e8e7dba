/* test_usque.c - USQUE (om_usque.h): input contract, fault handling, convergence. */
#include <stdlib.h>
#include <string.h>

#include "om_test.h"
#include "openmotion/om_math.h"
#include "openmotion/om_usque.h"

/* ---- a tiny deterministic generator (no simulator in C unit tests) ---------------- */
typedef struct gen {
    om_quat q;       /* truth, sensor-to-NED */
    uint32_t t_us;
    uint32_t seed;
    om_vec3 bias;    /* true gyro bias */
    double t;
    int still;       /* 1: no rotation (rest) */
} gen;

static om_real urand(gen *g) /* uniform in [-1, 1) */
{
    g->seed = g->seed * 1664525u + 1013904223u;
    return (om_real)((double)(g->seed >> 8) / 8388608.0 - 1.0);
}

#define DT_US 10000u /* 100 Hz */
#define FIELD_UT OM_R(50.0)
#define DIP_RAD OM_R(1.0472) /* 60 deg */

static void gen_init(gen *g, om_quat q0, om_vec3 bias)
{
    g->q = q0;
    g->t_us = 1000u;
    g->seed = 12345u;
    g->bias = bias;
    g->t = 0.0;
    g->still = 0;
}

static om_vec3 gen_rate(const gen *g)
{
    double t = g->t;
    if (g->still) return om_v3(OM_R(0.0), OM_R(0.0), OM_R(0.0));
    return om_v3((om_real)(0.3 * sin(0.5 * t)), (om_real)(0.2 * cos(0.3 * t)), (om_real)(0.4 * sin(0.2 * t + 1.0)));
}

/* next sample: all three sensors, small noise (0.02 m/s^2, 0.2 uT, 1e-3 rad/s) */
static om_imu_sample gen_next(gen *g)
{
    om_imu_sample s;
    om_vec3 w = gen_rate(g);
    g->q = om_quat_integrate(g->q, w, OM_R(0.01));
    g->t += 0.01;
    g->t_us += DT_US;
    s.t_us = g->t_us;
    s.has = OM_HAS_GYRO | OM_HAS_ACC | OM_HAS_MAG;
    s.gyro_rad_s = om_v3(w.x + g->bias.x + OM_R(1e-3) * urand(g), w.y + g->bias.y + OM_R(1e-3) * urand(g),
                         w.z + g->bias.z + OM_R(1e-3) * urand(g));
    s.acc_m_s2 = om_quat_rotate_inv(g->q, om_v3(OM_R(0.0), OM_R(0.0), -OM_GRAVITY_M_S2));
    s.acc_m_s2 = om_v3(s.acc_m_s2.x + OM_R(0.02) * urand(g), s.acc_m_s2.y + OM_R(0.02) * urand(g),
                       s.acc_m_s2.z + OM_R(0.02) * urand(g));
    s.mag_ut = om_quat_rotate_inv(g->q, om_v3(FIELD_UT * om_cos(DIP_RAD), OM_R(0.0), FIELD_UT * om_sin(DIP_RAD)));
    s.mag_ut = om_v3(s.mag_ut.x + OM_R(0.2) * urand(g), s.mag_ut.y + OM_R(0.2) * urand(g),
                     s.mag_ut.z + OM_R(0.2) * urand(g));
    return s;
}

static om_real quat_err_deg(const om_usque *f, om_quat truth_ned)
{
    return om_quat_angle(om_quat_to_ned(om_usque_get_quat(f), f->cfg.frame), truth_ned) * OM_RAD2DEG;
}

/* inclination part of the earth-frame error (BROAD definition) */
static om_real incl_err_deg(const om_usque *f, om_quat truth_ned)
{
    om_quat d = om_quat_mul(om_quat_to_ned(om_usque_get_quat(f), f->cfg.frame), om_quat_conj(truth_ned));
    return OM_R(2.0) * om_atan2(om_sqrt(d.x * d.x + d.y * d.y), om_sqrt(d.w * d.w + d.z * d.z)) * OM_RAD2DEG;
}

static int same_state(const om_usque *a, const om_usque *b)
{
    om_real pa[36], pb[36];
    om_quat qa = om_usque_get_quat(a), qb = om_usque_get_quat(b);
    om_vec3 ba = om_usque_get_bias(a), bb = om_usque_get_bias(b);
    om_usque_get_covariance(a, pa);
    om_usque_get_covariance(b, pb);
    return memcmp(&qa, &qb, sizeof qa) == 0 && memcmp(&ba, &bb, sizeof ba) == 0 && memcmp(pa, pb, sizeof pa) == 0;
}

static int state_finite(const om_usque *f)
{
    om_real p[36];
    int i;
    om_quat q = om_usque_get_quat(f);
    om_usque_get_covariance(f, p);
    for (i = 0; i < 36; i++)
        if (!om_isfinite(p[i])) return 0;
    return om_quat_isfinite(q) && om_v3_isfinite(om_usque_get_bias(f)) &&
           om_fabs(om_quat_norm(q) - OM_R(1.0)) < OM_R(1e-5);
}

static om_usque make(int use_mag)
{
    om_usque f;
    om_usque_config c = OM_USQUE_CONFIG_DEFAULT;
    c.use_mag = use_mag;
    if (om_usque_init(&f, &c) != OM_OK) printf("  init failed\n");
    return f;
}

static void run(om_usque *f, gen *g, int n)
{
    int i;
    for (i = 0; i < n; i++) {
        om_imu_sample s = gen_next(g);
        {
            om_status r = om_usque_update(f, &s);
            (void)r;
        }
    }
}

/* ---- tests ------------------------------------------------------------------------ */

static void test_usque_config_validation(void)
{
    om_usque f;
    om_usque_config c = OM_USQUE_CONFIG_DEFAULT;
    OM_CHECK(om_usque_init(&f, &c) == OM_OK);
    OM_CHECK(om_usque_init(NULL, &c) == OM_E_ARG);
    OM_CHECK(om_usque_init(&f, NULL) == OM_E_ARG);
#define BAD(field, val)                                   \
    do {                                                  \
        om_usque_config b = OM_USQUE_CONFIG_DEFAULT;      \
        b.field = val;                                    \
        OM_CHECK(om_usque_init(&f, &b) == OM_E_ARG);      \
    } while (0)
    BAD(sigma_v_rad_s, OM_R(0.0));
    BAD(sigma_v_rad_s, OM_R(-1.0));
    BAD(sigma_u_rad_s2, (om_real)NAN);
    BAD(sigma_rel_sqrt_s, OM_R(-0.1));
    BAD(obs.sigma_acc_m_s2, OM_R(0.0));
    BAD(obs.sigma_mag_ut, (om_real)INFINITY);
    BAD(acc_tau_s, OM_R(-1.0));
    BAD(grp_a, OM_R(1.5));
    BAD(grp_a, OM_R(-0.1));
    BAD(grp_f, OM_R(-1.0));
    BAD(lambda, OM_R(-1.0));
    BAD(p0_att_rad, OM_R(0.0));
    BAD(p0_bias_rad_s, OM_R(2.0));
    BAD(max_dt_s, OM_R(0.0));
    BAD(nis_acc, OM_R(0.0));
    BAD(use_mag, 2);
    BAD(frame, (om_frame)7);
    BAD(recover_s, OM_R(0.0));
#undef BAD
    /* a valid non-default GRP pair is accepted (a = 0: f = 2 gives the Gibbs-like GRP) */
    c.grp_a = OM_R(0.0);
    c.grp_f = OM_R(2.0);
    OM_CHECK(om_usque_init(&f, &c) == OM_OK);
}

static void test_usque_waits_for_acc_and_takes_a_late_field(void)
{
    om_usque f = make(1);
    gen g;
    om_imu_sample s;
    gen_init(&g, om_quat_identity(), om_v3(0, 0, 0));
    s = gen_next(&g);
    s.has = OM_HAS_GYRO | OM_HAS_MAG;
    OM_CHECK(om_usque_update(&f, &s) == OM_E_NODATA);
    s = gen_next(&g);
    /* 9D without the magnetometer yet (late, or withheld until a calibration commits):
     * started on gravity alone; the first field restarts it with the heading */
    s.has = OM_HAS_GYRO | OM_HAS_ACC;
    OM_CHECK(om_usque_update(&f, &s) == OM_OK);
    OM_CHECK((om_usque_get_flags(&f) & OM_USQUE_INIT) != 0u);
    s = gen_next(&g);
    s.has = OM_HAS_GYRO | OM_HAS_ACC;
    OM_CHECK(om_usque_update(&f, &s) == OM_OK);
    OM_CHECK((om_usque_get_flags(&f) & OM_USQUE_INIT) == 0u);
    s = gen_next(&g);
    OM_CHECK(om_usque_update(&f, &s) == OM_OK);
    OM_CHECK((om_usque_get_flags(&f) & OM_USQUE_INIT) != 0u);
    /* the TRIAD initialisation is exact up to the 0.02 m/s^2 / 0.2 uT noise: < 0.5 deg */
    OM_CHECK_LE(quat_err_deg(&f, g.q), 0.5);
}

static void test_usque_rejects_nan_gyro(void)
{
    om_usque f = make(1), ref;
    gen g;
    om_imu_sample s;
    om_usque_stats st;
    gen_init(&g, om_quat_identity(), om_v3(0, 0, 0));
    run(&f, &g, 50);
    ref = f;
    s = gen_next(&g);
    s.gyro_rad_s.y = (om_real)NAN;
    OM_CHECK(om_usque_update(&f, &s) == OM_E_INPUT);
    OM_CHECK(same_state(&f, &ref));
    s.gyro_rad_s.y = (om_real)INFINITY;
    OM_CHECK(om_usque_update(&f, &s) == OM_E_INPUT);
    OM_CHECK(same_state(&f, &ref));
    om_usque_get_stats(&f, &st);
    OM_CHECK(st.input_rejected == 2u);
}

/* A reading that is NaN, Inf or zero must act exactly as if that sensor had no reading in
 * that sample (the state and covariance are not touched by it), and a sample with a NaN gyro
 * exactly as if the sample had been skipped. Run B gets the same data with those readings
 * marked absent / those samples dropped; A and B must stay bit-identical. */
static void test_usque_bad_vectors_equal_skipped_readings(void)
{
    om_usque a = make(1), b = make(1);
    gen g;
    int k, bad_reads = 0;
    om_usque_stats st;
    gen_init(&g, om_quat_from_euler(OM_R(0.3), OM_R(-0.2), OM_R(1.0)), om_v3(OM_R(0.01), OM_R(-0.02), OM_R(0.005)));
    for (k = 0; k < 3000; k++) {
        om_imu_sample s = gen_next(&g), sb = s;
        om_status ra, rb;
        int kind = -1;
        if (k > 5 && k % 97 == 0) kind = (k / 97) % 7;
        switch (kind) {
        case 0: s.acc_m_s2.x = (om_real)NAN; sb.has &= (uint8_t)~OM_HAS_ACC; break;
        case 1: s.acc_m_s2.z = (om_real)-INFINITY; sb.has &= (uint8_t)~OM_HAS_ACC; break;
        case 2: s.acc_m_s2 = om_v3(0, 0, 0); sb.has &= (uint8_t)~OM_HAS_ACC; break;
        case 3: s.mag_ut.y = (om_real)NAN; sb.has &= (uint8_t)~OM_HAS_MAG; break;
        case 4: s.mag_ut = om_v3(0, 0, 0); sb.has &= (uint8_t)~OM_HAS_MAG; break;
        case 5: s.mag_ut.x = (om_real)INFINITY; s.acc_m_s2.y = (om_real)NAN;
                sb.has &= (uint8_t)~(OM_HAS_MAG | OM_HAS_ACC); break;
        case 6: s.gyro_rad_s.z = (om_real)NAN; break; /* B skips the whole sample */
        default: break;
        }
        ra = om_usque_update(&a, &s);
        if (kind == 6) {
            OM_CHECK(ra == OM_E_INPUT);
        } else {
            rb = om_usque_update(&b, &sb);
            if (kind >= 0) {
                bad_reads++;
                OM_CHECK(ra == OM_PARTIAL);
                OM_CHECK((om_usque_get_flags(&a) & (OM_USQUE_REJECT_ACC | OM_USQUE_REJECT_MAG)) != 0u);
            } else {
                OM_CHECK(ra == rb);
            }
        }
        if (!same_state(&a, &b) || !state_finite(&a)) {
            printf("  diverged from the skipping run at sample %d (kind %d)\n", k, kind);
            OM_CHECK(0);
            break;
        }
    }
    om_usque_get_stats(&a, &st);
    OM_CHECK(st.obs.acc_invalid + st.obs.mag_invalid >= (uint32_t)bad_reads);
    /* still tracking: static-field 9D with 1e-3 rad/s gyro noise settles well below 2 deg */
    OM_CHECK_LE(quat_err_deg(&a, g.q), 2.0);
}

/* bad vectors at every step must never make the output non-finite */
static void test_usque_survives_garbage_every_step(void)
{
    om_usque f = make(1);
    gen g;
    int k;
    gen_init(&g, om_quat_identity(), om_v3(0, 0, 0));
    run(&f, &g, 20);
    for (k = 0; k < 500; k++) {
        om_imu_sample s = gen_next(&g);
        om_real junk[4] = {(om_real)NAN, (om_real)INFINITY, (om_real)-INFINITY, OM_R(1e30)};
        s.acc_m_s2 = om_v3(junk[k % 4], OM_R(1.0), junk[(k + 1) % 4]);
        s.mag_ut = om_v3(junk[(k + 2) % 4], junk[(k + 3) % 4], OM_R(0.0));
        if (k % 3 == 0) s.gyro_rad_s.x = junk[k % 4];
        {
            om_status r = om_usque_update(&f, &s);
            (void)r;
        }
        if (!state_finite(&f)) {
            printf("  non-finite state after garbage sample %d\n", k);
            OM_CHECK(0);
            break;
        }
    }
}

static void test_usque_bad_dt_rejected_and_timing_restarts(void)
{
    om_usque f = make(1), ref;
    gen g;
    om_imu_sample s;
    gen_init(&g, om_quat_identity(), om_v3(0, 0, 0));
    run(&f, &g, 30);
    ref = f;
    s = gen_next(&g);
    s.t_us = f.t_prev; /* dt == 0 */
    OM_CHECK(om_usque_update(&f, &s) == OM_E_INPUT);
    OM_CHECK(same_state(&f, &ref));
    s.t_us = f.t_prev - 5000u; /* backwards: wraps to a huge dt */
    OM_CHECK(om_usque_update(&f, &s) == OM_E_INPUT);
    OM_CHECK(same_state(&f, &ref));
    s.t_us = f.t_prev + 2000000u; /* 2 s > max_dt 0.5 s */
    OM_CHECK(om_usque_update(&f, &s) == OM_E_INPUT);
    OM_CHECK(same_state(&f, &ref));
    /* timing restarted at that sample: the next regular one is accepted */
    g.t_us = s.t_us;
    s = gen_next(&g);
    OM_CHECK(om_usque_update(&f, &s) >= 0);
    OM_CHECK(state_finite(&f));
}

/* A covariance that is not positive definite (set on purpose) makes the sigma-point Cholesky
 * fail: the step is aborted with quaternion, bias and covariance exactly as before. */
static void test_usque_cholesky_failure_restores_state(void)
{
    om_usque f = make(1), ref;
    gen g;
    om_imu_sample s;
    om_usque_stats st;
    om_real p[36];
    int i;
    gen_init(&g, om_quat_identity(), om_v3(0, 0, 0));
    run(&f, &g, 100);
    om_usque_get_covariance(&f, p);
    p[0 * 6 + 1] = p[1 * 6 + 0] = OM_R(3.0) * om_sqrt(p[0] * p[7]); /* |corr| = 3 > 1 */
    OM_CHECK(om_usque_set_covariance(&f, p) == OM_OK);
    ref = f;
    s = gen_next(&g);
    OM_CHECK(om_usque_update(&f, &s) == OM_E_NUMERIC);
    OM_CHECK((om_usque_get_flags(&f) & OM_USQUE_NUMERIC) != 0u);
    OM_CHECK(same_state(&f, &ref));
    om_usque_get_stats(&f, &st);
    OM_CHECK(st.numeric_fail == 1u);
    /* the same bad P fails again; after the second failure in a row the covariance is
     * reset to its (valid) diagonal, and the filter carries on */
    s = gen_next(&g);
    OM_CHECK(om_usque_update(&f, &s) == OM_E_NUMERIC);
    om_usque_get_stats(&f, &st);
    OM_CHECK(st.cov_resets == 1u);
    for (i = 0; i < 500; i++) {
        s = gen_next(&g);
        OM_CHECK(om_usque_update(&f, &s) >= 0);
    }
    OM_CHECK(state_finite(&f));
    OM_CHECK_LE(quat_err_deg(&f, g.q), 2.0);
    /* set_covariance refuses what cannot be a covariance */
    p[1] = OM_R(0.5);
    OM_CHECK(om_usque_set_covariance(&f, p) == OM_E_ARG); /* asymmetric */
    p[1] = p[6];
    p[0] = OM_R(-1.0);
    OM_CHECK(om_usque_set_covariance(&f, p) == OM_E_ARG); /* negative variance */
}

/* 180 deg initial error (caller-given attitude upside down): the innovation gate refuses the
 * gravity readings, the persistent refusal re-opens the covariance, and the unscented update
 * brings the estimate back. */
static void test_usque_converges_from_upside_down(void)
{
    int use_mag;
    for (use_mag = 0; use_mag <= 1; use_mag++) {
        om_usque f = make(use_mag);
        gen g;
        om_imu_sample s;
        om_usque_stats st;
        om_quat q0 = om_quat_from_euler(OM_R(0.2), OM_R(0.1), OM_R(0.5));
        gen_init(&g, q0, om_v3(0, 0, 0));
        OM_CHECK(om_usque_set_quat(&f, om_quat_mul(q0, om_quat_from_rotvec(om_v3(OM_PI, 0, 0)))) == OM_OK);
        s = gen_next(&g);
        {
            om_status r = om_usque_update(&f, &s);
            (void)r;
        }
        OM_CHECK_LE(150.0, incl_err_deg(&f, g.q));
        run(&f, &g, 6000); /* 60 s */
        om_usque_get_stats(&f, &st);
        printf("  %s: after 60 s incl %.3f deg, total %.3f deg, %u recoveries, mag norm %u dip %u nis %u degen %u\n", use_mag ? "9D" : "6D",
               (double)incl_err_deg(&f, g.q), (double)quat_err_deg(&f, g.q), st.recoveries, st.obs.mag_norm, st.obs.mag_dip, st.obs.mag_nis, st.obs.mag_degenerate);
        OM_CHECK_LE(incl_err_deg(&f, g.q), 1.0);
        if (use_mag) OM_CHECK_LE(quat_err_deg(&f, g.q), 3.0);
        OM_CHECK(state_finite(&f));
    }
}

/* accelerometer at 1/2, magnetometer at 1/10 of the gyro rate, through the has bits */
static void test_usque_multirate_tracks(void)
{
    om_usque f = make(1);
    gen g;
    int k;
    gen_init(&g, om_quat_from_euler(OM_R(-0.4), OM_R(0.3), OM_R(2.0)), om_v3(OM_R(0.01), 0, OM_R(-0.01)));
    for (k = 0; k < 6000; k++) {
        om_imu_sample s = gen_next(&g);
        om_status r;
        if (k > 0 && k % 2) s.has &= (uint8_t)~OM_HAS_ACC;
        if (k > 0 && k % 10) s.has &= (uint8_t)~OM_HAS_MAG;
        r = om_usque_update(&f, &s);
        if (k > 0) OM_CHECK(r >= 0); /* absent readings are not rejections */
    }
    OM_CHECK_LE(quat_err_deg(&f, g.q), 2.0);
}

/* a constant gyro bias is learned: 0.02 rad/s per axis, 2 minutes of rotation */
static void test_usque_estimates_gyro_bias(void)
{
    om_usque f = make(1);
    gen g;
    om_vec3 b, e;
    gen_init(&g, om_quat_identity(), om_v3(OM_R(0.02), OM_R(-0.02), OM_R(0.015)));
    run(&f, &g, 12000);
    b = om_usque_get_bias(&f);
    e = om_v3_sub(b, g.bias);
    printf("  bias error %.5f %.5f %.5f rad/s\n", (double)e.x, (double)e.y, (double)e.z);
    /* 1e-3 rad/s gyro noise, 120 s of observability through rotation: ~1e-4 achievable;
     * 2e-3 rad/s (10% of the bias) is a loose bound that still fails without estimation */
    OM_CHECK_LE(om_v3_norm(e), 2e-3);
}

static void test_usque_enu_frame_is_ned_rotated(void)
{
    om_usque n = make(1), e;
    om_usque_config c = OM_USQUE_CONFIG_DEFAULT;
    gen g1, g2;
    c.frame = OM_FRAME_ENU;
    OM_CHECK(om_usque_init(&e, &c) == OM_OK);
    gen_init(&g1, om_quat_identity(), om_v3(0, 0, 0));
    gen_init(&g2, om_quat_identity(), om_v3(0, 0, 0));
    run(&n, &g1, 500);
    run(&e, &g2, 500);
    OM_CHECK_LE(om_quat_angle(om_quat_from_ned(om_usque_get_quat(&n), OM_FRAME_ENU), om_usque_get_quat(&e)), 1e-5);
}

/* A recorded run: 40 s of 9D motion with one magnetometer reading turned 30 deg in heading
 * (passes the norm/dip gates, fails the heading innovation test), one accelerometer low-pass
 * made invalid (restarted from the reading), then 10 s at rest (zero-rate bias updates).
 * The final attitude, bias and covariance diagonal are compared with the values recorded from
 * the -O2 build of the same precision (host gcc, x86-64). This pins the size-build forms of
 * om_usque.c (-Os, __OPTIMIZE_SIZE__, run by make check-unit SIZE=1), which must compute the
 * same filter. Tolerances: the float -Os build (the whole library at -Os, every size form in
 * it) differs from the float -O2 one by 6e-7 rad, 0 rad/s and 3e-6 relative on the
 * covariance diagonal after these 4000 steps; float and double differ by 1.5e-4 rad, 2e-6 rad/s
 * and 0.1%, i.e. a rounding-level change anywhere is amplified to ~1e-6 rad here, a change of
 * float-vs-double size to ~1e-4. The bounds (1e-5 rad, 2e-7 rad/s, 1e-4 relative) sit between
 * the two: ulp-level reformulations pass, a wrong term fails. */
#define REC_ATT_TOL_RAD 1e-5
#define REC_BIAS_TOL_RAD_S 2e-7
#define REC_REL_TOL 1e-4
static void test_usque_matches_recorded_run(void)
{
    /* recorded: float and double -O2 builds, this scenario (OM_USQUE_PRINT=1 prints the values);
     * re-recorded when the magnetometer noise became a density at 100 Hz (the default
     * mag_noise_dt_s of 3.5 ms: each reading's variance x 0.35); again when the accelerometer
     * low-pass started as a running mean (the first 2.5 s, and the restart at k = 2500) */
    static const double rec[2][13] = {
        {-0.0986287743, -0.106999204, 0.712081909, 0.686850011, 0.0101489574, -0.0196953844, 0.00487574935,
         2.4396817e-05, 9.15923181e-07, 2.49757722e-05, 6.95270952e-09, 6.67601174e-09, 6.93959423e-09},
        {-0.0985963561, -0.106942985, 0.712097166, 0.686847569, 0.0101492157, -0.0196944592, 0.00487392781,
         2.43965377e-05, 9.15965233e-07, 2.49716916e-05, 6.9615551e-09, 6.68452024e-09, 6.94849007e-09}};
    const double *q_rec = rec[sizeof(om_real) == sizeof(double)], *b_rec = q_rec + 4, *pd_rec = q_rec + 7;
    om_usque f;
    om_usque_config c = OM_USQUE_CONFIG_DEFAULT;
    gen g;
    om_usque_stats st;
    om_real p[36];
    om_quat q, qr;
    om_vec3 b;
    int k, nis_seen = 0, restart_ok = 0;
    double prel = 0.0;
    c.obs.sigma_mag_ut = OM_R(1.0); /* heading sigma ~0.04 rad: the heading test can refuse 30 deg */
    OM_CHECK(om_usque_init(&f, &c) == OM_OK);
    gen_init(&g, om_quat_from_euler(OM_R(0.3), OM_R(-0.2), OM_R(1.0)), om_v3(OM_R(0.01), OM_R(-0.02), OM_R(0.005)));
    for (k = 0; k < 4000; k++) {
        om_imu_sample s;
        om_status r;
        if (k == 3000) g.still = 1;
        s = gen_next(&g);
        if (k == 2000) { /* the field turned 30 deg about the vertical */
            om_quat rz = om_quat_from_euler(OM_R(0.0), OM_R(0.0), OM_R(0.5236));
            om_vec3 m = om_v3(FIELD_UT * om_cos(DIP_RAD), OM_R(0.0), FIELD_UT * om_sin(DIP_RAD));
            s.mag_ut = om_quat_rotate_inv(g.q, om_quat_rotate(rz, m));
        }
        if (k == 2500) f.acc_lp = om_v3((om_real)NAN, OM_R(0.0), OM_R(0.0)); /* an overflowed low-pass */
        r = om_usque_update(&f, &s);
        if (k == 2000) nis_seen = (om_usque_get_flags(&f) & OM_USQUE_GATE_MAG_NIS) != 0u && r == OM_PARTIAL;
        if (k == 2500) /* restarted from this reading (then turned by the small correction) */
            restart_ok = om_v3_isfinite(f.acc_lp) && om_v3_norm(om_v3_sub(f.acc_lp, s.acc_m_s2)) < OM_R(1e-2);
    }
    OM_CHECK(nis_seen);
    OM_CHECK(restart_ok);
    om_usque_get_stats(&f, &st);
    OM_CHECK(st.rest_updates > 50u);
    OM_CHECK(st.obs.mag_nis >= 1u);
    q = om_quat_to_ned(om_usque_get_quat(&f), f.cfg.frame);
    b = om_usque_get_bias(&f);
    om_usque_get_covariance(&f, p);
    qr = om_q((om_real)q_rec[0], (om_real)q_rec[1], (om_real)q_rec[2], (om_real)q_rec[3]);
    for (k = 0; k < 6; k++) {
        double rel = ((double)p[k * 7] - pd_rec[k]) / pd_rec[k];
        if ((rel < 0 ? -rel : rel) > prel) prel = rel < 0 ? -rel : rel;
    }
    if (getenv("OM_USQUE_PRINT") != NULL) {
        printf("{%.9g, %.9g, %.9g, %.9g, %.9g, %.9g, %.9g", (double)q.w, (double)q.x, (double)q.y, (double)q.z,
               (double)b.x, (double)b.y, (double)b.z);
        for (k = 0; k < 6; k++) printf(", %.9g", (double)p[k * 7]);
        printf("}\n");
    }
    printf("  vs recorded: attitude %.3g rad, bias %.3g %.3g %.3g rad/s, P diagonal %.3g relative (%u rest updates)\n",
           (double)om_quat_angle(q, qr), (double)b.x - b_rec[0], (double)b.y - b_rec[1], (double)b.z - b_rec[2], prel,
           st.rest_updates);
    OM_CHECK_LE(om_quat_angle(q, qr), REC_ATT_TOL_RAD);
    OM_CHECK_LE(om_fabs(b.x - (om_real)b_rec[0]), REC_BIAS_TOL_RAD_S);
    OM_CHECK_LE(om_fabs(b.y - (om_real)b_rec[1]), REC_BIAS_TOL_RAD_S);
    OM_CHECK_LE(om_fabs(b.z - (om_real)b_rec[2]), REC_BIAS_TOL_RAD_S);
    OM_CHECK_LE(prel, REC_REL_TOL);
}

/* A start in motion (as test_mekf): the first reading carries a linear acceleration of
 * 5.4 m/s^2, so the attitude taken from it is ~30 deg off; the device is still and every later
 * reading clean. The low-pass starts as a running mean, so that reading weighs 1/n after n
 * readings instead of e^(-t/acc_tau_s) (45 % after 2 s). Measured before: 17.1 deg of tilt error
 * after 2 s, 16.7 deg of error after 10 s; after: 0.34 and 0.42 deg. */
#define USQUE_START_TILT_2S_DEG 1.0
/* As om_mekf (test_mekf_lasting_field_change_relearned_in_motion_not_at_rest): a lasting
 * change of the field, 30 % stronger, is learned again after field_relearn_s of it in motion;
 * at rest (the field also turned 30 deg in heading) it is never learned and the heading holds. */
static void test_usque_lasting_field_change_relearned_in_motion_not_at_rest(void)
{
    int moving;
    for (moving = 0; moving < 2; moving++) {
        om_usque f = make(1);
        gen g;
        om_vec3 fnew = om_v3(OM_R(1.3) * FIELD_UT * om_cos(DIP_RAD), OM_R(0.0), OM_R(1.3) * FIELD_UT * om_sin(DIP_RAD));
        int k, used = 0, late = 0;
        OM_CHECK_NEAR(f.cfg.field_relearn_s, 20.0, 0.0); /* the default this test is written for */
        if (!moving) fnew = om_quat_rotate(om_quat_from_euler(OM_R(0.0), OM_R(0.0), OM_R(0.5236)), fnew);
        gen_init(&g, om_quat_from_euler(OM_R(0.3), OM_R(-0.2), OM_R(1.0)), om_v3(OM_R(0.0), OM_R(0.0), OM_R(0.0)));
        g.still = !moving;
        for (k = 0; k < 7000; k++) { /* 70 s */
            om_imu_sample s = gen_next(&g);
            om_status r;
            if (g.t >= 10.0) s.mag_ut = om_quat_rotate_inv(g.q, fnew);
            r = om_usque_update(&f, &s);
            (void)r;
            if (g.t >= 40.0) {
                late++;
                used += (om_usque_get_flags(&f) & OM_USQUE_MAG_USED) != 0u;
            }
        }
        if (moving) {
            OM_CHECK(used > late * 9 / 10);
        } else {
            OM_CHECK(used == 0);
        }
        OM_CHECK_LE(quat_err_deg(&f, g.q), 1.0);
    }
}

/* Time (s) for the tilt to cover 63 % of a 5 deg step of the gravity direction (turned about
 * the sensor x axis) on a still device at 100 Hz whose accelerometer has a reading every
 * `every`-th sample only (as test_mekf's tilt_step_t63). */
static om_real tilt_step_t63(int every)
{
    om_usque f;
    om_usque_config c = OM_USQUE_CONFIG_DEFAULT;
    gen g;
    const om_quat turn = om_quat_from_rotvec(om_v3(OM_R(5.0) * OM_DEG2RAD, OM_R(0.0), OM_R(0.0)));
    om_quat q_new;
    om_real t63 = OM_R(-1.0), e0 = OM_R(0.0);
    int k, n0 = 2000, n = n0 + 1500;
    c.sigma_v_rad_s = OM_R(0.01);  /* a tilt time constant of seconds */
    c.rest_gyro_rad_s = OM_R(0.0); /* no rest updates: the same model at every rate */
    gen_init(&g, om_quat_from_euler(OM_R(0.1), OM_R(-0.05), OM_R(0.3)), om_v3(OM_R(0.0), OM_R(0.0), OM_R(0.0)));
    g.still = 1;
    q_new = om_quat_mul(g.q, om_quat_conj(turn));
    OM_CHECK(om_usque_init(&f, &c) == OM_OK);
    for (k = 0; k < n; k++) {
        om_imu_sample s = gen_next(&g);
        if (k >= n0) s.acc_m_s2 = om_quat_rotate(turn, s.acc_m_s2);
        if (k % every != 0) s.has = (uint8_t)(s.has & ~OM_HAS_ACC);
        {
            om_status r = om_usque_update(&f, &s);
            (void)r;
        }
        if (k >= n0) {
            om_real e = incl_err_deg(&f, q_new);
            if (k == n0) {
                e0 = e;
            } else if (t63 < OM_R(0.0) && e < e0 * OM_R(0.3679)) {
                t63 = (om_real)(k - n0) * OM_R(0.01);
            }
        }
    }
    OM_CHECK(e0 > OM_R(4.5)); /* the step was seen whole */
    OM_CHECK(t63 > OM_R(0.0));
    return t63;
}

/* Multi-rate input, as om_mekf: an accelerometer reading every n-th sample stands for the n
 * samples' time since the last one (low-pass gain, noise density). Measured: 3.77 s with the
 * accelerometer at 100 Hz, 3.76 s at 25 Hz; before (each reading as one sample), 9.23 s at
 * 25 Hz. */
static void test_usque_tilt_time_constant_independent_of_acc_rate(void)
{
    om_real a = tilt_step_t63(1), b = tilt_step_t63(4);
    if (getenv("OM_USQUE_PRINT") != NULL) {
        printf("tilt t63: acc every sample %.3f s, every 4th %.3f s\n", (double)a, (double)b);
    }
    OM_CHECK_LE(om_fabs(b / a - OM_R(1.0)), 0.1);
}

static void test_usque_start_in_motion_first_reading_does_not_linger(void)
{
    om_usque f;
    om_usque_config c = OM_USQUE_CONFIG_DEFAULT;
    gen g;
    int k;
    gen_init(&g, om_quat_from_euler(OM_R(0.2), OM_R(-0.3), OM_R(2.0)), om_v3(OM_R(0.0), OM_R(0.0), OM_R(0.0)));
    g.still = 1;
    OM_CHECK(om_usque_init(&f, &c) == OM_OK);
    for (k = 0; k < 1000; k++) {
        om_imu_sample s = gen_next(&g);
        if (k == 0) {
            s.acc_m_s2 = om_v3_add(s.acc_m_s2, om_quat_rotate_inv(g.q, om_v3(OM_R(5.0), OM_R(2.0), OM_R(0.0))));
        }
        OM_CHECK(om_usque_update(&f, &s) >= OM_OK);
        if (k == 0) {
            OM_CHECK(incl_err_deg(&f, g.q) > OM_R(25.0)); /* the bad start */
        }
        if (k == 200) {
            if (getenv("OM_USQUE_PRINT") != NULL) {
                printf("start in motion: tilt %.3f deg at 2 s\n", (double)incl_err_deg(&f, g.q));
            }
            OM_CHECK_LE(incl_err_deg(&f, g.q), USQUE_START_TILT_2S_DEG);
        }
    }
    if (getenv("OM_USQUE_PRINT") != NULL) {
        printf("start in motion: %.3f deg at 10 s\n", (double)quat_err_deg(&f, g.q));
    }
    OM_CHECK_LE(quat_err_deg(&f, g.q), 1.5);
}

/* A magnet carried with the sensor (as test_mekf_readings_next_to_a_magnet_are_doubted: a
 * body-fixed offset of 0.4 of BROAD trial 32's, 23 uT, against this 50 uT field) in motion
 * from 20 to 60 s: the gates refuse the readings whose magnitude or dip it changes and pass
 * those where it mostly turns the field about the vertical. The doubt (mag_doubt_tau_s)
 * counts a passed reading by the share of its neighbours the gates passed. Heading RMSE over
 * the 40 s with the magnet; 20 s after it is gone the doubt has decayed. */
/* one update whose status the caller does not need (the flags and the state tell) */
static void upd(om_usque *f, const om_imu_sample *s)
{
    om_status r = om_usque_update(f, s);
    (void)r;
}

static void usque_magnet_run(om_real tau_s, om_real *rmse_deg, om_real *after_deg, int *gated, int *used,
                             om_real *doubt)
{
    /* test_mekf's scenario: noise-free readings at the BROAD rate, its motion and its field
     * (NED, 44 uT, 69 deg dip); at rest for the first 5 s */
    const om_vec3 field = {OM_R(16.0), OM_R(0.0), OM_R(41.0)};
    const om_vec3 magnet = {OM_R(-2.6), OM_R(-0.5), OM_R(23.1)};
    const uint32_t dt_us = 3500u;
    const double dt = dt_us * 1e-6;
    om_usque f;
    om_usque_config c = OM_USQUE_CONFIG_DEFAULT;
    om_quat qt = om_quat_from_euler(OM_R(0.3), OM_R(-0.2), OM_R(1.0));
    double se = 0.0;
    int k, n = (int)(80.0 / dt), m = 0;
    c.mag_doubt_tau_s = tau_s;
    *gated = *used = 0;
    OM_CHECK(om_usque_init(&f, &c) == OM_OK);
    for (k = 0; k < n; k++) {
        double t = k * dt;
        om_vec3 w = om_v3(OM_R(0.0), OM_R(0.0), OM_R(0.0));
        om_imu_sample s;
        if (t >= 5.0)
            w = om_v3((om_real)(0.8 * sin(0.9 * t) + 0.3 * sin(2.3 * t + 1.0)),
                      (om_real)(-0.6 * cos(0.7 * t) + 0.2 * sin(1.9 * t)),
                      (om_real)(1.0 * sin(0.4 * t + 1.0) + 0.3 * cos(1.3 * t)));
        qt = om_quat_integrate(qt, w, (om_real)dt);
        s.t_us = (uint32_t)k * dt_us;
        s.has = OM_HAS_GYRO | OM_HAS_ACC | OM_HAS_MAG;
        s.gyro_rad_s = w;
        s.acc_m_s2 = om_quat_rotate_inv(qt, om_v3(OM_R(0.0), OM_R(0.0), -OM_GRAVITY_M_S2));
        s.mag_ut = om_quat_rotate_inv(qt, field);
        if (t >= 20.0 && t < 60.0) {
            uint32_t fl;
            om_quat d;
            om_real h;
            s.mag_ut = om_v3_add(s.mag_ut, magnet);
            upd(&f, &s);
            fl = om_usque_get_flags(&f);
            *gated += (fl & OM_USQUE_GATE_MAG) != 0u;
            *used += (fl & OM_USQUE_MAG_USED) != 0u;
            /* heading error: the yaw of q_est q_true^-1 (earth frame) */
            d = om_quat_mul(om_quat_to_ned(om_usque_get_quat(&f), f.cfg.frame), om_quat_conj(qt));
            h = OM_R(2.0) * om_atan2(d.z, d.w);
            h = h > OM_PI ? h - OM_R(2.0) * OM_PI : (h < -OM_PI ? h + OM_R(2.0) * OM_PI : h);
            se += (double)(h * h);
            m++;
        } else {
            upd(&f, &s);
        }
    }
    *rmse_deg = (om_real)sqrt(se / m) * OM_RAD2DEG;
    *after_deg = quat_err_deg(&f, qt);
    *doubt = f.mag_doubt;
}

static void test_usque_readings_next_to_a_magnet_are_doubted(void)
{
    om_real r0, r1, a0, a1, d0, d1;
    int g0, g1, u0, u1;
    om_usque_config c = OM_USQUE_CONFIG_DEFAULT;
    OM_CHECK_NEAR(c.mag_doubt_tau_s, 2.0, 0.0); /* the default, as om_mekf */
    usque_magnet_run(OM_R(0.0), &r0, &a0, &g0, &u0, &d0);
    usque_magnet_run(c.mag_doubt_tau_s, &r1, &a1, &g1, &u1, &d1);
    printf("  magnet: off rmse %.3f deg after %.3f gated %d used %d; on rmse %.3f after %.3f gated %d used %d\n",
           (double)r0, (double)a0, g0, u0, (double)r1, (double)a1, g1, u1);
    OM_CHECK(g1 > 0 && u1 > 0); /* both kinds of reading occur */
    OM_CHECK_LE(r1, OM_R(0.5) * r0);
    OM_CHECK_LE(a1, 0.5);
    OM_CHECK(d0 == OM_R(0.0));
    OM_CHECK_LE(d1, 1e-3); /* 10 time constants after the magnet: the field counts in full */
}

/* Without a disturbance the doubt stays 0: the default run equals the run with it off, bit
 * for bit */
static void test_usque_doubt_leaves_a_clean_field_alone(void)
{
    om_usque a, b;
    om_usque_config ca = OM_USQUE_CONFIG_DEFAULT, cb = OM_USQUE_CONFIG_DEFAULT;
    gen g;
    int k;
    cb.mag_doubt_tau_s = OM_R(0.0);
    OM_CHECK(om_usque_init(&a, &ca) == OM_OK);
    OM_CHECK(om_usque_init(&b, &cb) == OM_OK);
    gen_init(&g, om_quat_from_euler(OM_R(0.3), OM_R(-0.2), OM_R(1.0)), om_v3(OM_R(0.01), OM_R(-0.02), OM_R(0.005)));
    for (k = 0; k < 20000; k++) {
        om_imu_sample s = gen_next(&g);
        upd(&a, &s);
        upd(&b, &s);
    }
    OM_CHECK(same_state(&a, &b));
    OM_CHECK(a.mag_doubt == OM_R(0.0));
}

int main(void)
{
    OM_RUN(test_usque_config_validation);
    OM_RUN(test_usque_waits_for_acc_and_takes_a_late_field);
    OM_RUN(test_usque_rejects_nan_gyro);
    OM_RUN(test_usque_bad_vectors_equal_skipped_readings);
    OM_RUN(test_usque_survives_garbage_every_step);
    OM_RUN(test_usque_bad_dt_rejected_and_timing_restarts);
    OM_RUN(test_usque_cholesky_failure_restores_state);
    OM_RUN(test_usque_converges_from_upside_down);
    OM_RUN(test_usque_multirate_tracks);
    OM_RUN(test_usque_tilt_time_constant_independent_of_acc_rate);
    OM_RUN(test_usque_estimates_gyro_bias);
    OM_RUN(test_usque_enu_frame_is_ned_rotated);
    OM_RUN(test_usque_matches_recorded_run);
    OM_RUN(test_usque_start_in_motion_first_reading_does_not_linger);
    OM_RUN(test_usque_lasting_field_change_relearned_in_motion_not_at_rest);
    OM_RUN(test_usque_readings_next_to_a_magnet_are_doubted);
    OM_RUN(test_usque_doubt_leaves_a_clean_field_alone);
    OM_TEST_END("test_usque");
}
