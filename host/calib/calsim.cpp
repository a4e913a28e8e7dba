// calsim.cpp - simulated calibration procedures with known errors (see calsim.hpp).
#include "calib/calsim.hpp"

#include <Eigen/Dense>
#include <Eigen/Geometry>
#include <cmath>
#include <cstdio>
#include <random>

namespace om {
namespace calsim {

using Eigen::Matrix3d;
using Eigen::Quaterniond;
using Eigen::Vector3d;

sim::Spec error_spec(const std::string &preset, double hard_iron_ut)
{
    sim::Spec s;
    if (!sim::preset(preset, s)) sim::preset("consumer", s);
    for (sim::SensorErr *e : {&s.gyro, &s.acc, &s.mag}) {
        e->scale_std = 0.05;
        e->cross_std = 0.01;
        e->misalign_std_rad = 2.0 * M_PI / 180.0;
    }
    s.acc.bias0_std = 0.3;
    s.gyro.bias0_std = 0.05;
    s.mag.hard_iron_ut = hard_iron_ut;
    s.name = preset + "+calerr";
    return s;
}

bool draw_truth(const sim::Spec &spec, uint64_t seed, Truth &t, std::string &err)
{
    sim::Config c;
    c.trajectory = "rest";
    c.seconds = 1.0;
    c.rate_hz = 100;
    c.seed = seed;
    c.override_spec = true;
    c.spec = spec;
    sim::Output o;
    if (!sim::simulate(c, o, err)) return false;
    t.spec = o.spec;
    for (int i = 0; i < 3; i++) {
        t.acc_b[i] = o.acc_b[i];
        t.gyro_b0[i] = o.gyro_b0[i];
        t.mag_b[i] = o.mag_b[i];
        for (int j = 0; j < 3; j++) {
            t.acc_K[i][j] = o.acc_K[i][j];
            t.gyro_K[i][j] = o.gyro_K[i][j];
            t.mag_K[i][j] = o.mag_K[i][j];
        }
    }
    return true;
}

namespace {

Matrix3d M(const double a[3][3])
{
    Matrix3d m;
    for (int i = 0; i < 3; i++)
        for (int j = 0; j < 3; j++) m(i, j) = a[i][j];
    return m;
}
Vector3d V(const double a[3]) { return Vector3d(a[0], a[1], a[2]); }
om_vec3 ov(const Vector3d &v)
{
    return om_v3(static_cast<om_real>(v[0]), static_cast<om_real>(v[1]), static_cast<om_real>(v[2]));
}

// Builds the sensor readings from a truth attitude sequence. The gyro sample k is the body
// rate held over (t_{k-1}, t_k]; earth rate added in the sensor frame.
struct Builder {
    Truth tr;
    double rate;
    std::mt19937_64 rng;
    std::normal_distribution<double> nd{0.0, 1.0};
    Vector3d bg;   // gyro bias beta (true-domain), random walk
    Proc *p;
    Quaterniond q = Quaterniond::Identity();
    double t = 0;
    long k = 0;
    bool earth = false;
    Vector3d wie_ned;
    Vector3d m_ned;

    Vector3d n3() { return Vector3d(nd(rng), nd(rng), nd(rng)); }

    void emit(const Vector3d &w_body, bool rest)
    {
        const Matrix3d R = q.toRotationMatrix();
        const Vector3d w = w_body + (earth ? Vector3d(R.transpose() * wie_ned) : Vector3d::Zero());
        const Vector3d f = R.transpose() * Vector3d(0, 0, -static_cast<double>(OM_GRAVITY_M_S2));
        const Vector3d m = R.transpose() * m_ned;
        const sim::Spec &s = tr.spec;
        double sg = sim::noise_std_per_sample(s.gyro, rate), sa = sim::noise_std_per_sample(s.acc, rate),
               sm = sim::noise_std_per_sample(s.mag, rate);
        if (k > 0) bg += n3() * (s.gyro.bias_rw * std::sqrt(1.0 / rate));
        const Matrix3d Kg = M(tr.gyro_K), Ka = M(tr.acc_K), Km = M(tr.mag_K);
        const Vector3d gyro = Kg.inverse() * w + V(tr.gyro_b0) + Kg.inverse() * (bg - Kg * V(tr.gyro_b0)) + n3() * sg;
        const Vector3d acc = Ka.inverse() * f + V(tr.acc_b) + n3() * sa;
        const Vector3d mag = Km.inverse() * m + V(tr.mag_b) + n3() * sm;
        om_imu_sample smp;
        smp.t_us = t_to_us(t);
        smp.has = static_cast<uint8_t>(OM_HAS_GYRO | OM_HAS_ACC | OM_HAS_MAG);
        smp.gyro_rad_s = ov(gyro);
        smp.acc_m_s2 = ov(acc);
        smp.mag_ut = ov(mag);
        p->log.t.push_back(t);
        p->log.samples.push_back(smp);
        p->log.ref.push_back(om_q(static_cast<om_real>(q.w()), static_cast<om_real>(q.x()),
                                  static_cast<om_real>(q.y()), static_cast<om_real>(q.z())));
        p->log.ref_valid.push_back(1);
        p->log.moving.push_back(static_cast<int8_t>(rest ? 0 : 1));
        p->gyro_true.push_back(ov(w));
        p->acc_true.push_back(ov(f));
        p->mag_true.push_back(ov(m));
        p->rest.push_back(static_cast<uint8_t>(rest));
        k++;
        t = static_cast<double>(k) / rate;
    }
    void rest(double seconds)
    {
        long n = std::lround(seconds * rate);
        for (long i = 0; i < n; i++) emit(Vector3d::Zero(), true);
    }
    // rotation by angle about a body axis with a smooth (1 - cos) rate profile
    void rotate(const Vector3d &axis_body, double angle, double seconds)
    {
        long n = std::max(2L, std::lround(seconds * rate));
        double prev = 0;
        for (long i = 1; i <= n; i++) {
            double x = static_cast<double>(i) / static_cast<double>(n);
            double s = x - std::sin(2 * M_PI * x) / (2 * M_PI);  // smoothstep-like, s(0)=0, s(1)=1
            double da = angle * (s - prev);
            prev = s;
            q = q * Quaterniond(Eigen::AngleAxisd(da, axis_body.normalized()));
            q.normalize();
            emit(axis_body.normalized() * (da * rate), false);
        }
    }
};

bool init_builder(const sim::Spec &spec, uint64_t seed, double rate_hz, Proc &p, Builder &b, std::string &err)
{
    if (!(rate_hz > 0)) {
        err = "rate must be positive";
        return false;
    }
    p = Proc();
    if (!draw_truth(spec, seed, p.truth, err)) return false;
    b.tr = p.truth;
    b.rate = rate_hz;
    b.rng.seed(seed * 7919 + 17);
    b.bg = M(p.truth.gyro_K) * V(p.truth.gyro_b0);
    b.p = &p;
    double lat = 45.0 * M_PI / 180.0, W = 7.292115e-5;
    b.wie_ned = Vector3d(W * std::cos(lat), 0, -W * std::sin(lat));
    double B = spec.field_ut, dip = spec.dip_deg * M_PI / 180.0;
    b.m_ned = Vector3d(B * std::cos(dip), 0, B * std::sin(dip));
    p.log.path = "(simulated calibration procedure)";
    p.log.has_mag_cols = p.log.has_ref_cols = p.log.has_moving_col = true;
    return true;
}

}  // namespace

bool acc_procedure(const sim::Spec &spec, uint64_t seed, int poses, double rate_hz, Proc &p, std::string &err)
{
    Builder b;
    if (!init_builder(spec, seed, rate_hz, p, b, err)) return false;
    // pose list: gravity along -z (level), +z, +-x, +-y, then Fibonacci-sphere directions
    std::vector<Quaterniond> qs;
    const Vector3d up(0, 0, -1);  // NED up
    std::vector<Vector3d> dirs = {Vector3d(0, 0, 1), Vector3d(0, 0, -1), Vector3d(1, 0, 0),
                                  Vector3d(-1, 0, 0), Vector3d(0, 1, 0), Vector3d(0, -1, 0)};
    for (int i = 0; static_cast<int>(dirs.size()) < poses; i++) {
        double z = -1 + 2 * (i + 0.5) / std::max(1, poses - 6), r = std::sqrt(std::max(0.0, 1 - z * z));
        double ph = 2.399963229728653 * i + 0.3;
        dirs.push_back(Vector3d(r * std::cos(ph), r * std::sin(ph), z));
    }
    dirs.resize(static_cast<size_t>(std::max(0, poses)));
    // attitude whose body vector d points up (specific force along d), with some yaw
    for (size_t i = 0; i < dirs.size(); i++) {
        Quaterniond qa = Quaterniond::FromTwoVectors(dirs[i].normalized(), up);  // R d = up
        qs.push_back(Quaterniond(Eigen::AngleAxisd(0.7 * static_cast<double>(i), up)) * qa);
    }
    b.q = qs.empty() ? Quaterniond::Identity() : qs[0];
    for (size_t i = 0; i < qs.size(); i++) {
        b.rest(3.0);
        if (i + 1 < qs.size()) {
            Eigen::AngleAxisd d(b.q.conjugate() * qs[i + 1]);  // body-frame rotation to the next pose
            b.rotate(d.axis(), d.angle(), 2.0);
            b.q = qs[i + 1];
        }
    }
    return true;
}

bool gyro_procedure(const sim::Spec &spec, uint64_t seed, double turn_deg, double rate_hz, Proc &p, std::string &err)
{
    Builder b;
    if (!init_builder(spec, seed, rate_hz, p, b, err)) return false;
    b.earth = true;
    b.q = Quaterniond(Eigen::AngleAxisd(0.4, Vector3d(0, 0, 1)));
    b.rest(6.0);
    // order: +x -x +z +y -z -y, speeds vary
    const int axes[6] = {0, 0, 2, 1, 2, 1}, signs[6] = {1, -1, 1, 1, -1, -1};
    const double secs[6] = {3.0, 4.0, 3.5, 5.0, 4.5, 3.2};
    for (int i = 0; i < 6; i++) {
        Vector3d e = Vector3d::Zero();
        e[axes[i]] = signs[i];
        b.rotate(e, turn_deg * M_PI / 180.0, secs[i]);
        b.rest(3.0);
    }
    return true;
}

bool mag_procedure(const sim::Spec &spec, uint64_t seed, double seconds, double rate_hz, Proc &p, std::string &err)
{
    p = Proc();
    if (!draw_truth(spec, seed, p.truth, err)) return false;
    sim::Config c;
    c.trajectory = "smooth";
    c.seconds = seconds;
    c.rate_hz = rate_hz;
    c.seed = seed;
    c.override_spec = true;
    c.spec = spec;
    sim::Output o;
    if (!sim::simulate(c, o, err)) return false;
    p.log = sim::to_log(o, OM_FRAME_NED);
    const Vector3d mn(o.field_ned[0], o.field_ned[1], o.field_ned[2]);
    for (size_t i = 0; i < o.samples.size(); i++) {
        const om_quat &q = o.truth_ned[i];
        Quaterniond e(static_cast<double>(q.w), static_cast<double>(q.x), static_cast<double>(q.y),
                      static_cast<double>(q.z));
        p.mag_true.push_back(ov(e.toRotationMatrix().transpose() * mn));
        p.rest.push_back(static_cast<uint8_t>(!o.moving[i]));
    }
    return true;
}

bool write_proc_csv(const Proc &p, const std::string &path, std::string &err)
{
    std::FILE *f = std::fopen(path.c_str(), "w");
    if (!f) {
        err = path + ": cannot open for writing";
        return false;
    }
    // ref columns: the true attitude, sensor-to-ENU like BROAD (Proc keeps it in NED)
    std::fputs("t,gx,gy,gz,ax,ay,az,mx,my,mz,ref_qw,ref_qx,ref_qy,ref_qz,moving\n", f);
    for (size_t i = 0; i < p.log.size(); i++) {
        const om_imu_sample &s = p.log.samples[i];
        auto d = [](om_real v) { return static_cast<double>(v); };
        om_quat r = om_quat_from_ned(p.log.ref[i], OM_FRAME_ENU);
        std::fprintf(f, "%.6f,%.9g,%.9g,%.9g,%.9g,%.9g,%.9g,%.9g,%.9g,%.9g,%.9g,%.9g,%.9g,%.9g,%d\n", p.log.t[i],
                     d(s.gyro_rad_s.x), d(s.gyro_rad_s.y), d(s.gyro_rad_s.z), d(s.acc_m_s2.x), d(s.acc_m_s2.y),
                     d(s.acc_m_s2.z), d(s.mag_ut.x), d(s.mag_ut.y), d(s.mag_ut.z), d(r.w), d(r.x), d(r.y), d(r.z),
                     static_cast<int>(p.log.moving[i]));
    }
    bool ok = !std::ferror(f);
    ok = (std::fclose(f) == 0) && ok;
    if (!ok) err = path + ": write error";
    return ok;
}

}  // namespace calsim
}  // namespace om
