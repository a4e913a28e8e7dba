// test_mag_gate_rate.cpp - the magnetometer gates of om_attobs (MEKF, USQUE) against the sample
// rate: the same sensor (constant noise density) sampled at 100 Hz and 1 kHz must give about the
// same accuracy. A gate that judged each reading against a fixed tolerance refused most readings
// of a noisy magnetometer at 1 kHz (per-reading noise grows as sqrt(rate)) and the heading drifted.
//
// Simulator, `strong` preset (magnetometer 2 uT per reading at 100 Hz, 6.3 uT at 1 kHz, on a
// 50 uT field; uncalibrated scale and hard iron), 60 s, seed 3, total RMSE over the moving rows.
// Measured (float, 2026-12-13), per-reading gates before -> noise-aware gates now:
//   mekf   smooth  100 Hz 4.32 -> 3.32   1 kHz 11.19 -> 3.77
//   mekf   mixed   100 Hz 3.24 -> 2.67   1 kHz 12.95 -> 2.84   (mixed: with magnetic disturbances)
//   usque  smooth  100 Hz 4.28 -> 3.40   1 kHz 11.37 -> 3.90;  mixed 3.28 -> 2.67, 12.99 -> 2.90
// Bounds: 1 kHz within 1.5x the 100 Hz figure and below 5 deg (the old gates fail both by 2x).
// A second case keeps the disturbance rejection honest: `magdist` at 1 kHz, where widening the
// per-reading gate alone (no averaged deviation) let the disturbances in: 17.7 deg; old gates
// 8.55, now 5.13.
#include <cstdio>
#include <string>

#include "common/log.hpp"
#include "common/score.hpp"
#include "filters/filter.hpp"
#include "om_test.h"
#include "sim/sim.hpp"

namespace {

double run(const char *filter, const char *traj, double rate_hz, bool &ok)
{
    om::sim::Config sc;
    sc.preset = "strong";
    sc.trajectory = traj;
    sc.seconds = 60;
    sc.rate_hz = rate_hz;
    sc.seed = 3;
    om::sim::Output so;
    std::string err;
    ok = false;
    if (!om::sim::simulate(sc, so, err)) {
        std::printf("  simulate: %s\n", err.c_str());
        return 0;
    }
    const om::FilterInfo *fi = om::find_filter(filter);
    if (fi == nullptr) return 0;
    om::FilterOptions fo;
    fo.frame = OM_FRAME_NED;
    auto f = fi->make(fo, err);
    if (!f) {
        std::printf("  %s: %s\n", filter, err.c_str());
        return 0;
    }
    std::vector<om_quat> est;
    om::run_filter(*f, so.samples, est);
    om::Log log = om::sim::to_log(so, OM_FRAME_NED);
    om::Scores s = om::score(log, est, OM_FRAME_NED, OM_FRAME_NED);
    ok = s.rows > 0;
    return s.total_deg;
}

void check_rate_independent(const char *filter)
{
    if (om::find_filter(filter) == nullptr) OM_SKIP("filter not registered");
    for (const char *traj : {"smooth", "mixed"}) {
        bool ok1 = false, ok2 = false;
        double e100 = run(filter, traj, 100.0, ok1), e1k = run(filter, traj, 1000.0, ok2);
        std::printf("  %s %s: 100 Hz %.2f deg, 1 kHz %.2f deg\n", filter, traj, e100, e1k);
        OM_CHECK(ok1 && ok2);
        OM_CHECK(e100 < 5.0);
        OM_CHECK(e1k < 5.0);
        OM_CHECK(e1k < 1.5 * e100);
    }
}

void test_mekf_noisy_magnetometer_same_accuracy_at_100hz_and_1khz() { check_rate_independent("mekf"); }

void test_usque_noisy_magnetometer_same_accuracy_at_100hz_and_1khz() { check_rate_independent("usque"); }

void test_mekf_noisy_magnetometer_disturbances_still_refused_at_1khz()
{
    if (om::find_filter("mekf") == nullptr) OM_SKIP("filter not registered");
    bool ok = false;
    double e = run("mekf", "magdist", 1000.0, ok);
    std::printf("  mekf magdist 1 kHz: %.2f deg\n", e);
    OM_CHECK(ok);
    OM_CHECK(e < 7.0);
}

}  // namespace

int main()
{
    OM_RUN(test_mekf_noisy_magnetometer_same_accuracy_at_100hz_and_1khz);
    OM_RUN(test_usque_noisy_magnetometer_same_accuracy_at_100hz_and_1khz);
    OM_RUN(test_mekf_noisy_magnetometer_disturbances_still_refused_at_1khz);
    OM_TEST_END("test_mag_gate_rate");
}
