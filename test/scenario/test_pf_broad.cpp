// test_pf_broad.cpp - the particle filter ("pf", defaults, N = OM_PF_DEFAULT_N) on three shared
// BROAD trials, 9D total RMSE (BROAD metrics). Float build only: the cloud's Monte-Carlo path
// differs between builds (see the float-vs-double check). Skipped without $OM_SHARED/data/broad.
//
// Measured (float, seed 1, 2026-12-13; tools/broad.sh pf): 01 2.21, 24 1.48, 28 1.86 deg (all ten:
// mean 2.87 deg; seeds 2 and 3 give 2.85 and 2.87). Bound per trial: measured x 1.2 + 0.2 deg -
// seeds 1..3 moved single trials by up to 0.6 deg on the heading-dominated ones (08, 32), by
// <= 0.35 deg on these three, so the bound catches a regression, not the seed.
#include <cstdio>
#include <cstdlib>
#include <cstring>

#include "common/broad.hpp"
#include "om_test.h"

namespace {

struct Measured {
    const char *prefix;
    double total_9d;
};
const Measured MEASURED[] = {{"01_", 2.21}, {"24_", 1.48}, {"28_", 1.86}};

void test_pf_broad_three_trials_within_regression_bounds()
{
    const char *real = std::getenv("OM_REAL");
    if (real != nullptr && std::strcmp(real, "float") != 0) OM_SKIP("float build only (Monte-Carlo path)");
    std::vector<std::string> files = om::broad_files();
    if (files.empty()) OM_SKIP("no shared BROAD data ($OM_SHARED/data/broad)");
    int found = 0;
    for (const auto &path : files) {
        std::string base = path.substr(path.rfind('/') + 1);
        const Measured *m = nullptr;
        for (const auto &x : MEASURED)
            if (base.compare(0, std::strlen(x.prefix), x.prefix) == 0) m = &x;
        if (!m) continue;
        found++;
        om::Log log;
        std::string err;
        OM_CHECK(om::read_log(path, log, err));
        om::FilterOptions o;
        om::Scores s = om::run_and_score("pf", log, o, err);
        std::printf("  %-44s 9D total %5.2f (measured %.2f)\n", base.c_str(), s.total_deg, m->total_9d);
        OM_CHECK(s.rows > 0);
        OM_CHECK_LE(s.total_deg, 1.2 * m->total_9d + 0.2);
    }
    OM_CHECK(found == 3);
}

}  // namespace

int main()
{
    OM_RUN(test_pf_broad_three_trials_within_regression_bounds);
    OM_TEST_END("test_pf_broad");
}
