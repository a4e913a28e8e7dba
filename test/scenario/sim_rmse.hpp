// sim_rmse.hpp - the accuracy measure shared by the simulator-driven filter tests: run a
// registered filter over a simulated run and take the RMSE of its total attitude error against
// the truth (every sample from t_from on, not only the moving rows).
#pragma once
#include <cmath>
#include <string>

#include "filters/filter.hpp"
#include "sim/sim.hpp"

// RMSE (deg) of the total angle from t >= t_from; err1 = the error at t = 1 s
inline double rmse_deg(const char *name, const om::sim::Output &o, const om::FilterOptions &opt, double t_from, bool &ok,
                double *err1 = nullptr)
{
    const om::FilterInfo *fi = om::find_filter(name);
    ok = fi != nullptr;
    if (!ok) return 0;
    std::string err;
    auto f = fi->make(opt, err);
    ok = f != nullptr;
    if (!ok) return 0;
    double s2 = 0;
    long n = 0;
    bool got1 = false;
    for (size_t k = 0; k < o.samples.size(); k++) {
        om_status st = f->update(o.samples[k]);
        (void)st;
        om_quat q = f->quat();
        if (!om_quat_isfinite(q)) ok = false;
        double e = static_cast<double>(om_quat_angle(q, o.truth_ned[k]));
        if (err1 && !got1 && o.t[k] >= 1.0) {
            *err1 = e * 180.0 / M_PI;
            got1 = true;
        }
        if (o.t[k] < t_from) continue;
        s2 += e * e;
        n++;
    }
    return n > 0 ? std::sqrt(s2 / static_cast<double>(n)) * 180.0 / M_PI : 0;
}
