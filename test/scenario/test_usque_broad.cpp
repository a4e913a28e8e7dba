// test_usque_broad.cpp - regression bounds for USQUE (default parameters) on the ten shared
// BROAD trials (broad_bounds.hpp says how they are checked).
//
// Measured with the defaults (float, 2026-12-13, tools/broad.sh usque [--no-mag]; 9D behind the
// CLI's default magnetometer-latency stage, om_maglag): 9D mean total 1.99 deg (2.26 without the
// stage), 6D mean inclination 0.79 deg (the MEKF on the same build: 1.99 / 0.79); per trial in
// MEASURED.
#include "broad_bounds.hpp"

namespace {

const om_test_broad::Measured MEASURED[] = {
    {"01_", 1.24, 0.69}, {"06_", 3.60, 0.78}, {"08_", 2.79, 1.44}, {"10_", 0.91, 0.21}, {"15_", 2.12, 0.47},
    {"21_", 2.32, 1.51}, {"24_", 1.15, 0.59}, {"26_", 1.84, 0.56}, {"28_", 2.12, 1.14}, {"32_", 1.82, 0.56},
};

// the 9D goal (MEKF's, which USQUE must match): mean <= 3 deg
void test_usque_broad_accuracy_within_regression_bounds()
{
    om_test_broad::check_bounds("usque", MEASURED, 1.99, 0.79, 3.0);
}

}  // namespace

int main()
{
    OM_RUN(test_usque_broad_accuracy_within_regression_bounds);
    OM_TEST_END("test_usque_broad");
}
