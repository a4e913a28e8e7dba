// ref_mekf.cpp - dense Eigen MEKF reference; equations as in om_mekf.h (Markley 2003,
// Farrenkopf Q, heading-only magnetometer with the gain kept on the vertical).
#include "ref/ref_mekf.hpp"

#include <algorithm>
#include <cmath>

namespace om {
namespace ref {

using M3 = Eigen::Matrix3d;
using V3 = Eigen::Vector3d;
using M6 = Eigen::Matrix<double, 6, 6>;

static M3 skew(const V3 &v)
{
    M3 s;
    s << 0, -v.z(), v.y(), v.z(), 0, -v.x(), -v.y(), v.x(), 0;
    return s;
}

void Mekf::set_state(const Eigen::Quaterniond &q, const V3 &b, double att_std, double bias_std)
{
    q_ = q.normalized();
    b_ = b;
    P_.setZero();
    P_.topLeftCorner<3, 3>() = att_std * att_std * M3::Identity();
    P_.bottomRightCorner<3, 3>() = bias_std * bias_std * M3::Identity();
}

void Mekf::joseph(const Eigen::Matrix<double, 6, Eigen::Dynamic> &K, const Eigen::Matrix<double, Eigen::Dynamic, 6> &H,
                  const Eigen::MatrixXd &R)
{
    // P+ = (I - K H) P (I - K H)^T + K R K^T
    M6 A = M6::Identity() - K * H;
    M6 Pn = A * P_ * A.transpose() + K * R * K.transpose();
    P_ = 0.5 * (Pn + Pn.transpose());
}

void Mekf::fold(const Eigen::Matrix<double, 6, 1> &dx)
{
    // 2 x Gibbs reset: dq = [1; a/2] / |.|
    Eigen::Quaterniond d(1.0, 0.5 * dx(0), 0.5 * dx(1), 0.5 * dx(2));
    q_ = (q_ * d.normalized()).normalized();
    b_ += dx.tail<3>();
}

void Mekf::update(double dt, const V3 &gyro, const V3 &acc, const V3 &mag)
{
    if (dt > 0) {
        V3 w = gyro - b_;
        double wn = w.norm(), th = wn * dt;
        Eigen::Quaterniond dq = wn > 0 ? Eigen::Quaterniond(Eigen::AngleAxisd(th, w / wn))
                                       : Eigen::Quaterniond::Identity();
        q_ = (q_ * dq).normalized();
        // the low-pass holds a vector fixed in inertial space: turn it with the sensor
        lp_ = dq.conjugate() * lp_;
        // Phi = [[exp(-W dt), -I dt], [0, I]] (as the C filter, om_mekf.c propagate(): the
        // attitude block exact, the coupling block to first order), one dense 6x6 product here
        M6 Phi = M6::Identity();
        Phi.topLeftCorner<3, 3>() = dq.toRotationMatrix().transpose();
        Phi.topRightCorner<3, 3>() = -M3::Identity() * dt;
        double sv2 = p_.sigma_v * p_.sigma_v + p_.sigma_rel * p_.sigma_rel * wn * wn;
        double su2 = p_.sigma_u * p_.sigma_u;
        M6 Q = M6::Zero();
        Q.topLeftCorner<3, 3>() = (sv2 * dt + su2 * dt * dt * dt / 3.0) * M3::Identity();
        Q.topRightCorner<3, 3>() = -(su2 * dt * dt / 2.0) * M3::Identity();
        Q.bottomLeftCorner<3, 3>() = Q.topRightCorner<3, 3>();
        Q.bottomRightCorner<3, 3>() = su2 * dt * M3::Identity();
        M6 Pn = Phi * P_ * Phi.transpose() + Q;
        P_ = 0.5 * (Pn + Pn.transpose());
    }
    // accelerometer: u = a/|a| = v + [v x] dtheta, v = R^T (0,0,-1); one 3-vector update.
    // Both measurements are linearised at the propagated q (one reset per sample, as the C
    // filter): the heading innovation is corrected by the accelerometer's pending dx.
    Eigen::Matrix<double, 6, 1> dx = Eigen::Matrix<double, 6, 1>::Zero();
    {
        // low-pass l += dt/(tau + dt) (a - l), the first reading taken whole, tau its age
        // (a running mean) until it reaches acc_tau; successive outputs share their noise
        // over ~2 acc_tau/dt samples, so the variance is inflated by it
        double al = 1.0;
        if (!have_lp_) {
            lp_age_ = 0;
        } else {
            double tau = std::min(lp_age_ > 0 ? lp_age_ : dt, p_.acc_tau);
            if (tau > 0) al = dt / (tau + dt);
            lp_age_ = tau + dt;
        }
        lp_ += al * (acc - lp_);
        have_lp_ = true;
        double an = lp_.norm();
        V3 u = lp_ / an;
        M3 Rm = q_.toRotationMatrix();
        V3 v = Rm.transpose() * V3(0, 0, -1);
        Eigen::Matrix<double, 3, 6> H = Eigen::Matrix<double, 3, 6>::Zero();
        H.leftCols<3>() = skew(v);
        double e = an - p_.gravity;
        double r = (p_.sigma_acc * p_.sigma_acc + p_.acc_adapt * e * e) / (an * an);
        if (p_.acc_tau > 0 && dt > 0) r *= std::max(1.0, 2.0 * p_.acc_tau / dt);
        Eigen::MatrixXd R = r * Eigen::Matrix3d::Identity();
        Eigen::Matrix3d S = H * P_ * H.transpose() + R;
        Eigen::Matrix<double, 6, 3> K = P_ * H.transpose() * S.inverse();
        // bias hold-off while the low-pass is younger than acc_tau (om_mekf.c warming()):
        // the bias gain zero, the Joseph form exact for that gain
        if (lp_age_ < p_.acc_tau) K.bottomRows<3>().setZero();
        dx = K * (u - v);
        joseph(K, H, R);
        // half of a small (not gross: 1e-4 rad^2) correction carried into the low-pass
        // (the earth-frame view of it rotates with the attitude): l <- l - (a/2) x l
        if (dx.head<3>().squaredNorm() <= 1e-4) lp_ -= 0.5 * dx.head<3>().cross(lp_);
    }
    if (p_.use_mag) {
        if (dx.head<3>().squaredNorm() > 1e-4) {
            // gross accelerometer correction: re-linearise before the heading (om_mekf.c RELIN_RAD2)
            fold(dx);
            dx.setZero();
        }
        M3 Rm = q_.toRotationMatrix();
        V3 m = Rm * mag;  // levelled
        double mh2 = m.x() * m.x() + m.y() * m.y();
        double y = -std::atan2(m.y(), m.x());
        V3 d = Rm.transpose() * V3(0, 0, 1);
        Eigen::Matrix<double, 1, 6> H = Eigen::Matrix<double, 1, 6>::Zero();
        H.leftCols<3>() = d.transpose();
        M3 Paa = P_.topLeftCorner<3, 3>();
        double ph = d.dot(Paa * d);
        double tilt = std::max(0.0, 0.5 * Paa.trace() - 0.5 * ph);
        // noise density: a reading dt after the previous one (every step here) has variance
        // sigma^2 mag_noise_dt / dt
        double scale = p_.mag_noise_dt > 0 && dt > 0 ? p_.mag_noise_dt / dt : 1.0;
        double r = scale * p_.sigma_mag * p_.sigma_mag / mh2 + (m.z() * m.z() / mh2) * tilt;
        double s = ph + r;
        Eigen::Matrix<double, 6, 1> K = P_ * H.transpose() / s;
        // heading only: attitude and bias gains restricted to the vertical d
        K.head<3>() = d * d.dot(K.head<3>());
        K.tail<3>() = d * d.dot(K.tail<3>());
        if (lp_age_ < p_.acc_tau) K.tail<3>().setZero();  // bias hold-off (as above)
        Eigen::MatrixXd R(1, 1);
        R(0, 0) = r;
        dx += K * (y - (H * dx)(0));
        joseph(K, H, R);
    }
    fold(dx);
}

}  // namespace ref
}  // namespace om
