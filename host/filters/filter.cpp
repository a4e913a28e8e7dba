// filter.cpp - filter registry and --param handling.
#include "filters/filter.hpp"

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <sstream>

namespace om {

static std::vector<FilterInfo> &registry()
{
    static std::vector<FilterInfo> r;
    return r;
}

int register_filter(FilterInfo info)
{
    registry().push_back(std::move(info));
    std::sort(registry().begin(), registry().end(),
              [](const FilterInfo &a, const FilterInfo &b) { return a.name < b.name; });
    return 0;
}

const std::vector<FilterInfo> &all_filters() { return registry(); }

bool SensorRates::update(const om_imu_sample &s)
{
    ng += (s.has & OM_HAS_GYRO) != 0;
    na += (s.has & OM_HAS_ACC) != 0;
    nm += (s.has & OM_HAS_MAG) != 0;
    auto ratio = [this](double n) { return n > 0 && ng > n ? std::min(1000.0, ng / n) : 1.0; };
    double ra = ratio(na), rm = ratio(nm);
    if (std::fabs(ra - acc_every) <= 0.005 * acc_every && std::fabs(rm - mag_every) <= 0.005 * mag_every) return false;
    acc_every = ra;
    mag_every = rm;
    return true;
}

bool SensorRates::regain(const om_imu_sample &s, om_cgo_config *out)
{
    if (!update(s)) return false;
    *out = base;
    return om_cgo_config_for_rates(out, static_cast<om_real>(acc_every), static_cast<om_real>(mag_every)) == OM_OK;
}

const FilterInfo *find_filter(const std::string &name)
{
    for (const auto &f : registry())
        if (f.name == name) return &f;
    return nullptr;
}

std::string filter_names()
{
    std::string s;
    for (const auto &f : registry()) {
        if (!s.empty()) s += ", ";
        s += f.name;
    }
    return s;
}

ParamDef param_real(const char *name, om_real *p, const char *help) { return ParamDef{name, ParamDef::Real, p, help}; }
ParamDef param_int(const char *name, int *p, const char *help) { return ParamDef{name, ParamDef::Int, p, help}; }
ParamDef param_bool(const char *name, int *p, const char *help) { return ParamDef{name, ParamDef::Bool, p, help}; }

// a parameter name without its unit suffix: the filters were written at different times, and
// some spell the unit in the name (request's max_dt_s, acc_gate_m_s2) where others do not (cgo's
// max_dt, acc_gate); either spelling is accepted for every filter (see apply_params)
std::string param_stem(const std::string &n)
{
    static const char *const units[] = {"_rad_s2", "_rad_s", "_m_s2", "_rad", "_rel", "_ut", "_s"};
    for (const char *u : units) {
        size_t k = std::char_traits<char>::length(u);
        if (n.size() > k && n.compare(n.size() - k, k, u) == 0) return n.substr(0, n.size() - k);
    }
    return n;
}

bool apply_params(const FilterOptions &opts, const std::vector<ParamDef> &defs, std::string &err)
{
    for (const auto &kv : opts.params) {
        const ParamDef *d = nullptr;
        for (const auto &x : defs)
            if (kv.first == x.name) d = &x;
        if (!d) {
            // the other spelling, with or without the unit suffix, when it names exactly one
            int n = 0;
            for (const auto &x : defs)
                if (param_stem(kv.first) == param_stem(x.name)) {
                    d = &x;
                    n++;
                }
            if (n > 1) {
                err = "parameter '" + kv.first + "' is ambiguous without its unit; spell it in full";
                return false;
            }
        }
        if (!d) {
            err = "unknown parameter '" + kv.first + "'; this filter has: ";
            for (size_t i = 0; i < defs.size(); i++) err += (i ? ", " : "") + std::string(defs[i].name);
            return false;
        }
        const char *c = kv.second.c_str();
        char *end = nullptr;
        errno = 0;
        double v = std::strtod(c, &end);
        if (end == c || *end != '\0' || !std::isfinite(v)) {
            err = "parameter '" + kv.first + "': not a number: '" + kv.second + "'";
            return false;
        }
        switch (d->kind) {
        case ParamDef::Real: *static_cast<om_real *>(d->ptr) = static_cast<om_real>(v); break;
        case ParamDef::Int:
            if (v != std::floor(v) || std::fabs(v) > 1e9) {
                err = "parameter '" + kv.first + "': not an integer: '" + kv.second + "'";
                return false;
            }
            *static_cast<int *>(d->ptr) = static_cast<int>(v);
            break;
        case ParamDef::Bool:
            if (v != 0.0 && v != 1.0) {
                err = "parameter '" + kv.first + "': expected 0 or 1, got '" + kv.second + "'";
                return false;
            }
            *static_cast<int *>(d->ptr) = static_cast<int>(v);
            break;
        }
    }
    return true;
}

std::string describe_params(const std::vector<ParamDef> &defs)
{
    std::ostringstream o;
    for (const auto &d : defs) {
        o << "    " << d.name << " = ";
        switch (d.kind) {
        case ParamDef::Real: o << static_cast<double>(*static_cast<om_real *>(d.ptr)); break;
        case ParamDef::Int:
        case ParamDef::Bool: o << *static_cast<int *>(d.ptr); break;
        }
        o << "  " << d.help << "\n";
    }
    return o.str();
}

namespace {

// A stage in front of a filter: it transforms each sample (in a copy), then the filter runs
// on the result; attitude and bias are the filter's, the counters both.
class Stage : public Filter {
public:
    explicit Stage(std::unique_ptr<Filter> f) : f_(std::move(f)) {}
    om_status update(const om_imu_sample &s) override
    {
        om_imu_sample c = s;
        transform(c);
        return f_->update(c);
    }
    om_quat quat() const override { return f_->quat(); }
    om_vec3 bias() const override { return f_->bias(); }
    std::string stats() const override { return f_->stats() + stage_stats(); }

protected:
    virtual void transform(om_imu_sample &s) = 0;
    virtual std::string stage_stats() const = 0;

private:
    std::unique_ptr<Filter> f_;
};

class MagLagFilter : public Stage {
public:
    using Stage::Stage;
    om_maglag lag{};

protected:
    void transform(om_imu_sample &s) override { (void)om_maglag_update(&lag, &s); /* fails only on NULL */ }
    std::string stage_stats() const override
    {
        om_maglag_stats st = om_maglag_get_stats(&lag);
        char b[160];
        std::snprintf(b, sizeof b, "; mag lag %.2f ms (%lu pairs, %lu held, %lu skipped)",
                      1e3 * static_cast<double>(om_maglag_get(&lag)), static_cast<unsigned long>(st.pairs),
                      static_cast<unsigned long>(st.held), static_cast<unsigned long>(st.skipped));
        return b;
    }
};

class MagOnlineFilter : public Stage {
public:
    using Stage::Stage;
    om_magonline mc{};

protected:
    void transform(om_imu_sample &s) override
    {
        if ((s.has & OM_HAS_MAG) == 0u) return;
        // a refused or gated reading (non-finite, zero, absurd; off the committed field) is not
        // learned from; apply() corrects or withholds it as any other, and the filter's own
        // checks and gates decide on it
        const om_status learned = om_magonline_update(&mc, s.mag_ut);
        (void)learned;
        // OM_E_NODATA: no calibration committed yet, the reading withheld (s.has without the
        // magnetometer: the filter runs 6D until then)
        const om_status applied = om_magonline_apply(&mc, &s);
        (void)applied;
    }
    std::string stage_stats() const override
    {
        om_magonline_quality q;
        om_magonline_get_quality(&mc, &q);
        char b[200];
        std::snprintf(b, sizeof b, "; mag cal %s (coverage %.2f, %d faces, residual %.4f, %lu commits, %lu gated)",
                      q.committed == 2 ? "hard + soft iron" : q.committed == 1 ? "hard iron" : "none yet",
                      static_cast<double>(q.coverage), q.faces, static_cast<double>(q.residual_rel),
                      static_cast<unsigned long>(q.commits), static_cast<unsigned long>(q.gated));
        return b;
    }
};

}  // namespace

std::unique_ptr<Filter> with_mag_online(std::unique_ptr<Filter> f, std::string &err)
{
    if (!f) return f;
    auto w = std::make_unique<MagOnlineFilter>(std::move(f));
    const om_magonline_config c = OM_MAGONLINE_CONFIG_DEFAULT;
    if (om_magonline_init(&w->mc, &c) != OM_OK) {
        err = "invalid on-board magnetometer calibration settings";
        return nullptr;
    }
    return w;
}

std::unique_ptr<Filter> with_mag_lag(std::unique_ptr<Filter> f, const om_maglag_config &cfg, std::string &err)
{
    if (!f) return f;
    auto w = std::make_unique<MagLagFilter>(std::move(f));
    if (om_maglag_init(&w->lag, &cfg) != OM_OK) {
        err = "invalid magnetometer-latency settings";
        return nullptr;
    }
    return w;
}

bool parse_mag_lag(const std::string &mag_lag, bool &stage, om_maglag_config &cfg, std::string &err)
{
    const om_maglag_config d = OM_MAGLAG_CONFIG_DEFAULT;
    cfg = d;
    stage = mag_lag != "off";
    if (mag_lag == "auto" || mag_lag == "off") return true;
    char *end = nullptr;
    double v = std::strtod(mag_lag.c_str(), &end);
    if (end == mag_lag.c_str() || *end != '\0' || !(std::fabs(v) <= static_cast<double>(d.max_lag_s))) {
        char b[64];
        std::snprintf(b, sizeof b, "%g", static_cast<double>(d.max_lag_s));
        err = std::string("magnetometer latency wants auto, off or seconds in [-") + b + ", " + b + "], not '" +
              mag_lag + "'";
        return false;
    }
    cfg.learn = 0;
    cfg.lag_s = static_cast<om_real>(v);
    return true;
}

std::unique_ptr<Filter> make_pipeline(const std::string &name, const FilterOptions &opts,
                                      const std::string &mag_lag, std::string &err)
{
    return make_pipeline(name, opts, mag_lag, false, err);
}

std::unique_ptr<Filter> make_pipeline(const std::string &name, const FilterOptions &opts,
                                      const std::string &mag_lag, bool mag_online, std::string &err)
{
    const FilterInfo *fi = find_filter(name);
    if (!fi) {
        err = "unknown filter '" + name + "' (available: " + filter_names() + ")";
        return nullptr;
    }
    bool stage;
    om_maglag_config c;
    if (!parse_mag_lag(mag_lag, stage, c, err)) return nullptr;
    auto f = fi->make(opts, err);
    if (!f || !opts.use_mag) return f;
    if (stage) f = with_mag_lag(std::move(f), c, err);
    if (f && mag_online) f = with_mag_online(std::move(f), err);
    return f;
}

void run_filter(Filter &f, const std::vector<om_imu_sample> &samples, std::vector<om_quat> &out, long *rejected)
{
    out.resize(samples.size());
    long rej = 0;
    for (size_t i = 0; i < samples.size(); i++) {
        if (f.update(samples[i]) != OM_OK) rej++;
        out[i] = f.quat();
    }
    if (rejected) *rejected = rej;
}

}  // namespace om
