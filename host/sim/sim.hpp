// sim.hpp - IMU simulator (host, C++17 + Eigen): sensor models after Fossen (2011) and the
// paper's error model X = M S (X_raw - b) + n, on deterministic seeded trajectories.
// This header is the contract other modules and tests use; see sim.cpp for the models.
#pragma once
#include <cstdint>
#include <string>
#include <vector>
#include "common/log.hpp"

namespace om {
namespace sim {

// Per-sensor error model. Units: gyro rad/s, acc m/s^2, mag uT.
struct SensorErr {
    double noise_density = 0;     // white noise, unit/sqrt(Hz) (std per sample = density*sqrt(rate))
    double bias_rw = 0;           // bias random walk, unit/s/sqrt(Hz) (gyro: rate random walk)
    double bias0_std = 0;         // initial bias std, unit (drawn per run)
    double scale_std = 0;         // S diagonal: 1 + N(0, scale_std)   (0 = ideal)
    double cross_std = 0;         // S off-diagonal cross-axis terms N(0, cross_std)
    double misalign_std_rad = 0;  // M's alpha angles N(0, misalign_std)
    double hard_iron_ut = 0;      // mag only: |b| of a random hard-iron offset
    double noise_std = 0;         // white noise as a per-sample std, unit; used instead of
                                  // noise_density when > 0 (the paper's Table 1 form)
};

struct Spec {
    std::string name;
    SensorErr gyro, acc, mag;
    double field_ut = 50.0;       // earth field magnitude
    double dip_deg = 60.0;        // inclination (positive: field points down, northern hemisphere)
};

// Presets: "table1" (the paper's Table 1), "consumer" (a phone-class MEMS IMU), "strong"
// (strong noise), plus "ideal" (no noise) for tests. Numbers documented in sim.cpp and README.
bool preset(const std::string &name, Spec &out);
std::vector<std::string> preset_names();
// Trajectory names accepted by Config::trajectory, and a one-line description of each.
std::vector<std::string> trajectory_names();
std::string trajectory_help(const std::string &name);
// White-noise std per sample of one sensor at rate_hz (noise_std, or density * sqrt(rate)).
double noise_std_per_sample(const SensorErr &e, double rate_hz);

struct Config {
    std::string preset = "consumer";
    std::string trajectory = "smooth";  // rest | smooth | slow | fast | translation | magdist | mixed
    double seconds = 60.0;
    double rate_hz = 100.0;
    uint64_t seed = 1;
    bool apply_sensor_errors = true;  // scale/misalignment/hard-iron per Spec (false: bias+noise only)
    bool override_spec = false;       // use `spec` below instead of the preset
    Spec spec;
    // (addition) multi-rate output: the accelerometer / magnetometer has a new reading only
    // every N-th sample (OM_HAS_ACC / OM_HAS_MAG clear in the others; CSV fields empty)
    int acc_every = 1, mag_every = 1;
    // (addition) magnetometer latency: each reading shows the attitude of mag_lag_s earlier
    // (slerp between the bracketing samples; before t = 0 the first attitude), s, >= 0
    double mag_lag_s = 0.0;
};

struct Output {
    Spec spec;                       // the spec used
    std::vector<double> t;           // s
    std::vector<om_imu_sample> samples;
    std::vector<om_quat> truth_ned;  // sensor-to-NED truth
    std::vector<om_vec3> gyro_bias;  // true gyro bias (rad/s) at each sample
    std::vector<uint8_t> moving;     // 1 while rotating/translating
    std::vector<uint8_t> acc_disturbed;  // 1 where linear acceleration is applied
    std::vector<uint8_t> mag_disturbed;  // 1 where a magnetic disturbance is applied
    // the true calibration parameters used, corrected = K (raw - b), per sensor
    double acc_K[3][3], acc_b[3], gyro_K[3][3], gyro_b0[3], mag_K[3][3], mag_b[3];
    // (additions) true raw-domain biases at each sample (random walk; mag includes hard iron),
    // and the earth field used (NED, uT)
    std::vector<om_vec3> acc_bias, mag_bias;
    double field_ned[3];
};

bool simulate(const Config &cfg, Output &out, std::string &err);

// The simulation as a project log (ref columns in ref_frame, moving column), so that
// score(), filters and the CLI treat it like a recording.
Log to_log(const Output &o, om_frame ref_frame);
bool write_log_csv(const Output &o, om_frame ref_frame, const std::string &path, std::string &err);

}  // namespace sim
}  // namespace om
