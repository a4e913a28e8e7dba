// magref.cpp - double-precision Eigen implementation of the magnetometer calibration
// (TWOSTEP centred ellipsoid, Gebre-Egziabher et al. 2001; maximum-likelihood Newton/Armijo
// refinement after Vasconcelos et al. 2011), written independently of lib/src/om_magcal.c
// so that the two cross-check each other (test/scenario/test_calib_sim.cpp).
#include <Eigen/Dense>
#include <cmath>

#include "calib/calib.hpp"

namespace om {
namespace calib {

namespace {

using Eigen::Matrix3d;
using Eigen::Vector3d;
typedef Eigen::Matrix<double, 9, 1> Vec9;
typedef Eigen::Matrix<double, 9, 9> Mat9;

Matrix3d K_of(const Vec9 &th)
{
    Matrix3d K;
    K << th[3], th[6], th[7], th[6], th[4], th[8], th[7], th[8], th[5];
    return K;
}

// symmetric-basis derivative of y = K d with respect to th[3..8]
Matrix3d dK(int m)
{
    Matrix3d E = Matrix3d::Zero();
    switch (m) {
    case 0: E(0, 0) = 1; break;
    case 1: E(1, 1) = 1; break;
    case 2: E(2, 2) = 1; break;
    case 3: E(0, 1) = E(1, 0) = 1; break;
    case 4: E(0, 2) = E(2, 0) = 1; break;
    default: E(1, 2) = E(2, 1) = 1; break;
    }
    return E;
}

double cost(const std::vector<Vector3d> &x, const Vec9 &th, Vec9 *g, Mat9 *H)
{
    const Matrix3d K = K_of(th);
    const Vector3d b = th.head<3>();
    Matrix3d E[6];
    for (int m = 0; m < 6; m++) E[m] = dK(m);
    double f = 0;
    if (g) g->setZero();
    if (H) H->setZero();
    for (const Vector3d &xi : x) {
        const Vector3d d = xi - b, y = K * d;
        double rho = std::max(y.norm(), 1e-12), r = rho - 1;
        f += 0.5 * r * r;
        if (!g) continue;
        const Vector3d u = y / rho;
        Eigen::Matrix<double, 3, 9> J;
        J.leftCols<3>() = -K;
        for (int m = 0; m < 6; m++) J.col(3 + m) = E[m] * d;
        const Vec9 gr = J.transpose() * u;
        *g += r * gr;
        if (!H) continue;
        // d2 rho = (J^T J - gr gr^T)/rho + C,  C(b_a, k_m) = -u^T E_m e_a
        Mat9 h = gr * gr.transpose() + (r / rho) * (J.transpose() * J - gr * gr.transpose());
        for (int a = 0; a < 3; a++)
            for (int m = 0; m < 6; m++) {
                double c = -r * u.dot(E[m].col(a));
                h(a, 3 + m) += c;
                h(3 + m, a) += c;
            }
        *H += h;
    }
    return f;
}

}  // namespace

int magcal_ref(const std::vector<om_vec3> &raw, double field, double min_spread, int max_iter, MagRefResult &r)
{
    r = MagRefResult();
    std::vector<Vector3d> h;
    for (const om_vec3 &v : raw) {
        if (std::isfinite(v.x) && std::isfinite(v.y) && std::isfinite(v.z))
            h.emplace_back(static_cast<double>(v.x), static_cast<double>(v.y), static_cast<double>(v.z));
    }
    r.n_used = h.size();
    r.n_rejected = raw.size() - h.size();
    if (h.size() < 12) return OM_E_NODATA;
    Vector3d c0 = Vector3d::Zero();
    for (const auto &v : h) c0 += v;
    c0 /= static_cast<double>(h.size());
    Matrix3d cov = Matrix3d::Zero();
    for (const auto &v : h) cov += (v - c0) * (v - c0).transpose();
    cov /= static_cast<double>(h.size());
    const double s0 = std::sqrt(cov.trace());
    if (!(s0 > 0)) return OM_E_DEGENERATE;
    Eigen::SelfAdjointEigenSolver<Matrix3d> es(cov);
    r.spread_ratio = std::sqrt(std::max(es.eigenvalues()[0], 0.0) / es.eigenvalues()[2]);
    if (r.spread_ratio < min_spread) return OM_E_DEGENERATE;
    std::vector<Vector3d> x;
    x.reserve(h.size());
    for (const auto &v : h) x.push_back((v - c0) / s0);

    // TWOSTEP's centred algebraic ellipsoid: x^T A x + p^T x = 1
    Mat9 N = Mat9::Zero();
    Vec9 y = Vec9::Zero();
    for (const auto &v : x) {
        Vec9 ph;
        ph << v[0] * v[0], v[1] * v[1], v[2] * v[2], 2 * v[0] * v[1], 2 * v[0] * v[2], 2 * v[1] * v[2], v[0], v[1], v[2];
        N += ph * ph.transpose();
        y += ph;
    }
    Eigen::LDLT<Mat9> ldlt(N);
    if (ldlt.info() != Eigen::Success || !(ldlt.vectorD().minCoeff() > 1e-12 * ldlt.vectorD().maxCoeff()))
        return OM_E_DEGENERATE;
    Vec9 v = ldlt.solve(y);
    Matrix3d A;
    A << v[0], v[3], v[4], v[3], v[1], v[5], v[4], v[5], v[2];
    Vector3d p(v[6], v[7], v[8]);
    Vector3d b = -0.5 * A.inverse() * p;
    double k = 1 + b.dot(A * b);
    if (!(k > 0)) return OM_E_NUMERIC;
    A /= k;
    Eigen::SelfAdjointEigenSolver<Matrix3d> ea(A);
    if (!(ea.eigenvalues()[0] > 0)) return OM_E_NUMERIC;
    Matrix3d S = ea.eigenvectors() * ea.eigenvalues().cwiseSqrt().asDiagonal() * ea.eigenvectors().transpose();
    Vec9 th;
    th << b[0], b[1], b[2], S(0, 0), S(1, 1), S(2, 2), S(0, 1), S(0, 2), S(1, 2);
    double f = cost(x, th, nullptr, nullptr);
    r.residual_twostep = std::sqrt(2 * f / static_cast<double>(x.size()));

    // maximum likelihood: Newton + Armijo, gradient step when H is not positive definite
    for (int it = 0; it < max_iter; it++) {
        Vec9 g;
        Mat9 H;
        f = cost(x, th, &g, &H);
        Eigen::LLT<Mat9> llt(H);
        Vec9 step;
        bool newton = llt.info() == Eigen::Success;
        if (newton) {
            step = llt.solve(-g);
            newton = g.dot(step) < 0;
        }
        if (!newton) step = -g / std::max(H.diagonal().maxCoeff(), 1e-12);
        double gd = g.dot(step);
        if (!(gd < 0)) {
            r.converged = true;
            break;
        }
        double alpha = 1, fn = f;
        bool acc = false;
        for (int ls = 0; ls < 40; ls++) {
            fn = cost(x, th + alpha * step, nullptr, nullptr);
            if (std::isfinite(fn) && fn <= f + 1e-4 * alpha * gd) {
                acc = true;
                break;
            }
            alpha *= 0.5;
        }
        if (!acc) {
            r.converged = true;
            break;
        }
        th += alpha * step;
        r.iterations++;
        (newton ? r.newton_steps : r.gradient_steps)++;
        if ((alpha * step).cwiseAbs().maxCoeff() < 1e-13) {
            r.converged = true;
            break;
        }
    }
    Vec9 g;
    Mat9 H;
    f = cost(x, th, &g, &H);
    Eigen::SelfAdjointEigenSolver<Mat9> eh(H);
    r.cond = eh.eigenvalues()[0] > 0 ? eh.eigenvalues()[8] / eh.eigenvalues()[0] : 1e300;
    Matrix3d K = K_of(th) / s0;
    if (!(Eigen::SelfAdjointEigenSolver<Matrix3d>(K).eigenvalues()[0] > 0)) return OM_E_NUMERIC;
    double F = field > 0 ? field : std::cbrt(1.0 / K.determinant());
    K *= F;
    Vector3d bb = c0 + s0 * th.head<3>();
    for (int i = 0; i < 3; i++) {
        r.b[i] = bb[i];
        for (int j = 0; j < 3; j++) r.K[i][j] = K(i, j);
    }
    r.field = F;
    r.residual_rms = F * std::sqrt(2 * f / static_cast<double>(x.size()));
    r.residual_twostep *= F;
    return OM_OK;
}

}  // namespace calib
}  // namespace om
