#include "dlvins/estimator/factors/projection_factor.h"

#include <Eigen/Geometry>

#include "dlvins/core/so3.h"
#include "dlvins/estimator/pose_manifold.h"

namespace dlvins::estimator {

using Eigen::Matrix3d;
using Eigen::Quaterniond;
using Eigen::Vector3d;
using so3::hat;

ProjectionFactor::ProjectionFactor(const PlaneObservation& i, const PlaneObservation& j, double sqrt_information)
    : obs_i_(i), obs_j_(j), sqrt_info_(sqrt_information) {}

bool ProjectionFactor::Evaluate(double const* const* parameters, double* residuals, double** jacobians) const {
  const Eigen::Map<const Vector3d> Pi(parameters[0]), Pj(parameters[1]), tic(parameters[2]);
  const Eigen::Map<const Quaterniond> Qi(parameters[0] + 3), Qj(parameters[1] + 3), qic(parameters[2] + 3);
  const double inv_depth = parameters[3][0];
  const double td = parameters[4][0];

  const Vector3d vel_i(obs_i_.velocity.x(), obs_i_.velocity.y(), 0.0);
  const Vector3d vel_j(obs_j_.velocity.x(), obs_j_.velocity.y(), 0.0);
  const Vector3d pts_i = obs_i_.point - (td - obs_i_.td) * vel_i;
  const Vector3d pts_j = obs_j_.point - (td - obs_j_.td) * vel_j;
  const Vector3d pts_camera_i = pts_i / inv_depth;
  const Vector3d pts_imu_i = qic * pts_camera_i + tic;
  const Vector3d pts_w = Qi * pts_imu_i + Pi;
  const Vector3d pts_imu_j = Qj.conjugate() * (pts_w - Pj);
  const Vector3d pts_camera_j = qic.conjugate() * (pts_imu_j - tic);
  const double z = pts_camera_j.z();
  Eigen::Map<Eigen::Vector2d> r(residuals);
  r = sqrt_info_ * (pts_camera_j.head<2>() / z - pts_j.head<2>());
  if (!jacobians) return true;

  const Matrix3d Ri = Qi.toRotationMatrix(), Rj = Qj.toRotationMatrix(), ric = qic.toRotationMatrix();
  Eigen::Matrix<double, 2, 3> reduce;
  reduce << 1.0 / z, 0.0, -pts_camera_j.x() / (z * z), 0.0, 1.0 / z, -pts_camera_j.y() / (z * z);
  reduce *= sqrt_info_;
  const Matrix3d ric_T_Rj_T = ric.transpose() * Rj.transpose();
  const Matrix3d tmp_r = ric_T_Rj_T * Ri * ric;  // camera i -> camera j rotation

  if (jacobians[0]) {
    Eigen::Matrix<double, 2, 6> J;
    J.leftCols<3>() = reduce * ric_T_Rj_T;
    J.rightCols<3>() = reduce * ric_T_Rj_T * Ri * -hat(pts_imu_i);
    localToAmbient<2>(J, Qi, jacobians[0]);
  }
  if (jacobians[1]) {
    Eigen::Matrix<double, 2, 6> J;
    J.leftCols<3>() = -reduce * ric_T_Rj_T;
    J.rightCols<3>() = reduce * ric.transpose() * hat(pts_imu_j);
    localToAmbient<2>(J, Qj, jacobians[1]);
  }
  if (jacobians[2]) {
    Eigen::Matrix<double, 2, 6> J;
    J.leftCols<3>() = reduce * ric.transpose() * (Rj.transpose() * Ri - Matrix3d::Identity());
    J.rightCols<3>() = reduce * (-tmp_r * hat(pts_camera_i) + hat(tmp_r * pts_camera_i) +
                                 hat(ric.transpose() * (Rj.transpose() * (Ri * tic + Pi - Pj) - tic)));
    localToAmbient<2>(J, qic, jacobians[2]);
  }
  if (jacobians[3]) {
    Eigen::Map<Eigen::Vector2d> J(jacobians[3]);
    J = reduce * tmp_r * pts_i * (-1.0 / (inv_depth * inv_depth));
  }
  if (jacobians[4]) {
    Eigen::Map<Eigen::Vector2d> J(jacobians[4]);
    J = -reduce * tmp_r * vel_i / inv_depth + sqrt_info_ * vel_j.head<2>();
  }
  return true;
}

}  // namespace dlvins::estimator
