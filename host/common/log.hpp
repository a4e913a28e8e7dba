// log.hpp - the project's CSV IMU log format (see README "Log format"): reading with
// file:line errors, and writing filter output in the fuse formats.
#pragma once
#include <cstdio>
#include <string>
#include <vector>
extern "C" {
#include "openmotion/om.h"
}

namespace om {

struct Log {
    std::string path;
    std::vector<double> t;               // seconds, as in the file
    std::vector<om_imu_sample> samples;  // t_us = round(t * 1e6) mod 2^32; has bits per row
    std::vector<om_quat> ref;            // ref_qw..ref_qz (identity where absent)
    std::vector<uint8_t> ref_valid;      // 0 where the ref is nan/empty or the columns are absent
    std::vector<int8_t> moving;          // 1/0, or -1 where the column is absent
    bool has_mag_cols = false;
    bool has_ref_cols = false;
    bool has_moving_col = false;
    size_t size() const { return t.size(); }
};

// Reads `path` ("-" = stdin). Columns are found by header name; extra columns are ignored.
// Required: t, gx, gy, gz, ax, ay, az. An empty field or "nan" in a sensor column means that
// sensor has no new reading in that row. Errors ("FILE:LINE: what") for a missing column,
// a non-numeric field, a truncated line, or time going backwards.
bool read_log(const std::string &path, Log &out, std::string &err);

// Reads a `fuse` output file (quat, matrix or euler format, detected from its header)
// into quaternions (in whatever frame it was written). Same error rules.
bool read_estimate(const std::string &path, std::vector<double> &t, std::vector<om_quat> &q,
                   std::string &err);

enum class OutFormat { Quat, Matrix, Euler };
bool parse_format(const std::string &s, OutFormat &f);
void write_header(FILE *f, OutFormat fmt);
void write_row(FILE *f, OutFormat fmt, double t, om_quat q);

// seconds -> wrapping microsecond timestamp
uint32_t t_to_us(double t_s);

}  // namespace om
