// ref_pf.hpp - independent double-precision reference of the particle filter (lib/src/om_pf.c):
// GRP (a = 1, f = 4) local attitude error + gyro bias, bootstrap propagation with exact
// quaternion kinematics (Eigen::Quaterniond, Hamilton, sensor-to-NED), gravity likelihood
// log p = (up . R_i u - 1) / var with the om_attobs noise model, log-weight normalisation and the
// reference reset to the weighted mean. Written separately to cross-check the C filter
// (test/ref/test_pf_ref.cpp) on the SAME random stream: it draws its normals from an om_rng
// seeded like the filter's, in the filter's order (per particle: 3 attitude-noise normals, then 3
// bias normals when a 0.1 s bias block ends). Optionally the magnetometer's heading-only
// likelihood, written as rotation matrices of each particle (the C filter folds it into one
// Davenport K): kappa/2 (n . R_i m_u + e . R_i (d x m_u) - d . R_i d) - kappa/2 with n, e, d the
// reference's north, east and down in the sensor frame and m_u the reading levelled with d,
// kappa = 1 / (sigma_mag^2 / |m_h|^2 + tan^2(dip) tilt variance of the cloud). No resampling,
// gates, field learning, low-pass or rest logic: the cross-check switches those off in the C
// filter.
#pragma once
#include <Eigen/Dense>
#include <vector>
extern "C" {
#include "openmotion/om_rng.h"
#include "openmotion/om_types.h"
}

namespace om {
namespace ref {

struct PfParams {
    double gyro_noise = 0.003;   // rad/s/sqrt(Hz)
    double bias_rw = 1e-4;       // rad/s^2/sqrt(Hz)
    double sigma_att0 = 0.05;    // rad
    double sigma_bias0 = 0.01;   // rad/s
    double sigma_acc = 1.5;      // m/s^2
    double acc_adapt = 1.0;
    double gravity = 9.80665;
    double sigma_mag = 5.0;      // uT, per reading
    uint32_t seed = 1;
};

class RefPf {
public:
    RefPf(const PfParams &p, size_t n);
    void set_quat(const Eigen::Quaterniond &q_ned);
    // dt > 0, acc may be absent (has_acc = false)
    void update(const Eigen::Vector3d &gyro, const Eigen::Vector3d &acc, bool has_acc, double dt);
    // the same with a magnetometer reading (has_mag: used, heading only)
    void update(const Eigen::Vector3d &gyro, const Eigen::Vector3d &acc, bool has_acc, const Eigen::Vector3d &mag,
                bool has_mag, double dt);
    Eigen::Quaterniond quat() const { return q_; }
    Eigen::Vector3d bias() const { return b_; }
    double neff() const { return neff_; }

    double normal();  // next N(0,1) of the shared stream

private:
    struct Particle {
        Eigen::Vector3d p, b;
        double lw;
    };
    PfParams par_;
    std::vector<Particle> part_;
    om_rng rng_;
    Eigen::Quaterniond q_, pend_;
    Eigen::Vector3d b_;
    Eigen::Matrix3d P_ = Eigen::Matrix3d::Zero();  // the cloud's attitude-error covariance (GRP, body)
    double off_ = 0, neff_ = 0, brw_s_ = 0;
    Eigen::Vector3d prev_gyro_ = Eigen::Vector3d::Zero();
    bool have_gyro_ = false;
};

}  // namespace ref
}  // namespace om
