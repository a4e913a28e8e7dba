// sim.cpp - IMU simulator: seeded trajectories, sensor models after Fossen (2011, ch. 14:
// gyro = rate + bias random walk + white noise; accelerometer = specific force + bias + noise;
// magnetometer = earth field in the sensor frame + noise) and the paper's error model (its
// eq. 1, section 3.2): corrected = M S (raw - b), so the simulator produces
//     raw = K^-1 (x_true + beta(t)) + n,      K = M S,   b = K^-1 beta(0)
// with beta(t) the sensor's bias (initial draw + random walk; for the magnetometer also the
// hard-iron offset). K (raw - b) = x_true exactly when noise and bias walk are off; Output
// records K and b of each sensor so calibration tests can check recovery.
//
// Presets (units: gyro rad/s, acc m/s^2, mag uT; "density" = white noise unit/sqrt(Hz), per-
// sample std = density * sqrt(rate); "rw" = bias random walk unit/sqrt(s), i.e. the bias
// std grows as rw * sqrt(t); "b0" = std of the initial bias per axis):
//
// table1  - the paper's Table 1 ("calibrated IMU" specification), read as follows. Gyro
//           figures are sigma_v and sigma_u of Farrenkopf's model (as in Crassidis & Markley
//           2003): density 0.316 urad/s^(1/2) = 3.16e-7 rad/s/sqrt(Hz), rw 0.316e-4 urad/s^(3/2)
//           = 3.16e-11 rad/s^(3/2) (taken literally; the USQUE paper's own sigma_u is 10x
//           larger), b0 0.1 deg/h = 4.85e-7 rad/s (Crassidis & Markley's initial bias).
//           Acc/mag "measurement noise" is a per-sample std (noise_std), their "bias
//           instability X/sqrt(Hz)" a bias random walk X/sqrt(s): acc noise 0.02 m/s^2, rw
//           0.002 m/s^2/sqrt(s); mag (1 mGauss = 0.1 uT) noise 0.005 uT, rw 0.00023 uT/sqrt(s).
//           Calibrated: no scale, cross-axis, misalignment, initial acc/mag bias or hard iron.
// consumer - a phone-class MEMS IMU (BMI160 / LSM6DS3-class gyro+acc, BMM150/AK0991x-class
//           mag) with the residual errors left after factory calibration:
//           gyro density 1.22e-4 rad/s/sqrt(Hz) (0.007 deg/s/sqrt(Hz), BMI160 datasheet),
//                rw 2e-5, b0 0.01 rad/s (0.57 deg/s), scale 0.5 %, cross 0.2 %, misalign 2 mrad;
//           acc  density 1.77e-3 m/s^2/sqrt(Hz) (180 ug/sqrt(Hz)), rw 3e-4, b0 0.05 m/s^2,
//                scale 0.3 %, cross 0.2 %, misalign 2 mrad;
//           mag  density 0.03 uT/sqrt(Hz) (0.3 uT rms at 100 Hz), rw 0.002, b0 0.5 uT,
//                residual hard iron 1 uT, scale 1 %, cross 0.5 %, misalign 3 mrad.
// strong  - strong noise: gyro density 1e-3 (10 mrad/s per sample at 100 Hz), rw 2e-4,
//           b0 0.03 rad/s, scale 1 %, cross 0.5 %, misalign 5 mrad; acc density 0.02 (0.2 m/s^2
//           at 100 Hz), rw 2e-3, b0 0.15, scale 1 %, cross 0.5 %, misalign 5 mrad; mag density
//           0.2 (2 uT at 100 Hz), rw 0.01, b0 1, hard iron 2 uT, scale 2 %, cross 1 %, mis. 5 mrad.
// uncal   - consumer noise with the errors of an uncalibrated part (for calibration tests):
//           gyro b0 0.05 rad/s, scale 3 %, cross 1 %, misalign 10 mrad; acc b0 0.3 m/s^2,
//           scale 2 %, cross 1 %, misalign 10 mrad; mag hard iron 30 uT, b0 0, soft iron
//           scale 10 %, cross 5 %, misalign 20 mrad.
// ideal   - no noise, no bias, no errors.
// Earth field: 50 uT, dip 60 deg (all presets); gravity OM_GRAVITY_M_S2 = 9.80665 m/s^2.
//
// Truth and gyro: the gyro sample at t_k is the body rate held over (t_{k-1}, t_k], and the
// truth is the exact product q_k = q_{k-1} (x) exp(omega_k dt / 2) (double precision), so a
// filter integrating each sample's rate over the preceding interval reproduces the truth to
// rounding. The rate itself is a smooth band-limited random signal (a sum of sinusoids per
// axis, random log-uniform frequencies and phases) times a smooth activity envelope.
//
// Random streams (std::mt19937_64 seeded through splitmix64, normals by Box-Muller written
// here, so results are the same on every platform): one for the trajectory and environment,
// one for the sensor noise, one for the sensor-error draws. The same seed gives the same
// trajectory and the same unit noise sequence whatever the preset, so presets differ only in
// noise amplitude (the Monte-Carlo runs rely on this).
#include "sim/sim.hpp"

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <random>

namespace om {
namespace sim {

namespace {

using Eigen::Matrix3d;
using Eigen::Quaterniond;
using Eigen::Vector3d;

const double PI = 3.14159265358979323846;
const double DEG = PI / 180.0;

uint64_t splitmix64(uint64_t x)
{
    x += 0x9E3779B97F4A7C15ull;
    x = (x ^ (x >> 30)) * 0xBF58476D1CE4E5B9ull;
    x = (x ^ (x >> 27)) * 0x94D049BB133111EBull;
    return x ^ (x >> 31);
}

// Portable random numbers: uniform from the top 53 bits, normal by Box-Muller (both values used).
class Rng {
public:
    explicit Rng(uint64_t seed) : g_(splitmix64(seed)) {}
    double uniform()  // (0, 1)
    {
        return (static_cast<double>(g_() >> 11) + 0.5) * (1.0 / 9007199254740992.0);
    }
    double uniform(double lo, double hi) { return lo + (hi - lo) * uniform(); }
    double normal()
    {
        if (has_spare_) {
            has_spare_ = false;
            return spare_;
        }
        double u1 = uniform(), u2 = uniform();
        double r = std::sqrt(-2.0 * std::log(u1));
        spare_ = r * std::sin(2.0 * PI * u2);
        has_spare_ = true;
        return r * std::cos(2.0 * PI * u2);
    }
    Vector3d normal3() { return Vector3d(normal(), normal(), normal()); }
    Vector3d unit3()
    {
        for (;;) {
            Vector3d v = normal3();
            double n = v.norm();
            if (n > 1e-9) return v / n;
        }
    }
    Quaterniond uniform_quat()
    {
        for (;;) {
            Eigen::Vector4d v(normal(), normal(), normal(), normal());
            double n = v.norm();
            if (n > 1e-9) {
                v /= n;
                if (v[0] < 0) v = -v;
                return Quaterniond(v[0], v[1], v[2], v[3]);
            }
        }
    }

private:
    std::mt19937_64 g_;
    double spare_ = 0;
    bool has_spare_ = false;
};

SensorErr err(double density, double rw, double b0, double scale, double cross, double mis, double hard = 0,
              double nstd = 0)
{
    SensorErr e;
    e.noise_density = density;
    e.bias_rw = rw;
    e.bias0_std = b0;
    e.scale_std = scale;
    e.cross_std = cross;
    e.misalign_std_rad = mis;
    e.hard_iron_ut = hard;
    e.noise_std = nstd;
    return e;
}

// ---- trajectories -------------------------------------------------------------------
struct TrajDef {
    const char *name;
    double rot_rms;        // rms |omega| at activity level 1, rad/s
    double f_lo, f_hi;     // band of the rate signal, Hz
    bool translation;      // linear-acceleration bursts
    bool mag_soft;         // smooth transient field segments
    bool mag_heavy;        // heavy-tailed burst segments
    bool levels;           // mixed: activity levels slow/fast/rest by segment
    const char *help;
};

const TrajDef TRAJS[] = {
    {"rest", 0.0, 0, 0, false, false, false, false, "no motion at all (moving = 0 everywhere)"},
    {"slow", 0.5, 0.02, 0.3, false, false, false, false,
     "smooth random rotation, rms |w| 0.5 rad/s (29 deg/s), 0.02-0.3 Hz"},
    {"smooth", 1.5, 0.05, 0.8, false, false, false, false,
     "smooth random rotation, rms |w| 1.5 rad/s (86 deg/s), 0.05-0.8 Hz"},
    {"fast", 4.0, 0.1, 2.0, false, false, false, false,
     "fast random rotation, rms |w| 4 rad/s (229 deg/s), 0.1-2 Hz"},
    {"translation", 0.5, 0.02, 0.3, true, false, false, false,
     "slow rotation + linear-acceleration bursts (one or two sine cycles, 2-8 m/s^2, 0.6-2 s, "
     "1-3 s apart; velocity returns to zero)"},
    {"magdist", 1.0, 0.05, 0.8, false, true, true, false,
     "rotation 1 rad/s + magnetic disturbances alternating: soft (earth-fixed field of "
     "0.3-1.0 |B| in a sin^2 window, 2-6 s) and heavy-tailed bursts (2-4 s; each sample hit "
     "with p 0.3 by a Student-t(2) vector, scale 0.2 |B|, cap 10 |B|); 3-6 s clean gaps"},
    {"magheavy", 1.0, 0.05, 0.8, false, false, true, false,
     "rotation 1 rad/s + heavy-tailed magnetic bursts only (2-5 s bursts, 1-3 s gaps, ~60 % "
     "of the time; same Student-t(2) model as magdist)"},
    {"mixed", 3.0, 0.05, 1.5, true, true, true, true,
     "segments of slow (level 0.2), fast (level 1: 3 rad/s) rotation and rest (2-4 s), with "
     "translation bursts and magnetic disturbances in some segments"},
};

const TrajDef *find_traj(const std::string &n)
{
    if (n == "random") return &TRAJS[2];
    for (const auto &t : TRAJS)
        if (n == t.name) return &t;
    return nullptr;
}

// Smooth activity envelope: piecewise-constant levels with 0.5 s raised-cosine transitions.
struct Envelope {
    std::vector<double> t0, level;  // segment k has level[k] from t0[k]
    double ramp = 0.5;
    double at(double t) const
    {
        double v = 0;
        for (size_t k = 0; k < t0.size(); k++) {
            if (t < t0[k]) break;
            double prev = k ? level[k - 1] : 0.0;
            double x = (t - t0[k]) / ramp;
            if (x >= 1) {
                v = level[k];
            } else {
                double w = 0.5 - 0.5 * std::cos(PI * x);
                v = prev + (level[k] - prev) * w;
            }
        }
        return v;
    }
};

struct Sines {
    // per axis: amplitudes, frequencies (Hz), phases
    std::vector<double> a[3], f[3], ph[3];
    Vector3d at(double t) const
    {
        Vector3d w;
        for (int j = 0; j < 3; j++) {
            double s = 0;
            for (size_t k = 0; k < a[j].size(); k++) s += a[j][k] * std::sin(2 * PI * f[j][k] * t + ph[j][k]);
            w[j] = s;
        }
        return w;
    }
};

struct AccBurst {
    double t0, T, cycles;
    Vector3d A;  // earth frame, m/s^2
};
struct MagSoft {
    double t0, T;
    Vector3d D;  // earth frame, uT (peak)
};
struct MagHeavy {
    double t0, T;
};

const double T_START = 1.0;  // every moving trajectory starts with 1 s at rest

Matrix3d draw_K(Rng &r, const SensorErr &e, bool on)
{
    // Always draw the same number of values so streams stay aligned across presets.
    Vector3d sd = r.normal3();
    double off[6];
    for (double &o : off) o = r.normal();
    Vector3d al = r.normal3();
    if (!on) return Matrix3d::Identity();
    Matrix3d S = Matrix3d::Identity();
    for (int i = 0; i < 3; i++) S(i, i) += e.scale_std * sd[i];
    S(0, 1) = e.cross_std * off[0];
    S(0, 2) = e.cross_std * off[1];
    S(1, 0) = e.cross_std * off[2];
    S(1, 2) = e.cross_std * off[3];
    S(2, 0) = e.cross_std * off[4];
    S(2, 1) = e.cross_std * off[5];
    // paper section 3.2: M = [1 -a_yz a_zy; 0 1 -a_zx; 0 0 1]
    double a_yz = e.misalign_std_rad * al[0], a_zy = e.misalign_std_rad * al[1], a_zx = e.misalign_std_rad * al[2];
    Matrix3d M;
    M << 1, -a_yz, a_zy, 0, 1, -a_zx, 0, 0, 1;
    return M * S;
}

om_vec3 to_v(const Vector3d &v)
{
    return om_v3(static_cast<om_real>(v[0]), static_cast<om_real>(v[1]), static_cast<om_real>(v[2]));
}

void store(double dst[3][3], const Matrix3d &m)
{
    for (int i = 0; i < 3; i++)
        for (int j = 0; j < 3; j++) dst[i][j] = m(i, j);
}
void store(double dst[3], const Vector3d &v)
{
    for (int i = 0; i < 3; i++) dst[i] = v[i];
}

}  // namespace

double noise_std_per_sample(const SensorErr &e, double rate_hz)
{
    return e.noise_std > 0 ? e.noise_std : e.noise_density * std::sqrt(rate_hz);
}

bool preset(const std::string &name, Spec &out)
{
    Spec s;
    s.name = name;
    if (name == "table1") {
        s.gyro = err(0.316e-6, 0.316e-10, 0.1 * DEG / 3600.0, 0, 0, 0);
        s.acc = err(0, 0.002, 0, 0, 0, 0, 0, 0.02);
        s.mag = err(0, 0.00023, 0, 0, 0, 0, 0, 0.005);
    } else if (name == "consumer") {
        s.gyro = err(0.007 * DEG, 2e-5, 0.01, 0.005, 0.002, 0.002);
        s.acc = err(180e-6 * 9.80665, 3e-4, 0.05, 0.003, 0.002, 0.002);
        s.mag = err(0.03, 0.002, 0.5, 0.01, 0.005, 0.003, 1.0);
    } else if (name == "strong") {
        s.gyro = err(1e-3, 2e-4, 0.03, 0.01, 0.005, 0.005);
        s.acc = err(0.02, 2e-3, 0.15, 0.01, 0.005, 0.005);
        s.mag = err(0.2, 0.01, 1.0, 0.02, 0.01, 0.005, 2.0);
    } else if (name == "uncal") {
        s.gyro = err(0.007 * DEG, 2e-5, 0.05, 0.03, 0.01, 0.01);
        s.acc = err(180e-6 * 9.80665, 3e-4, 0.3, 0.02, 0.01, 0.01);
        s.mag = err(0.03, 0.002, 0.0, 0.10, 0.05, 0.02, 30.0);
    } else if (name == "ideal") {
        // all zero
    } else {
        return false;
    }
    out = s;
    return true;
}

std::vector<std::string> preset_names() { return {"table1", "consumer", "strong", "uncal", "ideal"}; }

std::vector<std::string> trajectory_names()
{
    std::vector<std::string> v;
    for (const auto &t : TRAJS) v.push_back(t.name);
    return v;
}

std::string trajectory_help(const std::string &name)
{
    const TrajDef *d = find_traj(name);
    return d ? d->help : "";
}

bool simulate(const Config &cfg, Output &o, std::string &errmsg)
{
    const TrajDef *td = find_traj(cfg.trajectory);
    if (!td) {
        errmsg = "unknown trajectory '" + cfg.trajectory + "' (";
        for (const auto &n : trajectory_names()) errmsg += n + (n == "mixed" ? ")" : ", ");
        return false;
    }
    Spec spec;
    if (cfg.override_spec) {
        spec = cfg.spec;
    } else if (!preset(cfg.preset, spec)) {
        errmsg = "unknown preset '" + cfg.preset + "' (table1, consumer, strong, uncal, ideal)";
        return false;
    }
    if (!(cfg.rate_hz > 0) || !(cfg.rate_hz <= 1e5) || !(cfg.seconds > 0) || !(cfg.seconds * cfg.rate_hz <= 1e8)) {
        errmsg = "need 0 < rate <= 100000 Hz, seconds > 0 and at most 1e8 samples";
        return false;
    }
    if (cfg.acc_every < 1 || cfg.mag_every < 1) {
        errmsg = "acc_every and mag_every must be >= 1";
        return false;
    }
    const size_t n = static_cast<size_t>(std::llround(cfg.seconds * cfg.rate_hz));
    if (n < 1) {
        errmsg = "fewer than one sample: raise --seconds or --rate";
        return false;
    }
    const double dt = 1.0 / cfg.rate_hz;
    const double T = static_cast<double>(n) * dt;

    Rng rt(cfg.seed * 3 + 0x1000);  // trajectory + environment
    Rng rn(cfg.seed * 3 + 0x2000);  // sensor noise and bias walks
    Rng re(cfg.seed * 3 + 0x3000);  // sensor-error parameters

    // --- trajectory definition
    Quaterniond q = rt.uniform_quat();
    Sines sines;
    const double ax_rms = td->rot_rms / std::sqrt(3.0);
    for (int j = 0; j < 3; j++) {
        const int K = 8;
        double sw = 0;
        for (int k = 0; k < K; k++) {
            double w = rt.uniform(0.5, 1.0);
            double lf = rt.uniform(std::log(td->f_lo > 0 ? td->f_lo : 0.1), std::log(td->f_hi > 0 ? td->f_hi : 1.0));
            sines.a[j].push_back(w);
            sines.f[j].push_back(std::exp(lf));
            sines.ph[j].push_back(rt.uniform(0, 2 * PI));
            sw += w * w;
        }
        double scale = ax_rms * std::sqrt(2.0 / sw);  // rms of sum a_k sin = sqrt(sum a_k^2 / 2)
        for (double &a : sines.a[j]) a *= scale;
    }
    Envelope env;
    if (td->rot_rms > 0) {
        if (td->levels) {
            double t = T_START;
            int k = 0;
            while (t < T) {
                env.t0.push_back(t);
                int kind = k % 4;  // slow, fast, rest, fast
                env.level.push_back(kind == 0 ? 0.2 : kind == 2 ? 0.0 : 1.0);
                t += kind == 2 ? rt.uniform(2, 4) : rt.uniform(5, 10);
                k++;
            }
        } else {
            env.t0.push_back(T_START);
            env.level.push_back(1.0);
        }
    }
    std::vector<AccBurst> bursts;
    if (td->translation) {
        double t = T_START + 0.5 + rt.uniform(0.5, 1.5);
        while (t < T) {
            AccBurst b;
            b.t0 = t;
            b.T = rt.uniform(0.6, 2.0);
            b.cycles = rt.uniform() < 0.5 ? 1.0 : 2.0;
            b.A = rt.unit3() * rt.uniform(2.0, 8.0);
            bool use = !td->levels || rt.uniform() < 0.4;  // mixed: in ~40 % of the slots
            if (use && b.t0 + b.T < T) bursts.push_back(b);
            t += b.T + rt.uniform(1.0, 3.0);
        }
    }
    const double B = spec.field_ut;
    const Vector3d m_ned(B * std::cos(spec.dip_deg * DEG), 0.0, B * std::sin(spec.dip_deg * DEG));
    std::vector<MagSoft> softs;
    std::vector<MagHeavy> heavies;
    if (td->mag_soft || td->mag_heavy) {
        double t = T_START + 2.0 + rt.uniform(0.0, 2.0);
        int k = 0;
        while (t < T) {
            bool soft = td->mag_soft && (!td->mag_heavy || k % 2 == 0);
            double dur;
            bool use = !td->levels || rt.uniform() < 0.4;
            if (soft) {
                MagSoft s;
                s.t0 = t;
                s.T = dur = rt.uniform(2.0, 6.0);
                s.D = rt.unit3() * (B * rt.uniform(0.3, 1.0));
                if (use && s.t0 + s.T < T) softs.push_back(s);
            } else {
                MagHeavy h;
                h.t0 = t;
                h.T = dur = td->mag_soft ? rt.uniform(2.0, 4.0) : rt.uniform(2.0, 5.0);
                if (use && h.t0 + h.T < T) heavies.push_back(h);
            }
            t += dur + (td->mag_soft ? rt.uniform(3.0, 6.0) : rt.uniform(1.0, 3.0));
            k++;
        }
    }
    Rng renv(cfg.seed * 3 + 0x4000);  // per-sample environment draws (heavy-tailed field)

    // --- sensor errors
    const bool on = cfg.apply_sensor_errors;
    Matrix3d Kg = draw_K(re, spec.gyro, on), Ka = draw_K(re, spec.acc, on), Km = draw_K(re, spec.mag, on);
    Vector3d hard = re.unit3() * (on ? spec.mag.hard_iron_ut : 0.0);
    Vector3d bg = re.normal3() * spec.gyro.bias0_std;
    Vector3d ba = re.normal3() * spec.acc.bias0_std;
    Vector3d bm = re.normal3() * spec.mag.bias0_std + hard;
    Matrix3d Kgi = Kg.inverse(), Kai = Ka.inverse(), Kmi = Km.inverse();

    o = Output();
    o.spec = spec;
    store(o.gyro_K, Kg);
    store(o.acc_K, Ka);
    store(o.mag_K, Km);
    store(o.gyro_b0, Kgi * bg);
    store(o.acc_b, Kai * ba);
    store(o.mag_b, Kmi * bm);
    store(o.field_ned, m_ned);
    o.t.resize(n);
    o.samples.resize(n);
    o.truth_ned.resize(n);
    o.gyro_bias.resize(n);
    o.acc_bias.resize(n);
    o.mag_bias.resize(n);
    o.moving.assign(n, 0);
    o.acc_disturbed.assign(n, 0);
    o.mag_disturbed.assign(n, 0);

    const double sg = noise_std_per_sample(spec.gyro, cfg.rate_hz);
    const double sa = noise_std_per_sample(spec.acc, cfg.rate_hz);
    const double sm = noise_std_per_sample(spec.mag, cfg.rate_hz);
    const double rwg = spec.gyro.bias_rw * std::sqrt(dt), rwa = spec.acc.bias_rw * std::sqrt(dt),
                 rwm = spec.mag.bias_rw * std::sqrt(dt);
    const Vector3d g_ned(0, 0, static_cast<double>(OM_GRAVITY_M_S2));

    std::vector<Quaterniond> qhist;  // true attitudes so far, kept only for a magnetometer latency
    if (cfg.mag_lag_s > 0) qhist.reserve(n);
    for (size_t k = 0; k < n; k++) {
        const double t = static_cast<double>(k) * dt;
        // rate held over (t_{k-1}, t_k]
        const double e = env.at(t);
        Vector3d w = e > 0 ? Vector3d(sines.at(t) * e) : Vector3d::Zero();
        if (k > 0) {
            double ang = w.norm() * dt;
            if (ang > 0) q = q * Quaterniond(Eigen::AngleAxisd(ang, w / w.norm()));
            q.normalize();
        }
        if (q.w() < 0) q.coeffs() = -q.coeffs();
        const Matrix3d R = q.toRotationMatrix();  // sensor -> NED
        Matrix3d Rm = R;  // the attitude the magnetometer reading shows (latency)
        if (cfg.mag_lag_s > 0) {
            qhist.push_back(q);
            double kl = std::max(0.0, (t - cfg.mag_lag_s) / dt);
            size_t j = std::min(static_cast<size_t>(kl), k);
            double fr = j < k ? kl - static_cast<double>(j) : 0.0;
            Rm = qhist[j].slerp(fr, qhist[std::min(j + 1, k)]).toRotationMatrix();
        }

        Vector3d alin = Vector3d::Zero();
        bool accd = false;
        for (const auto &b : bursts) {
            if (t >= b.t0 && t <= b.t0 + b.T) {
                alin += b.A * std::sin(2 * PI * b.cycles * (t - b.t0) / b.T);
                accd = true;
            }
        }
        Vector3d dist_ned = Vector3d::Zero(), dist_s = Vector3d::Zero();
        bool magd = false;
        for (const auto &s : softs) {
            if (t >= s.t0 && t <= s.t0 + s.T) {
                double x = std::sin(PI * (t - s.t0) / s.T);
                dist_ned += s.D * (x * x);
                magd = true;
            }
        }
        // draw the environment numbers for every sample (stream alignment)
        double u_hit = renv.uniform(), u_chi = renv.uniform();
        Vector3d z = renv.normal3();
        for (const auto &h : heavies) {
            if (t >= h.t0 && t <= h.t0 + h.T && u_hit < 0.3) {
                // multivariate Student-t, nu = 2: z / sqrt(chi2_2 / 2), chi2_2 = -2 ln U
                Vector3d d = z * (0.2 * B / std::sqrt(-std::log(u_chi)));
                double dn = d.norm();
                if (dn > 10 * B) d *= 10 * B / dn;
                dist_s += d;
                magd = true;
            }
        }

        // sensor biases: random walks
        if (k > 0) {
            bg += rn.normal3() * rwg;
            ba += rn.normal3() * rwa;
            bm += rn.normal3() * rwm;
        } else {
            rn.normal3();
            rn.normal3();
            rn.normal3();
        }
        Vector3d ng = rn.normal3() * sg, na = rn.normal3() * sa, nm = rn.normal3() * sm;

        const Vector3d f_true = R.transpose() * (alin - g_ned);  // specific force
        const Vector3d m_true = Rm.transpose() * (m_ned + dist_ned) + dist_s;
        const Vector3d gyro = Kgi * (w + bg) + ng;
        const Vector3d acc = Kai * (f_true + ba) + na;
        const Vector3d mag = Kmi * (m_true + bm) + nm;

        o.t[k] = t;
        om_imu_sample &s = o.samples[k];
        s.t_us = t_to_us(t);
        s.has = static_cast<uint8_t>(OM_HAS_GYRO | (k % static_cast<size_t>(cfg.acc_every) == 0 ? OM_HAS_ACC : 0u) |
                                     (k % static_cast<size_t>(cfg.mag_every) == 0 ? OM_HAS_MAG : 0u));
        s.gyro_rad_s = to_v(gyro);
        s.acc_m_s2 = to_v(acc);
        s.mag_ut = to_v(mag);
        o.truth_ned[k] = om_q(static_cast<om_real>(q.w()), static_cast<om_real>(q.x()), static_cast<om_real>(q.y()),
                              static_cast<om_real>(q.z()));
        o.gyro_bias[k] = to_v(Kgi * bg);
        o.acc_bias[k] = to_v(Kai * ba);
        o.mag_bias[k] = to_v(Kmi * bm);
        o.moving[k] = static_cast<uint8_t>(e > 0 || accd);
        o.acc_disturbed[k] = static_cast<uint8_t>(accd);
        o.mag_disturbed[k] = static_cast<uint8_t>(magd);
    }
    return true;
}

Log to_log(const Output &o, om_frame ref_frame)
{
    Log l;
    l.path = "(simulated)";
    l.t = o.t;
    l.samples = o.samples;
    l.ref.resize(o.truth_ned.size());
    for (size_t i = 0; i < o.truth_ned.size(); i++) l.ref[i] = om_quat_from_ned(o.truth_ned[i], ref_frame);
    l.ref_valid.assign(o.truth_ned.size(), 1);
    l.moving.resize(o.moving.size());
    for (size_t i = 0; i < o.moving.size(); i++) l.moving[i] = static_cast<int8_t>(o.moving[i]);
    l.has_mag_cols = true;
    l.has_ref_cols = true;
    l.has_moving_col = true;
    return l;
}

bool write_log_csv(const Output &o, om_frame ref_frame, const std::string &path, std::string &errmsg)
{
    FILE *f = path == "-" ? stdout : std::fopen(path.c_str(), "w");
    if (!f) {
        errmsg = path + ": cannot open for writing";
        return false;
    }
    std::fputs("t,gx,gy,gz,ax,ay,az,mx,my,mz,ref_qw,ref_qx,ref_qy,ref_qz,moving\n", f);
    for (size_t i = 0; i < o.samples.size(); i++) {
        const om_imu_sample &s = o.samples[i];
        om_quat r = om_quat_from_ned(o.truth_ned[i], ref_frame);
        auto d = [](om_real v) { return static_cast<double>(v); };
        // t to the microsecond (the resolution of t_us), everything else 9 significant digits
        // a sensor without a new reading in this row (multi-rate) gets empty fields
        char acc[64] = ",,", mag[64] = ",,";
        if (s.has & OM_HAS_ACC)
            std::snprintf(acc, sizeof acc, "%.9g,%.9g,%.9g", d(s.acc_m_s2.x), d(s.acc_m_s2.y), d(s.acc_m_s2.z));
        if (s.has & OM_HAS_MAG)
            std::snprintf(mag, sizeof mag, "%.9g,%.9g,%.9g", d(s.mag_ut.x), d(s.mag_ut.y), d(s.mag_ut.z));
        std::fprintf(f, "%.6f,%.9g,%.9g,%.9g,%s,%s,%.9g,%.9g,%.9g,%.9g,%d\n", o.t[i], d(s.gyro_rad_s.x),
                     d(s.gyro_rad_s.y), d(s.gyro_rad_s.z), acc, mag, d(r.w), d(r.x), d(r.y), d(r.z),
                     static_cast<int>(o.moving[i]));
    }
    bool ok = !std::ferror(f);
    if (f != stdout) ok = (std::fclose(f) == 0) && ok;
    else ok = (std::fflush(f) == 0) && ok;
    if (!ok) errmsg = path + ": write error";
    return ok;
}

}  // namespace sim
}  // namespace om
