// cli.hpp - `openmotion` command registry and argument helpers. Each command lives in
// host/cli/cmd_<name>.cpp and registers itself with OM_REGISTER_COMMAND.
#pragma once
#include <cstdio>
#include <string>
#include <vector>
extern "C" {
#include "openmotion/om.h"
}
#include "filters/filter.hpp"

namespace om {

using CommandFn = int (*)(int argc, char **argv);  // argv[0] is the command name

struct CommandInfo {
    const char *name;
    const char *summary;  // one line for `openmotion --help`
    CommandFn run;
};
int register_command(const CommandInfo &c);
const std::vector<CommandInfo> &all_commands();

// Simple option scanner: --name VALUE and --flag; "--" ends options.
class Args {
public:
    Args(int argc, char **argv, const char *cmd) : argc_(argc), argv_(argv), cmd_(cmd) {}
    bool next();                       // advance; false at end
    const std::string &opt() const { return cur_; }
    bool is(const char *name) const { return cur_ == name; }
    bool value(std::string &out);      // consume the option's value; prints an error if missing
    bool value_double(double &out);    // ... as a finite number
    bool value_long(long &out);
    int fail_unknown() const;          // prints "unknown option" and returns 2
    const char *cmd() const { return cmd_; }
private:
    int argc_;
    char **argv_;
    const char *cmd_;
    int i_ = 0;
    std::string cur_;
};

// Common options shared by fuse/stream: filter choice and its options.
struct FilterCli {
    std::string filter = "cgo";
    FilterOptions opts;
    std::string format = "quat";
    // --mag-lag auto|off|SECONDS: magnetometer-latency stage before the filter (om_maglag):
    // estimated on line (auto, the default), none, or a fixed latency
    std::string mag_lag = "auto";
    // --mag-cal online|off: the on-board magnetometer calibration (om_magonline) first (default off)
    bool mag_online = false;
    // Consumes --filter --frame --no-mag --param --format (and --q0 w,x,y,z); returns 1 if
    // consumed, 0 if not ours, -1 on error (message printed).
    int parse(Args &a);
    std::unique_ptr<Filter> make(std::string &err) const;
};
extern const char *const FILTER_CLI_HELP;

// fopen for output, "-" = stdout
FILE *open_out(const std::string &path, std::string &err);

}  // namespace om

#define OM_REGISTER_COMMAND(name, summary, fn) \
    [[maybe_unused]] static const int om_cmd_reg_##fn = ::om::register_command(::om::CommandInfo{name, summary, fn})
