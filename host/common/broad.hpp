// broad.hpp - helpers for tests and tools that score filters on the shared BROAD trials
// ($OM_SHARED/data/broad, default ../shared; never copied into the repo).
#pragma once
#include <string>
#include <vector>
#include "common/log.hpp"
#include "common/score.hpp"
#include "filters/filter.hpp"

namespace om {

// Sorted paths of the BROAD CSV trials, empty when the shared data is absent.
std::vector<std::string> broad_files();

// Runs registered filter `name` (options as given, frame forced to ENU like the reference)
// over a log and scores it with BROAD's metrics. err set (and rows = 0) on failure.
Scores run_and_score(const std::string &name, const Log &log, FilterOptions opts, std::string &err,
                     const std::string &mag_lag = "auto");

}  // namespace om
