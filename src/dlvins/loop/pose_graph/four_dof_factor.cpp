#include "dlvins/loop/pose_graph/four_dof_factor.h"

#include <cmath>
#include <numbers>

#include <Eigen/Geometry>

namespace dlvins::loop {

double wrapAngle(double angle) {
  constexpr double kTwoPi = 2.0 * std::numbers::pi;
  return angle - kTwoPi * std::floor((angle + std::numbers::pi) / kTwoPi);
}

double yawOf(const Eigen::Matrix3d& R) {
  // The twist about world z of R = Rz(yaw) R_swing (R_swing about a horizontal axis): the
  // quaternion's z and w parts. Unlike ZYX Euler yaw it stays well conditioned whatever the body
  // axes: EuRoC's IMU x axis points up, where atan2(R(1,0), R(0,0)) follows the tilt, not the heading.
  const Eigen::Quaterniond q(R);
  return wrapAngle(2.0 * std::atan2(q.z(), q.w()));
}

Eigen::Matrix3d rotationZ(double yaw) {
  const double c = std::cos(yaw), s = std::sin(yaw);
  Eigen::Matrix3d R;
  R << c, -s, 0.0, s, c, 0.0, 0.0, 0.0, 1.0;
  return R;
}

FourDofMeasurement fourDofMeasurement(const Eigen::Matrix3d& R_W_i, const SE3& T_i_j) {
  FourDofMeasurement z;
  z.t_ij = T_i_j.translation();
  z.dyaw = wrapAngle(yawOf(R_W_i * T_i_j.rotation()) - yawOf(R_W_i));
  return z;
}

FourDofFactor::FourDofFactor(const FourDofMeasurement& measurement, const Eigen::Matrix3d& R_tilt_i, double sigma_t_m,
                             double sigma_yaw_rad)
    : z_(measurement), Rt_tilt_i_(R_tilt_i.transpose()), w_t_(1.0 / sigma_t_m), w_yaw_(1.0 / sigma_yaw_rad) {}

bool FourDofFactor::Evaluate(double const* const* parameters, double* residuals, double** jacobians) const {
  const double* a = parameters[0];
  const double* b = parameters[1];
  const Eigen::Vector3d d(b[0] - a[0], b[1] - a[1], b[2] - a[2]);
  const double c = std::cos(a[3]), s = std::sin(a[3]);
  // Rz(yaw_i)^T d and its derivative in yaw_i.
  const Eigen::Vector3d u(c * d.x() + s * d.y(), -s * d.x() + c * d.y(), d.z());
  const Eigen::Vector3d du(-s * d.x() + c * d.y(), -c * d.x() - s * d.y(), 0.0);
  Eigen::Map<Eigen::Vector4d> r(residuals);
  r.head<3>() = w_t_ * (Rt_tilt_i_ * u - z_.t_ij);
  r(3) = w_yaw_ * wrapAngle(b[3] - a[3] - z_.dyaw);
  if (jacobians) {
    // d(Rz^T d)/d(t_j) = Rz^T, so d r_t / d t_j = w R_tilt^T Rz^T = w R_i^T.
    Eigen::Matrix3d Rt_i;
    Rt_i.col(0) = Rt_tilt_i_ * Eigen::Vector3d(c, -s, 0.0);
    Rt_i.col(1) = Rt_tilt_i_ * Eigen::Vector3d(s, c, 0.0);
    Rt_i.col(2) = Rt_tilt_i_.col(2);
    if (jacobians[0]) {
      Eigen::Map<Eigen::Matrix<double, 4, 4, Eigen::RowMajor>> J(jacobians[0]);
      J.setZero();
      J.block<3, 3>(0, 0) = -w_t_ * Rt_i;
      J.block<3, 1>(0, 3) = w_t_ * (Rt_tilt_i_ * du);
      J(3, 3) = -w_yaw_;
    }
    if (jacobians[1]) {
      Eigen::Map<Eigen::Matrix<double, 4, 4, Eigen::RowMajor>> J(jacobians[1]);
      J.setZero();
      J.block<3, 3>(0, 0) = w_t_ * Rt_i;
      J(3, 3) = w_yaw_;
    }
  }
  return true;
}

}  // namespace dlvins::loop
