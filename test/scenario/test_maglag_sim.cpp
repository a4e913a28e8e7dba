// test_maglag_sim.cpp - the magnetometer-latency stage (om_maglag) in front of the filters, on
// the simulator: a magnetometer whose readings show the attitude of 30 ms earlier (a plausible
// latency of a 25-50 Hz magnetometer with averaging), `consumer` preset, `fast` trajectory
// (mean 94 deg/s), 100 Hz, 60 s, seeds 1-3, total RMSE over the moving rows.
//
// Measured (float, 2026-12-13), mean of seeds 1-3: 30 ms latency without the stage -> with it
// (estimate), and with no latency at all:
//   mekf     1.90 -> 1.50 deg (29.2 ms)   no latency 1.46 deg (stage: 1.46, estimate within 0.3 ms)
//   request  2.11 -> 1.84 deg             no latency 1.70 deg (1.69)
//   cgo      2.05 -> 1.81 deg             no latency 1.80 deg (1.80)
// Bounds: the estimate within 3 ms of 30 ms (and of 0 without latency); with the stage at most
// 40 % of the latency's excess error is left, and within 1.25x (+0.1 deg) of the latency-free
// run; with no latency the stage changes the result by less than 5 % (+0.05 deg).
#include <cmath>
#include <cstdio>
#include <string>

#include "common/log.hpp"
#include "common/score.hpp"
#include "filters/filter.hpp"
#include "om_test.h"
#include "sim/sim.hpp"

namespace {

struct Run {
    double deg = 0, lag_ms = 0;
    bool ok = false;
};

Run run(const char *filter, double lag_s, const char *stage, uint64_t seed)
{
    Run r;
    om::sim::Config sc;
    sc.preset = "consumer";
    sc.trajectory = "fast";
    sc.seconds = 60;
    sc.rate_hz = 100;
    sc.seed = seed;
    sc.mag_lag_s = lag_s;
    om::sim::Output so;
    std::string err;
    if (!om::sim::simulate(sc, so, err)) {
        std::printf("  simulate: %s\n", err.c_str());
        return r;
    }
    om::FilterOptions fo;
    fo.frame = OM_FRAME_NED;
    auto f = om::make_pipeline(filter, fo, stage, err);
    if (!f) {
        std::printf("  %s: %s\n", filter, err.c_str());
        return r;
    }
    std::vector<om_quat> est;
    om::run_filter(*f, so.samples, est);
    om::Log log = om::sim::to_log(so, OM_FRAME_NED);
    om::Scores s = om::score(log, est, OM_FRAME_NED, OM_FRAME_NED);
    r.ok = s.rows > 0;
    r.deg = s.total_deg;
    std::string st = f->stats();
    size_t p = st.find("mag lag ");
    if (p != std::string::npos) r.lag_ms = std::atof(st.c_str() + p + 8);
    return r;
}

void check(const char *filter)
{
    if (om::find_filter(filter) == nullptr) OM_SKIP("filter not registered");
    double off = 0, on = 0, none = 0, none_on = 0, lag = 0;
    for (uint64_t seed = 1; seed <= 3; seed++) {
        Run a = run(filter, 0.030, "off", seed), b = run(filter, 0.030, "auto", seed), c = run(filter, 0.0, "off", seed),
            d = run(filter, 0.0, "auto", seed);
        OM_CHECK(a.ok && b.ok && c.ok && d.ok);
        std::printf("  %s seed %d: 30 ms latency %.2f deg, with the stage %.2f deg (estimate %.2f ms); none %.2f deg, "
                    "with the stage %.2f deg (estimate %.2f ms)\n",
                    filter, static_cast<int>(seed), a.deg, b.deg, b.lag_ms, c.deg, d.deg, d.lag_ms);
        OM_CHECK_NEAR(b.lag_ms, 30.0, 3.0);
        OM_CHECK_NEAR(d.lag_ms, 0.0, 2.0);
        off += a.deg / 3;
        on += b.deg / 3;
        none += c.deg / 3;
        none_on += d.deg / 3;
        lag += b.lag_ms / 3;
    }
    std::printf("  %s mean: 30 ms latency %.2f -> %.2f deg with the stage (%.2f ms); no latency %.2f -> %.2f deg\n",
                filter, off, on, lag, none, none_on);
    OM_CHECK_LE(on, 1.25 * none + 0.1);
    OM_CHECK(off - none > 0.15);                /* the scenario shows a latency error to remove */
    OM_CHECK_LE(on - none, 0.4 * (off - none)); /* most of it is gone */
    OM_CHECK_LE(std::fabs(none_on - none), 0.05 * none + 0.05);
}

void test_maglag_stage_mekf_recovers_latency_free_accuracy() { check("mekf"); }
void test_maglag_stage_request_recovers_latency_free_accuracy() { check("request"); }
void test_maglag_stage_cgo_recovers_latency_free_accuracy() { check("cgo"); }

}  // namespace

int main()
{
    OM_RUN(test_maglag_stage_mekf_recovers_latency_free_accuracy);
    OM_RUN(test_maglag_stage_request_recovers_latency_free_accuracy);
    OM_RUN(test_maglag_stage_cgo_recovers_latency_free_accuracy);
    OM_TEST_END("test_maglag_sim");
}
