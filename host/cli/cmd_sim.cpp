// cmd_sim.cpp - `openmotion sim`: write a simulated log (sensor readings + ground truth).
#include <cstdlib>

#include "cli/cli.hpp"
#include "sim/sim.hpp"

namespace {

const char *HELP_HEAD =
    "usage: openmotion sim --preset P --trajectory T --seconds N --rate HZ --seed S --out LOG.csv\n"
    "                      [--frame enu|ned] [--no-errors]\n\n"
    "Simulates an IMU (sensor models after Fossen 2011, error model X = M S (X_raw - b) + n of\n"
    "the paper's eq. 1) on a seeded random trajectory and writes the project's log format:\n"
    "  t,gx,gy,gz,ax,ay,az,mx,my,mz,ref_qw,ref_qx,ref_qy,ref_qz,moving\n"
    "ref_q* is the true sensor-to-earth attitude in the --frame earth frame: ENU by default,\n"
    "like the shared BROAD data (--frame ned for north-east-down). moving = 1 while rotating\n"
    "or translating. Same seed, same output; the trajectory depends only on the seed, not the\n"
    "preset. --out - writes to stdout.\n\n"
    "options:\n"
    "  --preset P        sensor specification (default consumer), see below\n"
    "  --trajectory T    motion (default smooth), see below\n"
    "  --seconds N       duration, s (default 60)\n"
    "  --rate HZ         sample rate, Hz (default 100)\n"
    "  --seed S          random seed, integer >= 0 (default 1)\n"
    "  --frame enu|ned   earth frame of the ref columns (default enu)\n"
    "  --no-errors       no scale/cross-axis/misalignment/hard-iron errors (bias + noise only)\n"
    "  --field-ut B      earth field magnitude, uT (default 50)\n"
    "  --dip-deg D       field inclination, deg, > 0 pointing down (default 60)\n"
    "  --acc-every N     multi-rate: accelerometer reading every N-th row only (others empty)\n"
    "  --mag-every N     multi-rate: magnetometer reading every N-th row only (others empty)\n"
    "  --mag-lag S       magnetometer latency: each reading shows the attitude of S seconds\n"
    "                    earlier (default 0)\n\n";

void print_help()
{
    std::fputs(HELP_HEAD, stdout);
    std::printf("presets (units: gyro rad/s, acc m/s^2, mag uT; noise = white noise std per sample at\n"
                "100 Hz; rw = bias random walk per sqrt(s); b0 = initial bias std; scale/cross/mis = std\n"
                "of S diagonal - 1, S off-diagonal, M angles (rad)):\n");
    for (const auto &n : om::sim::preset_names()) {
        om::sim::Spec s;
        if (!om::sim::preset(n, s)) continue;
        std::printf("  %s\n", n.c_str());
        auto line = [](const char *what, const om::sim::SensorErr &e) {
            std::printf("    %-4s noise %-9.3g rw %-9.3g b0 %-9.3g scale %-6.3g cross %-6.3g mis %-6.3g", what,
                        om::sim::noise_std_per_sample(e, 100.0), e.bias_rw, e.bias0_std, e.scale_std, e.cross_std,
                        e.misalign_std_rad);
            if (e.hard_iron_ut > 0) std::printf(" hard-iron %.3g", e.hard_iron_ut);
            std::printf("\n");
        };
        line("gyro", s.gyro);
        line("acc", s.acc);
        line("mag", s.mag);
    }
    std::printf("  (table1 = the paper's Table 1: gyro sigma_v 0.316 urad/s^0.5, sigma_u 0.316e-4\n"
                "   urad/s^1.5; acc noise 0.02, rw 0.002; mag noise 0.05 mG, rw 0.0023 mG; see sim.cpp)\n"
                "  earth field 50 uT, dip 60 deg; gravity 9.80665 m/s^2\n\n"
                "trajectories (all but rest start with 1 s at rest):\n");
    for (const auto &n : om::sim::trajectory_names())
        std::printf("  %-12s %s\n", n.c_str(), om::sim::trajectory_help(n).c_str());
}

int cmd_sim(int argc, char **argv)
{
    om::Args a(argc, argv, "sim");
    om::sim::Config cfg;
    std::string out, frame = "enu";
    double field = -1, dip = -1000;
    while (a.next()) {
        if (a.is("--help") || a.is("-h")) {
            print_help();
            return 0;
        } else if (a.is("--preset")) {
            if (!a.value(cfg.preset)) return 2;
        } else if (a.is("--trajectory")) {
            if (!a.value(cfg.trajectory)) return 2;
        } else if (a.is("--seconds")) {
            if (!a.value_double(cfg.seconds)) return 2;
        } else if (a.is("--rate")) {
            if (!a.value_double(cfg.rate_hz)) return 2;
        } else if (a.is("--seed")) {
            long s;
            if (!a.value_long(s)) return 2;
            if (s < 0) {
                std::fprintf(stderr, "openmotion sim: --seed must be >= 0\n");
                return 2;
            }
            cfg.seed = static_cast<uint64_t>(s);
        } else if (a.is("--out")) {
            if (!a.value(out)) return 2;
        } else if (a.is("--frame")) {
            if (!a.value(frame)) return 2;
        } else if (a.is("--no-errors")) {
            cfg.apply_sensor_errors = false;
        } else if (a.is("--field-ut")) {
            if (!a.value_double(field)) return 2;
        } else if (a.is("--dip-deg")) {
            if (!a.value_double(dip)) return 2;
        } else if (a.is("--mag-lag")) {
            if (!a.value_double(cfg.mag_lag_s)) return 2;
            if (!(cfg.mag_lag_s >= 0.0 && cfg.mag_lag_s <= 1.0)) {
                std::fprintf(stderr, "openmotion sim: --mag-lag must be in [0, 1] s\n");
                return 2;
            }
        } else if (a.is("--acc-every") || a.is("--mag-every")) {
            bool is_acc = a.is("--acc-every");
            long v;
            if (!a.value_long(v)) return 2;
            if (v < 1 || v > 1000000) {
                std::fprintf(stderr, "openmotion sim: --acc-every/--mag-every must be >= 1\n");
                return 2;
            }
            (is_acc ? cfg.acc_every : cfg.mag_every) = static_cast<int>(v);
        } else {
            return a.fail_unknown();
        }
    }
    if (out.empty()) {
        std::fprintf(stderr, "openmotion sim: --out is required (see --help)\n");
        return 2;
    }
    if (frame != "enu" && frame != "ned") {
        std::fprintf(stderr, "openmotion sim: --frame is enu or ned\n");
        return 2;
    }
    if (field != -1 || dip != -1000) {
        if (!om::sim::preset(cfg.preset, cfg.spec)) {
            std::fprintf(stderr, "openmotion sim: unknown preset '%s' (see --help)\n", cfg.preset.c_str());
            return 2;
        }
        if (field != -1) {
            if (!(field > 0)) {
                std::fprintf(stderr, "openmotion sim: --field-ut must be > 0\n");
                return 2;
            }
            cfg.spec.field_ut = field;
        }
        if (dip != -1000) {
            if (!(dip >= -90 && dip <= 90)) {
                std::fprintf(stderr, "openmotion sim: --dip-deg must be in [-90, 90]\n");
                return 2;
            }
            cfg.spec.dip_deg = dip;
        }
        cfg.override_spec = true;
    }
    om::sim::Output o;
    std::string err;
    if (!om::sim::simulate(cfg, o, err)) {
        std::fprintf(stderr, "openmotion sim: %s\n", err.c_str());
        return 2;
    }
    if (!om::sim::write_log_csv(o, frame == "enu" ? OM_FRAME_ENU : OM_FRAME_NED, out, err)) {
        std::fprintf(stderr, "openmotion sim: %s\n", err.c_str());
        return 1;
    }
    return 0;
}

}  // namespace

OM_REGISTER_COMMAND("sim", "simulate an IMU log with ground truth (presets, trajectories)", cmd_sim);
