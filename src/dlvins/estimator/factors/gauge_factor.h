#pragma once
/// \file
/// Holds the 4 unobservable directions of visual-inertial odometry (position and yaw) of one
/// frame where they were before the solve: r = [(p - p0) / sigma_p; 2 (q q0^-1)_z / sigma_yaw].
/// Once a marginalization prior replaces the fixed first pose, these directions lie in the prior's
/// (near) null space and nothing else in the window constrains them; without this factor the
/// solver let the whole window spin about gravity while the body stood still (4-5 deg per frame
/// on the simulated hand-held start). Attitude tilt, velocity and biases stay free.

#include <ceres/sized_cost_function.h>

#include <Eigen/Core>
#include <Eigen/Geometry>

namespace dlvins::estimator {

class GaugeFactor final : public ceres::SizedCostFunction<4, 7> {
 public:
  /// `p0`, `q0`: the frame's pose block values before the solve (world position, world-from-body).
  GaugeFactor(const Eigen::Vector3d& p0, const Eigen::Quaterniond& q0, double sigma_p, double sigma_yaw)
      : p0_(p0), q0_inv_(q0.conjugate()), inv_sigma_p_(1.0 / sigma_p), inv_sigma_yaw_(1.0 / sigma_yaw) {}
  bool Evaluate(double const* const* parameters, double* residuals, double** jacobians) const override;

 private:
  Eigen::Vector3d p0_;
  Eigen::Quaterniond q0_inv_;
  double inv_sigma_p_, inv_sigma_yaw_;
};

}  // namespace dlvins::estimator
