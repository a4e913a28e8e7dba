// broad_bounds.hpp - the regression check shared by the per-filter BROAD tests: a filter
// with its default parameters on the ten shared trials, 9D total RMSE and 6D inclination
// RMSE per trial and as the mean, against the figures measured when it was tuned.
//
// Bounds: per trial <= 1.25 x measured + 0.3 deg (one trial may move with a harmless change,
// not by a lot); mean <= measured + 0.15 deg (real regressions seen while tuning moved the
// mean by >= 0.1 deg); the mean also against the goal. The double build rounds
// differently but runs the same algorithm: same bounds. Under OM_TEST_QUICK (double,
// sanitizers) only the first three trials run (per-trial bounds). Skipped when
// $OM_SHARED/data/broad is absent.
#pragma once
#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <string>
#include <vector>

#include "common/broad.hpp"
#include "om_test.h"

namespace om_test_broad {

struct Measured {
    const char *prefix;  // trial file name prefix, e.g. "01_"
    double total_9d, incl_6d;
};

template <size_t N>
void check_bounds(const char *filter, const Measured (&measured)[N], double mean_9d, double mean_6d, double goal_9d)
{
    std::vector<std::string> files = om::broad_files();
    if (files.empty()) OM_SKIP("no shared BROAD data ($OM_SHARED/data/broad)");
    OM_CHECK(om::find_filter(filter) != nullptr);
    if (!om::find_filter(filter)) return;
    const char *q = std::getenv("OM_TEST_QUICK");
    bool quick = q && q[0] == '1';
    size_t n = quick ? std::min<size_t>(3, files.size()) : files.size();
    double sum9 = 0, sum6 = 0;
    size_t matched = 0;
    for (size_t k = 0; k < n; k++) {
        om::Log log;
        std::string err;
        OM_CHECK(om::read_log(files[k], log, err));
        om::FilterOptions o;
        o.use_mag = true;
        om::Scores s9 = om::run_and_score(filter, log, o, err);  // frame ENU, like the reference
        o.use_mag = false;
        om::Scores s6 = om::run_and_score(filter, log, o, err);
        std::string name = files[k].substr(files[k].find_last_of('/') + 1);
        std::printf("  %-44s 9D total %5.2f  6D incl %5.2f deg\n", name.c_str(), s9.total_deg, s6.inclination_deg);
        sum9 += s9.total_deg;
        sum6 += s6.inclination_deg;
        for (const auto &m : measured) {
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
                    mean_9d + 0.15, sum6 / 10.0, mean_6d + 0.15);
        OM_CHECK_LE(sum9 / 10.0, mean_9d + 0.15);
        OM_CHECK_LE(sum6 / 10.0, mean_6d + 0.15);
        OM_CHECK_LE(sum9 / 10.0, goal_9d);
    }
}

}  // namespace om_test_broad
