// pcrb.hpp - posterior Cramer-Rao bound (Tichavsky, Muravchik & Nehorai 1998) of the
// attitude + gyro-bias model along a known true trajectory, in Eigen double.
//
// Model (the MEKF's, om_mekf.h, plus optional accelerometer/magnetometer bias random walks as
// the simulator's Table 1 preset has them): error state x = [dtheta; db; (db_a; db_m)],
// x_{k+1} = Phi_k x_k + w_k with Phi_k, Q_k of Farrenkopf's gyro model at the TRUE rate;
// measurements linear in x with additive Gaussian noise (method: top of pcrb.cpp). For such a model the PCRB information recursion
//     J_{k+1} = D22 - D21 (J_k + D11)^-1 D12 = (Q + Phi J_k^-1 Phi^T)^-1 + H^T R^-1 H
// is the Riccati recursion evaluated along the truth, so the bound is computed in
// covariance (Joseph) form: Pb_{k+1} = J_{k+1}^-1. Two measurement sets:
//  - Heading: gravity direction from the accelerometer (3-vector, R = (sigma_a/g)^2 I) and
//    the magnetometer as a heading only (R = sigma_m^2/|B_h|^2) - the information the
//    heading-only MEKF is built to use (a disturbed field must not tilt it);
//  - Full: the magnetometer as a 3-vector too (R = (sigma_m/|B|)^2 I) - what the raw
//    sensors carry; a filter that ignores the field's tilt information cannot reach it.
#pragma once
#include <vector>

#include "sim/sim.hpp"

namespace om {
namespace ref {

struct PcrbModel {
    double sigma_v = 0, sigma_u = 0;  // gyro ARW rad/s/sqrt(Hz), RRW rad/s^2/sqrt(Hz)
    double sigma_acc = 0;             // accelerometer per-sample std, m/s^2
    double sigma_mag = 0;             // magnetometer per-sample std, uT
    double gravity = 9.80665;
    double p0_att_rad = 0.1, p0_bias_rad_s = 0.01;  // prior std per axis
    // accelerometer / magnetometer bias: random walk (unit/sqrt(s), the simulator's bias_rw)
    // and prior std (bias0_std); 0 = no such bias. Raw-vector measurement models; the
    // heading-only magnetometer model ignores a magnetometer bias.
    double acc_bias_rw = 0, mag_bias_rw = 0, acc_bias0 = 0, mag_bias0 = 0;
    bool use_mag = true;
    bool full_mag = false;            // false: heading-only magnetometer (see above)
};

// Per sample: sqrt(trace of the attitude block of the bound), rad (RMS total-angle error
// bound); and the bias block's sqrt(trace), rad/s. Returns false on a bad input.
bool pcrb(const om::sim::Output &truth, const PcrbModel &m, std::vector<double> &att_rms_rad,
          std::vector<double> *bias_rms_rad_s = nullptr);

// Monte-Carlo check used by tests and `openmotion mc`: runs the MEKF (paper configuration:
// raw accelerometer, no gates/rest updates, noise figures from `m`) on `runs` simulations
// of `cfg` (seeds cfg.seed, cfg.seed+1, ...), and compares its RMS attitude error over the
// second half of each run (steady state) with the PCRB over the same samples. With
// m.full_mag the MEKF uses its vector magnetometer model (mag_vector) and the simulation's
// known field, and ratio = mekf_rms / pcrb_full_rms (the bound of the raw sensors; 1.0 =
// efficient); otherwise the heading-only MEKF and ratio = mekf_rms / pcrb_rms, where the
// heading-information model is NOT a bound: it treats the levelled heading as a measurement
// independent of tilt, i.e. it claims information about rotations about the field that a
// magnetometer does not have (its information d d^T |B_h|^2/s^2 exceeds the field's
// (I - b b^T) |B|^2/s^2 along b).
// ratio_se: Monte-Carlo standard error of ratio, from the spread of the per-run mean-square
// errors (delta method on the ratio of sums: SE(rho) = sqrt(sum (x_r - rho y_r)^2 / (N (N-1))) / y-bar
// with x_r, y_r the run's mean-square error and mean bound, rho = sum x / sum y, and
// SE(ratio) = SE(rho) / (2 sqrt(rho))); 0 with fewer than 2 runs. mekf_cov_rms_rad: sqrt of the
// mean trace of the MEKF's own attitude covariance over the same samples (the MEKF's Riccati
// recursion, linearised at its estimate; the bound's is linearised at the truth).
struct PcrbCheck {
    double mekf_rms_rad = 0, pcrb_rms_rad = 0, pcrb_full_rms_rad = 0, ratio = 0;
    double ratio_se = 0, mekf_cov_rms_rad = 0;
    int runs = 0;
};
bool mekf_vs_pcrb(const om::sim::Config &cfg, const PcrbModel &m, int runs, PcrbCheck &out, std::string &err);
// The same on given runs (truth + samples; t, samples, truth_ned and spec.field_ut/dip_deg used).
bool mekf_vs_pcrb_runs(const std::vector<om::sim::Output> &runs, const PcrbModel &m, PcrbCheck &out,
                       std::string &err);

}  // namespace ref
}  // namespace om
