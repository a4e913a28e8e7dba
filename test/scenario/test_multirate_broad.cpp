// test_multirate_broad.cpp - every filter on the shared BROAD trials with the accelerometer and
// magnetometer read at a fraction of the gyro's rate (their readings removed from the other
// rows, as a multi-rate log has them: the CLI's empty fields): the accuracy must stay close to
// the full-rate one. Each filter weights a reading by the time since the last one (MEKF, USQUE,
// PF: its noise density; REQUEST: its share of the observation), the CGO has its gains set for
// the rates (om_cgo_config_for_rates, from the readings counted so far, as the CLI does: the
// host adapter, host/filters/filter_cgo.cpp), so the tilt and heading time
// constants are those of the config in seconds whatever the sensor rates.
// Skipped when $OM_SHARED/data/broad is absent.
//
// Measured (float, 2026-12-14), mean 9D total RMSE over the ten trials, deg: full rate / acc
// and mag every 4th row (71 Hz) / mag every 10th row (28.6 Hz):
//   mekf 2.01 / 2.05 / 2.06, usque 2.01 / 2.05 / 2.06, request 2.22 / 2.23 / 2.28 (before its rest
//   test on the deviation from the gravity low-pass: 2.00 / 2.22 / 2.04),
//   pf 2.31 / 2.44 / 2.43, cgo 2.43 / 2.52 / 2.53.
// Before (each reading weighted as one gyro sample): mekf 2.86 / 2.06, usque 2.86 / 2.06,
// request 11.81 / 6.52, pf 2.75 / 2.43, cgo 4.42 / 4.72. Bound: the decimated mean within
// 0.3 deg of the full-rate mean of the same run. Under OM_TEST_QUICK (sanitizers) three
// trials (01, 06, 08), acc and mag every 4th row, CGO and MEKF only.
#include <cstdio>
#include <cstdlib>
#include <string>

#include "common/broad.hpp"
#include "om_test.h"

namespace {

om::Log decimated(const om::Log &full, int acc_every, int mag_every)
{
    om::Log l = full;
    for (size_t i = 0; i < l.samples.size(); i++) {
        if (i % static_cast<size_t>(acc_every) != 0) l.samples[i].has &= static_cast<uint8_t>(~OM_HAS_ACC);
        if (i % static_cast<size_t>(mag_every) != 0) l.samples[i].has &= static_cast<uint8_t>(~OM_HAS_MAG);
    }
    return l;
}

void test_multirate_broad_accuracy_close_to_full_rate()
{
    std::vector<std::string> files = om::broad_files();
    if (files.empty()) OM_SKIP("no shared BROAD data ($OM_SHARED/data/broad)");
    bool quick = std::getenv("OM_TEST_QUICK") != nullptr;
    if (quick) files.resize(3);
    std::vector<std::string> filters = {"cgo", "mekf"};
    if (!quick) {
        filters.push_back("request");
        filters.push_back("usque");
        filters.push_back("pf");
    }
    for (const auto &name : filters) {
        double full = 0, a4 = 0, m10 = 0;
        // the particle filter is a randomised method: its score is a random variable whose
        // mean over the ten trials moves by +-0.2 deg with the seed (mag every 10th row,
        // seeds 1-5: 2.43-2.81 before the twentieth landing), so it is compared as the mean of
        // three seeds; the others are deterministic
        const int seeds = name == "pf" ? 3 : 1;
        for (const auto &path : files) {
            om::Log log;
            std::string err;
            OM_CHECK(om::read_log(path, log, err));
            for (int seed = 1; seed <= seeds; seed++) {
                om::FilterOptions o;
                if (seeds > 1) o.params.push_back({"seed", std::to_string(seed)});
                full += om::run_and_score(name, log, o, err).total_deg;
                a4 += om::run_and_score(name, decimated(log, 4, 4), o, err).total_deg;
                if (!quick) m10 += om::run_and_score(name, decimated(log, 1, 10), o, err).total_deg;
            }
        }
        double n = static_cast<double>(files.size() * static_cast<size_t>(seeds));
        std::printf("  %-8s mean 9D total: full rate %.2f, acc+mag every 4th row %.2f, mag every 10th %.2f\n",
                    name.c_str(), full / n, a4 / n, quick ? 0.0 : m10 / n);
        OM_CHECK_LE(a4 / n, full / n + 0.3);
        if (!quick) OM_CHECK_LE(m10 / n, full / n + 0.3);
    }
}

}  // namespace

int main()
{
    OM_RUN(test_multirate_broad_accuracy_close_to_full_rate);
    OM_TEST_END("test_multirate_broad");
}
