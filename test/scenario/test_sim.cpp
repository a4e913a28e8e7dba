// test_sim.cpp - statistical and exactness tests of the simulator (host/sim): noise and bias
// random-walk statistics against the spec, exact truth/gyro consistency, gravity and field
// geometry, determinism, the eq. 1 error model and its recorded K, b, and the CSV round trip.
#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <string>
#include <vector>

#include "common/log.hpp"
#include "file_io.hpp"
#include "om_test.h"
#include "sim/sim.hpp"

namespace {

using om::sim::Config;
using om::sim::Output;

const bool QUICK = std::getenv("OM_TEST_QUICK") != nullptr;
// rounding unit of the samples' scalar type (the simulator computes in double, stores om_real)
const double EPS_R = static_cast<double>(OM_REAL_EPS);
const double PI = 3.14159265358979323846;

Eigen::Vector3d V(const om_vec3 &v)
{
    return Eigen::Vector3d(static_cast<double>(v.x), static_cast<double>(v.y), static_cast<double>(v.z));
}
Eigen::Quaterniond Q(const om_quat &q)
{
    return Eigen::Quaterniond(static_cast<double>(q.w), static_cast<double>(q.x), static_cast<double>(q.y),
                              static_cast<double>(q.z));
}
double qangle(const Eigen::Quaterniond &a, const Eigen::Quaterniond &b)
{
    // atan2 form: precise for small angles too (acos near 1 would floor at ~3e-8 rad)
    Eigen::Quaterniond d = a.normalized().conjugate() * b.normalized();
    return 2.0 * std::atan2(d.vec().norm(), std::fabs(d.w()));
}

Output run(Config c)
{
    Output o;
    std::string err;
    if (!om::sim::simulate(c, o, err)) std::printf("  simulate failed: %s\n", err.c_str());
    return o;
}

Config quiet_spec(const char *traj, double seconds, double rate)
{
    Config c;
    c.trajectory = traj;
    c.seconds = seconds;
    c.rate_hz = rate;
    c.override_spec = true;
    om::sim::preset("ideal", c.spec);
    return c;
}

// Sample std of the white noise matches the spec: with N iid normal values the relative
// standard error of the sample std is 1/sqrt(2(N-1)); we accept 5 of those (a false alarm
// probability below 1e-6 per check).
void test_sim_white_noise_std_matches_spec()
{
    const double rate = 100;
    Config c = quiet_spec("rest", QUICK ? 60 : 200, rate);
    c.spec.gyro.noise_density = 1.22e-4;  // density form
    c.spec.acc.noise_std = 0.02;          // per-sample form (Table 1)
    c.spec.mag.noise_density = 0.03;
    Output o = run(c);
    OM_CHECK(!o.samples.empty());
    if (o.samples.empty()) return;
    const om_quat q0 = o.truth_ned[0];
    const Eigen::Matrix3d Rt = Q(q0).toRotationMatrix().transpose();
    const Eigen::Vector3d f0 = Rt * Eigen::Vector3d(0, 0, -static_cast<double>(OM_GRAVITY_M_S2));
    const Eigen::Vector3d m0 = Rt * Eigen::Vector3d(o.field_ned[0], o.field_ned[1], o.field_ned[2]);
    double sg = 0, sa = 0, sm = 0, mg = 0;
    const double N = 3.0 * static_cast<double>(o.samples.size());
    for (const auto &s : o.samples) {
        Eigen::Vector3d g = V(s.gyro_rad_s), a = V(s.acc_m_s2) - f0, m = V(s.mag_ut) - m0;
        sg += g.squaredNorm();
        sa += a.squaredNorm();
        sm += m.squaredNorm();
        mg += g.sum();
    }
    const double rel = 5.0 / std::sqrt(2.0 * (N - 1));
    const double eg = 1.22e-4 * std::sqrt(rate), ea = 0.02, em = 0.03 * std::sqrt(rate);
    OM_CHECK_NEAR(std::sqrt(sg / N) / eg, 1.0, rel);
    OM_CHECK_NEAR(std::sqrt(sa / N) / ea, 1.0, rel);
    OM_CHECK_NEAR(std::sqrt(sm / N) / em, 1.0, rel);
    // zero mean: |mean| <= 5 sigma / sqrt(N)
    OM_CHECK_LE(std::fabs(mg / N), 5.0 * eg / std::sqrt(N));
    // the helper agrees
    OM_CHECK_NEAR(om::sim::noise_std_per_sample(c.spec.gyro, rate), eg, 1e-15);
    OM_CHECK_NEAR(om::sim::noise_std_per_sample(c.spec.acc, rate), ea, 1e-15);
}

// Bias random walk: over T seconds each axis's bias moves by N(0, rw^2 T). Over M seeds x 3
// axes the sample variance of beta(T) - beta(0) has relative standard error sqrt(2/(3M));
// we accept 5 of those. The per-step increments' std (one run, many steps) is checked too.
void test_sim_bias_random_walk_grows_as_spec()
{
    const double rw = 1e-3, T = 100, rate = 10;
    const int M = QUICK ? 120 : 300;
    double s2 = 0, s2a = 0, s2m = 0;
    for (int k = 0; k < M; k++) {
        Config c = quiet_spec("rest", T, rate);
        c.seed = static_cast<uint64_t>(1000 + k);
        c.spec.gyro.bias_rw = rw;
        c.spec.acc.bias_rw = 2 * rw;
        c.spec.mag.bias_rw = 3 * rw;
        Output o = run(c);
        if (o.samples.empty()) return;
        size_t n = o.samples.size() - 1;
        double Te = static_cast<double>(n) / rate;  // walk steps from sample 0 to n
        s2 += (V(o.gyro_bias[n]) - V(o.gyro_bias[0])).squaredNorm() / (rw * rw * Te);
        s2a += (V(o.acc_bias[n]) - V(o.acc_bias[0])).squaredNorm() / (4 * rw * rw * Te);
        s2m += (V(o.mag_bias[n]) - V(o.mag_bias[0])).squaredNorm() / (9 * rw * rw * Te);
        if (k == 0) {
            // increments: n*3 values, std rw*sqrt(dt)
            double si = 0;
            for (size_t i = 1; i <= n; i++) si += (V(o.gyro_bias[i]) - V(o.gyro_bias[i - 1])).squaredNorm();
            double ratio = std::sqrt(si / (3.0 * static_cast<double>(n))) / (rw * std::sqrt(1.0 / rate));
            OM_CHECK_NEAR(ratio, 1.0, 5.0 / std::sqrt(2.0 * 3.0 * static_cast<double>(n)));
            // the gyro reading at rest is bias + (zero) noise: exactly the recorded bias
            double dmax = 0;
            for (size_t i = 0; i <= n; i++)
                dmax = std::max(dmax, (V(o.samples[i].gyro_rad_s) - V(o.gyro_bias[i])).norm());
            OM_CHECK_LE(dmax, 0.0);
        }
    }
    const double tol = 5.0 * std::sqrt(2.0 / (3.0 * M));
    OM_CHECK_NEAR(s2 / (3.0 * M), 1.0, tol);
    OM_CHECK_NEAR(s2a / (3.0 * M), 1.0, tol);
    OM_CHECK_NEAR(s2m / (3.0 * M), 1.0, tol);
}

// With no noise the truth is the exact product of exp(omega_k dt / 2) over the gyro samples
// (rate held over the preceding interval). Integrating the stored (om_real-rounded) gyro in
// double must then reproduce the truth up to: the rounding of each rate (relative EPS_R, so
// an attitude error <= EPS_R |omega| dt per step, summed) plus the rounding of the stored
// truth quaternions (a few EPS_R). Worst-case bound, no statistics.
void test_sim_gyro_integration_reproduces_truth()
{
    for (const char *traj : {"fast", "mixed"}) {
        Config c = quiet_spec(traj, QUICK ? 20 : 60, 100);
        c.seed = 7;
        Output o = run(c);
        if (o.samples.empty()) return;
        Eigen::Quaterniond q = Q(o.truth_ned[0]).normalized();
        double dt = 1.0 / c.rate_hz, bound = 8 * EPS_R, worst = 0, turned = 0;
        for (size_t k = 1; k < o.samples.size(); k++) {
            Eigen::Vector3d w = V(o.samples[k].gyro_rad_s);
            double a = w.norm() * dt;
            if (a > 0) q = q * Eigen::Quaterniond(Eigen::AngleAxisd(a, w / w.norm()));
            q.normalize();
            bound += 2 * EPS_R * a + 1e-15;
            turned += a;
            worst = std::max(worst, qangle(q, Q(o.truth_ned[k])) - bound);
        }
        OM_CHECK_LE(worst, 0.0);
        OM_CHECK(turned > 10.0);  // the trajectory really rotates (the test could fail)
    }
}

// At rest the accelerometer reads the specific force: +g along up, i.e. R a = (0, 0, -g) in
// NED; |a| = g. Ideal sensor, so only om_real rounding (a few EPS_R * g).
void test_sim_accelerometer_at_rest_reads_g_up()
{
    Config c = quiet_spec("rest", 5, 100);
    Output o = run(c);
    if (o.samples.empty()) return;
    const double g = static_cast<double>(OM_GRAVITY_M_S2);
    double worst = 0;
    for (size_t k = 0; k < o.samples.size(); k++) {
        Eigen::Vector3d up = Q(o.truth_ned[k]).toRotationMatrix() * V(o.samples[k].acc_m_s2);
        worst = std::max(worst, (up - Eigen::Vector3d(0, 0, -g)).norm());
        OM_CHECK(o.moving[k] == 0);
    }
    OM_CHECK_LE(worst, 8 * EPS_R * g);
    // ENU: the same reading rotated by the ENU reference points to +z (up)
    om::Log l = om::sim::to_log(o, OM_FRAME_ENU);
    Eigen::Vector3d up_enu = Q(l.ref[0]).toRotationMatrix() * V(o.samples[0].acc_m_s2);
    OM_CHECK_NEAR(up_enu.z(), g, 8 * EPS_R * g);
}

// Linear acceleration is where the flag says: |a| = g exactly off the bursts, and differs
// from g by metres per second squared on them.
void test_sim_translation_bursts_flagged()
{
    Config c = quiet_spec("translation", 30, 100);
    Output o = run(c);
    if (o.samples.empty()) return;
    const double g = static_cast<double>(OM_GRAVITY_M_S2);
    double off_worst = 0, on_max = 0;
    long on = 0;
    for (size_t k = 0; k < o.samples.size(); k++) {
        double d = std::fabs(V(o.samples[k].acc_m_s2).norm() - g);
        if (o.acc_disturbed[k]) {
            on++;
            on_max = std::max(on_max, d);
            OM_CHECK(o.moving[k] == 1);
        } else {
            off_worst = std::max(off_worst, d);
        }
    }
    OM_CHECK_LE(off_worst, 8 * EPS_R * g);
    OM_CHECK(on > 100);
    OM_CHECK(on_max > 1.0);
}

// The magnetometer reads the earth field (|B|, dip) in the sensor frame: the angle between
// the field and down (-a) is 90 deg - dip. Off the disturbance segments exactly; on them not.
void test_sim_mag_dip_and_magnitude()
{
    for (const char *traj : {"smooth", "magdist"}) {
        Config c = quiet_spec(traj, 60, 100);
        c.spec.field_ut = 48;
        c.spec.dip_deg = 64;
        Output o = run(c);
        if (o.samples.empty()) return;
        double worst_b = 0, worst_dip = 0, dist_max = 0;
        long dist = 0;
        for (size_t k = 0; k < o.samples.size(); k++) {
            Eigen::Vector3d m = V(o.samples[k].mag_ut), down = -V(o.samples[k].acc_m_s2).normalized();
            double dip = std::asin(std::max(-1.0, std::min(1.0, m.normalized().dot(down)))) * 180 / PI;
            if (o.mag_disturbed[k]) {
                dist++;
                dist_max = std::max(dist_max, std::fabs(m.norm() - 48));
            } else {
                worst_b = std::max(worst_b, std::fabs(m.norm() - 48));
                worst_dip = std::max(worst_dip, std::fabs(dip - 64));
            }
        }
        // rounding: |m| to 4 EPS_R relative; the dip through two normalisations, a few EPS_R
        // rad (asin near 64 deg has slope 1/cos(64) ~ 2.3) -> 1e-4 deg covers float.
        OM_CHECK_LE(worst_b, 8 * EPS_R * 48);
        OM_CHECK_LE(worst_dip, 50 * EPS_R * 180 / PI * 2.3 + 1e-9);
        if (std::string(traj) == "magdist") {
            OM_CHECK(dist > 200);
            OM_CHECK(dist_max > 10);
        } else {
            OM_CHECK(dist == 0);
        }
    }
}

// The heavy-tailed bursts are heavy-tailed: the largest disturbance is many times the median
// one (Student-t, nu = 2: P(|d| > x) ~ 1/x^2; with ~1000 hits the max is ~30x the median),
// where a Gaussian disturbance would stay within ~3x.
void test_sim_magheavy_is_heavy_tailed()
{
    Config c = quiet_spec("magheavy", 60, 100);
    Output o = run(c);
    if (o.samples.empty()) return;
    std::vector<double> d;
    Eigen::Vector3d mn(o.field_ned[0], o.field_ned[1], o.field_ned[2]);
    for (size_t k = 0; k < o.samples.size(); k++) {
        if (!o.mag_disturbed[k]) continue;
        Eigen::Vector3d clean = Q(o.truth_ned[k]).toRotationMatrix().transpose() * mn;
        d.push_back((V(o.samples[k].mag_ut) - clean).norm());
    }
    OM_CHECK(d.size() > 300);
    if (d.size() < 10) return;
    std::sort(d.begin(), d.end());
    double med = d[d.size() / 2], mx = d.back();
    OM_CHECK(mx > 10 * med);
    OM_CHECK(mx <= 10 * 50 * (1 + 1e-6));  // capped at 10 |B|
}

// Same seed => bit-identical output; another seed => another trajectory; another preset with
// the same seed => the same truth (only the sensor errors change).
void test_sim_deterministic_by_seed()
{
    Config c;
    c.preset = "consumer";
    c.trajectory = "mixed";
    c.seconds = 20;
    c.rate_hz = 100;
    c.seed = 42;
    Output a = run(c), b = run(c);
    if (a.samples.empty() || b.samples.empty()) return;
    bool same = a.samples.size() == b.samples.size();
    for (size_t k = 0; same && k < a.samples.size(); k++) {
        const om_imu_sample &x = a.samples[k], &y = b.samples[k];
        same = x.t_us == y.t_us && x.gyro_rad_s.x == y.gyro_rad_s.x && x.acc_m_s2.y == y.acc_m_s2.y &&
               x.mag_ut.z == y.mag_ut.z && a.truth_ned[k].w == b.truth_ned[k].w && a.moving[k] == b.moving[k];
    }
    OM_CHECK(same);
    Config c2 = c;
    c2.seed = 43;
    Output d = run(c2);
    OM_CHECK(qangle(Q(a.truth_ned.back()), Q(d.truth_ned.back())) > 1e-3);
    Config c3 = c;
    c3.preset = "strong";
    Output e = run(c3);
    long differ = 0;
    for (size_t k = 0; k < a.samples.size(); k++) {
        const om_quat &x = a.truth_ned[k], &y = e.truth_ned[k];
        differ += !(x.w == y.w && x.x == y.x && x.y == y.y && x.z == y.z);
    }
    OM_CHECK(differ == 0);
    OM_CHECK((V(a.samples[500].gyro_rad_s) - V(e.samples[500].gyro_rad_s)).norm() > 1e-4);
}

// Error model (paper eq. 1): with noise and bias walk off, K (raw - b) from the recorded K, b
// equals the ideal reading of the same seed. Tolerance: both sides are om_real-rounded, the
// product K (raw - b) adds about 3 EPS_R |K| (|raw| + |b|) -> 16 EPS_R (|x| + |b|).
void test_sim_error_model_recovers_ideal_reading()
{
    Config ce;
    ce.preset = "uncal";
    om::sim::preset("uncal", ce.spec);
    for (om::sim::SensorErr *e : {&ce.spec.gyro, &ce.spec.acc, &ce.spec.mag}) {
        e->noise_density = 0;
        e->noise_std = 0;
        e->bias_rw = 0;
    }
    ce.override_spec = true;
    ce.trajectory = "smooth";
    ce.seconds = 20;
    ce.seed = 5;
    Config ci = quiet_spec("smooth", 20, 100);
    ci.seed = 5;
    Output oe = run(ce), oi = run(ci);
    if (oe.samples.empty() || oi.samples.empty()) return;
    auto mat = [](const double m[3][3]) {
        Eigen::Matrix3d r;
        for (int i = 0; i < 3; i++)
            for (int j = 0; j < 3; j++) r(i, j) = m[i][j];
        return r;
    };
    const Eigen::Matrix3d Kg = mat(oe.gyro_K), Ka = mat(oe.acc_K), Km = mat(oe.mag_K);
    const Eigen::Vector3d bg(oe.gyro_b0[0], oe.gyro_b0[1], oe.gyro_b0[2]), ba(oe.acc_b[0], oe.acc_b[1], oe.acc_b[2]),
        bm(oe.mag_b[0], oe.mag_b[1], oe.mag_b[2]);
    // the errors are really there (else this test could not fail)
    OM_CHECK((Km - Eigen::Matrix3d::Identity()).norm() > 0.05);
    OM_CHECK(bm.norm() > 10);
    OM_CHECK((Kg - Eigen::Matrix3d::Identity()).norm() > 0.01);
    double wg = 0, wa = 0, wm = 0, raw_dev = 0;
    for (size_t k = 0; k < oe.samples.size(); k++) {
        Eigen::Vector3d g = Kg * (V(oe.samples[k].gyro_rad_s) - bg) - V(oi.samples[k].gyro_rad_s);
        Eigen::Vector3d a = Ka * (V(oe.samples[k].acc_m_s2) - ba) - V(oi.samples[k].acc_m_s2);
        Eigen::Vector3d m = Km * (V(oe.samples[k].mag_ut) - bm) - V(oi.samples[k].mag_ut);
        wg = std::max(wg, g.norm() / (16 * EPS_R * (V(oi.samples[k].gyro_rad_s).norm() + bg.norm()) + 1e-300));
        wa = std::max(wa, a.norm() / (16 * EPS_R * (V(oi.samples[k].acc_m_s2).norm() + ba.norm())));
        wm = std::max(wm, m.norm() / (16 * EPS_R * (V(oi.samples[k].mag_ut).norm() + bm.norm())));
        raw_dev = std::max(raw_dev, (V(oe.samples[k].mag_ut) - V(oi.samples[k].mag_ut)).norm());
    }
    OM_CHECK_LE(wg, 1.0);
    OM_CHECK_LE(wa, 1.0);
    OM_CHECK_LE(wm, 1.0);
    OM_CHECK(raw_dev > 10);
    // --no-errors: K = I, b = the initial bias only (no hard iron)
    Config cn = ce;
    cn.apply_sensor_errors = false;
    Output on = run(cn);
    if (on.samples.empty()) return;
    OM_CHECK_LE(std::fabs(on.mag_K[0][1]) + std::fabs(on.mag_K[1][1] - 1) + std::fabs(on.gyro_K[2][2] - 1), 0.0);
    OM_CHECK_LE(Eigen::Vector3d(on.mag_b[0], on.mag_b[1], on.mag_b[2]).norm(), 0.0);  // uncal mag b0 = 0
}

// write_log_csv + read_log: same rows, timestamps to the microsecond, values to 9
// significant digits (exact for float; 5e-9 relative for double), the ref in the chosen frame.
void test_sim_log_round_trip()
{
    Config c;
    c.preset = "consumer";
    c.trajectory = "mixed";
    c.seconds = 10;
    c.rate_hz = 285.714;
    c.seed = 3;
    Output o = run(c);
    if (o.samples.empty()) return;
    for (om_frame fr : {OM_FRAME_ENU, OM_FRAME_NED}) {
        std::string path = std::string("/tmp/om_test_sim_") + std::to_string(static_cast<int>(fr)) + "_" +
                           std::to_string(static_cast<long>(std::rand())) + ".csv";
        std::string err;
        OM_CHECK(om::sim::write_log_csv(o, fr, path, err));
        om::Log l;
        bool ok = om::read_log(path, l, err);
        if (!ok) std::printf("  read_log: %s\n", err.c_str());
        OM_CHECK(ok);
        std::remove(path.c_str());
        if (!ok) return;
        om::Log m = om::sim::to_log(o, fr);
        OM_CHECK(l.size() == o.samples.size() && m.size() == o.samples.size());
        OM_CHECK(l.has_mag_cols && l.has_ref_cols && l.has_moving_col);
        if (l.size() != o.samples.size()) return;
        double wv = 0, wq = 0;
        long bad_t = 0, bad_mv = 0;
        auto rel = [](const om_vec3 &a, const om_vec3 &b) {
            return (V(a) - V(b)).norm() / (V(b).norm() + 1e-30);
        };
        for (size_t k = 0; k < l.size(); k++) {
            bad_t += l.samples[k].t_us != o.samples[k].t_us;
            bad_mv += l.moving[k] != static_cast<int8_t>(o.moving[k]) || m.moving[k] != l.moving[k];
            wv = std::max(wv, rel(l.samples[k].gyro_rad_s, o.samples[k].gyro_rad_s));
            wv = std::max(wv, rel(l.samples[k].acc_m_s2, o.samples[k].acc_m_s2));
            wv = std::max(wv, rel(l.samples[k].mag_ut, o.samples[k].mag_ut));
            wq = std::max(wq, qangle(Q(l.ref[k]), Q(m.ref[k])));
            OM_CHECK(l.ref_valid[k]);
        }
        OM_CHECK(bad_t == 0);
        OM_CHECK(bad_mv == 0);
        OM_CHECK_LE(wv, 1e-8);  // 9 digits: <= 5e-9 relative per component
        OM_CHECK_LE(wq, 1e-7);  // 9-digit components: angle <= ~2e-8 rad
        // the frame: ENU and NED refs differ by the fixed NED->ENU turn (180 deg)
        Eigen::Quaterniond r0 = Q(l.ref[0]), t0 = Q(o.truth_ned[0]);
        OM_CHECK_NEAR(qangle(r0, t0), fr == OM_FRAME_NED ? 0.0 : PI, 1e-3);
    }
}

// Multi-rate output: mag every 4th, acc every 2nd sample; the has bits survive the CSV
// (empty fields) and read_log gives them back.
void test_sim_multirate_round_trip()
{
    Config c = quiet_spec("smooth", 5, 100);
    c.mag_every = 4;
    c.acc_every = 2;
    Output o = run(c);
    if (o.samples.empty()) return;
    long bad = 0;
    for (size_t k = 0; k < o.samples.size(); k++) {
        unsigned want = OM_HAS_GYRO | (k % 2 == 0 ? OM_HAS_ACC : 0u) | (k % 4 == 0 ? OM_HAS_MAG : 0u);
        bad += o.samples[k].has != want;
    }
    OM_CHECK(bad == 0);
    std::string path = "/tmp/om_test_sim_mr_" + std::to_string(static_cast<long>(std::rand())) + ".csv", err;
    OM_CHECK(om::sim::write_log_csv(o, OM_FRAME_ENU, path, err));
    om::Log l;
    bool ok = om::read_log(path, l, err);
    if (!ok) std::printf("  read_log: %s\n", err.c_str());
    std::remove(path.c_str());
    OM_CHECK(ok && l.size() == o.samples.size());
    if (!ok || l.size() != o.samples.size()) return;
    long bad_has = 0;
    for (size_t k = 0; k < l.size(); k++) bad_has += l.samples[k].has != o.samples[k].has;
    OM_CHECK(bad_has == 0);
    c.mag_every = 0;
    OM_CHECK(!om::sim::simulate(c, o, err));
}

// A log as a spreadsheet or another logger writes it: a UTF-8 byte order mark, CRLF line
// ends, the columns in another order with one more, blanks around fields, "NaN" for a missing
// magnetometer reading. read_log takes the values by name; then a bad row names its line.
void test_sim_log_reads_exported_csv()
{
    std::string path = "/tmp/om_test_sim_bom_" + std::to_string(static_cast<long>(std::rand())) + ".csv", err;
    const std::string text = "\xEF\xBB\xBFmz,t,gz,gy,gx,note,az,ay,ax,mx,my\r\n"
                             "-40.5, 0.000 ,0.3,0.2,0.1,a,9.8,0.5,0.25,20,1\r\n"
                             "NaN,0.01,0.6,0.5,0.4,b,9.7,0.4,0.35,NaN,NaN\r\n";
    OM_CHECK(write_file(path, text));
    om::Log l;
    bool ok = om::read_log(path, l, err);
    if (!ok) std::printf("  read_log: %s\n", err.c_str());
    OM_CHECK(ok && l.size() == 2 && l.has_mag_cols);
    if (ok && l.size() == 2) {
        const om_imu_sample &a = l.samples[0], &b = l.samples[1];
        OM_CHECK(a.has == (OM_HAS_GYRO | OM_HAS_ACC | OM_HAS_MAG));
        OM_CHECK(b.has == (OM_HAS_GYRO | OM_HAS_ACC)); // NaN: no magnetometer reading in that row
        OM_CHECK_NEAR(a.gyro_rad_s.x, 0.1, 1e-6);
        OM_CHECK_NEAR(a.gyro_rad_s.z, 0.3, 1e-6);
        OM_CHECK_NEAR(a.acc_m_s2.x, 0.25, 1e-6);
        OM_CHECK_NEAR(a.acc_m_s2.z, 9.8, 1e-5);
        OM_CHECK_NEAR(a.mag_ut.x, 20.0, 1e-5);
        OM_CHECK_NEAR(a.mag_ut.z, -40.5, 1e-5);
        OM_CHECK(b.t_us == 10000u);
    }
    // a gyro field that is not a number, on the file's fourth line
    OM_CHECK(write_file(path, text + "-40,0.02,x,0,0,c,9.8,0,0,20,1\r\n"));
    ok = om::read_log(path, l, err);
    OM_CHECK(!ok && err.compare(0, path.size() + 3, path + ":4:") == 0);
    if (ok || err.compare(0, path.size() + 3, path + ":4:") != 0) std::printf("  error was: %s\n", err.c_str());
    // a spreadsheet in a locale whose list separator is ';': said so, not "missing column 't'"
    OM_CHECK(write_file(path, "t;gx;gy;gz;ax;ay;az\n0;0;0;0;0;0;9.8\n"));
    ok = om::read_log(path, l, err);
    std::remove(path.c_str());
    OM_CHECK(!ok && err.find(":1: ") != std::string::npos && err.find("';'") != std::string::npos);
    // a directory given for the log: it cannot be opened (not "empty file")
    ok = om::read_log("/tmp", l, err);
    OM_CHECK(!ok && err.find("cannot open") != std::string::npos);
}

// The CLI writes what simulate() produces (ENU ref by default), when the binary is known.
void test_sim_cli_matches_library()
{
    const char *bin = std::getenv("OM_BIN");
    if (!bin) OM_SKIP("OM_BIN not set");
    std::string path = "/tmp/om_test_sim_cli_" + std::to_string(static_cast<long>(std::rand())) + ".csv";
    std::string cmd = std::string(bin) +
                      " sim --preset consumer --trajectory fast --seconds 5 --rate 200 --seed 1 --out " + path;
    OM_CHECK(std::system(cmd.c_str()) == 0);
    om::Log l;
    std::string err;
    bool ok = om::read_log(path, l, err);
    std::remove(path.c_str());
    OM_CHECK(ok);
    if (!ok) return;
    Config c;
    c.preset = "consumer";
    c.trajectory = "fast";
    c.seconds = 5;
    c.rate_hz = 200;
    c.seed = 1;
    Output o = run(c);
    om::Log m = om::sim::to_log(o, OM_FRAME_ENU);
    OM_CHECK(l.size() == m.size());
    if (l.size() != m.size()) return;
    double wq = 0;
    for (size_t k = 0; k < l.size(); k++) wq = std::max(wq, qangle(Q(l.ref[k]), Q(m.ref[k])));
    OM_CHECK_LE(wq, 1e-7);
    // bad arguments: non-zero exit
    OM_CHECK(std::system((std::string(bin) + " sim --preset nope --out /dev/null 2>/dev/null").c_str()) != 0);
    OM_CHECK(std::system((std::string(bin) + " sim --trajectory nope --out /dev/null 2>/dev/null").c_str()) != 0);
    OM_CHECK(std::system((std::string(bin) + " sim --seconds -1 --out /dev/null 2>/dev/null").c_str()) != 0);
}

// `fuse` on a log slower than the filter's max_dt: every step is refused and the output
// frozen; the rows are written (exit 0) and stderr says how many samples were refused. A log at
// the filter's rate gives no warning.
void test_sim_cli_fuse_warns_of_refused_samples()
{
    const char *bin = std::getenv("OM_BIN");
    if (!bin) OM_SKIP("OM_BIN not set");
    std::string base = "/tmp/om_test_sim_refused_" + std::to_string(static_cast<long>(std::rand())), err;
    const double rates[2] = {3.0, 100.0}; // 0.33 s steps: above request's max_dt (0.25 s)
    for (int k = 0; k < 2; k++) {
        Output o = run(quiet_spec("smooth", 10, rates[k]));
        std::string log = base + ".csv", out = base + ".out", msg = base + ".err";
        OM_CHECK(om::sim::write_log_csv(o, OM_FRAME_ENU, log, err));
        std::string cmd = std::string(bin) + " fuse --filter request --in " + log + " --out " + out + " 2>" + msg;
        OM_CHECK(std::system(cmd.c_str()) == 0);
        std::string text = read_file(msg);
        bool warned = text.find("refused") != std::string::npos;
        OM_CHECK(warned == (k == 0));
        if (warned != (k == 0)) std::printf("  %.0f Hz: stderr was '%s'\n", rates[k], text.c_str());
        std::remove(log.c_str());
        std::remove(out.c_str());
        std::remove(msg.c_str());
    }
}

// moving = 1 exactly while the body turns or translates: the 1 s initial rest is 0, the
// smooth trajectory is 1 afterwards, and the mixed trajectory has rest segments in between
// where the gyro (ideal) reads exactly zero.
void test_sim_moving_flag_follows_motion()
{
    Config c = quiet_spec("smooth", 10, 100);
    Output o = run(c);
    if (o.samples.empty()) return;
    long bad = 0;
    for (size_t k = 0; k < o.samples.size(); k++) bad += o.moving[k] != (o.t[k] > 1.0 ? 1 : 0);
    OM_CHECK(bad == 0);
    Config m = quiet_spec("mixed", 60, 100);
    Output p = run(m);
    if (p.samples.empty()) return;
    long rest_after_start = 0, bad_rest = 0;
    for (size_t k = 0; k < p.samples.size(); k++) {
        if (p.moving[k] == 0 && p.t[k] > 2.0) {
            rest_after_start++;
            bad_rest += V(p.samples[k].gyro_rad_s).norm() != 0.0;
        }
    }
    OM_CHECK(rest_after_start > 100);
    OM_CHECK(bad_rest == 0);
}

void test_sim_rejects_bad_config()
{
    Output o;
    std::string err;
    Config c;
    c.preset = "nope";
    OM_CHECK(!om::sim::simulate(c, o, err) && !err.empty());
    c = Config();
    c.trajectory = "nope";
    OM_CHECK(!om::sim::simulate(c, o, err));
    c = Config();
    c.rate_hz = 0;
    OM_CHECK(!om::sim::simulate(c, o, err));
    c = Config();
    c.seconds = std::nan("");
    OM_CHECK(!om::sim::simulate(c, o, err));
    // every listed preset and trajectory works
    for (const auto &p : om::sim::preset_names())
        for (const auto &t : om::sim::trajectory_names()) {
            c = Config();
            c.preset = p;
            c.trajectory = t;
            c.seconds = 3;
            c.rate_hz = 50;
            OM_CHECK(om::sim::simulate(c, o, err) && o.samples.size() == 150);
        }
}

}  // namespace

int main()
{
    OM_RUN(test_sim_white_noise_std_matches_spec);
    OM_RUN(test_sim_bias_random_walk_grows_as_spec);
    OM_RUN(test_sim_gyro_integration_reproduces_truth);
    OM_RUN(test_sim_accelerometer_at_rest_reads_g_up);
    OM_RUN(test_sim_translation_bursts_flagged);
    OM_RUN(test_sim_mag_dip_and_magnitude);
    OM_RUN(test_sim_magheavy_is_heavy_tailed);
    OM_RUN(test_sim_deterministic_by_seed);
    OM_RUN(test_sim_error_model_recovers_ideal_reading);
    OM_RUN(test_sim_log_round_trip);
    OM_RUN(test_sim_multirate_round_trip);
    OM_RUN(test_sim_log_reads_exported_csv);
    OM_RUN(test_sim_cli_matches_library);
    OM_RUN(test_sim_cli_fuse_warns_of_refused_samples);
    OM_RUN(test_sim_moving_flag_follows_motion);
    OM_RUN(test_sim_rejects_bad_config);
    OM_TEST_END("test_sim");
}
