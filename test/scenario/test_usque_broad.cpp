// test_usque_broad.cpp - regression bounds for USQUE (default parameters) on the ten shared
// BROAD trials: 9D total RMSE and 6D inclination RMSE (BROAD metrics, moving rows), per trial
// and as the mean. Skipped when $OM_SHARED/data/broad is absent.
//
// Measured with the defaults (float, 2026-12-13, tools/broad.sh usque [--no-mag]): 9D mean
// total 2.28 deg, 6D mean inclination 0.87 deg (per trial in MEASURED below; MEKF on the same
// build: 2.28 / 0.87; to three decimals USQUE 2.280 / 0.868, MEKF 2.279 / 0.869). Bounds: mean <= measured + 0.15 deg (real regressions seen while tuning
// moved the mean by >= 0.1 deg); per trial <= 1.25 x measured + 0.3 deg (one trial may move with
// a harmless change, not by a lot). The double build rounds differently but runs the same
// algorithm: same bounds. Under OM_TEST_QUICK only the first three trials run (per-trial bounds).
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <memory>
#include <string>
#include <vector>

#include "common/broad.hpp"
#include "om_test.h"

namespace {

struct Measured {
    const char *prefix;
    double total_9d, incl_6d;
};
const Measured MEASURED[] = {
    {"01_", 1.39, 0.81}, {"06_", 3.62, 0.80}, {"08_", 3.01, 1.74}, {"10_", 0.92, 0.21}, {"15_", 2.15, 0.47},
    {"21_", 4.61, 1.69}, {"24_", 1.25, 0.60}, {"26_", 1.82, 0.56}, {"28_", 2.23, 1.24}, {"32_", 1.78, 0.55},
};
const double MEAN_TOTAL_9D = 2.28, MEAN_INCL_6D = 0.87;

om::Scores run(const om::Log &log, bool use_mag)
{
    om::FilterOptions o;
    o.use_mag = use_mag;
    std::string err;
    return om::run_and_score("usque", log, o, err);  // frame ENU, like the reference
}

void test_usque_broad_accuracy_within_regression_bounds()
{
    std::vector<std::string> files = om::broad_files();
    if (files.empty()) OM_SKIP("no shared BROAD data ($OM_SHARED/data/broad)");
    OM_CHECK(om::find_filter("usque") != nullptr);
    if (!om::find_filter("usque")) return;
    const char *q = std::getenv("OM_TEST_QUICK");
    bool quick = q && q[0] == '1';
    size_t n = quick ? std::min<size_t>(3, files.size()) : files.size();
    double sum9 = 0, sum6 = 0;
    size_t matched = 0;
    for (size_t k = 0; k < n; k++) {
        om::Log log;
        std::string err;
        OM_CHECK(om::read_log(files[k], log, err));
        om::Scores s9 = run(log, true), s6 = run(log, false);
        std::string name = files[k].substr(files[k].find_last_of('/') + 1);
        std::printf("  %-44s 9D total %5.2f  6D incl %5.2f deg\n", name.c_str(), s9.total_deg, s6.inclination_deg);
        sum9 += s9.total_deg;
        sum6 += s6.inclination_deg;
        for (const auto &m : MEASURED) {
            if (name.rfind(m.prefix, 0) == 0) {
                OM_CHECK_LE(s9.total_deg, 1.25 * m.total_9d + 0.3);
                OM_CHECK_LE(s6.inclination_deg, 1.25 * m.incl_6d + 0.3);
                matched++;
            }
        }
    }
    OM_CHECK(matched == n);  // the shared set is the ten known trials
    if (!quick && n == 10) {
        std::printf("  mean: 9D total %.2f deg (bound %.2f), 6D inclination %.2f deg (bound %.2f)\n", sum9 / 10.0,
                    MEAN_TOTAL_9D + 0.15, sum6 / 10.0, MEAN_INCL_6D + 0.15);
        OM_CHECK_LE(sum9 / 10.0, MEAN_TOTAL_9D + 0.15);
        OM_CHECK_LE(sum6 / 10.0, MEAN_INCL_6D + 0.15);
        OM_CHECK_LE(sum9 / 10.0, 3.0);  // the 9D goal (MEKF's, which USQUE must match)
    }
}

}  // namespace

int main()
{
    OM_RUN(test_usque_broad_accuracy_within_regression_bounds);
    OM_TEST_END("test_usque_broad");
}
