// cmd_stream.cpp - `openmotion stream`: live (or replayed) IMU input through a filter, one
// attitude row per sample in the `fuse` output format, flushed as it goes.
#include <cstring>

#include "cli/cli.hpp"
#include "common/log.hpp"
#include "port/port_source.hpp"

#if defined(__has_include)
#if __has_include("common/calfile.hpp")
#include "common/calfile.hpp"
#define OM_STREAM_HAVE_CAL 1
#endif
#endif
#ifndef OM_STREAM_HAVE_CAL
#define OM_STREAM_HAVE_CAL 0
#endif

namespace {

const char *HELP =
    "usage: openmotion stream SOURCE [--protocol om|csv|witmotion] --filter F [options]\n\n"
    "Reads IMU samples from a serial port, CAN bus, candump log, USB-CAN adapter or file, runs\n"
    "a filter and writes one attitude row per sample (the `fuse` output columns), flushed per\n"
    "row. The t column is seconds since the first sample. Ctrl-C ends cleanly and prints the\n"
    "decoder and filter counters on stderr.\n\n"
    "%s"
    "\nfilter and output:\n"
    "%s"
    "  --cal CAL.json      apply a calibration (corrected = K (raw - b)) before the filter\n"
    "  --count N           stop after N samples\n"
    "  --duration S        stop after S seconds of samples (and of wall time for live sources)\n"
    "  --out FILE|-        output (default -, stdout)\n";

int cmd_stream(int argc, char **argv)
{
    om::Args a(argc, argv, "stream");
    om::FilterCli fc;
    om::port::SourceOptions so;
    std::string out = "-", cal;
    om::port::Limits lim;
    while (a.next()) {
        int r = fc.parse(a);
        if (r == 0) r = om::port::parse_source_opt(a, so);
        if (r == 0) r = om::port::parse_limit_opt(a, lim);
        if (r < 0) return 2;
        if (r > 0) continue;
        if (a.is("--help") || a.is("-h")) {
            std::printf(HELP, om::port::SOURCE_HELP, om::FILTER_CLI_HELP);
            return 0;
        } else if (a.is("--out")) {
            if (!a.value(out)) return 2;
        } else if (a.is("--cal")) {
            if (!a.value(cal)) return 2;
        } else {
            return a.fail_unknown();
        }
    }
    std::string err;
    if (!om::port::check_source(so, "stream", err)) {
        std::fprintf(stderr, "openmotion stream: %s (see --help)\n", err.c_str());
        return 2;
    }
#if OM_STREAM_HAVE_CAL
    om_calib calib;
    bool use_cal = false;
    if (!cal.empty()) {
        if (!om::load_cal_json(cal, calib, err)) {
            std::fprintf(stderr, "openmotion stream: %s\n", err.c_str());
            return 1;
        }
        use_cal = true;
    }
#else
    if (!cal.empty()) {
        std::fprintf(stderr, "openmotion stream: --cal is not available in this build (no calibration file reader)\n");
        return 2;
    }
#endif
    auto f = fc.make(err);
    if (!f) {
        std::fprintf(stderr, "openmotion stream: %s\n", err.c_str());
        return 2;
    }
    om::OutFormat fmt;
    om::parse_format(fc.format, fmt);
    om::port::install_stop_handler();
    auto src = om::port::open_source(so, err);
    if (!src) {
        std::fprintf(stderr, "openmotion stream: %s\n", err.c_str());
        return 1;
    }
    FILE *o = om::open_out(out, err);
    if (!o) {
        std::fprintf(stderr, "openmotion stream: %s\n", err.c_str());
        return 1;
    }
    om::write_header(o, fmt);
    std::fflush(o);
    long rejected = 0;
    om::port::PumpEnd e = om::port::pump(*src, lim, "stream", [&](double t, const om_imu_sample &raw) {
        om_imu_sample s = raw;
#if OM_STREAM_HAVE_CAL
        if (use_cal && om_calib_apply(&calib, &s) != OM_OK) return 0;
#endif
        if (f->update(s) != OM_OK) rejected++;
        om::write_row(o, fmt, t, f->quat());
        if (std::fflush(o) != 0 || std::ferror(o)) {
            std::fprintf(stderr, "openmotion stream: %s: write failed\n", out.c_str());
            return -1;
        }
        return 1;
    });
    if (o != stdout) std::fclose(o);
    std::fprintf(stderr, "stream: %ld samples (%s), %ld with a rejected reading; %s", e.n, e.why, rejected,
                 src->stats().c_str());
    std::string fs = f->stats();
    if (!fs.empty()) std::fprintf(stderr, "; filter: %s", fs.c_str());
    std::fputc('\n', stderr);
    return e.rc;
}

}  // namespace

OM_REGISTER_COMMAND("stream", "live serial/CAN/USB IMU input through a filter: attitude per sample", cmd_stream);
