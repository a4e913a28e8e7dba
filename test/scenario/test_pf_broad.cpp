// test_pf_broad.cpp - the particle filter ("pf", defaults, N = OM_PF_DEFAULT_N) on three shared
// BROAD trials, 9D total RMSE (BROAD metrics). Float build only: the cloud's Monte-Carlo path
// differs between builds (see the float-vs-double check). Skipped without $OM_SHARED/data/broad.
//
// The cloud's path is chaotic: any change in the last bit of an input (here: the initial attitude,
// when om_quat_from_acc_mag was rewritten) moves single trials as much as a new seed does. So each
// trial runs with seeds 1, 2, 3 and the MEDIAN is checked. Measured (float, 2026-12-13, behind
// the CLI's default magnetometer-latency stage, om_maglag; seeds 1/2/3): 01 1.97/2.01/2.08, 24
// 1.49/1.50/1.31, 28 2.98/2.91/2.90 deg (without the stage: 01 2.10/2.12/2.12, 24
// 1.47/1.48/1.59, 28 1.69/1.86/2.06 deg; before the split Liu-West kernel, tools/broad.sh pf --param seed=S: 01 2.09/2.04/2.07, 24
// 1.58/1.61/1.43, 28 2.63/2.30/2.41; all-ten means 2.79-2.94, now 2.64). With the held-rate
// integration error in the process noise (om_pf.c predict, 2026-12-14): 01 2.14/2.16/2.17, 24
// 1.46/1.56/1.68, 28 1.98/1.98/2.20 (all-ten means 2.30/2.37/2.30 for seeds 1/2/3). With the
// accelerometer low-pass started as a running mean (om_pf.c observe_acc, 2026-12-14): 01
// 2.12/2.15/2.17, 24 1.50/1.59/1.60, 28 1.96/1.96/1.98 (seed 1 all-ten mean 2.25). With the
// heading-only magnetometer likelihood and the re-initialisation's bias hold-off (2026-12-14):
// 01 2.07/2.15/2.16, 24 1.45/1.50/1.58, 28 1.90/1.99/2.15 (all-ten 2.33/2.30/2.30). Bound on the
// median: measured median x 1.2 + 0.2 deg, a regression rather than the Monte-Carlo path.
#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <string>

#include "common/broad.hpp"
#include "om_test.h"

namespace {

struct Measured {
    const char *prefix;
    double total_9d;
};
const Measured MEASURED[] = {{"01_", 2.15}, {"24_", 1.50}, {"28_", 1.99}};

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
        double t[3];
        for (int seed = 1; seed <= 3; seed++) {
            om::FilterOptions o;
            o.params.emplace_back("seed", std::to_string(seed));
            om::Scores s = om::run_and_score("pf", log, o, err);
            OM_CHECK(s.rows > 0);
            t[seed - 1] = s.total_deg;
        }
        std::sort(t, t + 3);
        std::printf("  %-44s 9D total seeds 1-3 %5.2f %5.2f %5.2f, median %5.2f (measured %.2f)\n", base.c_str(),
                    t[0], t[1], t[2], t[1], m->total_9d);
        OM_CHECK_LE(t[1], 1.2 * m->total_9d + 0.2);
    }
    OM_CHECK(found == 3);
}

}  // namespace

int main()
{
    OM_RUN(test_pf_broad_three_trials_within_regression_bounds);
    OM_TEST_END("test_pf_broad");
}
