// test_filter_params.cpp - `--param NAME=VALUE` as every filter takes it (host/filters).
// The filters spell units differently (cgo's max_dt, request's and pf's max_dt_s), so a name
// also matches with its unit suffix given or left off. Pinned here: both spellings set the same
// parameter (seen in the output of a run: a max_dt below the sample period refuses every
// sample, so the estimate stays at its start), exact names still win, a name that two
// parameters share without their units is refused as ambiguous, and unknown names and bad
// values are still refused with a message.
#include <cstdio>
#include <cstring>
#include <string>
#include <vector>

#include "filters/filter.hpp"
#include "om_test.h"
#include "sim/sim.hpp"

namespace {

std::vector<om_imu_sample> samples()
{
    om::sim::Config sc;
    sc.preset = "consumer";
    sc.trajectory = "smooth";
    sc.seconds = 3;
    sc.rate_hz = 100;
    sc.seed = 3;
    om::sim::Output so;
    std::string err;
    OM_CHECK(om::sim::simulate(sc, so, err));
    return so.samples;
}

// the last estimate of `name` run with one --param (empty: defaults); false when make() fails
bool run(const char *name, const std::string &key, const std::string &val, const std::vector<om_imu_sample> &s,
         om_quat &last, std::string &err)
{
    const om::FilterInfo *fi = om::find_filter(name);
    OM_CHECK(fi != nullptr);
    if (fi == nullptr) return false;
    om::FilterOptions fo;
    if (!key.empty()) fo.params.emplace_back(key, val);
    auto f = fi->make(fo, err);
    if (!f) return false;
    std::vector<om_quat> q;
    om::run_filter(*f, s, q);
    last = q.empty() ? om_quat_identity() : q.back();
    return true;
}

bool same(const om_quat &a, const om_quat &b) { return std::memcmp(&a, &b, sizeof a) == 0; }

void test_unit_suffix_may_be_given_or_left_off()
{
    const std::vector<om_imu_sample> s = samples();
    // every filter: its max_dt under both spellings; 0.001 s is below the 0.01 s sample period
    for (const char *name : {"cgo", "cgo-q", "mekf", "usque", "pf", "request"}) {
        om_quat def, a, b;
        std::string err;
        OM_CHECK(run(name, "", "", s, def, err));
        bool ok_a = run(name, "max_dt", "0.001", s, a, err);
        if (!ok_a) std::printf("  %s max_dt: %s\n", name, err.c_str());
        bool ok_b = run(name, "max_dt_s", "0.001", s, b, err);
        if (!ok_b) std::printf("  %s max_dt_s: %s\n", name, err.c_str());
        OM_CHECK(ok_a && ok_b);
        OM_CHECK(same(a, b));    // the same parameter
        OM_CHECK(!same(a, def)); // and it took effect: every gyro sample refused
    }
    // other suffixes: request's acc_gate_m_s2 and mag_gate_rel, cgo's mag_tau as mag_tau_s
    {
        om_quat a, b;
        std::string err;
        OM_CHECK(run("request", "acc_gate_m_s2", "0.01", s, a, err) && run("request", "acc_gate", "0.01", s, b, err));
        OM_CHECK(same(a, b));
        OM_CHECK(run("request", "mag_gate_rel", "0.01", s, a, err) && run("request", "mag_gate", "0.01", s, b, err));
        OM_CHECK(same(a, b));
        OM_CHECK(run("cgo", "mag_tau", "1", s, a, err) && run("cgo", "mag_tau_s", "1", s, b, err));
        OM_CHECK(same(a, b));
    }
}

void test_stems_and_refusals()
{
    OM_CHECK(om::param_stem("max_dt_s") == "max_dt");
    OM_CHECK(om::param_stem("acc_gate_m_s2") == "acc_gate");
    OM_CHECK(om::param_stem("rest_gyro_rad_s") == "rest_gyro");
    OM_CHECK(om::param_stem("mag_dip_gate_rad") == "mag_dip_gate");
    OM_CHECK(om::param_stem("heading_min") == "heading_min");
    OM_CHECK(om::param_stem("_s") == "_s"); // never to an empty name

    // exact names first; a stem that two parameters share is ambiguous
    om_real x = 0, xs = 0, y = 0;
    std::vector<om::ParamDef> defs = {om::param_real("tau", &x, ""), om::param_real("tau_s", &xs, ""),
                                      om::param_real("gate_m_s2", &y, "")};
    om::FilterOptions o;
    std::string err;
    o.params = {{"tau", "1"}, {"tau_s", "2"}, {"gate", "3"}};
    OM_CHECK(om::apply_params(o, defs, err));
    OM_CHECK(x == 1 && xs == 2 && y == 3);
    o.params = {{"tau_rad", "4"}};
    OM_CHECK(!om::apply_params(o, defs, err) && err.find("ambiguous") != std::string::npos);
    o.params = {{"gat", "1"}};
    OM_CHECK(!om::apply_params(o, defs, err) && err.find("unknown parameter 'gat'") != std::string::npos);
    o.params = {{"gate_m_s2", "x"}};
    OM_CHECK(!om::apply_params(o, defs, err) && err.find("not a number") != std::string::npos);
}

}  // namespace

int main()
{
    OM_RUN(test_unit_suffix_may_be_given_or_left_off);
    OM_RUN(test_stems_and_refusals);
    OM_TEST_END("test_filter_params");
}
