// test_cgo_scenario.cpp - CGO on simulated IMUs (om::sim, fixed seeds): convergence from a
// large initial error, gyro-bias estimation, linear-acceleration and magnetic-disturbance
// robustness, 6D and 9D. Bounds are set from what the filter must physically achieve with
// the preset's noise (comments), with a margin; each robustness test also checks that the
// mechanism matters (the same filter without it does measurably worse on the same data).
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <string>
#include <vector>

#include "om_test.h"
#include "sim/sim.hpp"
extern "C" {
#include "openmotion/om_cgo.h"
}

namespace {

const double R2D = 180.0 / M_PI;

struct Result {
    double total_rms = 0, heading_rms = 0, incl_rms = 0;  // deg, over samples from t_from on
    double final_err = 0;                                 // deg, last sample
    om_vec3 bias_err = {0, 0, 0};                         // rad/s, last sample
    unsigned acc_rej = 0, mag_rej = 0;
};

bool sim(const std::string &preset, const std::string &traj, double seconds, uint64_t seed, om::sim::Output &o,
         bool sensor_errors = true)
{
    om::sim::Config c;
    c.apply_sensor_errors = sensor_errors;
    c.preset = preset;
    c.trajectory = traj;
    c.seconds = seconds;
    c.rate_hz = 100.0;
    c.seed = seed;
    std::string err;
    if (!om::sim::simulate(c, o, err)) {
        std::printf("  simulate: %s\n", err.c_str());
        return false;
    }
    return true;
}

// q0: optional caller-given initial attitude (NED); t_from: start of the scored window, s
Result run(const om::sim::Output &o, const om_cgo_config &cfg, const om_quat *q0, double t_from)
{
    Result r;
    om_cgo f;
    if (om_cgo_init(&f, &cfg) != OM_OK) return r;
    if (q0 && om_cgo_set_quat(&f, *q0) != OM_OK) return r;
    double st = 0, sh = 0, si = 0;
    long n = 0;
    for (size_t i = 0; i < o.samples.size(); i++) {
        om_status s = om_cgo_update(&f, &o.samples[i]);
        (void)s;
        if (o.t[i] < t_from) continue;
        om_broad_err e = om_metric_broad(om_cgo_get_quat(&f), o.truth_ned[i]);
        double t = static_cast<double>(e.total_rad), h = static_cast<double>(e.heading_rad),
               in = static_cast<double>(e.inclination_rad);
        st += t * t;
        sh += h * h;
        si += in * in;
        n++;
    }
    if (n == 0) return r;
    r.total_rms = std::sqrt(st / static_cast<double>(n)) * R2D;
    r.heading_rms = std::sqrt(sh / static_cast<double>(n)) * R2D;
    r.incl_rms = std::sqrt(si / static_cast<double>(n)) * R2D;
    r.final_err = static_cast<double>(om_quat_angle(om_cgo_get_quat(&f), o.truth_ned.back())) * R2D;
    r.bias_err = om_v3_sub(om_cgo_get_bias(&f), o.gyro_bias.back());
    om_cgo_stats stt = om_cgo_get_stats(&f);
    r.acc_rej = stt.acc_rejected;
    r.mag_rej = stt.mag_rejected;
    return r;
}

void show(const char *what, const Result &r)
{
    std::printf("  %-34s total %.2f heading %.2f incl %.2f final %.2f deg, |bias err| %.2e rad/s\n", what,
                r.total_rms, r.heading_rms, r.incl_rms, r.final_err, static_cast<double>(om_v3_norm(r.bias_err)));
}

om_cgo_config cfg_9d()
{
    om_cgo_config c = OM_CGO_CONFIG_DEFAULT;
    return c;
}

// Large initial errors (90..179 deg about varied axes) from a caller-given attitude:
// converges within seconds (boosted gain 5 rad/s, then the normal filter).
void test_cgo_converges_from_large_initial_error()
{
    om::sim::Output o;
    if (!sim("consumer", "smooth", 60.0, 11, o)) {
        OM_CHECK(false);
        return;
    }
    const double angles[] = {90.0, 135.0, 179.0};
    const om_vec3 axes[] = {om_v3(1, 0, 0), om_v3(0.6f, 0.8f, 0), om_v3(0, 0, 1)};
    for (int k = 0; k < 3; k++) {
        om_vec3 rv = om_v3_scale(axes[k], static_cast<om_real>(angles[k] / R2D));
        om_quat q0 = om_quat_mul(om_quat_from_rotvec(rv), o.truth_ned[0]);
        Result r = run(o, cfg_9d(), &q0, 15.0);
        char what[64];
        std::snprintf(what, sizeof what, "initial error %.0f deg", angles[k]);
        show(what, r);
        // after 15 s the filter is at its steady accuracy on this trajectory (the 6D/9D test
        // below: ~2.3 deg total); measured 1.3-2.0 rms, 3.1-3.6 at the last sample
        OM_CHECK_LE(r.total_rms, 3.0);
        OM_CHECK_LE(r.final_err, 5.0);
    }
}

// Bias: learned at rest within a few rest_tau, and tracked in motion with the integrator.
void test_cgo_estimates_gyro_bias()
{
    om::sim::Output o;
    if (!sim("consumer", "rest", 20.0, 12, o)) {
        OM_CHECK(false);
        return;
    }
    Result r = run(o, cfg_9d(), nullptr, 0.0);
    show("rest, consumer (b0 0.01 rad/s)", r);
    // rest: after 19 s of rest learning (tau 2 s) the initial bias (~0.017 rad/s norm) is
    // gone; what remains is the gyro noise averaged over tau: 1.2e-4 rad/s/sqrt(Hz) *
    // sqrt(1/(2*2 s)) = 6e-5 rad/s per axis; 3e-4 in norm is a 3-sigma bound
    OM_CHECK_LE(static_cast<double>(om_v3_norm(r.bias_err)), 3e-4);

    om::sim::Output m;
    if (!sim("consumer", "mixed", 120.0, 13, m)) {
        OM_CHECK(false);
        return;
    }
    Result rm = run(m, cfg_9d(), nullptr, 2.0);
    om_cgo_config nb = cfg_9d();
    nb.rest_gyro_rad_s = 0;  // no rest detection
    nb.ki_rad_s2 = 0;        // no integrator: the bias is never estimated
    Result rn = run(m, nb, nullptr, 2.0);
    show("mixed (rests inside), default", rm);
    show("mixed, bias estimation off", rn);
    // with rests every few tens of seconds the bias error stays near rest-learning accuracy
    // plus what the integrator picks up in motion (measured 1e-3): well below the initial
    // bias (0.0195 rad/s here, the "off" run's error)
    OM_CHECK_LE(static_cast<double>(om_v3_norm(rm.bias_err)), 4e-3);
    OM_CHECK_LE(rm.total_rms, rn.total_rms);  // and it pays off in attitude accuracy
}

// Linear acceleration (2-8 m/s^2 bursts, velocity back to zero after each): on an ideal IMU
// (no noise, no bias: linear acceleration is the only error source) the earth-frame low-pass
// keeps the inclination near 1 deg and clearly better than the paper's raw-reading filter.
void test_cgo_robust_to_linear_acceleration()
{
    om::sim::Output o;
    if (!sim("ideal", "translation", 90.0, 14, o)) {
        OM_CHECK(false);
        return;
    }
    Result r = run(o, cfg_9d(), nullptr, 2.0);
    om_cgo_config raw = cfg_9d();
    raw.acc_tau_s = 0;
    Result rr = run(o, raw, nullptr, 2.0);
    show("translation (ideal IMU), default", r);
    show("translation, raw readings", rr);
    // measured 1.04 vs 1.83 deg: a 5 m/s^2 burst seen raw tilts "gravity" by ~27 deg and the
    // raw filter follows it at kp; the low-passed reading sees the burst's zero mean
    OM_CHECK_LE(r.incl_rms, 1.5);
    OM_CHECK_LE(r.incl_rms * 1.4, rr.incl_rms);
}

// Magnetic disturbances (soft transients up to |B| and heavy-tailed bursts): the gate keeps
// the heading; without it (mag_gate huge) the heading follows the disturbance.
void test_cgo_robust_to_magnetic_disturbance()
{
    om::sim::Output o;
    if (!sim("consumer", "magdist", 90.0, 15, o)) {
        OM_CHECK(false);
        return;
    }
    Result r = run(o, cfg_9d(), nullptr, 2.0);
    om_cgo_config open = cfg_9d();
    open.mag_gate = 1000;
    Result ro = run(o, open, nullptr, 2.0);
    show("magdist, default", r);
    show("magdist, no gate", ro);
    OM_CHECK(r.mag_rej > 0);
    // gated: the heading only drifts with the residual bias between clean gaps (3-6 s);
    // measured 1.6 deg (no gate: 3.9)
    OM_CHECK_LE(r.heading_rms, 2.5);
    OM_CHECK_LE(r.heading_rms * 1.5, ro.heading_rms);
    // the magnetometer never tilts: inclination is as good as in 6D
    om_cgo_config c6 = cfg_9d();
    c6.use_mag = 0;
    Result r6 = run(o, c6, nullptr, 2.0);
    OM_CHECK_NEAR(r.incl_rms, r6.incl_rms, 0.1);
}

// 6D and 9D on a smooth rotation, consumer and strong-noise IMUs.
void test_cgo_6d_and_9d_accuracy()
{
    const char *presets[] = {"consumer", "strong"};
    for (const char *p : presets) {
        om::sim::Output o;
        if (!sim(p, "smooth", 60.0, 16, o)) {
            OM_CHECK(false);
            return;
        }
        om_cgo_config c9 = cfg_9d(), c6 = cfg_9d();
        c6.use_mag = 0;
        Result r9 = run(o, c9, nullptr, 2.0);
        Result r6 = run(o, c6, nullptr, 2.0);
        std::string w9 = std::string(p) + ", smooth, 9D", w6 = std::string(p) + ", smooth, 6D";
        show(w9.c_str(), r9);
        show(w6.c_str(), r6);
        // consumer: gyro scale 0.5 % at 1.5 rad/s drifts ~0.4 deg/s, corrected at kp 0.5/s:
        // ~1 deg of tilt (measured 1.1 incl, 2.3 total); strong (3x the gyro noise and bias,
        // 2x scale): measured 3.4 incl, 7.3 total. Bounds: 1.5x measured.
        bool strong = std::string(p) == "strong";
        double lim = strong ? 5.0 : 1.7;
        OM_CHECK_LE(r9.incl_rms, lim);
        OM_CHECK_LE(r6.incl_rms, lim);
        OM_CHECK_LE(r9.total_rms, strong ? 11.0 : 3.5);
    }
}

}  // namespace

int main()
{
    OM_RUN(test_cgo_converges_from_large_initial_error);
    OM_RUN(test_cgo_estimates_gyro_bias);
    OM_RUN(test_cgo_robust_to_linear_acceleration);
    OM_RUN(test_cgo_robust_to_magnetic_disturbance);
    OM_RUN(test_cgo_6d_and_9d_accuracy);
    OM_TEST_END("test_cgo_scenario");
}
