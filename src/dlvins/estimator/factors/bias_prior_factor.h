#pragma once
/// \file
/// A Gaussian prior on the accelerometer bias of one frame: r = (b_a - b_a0) / sigma over the
/// speed-and-bias block [v, b_a, b_g]. Right after initialization, gravity direction and b_a trade
/// off when the window barely rotates; this prior keeps the bias where it is believed to be until
/// the motion tells them apart. It is anchored in the oldest frame and passes into the
/// marginalization prior when that frame leaves the window.

#include <ceres/sized_cost_function.h>

#include <Eigen/Core>

namespace dlvins::estimator {

class AccelBiasPriorFactor final : public ceres::SizedCostFunction<3, 9> {
 public:
  AccelBiasPriorFactor(const Eigen::Vector3d& mean, double sigma) : mean_(mean), inv_sigma_(1.0 / sigma) {}
  bool Evaluate(double const* const* parameters, double* residuals, double** jacobians) const override;

 private:
  Eigen::Vector3d mean_;
  double inv_sigma_;
};

}  // namespace dlvins::estimator
