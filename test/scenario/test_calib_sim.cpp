// test_calib_sim.cpp - every calibration recovers the simulator's true correction: across
// random error sets (+-5 % scale, 2 deg misalignment, 1 % cross-axis, hard iron 80 uT > the
// 50 uT field), after correction the residual of |a| against g, of |m| against its mean and
// of the gyro rate against the truth is within 5 % of the floor that the true parameters give
// (noise alone). Also: the library om_magcal and the host Eigen solver agree on the same data,
// and om_magonline lets a filter fed an uncalibrated magnetometer recover its heading.
#include <Eigen/Dense>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <string>
#include <vector>

#include "calib/calib.hpp"
#include "calib/calsim.hpp"
#include "filters/filter.hpp"
extern "C" {
#include "om_test.h"
#include "openmotion/om_magonline.h"
#include "openmotion/om_rest.h"
}

namespace {

using om::calsim::Proc;

double dd(om_real v) { return static_cast<double>(v); }

// |corrected| residual statistics: RMS of (|K(raw-b)| - target) or, target < 0, the relative
// std of |K(raw-b)| about its mean (scale-free: the mag's K is fitted up to the field scale)
struct Corr {
    double K[3][3], b[3];
};
Corr from_cal(const om_calib_sensor &c)
{
    Corr r;
    for (int i = 0; i < 3; i++) {
        r.b[i] = dd(c.b[i]);
        for (int j = 0; j < 3; j++) r.K[i][j] = dd(c.K[i][j]);
    }
    return r;
}
Corr from_truth(const double K[3][3], const double b[3])
{
    Corr r;
    for (int i = 0; i < 3; i++) {
        r.b[i] = b[i];
        for (int j = 0; j < 3; j++) r.K[i][j] = K[i][j];
    }
    return r;
}
void apply(const Corr &c, const om_vec3 &v, double y[3])
{
    double d[3] = {dd(v.x) - c.b[0], dd(v.y) - c.b[1], dd(v.z) - c.b[2]};
    for (int i = 0; i < 3; i++) y[i] = c.K[i][0] * d[0] + c.K[i][1] * d[1] + c.K[i][2] * d[2];
}

double acc_resid(const Proc &p, const Corr &c)
{
    double s = 0;
    long n = 0;
    for (size_t i = 0; i < p.log.size(); i++) {
        if (!p.rest[i]) continue;
        double y[3];
        apply(c, p.log.samples[i].acc_m_s2, y);
        double e = std::sqrt(y[0] * y[0] + y[1] * y[1] + y[2] * y[2]) - static_cast<double>(OM_GRAVITY_M_S2);
        s += e * e;
        n++;
    }
    return std::sqrt(s / static_cast<double>(n));
}

double gyro_resid(const Proc &p, const Corr &c)
{
    double s = 0;
    for (size_t i = 0; i < p.log.size(); i++) {
        double y[3];
        apply(c, p.log.samples[i].gyro_rad_s, y);
        double e0 = y[0] - dd(p.gyro_true[i].x), e1 = y[1] - dd(p.gyro_true[i].y), e2 = y[2] - dd(p.gyro_true[i].z);
        s += e0 * e0 + e1 * e1 + e2 * e2;
    }
    return std::sqrt(s / static_cast<double>(p.log.size()));
}

double mag_rel_std(const Proc &p, const Corr &c)
{
    std::vector<double> m;
    double mean = 0;
    for (size_t i = 0; i < p.log.size(); i++) {
        double y[3];
        apply(c, p.log.samples[i].mag_ut, y);
        m.push_back(std::sqrt(y[0] * y[0] + y[1] * y[1] + y[2] * y[2]));
        mean += m.back();
    }
    mean /= static_cast<double>(m.size());
    double s = 0;
    for (double v : m) s += (v - mean) * (v - mean);
    return std::sqrt(s / static_cast<double>(m.size())) / mean;
}

bool quick() { return std::getenv("OM_TEST_QUICK") != nullptr; }
std::vector<uint64_t> seeds()
{
    if (quick()) return {11, 12};
    return {11, 12, 13, 14, 15};
}

// The criterion of issue 5: residual <= 1.05 x the true parameters' residual.
void test_acc_calibration_reaches_noise_floor()
{
    for (uint64_t seed : seeds()) {
        Proc p;
        std::string err;
        OM_CHECK(om::calsim::acc_procedure(om::calsim::error_spec("consumer"), seed, 24, 100, p, err));
        om_calib_sensor cal;
        om::Json e;
        std::vector<std::string> rep;
        bool ok = om::calib::calibrate_acc(p.log, om::calib::SegOptions(), cal, e, rep, err);
        OM_CHECK(ok);
        if (!ok) {
            std::printf("  acc seed %llu: %s\n", static_cast<unsigned long long>(seed), err.c_str());
            continue;
        }
        double floor_ = acc_resid(p, from_truth(p.truth.acc_K, p.truth.acc_b));
        double est = acc_resid(p, from_cal(cal));
        std::printf("  acc seed %llu: |a|-g rms %.5f m/s^2 (floor %.5f, ratio %.4f)\n",
                    static_cast<unsigned long long>(seed), est, floor_, est / floor_);
        OM_CHECK_LE(est, 1.05 * floor_);
        for (int i = 0; i < 3; i++) OM_CHECK_NEAR(cal.b[i], p.truth.acc_b[i], 0.01);
    }
}

void test_gyro_calibration_reaches_noise_floor()
{
    for (uint64_t seed : seeds()) {
        Proc p;
        std::string err;
        OM_CHECK(om::calsim::gyro_procedure(om::calsim::error_spec("consumer"), seed, 360, 100, p, err));
        om_calib_sensor cal;
        om::Json e;
        std::vector<std::string> rep;
        bool ok = om::calib::calibrate_gyro(p.log, om::calib::SegOptions(), 360, cal, e, rep, err);
        OM_CHECK(ok);
        if (!ok) {
            std::printf("  gyro seed %llu: %s\n", static_cast<unsigned long long>(seed), err.c_str());
            continue;
        }
        double floor_ = gyro_resid(p, from_truth(p.truth.gyro_K, p.truth.gyro_b0));
        double est = gyro_resid(p, from_cal(cal));
        double uncal[3][3] = {{1, 0, 0}, {0, 1, 0}, {0, 0, 1}}, zb[3] = {0, 0, 0};
        double raw = gyro_resid(p, from_truth(uncal, zb));
        std::printf("  gyro seed %llu: rate rms error %.6f rad/s (floor %.6f, ratio %.4f; uncalibrated %.4f)\n",
                    static_cast<unsigned long long>(seed), est, floor_, est / floor_, raw);
        OM_CHECK_LE(est, 1.05 * floor_);
        for (int i = 0; i < 3; i++)
            for (int j = 0; j < 3; j++) OM_CHECK_NEAR(cal.K[i][j], p.truth.gyro_K[i][j], 2e-3);
    }
}

void test_mag_calibration_reaches_noise_floor_and_lib_matches_host()
{
    for (uint64_t seed : seeds()) {
        Proc p;
        std::string err;
        OM_CHECK(om::calsim::mag_procedure(om::calsim::error_spec("consumer"), seed, quick() ? 60 : 90, 100, p, err));
        om_calib_sensor cal;
        om::Json e;
        std::vector<std::string> rep;
        bool ok = om::calib::calibrate_mag(p.log, 0.0, cal, e, rep, err);
        OM_CHECK(ok);
        if (!ok) {
            std::printf("  mag seed %llu: %s\n", static_cast<unsigned long long>(seed), err.c_str());
            continue;
        }
        double floor_ = mag_rel_std(p, from_truth(p.truth.mag_K, p.truth.mag_b));
        double est = mag_rel_std(p, from_cal(cal));
        std::printf("  mag seed %llu: |m| relative std %.5f (floor %.5f, ratio %.4f)\n",
                    static_cast<unsigned long long>(seed), est, floor_, est / floor_);
        OM_CHECK_LE(est, 1.05 * floor_);
        // library (om_real, static memory) on the same readings
        std::vector<om_vec3> raw;
        for (const auto &s : p.log.samples) raw.push_back(s.mag_ut);
        static om_magcal ws;
        om_magcal_config mc = OM_MAGCAL_CONFIG_DEFAULT;
        om_magcal_result lr;
        OM_CHECK(om_magcal_solve(&ws, &mc, raw.data(), raw.size(), &lr) == OM_OK);
        // agreement: float carries ~1e-7 relative; sums over 9000 samples in chunks and a
        // 9x9 solve with condition ~10 leave ~1e-5 of the field (50 uT): 2e-3 uT on b, 5e-5 on
        // K; the double build agrees to ~1e-9
        double tb = OM_REAL_IS_DOUBLE ? 1e-7 : 5e-3, tk = OM_REAL_IS_DOUBLE ? 1e-9 : 1e-4;
        double db = 0, dk = 0;
        for (int i = 0; i < 3; i++) {
            db = std::max(db, std::fabs(dd(lr.cal.b[i]) - dd(cal.b[i])));
            for (int j = 0; j < 3; j++) dk = std::max(dk, std::fabs(dd(lr.cal.K[i][j]) - dd(cal.K[i][j])));
        }
        std::printf("  mag seed %llu: library vs host: |db| %.2e uT, |dK| %.2e\n", static_cast<unsigned long long>(seed),
                    db, dk);
        OM_CHECK_LE(db, tb);
        OM_CHECK_LE(dk, tk);
    }
}

// heading RMS (deg) of a filter over [t0, end) of a simulated run, mag optionally transformed
struct RunOut {
    double heading_rms_deg = 0;
    double commit_t = -1;
};
RunOut run_filter(const om::sim::Output &o, const om_calib &cal_ag, int mag_mode, const om_calib_sensor *mag_true,
                  double t0)
{
    // mag_mode: 0 raw (uncalibrated), 1 true correction, 2 om_magonline from normal use
    om::FilterOptions fo;
    fo.frame = OM_FRAME_NED;
    fo.use_mag = true;
    std::string err;
    const om::FilterInfo *fi = om::find_filter("cgo");
    RunOut r;
    if (!fi) return r;
    auto f = fi->make(fo, err);
    static om_magonline mo;
    om_status st = om_magonline_init(&mo, nullptr);
    OM_CHECK(st == OM_OK);
    double s2 = 0;
    long n = 0;
    for (size_t i = 0; i < o.samples.size(); i++) {
        om_imu_sample s = o.samples[i];
        om_vec3 raw_mag = s.mag_ut;
        OM_CHECK(om_calib_apply(&cal_ag, &s) == OM_OK);  // acc + gyro calibrated in all runs
        s.mag_ut = raw_mag;
        if (mag_mode == 1) s.mag_ut = om_calib_sensor_apply(mag_true, raw_mag);
        if (mag_mode == 2) {
            st = om_magonline_update(&mo, raw_mag);
            (void)st;
            om_magonline_quality q;
            om_magonline_get_quality(&mo, &q);
            if (q.committed && r.commit_t < 0) r.commit_t = o.t[i];
            st = om_magonline_apply(&mo, &s);
        }
        (void)f->update(s);
        if (o.t[i] >= t0) {
            om_broad_err e = om_metric_broad(f->quat(), o.truth_ned[i]);
            s2 += dd(e.heading_rad) * dd(e.heading_rad);
            n++;
        }
    }
    r.heading_rms_deg = std::sqrt(s2 / static_cast<double>(std::max(1L, n))) * 180.0 / M_PI;
    return r;
}

void test_online_mag_calibration_restores_heading()
{
    if (!om::find_filter("cgo")) OM_SKIP("filter cgo not registered");
    double worst_ratio = 0;
    for (uint64_t seed : seeds()) {
        om::sim::Config c;
        c.trajectory = "smooth";
        c.seconds = quick() ? 120 : 180;
        c.rate_hz = 100;
        c.seed = seed;
        c.override_spec = true;
        c.spec = om::calsim::error_spec("consumer");
        om::sim::Output o;
        std::string err;
        OM_CHECK(om::sim::simulate(c, o, err));
        om_calib cal = OM_CALIB_IDENTITY;
        om_calib_sensor mt;
        for (int i = 0; i < 3; i++) {
            cal.acc.b[i] = static_cast<om_real>(o.acc_b[i]);
            cal.gyro.b[i] = static_cast<om_real>(o.gyro_b0[i]);
            mt.b[i] = static_cast<om_real>(o.mag_b[i]);
            for (int j = 0; j < 3; j++) {
                cal.acc.K[i][j] = static_cast<om_real>(o.acc_K[i][j]);
                cal.gyro.K[i][j] = static_cast<om_real>(o.gyro_K[i][j]);
                mt.K[i][j] = static_cast<om_real>(o.mag_K[i][j]);
            }
        }
        // the rotation part of the true mag K (polar decomposition K = R P): |m| cannot observe
        // it, so no magnitude-based calibration (batch or online) can remove it
        Eigen::Matrix3d Km;
        for (int i = 0; i < 3; i++)
            for (int j = 0; j < 3; j++) Km(i, j) = o.mag_K[i][j];
        Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> es(Km.transpose() * Km);
        Eigen::Matrix3d P = es.eigenvectors() * es.eigenvalues().cwiseSqrt().asDiagonal() * es.eigenvectors().transpose();
        double rot = std::acos(std::max(-1.0, std::min(1.0, ((Km * P.inverse()).trace() - 1) / 2))) * 180 / M_PI;
        double t0 = c.seconds / 2;  // score the second half
        RunOut raw = run_filter(o, cal, 0, &mt, t0), tru = run_filter(o, cal, 1, &mt, t0),
               onl = run_filter(o, cal, 2, &mt, t0);
        std::printf("  online mag seed %llu: heading RMS over t >= %.0f s: uncalibrated %.2f deg, online %.2f deg "
                    "(first commit at %.1f s), true calibration %.2f deg; unobservable mag axis rotation %.2f deg\n",
                    static_cast<unsigned long long>(seed), t0, raw.heading_rms_deg, onl.heading_rms_deg, onl.commit_t,
                    tru.heading_rms_deg, rot);
        // recovered: within the unobservable rotation (+0.5 deg for the bucket means' noise and
        // shrink) of the truly calibrated filter, and far better than the uncalibrated one
        OM_CHECK(onl.commit_t >= 0 && onl.commit_t < t0);
        OM_CHECK_LE(onl.heading_rms_deg, tru.heading_rms_deg + rot + 0.5);
        OM_CHECK_LE(onl.heading_rms_deg * 3, raw.heading_rms_deg);
        worst_ratio = std::max(worst_ratio, onl.heading_rms_deg / tru.heading_rms_deg);
    }
    std::printf("  online mag: worst online / true-calibration heading RMS ratio %.2f\n", worst_ratio);
}

void test_bad_input_gives_clear_errors()
{
    std::string err;
    om_calib_sensor cal;
    om::Json e;
    std::vector<std::string> rep;
    // a log that never rests: the mag procedure's smooth motion (1 s initial rest trimmed)
    Proc p;
    OM_CHECK(om::calsim::mag_procedure(om::calsim::error_spec("consumer"), 5, 20, 100, p, err));
    OM_CHECK(!om::calib::calibrate_gyro(p.log, om::calib::SegOptions(), 360, cal, e, rep, err));
    OM_CHECK(err.find("no rest") != std::string::npos);
    // too few poses: the gyro procedure rests in one orientation
    Proc g;
    OM_CHECK(om::calsim::gyro_procedure(om::calsim::error_spec("consumer"), 5, 360, 100, g, err));
    OM_CHECK(!om::calib::calibrate_acc(g.log, om::calib::SegOptions(), cal, e, rep, err));
    OM_CHECK(err.find("too few poses") != std::string::npos);
    // a missing turn: drop the samples from the last turn on
    Proc g2 = g;
    size_t cut = g2.log.size() - 700;  // last turn (3.2 s) + rest (3 s)
    g2.log.t.resize(cut);
    g2.log.samples.resize(cut);
    OM_CHECK(!om::calib::calibrate_gyro(g2.log, om::calib::SegOptions(), 360, cal, e, rep, err));
    OM_CHECK(err.find("-y") != std::string::npos);
    // planar magnetometer cloud: the gyro procedure's z turns only (rotation about one axis)
    om::Log planar;
    for (size_t i = 0; i < g.log.size(); i++) {
        double t = g.log.t[i];
        om_imu_sample s = g.log.samples[i];
        s.mag_ut = om_v3(static_cast<om_real>(30 * std::cos(t) + 5), static_cast<om_real>(30 * std::sin(t) - 8),
                         static_cast<om_real>(20.0 + 0.01 * std::sin(7 * t)));
        planar.t.push_back(t);
        planar.samples.push_back(s);
    }
    planar.has_mag_cols = true;
    OM_CHECK(!om::calib::calibrate_mag(planar, 0, cal, e, rep, err));
    OM_CHECK(err.find("degenerate") != std::string::npos);
    // NaN readings only
    for (auto &s : planar.samples) s.mag_ut.x = static_cast<om_real>(NAN);
    OM_CHECK(!om::calib::calibrate_mag(planar, 0, cal, e, rep, err));
    OM_CHECK(err.find("too few magnetometer readings") != std::string::npos);
}

// Rest detection and bias learning on the simulator's "mixed" trajectory (rests of 2-4 s
// between slow and fast segments, translation bursts, magnetic disturbances): the detector is
// rarely "at rest" while the truth rotates (> 0.02 rad/s), and the learned bias matches the
// true one.
void test_rest_learns_gyro_bias_on_mixed_motion()
{
    for (uint64_t seed : seeds()) {
        om::sim::Config c;
        c.trajectory = "mixed";
        c.seconds = quick() ? 90 : 180;
        c.seed = seed;
        c.preset = "consumer";
        om::sim::Output o;
        std::string err;
        OM_CHECK(om::sim::simulate(c, o, err));
        om_rest r;
        OM_CHECK(om_rest_init(&r, nullptr) == OM_OK);
        long rest_n = 0, false_rest = 0;
        double last_rest_t = -1;
        om_vec3 b_at_rest = om_v3(0, 0, 0);
        for (size_t i = 0; i < o.samples.size(); i++) {
            OM_CHECK(om_rest_update(&r, &o.samples[i]) == OM_OK);
            if (om_rest_is_rest(&r)) {
                rest_n++;
                // truly rotating: the simulator's "moving" flag also covers the near-zero tails
                // of its 0.5 s ramps, so judge by the true rate (from consecutive truths)
                double w = i ? dd(om_quat_angle(o.truth_ned[i - 1], o.truth_ned[i])) / (o.t[i] - o.t[i - 1]) : 0;
                if (w > 0.02) false_rest++;
                last_rest_t = o.t[i];
                b_at_rest = o.gyro_bias[i];
            }
        }
        om_vec3 b = om_rest_get_bias(&r);
        double e = dd(om_v3_norm(om_v3_sub(b, b_at_rest)));
        // the bias random walk (2e-5 rad/s/sqrt(s)) and the noise averaged over the rests
        // (1.2e-3 rad/s per sample, a few hundred samples) leave ~1e-4 rad/s; the initial bias
        // is 0.01 rad/s per axis
        std::printf("  rest seed %llu: %ld rest samples (%ld rotating > 0.02 rad/s), last rest at %.1f s, |bias error| %.2e rad/s "
                    "(bias %.2e)\n",
                    static_cast<unsigned long long>(seed), rest_n, false_rest, last_rest_t, e,
                    dd(om_v3_norm(b_at_rest)));
        OM_CHECK(rest_n > 0);
        OM_CHECK(om_rest_bias_valid(&r));
        // the exit lags a slowly starting rotation until it crosses the thresholds (the sim's
        // raised-cosine ramps): measured ~5 % of the rest samples; those are held back by the
        // delay line and not learned from (the bias check below covers that)
        OM_CHECK_LE(false_rest, rest_n / 10);
        OM_CHECK_LE(e, 5e-4);
    }
}

// Real data: BROAD's magnetometer is already calibrated by the dataset's authors, so a good
// recalibration must stay near the identity (|b| a few uT, K within a few % of a scaled
// identity) and fit better than the identity; a trial with a magnet attached is refused.
void test_broad_mag_recalibration_stays_near_identity()
{
    const char *sh = std::getenv("OM_SHARED");
    std::string dir = std::string(sh ? sh : "/work/shared") + "/data/broad/";
    om::Log log;
    std::string err;
    if (!om::read_log(dir + "21_undisturbed_fast_combined.csv", log, err)) OM_SKIP("BROAD data absent");
    om_calib_sensor cal;
    om::Json e;
    std::vector<std::string> rep;
    OM_CHECK(om::calib::calibrate_mag(log, 0.0, cal, e, rep, err));
    double nb = std::sqrt(dd(cal.b[0]) * dd(cal.b[0]) + dd(cal.b[1]) * dd(cal.b[1]) + dd(cal.b[2]) * dd(cal.b[2]));
    const om::Json *F = e.get("field"), *res = e.get("residual_rms");
    OM_CHECK(F && res);
    if (!F || !res) return;
    // identity's residual: RMS of |m| about its mean
    double mu = 0, s2 = 0;
    long n = 0;
    for (const auto &s : log.samples)
        if (s.has & OM_HAS_MAG) {
            mu += dd(om_v3_norm(s.mag_ut));
            n++;
        }
    mu /= static_cast<double>(n);
    for (const auto &s : log.samples)
        if (s.has & OM_HAS_MAG) s2 += std::pow(dd(om_v3_norm(s.mag_ut)) - mu, 2);
    double rid = std::sqrt(s2 / static_cast<double>(n)), dk = 0;
    for (int i = 0; i < 3; i++)
        for (int j = 0; j < 3; j++) dk = std::max(dk, std::fabs(dd(cal.K[i][j]) - (i == j ? 1.0 : 0.0)));
    std::printf("  BROAD 21: |b| %.2f uT, max|K - I| %.4f (det K = 1), F %.2f uT, residual %.3f uT vs identity %.3f uT\n",
                nb, dk, F->num, res->num, rid);
    OM_CHECK_LE(nb, 5.0);
    OM_CHECK_LE(dk, 0.06);
    OM_CHECK_LE(res->num, rid);
    om::Log l32;
    if (om::read_log(dir + "32_disturbed_attached_magnet_1cm.csv", l32, err)) {
        OM_CHECK(!om::calib::calibrate_mag(l32, 0.0, cal, e, rep, err));
        OM_CHECK(err.find("did not converge") != std::string::npos);
    }
}

}  // namespace

int main()
{
    OM_RUN(test_acc_calibration_reaches_noise_floor);
    OM_RUN(test_gyro_calibration_reaches_noise_floor);
    OM_RUN(test_mag_calibration_reaches_noise_floor_and_lib_matches_host);
    OM_RUN(test_online_mag_calibration_restores_heading);
    OM_RUN(test_bad_input_gives_clear_errors);
    OM_RUN(test_rest_learns_gyro_bias_on_mixed_motion);
    OM_RUN(test_broad_mag_recalibration_stays_near_identity);
    OM_TEST_END("test_calib_sim");
}
