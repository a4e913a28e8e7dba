// test_usque_broad.cpp - regression bounds for USQUE (default parameters) on the ten shared
// BROAD trials (broad_bounds.hpp says how they are checked).
//
// Measured with the defaults (float, 2026-12-13, tools/broad.sh usque [--no-mag]): 9D mean
// total 2.26 deg, 6D mean inclination 0.79 deg (the MEKF on the same build: 2.26 / 0.79);
// per trial in MEASURED.
#include "broad_bounds.hpp"

namespace {

const om_test_broad::Measured MEASURED[] = {
    {"01_", 1.16, 0.69}, {"06_", 3.66, 0.78}, {"08_", 2.53, 1.44}, {"10_", 0.91, 0.21}, {"15_", 2.14, 0.47},
    {"21_", 5.08, 1.51}, {"24_", 1.22, 0.59}, {"26_", 1.83, 0.56}, {"28_", 2.28, 1.14}, {"32_", 1.83, 0.56},
};

// the 9D goal (MEKF's, which USQUE must match): mean <= 3 deg
void test_usque_broad_accuracy_within_regression_bounds()
{
    om_test_broad::check_bounds("usque", MEASURED, 2.26, 0.79, 3.0);
}

}  // namespace

int main()
{
    OM_RUN(test_usque_broad_accuracy_within_regression_bounds);
    OM_TEST_END("test_usque_broad");
}
