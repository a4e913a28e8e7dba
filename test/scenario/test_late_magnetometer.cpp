// test_late_magnetometer.cpp - every 9D filter when the magnetometer's first reading comes
// late: a magnetometer that starts after the other sensors, or one withheld until the
// on-board calibration (om_magonline, `--mag-cal online`) commits its first fit, which takes
// seconds of motion. The filter must run on gravity meanwhile (tilt right, heading that of
// its start), and take the heading from the first usable reading when it comes. Until the
// eighteenth landing CGO, USQUE, PF and REQUEST waited for the magnetometer to initialise
// and gave the identity until then (simulated `fuse --mag-cal online`: 8-10 s of 60-120 deg
// tilt error); only the MEKF started without it.
//
// Simulator, consumer preset without the sensor errors a calibration would remove (bias and
// noise only), smooth trajectory, 30 s at 100 Hz, seeds 4 and 7; the magnetometer is
// withheld for the first 8 s. Each filter must have (1) its tilt within 3 deg at every
// sample from 1 s to 8 s (the gravity start), (2) its total error within 6 deg at every
// sample from 10 s to 12 s (the heading taken), and (3) over 12-30 s an RMSE of the total
// error at most 1.25 x + 0.3 deg that of the same filter's run with the magnetometer from
// the start (the heading's slow residue differs between the two runs by up to ~0.9 deg).
#include <cmath>
#include <cstdio>
#include <string>
#include <vector>

#include "filters/filter.hpp"
#include "om_test.h"
#include "sim/sim.hpp"

namespace {

const double kDeg = 180.0 / M_PI;
const double kLate = 8.0; /* the magnetometer's first reading, s */

// angle (deg) between the estimated and the true down axis in the sensor frame
double tilt_deg(const om_quat &q, const om_quat &truth)
{
    const om_vec3 d = om_v3(OM_R(0.0), OM_R(0.0), OM_R(1.0));
    om_vec3 a = om_quat_rotate_inv(q, d), b = om_quat_rotate_inv(truth, d);
    double c = static_cast<double>(om_v3_dot(a, b));
    return std::acos(c > 1.0 ? 1.0 : c < -1.0 ? -1.0 : c) * kDeg;
}

struct Run {
    double worst_tilt_early = 0; /* 1 s <= t < kLate */
    double worst_taken = 0;      /* 10 s <= t < 12 s */
    double rmse_late = 0;        /* 12 s <= t */
    bool finite = true;
};

Run run(const char *name, const om::sim::Output &o, bool late)
{
    Run r;
    const om::FilterInfo *fi = om::find_filter(name);
    OM_CHECK(fi != nullptr);
    if (fi == nullptr) return r;
    om::FilterOptions fo; /* 9D, NED, defaults */
    std::string err;
    auto f = fi->make(fo, err);
    OM_CHECK(f != nullptr);
    if (!f) return r;
    double s2 = 0;
    long n = 0;
    for (size_t k = 0; k < o.samples.size(); k++) {
        om_imu_sample s = o.samples[k];
        if (late && o.t[k] < kLate) s.has = static_cast<uint8_t>(s.has & ~OM_HAS_MAG);
        (void)f->update(s);
        const om_quat q = f->quat();
        if (!om_quat_isfinite(q)) r.finite = false;
        if (o.t[k] >= 1.0 && o.t[k] < kLate) {
            double e = tilt_deg(q, o.truth_ned[k]);
            if (e > r.worst_tilt_early) r.worst_tilt_early = e;
        }
        const double e = static_cast<double>(om_quat_angle(q, o.truth_ned[k]));
        if (o.t[k] >= 10.0 && o.t[k] < 12.0 && e * kDeg > r.worst_taken) r.worst_taken = e * kDeg;
        if (o.t[k] >= 12.0) {
            s2 += e * e;
            n++;
        }
    }
    r.rmse_late = n ? std::sqrt(s2 / static_cast<double>(n)) * kDeg : 0;
    return r;
}

void test_every_filter_starts_on_gravity_and_takes_the_late_heading()
{
    const uint64_t seeds[] = {4, 7};
    for (uint64_t seed : seeds) {
        om::sim::Config sc;
        sc.preset = "consumer";
        sc.trajectory = "smooth";
        sc.seconds = 30;
        sc.rate_hz = 100;
        sc.seed = seed;
        sc.apply_sensor_errors = false;
        om::sim::Output so;
        std::string err;
        OM_CHECK(om::sim::simulate(sc, so, err));
        if (so.samples.empty()) return;
        int n = 0;
        for (const auto &fi : om::all_filters()) {
            if (fi.name == "mahony-textbook") continue; /* the host yardstick */
            Run a = run(fi.name.c_str(), so, false), b = run(fi.name.c_str(), so, true);
            std::printf("  seed %lu %-8s tilt before the field %5.2f deg, worst 10-12 s %5.2f deg; RMSE 12-30 s: "
                        "field late %5.2f, from the start %5.2f deg\n",
                        static_cast<unsigned long>(seed), fi.name.c_str(), b.worst_tilt_early, b.worst_taken,
                        b.rmse_late, a.rmse_late);
            OM_CHECK(a.finite && b.finite);
            OM_CHECK_LE(b.worst_tilt_early, 3.0);
            OM_CHECK_LE(b.worst_taken, 6.0);
            OM_CHECK_LE(b.rmse_late, 1.25 * a.rmse_late + 0.3);
            n++;
        }
        OM_CHECK(n >= 6);
    }
}

}  // namespace

int main()
{
    OM_RUN(test_every_filter_starts_on_gravity_and_takes_the_late_heading);
    OM_TEST_END("test_late_magnetometer");
}
