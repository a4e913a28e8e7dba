// test_start_in_motion_broad.cpp - every filter started in the middle of a recording: the ten
// shared BROAD trials with their first quarter of rows dropped, so that each filter starts
// while the device moves (fast rotation, translation, tapping, next to a magnet) instead of
// in the rest every BROAD trial begins with. A firmware engineer's case: a device reset, or
// a logger started, during use.
//
// What it pins (om_mekf.c, om_usque.c, om_pf.c, om_cgo.c, om_request.c, om_attobs.c):
// - the accelerometer low-pass starts as a running mean, not as an exponential low-pass that
//   keeps e^(-t/tau) of the first (accelerating) reading;
// - a field learned while the vertical was wrong is not kept: a young field contradicted in dip
//   alone is learned again and the heading re-aligned (MEKF, USQUE: field_confirm_s), or the
//   first field is taken at a rest (CGO, REQUEST); the PF re-learns any field refused for
//   mag_relearn_s, as before;
// - the MEKF keeps the gyro bias out of its updates until the low-pass is a full window old;
//   the PF does so for as long after a re-initialisation only (see om_pf.c commit() for why
//   not after its first sample) and re-expresses its low-pass through a re-levelled estimate
//   instead of restarting it.
//
// Measured (float, 2026-12-14), mean 9D total RMSE over the moving rows, deg:
//   filter    before   after   (the same trials from their start: after)
//   mekf      10.34    5.27    2.00
//   usque      8.94    5.80    2.00
//   pf        32.52   15.53    2.33   (14.40 / 2.24 before its heading-only magnetometer
//                                      likelihood and re-initialisation hold-off)
//   cgo       13.44    6.98    2.43
//   request   12.26    6.81    2.22   (6.83 / 2.00 before its rest test on the deviation
//                                      from the gravity low-pass)
// Most of what is left is trial 32 (a magnet attached 1 cm from the sensor from the start:
// 13-28 deg for every filter; the field learned is the magnet's), the heading's slow time
// constant after a tilt error at the start, and for the PF a false bias learned from the
// start's tilt error (trials 06, 08, 15, 21: a hold-off after the first sample takes the mean
// to 7.6 deg but costs 2.7 deg on the simulator's strong preset). Bound per filter: mean <= 1.15 x measured + 0.3 deg
// (the filters are chaotic over a start in motion; an unchanged build reproduces the figures
// exactly). Under OM_TEST_QUICK (double, sanitizers) the first three trials run, their mean
// against the same bound of its measured value. Skipped when $OM_SHARED/data/broad is absent.
#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <string>
#include <vector>

#include "common/broad.hpp"
#include "om_test.h"

namespace {

struct Late {
    const char *filter;
    double mean_after, mean_before, mean3_after;  // mean3: the first three trials (quick runs)
};
const Late LATE[] = {
    {"mekf", 5.27, 10.34, 3.26}, {"usque", 5.80, 8.94, 3.46}, {"pf", 15.53, 32.52, 15.28}, {"cgo", 6.98, 13.44, 7.11},
    {"request", 6.81, 12.26, 3.87},
};

// the log from row n on (times kept: the filters see a running clock, as after a reset)
om::Log drop_head(const om::Log &in, size_t n)
{
    om::Log out = in;
    out.t.erase(out.t.begin(), out.t.begin() + static_cast<long>(n));
    out.samples.erase(out.samples.begin(), out.samples.begin() + static_cast<long>(n));
    out.ref.erase(out.ref.begin(), out.ref.begin() + static_cast<long>(n));
    out.ref_valid.erase(out.ref_valid.begin(), out.ref_valid.begin() + static_cast<long>(n));
    out.moving.erase(out.moving.begin(), out.moving.begin() + static_cast<long>(n));
    return out;
}

void test_every_filter_recovers_from_a_start_in_motion()
{
    std::vector<std::string> files = om::broad_files();
    if (files.empty()) OM_SKIP("no shared BROAD data ($OM_SHARED/data/broad)");
    const char *q = std::getenv("OM_TEST_QUICK");
    bool quick = q && q[0] == '1';
    size_t n = quick ? std::min<size_t>(3, files.size()) : files.size();
    std::vector<om::Log> logs;
    for (size_t k = 0; k < n; k++) {
        om::Log log;
        std::string err;
        OM_CHECK(om::read_log(files[k], log, err));
        logs.push_back(drop_head(log, log.size() / 4));
    }
    for (const Late &f : LATE) {
        double sum = 0;
        std::printf("  %-8s", f.filter);
        for (const om::Log &log : logs) {
            std::string err;
            om::FilterOptions o;
            o.use_mag = true;
            om::Scores s = om::run_and_score(f.filter, log, o, err);
            OM_CHECK(s.rows > 0);
            std::printf(" %6.2f", s.total_deg);
            sum += s.total_deg;
        }
        if (quick && n == 3) {
            std::printf("  mean %.2f (bound %.2f)", sum / 3.0, 1.15 * f.mean3_after + 0.3);
            OM_CHECK_LE(sum / 3.0, 1.15 * f.mean3_after + 0.3);
        } else if (n == 10) {
            std::printf("  mean %.2f (bound %.2f, before %.2f)", sum / 10.0, 1.15 * f.mean_after + 0.3, f.mean_before);
            OM_CHECK_LE(sum / 10.0, 1.15 * f.mean_after + 0.3);
        }
        std::printf("\n");
    }
}

}  // namespace

int main()
{
    OM_RUN(test_every_filter_recovers_from_a_start_in_motion);
    OM_TEST_END("test_start_in_motion_broad");
}
