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
    const double sv2 = p_.sigma_v * p_.sigma_v + p_.sigma_rel * p_.sigma_rel * w.squaredNorm(), su2 = p_.sigma_u * p_.sigma_u;
    Mat6 Q = Mat6::Zero();
    Q.topLeftCorner<3, 3>() = (sv2 * dt + su2 * dt * dt * dt / 3.0) * Matrix3d::Identity();
    Q.topRightCorner<3, 3>() = -0.5 * su2 * dt * dt * Matrix3d::Identity();
    Q.bottomLeftCorner<3, 3>() = Q.topRightCorner<3, 3>();
    Q.bottomRightCorner<3, 3>() = su2 * dt * Matrix3d::Identity();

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

    // observations
    const Matrix3d R0 = q0p.toRotationMatrix();
    const Vector3d up = R0.transpose() * Vector3d(0, 0, -1), down = -up;
    int m = (acc ? 2 : 0) + (mag ? 1 : 0);
    Vec6 xp = xm;
    Vector3d lp = acc_lp;
    if (m > 0) {
        MatrixXd Y(m, ns);
        VectorXd z(m), r(m);
        int k = 0, km = -1;
        if (acc) {
            // low-pass of the accelerometer in the sensor frame, its state turned with the
            // mean's gyro increment (a vector fixed in inertial space)
            const Quaterniond e0 = expmap((w - bias) * dt);
            lp = e0.conjugate() * acc_lp;
            const double al = (have_lp && p_.acc_tau > 0) ? dt / (p_.acc_tau + dt) : 1.0;
            lp += al * (*acc - lp);
            // any orthonormal basis of the plane orthogonal to up gives the same update
            Vector3d e1 = up.unitOrthogonal(), e2 = up.cross(e1);
            for (int j = 0; j < ns; j++) {
                const Vector3d g = dqs[j].conjugate() * up;  // R_j^T (0,0,-1)
                Y(0, j) = e1.dot(g);
                Y(1, j) = e2.dot(g);
            }
            const double an = lp.norm(), e = an - p_.gravity;
            double var = (p_.sigma_acc * p_.sigma_acc + p_.acc_adapt * e * e) / (an * an);
            if (p_.acc_tau > 0) var *= std::max(1.0, 2.0 * p_.acc_tau / dt);
            const Vector3d u = lp / an;
            z(0) = e1.dot(u);
            z(1) = e2.dot(u);
            r(0) = r(1) = var;
            k = 2;
        }
        if (mag) {
            km = k;
            for (int j = 0; j < ns; j++) {
                // heading of the earth-frame error R0 dq_j R0^T: rotation about NED z
                Quaterniond de = q0p * dqs[j] * q0p.conjugate();
                if (de.w() < 0) de.coeffs() = -de.coeffs();
                Y(k, j) = 2.0 * std::atan2(de.z(), de.w());
            }
            const Vector3d me = R0 * *mag;
            const double mh2 = me.x() * me.x() + me.y() * me.y();
            const Matrix3d Pa = Pm.topLeftCorner<3, 3>();
            const double tilt = std::max(0.0, 0.5 * (Pa.trace() - down.dot(Pa * down)));
            z(k) = -std::atan2(me.y(), me.x());
            r(k) = p_.sigma_mag * p_.sigma_mag / mh2 + me.z() * me.z() / mh2 * tilt;
        }
        const VectorXd ym = Y * W;
        const MatrixXd dY = Y.colwise() - ym;
        const MatrixXd Pvv = dY * W.asDiagonal() * dY.transpose() + MatrixXd(r.asDiagonal());
        const MatrixXd Pxy = dX * W.asDiagonal() * dY.transpose();
        VectorXd nu = z - ym;
        if (km >= 0) nu(km) = std::remainder(nu(km), 2.0 * M_PI);
        Eigen::LLT<MatrixXd> lv(Pvv);
        if (lv.info() != Eigen::Success) return false;
        MatrixXd K = lv.solve(Pxy.transpose()).transpose();  // Pxy Pvv^-1
        if (km >= 0) {
            K.block(0, km, 3, 1) = down * (down.transpose() * K.block(0, km, 3, 1));
            K.block(3, km, 3, 1) = down * (down.transpose() * K.block(3, km, 3, 1));
        }
        xp = xm + K * nu;
        Pm = Pm - K * Pxy.transpose() - Pxy * K.transpose() + K * Pvv * K.transpose();
        Pm = 0.5 * (Pm + Pm.transpose());
    }
    if (acc) {
        acc_lp = lp;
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
