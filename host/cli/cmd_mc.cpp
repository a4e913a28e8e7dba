// cmd_mc.cpp - `openmotion mc`: the paper's section 5.2 Monte-Carlo experiment. For each
// noise strength, R seeded runs; each run simulates one trajectory (host/sim), draws an
// initial attitude error, and runs every filter from that perturbed attitude. Scores per the
// paper: s1 = eps-bar (eqs. 20-24, mean over the run's samples of eq. 22's eps, averaged over
// the runs) and s2 = 1 / (eps-bar * tau-bar) (eq. 25) with tau-bar the measured mean time of
// one update (filter update + reading its quaternion, timed over the whole run).
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdlib>
#include <map>
#include <random>
#include <unistd.h>
#include <sstream>
#include <sys/stat.h>

#include "cli/cli.hpp"
#include "ref/pcrb.hpp"
#include "sim/sim.hpp"

namespace {

const double PI = 3.14159265358979323846;
const double DEG = PI / 180.0;

struct Strength {
    const char *label;
    double factor;  // multiplies every white-noise and bias-random-walk figure of the base preset
};

enum class Init { Paper, Uniform, YawModes };

// Scenario table: add a row to add a scenario.
struct Scenario {
    const char *name;
    const char *trajectory;
    const char *preset;
    Strength strengths[3];
    Init init;
    const char *help;
};

const Scenario SCENARIOS[] = {
    {"paper", "smooth", "table1", {{"weak", 1}, {"moderate", 10}, {"strong", 100}}, Init::Paper,
     "section 5.2: Table 1 sensors with noise x1/x10/x100, smooth random rotation, initial "
     "error angle ~ N(20 deg, 50^2) about a random axis"},
    {"heavy-mag", "magheavy", "table1", {{"weak", 1}, {"moderate", 10}, {"strong", 100}}, Init::Paper,
     "as paper, on the magheavy trajectory (heavy-tailed Student-t magnetic bursts ~60 % of the time)"},
    {"magdist", "magdist", "table1", {{"weak", 1}, {"moderate", 10}, {"strong", 100}}, Init::Paper,
     "as paper, on the magdist trajectory (soft transient fields + heavy-tailed bursts)"},
    {"translation", "translation", "table1", {{"weak", 1}, {"moderate", 10}, {"strong", 100}}, Init::Paper,
     "as paper, with linear-acceleration bursts of 2-8 m/s^2"},
    {"multimodal", "smooth", "table1", {{"weak", 1}, {"moderate", 10}, {"strong", 100}}, Init::Uniform,
     "as paper, but the initial attitude is uniformly random (errors up to 180 deg)"},
    {"heading-modes", "smooth", "consumer", {{"low", 0.5}, {"nominal", 1}, {"high", 3}}, Init::YawModes,
     "multi-modal prior: the start is R_z(90 deg r) q_true(0), r uniform in 0..3 (heading known only up "
     "to a 4-fold symmetric mounting); filters told so (FilterOptions::q0_yaw_modes = 4): pf spreads "
     "its particles over the 4 modes, Kalman filters start at the given one; consumer noise x0.5/x1/x3"},
    {"consumer", "mixed", "consumer", {{"low", 0.5}, {"nominal", 1}, {"high", 3}}, Init::Paper,
     "phone-class MEMS (consumer preset, residual calibration errors) noise x0.5/x1/x3 on the mixed trajectory"},
};

const Scenario *find_scenario(const std::string &n)
{
    for (const auto &s : SCENARIOS)
        if (n == s.name) return &s;
    return nullptr;
}

const char *HELP =
    "usage: openmotion mc [--scenario NAME] [--filters a,b,c] [--runs N] [--seconds S]\n"
    "                     [--rate HZ] [--seed S] [--out-dir DIR] [--converge-deg D] [--no-plot]\n\n"
    "The paper's section 5.2 Monte-Carlo experiment: for each of three noise strengths, N runs\n"
    "(default 30) of S seconds (default 60) at HZ (default 100). Each run simulates a trajectory\n"
    "(its seed is seed*1000 + run: the same trajectory and unit noise at every strength), draws\n"
    "an initial attitude error dq0 (angle ~ N(20 deg, 50^2 deg^2) about a uniformly random axis,\n"
    "as the paper states) and starts every filter at dq0 (x) q_true(0) (FilterOptions q0, NED).\n"
    "Noise strengths scale the preset's white-noise and bias-random-walk figures of all three\n"
    "sensors by the factor shown (initial biases and calibration errors are not scaled).\n\n"
    "Per filter and strength it prints: s1 = eps-bar (paper eqs. 20-24: mean over samples of\n"
    "eq. 22's MRP error eps, rad, then mean over runs) with its std over runs; tau-bar, the\n"
    "measured time per update (update + quat(), us; each run's mean, median over runs);\n"
    "s2 = 1/(s1 tau-bar) (eq. 25, tau in s); the steady-state error (mean total angle error\n"
    "over the last quarter of each run, deg); and how many runs converged (mean total error\n"
    "over the last 10 % of the run below --converge-deg, default 5).\n"
    "Writes DIR/mc_runs.csv (one row per run and filter), DIR/mc_summary.csv and, through\n"
    "tools/plot_mc.py, DIR/mc_fig3.png (bars of s1 and s2 like the paper's Figure 3).\n"
    "Default DIR build/mc (build/mc/<scenario> for other scenarios). Progress on stderr.\n\n"
    "  --filters a,b,c   filters to run (default: every registered filter except the\n"
    "                    mahony-textbook yardstick, which runs only when named)\n"
    "  --no-mag          run the filters 6D\n"
    "  --list            list the scenarios\n\n"
    "scenarios:\n";

struct Acc {
    std::vector<double> eps, tau_s, steady_deg;
    int converged = 0;
    long nonfinite = 0;
};

std::vector<std::string> split(const std::string &s)
{
    std::vector<std::string> v;
    std::stringstream ss(s);
    std::string x;
    while (std::getline(ss, x, ','))
        if (!x.empty()) v.push_back(x);
    return v;
}

double mean(const std::vector<double> &v)
{
    double s = 0;
    for (double x : v) s += x;
    return v.empty() ? std::nan("") : s / static_cast<double>(v.size());
}
double stdev(const std::vector<double> &v)
{
    if (v.size() < 2) return 0;
    double m = mean(v), s = 0;
    for (double x : v) s += (x - m) * (x - m);
    return std::sqrt(s / static_cast<double>(v.size() - 1));
}

// Initial attitude error, from its own stream so it is the same at every strength.
om_quat draw_init_error(uint64_t seed, Init mode, double &angle_deg)
{
    std::mt19937_64 g(seed * 0x9E3779B97F4A7C15ull + 0x5eed);
    auto uni = [&]() { return (static_cast<double>(g() >> 11) + 0.5) * (1.0 / 9007199254740992.0); };
    auto nrm = [&]() { return std::sqrt(-2.0 * std::log(uni())) * std::cos(2 * PI * uni()); };
    if (mode == Init::YawModes) {
        int r = static_cast<int>(g() % 4u);
        angle_deg = 90.0 * (r == 3 ? 1 : r);
        return om_quat_from_rotvec(om_v3(0, 0, static_cast<om_real>(r * PI / 2)));
    }
    if (mode == Init::Uniform) {
        double w = nrm(), x = nrm(), y = nrm(), z = nrm();
        double n = std::sqrt(w * w + x * x + y * y + z * z);
        om_quat q = om_q(static_cast<om_real>(w / n), static_cast<om_real>(x / n), static_cast<om_real>(y / n),
                         static_cast<om_real>(z / n));
        angle_deg = 2 * std::acos(std::min(1.0, std::fabs(w / n))) / DEG;
        return q;
    }
    double ang = (20.0 + 50.0 * nrm()) * DEG;  // N(20, 50^2) deg, sign = flip of the axis
    double ax[3], n = 0;
    do {
        n = 0;
        for (double &a : ax) {
            a = nrm();
            n += a * a;
        }
    } while (n < 1e-12);
    n = std::sqrt(n);
    angle_deg = std::fabs(ang) / DEG;
    om_vec3 rv = om_v3(static_cast<om_real>(ang * ax[0] / n), static_cast<om_real>(ang * ax[1] / n),
                       static_cast<om_real>(ang * ax[2] / n));
    return om_quat_from_rotvec(rv);
}

void scale_spec(om::sim::Spec &s, double f)
{
    for (om::sim::SensorErr *e : {&s.gyro, &s.acc, &s.mag}) {
        e->noise_density *= f;
        e->noise_std *= f;
        e->bias_rw *= f;
    }
}

bool make_dir(const std::string &d)
{
    std::string cur;
    for (size_t i = 0; i <= d.size(); i++) {
        if (i == d.size() || d[i] == '/') {
            if (!cur.empty()) ::mkdir(cur.c_str(), 0777);
        }
        if (i < d.size()) cur += d[i];
    }
    struct stat st;
    return ::stat(d.c_str(), &st) == 0 && S_ISDIR(st.st_mode);
}

volatile double g_sink;

// tools/plot_mc.py: from the current directory (make mc), else next to the binary
// (build/openmotion or build/<variant>/openmotion).
std::string find_plot_script()
{
    struct stat st;
    if (::stat("tools/plot_mc.py", &st) == 0) return "tools/plot_mc.py";
    char buf[4096];
    ssize_t len = ::readlink("/proc/self/exe", buf, sizeof buf - 1);
    if (len > 0) {
        buf[len] = 0;
        std::string d(buf);
        d = d.substr(0, d.rfind('/'));
        for (const char *up : {"/../tools/plot_mc.py", "/../../tools/plot_mc.py"})
            if (::stat((d + up).c_str(), &st) == 0) return d + up;
    }
    return "tools/plot_mc.py";
}

int cmd_mc(int argc, char **argv)
{
    om::Args a(argc, argv, "mc");
    std::string scen = "paper", filters_s, out_dir;
    long runs = 30;
    double seconds = 60, rate = 100, conv_deg = 5;
    long seed = 1;
    bool plot = true, use_mag = true;
    while (a.next()) {
        if (a.is("--help") || a.is("-h") || a.is("--list")) {
            if (!a.is("--list")) std::fputs(HELP, stdout);
            for (const auto &s : SCENARIOS) std::printf("  %-12s %s\n", s.name, s.help);
            return 0;
        } else if (a.is("--scenario")) {
            if (!a.value(scen)) return 2;
        } else if (a.is("--filters")) {
            if (!a.value(filters_s)) return 2;
        } else if (a.is("--runs")) {
            if (!a.value_long(runs)) return 2;
        } else if (a.is("--seconds")) {
            if (!a.value_double(seconds)) return 2;
        } else if (a.is("--rate")) {
            if (!a.value_double(rate)) return 2;
        } else if (a.is("--seed")) {
            if (!a.value_long(seed)) return 2;
        } else if (a.is("--out-dir")) {
            if (!a.value(out_dir)) return 2;
        } else if (a.is("--converge-deg")) {
            if (!a.value_double(conv_deg)) return 2;
        } else if (a.is("--no-plot")) {
            plot = false;
        } else if (a.is("--no-mag")) {
            use_mag = false;
        } else {
            return a.fail_unknown();
        }
    }
    const Scenario *sc = find_scenario(scen);
    if (!sc) {
        std::fprintf(stderr, "openmotion mc: unknown scenario '%s' (see --list)\n", scen.c_str());
        return 2;
    }
    if (runs < 1 || runs > 100000 || seed < 0 || !(seconds > 0) || !(rate > 0) || !(conv_deg > 0)) {
        std::fprintf(stderr, "openmotion mc: need --runs >= 1, --seed >= 0, --seconds, --rate, --converge-deg > 0\n");
        return 2;
    }
    if (out_dir.empty()) out_dir = scen == "paper" ? "build/mc" : "build/mc/" + scen;
    std::vector<std::string> names;
    if (filters_s.empty()) {
        for (const auto &f : om::all_filters())
            if (f.name != "mahony-textbook") names.push_back(f.name);
    } else {
        names = split(filters_s);
        for (const auto &n : names)
            if (!om::find_filter(n)) {
                std::fprintf(stderr, "openmotion mc: unknown filter '%s' (have: %s)\n", n.c_str(),
                             om::filter_names().c_str());
                return 2;
            }
    }
    if (names.empty()) {
        std::fprintf(stderr, "openmotion mc: no filters registered\n");
        return 1;
    }
    if (!make_dir(out_dir)) {
        std::fprintf(stderr, "openmotion mc: cannot create directory %s\n", out_dir.c_str());
        return 1;
    }
    std::string runs_path = out_dir + "/mc_runs.csv", sum_path = out_dir + "/mc_summary.csv";
    FILE *fr = std::fopen(runs_path.c_str(), "w");
    if (!fr) {
        std::fprintf(stderr, "openmotion mc: %s: cannot open for writing\n", runs_path.c_str());
        return 1;
    }
    std::fprintf(fr, "scenario,strength,factor,run,seed,init_err_deg,filter,eps_mean_rad,tau_us,steady_deg,final_deg,"
                     "converged,nonfinite\n");
    om::sim::Spec base;
    om::sim::preset(sc->preset, base);
    std::fprintf(stderr, "mc: scenario %s (%s, preset %s), %ld runs x %g s at %g Hz, filters: ", sc->name,
                 sc->trajectory, sc->preset, runs, seconds, rate);
    for (size_t i = 0; i < names.size(); i++) std::fprintf(stderr, "%s%s", i ? "," : "", names[i].c_str());
    std::fprintf(stderr, "\n");

    std::map<std::pair<int, std::string>, Acc> acc;
    // PCRB check (scenario paper, first strength = Table 1 as specified): the simulations are
    // kept and compared with the bound after the loop (host/ref/pcrb.hpp)
    const bool do_pcrb = std::string(sc->name) == "paper" && use_mag;
    std::vector<om::sim::Output> pcrb_runs;
    auto t_start = std::chrono::steady_clock::now();
    std::vector<om_quat> est;
    for (int si = 0; si < 3; si++) {
        const Strength &st = sc->strengths[si];
        for (long r = 0; r < runs; r++) {
            om::sim::Config cfg;
            cfg.trajectory = sc->trajectory;
            cfg.seconds = seconds;
            cfg.rate_hz = rate;
            cfg.seed = static_cast<uint64_t>(seed) * 1000u + static_cast<uint64_t>(r);
            cfg.override_spec = true;
            cfg.spec = base;
            scale_spec(cfg.spec, st.factor);
            om::sim::Output o;
            std::string err;
            if (!om::sim::simulate(cfg, o, err)) {
                std::fprintf(stderr, "openmotion mc: %s\n", err.c_str());
                std::fclose(fr);
                return 1;
            }
            if (do_pcrb && si == 0) pcrb_runs.push_back(o);
            double init_deg = 0;
            om_quat dq = draw_init_error(cfg.seed, sc->init, init_deg);
            om_quat q0 = om_quat_normalize(om_quat_mul(dq, o.truth_ned[0]));
            const size_t n = o.samples.size();
            std::fprintf(stderr, "mc [%s x%g] run %ld/%ld (init error %.1f deg):", st.label, st.factor, r + 1, runs,
                         init_deg);
            for (const auto &name : names) {
                om::FilterOptions opts;
                opts.frame = OM_FRAME_NED;
                opts.use_mag = use_mag;
                opts.has_q0 = true;
                opts.q0 = q0;
                opts.q0_yaw_modes = sc->init == Init::YawModes ? 4 : 1;
                auto f = om::find_filter(name)->make(opts, err);
                if (!f) {
                    std::fprintf(stderr, "\nopenmotion mc: filter %s: %s\n", name.c_str(), err.c_str());
                    std::fclose(fr);
                    return 1;
                }
                est.resize(n);
                auto t0 = std::chrono::steady_clock::now();
                for (size_t k = 0; k < n; k++) {
                    (void)f->update(o.samples[k]);
                    est[k] = f->quat();
                }
                auto t1 = std::chrono::steady_clock::now();
                g_sink = static_cast<double>(est[n - 1].w);
                double tau = std::chrono::duration<double>(t1 - t0).count() / static_cast<double>(n);
                double se = 0, ss = 0, sf = 0;
                long nss = 0, nf = 0, bad = 0;
                const size_t k_ss = n - n / 4, k_f = n - std::max<size_t>(1, n / 10);
                for (size_t k = 0; k < n; k++) {
                    double e, ang;
                    if (!om_quat_isfinite(est[k])) {
                        e = 4.0 / std::sqrt(3.0);  // the largest eq. 22 value (180 deg error)
                        ang = 180.0;
                        bad++;
                    } else {
                        e = static_cast<double>(om_metric_paper_eps(o.truth_ned[k], est[k], nullptr));
                        ang = static_cast<double>(om_quat_angle(o.truth_ned[k], est[k])) / DEG;
                    }
                    se += e;
                    if (k >= k_ss) {
                        ss += ang;
                        nss++;
                    }
                    if (k >= k_f) {
                        sf += ang;
                        nf++;
                    }
                }
                double eps = se / static_cast<double>(n), steady = ss / static_cast<double>(nss),
                       fin = sf / static_cast<double>(nf);
                bool conv = fin < conv_deg;
                Acc &A = acc[{si, name}];
                A.eps.push_back(eps);
                A.tau_s.push_back(tau);
                A.steady_deg.push_back(steady);
                A.converged += conv;
                A.nonfinite += bad;
                std::fprintf(fr, "%s,%s,%g,%ld,%llu,%.3f,%s,%.9g,%.6g,%.6g,%.6g,%d,%ld\n", sc->name, st.label,
                             st.factor, r, static_cast<unsigned long long>(cfg.seed), init_deg, name.c_str(), eps,
                             tau * 1e6, steady, fin, conv ? 1 : 0, bad);
                std::fprintf(stderr, " %s %.4g%s", name.c_str(), eps, conv ? "" : "(!)");
            }
            double el = std::chrono::duration<double>(std::chrono::steady_clock::now() - t_start).count();
            std::fprintf(stderr, "  [%.0f s]\n", el);
        }
    }
    std::fclose(fr);

    FILE *fs = std::fopen(sum_path.c_str(), "w");
    if (!fs) {
        std::fprintf(stderr, "openmotion mc: %s: cannot open for writing\n", sum_path.c_str());
        return 1;
    }
    std::fprintf(fs, "scenario,strength,factor,filter,runs,s1_eps_mean_rad,s1_std,tau_us,s2,steady_deg,converged\n");
    std::printf("scenario %s: %s trajectory, %s preset, %ld runs x %g s at %g Hz%s\n", sc->name, sc->trajectory,
                sc->preset, runs, seconds, rate, use_mag ? "" : ", 6D");
    std::printf("%-10s %-16s %12s %10s %10s %12s %11s %10s\n", "strength", "filter", "s1=eps(rad)", "s1 std",
                "tau(us)", "s2=1/(e*t)", "steady(deg)", "converged");
    for (int si = 0; si < 3; si++) {
        const Strength &st = sc->strengths[si];
        for (const auto &name : names) {
            const Acc &A = acc[{si, name}];
            // tau-bar: median over runs of each run's mean update time (robust to other
            // processes preempting a run on a shared machine)
            std::vector<double> ts = A.tau_s;
            std::sort(ts.begin(), ts.end());
            double tau = ts.size() % 2 ? ts[ts.size() / 2] : 0.5 * (ts[ts.size() / 2 - 1] + ts[ts.size() / 2]);
            double s1 = mean(A.eps), s2 = 1.0 / (s1 * tau);
            std::printf("%-10s %-16s %12.5g %10.3g %10.3f %12.4g %11.3f %6d/%-3ld%s\n", st.label, name.c_str(), s1,
                        stdev(A.eps), tau * 1e6, s2, mean(A.steady_deg), A.converged, runs,
                        A.nonfinite ? " NONFINITE" : "");
            std::fprintf(fs, "%s,%s,%g,%s,%ld,%.9g,%.6g,%.6g,%.6g,%.6g,%d\n", sc->name, st.label, st.factor,
                         name.c_str(), runs, s1, stdev(A.eps), tau * 1e6, s2, mean(A.steady_deg), A.converged);
        }
    }
    std::fclose(fs);
    if (do_pcrb && !pcrb_runs.empty()) {
        // The bound of the full Table 1 model (attitude, gyro bias, accelerometer and
        // magnetometer bias random walks; raw vectors), against the MEKF in the paper
        // configuration with the vector magnetometer and the known field, over the second
        // half of each run (see host/ref/pcrb.cpp for the method).
        const om::sim::Spec &sp = pcrb_runs[0].spec;
        om::ref::PcrbModel pm;
        pm.sigma_v = sp.gyro.noise_density;
        pm.sigma_u = sp.gyro.bias_rw;
        pm.sigma_acc = om::sim::noise_std_per_sample(sp.acc, rate);
        pm.sigma_mag = om::sim::noise_std_per_sample(sp.mag, rate);
        pm.p0_att_rad = 0.01;
        pm.p0_bias_rad_s = sp.gyro.bias0_std > 0 ? sp.gyro.bias0_std : 1e-9;
        pm.acc_bias_rw = sp.acc.bias_rw;
        pm.mag_bias_rw = sp.mag.bias_rw;
        pm.acc_bias0 = sp.acc.bias0_std;
        pm.mag_bias0 = sp.mag.bias0_std;
        pm.full_mag = true;
        om::ref::PcrbCheck pc;
        std::string perr;
        if (om::ref::mekf_vs_pcrb_runs(pcrb_runs, pm, pc, perr))
            std::printf("PCRB (%s x%g, %d runs, second half): MEKF (paper config, vector magnetometer, known field) "
                        "RMS %.4g rad, bound %.4g rad (attitude, gyro/acc/mag bias states), ratio %.3f +- %.3f "
                        "(MC std error); MEKF's own sqrt(tr P) %.4g rad\n",
                        sc->strengths[0].label, sc->strengths[0].factor, pc.runs, pc.mekf_rms_rad,
                        pc.pcrb_full_rms_rad, pc.ratio, pc.ratio_se, pc.mekf_cov_rms_rad);
        else
            std::fprintf(stderr, "mc: PCRB check failed: %s\n", perr.c_str());
    }
    double el = std::chrono::duration<double>(std::chrono::steady_clock::now() - t_start).count();
    std::printf("wrote %s, %s (%.1f s)\n", runs_path.c_str(), sum_path.c_str(), el);
    if (plot) {
        std::string png = out_dir + "/mc_fig3.png";
        std::string cmd = "/usr/bin/python3 '" + find_plot_script() + "' '" + sum_path + "' '" + png + "'";
        int rc = std::system(cmd.c_str());
        if (rc != 0)
            std::fprintf(stderr, "mc: plotting failed (%s): is python3-matplotlib installed?\n", cmd.c_str());
        else
            std::printf("wrote %s\n", png.c_str());
    }
    return 0;
}

}  // namespace

OM_REGISTER_COMMAND("mc", "paper section 5.2 Monte-Carlo scores s1, s2 per filter and noise strength", cmd_mc);
