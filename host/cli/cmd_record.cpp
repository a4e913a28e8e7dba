// cmd_record.cpp - `openmotion record`: live (or replayed) IMU input to the project's log format.
#include <cstring>

#include "cli/cli.hpp"
#include "common/log.hpp"
#include "port/port_source.hpp"

namespace {

const char *HELP =
    "usage: openmotion record SOURCE [--protocol om|csv|witmotion] --out LOG.csv [options]\n\n"
    "Writes decoded samples in the project's log format (t,gx,gy,gz,ax,ay,az,mx,my,mz; s, rad/s,\n"
    "m/s^2, uT; t = seconds since the first sample; an empty field = no new reading of that\n"
    "sensor), e.g. for `openmotion calibrate` or `openmotion fuse`. Values are written with\n"
    "enough digits to read back bit-exactly. Ctrl-C ends cleanly with the counters on stderr.\n\n"
    "%s"
    "  --out FILE|-        the log (required; - = stdout)\n"
    "  --count N           stop after N samples\n"
    "  --duration S        stop after S seconds of samples (and of wall time for live sources)\n";

void put3(FILE *o, bool has, const om_vec3 &v)
{
#if OM_REAL_IS_DOUBLE
    const char *f = ",%.17g,%.17g,%.17g";
#else
    const char *f = ",%.9g,%.9g,%.9g";
#endif
    if (!has) {
        std::fputs(",,,", o);
        return;
    }
    std::fprintf(o, f, static_cast<double>(v.x), static_cast<double>(v.y), static_cast<double>(v.z));
}

int cmd_record(int argc, char **argv)
{
    om::Args a(argc, argv, "record");
    om::port::SourceOptions so;
    std::string out;
    om::port::Limits lim;
    while (a.next()) {
        int r = om::port::parse_source_opt(a, so);
        if (r == 0) r = om::port::parse_limit_opt(a, lim);
        if (r < 0) return 2;
        if (r > 0) continue;
        if (a.is("--help") || a.is("-h")) {
            std::printf(HELP, om::port::SOURCE_HELP);
            return 0;
        } else if (a.is("--out")) {
            if (!a.value(out)) return 2;
        } else {
            return a.fail_unknown();
        }
    }
    std::string err;
    if (out.empty()) {
        std::fprintf(stderr, "openmotion record: --out LOG.csv is required (see --help)\n");
        return 2;
    }
    if (!om::port::check_source(so, "record", err)) {
        std::fprintf(stderr, "openmotion record: %s (see --help)\n", err.c_str());
        return 2;
    }
    om::port::install_stop_handler();
    auto src = om::port::open_source(so, err);
    if (!src) {
        std::fprintf(stderr, "openmotion record: %s\n", err.c_str());
        return 1;
    }
    FILE *o = om::open_out(out, err);
    if (!o) {
        std::fprintf(stderr, "openmotion record: %s\n", err.c_str());
        return 1;
    }
    std::fputs("t,gx,gy,gz,ax,ay,az,mx,my,mz\n", o);
    om::port::PumpEnd e = om::port::pump(*src, lim, "record", [&](double t, const om_imu_sample &s) {
        std::fprintf(o, "%.6f", t);
        put3(o, (s.has & OM_HAS_GYRO) != 0, s.gyro_rad_s);
        put3(o, (s.has & OM_HAS_ACC) != 0, s.acc_m_s2);
        put3(o, (s.has & OM_HAS_MAG) != 0, s.mag_ut);
        std::fputc('\n', o);
        if (std::fflush(o) != 0 || std::ferror(o)) {
            std::fprintf(stderr, "openmotion record: %s: write failed\n", out.c_str());
            return -1;
        }
        return 1;
    });
    int rc = e.rc;
    if (o != stdout && std::fclose(o) != 0 && rc == 0) {
        std::fprintf(stderr, "openmotion record: %s: write failed\n", out.c_str());
        rc = 1;
    }
    std::fprintf(stderr, "record: %ld samples (%s); %s\n", e.n, e.why, src->stats().c_str());
    return rc;
}

}  // namespace

OM_REGISTER_COMMAND("record", "live serial/CAN/USB IMU input to a log file (the project's CSV format)", cmd_record);
