// calib.hpp - host batch calibration: segmentation of a log into rests and turns, and the
// three solvers behind `openmotion calibrate` (acc and gyro via the library's om_acccal /
// om_gyrocal, mag via an independent double-precision Eigen implementation of the same
// TWOSTEP + maximum-likelihood method as om_magcal, cross-checked against it in tests).
#pragma once
#include <string>
#include <vector>
#include "common/calfile.hpp"
#include "common/log.hpp"
extern "C" {
#include "openmotion/om_acccal.h"
#include "openmotion/om_gyrocal.h"
#include "openmotion/om_magcal.h"
}

namespace om {
namespace calib {

// ---- segmentation ---------------------------------------------------------------------------
struct SegOptions {
    double window_s = 0.5;        // centred window of the moving statistics
    double min_rest_s = 1.0;      // shortest rest kept
    double gyro_std_max = 0.0;    // rad/s; 0 = automatic: 4 x the quietest windows' std, capped
    double acc_std_max = 0.0;     // m/s^2; 0 = automatic, same rule
    double gyro_rate_max = 0.15;  // |window mean gyro| above this is motion (steady turns), rad/s
};
struct Segment {
    size_t i0 = 0, i1 = 0;  // rows [i0, i1)
    double t0 = 0, t1 = 0;
};
struct SegInfo {
    double gyro_thr = 0, acc_thr = 0;  // thresholds used
    size_t rows_used = 0;              // rows with both gyro and accelerometer
};
// Static segments (rests), trimmed by half a window at each end.
std::vector<Segment> find_rests(const Log &log, const SegOptions &o, SegInfo *info = nullptr);

struct Turn {
    om_gyrocal_turn t;     // integral of raw gyro, duration, axis, sign
    double t0 = 0, t1 = 0;
    double angle_deg = 0;  // |integral - bias T| about the dominant axis
};
// The motions between consecutive rests, integrated with `bias` removed; a motion is a turn
// if one axis dominates (others < 20 % of it) and its angle is within 25 % of turn_deg;
// the others are described in `skipped` (one line each).
std::vector<Turn> find_turns(const Log &log, const std::vector<Segment> &rests, om_vec3 bias, double turn_deg,
                             std::vector<std::string> &skipped);

// time-weighted mean gyro over the rests (rad/s), and the total rest time
om_vec3 rest_mean_gyro(const Log &log, const std::vector<Segment> &rests, double *total_s);

// ---- solvers ---------------------------------------------------------------------------------
// Each fills `entry` (the JSON object for CAL.json: b, K and extra fields) and `report` (lines
// for the user); false with a message naming what is missing.
bool calibrate_acc(const Log &log, const SegOptions &so, om_calib_sensor &cal, Json &entry,
                   std::vector<std::string> &report, std::string &err);
bool calibrate_gyro(const Log &log, const SegOptions &so, double turn_deg, om_calib_sensor &cal, Json &entry,
                    std::vector<std::string> &report, std::string &err);
// field: |corrected| target (0 = sensor's mean gain, as om_magcal; --unit gives 1)
bool calibrate_mag(const Log &log, double field, om_calib_sensor &cal, Json &entry, std::vector<std::string> &report,
                   std::string &err);

// ---- Eigen reference of om_magcal (double precision) -----------------------------------------
struct MagRefResult {
    double b[3] = {0, 0, 0};
    double K[3][3] = {{1, 0, 0}, {0, 1, 0}, {0, 0, 1}};
    double field = 0, residual_rms = 0, residual_twostep = 0, spread_ratio = 0, cond = 0;
    int iterations = 0, newton_steps = 0, gradient_steps = 0;
    bool converged = false;
    size_t n_used = 0, n_rejected = 0;
};
// Same model and method as om_magcal_solve (see om_magcal.h): returns an om_status value.
int magcal_ref(const std::vector<om_vec3> &raw, double field, double min_spread, int max_iter, MagRefResult &r);

}  // namespace calib
}  // namespace om
