// test_request_broad.cpp - REQUEST with its defaults on the ten shared BROAD trials: 9D total
// RMSE and 6D inclination (BROAD metrics), and what the optional rest-based gyro bias buys.
// Skipped when $OM_SHARED/data/broad is absent.
//
// Measured (float, 2026-12-14, with the rest test on the reading's deviation from the gravity
// low-pass; 9D behind the CLI's default magnetometer-latency stage, om_maglag): 9D mean total
// 2.22 deg (2.37 without the stage; bias estimate off: 3.95 deg), 6D mean inclination 0.83 deg;
// per trial in MEASURED. Before, with the rest test ||a| - g| < 0.25: 9D 2.00 deg (trial 01 1.30,
// 06 1.66). That test declared almost no rest at the full rate on trials 01 and 06, whose
// accelerometer reads ~0.1 m/s^2 above g at rest: their z bias (8.9 mrad/s) was learned to about
// half, and the heading offset that left happened to cancel the one their fast motion brings
// (a quarter-rate accelerometer, which passed the test more often, scored 3.62 on 06 then). Bounds: mean <= measured + 0.15 deg (tuning
// changes that mattered moved the mean by >= 0.1 deg); per trial <= 1.25 x measured + 0.3 deg.
// Under OM_TEST_QUICK (double, sanitizers) three trials run, per-trial bounds only.
#include <cstdio>
#include <cstdlib>
#include <cstring>

#include "common/broad.hpp"
#include "om_test.h"

namespace {

struct Measured {
    const char *prefix;
    double total_9d, incl_6d;
};
const Measured MEASURED[] = {
    {"01_", 1.59, 0.51}, {"06_", 3.69, 0.79}, {"08_", 3.22, 1.37}, {"10_", 1.46, 0.41}, {"15_", 2.45, 0.50},
    {"21_", 2.73, 1.58}, {"24_", 1.29, 0.65}, {"26_", 1.46, 0.59}, {"28_", 2.10, 1.13}, {"32_", 2.17, 0.75},
};
const double MEAN_TOTAL_9D = 2.22, MEAN_INCL_6D = 0.83, MEAN_TOTAL_NOBIAS = 3.95;

const Measured *measured_for(const std::string &path)
{
    std::string base = path.substr(path.rfind('/') + 1);
    for (const auto &m : MEASURED)
        if (base.compare(0, std::strlen(m.prefix), m.prefix) == 0) return &m;
    return nullptr;
}

void test_request_broad_accuracy_and_bias_benefit()
{
    std::vector<std::string> files = om::broad_files();
    if (files.empty()) OM_SKIP("no shared BROAD data ($OM_SHARED/data/broad)");
    bool quick = std::getenv("OM_TEST_QUICK") != nullptr;
    if (quick) files.resize(3);
    double s9 = 0, s6 = 0, snb = 0;
    for (const auto &path : files) {
        om::Log log;
        std::string err;
        OM_CHECK(om::read_log(path, log, err));
        const Measured *m = measured_for(path);
        OM_CHECK(m != nullptr);
        if (!m) continue;
        om::FilterOptions o;
        om::Scores a = om::run_and_score("request", log, o, err);
        o.use_mag = false;
        om::Scores b = om::run_and_score("request", log, o, err);
        std::printf("  %-44s 9D total %5.2f  6D incl %5.2f\n", path.substr(path.rfind('/') + 1).c_str(), a.total_deg,
                    b.inclination_deg);
        OM_CHECK_LE(a.total_deg, 1.25 * m->total_9d + 0.3);
        OM_CHECK_LE(b.inclination_deg, 1.25 * m->incl_6d + 0.3);
        s9 += a.total_deg;
        s6 += b.inclination_deg;
        if (!quick) {
            om::FilterOptions nb;
            nb.params.emplace_back("estimate_bias", "0");
            snb += om::run_and_score("request", log, nb, err).total_deg;
        }
    }
    if (!quick) {
        double n = static_cast<double>(files.size());
        std::printf("  mean: 9D total %.2f (without bias estimate %.2f), 6D incl %.2f\n", s9 / n, snb / n, s6 / n);
        OM_CHECK_LE(s9 / n, MEAN_TOTAL_9D + 0.15);
        OM_CHECK_LE(s6 / n, MEAN_INCL_6D + 0.15);
        /* the optional bias estimate must keep paying for itself */
        OM_CHECK_LE(s9 / n + 1.0, snb / n);
        OM_CHECK_LE(MEAN_TOTAL_NOBIAS - 0.5, snb / n);
    }
}

}  // namespace

int main()
{
    OM_RUN(test_request_broad_accuracy_and_bias_benefit);
    OM_TEST_END("test_request_broad");
}
