/* test_calib.c - om_calib: corrected = K (raw - b) in front of the filters, and the dense
 * helpers the calibration solvers share. */
#include "openmotion/om_calib.h"
#include "openmotion/om_math.h"
#include "om_test.h"

/* float: a handful of roundings of O(1) numbers, ~1e-6; double far below */
#define TOL (OM_REAL_IS_DOUBLE ? 1e-12 : 2e-6)

static om_calib_sensor example(void)
{
    om_calib_sensor c = { { OM_R(0.5), OM_R(-1.0), OM_R(2.0) },
                          { { OM_R(1.1), OM_R(0.02), OM_R(-0.03) },
                            { OM_R(0.01), OM_R(0.95), OM_R(0.04) },
                            { OM_R(-0.02), OM_R(0.03), OM_R(1.05) } } };
    return c;
}

static void test_calib_identity_default_changes_nothing(void)
{
    om_calib c = OM_CALIB_IDENTITY, d;
    om_imu_sample s = { 0, OM_HAS_GYRO | OM_HAS_ACC | OM_HAS_MAG, { OM_R(0.1), OM_R(-0.2), OM_R(0.3) },
                        { OM_R(1.0), OM_R(2.0), OM_R(9.0) }, { OM_R(20.0), OM_R(-5.0), OM_R(40.0) } };
    om_imu_sample t = s;
    om_calib_identity(&d);
    OM_CHECK(om_calib_apply(&c, &t) == OM_OK);
    OM_CHECK(t.gyro_rad_s.x == s.gyro_rad_s.x && t.acc_m_s2.z == s.acc_m_s2.z && t.mag_ut.y == s.mag_ut.y);
    OM_CHECK(d.mag.K[1][1] == OM_R(1.0) && d.mag.K[0][1] == OM_R(0.0) && d.acc.b[2] == OM_R(0.0));
    OM_CHECK(om_calib_validate(&c) == OM_OK);
}

static void test_calib_apply_is_K_times_raw_minus_b(void)
{
    om_calib_sensor c = example();
    om_vec3 raw = om_v3(OM_R(3.0), OM_R(1.0), OM_R(-2.0)), y = om_calib_sensor_apply(&c, raw);
    /* by hand: d = (2.5, 2, -4) */
    OM_CHECK_NEAR(y.x, 1.1 * 2.5 + 0.02 * 2 - 0.03 * -4, TOL * 10);
    OM_CHECK_NEAR(y.y, 0.01 * 2.5 + 0.95 * 2 + 0.04 * -4, TOL * 10);
    OM_CHECK_NEAR(y.z, -0.02 * 2.5 + 0.03 * 2 + 1.05 * -4, TOL * 10);
}

static void test_calib_apply_touches_only_present_sensors(void)
{
    om_calib c = OM_CALIB_IDENTITY;
    om_imu_sample s = { 0, OM_HAS_ACC, { OM_R(1.0), OM_R(1.0), OM_R(1.0) }, { OM_R(1.0), OM_R(1.0), OM_R(1.0) },
                        { OM_R(1.0), OM_R(1.0), OM_R(1.0) } };
    c.gyro.b[0] = OM_R(0.5);
    c.acc.b[0] = OM_R(0.25);
    c.mag.b[0] = OM_R(0.75);
    OM_CHECK(om_calib_apply(&c, &s) == OM_OK);
    OM_CHECK(s.acc_m_s2.x == OM_R(0.75));
    OM_CHECK(s.gyro_rad_s.x == OM_R(1.0) && s.mag_ut.x == OM_R(1.0));
    OM_CHECK(om_calib_apply(NULL, &s) == OM_E_ARG && om_calib_apply(&c, NULL) == OM_E_ARG);
}

static void test_calib_unapply_inverts_apply(void)
{
    om_calib_sensor c = example();
    om_vec3 raw = om_v3(OM_R(-7.0), OM_R(4.0), OM_R(0.5)), back;
    OM_CHECK(om_calib_sensor_unapply(&c, om_calib_sensor_apply(&c, raw), &back) == OM_OK);
    OM_CHECK_NEAR(back.x, raw.x, TOL * 20);
    OM_CHECK_NEAR(back.y, raw.y, TOL * 20);
    OM_CHECK_NEAR(back.z, raw.z, TOL * 20);
}

static void test_calib_rejects_singular_or_nan_correction(void)
{
    om_calib_sensor c = example();
    om_vec3 out = om_v3(OM_R(9.0), OM_R(9.0), OM_R(9.0));
    c.K[2][0] = c.K[0][0];
    c.K[2][1] = c.K[0][1];
    c.K[2][2] = c.K[0][2]; /* two equal rows */
    OM_CHECK(om_calib_sensor_validate(&c) == OM_E_RANGE);
    OM_CHECK(om_calib_sensor_unapply(&c, out, &out) == OM_E_RANGE);
    OM_CHECK(out.x == OM_R(9.0));
    c = example();
    c.b[1] = (om_real)NAN;
    OM_CHECK(om_calib_sensor_validate(&c) == OM_E_RANGE);
    OM_CHECK(om_calib_sensor_validate(NULL) == OM_E_ARG);
}

static void test_calib_nan_reading_stays_nan_for_the_filter_to_reject(void)
{
    om_calib_sensor c = example();
    om_vec3 y = om_calib_sensor_apply(&c, om_v3((om_real)NAN, OM_R(0.0), OM_R(0.0)));
    OM_CHECK(!om_v3_isfinite(y));
}

static void test_calib_spd_solve_known_answer(void)
{
    /* A = [4 2 0; 2 5 1; 0 1 3], x = (1, -2, 3) => y = A x = (0, -5, 7) */
    om_real A[9] = { OM_R(4.0), OM_R(2.0), OM_R(0.0), OM_R(2.0), OM_R(5.0), OM_R(1.0),
                     OM_R(0.0), OM_R(1.0), OM_R(3.0) };
    om_real y[3] = { OM_R(0.0), OM_R(-5.0), OM_R(7.0) }, x[3];
    om_real B[4] = { OM_R(1.0), OM_R(2.0), OM_R(2.0), OM_R(4.0) }, yb[2] = { OM_R(1.0), OM_R(1.0) };
    OM_CHECK(om_calib_spd_solve(3, A, y, x) == OM_OK);
    OM_CHECK_NEAR(x[0], 1.0, TOL * 10);
    OM_CHECK_NEAR(x[1], -2.0, TOL * 10);
    OM_CHECK_NEAR(x[2], 3.0, TOL * 10);
    OM_CHECK(om_calib_spd_solve(2, B, yb, x) == OM_E_NUMERIC); /* singular */
    OM_CHECK(om_calib_spd_solve(11, A, y, x) == OM_E_ARG);
}

static void test_calib_sym_eig_and_sqrt_known_answer(void)
{
    /* eigenvalues of [2 1; 1 2] are 1 and 3; sqrt of diag(4, 9, 16) is diag(2, 3, 4) */
    om_real A[4] = { OM_R(2.0), OM_R(1.0), OM_R(1.0), OM_R(2.0) }, ev[2], V[4];
    om_real D[9] = { OM_R(4.0), OM_R(0.0), OM_R(0.0), OM_R(0.0), OM_R(9.0), OM_R(0.0),
                     OM_R(0.0), OM_R(0.0), OM_R(16.0) }, S[9], Si[9];
    OM_CHECK(om_calib_sym_eig(2, A, ev, V) == OM_OK);
    OM_CHECK_NEAR(ev[0], 1.0, TOL * 10);
    OM_CHECK_NEAR(ev[1], 3.0, TOL * 10);
    OM_CHECK_NEAR(om_fabs(V[0]), 0.7071067811865476, TOL * 10); /* (1, -1)/sqrt 2 */
    OM_CHECK(om_calib_sym3_sqrt(D, S, Si) == OM_OK);
    OM_CHECK_NEAR(S[4], 3.0, TOL * 10);
    OM_CHECK_NEAR(Si[8], 0.25, TOL * 10);
    OM_CHECK_NEAR(S[1], 0.0, TOL * 10);
    D[8] = OM_R(-1.0);
    OM_CHECK(om_calib_sym3_sqrt(D, S, Si) == OM_E_NUMERIC);
}

/* The in-place solvers (used by om_magcal/om_magonline to keep their matrices off the
 * stack) perform the same operations in the same order as the copying ones on the caller's
 * buffer: results must be equal exactly (==, not within a tolerance), on a 9x9 SPD matrix
 * (the magnetometer fit's size) and a 3x3 one; and x may alias y. */
static void test_calib_inplace_solvers_equal_copying_ones_exactly(void)
{
    om_real M[81], A[81], W[81], y[9], x1[9], x2[9], e1[9], e2[9], V1[81], V2[81], S1[9], S2[9], Si1[9], Si2[9];
    unsigned s = 12345u;
    int i, j, k, n, same = 1;
    for (i = 0; i < 81; i++) {
        s = s * 1103515245u + 12345u;
        M[i] = (om_real)((double)(s >> 8) / 16777216.0 - 0.5);
    }
    for (n = 3; n <= 9; n += 6) {
        for (i = 0; i < n; i++)
            for (j = 0; j < n; j++) {
                om_real a = i == j ? OM_R(0.1) : OM_R(0.0);
                for (k = 0; k < n; k++) a += M[i * 9 + k] * M[j * 9 + k];
                A[i * n + j] = a;
            }
        for (i = 0; i < n; i++) y[i] = M[i] + OM_R(0.25);
        OM_CHECK(om_calib_spd_solve(n, A, y, x1) == OM_OK);
        for (i = 0; i < n * n; i++) W[i] = A[i];
        OM_CHECK(om_calib_spd_solve_inplace(n, W, y, x2) == OM_OK);
        for (i = 0; i < n; i++) same &= x1[i] == x2[i];
        for (i = 0; i < n * n; i++) W[i] = A[i];
        for (i = 0; i < n; i++) x2[i] = y[i];
        OM_CHECK(om_calib_spd_solve_inplace(n, W, x2, x2) == OM_OK); /* x aliases y */
        for (i = 0; i < n; i++) same &= x1[i] == x2[i];
        OM_CHECK(om_calib_sym_eig(n, A, e1, V1) == OM_OK);
        for (i = 0; i < n * n; i++) W[i] = A[i];
        OM_CHECK(om_calib_sym_eig_inplace(n, W, e2, V2) == OM_OK);
        for (i = 0; i < n; i++) same &= e1[i] == e2[i];
        for (i = 0; i < n * n; i++) same &= V1[i] == V2[i];
        for (i = 0; i < n * n; i++) W[i] = A[i];
        OM_CHECK(om_calib_sym_eig_inplace(n, W, e2, NULL) == OM_OK); /* eigenvalues only */
        for (i = 0; i < n; i++) same &= e1[i] == e2[i];
    }
    /* the 3x3 square root (A symmetric: a[i][j] and a[j][i] are the same sums) */
    for (i = 0; i < 3; i++)
        for (j = 0; j < 3; j++) {
            om_real a = i == j ? OM_R(0.1) : OM_R(0.0);
            for (k = 0; k < 3; k++) a += M[i * 9 + k] * M[j * 9 + k];
            A[i * 3 + j] = a;
        }
    OM_CHECK(om_calib_sym3_sqrt(A, S1, Si1) == OM_OK);
    for (i = 0; i < 9; i++) W[i] = A[i];
    OM_CHECK(om_calib_sym3_sqrt_inplace(W, V2, S2, Si2) == OM_OK);
    for (i = 0; i < 9; i++) same &= S1[i] == S2[i] && Si1[i] == Si2[i];
    OM_CHECK(same);
    OM_CHECK(om_calib_sym3_sqrt_inplace(W, NULL, S2, NULL) == OM_E_ARG);
    OM_CHECK(om_calib_spd_solve_inplace(11, W, y, x2) == OM_E_ARG);
}

int main(void)
{
    OM_RUN(test_calib_identity_default_changes_nothing);
    OM_RUN(test_calib_apply_is_K_times_raw_minus_b);
    OM_RUN(test_calib_apply_touches_only_present_sensors);
    OM_RUN(test_calib_unapply_inverts_apply);
    OM_RUN(test_calib_rejects_singular_or_nan_correction);
    OM_RUN(test_calib_nan_reading_stays_nan_for_the_filter_to_reject);
    OM_RUN(test_calib_spd_solve_known_answer);
    OM_RUN(test_calib_sym_eig_and_sqrt_known_answer);
    OM_RUN(test_calib_inplace_solvers_equal_copying_ones_exactly);
    OM_TEST_END("test_calib");
}
