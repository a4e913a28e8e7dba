// test_mekf_broad.cpp - MEKF regression bounds on the shared BROAD trials (skipped when the
// data is absent): default parameters, behind the CLI's default magnetometer-latency stage
// (om_maglag, what `openmotion fuse` runs), 9D total RMSE mean, no trial worse than VQF's by
// more than 1 deg (PEERS.md), 6D inclination mean. Bounds sit just above the measured values
// (2026-12-14: 9D mean 2.00 deg, 6D inclination mean 0.79 deg) so a regression fails. A
// second test pins what the stage buys on the fast combined-motion trial.
// Under OM_TEST_QUICK (double and sanitizer variants) only the first three trials run,
// with the per-trial bounds.
#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <dirent.h>
#include <map>
#include <string>
#include <vector>

#include "common/log.hpp"
#include "common/score.hpp"
#include "filters/filter.hpp"
#include "om_test.h"

static const std::map<std::string, double> VQF_9D = {
    {"01_undisturbed_slow_rotation_A", 1.99},          {"06_undisturbed_fast_rotation_A", 4.03},
    {"08_undisturbed_fast_rotation_with_breaks_A", 3.34}, {"10_undisturbed_slow_translation_A", 1.80},
    {"15_undisturbed_fast_translation_A", 2.31},       {"21_undisturbed_fast_combined", 4.08},
    {"24_disturbed_tapping_A", 1.55},                  {"26_disturbed_phone_vibration_A", 1.75},
    {"28_disturbed_stationary_magnet_A", 4.04},        {"32_disturbed_attached_magnet_1cm", 7.67}};

static void test_mekf_broad_regression_bounds()
{
    const char *sh = std::getenv("OM_SHARED");
    std::string dir = std::string(sh ? sh : "/work/shared") + "/data/broad";
    std::vector<std::string> names;
    if (DIR *d = opendir(dir.c_str())) {
        while (struct dirent *e = readdir(d)) {
            std::string n = e->d_name;
            if (n.size() > 4 && n.substr(n.size() - 4) == ".csv") names.push_back(n.substr(0, n.size() - 4));
        }
        closedir(d);
    }
    if (names.empty()) OM_SKIP("no BROAD data in $OM_SHARED/data/broad");
    std::sort(names.begin(), names.end());
    bool quick = std::getenv("OM_TEST_QUICK") != nullptr;
    if (quick) names.resize(std::min<size_t>(3, names.size()));
    double sum9 = 0, sum6 = 0;
    for (const auto &n : names) {
        om::Log log;
        std::string err;
        if (!om::read_log(dir + "/" + n + ".csv", log, err)) {
            std::printf("  %s: %s\n", n.c_str(), err.c_str());
            OM_CHECK(false);
            continue;
        }
        double r[2];
        for (int mag = 1; mag >= 0; mag--) {
            om::FilterOptions o;
            o.frame = OM_FRAME_ENU;
            o.use_mag = mag != 0;
            auto f = om::make_pipeline("mekf", o, "auto", err);
            OM_CHECK(f != nullptr);
            if (!f) return;
            std::vector<om_quat> out;
            om::run_filter(*f, log.samples, out);
            om::Scores s = om::score(log, out, OM_FRAME_ENU, OM_FRAME_ENU);
            r[mag] = mag ? s.total_deg : s.inclination_deg;
        }
        std::printf("  %-44s 9D total %.2f  6D incl %.2f\n", n.c_str(), r[1], r[0]);
        auto it = VQF_9D.find(n);
        if (it != VQF_9D.end()) OM_CHECK_LE(r[1], it->second + 1.0);
        sum9 += r[1];
        sum6 += r[0];
    }
    double k = double(names.size());
    std::printf("  mean over %zu trials: 9D total %.3f, 6D inclination %.3f\n", names.size(), sum9 / k, sum6 / k);
    if (!quick && names.size() == 10) {
        OM_CHECK_LE(sum9 / k, 2.15);
        OM_CHECK_LE(sum6 / k, 0.95);
    }
}

/* Trial 21 (fast combined motion, ~400 deg/s): the magnetometer lags the gyro by ~8 ms, so each
 * heading reading is off by w tau while the device turns. Measured 2026-12-13: 5.07 deg without
 * the stage, 2.31 deg with it (on line estimate 8.1 ms), 2.2-2.6 deg with a fixed 7-10 ms. */
static void test_mekf_broad_latency_stage_fixes_fast_combined_trial()
{
    const char *sh = std::getenv("OM_SHARED");
    std::string path = std::string(sh ? sh : "/work/shared") + "/data/broad/21_undisturbed_fast_combined.csv";
    om::Log log;
    std::string err;
    if (!om::read_log(path, log, err)) OM_SKIP("no BROAD trial 21 in $OM_SHARED/data/broad");
    double r[2];
    const char *mode[2] = {"off", "auto"};
    for (int i = 0; i < 2; i++) {
        om::FilterOptions o;
        o.frame = OM_FRAME_ENU;
        auto f = om::make_pipeline("mekf", o, mode[i], err);
        OM_CHECK(f != nullptr);
        if (!f) return;
        std::vector<om_quat> out;
        om::run_filter(*f, log.samples, out);
        r[i] = om::score(log, out, OM_FRAME_ENU, OM_FRAME_ENU).total_deg;
    }
    std::printf("  trial 21: 9D total %.2f deg without the latency stage, %.2f deg with it\n", r[0], r[1]);
    OM_CHECK_LE(r[1], 3.0);
    OM_CHECK_LE(r[1], r[0] - 1.5);
}

int main()
{
    OM_RUN(test_mekf_broad_regression_bounds);
    OM_RUN(test_mekf_broad_latency_stage_fixes_fast_combined_trial);
    OM_TEST_END("test_mekf_broad");
}
