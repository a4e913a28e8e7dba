/* test_acccal.c - om_acccal: multi-position least squares, |K (a - b)| = g at every pose. */
#include "openmotion/om_acccal.h"
#include "openmotion/om_math.h"
#include "om_test.h"

#define G 9.80665
/* true symmetric correction and bias (m/s^2) */
static double KT[3][3] = { { 1.02, 0.01, -0.008 }, { 0.01, 0.97, 0.012 }, { -0.008, 0.012, 1.04 } };
static const double BT[3] = { 0.25, -0.15, 0.30 };

static void inv3(double A[3][3], double R[3][3])
{
    double d = A[0][0] * (A[1][1] * A[2][2] - A[1][2] * A[2][1]) - A[0][1] * (A[1][0] * A[2][2] - A[1][2] * A[2][0]) +
               A[0][2] * (A[1][0] * A[2][1] - A[1][1] * A[2][0]);
    R[0][0] = (A[1][1] * A[2][2] - A[1][2] * A[2][1]) / d;
    R[0][1] = (A[0][2] * A[2][1] - A[0][1] * A[2][2]) / d;
    R[0][2] = (A[0][1] * A[1][2] - A[0][2] * A[1][1]) / d;
    R[1][0] = (A[1][2] * A[2][0] - A[1][0] * A[2][2]) / d;
    R[1][1] = (A[0][0] * A[2][2] - A[0][2] * A[2][0]) / d;
    R[1][2] = (A[0][2] * A[1][0] - A[0][0] * A[1][2]) / d;
    R[2][0] = (A[1][0] * A[2][1] - A[1][1] * A[2][0]) / d;
    R[2][1] = (A[0][1] * A[2][0] - A[0][0] * A[2][1]) / d;
    R[2][2] = (A[0][0] * A[1][1] - A[0][1] * A[1][0]) / d;
}

/* raw mean of a pose whose true specific force is g u */
static om_vec3 pose(double K[3][3], double ux, double uy, double uz)
{
    double Ki[3][3], n = sqrt(ux * ux + uy * uy + uz * uz), u[3], h[3];
    int j;
    u[0] = ux / n;
    u[1] = uy / n;
    u[2] = uz / n;
    inv3(K, Ki);
    for (j = 0; j < 3; j++) h[j] = G * (Ki[j][0] * u[0] + Ki[j][1] * u[1] + Ki[j][2] * u[2]) + BT[j];
    return om_v3((om_real)h[0], (om_real)h[1], (om_real)h[2]);
}

/* exact data: float carries ~1e-7 relative per step, the Gauss-Newton solution ~1e-5 of g */
#define TOL (OM_REAL_IS_DOUBLE ? 1e-9 : 1e-4)

static void test_acccal_six_axis_poses_give_bias_and_scales_not_cross_axis(void)
{
    double K[3][3] = { { 1.02, 0, 0 }, { 0, 0.97, 0 }, { 0, 0, 1.04 } };
    om_vec3 p[6];
    om_acccal_result r;
    int i;
    p[0] = pose(K, 1, 0, 0); p[1] = pose(K, -1, 0, 0); p[2] = pose(K, 0, 1, 0);
    p[3] = pose(K, 0, -1, 0); p[4] = pose(K, 0, 0, 1); p[5] = pose(K, 0, 0, -1);
    OM_CHECK(om_acccal_solve(NULL, p, 6, &r) == OM_OK);
    OM_CHECK(r.model == OM_ACCCAL_DIAG);
    OM_CHECK(r.dof == 0);
    for (i = 0; i < 3; i++) {
        OM_CHECK_NEAR(r.cal.b[i], BT[i], TOL * G);
        OM_CHECK_NEAR(r.cal.K[i][i], K[i][i], TOL);
    }
    /* the cross-axis terms are not excited by axis-aligned poses; b and scales are */
    OM_CHECK(r.undetermined == (OM_ACCCAL_P_KXY | OM_ACCCAL_P_KXZ | OM_ACCCAL_P_KYZ));
    OM_CHECK_LE(r.residual_max_m_s2, TOL * G * 10);
}

static void test_acccal_tilted_poses_determine_full_symmetric_K(void)
{
    om_vec3 p[14];
    om_acccal_result r;
    int i, j, n = 0;
    /* 6 axis poses + 8 cube-corner poses */
    p[n++] = pose(KT, 1, 0, 0); p[n++] = pose(KT, -1, 0, 0); p[n++] = pose(KT, 0, 1, 0);
    p[n++] = pose(KT, 0, -1, 0); p[n++] = pose(KT, 0, 0, 1); p[n++] = pose(KT, 0, 0, -1);
    for (i = 0; i < 8; i++) p[n++] = pose(KT, (i & 1) ? 1 : -1, (i & 2) ? 1 : -1, (i & 4) ? 1 : -1);
    OM_CHECK(om_acccal_solve(NULL, p, (size_t)n, &r) == OM_OK);
    OM_CHECK(r.model == OM_ACCCAL_SYM);
    OM_CHECK(r.undetermined == 0);
    OM_CHECK(r.dof == 14 - 9);
    for (i = 0; i < 3; i++) {
        OM_CHECK_NEAR(r.cal.b[i], BT[i], TOL * G);
        for (j = 0; j < 3; j++) OM_CHECK_NEAR(r.cal.K[i][j], KT[i][j], TOL);
    }
    OM_CHECK_LE(r.cond, 1e6);
}

static void test_acccal_explicit_sym_model_on_axis_poses_is_refused(void)
{
    double K[3][3] = { { 1, 0, 0 }, { 0, 1, 0 }, { 0, 0, 1 } };
    om_vec3 p[9];
    om_acccal_config cfg = OM_ACCCAL_CONFIG_DEFAULT;
    om_acccal_result r;
    int i;
    for (i = 0; i < 9; i++) p[i] = pose(K, i % 3 == 0 ? (i < 3 ? 1 : -1) : 0, i % 3 == 1 ? (i < 3 ? 1 : -1) : 0, i % 3 == 2 ? 1 : 0);
    cfg.model = OM_ACCCAL_SYM;
    OM_CHECK(om_acccal_solve(&cfg, p, 9, &r) == OM_E_DEGENERATE);
}

static void test_acccal_too_few_or_identical_poses_are_errors(void)
{
    om_vec3 p[10];
    om_acccal_result r;
    int i;
    for (i = 0; i < 10; i++) p[i] = pose(KT, 0, 0, 1);
    OM_CHECK(om_acccal_solve(NULL, p, 3, &r) == OM_E_NODATA);
    OM_CHECK(om_acccal_solve(NULL, p, 10, &r) == OM_E_DEGENERATE);
    OM_CHECK(r.undetermined == 0x1ffu);
    OM_CHECK(om_acccal_solve(NULL, NULL, 10, &r) == OM_E_ARG);
}

static void test_acccal_skips_nan_poses(void)
{
    double K[3][3] = { { 1.02, 0, 0 }, { 0, 0.97, 0 }, { 0, 0, 1.04 } };
    om_vec3 p[7];
    om_acccal_result r;
    p[0] = pose(K, 1, 0, 0); p[1] = pose(K, -1, 0, 0); p[2] = pose(K, 0, 1, 0);
    p[3] = om_v3((om_real)NAN, OM_R(0.0), OM_R(9.0));
    p[4] = pose(K, 0, -1, 0); p[5] = pose(K, 0, 0, 1); p[6] = pose(K, 0, 0, -1);
    OM_CHECK(om_acccal_solve(NULL, p, 7, &r) == OM_OK);
    OM_CHECK(r.n_poses == 6);
    OM_CHECK_NEAR(r.cal.b[2], BT[2], TOL * G);
}

static void test_acccal_noisy_poses_residual_matches_noise(void)
{
    /* 30 poses on a Fibonacci sphere with 0.01 m/s^2 noise per axis on each mean: the fit
     * residual of |a| is ~0.01 * sqrt((30 - 9) / 30) (the fit absorbs 9 of 30 dof) */
    om_vec3 p[30];
    om_acccal_result r;
    unsigned long long s = 99;
    int i;
    for (i = 0; i < 30; i++) {
        double z = -1 + 2 * (i + 0.5) / 30, rr = sqrt(1 - z * z), ph = 2.399963229728653 * i, nz[3];
        int j;
        p[i] = pose(KT, rr * cos(ph), rr * sin(ph), z);
        for (j = 0; j < 3; j++) {
            double u1, u2;
            s = s * 6364136223846793005ull + 1442695040888963407ull;
            u1 = ((double)(s >> 11) + 0.5) / 9007199254740992.0;
            s = s * 6364136223846793005ull + 1442695040888963407ull;
            u2 = ((double)(s >> 11) + 0.5) / 9007199254740992.0;
            nz[j] = 0.01 * sqrt(-2 * log(u1)) * cos(6.283185307179586 * u2);
        }
        p[i].x += (om_real)nz[0];
        p[i].y += (om_real)nz[1];
        p[i].z += (om_real)nz[2];
    }
    OM_CHECK(om_acccal_solve(NULL, p, 30, &r) == OM_OK);
    OM_CHECK(r.model == OM_ACCCAL_SYM);
    /* 30 samples: the RMS is within a factor 0.6..1.5 of its expectation */
    OM_CHECK_LE(r.residual_rms_m_s2, 1.5 * 0.01 * sqrt(21.0 / 30.0));
    OM_CHECK_LE(0.6 * 0.01 * sqrt(21.0 / 30.0), r.residual_rms_m_s2);
    OM_CHECK_NEAR(r.cal.b[0], BT[0], 0.02);
}

int main(void)
{
    OM_RUN(test_acccal_six_axis_poses_give_bias_and_scales_not_cross_axis);
    OM_RUN(test_acccal_tilted_poses_determine_full_symmetric_K);
    OM_RUN(test_acccal_explicit_sym_model_on_axis_poses_is_refused);
    OM_RUN(test_acccal_too_few_or_identical_poses_are_errors);
    OM_RUN(test_acccal_skips_nan_poses);
    OM_RUN(test_acccal_noisy_poses_residual_matches_noise);
    OM_TEST_END("test_acccal");
}
