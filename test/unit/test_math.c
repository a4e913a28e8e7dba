/* test_math.c - om_math: conversions, round trips, edge cases. */
#include "om_test.h"
#include "openmotion/om_math.h"

/* float build: ~1e-6 relative per op; a chain of a dozen ops stays below 1e-5 */
#define TOL (OM_REAL_IS_DOUBLE ? 1e-12 : 2e-6)
#define ANG_TOL (OM_REAL_IS_DOUBLE ? 1e-9 : 1e-3) /* rad: acos-free angle, float ~ sqrt(eps) */

static double ang(om_quat a, om_quat b) { return (double)om_quat_angle(a, b); }

static void test_quat_identity_rotates_nothing(void)
{
    om_vec3 v = om_quat_rotate(om_quat_identity(), om_v3(OM_R(1.0), OM_R(2.0), OM_R(3.0)));
    OM_CHECK_NEAR(v.x, 1.0, TOL);
    OM_CHECK_NEAR(v.y, 2.0, TOL);
    OM_CHECK_NEAR(v.z, 3.0, TOL);
}

static void test_quat_rotate_z90_maps_x_to_y(void)
{
    om_quat q = om_quat_from_rotvec(om_v3(OM_R(0.0), OM_R(0.0), OM_PI / OM_R(2.0)));
    om_vec3 v = om_quat_rotate(q, om_v3(OM_R(1.0), OM_R(0.0), OM_R(0.0)));
    OM_CHECK_NEAR(v.x, 0.0, 1e-6);
    OM_CHECK_NEAR(v.y, 1.0, 1e-6);
    OM_CHECK_NEAR(v.z, 0.0, 1e-6);
}

static void test_quat_normalize_zero_gives_identity(void)
{
    om_quat q = om_quat_normalize(om_q(OM_R(0.0), OM_R(0.0), OM_R(0.0), OM_R(0.0)));
    OM_CHECK(q.w == OM_R(1.0) && q.x == OM_R(0.0));
    q = om_quat_normalize(om_q((om_real)NAN, OM_R(0.0), OM_R(1.0), OM_R(0.0)));
    OM_CHECK(q.w == OM_R(1.0));
}

static void test_v3_normalize_rejects_zero_and_nan(void)
{
    om_vec3 out = om_v3(OM_R(7.0), OM_R(7.0), OM_R(7.0));
    OM_CHECK(om_v3_normalize(om_v3(OM_R(0.0), OM_R(0.0), OM_R(0.0)), OM_R(0.0), &out) == OM_E_DEGENERATE);
    OM_CHECK(om_v3_normalize(om_v3((om_real)INFINITY, OM_R(0.0), OM_R(0.0)), OM_R(0.0), &out) == OM_E_DEGENERATE);
    OM_CHECK(out.x == OM_R(7.0));
    OM_CHECK(om_v3_normalize(om_v3(OM_R(3.0), OM_R(0.0), OM_R(4.0)), OM_R(0.0), &out) == OM_OK);
    OM_CHECK_NEAR(out.z, 0.8, TOL);
}

static void test_quat_mat_round_trip_random(void)
{
    unsigned s = 12345u;
    int i;
    for (i = 0; i < 2000; i++) {
        om_quat q, q2;
        om_mat3 r;
        s = s * 1103515245u + 12345u; q.w = (om_real)((int)(s >> 8) % 2001 - 1000);
        s = s * 1103515245u + 12345u; q.x = (om_real)((int)(s >> 8) % 2001 - 1000);
        s = s * 1103515245u + 12345u; q.y = (om_real)((int)(s >> 8) % 2001 - 1000);
        s = s * 1103515245u + 12345u; q.z = (om_real)((int)(s >> 8) % 2001 - 1000);
        q = om_quat_normalize(q);
        r = om_quat_to_mat(q);
        OM_CHECK_NEAR(om_mat3_det(&r), 1.0, 1e-5);
        q2 = om_quat_from_mat(&r);
        OM_CHECK_LE(ang(q, q2), ANG_TOL);
    }
}

static void test_quat_from_matrix_near_180deg(void)
{
    int axis;
    for (axis = 0; axis < 3; axis++) {
        om_vec3 rv = om_v3(OM_R(0.0), OM_R(0.0), OM_R(0.0));
        om_quat q, q2;
        om_mat3 r;
        if (axis == 0) rv.x = OM_PI; else if (axis == 1) rv.y = OM_PI; else rv.z = OM_PI;
        q = om_quat_from_rotvec(rv);
        r = om_quat_to_mat(q);
        q2 = om_quat_from_mat(&r);
        OM_CHECK_LE(ang(q, q2), ANG_TOL);
    }
}

static void test_euler_round_trip_and_gimbal_lock(void)
{
    om_real r, p, y;
    om_quat q = om_quat_from_euler(OM_R(0.3), OM_R(-0.7), OM_R(2.5));
    om_quat_to_euler(q, &r, &p, &y);
    OM_CHECK_NEAR(r, 0.3, 1e-5);
    OM_CHECK_NEAR(p, -0.7, 1e-5);
    OM_CHECK_NEAR(y, 2.5, 1e-5);
    /* at pitch = +-90 deg only yaw - roll (or yaw + roll) is defined: compare rotations */
    q = om_quat_from_euler(OM_R(0.4), OM_PI / OM_R(2.0), OM_R(1.0));
    om_quat_to_euler(q, &r, &p, &y);
    OM_CHECK(om_isfinite(r) && om_isfinite(p) && om_isfinite(y));
    OM_CHECK_LE(ang(q, om_quat_from_euler(r, p, y)), 2e-3);
    q = om_quat_from_euler(OM_R(-0.4), -OM_PI / OM_R(2.0), OM_R(-1.0));
    om_quat_to_euler(q, &r, &p, &y);
    OM_CHECK_LE(ang(q, om_quat_from_euler(r, p, y)), 2e-3);
}

static void test_mrp_round_trip(void)
{
    om_quat q = om_quat_from_rotvec(om_v3(OM_R(0.5), OM_R(-1.0), OM_R(2.0)));
    om_vec3 p = om_quat_to_mrp(q);
    OM_CHECK_LE((double)om_v3_norm(p), 1.0 + 1e-6);
    OM_CHECK_LE(ang(q, om_quat_from_mrp(p)), ANG_TOL);
}

static void test_rotvec_round_trip_small_and_large(void)
{
    om_vec3 in[3];
    int i;
    in[0] = om_v3(OM_R(1e-7), OM_R(-2e-7), OM_R(3e-8));
    in[1] = om_v3(OM_R(0.1), OM_R(0.2), OM_R(-0.3));
    in[2] = om_v3(OM_R(0.0), OM_R(3.0), OM_R(0.0));
    for (i = 0; i < 3; i++) {
        om_vec3 o = om_quat_to_rotvec(om_quat_from_rotvec(in[i]));
        OM_CHECK_NEAR(o.x, in[i].x, 1e-5 * (1.0 + fabs((double)in[i].x)));
        OM_CHECK_NEAR(o.y, in[i].y, 1e-5 * (1.0 + fabs((double)in[i].y)));
        OM_CHECK_NEAR(o.z, in[i].z, 1e-5 * (1.0 + fabs((double)in[i].z)));
    }
}

static void test_integrate_constant_rate(void)
{
    om_quat q = om_quat_identity();
    int i;
    for (i = 0; i < 1000; i++) {
        q = om_quat_integrate(q, om_v3(OM_R(0.0), OM_R(0.0), OM_R(1.0)), OM_R(0.001));
    }
    OM_CHECK_LE(ang(q, om_quat_from_rotvec(om_v3(OM_R(0.0), OM_R(0.0), OM_R(1.0)))), 1e-4);
}

static void test_paper_attitude_matrix_equals_R(void)
{
    om_quat q = om_quat_normalize(om_q(OM_R(0.3), OM_R(-0.5), OM_R(0.7), OM_R(0.2)));
    om_real qb[4];
    om_mat3 a, r;
    int i, j;
    om_quat_to_paper(q, qb);
    OM_CHECK(qb[3] == q.w && qb[0] == q.x);
    a = om_paper_attitude_matrix(qb);
    r = om_quat_to_mat(q);
    for (i = 0; i < 3; i++)
        for (j = 0; j < 3; j++) OM_CHECK_NEAR(a.m[i][j], r.m[i][j], 1e-5);
    {
        /* a pure reordering: exact (om_quat_angle(q, q) itself is only ~1e-8 from 0) */
        om_quat back = om_quat_from_paper(qb);
        OM_CHECK(back.w == q.w && back.x == q.x && back.y == q.y && back.z == q.z);
    }
}

static void test_frame_ned_enu_round_trip(void)
{
    om_quat q = om_quat_from_euler(OM_R(0.1), OM_R(0.2), OM_R(0.3));
    om_quat e = om_quat_from_ned(q, OM_FRAME_ENU);
    om_vec3 n_ned = om_quat_rotate(q, om_v3(OM_R(1.0), OM_R(0.0), OM_R(0.0)));
    om_vec3 n_enu = om_quat_rotate(e, om_v3(OM_R(1.0), OM_R(0.0), OM_R(0.0)));
    /* ENU = (E, N, U) = (NED.y, NED.x, -NED.z) */
    OM_CHECK_NEAR(n_enu.x, n_ned.y, 1e-6);
    OM_CHECK_NEAR(n_enu.y, n_ned.x, 1e-6);
    OM_CHECK_NEAR(n_enu.z, -n_ned.z, 1e-6);
    {
        /* the sensor's y and z axes map the same way (the whole rotation, not one axis) */
        int k;
        for (k = 0; k < 2; k++) {
            om_vec3 ax = k == 0 ? om_v3(OM_R(0.0), OM_R(1.0), OM_R(0.0)) : om_v3(OM_R(0.0), OM_R(0.0), OM_R(1.0));
            om_vec3 a_ned = om_quat_rotate(q, ax), a_enu = om_quat_rotate(e, ax);
            OM_CHECK_NEAR(a_enu.x, a_ned.y, 1e-6);
            OM_CHECK_NEAR(a_enu.y, a_ned.x, 1e-6);
            OM_CHECK_NEAR(a_enu.z, -a_ned.z, 1e-6);
        }
        OM_CHECK(e.w >= OM_R(0.0));
        OM_CHECK_LE(ang(om_quat_to_ned(q, OM_FRAME_NED), q), ANG_TOL); /* NED: unchanged */
    }
    OM_CHECK_LE(ang(q, om_quat_to_ned(e, OM_FRAME_ENU)), ANG_TOL);
}

static void test_acc_mag_attitude_known_values(void)
{
    /* level, x north: acc reads -g on z (NED, z down), mag = (20, 0, 45) */
    om_vec3 m = om_v3(OM_R(20.0), OM_R(0.0), OM_R(45.0));
    om_quat q, truth = om_quat_from_euler(OM_R(0.2), OM_R(-0.3), OM_R(1.2));
    om_vec3 a = om_quat_rotate_inv(truth, om_v3(OM_R(0.0), OM_R(0.0), OM_R(-9.81)));
    om_vec3 ms = om_quat_rotate_inv(truth, m);
    OM_CHECK(om_quat_from_acc_mag(a, &ms, &q) == OM_OK);
    OM_CHECK_LE(ang(q, truth), 1e-4);
    OM_CHECK(om_quat_from_acc_mag(a, NULL, &q) == OM_OK);
    {
        om_real r, p;
        om_quat_to_euler(q, &r, &p, NULL);
        OM_CHECK_NEAR(r, 0.2, 1e-5);
        OM_CHECK_NEAR(p, -0.3, 1e-5);
    }
    OM_CHECK(om_quat_from_acc_mag(om_v3(OM_R(0.0), OM_R(0.0), OM_R(0.0)), &ms, &q) == OM_E_DEGENERATE);
    /* magnetometer parallel to gravity: tilt only, flagged */
    OM_CHECK(om_quat_from_acc_mag(a, &a, &q) == OM_PARTIAL);
}

/* one attitude through om_quat_from_acc_mag: the readings it would give, back to the attitude */
static void check_acc_mag_round_trip(om_quat truth)
{
    const om_vec3 m = om_v3(OM_R(19.0), OM_R(0.0), OM_R(45.0)); /* NED field, dip 67 deg */
    om_vec3 a = om_quat_rotate_inv(truth, om_v3(OM_R(0.0), OM_R(0.0), OM_R(-9.81)));
    om_vec3 ms = om_quat_rotate_inv(truth, m), d;
    om_quat q;
    om_mat3 r;
    OM_CHECK(om_quat_from_acc_mag(a, &ms, &q) == OM_OK);
    OM_CHECK_LE(ang(q, truth), ANG_TOL);
    OM_CHECK(q.w >= OM_R(0.0)); /* canonical sign, as om_quat_from_mat */
    /* acc only: the same down (exactly the accelerometer's), ZYX yaw 0 (R21 = cos p sin y = 0,
       R11 = cos p cos y >= 0) */
    OM_CHECK(om_quat_from_acc_mag(a, NULL, &q) == OM_OK);
    d = om_quat_rotate_inv(q, om_v3(OM_R(0.0), OM_R(0.0), OM_R(1.0)));
    OM_CHECK_LE(om_v3_norm(om_v3_sub(d, om_v3_scale(a, OM_R(-1.0) / om_v3_norm(a)))), 1e-5);
    r = om_quat_to_mat(q);
    OM_CHECK_LE(om_fabs(r.m[1][0]), 1e-5);
    OM_CHECK(r.m[0][0] >= OM_R(-1e-6));
}

/* the whole sphere and the singular corners of the half-angle construction: roll 180 deg
   (and just short of it), pitch +-90 deg (gimbal lock: roll and yaw share one axis), yaw
   180 deg; the truth is compared as a rotation, never component-wise */
static void test_acc_mag_attitude_whole_sphere_and_corners(void)
{
    static const double corners[][3] = {
        {3.14159265358979, 0.0, 0.0}, {3.14149265358979, 0.0, 0.0}, {-3.14149265358979, 0.3, 0.0},
        {0.0, 1.5707963267949, 0.0}, {0.0, -1.5707963267949, 0.0}, {0.7, 1.5707963267949, 0.0},
        {0.0, 0.0, 3.14159265358979}, {0.0, 0.0, -3.14149265358979}, {3.14159265358979, 0.0, 3.14159265358979},
        {1.0, -0.5, 3.14159265358979}, {0.0, 1.5706963267949, 2.0}, {-2.0, 0.0, 0.0}};
    unsigned s = 777u;
    int i;
    for (i = 0; i < (int)(sizeof corners / sizeof corners[0]); i++) {
        check_acc_mag_round_trip(om_quat_from_euler((om_real)corners[i][0], (om_real)corners[i][1],
                                                    (om_real)corners[i][2]));
    }
    for (i = 0; i < 2000; i++) {
        om_quat q;
        s = s * 1103515245u + 12345u; q.w = (om_real)((int)(s >> 8) % 2001 - 1000);
        s = s * 1103515245u + 12345u; q.x = (om_real)((int)(s >> 8) % 2001 - 1000);
        s = s * 1103515245u + 12345u; q.y = (om_real)((int)(s >> 8) % 2001 - 1000);
        s = s * 1103515245u + 12345u; q.z = (om_real)((int)(s >> 8) % 2001 - 1000);
        check_acc_mag_round_trip(om_quat_normalize(q));
    }
    {
        om_quat q;
        om_vec3 a = om_v3(OM_R(0.0), OM_R(0.0), OM_R(-9.81)), bad = om_v3(OM_R(1.0), (om_real)NAN, OM_R(0.0));
        OM_CHECK(om_quat_from_acc_mag(bad, NULL, &q) == OM_E_DEGENERATE);
        OM_CHECK(om_quat_from_acc_mag(a, &bad, &q) == OM_PARTIAL); /* non-finite field: tilt only */
        OM_CHECK_LE(ang(q, om_quat_identity()), ANG_TOL);
        OM_CHECK(om_quat_from_acc_mag(a, NULL, NULL) == OM_E_ARG);
    }
}

/* ---- the library's own float kernels, against double libm ---------------------------- */

/* one unit in the last place of a float of the value d */
static double ulp_f(double d)
{
    int e;
    if (d == 0.0) {
        return ldexp(1.0, -149);
    }
    (void)frexp(d, &e);
    return ldexp(1.0, e - 24);
}

/* largest |got - want| - abs_tol in ulps of want over the sweep */
#define KN 40000

static void test_own_sin_cos_accuracy(void)
{
    double worst = 0.0, excess = 0.0;
    int i;
    for (i = 0; i <= KN; i++) {
        float x = (float)(-8.0 + 16.0 * i / KN);
        double ds = sin((double)x), dc = cos((double)x);
        double es = fabs((double)om_sinf(x) - ds) / ulp_f(ds), ec = fabs((double)om_cosf(x) - dc) / ulp_f(dc);
        worst = es > worst ? es : worst;
        worst = ec > worst ? ec : worst;
    }
    OM_CHECK_LE(worst, 2.0); /* measured 1.55 ulp (2e6 points) */
    for (i = 0; i <= KN; i++) {
        /* the reduction's own error: |x| 2^-47 absolute, 1.6e-11 at 6400 (measured) */
        float x = (float)(-6400.0 + 12800.0 * i / KN) + (float)i * 1e-4f;
        double ds = sin((double)x), dc = cos((double)x);
        double es = fabs((double)om_sinf(x) - ds) - 2.0 * ulp_f(ds), ec = fabs((double)om_cosf(x) - dc) - 2.0 * ulp_f(dc);
        excess = es > excess ? es : excess;
        excess = ec > excess ? ec : excess;
    }
    OM_CHECK_LE(excess, 3e-11);
    OM_CHECK(om_sinf(0.0f) == 0.0f && om_cosf(0.0f) == 1.0f);
    OM_CHECK(om_sinf(1e-30f) == 1e-30f);
    /* up to |x| < 65536 within 1e-6 (the reduction's error grows as |x| 2^-36); beyond, a
       finite sin/cos pair of one angle (filters turn huge finite rates into finite
       quaternions); NaN and infinities: NaN */
    OM_CHECK_NEAR(om_sinf(65535.5f), sin(65535.5), 1.5e-6);
    OM_CHECK_NEAR(om_cosf(-60001.25f), cos(-60001.25), 1.5e-6);
    OM_CHECK_NEAR(om_sinf(1e5f), sin(1e5), 0.0078); /* within ulp(1e5) = 2^-7 */
    {
        const float big[] = {65536.0f, -1e6f, 5.2e7f, -1e18f, 3.4e38f};
        unsigned j;
        for (j = 0; j < sizeof big / sizeof big[0]; j++) {
            double sn = (double)om_sinf(big[j]), cs = (double)om_cosf(big[j]);
            OM_CHECK_NEAR(sn * sn + cs * cs, 1.0, 1e-6);
        }
    }
    OM_CHECK(om_sinf((float)NAN) != om_sinf((float)NAN));
    OM_CHECK(om_cosf((float)INFINITY) != om_cosf((float)INFINITY));
    OM_CHECK(om_sinf(-(float)INFINITY) != om_sinf(-(float)INFINITY));
}

static void test_own_atan2_asin_acos_accuracy(void)
{
    double worst = 0.0;
    uint32_t r = 12345u;
    int i;
    for (i = 0; i < KN; i++) {
        /* every octant, magnitudes 1e-30 .. 1e30 */
        double th, m, d;
        float y, x;
        r = r * 1664525u + 1013904223u;
        th = ((double)(r >> 8) / 16777216.0 * 2.0 - 1.0) * 3.14159265358979323846;
        r = r * 1664525u + 1013904223u;
        m = pow(10.0, (double)(r >> 8) / 16777216.0 * 60.0 - 30.0);
        y = (float)(m * sin(th));
        x = (float)(m * cos(th));
        d = atan2((double)y, (double)x);
        d = fabs((double)om_atan2f(y, x) - d) / ulp_f(d);
        worst = d > worst ? d : worst;
    }
    OM_CHECK_LE(worst, 4.0); /* measured 3.0 ulp (2e6 points) */
    worst = 0.0;
    for (i = 0; i <= KN; i++) {
        float x = (float)(-1.0 + 2.0 * i / KN), xe = 1.0f - (float)i * 5.9604645e-8f; /* 1 - i 2^-24 */
        double a = asin((double)x), c = acos((double)x), ae = asin((double)xe), ce = acos((double)xe);
        double e1 = fabs((double)om_asinf(x) - a) / ulp_f(a), e2 = fabs((double)om_acosf(x) - c) / ulp_f(c);
        double e3 = fabs((double)om_asinf(xe) - ae) / ulp_f(ae);
        double e4 = ce > 0.0 ? fabs((double)om_acosf(xe) - ce) / ulp_f(ce) : 0.0;
        worst = e1 > worst ? e1 : worst;
        worst = e2 > worst ? e2 : worst;
        worst = e3 > worst ? e3 : worst;
        worst = e4 > worst ? e4 : worst;
    }
    OM_CHECK_LE(worst, 4.0); /* measured 3.6 ulp */
    /* C's atan2 at the signed zeros and infinities */
    OM_CHECK(om_atan2f(0.0f, 1.0f) == 0.0f);
    OM_CHECK_NEAR(om_atan2f(0.0f, -0.0f), OM_PI, 1e-6);
    OM_CHECK_NEAR(om_atan2f(-0.0f, -1.0f), -OM_PI, 1e-6);
    OM_CHECK_NEAR(om_atan2f(1.0f, 0.0f), OM_PI / 2, 1e-6);
    OM_CHECK_NEAR(om_atan2f(-(float)INFINITY, (float)INFINITY), -OM_PI / 4, 1e-6);
    OM_CHECK_NEAR(om_atan2f(1.0f, -(float)INFINITY), OM_PI, 1e-6);
    OM_CHECK(om_atan2f((float)NAN, 1.0f) != om_atan2f((float)NAN, 1.0f));
    OM_CHECK(om_asinf(1.5f) != om_asinf(1.5f));
    OM_CHECK(om_asinf(1.0f) == 1.57079637f && om_acosf(1.0f) == 0.0f);
}

static void test_own_exp_log_floor(void)
{
    double worst = 0.0;
    int i;
    for (i = 0; i <= KN; i++) {
        float x = (float)(-87.3 + 176.0 * i / KN);
        double d;
        if (x > 88.72f) {
            break;
        }
        d = exp((double)x);
        d = fabs((double)om_expf(x) - d) / ulp_f(d);
        worst = d > worst ? d : worst;
    }
    OM_CHECK_LE(worst, 1.5); /* measured 0.98 ulp */
    worst = 0.0;
    for (i = 0; i <= KN; i++) {
        float x = (float)pow(10.0, -45.0 + 83.5 * i / KN), x1 = 1.0f + (float)(i - KN / 2) * 1.1920929e-7f;
        double d = log((double)x), d1 = log((double)x1);
        double e = fabs((double)om_logf(x) - d) / ulp_f(d), e1 = x1 == 1.0f ? 0.0 : fabs((double)om_logf(x1) - d1) / ulp_f(d1);
        worst = e > worst ? e : worst;
        worst = e1 > worst ? e1 : worst;
    }
    OM_CHECK_LE(worst, 1.5); /* measured 0.78 ulp, subnormals and 1 +- k eps included */
    OM_CHECK(om_expf(0.0f) == 1.0f && om_logf(1.0f) == 0.0f);
    OM_CHECK(om_expf(-100.0f) == 0.0f && om_expf(-(float)INFINITY) == 0.0f);
    OM_CHECK(om_expf(100.0f) == (float)INFINITY && om_expf((float)INFINITY) == (float)INFINITY);
    OM_CHECK(om_expf((float)NAN) != om_expf((float)NAN));
    OM_CHECK(om_logf(0.0f) == -(float)INFINITY && om_logf((float)INFINITY) == (float)INFINITY);
    OM_CHECK(om_logf(-1.0f) != om_logf(-1.0f) && om_logf((float)NAN) != om_logf((float)NAN));
    OM_CHECK(om_floorf(-0.5f) == -1.0f && om_floorf(2.5f) == 2.0f && om_floorf(-3.0f) == -3.0f);
    OM_CHECK(om_floorf(1e30f) == 1e30f && om_floorf(-8388609.0f) == -8388609.0f);
}

/* om_sqrtf (the freestanding build's square root): correctly rounded, so equal to the
   double square root rounded to float (double rounding is exact for sqrt: 53 >= 2*24 + 2),
   on every 65537th bit pattern of the positive floats (subnormals included) and the specials */
static void test_own_sqrt_correctly_rounded(void)
{
    uint32_t u;
    int bad = 0, n = 0;
    for (u = 1u; u < 0x7f800000u; u += 65537u) {
        union {
            uint32_t u;
            float f;
        } b;
        b.u = u;
        if (om_sqrtf(b.f) != (float)sqrt((double)b.f)) {
            bad++;
        }
        n++;
    }
    OM_CHECK(n > 30000 && bad == 0);
    OM_CHECK(om_sqrtf(4.0f) == 2.0f && om_sqrtf(2.0f) == 1.41421354f && om_sqrtf(1e-45f) == (float)sqrt((double)1e-45f));
    OM_CHECK(om_sqrtf(0.0f) == 0.0f && om_sqrtf((float)INFINITY) == (float)INFINITY);
    OM_CHECK(om_sqrtf(-1.0f) != om_sqrtf(-1.0f) && om_sqrtf((float)NAN) != om_sqrtf((float)NAN));
}

int main(void)
{
    OM_RUN(test_quat_identity_rotates_nothing);
    OM_RUN(test_quat_rotate_z90_maps_x_to_y);
    OM_RUN(test_quat_normalize_zero_gives_identity);
    OM_RUN(test_v3_normalize_rejects_zero_and_nan);
    OM_RUN(test_quat_mat_round_trip_random);
    OM_RUN(test_quat_from_matrix_near_180deg);
    OM_RUN(test_euler_round_trip_and_gimbal_lock);
    OM_RUN(test_mrp_round_trip);
    OM_RUN(test_rotvec_round_trip_small_and_large);
    OM_RUN(test_integrate_constant_rate);
    OM_RUN(test_paper_attitude_matrix_equals_R);
    OM_RUN(test_frame_ned_enu_round_trip);
    OM_RUN(test_acc_mag_attitude_known_values);
    OM_RUN(test_acc_mag_attitude_whole_sphere_and_corners);
    OM_RUN(test_own_sin_cos_accuracy);
    OM_RUN(test_own_atan2_asin_acos_accuracy);
    OM_RUN(test_own_exp_log_floor);
    OM_RUN(test_own_sqrt_correctly_rounded);
    OM_TEST_END("test_math");
}
