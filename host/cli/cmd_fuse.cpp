// cmd_fuse.cpp - `openmotion fuse`: run a filter over a log file.
#include <algorithm>
#include <cstring>

#include "cli/cli.hpp"
#include "common/calfile.hpp"
#include "common/log.hpp"

namespace {

const char *HELP =
    "usage: openmotion fuse --filter F --in LOG.csv --out OUT.csv [options]\n\n"
    "Runs an attitude filter over an IMU log and writes one attitude row per input row.\n"
    "LOG.csv columns (by header name, extra columns ignored): t,gx,gy,gz,ax,ay,az[,mx,my,mz]\n"
    "in s, rad/s, m/s^2, uT. An empty field or `nan` in a sensor column means that sensor has\n"
    "no new reading in that row (multi-rate logs): the filter skips that sensor's update.\n"
    "Without mx,my,mz the filter runs 6D. A sample the filter refuses (time step 0 or above its\n"
    "max_dt, bad gyro reading) repeats the last estimate; their count is warned about on stderr.\n\n"
    "options:\n"
    "  --in FILE|-         input log (- = stdin)\n"
    "  --out FILE|-        output (- = stdout, the default)\n"
    "%s"
    "  --cal CAL.json      apply the calibration (corrected = K (raw - b) per sensor, the\n"
    "                      format written by `openmotion calibrate`) before the filter\n"
    "  --verbose           print the filter's counters on stderr at the end\n";

int cmd_fuse(int argc, char **argv)
{
    om::Args a(argc, argv, "fuse");
    om::FilterCli fc;
    std::string in, out = "-";
    bool verbose = false;
    std::string cal_path;
    while (a.next()) {
        int r = fc.parse(a);
        if (r < 0) return 2;
        if (r > 0) continue;
        if (a.is("--help") || a.is("-h")) {
            std::printf(HELP, om::FILTER_CLI_HELP);
            return 0;
        } else if (a.is("--in")) {
            if (!a.value(in)) return 2;
        } else if (a.is("--out")) {
            if (!a.value(out)) return 2;
        } else if (a.is("--cal")) {
            if (!a.value(cal_path)) return 2;
        } else if (a.is("--verbose")) {
            verbose = true;
        } else {
            return a.fail_unknown();
        }
    }
    if (in.empty()) {
        std::fprintf(stderr, "openmotion fuse: --in is required (see --help)\n");
        return 2;
    }
    om::Log log;
    std::string err;
    if (!om::read_log(in, log, err)) {
        std::fprintf(stderr, "openmotion fuse: %s\n", err.c_str());
        return 1;
    }
    if (!cal_path.empty()) {
        om_calib cal;
        if (!om::load_cal_json(cal_path, cal, err)) {
            std::fprintf(stderr, "openmotion fuse: %s\n", err.c_str());
            return 1;
        }
        for (auto &s : log.samples)
            if (om_calib_apply(&cal, &s) != OM_OK) break;  // fails only on NULL
    }
    if (!log.has_mag_cols) fc.opts.use_mag = false;
    auto f = fc.make(err);
    if (!f) {
        std::fprintf(stderr, "openmotion fuse: %s\n", err.c_str());
        return 2;
    }
    om::OutFormat fmt;
    om::parse_format(fc.format, fmt);
    FILE *o = om::open_out(out, err);
    if (!o) {
        std::fprintf(stderr, "openmotion fuse: %s\n", err.c_str());
        return 1;
    }
    om::write_header(o, fmt);
    long rej = 0, refused = 0;
    for (size_t i = 0; i < log.size(); i++) {
        om_status st = f->update(log.samples[i]);
        if (st != OM_OK) rej++;
        if (st == OM_E_INPUT) refused++;
        om::write_row(o, fmt, log.t[i], f->quat());
    }
    bool ok = std::fflush(o) == 0 && !std::ferror(o);
    if (o != stdout) ok = (std::fclose(o) == 0) && ok;
    if (!ok) {
        std::fprintf(stderr, "openmotion fuse: %s: write failed\n", out.c_str());
        return 1;
    }
    if (refused) {
        /* not an error (the rows are written, each refused one with the last estimate), but
         * a log whose rate is below 1 / max_dt would otherwise come out silently frozen */
        double max_step = 0;
        for (size_t i = 1; i < log.size(); i++) max_step = std::max(max_step, log.t[i] - log.t[i - 1]);
        std::fprintf(stderr,
                     "openmotion fuse: warning: %s: the filter refused %ld of %zu samples (a time step of 0 or "
                     "above its max_dt, or a bad gyro reading; the log's largest step is %.3f s); --verbose "
                     "prints its counters\n",
                     in.c_str(), refused, log.size(), max_step);
    }
    if (verbose)
        std::fprintf(stderr, "fuse: %zu samples, %ld with a rejected reading; %s\n", log.size(), rej,
                     f->stats().c_str());
    return 0;
}

}  // namespace

OM_REGISTER_COMMAND("fuse", "run a filter over a log: attitude per row", cmd_fuse);
