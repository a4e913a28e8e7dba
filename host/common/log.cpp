// log.cpp - CSV log reading and fuse-output writing.
#include "common/log.hpp"

#include <cerrno>
#include <cmath>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <iostream>
#include <map>
#include <memory>
#include <sys/stat.h>

namespace om {

uint32_t t_to_us(double t_s)
{
    long long us = std::llround(t_s * 1e6);
    return static_cast<uint32_t>(static_cast<unsigned long long>(us) & 0xffffffffull);
}

namespace {

struct LineReader {
    std::FILE *f = nullptr;
    bool own = false;
    std::string line;
    long lineno = 0;
    bool open(const std::string &path)
    {
        if (path == "-") {
            f = stdin;
            return true;
        }
        f = std::fopen(path.c_str(), "rb");
        own = f != nullptr;
        struct stat st;
        if (f && fstat(fileno(f), &st) == 0 && S_ISDIR(st.st_mode)) {
            errno = EISDIR; /* fopen opens a directory for reading; say so, not "empty file" */
            return false;
        }
        return f != nullptr;
    }
    ~LineReader()
    {
        if (own) std::fclose(f);
    }
    // false at EOF; strips \r\n, and a UTF-8 byte order mark in front of the first line
    // (spreadsheet exports write one; the header would then not name column 't')
    bool next()
    {
        line.clear();
        int c;
        bool any = false;
        while ((c = std::fgetc(f)) != EOF) {
            any = true;
            if (c == '\n') break;
            line.push_back(static_cast<char>(c));
        }
        if (!any) return false;
        if (!line.empty() && line.back() == '\r') line.pop_back();
        if (lineno == 0 && line.compare(0, 3, "\xEF\xBB\xBF") == 0) line.erase(0, 3);
        lineno++;
        return true;
    }
};

void split(const std::string &s, std::vector<std::string> &out)
{
    out.clear();
    size_t start = 0;
    for (;;) {
        size_t p = s.find(',', start);
        out.emplace_back(s.substr(start, p == std::string::npos ? std::string::npos : p - start));
        if (p == std::string::npos) break;
        start = p + 1;
    }
    for (auto &x : out) {
        size_t a = x.find_first_not_of(" \t");
        size_t b = x.find_last_not_of(" \t");
        x = a == std::string::npos ? std::string() : x.substr(a, b - a + 1);
    }
}

// 1 = number, 0 = missing (empty / nan), -1 = not a number
int parse_num(const std::string &s, double &v)
{
    if (s.empty()) return 0;
    const char *c = s.c_str();
    char *end = nullptr;
    errno = 0;
    v = std::strtod(c, &end);
    if (end == c || *end != '\0') return -1;
    if (std::isnan(v)) return 0;
    if (std::isinf(v)) return -1;
    return 1;
}

std::string where(const std::string &path, long line)
{
    return (path == "-" ? std::string("<stdin>") : path) + ":" + std::to_string(line) + ": ";
}

// A header that is one field holding ';' or a tab: a CSV written with another separator
// (a spreadsheet's locale), which would otherwise read as "missing column 't'"
bool other_separator(const std::string &path, const std::vector<std::string> &hdr, std::string &err)
{
    if (hdr.size() != 1) return false;
    char sep = hdr[0].find(';') != std::string::npos ? ';' : hdr[0].find('\t') != std::string::npos ? '\t' : 0;
    if (!sep) return false;
    err = where(path, 1) + "the header is separated by " + (sep == ';' ? "';'" : "tabs") + ": fields must be separated by ','";
    return true;
}

}  // namespace

bool read_log(const std::string &path, Log &out, std::string &err)
{
    LineReader r;
    out = Log();
    out.path = path;
    if (!r.open(path)) {
        err = path + ": cannot open: " + std::strerror(errno);
        return false;
    }
    if (!r.next()) {
        err = where(path, 1) + "empty file (no header)";
        return false;
    }
    std::vector<std::string> hdr, f;
    split(r.line, hdr);
    if (other_separator(path, hdr, err)) return false;
    std::map<std::string, int> col;
    for (size_t i = 0; i < hdr.size(); i++) col[hdr[i]] = static_cast<int>(i);
    auto idx = [&](const char *n) { auto it = col.find(n); return it == col.end() ? -1 : it->second; };
    const char *req[] = {"t", "gx", "gy", "gz", "ax", "ay", "az"};
    for (const char *n : req) {
        if (idx(n) < 0) {
            err = where(path, 1) + "missing column '" + n + "'";
            return false;
        }
    }
    int it = idx("t");
    int ig[3] = {idx("gx"), idx("gy"), idx("gz")};
    int ia[3] = {idx("ax"), idx("ay"), idx("az")};
    int im[3] = {idx("mx"), idx("my"), idx("mz")};
    int iq[4] = {idx("ref_qw"), idx("ref_qx"), idx("ref_qy"), idx("ref_qz")};
    int imov = idx("moving");
    out.has_mag_cols = im[0] >= 0 && im[1] >= 0 && im[2] >= 0;
    out.has_ref_cols = iq[0] >= 0 && iq[1] >= 0 && iq[2] >= 0 && iq[3] >= 0;
    out.has_moving_col = imov >= 0;
    if (!out.has_mag_cols && (im[0] >= 0 || im[1] >= 0 || im[2] >= 0)) {
        err = where(path, 1) + "incomplete magnetometer columns (need mx, my, mz)";
        return false;
    }
    size_t ncols = hdr.size();
    double tprev = -HUGE_VAL;
    while (r.next()) {
        if (r.line.empty()) continue;  // tolerate blank lines (e.g. a final one)
        split(r.line, f);
        if (f.size() < ncols) {
            err = where(path, r.lineno) + "truncated line: " + std::to_string(f.size()) + " fields, header has " +
                  std::to_string(ncols);
            return false;
        }
        if (f.size() > ncols) {
            err = where(path, r.lineno) + "too many fields: " + std::to_string(f.size()) + ", header has " +
                  std::to_string(ncols);
            return false;
        }
        double t;
        int k = parse_num(f[static_cast<size_t>(it)], t);
        if (k != 1) {
            err = where(path, r.lineno) + "bad time value '" + f[static_cast<size_t>(it)] + "'";
            return false;
        }
        if (t < tprev) {
            err = where(path, r.lineno) + "time goes backwards (" + f[static_cast<size_t>(it)] + " after " +
                  std::to_string(tprev) + ")";
            return false;
        }
        tprev = t;
        om_imu_sample s;
        std::memset(&s, 0, sizeof s);
        s.t_us = t_to_us(t);
        auto vec = [&](const int *ix, const char *name, om_vec3 &v) -> int {
            double d[3];
            int n_ok = 0;
            for (int j = 0; j < 3; j++) {
                int kk = parse_num(f[static_cast<size_t>(ix[j])], d[j]);
                if (kk < 0) {
                    err = where(path, r.lineno) + "non-numeric " + name + " field '" + f[static_cast<size_t>(ix[j])] +
                          "' in column '" + hdr[static_cast<size_t>(ix[j])] + "'";
                    return -1;
                }
                n_ok += kk;
            }
            if (n_ok != 3) return 0;  // any missing component: no reading of this sensor in this row
            v = om_v3(static_cast<om_real>(d[0]), static_cast<om_real>(d[1]), static_cast<om_real>(d[2]));
            return 1;
        };
        int g = vec(ig, "gyroscope", s.gyro_rad_s);
        if (g < 0) return false;
        int a = vec(ia, "accelerometer", s.acc_m_s2);
        if (a < 0) return false;
        int m = 0;
        if (out.has_mag_cols) {
            m = vec(im, "magnetometer", s.mag_ut);
            if (m < 0) return false;
        }
        s.has = static_cast<uint8_t>((g ? OM_HAS_GYRO : 0u) | (a ? OM_HAS_ACC : 0u) | (m ? OM_HAS_MAG : 0u));
        om_quat q = om_quat_identity();
        uint8_t qv = 0;
        if (out.has_ref_cols) {
            double d[4];
            int n_ok = 0;
            for (int j = 0; j < 4; j++) {
                int kk = parse_num(f[static_cast<size_t>(iq[j])], d[j]);
                if (kk < 0) {
                    err = where(path, r.lineno) + "non-numeric reference field '" + f[static_cast<size_t>(iq[j])] + "'";
                    return false;
                }
                n_ok += kk;
            }
            if (n_ok == 4) {
                q = om_q(static_cast<om_real>(d[0]), static_cast<om_real>(d[1]), static_cast<om_real>(d[2]),
                         static_cast<om_real>(d[3]));
                qv = 1;
            }
        }
        int8_t mv = -1;
        if (out.has_moving_col) {
            double d;
            int kk = parse_num(f[static_cast<size_t>(imov)], d);
            if (kk < 0) {
                err = where(path, r.lineno) + "non-numeric 'moving' field '" + f[static_cast<size_t>(imov)] + "'";
                return false;
            }
            mv = kk == 1 ? static_cast<int8_t>(d != 0.0) : 0;
        }
        out.t.push_back(t);
        out.samples.push_back(s);
        out.ref.push_back(q);
        out.ref_valid.push_back(qv);
        out.moving.push_back(mv);
    }
    if (out.t.empty()) {
        err = where(path, r.lineno + 1) + "no data rows";
        return false;
    }
    return true;
}

bool read_estimate(const std::string &path, std::vector<double> &t, std::vector<om_quat> &q, std::string &err)
{
    LineReader r;
    t.clear();
    q.clear();
    if (!r.open(path)) {
        err = path + ": cannot open: " + std::strerror(errno);
        return false;
    }
    if (!r.next()) {
        err = where(path, 1) + "empty file (no header)";
        return false;
    }
    std::vector<std::string> hdr, f;
    split(r.line, hdr);
    if (other_separator(path, hdr, err)) return false;
    std::map<std::string, int> col;
    for (size_t i = 0; i < hdr.size(); i++) col[hdr[i]] = static_cast<int>(i);
    auto has = [&](std::initializer_list<const char *> names) {
        for (auto n : names)
            if (!col.count(n)) return false;
        return true;
    };
    int kind;
    std::vector<int> ix;
    if (has({"t", "qw", "qx", "qy", "qz"})) {
        kind = 0;
        for (auto n : {"qw", "qx", "qy", "qz"}) ix.push_back(col[n]);
    } else if (has({"t", "r11", "r12", "r13", "r21", "r22", "r23", "r31", "r32", "r33"})) {
        kind = 1;
        for (auto n : {"r11", "r12", "r13", "r21", "r22", "r23", "r31", "r32", "r33"}) ix.push_back(col[n]);
    } else if (has({"t", "roll_deg", "pitch_deg", "yaw_deg"})) {
        kind = 2;
        for (auto n : {"roll_deg", "pitch_deg", "yaw_deg"}) ix.push_back(col[n]);
    } else {
        err = where(path, 1) + "not a fuse output (need t,qw,qx,qy,qz or t,r11..r33 or t,roll_deg,pitch_deg,yaw_deg)";
        return false;
    }
    int it = col["t"];
    while (r.next()) {
        if (r.line.empty()) continue;
        split(r.line, f);
        if (f.size() != hdr.size()) {
            err = where(path, r.lineno) + "expected " + std::to_string(hdr.size()) + " fields, got " +
                  std::to_string(f.size());
            return false;
        }
        double tv;
        if (parse_num(f[static_cast<size_t>(it)], tv) != 1) {
            err = where(path, r.lineno) + "bad time value '" + f[static_cast<size_t>(it)] + "'";
            return false;
        }
        double v[9];
        for (size_t j = 0; j < ix.size(); j++) {
            if (parse_num(f[static_cast<size_t>(ix[j])], v[j]) != 1) {
                err = where(path, r.lineno) + "bad value '" + f[static_cast<size_t>(ix[j])] + "'";
                return false;
            }
            // finite as a double but not as the library's om_real (4e40 in a float build): the
            // quaternion would be infinite
            if (!std::isfinite(static_cast<om_real>(v[j]))) {
                err = where(path, r.lineno) + "value '" + f[static_cast<size_t>(ix[j])] + "' out of range";
                return false;
            }
        }
        om_quat e;
        if (kind == 0) {
            e = om_q(static_cast<om_real>(v[0]), static_cast<om_real>(v[1]), static_cast<om_real>(v[2]),
                     static_cast<om_real>(v[3]));
        } else if (kind == 1) {
            om_mat3 m;
            for (int a = 0; a < 3; a++)
                for (int b = 0; b < 3; b++) m.m[a][b] = static_cast<om_real>(v[a * 3 + b]);
            e = om_quat_from_mat(&m);
        } else {
            const double d2r = M_PI / 180.0;
            e = om_quat_from_euler(static_cast<om_real>(v[0] * d2r), static_cast<om_real>(v[1] * d2r),
                                   static_cast<om_real>(v[2] * d2r));
        }
        if (!(std::isfinite(e.w) && std::isfinite(e.x) && std::isfinite(e.y) && std::isfinite(e.z))) {
            // (a matrix whose products overflow)
            err = where(path, r.lineno) + "the attitude is not finite";
            return false;
        }
        t.push_back(tv);
        q.push_back(e);
    }
    return true;
}

bool parse_format(const std::string &s, OutFormat &f)
{
    if (s == "quat") f = OutFormat::Quat;
    else if (s == "matrix") f = OutFormat::Matrix;
    else if (s == "euler") f = OutFormat::Euler;
    else return false;
    return true;
}

void write_header(FILE *f, OutFormat fmt)
{
    switch (fmt) {
    case OutFormat::Quat: std::fputs("t,qw,qx,qy,qz\n", f); break;
    case OutFormat::Matrix: std::fputs("t,r11,r12,r13,r21,r22,r23,r31,r32,r33\n", f); break;
    case OutFormat::Euler: std::fputs("t,roll_deg,pitch_deg,yaw_deg\n", f); break;
    }
}

void write_row(FILE *f, OutFormat fmt, double t, om_quat q)
{
    switch (fmt) {
    case OutFormat::Quat:
        std::fprintf(f, "%.6f,%.8f,%.8f,%.8f,%.8f\n", t, static_cast<double>(q.w), static_cast<double>(q.x),
                     static_cast<double>(q.y), static_cast<double>(q.z));
        break;
    case OutFormat::Matrix: {
        om_mat3 m = om_quat_to_mat(q);
        std::fprintf(f, "%.6f", t);
        for (int a = 0; a < 3; a++)
            for (int b = 0; b < 3; b++) std::fprintf(f, ",%.8f", static_cast<double>(m.m[a][b]));
        std::fputc('\n', f);
        break;
    }
    case OutFormat::Euler: {
        om_real r, p, y;
        om_quat_to_euler(q, &r, &p, &y);
        const double k = 180.0 / M_PI;
        std::fprintf(f, "%.6f,%.6f,%.6f,%.6f\n", t, static_cast<double>(r) * k, static_cast<double>(p) * k,
                     static_cast<double>(y) * k);
        break;
    }
    }
}

}  // namespace om
