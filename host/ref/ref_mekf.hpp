// ref_mekf.hpp - independent double-precision Eigen reference of the MEKF (om_mekf.h) in its
// "paper" configuration (raw accelerometer, no gates, no rest updates) or with the library's
// gyro-rotated accelerometer low-pass (acc_tau > 0), which carries half of each small
// correction (om_mekf.c fold()). Written separately
// from lib/src/om_mekf.c and in a different form (dense 6x6 algebra, one 3-vector
// accelerometer update instead of two scalar ones, Joseph form as a matrix product), so
// an agreement test checks the C code's sparse/sequential derivations, not a copy of them.
#pragma once
#include <Eigen/Dense>

namespace om {
namespace ref {

struct MekfParams {
    double sigma_v = 2e-4;      // gyro ARW, rad/s/sqrt(Hz)
    double sigma_u = 3e-5;      // gyro RRW, rad/s^2/sqrt(Hz)
    double sigma_rel = 0.0;     // rate-proportional gyro noise, 1/sqrt(Hz)
    double sigma_acc = 0.1;     // accelerometer noise std, m/s^2 (direction var = sigma^2/|a|^2)
    double acc_adapt = 0.0;     // adaptive R factor on (|a| - g)^2
    double acc_tau = 0.0;       // accelerometer low-pass time constant, s (0: raw readings)
    double gravity = 9.80665;
    double sigma_mag = 1.0;     // magnetometer noise std, uT
    double mag_noise_dt = 0.0;  // interval sigma_mag refers to, s (variance x mag_noise_dt/dt); 0 = per reading
    bool use_mag = true;
};

// Quaternions: Eigen (w, x, y, z), sensor-to-NED, v_ned = q * v_sensor.
class Mekf {
public:
    explicit Mekf(const MekfParams &p) : p_(p) {}
    void set_state(const Eigen::Quaterniond &q, const Eigen::Vector3d &b, double att_std, double bias_std);
    // One sample: dt (s, 0 = no propagation), gyro (rad/s), acc (m/s^2), mag (uT).
    void update(double dt, const Eigen::Vector3d &gyro, const Eigen::Vector3d &acc, const Eigen::Vector3d &mag);
    const Eigen::Quaterniond &q() const { return q_; }
    const Eigen::Vector3d &bias() const { return b_; }
    const Eigen::Matrix<double, 6, 6> &P() const { return P_; }

private:
    void joseph(const Eigen::Matrix<double, 6, Eigen::Dynamic> &K, const Eigen::Matrix<double, Eigen::Dynamic, 6> &H,
                const Eigen::MatrixXd &R);
    void fold(const Eigen::Matrix<double, 6, 1> &dx);
    MekfParams p_;
    Eigen::Quaterniond q_ = Eigen::Quaterniond::Identity();
    Eigen::Vector3d b_ = Eigen::Vector3d::Zero();
    Eigen::Matrix<double, 6, 6> P_ = Eigen::Matrix<double, 6, 6>::Identity();
    Eigen::Vector3d lp_ = Eigen::Vector3d::Zero();  // low-passed accelerometer, sensor frame
    bool have_lp_ = false;
    double lp_age_ = 0; // seconds the low-pass has averaged (0: one reading)
};

}  // namespace ref
}  // namespace om
