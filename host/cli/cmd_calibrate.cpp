// cmd_calibrate.cpp - `openmotion calibrate acc|gyro|mag`: bench calibration procedures from
// a log into the CAL.json result format (host/common/calfile.hpp), and `calibrate simulate`
// to produce such logs with known errors.
#include <Eigen/Dense>
#include <cmath>
#include <cstdio>
#include <cstring>

#include "calib/calib.hpp"
#include "calib/calsim.hpp"
#include "cli/cli.hpp"
#include "common/calfile.hpp"
#include "common/log.hpp"

namespace {

const char *HELP =
    "usage: openmotion calibrate acc|gyro|mag --in LOG.csv --out CAL.json [options]\n"
    "       openmotion calibrate simulate acc|gyro|mag --out LOG.csv [--seed S] [--preset P]\n"
    "                                     [--truth TRUE.json] [--turn-deg D]\n\n"
    "Calibrates one sensor from a bench log (the project's CSV log format) and writes its entry\n"
    "into CAL.json, keeping the other sensors already there:\n"
    "  {\"acc\": {\"b\": [bx,by,bz], \"K\": [[..],[..],[..]], ...}, \"gyro\": {...}, \"mag\": {...}}\n"
    "meaning corrected = K (raw - b) in the log's units (`openmotion fuse --cal CAL.json`).\n\n"
    "acc   The device rests in 6 or more orientations (each axis up and down; tilted poses also\n"
    "      determine the cross-axis terms), a few seconds still in each, moved in between. Rests\n"
    "      are found from the gyro and accelerometer variance; their means are fitted so that\n"
    "      |K (a - b)| = g (Freescale/NXP AN4399 multi-position least squares). K is symmetric:\n"
    "      a rotation of the axes is not observable from |a|; the tool lists the parameters the\n"
    "      poses do not determine.\n"
    "gyro  Rest >= 5 s, then one full turn (--turn-deg) about each of +x, -x, +y, -y, +z, -z (any\n"
    "      order and speed), with rests of a few seconds between them (Zhang et al. 2009). Each\n"
    "      pair of opposite turns cancels the earth rate and the bias; scale factors and\n"
    "      misalignments (full K) follow by least squares, the bias from the rests.\n"
    "mag   The device is turned through many orientations (ideally the whole sphere). TWOSTEP\n"
    "      (centred least-squares ellipsoid, Gebre-Egziabher et al. 2001), then the maximum-\n"
    "      likelihood refinement (Newton steps, Armijo line search, gradient fallback; Vasconcelos\n"
    "      et al. 2011). K is symmetric and scaled so that |corrected| equals the field: by default\n"
    "      the sensor's own mean gain (det K = 1, in the log's unit), --field F to give it, --unit\n"
    "      for |corrected| = 1. The fit residual is reported and stored.\n\n"
    "options:\n"
    "  --in FILE          input log (t,gx,gy,gz,ax,ay,az[,mx,my,mz])\n"
    "  --out FILE         CAL.json to write or update\n"
    "  --turn-deg D       gyro: nominal turn angle, deg (default 360)\n"
    "  --field F          mag: |corrected| target in the log's unit (default: sensor mean gain)\n"
    "  --unit             mag: |corrected| = 1\n"
    "  --min-rest S       shortest rest, s (default 1.0)\n"
    "  --quiet            no report on stderr\n\n"
    "Errors (exit 1) say what is missing: no rests, too few poses, a missing turn, a planar\n"
    "magnetometer cloud, no finite readings. Nothing is written then.\n";

int simulate_cmd(int argc, char **argv)
{
    om::Args a(argc, argv, "calibrate simulate");
    std::string sensor, out, truth, preset = "consumer";
    long seed = 1;
    double turn = 360, seconds = 90;
    bool have_sensor = false;
    while (a.next()) {
        if (a.is("--help") || a.is("-h")) {
            std::fputs(HELP, stdout);
            return 0;
        } else if (a.is("--out")) {
            if (!a.value(out)) return 2;
        } else if (a.is("--truth")) {
            if (!a.value(truth)) return 2;
        } else if (a.is("--preset")) {
            if (!a.value(preset)) return 2;
        } else if (a.is("--seed")) {
            if (!a.value_long(seed)) return 2;
        } else if (a.is("--turn-deg")) {
            if (!a.value_double(turn)) return 2;
        } else if (a.is("--seconds")) {
            if (!a.value_double(seconds)) return 2;
        } else if (!have_sensor && a.opt().size() && a.opt()[0] != '-') {
            sensor = a.opt();
            have_sensor = true;
        } else {
            return a.fail_unknown();
        }
    }
    if (sensor != "acc" && sensor != "gyro" && sensor != "mag") {
        std::fprintf(stderr, "openmotion calibrate simulate: give the procedure: acc, gyro or mag\n");
        return 2;
    }
    if (out.empty() || seed < 0) {
        std::fprintf(stderr, "openmotion calibrate simulate: --out is required (and --seed >= 0)\n");
        return 2;
    }
    om::sim::Spec probe;
    if (!om::sim::preset(preset, probe)) {
        std::fprintf(stderr, "openmotion calibrate simulate: unknown preset '%s'\n", preset.c_str());
        return 2;
    }
    om::sim::Spec spec = om::calsim::error_spec(preset);
    om::calsim::Proc p;
    std::string err;
    bool ok = sensor == "acc"    ? om::calsim::acc_procedure(spec, static_cast<uint64_t>(seed), 24, 100, p, err)
              : sensor == "gyro" ? om::calsim::gyro_procedure(spec, static_cast<uint64_t>(seed), turn, 100, p, err)
                                 : om::calsim::mag_procedure(spec, static_cast<uint64_t>(seed), seconds, 100, p, err);
    if (!ok || !om::calsim::write_proc_csv(p, out, err)) {
        std::fprintf(stderr, "openmotion calibrate simulate: %s\n", err.c_str());
        return 1;
    }
    if (!truth.empty()) {
        // the true correction of all three sensors (same seed and spec: same draws)
        const om::calsim::Truth &t = p.truth;
        struct {
            const char *n;
            const double (*K)[3];
            const double *b;
        } e[3] = {{"acc", t.acc_K, t.acc_b}, {"gyro", t.gyro_K, t.gyro_b0}, {"mag", t.mag_K, t.mag_b}};
        for (auto &x : e) {
            om::Json j = om::Json::object();
            double K[3][3], b[3];
            for (int r = 0; r < 3; r++) {
                b[r] = x.b[r];
                for (int c = 0; c < 3; c++) K[r][c] = x.K[r][c];
            }
            j.set("b", om::Json::vec3(b));
            j.set("K", om::Json::mat3(K));
            // the rotation in K's polar decomposition K = R P: what no magnitude-based
            // calibration (acc, mag) can recover
            Eigen::Matrix3d Km;
            for (int r = 0; r < 3; r++)
                for (int c = 0; c < 3; c++) Km(r, c) = K[r][c];
            Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> es(Km.transpose() * Km);
            Eigen::Matrix3d P = es.eigenvectors() * es.eigenvalues().cwiseSqrt().asDiagonal() *
                                es.eigenvectors().transpose();
            Eigen::Matrix3d R = Km * P.inverse();
            double ca = std::max(-1.0, std::min(1.0, (R.trace() - 1) / 2));
            j.set("rotation_deg", om::Json::number(std::acos(ca) * 180.0 / M_PI));
            if (!om::update_cal_json(truth, x.n, j, err)) {
                std::fprintf(stderr, "openmotion calibrate simulate: %s\n", err.c_str());
                return 1;
            }
        }
    }
    return 0;
}

int cmd_calibrate(int argc, char **argv)
{
    if (argc >= 2 && std::strcmp(argv[1], "simulate") == 0) return simulate_cmd(argc - 1, argv + 1);
    om::Args a(argc, argv, "calibrate");
    std::string sensor, in, out;
    double turn = 360, field = 0, min_rest = 1.0;
    bool unit = false, quiet = false, have_sensor = false, have_field = false;
    while (a.next()) {
        if (a.is("--help") || a.is("-h")) {
            std::fputs(HELP, stdout);
            return 0;
        } else if (a.is("--in")) {
            if (!a.value(in)) return 2;
        } else if (a.is("--out")) {
            if (!a.value(out)) return 2;
        } else if (a.is("--turn-deg")) {
            if (!a.value_double(turn)) return 2;
        } else if (a.is("--field")) {
            if (!a.value_double(field)) return 2;
            have_field = true;
        } else if (a.is("--min-rest")) {
            if (!a.value_double(min_rest)) return 2;
        } else if (a.is("--unit")) {
            unit = true;
        } else if (a.is("--quiet")) {
            quiet = true;
        } else if (!have_sensor && a.opt().size() && a.opt()[0] != '-') {
            sensor = a.opt();
            have_sensor = true;
        } else {
            return a.fail_unknown();
        }
    }
    if (sensor != "acc" && sensor != "gyro" && sensor != "mag") {
        std::fprintf(stderr, "openmotion calibrate: give the sensor: acc, gyro or mag (see --help)\n");
        return 2;
    }
    if (in.empty() || out.empty()) {
        std::fprintf(stderr, "openmotion calibrate: --in and --out are required (see --help)\n");
        return 2;
    }
    if (!(turn > 0) || turn > 3600) {
        std::fprintf(stderr, "openmotion calibrate: --turn-deg must be in (0, 3600]\n");
        return 2;
    }
    if ((have_field && !(field > 0)) || (have_field && unit)) {
        std::fprintf(stderr, "openmotion calibrate: --field must be > 0 and cannot be combined with --unit\n");
        return 2;
    }
    if (!(min_rest > 0)) {
        std::fprintf(stderr, "openmotion calibrate: --min-rest must be > 0\n");
        return 2;
    }
    om::Log log;
    std::string err;
    if (!om::read_log(in, log, err)) {
        std::fprintf(stderr, "openmotion calibrate: %s\n", err.c_str());
        return 1;
    }
    om::calib::SegOptions so;
    so.min_rest_s = min_rest;
    om_calib_sensor cal;
    om::Json entry;
    std::vector<std::string> report;
    bool ok = sensor == "acc"    ? om::calib::calibrate_acc(log, so, cal, entry, report, err)
              : sensor == "gyro" ? om::calib::calibrate_gyro(log, so, turn, cal, entry, report, err)
                                 : om::calib::calibrate_mag(log, unit ? 1.0 : field, cal, entry, report, err);
    if (!quiet)
        for (const auto &l : report) std::fprintf(stderr, "%s\n", l.c_str());
    if (!ok) {
        std::fprintf(stderr, "openmotion calibrate %s: %s: %s\n", sensor.c_str(), in.c_str(), err.c_str());
        return 1;
    }
    if (!om::update_cal_json(out, sensor, entry, err)) {
        std::fprintf(stderr, "openmotion calibrate: %s\n", err.c_str());
        return 1;
    }
    if (!quiet) std::fprintf(stderr, "calibrate %s: written to %s\n", sensor.c_str(), out.c_str());
    return 0;
}

}  // namespace

OM_REGISTER_COMMAND("calibrate", "calibrate acc|gyro|mag from a bench log into CAL.json", cmd_calibrate);
