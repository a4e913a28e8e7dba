// test_cgo_q_broad.cpp - the fixed-point CGO ("cgo-q", fed int16 counts) against the float
// CGO ("cgo", fed the log's floats) on the ten shared BROAD trials, 9D, default parameters.
//
// Contract (issue 7): attitude within 0.1 deg of the float CGO on average, and never more
// than 0.5 deg apart at any sample after convergence. "After convergence" = after the first
// 10 s of a trial: both start from the same first-sample TRIAD attitude with boosted gains;
// 1/k_P = 2.5 s is the tilt/heading time constant, so 10 s is four time constants, after
// which the initial transient (which the two filters run slightly differently, because the
// boosted phase ends on a gate decision that quantisation can move by a sample) is < 2 %.
//
// Input: the adapter's default path (counts=0) rounds the log's floats to the Q24/Q16
// sample, 6e-8 rad/s and 1.5e-5 m/s^2 / uT: far below the data's own resolution, so both
// filters see the same information (the int16-count path is compared on simulated counts,
// which both filters then see identically, in test_cgo_q_sim.cpp).
//
// Twin drift: if om_cgo.c changes and om_cgo_q31.c does not follow, the difference grows
// far beyond what the arithmetic explains. Arithmetic alone: Q30 attitude (1e-9), Q31 bias,
// products rounded once; the float CGO itself carries float32 rounding (6e-8 relative per
// op). Measured: 0.0006 deg mean over the ten trials, 0.004 deg worst sample. The test
// asserts the contract (0.1 / 0.5 deg per trial) and, to catch drift, a mean over all
// trials <= 0.01 deg (15x the measured value: room for float32 noise on other compilers,
// none for an algorithmic change, which moves the mean by >= 0.05 deg).
#include <cmath>
#include <cstdio>
#include <algorithm>
#include <cstdlib>
#include <memory>
#include <string>
#include <vector>

#include "common/broad.hpp"
#include "common/log.hpp"
#include "filters/filter.hpp"

extern "C" {
#include "om_test.h"
}

static double angle_deg(om_quat a, om_quat b)
{
    return static_cast<double>(om_quat_angle(a, b)) * 180.0 / 3.14159265358979323846;
}

static double g_sum_mean = 0.0;
static int g_trials = 0;

static void test_cgo_q_tracks_float_cgo_on_broad(void)
{
    std::vector<std::string> files = om::broad_files();
    if (files.empty()) OM_SKIP("no shared BROAD data ($OM_SHARED/data/broad)");
    const om::FilterInfo *fc = om::find_filter("cgo"), *fq = om::find_filter("cgo-q");
    OM_CHECK(fc != nullptr && fq != nullptr);
    if (!fc || !fq) return;
    const char *quick = std::getenv("OM_TEST_QUICK");
    size_t n_files = (quick && quick[0] == '1') ? 3 : files.size();
    for (size_t k = 0; k < n_files; k++) {
        om::Log log;
        std::string err;
        OM_CHECK(om::read_log(files[k], log, err));
        if (log.size() == 0) continue;
        om::FilterOptions o;
        std::unique_ptr<om::Filter> a = fc->make(o, err), b = fq->make(o, err);
        OM_CHECK(a && b);
        if (!a || !b) return;
        double sum = 0, mx = 0, t_mx = 0;
        long n = 0;
        for (size_t i = 0; i < log.size(); i++) {
            (void)a->update(log.samples[i]);
            (void)b->update(log.samples[i]);
            if (log.t[i] - log.t[0] < 10.0) continue;
            double d = angle_deg(a->quat(), b->quat());
            sum += d;
            n++;
            if (d > mx) { mx = d; t_mx = log.t[i]; }
        }
        double mean = n ? sum / static_cast<double>(n) : 0.0;
        std::string name = files[k].substr(files[k].find_last_of('/') + 1);
        std::printf("  %-44s mean %.4f deg  max %.4f deg (t = %.1f s)\n", name.c_str(), mean, mx, t_mx);
        OM_CHECK_LE(mean, 0.1);
        OM_CHECK_LE(mx, 0.5);
        g_sum_mean += mean;
        g_trials++;
    }
    if (g_trials) {
        double m = g_sum_mean / g_trials;
        std::printf("  all trials: mean %.4f deg\n", m);
        OM_CHECK_LE(m, 0.01);
    }
}

int main()
{
    OM_RUN(test_cgo_q_tracks_float_cgo_on_broad);
    OM_TEST_END("test_cgo_q_broad");
}
