// cli.cpp - command registry and argument helpers.
#include "cli/cli.hpp"
#include "common/log.hpp"

#include <cerrno>
#include <cmath>
#include <cstdlib>
#include <cstring>

namespace om {

static std::vector<CommandInfo> &cmds()
{
    static std::vector<CommandInfo> c;
    return c;
}
int register_command(const CommandInfo &c)
{
    cmds().push_back(c);
    return 0;
}
const std::vector<CommandInfo> &all_commands() { return cmds(); }

bool Args::next()
{
    if (++i_ >= argc_) return false;
    cur_ = argv_[i_];
    return true;
}

bool Args::value(std::string &out)
{
    if (i_ + 1 >= argc_) {
        std::fprintf(stderr, "openmotion %s: option %s needs a value\n", cmd_, cur_.c_str());
        return false;
    }
    out = argv_[++i_];
    return true;
}

bool Args::value_double(double &out)
{
    std::string s;
    if (!value(s)) return false;
    char *end = nullptr;
    out = std::strtod(s.c_str(), &end);
    if (end == s.c_str() || *end != '\0' || !std::isfinite(out)) {
        std::fprintf(stderr, "openmotion %s: option %s: not a number: '%s'\n", cmd_, cur_.c_str(), s.c_str());
        return false;
    }
    return true;
}

bool Args::value_long(long &out)
{
    std::string s;
    if (!value(s)) return false;
    char *end = nullptr;
    errno = 0;
    out = std::strtol(s.c_str(), &end, 10);
    if (end == s.c_str() || *end != '\0' || errno) {
        std::fprintf(stderr, "openmotion %s: option %s: not an integer: '%s'\n", cmd_, cur_.c_str(), s.c_str());
        return false;
    }
    return true;
}

int Args::fail_unknown() const
{
    std::fprintf(stderr, "openmotion %s: unknown option '%s' (see openmotion %s --help)\n", cmd_, cur_.c_str(), cmd_);
    return 2;
}

const char *const FILTER_CLI_HELP =
    "  --filter F          estimator (default cgo); see `openmotion filters`\n"
    "  --frame ned|enu     earth frame of the output attitude (default ned)\n"
    "  --no-mag            6D: ignore the magnetometer (also automatic without mx,my,mz)\n"
    "  --format quat|matrix|euler   output columns: t,qw,qx,qy,qz | t,r11..r33 |\n"
    "                      t,roll_deg,pitch_deg,yaw_deg (ZYX)   (default quat)\n"
    "  --param NAME=VALUE  set a filter parameter (repeatable); `openmotion filters` lists them\n"
    "                      (a unit suffix may be given or left off: max_dt = max_dt_s)\n"
    "  --q0 W,X,Y,Z        initial attitude (in --frame) instead of the first acc/mag sample\n"
    "  --mag-lag auto|off|S  magnetometer latency behind the gyro, compensated in each reading\n"
    "                      before the filter: estimated on line from the two streams (auto,\n"
    "                      the default), not compensated (off), or fixed at S seconds\n"
    "  --mag-cal online|off  on-board magnetometer calibration (om_magonline) in front of\n"
    "                      the filter: hard iron, then soft iron as the orientations cover the\n"
    "                      sphere, learned from normal motion; the magnetometer is withheld\n"
    "                      (6D) until a first calibration is committed (default off: the\n"
    "                      readings as logged, or as corrected by --cal)\n";

int FilterCli::parse(Args &a)
{
    std::string v;
    if (a.is("--filter")) {
        if (!a.value(filter)) return -1;
        return 1;
    }
    if (a.is("--frame")) {
        if (!a.value(v)) return -1;
        if (v == "ned") opts.frame = OM_FRAME_NED;
        else if (v == "enu") opts.frame = OM_FRAME_ENU;
        else {
            std::fprintf(stderr, "openmotion %s: --frame must be ned or enu, not '%s'\n", a.cmd(), v.c_str());
            return -1;
        }
        return 1;
    }
    if (a.is("--no-mag")) {
        opts.use_mag = false;
        return 1;
    }
    if (a.is("--format")) {
        if (!a.value(format)) return -1;
        OutFormat f;
        if (!parse_format(format, f)) {
            std::fprintf(stderr, "openmotion %s: --format must be quat, matrix or euler, not '%s'\n", a.cmd(),
                         format.c_str());
            return -1;
        }
        return 1;
    }
    if (a.is("--param")) {
        if (!a.value(v)) return -1;
        size_t eq = v.find('=');
        if (eq == std::string::npos || eq == 0) {
            std::fprintf(stderr, "openmotion %s: --param wants NAME=VALUE, got '%s'\n", a.cmd(), v.c_str());
            return -1;
        }
        opts.params.emplace_back(v.substr(0, eq), v.substr(eq + 1));
        return 1;
    }
    if (a.is("--mag-lag")) {
        if (!a.value(mag_lag)) return -1;
        bool stage;
        om_maglag_config c;
        std::string err;
        if (!parse_mag_lag(mag_lag, stage, c, err)) {
            std::fprintf(stderr, "openmotion %s: --mag-lag: %s\n", a.cmd(), err.c_str());
            return -1;
        }
        return 1;
    }
    if (a.is("--mag-cal")) {
        if (!a.value(v)) return -1;
        if (v == "online") mag_online = true;
        else if (v == "off") mag_online = false;
        else {
            std::fprintf(stderr, "openmotion %s: --mag-cal must be online or off, not '%s'\n", a.cmd(), v.c_str());
            return -1;
        }
        return 1;
    }
    if (a.is("--q0")) {
        if (!a.value(v)) return -1;
        double q[4];
        if (std::sscanf(v.c_str(), "%lf,%lf,%lf,%lf", &q[0], &q[1], &q[2], &q[3]) != 4) {
            std::fprintf(stderr, "openmotion %s: --q0 wants W,X,Y,Z, got '%s'\n", a.cmd(), v.c_str());
            return -1;
        }
        om_quat qq = om_q(static_cast<om_real>(q[0]), static_cast<om_real>(q[1]), static_cast<om_real>(q[2]),
                          static_cast<om_real>(q[3]));
        if (!om_quat_isfinite(qq) || !(om_quat_norm(qq) > OM_R(0.5))) {
            std::fprintf(stderr, "openmotion %s: --q0 must be a (near-)unit quaternion\n", a.cmd());
            return -1;
        }
        opts.q0 = om_quat_normalize(qq);
        opts.has_q0 = true;
        return 1;
    }
    return 0;
}

std::unique_ptr<Filter> FilterCli::make(std::string &err) const
{
    return make_pipeline(filter, opts, mag_lag, mag_online, err);
}

FILE *open_out(const std::string &path, std::string &err)
{
    if (path == "-") return stdout;
    FILE *f = std::fopen(path.c_str(), "w");
    if (!f) err = path + ": cannot write: " + std::strerror(errno);
    return f;
}

}  // namespace om
