// test_usque_ref.cpp - the C USQUE (float or double build) against the independent Eigen
// double-precision reference (host/ref/ref_usque.*) on the same simulated data.
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <string>

#include "om_test.h"
#include "ref/ref_usque.hpp"
#include "sim/sim.hpp"
extern "C" {
#include "openmotion/om_math.h"
#include "openmotion/om_usque.h"
}

namespace {

bool quick() { return std::getenv("OM_TEST_QUICK") != nullptr; }

// The library filter with everything the reference does not model switched off: no gates
// (thresholds far outside any reading), no hold-off, no field re-learning, no rest updates,
// no recovery. Everything else (low-pass, noise model, heading projection) is at its default.
om_usque_config open_config()
{
    om_usque_config c = OM_USQUE_CONFIG_DEFAULT;
    c.obs.acc_gate_m_s2 = OM_R(1e6);
    c.obs.mag_norm_gate = OM_R(1e6);
    c.obs.mag_dip_gate_rad = OM_R(1e3);
    c.obs.heading_min_ut = OM_R(1e-3);
    c.nis_acc = OM_R(1e30);
    c.nis_mag = OM_R(1e30);
    c.mag_holdoff_s = OM_R(0.0);
    c.field_relearn_s = OM_R(0.0);
    c.recover_s = OM_R(1e30);
    c.rest_gyro_rad_s = OM_R(0.0);
    return c;
}

om::ref::UsqueParams ref_params(const om_usque_config &c)
{
    om::ref::UsqueParams p;
    p.sigma_v = static_cast<double>(c.sigma_v_rad_s);
    p.sigma_u = static_cast<double>(c.sigma_u_rad_s2);
    p.sigma_rel = static_cast<double>(c.sigma_rel_sqrt_s);
    p.acc_tau = static_cast<double>(c.acc_tau_s);
    p.sigma_acc = static_cast<double>(c.obs.sigma_acc_m_s2);
    p.acc_adapt = static_cast<double>(c.obs.acc_adapt);
    p.gravity = static_cast<double>(c.obs.gravity_m_s2);
    p.sigma_mag = static_cast<double>(c.obs.sigma_mag_ut);
    p.mag_noise_dt = static_cast<double>(c.obs.mag_noise_dt_s);
    p.a = static_cast<double>(c.grp_a);
    p.f = 2.0 * (p.a + 1.0);
    p.lambda = static_cast<double>(c.lambda);
    return p;
}

Eigen::Vector3d ev(om_vec3 v) { return Eigen::Vector3d(double(v.x), double(v.y), double(v.z)); }

struct Diff {
    double max_att = 0, final_att = 0, max_bias = 0;
    long steps = 0, at = 0;
    bool ok = true;
};

// Runs both filters over the simulation; the C filter gets the samples as om_real, the
// reference gets exactly those values (so input rounding is not counted as disagreement).
Diff run(const std::string &traj, long steps, bool use_mag, uint64_t seed)
{
    Diff d;
    om::sim::Config sc;
    sc.preset = "consumer";
    sc.trajectory = traj;
    sc.rate_hz = 100.0;
    sc.seconds = static_cast<double>(steps) / sc.rate_hz;
    sc.seed = seed;
    sc.apply_sensor_errors = false;
    om::sim::Output out;
    std::string err;
    if (!om::sim::simulate(sc, out, err)) {
        std::printf("  simulate: %s\n", err.c_str());
        d.ok = false;
        return d;
    }
    om_usque_config c = open_config();
    c.use_mag = use_mag ? 1 : 0;
    om_usque f;
    if (om_usque_init(&f, &c) != OM_OK) {
        d.ok = false;
        return d;
    }
    // both start from the true attitude, 10 deg off about a fixed axis, with the same P0
    const om_quat off = om_quat_from_rotvec(om_v3(OM_R(0.1), OM_R(-0.12), OM_R(0.08)));
    const om_quat q0 = om_quat_mul(out.truth_ned[0], off);
    if (om_usque_set_quat(&f, q0) != OM_OK) d.ok = false;
    om_real pc[36];
    om_usque_get_covariance(&f, pc);
    om::ref::Usque::Mat6 P0;
    for (int i = 0; i < 36; i++) P0(i / 6, i % 6) = static_cast<double>(pc[i]);
    om::ref::Usque r(ref_params(c), Eigen::Quaterniond(double(q0.w), double(q0.x), double(q0.y), double(q0.z)), P0);

    const size_t n = out.samples.size();
    uint32_t t_prev = 0;
    for (size_t k = 0; k < n; k++) {
        const om_imu_sample &s = out.samples[k];
        const om_status st = om_usque_update(&f, &s);
        if (k == 0) {  // after set_quat the first sample only starts the clock
            t_prev = s.t_us;
            continue;
        }
        if (st != OM_OK) {
            std::printf("  step %zu: status %d flags 0x%x\n", k, int(st), unsigned(om_usque_get_flags(&f)));
            d.ok = false;
            break;
        }
        const double dt = static_cast<double>(static_cast<om_real>(static_cast<uint32_t>(s.t_us - t_prev)) * OM_R(1e-6));
        t_prev = s.t_us;
        const Eigen::Vector3d a = ev(s.acc_m_s2), m = ev(s.mag_ut);
        if (!r.step(dt, ev(s.gyro_rad_s), (s.has & OM_HAS_ACC) ? &a : nullptr,
                    (use_mag && (s.has & OM_HAS_MAG)) ? &m : nullptr)) {
            std::printf("  reference factorisation failed at %zu\n", k);
            d.ok = false;
            break;
        }
        // angle of qr^-1 qc from the vector part of the product (in double, the float
        // quaternion normalised first): acos-type formulas lose sqrt(eps) near zero
        const om_quat qf = om_usque_get_quat(&f);
        const Eigen::Quaterniond qc = Eigen::Quaterniond(double(qf.w), double(qf.x), double(qf.y), double(qf.z)).normalized();
        // 9D: total angle of the body-frame difference qr^-1 qc. 6D: the heading is not
        // observable, so rounding differences about the vertical random-walk for ever; compare
        // the inclination of the earth-frame difference d = qc qr^-1 (BROAD's definition,
        // sin(incl/2) = |(d_x, d_y)|)
        double ang;
        if (use_mag) {
            const Eigen::Quaterniond de = r.q.conjugate() * qc;
            ang = 2.0 * std::atan2(de.vec().norm(), std::fabs(de.w()));
        } else {
            const Eigen::Quaterniond de = qc * r.q.conjugate();
            ang = 2.0 * std::atan2(std::hypot(de.x(), de.y()), std::hypot(de.w(), de.z()));
        }
        if (ang > d.max_att) {
            d.max_att = ang;
            d.at = static_cast<long>(k);
        }
        d.final_att = ang;
        const om_vec3 b = om_usque_get_bias(&f);
        d.max_bias = std::max(d.max_bias, (ev(b) - r.bias).norm());
        d.steps++;
    }
    return d;
}

// Tolerance. Both filters implement the same equations (the double build agrees with the
// reference to ~1e-13 rad), so the float/double difference is rounding. Per step, the attitude
// goes through a chain of ~10-20 floating operations on unit-size quantities (GRP maps, two
// quaternion products, normalisation), each rounded by <= eps/2 relative with effectively random
// sign: a per-step perturbation of ~ sqrt(20) eps/2 ~ 2.2 eps. How much of it is forgotten depends
// on the correction time constant: tilt is pulled back within seconds, but with the default
// heading noise (sigma_mag 50 uT on a ~25 uT horizontal field, i.e. ~2 rad per reading) the
// heading time constant sigma_h sqrt(dt) / sigma_v is ~1000 s, longer than the run, so heading
// rounding accumulates as a random walk, 2.2 eps sqrt(N). Allowing a factor ~10 for correlated
// rounding and for the bias (whose rounding is integrated into the attitude):
//   tol = 20 eps sqrt(N)  ->  float, N = 1e5: 7.6e-4 rad (0.043 deg);  double: 1.4e-12 rad.
// 6D compares inclination only: the heading is unobservable there and differences about the
// vertical carry no information about the implementation.
double tolerance(long steps)
{
    return 20.0 * static_cast<double>(OM_REAL_EPS) * std::sqrt(static_cast<double>(steps));
}

void check(const char *name, const Diff &d, long steps)
{
    const double tol = tolerance(steps);
    std::printf("  %s: %ld steps, max attitude difference %.3g rad at step %ld (final %.3g), max bias diff %.3g rad/s, tol %.3g\n",
                name, d.steps, d.max_att, d.at, d.final_att, d.max_bias, tol);
    OM_CHECK(d.ok);
    OM_CHECK(d.steps == steps - 1);
    OM_CHECK_LE(d.max_att, tol);
    // bias (rad/s): an attitude rounding difference of delta changes the bias estimate by at
    // most delta per bias time constant (>= 1 s here), so the same bound holds in rad/s
    OM_CHECK_LE(d.max_bias, tol);
}

long nsteps() { return quick() ? 20000 : 100000; }

void test_usque_matches_eigen_reference_9d_smooth_motion()
{
    const long n = nsteps();
    check("9D smooth", run("smooth", n, true, 11), n);
}

void test_usque_matches_eigen_reference_6d_fast_motion()
{
    const long n = quick() ? 10000 : 30000;
    check("6D fast", run("fast", n, false, 12), n);
}

}  // namespace

int main()
{
    OM_RUN(test_usque_matches_eigen_reference_9d_smooth_motion);
    OM_RUN(test_usque_matches_eigen_reference_6d_fast_motion);
    OM_TEST_END("test_usque_ref");
}
