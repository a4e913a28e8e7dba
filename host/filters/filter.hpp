// filter.hpp - the host's uniform face over the library's filters, so the CLI, benchmarks,
// Monte-Carlo runs and tests treat every estimator alike. Each filter adds one file
// host/filters/filter_<name>.cpp that registers itself with OM_REGISTER_FILTER.
#pragma once
#include <functional>
#include <memory>
#include <string>
#include <utility>
#include <vector>
extern "C" {
#include "openmotion/om.h"
#include "openmotion/om_maglag.h"
#include "openmotion/om_magonline.h"
}

namespace om {

struct FilterOptions {
    om_frame frame = OM_FRAME_NED;  // earth frame of quat() and of q0
    bool use_mag = true;            // false: 6D (magnetometer readings are ignored)
    std::vector<std::pair<std::string, std::string>> params;  // --param NAME=VALUE, applied in order
    bool has_q0 = false;            // caller-given initial attitude (in `frame`)
    om_quat q0 = {1, 0, 0, 0};
    // q0 known only up to a turn by a multiple of 360/K deg about the earth vertical (K-fold
    // heading ambiguity, e.g. a symmetric mounting): filters that can hold a multi-modal prior
    // (pf) spread it over the K modes; the others start at q0.
    int q0_yaw_modes = 1;
};

// Multi-rate input for a filter whose gains act per reading (cgo, cgo-q: a state too small to
// time the readings; the other filters weight each reading by the time since the last one
// themselves): gyro samples per accelerometer / magnetometer reading, counted over the samples
// so far, so that a log (fuse) and a live stream (stream) get the same gains sample by sample.
// 1 while every sample has every sensor (and for a sensor never read); at most 1000.
struct SensorRates {
    double ng = 0, na = 0, nm = 0;
    double acc_every = 1.0, mag_every = 1.0;  // the ratios the gains were last set for
    om_cgo_config base = OM_CGO_CONFIG_DEFAULT;  // the parameters as given (every sensor every sample)
    // count s; true when a ratio has moved by more than 0.5 % from the one applied (which it
    // then becomes): time to set the gains again
    bool update(const om_imu_sample &s);
    // update(s), and when the ratios moved: *out = base set for them (om_cgo_config_for_rates);
    // true when *out holds new gains (false: keep the ones in use)
    bool regain(const om_imu_sample &s, om_cgo_config *out);
};

class Filter {
public:
    virtual ~Filter() = default;
    // One sample; returns the library's status (rejections are not fatal).
    virtual om_status update(const om_imu_sample &s) = 0;
    // Current attitude, sensor-to-earth, in FilterOptions::frame. Identity before init.
    virtual om_quat quat() const = 0;
    virtual om_vec3 bias() const { return om_v3(0, 0, 0); }
    // One line of counters (rejections, resets...) for stderr summaries; may be empty.
    virtual std::string stats() const { return std::string(); }
};

using FilterFactory = std::function<std::unique_ptr<Filter>(const FilterOptions &, std::string &err)>;

struct FilterInfo {
    std::string name;
    std::string help;        // one line
    std::string param_help;  // lines "NAME  default  meaning"
    FilterFactory make;
};

int register_filter(FilterInfo info);
const std::vector<FilterInfo> &all_filters();
const FilterInfo *find_filter(const std::string &name);
std::string filter_names();  // "cgo, mekf, ..." for help texts

// --param handling: each filter lists its tunables; values are parsed and range-checked
struct ParamDef {
    const char *name;
    enum Kind { Real, Int, Bool } kind;
    void *ptr;          // om_real*, int*, or int* (0/1) by kind
    const char *help;
};
ParamDef param_real(const char *name, om_real *p, const char *help);
ParamDef param_int(const char *name, int *p, const char *help);
ParamDef param_bool(const char *name, int *p, const char *help);
// Applies opts.params to the defs; unknown names or unparsable values fail with a message.
// A name matches exactly, or else with its unit suffix (_s, _m_s2, _rad_s, _rad, _rel, _ut,
// _rad_s2) added or left off on either side: max_dt and max_dt_s name the same parameter.
std::string param_stem(const std::string &name);
bool apply_params(const FilterOptions &opts, const std::vector<ParamDef> &defs, std::string &err);
std::string describe_params(const std::vector<ParamDef> &defs);

// The filter behind a magnetometer-latency stage (om_maglag: estimated on line, or fixed):
// every sample goes through om_maglag_update before the filter; stats() adds the estimate.
std::unique_ptr<Filter> with_mag_lag(std::unique_ptr<Filter> f, const om_maglag_config &cfg, std::string &err);

// The on-board magnetometer calibration (om_magonline, default configuration) in front of f:
// every raw reading is learned from, and passed on corrected once a calibration is committed;
// until then it is withheld (the filter runs 6D), as om_magonline's firmware loop does.
std::unique_ptr<Filter> with_mag_online(std::unique_ptr<Filter> f, std::string &err);

// What `fuse` and `stream` run: the named filter behind the magnetometer-latency stage.
// mag_lag: "auto" (estimated on line, the default), "off" (no stage), or a fixed latency in
// seconds ("0.008"). 6D runs (opts.use_mag false) have no stage.
std::unique_ptr<Filter> make_pipeline(const std::string &name, const FilterOptions &opts,
                                      const std::string &mag_lag, std::string &err);
// The same with the on-board magnetometer calibration first when mag_online (CLI --mag-cal
// online): raw reading -> om_magonline -> latency stage -> filter (9D runs only).
std::unique_ptr<Filter> make_pipeline(const std::string &name, const FilterOptions &opts,
                                      const std::string &mag_lag, bool mag_online, std::string &err);
// Parses a mag_lag value (the forms above; a fixed latency within +-max_lag_s of the default
// configuration): stage = whether there is a stage, cfg = its configuration; false and err
// set when the value is not one of the forms.
bool parse_mag_lag(const std::string &mag_lag, bool &stage, om_maglag_config &cfg, std::string &err);

// Runs a filter over a log's samples, one output quaternion per sample (identity-free:
// before the filter has initialised, its quat() is used as is).
void run_filter(Filter &f, const std::vector<om_imu_sample> &samples, std::vector<om_quat> &out,
                long *rejected = nullptr);

}  // namespace om

#define OM_FILTER_CAT2(a, b) a##b
#define OM_FILTER_CAT(a, b) OM_FILTER_CAT2(a, b)
#define OM_REGISTER_FILTER(...) \
    [[maybe_unused]] static const int OM_FILTER_CAT(om_filter_reg_, __LINE__) = ::om::register_filter(::om::FilterInfo{__VA_ARGS__})
