#pragma once
/// \file
/// Radial-tangential (Brown-Conrady, OpenCV's k1 k2 p1 p2 k3) distortion of normalized image
/// coordinates, shared by PinholeRadtan and Mei. Internal to the camera module (header-only
/// because the module's source list is fixed).

#include <cmath>
#include <limits>

#include <Eigen/Core>
#include <Eigen/LU>

#include "dlvins/camera/parameter_checks.h"

namespace dlvins::camera::detail {

/// Distortion m -> m_d on normalized coordinates (x, y):
///   r2 = x^2 + y^2, radial = 1 + k1 r2 + k2 r2^2 + k3 r2^3
///   x_d = x radial + 2 p1 x y + p2 (r2 + 2 x^2),  y_d = y radial + p1 (r2 + 2 y^2) + 2 p2 x y.
/// The radial part r * radial(r2) is monotonic only up to r2 = maxRadiusSquared(); beyond it the
/// image folds back onto itself, so points there are treated as outside the model's domain.
class RadtanDistortion {
 public:
  RadtanDistortion() = default;
  RadtanDistortion(double k1, double k2, double p1, double p2, double k3)
      : k1_(k1), k2_(k2), p1_(p1), p2_(p2), k3_(k3) {
    // d/dr [r (1 + k1 r^2 + k2 r^4 + k3 r^6)] = 1 + 3 k1 s + 5 k2 s^2 + 7 k3 s^3 with s = r^2.
    const std::vector<double> derivative{1.0, 3.0 * k1, 5.0 * k2, 7.0 * k3};
    const double bound = cauchyRootBound(derivative);
    if (std::isfinite(bound)) {
      const double s = firstNonPositive(derivative, bound);
      if (s < bound) max_r2_ = s;
    }
  }

  /// Largest r^2 = x^2 + y^2 (undistorted) up to which the radial distortion is monotonic (+inf
  /// when it is monotonic everywhere).
  double maxRadiusSquared() const { return max_r2_; }

  /// Distorts `m`; with `J`, writes d(m_d)/d(m).
  Eigen::Vector2d distort(const Eigen::Vector2d& m, Eigen::Matrix2d* J = nullptr) const {
    const double x = m.x();
    const double y = m.y();
    const double r2 = x * x + y * y;
    const double radial = 1.0 + r2 * (k1_ + r2 * (k2_ + r2 * k3_));
    const Eigen::Vector2d md(x * radial + 2.0 * p1_ * x * y + p2_ * (r2 + 2.0 * x * x),
                             y * radial + p1_ * (r2 + 2.0 * y * y) + 2.0 * p2_ * x * y);
    if (J) {
      const double dradial = k1_ + r2 * (2.0 * k2_ + 3.0 * k3_ * r2);  // d(radial)/d(r2)
      const double off = 2.0 * x * y * dradial + 2.0 * p1_ * x + 2.0 * p2_ * y;
      (*J)(0, 0) = radial + 2.0 * x * x * dradial + 2.0 * p1_ * y + 6.0 * p2_ * x;
      (*J)(0, 1) = off;
      (*J)(1, 0) = off;
      (*J)(1, 1) = radial + 2.0 * y * y * dradial + 6.0 * p1_ * y + 2.0 * p2_ * x;
    }
    return md;
  }

  /// Whether `m` (undistorted) is inside the monotonic range of the distortion.
  bool inDomain(const Eigen::Vector2d& m) const { return m.squaredNorm() < max_r2_; }

  /// Inverts distort() by damped Newton (Gauss-Newton on the 2x2 system) from m = m_d. Returns
  /// false when it does not converge to |distort(m) - m_d| < 1e-13 (1 + |m_d|) (normalized units)
  /// within 50 steps or when the solution lies outside the monotonic range.
  bool undistort(const Eigen::Vector2d& md, Eigen::Vector2d& m) const {
    constexpr double kTolerance = 1e-13;
    constexpr int kMaxIterations = 50;
    m = md;
    Eigen::Matrix2d J;
    Eigen::Vector2d residual = distort(m, &J) - md;
    double cost = residual.norm();
    for (int it = 0; it < kMaxIterations && cost > kTolerance * (1.0 + md.norm()); ++it) {
      const double det = J.determinant();
      if (!(std::abs(det) > 1e-300)) return false;
      const Eigen::Vector2d step = J.inverse() * residual;
      // Halve the step until the residual shrinks, so a first step that overshoots the fold of
      // a strong distortion cannot send the iteration to the wrong branch.
      double alpha = 1.0;
      bool improved = false;
      for (int k = 0; k < 30; ++k, alpha *= 0.5) {
        const Eigen::Vector2d candidate = m - alpha * step;
        Eigen::Matrix2d Jc;
        const Eigen::Vector2d rc = distort(candidate, &Jc) - md;
        const double cc = rc.norm();
        if (cc < cost || cc <= kTolerance * (1.0 + md.norm())) {
          m = candidate;
          J = Jc;
          residual = rc;
          cost = cc;
          improved = true;
          break;
        }
      }
      if (!improved) break;
    }
    if (!(std::isfinite(cost) && cost <= kTolerance * (1.0 + md.norm()))) return false;
    // One more Newton step is nearly free and takes the quadratic convergence to the rounding floor.
    if (std::abs(J.determinant()) > 1e-300) {
      const Eigen::Vector2d polished = m - J.inverse() * residual;
      if ((distort(polished) - md).norm() <= cost) m = polished;
    }
    return inDomain(m);
  }

  double k1() const { return k1_; }
  double k2() const { return k2_; }
  double p1() const { return p1_; }
  double p2() const { return p2_; }
  double k3() const { return k3_; }

 private:
  double k1_ = 0.0;
  double k2_ = 0.0;
  double p1_ = 0.0;
  double p2_ = 0.0;
  double k3_ = 0.0;
  double max_r2_ = std::numeric_limits<double>::infinity();
};

}  // namespace dlvins::camera::detail
