// test_mekf_scenario.cpp - MEKF on long and simulated runs: a 1e7-step soak on random motion
// (float variant; 2e5 steps under OM_TEST_QUICK), convergence from the paper's initial-error
// distribution, and the steady-state error against the posterior Cramer-Rao bound for the
// paper's Table 1 specification (host/ref/pcrb.hpp).
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <random>
#include <string>

#include <Eigen/Dense>

#include "om_test.h"
#include "ref/pcrb.hpp"
#include "sim/sim.hpp"
extern "C" {
#include "openmotion/om_mekf.h"
}

static bool quick() { return std::getenv("OM_TEST_QUICK") != nullptr; }

static bool cov_spd(const om_mekf &f)
{
    om_real p[36];
    om_mekf_get_cov(&f, p);
    Eigen::Matrix<double, 6, 6> P;
    for (int i = 0; i < 6; i++)
        for (int j = 0; j < 6; j++) {
            if (p[i * 6 + j] != p[j * 6 + i]) return false;  // exactly symmetric
            P(i, j) = double(p[i * 6 + j]);
        }
    Eigen::LLT<Eigen::Matrix<double, 6, 6>> llt(P);
    return llt.info() == Eigen::Success && P.allFinite();
}

// Random motion: piecewise-constant random rates (up to 6 rad/s per axis) with random
// linear-acceleration bursts, noisy vectors; the truth is integrated alongside.
static void test_mekf_soak_random_motion()
{
    long n = quick() ? 200000L : 10000000L;
    om_mekf_config c = OM_MEKF_CONFIG_DEFAULT;
    om_mekf f;
    OM_CHECK(om_mekf_init(&f, &c) == OM_OK);
    std::mt19937 rng(5);
    std::normal_distribution<float> nd(0.f, 1.f);
    std::uniform_real_distribution<float> ud(-1.f, 1.f);
    om_quat qt = om_quat_identity();
    om_vec3 w = om_v3(0, 0, 0), lin = om_v3(0, 0, 0);
    const om_vec3 B = {OM_R(20.0), OM_R(0.0), OM_R(40.0)};
    double worst_norm = 0;
    long bad_cov = 0, checks = 0;
    const om_real dt = OM_R(0.0035);
    for (long k = 0; k < n; k++) {
        if (k % 700 == 0) {
            w = om_v3(om_real(6.f * ud(rng)), om_real(6.f * ud(rng)), om_real(6.f * ud(rng)));
            if (k % 2800 == 0) w = om_v3(0, 0, 0);  // rests
            lin = (k % 2100 == 0) ? om_v3(om_real(5.f * ud(rng)), om_real(5.f * ud(rng)), 0) : om_v3(0, 0, 0);
        }
        qt = om_quat_integrate(qt, w, dt);
        om_imu_sample s;
        s.t_us = uint32_t(uint64_t(k) * 3500u);  // wraps after ~4295 s: exercises the wrap
        s.has = OM_HAS_GYRO | OM_HAS_ACC | OM_HAS_MAG;
        s.gyro_rad_s = om_v3(w.x + om_real(0.002f * nd(rng)) + OM_R(0.003), w.y + om_real(0.002f * nd(rng)),
                             w.z + om_real(0.002f * nd(rng)) - OM_R(0.002));
        om_vec3 fe = om_v3(lin.x, lin.y, -OM_GRAVITY_M_S2);
        s.acc_m_s2 = om_v3_add(om_quat_rotate_inv(qt, fe),
                               om_v3(om_real(0.05f * nd(rng)), om_real(0.05f * nd(rng)), om_real(0.05f * nd(rng))));
        s.mag_ut = om_v3_add(om_quat_rotate_inv(qt, B),
                             om_v3(om_real(0.5f * nd(rng)), om_real(0.5f * nd(rng)), om_real(0.5f * nd(rng))));
        om_status st = om_mekf_update(&f, &s);
        (void)st;
        om_quat q = om_mekf_get_quat(&f);
        double dn = std::fabs(double(om_quat_norm(q)) - 1.0);
        if (!(dn <= worst_norm)) worst_norm = dn;  // also catches NaN
        if (k % 10007 == 0) {
            checks++;
            if (!cov_spd(f)) bad_cov++;
        }
    }
    om_mekf_stats st = om_mekf_get_stats(&f);
    std::printf("  %ld steps: max | |q|-1 | %.3g, %ld/%ld covariance checks failed, %u cov resets, %u relevels, "
                "final error %.2f deg\n",
                n, worst_norm, bad_cov, checks, unsigned(st.cov_resets), unsigned(st.relevels),
                double(om_quat_angle(om_mekf_get_quat(&f), qt)) * 57.2958);
    OM_CHECK_LE(worst_norm, 1e-6);
    OM_CHECK(bad_cov == 0);
    // "no reset storms": a covariance reset means P went bad; none are expected at all, and
    // relevels (large-error recoveries) only after a 5 m/s^2 burst fools the tilt - allow
    // one per 1e5 steps at most
    OM_CHECK(st.cov_resets == 0u);
    OM_CHECK_LE(double(st.relevels), double(n) / 1e5);
    // still tracking (a poisoned or diverged state is tens of degrees off; the bursts and
    // 6 rad/s random rates with a 0.2 deg/s bias leave a few degrees)
    OM_CHECK_LE(double(om_quat_angle(om_mekf_get_quat(&f), qt)) * 57.2958, 20.0);
}

// The paper: initial attitude error |dq0| ~ N(20 deg, 50^2 deg^2) (absolute value, random axis).
static void test_mekf_converges_from_paper_initial_errors()
{
    int runs = quick() ? 5 : 20, ok = 0;
    std::mt19937 rng(21);
    std::normal_distribution<double> nd(20.0, 50.0);
    std::normal_distribution<double> n1(0.0, 1.0);
    for (int r = 0; r < runs; r++) {
        om::sim::Config sc;
        sc.preset = "consumer";
        sc.trajectory = "smooth";
        sc.seconds = 40;
        sc.rate_hz = 285.714;
        sc.seed = uint64_t(100 + r);
        om::sim::Output so;
        std::string err;
        if (!om::sim::simulate(sc, so, err)) {
            std::printf("  simulate: %s\n", err.c_str());
            OM_CHECK(false);
            return;
        }
        double ang = std::fmod(std::fabs(nd(rng)), 180.0) * M_PI / 180.0;
        Eigen::Vector3d ax(n1(rng), n1(rng), n1(rng));
        ax.normalize();
        om_mekf_config c = OM_MEKF_CONFIG_DEFAULT;
        om_mekf f;
        OM_CHECK(om_mekf_init(&f, &c) == OM_OK);
        om_quat q0 = om_quat_mul(so.truth_ned[0], om_quat_from_rotvec(om_v3(om_real(ax.x() * ang), om_real(ax.y() * ang),
                                                                            om_real(ax.z() * ang))));
        OM_CHECK(om_mekf_set_quat(&f, q0) == OM_OK);
        double worst_late = 0;
        for (size_t k = 0; k < so.samples.size(); k++) {
            om_status st = om_mekf_update(&f, &so.samples[k]);
            (void)st;
            if (so.t[k] > 30.0)
                worst_late = std::max(worst_late, double(om_quat_angle(om_mekf_get_quat(&f), so.truth_ned[k])));
        }
        // converged: within 5 deg over the last 10 s (the defaults hold 1-3 deg on this
        // consumer-IMU trajectory, heading converging with a ~10 s time constant; an
        // unconverged filter stays tens of degrees off)
        if (worst_late * 57.2958 < 5.0) ok++;
        else std::printf("  run %d: initial error %.1f deg, late error %.2f deg\n", r, ang * 57.2958, worst_late * 57.2958);
    }
    std::printf("  %d/%d runs converged from N(20, 50^2) deg initial errors\n", ok, runs);
    OM_CHECK(ok == runs);
}

// Table 1 scenario: the MEKF (paper configuration, vector magnetometer, known field)
// steady-state RMS attitude error against the PCRB of the same information (gravity and field
// directions), over the second half of each run. The data are generated here with the
// filter's own kinematics (q_{k} = q_{k-1} exp(w_k dt / 2), gyro = w + b + n_v, b random walk
// n_u), Table 1 noise (sigma_v 3.16e-7, sigma_u 3.16e-11, acc 0.02 m/s^2, mag 0.005 uT per
// sample) at 100 Hz: with a gyro this good any mismatch between the simulator's and the
// filter's integration convention would dominate the error, and the bound is about the
// estimator.
static om::sim::Output table1_run(uint64_t seed, double seconds)
{
    om::sim::Output o;
    std::mt19937_64 rng(seed);
    std::normal_distribution<double> n1(0.0, 1.0);
    const double dt = 0.01, sv = 0.316e-6, su = 0.316e-10, sa = 0.02, sm = 0.005, g = 9.80665;
    o.spec.field_ut = 50.0;
    o.spec.dip_deg = 60.0;
    o.spec.gyro.noise_density = sv;
    o.spec.gyro.bias_rw = su;
    Eigen::Vector3d B(50.0 * std::cos(M_PI / 3), 0, 50.0 * std::sin(M_PI / 3));
    Eigen::Quaterniond q = Eigen::Quaterniond(Eigen::AngleAxisd(0.3, Eigen::Vector3d(1, 2, 3).normalized()));
    Eigen::Vector3d b(0.1 * M_PI / 180 / 3600 * n1(rng), 0.1 * M_PI / 180 / 3600 * n1(rng), 0.1 * M_PI / 180 / 3600 * n1(rng));
    long n = long(seconds / dt);
    for (long k = 0; k < n; k++) {
        double t = double(k) * dt;
        Eigen::Vector3d w(0.3 * std::sin(0.5 * t), 0.2 * std::cos(0.31 * t), 0.25 * std::sin(0.17 * t + 1));
        if (k > 0) {
            double wn = w.norm();
            q = (q * Eigen::Quaterniond(Eigen::AngleAxisd(wn * dt, w / wn))).normalized();
            b += su * std::sqrt(dt) * Eigen::Vector3d(n1(rng), n1(rng), n1(rng));
        }
        Eigen::Vector3d gm = w + b + sv / std::sqrt(dt) * Eigen::Vector3d(n1(rng), n1(rng), n1(rng));
        Eigen::Matrix3d Rt = q.toRotationMatrix().transpose();
        Eigen::Vector3d am = Rt * Eigen::Vector3d(0, 0, -g) + sa * Eigen::Vector3d(n1(rng), n1(rng), n1(rng));
        Eigen::Vector3d mm = Rt * B + sm * Eigen::Vector3d(n1(rng), n1(rng), n1(rng));
        om_imu_sample s;
        s.t_us = uint32_t(k * 10000);
        s.has = OM_HAS_GYRO | OM_HAS_ACC | OM_HAS_MAG;
        s.gyro_rad_s = om_v3(om_real(gm.x()), om_real(gm.y()), om_real(gm.z()));
        s.acc_m_s2 = om_v3(om_real(am.x()), om_real(am.y()), om_real(am.z()));
        s.mag_ut = om_v3(om_real(mm.x()), om_real(mm.y()), om_real(mm.z()));
        o.t.push_back(double(s.t_us) * 1e-6);
        o.samples.push_back(s);
        o.truth_ned.push_back(om_q(om_real(q.w()), om_real(q.x()), om_real(q.y()), om_real(q.z())));
    }
    return o;
}

static void test_mekf_steady_state_within_20pct_of_pcrb()
{
    // 300 runs (60 quick): the error in the window is driven by the early measurement noise
    // through the bias estimate (correlation time ~ the run), so one run carries only ~3
    // independent squared errors (measured: per-run MS / bound has std 0.8) and the ratio's
    // Monte-Carlo standard error is ~0.47/sqrt(runs): 0.027 at 300 runs, 0.07 at 60 (it was
    // 10 runs, +-0.15: the 0.87 measured there was scatter, 300 runs give 1.02).
    int runs = quick() ? 60 : 300;
    double seconds = quick() ? 60 : 120;
    std::vector<om::sim::Output> v;
    for (int r = 0; r < runs; r++) v.push_back(table1_run(uint64_t(1 + r), seconds));
    om::ref::PcrbModel m;
    m.sigma_v = 0.316e-6;
    m.sigma_u = 0.316e-10;
    m.sigma_acc = 0.02;
    m.sigma_mag = 0.005;
    m.p0_att_rad = 0.01;
    m.p0_bias_rad_s = 0.1 * M_PI / 180 / 3600; /* the prior of table1_run's bias draw */
    m.full_mag = true;
    om::ref::PcrbCheck r;
    std::string err;
    bool okk = om::ref::mekf_vs_pcrb_runs(v, m, r, err);
    OM_CHECK(okk);
    if (!okk) {
        std::printf("  %s\n", err.c_str());
        return;
    }
    std::printf("  Table 1, %d runs x %.0f s at 100 Hz: MEKF (vector magnetometer, known field) steady-state RMS "
                "%.4g rad, full-vector PCRB %.4g rad, ratio %.3f +- %.3f (MC standard error); MEKF's own "
                "sqrt(tr P) %.4g rad\n",
                r.runs, seconds, r.mekf_rms_rad, r.pcrb_full_rms_rad, r.ratio, r.ratio_se, r.mekf_cov_rms_rad);
    // The goal: within 20% of the bound, i.e. ratio <= 1.2. The bound is that of the
    // raw sensors (the field as a 3-vector), so the MEKF runs in its vector-magnetometer mode
    // with the simulation's known field (om_mekf_set_field), as the paper's filter has its
    // reference vectors. The default heading-only MEKF discards the field's tilt information
    // by design (a disturbed field must not tilt it) and cannot reach this bound.
    OM_CHECK_LE(r.ratio, 1.2);
    // No unbiased estimator beats a correct bound: below 1 only by Monte-Carlo scatter. 3
    // standard errors (one-sided, 0.13% for a correct bound; the seeds are fixed, so this is
    // deterministic): ratio >= 1 - 3 SE (0.92 full, ~0.8 quick).
    OM_CHECK(r.ratio_se > 0 && r.ratio_se < 0.12); /* enough runs for the check below to bite */
    OM_CHECK(r.ratio >= 1.0 - 3.0 * r.ratio_se);
    // The MEKF's own covariance runs the same Riccati recursion as the bound, linearised at its
    // estimate instead of the truth (attitude errors ~5e-5 rad: relative effect ~1e-4) and with
    // the first-order -I dt attitude/bias coupling instead of the exact one (relative
    // O(|w| dt) = 4e-3 of that term), in om_real: measured 4.435e-5 rad against 4.435e-5
    // (float). 1% catches any noise-bookkeeping difference (a factor dt or 3 in Q or R moves
    // it by tens of %).
    OM_CHECK_NEAR(r.mekf_cov_rms_rad / r.pcrb_full_rms_rad, 1.0, 0.01);
}

int main()
{
    OM_RUN(test_mekf_steady_state_within_20pct_of_pcrb);
    OM_RUN(test_mekf_converges_from_paper_initial_errors);
    OM_RUN(test_mekf_soak_random_motion);
    OM_TEST_END("test_mekf_scenario");
}
