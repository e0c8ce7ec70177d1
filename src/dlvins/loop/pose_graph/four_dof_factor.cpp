#include "dlvins/loop/pose_graph/four_dof_factor.h"

#include <cmath>
#include <numbers>

#include <Eigen/Cholesky>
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
    : z_(measurement), Rt_tilt_i_(R_tilt_i.transpose()) {
  S_ = Eigen::Vector4d(1.0 / sigma_t_m, 1.0 / sigma_t_m, 1.0 / sigma_t_m, 1.0 / sigma_yaw_rad).asDiagonal();
}

FourDofFactor::FourDofFactor(const FourDofMeasurement& measurement, const Eigen::Matrix3d& R_tilt_i,
                             const Eigen::Matrix4d& sqrt_information)
    : z_(measurement), Rt_tilt_i_(R_tilt_i.transpose()), S_(sqrt_information) {}

Eigen::Matrix4d sqrtInformationOf(const Eigen::Matrix4d& covariance) {
  Eigen::Matrix4d C = 0.5 * (covariance + covariance.transpose());
  Eigen::LLT<Eigen::Matrix4d> llt(C);
  if (llt.info() != Eigen::Success) {
    C.diagonal().array() += 1e-12 + 1e-9 * C.diagonal().cwiseAbs().maxCoeff();
    llt.compute(C);
  }
  // C = L L^T, so C^-1 = L^-T L^-1 and S = L^-1 gives S^T S = C^-1 (lower triangular).
  return llt.matrixL().solve(Eigen::Matrix4d::Identity());
}

bool FourDofFactor::Evaluate(double const* const* parameters, double* residuals, double** jacobians) const {
  const double* a = parameters[0];
  const double* b = parameters[1];
  const Eigen::Vector3d d(b[0] - a[0], b[1] - a[1], b[2] - a[2]);
  const double c = std::cos(a[3]), s = std::sin(a[3]);
  // Rz(yaw_i)^T d and its derivative in yaw_i.
  const Eigen::Vector3d u(c * d.x() + s * d.y(), -s * d.x() + c * d.y(), d.z());
  const Eigen::Vector3d du(-s * d.x() + c * d.y(), -c * d.x() - s * d.y(), 0.0);
  Eigen::Vector4d e;
  e.head<3>() = Rt_tilt_i_ * u - z_.t_ij;
  e(3) = wrapAngle(b[3] - a[3] - z_.dyaw);
  Eigen::Map<Eigen::Vector4d> r(residuals);
  r = S_ * e;
  if (jacobians) {
    // d(Rz^T d)/d(t_j) = Rz^T, so d e_t / d t_j = R_tilt^T Rz^T = R_i^T; the residual's are S times the error's.
    Eigen::Matrix3d Rt_i;
    Rt_i.col(0) = Rt_tilt_i_ * Eigen::Vector3d(c, -s, 0.0);
    Rt_i.col(1) = Rt_tilt_i_ * Eigen::Vector3d(s, c, 0.0);
    Rt_i.col(2) = Rt_tilt_i_.col(2);
    Eigen::Matrix4d Ji = Eigen::Matrix4d::Zero(), Jj = Eigen::Matrix4d::Zero();
    Ji.block<3, 3>(0, 0) = -Rt_i;
    Ji.block<3, 1>(0, 3) = Rt_tilt_i_ * du;
    Ji(3, 3) = -1.0;
    Jj.block<3, 3>(0, 0) = Rt_i;
    Jj(3, 3) = 1.0;
    using RowMajor4 = Eigen::Matrix<double, 4, 4, Eigen::RowMajor>;
    if (jacobians[0]) {
      Eigen::Map<RowMajor4> J0(jacobians[0]);
      J0 = S_ * Ji;
    }
    if (jacobians[1]) {
      Eigen::Map<RowMajor4> J1(jacobians[1]);
      J1 = S_ * Jj;
    }
  }
  return true;
}

}  // namespace dlvins::loop
