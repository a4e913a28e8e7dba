// calfile.cpp - calibration JSON file: reader, writer, om_calib conversion.
#include "common/calfile.hpp"

#include <cmath>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <sstream>

namespace om {

Json Json::number(double v)
{
    Json j;
    j.type = Number;
    j.num = v;
    return j;
}
Json Json::string(const std::string &s)
{
    Json j;
    j.type = String;
    j.str = s;
    return j;
}
Json Json::array()
{
    Json j;
    j.type = Array;
    return j;
}
Json Json::object()
{
    Json j;
    j.type = Object;
    return j;
}
Json Json::vec3(const double v[3])
{
    Json j = array();
    for (int i = 0; i < 3; i++) j.arr.push_back(number(v[i]));
    return j;
}
Json Json::mat3(const double m[3][3])
{
    Json j = array();
    for (int i = 0; i < 3; i++) j.arr.push_back(vec3(m[i]));
    return j;
}
const Json *Json::get(const std::string &key) const
{
    if (type != Object) return nullptr;
    for (const auto &kv : obj)
        if (kv.first == key) return &kv.second;
    return nullptr;
}
void Json::set(const std::string &key, const Json &v)
{
    if (type != Object) {
        *this = object();
    }
    for (auto &kv : obj)
        if (kv.first == key) {
            kv.second = v;
            return;
        }
    obj.emplace_back(key, v);
}

namespace {

struct Parser {
    const std::string &s;
    size_t i = 0;
    std::string err;
    int depth = 0;
    explicit Parser(const std::string &t) : s(t) {}

    bool fail(const std::string &what)
    {
        if (err.empty()) {
            long line = 1, col = 1;
            for (size_t k = 0; k < i && k < s.size(); k++) {
                if (s[k] == '\n') {
                    line++;
                    col = 1;
                } else {
                    col++;
                }
            }
            err = "line " + std::to_string(line) + ", column " + std::to_string(col) + ": " + what;
        }
        return false;
    }
    void ws()
    {
        while (i < s.size() && (s[i] == ' ' || s[i] == '\t' || s[i] == '\n' || s[i] == '\r')) i++;
    }
    bool lit(const char *w)
    {
        size_t n = std::strlen(w);
        if (s.compare(i, n, w) != 0) return false;
        i += n;
        return true;
    }
    bool str(std::string &out)
    {
        if (i >= s.size() || s[i] != '"') return fail("expected a string");
        i++;
        out.clear();
        while (i < s.size() && s[i] != '"') {
            char c = s[i++];
            if (static_cast<unsigned char>(c) < 0x20) return fail("control character in a string");
            if (c == '\\') {
                if (i >= s.size()) break;
                char e = s[i++];
                switch (e) {
                case '"': out += '"'; break;
                case '\\': out += '\\'; break;
                case '/': out += '/'; break;
                case 'b': out += '\b'; break;
                case 'f': out += '\f'; break;
                case 'n': out += '\n'; break;
                case 'r': out += '\r'; break;
                case 't': out += '\t'; break;
                case 'u': {
                    if (i + 4 > s.size()) return fail("bad \\u escape");
                    unsigned v = 0;
                    for (int k = 0; k < 4; k++) {
                        char h = s[i++];
                        v <<= 4;
                        if (h >= '0' && h <= '9') v |= static_cast<unsigned>(h - '0');
                        else if (h >= 'a' && h <= 'f') v |= static_cast<unsigned>(h - 'a' + 10);
                        else if (h >= 'A' && h <= 'F') v |= static_cast<unsigned>(h - 'A' + 10);
                        else return fail("bad \\u escape");
                    }
                    // UTF-8 of the BMP code point (surrogates kept as is: names here are ASCII)
                    if (v < 0x80) {
                        out += static_cast<char>(v);
                    } else if (v < 0x800) {
                        out += static_cast<char>(0xc0 | (v >> 6));
                        out += static_cast<char>(0x80 | (v & 0x3f));
                    } else {
                        out += static_cast<char>(0xe0 | (v >> 12));
                        out += static_cast<char>(0x80 | ((v >> 6) & 0x3f));
                        out += static_cast<char>(0x80 | (v & 0x3f));
                    }
                    break;
                }
                default: return fail("bad escape in a string");
                }
            } else {
                out += c;
            }
        }
        if (i >= s.size()) return fail("unterminated string");
        i++;
        return true;
    }
    bool number(double &v)
    {
        size_t st = i;
        if (i < s.size() && s[i] == '-') i++;
        if (i >= s.size() || !(s[i] >= '0' && s[i] <= '9')) return fail("expected a value");
        while (i < s.size() && ((s[i] >= '0' && s[i] <= '9') || s[i] == '.' || s[i] == 'e' || s[i] == 'E' ||
                                s[i] == '+' || s[i] == '-'))
            i++;
        std::string t = s.substr(st, i - st);
        char *end = nullptr;
        v = std::strtod(t.c_str(), &end);
        if (!end || *end != '\0') {
            i = st;
            return fail("malformed number '" + t + "'");
        }
        return true;
    }
    bool value(Json &out)
    {
        ws();
        if (i >= s.size()) return fail("unexpected end of input");
        if (++depth > 64) return fail("nesting deeper than 64");
        bool ok = true;
        char c = s[i];
        if (c == '{') {
            out = Json::object();
            i++;
            ws();
            if (i < s.size() && s[i] == '}') {
                i++;
            } else {
                for (;;) {
                    std::string k;
                    Json v;
                    ws();
                    if (!str(k)) { ok = false; break; }
                    ws();
                    if (i >= s.size() || s[i] != ':') { ok = fail("expected ':'"); break; }
                    i++;
                    if (!value(v)) { ok = false; break; }
                    out.set(k, v);
                    ws();
                    if (i < s.size() && s[i] == ',') { i++; continue; }
                    if (i < s.size() && s[i] == '}') { i++; break; }
                    ok = fail("expected ',' or '}'");
                    break;
                }
            }
        } else if (c == '[') {
            out = Json::array();
            i++;
            ws();
            if (i < s.size() && s[i] == ']') {
                i++;
            } else {
                for (;;) {
                    Json v;
                    if (!value(v)) { ok = false; break; }
                    out.arr.push_back(v);
                    ws();
                    if (i < s.size() && s[i] == ',') { i++; continue; }
                    if (i < s.size() && s[i] == ']') { i++; break; }
                    ok = fail("expected ',' or ']'");
                    break;
                }
            }
        } else if (c == '"') {
            out = Json::string("");
            ok = str(out.str);
        } else if (lit("true")) {
            out = Json();
            out.type = Json::Bool;
            out.b = true;
        } else if (lit("false")) {
            out = Json();
            out.type = Json::Bool;
        } else if (lit("null")) {
            out = Json();
        } else {
            out = Json::number(0);
            ok = number(out.num);
        }
        depth--;
        return ok;
    }
};

void write_val(const Json &v, int ind, std::string &o)
{
    auto pad = [&](int n) { o.append(static_cast<size_t>(n) * 2, ' '); };
    switch (v.type) {
    case Json::Null: o += "null"; break;
    case Json::Bool: o += v.b ? "true" : "false"; break;
    case Json::Number: {
        if (!std::isfinite(v.num)) {
            o += "null";  // JSON has no NaN/Inf
        } else {
            char buf[40];
            std::snprintf(buf, sizeof buf, "%.17g", v.num);
            o += buf;
        }
        break;
    }
    case Json::String: {
        o += '"';
        for (char c : v.str) {
            if (c == '"' || c == '\\') {
                o += '\\';
                o += c;
            } else if (c == '\n') {
                o += "\\n";
            } else if (static_cast<unsigned char>(c) < 0x20) {
                char buf[8];
                std::snprintf(buf, sizeof buf, "\\u%04x", static_cast<unsigned>(c));
                o += buf;
            } else {
                o += c;
            }
        }
        o += '"';
        break;
    }
    case Json::Array: {
        // short arrays of numbers on one line (vectors, matrix rows)
        bool flat = true;
        for (const auto &e : v.arr)
            if (e.type == Json::Array || e.type == Json::Object) flat = false;
        o += '[';
        for (size_t k = 0; k < v.arr.size(); k++) {
            if (k) o += flat ? ", " : ",";
            if (!flat) {
                o += '\n';
                pad(ind + 1);
            }
            write_val(v.arr[k], ind + 1, o);
        }
        if (!flat && !v.arr.empty()) {
            o += '\n';
            pad(ind);
        }
        o += ']';
        break;
    }
    case Json::Object: {
        o += '{';
        for (size_t k = 0; k < v.obj.size(); k++) {
            o += k ? ",\n" : "\n";
            pad(ind + 1);
            write_val(Json::string(v.obj[k].first), ind + 1, o);
            o += ": ";
            write_val(v.obj[k].second, ind + 1, o);
        }
        if (!v.obj.empty()) {
            o += '\n';
            pad(ind);
        }
        o += '}';
        break;
    }
    }
}

bool read_text(const std::string &path, std::string &text, std::string &err)
{
    std::ifstream f(path, std::ios::binary);
    if (!f) {
        err = path + ": cannot open";
        return false;
    }
    std::ostringstream ss;
    ss << f.rdbuf();
    if (f.bad()) {
        err = path + ": read error";
        return false;
    }
    text = ss.str();
    return true;
}

bool num_array(const Json *j, size_t n, double *out)
{
    if (!j || j->type != Json::Array || j->arr.size() != n) return false;
    for (size_t i = 0; i < n; i++) {
        if (j->arr[i].type != Json::Number || !std::isfinite(j->arr[i].num)) return false;
        out[i] = j->arr[i].num;
    }
    return true;
}

}  // namespace

bool json_parse(const std::string &text, Json &out, std::string &err)
{
    Parser p(text);
    if (!p.value(out)) {
        err = p.err;
        return false;
    }
    p.ws();
    if (p.i != text.size()) {
        p.fail("trailing characters after the JSON value");
        err = p.err;
        return false;
    }
    return true;
}

std::string json_write(const Json &v)
{
    std::string o;
    write_val(v, 0, o);
    o += '\n';
    return o;
}

Json cal_entry(const om_calib_sensor &c)
{
    double b[3], K[3][3];
    for (int i = 0; i < 3; i++) {
        b[i] = static_cast<double>(c.b[i]);
        for (int j = 0; j < 3; j++) K[i][j] = static_cast<double>(c.K[i][j]);
    }
    Json e = Json::object();
    e.set("b", Json::vec3(b));
    e.set("K", Json::mat3(K));
    return e;
}

bool load_cal_json(const std::string &path, om_calib &cal, std::string &err)
{
    std::string text;
    om_calib_identity(&cal);
    if (!read_text(path, text, err)) return false;
    Json root;
    std::string perr;
    if (!json_parse(text, root, perr)) {
        err = path + ": " + perr;
        return false;
    }
    if (root.type != Json::Object) {
        err = path + ": the top level must be an object {\"acc\": ..., \"gyro\": ..., \"mag\": ...}";
        return false;
    }
    const char *names[3] = {"acc", "gyro", "mag"};
    om_calib_sensor *dst[3] = {&cal.acc, &cal.gyro, &cal.mag};
    int found = 0;
    for (int s = 0; s < 3; s++) {
        const Json *e = root.get(names[s]);
        if (!e) continue;
        found++;
        if (e->type != Json::Object) {
            err = path + ": \"" + names[s] + "\" must be an object with \"b\" and \"K\"";
            return false;
        }
        double b[3], rows[3][3];
        if (!num_array(e->get("b"), 3, b)) {
            err = path + ": \"" + names[s] + "\".\"b\" must be an array of 3 finite numbers";
            return false;
        }
        const Json *K = e->get("K");
        bool ok = K && K->type == Json::Array && K->arr.size() == 3;
        for (int r = 0; ok && r < 3; r++) ok = num_array(&K->arr[static_cast<size_t>(r)], 3, rows[r]);
        if (!ok) {
            err = path + ": \"" + names[s] + "\".\"K\" must be a 3x3 array of finite numbers [[..],[..],[..]]";
            return false;
        }
        for (int i = 0; i < 3; i++) {
            dst[s]->b[i] = static_cast<om_real>(b[i]);
            for (int j = 0; j < 3; j++) dst[s]->K[i][j] = static_cast<om_real>(rows[i][j]);
        }
        if (om_calib_sensor_validate(dst[s]) != OM_OK) {
            err = path + ": \"" + names[s] + "\".\"K\" is singular (not a usable correction)";
            return false;
        }
    }
    if (!found) {
        err = path + ": no \"acc\", \"gyro\" or \"mag\" entry";
        return false;
    }
    return true;
}

bool update_cal_json(const std::string &path, const std::string &sensor, const Json &entry, std::string &err)
{
    Json root = Json::object();
    std::FILE *probe = std::fopen(path.c_str(), "rb");
    if (probe) {
        std::fclose(probe);
        std::string text, perr;
        if (!read_text(path, text, err)) return false;
        bool blank = text.find_first_not_of(" \t\r\n") == std::string::npos;
        if (!blank) {
            if (!json_parse(text, root, perr)) {
                err = path + ": existing file is not valid JSON (" + perr + "); not overwritten";
                return false;
            }
            if (root.type != Json::Object) {
                err = path + ": existing file is not a JSON object; not overwritten";
                return false;
            }
        }
    }
    root.set(sensor, entry);
    std::string tmp = path + ".tmp";
    std::FILE *f = std::fopen(tmp.c_str(), "wb");
    if (!f) {
        err = tmp + ": cannot open for writing";
        return false;
    }
    std::string out = json_write(root);
    bool ok = std::fwrite(out.data(), 1, out.size(), f) == out.size();
    ok = (std::fclose(f) == 0) && ok;
    if (!ok || std::rename(tmp.c_str(), path.c_str()) != 0) {
        std::remove(tmp.c_str());
        err = path + ": write failed";
        return false;
    }
    return true;
}

}  // namespace om
