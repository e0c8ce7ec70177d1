#pragma once
/// \file
/// The 4-DoF relative-pose residual of the pose graph. A node holds [x, y, z, yaw] of a keyframe's
/// corrected pose T_W_B = (Rz(yaw) R_tilt, t); its tilt R_tilt = Rz(-yaw_odom) R_odom_B (roll and
/// pitch, observable from gravity) stays that of the odometry. An edge from node i to node j with a
/// measured relative pose (translation t_ij of j in i's body frame, relative yaw dyaw_ij) has
///   r = [ (R_i^T (t_j - t_i) - t_ij) / sigma_t ;  wrap(yaw_j - yaw_i - dyaw_ij) / sigma_yaw ],
/// R_i = Rz(yaw_i) R_tilt_i, with i's yaw from its parameters and its tilt from the odometry (the
/// idea of VINS-Fusion's four-DoF error; our own derivation, analytic Jacobians).
/// Yaw is the twist about world z (R = Rz(yaw) R_swing, R_swing about a horizontal axis):
/// left-multiplying by Rz(a) adds a to it exactly, and it is well conditioned for any body axes
/// (ZYX Euler yaw is not when the body x axis is near vertical, as EuRoC's IMU x axis is).

#include <ceres/sized_cost_function.h>

#include <Eigen/Core>

#include "dlvins/core/se3.h"

namespace dlvins::loop {

/// Angle wrapped into [-pi, pi).
double wrapAngle(double angle);
/// Yaw of a rotation: its twist about world z [rad].
double yawOf(const Eigen::Matrix3d& R);
/// Rotation about z by `yaw` [rad].
Eigen::Matrix3d rotationZ(double yaw);

/// The 4-DoF part of a relative pose T_i_j, given i's attitude R_W_i (any yaw: only its tilt matters).
struct FourDofMeasurement {
  Eigen::Vector3d t_ij = Eigen::Vector3d::Zero();  ///< position of j in i's body frame [m]
  double dyaw = 0.0;                               ///< yaw(R_W_i R_i_j) - yaw(R_W_i), wrapped [rad]
};
FourDofMeasurement fourDofMeasurement(const Eigen::Matrix3d& R_W_i, const SE3& T_i_j);

/// Parameter blocks: node i [x, y, z, yaw], node j [x, y, z, yaw] (world frame; m, rad).
class FourDofFactor final : public ceres::SizedCostFunction<4, 4, 4> {
 public:
  /// `R_tilt_i`: node i's roll-pitch rotation Rz(-yaw) R_W_i from the odometry.
  /// Isotropic: the translation residual divided by sigma_t_m, the yaw residual by sigma_yaw_rad.
  FourDofFactor(const FourDofMeasurement& measurement, const Eigen::Matrix3d& R_tilt_i, double sigma_t_m,
                double sigma_yaw_rad);
  /// A full square-root information S (4x4, S^T S = the inverse covariance of [t_ij; dyaw]): the
  /// residual is S times the raw error [R_i^T (t_j - t_i) - t_ij ; wrap(yaw_j - yaw_i - dyaw_ij)].
  FourDofFactor(const FourDofMeasurement& measurement, const Eigen::Matrix3d& R_tilt_i,
                const Eigen::Matrix4d& sqrt_information);
  bool Evaluate(double const* const* parameters, double* residuals, double** jacobians) const override;
  const Eigen::Matrix4d& sqrtInformation() const { return S_; }

 private:
  FourDofMeasurement z_;
  Eigen::Matrix3d Rt_tilt_i_;  ///< R_tilt_i^T
  Eigen::Matrix4d S_;          ///< square-root information
};

/// S with S^T S = covariance^-1 (upper triangular, from a Cholesky factorization); the covariance
/// must be symmetric positive definite (a non-positive one gets a tiny diagonal added).
Eigen::Matrix4d sqrtInformationOf(const Eigen::Matrix4d& covariance);

}  // namespace dlvins::loop
