// test_usque_scenario.cpp - USQUE on simulated runs (om::sim): convergence from the paper's
// initial-error distribution, and a long float soak on random motion (unit quaternion,
// symmetric positive definite covariance, no fault storms).
#include <Eigen/Dense>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <random>
#include <string>

#include "om_test.h"
#include "sim/sim.hpp"
extern "C" {
#include "openmotion/om_math.h"
#include "openmotion/om_usque.h"
}

namespace {

bool quick() { return std::getenv("OM_TEST_QUICK") != nullptr; }

bool sim(const char *traj, double seconds, uint64_t seed, om::sim::Output &out)
{
    om::sim::Config c;
    c.preset = "consumer";
    c.trajectory = traj;
    c.seconds = seconds;
    c.rate_hz = 100.0;
    c.seed = seed;
    std::string err;
    if (!om::sim::simulate(c, out, err)) {
        std::printf("  simulate: %s\n", err.c_str());
        return false;
    }
    return true;
}

double angle_deg(om_quat a, om_quat b) { return static_cast<double>(om_quat_angle(a, b)) * 180.0 / M_PI; }

// Section 5.2 of the paper: initial attitude errors drawn from N(20, 50^2) degrees (read as the
// error angle, about a uniformly random axis). 20 runs, 9D, 60 s of smooth motion each; every run
// must end within 3 deg of the truth (the consumer preset's steady-state error is ~1-2 deg, its
// hard-iron/scale errors bias the heading) and the mean over runs within 2 deg.
void test_usque_converges_from_paper_initial_error_distribution()
{
    const int runs = quick() ? 6 : 20;
    std::mt19937_64 rng(2003);
    std::normal_distribution<double> ang(20.0, 50.0);
    std::normal_distribution<double> nd(0.0, 1.0);
    double sum = 0, worst = 0;
    for (int r = 0; r < runs; r++) {
        om::sim::Output out;
        if (!sim("smooth", 60.0, 100 + static_cast<uint64_t>(r), out)) {
            OM_CHECK(0);
            return;
        }
        Eigen::Vector3d axis(nd(rng), nd(rng), nd(rng));
        axis.normalize();
        const double a = std::fmod(std::fabs(ang(rng)), 360.0) * M_PI / 180.0;  // |N| folded into [0, 360)
        const om_vec3 rv = om_v3(static_cast<om_real>(axis.x() * a), static_cast<om_real>(axis.y() * a),
                                 static_cast<om_real>(axis.z() * a));
        om_usque f;
        om_usque_config c = OM_USQUE_CONFIG_DEFAULT;
        OM_CHECK(om_usque_init(&f, &c) == OM_OK);
        OM_CHECK(om_usque_set_quat(&f, om_quat_mul(out.truth_ned[0], om_quat_from_rotvec(rv))) == OM_OK);
        for (const auto &s : out.samples) {
            om_status st = om_usque_update(&f, &s);
            (void)st;
        }
        const double e = angle_deg(om_usque_get_quat(&f), out.truth_ned.back());
        om_usque_stats st;
        om_usque_get_stats(&f, &st);
        std::printf("  run %2d: initial %6.1f deg -> final %.2f deg (recoveries %u, acc nis %u, mag dip %u, mag nis %u)\n",
                    r, a * 180.0 / M_PI, e, st.recoveries, st.obs.acc_nis, st.obs.mag_dip, st.obs.mag_nis);
        sum += e;
        worst = std::max(worst, e);
    }
    OM_CHECK_LE(worst, 3.0);
    OM_CHECK_LE(sum / runs, 2.0);
}

// Soak: random motion ("mixed": rotations, translations, magnetic disturbances) for 1e6 float
// steps (1e5 under OM_TEST_QUICK). Checks every 1000 steps: |q| = 1 within 1e-6, P exactly
// symmetric (it is built that way) and positive definite (Cholesky in double succeeds), and at
// the end: no numerical aborts, no covariance resets, fewer recoveries than one per 1000 s.
void test_usque_soak_unit_quaternion_spd_covariance()
{
    const long steps = quick() ? 100000 : 1000000;
    om::sim::Output out;
    if (!sim("mixed", static_cast<double>(steps) / 100.0, 77, out)) {
        OM_CHECK(0);
        return;
    }
    om_usque f;
    om_usque_config c = OM_USQUE_CONFIG_DEFAULT;
    OM_CHECK(om_usque_init(&f, &c) == OM_OK);
    double max_norm_err = 0, err_sum = 0;
    long bad_spd = 0, asym = 0, checks = 0;
    for (size_t k = 0; k < out.samples.size(); k++) {
        om_status st = om_usque_update(&f, &out.samples[k]);
        (void)st;
        if (k % 1000 == 999) {
            om_quat q = om_usque_get_quat(&f);
            max_norm_err = std::max(max_norm_err, std::fabs(static_cast<double>(om_quat_norm(q)) - 1.0));
            om_real p[36];
            om_usque_get_covariance(&f, p);
            Eigen::Matrix<double, 6, 6> P;
            for (int i = 0; i < 36; i++) P(i / 6, i % 6) = static_cast<double>(p[i]);
            if (!(P - P.transpose()).isZero(0.0)) asym++;
            Eigen::LLT<Eigen::Matrix<double, 6, 6>> llt(P);
            if (llt.info() != Eigen::Success || !P.allFinite()) bad_spd++;
            err_sum += angle_deg(q, out.truth_ned[k]);
            checks++;
        }
    }
    om_usque_stats s;
    om_usque_get_stats(&f, &s);
    std::printf("  %ld steps: max | |q| - 1 | %.2g, mean error %.2f deg, numeric %u, cov resets %u, "
                "recoveries %u, acc nis %u, mag dip %u\n",
                steps, max_norm_err, err_sum / static_cast<double>(checks), s.numeric_fail, s.cov_resets,
                s.recoveries, s.obs.acc_nis, s.obs.mag_dip);
    OM_CHECK_LE(max_norm_err, 1e-6);
    OM_CHECK(asym == 0);
    OM_CHECK(bad_spd == 0);
    OM_CHECK(s.numeric_fail == 0u);
    OM_CHECK(s.cov_resets == 0u);
    OM_CHECK_LE(static_cast<double>(s.recoveries), static_cast<double>(steps) / 100.0 / 1000.0 + 1.0);
    // the mixed trajectory includes disturbances, but the estimate must stay useful throughout
    OM_CHECK_LE(err_sum / static_cast<double>(checks), 5.0);
}

}  // namespace

int main()
{
    OM_RUN(test_usque_converges_from_paper_initial_error_distribution);
    OM_RUN(test_usque_soak_unit_quaternion_spd_covariance);
    OM_TEST_END("test_usque_scenario");
}
