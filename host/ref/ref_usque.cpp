// ref_usque.cpp - dense Eigen double-precision USQUE reference (see ref_usque.hpp).
#include "ref/ref_usque.hpp"

#include <cmath>

namespace om {
namespace ref {

using Eigen::Matrix3d;
using Eigen::MatrixXd;
using Eigen::Quaterniond;
using Eigen::Vector3d;
using Eigen::VectorXd;

Usque::Usque(const UsqueParams &p, const Quaterniond &q0, const Mat6 &P0) : q(q0.normalized()), P(P0), p_(p) {}

// inverse GRP map (C&M Sec. III)
Quaterniond Usque::grp2q(const Vector3d &dp) const
{
    const double s = dp.squaredNorm(), a = p_.a, f = p_.f;
    const double w = (-a * s + f * std::sqrt(f * f + (1.0 - a * a) * s)) / (f * f + s);
    const Vector3d v = (a + w) / f * dp;
    return Quaterniond(w, v.x(), v.y(), v.z());
}

Vector3d Usque::q2grp(const Quaterniond &dq) const { return p_.f / (p_.a + dq.w()) * dq.vec(); }

static Quaterniond expmap(const Vector3d &rv)
{
    const double th = rv.norm();
    if (th < 1e-300) return Quaterniond::Identity();
    return Quaterniond(Eigen::AngleAxisd(th, rv / th));
}

bool Usque::step(double dt, const Vector3d &w, const Vector3d *acc, const Vector3d *mag)
{
    constexpr int n = 6, ns = 13;
    mag_dt_ += dt;
    const double sv2 = p_.sigma_v * p_.sigma_v + p_.sigma_rel * p_.sigma_rel * w.squaredNorm(), su2 = p_.sigma_u * p_.sigma_u;
    // discrete noise of the step (Farrenkopf), split in two halves: C&M's Q-bar = Q/2 is added
    // before the sigma points are drawn and again after the propagation
    Mat6 Q = Mat6::Zero();
    Q.topLeftCorner<3, 3>() = (sv2 * dt + su2 * dt * dt * dt / 3.0) * Matrix3d::Identity();
    Q.topRightCorner<3, 3>() = -0.5 * su2 * dt * dt * Matrix3d::Identity();
    Q.bottomLeftCorner<3, 3>() = Q.topRightCorner<3, 3>();
    Q.bottomRightCorner<3, 3>() = su2 * dt * Matrix3d::Identity();
    Q *= 0.5;

    const double c = n + p_.lambda;
    Eigen::LLT<Mat6> llt(c * (P + Q));
    if (llt.info() != Eigen::Success) return false;
    const Mat6 S = llt.matrixL();

    // sigma points of the full state: attitude quaternion and bias
    Eigen::Matrix<double, 6, ns> X;
    X.col(0) << Vector3d::Zero(), bias;
    for (int i = 0; i < n; i++) {
        X.col(1 + i) = X.col(0) + S.col(i);
        X.col(1 + n + i) = X.col(0) - S.col(i);
    }
    Quaterniond qs[ns];
    for (int j = 0; j < ns; j++) {
        const Quaterniond qj = q * grp2q(X.col(j).head<3>());
        const Vector3d wj = w - X.col(j).tail<3>();
        qs[j] = (qj * expmap(wj * dt)).normalized();
    }
    // back to GRPs relative to the propagated sigma point 0
    const Quaterniond q0p = qs[0];
    Quaterniond dqs[ns];
    for (int j = 0; j < ns; j++) {
        Quaterniond d = q0p.conjugate() * qs[j];
        dqs[j] = d;
        X.col(j).head<3>() = q2grp(d);
    }
    VectorXd W(ns);
    W.setConstant(0.5 / c);
    W(0) = p_.lambda / c;
    const Vec6 xm = X * W;
    const Eigen::Matrix<double, 6, ns> dX = X.colwise() - xm;
    Mat6 Pm = dX * W.asDiagonal() * dX.transpose() + Q;

    // gravity: unscented update with the two components of the direction orthogonal to up
    const Matrix3d R0 = q0p.toRotationMatrix();
    const Vector3d up = R0.transpose() * Vector3d(0, 0, -1);
    Vec6 xp = xm;
    Vector3d lp = acc_lp;
    double new_age = lp_age;
    if (acc) {
        // low-pass of the accelerometer in the sensor frame, its state turned with the
        // mean's gyro increment (a vector fixed in inertial space)
        const Quaterniond e0 = expmap((w - bias) * dt);
        lp = e0.conjugate() * acc_lp;
        // the first reading taken whole, then a running mean (tau = the low-pass' age) until
        // the age reaches acc_tau, the first-order low-pass after that
        double al = 1.0, age = 0;
        if (have_lp) {
            const double tau = std::min(lp_age > 0 ? lp_age : dt, p_.acc_tau);
            if (tau > 0) al = dt / (tau + dt);
            age = tau + dt;
        }
        lp += al * (*acc - lp);
        new_age = age;
        // any orthonormal basis of the plane orthogonal to up gives the same update
        Vector3d e1 = up.unitOrthogonal(), e2 = up.cross(e1);
        Eigen::Matrix<double, 2, ns> Y;
        for (int j = 0; j < ns; j++) {
            const Vector3d g = dqs[j].conjugate() * up;  // R_j^T (0,0,-1)
            Y(0, j) = e1.dot(g);
            Y(1, j) = e2.dot(g);
        }
        const double an = lp.norm(), e = an - p_.gravity;
        double var = (p_.sigma_acc * p_.sigma_acc + p_.acc_adapt * e * e) / (an * an);
        if (p_.acc_tau > 0) var *= std::max(1.0, 2.0 * p_.acc_tau / dt);
        const Vector3d u = lp / an;
        const Eigen::Vector2d z(e1.dot(u), e2.dot(u));
        const Eigen::Vector2d ym = Y * W;
        const Eigen::Matrix<double, 2, ns> dY = Y.colwise() - ym;
        const Eigen::Matrix2d Pvv = dY * W.asDiagonal() * dY.transpose() + var * Eigen::Matrix2d::Identity();
        const Eigen::Matrix<double, 6, 2> Pxy = dX * W.asDiagonal() * dY.transpose();
        Eigen::LLT<Eigen::Matrix2d> lv(Pvv);
        if (lv.info() != Eigen::Success) return false;
        const Eigen::Matrix<double, 6, 2> K = lv.solve(Pxy.transpose()).transpose();  // Pxy Pvv^-1
        xp = xm + K * (z - ym);
        // half of a non-gross attitude correction carried into the low-pass (om_usque.c)
        const Vector3d dp = (K * (z - ym)).head<3>();
        if (dp.squaredNorm() <= 1e-4) lp -= 0.5 * dp.cross(lp);
        Pm = Pm - K * Pvv * K.transpose();
        Pm = 0.5 * (Pm + Pm.transpose());
    }
    // heading, after the gravity update: the reading levelled with the corrected attitude
    // q1 = q0+ dq(dp+); linear scalar update of the error (y = down1 . (dp - dp+)), gain on the vertical
    if (mag) {
        const Quaterniond q1 = (q0p * grp2q(xp.head<3>())).normalized();
        const Matrix3d R1 = q1.toRotationMatrix();
        const Vector3d down = R1.transpose() * Vector3d(0, 0, 1);
        const Vector3d me = R1 * *mag;
        const double mh2 = me.x() * me.x() + me.y() * me.y();
        const Matrix3d Pa = Pm.topLeftCorner<3, 3>();
        const double tilt = std::max(0.0, 0.5 * (Pa.trace() - down.dot(Pa * down)));
        const double y = -std::atan2(me.y(), me.x());
        // noise density: variance x mag_noise_dt / (time since the previous magnetometer reading)
        const double scale = p_.mag_noise_dt > 0 && mag_dt_ > 0 ? p_.mag_noise_dt / mag_dt_ : 1.0;
        mag_dt_ = 0;
        const double r = scale * p_.sigma_mag * p_.sigma_mag / mh2 + me.z() * me.z() / mh2 * tilt;
        Vec6 h = Vec6::Zero();
        h.head<3>() = down;
        const Vec6 b = Pm * h;
        const double s = h.dot(b) + r;
        Vec6 K = b / s;
        K.head<3>() = down * down.dot(K.head<3>());
        K.tail<3>() = down * down.dot(K.tail<3>());
        xp += K * y;
        Pm = Pm - K * b.transpose() - b * K.transpose() + s * K * K.transpose();
        Pm = 0.5 * (Pm + Pm.transpose());
    }
    if (acc) {
        acc_lp = lp;
        lp_age = new_age;
        have_lp = true;
    } else {
        acc_lp = expmap((w - bias) * dt).conjugate() * acc_lp;
    }
    // error reset
    q = (q0p * grp2q(xp.head<3>())).normalized();
    bias = xp.tail<3>();
    P = Pm;
    return true;
}

}  // namespace ref
}  // namespace om
