// cmd_stream.cpp - `openmotion stream`: live (or replayed) IMU input through a filter, one
// attitude row per sample in the `fuse` output format, flushed as it goes.
#include <chrono>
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
    long count = -1;
    double duration = -1;
    while (a.next()) {
        int r = fc.parse(a);
        if (r < 0) return 2;
        if (r > 0) continue;
        r = om::port::parse_source_opt(a, so);
        if (r < 0) return 2;
        if (r > 0) continue;
        if (a.is("--help") || a.is("-h")) {
            std::printf(HELP, om::port::SOURCE_HELP, om::FILTER_CLI_HELP);
            return 0;
        } else if (a.is("--out")) {
            if (!a.value(out)) return 2;
        } else if (a.is("--cal")) {
            if (!a.value(cal)) return 2;
        } else if (a.is("--count")) {
            if (!a.value_long(count)) return 2;
            if (count < 1) {
                std::fprintf(stderr, "openmotion stream: --count must be >= 1\n");
                return 2;
            }
        } else if (a.is("--duration")) {
            if (!a.value_double(duration)) return 2;
            if (!(duration > 0)) {
                std::fprintf(stderr, "openmotion stream: --duration must be > 0\n");
                return 2;
            }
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
    om::port::Clock clk;
    long n = 0, rejected = 0;
    int rc = 0;
    const char *why = "end of input";
    auto wall0 = std::chrono::steady_clock::now();
    for (;;) {
        if (count > 0 && n >= count) {
            why = "--count reached";
            break;
        }
        if (duration > 0 && src->live() &&
            std::chrono::duration<double>(std::chrono::steady_clock::now() - wall0).count() > duration) {
            why = "--duration reached";
            break;
        }
        om_port_sample ps;
        std::string msg;
        om::port::Next r = src->next(ps, msg);
        if (r == om::port::Next::End) break;
        if (r == om::port::Next::Stopped) {
            why = "interrupted";
            break;
        }
        if (r == om::port::Next::Error) {
            std::fprintf(stderr, "openmotion stream: %s\n", msg.c_str());
            why = "input error";
            rc = 1;
            break;
        }
        double t = clk.seconds(ps.t_us);
        if (duration > 0 && t > duration) {
            why = "--duration reached";
            break;
        }
        om_imu_sample s;
        if (om_port_to_imu(&ps, &s) != OM_OK) continue;
#if OM_STREAM_HAVE_CAL
        if (use_cal && om_calib_apply(&calib, &s) != OM_OK) continue;
#endif
        if (f->update(s) != OM_OK) rejected++;
        om::write_row(o, fmt, t, f->quat());
        if (std::fflush(o) != 0 || std::ferror(o)) {
            std::fprintf(stderr, "openmotion stream: %s: write failed\n", out.c_str());
            rc = 1;
            why = "output error";
            break;
        }
        n++;
    }
    if (o != stdout) std::fclose(o);
    std::fprintf(stderr, "stream: %ld samples (%s), %ld with a rejected reading; %s", n, why, rejected,
                 src->stats().c_str());
    std::string fs = f->stats();
    if (!fs.empty()) std::fprintf(stderr, "; filter: %s", fs.c_str());
    std::fputc('\n', stderr);
    return rc;
}

}  // namespace

OM_REGISTER_COMMAND("stream", "live serial/CAN/USB IMU input through a filter: attitude per sample", cmd_stream);
