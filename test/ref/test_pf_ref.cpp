// test_pf_ref.cpp - the C particle filter (float or double build) against the independent
// double-precision Eigen reference (host/ref/ref_pf.*) on the same random stream.
//
// Configuration: 6D (and 9D, below), raw accelerometer, no gates, no rest logic, no resampling
// (resample_frac at its smallest positive value, so N_eff never falls below it), N = 64, 2000
// steps of a smooth rotation at 285.7 Hz with noisy gyro and accelerometer. With the same normals
// the two differ only by rounding. Tolerance: float rounding of 6e-8 per operation gives
// ~1e-7 rad per particle and step, a random walk over 2000 steps of 4.5e-6 rad. Without
// resampling the weights collapse (N_eff -> 1) and the log weights grow to |lw| ~ 1e3, whose float
// rounding (6e-8 relative, plus expf/logf's ulp) is ~1e-4 absolute; when two particles share the
// weight that moves the mean by ~1e-4 x their separation (<= 0.1 rad) per unit of log-weight
// error, i.e. up to ~1e-4 rad (measured max 1.4e-4, typical 2e-5). Bound 5e-4 rad; in the double
// build the same chain gives ~1e-12, bound 1e-9. Bias: the same argument, bound in rad/s.
// The 9D run adds the heading-only magnetometer likelihood (a 48 uT field, 0.3 uT noise; gates,
// field learning and re-learning off): measured 1.2e-5 rad (float) and 2.4e-14 rad (double),
// the same bounds.
#include <cmath>
#include <cstdlib>
#include <cstdio>
#include <vector>

#include "ref/ref_pf.hpp"
#include "om_test.h"
extern "C" {
#include "openmotion/om_math.h"
#include "openmotion/om_pf.h"
}

namespace {

Eigen::Quaterniond to_eigen(om_quat q) { return Eigen::Quaterniond(q.w, q.x, q.y, q.z); }

// with_mag: 9D, the heading-only magnetometer likelihood too (gates and field learning off, so
// both use every reading; the C filter folds the likelihood into one Davenport K per update, the
// reference evaluates it with each particle's rotation matrix)
void run_against_reference(bool with_mag)
{
    const size_t N = 64;
    std::vector<om_pf_particle> buf(N);
    om_pf f;
    om_pf_config c = OM_PF_CONFIG_DEFAULT;
    c.use_mag = with_mag ? 1 : 0;
    c.seed = 17u;
    c.mag_relearn_s = OM_R(0.0);
    c.obs.mag_norm_gate = OM_R(1e6);
    c.obs.mag_dip_gate_rad = OM_R(1e6);
    c.acc_lp_tau_s = OM_R(0.0);
    c.acc_nis_gate = OM_R(0.0);
    c.mag_nis_gate = OM_R(0.0);
    c.rest_gyro_rad_s = OM_R(0.0);
    c.resample_frac = OM_R(1e-30);
    c.obs.acc_gate_m_s2 = OM_R(1e6);
    OM_CHECK(om_pf_init(&f, &c, buf.data(), N) == OM_OK);
    om::ref::PfParams p;
    p.seed = 17u;
    p.gyro_noise = static_cast<double>(c.gyro_noise_rad_s_rthz);
    p.bias_rw = static_cast<double>(c.bias_rw_rad_s2_rthz);
    p.sigma_att0 = static_cast<double>(c.sigma_att0_rad);
    p.sigma_bias0 = static_cast<double>(c.sigma_bias0_rad_s);
    p.sigma_acc = static_cast<double>(c.obs.sigma_acc_m_s2);
    p.acc_adapt = static_cast<double>(c.obs.acc_adapt);
    p.gravity = static_cast<double>(c.obs.gravity_m_s2);
    p.sigma_mag = static_cast<double>(c.obs.sigma_mag_ut);
    const om_vec3 mag_ned = om_v3(OM_R(24.0), OM_R(-3.0), OM_R(41.5));
    om::ref::RefPf r(p, N);
    om_quat q0 = om_quat_from_euler(OM_R(0.2), OM_R(-0.1), OM_R(0.7));
    OM_CHECK(om_pf_set_quat(&f, q0) == OM_OK);
    r.set_quat(to_eigen(q0));
    om_rng sim;
    om_rng_seed(&sim, 5);
    om_quat truth = q0;
    const double dt = 0.0035;
    double max_att = 0, max_bias = 0;
    for (int k = 1; k <= 2000; k++) {
        double t = k * dt;
        om_vec3 w = om_v3(static_cast<om_real>(0.5 * std::sin(0.7 * t)), static_cast<om_real>(0.4 * std::cos(0.5 * t)),
                          OM_R(0.3));
        truth = om_quat_integrate(truth, w, static_cast<om_real>(dt));
        om_imu_sample s;
        s.t_us = static_cast<uint32_t>(k * 3500);
        s.has = OM_HAS_GYRO | OM_HAS_ACC | (with_mag ? OM_HAS_MAG : 0u);
        s.gyro_rad_s = om_v3(w.x + OM_R(0.01) + OM_R(0.002) * om_rng_normal(&sim), w.y + OM_R(0.002) * om_rng_normal(&sim),
                             w.z + OM_R(0.002) * om_rng_normal(&sim));
        om_vec3 a = om_quat_rotate_inv(truth, om_v3(OM_R(0.0), OM_R(0.0), -OM_GRAVITY_M_S2));
        s.acc_m_s2 = om_v3(a.x + OM_R(0.05) * om_rng_normal(&sim), a.y + OM_R(0.05) * om_rng_normal(&sim),
                           a.z + OM_R(0.05) * om_rng_normal(&sim));
        om_vec3 m = om_quat_rotate_inv(truth, mag_ned);
        s.mag_ut = om_v3(m.x + OM_R(0.3) * om_rng_normal(&sim), m.y + OM_R(0.3) * om_rng_normal(&sim),
                         m.z + OM_R(0.3) * om_rng_normal(&sim));
        Eigen::Vector3d me(s.mag_ut.x, s.mag_ut.y, s.mag_ut.z);
        om_status st = om_pf_update(&f, &s);
        OM_CHECK(st == OM_OK);
        if (k == 1) {
            // the C filter's first sample after set_quat only starts the clock (dt unknown) but
            // weights the cloud; the reference does the same with dt = 0 propagation
            r.update(Eigen::Vector3d(s.gyro_rad_s.x, s.gyro_rad_s.y, s.gyro_rad_s.z),
                     Eigen::Vector3d(s.acc_m_s2.x, s.acc_m_s2.y, s.acc_m_s2.z), true, me, with_mag, 0.0);
        } else {
            r.update(Eigen::Vector3d(s.gyro_rad_s.x, s.gyro_rad_s.y, s.gyro_rad_s.z),
                     Eigen::Vector3d(s.acc_m_s2.x, s.acc_m_s2.y, s.acc_m_s2.z), true, me, with_mag, 3500 * 1e-6);
        }
        Eigen::Quaterniond qc = to_eigen(om_pf_get_quat(&f)), qr = r.quat();
        double ang = 2.0 * std::atan2((qc.conjugate() * qr).vec().norm(), std::fabs((qc.conjugate() * qr).w()));
        om_vec3 b = om_pf_get_bias(&f);
        double db = (Eigen::Vector3d(b.x, b.y, b.z) - r.bias()).norm();
        if (std::getenv("PF_REF_DEBUG") && (k < 6 || k % 200 == 0)) std::printf("k %d ang %.3g neff %.1f %.1f\n", k, ang, static_cast<double>(om_pf_get_neff(&f)), r.neff());
        max_att = std::max(max_att, ang);
        max_bias = std::max(max_bias, db);
    }
    std::printf("  %s: max attitude difference %.3g rad, max bias difference %.3g rad/s, N_eff C %.1f ref %.1f\n",
                with_mag ? "9D" : "6D", max_att, max_bias, static_cast<double>(om_pf_get_neff(&f)), r.neff());
    const double tol = OM_REAL_IS_DOUBLE ? 1e-9 : 5e-4;
    OM_CHECK_LE(max_att, tol);
    OM_CHECK_LE(max_bias, tol);  // rad/s: the same rounding argument, bias values ~0.01
    OM_CHECK(om_pf_get_stats(&f).resamples == 0u);
    if (with_mag) {
        OM_CHECK(om_pf_get_stats(&f).obs.mag_nis + om_pf_get_stats(&f).obs.mag_norm + om_pf_get_stats(&f).obs.mag_dip ==
                 0u);
    }
}

void test_pf_matches_double_reference_on_same_random_stream() { run_against_reference(false); }

void test_pf_9d_matches_double_reference_on_same_random_stream() { run_against_reference(true); }

}  // namespace

int main()
{
    OM_RUN(test_pf_matches_double_reference_on_same_random_stream);
    OM_RUN(test_pf_9d_matches_double_reference_on_same_random_stream);
    OM_TEST_END("test_pf_ref");
}
