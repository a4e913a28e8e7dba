// score.hpp - accuracy scores of an estimate against a log's reference: BROAD's RMSEs
// (data/README.md) and the paper's eps-bar (eqs. 20-23), accumulated in double.
#pragma once
#include <vector>
#include "common/log.hpp"

namespace om {

struct Scores {
    long rows = 0;              // rows scored (moving, valid reference)
    double total_deg = 0;       // RMSE, degrees
    double heading_deg = 0;
    double inclination_deg = 0;
    double paper_eps_mean = 0;  // eq. 23 mean of eq. 22 eps, rad (MRP-based)
    double max_total_deg = 0;
};

// est[i] belongs to log row i. est_frame / ref_frame: earth frames of the two
// (the shared data's reference is ENU). Rows scored: moving == 1 (all rows when the log
// has no moving column) with a valid reference, from row `skip` on.
Scores score(const Log &log, const std::vector<om_quat> &est, om_frame est_frame, om_frame ref_frame,
             size_t skip = 0);

// Frame of an estimate guessed from its inclination error against the reference over the
// first rows with a valid reference: NED and ENU estimates differ by a 180 deg tilt.
om_frame guess_frame(const Log &log, const std::vector<om_quat> &est, om_frame ref_frame);

}  // namespace om
