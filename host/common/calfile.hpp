// calfile.hpp - the calibration result file (a contract, issue 5):
//   {"acc":  {"b": [bx, by, bz], "K": [[k11,k12,k13],[k21,k22,k23],[k31,k32,k33]], ...},
//    "gyro": {"b": [...], "K": [...], ...},
//    "mag":  {"b": [...], "K": [...], ...}}
// meaning corrected = K (raw - b) in the log's units; any sensor may be absent (identity), each
// entry may carry extra fields (residuals, model, field magnitude...), which readers ignore.
// A small self-contained JSON reader/writer (RFC 8259 subset: objects, arrays, numbers,
// strings, true/false/null), no external library.
#pragma once
#include <string>
#include <utility>
#include <vector>
extern "C" {
#include "openmotion/om_calib.h"
}

namespace om {

struct Json {
    enum Type { Null, Bool, Number, String, Array, Object } type = Null;
    bool b = false;
    double num = 0;
    std::string str;
    std::vector<Json> arr;
    std::vector<std::pair<std::string, Json>> obj;  // insertion order kept

    static Json number(double v);
    static Json string(const std::string &s);
    static Json array();
    static Json object();
    static Json vec3(const double v[3]);
    static Json mat3(const double m[3][3]);
    const Json *get(const std::string &key) const;   // object member or nullptr
    void set(const std::string &key, const Json &v);  // replace or append
};

// Parses text; errors name the line and column ("line 3, column 7: expected ','").
bool json_parse(const std::string &text, Json &out, std::string &err);
// Serialises with 2-space indentation; numbers with 17 significant digits (round-trip exact).
std::string json_write(const Json &v);

// One sensor's entry {"b": [...], "K": [[...]...]} plus nothing else.
Json cal_entry(const om_calib_sensor &c);

// Reads CAL.json into a correction (absent sensors: identity). Fails, naming the file and the
// sensor, on a syntax error, a missing/ill-shaped b or K, non-finite numbers or a singular K.
bool load_cal_json(const std::string &path, om_calib &cal, std::string &err);

// Writes (or updates) CAL.json: reads the existing file if there is one (it must be valid),
// replaces the `sensor` entry with `entry`, keeps the other sensors and keys, and writes the
// result through a temporary file renamed over the target.
bool update_cal_json(const std::string &path, const std::string &sensor, const Json &entry, std::string &err);

}  // namespace om
