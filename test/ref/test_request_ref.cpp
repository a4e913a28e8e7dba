// test_request_ref.cpp - QUEST / REQUEST against independent double-precision Eigen references:
// Davenport's q-method (Eigen's symmetric eigen-solver) and REQUEST written with the 4x4 K
// propagated as Phi K Phi^T (the C code propagates the 3x3 B instead).
//
// Tolerances (derived, then checked against what we measure):
// - QUEST vs q-method: the eigenvector moves by ~dK/gap (gap = lambda1 - lambda2 of the
//   normalised K, down to ~1e-2 for the random vector sets here), with dK ~ 1e-6 in float
//   (Newton's stop at |dlambda| <= 1e-6 and ~10 eps of rounding in x and gamma). So the test
//   bounds error x gap: 2e-5 rad in float, 1e-12 in double (stop at 1e-12).
//   Measured: 5.1e-6 (float), 1.1e-14 (double).
// - REQUEST over 1e5 steps, float: B's rounding (~1e-7 per step) accumulates as a random walk
//   over the memory (heading: memory_s / w_mag = 20 s = 2000 steps at 100 Hz): ~5e-6, times
//   1/gap ~ 1 -> ~1e-5 rad; bound 5e-5 rad for the worst step. Double: 1e-10.
//   Measured: 2.4e-6 rad (float), 1.2e-13 rad (double) over 1e5 steps. Both solve at the default
//   solve_fraction (C: QUEST, reference: Eigen) and propagate with the gyro in between; a
//   reference solving at every step differs by 1e-3 rad, so the bound also pins the decimation.
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <random>

#include <Eigen/Eigenvalues>

extern "C" {
#include "openmotion/om_request.h"
}
#include "om_test.h"
#include "ref/ref_request.hpp"
#include "sim/sim.hpp"

namespace {

const bool DBL = OM_REAL_IS_DOUBLE != 0;

// angle between a double reference and a C quaternion, computed in double in atan2 form
// (acos of a dot product near 1 would turn float's 6e-8 norm error into 3e-4 rad)
double angle_between(const Eigen::Vector4d &a, om_quat b)
{
    Eigen::Quaterniond qa(a(0), a(1), a(2), a(3));
    Eigen::Quaterniond qb(static_cast<double>(b.w), static_cast<double>(b.x), static_cast<double>(b.y),
                          static_cast<double>(b.z));
    Eigen::Quaterniond d = qa.normalized() * qb.normalized().conjugate();
    return 2.0 * std::atan2(d.vec().norm(), std::fabs(d.w()));
}

void test_quest_matches_davenport_qmethod()
{
    std::mt19937_64 rng(42);
    std::normal_distribution<double> n01(0, 1);
    double worst = 0;
    for (int trial = 0; trial < 2000; trial++) {
        int n = 2 + trial % 4;
        Eigen::Quaterniond truth(n01(rng), n01(rng), n01(rng), n01(rng));
        truth.normalize();
        std::vector<Eigen::Vector3d> b, r;
        std::vector<double> w;
        om_vec3 cb[8], cr[8];
        om_real cw[8];
        for (int i = 0; i < n; i++) {
            Eigen::Vector3d ri(n01(rng), n01(rng), n01(rng));
            ri.normalize();
            // noisy sensor vector: b = R^T r + noise
            Eigen::Vector3d bi = truth.toRotationMatrix().transpose() * ri + 0.01 * Eigen::Vector3d(n01(rng), n01(rng), n01(rng));
            double wi = 0.2 + std::fabs(n01(rng));
            b.push_back(bi);
            r.push_back(ri);
            w.push_back(wi);
            cb[i] = om_v3(static_cast<om_real>(bi.x()), static_cast<om_real>(bi.y()), static_cast<om_real>(bi.z()));
            cr[i] = om_v3(static_cast<om_real>(ri.x()), static_cast<om_real>(ri.y()), static_cast<om_real>(ri.z()));
            cw[i] = static_cast<om_real>(wi);
        }
        Eigen::Vector4d qr = om::ref::qmethod(b, r, w);
        // eigen-gap of the normalised K: the eigenvector's sensitivity to rounding is ~1/gap
        double ws = 0;
        for (double x : w) ws += x;
        std::vector<double> wn(w);
        for (double &x : wn) x /= ws;
        Eigen::SelfAdjointEigenSolver<Eigen::Matrix4d> es(om::ref::davenport_k(b, r, wn));
        double gap = es.eigenvalues()(3) - es.eigenvalues()(2);
        om_quat qc;
        OM_CHECK(om_quest_solve(cb, cr, cw, n, &qc, nullptr) == OM_OK);
        worst = std::max(worst, angle_between(qr, qc) * gap);
    }
    std::printf("  QUEST vs q-method: worst error x eigen-gap %.3g rad over 2000 vector sets\n", worst);
    OM_CHECK_LE(worst, DBL ? 1e-12 : 2e-5);
}

void test_request_matches_k_form_reference_1e5_steps()
{
    bool quick = std::getenv("OM_TEST_QUICK") != nullptr;
    om::sim::Config sc;
    sc.preset = "consumer";
    sc.trajectory = "fast";
    sc.rate_hz = 100.0;
    sc.seconds = quick ? 200.0 : 1000.0;  // 1e5 steps (2e4 in the quick variants)
    sc.seed = 5;
    om::sim::Output so;
    std::string err;
    OM_CHECK(om::sim::simulate(sc, so, err));
    if (so.samples.empty()) return;

    om_request_config c = OM_REQUEST_CONFIG_DEFAULT;
    c.acc_lp_tau_s = OM_R(0.0);
    c.init_s = OM_R(0.0); /* the reference has no convergence phase */
    c.acc_gate_m_s2 = OM_R(1e3);
    c.mag_gate_rel = OM_R(1e3);
    c.mag_dip_gate_rad = OM_R(1e3);
    c.estimate_bias = 0;
    om_request f;
    OM_CHECK(om_request_init(&f, &c) == OM_OK);
    om::ref::RequestRef rf;
    rf.memory_s = static_cast<double>(c.memory_s);
    rf.w_acc = static_cast<double>(c.weight_acc);
    rf.w_mag = static_cast<double>(c.weight_mag);
    rf.solve_fraction = static_cast<double>(c.solve_fraction);
    double worst = 0;
    for (const auto &s : so.samples) {
        OM_CHECK(om_request_update(&f, &s) >= OM_OK);
        auto v = [](om_vec3 x) {
            return Eigen::Vector3d(static_cast<double>(x.x), static_cast<double>(x.y), static_cast<double>(x.z));
        };
        rf.update(static_cast<double>(s.t_us) * 1e-6, v(s.gyro_rad_s), v(s.acc_m_s2), v(s.mag_ut));
        worst = std::max(worst, angle_between(rf.q, om_request_get_quat(&f)));
    }
    std::printf("  REQUEST vs K-form reference: worst %.3g rad over %zu steps\n", worst, so.samples.size());
    OM_CHECK_LE(worst, DBL ? 1e-10 : 5e-5);
}

}  // namespace

int main()
{
    OM_RUN(test_quest_matches_davenport_qmethod);
    OM_RUN(test_request_matches_k_form_reference_1e5_steps);
    OM_TEST_END("test_request_ref");
}
