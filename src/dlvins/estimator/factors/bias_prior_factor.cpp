#include "dlvins/estimator/factors/bias_prior_factor.h"

namespace dlvins::estimator {

bool AccelBiasPriorFactor::Evaluate(double const* const* parameters, double* residuals, double** jacobians) const {
  const Eigen::Map<const Eigen::Vector3d> ba(parameters[0] + 3);
  Eigen::Map<Eigen::Vector3d> r(residuals);
  r = inv_sigma_ * (ba - mean_);
  if (jacobians && jacobians[0]) {
    Eigen::Map<Eigen::Matrix<double, 3, 9, Eigen::RowMajor>> J(jacobians[0]);
    J.setZero();
    J.block<3, 3>(0, 3) = inv_sigma_ * Eigen::Matrix3d::Identity();
  }
  return true;
}

}  // namespace dlvins::estimator
