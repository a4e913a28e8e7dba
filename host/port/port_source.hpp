// port_source.hpp - host glue shared by `openmotion stream` and `openmotion record`: the source
// options (serial / SocketCAN / candump / gs_usb / file), opening a source, and pulling decoded
// samples from it with the port layer's decoders.
#pragma once
#include <csignal>
#include <functional>
#include <memory>
#include <string>

#include "cli/cli.hpp"
extern "C" {
#include "om_port.h"
}

namespace om {
namespace port {

struct SourceOptions {
    std::string serial, can, candump, usb, in;  // exactly one is set
    long baud = 0;
    std::string protocol;  // om | csv | witmotion (byte sources)
    std::string can_map;   // mapping file (CAN sources); default mapping otherwise
    long can_base = 0x100;
    long can_bitrate = 500000;
    double can_scale[3] = {0, 0, 0};  // 0 = default (gyro 2000 deg/s, acc 16 g full scale, mag 0.1 uT)
    double mag_scale = 1.0;           // WitMotion 0x54 counts -> uT
    double om_scale[3] = {0, 0, 0};   // OpenMotion int16 frames before a scale frame
    bool reconnect = false;
    int sources() const;
    bool is_can() const { return !can.empty() || !candump.empty() || !usb.empty(); }
};

// Consumes one source option; returns 1 consumed, 0 not ours, -1 error (message printed).
int parse_source_opt(Args &a, SourceOptions &o);
extern const char *const SOURCE_HELP;
// Checks the combination (one source, protocol for byte sources, baud for serial).
bool check_source(const SourceOptions &o, const char *cmd, std::string &err);

// Result of SampleSource::next()
enum class Next { Sample, End, Error, Stopped };

class SampleSource {
public:
    virtual ~SampleSource() = default;
    // Blocks until a sample, the end of the input, an error, or stop_requested().
    virtual Next next(om_port_sample &s, std::string &msg) = 0;
    // One line of decoder counters for the summary.
    virtual std::string stats() const = 0;
    virtual bool live() const = 0;
};

std::unique_ptr<SampleSource> open_source(const SourceOptions &o, std::string &err);

// SIGINT/SIGTERM handling: the handler only sets a flag; blocking reads wake up (no SA_RESTART).
void install_stop_handler();
bool stop_requested();

std::string format_stats(const om_port_stats &st);

// --count N / --duration S of `stream` and `record`: when pump() stops (-1 = no limit)
struct Limits {
    long count = -1;
    double duration = -1;
};
// Consumes --count / --duration; returns 1 consumed, 0 not ours, -1 error (message printed).
int parse_limit_opt(Args &a, Limits &l);

// How pump() ended: samples passed on, the reason (for the summary line) and the exit code.
struct PumpEnd {
    long n = 0;
    const char *why = "end of input";
    int rc = 0;
};
// Pulls samples from src until its end, the limits (the duration counts sample time, and wall
// time for live sources), an interrupt or an input error (printed as "openmotion CMD: ...").
// Every sample the port layer converts goes to on_sample(t, s), t = seconds since the first
// sample; it returns 1 (passed on, counted), 0 (dropped) or -1 (output error, printed by it).
PumpEnd pump(SampleSource &src, const Limits &l, const char *cmd,
             const std::function<int(double, const om_imu_sample &)> &on_sample);

// Unwraps 32-bit microsecond timestamps into seconds since the first sample.
class Clock {
public:
    double seconds(uint32_t t_us)
    {
        if (!have_) {
            have_ = true;
            last_ = t_us;
            return 0.0;
        }
        acc_ += static_cast<int32_t>(t_us - last_);
        last_ = t_us;
        return static_cast<double>(acc_) * 1e-6;
    }

private:
    bool have_ = false;
    uint32_t last_ = 0;
    long long acc_ = 0;
};

}  // namespace port
}  // namespace om
