// score.cpp - accuracy scores.
#include "common/score.hpp"

#include <cmath>

namespace om {

Scores score(const Log &log, const std::vector<om_quat> &est, om_frame est_frame, om_frame ref_frame, size_t skip)
{
    Scores s;
    double st = 0, sh = 0, si = 0, se = 0;
    size_t n = std::min(est.size(), log.size());
    for (size_t i = skip; i < n; i++) {
        if (!log.ref_valid[i]) continue;
        if (log.moving[i] == 0) continue;
        // compare in the reference's frame
        om_quat e = om_quat_from_ned(om_quat_to_ned(est[i], est_frame), ref_frame);
        om_broad_err b = om_metric_broad(e, log.ref[i]);
        double t = static_cast<double>(b.total_rad), h = static_cast<double>(b.heading_rad),
               in = static_cast<double>(b.inclination_rad);
        st += t * t;
        sh += h * h;
        si += in * in;
        se += static_cast<double>(om_metric_paper_eps(log.ref[i], e, nullptr));
        s.max_total_deg = std::max(s.max_total_deg, t * 180.0 / M_PI);
        s.rows++;
    }
    if (s.rows > 0) {
        double k = 180.0 / M_PI, n_ = static_cast<double>(s.rows);
        s.total_deg = std::sqrt(st / n_) * k;
        s.heading_deg = std::sqrt(sh / n_) * k;
        s.inclination_deg = std::sqrt(si / n_) * k;
        s.paper_eps_mean = se / n_;
    }
    return s;
}

om_frame guess_frame(const Log &log, const std::vector<om_quat> &est, om_frame ref_frame)
{
    double e_ned = 0, e_enu = 0;
    int used = 0;
    size_t n = std::min(est.size(), log.size());
    for (size_t i = 0; i < n && used < 500; i++) {
        if (!log.ref_valid[i]) continue;
        om_quat r_ned = om_quat_to_ned(log.ref[i], ref_frame);
        e_ned += static_cast<double>(om_metric_broad(est[i], r_ned).inclination_rad);
        om_quat r_enu = om_quat_from_ned(r_ned, OM_FRAME_ENU);
        e_enu += static_cast<double>(om_metric_broad(est[i], r_enu).inclination_rad);
        used++;
    }
    return e_enu < e_ned ? OM_FRAME_ENU : OM_FRAME_NED;
}

}  // namespace om
