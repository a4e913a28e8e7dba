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
    OM_TEST_END("test_calib");
}
