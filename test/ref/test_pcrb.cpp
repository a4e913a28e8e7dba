// test_pcrb.cpp - the posterior Cramer-Rao bound of host/ref/pcrb.cpp against closed forms in
// the linear-Gaussian special cases where the Kalman filter covariance IS the bound (static
// truth, so the error dynamics are time-invariant): an independent check of its noise
// bookkeeping (Q from sigma_v, R of the normalised vectors), its measurement matrices and
// its attitude/bias coupling. The Monte-Carlo check of the MEKF against the bound on the
// Table 1 scenario is test_mekf_steady_state_within_20pct_of_pcrb (test/scenario).
#include <cmath>
#include <cstdio>
#include <vector>

#include <Eigen/Dense>

#include "om_test.h"
#include "ref/pcrb.hpp"
#include "sim/sim.hpp"

using M3 = Eigen::Matrix3d;
using V3 = Eigen::Vector3d;

static const double G = 9.80665, BT = 50.0, DIP = 60.0, DT = 0.01;

static M3 skew3(const V3 &v)
{
    M3 s;
    s << 0, -v.z(), v.y(), v.z(), 0, -v.x(), -v.y(), v.x(), 0;
    return s;
}

// n samples at 100 Hz of a static sensor at attitude q (sensor-to-NED), every sensor present.
static om::sim::Output static_run(const Eigen::Quaterniond &q, size_t n)
{
    om::sim::Output o;
    o.spec.field_ut = BT;
    o.spec.dip_deg = DIP;
    for (size_t k = 0; k < n; k++) {
        om_imu_sample s{};
        s.t_us = uint32_t(k * 10000);
        s.has = OM_HAS_GYRO | OM_HAS_ACC | OM_HAS_MAG;
        o.t.push_back(double(k) * DT);
        o.samples.push_back(s);
        o.truth_ned.push_back(om_q(om_real(q.w()), om_real(q.x()), om_real(q.y()), om_real(q.z())));
    }
    return o;
}

// Information of one accelerometer + magnetometer sample about the body-frame attitude error:
// a unit vector u seen with per-axis noise s/|v| carries (I - u u^T) |v|^2 / s^2.
static M3 info_per_sample(const om_quat &qt, double sa, double sm)
{
    /* the attitude as stored (om_real), normalised as pcrb() does */
    Eigen::Quaterniond q = Eigen::Quaterniond(double(qt.w), double(qt.x), double(qt.y), double(qt.z)).normalized();
    double dip = DIP * M_PI / 180.0;
    M3 Rt = q.toRotationMatrix().transpose();
    V3 u = Rt * V3(0, 0, 1), b = Rt * V3(std::cos(dip), 0, std::sin(dip));
    return (M3::Identity() - u * u.transpose()) * (G * G / (sa * sa)) +
           (M3::Identity() - b * b.transpose()) * (BT * BT / (sm * sm));
}

// Static truth, angle random walk only (no bias: zero prior, zero rate random walk). Phi = I,
// Q = q I with q = sigma_v^2 dt, information M per sample: the recursion decouples in M's
// eigenbasis, and along an eigenvector with eigenvalue l the posterior variance x converges
// to the root of 1/x = 1/(x + q) + l, x = (-q + sqrt(q^2 + 4 q / l)) / 2. The slowest mode has
// time constant ~ 1/sqrt(q l_min) ~ 40 samples here, so after 3000 samples the bound equals
// the limit to double rounding (tolerance 1e-9 relative).
static void test_pcrb_static_arw_matches_closed_form_riccati()
{
    Eigen::Quaterniond q(Eigen::AngleAxisd(0.7, V3(1, -2, 0.5).normalized()));
    const double sv = 1e-3, sa = 0.02, sm = 0.05, qd = sv * sv * DT;
    om::sim::Output o = static_run(q, 3000);
    om::ref::PcrbModel m;
    m.sigma_v = sv;
    m.sigma_u = 0;
    m.sigma_acc = sa;
    m.sigma_mag = sm;
    m.gravity = G;
    m.p0_att_rad = 0.1;
    m.p0_bias_rad_s = 0;
    m.full_mag = true;
    std::vector<double> att;
    OM_CHECK(om::ref::pcrb(o, m, att));
    Eigen::SelfAdjointEigenSolver<M3> es(info_per_sample(o.truth_ned[0], sa, sm));
    double tr = 0;
    for (int i = 0; i < 3; i++) {
        double l = es.eigenvalues()(i);
        tr += 0.5 * (-qd + std::sqrt(qd * qd + 4.0 * qd / l));
    }
    std::printf("  static ARW: bound %.9g rad, closed form %.9g rad\n", att.back(), std::sqrt(tr));
    OM_CHECK_NEAR(att.back() / std::sqrt(tr), 1.0, 1e-9);
}

// Static truth, constant unknown biases (no process noise): theta_k = theta_0 - t_k b_g (the
// gyro reads b_g, the filter integrates it), raw readings f_k = [f x] theta_k + b_a + n_a and
// m_k = [m x] theta_k + b_m + n_m, so the bound is that of batch least squares on
// x = [theta_0; b_g; b_a; b_m]: J = P0^-1 + sum_k A_k^T R^-1 A_k with
// A_k = [[F, -t_k F, I, 0]; [M, -t_k M, 0, I]] (F = [f x], M = [m x]), and the attitude bound at
// the last sample is C J^-1 C^T, C = [I, -t_N I, 0, 0]. Covariance-form Joseph updates against
// one information sum: equal to double rounding over 500 steps (tolerance 1e-7 relative).
static void test_pcrb_static_constant_biases_match_batch_least_squares()
{
    Eigen::Quaterniond q0(Eigen::AngleAxisd(-1.1, V3(0.3, 1, -0.4).normalized()));
    const double sa = 0.02, sm = 0.05, p0a = 0.01, p0b = 1e-3, p0ba = 0.01, p0bm = 0.1;
    const size_t n = 500;
    om::sim::Output o = static_run(q0, n);
    om::ref::PcrbModel m;
    m.sigma_v = 0;
    m.sigma_u = 0;
    m.sigma_acc = sa;
    m.sigma_mag = sm;
    m.gravity = G;
    m.p0_att_rad = p0a;
    m.p0_bias_rad_s = p0b;
    m.acc_bias0 = p0ba;
    m.mag_bias0 = p0bm;
    m.full_mag = true;
    std::vector<double> att, bias;
    OM_CHECK(om::ref::pcrb(o, m, att, &bias));
    const om_quat &qt = o.truth_ned[0];
    Eigen::Quaterniond q = Eigen::Quaterniond(double(qt.w), double(qt.x), double(qt.y), double(qt.z)).normalized();
    double dip = DIP * M_PI / 180.0;
    M3 Rt = q.toRotationMatrix().transpose();
    M3 F = skew3(Rt * V3(0, 0, -G)), Mm = skew3(Rt * (BT * V3(std::cos(dip), 0, std::sin(dip))));
    Eigen::Matrix<double, 12, 12> J = Eigen::Matrix<double, 12, 12>::Zero();
    J.block<3, 3>(0, 0) = M3::Identity() / (p0a * p0a);
    J.block<3, 3>(3, 3) = M3::Identity() / (p0b * p0b);
    J.block<3, 3>(6, 6) = M3::Identity() / (p0ba * p0ba);
    J.block<3, 3>(9, 9) = M3::Identity() / (p0bm * p0bm);
    Eigen::Matrix<double, 6, 6> Ri = Eigen::Matrix<double, 6, 6>::Zero();
    Ri.block<3, 3>(0, 0) = M3::Identity() / (sa * sa);
    Ri.block<3, 3>(3, 3) = M3::Identity() / (sm * sm);
    for (size_t k = 0; k < n; k++) {
        double t = o.t[k];
        Eigen::Matrix<double, 6, 12> A = Eigen::Matrix<double, 6, 12>::Zero();
        A.block<3, 3>(0, 0) = F;
        A.block<3, 3>(0, 3) = -t * F;
        A.block<3, 3>(0, 6) = M3::Identity();
        A.block<3, 3>(3, 0) = Mm;
        A.block<3, 3>(3, 3) = -t * Mm;
        A.block<3, 3>(3, 9) = M3::Identity();
        J += A.transpose() * Ri * A;
    }
    Eigen::Matrix<double, 12, 12> Ji = J.inverse();
    Eigen::Matrix<double, 3, 12> C = Eigen::Matrix<double, 3, 12>::Zero();
    C.block<3, 3>(0, 0) = M3::Identity();
    C.block<3, 3>(0, 3) = -o.t[n - 1] * M3::Identity();
    double tr = (C * Ji * C.transpose()).trace();
    double trb = Ji.block<3, 3>(3, 3).trace();
    std::printf("  static constant biases: attitude bound %.9g rad (batch %.9g), gyro bias %.9g rad/s (batch %.9g)\n",
                att.back(), std::sqrt(tr), bias.back(), std::sqrt(trb));
    OM_CHECK_NEAR(att.back() / std::sqrt(tr), 1.0, 1e-7);
    OM_CHECK_NEAR(bias.back() / std::sqrt(trb), 1.0, 1e-7);
    // the accelerometer bias is confounded with tilt when static: the bound must be far above
    // the no-acc-bias one (a bookkeeping slip that drops the b_a columns would not be)
    m.acc_bias0 = 0;
    m.mag_bias0 = 0;
    std::vector<double> att0;
    OM_CHECK(om::ref::pcrb(o, m, att0));
    std::printf("  without acc/mag biases: %.9g rad\n", att0.back());
    OM_CHECK(att.back() > 2.0 * att0.back());
}

int main()
{
    OM_RUN(test_pcrb_static_arw_matches_closed_form_riccati);
    OM_RUN(test_pcrb_static_constant_biases_match_batch_least_squares);
    OM_TEST_END("test_pcrb");
}
