// test_pf_nongaussian.cpp - what the particle filter is for, measured against the MEKF on two
// simulated non-Gaussian problems (consumer preset, 285.714 Hz, fixed seeds, defaults).
//
// 1. Multi-modal prior (the win). The initial heading is known only up to a 4-fold symmetry (a
//    module that can be mounted in four orientations about the vertical): the start is
//    R_z(90 deg r) (x) q_true(0), r = 0..3, on the smooth trajectory. The PF is given the four
//    modes (FilterOptions::q0_yaw_modes = 4 -> om_pf_set_modes) and its first readings select the
//    right one; the MEKF, whose Gaussian prior has one mode, starts at the given attitude and must
//    converge from 90/180/270 deg. Scored by the RMSE of the total angle over the whole run (the
//    error a user sees), mean over the runs. `openmotion mc --scenario heading-modes` is the same
//    experiment with the paper's scores.
// 2. Heavy-tailed magnetic bursts ("magheavy": Student-t(2) field bursts ~60 % of the time): the
//    PF, even with its heavy-tailed heading likelihood (1 - eps) N + eps U, does NOT beat the MEKF
//    (whose gates reject most bursts): pinned as a regression bound only.
//
// Measured (float, 2026-12-13, with the split Liu-West kernel, roughen_tilt_h): multi-modal: pf
// 2.16 vs mekf 7.08 deg whole-run RMSE (mean of 12 runs; pf better by 4.93 deg, 3.3x; before it:
// pf 3.39 vs 7.13); magheavy: pf 2.27, pf+mixture 2.32, mekf 1.82 deg (pf loses; before: 3.16,
// 3.25, 1.86); on main with the noise-aware magnetometer gates: magheavy pf 1.99, pf+mixture
// 2.21, mekf 1.82, multi-modal unchanged; by 2026-12-14 (low-pass started as a running mean)
// multi-modal pf 1.98 vs mekf 7.10, magheavy pf 1.88, pf+mixture 1.93, mekf 1.83; with the
// heading-only magnetometer likelihood (no tilt information from the field) multi-modal pf 1.68,
// magheavy pf 1.62 (now under the MEKF's 1.83), pf+mixture 2.21.
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>

#include "common/score.hpp"
#include "filters/filter.hpp"
#include "sim/sim.hpp"
#include "sim_rmse.hpp"
#include "om_test.h"

namespace {

const double PF_MEAN = 2.27, PFM_MEAN = 2.32;  // magheavy: measured means over seeds 1-3, 60 s, float

bool quick_mode()
{
    const char *real = std::getenv("OM_REAL");
    bool quick = std::getenv("OM_TEST_QUICK") != nullptr;
    return quick || (real != nullptr && std::strcmp(real, "float") != 0);
}

void test_pf_beats_mekf_with_multimodal_heading_prior()
{
    if (om::find_filter("mekf") == nullptr) OM_SKIP("no mekf filter registered");
    const bool quick = quick_mode();
    const int seeds = quick ? 1 : 3;
    double spf = 0, smk = 0;
    int runs = 0;
    for (int sd = 1; sd <= seeds; sd++) {
        om::sim::Config c;
        c.preset = "consumer";
        c.trajectory = "smooth";
        c.seconds = quick ? 30.0 : 60.0;
        c.rate_hz = 285.714;
        c.seed = static_cast<uint64_t>(sd);
        om::sim::Output o;
        std::string err;
        OM_CHECK(om::sim::simulate(c, o, err));
        for (int r = 0; r < 4; r++) {
            om::FilterOptions opt;
            opt.frame = OM_FRAME_NED;
            opt.has_q0 = true;
            opt.q0 = om_quat_normalize(
                om_quat_mul(om_quat_from_rotvec(om_v3(0, 0, static_cast<om_real>(r * M_PI / 2))), o.truth_ned[0]));
            opt.q0_yaw_modes = 4;
            bool ok1, ok2;
            double pf1 = 0, mk1 = 0;
            double pf = rmse_deg("pf", o, opt, 0.0, ok1, &pf1), mk = rmse_deg("mekf", o, opt, 0.0, ok2, &mk1);
            OM_CHECK(ok1 && ok2);
            std::printf("  seed %d, start off by %3d deg: RMSE whole run pf %6.2f, mekf %6.2f deg; at 1 s pf %6.2f, "
                        "mekf %6.2f deg\n",
                        sd, 90 * r, pf, mk, pf1, mk1);
            /* the mode is found from the first readings: at 1 s the PF is within its steady error
               (measured 0.7-7.6 deg at 1 s, 1-5.4 deg RMSE) plus margin, whichever mode is true; the
               MEKF is then still 21-51 deg off unless r = 0 */
            OM_CHECK_LE(pf1, 15.0);
            spf += pf;
            smk += mk;
            runs++;
        }
    }
    spf /= runs;
    smk /= runs;
    std::printf("  mean over %d runs: pf %.2f deg, mekf %.2f deg: pf better by %.2f deg (mekf / pf = %.2f)\n", runs, spf,
                smk, smk - spf, smk / spf);
    /* the claim: the PF beats the MEKF here. Measured (float, seeds 1-3 x r 0-3, 60 s): pf 2.16, mekf
       7.08 deg (ratio 0.31; before the split kernel pf 3.39, ratio 0.48, pf better in 9 of 12 runs,
       worse only when the start is right, r = 0).
       Bound pf <= 0.7 mekf: the PF's per-run RMSE spreads 1.1-5.4 deg (std ~1.5), so its mean over 12
       runs has a std ~0.45 deg and the bound (5.0 deg) leaves ~3.5 std; the quick run (one seed,
       30 s) weighs the MEKF's transient more, so its ratio is smaller still. */
    OM_CHECK_LE(spf, 0.7 * smk);
}

void test_pf_vs_mekf_heavy_tailed_magnetic_disturbances()
{
    if (om::find_filter("mekf") == nullptr) OM_SKIP("no mekf filter registered");
    const bool quick = quick_mode();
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
        om::FilterOptions opt, optm;
        opt.frame = optm.frame = OM_FRAME_NED;
        optm.params.emplace_back("mag_outlier_prob", "0.3");
        bool ok1, ok2, ok3;
        double pf = rmse_deg("pf", o, opt, 10.0, ok1), pfm = rmse_deg("pf", o, optm, 10.0, ok2),
               mk = rmse_deg("mekf", o, opt, 10.0, ok3);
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
    /* regression bounds on the measured means (x 1.3 + 0.3 deg; x 2.8 for the one-seed 30 s quick
       run, i.e. the quick bound of 6.6 deg it had before the means dropped, not re-measured) */
    const double k = quick ? 2.8 : 1.3;
    OM_CHECK_LE(spf, k * PF_MEAN + 0.3);
    OM_CHECK_LE(spfm, k * PFM_MEAN + 0.3);
}

}  // namespace

int main()
{
    OM_RUN(test_pf_beats_mekf_with_multimodal_heading_prior);
    OM_RUN(test_pf_vs_mekf_heavy_tailed_magnetic_disturbances);
    OM_TEST_END("test_pf_nongaussian");
}
