#include "dlvins/estimator/factors/gauge_factor.h"

#include <Eigen/Core>

namespace dlvins::estimator {

bool GaugeFactor::Evaluate(double const* const* parameters, double* residuals, double** jacobians) const {
  const Eigen::Map<const Eigen::Vector3d> p(parameters[0]);
  const Eigen::Map<const Eigen::Quaterniond> q(parameters[0] + 3);  // x, y, z, w
  Eigen::Map<Eigen::Vector4d> r(residuals);
  r.head<3>() = inv_sigma_p_ * (p - p0_);
  // The world-frame rotation from q0 to q is d = q q0^-1; its z part is half the yaw change (small
  // angles). d is linear in q, so its derivative is the fixed right-multiplication by c = q0^-1.
  const Eigen::Quaterniond& c = q0_inv_;
  const Eigen::Quaterniond d = q * c;
  const double sign = d.w() < 0.0 ? -1.0 : 1.0;
  r(3) = sign * inv_sigma_yaw_ * 2.0 * d.z();
  if (jacobians && jacobians[0]) {
    Eigen::Map<Eigen::Matrix<double, 4, 7, Eigen::RowMajor>> J(jacobians[0]);
    J.setZero();
    J.block<3, 3>(0, 0) = inv_sigma_p_ * Eigen::Matrix3d::Identity();
    // d.z = q.w c.z + q.z c.w + q.x c.y - q.y c.x, over the block's (x, y, z, w) order.
    const double k = sign * inv_sigma_yaw_ * 2.0;
    J(3, 3) = k * c.y();
    J(3, 4) = -k * c.x();
    J(3, 5) = k * c.w();
    J(3, 6) = k * c.z();
  }
  return true;
}

}  // namespace dlvins::estimator
