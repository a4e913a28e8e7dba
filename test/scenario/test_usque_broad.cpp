// test_usque_broad.cpp - regression bounds for USQUE (default parameters) on the ten shared
// BROAD trials (broad_bounds.hpp says how they are checked).
//
// Measured with the defaults (float, 2026-12-14, tools/broad.sh usque [--no-mag]; 9D behind the
// CLI's default magnetometer-latency stage, om_maglag): 9D mean total 2.00 deg (2.27 without the
// stage), 6D mean inclination 0.79 deg (the MEKF on the same build: 2.00 / 0.79); per trial in
// MEASURED. (1.99 before the low-pass started as a running mean and a young field contradicted
// in dip was learned again, test_start_in_motion_broad.)
#include "broad_bounds.hpp"

namespace {

const om_test_broad::Measured MEASURED[] = {
    {"01_", 1.25, 0.69}, {"06_", 3.61, 0.78}, {"08_", 2.81, 1.44}, {"10_", 0.90, 0.21}, {"15_", 2.12, 0.47},
    {"21_", 2.33, 1.51}, {"24_", 1.15, 0.59}, {"26_", 1.85, 0.56}, {"28_", 2.13, 1.14}, {"32_", 1.88, 0.56},
};

// the 9D goal (MEKF's, which USQUE must match): mean <= 3 deg
void test_usque_broad_accuracy_within_regression_bounds()
{
    om_test_broad::check_bounds("usque", MEASURED, 2.00, 0.79, 3.0);
}

}  // namespace

int main()
{
    OM_RUN(test_usque_broad_accuracy_within_regression_bounds);
    OM_TEST_END("test_usque_broad");
}
