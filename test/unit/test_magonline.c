/* test_magonline.c - om_magonline: recursive hard/soft-iron calibration from normal use,
 * quality measure and disturbance safeguards. */
#include <float.h>

#include "openmotion/om_magonline.h"
#include "openmotion/om_math.h"
#include "om_test.h"

static unsigned long long s_lcg = 3;
static double nrand(void) { return om_test_gauss(&s_lcg); }

/* true symmetric soft iron (inverse applied to the field) and hard iron 80 uT > 50 uT field */
static const double KI[3][3] = { { 0.92, 0.04, -0.02 }, { 0.04, 1.08, 0.03 }, { -0.02, 0.03, 0.97 } };
static const double B[3] = { 50.0, -55.0, 30.0 };
#define F 50.0
#define SIGMA 0.3

/* field direction at step k: a slow spiral over the whole sphere (period 4000 steps) */
static void dir_at(long k, double u[3])
{
    double z = cos(3.141592653589793 * (double)(k % 4000) / 4000.0), r = sqrt(1 - z * z), ph = 0.013 * (double)k;
    u[0] = r * cos(ph);
    u[1] = r * sin(ph);
    u[2] = z;
}

static om_vec3 raw_of(const double u[3], double extra)
{
    double h[3];
    int j;
    for (j = 0; j < 3; j++) h[j] = F * (KI[j][0] * u[0] + KI[j][1] * u[1] + KI[j][2] * u[2]) + B[j] + SIGMA * nrand() + extra;
    return om_v3((om_real)h[0], (om_real)h[1], (om_real)h[2]);
}

/* largest angle between the corrected field and the true direction over a sphere sweep */
static double max_dir_err_deg(const om_magonline *m)
{
    om_calib_sensor c;
    double worst = 0;
    long k;
    if (om_magonline_get(m, &c) != OM_OK) return 180;
    for (k = 0; k < 4000; k += 7) {
        double u[3], h[3], y[3], d, n;
        int j;
        dir_at(k, u);
        for (j = 0; j < 3; j++) h[j] = F * (KI[j][0] * u[0] + KI[j][1] * u[1] + KI[j][2] * u[2]) + B[j];
        for (j = 0; j < 3; j++)
            y[j] = (double)c.K[j][0] * (h[0] - (double)c.b[0]) + (double)c.K[j][1] * (h[1] - (double)c.b[1]) +
                   (double)c.K[j][2] * (h[2] - (double)c.b[2]);
        n = sqrt(y[0] * y[0] + y[1] * y[1] + y[2] * y[2]);
        d = (y[0] * u[0] + y[1] * u[1] + y[2] * u[2]) / n;
        d = acos(d > 1 ? 1 : d) * 57.29577951308232;
        if (d > worst) worst = d;
    }
    return worst;
}

static void upd(om_magonline *m, om_vec3 v)
{
    om_status st = om_magonline_update(m, v); /* OK, PARTIAL (gated) and INPUT are all fine here */
    OM_CHECK(st == OM_OK || st == OM_PARTIAL || st == OM_E_INPUT);
}

static void feed(om_magonline *m, long k0, long k1)
{
    long k;
    for (k = k0; k < k1; k++) {
        double u[3];
        dir_at(k, u);
        upd(m, raw_of(u, 0));
    }
}

static void test_magonline_learns_hard_and_soft_iron_from_motion(void)
{
    om_magonline m;
    om_magonline_quality q;
    double before, after;
    OM_CHECK(om_magonline_init(&m, NULL) == OM_OK);
    feed(&m, 0, 600);
    om_magonline_get_quality(&m, &q);
    before = max_dir_err_deg(&m);
    feed(&m, 600, 8000);
    om_magonline_get_quality(&m, &q);
    after = max_dir_err_deg(&m);
    OM_CHECK(q.committed == 2);
    OM_CHECK(q.coverage > OM_R(0.9));
    OM_CHECK(q.faces == 6);
    /* uncalibrated, the hard iron alone turns the field by tens of degrees; calibrated, the
     * bucket means carry noise SIGMA/sqrt(32) ~ 0.05 uT and a ~1 % radial shrink: < 1 deg */
    OM_CHECK_LE(after, 1.0);
    OM_CHECK(before > after);
    /* relative residual: noise / F plus the bucket-averaging shrink, < 2 % */
    OM_CHECK_LE(q.residual_rel, 0.02);
    OM_CHECK_NEAR(q.field, F * 1.0, F * 0.1);
}

static void test_magonline_transient_disturbance_is_gated_and_does_not_corrupt(void)
{
    om_magonline m;
    om_magonline_quality q0, q1;
    om_calib_sensor c0, c1;
    long k;
    OM_CHECK(om_magonline_init(&m, NULL) == OM_OK);
    feed(&m, 0, 8000);
    OM_CHECK(om_magonline_get(&m, &c0) == OM_OK);
    om_magonline_get_quality(&m, &q0);
    /* a magnet nearby for 5 s at 100 Hz: +30 uT on every axis */
    for (k = 8000; k < 8500; k++) {
        double u[3];
        dir_at(k, u);
        upd(&m, raw_of(u, 30.0));
    }
    om_magonline_get_quality(&m, &q1);
    OM_CHECK(q1.gated >= 450u);
    feed(&m, 8500, 9500);
    OM_CHECK(om_magonline_get(&m, &c1) == OM_OK);
    /* the committed hard iron moved by less than the noise-limited fit precision */
    OM_CHECK_NEAR(c1.b[0], c0.b[0], 0.5);
    OM_CHECK_NEAR(c1.b[1], c0.b[1], 0.5);
    OM_CHECK_LE(max_dir_err_deg(&m), 1.0);
}

static void test_magonline_withholds_mag_until_calibrated(void)
{
    om_magonline m;
    om_imu_sample s = { 0, OM_HAS_GYRO | OM_HAS_ACC | OM_HAS_MAG, { OM_R(0.0), OM_R(0.0), OM_R(0.0) },
                        { OM_R(0.0), OM_R(0.0), OM_R(9.8) }, { OM_R(10.0), OM_R(20.0), OM_R(30.0) } };
    om_calib_sensor c;
    OM_CHECK(om_magonline_init(&m, NULL) == OM_OK);
    OM_CHECK(om_magonline_apply(&m, &s) == OM_E_NODATA);
    OM_CHECK((s.has & OM_HAS_MAG) == 0);
    OM_CHECK((s.has & OM_HAS_GYRO) != 0);
    OM_CHECK(om_magonline_get(&m, &c) == OM_E_NODATA);
    OM_CHECK(c.K[0][0] == OM_R(1.0));
}

static void test_magonline_rejects_nan_and_bad_config(void)
{
    om_magonline m;
    om_magonline_config c = OM_MAGONLINE_CONFIG_DEFAULT;
    om_magonline_quality q;
    OM_CHECK(om_magonline_init(&m, NULL) == OM_OK);
    OM_CHECK(om_magonline_update(&m, om_v3((om_real)NAN, OM_R(1.0), OM_R(1.0))) == OM_E_INPUT);
    OM_CHECK(om_magonline_update(&m, om_v3(OM_R(0.0), OM_R(0.0), OM_R(0.0))) == OM_E_INPUT);
    om_magonline_get_quality(&m, &q);
    OM_CHECK(q.rejected == 2 && q.accepted == 0);
    c.min_coverage_soft = OM_R(0.1); /* below the hard threshold */
    OM_CHECK(om_magonline_init(&m, &c) == OM_E_ARG);
    c = (om_magonline_config)OM_MAGONLINE_CONFIG_DEFAULT;
    c.fit_every = 0;
    OM_CHECK(om_magonline_init(&m, &c) == OM_E_ARG);
}

/* found by fuzz_filters: FLT_MAX then -FLT_MAX (finite, so not caught as NaN) pushed the
 * running centre to infinity and then NaN, after which nothing was ever learned again. Absurd
 * readings are refused like NaN, and learning from motion afterwards is as good as without */
static void test_magonline_absurd_readings_are_refused_and_learning_continues(void)
{
    static om_magonline m;
    om_magonline_quality q;
    OM_CHECK(om_magonline_init(&m, NULL) == OM_OK);
    feed(&m, 0, 50);
    OM_CHECK(om_magonline_update(&m, om_v3((om_real)FLT_MAX, OM_R(1.0), OM_R(1.0))) == OM_E_INPUT);
    OM_CHECK(om_magonline_update(&m, om_v3(-(om_real)FLT_MAX, OM_R(1.0), OM_R(1.0))) == OM_E_INPUT);
    OM_CHECK(om_magonline_update(&m, om_v3(OM_R(2e6), OM_R(0.0), OM_R(0.0))) == OM_E_INPUT);
    om_magonline_get_quality(&m, &q);
    OM_CHECK(q.rejected == 3);
    feed(&m, 50, 8000);
    /* the same bound as the clean run of test_magonline_learns_hard_and_soft_iron_from_motion */
    OM_CHECK_LE(max_dir_err_deg(&m), 1.0);
}

static void test_magonline_one_sided_motion_gives_hard_iron_only(void)
{
    /* only the upper half of the sphere (a device that is never turned upside down):
     * coverage below the soft-iron threshold or fewer than 6 faces -> hard iron only */
    om_magonline m;
    om_magonline_quality q;
    long k;
    OM_CHECK(om_magonline_init(&m, NULL) == OM_OK);
    for (k = 0; k < 6000; k++) {
        double u[3];
        dir_at(k % 2000, u); /* z from 1 down to 0: the upper hemisphere */
        upd(&m, raw_of(u, 0));
    }
    om_magonline_get_quality(&m, &q);
    OM_CHECK(q.faces < 6);
    OM_CHECK(q.committed == 1);
}

int main(void)
{
    OM_RUN(test_magonline_learns_hard_and_soft_iron_from_motion);
    OM_RUN(test_magonline_transient_disturbance_is_gated_and_does_not_corrupt);
    OM_RUN(test_magonline_withholds_mag_until_calibrated);
    OM_RUN(test_magonline_rejects_nan_and_bad_config);
    OM_RUN(test_magonline_one_sided_motion_gives_hard_iron_only);
    OM_RUN(test_magonline_absurd_readings_are_refused_and_learning_continues);
    OM_TEST_END("test_magonline");
}
