// ref_request.cpp - double-precision Eigen references for QUEST / REQUEST (see the header).
#include "ref/ref_request.hpp"

#include <Eigen/Eigenvalues>
#include <cmath>

namespace om {
namespace ref {

namespace {

Eigen::Matrix3d quat_to_R(const Eigen::Vector4d &q)
{
    // Hamilton, scalar first: active rotation sensor -> earth
    Eigen::Quaterniond e(q(0), q(1), q(2), q(3));
    return e.normalized().toRotationMatrix();
}

Eigen::Vector4d qmul(const Eigen::Vector4d &a, const Eigen::Vector4d &b)
{
    return Eigen::Vector4d(a(0) * b(0) - a(1) * b(1) - a(2) * b(2) - a(3) * b(3),
                           a(0) * b(1) + a(1) * b(0) + a(2) * b(3) - a(3) * b(2),
                           a(0) * b(2) - a(1) * b(3) + a(2) * b(0) + a(3) * b(1),
                           a(0) * b(3) + a(1) * b(2) - a(2) * b(1) + a(3) * b(0));
}

Eigen::Vector4d top_eigenvector(const Eigen::Matrix4d &K, double *lam)
{
    Eigen::SelfAdjointEigenSolver<Eigen::Matrix4d> es(K);
    if (lam) *lam = es.eigenvalues()(3);
    Eigen::Vector4d v = es.eigenvectors().col(3);
    return v(0) < 0 ? Eigen::Vector4d(-v) : v;
}

}  // namespace

Eigen::Matrix4d davenport_k(const std::vector<Eigen::Vector3d> &b, const std::vector<Eigen::Vector3d> &r,
                            const std::vector<double> &w)
{
    // g(q) = sum w r.(R(q) b); with B = sum w b r^T (Shuster), sigma = tr B, S = B + B^T,
    // z = sum w b x r: K = [[sigma, z^T], [z, S - sigma I]] in (w, x, y, z) order.
    Eigen::Matrix3d B = Eigen::Matrix3d::Zero();
    Eigen::Vector3d z = Eigen::Vector3d::Zero();
    for (size_t i = 0; i < b.size(); i++) {
        Eigen::Vector3d bu = b[i].normalized(), ru = r[i].normalized();
        B += w[i] * bu * ru.transpose();
        z += w[i] * bu.cross(ru);
    }
    double sigma = B.trace();
    Eigen::Matrix4d K;
    K(0, 0) = sigma;
    K.block<1, 3>(0, 1) = z.transpose();
    K.block<3, 1>(1, 0) = z;
    K.block<3, 3>(1, 1) = B + B.transpose() - sigma * Eigen::Matrix3d::Identity();
    return K;
}

Eigen::Vector4d qmethod(const std::vector<Eigen::Vector3d> &b, const std::vector<Eigen::Vector3d> &r,
                        const std::vector<double> &w, double *lambda_max)
{
    double ws = 0;
    for (double x : w) ws += x;
    std::vector<double> wn(w);
    for (double &x : wn) x /= ws;
    return top_eigenvector(davenport_k(b, r, wn), lambda_max);
}

void RequestRef::update(double t, const Eigen::Vector3d &gyro, const Eigen::Vector3d &acc, const Eigen::Vector3d &mag)
{
    const Eigen::Vector3d down(0, 0, 1), north(1, 0, 0);
    if (!init) {
        // TRIAD from the first sample, then K of that attitude alone (three axes, weight 1)
        Eigen::Vector3d d = (-acc).normalized();
        Eigen::Vector3d e = d.cross(mag).normalized();
        Eigen::Vector3d n = e.cross(d);
        Eigen::Matrix3d R;
        R.row(0) = n;
        R.row(1) = e;
        R.row(2) = d;
        Eigen::Quaterniond qe(R);
        q = Eigen::Vector4d(qe.w(), qe.x(), qe.y(), qe.z());
        if (q(0) < 0) q = -q;
        std::vector<Eigen::Vector3d> bb, rr;
        for (int i = 0; i < 3; i++) {
            rr.push_back(Eigen::Vector3d::Unit(i));
            bb.push_back(R.transpose() * Eigen::Vector3d::Unit(i));
        }
        K = davenport_k(bb, rr, {1.0 / 3, 1.0 / 3, 1.0 / 3});
        m = 1;
        init = true;
        t_prev = t;
        return;
    }
    double dt = t - t_prev;
    t_prev = t;
    // propagation: q <- q (x) dq, K <- Phi K Phi^T with Phi the right-multiplication matrix of dq
    Eigen::Vector3d rv = gyro * dt;
    double th = rv.norm();
    Eigen::Vector4d dq(std::cos(th / 2), 0, 0, 0);
    if (th > 0) dq.tail<3>() = rv / th * std::sin(th / 2);
    Eigen::Matrix4d Phi;
    for (int j = 0; j < 4; j++) Phi.col(j) = qmul(Eigen::Vector4d::Unit(j), dq);
    K = Phi * K * Phi.transpose();
    q = qmul(q, dq).normalized();
    // observations
    Eigen::Matrix3d R = quat_to_R(q);
    Eigen::Vector3d down_est = R.transpose() * down, north_est = R.transpose() * north;
    Eigen::Vector3d down_m = (-acc).normalized();
    Eigen::Vector3d mu = mag.normalized();
    Eigen::Vector3d h = (mu - mu.dot(down_m) * down_m).normalized();
    Eigen::Vector3d h_est = (north_est - north_est.dot(down_m) * down_m).normalized();
    std::vector<Eigen::Vector3d> bb = {down_m, down_est, h, h_est}, rr = {down, down, north, north};
    std::vector<double> ww = {w_acc, 1 - w_acc, w_mag, 1 - w_mag};
    double dm = 0;
    for (double x : ww) dm += x;
    Eigen::Matrix4d dK = davenport_k(bb, rr, ww);
    // fading memory (Bar-Itzhack): rho = tau / (tau + dt); new weight dt / tau
    double rho = memory_s / (memory_s + dt);
    double mnew = rho * m + dm * dt / memory_s;
    K = (rho * m * K + (dt / memory_s) * dK) / mnew;
    m = mnew;
    since += dm * (dt / memory_s) / mnew;
    if (since < solve_fraction) return;
    since = 0;
    Eigen::Vector4d qn = top_eigenvector(K, nullptr);
    q = qn.dot(q) < 0 ? Eigen::Vector4d(-qn) : qn;
}

}  // namespace ref
}  // namespace om
