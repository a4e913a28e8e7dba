// test_clock_wrap.cpp - every filter across the wrap of its 32-bit microsecond clock.
// om_imu_sample::t_us is a free-running uint32 (an MCU timer): it wraps after 2^32 us, 71.6
// minutes. The filters take only differences of it, modulo 2^32, so a log whose clock wraps
// in the middle must give the very same estimates as the same log started at 0; a filter
// that compared or subtracted absolute times (a rest or disturbance timer, a time-step test
// done in signed or wider arithmetic) would differ, or stall at the wrap.
//
// Simulator, consumer preset, mixed trajectory (rests, turns, translation), 20 s at 200 Hz,
// seed 2; the second run adds 2^32 - 10 s to every t_us, so the clock wraps 10 s in.
// Each filter's two outputs must be bit-identical at every sample.
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <string>
#include <vector>

#include "filters/filter.hpp"
#include "om_test.h"
#include "sim/sim.hpp"

namespace {

bool same_bits(const om_quat &a, const om_quat &b) { return std::memcmp(&a, &b, sizeof a) == 0; }

void check_filter(const char *name, const std::vector<om_imu_sample> &samples)
{
    const uint32_t shift = 0xFFFFFFFFu - 10000000u + 1u; /* t_us + shift wraps at 10 s */
    std::vector<om_imu_sample> wrapped = samples;
    for (auto &s : wrapped) s.t_us += shift;
    const om::FilterInfo *fi = om::find_filter(name);
    OM_CHECK(fi != nullptr);
    if (fi == nullptr) return;
    om::FilterOptions fo;
    std::string err;
    auto a = fi->make(fo, err), b = fi->make(fo, err);
    OM_CHECK(a && b);
    if (!a || !b) return;
    std::vector<om_quat> qa, qb;
    om::run_filter(*a, samples, qa);
    om::run_filter(*b, wrapped, qb);
    OM_CHECK(qa.size() == samples.size() && qb.size() == samples.size());
    size_t first = qa.size();
    for (size_t k = 0; k < qa.size() && k < qb.size(); k++)
        if (!same_bits(qa[k], qb[k])) {
            first = k;
            break;
        }
    if (first < qa.size())
        std::printf("  %s: estimates differ from sample %zu (t = %.3f s) on\n", name, first,
                    static_cast<double>(samples[first].t_us) * 1e-6);
    OM_CHECK(first == qa.size());
}

void test_every_filter_ignores_the_clock_wrap()
{
    om::sim::Config sc;
    sc.preset = "consumer";
    sc.trajectory = "mixed";
    sc.seconds = 20;
    sc.rate_hz = 200;
    sc.seed = 2;
    om::sim::Output so;
    std::string err;
    OM_CHECK(om::sim::simulate(sc, so, err));
    if (so.samples.empty()) return;
    OM_CHECK(so.samples.back().t_us > 10000000u); /* the wrap falls inside the log */
    int n = 0;
    for (const auto &fi : om::all_filters()) {
        if (fi.name == "mahony-textbook") continue; /* the host yardstick: no clock of its own */
        check_filter(fi.name.c_str(), so.samples);
        n++;
    }
    OM_CHECK(n >= 6);
}

}  // namespace

int main()
{
    OM_RUN(test_every_filter_ignores_the_clock_wrap);
    OM_TEST_END("test_clock_wrap");
}
