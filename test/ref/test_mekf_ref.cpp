// test_mekf_ref.cpp - the C MEKF (float and double builds) against the independent Eigen
// double reference (host/ref/ref_mekf.*), fed the same simulated data, 1e5 steps.
//
// Tolerance. Both filters run the same equations; the C one in om_real with sparse,
// sequential algebra, the reference in double with dense 3-vector updates. Their
// difference is the rounding of the C build propagated through the filter. Each step
// rounds the attitude by ~eps (float 6e-8, double 1.1e-16 relative) in the quaternion
// product/normalisation and the gains; the filter forgets an attitude error with its
// correction time constant tau (here ~1 s = ~300 steps: sigma_acc 0.1 m/s^2 per sample,
// sigma_v 2e-4 rad/s/sqrt(Hz) give tau = sqrt(r dt)/sigma_v with r = (0.1/9.81)^2,
// dt = 3.5 ms, i.e. ~3 s at rest, less in motion). Rounding errors that happen to add up
// coherently over one memory span give at most N eps with N = tau/dt ~ 1000 steps, times
// a few eps per step for the ~10 rounded operations that touch the attitude:
//     float:  1000 * 10 * 6e-8  = 6e-4 rad  -> tolerance 1e-3 rad (0.057 deg)
//     double: 1000 * 10 * 1.1e-16 ~ 1e-12  -> tolerance 1e-9 rad (margin for the atan2/acos
//                                              conditioning near the poles of the heading)
// A wrong sign, gain, Phi block or Q term instead shows up at 1e-2..1 rad. The same bounds
// hold for the low-passed accelerometer (default acc_tau_s): its memory (~2 tau/dt samples)
// is shorter than the filter's own. Without the half-correction carry in the reference the
// difference is 1e-2 rad, without the variance inflation 5e-2 rad (checked once by hand).
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <string>

#include "om_test.h"
#include "ref/ref_mekf.hpp"
#include "sim/sim.hpp"
extern "C" {
#include "openmotion/om_mekf.h"
}

static Eigen::Vector3d ev(const om_vec3 &v) { return Eigen::Vector3d(double(v.x), double(v.y), double(v.z)); }

static double run_case(const char *traj, bool use_mag, bool lowpass, long steps, double *max_bias_diff)
{
    om::sim::Config sc;
    sc.preset = "consumer";
    sc.trajectory = traj;
    sc.rate_hz = 285.714;
    sc.seconds = double(steps) / sc.rate_hz;
    sc.seed = 11;
    sc.apply_sensor_errors = false;
    om::sim::Output so;
    std::string err;
    if (!om::sim::simulate(sc, so, err)) {
        std::printf("  simulate: %s\n", err.c_str());
        return 1e9;
    }
    om_mekf_config c = OM_MEKF_CONFIG_DEFAULT;
    // the paper's model: raw accelerometer, no gates, no rest updates, no heading hold-off;
    // with lowpass, the library's default accelerometer low-pass (acc_tau_s) is kept
    c.use_mag = use_mag ? 1 : 0;
    if (!lowpass) c.acc_tau_s = OM_R(0.0);
    c.nis_acc = OM_R(0.0);
    c.nis_mag = OM_R(0.0);
    c.rest_gyro_rad_s = OM_R(0.0);
    c.mag_holdoff_s = OM_R(0.0);
    c.relevel_rad = OM_PI;
    c.obs.acc_gate_m_s2 = OM_R(1e3);
    c.obs.mag_norm_gate = OM_R(1e3);
    c.obs.mag_dip_gate_rad = OM_R(10.0);
    c.obs.sigma_mag_ut = OM_R(1.0);
    om_mekf f;
    if (om_mekf_init(&f, &c) != OM_OK) return 1e9;
    om::ref::MekfParams p;
    p.sigma_v = double(c.sigma_v_rad_s);
    p.sigma_u = double(c.sigma_u_rad_s2);
    p.sigma_rel = double(c.sigma_rel_sqrt_s);
    p.sigma_acc = double(c.obs.sigma_acc_m_s2);
    p.acc_adapt = double(c.obs.acc_adapt);
    p.acc_tau = double(c.acc_tau_s);
    p.gravity = double(c.obs.gravity_m_s2);
    p.sigma_mag = double(c.obs.sigma_mag_ut);
    p.mag_noise_dt = double(c.obs.mag_noise_dt_s);
    p.use_mag = use_mag;
    om::ref::Mekf r(p);
    // both start from the truth turned by 5 deg, P0 from the config
    om_quat q0 = om_quat_mul(so.truth_ned[0], om_quat_from_rotvec(om_v3(OM_R(0.05), OM_R(-0.06), OM_R(0.04))));
    if (om_mekf_set_quat(&f, q0) != OM_OK) return 1e9;
    r.set_state(Eigen::Quaterniond(double(q0.w), double(q0.x), double(q0.y), double(q0.z)), Eigen::Vector3d::Zero(),
                double(c.p0_att_rad), double(c.p0_bias_rad_s));
    double worst = 0;
    *max_bias_diff = 0;
    uint32_t tprev = 0;
    size_t n = std::min<size_t>(so.samples.size(), size_t(steps));
    for (size_t k = 0; k < n; k++) {
        const om_imu_sample &s = so.samples[k];
        om_status st = om_mekf_update(&f, &s);
        if (st != OM_OK) {
            std::printf("  step %zu: status %d\n", k, int(st));
            return 1e9;
        }
        double dt = k == 0 ? 0.0 : double(uint32_t(s.t_us - tprev)) * 1e-6;
        tprev = s.t_us;
        r.update(dt, ev(s.gyro_rad_s), ev(s.acc_m_s2), ev(s.mag_ut));
        om_quat qc = om_mekf_get_quat(&f);
        Eigen::Quaterniond qr = r.q();
        // angle in double from the double components of both
        Eigen::Quaterniond qce(double(qc.w), double(qc.x), double(qc.y), double(qc.z));
        double ang = 2.0 * std::atan2((qce * qr.conjugate()).vec().norm(), std::fabs((qce * qr.conjugate()).w()));
        worst = std::max(worst, ang);
        *max_bias_diff = std::max(*max_bias_diff, (ev(om_mekf_get_bias(&f)) - r.bias()).norm());
    }
    return worst;
}

// one agreement check over 1e5 steps; bias differences are smaller still (the bias is an
// integral of gains)
static void check_case(const char *label, const char *traj, bool use_mag, bool lowpass)
{
    long steps = 100000;
    double bd, tol = OM_REAL_IS_DOUBLE ? 1e-9 : 1e-3;
    double w = run_case(traj, use_mag, lowpass, steps, &bd);
    std::printf("  %s, %ld steps: max attitude difference %.3g rad (tol %.1g), max bias difference %.3g rad/s\n",
                label, steps, w, tol, bd);
    OM_CHECK_LE(w, tol);
    OM_CHECK_LE(bd, tol);
}

static void test_mekf_matches_eigen_reference_9d() { check_case("9D smooth", "smooth", true, false); }
static void test_mekf_matches_eigen_reference_6d_fast() { check_case("6D fast", "fast", false, false); }

// the default configuration's accelerometer path: gyro-rotated low-pass, inflated variance,
// half of each small correction carried into the low-pass (the path BROAD runs)
static void test_mekf_lowpass_matches_eigen_reference_9d() { check_case("9D smooth, low-pass", "smooth", true, true); }
static void test_mekf_lowpass_matches_eigen_reference_6d_fast() { check_case("6D fast, low-pass", "fast", false, true); }

int main()
{
    OM_RUN(test_mekf_matches_eigen_reference_9d);
    OM_RUN(test_mekf_matches_eigen_reference_6d_fast);
    OM_RUN(test_mekf_lowpass_matches_eigen_reference_9d);
    OM_RUN(test_mekf_lowpass_matches_eigen_reference_6d_fast);
    OM_TEST_END("test_mekf_ref");
}
