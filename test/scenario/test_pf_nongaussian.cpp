// test_pf_nongaussian.cpp - what the particle filter is for, measured: the simulator's
// heavy-tailed magnetic-disturbance trajectory ("magheavy": Student-t(2) field bursts ~60 % of the
// time), consumer preset, 285.714 Hz, fixed seeds, particle filter vs MEKF, each with its
// defaults plus, for the PF, the heavy-tailed heading likelihood (1 - eps) N + eps U (eps = 0.3),
// the non-Gaussian noise model a particle filter can use and a Kalman filter cannot.
//
// Measured (float, 2026-12-13, RMSE after the first 10 s, seeds 1/2/3): pf 4.01/3.41/2.05 (mean
// 3.16), pf+mixture 5.27/2.13/2.36 (3.25), mekf 3.04/1.64/1.26 (1.98) deg. The PF does NOT beat the
// MEKF here (ratio 1.6): its defaults are tuned for BROAD's correlated errors (weak, slow
// corrections), and the MEKF's gates already reject most bursts. The bounds pin the measured PF
// error (x 1.3 + 0.3 deg; x 2 for the one-seed, 30 s quick run) so a regression shows.
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>

#include "common/score.hpp"
#include "filters/filter.hpp"
#include "sim/sim.hpp"
#include "om_test.h"

namespace {

const double PF_MEAN = 3.16, PFM_MEAN = 3.25;  // measured means over seeds 1-3, 60 s, float

double rmse_deg(const char *name, const om::sim::Output &o, bool mixture, bool &ok)
{
    const om::FilterInfo *fi = om::find_filter(name);
    ok = fi != nullptr;
    if (!ok) return 0;
    om::FilterOptions opt;
    opt.frame = OM_FRAME_NED;
    if (mixture) opt.params.emplace_back("mag_outlier_prob", "0.3");
    std::string err;
    auto f = fi->make(opt, err);
    ok = f != nullptr;
    if (!ok) return 0;
    double s2 = 0;
    long n = 0;
    for (size_t k = 0; k < o.samples.size(); k++) {
        om_status st = f->update(o.samples[k]);
        (void)st;
        om_quat q = f->quat();
        if (!om_quat_isfinite(q)) ok = false;
        if (o.t[k] < 10.0) continue;  // after convergence from the first sample
        double e = static_cast<double>(om_quat_angle(q, o.truth_ned[k]));
        s2 += e * e;
        n++;
    }
    return n > 0 ? std::sqrt(s2 / static_cast<double>(n)) * 180.0 / M_PI : 0;
}

void test_pf_vs_mekf_heavy_tailed_magnetic_disturbances()
{
    if (om::find_filter("mekf") == nullptr) OM_SKIP("no mekf filter registered");
    const char *real = std::getenv("OM_REAL");
    bool quick = std::getenv("OM_TEST_QUICK") != nullptr;
    if (real != nullptr && std::strcmp(real, "float") != 0) quick = true;
    const int seeds = quick ? 1 : 3;
    double spf = 0, spfm = 0, smekf = 0;
    for (int sd = 1; sd <= seeds; sd++) {
        om::sim::Config c;
        c.preset = "consumer";
        c.trajectory = "magheavy";
        c.seconds = quick ? 30.0 : 60.0;
        c.rate_hz = 285.714;
        c.seed = static_cast<uint64_t>(sd);
        om::sim::Output o;
        std::string err;
        OM_CHECK(om::sim::simulate(c, o, err));
        bool ok1, ok2, ok3;
        double pf = rmse_deg("pf", o, false, ok1), pfm = rmse_deg("pf", o, true, ok2),
               mk = rmse_deg("mekf", o, false, ok3);
        OM_CHECK(ok1 && ok2 && ok3);
        std::printf("  seed %d: RMSE after 10 s: pf %.2f deg, pf+mixture %.2f deg, mekf %.2f deg\n", sd, pf, pfm, mk);
        spf += pf;
        spfm += pfm;
        smekf += mk;
    }
    spf /= seeds;
    spfm /= seeds;
    smekf /= seeds;
    std::printf("  mean: pf %.2f, pf+mixture %.2f, mekf %.2f deg; pf+mixture / mekf = %.2f\n", spf, spfm, smekf,
                spfm / smekf);
    /* regression bounds on the measured means (see the header comment) */
    const double k = quick ? 2.0 : 1.3;
    OM_CHECK_LE(spf, k * PF_MEAN + 0.3);
    OM_CHECK_LE(spfm, k * PFM_MEAN + 0.3);
}

}  // namespace

int main()
{
    OM_RUN(test_pf_vs_mekf_heavy_tailed_magnetic_disturbances);
    OM_TEST_END("test_pf_nongaussian");
}
