// test_port_stream_pty.cpp - end to end over a pseudo-terminal, per serial protocol (om, csv,
// witmotion): BROAD samples (or a synthetic rotation when the shared data is absent) are encoded,
// mixed with garbage, corrupted-checksum copies and impossible headers, each frame written in two
// pieces split at a different offset, into a pty; `openmotion stream --serial /dev/pts/N` reads
// it. Its output must be byte-identical to `openmotion fuse` on a log holding exactly the values
// the protocol carries (float32 for om, int16 counts x scale for witmotion, the text for csv).
// Also: unplug (master closed) ends the stream with a clear message and exit 1; SIGINT ends it
// cleanly with the counters on stderr.
#include <fcntl.h>
#include <poll.h>
#include <signal.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <termios.h>
#include <unistd.h>

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include "common/log.hpp"
#include "file_io.hpp"
extern "C" {
#include "om_omb.h"
#include "om_test.h"
#include "om_wit.h"
}

namespace {

std::string g_bin, g_dir;
bool g_quick = false;

struct Rng {
    uint32_t s = 12345;
    uint32_t next()
    {
        s = s * 1103515245u + 12345u;
        return s >> 8;
    }
};

// Samples to send: BROAD trial 01 (first N rows) or a synthetic rotation.
std::vector<om_imu_sample> load_samples(size_t n)
{
    std::vector<om_imu_sample> v;
    const char *sh = std::getenv("OM_SHARED");
    std::string path = std::string(sh ? sh : "/work/shared") + "/data/broad/01_undisturbed_slow_rotation_A.csv";
    om::Log log;
    std::string err;
    struct stat st;
    if (stat(path.c_str(), &st) == 0 && om::read_log(path, log, err)) {
        for (size_t i = 0; i < log.size() && i < n; i++) v.push_back(log.samples[i]);
        return v;
    }
    std::printf("  (no shared BROAD data: synthetic rotation instead)\n");
    for (size_t i = 0; i < n; i++) {
        om_imu_sample s;
        std::memset(&s, 0, sizeof s);
        double t = 0.0035 * static_cast<double>(i), a = 0.5 * std::sin(0.7 * t);
        s.t_us = om::t_to_us(t);
        s.has = 7;
        s.gyro_rad_s = om_v3(OM_R(0.01), static_cast<om_real>(0.35 * std::cos(0.7 * t)), OM_R(-0.02));
        s.acc_m_s2 = om_v3(static_cast<om_real>(-9.81 * std::sin(a)), OM_R(0.05), static_cast<om_real>(9.81 * std::cos(a)));
        s.mag_ut = om_v3(OM_R(15.0), OM_R(5.0), OM_R(-40.0));
        v.push_back(s);
    }
    return v;
}

void fmt_val(std::string &o, bool has, const om_vec3 &v)
{
    char b[96];
    if (!has) {
        o += ",,,";
        return;
    }
#if OM_REAL_IS_DOUBLE
    std::snprintf(b, sizeof b, ",%.17g,%.17g,%.17g", static_cast<double>(v.x), static_cast<double>(v.y),
                  static_cast<double>(v.z));
#else
    std::snprintf(b, sizeof b, ",%.9g,%.9g,%.9g", static_cast<double>(v.x), static_cast<double>(v.y),
                  static_cast<double>(v.z));
#endif
    o += b;
}

std::string log_line(double t, const om_imu_sample &s)
{
    char b[32];
    std::snprintf(b, sizeof b, "%.6f", t);
    std::string o = b;
    fmt_val(o, s.has & OM_HAS_GYRO, s.gyro_rad_s);
    fmt_val(o, s.has & OM_HAS_ACC, s.acc_m_s2);
    fmt_val(o, s.has & OM_HAS_MAG, s.mag_ut);
    return o;
}

struct Stream {
    std::vector<std::vector<uint8_t>> writes;  // each write() call
    std::string expected_log;                  // what fuse reads
    size_t nsamples = 0;
    int injected_crc = 0;
};

void add_split(Stream &st, const uint8_t *p, size_t n, size_t k)
{
    size_t cut = n ? k % (n + 1) : 0;  // every offset 0..n over the stream
    if (cut > 0) st.writes.emplace_back(p, p + cut);
    if (cut < n) st.writes.emplace_back(p + cut, p + n);
}

void garbage(Stream &st, Rng &r, uint8_t avoid, size_t maxn)
{
    size_t n = 1 + r.next() % maxn;
    std::vector<uint8_t> g;
    for (size_t i = 0; i < n; i++) {
        uint8_t b = static_cast<uint8_t>(r.next());
        if (b == avoid) b ^= 0x01u;
        g.push_back(b);
    }
    st.writes.push_back(g);
}

Stream make_om(const std::vector<om_imu_sample> &in)
{
    Stream st;
    Rng r;
    st.expected_log = "t,gx,gy,gz,ax,ay,az,mx,my,mz\n";
    uint32_t t0 = in.empty() ? 0 : in[0].t_us;
    for (size_t i = 0; i < in.size(); i++) {
        om_imu_sample s = in[i];
        if (i % 4 == 3) s.has = OM_HAS_GYRO | OM_HAS_ACC;  // multi-rate: no new mag
        uint8_t f[OM_OMB_MAX_FRAME];
        size_t n = om_omb_encode_imu(&s, static_cast<uint8_t>(i), f, sizeof f);
        // what the wire carries: float32
        om_imu_sample w = s;
        auto q = [](om_vec3 v) {
            return om_v3(static_cast<om_real>(static_cast<float>(v.x)), static_cast<om_real>(static_cast<float>(v.y)),
                         static_cast<om_real>(static_cast<float>(v.z)));
        };
        w.gyro_rad_s = q(s.gyro_rad_s);
        w.acc_m_s2 = q(s.acc_m_s2);
        w.mag_ut = q(s.mag_ut);
        st.expected_log += log_line(static_cast<double>(s.t_us - t0) * 1e-6, w) + "\n";
        if (i % 5 == 2) garbage(st, r, OM_OMB_SYNC0, 40);
        if (i % 7 == 4) {  // corrupted copy: one payload bit flipped
            std::vector<uint8_t> c(f, f + n);
            c[5 + r.next() % (n - 7)] ^= static_cast<uint8_t>(1u << (r.next() % 8));
            st.writes.push_back(c);
            st.injected_crc++;
        }
        if (i % 11 == 6) st.writes.push_back({OM_OMB_SYNC0, OM_OMB_SYNC1, OM_OMB_VERSION, 0xC8});  // length 200
        add_split(st, f, n, i);
        st.nsamples++;
    }
    return st;
}

Stream make_csv(const std::vector<om_imu_sample> &in)
{
    Stream st;
    Rng r;
    st.expected_log = "t,gx,gy,gz,ax,ay,az,mx,my,mz\n";
    uint32_t t0 = in.empty() ? 0 : in[0].t_us;
    std::string hdr = "t,gx,gy,gz,ax,ay,az,mx,my,mz\r\n";
    st.writes.emplace_back(hdr.begin(), hdr.end());
    for (size_t i = 0; i < in.size(); i++) {
        om_imu_sample s = in[i];
        if (i % 6 == 1) s.has = OM_HAS_GYRO | OM_HAS_ACC;
        std::string line = log_line(static_cast<double>(s.t_us - t0) * 1e-6, s);
        st.expected_log += line + "\n";
        if (i % 5 == 2) {
            std::string g = "ERR: i2c timeout " + std::to_string(i) + "\n";  // an Arduino's stray print
            st.writes.emplace_back(g.begin(), g.end());
        }
        unsigned x = 0;
        for (char c : line) x ^= static_cast<unsigned char>(c);
        char ck[8];
        if (i % 7 == 4) {  // a line with a wrong checksum
            std::snprintf(ck, sizeof ck, "*%02X\n", (x ^ 0x21u) & 0xFFu);
            std::string bad = line + ck;
            st.writes.emplace_back(bad.begin(), bad.end());
            st.injected_crc++;
        }
        if (i % 3 == 0) {
            std::snprintf(ck, sizeof ck, "*%02X\r\n", x);
            line += ck;
        } else {
            line += "\n";
        }
        add_split(st, reinterpret_cast<const uint8_t *>(line.data()), line.size(), i);
        st.nsamples++;
    }
    return st;
}

// Reference check of the WitMotion spec (independent of the decoder): would a packet start at p?
bool wit_valid_at(const std::vector<uint8_t> &b, size_t p)
{
    if (p + 11 > b.size() || b[p] != 0x55 || b[p + 1] < 0x50 || b[p + 1] > 0x5F) return false;
    unsigned s = 0;
    for (size_t i = 0; i < 10; i++) s += b[p + i];
    return static_cast<uint8_t>(s) == b[p + 10];
}

Stream make_wit(const std::vector<om_imu_sample> &in, om_real mag_scale)
{
    Stream st;
    Rng r;
    st.expected_log = "t,gx,gy,gz,ax,ay,az,mx,my,mz\n";
    const om_real sc[3] = {OM_WIT_GYRO_SCALE, OM_WIT_ACC_SCALE, mag_scale};
    long long ms0 = -1;
    std::vector<uint8_t> all;  // the whole byte stream, to check for accidental valid packets
    std::vector<size_t> starts;
    for (size_t i = 0; i < in.size(); i++) {
        const om_imu_sample &s = in[i];
        long long ms = std::llround(static_cast<double>(s.t_us) * 1e-3);
        if (ms0 < 0) ms0 = ms;
        int32_t c[3][3];
        const om_vec3 *v[3] = {&s.gyro_rad_s, &s.acc_m_s2, &s.mag_ut};
        om_imu_sample w;
        std::memset(&w, 0, sizeof w);
        w.has = OM_HAS_GYRO | OM_HAS_ACC | ((i % 2 == 0) ? OM_HAS_MAG : 0);
        for (int k = 0; k < 3; k++) {
            const om_real comp[3] = {v[k]->x, v[k]->y, v[k]->z};
            om_real o[3];
            for (int j = 0; j < 3; j++) {
                double q = std::nearbyint(static_cast<double>(comp[j]) / static_cast<double>(sc[k]));
                c[k][j] = static_cast<int32_t>(std::fmax(-32768.0, std::fmin(32767.0, q)));
                o[j] = static_cast<om_real>(c[k][j]) * sc[k];  // exactly what the decoder computes
            }
            om_vec3 ov = om_v3(o[0], o[1], o[2]);
            if (k == 0) w.gyro_rad_s = ov;
            if (k == 1) w.acc_m_s2 = ov;
            if (k == 2) w.mag_ut = ov;
        }
        st.expected_log += log_line(static_cast<double>(ms - ms0) * 1e-3, w) + "\n";
        // packets of this cycle: time, acc, (mag), gyro (the sample is emitted at the gyro packet)
        std::vector<uint8_t> cyc;
        auto put = [&](uint8_t type, int a, int b, int cc, int d) {
            uint8_t data[8], p[11];
            om_port_put_u16le(data, static_cast<uint16_t>(a & 0xFFFF));
            om_port_put_u16le(data + 2, static_cast<uint16_t>(b & 0xFFFF));
            om_port_put_u16le(data + 4, static_cast<uint16_t>(cc & 0xFFFF));
            om_port_put_u16le(data + 6, static_cast<uint16_t>(d & 0xFFFF));
            om_wit_encode(type, data, p);
            cyc.insert(cyc.end(), p, p + 11);
        };
        {
            long long tt = 1000000 + ms;  // ms since an arbitrary 12:00 on 2024-05-17 (+1000 s)
            uint8_t data[8], p[11];
            long long sec = tt / 1000;
            data[0] = 24;
            data[1] = 5;
            data[2] = 17;
            data[3] = static_cast<uint8_t>(sec / 3600 % 24);
            data[4] = static_cast<uint8_t>(sec / 60 % 60);
            data[5] = static_cast<uint8_t>(sec % 60);
            om_port_put_u16le(data + 6, static_cast<uint16_t>(tt % 1000));
            om_wit_encode(0x50, data, p);
            cyc.insert(cyc.end(), p, p + 11);
        }
        put(0x51, c[1][0], c[1][1], c[1][2], 2500);
        if (w.has & OM_HAS_MAG) put(0x54, c[2][0], c[2][1], c[2][2], 2500);
        put(0x53, 1, 2, 3, 4);  // angle packet: skipped
        put(0x52, c[0][0], c[0][1], c[0][2], 2500);
        // noise before the cycle; retried until it cannot form a packet with what follows
        for (int attempt = 0;; attempt++) {
            std::vector<uint8_t> pre;
            int crc = 0;
            if (i % 5 == 2) {
                size_t n = 1 + r.next() % 30;
                for (size_t k = 0; k < n; k++) {
                    uint8_t b = static_cast<uint8_t>(r.next());
                    pre.push_back(b == 0x55 ? 0x54 : b);
                }
            }
            if (i % 7 == 4) {  // a copy of the gyro packet with a wrong checksum
                pre.insert(pre.end(), cyc.end() - 11, cyc.end());
                pre.back() = static_cast<uint8_t>(pre.back() + 1u + r.next() % 200u);
                crc = 1;
            }
            std::vector<uint8_t> test(all.end() - std::min<size_t>(all.size(), 10), all.end());
            size_t off = test.size();
            test.insert(test.end(), pre.begin(), pre.end());
            test.insert(test.end(), cyc.begin(), cyc.end());
            bool clash = false;
            for (size_t p = 0; p < off + pre.size() && !clash; p++) clash = wit_valid_at(test, p);
            if (clash && attempt < 50) continue;
            if (!pre.empty()) st.writes.push_back(pre);
            all.insert(all.end(), pre.begin(), pre.end());
            st.injected_crc += crc;
            break;
        }
        add_split(st, cyc.data(), cyc.size(), i * 7);
        all.insert(all.end(), cyc.begin(), cyc.end());
        st.nsamples++;
    }
    return st;
}

long count_lines(const std::string &path)
{
    std::string s = read_file(path);
    long n = 0;
    for (char c : s) n += c == '\n';
    return n;
}

int run(const std::string &cmd) { return std::system(cmd.c_str()); }

struct Pty {
    int master = -1, slave = -1;
    std::string name;
    bool open()
    {
        master = posix_openpt(O_RDWR | O_NOCTTY);
        if (master < 0 || grantpt(master) != 0 || unlockpt(master) != 0) return false;
        name = ptsname(master);
        slave = ::open(name.c_str(), O_RDWR | O_NOCTTY);
        if (slave < 0) return false;
        struct termios t;
        tcgetattr(slave, &t);
        cfmakeraw(&t);
        tcsetattr(slave, TCSANOW, &t);  // raw before the reader opens it: no echo, no CR/LF mapping
        fcntl(master, F_SETFL, fcntl(master, F_GETFL) | O_NONBLOCK);
        fcntl(master, F_SETFD, FD_CLOEXEC);  // the reader must not hold the master (unplug test)
        fcntl(slave, F_SETFD, FD_CLOEXEC);
        return true;
    }
    void close_all()
    {
        if (master >= 0) ::close(master);
        if (slave >= 0) ::close(slave);
        master = slave = -1;
    }
};

pid_t spawn(const std::vector<std::string> &args, const std::string &err_path)
{
    pid_t pid = fork();
    if (pid == 0) {
        int fd = ::open(err_path.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
        if (fd >= 0) dup2(fd, 2);
        std::vector<char *> av;
        for (auto &a : args) av.push_back(const_cast<char *>(a.c_str()));
        av.push_back(nullptr);
        execv(av[0], av.data());
        _exit(127);
    }
    return pid;
}

// Writes all chunks into the master while the child runs; returns false on timeout.
bool feed(Pty &p, const std::vector<std::vector<uint8_t>> &writes, pid_t child, int *status, bool *exited)
{
    *exited = false;
    int idle_ms = 0;
    for (const auto &w : writes) {
        size_t off = 0;
        while (off < w.size()) {
            ssize_t n = ::write(p.master, w.data() + off, w.size() - off);
            if (n > 0) {
                off += static_cast<size_t>(n);
                idle_ms = 0;
                continue;
            }
            if (waitpid(child, status, WNOHANG) == child) {
                *exited = true;
                return true;
            }
            struct pollfd pf = {p.master, POLLOUT, 0};
            poll(&pf, 1, 20);
            idle_ms += 20;
            if (idle_ms > 30000) return false;
        }
    }
    return true;
}

bool wait_child(pid_t pid, int *status, int timeout_ms)
{
    for (int t = 0; t < timeout_ms; t += 10) {
        if (waitpid(pid, status, WNOHANG) == pid) return true;
        usleep(10000);
    }
    kill(pid, SIGKILL);
    waitpid(pid, status, 0);
    return false;
}

long stat_field(const std::string &err, const char *name)
{
    size_t p = err.find(name);
    if (p == std::string::npos) return -1;
    return std::strtol(err.c_str() + p + std::strlen(name), nullptr, 10);
}

void e2e(const char *proto, const Stream &st, const std::vector<std::string> &extra)
{
    std::string base = g_dir + "/" + proto;
    OM_CHECK(write_file(base + "_expected.csv", st.expected_log));
    // the offline result
    OM_CHECK(run(g_bin + " fuse --filter cgo --in " + base + "_expected.csv --out " + base + "_fuse.csv") == 0);
    Pty p;
    OM_CHECK(p.open());
    if (p.master < 0 || p.slave < 0) return;
    std::vector<std::string> args = {g_bin, "stream", "--serial", p.name, "--baud", "921600", "--protocol", proto,
                                     "--filter", "cgo", "--count", std::to_string(st.nsamples), "--out",
                                     base + "_stream.csv"};
    args.insert(args.end(), extra.begin(), extra.end());
    pid_t pid = spawn(args, base + "_stream.err");
    int status = 0;
    bool exited = false;
    OM_CHECK(feed(p, st.writes, pid, &status, &exited));
    if (!exited) OM_CHECK(wait_child(pid, &status, 60000));
    p.close_all();
    OM_CHECK(WIFEXITED(status) && WEXITSTATUS(status) == 0);
    std::string a = read_file(base + "_stream.csv"), b = read_file(base + "_fuse.csv");
    std::string err = read_file(base + "_stream.err");
    bool same = !a.empty() && a == b;
    OM_CHECK(same);
    long crc = stat_field(err, "checksum errors ");
    long skipped = stat_field(err, "bytes skipped ");
    std::printf("  %s: %zu samples, %zu writes, %d corrupted frames injected; stream == fuse: %s; %s", proto,
                st.nsamples, st.writes.size(), st.injected_crc, same ? "yes" : "NO", err.c_str());
    OM_CHECK(crc >= st.injected_crc);
    OM_CHECK(skipped > 0);
    if (!same) std::printf("  rows: stream %ld, fuse %ld\n", count_lines(base + "_stream.csv"), count_lines(base + "_fuse.csv"));
}

std::vector<om_imu_sample> g_samples;

void test_stream_om_over_pty_equals_fuse() { e2e("om", make_om(g_samples), {}); }
void test_stream_csv_over_pty_equals_fuse() { e2e("csv", make_csv(g_samples), {}); }
void test_stream_witmotion_over_pty_equals_fuse()
{
    e2e("witmotion", make_wit(g_samples, static_cast<om_real>(0.1)), {"--mag-scale", "0.1"});
}

// Unplug: the master side closes while the stream runs -> clear message, exit status 1.
void test_stream_unplug_ends_with_message()
{
    std::vector<om_imu_sample> few(g_samples.begin(), g_samples.begin() + 200);
    Stream st = make_om(few);
    Pty p;
    OM_CHECK(p.open());
    std::string base = g_dir + "/unplug";
    pid_t pid = spawn({g_bin, "stream", "--serial", p.name, "--baud", "115200", "--protocol", "om", "--out",
                       base + ".csv"},
                      base + ".err");
    int status = 0;
    bool exited = false;
    OM_CHECK(feed(p, st.writes, pid, &status, &exited));
    for (int t = 0; t < 10000 && count_lines(base + ".csv") < 201; t += 10) usleep(10000);
    OM_CHECK(count_lines(base + ".csv") == 201);  // header + every sample before the unplug
    ::close(p.master);                            // the device goes away
    p.master = -1;
    ::close(p.slave);
    p.slave = -1;
    if (!exited) OM_CHECK(wait_child(pid, &status, 10000));
    std::string err = read_file(base + ".err");
    OM_CHECK(WIFEXITED(status) && WEXITSTATUS(status) == 1);
    OM_CHECK(err.find("disconnected") != std::string::npos && err.find("stream ended") != std::string::npos);
    std::printf("  unplug: %s", err.c_str());
}

// Ctrl-C: SIGINT ends the stream cleanly (exit 0) with the counters on stderr.
void test_stream_sigint_prints_summary()
{
    std::vector<om_imu_sample> few(g_samples.begin(), g_samples.begin() + 100);
    Stream st = make_wit(few, OM_R(1.0));
    Pty p;
    OM_CHECK(p.open());
    std::string base = g_dir + "/sigint";
    pid_t pid = spawn({g_bin, "stream", "--serial", p.name, "--baud", "115200", "--protocol", "witmotion", "--out",
                       base + ".csv"},
                      base + ".err");
    int status = 0;
    bool exited = false;
    OM_CHECK(feed(p, st.writes, pid, &status, &exited));
    for (int t = 0; t < 10000 && count_lines(base + ".csv") < 101; t += 10) usleep(10000);
    kill(pid, SIGINT);
    if (!exited) OM_CHECK(wait_child(pid, &status, 10000));
    p.close_all();
    std::string err = read_file(base + ".err");
    OM_CHECK(WIFEXITED(status) && WEXITSTATUS(status) == 0);
    OM_CHECK(err.find("100 samples (interrupted)") != std::string::npos);
    OM_CHECK(err.find("checksum errors") != std::string::npos && err.find("bytes skipped") != std::string::npos);
    std::printf("  sigint: %s", err.c_str());
}

}  // namespace

int main()
{
    const char *b = std::getenv("OM_BIN");
    g_bin = b ? b : "build/openmotion";
    g_quick = std::getenv("OM_TEST_QUICK") != nullptr;
    char tmpl[] = "/tmp/om_pty_XXXXXX";
    g_dir = mkdtemp(tmpl);
    // 4000 samples = 14 s of BROAD at 285.7 Hz (enough for the filter to converge and for every
    // split offset of every frame type to occur many times); 1200 in the quick variants.
    g_samples = load_samples(g_quick ? 1200 : 4000);
    OM_RUN(test_stream_om_over_pty_equals_fuse);
    OM_RUN(test_stream_csv_over_pty_equals_fuse);
    OM_RUN(test_stream_witmotion_over_pty_equals_fuse);
    OM_RUN(test_stream_unplug_ends_with_message);
    OM_RUN(test_stream_sigint_prints_summary);
    if (!om_t_fail) run("rm -rf " + g_dir);
    else std::printf("  (files kept in %s)\n", g_dir.c_str());
    OM_TEST_END("test_port_stream_pty");
}
