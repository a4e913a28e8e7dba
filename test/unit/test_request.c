/* test_request.c - QUEST / REQUEST: known answers, 180 deg cases, degenerate geometry,
 * recursion vs batch, bad input. */
#include "om_test.h"
#include "openmotion/om_math.h"
#include "openmotion/om_request.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

/* float: QUEST's characteristic-polynomial route loses ~sqrt(eps) on the eigenvector near
 * multiple roots; 1e-3 rad (0.06 deg) is 10x the worst seen, double 1e-7 */
#define QTOL (OM_REAL_IS_DOUBLE ? 1e-7 : 1e-3)

static double ang(om_quat a, om_quat b) { return (double)om_quat_angle(a, b); }

static void observe(om_quat truth, const om_vec3 *r, om_vec3 *b, int n)
{
    int i;
    for (i = 0; i < n; i++) {
        b[i] = om_quat_rotate_inv(truth, r[i]); /* b = R^T r */
    }
}

static void test_quest_identity_two_vectors(void)
{
    om_vec3 r[2], b[2];
    om_real w[2] = {OM_R(1.0), OM_R(1.0)};
    om_quat q;
    om_real lam;
    r[0] = om_v3(OM_R(0.0), OM_R(0.0), OM_R(1.0));
    r[1] = om_v3(OM_R(1.0), OM_R(0.0), OM_R(0.0));
    observe(om_quat_identity(), r, b, 2);
    OM_CHECK(om_quest_solve(b, r, w, 2, &q, &lam) == OM_OK);
    OM_CHECK_LE(ang(q, om_quat_identity()), QTOL);
    OM_CHECK_NEAR(lam, 1.0, 1e-5); /* noise-free: lambda_max = sum of normalised weights */
}

static void test_quest_known_rotation_hand_computed(void)
{
    /* 90 deg about z: earth x is seen on sensor -y, earth z stays on sensor z */
    om_vec3 r[2], b[2];
    om_real w[2] = {OM_R(2.0), OM_R(1.0)};
    om_quat q;
    r[0] = om_v3(OM_R(1.0), OM_R(0.0), OM_R(0.0));
    r[1] = om_v3(OM_R(0.0), OM_R(0.0), OM_R(1.0));
    b[0] = om_v3(OM_R(0.0), OM_R(-1.0), OM_R(0.0));
    b[1] = om_v3(OM_R(0.0), OM_R(0.0), OM_R(1.0));
    OM_CHECK(om_quest_solve(b, r, w, 2, &q, NULL) == OM_OK);
    OM_CHECK_LE(ang(q, om_q(OM_R(0.70710678), OM_R(0.0), OM_R(0.0), OM_R(0.70710678))), QTOL);
}

static void test_quest_180deg_about_each_axis(void)
{
    om_vec3 r[3], b[3];
    om_real w[3] = {OM_R(1.0), OM_R(0.5), OM_R(0.25)};
    int axis;
    r[0] = om_v3(OM_R(0.0), OM_R(0.0), OM_R(1.0));
    r[1] = om_v3(OM_R(0.6), OM_R(0.8), OM_R(0.0));
    r[2] = om_v3(OM_R(0.0), OM_R(1.0), OM_R(0.3));
    for (axis = 0; axis < 3; axis++) {
        om_quat truth = om_q(OM_R(0.0), axis == 0 ? OM_R(1.0) : OM_R(0.0), axis == 1 ? OM_R(1.0) : OM_R(0.0),
                             axis == 2 ? OM_R(1.0) : OM_R(0.0));
        om_quat q;
        observe(truth, r, b, 3);
        OM_CHECK(om_quest_solve(b, r, w, 3, &q, NULL) == OM_OK);
        OM_CHECK_LE(ang(q, truth), QTOL);
        /* and just short of 180 deg, where gamma is small but not zero */
        truth = om_quat_from_rotvec(om_v3(axis == 0 ? OM_R(3.1) : OM_R(0.0), axis == 1 ? OM_R(3.1) : OM_R(0.0),
                                          axis == 2 ? OM_R(3.1) : OM_R(0.0)));
        observe(truth, r, b, 3);
        OM_CHECK(om_quest_solve(b, r, w, 3, &q, NULL) == OM_OK);
        OM_CHECK_LE(ang(q, truth), QTOL);
    }
}

static void test_quest_random_attitudes(void)
{
    unsigned s = 99u;
    int i;
    for (i = 0; i < 500; i++) {
        om_vec3 r[2], b[2];
        om_real w[2] = {OM_R(1.0), OM_R(0.3)};
        om_quat truth, q;
        s = s * 1664525u + 1013904223u;
        truth = om_quat_from_rotvec(om_v3((om_real)((int)(s >> 20) - 2048) / OM_R(660.0),
                                          (om_real)((int)((s >> 8) & 4095u) - 2048) / OM_R(660.0),
                                          (om_real)((int)(s & 255u) - 128) / OM_R(41.0)));
        r[0] = om_v3(OM_R(0.0), OM_R(0.0), OM_R(1.0));
        r[1] = om_v3(OM_R(0.5), OM_R(0.0), OM_R(0.866));
        observe(truth, r, b, 2);
        OM_CHECK(om_quest_solve(b, r, w, 2, &q, NULL) == OM_OK);
        OM_CHECK_LE(ang(q, truth), QTOL);
    }
}

static void test_quest_refuses_degenerate_geometry(void)
{
    om_vec3 r[2], b[2];
    om_real w[2] = {OM_R(1.0), OM_R(1.0)};
    om_quat q = om_quat_identity();
    r[0] = om_v3(OM_R(0.0), OM_R(0.0), OM_R(1.0));
    r[1] = om_v3(OM_R(0.0), OM_R(0.0), OM_R(2.0)); /* parallel */
    b[0] = r[0];
    b[1] = r[1];
    OM_CHECK(om_quest_solve(b, r, w, 2, &q, NULL) == OM_E_DEGENERATE);
    OM_CHECK(om_quest_solve(b, r, w, 1, &q, NULL) == OM_E_DEGENERATE); /* a single vector */
    b[1] = om_v3(OM_R(0.0), OM_R(0.0), OM_R(0.0));
    OM_CHECK(om_quest_solve(b, r, w, 2, &q, NULL) == OM_E_DEGENERATE);
    b[1] = om_v3((om_real)NAN, OM_R(0.0), OM_R(1.0));
    OM_CHECK(om_quest_solve(b, r, w, 2, &q, NULL) == OM_E_DEGENERATE);
    OM_CHECK(om_quat_isfinite(q));
    OM_CHECK(om_quest_solve(b, r, w, 0, &q, NULL) == OM_E_ARG);
}

/* B of an attitude alone (three earth axes observed exactly, weight 1/3 each): B = R^T / 3 */
static om_mat3 b_of_attitude(om_quat q)
{
    om_mat3 r = om_quat_to_mat(q), b;
    int i, j;
    for (i = 0; i < 3; i++)
        for (j = 0; j < 3; j++) b.m[i][j] = r.m[j][i] / OM_R(3.0);
    return b;
}

static void test_quest_solve_b_keeps_and_changes_the_turned_frame(void)
{
    /* om_quest_solve_b's contract (both the -O2 and the size-build form): the solution is
     * computed in the frame turned about *axis while the attitude there is within ~140 deg
     * (q_axis^2 > 0.1, q_-1 = w); otherwise, or when it is undetermined there (exactly 180
     * deg), in the frame of the largest |q_i|, and rc bit 1 says the turn changed. Noise-free
     * B: lambda = 1, q to QTOL; the sign follows q_io. */
    om_quest_terms t;
    om_quat truth, q;
    om_real lam;
    om_mat3 b;
    int axis, a, rc;
    for (a = 0; a < 3; a++) {
        /* 170 deg about axis a: w^2 = 0.0076 < 0.1, the largest component is axis a */
        om_real h = OM_R(85.0) * OM_PI / OM_R(180.0);
        truth = om_q(om_cos(h), a == 0 ? om_sin(h) : OM_R(0.0), a == 1 ? om_sin(h) : OM_R(0.0),
                     a == 2 ? om_sin(h) : OM_R(0.0));
        b = b_of_attitude(truth);
        axis = -1;
        q = om_quat_identity();
        rc = om_quest_solve_b(&b, OM_R(1.0), 20, &q, &lam, &axis, &t);
        OM_CHECK(rc >= 0 && (rc & 2) != 0);
        OM_CHECK(axis == a);
        OM_CHECK_LE(ang(q, truth), QTOL);
        OM_CHECK_NEAR(lam, 1.0, 1e-5);
        OM_CHECK(om_quat_dot(q, truth) > OM_R(0.0)); /* sign of the reference (w >= 0) */
        /* kept while it works; the sign follows the reference */
        q = om_q(-truth.w, -truth.x, -truth.y, -truth.z);
        rc = om_quest_solve_b(&b, OM_R(1.0), 20, &q, &lam, &axis, &t);
        OM_CHECK(rc == 0 && axis == a);
        OM_CHECK(om_quat_dot(q, truth) < OM_R(0.0));
        OM_CHECK_LE(ang(q, truth), QTOL);
        /* identity in the frame about a: exactly 180 deg there (undetermined): back to -1 */
        b = b_of_attitude(om_quat_identity());
        rc = om_quest_solve_b(&b, OM_R(1.0), 20, &q, &lam, &axis, &t);
        OM_CHECK(rc >= 0 && (rc & 2) != 0);
        OM_CHECK(axis == -1);
        OM_CHECK_LE(ang(q, om_quat_identity()), QTOL);
        /* exactly 180 deg about a from the untouched frame */
        truth = om_q(OM_R(0.0), a == 0 ? OM_R(1.0) : OM_R(0.0), a == 1 ? OM_R(1.0) : OM_R(0.0),
                     a == 2 ? OM_R(1.0) : OM_R(0.0));
        b = b_of_attitude(truth);
        rc = om_quest_solve_b(&b, OM_R(1.0), 20, &q, &lam, &axis, &t);
        OM_CHECK(rc >= 0 && (rc & 2) != 0);
        OM_CHECK(axis == a);
        OM_CHECK_LE(ang(q, truth), QTOL);
    }
    /* one direction only (B of a single vector, z seen on z): degenerate, nothing written */
    memset(&b, 0, sizeof(b));
    b.m[2][2] = OM_R(1.0);
    axis = -1;
    q = om_quat_identity();
    OM_CHECK(om_quest_solve_b(&b, OM_R(1.0), 20, &q, &lam, &axis, &t) == -1);
    OM_CHECK(axis == -1);
    OM_CHECK(om_quat_isfinite(q));
}

static void test_quest_k_from_b_is_davenports_k(void)
{
    /* K (scalar-first) of a general B against eq. 14 written out: K00 = tr B, K0i = z_i with
     * z = (B23 - B32, B31 - B13, B12 - B21), Kij = Bij + Bji - tr B delta_ij; and the gain
     * g(q) = q^T K q equals tr(B^T A(q)) with A = R(q)^T the attitude matrix (Wahba's
     * objective) for a few q. Sums of a few products of O(1) values: 1e-6 (float). */
    om_mat3 b;
    om_real k[4][4], sg, z[3];
    int i, j, n;
    for (i = 0; i < 3; i++)
        for (j = 0; j < 3; j++) b.m[i][j] = (om_real)((i * 7 + j * 3) % 5) / OM_R(4.0) - OM_R(0.4) + OM_R(0.1) * (om_real)j;
    om_quest_k_from_b(&b, k);
    sg = b.m[0][0] + b.m[1][1] + b.m[2][2];
    z[0] = b.m[1][2] - b.m[2][1];
    z[1] = b.m[2][0] - b.m[0][2];
    z[2] = b.m[0][1] - b.m[1][0];
    OM_CHECK_NEAR(k[0][0], sg, 1e-6);
    for (i = 0; i < 3; i++) {
        OM_CHECK_NEAR(k[0][i + 1], z[i], 1e-6);
        OM_CHECK_NEAR(k[i + 1][0], z[i], 1e-6);
        for (j = 0; j < 3; j++) OM_CHECK_NEAR(k[i + 1][j + 1], b.m[i][j] + b.m[j][i] - (i == j ? sg : OM_R(0.0)), 1e-6);
    }
    for (n = 0; n < 4; n++) {
        om_quat q = om_quat_from_rotvec(om_v3(OM_R(0.7) * (om_real)n, OM_R(-0.4), OM_R(0.9) - OM_R(0.5) * (om_real)n));
        om_real qv[4] = {q.w, q.x, q.y, q.z}, g = OM_R(0.0), wahba = OM_R(0.0);
        om_mat3 r = om_quat_to_mat(q);
        for (i = 0; i < 4; i++)
            for (j = 0; j < 4; j++) g += qv[i] * k[i][j] * qv[j];
        for (i = 0; i < 3; i++)
            for (j = 0; j < 3; j++) wahba += b.m[i][j] * r.m[j][i]; /* tr(B^T R^T) = sum B_ij R_ji */
        OM_CHECK_NEAR(g, wahba, 1e-5);
    }
}

static void test_request_propagation_equals_phi_k_phit(void)
{
    /* K(R(dq)^T B) == Phi K(B) Phi^T with Phi the right-multiplication matrix of dq */
    om_mat3 b, rb, rd;
    om_real k[4][4], k2[4][4], pk[4][4], phi[4][4];
    om_quat dq = om_quat_from_rotvec(om_v3(OM_R(0.2), OM_R(-0.1), OM_R(0.3)));
    int i, j, l;
    for (i = 0; i < 3; i++)
        for (j = 0; j < 3; j++) b.m[i][j] = (om_real)(i * 3 + j + 1) / OM_R(10.0) - OM_R(0.3) * (om_real)(i == j);
    rd = om_quat_to_mat(dq);
    for (i = 0; i < 3; i++)
        for (j = 0; j < 3; j++) rb.m[i][j] = rd.m[0][i] * b.m[0][j] + rd.m[1][i] * b.m[1][j] + rd.m[2][i] * b.m[2][j];
    om_request_k_from_b(&b, k);
    om_request_k_from_b(&rb, k2);
    /* q (x) dq = Phi q: columns of Phi are e_i (x) dq */
    for (j = 0; j < 4; j++) {
        om_quat e = om_q(j == 0 ? OM_R(1.0) : OM_R(0.0), j == 1 ? OM_R(1.0) : OM_R(0.0), j == 2 ? OM_R(1.0) : OM_R(0.0),
                         j == 3 ? OM_R(1.0) : OM_R(0.0));
        om_quat c = om_quat_mul(e, dq);
        phi[0][j] = c.w; phi[1][j] = c.x; phi[2][j] = c.y; phi[3][j] = c.z;
    }
    for (i = 0; i < 4; i++)
        for (j = 0; j < 4; j++) {
            pk[i][j] = OM_R(0.0);
            for (l = 0; l < 4; l++) {
                int m;
                for (m = 0; m < 4; m++) pk[i][j] += phi[i][l] * k[l][m] * phi[j][m];
            }
        }
    for (i = 0; i < 4; i++)
        for (j = 0; j < 4; j++) OM_CHECK_NEAR(pk[i][j], k2[i][j], 1e-5);
}

static om_imu_sample sample_at(om_quat truth, uint32_t t_us, om_vec3 gyro)
{
    om_imu_sample s;
    s.t_us = t_us;
    s.has = OM_HAS_GYRO | OM_HAS_ACC | OM_HAS_MAG;
    s.gyro_rad_s = gyro;
    s.acc_m_s2 = om_quat_rotate_inv(truth, om_v3(OM_R(0.0), OM_R(0.0), -OM_GRAVITY_M_S2));
    s.mag_ut = om_quat_rotate_inv(truth, om_v3(OM_R(20.0), OM_R(0.0), OM_R(45.0)));
    return s;
}

static void test_request_static_equals_batch_quest(void)
{
    /* no motion, fading factor -> 1: the recursion is the batch solution of the same vectors */
    om_request f;
    om_request_config c = OM_REQUEST_CONFIG_DEFAULT;
    om_quat truth = om_quat_from_euler(OM_R(0.3), OM_R(-0.2), OM_R(1.0));
    om_vec3 r[2], b[2];
    om_real w[2];
    om_quat qb;
    int i;
    c.memory_s = OM_R(1e3);
    c.estimate_bias = 0;
    OM_CHECK(om_request_init(&f, &c) == OM_OK);
    for (i = 0; i < 200; i++) {
        om_imu_sample s = sample_at(truth, (uint32_t)i * 10000u, om_v3(OM_R(0.0), OM_R(0.0), OM_R(0.0)));
        OM_CHECK(om_request_update(&f, &s) == OM_OK);
    }
    r[0] = om_v3(OM_R(0.0), OM_R(0.0), OM_R(1.0));
    r[1] = om_v3(OM_R(1.0), OM_R(0.0), OM_R(0.0));
    observe(truth, r, b, 2);
    w[0] = c.weight_acc;
    w[1] = c.weight_mag;
    OM_CHECK(om_quest_solve(b, r, w, 2, &qb, NULL) == OM_OK);
    OM_CHECK_LE(ang(om_request_get_quat(&f), qb), QTOL);
    OM_CHECK_LE(ang(om_request_get_quat(&f), truth), QTOL);
}

static void test_request_tracks_rotation_through_180deg(void)
{
    /* constant 1 rad/s about each axis for 4 s: passes 180 deg, where Shuster's rotations act */
    int axis;
    for (axis = 0; axis < 3; axis++) {
        om_request f;
        om_request_config c = OM_REQUEST_CONFIG_DEFAULT;
        om_vec3 w = om_v3(axis == 0 ? OM_R(1.0) : OM_R(0.0), axis == 1 ? OM_R(1.0) : OM_R(0.0),
                          axis == 2 ? OM_R(1.0) : OM_R(0.0));
        om_quat truth = om_quat_identity();
        double worst = 0.0;
        int i;
        c.estimate_bias = 0;
        OM_CHECK(om_request_init(&f, &c) == OM_OK);
        for (i = 0; i < 400; i++) {
            om_imu_sample s = sample_at(truth, (uint32_t)i * 10000u, w);
            (void)om_request_update(&f, &s);
            if (ang(om_request_get_quat(&f), truth) > worst) worst = ang(om_request_get_quat(&f), truth);
            truth = om_quat_integrate(truth, w, OM_R(0.01));
        }
        OM_CHECK_LE(worst, 2e-3);
        OM_CHECK(om_request_get_stats(&f)->rotations > 0u);
    }
}

/* As om_mekf (test_mekf_lasting_field_change_relearned_in_motion_not_at_rest): a lasting change
 * of the field, 30 % stronger, is learned anew after field_relearn_s of it in motion (the first
 * field is taken at the 5 s rest the run starts with); at rest, the field also turned 30 deg
 * in heading, it never is and the gyro keeps the heading. */
static void test_request_lasting_field_change_relearned_in_motion_not_at_rest(void)
{
    int moving;
    for (moving = 0; moving < 2; moving++) {
        om_request f;
        om_request_config c = OM_REQUEST_CONFIG_DEFAULT;
        om_quat truth = om_quat_from_euler(OM_R(0.3), OM_R(-0.2), OM_R(1.0));
        om_vec3 fnew = om_v3(OM_R(26.0), OM_R(0.0), OM_R(58.5)); /* 1.3 x sample_at's field */
        double err = 0.0;
        int i, used = 0, late = 0;
        OM_CHECK_NEAR(c.field_relearn_s, 20.0, 0.0); /* the default this test is written for */
        if (!moving) fnew = om_quat_rotate(om_quat_from_euler(OM_R(0.0), OM_R(0.0), OM_R(0.5236)), fnew);
        OM_CHECK(om_request_init(&f, &c) == OM_OK);
        for (i = 0; i < 7000; i++) { /* 70 s at 100 Hz */
            double t = i * 0.01;
            om_vec3 w = moving && t >= 5.0 ? om_v3((om_real)(0.3 * sin(0.5 * t)), (om_real)(0.2 * cos(0.3 * t)),
                                                   (om_real)(0.4 * sin(0.2 * t + 1.0)))
                                           : om_v3(OM_R(0.0), OM_R(0.0), OM_R(0.0));
            om_imu_sample s = sample_at(truth, (uint32_t)i * 10000u, w);
            if (t >= 10.0) s.mag_ut = om_quat_rotate_inv(truth, fnew);
            (void)om_request_update(&f, &s);
            if (t >= 40.0) {
                late++;
                used += (om_request_get_flags(&f) & OM_REQUEST_GATE_MAG) == 0u;
            }
            err = ang(om_request_get_quat(&f), truth) * (double)OM_RAD2DEG;
            truth = om_quat_integrate(truth, w, OM_R(0.01));
        }
        if (moving) {
            OM_CHECK(used > late * 9 / 10);
        } else {
            OM_CHECK(used == 0);
        }
        OM_CHECK_LE(err, 1.0);
    }
}

/* Time (s) for the estimate to cover 63 % of a 10 deg step of the observed direction (the
 * gravity direction turned about the sensor x axis, or the field about the vertical: the
 * gates do not act) on a static device at 200 Hz whose accelerometer, or magnetometer, has a
 * reading only every `every`-th sample. */
static double step_t63(int heading, int every)
{
    om_request f;
    om_request_config c = OM_REQUEST_CONFIG_DEFAULT;
    const om_quat truth = om_quat_from_euler(OM_R(0.1), OM_R(-0.05), OM_R(0.3));
    /* the observed vector turned by the step reads as the attitude turned back by it */
    const om_quat turn = heading ? om_quat_from_rotvec(om_v3(OM_R(0.0), OM_R(0.0), OM_R(0.17453293)))
                                 : om_quat_from_rotvec(om_v3(OM_R(0.17453293), OM_R(0.0), OM_R(0.0)));
    const om_quat q_new = heading ? om_quat_mul(om_quat_conj(turn), truth) : om_quat_mul(truth, om_quat_conj(turn));
    double e0 = 0.0, t63 = -1.0;
    int k, n0 = 20 * 200, n = n0 + (heading ? 60 : 15) * 200;
    c.init_s = OM_R(0.0);      /* no convergence phase: weight_mag from the start */
    c.estimate_bias = 0;       /* a static run: nothing to learn */
    OM_CHECK(om_request_init(&f, &c) == OM_OK);
    for (k = 0; k < n; k++) {
        om_imu_sample s = sample_at(truth, (uint32_t)k * 5000u, om_v3(OM_R(0.0), OM_R(0.0), OM_R(0.0)));
        double e;
        if (k >= n0) {
            if (heading) {
                s.mag_ut = om_quat_rotate_inv(truth, om_quat_rotate(turn, om_v3(OM_R(20.0), OM_R(0.0), OM_R(45.0))));
            } else {
                s.acc_m_s2 = om_quat_rotate(turn, s.acc_m_s2);
            }
        }
        if (k % every != 0) s.has &= (uint8_t)~(heading ? OM_HAS_MAG : OM_HAS_ACC);
        (void)om_request_update(&f, &s);
        if (k < n0) continue;
        e = ang(om_request_get_quat(&f), q_new);
        if (k == n0) e0 = e;
        if (t63 < 0.0 && e < e0 * 0.3679) t63 = (k - n0) * 0.005;
    }
    OM_CHECK(e0 > 0.9 * 0.17453293); /* the step was seen whole */
    OM_CHECK(t63 > 0.0);
    return t63;
}

/* Multi-rate input: a sensor with a reading every n-th sample carries the weight of the n
 * samples since its last one (reading_share), so the tilt and heading time constants are
 * the configured ones at any sensor rate. Measured: tilt 2.43 s with the accelerometer at
 * 200 Hz, 2.45 s at 50 Hz; heading 20.3 s with the magnetometer at 200 Hz, 20.2 s at 20 Hz.
 * Before (each reading weighted as one sample, the samples between held at full weight):
 * no 63 % within 15 s (tilt) or 60 s (heading) at the lower rates. The bias is still learned
 * at rest when the accelerometer reads at a quarter of the gyro's rate (the samples without
 * a reading are judged by the gyro alone; before, every one of them ended the rest: the bias
 * stayed 0, 0.014 rad/s off). */
static void test_request_time_constants_independent_of_sensor_rate(void)
{
    double t1 = step_t63(0, 1), t4 = step_t63(0, 4), h1 = step_t63(1, 1), h10 = step_t63(1, 10);
    om_request f;
    om_request_config c = OM_REQUEST_CONFIG_DEFAULT;
    const om_quat truth = om_quat_from_euler(OM_R(0.1), OM_R(-0.05), OM_R(0.3));
    const om_vec3 bias = om_v3(OM_R(0.01), OM_R(-0.005), OM_R(0.008));
    int k;
    if (getenv("OM_REQUEST_PRINT") != NULL) {
        printf("t63 tilt: acc every 1: %.3f s, every 4: %.3f s; heading: mag every 1: %.3f s, every 10: %.3f s\n",
               t1, t4, h1, h10);
    }
    OM_CHECK_LE(fabs(t4 / t1 - 1.0), 0.1);
    OM_CHECK_LE(fabs(h10 / h1 - 1.0), 0.1);
    OM_CHECK(om_request_init(&f, &c) == OM_OK);
    for (k = 0; k < 10 * 200; k++) {
        om_imu_sample s = sample_at(truth, (uint32_t)k * 5000u, bias);
        if (k % 4 != 0) s.has &= (uint8_t)~OM_HAS_ACC;
        (void)om_request_update(&f, &s);
    }
    OM_CHECK_LE(om_v3_norm(om_v3_sub(om_request_get_bias(&f), bias)), 1e-3);
}

/* Rest detection against an accelerometer whose scale error puts |a| near g + rest_acc (as
 * BROAD trial 06: 0.1 m/s^2 above g, noise 0.05 m/s^2 per axis; here 1.02 g, noise 0.06):
 * the rest test is the reading's deviation from the gravity low-pass, not ||a| - g|, so the
 * bias is learned the same at 286 Hz and at 71 Hz: measured 6e-7 rad/s off at both. With the
 * old test (||a| - g| < 0.25) a rest was hardly ever declared: 9.0e-3 rad/s off at 286 Hz
 * (nothing learned), 8.5e-3 at 71 Hz. */
static double rest_bias_error(uint32_t dt_us)
{
    om_request f;
    om_request_config c = OM_REQUEST_CONFIG_DEFAULT;
    const om_quat truth = om_quat_from_euler(OM_R(0.2), OM_R(-0.1), OM_R(0.7));
    const om_vec3 bias = om_v3(OM_R(-0.0007), OM_R(-0.0012), OM_R(0.0089));
    uint32_t seed = 7u;
    int k, i, n = (int)(20000000u / dt_us);
    OM_CHECK(om_request_init(&f, &c) == OM_OK);
    for (k = 0; k < n; k++) {
        om_imu_sample s = sample_at(truth, (uint32_t)k * dt_us, bias);
        om_real *a = &s.acc_m_s2.x;
        for (i = 0; i < 3; i++) {
            /* scale 1.02 and noise: a sum of 4 uniforms, std 0.06 */
            om_real u = OM_R(0.0);
            int j;
            for (j = 0; j < 4; j++) {
                seed = seed * 1664525u + 1013904223u;
                u += (om_real)((double)(seed >> 8) / 16777216.0 - 0.5);
            }
            a[i] = OM_R(1.02) * a[i] + OM_R(0.104) * u;
        }
        (void)om_request_update(&f, &s);
    }
    return (double)om_v3_norm(om_v3_sub(om_request_get_bias(&f), bias));
}

static void test_request_rest_detection_independent_of_acc_rate_and_scale(void)
{
    double e286 = rest_bias_error(3500u), e71 = rest_bias_error(14000u);
    printf("  bias error after 20 s at rest: %.2g rad/s at 286 Hz, %.2g rad/s at 71 Hz (bias 9.0e-03)\n", e286, e71);
    OM_CHECK_LE(e286, 5e-4);
    OM_CHECK_LE(e71, 5e-4);
}

/* uniform-sum noise of std noise_g (gyro) and noise_a (accelerometer) per axis, from *seed */
static void add_noise(om_imu_sample *s, uint32_t *seed, double noise_g, double noise_a)
{
    om_real *g = &s->gyro_rad_s.x, *a = &s->acc_m_s2.x;
    int i, j;
    for (i = 0; i < 3; i++) {
        om_real u = OM_R(0.0), v = OM_R(0.0);
        for (j = 0; j < 4; j++) { /* a sum of 4 uniforms, std 1/sqrt(3) */
            *seed = *seed * 1664525u + 1013904223u;
            u += (om_real)((double)(*seed >> 8) / 16777216.0 - 0.5);
            *seed = *seed * 1664525u + 1013904223u;
            v += (om_real)((double)(*seed >> 8) / 16777216.0 - 0.5);
        }
        g[i] += (om_real)(noise_g * 1.7320508) * u;
        a[i] += (om_real)(noise_a * 1.7320508) * v;
    }
}

/* Rest, then a turn about the vertical (the sensor z axis is down), with true bias b and
 * uniform-sum noise of std noise_g (gyro) and noise_a (accelerometer) per axis; 100 Hz.
 * slope > 0: the rate ramps up at slope rad/s^2; slope < 0: a 90 deg turn over -slope seconds
 * with a raised-cosine rate (it starts and ends at zero rate and zero acceleration). Returns
 * |learned bias - b| 1 s after the rest (the turn's end). */
static double rest_then_turn_seeded(double rest_s, double slope, om_vec3 b, double noise_g, double noise_a, uint32_t seed)
{
    om_request f;
    om_request_config c = OM_REQUEST_CONFIG_DEFAULT;
    const double turn_s = slope < 0.0 ? -slope : 0.0;
    double yaw = 0.0;
    int k;
    OM_CHECK(om_request_init(&f, &c) == OM_OK);
    for (k = 0; k * 0.01 <= rest_s + turn_s + 1.0; k++) {
        double t = k * 0.01 - rest_s, w = 0.0;
        om_imu_sample s;
        if (t > 0.0) {
            w = slope > 0.0 ? slope * t : t < turn_s ? 1.5707963 / turn_s * (1.0 - cos(6.2831853 * t / turn_s)) : 0.0;
        }
        yaw += w * 0.01;
        s = sample_at(om_quat_from_euler(OM_R(0.0), OM_R(0.0), (om_real)yaw), (uint32_t)k * 10000u,
                      om_v3(b.x, b.y, b.z + (om_real)w));
        add_noise(&s, &seed, noise_g, noise_a);
        (void)om_request_update(&f, &s);
    }
    return (double)om_v3_norm(om_v3_sub(om_request_get_bias(&f), b));
}

static double rest_then_turn(double rest_s, double slope, om_vec3 b, double noise_g, double noise_a)
{
    return rest_then_turn_seeded(rest_s, slope, b, noise_g, noise_a, 3u);
}

/* Rolls, then a rest: starting in motion, the device rolls turns full turns about its x axis
 * in roll_s seconds (raised-cosine rate), read by a gyro whose x scale is off by scale, then
 * rests rest_s seconds; true bias b, noise as rest_then_turn's. Returns |learned bias - b| at
 * the end of the rest. */
static double roll_then_rest(double turns, double roll_s, double scale, double rest_s, om_vec3 b, double noise_g, double noise_a)
{
    om_request f;
    om_request_config c = OM_REQUEST_CONFIG_DEFAULT;
    double roll = 0.0;
    uint32_t seed = 7u;
    int k;
    OM_CHECK(om_request_init(&f, &c) == OM_OK);
    for (k = 0; k * 0.01 < roll_s + rest_s; k++) {
        double t = k * 0.01, w = 0.0;
        om_imu_sample s;
        if (t >= 0.0 && t < roll_s) {
            w = turns * 6.2831853 / roll_s * (1.0 - cos(6.2831853 * t / roll_s));
        }
        roll += w * 0.01;
        s = sample_at(om_quat_from_euler((om_real)roll, OM_R(0.0), OM_R(0.0)), (uint32_t)k * 10000u,
                      om_v3(b.x + (om_real)((1.0 + scale) * w), b.y, b.z));
        add_noise(&s, &seed, noise_g, noise_a);
        (void)om_request_update(&f, &s);
    }
    return (double)om_v3_norm(om_v3_sub(om_request_get_bias(&f), b));
}

/* A gyro with more bias than the old rest threshold (0.035 rad/s), through the noise of the
 * simulator's `strong` preset (0.01 rad/s and 0.2 m/s^2 per axis per reading at 100 Hz): the
 * rest tests are on 0.1 s means and rest_gyro_rad_s (0.06) admits an unlearned bias, so a
 * 2.5 s rest learns it: measured 1.3e-3 rad/s off. Until the nineteenth landing no reading
 * passed the tests and nothing was learned (5.1e-2 off), and REQUEST's 20 s heading memory
 * turned the bias into a heading lag: 7.5-17 deg on that preset, now 1.8-4.2 deg. */
static void test_request_learns_a_large_bias_through_noise(void)
{
    double e = rest_then_turn(2.5, 100.0, om_v3(OM_R(0.02), OM_R(-0.04), OM_R(0.025)), 0.01, 0.2);
    printf("  bias 0.051 rad/s, learned at a 2.5 s noisy rest to %.2g rad/s\n", e);
    OM_CHECK_LE(e, 3e-3);
}

/* The rest test's accelerometer part compares the reading's 0.1 s mean in the earth frame
 * with that mean 0.2 s into the rest (steadiness), not with the 3 s gravity low-pass. With a
 * bias not yet learned the estimate's tilt is off and moving after a motion (the low-pass and
 * the tilt correction it feeds form a slow, lightly damped loop), the low-pass seconds away
 * from settling: until the twentieth landing the 2.5 s rest after three rolls in 5 s (a gyro
 * with 1% scale error, `strong` noise, bias 0.051 rad/s) was no rest and nothing was learned
 * (5.1e-2 rad/s off); now 1.3e-3. The simulator's strong/mixed seed 3: REQUEST 12.1 -> 3.1 deg. */
static void test_request_learns_the_bias_at_a_rest_after_rolls(void)
{
    const om_vec3 b = om_v3(OM_R(0.02), OM_R(-0.04), OM_R(0.025));
    double e = roll_then_rest(3.0, 5.0, 0.01, 2.5, b, 0.01, 0.2);
    printf("  after three rolls, a 2.5 s noisy rest learns the bias to %.2g rad/s\n", e);
    OM_CHECK_LE(e, 3e-3);
}

/* The drift test's reference is the gyro's 0.1 s mean 0.2 s into the rest (REST_REF_S), not
 * its first value: at a start the mean begins at the first reading, off by that reading's
 * noise (0.017 rad/s in norm through `strong` noise), and moved from it by more than the
 * 0.02 rad/s the test allows as it settled, ending the rest. A 1 s rest at the start (the
 * simulator's) learns a 0.042 rad/s bias in each of 8 noise draws, the worst to 5.7e-3
 * rad/s; until the twentieth landing the worst learned nothing (4.2e-2 off). */
static void test_request_learns_the_bias_at_a_short_start_rest(void)
{
    const om_vec3 b = om_v3(OM_R(-0.04), OM_R(0.005), OM_R(0.01));
    double worst = 0.0;
    uint32_t seed;
    for (seed = 1u; seed <= 8u; seed++) {
        double e = rest_then_turn_seeded(1.0, 100.0, b, 0.01, 0.2, seed);
        worst = e > worst ? e : worst;
    }
    printf("  bias 0.042 rad/s, 1 s noisy start rest, 8 draws: worst %.2g rad/s off\n", worst);
    OM_CHECK_LE(worst, 1e-2);
}

/* The start of a motion is not learned as bias. Two mechanisms: the readings are learned in
 * 0.1 s blocks, one block late, so whatever crept in below the thresholds in the rest's last
 * 0.1-0.2 s is dropped with it; and the gyro's 0.1 s mean may not move by more than 0.02 rad/s
 * from where the rest began, which ends a "rest" whose rate creeps up through the threshold.
 * After rests of 1.55 s and 3.05 s:
 * - a turn whose rate ramps up at 0.3-20 rad/s^2 leaves the bias exactly as the rest learned
 *   it (measured 0; until the nineteenth landing 9.7e-4 rad/s at 0.3 rad/s^2, 3e-4 at 1);
 * - a 90 deg raised-cosine turn, which starts and stops at zero acceleration, over 4 s: 6e-4
 *   rad/s after the short rest (1.6e-3 before), 6 s: 7.5e-4 (3.2e-3), 10 s: 2.1e-3 (7.4e-3).
 *   The slower the turn, the longer its start looks like a rest: over 20 s, 5.5e-3 (6.9e-3). */
static void test_request_does_not_learn_the_start_of_a_motion(void)
{
    const double slopes[] = {0.3, 1.0, 2.0, 5.0, 20.0};
    const om_vec3 zero = om_v3(OM_R(0.0), OM_R(0.0), OM_R(0.0));
    size_t i;
    for (i = 0; i < sizeof slopes / sizeof slopes[0]; i++) {
        OM_CHECK_LE(rest_then_turn(1.55, slopes[i], zero, 0.0, 0.0), 5e-5);
        OM_CHECK_LE(rest_then_turn(3.05, slopes[i], zero, 0.0, 0.0), 5e-5);
    }
    OM_CHECK_LE(rest_then_turn(1.55, -4.0, zero, 0.0, 0.0), 1.2e-3);
    OM_CHECK_LE(rest_then_turn(1.55, -6.0, zero, 0.0, 0.0), 1.5e-3);
    OM_CHECK_LE(rest_then_turn(3.05, -6.0, zero, 0.0, 0.0), 1.5e-3);
    OM_CHECK_LE(rest_then_turn(1.55, -10.0, zero, 0.0, 0.0), 3.5e-3);
}

/* Near a magnetic pole: a field of 50 uT at 86 deg dip has 3.5 uT horizontal, still a
 * heading (the MEKF uses it down to heading_min_ut, 2 uT). Until the eighteenth landing
 * REQUEST refused every reading with sin^2(dip) > 0.99 (|dip| > 84.3 deg) and then never
 * observed the heading: this run ended 55 deg off (the heading of the sensor x axis, its
 * start without a usable field). Noise-free readings, turning about the sensor z axis; the
 * error left (2.0 deg at the end, from the motion, not the field) is the same as with a
 * 60 deg field. With heading_min above the horizontal field every reading is refused,
 * flagged REJECT_MAG. */
static double polar_heading_error(double dip_deg, om_real heading_min_ut, int *refused)
{
    om_request f;
    om_request_config c = OM_REQUEST_CONFIG_DEFAULT;
    om_quat truth = om_quat_from_euler(OM_R(0.1), OM_R(-0.05), OM_R(1.0));
    const double dip = dip_deg * 3.14159265358979 / 180.0;
    const om_vec3 field = om_v3((om_real)(50.0 * cos(dip)), OM_R(0.0), (om_real)(50.0 * sin(dip)));
    int i;
    c.heading_min_ut = heading_min_ut;
    OM_CHECK(om_request_init(&f, &c) == OM_OK);
    *refused = 0;
    for (i = 0; i < 3000; i++) { /* 30 s at 100 Hz */
        om_vec3 w = om_v3(OM_R(0.0), OM_R(0.0), (om_real)(0.3 * sin(0.2 * i * 0.01)));
        om_imu_sample s = sample_at(truth, (uint32_t)i * 10000u, w);
        s.mag_ut = om_quat_rotate_inv(truth, field);
        (void)om_request_update(&f, &s);
        *refused += (om_request_get_flags(&f) & OM_REQUEST_REJECT_MAG) != 0u;
        truth = om_quat_integrate(truth, w, OM_R(0.01));
    }
    return ang(om_request_get_quat(&f), truth) * (double)OM_RAD2DEG;
}

static void test_request_uses_a_steep_field_near_the_magnetic_pole(void)
{
    int refused, refused60;
    double e60 = polar_heading_error(60.0, OM_R(2.0), &refused60);
    double e86 = polar_heading_error(86.0, OM_R(2.0), &refused);
    OM_CHECK(refused60 == 0 && refused == 0);
    OM_CHECK_LE(e60, 3.0);
    OM_CHECK_LE(fabs(e86 - e60), 0.1);
    e86 = polar_heading_error(86.0, OM_R(4.0), &refused);
    OM_CHECK(refused == 3000);
    OM_CHECK(e86 > 10.0);
}

static void test_request_squaring_fallback_matches_newton(void)
{
    /* Newton capped at one iteration cannot confirm convergence on noisy data, so every solve
     * takes the repeated-squaring fallback for lambda: the attitude must be the one the
     * converged Newton gives (same K, lambda to ~1e-7: QTOL covers it) */
    om_request f, g;
    om_request_config c = OM_REQUEST_CONFIG_DEFAULT;
    om_quat truth = om_quat_from_euler(OM_R(0.4), OM_R(-0.3), OM_R(2.0));
    unsigned r = 7u;
    int i;
    c.solve_fraction = OM_R(0.0); /* a solve at every sample */
    OM_CHECK(om_request_init(&g, &c) == OM_OK);
    c.newton_max_iter = 1;
    OM_CHECK(om_request_init(&f, &c) == OM_OK);
    for (i = 0; i < 300; i++) {
        om_imu_sample s = sample_at(truth, (uint32_t)i * 10000u, om_v3(OM_R(0.0), OM_R(0.0), OM_R(0.0)));
        r = r * 1664525u + 1013904223u;
        s.acc_m_s2.x += (om_real)((int)(r >> 24) - 128) / OM_R(200.0); /* +-0.64 m/s^2 */
        s.mag_ut.y += (om_real)((int)((r >> 8) & 255u) - 128) / OM_R(20.0); /* +-6.4 uT */
        OM_CHECK(om_request_update(&f, &s) >= OM_OK);
        OM_CHECK(om_request_update(&g, &s) >= OM_OK);
        OM_CHECK_LE(ang(om_request_get_quat(&f), om_request_get_quat(&g)), QTOL);
    }
    OM_CHECK(om_request_get_stats(&f)->fallbacks > 250u);
    OM_CHECK(om_request_get_stats(&g)->fallbacks == 0u);
    OM_CHECK_LE(ang(om_request_get_quat(&f), truth), 0.05);
}

static void test_request_rejects_nan_and_bad_dt(void)
{
    om_request f, g;
    om_request_config c = OM_REQUEST_CONFIG_DEFAULT;
    om_quat truth = om_quat_from_euler(OM_R(0.1), OM_R(0.2), OM_R(0.3));
    om_imu_sample s;
    int i;
    OM_CHECK(om_request_init(&f, &c) == OM_OK);
    OM_CHECK(om_request_init(&g, &c) == OM_OK);
    for (i = 0; i < 100; i++) {
        om_vec3 w = om_v3(OM_R(0.1), OM_R(-0.05), OM_R(0.2));
        s = sample_at(truth, (uint32_t)i * 5000u, w);
        (void)om_request_update(&f, &s);
        (void)om_request_update(&g, &s);
        truth = om_quat_integrate(truth, w, OM_R(0.005));
        if (i == 50) {
            om_imu_sample bad = s;
            om_quat before = om_request_get_quat(&f);
            bad.gyro_rad_s.y = (om_real)NAN;
            OM_CHECK(om_request_update(&f, &bad) == OM_E_INPUT);
            OM_CHECK(om_request_get_quat(&f).w == before.w && om_request_get_quat(&f).x == before.x &&
                     om_request_get_quat(&f).y == before.y && om_request_get_quat(&f).z == before.z);
            bad = s;
            bad.acc_m_s2 = om_v3(OM_R(0.0), OM_R(0.0), OM_R(0.0));
            bad.mag_ut.x = (om_real)INFINITY;
            bad.t_us = s.t_us; /* same time stamp: dt = 0 is refused */
            OM_CHECK(om_request_update(&f, &bad) == OM_E_INPUT);
            OM_CHECK(om_request_get_quat(&f).w == before.w && om_request_get_quat(&f).x == before.x &&
                     om_request_get_quat(&f).y == before.y && om_request_get_quat(&f).z == before.z);
        }
    }
    OM_CHECK(om_quat_isfinite(om_request_get_quat(&f)));
    OM_CHECK_LE(ang(om_request_get_quat(&f), om_request_get_quat(&g)), 1e-6);
    /* zero and non-finite acc/mag: reading rejected, sample partially used */
    s = sample_at(truth, 100u * 5000u, om_v3(OM_R(0.0), OM_R(0.0), OM_R(0.0)));
    s.acc_m_s2 = om_v3(OM_R(0.0), OM_R(0.0), OM_R(0.0));
    OM_CHECK(om_request_update(&f, &s) == OM_PARTIAL);
    OM_CHECK((om_request_get_flags(&f) & OM_REQUEST_REJECT_ACC) != 0u);
    s.t_us += 5000u;
    s.mag_ut = om_v3((om_real)NAN, OM_R(1.0), OM_R(1.0));
    OM_CHECK(om_request_update(&f, &s) == OM_PARTIAL);
    OM_CHECK(om_quat_isfinite(om_request_get_quat(&f)));
    OM_CHECK_LE(ang(om_request_get_quat(&f), truth), 0.01);
}

/* One gyro-only step from the identity, no solve in between (solve_fraction 1; the step adds
 * kb dm < 0.4 of the memory): the estimate is exactly the gyro step, which must be
 * om_quat_from_rotvec(w dt) at every angle, through the series range (< 0.1 rad) and beyond
 * (the -Os build computes the step with sin/cos everywhere). Float: each component is within a
 * few ulp (sin/cos 1 ulp, the series' omitted terms < 3e-11, one product and normalisation),
 * i.e. an angle of a few times 6e-8; 1e-6 rad leaves a factor ~4 above that. A huge finite
 * rate must leave a finite unit quaternion. */
static void test_request_gyro_step_equals_exact_rotation(void)
{
    const om_real rates[] = {OM_R(0.0), OM_R(1e-30), OM_R(0.004), OM_R(0.35), OM_R(2.0), OM_R(10.0), OM_R(1e18)};
    const om_real tol = OM_REAL_IS_DOUBLE ? OM_R(1e-12) : OM_R(1e-6);
    unsigned k;
    for (k = 0; k < OM_COUNTOF(rates); k++) {
        om_request f;
        om_request_config c = OM_REQUEST_CONFIG_DEFAULT;
        om_imu_sample s;
        om_vec3 w = om_v3(OM_R(0.6) * rates[k], OM_R(-0.48) * rates[k], OM_R(0.64) * rates[k]); /* |w| = rate */
        om_quat q, want;
        c.solve_fraction = OM_R(1.0);
        OM_CHECK(om_request_init(&f, &c) == OM_OK);
        OM_CHECK(om_request_set_quat(&f, om_quat_identity()) == OM_OK);
        s.has = OM_HAS_GYRO;
        s.gyro_rad_s = w;
        s.acc_m_s2 = om_v3(OM_R(0.0), OM_R(0.0), OM_R(0.0));
        s.mag_ut = s.acc_m_s2;
        s.t_us = 1000u;
        OM_CHECK(om_request_update(&f, &s) == OM_OK); /* first sample: timing starts, dt = 0 */
        s.t_us += 240000u;                            /* dt = 0.24 s (max_dt_s 0.25) */
        OM_CHECK(om_request_update(&f, &s) == OM_OK);
        q = om_request_get_quat(&f);
        OM_CHECK(om_quat_isfinite(q));
        OM_CHECK_NEAR(om_quat_dot(q, q), 1.0, 1e-5);
        if (rates[k] < OM_R(100.0)) {
            want = om_quat_from_rotvec(om_v3_scale(w, OM_R(0.24)));
            OM_CHECK_LE(ang(q, want), tol);
        }
    }
}

static void test_request_config_validation(void)
{
    om_request f;
    om_request_config c = OM_REQUEST_CONFIG_DEFAULT;
    c.memory_s = OM_R(0.0);
    OM_CHECK(om_request_init(&f, &c) == OM_E_ARG);
    c = (om_request_config)OM_REQUEST_CONFIG_DEFAULT;
    c.newton_max_iter = 0;
    OM_CHECK(om_request_init(&f, &c) == OM_E_ARG);
    c = (om_request_config)OM_REQUEST_CONFIG_DEFAULT;
    c.heading_min_ut = OM_R(-1.0);
    OM_CHECK(om_request_init(&f, &c) == OM_E_ARG);
    OM_CHECK(om_request_init(NULL, &c) == OM_E_ARG);
}

int main(void)
{
    OM_RUN(test_quest_identity_two_vectors);
    OM_RUN(test_quest_known_rotation_hand_computed);
    OM_RUN(test_quest_180deg_about_each_axis);
    OM_RUN(test_quest_random_attitudes);
    OM_RUN(test_quest_refuses_degenerate_geometry);
    OM_RUN(test_quest_solve_b_keeps_and_changes_the_turned_frame);
    OM_RUN(test_quest_k_from_b_is_davenports_k);
    OM_RUN(test_request_propagation_equals_phi_k_phit);
    OM_RUN(test_request_static_equals_batch_quest);
    OM_RUN(test_request_tracks_rotation_through_180deg);
    OM_RUN(test_request_lasting_field_change_relearned_in_motion_not_at_rest);
    OM_RUN(test_request_time_constants_independent_of_sensor_rate);
    OM_RUN(test_request_rest_detection_independent_of_acc_rate_and_scale);
    OM_RUN(test_request_learns_a_large_bias_through_noise);
    OM_RUN(test_request_learns_the_bias_at_a_rest_after_rolls);
    OM_RUN(test_request_learns_the_bias_at_a_short_start_rest);
    OM_RUN(test_request_does_not_learn_the_start_of_a_motion);
    OM_RUN(test_request_uses_a_steep_field_near_the_magnetic_pole);
    OM_RUN(test_request_squaring_fallback_matches_newton);
    OM_RUN(test_request_rejects_nan_and_bad_dt);
    OM_RUN(test_request_gyro_step_equals_exact_rotation);
    OM_RUN(test_request_config_validation);
    OM_TEST_END("test_request");
}
