#pragma once
/// \file
/// The IMU factor between keyframes i and j: the preintegration residual (imu::Preintegration),
/// whitened by its covariance, with analytic Jacobians. Parameter blocks:
/// pose_i [7] (PoseManifold), speed_bias_i [9] = [v, b_a, b_g], pose_j [7], speed_bias_j [9].

#include <ceres/sized_cost_function.h>

#include <Eigen/Core>

#include "dlvins/imu/preintegration.h"

namespace dlvins::estimator {

class ImuFactor final : public ceres::SizedCostFunction<15, 7, 9, 7, 9> {
 public:
  /// Keeps a pointer: `preintegration` must outlive the factor (the window owns both). The
  /// whitening is computed here, so make the factor after any re-integration.
  ImuFactor(const imu::Preintegration* preintegration, const Eigen::Vector3d& g_W);

  bool Evaluate(double const* const* parameters, double* residuals, double** jacobians) const override;

 private:
  const imu::Preintegration* pre_;
  Eigen::Vector3d g_W_;
  imu::Matrix15d sqrt_info_;  ///< upper Cholesky factor of the information matrix
};

}  // namespace dlvins::estimator
