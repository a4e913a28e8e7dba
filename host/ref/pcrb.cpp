// pcrb.cpp - posterior Cramer-Rao bound of the attitude/bias model; see pcrb.hpp.
#include "ref/pcrb.hpp"

#include <Eigen/Dense>
#include <cmath>

extern "C" {
#include "openmotion/om_mekf.h"
}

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

static Eigen::Quaterniond eq(const om_quat &q) { return Eigen::Quaterniond(q.w, q.x, q.y, q.z); }

template <int N>
static void meas(M6 &P, const Eigen::Matrix<double, N, 6> &H, const Eigen::Matrix<double, N, N> &R)
{
    Eigen::Matrix<double, N, N> S = H * P * H.transpose() + R;
    Eigen::Matrix<double, 6, N> K = P * H.transpose() * S.inverse();
    M6 A = M6::Identity() - K * H;
    M6 Pn = A * P * A.transpose() + K * R * K.transpose();
    P = 0.5 * (Pn + Pn.transpose());
}

bool pcrb(const om::sim::Output &o, const PcrbModel &m, std::vector<double> &att, std::vector<double> *bias)
{
    size_t n = o.truth_ned.size();
    if (n < 2 || o.t.size() != n) return false;
    double B = o.spec.field_ut, dip = o.spec.dip_deg * M_PI / 180.0;
    V3 Bn(B * std::cos(dip), 0, B * std::sin(dip)), g(0, 0, -m.gravity);
    M6 P = M6::Zero();
    P.topLeftCorner<3, 3>() = m.p0_att_rad * m.p0_att_rad * M3::Identity();
    P.bottomRightCorner<3, 3>() = m.p0_bias_rad_s * m.p0_bias_rad_s * M3::Identity();
    att.assign(n, 0);
    if (bias) bias->assign(n, 0);
    double sv2 = m.sigma_v * m.sigma_v, su2 = m.sigma_u * m.sigma_u;
    for (size_t k = 0; k < n; k++) {
        Eigen::Quaterniond q = eq(o.truth_ned[k]).normalized();
        if (k > 0) {
            double dt = o.t[k] - o.t[k - 1];
            // true body rate over the step from the truth: q_k = q_{k-1} exp(w dt/2)
            Eigen::Quaterniond d = eq(o.truth_ned[k - 1]).normalized().conjugate() * q;
            if (d.w() < 0) d.coeffs() = -d.coeffs();
            Eigen::AngleAxisd aa(d);
            V3 w = dt > 0 ? V3(aa.axis() * aa.angle() / dt) : V3::Zero();
            M3 W = skew(w);
            double wn = w.norm(), th = wn * dt, c1, c2;
            if (th < 1e-2) {
                c1 = dt * dt * (0.5 - th * th / 24.0);
                c2 = dt * dt * dt * (1.0 / 6.0 - th * th / 120.0);
            } else {
                c1 = (1 - std::cos(th)) / (wn * wn);
                c2 = (th - std::sin(th)) / (wn * wn * wn);
            }
            M6 Phi = M6::Identity();
            Phi.topLeftCorner<3, 3>() = d.toRotationMatrix().transpose();
            Phi.topRightCorner<3, 3>() = -(M3::Identity() * dt - W * c1 + W * W * c2);
            M6 Q = M6::Zero();
            Q.topLeftCorner<3, 3>() = (sv2 * dt + su2 * dt * dt * dt / 3.0) * M3::Identity();
            Q.topRightCorner<3, 3>() = -(su2 * dt * dt / 2.0) * M3::Identity();
            Q.bottomLeftCorner<3, 3>() = Q.topRightCorner<3, 3>();
            Q.bottomRightCorner<3, 3>() = su2 * dt * M3::Identity();
            M6 Pn = Phi * P * Phi.transpose() + Q;
            P = 0.5 * (Pn + Pn.transpose());
        }
        M3 Rt = q.toRotationMatrix().transpose();
        const om_imu_sample &s = o.samples[k];
        if (s.has & OM_HAS_ACC) {
            V3 v = Rt * (-g.normalized());
            Eigen::Matrix<double, 3, 6> H = Eigen::Matrix<double, 3, 6>::Zero();
            H.leftCols<3>() = skew(v);
            double r = m.sigma_acc * m.sigma_acc / (m.gravity * m.gravity);
            meas<3>(P, H, r * M3::Identity());
        }
        if (m.use_mag && (s.has & OM_HAS_MAG)) {
            if (m.full_mag) {
                V3 bs = Rt * Bn.normalized();
                Eigen::Matrix<double, 3, 6> H = Eigen::Matrix<double, 3, 6>::Zero();
                H.leftCols<3>() = skew(bs);
                double r = m.sigma_mag * m.sigma_mag / (B * B);
                meas<3>(P, H, r * M3::Identity());
            } else {
                V3 d = Rt * V3(0, 0, 1);
                Eigen::Matrix<double, 1, 6> H = Eigen::Matrix<double, 1, 6>::Zero();
                H.leftCols<3>() = d.transpose();
                double bh = B * std::cos(dip);
                Eigen::Matrix<double, 1, 1> R;
                R(0, 0) = m.sigma_mag * m.sigma_mag / (bh * bh);
                meas<1>(P, H, R);
            }
        }
        att[k] = std::sqrt(std::max(0.0, P.topLeftCorner<3, 3>().trace()));
        if (bias) (*bias)[k] = std::sqrt(std::max(0.0, P.bottomRightCorner<3, 3>().trace()));
    }
    return true;
}

bool mekf_vs_pcrb(const om::sim::Config &cfg, const PcrbModel &m, int runs, PcrbCheck &out, std::string &err)
{
    std::vector<om::sim::Output> v(size_t(std::max(runs, 0)));
    for (int r = 0; r < runs; r++) {
        om::sim::Config c = cfg;
        c.seed = cfg.seed + uint64_t(r);
        if (!om::sim::simulate(c, v[size_t(r)], err)) return false;
    }
    return mekf_vs_pcrb_runs(v, m, out, err);
}

bool mekf_vs_pcrb_runs(const std::vector<om::sim::Output> &runs, const PcrbModel &m, PcrbCheck &out,
                       std::string &err)
{
    double se_f = 0, se_b = 0, se_full = 0;
    long cnt = 0;
    out = PcrbCheck();
    for (const om::sim::Output &o : runs) {
        std::vector<double> b, bf;
        PcrbModel mf = m;
        mf.full_mag = true;
        /* with m.full_mag both bounds are the same computation: do it once */
        if (!pcrb(o, m, b) || !(m.full_mag ? (bf = b, true) : pcrb(o, mf, bf))) {
            err = "pcrb: bad simulation output";
            return false;
        }
        om_mekf_config fc = OM_MEKF_CONFIG_DEFAULT;
        fc.use_mag = m.use_mag ? 1 : 0;
        fc.sigma_v_rad_s = om_real(m.sigma_v);
        fc.sigma_u_rad_s2 = om_real(m.sigma_u);
        fc.sigma_rel_sqrt_s = 0;
        fc.acc_tau_s = 0;
        fc.obs.acc_adapt = 0;
        fc.obs.sigma_acc_m_s2 = om_real(m.sigma_acc);
        fc.obs.sigma_mag_ut = om_real(m.sigma_mag);
        fc.obs.acc_gate_m_s2 = om_real(1e3);
        fc.obs.mag_norm_gate = om_real(1e3);
        fc.obs.mag_dip_gate_rad = om_real(10.0);
        fc.nis_acc = 0;
        fc.nis_mag = 0;
        fc.rest_gyro_rad_s = 0;
        fc.mag_holdoff_s = 0;
        fc.relevel_rad = om_real(M_PI);
        fc.p0_att_rad = om_real(m.p0_att_rad);
        fc.p0_bias_rad_s = om_real(m.p0_bias_rad_s);
        fc.max_dt_s = om_real(1.0);
        fc.mag_vector = m.full_mag ? 1 : 0;
        fc.obs.field_tau_s = om_real(1e9); /* known field: no learning drift */
        om_mekf f;
        if (om_mekf_init(&f, &fc) != OM_OK) {
            err = "pcrb: MEKF configuration refused";
            return false;
        }
        // start from the truth perturbed by the prior (fixed draw per run: 1 sigma on each axis)
        double a = m.p0_att_rad;
        om_quat q0 = om_quat_mul(o.truth_ned[0], om_quat_from_rotvec(om_v3(om_real(a), om_real(-a), om_real(a))));
        /* the simulation's field is known (as the paper's reference vectors are) */
        if (om_mekf_set_field(&f, om_real(o.spec.field_ut), om_real(o.spec.dip_deg * M_PI / 180.0)) != OM_OK ||
            om_mekf_set_quat(&f, q0) != OM_OK) {
            err = "pcrb: bad initial attitude";
            return false;
        }
        size_t n = o.samples.size();
        for (size_t k = 0; k < n; k++) {
            om_status st = om_mekf_update(&f, &o.samples[k]);
            (void)st;
            if (k >= n / 2) {
                double e = double(om_quat_angle(om_mekf_get_quat(&f), o.truth_ned[k]));
                se_f += e * e;
                se_b += b[k] * b[k];
                se_full += bf[k] * bf[k];
                cnt++;
            }
        }
        out.runs++;
    }
    if (cnt == 0) {
        err = "pcrb: no samples";
        return false;
    }
    out.mekf_rms_rad = std::sqrt(se_f / double(cnt));
    out.pcrb_rms_rad = std::sqrt(se_b / double(cnt));
    out.pcrb_full_rms_rad = std::sqrt(se_full / double(cnt));
    /* the MEKF ran with the magnetometer model of m (heading-only or vector): compare it
       with the bound of the same information */
    out.ratio = out.mekf_rms_rad / (m.full_mag ? out.pcrb_full_rms_rad : out.pcrb_rms_rad);
    return true;
}

}  // namespace ref
}  // namespace om
