/* test_gyrocal.c - om_gyrocal: scale factors and misalignments from opposite turns
 * (Zhang et al. 2009), bias from the rests. */
#include <float.h>

#include "openmotion/om_gyrocal.h"
#include "openmotion/om_math.h"
#include "om_test.h"

#define TWO_PI 6.283185307179586
/* true correction: scales +-3 %, misalignments ~10 mrad (full 3x3, not symmetric) */
static double KT[3][3] = { { 1.03, 0.010, -0.008 }, { -0.012, 0.97, 0.006 }, { 0.009, -0.011, 1.02 } };
static const double BT[3] = { 0.02, -0.035, 0.011 };
static const double EARTH = 7.292e-5; /* rad/s, along-axis earth-rate component in these tests */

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

/* integral of raw = K^-1 (s theta e + earth e T) + b T over a turn of duration T */
static om_gyrocal_turn turn(int axis, int sign, double T)
{
    double Ki[3][3], w[3] = { 0, 0, 0 }, v[3];
    om_gyrocal_turn t;
    int j;
    inv3(KT, Ki);
    w[axis] = sign * TWO_PI + EARTH * T;
    for (j = 0; j < 3; j++) v[j] = Ki[j][0] * w[0] + Ki[j][1] * w[1] + Ki[j][2] * w[2] + BT[j] * T;
    t.integral_rad = om_v3((om_real)v[0], (om_real)v[1], (om_real)v[2]);
    t.duration_s = (om_real)T;
    t.axis = axis;
    t.sign = sign;
    return t;
}

static om_vec3 bias(void) { return om_v3((om_real)BT[0], (om_real)BT[1], (om_real)BT[2]); }

/* exact data: float rounding of 2 pi-sized integrals and a 3x3 inverse, ~1e-6 relative */
#define TOL (OM_REAL_IS_DOUBLE ? 1e-10 : 5e-6)

static void test_gyrocal_recovers_scale_and_misalignment_from_six_turns(void)
{
    om_gyrocal_turn t[6];
    om_gyrocal_result r;
    int i, j;
    /* any order, any speed: durations differ */
    t[0] = turn(2, -1, 4.0); t[1] = turn(0, 1, 3.0); t[2] = turn(1, -1, 5.5);
    t[3] = turn(0, -1, 3.0); t[4] = turn(2, 1, 4.0); t[5] = turn(1, 1, 5.5);
    OM_CHECK(om_gyrocal_solve(t, 6, bias(), OM_R(6.283185307179586), &r) == OM_OK);
    for (i = 0; i < 3; i++) {
        OM_CHECK_NEAR(r.cal.b[i], BT[i], 1e-7);
        for (j = 0; j < 3; j++) OM_CHECK_NEAR(r.cal.K[i][j], KT[i][j], TOL);
        OM_CHECK(r.pairs[i] == 1);
    }
    /* the residual holds the earth-rate part the pairs cancelled (EARTH * T per turn) */
    OM_CHECK_LE(r.residual_rad, EARTH * 5.5 * 1.2 + TOL * 10);
}

static void test_gyrocal_several_pairs_per_axis_are_averaged(void)
{
    om_gyrocal_turn t[12];
    om_gyrocal_result r;
    int k;
    for (k = 0; k < 6; k++) {
        t[k] = turn(k / 2, (k & 1) ? -1 : 1, 4.0);
        t[k + 6] = turn(k / 2, (k & 1) ? -1 : 1, 2.0);
    }
    OM_CHECK(om_gyrocal_solve(t, 12, bias(), OM_R(6.283185307179586), &r) == OM_OK);
    OM_CHECK(r.pairs[0] == 2 && r.pairs[1] == 2 && r.pairs[2] == 2);
    OM_CHECK_NEAR(r.cal.K[1][1], KT[1][1], TOL);
    OM_CHECK_NEAR(r.cal.K[0][2], KT[0][2], TOL);
}

static void test_gyrocal_missing_turn_is_named(void)
{
    om_gyrocal_turn t[5];
    om_gyrocal_result r;
    t[0] = turn(0, 1, 3); t[1] = turn(0, -1, 3); t[2] = turn(1, 1, 3); t[3] = turn(2, 1, 3); t[4] = turn(2, -1, 3);
    OM_CHECK(om_gyrocal_solve(t, 5, bias(), OM_R(6.283185307179586), &r) == OM_E_NODATA);
    OM_CHECK(r.missing == 0x8u); /* -y */
}

static void test_gyrocal_mislabelled_turns_are_refused(void)
{
    om_gyrocal_turn t[6];
    om_gyrocal_result r;
    int k;
    for (k = 0; k < 6; k++) t[k] = turn(k / 2, (k & 1) ? -1 : 1, 4.0);
    t[2].axis = 2; /* a +y turn labelled +z */
    t[4].axis = 1;
    OM_CHECK(om_gyrocal_solve(t, 6, bias(), OM_R(6.283185307179586), &r) == OM_E_DEGENERATE);
}

static void test_gyrocal_rejects_bad_arguments_and_skips_nan_turns(void)
{
    om_gyrocal_turn t[7];
    om_gyrocal_result r;
    int k;
    for (k = 0; k < 6; k++) t[k] = turn(k / 2, (k & 1) ? -1 : 1, 4.0);
    t[6] = turn(0, 1, 4.0);
    t[6].integral_rad.x = (om_real)NAN;
    OM_CHECK(om_gyrocal_solve(t, 7, bias(), OM_R(6.283185307179586), &r) == OM_OK);
    OM_CHECK(r.pairs[0] == 1);
    OM_CHECK(om_gyrocal_solve(t, 6, bias(), OM_R(0.0), &r) == OM_E_ARG);
    OM_CHECK(om_gyrocal_solve(NULL, 6, bias(), OM_R(1.0), &r) == OM_E_ARG);
    /* no turn at all (an empty list): every direction missing, not an argument error */
    OM_CHECK(om_gyrocal_solve(NULL, 0, bias(), OM_R(1.0), &r) == OM_E_NODATA && r.missing == 0x3fu);
}

/* found by fuzz_calib: two +y "turns" of FLT_MAX and -FLT_MAX are finite, so they were used,
 * and cancelled in the +y sum with the real turn's 6.3 rad lost against FLT_MAX: a wrong K
 * returned as OK with an infinite residual. Integrals outside a factor 4 of the angle are now
 * skipped like NaN ones, and the fit is the clean one */
static void test_gyrocal_absurd_turn_integrals_are_skipped(void)
{
    om_gyrocal_turn t[9];
    om_gyrocal_result r;
    int k, i, j;
    for (k = 0; k < 6; k++) t[k] = turn(k / 2, (k & 1) ? -1 : 1, 4.0);
    t[6] = turn(1, 1, 4.0);
    t[6].integral_rad = om_v3((om_real)FLT_MAX, (om_real)FLT_MAX, -(om_real)FLT_MAX);
    t[7] = turn(1, 1, 4.0);
    t[7].integral_rad = om_v3(-(om_real)FLT_MAX, -(om_real)FLT_MAX, (om_real)FLT_MAX);
    t[8] = turn(0, -1, 4.0);
    t[8].integral_rad = om_v3_scale(t[8].integral_rad, OM_R(0.1)); /* a turn cut short: 36 deg */
    /* the +y turn first: its 2 pi is what FLT_MAX absorbed */
    { om_gyrocal_turn x = t[2]; t[2] = t[6]; t[6] = x; }
    OM_CHECK(om_gyrocal_solve(t, 9, bias(), OM_R(6.283185307179586), &r) == OM_OK);
    OM_CHECK(r.pairs[0] == 1 && r.pairs[1] == 1 && r.pairs[2] == 1);
    for (i = 0; i < 3; i++)
        for (j = 0; j < 3; j++) OM_CHECK_NEAR(r.cal.K[i][j], KT[i][j], TOL);
    OM_CHECK(om_isfinite(r.residual_rad));
}

static void test_gyrocal_integrator_keeps_precision_over_long_turns(void)
{
    /* 2e5 steps of 1.5 rad/s x 5 ms = 1500 rad; plain float summation would lose ~1e-3 rad */
    om_gyrocal_integrator it;
    om_real T;
    om_vec3 v;
    long k;
    om_gyrocal_integrator_reset(&it);
    for (k = 0; k < 200000; k++) OM_CHECK(om_gyrocal_integrator_add(&it, om_v3(OM_R(1.5), OM_R(0.0), OM_R(-0.1)), OM_R(0.005)) == OM_OK);
    v = om_gyrocal_integrator_get(&it, &T);
    OM_CHECK_NEAR(v.x, 1500.0, OM_REAL_IS_DOUBLE ? 1e-9 : 2e-4 * 1500.0 / 1000.0 + 1e-3);
    OM_CHECK(om_gyrocal_integrator_add(&it, om_v3((om_real)NAN, OM_R(0.0), OM_R(0.0)), OM_R(0.005)) == OM_E_INPUT);
    OM_CHECK(om_gyrocal_integrator_add(&it, om_v3(OM_R(0.0), OM_R(0.0), OM_R(0.0)), OM_R(0.0)) == OM_E_INPUT);
}

int main(void)
{
    OM_RUN(test_gyrocal_recovers_scale_and_misalignment_from_six_turns);
    OM_RUN(test_gyrocal_several_pairs_per_axis_are_averaged);
    OM_RUN(test_gyrocal_missing_turn_is_named);
    OM_RUN(test_gyrocal_mislabelled_turns_are_refused);
    OM_RUN(test_gyrocal_rejects_bad_arguments_and_skips_nan_turns);
    OM_RUN(test_gyrocal_absurd_turn_integrals_are_skipped);
    OM_RUN(test_gyrocal_integrator_keeps_precision_over_long_turns);
    OM_TEST_END("test_gyrocal");
}
