// ref_request.hpp - independent double-precision references (Eigen) for QUEST / REQUEST:
// Davenport's q-method (the top eigenvector of K by Eigen's symmetric eigen-solver), and a
// REQUEST written the textbook way: the 4x4 K itself propagated as K <- Phi K Phi^T, blended
// with dK under the fading factor, and eigen-solved by Eigen at every step.
#pragma once
#include <Eigen/Dense>
#include <vector>

namespace om {
namespace ref {

// Hamilton scalar-first, sensor-to-earth quaternion (w, x, y, z) maximising
// sum_i w_i r_i . (R b_i) (Davenport's q-method). b: sensor vectors, r: earth vectors.
Eigen::Vector4d qmethod(const std::vector<Eigen::Vector3d> &b, const std::vector<Eigen::Vector3d> &r,
                        const std::vector<double> &w, double *lambda_max = nullptr);

// Davenport's K for the quaternion ordering (w, x, y, z): g(q) = q^T K q.
Eigen::Matrix4d davenport_k(const std::vector<Eigen::Vector3d> &b, const std::vector<Eigen::Vector3d> &r,
                            const std::vector<double> &w);

// The REQUEST recursion of om_request with the earth-frame low-pass, gates and bias learning
// switched off (acc_lp_tau_s = 0, gates wide open, estimate_bias = 0): per step a tilt
// observation (measured down, weight w_acc, plus the propagated down with 1 - w_acc) and a
// heading observation (levelled field paired with north, w_mag, plus the propagated north with
// 1 - w_mag); NED earth frame.
struct RequestRef {
    double memory_s = 1.0, w_acc = 1.0, w_mag = 0.05;
    // eigen-solve once the weight added since the last solve reaches this fraction of the
    // memory (0: every step); in between q is propagated with the gyro only
    double solve_fraction = 0, since = 0;
    Eigen::Matrix4d K = Eigen::Matrix4d::Zero();
    Eigen::Vector4d q = Eigen::Vector4d(1, 0, 0, 0);  // w, x, y, z; sensor-to-NED
    double m = 0;
    bool init = false;
    double t_prev = 0;
    // one sample: t (s), gyro (rad/s), acc (m/s^2), mag (any unit)
    void update(double t, const Eigen::Vector3d &gyro, const Eigen::Vector3d &acc, const Eigen::Vector3d &mag);
};

}  // namespace ref
}  // namespace om
