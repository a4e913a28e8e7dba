// port_source.cpp - sources and decoders behind `openmotion stream` / `openmotion record`.
#include "port/port_source.hpp"

#include <cerrno>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <fcntl.h>
#include <signal.h>
#include <time.h>
#include <unistd.h>

extern "C" {
#include "host/om_hostio.h"
#include "om_can.h"
#include "om_candump.h"
#include "om_csvdec.h"
#include "om_omb.h"
#include "om_wit.h"
}

namespace om {
namespace port {

namespace {
volatile sig_atomic_t g_stop = 0;
void on_signal(int) { g_stop = 1; }

void sleep_ms(int ms)
{
    struct timespec ts;
    ts.tv_sec = ms / 1000;
    ts.tv_nsec = static_cast<long>(ms % 1000) * 1000000L;
    nanosleep(&ts, nullptr);
}
}  // namespace

void install_stop_handler()
{
    struct sigaction sa;
    std::memset(&sa, 0, sizeof sa);
    sa.sa_handler = on_signal;
    sigemptyset(&sa.sa_mask);
    sa.sa_flags = 0;  // no SA_RESTART: poll()/read() return EINTR
    sigaction(SIGINT, &sa, nullptr);
    sigaction(SIGTERM, &sa, nullptr);
    std::signal(SIGPIPE, SIG_IGN);
}

bool stop_requested() { return g_stop != 0; }

std::string format_stats(const om_port_stats &st)
{
    char b[320];
    std::snprintf(b, sizeof b,
                  "frames %u, samples %u, checksum errors %u, bytes skipped %u, bad length %u, unknown %u, "
                  "bad payload %u, dropped %u, sequence gaps %u",
                  st.frames, st.samples, st.crc_errors, st.bytes_skipped, st.bad_length, st.unknown, st.bad_payload,
                  st.dropped, st.seq_gaps);
    return b;
}

const char *const SOURCE_HELP =
    "sources (exactly one):\n"
    "  --serial DEV --baud N   serial port, raw 8N1 (any standard rate 50..4000000)\n"
    "  --in FILE|-             bytes from a file or stdin (- ); same protocols as --serial\n"
    "  --can IFACE             SocketCAN interface (Linux, AF_CAN raw socket)\n"
    "  --candump FILE          replay a can-utils candump log: (1700000000.123456) can0 123#0011...\n"
    "  --usb VID:PID           gs_usb USB-to-CAN adapter via libusb (candleLight/CANable: 1d50:606f)\n"
    "  --protocol om|csv|witmotion   byte protocol of --serial/--in (see docs/protocol.md)\n"
    "  --reconnect             serial: reopen the port after an unplug instead of ending\n"
    "  --mag-scale UT          witmotion: uT per magnetometer count (default 1)\n"
    "  --om-scale G,A,M        om: SI units per count of int16 frames until a scale frame arrives\n"
    "  --can-map FILE          CAN signal mapping file (default: base ID +0/+1/+2 = gyro/acc/mag,\n"
    "                          three int16 LE + u8 sequence counter)\n"
    "  --can-base ID           default mapping's base ID (default 0x100)\n"
    "  --can-scale G,A,M       default mapping's scales, rad/s, m/s^2, uT per count\n"
    "                          (default 2000 deg/s/32768, 16 g/32768, 0.1)\n"
    "  --can-bitrate N         --usb: CAN bit rate (default 500000)\n";

int SourceOptions::sources() const
{
    return !serial.empty() + !can.empty() + !candump.empty() + !usb.empty() + !in.empty();
}

static bool parse3(const std::string &v, double out[3])
{
    char tail;
    return std::sscanf(v.c_str(), "%lf,%lf,%lf%c", &out[0], &out[1], &out[2], &tail) == 3 &&
           std::isfinite(out[0]) && std::isfinite(out[1]) && std::isfinite(out[2]) && out[0] != 0 && out[1] != 0 &&
           out[2] != 0;
}

int parse_source_opt(Args &a, SourceOptions &o)
{
    std::string v;
    if (a.is("--serial")) return a.value(o.serial) ? 1 : -1;
    if (a.is("--can")) return a.value(o.can) ? 1 : -1;
    if (a.is("--candump")) return a.value(o.candump) ? 1 : -1;
    if (a.is("--usb")) return a.value(o.usb) ? 1 : -1;
    if (a.is("--in")) return a.value(o.in) ? 1 : -1;
    if (a.is("--protocol")) return a.value(o.protocol) ? 1 : -1;
    if (a.is("--can-map")) return a.value(o.can_map) ? 1 : -1;
    if (a.is("--reconnect")) {
        o.reconnect = true;
        return 1;
    }
    if (a.is("--baud")) {
        if (!a.value_long(o.baud)) return -1;
        if (!om_serial_baud_ok(o.baud)) {
            std::fprintf(stderr, "openmotion %s: --baud %ld is not a standard rate this system supports\n", a.cmd(),
                         o.baud);
            return -1;
        }
        return 1;
    }
    if (a.is("--can-base")) {
        if (!a.value(v)) return -1;
        char *end = nullptr;
        long x = std::strtol(v.c_str(), &end, 0);
        if (end == v.c_str() || *end || x < 0 || x > 0x1FFFFFFD) {
            std::fprintf(stderr, "openmotion %s: --can-base wants a CAN ID (e.g. 0x100), got '%s'\n", a.cmd(), v.c_str());
            return -1;
        }
        o.can_base = x;
        return 1;
    }
    if (a.is("--can-bitrate")) {
        if (!a.value_long(o.can_bitrate)) return -1;
        if (o.can_bitrate < 10000 || o.can_bitrate > 1000000) {
            std::fprintf(stderr, "openmotion %s: --can-bitrate must be 10000..1000000\n", a.cmd());
            return -1;
        }
        return 1;
    }
    if (a.is("--can-scale") || a.is("--om-scale")) {
        bool can = a.is("--can-scale");
        if (!a.value(v)) return -1;
        if (!parse3(v, can ? o.can_scale : o.om_scale)) {
            std::fprintf(stderr, "openmotion %s: %s wants three non-zero numbers G,A,M, got '%s'\n", a.cmd(),
                         can ? "--can-scale" : "--om-scale", v.c_str());
            return -1;
        }
        return 1;
    }
    if (a.is("--mag-scale")) {
        if (!a.value_double(o.mag_scale)) return -1;
        if (!(o.mag_scale > 0)) {
            std::fprintf(stderr, "openmotion %s: --mag-scale must be > 0\n", a.cmd());
            return -1;
        }
        return 1;
    }
    return 0;
}

bool check_source(const SourceOptions &o, const char *cmd, std::string &err)
{
    (void)cmd;
    int n = o.sources();
    if (n == 0) {
        err = "no source: give one of --serial DEV --baud N, --in FILE|-, --can IFACE, --candump FILE, --usb VID:PID";
        return false;
    }
    if (n > 1) {
        err = "give exactly one source (--serial, --in, --can, --candump or --usb)";
        return false;
    }
    if (!o.serial.empty() && o.baud == 0) {
        err = "--serial needs --baud N";
        return false;
    }
    if (!o.is_can()) {
        if (o.protocol.empty()) {
            err = "--protocol om|csv|witmotion is required for --serial/--in";
            return false;
        }
        if (o.protocol != "om" && o.protocol != "csv" && o.protocol != "witmotion") {
            err = "--protocol must be om, csv or witmotion, not '" + o.protocol + "'";
            return false;
        }
        if (!o.can_map.empty()) {
            err = "--can-map applies to CAN sources only";
            return false;
        }
    } else if (!o.protocol.empty()) {
        err = "--protocol applies to --serial/--in only (CAN sources use --can-map)";
        return false;
    }
    if (o.reconnect && o.serial.empty()) {
        err = "--reconnect applies to --serial only";
        return false;
    }
    return true;
}

namespace {

// ---- byte decoders ---------------------------------------------------------
class ByteDecoder {
public:
    virtual ~ByteDecoder() = default;
    virtual size_t push(const uint8_t *p, size_t n, uint32_t now_us) = 0;
    virtual bool pop(om_port_sample &s) = 0;
    virtual bool finish(om_port_sample &s) = 0;  // end of input
    virtual void reset() = 0;                    // after a reconnect: drop partial frames
    virtual const om_port_stats &st() const = 0;
    virtual const char *name() const = 0;
};

class OmbDecoder : public ByteDecoder {
public:
    explicit OmbDecoder(const om_omb_config &c) { ok = om_omb_init(&d_, &c) == OM_OK; }
    size_t push(const uint8_t *p, size_t n, uint32_t) override { return om_omb_push(&d_, p, n); }
    bool pop(om_port_sample &s) override
    {
        om_port_attitude a;
        int e;
        while ((e = om_omb_pop(&d_, &s, &a)) != OM_OMB_NONE)
            if (e == OM_OMB_SAMPLE) return true;
        return false;
    }
    bool finish(om_port_sample &s) override { return pop(s); }
    void reset() override { om_omb_reset(&d_); }
    const om_port_stats &st() const override { return d_.st; }
    const char *name() const override { return "om"; }
    bool ok;

private:
    om_omb_dec d_;
};

class CsvDecoder : public ByteDecoder {
public:
    CsvDecoder() { ok = om_csv_init(&d_) == OM_OK; }
    bool ok;
    size_t push(const uint8_t *p, size_t n, uint32_t) override { return om_csv_push(&d_, p, n); }
    bool pop(om_port_sample &s) override { return om_csv_pop(&d_, &s) != 0; }
    bool finish(om_port_sample &s) override { return om_csv_finish(&d_, &s) != 0; }
    void reset() override { om_csv_reset(&d_); }
    const om_port_stats &st() const override { return d_.st; }
    const char *name() const override { return "csv"; }

private:
    om_csv_dec d_;
};

class WitDecoder : public ByteDecoder {
public:
    explicit WitDecoder(const om_wit_config &c) { ok = om_wit_init(&d_, &c) == OM_OK; }
    size_t push(const uint8_t *p, size_t n, uint32_t now) override { return om_wit_push(&d_, p, n, now); }
    bool pop(om_port_sample &s) override { return om_wit_pop(&d_, &s) != 0; }
    bool finish(om_port_sample &s) override { return pop(s); }
    void reset() override { om_wit_reset(&d_); }
    const om_port_stats &st() const override { return d_.st; }
    const char *name() const override { return "witmotion"; }
    bool ok;

private:
    om_wit_dec d_;
};

// ---- byte sources: serial or fd -------------------------------------------
class ByteSource : public SampleSource {
public:
    ByteSource(std::unique_ptr<ByteDecoder> dec, const SourceOptions &o) : dec_(std::move(dec)), o_(o) {}
    ~ByteSource() override
    {
        om_serial_close(&ser_);
        if (fd_ > 0) close(fd_);
    }
    bool open(std::string &err)
    {
        char e[512] = "";
        if (!o_.serial.empty()) {
            if (om_serial_open(&ser_, o_.serial.c_str(), o_.baud, e, sizeof e) != OM_OK) {
                err = e;
                return false;
            }
            return true;
        }
        if (o_.in == "-") {
            fd_ = 0;
            return true;
        }
        fd_ = ::open(o_.in.c_str(), O_RDONLY | O_CLOEXEC);
        if (fd_ < 0) {
            err = o_.in + ": cannot open: " + std::strerror(errno);
            return false;
        }
        return true;
    }
    bool live() const override { return !o_.serial.empty(); }
    std::string stats() const override
    {
        std::string s = std::string("decoder ") + dec_->name() + ": " + format_stats(dec_->st());
        if (reconnects_) s += ", reconnects " + std::to_string(reconnects_);
        return s;
    }
    Next next(om_port_sample &s, std::string &msg) override
    {
        for (;;) {
            if (stop_requested()) return Next::Stopped;
            if (dec_->pop(s)) return Next::Sample;
            while (pos_ < len_) {  // bytes read but not yet taken by the decoder
                size_t k = dec_->push(buf_ + pos_, len_ - pos_, now_);
                pos_ += k;
                if (dec_->pop(s)) return Next::Sample;
                if (k == 0) break;
            }
            if (pos_ < len_) continue;
            if (eof_) return dec_->finish(s) ? Next::Sample : Next::End;
            char e[512] = "";
            long n;
            if (!o_.serial.empty()) n = om_serial_read(&ser_, buf_, sizeof buf_, 200, e, sizeof e);
            else n = om_fd_read(fd_, buf_, sizeof buf_, 200, e, sizeof e);
            now_ = om_host_now_us();
            if (n > 0) {
                pos_ = 0;
                len_ = static_cast<size_t>(n);
                continue;
            }
            if (n == 0) continue;  // timeout or signal
            if (o_.serial.empty()) {
                if (n == -1) {
                    eof_ = true;
                    continue;
                }
                msg = (o_.in == "-" ? std::string("<stdin>") : o_.in) + ": " + e;
                return Next::Error;
            }
            // serial: unplugged (read returned 0 / EIO / hang-up) or failed
            om_serial_close(&ser_);
            if (!o_.reconnect) {
                msg = o_.serial + ": " + e + "; stream ended (use --reconnect to wait for the device)";
                return Next::Error;
            }
            std::fprintf(stderr, "openmotion: %s: %s; reconnecting...\n", o_.serial.c_str(), e);
            dec_->reset();
            for (;;) {
                if (stop_requested()) return Next::Stopped;
                sleep_ms(250);
                char e2[512];
                if (om_serial_open(&ser_, o_.serial.c_str(), o_.baud, e2, sizeof e2) == OM_OK) break;
            }
            reconnects_++;
            std::fprintf(stderr, "openmotion: %s: reconnected\n", o_.serial.c_str());
        }
    }

private:
    std::unique_ptr<ByteDecoder> dec_;
    SourceOptions o_;
    om_serial ser_{-1};
    int fd_ = -1;
    uint8_t buf_[4096];
    size_t pos_ = 0, len_ = 0;
    uint32_t now_ = 0;
    bool eof_ = false;
    long reconnects_ = 0;
};

// ---- CAN sources -----------------------------------------------------------
class CanSource : public SampleSource {
public:
    explicit CanSource(const SourceOptions &o) : o_(o) {}
    ~CanSource() override
    {
        if (dump_) std::fclose(dump_);
        om_socketcan_close(&sc_);
        om_usb_gs_close(&usb_);
    }
    bool open(const om_can_map &map, std::string &err)
    {
        if (om_can_init(&dec_, &map) != OM_OK) {
            err = "invalid CAN mapping";
            return false;
        }
        char e[512] = "";
        if (!o_.candump.empty()) {
            dump_ = o_.candump == "-" ? stdin : std::fopen(o_.candump.c_str(), "rb");
            if (!dump_) {
                err = o_.candump + ": cannot open: " + std::strerror(errno);
                return false;
            }
            return true;
        }
        if (!o_.can.empty()) {
            if (om_socketcan_open(&sc_, o_.can.c_str(), e, sizeof e) != OM_OK) {
                err = e;
                return false;
            }
            return true;
        }
        unsigned vid = 0, pid = 0;
        char tail;
        if (std::sscanf(o_.usb.c_str(), "%x:%x%c", &vid, &pid, &tail) != 2 || vid > 0xFFFF || pid > 0xFFFF) {
            err = "--usb wants VID:PID in hex, e.g. 1d50:606f, got '" + o_.usb + "'";
            return false;
        }
        if (om_usb_gs_open(&usb_, static_cast<uint16_t>(vid), static_cast<uint16_t>(pid),
                           static_cast<uint32_t>(o_.can_bitrate), e, sizeof e) != OM_OK) {
            err = e;
            return false;
        }
        return true;
    }
    bool live() const override { return o_.candump.empty(); }
    std::string stats() const override
    {
        std::string s = "decoder can: " + format_stats(dec_.st);
        if (dump_ || !o_.candump.empty()) s += ", bad candump lines " + std::to_string(bad_lines_);
        return s;
    }
    Next next(om_port_sample &s, std::string &msg) override
    {
        for (;;) {
            if (om_can_pop(&dec_, &s)) return Next::Sample;
            if (done_) return Next::End;
            if (stop_requested()) return Next::Stopped;
            om_can_frame f;
            uint32_t t = 0;
            char e[512] = "";
            if (dump_) {
                if (!std::fgets(line_, sizeof line_, dump_)) {
                    om_can_flush(&dec_);
                    done_ = true;
                    continue;
                }
                lineno_++;
                size_t n = std::strlen(line_);
                bool whole = n > 0 && line_[n - 1] == '\n';
                if (!whole && !std::feof(dump_)) {  // overlong line: skip the rest of it
                    int c;
                    while ((c = std::fgetc(dump_)) != EOF && c != '\n') {
                    }
                    bad_line("line too long");
                    continue;
                }
                if (whole) n--;
                const char *why = "";
                om_status st = om_candump_parse_line(line_, n, &f, &t, &why);
                if (st == OM_PARTIAL) continue;
                if (st != OM_OK) {
                    bad_line(why);
                    continue;
                }
                om_can_push(&dec_, &f, t, OM_PORT_T_HOST);
                continue;
            }
            int r;
            if (!o_.can.empty()) r = om_socketcan_read(&sc_, &f, 200, e, sizeof e);
            else r = om_usb_gs_read(&usb_, &f, 200, e, sizeof e);
            if (r < 0) {
                msg = (o_.can.empty() ? o_.usb : o_.can) + ": " + e;
                return Next::Error;
            }
            if (r == 0) continue;
            om_can_push(&dec_, &f, om_host_now_us(), OM_PORT_T_HOST);
        }
    }

private:
    void bad_line(const char *why)
    {
        bad_lines_++;
        if (bad_lines_ <= 5)
            std::fprintf(stderr, "openmotion: %s:%ld: %s (line skipped)\n", o_.candump.c_str(), lineno_, why);
    }
    SourceOptions o_;
    om_can_dec dec_;
    FILE *dump_ = nullptr;
    om_socketcan sc_{-1};
    om_usb_gs usb_{nullptr, nullptr, 0, 0};
    char line_[512];
    long lineno_ = 0, bad_lines_ = 0;
    bool done_ = false;
};

bool load_map(const SourceOptions &o, om_can_map &map, std::string &err)
{
    if (o.can_map.empty()) {
        om_real sc[3] = {OM_WIT_GYRO_SCALE, OM_WIT_ACC_SCALE, OM_R(0.1)};
        for (int k = 0; k < 3; k++)
            if (o.can_scale[k] != 0) sc[k] = static_cast<om_real>(o.can_scale[k]);
        if (om_can_map_default(&map, static_cast<uint32_t>(o.can_base), sc) != OM_OK) {
            err = "invalid default CAN mapping (base ID / scales)";
            return false;
        }
        return true;
    }
    FILE *f = std::fopen(o.can_map.c_str(), "rb");
    if (!f) {
        err = o.can_map + ": cannot open: " + std::strerror(errno);
        return false;
    }
    om_can_map_clear(&map);
    char line[512];
    long ln = 0;
    bool ok = true;
    while (std::fgets(line, sizeof line, f)) {
        ln++;
        size_t n = std::strlen(line);
        if (n && line[n - 1] == '\n') n--;
        const char *why = "";
        if (om_can_map_parse_line(&map, line, n, &why) != OM_OK) {
            err = o.can_map + ":" + std::to_string(ln) + ": " + why;
            ok = false;
            break;
        }
    }
    std::fclose(f);
    if (!ok) return false;
    const char *why = "";
    if (om_can_map_check(&map, &why) != OM_OK) {
        err = o.can_map + ": " + why;
        return false;
    }
    return true;
}

}  // namespace

std::unique_ptr<SampleSource> open_source(const SourceOptions &o, std::string &err)
{
    if (o.is_can()) {
        om_can_map map;
        if (!load_map(o, map, err)) return nullptr;
        std::unique_ptr<CanSource> s(new CanSource(o));
        if (!s->open(map, err)) return nullptr;
        return s;
    }
    std::unique_ptr<ByteDecoder> dec;
    if (o.protocol == "om") {
        om_omb_config c = OM_OMB_CONFIG_DEFAULT;
        for (int k = 0; k < 3; k++) c.scale[k] = static_cast<om_real>(std::fabs(o.om_scale[k]));
        auto d = std::unique_ptr<OmbDecoder>(new OmbDecoder(c));
        if (!d->ok) {
            err = "invalid --om-scale";
            return nullptr;
        }
        dec = std::move(d);
    } else if (o.protocol == "csv") {
        dec.reset(new CsvDecoder());
    } else {
        om_wit_config c = OM_WIT_CONFIG_DEFAULT;
        c.mag_scale = static_cast<om_real>(o.mag_scale);
        auto d = std::unique_ptr<WitDecoder>(new WitDecoder(c));
        if (!d->ok) {
            err = "invalid --mag-scale";
            return nullptr;
        }
        dec = std::move(d);
    }
    std::unique_ptr<ByteSource> s(new ByteSource(std::move(dec), o));
    if (!s->open(err)) return nullptr;
    return s;
}

int parse_limit_opt(Args &a, Limits &l)
{
    if (a.is("--count")) {
        if (!a.value_long(l.count)) return -1;
        if (l.count < 1) {
            std::fprintf(stderr, "openmotion %s: --count must be >= 1\n", a.cmd());
            return -1;
        }
        return 1;
    }
    if (a.is("--duration")) {
        if (!a.value_double(l.duration)) return -1;
        if (!(l.duration > 0)) {
            std::fprintf(stderr, "openmotion %s: --duration must be > 0\n", a.cmd());
            return -1;
        }
        return 1;
    }
    return 0;
}

PumpEnd pump(SampleSource &src, const Limits &l, const char *cmd,
             const std::function<int(double, const om_imu_sample &)> &on_sample)
{
    PumpEnd e;
    Clock clk;
    auto wall0 = std::chrono::steady_clock::now();
    for (;;) {
        if (l.count > 0 && e.n >= l.count) {
            e.why = "--count reached";
            break;
        }
        if (l.duration > 0 && src.live() &&
            std::chrono::duration<double>(std::chrono::steady_clock::now() - wall0).count() > l.duration) {
            e.why = "--duration reached";
            break;
        }
        om_port_sample ps;
        std::string msg;
        Next r = src.next(ps, msg);
        if (r == Next::End) break;
        if (r == Next::Stopped) {
            e.why = "interrupted";
            break;
        }
        if (r == Next::Error) {
            std::fprintf(stderr, "openmotion %s: %s\n", cmd, msg.c_str());
            e.why = "input error";
            e.rc = 1;
            break;
        }
        double t = clk.seconds(ps.t_us);
        if (l.duration > 0 && t > l.duration) {
            e.why = "--duration reached";
            break;
        }
        om_imu_sample s;
        if (om_port_to_imu(&ps, &s) != OM_OK) continue;
        int k = on_sample(t, s);
        if (k < 0) {
            e.why = "output error";
            e.rc = 1;
            break;
        }
        e.n += k;
    }
    return e;
}

}  // namespace port
}  // namespace om
