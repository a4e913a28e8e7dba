// ref_pf.cpp - see ref_pf.hpp.
#include "ref/ref_pf.hpp"

#include <algorithm>
#include <cmath>

namespace om {
namespace ref {

namespace {

Eigen::Quaterniond grp_to_quat(const Eigen::Vector3d &p)
{
    // Crassidis & Markley 2003 eq. 34 with a = 1, f = 4
    double p2 = p.squaredNorm();
    double w = (16.0 - p2) / (16.0 + p2);
    Eigen::Vector3d v = p * (1.0 + w) / 4.0;
    return Eigen::Quaterniond(w, v.x(), v.y(), v.z());
}

Eigen::Vector3d quat_to_grp(Eigen::Quaterniond q)
{
    if (q.w() < 0) q.coeffs() = -q.coeffs();
    return 4.0 * q.vec() / (1.0 + q.w());
}

Eigen::Quaterniond exp_rv(const Eigen::Vector3d &rv)
{
    double th = rv.norm();
    if (th < 1e-12) return Eigen::Quaterniond(1, 0.5 * rv.x(), 0.5 * rv.y(), 0.5 * rv.z()).normalized();
    Eigen::Vector3d ax = rv / th;
    return Eigen::Quaterniond(Eigen::AngleAxisd(th, ax));
}

Eigen::Vector3d up_of(const Eigen::Quaterniond &q)
{
    return q.conjugate() * Eigen::Vector3d(0, 0, -1);  // R^T (0,0,-1)
}

}  // namespace

RefPf::RefPf(const PfParams &p, size_t n) : par_(p), part_(n)
{
    om_rng_seed(&rng_, static_cast<uint64_t>(p.seed));
    q_ = pend_ = Eigen::Quaterniond::Identity();
    b_.setZero();
}

double RefPf::normal() { return static_cast<double>(om_rng_normal(&rng_)); }

// three draws in order (constructor arguments have no evaluation order)
static Eigen::Vector3d normal3(RefPf &r, double (RefPf::*fn)())
{
    Eigen::Vector3d v;
    v.x() = (r.*fn)();
    v.y() = (r.*fn)();
    v.z() = (r.*fn)();
    return v;
}

void RefPf::set_quat(const Eigen::Quaterniond &q)
{
    q_ = q.normalized();
    if (q_.w() < 0) q_.coeffs() = -q_.coeffs();
    for (auto &x : part_) {
        Eigen::Vector3d e = normal3(*this, &RefPf::normal);
        Eigen::Vector3d b = normal3(*this, &RefPf::normal);
        x.p = e * par_.sigma_att0;
        if (x.p.norm() > 3.9) x.p *= 3.9 / x.p.norm();
        x.b = b_ + b * par_.sigma_bias0;
        x.lw = 0;
    }
    off_ = std::log(static_cast<double>(part_.size()));
    neff_ = static_cast<double>(part_.size());
    pend_ = Eigen::Quaterniond::Identity();
    P_ = Eigen::Matrix3d::Identity() * par_.sigma_att0 * par_.sigma_att0;
}

void RefPf::update(const Eigen::Vector3d &gyro, const Eigen::Vector3d &acc, bool has_acc, double dt)
{
    update(gyro, acc, has_acc, Eigen::Vector3d::Zero(), false, dt);
}

void RefPf::update(const Eigen::Vector3d &gyro, const Eigen::Vector3d &acc, bool has_acc, const Eigen::Vector3d &mag,
                   bool has_mag, double dt)
{
    Eigen::Quaterniond da = exp_rv((gyro - b_) * dt);
    Eigen::Quaterniond qp = (q_ * da).normalized();
    Eigen::Quaterniond L = da.conjugate() * pend_.conjugate();
    // process noise: the gyro's white noise plus the integration error of holding the rate
    // over dt while it moves by dw (|dw|^2 dt^2 / 12 per axis, less the noise's own 6 g^2 / dt)
    double dw2 = have_gyro_ ? (gyro - prev_gyro_).squaredNorm() : 0.0;
    prev_gyro_ = gyro;
    have_gyro_ = true;
    double g2 = par_.gyro_noise * par_.gyro_noise, ex = std::max(0.0, dw2 * dt - 6.0 * g2);
    double sg = std::sqrt(g2 * dt + ex * dt / 12.0), sb = 0;
    brw_s_ += dt;
    if (brw_s_ >= static_cast<double>(OM_R(0.1))) {
        sb = par_.bias_rw * std::sqrt(brw_s_);
        brw_s_ = 0;
    }
    double kappa = 0;
    Eigen::Vector3d u(0, 0, 0), up = up_of(qp);
    if (has_acc) {
        double n = acc.norm(), e = n - par_.gravity;
        u = acc / n;
        kappa = n * n / (par_.sigma_acc * par_.sigma_acc + par_.acc_adapt * e * e);
    }
    // heading only: the reference's axes in the sensor frame, the reading levelled with its down
    double kmag = 0;
    const Eigen::Matrix3d Rt = qp.toRotationMatrix().transpose();
    const Eigen::Vector3d nn = Rt.col(0), ee = Rt.col(1), dd = Rt.col(2);
    Eigen::Vector3d mu(0, 0, 0), dmu(0, 0, 0);
    if (has_mag) {
        Eigen::Matrix3d Pp = P_ + Eigen::Matrix3d::Identity() * sg * sg;  // predicted cloud
        double tilt = 0.5 * (Pp.trace() - dd.dot(Pp * dd));
        Eigen::Vector3d mn = qp * mag;  // NED
        double mh2 = mn.x() * mn.x() + mn.y() * mn.y();
        kmag = 1.0 / (par_.sigma_mag * par_.sigma_mag / mh2 + mn.z() * mn.z() / mh2 * tilt);
        mu = (mag - dd * dd.dot(mag)).normalized();
        dmu = dd.cross(mu);
    }
    double s0 = 0, s2 = 0;
    Eigen::Vector4d sq = Eigen::Vector4d::Zero();
    Eigen::Vector3d sbias = Eigen::Vector3d::Zero(), sp = Eigen::Vector3d::Zero();
    Eigen::Matrix3d spp = Eigen::Matrix3d::Zero();
    for (auto &x : part_) {
        Eigen::Quaterniond d = L * grp_to_quat(x.p);
        Eigen::Vector3d c = (gyro - x.b) * dt;
        Eigen::Vector3d nz = normal3(*this, &RefPf::normal);
        d = d * exp_rv(c + nz * sg);
        if (d.w() < 0) d.coeffs() = -d.coeffs();
        if (sb > 0) {
            Eigen::Vector3d nb = normal3(*this, &RefPf::normal);
            x.b += nb * sb;
        }
        double lw = x.lw - off_;
        if (has_acc) lw += kappa * (up.dot(d * u) - 1.0);  // log of the gravity likelihood
        if (has_mag) {
            Eigen::Matrix3d R = d.toRotationMatrix();
            lw += 0.5 * kmag * (nn.dot(R * mu) + ee.dot(R * dmu) - dd.dot(R * dd)) - 0.5 * kmag;
        }
        x.lw = lw;
        double w = std::exp(lw);
        x.p = quat_to_grp(d);
        s0 += w;
        s2 += w * w;
        sq += w * Eigen::Vector4d(d.w(), d.x(), d.y(), d.z());
        sbias += w * x.b;
        sp += w * x.p;
        spp += w * x.p * x.p.transpose();
    }
    off_ = std::log(s0);
    neff_ = s0 * s0 / s2;
    b_ = sbias / s0;
    P_ = spp / s0 - (sp / s0) * (sp / s0).transpose();
    Eigen::Quaterniond qbar(sq(0), sq(1), sq(2), sq(3));
    qbar.normalize();
    q_ = (qp * qbar).normalized();
    if (q_.w() < 0) q_.coeffs() = -q_.coeffs();
    pend_ = qbar;
}

}  // namespace ref
}  // namespace om
