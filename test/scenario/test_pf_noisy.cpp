// test_pf_noisy.cpp - the particle filter on noisy, biased simulated IMUs (the simulator's
// "strong" preset: gyro bias b0 std 0.03 rad/s, bias random walk 2e-4, 1 % scale errors,
// 0.01 rad/s noise per sample; and "consumer"), defaults, N = OM_PF_DEFAULT_N, 100 Hz, 60 s.
//
// What it pins: the tilt/bias cloud must not collapse. With one small Liu-West bandwidth
// (h = 0.2 everywhere, the code before roughen_tilt_h) the bias cloud shrank within seconds to
// ~1e-4 rad/s around a value 0.03 rad/s from the truth and the attitude cloud to ~0.25 deg, so the
// gravity evidence could not pull the estimate back (inclination errors of 10-17 deg while the
// MEKF stayed at 2 deg). The split kernel (Silverman's bandwidth in the tilt plane) fixes most of
// it.
//
// The cloud's path is chaotic (a change of the last bit moves single runs as much as a seed),
// so the statistic is the MEAN whole-run total-angle RMSE over 16 runs: strong preset,
// trajectories smooth/fast/mixed/magdist x simulator seeds 1, 3 x filter seeds 1, 2.
// Measured (float, 2026-12-13, this file's statistic): before the split kernel 16.50 deg, after
// 8.06 deg (MEKF on the same runs 3.96); on main, with the noise-aware magnetometer gates of
// om_attobs as well, 9.36 deg (a new chaotic path: the same kernel); with the held-rate
// integration error in the process noise 8.45 deg; 6.57 by 2026-12-14 (the low-pass started as a
// running mean), 7.50 with the heading-only magnetometer likelihood (a new chaotic path: on 96
// other runs, 60 s at 286 Hz, strong preset 6.61 -> 6.22 deg, consumer 2.17 -> 2.15). Bound 12 deg = 1.5x the measured value, about midway:
// the old behaviour fails it, and so does a regression that loses half the gain (single runs
// range 2-14 deg, so a new chaotic path moves the 16-run mean by ~1 deg).
// A second check on the consumer preset (mixed, magdist x sim seeds 1, 2 x filter seeds 1, 2) is
// a regression bound only: measured before 3.45, after 2.72 deg (MEKF 1.75; on main with the
// noise-aware gates 2.75, with the held-rate integration error 2.66, 2.03 by 2026-12-14, 2.26 with
// the heading-only magnetometer likelihood); bound 3.6 (the
// 8-run mean is noisier: single runs 1.8-4.0 deg).
// Float build only (the Monte-Carlo path differs between builds); ~5 s.
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <string>

#include "filters/filter.hpp"
#include "sim/sim.hpp"
#include "sim_rmse.hpp"
#include "om_test.h"

namespace {

double mean_rmse(const char *preset, const char *const *traj, int ntraj, const int *seeds, int nseeds, bool &ok)
{
    double sum = 0;
    int runs = 0;
    ok = true;
    for (int t = 0; t < ntraj; t++) {
        for (int s = 0; s < nseeds; s++) {
            om::sim::Config c;
            c.preset = preset;
            c.trajectory = traj[t];
            c.seconds = 60.0;
            c.rate_hz = 100.0;
            c.seed = static_cast<uint64_t>(seeds[s]);
            om::sim::Output o;
            std::string err;
            if (!om::sim::simulate(c, o, err)) {
                std::printf("  sim failed: %s\n", err.c_str());
                ok = false;
                return 0;
            }
            for (int fs = 1; fs <= 2; fs++) {
                bool rok = false;
                om::FilterOptions opt;
                opt.params.emplace_back("seed", std::to_string(fs));
                double r = rmse_deg("pf", o, opt, 0.0, rok);
                ok = ok && rok;
                std::printf("  %-8s %-8s sim seed %d filter seed %d: %6.2f deg\n", preset, traj[t], seeds[s], fs, r);
                sum += r;
                runs++;
            }
        }
    }
    return runs > 0 ? sum / runs : 0.0;
}

void test_pf_noisy_strong_preset_cloud_follows_gravity()
{
    const char *real = std::getenv("OM_REAL");
    if (real != nullptr && std::strcmp(real, "float") != 0) OM_SKIP("float build only (Monte-Carlo path)");
    const char *traj[] = {"smooth", "fast", "mixed", "magdist"};
    const int seeds[] = {1, 3};
    bool ok = false;
    double m = mean_rmse("strong", traj, 4, seeds, 2, ok);
    std::printf("  strong: mean whole-run RMSE %.2f deg over 16 runs (measured 7.50; before the split kernel 16.50)\n", m);
    OM_CHECK(ok);
    OM_CHECK_LE(m, 12.0);
}

void test_pf_noisy_consumer_preset_regression_bound()
{
    const char *real = std::getenv("OM_REAL");
    if (real != nullptr && std::strcmp(real, "float") != 0) OM_SKIP("float build only (Monte-Carlo path)");
    const char *traj[] = {"mixed", "magdist"};
    const int seeds[] = {1, 2};
    bool ok = false;
    double m = mean_rmse("consumer", traj, 2, seeds, 2, ok);
    std::printf("  consumer: mean whole-run RMSE %.2f deg over 8 runs (measured 2.26; before 3.45)\n", m);
    OM_CHECK(ok);
    OM_CHECK_LE(m, 3.6);
}

}  // namespace

int main()
{
    OM_RUN(test_pf_noisy_strong_preset_cloud_follows_gravity);
    OM_RUN(test_pf_noisy_consumer_preset_regression_bound);
    OM_TEST_END("test_pf_noisy");
}
