#include "dlvins/estimator/factors/projection_core.h"

#include "dlvins/core/so3.h"

namespace dlvins::estimator::detail {

using Eigen::Matrix3d;
using Eigen::Vector3d;
using so3::hat;

Eigen::Vector2d projectLandmark(const Pose& bi, const Pose& bj, const Pose& ea, const Pose& eo, double inverse_depth,
                                double td, const PlaneObservation& obs_i, const PlaneObservation& obs_j,
                                const Eigen::Matrix2d& sqrt_info, ProjectionJacobians* J) {
  const Vector3d vel_i(obs_i.velocity.x(), obs_i.velocity.y(), 0.0);
  const Vector3d vel_j(obs_j.velocity.x(), obs_j.velocity.y(), 0.0);
  const Vector3d pts_i = obs_i.point - (td - obs_i.td) * vel_i;
  const Vector3d pts_j = obs_j.point - (td - obs_j.td) * vel_j;
  const Vector3d p_ci = pts_i / inverse_depth;
  const Vector3d p_bi = ea.q * p_ci + ea.p;
  const Vector3d p_w = bi.q * p_bi + bi.p;
  const Vector3d p_bj = bj.q.conjugate() * (p_w - bj.p);
  const Vector3d p_cj = eo.q.conjugate() * (p_bj - eo.p);
  const double z = p_cj.z();
  const Eigen::Vector2d r = sqrt_info * (p_cj.head<2>() / z - pts_j.head<2>());
  if (!J) return r;

  Eigen::Matrix<double, 2, 3> d_plane;
  d_plane << 1.0 / z, 0.0, -p_cj.x() / (z * z), 0.0, 1.0 / z, -p_cj.y() / (z * z);
  const Eigen::Matrix<double, 2, 3> reduce = sqrt_info * d_plane;
  const Matrix3d Ri = bi.q.toRotationMatrix(), Rj = bj.q.toRotationMatrix();
  const Matrix3d Ra = ea.q.toRotationMatrix(), Ro = eo.q.toRotationMatrix();
  const Matrix3d Ro_T_Rj_T = Ro.transpose() * Rj.transpose();
  const Matrix3d to_cj = Ro_T_Rj_T * Ri;  // d p_cj / d p_bi
  J->pose_i << reduce * Ro_T_Rj_T, reduce * to_cj * -hat(p_bi);
  J->pose_j << -reduce * Ro_T_Rj_T, reduce * Ro.transpose() * hat(p_bj);
  J->ex_anchor << reduce * to_cj, reduce * to_cj * Ra * -hat(p_ci);
  J->ex_observer << -reduce * Ro.transpose(), reduce * hat(p_cj);
  J->inverse_depth = reduce * to_cj * Ra * pts_i * (-1.0 / (inverse_depth * inverse_depth));
  J->td = -reduce * to_cj * Ra * vel_i / inverse_depth + sqrt_info * vel_j.head<2>();
  return r;
}

Eigen::Matrix2d anchorJacobian(const Pose& bi, const Pose& bj, const Pose& ea, const Pose& eo, double inverse_depth,
                               const PlaneObservation& obs_i) {
  const Vector3d p_ci = obs_i.point / inverse_depth;
  const Vector3d p_cj = eo.q.conjugate() * (bj.q.conjugate() * (bi.q * (ea.q * p_ci + ea.p) + bi.p - bj.p) - eo.p);
  const double z = p_cj.z();
  Eigen::Matrix<double, 2, 3> d_plane;
  d_plane << 1.0 / z, 0.0, -p_cj.x() / (z * z), 0.0, 1.0 / z, -p_cj.y() / (z * z);
  const Matrix3d to_cj = (eo.q.conjugate() * bj.q.conjugate() * bi.q * ea.q).toRotationMatrix() / inverse_depth;
  return d_plane * to_cj.leftCols<2>();
}

}  // namespace dlvins::estimator::detail
