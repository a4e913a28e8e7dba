// pcrb.cpp - posterior Cramer-Rao bound of the attitude/bias model; see pcrb.hpp.
//
// Method ("state how"):
// - State: x = [dtheta; b_g; b_a; b_m] (body-frame attitude error, q_true = q (x) exp(dtheta/2);
//   gyro, accelerometer and magnetometer biases). The gyro is the input: the error dynamics
//   are linear with additive Gaussian noise, Phi_k from the TRUE rate of the step (exact
//   exp([w x] dt) and coupling -(I dt - [w x] c1 + [w x]^2 c2)), Q_k Farrenkopf's discrete
//   noise for the step's dt (sigma_v^2 dt + sigma_u^2 dt^3/3, -sigma_u^2 dt^2/2, sigma_u^2 dt),
//   acc/mag bias random walks rw^2 dt. Measurements: the raw vectors f = R^T(-g) + b_a + n_a,
//   m = R^T B + b_m + n_m with per-sample std sigma_acc, sigma_mag (so a direction carries
//   (I - u u^T)|v|^2/sigma^2, the same as the normalised vector with std sigma/|v|).
// - For additive Gaussian noise and linear dynamics the Tichavsky-Muravchik-Nehorai (1998)
//   information recursion J_{k+1} = (Q + Phi J_k^-1 Phi^T)^-1 + E[H^T R^-1 H] is the Riccati
//   recursion with H evaluated along the truth; it is run in covariance (Joseph) form from the
//   prior P0 (p0_att, p0_bias, acc/mag bias0). The bound reported is sqrt(trace) of the
//   attitude block: a lower bound on the RMS TOTAL rotation angle |dtheta| = om_quat_angle.
// - Comparison (mekf_vs_pcrb_runs): MEKF error = om_quat_angle(estimate, truth) (total angle,
//   atan2 form, not per axis, not mean |e|), squared and averaged over the second half of every
//   run, against the squared bound averaged over the same samples; ratio = sqrt of the two
//   means (MSE against mean bound, both averages linear in the squares). Its Monte-Carlo
//   standard error comes from the spread of the per-run mean squares (pcrb.hpp).
// - Checks: closed forms in the static linear-Gaussian cases (test/ref/test_pcrb.cpp: the
//   steady-state Riccati root for angle random walk, batch least squares for a constant bias),
//   the MEKF's own covariance against the bound (same recursion, 1%), and the MEKF's error
//   over 300 runs (test_mekf_steady_state_within_20pct_of_pcrb).
// - Finding (the old 0.873): the bound was right; 10 runs of a scenario whose error is
//   correlated over the whole run (Table 1's gyro: bias learnt over minutes) have a
//   Monte-Carlo standard error of ~0.15 on the ratio. 300 runs: 1.018 +- 0.039.
#include "ref/pcrb.hpp"

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <vector>

extern "C" {
#include "openmotion/om_mekf.h"
}

namespace om {
namespace ref {

using M3 = Eigen::Matrix3d;
using V3 = Eigen::Vector3d;
using MX = Eigen::Matrix<double, 12, 12>; /* [dtheta; gyro bias; acc bias; mag bias] */

static M3 skew(const V3 &v)
{
    M3 s;
    s << 0, -v.z(), v.y(), v.z(), 0, -v.x(), -v.y(), v.x(), 0;
    return s;
}

static Eigen::Quaterniond eq(const om_quat &q) { return Eigen::Quaterniond(q.w, q.x, q.y, q.z); }

/* Joseph-form measurement update, kept exactly symmetric */
template <int N>
static void meas(MX &P, const Eigen::Matrix<double, N, 12> &H, const Eigen::Matrix<double, N, N> &R)
{
    Eigen::Matrix<double, N, N> S = H * P * H.transpose() + R;
    Eigen::Matrix<double, 12, N> K = P * H.transpose() * S.inverse();
    MX A = MX::Identity() - K * H;
    MX Pn = A * P * A.transpose() + K * R * K.transpose();
    P = 0.5 * (Pn + Pn.transpose());
}

bool pcrb(const om::sim::Output &o, const PcrbModel &m, std::vector<double> &att, std::vector<double> *bias)
{
    size_t n = o.truth_ned.size();
    if (n < 2 || o.t.size() != n || o.samples.size() != n) return false;
    double B = o.spec.field_ut, dip = o.spec.dip_deg * M_PI / 180.0;
    V3 Bn(B * std::cos(dip), 0, B * std::sin(dip)), g(0, 0, -m.gravity);
    MX P = MX::Zero();
    P.block<3, 3>(0, 0) = m.p0_att_rad * m.p0_att_rad * M3::Identity();
    P.block<3, 3>(3, 3) = m.p0_bias_rad_s * m.p0_bias_rad_s * M3::Identity();
    P.block<3, 3>(6, 6) = m.acc_bias0 * m.acc_bias0 * M3::Identity();
    P.block<3, 3>(9, 9) = m.mag_bias0 * m.mag_bias0 * M3::Identity();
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
            MX Phi = MX::Identity();
            Phi.block<3, 3>(0, 0) = d.toRotationMatrix().transpose();
            Phi.block<3, 3>(0, 3) = -(M3::Identity() * dt - W * c1 + W * W * c2);
            MX Q = MX::Zero();
            Q.block<3, 3>(0, 0) = (sv2 * dt + su2 * dt * dt * dt / 3.0) * M3::Identity();
            Q.block<3, 3>(0, 3) = -(su2 * dt * dt / 2.0) * M3::Identity();
            Q.block<3, 3>(3, 0) = Q.block<3, 3>(0, 3);
            Q.block<3, 3>(3, 3) = su2 * dt * M3::Identity();
            Q.block<3, 3>(6, 6) = m.acc_bias_rw * m.acc_bias_rw * dt * M3::Identity();
            Q.block<3, 3>(9, 9) = m.mag_bias_rw * m.mag_bias_rw * dt * M3::Identity();
            MX Pn = Phi * P * Phi.transpose() + Q;
            P = 0.5 * (Pn + Pn.transpose());
        }
        M3 Rt = q.toRotationMatrix().transpose();
        const om_imu_sample &s = o.samples[k];
        if (s.has & OM_HAS_ACC) {
            // raw reading f = R^T (-g) + b_a + n_a: d f / d dtheta = [f x], d f / d b_a = I
            Eigen::Matrix<double, 3, 12> H = Eigen::Matrix<double, 3, 12>::Zero();
            H.block<3, 3>(0, 0) = skew(Rt * (-g));
            H.block<3, 3>(0, 6) = M3::Identity();
            meas<3>(P, H, m.sigma_acc * m.sigma_acc * M3::Identity());
        }
        if (m.use_mag && (s.has & OM_HAS_MAG)) {
            if (m.full_mag) {
                // raw reading m = R^T B + b_m + n_m
                Eigen::Matrix<double, 3, 12> H = Eigen::Matrix<double, 3, 12>::Zero();
                H.block<3, 3>(0, 0) = skew(Rt * Bn);
                H.block<3, 3>(0, 9) = M3::Identity();
                meas<3>(P, H, m.sigma_mag * m.sigma_mag * M3::Identity());
            } else {
                V3 d = Rt * V3(0, 0, 1);
                Eigen::Matrix<double, 1, 12> H = Eigen::Matrix<double, 1, 12>::Zero();
                H.leftCols<3>() = d.transpose();
                double bh = B * std::cos(dip);
                Eigen::Matrix<double, 1, 1> R;
                R(0, 0) = m.sigma_mag * m.sigma_mag / (bh * bh);
                meas<1>(P, H, R);
            }
        }
        att[k] = std::sqrt(std::max(0.0, P.block<3, 3>(0, 0).trace()));
        if (bias) (*bias)[k] = std::sqrt(std::max(0.0, P.block<3, 3>(3, 3).trace()));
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
    double se_f = 0, se_b = 0, se_full = 0, se_p = 0;
    long cnt = 0;
    std::vector<double> run_x, run_y; /* per run: mean-square error, mean squared bound */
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
        fc.obs.mag_noise_dt_s = 0; // the simulated white noise, per reading at the run's rate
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
        double rx = 0, ry = 0;
        for (size_t k = 0; k < n; k++) {
            om_status st = om_mekf_update(&f, &o.samples[k]);
            (void)st;
            if (k >= n / 2) {
                double e = double(om_quat_angle(om_mekf_get_quat(&f), o.truth_ned[k]));
                om_real p[36];
                om_mekf_get_cov(&f, p);
                se_f += e * e;
                se_b += b[k] * b[k];
                se_full += bf[k] * bf[k];
                se_p += double(p[0]) + double(p[7]) + double(p[14]);
                rx += e * e;
                ry += (m.full_mag ? bf[k] * bf[k] : b[k] * b[k]);
                cnt++;
            }
        }
        run_x.push_back(rx / double(n - n / 2));
        run_y.push_back(ry / double(n - n / 2));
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
    out.mekf_cov_rms_rad = std::sqrt(std::max(0.0, se_p / double(cnt)));
    size_t N = run_x.size();
    if (N >= 2) {
        double sx = 0, sy = 0, ss = 0;
        for (size_t r = 0; r < N; r++) {
            sx += run_x[r];
            sy += run_y[r];
        }
        double rho = sx / sy;
        for (size_t r = 0; r < N; r++) ss += (run_x[r] - rho * run_y[r]) * (run_x[r] - rho * run_y[r]);
        double se_rho = std::sqrt(ss / (double(N) * double(N - 1))) / (sy / double(N));
        out.ratio_se = rho > 0 ? se_rho / (2.0 * std::sqrt(rho)) : 0;
    }
    return true;
}

}  // namespace ref
}  // namespace om
