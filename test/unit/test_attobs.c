/* test_attobs.c - the shared vector-measurement model (om_attobs). */
#include <stddef.h>
#include "om_test.h"
#include "openmotion/om_attobs.h"
#include "openmotion/om_rng.h"

/* float: quaternion/rotation round-off is a few 1e-7; 1e-5 leaves margin but catches a
 * wrong sign or axis (errors of order 1). */
#define TOL (OM_REAL_IS_DOUBLE ? 1e-12 : 1e-5)

static om_attobs_config cfg0(void)
{
    om_attobs_config c = OM_ATTOBS_CONFIG_DEFAULT;
    return c;
}

static void test_attobs_default_config_is_valid_and_bad_values_refused(void)
{
    om_attobs_config c = cfg0();
    OM_CHECK(om_attobs_config_check(&c) == OM_OK);
    OM_CHECK(om_attobs_config_check(NULL) == OM_E_ARG);
    c.sigma_acc_m_s2 = OM_R(0.0);
    OM_CHECK(om_attobs_config_check(&c) == OM_E_ARG);
    c = cfg0();
    c.acc_adapt = OM_R(-1.0);
    OM_CHECK(om_attobs_config_check(&c) == OM_E_ARG);
    c = cfg0();
    c.mag_dip_gate_rad = (om_real)NAN;
    OM_CHECK(om_attobs_config_check(&c) == OM_E_ARG);
    c = cfg0();
    OM_CHECK(c.mag_noise_dt_s == OM_R(0.0)); /* per reading */
    OM_CHECK(c.field_confirm_s == OM_R(3.0));
    {
        /* the members that may be 0 (acc_adapt off, mag_noise_dt_s per reading,
           field_confirm_s never) or finite and positive; negative, NaN and infinity refused */
        static const size_t may_be_zero[] = {offsetof(om_attobs_config, acc_adapt),
                                             offsetof(om_attobs_config, mag_noise_dt_s),
                                             offsetof(om_attobs_config, field_confirm_s)};
        static const om_real bad[] = {OM_R(-0.001), (om_real)NAN, (om_real)INFINITY};
        unsigned k, j;
        for (k = 0; k < OM_COUNTOF(may_be_zero); k++) {
            om_real *v;
            c = cfg0();
            v = (om_real *)(void *)((char *)&c + may_be_zero[k]);
            *v = OM_R(0.0);
            OM_CHECK(om_attobs_config_check(&c) == OM_OK);
            *v = OM_R(0.0035);
            OM_CHECK(om_attobs_config_check(&c) == OM_OK);
            for (j = 0; j < OM_COUNTOF(bad); j++) {
                *v = bad[j];
                OM_CHECK(om_attobs_config_check(&c) == OM_E_ARG);
            }
        }
    }
}

static void test_attobs_mag_noise_is_a_density(void)
{
    /* variance x mag_noise_dt_s / dt: half the interval, twice the variance per reading (the
     * same information per second); no interval known, or per-reading noise: x 1 */
    om_attobs_config c = cfg0();
    om_attobs_heading h1, h2;
    om_quat q = om_quat_from_euler(OM_R(0.2), OM_R(0.1), OM_R(0.5));
    om_vec3 m = om_quat_rotate_inv(q, om_v3(OM_R(20.0), OM_R(0.0), OM_R(35.0)));
    OM_CHECK(om_attobs_mag_var_scale(&c, OM_R(0.01), OM_R(0.5)) == OM_R(1.0));
    c.mag_noise_dt_s = OM_R(0.004);
    OM_CHECK_NEAR(om_attobs_mag_var_scale(&c, OM_R(0.002), OM_R(0.5)), 2.0, 1e-6);
    OM_CHECK_NEAR(om_attobs_mag_var_scale(&c, OM_R(0.04), OM_R(0.5)), 0.1, 1e-6);
    OM_CHECK(om_attobs_mag_var_scale(&c, OM_R(0.0), OM_R(0.5)) == OM_R(1.0));
    /* an interval beyond the largest time step counts as that step */
    OM_CHECK_NEAR(om_attobs_mag_var_scale(&c, OM_R(3.0), OM_R(0.5)), 0.008, 1e-8);
    /* the scale multiplies the noise part only, not the tilt leakage */
    OM_CHECK(om_attobs_mag_heading(&c, q, m, OM_R(1e-3), OM_R(1.0), &h1) == OM_OK);
    OM_CHECK(om_attobs_mag_heading(&c, q, m, OM_R(1e-3), OM_R(3.0), &h2) == OM_OK);
    {
        double tn = 35.0 * 35.0 / (20.0 * 20.0), s2 = 1.0 / (20.0 * 20.0); /* sigma 1 uT, |m_h| 20 */
        OM_CHECK_NEAR(h1.var_rad2, s2 + tn * 1e-3, 1e-6);
        OM_CHECK_NEAR(h2.var_rad2, 3.0 * s2 + tn * 1e-3, 1e-6);
    }
}

static void test_attobs_up_is_rt_of_minus_z(void)
{
    om_quat q = om_quat_from_euler(OM_R(0.3), OM_R(-0.7), OM_R(2.0));
    om_mat3 r = om_quat_to_mat(q);
    om_vec3 up = om_attobs_up(q);
    OM_CHECK_NEAR(up.x, -r.m[2][0], TOL);
    OM_CHECK_NEAR(up.y, -r.m[2][1], TOL);
    OM_CHECK_NEAR(up.z, -r.m[2][2], TOL);
}

static void test_attobs_acc_rejects_nan_zero_and_gates_linear_acc(void)
{
    om_attobs_config c = cfg0();
    om_attobs_vec v;
    OM_CHECK(om_attobs_acc(&c, om_v3(OM_R(0.0), OM_R(0.0), OM_R(0.0)), &v) == OM_ATTOBS_INVALID);
    OM_CHECK(om_attobs_acc(&c, om_v3((om_real)NAN, OM_R(0.0), OM_R(9.8)), &v) == OM_ATTOBS_INVALID);
    OM_CHECK(om_attobs_acc(&c, om_v3((om_real)INFINITY, OM_R(0.0), OM_R(9.8)), &v) == OM_ATTOBS_INVALID);
    OM_CHECK(om_attobs_acc(&c, om_v3(OM_R(0.0), OM_R(0.0), OM_R(9.8)), &v) == 0u);
    OM_CHECK_NEAR(v.u.z, 1.0, TOL);
    /* ||a| - g| = 3 > gate 2 */
    OM_CHECK(om_attobs_acc(&c, om_v3(OM_R(0.0), OM_R(0.0), OM_R(12.8)), &v) == OM_ATTOBS_ACC_GATE);
    /* adaptive R grows with the linear acceleration */
    {
        om_attobs_vec a, b;
        (void)om_attobs_acc(&c, om_v3(OM_R(0.0), OM_R(0.0), OM_GRAVITY_M_S2), &a);
        (void)om_attobs_acc(&c, om_v3(OM_R(0.0), OM_R(3.0), OM_GRAVITY_M_S2), &b);
        OM_CHECK(b.var > a.var);
        OM_CHECK_NEAR(a.var, (double)(c.sigma_acc_m_s2 * c.sigma_acc_m_s2 / (OM_GRAVITY_M_S2 * OM_GRAVITY_M_S2)),
                      1e-6);
    }
}

static void test_attobs_heading_innovation_is_yaw_error(void)
{
    /* true attitude yawed by +0.2 rad more than the estimate: y = +0.2, whatever the tilt */
    om_attobs_config c = cfg0();
    om_real dip = OM_R(1.1);
    om_vec3 b = om_v3(OM_R(40.0) * om_cos(dip), OM_R(0.0), OM_R(40.0) * om_sin(dip));
    om_quat qe = om_quat_from_euler(OM_R(0.4), OM_R(-0.3), OM_R(1.0));
    om_quat qt = om_quat_mul(om_quat_from_euler(OM_R(0.0), OM_R(0.0), OM_R(0.2)), qe);
    om_vec3 m = om_quat_rotate_inv(qt, b);
    om_attobs_heading h;
    OM_CHECK(om_attobs_mag_heading(&c, qe, m, OM_R(0.0), OM_R(1.0), &h) == OM_OK);
    OM_CHECK_NEAR(h.y_rad, 0.2, 1e-5);
    /* h = R^T e_z: a body-frame rotation dtheta = h * a is a yaw of a about earth z */
    {
        om_quat q2 = om_quat_mul(qe, om_quat_from_rotvec(om_v3_scale(h.h, OM_R(0.2))));
        OM_CHECK_LE(om_quat_angle(q2, qt), 1e-5);
    }
    /* variance = sigma^2/|m_h|^2 + tan^2(dip) tilt_var */
    OM_CHECK(om_attobs_mag_heading(&c, qe, m, OM_R(1e-4), OM_R(1.0), &h) == OM_OK);
    {
        double mh = 40.0 * cos(1.1), t = tan(1.1);
        OM_CHECK_NEAR(h.var_rad2, 1.0 / (mh * mh) + t * t * 1e-4, 1e-6);
    }
    /* vertical field: no heading */
    OM_CHECK(om_attobs_mag_heading(&c, om_quat_identity(), om_v3(OM_R(0.1), OM_R(0.0), OM_R(40.0)), OM_R(0.0), OM_R(1.0), &h) ==
             OM_E_DEGENERATE);
}

static void test_attobs_project_vertical_removes_tilt(void)
{
    om_quat q = om_quat_from_euler(OM_R(0.5), OM_R(0.2), OM_R(-1.0));
    om_vec3 d = om_attobs_project_vertical(q, om_v3(OM_R(1.0), OM_R(2.0), OM_R(3.0)));
    /* the projected correction must not move the up direction */
    om_quat q2 = om_quat_mul(q, om_quat_from_rotvec(om_v3_scale(d, OM_R(0.01))));
    om_vec3 u1 = om_attobs_up(q), u2 = om_attobs_up(q2);
    om_vec3 e1 = om_quat_rotate(q, u1), e2 = om_quat_rotate(q2, u2);
    OM_CHECK_NEAR(e1.z, -1.0, TOL);
    OM_CHECK_NEAR(e2.z, -1.0, TOL);
    /* and it is the full vertical component: projecting twice changes nothing */
    {
        om_vec3 dd = om_attobs_project_vertical(q, d);
        OM_CHECK_NEAR(dd.x, d.x, TOL);
        OM_CHECK_NEAR(dd.y, d.y, TOL);
        OM_CHECK_NEAR(dd.z, d.z, TOL);
    }
}

static void test_attobs_mag_gates_on_norm_and_dip_after_learning(void)
{
    om_attobs_config c = cfg0();
    om_attobs_field f;
    om_attobs_vec v;
    om_real dip;
    om_vec3 up = om_v3(OM_R(0.0), OM_R(0.0), OM_R(-1.0)); /* level */
    om_real d0 = OM_R(1.0);
    om_vec3 m = om_v3(OM_R(50.0) * om_cos(d0), OM_R(0.0), OM_R(50.0) * om_sin(d0));
    int i;
    om_attobs_field_reset(&f);
    OM_CHECK(!om_attobs_field_valid(&f));
    /* no field learned: anything valid passes */
    OM_CHECK(om_attobs_mag(&c, &f, om_v3(OM_R(500.0), OM_R(0.0), OM_R(0.0)), up, &v, &dip) == 0u);
    OM_CHECK(om_attobs_mag(&c, &f, m, up, &v, &dip) == 0u);
    OM_CHECK_NEAR(dip, 1.0, 1e-5);
    for (i = 0; i < 100; i++) {
        om_attobs_field_learn(&f, &c, 0u, v.norm, dip, OM_R(0.01), OM_R(0.0));
    }
    OM_CHECK(om_attobs_field_valid(&f));
    OM_CHECK_NEAR(f.norm_ut, 50.0, 1e-3);
    OM_CHECK_NEAR(f.dip_rad, 1.0, 1e-5);
    OM_CHECK(om_attobs_mag(&c, &f, om_v3_scale(m, OM_R(1.2)), up, &v, &dip) == OM_ATTOBS_MAG_NORM);
    {
        om_real d1 = d0 + OM_R(0.1);
        om_vec3 m1 = om_v3(OM_R(50.0) * om_cos(d1), OM_R(0.0), OM_R(50.0) * om_sin(d1));
        OM_CHECK(om_attobs_mag(&c, &f, m1, up, &v, &dip) == OM_ATTOBS_MAG_DIP);
        /* a gated reading does not move the learned field ... */
        om_attobs_field_learn(&f, &c, OM_ATTOBS_MAG_DIP, v.norm, dip, OM_R(1.0), OM_R(5.0));
        OM_CHECK_NEAR(f.dip_rad, 1.0, 1e-5);
        /* ... unless it lasts longer than relearn_s */
        for (i = 0; i < 6; i++) {
            om_attobs_field_learn(&f, &c, OM_ATTOBS_MAG_DIP, v.norm, dip, OM_R(1.0), OM_R(5.0));
        }
        OM_CHECK_NEAR(f.dip_rad, 1.1, 1e-5);
    }
    OM_CHECK(om_attobs_mag(&c, &f, om_v3(OM_R(0.0), OM_R(0.0), OM_R(0.0)), up, &v, &dip) == OM_ATTOBS_INVALID);
}

/* A field learned while the vertical was wrong (a start in motion) disagrees with every later
 * reading in dip, not in magnitude: while young (age < field_tau_s) it is learned again after
 * field_confirm_s of that, and the result says so (the filter then re-aligns its heading). A
 * disagreement in magnitude too is a disturbance, and a mature field is kept; both only move
 * through relearn_s. */
static void test_attobs_young_field_contradicted_in_dip_alone_is_learned_again(void)
{
    om_attobs_config c = cfg0();
    const om_real n = OM_R(50.0), d1 = OM_R(1.3);
    int k, i;
    OM_CHECK_NEAR(c.field_confirm_s, 3.0, 0.0); /* the default this test is written for */
    for (k = 0; k < 4; k++) {
        /* k = 0: young, dip alone (restart at 3.5 s); 1: young, magnitude too; 2: mature;
         * 3: young, dip alone, field_confirm_s = 0 */
        om_attobs_field f;
        om_real dt_learn = k == 2 ? OM_R(0.25) : OM_R(0.01); /* 100 readings: 1 s or 25 s */
        uint32_t g = k == 1 ? (OM_ATTOBS_MAG_NORM | OM_ATTOBS_MAG_DIP) : OM_ATTOBS_MAG_DIP;
        c.field_confirm_s = k == 3 ? OM_R(0.0) : OM_R(3.0);
        om_attobs_field_reset(&f);
        for (i = 0; i < 100; i++) {
            OM_CHECK(om_attobs_field_learn(&f, &c, 0u, n, OM_R(1.0), dt_learn, OM_R(0.0)) == 0u);
        }
        OM_CHECK((f.age_s < c.field_tau_s) == (k != 2));
        for (i = 1; i <= 20; i++) { /* 0.5 s apart: 10 s of contradicting readings */
            uint32_t r = om_attobs_field_learn(&f, &c, g, k == 1 ? OM_R(60.0) : n, d1, OM_R(0.5), OM_R(0.0));
            if (k == 0 && i == 7) {
                OM_CHECK(r == OM_ATTOBS_FIELD_RESTART); /* 3.5 s > 3 s */
                OM_CHECK_NEAR(f.dip_rad, d1, 1e-6);
                OM_CHECK_NEAR(f.norm_ut, n, 1e-4);
                break;
            }
            OM_CHECK(r == 0u);
            OM_CHECK_NEAR(f.dip_rad, 1.0, 1e-6);
        }
    }
}

/* relearn_s counts a steady disturbance only: every magnitude within 2 max(gate, 5 noise) of
 * the disturbance's first reading, and only the time the caller passes (the filters pass 0 for
 * a gated reading at rest). Readings 0.01 s apart. k = 0: steady, 60 uT +- 1 %: learned just
 * after relearn_s; 1: 70 +- 20 uT over a 2 s period (a magnet carried with the sensor as it
 * turns): never; 2: steady but passed dt 0 (at rest) for 30 s: not then, and learned
 * relearn_s after dt resumes. */
static void test_attobs_relearn_needs_a_steady_disturbance_in_time_counted(void)
{
    om_attobs_config c = cfg0();
    const om_real relearn = OM_R(5.0), dt = OM_R(0.01);
    int k, i;
    for (k = 0; k < 3; k++) {
        om_attobs_field f;
        int learned_at = -1;
        om_attobs_field_reset(&f);
        for (i = 0; i < 100; i++) {
            (void)om_attobs_field_learn(&f, &c, 0u, OM_R(50.0), OM_R(1.0), dt, relearn);
        }
        for (i = 0; i < 6000 && learned_at < 0; i++) { /* 60 s */
            om_real n = k == 1 ? OM_R(70.0) + OM_R(20.0) * om_sin(OM_R(3.14159265) * (om_real)i * dt)
                               : (i % 2 ? OM_R(60.6) : OM_R(59.4));
            om_real d = k == 2 && i < 3000 ? OM_R(0.0) : dt;
            (void)om_attobs_field_learn(&f, &c, OM_ATTOBS_MAG_NORM, n, OM_R(1.0), d, relearn);
            if (f.norm_ut > OM_R(55.0)) {
                learned_at = i;
            }
        }
        if (k == 0) {
            OM_CHECK(learned_at >= 499 && learned_at <= 501); /* 5 s (float sums of dt) */
        } else if (k == 1) {
            OM_CHECK(learned_at < 0);
            OM_CHECK_NEAR(f.norm_ut, 50.0, 1e-4);
        } else {
            OM_CHECK(learned_at >= 3499 && learned_at <= 3501);
        }
    }
}

/* one reading of the field (B, dip) seen level, scaled by gain, dip shifted by ddip, with white
 * noise sigma (uT) per axis; checked and learned as a filter does */
static uint32_t feed(const om_attobs_config *c, om_attobs_field *f, om_rng *r, om_real gain, om_real ddip,
                     om_real sigma)
{
    om_vec3 up = om_v3(OM_R(0.0), OM_R(0.0), OM_R(-1.0));
    om_real d = OM_R(1.0) + ddip, dip;
    om_vec3 m = om_v3(OM_R(50.0) * gain * om_cos(d) + sigma * om_rng_normal(r), sigma * om_rng_normal(r),
                      OM_R(50.0) * gain * om_sin(d) + sigma * om_rng_normal(r));
    om_attobs_vec v;
    uint32_t g = om_attobs_mag(c, f, m, up, &v, &dip);
    om_attobs_field_learn(f, c, g, v.norm, dip, OM_R(0.001), OM_R(0.0));
    return g;
}

static void test_attobs_mag_noise_estimate_tracks_per_reading_noise(void)
{
    /* noise_rel estimates sigma/B from consecutive readings; with a noisy sensor the gates
     * widen to K sigma and almost no clean reading is refused (a fixed 10 % / 0.07 rad gate
     * would refuse more than half of the 6 uT readings) */
    static const om_real sig[3] = {OM_R(0.5), OM_R(2.0), OM_R(6.0)};
    om_attobs_config c = cfg0();
    unsigned k;
    for (k = 0; k < 3; k++) {
        om_attobs_field f;
        om_rng r;
        double sum = 0.0;
        int i, refused = 0;
        om_attobs_field_reset(&f);
        om_rng_seed(&r, 7u + k);
        for (i = 0; i < 4000; i++) {
            uint32_t g = feed(&c, &f, &r, OM_R(1.0), OM_R(0.0), sig[k]);
            if (i >= 2000) {
                sum += (double)f.noise_rel;
                refused += g != 0u;
            }
        }
        OM_CHECK_NEAR(sum / 2000.0, (double)sig[k] / 50.0, 0.1 * (double)sig[k] / 50.0);
        OM_CHECK(refused <= 20); /* <= 1 % */
    }
}

static void test_attobs_mag_disturbance_below_reading_noise_still_refused(void)
{
    /* 6 uT per reading (12 % of the field): a 30 % norm or 0.3 rad dip disturbance is within
     * a single reading's 4-sigma spread, but not of the averaged deviation */
    om_attobs_config c = cfg0();
    int which;
    for (which = 0; which < 2; which++) {
        om_attobs_field f;
        om_rng r;
        int i, refused = 0;
        om_attobs_field_reset(&f);
        om_rng_seed(&r, 11u);
        for (i = 0; i < 2000; i++) {
            (void)feed(&c, &f, &r, OM_R(1.0), OM_R(0.0), OM_R(6.0));
        }
        for (i = 0; i < 500; i++) {
            uint32_t g = which == 0 ? feed(&c, &f, &r, OM_R(1.3), OM_R(0.0), OM_R(6.0))
                                    : feed(&c, &f, &r, OM_R(1.0), OM_R(0.3), OM_R(6.0));
            if (i >= 50) {
                refused += (g & (which == 0 ? OM_ATTOBS_MAG_NORM : OM_ATTOBS_MAG_DIP)) != 0u;
            }
        }
        OM_CHECK(refused >= 440); /* >= 97.7 % of the 450 after the averaging settles */
        /* the refused readings did not move the field nor inflate the noise estimate */
        OM_CHECK_NEAR(f.norm_ut, 50.0, 1.0);
        OM_CHECK(f.noise_rel < OM_R(0.14));
    }
}

static void test_attobs_mag_quiet_sensor_gates_each_reading_at_the_tolerance(void)
{
    /* 0.02 uT noise: the widening is nil and the averaged deviation is the reading itself,
     * so the gate is the configured 10 % on every reading */
    om_attobs_config c = cfg0();
    om_attobs_field f;
    om_rng r;
    int i;
    om_attobs_field_reset(&f);
    om_rng_seed(&r, 3u);
    /* warm-up: the first OM_ATTOBS_WARMUP readings are learned, never gated */
    OM_CHECK(feed(&c, &f, &r, OM_R(1.0), OM_R(0.0), OM_R(0.02)) == 0u);
    for (i = 1; i < 31; i++) {
        OM_CHECK(feed(&c, &f, &r, OM_R(1.0) + OM_R(0.001) * (om_real)(i % 2), OM_R(0.0), OM_R(0.02)) == 0u);
    }
    for (i = 0; i < 500; i++) {
        (void)feed(&c, &f, &r, OM_R(1.0), OM_R(0.0), OM_R(0.02));
    }
    OM_CHECK(feed(&c, &f, &r, OM_R(1.09), OM_R(0.0), OM_R(0.02)) == 0u);
    OM_CHECK(feed(&c, &f, &r, OM_R(1.0), OM_R(0.0), OM_R(0.02)) == 0u);
    OM_CHECK(feed(&c, &f, &r, OM_R(1.11), OM_R(0.0), OM_R(0.02)) == OM_ATTOBS_MAG_NORM);
    OM_CHECK(feed(&c, &f, &r, OM_R(1.0), OM_R(0.0), OM_R(0.02)) == 0u);
    OM_CHECK(feed(&c, &f, &r, OM_R(1.0), OM_R(0.06), OM_R(0.02)) == 0u);
    OM_CHECK(feed(&c, &f, &r, OM_R(1.0), OM_R(0.08), OM_R(0.02)) == OM_ATTOBS_MAG_DIP);
}

static void test_attobs_nis_matches_direct_inverse(void)
{
    /* S = [[2, 0.5, 0.1], [0.5, 1, 0.2], [0.1, 0.2, 3]], y = (1, -1, 2):
     * y^T S^-1 y computed by hand (cofactors) = 3.3604651... checked against the 2x2 form */
    om_real s[6] = {OM_R(2.0), OM_R(0.5), OM_R(0.1), OM_R(1.0), OM_R(0.2), OM_R(3.0)};
    om_vec3 y = om_v3(OM_R(1.0), OM_R(-1.0), OM_R(2.0));
    double det = 2 * (1 * 3 - 0.04) - 0.5 * (0.5 * 3 - 0.02) + 0.1 * (0.1 - 0.1);
    /* inverse * det (symmetric cofactors) */
    double i00 = 3 - 0.04, i01 = -(1.5 - 0.02), i02 = 0.1 - 0.1, i11 = 6 - 0.01, i12 = -(0.4 - 0.05),
           i22 = 2 - 0.25;
    double v[3] = {1, -1, 2};
    double n = (i00 * v[0] * v[0] + i11 * v[1] * v[1] + i22 * v[2] * v[2] + 2 * i01 * v[0] * v[1] +
                2 * i02 * v[0] * v[2] + 2 * i12 * v[1] * v[2]) / det;
    OM_CHECK_NEAR(om_attobs_nis3(y, s), n, 1e-5 * n);
    OM_CHECK_NEAR(om_attobs_nis2(OM_R(1.0), OM_R(-1.0), OM_R(2.0), OM_R(0.5), OM_R(1.0)),
                  (1.0 * 1 + 2.0 * 1 + 2 * 0.5 * 1) / (2.0 - 0.25), 1e-5);
    OM_CHECK_NEAR(om_attobs_nis_scalar(OM_R(2.0), OM_R(4.0)), 1.0, 1e-6);
    OM_CHECK(om_attobs_nis_scalar(OM_R(1.0), OM_R(0.0)) > OM_R(1e20));
    OM_CHECK(om_attobs_nis2(OM_R(1.0), OM_R(1.0), OM_R(1.0), OM_R(2.0), OM_R(1.0)) > OM_R(1e20)); /* not PD */
    OM_CHECK(om_attobs_nis_gate(OM_R(1.0), OM_CHI2_1DOF_99) == 0u);
    OM_CHECK(om_attobs_nis_gate(OM_R(7.0), OM_CHI2_1DOF_99) == OM_ATTOBS_NIS);
    OM_CHECK(om_attobs_nis_gate((om_real)NAN, OM_CHI2_1DOF_99) == OM_ATTOBS_NIS);
}

static void test_attobs_basis_is_orthonormal(void)
{
    om_vec3 vs[4] = {{OM_R(0.0), OM_R(0.0), OM_R(-1.0)}, {OM_R(1.0), OM_R(0.0), OM_R(0.0)},
                     {OM_R(0.6), OM_R(0.0), OM_R(0.8)}, {OM_R(0.48), OM_R(0.6), OM_R(0.64)}};
    int i;
    for (i = 0; i < 4; i++) {
        om_vec3 e1, e2;
        om_attobs_acc_basis(vs[i], &e1, &e2);
        OM_CHECK_NEAR(om_v3_norm(e1), 1.0, TOL);
        OM_CHECK_NEAR(om_v3_norm(e2), 1.0, TOL);
        OM_CHECK_NEAR(om_v3_dot(e1, vs[i]), 0.0, TOL);
        OM_CHECK_NEAR(om_v3_dot(e2, vs[i]), 0.0, TOL);
        OM_CHECK_NEAR(om_v3_dot(e1, e2), 0.0, TOL);
    }
}

static void test_attobs_counters_count_each_flag(void)
{
    om_attobs_counters c = {0, 0, 0, 0, 0, 0, 0, 0};
    om_attobs_count(&c, 0, OM_ATTOBS_INVALID);
    om_attobs_count(&c, 0, OM_ATTOBS_ACC_GATE | OM_ATTOBS_NIS);
    om_attobs_count(&c, 1, OM_ATTOBS_MAG_NORM | OM_ATTOBS_MAG_DIP);
    om_attobs_count(&c, 1, 0u);
    OM_CHECK(c.acc_invalid == 1u && c.acc_gated == 1u && c.acc_nis == 1u);
    OM_CHECK(c.mag_norm == 1u && c.mag_dip == 1u && c.mag_invalid == 0u && c.mag_nis == 0u);
}

int main(void)
{
    OM_RUN(test_attobs_default_config_is_valid_and_bad_values_refused);
    OM_RUN(test_attobs_mag_noise_is_a_density);
    OM_RUN(test_attobs_up_is_rt_of_minus_z);
    OM_RUN(test_attobs_acc_rejects_nan_zero_and_gates_linear_acc);
    OM_RUN(test_attobs_heading_innovation_is_yaw_error);
    OM_RUN(test_attobs_project_vertical_removes_tilt);
    OM_RUN(test_attobs_mag_gates_on_norm_and_dip_after_learning);
    OM_RUN(test_attobs_mag_noise_estimate_tracks_per_reading_noise);
    OM_RUN(test_attobs_mag_disturbance_below_reading_noise_still_refused);
    OM_RUN(test_attobs_mag_quiet_sensor_gates_each_reading_at_the_tolerance);
    OM_RUN(test_attobs_nis_matches_direct_inverse);
    OM_RUN(test_attobs_basis_is_orthonormal);
    OM_RUN(test_attobs_counters_count_each_flag);
    OM_RUN(test_attobs_young_field_contradicted_in_dip_alone_is_learned_again);
    OM_RUN(test_attobs_relearn_needs_a_steady_disturbance_in_time_counted);
    OM_TEST_END("test_attobs");
}
