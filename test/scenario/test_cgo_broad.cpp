// test_cgo_broad.cpp - regression bounds for the CGO (default parameters) on the ten shared
// BROAD trials (broad_bounds.hpp says how they are checked).
//
// Measured with the defaults (float, 2026-12-14, tools/broad.sh cgo [--no-mag]; 9D behind the
// CLI's default magnetometer-latency stage, om_maglag): 9D mean total 2.43 deg (2.39 without
// the stage), 6D mean inclination 0.88 deg; per trial in MEASURED (the first field reference
// taken at a rest since 2026-12-14: 08, 15, 21 and 28 moved by 0.02-0.03 deg).
#include "broad_bounds.hpp"

namespace {

const om_test_broad::Measured MEASURED[] = {
    {"01_", 1.58, 0.60}, {"06_", 3.55, 0.81}, {"08_", 4.37, 1.68}, {"10_", 1.76, 0.49}, {"15_", 2.31, 0.54},
    {"21_", 3.13, 1.65}, {"24_", 1.14, 0.56}, {"26_", 1.58, 0.55}, {"28_", 2.82, 1.24}, {"32_", 2.10, 0.71},
};

// the goal for the CGO: 9D mean <= 4 deg
void test_cgo_broad_accuracy_within_regression_bounds() { om_test_broad::check_bounds("cgo", MEASURED, 2.43, 0.88, 4.0); }

}  // namespace

int main()
{
    OM_RUN(test_cgo_broad_accuracy_within_regression_bounds);
    OM_TEST_END("test_cgo_broad");
}
