// calsim.hpp - simulated calibration procedures (bench logs) with known errors, built on the
// simulator's error model and presets (host/sim): the true calibration is drawn by
// om::sim::simulate() for (preset, seed, spec), and the procedures apply it exactly as the
// simulator does: raw = K^-1 (x_true + beta(t)) + n, b = K^-1 beta(0).
//   acc  : rests in `poses` orientations (the 6 axis poses first, then spread ones), 3 s each,
//          2 s moves between them
//   gyro : a 6 s rest, then turns of turn_deg about +x -x +y -y +z -z (3-5 s each, varied)
//          with 3 s rests between; the earth rate (latitude 45 deg) is in the gyro readings
//   mag  : the simulator's own "smooth" random rotation (many orientations)
#pragma once
#include <cstdint>
#include <string>
#include <vector>
#include "common/log.hpp"
#include "sim/sim.hpp"

namespace om {
namespace calsim {

struct Truth {
    sim::Spec spec;
    double acc_K[3][3], acc_b[3], gyro_K[3][3], gyro_b0[3], mag_K[3][3], mag_b[3];
};

// Error set for the calibration tests: the preset's noise with +-5 % scale (std), 1 %
// cross-axis, 2 deg misalignment (std) on every sensor, acc bias 0.3 m/s^2, gyro bias
// 0.05 rad/s, hard iron `hard_iron_ut` (default 80 uT, larger than the 50 uT field).
sim::Spec error_spec(const std::string &preset, double hard_iron_ut = 80.0);

struct Proc {
    Log log;
    std::vector<om_vec3> gyro_true;  // rate the gyro senses (body + earth rate), rad/s
    std::vector<om_vec3> acc_true;   // specific force, m/s^2
    std::vector<om_vec3> mag_true;   // field in the sensor frame, uT
    std::vector<uint8_t> rest;       // 1 in the rests
    Truth truth;
};

bool draw_truth(const sim::Spec &spec, uint64_t seed, Truth &t, std::string &err);
bool acc_procedure(const sim::Spec &spec, uint64_t seed, int poses, double rate_hz, Proc &p, std::string &err);
bool gyro_procedure(const sim::Spec &spec, uint64_t seed, double turn_deg, double rate_hz, Proc &p, std::string &err);
bool mag_procedure(const sim::Spec &spec, uint64_t seed, double seconds, double rate_hz, Proc &p, std::string &err);

// CSV in the project's log format, with the true attitude as ref_q* (sensor-to-ENU) and moving
bool write_proc_csv(const Proc &p, const std::string &path, std::string &err);

}  // namespace calsim
}  // namespace om
