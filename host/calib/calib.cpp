// calib.cpp - segmentation (rests from gyro/acc variance, turns between rests) and the batch
// solvers behind `openmotion calibrate acc|gyro|mag`.
#include "calib/calib.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>

namespace om {
namespace calib {

namespace {

bool has_ga(const om_imu_sample &s)
{
    return (s.has & OM_HAS_GYRO) && (s.has & OM_HAS_ACC) && om_v3_isfinite(s.gyro_rad_s) &&
           om_v3_isfinite(s.acc_m_s2);
}

double dd(om_real v) { return static_cast<double>(v); }

std::string fmt(const char *f, double a, double b = 0, double c = 0, double d = 0)
{
    char buf[256];
    std::snprintf(buf, sizeof buf, f, a, b, c, d);
    return buf;
}

double percentile(std::vector<double> v, double p)
{
    if (v.empty()) return 0;
    size_t k = static_cast<size_t>(p * static_cast<double>(v.size() - 1));
    std::nth_element(v.begin(), v.begin() + static_cast<long>(k), v.end());
    return v[k];
}

}  // namespace

std::vector<Segment> find_rests(const Log &log, const SegOptions &o, SegInfo *info)
{
    // rows with both sensors, their index in the log
    std::vector<size_t> idx;
    for (size_t i = 0; i < log.size(); i++)
        if (has_ga(log.samples[i])) idx.push_back(i);
    std::vector<Segment> out;
    if (info) *info = SegInfo();
    if (idx.size() < 4) return out;
    const size_t n = idx.size();
    double span = log.t[idx[n - 1]] - log.t[idx[0]];
    double rate = span > 0 ? static_cast<double>(n - 1) / span : 100.0;
    long hw = std::max(1L, std::lround(0.5 * o.window_s * rate));
    // prefix sums of the vectors and their squared norms: window std of a vector = sqrt(E|v|^2 - |Ev|^2)
    std::vector<double> pg(3 * (n + 1), 0.0), pa(3 * (n + 1), 0.0), pg2(n + 1, 0.0), pa2(n + 1, 0.0);
    for (size_t k = 0; k < n; k++) {
        const om_imu_sample &s = log.samples[idx[k]];
        double g[3] = {dd(s.gyro_rad_s.x), dd(s.gyro_rad_s.y), dd(s.gyro_rad_s.z)};
        double a[3] = {dd(s.acc_m_s2.x), dd(s.acc_m_s2.y), dd(s.acc_m_s2.z)};
        for (int j = 0; j < 3; j++) {
            pg[3 * (k + 1) + static_cast<size_t>(j)] = pg[3 * k + static_cast<size_t>(j)] + g[j];
            pa[3 * (k + 1) + static_cast<size_t>(j)] = pa[3 * k + static_cast<size_t>(j)] + a[j];
        }
        pg2[k + 1] = pg2[k] + g[0] * g[0] + g[1] * g[1] + g[2] * g[2];
        pa2[k + 1] = pa2[k] + a[0] * a[0] + a[1] * a[1] + a[2] * a[2];
    }
    std::vector<double> sg(n), sa(n), mg(n);
    for (size_t k = 0; k < n; k++) {
        size_t lo = static_cast<size_t>(std::max(0L, static_cast<long>(k) - hw));
        size_t hi = std::min(n, k + static_cast<size_t>(hw) + 1);
        double m = static_cast<double>(hi - lo), eg2 = (pg2[hi] - pg2[lo]) / m, ea2 = (pa2[hi] - pa2[lo]) / m;
        double g2 = 0, a2 = 0;
        for (size_t j = 0; j < 3; j++) {
            double gm = (pg[3 * hi + j] - pg[3 * lo + j]) / m, am = (pa[3 * hi + j] - pa[3 * lo + j]) / m;
            g2 += gm * gm;
            a2 += am * am;
        }
        sg[k] = std::sqrt(std::max(0.0, eg2 - g2));
        sa[k] = std::sqrt(std::max(0.0, ea2 - a2));
        mg[k] = std::sqrt(g2);
    }
    // automatic thresholds: 4 x the 5th percentile (the quietest windows are rests if the log
    // has any), bounded to [floor, cap]: caps 0.05 rad/s and 0.3 m/s^2 (a hand-held device
    // is never that quiet), floors 2e-3 rad/s and 0.01 m/s^2 (quantised sensors)
    double gt = o.gyro_std_max > 0 ? o.gyro_std_max : std::min(0.05, std::max(2e-3, 4 * percentile(sg, 0.05)));
    double at = o.acc_std_max > 0 ? o.acc_std_max : std::min(0.3, std::max(0.01, 4 * percentile(sa, 0.05)));
    if (info) {
        info->gyro_thr = gt;
        info->acc_thr = at;
        info->rows_used = n;
    }
    size_t k = 0;
    while (k < n) {
        if (!(sg[k] < gt && sa[k] < at && mg[k] < o.gyro_rate_max)) {
            k++;
            continue;
        }
        size_t j = k;
        while (j < n && sg[j] < gt && sa[j] < at && mg[j] < o.gyro_rate_max) j++;
        // trim half a window at each end (the window straddles the motion there)
        size_t a0 = k + static_cast<size_t>(hw), a1 = j > static_cast<size_t>(hw) ? j - static_cast<size_t>(hw) : 0;
        if (k == 0) a0 = 0;
        if (j == n) a1 = n;
        if (a1 > a0) {
            Segment s;
            s.i0 = idx[a0];
            s.i1 = idx[a1 - 1] + 1;
            s.t0 = log.t[s.i0];
            s.t1 = log.t[s.i1 - 1];
            if (s.t1 - s.t0 >= o.min_rest_s) out.push_back(s);
        }
        k = j;
    }
    return out;
}

om_vec3 rest_mean_gyro(const Log &log, const std::vector<Segment> &rests, double *total_s)
{
    double s[3] = {0, 0, 0}, n = 0, T = 0;
    for (const auto &r : rests) {
        for (size_t i = r.i0; i < r.i1; i++) {
            const om_imu_sample &x = log.samples[i];
            if (!has_ga(x)) continue;
            s[0] += dd(x.gyro_rad_s.x);
            s[1] += dd(x.gyro_rad_s.y);
            s[2] += dd(x.gyro_rad_s.z);
            n++;
        }
        T += r.t1 - r.t0;
    }
    if (total_s) *total_s = T;
    if (n == 0) return om_v3(0, 0, 0);
    return om_v3(static_cast<om_real>(s[0] / n), static_cast<om_real>(s[1] / n), static_cast<om_real>(s[2] / n));
}

std::vector<Turn> find_turns(const Log &log, const std::vector<Segment> &rests, om_vec3 bias, double turn_deg,
                             std::vector<std::string> &skipped)
{
    std::vector<Turn> out;
    for (size_t r = 0; r + 1 < rests.size(); r++) {
        // motion between the end of rest r and the start of rest r+1; each gyro sample holds
        // over the interval before it (t_{k-1}, t_k]
        size_t a = rests[r].i1 - 1, b = rests[r + 1].i0;
        double v[3] = {0, 0, 0}, T = 0, tp = log.t[a];
        for (size_t i = a + 1; i <= b && i < log.size(); i++) {
            const om_imu_sample &s = log.samples[i];
            if (!(s.has & OM_HAS_GYRO) || !om_v3_isfinite(s.gyro_rad_s)) continue;
            double dt = log.t[i] - tp;
            tp = log.t[i];
            v[0] += dd(s.gyro_rad_s.x) * dt;
            v[1] += dd(s.gyro_rad_s.y) * dt;
            v[2] += dd(s.gyro_rad_s.z) * dt;
            T += dt;
        }
        double w[3] = {v[0] - dd(bias.x) * T, v[1] - dd(bias.y) * T, v[2] - dd(bias.z) * T};
        int k = 0;
        for (int j = 1; j < 3; j++)
            if (std::fabs(w[j]) > std::fabs(w[k])) k = j;
        double ang = std::fabs(w[k]) * 180.0 / M_PI, off = 0;
        for (int j = 0; j < 3; j++)
            if (j != k) off = std::max(off, std::fabs(w[j]));
        bool dominant = off < 0.2 * std::fabs(w[k]);
        bool angle_ok = std::fabs(ang - turn_deg) < 0.25 * turn_deg;
        if (!dominant || !angle_ok) {
            skipped.push_back(fmt("motion at t=%.2f..%.2f s: ", log.t[a], log.t[b]) +
                              fmt("integrated rotation (%.1f, %.1f, %.1f) deg is ", w[0] * 180 / M_PI,
                                  w[1] * 180 / M_PI, w[2] * 180 / M_PI) +
                              (dominant ? fmt("not %.0f deg", turn_deg) : std::string("not about one axis")) +
                              "; not used as a turn");
            continue;
        }
        Turn t;
        t.t.integral_rad = om_v3(static_cast<om_real>(v[0]), static_cast<om_real>(v[1]), static_cast<om_real>(v[2]));
        t.t.duration_s = static_cast<om_real>(T);
        t.t.axis = k;
        t.t.sign = w[k] > 0 ? 1 : -1;
        t.t0 = log.t[a];
        t.t1 = log.t[b];
        t.angle_deg = ang;
        out.push_back(t);
    }
    return out;
}

// ---- accelerometer ----------------------------------------------------------------------------

bool calibrate_acc(const Log &log, const SegOptions &so, om_calib_sensor &cal, Json &entry,
                   std::vector<std::string> &report, std::string &err)
{
    SegInfo si;
    std::vector<Segment> rests = find_rests(log, so, &si);
    if (si.rows_used < 4) {
        err = "no rows with both gyroscope and accelerometer readings (need gx,gy,gz,ax,ay,az)";
        return false;
    }
    if (rests.empty()) {
        err = fmt("no rest found (no %.1f s stretch with gyro std < %.4f rad/s and acc std < %.3f m/s^2): "
                  "hold the device still in each pose",
                  so.min_rest_s, si.gyro_thr, si.acc_thr);
        return false;
    }
    std::vector<om_vec3> means;
    for (const auto &r : rests) {
        double s[3] = {0, 0, 0}, n = 0;
        for (size_t i = r.i0; i < r.i1; i++) {
            const om_imu_sample &x = log.samples[i];
            if (!has_ga(x)) continue;
            s[0] += dd(x.acc_m_s2.x);
            s[1] += dd(x.acc_m_s2.y);
            s[2] += dd(x.acc_m_s2.z);
            n++;
        }
        means.push_back(om_v3(static_cast<om_real>(s[0] / n), static_cast<om_real>(s[1] / n),
                              static_cast<om_real>(s[2] / n)));
    }
    // distinct orientations: rests whose mean directions differ by > 10 deg
    std::vector<om_vec3> distinct;
    for (const auto &m : means) {
        bool dup = false;
        for (const auto &d : distinct) {
            double c = dd(om_v3_dot(m, d)) / (dd(om_v3_norm(m)) * dd(om_v3_norm(d)));
            if (c > std::cos(10.0 * M_PI / 180.0)) dup = true;
        }
        if (!dup) distinct.push_back(m);
    }
    report.push_back(fmt("acc: %.0f rests found (gyro std < %.4f rad/s, acc std < %.3f m/s^2), %.0f distinct orientations",
                         static_cast<double>(rests.size()), si.gyro_thr, si.acc_thr,
                         static_cast<double>(distinct.size())));
    if (distinct.size() < 6) {
        err = fmt("too few poses: %.0f distinct orientations at rest (of %.0f rests), need at least 6 "
                  "(e.g. each axis up and down, a few seconds still in each)",
                  static_cast<double>(distinct.size()), static_cast<double>(rests.size()));
        return false;
    }
    om_acccal_result r;
    om_status st = om_acccal_solve(nullptr, means.data(), means.size(), &r);
    if (st != OM_OK) {
        err = std::string("acc fit failed: ") + om_status_str(st) +
              (st == OM_E_DEGENERATE ? " (the poses do not determine bias and scale: use orientations spread over "
                                       "the sphere, each axis up and down)"
                                     : "");
        return false;
    }
    cal = r.cal;
    static const char *pn[9] = {"bx", "by", "bz", "Kxx", "Kyy", "Kzz", "Kxy", "Kxz", "Kyz"};
    Json und = Json::array();
    std::string unds;
    for (int j = 0; j < 9; j++)
        if (r.undetermined & (1u << j)) {
            und.arr.push_back(Json::string(pn[j]));
            unds += std::string(unds.empty() ? "" : " ") + pn[j];
        }
    const char *model = r.model == OM_ACCCAL_SYM ? "symmetric" : r.model == OM_ACCCAL_DIAG ? "diagonal" : "gain";
    entry = cal_entry(cal);
    entry.set("model", Json::string(model));
    entry.set("n_poses", Json::number(r.n_poses));
    entry.set("distinct_poses", Json::number(static_cast<double>(distinct.size())));
    entry.set("residual_rms_m_s2", Json::number(dd(r.residual_rms_m_s2)));
    entry.set("residual_max_m_s2", Json::number(dd(r.residual_max_m_s2)));
    entry.set("cond", Json::number(dd(r.cond)));
    entry.set("undetermined", und);
    entry.set("g_m_s2", Json::number(dd(OM_GRAVITY_M_S2)));
    entry.set("note", Json::string("K symmetric: a rotation of the accelerometer axes (misalignment, rotation "
                                   "about gravity) is not observable from |a|"));
    report.push_back(std::string("acc: model ") + model +
                    fmt(", %.0f poses, residual |a|-g rms %.4f m/s^2 (max %.4f), cond %.3g", r.n_poses,
                        dd(r.residual_rms_m_s2), dd(r.residual_max_m_s2), dd(r.cond)));
    report.push_back(fmt("acc: b = (%.5f, %.5f, %.5f) m/s^2", dd(cal.b[0]), dd(cal.b[1]), dd(cal.b[2])));
    report.push_back(std::string("acc: not determined by these poses: ") + (unds.empty() ? "none" : unds) +
                     "; never observable: rotation of the axes (misalignment)");
    if (r.dof == 0)
        report.push_back("acc: warning: exactly determined (as many poses as parameters): the fit cannot be checked");
    return true;
}

// ---- gyroscope -------------------------------------------------------------------------------

bool calibrate_gyro(const Log &log, const SegOptions &so, double turn_deg, om_calib_sensor &cal, Json &entry,
                    std::vector<std::string> &report, std::string &err)
{
    if (!(turn_deg > 0) || !std::isfinite(turn_deg)) {
        err = "--turn-deg must be a positive number of degrees";
        return false;
    }
    SegInfo si;
    std::vector<Segment> rests = find_rests(log, so, &si);
    if (si.rows_used < 4) {
        err = "no rows with both gyroscope and accelerometer readings (need gx,gy,gz,ax,ay,az)";
        return false;
    }
    if (rests.empty()) {
        err = fmt("no rest found (no %.1f s stretch with gyro std < %.4f rad/s and acc std < %.3f m/s^2): the "
                  "procedure starts with a rest of 5 s or more and has rests between the turns",
                  so.min_rest_s, si.gyro_thr, si.acc_thr);
        return false;
    }
    double rest_s = 0;
    om_vec3 bias = rest_mean_gyro(log, rests, &rest_s);
    std::vector<std::string> skipped;
    std::vector<Turn> turns = find_turns(log, rests, bias, turn_deg, skipped);
    for (const auto &s : skipped) report.push_back("gyro: " + s);
    report.push_back(fmt("gyro: %.0f rests (%.1f s in all), %.0f turns of ~%.0f deg found", static_cast<double>(rests.size()),
                         rest_s, static_cast<double>(turns.size()), turn_deg));
    if (rests.front().t1 - rests.front().t0 < 5.0)
        report.push_back(fmt("gyro: warning: the first rest lasts %.1f s (the procedure asks for >= 5 s)",
                             rests.front().t1 - rests.front().t0));
    std::vector<om_gyrocal_turn> tv;
    for (const auto &t : turns) tv.push_back(t.t);
    om_gyrocal_result r;
    om_status st = om_gyrocal_solve(tv.data(), tv.size(), bias, static_cast<om_real>(turn_deg * M_PI / 180.0), &r);
    if (st == OM_E_NODATA) {
        static const char *nm[6] = {"+x", "-x", "+y", "-y", "+z", "-z"};
        std::string miss;
        for (int j = 0; j < 6; j++)
            if (r.missing & (1u << j)) miss += std::string(miss.empty() ? "" : " ") + nm[j];
        err = "too few turns: no turn found about " + miss + fmt(" (%.0f turns found; the procedure is a full "
                                                                 "turn about each of +x -x +y -y +z -z, rests between)",
                                                                 static_cast<double>(turns.size()));
        return false;
    }
    if (st != OM_OK) {
        err = std::string("gyro fit failed: ") + om_status_str(st) +
              (st == OM_E_DEGENERATE ? " (the turns do not separate the three axes)" : "");
        return false;
    }
    cal = r.cal;
    entry = cal_entry(cal);
    double sc[3] = {dd(r.scale[0]), dd(r.scale[1]), dd(r.scale[2])}, mis[3][3];
    for (int i = 0; i < 3; i++)
        for (int j = 0; j < 3; j++) mis[i][j] = dd(r.misalign_rad[i][j]);
    entry.set("scale", Json::vec3(sc));
    entry.set("misalign_rad", Json::mat3(mis));
    entry.set("residual_rad", Json::number(dd(r.residual_rad)));
    entry.set("n_turns", Json::number(static_cast<double>(turns.size())));
    entry.set("rest_s", Json::number(rest_s));
    entry.set("turn_deg", Json::number(turn_deg));
    report.push_back(fmt("gyro: scale factors (%.5f, %.5f, %.5f), turn residual %.5f rad", sc[0], sc[1], sc[2],
                         dd(r.residual_rad)));
    report.push_back(fmt("gyro: b = (%.6f, %.6f, %.6f) rad/s", dd(cal.b[0]), dd(cal.b[1]), dd(cal.b[2])));
    return true;
}

// ---- magnetometer ----------------------------------------------------------------------------

bool calibrate_mag(const Log &log, double field, om_calib_sensor &cal, Json &entry, std::vector<std::string> &report,
                   std::string &err)
{
    if (!log.has_mag_cols) {
        err = "the log has no mx,my,mz columns";
        return false;
    }
    std::vector<om_vec3> raw;
    size_t nan_rows = 0;
    for (const auto &s : log.samples) {
        if (!(s.has & OM_HAS_MAG)) continue;
        if (!om_v3_isfinite(s.mag_ut)) {
            nan_rows++;
            continue;
        }
        raw.push_back(s.mag_ut);
    }
    if (raw.size() < 12) {
        err = fmt("too few magnetometer readings: %.0f (need at least 12, and many orientations)",
                  static_cast<double>(raw.size()));
        return false;
    }
    MagRefResult r;
    int st = magcal_ref(raw, field, 0.1, 100, r);
    if (st == OM_E_DEGENERATE) {
        err = fmt("degenerate magnetometer cloud (spread ratio %.3f < 0.1: the readings lie near a plane, e.g. "
                  "turns about one axis only); turn the device through many orientations",
                  r.spread_ratio);
        return false;
    }
    if (st != OM_OK) {
        err = std::string("mag fit failed: ") + om_status_str(static_cast<om_status>(st)) +
              " (the least-squares quadric is not an ellipsoid: too little orientation coverage or disturbances)";
        return false;
    }
    if (!r.converged) {
        err = fmt("the maximum-likelihood refinement did not converge in %.0f iterations (%.0f gradient "
                  "steps: the likelihood is not locally convex): the readings do not fit one ellipsoid "
                  "(magnetic disturbances, or too little rotation)",
                  r.iterations, r.gradient_steps);
        return false;
    }
    // orientation coverage: the corrected directions in a 6 x 4 x 4 cube map (as om_magonline)
    std::vector<char> cells(96, 0);
    for (const om_vec3 &v : raw) {
        double d[3] = {dd(v.x) - r.b[0], dd(v.y) - r.b[1], dd(v.z) - r.b[2]}, y[3];
        for (int i = 0; i < 3; i++) y[i] = r.K[i][0] * d[0] + r.K[i][1] * d[1] + r.K[i][2] * d[2];
        int a = 0;
        for (int i = 1; i < 3; i++)
            if (std::fabs(y[i]) > std::fabs(y[a])) a = i;
        double m = std::fabs(y[a]);
        if (!(m > 0)) continue;
        int face = 2 * a + (y[a] < 0 ? 1 : 0);
        int i1 = std::min(3, std::max(0, static_cast<int>(std::floor((y[(a + 1) % 3] / m + 1) * 2))));
        int i2 = std::min(3, std::max(0, static_cast<int>(std::floor((y[(a + 2) % 3] / m + 1) * 2))));
        cells[static_cast<size_t>((face * 4 + i1) * 4 + i2)] = 1;
    }
    double coverage = 0;
    for (char c : cells) coverage += c;
    coverage /= 96.0;
    // the log's unit is uT (log format): |corrected| at the sensor's mean gain must be the
    // earth's field (22-67 uT anywhere) within the plausible gain error of a magnetometer
    if (field <= 0 && (r.field < 15.0 || r.field > 150.0)) {
        err = fmt("the fitted field magnitude %.1f uT is not the earth's (22-67 uT): the readings cover "
                  "too few orientations (%.0f %% of the sphere) to determine the ellipsoid; rotate the "
                  "device through many orientations",
                  r.field, 100 * coverage);
        return false;
    }
    for (int i = 0; i < 3; i++) {
        cal.b[i] = static_cast<om_real>(r.b[i]);
        for (int j = 0; j < 3; j++) cal.K[i][j] = static_cast<om_real>(r.K[i][j]);
    }
    entry = cal_entry(cal);
    entry.set("coverage", Json::number(coverage));
    entry.set("field", Json::number(r.field));
    entry.set("residual_rms", Json::number(r.residual_rms));
    entry.set("residual_rel", Json::number(r.residual_rms / r.field));
    entry.set("residual_twostep", Json::number(r.residual_twostep));
    entry.set("spread_ratio", Json::number(r.spread_ratio));
    entry.set("cond", Json::number(r.cond));
    entry.set("iterations", Json::number(r.iterations));
    entry.set("newton_steps", Json::number(r.newton_steps));
    entry.set("gradient_steps", Json::number(r.gradient_steps));
    entry.set("n_samples", Json::number(static_cast<double>(r.n_used)));
    entry.set("method", Json::string("TWOSTEP (centred LS ellipsoid) + maximum likelihood (Newton/Armijo)"));
    report.push_back(fmt("mag: %.0f readings (%.0f non-finite skipped), spread ratio %.3f",
                         static_cast<double>(r.n_used), static_cast<double>(nan_rows), r.spread_ratio));
    report.push_back(fmt("mag: TWOSTEP residual %.4f, ML residual %.4f (rms of |corrected| - %.4f, log units)",
                         r.residual_twostep, r.residual_rms, r.field));
    report.push_back(fmt("mag: ML %.0f iterations (%.0f Newton, %.0f gradient)", r.iterations, r.newton_steps,
                         r.gradient_steps) +
                     (r.converged ? "" : ", NOT converged"));
    report.push_back(fmt("mag: b = (%.4f, %.4f, %.4f), orientation coverage %.0f %% of the sphere", r.b[0], r.b[1],
                         r.b[2], 100 * coverage));
    if (coverage < 0.3)
        report.push_back("mag: warning: less than 30 % of the sphere covered: soft iron is poorly determined");
    return true;
}

}  // namespace calib
}  // namespace om
