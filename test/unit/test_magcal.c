/* test_magcal.c - om_magcal: TWOSTEP + maximum-likelihood hard/soft-iron fit. */
#include "openmotion/om_magcal.h"
#include "openmotion/om_math.h"
#include "om_test.h"

#define N 2000
static om_vec3 s_raw[N];

/* deterministic noise: LCG + Box-Muller (double only in the test) */
static unsigned long long s_lcg = 12345u;
static double urand(void)
{
    s_lcg = s_lcg * 6364136223846793005ull + 1442695040888963407ull;
    return ((double)(s_lcg >> 11) + 0.5) / 9007199254740992.0;
}
static double nrand(void) { return sqrt(-2.0 * log(urand())) * cos(6.283185307179586 * urand()); }

/* true correction: symmetric soft iron (|K_true d| = 50 uT), hard iron 78 uT > the field */
static double KT[3][3] = { { 1.10, 0.05, -0.03 }, { 0.05, 0.90, 0.02 }, { -0.03, 0.02, 1.05 } };
static const double BT[3] = { 60.0, -40.0, 30.0 };
#define FIELD 50.0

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

/* raw = K^-1 (F u) + b + n, u on a Fibonacci sphere (zmax < 1 limits it to a cap/band) */
static void make_cloud(double K[3][3], double sigma, double zmin, double zmax)
{
    double Ki[3][3];
    int i, j;
    inv3(K, Ki);
    for (i = 0; i < N; i++) {
        double z = zmin + (zmax - zmin) * ((double)i + 0.5) / N, r = sqrt(1.0 - z * z), ph = 2.399963229728653 * i;
        double u[3] = { r * cos(ph), r * sin(ph), z }, h[3];
        for (j = 0; j < 3; j++)
            h[j] = FIELD * (Ki[j][0] * u[0] + Ki[j][1] * u[1] + Ki[j][2] * u[2]) + BT[j] + sigma * nrand();
        s_raw[i] = om_v3((om_real)h[0], (om_real)h[1], (om_real)h[2]);
    }
}

/* noise-free: float keeps ~1e-7 relative per operation, the solve amplifies it by about the
 * Hessian's condition (~1e2 here): 5e-5 relative on K (1e-9 in double) */
#define KTOL (OM_REAL_IS_DOUBLE ? 1e-9 : 5e-5)

static void test_magcal_recovers_hard_and_soft_iron_noise_free(void)
{
    om_magcal ws;
    om_magcal_config cfg = OM_MAGCAL_CONFIG_DEFAULT;
    om_magcal_result r;
    int i, j;
    make_cloud(KT, 0.0, -1.0, 1.0);
    cfg.field = (om_real)FIELD;
    OM_CHECK(om_magcal_solve(&ws, &cfg, s_raw, N, &r) == OM_OK);
    for (i = 0; i < 3; i++) {
        OM_CHECK_NEAR(r.cal.b[i], BT[i], KTOL * 100.0 * FIELD);
        for (j = 0; j < 3; j++) OM_CHECK_NEAR(r.cal.K[i][j], KT[i][j], KTOL * 10.0);
    }
    OM_CHECK_LE(r.residual_rms, KTOL * FIELD * 10.0);
    OM_CHECK(r.converged == 1);
    OM_CHECK(r.n_used == N && r.n_rejected == 0);
    OM_CHECK_NEAR(r.field, FIELD, 1e-3);
}

static void test_magcal_ml_fits_to_the_noise_floor_and_beats_twostep(void)
{
    om_magcal ws;
    om_magcal_config cfg = OM_MAGCAL_CONFIG_DEFAULT;
    om_magcal_result r;
    const double sigma = 0.5; /* uT per axis, raw */
    int i;
    s_lcg = 7;
    make_cloud(KT, sigma, -1.0, 1.0);
    cfg.field = (om_real)FIELD;
    OM_CHECK(om_magcal_solve(&ws, &cfg, s_raw, N, &r) == OM_OK);
    /* radial noise after correction: sigma |K^T u|, between 0.9 and 1.1 sigma for this K;
     * the RMS of 2000 samples is within ~5 % of it */
    OM_CHECK_LE(r.residual_rms, 1.1 * 1.05 * sigma);
    OM_CHECK_LE(0.9 * 0.95 * sigma, r.residual_rms);
    OM_CHECK_LE(r.residual_rms, (double)r.residual_twostep * (1.0 + 1e-4));
    /* hard iron to a few sigma / sqrt(N) (x the geometry factor ~3) */
    for (i = 0; i < 3; i++) OM_CHECK_NEAR(r.cal.b[i], BT[i], 6.0 * sigma / sqrt((double)N) * 3.0);
    OM_CHECK(r.newton_steps >= 1);
}

static void test_magcal_rotated_soft_iron_fits_magnitudes(void)
{
    /* K_true = R P with a 10 deg rotation: the symmetric fit returns P (rotation unobservable) */
    double c = cos(0.1745), s = sin(0.1745), K[3][3];
    double R[3][3] = { { c, -s, 0 }, { s, c, 0 }, { 0, 0, 1 } };
    om_magcal ws;
    om_magcal_config cfg = OM_MAGCAL_CONFIG_DEFAULT;
    om_magcal_result r;
    int i, j, k;
    for (i = 0; i < 3; i++)
        for (j = 0; j < 3; j++) {
            K[i][j] = 0;
            for (k = 0; k < 3; k++) K[i][j] += R[i][k] * KT[k][j];
        }
    make_cloud(K, 0.0, -1.0, 1.0);
    cfg.field = (om_real)FIELD;
    OM_CHECK(om_magcal_solve(&ws, &cfg, s_raw, N, &r) == OM_OK);
    for (i = 0; i < 3; i++)
        for (j = 0; j < 3; j++) OM_CHECK_NEAR(r.cal.K[i][j], KT[i][j], KTOL * 10.0);
}

static void test_magcal_default_scale_keeps_sensor_gain_and_unit_option(void)
{
    om_magcal ws;
    om_magcal_config cfg = OM_MAGCAL_CONFIG_DEFAULT;
    om_magcal_result r;
    om_real rms, mean;
    double det;
    make_cloud(KT, 0.0, -1.0, 1.0);
    OM_CHECK(om_magcal_solve(&ws, &cfg, s_raw, N, &r) == OM_OK);
    det = r.cal.K[0][0] * (r.cal.K[1][1] * r.cal.K[2][2] - r.cal.K[1][2] * r.cal.K[2][1]) -
          r.cal.K[0][1] * (r.cal.K[1][0] * r.cal.K[2][2] - r.cal.K[1][2] * r.cal.K[2][0]) +
          r.cal.K[0][2] * (r.cal.K[1][0] * r.cal.K[2][1] - r.cal.K[1][1] * r.cal.K[2][0]);
    OM_CHECK_NEAR(det, 1.0, KTOL * 30.0);
    /* det K_true = 1.0346..., so the raw mean gain sees F = 50 / det^(1/3) */
    OM_CHECK_NEAR(r.field, FIELD / cbrt(1.10 * (0.90 * 1.05 - 0.0004) - 0.05 * (0.0525 + 0.0006) - 0.03 * (0.001 + 0.027)),
                  FIELD * KTOL * 30.0);
    cfg.field = OM_R(1.0);
    OM_CHECK(om_magcal_solve(&ws, &cfg, s_raw, N, &r) == OM_OK);
    OM_CHECK(om_magcal_residual(&r.cal, s_raw, N, OM_R(1.0), &rms, &mean) == OM_OK);
    OM_CHECK_NEAR(mean, 1.0, KTOL * 10.0);
}

static void test_magcal_refuses_planar_cloud(void)
{
    om_magcal ws;
    om_magcal_result r;
    /* a +-3 deg band around the equator: rotation about one axis only */
    make_cloud(KT, 0.05, -0.05, 0.05);
    OM_CHECK(om_magcal_solve(&ws, NULL, s_raw, N, &r) == OM_E_DEGENERATE);
    OM_CHECK_LE(r.spread_ratio, 0.1);
}

static void test_magcal_needs_12_finite_samples_and_skips_nan(void)
{
    om_magcal ws;
    om_magcal_result r;
    int i;
    make_cloud(KT, 0.0, -1.0, 1.0);
    OM_CHECK(om_magcal_solve(&ws, NULL, s_raw, 11, &r) == OM_E_NODATA);
    for (i = 0; i < N; i += 10) s_raw[i].y = (om_real)NAN;
    OM_CHECK(om_magcal_solve(&ws, NULL, s_raw, N, &r) == OM_OK);
    OM_CHECK(r.n_rejected == N / 10 && r.n_used == N - N / 10);
    OM_CHECK(om_magcal_solve(NULL, NULL, s_raw, N, &r) == OM_E_ARG);
    {
        om_magcal_config bad = OM_MAGCAL_CONFIG_DEFAULT;
        bad.max_iter = 0;
        OM_CHECK(om_magcal_solve(&ws, &bad, s_raw, N, &r) == OM_E_ARG);
    }
}

int main(void)
{
    OM_RUN(test_magcal_recovers_hard_and_soft_iron_noise_free);
    OM_RUN(test_magcal_ml_fits_to_the_noise_floor_and_beats_twostep);
    OM_RUN(test_magcal_rotated_soft_iron_fits_magnitudes);
    OM_RUN(test_magcal_default_scale_keeps_sensor_gain_and_unit_option);
    OM_RUN(test_magcal_refuses_planar_cloud);
    OM_RUN(test_magcal_needs_12_finite_samples_and_skips_nan);
    OM_TEST_END("test_magcal");
}
