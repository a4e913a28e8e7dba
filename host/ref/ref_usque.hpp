// ref_usque.hpp - independent double-precision reference of USQUE (Crassidis & Markley 2003,
// "Unscented filtering for spacecraft attitude estimation", J. Guidance 26(4)), dense Eigen,
// written separately from lib/src/om_usque.c to cross-check it (test/ref/test_usque_ref.cpp).
//
// Same model as the library filter: error state [GRP (a, f); gyro bias], sigma points from
// Eigen's LLT of (n + lambda)(P + Q), per-sigma-point quaternion propagation, gravity (two
// components orthogonal to the predicted up) and heading-only magnetometer observations with
// the om_attobs noise model on a gyro-rotated low-passed accelerometer, heading gain (attitude
// and bias parts) restricted to the vertical, error reset.
// No gates, no field learning, no rest updates, no recovery logic: the cross-check runs the C filter with those
// switched off. Quaternions are Eigen::Quaterniond (Hamilton, sensor-to-NED).
#pragma once
#include <Eigen/Dense>

namespace om {
namespace ref {

struct UsqueParams {
    double sigma_v = 0.005;      // rad/s/sqrt(Hz)
    double sigma_u = 1e-4;       // rad/s^2/sqrt(Hz)
    double sigma_rel = 0.0;      // rate-proportional gyro noise, 1/sqrt(Hz)
    double acc_tau = 0.0;        // gyro-rotated accelerometer low-pass, s (0 = raw)
    double sigma_acc = 0.5;      // m/s^2
    double acc_adapt = 1.0;      // adaptive R factor on (|a| - g)^2
    double gravity = 9.80665;    // m/s^2
    double sigma_mag = 1.0;      // uT
    double mag_noise_dt = 0.0;   // interval sigma_mag refers to, s (variance x mag_noise_dt/dt); 0 = per reading
    double a = 1.0, f = 4.0;     // GRP parameters
    double lambda = 1.0;
};

class Usque {
public:
    using Vec6 = Eigen::Matrix<double, 6, 1>;
    using Mat6 = Eigen::Matrix<double, 6, 6>;

    Usque(const UsqueParams &p, const Eigen::Quaterniond &q0, const Mat6 &P0);
    // One step: propagate over dt with gyro w, then update with acc / mag when given (nullptr =
    // no reading). Returns false if a factorisation failed (state unchanged).
    bool step(double dt, const Eigen::Vector3d &w, const Eigen::Vector3d *acc, const Eigen::Vector3d *mag);

    Eigen::Quaterniond q;   // sensor-to-NED
    Eigen::Vector3d bias = Eigen::Vector3d::Zero();
    Mat6 P;
    Eigen::Vector3d acc_lp = Eigen::Vector3d::Zero();
    bool have_lp = false;
    double lp_age = 0;  // seconds the low-pass has averaged (0: one reading)

private:
    UsqueParams p_;
    double mag_dt_ = 0;  // time since the previous magnetometer reading, s
    Eigen::Quaterniond grp2q(const Eigen::Vector3d &dp) const;
    Eigen::Vector3d q2grp(const Eigen::Quaterniond &dq) const;
};

}  // namespace ref
}  // namespace om
