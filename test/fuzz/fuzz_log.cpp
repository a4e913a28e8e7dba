// fuzz_log.cpp - the CLI's CSV log and estimate readers (host/common/log.cpp) on arbitrary
// files: what `openmotion fuse/eval` get from a user. The brief's rule: bad input gets a clear
// error naming the file and line, and nothing crashes.
//
// Checks per input, written to a file and read back by both readers:
// - refused: the message starts with the path and ':', and a line-level error names a line
//   number within the file ("PATH:N: ...", 1 <= N <= number of lines + 1);
// - accepted: every per-row vector has one entry per row, time is finite and never decreases,
//   the timestamps follow t_to_us(t), the has bits only name sensors the header has, and the
//   estimate's quaternions are finite.
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <string>
#include <unistd.h>
#include <vector>

#include "common/log.hpp"

#define REQUIRE(c) \
    do {           \
        if (!(c)) std::abort(); \
    } while (0)

static std::string g_path;
static void remove_file() { std::remove(g_path.c_str()); }

static void check_error(const std::string &path, const std::string &err, size_t lines)
{
    REQUIRE(err.compare(0, path.size() + 1, path + ":") == 0);
    const char *p = err.c_str() + path.size() + 1;
    if (*p >= '0' && *p <= '9') {
        char *end = nullptr;
        long n = std::strtol(p, &end, 10);
        REQUIRE(end != p && *end == ':' && n >= 1 && static_cast<size_t>(n) <= lines + 1);
    }
}

extern "C" int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    if (g_path.empty()) {
        g_path = "/tmp/om_fuzz_log_" + std::to_string(static_cast<long>(getpid())) + ".csv";
        std::atexit(remove_file);
    }
    const std::string &path = g_path;
    FILE *f = std::fopen(path.c_str(), "wb");
    REQUIRE(f != nullptr);
    if (size) REQUIRE(std::fwrite(data, 1, size, f) == size);
    std::fclose(f);
    size_t lines = 1;
    for (size_t i = 0; i < size; i++) lines += data[i] == '\n';

    om::Log log;
    std::string err;
    if (!om::read_log(path, log, err)) {
        check_error(path, err, lines);
    } else {
        size_t n = log.size();
        REQUIRE(log.samples.size() == n && log.ref.size() == n && log.ref_valid.size() == n &&
                log.moving.size() == n);
        for (size_t i = 0; i < n; i++) {
            REQUIRE(std::isfinite(log.t[i]));
            if (i) REQUIRE(log.t[i] >= log.t[i - 1]);
            REQUIRE(log.samples[i].t_us == om::t_to_us(log.t[i]));
            if (!log.has_mag_cols) REQUIRE(!(log.samples[i].has & OM_HAS_MAG));
            if (!log.has_moving_col) REQUIRE(log.moving[i] == -1);
        }
    }

    std::vector<double> t;
    std::vector<om_quat> q;
    err.clear();
    if (!om::read_estimate(path, t, q, err)) {
        check_error(path, err, lines);
    } else {
        REQUIRE(t.size() == q.size());
        for (size_t i = 0; i < q.size(); i++) {
            REQUIRE(std::isfinite(t[i]));
            REQUIRE(std::isfinite(q[i].w) && std::isfinite(q[i].x) && std::isfinite(q[i].y) && std::isfinite(q[i].z));
        }
    }
    return 0;
}
